//! Adapter running the drive's own controller code, [`stiction_control::Cascade<f64>`], in the engine.

use stiction_control::{Cascade, CascadeInput, CascadeOutput, CascadeState, Error};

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

/// A [`Cascade<f64>`] with its state, as an engine [`Controller`].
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
/// estimator and `disturbance_estimate` if it has a disturbance observer.
#[derive(Clone, Debug)]
pub struct CascadeController {
    cascade: Cascade<f64>,
    state: CascadeState<f64>,
    last: CascadeOutput<f64>,
    injected: Option<Signal>,
}

impl CascadeController {
    /// Validates the cascade and starts from the default state (at rest, not primed).
    pub fn try_new(cascade: Cascade<f64>) -> Result<Self, Error> {
        cascade.validate()?;
        Ok(Self {
            cascade,
            state: CascadeState::default(),
            last: CascadeOutput::default(),
            injected: None,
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
        self.state = CascadeState::default();
        self.last = CascadeOutput::default();
    }
    /// The coefficients.
    pub fn cascade(&self) -> &Cascade<f64> {
        &self.cascade
    }
    /// The current state.
    pub fn state(&self) -> &CascadeState<f64> {
        &self.state
    }
    /// The breakdown of the last update.
    pub fn last_output(&self) -> &CascadeOutput<f64> {
        &self.last
    }
}

impl Controller for CascadeController {
    #[inline]
    fn update(&mut self, m: &Measurement) -> f64 {
        self.last = self.cascade.update(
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
        self.last.output
    }

    fn channels(&self) -> &[&'static str] {
        match (self.cascade.estimator.is_some(), self.cascade.dob.is_some()) {
            (false, false) => &NAMES[..BASE],
            (true, false) => &NAMES[..BASE + 1],
            (false, true) => &NAMES_C,
            (true, true) => &NAMES,
        }
    }

    fn report(&self, out: &mut [f64]) {
        let o = &self.last;
        let base = [
            o.speed_ref,
            o.speed_meas,
            o.speed_controller.integral,
            o.speed_controller.proportional,
            o.speed_controller.acceleration,
            o.speed_controller.disturbance,
            o.speed_controller.unlimited,
            o.speed_controller.output,
            if o.speed_controller.saturated {
                1.0
            } else {
                0.0
            },
        ];
        out[..BASE].copy_from_slice(&base);
        let mut j = BASE;
        if let Some(a) = o.accel_estimate {
            out[j] = a;
            j += 1;
        }
        if let Some(d) = o.disturbance_estimate {
            out[j] = d;
        }
    }
}
