//! Discretized estimators and observers, run through the actual `stiction-control` code.

use nalgebra::{DMatrix, Matrix4};
use stiction_control::{
    AccelerationEstimatorInput, AccelerationEstimatorState, CascadeInput, CascadeState,
    SpeedDifferentiatorState,
};
use stiction_design::closed_loop::{INPUT_LOAD, INPUT_NOISE, INPUT_REFERENCE, OUTPUT_TORQUE_REF};
use stiction_design::discretize;
use stiction_design::linalg::eigenvalues;
use stiction_design::*;

fn request(mode: LoopMode, s: Structure) -> DesignRequest {
    DesignRequest::new(Drive::default(), mode, s)
}

/// Each estimator returns the exact acceleration torque `TM dw/dt` for a constant-acceleration
/// position ramp once its transient has decayed.
#[test]
fn estimators_exact_for_constant_acceleration() {
    let drive = Drive::default();
    let t = drive.sample_time;
    let accel = 3.0; // dw/dt in per-unit speed per second
    let expected = drive.tm * accel; // 0.3 per-unit torque
    for kind in [
        EstimatorKind::Difference,
        EstimatorKind::FilteredDifference,
        EstimatorKind::DoubleDerivative,
        EstimatorKind::Observer,
    ] {
        let mut r = request(LoopMode::Speed, Structure::AccelerationFeedback(kind));
        // Slow filters to make the transient matter; 3000 samples are > 100 time constants.
        r.km = Some(0.2);
        let d = design(&r).unwrap();
        let est = d.cascade.estimator.unwrap();
        let diff = d.cascade.differentiator;
        let mut ds = SpeedDifferentiatorState::default();
        let mut es = AccelerationEstimatorState::default();
        let u = 0.5; // constant torque reference seen by the observer (anything constant works)
        let mut last = f64::NAN;
        for k in 0..3000 {
            let time = k as f64 * t;
            let am = accel * time * time / (2.0 * drive.tb);
            let wm = diff.update(&mut ds, am);
            last = est.update(
                &mut es,
                AccelerationEstimatorInput {
                    position: am,
                    speed: wm,
                    torque_ref_prev: u,
                    measured_accel_torque: 0.0,
                },
            );
        }
        // Exact in exact arithmetic; the round-off of differencing positions ~4.5 (at k = 3000)
        // with eps 2.2e-16 and gains TM TB/T^2 = 1e5 leaves ~1e-9 relative.
        assert!(
            (last - expected).abs() <= 1e-7 * expected,
            "{kind:?}: {last} vs {expected}"
        );
    }
}

/// The literal ZOH gain TM/TF1 of (9) would be biased by (T/TF1)/(1 - exp(-T/TF1)); the gain used
/// removes it.
#[test]
fn filtered_difference_gain_reading() {
    let (tm, t, tf1) = (0.1, 1e-3, 4e-3);
    let (pole, gain) = discretize::filtered_difference(tm, t, tf1).unwrap();
    assert!((pole - (-t / tf1).exp()).abs() < 1e-15);
    let literal = tm / tf1;
    let bias = (t / tf1) / (1.0 - pole);
    assert!((literal / gain - bias).abs() < 1e-12, "{}", literal / gain);
    assert!(bias > 1.1); // 13 % at TF1 = 4 T: the reading matters
}

#[test]
fn double_derivative_poles_and_zeros() {
    let (tm, tb, t, tf2) = (0.1, 1.0, 1e-3, 3e-3);
    let (b, a) = discretize::double_derivative(tm, tb, t, tf2).unwrap();
    // Two zeros at z = 1: b0 + b1 + b2 = 0 and b1 + 2 b2 = 0 (derivative of the numerator).
    assert_eq!(b[0] + b[1] + b[2], 0.0);
    assert_eq!(b[1] + 2.0 * b[2], 0.0);
    // Poles exp((-1 +- j) T/TF2): z^2 + a1 z + a2 = (z - p)(z - p*).
    let p = nalgebra::Complex::new(-t / tf2, t / tf2).exp();
    assert!((a[0] + 2.0 * p.re).abs() < 1e-15 && (a[1] - p.norm_sqr()).abs() < 1e-15);
    // Unity DC of the filter: K / (T^2 / (TM TB)) = 1 + a1 + a2.
    assert!((b[0] * t * t / (tm * tb) - (1.0 + a[0] + a[1])).abs() < 1e-15);
}

#[test]
fn observer_error_poles_are_the_designed_ones() {
    let drive = Drive::default();
    for teo in [1e-3, 3e-3, 10e-3] {
        let o = discretize::observer(&drive, teo, &DampingOptimum::SPEED).unwrap();
        let e: Matrix4<f64> = (Matrix4::identity() - o.l * o.c) * o.phi;
        let got = eigenvalues(&DMatrix::from_iterator(4, 4, e.iter().copied())).unwrap();
        for p in o.poles {
            let best = got
                .iter()
                .map(|g| (g - p).norm())
                .fold(f64::INFINITY, f64::min);
            // Ackermann with an observability matrix of condition ~1e9: 1e-6 absolute on |z| <= 1.
            assert!(
                best < 1e-6,
                "teo {teo}: designed pole {p} not found in {got:?}"
            );
        }
        // The designed poles are exp(sT) of the damping-optimum polynomial roots and exp(-T/Tei).
        assert!(
            o.poles.iter().any(
                |p| (p.re - (-drive.sample_time / drive.tei).exp()).abs() < 1e-15 && p.im == 0.0
            )
        );
    }
}

/// Runs the ZOH plant with the actual cascade; returns per-sample (m1R, accel estimate,
/// disturbance estimate, position, speed, observer disturbance state).
fn run(
    d: &Design,
    n: usize,
    reference: impl Fn(usize) -> f64,
    load: impl Fn(usize) -> f64,
    noise: impl Fn(usize) -> f64,
) -> Vec<[f64; 6]> {
    let drive = d.request.drive;
    let p = drive.zoh();
    let mut x = nalgebra::Vector3::<f64>::zeros();
    let mut st = CascadeState::default();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let m2 = load(k);
        let o = d.cascade.update(
            &mut st,
            CascadeInput {
                reference: reference(k),
                position: x[2] + noise(k),
                measured_accel_torque: x[0] - m2,
                injected: 0.0,
            },
        );
        // xhat[3] is the observer's disturbance state d_hat (model x = (a, w, m1, d)).
        out.push([
            o.output,
            o.accel_estimate.unwrap_or(0.0),
            o.disturbance_estimate.unwrap_or(0.0),
            x[2],
            x[1],
            st.estimator.observer.xhat[3],
        ]);
        x = p.phi * x + p.gamma_torque * o.output + p.gamma_load * m2;
    }
    out
}

/// The observer and the DOB reach zero steady-state error for a constant load torque, and so does
/// the position loop.
#[test]
fn observer_and_dob_exact_for_constant_load() {
    let m2 = 0.4;
    for s in [
        Structure::AccelerationFeedback(EstimatorKind::Observer),
        Structure::DisturbanceObserver,
    ] {
        let d = design(&request(LoopMode::Position, s)).unwrap();
        let y = run(
            &d,
            20_000,
            |_| 0.01,
            |k| if k >= 100 { m2 } else { 0.0 },
            |_| 0.0,
        );
        let last = y.last().unwrap();
        // Position back at the reference, torque reference = load (friction off).
        assert!((last[3] - 0.01).abs() < 1e-12, "{s:?} position {}", last[3]);
        assert!((last[0] - m2).abs() < 1e-10, "{s:?} m1R {}", last[0]);
        match s {
            Structure::DisturbanceObserver => {
                assert!((last[2] - m2).abs() < 1e-10, "m2e {}", last[2])
            }
            _ => {
                // mae -> 0 (no acceleration) and the observer's disturbance state -> m2.
                assert!(last[1].abs() < 1e-10, "mae {}", last[1]);
                assert!((last[5] - m2).abs() < 1e-10, "d_hat {}", last[5]);
            }
        }
    }
}

/// The state-space model built by probing equals a time simulation of plant + cascade, sample for
/// sample, for every structure in both modes, with reference, load and noise all active.
#[test]
fn closed_loop_matrices_equal_time_simulation() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in Structure::ALL {
            let mut r = request(mode, s);
            // Fixed parameters keep the test quick in debug builds (no default search).
            match s {
                Structure::AccelerationFeedback(k) => {
                    r.km = Some(0.3);
                    match k {
                        EstimatorKind::FilteredDifference => r.tf1 = Some(2e-3),
                        EstimatorKind::DoubleDerivative => r.tf2 = Some(2e-3),
                        EstimatorKind::Observer => r.teo = Some(2e-3),
                        _ => {}
                    }
                }
                Structure::DisturbanceObserver => r.tf = Some(8e-3),
                Structure::Standard => {}
            }
            let d = design(&r).unwrap();
            let lp = ClosedLoop::new(&d.request.drive, mode, &d.cascade).unwrap();
            let refr = |k: usize| if k >= 5 { 0.02 } else { 0.0 };
            let load = |k: usize| if k >= 150 { -0.3 } else { 0.0 };
            // am[0] = 0: the cascade primes itself on am[0] (am[-1] = am[0]); the state-space model
            // is the primed loop, identical from rest when am[0] = 0.
            let noise = |k: usize| {
                if k == 0 {
                    0.0
                } else {
                    1e-4 * ((k * 7919 % 13) as f64 - 6.0)
                }
            };
            let n = 400;
            let sim = run(&d, n, refr, load, noise);
            let x0 = nalgebra::DVector::zeros(lp.order());
            let ss = lp.simulate(&x0, n, |k| {
                let mut u = [0.0; 3];
                u[INPUT_REFERENCE] = refr(k);
                u[INPUT_LOAD] = load(k);
                u[INPUT_NOISE] = noise(k);
                u
            });
            let scale = sim.iter().fold(0.0f64, |m, v| m.max(v[0].abs()));
            for k in 0..n {
                let e = (ss[k][OUTPUT_TORQUE_REF] - sim[k][0]).abs();
                // Same arithmetic up to the order of the sums: 1e-9 of the largest torque.
                assert!(
                    e <= 1e-9 * scale,
                    "{mode:?} {} k={k}: {} vs {}",
                    s.name(),
                    ss[k][0],
                    sim[k][0]
                );
            }
        }
    }
}

#[test]
fn f32_cascade_is_built_and_close() {
    let d = design(&request(
        LoopMode::Position,
        Structure::AccelerationFeedback(EstimatorKind::Observer),
    ))
    .unwrap();
    let c32 = d.cascade_f32().unwrap();
    let mut s32 = CascadeState::<f32>::default();
    let mut s64 = CascadeState::<f64>::default();
    for k in 0..50 {
        let pos = 1e-4 * k as f64;
        let o64 = d.cascade.update(
            &mut s64,
            CascadeInput {
                reference: 0.01,
                position: pos,
                measured_accel_torque: 0.0,
                injected: 0.0,
            },
        );
        let o32 = c32.update(
            &mut s32,
            CascadeInput {
                reference: 0.01,
                position: pos as f32,
                measured_accel_torque: 0.0,
                injected: 0.0,
            },
        );
        // f32 has 6e-8 relative precision; the observer and the PI amplify it modestly.
        assert!(
            (o32.output as f64 - o64.output).abs() <= 1e-3 * o64.output.abs().max(1e-3),
            "k={k}"
        );
    }
}

/// `ClosedLoop::state_vector` maps a running simulation's state so that `A x + B u` predicts the
/// next mapped state, in both modes and with position-like controller states.
#[test]
fn state_vector_maps_a_running_simulation() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for kind in [EstimatorKind::DoubleDerivative, EstimatorKind::Observer] {
            let mut r = request(mode, Structure::AccelerationFeedback(kind));
            r.km = Some(0.3);
            match kind {
                EstimatorKind::DoubleDerivative => r.tf2 = Some(2e-3),
                _ => r.teo = Some(2e-3),
            }
            let d = design(&r).unwrap();
            let lp = d.closed_loop().unwrap();
            let p = d.request.drive.zoh();
            let mut x = nalgebra::Vector3::<f64>::new(0.0, 0.0, 0.25); // starts off the origin
            let mut st = CascadeState::default();
            for k in 0..300 {
                let (rf, m2) = (
                    if k > 3 { 0.05 } else { 0.0 },
                    if k > 100 { 0.2 } else { 0.0 },
                );
                let before = lp.state_vector(&d.cascade, [x[0], x[1], x[2]], &st);
                let o = d.cascade.update(
                    &mut st,
                    CascadeInput {
                        reference: rf,
                        position: x[2],
                        measured_accel_torque: x[0] - m2,
                        injected: 0.0,
                    },
                );
                x = p.phi * x + p.gamma_torque * o.output + p.gamma_load * m2;
                if k == 0 {
                    continue; // the first step primes the controller
                }
                let u = nalgebra::DVector::from_row_slice(&[rf, m2, 0.0]);
                let predicted = &lp.a * &before + &lp.b * &u;
                let after = lp.state_vector(&d.cascade, [x[0], x[1], x[2]], &st);
                let scale = after.amax().max(1.0);
                assert!(
                    (predicted - &after).amax() <= 1e-9 * scale,
                    "{mode:?} {kind:?} k={k}"
                );
            }
        }
    }
}

/// The premise of the speed-mode reduction: a common shift of all positions leaves the speed loop's
/// torque reference unchanged.
#[test]
fn speed_mode_is_shift_invariant() {
    for s in Structure::ALL {
        let mut r = request(LoopMode::Speed, s);
        match s {
            Structure::AccelerationFeedback(k) => {
                r.km = Some(0.3);
                match k {
                    EstimatorKind::FilteredDifference => r.tf1 = Some(2e-3),
                    EstimatorKind::DoubleDerivative => r.tf2 = Some(2e-3),
                    EstimatorKind::Observer => r.teo = Some(2e-3),
                    _ => {}
                }
            }
            Structure::DisturbanceObserver => r.tf = Some(8e-3),
            Structure::Standard => {}
        }
        let d = design(&r).unwrap();
        let base = run(
            &d,
            300,
            |_| 0.1,
            |k| if k > 100 { 0.2 } else { 0.0 },
            |_| 0.0,
        );
        let shifted = run(
            &d,
            300,
            |_| 0.1,
            |k| if k > 100 { 0.2 } else { 0.0 },
            |_| 0.125,
        );
        for (b, sft) in base.iter().zip(&shifted) {
            // Differencing a shifted position loses a few ulps of 0.125 times TB/T-scale gains.
            assert!(
                (b[0] - sft[0]).abs() <= 1e-8 * b[0].abs().max(1.0),
                "{}: {} vs {}",
                s.name(),
                b[0],
                sft[0]
            );
        }
    }
}
