//! The torque-noise budget of the defaults of B with (9) and (10): the position noise from the
//! encoder quantum and the noise std, the H2 gain it is multiplied by (against two independent
//! computations), the rule against a brute-force scan of the grid, the budget binding and its
//! errors.

use stiction_design::closed_loop::{INPUT_NOISE, OUTPUT_TORQUE_REF};
use stiction_design::defaults::{
    DEFAULT_TARGET_DAMPING, KM_MAX, KM_STEP, MAX_FILTER_MULTIPLE_B, torque_noise_budget,
};
use stiction_design::request::position_noise_rms;
use stiction_design::*;

const FILTERED: Structure = Structure::AccelerationFeedback(EstimatorKind::FilteredDifference);
const DOUBLE: Structure = Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative);

/// The virtual laboratory's design drive (TM 20 % too large, TB = 60/3000 s, T = 1 ms) and its
/// measurement: a 10000-count encoder (q = 1e-4 revolution) and noise of 2.5e-5 revolution.
fn lab(mode: LoopMode, s: Structure) -> DesignRequest {
    let drive = Drive {
        tm: 0.12,
        tb: 0.02,
        tei: 5e-4,
        sample_time: 1e-3,
    };
    let mut r = DesignRequest::new(drive, mode, s);
    r.encoder_quantum = Some(1e-4);
    r.position_noise = Some(2.5e-5);
    r
}

fn filter_of(d: &Design) -> f64 {
    d.filters.tf1.or(d.filters.tf2).unwrap()
}

fn stiffness(t: &Tuning) -> f64 {
    t.ka.unwrap_or(1.0) / t.ti
}

fn noise(d: &Design) -> f64 {
    let sigma = d.request.position_noise_rms();
    d.closed_loop().unwrap().torque_noise_rms(sigma).unwrap()
}

fn with_filter(r: &mut DesignRequest, v: Option<f64>) {
    if r.structure == FILTERED {
        r.tf1 = v;
    } else {
        r.tf2 = v;
    }
}

#[test]
fn position_noise_by_hand() {
    // q = 1e-4: q^2/12 = 8.3333e-10; sigma_n = 2.5e-5: 6.25e-10; sum 1.458333e-9, root 3.8188e-5.
    let s = position_noise_rms(1e-4, 2.5e-5);
    assert!((s - 3.818813079129867e-5).abs() < 1e-18, "{s}");
    assert!((position_noise_rms(1e-4, 0.0) - 2.886751345948129e-5).abs() < 1e-18);
    assert_eq!(position_noise_rms(0.0, 2.5e-5), 2.5e-5);
    assert_eq!(position_noise_rms(0.0, 0.0), 0.0);
    assert_eq!(lab(LoopMode::Position, FILTERED).position_noise_rms(), s);
    let ideal = DesignRequest::new(Drive::default(), LoopMode::Position, FILTERED);
    assert_eq!(ideal.position_noise_rms(), 0.0);
    // The design's rms torque noise is the H2 gain times the position noise.
    let d = design(&lab(LoopMode::Position, FILTERED)).unwrap();
    let lp = d.closed_loop().unwrap();
    let h2 = lp.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF).unwrap();
    assert_eq!(lp.torque_noise_rms(s).unwrap(), h2 * s);
    assert_eq!(lp.torque_noise_rms(0.0).unwrap(), 0.0);
}

/// A small deterministic generator (splitmix64) for uniform noise in the test.
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// The H2 gain of the loops the budget judges, against the impulse response summed (1e-9) and
/// against the sample std of `m1R` in a long run of the linear loop driven by uniform white
/// position noise of the quantum's variance `q^2/12` (the quantization model). 400 000 samples;
/// the loop's correlation time is tens of samples, so the std estimate is good to about 1 %;
/// tolerance 3 %.
#[test]
fn noise_gain_against_impulse_response_and_white_noise_simulation() {
    for (mode, s) in [
        (LoopMode::Position, FILTERED),
        (LoopMode::Position, DOUBLE),
        (LoopMode::Speed, FILTERED),
        (LoopMode::Speed, Structure::Standard),
    ] {
        let d = design(&lab(mode, s)).unwrap();
        let lp = d.closed_loop().unwrap();
        let h2 = lp.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF).unwrap();
        let x0 = nalgebra::DVector::zeros(lp.order());
        let y = lp.simulate(
            &x0,
            20_000,
            |k| {
                if k == 0 { [0.0, 0.0, 1.0] } else { [0.0; 3] }
            },
        );
        let sum: f64 = y.iter().map(|v| v[OUTPUT_TORQUE_REF].powi(2)).sum();
        assert!((h2 - sum.sqrt()).abs() <= 1e-9 * h2, "{}", s.name());

        let q = 1e-4;
        let mut rng = SplitMix(7);
        let n = 400_000;
        let y = lp.simulate(&x0, n, |_| [0.0, 0.0, q * rng.uniform()]);
        let skip = 1000;
        let v: Vec<f64> = y[skip..].iter().map(|v| v[OUTPUT_TORQUE_REF]).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        let predicted = lp.torque_noise_rms(position_noise_rms(q, 0.0)).unwrap();
        assert!(
            (std / predicted - 1.0).abs() < 0.03,
            "{} {mode:?}: simulated {std} vs predicted {predicted}",
            s.name()
        );
    }
}

/// The default budget is structure A's own rms torque noise on the same drive and measurement.
#[test]
fn default_budget_is_structure_a_noise() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let a = design(&lab(mode, Structure::Standard)).unwrap();
        let want = noise(&a);
        for s in [FILTERED, DOUBLE] {
            let req = lab(mode, s);
            let opt = DampingOptimum::for_mode(mode);
            let got = torque_noise_budget(&req, &opt).unwrap().unwrap();
            assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
            let d = design(&req).unwrap();
            assert!(noise(&d) <= want, "{}: {} > {want}", s.name(), noise(&d));
        }
        let opt = DampingOptimum::for_mode(mode);
        for s in [
            Structure::Standard,
            Structure::AccelerationFeedback(EstimatorKind::Difference),
            Structure::AccelerationFeedback(EstimatorKind::Observer),
            Structure::DisturbanceObserver,
        ] {
            assert_eq!(torque_noise_budget(&lab(mode, s), &opt).unwrap(), None);
        }
    }
}

/// Brute force: every grid candidate evaluated on its own through the public API (Table I with
/// the filter and `Km` given, the exact loop checked at the default rule's damping), the stiffest
/// one within the budget (ties to the smaller filter, then the smaller `Km`), compared with the
/// rule's choice.
#[test]
fn rule_picks_the_stiffest_candidate_within_the_budget() {
    for (mode, s, factor) in [
        (LoopMode::Position, FILTERED, 1.0),
        (LoopMode::Position, DOUBLE, 0.5),
        (LoopMode::Speed, FILTERED, 0.7),
        (LoopMode::Speed, DOUBLE, 1.0),
    ] {
        let base = lab(mode, s);
        let a = noise(&design(&lab(mode, Structure::Standard)).unwrap());
        let budget = factor * a;
        let t = base.drive.sample_time;
        let mut best: Option<(f64, f64, f64)> = None;
        for n in 1..=MAX_FILTER_MULTIPLE_B {
            for i in 1..=((KM_MAX / KM_STEP).round() as usize) {
                let km = i as f64 * KM_STEP;
                let mut r = base;
                with_filter(&mut r, Some(n as f64 * t));
                r.km = Some(km);
                r.min_damping = Some(DEFAULT_TARGET_DAMPING);
                let Ok(d) = evaluate(&r) else { continue };
                if !d.check.accepted || noise(&d) > budget {
                    continue;
                }
                let k = stiffness(&d.tuning);
                if best.is_none_or(|b| k > b.0 * (1.0 + 1e-12)) {
                    best = Some((k, n as f64 * t, km));
                }
            }
        }
        let (k, tf, km) = best.expect("a candidate within the budget");
        let mut r = base;
        r.torque_noise_budget = Some(budget);
        let d = design(&r).unwrap();
        assert_eq!(filter_of(&d), tf, "{} {mode:?}", s.name());
        assert!((d.tuning.km - km).abs() < 1e-12, "{} {mode:?}", s.name());
        assert!((stiffness(&d.tuning) - k).abs() <= 1e-12 * k);
        assert!(noise(&d) <= budget);
        // The default budget (factor 1) gives the same design as giving A's noise.
        if factor == 1.0 {
            let d0 = design(&base).unwrap();
            assert_eq!((filter_of(&d0), d0.tuning.km), (tf, d.tuning.km));
        }
    }
}

/// With one of the two given, the budget limits the other: the smallest filter for a given `km`,
/// the largest `km` for a given filter, each checked against its own scan.
#[test]
fn budget_limits_the_filter_alone_and_km_alone() {
    let base = lab(LoopMode::Position, FILTERED);
    let t = base.drive.sample_time;
    let budget = 0.6 * noise(&design(&lab(LoopMode::Position, Structure::Standard)).unwrap());
    let admissible = |tf: f64, km: f64| {
        let mut r = base;
        r.tf1 = Some(tf);
        r.km = Some(km);
        r.min_damping = Some(DEFAULT_TARGET_DAMPING);
        evaluate(&r)
            .ok()
            .filter(|d| d.check.accepted && noise(d) <= budget)
    };
    // Filter alone, Km = 0.2.
    let want = (1..=MAX_FILTER_MULTIPLE_B)
        .map(|n| n as f64 * t)
        .find(|&tf| admissible(tf, 0.2).is_some())
        .unwrap();
    let mut r = base;
    r.km = Some(0.2);
    r.torque_noise_budget = Some(budget);
    let d = design(&r).unwrap();
    assert_eq!(d.filters.tf1, Some(want));
    assert!(want > t, "the budget binds: {want}");
    // Km alone, TF1 = 3 ms.
    let want = (1..=((KM_MAX / KM_STEP).round() as usize))
        .map(|i| i as f64 * KM_STEP)
        .rfind(|&km| admissible(3e-3, km).is_some())
        .unwrap();
    let mut r = base;
    r.tf1 = Some(3e-3);
    r.torque_noise_budget = Some(budget);
    let d = design(&r).unwrap();
    assert!(
        (d.tuning.km - want).abs() < 1e-12,
        "{} vs {want}",
        d.tuning.km
    );
    let mut free = base;
    free.tf1 = Some(3e-3);
    free.torque_noise_budget = Some(1.0);
    assert!(design(&free).unwrap().tuning.km > want, "the budget binds");
}

/// A tighter budget never gives a stiffer design, and where it binds the design is less stiff,
/// with a filter at least as long; the design's noise stays within each budget.
#[test]
fn a_tighter_budget_gives_a_larger_filter_and_a_smaller_stiffness() {
    for (mode, s) in [
        (LoopMode::Position, FILTERED),
        (LoopMode::Position, DOUBLE),
        (LoopMode::Speed, FILTERED),
    ] {
        let a = noise(&design(&lab(mode, Structure::Standard)).unwrap());
        let mut last: Option<(f64, f64)> = None;
        let mut bound = 0;
        for factor in [4.0, 2.0, 1.5, 1.0, 0.7, 0.5, 0.3, 0.2, 0.1] {
            let mut r = lab(mode, s);
            r.torque_noise_budget = Some(factor * a);
            let d = design(&r).unwrap();
            assert!(noise(&d) <= factor * a);
            let (k, tf) = (stiffness(&d.tuning), filter_of(&d));
            if let Some((k0, tf0)) = last {
                assert!(k <= k0, "{} {mode:?} x{factor}: stiffer", s.name());
                assert!(tf >= tf0, "{} {mode:?} x{factor}: shorter filter", s.name());
                if k < k0 {
                    bound += 1;
                }
            }
            last = Some((k, tf));
        }
        assert!(
            bound >= 5,
            "{} {mode:?}: the budget bound {bound} times",
            s.name()
        );
        let (_, tf) = last.unwrap();
        assert!(
            tf > lab(mode, s).drive.sample_time,
            "the tightest budget lengthens the filter"
        );
    }
}

/// Without position noise (ideal encoder, no noise) no budget binds, however small.
#[test]
fn zero_noise_never_binds() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in [FILTERED, DOUBLE] {
            let plain = DesignRequest::new(Drive::default(), mode, s);
            let d0 = design(&plain).unwrap();
            for (q, n) in [(None, None), (Some(0.0), Some(0.0))] {
                let mut r = plain;
                r.encoder_quantum = q;
                r.position_noise = n;
                r.torque_noise_budget = Some(1e-6);
                let d = design(&r).unwrap();
                assert_eq!((d.filters, d.tuning), (d0.filters, d0.tuning));
                r.torque_noise_budget = None;
                let d = design(&r).unwrap();
                assert_eq!((d.filters, d.tuning), (d0.filters, d0.tuning));
            }
        }
    }
}

/// No candidate within the budget: a typed error naming the key, with the least noise the grid
/// offers (so the message says how far off the budget is).
#[test]
fn a_budget_no_candidate_meets_is_an_error_naming_the_key() {
    let mut r = lab(LoopMode::Position, FILTERED);
    r.torque_noise_budget = Some(1e-4);
    match design(&r) {
        Err(DesignError::NoiseBudget {
            structure,
            budget,
            least_noise,
        }) => {
            assert_eq!(structure, "B/filtered-difference");
            assert_eq!(budget, 1e-4);
            assert!(least_noise > budget && least_noise < 0.01, "{least_noise}");
        }
        other => panic!("{other:?}"),
    }
    let e = design(&r).unwrap_err().to_string();
    assert!(
        e.contains("`torque_noise_budget` = 0.0001 (per-unit rms torque): the least noisy candidate gives 3.679e-3"),
        "{e}"
    );
    // Filter alone: the same error.
    r.km = Some(0.5);
    assert!(matches!(design(&r), Err(DesignError::NoiseBudget { .. })));
}

#[test]
fn bad_budget_and_measurement_fields_name_the_field() {
    let field_of = |r: &DesignRequest| match design(r).unwrap_err() {
        DesignError::NonFinite { field, .. }
        | DesignError::NotPositive { field, .. }
        | DesignError::OutOfRange { field, .. }
        | DesignError::NotApplicable { field, .. } => field,
        e => panic!("{e:?}"),
    };
    let r = lab(LoopMode::Position, FILTERED);
    for (v, want) in [
        (f64::NAN, "NonFinite"),
        (0.0, "NotPositive"),
        (-1.0, "NotPositive"),
    ] {
        let mut b = r;
        b.torque_noise_budget = Some(v);
        assert_eq!(field_of(&b), "torque_noise_budget");
        assert!(format!("{:?}", design(&b).unwrap_err()).starts_with(want));
    }
    let mut b = r;
    b.encoder_quantum = Some(-1e-4);
    assert_eq!(field_of(&b), "encoder_quantum");
    b.encoder_quantum = Some(f64::INFINITY);
    assert_eq!(field_of(&b), "encoder_quantum");
    let mut b = r;
    b.position_noise = Some(f64::NAN);
    assert_eq!(field_of(&b), "position_noise");
    b.position_noise = Some(-1.0);
    assert_eq!(field_of(&b), "position_noise");
    for (s, name) in [
        (Structure::Standard, "A"),
        (
            Structure::AccelerationFeedback(EstimatorKind::Observer),
            "B/observer",
        ),
        (
            Structure::AccelerationFeedback(EstimatorKind::Difference),
            "B/difference",
        ),
        (Structure::DisturbanceObserver, "C"),
    ] {
        let mut b = lab(LoopMode::Position, s);
        b.torque_noise_budget = Some(0.05);
        assert_eq!(
            design(&b).unwrap_err(),
            DesignError::NotApplicable {
                field: "torque_noise_budget",
                structure: name
            }
        );
    }
    // Nothing left to choose: both the filter and km given, or explicit gains.
    let mut b = r;
    b.torque_noise_budget = Some(0.05);
    b.tf1 = Some(2e-3);
    b.km = Some(0.2);
    assert_eq!(field_of(&b), "torque_noise_budget");
    b.km = None;
    b.te = Some(0.02);
    assert_eq!(field_of(&b), "torque_noise_budget");
    let mut b = r;
    b.torque_noise_budget = Some(0.05);
    b.gains = Some(ExplicitGains::ip(3e-4, 29.0, 0.1, Some(0.84)));
    assert_eq!(field_of(&b), "torque_noise_budget");
}
