//! LuGre: steady sliding friction equals the Stribeck curve; pre-sliding displacement is
//! proportional to the torque with compliance 1/sigma0.

use crate::common::*;
use stiction_sim::{
    Controller, Engine, EngineConfig, Friction, FrictionModel, LuGre, Measurement, Plant, Signal,
    Stribeck,
};

/// Speed-mode modified PI with Table I speed-loop gains (Km = 0, D2 = D3 = 0.5):
/// Te = TS/(D3 D2), TI = D2 Te^2/TM, Kw = Te/TI.
struct SpeedPi {
    t_over_ti: f64,
    kw: f64,
    integral: f64,
}

impl SpeedPi {
    fn new(tm: f64, t: f64, tei: f64) -> Self {
        let ts = t + tei;
        let te = ts / (0.5 * 0.5);
        let ti = 0.5 * te * te / tm;
        Self {
            t_over_ti: t / ti,
            kw: te / ti,
            integral: 0.0,
        }
    }
}

impl Controller for SpeedPi {
    fn update(&mut self, m: &Measurement) -> f64 {
        self.integral += self.t_over_ti * (m.reference - m.speed);
        self.integral - self.kw * m.speed
    }
}

#[test]
fn steady_sliding_friction_is_the_stribeck_curve() {
    let l = LuGre::default();
    let curve = Stribeck {
        viscous: l.sigma2,
        ..l.curve
    };
    let plant = Plant::default();
    let cfg = EngineConfig::default();
    let e = Engine::new(plant.clone(), FrictionModel::LuGre(l), cfg).unwrap();
    for w in [0.002, 0.005, 0.02, 0.1, 0.5, -0.01, -0.3] {
        let mut c = SpeedPi::new(plant.tm, cfg.sample_time, plant.tei);
        let tr = e.run(&mut c, &Signal::Constant(w), 0.5).unwrap();
        let k = tr.len() - 1;
        let (ws, mf) = (tr.speed[k], tr.friction[k]);
        assert!(
            (ws - w).abs() <= 1e-6 * w.abs(),
            "speed {ws} not settled at {w}"
        );
        let expect = curve.steady_state(ws);
        // 1e-7 relative: after 0.5 s the loop and the bristle have settled to rounding level
        assert!(
            (mf - expect).abs() <= 1e-7 * expect.abs(),
            "w={w}: LuGre {mf} vs Stribeck {expect}"
        );
        // and the motor torque carries exactly that friction (steady state, no load)
        assert!((tr.torque[k] - expect).abs() <= 1e-6 * expect.abs());
    }
}

#[test]
fn presliding_displacement_is_torque_over_sigma0() {
    let l = LuGre::default();
    let plant = Plant::default();
    let e = Engine::new(
        plant.clone(),
        FrictionModel::LuGre(l),
        EngineConfig::default(),
    )
    .unwrap();
    let settle = |m: f64| {
        let tr = e
            .run(&mut OpenLoop(move |_| m), &Signal::Constant(0.0), 0.2)
            .unwrap();
        // at rest after the critically damped pre-sliding transient
        let k = tr.len() - 1;
        assert!(tr.speed[k].abs() < 1e-12, "not at rest: {}", tr.speed[k]);
        tr.position[k]
    };
    let ms = [1e-4, 2e-4, 4e-4, 1e-3];
    let a: Vec<f64> = ms.iter().map(|&m| settle(m)).collect();
    for (m, a) in ms.iter().zip(&a) {
        let compliance = a * plant.tb / m;
        eprintln!(
            "presliding m={m:e}: sigma0 TB a / m = {}",
            compliance * l.sigma0
        );
        // z = TB a up to the second-order slip term int sigma0 |w| z / g, relative ~ m / (2 mS)
        // (measured 5.0e-4 at m = 1e-4): bound it by m / mS
        assert!(
            (compliance * l.sigma0 - 1.0).abs() < m / l.curve.breakaway,
            "m={m}: TB a / m = {compliance:e}, 1/sigma0 = {:e}",
            1.0 / l.sigma0
        );
    }
    // proportional: doubling the torque doubles the displacement (to the same O(m/mC))
    assert!((a[1] / a[0] - 2.0).abs() < 2.0 * 2e-4 / l.curve.breakaway);
    assert!((a[2] / a[1] - 2.0).abs() < 2.0 * 4e-4 / l.curve.breakaway);
}
