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
    /// The run spent more integration work than its budget ([`crate::WorkBudget::max_steps`]):
    /// steps (accepted and rejected), event-search evaluations, stick phases and closed-form
    /// pieces. `mostly` says where most of it went, `cause` the likely reason.
    #[error(
        "integration work budget of {limit} steps exhausted at t = {} s, mostly in {}; likely \
         cause: {cause}",
        Num(*.time),
        .mostly.describe()
    )]
    StepBudget {
        /// The budget, in work units (steps).
        limit: u64,
        /// Simulation time in s where it ran out.
        time: f64,
        /// The kind of work that took the largest share.
        mostly: WorkKind,
        /// The likely cause, from where the work went and the plant's constants.
        cause: LikelyCause,
    },
    /// The caller's deadline ([`crate::WorkBudget::deadline`]) passed before the run finished.
    #[error("deadline passed at t = {time} s of the run (after {work} integration steps)")]
    Deadline {
        /// Simulation time in s reached.
        time: f64,
        /// Work units spent until then.
        work: u64,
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

/// The kinds of integration work the budget counts (see [`crate::Hybrid::work`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WorkKind {
    /// Dormand-Prince 8(5,3) steps of slip phases (accepted or rejected).
    Slip,
    /// Slip steps with the current loop taken exactly (Dormand-Prince 5(4) or RODAS4 on the
    /// mechanics).
    StiffSlip,
    /// RODAS4 steps of LuGre (dynamic friction).
    Dynamic,
    /// Evaluations of the event searches: zero-speed location, dip search, breakaway search.
    Events,
    /// Stick phases and closed-form slip pieces.
    ClosedForm,
}

impl WorkKind {
    /// Number of kinds.
    pub const COUNT: usize = 5;
    /// Every kind, in index order.
    pub const ALL: [WorkKind; WorkKind::COUNT] = [
        WorkKind::Slip,
        WorkKind::StiffSlip,
        WorkKind::Dynamic,
        WorkKind::Events,
        WorkKind::ClosedForm,
    ];

    /// What the work is, in words.
    pub fn describe(self) -> &'static str {
        match self {
            WorkKind::Slip => "explicit slip steps (Dormand-Prince on m1, w, a)",
            WorkKind::StiffSlip => "stiff slip steps (exact current loop)",
            WorkKind::Dynamic => "LuGre (RODAS4) steps",
            WorkKind::Events => "stick/slip event searches",
            WorkKind::ClosedForm => "stick phases and closed-form slip pieces",
        }
    }
}

/// Why a run needed more work than its budget: the plant's time constants, cogging or load
/// against the sampling interval `T` (the interval of the integrator's calls).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LikelyCause {
    /// The slip dynamics are stiff (`T max(1/Tei, |d mf/dw|/TM)` above
    /// [`crate::STIFF_SLIP_RATIO`]) and the explicit integrator was chosen
    /// ([`crate::SlipIntegrator::Explicit`]) or the friction slope is extreme.
    StiffSlip {
        /// `Tei` (s).
        tei: f64,
        /// `TM` (s).
        tm: f64,
        /// `T` (s).
        sample_time: f64,
    },
    /// Cogging whose stiffness `sqrt(2 pi p |A| / (TM TB))` is far above the sampling rate.
    FastCogging {
        /// Periods per unit of position `p`.
        periods_per_unit: f64,
        /// `T` (s).
        sample_time: f64,
    },
    /// A load sine far above the sampling rate.
    FastLoad {
        /// Its frequency (Hz).
        frequency_hz: f64,
        /// `T` (s).
        sample_time: f64,
    },
    /// Stick/slip switches in rapid succession.
    Chattering {
        /// `T` (s).
        sample_time: f64,
    },
    /// None of the above stands out.
    Unresolved {
        /// `Tei` (s).
        tei: f64,
        /// `TM` (s).
        tm: f64,
        /// `T` (s).
        sample_time: f64,
    },
}

impl core::fmt::Display for LikelyCause {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            LikelyCause::StiffSlip {
                tei,
                tm,
                sample_time,
            } => write!(
                f,
                "slip dynamics too stiff for the explicit integrator (Tei = {} s, TM = {} s, \
                 T = {} s), or friction varying faster than the sampling",
                Num(tei),
                Num(tm),
                Num(sample_time)
            ),
            LikelyCause::FastCogging {
                periods_per_unit,
                sample_time,
            } => write!(
                f,
                "cogging varying much faster than the sampling ({} periods per unit of position, \
                 T = {} s): the steps must resolve every period",
                Num(periods_per_unit),
                Num(sample_time)
            ),
            LikelyCause::FastLoad {
                frequency_hz,
                sample_time,
            } => write!(
                f,
                "load torque varying much faster than the sampling (sine at {} Hz, T = {} s): \
                 the steps must resolve every period",
                Num(frequency_hz),
                Num(sample_time)
            ),
            LikelyCause::Chattering { sample_time } => write!(
                f,
                "stick/slip switches in rapid succession (chattering at zero speed: a torque \
                 hovering at the breakaway level, or a fast load or cogging; T = {} s)",
                Num(sample_time)
            ),
            LikelyCause::Unresolved {
                tei,
                tm,
                sample_time,
            } => write!(
                f,
                "friction, cogging or load varying much faster than the sampling (Tei = {} s, \
                 TM = {} s, T = {} s)",
                Num(tei),
                Num(tm),
                Num(sample_time)
            ),
        }
    }
}

/// A number in a message, to 6 significant digits; exponent form outside `[1e-3, 1e6)`.
struct Num(f64);

impl core::fmt::Display for Num {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let v = self.0;
        if !v.is_finite() || v == 0.0 {
            return write!(f, "{v}");
        }
        let r: f64 = format!("{v:.5e}").parse().unwrap_or(v);
        if (1e-3..1e6).contains(&r.abs()) {
            write!(f, "{r}")
        } else {
            write!(f, "{r:e}")
        }
    }
}
