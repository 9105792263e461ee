//! A 1-s run at T = 1 ms under structure A (P position + modified PI speed, Table I gains for the
//! project defaults), at the default accuracy:
//!
//! * `run_1s_stribeck`, `run_1s_lugre`: position step of 0.01 at t = 0, load step of 0.03 at
//!   t = 0.5003 s (inside an interval); mostly stuck with Stribeck.
//! * `run_1s_stribeck_sliding`: trapezoid move of 0.4 (0.5 /s cruise, 5 /s^2), no load, Stribeck:
//!   sliding almost all the time (the DOP853 path's cost per sliding sample).
//! * `run_1s_stribeck_low_speed` and `run_1s_stribeck_low_speed_tei_1e-6`: the low-speed scenario
//!   (speed mode, constant `wR = 0.001` about `wS`, T = 2 ms, Table I speed-loop gains of the
//!   plant's own `TS = T + Tei`): stick-slip, once with the default `Tei = 0.5 ms` and once with
//!   `Tei = 1 us` (stiff slip: the current loop exact, Dormand-Prince 5(4) on the mechanics).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stiction_control::{
    AntiWindup, Cascade, CascadeParams, Mode, PositionP, PositionPParams, SpeedController,
    SpeedControllerForm, SpeedControllerParams, SpeedDifferentiator, SpeedDifferentiatorParams,
};
use stiction_sim::{
    CascadeController, Engine, EngineConfig, FrictionModel, LuGre, Plant, Signal, Stribeck,
};

/// Table I, position loop, Km = 0: TS = T + Tei, D2 = 0.38, D3 = D4 = 0.5,
/// Te = TS/(D4 D3 D2), TI = D3 D2^2 Te^2/TM, Kw = D2 Te/TI, Ka = TB/Te.
fn controller(plant: &Plant, t: f64) -> CascadeController {
    let (d2, d3, d4) = (0.38, 0.5, 0.5);
    let ts = t + plant.tei;
    let te = ts / (d4 * d3 * d2);
    let ti = d3 * d2 * d2 * te * te / plant.tm;
    let kw = d2 * te / ti;
    let ka = plant.tb / te;
    cascade(
        plant,
        t,
        Mode::Position(PositionP::try_new(PositionPParams { ka }).unwrap()),
        ti,
        kw,
    )
}

/// Table I, speed loop, Km = 0: D2 = D3 = 0.5, Te = TS/(D3 D2), TI = D3 D2^2 Te^3/(TM TS),
/// Kw = Te/TI.
fn speed_controller(plant: &Plant, t: f64) -> CascadeController {
    let (d2, d3) = (0.5, 0.5);
    let ts = t + plant.tei;
    let te = ts / (d3 * d2);
    let ti = d3 * d2 * d2 * te.powi(3) / (plant.tm * ts);
    cascade(plant, t, Mode::Speed, ti, te / ti)
}

fn cascade(plant: &Plant, t: f64, mode: Mode<f64>, ti: f64, kw: f64) -> CascadeController {
    let cascade = Cascade::try_new(CascadeParams {
        mode,
        differentiator: SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            tb_over_t: plant.tb / t,
            fir: None,
        })
        .unwrap(),
        speed_controller: SpeedController::try_new(SpeedControllerParams {
            form: SpeedControllerForm::Ip,
            t_over_ti: t / ti,
            kw,
            km: 0.0,
            output_limit: None,
            anti_windup: AntiWindup::None,
        })
        .unwrap(),
        estimator: None,
        dob: None,
        output_gain: 1.0,
    })
    .unwrap();
    CascadeController::try_new(cascade).unwrap()
}

fn bench(c: &mut Criterion) {
    let plant = Plant {
        load: Signal::Step {
            amplitude: 0.03,
            start: 0.5003,
        },
        ..Plant::default()
    };
    let cfg = EngineConfig::default();
    let step = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    // Sliding-dominated: a trapezoid move of 0.4 (accelerate 0.1 s at 5 /s^2 to 0.5 /s, cruise
    // 0.7 s, decelerate 0.1 s, arriving at 0.9 s), no load: the shaft slides almost all the time.
    let trapezoid = Signal::Trapezoid {
        distance: 0.4,
        max_speed: 0.5,
        acceleration: 5.0,
        start: 0.0,
    };
    let no_load = Plant::default();
    let stribeck = FrictionModel::Stribeck(Stribeck::default());
    for (name, friction, plant, reference) in [
        ("run_1s_stribeck", stribeck, &plant, &step),
        (
            "run_1s_lugre",
            FrictionModel::LuGre(LuGre::default()),
            &plant,
            &step,
        ),
        ("run_1s_stribeck_sliding", stribeck, &no_load, &trapezoid),
    ] {
        let engine = Engine::new(plant.clone(), friction, cfg).unwrap();
        let ctl = controller(plant, cfg.sample_time);
        run(c, name, &engine, ctl, reference);
    }
    // The low-speed scenario (scenarios/low-speed.toml): speed mode, T = 2 ms, wR = 0.001.
    let low = EngineConfig {
        sample_time: 2e-3,
        ..EngineConfig::default()
    };
    let w_ref = Signal::Step {
        amplitude: 0.001,
        start: 0.0,
    };
    for (name, tei) in [
        ("run_1s_stribeck_low_speed", 0.5e-3),
        ("run_1s_stribeck_low_speed_tei_1e-6", 1e-6),
    ] {
        let plant = Plant {
            tei,
            ..Plant::default()
        };
        let engine = Engine::new(plant.clone(), stribeck, low).unwrap();
        let ctl = speed_controller(&plant, low.sample_time);
        run(c, name, &engine, ctl, &w_ref);
    }
}

fn run(
    c: &mut Criterion,
    name: &str,
    engine: &Engine,
    mut ctl: CascadeController,
    reference: &Signal,
) {
    {
        let tr = engine.run(&mut ctl, reference, 1.0).unwrap();
        let stuck = tr
            .mode
            .iter()
            .filter(|m| **m == stiction_sim::FrictionMode::Stuck)
            .count();
        eprintln!(
            "{name}: {} samples, {} integration steps ({} rejected), {stuck} stuck samples, final \
             position {:.6}",
            tr.len(),
            tr.steps,
            tr.rejected_steps,
            tr.position.last().unwrap()
        );
    }
    c.bench_function(name, |b| {
        b.iter(|| {
            ctl.reset();
            black_box(engine.run(&mut ctl, black_box(reference), 1.0).unwrap())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
