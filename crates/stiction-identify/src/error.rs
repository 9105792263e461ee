//! Typed errors of the identification crate: every variant names the input and what is wrong.

/// Why a filter, a least-squares solution or an identification was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IdentError {
    /// A parameter is NaN, infinite or outside its admissible range.
    #[error("`{field}` = {value} is out of range: {constraint}")]
    InvalidParameter {
        /// Parameter name as in the API.
        field: &'static str,
        /// The value given (as f64; integer parameters converted).
        value: f64,
        /// The constraint it breaks.
        constraint: &'static str,
    },
    /// A sample of an input signal is NaN or infinite.
    #[error("`{field}` has a non-finite sample at index {index}")]
    NonFiniteInput {
        /// Input name as in the API.
        field: &'static str,
        /// Index of the first non-finite sample.
        index: usize,
    },
    /// Two inputs that must have one sample per instant differ in length.
    #[error("`{a}` has {len_a} samples but `{b}` has {len_b}")]
    LengthMismatch {
        /// First input name.
        a: &'static str,
        /// Its length.
        len_a: usize,
        /// Second input name.
        b: &'static str,
        /// Its length.
        len_b: usize,
    },
    /// A signal is too short for what is asked of it.
    #[error("`{field}` has {len} samples, {needed} needed: {reason}")]
    TooShort {
        /// Input name as in the API.
        field: &'static str,
        /// Samples given.
        len: usize,
        /// Samples needed (at least).
        needed: usize,
        /// Why that many are needed.
        reason: &'static str,
    },
    /// A least-squares problem has no more rows than unknowns: no residual degree of freedom.
    #[error(
        "least squares with {rows} rows for {columns} unknowns: more rows than unknowns needed"
    )]
    TooFewRows {
        /// Rows (equations).
        rows: usize,
        /// Columns (unknowns).
        columns: usize,
    },
    /// A regressor column is zero or (numerically) a combination of the columns before it.
    #[error("regressor column {column} (`{name}`) is not excited: {reason}")]
    RankDeficient {
        /// Column index in the regressor.
        column: usize,
        /// The parameter of that column (`column <index>` when unnamed).
        name: String,
        /// What makes it so.
        reason: String,
    },
    /// The static map found fewer constant-speed stretches than the fit has parameters.
    #[error("{found} constant-speed stretches found, {needed} needed for the static friction fit")]
    TooFewStretches {
        /// Stretches found.
        found: usize,
        /// Stretches needed.
        needed: usize,
    },
    /// A result overflowed (inputs too large for f64 arithmetic); nothing non-finite is returned.
    #[error("{what} is not finite (inputs too large for f64 arithmetic)")]
    NonFiniteResult {
        /// Which result.
        what: &'static str,
    },
    /// The Levenberg-Marquardt fit of the static map failed.
    #[error("static friction fit failed: {0}")]
    Fit(String),
}

/// Checks that every sample of `x` is finite.
pub(crate) fn check_finite(field: &'static str, x: &[f64]) -> Result<(), IdentError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(IdentError::NonFiniteInput { field, index }),
        None => Ok(()),
    }
}

/// Checks that a real parameter is finite and strictly positive.
pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), IdentError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(IdentError::InvalidParameter {
            field,
            value,
            constraint: "must be finite and > 0",
        })
    }
}
