//! Discretizations of the estimators (8)-(10), (13) and of the disturbance observer (12), as plain
//! numbers (converted into `stiction-control` coefficients by [`crate::design()`]).

use nalgebra::{Complex, Matrix4, Matrix5, RowVector4, Vector4};

use crate::error::{DesignError, positive};
use crate::linalg::poly_from_roots;
use crate::optimum::DampingOptimum;
use crate::plant::Drive;

/// (9) filtered difference in the generic form `mae[k] = pole mae[k-1] + gain (wm[k] - wm[k-1])`.
///
/// `pole = exp(-T/TF1)` (ZOH pole of `TM s/(1 + TF1 s)`); `gain = TM (1 - pole) / T`, not the literal
/// ZOH gain `TM/TF1`: for a constant-acceleration ramp (`wm` rising by `c` per sample) the steady
/// output is `gain c / (1 - pole) = TM c / T`, the exact acceleration torque, whereas `TM/TF1` would
/// overestimate it by the factor `(T/TF1) / (1 - exp(-T/TF1))` (13 % at `TF1 = 4 T`, 4.2 % at `TF1 = 12 T`).
pub fn filtered_difference(tm: f64, t: f64, tf1: f64) -> Result<(f64, f64), DesignError> {
    let tm = positive("tm", tm)?;
    let t = positive("sample_time", t)?;
    let tf1 = positive("tf1", tf1)?;
    let pole = (-t / tf1).exp();
    Ok((pole, tm * (1.0 - pole) / t))
}

/// (10) filtered double derivative as one biquad on the position `am`:
/// `mae(z)/am(z) = K (1 - z^-1)^2 / (1 + a1 z^-1 + a2 z^-2)`.
///
/// The second difference `TM TB (1 - z^-1)^2 / T^2` is exact for a sampled parabola; the filter
/// `1/(1 + TF2 s + 0.5 TF2^2 s^2)` (poles `(-1 +- j)/TF2`) is discretized by pole matching
/// (`z = exp(sT)`) with unity DC gain and no extra delay, so the cascade returns the exact
/// acceleration torque `TM TB a''` once the filter transient has decayed. (A ZOH equivalent of the
/// whole transfer would leave one zero at `z = 1` and be biased for a ramp.)
/// Returns `(b, a)` in the `stiction-control` convention `y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2`.
pub fn double_derivative(
    tm: f64,
    tb: f64,
    t: f64,
    tf2: f64,
) -> Result<([f64; 3], [f64; 2]), DesignError> {
    let tm = positive("tm", tm)?;
    let tb = positive("tb", tb)?;
    let t = positive("sample_time", t)?;
    let tf2 = positive("tf2", tf2)?;
    let r = (-t / tf2).exp();
    let theta = t / tf2;
    let a1 = -2.0 * r * theta.cos();
    let a2 = r * r;
    let k = tm * tb / (t * t) * (1.0 + a1 + a2);
    Ok(([k, -2.0 * k, k], [a1, a2]))
}

/// (12) disturbance observer: `(pole, gain) = (exp(-T/TF), TM/TF)`.
pub fn disturbance_observer(tm: f64, t: f64, tf: f64) -> Result<(f64, f64), DesignError> {
    let tm = positive("tm", tm)?;
    let t = positive("sample_time", t)?;
    let tf = positive("tf", tf)?;
    Ok(((-t / tf).exp(), tm / tf))
}

/// (13) Luenberger full-order current observer with an integral (disturbance-torque) state.
///
/// Model (ours, documented in the README): state `x = (a, w, m1, d)`, `TB da/dt = w`,
/// `TM dw/dt = m1 - d`, `Tei dm1/dt = u - m1`, `dd/dt = 0`, input `u = m1R` held over the interval,
/// output `am = a`; `d` lumps friction, load and every other parasitic torque. The estimate is the
/// model's acceleration torque at `kT`, `mae[k] = m1_hat[k] - d_hat[k]`: exact in steady state of a
/// constant acceleration (the integral state absorbs any constant torque mismatch).
///
/// Why `Tei` is in the model: the alternative 3-state model (`a, w, d`) must output
/// `mae = m1R[k-1] - d_hat`, whose direct path `-Km m1R[k-1]` puts a closed-loop pole near
/// `z = -Km` (unstable for `Km >= 1`); through the modelled lag that path is `Km (1 - exp(-T/Tei))`,
/// the same as the measured (ideal) acceleration torque has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverDesign {
    /// Exact ZOH transition of the model over `T`.
    pub phi: Matrix4<f64>,
    /// ZOH input vector of `u = m1R`.
    pub gamma: Vector4<f64>,
    /// Output row (`am = c x`).
    pub c: RowVector4<f64>,
    /// Current-estimator gain: `xhat[k] = xp + l (am[k] - c xp)`, `xp = phi xhat[k-1] + gamma u[k-1]`.
    pub l: Vector4<f64>,
    /// Output row: `mae = out . xhat + out_u u[k-1]`.
    pub out: RowVector4<f64>,
    /// Feedthrough of the previous torque reference into `mae` (0 here).
    pub out_u: f64,
    /// Discrete error poles `eig((I - l c) phi)` as designed: `exp(s_i T)` of the damping-optimum
    /// polynomial of order 3 with `Te = Teo`, and the current-loop pole `exp(-T/Tei)` left where
    /// the plant has it.
    pub poles: [Complex<f64>; 4],
}

/// Designs [`ObserverDesign`] for the drive with observer time constant `teo` and damping ratios
/// `optimum` (`D2`, `D3` used): continuous error polynomial
/// `(1 + Tei s) (1 + Teo s + D2 Teo^2 s^2 + D3 D2^2 Teo^3 s^3)`, poles mapped by `z = exp(sT)`, gain by
/// Ackermann's formula for the current estimator,
/// `l = alpha(phi) [c phi; c phi^2; c phi^3; c phi^4]^-1 e4`.
pub fn observer(
    drive: &Drive,
    teo: f64,
    optimum: &DampingOptimum,
) -> Result<ObserverDesign, DesignError> {
    drive.validate()?;
    let teo = positive("teo", teo)?;
    let t = drive.sample_time;
    let (tm, tb, tei) = (drive.tm, drive.tb, drive.tei);
    // Continuous model, augmented with the held input for the exact ZOH.
    let mut m = Matrix5::<f64>::zeros();
    m[(0, 1)] = 1.0 / tb;
    m[(1, 2)] = 1.0 / tm;
    m[(1, 3)] = -1.0 / tm;
    m[(2, 2)] = -1.0 / tei;
    m[(2, 4)] = 1.0 / tei;
    let e = crate::linalg::expm(&(m * t));
    let phi: Matrix4<f64> = e.fixed_view::<4, 4>(0, 0).into_owned();
    let gamma: Vector4<f64> = e.fixed_view::<4, 1>(0, 4).into_owned();
    let c = RowVector4::new(1.0, 0.0, 0.0, 0.0);
    let sp = crate::linalg::roots(&optimum.polynomial(teo, 3))?;
    let mut zp: Vec<Complex<f64>> = sp.iter().map(|s| (s * t).exp()).collect();
    zp.push(Complex::new((-t / tei).exp(), 0.0));
    let alpha = poly_from_roots(&zp); // ascending, monic
    let mut alpha_phi = Matrix4::zeros();
    let mut power = Matrix4::identity();
    for coef in &alpha {
        alpha_phi += power * *coef;
        power *= phi;
    }
    let o = Matrix4::from_rows(&[c * phi, c * phi.pow(2), c * phi.pow(3), c * phi.pow(4)]);
    let oi = o
        .try_inverse()
        .ok_or(DesignError::Numerical("observer model not observable"))?;
    let l = alpha_phi * oi * Vector4::new(0.0, 0.0, 0.0, 1.0);
    if l.iter().any(|x| !x.is_finite()) {
        return Err(DesignError::Numerical("non-finite observer gain"));
    }
    Ok(ObserverDesign {
        phi,
        gamma,
        c,
        l,
        out: RowVector4::new(0.0, 0.0, 1.0, -1.0),
        out_u: 0.0,
        poles: [zp[0], zp[1], zp[2], zp[3]],
    })
}
