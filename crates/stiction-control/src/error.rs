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
    /// `FrictionCurve::coulomb`
    CurveCoulomb,
    /// `FrictionCurve::breakaway`
    CurveBreakaway,
    /// `FrictionCurve::viscous`
    CurveViscous,
    /// `FrictionCurve::stribeck_speed`
    CurveStribeckSpeed,
    /// `FrictionCurve::exponent`
    CurveExponent,
    /// `FrictionFeedforward::zero_speed_band`
    ZeroSpeedBand,
    /// `LugreObserver::sigma0`
    LugreSigma0,
    /// `LugreObserver::sigma1`
    LugreSigma1,
    /// the sampling time `T` of a compensation (s)
    SampleTime,
    /// `ReferenceFeedforward::speed_gain`
    SpeedFeedforwardGain,
    /// `ReferenceFeedforward::acceleration_gain`
    AccelerationFeedforwardGain,
    /// `Dither::amplitude`
    DitherAmplitude,
    /// `Dither::cycles_per_sample`
    DitherFrequency,
    /// the target band of a hunting measure (`IntegratorFreeze::band`, `Knock::band`)
    HuntingBand,
    /// `Knock::zone`
    KnockZone,
    /// `Knock::tm_tb`
    KnockInertia,
    /// `Knock::current_lag`
    KnockCurrentLag,
    /// `Knock::max_amplitude`
    KnockMaxAmplitude,
    /// `Knock::max_pulse_samples`
    KnockMaxPulseSamples,
    /// `Knock::rest_samples`
    KnockRestSamples,
    /// `Knock::rest_speed`
    KnockRestSpeed,
    /// CompensatedCascade::hunting (a hunting measure)
    HuntingMeasure,
    /// `ReferenceFeedforward::position_reference` against the cascade's mode
    ReferenceKind,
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
            Param::CurveCoulomb => "friction curve coulomb",
            Param::CurveBreakaway => "friction curve breakaway",
            Param::CurveViscous => "friction curve viscous",
            Param::CurveStribeckSpeed => "friction curve stribeck_speed",
            Param::CurveExponent => "friction curve exponent",
            Param::ZeroSpeedBand => "zero_speed_band",
            Param::LugreSigma0 => "lugre sigma0",
            Param::LugreSigma1 => "lugre sigma1",
            Param::SampleTime => "sample_time",
            Param::SpeedFeedforwardGain => "speed feedforward gain",
            Param::AccelerationFeedforwardGain => "acceleration feedforward gain",
            Param::DitherAmplitude => "dither amplitude",
            Param::DitherFrequency => "dither cycles_per_sample",
            Param::HuntingBand => "hunting band",
            Param::KnockZone => "knock zone",
            Param::KnockInertia => "knock tm_tb",
            Param::KnockCurrentLag => "knock current_lag",
            Param::KnockMaxAmplitude => "knock max_amplitude",
            Param::KnockMaxPulseSamples => "knock max_pulse_samples",
            Param::KnockRestSamples => "knock rest_samples",
            Param::KnockRestSpeed => "knock rest_speed",
            Param::HuntingMeasure => "hunting measure",
            Param::ReferenceKind => "reference feedforward position_reference",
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
            Param::CurveBreakaway => "must be >= the Coulomb torque",
            Param::CurveCoulomb => "must be > 0 for the LuGre observer (g(w) > 0)",
            Param::DitherFrequency => "must be in (0, 0.5] cycles per sample (below Nyquist)",
            Param::KnockZone => "must be > the hunting band",
            Param::KnockMaxAmplitude => "must be > the breakaway torque",
            Param::KnockMaxPulseSamples | Param::KnockRestSamples => "must be in 1..=1000",
            _ => "is out of range",
        }
    }

    /// What it is inconsistent with, for [`Error::Inconsistent`] messages.
    const fn inconsistency(self) -> &'static str {
        match self {
            Param::Km => "must be 0 when the cascade has no acceleration estimator",
            Param::TOverTi => "must be 0 for the P speed controller (it has no integral)",
            Param::HuntingMeasure => "needs position mode and a speed controller with an integral",
            Param::SpeedFeedforwardGain => "must be 0 in speed mode (the reference is the speed)",
            Param::ReferenceKind => "must match the cascade's mode (true in position mode)",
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
