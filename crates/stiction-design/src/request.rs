//! What to design: the structure, the loop mode, the drive and the options, and the validation
//! of a request. Stands on its own (no design, no analysis).

use stiction_control::{PositionFir, SpeedControllerForm};

use crate::error::{DesignError, finite, positive};
use crate::optimum::{DampingOptimum, LoopMode};
use crate::plant::Drive;

/// How structure B estimates the acceleration torque `ma = m1 - mf - m2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EstimatorKind {
    /// Measured acceleration torque `mam` (the design assumption; a plant output).
    Ideal,
    /// (8) simple difference of the speed.
    Difference,
    /// (9) filtered difference of the speed, time constant `TF1`.
    FilteredDifference,
    /// (10) filtered double derivative of the position, time constant `TF2`.
    DoubleDerivative,
    /// (13) Luenberger observer with a disturbance state, time constant `Teo`.
    Observer,
}

impl EstimatorKind {
    /// All estimators, in the paper's order.
    pub const ALL: [EstimatorKind; 5] = [
        EstimatorKind::Ideal,
        EstimatorKind::Difference,
        EstimatorKind::FilteredDifference,
        EstimatorKind::DoubleDerivative,
        EstimatorKind::Observer,
    ];

    /// Short name (`ideal`, `difference`, `filtered-difference`, `double-derivative`, `observer`).
    pub const fn name(self) -> &'static str {
        match self {
            EstimatorKind::Ideal => "ideal",
            EstimatorKind::Difference => "difference",
            EstimatorKind::FilteredDifference => "filtered-difference",
            EstimatorKind::DoubleDerivative => "double-derivative",
            EstimatorKind::Observer => "observer",
        }
    }
}

/// The control structures of MODEL.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Structure {
    /// A: P position + modified PI speed controller (`Km = 0`).
    Standard,
    /// B: A + acceleration-torque feedback `-Km mae` with the given estimator.
    AccelerationFeedback(EstimatorKind),
    /// C: A + disturbance observer (12) fed forward (`Km = 0`).
    DisturbanceObserver,
}

impl Structure {
    /// Every structure and estimator: A, B with each estimator, C.
    pub const ALL: [Structure; 7] = [
        Structure::Standard,
        Structure::AccelerationFeedback(EstimatorKind::Ideal),
        Structure::AccelerationFeedback(EstimatorKind::Difference),
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference),
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative),
        Structure::AccelerationFeedback(EstimatorKind::Observer),
        Structure::DisturbanceObserver,
    ];

    /// Name used in reports: `A`, `B/<estimator>`, `C`.
    pub fn name(&self) -> String {
        match self {
            Structure::Standard => "A".into(),
            Structure::AccelerationFeedback(e) => format!("B/{}", e.name()),
            Structure::DisturbanceObserver => "C".into(),
        }
    }

    fn label(&self) -> &'static str {
        match self {
            Structure::Standard => "A",
            Structure::AccelerationFeedback(_) => "B",
            Structure::DisturbanceObserver => "C",
        }
    }

    /// [`Structure::name`] as a static string.
    const fn static_name(&self) -> &'static str {
        match self {
            Structure::Standard => "A",
            Structure::AccelerationFeedback(EstimatorKind::Ideal) => "B/ideal",
            Structure::AccelerationFeedback(EstimatorKind::Difference) => "B/difference",
            Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => {
                "B/filtered-difference"
            }
            Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => {
                "B/double-derivative"
            }
            Structure::AccelerationFeedback(EstimatorKind::Observer) => "B/observer",
            Structure::DisturbanceObserver => "C",
        }
    }

    /// `true` for the structures whose defaults the torque-noise budget limits: B with the
    /// filtered estimators (9) and (10).
    pub const fn has_noise_budget(&self) -> bool {
        matches!(
            self,
            Structure::AccelerationFeedback(
                EstimatorKind::FilteredDifference | EstimatorKind::DoubleDerivative
            )
        )
    }
}

/// Controller gains given by the user (a drive's own controller): bypass Table I. The exact loop
/// is still analysed and the result is flagged in [`Design::check`] (never rejected: the user
/// asked for these gains).
///
/// Gains are in **controller units** (the unit of the controller's output `u`; per-unit torque
/// unless [`DesignRequest::output_gain`] says otherwise), speeds and positions per-unit.
///
/// [`Design::check`]: crate::Design::check
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitGains {
    /// Form of the speed controller: `Ip` (the paper's modified PI), `Pi` or `P`.
    pub form: SpeedControllerForm,
    /// Integral time `TI` (s, > 0): the integral gain is `1/TI` controller units per per-unit speed
    /// per s. Required for `Ip` and `Pi`, `None` for `P`.
    pub ti: Option<f64>,
    /// Speed gain `Kw` (>= 0): on `-wm` (`Ip`) or on the error `wR - wm` (`Pi`, `P`).
    pub kw: f64,
    /// Acceleration feedback gain `Km` (>= 0, dimensionless; must be 0 without an estimator).
    pub km: f64,
    /// Position gain `Ka` (> 0, per-unit speed per per-unit position; required in position mode,
    /// ignored in speed mode).
    pub ka: Option<f64>,
}

impl ExplicitGains {
    /// The paper's form (`Ip`) with the given gains.
    pub fn ip(ti: f64, kw: f64, km: f64, ka: Option<f64>) -> Self {
        Self {
            form: SpeedControllerForm::Ip,
            ti: Some(ti),
            kw,
            km,
            ka,
        }
    }
}

/// What to design. `None` fields take the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignRequest {
    /// The plant.
    pub drive: Drive,
    /// Speed or position loop.
    pub mode: LoopMode,
    /// A, B (with an estimator) or C.
    pub structure: Structure,
    /// Damping ratios; default [`DampingOptimum::for_mode`] (D2 = 0.38 in position mode).
    pub optimum: Option<DampingOptimum>,
    /// B only: the free equivalent time constant `Te` (s); excludes `km`.
    pub te: Option<f64>,
    /// B only: the acceleration feedback gain `Km >= 0`; excludes `te`.
    pub km: Option<f64>,
    /// C only: DOB filter time constant `TF` (s).
    pub tf: Option<f64>,
    /// B with (9) only: filter time constant `TF1` (s).
    pub tf1: Option<f64>,
    /// B with (10) only: filter time constant `TF2` (s).
    pub tf2: Option<f64>,
    /// B with (13) only: observer time constant `Teo` (s).
    pub teo: Option<f64>,
    /// Explicit gains (bypass Table I; `te`/`km` must then be `None`).
    pub gains: Option<ExplicitGains>,
    /// Symmetric limit of the controller output `|u| <= output_limit` in controller units (the
    /// drive's torque limit in per-unit when the controller computes per-unit torque), with
    /// clamping anti-windup; the linear analysis ignores it (it is the small-signal loop).
    pub output_limit: Option<f64>,
    /// Torque per controller unit `g` (per-unit torque, > 0): the drive applies `m1R = g u`.
    /// Default 1 (the controller computes per-unit torque). A Table I design keeps its loop: its
    /// gains are divided by `g`.
    pub output_gain: Option<f64>,
    /// FIR filter on the measured position before differencing (the drive's speed measurement);
    /// `None`: eq. (1). Its lag is not in the `TS` rule: the exact loop shows what it costs.
    pub speed_filter: Option<PositionFir<f64>>,
    /// Smallest admissible damping of the exact discrete loop (see [`LoopCheck`]); default
    /// [`DEFAULT_MIN_DAMPING`].
    pub min_damping: Option<f64>,
    /// Quantum `q` of the position measurement (per-unit position, `>= 0`; `None` or 0: an ideal
    /// encoder). With [`DesignRequest::position_noise`] it sets the position noise that the
    /// torque-noise budget weighs ([`position_noise_rms`]).
    pub encoder_quantum: Option<f64>,
    /// Standard deviation `sigma_n` of the white position-measurement noise (per-unit position,
    /// `>= 0`; `None`: none).
    pub position_noise: Option<f64>,
    /// B with (9) or (10) only: the largest rms torque-reference noise `sigma_m1R` (per-unit torque,
    /// `> 0`) that a default filter constant and `Km` may give; `None`: structure A's on the same
    /// drive and measurement (see [`crate::defaults`]). It chooses defaults: with the filter and
    /// `km` (or `te`) both given, or with explicit gains, there is nothing to choose and it is
    /// refused.
    pub torque_noise_budget: Option<f64>,
}

/// Rms of the position-measurement noise (per-unit position): `sqrt(q^2/12 + sigma_n^2)`, uniform
/// quantization noise of the quantum `q` plus the independent white noise of std `sigma_n`.
/// The quantization term models a moving axis (the error of successive samples independent); a
/// shaft at rest keeps a constant quantization error instead.
pub fn position_noise_rms(quantum: f64, noise_std: f64) -> f64 {
    (quantum / 12f64.sqrt()).hypot(noise_std)
}

/// Default acceptance: every significant pole of the exact discrete loop has a damping ratio of at
/// least 0.3 (see [`LoopCheck`]).
pub const DEFAULT_MIN_DAMPING: f64 = 0.3;

impl DesignRequest {
    /// A request with every option at its default.
    pub fn new(drive: Drive, mode: LoopMode, structure: Structure) -> Self {
        Self {
            drive,
            mode,
            structure,
            optimum: None,
            te: None,
            km: None,
            tf: None,
            tf1: None,
            tf2: None,
            teo: None,
            gains: None,
            output_limit: None,
            output_gain: None,
            speed_filter: None,
            min_damping: None,
            encoder_quantum: None,
            position_noise: None,
            torque_noise_budget: None,
        }
    }

    /// The rms position noise of the request's measurement, [`position_noise_rms`] (0 for an
    /// ideal, noise-free measurement).
    pub fn position_noise_rms(&self) -> f64 {
        position_noise_rms(
            self.encoder_quantum.unwrap_or(0.0),
            self.position_noise.unwrap_or(0.0),
        )
    }
}

/// Filter constants actually used (s); `None` where the structure has no such filter.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Filters {
    /// DOB filter `TF` (C).
    pub tf: Option<f64>,
    /// Filtered difference `TF1` (B/(9)).
    pub tf1: Option<f64>,
    /// Double-derivative filter `TF2` (B/(10)).
    pub tf2: Option<f64>,
    /// Observer time constant `Teo` (B/(13)).
    pub teo: Option<f64>,
}

/// Checks every option of a request (values and applicability), naming the field.
pub fn check_options(req: &DesignRequest) -> Result<(), DesignError> {
    req.drive.validate()?;
    let s = req.structure;
    let label = s.label();
    let is_b = matches!(s, Structure::AccelerationFeedback(_));
    let na = |field| {
        Err(DesignError::NotApplicable {
            field,
            structure: label,
        })
    };
    if !is_b && req.te.is_some() {
        return na("te");
    }
    if !is_b && req.km.is_some() {
        return na("km");
    }
    if req.te.is_some() && req.km.is_some() {
        return Err(DesignError::OutOfRange {
            field: "km",
            value: req.km.unwrap_or(f64::NAN),
            constraint: "give either te or km, not both (each fixes the other)",
        });
    }
    if req.tf.is_some() && s != Structure::DisturbanceObserver {
        return na("tf");
    }
    if req.tf1.is_some() && s != Structure::AccelerationFeedback(EstimatorKind::FilteredDifference)
    {
        return na("tf1");
    }
    if req.tf2.is_some() && s != Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) {
        return na("tf2");
    }
    if req.teo.is_some() && s != Structure::AccelerationFeedback(EstimatorKind::Observer) {
        return na("teo");
    }
    for (field, v) in [
        ("tf", req.tf),
        ("tf1", req.tf1),
        ("tf2", req.tf2),
        ("teo", req.teo),
        ("te", req.te),
        ("output_limit", req.output_limit),
        ("output_gain", req.output_gain),
    ] {
        if let Some(v) = v {
            positive(field, v)?;
        }
    }
    if let Some(v) = req.km {
        finite("km", v)?;
    }
    if let Some(f) = &req.speed_filter {
        f.validate()?;
    }
    for (field, v) in [
        ("encoder_quantum", req.encoder_quantum),
        ("position_noise", req.position_noise),
    ] {
        if let Some(v) = v {
            finite(field, v)?;
            if v < 0.0 {
                return Err(DesignError::OutOfRange {
                    field,
                    value: v,
                    constraint: "a position quantum or noise std >= 0 (0: none)",
                });
            }
        }
    }
    if let Some(v) = req.torque_noise_budget {
        positive("torque_noise_budget", v)?;
        if !s.has_noise_budget() {
            return Err(DesignError::NotApplicable {
                field: "torque_noise_budget",
                structure: s.static_name(),
            });
        }
        let filter_given = match s {
            Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => req.tf1.is_some(),
            _ => req.tf2.is_some(),
        };
        if req.gains.is_some() {
            return Err(DesignError::OutOfRange {
                field: "torque_noise_budget",
                value: v,
                constraint: "the budget chooses design defaults; explicit gains have none",
            });
        }
        if filter_given && (req.te.is_some() || req.km.is_some()) {
            return Err(DesignError::OutOfRange {
                field: "torque_noise_budget",
                value: v,
                constraint: "the budget chooses the filter constant or km; with both given \
                             there is nothing left to choose",
            });
        }
    }
    if let Some(v) = req.min_damping {
        finite("min_damping", v)?;
        if !(0.0..1.0).contains(&v) {
            return Err(DesignError::OutOfRange {
                field: "min_damping",
                value: v,
                constraint: "0 <= min_damping < 1",
            });
        }
    }
    if let Some(g) = req.gains {
        if req.te.is_some() || req.km.is_some() {
            return Err(DesignError::OutOfRange {
                field: "gains",
                value: f64::NAN,
                constraint: "explicit gains exclude te and km",
            });
        }
        match (g.form, g.ti) {
            (SpeedControllerForm::P, None) => {}
            (SpeedControllerForm::P, Some(ti)) => {
                return Err(DesignError::OutOfRange {
                    field: "ti",
                    value: ti,
                    constraint: "the p form has no integral (no ti)",
                });
            }
            (_, Some(ti)) => {
                positive("ti", ti)?;
            }
            (_, None) => {
                return Err(DesignError::OutOfRange {
                    field: "ti",
                    value: f64::NAN,
                    constraint: "the i-p and pi forms need ti > 0",
                });
            }
        }
        finite("kw", g.kw)?;
        if g.kw < 0.0 {
            return Err(DesignError::OutOfRange {
                field: "kw",
                value: g.kw,
                constraint: "kw >= 0",
            });
        }
        finite("km", g.km)?;
        if g.km < 0.0 {
            return Err(DesignError::OutOfRange {
                field: "km",
                value: g.km,
                constraint: "km >= 0",
            });
        }
        if g.km > 0.0 && !is_b {
            return na("km");
        }
        if req.mode == LoopMode::Position {
            match g.ka {
                Some(ka) => {
                    positive("ka", ka)?;
                }
                None => {
                    return Err(DesignError::OutOfRange {
                        field: "ka",
                        value: f64::NAN,
                        constraint: "explicit gains in position mode need ka > 0",
                    });
                }
            }
        }
    }
    Ok(())
}
