#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]

pub mod discretize;
pub mod error;
pub mod linalg;
pub mod optimum;
pub mod plant;

pub use error::DesignError;
pub use optimum::{
    DampingOptimum, FreeParameter, LoopMode, Tuning, characteristic_polynomial, normalized,
    table_one,
};
pub use plant::{Drive, ZohPlant};
