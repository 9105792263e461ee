#![no_std]
#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod cascade;
mod dob;
mod error;
mod estimator;
mod pi;
mod real;

pub use cascade::{Cascade, CascadeInput, CascadeOutput, CascadeState, Mode};
pub use dob::{DisturbanceObserver, DobState};
pub use error::{Error, Param};
pub use estimator::{AccelerationEstimator, Biquad, EstimatorInput, EstimatorState, Observer};
pub use pi::{
    AntiWindup, DifferentiatorState, ModifiedPi, PiInput, PiOutput, PiState, PositionP,
    SpeedDifferentiator,
};
pub use real::Real;

#[cfg(test)]
mod tests;
