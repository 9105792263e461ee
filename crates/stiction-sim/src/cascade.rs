//! Adapter running the drive's own controller code, [`stiction_control::CompensatedCascade<f64>`]
//! (a cascade with or without friction compensation), in the engine.

use stiction_control::{
    Cascade, CascadeInput, CascadeOutput, CascadeState, CompensatedCascade,
    CompensatedCascadeOutput, CompensatedCascadeParams, CompensatedCascadeState, Error,
};

use crate::engine::{Controller, Measurement};
use crate::signal::Signal;

/// The breakdown channels, then both estimates: structure B+C reports all of them, A the first
/// nine, B the first ten; C reports the nine and `disturbance_estimate` (`NAMES_C`).
const NAMES: [&str; 11] = [
    "speed_ref",
    "speed_meas",
    "integral",
    "proportional",
    "acceleration",
    "disturbance",
    "unlimited",
    "output",
    "saturated",
    "accel_estimate",
    "disturbance_estimate",
];
const BASE: usize = 9;
const NAMES_C: [&str; 10] = {
    let mut n = [""; 10];
    let mut i = 0;
    while i < BASE {
        n[i] = NAMES[i];
        i += 1;
    }
    n[BASE] = NAMES[BASE + 1];
    n
};

/// A [`CompensatedCascade<f64>`] (a cascade, with or without friction compensation) with its
/// state, as an engine [`Controller`].
///
/// Input mapping at sample `k`: `reference` from the engine's reference signal, `position` = the
/// measured position `am[k]`, `measured_accel_torque` = the engine's ideal `mam[k]` (read only by the
/// `Ideal` estimator), `injected` = the test signal at `kT` if one was added
/// ([`CascadeController::with_injected`]), else 0. The cascade differentiates the position itself (eq. 1, same convention
/// `am[-1] = am[0]` as the engine's `Measurement::speed`).
///
/// Channels (the [`stiction_control::SpeedControllerOutput`] breakdown, then the estimates that
/// exist): `speed_ref`, `speed_meas`, `integral`, `proportional`, `acceleration`, `disturbance`,
/// `unlimited`, `output`, `saturated` (1 or 0), then `accel_estimate` if the cascade has an
/// estimator and `disturbance_estimate` if it has a disturbance observer. With compensation
/// (per-unit): `compensation` (the torque added before the limit), then, for the methods present,
/// `friction_feedforward`, `lugre_estimate`, `speed_feedforward` and `acceleration_feedforward`,
/// `dither`, `integral_held` (1 or 0), `knock` (the knock's torque while it acts, else 0).
#[derive(Clone, Debug)]
pub struct CascadeController {
    controller: CompensatedCascade<f64>,
    state: CompensatedCascadeState<f64>,
    last: CompensatedCascadeOutput<f64>,
    injected: Option<Signal>,
    channels: Vec<&'static str>,
}

impl CascadeController {
    /// Validates the cascade and starts from the default state (at rest, not primed).
    pub fn try_new(cascade: Cascade<f64>) -> Result<Self, Error> {
        Self::try_compensated(CompensatedCascade::try_new(CompensatedCascadeParams::new(
            cascade,
        ))?)
    }

    /// A cascade with friction compensation; validates it and starts at rest.
    pub fn try_compensated(controller: CompensatedCascade<f64>) -> Result<Self, Error> {
        controller.validate()?;
        let c = &controller.cascade;
        let mut channels: Vec<&'static str> = match (c.estimator.is_some(), c.dob.is_some()) {
            (false, false) => NAMES[..BASE].to_vec(),
            (true, false) => NAMES[..BASE + 1].to_vec(),
            (false, true) => NAMES_C.to_vec(),
            (true, true) => NAMES.to_vec(),
        };
        if has_compensation(&controller) {
            channels.push("compensation");
            let parts: [(bool, &[&'static str]); 5] = [
                (
                    controller.friction_feedforward.is_some(),
                    &["friction_feedforward"],
                ),
                (controller.lugre.is_some(), &["lugre_estimate"]),
                (
                    controller.reference_feedforward.is_some(),
                    &["speed_feedforward", "acceleration_feedforward"],
                ),
                (controller.dither.is_some(), &["dither"]),
                (controller.hunting.is_some(), &["integral_held", "knock"]),
            ];
            for (present, names) in parts {
                if present {
                    channels.extend_from_slice(names);
                }
            }
        }
        Ok(Self {
            controller,
            state: CompensatedCascadeState::default(),
            last: CompensatedCascadeOutput::default(),
            injected: None,
            channels,
        })
    }

    /// Adds a test signal at the controller output (controller units, after the limit:
    /// `applied = u + injected(kT)`), as an identification experiment does. Errors name the
    /// parameter `injected`.
    pub fn with_injected(mut self, signal: Signal) -> Result<Self, crate::ParamError> {
        signal.validate("injected")?;
        self.injected = Some(signal);
        Ok(self)
    }
    /// Back to the initial state, for another run.
    pub fn reset(&mut self) {
        self.state = CompensatedCascadeState::default();
        self.last = CompensatedCascadeOutput::default();
    }
    /// The cascade's coefficients.
    pub fn cascade(&self) -> &Cascade<f64> {
        &self.controller.cascade
    }
    /// The whole controller (the cascade and its compensation).
    pub fn compensated(&self) -> &CompensatedCascade<f64> {
        &self.controller
    }
    /// The cascade's current state.
    pub fn state(&self) -> &CascadeState<f64> {
        &self.state.cascade
    }
    /// The current state, compensation included.
    pub fn compensated_state(&self) -> &CompensatedCascadeState<f64> {
        &self.state
    }
    /// The cascade's breakdown of the last update.
    pub fn last_output(&self) -> &CascadeOutput<f64> {
        &self.last.cascade
    }
    /// The breakdown of the last update, compensation included.
    pub fn last_compensated(&self) -> &CompensatedCascadeOutput<f64> {
        &self.last
    }
}

fn has_compensation(c: &CompensatedCascade<f64>) -> bool {
    c.friction_feedforward.is_some()
        || c.lugre.is_some()
        || c.reference_feedforward.is_some()
        || c.dither.is_some()
        || c.hunting.is_some()
}

impl Controller for CascadeController {
    #[inline]
    fn update(&mut self, m: &Measurement) -> f64 {
        self.last = self.controller.update(
            &mut self.state,
            CascadeInput {
                reference: m.reference,
                position: m.position,
                measured_accel_torque: m.accel_torque,
                injected: match &self.injected {
                    Some(s) => s.value(m.t),
                    None => 0.0,
                },
            },
        );
        self.last.cascade.output
    }

    fn channels(&self) -> &[&'static str] {
        &self.channels
    }

    fn report(&self, out: &mut [f64]) {
        let c = &self.last;
        let o = &c.cascade;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let base = [
            o.speed_ref,
            o.speed_meas,
            o.speed_controller.integral,
            o.speed_controller.proportional,
            o.speed_controller.acceleration,
            o.speed_controller.disturbance,
            o.speed_controller.unlimited,
            o.speed_controller.output,
            flag(o.speed_controller.saturated),
        ];
        out[..BASE].copy_from_slice(&base);
        let mut j = BASE;
        let mut push = |v: f64| {
            out[j] = v;
            j += 1;
        };
        if let Some(a) = o.accel_estimate {
            push(a);
        }
        if let Some(d) = o.disturbance_estimate {
            push(d);
        }
        let k = &self.controller;
        if has_compensation(k) {
            push(c.compensation);
            if k.friction_feedforward.is_some() {
                push(c.friction_feedforward);
            }
            if k.lugre.is_some() {
                push(c.lugre.map_or(0.0, |l| l.friction));
            }
            if k.reference_feedforward.is_some() {
                push(c.speed_feedforward);
                push(c.acceleration_feedforward);
            }
            if k.dither.is_some() {
                push(c.dither);
            }
            if k.hunting.is_some() {
                push(flag(c.integral_held));
                push(c.knock.filter(|o| o.active).map_or(0.0, |o| o.torque));
            }
        }
    }
}
