#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod cascade;
pub mod engine;
pub mod error;
pub mod friction;
pub mod hybrid;
mod ode;
pub mod plant;
pub mod signal;

pub use cascade::CascadeController;
pub use engine::{
    Controller, DEFAULT_STEPS_PER_SAMPLE, Engine, EngineConfig, MAX_SAMPLES, Measurement, Noise,
    Trace, WorkBudget,
};
pub use error::{LikelyCause, ParamError, SimError, WorkKind};
pub use friction::{CoulombViscous, Friction, FrictionModel, Karnopp, LuGre, NoFriction, Stribeck};
pub use hybrid::{
    DEADLINE_CHECK_INTERVAL, FrictionMode, Hybrid, IntegratorConfig, PlantState, STIFF_SLIP_RATIO,
    SlipIntegrator,
};
pub use plant::{Cogging, InitialState, Plant};
pub use signal::Signal;
