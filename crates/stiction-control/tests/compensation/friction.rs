//! `FrictionCurve` and `FrictionFeedforward`: hand-computed values, every validation error, f32
//! against f64.

use super::assert_close;
use crate::common::*;
use stiction_control::*;

fn curve<F: Real>(mc: f64, ms: f64, kv: f64, ws: f64, d: f64) -> Result<FrictionCurve<F>, Error> {
    FrictionCurve::try_new(FrictionCurveParams {
        coulomb: c(mc),
        breakaway: c(ms),
        viscous: c(kv),
        stribeck_speed: c(ws),
        exponent: c(d),
    })
}

fn feedforward<F: Real>(curve: FrictionCurve<F>, band: f64) -> FrictionFeedforward<F> {
    FrictionFeedforward::try_new(FrictionFeedforwardParams {
        curve,
        zero_speed_band: c(band),
    })
    .unwrap()
}

/// Static curves with dyadic parameters and speeds: every product and sum is exact, so the
/// values are compared with `==` in both types.
fn static_curves_exact<F: Real>() {
    let f = |x: F| x.to_f64();
    // Coulomb only (mS = mC, kv = 0): +-mC at any nonzero speed, sign(0) = 0.
    let coulomb = curve::<F>(0.0625, 0.0625, 0.0, 0.5, 2.0).unwrap();
    assert_eq!(f(coulomb.torque(c(0.5))), 0.0625);
    assert_eq!(f(coulomb.torque(c(-3.0))), -0.0625);
    assert_eq!(f(coulomb.torque(c(1e-30))), 0.0625);
    assert_eq!(f(coulomb.torque(F::ZERO)), 0.0);
    assert_eq!(f(coulomb.torque(-F::ZERO)), 0.0);
    // The level of a curve without the hump is mC at every speed (no exponential evaluated).
    assert_eq!(f(coulomb.level(F::ZERO)), 0.0625);
    assert_eq!(f(coulomb.level(c(7.0))), 0.0625);
    // Coulomb + viscous, kv = 1/8: mC sign(w) + kv w.
    let viscous = curve::<F>(0.0625, 0.0625, 0.125, 0.5, 2.0).unwrap();
    assert_eq!(f(viscous.torque(c(0.5))), 0.0625 + 0.0625);
    assert_eq!(f(viscous.torque(c(-0.25))), -0.0625 - 0.03125);
    assert_eq!(f(viscous.torque(F::ZERO)), 0.0);
    // At zero speed the Stribeck level is the breakaway torque: mC + (mS - mC) exp(0) = mS.
    let stribeck = curve::<F>(0.0625, 0.125, 0.125, 0.5, 2.0).unwrap();
    assert_eq!(f(stribeck.level(F::ZERO)), 0.125);
    assert_eq!(f(stribeck.torque(F::ZERO)), 0.0);
    // Beyond (|w|/wS)^d > 50 the hump is dropped: exactly mC (w = 4: (4/0.5)^2 = 64).
    assert_eq!(f(stribeck.level(c(4.0))), 0.0625);
    assert_eq!(f(stribeck.torque(c(-4.0))), -0.0625 - 0.5);
}

#[test]
fn static_curves_exact_f64() {
    static_curves_exact::<f64>();
}

#[test]
fn static_curves_exact_f32() {
    static_curves_exact::<f32>();
}

/// Stribeck values against `mC + (mS - mC) exp(-e)` with the exponent `e = (|w|/wS)^d` an exact
/// small number: only the exponential (and for d != 2 the power) rounds. Tolerance 16 ulp of
/// the result: libm's exp and pow are within 1 ulp, and an error of 1 ulp in `e <= 8` becomes
/// `e` ulp in `exp(-e)`.
fn stribeck_values<F: Real>() {
    let (mc, ms, kv) = (0.0625, 0.125, 0.125);
    let hump = ms - mc;
    let tol = 16.0 * F::EPSILON.to_f64();
    let check = |d: f64, ws: f64, w: f64, e: f64| {
        let cv = curve::<F>(mc, ms, kv, ws, d).unwrap();
        let level = mc + hump * (-e).exp();
        let what = format!("d = {d} wS = {ws} w = {w}");
        assert_close(cv.level(c(w)).to_f64(), level, tol, level, &what);
        let torque = w.signum() * level + kv * w;
        assert_close(cv.torque(c(w)).to_f64(), torque, tol, torque.abs(), &what);
    };
    // d = 2 (the Gaussian curve, computed as x * x): x = 1, 2, 1/4.
    check(2.0, 0.5, 0.5, 1.0);
    check(2.0, 0.5, -1.0, 4.0);
    check(2.0, 0.5, 0.125, 0.0625);
    // d = 1.5 (through powf): x = 4 gives e = 8, x = 1/4 gives e = 1/8.
    check(1.5, 0.125, 0.5, 8.0);
    check(1.5, 0.125, -0.03125, 0.125);
    // d = 0.5: x = 4 gives e = 2; d = 1: e = x.
    check(0.5, 0.125, 0.5, 2.0);
    check(1.0, 0.25, -0.75, 3.0);
}

#[test]
fn stribeck_values_f64() {
    stribeck_values::<f64>();
}

#[test]
fn stribeck_values_f32() {
    stribeck_values::<f32>();
}

/// The zero-speed band: `s(w) = w / wb` inside `|w| < wb`, the sign outside and at the edge,
/// `s(0) = 0`; `wb = 0` is the plain sign. Dyadic numbers, exact in both types.
fn zero_speed_band<F: Real>() {
    let f = |x: F| x.to_f64();
    let cv = curve::<F>(0.0625, 0.0625, 0.125, 0.5, 2.0).unwrap();
    let ff = feedforward(cv, 0.25);
    // w = wb/2: half of mC, plus the whole viscous part.
    assert_eq!(f(ff.update(c(0.125))), 0.5 * 0.0625 + 0.125 * 0.125);
    assert_eq!(f(ff.update(c(-0.125))), -(0.5 * 0.0625 + 0.125 * 0.125));
    assert_eq!(f(ff.update(c(0.0625))), 0.25 * 0.0625 + 0.125 * 0.0625);
    // At and beyond the edge: the full level.
    assert_eq!(f(ff.update(c(0.25))), 0.0625 + 0.125 * 0.25);
    assert_eq!(f(ff.update(c(-1.0))), -0.0625 - 0.125);
    assert_eq!(f(ff.update(F::ZERO)), 0.0);
    // Without a band the smallest speed gets the full level (and the curve's torque exactly).
    let plain = feedforward(cv, 0.0);
    assert_eq!(
        f(plain.update(c(2.0f64.powi(-20)))),
        0.0625 + 0.125 * 2.0f64.powi(-20)
    );
    assert_eq!(f(plain.update(F::ZERO)), 0.0);
    for w in [0.5, -0.25, 1e-3, 0.0] {
        assert_eq!(plain.update(c(w)), cv.torque(c(w)));
    }
    // With the Stribeck hump the ramp multiplies the level at that speed: (w/wb) g(w) + kv w,
    // here g(1/8) = mC + (mS - mC) exp(-1/16) (wS = 1/2); tolerance as for the curve's values.
    let stribeck = curve::<F>(0.0625, 0.125, 0.125, 0.5, 2.0).unwrap();
    let ff = feedforward(stribeck, 0.25);
    let level = 0.0625 + 0.0625 * (-0.0625f64).exp();
    let expected = 0.5 * level + 0.125 * 0.125;
    let tol = 16.0 * F::EPSILON.to_f64();
    assert_close(
        ff.update(c(0.125)).to_f64(),
        expected,
        tol,
        expected,
        "band, Stribeck",
    );
}

#[test]
fn zero_speed_band_f64() {
    zero_speed_band::<f64>();
}

#[test]
fn zero_speed_band_f32() {
    zero_speed_band::<f32>();
}

/// Non-finite speeds reach the torque (never replaced by a finite value).
#[test]
fn curve_passes_non_finite_speed() {
    let cv = default_curve::<f64>(2.0);
    assert!(cv.torque(f64::NAN).is_nan());
    assert_eq!(cv.torque(f64::INFINITY), f64::INFINITY);
    let no_viscous = curve::<f64>(0.07, 0.07, 0.0, 1e-3, 2.0).unwrap();
    assert!(no_viscous.torque(f64::NAN).is_nan());
    let ff = feedforward(cv, 1e-3);
    assert!(ff.update(f64::NAN).is_nan());
}

/// Every parameter's validation, with the error naming it.
#[test]
fn curve_validation_errors() {
    let nan = f64::NAN;
    use Param::*;
    // (mC, mS, kv, wS, d) and the error.
    let cases: [([f64; 5], Error); 15] = [
        ([nan, 0.1, 0.01, 1e-3, 2.0], Error::NonFinite(CurveCoulomb)),
        (
            [f64::INFINITY, 0.1, 0.01, 1e-3, 2.0],
            Error::NonFinite(CurveCoulomb),
        ),
        ([-0.01, 0.1, 0.01, 1e-3, 2.0], Error::Negative(CurveCoulomb)),
        (
            [0.07, nan, 0.01, 1e-3, 2.0],
            Error::NonFinite(CurveBreakaway),
        ),
        (
            [0.07, 0.05, 0.01, 1e-3, 2.0],
            Error::OutOfRange(CurveBreakaway),
        ),
        ([0.07, 0.1, nan, 1e-3, 2.0], Error::NonFinite(CurveViscous)),
        ([0.07, 0.1, -1e-3, 1e-3, 2.0], Error::Negative(CurveViscous)),
        (
            [0.07, 0.1, 0.01, nan, 2.0],
            Error::NonFinite(CurveStribeckSpeed),
        ),
        (
            [0.07, 0.1, 0.01, 0.0, 2.0],
            Error::NotPositive(CurveStribeckSpeed),
        ),
        (
            [0.07, 0.1, 0.01, -1e-3, 2.0],
            Error::NotPositive(CurveStribeckSpeed),
        ),
        (
            [0.07, 0.1, 0.01, 1e-3, nan],
            Error::NonFinite(CurveExponent),
        ),
        (
            [0.07, 0.1, 0.01, 1e-3, 0.0],
            Error::NotPositive(CurveExponent),
        ),
        (
            [0.07, 0.1, 0.01, 1e-3, -2.0],
            Error::NotPositive(CurveExponent),
        ),
        // The Stribeck speed and exponent are checked even without a hump.
        (
            [0.07, 0.07, 0.01, 0.0, 2.0],
            Error::NotPositive(CurveStribeckSpeed),
        ),
        (
            [0.07, 0.07, 0.01, 1e-3, nan],
            Error::NonFinite(CurveExponent),
        ),
    ];
    for ([mc, ms, kv, ws, d], err) in cases {
        assert_eq!(
            curve::<f64>(mc, ms, kv, ws, d),
            Err(err),
            "{mc} {ms} {kv} {ws} {d}"
        );
        assert_eq!(
            curve::<f32>(mc, ms, kv, ws, d),
            Err(err),
            "{mc} {ms} {kv} {ws} {d} f32"
        );
    }
    // The limits themselves are valid: mC = 0, mS = mC, kv = 0.
    assert!(curve::<f64>(0.0, 0.0, 0.0, 1e-3, 2.0).is_ok());
    assert!(curve::<f64>(0.07, 0.07, 0.0, 1e-3, 2.0).is_ok());
    assert_eq!(
        Error::OutOfRange(CurveBreakaway).to_string(),
        "friction curve breakaway must be >= the Coulomb torque"
    );

    let cv = default_curve::<f64>(2.0);
    let band = |b: f64| {
        FrictionFeedforward::try_new(FrictionFeedforwardParams {
            curve: cv,
            zero_speed_band: b,
        })
    };
    assert_eq!(band(nan), Err(Error::NonFinite(ZeroSpeedBand)));
    assert_eq!(band(-1e-4), Err(Error::Negative(ZeroSpeedBand)));
    assert!(band(0.0).is_ok());
    // The feedforward re-validates its curve (built past the constructor).
    let bad = FrictionFeedforward::try_new(FrictionFeedforwardParams {
        curve: FrictionCurve {
            breakaway: 0.01,
            ..cv
        },
        zero_speed_band: 0.0,
    });
    assert_eq!(bad, Err(Error::OutOfRange(CurveBreakaway)));
}

/// f32 against f64 on the default curve (d = 2 and d = 1.5) and with the zero-speed band, over
/// speeds representable in f32 (so both see the same speed). Tolerance 1e-6 of `mS + kv |w|`:
/// the f32 rounding of the parameters (6e-8 each) is amplified by the cancellation in
/// `mS - mC` (0.17 / 0.03, about 6x) and, through the exponent, by at most
/// `(2 d + 1) max(e exp(-e)) < 2`; together about 10 f32 ulps, 1e-6 leaves a margin above that.
#[test]
fn f32_agrees_with_f64() {
    let mut worst: f64 = 0.0;
    for d in [2.0, 1.5] {
        let c64 = default_curve::<f64>(d);
        let c32 = default_curve::<f32>(d);
        let (f64ff, f32ff) = (feedforward(c64, 2e-4), feedforward(c32, 2e-4));
        for i in -400i32..=400 {
            // |w| up to 4 wS (the hump is gone beyond) and a few sliding speeds.
            let w32 = i as f32 * 1e-5 + if i.abs() > 390 { i as f32 * 1e-3 } else { 0.0 };
            let w = w32 as f64;
            let scale = BREAKAWAY + VISCOUS * w.abs();
            for (a, b) in [
                (c32.torque(w32) as f64, c64.torque(w)),
                (c32.level(w32) as f64, c64.level(w)),
                (f32ff.update(w32) as f64, f64ff.update(w)),
            ] {
                worst = worst.max((a - b).abs() / scale);
                assert_close(a, b, 1e-6, scale, &format!("d = {d} w = {w}"));
            }
        }
    }
    eprintln!("friction curve f32 vs f64: worst {worst:e} of mS + kv|w|");
}
