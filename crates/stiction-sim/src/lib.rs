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
pub use engine::{Controller, Engine, EngineConfig, MAX_SAMPLES, Measurement, Noise, Trace};
pub use error::{ParamError, SimError};
pub use friction::{CoulombViscous, Friction, FrictionModel, Karnopp, LuGre, NoFriction, Stribeck};
pub use hybrid::{FrictionMode, Hybrid, IntegratorConfig, PlantState};
pub use plant::{Cogging, InitialState, Plant};
pub use signal::Signal;
