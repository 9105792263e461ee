//! Typed errors of the design crate: every variant names the field and the constraint it broke.

/// Why a design, a discretization or an analysis was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A parameter is NaN or infinite.
    #[error("`{field}` must be finite (got {value})")]
    NonFinite {
        /// Field name as in the API.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A time constant, gain or ratio that must be strictly positive is not.
    #[error("`{field}` must be > 0 (got {value})")]
    NotPositive {
        /// Field name as in the API.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter is outside its admissible range; `constraint` says which.
    #[error("`{field}` = {value} is out of range: {constraint}")]
    OutOfRange {
        /// Field name as in the API.
        field: &'static str,
        /// The value given (NaN when the field is missing or not a number).
        value: f64,
        /// The constraint it breaks.
        constraint: &'static str,
    },
    /// Structure B with a free `te` larger than the `km = 0` value would need `km < 0`.
    #[error(
        "`te` = {te} gives `km` = {km} < 0: with acceleration feedback `te` must be <= {te_max} \
         (the km = 0 value TS/(D3 D2) or TS/(D4 D3 D2))"
    )]
    NegativeKm {
        /// The `te` given (s).
        te: f64,
        /// The `km` it would need (< 0).
        km: f64,
        /// The largest admissible `te` (s), the `km = 0` value.
        te_max: f64,
    },
    /// A parameter was given that the chosen structure does not use.
    #[error("`{field}` does not apply to structure {structure}")]
    NotApplicable {
        /// Field name as in the API.
        field: &'static str,
        /// `A`, `B` or `C`.
        structure: &'static str,
    },
    /// The exact sampled-data loop has a pole on or outside the unit circle.
    #[error(
        "exact discrete loop of {structure} is unstable: largest |z| = {max_pole_magnitude:.6}"
    )]
    Unstable {
        /// Structure name (`A`, `B/<estimator>`, `C`).
        structure: String,
        /// Largest `|z|` of the exact discrete loop.
        max_pole_magnitude: f64,
    },
    /// The exact sampled-data loop is stable but its least damped significant pole is below the limit.
    #[error(
        "exact discrete loop of {structure} is poorly damped: damping {damping:.4} < {limit} \
         (pole |z| = {pole_magnitude:.6})"
    )]
    PoorlyDamped {
        /// Structure name (`A`, `B/<estimator>`, `C`).
        structure: String,
        /// Least damping ratio of a significant pole.
        damping: f64,
        /// The limit it is below.
        limit: f64,
        /// `|z|` of that pole.
        pole_magnitude: f64,
    },
    /// No default could be found on the search grid that satisfies the acceptance rule.
    #[error("no admissible `{field}` on the default search grid for {structure}")]
    NoAdmissibleDefault {
        /// The parameter that has no admissible default.
        field: &'static str,
        /// Structure name.
        structure: String,
    },
    /// The control crate refused the coefficients (should not happen for validated designs).
    #[error("stiction-control rejected the coefficients: {0}")]
    Control(#[from] stiction_control::Error),
    /// A numerical step failed (singular matrix, non-convergent Schur iteration, ...).
    #[error("numerical failure: {0}")]
    Numerical(&'static str),
}

/// Checks `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, DesignError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(DesignError::NotPositive { field, value })
    }
}

/// Checks `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DesignError::NonFinite { field, value })
    }
}
