//! The exact discrete closed loop of stiction-design (a state-space model built by probing the
//! controller and the ZOH plant's matrix exponential) against this engine (hybrid integrator, friction
//! off) running the same cascade through `CascadeController`: two independent computations of the
//! same sampled loop. Tolerance 1e-9 of each signal's peak: the engine's
//! closed-form slip path (friction off, step load) is exact up to rounding (the ZOH test asserts 1e-9
//! relative against the matrix exponential), and both sides only add rounding.

use crate::{max_abs, max_diff};
use stiction_design::closed_loop::{
    INPUT_LOAD, INPUT_NOISE, INPUT_REFERENCE, OUTPUT_MEASURED_SPEED, OUTPUT_POSITION, OUTPUT_SPEED,
    OUTPUT_TORQUE, OUTPUT_TORQUE_REF,
};
use stiction_design::{Drive, LoopMode, design_all};
use stiction_sim::{
    CascadeController, Engine, EngineConfig, FrictionModel, IntegratorConfig, Plant, Signal,
};

#[test]
fn engine_equals_the_exact_discrete_state_space_for_every_default_design() {
    let drive = Drive::default();
    let t = drive.sample_time;
    // Load step on a sampling instant, so the engine's continuous load equals the model's held one.
    let load_start = 120.0 * t;
    let load = 0.05;
    let n = 300;
    let mut checked = 0;
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let reference = match mode {
            LoopMode::Speed => 0.1,
            LoopMode::Position => 0.002,
        };
        for (structure, design) in design_all(&drive, mode) {
            let design = design.unwrap_or_else(|e| panic!("{structure:?}: {e}"));
            let lp = design.closed_loop().unwrap();
            let plant = Plant {
                tm: drive.tm,
                tb: drive.tb,
                tei: drive.tei,
                load: Signal::Step {
                    amplitude: load,
                    start: load_start,
                },
                ..Plant::default()
            };
            // Tighter than the default (rtol 1e-8). Friction off with a step load takes the
            // closed-form slip path, which does not use rtol/atol, so this is harmless; it would
            // matter on the DOP853 path: m1R contains Kw*wm = Kw*(TB/T)*(a[k]-a[k-1]), which
            // amplifies the position error by ~1e4-1e5, and this test compares every output, m1R
            // included, at 1e-9.
            let cfg = EngineConfig {
                sample_time: t,
                integrator: IntegratorConfig {
                    rtol: 1e-13,
                    atol: 1e-16,
                    ..IntegratorConfig::default()
                },
                ..EngineConfig::default()
            };
            let engine = Engine::new(plant, FrictionModel::None, cfg).unwrap();
            let mut controller = CascadeController::try_new(design.cascade).unwrap();
            let trace = engine
                .run(
                    &mut controller,
                    &Signal::Step {
                        amplitude: reference,
                        start: 0.0,
                    },
                    n as f64 * t,
                )
                .unwrap();
            let x0 = nalgebra::DVector::zeros(lp.order());
            let y = lp.simulate(&x0, n + 1, |k| {
                let mut u = [0.0; 3];
                u[INPUT_REFERENCE] = reference;
                u[INPUT_LOAD] = if k >= 120 { load } else { 0.0 };
                u[INPUT_NOISE] = 0.0;
                u
            });
            let column = |i: usize| y.iter().map(|v| v[i]).collect::<Vec<f64>>();
            let mut pairs = vec![
                (
                    "torque_ref",
                    column(OUTPUT_TORQUE_REF),
                    trace.torque_ref.clone(),
                ),
                ("torque", column(OUTPUT_TORQUE), trace.torque.clone()),
                ("speed", column(OUTPUT_SPEED), trace.speed.clone()),
                (
                    "speed_measured",
                    column(OUTPUT_MEASURED_SPEED),
                    trace.speed_measured.clone(),
                ),
            ];
            if mode == LoopMode::Position {
                pairs.push(("position", column(OUTPUT_POSITION), trace.position.clone()));
            }
            for (name, model, sim) in pairs {
                assert_eq!(model.len(), sim.len());
                let scale = max_abs(&model);
                assert!(scale > 0.0, "{structure:?} {mode:?} {name}: signal is zero");
                let err = max_diff(&model, &sim);
                assert!(
                    err <= 1e-9 * scale,
                    "{structure:?} {mode:?} {name}: max error {err:e} vs peak {scale:e}"
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 14, "7 structures x 2 modes");
}

/// How the position noise enters, end to end: the engine (Gaussian noise added to the position,
/// then the encoder's rounding) under the real cascade, friction off, holding position 0 for
/// 100 s, against the design's `sigma_m1R = H2(noise -> m1R) sqrt(q^2/12 + sigma_n^2)`. With
/// `sigma_n >= q/2` the rounding error is close to uniform and independent of the position (it is
/// dithered), the regime of the `q^2/12` model. The window holds 50 000 samples with a
/// correlation time of tens of samples: the rms is estimated to about 2 %; tolerance 5 %.
#[test]
fn engine_torque_noise_matches_the_designs_noise_budget_model() {
    for (quantum, noise) in [(0.0, 1e-5), (2e-5, 1e-5)] {
        let src = format!(
            "name = \"noise\"\nduration = 100.0\n[drive]\nencoder_resolution = {quantum:e}\n\
             noise = {noise:e}\nseed = 3\n[friction]\nmodel = \"none\"\n[reference]\n\
             shape = \"constant\"\nvalue = 0.0\n\
             [[structure]]\nname = \"A\"\nkind = \"standard\"\n\
             [[structure]]\nname = \"B9\"\nkind = \"acceleration-feedback\"\nestimator = \"filtered\"\n\
             [[structure]]\nname = \"B10\"\nkind = \"acceleration-feedback\"\n\
             estimator = \"double-derivative\"\n"
        );
        let sc = stiction_workbench::parse("noise.toml", &src, None).unwrap();
        let sigma = stiction_design::request::position_noise_rms(quantum, noise);
        for i in 0..sc.structures.len() {
            let run = sc.run(i).unwrap();
            assert_eq!(
                run.design.request.encoder_quantum,
                (quantum > 0.0).then_some(quantum)
            );
            assert_eq!(run.design.request.position_noise, Some(noise));
            let predicted = run
                .design
                .closed_loop()
                .unwrap()
                .torque_noise_rms(sigma)
                .unwrap();
            let measured = sc.metrics(&run.trace).torque_noise_rms.unwrap();
            assert!(
                (measured / predicted - 1.0).abs() < 0.05,
                "q = {quantum}, sigma_n = {noise}, {}: measured {measured} vs predicted {predicted}",
                run.structure
            );
        }
    }
}
