//! From a drive and a structure to validated `stiction-control` coefficients.

use stiction_control::{
    AccelerationEstimator, AntiWindup, Biquad, BiquadParams, Cascade, CascadeParams,
    DifferenceEstimator, DifferenceEstimatorParams, DisturbanceObserver, DisturbanceObserverParams,
    FilteredDifferenceEstimator, FilteredDifferenceEstimatorParams, Mode, Observer, ObserverParams,
    PositionP, PositionPParams, Real, SpeedController, SpeedControllerForm, SpeedControllerParams,
    SpeedDifferentiator, SpeedDifferentiatorParams,
};

use crate::analysis::{self, LoopCheck};
use crate::discretize;
use crate::error::{DesignError, finite, positive};
use crate::optimum::{
    DampingOptimum, LoopMode, Tuning, characteristic_polynomial, normalized, table_one,
};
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
}

/// Controller gains given by the user: bypass Table I. The exact loop is still analysed and the
/// result is flagged in [`Design::check`] (never rejected: the user asked for these gains).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitGains {
    /// Integral time `TI` (s, > 0).
    pub ti: f64,
    /// Speed feedback gain `Kw` (>= 0).
    pub kw: f64,
    /// Acceleration feedback gain `Km` (>= 0; must be 0 without an estimator).
    pub km: f64,
    /// Position gain `Ka` (> 0; required in position mode, ignored in speed mode).
    pub ka: Option<f64>,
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
    /// Symmetric torque limit (per-unit) and anti-windup put into the cascade; the linear analysis
    /// ignores them (it is the small-signal loop).
    pub torque_limit: Option<f64>,
    /// Smallest admissible damping of the exact discrete loop (see [`LoopCheck`]); default
    /// [`DEFAULT_MIN_DAMPING`].
    pub min_damping: Option<f64>,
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
            torque_limit: None,
            min_damping: None,
        }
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

/// Plain f64 coefficients of the cascade (converted to `Cascade<F>` by [`Coefficients::cascade`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// Position gain (position mode).
    pub ka: Option<f64>,
    /// `TB/T` of the speed differentiator (1).
    pub tb_over_t: f64,
    /// `T/TI`.
    pub t_over_ti: f64,
    /// `Kw`.
    pub kw: f64,
    /// `Km`.
    pub km: f64,
    /// Torque limit.
    pub torque_limit: Option<f64>,
    /// Estimator coefficients.
    pub estimator: Option<EstimatorCoefficients>,
    /// DOB `(pole, gain)`.
    pub dob: Option<(f64, f64)>,
}

/// Estimator coefficients in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // built once per design; Copy matters more than size
pub enum EstimatorCoefficients {
    /// Ideal (measured).
    Ideal,
    /// (8): `TM/T`.
    Difference {
        /// `TM/T`.
        tm_over_t: f64,
    },
    /// (9): pole and gain.
    FilteredDifference {
        /// `exp(-T/TF1)`.
        pole: f64,
        /// `TM (1 - pole)/T`.
        gain: f64,
    },
    /// (10): biquad on the position.
    DoubleDerivative {
        /// Numerator `b0, b1, b2`.
        b: [f64; 3],
        /// Denominator `a1, a2` (`a0 = 1`).
        a: [f64; 2],
    },
    /// (13): the observer.
    Observer(discretize::ObserverDesign),
}

impl Coefficients {
    /// The cascade in the precision `F` (validated by `stiction-control`).
    pub fn cascade<F: Real>(&self) -> Result<Cascade<F>, DesignError> {
        let f = F::from_f64;
        let mode = match self.ka {
            None => Mode::Speed,
            Some(ka) => Mode::Position(PositionP::try_new(PositionPParams { ka: f(ka) })?),
        };
        let dob = match self.dob {
            Some((pole, gain)) => Some(DisturbanceObserver::try_new(DisturbanceObserverParams {
                pole: f(pole),
                gain: f(gain),
            })?),
            None => None,
        };
        let speed_controller = SpeedController::try_new(SpeedControllerParams {
            form: SpeedControllerForm::Ip,
            t_over_ti: f(self.t_over_ti),
            kw: f(self.kw),
            km: f(self.km),
            output_limit: self.torque_limit.map(f),
            anti_windup: if self.torque_limit.is_some() {
                AntiWindup::Clamp
            } else {
                AntiWindup::None
            },
        })?;
        let differentiator = SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            tb_over_t: f(self.tb_over_t),
            fir: None,
        })?;
        // The estimator last: the order in which the parts report an error is unchanged.
        let estimator = match self.estimator {
            None => None,
            Some(e) => Some(match e {
                EstimatorCoefficients::Ideal => AccelerationEstimator::Ideal,
                EstimatorCoefficients::Difference { tm_over_t } => {
                    AccelerationEstimator::Difference(DifferenceEstimator::try_new(
                        DifferenceEstimatorParams {
                            tm_over_t: f(tm_over_t),
                        },
                    )?)
                }
                EstimatorCoefficients::FilteredDifference { pole, gain } => {
                    AccelerationEstimator::FilteredDifference(FilteredDifferenceEstimator::try_new(
                        FilteredDifferenceEstimatorParams {
                            pole: f(pole),
                            gain: f(gain),
                        },
                    )?)
                }
                EstimatorCoefficients::DoubleDerivative { b, a } => {
                    AccelerationEstimator::DoubleDerivative(Biquad::try_new(BiquadParams {
                        b: b.map(f),
                        a: a.map(f),
                    })?)
                }
                EstimatorCoefficients::Observer(o) => {
                    let phi: [[F; 4]; 4] =
                        core::array::from_fn(|i| core::array::from_fn(|j| f(o.phi[(i, j)])));
                    let gamma: [F; 4] = core::array::from_fn(|i| f(o.gamma[i]));
                    let c: [F; 4] = core::array::from_fn(|i| f(o.c[i]));
                    let l: [F; 4] = core::array::from_fn(|i| f(o.l[i]));
                    let out: [F; 4] = core::array::from_fn(|i| f(o.out[i]));
                    AccelerationEstimator::Observer(Observer::try_new(ObserverParams {
                        n: 4,
                        phi,
                        gamma,
                        c,
                        l,
                        out,
                        out_u: f(o.out_u),
                    })?)
                }
            }),
        };
        Ok(Cascade::try_new(CascadeParams {
            mode,
            differentiator,
            speed_controller,
            estimator,
            dob,
            output_gain: F::ONE,
        })?)
    }
}

/// A finished design: Table I values, the filter constants, the coefficients, and the check of
/// the exact discrete loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The request it answers (defaults filled in: see `optimum`, `filters`).
    pub request: DesignRequest,
    /// Damping ratios used.
    pub optimum: DampingOptimum,
    /// `Te, TI, Kw, Km, Ka, TS` (Table I, or the explicit gains with `te`/`ts` of the rule).
    pub tuning: Tuning,
    /// Filter constants used.
    pub filters: Filters,
    /// The coefficients handed to `stiction-control`.
    pub coefficients: Coefficients,
    /// The cascade in f64 (`coefficients.cascade::<f32>()` for the drive).
    pub cascade: Cascade<f64>,
    /// Equivalent continuous characteristic polynomial, eqs. (5)-(6), normalized to `A(0) = 1`,
    /// ascending powers of `s`.
    pub polynomial: Vec<f64>,
    /// Damping-optimum target `A(s)` with the design's `Te`, ascending powers of `s`.
    pub target: Vec<f64>,
    /// Exact discrete loop check (poles, largest |z|, least damping).
    pub check: LoopCheck,
    /// `true` when the gains were given explicitly (then a failed check is reported, not an error).
    pub forced: bool,
}

impl Design {
    /// The cascade in single precision (for the drive's microcontroller).
    pub fn cascade_f32(&self) -> Result<Cascade<f32>, DesignError> {
        self.coefficients.cascade::<f32>()
    }

    /// Roots of the equivalent continuous polynomial (1/s).
    pub fn continuous_poles(&self) -> Result<Vec<nalgebra::Complex<f64>>, DesignError> {
        crate::linalg::roots(&self.polynomial)
    }

    /// The exact discrete closed loop of this design (state-space model, see [`ClosedLoop`]).
    ///
    /// [`ClosedLoop`]: crate::analysis::ClosedLoop
    pub fn closed_loop(&self) -> Result<crate::analysis::ClosedLoop, DesignError> {
        crate::analysis::ClosedLoop::new(&self.request.drive, self.request.mode, &self.cascade)
    }

    /// `true` when the exact loop passed the acceptance rule.
    pub fn accepted(&self) -> bool {
        self.check.accepted
    }
}

/// Rule for `TS`: `T + Tei`, plus `TF1` for (9) and `TF2` for (10) (the filter's lag acts in the
/// acceleration feedback path). The observer's `Teo`, the DOB's `TF`, and the unfiltered estimators
/// add nothing. Chosen on the exact loop (README, "TS per structure and estimator").
pub fn sum_of_small_time_constants(drive: &Drive, structure: Structure, filters: &Filters) -> f64 {
    let base = drive.sample_time + drive.tei;
    base + match structure {
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => {
            filters.tf1.unwrap_or(0.0)
        }
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => {
            filters.tf2.unwrap_or(0.0)
        }
        _ => 0.0,
    }
}

fn check_options(req: &DesignRequest) -> Result<(), DesignError> {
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
    ] {
        if let Some(v) = v {
            positive(field, v)?;
        }
    }
    if let Some(v) = req.te {
        positive("te", v)?;
    }
    if let Some(v) = req.km {
        finite("km", v)?;
    }
    if let Some(v) = req.torque_limit {
        positive("torque_limit", v)?;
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
        positive("ti", g.ti)?;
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

/// Builds the coefficients for given tuning and filters (no check).
pub(crate) fn coefficients(
    drive: &Drive,
    structure: Structure,
    tuning: &Tuning,
    filters: &Filters,
    torque_limit: Option<f64>,
) -> Result<Coefficients, DesignError> {
    let t = drive.sample_time;
    let estimator = match structure {
        Structure::AccelerationFeedback(kind) => Some(match kind {
            EstimatorKind::Ideal => EstimatorCoefficients::Ideal,
            EstimatorKind::Difference => EstimatorCoefficients::Difference {
                tm_over_t: drive.tm / t,
            },
            EstimatorKind::FilteredDifference => {
                let (pole, gain) =
                    discretize::filtered_difference(drive.tm, t, filters.tf1.unwrap_or(f64::NAN))?;
                EstimatorCoefficients::FilteredDifference { pole, gain }
            }
            EstimatorKind::DoubleDerivative => {
                let (b, a) = discretize::double_derivative(
                    drive.tm,
                    drive.tb,
                    t,
                    filters.tf2.unwrap_or(f64::NAN),
                )?;
                EstimatorCoefficients::DoubleDerivative { b, a }
            }
            EstimatorKind::Observer => EstimatorCoefficients::Observer(discretize::observer(
                drive,
                filters.teo.unwrap_or(f64::NAN),
                &DampingOptimum::SPEED,
            )?),
        }),
        _ => None,
    };
    let dob = match structure {
        Structure::DisturbanceObserver => Some(discretize::disturbance_observer(
            drive.tm,
            t,
            filters.tf.unwrap_or(f64::NAN),
        )?),
        _ => None,
    };
    Ok(Coefficients {
        ka: tuning.ka,
        tb_over_t: drive.tb / t,
        t_over_ti: t / tuning.ti,
        kw: tuning.kw,
        km: tuning.km,
        torque_limit,
        estimator,
        dob,
    })
}

/// Designs one structure: defaults, `TS`, Table I, discretization, and the exact-loop check.
///
/// Errors: invalid or inapplicable options (naming the field), `km < 0`, and, unless explicit gains
/// were given, [`DesignError::Unstable`] / [`DesignError::PoorlyDamped`] when the exact discrete
/// loop fails the acceptance rule.
pub fn design(req: &DesignRequest) -> Result<Design, DesignError> {
    let d = evaluate(req)?;
    if !d.forced {
        d.check.require(&req.structure.name())?;
    }
    Ok(d)
}

/// Like [`design`] but returns a design whose exact loop failed the acceptance rule instead of an
/// error; it is flagged (`check.accepted == false`). For reports and explorations: never put a
/// design into service without looking at [`Design::accepted`].
pub fn evaluate(req: &DesignRequest) -> Result<Design, DesignError> {
    check_options(req)?;
    let optimum = req.optimum.unwrap_or(DampingOptimum::for_mode(req.mode));
    DampingOptimum::try_new(optimum.d2, optimum.d3, optimum.d4)?;
    let min_damping = req.min_damping.unwrap_or(DEFAULT_MIN_DAMPING);
    let (filters, free) = crate::defaults::resolve(req, &optimum, min_damping)?;
    let ts = sum_of_small_time_constants(&req.drive, req.structure, &filters);
    let order = match req.mode {
        LoopMode::Speed => 3,
        LoopMode::Position => 4,
    };
    let (tuning, forced) = match req.gains {
        Some(g) => {
            let te_rule = ts / optimum.ts_ratio(req.mode);
            (
                Tuning {
                    te: te_rule,
                    ti: g.ti,
                    kw: g.kw,
                    km: g.km,
                    ka: match req.mode {
                        LoopMode::Speed => None,
                        LoopMode::Position => g.ka,
                    },
                    ts,
                },
                true,
            )
        }
        None => (
            table_one(req.mode, &optimum, req.drive.tm, req.drive.tb, ts, free)?,
            false,
        ),
    };
    let coefficients = coefficients(
        &req.drive,
        req.structure,
        &tuning,
        &filters,
        req.torque_limit,
    )?;
    let cascade = coefficients.cascade::<f64>()?;
    let polynomial = normalized(&characteristic_polynomial(
        &tuning,
        req.drive.tm,
        req.drive.tb,
    ));
    let target = optimum.polynomial(tuning.te, order);
    let check = analysis::check(&req.drive, req.mode, &cascade, min_damping)?;
    Ok(Design {
        request: *req,
        optimum,
        tuning,
        filters,
        coefficients,
        cascade,
        polynomial,
        target,
        check,
        forced,
    })
}

/// The default design of every structure and estimator ([`Structure::ALL`]) for one drive and loop
/// mode, in that order; a structure whose default is refused keeps its error.
pub fn design_all(drive: &Drive, mode: LoopMode) -> Vec<(Structure, Result<Design, DesignError>)> {
    Structure::ALL
        .iter()
        .map(|&s| (s, design(&DesignRequest::new(*drive, mode, s))))
        .collect()
}
