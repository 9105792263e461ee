//! Friction off: the engine's sampled closed loop equals the exact ZOH discretization computed with
//! nalgebra's matrix exponential (independent of the crate's integrator).

use crate::common::*;
use nalgebra::Vector3;
use stiction_sim::{Engine, EngineConfig, FrictionModel, Plant, Signal};

/// `(Phi, Gamma_u, Gamma_load)` of `x = [m1, w, a]` over a hold of length `h` with constant `u`
/// and constant load `m2`, from the augmented matrix exponential.
fn zoh(p: &Plant, h: f64) -> (nalgebra::Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    // d/dt [x; u; m2] = [[A, Bu, Bl]; 0] [x; u; m2]
    let mut m = nalgebra::Matrix5::<f64>::zeros();
    m[(0, 0)] = -1.0 / p.tei;
    m[(0, 3)] = 1.0 / p.tei;
    m[(1, 0)] = 1.0 / p.tm;
    m[(1, 4)] = -1.0 / p.tm;
    m[(2, 1)] = 1.0 / p.tb;
    let e = (m * h).exp();
    let phi = e.fixed_view::<3, 3>(0, 0).into_owned();
    let gu = e.fixed_view::<3, 1>(0, 3).into_owned();
    let gl = e.fixed_view::<3, 1>(0, 4).into_owned();
    (phi, gu, gl)
}

/// Exact sampled closed loop: plant by the ZOH matrices, the controller's difference equations by hand.
/// The load is a step of `load` at `t_load` (may fall inside an interval: the interval is split).
fn exact(p: &Plant, t: f64, n: usize, a_ref: f64, load: f64, t_load: f64) -> Vec<[f64; 3]> {
    let g = table_one_position(p.tm, p.tb, p.tei, t);
    let (phi, gu, gl) = zoh(p, t);
    let mut x = Vector3::zeros();
    let mut integral = 0.0;
    let mut am_prev = 0.0;
    let mut out = Vec::new();
    for k in 0..=n {
        let tk = k as f64 * t;
        out.push([x[0], x[1], x[2]]);
        let am = x[2];
        let wm = if k == 0 {
            0.0
        } else {
            p.tb / t * (am - am_prev)
        };
        am_prev = am;
        let wr = g.ka * (a_ref - am);
        integral += g.t_over_ti * (wr - wm);
        let u = integral - g.kw * wm;
        let m2 = |s: f64| if s >= t_load { load } else { 0.0 };
        let tk1 = (k + 1) as f64 * t;
        if t_load > tk && t_load < tk1 {
            let (p1, u1, l1) = zoh(p, t_load - tk);
            let (p2, u2, l2) = zoh(p, tk1 - t_load);
            x = p1 * x + u1 * u + l1 * m2(tk);
            x = p2 * x + u2 * u + l2 * load;
        } else {
            x = phi * x + gu * u + gl * m2(tk);
        }
    }
    out
}

fn check(load: f64, t_load: f64) {
    let plant = Plant {
        load: Signal::Step {
            amplitude: load,
            start: t_load,
        },
        ..Plant::default()
    };
    let cfg = EngineConfig::default();
    let t = cfg.sample_time;
    let g = table_one_position(plant.tm, plant.tb, plant.tei, t);
    let engine = Engine::new(plant.clone(), FrictionModel::None, cfg).unwrap();
    let mut c = PPi::new(g);
    let n = 300;
    let trace = engine
        .run(&mut c, &Signal::Constant(0.1), n as f64 * t)
        .unwrap();
    assert_eq!(trace.len(), n + 1);
    let truth = exact(&plant, t, n, 0.1, load, t_load);
    for (j, col) in [&trace.torque, &trace.speed, &trace.position]
        .iter()
        .enumerate()
    {
        let tr: Vec<f64> = truth.iter().map(|x| x[j]).collect();
        let scale = max_abs(&tr);
        let err = max_diff(col, &tr);
        eprintln!("zoh state {j}: max error {err:e}, scale {scale:e}");
        // 1e-9 relative: friction off and a piecewise-constant load take the closed-form slip path
        // (exact up to rounding, independent of the default rtol 1e-8); measured <= 1.1e-14
        // relative (state 0, the torque: 9.7e-13 of 94).
        assert!(
            err <= 1e-9 * scale,
            "state {j}: max error {err:e} vs scale {scale:e}"
        );
    }
}

#[test]
fn frictionless_closed_loop_equals_exact_zoh_discretization() {
    check(0.0, 1.0);
}

#[test]
fn load_step_inside_an_interval_acts_at_its_own_time() {
    // The step at 0.1004 s lies inside [0.100, 0.101): the exact solution splits that interval.
    check(0.05, 0.1004);
    // A sampled-load model (step applied at 0.101) would differ by far more than 1e-9:
    // verified by the previous call passing with the split and the following sanity check.
    let p = Plant::default();
    let a = exact(&p, 1e-3, 300, 0.1, 0.05, 0.1004);
    let b = exact(&p, 1e-3, 300, 0.1, 0.05, 0.101);
    let d = max_diff(
        &a.iter().map(|x| x[2]).collect::<Vec<_>>(),
        &b.iter().map(|x| x[2]).collect::<Vec<_>>(),
    );
    // 1e-7 is 100x the allowed error (1e-9 of the 0.1 position scale)
    assert!(
        d > 1e-7,
        "test would not detect a misplaced load step: {d:e}"
    );
}
