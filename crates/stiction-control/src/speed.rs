//! Speed measurement: difference of the encoder position, eq. (1), optionally after a FIR filter on
//! the position.

use crate::error::{finite, positive};
use crate::{Error, Param, Real};

/// Largest number of coefficients of a [`PositionFir`].
pub const MAX_FIR_TAPS: usize = 8;

/// Parameters of [`PositionFir`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionFirParams<'a, F> {
    /// `c0 .. c(N-1)`, dimensionless, `c0` weighting the newest position: `af[k] = sum_i c_i am[k-i]`.
    /// `1 <= N <= MAX_FIR_TAPS`, every coefficient finite, and the sum equal to 1 within the
    /// rounding of the coefficients (`|sum - 1| <= 2 N eps sum|c_i|`): the filter has unit gain at
    /// zero frequency, so a constant speed is measured as itself.
    pub coefficients: &'a [F],
}

/// FIR filter coefficients for the position before differencing (see [`SpeedDifferentiator`]),
/// stored in a fixed-capacity array (no allocation).
///
/// Why the sum must be 1: the measured speed of a constant-speed motion is `sum_i c_i` times the
/// true speed, so any other sum is a silent speed-sensor gain error (and a zero sum measures no
/// speed at all). A drive whose filter has a different DC gain is modelled by scaling the
/// controller gains instead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionFir<F> {
    taps: [F; MAX_FIR_TAPS],
    len: usize,
}

impl<F: Real> PositionFir<F> {
    /// Validated constructor (copies the coefficients).
    pub fn try_new(params: PositionFirParams<'_, F>) -> Result<Self, Error> {
        let c = params.coefficients;
        if c.is_empty() || c.len() > MAX_FIR_TAPS {
            return Err(Error::OutOfRange(Param::FirTaps));
        }
        let mut taps = [F::ZERO; MAX_FIR_TAPS];
        for (t, &x) in taps.iter_mut().zip(c) {
            *t = x;
        }
        let s = Self { taps, len: c.len() };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> PositionFirParams<'_, F> {
        PositionFirParams {
            coefficients: self.coefficients(),
        }
    }

    /// The coefficients `c0 .. c(N-1)`.
    pub fn coefficients(&self) -> &[F] {
        self.taps.get(..self.len).unwrap_or(&[])
    }

    /// Check the coefficients: `1..=MAX_FIR_TAPS` of them, finite, sum 1 within rounding.
    pub fn validate(&self) -> Result<(), Error> {
        let c = self.coefficients();
        if c.is_empty() {
            return Err(Error::OutOfRange(Param::FirTaps));
        }
        let mut sum = F::ZERO;
        let mut sum_abs = F::ZERO;
        let mut n = F::ZERO;
        for &x in c {
            finite(x, Param::FirCoefficients)?;
            sum = sum + x;
            sum_abs = sum_abs + x.abs();
            n = n + F::ONE;
        }
        // Rounding of N coefficients and of their sum: 2 N eps of their magnitude.
        let tol = F::from_f64(2.0) * n * F::EPSILON * sum_abs;
        if !(sum_abs.is_finite() && (sum - F::ONE).abs() <= tol) {
            return Err(Error::OutOfRange(Param::FirCoefficients));
        }
        Ok(())
    }
}

/// Parameters of [`SpeedDifferentiator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedDifferentiatorParams<F> {
    /// `TB/T`, the position base time over the sampling time (`> 0`, finite): per-unit speed per
    /// per-unit position difference in one sample.
    pub tb_over_t: F,
    /// `None`: eq. (1) on the measured position. `Some`: the FIR filter on the position first.
    pub fir: Option<PositionFir<F>>,
}

/// Speed measured by differencing the position, eq. (1): `wm[k] = (TB/T) (am[k] - am[k-1])`, or,
/// with a FIR filter on the position, `af[k] = sum_i c_i am[k-i]`, `wm[k] = (TB/T)(af[k] - af[k-1])`.
/// Positive for increasing position.
///
/// The FIR form is computed as `(TB/T) sum_i c_i (am[k-i] - am[k-i-1])` (equal in exact arithmetic,
/// the filter commutes with the difference): the state holds the previous position and the last
/// `N - 1` position differences, so no sum of absolute positions is formed (in `f32` the speed has
/// the resolution of eq. (1), not that of the absolute position), and only `am[k-1]` is an
/// absolute position.
///
/// Convention: `am[-i] = am[0]` for every `i > 0` (the drive rested at its first position), so
/// `wm[0] = 0`; the first sample primes the state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedDifferentiator<F> {
    /// `TB/T` (see [`SpeedDifferentiatorParams::tb_over_t`]).
    pub tb_over_t: F,
    /// The FIR filter on the position, if any.
    pub fir: Option<PositionFir<F>>,
}

/// State of [`SpeedDifferentiator`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SpeedDifferentiatorState<F> {
    /// `am[k-1]`, the previous measured position (per-unit; an absolute position).
    pub previous: F,
    /// FIR only: `history[i] = am[k-1-i] - am[k-2-i]`, the position differences of the previous
    /// samples (per-unit position; `0` at rest). Entries from `N - 1` on are not read.
    pub history: [F; MAX_FIR_TAPS - 1],
    /// `false` until the first sample has been seen (then `previous` is meaningful).
    pub primed: bool,
}

impl<F: Real> SpeedDifferentiator<F> {
    /// Validated constructor.
    pub fn try_new(params: SpeedDifferentiatorParams<F>) -> Result<Self, Error> {
        let s = Self {
            tb_over_t: params.tb_over_t,
            fir: params.fir,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> SpeedDifferentiatorParams<F> {
        SpeedDifferentiatorParams {
            tb_over_t: self.tb_over_t,
            fir: self.fir,
        }
    }

    /// Check the coefficients (`tb_over_t` finite and `> 0`, the FIR's).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.tb_over_t, Param::TbOverT)?;
        if let Some(fir) = &self.fir {
            fir.validate()?;
        }
        Ok(())
    }

    /// Number of FIR history entries in the linear-analysis export (`N - 1`, or 0 without a FIR).
    pub const fn state_len(&self) -> usize {
        match &self.fir {
            Some(fir) => fir.len.saturating_sub(1),
            None => 0,
        }
    }

    /// Measured speed `wm[k]` (per-unit) from the measured position `am[k]`.
    #[inline]
    pub fn update(&self, state: &mut SpeedDifferentiatorState<F>, position: F) -> F {
        if !state.primed {
            // am[-i] = am[0]: the drive has rested at its first measured position.
            state.previous = position;
            state.history = [F::ZERO; MAX_FIR_TAPS - 1];
            state.primed = true;
        }
        let delta = position - state.previous;
        state.previous = position;
        match &self.fir {
            None => self.tb_over_t * delta,
            Some(fir) => {
                let mut acc = fir.taps[0] * delta;
                for (&c, &d) in fir.taps[1..]
                    .iter()
                    .zip(state.history.iter())
                    .take(fir.len.saturating_sub(1))
                {
                    acc = acc + c * d;
                }
                // Shift the whole (fixed-size) history: entries beyond N - 1 are never read.
                for i in (1..MAX_FIR_TAPS - 1).rev() {
                    state.history[i] = state.history[i - 1];
                }
                state.history[0] = delta;
                self.tb_over_t * acc
            }
        }
    }
}
