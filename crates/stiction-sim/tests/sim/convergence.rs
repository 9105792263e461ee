//! Convergence: fixed-step runs show the order of each method (DOP853: 8, RODAS4: 4), and the
//! default adaptive setting is within 1e-7 (relative to the largest position of the run) of a
//! converged solution at every sample, for stick-slip closed-loop runs.

use crate::common::*;
use stiction_sim::{
    Cogging, Engine, EngineConfig, FrictionModel, InitialState, IntegratorConfig, Karnopp, LuGre,
    Plant, Signal, Stribeck, Trace,
};

fn run_open_loop(f: FrictionModel, integ: IntegratorConfig, init: InitialState) -> Trace {
    let plant = Plant {
        cogging: Some(Cogging {
            amplitude: 0.02,
            periods_per_unit: 20.0,
            phase: 0.4,
        }),
        ..Plant::default()
    };
    let cfg = EngineConfig {
        integrator: integ,
        initial: init,
        ..EngineConfig::default()
    };
    let e = Engine::new(plant, f, cfg).unwrap();
    // smooth drive torque, keeps the shaft sliding forward (no mode switch, so the order shows)
    let mut c = OpenLoop(|m: &stiction_sim::Measurement| {
        0.15 + 0.1 * (std::f64::consts::TAU * 30.0 * m.t).sin()
    });
    e.run(&mut c, &Signal::Constant(0.0), 0.05).unwrap()
}

fn tight() -> IntegratorConfig {
    IntegratorConfig {
        rtol: 1e-13,
        atol: 1e-16,
        ..IntegratorConfig::default()
    }
}

fn observed_orders(f: FrictionModel, init: InitialState, steps: &[f64]) -> Vec<f64> {
    let reference = run_open_loop(f, tight(), init);
    let errs: Vec<f64> = steps
        .iter()
        .map(|&h| {
            let tr = run_open_loop(
                f,
                IntegratorConfig {
                    fixed_step: Some(h),
                    ..IntegratorConfig::default()
                },
                init,
            );
            assert!(
                tr.mode.iter().all(|m| *m == reference.mode[0]),
                "mode switch"
            );
            max_diff(&tr.speed, &reference.speed)
        })
        .collect();
    eprintln!("fixed-step errors {errs:?}");
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn dop853_slip_integration_has_order_eight() {
    let init = InitialState {
        speed: 0.05,
        torque: 0.15,
        ..InitialState::default()
    };
    let p = observed_orders(Stribeck::default().into(), init, &[1e-3, 5e-4, 2.5e-4]);
    eprintln!("observed orders {p:?}");
    for o in p {
        assert!((o - 8.0).abs() < 0.5, "observed order {o}");
    }
}

#[test]
fn rodas4_lugre_integration_has_order_four() {
    // in steady sliding at w = 0.05 (lambda = sigma0 |w| / g ~ 7e4 /s): bristle state at equilibrium
    let l = LuGre::default();
    let init = InitialState {
        speed: 0.05,
        torque: 0.15,
        bristle: l.curve.level(0.05) / l.sigma0,
        ..InitialState::default()
    };
    let p = observed_orders(l.into(), init, &[1e-4, 5e-5, 2.5e-5]);
    eprintln!("observed orders {p:?}");
    for o in p {
        assert!((o - 4.0).abs() < 0.6, "observed order {o}");
    }
}

/// Closed loops with stick-slip, P + PI with Table I gains. Scenario 0: trapezoidal position move,
/// load step inside an interval, torque limit, cogging. Scenario 1: the benchmark's run (position
/// step 0.01, load step 0.03 at 0.5003 s, 1 s).
fn closed_loop(f: FrictionModel, integ: IntegratorConfig, scenario: u8) -> Trace {
    let plant = if scenario == 0 {
        Plant {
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
    } else {
        Plant {
            load: Signal::Step {
                amplitude: 0.03,
                start: 0.5003,
            },
            ..Plant::default()
        }
    };
    let cfg = EngineConfig {
        integrator: integ,
        ..EngineConfig::default()
    };
    let g = table_one_position(plant.tm, plant.tb, plant.tei, cfg.sample_time);
    let e = Engine::new(plant, f, cfg).unwrap();
    let (reference, duration) = if scenario == 0 {
        (
            Signal::Trapezoid {
                distance: 0.02,
                max_speed: 0.2,
                acceleration: 5.0,
                start: 0.01,
            },
            0.4,
        )
    } else {
        (
            Signal::Step {
                amplitude: 0.01,
                start: 0.0,
            },
            1.0,
        )
    };
    e.run(&mut PPi::new(g), &reference, duration).unwrap()
}

fn default_accuracy(f: FrictionModel) {
    for scenario in [0, 1] {
        let conv = closed_loop(f, tight(), scenario);
        let conv2 = closed_loop(
            f,
            IntegratorConfig {
                rtol: 1e-12,
                atol: 1e-15,
                ..IntegratorConfig::default()
            },
            scenario,
        );
        let def = closed_loop(f, IntegratorConfig::default(), scenario);
        let scale = max_abs(&conv.position);
        let self_err = max_diff(&conv.position, &conv2.position) / scale;
        let err = max_diff(&def.position, &conv.position) / scale;
        let stuck = conv
            .mode
            .iter()
            .filter(|m| **m == stiction_sim::FrictionMode::Stuck)
            .count();
        eprintln!(
            "{f:?} scenario {scenario}: default error {err:e}, converged self-check {self_err:e}, \
             {} steps default, {stuck} stuck samples",
            def.steps
        );
        // the reference itself is converged far below the tested level
        assert!(self_err < 1e-9, "reference not converged: {self_err:e}");
        assert!(err <= 1e-7, "default setting error {err:e} > 1e-7");
    }
}

#[test]
fn closed_form_slip_equals_the_runge_kutta_slip() {
    // Karnopp without cogging takes the closed-form path; a zero-amplitude cogging forces the
    // DOP853 path on the same dynamics: two independent integrators of the same hybrid system.
    let plant = Plant {
        load: Signal::Step {
            amplitude: 0.03,
            start: 0.2503,
        },
        ..Plant::default()
    };
    let run = |p: Plant, integ: IntegratorConfig| {
        let cfg = EngineConfig {
            integrator: integ,
            ..EngineConfig::default()
        };
        let g = table_one_position(p.tm, p.tb, p.tei, cfg.sample_time);
        let e = Engine::new(p, FrictionModel::Karnopp(Karnopp::default()), cfg).unwrap();
        let r = Signal::Trapezoid {
            distance: 0.02,
            max_speed: 0.2,
            acceleration: 5.0,
            start: 0.01,
        };
        e.run(&mut PPi::new(g), &r, 0.4).unwrap()
    };
    let exact = run(plant.clone(), IntegratorConfig::default());
    let rk = run(
        Plant {
            cogging: Some(Cogging {
                amplitude: 0.0,
                periods_per_unit: 1.0,
                phase: 0.0,
            }),
            ..plant
        },
        tight(),
    );
    let scale = max_abs(&exact.position);
    let err = max_diff(&exact.position, &rk.position) / scale;
    eprintln!("closed form vs DOP853 (rtol 1e-13): {err:e}");
    assert!(err <= 1e-10, "{err:e}");
    assert_eq!(exact.mode, rk.mode);
}

#[test]
fn default_setting_is_within_1e_7_of_converged_karnopp() {
    default_accuracy(Karnopp::default().into());
}

#[test]
fn default_setting_is_within_1e_7_of_converged_stribeck() {
    default_accuracy(Stribeck::default().into());
}

#[test]
fn default_setting_is_within_1e_7_of_converged_lugre() {
    default_accuracy(LuGre::default().into());
}
