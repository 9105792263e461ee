#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod analysis;
mod defaults;
pub mod design;
pub mod discretize;
pub mod error;
pub mod linalg;
pub mod optimum;
pub mod plant;

pub use analysis::{Analysis, ClosedLoop, LoopCheck, analyze, analyze_with};
pub use design::{
    Coefficients, Design, DesignRequest, EstimatorKind, ExplicitGains, Filters, Structure, design,
    design_all, evaluate,
};
pub use error::DesignError;
pub use optimum::{
    DampingOptimum, FreeParameter, LoopMode, Tuning, characteristic_polynomial, normalized,
    table_one,
};
pub use plant::{Drive, ZohPlant};
