//! Linear least squares `W theta ~= Y` by Householder QR (never the normal equations, which square
//! the condition number), with the statistics identification reports.

use nalgebra::{DMatrix, DVector};

use crate::error::{IdentError, check_finite};

/// A column is rank deficient when its distance from the span of the columns before it is below
/// this, columns scaled to unit norm (about half the f64 precision: beyond it the estimate is
/// rounding noise).
pub const RANK_TOLERANCE: f64 = 1.5e-8;

/// The solution of `W theta ~= Y` and its statistics; every number finite.
#[derive(Debug, Clone, PartialEq)]
pub struct LsqSolution {
    /// Estimate `theta` (c values), in the units of `Y` per unit of each column.
    pub theta: Vec<f64>,
    /// Residual `e = Y - W theta` (r values).
    pub residual: Vec<f64>,
    /// `sigma^2 = ||e||^2 / (r - c)`, the residual variance (units of `Y` squared).
    pub sigma2: f64,
    /// `sigma^2 (W^T W)^-1` (c x c), computed as `sigma^2 R^-1 R^-T` from the QR factor.
    pub covariance: DMatrix<f64>,
    /// Standard deviation of each estimate, `sqrt` of the covariance diagonal.
    pub std: Vec<f64>,
    /// `100 std / |theta|` (%); `None` where `theta` is exactly 0 (no relative figure exists).
    pub rel_std_percent: Vec<Option<f64>>,
    /// `100 ||e|| / ||Y||` (%); 0 when `Y` is zero (then `theta = 0` and `e = 0` exactly).
    pub relative_error_percent: f64,
    /// Condition number of the unscaled `W`: largest over smallest singular value.
    pub condition_number: f64,
    /// Condition number of `W` with every column scaled to unit norm (what the rank test sees;
    /// large only when columns are nearly dependent, whatever their units).
    pub scaled_condition_number: f64,
}

/// [`solve_named`] with columns named `column <j>` in errors.
pub fn solve(w: &DMatrix<f64>, y: &[f64]) -> Result<LsqSolution, IdentError> {
    solve_named(w, y, &[])
}

/// Solves `W theta ~= Y` in the least-squares sense by QR of `W` with its columns scaled to unit
/// norm (and `Y` scaled by its largest sample, so no square overflows); `names` (one per column,
/// or empty) name a rank-deficient column in the error.
///
/// Errors: `Y` not one value per row, no more rows than columns ([`IdentError::TooFewRows`]),
/// a non-finite entry, a zero column or one numerically a combination of the columns before it
/// ([`IdentError::RankDeficient`]), a result that overflows.
pub fn solve_named(w: &DMatrix<f64>, y: &[f64], names: &[&str]) -> Result<LsqSolution, IdentError> {
    let (r, c) = w.shape();
    if y.len() != r {
        return Err(IdentError::LengthMismatch {
            a: "W rows",
            len_a: r,
            b: "Y",
            len_b: y.len(),
        });
    }
    if c == 0 || r <= c {
        return Err(IdentError::TooFewRows {
            rows: r,
            columns: c,
        });
    }
    check_finite("W", w.as_slice())?;
    check_finite("Y", y)?;
    let name = |j: usize| {
        names
            .get(j)
            .map_or_else(|| format!("column {j}"), |n| (*n).to_string())
    };
    // Column norms without overflow: scale by the largest entry first.
    let mut norms = Vec::with_capacity(c);
    for j in 0..c {
        let col = w.column(j);
        let amax = col.amax();
        if amax == 0.0 {
            return Err(IdentError::RankDeficient {
                column: j,
                name: name(j),
                reason: "the column is zero".into(),
            });
        }
        norms.push(amax * col.iter().map(|v| (v / amax).powi(2)).sum::<f64>().sqrt());
    }
    let ws = DMatrix::from_fn(r, c, |i, j| w[(i, j)] / norms[j]);
    let ymax = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let ys_scale = if ymax > 0.0 { ymax } else { 1.0 };
    let ys = DVector::from_iterator(r, y.iter().map(|v| v / ys_scale));

    let qr = ws.clone().qr();
    let rm = qr.r();
    for j in 0..c {
        if rm[(j, j)].is_nan() || rm[(j, j)].abs() <= RANK_TOLERANCE {
            return Err(IdentError::RankDeficient {
                column: j,
                name: name(j),
                reason: format!(
                    "(numerically) a combination of the columns before it: its distance from \
                     their span is {:.1e} of its norm",
                    rm[(j, j)].abs()
                ),
            });
        }
    }
    let mut qty = ys.clone();
    qr.q_tr_mul(&mut qty);
    let rhs = qty.rows(0, c).into_owned();
    let theta_s = rm
        .solve_upper_triangular(&rhs)
        .ok_or(IdentError::NonFiniteResult { what: "estimate" })?;
    let es = &ys - &ws * &theta_s;
    let es_norm = es.norm();
    let ys_norm = ys.norm();
    let dof = (r - c) as f64;
    let sigma_s = es_norm / dof.sqrt();
    let rinv = rm
        .clone()
        .try_inverse()
        .ok_or(IdentError::NonFiniteResult { what: "R^-1" })?;
    let cov_s = &rinv * rinv.transpose();

    // Back to the caller's units: theta_j = theta_s_j ymax / norm_j.
    let theta: Vec<f64> = (0..c).map(|j| theta_s[j] * ys_scale / norms[j]).collect();
    let residual: Vec<f64> = es.iter().map(|e| e * ys_scale).collect();
    let sigma = sigma_s * ys_scale;
    let covariance = DMatrix::from_fn(c, c, |i, j| {
        (sigma / norms[i]) * cov_s[(i, j)] * (sigma / norms[j])
    });
    let std: Vec<f64> = (0..c)
        .map(|j| sigma / norms[j] * cov_s[(j, j)].sqrt())
        .collect();
    let rel_std_percent = theta
        .iter()
        .zip(&std)
        .map(|(t, s)| {
            let rel = 100.0 * s / t.abs();
            (*t != 0.0 && rel.is_finite()).then_some(rel)
        })
        .collect();
    let relative_error_percent = if ys_norm > 0.0 {
        100.0 * es_norm / ys_norm
    } else {
        0.0
    };
    let scaled_condition_number = condition(&rm);
    let unscaled = DMatrix::from_fn(c, c, |i, j| rm[(i, j)] * norms[j]);
    let condition_number = condition(&unscaled);

    let out = LsqSolution {
        theta,
        residual,
        sigma2: sigma * sigma,
        covariance,
        std,
        rel_std_percent,
        relative_error_percent,
        condition_number,
        scaled_condition_number,
    };
    out.check_finite()?;
    Ok(out)
}

/// Largest over smallest singular value (`W = Q R`: the singular values of `W` are those of `R`).
fn condition(r: &DMatrix<f64>) -> f64 {
    let sv = r.clone().singular_values();
    let (lo, hi) = sv.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
        (lo.min(*s), hi.max(*s))
    });
    hi / lo
}

impl LsqSolution {
    fn check_finite(&self) -> Result<(), IdentError> {
        let fields: [(&'static str, &[f64]); 5] = [
            ("estimate", &self.theta),
            ("residual", &self.residual),
            ("covariance", self.covariance.as_slice()),
            ("standard deviation", &self.std),
            (
                "residual variance and condition numbers",
                &[
                    self.sigma2,
                    self.relative_error_percent,
                    self.condition_number,
                    self.scaled_condition_number,
                ],
            ),
        ];
        for (what, values) in fields {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(IdentError::NonFiniteResult { what });
            }
        }
        Ok(())
    }
}
