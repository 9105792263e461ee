//! Validation errors: which coefficient, which constraint.

use core::fmt;

/// A coefficient of one of the components (named as the public field or parameter it validates).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Param {
    /// `PositionP::ka`
    Ka,
    /// `SpeedDifferentiator::tb_over_t`
    TbOverT,
    /// The number of coefficients of a [`crate::PositionFir`] (`1..=MAX_FIR_TAPS`).
    FirTaps,
    /// The coefficients of a [`crate::PositionFir`].
    FirCoefficients,
    /// `SpeedController::t_over_ti`
    TOverTi,
    /// `SpeedController::kw`
    Kw,
    /// `SpeedController::km`
    Km,
    /// `SpeedController::output_limit` (controller units; the former `torque_limit`)
    OutputLimit,
    /// `AntiWindup::BackCalculation::gain`
    AntiWindupGain,
    /// `Cascade::output_gain` (torque per controller unit)
    OutputGain,
    /// `DifferenceEstimator::tm_over_t`
    TmOverT,
    /// `FilteredDifferenceEstimator::pole`
    FilterPole,
    /// `FilteredDifferenceEstimator::gain`
    FilterGain,
    /// `Biquad::b` (numerator of the double derivative)
    BiquadB,
    /// `Biquad::a` (denominator of the double derivative)
    BiquadA,
    /// `Observer::n`
    ObserverN,
    /// `Observer::phi`
    ObserverPhi,
    /// `Observer::gamma`
    ObserverGamma,
    /// `Observer::c`
    ObserverC,
    /// `Observer::l`
    ObserverL,
    /// `Observer::out`
    ObserverOut,
    /// `Observer::out_u`
    ObserverOutU,
    /// `DisturbanceObserver::pole`
    DobPole,
    /// `DisturbanceObserver::gain`
    DobGain,
}

impl Param {
    /// The field name as written in the code (used in messages).
    pub const fn name(self) -> &'static str {
        match self {
            Param::Ka => "ka",
            Param::TbOverT => "tb_over_t",
            Param::FirTaps => "fir taps",
            Param::FirCoefficients => "fir coefficients",
            Param::TOverTi => "t_over_ti",
            Param::Kw => "kw",
            Param::Km => "km",
            Param::OutputLimit => "output_limit",
            Param::AntiWindupGain => "anti_windup gain",
            Param::OutputGain => "output_gain",
            Param::TmOverT => "tm_over_t",
            Param::FilterPole => "filtered difference pole",
            Param::FilterGain => "filtered difference gain",
            Param::BiquadB => "double derivative b",
            Param::BiquadA => "double derivative a",
            Param::ObserverN => "observer n",
            Param::ObserverPhi => "observer phi",
            Param::ObserverGamma => "observer gamma",
            Param::ObserverC => "observer c",
            Param::ObserverL => "observer l",
            Param::ObserverOut => "observer out",
            Param::ObserverOutU => "observer out_u",
            Param::DobPole => "disturbance observer pole",
            Param::DobGain => "disturbance observer gain",
        }
    }

    /// The admissible range, for [`Error::OutOfRange`] messages.
    const fn range(self) -> &'static str {
        match self {
            Param::AntiWindupGain => "must be in [0, 1]",
            Param::FilterPole | Param::DobPole => "must be in [0, 1)",
            Param::BiquadA => {
                "must place both poles strictly inside the unit circle (|a1| < 1 + a2, a2 < 1)"
            }
            Param::BiquadB => "must sum to 0 (no output for a constant position)",
            Param::ObserverN => "must be in 1..=4",
            Param::ObserverC => "must be nonzero with a finite squared norm",
            Param::FirTaps => "must be in 1..=8",
            Param::FirCoefficients => "must sum to 1 (unit gain for a constant speed)",
            Param::OutputGain => "must have a finite, nonzero reciprocal",
            _ => "is out of range",
        }
    }

    /// What it is inconsistent with, for [`Error::Inconsistent`] messages.
    const fn inconsistency(self) -> &'static str {
        match self {
            Param::Km => "must be 0 when the cascade has no acceleration estimator",
            Param::TOverTi => "must be 0 for the P speed controller (it has no integral)",
            _ => "is inconsistent with the rest of the configuration",
        }
    }
}

/// Why a set of coefficients was rejected. Each variant names the parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Error {
    /// NaN or infinite.
    NonFinite(Param),
    /// Must be `>= 0`.
    Negative(Param),
    /// Must be `> 0`.
    NotPositive(Param),
    /// Outside its admissible range (see the message).
    OutOfRange(Param),
    /// Inconsistent with the rest of the configuration: `km > 0` needs an acceleration estimator,
    /// `t_over_ti > 0` needs a speed-controller form with an integral.
    Inconsistent(Param),
}

impl Error {
    /// The parameter the error is about.
    pub const fn param(self) -> Param {
        match self {
            Error::NonFinite(p)
            | Error::Negative(p)
            | Error::NotPositive(p)
            | Error::OutOfRange(p)
            | Error::Inconsistent(p) => p,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite(p) => write!(f, "{} must be finite", p.name()),
            Error::Negative(p) => write!(f, "{} must be >= 0", p.name()),
            Error::NotPositive(p) => write!(f, "{} must be > 0", p.name()),
            Error::OutOfRange(p) => write!(f, "{} {}", p.name(), p.range()),
            Error::Inconsistent(p) => write!(f, "{} {}", p.name(), p.inconsistency()),
        }
    }
}

impl core::error::Error for Error {}

use crate::Real;

/// `x` finite.
pub(crate) fn finite<F: Real>(x: F, p: Param) -> Result<F, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::NonFinite(p))
    }
}

/// `x` finite and `>= 0`.
pub(crate) fn non_negative<F: Real>(x: F, p: Param) -> Result<F, Error> {
    let x = finite(x, p)?;
    if x >= F::ZERO {
        Ok(x)
    } else {
        Err(Error::Negative(p))
    }
}

/// `x` finite and `> 0`.
pub(crate) fn positive<F: Real>(x: F, p: Param) -> Result<F, Error> {
    let x = finite(x, p)?;
    if x > F::ZERO {
        Ok(x)
    } else {
        Err(Error::NotPositive(p))
    }
}

/// `x` finite and in `[0, 1)` (a stable, non-oscillating first-order pole).
pub(crate) fn unit_pole<F: Real>(x: F, p: Param) -> Result<F, Error> {
    let x = finite(x, p)?;
    if x >= F::ZERO && x < F::ONE {
        Ok(x)
    } else {
        Err(Error::OutOfRange(p))
    }
}
