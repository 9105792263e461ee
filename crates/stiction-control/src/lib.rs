#![no_std]
#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod cascade;
mod controller;
mod dob;
mod error;
mod estimator;
mod position;
mod real;
mod speed;

pub use cascade::{Cascade, CascadeInput, CascadeOutput, CascadeParams, CascadeState, Mode};
pub use controller::{
    AntiWindup, SpeedController, SpeedControllerForm, SpeedControllerInput, SpeedControllerOutput,
    SpeedControllerParams, SpeedControllerState,
};
pub use dob::{
    DisturbanceObserver, DisturbanceObserverInput, DisturbanceObserverParams,
    DisturbanceObserverState,
};
pub use error::{Error, Param};
pub use estimator::{
    AccelerationEstimator, AccelerationEstimatorInput, AccelerationEstimatorState, Biquad,
    BiquadParams, BiquadState, DifferenceEstimator, DifferenceEstimatorParams,
    DifferenceEstimatorState, FilteredDifferenceEstimator, FilteredDifferenceEstimatorParams,
    FilteredDifferenceEstimatorState, MAX_OBSERVER_STATES, Observer, ObserverInput, ObserverParams,
    ObserverState,
};
pub use position::{PositionP, PositionPInput, PositionPParams, PositionPState};
pub use real::Real;
pub use speed::{
    MAX_FIR_TAPS, PositionFir, PositionFirParams, SpeedDifferentiator, SpeedDifferentiatorParams,
    SpeedDifferentiatorState,
};

#[cfg(test)]
mod tests;
