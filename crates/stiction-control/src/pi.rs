//! Position P controller, speed by differencing (eq. 1), and the modified PI speed controller.

use crate::error::{finite, non_negative, positive};
use crate::{Error, Param, Real};

/// Position P controller: `wR[k] = Ka * (aR[k] - am[k])`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionP<F> {
    /// `Ka`, per-unit speed per per-unit position (`> 0`, finite).
    pub ka: F,
}

impl<F: Real> PositionP<F> {
    /// Validated constructor.
    pub fn try_new(ka: F) -> Result<Self, Error> {
        let s = Self { ka };
        s.validate()?;
        Ok(s)
    }

    /// Check the coefficients (`ka` finite and `> 0`).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.ka, Param::Ka).map(|_| ())
    }

    /// Speed reference `wR[k]` (positive: towards increasing position) from the position reference
    /// `aR[k]` and the measured position `am[k]`.
    #[inline]
    pub fn update(&self, reference: F, measured: F) -> F {
        self.ka * (reference - measured)
    }
}

/// Speed by differencing the position, eq. (1): `wm[k] = (TB/T) * (am[k] - am[k-1])`.
///
/// Convention: `am[-1] = am[0]`, so `wm[0] = 0` (the first sample primes the state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedDifferentiator<F> {
    /// `TB/T`, the position base time over the sampling time (`> 0`, finite).
    pub tb_over_t: F,
}

/// State of [`SpeedDifferentiator`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DifferentiatorState<F> {
    /// `am[k-1]`, the previous measured position (per-unit; an absolute position).
    pub previous: F,
    /// `false` until the first sample has been seen (then `previous` is meaningful).
    pub primed: bool,
}

impl<F: Real> SpeedDifferentiator<F> {
    /// Validated constructor.
    pub fn try_new(tb_over_t: F) -> Result<Self, Error> {
        let s = Self { tb_over_t };
        s.validate()?;
        Ok(s)
    }

    /// Check the coefficients (`tb_over_t` finite and `> 0`).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.tb_over_t, Param::TbOverT).map(|_| ())
    }

    /// Measured speed `wm[k]` (per-unit, positive for increasing position).
    #[inline]
    pub fn update(&self, state: &mut DifferentiatorState<F>, position: F) -> F {
        if !state.primed {
            // am[-1] = am[0]: the drive has rested at its first measured position.
            state.previous = position;
            state.primed = true;
        }
        let speed = self.tb_over_t * (position - state.previous);
        state.previous = position;
        speed
    }
}

/// Anti-windup of the integral of [`ModifiedPi`]. It acts only when a `torque_limit` is set.
///
/// Notation of one step: `e = wR[k] - wm[k]`, `dI = (T/TI) * e`, `rest = -Kw*wm - Km*mae + m2e`,
/// `u = I + rest` (unlimited), `m1R = clamp(u, -limit, limit)`.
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
    /// `I[k] = I + gain * (m1R[k] - u[k])`. `gain` in `[0, 1]`: `1` sets the integral so that the
    /// unlimited output equals the limit exactly, `0` is the same as `None`.
    BackCalculation {
        /// Fraction of the cut-off torque removed from the integral per sample, in `[0, 1]`.
        gain: F,
    },
}

/// Modified PI speed controller (integral on the error, proportional on the feedback):
///
/// ```text
/// I[k]   = I[k-1] + (T/TI) * (wR[k] - wm[k])          (updated before the output)
/// m1R[k] = I[k] - Kw*wm[k] - Km*mae[k] + m2e[k]        (then limited to |m1R| <= torque_limit)
/// ```
///
/// Torque is positive in the direction of positive speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModifiedPi<F> {
    /// `T/TI`, sampling time over the integral time (per-unit torque per per-unit speed error and
    /// sample; `>= 0`, finite; `0` means no integral action).
    pub t_over_ti: F,
    /// `Kw`, speed feedback gain (per-unit torque per per-unit speed; `>= 0`, finite).
    pub kw: F,
    /// `Km`, acceleration-torque feedback gain (dimensionless; `>= 0`, finite; `0` is structure A).
    pub km: F,
    /// Symmetric torque limit `|m1R| <= limit` (per-unit; `> 0`, finite), or `None` (no limit: the
    /// step is then exactly linear).
    pub torque_limit: Option<F>,
    /// How the integral behaves while the output is limited (ignored without `torque_limit`).
    pub anti_windup: AntiWindup<F>,
}

/// State of [`ModifiedPi`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PiState<F> {
    /// `I[k-1]`, the integral part (per-unit torque).
    pub integral: F,
}

/// Input of [`ModifiedPi::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PiInput<F> {
    /// `wR[k]`, speed reference (per-unit).
    pub speed_ref: F,
    /// `wm[k]`, measured speed (per-unit).
    pub speed_meas: F,
    /// `mae[k]`, estimated acceleration torque (per-unit; `0` without an estimator).
    pub accel_torque: F,
    /// `m2e[k]`, estimated disturbance torque fed forward (per-unit; `0` without a DOB).
    pub disturbance: F,
}

/// Breakdown of one step of [`ModifiedPi`]: `unlimited = integral + proportional + acceleration +
/// disturbance`, `output = clamp(unlimited)`. All per-unit torque.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PiOutput<F> {
    /// `I[k]` as used in the output.
    pub integral: F,
    /// `-Kw * wm[k]`.
    pub proportional: F,
    /// `-Km * mae[k]`.
    pub acceleration: F,
    /// `+m2e[k]`.
    pub disturbance: F,
    /// The sum before the limit.
    pub unlimited: F,
    /// `m1R[k]`, the limited torque reference (equal to `unlimited` without a limit).
    pub output: F,
    /// `true` when the limit cut the output (`|unlimited| > limit`).
    pub saturated: bool,
}

impl<F: Real> ModifiedPi<F> {
    /// Validated constructor.
    pub fn try_new(
        t_over_ti: F,
        kw: F,
        km: F,
        torque_limit: Option<F>,
        anti_windup: AntiWindup<F>,
    ) -> Result<Self, Error> {
        let s = Self {
            t_over_ti,
            kw,
            km,
            torque_limit,
            anti_windup,
        };
        s.validate()?;
        Ok(s)
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.t_over_ti, Param::TOverTi)?;
        non_negative(self.kw, Param::Kw)?;
        non_negative(self.km, Param::Km)?;
        if let Some(limit) = self.torque_limit {
            positive(limit, Param::TorqueLimit)?;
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
    #[inline]
    pub fn update(&self, state: &mut PiState<F>, input: PiInput<F>) -> PiOutput<F> {
        let increment = self.t_over_ti * (input.speed_ref - input.speed_meas);
        let proportional = -(self.kw * input.speed_meas);
        let acceleration = -(self.km * input.accel_torque);
        let disturbance = input.disturbance;
        let rest = proportional + acceleration + disturbance;
        let mut integral = state.integral + increment;
        let mut unlimited = integral + rest;
        // Payloads are read only for the variant present and replaced by 0 otherwise, so the
        // optimizer never speculates arithmetic on uninitialized (possibly subnormal) bytes.
        let (limited, limit) = match self.torque_limit {
            Some(limit) => (true, limit),
            None => (false, F::ZERO),
        };
        let (back_calculation, back_gain) = match self.anti_windup {
            AntiWindup::BackCalculation { gain } => (true, gain),
            _ => (false, F::ZERO),
        };
        if !limited {
            // No branch on values: the step is exactly linear.
            state.integral = integral;
            return PiOutput {
                integral,
                proportional,
                acceleration,
                disturbance,
                unlimited,
                output: unlimited,
                saturated: false,
            };
        }
        if let AntiWindup::Clamp = self.anti_windup {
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
        state.integral = if back_calculation {
            integral + back_gain * (output - unlimited)
        } else {
            integral
        };
        PiOutput {
            integral,
            proportional,
            acceleration,
            disturbance,
            unlimited,
            output,
            saturated,
        }
    }
}
