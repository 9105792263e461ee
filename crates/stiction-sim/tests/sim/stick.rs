//! Exact stick: no creep below mS, breakaway where |m1 - m2| crosses mS, Coulomb coast-down time.

use crate::common::*;
use stiction_sim::{
    CoulombViscous, Engine, EngineConfig, FrictionMode, Hybrid, InitialState, IntegratorConfig,
    Karnopp, Plant, Signal, Stribeck,
};

const T: f64 = 1e-3;

#[test]
fn torque_ramp_below_breakaway_never_moves_the_shaft() {
    for friction in [
        stiction_sim::FrictionModel::Karnopp(Karnopp::default()),
        stiction_sim::FrictionModel::Stribeck(Stribeck::default()),
    ] {
        let plant = Plant {
            load: Signal::Constant(0.02),
            ..Plant::default()
        };
        let engine = Engine::new(plant, friction, EngineConfig::default()).unwrap();
        // m1R ramps to 0.115 at 0.5 s; |m1 - m2| stays below mS = 0.1 (m2 = 0.02), both signs tested
        // through the load sign of the net torque at the start (net = -0.02 < 0, then positive).
        let mut c = OpenLoop(|m: &stiction_sim::Measurement| 0.23 * m.t);
        let tr = engine.run(&mut c, &Signal::Constant(0.0), 0.5).unwrap();
        for k in 0..tr.len() {
            assert_eq!(tr.position[k], 0.0, "moved at sample {k}");
            assert_eq!(tr.speed[k], 0.0);
            assert_eq!(tr.mode[k], FrictionMode::Stuck);
            // friction balances the net torque exactly
            assert_eq!(tr.friction[k], tr.torque[k] - tr.load[k]);
        }
        assert!(
            tr.torque.last().unwrap() - 0.02 > 0.09,
            "ramp too short to be a test"
        );
    }
}

/// m1 at the start of every interval under the ZOH ramp `u_k = r k T`, by its exact exponential,
/// and the first crossing of `|m1 - m2(t)| = mS` found by bisection on that expression.
fn analytic_breakaway(tei: f64, r: f64, load: &dyn Fn(f64) -> f64, ms: f64) -> f64 {
    let mut m1 = 0.0;
    for k in 0.. {
        let u = r * k as f64 * T;
        let t0 = k as f64 * T;
        let m1_at = |s: f64| u + (m1 - u) * (-(s - t0) / tei).exp();
        let f = |s: f64| (m1_at(s) - load(s)).abs() - ms;
        if f(t0 + T) > 0.0 {
            let (mut lo, mut hi) = (t0, t0 + T);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(mid) > 0.0 { hi = mid } else { lo = mid }
            }
            return 0.5 * (lo + hi);
        }
        m1 = m1_at(t0 + T);
    }
    unreachable!()
}

fn breakaway_case(load: Signal, load_fn: &dyn Fn(f64) -> f64) {
    let plant = Plant {
        load,
        ..Plant::default()
    };
    let friction = Karnopp::default();
    let cfg = IntegratorConfig::default();
    let mut h = Hybrid::new(&plant, &friction, cfg).unwrap();
    let mut s = h.initial_state(&InitialState::default(), 0.0);
    assert_eq!(s.mode, FrictionMode::Stuck);
    let r = 0.3; // per s
    let truth = analytic_breakaway(plant.tei, r, load_fn, friction.breakaway);
    let mut found = None;
    for k in 0..2000 {
        let t0 = k as f64 * T;
        h.advance(&mut s, r * t0, t0, t0 + T).unwrap();
        if let Some((te, mode)) = h.last_event() {
            assert_eq!(mode, FrictionMode::Forward);
            found = Some(te);
            break;
        }
        assert_eq!(s.a, 0.0);
        assert_eq!(s.w, 0.0);
    }
    let te = found.expect("no breakaway");
    // event tolerance 1e-12 s plus rounding of t (~1e-16 s)
    assert!(
        (te - truth).abs() <= 1e-12 + 1e-15,
        "breakaway at {te} vs analytic {truth} (diff {:e})",
        te - truth
    );
}

#[test]
fn breakaway_happens_where_net_torque_crosses_ms_constant_load() {
    // closed-form breakaway inside the integrator; the test bisects its own expression
    breakaway_case(Signal::Constant(0.013), &|_| 0.013);
}

#[test]
fn breakaway_happens_where_net_torque_crosses_ms_ramp_load() {
    // affine load: the integrator bisects between analytic extremum candidates
    breakaway_case(
        Signal::Ramp {
            slope: -0.05,
            start: 0.0,
        },
        &|t| -0.05 * t,
    );
}

#[test]
fn breakaway_under_sine_load() {
    breakaway_case(
        Signal::Sine {
            amplitude: 0.02,
            frequency_hz: 7.0,
            phase: 0.3,
            offset: 0.0,
        },
        &|t| 0.02 * (std::f64::consts::TAU * 7.0 * t + 0.3).sin(),
    );
}

/// `runge_kutta`: a zero-amplitude cogging disables the closed-form slip, so the DOPRI5 path and its
/// Newton event location on re-integrated steps are tested against the same analytic stop time.
fn coast(mc: f64, kv: f64, w0: f64, runge_kutta: bool) {
    let plant = Plant {
        cogging: runge_kutta.then_some(stiction_sim::Cogging {
            amplitude: 0.0,
            periods_per_unit: 1.0,
            phase: 0.0,
        }),
        ..Plant::default()
    };
    let friction = CoulombViscous {
        coulomb: mc,
        viscous: kv,
    };
    let (sg, wa) = (w0.signum(), w0.abs());
    let t_stop = if kv == 0.0 {
        plant.tm * wa / mc
    } else {
        plant.tm / kv * (1.0 + kv * wa / mc).ln()
    };
    // exact speed while sliding: TM w' = -sign(w) mC - kv w
    let w_exact = |t: f64| {
        sg * if kv == 0.0 {
            wa - mc * t / plant.tm
        } else {
            (wa + mc / kv) * (-kv * t / plant.tm).exp() - mc / kv
        }
    };
    let init = InitialState {
        speed: w0,
        ..InitialState::default()
    };
    // low-level: event time
    let mut h = Hybrid::new(&plant, &friction, IntegratorConfig::default()).unwrap();
    let mut s = h.initial_state(&init, 0.0);
    assert_eq!(
        s.mode,
        if sg > 0.0 {
            FrictionMode::Forward
        } else {
            FrictionMode::Backward
        }
    );
    let mut k = 0;
    while h.last_event().is_none() {
        h.advance(&mut s, 0.0, k as f64 * T, (k + 1) as f64 * T)
            .unwrap();
        k += 1;
    }
    let (te, mode) = h.last_event().unwrap();
    assert_eq!(mode, FrictionMode::Stuck);
    // event tolerance 1e-12 s. With DOPRI5 the integrated speed also carries the local error, far
    // below that here (w is linear in t for kv = 0, integrated exactly up to rounding; for kv > 0 the
    // slow exp(-kv t/TM) at rtol 1e-8): measured <= 5e-13 s on both paths.
    assert!(
        (te - t_stop).abs() <= 1e-12,
        "stop at {te} vs {t_stop} (diff {:e})",
        te - t_stop
    );
    // engine: speed follows the exact solution, then exactly 0 and stuck for good
    let cfg = EngineConfig {
        initial: init,
        ..EngineConfig::default()
    };
    let engine = Engine::new(plant.clone(), friction, cfg).unwrap();
    let tr = engine
        .run(&mut OpenLoop(|_| 0.0), &Signal::Constant(0.0), 3.0 * t_stop)
        .unwrap();
    let mut a_stop = None;
    for k in 0..tr.len() {
        let t = tr.t[k];
        if t < t_stop {
            // 1e-10 relative: default rtol 1e-9 per step on a smooth, decaying solution
            assert!((tr.speed[k] - w_exact(t)).abs() <= 1e-10 * wa, "t={t}");
            assert_ne!(tr.mode[k], FrictionMode::Stuck);
        } else {
            assert_eq!(tr.speed[k], 0.0);
            assert_eq!(tr.mode[k], FrictionMode::Stuck);
            let a = *a_stop.get_or_insert(tr.position[k]);
            assert_eq!(tr.position[k], a, "crept after stopping");
        }
    }
    // stopping distance: TB a = integral of w
    let dist =
        sg * if kv == 0.0 {
            0.5 * wa * t_stop
        } else {
            let c = wa + mc / kv;
            c * plant.tm / kv * (1.0 - (-kv * t_stop / plant.tm).exp()) - mc / kv * t_stop
        } / plant.tb;
    let a = a_stop.unwrap();
    assert!((a - dist).abs() <= 1e-10 * dist.abs(), "{a} vs {dist}");
}

#[test]
fn coulomb_coast_down_stops_at_tm_w0_over_mc() {
    for rk in [false, true] {
        coast(0.07, 0.0, 0.05, rk);
        coast(0.07, 0.0, -0.2, rk);
    }
}

#[test]
fn coulomb_viscous_coast_down_stops_at_analytic_time() {
    coast(0.07, 0.01, 0.3, false);
    coast(0.07, 0.01, 0.3, true);
}
