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
//!
//! Torque-noise budget (B with (9) or (10), no explicit gains): a candidate is admissible only if
//! its rms torque-reference noise `sigma_m1R = H2(noise -> m1R) sigma_pos`, with
//! `sigma_pos = sqrt(q^2/12 + sigma_n^2)` ([`crate::request::position_noise_rms`]), is at most
//! the budget (the request's, or by default structure A's own `sigma_m1R` on the same drive and
//! measurement: [`torque_noise_budget`]). Without position noise it never binds. Candidates
//! that pass the damping rule but not the budget end in [`DesignError::NoiseBudget`].

use std::cell::Cell;

use nalgebra::Complex;

use crate::closed_loop::{ClosedLoop, INPUT_NOISE, LoopCheck, OUTPUT_TORQUE_REF};
use crate::discretize;
use crate::error::{DefaultSearch, DesignError};
use crate::linalg::sort_poles;
use crate::optimum::{DampingOptimum, FreeParameter, Tuning, table_one};
use crate::plant::ZohPlant;
use crate::request::{DesignRequest, EstimatorKind, Filters, Structure};
use crate::tuning::{
    ControllerForm, FilterCoefficients, coefficients_with, filter_coefficients,
    sum_of_small_time_constants,
};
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

/// The torque-noise limit of a search: the rms position noise and the budget (per-unit torque).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Limit {
    position_noise_rms: f64,
    budget: f64,
}

/// Judges the candidates of one search: the damping rule, then the noise limit (if any); keeps
/// the least noise of the candidates that passed the damping rule, for the error.
struct Judge<'a> {
    req: &'a DesignRequest,
    optimum: &'a DampingOptimum,
    damping: f64,
    limit: Option<Limit>,
    least_noise: f64,
    over_budget: bool,
    /// The best least damping of a stable candidate loop so far.
    best_damping: Option<f64>,
    loops: Loops,
    /// Counts the candidates refused by a proof of instability; `None`: no proofs tried.
    proofs: Option<&'a Cell<usize>>,
}

impl<'a> Judge<'a> {
    fn new(
        req: &'a DesignRequest,
        optimum: &'a DampingOptimum,
        damping: f64,
        limit: Option<Limit>,
        proofs: Option<&'a Cell<usize>>,
    ) -> Self {
        Self {
            req,
            optimum,
            damping,
            limit,
            least_noise: f64::INFINITY,
            over_budget: false,
            best_damping: None,
            loops: Loops::default(),
            proofs,
        }
    }

    /// `Some(tuning)` if Table I accepts the candidate (`Km >= 0`), its loop is admissible at
    /// `damping`, and its torque noise is within the limit.
    fn admissible(
        &mut self,
        filters: &Filters,
        free: FreeParameter,
    ) -> Result<Option<Tuning>, DesignError> {
        self.admissible_as(self.req.structure, filters, filters, free)
    }

    /// [`Judge::admissible`] of the candidate's Table I tuning (`TS` from the request's structure
    /// and `filters`) judged on the loop of `structure` with `loop_filters`.
    fn admissible_as(
        &mut self,
        structure: Structure,
        loop_filters: &Filters,
        filters: &Filters,
        free: FreeParameter,
    ) -> Result<Option<Tuning>, DesignError> {
        let req = self.req;
        let ts = sum_of_small_time_constants(&req.drive, req.structure, filters);
        let tuning = match table_one(req.mode, self.optimum, req.drive.tm, req.drive.tb, ts, free) {
            Ok(t) => t,
            Err(DesignError::NegativeKm { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        let lp = self.loops.build(req, structure, &tuning, loop_filters)?;
        let check = match self.proofs {
            // Most candidates a search refuses are unstable: a proof of that is cheaper than the
            // poles (and a proven-unstable loop adds nothing to `best_damping`).
            Some(proofs) => match LoopCheck::unless_unstable(&lp, self.damping)? {
                Some(check) => check,
                None => {
                    proofs.set(proofs.get() + 1);
                    return Ok(None);
                }
            },
            None => LoopCheck::of(&lp, self.damping)?,
        };
        if check.max_pole_magnitude < 1.0 {
            self.best_damping = Some(
                self.best_damping
                    .map_or(check.least_damping, |b| b.max(check.least_damping)),
            );
        }
        if !check.accepted {
            return Ok(None);
        }
        if let Some(limit) = self.limit {
            let noise = lp.torque_noise_rms(limit.position_noise_rms)?;
            self.least_noise = self.least_noise.min(noise);
            if noise > limit.budget {
                self.over_budget = true;
                return Ok(None);
            }
        }
        Ok(Some(tuning))
    }

    /// The error of a search over `searched` (first and last value of `field`) that found
    /// nothing: over the budget if that is what refused the candidates that passed the damping
    /// rule, else no admissible default of `field`, with what the search saw.
    fn nothing_found(
        &self,
        field: &'static str,
        searched: (f64, f64),
        given: Option<(&'static str, f64)>,
    ) -> DesignError {
        match self.limit {
            Some(limit) if self.over_budget => DesignError::NoiseBudget {
                structure: self.req.structure.name(),
                budget: limit.budget,
                least_noise: self.least_noise,
            },
            _ => DesignError::NoAdmissibleDefault {
                field,
                structure: self.req.structure.name(),
                search: Box::new(DefaultSearch {
                    searched,
                    given,
                    damping: self.damping,
                    best_damping: self.best_damping,
                    noise_ratio: None,
                }),
            },
        }
    }
}

/// Builds the exact loops of candidates (the search's controller form) on what the candidates of
/// one search share: the drive's ZOH plant, and the estimator's or DOB's coefficients at the last
/// filter constants (a matrix exponential for the observer). The loops are those of
/// [`coefficients`] and [`ClosedLoop::new`], errors in the same order.
#[derive(Default)]
struct Loops {
    plant: Option<ZohPlant>,
    filtering: Option<(Structure, Filters, FilterCoefficients)>,
}

/// The same filter constants, bit for bit.
fn same_filters(a: &Filters, b: &Filters) -> bool {
    let bits = |f: &Filters| [f.tf, f.tf1, f.tf2, f.teo].map(|v| v.map(f64::to_bits));
    bits(a) == bits(b)
}

impl Loops {
    fn build(
        &mut self,
        req: &DesignRequest,
        structure: Structure,
        tuning: &Tuning,
        filters: &Filters,
    ) -> Result<ClosedLoop, DesignError> {
        let filtering = match &self.filtering {
            Some((s, f, c)) if *s == structure && same_filters(f, filters) => *c,
            _ => {
                let c = filter_coefficients(&req.drive, structure, filters)?;
                self.filtering = Some((structure, *filters, c));
                c
            }
        };
        let c = coefficients_with(&req.drive, tuning, &search_form(req), filtering);
        let cascade = c.cascade::<f64>()?;
        req.drive.validate()?;
        let plant = *self.plant.get_or_insert_with(|| req.drive.zoh());
        ClosedLoop::around(&req.drive, req.mode, &cascade, plant)
    }
}

/// The torque-noise budget that limits the defaults of `req` (per-unit rms torque): the request's
/// `torque_noise_budget`, or by default the rms torque-reference noise of structure A on the same
/// drive, measurement, damping ratios and controller form (Table I with `TS = T + Tei`).
/// `None` where no budget applies: structures other than B with (9) or (10), explicit gains.
/// Without position noise the default is 0 and binds nothing (every loop's noise is then 0).
pub fn torque_noise_budget(
    req: &DesignRequest,
    optimum: &DampingOptimum,
) -> Result<Option<f64>, DesignError> {
    if !req.structure.has_noise_budget() || req.gains.is_some() {
        return Ok(None);
    }
    if let Some(b) = req.torque_noise_budget {
        return Ok(Some(b));
    }
    let sigma = req.position_noise_rms();
    if sigma == 0.0 {
        return Ok(Some(0.0));
    }
    let standard = Structure::Standard;
    let filters = Filters::default();
    let ts = sum_of_small_time_constants(&req.drive, standard, &filters);
    let tuning = table_one(
        req.mode,
        optimum,
        req.drive.tm,
        req.drive.tb,
        ts,
        FreeParameter::None,
    )?;
    Loops::default()
        .build(req, standard, &tuning, &filters)?
        .torque_noise_rms(sigma)
        .map(Some)
}

/// The limit of the search for `req`: only where a budget applies and the measurement is noisy.
fn search_limit(
    req: &DesignRequest,
    optimum: &DampingOptimum,
) -> Result<Option<Limit>, DesignError> {
    let position_noise_rms = req.position_noise_rms();
    if position_noise_rms == 0.0 {
        return Ok(None);
    }
    Ok(torque_noise_budget(req, optimum)?.map(|budget| Limit {
        position_noise_rms,
        budget,
    }))
}

/// H2 noise gain (position noise to `m1R`) of a candidate's exact loop.
fn noise_gain(
    judge: &mut Judge<'_>,
    structure: Structure,
    tuning: &Tuning,
    filters: &Filters,
) -> Result<f64, DesignError> {
    let req = judge.req;
    judge
        .loops
        .build(req, structure, tuning, filters)?
        .h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF)
}

/// The observer's rule: for `n = 1, 2, ...`, `Km` as given (or the largest admissible at
/// `Teo = n T`), accept the first `n` whose noise gain is within [`OBSERVER_NOISE_RATIO`] of the
/// ideal estimator's at the same `Km`.
fn observer_default(
    judge: &mut Judge<'_>,
    fixed: Option<FreeParameter>,
    km_grid: &[f64],
) -> Result<(Filters, FreeParameter), DesignError> {
    let req = judge.req;
    let t = req.drive.sample_time;
    let ideal = Structure::AccelerationFeedback(EstimatorKind::Ideal);
    let mut least_ratio: Option<f64> = None;
    for n in 1..=MAX_FILTER_MULTIPLE_B {
        let f = with_filter(req.structure, Some(n as f64 * t));
        let candidate = match fixed {
            Some(free) => judge.admissible(&f, free)?.map(|tu| (tu, free)),
            None => {
                let mut best = None;
                for &km in km_grid {
                    let free = FreeParameter::Km(km);
                    if let Some(tu) = judge.admissible(&f, free)? {
                        best = Some((tu, free));
                    }
                }
                best
            }
        };
        let Some((tuning, free)) = candidate else {
            continue;
        };
        let own = noise_gain(judge, req.structure, &tuning, &f)?;
        let reference = noise_gain(judge, ideal, &tuning, &Filters::default())?;
        if own <= OBSERVER_NOISE_RATIO * reference {
            return Ok((f, free));
        }
        let ratio = own / reference;
        least_ratio = Some(least_ratio.map_or(ratio, |r| r.min(ratio)));
    }
    let searched = (t, MAX_FILTER_MULTIPLE_B as f64 * t);
    let mut e = judge.nothing_found("teo", searched, fixed.and_then(given));
    if let DesignError::NoAdmissibleDefault { search, .. } = &mut e {
        search.noise_ratio = least_ratio;
    }
    Err(e)
}

/// A free parameter of B as the design input it was given as (`("km", 2.5)`).
fn given(free: FreeParameter) -> Option<(&'static str, f64)> {
    match free {
        FreeParameter::Te(te) => Some(("te", te)),
        FreeParameter::Km(km) => Some(("km", km)),
        FreeParameter::None => None,
    }
}

fn low_frequency_stiffness(t: &Tuning) -> f64 {
    t.ka.unwrap_or(1.0) / t.ti
}

/// The `Km` grid of the searches, ascending: `KM_STEP, 2 KM_STEP, ..., KM_MAX`.
fn km_grid() -> impl DoubleEndedIterator<Item = f64> + ExactSizeIterator {
    (1..(KM_MAX / KM_STEP).round() as usize + 1).map(|i| i as f64 * KM_STEP)
}

/// One default search: what the request fixes and what the rule looks for.
struct Search<'a> {
    req: &'a DesignRequest,
    optimum: &'a DampingOptimum,
    damping: f64,
    limit: Option<Limit>,
    explicit: bool,
    fixed_free: Option<FreeParameter>,
    filter: Option<f64>,
    /// Whether candidates are first tried for a proof of instability ([`LoopCheck::unless_unstable`];
    /// always, but for the test that the proofs change no choice), and how many were so refused.
    prove_unstable: bool,
    proofs: Cell<usize>,
}

/// Resolves the filter constant and the free parameter of B (`free` is `FreeParameter::None` for
/// A and C). Returns the filters and the free parameter to use.
///
/// The searches of `Km` visit their candidates from the stiffest down and stop at the first that
/// the rule must pick ([`Search::fast`]); where that order cannot decide (a candidate's analysis
/// fails, or no candidate is admissible) the whole grid is scanned in the rule's order
/// ([`Search::exhaustive`]), which then words the error. Both give the same choice.
pub fn resolve(
    req: &DesignRequest,
    optimum: &DampingOptimum,
    min_damping: f64,
) -> Result<(Filters, FreeParameter), DesignError> {
    let search = Search::new(req, optimum, min_damping)?;
    match search.fast() {
        Some(found) => Ok(found),
        None => search.exhaustive(),
    }
}

impl<'a> Search<'a> {
    fn new(
        req: &'a DesignRequest,
        optimum: &'a DampingOptimum,
        min_damping: f64,
    ) -> Result<Self, DesignError> {
        let damping = DEFAULT_TARGET_DAMPING.max(min_damping);
        let is_b = matches!(req.structure, Structure::AccelerationFeedback(_));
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
        // The budget limits the searched defaults of (9) and (10); explicit gains have none.
        let limit = if explicit {
            None
        } else {
            search_limit(req, optimum)?
        };
        Ok(Self {
            req,
            optimum,
            damping,
            limit,
            explicit,
            fixed_free,
            filter: given_filter(req),
            prove_unstable: true,
            proofs: Cell::new(0),
        })
    }

    fn judge(&self) -> Judge<'_> {
        let proofs = self.prove_unstable.then_some(&self.proofs);
        Judge::new(self.req, self.optimum, self.damping, self.limit, proofs)
    }

    fn n_max(&self) -> usize {
        if self.req.structure == Structure::DisturbanceObserver {
            MAX_FILTER_MULTIPLE_C
        } else {
            MAX_FILTER_MULTIPLE_B
        }
    }

    fn is_observer_default(&self) -> bool {
        self.req.structure == Structure::AccelerationFeedback(EstimatorKind::Observer)
            && self.filter.is_none()
            && !self.explicit
    }

    /// The choice of the searches over `Km` by visiting the candidates in an order that lets the
    /// search stop early; `None` where this cannot decide (a candidate's analysis failed, nothing
    /// is admissible, a stiffness is not finite) or there is no such search. A `Some` is the
    /// choice of [`Search::exhaustive`] whenever that finds one.
    fn fast(&self) -> Option<(Filters, FreeParameter)> {
        let s = self.req.structure;
        if self.is_observer_default() {
            return match self.fixed_free {
                None => self.fast_observer(),
                Some(_) => None,
            };
        }
        match (has_filter(s), self.filter, self.fixed_free) {
            // Km alone: the largest admissible is the first admissible from the top.
            (hf, v, None) if !hf || v.is_some() => {
                let f = with_filter(s, v);
                let (_, free) = largest_km(&mut self.judge(), &f).ok()??;
                Some((f, free))
            }
            (true, None, None) => self.fast_both(),
            _ => None,
        }
    }

    /// The observer's rule with `Km` free ([`observer_default`]) by the separation principle: the
    /// poles of the loop with the observer are those of the same loop with the ideal estimator
    /// (the same tuning: `TS` does not depend on `Teo`), the observer's error poles as designed,
    /// and 0 (the held torque reference the observer takes). The largest admissible `Km` of a `Teo`
    /// is therefore that of the ideal estimator's loop, four states smaller, found once from the
    /// top, wherever the error poles of `Teo` pass the rule themselves. [`Search::exhaustive`]
    /// judges the whole loops; the test that the two choose alike covers the principle.
    fn fast_observer(&self) -> Option<(Filters, FreeParameter)> {
        let req = self.req;
        let t = req.drive.sample_time;
        let ideal = Structure::AccelerationFeedback(EstimatorKind::Ideal);
        let mut judge = self.judge();
        let mut ideal_km = None;
        for n in 1..=MAX_FILTER_MULTIPLE_B {
            let f = with_filter(req.structure, Some(n as f64 * t));
            let teo = f.teo?;
            let observer = discretize::observer(&req.drive, teo, &DampingOptimum::SPEED).ok()?;
            let mut error_poles = observer.poles.to_vec();
            error_poles.push(Complex::new(0.0, 0.0));
            sort_poles(&mut error_poles);
            if !LoopCheck::of_poles(error_poles, t, self.damping).accepted {
                continue;
            }
            let found = match ideal_km {
                Some(found) => found,
                None => {
                    let found = largest_km_on(&mut judge, ideal, &Filters::default(), &f).ok()?;
                    *ideal_km.insert(found)
                }
            };
            // No admissible Km: the scan decides and words the error.
            let (tuning, free) = found?;
            let own = noise_gain(&mut judge, req.structure, &tuning, &f).ok()?;
            let reference = noise_gain(&mut judge, ideal, &tuning, &Filters::default()).ok()?;
            if own <= OBSERVER_NOISE_RATIO * reference {
                return Some((f, free));
            }
        }
        None
    }

    /// The rule for a filter and `Km` both free: the admissible pair of largest low-frequency
    /// stiffness, ties (within a relative `1e-12`) to the pair met first in the order of
    /// [`Search::exhaustive`] (filter, then `Km`, ascending).
    ///
    /// The stiffness of a candidate follows from Table I alone, so the candidates are judged from
    /// the stiffest down. Let `k*` be the stiffness of the first admissible one and `T <= k*` the
    /// first stiffness from there down with a gap below it: the next smaller stiffness `k'` has
    /// `k' (1 + 1e-12) < T`. Every candidate above `k*` is refused; those from `k*` down to `T`
    /// are judged. The exhaustive scan's best so far is replaced by any candidate of at least
    /// `T` while it is below `T` (it is then below `T / (1 + 1e-12)`), and never by one below `T`
    /// once it is at least `T`: its choice is that of the same scan over the admissible
    /// candidates of at least `T` alone, which is what is returned.
    fn fast_both(&self) -> Option<(Filters, FreeParameter)> {
        let req = self.req;
        let s = req.structure;
        let t = req.drive.sample_time;
        let n_max = self.n_max();
        let grid = km_grid();
        let per_filter = grid.len();
        // (stiffness, index in the exhaustive order)
        let mut order: Vec<(f64, usize)> = Vec::with_capacity(n_max * per_filter);
        for n in 1..=n_max {
            let f = with_filter(s, Some(n as f64 * t));
            let ts = sum_of_small_time_constants(&req.drive, s, &f);
            for km in km_grid() {
                let tu = table_one(
                    req.mode,
                    self.optimum,
                    req.drive.tm,
                    req.drive.tb,
                    ts,
                    FreeParameter::Km(km),
                )
                .ok()?;
                let k = low_frequency_stiffness(&tu);
                if !(k.is_finite() && k > 0.0) {
                    return None;
                }
                order.push((k, order.len()));
            }
        }
        // Stiffest first; equal stiffness in the exhaustive order (a stable sort).
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        let candidate = |index: usize| {
            let n = index / per_filter + 1;
            let km = (index % per_filter + 1) as f64 * KM_STEP;
            (with_filter(s, Some(n as f64 * t)), km)
        };
        let tie = 1.0 + 1e-12;
        let mut judge = self.judge();
        let mut admitted: Vec<(usize, f64)> = Vec::new();
        for (j, &(k, index)) in order.iter().enumerate() {
            // Above the first admissible, or not yet past a gap below it.
            if admitted.is_empty() || order[j - 1].0 <= k * tie {
                let (f, km) = candidate(index);
                if let Some(tu) = judge.admissible(&f, FreeParameter::Km(km)).ok()? {
                    admitted.push((index, low_frequency_stiffness(&tu)));
                }
            } else {
                break;
            }
        }
        // The exhaustive scan over what was admitted, in its order.
        admitted.sort_by_key(|&(index, _)| index);
        let mut best: Option<(f64, usize)> = None;
        for (index, k) in admitted {
            if best.as_ref().is_none_or(|b| k > b.0 * tie) {
                best = Some((k, index));
            }
        }
        let (f, km) = candidate(best?.1);
        Some((f, FreeParameter::Km(km)))
    }

    /// Every candidate in the rule's order (filter, then `Km`, ascending); the first failing
    /// analysis is the error, and a search that finds nothing says what it saw.
    fn exhaustive(&self) -> Result<(Filters, FreeParameter), DesignError> {
        let req = self.req;
        let t = req.drive.sample_time;
        let s = req.structure;
        let (explicit, fixed_free, filter) = (self.explicit, self.fixed_free, self.filter);
        let mut judge = self.judge();
        let filter_field = match s {
            Structure::DisturbanceObserver => "tf",
            Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => "tf1",
            Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => "tf2",
            Structure::AccelerationFeedback(EstimatorKind::Observer) => "teo",
            _ => "km",
        };
        let n_max = self.n_max();
        if self.is_observer_default() {
            let grid: Vec<f64> = km_grid().collect();
            return observer_default(&mut judge, fixed_free, &grid);
        }
        match (has_filter(s), filter, fixed_free) {
            // Nothing to choose.
            (false, _, Some(free)) => Ok((Filters::default(), free)),
            (true, Some(v), Some(free)) => Ok((with_filter(s, Some(v)), free)),
            // Filter alone: smallest admissible.
            (true, None, Some(free)) => {
                for n in 1..=n_max {
                    let f = with_filter(s, Some(n as f64 * t));
                    if judge.admissible(&f, free)?.is_some() {
                        return Ok((f, free));
                    }
                }
                if explicit {
                    // The user's gains are analysed (and flagged) anyway; fall back to the slowest.
                    return Ok((with_filter(s, Some(n_max as f64 * t)), free));
                }
                Err(judge.nothing_found(filter_field, (t, n_max as f64 * t), given(free)))
            }
            // Km alone: largest admissible.
            (hf, v, None) if !hf || v.is_some() => {
                let f = with_filter(s, v);
                let mut best = None;
                for km in km_grid() {
                    if judge.admissible(&f, FreeParameter::Km(km))?.is_some() {
                        best = Some(km);
                    }
                }
                best.map(|km| (f, FreeParameter::Km(km))).ok_or_else(|| {
                    judge.nothing_found("km", (KM_STEP, KM_MAX), v.map(|v| (filter_field, v)))
                })
            }
            // Both: largest low-frequency stiffness.
            (_, _, None) => {
                let mut best: Option<(f64, Filters, f64)> = None;
                for n in 1..=n_max {
                    let f = with_filter(s, Some(n as f64 * t));
                    for km in km_grid() {
                        if let Some(tu) = judge.admissible(&f, FreeParameter::Km(km))? {
                            let k = low_frequency_stiffness(&tu);
                            if best.as_ref().is_none_or(|b| k > b.0 * (1.0 + 1e-12)) {
                                best = Some((k, f, km));
                            }
                        }
                    }
                }
                best.map(|(_, f, km)| (f, FreeParameter::Km(km)))
                    .ok_or_else(|| judge.nothing_found("km", (KM_STEP, KM_MAX), None))
            }
        }
    }
}

/// The largest admissible `Km` of the grid with filters `f` and its tuning: the grid from the top,
/// the first admissible one.
fn largest_km(
    judge: &mut Judge<'_>,
    f: &Filters,
) -> Result<Option<(Tuning, FreeParameter)>, DesignError> {
    largest_km_on(judge, judge.req.structure, f, f)
}

/// [`largest_km`] with the candidates judged on the loop of `structure` with `loop_filters`
/// ([`Judge::admissible_as`]).
fn largest_km_on(
    judge: &mut Judge<'_>,
    structure: Structure,
    loop_filters: &Filters,
    f: &Filters,
) -> Result<Option<(Tuning, FreeParameter)>, DesignError> {
    for km in km_grid().rev() {
        let free = FreeParameter::Km(km);
        if let Some(tu) = judge.admissible_as(structure, loop_filters, f, free)? {
            return Ok(Some((tu, free)));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimum::LoopMode;
    use crate::plant::Drive;

    /// A small deterministic generator (splitmix64).
    struct SplitMix(u64);

    impl SplitMix {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn pick<T: Copy>(&mut self, v: &[T]) -> T {
            v[(self.next() % v.len() as u64) as usize]
        }
        /// Log-uniform in `[lo, hi]`.
        fn log(&mut self, lo: f64, hi: f64) -> f64 {
            let u = (self.next() >> 11) as f64 / (1u64 << 53) as f64;
            lo * (hi / lo).powf(u)
        }
    }

    /// The early-stopping searches choose what the scan of the whole grid chooses, and decline
    /// (so that the scan decides and words the error) wherever the scan finds nothing; with or
    /// without the proofs of instability.
    #[test]
    fn fast_searches_choose_what_the_whole_grid_scan_chooses() {
        let b = |e| Structure::AccelerationFeedback(e);
        let structures = [
            b(EstimatorKind::Ideal),
            b(EstimatorKind::Difference),
            b(EstimatorKind::FilteredDifference),
            b(EstimatorKind::DoubleDerivative),
            b(EstimatorKind::Observer),
        ];
        let mut rng = SplitMix(7);
        let (mut decided, mut declined, mut proofs, mut observers) = (0, 0, 0, 0);
        // The last 80 cases are all observers (their fast rule is the separation principle).
        for case in 0..320 {
            let t = rng.log(2.5e-4, 4e-3);
            let drive = Drive {
                tm: rng.log(0.001, 2.0),
                tb: rng.pick(&[0.02, 1.0]),
                tei: t * rng.log(0.1, 5.0),
                sample_time: t,
            };
            let mode = rng.pick(&[LoopMode::Speed, LoopMode::Position]);
            let structure = structures[if case < 240 { case % 5 } else { 4 }];
            let mut req = DesignRequest::new(drive, mode, structure);
            if rng.next().is_multiple_of(3) {
                req.encoder_quantum = Some(rng.log(1e-6, 1e-3));
            }
            req.min_damping = rng.pick(&[None, None, Some(0.45), Some(0.6), Some(0.7)]);
            if rng.next().is_multiple_of(5) {
                match req.structure {
                    Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => {
                        req.tf1 = Some(4.0 * t)
                    }
                    Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => {
                        req.tf2 = Some(3.0 * t)
                    }
                    _ => {}
                }
            }
            let optimum = DampingOptimum::for_mode(mode);
            let min_damping = req
                .min_damping
                .unwrap_or(crate::request::DEFAULT_MIN_DAMPING);
            let Ok(search) = Search::new(&req, &optimum, min_damping) else {
                continue;
            };
            let exhaustive = search.exhaustive();
            let fast = search.fast();
            // The proofs of instability change nothing: the same choices (or errors) without.
            proofs += search.proofs.get();
            let mut plain = Search::new(&req, &optimum, min_damping).expect("the same search");
            plain.prove_unstable = false;
            assert_eq!(plain.fast(), fast, "case {case}: {req:?}");
            assert_eq!(
                format!("{:?}", plain.exhaustive()),
                format!("{exhaustive:?}"),
                "case {case}: {req:?}"
            );
            assert_eq!(plain.proofs.get(), 0);
            match (fast, exhaustive) {
                (Some(fast), Ok(all)) => {
                    assert_eq!(fast, all, "case {case}: {req:?}");
                    decided += 1;
                    if req.structure == b(EstimatorKind::Observer) {
                        observers += 1;
                    }
                }
                (None, _) => declined += 1,
                (Some(fast), Err(e)) => {
                    panic!("case {case}: {req:?}: chose {fast:?} where the scan fails: {e}")
                }
            }
        }
        // The observer's choices by the separation principle among them.
        assert!(
            decided > 150 && declined > 10 && proofs > 10_000 && observers > 50,
            "{decided} decided ({observers} observers), {declined} declined, {proofs} candidates \
             proven unstable"
        );
    }
}
