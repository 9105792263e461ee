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
    #[error("`{field}` must be > 0 (got {})", Shown(*.value, None))]
    NotPositive {
        /// Field name as in the API.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter is outside its admissible range; `constraint` says which.
    #[error("`{field}` = {} is out of range: {constraint}", Shown(*.value, None))]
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
        "`te` = {} gives `km` = {} < 0: with acceleration feedback `te` must be <= {} \
         (the km = 0 value TS/(D3 D2) or TS/(D4 D3 D2))",
        Shown(*.te, None), Shown(*.km, None), Shown(*.te_max, None)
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
        "exact discrete loop of {structure} is unstable: largest |z| = {}",
        Shown(*.max_pole_magnitude, Some(6))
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
         (pole |z| = {})",
        Shown(*.pole_magnitude, Some(6))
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
    #[error(
        "no admissible `{field}` on the default search grid {} to {} for {structure} (damping \
         demanded {})",
        Shown(.search.searched.0, None), Shown(.search.searched.1, None), .search.damping
    )]
    NoAdmissibleDefault {
        /// The parameter that has no admissible default.
        field: &'static str,
        /// Structure name.
        structure: String,
        /// What the search saw.
        search: Box<DefaultSearch>,
    },
    /// Candidates of the default search pass the damping rule, but none meets the torque-noise
    /// budget.
    #[error(
        "no admissible default of {structure} meets `torque_noise_budget` = {} (per-unit rms \
         torque): the least noisy candidate gives {:.3e}; raise the budget, or give the filter \
         constant and `km`",
        Shown(*.budget, None), .least_noise
    )]
    NoiseBudget {
        /// Structure name.
        structure: String,
        /// The budget (per-unit rms torque).
        budget: f64,
        /// The smallest rms torque-reference noise among the candidates that pass the damping
        /// rule (per-unit torque).
        least_noise: f64,
    },
    /// The control crate refused the coefficients (should not happen for validated designs).
    #[error("stiction-control rejected the coefficients: {0}")]
    Control(#[from] stiction_control::Error),
    /// A matrix of the design or analysis cannot be handled in double precision: an entry is not
    /// finite, or its squared norm overflows (balancing, Schur and Lyapunov all square entries).
    /// The inputs span too many orders of magnitude (a gain or time constant far outside any
    /// drive).
    #[error(
        "{what} is too large for double precision (largest |entry| {}: its squared norm is not \
         finite); the drive constants or gains span too many orders of magnitude",
        Shown(*.largest, None)
    )]
    Overflow {
        /// The matrix (or polynomial) refused.
        what: &'static str,
        /// Its largest absolute entry (infinite or NaN when an entry is not finite).
        largest: f64,
    },
    /// An iterative routine did not converge within its iteration cap.
    #[error("{routine} did not converge within {iterations} iterations")]
    IterationLimit {
        /// The routine (balancing, Schur QR iteration, ...).
        routine: &'static str,
        /// The cap it reached.
        iterations: usize,
    },
    /// A numerical step failed (singular matrix, ...).
    #[error("numerical failure: {0}")]
    Numerical(&'static str),
}

/// What a default search that found nothing saw (see [`DesignError::NoAdmissibleDefault`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DefaultSearch {
    /// The first and last value of the field searched (filter constants in s, `Km` plain).
    pub searched: (f64, f64),
    /// The other design input as given (`("km", 2.5)`, `("te", 0.004)`), if one was.
    pub given: Option<(&'static str, f64)>,
    /// The damping every significant pole of a candidate's loop had to reach:
    /// `max(DEFAULT_TARGET_DAMPING, min_damping)`.
    pub damping: f64,
    /// The best least damping among the candidates whose loop is stable (`None`: none is).
    pub best_damping: Option<f64>,
    /// The observer's `Teo`: the least ratio of its noise gain to the ideal estimator's among the
    /// candidates damped enough (`None`: none was damped enough, or another field).
    pub noise_ratio: Option<f64>,
}

/// A number in a message: as is (or with `decimals`) when moderate, in exponent form to 6
/// significant digits when its magnitude is at least 1e6 or below 1e-4 (never a 300-digit
/// expansion).
pub(crate) struct Shown(pub f64, pub Option<usize>);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v.is_finite() && v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
            // 6 significant digits, shortest form (1e-300, 8.64665e156)
            let r: f64 = format!("{v:.5e}").parse().unwrap_or(v);
            write!(f, "{r:e}")
        } else if let Some(d) = self.1 {
            write!(f, "{v:.d$}")
        } else {
            write!(f, "{v}")
        }
    }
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

#[cfg(test)]
mod tests {
    use super::Shown;

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(Shown(1e308, None).to_string(), "1e308");
        assert_eq!(Shown(-1e-300, None).to_string(), "-1e-300");
        assert_eq!(
            Shown(8.646647167633873e156, None).to_string(),
            "8.64665e156"
        );
        assert_eq!(Shown(0.75342, Some(6)).to_string(), "0.753420");
        assert_eq!(Shown(-2.5, None).to_string(), "-2.5");
        assert_eq!(Shown(0.0, None).to_string(), "0");
        assert_eq!(Shown(f64::INFINITY, None).to_string(), "inf");
        assert_eq!(Shown(2.16e97, Some(6)).to_string(), "2.16e97");
    }
}
