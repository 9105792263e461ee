//! Integration tests of stiction-identify, each against an independent truth: scipy's outputs
//! (committed fixtures), exact solutions, Monte Carlo statistics, synthetic records generated
//! from a known force law.

mod common;
mod errors;
mod finite;
mod idim;
mod lm;
mod lsq;
mod scipy;
mod static_map;
