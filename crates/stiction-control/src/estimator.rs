//! Acceleration-torque estimators of structure B: ideal, (8), (9), (10) and the observer (13).

use crate::error::{finite, positive, unit_pole};
use crate::{Error, Param, Real};

/// Input of an acceleration estimator at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EstimatorInput<F> {
    /// `am[k]`, measured position (per-unit).
    pub position: F,
    /// `wm[k]`, measured speed (per-unit).
    pub speed: F,
    /// `m1R[k-1]`, the torque reference applied over the previous interval (per-unit, limited).
    pub torque_ref_prev: F,
    /// `mam[k]`, measured acceleration torque (per-unit); used by [`AccelerationEstimator::Ideal`] only.
    pub measured_accel_torque: F,
}

/// Direct-form-I biquad on the position, for the double derivative (10):
/// `y[k] = b0*x[k] + b1*x[k-1] + b2*x[k-2] - a1*y[k-1] - a2*y[k-2]`, `x = am`, `y = mae`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad<F> {
    /// `[b0, b1, b2]`, per-unit torque per per-unit position. Must sum to 0 (within rounding): a
    /// constant position has no acceleration.
    pub b: [F; 3],
    /// `[a1, a2]` (the leading `a0 = 1` is implied). Both poles strictly inside the unit circle.
    pub a: [F; 2],
}

impl<F: Real> Biquad<F> {
    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        let mut sum_abs = F::ZERO;
        let mut sum = F::ZERO;
        for &b in &self.b {
            finite(b, Param::BiquadB)?;
            sum = sum + b;
            sum_abs = sum_abs + b.abs();
        }
        let [a1, a2] = self.a;
        finite(a1, Param::BiquadA)?;
        finite(a2, Param::BiquadA)?;
        // Stability triangle of z^2 + a1 z + a2.
        if !(a2 < F::ONE && a1.abs() < F::ONE + a2) {
            return Err(Error::OutOfRange(Param::BiquadA));
        }
        // Zero DC gain up to the rounding of three coefficients: 8 eps of their magnitude.
        let tol = F::from_f64(8.0) * F::EPSILON * sum_abs;
        if !(sum_abs.is_finite() && sum.abs() <= tol) {
            return Err(Error::OutOfRange(Param::BiquadB));
        }
        Ok(())
    }
}

/// Discrete Luenberger observer (current estimator) with `n <= 4` states, driven by the torque
/// reference `u = m1R[k-1]` and the measured position `am[k]`. Step at sample `k`:
///
/// ```text
/// xp      = phi * xhat[k-1] + gamma * m1R[k-1]          predict
/// xhat[k] = xp + l * (am[k] - c . xp)                   correct with the current measurement
/// mae[k]  = out . xhat[k] + out_u * m1R[k-1]            output
/// ```
///
/// The state stored between samples is `xhat[k]`. Only the first `n` entries of every array are
/// used. With the integral (disturbance) state of (13) in the model the estimate is exact in
/// steady state. On the first sample `xhat` is primed to the at-rest state consistent with the
/// measurement, `xhat = am[0] * c / (c . c)` (exact when `c` selects the position state), then the
/// regular step runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer<F> {
    /// Number of states, `1..=4`.
    pub n: usize,
    /// State transition of the model `x[k+1] = phi x[k] + gamma u[k]` (row-major: `phi[row][col]`).
    pub phi: [[F; 4]; 4],
    /// Input vector of the model (`u = m1R`, per-unit torque).
    pub gamma: [F; 4],
    /// Measured output `am = c . x` (nonzero).
    pub c: [F; 4],
    /// Current-estimator gain.
    pub l: [F; 4],
    /// Output row: `mae = out . xhat + out_u * u`.
    pub out: [F; 4],
    /// Direct feedthrough of the previous torque reference to the estimate.
    pub out_u: F,
}

impl<F: Real> Observer<F> {
    /// Check the coefficients (`n` in `1..=4`, used entries finite, `c` nonzero).
    pub fn validate(&self) -> Result<(), Error> {
        if !(1..=4).contains(&self.n) {
            return Err(Error::OutOfRange(Param::ObserverN));
        }
        let n = self.n;
        for row in self.phi.iter().take(n) {
            for &x in row.iter().take(n) {
                finite(x, Param::ObserverPhi)?;
            }
        }
        for (arr, p) in [
            (&self.gamma, Param::ObserverGamma),
            (&self.c, Param::ObserverC),
            (&self.l, Param::ObserverL),
            (&self.out, Param::ObserverOut),
        ] {
            for &x in arr.iter().take(n) {
                finite(x, p)?;
            }
        }
        finite(self.out_u, Param::ObserverOutU)?;
        let cc = self.c_norm2();
        if !(cc.is_finite() && cc > F::ZERO) {
            return Err(Error::OutOfRange(Param::ObserverC));
        }
        Ok(())
    }

    #[inline]
    fn c_norm2(&self) -> F {
        self.c
            .iter()
            .take(self.n)
            .fold(F::ZERO, |acc, &c| acc + c * c)
    }

    /// One step; see the type documentation. `xhat` and `primed` are the observer's part of
    /// [`EstimatorState`]. An `n` outside `1..=4` (rejected by `validate`) yields NaN, not a guess.
    #[inline]
    pub fn update(
        &self,
        xhat: &mut [F; 4],
        primed: &mut bool,
        position: F,
        torque_ref_prev: F,
    ) -> F {
        // Dispatch once on n so that every loop below has a constant trip count (fully unrolled).
        match self.n {
            1 => self.step::<1>(xhat, primed, position, torque_ref_prev),
            2 => self.step::<2>(xhat, primed, position, torque_ref_prev),
            3 => self.step::<3>(xhat, primed, position, torque_ref_prev),
            4 => self.step::<4>(xhat, primed, position, torque_ref_prev),
            _ => F::from_f64(f64::NAN),
        }
    }

    #[inline(always)]
    fn step<const N: usize>(
        &self,
        xhat: &mut [F; 4],
        primed: &mut bool,
        position: F,
        torque_ref_prev: F,
    ) -> F {
        if !*primed {
            let cc = self.c.iter().take(N).fold(F::ZERO, |acc, &c| acc + c * c);
            // Divisor validated > 0 and finite at construction.
            let scale = position / cc;
            for (x, &c) in xhat.iter_mut().zip(self.c.iter()).take(N) {
                *x = scale * c;
            }
            *primed = true;
        }
        let mut xp = [F::ZERO; 4];
        for ((p, row), &g) in xp
            .iter_mut()
            .zip(self.phi.iter())
            .zip(self.gamma.iter())
            .take(N)
        {
            let mut acc = g * torque_ref_prev;
            for (&a, &x) in row.iter().zip(xhat.iter()).take(N) {
                acc = acc + a * x;
            }
            *p = acc;
        }
        let mut predicted = F::ZERO;
        for (&c, &x) in self.c.iter().zip(xp.iter()).take(N) {
            predicted = predicted + c * x;
        }
        let innovation = position - predicted;
        let mut estimate = self.out_u * torque_ref_prev;
        for (((x, &p), &l), &o) in xhat
            .iter_mut()
            .zip(xp.iter())
            .zip(self.l.iter())
            .zip(self.out.iter())
            .take(N)
        {
            *x = p + l * innovation;
            estimate = estimate + o * *x;
        }
        estimate
    }
}

/// Acceleration-torque estimate `mae[k]` (per-unit torque, `TM * dw/dt`; positive when accelerating
/// towards positive speed) for structure B. No variant uses `m1R[k]` (no algebraic loop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AccelerationEstimator<F> {
    /// The measured acceleration torque: `mae[k] = mam[k]` (the paper's design assumption).
    Ideal,
    /// Simple differentiation of the speed, eq. (8): `mae[k] = (TM/T) * (wm[k] - wm[k-1])`.
    Difference {
        /// `TM/T` (`> 0`, finite).
        tm_over_t: F,
    },
    /// Filtered differentiation, eq. (9), in the generic first-order form
    /// `mae[k] = pole * mae[k-1] + gain * (wm[k] - wm[k-1])`. The ZOH of `TM s / (1 + TF1 s)` gives
    /// `pole = exp(-T/TF1)`, `gain = TM/TF1`; `gain = (TM/T)(1 - pole)` makes a speed ramp exact.
    FilteredDifference {
        /// In `[0, 1)`.
        pole: F,
        /// `> 0`, finite (per-unit torque per per-unit speed).
        gain: F,
    },
    /// Filtered double derivative of the position, eq. (10), as a biquad on `am`.
    DoubleDerivative(Biquad<F>),
    /// Luenberger full-order observer (13) with a disturbance state.
    Observer(Observer<F>),
}

/// State of an [`AccelerationEstimator`] (one struct for every variant; each uses its own fields).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EstimatorState<F> {
    /// `wm[k-1]` (Difference, FilteredDifference; per-unit speed; at rest 0).
    pub speed_prev: F,
    /// `mae[k-1]` (FilteredDifference, DoubleDerivative).
    pub y1: F,
    /// `mae[k-2]` (DoubleDerivative).
    pub y2: F,
    /// `am[k-1]` (DoubleDerivative; an absolute position).
    pub x1: F,
    /// `am[k-2]` (DoubleDerivative; an absolute position).
    pub x2: F,
    /// Observer state estimate `xhat[k-1]` (Observer).
    pub xhat: [F; 4],
    /// `false` until the first sample: position-fed states (x1, x2, xhat) are then set as if the
    /// drive had rested at `am[0]` forever.
    pub primed: bool,
}

impl<F: Real> AccelerationEstimator<F> {
    /// Check the coefficients of the variant.
    pub fn try_validate(&self) -> Result<(), Error> {
        match self {
            Self::Ideal => Ok(()),
            Self::Difference { tm_over_t } => positive(*tm_over_t, Param::TmOverT).map(|_| ()),
            Self::FilteredDifference { pole, gain } => {
                unit_pole(*pole, Param::FilterPole)?;
                positive(*gain, Param::FilterGain).map(|_| ())
            }
            Self::DoubleDerivative(b) => b.validate(),
            Self::Observer(o) => o.validate(),
        }
    }

    /// Number of state entries of this variant in the linear-analysis export
    /// (see [`crate::CascadeState::export`]).
    pub const fn state_len(&self) -> usize {
        match self {
            Self::Ideal => 0,
            Self::Difference { .. } => 1,
            Self::FilteredDifference { .. } => 2,
            Self::DoubleDerivative(_) => 4,
            Self::Observer(o) => o.n,
        }
    }

    /// `mae[k]` from the measurements at `k` and `m1R[k-1]`.
    #[inline]
    pub fn update(&self, state: &mut EstimatorState<F>, input: EstimatorInput<F>) -> F {
        match self {
            Self::Ideal => input.measured_accel_torque,
            Self::Difference { tm_over_t } => {
                let y = *tm_over_t * (input.speed - state.speed_prev);
                state.speed_prev = input.speed;
                y
            }
            Self::FilteredDifference { pole, gain } => {
                let y = *pole * state.y1 + *gain * (input.speed - state.speed_prev);
                state.speed_prev = input.speed;
                state.y1 = y;
                y
            }
            Self::DoubleDerivative(bq) => {
                let x = input.position;
                if !state.primed {
                    state.x1 = x;
                    state.x2 = x;
                    state.y1 = F::ZERO;
                    state.y2 = F::ZERO;
                    state.primed = true;
                }
                let [b0, b1, b2] = bq.b;
                let [a1, a2] = bq.a;
                let y = b0 * x + b1 * state.x1 + b2 * state.x2 - a1 * state.y1 - a2 * state.y2;
                state.x2 = state.x1;
                state.x1 = x;
                state.y2 = state.y1;
                state.y1 = y;
                y
            }
            Self::Observer(o) => o.update(
                &mut state.xhat,
                &mut state.primed,
                input.position,
                input.torque_ref_prev,
            ),
        }
    }
}
