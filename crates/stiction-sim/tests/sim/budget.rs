//! Bounded work: stiff slip dynamics (tiny `Tei` or `TM`) run in bounded time on the RODAS4 path
//! and agree with tightly converged references; the step budget and the deadline end a run with
//! their typed errors; inputs whose work has no bound (a load sine far above the sampling, cogging
//! with an absurd spatial frequency) end in the budget error instead of running for minutes.
//! Every run is under a wall-clock guard so a regression fails instead of hanging.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::common::*;
use stiction_sim::{
    Cogging, Engine, EngineConfig, FrictionModel, IntegratorConfig, LikelyCause, Plant, Signal,
    SimError, SlipIntegrator, Stribeck, Trace, WorkBudget, WorkKind,
};

/// Runs `f` in a thread; fails if it takes longer than `limit`. Returns the value and the time.
fn guarded<T: Send + 'static>(
    what: &str,
    limit: Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> (T, Duration) {
    let (tx, rx) = mpsc::channel();
    let start = Instant::now();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(limit) {
        Ok(v) => (v, start.elapsed()),
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{what}: not finished within {limit:?}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{what}: the run panicked"),
    }
}

/// The stick-slip closed loop of the convergence tests (scenario 0): trapezoidal move of 0.02,
/// load step inside an interval, torque limit, cogging; Stribeck friction; P + PI with Table I
/// gains of the plant's own `Tei`.
fn stribeck_loop(plant: Plant, integ: IntegratorConfig, duration: f64) -> Result<Trace, SimError> {
    let cfg = EngineConfig {
        integrator: integ,
        // The explicit references of stiff runs take far more than the default budget.
        budget: WorkBudget {
            max_steps: Some(u64::MAX),
            deadline: None,
        },
        ..EngineConfig::default()
    };
    let g = table_one_position(plant.tm, plant.tb, plant.tei, cfg.sample_time);
    let e = Engine::new(plant, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
    let reference = Signal::Trapezoid {
        distance: 0.02,
        max_speed: 0.2,
        acceleration: 5.0,
        start: 0.01,
    };
    e.run(&mut PPi::new(g), &reference, duration)
}

fn plant(tei: f64, tm: f64) -> Plant {
    Plant {
        tei,
        tm,
        torque_limit: Some(1.5),
        load: Signal::Step {
            amplitude: 0.03,
            start: 0.2503,
        },
        cogging: Some(Cogging {
            amplitude: 0.01,
            periods_per_unit: 50.0,
            phase: 0.0,
        }),
        ..Plant::default()
    }
}

fn tight(slip_integrator: SlipIntegrator) -> IntegratorConfig {
    IntegratorConfig {
        rtol: 1e-12,
        atol: 1e-15,
        slip_integrator,
        ..IntegratorConfig::default()
    }
}

fn stuck_samples(t: &Trace) -> usize {
    t.mode
        .iter()
        .filter(|m| **m == stiction_sim::FrictionMode::Stuck)
        .count()
}

/// Relative position error of `run` against `reference` at every sample, and both step counts.
fn compare(what: &str, run: &Trace, reference: &Trace) -> f64 {
    let scale = max_abs(&reference.position);
    let err = max_diff(&run.position, &reference.position) / scale;
    eprintln!(
        "{what}: relative error {err:e}; run {} steps ({} stiff, {} work), reference {} steps \
         ({} stiff); {} stuck samples",
        run.steps,
        run.stiff_slip_steps,
        run.work,
        reference.steps,
        reference.stiff_slip_steps,
        stuck_samples(run)
    );
    err
}

#[test]
fn default_drive_never_takes_the_stiff_path() {
    // The project's drive (T/Tei = 2, Stribeck T max|mf'|/TM = 0.26) stays on DOP853: the
    // accuracy tests of the explicit path keep covering the default runs.
    let tr = stribeck_loop(plant(0.5e-3, 0.1), IntegratorConfig::default(), 0.4).unwrap();
    assert_eq!(tr.stiff_slip_steps, 0);
    assert!(tr.steps > 100);
}

#[test]
fn tei_1e_9_stribeck_run_is_fast_and_converged() {
    // The explicit slip steps would shrink to about Tei (3e8 steps for this run); RODAS4 takes
    // the slip phases at the accuracy's step size.
    let (run, took) = guarded("tei = 1e-9, default", Duration::from_secs(5), || {
        stribeck_loop(plant(1e-9, 0.1), IntegratorConfig::default(), 0.4).unwrap()
    });
    eprintln!("tei = 1e-9: {took:?}");
    assert!(run.stiff_slip_steps > 0 && stuck_samples(&run) > 10);
    let (reference, _) = guarded("tei = 1e-9, tight", Duration::from_secs(20), || {
        stribeck_loop(plant(1e-9, 0.1), tight(SlipIntegrator::Auto), 0.4).unwrap()
    });
    let (reference2, _) = guarded("tei = 1e-9, tighter", Duration::from_secs(20), || {
        let integ = IntegratorConfig {
            rtol: 1e-13,
            atol: 1e-16,
            ..IntegratorConfig::default()
        };
        stribeck_loop(plant(1e-9, 0.1), integ, 0.4).unwrap()
    });
    let self_err = compare("tei = 1e-9, reference self-check", &reference2, &reference);
    assert!(self_err < 1e-9, "reference not converged: {self_err:e}");
    let err = compare("tei = 1e-9, default vs tight", &run, &reference);
    assert!(err < 1e-7, "default setting error {err:e}");
}

#[test]
fn stiff_paths_agree_with_the_explicit_integrator() {
    // Independent references: Dormand-Prince on (m1, w, a) at tight tolerances, on drives stiff
    // for the sampling (Auto takes a stiff path) yet still affordable for the explicit method
    // (steps of about 3 Tei or 3 TM/|mf'|).
    for (what, tei, tm, integ) in [
        // T/Tei = 1e4: exact current loop, Dormand-Prince on the mechanics.
        ("tei = 1e-7", 1e-7, 0.1, IntegratorConfig::default()),
        // T max|mf'|/TM = 2.6e3: exact current loop, RODAS4 on the mechanics.
        ("tm = 1e-5", 0.5e-3, 1e-5, IntegratorConfig::default()),
        // The default drive forced onto RODAS4.
        (
            "default drive, RODAS4 forced",
            0.5e-3,
            0.1,
            IntegratorConfig {
                slip_integrator: SlipIntegrator::Stiff,
                ..IntegratorConfig::default()
            },
        ),
    ] {
        let (run, _) = guarded(what, Duration::from_secs(5), move || {
            stribeck_loop(plant(tei, tm), integ, 0.3).unwrap()
        });
        let (explicit, _) = guarded(what, Duration::from_secs(60), move || {
            stribeck_loop(plant(tei, tm), tight(SlipIntegrator::Explicit), 0.3).unwrap()
        });
        assert!(run.stiff_slip_steps > 0, "{what}");
        assert_eq!(explicit.stiff_slip_steps, 0);
        let err = compare(
            &format!("{what}: default vs explicit tight"),
            &run,
            &explicit,
        );
        assert!(err < 1e-7, "{what}: stiff path error {err:e}");
    }
}

#[test]
fn small_tm_stribeck_run_is_bounded() {
    // TM = 1e-5: the Stribeck slope over TM (about 2.6e6 /s) is stiff for T = 1 ms.
    let (run, took) = guarded("tm = 1e-5", Duration::from_secs(5), || {
        stribeck_loop(plant(0.5e-3, 1e-5), IntegratorConfig::default(), 0.4)
    });
    eprintln!("tm = 1e-5: {took:?}, {:?}", run.as_ref().map(|t| t.work));
    let run = run.unwrap();
    assert!(run.stiff_slip_steps > 0 && stuck_samples(&run) > 10);
    // Both tiny at once.
    let (run, took) = guarded("tei = 1e-9, tm = 1e-5", Duration::from_secs(5), || {
        stribeck_loop(plant(1e-9, 1e-5), IntegratorConfig::default(), 0.4)
    });
    eprintln!(
        "tei = 1e-9, tm = 1e-5: {took:?}, {:?}",
        run.as_ref().map(|t| t.work)
    );
    assert!(run.unwrap().stiff_slip_steps > 0);
}

#[test]
fn step_budget_error_fires_and_names_the_cause() {
    let integ = IntegratorConfig {
        slip_integrator: SlipIntegrator::Explicit,
        ..IntegratorConfig::default()
    };
    let cfg = EngineConfig {
        integrator: integ,
        budget: WorkBudget {
            max_steps: Some(50),
            deadline: None,
        },
        ..EngineConfig::default()
    };
    let p = plant(1e-6, 0.1);
    let g = table_one_position(p.tm, p.tb, p.tei, cfg.sample_time);
    let e = Engine::new(p, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
    let reference = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    let err = e.run(&mut PPi::new(g), &reference, 1.0).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    match err {
        SimError::StepBudget {
            limit,
            mostly,
            cause: LikelyCause::StiffSlip {
                tei, sample_time, ..
            },
            ..
        } => {
            assert_eq!(limit, 50);
            assert_eq!(mostly, WorkKind::Slip);
            assert_eq!(tei, 1e-6);
            assert!((sample_time - 1e-3).abs() < 1e-15);
        }
        e => panic!("expected the step budget error, got {e}"),
    }
    assert!(msg.contains("likely cause: slip dynamics too stiff for the explicit integrator"));
    assert!(
        msg.contains("Tei = 1e-6 s, TM = 0.1 s, T = 0.001 s"),
        "{msg}"
    );
}

#[test]
fn deadline_in_the_past_stops_the_run() {
    let cfg = EngineConfig {
        budget: WorkBudget {
            max_steps: None,
            deadline: Some(Instant::now()),
        },
        ..EngineConfig::default()
    };
    let p = plant(0.5e-3, 0.1);
    let g = table_one_position(p.tm, p.tb, p.tei, cfg.sample_time);
    let e = Engine::new(p, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
    let reference = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    let err = e.run(&mut PPi::new(g), &reference, 1.0).unwrap_err();
    assert!(
        matches!(err, SimError::Deadline { time, work } if time == 0.0 && work == 1),
        "{err}"
    );
    // A deadline far ahead changes nothing.
    let cfg = EngineConfig {
        budget: WorkBudget {
            max_steps: None,
            deadline: Some(Instant::now() + Duration::from_secs(3600)),
        },
        ..cfg
    };
    let with = stribeck_loop_cfg(cfg);
    let without = stribeck_loop_cfg(EngineConfig::default());
    assert_eq!(with.position, without.position);
    assert_eq!(with.work, without.work);
}

fn stribeck_loop_cfg(cfg: EngineConfig) -> Trace {
    let p = plant(0.5e-3, 0.1);
    let g = table_one_position(p.tm, p.tb, p.tei, cfg.sample_time);
    let e = Engine::new(p, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
    let reference = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    e.run(&mut PPi::new(g), &reference, 0.3).unwrap()
}

/// A run whose work has no useful bound ends in the budget error within the guard; returns its
/// likely cause.
fn budget_error(what: &str, plant: Plant, reference: Signal, duration: f64) -> LikelyCause {
    let (r, took) = guarded(what, Duration::from_secs(10), move || {
        let cfg = EngineConfig::default();
        let g = table_one_position(plant.tm, plant.tb, plant.tei, cfg.sample_time);
        let e = Engine::new(plant, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
        e.run(&mut PPi::new(g), &reference, duration)
    });
    match r {
        Err(e @ SimError::StepBudget { cause, .. }) => {
            eprintln!("{what}: {took:?}: {e}");
            cause
        }
        Err(e) => panic!("{what}: expected the budget error, got {e}"),
        Ok(t) => panic!(
            "{what}: expected the budget error, finished with {} work",
            t.work
        ),
    }
}

#[test]
fn unbounded_work_ends_in_the_budget_error() {
    let step = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    // Cogging with 1e12 periods per unit of position (> 60 s for 0.5 s before the budget).
    let p = Plant {
        cogging: Some(Cogging {
            amplitude: 0.01,
            periods_per_unit: 1e12,
            phase: 0.0,
        }),
        ..Plant::default()
    };
    let cause = budget_error("cogging periods = 1e12", p, step.clone(), 0.5);
    assert!(
        matches!(cause, LikelyCause::FastCogging { periods_per_unit, .. } if periods_per_unit == 1e12)
    );
    // A load sine at 1e9 Hz (> 20 s before the budget).
    let p = Plant {
        load: Signal::Sine {
            amplitude: 0.05,
            frequency_hz: 1e9,
            phase: 0.0,
            offset: 0.0,
        },
        ..Plant::default()
    };
    let cause = budget_error("load sine at 1e9 Hz", p, step, 0.5);
    assert!(matches!(cause, LikelyCause::FastLoad { frequency_hz, .. } if frequency_hz == 1e9));
}
