//! Position P controller of the outer loop.

use crate::error::positive;
use crate::{Error, Param, Real};

/// Parameters of [`PositionP`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionPParams<F> {
    /// `Ka`, per-unit speed per per-unit position error (`> 0`, finite). With the base times of
    /// the model, `Ka = TB/Te` for the damping optimum.
    pub ka: F,
}

/// Position P controller: `wR[k] = Ka * (aR[k] - am[k])`. Positive speed reference towards
/// increasing position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionP<F> {
    /// `Ka` (see [`PositionPParams::ka`]).
    pub ka: F,
}

/// State of [`PositionP`]: none (the P controller is static). The empty struct keeps the step shape
/// of every component, `update(&self, &mut State, Input) -> Output`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PositionPState;

/// Input of [`PositionP::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PositionPInput<F> {
    /// `aR[k]`, position reference (per-unit).
    pub reference: F,
    /// `am[k]`, measured position (per-unit).
    pub position: F,
}

impl<F: Real> PositionP<F> {
    /// Validated constructor.
    pub fn try_new(params: PositionPParams<F>) -> Result<Self, Error> {
        let s = Self { ka: params.ka };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> PositionPParams<F> {
        PositionPParams { ka: self.ka }
    }

    /// Check the coefficients (`ka` finite and `> 0`).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.ka, Param::Ka).map(|_| ())
    }

    /// Speed reference `wR[k]` (per-unit).
    #[inline]
    pub fn update(&self, _state: &mut PositionPState, input: PositionPInput<F>) -> F {
        self.ka * (input.reference - input.position)
    }
}
