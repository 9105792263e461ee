//! Friction never injects energy (proptest over random torque inputs and friction parameters).
//!
//! On a fine grid (10 us) inside each 1 ms ZOH interval we check, for the integrated solution:
//! * the friction power `mf * w >= 0` at every grid point (exact: friction opposes motion, and
//!   `w = 0` exactly while stuck);
//! * the energy balance `TM/2 (w^2 - w0^2) = W_drive - D_friction` with `W_drive = int (m1 - m2) w`
//!   and `D = int mf w` by the trapezoidal rule, so that `dKE <= W_drive` (no energy created).
//!   Tolerance `1e-8` absolute against energies of `1e-6 .. 1e-4`: the trapezoid error on the 10 us
//!   grid (power varies on the `Tei = 0.5 ms` scale); measured residuals were `<= 4e-10`.

use proptest::prelude::*;
use stiction_sim::{
    CoulombViscous, FrictionMode, FrictionModel, Hybrid, InitialState, IntegratorConfig, Karnopp,
    Plant, Signal, Stribeck,
};

fn model(kind: u8, ms: f64, ratio: f64, kv: f64, ws: f64, d: f64) -> FrictionModel {
    let mc = ms * ratio;
    match kind {
        0 => CoulombViscous {
            coulomb: mc,
            viscous: kv,
        }
        .into(),
        1 => Karnopp {
            breakaway: ms,
            coulomb: mc,
            viscous: kv,
        }
        .into(),
        _ => Stribeck {
            breakaway: ms,
            coulomb: mc,
            viscous: kv,
            stribeck_speed: ws,
            exponent: d,
        }
        .into(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]
    #[test]
    fn friction_never_injects_energy(
        kind in 0u8..3,
        ms in 0.02f64..0.2,
        ratio in 0.0f64..1.0,
        kv in 0.0f64..0.05,
        ws in 1e-4f64..1e-2,
        d in 1.0f64..3.0,
        load in -0.05f64..0.05,
        w0 in -0.05f64..0.05,
        torques in prop::collection::vec(-0.4f64..0.4, 40),
    ) {
        let plant = Plant { load: Signal::Constant(load), ..Plant::default() };
        let friction = model(kind, ms, ratio, kv, ws, d);
        let mut h = Hybrid::new(&plant, &friction, IntegratorConfig::default()).unwrap();
        let mut s = h.initial_state(&InitialState { speed: w0, ..InitialState::default() }, 0.0);
        let dt = 1e-5;
        let sub = 100;
        let mut work = 0.0;
        let mut diss = 0.0;
        let mut t = 0.0;
        let mut p_drive = (s.m1 - load) * s.w;
        let mut p_fric = h.friction_torque(0.0, &s) * s.w;
        let mut switches = 0;
        let mut last_mode = s.mode;
        for (k, &u) in torques.iter().enumerate() {
            for j in 0..sub {
                let t0 = k as f64 * 1e-3 + j as f64 * dt;
                let t1 = t0 + dt;
                h.advance(&mut s, u, t0, t1).unwrap();
                t = t1;
                let mf = h.friction_torque(t, &s);
                prop_assert!(mf * s.w >= 0.0, "friction power {} < 0 at t={}", mf * s.w, t);
                if s.mode == FrictionMode::Stuck {
                    prop_assert_eq!(s.w, 0.0);
                }
                if s.mode != last_mode { switches += 1; last_mode = s.mode; }
                let pd = (s.m1 - load) * s.w;
                let pf = mf * s.w;
                work += 0.5 * dt * (pd + p_drive);
                diss += 0.5 * dt * (pf + p_fric);
                p_drive = pd;
                p_fric = pf;
            }
        }
        let dke = 0.5 * plant.tm * (s.w * s.w - w0 * w0);
        prop_assert!(diss >= 0.0);
        prop_assert!(dke <= work + 1e-8, "energy created: dKE {dke} > work {work} (t={t})");
        prop_assert!((dke - (work - diss)).abs() <= 1e-8,
            "energy balance residual {} (dKE {dke}, work {work}, dissipation {diss}, {switches} switches)",
            dke - (work - diss));
    }
}
