//! Integration tests of stiction-control: estimator exactness, closed loops with a hand-written ZOH
//! plant, anti-windup, non-finite robustness (proptest), and the linear-analysis interface.

#![allow(clippy::needless_range_loop)] // index loops read like the matrix algebra

mod common;

use common::*;
use proptest::prelude::*;
use stiction_control::*;

/// Hand-written exact ZOH discretization of the rigid plant without current lag (Tei = 0):
/// `TM dw/dt = u - m2`, `TB da/dt = w`, `u` and `m2` constant over the interval.
#[derive(Clone, Copy, Debug, Default)]
struct RigidPlant {
    a: f64,
    w: f64,
}

impl RigidPlant {
    fn step(&mut self, d: Drive, u: f64, m2: f64) {
        let acc = (u - m2) / d.tm; // dw/dt
        self.a += d.t / d.tb * self.w + d.t * d.t / (2.0 * d.tb) * acc;
        self.w += d.t * acc;
    }
}

fn input<F: Real>(reference: f64, position: f64) -> CascadeInput<F> {
    CascadeInput {
        reference: c(reference),
        position: c(position),
        measured_accel_torque: F::ZERO,
    }
}

// ---------------------------------------------------------------------------------------------
// Each estimator returns the exact acceleration torque for a constant-acceleration position.

/// `am[k] = a0 + 0.5 alpha (kT)^2` with `alpha T^2 = 2^-16`: every sample is a dyadic rational
/// exactly representable in f32 (k^2 < 2^17 for k < 362), so the input carries no rounding in
/// either type. Exact answer: `w = TB alpha t`, `ma = TM dw/dt = TM TB alpha`.
const ALPHA_T2: f64 = 1.0 / 65536.0;
const SAMPLES: usize = 360;

fn parabola(k: usize) -> f64 {
    0.25 + 0.5 * ALPHA_T2 * (k * k) as f64
}

fn true_accel_torque(d: Drive) -> f64 {
    d.tm * d.tb * ALPHA_T2 / (d.t * d.t)
}

/// Run an estimator on the parabola (speed from the differentiator, `u` constant) and return the
/// largest relative error of the estimate from sample `from` on.
fn estimator_error<F: Real>(e: AccelerationEstimator<F>, from: usize, u: f64) -> f64 {
    let d = DRIVE;
    e.try_validate().unwrap();
    let diff = SpeedDifferentiator::try_new(c::<F>(d.tb / d.t)).unwrap();
    let mut ds = DifferentiatorState::default();
    let mut es = EstimatorState::default();
    let exact = true_accel_torque(d);
    let mut worst: f64 = 0.0;
    for k in 0..SAMPLES {
        let am = c::<F>(parabola(k));
        assert_eq!(am.to_f64(), parabola(k), "input not exact");
        let wm = diff.update(&mut ds, am);
        let mae = e.update(
            &mut es,
            EstimatorInput {
                position: am,
                speed: wm,
                torque_ref_prev: c(u),
                measured_accel_torque: F::ZERO,
            },
        );
        assert!(mae.is_finite());
        if k >= from {
            worst = worst.max((mae.to_f64() - exact).abs() / exact);
        }
    }
    eprintln!(
        "{} (from k = {from}): worst relative error {worst:e}",
        core::any::type_name::<F>()
    );
    worst
}

/// Tolerances. f64: 1e-9 relative (the estimates are exact in exact arithmetic; rounding of a few
/// hundred steps is ~1e-13). f32, estimators on the speed (8), (9): 1e-5 (coefficient rounding
/// 6e-8 amplified by 1/(1 - pole) ~ 2.5 plus the recursion's rounding). f32, estimators on the
/// absolute position (10), (13): the position (about 1) is multiplied by gains up to TM TB/T^2
/// = 1e5 and the huge terms cancel to the tiny second difference 2^-16: a rounding of 2^-24 per
/// term leaves about 1e5 * 6e-8 * 4 / 1.5 ~ 2e-2 relative; we allow 5e-2 and document that f32
/// position-based estimators need positions near the origin.
fn tolerances<F: Real>() -> (f64, f64) {
    if F::EPSILON.to_f64() < 1e-10 {
        (1e-9, 1e-9)
    } else {
        (1e-5, 5e-2)
    }
}

fn estimators_exact<F: Real>() {
    let d = DRIVE;
    let (speed_tol, position_tol) = tolerances::<F>();
    // (8): exact from k = 2 (wm[0] = 0 is the primed at-rest value, wm[1] the first true one).
    let err = estimator_error::<F>(difference(d), 2, 0.0);
    assert!(err <= speed_tol, "difference {err:e}");
    // (8) is not exact at k = 1 (half the value): the check above would see a wrong start.
    assert!(estimator_error::<F>(difference(d), 1, 0.0) > 0.4);
    // (9) with gain (TM/T)(1 - pole), TF1 = 2 ms: the transient pole^k is < 1e-15 after 70 samples.
    let err = estimator_error::<F>(filtered(d, 2e-3), 70, 0.0);
    assert!(err <= speed_tol, "filtered {err:e}");
    // (10) TF2 = 2 ms, poles r = 0.61: k r^k < 1e-15 after 100 samples.
    let err = estimator_error::<F>(double_derivative(d, 2e-3), 100, 0.0);
    assert!(err <= position_tol, "double derivative {err:e}");
    // (13), 3-state deadbeat observer: the parabola with u = 0.5 is the model trajectory with
    // d = u - TM TB alpha, so the estimate is exact from sample n = 3 on.
    let obs = observer3(d, 0.0);
    let err = estimator_error::<F>(AccelerationEstimator::Observer(observer_to(&obs)), 3, 0.5);
    assert!(err <= position_tol, "observer3 deadbeat {err:e}");
    // (13), 4-state observer with the current loop, poles at exp(-T/2ms) = 0.61 (fourfold):
    // transient k^3 r^k < 1e-12 after 150 samples.
    let obs = observer4(d, (-0.5f64).exp());
    let err = estimator_error::<F>(
        AccelerationEstimator::Observer(observer_to(&obs)),
        150,
        -0.25,
    );
    assert!(err <= position_tol, "observer4 {err:e}");
}

#[test]
fn estimators_exact_f64() {
    estimators_exact::<f64>();
}

#[test]
fn estimators_exact_f32() {
    estimators_exact::<f32>();
}

/// The test's own observer construction: `(I - l c) phi` has all eigenvalues at `r`, i.e.
/// `((I - l c) phi - r I)^n = 0` (Cayley-Hamilton). Tolerance 1e-6 of |phi|^n: Ackermann's
/// formula goes through an observability matrix with condition number ~1e10 at T = 1 ms.
#[test]
fn observer_fixture_places_poles() {
    for (o, r) in [
        (observer3(DRIVE, 0.0), 0.0),
        (observer3(DRIVE, 0.8), 0.8),
        (observer4(DRIVE, 0.0), 0.0),
        (observer4(DRIVE, 0.6), 0.6),
    ] {
        let mut m = error_matrix(&o);
        for (i, row) in m.iter_mut().enumerate().take(o.n) {
            row[i] -= r;
        }
        let mut p = m;
        for _ in 1..o.n {
            let mut q = [[0.0; 4]; 4];
            for i in 0..o.n {
                for j in 0..o.n {
                    q[i][j] = (0..o.n).map(|k| p[i][k] * m[k][j]).sum();
                }
            }
            p = q;
        }
        let worst = p.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(worst < 1e-6, "n = {} r = {r}: {worst:e}", o.n);
        // The ZOH model: phi's position column is e_0 exactly, out[0] = 0 (offset invariance).
        assert_eq!(
            [o.phi[0][0], o.phi[1][0], o.phi[2][0], o.phi[3][0]],
            [1.0, 0.0, 0.0, 0.0]
        );
    }
    // And the plant matrices against the closed form of the rigid model.
    let d = DRIVE;
    let o = observer3(d, 0.0);
    let h = d.t / d.tb;
    let b = d.t / d.tm;
    let exact = [[1.0, h, -h * b / 2.0], [0.0, 1.0, -b], [0.0, 0.0, 1.0]];
    for i in 0..3 {
        for j in 0..3 {
            assert!((o.phi[i][j] - exact[i][j]).abs() < 1e-15, "phi[{i}][{j}]");
        }
    }
    assert!((o.gamma[0] - h * b / 2.0).abs() < 1e-18 && (o.gamma[1] - b).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Closed loops with the hand-written ZOH plant.

/// Run a cascade in closed loop on the rigid plant with a constant load from sample 0; return the
/// last output and the plant.
fn closed_loop<F: Real>(
    cas: &Cascade<F>,
    reference: f64,
    m2: f64,
    steps: usize,
) -> (CascadeOutput<F>, CascadeState<F>, RigidPlant) {
    let mut plant = RigidPlant::default();
    let mut s = CascadeState::default();
    let mut out = CascadeOutput::default();
    for _ in 0..steps {
        out = cas.update(&mut s, input(reference, plant.a));
        assert!(out.output.is_finite());
        plant.step(DRIVE, out.output.to_f64(), m2);
    }
    (out, s, plant)
}

/// Structure C reaches zero steady-state error: `m2e -> m2` and `wm -> wR`. Tolerance 1e-9 (f64):
/// after 4000 samples every closed-loop mode (slowest |z| about 0.99) has decayed below 1e-16. f32:
/// 1e-5 absolute (the plant state is rounded to f32 at the input; near standstill the position
/// is about 1e-2, ulp 1e-9, times the gain TB/T * TM/TF = 2e4).
fn dob_zero_error<F: Real>(reference: f64, tol: f64) {
    let d = DRIVE;
    let m2 = 0.3;
    let ts = d.t + d.tei;
    let cas = cascade::<F>(d, false, 0.0, ts, None, Some(dob(d, 5e-3)), None);
    let (out, _, plant) = closed_loop(&cas, reference, m2, 4000);
    let m2e = out.disturbance_estimate.unwrap().to_f64();
    assert!((m2e - m2).abs() < tol, "m2e = {m2e}");
    assert!(
        (out.speed_meas.to_f64() - reference).abs() < tol,
        "wm = {:?}",
        out.speed_meas
    );
    assert!((plant.w - reference).abs() < tol);
    // Steady state: the integral holds only Kw*wR, the DOB carries the load.
    assert!((out.pi.integral.to_f64() - cas.pi.kw.to_f64() * reference).abs() < tol * 100.0);

    // Contrast (the test can fail): a P-only speed loop (T/TI = 0) keeps the speed error
    // -m2/Kw without the DOB, and removes it with the DOB.
    let p_only = ModifiedPi {
        t_over_ti: F::ZERO,
        ..cas.pi
    };
    let without = Cascade {
        pi: p_only,
        dob: None,
        ..cas
    };
    let (out, _, _) = closed_loop(&without, 0.0, m2, 4000);
    let expected = -m2 / cas.pi.kw.to_f64();
    assert!(
        (out.speed_meas.to_f64() - expected).abs() < tol * 10.0,
        "{:?} vs {expected}",
        out.speed_meas
    );
    let with = Cascade { pi: p_only, ..cas };
    let (out, _, _) = closed_loop(&with, 0.0, m2, 4000);
    assert!(out.speed_meas.to_f64().abs() < tol, "{:?}", out.speed_meas);
}

#[test]
fn dob_zero_steady_state_error_f64() {
    dob_zero_error::<f64>(0.0, 1e-9);
    dob_zero_error::<f64>(0.2, 1e-9);
}

#[test]
fn dob_zero_steady_state_error_f32() {
    dob_zero_error::<f32>(0.0, 1e-5);
}

/// Structure B with the 3-state observer on the plant it models: under a constant load the
/// acceleration estimate goes to 0 (the speed is constant) and the disturbance state to the load,
/// with the estimate exact at every sample once the observer has converged (it models the plant
/// exactly), and the position loop settles on its reference.
#[test]
fn observer_closed_loop_load() {
    let d = DRIVE;
    let ts = d.t + d.tei;
    let o = observer3(d, 0.0);
    let cas = cascade::<f64>(
        d,
        true,
        1.0,
        ts,
        Some(AccelerationEstimator::Observer(o)),
        None,
        None,
    );
    let m2 = 0.2;
    let mut plant = RigidPlant::default();
    let mut s = CascadeState::default();
    let mut prev_u = 0.0;
    for k in 0..3000 {
        let out = cas.update(&mut s, input(0.01, plant.a));
        // Deadbeat on an exact model: from k = 3 the estimate equals the true acceleration torque
        // of the last interval, u[k-1] - m2 (tolerance: rounding of ~1e5-gain terms, 1e-8).
        if k >= 3 {
            let mae = out.accel_estimate.unwrap();
            assert!(
                (mae - (prev_u - m2)).abs() < 1e-8,
                "k = {k}: {mae} vs {}",
                prev_u - m2
            );
        }
        prev_u = out.output;
        plant.step(d, out.output, m2);
    }
    assert!((s.estimator.xhat[2] - m2).abs() < 1e-9);
    assert!((plant.a - 0.01).abs() < 1e-9, "a = {}", plant.a);
}

// ---------------------------------------------------------------------------------------------
// Anti-windup under saturation: speed step 0.5 with a torque limit 0.5 on the Table I speed loop.

fn speed_step(aw: AntiWindup<f64>) -> (f64, usize, f64) {
    let d = DRIVE;
    let base = cascade::<f64>(d, false, 0.0, d.t + d.tei, None, None, Some(0.5));
    let cas = Cascade {
        pi: ModifiedPi {
            anti_windup: aw,
            ..base.pi
        },
        ..base
    };
    let mut plant = RigidPlant::default();
    let mut s = CascadeState::default();
    let (mut peak, mut saturated, mut max_integral) = (0.0f64, 0usize, 0.0f64);
    for _ in 0..3000 {
        let out = cas.update(&mut s, input(0.5, plant.a));
        // At the limit (Clamp stops the integral exactly there, so its output is not "cut").
        saturated += (out.output.abs() >= 0.5 * (1.0 - 1e-12)) as usize;
        assert_eq!(out.pi.saturated, out.pi.unlimited.abs() > 0.5);
        peak = peak.max(plant.w);
        max_integral = max_integral.max(s.pi.integral.abs());
        assert!(out.output.abs() <= 0.5);
        plant.step(d, out.output, 0.0);
    }
    assert!(
        (plant.w - 0.5).abs() < 1e-6,
        "{aw:?} did not settle: {}",
        plant.w
    );
    ((peak - 0.5) / 0.5, saturated, max_integral)
}

#[test]
fn anti_windup_limits_overshoot() {
    // Full torque 0.5 accelerates by 5 /s: at least 100 samples saturated for any variant.
    let (os_none, sat_none, i_none) = speed_step(AntiWindup::None);
    let (os_clamp, sat_clamp, i_clamp) = speed_step(AntiWindup::Clamp);
    let (os_back, sat_back, i_back) = speed_step(AntiWindup::BackCalculation { gain: 1.0 });
    eprintln!("overshoot none {os_none:.4} clamp {os_clamp:.4} back {os_back:.4}");
    eprintln!("samples at the limit: none {sat_none} clamp {sat_clamp} back {sat_back}");
    eprintln!("max |I| none {i_none:.3} clamp {i_clamp:.3} back {i_back:.3}");
    for sat in [sat_none, sat_clamp, sat_back] {
        assert!(sat >= 95, "{sat}");
    }
    // Without anti-windup the integral winds up (it integrates 0.5 * T/TI per sample for 100
    // samples) and the speed overshoots by far more than the damping optimum's 8 %.
    assert!(
        i_none > 5.0 * i_clamp.max(i_back) && os_none > 0.2,
        "{os_none}"
    );
    // With anti-windup the integral stays near the limit plus Kw*wR and the overshoot is small.
    let kw = cascade::<f64>(DRIVE, false, 0.0, 1.5e-3, None, None, None)
        .pi
        .kw;
    for (os, i) in [(os_clamp, i_clamp), (os_back, i_back)] {
        assert!(os < os_none / 3.0 && os < 0.1, "{os}");
        assert!(i <= 0.5 + kw * 0.5 + 1e-9, "{i}");
    }
}

// ---------------------------------------------------------------------------------------------
// Non-finite robustness: finite bounded inputs and valid coefficients never give a non-finite
// output (proptest), for every component, in f32 and f64.

fn bounded() -> impl Strategy<Value = f64> {
    -1e3..1e3f64
}

fn random_observer() -> impl Strategy<Value = Observer<f64>> {
    // ||phi||_inf <= 0.4 and ||I - l c||_inf <= 1.4: a contraction, so the estimate stays bounded.
    (
        1usize..=4,
        prop::array::uniform4(prop::array::uniform4(-0.1..0.1f64)),
        prop::array::uniform4(-10.0..10.0f64),
        prop::array::uniform3(-1.0..1.0f64),
        prop::array::uniform4(-0.1..0.1f64),
        prop::array::uniform4(-10.0..10.0f64),
        -10.0..10.0f64,
    )
        .prop_map(|(n, phi, gamma, c3, l, out, out_u)| Observer {
            n,
            phi,
            gamma,
            c: [1.0, c3[0], c3[1], c3[2]],
            l,
            out,
            out_u,
        })
}

fn random_estimator() -> impl Strategy<Value = AccelerationEstimator<f64>> {
    prop_oneof![
        Just(AccelerationEstimator::Ideal),
        (1e-3..1e4f64).prop_map(|tm_over_t| AccelerationEstimator::Difference { tm_over_t }),
        (0.0..0.999f64, 1e-3..1e4f64)
            .prop_map(|(pole, gain)| AccelerationEstimator::FilteredDifference { pole, gain }),
        // Stable pole pair (radius < 0.99, any angle) and a zero-DC-gain numerator.
        (
            0.0..0.99f64,
            0.0..std::f64::consts::PI,
            -1e5..1e5f64,
            -1e5..1e5f64
        )
            .prop_map(|(r, th, b0, b1)| {
                AccelerationEstimator::DoubleDerivative(Biquad {
                    b: [b0, b1, -(b0 + b1)],
                    a: [-2.0 * r * th.cos(), r * r],
                })
            }),
        random_observer().prop_map(AccelerationEstimator::Observer),
    ]
}

fn to_f32_estimator(e: &AccelerationEstimator<f64>) -> AccelerationEstimator<f32> {
    match *e {
        AccelerationEstimator::Ideal => AccelerationEstimator::Ideal,
        AccelerationEstimator::Difference { tm_over_t } => AccelerationEstimator::Difference {
            tm_over_t: tm_over_t as f32,
        },
        AccelerationEstimator::FilteredDifference { pole, gain } => {
            AccelerationEstimator::FilteredDifference {
                pole: pole as f32,
                gain: gain as f32,
            }
        }
        AccelerationEstimator::DoubleDerivative(b) => {
            let b0 = b.b[0] as f32;
            let b1 = b.b[1] as f32;
            AccelerationEstimator::DoubleDerivative(Biquad {
                b: [b0, b1, -(b0 + b1)],
                a: b.a.map(|x| x as f32),
            })
        }
        AccelerationEstimator::Observer(o) => AccelerationEstimator::Observer(observer_to(&o)),
    }
}

fn random_pi() -> impl Strategy<Value = ModifiedPi<f64>> {
    (
        0.0..10.0f64,
        0.0..100.0f64,
        0.0..10.0f64,
        prop::option::of(1e-3..10.0f64),
        prop_oneof![
            Just(AntiWindup::None),
            Just(AntiWindup::Clamp),
            (0.0..=1.0f64).prop_map(|gain| AntiWindup::BackCalculation { gain }),
        ],
    )
        .prop_map(
            |(t_over_ti, kw, km, torque_limit, anti_windup)| ModifiedPi {
                t_over_ti,
                kw,
                km,
                torque_limit,
                anti_windup,
            },
        )
}

fn pi_to_f32(p: &ModifiedPi<f64>) -> ModifiedPi<f32> {
    ModifiedPi {
        t_over_ti: p.t_over_ti as f32,
        kw: p.kw as f32,
        km: p.km as f32,
        torque_limit: p.torque_limit.map(|x| x as f32),
        anti_windup: match p.anti_windup {
            AntiWindup::None => AntiWindup::None,
            AntiWindup::Clamp => AntiWindup::Clamp,
            AntiWindup::BackCalculation { gain } => {
                AntiWindup::BackCalculation { gain: gain as f32 }
            }
        },
    }
}

/// Step every component over a sequence; assert every output is finite. Returns nothing: a
/// non-finite value fails the test.
fn all_components_finite<F: Real>(
    ka: F,
    tb_over_t: F,
    pi: ModifiedPi<F>,
    est: AccelerationEstimator<F>,
    dob: DisturbanceObserver<F>,
    seq: &[[f64; 4]],
) -> Result<(), TestCaseError> {
    let p = PositionP::try_new(ka).unwrap();
    let diff = SpeedDifferentiator::try_new(tb_over_t).unwrap();
    pi.validate().unwrap();
    est.try_validate().unwrap();
    dob.validate().unwrap();
    let mut ds = DifferentiatorState::default();
    let mut ps = PiState::default();
    let mut es = EstimatorState::default();
    let mut bs = DobState::default();
    for x in seq {
        let [a, b, u, m] = x.map(c::<F>);
        prop_assert!(p.update(a, b).is_finite());
        let wm = diff.update(&mut ds, a);
        prop_assert!(wm.is_finite());
        let o = pi.update(
            &mut ps,
            PiInput {
                speed_ref: b,
                speed_meas: wm,
                accel_torque: u,
                disturbance: m,
            },
        );
        prop_assert!(o.output.is_finite() && o.unlimited.is_finite() && ps.integral.is_finite());
        if let Some(limit) = pi.torque_limit {
            // The limit holds, and the flag says exactly when it cut.
            prop_assert!(o.output.abs() <= limit);
            prop_assert_eq!(o.saturated, o.unlimited.abs() > limit);
        } else {
            prop_assert!(o.output == o.unlimited && !o.saturated);
        }
        let e = est.update(
            &mut es,
            EstimatorInput {
                position: a,
                speed: wm,
                torque_ref_prev: u,
                measured_accel_torque: m,
            },
        );
        prop_assert!(e.is_finite());
        prop_assert!(dob.estimate(&bs, wm).is_finite());
        dob.advance(&mut bs, wm, u);
        prop_assert!(bs.y.is_finite());
    }
    // The cascade feeds its own output back (m1R[k-1] into the observer, m1R[k] into the DOB), so
    // a random, unstable combination may grow over many samples: a property of the design, not of
    // the step. The step itself: from any bounded state and bounded inputs, a finite output and a
    // finite next state.
    let cas = Cascade::try_new(Mode::Position(p), diff, pi, Some(est), Some(dob)).unwrap();
    for cas in [
        cas,
        Cascade {
            mode: Mode::Speed,
            ..cas
        },
    ] {
        for (i, x) in seq.iter().enumerate() {
            let n = cas.state_len();
            let state: Vec<F> = (0..n).map(|j| c(seq[(i + j) % seq.len()][j % 4])).collect();
            let mut cs = CascadeState::default();
            cs.import(&cas, &state);
            let o = cas.update(
                &mut cs,
                CascadeInput {
                    reference: c(x[0]),
                    position: c(x[1]),
                    measured_accel_torque: c(x[2]),
                },
            );
            prop_assert!(
                o.output.is_finite() && o.speed_meas.is_finite() && o.speed_ref.is_finite()
            );
            prop_assert!(
                o.accel_estimate.unwrap().is_finite()
                    && o.disturbance_estimate.unwrap().is_finite()
            );
            let mut next = [F::ZERO; CascadeState::<f64>::MAX_STATES];
            cs.export(&cas, &mut next);
            prop_assert!(next.iter().all(|v| v.is_finite()));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn components_never_non_finite(
        ka in 1e-3..1e3f64,
        tb_over_t in 1.0..1e4f64,
        pi in random_pi(),
        est in random_estimator(),
        dob_pole in 0.0..0.999f64,
        dob_gain in 1e-3..1e3f64,
        seq in prop::collection::vec(prop::array::uniform4(bounded()), 1..64),
    ) {
        let dob = DisturbanceObserver { pole: dob_pole, gain: dob_gain };
        all_components_finite(ka, tb_over_t, pi, est, dob, &seq)?;
        let dob32 = DisturbanceObserver { pole: dob_pole as f32, gain: dob_gain as f32 };
        all_components_finite(ka as f32, tb_over_t as f32, pi_to_f32(&pi), to_f32_estimator(&est), dob32, &seq)?;
    }

    /// The realistic structures of the benchmark in closed loop with the rigid plant, random
    /// bounded references, load torques and measurement noise, for 400 samples.
    #[test]
    fn structures_never_non_finite(
        seq in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 1..400),
        position in any::<bool>(),
        limited in any::<bool>(),
    ) {
        let limit = limited.then_some(2.0);
        fn run<F: Real>(cas: &Cascade<F>, seq: &[[f64; 3]]) -> Result<(), TestCaseError> {
            let mut s = CascadeState::default();
            let mut plant = RigidPlant::default();
            for x in seq {
                let o = cas.update(&mut s, CascadeInput {
                    reference: c(x[0]),
                    position: c(plant.a + 1e-4 * x[1]),
                    measured_accel_torque: c(x[2]),
                });
                prop_assert!(o.output.is_finite());
                plant.step(DRIVE, o.output.to_f64(), x[2]);
            }
            Ok(())
        }
        for (_, cas) in structures::<f64>(DRIVE, position, limit) {
            run(&cas, &seq)?;
        }
        for (_, cas) in structures::<f32>(DRIVE, position, limit) {
            run(&cas, &seq)?;
        }
    }
}

/// Non-finite inputs reach the cascade output (no silent replacement), with and without limit.
#[test]
fn cascade_passes_non_finite() {
    for limit in [None, Some(1.0)] {
        for (name, cas) in structures::<f64>(DRIVE, true, limit) {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for which in 0..2 {
                    let mut s = CascadeState::default();
                    cas.update(&mut s, input(0.0, 0.0));
                    let mut x = [0.0, 0.0];
                    x[which] = bad;
                    let o = cas.update(&mut s, input(x[0], x[1]));
                    assert!(
                        !o.output.is_finite(),
                        "{name} {limit:?} {bad} input {which}"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Linear-analysis interface: export/import and exact linearity with the limit off.

/// Deterministic pseudo-random numbers in [-1, 1) (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// One step from an imported state: returns (output, next exported state).
fn probe<F: Real>(cas: &Cascade<F>, x: &[F], u: [F; 3]) -> (F, Vec<F>) {
    let mut s = CascadeState::default();
    assert_eq!(s.import(cas, x), cas.state_len());
    let o = cas.update(
        &mut s,
        CascadeInput {
            reference: u[0],
            position: u[1],
            measured_accel_torque: u[2],
        },
    );
    let mut next = vec![F::ZERO; CascadeState::<F>::MAX_STATES];
    let n = s.export(cas, &mut next);
    next.truncate(n);
    (o.output, next)
}

fn all_structures<F: Real>(limit: Option<f64>) -> Vec<(String, Cascade<F>)> {
    let mut v = Vec::new();
    for position in [false, true] {
        for (name, cas) in structures::<F>(DRIVE, position, limit) {
            v.push((
                format!("{name} {}", if position { "position" } else { "speed" }),
                cas,
            ));
        }
    }
    v
}

fn export_round_trip<F: Real>() {
    let mut rng = Rng(1);
    for (name, cas) in all_structures::<F>(None) {
        let n = cas.state_len();
        assert!(n <= CascadeState::<F>::MAX_STATES);
        let x: Vec<F> = (0..n).map(|_| c(rng.next())).collect();
        let mut s = CascadeState::default();
        s.import(&cas, &x);
        let mut y = vec![F::ZERO; n + 2];
        assert_eq!(s.export(&cas, &mut y), n, "{name}");
        assert_eq!(&y[..n], &x[..], "{name}");
        // Nothing outside the export is read by the step: the same state imported into a state
        // full of NaN gives bit-identical results.
        let nan = c::<F>(f64::NAN);
        let mut garbage = CascadeState {
            differentiator: DifferentiatorState {
                previous: nan,
                primed: false,
            },
            pi: PiState { integral: nan },
            estimator: EstimatorState {
                speed_prev: nan,
                y1: nan,
                y2: nan,
                x1: nan,
                x2: nan,
                xhat: [nan; 4],
                primed: false,
            },
            dob: DobState { y: nan },
            torque_ref_prev: nan,
        };
        garbage.import(&cas, &x);
        let u = input::<F>(0.3, -0.2);
        let a = cas.update(&mut s, u);
        let b = cas.update(&mut garbage, u);
        assert_eq!(
            a.output.to_f64().to_bits(),
            b.output.to_f64().to_bits(),
            "{name}"
        );
        // position_like marks exactly the differentiator, biquad taps and observer position.
        let mut marks = vec![false; n];
        assert_eq!(s.position_like(&cas, &mut marks), n);
        assert!(marks[0] && !marks[1], "{name}");
        let expected = match &cas.estimator {
            Some(AccelerationEstimator::DoubleDerivative(_)) => 3,
            Some(AccelerationEstimator::Observer(_)) => 2,
            _ => 1,
        };
        assert_eq!(marks.iter().filter(|&&m| m).count(), expected, "{name}");
    }
}

#[test]
fn export_round_trip_f64() {
    export_round_trip::<f64>();
}

#[test]
fn export_round_trip_f32() {
    export_round_trip::<f32>();
}

/// With `torque_limit: None` the step is linear in (state, inputs): homogeneity is checked
/// bit-exactly (scaling by 2 is exact in binary floating point), superposition to `tol` of the
/// largest magnitude involved (a few roundings of sums: 1e-12 in f64, 1e-5 in f32).
fn cascade_step_is_linear<F: Real>(tol: f64) {
    let mut rng = Rng(7);
    for (name, cas) in all_structures::<F>(None) {
        let n = cas.state_len();
        for _ in 0..20 {
            let x1: Vec<F> = (0..n).map(|_| c(rng.next())).collect();
            let x2: Vec<F> = (0..n).map(|_| c(rng.next())).collect();
            let u1: [F; 3] = [c(rng.next()), c(rng.next()), c(rng.next())];
            let u2: [F; 3] = [c(rng.next()), c(rng.next()), c(rng.next())];
            let (y1, n1) = probe(&cas, &x1, u1);
            let (y2, n2) = probe(&cas, &x2, u2);
            let x12: Vec<F> = x1.iter().zip(&x2).map(|(&a, &b)| a + b).collect();
            let u12 = [u1[0] + u2[0], u1[1] + u2[1], u1[2] + u2[2]];
            let (y12, n12) = probe(&cas, &x12, u12);
            let scale = [y1, y2, y12]
                .iter()
                .chain(&n1)
                .chain(&n2)
                .chain(&n12)
                .fold(1.0f64, |a, x| a.max(x.to_f64().abs()));
            let d = (y12 - (y1 + y2)).to_f64().abs();
            assert!(d <= tol * scale, "{name}: {y12:?} vs {:?}", y1 + y2);
            for i in 0..n {
                let d = (n12[i] - (n1[i] + n2[i])).to_f64().abs();
                assert!(d <= tol * scale, "{name} state {i}");
            }
            let two = c::<F>(2.0);
            let x2x: Vec<F> = x1.iter().map(|&a| two * a).collect();
            let (y2x, n2x) = probe(&cas, &x2x, u1.map(|a| two * a));
            assert_eq!(y2x, two * y1, "{name}");
            assert_eq!(
                n2x,
                n1.iter().map(|&a| two * a).collect::<Vec<_>>(),
                "{name}"
            );
        }
    }
    // The check can fail: with a limit that cuts, homogeneity breaks.
    let (_, cas) = &all_structures::<F>(Some(0.5))[0];
    let x = vec![c::<F>(1.0), c(0.4)];
    let (y, _) = probe(cas, &x, [F::ZERO; 3]);
    let (y2, _) = probe(
        cas,
        &x.iter().map(|&a| c::<F>(2.0) * a).collect::<Vec<_>>(),
        [F::ZERO; 3],
    );
    assert_ne!(y2, c::<F>(2.0) * y);
}

#[test]
fn cascade_step_is_linear_without_limit() {
    cascade_step_is_linear::<f64>(1e-12);
    cascade_step_is_linear::<f32>(1e-5);
}

/// The cascade is exactly the composition of its parts in the documented order (bit for bit),
/// for every structure, with a limit that cuts at times, over a random run.
fn cascade_equals_composition<F: Real>() {
    let mut rng = Rng(3);
    for limit in [None, Some(0.5)] {
        for (name, cas) in all_structures::<F>(limit) {
            let mut s = CascadeState::default();
            let (mut ds, mut es, mut ps, mut bs) = (
                DifferentiatorState::default(),
                EstimatorState::default(),
                PiState::default(),
                DobState::default(),
            );
            let mut u_prev = F::ZERO;
            for _ in 0..300 {
                let inp = CascadeInput {
                    reference: c(rng.next()),
                    position: c(0.01 * rng.next()),
                    measured_accel_torque: c(rng.next()),
                };
                let o = cas.update(&mut s, inp);
                let wm = cas.differentiator.update(&mut ds, inp.position);
                let wr = match &cas.mode {
                    Mode::Speed => inp.reference,
                    Mode::Position(p) => p.update(inp.reference, inp.position),
                };
                let mae = cas.estimator.map(|e| {
                    e.update(
                        &mut es,
                        EstimatorInput {
                            position: inp.position,
                            speed: wm,
                            torque_ref_prev: u_prev,
                            measured_accel_torque: inp.measured_accel_torque,
                        },
                    )
                });
                let m2e = cas.dob.map(|d| d.estimate(&bs, wm));
                let pi = cas.pi.update(
                    &mut ps,
                    PiInput {
                        speed_ref: wr,
                        speed_meas: wm,
                        accel_torque: mae.unwrap_or(F::ZERO),
                        disturbance: m2e.unwrap_or(F::ZERO),
                    },
                );
                if let Some(d) = &cas.dob {
                    d.advance(&mut bs, wm, pi.output);
                }
                u_prev = pi.output;
                let expected = CascadeOutput {
                    speed_ref: wr,
                    speed_meas: wm,
                    accel_estimate: mae,
                    disturbance_estimate: m2e,
                    pi,
                    output: pi.output,
                };
                assert_eq!(o, expected, "{name} {limit:?}");
            }
        }
    }
}

#[test]
fn cascade_equals_composition_f64() {
    cascade_equals_composition::<f64>();
}

#[test]
fn cascade_equals_composition_f32() {
    cascade_equals_composition::<f32>();
}

/// In speed mode, shifting every position-like state and the measured position by the same
/// offset changes nothing but those states (which shift by the offset): the absolute-position
/// direction the linear analysis removes. Tolerance 1e-9 of the offset-scaled gains (the biquad
/// taps multiply the offset 1e-2 by gains ~3e4, with cancellation to exactly zero in exact
/// arithmetic).
#[test]
fn position_like_is_offset_invariant_in_speed_mode() {
    let mut rng = Rng(11);
    for (name, cas) in structures::<f64>(DRIVE, false, None) {
        let n = cas.state_len();
        let mut marks = vec![false; n];
        CascadeState::<f64>::default().position_like(&cas, &mut marks);
        let x: Vec<f64> = (0..n).map(|_| rng.next() * 1e-3).collect();
        let u = [rng.next(), rng.next() * 1e-3, rng.next()];
        let offset = 0.0625;
        let xs: Vec<f64> = x
            .iter()
            .zip(&marks)
            .map(|(&v, &m)| if m { v + offset } else { v })
            .collect();
        let (y, nx) = probe(&cas, &x, u);
        let (ys, nxs) = probe(&cas, &xs, [u[0], u[1] + offset, u[2]]);
        let tol = 1e-9 * (1.0 + y.abs());
        assert!((ys - y).abs() <= tol, "{name}: {ys} vs {y}");
        for i in 0..n {
            let shift = if marks[i] { offset } else { 0.0 };
            assert!(
                (nxs[i] - nx[i] - shift).abs() <= 1e-9 * (1.0 + nx[i].abs()),
                "{name} state {i}"
            );
        }
    }
}

/// The fixtures used by the proptest and the benchmark are sane closed loops: on the rigid plant
/// with a load 0.1, each settles (position mode: on the position reference, speed mode: on the
/// speed reference 0.01) with the torque reference equal to the load, to 1e-9 after 2000 samples
/// (all their modes decay faster than 0.985^k). And B with (8) at Km = 1 diverges, as issue 3
/// says of the exact sampled loop.
#[test]
fn fixture_structures_settle() {
    for position in [false, true] {
        for (name, cas) in structures::<f64>(DRIVE, position, None) {
            let (out, _, plant) = closed_loop(&cas, 0.01, 0.1, 2000);
            assert!(
                (out.output - 0.1).abs() < 1e-9,
                "{name} {position}: {}",
                out.output
            );
            let err = if position {
                plant.a - 0.01
            } else {
                plant.w - 0.01
            };
            assert!(err.abs() < 1e-9, "{name} {position}: {err}");
        }
        let ts = DRIVE.t + DRIVE.tei;
        let unstable = cascade::<f64>(
            DRIVE,
            position,
            1.0,
            ts,
            Some(difference(DRIVE)),
            None,
            None,
        );
        let mut plant = RigidPlant::default();
        let mut s = CascadeState::default();
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            let o = unstable.update(&mut s, input(0.01, plant.a));
            peak = peak.max(o.output.abs());
            plant.step(DRIVE, o.output, 0.1);
        }
        assert!(peak > 1e20, "{peak}");
    }
}

/// x86-64 MXCSR access (the denormal-operand flag DE, bit 1, is sticky).
#[cfg(target_arch = "x86_64")]
mod mxcsr {
    pub fn get() -> u32 {
        let mut x = 0u32;
        // SAFETY: stmxcsr only stores the 32-bit control/status register to `x`.
        unsafe { core::arch::asm!("stmxcsr [{}]", in(reg) &mut x, options(nostack)) };
        x
    }
    pub fn set(x: u32) {
        // SAFETY: ldmxcsr loads a value obtained from stmxcsr with only status flags changed.
        unsafe { core::arch::asm!("ldmxcsr [{}]", in(reg) &x, options(nostack)) };
    }
}

/// Regression guard for a measured 4x slowdown: the optimizer speculatively multiplied the
/// uninitialized payload of `dob: None`; when those bytes happened to be a subnormal number, every
/// step took a ~100-cycle microcode assist on x86. The step must read no payload of an absent part.
/// We leave subnormal bytes in every absent payload (assigning `None` over `Some(subnormal)`
/// normally keeps them) and check the denormal-operand flag over a closed-loop run whose own
/// values are all normal. Meaningful in release builds (`cargo test --release`: it failed there,
/// "A position false limit None", before the fix); in debug builds, and in the `test-fast`
/// profile whose overflow checks change the code generation, the old code was not speculated
/// either and it passes.
/// A real call, as a drive's control task makes it (the cascade's coefficients read through a
/// reference, the step not inlined into the test loop).
#[cfg(target_arch = "x86_64")]
#[inline(never)]
fn control_step<F: Real>(cas: &Cascade<F>, s: &mut CascadeState<F>, input: &CascadeInput<F>) -> F {
    cas.update(s, *input).output
}

#[cfg(target_arch = "x86_64")]
fn no_subnormal_operands<F: Real>() {
    let tiny = c::<F>(if F::EPSILON.to_f64() < 1e-10 {
        1e-310
    } else {
        1e-40
    });
    assert!(tiny != F::ZERO && tiny.abs() < c(1e-30));
    for position in [false, true] {
        for limit in [None, Some(3.0)] {
            for (name, base) in structures::<F>(DRIVE, position, limit) {
                for aw in [
                    AntiWindup::None,
                    AntiWindup::Clamp,
                    AntiWindup::BackCalculation { gain: c(0.5) },
                ] {
                    let mut cas = base;
                    cas.pi.anti_windup = AntiWindup::BackCalculation { gain: tiny };
                    cas.pi.anti_windup = aw;
                    if cas.dob.is_none() {
                        cas.dob = Some(DisturbanceObserver {
                            pole: tiny,
                            gain: tiny,
                        });
                        cas.dob = None;
                    }
                    let junk = Observer {
                        n: 4,
                        phi: [[tiny; 4]; 4],
                        gamma: [tiny; 4],
                        c: [tiny; 4],
                        l: [tiny; 4],
                        out: [tiny; 4],
                        out_u: tiny,
                    };
                    match cas.estimator {
                        None => {
                            cas.estimator = Some(AccelerationEstimator::Observer(junk));
                            cas.estimator = None;
                        }
                        Some(AccelerationEstimator::Ideal) => {
                            cas.estimator = Some(AccelerationEstimator::Observer(junk));
                            cas.estimator = Some(AccelerationEstimator::Ideal);
                        }
                        _ => {}
                    }
                    if !position {
                        cas.mode = Mode::Position(PositionP { ka: tiny });
                        cas.mode = Mode::Speed;
                    }
                    if limit.is_none() {
                        cas.pi.torque_limit = Some(tiny);
                        cas.pi.torque_limit = None;
                    }
                    let cas = std::hint::black_box(cas);
                    let mut s = CascadeState::default();
                    let mut plant = RigidPlant::default();
                    let before = mxcsr::get();
                    mxcsr::set(before & !0x3f);
                    let mut flags = 0;
                    for _ in 0..200 {
                        let u = control_step(&cas, &mut s, &input(0.01, plant.a));
                        flags |= mxcsr::get() & 0x2;
                        plant.step(DRIVE, u.to_f64(), 0.1);
                        mxcsr::set(mxcsr::get() & !0x3f);
                    }
                    mxcsr::set(before);
                    assert_eq!(
                        flags, 0,
                        "{name} position {position} limit {limit:?} {aw:?}"
                    );
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn no_subnormal_operands_from_absent_parts() {
    no_subnormal_operands::<f32>();
    no_subnormal_operands::<f64>();
}
