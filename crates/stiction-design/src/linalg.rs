//! Eigenvalues by balanced real Schur, polynomial roots, discrete Lyapunov equation.

use nalgebra::{Complex, DMatrix, DVector};

use crate::error::DesignError;

/// Eigenvalues of a real square matrix: Parlett-Reinsch balancing, then the real Schur form
/// (`Schur::try_new`) and its 1x1 / 2x2 diagonal blocks (`complex_eigenvalues`), so complex pairs are
/// returned, never dropped. Sorted by decreasing magnitude (ties: by imaginary part, descending).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, DesignError> {
    if m.nrows() != m.ncols() {
        return Err(DesignError::Numerical("eigenvalues of a non-square matrix"));
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(DesignError::Numerical("non-finite matrix entry"));
    }
    let mut b = m.clone();
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut b);
    let schur = nalgebra::linalg::Schur::try_new(b, 1e-15, 100_000)
        .ok_or(DesignError::Numerical("Schur iteration did not converge"))?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
    Ok(ev)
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
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        m[(0, j)] = -c[n - 1 - j] / lead;
    }
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    eigenvalues(&m)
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
pub fn discrete_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let at = a.transpose();
    let k = at.kronecker(&at);
    let lhs = DMatrix::<f64>::identity(n * n, n * n) - k;
    let rhs = DVector::from_column_slice(q.as_slice());
    let x = lhs.lu().solve(&rhs).ok_or(DesignError::Numerical(
        "singular Lyapunov equation (pole on the unit circle)",
    ))?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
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
