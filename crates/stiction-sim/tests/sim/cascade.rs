//! The drive's own controller code (`stiction_control::Cascade`) through the adapter gives the same
//! run as the independent MODEL.md difference equations of the test helper, and reports its
//! breakdown as channels.

use crate::common::*;
use stiction_control::{
    AntiWindup, Cascade, CascadeParams, DisturbanceObserver, DisturbanceObserverParams, Mode,
    PositionP, PositionPParams, SpeedController, SpeedControllerForm, SpeedControllerParams,
    SpeedDifferentiator, SpeedDifferentiatorParams,
};
use stiction_sim::{
    CascadeController, Controller, Engine, EngineConfig, FrictionModel, Karnopp, Plant, Signal,
};

fn structure_a(g: &Gains, tb_over_t: f64) -> Cascade<f64> {
    Cascade::try_new(CascadeParams {
        mode: Mode::Position(PositionP::try_new(PositionPParams { ka: g.ka }).unwrap()),
        differentiator: SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            tb_over_t,
            fir: None,
        })
        .unwrap(),
        speed_controller: SpeedController::try_new(SpeedControllerParams {
            form: SpeedControllerForm::Ip,
            t_over_ti: g.t_over_ti,
            kw: g.kw,
            km: 0.0,
            output_limit: None,
            anti_windup: AntiWindup::None,
        })
        .unwrap(),
        estimator: None,
        dob: None,
        output_gain: 1.0,
    })
    .unwrap()
}

#[test]
fn cascade_adapter_matches_the_model_difference_equations() {
    let plant = Plant {
        load: Signal::Step {
            amplitude: 0.02,
            start: 0.1504,
        },
        ..Plant::default()
    };
    let cfg = EngineConfig::default();
    let e = Engine::new(
        plant.clone(),
        FrictionModel::Karnopp(Karnopp::default()),
        cfg,
    )
    .unwrap();
    let g = table_one_position(plant.tm, plant.tb, plant.tei, cfg.sample_time);
    let mut cascade =
        CascadeController::try_new(structure_a(&g, plant.tb / cfg.sample_time)).unwrap();
    let reference = Signal::Step {
        amplitude: 0.01,
        start: 0.0,
    };
    let a = e.run(&mut cascade, &reference, 0.3).unwrap();
    let b = e.run(&mut PPi::new(g), &reference, 0.3).unwrap();
    let scale = max_abs(&b.position);
    // same equations, different code and operation order: rounding-level agreement
    assert!(max_diff(&a.position, &b.position) <= 1e-12 * scale);
    assert!(max_diff(&a.torque_ref, &b.torque_ref) <= 1e-12 * max_abs(&b.torque_ref));
    assert_eq!(
        a.channel_names,
        [
            "speed_ref",
            "speed_meas",
            "integral",
            "proportional",
            "acceleration",
            "disturbance",
            "unlimited",
            "output",
            "saturated"
        ]
    );
    let integral = a.channel("integral").unwrap();
    let integral_b = b.channel("integral").unwrap();
    assert!(max_diff(&integral, &integral_b) <= 1e-12 * max_abs(&integral_b));
    let out = a.channel("output").unwrap();
    assert_eq!(
        out, a.torque_ref,
        "no plant limit: applied = cascade output"
    );
    let wm = a.channel("speed_meas").unwrap();
    assert_eq!(
        wm, a.speed_measured,
        "cascade and engine differentiate alike"
    );
    // the run really stuck somewhere (friction is active in this comparison)
    assert!(a.mode.contains(&stiction_sim::FrictionMode::Stuck));
}

#[test]
fn cascade_channels_include_the_estimates_that_exist() {
    let g = table_one_position(0.1, 1.0, 0.5e-3, 1e-3);
    let mut c = structure_a(&g, 1000.0);
    c.dob = Some(
        DisturbanceObserver::try_new(DisturbanceObserverParams {
            pole: (-1e-3f64 / 2e-3).exp(),
            gain: 0.1 / 2e-3,
        })
        .unwrap(),
    );
    let cc = CascadeController::try_new(c).unwrap();
    assert_eq!(cc.channels().len(), 10);
    assert_eq!(cc.channels()[9], "disturbance_estimate");
    let e = Engine::new(
        Plant::default(),
        FrictionModel::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let mut cc = cc;
    let tr = e.run(&mut cc, &Signal::Constant(0.005), 0.05).unwrap();
    let m2e = tr.channel("disturbance_estimate").unwrap();
    assert!(m2e.iter().all(|v| v.is_finite()) && m2e.iter().any(|v| *v != 0.0));
}
