//! The cascade: structures A, B and C in speed or position mode, one call per sample.

use crate::{
    AccelerationEstimator, DifferentiatorState, DisturbanceObserver, DobState, Error,
    EstimatorInput, EstimatorState, ModifiedPi, Param, PiInput, PiOutput, PiState, PositionP, Real,
    SpeedDifferentiator,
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

/// The control structures of MODEL.md composed into one sampled controller:
/// A (`estimator: None`, `dob: None`, `pi.km = 0`), B (`estimator: Some`, `pi.km > 0`) and C
/// (`dob: Some`); B and C may be combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cascade<F> {
    /// Speed or position mode.
    pub mode: Mode<F>,
    /// Speed by differencing the measured position, eq. (1).
    pub differentiator: SpeedDifferentiator<F>,
    /// Modified PI speed controller (with `km`, torque limit and anti-windup).
    pub pi: ModifiedPi<F>,
    /// Acceleration-torque estimator of structure B (`None`: `pi.km` must be 0).
    pub estimator: Option<AccelerationEstimator<F>>,
    /// Disturbance observer of structure C.
    pub dob: Option<DisturbanceObserver<F>>,
}

/// State of a [`Cascade`]. `Default` is the drive at rest, every state zero, not yet primed.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CascadeState<F> {
    /// Speed differentiator (previous position).
    pub differentiator: DifferentiatorState<F>,
    /// Integral of the speed controller.
    pub pi: PiState<F>,
    /// Acceleration estimator.
    pub estimator: EstimatorState<F>,
    /// Disturbance observer.
    pub dob: DobState<F>,
    /// `m1R[k-1]`, the (limited) torque reference applied over the previous interval (per-unit).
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
    /// Breakdown of the speed controller.
    pub pi: PiOutput<F>,
    /// `m1R[k]`, the torque reference to apply over `[kT, (k+1)T)` (equal to `pi.output`).
    pub output: F,
}

impl<F: Real> Cascade<F> {
    /// Validated constructor.
    pub fn try_new(
        mode: Mode<F>,
        differentiator: SpeedDifferentiator<F>,
        pi: ModifiedPi<F>,
        estimator: Option<AccelerationEstimator<F>>,
        dob: Option<DisturbanceObserver<F>>,
    ) -> Result<Self, Error> {
        let s = Self {
            mode,
            differentiator,
            pi,
            estimator,
            dob,
        };
        s.validate()?;
        Ok(s)
    }

    /// Check every part, and that `km > 0` comes with an estimator.
    pub fn validate(&self) -> Result<(), Error> {
        if let Mode::Position(p) = &self.mode {
            p.validate()?;
        }
        self.differentiator.validate()?;
        self.pi.validate()?;
        match &self.estimator {
            Some(e) => e.try_validate()?,
            None if self.pi.km > F::ZERO => return Err(Error::Inconsistent(Param::Km)),
            None => {}
        }
        if let Some(d) = &self.dob {
            d.validate()?;
        }
        Ok(())
    }

    /// One control step at sample `k`. Order: `wm[k]` (eq. 1); `wR[k]`; `mae[k]` from `am[k]`, `wm[k]`
    /// and `m1R[k-1]`; `m2e[k]` from `y[k]` and `wm[k]`; the PI (integral first, then the output,
    /// then the limit); the DOB advances with the applied `m1R[k]`; `m1R[k]` is stored as the next
    /// sample's `m1R[k-1]`.
    #[inline]
    pub fn update(&self, state: &mut CascadeState<F>, input: CascadeInput<F>) -> CascadeOutput<F> {
        // Why the dispatch: the payload of an absent part (`dob: None`) is uninitialized memory,
        // and the optimizer may speculatively multiply it (the result is discarded, but a
        // subnormal garbage value costs a microcode assist of ~100 cycles on x86; measured 4x
        // slower steps). Each copy of `step` reads only the parts that are present.
        match &self.dob {
            Some(dob) => self.step(state, input, Some(dob)),
            None => self.step(state, input, None),
        }
    }

    #[inline(always)]
    fn step(
        &self,
        state: &mut CascadeState<F>,
        input: CascadeInput<F>,
        dob: Option<&DisturbanceObserver<F>>,
    ) -> CascadeOutput<F> {
        let speed_meas = self
            .differentiator
            .update(&mut state.differentiator, input.position);
        // Ka is read only in position mode and replaced by 0 otherwise (no garbage speculation).
        let (position_mode, ka) = match &self.mode {
            Mode::Position(p) => (true, p.ka),
            Mode::Speed => (false, F::ZERO),
        };
        let speed_ref = if position_mode {
            PositionP { ka }.update(input.reference, input.position)
        } else {
            input.reference
        };
        let accel_estimate = self.estimator.as_ref().map(|e| {
            e.update(
                &mut state.estimator,
                EstimatorInput {
                    position: input.position,
                    speed: speed_meas,
                    torque_ref_prev: state.torque_ref_prev,
                    measured_accel_torque: input.measured_accel_torque,
                },
            )
        });
        let disturbance_estimate = dob.map(|d| d.estimate(&state.dob, speed_meas));
        let pi = self.pi.update(
            &mut state.pi,
            PiInput {
                speed_ref,
                speed_meas,
                // Absent parts contribute nothing (structure A has km = 0 and no DOB).
                accel_torque: accel_estimate.unwrap_or(F::ZERO),
                disturbance: disturbance_estimate.unwrap_or(F::ZERO),
            },
        );
        if let Some(d) = dob {
            d.advance(&mut state.dob, speed_meas, pi.output);
        }
        state.torque_ref_prev = pi.output;
        CascadeOutput {
            speed_ref,
            speed_meas,
            accel_estimate,
            disturbance_estimate,
            pi,
            output: pi.output,
        }
    }

    /// Number of entries [`CascadeState::export`] writes for this cascade.
    pub const fn state_len(&self) -> usize {
        let est = match &self.estimator {
            Some(e) => e.state_len(),
            None => 0,
        };
        let dob = if self.dob.is_some() { 1 } else { 0 };
        2 + est + dob + self.uses_torque_ref_prev() as usize
    }

    /// `true` when a component reads `m1R[k-1]` (only the observer does).
    const fn uses_torque_ref_prev(&self) -> bool {
        matches!(self.estimator, Some(AccelerationEstimator::Observer(_)))
    }
}

/// Visit the active state entries of `state` for `cascade`, in export order, with a flag saying
/// whether each holds an absolute position.
fn visit<F: Real>(
    cascade: &Cascade<F>,
    state: &mut CascadeState<F>,
    mut f: impl FnMut(&mut F, bool),
) {
    f(&mut state.differentiator.previous, true);
    f(&mut state.pi.integral, false);
    let e = &mut state.estimator;
    match &cascade.estimator {
        None | Some(AccelerationEstimator::Ideal) => {}
        Some(AccelerationEstimator::Difference { .. }) => f(&mut e.speed_prev, false),
        Some(AccelerationEstimator::FilteredDifference { .. }) => {
            f(&mut e.speed_prev, false);
            f(&mut e.y1, false);
        }
        Some(AccelerationEstimator::DoubleDerivative(_)) => {
            f(&mut e.x1, true);
            f(&mut e.x2, true);
            f(&mut e.y1, false);
            f(&mut e.y2, false);
        }
        Some(AccelerationEstimator::Observer(o)) => {
            for (x, &c) in e.xhat.iter_mut().zip(o.c.iter()).take(o.n) {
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
    /// Largest number of state entries of any cascade (2 + 4 + 1 + 1).
    pub const MAX_STATES: usize = 8;

    /// Write the active states for `cascade` into `out` and return how many (see
    /// [`Cascade::state_len`]); entries beyond `out.len()` are not written. Order:
    ///
    /// 1. `differentiator.previous` (`am[k-1]`, position-like)
    /// 2. `pi.integral` (`I[k-1]`)
    /// 3. the estimator's states: Ideal none; Difference `speed_prev`; FilteredDifference
    ///    `speed_prev, y1`; DoubleDerivative `x1, x2` (position-like), `y1, y2`; Observer
    ///    `xhat[0..n]` (position-like where `c[i] != 0`)
    /// 4. `dob.y` (with a DOB)
    /// 5. `torque_ref_prev` (`m1R[k-1]`, with an observer, the only reader)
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
        self.estimator.primed = true;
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
