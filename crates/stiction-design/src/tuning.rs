//! The design of one structure for given filter constants: `TS`, Table I (or explicit gains),
//! the discretization of each estimator and the DOB, the `stiction-control` coefficients, and the
//! resulting [`Design`]. No search: the defaults are chosen above it ([`crate::defaults`]).

use stiction_control::{
    AccelerationEstimator, AntiWindup, Biquad, BiquadParams, Cascade, CascadeParams,
    DifferenceEstimator, DifferenceEstimatorParams, DisturbanceObserver, DisturbanceObserverParams,
    FilteredDifferenceEstimator, FilteredDifferenceEstimatorParams, MAX_FIR_TAPS, Mode, Observer,
    ObserverParams, PositionFir, PositionFirParams, PositionP, PositionPParams, Real,
    SpeedController, SpeedControllerForm, SpeedControllerParams, SpeedDifferentiator,
    SpeedDifferentiatorParams,
};

use crate::closed_loop::{self, ClosedLoop, LoopCheck};
use crate::discretize;
use crate::error::DesignError;
use crate::optimum::{
    DampingOptimum, FreeParameter, LoopMode, Tuning, characteristic_polynomial, normalized,
    table_one,
};
use crate::plant::Drive;
use crate::request::{DesignRequest, EstimatorKind, Filters, Structure};

/// Plain f64 coefficients of the cascade (converted to `Cascade<F>` by [`Coefficients::cascade`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// Position gain (position mode).
    pub ka: Option<f64>,
    /// `TB/T` of the speed differentiator (1).
    pub tb_over_t: f64,
    /// Form of the speed controller.
    pub form: SpeedControllerForm,
    /// `T/TI` in controller units (0 for the `P` form).
    pub t_over_ti: f64,
    /// `Kw` in controller units.
    pub kw: f64,
    /// `Km`.
    pub km: f64,
    /// Output limit in controller units.
    pub output_limit: Option<f64>,
    /// Torque per controller unit `g`.
    pub output_gain: f64,
    /// FIR filter on the position before differencing.
    pub speed_filter: Option<PositionFir<f64>>,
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
            form: self.form,
            t_over_ti: f(self.t_over_ti),
            kw: f(self.kw),
            km: f(self.km),
            output_limit: self.output_limit.map(f),
            anti_windup: if self.output_limit.is_some() {
                AntiWindup::Clamp
            } else {
                AntiWindup::None
            },
        })?;
        let fir = match &self.speed_filter {
            Some(fir) => {
                let mut c = [F::ZERO; MAX_FIR_TAPS];
                let taps = fir.coefficients();
                for (d, &s) in c.iter_mut().zip(taps) {
                    *d = f(s);
                }
                Some(PositionFir::try_new(PositionFirParams {
                    coefficients: c.get(..taps.len()).unwrap_or(&[]),
                })?)
            }
            None => None,
        };
        let differentiator = SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            tb_over_t: f(self.tb_over_t),
            fir,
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
            output_gain: f(self.output_gain),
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
    /// `Te, TI, Kw, Km, Ka, TS` (Table I; for explicit gains the gains, `ts` of the rule and the
    /// `te` they give, see [`Design::te`]).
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
    /// [`ClosedLoop`]: crate::closed_loop::ClosedLoop
    pub fn closed_loop(&self) -> Result<ClosedLoop, DesignError> {
        ClosedLoop::new(&self.request.drive, self.request.mode, &self.cascade)
    }

    /// `true` when the exact loop passed the acceptance rule.
    pub fn accepted(&self) -> bool {
        self.check.accepted
    }

    /// The loop's equivalent time constant `Te`, the `s` coefficient of its normalized
    /// polynomial `A(s) = 1 + Te s + ...`: Table I's for a designed structure, the one the gains
    /// give for explicit gains; `None` for explicit gains of the p form (no such polynomial).
    pub fn te(&self) -> Option<f64> {
        (!(self.forced && self.polynomial.is_empty())).then_some(self.tuning.te)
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

/// The drive's own parts of a controller around a tuning: the speed-controller form, the output
/// stage and the speed measurement (the paper's design: `Ip`, `g = 1`, eq. (1)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerForm {
    /// Form of the speed controller.
    pub form: SpeedControllerForm,
    /// Output limit in controller units.
    pub output_limit: Option<f64>,
    /// Torque per controller unit `g`.
    pub output_gain: f64,
    /// FIR filter on the position before differencing.
    pub speed_filter: Option<PositionFir<f64>>,
}

impl ControllerForm {
    /// The form a request asks for.
    pub fn of(req: &DesignRequest) -> Self {
        Self {
            form: req.gains.map_or(SpeedControllerForm::Ip, |g| g.form),
            output_limit: req.output_limit,
            output_gain: req.output_gain.unwrap_or(1.0),
            speed_filter: req.speed_filter,
        }
    }
}

/// Builds the coefficients for given tuning and filters (no check). The tuning's gains are
/// per-unit torque gains; the coefficients are in controller units (divided by `g`; the same
/// numbers for `g = 1`).
pub fn coefficients(
    drive: &Drive,
    structure: Structure,
    tuning: &Tuning,
    filters: &Filters,
    form: &ControllerForm,
) -> Result<Coefficients, DesignError> {
    let filtering = filter_coefficients(drive, structure, filters)?;
    Ok(coefficients_with(drive, tuning, form, filtering))
}

/// The estimator's and the DOB's coefficients, which depend on the drive, the structure and
/// the filter constants only (not on the tuning).
pub(crate) type FilterCoefficients = (Option<EstimatorCoefficients>, Option<(f64, f64)>);

/// The part of [`coefficients`] that depends on the filter constants alone (a search over `Km`
/// at one filter constant computes it once).
pub(crate) fn filter_coefficients(
    drive: &Drive,
    structure: Structure,
    filters: &Filters,
) -> Result<FilterCoefficients, DesignError> {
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
    Ok((estimator, dob))
}

/// [`coefficients`] with the filter part already computed ([`filter_coefficients`]).
pub(crate) fn coefficients_with(
    drive: &Drive,
    tuning: &Tuning,
    form: &ControllerForm,
    (estimator, dob): FilterCoefficients,
) -> Coefficients {
    let t = drive.sample_time;
    let g = form.output_gain;
    let t_over_ti = match form.form {
        SpeedControllerForm::P => 0.0,
        _ => t / tuning.ti,
    };
    Coefficients {
        ka: tuning.ka,
        tb_over_t: drive.tb / t,
        form: form.form,
        t_over_ti: t_over_ti / g,
        kw: tuning.kw / g,
        km: tuning.km,
        output_limit: form.output_limit,
        output_gain: g,
        speed_filter: form.speed_filter,
        estimator,
        dob,
    }
}

/// Tunes one structure for the given damping ratios, filter constants and free parameter of B
/// (`Te` or `Km`, see [`table_one`]): `TS`, Table I (or the request's explicit gains), the
/// coefficients and the check of the exact discrete loop with `min_damping`.
pub fn tune(
    req: &DesignRequest,
    optimum: DampingOptimum,
    filters: Filters,
    free: FreeParameter,
    min_damping: f64,
) -> Result<Design, DesignError> {
    let ts = sum_of_small_time_constants(&req.drive, req.structure, &filters);
    let order = match req.mode {
        LoopMode::Speed => 3,
        LoopMode::Position => 4,
    };
    let form = ControllerForm::of(req);
    let (tuning, forced) = match req.gains {
        Some(g) => {
            let te_rule = ts / optimum.ts_ratio(req.mode);
            // The tuning holds per-unit torque gains: controller gains times g (the P form's
            // integral time is infinite: no integral).
            let out = form.output_gain;
            (
                Tuning {
                    te: te_rule,
                    ti: g.ti.map_or(f64::INFINITY, |ti| ti / out),
                    kw: g.kw * out,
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
    let coefficients = coefficients(&req.drive, req.structure, &tuning, &filters, &form)?;
    let cascade = coefficients.cascade::<f64>()?;
    // Eqs. (5)-(6) hold for the i-p and pi forms alike (the proportional path moves zeros, not
    // poles); the p form has no integral and no damping-optimum equivalent: empty polynomials.
    let mut tuning = tuning;
    let (polynomial, target) = match form.form {
        SpeedControllerForm::P => (Vec::new(), Vec::new()),
        _ => {
            let polynomial = normalized(&characteristic_polynomial(
                &tuning,
                req.drive.tm,
                req.drive.tb,
            ));
            // Explicit gains have the Te of their own polynomial, not the rule's: the target is
            // the damping optimum with that Te, so the two differ only where the damping does.
            if forced && let Some(&a1) = polynomial.get(1).filter(|a| a.is_finite() && **a > 0.0) {
                tuning.te = a1;
            }
            let target = optimum.polynomial(tuning.te, order);
            (polynomial, target)
        }
    };
    let check = closed_loop::check(&req.drive, req.mode, &cascade, min_damping)?;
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
