//! Default filter constants and default `Km` of structure B, chosen by the exact discrete loop.
//!
//! Rule (see the README): among candidates on a grid (filter constants `n T`, `n = 1, 2, ...`;
//! `Km = 0.05, 0.10, ..., 3.0`), keep those whose exact discrete loop is stable with every
//! significant pole damped at least `max(DEFAULT_TARGET_DAMPING, min_damping)`, then take
//! - a filter alone (C's `TF`, or B's filter with `Km`/`Te` given): the smallest admissible one
//!   (least lag, fastest estimate);
//! - `Km` alone (B with the filter given, or without filter): the largest admissible one (stiffest);
//! - both (B with neither given): the pair of largest low-frequency stiffness (`1/TI` in speed mode,
//!   `Ka/TI` in position mode), ties to the smaller filter;
//! - the observer's `Teo`: the smallest admissible one within [`OBSERVER_NOISE_RATIO`] of the ideal
//!   estimator's noise gain (its poles do not move the loop's).

use crate::closed_loop::{ClosedLoop, INPUT_NOISE, LoopCheck, OUTPUT_TORQUE_REF};
use crate::error::DesignError;
use crate::optimum::{DampingOptimum, FreeParameter, Tuning, table_one};
use crate::request::{DesignRequest, EstimatorKind, Filters, Structure};
use crate::tuning::{ControllerForm, coefficients, sum_of_small_time_constants};
use stiction_control::SpeedControllerForm;

/// Damping demanded of a loop chosen by a default rule (stricter than the acceptance limit, so a
/// default has a margin).
pub const DEFAULT_TARGET_DAMPING: f64 = 0.4;
/// The observer's `Teo` (when not given) is the smallest admissible `n T` whose H2 noise gain
/// (position noise to `m1R`) is at most this ratio times that of the same loop with the ideal
/// estimator: the loop's poles do not depend on `Teo` (separation principle), so `Teo` trades only
/// noise against how fast a disturbance is estimated.
pub const OBSERVER_NOISE_RATIO: f64 = 1.25;
/// Largest filter multiple `n` (filter constant `n T`) searched for B's filters.
pub const MAX_FILTER_MULTIPLE_B: usize = 20;
/// Largest filter multiple `n` (`TF = n T`) searched for C's DOB.
pub const MAX_FILTER_MULTIPLE_C: usize = 50;
/// `Km` grid step and upper end.
pub const KM_STEP: f64 = 0.05;
/// Largest `Km` searched.
pub const KM_MAX: f64 = 3.0;

/// The request's filter constant, if given, for the structure's single filter.
fn given_filter(req: &DesignRequest) -> Option<f64> {
    match req.structure {
        Structure::DisturbanceObserver => req.tf,
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => req.tf1,
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => req.tf2,
        Structure::AccelerationFeedback(EstimatorKind::Observer) => req.teo,
        _ => None,
    }
}

fn has_filter(s: Structure) -> bool {
    matches!(
        s,
        Structure::DisturbanceObserver
            | Structure::AccelerationFeedback(
                EstimatorKind::FilteredDifference
                    | EstimatorKind::DoubleDerivative
                    | EstimatorKind::Observer
            )
    )
}

fn with_filter(s: Structure, v: Option<f64>) -> Filters {
    let mut f = Filters::default();
    match s {
        Structure::DisturbanceObserver => f.tf = v,
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => f.tf1 = v,
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => f.tf2 = v,
        Structure::AccelerationFeedback(EstimatorKind::Observer) => f.teo = v,
        _ => {}
    }
    f
}

/// The controller a candidate is judged with: Table I's i-p form with the request's speed
/// measurement and output gain, without the limit (the small-signal loop).
fn search_form(req: &DesignRequest) -> ControllerForm {
    ControllerForm {
        form: SpeedControllerForm::Ip,
        output_limit: None,
        ..ControllerForm::of(req)
    }
}

/// Evaluates one candidate: `Some((tuning, check))` if Table I accepts it (`Km >= 0`) and the
/// loop is admissible at `damping`.
fn admissible(
    req: &DesignRequest,
    optimum: &DampingOptimum,
    filters: &Filters,
    free: FreeParameter,
    damping: f64,
) -> Result<Option<Tuning>, DesignError> {
    let ts = sum_of_small_time_constants(&req.drive, req.structure, filters);
    let tuning = match table_one(req.mode, optimum, req.drive.tm, req.drive.tb, ts, free) {
        Ok(t) => t,
        Err(DesignError::NegativeKm { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    let c = coefficients(
        &req.drive,
        req.structure,
        &tuning,
        filters,
        &search_form(req),
    )?;
    let cascade = c.cascade::<f64>()?;
    let lp = ClosedLoop::new(&req.drive, req.mode, &cascade)?;
    let check = LoopCheck::of(&lp, damping)?;
    Ok(check.accepted.then_some(tuning))
}

/// H2 noise gain (position noise to `m1R`) of a candidate's exact loop.
fn noise_gain(
    req: &DesignRequest,
    structure: Structure,
    tuning: &Tuning,
    filters: &Filters,
) -> Result<f64, DesignError> {
    let c = coefficients(&req.drive, structure, tuning, filters, &search_form(req))?;
    let cascade = c.cascade::<f64>()?;
    let lp = ClosedLoop::new(&req.drive, req.mode, &cascade)?;
    lp.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF)
}

/// The observer's rule: for `n = 1, 2, ...`, `Km` as given (or the largest admissible at
/// `Teo = n T`), accept the first `n` whose noise gain is within [`OBSERVER_NOISE_RATIO`] of the
/// ideal estimator's at the same `Km`.
fn observer_default(
    req: &DesignRequest,
    optimum: &DampingOptimum,
    fixed: Option<FreeParameter>,
    damping: f64,
    km_grid: &[f64],
) -> Result<(Filters, FreeParameter), DesignError> {
    let t = req.drive.sample_time;
    let ideal = Structure::AccelerationFeedback(EstimatorKind::Ideal);
    for n in 1..=MAX_FILTER_MULTIPLE_B {
        let f = with_filter(req.structure, Some(n as f64 * t));
        let candidate = match fixed {
            Some(free) => admissible(req, optimum, &f, free, damping)?.map(|tu| (tu, free)),
            None => {
                let mut best = None;
                for &km in km_grid {
                    let free = FreeParameter::Km(km);
                    if let Some(tu) = admissible(req, optimum, &f, free, damping)? {
                        best = Some((tu, free));
                    }
                }
                best
            }
        };
        let Some((tuning, free)) = candidate else {
            continue;
        };
        let own = noise_gain(req, req.structure, &tuning, &f)?;
        let reference = noise_gain(req, ideal, &tuning, &Filters::default())?;
        if own <= OBSERVER_NOISE_RATIO * reference {
            return Ok((f, free));
        }
    }
    Err(DesignError::NoAdmissibleDefault {
        field: "teo",
        structure: req.structure.name(),
    })
}

fn low_frequency_stiffness(t: &Tuning) -> f64 {
    t.ka.unwrap_or(1.0) / t.ti
}

/// Resolves the filter constant and the free parameter of B (`free` is `FreeParameter::None` for
/// A and C). Returns the filters and the free parameter to use.
pub fn resolve(
    req: &DesignRequest,
    optimum: &DampingOptimum,
    min_damping: f64,
) -> Result<(Filters, FreeParameter), DesignError> {
    let damping = DEFAULT_TARGET_DAMPING.max(min_damping);
    let t = req.drive.sample_time;
    let s = req.structure;
    let is_b = matches!(s, Structure::AccelerationFeedback(_));
    let given_free = match (req.te, req.km) {
        (Some(te), _) => Some(FreeParameter::Te(te)),
        (None, Some(km)) => Some(FreeParameter::Km(km)),
        _ => None,
    };
    // Explicit gains: only the filter may need a default; its rule uses the structure's Table I
    // design (the explicit gains are checked afterwards).
    let explicit = req.gains.is_some();
    let fixed_free = if !is_b {
        Some(FreeParameter::None)
    } else if explicit {
        // Filter default for explicit gains: the one Table I would pair with Km = the given km.
        Some(FreeParameter::Km(req.gains.map_or(0.0, |g| g.km)))
    } else {
        given_free
    };
    let filter = given_filter(req);
    let no_default = |field: &'static str| DesignError::NoAdmissibleDefault {
        field,
        structure: s.name(),
    };
    let filter_field = match s {
        Structure::DisturbanceObserver => "tf",
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => "tf1",
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => "tf2",
        Structure::AccelerationFeedback(EstimatorKind::Observer) => "teo",
        _ => "km",
    };
    let n_max = if s == Structure::DisturbanceObserver {
        MAX_FILTER_MULTIPLE_C
    } else {
        MAX_FILTER_MULTIPLE_B
    };
    let km_grid = || (1..=((KM_MAX / KM_STEP).round() as usize)).map(|i| i as f64 * KM_STEP);
    if s == Structure::AccelerationFeedback(EstimatorKind::Observer)
        && filter.is_none()
        && !explicit
    {
        let grid: Vec<f64> = km_grid().collect();
        return observer_default(req, optimum, fixed_free, damping, &grid);
    }
    match (has_filter(s), filter, fixed_free) {
        // Nothing to choose.
        (false, _, Some(free)) => Ok((Filters::default(), free)),
        (true, Some(v), Some(free)) => Ok((with_filter(s, Some(v)), free)),
        // Filter alone: smallest admissible.
        (true, None, Some(free)) => {
            for n in 1..=n_max {
                let f = with_filter(s, Some(n as f64 * t));
                if admissible(req, optimum, &f, free, damping)?.is_some() {
                    return Ok((f, free));
                }
            }
            if explicit {
                // The user's gains are analysed (and flagged) anyway; fall back to the slowest.
                return Ok((with_filter(s, Some(n_max as f64 * t)), free));
            }
            Err(no_default(filter_field))
        }
        // Km alone: largest admissible.
        (hf, v, None) if !hf || v.is_some() => {
            let f = with_filter(s, v);
            let mut best = None;
            for km in km_grid() {
                if admissible(req, optimum, &f, FreeParameter::Km(km), damping)?.is_some() {
                    best = Some(km);
                }
            }
            best.map(|km| (f, FreeParameter::Km(km)))
                .ok_or_else(|| no_default("km"))
        }
        // Both: largest low-frequency stiffness.
        (_, _, None) => {
            let mut best: Option<(f64, Filters, f64)> = None;
            for n in 1..=n_max {
                let f = with_filter(s, Some(n as f64 * t));
                for km in km_grid() {
                    if let Some(tu) = admissible(req, optimum, &f, FreeParameter::Km(km), damping)?
                    {
                        let k = low_frequency_stiffness(&tu);
                        if best.as_ref().is_none_or(|b| k > b.0 * (1.0 + 1e-12)) {
                            best = Some((k, f, km));
                        }
                    }
                }
            }
            best.map(|(_, f, km)| (f, FreeParameter::Km(km)))
                .ok_or_else(|| no_default("km"))
        }
    }
}
