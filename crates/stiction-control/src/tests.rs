//! Unit tests: every formula against a hand computation, and every validation error.
//!
//! All inputs and coefficients are dyadic rationals, so both `f32` and `f64` compute them without
//! rounding: the hand-computed values are compared with `==` (a wrong formula cannot hide in a
//! tolerance).

use crate::*;

fn f<F: Real>(x: f64) -> F {
    F::from_f64(x)
}

macro_rules! both {
    ($name:ident, $body:ident) => {
        mod $name {
            #[test]
            fn f32() {
                super::$body::<f32>();
            }
            #[test]
            fn f64() {
                super::$body::<f64>();
            }
        }
    };
}

fn controller<F: Real>(
    form: SpeedControllerForm,
    t_over_ti: f64,
    kw: f64,
    km: f64,
    limit: Option<f64>,
    anti_windup: AntiWindup<F>,
) -> SpeedController<F> {
    SpeedController::try_new(SpeedControllerParams {
        form,
        t_over_ti: f(t_over_ti),
        kw: f(kw),
        km: f(km),
        output_limit: limit.map(f),
        anti_windup,
    })
    .unwrap()
}

fn sc_input<F: Real>(wr: f64, wm: f64, mae: f64, m2e: f64) -> SpeedControllerInput<F> {
    SpeedControllerInput {
        speed_ref: f(wr),
        speed_meas: f(wm),
        accel_torque: f(mae),
        disturbance: f(m2e),
        ..Default::default()
    }
}

fn fir<F: Real>(c: &[f64]) -> Result<PositionFir<F>, Error> {
    let mut taps = [F::ZERO; 16];
    for (t, &x) in taps.iter_mut().zip(c) {
        *t = f(x);
    }
    PositionFir::try_new(PositionFirParams {
        coefficients: &taps[..c.len()],
    })
}

fn differentiator<F: Real>(tb_over_t: f64, c: Option<&[f64]>) -> SpeedDifferentiator<F> {
    SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
        tb_over_t: f(tb_over_t),
        fir: c.map(|c| fir(c).unwrap()),
    })
    .unwrap()
}

fn position_p<F: Real>() {
    let p = PositionP::try_new(PositionPParams { ka: f::<F>(2.5) }).unwrap();
    let mut s = PositionPState;
    let step = |s: &mut PositionPState, r: f64, a: f64| {
        p.update(
            s,
            PositionPInput {
                reference: f(r),
                position: f(a),
            },
        )
    };
    assert_eq!(step(&mut s, 0.75, 0.25), f(1.25));
    assert_eq!(step(&mut s, 0.25, 0.75), f(-1.25));
    assert_eq!(p.params(), PositionPParams { ka: f(2.5) });
}
both!(position_p_hand, position_p);

fn difference_eq1<F: Real>() {
    let d = differentiator::<F>(1000.0, None);
    let mut s = SpeedDifferentiatorState::default();
    // am[-1] = am[0]: the first speed is 0 even at a nonzero position.
    let out: [F; 4] = [1.0, 1.0, 1.5, 1.25].map(|a| d.update(&mut s, f(a)));
    assert_eq!(out, [0.0, 0.0, 500.0, -250.0].map(f::<F>));
    assert!(s.primed);
    assert_eq!(s.previous, f(1.25));
    assert_eq!(d.state_len(), 0);
}
both!(difference_eq1_hand, difference_eq1);

fn fir_speed<F: Real>() {
    // c = [0.5, 0.5], TB/T = 1000, am = 1, 1, 1.5, 1.25, 1.25; am[-i] = am[0] = 1:
    // af[k] = 0.5 am[k] + 0.5 am[k-1]: af[-1] = 1, then 1, 1, 0.5*1.5 + 0.5*1 = 1.25,
    // 0.5*1.25 + 0.5*1.5 = 1.375, 0.5*1.25 + 0.5*1.25 = 1.25;
    // wm = 1000 (af[k] - af[k-1]) = 0, 0, 250, 125, -125.
    let d = differentiator::<F>(1000.0, Some(&[0.5, 0.5]));
    assert_eq!(d.state_len(), 1);
    let mut s = SpeedDifferentiatorState::default();
    let out: [F; 5] = [1.0, 1.0, 1.5, 1.25, 1.25].map(|a| d.update(&mut s, f(a)));
    assert_eq!(out, [0.0, 0.0, 250.0, 125.0, -125.0].map(f::<F>));
    // State: the previous position and the last difference am[4] - am[3] = 0.
    assert_eq!((s.previous, s.history[0]), (f(1.25), f(0.0)));

    // c = [0.25, 0.5, 0.25], TB/T = 4, a unit position step at k = 1 from am[0] = 0:
    // af = 0 (k = 0), 0.25, 0.25 + 0.5 = 0.75, 1, 1; wm = 4 (af[k] - af[k-1]) = 0, 1, 2, 1, 0.
    let d = differentiator::<F>(4.0, Some(&[0.25, 0.5, 0.25]));
    assert_eq!(d.state_len(), 2);
    let mut s = SpeedDifferentiatorState::default();
    let out: [F; 5] = [0.0, 1.0, 1.0, 1.0, 1.0].map(|a| d.update(&mut s, f(a)));
    assert_eq!(out, [0.0, 1.0, 2.0, 1.0, 0.0].map(f::<F>));

    // The first position primes the history at any offset: a constant position measures 0, and a
    // ramp of 0.125 per sample from am[0] = 3 measures 4 * 0.125 * (0.25, 0.75, 1, 1, ...).
    let mut s = SpeedDifferentiatorState::default();
    let out: [F; 5] = [3.0, 3.125, 3.25, 3.375, 3.5].map(|a| d.update(&mut s, f(a)));
    assert_eq!(out, [0.0, 0.125, 0.375, 0.5, 0.5].map(f::<F>));
    assert_eq!(
        (s.history[0], s.history[1]),
        (f(0.125), f(0.125)),
        "differences am[k-1] - am[k-2], am[k-2] - am[k-3]"
    );

    // One tap [1] is eq. (1), bit for bit.
    let one = differentiator::<F>(1000.0, Some(&[1.0]));
    let plain = differentiator::<F>(1000.0, None);
    let (mut s1, mut s2) = Default::default();
    for a in [0.3, 0.31, 0.2999, -7.0, 1e-9] {
        assert_eq!(one.update(&mut s1, f(a)), plain.update(&mut s2, f(a)));
    }
}
both!(fir_speed_hand, fir_speed);

fn ip_unlimited<F: Real>() {
    let pi = controller::<F>(
        SpeedControllerForm::Ip,
        0.5,
        2.0,
        0.25,
        None,
        AntiWindup::None,
    );
    let mut s = SpeedControllerState::default();
    let input = sc_input(3.0, 1.0, 4.0, 0.5);
    // I = 0 + 0.5*(3-1) = 1 (integral first); P = -2*1; A = -0.25*4; D = 0.5; sum = -1.5.
    let o = pi.update(&mut s, input);
    assert_eq!(
        (
            o.integral,
            o.proportional,
            o.acceleration,
            o.disturbance,
            o.unlimited,
            o.output
        ),
        (f(1.0), f(-2.0), f(-1.0), f(0.5), f(-1.5), f(-1.5))
    );
    assert!(!o.saturated);
    assert_eq!(s.integral, f(1.0));
    // Second step: I = 1 + 1 = 2, output -0.5.
    let o = pi.update(&mut s, input);
    assert_eq!((o.integral, o.output), (f(2.0), f(-0.5)));
}
both!(ip_unlimited_hand, ip_unlimited);

fn pi_form<F: Real>() {
    // PI: I[k] = I[k-1] + (T/TI) e, u = I + Kw e - Km mae + m2e; T/TI = 0.5, Kw = 2, Km = 0.25.
    let pi = controller::<F>(
        SpeedControllerForm::Pi,
        0.5,
        2.0,
        0.25,
        None,
        AntiWindup::None,
    );
    let mut s = SpeedControllerState::default();
    // k=0: wR = 3, wm = 1, e = 2: I = 0 + 0.5*2 = 1; P = 2*2 = 4; A = -0.25*4 = -1; D = 0.5;
    //      u = 1 + (4 - 1 + 0.5) = 4.5.
    let o = pi.update(&mut s, sc_input(3.0, 1.0, 4.0, 0.5));
    assert_eq!(
        (
            o.integral,
            o.proportional,
            o.acceleration,
            o.disturbance,
            o.output
        ),
        (f(1.0), f(4.0), f(-1.0), f(0.5), f(4.5))
    );
    // k=1: wR = 3, wm = 3.5, e = -0.5: I = 1 - 0.25 = 0.75; P = -1; A = -0.25*(-2) = 0.5; D = 0;
    //      u = 0.75 + (-1 + 0.5 + 0) = 0.25.
    let o = pi.update(&mut s, sc_input(3.0, 3.5, -2.0, 0.0));
    assert_eq!(
        (o.integral, o.proportional, o.acceleration, o.output),
        (f(0.75), f(-1.0), f(0.5), f(0.25))
    );
    // k=2: e = 0: I stays 0.75; P = 0; u = 0.75 + (0 - 0 - 0.25) = 0.5.
    let o = pi.update(&mut s, sc_input(1.0, 1.0, 0.0, -0.25));
    assert_eq!((o.integral, o.output), (f(0.75), f(0.5)));
    assert_eq!(s.integral, f(0.75));
    // The same sequence in the i-p form differs only in P = -Kw wm: k=0 u = 1 - 2 - 1 + 0.5 = -1.5.
    let ip = SpeedController {
        form: SpeedControllerForm::Ip,
        ..pi
    };
    let mut s = SpeedControllerState::default();
    assert_eq!(
        ip.update(&mut s, sc_input(3.0, 1.0, 4.0, 0.5)).output,
        f(-1.5)
    );

    // Limited, with clamping: limit 3, e = 4 each step, T/TI = 0.5 (dI = 2), Kw = 0.25 (P = 1),
    // no estimates: k=0 I = 2, u = 3 (on the limit, not cut); k=1 I' = 4, u' = 5 > 3 with dI > 0:
    // I = max(I[k-1] = 2, limit - rest = 3 - 1 = 2) = 2, u = 3; k=2 the same.
    let pi = controller::<F>(
        SpeedControllerForm::Pi,
        0.5,
        0.25,
        0.0,
        Some(3.0),
        AntiWindup::Clamp,
    );
    let mut s = SpeedControllerState::default();
    let o: [SpeedControllerOutput<F>; 3] =
        core::array::from_fn(|_| pi.update(&mut s, sc_input(4.0, 0.0, 0.0, 0.0)));
    assert_eq!(o.map(|o| o.integral), [2.0, 2.0, 2.0].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [3.0, 3.0, 3.0].map(f::<F>));
    // Back-calculation gain 1: k=0 I = 2, u = 3; k=1 I = 4, u = 5 -> 3 (cut), stored
    // I = 4 + (3 - 5) = 2; k=2 the same as k=1.
    let pi = SpeedController {
        anti_windup: AntiWindup::BackCalculation { gain: f(1.0) },
        ..pi
    };
    let mut s = SpeedControllerState::default();
    let o: [SpeedControllerOutput<F>; 3] =
        core::array::from_fn(|_| pi.update(&mut s, sc_input(4.0, 0.0, 0.0, 0.0)));
    assert_eq!(o.map(|o| o.integral), [2.0, 4.0, 4.0].map(f::<F>));
    assert_eq!(o.map(|o| o.unlimited), [3.0, 5.0, 5.0].map(f::<F>));
    assert_eq!(o.map(|o| o.saturated), [false, true, true]);
    assert_eq!(s.integral, f(2.0));
}
both!(pi_form_hand, pi_form);

fn p_form<F: Real>() {
    // P: u = Kw e - Km mae + m2e, no integral; Kw = 2, Km = 0.25.
    let p = controller::<F>(
        SpeedControllerForm::P,
        0.0,
        2.0,
        0.25,
        None,
        AntiWindup::None,
    );
    let mut s = SpeedControllerState::default();
    // k=0: e = 3 - 1 = 2: P = 4; A = -1; D = 0.5; u = 3.5.
    let o = p.update(&mut s, sc_input(3.0, 1.0, 4.0, 0.5));
    assert_eq!(
        (
            o.integral,
            o.proportional,
            o.acceleration,
            o.disturbance,
            o.unlimited,
            o.output
        ),
        (f(0.0), f(4.0), f(-1.0), f(0.5), f(3.5), f(3.5))
    );
    // k=1: the same input gives the same output (no memory).
    assert_eq!(
        p.update(&mut s, sc_input(3.0, 1.0, 4.0, 0.5)).output,
        f(3.5)
    );
    // k=2: e = -0.25: P = -0.5; A = -0.25*(-1) = 0.25; D = -0.125; u = -0.375.
    let o = p.update(&mut s, sc_input(0.5, 0.75, -1.0, -0.125));
    assert_eq!(o.output, f(-0.375));
    assert_eq!(s.integral, f(0.0));

    // Limited (limit 1): u = 3.5 -> 1, u = -2 -> -1; the back-calculation has no integral to
    // correct, the state stays 0.
    for aw in [
        AntiWindup::None,
        AntiWindup::Clamp,
        AntiWindup::BackCalculation { gain: f(1.0) },
    ] {
        let p = controller::<F>(SpeedControllerForm::P, 0.0, 2.0, 0.25, Some(1.0), aw);
        let mut s = SpeedControllerState::default();
        let o = p.update(&mut s, sc_input(3.0, 1.0, 4.0, 0.5));
        assert_eq!((o.unlimited, o.output, o.saturated), (f(3.5), f(1.0), true));
        let o = p.update(&mut s, sc_input(0.0, 1.0, 0.0, 0.0));
        assert_eq!(
            (o.unlimited, o.output, o.saturated),
            (f(-2.0), f(-1.0), true)
        );
        let o = p.update(&mut s, sc_input(0.25, 0.0, 0.0, 0.0));
        assert_eq!((o.output, o.saturated), (f(0.5), false));
        assert_eq!(s.integral, f(0.0), "{aw:?}");
    }
}
both!(p_form_hand, p_form);

fn ip_limited<F: Real>() {
    let input = sc_input(4.0, 0.0, 0.0, 0.25);
    // dI = 0.5*4 = 2 per step, rest = 0.25, limit 3.
    let mk = |aw| controller::<F>(SpeedControllerForm::Ip, 0.5, 1.0, 0.0, Some(3.0), aw);

    // No anti-windup: integral 2, 4, 6; outputs 2.25, 3 (cut), 3 (cut).
    let pi = mk(AntiWindup::None);
    let mut s = SpeedControllerState::default();
    let o: [SpeedControllerOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 4.0, 6.0].map(f::<F>));
    assert_eq!(o.map(|o| o.unlimited), [2.25, 4.25, 6.25].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(o.map(|o| o.saturated), [false, true, true]);

    // Clamp: the second increment would push u to 4.25 > 3 with dI > 0: the integral stops at
    // the limit, I = 3 - 0.25 = 2.75 (u = 3, not cut), then stays there.
    let pi = mk(AntiWindup::Clamp);
    let mut s = SpeedControllerState::default();
    let o: [SpeedControllerOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 2.75, 2.75].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(o.map(|o| o.saturated), [false, false, false]);
    // If the rest of the output moves the unlimited sum above the limit, the integral is frozen
    // (not pulled back): rest = 1.25, room = 1.75 < I = 2.75.
    let o = pi.update(
        &mut s,
        SpeedControllerInput {
            disturbance: f(1.25),
            ..input
        },
    );
    assert_eq!(
        (o.integral, o.unlimited, o.output, o.saturated),
        (f(2.75), f(4.0), f(3.0), true)
    );
    // A negative error is always integrated even at the upper limit.
    let back = SpeedControllerInput {
        speed_ref: f(-1.0),
        ..input
    };
    let o = pi.update(&mut s, back);
    assert_eq!(o.integral, f(2.25));
    // Lower side: from I = -2.5, dI = -2, rest = 0: I stops at -3.
    let mut s = SpeedControllerState { integral: f(-2.5) };
    let o = pi.update(
        &mut s,
        SpeedControllerInput {
            speed_ref: f(-4.0),
            disturbance: f(0.0),
            ..input
        },
    );
    assert_eq!((o.integral, o.output), (f(-3.0), f(-3.0)));

    // Back-calculation, gain 0.5: step 2 uses I = 4 (u = 4.25, output 3), then stores
    // I = 4 + 0.5*(3 - 4.25) = 3.375; step 3 uses I = 5.375, u = 5.625, stores 5.375 - 1.3125.
    let pi = mk(AntiWindup::BackCalculation { gain: f(0.5) });
    let mut s = SpeedControllerState::default();
    let o: [SpeedControllerOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 4.0, 5.375].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(s.integral, f(5.375 - 0.5 * 2.625));

    // Negative side, and the limit applies to the total (m2e included).
    let pi = mk(AntiWindup::None);
    let mut s = SpeedControllerState { integral: f(-2.5) };
    let o = pi.update(&mut s, sc_input(0.0, 0.0, 0.0, -1.0));
    assert_eq!(
        (o.unlimited, o.output, o.saturated),
        (f(-3.5), f(-3.0), true)
    );
}
both!(ip_limited_hand, ip_limited);

fn controller_non_finite_passes<F: Real>() {
    for form in [
        SpeedControllerForm::Ip,
        SpeedControllerForm::Pi,
        SpeedControllerForm::P,
    ] {
        let t_over_ti = if form.has_integral() { 0.5 } else { 0.0 };
        for aw in [
            AntiWindup::None,
            AntiWindup::Clamp,
            AntiWindup::BackCalculation { gain: f(1.0) },
        ] {
            for limit in [None, Some(1.0)] {
                let pi = controller::<F>(form, t_over_ti, 1.0, 1.0, limit, aw);
                for bad in [
                    F::from_f64(f64::INFINITY),
                    -(F::from_f64(f64::INFINITY)),
                    F::from_f64(f64::NAN),
                ] {
                    for which in 0..4 {
                        let mut x = [F::ZERO; 4];
                        x[which] = bad;
                        let mut s = SpeedControllerState::default();
                        let o = pi.update(
                            &mut s,
                            SpeedControllerInput {
                                speed_ref: x[0],
                                speed_meas: x[1],
                                accel_torque: x[2],
                                disturbance: x[3],
                                ..Default::default()
                            },
                        );
                        // Never clamped to a finite value: the engine must see it.
                        assert!(
                            !o.output.is_finite(),
                            "{form:?} {aw:?} {limit:?} input {which}"
                        );
                    }
                }
            }
        }
    }
}
both!(controller_non_finite_hand, controller_non_finite_passes);

fn observer2<F: Real>() -> Observer<F> {
    // phi = [[1, 0.5], [0, 0.5]], gamma = [0, 1], c = [1, 0], l = [0.5, 0.25], out = [0, 2], out_u = 1.
    let mut phi = [[F::ZERO; 4]; 4];
    phi[0][0] = f(1.0);
    phi[0][1] = f(0.5);
    phi[1][1] = f(0.5);
    Observer::try_new(ObserverParams {
        n: 2,
        phi,
        gamma: [0.0, 1.0, 0.0, 0.0].map(f::<F>),
        c: [1.0, 0.0, 0.0, 0.0].map(f::<F>),
        l: [0.5, 0.25, 0.0, 0.0].map(f::<F>),
        out: [0.0, 2.0, 0.0, 0.0].map(f::<F>),
        out_u: f(1.0),
    })
    .unwrap()
}

fn estimators<F: Real>() {
    let inp = |position: f64, speed: f64, u: f64, mam: f64| AccelerationEstimatorInput {
        position: f::<F>(position),
        speed: f(speed),
        torque_ref_prev: f(u),
        measured_accel_torque: f(mam),
    };
    let run = |e: AccelerationEstimator<F>, seq: &[AccelerationEstimatorInput<F>]| {
        e.validate().unwrap();
        let mut s = AccelerationEstimatorState::default();
        let mut out = [F::ZERO; 4];
        for (o, &i) in out.iter_mut().zip(seq) {
            *o = e.update(&mut s, i);
        }
        out
    };
    let seq = [
        inp(0.5, 0.0, 1.0, 7.0),
        inp(0.5, 0.5, 2.0, -3.0),
        inp(0.75, 0.75, 0.0, 0.25),
        inp(1.0, 0.25, 0.0, 0.0),
    ];
    // Ideal: the measured acceleration torque.
    assert_eq!(
        run(AccelerationEstimator::Ideal, &seq),
        [7.0, -3.0, 0.25, 0.0].map(f::<F>)
    );
    // (8): 100*(0-0), 100*(0.5-0), 100*(0.75-0.5), 100*(0.25-0.75).
    let d = AccelerationEstimator::Difference(
        DifferenceEstimator::try_new(DifferenceEstimatorParams {
            tm_over_t: f(100.0),
        })
        .unwrap(),
    );
    assert_eq!(run(d, &seq), [0.0, 50.0, 25.0, -50.0].map(f::<F>));
    // (9): y = 0.5 y1 + 4 dw: 0, 2, 1 + 1 = 2, 1 - 2 = -1.
    let fd = AccelerationEstimator::FilteredDifference(
        FilteredDifferenceEstimator::try_new(FilteredDifferenceEstimatorParams {
            pole: f(0.5),
            gain: f(4.0),
        })
        .unwrap(),
    );
    assert_eq!(run(fd, &seq), [0.0, 2.0, 2.0, -1.0].map(f::<F>));
    // (10): b = 8(1,-2,1), a = (-0.5, 0.25), primed x1 = x2 = 0.5:
    // y0 = 8(0.5 - 1 + 0.5) = 0; y1 = 0; y2 = 8(0.75 - 1 + 0.5) = 2;
    // y3 = 8(1 - 1.5 + 0.5) + 0.5*2 - 0.25*0 = 1.
    let bq = AccelerationEstimator::DoubleDerivative(
        Biquad::try_new(BiquadParams {
            b: [8.0, -16.0, 8.0].map(f::<F>),
            a: [f(-0.5), f(0.25)],
        })
        .unwrap(),
    );
    assert_eq!(run(bq, &seq), [0.0, 0.0, 2.0, 1.0].map(f::<F>));
    // Observer, n = 2 (see observer2):
    // k=0: prime xhat = (0.5, 0); xp = (0.5, 0 + 1*1) = (0.5, 1); innovation 0 -> xhat = (0.5, 1);
    //      mae = 2*1 + 1*1 = 3.
    // k=1: xp = (0.5 + 0.5, 0.5 + 2) = (1, 2.5); innov = 0.5 - 1 = -0.5 -> xhat = (0.75, 2.375);
    //      mae = 4.75 + 2 = 6.75.
    // k=2: xp = (0.75 + 1.1875, 1.1875 + 0) = (1.9375, 1.1875); innov = 0.75 - 1.9375 = -1.1875
    //      -> xhat = (1.34375, 0.890625); mae = 1.78125.
    let o = run(AccelerationEstimator::Observer(observer2()), &seq[..3]);
    assert_eq!(&o[..3], &[3.0, 6.75, 1.78125].map(f::<F>));
    // The observer on its own, with its own state.
    let obs = observer2::<F>();
    let mut s = ObserverState::default();
    let mae = obs.update(
        &mut s,
        ObserverInput {
            position: f(0.5),
            torque_ref_prev: f(1.0),
        },
    );
    assert_eq!((mae, s.xhat[0], s.xhat[1]), (f(3.0), f(0.5), f(1.0)));
    assert!(s.primed);
}
both!(estimators_hand, estimators);

fn dob<F: Real>() {
    let d = DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: f::<F>(0.75),
        gain: f(2.0),
    })
    .unwrap();
    let mut s = DisturbanceObserverState::default();
    let step = |s: &mut DisturbanceObserverState<F>, w: f64, u_prev: f64| {
        d.update(
            s,
            DisturbanceObserverInput {
                speed: f(w),
                torque_ref_prev: f(u_prev),
            },
        )
    };
    // k=0: y[0] = 0.75*0 + 0.25*(0 + 2*0) = 0; m2e = 0 - 2*0.5 = -1.
    assert_eq!(step(&mut s, 0.5, 0.0), f(-1.0));
    assert_eq!((s.y, s.speed_prev), (f(0.0), f(0.5)));
    // k=1, m1R[0] = 1: y[1] = 0 + 0.25*(1 + 2*0.5) = 0.5; m2e = 0.5 - 2*0.25 = 0.
    assert_eq!(step(&mut s, 0.25, 1.0), f(0.0));
    assert_eq!(s.y, f(0.5));
    // k=2, m1R[1] = -0.5: y[2] = 0.375 + 0.25*(-0.5 + 0.5) = 0.375; m2e = 0.375 - 0 = 0.375.
    assert_eq!(step(&mut s, 0.0, -0.5), f(0.375));
    // The cascade's two phases compute the same numbers (estimate, then advance with m1R[k]).
    let mut c = DisturbanceObserverState::default();
    assert_eq!(d.estimate(&c, f(0.5)), f(-1.0));
    d.advance(&mut c, f(0.5), f(1.0));
    assert_eq!((d.estimate(&c, f(0.25)), c.y), (f(0.0), f(0.5)));
}
both!(dob_hand, dob);

fn cascade_with<F: Real>(
    mode: Mode<F>,
    differentiator: SpeedDifferentiator<F>,
    speed_controller: SpeedController<F>,
    estimator: Option<AccelerationEstimator<F>>,
    dob: Option<DisturbanceObserver<F>>,
    output_gain: f64,
) -> Result<Cascade<F>, Error> {
    Cascade::try_new(CascadeParams {
        mode,
        differentiator,
        speed_controller,
        estimator,
        dob,
        output_gain: f(output_gain),
    })
}

fn cin<F: Real>(reference: f64, position: f64, mam: f64, injected: f64) -> CascadeInput<F> {
    CascadeInput {
        reference: f(reference),
        position: f(position),
        measured_accel_torque: f(mam),
        injected: f(injected),
    }
}

/// One cascade step of B (observer) + C with a limit, composed by hand from the parts: checks the
/// order (estimator sees the previous *limited* reference, DOB advances with the applied total).
fn cascade_order<F: Real>() {
    let dob = DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: f::<F>(0.5),
        gain: f(2.0),
    })
    .unwrap();
    let c = cascade_with(
        Mode::Position(PositionP::try_new(PositionPParams { ka: f::<F>(2.0) }).unwrap()),
        differentiator(4.0, None),
        controller(
            SpeedControllerForm::Ip,
            0.5,
            1.0,
            0.5,
            Some(1.5),
            AntiWindup::None,
        ),
        Some(AccelerationEstimator::Observer(observer2())),
        Some(dob),
        1.0,
    )
    .unwrap();
    let mut s = CascadeState::default();
    // k=0: am = 0, aR = 1 -> wm = 0, wR = 2; observer: xhat = 0, xp = (0, 0), mae = 0;
    // m2e = 0; I = 0.5*2 = 1; u = 1 -> m1R = 1; y <- 0.5*0 + 0.5*(1 + 0) = 0.5.
    let o = c.update(&mut s, cin(1.0, 0.0, 9.0, 0.0));
    assert_eq!(
        (
            o.speed_ref,
            o.speed_meas,
            o.accel_estimate,
            o.disturbance_estimate
        ),
        (f(2.0), f(0.0), Some(f(0.0)), Some(f(0.0)))
    );
    assert_eq!(
        (o.output, s.torque_ref_prev, s.dob.y),
        (f(1.0), f(1.0), f(0.5))
    );
    // k=1: am = 0.25, aR = 1 -> wm = 1, wR = 1.5; observer with u = 1: xp = (0, 1),
    // innov = 0.25 -> xhat = (0.125, 1.0625), mae = 2.125 + 1 = 3.125;
    // m2e = 0.5 - 2 = -1.5; I = 1 + 0.25 = 1.25; u = 1.25 - 1 - 1.5625 - 1.5 = -2.8125 -> -1.5 (cut);
    // y <- 0.25 + 0.5*(-1.5 + 2) = 0.5.
    let o = c.update(&mut s, cin(1.0, 0.25, 9.0, 0.0));
    assert_eq!(
        (
            o.speed_ref,
            o.speed_meas,
            o.accel_estimate,
            o.disturbance_estimate
        ),
        (f(1.5), f(1.0), Some(f(3.125)), Some(f(-1.5)))
    );
    assert_eq!(
        (
            o.speed_controller.unlimited,
            o.controller_output,
            o.applied,
            o.output,
            o.speed_controller.saturated
        ),
        (f(-2.8125), f(-1.5), f(-1.5), f(-1.5), true)
    );
    assert_eq!(
        (s.torque_ref_prev, s.dob.y, s.speed_controller.integral),
        (f(-1.5), f(0.5), f(1.25))
    );
    // Speed mode: the reference is wR itself.
    let c2 = Cascade::try_new(CascadeParams {
        mode: Mode::Speed,
        ..c.params()
    })
    .unwrap();
    let mut s = CascadeState::default();
    let o = c2.update(&mut s, cin(0.75, 3.0, 0.0, 0.0));
    assert_eq!(
        (o.speed_ref, o.speed_meas, o.speed_controller.integral),
        (f(0.75), f(0.0), f(0.375))
    );
}
both!(cascade_order_hand, cascade_order);

/// Output gain `g = 2`, limit 1.5 controller units, an injected signal: the controller sums in
/// controller units (`mae/g`, `m2e/g`), the limit acts on `u`, `applied = u + injected`,
/// `m1R = g applied`, and the DOB and `m1R[k-1]` see the torque `m1R`.
fn cascade_output_gain<F: Real>() {
    let dob = DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: f::<F>(0.5),
        gain: f(2.0),
    })
    .unwrap();
    let c = cascade_with(
        Mode::Speed,
        differentiator(4.0, None),
        controller(
            SpeedControllerForm::Ip,
            0.5,
            1.0,
            0.5,
            Some(1.5),
            AntiWindup::None,
        ),
        Some(AccelerationEstimator::Ideal),
        Some(dob),
        2.0,
    )
    .unwrap();
    assert_eq!(c.output_gain(), f(2.0));
    let mut s = CascadeState::default();
    // k=0: wR = 2, am = 0 -> wm = 0; mae = mam = 4 -> mae/g = 2; m2e = 0 - 2*0 = 0;
    //      I = 0.5*2 = 1; P = -0; A = -(0.5*2) = -1; D = 0; u = 1 - 1 = 0 (within the limit);
    //      applied = 0 + 0.25 = 0.25; m1R = 2*0.25 = 0.5; y <- 0.5*0 + 0.5*(0.5 + 2*0) = 0.25.
    let o = c.update(&mut s, cin(2.0, 0.0, 4.0, 0.25));
    assert_eq!(
        (
            o.speed_controller.acceleration,
            o.controller_output,
            o.applied,
            o.output
        ),
        (f(-1.0), f(0.0), f(0.25), f(0.5))
    );
    assert_eq!((s.dob.y, s.torque_ref_prev), (f(0.25), f(0.5)));
    // k=1: am = 0.25 -> wm = 4*0.25 = 1; mae = -2 -> -1; m2e = 0.25 - 2*1 = -1.75 -> -0.875;
    //      I = 1 + 0.5*(2 - 1) = 1.5; P = -1; A = -(0.5*(-1)) = 0.5; D = -0.875;
    //      u = 1.5 + (-1 + 0.5 - 0.875) = 0.125; applied = 0.125 - 0.5 = -0.375; m1R = -0.75;
    //      y <- 0.5*0.25 + 0.5*(-0.75 + 2*1) = 0.125 + 0.625 = 0.75.
    let o = c.update(&mut s, cin(2.0, 0.25, -2.0, -0.5));
    assert_eq!(o.disturbance_estimate, Some(f(-1.75)));
    assert_eq!(
        (
            o.speed_controller.integral,
            o.speed_controller.proportional,
            o.speed_controller.acceleration,
            o.speed_controller.disturbance
        ),
        (f(1.5), f(-1.0), f(0.5), f(-0.875))
    );
    assert_eq!(
        (o.controller_output, o.applied, o.output),
        (f(0.125), f(-0.375), f(-0.75))
    );
    assert_eq!((s.dob.y, s.torque_ref_prev), (f(0.75), f(-0.75)));
    // k=2: am = 0.25 -> wm = 0; mae = 0; m2e = 0.75 -> 0.375; I = 1.5 + 0.5*2 = 2.5;
    //      u = 2.5 + 0.375 = 2.875 -> 1.5 (cut: the limit is in controller units);
    //      the injected 1 is added after the limit: applied = 2.5, m1R = 5;
    //      y <- 0.5*0.75 + 0.5*(5 + 0) = 2.875.
    let o = c.update(&mut s, cin(2.0, 0.25, 0.0, 1.0));
    assert_eq!(
        (
            o.speed_controller.unlimited,
            o.speed_controller.saturated,
            o.controller_output,
            o.applied,
            o.output
        ),
        (f(2.875), true, f(1.5), f(2.5), f(5.0))
    );
    assert_eq!((s.dob.y, s.torque_ref_prev), (f(2.875), f(5.0)));
}
both!(cascade_output_gain_hand, cascade_output_gain);

/// `injected = 0` leaves `u` bit for bit, also `u = -0` (which `u + 0` would turn into `+0`).
fn injected_zero_is_identity<F: Real>() {
    // P form, speed mode, a DOB whose state is y = -0, at rest at am = 0, reference wR = -0:
    // wm = 1*(0 - 0) = 0; P = 1*(-0 - 0) = -0; A = -(0 * (0*1)) = -0; m2e = -0 - 2*0 = -0,
    // D = -0 * 1 = -0; u = (-0 + -0) + -0 = -0. applied and m1R must stay -0.
    let dob = DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: f::<F>(0.5),
        gain: f(2.0),
    })
    .unwrap();
    let c = cascade_with(
        Mode::Speed,
        differentiator(1.0, None),
        controller(
            SpeedControllerForm::P,
            0.0,
            1.0,
            0.0,
            None,
            AntiWindup::None,
        ),
        None,
        Some(dob),
        1.0,
    )
    .unwrap();
    let mut s = CascadeState::default();
    s.import(&c, &[F::ZERO, -F::ZERO]);
    let o = c.update(&mut s, cin(-0.0, 0.0, 0.0, 0.0));
    let bits = |x: F| x.to_f64().to_bits();
    assert_eq!(bits(o.controller_output), bits(-F::ZERO));
    assert_eq!(bits(o.applied), bits(-F::ZERO));
    assert_eq!(bits(o.output), bits(-F::ZERO));
    // The identity as written, for the other special values, and u + injected otherwise.
    for u in [0.0, 1.5, -2.25, f64::INFINITY, f64::NEG_INFINITY] {
        let u = f::<F>(u);
        assert_eq!(bits(-((-u) - F::ZERO)), bits(u));
    }
    for (u, i) in [(1.5, 0.25), (-2.0, 0.5), (0.0, -0.125), (3.0, -3.0)] {
        let (u, i) = (f::<F>(u), f::<F>(i));
        assert_eq!(-((-u) - i), u + i);
    }
}
both!(injected_zero_hand, injected_zero_is_identity);

fn errors<F: Real>() {
    let nan = F::from_f64(f64::NAN);
    let inf = F::from_f64(f64::INFINITY);
    let one = F::ONE;
    let zero = F::ZERO;
    let neg = -F::ONE;
    use Error::*;
    use Param::*;
    assert_eq!(
        PositionP::try_new(PositionPParams { ka: nan }),
        Err(NonFinite(Ka))
    );
    assert_eq!(
        PositionP::try_new(PositionPParams { ka: zero }),
        Err(NotPositive(Ka))
    );
    let diff =
        |tb_over_t, fir| SpeedDifferentiator::try_new(SpeedDifferentiatorParams { tb_over_t, fir });
    assert_eq!(diff(inf, None), Err(NonFinite(TbOverT)));
    assert_eq!(diff(neg, None), Err(NotPositive(TbOverT)));
    // FIR: empty, too many taps, non-finite, sum not 1 (also a zero sum).
    assert_eq!(fir::<F>(&[]), Err(OutOfRange(FirTaps)));
    assert_eq!(fir::<F>(&[0.125; 9]), Err(OutOfRange(FirTaps)));
    assert!(fir::<F>(&[0.125; 8]).is_ok());
    assert_eq!(MAX_FIR_TAPS, 8, "the FirTaps message says 1..=8");
    assert_eq!(fir::<F>(&[0.5, f64::NAN]), Err(NonFinite(FirCoefficients)));
    assert_eq!(
        fir::<F>(&[f64::INFINITY, -f64::INFINITY]),
        Err(NonFinite(FirCoefficients))
    );
    assert_eq!(fir::<F>(&[0.5, 0.25]), Err(OutOfRange(FirCoefficients)));
    assert_eq!(fir::<F>(&[1.0, -1.0]), Err(OutOfRange(FirCoefficients)));
    assert_eq!(fir::<F>(&[0.0]), Err(OutOfRange(FirCoefficients)));
    // Sums that are 1 only after rounding are accepted (0.1 is not representable).
    assert!(fir::<F>(&[0.1, 0.2, 0.3, 0.4]).is_ok());
    assert!(fir::<F>(&[1.5, -0.5]).is_ok());
    let ok_fir = fir::<F>(&[0.5, 0.5]).unwrap();
    assert_eq!(ok_fir.coefficients(), &[f(0.5), f(0.5)]);
    assert_eq!(
        PositionFir::try_new(ok_fir.params()).unwrap(),
        ok_fir,
        "round trip"
    );
    assert!(diff(one, Some(ok_fir)).is_ok());

    let pi = |form, a, b, c, l, aw| {
        SpeedController::try_new(SpeedControllerParams {
            form,
            t_over_ti: a,
            kw: b,
            km: c,
            output_limit: l,
            anti_windup: aw,
        })
    };
    let ip = SpeedControllerForm::Ip;
    assert_eq!(
        pi(ip, neg, one, one, None, AntiWindup::None),
        Err(Negative(TOverTi))
    );
    assert_eq!(
        pi(ip, one, neg, one, None, AntiWindup::None),
        Err(Negative(Kw))
    );
    assert_eq!(
        pi(ip, one, one, neg, None, AntiWindup::None),
        Err(Negative(Km))
    );
    assert_eq!(
        pi(ip, one, one, nan, None, AntiWindup::None),
        Err(NonFinite(Km))
    );
    for form in [
        SpeedControllerForm::Ip,
        SpeedControllerForm::Pi,
        SpeedControllerForm::P,
    ] {
        assert_eq!(
            pi(form, zero, one, one, Some(zero), AntiWindup::None),
            Err(NotPositive(OutputLimit))
        );
        assert_eq!(
            pi(form, zero, one, one, Some(neg), AntiWindup::None),
            Err(NotPositive(OutputLimit))
        );
        assert_eq!(
            pi(form, zero, one, one, Some(inf), AntiWindup::None),
            Err(NonFinite(OutputLimit))
        );
    }
    // The P form has no integral: a nonzero T/TI would be ignored, so it is rejected.
    assert_eq!(
        pi(
            SpeedControllerForm::P,
            one,
            one,
            one,
            None,
            AntiWindup::None
        ),
        Err(Inconsistent(TOverTi))
    );
    assert!(
        pi(
            SpeedControllerForm::P,
            zero,
            one,
            one,
            Some(one),
            AntiWindup::Clamp
        )
        .is_ok()
    );
    assert!(
        pi(
            SpeedControllerForm::Pi,
            one,
            one,
            one,
            None,
            AntiWindup::None
        )
        .is_ok()
    );
    assert_eq!(
        pi(
            ip,
            one,
            one,
            one,
            None,
            AntiWindup::BackCalculation { gain: f(1.5) }
        ),
        Err(OutOfRange(AntiWindupGain))
    );
    assert_eq!(
        pi(
            ip,
            one,
            one,
            one,
            None,
            AntiWindup::BackCalculation { gain: nan }
        ),
        Err(NonFinite(AntiWindupGain))
    );
    assert!(
        pi(
            ip,
            zero,
            zero,
            zero,
            Some(one),
            AntiWindup::BackCalculation { gain: one }
        )
        .is_ok()
    );
    assert_eq!(
        DifferenceEstimator::try_new(DifferenceEstimatorParams { tm_over_t: zero }),
        Err(NotPositive(TmOverT))
    );
    let fd = |pole, gain| {
        FilteredDifferenceEstimator::try_new(FilteredDifferenceEstimatorParams { pole, gain })
    };
    assert_eq!(fd(one, one), Err(OutOfRange(FilterPole)));
    assert_eq!(fd(neg, one), Err(OutOfRange(FilterPole)));
    assert_eq!(fd(zero, zero), Err(NotPositive(FilterGain)));
    let bq = |b: [f64; 3], a: [f64; 2]| {
        Biquad::try_new(BiquadParams {
            b: b.map(f::<F>),
            a: a.map(f::<F>),
        })
        .map(|_| ())
    };
    assert_eq!(bq([1.0, -2.0, 1.0], [-0.5, 0.25]), Ok(()));
    assert_eq!(bq([1.0, -2.0, 1.5], [-0.5, 0.25]), Err(OutOfRange(BiquadB)));
    assert_eq!(bq([1.0, -2.0, 1.0], [-2.0, 1.0]), Err(OutOfRange(BiquadA))); // double pole at z = 1
    assert_eq!(bq([1.0, -2.0, 1.0], [0.0, -1.0]), Err(OutOfRange(BiquadA))); // poles at +-1
    assert_eq!(bq([1.0, -2.0, 1.0], [1.6, 0.5]), Err(OutOfRange(BiquadA))); // poles -0.43 and -1.17
    assert_eq!(bq([1.0, -2.0, 1.0], [1.5, 0.6]), Ok(())); // complex pair, |z|^2 = 0.6
    assert_eq!(
        bq([1.0, -2.0, f64::NAN], [0.0, 0.0]),
        Err(NonFinite(BiquadB))
    );
    let obs = ObserverParams {
        n: 1,
        phi: [[one; 4]; 4],
        gamma: [one; 4],
        c: [one; 4],
        l: [one; 4],
        out: [one; 4],
        out_u: one,
    };
    let ob = |p: ObserverParams<F>| Observer::try_new(p).map(|_| ());
    assert_eq!(ob(obs), Ok(()));
    assert_eq!(
        ob(ObserverParams { n: 0, ..obs }),
        Err(OutOfRange(ObserverN))
    );
    assert_eq!(
        ob(ObserverParams { n: 5, ..obs }),
        Err(OutOfRange(ObserverN))
    );
    assert_eq!(
        ob(ObserverParams {
            c: [zero, one, one, one],
            ..obs
        }),
        Err(OutOfRange(ObserverC))
    );
    let mut phi = [[one; 4]; 4];
    phi[3][3] = nan; // unused with n = 3
    assert_eq!(ob(ObserverParams { n: 3, phi, ..obs }), Ok(()));
    assert_eq!(
        ob(ObserverParams { n: 4, phi, ..obs }),
        Err(NonFinite(ObserverPhi))
    );
    assert_eq!(
        ob(ObserverParams {
            gamma: [nan; 4],
            ..obs
        }),
        Err(NonFinite(ObserverGamma))
    );
    assert_eq!(
        ob(ObserverParams { l: [inf; 4], ..obs }),
        Err(NonFinite(ObserverL))
    );
    assert_eq!(
        ob(ObserverParams {
            out: [nan; 4],
            ..obs
        }),
        Err(NonFinite(ObserverOut))
    );
    assert_eq!(
        ob(ObserverParams { out_u: nan, ..obs }),
        Err(NonFinite(ObserverOutU))
    );
    let dob = |pole, gain| {
        DisturbanceObserver::try_new(DisturbanceObserverParams { pole, gain }).map(|_| ())
    };
    assert_eq!(dob(one, one), Err(OutOfRange(DobPole)));
    assert_eq!(dob(f(0.5), zero), Err(NotPositive(DobGain)));
    // The cascade validates all parts, the km/estimator consistency and the output gain.
    let a = CascadeParams {
        mode: Mode::Position(PositionP { ka: one }),
        differentiator: SpeedDifferentiator {
            tb_over_t: one,
            fir: None,
        },
        speed_controller: SpeedController {
            form: SpeedControllerForm::Ip,
            t_over_ti: one,
            kw: one,
            km: zero,
            output_limit: None,
            anti_windup: AntiWindup::None,
        },
        estimator: None,
        dob: None,
        output_gain: one,
    };
    let cas = |p: CascadeParams<F>| Cascade::try_new(p).map(|_| ());
    assert_eq!(cas(a), Ok(()));
    assert_eq!(
        cas(CascadeParams {
            speed_controller: SpeedController {
                km: one,
                ..a.speed_controller
            },
            ..a
        }),
        Err(Inconsistent(Km))
    );
    assert_eq!(
        cas(CascadeParams {
            mode: Mode::Position(PositionP { ka: neg }),
            ..a
        }),
        Err(NotPositive(Ka))
    );
    assert_eq!(
        cas(CascadeParams {
            differentiator: SpeedDifferentiator {
                tb_over_t: nan,
                fir: None
            },
            ..a
        }),
        Err(NonFinite(TbOverT))
    );
    assert_eq!(
        cas(CascadeParams {
            speed_controller: SpeedController {
                form: SpeedControllerForm::P,
                ..a.speed_controller
            },
            ..a
        }),
        Err(Inconsistent(TOverTi))
    );
    assert_eq!(
        cas(CascadeParams {
            estimator: Some(AccelerationEstimator::Difference(DifferenceEstimator {
                tm_over_t: neg
            })),
            ..a
        }),
        Err(NotPositive(TmOverT))
    );
    assert_eq!(
        cas(CascadeParams {
            dob: Some(DisturbanceObserver {
                pole: nan,
                gain: one
            }),
            ..a
        }),
        Err(NonFinite(DobPole))
    );
    for (g, e) in [
        (zero, NotPositive(OutputGain)),
        (neg, NotPositive(OutputGain)),
        (nan, NonFinite(OutputGain)),
        (inf, NonFinite(OutputGain)),
        // Positive but its reciprocal overflows.
        (
            f(if F::EPSILON.to_f64() < 1e-10 {
                1e-310
            } else {
                1e-40
            }),
            OutOfRange(OutputGain),
        ),
    ] {
        assert_eq!(
            cas(CascadeParams {
                output_gain: g,
                ..a
            }),
            Err(e),
            "{g:?}"
        );
    }
    // Km = 0 with an estimator is allowed (the estimate is computed and reported, not fed back).
    assert!(
        cas(CascadeParams {
            estimator: Some(AccelerationEstimator::Ideal),
            ..a
        })
        .is_ok()
    );
    // params() gives back what try_new was given.
    let built = Cascade::try_new(CascadeParams {
        output_gain: f(0.25),
        ..a
    })
    .unwrap();
    assert_eq!(
        built.params(),
        CascadeParams {
            output_gain: f(0.25),
            ..a
        }
    );
}
both!(errors_all, errors);

#[test]
fn error_messages() {
    extern crate std;
    use std::string::ToString;
    let cases = [
        (Error::Negative(Param::Km), "km must be >= 0"),
        (Error::NotPositive(Param::TbOverT), "tb_over_t must be > 0"),
        (Error::NonFinite(Param::Ka), "ka must be finite"),
        (
            Error::OutOfRange(Param::DobPole),
            "disturbance observer pole must be in [0, 1)",
        ),
        (
            Error::OutOfRange(Param::ObserverN),
            "observer n must be in 1..=4",
        ),
        (
            Error::Inconsistent(Param::Km),
            "km must be 0 when the cascade has no acceleration estimator",
        ),
        (
            Error::Inconsistent(Param::TOverTi),
            "t_over_ti must be 0 for the P speed controller (it has no integral)",
        ),
        (
            Error::OutOfRange(Param::FirTaps),
            "fir taps must be in 1..=8",
        ),
        (
            Error::OutOfRange(Param::FirCoefficients),
            "fir coefficients must sum to 1 (unit gain for a constant speed)",
        ),
        (
            Error::NonFinite(Param::FirCoefficients),
            "fir coefficients must be finite",
        ),
        (
            Error::NotPositive(Param::OutputGain),
            "output_gain must be > 0",
        ),
        (
            Error::OutOfRange(Param::OutputGain),
            "output_gain must have a finite, nonzero reciprocal",
        ),
        (
            Error::NotPositive(Param::OutputLimit),
            "output_limit must be > 0",
        ),
    ];
    for (e, msg) in cases {
        assert_eq!(e.to_string(), msg);
    }
    assert_eq!(Error::OutOfRange(Param::BiquadB).param(), Param::BiquadB);
}

/// An observer whose `n` was corrupted after validation gives NaN, not a silently truncated sum.
#[test]
fn observer_bad_n_is_nan() {
    let o = Observer {
        n: 5,
        phi: [[0.5f64; 4]; 4],
        gamma: [1.0; 4],
        c: [1.0; 4],
        l: [0.1; 4],
        out: [1.0; 4],
        out_u: 1.0,
    };
    let input = ObserverInput {
        position: 1.0,
        torque_ref_prev: 1.0,
    };
    let mut s = ObserverState::default();
    assert!(o.update(&mut s, input).is_nan());
    assert!(Observer { n: 0, ..o }.update(&mut s, input).is_nan());
    assert!(Observer { n: 4, ..o }.update(&mut s, input).is_finite());
}
