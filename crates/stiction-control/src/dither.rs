//! Dither: a periodic torque added to the torque reference.

// `!(x > y)` is true for NaN, so each check written this way also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{finite, non_negative};
use crate::{Error, Param, Real};

/// Waveform of [`Dither`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum DitherWaveform {
    /// `A sin(2 pi phase)`.
    #[default]
    Sine,
    /// `+A` for `phase < 1/2`, `-A` otherwise.
    Square,
}

/// Parameters of [`Dither`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DitherParams<F> {
    /// `A`, amplitude (per-unit torque, `>= 0`).
    pub amplitude: F,
    /// `f T`, frequency in cycles per sample (`(0, 0.5]`: at most the Nyquist frequency).
    pub cycles_per_sample: F,
    /// Sine or square wave.
    pub waveform: DitherWaveform,
}

/// Dither, the classic baseline against stick-slip (Armstrong-Helouvry et al. 1994, sec. 5): a
/// periodic torque `md[k] = A w(phase[k])` added to the torque reference, `phase[0] = 0`,
/// `phase[k+1] = frac(phase[k] + f T)`. The phase is kept in `[0, 1)`, so the waveform does not lose
/// resolution with time in `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dither<F> {
    /// See [`DitherParams::amplitude`].
    pub amplitude: F,
    /// See [`DitherParams::cycles_per_sample`].
    pub cycles_per_sample: F,
    /// See [`DitherParams::waveform`].
    pub waveform: DitherWaveform,
}

/// State of [`Dither`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DitherState<F> {
    /// `phase[k]` in `[0, 1)` (cycles).
    pub phase: F,
}

impl<F: Real> Dither<F> {
    /// Validated constructor.
    pub fn try_new(params: DitherParams<F>) -> Result<Self, Error> {
        let s = Self {
            amplitude: params.amplitude,
            cycles_per_sample: params.cycles_per_sample,
            waveform: params.waveform,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> DitherParams<F> {
        DitherParams {
            amplitude: self.amplitude,
            cycles_per_sample: self.cycles_per_sample,
            waveform: self.waveform,
        }
    }

    /// Check the coefficients.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.amplitude, Param::DitherAmplitude)?;
        let f = finite(self.cycles_per_sample, Param::DitherFrequency)?;
        if !(f > F::ZERO && f <= F::from_f64(0.5)) {
            return Err(Error::OutOfRange(Param::DitherFrequency));
        }
        Ok(())
    }

    /// `md[k]` (per-unit torque); advances the phase.
    #[inline]
    pub fn update(&self, state: &mut DitherState<F>) -> F {
        let phase = state.phase;
        let value = match self.waveform {
            DitherWaveform::Sine => {
                self.amplitude * (F::from_f64(core::f64::consts::TAU) * phase).sin()
            }
            DitherWaveform::Square => {
                if phase < F::from_f64(0.5) {
                    self.amplitude
                } else {
                    -self.amplitude
                }
            }
        };
        let next = phase + self.cycles_per_sample;
        // A state set from outside may lie beyond [0, 1); one subtraction per sample brings it back
        // within a bounded number of samples, never a loop.
        state.phase = if next >= F::ONE { next - F::ONE } else { next };
        value
    }
}
