//! `LugreObserver`: the exact bristle step against a hand computation, convergence to the curve at
//! the rate `a = sigma0 |w| / g(w)`, boundedness at a stiffness where explicit Euler diverges,
//! `w = 0`, and an independent RK4 integration of the bristle equation.

use super::assert_close;
use crate::common::*;
use stiction_control::*;

fn observer(sigma0: f64, sigma1: f64, t: f64) -> LugreObserver<f64> {
    LugreObserver::try_new(LugreObserverParams {
        curve: default_curve(2.0),
        sigma0,
        sigma1,
        sample_time: t,
    })
    .unwrap()
}

/// `g(w)` of the default curve, written out.
fn g(w: f64) -> f64 {
    COULOMB + (BREAKAWAY - COULOMB) * (-(w / STRIBECK_SPEED).powi(2)).exp()
}

/// Two steps at `w = 2e-3` from `z = 0`, `sigma0 = 1e3`, `sigma1 = 2`, `T = 1 ms`, by hand:
/// `g = 0.07 + 0.03 exp(-4) = 0.0705494692`, `a = sigma0 |w| / g = 28.3489022 /s`,
/// `exp(-a T) = 0.972049158`, `zs = g / sigma0 = 7.05494692e-5`, `z1 = zs (1 - exp(-aT))
/// = 1.97191710e-6`, `z2 = zs + exp(-aT)(z1 - zs) = 3.88871745e-6`; `mf = sigma0 z +
/// sigma1 (w - a z) + sigma2 w = 5.88011373e-3, 7.68823571e-3`. Then two steps back at
/// `w = -2e-3` (same `a`, `zs` negated). Tolerance 1e-13 relative: a few roundings, the
/// exponentials of libm and std within 1 ulp.
#[test]
fn two_steps_by_hand() {
    let o = observer(1e3, 2.0, 1e-3);
    let mut s = LugreObserverState::default();
    let hand_z = [1.971917096715185e-6, 3.888717449360596e-6];
    let hand_mf = [0.005880113726965835, 0.007688235708233722];
    for k in 0..2 {
        let out = o.update(&mut s, 2e-3);
        assert_close(out.z, hand_z[k], 1e-13, hand_z[k], "z");
        assert_close(out.friction, hand_mf[k], 1e-13, hand_mf[k], "mf");
        assert_eq!(s.z, out.z);
    }
    // The same from the formulas, also for the reversal.
    let (w, t, sigma0, sigma1) = (2e-3, 1e-3, 1e3, 2.0);
    let a = sigma0 * w / g(w);
    let e = (-a * t).exp();
    let zs = g(w) / sigma0;
    assert_close(a, 28.348902176362436, 1e-14, a, "a");
    let mut z = hand_z[1];
    for _ in 0..2 {
        z = -zs + e * (z + zs);
        let out = o.update(&mut s, -w);
        assert_close(out.z, z, 1e-13, zs, "z after reversal");
        let rate = -w - a * z;
        assert_close(out.z_rate, rate, 1e-12, w, "dz/dt");
        let mf = sigma0 * z + sigma1 * rate + VISCOUS * -w;
        assert_close(out.friction, mf, 1e-12, g(w), "mf after reversal");
    }
}

/// At constant speed the deviation from the steady deflection shrinks by exactly `exp(-a T)` per
/// sample and the estimate converges to `g(w) sign(w) + sigma2 w`. Ratio tolerance 1e-9: while
/// the new deviation exceeds `1e-6 |zs|` the rounding of `z` (1e-16 |zs|) is at most 1e-10 of it;
/// final estimate to 1e-12 of `g` after `exp(-a T k) < 1e-16`.
#[test]
fn converges_to_the_curve_at_rate_a() {
    for (sigma0, w) in [
        (1e3, 1e-4),
        (1e3, 1e-3),
        (1e3, -2e-3),
        (1e4, 5e-3),
        (1e4, -0.1),
        (1e5, 0.01),
    ] {
        let o = observer(sigma0, 200.0, 1e-3);
        let a = sigma0 * w.abs() / g(w);
        let e = (-a * 1e-3).exp();
        let zs = w.signum() * g(w) / sigma0;
        let mut s = LugreObserverState { z: -zs };
        let mut dev = s.z - zs;
        let samples = (40.0 / (a * 1e-3)).ceil() as usize;
        let mut out = LugreObserverOutput::default();
        for _ in 0..samples {
            out = o.update(&mut s, w);
            let next = out.z - zs;
            if (e * dev).abs() > 1e-6 * zs.abs() {
                assert_close(
                    next / dev,
                    e,
                    1e-9,
                    1.0,
                    &format!("rate, sigma0 {sigma0} w {w}"),
                );
            }
            dev = next;
        }
        let curve = w.signum() * g(w) + VISCOUS * w;
        assert_close(
            out.friction,
            curve,
            1e-12,
            g(w),
            &format!("sigma0 {sigma0} w {w}"),
        );
        assert!(out.z_rate.abs() <= 1e-12 * w.abs(), "{:e}", out.z_rate);
    }
}

/// The plant's stiffness `sigma0 = 1e5` at `T = 1 ms`: `a T` reaches 1.4e4 at `w = 0.01`, where
/// explicit Euler (`z += T (w - a z)`, factor `1 - a T` per sample) diverges at once. The exact
/// step is a convex combination of `z[k-1]` and `zs`, so `|z| <= mS / sigma0`, and
/// `dz/dt = -a exp(-a T) (z[k-1] - zs)` gives `|dz/dt| <= (1 + mS/mC) |w|`, so
/// `|mf| <= mS + (sigma1 (1 + mS/mC) + sigma2) |w|` for any speed sequence (to rounding, 1e-12
/// relative).
#[test]
fn stiff_observer_stays_bounded() {
    let d = DRIVE;
    let o = lugre::<f64>(d);
    let mut s = LugreObserverState::default();
    let mut seed = 0x1234_5678_9abc_def0u64;
    let zmax = BREAKAWAY / o.sigma0;
    for k in 0..20_000 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let r = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        // A slow sine through zero, with random speeds and exact zeros mixed in.
        let w = match k % 4 {
            0 => 0.02 * (k as f64 * 1e-3).sin(),
            1 => 2.0 * r,
            2 => 1e-4 * r,
            _ => 0.0,
        };
        let out = o.update(&mut s, w);
        assert!(out.z.abs() <= zmax * (1.0 + 1e-12), "k {k}: z {:e}", out.z);
        let bound = BREAKAWAY + (o.sigma1 * (1.0 + BREAKAWAY / COULOMB) + VISCOUS) * w.abs();
        assert!(
            out.friction.abs() <= bound * (1.0 + 1e-12),
            "k {k}: mf {:e}",
            out.friction
        );
    }
    // Contrast: explicit Euler leaves every bound within a few samples at w = 0.01.
    let w = 0.01;
    let a = o.sigma0 * w / g(w);
    let mut z = 0.0;
    let mut steps = 0;
    while z.abs() <= 1e3 * zmax {
        z += d.t * (w - a * z);
        steps += 1;
        assert!(
            steps < 10,
            "explicit Euler stayed bounded: a T = {}",
            a * d.t
        );
    }
}

/// At `w = 0` (also `-0`) the deflection is kept bit for bit, `dz/dt = 0` and `mf = sigma0 z`.
#[test]
fn zero_speed_keeps_z() {
    let o = lugre::<f64>(DRIVE);
    for w in [0.0, -0.0] {
        let z = 6.5e-7;
        let mut s = LugreObserverState { z };
        let out = o.update(&mut s, w);
        assert_eq!(s.z.to_bits(), z.to_bits());
        assert_eq!(out.z.to_bits(), z.to_bits());
        assert_eq!(out.z_rate, 0.0);
        assert_eq!(out.friction, o.sigma0 * z);
    }
    // f32 too.
    let o = lugre::<f32>(DRIVE);
    let mut s = LugreObserverState { z: 6.5e-7f32 };
    o.update(&mut s, 0.0);
    assert_eq!(s.z, 6.5e-7f32);
}

/// `z(T)` of `dz/dt = w - sigma0 |w| z / g(w)` with `w` held, by classical RK4 with `a h <= 0.01`:
/// global error about `(a h)^4 / 120 < 1e-10` of the deviation.
fn rk4_bristle(sigma0: f64, w: f64, z0: f64, t: f64) -> f64 {
    let f = |z: f64| w - sigma0 * w.abs() * z / g(w);
    let a = sigma0 * w.abs() / g(w);
    let n = ((a * t / 0.01).ceil() as usize).max(1000);
    let h = t / n as f64;
    let mut z = z0;
    for _ in 0..n {
        let k1 = f(z);
        let k2 = f(z + h / 2.0 * k1);
        let k3 = f(z + h / 2.0 * k2);
        let k4 = f(z + h * k3);
        z += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    z
}

/// The discrete step equals an independent fine-step RK4 integration over one sample with the
/// speed held, from deflections on both sides of `zs`, in the non-stiff and the stiff regime
/// (`a T` from 1e-3 to 700). Tolerance 1e-9 of `max(|zs|, |z0|)`: RK4's error (above) and the
/// rounding of up to 7e4 steps (1e-11).
#[test]
fn step_matches_rk4() {
    let t = 1e-3;
    let mut worst: f64 = 0.0;
    for sigma0 in [1e3, 1e5] {
        let o = observer(sigma0, 0.0, t);
        for w in [1e-4f64, 1e-3, 2.5e-3, -5e-3, 0.01, -0.5] {
            let zs = w.signum() * g(w) / sigma0;
            for z0 in [0.0, zs, -zs, 0.5 * zs, 3.0 * zs, 1e-6] {
                let exact = rk4_bristle(sigma0, w, z0, t);
                let mut s = LugreObserverState { z: z0 };
                let out = o.update(&mut s, w);
                let scale = zs.abs().max(z0.abs());
                worst = worst.max((out.z - exact).abs() / scale);
                let what = format!("sigma0 {sigma0} w {w} z0 {z0:e}");
                assert_close(out.z, exact, 1e-9, scale, &what);
            }
        }
    }
    eprintln!("LuGre step vs RK4: worst {worst:e} of max(|zs|, |z0|)");
}

#[test]
fn lugre_validation_errors() {
    let cv = default_curve::<f64>(2.0);
    let make = |curve: FrictionCurve<f64>, sigma0: f64, sigma1: f64, t: f64| {
        LugreObserver::try_new(LugreObserverParams {
            curve,
            sigma0,
            sigma1,
            sample_time: t,
        })
    };
    let zero_coulomb = FrictionCurve::try_new(FrictionCurveParams {
        coulomb: 0.0,
        ..cv.params()
    })
    .unwrap();
    use Param::*;
    // g(w) divides: the Coulomb torque must be > 0.
    assert_eq!(
        make(zero_coulomb, 1e5, 1.0, 1e-3),
        Err(Error::OutOfRange(CurveCoulomb))
    );
    assert_eq!(
        make(cv, 0.0, 1.0, 1e-3),
        Err(Error::NotPositive(LugreSigma0))
    );
    assert_eq!(
        make(cv, f64::NAN, 1.0, 1e-3),
        Err(Error::NonFinite(LugreSigma0))
    );
    assert_eq!(make(cv, 1e5, -1.0, 1e-3), Err(Error::Negative(LugreSigma1)));
    assert_eq!(make(cv, 1e5, 1.0, 0.0), Err(Error::NotPositive(SampleTime)));
    assert_eq!(
        make(cv, 1e5, 1.0, f64::INFINITY),
        Err(Error::NonFinite(SampleTime))
    );
    let bad_curve = FrictionCurve {
        exponent: -1.0,
        ..cv
    };
    assert_eq!(
        make(bad_curve, 1e5, 1.0, 1e-3),
        Err(Error::NotPositive(CurveExponent))
    );
    assert!(make(cv, 1e5, 0.0, 1e-3).is_ok());
}
