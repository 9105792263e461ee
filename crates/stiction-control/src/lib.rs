#![no_std]
#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod cascade;
mod compensated;
mod controller;
mod dither;
mod dob;
mod error;
mod estimator;
mod friction;
mod hunting;
mod lugre;
mod position;
mod real;
mod reference;
mod speed;

pub use cascade::{Cascade, CascadeInput, CascadeOutput, CascadeParams, CascadeState, Mode};
pub use compensated::{
    CompensatedCascade, CompensatedCascadeOutput, CompensatedCascadeParams,
    CompensatedCascadeState, SpeedSource,
};
pub use controller::{
    AntiWindup, SpeedController, SpeedControllerForm, SpeedControllerInput, SpeedControllerOutput,
    SpeedControllerParams, SpeedControllerState,
};
pub use dither::{Dither, DitherParams, DitherState, DitherWaveform};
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
pub use friction::{
    FrictionCurve, FrictionCurveParams, FrictionFeedforward, FrictionFeedforwardParams,
};
pub use hunting::{
    HuntingMeasure, IntegratorFreeze, IntegratorFreezeParams, Knock, KnockInput, KnockOutput,
    KnockParams, KnockPhase, KnockState, MAX_KNOCK_SAMPLES,
};
pub use lugre::{LugreObserver, LugreObserverOutput, LugreObserverParams, LugreObserverState};
pub use position::{PositionP, PositionPInput, PositionPParams, PositionPState};
pub use real::Real;
pub use reference::{
    ReferenceFeedforward, ReferenceFeedforwardOutput, ReferenceFeedforwardParams,
    ReferenceFeedforwardState,
};
pub use speed::{
    MAX_FIR_TAPS, PositionFir, PositionFirParams, SpeedDifferentiator, SpeedDifferentiatorParams,
    SpeedDifferentiatorState,
};

#[cfg(test)]
mod tests;
