//! Single steps of the two embedded Runge-Kutta methods used between samples.
//!
//! * [`dopri5`]: Dormand-Prince 5(4), explicit, FSAL, for the non-stiff slip dynamics.
//! * [`rosenbrock4`]: Shampine's 4(3) Rosenbrock method (A-stable, linearly implicit) for the stiff
//!   LuGre dynamics; one 4x4 LU factorisation per step.

#![allow(clippy::needless_range_loop)] // index loops read clearer for the small fixed arrays

/// Result of one embedded step: the new state, the derivative there (FSAL for DOPRI), and the
/// vector of local error estimates.
pub(crate) struct StepOut<const N: usize> {
    pub y: [f64; N],
    pub f: [f64; N],
    pub err: [f64; N],
}

// Dormand-Prince 5(4) tableau (Hairer, Norsett, Wanner, vol. I, table 5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

#[inline(always)]
fn lin<const N: usize>(y: &[f64; N], h: f64, terms: &[(f64, &[f64; N])]) -> [f64; N] {
    let mut out = *y;
    for (c, k) in terms {
        let hc = h * c;
        for i in 0..N {
            out[i] += hc * k[i];
        }
    }
    out
}

/// One Dormand-Prince 5(4) step of size `h` from `(t, y)` with `f0 = f(t, y)`.
#[inline]
pub(crate) fn dopri5<const N: usize>(
    f: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    h: f64,
) -> StepOut<N> {
    let k1 = f0;
    let k2 = f(t + C2 * h, &lin(y, h, &[(A21, k1)]));
    let k3 = f(t + C3 * h, &lin(y, h, &[(A31, k1), (A32, &k2)]));
    let k4 = f(t + C4 * h, &lin(y, h, &[(A41, k1), (A42, &k2), (A43, &k3)]));
    let k5 = f(
        t + C5 * h,
        &lin(y, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
    );
    let k6 = f(
        t + h,
        &lin(
            y,
            h,
            &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
        ),
    );
    let y1 = lin(
        y,
        h,
        &[(B1, k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
    );
    let k7 = f(t + h, &y1);
    let mut err = [0.0; N];
    for i in 0..N {
        err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
    }
    StepOut { y: y1, f: k7, err }
}

// Shampine's 4(3) Rosenbrock parameters (as used by Numerical Recipes' `stiff`).
mod ros {
    pub const GAM: f64 = 1.0 / 2.0;
    pub const A21: f64 = 2.0;
    pub const A31: f64 = 48.0 / 25.0;
    pub const A32: f64 = 6.0 / 25.0;
    pub const C21: f64 = -8.0;
    pub const C31: f64 = 372.0 / 25.0;
    pub const C32: f64 = 12.0 / 5.0;
    pub const C41: f64 = -112.0 / 125.0;
    pub const C42: f64 = -54.0 / 125.0;
    pub const C43: f64 = -2.0 / 5.0;
    pub const B1: f64 = 19.0 / 9.0;
    pub const B2: f64 = 1.0 / 2.0;
    pub const B3: f64 = 25.0 / 108.0;
    pub const B4: f64 = 125.0 / 108.0;
    pub const E1: f64 = 17.0 / 54.0;
    pub const E2: f64 = 7.0 / 36.0;
    pub const E4: f64 = 125.0 / 108.0;
    pub const C1X: f64 = 1.0 / 2.0;
    pub const C2X: f64 = -3.0 / 2.0;
    pub const C3X: f64 = 121.0 / 50.0;
    pub const C4X: f64 = 29.0 / 250.0;
    pub const A2X: f64 = 1.0;
    pub const A3X: f64 = 3.0 / 5.0;
}

/// LU factorisation with partial pivoting of a small dense matrix, in place.
/// Returns `None` if singular.
#[inline]
fn lu<const N: usize>(a: &mut [[f64; N]; N], piv: &mut [usize; N]) -> Option<()> {
    for k in 0..N {
        let mut p = k;
        for i in k + 1..N {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        if a[p][k] == 0.0 || !a[p][k].is_finite() {
            return None;
        }
        a.swap(k, p);
        piv[k] = p;
        let inv = 1.0 / a[k][k];
        for i in k + 1..N {
            let l = a[i][k] * inv;
            a[i][k] = l;
            for j in k + 1..N {
                a[i][j] -= l * a[k][j];
            }
        }
    }
    Some(())
}

#[inline]
fn solve<const N: usize>(a: &[[f64; N]; N], piv: &[usize; N], b: &mut [f64; N]) {
    for k in 0..N {
        b.swap(k, piv[k]);
        for i in k + 1..N {
            b[i] -= a[i][k] * b[k];
        }
    }
    for k in (0..N).rev() {
        for j in k + 1..N {
            b[k] -= a[k][j] * b[j];
        }
        b[k] /= a[k][k];
    }
}

/// One Rosenbrock 4(3) step of size `h` from `(t, y)` with `f0 = f(t, y)`, Jacobian `jac = df/dy`
/// and `dfdt = df/dt` at `(t, y)`. `None` if `I/(gamma h) - J` is singular. `StepOut::f` is left
/// zero (not FSAL).
#[inline]
pub(crate) fn rosenbrock4<const N: usize>(
    f: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    jac: &[[f64; N]; N],
    dfdt: &[f64; N],
    h: f64,
) -> Option<StepOut<N>> {
    use ros::*;
    let mut a = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            a[i][j] = -jac[i][j];
        }
        a[i][i] += 1.0 / (GAM * h);
    }
    let mut piv = [0usize; N];
    lu(&mut a, &mut piv)?;
    let mut g1 = [0.0; N];
    for i in 0..N {
        g1[i] = f0[i] + h * C1X * dfdt[i];
    }
    solve(&a, &piv, &mut g1);
    let mut ys = [0.0; N];
    for i in 0..N {
        ys[i] = y[i] + A21 * g1[i];
    }
    let fs = f(t + A2X * h, &ys);
    let mut g2 = [0.0; N];
    for i in 0..N {
        g2[i] = fs[i] + h * C2X * dfdt[i] + C21 * g1[i] / h;
    }
    solve(&a, &piv, &mut g2);
    for i in 0..N {
        ys[i] = y[i] + A31 * g1[i] + A32 * g2[i];
    }
    let fs = f(t + A3X * h, &ys);
    let mut g3 = [0.0; N];
    for i in 0..N {
        g3[i] = fs[i] + h * C3X * dfdt[i] + (C31 * g1[i] + C32 * g2[i]) / h;
    }
    solve(&a, &piv, &mut g3);
    let mut g4 = [0.0; N];
    for i in 0..N {
        g4[i] = fs[i] + h * C4X * dfdt[i] + (C41 * g1[i] + C42 * g2[i] + C43 * g3[i]) / h;
    }
    solve(&a, &piv, &mut g4);
    let mut y1 = [0.0; N];
    let mut err = [0.0; N];
    for i in 0..N {
        y1[i] = y[i] + B1 * g1[i] + B2 * g2[i] + B3 * g3[i] + B4 * g4[i];
        err[i] = E1 * g1[i] + E2 * g2[i] + E4 * g4[i];
    }
    Some(StepOut {
        y: y1,
        f: [0.0; N],
        err,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Global error of `n` fixed steps on y' = [y1, -y0] (a rotation), exact solution known.
    fn rotation_error(n: usize, rosen: bool) -> f64 {
        let mut f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let jac = [[0.0, 1.0], [-1.0, 0.0]];
        let h = 1.0 / n as f64;
        let mut y = [1.0, 0.0];
        let mut t = 0.0;
        for _ in 0..n {
            let f0 = f(t, &y);
            y = if rosen {
                rosenbrock4(&mut f, t, &y, &f0, &jac, &[0.0; 2], h)
                    .unwrap()
                    .y
            } else {
                dopri5(&mut f, t, &y, &f0, h).y
            };
            t += h;
        }
        ((y[0] - 1f64.cos()).powi(2) + (y[1] + 1f64.sin()).powi(2)).sqrt()
    }

    #[test]
    fn dopri5_has_order_five() {
        let p = (rotation_error(10, false) / rotation_error(20, false)).log2();
        assert!((p - 5.0).abs() < 0.3, "observed order {p}");
    }

    #[test]
    fn rosenbrock_has_order_four() {
        let p = (rotation_error(20, true) / rotation_error(40, true)).log2();
        assert!((p - 4.0).abs() < 0.3, "observed order {p}");
    }

    #[test]
    fn rosenbrock_is_stable_on_a_very_stiff_decay() {
        // y' = -1e8 (y - cos t): the solution follows cos t; an explicit method would explode at h = 1e-3.
        let mut f = |t: f64, y: &[f64; 1]| [-1e8 * (y[0] - t.cos())];
        let mut y = [1.0];
        let mut t = 0.0;
        let h = 1e-3;
        for _ in 0..1000 {
            let f0 = f(t, &y);
            let dfdt = [-1e8 * t.sin()];
            y = rosenbrock4(&mut f, t, &y, &f0, &[[-1e8]], &dfdt, h)
                .unwrap()
                .y;
            t += h;
        }
        assert!((y[0] - t.cos()).abs() < 1e-6, "{} vs {}", y[0], t.cos());
    }
}
