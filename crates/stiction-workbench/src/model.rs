//! A drive model on its own: the plant, its friction and its encoder, without a test or
//! structures. Read from a model file ([`crate::input::load_model`]: the `[units]`, `[drive]`,
//! `[friction]` and `[load]` tables of a scenario, what `stiction identify` writes), or built from
//! identified parameters; replayed against a record by [`crate::replay`].

use stiction_sim::{FrictionModel, Noise, Plant};

use crate::scenario::Scenario;
use crate::units::Units;

/// A drive model, per-unit inside (as the engine takes it) with the units it was written in.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveModel {
    /// Name of the model (the file's `name`, or `model`).
    pub name: String,
    /// Units of the model file; the plant and friction below are per-unit in these bases.
    pub units: Units,
    /// The plant: `TM`, `TB`, `Tei`, torque limit, a constant load (an offset such as gravity).
    pub plant: Plant,
    /// Friction.
    pub friction: FrictionModel,
    /// Encoder quantum (per-unit position), `None` for an ideal encoder.
    pub encoder_quantum: Option<f64>,
    /// Seeded measurement noise, if the model has any.
    pub noise: Option<Noise>,
    /// The controller output is applied one sample late.
    pub computation_delay: bool,
}

impl DriveModel {
    /// The drive of a validated scenario.
    pub fn from_scenario(sc: &Scenario) -> Self {
        Self {
            name: sc.name.clone(),
            units: sc.units,
            plant: sc.plant.clone(),
            friction: sc.friction,
            encoder_quantum: sc.engine.encoder_quantum,
            noise: sc.engine.noise,
            computation_delay: sc.engine.computation_delay,
        }
    }
}
