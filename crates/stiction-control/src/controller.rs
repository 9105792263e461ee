//! The speed controller: the paper's modified PI (i-p), the textbook PI and a P controller, with
//! an output limit and anti-windup.

use crate::error::{finite, non_negative, positive};
use crate::{Error, Param, Real};

/// Which speed-controller structure, i.e. where the proportional gain acts. In every form the
/// sums are in controller units (see [`SpeedController`]); `e = wR[k] - wm[k]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SpeedControllerForm {
    /// `i-p`, the paper's modified PI (the default): integral on the error, proportional on the
    /// feedback, `u = I[k] - Kw wm[k] - Km mae/g + m2e/g`.
    #[default]
    Ip,
    /// `pi`: proportional and integral on the error, `u = I[k] + Kw e - Km mae/g + m2e/g` (same
    /// integral as `Ip`).
    Pi,
    /// `p`: proportional on the error, no integral, `u = Kw e - Km mae/g + m2e/g`.
    P,
}

impl SpeedControllerForm {
    /// `true` for the forms with an integral (`Ip`, `Pi`).
    pub const fn has_integral(self) -> bool {
        !matches!(self, SpeedControllerForm::P)
    }
}

/// Anti-windup of the integral of [`SpeedController`]. It acts only when an `output_limit` is set,
/// and only in the forms with an integral.
///
/// Notation of one step: `dI = (T/TI) e`, `rest = P - Km mae/g + m2e/g` (`P = -Kw wm` for `Ip`,
/// `Kw e` for `Pi`), `u = I + rest` (unlimited), output `clamp(u, -limit, limit)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AntiWindup<F> {
    /// The integral always integrates: `I[k] = I[k-1] + dI`. Only the output is clamped.
    None,
    /// Conditional integration (clamping): the integral advances only as far as the limit and never
    /// against the error. With `I' = I[k-1] + dI`: if `dI > 0` and `I' + rest > limit`, then
    /// `I[k] = max(I[k-1], limit - rest)`; if `dI < 0` and `I' + rest < -limit`, then
    /// `I[k] = min(I[k-1], -limit - rest)`; otherwise `I[k] = I'`. So the integral is frozen while
    /// the output is saturated in the direction of the error, and a single large increment stops
    /// exactly at the limit (a plain skip would deadlock when one increment exceeds the limit).
    /// `u` and the breakdown use `I[k]`.
    Clamp,
    /// Back-calculation: the output uses `I = I[k-1] + dI` as without anti-windup; after the output
    /// the stored integral is corrected by the part the limit cut off:
    /// `I[k] = I + gain * (output - u)`. `gain` in `[0, 1]`: `1` sets the integral so that the
    /// unlimited output equals the limit exactly, `0` is the same as `None`.
    BackCalculation {
        /// Fraction of the cut-off output removed from the integral per sample, in `[0, 1]`.
        gain: F,
    },
}

/// Parameters of [`SpeedController`]. All gains are in **controller units** (the unit of the
/// controller's output `u`, e.g. volts or per-unit torque; the cascade converts by its
/// `output_gain` `g`, torque per controller unit). For the paper's per-unit designs `g = 1` and
/// the controller units are per-unit torque.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedControllerParams<F> {
    /// Where the proportional gain acts (default `Ip`).
    pub form: SpeedControllerForm,
    /// `T/TI`, sampling time over the integral time: controller units per per-unit speed error and
    /// sample (`>= 0`, finite; `0` means no integral action). Must be `0` for the `P` form.
    pub t_over_ti: F,
    /// `Kw`, speed gain: controller units per per-unit speed (`>= 0`, finite); on `-wm` in the `Ip`
    /// form, on the error `wR - wm` in the `Pi` and `P` forms.
    pub kw: F,
    /// `Km`, acceleration-torque feedback gain (dimensionless; `>= 0`, finite; `0` is structure A).
    /// It multiplies the estimate already converted to controller units, `mae/g`.
    pub km: F,
    /// Symmetric output limit `|u| <= limit` in controller units (`> 0`, finite), or `None` (no
    /// limit: the step is then exactly linear). Formerly `torque_limit` (the same thing when
    /// `g = 1`).
    pub output_limit: Option<F>,
    /// How the integral behaves while the output is limited (ignored without `output_limit` and in
    /// the `P` form, which has no integral).
    pub anti_windup: AntiWindup<F>,
}

/// Speed controller, one of three forms ([`SpeedControllerForm`]), in controller units. With
/// `e = wR[k] - wm[k]` and the estimates converted by the cascade (`mae/g`, `m2e/g`):
///
/// ```text
/// Ip:  I[k] = I[k-1] + (T/TI) e     u = I[k] - Kw wm[k] - Km mae/g + m2e/g + ff
/// Pi:  I[k] = I[k-1] + (T/TI) e     u = I[k] + Kw e     - Km mae/g + m2e/g + ff
/// P:   (no integral)                u =        Kw e     - Km mae/g + m2e/g + ff
/// ```
///
/// `ff` is a further feedforward in controller units (`0` in the paper's structures); with
/// `hold_integral` the integral keeps `I[k] = I[k-1]`.
///
/// The integral is updated **before** the output with the current error. The output is then
/// limited to `|u| <= output_limit`, with the anti-windup of [`AntiWindup`]. Positive output drives
/// towards positive speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedController<F> {
    /// See [`SpeedControllerParams::form`].
    pub form: SpeedControllerForm,
    /// See [`SpeedControllerParams::t_over_ti`].
    pub t_over_ti: F,
    /// See [`SpeedControllerParams::kw`].
    pub kw: F,
    /// See [`SpeedControllerParams::km`].
    pub km: F,
    /// See [`SpeedControllerParams::output_limit`].
    pub output_limit: Option<F>,
    /// See [`SpeedControllerParams::anti_windup`].
    pub anti_windup: AntiWindup<F>,
}

/// State of [`SpeedController`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SpeedControllerState<F> {
    /// `I[k-1]`, the integral part (controller units; stays 0 in the `P` form).
    pub integral: F,
}

/// Input of [`SpeedController::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SpeedControllerInput<F> {
    /// `wR[k]`, speed reference (per-unit).
    pub speed_ref: F,
    /// `wm[k]`, measured speed (per-unit).
    pub speed_meas: F,
    /// `mae[k]/g`, the estimated acceleration torque in controller units (`0` without an
    /// estimator).
    pub accel_torque: F,
    /// `m2e[k]/g`, the estimated disturbance torque fed forward, in controller units (`0` without
    /// a DOB).
    pub disturbance: F,
    /// Further torque fed forward before the limit, in controller units (friction compensation,
    /// reference feedforward, dither; `0` without).
    pub feedforward: F,
    /// `true`: the integral is held at `I[k-1]` this sample (not advanced, no anti-windup
    /// correction); a hunting measure near the target.
    pub hold_integral: bool,
}

/// Breakdown of one step of [`SpeedController`]: `unlimited = integral + proportional +
/// acceleration + disturbance + feedforward` (without the integral in the `P` form),
/// `output = clamp(unlimited)`.
/// All in controller units.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SpeedControllerOutput<F> {
    /// `I[k]` as used in the output (`0` in the `P` form).
    pub integral: F,
    /// `-Kw wm[k]` (`Ip`) or `Kw (wR[k] - wm[k])` (`Pi`, `P`).
    pub proportional: F,
    /// `-Km mae[k]/g`.
    pub acceleration: F,
    /// `+m2e[k]/g`.
    pub disturbance: F,
    /// The further feedforward of the input.
    pub feedforward: F,
    /// The sum before the limit.
    pub unlimited: F,
    /// `u[k]`, the limited output (equal to `unlimited` without a limit).
    pub output: F,
    /// `true` when the limit cut the output (`|unlimited| > limit`).
    pub saturated: bool,
}

impl<F: Real> SpeedController<F> {
    /// Validated constructor.
    pub fn try_new(params: SpeedControllerParams<F>) -> Result<Self, Error> {
        let s = Self {
            form: params.form,
            t_over_ti: params.t_over_ti,
            kw: params.kw,
            km: params.km,
            output_limit: params.output_limit,
            anti_windup: params.anti_windup,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> SpeedControllerParams<F> {
        SpeedControllerParams {
            form: self.form,
            t_over_ti: self.t_over_ti,
            kw: self.kw,
            km: self.km,
            output_limit: self.output_limit,
            anti_windup: self.anti_windup,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.t_over_ti, Param::TOverTi)?;
        if !self.form.has_integral() && self.t_over_ti != F::ZERO {
            return Err(Error::Inconsistent(Param::TOverTi));
        }
        non_negative(self.kw, Param::Kw)?;
        non_negative(self.km, Param::Km)?;
        if let Some(limit) = self.output_limit {
            positive(limit, Param::OutputLimit)?;
        }
        if let AntiWindup::BackCalculation { gain } = self.anti_windup {
            let g = finite(gain, Param::AntiWindupGain)?;
            if !(g >= F::ZERO && g <= F::ONE) {
                return Err(Error::OutOfRange(Param::AntiWindupGain));
            }
        }
        Ok(())
    }

    /// One step at sample `k`: updates the integral with the current error, then forms the output.
    #[inline(always)]
    pub fn update(
        &self,
        state: &mut SpeedControllerState<F>,
        input: SpeedControllerInput<F>,
    ) -> SpeedControllerOutput<F> {
        // The form only decides the integral increment and the proportional term; the rest is one
        // code path. Inlined into the cascade's step, so the input and the breakdown stay in
        // registers (as a call, the 8-byte loads of fields stored as 4-byte values defeat store
        // forwarding: measured 2x slower steps on x86).
        let (has_integral, increment, proportional) = match self.form {
            SpeedControllerForm::Ip => (
                true,
                self.t_over_ti * (input.speed_ref - input.speed_meas),
                -(self.kw * input.speed_meas),
            ),
            SpeedControllerForm::Pi => {
                let error = input.speed_ref - input.speed_meas;
                (true, self.t_over_ti * error, self.kw * error)
            }
            SpeedControllerForm::P => (
                false,
                F::ZERO,
                self.kw * (input.speed_ref - input.speed_meas),
            ),
        };
        let acceleration = -(self.km * input.accel_torque);
        let disturbance = input.disturbance;
        let feedforward = input.feedforward;
        // `-((-x) - ff)` is bitwise `x` when `ff = +0` (`x + 0` would turn `-0` into `+0`).
        let rest = -((-(proportional + acceleration + disturbance)) - feedforward);
        let hold = input.hold_integral;
        let increment = if hold { F::ZERO } else { increment };
        let (mut integral, mut unlimited) = if has_integral {
            let integral = if hold {
                state.integral
            } else {
                state.integral + increment
            };
            (integral, integral + rest)
        } else {
            (F::ZERO, rest)
        };
        // Payloads are read only for the variant present and replaced by 0 otherwise, so the
        // optimizer never speculates arithmetic on uninitialized (possibly subnormal) bytes.
        let (limited, limit) = match self.output_limit {
            Some(limit) => (true, limit),
            None => (false, F::ZERO),
        };
        let (back_calculation, back_gain) = match self.anti_windup {
            AntiWindup::BackCalculation { gain } => (true, gain),
            _ => (false, F::ZERO),
        };
        if !limited {
            // No branch on values: the step is exactly linear.
            if has_integral {
                state.integral = integral;
            }
            return SpeedControllerOutput {
                integral,
                proportional,
                acceleration,
                disturbance,
                feedforward,
                unlimited,
                output: unlimited,
                saturated: false,
            };
        }
        if has_integral && let AntiWindup::Clamp = self.anti_windup {
            // Advance the integral at most up to the limit, never back against the error. A
            // non-finite increment is never cut: it must reach the output.
            let zero = F::ZERO;
            if increment.is_finite() {
                if increment > zero && unlimited > limit {
                    let room = limit - rest;
                    integral = if room > state.integral {
                        room
                    } else {
                        state.integral
                    };
                    unlimited = integral + rest;
                } else if increment < zero && unlimited < -limit {
                    let room = -limit - rest;
                    integral = if room < state.integral {
                        room
                    } else {
                        state.integral
                    };
                    unlimited = integral + rest;
                }
            }
        }
        // A non-finite value is passed through (never clamped to a finite one) so the caller sees it.
        let (output, saturated) = if !unlimited.is_finite() {
            (unlimited, false)
        } else if unlimited > limit {
            (limit, true)
        } else if unlimited < -limit {
            (-limit, true)
        } else {
            (unlimited, false)
        };
        if has_integral && !hold {
            state.integral = if back_calculation {
                integral + back_gain * (output - unlimited)
            } else {
                integral
            };
        }
        SpeedControllerOutput {
            integral,
            proportional,
            acceleration,
            disturbance,
            feedforward,
            unlimited,
            output,
            saturated,
        }
    }
}
