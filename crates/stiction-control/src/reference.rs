//! Reference feedforward: the speed and the acceleration torque the reference asks for.

use crate::error::{non_negative, positive};
use crate::{Error, Param, Real};

/// Parameters of [`ReferenceFeedforward`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceFeedforwardParams<F> {
    /// `true` when the reference is a position `aR` (position mode), `false` for a speed `wR`.
    pub position_reference: bool,
    /// `TB/T` (per-unit speed per per-unit position difference in one sample, `> 0`): differences
    /// a position reference into a speed.
    pub tb_over_t: F,
    /// `TM/T` (per-unit torque per per-unit speed change in one sample, `> 0`): differences the
    /// reference speed into an acceleration torque.
    pub tm_over_t: F,
    /// `kvf`, speed feedforward gain (dimensionless, `>= 0`; `1` feeds the whole reference speed
    /// forward). Must be `0` for a speed reference.
    pub speed_gain: F,
    /// `kaf`, acceleration feedforward gain (dimensionless, `>= 0`; `1` feeds `TM dwr/dt`
    /// forward, the torque that accelerates the design inertia along the reference).
    pub acceleration_gain: F,
}

/// Speed and acceleration feedforward from the reference. The reference speed is
///
/// ```text
/// wr[k] = (TB/T) (aR[k] - aR[k-1])       position reference (backward difference)
/// wr[k] = wR[k]                          speed reference
/// ```
///
/// and the feedforward terms are `wff[k] = kvf wr[k]`, added to the speed reference of the
/// position controller (`wR = Ka (aR - am) + wff`), and
/// `mff[k] = kaf (TM/T) (wr[k] - wr[k-1])`, added to the torque reference. Both differences are
/// backward (causal): for a ramp `wr` is exact, for a smooth move it lags by half a sample, the
/// acceleration by one. With the i-p speed controller the speed feedforward acts through the
/// integral (the proportional gain is on the feedback): a ramp is then followed without a
/// stationary lag. Convention as in the differentiator: `aR[-1] = aR[0]`, `wr[-1] = wr[0]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceFeedforward<F> {
    /// See [`ReferenceFeedforwardParams::position_reference`].
    pub position_reference: bool,
    /// See [`ReferenceFeedforwardParams::tb_over_t`].
    pub tb_over_t: F,
    /// See [`ReferenceFeedforwardParams::tm_over_t`].
    pub tm_over_t: F,
    /// See [`ReferenceFeedforwardParams::speed_gain`].
    pub speed_gain: F,
    /// See [`ReferenceFeedforwardParams::acceleration_gain`].
    pub acceleration_gain: F,
}

/// State of [`ReferenceFeedforward`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceFeedforwardState<F> {
    /// `aR[k-1]` (position reference) or `wR[k-1]` (speed reference).
    pub reference_prev: F,
    /// `wr[k-1]`, the previous reference speed (per-unit speed).
    pub speed_prev: F,
    /// `false` until the first sample.
    pub primed: bool,
}

/// Breakdown of one [`ReferenceFeedforward`] step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceFeedforwardOutput<F> {
    /// `wr[k]`, the reference speed (per-unit speed).
    pub reference_speed: F,
    /// `wff[k] = kvf wr[k]` (per-unit speed).
    pub speed: F,
    /// `mff[k] = kaf (TM/T)(wr[k] - wr[k-1])` (per-unit torque).
    pub torque: F,
}

impl<F: Real> ReferenceFeedforward<F> {
    /// Validated constructor.
    pub fn try_new(params: ReferenceFeedforwardParams<F>) -> Result<Self, Error> {
        let s = Self {
            position_reference: params.position_reference,
            tb_over_t: params.tb_over_t,
            tm_over_t: params.tm_over_t,
            speed_gain: params.speed_gain,
            acceleration_gain: params.acceleration_gain,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> ReferenceFeedforwardParams<F> {
        ReferenceFeedforwardParams {
            position_reference: self.position_reference,
            tb_over_t: self.tb_over_t,
            tm_over_t: self.tm_over_t,
            speed_gain: self.speed_gain,
            acceleration_gain: self.acceleration_gain,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.tb_over_t, Param::TbOverT)?;
        positive(self.tm_over_t, Param::TmOverT)?;
        non_negative(self.speed_gain, Param::SpeedFeedforwardGain)?;
        non_negative(self.acceleration_gain, Param::AccelerationFeedforwardGain)?;
        if !self.position_reference && self.speed_gain != F::ZERO {
            return Err(Error::Inconsistent(Param::SpeedFeedforwardGain));
        }
        Ok(())
    }

    /// One step with the reference `aR[k]` or `wR[k]`.
    #[inline]
    pub fn update(
        &self,
        state: &mut ReferenceFeedforwardState<F>,
        reference: F,
    ) -> ReferenceFeedforwardOutput<F> {
        if !state.primed {
            state.reference_prev = reference;
            state.speed_prev = if self.position_reference {
                F::ZERO
            } else {
                reference
            };
            state.primed = true;
        }
        let reference_speed = if self.position_reference {
            self.tb_over_t * (reference - state.reference_prev)
        } else {
            reference
        };
        let torque =
            self.acceleration_gain * (self.tm_over_t * (reference_speed - state.speed_prev));
        state.reference_prev = reference;
        state.speed_prev = reference_speed;
        ReferenceFeedforwardOutput {
            reference_speed,
            speed: self.speed_gain * reference_speed,
            torque,
        }
    }
}
