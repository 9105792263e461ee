//! Single steps of the two embedded Runge-Kutta methods used between samples.
//!
//! * [`dop853`]: Dormand-Prince 8(5,3), explicit, FSAL, for the non-stiff slip dynamics: at the
//!   engine's tolerances it takes about a third of the steps of the 5(4) pair, each of twice the
//!   evaluations.
//! * [`dopri5`]: Dormand-Prince 5(4), explicit, FSAL, for the mechanics of the split slip step
//!   (current loop exact), where each stage also evaluates an exponential of the transient.
//! * [`rodas4`]: Hairer and Wanner's RODAS4, a 4(3) Rosenbrock method (L-stable, stiffly accurate,
//!   linearly implicit) for the stiff LuGre dynamics; the caller supplies the linear solve.

#![allow(clippy::needless_range_loop)] // index loops read clearer for the small fixed arrays

/// Result of one embedded step: the new state, the derivative there (FSAL for DOP853), and the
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

/// A right-hand side `f(t, y)`: any closure, or a type whose `eval` is forced inline into every
/// stage (a closure with a large body is called, not inlined, once per stage).
pub(crate) trait Rhs<const N: usize> {
    fn eval(&mut self, t: f64, y: &[f64; N]) -> [f64; N];
}

impl<const N: usize, F: FnMut(f64, &[f64; N]) -> [f64; N]> Rhs<N> for F {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &[f64; N]) -> [f64; N] {
        self(t, y)
    }
}

/// One Dormand-Prince 5(4) step of size `h` from `(t, y)` with `f0 = f(t, y)`.
#[inline]
pub(crate) fn dopri5<const N: usize>(
    f: &mut impl Rhs<N>,
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    h: f64,
) -> StepOut<N> {
    let k1 = f0;
    let k2 = f.eval(t + C2 * h, &lin(y, h, &[(A21, k1)]));
    let k3 = f.eval(t + C3 * h, &lin(y, h, &[(A31, k1), (A32, &k2)]));
    let k4 = f.eval(t + C4 * h, &lin(y, h, &[(A41, k1), (A42, &k2), (A43, &k3)]));
    let k5 = f.eval(
        t + C5 * h,
        &lin(y, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
    );
    let k6 = f.eval(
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
    let k7 = f.eval(t + h, &y1);
    let mut err = [0.0; N];
    for i in 0..N {
        err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
    }
    StepOut { y: y1, f: k7, err }
}

// Dormand-Prince 8(5,3) tableau (Hairer, Norsett, Wanner, vol. I, sec. II.10, the code DOP853):
// twelve stages, an order-8 solution, embedded order-5 and order-3 error estimates.
mod dp8 {
    pub const C2: f64 = 0.05260015195876773;
    pub const C3: f64 = 0.0789002279381516;
    pub const C4: f64 = 0.1183503419072274;
    pub const C5: f64 = 0.2816496580927726;
    pub const C6: f64 = 0.3333333333333333;
    pub const C7: f64 = 0.25;
    pub const C8: f64 = 0.3076923076923077;
    pub const C9: f64 = 0.6512820512820513;
    pub const C10: f64 = 0.6;
    pub const C11: f64 = 0.8571428571428571;
    pub const C12: f64 = 1.0;
    pub const A2_1: f64 = 0.05260015195876773;
    pub const A3_1: f64 = 0.0197250569845379;
    pub const A3_2: f64 = 0.0591751709536137;
    pub const A4_1: f64 = 0.02958758547680685;
    pub const A4_3: f64 = 0.08876275643042054;
    pub const A5_1: f64 = 0.2413651341592667;
    pub const A5_3: f64 = -0.8845494793282861;
    pub const A5_4: f64 = 0.924834003261792;
    pub const A6_1: f64 = 0.037037037037037035;
    pub const A6_4: f64 = 0.17082860872947386;
    pub const A6_5: f64 = 0.12546768756682242;
    pub const A7_1: f64 = 0.037109375;
    pub const A7_4: f64 = 0.17025221101954405;
    pub const A7_5: f64 = 0.06021653898045596;
    pub const A7_6: f64 = -0.017578125;
    pub const A8_1: f64 = 0.03709200011850479;
    pub const A8_4: f64 = 0.17038392571223998;
    pub const A8_5: f64 = 0.10726203044637328;
    pub const A8_6: f64 = -0.015319437748624402;
    pub const A8_7: f64 = 0.008273789163814023;
    pub const A9_1: f64 = 0.6241109587160757;
    pub const A9_4: f64 = -3.3608926294469414;
    pub const A9_5: f64 = -0.868219346841726;
    pub const A9_6: f64 = 27.59209969944671;
    pub const A9_7: f64 = 20.154067550477894;
    pub const A9_8: f64 = -43.48988418106996;
    pub const A10_1: f64 = 0.47766253643826434;
    pub const A10_4: f64 = -2.4881146199716677;
    pub const A10_5: f64 = -0.590290826836843;
    pub const A10_6: f64 = 21.230051448181193;
    pub const A10_7: f64 = 15.279233632882423;
    pub const A10_8: f64 = -33.28821096898486;
    pub const A10_9: f64 = -0.020331201708508627;
    pub const A11_1: f64 = -0.9371424300859873;
    pub const A11_4: f64 = 5.186372428844064;
    pub const A11_5: f64 = 1.0914373489967295;
    pub const A11_6: f64 = -8.149787010746927;
    pub const A11_7: f64 = -18.52006565999696;
    pub const A11_8: f64 = 22.739487099350505;
    pub const A11_9: f64 = 2.4936055526796523;
    pub const A11_10: f64 = -3.0467644718982196;
    pub const A12_1: f64 = 2.273310147516538;
    pub const A12_4: f64 = -10.53449546673725;
    pub const A12_5: f64 = -2.0008720582248625;
    pub const A12_6: f64 = -17.9589318631188;
    pub const A12_7: f64 = 27.94888452941996;
    pub const A12_8: f64 = -2.8589982771350235;
    pub const A12_9: f64 = -8.87285693353063;
    pub const A12_10: f64 = 12.360567175794303;
    pub const A12_11: f64 = 0.6433927460157636;
    pub const B1: f64 = 0.054293734116568765;
    pub const B6: f64 = 4.450312892752409;
    pub const B7: f64 = 1.8915178993145003;
    pub const B8: f64 = -5.801203960010585;
    pub const B9: f64 = 0.3111643669578199;
    pub const B10: f64 = -0.1521609496625161;
    pub const B11: f64 = 0.20136540080403034;
    pub const B12: f64 = 0.04471061572777259;
    pub const E5_1: f64 = 0.01312004499419488;
    pub const E5_6: f64 = -1.2251564463762044;
    pub const E5_7: f64 = -0.4957589496572502;
    pub const E5_8: f64 = 1.6643771824549864;
    pub const E5_9: f64 = -0.35032884874997366;
    pub const E5_10: f64 = 0.3341791187130175;
    pub const E5_11: f64 = 0.08192320648511571;
    pub const E5_12: f64 = -0.022355307863886294;
    pub const E3_1: f64 = -0.18980075407240762;
    pub const E3_6: f64 = 4.450312892752409;
    pub const E3_7: f64 = 1.8915178993145003;
    pub const E3_8: f64 = -5.801203960010585;
    pub const E3_9: f64 = -0.4226823213237919;
    pub const E3_10: f64 = -0.1521609496625161;
    pub const E3_11: f64 = 0.20136540080403034;
    pub const E3_12: f64 = 0.02265179219836082;
}

/// One Dormand-Prince 8(5,3) step of size `h` from `(t, y)` with `f0 = f(t, y)`: twelve stages
/// (eleven evaluations) and `f` at the end (the next step's `f0`). `StepOut::err` combines the
/// order-5 and order-3 estimates `e5`, `e3` per component as `e5 |e5| / sqrt(e5^2 + e3^2/100)`,
/// the estimate of DOP853 (of order 8 as `h` goes to 0) taken component by component, which a
/// weighted norm scales like any other local error.
#[inline]
pub(crate) fn dop853<const N: usize>(
    f: &mut impl Rhs<N>,
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    h: f64,
) -> StepOut<N> {
    use dp8::*;
    let k1 = *f0;
    let k2 = f.eval(t + C2 * h, &lin(y, h, &[(A2_1, &k1)]));
    let k3 = f.eval(t + C3 * h, &lin(y, h, &[(A3_1, &k1), (A3_2, &k2)]));
    let k4 = f.eval(t + C4 * h, &lin(y, h, &[(A4_1, &k1), (A4_3, &k3)]));
    let k5 = f.eval(
        t + C5 * h,
        &lin(y, h, &[(A5_1, &k1), (A5_3, &k3), (A5_4, &k4)]),
    );
    let k6 = f.eval(
        t + C6 * h,
        &lin(y, h, &[(A6_1, &k1), (A6_4, &k4), (A6_5, &k5)]),
    );
    let k7 = f.eval(
        t + C7 * h,
        &lin(y, h, &[(A7_1, &k1), (A7_4, &k4), (A7_5, &k5), (A7_6, &k6)]),
    );
    let k8 = f.eval(
        t + C8 * h,
        &lin(
            y,
            h,
            &[
                (A8_1, &k1),
                (A8_4, &k4),
                (A8_5, &k5),
                (A8_6, &k6),
                (A8_7, &k7),
            ],
        ),
    );
    let k9 = f.eval(
        t + C9 * h,
        &lin(
            y,
            h,
            &[
                (A9_1, &k1),
                (A9_4, &k4),
                (A9_5, &k5),
                (A9_6, &k6),
                (A9_7, &k7),
                (A9_8, &k8),
            ],
        ),
    );
    let k10 = f.eval(
        t + C10 * h,
        &lin(
            y,
            h,
            &[
                (A10_1, &k1),
                (A10_4, &k4),
                (A10_5, &k5),
                (A10_6, &k6),
                (A10_7, &k7),
                (A10_8, &k8),
                (A10_9, &k9),
            ],
        ),
    );
    let k11 = f.eval(
        t + C11 * h,
        &lin(
            y,
            h,
            &[
                (A11_1, &k1),
                (A11_4, &k4),
                (A11_5, &k5),
                (A11_6, &k6),
                (A11_7, &k7),
                (A11_8, &k8),
                (A11_9, &k9),
                (A11_10, &k10),
            ],
        ),
    );
    let k12 = f.eval(
        t + C12 * h,
        &lin(
            y,
            h,
            &[
                (A12_1, &k1),
                (A12_4, &k4),
                (A12_5, &k5),
                (A12_6, &k6),
                (A12_7, &k7),
                (A12_8, &k8),
                (A12_9, &k9),
                (A12_10, &k10),
                (A12_11, &k11),
            ],
        ),
    );
    let y1 = lin(
        y,
        h,
        &[
            (B1, &k1),
            (B6, &k6),
            (B7, &k7),
            (B8, &k8),
            (B9, &k9),
            (B10, &k10),
            (B11, &k11),
            (B12, &k12),
        ],
    );
    let f1 = f.eval(t + h, &y1);
    let mut err = [0.0; N];
    for i in 0..N {
        let e5 = E5_1 * k1[i]
            + E5_6 * k6[i]
            + E5_7 * k7[i]
            + E5_8 * k8[i]
            + E5_9 * k9[i]
            + E5_10 * k10[i]
            + E5_11 * k11[i]
            + E5_12 * k12[i];
        let e3 = E3_1 * k1[i]
            + E3_6 * k6[i]
            + E3_7 * k7[i]
            + E3_8 * k8[i]
            + E3_9 * k9[i]
            + E3_10 * k10[i]
            + E3_11 * k11[i]
            + E3_12 * k12[i];
        let d = (e5 * e5 + 0.01 * e3 * e3).sqrt();
        err[i] = if d > 0.0 {
            h * e5 * (e5.abs() / d)
        } else {
            0.0
        };
    }
    StepOut { y: y1, f: f1, err }
}

// RODAS4 (Hairer & Wanner, Solving ODEs II, sec. IV.7; coefficients of `rodas.f`, METH = 1):
// L-stable, stiffly accurate, order 4 with an embedded order-3 solution; error estimate = last stage.
mod rodas {
    pub const GAMMA: f64 = 0.25;
    pub const A21: f64 = 1.544;
    pub const A31: f64 = 0.9466785280815826;
    pub const A32: f64 = 0.2557011698983284;
    pub const A41: f64 = 3.314825187068521;
    pub const A42: f64 = 2.896124015972201;
    pub const A43: f64 = 0.9986419139977817;
    pub const A51: f64 = 1.221224509226641;
    pub const A52: f64 = 6.019134481288629;
    pub const A53: f64 = 12.53708332932087;
    pub const A54: f64 = -0.687886036105895;
    pub const C21: f64 = -5.6688;
    pub const C31: f64 = -2.430093356833875;
    pub const C32: f64 = -0.2063599157091915;
    pub const C41: f64 = -0.1073529058151375;
    pub const C42: f64 = -9.594562251023355;
    pub const C43: f64 = -20.47028614809616;
    pub const C51: f64 = 7.496443313967647;
    pub const C52: f64 = -10.24680431464352;
    pub const C53: f64 = -33.99990352819905;
    pub const C54: f64 = 11.7089089320616;
    pub const C61: f64 = 8.083246795921522;
    pub const C62: f64 = -7.981132988064893;
    pub const C63: f64 = -31.52159432874371;
    pub const C64: f64 = 16.31930543123136;
    pub const C65: f64 = -6.058818238834054;
    pub const CS2: f64 = 0.386;
    pub const CS3: f64 = 0.21;
    pub const CS4: f64 = 0.63;
    pub const D1: f64 = 0.25;
    pub const D2: f64 = -0.1043;
    pub const D3: f64 = 0.1035;
    pub const D4: f64 = -0.0362;
}

/// The `gamma` of [`rodas4`]: the caller factorises `I/(gamma h) - J`.
pub(crate) const RODAS_GAMMA: f64 = rodas::GAMMA;

/// One RODAS4 step of size `h` from `(t, y)` with `f0 = f(t, y)` and `dfdt = df/dt` there.
/// `solve(b)` must overwrite `b` with `(I/(gamma h) - J)^{-1} b` (`gamma = RODAS_GAMMA`), the
/// caller's factorisation (a dense LU or a structured elimination). `StepOut::f` is left zero.
#[inline]
pub(crate) fn rodas4<const N: usize>(
    f: &mut impl Rhs<N>,
    solve: &impl Fn(&mut [f64; N]),
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    dfdt: &[f64; N],
    h: f64,
) -> StepOut<N> {
    use rodas::*;
    let ih = 1.0 / h;
    let stage = |fs: &[f64; N], d: f64, terms: &[(f64, &[f64; N])]| {
        let mut k = [0.0; N];
        for i in 0..N {
            let mut v = fs[i] + h * d * dfdt[i];
            for (c, kj) in terms {
                v += c * ih * kj[i];
            }
            k[i] = v;
        }
        solve(&mut k);
        k
    };
    let at = |terms: &[(f64, &[f64; N])]| {
        let mut u = *y;
        for (a, kj) in terms {
            for i in 0..N {
                u[i] += a * kj[i];
            }
        }
        u
    };
    let k1 = stage(f0, D1, &[]);
    let k2 = stage(&f.eval(t + CS2 * h, &at(&[(A21, &k1)])), D2, &[(C21, &k1)]);
    let k3 = stage(
        &f.eval(t + CS3 * h, &at(&[(A31, &k1), (A32, &k2)])),
        D3,
        &[(C31, &k1), (C32, &k2)],
    );
    let k4 = stage(
        &f.eval(t + CS4 * h, &at(&[(A41, &k1), (A42, &k2), (A43, &k3)])),
        D4,
        &[(C41, &k1), (C42, &k2), (C43, &k3)],
    );
    let mut u5 = at(&[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]);
    let k5 = stage(
        &f.eval(t + h, &u5),
        0.0,
        &[(C51, &k1), (C52, &k2), (C53, &k3), (C54, &k4)],
    );
    for i in 0..N {
        u5[i] += k5[i];
    }
    let k6 = stage(
        &f.eval(t + h, &u5),
        0.0,
        &[(C61, &k1), (C62, &k2), (C63, &k3), (C64, &k4), (C65, &k5)],
    );
    let mut y1 = u5;
    for i in 0..N {
        y1[i] += k6[i];
    }
    StepOut {
        y: y1,
        f: [0.0; N],
        err: k6,
    }
}

/// LU factorisation with partial pivoting of a small dense matrix, in place.
/// Returns `None` if singular.
#[cfg(test)]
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

#[cfg(test)]
fn lu_solve<const N: usize>(a: &[[f64; N]; N], piv: &[usize; N], b: &mut [f64; N]) {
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

/// A dense solver closure for [`rodas4`] from the Jacobian (tests).
#[cfg(test)]
fn dense<const N: usize>(jac: &[[f64; N]; N], h: f64) -> impl Fn(&mut [f64; N]) {
    let mut a = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            a[i][j] = -jac[i][j];
        }
        a[i][i] += 1.0 / (RODAS_GAMMA * h);
    }
    let mut piv = [0usize; N];
    lu(&mut a, &mut piv).unwrap();
    move |b: &mut [f64; N]| lu_solve(&a, &piv, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Global error of `n` fixed steps on y' = [y1, -y0] (a rotation), exact solution known.
    #[derive(Clone, Copy)]
    enum Method {
        Dopri5,
        Dop853,
        Rodas4,
    }

    fn rotation_error(n: usize, method: Method) -> f64 {
        let mut f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
        let jac = [[0.0, 1.0], [-1.0, 0.0]];
        let h = 1.0 / n as f64;
        let mut y = [1.0, 0.0];
        let mut t = 0.0;
        for _ in 0..n {
            let f0 = f(t, &y);
            y = match method {
                Method::Rodas4 => rodas4(&mut f, &dense(&jac, h), t, &y, &f0, &[0.0; 2], h).y,
                Method::Dopri5 => dopri5(&mut f, t, &y, &f0, h).y,
                Method::Dop853 => dop853(&mut f, t, &y, &f0, h).y,
            };
            t += h;
        }
        ((y[0] - 1f64.cos()).powi(2) + (y[1] + 1f64.sin()).powi(2)).sqrt()
    }

    #[test]
    fn dopri5_has_order_five() {
        let p = (rotation_error(10, Method::Dopri5) / rotation_error(20, Method::Dopri5)).log2();
        assert!((p - 5.0).abs() < 0.3, "observed order {p}");
    }

    #[test]
    fn dop853_has_order_eight() {
        // n = 2 and 4 (h = 0.5, 0.25): errors of about 3e-10 and 1e-12, far above rounding.
        let (e2, e4) = (
            rotation_error(2, Method::Dop853),
            rotation_error(4, Method::Dop853),
        );
        let p = (e2 / e4).log2();
        assert!((p - 8.0).abs() < 0.5, "observed order {p} ({e2:e}, {e4:e})");
    }

    #[test]
    fn dop853_error_estimate_has_order_eight_and_bounds_the_local_error() {
        // One step on y' = [y1, -y0] from (1, 0): the local error of the step against the exact
        // rotation, and the estimate, at h and h/2.
        let step = |h: f64| {
            let mut f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
            let out = dop853(&mut f, 0.0, &[1.0, 0.0], &[0.0, -1.0], h);
            let local = ((out.y[0] - h.cos()).powi(2) + (out.y[1] + h.sin()).powi(2)).sqrt();
            let est = (out.err[0].powi(2) + out.err[1].powi(2)).sqrt();
            (local, est)
        };
        let (l1, e1) = step(0.4);
        let (l2, e2) = step(0.2);
        let p = (e1 / e2).log2();
        // The estimate goes as h^8 (e5^2 / e3 with e5 ~ h^6 and e3 ~ h^4), the true error as h^9:
        // it overestimates by a growing margin as h shrinks, never underestimates.
        assert!((p - 8.0).abs() < 0.6, "estimate order {p} ({e1:e}, {e2:e})");
        assert!(
            e1 >= l1 && e2 >= l2,
            "estimates {e1:e} {e2:e} below errors {l1:e} {l2:e}"
        );
    }

    #[test]
    fn rodas4_has_order_four() {
        let p = (rotation_error(20, Method::Rodas4) / rotation_error(40, Method::Rodas4)).log2();
        assert!((p - 4.0).abs() < 0.3, "observed order {p}");
    }

    #[test]
    fn rodas4_is_stable_on_a_very_stiff_decay() {
        // y' = -1e8 (y - cos t): the solution follows cos t; an explicit method would explode at h = 1e-3.
        let mut f = |t: f64, y: &[f64; 1]| [-1e8 * (y[0] - t.cos())];
        let mut y = [1.0];
        let mut t = 0.0;
        let h = 1e-3;
        for _ in 0..1000 {
            let f0 = f(t, &y);
            let dfdt = [-1e8 * t.sin()];
            y = rodas4(&mut f, &dense(&[[-1e8]], h), t, &y, &f0, &dfdt, h).y;
            t += h;
        }
        assert!((y[0] - t.cos()).abs() < 1e-6, "{} vs {}", y[0], t.cos());
    }

    #[test]
    fn rodas4_is_l_stable_and_its_error_estimate_vanishes_for_stiff_modes() {
        // y' = lambda y, lambda h = -1e8: one step damps to ~0 and the estimate is ~0 (a method with
        // R(inf) != 0 would leave the transient and flag it, forcing h ~ 1/|lambda|).
        let lam = -1e8;
        let mut f = |_t: f64, y: &[f64; 1]| [lam * y[0]];
        let out = rodas4(
            &mut f,
            &dense(&[[lam]], 1.0),
            0.0,
            &[1.0],
            &[lam],
            &[0.0],
            1.0,
        );
        assert!(out.y[0].abs() < 1e-6, "R(-1e8) = {}", out.y[0]);
        assert!(out.err[0].abs() < 1e-6, "estimate {}", out.err[0]);
    }
}
