//! The cascade: structures A, B and C in speed or position mode, one call per sample.

use crate::error::positive;
use crate::{
    AccelerationEstimator, AccelerationEstimatorInput, AccelerationEstimatorState,
    DisturbanceObserver, DisturbanceObserverState, Error, Param, PositionP, PositionPInput,
    PositionPState, Real, SpeedController, SpeedControllerInput, SpeedControllerOutput,
    SpeedControllerState, SpeedDifferentiator, SpeedDifferentiatorState,
};

/// Outer loop of the cascade.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode<F> {
    /// Speed control: the cascade reference is the speed reference `wR` (per-unit).
    Speed,
    /// Position control: the cascade reference is the position reference `aR` (per-unit), and the
    /// P controller forms `wR[k] = Ka (aR[k] - am[k])`.
    Position(PositionP<F>),
}

/// Parameters of [`Cascade`]: the validated parts and the output gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeParams<F> {
    /// Speed or position mode.
    pub mode: Mode<F>,
    /// Speed measurement: eq. (1), optionally after a FIR filter on the position.
    pub differentiator: SpeedDifferentiator<F>,
    /// Speed controller (form `Ip`, `Pi` or `P`; `km`, output limit and anti-windup), in
    /// controller units.
    pub speed_controller: SpeedController<F>,
    /// Acceleration-torque estimator of structure B (`None`: `speed_controller.km` must be 0).
    pub estimator: Option<AccelerationEstimator<F>>,
    /// Disturbance observer of structure C.
    pub dob: Option<DisturbanceObserver<F>>,
    /// `g`, per-unit torque per controller unit (`> 0`, finite, with a finite reciprocal): the
    /// torque reference is `m1R = g (u + injected)`. `1` for the paper's per-unit designs (the
    /// controller units are then per-unit torque, and the arithmetic is that of a cascade without
    /// the gain, bit for bit).
    pub output_gain: F,
}

/// The control structures of `docs/MODEL.md` composed into one sampled controller:
/// A (`estimator: None`, `dob: None`, `km = 0`), B (`estimator: Some`, `km > 0`) and C
/// (`dob: Some`); B and C may be combined.
///
/// The public fields are the validated parts, to read (the design crate analyses them); build a
/// changed cascade with [`Cascade::try_new`] (e.g. from [`Cascade::params`]). The output gain is
/// private because the step uses its precomputed reciprocal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cascade<F> {
    /// Speed or position mode.
    pub mode: Mode<F>,
    /// Speed measurement.
    pub differentiator: SpeedDifferentiator<F>,
    /// Speed controller.
    pub speed_controller: SpeedController<F>,
    /// Acceleration-torque estimator of structure B.
    pub estimator: Option<AccelerationEstimator<F>>,
    /// Disturbance observer of structure C.
    pub dob: Option<DisturbanceObserver<F>>,
    output_gain: F,
    /// `1/g`, computed once (exactly 1 when `g = 1`).
    inv_output_gain: F,
}

/// State of a [`Cascade`]. `Default` is the drive at rest, every state zero, not yet primed.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CascadeState<F> {
    /// Speed measurement (previous position, FIR history).
    pub differentiator: SpeedDifferentiatorState<F>,
    /// Integral of the speed controller.
    pub speed_controller: SpeedControllerState<F>,
    /// Acceleration estimator.
    pub estimator: AccelerationEstimatorState<F>,
    /// Disturbance observer. The cascade advances it at the end of each sample with the applied
    /// `m1R[k]`, so between samples `dob.y = y[k+1]` (`dob.speed_prev` is not used).
    pub dob: DisturbanceObserverState<F>,
    /// `m1R[k-1]`, the torque reference applied over the previous interval (per-unit torque).
    pub torque_ref_prev: F,
}

/// Input of [`Cascade::update`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CascadeInput<F> {
    /// `aR[k]` in position mode, `wR[k]` in speed mode (per-unit).
    pub reference: F,
    /// `am[k]`, measured position (per-unit).
    pub position: F,
    /// `mam[k]`, measured acceleration torque (per-unit); read only by the `Ideal` estimator.
    pub measured_accel_torque: F,
    /// Additive test signal in controller units, added after the output limit:
    /// `applied = u + injected` (`0` in normal operation; an identification experiment's
    /// excitation).
    pub injected: F,
}

/// Breakdown of one cascade step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CascadeOutput<F> {
    /// `wR[k]` (per-unit speed).
    pub speed_ref: F,
    /// `wm[k]` (per-unit speed).
    pub speed_meas: F,
    /// `mae[k]` when there is an estimator (per-unit torque).
    pub accel_estimate: Option<F>,
    /// `m2e[k]` when there is a DOB (per-unit torque).
    pub disturbance_estimate: Option<F>,
    /// Breakdown of the speed controller (controller units).
    pub speed_controller: SpeedControllerOutput<F>,
    /// `u[k]`, the limited speed-controller output (controller units; `speed_controller.output`).
    pub controller_output: F,
    /// `u[k] + injected[k]`, what is applied (controller units; the "control" an identification
    /// experiment logs).
    pub applied: F,
    /// `m1R[k] = g applied[k]`, the torque reference to apply over `[kT, (k+1)T)` (per-unit torque).
    pub output: F,
}

impl<F: Real> Cascade<F> {
    /// Validated constructor: every part, `km > 0` only with an estimator, the output gain.
    pub fn try_new(params: CascadeParams<F>) -> Result<Self, Error> {
        // A zero or non-finite gain gives a non-finite reciprocal here; validate() rejects it.
        let s = Self {
            mode: params.mode,
            differentiator: params.differentiator,
            speed_controller: params.speed_controller,
            estimator: params.estimator,
            dob: params.dob,
            output_gain: params.output_gain,
            inv_output_gain: F::ONE / params.output_gain,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> CascadeParams<F> {
        CascadeParams {
            mode: self.mode,
            differentiator: self.differentiator,
            speed_controller: self.speed_controller,
            estimator: self.estimator,
            dob: self.dob,
            output_gain: self.output_gain,
        }
    }

    /// `g`, per-unit torque per controller unit (see [`CascadeParams::output_gain`]).
    pub fn output_gain(&self) -> F {
        self.output_gain
    }

    /// Check every part, that `km > 0` comes with an estimator, and the output gain.
    pub fn validate(&self) -> Result<(), Error> {
        if let Mode::Position(p) = &self.mode {
            p.validate()?;
        }
        self.differentiator.validate()?;
        self.speed_controller.validate()?;
        match &self.estimator {
            Some(e) => e.validate()?,
            None if self.speed_controller.km > F::ZERO => {
                return Err(Error::Inconsistent(Param::Km));
            }
            None => {}
        }
        if let Some(d) = &self.dob {
            d.validate()?;
        }
        positive(self.output_gain, Param::OutputGain)?;
        let inv = self.inv_output_gain;
        if !(inv.is_finite() && inv > F::ZERO) {
            return Err(Error::OutOfRange(Param::OutputGain));
        }
        Ok(())
    }

    /// One control step at sample `k`. Order: `wm[k]`; `wR[k]`; `mae[k]` from `am[k]`, `wm[k]` and
    /// `m1R[k-1]`; `m2e[k]` from `y[k]` and `wm[k]`; the speed controller on `mae/g`, `m2e/g`
    /// (integral first, then the output, then the limit); `applied = u + injected`;
    /// `m1R = g applied`; the DOB advances with `m1R[k]`; `m1R[k]` is stored as the next sample's
    /// `m1R[k-1]`.
    #[inline]
    pub fn update(&self, state: &mut CascadeState<F>, input: CascadeInput<F>) -> CascadeOutput<F> {
        self.update_with(state, input, |_| Extras::NONE)
    }

    /// [`Cascade::update`] with the additions of a compensation, decided by `extras` from the
    /// measured speed and the position error of this sample.
    #[inline(always)]
    pub(crate) fn update_with(
        &self,
        state: &mut CascadeState<F>,
        input: CascadeInput<F>,
        extras: impl FnOnce(Measured<F>) -> Extras<F>,
    ) -> CascadeOutput<F> {
        // Why the dispatch: the payload of an absent part (`dob: None`) is uninitialized memory,
        // and the optimizer may speculatively multiply it (the result is discarded, but a
        // subnormal garbage value costs a microcode assist of ~100 cycles on x86; measured 4x
        // slower steps). Each copy of `step` reads only the parts that are present.
        match &self.dob {
            Some(dob) => self.step(state, input, Some(dob), extras),
            None => self.step(state, input, None, extras),
        }
    }

    #[inline(always)]
    fn step(
        &self,
        state: &mut CascadeState<F>,
        input: CascadeInput<F>,
        dob: Option<&DisturbanceObserver<F>>,
        extras: impl FnOnce(Measured<F>) -> Extras<F>,
    ) -> CascadeOutput<F> {
        let speed_meas = self
            .differentiator
            .update(&mut state.differentiator, input.position);
        // Ka is read only in position mode and replaced by 0 otherwise (no garbage speculation).
        let (position_mode, ka) = match &self.mode {
            Mode::Position(p) => (true, p.ka),
            Mode::Speed => (false, F::ZERO),
        };
        let position_error = if position_mode {
            input.reference - input.position
        } else {
            F::ZERO
        };
        let x = extras(Measured {
            speed_meas,
            position_error,
        });
        let speed_ref = if position_mode {
            let p = if x.dead_band {
                F::ZERO
            } else {
                PositionP { ka }.update(
                    &mut PositionPState,
                    PositionPInput {
                        reference: input.reference,
                        position: input.position,
                    },
                )
            };
            add_signed_zero(p, x.speed_offset)
        } else {
            add_signed_zero(input.reference, x.speed_offset)
        };
        let accel_estimate = self.estimator.as_ref().map(|e| {
            e.update(
                &mut state.estimator,
                AccelerationEstimatorInput {
                    position: input.position,
                    speed: speed_meas,
                    torque_ref_prev: state.torque_ref_prev,
                    measured_accel_torque: input.measured_accel_torque,
                },
            )
        });
        let disturbance_estimate = dob.map(|d| d.estimate(&state.dob, speed_meas));
        // Torques to controller units (exact when g = 1: x * 1 = x).
        let inv = self.inv_output_gain;
        let sc = self.speed_controller.update(
            &mut state.speed_controller,
            SpeedControllerInput {
                speed_ref,
                speed_meas,
                // Absent parts contribute nothing (structure A has km = 0 and no DOB).
                accel_torque: accel_estimate.unwrap_or(F::ZERO) * inv,
                disturbance: disturbance_estimate.unwrap_or(F::ZERO) * inv,
                feedforward: x.torque * inv,
                hold_integral: x.hold_integral,
            },
        );
        let controller_output = match x.output_override {
            Some(torque) => torque * inv,
            None => sc.output,
        };
        // applied = u + injected, written as -((-u) - injected): bitwise u when injected = +0
        // (u + 0 would turn u = -0 into +0), and bitwise u + injected otherwise (rounding is
        // symmetric), except that an exact cancellation gives -0 instead of +0.
        let applied = -((-controller_output) - input.injected);
        let output = self.output_gain * applied;
        if let Some(d) = dob {
            d.advance(&mut state.dob, speed_meas, output);
        }
        state.torque_ref_prev = output;
        CascadeOutput {
            speed_ref,
            speed_meas,
            accel_estimate,
            disturbance_estimate,
            speed_controller: sc,
            controller_output,
            applied,
            output,
        }
    }

    /// Number of entries [`CascadeState::export`] writes for this cascade.
    pub const fn state_len(&self) -> usize {
        let est = match &self.estimator {
            Some(e) => e.state_len(),
            None => 0,
        };
        let dob = if self.dob.is_some() { 1 } else { 0 };
        1 + self.differentiator.state_len()
            + self.speed_controller.form.has_integral() as usize
            + est
            + dob
            + self.uses_torque_ref_prev() as usize
    }

    /// `true` when a component reads `m1R[k-1]` (only the observer does).
    const fn uses_torque_ref_prev(&self) -> bool {
        matches!(self.estimator, Some(AccelerationEstimator::Observer(_)))
    }
}

/// What a compensation measured this sample sees ([`Cascade::update_with`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Measured<F> {
    /// `wm[k]`.
    pub speed_meas: F,
    /// `aR[k] - am[k]` in position mode, 0 in speed mode.
    pub position_error: F,
}

/// What a compensation adds to one cascade step ([`Cascade::update_with`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Extras<F> {
    /// Added to `wR[k]` (per-unit speed).
    pub speed_offset: F,
    /// The position error counts as zero for the position controller.
    pub dead_band: bool,
    /// Added to the torque reference before the limit (per-unit torque).
    pub torque: F,
    /// The speed controller's integral is held.
    pub hold_integral: bool,
    /// Replaces the limited speed-controller output (per-unit torque).
    pub output_override: Option<F>,
}

impl<F: Real> Extras<F> {
    /// Nothing added: the paper's cascade.
    pub const NONE: Self = Self {
        speed_offset: F::ZERO,
        dead_band: false,
        torque: F::ZERO,
        hold_integral: false,
        output_override: None,
    };
}

/// `x + y`, but bitwise `x` when `y = +0` (`-0 + 0` would give `+0`).
#[inline(always)]
fn add_signed_zero<F: Real>(x: F, y: F) -> F {
    -((-x) - y)
}

/// Visit the active state entries of `state` for `cascade`, in export order, with a flag saying
/// whether each holds an absolute position.
fn visit<F: Real>(
    cascade: &Cascade<F>,
    state: &mut CascadeState<F>,
    mut f: impl FnMut(&mut F, bool),
) {
    f(&mut state.differentiator.previous, true);
    for h in state
        .differentiator
        .history
        .iter_mut()
        .take(cascade.differentiator.state_len())
    {
        f(h, false);
    }
    if cascade.speed_controller.form.has_integral() {
        f(&mut state.speed_controller.integral, false);
    }
    let e = &mut state.estimator;
    match &cascade.estimator {
        None | Some(AccelerationEstimator::Ideal) => {}
        Some(AccelerationEstimator::Difference(_)) => f(&mut e.difference.speed_prev, false),
        Some(AccelerationEstimator::FilteredDifference(_)) => {
            f(&mut e.filtered_difference.speed_prev, false);
            f(&mut e.filtered_difference.y1, false);
        }
        Some(AccelerationEstimator::DoubleDerivative(_)) => {
            f(&mut e.biquad.x1, true);
            f(&mut e.biquad.x2, true);
            f(&mut e.biquad.y1, false);
            f(&mut e.biquad.y2, false);
        }
        Some(AccelerationEstimator::Observer(o)) => {
            for (x, &c) in e.observer.xhat.iter_mut().zip(o.c.iter()).take(o.n) {
                f(x, c != F::ZERO);
            }
        }
    }
    if cascade.dob.is_some() {
        f(&mut state.dob.y, false);
    }
    if cascade.uses_torque_ref_prev() {
        f(&mut state.torque_ref_prev, false);
    }
}

impl<F: Real> CascadeState<F> {
    /// Largest number of state entries of any cascade:
    /// 1 + (`MAX_FIR_TAPS` - 1) + 1 + 4 + 1 + 1 = 15.
    pub const MAX_STATES: usize =
        1 + (crate::MAX_FIR_TAPS - 1) + 1 + crate::MAX_OBSERVER_STATES + 1 + 1;

    /// Write the active states for `cascade` into `out` and return how many (see
    /// [`Cascade::state_len`]); entries beyond `out.len()` are not written. Order:
    ///
    /// 1. `differentiator.previous` (`am[k-1]`, position-like)
    /// 2. `differentiator.history[0..N-1]` (FIR only: the position differences
    ///    `am[k-1-i] - am[k-2-i]`, not position-like)
    /// 3. `speed_controller.integral` (`I[k-1]`; forms `Ip` and `Pi`, not `P`)
    /// 4. the estimator's states: Ideal none; Difference `speed_prev`; FilteredDifference
    ///    `speed_prev, y1`; DoubleDerivative `x1, x2` (position-like), `y1, y2`; Observer
    ///    `xhat[0..n]` (position-like where `c[i] != 0`)
    /// 5. `dob.y` (with a DOB; `y[k+1]`)
    /// 6. `torque_ref_prev` (`m1R[k-1]`, with an observer, the only reader)
    pub fn export(&self, cascade: &Cascade<F>, out: &mut [F]) -> usize {
        let mut copy = *self;
        let mut i = 0;
        visit(cascade, &mut copy, |x, _| {
            if let Some(o) = out.get_mut(i) {
                *o = *x;
            }
            i += 1;
        });
        i
    }

    /// Read the active states for `cascade` from `inp` (the export order) and mark every part
    /// primed: the imported state is taken as the state after the first sample. Entries missing
    /// from `inp` are left unchanged. Returns the number of entries of the layout.
    pub fn import(&mut self, cascade: &Cascade<F>, inp: &[F]) -> usize {
        let mut i = 0;
        visit(cascade, self, |x, _| {
            if let Some(&v) = inp.get(i) {
                *x = v;
            }
            i += 1;
        });
        self.differentiator.primed = true;
        self.estimator.biquad.primed = true;
        self.estimator.observer.primed = true;
        i
    }

    /// Mark (in the export order) the entries that hold absolute positions, so that a linear
    /// analysis in speed mode can remove the position direction by construction. Returns the count.
    pub fn position_like(&self, cascade: &Cascade<F>, out: &mut [bool]) -> usize {
        let mut copy = *self;
        let mut i = 0;
        visit(cascade, &mut copy, |_, p| {
            if let Some(o) = out.get_mut(i) {
                *o = p;
            }
            i += 1;
        });
        i
    }
}
