//! LuGre friction observer (Canudas de Wit, Olsson, Astrom, Lischinsky 1995), its estimate fed
//! forward.

// `!(x > y)` is true for NaN, so each check written this way also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{non_negative, positive};
use crate::friction::sign;
use crate::{Error, FrictionCurve, Param, Real};

/// Parameters of [`LugreObserver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LugreObserverParams<F> {
    /// The steady-state curve: `g(w)` from its Coulomb, breakaway, Stribeck speed and exponent;
    /// its `viscous` is the LuGre `sigma2`. `coulomb > 0` (so `g(w) > 0` at every speed).
    pub curve: FrictionCurve<F>,
    /// `sigma0`, bristle stiffness (per-unit torque per unit of `z`, `> 0`).
    pub sigma0: F,
    /// `sigma1`, bristle damping (per-unit torque per unit of `dz/dt`, `>= 0`).
    pub sigma1: F,
    /// `T`, the sampling time (s, `> 0`).
    pub sample_time: F,
}

/// LuGre observer: a copy of the bristle dynamics driven by the speed `w` of a chosen source
/// ([`crate::SpeedSource`]), its friction estimate fed forward to the torque reference:
///
/// ```text
/// dz/dt = w - sigma0 |w| z / g(w)              mf_hat = sigma0 z + sigma1 dz/dt + sigma2 w
/// ```
///
/// `z` has the unit of per-unit speed times s. The speed is held over each sample (the measured
/// `wm[k]` is the mean speed of the interval that just ended), so the bristle equation is linear
/// over the interval and is solved exactly: with `a = sigma0 |w| / g(w)` and the steady
/// deflection `zs = sign(w) g(w) / sigma0`,
///
/// ```text
/// z[k] = zs + exp(-a T) (z[k-1] - zs)           (z[k] = z[k-1] when w = 0)
/// ```
///
/// stable for any stiffness (an explicit Euler step would diverge for `a T > 2`, and `a T` is of
/// the order of 1e4 in the default model while sliding). `mf_hat[k]` uses `z[k]` and
/// `dz/dt = w - a z[k]`. At constant speed the estimate converges to the curve,
/// `mf_hat -> g(w) sign(w) + sigma2 w`, at the rate `a`. This is the observer of the 1995 paper
/// with its correction gain set to zero (no position-error injection): `z` is observable only
/// through the friction it produces, so the copy relies on the contraction of the bristle dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LugreObserver<F> {
    /// See [`LugreObserverParams::curve`].
    pub curve: FrictionCurve<F>,
    /// See [`LugreObserverParams::sigma0`].
    pub sigma0: F,
    /// See [`LugreObserverParams::sigma1`].
    pub sigma1: F,
    /// See [`LugreObserverParams::sample_time`].
    pub sample_time: F,
}

/// State of [`LugreObserver`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LugreObserverState<F> {
    /// `z[k-1]`, the estimated bristle deflection (per-unit speed times s).
    pub z: F,
}

/// Breakdown of one [`LugreObserver`] step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LugreObserverOutput<F> {
    /// `z[k]`.
    pub z: F,
    /// `dz/dt` at `z[k]` (per-unit speed).
    pub z_rate: F,
    /// `mf_hat[k]`, the friction estimate (per-unit torque; positive opposing positive speed).
    pub friction: F,
}

impl<F: Real> LugreObserver<F> {
    /// Validated constructor.
    pub fn try_new(params: LugreObserverParams<F>) -> Result<Self, Error> {
        let s = Self {
            curve: params.curve,
            sigma0: params.sigma0,
            sigma1: params.sigma1,
            sample_time: params.sample_time,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> LugreObserverParams<F> {
        LugreObserverParams {
            curve: self.curve,
            sigma0: self.sigma0,
            sigma1: self.sigma1,
            sample_time: self.sample_time,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        self.curve.validate()?;
        if !(self.curve.coulomb > F::ZERO) {
            return Err(Error::OutOfRange(Param::CurveCoulomb));
        }
        positive(self.sigma0, Param::LugreSigma0)?;
        non_negative(self.sigma1, Param::LugreSigma1)?;
        positive(self.sample_time, Param::SampleTime)?;
        Ok(())
    }

    /// One step with the speed `w` held over the sample that just ended (per-unit speed).
    #[inline]
    pub fn update(&self, state: &mut LugreObserverState<F>, speed: F) -> LugreObserverOutput<F> {
        let g = self.curve.level(speed);
        let a = self.sigma0 * speed.abs() / g;
        let z = if speed == F::ZERO {
            state.z
        } else {
            let zs = sign(speed) * g / self.sigma0;
            zs + (-(a * self.sample_time)).exp() * (state.z - zs)
        };
        state.z = z;
        let z_rate = speed - a * z;
        LugreObserverOutput {
            z,
            z_rate,
            friction: self.sigma0 * z + self.sigma1 * z_rate + self.curve.viscous * speed,
        }
    }
}
