//! Integration tests of stiction-control: estimator exactness, closed loops with a hand-written ZOH
//! plant, anti-windup, non-finite robustness (proptest), the linear-analysis interface, and the
//! friction compensation methods (`compensation/`).

#![allow(clippy::needless_range_loop)] // index loops read like the matrix algebra

mod common;
mod compensation;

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
        injected: F::ZERO,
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
    e.validate().unwrap();
    let diff = SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
        tb_over_t: c::<F>(d.tb / d.t),
        fir: None,
    })
    .unwrap();
    let mut ds = SpeedDifferentiatorState::default();
    let mut es = AccelerationEstimatorState::default();
    let exact = true_accel_torque(d);
    let mut worst: f64 = 0.0;
    for k in 0..SAMPLES {
        let am = c::<F>(parabola(k));
        assert_eq!(am.to_f64(), parabola(k), "input not exact");
        let wm = diff.update(&mut ds, am);
        let mae = e.update(
            &mut es,
            AccelerationEstimatorInput {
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
    assert!(
        (out.speed_controller.integral.to_f64() - cas.speed_controller.kw.to_f64() * reference)
            .abs()
            < tol * 100.0
    );

    // Contrast (the test can fail): a P speed controller (no integral) keeps the speed error
    // -m2/Kw without the DOB, and removes it with the DOB. Both P readings: the i-p form with
    // T/TI = 0 and the P form (the same loop at wR = 0).
    for p_only in [
        SpeedController {
            t_over_ti: F::ZERO,
            ..cas.speed_controller
        },
        with_form(cas, SpeedControllerForm::P).speed_controller,
    ] {
        let without = Cascade::try_new(CascadeParams {
            speed_controller: p_only,
            dob: None,
            ..cas.params()
        })
        .unwrap();
        let (out, _, _) = closed_loop(&without, 0.0, m2, 4000);
        let expected = -m2 / cas.speed_controller.kw.to_f64();
        assert!(
            (out.speed_meas.to_f64() - expected).abs() < tol * 10.0,
            "{:?} vs {expected}",
            out.speed_meas
        );
        let with = Cascade::try_new(CascadeParams {
            speed_controller: p_only,
            ..cas.params()
        })
        .unwrap();
        let (out, _, _) = closed_loop(&with, 0.0, m2, 4000);
        assert!(out.speed_meas.to_f64().abs() < tol, "{:?}", out.speed_meas);
    }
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
    assert!((s.estimator.observer.xhat[2] - m2).abs() < 1e-9);
    assert!((plant.a - 0.01).abs() < 1e-9, "a = {}", plant.a);
}

// ---------------------------------------------------------------------------------------------
// Anti-windup under saturation: speed step 0.5 with a torque limit 0.5 on the Table I speed loop.

fn speed_step(aw: AntiWindup<f64>) -> (f64, usize, f64) {
    let d = DRIVE;
    let base = cascade::<f64>(d, false, 0.0, d.t + d.tei, None, None, Some(0.5));
    let cas = Cascade::try_new(CascadeParams {
        speed_controller: SpeedController {
            anti_windup: aw,
            ..base.speed_controller
        },
        ..base.params()
    })
    .unwrap();
    let mut plant = RigidPlant::default();
    let mut s = CascadeState::default();
    let (mut peak, mut saturated, mut max_integral) = (0.0f64, 0usize, 0.0f64);
    for _ in 0..3000 {
        let out = cas.update(&mut s, input(0.5, plant.a));
        // At the limit (Clamp stops the integral exactly there, so its output is not "cut").
        saturated += (out.output.abs() >= 0.5 * (1.0 - 1e-12)) as usize;
        assert_eq!(
            out.speed_controller.saturated,
            out.speed_controller.unlimited.abs() > 0.5
        );
        peak = peak.max(plant.w);
        max_integral = max_integral.max(s.speed_controller.integral.abs());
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
        .speed_controller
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
        .prop_map(|(n, phi, gamma, c3, l, out, out_u)| {
            Observer::try_new(ObserverParams {
                n,
                phi,
                gamma,
                c: [1.0, c3[0], c3[1], c3[2]],
                l,
                out,
                out_u,
            })
            .unwrap()
        })
}

fn random_estimator() -> impl Strategy<Value = AccelerationEstimator<f64>> {
    prop_oneof![
        Just(AccelerationEstimator::Ideal),
        (1e-3..1e4f64).prop_map(|tm_over_t| AccelerationEstimator::Difference(
            DifferenceEstimator::try_new(DifferenceEstimatorParams { tm_over_t }).unwrap()
        )),
        (0.0..0.999f64, 1e-3..1e4f64).prop_map(|(pole, gain)| {
            AccelerationEstimator::FilteredDifference(
                FilteredDifferenceEstimator::try_new(FilteredDifferenceEstimatorParams {
                    pole,
                    gain,
                })
                .unwrap(),
            )
        }),
        // Stable pole pair (radius < 0.99, any angle) and a zero-DC-gain numerator.
        (
            0.0..0.99f64,
            0.0..std::f64::consts::PI,
            -1e5..1e5f64,
            -1e5..1e5f64
        )
            .prop_map(|(r, th, b0, b1)| {
                AccelerationEstimator::DoubleDerivative(
                    Biquad::try_new(BiquadParams {
                        b: [b0, b1, -(b0 + b1)],
                        a: [-2.0 * r * th.cos(), r * r],
                    })
                    .unwrap(),
                )
            }),
        random_observer().prop_map(AccelerationEstimator::Observer),
    ]
}

fn to_f32_estimator(e: &AccelerationEstimator<f64>) -> AccelerationEstimator<f32> {
    match *e {
        AccelerationEstimator::Ideal => AccelerationEstimator::Ideal,
        AccelerationEstimator::Difference(d) => AccelerationEstimator::Difference(
            DifferenceEstimator::try_new(DifferenceEstimatorParams {
                tm_over_t: d.tm_over_t as f32,
            })
            .unwrap(),
        ),
        AccelerationEstimator::FilteredDifference(d) => AccelerationEstimator::FilteredDifference(
            FilteredDifferenceEstimator::try_new(FilteredDifferenceEstimatorParams {
                pole: d.pole as f32,
                gain: d.gain as f32,
            })
            .unwrap(),
        ),
        AccelerationEstimator::DoubleDerivative(b) => {
            let b0 = b.b[0] as f32;
            let b1 = b.b[1] as f32;
            AccelerationEstimator::DoubleDerivative(
                Biquad::try_new(BiquadParams {
                    b: [b0, b1, -(b0 + b1)],
                    a: b.a.map(|x| x as f32),
                })
                .unwrap(),
            )
        }
        AccelerationEstimator::Observer(o) => AccelerationEstimator::Observer(observer_to(&o)),
    }
}

fn random_form() -> impl Strategy<Value = SpeedControllerForm> {
    prop_oneof![
        Just(SpeedControllerForm::Ip),
        Just(SpeedControllerForm::Pi),
        Just(SpeedControllerForm::P),
    ]
}

fn random_controller() -> impl Strategy<Value = SpeedController<f64>> {
    (
        random_form(),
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
        .prop_map(|(form, t_over_ti, kw, km, output_limit, anti_windup)| {
            SpeedController::try_new(SpeedControllerParams {
                form,
                t_over_ti: if form.has_integral() { t_over_ti } else { 0.0 },
                kw,
                km,
                output_limit,
                anti_windup,
            })
            .unwrap()
        })
}

fn controller_to_f32(p: &SpeedController<f64>) -> SpeedController<f32> {
    SpeedController::try_new(SpeedControllerParams {
        form: p.form,
        t_over_ti: p.t_over_ti as f32,
        kw: p.kw as f32,
        km: p.km as f32,
        output_limit: p.output_limit.map(|x| x as f32),
        anti_windup: match p.anti_windup {
            AntiWindup::None => AntiWindup::None,
            AntiWindup::Clamp => AntiWindup::Clamp,
            AntiWindup::BackCalculation { gain } => {
                AntiWindup::BackCalculation { gain: gain as f32 }
            }
        },
    })
    .unwrap()
}

/// FIR coefficients: 1..=8 weights in [-0.5, 1] normalized to sum 1 (the first weight >= 0.5 so
/// that the sum stays away from 0).
fn random_fir() -> impl Strategy<Value = Vec<f64>> {
    (
        0.5..1.0f64,
        prop::collection::vec(-0.5..1.0f64, 0..MAX_FIR_TAPS),
    )
        .prop_map(|(c0, rest)| {
            let mut c = vec![c0];
            c.extend(rest.iter().map(|&x| x / 8.0));
            let sum: f64 = c.iter().sum();
            c.iter().map(|&x| x / sum).collect()
        })
}

fn speed_differentiator<F: Real>(tb_over_t: f64, fir: Option<&[f64]>) -> SpeedDifferentiator<F> {
    let taps: Option<Vec<F>> = fir.map(|f| f.iter().map(|&x| c(x)).collect());
    SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
        tb_over_t: c(tb_over_t),
        fir: taps.map(|t| PositionFir::try_new(PositionFirParams { coefficients: &t }).unwrap()),
    })
    .unwrap()
}

/// The scalar parts of one random configuration (f64; converted for f32).
#[derive(Clone, Debug)]
struct Parts {
    ka: f64,
    tb_over_t: f64,
    fir: Option<Vec<f64>>,
    dob: (f64, f64),
    output_gain: f64,
}

/// Step every component over a sequence; assert every output is finite. Returns nothing: a
/// non-finite value fails the test.
fn all_components_finite<F: Real>(
    p: &Parts,
    controller: SpeedController<F>,
    est: AccelerationEstimator<F>,
    seq: &[[f64; 4]],
) -> Result<(), TestCaseError> {
    let pp = PositionP::try_new(PositionPParams { ka: c(p.ka) }).unwrap();
    let diff = speed_differentiator::<F>(p.tb_over_t, p.fir.as_deref());
    let dob = DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: c(p.dob.0),
        gain: c(p.dob.1),
    })
    .unwrap();
    controller.validate().unwrap();
    est.validate().unwrap();
    let mut ds = SpeedDifferentiatorState::default();
    let mut ps = SpeedControllerState::default();
    let mut es = AccelerationEstimatorState::default();
    let mut bs = DisturbanceObserverState::default();
    for x in seq {
        let [a, b, u, m] = x.map(c::<F>);
        let wr = pp.update(
            &mut PositionPState,
            PositionPInput {
                reference: a,
                position: b,
            },
        );
        prop_assert!(wr.is_finite());
        let wm = diff.update(&mut ds, a);
        prop_assert!(wm.is_finite());
        let o = controller.update(
            &mut ps,
            SpeedControllerInput {
                speed_ref: b,
                speed_meas: wm,
                accel_torque: u,
                disturbance: m,
                ..Default::default()
            },
        );
        prop_assert!(o.output.is_finite() && o.unlimited.is_finite() && ps.integral.is_finite());
        if let Some(limit) = controller.output_limit {
            // The limit holds, and the flag says exactly when it cut.
            prop_assert!(o.output.abs() <= limit);
            prop_assert_eq!(o.saturated, o.unlimited.abs() > limit);
        } else {
            prop_assert!(o.output == o.unlimited && !o.saturated);
        }
        let e = est.update(
            &mut es,
            AccelerationEstimatorInput {
                position: a,
                speed: wm,
                torque_ref_prev: u,
                measured_accel_torque: m,
            },
        );
        prop_assert!(e.is_finite());
        let m2e = dob.update(
            &mut bs,
            DisturbanceObserverInput {
                speed: wm,
                torque_ref_prev: u,
            },
        );
        prop_assert!(m2e.is_finite() && bs.y.is_finite());
    }
    // The cascade feeds its own output back (m1R[k-1] into the observer, m1R[k] into the DOB), so
    // a random, unstable combination may grow over many samples: a property of the design, not of
    // the step. The step itself: from any bounded state and bounded inputs, a finite output and a
    // finite next state.
    let cas = Cascade::try_new(CascadeParams {
        mode: Mode::Position(pp),
        differentiator: diff,
        speed_controller: controller,
        estimator: Some(est),
        dob: Some(dob),
        output_gain: c(p.output_gain),
    })
    .unwrap();
    let speed = Cascade::try_new(CascadeParams {
        mode: Mode::Speed,
        ..cas.params()
    })
    .unwrap();
    for cas in [cas, speed] {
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
                    injected: c(x[3]),
                },
            );
            prop_assert!(
                o.output.is_finite() && o.speed_meas.is_finite() && o.speed_ref.is_finite()
            );
            prop_assert!(o.applied.is_finite() && o.controller_output.is_finite());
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

/// Every benchmark structure and every variant of the drive's own controller.
fn bench_structures<F: Real>(
    position: bool,
    limit: Option<f64>,
) -> Vec<(&'static str, Cascade<F>)> {
    let mut v = structures::<F>(DRIVE, position, limit);
    v.extend(variants::<F>(DRIVE, position, limit));
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn components_never_non_finite(
        ka in 1e-3..1e3f64,
        tb_over_t in 1.0..1e4f64,
        fir in prop::option::of(random_fir()),
        controller in random_controller(),
        est in random_estimator(),
        dob_pole in 0.0..0.999f64,
        dob_gain in 1e-3..1e3f64,
        output_gain in 1e-2..1e2f64,
        seq in prop::collection::vec(prop::array::uniform4(bounded()), 1..64),
    ) {
        let p = Parts { ka, tb_over_t, fir, dob: (dob_pole, dob_gain), output_gain };
        all_components_finite::<f64>(&p, controller, est, &seq)?;
        all_components_finite::<f32>(&p, controller_to_f32(&controller), to_f32_estimator(&est), &seq)?;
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
                    injected: c(0.01 * x[1]),
                });
                prop_assert!(o.output.is_finite());
                plant.step(DRIVE, o.output.to_f64(), x[2]);
            }
            Ok(())
        }
        for (_, cas) in bench_structures::<f64>(position, limit) {
            run(&cas, &seq)?;
        }
        for (_, cas) in bench_structures::<f32>(position, limit) {
            run(&cas, &seq)?;
        }
    }

    /// Without a limit every form is linear in (integral state, inputs): superposition to 1e-12
    /// of the magnitudes involved, homogeneity (scaling by 2) bit for bit.
    #[test]
    fn controller_forms_are_linear_without_limit(
        form in random_form(),
        gains in prop::array::uniform3(0.0..10.0f64),
        i in prop::array::uniform2(bounded()),
        x in prop::array::uniform4(bounded()),
        y in prop::array::uniform4(bounded()),
    ) {
        let sc = SpeedController::try_new(SpeedControllerParams {
            form,
            t_over_ti: if form.has_integral() { gains[0] } else { 0.0 },
            kw: gains[1],
            km: gains[2],
            output_limit: None,
            anti_windup: AntiWindup::Clamp,
        }).unwrap();
        let inp = |v: [f64; 4]| SpeedControllerInput {
            speed_ref: v[0], speed_meas: v[1], accel_torque: v[2], disturbance: v[3],
            ..Default::default()
        };
        let step = |i0: f64, v: [f64; 4]| {
            let mut s = SpeedControllerState { integral: i0 };
            let o = sc.update(&mut s, inp(v));
            (o.output, s.integral)
        };
        let (u1, s1) = step(i[0], x);
        let (u2, s2) = step(i[1], y);
        let xy: [f64; 4] = core::array::from_fn(|k| x[k] + y[k]);
        let (u12, s12) = step(i[0] + i[1], xy);
        let scale = [u1, u2, u12, s1, s2, s12, 1.0].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        prop_assert!((u12 - (u1 + u2)).abs() <= 1e-12 * scale);
        prop_assert!((s12 - (s1 + s2)).abs() <= 1e-12 * scale);
        let (u2x, s2x) = step(2.0 * i[0], x.map(|v| 2.0 * v));
        prop_assert_eq!((u2x, s2x), (2.0 * u1, 2.0 * s1));
        if form == SpeedControllerForm::P {
            prop_assert_eq!(s1, i[0]); // no integral: the state is not touched
        }
    }

    /// The FIR speed is `(TB/T)(af[k] - af[k-1])` with `af[k] = sum_i c_i am[k-i]` and
    /// `am[-i] = am[0]` (the literal formula, in f64 to 1e-9 of the position scale times TB/T).
    #[test]
    fn fir_speed_is_the_difference_of_the_filtered_position(
        fir in random_fir(),
        tb_over_t in 1.0..1e3f64,
        seq in prop::collection::vec(-1.0..1.0f64, 1..50),
    ) {
        let d = speed_differentiator::<f64>(tb_over_t, Some(&fir));
        let mut s = SpeedDifferentiatorState::default();
        let am = |k: isize| seq[k.max(0) as usize];
        let af = |k: isize| -> f64 { fir.iter().enumerate().map(|(i, c)| c * am(k - i as isize)).sum() };
        let scale: f64 = fir.iter().map(|c| c.abs()).sum();
        for k in 0..seq.len() as isize {
            let wm = d.update(&mut s, seq[k as usize]);
            let literal = tb_over_t * (af(k) - af(k - 1));
            prop_assert!((wm - literal).abs() <= 1e-12 * tb_over_t * scale * 8.0, "k = {}", k);
        }
    }
}

/// Non-finite inputs reach the cascade output (no silent replacement), with and without limit.
#[test]
fn cascade_passes_non_finite() {
    for limit in [None, Some(1.0)] {
        for (name, cas) in bench_structures::<f64>(true, limit) {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for which in 0..3 {
                    let mut s = CascadeState::default();
                    cas.update(&mut s, input(0.0, 0.0));
                    let mut x = [0.0, 0.0, 0.0];
                    x[which] = bad;
                    let o = cas.update(
                        &mut s,
                        CascadeInput {
                            injected: x[2],
                            ..input(x[0], x[1])
                        },
                    );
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
            injected: F::ZERO,
        },
    );
    let mut next = vec![F::ZERO; CascadeState::<F>::MAX_STATES];
    let n = s.export(cas, &mut next);
    next.truncate(n);
    (o.output, next)
}

/// The largest layout: 8 FIR taps, B with the 4-state observer, C (15 states).
fn largest<F: Real>(position: bool, limit: Option<f64>) -> Cascade<F> {
    let bc = structures::<F>(DRIVE, position, limit)[8].1;
    with_fir(bc, &[0.125; 8])
}

fn all_structures<F: Real>(limit: Option<f64>) -> Vec<(String, Cascade<F>)> {
    let mut v = Vec::new();
    for position in [false, true] {
        let mut list = bench_structures::<F>(position, limit);
        list.push(("B-observer4+C-fir8", largest(position, limit)));
        list.push((
            "B-observer4+C-p-fir8",
            with_form(largest(position, limit), SpeedControllerForm::P),
        ));
        for (name, cas) in list {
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
    let mut longest = 0;
    for (name, cas) in all_structures::<F>(None) {
        let n = cas.state_len();
        assert!(n <= CascadeState::<F>::MAX_STATES);
        longest = longest.max(n);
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
            differentiator: SpeedDifferentiatorState {
                previous: nan,
                history: [nan; MAX_FIR_TAPS - 1],
                primed: false,
            },
            speed_controller: SpeedControllerState { integral: nan },
            estimator: AccelerationEstimatorState {
                difference: DifferenceEstimatorState { speed_prev: nan },
                filtered_difference: FilteredDifferenceEstimatorState {
                    speed_prev: nan,
                    y1: nan,
                },
                biquad: BiquadState {
                    x1: nan,
                    x2: nan,
                    y1: nan,
                    y2: nan,
                    primed: false,
                },
                observer: ObserverState {
                    xhat: [nan; 4],
                    primed: false,
                },
            },
            dob: DisturbanceObserverState {
                y: nan,
                speed_prev: nan,
            },
            torque_ref_prev: nan,
        };
        garbage.import(&cas, &x);
        let u = input::<F>(0.3, -0.2);
        for _ in 0..3 {
            let a = cas.update(&mut s, u);
            let b = cas.update(&mut garbage, u);
            assert_eq!(
                a.output.to_f64().to_bits(),
                b.output.to_f64().to_bits(),
                "{name}"
            );
        }
        // position_like marks exactly the differentiator, biquad taps and observer position (the
        // FIR history holds position differences).
        let mut marks = vec![false; n];
        assert_eq!(s.position_like(&cas, &mut marks), n);
        assert!(marks[0], "{name}");
        assert!(
            !marks[1..]
                .iter()
                .take(cas.differentiator.state_len())
                .any(|&m| m)
        );
        let expected = match &cas.estimator {
            Some(AccelerationEstimator::DoubleDerivative(_)) => 3,
            Some(AccelerationEstimator::Observer(_)) => 2,
            _ => 1,
        };
        assert_eq!(marks.iter().filter(|&&m| m).count(), expected, "{name}");
    }
    assert_eq!(longest, CascadeState::<F>::MAX_STATES);
}

#[test]
fn export_round_trip_f64() {
    export_round_trip::<f64>();
}

#[test]
fn export_round_trip_f32() {
    export_round_trip::<f32>();
}

/// The export order, entry by entry, for the largest layout and for the P form (no integral).
#[test]
fn export_order() {
    let cas = largest::<f64>(false, None);
    let mut s = CascadeState::default();
    s.differentiator.previous = 1.0;
    s.differentiator.history = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
    s.speed_controller.integral = 9.0;
    s.estimator.observer.xhat = [10.0, 11.0, 12.0, 13.0];
    s.dob.y = 14.0;
    s.torque_ref_prev = 15.0;
    let mut out = [0.0; CascadeState::<f64>::MAX_STATES];
    assert_eq!(s.export(&cas, &mut out), 15);
    assert_eq!(out, core::array::from_fn(|i| (i + 1) as f64));
    let p = with_form(with_fir(cas, &[0.5, 0.5]), SpeedControllerForm::P);
    assert_eq!(p.state_len(), 1 + 1 + 4 + 1 + 1);
    let mut out = [0.0; 8];
    s.export(&p, &mut out);
    assert_eq!(out, [1.0, 2.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0]);
}

/// With `output_limit: None` the step is linear in (state, inputs): homogeneity is checked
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
/// for every structure, with a limit that cuts at times and an injected signal, over a random run.
/// The DOB is stepped standalone (advance with `m1R[k-1]`, `wm[k-1]`, then estimate): the same
/// arithmetic as the cascade's two phases.
fn cascade_equals_composition<F: Real>() {
    let mut rng = Rng(3);
    for limit in [None, Some(0.5)] {
        for (name, cas) in all_structures::<F>(limit) {
            let mut s = CascadeState::default();
            let mut ds = SpeedDifferentiatorState::default();
            let mut es = AccelerationEstimatorState::default();
            let mut ps = SpeedControllerState::default();
            let mut bs = DisturbanceObserverState::default();
            let g = cas.output_gain();
            let inv = F::ONE / g;
            let mut u_prev = F::ZERO;
            for _ in 0..300 {
                let inp = CascadeInput {
                    reference: c(rng.next()),
                    position: c(0.01 * rng.next()),
                    measured_accel_torque: c(rng.next()),
                    injected: c(0.1 * rng.next()),
                };
                let o = cas.update(&mut s, inp);
                let wm = cas.differentiator.update(&mut ds, inp.position);
                let wr = match &cas.mode {
                    Mode::Speed => inp.reference,
                    Mode::Position(p) => p.update(
                        &mut PositionPState,
                        PositionPInput {
                            reference: inp.reference,
                            position: inp.position,
                        },
                    ),
                };
                let mae = cas.estimator.map(|e| {
                    e.update(
                        &mut es,
                        AccelerationEstimatorInput {
                            position: inp.position,
                            speed: wm,
                            torque_ref_prev: u_prev,
                            measured_accel_torque: inp.measured_accel_torque,
                        },
                    )
                });
                let m2e = cas.dob.map(|d| {
                    d.update(
                        &mut bs,
                        DisturbanceObserverInput {
                            speed: wm,
                            torque_ref_prev: u_prev,
                        },
                    )
                });
                let sc = cas.speed_controller.update(
                    &mut ps,
                    SpeedControllerInput {
                        speed_ref: wr,
                        speed_meas: wm,
                        accel_torque: mae.unwrap_or(F::ZERO) * inv,
                        disturbance: m2e.unwrap_or(F::ZERO) * inv,
                        ..Default::default()
                    },
                );
                let applied = sc.output + inp.injected;
                u_prev = g * applied;
                let expected = CascadeOutput {
                    speed_ref: wr,
                    speed_meas: wm,
                    accel_estimate: mae,
                    disturbance_estimate: m2e,
                    speed_controller: sc,
                    controller_output: sc.output,
                    applied,
                    output: u_prev,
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
    let mut list = bench_structures::<f64>(false, None);
    list.push(("B-observer4+C-fir8", largest(false, None)));
    for (name, cas) in list {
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
/// (all their modes decay faster than 0.985^k). And B with (8) at Km = 1 diverges, as the analysis
/// of the exact sampled loop shows.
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

/// The variants settle too: with an integral on the reference with the load as torque; the P form
/// (no integral) with its proportional droop. Speed mode: `w = wR - m2/Kw`; position mode: the
/// P speed loop needs `wR = m2/Kw`, i.e. a position error `m2/(Kw Ka)`. 4000 samples (the FIR
/// filters add lag).
#[test]
fn variants_settle() {
    let m2 = 0.1;
    for position in [false, true] {
        for (name, cas) in variants::<f64>(DRIVE, position, None) {
            let (out, _, plant) = closed_loop(&cas, 0.01, m2, 4000);
            assert!(
                (out.output - m2).abs() < 1e-9,
                "{name} {position}: {}",
                out.output
            );
            let kw = cas.speed_controller.kw;
            let err = match (position, cas.speed_controller.form) {
                (false, SpeedControllerForm::P) => plant.w - (0.01 - m2 / kw),
                (false, _) => plant.w - 0.01,
                (true, SpeedControllerForm::P) => {
                    let ka = match cas.mode {
                        Mode::Position(p) => p.ka,
                        Mode::Speed => unreachable!(),
                    };
                    plant.a - (0.01 - m2 / (kw * ka))
                }
                (true, _) => plant.a - 0.01,
            };
            assert!(err.abs() < 1e-9, "{name} {position}: {err}");
        }
    }
}

/// The output gain is only a change of units: the cascade with `g = 2^j` and every controller
/// gain and the limit divided by `g` gives the same torque bit for bit (scaling by a power of 2 is
/// exact), with the limit cutting at times, and `applied = m1R / g`.
#[test]
fn output_gain_is_a_change_of_units() {
    fn run<F: Real>() {
        for limit in [None, Some(0.05)] {
            for position in [false, true] {
                for (name, base) in bench_structures::<F>(position, limit) {
                    if base.output_gain() != F::ONE {
                        continue;
                    }
                    for g in [0.25, 2.0, 8.0] {
                        let scaled = with_gain(base, g);
                        let (mut s1, mut s2) = (CascadeState::default(), CascadeState::default());
                        let mut plant = RigidPlant::default();
                        for k in 0..600 {
                            let inp = input::<F>(if k < 300 { 0.01 } else { -0.02 }, plant.a);
                            let a = base.update(
                                &mut s1,
                                CascadeInput {
                                    injected: c(0.001),
                                    ..inp
                                },
                            );
                            let b = scaled.update(
                                &mut s2,
                                CascadeInput {
                                    injected: c(0.001 / g),
                                    ..inp
                                },
                            );
                            let inv = c::<F>(1.0 / g);
                            assert_eq!(b.output, a.output, "{name} g = {g} k = {k}");
                            assert_eq!(b.applied, a.applied * inv, "{name} g = {g} k = {k}");
                            assert_eq!(b.controller_output, a.controller_output * inv);
                            assert_eq!(b.speed_controller.saturated, a.speed_controller.saturated);
                            plant.step(DRIVE, b.output.to_f64(), 0.02);
                        }
                    }
                }
            }
        }
    }
    run::<f64>();
    run::<f32>();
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
            for (name, base) in bench_structures::<F>(position, limit) {
                for aw in [
                    AntiWindup::None,
                    AntiWindup::Clamp,
                    AntiWindup::BackCalculation { gain: c(0.5) },
                ] {
                    let mut cas = base;
                    cas.speed_controller.anti_windup = AntiWindup::BackCalculation { gain: tiny };
                    cas.speed_controller.anti_windup = aw;
                    if cas.differentiator.fir.is_none() {
                        let junk = [F::ONE, tiny, -tiny];
                        cas.differentiator.fir = Some(
                            PositionFir::try_new(PositionFirParams {
                                coefficients: &junk,
                            })
                            .unwrap(),
                        );
                        cas.differentiator.fir = None;
                    }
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
                        cas.speed_controller.output_limit = Some(tiny);
                        cas.speed_controller.output_limit = None;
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

// ---------------------------------------------------------------------------------------------
// Bit-identity of the paper's configuration (i-p form, eq. (1), output gain 1, nothing injected)
// with the formulas as they were before the speed-controller forms, FIR filter and output gain
// existed: a reference implementation of that step, written out here.

mod before {
    use stiction_control::*;

    /// The state of the former cascade.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct State<F> {
        pub previous: F,
        pub primed: bool,
        pub integral: F,
        pub estimator: AccelerationEstimatorState<F>,
        pub dob_y: F,
        pub torque_ref_prev: F,
    }

    /// The former `ModifiedPi::update` (integral on the error, proportional on the feedback,
    /// `torque_limit`, anti-windup): returns (integral, unlimited, output, saturated).
    fn modified_pi<F: Real>(
        pi: &SpeedController<F>,
        state_integral: &mut F,
        speed_ref: F,
        speed_meas: F,
        accel_torque: F,
        disturbance: F,
    ) -> (F, F, F, bool) {
        let increment = pi.t_over_ti * (speed_ref - speed_meas);
        let proportional = -(pi.kw * speed_meas);
        let acceleration = -(pi.km * accel_torque);
        let rest = proportional + acceleration + disturbance;
        let mut integral = *state_integral + increment;
        let mut unlimited = integral + rest;
        let Some(limit) = pi.output_limit else {
            *state_integral = integral;
            return (integral, unlimited, unlimited, false);
        };
        if let AntiWindup::Clamp = pi.anti_windup
            && increment.is_finite()
        {
            if increment > F::ZERO && unlimited > limit {
                let room = limit - rest;
                integral = if room > *state_integral {
                    room
                } else {
                    *state_integral
                };
                unlimited = integral + rest;
            } else if increment < F::ZERO && unlimited < -limit {
                let room = -limit - rest;
                integral = if room < *state_integral {
                    room
                } else {
                    *state_integral
                };
                unlimited = integral + rest;
            }
        }
        let (output, saturated) = if !unlimited.is_finite() {
            (unlimited, false)
        } else if unlimited > limit {
            (limit, true)
        } else if unlimited < -limit {
            (-limit, true)
        } else {
            (unlimited, false)
        };
        *state_integral = if let AntiWindup::BackCalculation { gain } = pi.anti_windup {
            integral + gain * (output - unlimited)
        } else {
            integral
        };
        (integral, unlimited, output, saturated)
    }

    /// The former `Cascade::update`: returns (output, integral, unlimited, saturated, wm, wR).
    pub fn step<F: Real>(
        cas: &Cascade<F>,
        s: &mut State<F>,
        reference: F,
        position: F,
        mam: F,
    ) -> (F, F, F, bool, F, F) {
        if !s.primed {
            s.previous = position;
            s.primed = true;
        }
        let wm = cas.differentiator.tb_over_t * (position - s.previous);
        s.previous = position;
        let wr = match cas.mode {
            Mode::Position(p) => p.ka * (reference - position),
            Mode::Speed => reference,
        };
        let mae = cas.estimator.map(|e| {
            e.update(
                &mut s.estimator,
                AccelerationEstimatorInput {
                    position,
                    speed: wm,
                    torque_ref_prev: s.torque_ref_prev,
                    measured_accel_torque: mam,
                },
            )
        });
        let m2e = cas.dob.map(|d| s.dob_y - d.gain * wm);
        let (integral, unlimited, output, saturated) = modified_pi(
            &cas.speed_controller,
            &mut s.integral,
            wr,
            wm,
            mae.unwrap_or(F::ZERO),
            m2e.unwrap_or(F::ZERO),
        );
        if let Some(d) = cas.dob {
            s.dob_y = d.pole * s.dob_y + (F::ONE - d.pole) * (output + d.gain * wm);
        }
        s.torque_ref_prev = output;
        (output, integral, unlimited, saturated, wm, wr)
    }
}

/// Every structure of the paper, both modes, with and without a limit that cuts, every
/// anti-windup, in closed loop with noise and load steps (starting at rest, where signed zeros
/// occur): the output, the breakdown and the states equal the former step's bit for bit.
fn bit_identical_to_before<F: Real>() {
    let bits = |x: F| x.to_f64().to_bits();
    let mut rng = Rng(5);
    for position in [false, true] {
        for limit in [None, Some(0.3)] {
            for (name, base) in structures::<F>(DRIVE, position, limit) {
                for aw in [
                    AntiWindup::None,
                    AntiWindup::Clamp,
                    AntiWindup::BackCalculation { gain: c(0.5) },
                ] {
                    let cas = Cascade::try_new(CascadeParams {
                        speed_controller: SpeedController {
                            anti_windup: aw,
                            ..base.speed_controller
                        },
                        ..base.params()
                    })
                    .unwrap();
                    assert_eq!(cas.speed_controller.form, SpeedControllerForm::Ip);
                    assert!(cas.differentiator.fir.is_none() && cas.output_gain() == F::ONE);
                    let mut s = CascadeState::default();
                    let mut r = before::State::default();
                    let mut plant = RigidPlant::default();
                    for k in 0..1500 {
                        let reference = match k {
                            0..10 => 0.0,
                            10..700 => 0.02,
                            _ => -0.01,
                        };
                        let load = if k > 400 { 0.05 } else { 0.0 };
                        let noise = if k > 20 { 1e-6 * rng.next() } else { 0.0 };
                        let inp = CascadeInput {
                            reference: c::<F>(reference),
                            position: c(plant.a + noise),
                            measured_accel_torque: c(0.25 * rng.next()),
                            injected: F::ZERO,
                        };
                        let o = cas.update(&mut s, inp);
                        let (u, i, unl, sat, wm, wr) = before::step(
                            &cas,
                            &mut r,
                            inp.reference,
                            inp.position,
                            inp.measured_accel_torque,
                        );
                        let at = || format!("{name} position {position} {limit:?} {aw:?} k {k}");
                        assert_eq!(bits(o.output), bits(u), "{}", at());
                        assert_eq!(bits(o.controller_output), bits(u), "{}", at());
                        assert_eq!(bits(o.applied), bits(u), "{}", at());
                        assert_eq!(bits(o.speed_controller.integral), bits(i), "{}", at());
                        assert_eq!(bits(o.speed_controller.unlimited), bits(unl), "{}", at());
                        assert_eq!(o.speed_controller.saturated, sat, "{}", at());
                        assert_eq!(
                            (bits(o.speed_meas), bits(o.speed_ref)),
                            (bits(wm), bits(wr)),
                            "{}",
                            at()
                        );
                        assert_eq!(
                            (
                                bits(s.speed_controller.integral),
                                bits(s.dob.y),
                                bits(s.torque_ref_prev),
                                bits(s.differentiator.previous)
                            ),
                            (
                                bits(r.integral),
                                bits(r.dob_y),
                                bits(r.torque_ref_prev),
                                bits(r.previous)
                            ),
                            "{}",
                            at()
                        );
                        assert_eq!(s.estimator, r.estimator, "{}", at());
                        plant.step(DRIVE, o.output.to_f64(), load);
                    }
                }
            }
        }
    }
}

#[test]
fn bit_identical_to_before_f64() {
    bit_identical_to_before::<f64>();
}

#[test]
fn bit_identical_to_before_f32() {
    bit_identical_to_before::<f32>();
}
