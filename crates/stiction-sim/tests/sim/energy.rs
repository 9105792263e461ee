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

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]
    /// Two independent integrators of the same hybrid system: the closed-form slip (affine friction,
    /// no cogging) and DOP853 at rtol 1e-12 (forced by a zero-amplitude cogging), under random ZOH
    /// torques, Coulomb/Karnopp parameters, loads and initial speeds. Tolerance 1e-9 of the speed and
    /// position scales: the DOP853 local error at rtol 1e-12 accumulated over 40 intervals; plus, for
    /// the position, event times that agree to 1e-12 s, each worth up to 1e-12 s times the largest
    /// speed (TB = 1), over at most 10 events (a drive that barely moves has a position scale so small
    /// that this absolute part dominates).
    #[test]
    fn closed_form_and_runge_kutta_agree(
        ms in 0.02f64..0.2,
        ratio in 0.0f64..1.0,
        kv in 0.0f64..0.05,
        load in -0.05f64..0.05,
        w0 in -0.05f64..0.05,
        torques in prop::collection::vec(-0.4f64..0.4, 40),
    ) {
        let friction = Karnopp { breakaway: ms, coulomb: ms * ratio, viscous: kv };
        let p1 = Plant { load: Signal::Constant(load), ..Plant::default() };
        let p2 = Plant {
            cogging: Some(stiction_sim::Cogging { amplitude: 0.0, periods_per_unit: 1.0, phase: 0.0 }),
            ..p1.clone()
        };
        let tight = IntegratorConfig { rtol: 1e-12, atol: 1e-15, ..IntegratorConfig::default() };
        let mut h1 = Hybrid::new(&p1, &friction, IntegratorConfig::default()).unwrap();
        let mut h2 = Hybrid::new(&p2, &friction, tight).unwrap();
        let init = InitialState { speed: w0, ..InitialState::default() };
        let mut s1 = h1.initial_state(&init, 0.0);
        let mut s2 = h2.initial_state(&init, 0.0);
        let (mut da, mut dw, mut amax, mut wmax) = (0.0f64, 0.0f64, 1e-12f64, 1e-12f64);
        for (k, &u) in torques.iter().enumerate() {
            let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
            h1.advance(&mut s1, u, t0, t1).unwrap();
            h2.advance(&mut s2, u, t0, t1).unwrap();
            da = da.max((s1.a - s2.a).abs());
            dw = dw.max((s1.w - s2.w).abs());
            amax = amax.max(s1.a.abs());
            wmax = wmax.max(s1.w.abs());
            prop_assert!((s1.m1 - s2.m1).abs() <= 1e-12 * (1.0 + s1.m1.abs()));
        }
        prop_assert!(
            da <= 1e-9 * amax + 1e-11 * wmax,
            "position differs by {da:e} (scale {amax:e}, speed scale {wmax:e})"
        );
        prop_assert!(dw <= 1e-9 * wmax, "speed differs by {dw:e} (scale {wmax:e})");
    }
}
