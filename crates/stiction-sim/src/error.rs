//! Typed errors: a bad parameter (named, with the violated constraint) and run-time failures.

use thiserror::Error;

/// A parameter that violates its constraint, found once at construction.
///
/// `Display` reads like `plant.tm must be > 0, got -1`, or with a field of a compound parameter
/// (a signal) `plant.load.max_speed must be > 0, got 0`: `<param>[.<field>] must be <constraint>,
/// got <value>`.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub struct ParamError {
    /// Dotted parameter name, e.g. `plant.tm`, `friction.karnopp.coulomb`; for a compound parameter
    /// (a [`crate::Signal`]) its name, e.g. `plant.load`, with the offending part in `field`.
    pub param: &'static str,
    /// The field of a compound parameter, e.g. `max_speed` of a trapezoid signal; `None` for a plain
    /// parameter. [`ParamError::name`] joins both.
    pub field: Option<&'static str>,
    /// The constraint in words, e.g. `> 0`, `finite`, `<= friction.stribeck.breakaway`.
    pub constraint: &'static str,
    /// The offending value.
    pub value: f64,
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.field {
            Some(field) => write!(f, "{}.{field}", self.param)?,
            None => f.write_str(self.param)?,
        }
        write!(f, " must be {}, got {}", self.constraint, self.value)
    }
}

impl ParamError {
    pub(crate) fn new(param: &'static str, constraint: &'static str, value: f64) -> Self {
        Self {
            param,
            field: None,
            constraint,
            value,
        }
    }

    /// The full dotted name, `param` or `param.field`, e.g. `plant.load.max_speed`.
    pub fn name(&self) -> String {
        match self.field {
            Some(field) => format!("{}.{field}", self.param),
            None => self.param.to_string(),
        }
    }

    /// The same error located at `field` of the compound parameter `param`.
    pub(crate) fn at(self, field: &'static str) -> Self {
        Self {
            field: Some(field),
            ..self
        }
    }
}

/// `Ok` if `value` is finite.
pub(crate) fn finite(param: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::new(param, "finite", value))
    }
}

/// `Ok` if `value` is finite and `> 0`.
pub(crate) fn positive(param: &'static str, value: f64) -> Result<f64, ParamError> {
    finite(param, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(param, "> 0", value))
    }
}

/// `Ok` if `value` is finite and `>= 0`.
pub(crate) fn non_negative(param: &'static str, value: f64) -> Result<f64, ParamError> {
    finite(param, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(param, ">= 0", value))
    }
}

/// Failure of a simulation run.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum SimError {
    /// A parameter of the plant, friction model, signal or engine configuration is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A state or an input became NaN or infinite; the run stops before recording it.
    #[error("non-finite {what} at t = {time} s")]
    NonFinite {
        /// Which quantity: `controller output`, `plant state`, ...
        what: &'static str,
        /// Simulation time in s where it was detected.
        time: f64,
    },
    /// The adaptive step size fell below the representable resolution of time.
    #[error("integration step size underflow at t = {time} s")]
    StepUnderflow {
        /// Simulation time in s.
        time: f64,
    },
    /// More stick/slip switches inside one sampling interval than the configured limit (Zeno behaviour).
    #[error("more than {limit} friction mode switches within one sample at t = {time} s")]
    TooManyEvents {
        /// The limit, [`crate::IntegratorConfig::max_events_per_sample`].
        limit: u32,
        /// Simulation time in s.
        time: f64,
    },
}
