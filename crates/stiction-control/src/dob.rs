//! Disturbance observer (12) of structure C, ZOH form.

use crate::error::{positive, unit_pole};
use crate::{Error, Param, Real};

/// Disturbance observer, eq. (12), `m2e = (m1R - TM s w) / (1 + TF s)`, in the ZOH form of MODEL.md
/// with `g = TM/TF` and `q = exp(-T/TF)`:
///
/// ```text
/// m2e[k]  = y[k] - g * wm[k]                                        estimate (before the output)
/// y[k+1]  = q * y[k] + (1 - q) * (m1R[k] + g * wm[k])               advance (after the output)
/// ```
///
/// `m1R[k]` is the total torque reference actually applied (limited, `m2e` included). The estimate is
/// the whole disturbance torque (friction + load + parasitic), positive where it acts like a positive
/// motor torque would be needed to cancel it, i.e. at steady state `m2e = m1R = mf + m2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceObserver<F> {
    /// `q = exp(-T/TF)`, in `[0, 1)`.
    pub pole: F,
    /// `g = TM/TF` (per-unit torque per per-unit speed; `> 0`, finite).
    pub gain: F,
}

/// State of [`DisturbanceObserver`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DobState<F> {
    /// `y[k]`, the low-pass-filtered `m1R + g*wm` (per-unit torque).
    pub y: F,
}

impl<F: Real> DisturbanceObserver<F> {
    /// Validated constructor.
    pub fn try_new(pole: F, gain: F) -> Result<Self, Error> {
        let s = Self { pole, gain };
        s.validate()?;
        Ok(s)
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        unit_pole(self.pole, Param::DobPole)?;
        positive(self.gain, Param::DobGain).map(|_| ())
    }

    /// `m2e[k]` from `y[k]` and the measured speed `wm[k]`.
    #[inline]
    pub fn estimate(&self, state: &DobState<F>, speed: F) -> F {
        state.y - self.gain * speed
    }

    /// Advance to `y[k+1]` with `wm[k]` and the total applied `m1R[k]`.
    #[inline]
    pub fn advance(&self, state: &mut DobState<F>, speed: F, torque_ref_applied: F) {
        state.y =
            self.pole * state.y + (F::ONE - self.pole) * (torque_ref_applied + self.gain * speed);
    }
}
