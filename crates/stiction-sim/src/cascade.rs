//! Adapter running the drive's own controller code, [`stiction_control::Cascade<f64>`], in the engine.

use stiction_control::{Cascade, CascadeInput, CascadeOutput, CascadeState, Error};

use crate::engine::{Controller, Measurement};

const BASE: [&str; 9] = [
    "speed_ref",
    "speed_meas",
    "integral",
    "proportional",
    "acceleration",
    "disturbance",
    "unlimited",
    "output",
    "saturated",
];
const NAMES_A: [&str; 9] = BASE;
const NAMES_B: [&str; 10] = [
    BASE[0],
    BASE[1],
    BASE[2],
    BASE[3],
    BASE[4],
    BASE[5],
    BASE[6],
    BASE[7],
    BASE[8],
    "accel_estimate",
];
const NAMES_C: [&str; 10] = [
    BASE[0],
    BASE[1],
    BASE[2],
    BASE[3],
    BASE[4],
    BASE[5],
    BASE[6],
    BASE[7],
    BASE[8],
    "disturbance_estimate",
];
const NAMES_BC: [&str; 11] = [
    BASE[0],
    BASE[1],
    BASE[2],
    BASE[3],
    BASE[4],
    BASE[5],
    BASE[6],
    BASE[7],
    BASE[8],
    "accel_estimate",
    "disturbance_estimate",
];

/// A [`Cascade<f64>`] with its state, as an engine [`Controller`].
///
/// Input mapping at sample `k`: `reference` from the engine's reference signal, `position` = the
/// measured position `am[k]`, `measured_accel_torque` = the engine's ideal `mam[k]` (read only by the
/// `Ideal` estimator). The cascade differentiates the position itself (eq. 1, same convention
/// `am[-1] = am[0]` as the engine's `Measurement::speed`).
///
/// Channels (the [`stiction_control::PiOutput`] breakdown, then the estimates that exist):
/// `speed_ref`, `speed_meas`, `integral`, `proportional`, `acceleration`, `disturbance`,
/// `unlimited`, `output`, `saturated` (1 or 0), then `accel_estimate` if the cascade has an
/// estimator and `disturbance_estimate` if it has a disturbance observer.
#[derive(Clone, Debug)]
pub struct CascadeController {
    cascade: Cascade<f64>,
    state: CascadeState<f64>,
    last: CascadeOutput<f64>,
}

impl CascadeController {
    /// Validates the cascade and starts from the default state (at rest, not primed).
    pub fn try_new(cascade: Cascade<f64>) -> Result<Self, Error> {
        cascade.validate()?;
        Ok(Self {
            cascade,
            state: CascadeState::default(),
            last: CascadeOutput::default(),
        })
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
            },
        );
        self.last.output
    }

    fn channels(&self) -> &[&'static str] {
        match (self.cascade.estimator.is_some(), self.cascade.dob.is_some()) {
            (false, false) => &NAMES_A,
            (true, false) => &NAMES_B,
            (false, true) => &NAMES_C,
            (true, true) => &NAMES_BC,
        }
    }

    fn report(&self, out: &mut [f64]) {
        let o = &self.last;
        let base = [
            o.speed_ref,
            o.speed_meas,
            o.pi.integral,
            o.pi.proportional,
            o.pi.acceleration,
            o.pi.disturbance,
            o.pi.unlimited,
            o.pi.output,
            if o.pi.saturated { 1.0 } else { 0.0 },
        ];
        out[..9].copy_from_slice(&base);
        let mut j = 9;
        if let Some(a) = o.accel_estimate {
            out[j] = a;
            j += 1;
        }
        if let Some(d) = o.disturbance_estimate {
            out[j] = d;
        }
    }
}
