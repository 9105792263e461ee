//! A bounded, counted Levenberg-Marquardt fit on top of the `levenberg-marquardt` crate, for
//! residuals that may be expensive (a whole simulation each): every evaluation is counted, the
//! count never exceeds the budget, and a non-finite residual ends the fit with an error.

use std::cell::RefCell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::DMatrix;
use nalgebra_lm::{Dyn, Owned, U1};

type LmVector = nalgebra_lm::DVector<f64>;
type LmMatrix = nalgebra_lm::DMatrix<f64>;

/// Singular values below this fraction of the largest (columns scaled to unit norm) count as
/// zero when the covariance is formed: the parameters along them are not determined.
pub const SINGULAR_TOLERANCE: f64 = 1e-10;

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Most residual evaluations in all (each point of a Jacobian counts; `n` of them are kept
    /// for the Jacobian of the standard deviations at the end). At least `2 n + 1`.
    pub max_evaluations: usize,
    /// Forward-difference step relative to the parameter: `h = relative_step * max(|x|, |x0|)`
    /// (times 1 where both are 0), in `(0, 0.1]`.
    pub relative_step: f64,
    /// Lower bounds (empty: none; entries may be `-inf`). Bounds are kept by reparametrization
    /// (as MINUIT): both bounds `x = lo + (hi - lo)(1 + sin u)/2`, a lower one only
    /// `x = lo - 1 + sqrt(u^2 + 1)`, an upper one only `x = hi + 1 - sqrt(u^2 + 1)`.
    pub lower: Vec<f64>,
    /// Upper bounds (empty: none; entries may be `+inf`). A finite bound pair needs `lo < hi`
    /// and the start strictly inside.
    pub upper: Vec<f64>,
    /// Relative tolerance of the `ftol` and `xtol` convergence tests, > 0.
    pub tolerance: f64,
}

impl Default for FitOptions {
    /// 1000 evaluations, `relative_step` 1.5e-8 (`sqrt(eps)`: the forward-difference optimum for
    /// residuals exact to rounding), no bounds, tolerance 1e-12.
    fn default() -> Self {
        FitOptions {
            max_evaluations: 1000,
            relative_step: f64::EPSILON.sqrt(),
            lower: Vec::new(),
            upper: Vec::new(),
            tolerance: 1e-12,
        }
    }
}

/// Why the fit stopped (every one returns the best point found).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The relative reduction of the sum of squares or of the step fell below the tolerance.
    Converged,
    /// The residuals are exactly zero.
    ResidualsZero,
    /// The residuals are orthogonal to the Jacobian's columns (a stationary point).
    Orthogonal,
    /// No further improvement is possible in f64 (the tolerance is below rounding).
    RoundingLimit,
    /// The evaluation budget is spent.
    MaxEvaluations,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// The best parameters found (smallest residual norm of all evaluations).
    pub x: Vec<f64>,
    /// Standard deviation of each parameter, `sqrt(diag(sigma^2 (J^T J)^-1))` with
    /// `sigma^2 = ||r||^2 / (m - n)` and `J` the forward-difference Jacobian at `x` with respect to
    /// the parameters themselves; `None` where the residuals do not determine it (a direction of
    /// `J` numerically zero), at a bound, or when `m <= n`.
    pub std: Vec<Option<f64>>,
    /// Condition number of the Jacobian at the optimum, its columns scaled to unit norm (`None`
    /// when it is rank deficient or there are no more residuals than parameters).
    pub condition_number: Option<f64>,
    /// Residuals at `x`.
    pub residuals: Vec<f64>,
    /// `||r||` at `x`.
    pub residual_norm: f64,
    /// Residual evaluations made, every Jacobian column counted.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Why a fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError<E> {
    /// The residual function returned an error.
    #[error("residual evaluation failed: {0}")]
    Residual(E),
    /// A residual was NaN or infinite.
    #[error("residual {index} is not finite at evaluation {evaluation} (x = {x:?})")]
    NonFinite {
        /// Which evaluation (1 = the start).
        evaluation: usize,
        /// Which residual.
        index: usize,
        /// The parameters evaluated.
        x: Vec<f64>,
    },
    /// An option or the start is invalid.
    #[error("`{field}` is invalid: {reason}")]
    Invalid {
        /// Option or argument name.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The solver stopped on a numerical failure of its own (overflow in its linear algebra).
    #[error("Levenberg-Marquardt failed: {0}")]
    Solver(String),
}

/// Fits `x` to minimise `||r(x)||^2`, `r` of `m` values, from `x0`. `residuals(x, r)` fills `r`.
/// Deterministic: the same closure and start give the same evaluations in the same order.
pub fn fit<E>(
    mut residuals: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    x0: &[f64],
    m: usize,
    options: &FitOptions,
) -> Result<FitResult, FitError<E>> {
    let n = x0.len();
    fit_batched(
        |points: &[f64], out: &mut [f64]| {
            for (x, r) in points.chunks(n).zip(out.chunks_mut(m)) {
                residuals(x, r)?;
            }
            Ok(())
        },
        x0,
        m,
        options,
    )
}

/// [`fit`] with the residuals of several points at once: `evaluate(points, out)` gets `k` points
/// of `n` values each, one after the other, and fills `k` residual vectors of `m` values in the
/// same order. The points of a Jacobian come in one call, so they may be evaluated in parallel
/// (e.g. `out.par_chunks_mut(m).zip(points.par_chunks(n))`); the order of the result is fixed
/// by index, so the fit stays deterministic.
pub fn fit_batched<E>(
    mut evaluate: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    x0: &[f64],
    m: usize,
    options: &FitOptions,
) -> Result<FitResult, FitError<E>> {
    let n = x0.len();
    let maps = validate(x0, m, options)?;
    let u0: Vec<f64> = maps
        .iter()
        .zip(x0)
        .map(|(b, &x)| b.to_internal(x))
        .collect();
    let u_scale: Vec<f64> = u0
        .iter()
        .map(|u| if *u != 0.0 { u.abs() } else { 1.0 })
        .collect();
    let mut shared = Shared {
        evaluate: &mut evaluate,
        maps,
        n,
        m,
        evaluations: 0,
        limit: options.max_evaluations - n,
        stop: None,
        last: None,
        best: None,
        u_scale,
        relative_step: options.relative_step,
    };
    let problem = Problem {
        u: LmVector::from_column_slice(&u0),
        shared: RefCell::new(&mut shared),
    };
    let solver = LevenbergMarquardt::new()
        .with_ftol(options.tolerance)
        .with_xtol(options.tolerance)
        // Our own count ends the fit; the solver's (residual calls only) must never be first.
        .with_patience(options.max_evaluations.min(1 << 40) / (n + 1) + 1);
    let report = solver.minimize(problem).1;
    let termination = match report.termination {
        TerminationReason::Converged { .. } => Termination::Converged,
        TerminationReason::ResidualsZero => Termination::ResidualsZero,
        TerminationReason::Orthogonal => Termination::Orthogonal,
        TerminationReason::NoImprovementPossible(_) => Termination::RoundingLimit,
        TerminationReason::LostPatience => Termination::MaxEvaluations,
        TerminationReason::User(_) => match shared.stop.take() {
            Some(Stop::Budget) => Termination::MaxEvaluations,
            Some(Stop::Failed(e)) => return Err(e),
            None => return Err(FitError::Solver("residuals unavailable".into())),
        },
        other => return Err(FitError::Solver(format!("{other:?}"))),
    };
    let Some((norm, u, r)) = shared.best.take() else {
        return Err(FitError::Solver("no evaluation".into()));
    };
    let x: Vec<f64> = shared
        .maps
        .iter()
        .zip(&u)
        .map(|(b, &u)| b.to_external(u))
        .collect();
    if !norm.is_finite() || x.iter().any(|v| !v.is_finite()) {
        return Err(FitError::Solver(
            "the residual norm or the parameters overflow".into(),
        ));
    }
    let (std, condition_number) = shared.std_at(&x, &r, x0)?;
    Ok(FitResult {
        x,
        std,
        condition_number,
        residuals: r,
        residual_norm: norm,
        evaluations: shared.evaluations,
        termination,
    })
}

fn validate<E>(x0: &[f64], m: usize, o: &FitOptions) -> Result<Vec<Bound>, FitError<E>> {
    let n = x0.len();
    let invalid = |field, reason: String| Err(FitError::Invalid { field, reason });
    if n == 0 {
        return invalid("x0", "no parameters".into());
    }
    if m == 0 {
        return invalid("m", "no residuals".into());
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return invalid("x0", format!("x0[{i}] is not finite"));
    }
    if o.max_evaluations < 2 * n + 1 {
        return invalid(
            "max_evaluations",
            format!(
                "{} < 2 n + 1 = {} (the start, one Jacobian, the final Jacobian)",
                o.max_evaluations,
                2 * n + 1
            ),
        );
    }
    if !(o.relative_step > 0.0 && o.relative_step <= 0.1) {
        return invalid(
            "relative_step",
            format!("{} is not in (0, 0.1]", o.relative_step),
        );
    }
    if !(o.tolerance > 0.0 && o.tolerance.is_finite()) {
        return invalid(
            "tolerance",
            format!("{} is not finite and > 0", o.tolerance),
        );
    }
    for (field, b) in [("lower", &o.lower), ("upper", &o.upper)] {
        if !b.is_empty() && b.len() != n {
            return invalid(field, format!("{} bounds for {n} parameters", b.len()));
        }
        if b.iter().any(|v| v.is_nan()) {
            return invalid(field, "a bound is NaN".into());
        }
    }
    let mut maps = Vec::with_capacity(n);
    for (i, &x) in x0.iter().enumerate() {
        let lo = o.lower.get(i).copied().unwrap_or(f64::NEG_INFINITY);
        let hi = o.upper.get(i).copied().unwrap_or(f64::INFINITY);
        if lo == f64::INFINITY || hi == f64::NEG_INFINITY || lo >= hi {
            return invalid(
                "lower",
                format!("bounds of parameter {i}: need lower < upper (got {lo}, {hi})"),
            );
        }
        let inside = match (lo.is_finite(), hi.is_finite()) {
            (true, true) => x > lo && x < hi,
            _ => x >= lo && x <= hi,
        };
        if !inside {
            return invalid(
                "x0",
                format!(
                    "x0[{i}] = {x} is outside its bounds [{lo}, {hi}] (strictly inside for two bounds)"
                ),
            );
        }
        maps.push(match (lo.is_finite(), hi.is_finite()) {
            (true, true) => Bound::Both(lo, hi),
            (true, false) => Bound::Lower(lo),
            (false, true) => Bound::Upper(hi),
            (false, false) => Bound::Free,
        });
    }
    Ok(maps)
}

/// The reparametrization of one parameter: internal `u` (unbounded) to external `x`.
#[derive(Debug, Clone, Copy)]
enum Bound {
    Free,
    Lower(f64),
    Upper(f64),
    Both(f64, f64),
}

impl Bound {
    fn to_external(self, u: f64) -> f64 {
        match self {
            Bound::Free => u,
            Bound::Lower(lo) => lo - 1.0 + (u * u + 1.0).sqrt(),
            Bound::Upper(hi) => hi + 1.0 - (u * u + 1.0).sqrt(),
            // Clamped: rounding must not leave the interval.
            Bound::Both(lo, hi) => (lo + (hi - lo) * (1.0 + u.sin()) / 2.0).clamp(lo, hi),
        }
    }

    fn to_internal(self, x: f64) -> f64 {
        match self {
            Bound::Free => x,
            Bound::Lower(lo) => ((x - lo + 1.0).powi(2) - 1.0).max(0.0).sqrt(),
            Bound::Upper(hi) => ((hi - x + 1.0).powi(2) - 1.0).max(0.0).sqrt(),
            Bound::Both(lo, hi) => (2.0 * (x - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0).asin(),
        }
    }

    fn at_bound(self, x: f64) -> bool {
        match self {
            Bound::Free => false,
            Bound::Lower(lo) => x <= lo,
            Bound::Upper(hi) => x >= hi,
            Bound::Both(lo, hi) => x <= lo || x >= hi,
        }
    }

    fn upper(self) -> f64 {
        match self {
            Bound::Upper(hi) | Bound::Both(_, hi) => hi,
            _ => f64::INFINITY,
        }
    }
}

enum Stop<E> {
    Budget,
    Failed(FitError<E>),
}

type Evaluate<'f, E> = dyn FnMut(&[f64], &mut [f64]) -> Result<(), E> + 'f;

/// The counted evaluations shared by the residual and Jacobian calls of the solver.
struct Shared<'f, E> {
    evaluate: &'f mut Evaluate<'f, E>,
    maps: Vec<Bound>,
    n: usize,
    m: usize,
    evaluations: usize,
    /// Budget of the solver (the final Jacobian's `n` kept aside).
    limit: usize,
    stop: Option<Stop<E>>,
    /// Internal point and residuals of the last single evaluation.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Smallest residual norm so far: (norm, internal point, residuals).
    best: Option<(f64, Vec<f64>, Vec<f64>)>,
    u_scale: Vec<f64>,
    relative_step: f64,
}

impl<E> Shared<'_, E> {
    /// Residuals at `k` external points (`k n` values), counted and checked.
    fn evaluate_external(&mut self, xs: &[f64], limit: usize) -> Option<Vec<f64>> {
        let k = xs.len() / self.n;
        if self.evaluations + k > limit {
            self.stop = Some(Stop::Budget);
            return None;
        }
        let mut out = vec![0.0; k * self.m];
        let first = self.evaluations + 1;
        self.evaluations += k;
        if let Err(e) = (self.evaluate)(xs, &mut out) {
            self.stop = Some(Stop::Failed(FitError::Residual(e)));
            return None;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let p = i / self.m;
            self.stop = Some(Stop::Failed(FitError::NonFinite {
                evaluation: first + p,
                index: i % self.m,
                x: xs[p * self.n..(p + 1) * self.n].to_vec(),
            }));
            return None;
        }
        Some(out)
    }

    /// Residuals at `k` internal points, recorded for the best point.
    fn evaluate_internal(&mut self, us: &[f64]) -> Option<Vec<f64>> {
        let xs: Vec<f64> = us
            .chunks(self.n)
            .flat_map(|u| u.iter().zip(&self.maps).map(|(&u, b)| b.to_external(u)))
            .collect();
        let out = self.evaluate_external(&xs, self.limit)?;
        for (u, r) in us.chunks(self.n).zip(out.chunks(self.m)) {
            let norm = norm(r);
            if self.best.as_ref().is_none_or(|(b, _, _)| norm < *b) {
                self.best = Some((norm, u.to_vec(), r.to_vec()));
            }
        }
        Some(out)
    }

    fn residuals(&mut self, u: &[f64]) -> Option<Vec<f64>> {
        let r = self.evaluate_internal(u)?;
        self.last = Some((u.to_vec(), r.clone()));
        Some(r)
    }

    /// Forward-difference Jacobian in internal coordinates (column-major, `m x n`).
    fn jacobian(&mut self, u: &[f64]) -> Option<Vec<f64>> {
        let r0 = match &self.last {
            Some((lu, lr)) if lu.as_slice() == u => lr.clone(),
            _ => self.residuals(u)?,
        };
        let (n, m) = (self.n, self.m);
        let mut points = Vec::with_capacity(n * n);
        let mut steps = Vec::with_capacity(n);
        for j in 0..n {
            let h = self.relative_step * u[j].abs().max(self.u_scale[j]);
            let mut p = u.to_vec();
            p[j] += h;
            // The step actually taken (rounding of u + h).
            steps.push(p[j] - u[j]);
            points.extend_from_slice(&p);
        }
        let out = self.evaluate_internal(&points)?;
        let mut jac = vec![0.0; m * n];
        for j in 0..n {
            for i in 0..m {
                jac[j * m + i] = (out[j * m + i] - r0[i]) / steps[j];
            }
        }
        Some(jac)
    }

    /// Standard deviations and the Jacobian's condition number at the external point `x` with
    /// residuals `r` (uses the `n` evaluations kept aside).
    fn std_at(&mut self, x: &[f64], r: &[f64], x0: &[f64]) -> Result<StdAndCondition, FitError<E>> {
        let (n, m) = (self.n, self.m);
        if m <= n {
            return Ok((vec![None; n], None));
        }
        let mut points = Vec::with_capacity(n * n);
        let mut steps = Vec::with_capacity(n);
        for j in 0..n {
            let scale = if x0[j] != 0.0 { x0[j].abs() } else { 1.0 };
            let mut h = self.relative_step * x[j].abs().max(scale);
            if x[j] + h > self.maps[j].upper() {
                h = -h;
            }
            let mut p = x.to_vec();
            p[j] += h;
            steps.push(p[j] - x[j]);
            points.extend_from_slice(&p);
        }
        let limit = self.evaluations + n;
        let Some(out) = self.evaluate_external(&points, limit) else {
            return match self.stop.take() {
                Some(Stop::Failed(e)) => Err(e),
                _ => Err(FitError::Solver("no budget for the final Jacobian".into())),
            };
        };
        let jac = DMatrix::from_fn(m, n, |i, j| (out[j * m + i] - r[i]) / steps[j]);
        let sigma = norm(r) / ((m - n) as f64).sqrt();
        let mut std = covariance_std(&jac, sigma);
        for (s, (b, &xj)) in std.iter_mut().zip(self.maps.iter().zip(x)) {
            if b.at_bound(xj) {
                *s = None;
            }
        }
        Ok((std, scaled_condition(&jac)))
    }
}

/// Standard deviations (per parameter) and the Jacobian's condition number at the optimum.
type StdAndCondition = (Vec<Option<f64>>, Option<f64>);

/// Condition number of `J` with unit-norm columns (the parameters' scales taken out): the ratio
/// of its largest to its smallest singular value; `None` for a rank-deficient or non-finite `J`.
pub(crate) fn scaled_condition(jac: &DMatrix<f64>) -> Option<f64> {
    let mut scaled = jac.clone();
    for j in 0..scaled.ncols() {
        let nj = scaled.column(j).norm();
        if !(nj.is_finite() && nj > 0.0) {
            return None;
        }
        scaled.column_mut(j).scale_mut(1.0 / nj);
    }
    let s = scaled.singular_values();
    let (lo, hi) = s.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    let c = hi / lo;
    (lo > 0.0 && c.is_finite()).then_some(c)
}

/// `sigma sqrt(diag((J^T J)^+))` by the SVD of `J` with unit-norm columns; parameters with a
/// component along a numerically zero singular direction get `None`.
pub(crate) fn covariance_std(jac: &DMatrix<f64>, sigma: f64) -> Vec<Option<f64>> {
    let n = jac.ncols();
    let norms: Vec<f64> = (0..n).map(|j| jac.column(j).norm()).collect();
    if !sigma.is_finite() || norms.iter().any(|v| !v.is_finite()) {
        return vec![None; n];
    }
    let mut scaled = jac.clone();
    for (j, &nj) in norms.iter().enumerate() {
        if nj > 0.0 {
            scaled.column_mut(j).scale_mut(1.0 / nj);
        }
    }
    let svd = scaled.svd(false, true);
    let (Some(vt), s) = (svd.v_t, svd.singular_values) else {
        return vec![None; n];
    };
    let smax = s.iter().fold(0.0f64, |a, b| a.max(*b));
    let mut undetermined = vec![false; n];
    for (j, &nj) in norms.iter().enumerate() {
        if nj == 0.0 {
            undetermined[j] = true;
        }
    }
    let mut var = vec![0.0; n];
    for (k, &sk) in s.iter().enumerate() {
        if sk.is_nan() || sk <= SINGULAR_TOLERANCE * smax {
            for j in 0..n {
                // A parameter with a visible share of a null direction is not determined.
                if vt[(k, j)].abs() > 1e-6 {
                    undetermined[j] = true;
                }
            }
            continue;
        }
        for (j, v) in var.iter_mut().enumerate() {
            *v += (vt[(k, j)] / sk).powi(2);
        }
    }
    (0..n)
        .map(|j| {
            let sd = sigma * var[j].sqrt() / norms[j];
            (!undetermined[j] && sd.is_finite()).then_some(sd)
        })
        .collect()
}

fn norm(r: &[f64]) -> f64 {
    let amax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    amax * r.iter().map(|v| (v / amax).powi(2)).sum::<f64>().sqrt()
}

struct Problem<'s, 'f, E> {
    u: LmVector,
    shared: RefCell<&'s mut Shared<'f, E>>,
}

impl<E> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, '_, E> {
    type ResidualStorage = Owned<f64, Dyn, U1>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn, U1>;

    fn set_params(&mut self, u: &LmVector) {
        self.u.copy_from(u);
    }

    fn params(&self) -> LmVector {
        self.u.clone()
    }

    fn residuals(&self) -> Option<LmVector> {
        let mut s = self.shared.borrow_mut();
        let r = s.residuals(self.u.as_slice())?;
        Some(LmVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<LmMatrix> {
        let mut s = self.shared.borrow_mut();
        let (m, n) = (s.m, s.n);
        let jac = s.jacobian(self.u.as_slice())?;
        Some(LmMatrix::from_vec(m, n, jac))
    }
}
