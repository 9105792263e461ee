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

/// `runge_kutta`: a zero-amplitude cogging disables the closed-form slip, so the DOP853 path and its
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
    // event tolerance 1e-12 s. With DOP853 the integrated speed also carries the local error, far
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
            // 1e-10 relative: the closed-form path is exact up to rounding, DOP853 runs at the
            // default rtol 1e-8 per step on a smooth, decaying solution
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

/// Backward slide of the default Karnopp drive (mS 0.1, mC 0.07, kv 0.01) from `w0 < 0` with the motor
/// torque held at `m1 = u` (initial `m1 = u`, so the current-loop lag stays constant) and no load.
/// On the backward branch `mf = -mC + kv w`, so `TM w' = m1 + mC - kv w`:
/// `w(t) = wi + (w0 - wi) exp(-kv t/TM)` with `wi = (m1 + mC)/kv`, zero at
/// `t0 = (TM/kv) ln(1 - w0/wi)`, `TB a(t) = wi t + (w0 - wi)(TM/kv)(1 - exp(-kv t/TM))`.
/// At `t0` the net torque is `m1`: stuck for good if `|m1| <= mS`, else slip forward on
/// `TM w' = m1 - mC - kv w`, `w = ((m1 - mC)/kv)(1 - exp(-kv (t - t0)/TM))`.
/// `runge_kutta`: zero-amplitude cogging forces the DOP853 path (else the closed-form slip).
fn reach_zero_speed(m1: f64, runge_kutta: bool) {
    let w0 = -0.05;
    let plant = Plant {
        cogging: runge_kutta.then_some(stiction_sim::Cogging {
            amplitude: 0.0,
            periods_per_unit: 1.0,
            phase: 0.0,
        }),
        ..Plant::default()
    };
    let friction = Karnopp::default();
    let (ms, mc, kv, tm) = (0.1, 0.07, 0.01, plant.tm);
    assert_eq!(
        (friction.breakaway, friction.coulomb, friction.viscous),
        (ms, mc, kv)
    );
    let wi = (m1 + mc) / kv;
    let t0 = tm / kv * (-w0 / wi).ln_1p();
    let w_slide = |t: f64| wi + (w0 - wi) * (-kv * t / tm).exp();
    let a_at_t0 = (wi * t0 + (w0 - wi) * tm / kv * (-(-kv * t0 / tm).exp_m1())) / plant.tb;
    let wf = (m1 - mc) / kv;
    let w_after = |t: f64| wf * -(-kv * (t - t0) / tm).exp_m1();
    let sticks = m1.abs() <= ms;
    let init = InitialState {
        torque: m1,
        speed: w0,
        ..InitialState::default()
    };

    // low level: the event where w reaches 0 and the mode entered there
    let mut h = Hybrid::new(&plant, &friction, IntegratorConfig::default()).unwrap();
    let mut s = h.initial_state(&init, 0.0);
    assert_eq!(s.mode, FrictionMode::Backward);
    let mut k = 0;
    while h.last_event().is_none() {
        h.advance(&mut s, m1, k as f64 * T, (k + 1) as f64 * T)
            .unwrap();
        k += 1;
    }
    let (te, mode) = h.last_event().unwrap();
    // event tolerance 1e-12 s (measured 5e-13 s on both paths: the bracket's upper end); the
    // integrated speed's own error (DOP853, rtol 1e-8 on a slow exponential) is far below it
    assert!(
        (te - t0).abs() <= 1e-12,
        "w = 0 at {te} vs analytic {t0} (diff {:e})",
        te - t0
    );
    assert_eq!(
        mode,
        if sticks {
            FrictionMode::Stuck
        } else {
            FrictionMode::Forward
        }
    );

    // engine: the exact speed before t0; after it exactly 0 and stuck with a constant position, or
    // forward slip along the exact solution
    let cfg = EngineConfig {
        initial: init,
        ..EngineConfig::default()
    };
    let engine = Engine::new(plant.clone(), friction, cfg).unwrap();
    let tr = engine
        .run(&mut OpenLoop(|_| m1), &Signal::Constant(0.0), 3.0 * t0)
        .unwrap();
    for k in 0..tr.len() {
        let t = tr.t[k];
        assert_eq!(tr.torque[k], m1, "the lag must stay at m1 = u");
        if t < t0 {
            // 1e-10 relative to |w0|: rtol 1e-8 per step on a slow, smooth solution (measured
            // <= 7e-14 on both paths)
            assert!(
                (tr.speed[k] - w_slide(t)).abs() <= 1e-10 * w0.abs(),
                "t={t}"
            );
            assert_eq!(tr.mode[k], FrictionMode::Backward);
        } else if sticks {
            assert_eq!(tr.speed[k], 0.0, "t={t}");
            assert_eq!(tr.mode[k], FrictionMode::Stuck);
            assert_eq!(tr.friction[k], m1, "friction balances the net torque");
            assert_eq!(tr.position[k], tr.position[tr.len() - 1], "crept at t={t}");
        } else {
            assert_eq!(tr.mode[k], FrictionMode::Forward, "t={t}");
            assert!(tr.speed[k] > 0.0, "t={t}");
            // measured <= 5e-12 relative: the located event lies up to 5e-13 s after t0 (the
            // upper end of its 1e-12 s bracket), shifting the forward solution by that much
            assert!(
                (tr.speed[k] - w_after(t)).abs() <= 1e-10 * w0.abs(),
                "t={t}: {} vs {}",
                tr.speed[k],
                w_after(t)
            );
        }
    }
    if sticks {
        let a = tr.position[tr.len() - 1];
        // 1e-10 relative: the stopping distance integrates the speed error above
        assert!(
            (a - a_at_t0).abs() <= 1e-10 * a_at_t0.abs(),
            "{a} vs {a_at_t0}"
        );
    }
}

#[test]
fn slide_into_zero_speed_sticks_when_the_held_torque_is_below_breakaway() {
    // mC < 0.085 < mS: w reaches 0 at the analytic time and the shaft stays stuck for good
    reach_zero_speed(0.085, false);
    reach_zero_speed(0.085, true);
}

#[test]
fn slide_into_zero_speed_reverses_when_the_held_torque_exceeds_breakaway() {
    // 0.12 > mS: no stick at w = 0, the shaft continues forward
    reach_zero_speed(0.12, false);
    reach_zero_speed(0.12, true);
}

/// Stuck at `a0` where the cogging torque `m_cog(a0) = A sin(2 pi p a0 + phi)` is not zero: under a
/// constant reference `u` from `m1(0) = 0`, `m1 = u (1 - exp(-t/Tei))` and the net torque is
/// `m1 - m_cog(a0)`; breakaway where `|m1 - m_cog(a0)| = mS`, i.e. at
/// `t = -Tei ln(1 - (m_cog(a0) + sign(u) mS)/u)`: different times for the two signs of `u`.
#[test]
fn breakaway_against_cogging_at_the_stuck_position() {
    let (amp, p, phi, a0) = (0.03, 4.0, 0.3, 0.1);
    let cog = |a: f64| amp * (std::f64::consts::TAU * p * a + phi).sin();
    let cog0 = cog(a0);
    assert!(
        cog0.abs() > 0.009,
        "cogging at a0 too small to be a test: {cog0}"
    );
    let plant = Plant {
        cogging: Some(stiction_sim::Cogging {
            amplitude: amp,
            periods_per_unit: p,
            phase: phi,
        }),
        ..Plant::default()
    };
    let friction = Karnopp::default();
    let ms = friction.breakaway;
    let init = InitialState {
        position: a0,
        ..InitialState::default()
    };
    for u in [0.2f64, -0.2] {
        let t_break = -plant.tei * (-(cog0 + u.signum() * ms) / u).ln_1p();
        assert!(t_break > 0.0 && t_break < T);
        let mut h = Hybrid::new(&plant, &friction, IntegratorConfig::default()).unwrap();
        let mut s = h.initial_state(&init, 0.0);
        assert_eq!(s.mode, FrictionMode::Stuck);
        h.advance(&mut s, u, 0.0, T).unwrap();
        let (te, mode) = h.last_event().expect("no breakaway in the first interval");
        // event tolerance 1e-12 s (closed-form stick solution, constant load + cogging)
        assert!(
            (te - t_break).abs() <= 1e-12,
            "u={u}: breakaway at {te} vs analytic {t_break} (diff {:e})",
            te - t_break
        );
        assert_eq!(
            mode,
            if u > 0.0 {
                FrictionMode::Forward
            } else {
                FrictionMode::Backward
            }
        );
        // the recorded cogging is the hand formula at the true position; before breakaway the
        // friction balances m1 - m_cog(a0)
        let cfg = EngineConfig {
            initial: init,
            ..EngineConfig::default()
        };
        let engine = Engine::new(plant.clone(), friction, cfg).unwrap();
        let tr = engine
            .run(&mut OpenLoop(move |_| u), &Signal::Constant(0.0), 0.05)
            .unwrap();
        assert_eq!(tr.mode[0], FrictionMode::Stuck);
        assert_eq!(tr.position[0], a0);
        assert_eq!(tr.friction[0], -cog0);
        let mut moved = false;
        for k in 0..tr.len() {
            // 1e-15 absolute: the same expression, evaluated in a different rounding order at most
            assert!(
                (tr.cogging[k] - cog(tr.position[k])).abs() <= 1e-15,
                "k={k}: {} vs {}",
                tr.cogging[k],
                cog(tr.position[k])
            );
            moved |= (tr.position[k] - a0).abs() > 1e-3;
        }
        assert!(moved, "the shaft must slide far enough to vary the cogging");
    }
}

/// A shallow dip of the speed through zero and back that lies inside one DOP853 step. Forward slip
/// of the Karnopp drive with the motor torque held at `m1 = u = mC` and a 1 Hz sine load
/// `m2 = A sin(wf t)`: `TM w' = -kv w - A sin(wf t)`, linear, so
/// `w(t) = Wp(t) + (w0 - Wp(0)) exp(-kv t/TM)` with the periodic `Wp = P sin + Q cos`,
/// `P = -A kv/D`, `Q = A TM wf/D`, `D = kv^2 + (TM wf)^2`. With `w0 = 0.16319` the speed dips to
/// about -3.5e-6 around t = 0.5 s for about 3 ms, while the smooth solution lets DOP853 take steps of
/// tens of ms: both step ends can be positive. At `w = 0` the net torque `mC - m2` is about 0.07
/// `<= mS`, so the shaft must stick there (until `m2 < -0.03` at about 0.60 s).
#[test]
fn a_zero_crossing_and_back_inside_one_step_is_not_missed() {
    let (amp, f, u) = (0.05, 1.0, 0.07);
    let plant = Plant {
        load: Signal::Sine {
            amplitude: amp,
            frequency_hz: f,
            phase: 0.0,
            offset: 0.0,
        },
        ..Plant::default()
    };
    let friction = Karnopp::default();
    let (tm, kv) = (plant.tm, friction.viscous);
    assert_eq!(u, friction.coulomb);
    let wf = std::f64::consts::TAU * f;
    let d = kv * kv + tm * tm * wf * wf;
    let (p, q) = (-amp * kv / d, amp * tm * wf / d);
    let wp = |t: f64| p * (wf * t).sin() + q * (wf * t).cos();
    let w0 = 0.16319;
    let w = |t: f64| wp(t) + (w0 - wp(0.0)) * (-kv * t / tm).exp();
    // first zero of the exact speed: grid scan, then bisection (the dip is about 3 ms wide)
    let mut t_zero = None;
    let mut dip: f64 = 0.0;
    let dt = 1e-5;
    for i in 1..55_000 {
        let t = i as f64 * dt;
        dip = dip.min(w(t));
        if t_zero.is_none() && w(t) <= 0.0 {
            let (mut lo, mut hi) = (t - dt, t);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if w(mid) > 0.0 { lo = mid } else { hi = mid }
            }
            t_zero = Some(hi);
        }
    }
    let t_zero = t_zero.expect("the exact speed must reach 0");
    assert!(dip < -3e-6 && dip > -4e-6, "dip {dip:e}");
    assert!((t_zero - 0.4987).abs() < 1e-3, "{t_zero}");

    let init = InitialState {
        torque: u,
        speed: w0,
        ..InitialState::default()
    };
    // adaptive (default) and fixed steps of 11 ms (the dip, about 3 ms wide around 0.5 s, lies
    // strictly inside the step [0.495, 0.506] of that grid: both its ends have w > 0)
    for cfg in [
        IntegratorConfig::default(),
        IntegratorConfig {
            fixed_step: Some(0.011),
            ..IntegratorConfig::default()
        },
    ] {
        let mut h = Hybrid::new(&plant, &friction, cfg).unwrap();
        let mut s = h.initial_state(&init, 0.0);
        assert_eq!(s.mode, FrictionMode::Forward);
        // one call over [0, 0.55 s]: no sample stops, the step size is the integrator's own
        h.advance(&mut s, u, 0.0, 0.55).unwrap();
        let (te, mode) = h.last_event().expect("the dip through w = 0 was missed");
        assert_eq!(mode, FrictionMode::Stuck);
        assert_eq!((s.mode, s.w), (FrictionMode::Stuck, 0.0));
        // The event time carries the integrated speed's error divided by the slope
        // |w'| = sqrt(2 w'' depth) ~ 4.6e-3 /s where the dip crosses zero: 3e-8 s allows a speed
        // error of 1.4e-10, far below the dip depth 3.5e-6 and its width 3 ms, and a tenth of the
        // local error the tolerance admits per step (rtol |w| ~ 1.6e-9). Measured 9.5e-9 s
        // adaptive (9 accepted steps over 0.55 s, ~60 ms each, 20x the dip) and 7.5e-15 s with
        // 11 ms fixed steps.
        assert!(
            (te - t_zero).abs() <= 3e-8,
            "{cfg:?}: stuck at {te} vs analytic zero {t_zero} (diff {:e})",
            te - t_zero
        );
        eprintln!(
            "dip {dip:e}, zero at {t_zero}, event at {te} (diff {:e}), {} steps",
            te - t_zero,
            h.steps
        );
    }
}
