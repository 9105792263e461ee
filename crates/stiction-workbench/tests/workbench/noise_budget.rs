//! The torque-noise budget in the scenario format: the key, its unit and range, the encoder and
//! noise handed to every design, the errors; and what the budget does in the built-in study.

use stiction_design::request::position_noise_rms;
use stiction_design::{EstimatorKind, Structure};
use stiction_workbench::{Scenario, parse, study};

const STEP: &str = "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n";
const NOISY: &str = "[drive]\nencoder_resolution = 1e-6\nnoise = 5e-7\n";

fn refused(src: &str) -> String {
    match parse("f", src, None) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

fn b(estimator: &str, body: &str) -> String {
    format!(
        "[[structure]]\nname = \"s\"\nkind = \"acceleration-feedback\"\nestimator = \
         \"{estimator}\"\n{body}\n"
    )
}

/// The rms torque noise of structure `i`'s design (per-unit torque).
fn noise(sc: &Scenario, i: usize) -> f64 {
    let d = sc.design(i).unwrap();
    let sigma = d.request.position_noise_rms();
    d.closed_loop().unwrap().torque_noise_rms(sigma).unwrap()
}

#[test]
fn every_design_gets_the_scenarios_encoder_and_noise() {
    // Default structures (none listed) and listed ones alike.
    for body in ["", &b("filtered", "")] {
        let sc = parse("f", &format!("{STEP}{NOISY}{body}"), None).unwrap();
        for s in &sc.structures {
            assert_eq!(s.request.encoder_quantum, Some(1e-6), "{}", s.name);
            assert_eq!(s.request.position_noise, Some(5e-7), "{}", s.name);
            assert_eq!(s.request.torque_noise_budget, None);
        }
    }
    let sc = parse("f", STEP, None).unwrap();
    for s in &sc.structures {
        assert_eq!(s.request.encoder_quantum, None);
        assert_eq!(s.request.position_noise, None);
        assert_eq!(s.request.position_noise_rms(), 0.0);
    }
    // An SI file: the counts give the quantum in revolutions, the per-unit position.
    let si = "name = \"x\"\nduration = 0.1\n[units]\nsystem = \"rotary\"\nposition = \"rev\"\n\
              speed = \"rpm\"\n[drive]\ninertia = 3.183e-4\nrated_torque = 2.0\n\
              rated_speed = 3000.0\nencoder_counts = 10000\nnoise = 2.5e-5\n\
              [reference]\namplitude = 0.001\n";
    let sc = parse("f", si, None).unwrap();
    let r = &sc.structures[0].request;
    assert_eq!(r.encoder_quantum, Some(1e-4));
    assert_eq!(r.position_noise, Some(2.5e-5));
    assert_eq!(r.position_noise_rms(), position_noise_rms(1e-4, 2.5e-5));
}

#[test]
fn the_budget_is_in_the_files_torque_unit() {
    let sc = parse(
        "f",
        &format!(
            "{STEP}{NOISY}{}",
            b("filtered", "torque_noise_budget = 0.02")
        ),
        None,
    )
    .unwrap();
    assert_eq!(sc.structures[0].request.torque_noise_budget, Some(0.02));
    assert!(noise(&sc, 0) <= 0.02);
    // 0.04 N m with a rated torque of 2 N m is 0.02 p.u.
    let si = "name = \"x\"\nduration = 0.1\n[units]\nsystem = \"rotary\"\n[drive]\n\
              inertia = 0.01\nrated_torque = 2\nrated_speed = 100\nencoder_resolution = 1e-6\n\
              [reference]\namplitude = 0.001\n";
    let sc = parse(
        "f",
        &format!(
            "{si}{}",
            b("double-derivative", "torque_noise_budget = 0.04")
        ),
        None,
    )
    .unwrap();
    let got = sc.structures[0].request.torque_noise_budget.unwrap();
    assert!((got - 0.02).abs() < 1e-15, "{got}");
}

#[test]
fn bad_budget_keys_say_key_constraint_and_range() {
    let e = refused(&format!(
        "{STEP}{}",
        b("filtered", "torque_noise_budget = 0.0")
    ));
    assert!(
        e.contains("structure[1].torque_noise_budget must be > 0 (p.u. torque rms), got 0"),
        "{e}"
    );
    let e = refused(&format!(
        "{STEP}{}",
        b("filtered", "torque_noise_budget = 101")
    ));
    assert!(
        e.contains(
            "structure[1].torque_noise_budget must be in [1e-6, 100] p.u. torque rms (an rms \
             torque noise between 1e-6 (below the resolution of any current loop) and 100 times \
             the rated torque), got 101"
        ),
        "{e}"
    );
    for (body, want) in [
        (
            "[[structure]]\nname = \"s\"\nkind = \"standard\"\ntorque_noise_budget = 0.01\n"
                .to_string(),
            "structure[1].torque_noise_budget does not apply to structure \"s\" (A): only the \
             filtered estimators of B (filtered, double-derivative) have a noise budget",
        ),
        (
            b("observer", "torque_noise_budget = 0.01"),
            "structure[1].torque_noise_budget does not apply to structure \"s\" (B/observer)",
        ),
        (
            b("difference", "torque_noise_budget = 0.01"),
            "structure[1].torque_noise_budget does not apply to structure \"s\" (B/difference)",
        ),
        (
            b(
                "filtered",
                "torque_noise_budget = 0.01\ntf = 0.002\nkm = 0.2",
            ),
            "structure[1].torque_noise_budget does not apply with both tf and km given: the \
             budget chooses one of them",
        ),
        (
            b(
                "double-derivative",
                "torque_noise_budget = 0.01\ntf = 0.002\nte = 0.02",
            ),
            "structure[1].torque_noise_budget does not apply with both tf and te given",
        ),
        (
            b(
                "filtered",
                "torque_noise_budget = 0.01\nti = 3e-4\nkw = 29\nkm = 0.1\nka = 40",
            ),
            "structure[1].torque_noise_budget does not apply to explicit gains (no design \
             default)",
        ),
    ] {
        let e = refused(&format!("{STEP}{body}"));
        assert!(e.contains(want), "{e}\nwant: {want}");
    }
    // No candidate within the budget: the design error (bad input, found before any run) names
    // the key and the least noise.
    let sc = parse(
        "f",
        &format!(
            "{STEP}{NOISY}{}",
            b("filtered", "torque_noise_budget = 1e-6")
        ),
        None,
    )
    .unwrap();
    let e = sc.prepare(0).unwrap_err();
    assert!(e.is_input_error());
    let e = e.to_string();
    assert!(
        e.contains(
            "structure \"s\": design impossible: no admissible default of B/filtered-difference \
             meets `torque_noise_budget` = 1e-6 (per-unit rms torque): the least noisy candidate \
             gives "
        ),
        "{e}"
    );
}

/// The claims of the noise-budget section of docs/MODEL.md about the built-in study: the budget
/// binds only where the scenario's encoder or noise is not ideal; there the designs of (9) and
/// (10) are at most as noisy as A's, and they still lose to A on the headline metric; at low
/// speed (no noise, unchanged) the filtered difference keeps beating A.
#[test]
fn in_the_study_the_filtered_estimators_beat_a_only_at_low_speed() {
    let filtered = Structure::AccelerationFeedback(EstimatorKind::FilteredDifference);
    let double = Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative);
    let index = |sc: &Scenario, s: Structure| {
        sc.structures
            .iter()
            .position(|x| x.request.structure == s && x.compensation.is_empty())
    };
    let headline = |sc: &Scenario, i: usize| {
        let run = sc.run(i).unwrap();
        sc.metrics(&run.trace).get(&sc.headline).unwrap()
    };
    let mut noisy = 0;
    // The scenarios of the paper's structures (the compensation scenarios have no B).
    for sc in study::builtin().unwrap() {
        let (Some(a), Some(_), Some(_)) = (
            index(&sc, Structure::Standard),
            index(&sc, filtered),
            index(&sc, double),
        ) else {
            continue;
        };
        let sigma = sc.structures[a].request.position_noise_rms();
        for s in [filtered, double] {
            let i = index(&sc, s).unwrap();
            let budget = noise(&sc, a);
            if sigma == 0.0 {
                assert_eq!(budget, 0.0);
                continue;
            }
            assert!(budget > 0.0);
            assert!(noise(&sc, i) <= budget, "{}: {}", sc.name, s.name());
            assert!(
                headline(&sc, i) > headline(&sc, a),
                "{}: {} beats A",
                sc.name,
                s.name()
            );
            noisy += 1;
        }
        if sc.name.starts_with("low constant speed") {
            let i = index(&sc, filtered).unwrap();
            assert!(headline(&sc, i) < headline(&sc, a), "low speed: (9) vs A");
        }
    }
    assert_eq!(
        noisy, 4,
        "position move and virtual laboratory, (9) and (10)"
    );
}
