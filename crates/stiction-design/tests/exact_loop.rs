//! The exact discrete loop: defaults stable (table of the README), known-unstable cases detected,
//! reference values of the damping optimum, H2 gain, poles, stiffness, bad inputs.

use nalgebra::{Complex, DMatrix};
use stiction_design::analysis::continuous_step;
use stiction_design::closed_loop::{
    INPUT_LOAD, INPUT_NOISE, OUTPUT_MEASURED_SPEED, OUTPUT_POSITION, OUTPUT_SPEED,
    OUTPUT_TORQUE_REF,
};
use stiction_design::linalg::{balanced, certainly_unstable, eigenvalues};
use stiction_design::*;

fn request(mode: LoopMode, s: Structure) -> DesignRequest {
    DesignRequest::new(Drive::default(), mode, s)
}

/// Every default design (default drive) as printed by
/// `cargo run --release --example defaults_table` and pasted into the README: the filter constant
/// chosen by the default rule (ms; 0 = none), `Km`, the largest |z| and the H2 noise gain.
const DEFAULTS: [(LoopMode, &str, f64, f64, f64, f64); 14] = [
    (LoopMode::Speed, "A", 0.0, 0.00, 0.75342, 5.4720e4),
    (LoopMode::Speed, "B/ideal", 0.0, 0.60, 0.65600, 2.0164e5),
    (
        LoopMode::Speed,
        "B/difference",
        0.0,
        0.30,
        0.66862,
        1.7498e5,
    ),
    (
        LoopMode::Speed,
        "B/filtered-difference",
        1.0,
        0.35,
        0.84519,
        1.0571e5,
    ),
    (
        LoopMode::Speed,
        "B/double-derivative",
        1.0,
        0.25,
        0.84961,
        8.8017e4,
    ),
    (LoopMode::Speed, "B/observer", 2.0, 0.60, 0.65600, 2.4637e5),
    (LoopMode::Speed, "C", 7.0, 0.00, 0.84991, 7.5974e4),
    (LoopMode::Position, "A", 0.0, 0.00, 0.86243, 5.4736e4),
    (LoopMode::Position, "B/ideal", 0.0, 0.60, 0.81399, 2.0248e5),
    (
        LoopMode::Position,
        "B/difference",
        0.0,
        0.30,
        0.81383,
        1.7472e5,
    ),
    (
        LoopMode::Position,
        "B/filtered-difference",
        1.0,
        0.35,
        0.90506,
        1.0566e5,
    ),
    (
        LoopMode::Position,
        "B/double-derivative",
        1.0,
        0.25,
        0.90956,
        8.7986e4,
    ),
    (
        LoopMode::Position,
        "B/observer",
        2.0,
        0.60,
        0.81399,
        2.4728e5,
    ),
    (LoopMode::Position, "C", 7.0, 0.00, 0.90919, 7.5950e4),
];

#[test]
fn every_default_is_stable_and_matches_the_readme_table() {
    let mut n = 0;
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in Structure::ALL {
            let d = design(&request(mode, s)).unwrap();
            assert!(d.accepted() && !d.forced);
            assert!(d.check.poles.iter().all(|p| p.norm() < 1.0));
            let &(_, _, filter_ms, km, max_z, noise) = DEFAULTS
                .iter()
                .find(|(m, name, ..)| *m == mode && *name == s.name())
                .unwrap();
            let name = s.name();
            // The default rules pick filters on a grid of whole sampling times and Km on a
            // 0.05 grid: the chosen values are exact grid points.
            let f = d.filters;
            let chosen = f.tf.or(f.tf1).or(f.tf2).or(f.teo).unwrap_or(0.0);
            assert!(
                (chosen * 1e3 - filter_ms).abs() < 1e-9,
                "{mode:?} {name}: filter {chosen}"
            );
            assert!(
                (d.tuning.km - km).abs() < 1e-9,
                "{mode:?} {name}: km {}",
                d.tuning.km
            );
            // The README prints 5 decimals: half a unit of the last digit.
            assert!(
                (d.check.max_pole_magnitude - max_z).abs() <= 5e-6,
                "{mode:?} {name}: {} vs {max_z}",
                d.check.max_pole_magnitude
            );
            // The noise gain is printed with 5 significant digits: half a unit of the last one.
            let a = analyze(&d).unwrap();
            assert!(
                (a.noise_gain - noise).abs() <= 0.5e-4 * noise,
                "{mode:?} {name}: noise gain {} vs {noise}",
                a.noise_gain
            );
            // The default rule demands damping >= 0.4 of every significant pole.
            assert!(d.check.least_damping >= 0.4, "{mode:?} {name}");
            n += 1;
        }
    }
    assert_eq!(n, 14);
}

#[test]
fn difference_estimator_at_km_one_is_unstable() {
    for (mode, want) in [(LoopMode::Speed, 1.18903), (LoopMode::Position, 1.19340)] {
        let mut r = request(
            mode,
            Structure::AccelerationFeedback(EstimatorKind::Difference),
        );
        r.km = Some(1.0);
        match design(&r).unwrap_err() {
            DesignError::Unstable {
                max_pole_magnitude, ..
            } => {
                assert!(
                    (max_pole_magnitude - want).abs() < 1e-4,
                    "{mode:?} {max_pole_magnitude}"
                );
            }
            e => panic!("{e:?}"),
        }
        // The flagged evaluation gives the same figure.
        let d = evaluate(&r).unwrap();
        assert!(!d.accepted() && d.check.max_pole_magnitude > 1.18);
    }
}

#[test]
fn dob_with_one_millisecond_filter_is_unstable() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let mut r = request(mode, Structure::DisturbanceObserver);
        r.tf = Some(1e-3);
        match design(&r).unwrap_err() {
            DesignError::Unstable {
                max_pole_magnitude, ..
            } => {
                assert!(
                    (max_pole_magnitude - 1.048).abs() < 1e-3,
                    "{mode:?} {max_pole_magnitude}"
                );
            }
            e => panic!("{e:?}"),
        }
    }
}

#[test]
fn filtered_difference_with_one_millisecond_filter_is_rejected() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        // Designed with TS = T + Tei + TF1 (our rule): stable but almost undamped -> rejected.
        let mut r = request(
            mode,
            Structure::AccelerationFeedback(EstimatorKind::FilteredDifference),
        );
        r.tf1 = Some(1e-3);
        r.km = Some(1.0);
        match design(&r).unwrap_err() {
            DesignError::PoorlyDamped {
                damping,
                pole_magnitude,
                ..
            } => {
                assert!(
                    damping < 0.05 && pole_magnitude > 0.98 && pole_magnitude < 1.0,
                    "{damping} {pole_magnitude}"
                );
            }
            e => panic!("{e:?}"),
        }
        // Designed as if TF1 were not a lag (TS = T + Tei): unstable, |z| ~ 1.22. Explicit gains
        // are analysed and flagged, not rejected.
        let opt = DampingOptimum::for_mode(mode);
        let t = table_one(mode, &opt, 0.1, 1.0, 1.5e-3, FreeParameter::Km(1.0)).unwrap();
        r.km = None;
        r.gains = Some(ExplicitGains::ip(t.ti, t.kw, 1.0, t.ka));
        let d = design(&r).unwrap();
        assert!(d.forced && !d.accepted());
        assert!(
            d.check.max_pole_magnitude > 1.2 && d.check.max_pole_magnitude < 1.24,
            "{}",
            d.check.max_pole_magnitude
        );
        assert!(analyze(&d).is_err());
    }
}

#[test]
fn damping_optimum_reference_values() {
    // 3rd order, all D = 0.5: 8.1 % overshoot, 2 % settling in 3.3 Te.
    let te = 1.0;
    let p3 = DampingOptimum::SPEED.polynomial(te, 3);
    let s3 = continuous_step(&p3, te, te / 1000.0, 20_000).unwrap();
    assert!(
        (s3.overshoot_percent - 8.1).abs() < 0.05,
        "{}",
        s3.overshoot_percent
    );
    assert!(
        (s3.settling_time_2pc.unwrap() - 3.3).abs() < 0.05,
        "{:?}",
        s3.settling_time_2pc
    );
    // 4th order, D2 = 0.38: no overshoot, 2 % settling in 2.3 Te.
    let p4 = DampingOptimum::POSITION.polynomial(te, 4);
    let s4 = continuous_step(&p4, te, te / 1000.0, 20_000).unwrap();
    assert!(s4.overshoot_percent < 1e-6, "{}", s4.overshoot_percent);
    assert!(
        (s4.settling_time_2pc.unwrap() - 2.3).abs() < 0.05,
        "{:?}",
        s4.settling_time_2pc
    );
    // Independent check of continuous_step: 2nd order 1/(1 + 2 zeta s/wn + s^2/wn^2), zeta = 0.3,
    // wn = 2 (with te = 0.7 to exercise the time normalization):
    // y = 1 - exp(-zeta wn t) (cos(wd t) + zeta/sqrt(1 - zeta^2) sin(wd t)), wd = wn sqrt(1 - zeta^2).
    let (zeta, wn) = (0.3f64, 2.0f64);
    let s2 = continuous_step(&[1.0, 2.0 * zeta / wn, 1.0 / (wn * wn)], 0.7, 0.01, 1000).unwrap();
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    for (t, y) in s2.time.iter().zip(&s2.output) {
        let want = 1.0
            - (-zeta * wn * t).exp()
                * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
        assert!((y - want).abs() < 1e-12, "{t}: {y} vs {want}");
    }
    // Overshoot exp(-pi zeta/sqrt(1 - zeta^2)) = 37.23 %, sampled at 0.01: within 0.01 %.
    let want = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    assert!(
        (s2.overshoot_percent - want).abs() < 0.01,
        "{} vs {want}",
        s2.overshoot_percent
    );
    // Independent check of continuous_step: 1st order 1/(1 + s), y = 1 - exp(-t).
    let s1 = continuous_step(&[1.0, 1.0], 1.0, 0.01, 500).unwrap();
    for (t, y) in s1.time.iter().zip(&s1.output) {
        // 500 propagated steps of an exact one-step map: round-off grows to a few 1e-14.
        assert!((y - (1.0 - (-t).exp())).abs() < 1e-12, "{t}: {y}");
    }
}

#[test]
fn structure_a_position_no_continuous_overshoot_and_discrete_overshoot_reported() {
    let d = design(&request(LoopMode::Position, Structure::Standard)).unwrap();
    let a = analyze(&d).unwrap();
    let c = a.continuous_step.unwrap();
    assert!(c.overshoot_percent < 1e-6, "{}", c.overshoot_percent);
    // The exact sampled loop's overshoot is reported; the README states it is below 0.001 %.
    let o = a.step.overshoot_percent;
    assert!(o.is_finite() && (0.0..1e-3).contains(&o), "{o}");
    // It does settle, in the same range as the continuous 2.3 Te.
    let ts = a.step.settling_time_2pc.unwrap() / d.tuning.te;
    assert!(ts > 1.5 && ts < 4.0, "{ts}");
}

#[test]
fn h2_noise_gain_equals_impulse_response_sum() {
    for s in [
        Structure::Standard,
        Structure::AccelerationFeedback(EstimatorKind::Observer),
    ] {
        let d = design(&request(LoopMode::Position, s)).unwrap();
        let lp = ClosedLoop::new(&d.request.drive, LoopMode::Position, &d.cascade).unwrap();
        let h2 = lp.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF).unwrap();
        let x0 = nalgebra::DVector::zeros(lp.order());
        let n = 20_000; // max |z| < 0.91: 0.91^20000 is far below round-off
        let y = lp.simulate(&x0, n, |k| if k == 0 { [0.0, 0.0, 1.0] } else { [0.0; 3] });
        let sum: f64 = y.iter().map(|v| v[OUTPUT_TORQUE_REF].powi(2)).sum();
        assert!(
            (h2 - sum.sqrt()).abs() <= 1e-9 * h2,
            "{}: {h2} vs {}",
            s.name(),
            sum.sqrt()
        );
    }
}

/// Characteristic polynomial by Faddeev-LeVerrier (ascending, monic), roots by Durand-Kerner:
/// an algorithm independent of the Schur iteration.
fn charpoly_roots(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let mut m = DMatrix::<f64>::zeros(n, n);
    for k in 1..=n {
        m = a * &m + DMatrix::identity(n, n) * c[n - k + 1];
        c[n - k] = -(a * &m).trace() / k as f64;
    }
    let mut r: Vec<Complex<f64>> = (0..n)
        .map(|k| Complex::from_polar(0.9, 0.4 + k as f64 * 2.0 * std::f64::consts::PI / n as f64))
        .collect();
    let eval = |z: Complex<f64>| {
        c.iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &ci| acc * z + ci)
    };
    for _ in 0..2000 {
        for i in 0..n {
            let mut den = Complex::new(1.0, 0.0);
            for j in 0..n {
                if i != j {
                    den *= r[i] - r[j];
                }
            }
            let ri = r[i];
            r[i] = ri - eval(ri) / den;
        }
    }
    r
}

#[test]
fn schur_poles_equal_characteristic_polynomial_roots() {
    let d = design(&request(LoopMode::Speed, Structure::Standard)).unwrap();
    let lp = ClosedLoop::new(&d.request.drive, LoopMode::Speed, &d.cascade).unwrap();
    let poles = lp.poles().unwrap();
    assert!(
        poles.iter().any(|p| p.im.abs() > 0.1),
        "want a case with complex poles: {poles:?}"
    );
    let roots = charpoly_roots(&lp.a);
    assert_eq!(poles.len(), roots.len());
    for p in &poles {
        let best = roots
            .iter()
            .map(|r| (r - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(best < 1e-8, "{p} not among {roots:?}");
    }
    // And the balanced Schur eigenvalues are invariant under a similarity transform.
    let t = DMatrix::<f64>::from_fn(lp.order(), lp.order(), |i, j| {
        if i == j {
            10f64.powi(i as i32)
        } else if j == i + 1 {
            0.5
        } else {
            0.0
        }
    });
    let b = &t * &lp.a * t.clone().try_inverse().unwrap();
    let ev = eigenvalues(&b).unwrap();
    for p in &poles {
        assert!(ev.iter().any(|e| (e - p).norm() < 1e-8), "{p}");
    }
}

#[test]
fn continuous_poles_are_roots_of_the_polynomial() {
    let d = design(&request(LoopMode::Position, Structure::Standard)).unwrap();
    let a = analyze(&d).unwrap();
    assert_eq!(a.continuous_poles.len(), 4);
    for s in &a.continuous_poles {
        let v = a
            .polynomial
            .iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &c| acc * s + c);
        // |A(s)| relative to the largest term of the sum.
        let scale: f64 = a
            .polynomial
            .iter()
            .enumerate()
            .map(|(i, c)| c.abs() * s.norm().powi(i as i32))
            .fold(0.0, f64::max);
        assert!(v.norm() <= 1e-10 * scale, "{s}: {v}");
    }
}

#[test]
fn low_frequency_stiffness_of_the_position_loop() {
    // At low frequency the integral alone holds the load: a/m2 -> -TI s / Ka, so the stiffness is
    // Ka/(TI w) (the integral of wm is the exact position difference, no sampling correction).
    for s in [
        Structure::Standard,
        Structure::AccelerationFeedback(EstimatorKind::Difference),
    ] {
        let d = design(&request(LoopMode::Position, s)).unwrap();
        let lp = ClosedLoop::new(&d.request.drive, LoopMode::Position, &d.cascade).unwrap();
        let w = 1e-3;
        let g = lp
            .frequency_response(INPUT_LOAD, OUTPUT_POSITION, w)
            .unwrap()
            .norm();
        let want = d.tuning.ti * w / d.tuning.ka.unwrap();
        assert!(
            (g - want).abs() <= 1e-6 * want,
            "{}: {g} vs {want}",
            s.name()
        );
    }
    // Speed loop: the measured speed wm obeys wm/m2 -> -TI s exactly; the sampled speed w(kT)
    // differs from the interval average wm by a sampling offset (0.4 % here), so it only approximately.
    let d = design(&request(LoopMode::Speed, Structure::Standard)).unwrap();
    let lp = ClosedLoop::new(&d.request.drive, LoopMode::Speed, &d.cascade).unwrap();
    let w = 1e-3;
    let gm = lp
        .frequency_response(INPUT_LOAD, OUTPUT_MEASURED_SPEED, w)
        .unwrap()
        .norm();
    assert!(
        (gm - d.tuning.ti * w).abs() <= 1e-6 * d.tuning.ti * w,
        "{gm}"
    );
    let gw = lp
        .frequency_response(INPUT_LOAD, OUTPUT_SPEED, w)
        .unwrap()
        .norm();
    assert!(
        (gw - d.tuning.ti * w).abs() <= 1e-2 * d.tuning.ti * w,
        "{gw}"
    );
    // Structure C adds the DOB's own integral action: much stiffer at low frequency than A.
    let a = analyze(&design(&request(LoopMode::Position, Structure::Standard)).unwrap()).unwrap();
    let c = analyze(&design(&request(LoopMode::Position, Structure::DisturbanceObserver)).unwrap())
        .unwrap();
    assert!(c.stiffness.low_frequency > 100.0 * a.stiffness.low_frequency);
}

/// The position of a speed loop under a load torque (not a state of the reduced loop):
/// `ClosedLoop::position_response` against the real cascade driving the ZOH plant, position
/// included, with a sampled sinusoidal load (the complex amplitude of the position over whole
/// periods once the transient has gone), and its low-frequency limit: a/m2 -> -TI/TB, since the
/// integral of wm is TB/T times the exact position difference (A: stiffness TB/TI).
#[test]
fn position_response_of_the_speed_loop() {
    use stiction_control::{CascadeInput, CascadeState};
    for s in [
        Structure::Standard,
        Structure::AccelerationFeedback(EstimatorKind::Observer),
        Structure::DisturbanceObserver,
    ] {
        let d = design(&request(LoopMode::Speed, s)).unwrap();
        let lp = d.closed_loop().unwrap();
        let t = d.request.drive.sample_time;
        let p = d.request.drive.zoh();
        for period in [40usize, 400] {
            let w = 2.0 * std::f64::consts::PI / (period as f64 * t);
            let (skip, keep) = (50 * period, 10 * period);
            let mut x = nalgebra::Vector3::<f64>::zeros();
            let mut st = CascadeState::default();
            let mut y = Complex::new(0.0, 0.0);
            for k in 0..skip + keep {
                let m2 = (w * k as f64 * t).sin();
                if k >= skip {
                    y += Complex::from_polar(x[2], -w * k as f64 * t);
                }
                let o = d.cascade.update(
                    &mut st,
                    CascadeInput {
                        reference: 0.0,
                        position: x[2],
                        measured_accel_torque: x[0] - m2,
                        injected: 0.0,
                    },
                );
                x = p.phi * x + p.gamma_torque * o.output + p.gamma_load * m2;
            }
            // sin(wkT) in gives |G| sin(wkT + arg G) out, whose amplitude 2/N sum y e^-jwkT is -j G.
            let measured = y * Complex::new(0.0, 2.0 / keep as f64);
            let g = lp.position_response(INPUT_LOAD, w).unwrap();
            assert!(
                (measured - g).norm() <= 1e-6 * g.norm(),
                "{} at {period} samples: {measured} vs {g}",
                s.name()
            );
        }
    }
    let d = design(&request(LoopMode::Speed, Structure::Standard)).unwrap();
    let lp = d.closed_loop().unwrap();
    let tb = d.request.drive.tb;
    let g = lp.position_response(INPUT_LOAD, 1e-4).unwrap();
    let want = d.tuning.ti / tb;
    assert!(
        (g.re + want).abs() <= 1e-6 * want && g.im.abs() <= 1e-3 * want,
        "{g}"
    );
    let a = analyze(&d).unwrap();
    let low = a.position_stiffness.low_frequency;
    assert!((low - tb / d.tuning.ti).abs() <= 1e-3 * low, "{low}");
    // In position mode it is the position output itself.
    let d = design(&request(LoopMode::Position, Structure::Standard)).unwrap();
    let lp = d.closed_loop().unwrap();
    for w in [0.1, 10.0, 1000.0] {
        assert_eq!(
            lp.position_response(INPUT_LOAD, w).unwrap(),
            lp.frequency_response(INPUT_LOAD, OUTPUT_POSITION, w)
                .unwrap()
        );
    }
    let a = analyze(&d).unwrap();
    assert_eq!(a.position_stiffness, a.stiffness);
}

#[test]
fn bad_requests_name_the_field() {
    // te above the Km = 0 value (6 ms in speed mode for B/ideal, TS = 1.5 ms) -> Km < 0.
    let mut r = request(
        LoopMode::Speed,
        Structure::AccelerationFeedback(EstimatorKind::Ideal),
    );
    r.te = Some(7e-3);
    assert!(matches!(design(&r), Err(DesignError::NegativeKm { .. })));
    r.te = Some(-1.0);
    assert!(matches!(
        design(&r),
        Err(DesignError::NotPositive { field: "te", .. })
    ));
    r.te = Some(3e-3);
    r.km = Some(1.0);
    assert!(matches!(
        design(&r),
        Err(DesignError::OutOfRange { field: "km", .. })
    ));
    let mut r = request(LoopMode::Speed, Structure::Standard);
    r.tf1 = Some(1e-3);
    assert!(matches!(
        design(&r),
        Err(DesignError::NotApplicable { field: "tf1", .. })
    ));
    let mut r = request(LoopMode::Speed, Structure::Standard);
    r.km = Some(0.5);
    assert!(matches!(
        design(&r),
        Err(DesignError::NotApplicable { field: "km", .. })
    ));
    let mut r = request(LoopMode::Speed, Structure::DisturbanceObserver);
    r.tf = Some(0.0);
    assert!(matches!(
        design(&r),
        Err(DesignError::NotPositive { field: "tf", .. })
    ));
    let mut r = request(LoopMode::Position, Structure::Standard);
    r.drive.sample_time = f64::NAN;
    assert!(matches!(
        design(&r),
        Err(DesignError::NonFinite {
            field: "sample_time",
            ..
        })
    ));
    let mut r = request(LoopMode::Position, Structure::Standard);
    r.drive.tm = -0.1;
    assert!(matches!(
        design(&r),
        Err(DesignError::NotPositive { field: "tm", .. })
    ));
    let mut r = request(LoopMode::Position, Structure::Standard);
    r.optimum = Some(DampingOptimum {
        d2: 0.0,
        d3: 0.5,
        d4: 0.5,
    });
    assert!(matches!(
        design(&r),
        Err(DesignError::NotPositive { field: "d2", .. })
    ));
    let mut r = request(LoopMode::Position, Structure::Standard);
    r.min_damping = Some(1.5);
    assert!(matches!(
        design(&r),
        Err(DesignError::OutOfRange {
            field: "min_damping",
            ..
        })
    ));
    let mut r = request(LoopMode::Position, Structure::Standard);
    r.gains = Some(ExplicitGains::ip(1e-4, 30.0, 0.0, None));
    assert!(matches!(
        design(&r),
        Err(DesignError::OutOfRange { field: "ka", .. })
    ));
    // Messages name the field.
    let mut r = request(
        LoopMode::Speed,
        Structure::AccelerationFeedback(EstimatorKind::Ideal),
    );
    r.te = Some(7e-3);
    let msg = design(&r).unwrap_err().to_string();
    assert!(msg.contains("`te`") && msg.contains("`km`"), "{msg}");
}

/// Separation principle: with the plant modelled exactly (friction off), the observer loop's poles
/// are the ideal-estimator loop's poles plus the observer's designed error poles.
#[test]
fn observer_loop_poles_are_ideal_poles_plus_observer_poles() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for teo in [2e-3, 5e-3] {
            let mut r = request(
                mode,
                Structure::AccelerationFeedback(EstimatorKind::Observer),
            );
            r.km = Some(0.5);
            r.teo = Some(teo);
            let obs = design(&r).unwrap();
            let mut r = request(mode, Structure::AccelerationFeedback(EstimatorKind::Ideal));
            r.km = Some(0.5);
            let ideal = design(&r).unwrap();
            let o = stiction_design::discretize::observer(
                &Drive::default(),
                teo,
                &DampingOptimum::SPEED,
            )
            .unwrap();
            let mut want: Vec<Complex<f64>> = ideal.check.poles.clone();
            want.extend(o.poles.iter().copied());
            // The observer loop also carries m1R[k-1] (a state the ideal loop lacks): one more pole, at 0.
            let got = &obs.check.poles;
            assert_eq!(got.len(), want.len() + 1, "{mode:?}");
            let mut unmatched: Vec<Complex<f64>> = got.clone();
            for w in &want {
                let (i, dist) = unmatched
                    .iter()
                    .enumerate()
                    .map(|(i, g)| (i, (g - w).norm()))
                    .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
                // Ackermann's gain carries ~1e-9 relative error; repeated-pole sensitivity is low here.
                assert!(
                    dist < 1e-7,
                    "{mode:?} teo {teo}: {w} not found (closest {dist})"
                );
                unmatched.remove(i);
            }
            assert!(
                unmatched[0].norm() < 1e-7,
                "{mode:?}: extra pole {}",
                unmatched[0]
            );
        }
    }
}

#[test]
fn roots_refuses_degenerate_polynomials_and_solves_a_known_one() {
    use stiction_design::linalg::roots;
    assert!(roots(&[]).is_err());
    assert!(roots(&[1.0]).is_err());
    assert!(roots(&[1.0, 0.0]).is_err(), "zero leading coefficient");
    // s^2 + 2 s + 5 = (s + 1 - 2j)(s + 1 + 2j)
    let r = roots(&[5.0, 2.0, 1.0]).unwrap();
    assert_eq!(r.len(), 2);
    for z in r {
        assert!(
            (z.re + 1.0).abs() < 1e-12 && (z.im.abs() - 2.0).abs() < 1e-12,
            "{z}"
        );
    }
}

/// A xorshift generator for the matrix tests (deterministic, no dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// `V D V^-1` for `V = I + spread R` (`R` random, row `i` scaled by `10^(skew (i - 3))`: an
/// unbalanced, non-normal matrix) and the block diagonal `D` of the real poles `real` and a pair
/// `r exp(+-j theta)`.
fn with_poles(
    rng: &mut Rng,
    real: &[f64],
    pair: (f64, f64),
    spread: f64,
    skew: f64,
) -> DMatrix<f64> {
    let n = real.len() + 2;
    let mut d = DMatrix::<f64>::zeros(n, n);
    for (i, &p) in real.iter().enumerate() {
        d[(i, i)] = p;
    }
    let ((r, th), i) = (pair, real.len());
    d[(i, i)] = r * th.cos();
    d[(i + 1, i + 1)] = r * th.cos();
    d[(i, i + 1)] = r * th.sin();
    d[(i + 1, i)] = -r * th.sin();
    let v = DMatrix::<f64>::from_fn(n, n, |i, j| {
        let e = if i == j { 1.0 } else { 0.0 };
        (e + spread * rng.next()) * 10f64.powf(skew * (i as f64 - 3.0))
    });
    let vi = v.clone().try_inverse().expect("an invertible V");
    v * d * vi
}

#[test]
fn instability_proof_never_refuses_a_stable_matrix_and_finds_clear_instability() {
    // The proof of instability of the default searches (traces of powers with a rounding bound)
    // against the real Schur form. Never `true` where Schur finds every pole inside the unit
    // circle, on dense random matrices and on non-normal, unbalanced ones with a pole near it.
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let mut proven = 0;
    for case in 0..3000 {
        let n = 3 + case % 8;
        let m = if case % 2 == 0 {
            let s = 0.3 + 0.9 * (rng.next() + 1.0) / 2.0;
            DMatrix::<f64>::from_fn(n, n, |_, _| rng.next() * s)
        } else {
            let rest: Vec<f64> = (0..n - 2).map(|_| 0.9 * rng.next()).collect();
            let pair = (1.0 + 0.02 * rng.next(), 1.5 * (rng.next() + 1.0));
            with_poles(&mut rng, &rest, pair, 2.0, 1.0)
        };
        let rho = eigenvalues(&m).expect("poles")[0].norm();
        if certainly_unstable(&balanced("test", &m).expect("a finite matrix")) {
            proven += 1;
            assert!(rho > 1.0, "case {case}: proven unstable, but rho = {rho}");
        }
    }
    assert!(proven > 1000, "only {proven} of 3000 proven");
    // Always `true` for a pole 0.5 % or more outside the unit circle when the eigenvectors are
    // moderately conditioned (the loops of the searches: every unstable candidate of the built-in
    // scenarios' searches is proven, see the search's own test).
    for case in 0..1000 {
        let n = 3 + case % 8;
        let rest: Vec<f64> = (0..n - 2).map(|_| 0.9 * rng.next()).collect();
        let r = 1.005 + 0.015 * (rng.next() + 1.0) / 2.0;
        let m = if case % 2 == 0 {
            let th = 1.5 * (rng.next() + 1.0);
            with_poles(&mut rng, &rest, (r, th), 0.2, 0.5)
        } else {
            let sign = rng.next().signum();
            let real = [&rest[..], &[r * sign]].concat();
            with_poles(&mut rng, &real[1..], (0.5, 0.7), 0.2, 0.5)
        };
        let rho = eigenvalues(&m).expect("poles")[0].norm();
        assert!(rho > 1.004, "case {case}: rho = {rho}");
        let b = balanced("test", &m).expect("a finite matrix");
        assert!(
            certainly_unstable(&b),
            "case {case}: rho = {rho} not proven"
        );
    }
    // On the unit circle exactly (a rotation) and just inside: never proven.
    let rot = |th: f64| DMatrix::from_row_slice(2, 2, &[th.cos(), -th.sin(), th.sin(), th.cos()]);
    assert!(!certainly_unstable(&rot(0.3)));
    assert!(!certainly_unstable(&(rot(0.3) * 0.999)));
    assert!(certainly_unstable(&(rot(0.3) * 1.01)));
}

/// A double-double number `hi + lo` (about 32 digits) for the reference frequency responses.
#[derive(Clone, Copy)]
struct Dd(f64, f64);

impl Dd {
    fn of(x: f64) -> Dd {
        Dd(x, 0.0)
    }
    /// Error-free sum (Knuth) of `a + b`, renormalized.
    fn add(self, o: Dd) -> Dd {
        let s = self.0 + o.0;
        let bb = s - self.0;
        let e = (self.0 - (s - bb)) + (o.0 - bb) + self.1 + o.1;
        let h = s + e;
        Dd(h, e - (h - s))
    }
    /// `a b` for plain `a`, `b` (error-free by a fused multiply-add).
    fn prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        Dd(p, a.mul_add(b, -p))
    }
    fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
}

/// `sum_i m_i x_i` (complex `m_i`, `x_i`, each `x_i = hi + lo` of two complex parts) in double-double.
fn dd_dot(m: &[Complex<f64>], x: &[(Complex<f64>, Complex<f64>)]) -> (Dd, Dd) {
    let (mut re, mut im) = (Dd::of(0.0), Dd::of(0.0));
    for (mi, (xh, xl)) in m.iter().zip(x) {
        for xp in [xh, xl] {
            re = re
                .add(Dd::prod(mi.re, xp.re))
                .add(Dd::prod(mi.im, xp.im).neg());
            im = im.add(Dd::prod(mi.re, xp.im)).add(Dd::prod(mi.im, xp.re));
        }
    }
    (re, im)
}

/// `c (zI - A)^-1 b + d` at `z = exp(j w T)` by LU with two steps of iterative refinement, the
/// residuals and the output's sum in double-double: accurate to about the rounding of its result
/// even where the sum cancels (an integrating loop's compliance at low frequency).
fn reference_response(a: &DMatrix<f64>, b: &[f64], c: &[f64], d: f64, z: Complex<f64>) -> f64 {
    let n = a.nrows();
    let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let e = if i == j { z } else { Complex::new(0.0, 0.0) };
        e - Complex::new(a[(i, j)], 0.0)
    });
    let lu = m.clone().lu();
    let bc = nalgebra::DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(b[i], 0.0));
    let hi = lu.solve(&bc).expect("a regular zI - A");
    let mut x: Vec<(Complex<f64>, Complex<f64>)> =
        hi.iter().map(|&h| (h, Complex::new(0.0, 0.0))).collect();
    for _ in 0..2 {
        let r = nalgebra::DVector::<Complex<f64>>::from_fn(n, |i, _| {
            let row: Vec<Complex<f64>> = (0..n).map(|j| -m[(i, j)]).collect();
            let (re, im) = dd_dot(&row, &x);
            let re = re.add(Dd::of(b[i]));
            Complex::new(re.0 + re.1, im.0 + im.1)
        });
        let dx = lu.solve(&r).expect("a regular zI - A");
        for (xi, dxi) in x.iter_mut().zip(dx.iter()) {
            // hi + (lo + dx), renormalized per part
            let (re, im) = (
                Dd(xi.0.re, 0.0).add(Dd::of(xi.1.re)).add(Dd::of(dxi.re)),
                Dd(xi.0.im, 0.0).add(Dd::of(xi.1.im)).add(Dd::of(dxi.im)),
            );
            *xi = (Complex::new(re.0, im.0), Complex::new(re.1, im.1));
        }
    }
    let cc: Vec<Complex<f64>> = c.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let (re, im) = dd_dot(&cc, &x);
    let re = re.add(Dd::of(d));
    Complex::new(re.0 + re.1, im.0 + im.1).norm()
}

#[test]
fn analysis_stiffness_is_the_refined_frequency_response() {
    // The analysis sweeps the frequencies in the Hessenberg basis of the balanced A (one
    // reduction, then an O(n^2) elimination per frequency). Reference: LU with two steps of
    // iterative refinement in double-double. An f64 evaluation of c x carries the rounding of its
    // largest terms, which scale with the response's peak, not with its value where it vanishes
    // (an integrating loop at low frequency, C's compliance as w^2): tolerance 1e-11 of the
    // largest value on the grid (measured: at most 1e-14 for the compliances, 7e-12 for C's
    // position in speed mode, which grows as 1/w at low frequency).
    let b = |e| Structure::AccelerationFeedback(e);
    let mut compared = 0;
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in [
            Structure::Standard,
            b(EstimatorKind::Ideal),
            b(EstimatorKind::Difference),
            b(EstimatorKind::FilteredDifference),
            b(EstimatorKind::DoubleDerivative),
            b(EstimatorKind::Observer),
            Structure::DisturbanceObserver,
        ] {
            let d = design(&request(mode, s)).unwrap();
            let an = analyze(&d).unwrap();
            let lp = &an.closed_loop;
            let out = match mode {
                LoopMode::Speed => OUTPUT_SPEED,
                LoopMode::Position => OUTPUT_POSITION,
            };
            let n = lp.order();
            let bcol: Vec<f64> = (0..n).map(|i| lp.b[(i, INPUT_LOAD)]).collect();
            let row: Vec<f64> = (0..n).map(|i| lp.c[(out, i)]).collect();
            let (mut want, mut got) = (Vec::new(), Vec::new());
            for (k, &w) in an.stiffness.omega.iter().enumerate() {
                let z = Complex::from_polar(1.0, w * lp.sample_time);
                let g = reference_response(&lp.a, &bcol, &row, lp.d[(out, INPUT_LOAD)], z);
                let p = match &lp.position_increment {
                    None => g,
                    Some((inc_c, inc_d)) => {
                        let inc: Vec<f64> = inc_c.iter().copied().collect();
                        reference_response(&lp.a, &bcol, &inc, inc_d[INPUT_LOAD], z)
                            / (z - Complex::new(1.0, 0.0)).norm()
                    }
                };
                want.push((g, p));
                got.push((
                    an.stiffness.compliance[k],
                    an.position_stiffness.compliance[k],
                ));
                compared += 1;
            }
            let peak = want
                .iter()
                .fold((0.0f64, 0.0f64), |m, w| (m.0.max(w.0), m.1.max(w.1)));
            for (k, (w, g)) in want.iter().zip(&got).enumerate() {
                let at = an.stiffness.omega[k];
                assert!(
                    (g.0 - w.0).abs() <= 1e-11 * peak.0 && (g.1 - w.1).abs() <= 1e-11 * peak.1,
                    "{} {mode:?} at {at}: {g:?} vs {w:?} (peaks {peak:?})",
                    s.name()
                );
            }
        }
    }
    assert!(compared >= 14 * 100, "{compared}");
}
