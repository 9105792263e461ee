//! Acceleration-torque estimators of structure B: ideal, (8), (9), (10) and the observer (13).
//!
//! Every estimate is a per-unit torque `mae = TM dw/dt`, positive when accelerating towards
//! positive speed. No estimator uses `m1R[k]` (no algebraic loop).

use crate::error::{finite, positive, unit_pole};
use crate::{Error, Param, Real};

// ---------------------------------------------------------------------------------------------
// (8): simple difference of the speed.

/// Parameters of [`DifferenceEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferenceEstimatorParams<F> {
    /// `TM/T`, mechanical time constant over the sampling time: per-unit torque per per-unit speed
    /// change in one sample (`> 0`, finite).
    pub tm_over_t: F,
}

/// Simple differentiation of the speed, eq. (8): `mae[k] = (TM/T) (wm[k] - wm[k-1])`, `wm[-1] = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferenceEstimator<F> {
    /// `TM/T` (see [`DifferenceEstimatorParams::tm_over_t`]).
    pub tm_over_t: F,
}

/// State of [`DifferenceEstimator`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DifferenceEstimatorState<F> {
    /// `wm[k-1]` (per-unit speed; at rest 0).
    pub speed_prev: F,
}

impl<F: Real> DifferenceEstimator<F> {
    /// Validated constructor.
    pub fn try_new(params: DifferenceEstimatorParams<F>) -> Result<Self, Error> {
        let s = Self {
            tm_over_t: params.tm_over_t,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> DifferenceEstimatorParams<F> {
        DifferenceEstimatorParams {
            tm_over_t: self.tm_over_t,
        }
    }

    /// Check the coefficients (`tm_over_t` finite and `> 0`).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.tm_over_t, Param::TmOverT).map(|_| ())
    }

    /// `mae[k]` from the measured speed `wm[k]`.
    #[inline]
    pub fn update(&self, state: &mut DifferenceEstimatorState<F>, speed: F) -> F {
        let y = self.tm_over_t * (speed - state.speed_prev);
        state.speed_prev = speed;
        y
    }
}

// ---------------------------------------------------------------------------------------------
// (9): filtered difference of the speed.

/// Parameters of [`FilteredDifferenceEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredDifferenceEstimatorParams<F> {
    /// Filter pole, in `[0, 1)` (dimensionless). The ZOH of `TM s/(1 + TF1 s)` has
    /// `pole = exp(-T/TF1)`.
    pub pole: F,
    /// Gain on the speed change, per-unit torque per per-unit speed (`> 0`, finite).
    /// `gain = (TM/T)(1 - pole)` makes a constant acceleration exact (the literal ZOH value is
    /// `TM/TF1`).
    pub gain: F,
}

/// Filtered differentiation, eq. (9), in the generic first-order form
/// `mae[k] = pole mae[k-1] + gain (wm[k] - wm[k-1])`, `wm[-1] = mae[-1] = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredDifferenceEstimator<F> {
    /// See [`FilteredDifferenceEstimatorParams::pole`].
    pub pole: F,
    /// See [`FilteredDifferenceEstimatorParams::gain`].
    pub gain: F,
}

/// State of [`FilteredDifferenceEstimator`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FilteredDifferenceEstimatorState<F> {
    /// `wm[k-1]` (per-unit speed; at rest 0).
    pub speed_prev: F,
    /// `mae[k-1]` (per-unit torque; at rest 0).
    pub y1: F,
}

impl<F: Real> FilteredDifferenceEstimator<F> {
    /// Validated constructor.
    pub fn try_new(params: FilteredDifferenceEstimatorParams<F>) -> Result<Self, Error> {
        let s = Self {
            pole: params.pole,
            gain: params.gain,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> FilteredDifferenceEstimatorParams<F> {
        FilteredDifferenceEstimatorParams {
            pole: self.pole,
            gain: self.gain,
        }
    }

    /// Check the coefficients (`pole` in `[0, 1)`, `gain` finite and `> 0`).
    pub fn validate(&self) -> Result<(), Error> {
        unit_pole(self.pole, Param::FilterPole)?;
        positive(self.gain, Param::FilterGain).map(|_| ())
    }

    /// `mae[k]` from the measured speed `wm[k]`.
    #[inline]
    pub fn update(&self, state: &mut FilteredDifferenceEstimatorState<F>, speed: F) -> F {
        let y = self.pole * state.y1 + self.gain * (speed - state.speed_prev);
        state.speed_prev = speed;
        state.y1 = y;
        y
    }
}

// ---------------------------------------------------------------------------------------------
// (10): double derivative of the position as a biquad.

/// Parameters of [`Biquad`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiquadParams<F> {
    /// `[b0, b1, b2]`, per-unit torque per per-unit position. Must sum to 0 within
    /// `8 eps (|b0| + |b1| + |b2|)`: a constant position has no acceleration.
    pub b: [F; 3],
    /// `[a1, a2]` (the leading `a0 = 1` is implied; dimensionless). Both poles strictly inside the
    /// unit circle: `a2 < 1`, `|a1| < 1 + a2`.
    pub a: [F; 2],
}

/// Direct-form-I biquad on the position, for the double derivative (10):
/// `y[k] = b0 x[k] + b1 x[k-1] + b2 x[k-2] - a1 y[k-1] - a2 y[k-2]`, `x = am`, `y = mae`.
///
/// Priming: on the first sample `x[-1] = x[-2] = am[0]`, `y[-1] = y[-2] = 0` (at rest).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad<F> {
    /// See [`BiquadParams::b`].
    pub b: [F; 3],
    /// See [`BiquadParams::a`].
    pub a: [F; 2],
}

/// State of [`Biquad`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BiquadState<F> {
    /// `am[k-1]` (an absolute position).
    pub x1: F,
    /// `am[k-2]` (an absolute position).
    pub x2: F,
    /// `mae[k-1]` (per-unit torque).
    pub y1: F,
    /// `mae[k-2]` (per-unit torque).
    pub y2: F,
    /// `false` until the first sample: the position taps are then set to `am[0]`.
    pub primed: bool,
}

impl<F: Real> Biquad<F> {
    /// Validated constructor.
    pub fn try_new(params: BiquadParams<F>) -> Result<Self, Error> {
        let s = Self {
            b: params.b,
            a: params.a,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> BiquadParams<F> {
        BiquadParams {
            b: self.b,
            a: self.a,
        }
    }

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

    /// `mae[k]` from the measured position `am[k]`.
    #[inline]
    pub fn update(&self, state: &mut BiquadState<F>, position: F) -> F {
        let x = position;
        if !state.primed {
            state.x1 = x;
            state.x2 = x;
            state.y1 = F::ZERO;
            state.y2 = F::ZERO;
            state.primed = true;
        }
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let y = b0 * x + b1 * state.x1 + b2 * state.x2 - a1 * state.y1 - a2 * state.y2;
        state.x2 = state.x1;
        state.x1 = x;
        state.y2 = state.y1;
        state.y1 = y;
        y
    }
}

// ---------------------------------------------------------------------------------------------
// (13): Luenberger observer.

/// Largest number of states of an [`Observer`].
pub const MAX_OBSERVER_STATES: usize = 4;

/// Parameters of [`Observer`]. Only the first `n` entries of every array are used (the rest may
/// hold anything, e.g. zeros). States, inputs and outputs are per-unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverParams<F> {
    /// Number of states, `1..=MAX_OBSERVER_STATES`.
    pub n: usize,
    /// State transition of the model `x[k+1] = phi x[k] + gamma u[k]` (row-major: `phi[row][col]`).
    pub phi: [[F; 4]; 4],
    /// Input vector of the model (`u = m1R`, per-unit torque).
    pub gamma: [F; 4],
    /// Measured output `am = c . x` (nonzero, finite squared norm).
    pub c: [F; 4],
    /// Current-estimator gain.
    pub l: [F; 4],
    /// Output row: `mae = out . xhat + out_u u` (per-unit torque per state unit).
    pub out: [F; 4],
    /// Direct feedthrough of the previous torque reference to the estimate (dimensionless).
    pub out_u: F,
}

/// Discrete Luenberger observer (current estimator) with `n <= 4` states, driven by the torque
/// reference `u = m1R[k-1]` and the measured position `am[k]`. Step at sample `k`:
///
/// ```text
/// xp      = phi xhat[k-1] + gamma m1R[k-1]          predict
/// xhat[k] = xp + l (am[k] - c . xp)                 correct with the current measurement
/// mae[k]  = out . xhat[k] + out_u m1R[k-1]          output
/// ```
///
/// The state stored between samples is `xhat[k]`. With the integral (disturbance) state of (13) in
/// the model the estimate is exact in steady state. On the first sample `xhat` is primed to the
/// at-rest state consistent with the measurement, `xhat = am[0] c / (c . c)` (exact when `c` selects
/// the position state), then the regular step runs.
///
/// The order `n` is a runtime value with a fixed capacity of 4 (the step dispatches once on `n` to
/// a loop with a constant trip count): a const generic order would make every enclosing type
/// (`AccelerationEstimator`, `Cascade`) generic over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer<F> {
    /// See [`ObserverParams::n`].
    pub n: usize,
    /// See [`ObserverParams::phi`].
    pub phi: [[F; 4]; 4],
    /// See [`ObserverParams::gamma`].
    pub gamma: [F; 4],
    /// See [`ObserverParams::c`].
    pub c: [F; 4],
    /// See [`ObserverParams::l`].
    pub l: [F; 4],
    /// See [`ObserverParams::out`].
    pub out: [F; 4],
    /// See [`ObserverParams::out_u`].
    pub out_u: F,
}

/// State of [`Observer`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ObserverState<F> {
    /// `xhat[k-1]`, the state estimate (first `n` entries used; per-unit, in the model's states).
    pub xhat: [F; MAX_OBSERVER_STATES],
    /// `false` until the first sample: `xhat` is then primed from `am[0]`.
    pub primed: bool,
}

/// Input of [`Observer::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ObserverInput<F> {
    /// `am[k]`, measured position (per-unit).
    pub position: F,
    /// `m1R[k-1]`, the torque reference applied over the previous interval (per-unit).
    pub torque_ref_prev: F,
}

impl<F: Real> Observer<F> {
    /// Validated constructor.
    pub fn try_new(params: ObserverParams<F>) -> Result<Self, Error> {
        let s = Self {
            n: params.n,
            phi: params.phi,
            gamma: params.gamma,
            c: params.c,
            l: params.l,
            out: params.out,
            out_u: params.out_u,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> ObserverParams<F> {
        ObserverParams {
            n: self.n,
            phi: self.phi,
            gamma: self.gamma,
            c: self.c,
            l: self.l,
            out: self.out,
            out_u: self.out_u,
        }
    }

    /// Check the coefficients (`n` in `1..=4`, used entries finite, `c` nonzero).
    pub fn validate(&self) -> Result<(), Error> {
        if !(1..=MAX_OBSERVER_STATES).contains(&self.n) {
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
        let cc = self
            .c
            .iter()
            .take(self.n)
            .fold(F::ZERO, |acc, &c| acc + c * c);
        if !(cc.is_finite() && cc > F::ZERO) {
            return Err(Error::OutOfRange(Param::ObserverC));
        }
        Ok(())
    }

    /// One step; see the type documentation. An `n` outside `1..=4` (rejected by `validate`)
    /// yields NaN, not a guess.
    #[inline]
    pub fn update(&self, state: &mut ObserverState<F>, input: ObserverInput<F>) -> F {
        // Dispatch once on n so that every loop below has a constant trip count (fully unrolled).
        match self.n {
            1 => self.step::<1>(state, input),
            2 => self.step::<2>(state, input),
            3 => self.step::<3>(state, input),
            4 => self.step::<4>(state, input),
            _ => F::from_f64(f64::NAN),
        }
    }

    #[inline(always)]
    fn step<const N: usize>(&self, state: &mut ObserverState<F>, input: ObserverInput<F>) -> F {
        let ObserverInput {
            position,
            torque_ref_prev,
        } = input;
        let xhat = &mut state.xhat;
        if !state.primed {
            let cc = self.c.iter().take(N).fold(F::ZERO, |acc, &c| acc + c * c);
            // Divisor validated > 0 and finite at construction.
            let scale = position / cc;
            for (x, &c) in xhat.iter_mut().zip(self.c.iter()).take(N) {
                *x = scale * c;
            }
            state.primed = true;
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

// ---------------------------------------------------------------------------------------------
// The dispatch.

/// Input of an acceleration estimator at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AccelerationEstimatorInput<F> {
    /// `am[k]`, measured position (per-unit).
    pub position: F,
    /// `wm[k]`, measured speed (per-unit).
    pub speed: F,
    /// `m1R[k-1]`, the torque reference applied over the previous interval (per-unit torque).
    pub torque_ref_prev: F,
    /// `mam[k]`, measured acceleration torque (per-unit); used by [`AccelerationEstimator::Ideal`]
    /// only.
    pub measured_accel_torque: F,
}

/// Acceleration-torque estimate `mae[k]` (per-unit torque, `TM dw/dt`; positive when accelerating
/// towards positive speed) for structure B: one of the estimators, each validated by its own
/// `try_new` (the enum has no coefficients of its own; [`AccelerationEstimator::validate`]
/// re-checks the variant's).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // the observer's arrays; Copy and no allocation matter more
pub enum AccelerationEstimator<F> {
    /// The measured acceleration torque: `mae[k] = mam[k]` (the paper's design assumption).
    Ideal,
    /// Simple differentiation of the speed, eq. (8).
    Difference(DifferenceEstimator<F>),
    /// Filtered differentiation of the speed, eq. (9).
    FilteredDifference(FilteredDifferenceEstimator<F>),
    /// Filtered double derivative of the position, eq. (10), as a biquad on `am`.
    DoubleDerivative(Biquad<F>),
    /// Luenberger full-order observer (13) with a disturbance state.
    Observer(Observer<F>),
}

/// State of an [`AccelerationEstimator`]: one part per variant (each variant uses its own).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AccelerationEstimatorState<F> {
    /// Of [`AccelerationEstimator::Difference`].
    pub difference: DifferenceEstimatorState<F>,
    /// Of [`AccelerationEstimator::FilteredDifference`].
    pub filtered_difference: FilteredDifferenceEstimatorState<F>,
    /// Of [`AccelerationEstimator::DoubleDerivative`].
    pub biquad: BiquadState<F>,
    /// Of [`AccelerationEstimator::Observer`].
    pub observer: ObserverState<F>,
}

impl<F: Real> AccelerationEstimator<F> {
    /// Check the coefficients of the variant.
    pub fn validate(&self) -> Result<(), Error> {
        match self {
            Self::Ideal => Ok(()),
            Self::Difference(d) => d.validate(),
            Self::FilteredDifference(d) => d.validate(),
            Self::DoubleDerivative(b) => b.validate(),
            Self::Observer(o) => o.validate(),
        }
    }

    /// Number of state entries of this variant in the linear-analysis export
    /// (see [`crate::CascadeState::export`]).
    pub const fn state_len(&self) -> usize {
        match self {
            Self::Ideal => 0,
            Self::Difference(_) => 1,
            Self::FilteredDifference(_) => 2,
            Self::DoubleDerivative(_) => 4,
            Self::Observer(o) => o.n,
        }
    }

    /// `mae[k]` from the measurements at `k` and `m1R[k-1]`.
    #[inline]
    pub fn update(
        &self,
        state: &mut AccelerationEstimatorState<F>,
        input: AccelerationEstimatorInput<F>,
    ) -> F {
        match self {
            Self::Ideal => input.measured_accel_torque,
            Self::Difference(d) => d.update(&mut state.difference, input.speed),
            Self::FilteredDifference(d) => d.update(&mut state.filtered_difference, input.speed),
            Self::DoubleDerivative(b) => b.update(&mut state.biquad, input.position),
            Self::Observer(o) => o.update(
                &mut state.observer,
                ObserverInput {
                    position: input.position,
                    torque_ref_prev: input.torque_ref_prev,
                },
            ),
        }
    }
}
