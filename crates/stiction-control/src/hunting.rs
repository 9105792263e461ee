//! Measures against hunting at rest (integral action with `mS > mC`): integrator freeze or dead
//! band near the target, and impulsive ("knock") control.

// `!(x > y)` is true for NaN, so each check written this way also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{finite, non_negative, positive};
use crate::friction::sign;
use crate::{Error, Param, Real};

/// Largest `max_pulse_samples` and `rest_samples` of a [`Knock`].
pub const MAX_KNOCK_SAMPLES: u32 = 1000;

/// Parameters of [`IntegratorFreeze`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorFreezeParams<F> {
    /// `ab`, the target band (per-unit position, `> 0`).
    pub band: F,
    /// `false`: freeze only the integral inside the band. `true` (dead band): the position error
    /// inside the band also counts as zero for the position controller.
    pub dead_band: bool,
}

/// Integrator freeze near the target (position mode): while `|aR[k] - am[k]| <= ab` the speed
/// controller's integral is held (not advanced), so a drive stuck inside the band is not pushed
/// through breakaway by a slowly growing integral, the mechanism of hunting. With `dead_band` the
/// position error inside the band is also replaced by zero (matters for the `pi` and `p` forms,
/// whose proportional part sees the error; the `i-p` form sees it only through the integral).
/// A drive that sticks outside the band still hunts; the band must cover the distance it slips.
/// Stateless.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorFreeze<F> {
    /// See [`IntegratorFreezeParams::band`].
    pub band: F,
    /// See [`IntegratorFreezeParams::dead_band`].
    pub dead_band: bool,
}

impl<F: Real> IntegratorFreeze<F> {
    /// Validated constructor.
    pub fn try_new(params: IntegratorFreezeParams<F>) -> Result<Self, Error> {
        let s = Self {
            band: params.band,
            dead_band: params.dead_band,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> IntegratorFreezeParams<F> {
        IntegratorFreezeParams {
            band: self.band,
            dead_band: self.dead_band,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.band, Param::HuntingBand).map(|_| ())
    }

    /// `true` when the integral is held at this position error `aR[k] - am[k]` (per-unit).
    #[inline]
    pub fn update(&self, position_error: F) -> bool {
        position_error.abs() <= self.band
    }
}

/// Parameters of [`Knock`]. Per-unit torque, speed and position; times in s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnockParams<F> {
    /// `ab`, the target band (per-unit position, `> 0`): at rest within it, no pulse.
    pub band: F,
    /// `az`, the knock zone (per-unit position, `> band`): the knock controller acts only at rest
    /// within `|aR - am| <= az`; beyond it the cascade acts as without the measure.
    pub zone: F,
    /// `mC`, the Coulomb torque the pulse is computed for (per-unit torque, `> 0`).
    pub coulomb: F,
    /// `mS`, the breakaway torque the pulse must exceed (per-unit torque, `>= coulomb`).
    pub breakaway: F,
    /// `TM TB` (s², `> 0`): `TB a = integral of w`, `TM dw/dt = m`.
    pub tm_tb: F,
    /// `T`, the sampling time (s, `> 0`).
    pub sample_time: F,
    /// `Tei`, the current-loop lag (s, `>= 0`): a pulse of `n` samples reaches
    /// `1 - exp(-n T/Tei)` of its amplitude.
    pub current_lag: F,
    /// `Pmax`, the largest pulse amplitude (per-unit torque, `> breakaway`).
    pub max_amplitude: F,
    /// Longest pulse in samples (`1..=1000`).
    pub max_pulse_samples: u32,
    /// Samples the measured speed must stay within `rest_speed` before the drive counts as at rest
    /// (`1..=1000`).
    pub rest_samples: u32,
    /// `|wm| <= rest_speed` counts as at rest (per-unit speed, `>= 0`; `0`: the encoder did not
    /// move).
    pub rest_speed: F,
}

/// Impulsive ("knock") control (Armstrong-Helouvry et al. 1994, sec. 5.3; Yang and Tomizuka
/// 1988): once the drive rests within the zone `|e| <= az` of its target but outside the band
/// `|e| > ab` (`e = aR - am`), the cascade's output is replaced by a torque pulse towards the
/// target, of `n` samples and amplitude `P`, computed to move the remaining distance `d = |e|`; the
/// output is then zero (the integral held) until the drive rests again, and the next pulse is
/// computed from the new error. At rest within the band the output stays zero: no integral winds
/// up, nothing hunts. Leaving the zone (a new target) hands back to the cascade, its integral as
/// it was.
///
/// The pulse ([`Knock::pulse`]): the drive at rest, Coulomb friction `mC`, no load, the torque
/// through the current lag `Tei`; its distance ([`Knock::distance`]) is solved for the amplitude
/// at the fewest samples that reach. A Stribeck or viscous friction brakes harder than `mC`, so
/// a pulse falls short rather than overshoots and the next one finishes the move.
///
/// Assumes no load torque near the target beyond what static friction holds (the output between
/// pulses is zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knock<F> {
    /// See [`KnockParams::band`].
    pub band: F,
    /// See [`KnockParams::zone`].
    pub zone: F,
    /// See [`KnockParams::coulomb`].
    pub coulomb: F,
    /// See [`KnockParams::breakaway`].
    pub breakaway: F,
    /// See [`KnockParams::tm_tb`].
    pub tm_tb: F,
    /// See [`KnockParams::sample_time`].
    pub sample_time: F,
    /// See [`KnockParams::current_lag`].
    pub current_lag: F,
    /// See [`KnockParams::max_amplitude`].
    pub max_amplitude: F,
    /// See [`KnockParams::max_pulse_samples`].
    pub max_pulse_samples: u32,
    /// See [`KnockParams::rest_samples`].
    pub rest_samples: u32,
    /// See [`KnockParams::rest_speed`].
    pub rest_speed: F,
}

/// Phase of a [`Knock`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum KnockPhase {
    /// The cascade acts (outside the zone, or not yet at rest in it).
    #[default]
    Track,
    /// A pulse is being applied.
    Pulse,
    /// Output zero, integral held, waiting for rest (after a pulse, or settled in the band).
    Wait,
}

/// State of [`Knock`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KnockState<F> {
    /// The current phase.
    pub phase: KnockPhase,
    /// Pulse samples still to apply, this one included (in `Pulse`).
    pub remaining: u32,
    /// The signed pulse amplitude (per-unit torque; in `Pulse`).
    pub amplitude: F,
    /// Consecutive samples at rest (saturates at `rest_samples`).
    pub rest_count: u32,
    /// The position error a pulse decision was last taken for, while at rest (a new decision is
    /// taken only when it changes, so a drive resting at the knock's resolution costs nothing).
    pub decided_error: F,
    /// `true` when `decided_error` holds a decision of the current rest.
    pub decided: bool,
}

/// Input of [`Knock::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KnockInput<F> {
    /// `e[k] = aR[k] - am[k]` (per-unit position).
    pub position_error: F,
    /// `wm[k]` (per-unit speed).
    pub speed: F,
}

/// Output of [`Knock::update`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KnockOutput<F> {
    /// `true`: the torque reference is `torque` (the cascade's output is replaced and its
    /// integral held); `false`: the cascade acts.
    pub active: bool,
    /// The torque reference while active (per-unit torque; the pulse, or 0).
    pub torque: F,
}

impl<F: Real> Knock<F> {
    /// Validated constructor.
    pub fn try_new(params: KnockParams<F>) -> Result<Self, Error> {
        let s = Self {
            band: params.band,
            zone: params.zone,
            coulomb: params.coulomb,
            breakaway: params.breakaway,
            tm_tb: params.tm_tb,
            sample_time: params.sample_time,
            current_lag: params.current_lag,
            max_amplitude: params.max_amplitude,
            max_pulse_samples: params.max_pulse_samples,
            rest_samples: params.rest_samples,
            rest_speed: params.rest_speed,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> KnockParams<F> {
        KnockParams {
            band: self.band,
            zone: self.zone,
            coulomb: self.coulomb,
            breakaway: self.breakaway,
            tm_tb: self.tm_tb,
            sample_time: self.sample_time,
            current_lag: self.current_lag,
            max_amplitude: self.max_amplitude,
            max_pulse_samples: self.max_pulse_samples,
            rest_samples: self.rest_samples,
            rest_speed: self.rest_speed,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.band, Param::HuntingBand)?;
        finite(self.zone, Param::KnockZone)?;
        if !(self.zone > self.band) {
            return Err(Error::OutOfRange(Param::KnockZone));
        }
        positive(self.coulomb, Param::CurveCoulomb)?;
        finite(self.breakaway, Param::CurveBreakaway)?;
        if !(self.breakaway >= self.coulomb) {
            return Err(Error::OutOfRange(Param::CurveBreakaway));
        }
        positive(self.tm_tb, Param::KnockInertia)?;
        positive(self.sample_time, Param::SampleTime)?;
        non_negative(self.current_lag, Param::KnockCurrentLag)?;
        finite(self.max_amplitude, Param::KnockMaxAmplitude)?;
        if !(self.max_amplitude > self.breakaway) {
            return Err(Error::OutOfRange(Param::KnockMaxAmplitude));
        }
        if !(1..=MAX_KNOCK_SAMPLES).contains(&self.max_pulse_samples) {
            return Err(Error::OutOfRange(Param::KnockMaxPulseSamples));
        }
        if !(1..=MAX_KNOCK_SAMPLES).contains(&self.rest_samples) {
            return Err(Error::OutOfRange(Param::KnockRestSamples));
        }
        non_negative(self.rest_speed, Param::KnockRestSpeed)?;
        Ok(())
    }

    /// The distance (per-unit position) a pulse of amplitude `P` (per-unit torque) over `tau`
    /// (s) moves the drive from rest, Coulomb friction `mC`, the torque through the current
    /// lag: `m(t) = P (1 - exp(-t/Tei))` during the pulse, then decaying with `Tei`. The drive
    /// breaks away when `m` reaches `mS` (at `t0 = -Tei ln(1 - mS/P)`), slides against `mC` and
    /// stops when its speed returns to 0; every phase is integrated in closed form, the stop
    /// time by Newton's method on a concave function from the right (monotone, iterated to
    /// convergence: at most 5 iterations with the default friction, up to about 30 when the stop
    /// follows the pulse within a small fraction of `Tei`).
    /// `0` when the lagged pulse never exceeds `mS`. With `Tei = 0`:
    /// `d = (P - mC) P tau^2 / (2 TM TB mC)`.
    pub fn distance(&self, amplitude: F, duration: F) -> F {
        let (p, tau) = (amplitude, duration);
        let (mc, ms, lag) = (self.coulomb, self.breakaway, self.current_lag);
        let (zero, two) = (F::ZERO, F::from_f64(2.0));
        let tm = self.tm_tb; // TM TB: the position integral below is divided by TB at the end
        if !(p > ms) {
            return zero;
        }
        if !(lag > zero) {
            return (p - mc) * p * tau * tau / (two * tm * mc);
        }
        let e_tau = (-(tau / lag)).exp();
        let r = p * (F::ONE - e_tau);
        if !(r > ms) {
            return zero;
        }
        let e0 = F::ONE - ms / p;
        let t0 = -(lag * e0.ln());
        let u = tau - t0;
        // Speed times TM (torque s) and position times TM TB over the pulse.
        let w1 = (p - mc) * u + p * lag * (e_tau - e0);
        let x1 = (p - mc) * u * u / two + p * lag * (lag * (e0 - e_tau) - u * e0);
        // h(s) = TM w1 + r Tei (1 - exp(-s/Tei)) - mC s = 0, the stop after the pulse. Iterated
        // until the step is at rounding level, not a fixed count: when the stop comes soon after
        // the pulse (r near mC: mS = mC and a weak pulse) h is nearly quadratic there and each
        // step from the start near Tei only about halves sigma (4 iterations left such distances
        // wrong, even negative). Measured at most 29 iterations, for a pulse one rounding above
        // the breaking amplitude in f64; 64 bounds the time.
        let tol = F::from_f64(4.0) * F::EPSILON;
        let mut sigma = (w1 + r * lag) / mc;
        for _ in 0..64 {
            let e = (-(sigma / lag)).exp();
            let h = w1 + r * lag * (F::ONE - e) - mc * sigma;
            let dh = r * e - mc;
            if !(dh < zero) {
                break;
            }
            // Positive right of the root; at rounding level (or NaN) the iteration has converged.
            let step = h / dh;
            if !(step > tol * sigma) {
                break;
            }
            sigma = sigma - step;
        }
        let e = (-(sigma / lag)).exp();
        let x2 = w1 * sigma + r * lag * (sigma - lag * (F::ONE - e)) - mc * sigma * sigma / two;
        (x1 + x2) / tm
    }

    /// The pulse `(n samples, amplitude P)` that moves `distance` (per-unit position, `> 0`) by
    /// [`Knock::distance`]: the fewest samples `n` whose pulse at `Pmax` reaches it (`n = 1, 2, ...`
    /// from the lag-free estimate `tau_min = sqrt(2 TM TB mC d / (Pmax (Pmax - mC)))`, which
    /// moves at least as far), then `P` in `(mS / (1 - exp(-n T/Tei)), Pmax]` by the Illinois
    /// method (at most 30 iterations, to 1e-6 of the distance). When no amplitude moves it that
    /// closely (with `mS > mC` the distance jumps at the breaking amplitude from 0 to what the
    /// weakest breaking pulse moves, so shorter distances are out of reach), the weakest pulse
    /// found that moves at least as far. When even `max_pulse_samples` at `Pmax` falls short,
    /// that pulse (the next one finishes the move). `None` only for a non-finite result.
    pub fn pulse(&self, distance: F) -> Option<(u32, F)> {
        let mc = self.coulomb;
        let two = F::from_f64(2.0);
        let pmax = self.max_amplitude;
        let t = self.sample_time;
        let tau_min = (two * self.tm_tb * mc * distance / (pmax * (pmax - mc))).sqrt();
        // Saturating cast: NaN -> 0, huge -> u32::MAX; clamped below.
        let ratio = (tau_min / t).to_f64();
        let mut n = ratio as u32;
        if (n as f64) < ratio {
            n = n.saturating_add(1);
        }
        let mut n = n.clamp(1, self.max_pulse_samples);
        let tau_of = |n: u32| F::from_f64(n as f64) * t;
        while n < self.max_pulse_samples && self.distance(pmax, tau_of(n)) < distance {
            n += 1;
        }
        let tau = tau_of(n);
        let f = |p: F| self.distance(p, tau) - distance;
        let (mut lo, mut hi) = (self.breaking_amplitude(tau), pmax);
        let (mut f_lo, mut f_hi) = (-distance, f(hi));
        if !(f_hi > F::ZERO) {
            return pmax.is_finite().then_some((n, pmax));
        }
        let tol = F::from_f64(1e-6) * distance;
        let mut p = hi;
        let mut converged = false;
        // Illinois: regula falsi that halves the retained end's value when it is kept twice.
        let mut side = 0i8;
        for _ in 0..30 {
            p = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
            let fp = f(p);
            if !(fp.abs() > tol) {
                converged = true;
                break;
            }
            if fp > F::ZERO {
                hi = p;
                f_hi = fp;
                if side == 1 {
                    f_lo = f_lo / two;
                }
                side = 1;
            } else {
                lo = p;
                f_lo = fp;
                if side == -1 {
                    f_hi = f_hi / two;
                }
                side = -1;
            }
        }
        // Out of reach (below the jump) the iterates creep down to the breaking amplitude and
        // the last may equal it: a pulse that does not break away, repeated at every rest. The
        // upper end of the bracket always moves at least `distance`.
        if !converged {
            p = hi;
        }
        p.is_finite().then_some((n, p))
    }

    /// `mS / (1 - exp(-tau/Tei))`: the smallest amplitude whose lagged pulse over `tau` reaches
    /// the breakaway torque (`mS` without lag).
    pub fn breaking_amplitude(&self, duration: F) -> F {
        if self.current_lag > F::ZERO {
            self.breakaway / (F::ONE - (-(duration / self.current_lag)).exp())
        } else {
            self.breakaway
        }
    }

    /// One step.
    #[inline]
    pub fn update(&self, state: &mut KnockState<F>, input: KnockInput<F>) -> KnockOutput<F> {
        let at_rest = input.speed.abs() <= self.rest_speed;
        if at_rest {
            if state.rest_count < self.rest_samples {
                state.rest_count += 1;
            }
        } else {
            state.rest_count = 0;
            state.decided = false;
        }
        let active = |torque| KnockOutput {
            active: true,
            torque,
        };
        if state.phase == KnockPhase::Pulse {
            // `remaining` counts the samples after this one; 0 ends the pulse with this sample.
            state.remaining = state.remaining.saturating_sub(1);
            if state.remaining == 0 {
                state.phase = KnockPhase::Wait;
                state.rest_count = 0;
                state.decided = false;
            }
            return active(state.amplitude);
        }
        let e = input.position_error;
        let d = e.abs();
        if !(d <= self.zone) {
            state.phase = KnockPhase::Track;
            return KnockOutput::default();
        }
        let rested = state.rest_count >= self.rest_samples;
        if !rested {
            return match state.phase {
                KnockPhase::Wait => active(F::ZERO),
                _ => KnockOutput::default(),
            };
        }
        // At rest within the zone: the knock controller has the drive.
        if d > self.band && !(state.decided && state.decided_error == e) {
            state.decided = true;
            state.decided_error = e;
            if let Some((n, p)) = self.pulse(d) {
                state.phase = KnockPhase::Pulse;
                state.amplitude = sign(e) * p;
                // This sample is the pulse's first.
                state.remaining = n - 1;
                if state.remaining == 0 {
                    state.phase = KnockPhase::Wait;
                    state.rest_count = 0;
                    state.decided = false;
                }
                return active(state.amplitude);
            }
        }
        state.phase = KnockPhase::Wait;
        active(F::ZERO)
    }
}

/// A measure against hunting, for [`crate::CompensatedCascade`] in position mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HuntingMeasure<F> {
    /// Integrator freeze or dead band.
    Freeze(IntegratorFreeze<F>),
    /// Impulsive control.
    Knock(Knock<F>),
}

impl<F: Real> HuntingMeasure<F> {
    /// Check the coefficients of the variant.
    pub fn validate(&self) -> Result<(), Error> {
        match self {
            HuntingMeasure::Freeze(f) => f.validate(),
            HuntingMeasure::Knock(k) => k.validate(),
        }
    }
}
