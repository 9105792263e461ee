//! Model-based friction feedforward: the friction curve (Coulomb, viscous, Stribeck) and its
//! compensation torque.

// `!(x > y)` is true for NaN, so each check written this way also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{finite, non_negative, positive};
use crate::{Error, Param, Real};

/// Beyond `(|w|/wS)^d > 50` the Stribeck term `(mS - mC) exp(-(|w|/wS)^d) < 2e-22 (mS - mC)` is
/// dropped (the plant model of `stiction-sim` uses the same cutoff, so an exact model compensates
/// exactly).
const STRIBECK_CUTOFF: f64 = 50.0;

/// Parameters of [`FrictionCurve`]. Per-unit torque and speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCurveParams<F> {
    /// `mC`, Coulomb torque (per-unit torque, `>= 0`).
    pub coulomb: F,
    /// `mS`, static (breakaway) torque (per-unit torque, `>= coulomb`); equal to `coulomb` for a
    /// curve without the Stribeck hump.
    pub breakaway: F,
    /// `kv`, viscous coefficient (per-unit torque per per-unit speed, `>= 0`).
    pub viscous: F,
    /// `wS`, Stribeck speed (per-unit speed, `> 0`; read only when `breakaway > coulomb`).
    pub stribeck_speed: F,
    /// `d`, Stribeck exponent (`> 0`; 2 is the Gaussian curve; read only when `breakaway > coulomb`).
    pub exponent: F,
}

/// The steady-state friction curve of `docs/MODEL.md`:
///
/// ```text
/// g(w)  = mC + (mS - mC) exp(-(|w|/wS)^d)      (the level; g = mC when mS = mC)
/// mf(w) = g(w) sign(w) + kv w
/// ```
///
/// Coulomb (`mS = mC`, `kv = 0`), Coulomb + viscous (`mS = mC`) and Stribeck (`mS > mC`) are
/// parameter choices of this one curve. Positive torque opposes positive speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCurve<F> {
    /// See [`FrictionCurveParams::coulomb`].
    pub coulomb: F,
    /// See [`FrictionCurveParams::breakaway`].
    pub breakaway: F,
    /// See [`FrictionCurveParams::viscous`].
    pub viscous: F,
    /// See [`FrictionCurveParams::stribeck_speed`].
    pub stribeck_speed: F,
    /// See [`FrictionCurveParams::exponent`].
    pub exponent: F,
}

impl<F: Real> FrictionCurve<F> {
    /// Validated constructor.
    pub fn try_new(params: FrictionCurveParams<F>) -> Result<Self, Error> {
        let s = Self {
            coulomb: params.coulomb,
            breakaway: params.breakaway,
            viscous: params.viscous,
            stribeck_speed: params.stribeck_speed,
            exponent: params.exponent,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> FrictionCurveParams<F> {
        FrictionCurveParams {
            coulomb: self.coulomb,
            breakaway: self.breakaway,
            viscous: self.viscous,
            stribeck_speed: self.stribeck_speed,
            exponent: self.exponent,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.coulomb, Param::CurveCoulomb)?;
        finite(self.breakaway, Param::CurveBreakaway)?;
        if !(self.breakaway >= self.coulomb) {
            return Err(Error::OutOfRange(Param::CurveBreakaway));
        }
        non_negative(self.viscous, Param::CurveViscous)?;
        positive(self.stribeck_speed, Param::CurveStribeckSpeed)?;
        positive(self.exponent, Param::CurveExponent)?;
        Ok(())
    }

    /// `g(w)`, the friction level at speed `w` (per-unit torque, `mC <= g <= mS`).
    #[inline]
    pub fn level(&self, speed: F) -> F {
        let hump = self.breakaway - self.coulomb;
        if hump == F::ZERO {
            return self.coulomb;
        }
        let x = speed.abs() / self.stribeck_speed;
        let e = if self.exponent == F::from_f64(2.0) {
            x * x
        } else {
            x.powf(self.exponent)
        };
        if !(e <= F::from_f64(STRIBECK_CUTOFF)) {
            return self.coulomb;
        }
        self.coulomb + hump * (-e).exp()
    }

    /// `mf(w) = g(w) sign(w) + kv w` with `sign(0) = 0` (per-unit torque).
    #[inline]
    pub fn torque(&self, speed: F) -> F {
        self.torque_with_sign(speed, sign(speed))
    }

    /// `g(w) s + kv w` with a given sign factor `s` in `[-1, 1]`.
    #[inline]
    pub(crate) fn torque_with_sign(&self, speed: F, s: F) -> F {
        s * self.level(speed) + self.viscous * speed
    }
}

/// `sign(x)` with `sign(0) = 0`.
#[inline(always)]
pub(crate) fn sign<F: Real>(x: F) -> F {
    if x > F::ZERO {
        F::ONE
    } else if x < F::ZERO {
        -F::ONE
    } else {
        F::ZERO
    }
}

/// Parameters of [`FrictionFeedforward`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionFeedforwardParams<F> {
    /// The compensated friction curve (the plant's, or a deliberately wrong one).
    pub curve: FrictionCurve<F>,
    /// `wb`, the zero-speed band (per-unit speed, `>= 0`): inside `|w| < wb` the sign is replaced by
    /// the ramp `w/wb`; `0` is the plain sign with `sign(0) = 0`.
    pub zero_speed_band: F,
}

/// Model-based friction feedforward (Armstrong-Helouvry, Dupont, Canudas de Wit 1994): the torque
/// reference gets the friction the curve predicts at the speed `w` of a chosen source (the speed
/// reference, or the measured speed; [`crate::SpeedSource`]),
///
/// ```text
/// m_ff = g(w) s(w) + kv w,    s(w) = clamp(w / wb, -1, 1)  (wb > 0),   sign(w)  (wb = 0)
/// ```
///
/// The band keeps the compensation from chattering between `+g` and `-g` while the speed source
/// crosses zero (noise, reversal); inside it the compensation is partial, so a drive creeping
/// slower than `wb` is under-compensated by design. Stateless.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionFeedforward<F> {
    /// See [`FrictionFeedforwardParams::curve`].
    pub curve: FrictionCurve<F>,
    /// See [`FrictionFeedforwardParams::zero_speed_band`].
    pub zero_speed_band: F,
}

impl<F: Real> FrictionFeedforward<F> {
    /// Validated constructor.
    pub fn try_new(params: FrictionFeedforwardParams<F>) -> Result<Self, Error> {
        let s = Self {
            curve: params.curve,
            zero_speed_band: params.zero_speed_band,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> FrictionFeedforwardParams<F> {
        FrictionFeedforwardParams {
            curve: self.curve,
            zero_speed_band: self.zero_speed_band,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        self.curve.validate()?;
        non_negative(self.zero_speed_band, Param::ZeroSpeedBand)?;
        Ok(())
    }

    /// `m_ff` (per-unit torque) at the source speed `w` (per-unit speed).
    #[inline]
    pub fn update(&self, speed: F) -> F {
        let band = self.zero_speed_band;
        let s = if band > F::ZERO && speed.abs() < band {
            speed / band
        } else {
            sign(speed)
        };
        self.curve.torque_with_sign(speed, s)
    }
}
