//! `Dither`: sine and square values at known phases, the phase kept in `[0, 1)`, the frequency's
//! range.

use super::assert_close;
use crate::common::*;
use stiction_control::*;

fn dither<F: Real>(amplitude: f64, f: f64, waveform: DitherWaveform) -> Result<Dither<F>, Error> {
    Dither::try_new(DitherParams {
        amplitude: c(amplitude),
        cycles_per_sample: c(f),
        waveform,
    })
}

/// Eight samples per cycle (`f T = 1/8`, dyadic: the phase is exactly `k/8 mod 1`), two cycles:
/// `A sin(2 pi k/8)`. Tolerance 8 ulp of `A`: `2 pi` rounded to the type and the product with the
/// phase put the argument within 1 ulp-of-2-pi, libm's sine is within 1 ulp.
fn sine_at_known_phases<F: Real>() {
    let a = 0.5;
    let d = dither::<F>(a, 0.125, DitherWaveform::Sine).unwrap();
    let mut s = DitherState::<F>::default();
    let tol = 8.0 * F::EPSILON.to_f64();
    let h = 0.5f64.sqrt();
    let expected = [0.0, h, 1.0, h, 0.0, -h, -1.0, -h];
    for k in 0..16 {
        assert_eq!(s.phase.to_f64(), (k % 8) as f64 / 8.0, "phase k {k}");
        let v = d.update(&mut s).to_f64();
        assert_close(v, a * expected[k % 8], tol, a, &format!("k {k}"));
    }
    // sin(0) = 0 exactly: the dither starts without a jump.
    let mut s = DitherState::default();
    assert_eq!(d.update(&mut s).to_f64(), 0.0);
}

#[test]
fn sine_at_known_phases_f64() {
    sine_at_known_phases::<f64>();
}

#[test]
fn sine_at_known_phases_f32() {
    sine_at_known_phases::<f32>();
}

/// Square wave: `+A` for `phase < 1/2`, `-A` from 1/2 on (exact).
fn square<F: Real>() {
    let d = dither::<F>(0.25, 0.25, DitherWaveform::Square).unwrap();
    let mut s = DitherState::default();
    let v: Vec<f64> = (0..8).map(|_| d.update(&mut s).to_f64()).collect();
    assert_eq!(v, [0.25, 0.25, -0.25, -0.25, 0.25, 0.25, -0.25, -0.25]);
    // At the Nyquist frequency: alternating signs.
    let d = dither::<F>(0.25, 0.5, DitherWaveform::Square).unwrap();
    let mut s = DitherState::default();
    let v: Vec<f64> = (0..4).map(|_| d.update(&mut s).to_f64()).collect();
    assert_eq!(v, [0.25, -0.25, 0.25, -0.25]);
}

#[test]
fn square_f64() {
    square::<f64>();
}

#[test]
fn square_f32() {
    square::<f32>();
}

/// The phase stays in `[0, 1)` over a long run for frequencies that are not dyadic (the wrap
/// `next - 1` is exact, so rounding never leaves the interval), and a phase set from outside
/// returns within `ceil(phase)` samples.
fn phase_stays_in_unit_interval<F: Real>() {
    for f in [0.1, 0.5, 0.499_999_9, 1.0 / 3.0, 1e-6, 0.123_456_7] {
        let d = dither::<F>(1.0, f, DitherWaveform::Sine).unwrap();
        let mut s = DitherState::default();
        for k in 0..200_000 {
            let v = d.update(&mut s);
            let p = s.phase.to_f64();
            assert!((0.0..1.0).contains(&p), "f {f} k {k}: phase {p}");
            assert!(v.to_f64().abs() <= 1.0);
        }
    }
    let d = dither::<F>(1.0, 0.125, DitherWaveform::Square).unwrap();
    let mut s = DitherState { phase: c(3.25) };
    for _ in 0..3 {
        d.update(&mut s);
    }
    assert_eq!(s.phase.to_f64(), 0.625);
}

#[test]
fn phase_stays_in_unit_interval_f64() {
    phase_stays_in_unit_interval::<f64>();
}

#[test]
fn phase_stays_in_unit_interval_f32() {
    phase_stays_in_unit_interval::<f32>();
}

#[test]
fn dither_validation_errors() {
    use Param::*;
    let sine = DitherWaveform::Sine;
    for f in [0.0, -0.1, 0.5 + 1e-9, 1.0] {
        assert_eq!(
            dither::<f64>(0.1, f, sine),
            Err(Error::OutOfRange(DitherFrequency)),
            "{f}"
        );
    }
    // f32: the next float above 1/2.
    assert_eq!(
        dither::<f32>(0.1, f64::from(0.5f32.next_up()), sine),
        Err(Error::OutOfRange(DitherFrequency))
    );
    for f in [f64::NAN, f64::INFINITY] {
        assert_eq!(
            dither::<f64>(0.1, f, sine),
            Err(Error::NonFinite(DitherFrequency))
        );
    }
    assert_eq!(
        dither::<f64>(-0.1, 0.1, sine),
        Err(Error::Negative(DitherAmplitude))
    );
    assert_eq!(
        dither::<f64>(f64::NAN, 0.1, sine),
        Err(Error::NonFinite(DitherAmplitude))
    );
    assert!(dither::<f64>(0.0, 0.5, DitherWaveform::Square).is_ok());
    assert!(dither::<f32>(0.1, 0.5, sine).is_ok());
    assert_eq!(
        Error::OutOfRange(DitherFrequency).to_string(),
        "dither cycles_per_sample must be in (0, 0.5] cycles per sample (below Nyquist)"
    );
}
