//! The validated [`Scenario`]: a drive, a friction model, a test (reference, load) and the
//! structures to compare; and [`Scenario::run`], which designs each structure with
//! `stiction-design` and simulates it with the [`Engine`] under the `stiction-control` cascade.
//!
//! A scenario file (TOML or JSON, parsed by [`crate::input`]) is turned into one `Scenario`; every
//! constraint is checked once by [`Scenario::validate`], with errors named by the file's keys
//! (`drive.tm must be > 0, got -1`). Everything downstream trusts it.
//!
//! Model error: the design uses `design_tm` (the `TM` the engineer believes), the plant the true
//! `plant.tm`; a file's `drive.tm_error = 0.2` gives `design_tm = 1.2 TM`.

use std::fmt;

use stiction_design::error::DefaultSearch;
use stiction_design::{
    Design, DesignError, DesignRequest, Drive, LoopMode, Structure, design as run_design, evaluate,
};

use stiction_sim::{
    CascadeController, Engine, EngineConfig, Friction, FrictionModel, ParamError, Plant, Signal,
    SimError, Trace,
};

use crate::compensation::Compensation;
use crate::message::{fixed, num};
use crate::metrics::{self, Metrics, MetricsConfig};
use crate::ranges::{MAX_NAME_CHARS, MAX_SAMPLES};
use crate::units::Units;

/// One structure to design and simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct StructureSpec {
    /// Display name (unique within the scenario), e.g. `A`, `B observer`.
    pub name: String,
    /// The design request (its `drive` is the design model: `design_tm`, not the true `TM`; its
    /// `encoder_quantum` and `position_noise` the engine's, as the parser sets them).
    pub request: DesignRequest,
    /// A test signal added at the controller output (controller units, after the limit), as in
    /// an identification experiment; `None` in normal operation.
    pub injected: Option<Signal>,
    /// Friction compensation added to the designed cascade (none: the paper's structure).
    pub compensation: Compensation,
}

/// A validated scenario. Build it with a struct literal, then call [`Scenario::validate`]
/// (the `stiction` binary does both when it reads a file).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name, non-empty.
    pub name: String,
    /// Simulated time in s, `> 0`.
    pub duration: f64,
    /// Speed or position control.
    pub mode: LoopMode,
    /// The true plant (its `tm` is the true `TM`), torque limit, load, cogging.
    pub plant: Plant,
    /// Friction model of the plant.
    pub friction: FrictionModel,
    /// Sampling time, encoder quantum, seeded noise, integrator.
    pub engine: EngineConfig,
    /// `TM` used for the design (s, `> 0`); equals `plant.tm` without model error.
    pub design_tm: f64,
    /// Reference: position `aR(t)` in position mode, speed `wR(t)` in speed mode.
    pub reference: Signal,
    /// Structures, in report order; names unique.
    pub structures: Vec<StructureSpec>,
    /// Free text: what the scenario is about and why its parameters were chosen.
    pub description: String,
    /// Start of the steady-state window of the metrics (s, `0 <= window_start < duration`).
    pub window_start: f64,
    /// Stuck-speed band of the metrics for models without an exact stick mode (in the scenario's
    /// speed unit, `> 0`: the metrics are computed on the trace in the scenario's units).
    pub stick_speed: f64,
    /// The metric that sums up this scenario in the study's main table (one of
    /// [`metrics::FIELD_NAMES`]).
    pub headline: String,
    /// The units the scenario was written in; the plant, engine, signals and designs above are
    /// per-unit, and every result ([`Run::trace`], metrics) is in these units.
    pub units: Units,
}

/// A scenario that cannot be run as given.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioError {
    /// A value violates its constraint: `field must be constraint, got value`.
    Invalid {
        /// Key path as in the scenario file (`drive.tm`, `structure[2].te`).
        field: String,
        /// The constraint in words (`> 0`, `>= friction.coulomb`).
        constraint: String,
        /// The offending value, as written.
        value: String,
    },
    /// The design of a structure is impossible (e.g. `te` making `Km < 0`, an unstable loop).
    Design {
        /// Structure name.
        structure: String,
        /// Why.
        error: DesignError,
    },
    /// The designed cascade's coefficients were rejected by the controller's own validation.
    Controller {
        /// Structure name.
        structure: String,
        /// Why.
        error: stiction_control::Error,
    },
    /// Explicit gains whose exact discrete loop is unstable: no analysis or simulation of them
    /// means anything.
    Unstable {
        /// Structure name.
        structure: String,
        /// Largest `|z|` of the exact discrete loop (`>= 1`).
        max_pole_magnitude: f64,
        /// The poles on or outside the unit circle, `(re, im)`.
        unstable_poles: Vec<(f64, f64)>,
    },
    /// A run failed (non-finite state, too many events).
    Run {
        /// Structure name.
        structure: String,
        /// Why.
        error: SimError,
    },
    /// A metric of a finished run is not finite (it overflowed): the run counts as failed, a
    /// non-finite number never reaches an output.
    Metric {
        /// Structure name.
        structure: String,
        /// The metric's name (one of [`metrics::FIELD_NAMES`]).
        metric: &'static str,
    },
}

/// A [`SimError`] with its numbers formatted as every message formats them ([`num`]).
fn sim_error_text(e: &SimError) -> String {
    match e {
        SimError::NonFinite { what, time } => format!("non-finite {what} at t = {} s", num(*time)),
        SimError::StepUnderflow { time } => {
            format!("integration step size underflow at t = {} s", num(*time))
        }
        SimError::TooManyEvents { limit, time } => format!(
            "more than {limit} friction mode switches within one sample at t = {} s",
            num(*time)
        ),
        other => other.to_string(),
    }
}

/// A [`DesignError`] with its numbers formatted as every message formats them.
fn design_error_text(e: &DesignError) -> String {
    match e {
        DesignError::NegativeKm { te, km, te_max } => format!(
            "`te` = {} gives `km` = {} < 0: with acceleration feedback `te` must be <= {} (the \
             km = 0 value TS/(D3 D2) or TS/(D4 D3 D2))",
            num(*te),
            num(*km),
            num(*te_max)
        ),
        DesignError::Unstable {
            structure,
            max_pole_magnitude,
        } => format!(
            "exact discrete loop of {structure} is unstable: largest |z| = {}",
            fixed(*max_pole_magnitude, 6)
        ),
        DesignError::PoorlyDamped {
            structure,
            damping,
            limit,
            pole_magnitude,
        } => format!(
            "exact discrete loop of {structure} is poorly damped: damping {} < {} (pole |z| = {})",
            fixed(*damping, 4),
            num(*limit),
            fixed(*pole_magnitude, 6)
        ),
        DesignError::NoiseBudget {
            structure,
            budget,
            least_noise,
        } => format!(
            "no admissible default of {structure} meets `torque_noise_budget` = {} (per-unit rms \
             torque): the least noisy candidate gives {}; raise the budget, or give the filter \
             constant and `km`",
            num(*budget),
            num(*least_noise)
        ),
        DesignError::NoAdmissibleDefault {
            field,
            structure,
            search,
        } => no_default_text(field, structure, search),
        other => other.to_string(),
    }
}

/// Why the default search of `field` found nothing, and what to give instead.
fn no_default_text(field: &str, structure: &str, search: &DefaultSearch) -> String {
    use stiction_design::defaults::{DEFAULT_TARGET_DAMPING, OBSERVER_NOISE_RATIO};
    let DefaultSearch {
        searched,
        given,
        damping,
        best_damping,
        noise_ratio,
    } = *search;
    // The file's key of a filter constant: `tf` for every structure's own filter.
    let key = |f: &str| if f.starts_with("tf") { "tf" } else { f }.to_string();
    let field = key(field);
    let with = given
        .map(|(k, v)| format!(" with `{}` = {}", key(k), num(v)))
        .unwrap_or_default();
    let unit = if field == "km" { "" } else { " s" };
    let grid = format!(
        "`{field}` = {} to {}{unit}",
        num(searched.0),
        num(searched.1)
    );
    let head = format!("no default `{field}` for {structure}{with}: of {grid}");
    if let Some(r) = noise_ratio {
        return format!(
            "{head}, every one damped enough gives an observer noise gain at least {} times the \
             ideal estimator's (the default allows {}); give `teo` (it moves no pole of the loop, \
             only its noise), or a smaller `km`",
            fixed(r, 2),
            num(OBSERVER_NOISE_RATIO)
        );
    }
    let raised = damping > DEFAULT_TARGET_DAMPING;
    let demanded = if raised {
        format!("the damping {} demanded by `min_damping`", num(damping))
    } else {
        format!("the damping {} of the default rule", num(damping))
    };
    let found = match best_damping {
        Some(b) => format!("none reaches {demanded} (the best reaches {})", fixed(b, 3)),
        None => "none gives a stable loop".into(),
    };
    let mut fixes = Vec::new();
    if raised {
        fixes.push(match best_damping {
            Some(b) if b > 0.0 => format!("lower `min_damping` to at most {}", fixed(b, 3)),
            _ => "lower `min_damping`".into(),
        });
    }
    let filtered = structure.contains("filtered") || structure.contains("double-derivative");
    fixes.push(match given {
        Some(("km", _)) => "give a smaller `km` (or a `te`)".into(),
        Some(("te", _)) => "give a larger `te` (or a `km`)".into(),
        Some((f, _)) => format!("give another `{}`, or a `km`", key(f)),
        None if field == "tf" && !filtered => "give `tf`".into(),
        None if filtered => "give `tf` and `km` (or `te`)".into(),
        None if field == "km" => "give `km` (or `te`)".into(),
        None => format!("give `{field}` and `km` (or `te`)"),
    });
    format!("{head}, {found}; {}", fixes.join(", or "))
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Invalid {
                field,
                constraint,
                value,
            } => write!(f, "{field} must be {constraint}, got {value}"),
            ScenarioError::Design { structure, error } => {
                write!(
                    f,
                    "structure \"{structure}\": design impossible: {}",
                    design_error_text(error)
                )
            }
            ScenarioError::Controller { structure, error } => {
                write!(f, "structure \"{structure}\": invalid controller: {error}")
            }
            ScenarioError::Unstable {
                structure,
                max_pole_magnitude,
                unstable_poles,
            } => {
                let poles: Vec<String> = unstable_poles
                    .iter()
                    .map(|&(re, im)| match im {
                        0.0 => fixed(re, 5),
                        _ => format!(
                            "{}{}{}j",
                            fixed(re, 5),
                            if im < 0.0 { "-" } else { "+" },
                            fixed(im.abs(), 5)
                        ),
                    })
                    .collect();
                write!(
                    f,
                    "structure \"{structure}\": the explicit gains give an unstable exact \
                     discrete loop (largest |z| = {} >= 1; poles on or outside the unit circle: \
                     {}); change the gains (ti, kw, ka, km) until every |z| < 1",
                    fixed(*max_pole_magnitude, 6),
                    poles.join(", ")
                )
            }
            ScenarioError::Run { structure, error } => {
                write!(
                    f,
                    "structure \"{structure}\": run failed: {}",
                    sim_error_text(error)
                )
            }
            ScenarioError::Metric { structure, metric } => write!(
                f,
                "structure \"{structure}\": run failed: the metric {metric} is not finite (it \
                 overflowed); the run's errors are too large to sum"
            ),
        }
    }
}

impl std::error::Error for ScenarioError {}

impl ScenarioError {
    /// An [`ScenarioError::Invalid`] whose key is put under `prefix` (`injected.amplitude` ->
    /// `structure[2].injected.amplitude`); other errors unchanged.
    fn renamed(self, prefix: &str) -> Self {
        match self {
            ScenarioError::Invalid {
                field,
                constraint,
                value,
            } => ScenarioError::Invalid {
                field: format!("{prefix}.{field}"),
                constraint,
                value,
            },
            e => e,
        }
    }

    /// An [`ScenarioError::Invalid`] for a numeric value.
    pub fn invalid(field: impl Into<String>, constraint: impl Into<String>, value: f64) -> Self {
        ScenarioError::Invalid {
            field: field.into(),
            constraint: constraint.into(),
            value: num(value),
        }
    }
    /// `true` for errors caused by the input (bad value or impossible design), `false` for a
    /// failed run.
    pub fn is_input_error(&self) -> bool {
        !matches!(
            self,
            ScenarioError::Run { .. } | ScenarioError::Metric { .. }
        )
    }
}

fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(field, "> 0", v))
    }
}

/// Sim-crate parameter names -> scenario-file keys (the one translation table). Friction
/// parameters `friction.<model>.<name>` map to `friction.<name>` (`breakaway` is `static`),
/// see [`Scenario::file_error`].
const FILE_KEYS: [(&str, &str); 11] = [
    ("plant.tm", "drive.tm"),
    ("plant.tb", "drive.tb"),
    ("plant.tei", "drive.tei"),
    ("plant.torque_limit", "drive.torque_limit"),
    ("plant.cogging.amplitude", "cogging.amplitude"),
    ("plant.cogging.periods_per_unit", "cogging.periods"),
    ("plant.cogging.phase", "cogging.phase"),
    ("plant.load", "load"),
    ("engine.sample_time", "drive.sample_time"),
    ("engine.encoder_quantum", "drive.encoder_resolution"),
    ("engine.noise.std_dev", "drive.noise"),
];

/// Signal fields whose file key differs (a table's rows come from its `file`).
const SIGNAL_FIELD_KEYS: [(&str, &str); 3] = [
    ("frequency_hz", "frequency"),
    ("time", "file"),
    ("value", "file"),
];

impl Scenario {
    /// A sim-crate [`ParamError`] as a [`ScenarioError::Invalid`] naming the file's key.
    fn file_error(&self, e: ParamError) -> ScenarioError {
        let param = match e.param.strip_prefix("friction.") {
            Some(rest) => match rest.rsplit('.').next() {
                Some("breakaway") => "friction.static".to_string(),
                Some(name) => format!("friction.{name}"),
                None => e.param.to_string(),
            },
            None => FILE_KEYS
                .iter()
                .find(|(sim, _)| *sim == e.param)
                .map_or(e.param, |(_, key)| key)
                .to_string(),
        };
        let field = match e.field {
            Some(f) => {
                let f = SIGNAL_FIELD_KEYS
                    .iter()
                    .find(|(sim, _)| *sim == f)
                    .map_or(f, |(_, key)| key);
                format!("{param}.{f}")
            }
            None => param,
        };
        let coulomb = self.units.torque_out()
            * match self.friction {
                FrictionModel::Karnopp(k) => k.coulomb,
                FrictionModel::Stribeck(s) => s.coulomb,
                FrictionModel::LuGre(l) => l.curve.coulomb,
                _ => 0.0,
            };
        let (field, value) = self.in_file_units(field, e.value);
        let e = ParamError { value, ..e };
        match e.constraint {
            ">= the Coulomb torque" => ScenarioError::invalid(
                field,
                format!(">= friction.coulomb ({})", num(coulomb)),
                e.value,
            ),
            "a non-empty table" => ScenarioError::Invalid {
                field: format!("{field}.file"),
                constraint: "a table with at least one row".into(),
                value: "no rows".into(),
            },
            c => ScenarioError::invalid(field, c, e.value),
        }
    }

    /// A key and its per-unit value as the file wrote them: in an SI scenario the value times its
    /// base (by the key's dimension), and the linear form's `force_limit` for the torque limit.
    fn in_file_units(&self, field: String, v: f64) -> (String, f64) {
        let u = &self.units;
        if u.is_per_unit() {
            return (field, v);
        }
        let last = field.rsplit('.').next().unwrap_or_default();
        let timing = matches!(last, "start" | "frequency" | "phase" | "file");
        let k = match field.as_str() {
            "drive.torque_limit" | "friction.static" | "friction.coulomb" | "cogging.amplitude" => {
                u.torque_out()
            }
            "friction.viscous" | "friction.sigma0" | "friction.sigma1" | "friction.sigma2" => {
                u.torque_per_speed_out()
            }
            "friction.stribeck_speed" => u.speed_out(),
            f if f.starts_with("load.") && !timing => u.torque_out(),
            f if f.starts_with("reference.") && !timing && self.mode == LoopMode::Speed => {
                u.speed_out()
            }
            _ => 1.0,
        };
        let field = if field == "drive.torque_limit" && u.system == crate::UnitSystem::Linear {
            "drive.force_limit".to_string()
        } else {
            field
        };
        (field, v * k)
    }

    /// The design model of the drive: `design_tm`, and the plant's `TB`, `Tei`, `T`.
    pub fn design_drive(&self) -> Drive {
        Drive {
            tm: self.design_tm,
            tb: self.plant.tb,
            tei: self.plant.tei,
            sample_time: self.engine.sample_time,
        }
    }

    /// Checks every constraint once, naming the scenario file's keys.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.name.trim().is_empty() {
            return Err(ScenarioError::Invalid {
                field: "name".into(),
                constraint: "non-empty".into(),
                value: "\"\"".into(),
            });
        }
        check_name(
            "name",
            &self.name,
            "the scenario's file names, e.g. its SVG",
        )?;
        positive("duration", self.duration)?;
        if !(self.window_start.is_finite()
            && self.window_start >= 0.0
            && self.window_start < self.duration)
        {
            return Err(ScenarioError::invalid(
                "metrics.window_start",
                format!(">= 0 and < duration ({})", num(self.duration)),
                self.window_start,
            ));
        }
        positive("metrics.stick_speed", self.stick_speed)?;
        if !metrics::FIELD_NAMES.contains(&self.headline.as_str()) {
            return Err(ScenarioError::Invalid {
                field: "metrics.headline".into(),
                constraint: "the name of a metric".into(),
                value: format!("\"{}\"", self.headline),
            });
        }
        // The sim crate's own rules (one set), errors renamed to the file's keys.
        self.plant.validate().map_err(|e| self.file_error(e))?;
        self.engine.validate().map_err(|e| self.file_error(e))?;
        self.friction.validate().map_err(|e| self.file_error(e))?;
        self.reference
            .validate("reference")
            .map_err(|e| self.file_error(e))?;
        positive("drive.tm (used for design)", self.design_tm)?;
        // The trace holds ~20 columns per sample: 1e6 samples are ~160 MB.
        let t = self.engine.sample_time;
        let samples = self.duration / t;
        if samples > MAX_SAMPLES {
            return Err(ScenarioError::Invalid {
                field: "duration".into(),
                constraint: format!(
                    "at most {} samples of drive.sample_time = {} s (their trace is about 160 \
                     MB): at this sampling time the longest duration is {} s; shorten the \
                     duration or lengthen the sampling time",
                    num(MAX_SAMPLES),
                    num(t),
                    num(MAX_SAMPLES * t)
                ),
                value: format!("{} s, {} samples", num(self.duration), num(samples.ceil())),
            });
        }
        if self.duration < 2.0 * t {
            return Err(ScenarioError::invalid(
                "duration",
                format!(
                    "at least two samples of drive.sample_time = {} s, i.e. >= {} s",
                    num(t),
                    num(2.0 * t)
                ),
                self.duration,
            ));
        }
        if self.structures.is_empty() {
            return Err(ScenarioError::Invalid {
                field: "structure".into(),
                constraint: "at least one [[structure]]".into(),
                value: "none".into(),
            });
        }
        for (i, s) in self.structures.iter().enumerate() {
            if s.name.trim().is_empty() {
                return Err(ScenarioError::Invalid {
                    field: format!("structure[{}].name", i + 1),
                    constraint: "non-empty".into(),
                    value: "\"\"".into(),
                });
            }
            check_name(
                &format!("structure[{}].name", i + 1),
                &s.name,
                "the structure's CSV file name",
            )?;
            if self.structures[..i].iter().any(|o| o.name == s.name) {
                return Err(ScenarioError::Invalid {
                    field: format!("structure[{}].name", i + 1),
                    constraint: "unique within the scenario".into(),
                    value: format!("\"{}\" (used twice)", s.name),
                });
            }
            if self.structures[..i]
                .iter()
                .any(|o| slug(&o.name) == slug(&s.name))
            {
                return Err(ScenarioError::Invalid {
                    field: format!("structure[{}].name", i + 1),
                    constraint: "distinct from the other names after slugging (file names)".into(),
                    value: format!("\"{}\"", s.name),
                });
            }
            if s.request.drive != self.design_drive() {
                return Err(ScenarioError::Invalid {
                    field: format!("structure[{}]", i + 1),
                    constraint: "designed for the scenario's drive (design_tm, TB, Tei, T)".into(),
                    value: format!("{:?}", s.request.drive),
                });
            }
            if let Some(sig) = &s.injected {
                sig.validate("injected")
                    .map_err(|e| self.file_error(e).renamed(&format!("structure[{}]", i + 1)))?;
            }
            if s.request.mode != self.mode {
                return Err(ScenarioError::Invalid {
                    field: format!("structure[{}]", i + 1),
                    constraint: "designed for the scenario's reference.mode".into(),
                    value: format!("{:?}", s.request.mode),
                });
            }
        }
        // The engine and the plant repeat their own checks (defence in depth; names differ).
        self.plant
            .validate()
            .and_then(|_| self.friction.validate())
            .and_then(|_| self.engine.validate())
            .map_err(|e| ScenarioError::invalid(e.param, e.constraint, e.value))?;
        Ok(())
    }

    /// Designs structure `i` (the exact-loop check applies unless its gains are explicit, then a
    /// failed check is reported in [`Design::check`]).
    pub fn design(&self, i: usize) -> Result<Design, ScenarioError> {
        let s = &self.structures[i];
        let r = if s.request.gains.is_some() {
            evaluate(&s.request)
        } else {
            run_design(&s.request)
        };
        r.map_err(|error| ScenarioError::Design {
            structure: s.name.clone(),
            error,
        })
    }

    /// Designs structure `i` and checks everything its run needs, so that a run can only fail by
    /// diverging: the design ([`Scenario::design`]), explicit gains that give an unstable exact
    /// loop ([`ScenarioError::Unstable`]) and the controller's coefficients. Every error is an
    /// input error.
    pub fn prepare(&self, i: usize) -> Result<Design, ScenarioError> {
        let design = self.design(i)?;
        let structure = || self.structures[i].name.clone();
        if design.forced && design.check.max_pole_magnitude >= 1.0 {
            return Err(ScenarioError::Unstable {
                structure: structure(),
                max_pole_magnitude: design.check.max_pole_magnitude,
                unstable_poles: design
                    .check
                    .poles
                    .iter()
                    .filter(|p| p.norm() >= 1.0)
                    .map(|p| (p.re, p.im))
                    .collect(),
            });
        }
        design
            .cascade
            .validate()
            .map_err(|error| ScenarioError::Controller {
                structure: structure(),
                error,
            })?;
        Ok(design)
    }

    /// Every metric of structure `i`'s run, or [`ScenarioError::Metric`] if one is not finite.
    pub fn checked_metrics(&self, i: usize, trace: &Trace) -> Result<Metrics, ScenarioError> {
        let m = self.metrics(trace);
        match m.non_finite() {
            Some(metric) => Err(ScenarioError::Metric {
                structure: self.structures[i].name.clone(),
                metric,
            }),
            None => Ok(m),
        }
    }

    /// Designs and simulates structure `i`.
    pub fn run(&self, i: usize) -> Result<Run, ScenarioError> {
        let design = self.design(i)?;
        self.run_design(i, design)
    }

    /// Simulates structure `i` with a given design.
    pub fn run_design(&self, i: usize, design: Design) -> Result<Run, ScenarioError> {
        self.run_design_reusing(i, design, Trace::default())
    }

    /// [`Scenario::run_design`] recording into the buffers of `trace` (see
    /// [`stiction_sim::Engine::run_reusing`]): the run's trace is that trace, refilled.
    pub fn run_design_reusing(
        &self,
        i: usize,
        design: Design,
        trace: Trace,
    ) -> Result<Run, ScenarioError> {
        let name = &self.structures[i].name;
        let err = |error: SimError| ScenarioError::Run {
            structure: name.clone(),
            error,
        };
        let engine = Engine::new(self.plant.clone(), self.friction, self.engine)
            .map_err(|e| err(SimError::Param(e)))?;
        let controller_error = |error| ScenarioError::Controller {
            structure: name.clone(),
            error,
        };
        let compensated = self.structures[i]
            .compensation
            .build(design.cascade, &self.structures[i].request.drive)
            .map_err(controller_error)?;
        let mut ctl = CascadeController::try_compensated(compensated).map_err(controller_error)?;
        if let Some(sig) = &self.structures[i].injected {
            ctl = ctl
                .with_injected(sig.clone())
                .map_err(|e| self.file_error(e).renamed(&format!("structure[{}]", i + 1)))?;
        }
        let mut trace = engine
            .run_reusing(&mut ctl, &self.reference, self.duration, trace)
            .map_err(err)?;
        if !self.units.is_per_unit() {
            let g = self.structures[i].request.output_gain.unwrap_or(1.0);
            self.to_file_units(&mut trace, g);
        }
        Ok(Run {
            structure: name.clone(),
            design,
            trace,
        })
    }

    /// Converts a per-unit trace into the scenario's units: positions are per-unit already (the
    /// base is one position unit), speeds times the speed base, torques times the torque base.
    /// The speed controller's breakdown (controller units, `output_gain` per-unit torque each)
    /// becomes the equivalent torque.
    pub fn to_file_units(&self, trace: &mut Trace, output_gain: f64) {
        let (ws, ms) = (self.units.speed_out(), self.units.torque_out());
        let scale = |v: &mut Vec<f64>, k: f64| v.iter_mut().for_each(|x| *x *= k);
        if self.mode == LoopMode::Speed {
            scale(&mut trace.reference, ws);
        }
        scale(&mut trace.speed, ws);
        scale(&mut trace.speed_measured, ws);
        for v in [
            &mut trace.torque_ref,
            &mut trace.torque,
            &mut trace.friction,
            &mut trace.load,
            &mut trace.cogging,
        ] {
            scale(v, ms);
        }
        // Controller channels by name: speeds, torque estimates, controller units.
        let nc = trace.channel_names.len();
        if nc > 0 {
            let factors: Vec<f64> = trace
                .channel_names
                .iter()
                .map(|n| match *n {
                    "speed_ref" | "speed_meas" | "speed_feedforward" => ws,
                    "accel_estimate"
                    | "disturbance_estimate"
                    | "compensation"
                    | "friction_feedforward"
                    | "lugre_estimate"
                    | "acceleration_feedforward"
                    | "dither"
                    | "knock" => ms,
                    "saturated" | "integral_held" => 1.0,
                    _ => ms * output_gain,
                })
                .collect();
            for (i, x) in trace.channels.iter_mut().enumerate() {
                *x *= factors[i % nc];
            }
        }
    }

    /// The metrics settings of this scenario (load-step time from a `Step` load).
    pub fn metrics_config(&self) -> MetricsConfig {
        MetricsConfig {
            mode: self.mode,
            window_start: self.window_start,
            load_step: match self.plant.load {
                Signal::Step { start, .. } => Some(start),
                _ => None,
            },
            stick_speed: self.stick_speed,
            tb: self.plant.tb,
            encoder_quantum: self.engine.encoder_quantum,
        }
    }

    /// Every metric of a run of this scenario.
    pub fn metrics(&self, trace: &Trace) -> Metrics {
        metrics::compute(trace, &self.metrics_config())
    }

    /// `true` if the friction model has an exact stick mode (all but none and LuGre).
    pub fn has_stick_mode(&self) -> bool {
        self.friction.breakaway().is_some()
    }
}

/// The result of one structure in one scenario.
#[derive(Clone, Debug)]
pub struct Run {
    /// Structure name.
    pub structure: String,
    /// Its design.
    pub design: Design,
    /// The recorded run.
    pub trace: Trace,
}

/// A name that names files: at most [`MAX_NAME_CHARS`] characters, and an ASCII letter or digit
/// (its [`slug`], the file name, is not empty).
fn check_name(field: &str, name: &str, names: &str) -> Result<(), ScenarioError> {
    let n = name.chars().count();
    if n > MAX_NAME_CHARS {
        return Err(ScenarioError::Invalid {
            field: field.into(),
            constraint: format!("at most {MAX_NAME_CHARS} characters (it gives {names})"),
            value: format!("a name of {n} characters"),
        });
    }
    if slug(name).is_empty() {
        return Err(ScenarioError::Invalid {
            field: field.into(),
            constraint: format!(
                "a name with an ASCII letter or digit (its letters and digits give {names})"
            ),
            value: format!("\"{name}\""),
        });
    }
    Ok(())
}

/// File-name slug: lower-case ASCII letters and digits, other runs of characters as one `-`.
pub fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.is_empty() && !s.ends_with('-') {
            s.push('-');
        }
    }
    while s.ends_with('-') {
        s.pop();
    }
    s
}

/// The project's default drive and test: `TM = 0.1 s`, `TB = 1 s`, `Tei = 0.5 ms`, `T = 1 ms`,
/// Karnopp `mS = 0.1`, `mC = 0.07`, `kv = 0.01`; a position step of `amplitude` at `t = 0`, 1 s,
/// structures A, B with each estimator, and C at their default designs.
pub fn default_step(amplitude: f64) -> Scenario {
    let plant = Plant::default();
    let engine = EngineConfig::default();
    let drive = Drive::default();
    let structures = Structure::ALL
        .iter()
        .map(|&s| StructureSpec {
            name: s.name(),
            request: DesignRequest::new(drive, LoopMode::Position, s),
            injected: None,
            compensation: Compensation::default(),
        })
        .collect();
    Scenario {
        name: "default drive, small position step".into(),
        duration: 1.0,
        mode: LoopMode::Position,
        plant,
        friction: FrictionModel::default(),
        engine,
        design_tm: drive.tm,
        reference: Signal::Step {
            amplitude,
            start: 0.0,
        },
        structures,
        description: "The project's default drive and Karnopp friction, a small position step."
            .into(),
        window_start: 0.5,
        stick_speed: metrics::DEFAULT_STICK_SPEED,
        headline: "iae".into(),
        units: Units::PER_UNIT,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slug_is_file_safe() {
        assert_eq!(slug("B/filtered-difference"), "b-filtered-difference");
        assert_eq!(slug("  A  "), "a");
        assert_eq!(slug("B observer (13)"), "b-observer-13");
        assert_eq!(slug("//"), "");
    }

    #[test]
    fn validation_names_the_file_key() {
        let mut s = default_step(0.001);
        s.validate().unwrap();
        s.plant.tm = -1.0;
        assert_eq!(
            s.validate().unwrap_err().to_string(),
            "drive.tm must be > 0, got -1"
        );
        let mut s = default_step(0.001);
        s.friction = FrictionModel::Karnopp(stiction_sim::Karnopp {
            breakaway: 0.05,
            coulomb: 0.07,
            viscous: 0.0,
        });
        assert_eq!(
            s.validate().unwrap_err().to_string(),
            "friction.static must be >= friction.coulomb (0.07), got 0.05"
        );
        let mut s = default_step(0.001);
        let dup = s.structures[0].clone();
        s.structures.push(dup);
        assert!(s.validate().unwrap_err().to_string().contains("unique"));
    }

    /// The sim crate's validations, with every parameter renamed to the scenario file's key by the
    /// one table (FILE_KEYS, SIGNAL_FIELD_KEYS, the friction rule): one case per entry.
    #[test]
    fn sim_validation_errors_name_the_file_keys() {
        use stiction_sim::{Cogging, LuGre, Noise, Stribeck};
        let check = |edit: &dyn Fn(&mut Scenario), want: &str| {
            let mut s = default_step(0.001);
            edit(&mut s);
            assert_eq!(s.validate().unwrap_err().to_string(), want);
        };
        check(&|s| s.plant.tm = -1.0, "drive.tm must be > 0, got -1");
        check(&|s| s.plant.tb = 0.0, "drive.tb must be > 0, got 0");
        check(&|s| s.plant.tei = -2.0, "drive.tei must be > 0, got -2");
        check(
            &|s| s.plant.torque_limit = Some(-1.0),
            "drive.torque_limit must be > 0, got -1",
        );
        check(
            &|s| {
                s.plant.cogging = Some(Cogging {
                    amplitude: 0.01,
                    periods_per_unit: f64::NAN,
                    phase: 0.0,
                })
            },
            "cogging.periods must be finite, got NaN",
        );
        check(
            &|s| {
                s.plant.load = Signal::Trapezoid {
                    distance: 1.0,
                    max_speed: 0.0,
                    acceleration: 1.0,
                    start: 0.0,
                }
            },
            "load.max_speed must be > 0, got 0",
        );
        check(
            &|s| s.engine.sample_time = 0.0,
            "drive.sample_time must be > 0, got 0",
        );
        check(
            &|s| s.engine.encoder_quantum = Some(0.0),
            "drive.encoder_resolution must be > 0, got 0",
        );
        check(
            &|s| {
                s.engine.noise = Some(Noise {
                    std_dev: -1.0,
                    seed: 1,
                })
            },
            "drive.noise must be >= 0, got -1",
        );
        check(
            &|s| {
                s.reference = Signal::Sine {
                    amplitude: 1.0,
                    frequency_hz: -1.0,
                    phase: 0.0,
                    offset: 0.0,
                }
            },
            "reference.frequency must be >= 0, got -1",
        );
        check(
            &|s| s.reference = Signal::Table(vec![]),
            "reference.file must be a table with at least one row, got no rows",
        );
        check(
            &|s| s.reference = Signal::Table(vec![(0.0, 0.0), (0.0, 1.0)]),
            "reference.file must be strictly increasing, got 0",
        );
        check(
            &|s| {
                s.friction = FrictionModel::Stribeck(Stribeck {
                    stribeck_speed: 0.0,
                    ..Stribeck::default()
                })
            },
            "friction.stribeck_speed must be > 0, got 0",
        );
        check(
            &|s| {
                s.friction = FrictionModel::LuGre(LuGre {
                    sigma2: -1.0,
                    ..LuGre::default()
                })
            },
            "friction.sigma2 must be >= 0, got -1",
        );
        check(
            &|s| {
                s.friction = FrictionModel::CoulombViscous(stiction_sim::CoulombViscous {
                    coulomb: -0.5,
                    viscous: 0.0,
                })
            },
            "friction.coulomb must be >= 0, got -0.5",
        );
    }

    /// Friction off, a unit position step: the engine driving the cascade through the adapter
    /// reproduces, at every sample, the step response of the exact discrete closed loop that
    /// stiction-design builds independently (ZOH plant matrices + the cascade's difference
    /// equations), and the metrics' step figures agree with the design crate's own.
    #[test]
    fn frictionless_step_matches_the_exact_discrete_loop_of_the_design() {
        let mut s = default_step(1.0);
        s.friction = FrictionModel::None;
        s.duration = 0.2;
        s.window_start = 0.1;
        for i in 0..s.structures.len() {
            let run = s.run(i).unwrap();
            let an = stiction_design::analyze(&run.design).unwrap();
            let n = an.step.output.len().min(run.trace.len());
            assert!(n >= 100);
            let peak = an.step.output.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..n {
                // 1e-9 of the step: the integrator's tolerance (rtol 1e-9) against an exact
                // matrix-exponential discretization.
                assert!(
                    (run.trace.position[k] - an.step.output[k]).abs() <= 1e-9 * peak,
                    "{}: k = {k}: {} vs {}",
                    run.structure,
                    run.trace.position[k],
                    an.step.output[k]
                );
            }
            let m = s.metrics(&run.trace);
            let os = m.overshoot_percent.unwrap();
            // Same definition (percent above the final value 1) on the same samples, but the
            // design's horizon is 20 Te: the peak lies inside both.
            assert!(
                (os - an.step.overshoot_percent).abs() < 1e-6,
                "{os} vs {}",
                an.step.overshoot_percent
            );
            assert_eq!(m.stick_phases, 0);
        }
    }

    #[test]
    fn adapter_runs_the_same_cascade_as_a_direct_loop() {
        // The adapter must not change what the cascade computes: replaying the recorded
        // measurements through a fresh cascade gives the recorded torque references bit for bit.
        let s = default_step(0.001);
        let run = s.run(0).unwrap();
        let tr = &run.trace;
        let mut st = stiction_control::CascadeState::default();
        for k in 0..tr.len() {
            let o = run.design.cascade.update(
                &mut st,
                stiction_control::CascadeInput {
                    reference: tr.reference[k],
                    position: tr.position_measured[k],
                    measured_accel_torque: 0.0,
                    injected: 0.0,
                },
            );
            assert_eq!(o.output, tr.torque_ref[k], "k = {k}");
        }
    }
}
