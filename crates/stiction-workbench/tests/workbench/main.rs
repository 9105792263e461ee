//! Integration tests of stiction-workbench: the engine against the design crate's exact discrete
//! loop, allocation in the stepping loop, the scenario format and its schema, plausibility ranges,
//! physical units, lab records, what the figures show of a run.

mod alloc;
mod bounded;
mod compensation;
mod controller;
mod design_loop;
mod identify;
mod inputs;
mod noise_budget;
mod ranges;
mod records;
mod schema;
mod units;
mod view;

/// Largest absolute value.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Largest absolute difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}
