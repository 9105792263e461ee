//! Eigenvalues by balanced real Schur, polynomial roots, discrete Lyapunov equation, matrix
//! exponential.
//!
//! Every routine answers in bounded time: a matrix whose entries or squared norms are not finite
//! is refused before any iteration ([`DesignError::Overflow`], naming the matrix), and every
//! iteration has a cap that ends in [`DesignError::IterationLimit`].

use nalgebra::allocator::Allocator;
use nalgebra::{Complex, DMatrix, DVector, DefaultAllocator, Dim, DimMin, DimMinimum, OMatrix};

use crate::error::DesignError;

/// Cap on the sweeps of the balancing (it converges in a handful for the loops of this crate).
pub const MAX_BALANCING_SWEEPS: usize = 1_000;
/// Cap on the total QR iterations of the real Schur form (a few per eigenvalue are typical).
pub const MAX_SCHUR_ITERATIONS: usize = 100_000;

/// Largest absolute entry (NaN if an entry is NaN).
fn largest_entry<R: Dim, C: Dim>(m: &OMatrix<f64, R, C>) -> f64
where
    DefaultAllocator: Allocator<R, C>,
{
    m.iter().fold(0.0, |acc: f64, x| {
        if x.is_nan() || acc.is_nan() {
            f64::NAN
        } else {
            acc.max(x.abs())
        }
    })
}

/// `Ok` when every entry is finite and the squared Frobenius norm (a bound of every row's and
/// column's squared norm) is finite; else [`DesignError::Overflow`] naming `what`.
pub fn require_finite_norms(what: &'static str, m: &DMatrix<f64>) -> Result<(), DesignError> {
    let largest = largest_entry(m);
    if !largest.is_finite() || !m.norm_squared().is_finite() {
        return Err(DesignError::Overflow { what, largest });
    }
    Ok(())
}

/// Parlett-Reinsch balancing in place (the algorithm of nalgebra's `balance_parlett_reinsch`, with
/// the 2-norm and radix 2, so the scaling is exact), with capped sweeps and a refusal instead of an
/// endless loop when a squared norm overflows. Power-of-two scalings keep the eigenvalues exact.
/// Returns the scaling `s`: the balanced matrix is `D^-1 M D`, `D = diag(s)`.
fn balance(what: &'static str, m: &mut DMatrix<f64>) -> Result<Vec<f64>, DesignError> {
    const RADIX: f64 = 2.0;
    let n = m.nrows();
    let mut scaling = vec![1.0; n];
    for _ in 0..MAX_BALANCING_SWEEPS {
        let mut converged = true;
        for (i, scale) in scaling.iter_mut().enumerate() {
            let c2 = m.column(i).norm_squared();
            let r2 = m.row(i).norm_squared();
            let s = c2 + r2;
            if !s.is_finite() {
                return Err(DesignError::Overflow {
                    what,
                    largest: largest_entry(m),
                });
            }
            let (mut c, mut r) = (c2.sqrt(), r2.sqrt());
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0;
            // Both loops end: c and r are finite and non-zero, each pass moves c/r by 4 (at most
            // about 1100 passes across the whole exponent range).
            while c < r / RADIX {
                c *= RADIX;
                r /= RADIX;
                f *= RADIX;
            }
            while c >= r * RADIX {
                c /= RADIX;
                r *= RADIX;
                f /= RADIX;
            }
            if c * c + r * r < 0.95 * s {
                converged = false;
                m.column_mut(i).scale_mut(f);
                m.row_mut(i).unscale_mut(f);
                *scale *= f;
            }
        }
        if converged {
            return Ok(scaling);
        }
    }
    Err(DesignError::IterationLimit {
        routine: "matrix balancing",
        iterations: MAX_BALANCING_SWEEPS,
    })
}

/// Eigenvalues of a real square matrix: Parlett-Reinsch balancing, then the real Schur form
/// (`Schur::try_new`) and its 1x1 / 2x2 diagonal blocks (`complex_eigenvalues`), so complex pairs are
/// returned, never dropped. Sorted by decreasing magnitude (ties: by imaginary part, descending).
///
/// Refused: entries or squared norms not finite ([`DesignError::Overflow`]); no convergence within
/// the caps ([`DesignError::IterationLimit`]).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, DesignError> {
    eigenvalues_of("the matrix", m)
}

/// [`eigenvalues`], naming the matrix (`what`) in the errors.
pub fn eigenvalues_of(
    what: &'static str,
    m: &DMatrix<f64>,
) -> Result<Vec<Complex<f64>>, DesignError> {
    eigenvalues_of_balanced(balanced(what, m)?)
}

/// `m` checked ([`require_finite_norms`]) and balanced: the matrix whose real Schur form
/// [`eigenvalues_of`] takes.
pub fn balanced(what: &'static str, m: &DMatrix<f64>) -> Result<DMatrix<f64>, DesignError> {
    balanced_with_scaling(what, m).map(|(b, _)| b)
}

/// [`balanced`] and its scaling `s`: the balanced matrix is `D^-1 m D`, `D = diag(s)` (powers of
/// two, so the similarity is exact).
pub fn balanced_with_scaling(
    what: &'static str,
    m: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, Vec<f64>), DesignError> {
    if m.nrows() != m.ncols() {
        return Err(DesignError::Numerical("eigenvalues of a non-square matrix"));
    }
    require_finite_norms(what, m)?;
    let mut b = m.clone();
    let s = balance(what, &mut b)?;
    Ok((b, s))
}

/// [`eigenvalues_of`] from the [`balanced`] matrix `b` (the same values, bit for bit).
pub fn eigenvalues_of_balanced(b: DMatrix<f64>) -> Result<Vec<Complex<f64>>, DesignError> {
    if b.nrows() != b.ncols() {
        return Err(DesignError::Numerical("eigenvalues of a non-square matrix"));
    }
    if b.nrows() == 0 {
        return Ok(Vec::new());
    }
    let schur = nalgebra::linalg::Schur::try_new(b, 1e-15, MAX_SCHUR_ITERATIONS).ok_or(
        DesignError::IterationLimit {
            routine: "real Schur (QR) iteration",
            iterations: MAX_SCHUR_ITERATIONS,
        },
    )?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    sort_poles(&mut ev);
    Ok(ev)
}

/// The order of [`eigenvalues`]: decreasing magnitude, ties by imaginary part, descending.
pub fn sort_poles(p: &mut [Complex<f64>]) {
    p.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
}

/// Squarings of [`certainly_unstable`]: powers up to `A^(2^MAX_CERTIFICATE_SQUARINGS)`.
pub const MAX_CERTIFICATE_SQUARINGS: usize = 10;

/// Whether the spectral radius of `b` is proven above 1, from the traces of its powers
/// `P = b^k`, `k = 2, 4, 8, ...`: `|tr b^k| <= n rho^k`, so `|tr P| > n` means `rho > 1`. The
/// powers are computed by squaring, with a bound `E` of the rounding error of each (Frobenius
/// norm, `|fl(P P) - P P| <= g |P| |P|`, `g = n u/(1 - n u)`, and `E' = 2 |P| E + 3 E^2 + g |P|^2`
/// for the computed `P`);
/// the proof counts only where `|tr P| - sqrt(n) E - g sum |P_ii| > n`. `false` is no statement:
/// the search stops when `|P| + E < 1` (then `rho < 1`), when `|P|` grows too large to square,
/// or after [`MAX_CERTIFICATE_SQUARINGS`].
///
/// `b` should be balanced ([`balanced`]): the bound grows with the norms of the powers, which the
/// balancing keeps close to `rho^k`. A few matrix products cost a fraction of a real Schur form, and
/// most candidates a default search refuses are unstable.
pub fn certainly_unstable(b: &DMatrix<f64>) -> bool {
    let n = b.nrows();
    if n == 0 || n != b.ncols() {
        return false;
    }
    let nf = n as f64;
    let u = f64::EPSILON / 2.0;
    let g = nf * u / (1.0 - nf * u);
    let mut p = b.clone();
    let mut q = DMatrix::<f64>::zeros(n, n);
    let mut err = 0.0f64;
    for _ in 0..MAX_CERTIFICATE_SQUARINGS {
        let norm = p.norm();
        if !(norm.is_finite() && err.is_finite()) || norm > 1e100 {
            return false;
        }
        if norm + err < 1.0 {
            return false;
        }
        p.mul_to(&p, &mut q);
        // |P^2 - fl(P P)| <= 2 |P| E + E^2 + g |P|^2 with the exact power's |P| <= norm + E.
        err = 2.0 * norm * err + 3.0 * err * err + g * norm * norm;
        std::mem::swap(&mut p, &mut q);
        let (trace, abs_trace) = (0..n).fold((0.0, 0.0), |(t, a), i| {
            let d = p[(i, i)];
            (t + d, a + d.abs())
        });
        let lower = trace.abs() - nf.sqrt() * err - g * abs_trace;
        if lower > nf {
            return true;
        }
    }
    false
}

/// Roots of `sum_i c[i] s^i` (ascending coefficients, leading one non-zero) as the eigenvalues of
/// the companion matrix.
pub fn roots(c: &[f64]) -> Result<Vec<Complex<f64>>, DesignError> {
    if c.len() < 2 {
        return Err(DesignError::Numerical(
            "polynomial of degree < 1 has no roots",
        ));
    }
    let n = c.len() - 1;
    let lead = c[n];
    if lead == 0.0 || !lead.is_finite() {
        return Err(DesignError::Numerical(
            "polynomial with zero leading coefficient",
        ));
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Err(DesignError::Overflow {
            what: "a polynomial coefficient",
            largest: c.iter().fold(0.0, |a, x| a.max(x.abs())),
        });
    }
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        m[(0, j)] = -c[n - 1 - j] / lead;
    }
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    eigenvalues_of("the companion matrix of the polynomial", &m)
}

/// Coefficients (ascending) of the monic real polynomial with the given roots (complex roots must
/// come in conjugate pairs; the imaginary residue is dropped).
pub fn poly_from_roots(r: &[Complex<f64>]) -> Vec<f64> {
    let mut p = vec![Complex::new(1.0, 0.0)];
    for root in r {
        // p(s) * (s - root)
        let mut q = vec![Complex::new(0.0, 0.0); p.len() + 1];
        for (i, c) in p.iter().enumerate() {
            q[i + 1] += c;
            q[i] -= c * root;
        }
        p = q;
    }
    p.iter().map(|c| c.re).collect()
}

/// Solution `X` of the discrete Lyapunov equation `X = A^T X A + Q` (the observability Gramian for
/// `Q = C^T C`), by the Kronecker form `(I - A^T (x) A^T) vec X = vec Q` and an LU solve. Requires all
/// eigenvalues of `A` inside the unit circle.
///
/// Refused: `A` or `Q` with entries or squared norms that are not finite (the Kronecker form
/// multiplies entries of `A` pairwise), or a solution that is not finite.
pub fn discrete_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, DesignError> {
    require_finite_norms("the loop matrix A of the Lyapunov equation", a)?;
    require_finite_norms("the weight Q of the Lyapunov equation", q)?;
    let n = a.nrows();
    let at = a.transpose();
    let k = at.kronecker(&at);
    let lhs = DMatrix::<f64>::identity(n * n, n * n) - k;
    let rhs = DVector::from_column_slice(q.as_slice());
    let x = lhs.lu().solve(&rhs).ok_or(DesignError::Numerical(
        "singular Lyapunov equation (pole on the unit circle)",
    ))?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    if x.iter().any(|v| !v.is_finite()) {
        return Err(DesignError::Overflow {
            what: "the solution of the Lyapunov equation (observability Gramian)",
            largest: largest_entry(&x),
        });
    }
    // Symmetrize the round-off.
    Ok((&x + x.transpose()) * 0.5)
}

/// Continuous-equivalent damping ratio of a discrete pole `z` with sampling time `t`:
/// `s = ln(z)/T` (principal branch), `zeta = -Re s / |s|`. A pole at `z = 0` is infinitely fast and
/// reported as damping 1.
pub fn discrete_damping(z: Complex<f64>, t: f64) -> f64 {
    if z.norm() == 0.0 {
        return 1.0;
    }
    let s = z.ln() / t;
    if s.norm() == 0.0 {
        return 0.0;
    }
    -s.re / s.norm()
}

/// Above this 1-norm the matrix is scaled down by a power of two before nalgebra's exponential
/// (whose estimate of `|A|^27` must stay finite) and the result squared back; below it nalgebra's
/// scaling and squaring is used as is.
const EXPM_DIRECT_NORM: f64 = (1u64 << 30) as f64;

/// Matrix exponential `e^M` in bounded time: nalgebra's Pade scaling and squaring for a moderate
/// norm; for a larger one, first a scaling by `2^-k` to a 1-norm <= 1 and `k` squarings after
/// (`k` <= about 1100 for any finite matrix: nalgebra's own count of squarings is unbounded for
/// non-finite norm estimates). A matrix with a non-finite entry gives all NaN (callers check the
/// result), and so may an overflowing result.
pub fn expm<D>(m: &OMatrix<f64, D, D>) -> OMatrix<f64, D, D>
where
    D: DimMin<D, Output = D>,
    DefaultAllocator: Allocator<D, D> + Allocator<DimMinimum<D, D>> + Allocator<D>,
{
    if m.iter().any(|x| !x.is_finite()) {
        return m.map(|_| f64::NAN);
    }
    if norm1(m) <= EXPM_DIRECT_NORM {
        return m.exp();
    }
    // Scale by the largest entry first (a column sum may overflow), then to a 1-norm <= 1.
    let k1 = largest_entry(m).log2().ceil() as i32;
    let m1 = scaled(m.clone(), k1);
    let k2 = norm1(&m1).log2().ceil().max(0.0) as i32;
    let mut x = scaled(m1, k2).exp();
    for _ in 0..(k1 + k2).max(0) {
        x = &x * &x;
    }
    x
}

/// The 1-norm (largest column sum of absolute values).
fn norm1<D: Dim>(m: &OMatrix<f64, D, D>) -> f64
where
    DefaultAllocator: Allocator<D, D>,
{
    m.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `m 2^-k` for `0 <= k <= 1100`, in two exact power-of-two steps (no factor is subnormal).
fn scaled<D: Dim>(m: OMatrix<f64, D, D>, k: i32) -> OMatrix<f64, D, D>
where
    DefaultAllocator: Allocator<D, D>,
{
    let half = k / 2;
    m * 2f64.powi(-half) * 2f64.powi(half - k)
}
