#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod analysis;
pub mod closed_loop;
pub mod defaults;
pub mod design;
pub mod discretize;
pub mod error;
pub mod linalg;
pub mod optimum;
pub mod plant;
pub mod request;
pub mod tuning;

pub use analysis::{Analysis, analyze, analyze_with};
pub use closed_loop::{ClosedLoop, LoopCheck};
pub use design::{design, design_all, evaluate};
pub use error::DesignError;
pub use optimum::{
    DampingOptimum, FreeParameter, LoopMode, Tuning, characteristic_polynomial, normalized,
    table_one,
};
pub use plant::{Drive, ZohPlant};
pub use request::{
    DEFAULT_MIN_DAMPING, DesignRequest, EstimatorKind, ExplicitGains, Filters, Structure,
};
pub use tuning::{Coefficients, Design, EstimatorCoefficients};
