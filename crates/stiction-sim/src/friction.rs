//! Friction models behind one trait, [`Friction`], and a run-time choice, [`FrictionModel`].
//!
//! Sign convention: friction torque `mf` opposes the speed `w`; it enters `TM dw/dt = m1 - mf - m2`.
//! All torques per-unit, speeds per-unit.
//!
//! Static models (`NoFriction`, [`CoulombViscous`], [`Karnopp`], [`Stribeck`]) give the slip friction
//! as a function of speed on a *branch* (forward `+1` or backward `-1`), and a breakaway level `mS`
//! for the stick mode (`w = 0` exactly while `|m1 - m2 - m_cog| <= mS`). The integrator uses the branch
//! function also slightly beyond `w = 0` while it locates the event where `w` reaches 0, so every branch
//! is a smooth function of `w`.
//!
//! The dynamic model [`LuGre`] has no stick mode; it has an internal bristle state instead.
//!
//! Defaults are the project's, not the paper's (the paper gives no parameter values).

use crate::error::{ParamError, finite, non_negative, positive};

/// What the integrator needs from a friction model.
pub trait Friction {
    /// Checks every parameter once.
    fn validate(&self) -> Result<(), ParamError>;
    /// Breakaway (static) torque `mS` of the stick mode, `None` if the model has no stick mode.
    fn breakaway(&self) -> Option<f64>;
    /// Slip friction on the branch `direction` (`+1.0` forward, `-1.0` backward) at speed `w`.
    /// Must be smooth in `w` around 0 on each branch.
    fn slip(&self, w: f64, direction: f64) -> f64;
    /// `d mf / dw` on the branch `direction` at speed `w` (the slip Jacobian of the stiff
    /// integrator). Default: a central difference of [`Friction::slip`].
    fn slip_slope(&self, w: f64, direction: f64) -> f64 {
        let h = 1e-7 * w.abs().max(1e-6);
        (self.slip(w + h, direction) - self.slip(w - h, direction)) / (2.0 * h)
    }
    /// An upper bound of `|d mf / dw|` over every speed and branch (`f64::INFINITY` if unknown or
    /// unbounded): the integrator evaluates [`Friction::slip_slope`] for its stiffness test only
    /// where this bound could make the slip stiff. Default: infinity.
    fn slip_slope_bound(&self) -> f64 {
        f64::INFINITY
    }
    /// Steady-state sliding friction against speed (`0` at `w = 0`): the friction curve.
    fn steady_state(&self, w: f64) -> f64 {
        if w == 0.0 {
            0.0
        } else {
            self.slip(w, w.signum())
        }
    }
    /// The dynamic LuGre parameters if this is a dynamic model.
    fn lugre(&self) -> Option<&LuGre> {
        None
    }
    /// `Some((mC, kv))` if every slip branch is affine, `mf = direction mC + kv w`; the integrator
    /// then uses the closed-form slip solution (when there is no cogging and the load is piecewise
    /// constant).
    fn affine_slip(&self) -> Option<(f64, f64)> {
        None
    }
}

/// No friction: `mf = 0`, no stick mode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoFriction;

impl Friction for NoFriction {
    fn validate(&self) -> Result<(), ParamError> {
        Ok(())
    }
    fn breakaway(&self) -> Option<f64> {
        None
    }
    #[inline]
    fn slip(&self, _w: f64, _direction: f64) -> f64 {
        0.0
    }
    fn slip_slope(&self, _w: f64, _direction: f64) -> f64 {
        0.0
    }
    fn slip_slope_bound(&self) -> f64 {
        0.0
    }
    fn affine_slip(&self) -> Option<(f64, f64)> {
        Some((0.0, 0.0))
    }
}

/// Coulomb + viscous friction with stick at `mS = mC`.
///
/// Slip: `mf = sign(w) mC + kv w`. Stick: `w = 0` while `|m1 - m2 - m_cog| <= mC`, friction balances the
/// net torque. Ranges: `coulomb >= 0`, `viscous >= 0`. Defaults: `mC = 0.07`, `kv = 0.01`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoulombViscous {
    /// Coulomb torque `mC`, per-unit, `>= 0`.
    pub coulomb: f64,
    /// Viscous coefficient `kv`, per-unit torque per per-unit speed, `>= 0`.
    pub viscous: f64,
}

impl Default for CoulombViscous {
    fn default() -> Self {
        Self {
            coulomb: 0.07,
            viscous: 0.01,
        }
    }
}

impl Friction for CoulombViscous {
    fn validate(&self) -> Result<(), ParamError> {
        non_negative("friction.coulomb_viscous.coulomb", self.coulomb)?;
        non_negative("friction.coulomb_viscous.viscous", self.viscous)?;
        Ok(())
    }
    fn breakaway(&self) -> Option<f64> {
        Some(self.coulomb)
    }
    #[inline]
    fn slip(&self, w: f64, direction: f64) -> f64 {
        direction * self.coulomb + self.viscous * w
    }
    fn slip_slope(&self, _w: f64, _direction: f64) -> f64 {
        self.viscous
    }
    fn slip_slope_bound(&self) -> f64 {
        self.viscous
    }
    fn affine_slip(&self) -> Option<(f64, f64)> {
        Some((self.coulomb, self.viscous))
    }
}

/// Karnopp static + Coulomb + viscous friction (the paper's model), with exact stick.
///
/// Slip: `mf = sign(w) mC + kv w`. Stick: `w = 0` while `|m1 - m2 - m_cog| <= mS`; the friction
/// drops from `mS` to `mC` at breakaway. Karnopp's velocity band is not used: the stick mode is exact.
/// Ranges: `breakaway >= coulomb >= 0`, `viscous >= 0`. Defaults (the project's): `mS = 0.1`,
/// `mC = 0.07`, `kv = 0.01`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Karnopp {
    /// Static (breakaway) torque `mS`, per-unit, `>= coulomb`.
    pub breakaway: f64,
    /// Coulomb torque `mC`, per-unit, `>= 0`.
    pub coulomb: f64,
    /// Viscous coefficient `kv`, `>= 0`.
    pub viscous: f64,
}

impl Default for Karnopp {
    fn default() -> Self {
        Self {
            breakaway: 0.1,
            coulomb: 0.07,
            viscous: 0.01,
        }
    }
}

fn check_levels(
    name_s: &'static str,
    name_c: &'static str,
    ms: f64,
    mc: f64,
) -> Result<(), ParamError> {
    non_negative(name_c, mc)?;
    finite(name_s, ms)?;
    if ms < mc {
        return Err(ParamError::new(name_s, ">= the Coulomb torque", ms));
    }
    Ok(())
}

impl Friction for Karnopp {
    fn validate(&self) -> Result<(), ParamError> {
        check_levels(
            "friction.karnopp.breakaway",
            "friction.karnopp.coulomb",
            self.breakaway,
            self.coulomb,
        )?;
        non_negative("friction.karnopp.viscous", self.viscous)?;
        Ok(())
    }
    fn breakaway(&self) -> Option<f64> {
        Some(self.breakaway)
    }
    #[inline]
    fn slip(&self, w: f64, direction: f64) -> f64 {
        direction * self.coulomb + self.viscous * w
    }
    fn slip_slope(&self, _w: f64, _direction: f64) -> f64 {
        self.viscous
    }
    fn slip_slope_bound(&self) -> f64 {
        self.viscous
    }
    fn affine_slip(&self) -> Option<(f64, f64)> {
        Some((self.coulomb, self.viscous))
    }
}

/// Stribeck curve with exact stick.
///
/// Slip: `mf = sign(w) (mC + (mS - mC) exp(-(|w|/wS)^d)) + kv w`, continuous at breakaway
/// (`mf(0+) = mS`). Stick: `w = 0` while `|m1 - m2 - m_cog| <= mS`.
/// Ranges: `breakaway >= coulomb >= 0`, `viscous >= 0`, `stribeck_speed > 0`, `exponent > 0`
/// (`exponent >= 1` keeps each branch differentiable at `w = 0`, which the event location prefers).
/// Defaults (the project's): `mS = 0.1`, `mC = 0.07`, `kv = 0.01`, `wS = 0.001`, `d = 2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stribeck {
    /// Static (breakaway) torque `mS`, per-unit, `>= coulomb`.
    pub breakaway: f64,
    /// Coulomb torque `mC`, per-unit, `>= 0`.
    pub coulomb: f64,
    /// Viscous coefficient `kv`, `>= 0`.
    pub viscous: f64,
    /// Stribeck speed `wS`, per-unit speed, `> 0`.
    pub stribeck_speed: f64,
    /// Stribeck exponent `d`, `> 0` (2: Gaussian).
    pub exponent: f64,
}

impl Default for Stribeck {
    fn default() -> Self {
        Self {
            breakaway: 0.1,
            coulomb: 0.07,
            viscous: 0.01,
            stribeck_speed: 0.001,
            exponent: 2.0,
        }
    }
}

/// `direction * v`, the product left out for the branches `direction = +-1` (the same bits: a
/// sign change at most). On the slip right-hand side's chain of dependent operations.
#[inline(always)]
fn signed(direction: f64, v: f64) -> f64 {
    if direction == 1.0 {
        v
    } else if direction == -1.0 {
        -v
    } else {
        direction * v
    }
}

/// Beyond `(|w|/wS)^d > 50` the Stribeck term `(mS - mC) exp(-(|w|/wS)^d) < 2e-22 (mS - mC)` is
/// dropped (an absolute change far below every tolerance; it saves the exponential while sliding).
const STRIBECK_CUTOFF: f64 = 50.0;

impl Stribeck {
    /// The Stribeck level `g(w) = mC + (mS - mC) exp(-(|w|/wS)^d)` (without the viscous part).
    #[inline]
    pub fn level(&self, w: f64) -> f64 {
        // The reciprocal does not depend on `w`: off the chain of dependent operations of a
        // slip stage (a division there would be on it).
        let x = w.abs() * (1.0 / self.stribeck_speed);
        let e = if self.exponent == 2.0 {
            x * x
        } else {
            x.powf(self.exponent)
        };
        if e > STRIBECK_CUTOFF {
            // exp(-50) = 2e-22: the Stribeck hump is below any tolerance, skip the exponential
            return self.coulomb;
        }
        self.coulomb + (self.breakaway - self.coulomb) * (-e).exp()
    }

    /// `dg/dw` of [`Stribeck::level`].
    #[inline]
    pub fn level_derivative(&self, w: f64) -> f64 {
        self.level_and_derivative(w).1
    }

    /// `(g(w), dg/dw)` with one exponential.
    #[inline]
    pub fn level_and_derivative(&self, w: f64) -> (f64, f64) {
        let x = w.abs() / self.stribeck_speed;
        let (e, de) = if self.exponent == 2.0 {
            (x * x, 2.0 * x)
        } else if x == 0.0 {
            (0.0, 0.0)
        } else {
            let p = x.powf(self.exponent);
            (p, self.exponent * p / x)
        };
        if e > STRIBECK_CUTOFF {
            return (self.coulomb, 0.0);
        }
        let ex = (self.breakaway - self.coulomb) * (-e).exp();
        (
            self.coulomb + ex,
            -ex * de / self.stribeck_speed * w.signum(),
        )
    }

    /// `sup over w of |d/dw exp(-(|w|/wS)^d)|`: `d x^(d-1) exp(-x^d) / wS` is largest at
    /// `x^d = (d - 1)/d` for `d > 1`, equals `1/wS` at `w = 0` for `d = 1`, and is unbounded at
    /// `w = 0` for `d < 1`.
    fn hump_slope_bound(&self) -> f64 {
        let d = self.exponent;
        if d < 1.0 {
            return f64::INFINITY;
        }
        let q = (d - 1.0) / d; // x^d at the maximum
        let x = q.powf(1.0 / d);
        let x_d1 = if d == 1.0 { 1.0 } else { x.powf(d - 1.0) };
        d * x_d1 * (-q).exp() / self.stribeck_speed
    }

    fn validate_named(&self, names: [&'static str; 5]) -> Result<(), ParamError> {
        check_levels(names[0], names[1], self.breakaway, self.coulomb)?;
        non_negative(names[2], self.viscous)?;
        positive(names[3], self.stribeck_speed)?;
        positive(names[4], self.exponent)?;
        Ok(())
    }
}

impl Friction for Stribeck {
    fn validate(&self) -> Result<(), ParamError> {
        self.validate_named([
            "friction.stribeck.breakaway",
            "friction.stribeck.coulomb",
            "friction.stribeck.viscous",
            "friction.stribeck.stribeck_speed",
            "friction.stribeck.exponent",
        ])
    }
    fn breakaway(&self) -> Option<f64> {
        Some(self.breakaway)
    }
    #[inline]
    fn slip(&self, w: f64, direction: f64) -> f64 {
        signed(direction, self.level(w)) + self.viscous * w
    }
    #[inline]
    fn slip_slope(&self, w: f64, direction: f64) -> f64 {
        direction * self.level_derivative(w) + self.viscous
    }
    fn slip_slope_bound(&self) -> f64 {
        self.viscous + (self.breakaway - self.coulomb) * self.hump_slope_bound()
    }
}

/// LuGre dynamic friction (Canudas de Wit et al. 1995): bristle deflection `z`,
///
/// ```text
/// dz/dt = w - sigma0 |w| z / g(w),     g(w) = mC + (mS - mC) exp(-(|w|/wS)^d)
/// mf    = sigma0 z + sigma1 dz/dt + sigma2 w
/// ```
///
/// `z` has the unit of per-unit speed times s (position `TB a` in per-unit). In steady sliding
/// `z = g(w) sign(w) / sigma0`, so `mf = g(w) sign(w) + sigma2 w`: the [`Stribeck`] curve with
/// `kv = sigma2`. At small torque the shaft does not stick but deflects elastically: pre-sliding
/// displacement `TB a = z = m / sigma0`. No stick mode.
///
/// Ranges: `sigma0 > 0`, `sigma1 >= 0`, `sigma2 >= 0`, Stribeck parameters as in [`Stribeck`]
/// with `coulomb > 0`: `dz/dt` divides by `g(w)`, which tends to `mC` as `|w|` grows (and
/// [`Stribeck::level`] returns exactly `mC` beyond its cutoff), so `g > 0` for every `w` needs
/// `mC > 0`; `breakaway > 0` alone is not enough. Defaults (the project's): the default
/// [`Stribeck`] curve, `sigma0 = 1e5` per-unit torque per unit of `z`, `sigma1 = 200 =
/// 2 sqrt(sigma0 TM)` for `TM = 0.1 s` (critically damps the pre-sliding oscillation of the default
/// inertia), `sigma2 = kv = 0.01`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuGre {
    /// Bristle stiffness `sigma0`, `> 0`.
    pub sigma0: f64,
    /// Bristle damping `sigma1`, `>= 0`, per-unit torque per unit of `dz/dt`.
    pub sigma1: f64,
    /// The steady-state curve `g(w)` (its `viscous` is ignored) ...
    pub curve: Stribeck,
    /// ... and the viscous coefficient `sigma2`, `>= 0`.
    pub sigma2: f64,
}

impl Default for LuGre {
    fn default() -> Self {
        Self {
            sigma0: 1e5,
            sigma1: 200.0,
            curve: Stribeck::default(),
            sigma2: 0.01,
        }
    }
}

impl LuGre {
    /// `dz/dt` for speed `w` and deflection `z`.
    #[inline]
    pub fn bristle_rate(&self, w: f64, z: f64) -> f64 {
        w - self.sigma0 * w.abs() * z / self.curve.level(w)
    }
    /// Friction torque for speed `w` and deflection `z`.
    #[inline]
    pub fn torque(&self, w: f64, z: f64) -> f64 {
        self.sigma0 * z + self.sigma1 * self.bristle_rate(w, z) + self.sigma2 * w
    }
}

impl Friction for LuGre {
    fn validate(&self) -> Result<(), ParamError> {
        positive("friction.lugre.sigma0", self.sigma0)?;
        non_negative("friction.lugre.sigma1", self.sigma1)?;
        non_negative("friction.lugre.sigma2", self.sigma2)?;
        self.curve.validate_named([
            "friction.lugre.breakaway",
            "friction.lugre.coulomb",
            "friction.lugre.viscous",
            "friction.lugre.stribeck_speed",
            "friction.lugre.exponent",
        ])?;
        // g(w) >= mC, and g = mC exactly at large |w|: the bristle rate divides by it.
        positive("friction.lugre.coulomb", self.curve.coulomb)?;
        Ok(())
    }
    fn breakaway(&self) -> Option<f64> {
        None
    }
    /// The steady-state friction (Stribeck curve with `kv = sigma2`); the dynamic torque is [`LuGre::torque`].
    fn slip(&self, w: f64, direction: f64) -> f64 {
        direction * self.curve.level(w) + self.sigma2 * w
    }
    fn slip_slope(&self, w: f64, direction: f64) -> f64 {
        direction * self.curve.level_derivative(w) + self.sigma2
    }
    fn slip_slope_bound(&self) -> f64 {
        self.sigma2 + (self.curve.breakaway - self.curve.coulomb) * self.curve.hump_slope_bound()
    }
    fn lugre(&self) -> Option<&LuGre> {
        Some(self)
    }
}

/// Run-time choice of the friction model (enum dispatch: no virtual call in the inner loop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrictionModel {
    /// [`NoFriction`].
    None,
    /// [`CoulombViscous`].
    CoulombViscous(CoulombViscous),
    /// [`Karnopp`] (the project default).
    Karnopp(Karnopp),
    /// [`Stribeck`].
    Stribeck(Stribeck),
    /// [`LuGre`].
    LuGre(LuGre),
}

impl Default for FrictionModel {
    fn default() -> Self {
        FrictionModel::Karnopp(Karnopp::default())
    }
}

macro_rules! dispatch {
    ($s:expr, $f:ident => $e:expr) => {
        match $s {
            FrictionModel::None => {
                let $f = &NoFriction;
                $e
            }
            FrictionModel::CoulombViscous($f) => $e,
            FrictionModel::Karnopp($f) => $e,
            FrictionModel::Stribeck($f) => $e,
            FrictionModel::LuGre($f) => $e,
        }
    };
}

impl Friction for FrictionModel {
    fn validate(&self) -> Result<(), ParamError> {
        dispatch!(self, f => f.validate())
    }
    #[inline]
    fn breakaway(&self) -> Option<f64> {
        dispatch!(self, f => f.breakaway())
    }
    #[inline]
    fn slip(&self, w: f64, direction: f64) -> f64 {
        dispatch!(self, f => f.slip(w, direction))
    }
    #[inline]
    fn slip_slope(&self, w: f64, direction: f64) -> f64 {
        dispatch!(self, f => f.slip_slope(w, direction))
    }
    fn slip_slope_bound(&self) -> f64 {
        dispatch!(self, f => f.slip_slope_bound())
    }
    fn lugre(&self) -> Option<&LuGre> {
        match self {
            FrictionModel::LuGre(l) => Some(l),
            _ => None,
        }
    }
    fn affine_slip(&self) -> Option<(f64, f64)> {
        dispatch!(self, f => f.affine_slip())
    }
}

impl From<NoFriction> for FrictionModel {
    fn from(_: NoFriction) -> Self {
        FrictionModel::None
    }
}
impl From<CoulombViscous> for FrictionModel {
    fn from(f: CoulombViscous) -> Self {
        FrictionModel::CoulombViscous(f)
    }
}
impl From<Karnopp> for FrictionModel {
    fn from(f: Karnopp) -> Self {
        FrictionModel::Karnopp(f)
    }
}
impl From<Stribeck> for FrictionModel {
    fn from(f: Stribeck) -> Self {
        FrictionModel::Stribeck(f)
    }
}
impl From<LuGre> for FrictionModel {
    fn from(f: LuGre) -> Self {
        FrictionModel::LuGre(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stribeck_level_derivative_matches_finite_difference() {
        for d in [2.0, 1.5, 3.0] {
            let s = Stribeck {
                exponent: d,
                ..Stribeck::default()
            };
            for w in [-0.003, -0.0007, 0.0002, 0.001, 0.0025] {
                let h = 1e-9;
                let fd = (s.level(w + h) - s.level(w - h)) / (2.0 * h);
                let (g, an) = s.level_and_derivative(w);
                assert_eq!(g, s.level(w));
                assert!((fd - an).abs() <= 1e-5 * an.abs().max(1.0), "d={d} w={w}");
            }
        }
    }

    #[test]
    fn slip_slopes_match_finite_differences_and_stay_below_their_bounds() {
        let models = [
            FrictionModel::None,
            FrictionModel::CoulombViscous(CoulombViscous::default()),
            FrictionModel::Karnopp(Karnopp::default()),
            FrictionModel::Stribeck(Stribeck::default()),
            FrictionModel::Stribeck(Stribeck {
                exponent: 1.5,
                ..Stribeck::default()
            }),
            FrictionModel::Stribeck(Stribeck {
                exponent: 1.0,
                ..Stribeck::default()
            }),
            FrictionModel::Stribeck(Stribeck {
                exponent: 3.0,
                ..Stribeck::default()
            }),
            FrictionModel::LuGre(LuGre::default()),
        ];
        for m in models {
            let bound = m.slip_slope_bound();
            let mut largest = 0.0f64;
            for dir in [1.0, -1.0] {
                for i in 0..4000 {
                    // 1e-9 off zero: the central difference (h = 1e-10) stays on one side of the
                    // kink of |w| (d = 1 has its largest slope at w = 0+).
                    let w = dir * (i as f64 * 1e-6 + 1e-9);
                    let h = 1e-10;
                    let fd = (m.slip(w + h, dir) - m.slip(w - h, dir)) / (2.0 * h);
                    let an = m.slip_slope(w, dir);
                    assert!((fd - an).abs() <= 1e-4 * an.abs().max(1.0), "{m:?} w={w}");
                    largest = largest.max(an.abs());
                }
            }
            assert!(
                largest <= bound * (1.0 + 1e-9),
                "{m:?}: {largest} > {bound}"
            );
            // The grid (1e-6 = wS/1000, from 0+) comes within 0.1 % of the supremum.
            assert!(
                largest >= bound * 0.999,
                "{m:?}: bound {bound} far above {largest}"
            );
        }
        // d < 1: unbounded at w = 0.
        let s = Stribeck {
            exponent: 0.5,
            ..Stribeck::default()
        };
        assert_eq!(s.slip_slope_bound(), f64::INFINITY);
    }

    #[test]
    fn stribeck_curve_limits() {
        let s = Stribeck::default();
        assert_eq!(s.slip(0.0, 1.0), 0.1);
        assert_eq!(s.slip(0.0, -1.0), -0.1);
        // far from wS the curve is Coulomb + viscous
        assert!((s.slip(1.0, 1.0) - (0.07 + 0.01)).abs() < 1e-15);
    }

    #[test]
    fn stribeck_curve_at_one_and_two_stribeck_speeds() {
        // Closed form f(w) = sign(w) (mC + (mS - mC) exp(-(|w|/wS)^d)) + kv w, written out here:
        // at w = wS the hump is (mS - mC)/e for every d; at w = 2 wS it is (mS - mC) exp(-2^d), which
        // tells d = 2 (the x*x fast path) from d = 1.5 (powf). The literals were computed separately
        // (Python, float64) from the same formula. Tolerance 2 ulp-scale (1e-16 absolute on values
        // ~0.08): the implementation evaluates the same expression up to rounding order.
        let (ms, mc, kv, ws) = (0.1, 0.07, 0.01, 0.001);
        let closed = |w: f64, d: f64| {
            w.signum() * (mc + (ms - mc) * (-(w.abs() / ws).powf(d)).exp()) + kv * w
        };
        let e = core::f64::consts::E;
        for (d, at_2ws) in [(2.0, 0.07056946916666204), (1.5, 0.0717931723968587)] {
            let s = Stribeck {
                breakaway: ms,
                coulomb: mc,
                viscous: kv,
                stribeck_speed: ws,
                exponent: d,
            };
            for sign in [1.0, -1.0] {
                let (w1, w2) = (sign * ws, sign * 2.0 * ws);
                let hand_1 = sign * (mc + (ms - mc) / e + kv * ws);
                assert!((hand_1 - sign * 0.08104638323514328).abs() <= 1e-16);
                assert!((closed(w2, d) - sign * at_2ws).abs() <= 1e-16, "d={d}");
                for (w, want) in [(w1, hand_1), (w2, closed(w2, d))] {
                    let got = s.slip(w, sign);
                    assert!((got - want).abs() <= 1e-16, "d={d} w={w}: {got} vs {want}");
                    assert_eq!(s.steady_state(w), got);
                    // the level g(w) is even in w and excludes the viscous part
                    let g = s.level(w);
                    assert!(
                        (g - (sign * want - kv * w.abs())).abs() <= 1e-16,
                        "d={d} w={w}"
                    );
                    assert!((s.level_and_derivative(w).0 - g).abs() <= 1e-16);
                }
            }
        }
    }

    #[test]
    fn validation_names_parameter_and_constraint() {
        let e = Karnopp {
            breakaway: 0.05,
            ..Karnopp::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.param, "friction.karnopp.breakaway");
        assert_eq!(
            e.to_string(),
            "friction.karnopp.breakaway must be >= the Coulomb torque, got 0.05"
        );
        let e = Stribeck {
            stribeck_speed: 0.0,
            ..Stribeck::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.param, "friction.stribeck.stribeck_speed");
        let e = LuGre {
            sigma0: f64::NAN,
            ..LuGre::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.constraint, "finite");
        assert!(FrictionModel::default().validate().is_ok());
    }
}
