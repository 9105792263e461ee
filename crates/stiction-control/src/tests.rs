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

fn position_p<F: Real>() {
    let p = PositionP::try_new(f::<F>(2.5)).unwrap();
    assert_eq!(p.update(f(0.75), f(0.25)), f(1.25));
    assert_eq!(p.update(f(0.25), f(0.75)), f(-1.25));
}
both!(position_p_hand, position_p);

fn differentiator<F: Real>() {
    let d = SpeedDifferentiator::try_new(f::<F>(1000.0)).unwrap();
    let mut s = DifferentiatorState::default();
    // am[-1] = am[0]: the first speed is 0 even at a nonzero position.
    let out: [F; 4] = [1.0, 1.0, 1.5, 1.25].map(|a| d.update(&mut s, f(a)));
    assert_eq!(out, [0.0, 0.0, 500.0, -250.0].map(f::<F>));
    assert!(s.primed);
    assert_eq!(s.previous, f(1.25));
}
both!(differentiator_hand, differentiator);

fn pi_unlimited<F: Real>() {
    let pi = ModifiedPi::try_new(f::<F>(0.5), f(2.0), f(0.25), None, AntiWindup::None).unwrap();
    let mut s = PiState::default();
    let input = PiInput {
        speed_ref: f(3.0),
        speed_meas: f(1.0),
        accel_torque: f(4.0),
        disturbance: f(0.5),
    };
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
both!(pi_unlimited_hand, pi_unlimited);

fn pi_limited<F: Real>() {
    let input = PiInput {
        speed_ref: f(4.0),
        speed_meas: f(0.0),
        accel_torque: f(0.0),
        disturbance: f(0.25),
    };
    // dI = 0.5*4 = 2 per step, rest = 0.25, limit 3.
    let mk = |aw| ModifiedPi::try_new(f::<F>(0.5), f(1.0), f(0.0), Some(f(3.0)), aw).unwrap();

    // No anti-windup: integral 2, 4, 6; outputs 2.25, 3 (cut), 3 (cut).
    let pi = mk(AntiWindup::None);
    let mut s = PiState::default();
    let o: [PiOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 4.0, 6.0].map(f::<F>));
    assert_eq!(o.map(|o| o.unlimited), [2.25, 4.25, 6.25].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(o.map(|o| o.saturated), [false, true, true]);

    // Clamp: the second increment would push u to 4.25 > 3 with dI > 0: the integral stops at
    // the limit, I = 3 - 0.25 = 2.75 (u = 3, not cut), then stays there.
    let pi = mk(AntiWindup::Clamp);
    let mut s = PiState::default();
    let o: [PiOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 2.75, 2.75].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(o.map(|o| o.saturated), [false, false, false]);
    // If the rest of the output moves the unlimited sum above the limit, the integral is frozen
    // (not pulled back): rest = 1.25, room = 1.75 < I = 2.75.
    let o = pi.update(
        &mut s,
        PiInput {
            disturbance: f(1.25),
            ..input
        },
    );
    assert_eq!(
        (o.integral, o.unlimited, o.output, o.saturated),
        (f(2.75), f(4.0), f(3.0), true)
    );
    // A negative error is always integrated even at the upper limit.
    let back = PiInput {
        speed_ref: f(-1.0),
        ..input
    };
    let o = pi.update(&mut s, back);
    assert_eq!(o.integral, f(2.25));
    // Lower side: from I = -2.5, dI = -2, rest = 0: I stops at -3.
    let mut s = PiState { integral: f(-2.5) };
    let o = pi.update(
        &mut s,
        PiInput {
            speed_ref: f(-4.0),
            disturbance: f(0.0),
            ..input
        },
    );
    assert_eq!((o.integral, o.output), (f(-3.0), f(-3.0)));

    // Back-calculation, gain 0.5: step 2 uses I = 4 (u = 4.25, m1R = 3), then stores
    // I = 4 + 0.5*(3 - 4.25) = 3.375; step 3 uses I = 5.375, u = 5.625, stores 5.375 - 1.3125.
    let pi = mk(AntiWindup::BackCalculation { gain: f(0.5) });
    let mut s = PiState::default();
    let o: [PiOutput<F>; 3] = core::array::from_fn(|_| pi.update(&mut s, input));
    assert_eq!(o.map(|o| o.integral), [2.0, 4.0, 5.375].map(f::<F>));
    assert_eq!(o.map(|o| o.output), [2.25, 3.0, 3.0].map(f::<F>));
    assert_eq!(s.integral, f(5.375 - 0.5 * 2.625));

    // Negative side, and the limit applies to the total (m2e included).
    let pi = mk(AntiWindup::None);
    let mut s = PiState { integral: f(-2.5) };
    let o = pi.update(
        &mut s,
        PiInput {
            speed_ref: f(0.0),
            speed_meas: f(0.0),
            accel_torque: f(0.0),
            disturbance: f(-1.0),
        },
    );
    assert_eq!(
        (o.unlimited, o.output, o.saturated),
        (f(-3.5), f(-3.0), true)
    );
}
both!(pi_limited_hand, pi_limited);

fn pi_non_finite_passes<F: Real>() {
    for aw in [
        AntiWindup::None,
        AntiWindup::Clamp,
        AntiWindup::BackCalculation { gain: f(1.0) },
    ] {
        for limit in [None, Some(f::<F>(1.0))] {
            let pi = ModifiedPi::try_new(f::<F>(0.5), f(1.0), f(1.0), limit, aw).unwrap();
            for bad in [
                F::from_f64(f64::INFINITY),
                -(F::from_f64(f64::INFINITY)),
                F::from_f64(f64::NAN),
            ] {
                for which in 0..4 {
                    let mut x = [F::ZERO; 4];
                    x[which] = bad;
                    let mut s = PiState::default();
                    let o = pi.update(
                        &mut s,
                        PiInput {
                            speed_ref: x[0],
                            speed_meas: x[1],
                            accel_torque: x[2],
                            disturbance: x[3],
                        },
                    );
                    // Never clamped to a finite value: the engine must see it.
                    assert!(!o.output.is_finite(), "{aw:?} {limit:?} input {which}");
                }
            }
        }
    }
}
both!(pi_non_finite_hand, pi_non_finite_passes);

fn estimators<F: Real>() {
    let inp = |position: f64, speed: f64, u: f64, mam: f64| EstimatorInput {
        position: f::<F>(position),
        speed: f(speed),
        torque_ref_prev: f(u),
        measured_accel_torque: f(mam),
    };
    let run = |e: AccelerationEstimator<F>, seq: &[EstimatorInput<F>]| {
        e.try_validate().unwrap();
        let mut s = EstimatorState::default();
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
    let d = AccelerationEstimator::Difference {
        tm_over_t: f(100.0),
    };
    assert_eq!(run(d, &seq), [0.0, 50.0, 25.0, -50.0].map(f::<F>));
    // (9): y = 0.5 y1 + 4 dw: 0, 2, 1 + 1 = 2, 1 - 2 = -1.
    let fd = AccelerationEstimator::FilteredDifference {
        pole: f(0.5),
        gain: f(4.0),
    };
    assert_eq!(run(fd, &seq), [0.0, 2.0, 2.0, -1.0].map(f::<F>));
    // (10): b = 8(1,-2,1), a = (-0.5, 0.25), primed x1 = x2 = 0.5:
    // y0 = 8(0.5 - 1 + 0.5) = 0; y1 = 0; y2 = 8(0.75 - 1 + 0.5) = 2;
    // y3 = 8(1 - 1.5 + 0.5) + 0.5*2 - 0.25*0 = 1.
    let bq = AccelerationEstimator::DoubleDerivative(Biquad {
        b: [8.0, -16.0, 8.0].map(f::<F>),
        a: [f(-0.5), f(0.25)],
    });
    assert_eq!(run(bq, &seq), [0.0, 0.0, 2.0, 1.0].map(f::<F>));
    // Observer, n = 2, hand computation:
    // phi = [[1, 0.5], [0, 0.5]], gamma = [0, 1], c = [1, 0], l = [0.5, 0.25], out = [0, 2], out_u = 1.
    let mut phi = [[F::ZERO; 4]; 4];
    phi[0][0] = f(1.0);
    phi[0][1] = f(0.5);
    phi[1][1] = f(0.5);
    let obs = Observer {
        n: 2,
        phi,
        gamma: [0.0, 1.0, 0.0, 0.0].map(f::<F>),
        c: [1.0, 0.0, 0.0, 0.0].map(f::<F>),
        l: [0.5, 0.25, 0.0, 0.0].map(f::<F>),
        out: [0.0, 2.0, 0.0, 0.0].map(f::<F>),
        out_u: f(1.0),
    };
    // k=0: prime xhat = (0.5, 0); xp = (0.5, 0 + 1*1) = (0.5, 1); innovation 0 -> xhat = (0.5, 1);
    //      mae = 2*1 + 1*1 = 3.
    // k=1: xp = (0.5 + 0.5, 0.5 + 2) = (1, 2.5); innov = 0.5 - 1 = -0.5 -> xhat = (0.75, 2.375);
    //      mae = 4.75 + 2 = 6.75.
    // k=2: xp = (0.75 + 1.1875, 1.1875 + 0) = (1.9375, 1.1875); innov = 0.75 - 1.9375 = -1.1875
    //      -> xhat = (1.34375, 0.890625); mae = 1.78125.
    let o = run(AccelerationEstimator::Observer(obs), &seq[..3]);
    assert_eq!(&o[..3], &[3.0, 6.75, 1.78125].map(f::<F>));
}
both!(estimators_hand, estimators);

fn dob<F: Real>() {
    let d = DisturbanceObserver::try_new(f::<F>(0.75), f(2.0)).unwrap();
    let mut s = DobState::default();
    // m2e = y - g w = 0 - 2*0.5 = -1; y <- 0.75*0 + 0.25*(1 + 2*0.5) = 0.5.
    assert_eq!(d.estimate(&s, f(0.5)), f(-1.0));
    d.advance(&mut s, f(0.5), f(1.0));
    assert_eq!(s.y, f(0.5));
    // m2e = 0.5 - 2*0.25 = 0; y <- 0.375 + 0.25*(-0.5 + 0.5) = 0.375.
    assert_eq!(d.estimate(&s, f(0.25)), f(0.0));
    d.advance(&mut s, f(0.25), f(-0.5));
    assert_eq!(s.y, f(0.375));
}
both!(dob_hand, dob);

/// One cascade step of B (observer) + C with a limit, composed by hand from the parts: checks the
/// order (estimator sees the previous *limited* reference, DOB advances with the applied total).
fn cascade_order<F: Real>() {
    let mut phi = [[F::ZERO; 4]; 4];
    phi[0][0] = f(1.0);
    phi[0][1] = f(0.5);
    phi[1][1] = f(0.5);
    let obs = Observer {
        n: 2,
        phi,
        gamma: [0.0, 1.0, 0.0, 0.0].map(f::<F>),
        c: [1.0, 0.0, 0.0, 0.0].map(f::<F>),
        l: [0.5, 0.25, 0.0, 0.0].map(f::<F>),
        out: [0.0, 2.0, 0.0, 0.0].map(f::<F>),
        out_u: f(1.0),
    };
    let c = Cascade::try_new(
        Mode::Position(PositionP::try_new(f::<F>(2.0)).unwrap()),
        SpeedDifferentiator::try_new(f(4.0)).unwrap(),
        ModifiedPi::try_new(f(0.5), f(1.0), f(0.5), Some(f(1.5)), AntiWindup::None).unwrap(),
        Some(AccelerationEstimator::Observer(obs)),
        Some(DisturbanceObserver::try_new(f(0.5), f(2.0)).unwrap()),
    )
    .unwrap();
    let mut s = CascadeState::default();
    // k=0: am = 0, aR = 1 -> wm = 0, wR = 2; observer: xhat = 0, xp = (0, 0), mae = 0;
    // m2e = 0; I = 0.5*2 = 1; u = 1 -> m1R = 1; y <- 0.5*0 + 0.5*(1 + 0) = 0.5.
    let o = c.update(
        &mut s,
        CascadeInput {
            reference: f(1.0),
            position: f(0.0),
            measured_accel_torque: f(9.0),
        },
    );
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
    let o = c.update(
        &mut s,
        CascadeInput {
            reference: f(1.0),
            position: f(0.25),
            measured_accel_torque: f(9.0),
        },
    );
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
        (o.pi.unlimited, o.output, o.pi.saturated),
        (f(-2.8125), f(-1.5), true)
    );
    assert_eq!(
        (s.torque_ref_prev, s.dob.y, s.pi.integral),
        (f(-1.5), f(0.5), f(1.25))
    );
    // Speed mode: the reference is wR itself.
    let c2 = Cascade {
        mode: Mode::Speed,
        ..c
    };
    let mut s = CascadeState::default();
    let o = c2.update(
        &mut s,
        CascadeInput {
            reference: f(0.75),
            position: f(3.0),
            measured_accel_torque: f(0.0),
        },
    );
    assert_eq!(
        (o.speed_ref, o.speed_meas, o.pi.integral),
        (f(0.75), f(0.0), f(0.375))
    );
}
both!(cascade_order_hand, cascade_order);

fn errors<F: Real>() {
    let nan = F::from_f64(f64::NAN);
    let inf = F::from_f64(f64::INFINITY);
    let one = F::ONE;
    let zero = F::ZERO;
    let neg = -F::ONE;
    use Error::*;
    use Param::*;
    assert_eq!(PositionP::try_new(nan), Err(NonFinite(Ka)));
    assert_eq!(PositionP::try_new(zero), Err(NotPositive(Ka)));
    assert_eq!(SpeedDifferentiator::try_new(inf), Err(NonFinite(TbOverT)));
    assert_eq!(SpeedDifferentiator::try_new(neg), Err(NotPositive(TbOverT)));
    let pi = |a, b, c, l, aw| ModifiedPi::try_new(a, b, c, l, aw);
    assert_eq!(
        pi(neg, one, one, None, AntiWindup::None),
        Err(Negative(TOverTi))
    );
    assert_eq!(pi(one, neg, one, None, AntiWindup::None), Err(Negative(Kw)));
    assert_eq!(pi(one, one, neg, None, AntiWindup::None), Err(Negative(Km)));
    assert_eq!(
        pi(one, one, nan, None, AntiWindup::None),
        Err(NonFinite(Km))
    );
    assert_eq!(
        pi(one, one, one, Some(zero), AntiWindup::None),
        Err(NotPositive(TorqueLimit))
    );
    assert_eq!(
        pi(one, one, one, Some(inf), AntiWindup::None),
        Err(NonFinite(TorqueLimit))
    );
    assert_eq!(
        pi(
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
            zero,
            zero,
            zero,
            Some(one),
            AntiWindup::BackCalculation { gain: one }
        )
        .is_ok()
    );
    type E<F> = AccelerationEstimator<F>;
    assert_eq!(
        E::Difference { tm_over_t: zero }.try_validate(),
        Err(NotPositive(TmOverT))
    );
    assert_eq!(
        E::FilteredDifference {
            pole: one,
            gain: one
        }
        .try_validate(),
        Err(OutOfRange(FilterPole))
    );
    assert_eq!(
        E::FilteredDifference {
            pole: neg,
            gain: one
        }
        .try_validate(),
        Err(OutOfRange(FilterPole))
    );
    assert_eq!(
        E::FilteredDifference {
            pole: zero,
            gain: zero
        }
        .try_validate(),
        Err(NotPositive(FilterGain))
    );
    let bq = |b: [f64; 3], a: [f64; 2]| {
        E::DoubleDerivative(Biquad {
            b: b.map(f::<F>),
            a: a.map(f::<F>),
        })
        .try_validate()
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
    let obs = Observer {
        n: 1,
        phi: [[one; 4]; 4],
        gamma: [one; 4],
        c: [one; 4],
        l: [one; 4],
        out: [one; 4],
        out_u: one,
    };
    assert_eq!(E::Observer(obs).try_validate(), Ok(()));
    assert_eq!(
        E::Observer(Observer { n: 0, ..obs }).try_validate(),
        Err(OutOfRange(ObserverN))
    );
    assert_eq!(
        E::Observer(Observer { n: 5, ..obs }).try_validate(),
        Err(OutOfRange(ObserverN))
    );
    assert_eq!(
        E::Observer(Observer {
            c: [zero, one, one, one],
            ..obs
        })
        .try_validate(),
        Err(OutOfRange(ObserverC))
    );
    let mut phi = [[one; 4]; 4];
    phi[3][3] = nan; // unused with n = 3
    assert_eq!(
        E::Observer(Observer { n: 3, phi, ..obs }).try_validate(),
        Ok(())
    );
    assert_eq!(
        E::Observer(Observer { n: 4, phi, ..obs }).try_validate(),
        Err(NonFinite(ObserverPhi))
    );
    assert_eq!(
        E::Observer(Observer {
            gamma: [nan; 4],
            ..obs
        })
        .try_validate(),
        Err(NonFinite(ObserverGamma))
    );
    assert_eq!(
        E::Observer(Observer { l: [inf; 4], ..obs }).try_validate(),
        Err(NonFinite(ObserverL))
    );
    assert_eq!(
        E::Observer(Observer {
            out: [nan; 4],
            ..obs
        })
        .try_validate(),
        Err(NonFinite(ObserverOut))
    );
    assert_eq!(
        E::Observer(Observer { out_u: nan, ..obs }).try_validate(),
        Err(NonFinite(ObserverOutU))
    );
    assert_eq!(
        DisturbanceObserver::try_new(f::<F>(1.0), one),
        Err(OutOfRange(DobPole))
    );
    assert_eq!(
        DisturbanceObserver::try_new(f::<F>(0.5), zero),
        Err(NotPositive(DobGain))
    );
    // The cascade validates all parts and the km/estimator consistency.
    let a = Cascade::try_new(
        Mode::Position(PositionP { ka: one }),
        SpeedDifferentiator { tb_over_t: one },
        ModifiedPi {
            t_over_ti: one,
            kw: one,
            km: zero,
            torque_limit: None,
            anti_windup: AntiWindup::None,
        },
        None,
        None,
    )
    .unwrap();
    assert_eq!(
        Cascade {
            pi: ModifiedPi { km: one, ..a.pi },
            ..a
        }
        .validate(),
        Err(Inconsistent(Km))
    );
    assert_eq!(
        Cascade {
            mode: Mode::Position(PositionP { ka: neg }),
            ..a
        }
        .validate(),
        Err(NotPositive(Ka))
    );
    assert_eq!(
        Cascade {
            differentiator: SpeedDifferentiator { tb_over_t: nan },
            ..a
        }
        .validate(),
        Err(NonFinite(TbOverT))
    );
    assert_eq!(
        Cascade {
            estimator: Some(E::Difference { tm_over_t: neg }),
            ..a
        }
        .validate(),
        Err(NotPositive(TmOverT))
    );
    assert_eq!(
        Cascade {
            dob: Some(DisturbanceObserver {
                pole: nan,
                gain: one
            }),
            ..a
        }
        .validate(),
        Err(NonFinite(DobPole))
    );
    // Km = 0 with an estimator is allowed (the estimate is computed and reported, not fed back).
    assert!(
        Cascade {
            estimator: Some(E::Ideal),
            ..a
        }
        .validate()
        .is_ok()
    );
}
both!(errors_all, errors);

#[test]
fn error_messages() {
    extern crate std;
    use std::string::ToString;
    assert_eq!(Error::Negative(Param::Km).to_string(), "km must be >= 0");
    assert_eq!(
        Error::NotPositive(Param::TbOverT).to_string(),
        "tb_over_t must be > 0"
    );
    assert_eq!(Error::NonFinite(Param::Ka).to_string(), "ka must be finite");
    assert_eq!(
        Error::OutOfRange(Param::DobPole).to_string(),
        "disturbance observer pole must be in [0, 1)"
    );
    assert_eq!(
        Error::OutOfRange(Param::ObserverN).to_string(),
        "observer n must be in 1..=4"
    );
    assert_eq!(
        Error::Inconsistent(Param::Km).to_string(),
        "km must be 0 when the cascade has no acceleration estimator"
    );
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
    let mut x = [0.0; 4];
    let mut primed = false;
    assert!(o.update(&mut x, &mut primed, 1.0, 1.0).is_nan());
    assert!(
        Observer { n: 0, ..o }
            .update(&mut x, &mut primed, 1.0, 1.0)
            .is_nan()
    );
    assert!(
        Observer { n: 4, ..o }
            .update(&mut x, &mut primed, 1.0, 1.0)
            .is_finite()
    );
}
