#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod error;
pub mod filter;
pub mod idim;
pub mod lm;
pub mod lsq;
pub mod static_map;

pub use error::IdentError;
pub use filter::{Sos, decimate, decimation_lowpass, sosfilt, sosfiltfilt};
pub use idim::{
    Estimate, FilteredMotion, IdimOptions, IdimResult, Param, RigidModel, default_decimation,
    default_edge_samples, default_lowpass_hz, filtered_motion, idim_ls, idim_ls_filtered,
};
pub use lm::{FitError, FitOptions, FitResult, Termination, fit, fit_batched};
pub use lsq::{LsqSolution, solve, solve_named};
pub use static_map::{
    Breakaway, BreakawayEvent, BreakawayOptions, StaticPoint, StretchOptions, StribeckEstimate,
    StribeckFit, StribeckParam, breakaway, constant_speed_points, fit_stribeck, stribeck,
};
