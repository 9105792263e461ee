//! Disturbance observer (12) of structure C, ZOH form.

use crate::error::{positive, unit_pole};
use crate::{Error, Param, Real};

/// Parameters of [`DisturbanceObserver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceObserverParams<F> {
    /// `q = exp(-T/TF)`, the filter pole, in `[0, 1)` (dimensionless).
    pub pole: F,
    /// `g = TM/TF`, per-unit torque per per-unit speed (`> 0`, finite).
    pub gain: F,
}

/// Disturbance observer, eq. (12), `m2e = (m1R - TM s w) / (1 + TF s)`, in the ZOH form of
/// `docs/MODEL.md` with `g = TM/TF` and `q = exp(-T/TF)`:
///
/// ```text
/// y[k]   = q y[k-1] + (1 - q) (m1R[k-1] + g wm[k-1])       advance
/// m2e[k] = y[k] - g wm[k]                                  estimate
/// ```
///
/// `m1R` is the torque reference actually applied (limited, `m2e` and any injected signal
/// included), per-unit torque. The estimate is the whole disturbance torque (friction + load +
/// parasitic), positive where it acts like a positive motor torque would be needed to cancel it,
/// i.e. at steady state `m2e = m1R = mf + m2`. At rest `y = wm = m1R = 0`.
///
/// Two phases remain inside [`crate::Cascade`]: the advance to `y[k+1]` needs `m1R[k]`, which exists
/// only after the speed controller has used `m2e[k]`. The cascade therefore estimates before its
/// output and advances right after it, storing `y[k+1]` (one state, exported as `dob.y`) instead of
/// `y[k]`, `wm[k]` and `m1R[k]` (three); the arithmetic is the same as [`DisturbanceObserver::update`]'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceObserver<F> {
    /// See [`DisturbanceObserverParams::pole`].
    pub pole: F,
    /// See [`DisturbanceObserverParams::gain`].
    pub gain: F,
}

/// State of [`DisturbanceObserver`].
///
/// Standalone ([`DisturbanceObserver::update`]): after the step at sample `k`, `y = y[k]` and
/// `speed_prev = wm[k]`. Inside a [`crate::Cascade`] the advance runs at the end of the sample, so
/// between samples `y = y[k+1]` and `speed_prev` is not used.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DisturbanceObserverState<F> {
    /// `y`, the low-pass-filtered `m1R + g wm` (per-unit torque).
    pub y: F,
    /// `wm[k-1]` (per-unit speed; standalone use only).
    pub speed_prev: F,
}

/// Input of [`DisturbanceObserver::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DisturbanceObserverInput<F> {
    /// `wm[k]`, measured speed (per-unit).
    pub speed: F,
    /// `m1R[k-1]`, the torque reference applied over the previous interval (per-unit torque).
    pub torque_ref_prev: F,
}

impl<F: Real> DisturbanceObserver<F> {
    /// Validated constructor.
    pub fn try_new(params: DisturbanceObserverParams<F>) -> Result<Self, Error> {
        let s = Self {
            pole: params.pole,
            gain: params.gain,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> DisturbanceObserverParams<F> {
        DisturbanceObserverParams {
            pole: self.pole,
            gain: self.gain,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        unit_pole(self.pole, Param::DobPole)?;
        positive(self.gain, Param::DobGain).map(|_| ())
    }

    /// `m2e[k]` (per-unit torque): advances `y` with `m1R[k-1]` and `wm[k-1]`, then estimates with
    /// `wm[k]`.
    #[inline]
    pub fn update(
        &self,
        state: &mut DisturbanceObserverState<F>,
        input: DisturbanceObserverInput<F>,
    ) -> F {
        self.advance(state, state.speed_prev, input.torque_ref_prev);
        state.speed_prev = input.speed;
        self.estimate(state, input.speed)
    }

    /// `m2e = y - g wm` from the current `y` and the measured speed `wm`.
    #[inline]
    pub(crate) fn estimate(&self, state: &DisturbanceObserverState<F>, speed: F) -> F {
        state.y - self.gain * speed
    }

    /// `y <- q y + (1 - q)(m1R + g wm)` with the speed `wm` and applied `m1R` of the same sample.
    #[inline]
    pub(crate) fn advance(&self, state: &mut DisturbanceObserverState<F>, speed: F, torque_ref: F) {
        state.y = self.pole * state.y + (F::ONE - self.pole) * (torque_ref + self.gain * speed);
    }
}
