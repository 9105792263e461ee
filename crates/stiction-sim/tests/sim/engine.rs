//! Engine features against their definitions: encoder quantization, seeded noise, eq. (1),
//! computation delay, torque limit, the trace's friction/acceleration bookkeeping.

use crate::common::*;
use stiction_sim::{
    Controller, Engine, EngineConfig, FrictionMode, FrictionModel, Karnopp, Measurement, Noise,
    Plant, Signal, Stribeck,
};

/// Records every measurement it sees; outputs a fixed open-loop torque sequence.
struct Recorder {
    seen: Vec<Measurement>,
    torque: fn(usize) -> f64,
}

impl Controller for Recorder {
    fn update(&mut self, m: &Measurement) -> f64 {
        self.seen.push(*m);
        (self.torque)(m.k)
    }
    fn channels(&self) -> &[&'static str] {
        &["k"]
    }
    fn report(&self, out: &mut [f64]) {
        out[0] = self.seen.len() as f64 - 1.0;
    }
}

fn torque(k: usize) -> f64 {
    0.3 * ((k as f64) * 0.05).sin() + 0.05
}

fn torque_small(k: usize) -> f64 {
    0.13 * ((k as f64) * 0.03).sin()
}

fn run(cfg: EngineConfig, plant: Plant) -> (stiction_sim::Trace, Vec<Measurement>) {
    let e = Engine::new(plant, FrictionModel::Stribeck(Stribeck::default()), cfg).unwrap();
    let mut c = Recorder {
        seen: vec![],
        torque,
    };
    let tr = e.run(&mut c, &Signal::Constant(0.25), 0.2).unwrap();
    (tr, c.seen)
}

#[test]
fn measurement_follows_quantization_noise_and_eq_1() {
    let q = 1e-4;
    let cfg = EngineConfig {
        encoder_quantum: Some(q),
        noise: Some(Noise {
            std_dev: 2e-4,
            seed: 7,
        }),
        ..EngineConfig::default()
    };
    let (tr, seen) = run(cfg, Plant::default());
    assert_eq!(seen.len(), tr.len());
    let tb_over_t = 1.0 / 1e-3;
    let mut resid = vec![];
    for k in 0..tr.len() {
        let m = &seen[k];
        assert_eq!(m.k, k);
        assert_eq!(m.t, k as f64 * 1e-3);
        assert_eq!(m.reference, 0.25);
        // on the encoder grid
        let n = m.position / q;
        assert!(
            (n - n.round()).abs() < 1e-9,
            "not quantized: {}",
            m.position
        );
        assert_eq!(m.position, tr.position_measured[k]);
        // eq. (1), am[-1] = am[0]
        let wm = if k == 0 {
            0.0
        } else {
            tb_over_t * (seen[k].position - seen[k - 1].position)
        };
        assert_eq!(m.speed, wm);
        assert_eq!(tr.speed_measured[k], wm);
        resid.push(m.position - tr.position[k]);
        assert_eq!(
            tr.channels[k], k as f64,
            "channel row k holds the report after update k"
        );
    }
    // noise statistics: N(0, 2e-4) plus uniform quantization error (q^2/12): std ~ 2.0e-4
    let n = resid.len() as f64;
    let mean = resid.iter().sum::<f64>() / n;
    let sd = (resid.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let expect = (4e-8f64 + q * q / 12.0).sqrt();
    // 201 samples: the sample sd is within ~15 % of the true one with overwhelming probability
    // (fixed seed, so the check is deterministic)
    assert!((sd / expect - 1.0).abs() < 0.15, "sd {sd:e} vs {expect:e}");
    assert!(mean.abs() < 4.0 * expect / n.sqrt(), "mean {mean:e}");
    // deterministic: same seed same bytes, other seed other noise
    let (tr2, _) = run(cfg, Plant::default());
    assert_eq!(tr, tr2);
    let (tr3, _) = run(
        EngineConfig {
            noise: Some(Noise {
                std_dev: 2e-4,
                seed: 8,
            }),
            ..cfg
        },
        Plant::default(),
    );
    assert_ne!(tr.position_measured, tr3.position_measured);
}

#[test]
fn computation_delay_applies_each_output_one_sample_late() {
    let (tr, _) = run(
        EngineConfig {
            computation_delay: true,
            ..EngineConfig::default()
        },
        Plant::default(),
    );
    assert_eq!(tr.torque_ref[0], 0.0);
    for k in 1..tr.len() {
        assert_eq!(tr.torque_ref[k], torque(k - 1));
    }
    let (tr0, _) = run(EngineConfig::default(), Plant::default());
    for k in 0..tr0.len() {
        assert_eq!(tr0.torque_ref[k], torque(k));
    }
}

#[test]
fn torque_limit_clamps_the_applied_reference() {
    let plant = Plant {
        torque_limit: Some(0.2),
        ..Plant::default()
    };
    let (tr, _) = run(EngineConfig::default(), plant);
    let mut clipped = 0;
    for k in 0..tr.len() {
        let want = torque(k).clamp(-0.2, 0.2);
        assert_eq!(tr.torque_ref[k], want);
        if want != torque(k) {
            clipped += 1;
        }
        assert!(tr.torque[k].abs() <= 0.2 + 1e-15, "m1 beyond the limit");
    }
    assert!(clipped > 10, "limit never active: not a test");
}

#[test]
fn recorded_friction_and_acceleration_torque_are_consistent() {
    // In stick the friction balances the net torque and the ideal measured acceleration torque is 0;
    // in slip it is the curve at the recorded speed.
    let e = Engine::new(
        Plant {
            load: Signal::Table(vec![(0.0, 0.0), (0.05, 0.04), (0.1, -0.02)]),
            ..Plant::default()
        },
        FrictionModel::Karnopp(Karnopp::default()),
        EngineConfig::default(),
    )
    .unwrap();
    let mut c = Recorder {
        seen: vec![],
        torque: torque_small,
    };
    let tr = e.run(&mut c, &Signal::Constant(0.0), 0.4).unwrap();
    let k = Karnopp::default();
    let (mut n_stuck, mut n_slip) = (0, 0);
    for i in 0..tr.len() {
        let net = tr.torque[i] - tr.load[i] - tr.cogging[i];
        match tr.mode[i] {
            FrictionMode::Stuck => {
                n_stuck += 1;
                assert_eq!(tr.friction[i], net);
                assert!(net.abs() <= k.breakaway);
                assert_eq!(c.seen[i].accel_torque, 0.0);
                assert_eq!(tr.speed[i], 0.0);
            }
            FrictionMode::Forward | FrictionMode::Backward => {
                n_slip += 1;
                let dir = if tr.mode[i] == FrictionMode::Forward {
                    1.0
                } else {
                    -1.0
                };
                assert_eq!(tr.friction[i], dir * k.coulomb + k.viscous * tr.speed[i]);
                assert!((c.seen[i].accel_torque - (net - tr.friction[i])).abs() < 1e-15);
                assert!(tr.speed[i] * dir >= 0.0);
            }
            m => panic!("unexpected mode {m:?}"),
        }
    }
    assert!(n_stuck > 5 && n_slip > 5, "stuck {n_stuck}, slip {n_slip}");
    let _ = max_abs(&tr.position);
}

#[test]
fn a_load_step_exactly_at_a_sample_breaks_away_at_that_sample() {
    let t_step = 100.0 * 1e-3;
    let e = Engine::new(
        Plant {
            load: Signal::Step {
                amplitude: -0.08,
                start: t_step,
            },
            ..Plant::default()
        },
        FrictionModel::Karnopp(Karnopp::default()),
        EngineConfig::default(),
    )
    .unwrap();
    let mut c = Recorder {
        seen: vec![],
        torque: |_| 0.05,
    };
    let tr = e.run(&mut c, &Signal::Constant(0.0), 0.2).unwrap();
    // before: |m1 - m2| = 0.05 < mS, stuck; at the step: 0.05 + 0.08 = 0.13 > mS
    assert_eq!(tr.mode[99], FrictionMode::Stuck);
    assert_eq!(tr.t[100], t_step);
    assert_eq!(
        tr.mode[100],
        FrictionMode::Forward,
        "the switch at kT is recorded at kT"
    );
    assert_eq!(tr.friction[100], Karnopp::default().coulomb);
    assert_eq!(tr.position[100], 0.0);
    assert!(tr.position[101] > 0.0);
}

/// A controller with two channels (another channel layout than `Recorder`'s).
struct TwoChannels;

impl Controller for TwoChannels {
    fn update(&mut self, m: &Measurement) -> f64 {
        0.2 * (m.k as f64 * 0.1).cos()
    }
    fn channels(&self) -> &[&'static str] {
        &["a", "b"]
    }
    fn report(&self, out: &mut [f64]) {
        out[0] = 1.0;
        out[1] = 2.0;
    }
}

#[test]
fn a_reused_trace_records_what_a_fresh_one_does() {
    let e = Engine::new(
        Plant::default(),
        FrictionModel::Stribeck(Stribeck::default()),
        EngineConfig::default(),
    )
    .unwrap();
    // A longer run with other channels fills the buffers first.
    let used = e
        .run(&mut TwoChannels, &Signal::Constant(0.1), 0.5)
        .unwrap();
    let mut c = Recorder {
        seen: vec![],
        torque,
    };
    let fresh = e.run(&mut c, &Signal::Constant(0.25), 0.2).unwrap();
    let mut c = Recorder {
        seen: vec![],
        torque,
    };
    let reused = e
        .run_reusing(&mut c, &Signal::Constant(0.25), 0.2, used)
        .unwrap();
    assert_eq!(reused, fresh);
}
