//! Replay: the recorded experiment simulated with a drive model. The measured reference and the
//! injected test signal drive the drive's own controller (its filter, gains, output gain and
//! limit: the `stiction-control` cascade) and the exact engine; the simulated position, speed and
//! control signal are compared with the record.
//!
//! Errors (percent): `100 ||y - y_sim|| / ||y||` of the position and the speed, both low-passed
//! and differenced as IDIM-LS does (zero-phase Butterworth of `identify.lowpass_order` at
//! `identify.lowpass_hz`, central differences), and of the control signal as logged.

use stiction_design::{Drive, LoopMode, evaluate};
use stiction_sim::{
    CascadeController, Engine, EngineConfig, InitialState, Signal, SimError, WorkBudget,
};

use crate::experiment::Experiment;
use crate::input::controller_request;
use crate::model::DriveModel;
use crate::run::Failure;
use crate::scenario::ScenarioError;
use crate::units::Units;

/// Relative errors of a replay against the record, percent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failures {
    /// Filtered position.
    pub position_error_percent: f64,
    /// Filtered speed.
    pub speed_error_percent: f64,
    /// Control signal.
    pub control_error_percent: f64,
}

/// A replayed experiment, in the record's units.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// `t = kT`, s.
    pub time: Vec<f64>,
    /// Simulated measured position (encoder), position unit.
    pub position: Vec<f64>,
    /// Measured position, filtered; position unit.
    pub position_filtered_measured: Vec<f64>,
    /// Simulated position, filtered; position unit.
    pub position_filtered: Vec<f64>,
    /// Measured speed (filtered position, central differences), speed unit.
    pub speed_measured: Vec<f64>,
    /// Simulated speed, the same way; speed unit.
    pub speed: Vec<f64>,
    /// Simulated control signal, controller units (controller output plus injected).
    pub control: Vec<f64>,
    /// Simulated motor force (torque), N (N m).
    pub force: Vec<f64>,
    /// Simulated friction, N (N m).
    pub friction: Vec<f64>,
    /// The errors.
    pub errors: Failures,
    /// Integration work of the run.
    pub work: u64,
}

/// The parts of a replay that do not depend on the model's friction: the controller, the signals,
/// the filtered measurement. Built once, run for many candidate models (the output-error fit).
#[derive(Clone, Debug)]
pub struct ReplaySetup {
    units: Units,
    cascade: stiction_control::Cascade<f64>,
    reference: Signal,
    injected: Option<Signal>,
    /// Injected values at the samples (to form the simulated control as the drive does).
    injected_values: Vec<f64>,
    duration: f64,
    sample_time: f64,
    initial_position: f64,
    lowpass: (f64, usize),
    measured_position_filtered: Vec<f64>,
    measured_speed: Vec<f64>,
    measured_control: Vec<f64>,
    budget: WorkBudget,
}

/// A signal that holds `values[k]` at `t = kT` (a table at the sample instants: the engine and
/// the controller read it only there).
fn sampled(values: &[f64], t: f64, scale: f64) -> Signal {
    Signal::Table(
        values
            .iter()
            .enumerate()
            .map(|(k, v)| (k as f64 * t, v * scale))
            .collect(),
    )
}

/// `100 ||a - b|| / ||a||` (0 when both vanish).
pub fn relative_error_percent(a: &[f64], b: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        num += (x - y) * (x - y);
        den += x * x;
    }
    if den > 0.0 {
        100.0 * (num / den).sqrt()
    } else if num > 0.0 {
        100.0
    } else {
        0.0
    }
}

/// The position low-passed as IDIM-LS does, and its speed by central differences (one-sided at
/// the two ends).
pub fn filtered_motion(
    position: &[f64],
    sample_time: f64,
    lowpass_hz: f64,
    order: usize,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let m = stiction_identify::filtered_motion(position, sample_time, lowpass_hz, order)
        .map_err(|e| e.to_string())?;
    Ok((m.position, m.speed))
}

impl ReplaySetup {
    /// Prepares the replay of `exp` with models in `units` (the model file's units: the same
    /// system as the experiment's axis). `tm` is the model's `TM` (per-unit), used only for the
    /// controller's exact-loop analysis, which the replay does not need to pass.
    pub fn new(exp: &Experiment, units: Units, tm: f64, tei: f64) -> Result<Self, Failure> {
        Self::with_measured(exp, units, tm, tei, None)
    }

    /// As [`ReplaySetup::new`], with the measured position already filtered and differenced as
    /// [`filtered_motion`] does (`(position, speed)`), by a caller that needed it too.
    pub(crate) fn with_measured(
        exp: &Experiment,
        units: Units,
        tm: f64,
        tei: f64,
        measured: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<Self, Failure> {
        if units.system != exp.axis.system {
            return Err(Failure::Input(format!(
                "the model is written in {} units, the experiment's axis in {}: a replay needs \
                 both in the same units",
                describe(&units),
                describe(&exp.axis.units())
            )));
        }
        let t = exp.controller.sample_time;
        let drive = Drive {
            tm,
            tb: units.tb(),
            tei,
            sample_time: t,
        };
        let req = controller_request(&exp.controller, drive, exp.mode, &units)?;
        let design = evaluate(&req).map_err(|e| {
            Failure::Input(format!(
                "controller: {}",
                ScenarioError::Design {
                    structure: "drive".into(),
                    error: e,
                }
            ))
        })?;
        let n = exp.record.len();
        let ref_scale = match exp.mode {
            LoopMode::Position => 1.0,
            LoopMode::Speed => 1.0 / units.speed_base,
        };
        let reference = match exp.reference() {
            Some(r) => sampled(r, t, ref_scale),
            None => Signal::Constant(0.0),
        };
        let injected = exp.injected().map(|v| sampled(v, t, 1.0));
        let injected_values = exp.injected().map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
        let lowpass = (exp.identify.lowpass_hz, exp.identify.lowpass_order);
        let (measured_position_filtered, measured_speed) = match measured {
            Some(m) => m,
            None => filtered_motion(exp.position(), t, lowpass.0, lowpass.1)
                .map_err(|e| Failure::Input(format!("record: {e}")))?,
        };
        Ok(Self {
            units,
            cascade: design.cascade,
            reference,
            injected,
            injected_values,
            duration: (n - 1) as f64 * t,
            sample_time: t,
            initial_position: exp.position()[0],
            lowpass,
            measured_position_filtered,
            measured_speed,
            measured_control: exp.control().to_vec(),
            budget: WorkBudget::default(),
        })
    }

    /// Bounds the work (and sets a deadline) of every run of this setup.
    pub fn with_budget(mut self, budget: WorkBudget) -> Self {
        self.budget = budget;
        self
    }

    /// The measured control signal.
    pub fn measured_control(&self) -> &[f64] {
        &self.measured_control
    }

    /// The filtered measured position.
    pub fn measured_position_filtered(&self) -> &[f64] {
        &self.measured_position_filtered
    }

    /// Runs the replay with `model` (which must be in this setup's units).
    pub fn run(&self, model: &DriveModel) -> Result<Replay, Failure> {
        let sim = self.simulate(model)?;
        let (position_filtered, speed) = filtered_motion(
            &sim.position,
            self.sample_time,
            self.lowpass.0,
            self.lowpass.1,
        )
        .map_err(|e| Failure::Run(format!("replay failed: {e}")))?;
        let errors = Failures {
            position_error_percent: relative_error_percent(
                &self.measured_position_filtered,
                &position_filtered,
            ),
            speed_error_percent: relative_error_percent(&self.measured_speed, &speed),
            control_error_percent: relative_error_percent(&self.measured_control, &sim.control),
        };
        Ok(Replay {
            time: sim.time,
            position: sim.position,
            position_filtered_measured: self.measured_position_filtered.clone(),
            position_filtered,
            speed_measured: self.measured_speed.clone(),
            speed,
            control: sim.control,
            force: sim.force,
            friction: sim.friction,
            errors,
            work: sim.work,
        })
    }

    /// The simulation alone: measured position, control, force and friction (the output-error
    /// fit's residuals need no filtering).
    pub fn simulate(&self, model: &DriveModel) -> Result<Simulated, Failure> {
        if model.units != self.units {
            return Err(Failure::Input(
                "the model's units differ from the replay's".into(),
            ));
        }
        let config = EngineConfig {
            sample_time: self.sample_time,
            computation_delay: model.computation_delay,
            encoder_quantum: model.encoder_quantum,
            noise: model.noise,
            initial: InitialState {
                position: self.initial_position,
                ..InitialState::default()
            },
            budget: self.budget,
            ..EngineConfig::default()
        };
        let engine = Engine::new(model.plant.clone(), model.friction, config)
            .map_err(|e| Failure::Input(format!("model: {e}")))?;
        let mut ctl = CascadeController::try_new(self.cascade)
            .map_err(|e| Failure::Input(format!("controller: {e}")))?;
        if let Some(s) = &self.injected {
            ctl = ctl
                .with_injected(s.clone())
                .map_err(|e| Failure::Input(format!("record: {e}")))?;
        }
        let tr = engine
            .run(&mut ctl, &self.reference, self.duration)
            .map_err(|e: SimError| Failure::Run(format!("replay failed: {e}")))?;
        let nc = tr.channel_names.len();
        let j = tr
            .channel_names
            .iter()
            .position(|n| *n == "output")
            .ok_or_else(|| {
                Failure::Run("replay failed: the controller reports no output".into())
            })?;
        let control = (0..tr.len())
            .map(|k| -((-tr.channels[k * nc + j]) - self.injected_values[k]))
            .collect();
        let ms = self.units.torque_out();
        Ok(Simulated {
            time: tr.t,
            position: tr.position_measured,
            control,
            force: tr.torque.iter().map(|v| v * ms).collect(),
            friction: tr.friction.iter().map(|v| v * ms).collect(),
            work: tr.work,
        })
    }
}

/// The raw simulated signals of a replay, record units.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulated {
    /// `t = kT`, s.
    pub time: Vec<f64>,
    /// Measured position, position unit.
    pub position: Vec<f64>,
    /// Control signal, controller units.
    pub control: Vec<f64>,
    /// Motor force (torque).
    pub force: Vec<f64>,
    /// Friction.
    pub friction: Vec<f64>,
    /// Integration work.
    pub work: u64,
}

fn describe(u: &Units) -> String {
    format!(
        "{} ({}, {})",
        match u.system {
            crate::UnitSystem::PerUnit => "per-unit",
            crate::UnitSystem::Rotary { .. } => "rotary",
            crate::UnitSystem::Linear => "linear",
        },
        u.position_unit(),
        u.speed_unit()
    )
}

/// Replays `exp` with `model`.
pub fn replay(exp: &Experiment, model: &DriveModel) -> Result<Replay, Failure> {
    ReplaySetup::new(exp, model.units, model.plant.tm, model.plant.tei)?.run(model)
}
