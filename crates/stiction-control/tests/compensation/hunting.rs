//! Measures against hunting: the integrator freeze and dead band through `CompensatedCascade`,
//! the knock's pulse distance against its closed form and an independent integration, the pulse
//! solver, the knock's state machine (alone and in the cascade), validation.

use super::{assert_close, assert_same};
use crate::Rng;
use crate::common::*;
use stiction_control::*;

/// Structure A in position mode with the `Ip` form or another.
fn structure_a(form: SpeedControllerForm, limit: Option<f64>, aw: AntiWindup<f64>) -> Cascade<f64> {
    let a = with_form(
        cascade::<f64>(DRIVE, true, 0.0, DRIVE.t + DRIVE.tei, None, None, limit),
        form,
    );
    Cascade::try_new(CascadeParams {
        speed_controller: SpeedController {
            anti_windup: aw,
            ..a.speed_controller
        },
        ..a.params()
    })
    .unwrap()
}

fn freeze(band: f64, dead_band: bool) -> Option<HuntingMeasure<f64>> {
    Some(HuntingMeasure::Freeze(
        IntegratorFreeze::try_new(IntegratorFreezeParams { band, dead_band }).unwrap(),
    ))
}

fn input(reference: f64, position: f64) -> CascadeInput<f64> {
    CascadeInput {
        reference,
        position,
        ..Default::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Integrator freeze and dead band.

/// Inside the band (`|aR - am| <= ab`, the edge included) the speed controller's integral state
/// does not change and the output uses `I[k-1]`; outside, the step (output breakdown and every
/// state) is bit for bit that of the cascade without the measure from the same state. Both forms
/// with an integral, unlimited and with a limit that cuts under each anti-windup (the held
/// integral must not be corrected by back-calculation either).
#[test]
fn freeze_holds_the_integral_inside_the_band() {
    let band = 2.0f64.powi(-10);
    let aws = [
        AntiWindup::None,
        AntiWindup::Clamp,
        AntiWindup::BackCalculation { gain: 0.5 },
    ];
    for form in [SpeedControllerForm::Ip, SpeedControllerForm::Pi] {
        for (limit, aw) in [(None, AntiWindup::Clamp)]
            .into_iter()
            .chain(aws.map(|aw| (Some(0.3), aw)))
        {
            let cas = structure_a(form, limit, aw);
            let comp = CompensatedCascade::try_new(CompensatedCascadeParams {
                hunting: freeze(band, false),
                ..CompensatedCascadeParams::new(cas)
            })
            .unwrap();
            let mut s = CompensatedCascadeState::default();
            let mut rng = Rng(17);
            let (mut held, mut free, mut saturated) = (0, 0, 0);
            let reference = 0.5;
            for k in 0..2000 {
                // Errors within +-3 bands, the edges and zero exactly (dyadic: aR - am exact).
                let e = match k % 13 {
                    0 => band,
                    1 => -band,
                    2 => 0.0,
                    _ => 3.0 * band * rng.next(),
                };
                let inp = input(reference, reference - e);
                let before = s.cascade;
                let o = comp.update(&mut s, inp);
                let mut plain = before;
                let p = cas.update(&mut plain, inp);
                let at = format!("{form:?} {limit:?} {aw:?} k {k}");
                saturated += o.cascade.speed_controller.saturated as usize;
                if (inp.reference - inp.position).abs() <= band {
                    held += 1;
                    assert!(o.integral_held, "{at}");
                    let i0 = before.speed_controller.integral;
                    assert_eq!(
                        s.cascade.speed_controller.integral.to_bits(),
                        i0.to_bits(),
                        "{at}"
                    );
                    let sc = o.cascade.speed_controller;
                    assert_eq!(sc.integral.to_bits(), i0.to_bits(), "{at}");
                    // Everything but the integral is the plain step's.
                    assert_same(
                        &(o.cascade.speed_meas, o.cascade.speed_ref, sc.proportional),
                        &(p.speed_meas, p.speed_ref, p.speed_controller.proportional),
                        &at,
                    );
                    assert_eq!(
                        sc.unlimited,
                        i0 + (sc.proportional + sc.acceleration + sc.disturbance)
                    );
                    assert_same(&s.cascade.differentiator, &plain.differentiator, &at);
                } else {
                    free += 1;
                    assert!(!o.integral_held, "{at}");
                    assert_same(&o.cascade, &p, &at);
                    assert_same(&s.cascade, &plain, &at);
                }
            }
            assert!(held > 500 && free > 500, "{held} {free}");
            if limit.is_some() {
                assert!(saturated > 100, "{saturated}");
            }
        }
    }
}

/// Dead band: inside the band the position error counts as zero, so the speed reference is the
/// speed feedforward alone (bit for bit); outside, and without the dead band, it is
/// `Ka (aR - am) + wff`. Ramp reference `aR = 1/2 + k 2^-14` with `kvf = 1`: `wff = (TB/T) 2^-14`.
#[test]
fn dead_band_zeroes_the_position_error() {
    let band = 2.0f64.powi(-10);
    let cas = structure_a(SpeedControllerForm::Pi, None, AntiWindup::Clamp);
    let ka = match cas.mode {
        Mode::Position(p) => p.ka,
        Mode::Speed => unreachable!(),
    };
    let rff = ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
        position_reference: true,
        tb_over_t: 1000.0,
        tm_over_t: 100.0,
        speed_gain: 1.0,
        acceleration_gain: 0.0,
    })
    .unwrap();
    for (dead_band, with_ff) in [(true, true), (false, true), (true, false)] {
        let comp = CompensatedCascade::try_new(CompensatedCascadeParams {
            hunting: freeze(band, dead_band),
            reference_feedforward: with_ff.then_some(rff),
            ..CompensatedCascadeParams::new(cas)
        })
        .unwrap();
        let mut s = CompensatedCascadeState::default();
        let mut rng = Rng(23);
        let mut inside = 0;
        for k in 0..500 {
            let reference = 0.5 + k as f64 * 2.0f64.powi(-14);
            let e = 2.0 * band * rng.next();
            let inp = input(reference, reference - e);
            let o = comp.update(&mut s, inp);
            let wff = if with_ff && k > 0 {
                1000.0 * 2.0f64.powi(-14)
            } else {
                0.0
            };
            assert_eq!(o.speed_feedforward, wff, "k {k}");
            let e = inp.reference - inp.position;
            if dead_band && e.abs() <= band {
                inside += 1;
                assert_eq!(o.cascade.speed_ref.to_bits(), wff.to_bits(), "k {k}");
                assert!(o.integral_held);
            } else {
                assert_eq!(o.cascade.speed_ref, ka * e + wff, "{dead_band} k {k}");
            }
        }
        assert!(!dead_band || inside > 100, "{inside}");
    }
}

// ---------------------------------------------------------------------------------------------
// Knock: the pulse distance.

fn knock_with(lag: f64, breakaway: f64, max_pulse_samples: u32, rest_samples: u32) -> Knock<f64> {
    Knock::try_new(KnockParams {
        current_lag: lag,
        breakaway,
        max_amplitude: 2.0 * breakaway,
        max_pulse_samples,
        rest_samples,
        ..knock::<f64>(DRIVE, 0.0).params()
    })
    .unwrap()
}

/// Without a current lag the drive breaks away at once (`P > mS`), accelerates with `P - mC` for
/// `tau`, reaching `TM w = (P - mC) tau`, and decelerates with `mC`:
/// `TB a = (P - mC) tau^2 / (2 TM) + (P - mC)^2 tau^2 / (2 TM mC) = (P - mC) P tau^2 / (2 TM mC)`.
/// `P = 0.2`, `tau = 5 ms`, `mC = 0.07`, `TM TB = 0.1 s^2`: `0.13 * 0.2 * 25e-6 / 0.014
/// = 4.642857142857e-5`. A pulse that does not exceed `mS` moves nothing.
#[test]
fn distance_without_lag_is_the_closed_form() {
    let k = knock_with(0.0, BREAKAWAY, 10, 10);
    assert_close(
        k.distance(0.2, 5e-3),
        4.642857142857143e-5,
        1e-15,
        4.6e-5,
        "P = 0.2",
    );
    for (p, tau) in [(0.15, 1e-3), (0.2, 1e-2), (0.11, 3e-3), (1.0, 2e-3)] {
        let closed = (p - COULOMB) * p * tau * tau / (2.0 * DRIVE.tm * DRIVE.tb * COULOMB);
        assert_close(k.distance(p, tau), closed, 4e-16, closed, "closed form");
    }
    // Not above the breakaway torque (mC < P <= mS included): the drive stays stuck.
    for p in [0.05, COULOMB, 0.09, BREAKAWAY] {
        assert_eq!(k.distance(p, 5e-3), 0.0, "{p}");
    }
}

/// `TB a` of the drive under the lagged rectangular pulse, by numerical integration, written
/// independently of `Knock::distance`: `m(t) = P (1 - exp(-t/Tei))` for `t <= tau`, then
/// `m(tau) exp(-(t - tau)/Tei)`; stuck until `m > mS` (the instant found by bisection); then
/// `TM dw/dt = m(t) - mC`, `TB da/dt = w` by RK4 with `h = Tei / 2000` until `w` returns to 0
/// (located by bisection of the last step's length), switching to the exact constant deceleration
/// once the lagged torque has decayed below `exp(-60) m(tau)`.
fn simulated_distance(k: &Knock<f64>, p: f64, tau: f64) -> f64 {
    let (mc, ms, lag) = (k.coulomb, k.breakaway, k.current_lag);
    let during = |t: f64| {
        if lag > 0.0 {
            p * (1.0 - (-t / lag).exp())
        } else {
            p
        }
    };
    let end = during(tau);
    let after = |t: f64| {
        if lag > 0.0 {
            end * (-(t - tau) / lag).exp()
        } else {
            0.0
        }
    };
    // m rises during the pulse and decays after it: no breakaway unless m(tau) > mS.
    if end <= ms {
        return 0.0;
    }
    let t0 = if during(0.0) > ms {
        0.0
    } else {
        let (mut lo, mut hi) = (0.0, tau);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if during(mid) > ms {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    };
    // v = TM w, x = TM TB a: dv/dt = m(t) - mC, dx/dt = v.
    let rk4 = |m: &dyn Fn(f64) -> f64, t: f64, v: f64, x: f64, h: f64| {
        let (k1v, k1x) = (m(t) - mc, v);
        let mid = m(t + h / 2.0) - mc;
        let (k2v, k2x) = (mid, v + h / 2.0 * k1v);
        let (k3v, k3x) = (mid, v + h / 2.0 * k2v);
        let (k4v, k4x) = (m(t + h) - mc, v + h * k3v);
        (
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
        )
    };
    let h_nominal = if lag > 0.0 {
        lag / 2000.0
    } else {
        tau / 2000.0
    };
    let n1 = ((tau - t0) / h_nominal).ceil().max(1.0) as usize;
    let h1 = (tau - t0) / n1 as f64;
    let (mut v, mut x) = (0.0, 0.0);
    for i in 0..n1 {
        (v, x) = rk4(&during, t0 + i as f64 * h1, v, x, h1);
    }
    let mut t = tau;
    let t_end = tau + 60.0 * lag;
    loop {
        if t >= t_end {
            return (x + v * v / (2.0 * mc)) / k.tm_tb;
        }
        let h = h_nominal.min(t_end - t);
        let (v2, x2) = rk4(&after, t, v, x, h);
        if v2 <= 0.0 {
            let (mut lo, mut hi) = (0.0, h);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if rk4(&after, t, v, x, mid).0 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return rk4(&after, t, v, x, hi).1 / k.tm_tb;
        }
        (v, x, t) = (v2, x2, t + h);
    }
}

/// With the current lag, `Knock::distance` against the independent integration, over lags from
/// 0.2 to 4 times the sample time, pulses of 1 to 10 samples, amplitudes from just above the
/// weakest that breaks away to 10 mS, with and without the Stribeck hump (`mS = mC`). Tolerance
/// 1e-9 relative: RK4 at `h = Tei/2000` has a truncation error of order `(h/Tei)^4 = 1e-14`, the
/// rounding of up to 2e5 steps about 1e-11; plus 1e-18 absolute, for the weakest pulses without
/// the hump (distances down to 1e-14), where the closed form cancels terms of order
/// `P Tei^2 / (TM TB)` (up to 5e-5, rounding 1e-20). The weakest pulses without the hump also
/// need the Newton iteration for the stop to run to convergence (a stop within a small fraction
/// of `Tei` after the pulse).
#[test]
fn distance_with_lag_matches_simulation() {
    let mut worst: f64 = 0.0;
    let mut cases = 0;
    for ms in [BREAKAWAY, COULOMB] {
        for lag in [0.0, 2e-4, 5e-4, 1e-3, 4e-3] {
            let k = knock_with(lag, ms, 10, 10);
            for n in [1, 2, 3, 5, 10] {
                let tau = n as f64 * DRIVE.t;
                let weakest = k.breaking_amplitude(tau);
                for p in [weakest * 1.001, weakest * 1.05, 0.15, 0.2, 0.5, 1.0] {
                    if p <= weakest {
                        continue;
                    }
                    let d = k.distance(p, tau);
                    let sim = simulated_distance(&k, p, tau);
                    assert!(sim > 0.0, "lag {lag} n {n} P {p}");
                    let rel = (d - sim).abs() / sim;
                    if sim > 1e-12 {
                        worst = worst.max(rel);
                    }
                    cases += 1;
                    assert!(
                        (d - sim).abs() <= 1e-9 * sim + 1e-18,
                        "mS {ms} lag {lag} n {n} P {p}: {d:e} vs simulated {sim:e} ({rel:e})"
                    );
                }
                // The weakest breaking pulse and anything below it move nothing.
                assert_eq!(k.distance(weakest, tau), 0.0);
                assert_eq!(k.distance(0.99 * weakest, tau), 0.0);
            }
        }
    }
    eprintln!(
        "knock distance vs simulation: {cases} cases, worst relative {worst:e} (distances > 1e-12)"
    );
}

/// `Knock::pulse(d)`: for a reachable distance the fewest samples whose pulse at `Pmax` reaches
/// it, and an amplitude in `(weakest breaking, Pmax]` whose distance is within 1e-6 of `d` (the
/// solver's tolerance); beyond what `max_pulse_samples` at `Pmax` moves, exactly that pulse.
/// With the Stribeck hump the distance jumps at the breaking amplitude from 0 to `d_min(n)` (the
/// drive breaks away against `mS` and slides against `mC < mS`): below `d_min(n)` no amplitude
/// moves `d`, and the pulse is the weakest that breaks away (it moves `d_min(n)`, to 1e-6).
/// Distances from 1e-7 to twice the reach, with and without lag.
#[test]
fn pulse_solves_for_the_distance() {
    let t = DRIVE.t;
    for lag in [0.0, 5e-4, 2e-3] {
        let k = knock_with(lag, BREAKAWAY, 10, 10);
        let pmax = k.max_amplitude;
        let reach = k.distance(pmax, 10.0 * t);
        let (mut worst, mut below): (f64, usize) = (0.0, 0);
        for i in 0..=120 {
            let d = 1e-7 * 10f64.powf(i as f64 / 120.0 * (2.0 * reach / 1e-7).log10());
            let (n, p) = k.pulse(d).unwrap();
            let tau = n as f64 * t;
            let at = format!("lag {lag} d {d:e}: n {n} P {p}");
            if d > reach {
                assert_eq!((n, p), (10, pmax), "{at}");
                continue;
            }
            assert!((1..=10).contains(&n), "{at}");
            assert!(k.distance(pmax, tau) >= d, "{at}");
            assert!(
                n == 1 || k.distance(pmax, tau - t) < d,
                "not the fewest samples: {at}"
            );
            assert!(p > k.breaking_amplitude(tau) && p <= pmax, "{at}");
            let moved = k.distance(p, tau);
            let d_min = k.distance(k.breaking_amplitude(tau) * (1.0 + 1e-12), tau);
            if d < d_min {
                below += 1;
                assert_close(moved, d_min, 1e-6, d_min, &at);
                continue;
            }
            let rel = (moved - d).abs() / d;
            worst = worst.max(rel);
            assert!(rel <= 1e-6, "{at}: moves {moved:e} ({rel:e})");
        }
        eprintln!(
            "knock pulse, lag {lag}: worst relative distance error {worst:e}, {below} distances \
             below d_min"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Knock: the state machine.

/// `Knock::update` alone, scripted: at rest in the zone outside the band, after `rest_samples`
/// the pulse `(n, sign(e) P)` of `Knock::pulse(|e|)` for `n` samples whatever the drive does, then
/// `Wait` (active, 0) until at rest again; at rest within the band `Wait` without a pulse; out of
/// the zone `Track` (inactive).
#[test]
fn knock_state_machine() {
    let k = knock_with(DRIVE.tei, BREAKAWAY, 10, 3);
    let mut s = KnockState::default();
    let step = |s: &mut KnockState<f64>, e: f64, w: f64| {
        k.update(
            s,
            KnockInput {
                position_error: e,
                speed: w,
            },
        )
    };
    let inactive = KnockOutput {
        active: false,
        torque: 0.0,
    };
    let waiting = KnockOutput {
        active: true,
        torque: 0.0,
    };
    let e = 5e-5;
    let (n, p) = k.pulse(e).unwrap();
    assert!(n > 1, "{n}");
    // Not yet at rest for 3 samples: the cascade acts.
    for _ in 0..2 {
        assert_eq!(step(&mut s, e, 0.0), inactive);
        assert_eq!(s.phase, KnockPhase::Track);
    }
    for i in 0..n {
        // The pulse runs its n samples even though the drive moves (and leaves the zone).
        let w = if i == 0 { 0.0 } else { 0.3 };
        let err = if i == 0 { e } else { 1.0 };
        let o = step(&mut s, err, w);
        assert_eq!(
            o,
            KnockOutput {
                active: true,
                torque: p
            },
            "pulse sample {i}"
        );
        let phase = if i + 1 < n {
            KnockPhase::Pulse
        } else {
            KnockPhase::Wait
        };
        assert_eq!(s.phase, phase, "pulse sample {i}");
    }
    // Moving, then at rest within the band: output 0, no new pulse, for as long as it rests.
    for _ in 0..5 {
        assert_eq!(step(&mut s, 2e-5, 0.01), waiting);
    }
    for _ in 0..50 {
        assert_eq!(step(&mut s, 5e-6, 0.0), waiting);
        assert_eq!(s.phase, KnockPhase::Wait);
    }
    // Out of the zone: the cascade acts at once, at rest or not.
    assert_eq!(step(&mut s, 1e-3, 0.0), inactive);
    assert_eq!(s.phase, KnockPhase::Track);
    // A negative error in the zone: a negative pulse once at rest (rest counting went on).
    let e = -8e-5;
    let (n, p) = k.pulse(-e).unwrap();
    let o = step(&mut s, e, 0.0);
    assert_eq!(
        o,
        KnockOutput {
            active: true,
            torque: -p
        }
    );
    for _ in 1..n {
        assert_eq!(step(&mut s, e, 0.0).torque, -p);
    }
    assert_eq!(s.phase, KnockPhase::Wait);
    // If the pulse did not move the drive, the next decision after rest is the same pulse.
    assert_eq!(step(&mut s, e, 0.0), waiting);
    assert_eq!(step(&mut s, e, 0.0), waiting);
    assert_eq!(step(&mut s, e, 0.0).torque, -p);
    // A distance one sample reaches (below the fixture's band: a narrower band): a one-sample
    // pulse, then Wait at once.
    let k = Knock::try_new(KnockParams {
        band: 1e-7,
        ..k.params()
    })
    .unwrap();
    let mut s = KnockState::default();
    let e = 2e-7;
    let (n, p) = k.pulse(e).unwrap();
    assert_eq!(n, 1);
    for _ in 0..2 {
        k.update(
            &mut s,
            KnockInput {
                position_error: e,
                speed: 0.0,
            },
        );
    }
    let o = k.update(
        &mut s,
        KnockInput {
            position_error: e,
            speed: 0.0,
        },
    );
    assert_eq!(
        o,
        KnockOutput {
            active: true,
            torque: p
        }
    );
    assert_eq!(s.phase, KnockPhase::Wait);
    let o = k.update(
        &mut s,
        KnockInput {
            position_error: e,
            speed: 0.0,
        },
    );
    assert_eq!(o, waiting);
}

/// The knock inside the cascade, scripted positions (an encoder at rest measures `wm = 0`
/// exactly): while the knock is inactive the step is the plain cascade's bit for bit; while it
/// acts, `m1R` is its torque (the pulse, then 0) and the integral is held. The sequence: rest
/// outside the band (pulse, wait), a move into the band (wait, no pulse), a new target outside
/// the zone (track: the cascade acts, its integral as before the knock).
#[test]
fn knock_in_the_cascade() {
    let cas = structure_a(SpeedControllerForm::Ip, Some(3.0), AntiWindup::Clamp);
    let k = knock_with(DRIVE.tei, BREAKAWAY, 10, 3);
    let comp = CompensatedCascade::try_new(CompensatedCascadeParams {
        hunting: Some(HuntingMeasure::Knock(k)),
        ..CompensatedCascadeParams::new(cas)
    })
    .unwrap();
    let e = 5e-5;
    // The error the cascade forms, aR - am (not exactly e).
    let (n, p) = k.pulse(0.5 - (0.5 - e)).unwrap();
    // Approach from outside the zone (20 samples, moving); at rest at e: the first sample still
    // moves, 3 at rest, the decision at sample 23 and the n pulse samples (the drive does not
    // move in the script); a move into the band and rest there; a new target out of the zone.
    let decision = 23;
    let band_start = decision + n as usize;
    let track_start = band_start + 20;
    let mut script = Vec::new();
    for i in 0..20 {
        script.push((0.5, 0.5 - 1e-3 + i as f64 * (1e-3 - e) / 20.0));
    }
    script.resize(band_start, (0.5, 0.5 - e));
    script.resize(track_start, (0.5, 0.5 - 5e-6));
    script.resize(track_start + 20, (0.6, 0.5 - 5e-6));
    let mut s = CompensatedCascadeState::default();
    let mut phases = Vec::new();
    let mut torques = Vec::new();
    let mut integral_at_rest = None;
    for (k, &(reference, position)) in script.iter().enumerate() {
        let inp = input(reference, position);
        let before = s.cascade;
        let o = comp.update(&mut s, inp);
        let mut plain = before;
        let p_out = cas.update(&mut plain, inp);
        let knock = o.knock.unwrap();
        phases.push(s.knock.phase);
        torques.push(o.cascade.output);
        if knock.active {
            assert!(o.integral_held, "k {k}");
            assert_eq!(o.cascade.output, knock.torque, "k {k}");
            assert_eq!(s.cascade.torque_ref_prev, knock.torque, "k {k}");
            assert_eq!(
                s.cascade.speed_controller.integral.to_bits(),
                before.speed_controller.integral.to_bits(),
                "k {k}"
            );
            integral_at_rest = Some(before.speed_controller.integral);
        } else {
            assert!(!o.integral_held, "k {k}");
            assert_same(&o.cascade, &p_out, &format!("k {k}"));
            assert_same(&s.cascade, &plain, &format!("k {k}"));
        }
    }
    let count = |ph: KnockPhase, range: core::ops::Range<usize>| {
        let len = range.len();
        (phases[range].iter().filter(|&&x| x == ph).count(), len)
    };
    let all = |ph, range: core::ops::Range<usize>| {
        let (c, len) = count(ph, range.clone());
        assert_eq!(c, len, "{ph:?} over {range:?}: {phases:?}");
    };
    all(KnockPhase::Track, 0..decision);
    // The last pulse sample already leaves the state in Wait.
    all(KnockPhase::Pulse, decision..band_start - 1);
    all(KnockPhase::Wait, band_start - 1..track_start);
    all(KnockPhase::Track, track_start..track_start + 20);
    // m1R is the pulse for exactly n samples, then 0 while waiting.
    assert!(torques[decision..band_start].iter().all(|&m| m == p));
    assert!(torques[band_start..track_start].iter().all(|&m| m == 0.0));
    assert!(torques[decision - 1] != p && torques[track_start] != 0.0);
    // Track: the cascade starts from the integral it had when the knock took over.
    let mut plain = CascadeState::default();
    for &(r, a) in &script[..decision] {
        cas.update(&mut plain, input(r, a));
    }
    assert_eq!(integral_at_rest, Some(plain.speed_controller.integral));
}

// ---------------------------------------------------------------------------------------------
// Validation.

#[test]
fn hunting_validation_errors() {
    use Param::*;
    let k = knock::<f64>(DRIVE, 0.0).params();
    let make = Knock::try_new;
    let cases = [
        (
            KnockParams { zone: k.band, ..k },
            Error::OutOfRange(KnockZone),
        ),
        (
            KnockParams {
                zone: 0.5 * k.band,
                ..k
            },
            Error::OutOfRange(KnockZone),
        ),
        (
            KnockParams {
                zone: f64::NAN,
                ..k
            },
            Error::NonFinite(KnockZone),
        ),
        (
            KnockParams { band: 0.0, ..k },
            Error::NotPositive(HuntingBand),
        ),
        (
            KnockParams {
                max_amplitude: k.breakaway,
                ..k
            },
            Error::OutOfRange(KnockMaxAmplitude),
        ),
        (
            KnockParams {
                max_amplitude: 0.5 * k.breakaway,
                ..k
            },
            Error::OutOfRange(KnockMaxAmplitude),
        ),
        (
            KnockParams {
                max_amplitude: f64::INFINITY,
                ..k
            },
            Error::NonFinite(KnockMaxAmplitude),
        ),
        (
            KnockParams {
                max_pulse_samples: 0,
                ..k
            },
            Error::OutOfRange(KnockMaxPulseSamples),
        ),
        (
            KnockParams {
                max_pulse_samples: MAX_KNOCK_SAMPLES + 1,
                ..k
            },
            Error::OutOfRange(KnockMaxPulseSamples),
        ),
        (
            KnockParams {
                rest_samples: 0,
                ..k
            },
            Error::OutOfRange(KnockRestSamples),
        ),
        (
            KnockParams {
                rest_samples: 1001,
                ..k
            },
            Error::OutOfRange(KnockRestSamples),
        ),
        (
            KnockParams { coulomb: 0.0, ..k },
            Error::NotPositive(CurveCoulomb),
        ),
        (
            KnockParams {
                breakaway: 0.5 * k.coulomb,
                ..k
            },
            Error::OutOfRange(CurveBreakaway),
        ),
        (
            KnockParams { tm_tb: 0.0, ..k },
            Error::NotPositive(KnockInertia),
        ),
        (
            KnockParams {
                sample_time: -1e-3,
                ..k
            },
            Error::NotPositive(SampleTime),
        ),
        (
            KnockParams {
                current_lag: -1e-4,
                ..k
            },
            Error::Negative(KnockCurrentLag),
        ),
        (
            KnockParams {
                rest_speed: -1e-3,
                ..k
            },
            Error::Negative(KnockRestSpeed),
        ),
    ];
    for (q, err) in cases {
        assert_eq!(make(q), Err(err), "{q:?}");
    }
    assert_eq!(MAX_KNOCK_SAMPLES, 1000);
    for n in [1, MAX_KNOCK_SAMPLES] {
        assert!(
            make(KnockParams {
                max_pulse_samples: n,
                rest_samples: n,
                ..k
            })
            .is_ok()
        );
    }
    assert_eq!(
        Error::OutOfRange(KnockMaxAmplitude).to_string(),
        "knock max_amplitude must be > the breakaway torque"
    );
    let freeze = |band: f64| {
        IntegratorFreeze::try_new(IntegratorFreezeParams {
            band,
            dead_band: true,
        })
    };
    assert_eq!(freeze(0.0), Err(Error::NotPositive(HuntingBand)));
    assert_eq!(freeze(-1e-3), Err(Error::NotPositive(HuntingBand)));
    assert_eq!(freeze(f64::NAN), Err(Error::NonFinite(HuntingBand)));
    assert!(freeze(1e-3).is_ok());
}
