//! The friction compensation methods in the exact simulation: what each is for, shown on the
//! engine with a hand-checkable expectation, and the scenario keys' errors.

use stiction_sim::hybrid::FrictionMode;
use stiction_workbench::{Run, Scenario, parse};

fn scenario(body: &str) -> Scenario {
    let src = format!("name = \"compensation\"\n{body}");
    parse("compensation", &src, None).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

fn run(sc: &Scenario, name: &str) -> Run {
    let i = sc
        .structures
        .iter()
        .position(|s| s.name == name)
        .unwrap_or_else(|| panic!("no structure {name}"));
    sc.run(i).unwrap()
}

/// The stick phases that begin after `t0` (a phase: consecutive samples in the stuck mode).
fn stick_phases_after(r: &Run, t0: f64) -> usize {
    let tr = &r.trace;
    let mut n = 0;
    for k in 1..tr.t.len() {
        if tr.t[k] > t0
            && tr.mode[k] == FrictionMode::Stuck
            && tr.mode[k - 1] != FrictionMode::Stuck
        {
            n += 1;
        }
    }
    n
}

fn channel(r: &Run, name: &str) -> Vec<f64> {
    let tr = &r.trace;
    let nc = tr.channel_names.len();
    let j = tr
        .channel_names
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("no channel {name}: {:?}", tr.channel_names));
    tr.channels.iter().skip(j).step_by(nc).copied().collect()
}

/// Low constant speed with Stribeck friction (the built-in low-speed case): A sticks and slips;
/// the friction feedforward with the plant's exact model, its sign and level from the measured
/// speed, cancels the friction and the negative slope, and the drive glides.
///
/// Tolerance: the speed ripple over the last second is below 1e-9 of the reference. The engine's
/// local error tolerance (default `atol = 1e-11` per-unit) sets the floor of the computed ripple
/// at about 1e-12 absolute, i.e. 1e-9 of `wR = 1e-3`; the test tightens it to `atol = 1e-15`,
/// `rtol = 1e-12` so that the floor is far below the bound and the bound tests the method.
#[test]
fn exact_friction_feedforward_removes_stick_slip_at_low_speed() {
    let mut sc = scenario(
        r#"
duration = 16.0
[drive]
sample_time = 0.002
[friction]
model = "stribeck"
static = 0.1
coulomb = 0.07
viscous = 0.01
stribeck_speed = 0.001
[reference]
mode = "speed"
shape = "step"
amplitude = 0.001
[metrics]
window_start = 15.0
[[structure]]
name = "A"
kind = "standard"
[[structure]]
name = "A + FF"
kind = "standard"
[structure.friction_feedforward]
model = "stribeck"
source = "measured"
"#,
    );
    sc.engine.integrator.atol = 1e-15;
    sc.engine.integrator.rtol = 1e-12;
    let a = run(&sc, "A");
    assert!(
        stick_phases_after(&a, 1.0) >= 100,
        "A sticks and slips: {}",
        stick_phases_after(&a, 1.0)
    );
    let ff = run(&sc, "A + FF");
    assert_eq!(stick_phases_after(&ff, 0.05), 0, "no stick after the start");
    let wr = 1e-3;
    let tail: Vec<f64> = ff
        .trace
        .t
        .iter()
        .zip(&ff.trace.speed)
        .filter(|(t, _)| **t >= 15.0)
        .map(|(_, w)| *w)
        .collect();
    let ripple = tail.iter().map(|w| (w - wr).abs()).fold(0.0f64, f64::max);
    assert!(ripple < 1e-9 * wr, "ripple {ripple:e}");
    // The compensation is the plant's friction at the measured speed: in the glide it equals the
    // friction the engine applies, to the same 1e-9.
    let comp = channel(&ff, "friction_feedforward");
    let k = ff.trace.t.len() - 2;
    assert!(
        (comp[k] - ff.trace.friction[k]).abs() < 1e-9 * ff.trace.friction[k],
        "{} vs {}",
        comp[k],
        ff.trace.friction[k]
    );
}

/// A LuGre plant at constant speed: the observer driven by the measured speed, with the plant's
/// parameters, converges to the plant's friction. At constant speed the steady LuGre friction is
/// `g(w) sign(w) + sigma2 w`, which is what the observer's exact bristle step tends to.
#[test]
fn lugre_observer_converges_to_the_plant_friction_at_constant_speed() {
    let sc = scenario(
        r#"
duration = 1.0
[friction]
model = "lugre"
[reference]
mode = "speed"
shape = "step"
amplitude = 0.01
[[structure]]
name = "A + LuGre"
kind = "standard"
[structure.lugre_observer]
"#,
    );
    let r = run(&sc, "A + LuGre");
    let est = channel(&r, "lugre_estimate");
    let n = r.trace.t.len();
    let g = |w: f64| 0.07 + 0.03 * (-(w / 0.001f64).powi(2)).exp();
    let expected = g(0.01) + 0.01 * 0.01;
    for (k, (e, f)) in est
        .iter()
        .zip(&r.trace.friction)
        .enumerate()
        .take(n - 1)
        .skip(n - 100)
    {
        // Relative 1e-7: the engine's tolerance on the plant's bristle state (atol 1e-11 on z of
        // about 7e-7) and the measured speed differing from the held speed by the loop's residual.
        assert!(
            (e - expected).abs() < 1e-7 * expected,
            "k = {k}: {e} vs {expected}"
        );
        assert!((f - expected).abs() < 1e-7 * expected);
    }
    // And it is not the trivial constant: at the start (at rest) the estimate is far from it.
    assert!(est[1].abs() < 0.5 * expected);
}

/// The small position step with hunting: the knock controller moves the last distance with
/// computed pulses and stops; afterwards the drive rests (one stick phase to the end of the run)
/// within one encoder quantum of the target. A hunts: it sticks again and again.
#[test]
fn knock_control_ends_the_small_step_without_hunting() {
    let sc = scenario(
        r#"
duration = 3.0
[drive]
sample_time = 0.002
encoder_resolution = 1e-6
[friction]
model = "karnopp"
static = 0.15
coulomb = 0.05
viscous = 0.01
[reference]
mode = "position"
shape = "step"
amplitude = 2e-5
[[structure]]
name = "A"
kind = "standard"
[[structure]]
name = "A + knock"
kind = "standard"
[structure.hunting]
measure = "knock"
"#,
    );
    let a = run(&sc, "A");
    assert!(stick_phases_after(&a, 0.5) >= 5, "A hunts");
    let k = run(&sc, "A + knock");
    let tr = &k.trace;
    let n = tr.t.len();
    let last_motion = (0..n)
        .rev()
        .find(|&i| tr.mode[i] != FrictionMode::Stuck)
        .map_or(0.0, |i| tr.t[i]);
    // It settles early and for good: the rest from `last_motion` on is one stick phase to the
    // end of the run (no stick phase after settling begins later), and at most two pulses moved
    // it there (a stick phase before each, the last one the final rest).
    assert!(last_motion < 0.5, "settled at {last_motion} s");
    assert!(
        stick_phases_after(&k, 0.0) <= 3,
        "{}",
        stick_phases_after(&k, 0.0)
    );
    let q = 1e-6;
    let error = tr.reference[n - 1] - tr.position[n - 1];
    assert!(error.abs() <= q, "final error {error:e}");
    // The pulses: the knock channel is nonzero only on a few samples.
    let pulses = channel(&k, "knock").iter().filter(|v| **v != 0.0).count();
    assert!((1..=20).contains(&pulses), "{pulses} pulse samples");
}

/// Speed feedforward removes the stationary lag of the i-p cascade in the cruise of a move: the
/// error at constant speed drops from about `wR/Ka` to the sampled loop's delay.
#[test]
fn speed_feedforward_removes_the_tracking_lag_of_a_ramp() {
    let sc = scenario(
        r#"
duration = 0.5
[friction]
model = "none"
[reference]
mode = "position"
shape = "ramp"
slope = 0.1
[[structure]]
name = "A"
kind = "standard"
[[structure]]
name = "A + FF"
kind = "standard"
[structure.reference_feedforward]
speed = 1.0
acceleration = 1.0
"#,
    );
    let lag = |r: &Run| {
        let n = r.trace.t.len();
        r.trace.reference[n - 1] - r.trace.position[n - 1]
    };
    let a = run(&sc, "A");
    let ff = run(&sc, "A + FF");
    let ka = a.design.tuning.ka.unwrap();
    // A: the stationary lag of a P position loop around a type-1 speed loop, wR/Ka (TB = 1), to
    // 1 % (the loop has settled after 0.5 s).
    let expected = 0.1 / ka;
    assert!(
        (lag(&a) - expected).abs() < 0.01 * expected,
        "{} vs {expected}",
        lag(&a)
    );
    // With speed feedforward the integral holds the speed: the remaining error is below 1e-3 of
    // A's (the backward-difference reference speed is exact on a ramp).
    assert!(lag(&ff).abs() < 1e-3 * lag(&a), "{}", lag(&ff));
}

#[test]
fn compensation_keys_are_checked_with_their_ranges() {
    let base = "duration = 0.1\n[reference]\nmode = \"position\"\namplitude = 0.01\n\
                [[structure]]\nname = \"s\"\nkind = \"standard\"\n";
    let err = |extra: &str| {
        let src = format!("name = \"x\"\n{base}{extra}");
        parse("x", &src, None).unwrap_err().to_string()
    };
    for (extra, want) in [
        (
            "[structure.friction_feedforward]\nlevel = 20.0\n",
            "structure[1].friction_feedforward.level must be in [0, 10]",
        ),
        (
            "[structure.friction_feedforward]\nmodel = \"coulomb\"\nviscous = 0.1\n",
            "structure[1].friction_feedforward.viscous does not apply",
        ),
        (
            "[structure.friction_feedforward]\nmodel = \"stribeck\"\n",
            "structure[1].friction_feedforward.stribeck_speed is required",
        ),
        (
            "[structure.friction_feedforward]\nsource = \"estimated\"\n",
            "structure[1].friction_feedforward.source",
        ),
        (
            "[structure.hunting]\nmeasure = \"freeze\"\n",
            "structure[1].hunting.band is required",
        ),
        (
            "[structure.hunting]\nmeasure = \"knock\"\nband = 1e-6\nzone = 1e-7\n",
            "structure[1].hunting.zone must be > the band",
        ),
        (
            "[structure.hunting]\nmeasure = \"knock\"\nband = 1e-6\nmax_amplitude = 0.05\n",
            "structure[1].hunting.max_amplitude must be in (0.1, ",
        ),
        (
            "[structure.hunting]\nmeasure = \"freeze\"\nband = 1e-6\nrest_time = 0.01\n",
            "structure[1].hunting.rest_time does not apply",
        ),
        (
            "[structure.dither]\namplitude = 0.01\nfrequency = 600.0\n",
            "structure[1].dither.frequency must be in [1, 500] Hz",
        ),
        (
            "[structure.reference_feedforward]\nspeed = 3.0\n",
            "structure[1].reference_feedforward.speed must be in [0, 2]",
        ),
    ] {
        let e = err(extra);
        assert!(e.contains(want), "{extra}: {e}");
    }
    // Speed mode: no hunting measure, no speed feedforward. The P form has no integral to freeze.
    let speed = "name = \"x\"\nduration = 0.1\n[reference]\nmode = \"speed\"\namplitude = 0.01\n\
                 [[structure]]\nname = \"s\"\nkind = \"standard\"\n";
    let p_form = format!("name = \"x\"\n{base}speed_controller = \"p\"\nkw = 10.0\nka = 20.0\n");
    for (src, want) in [
        (
            format!("{speed}[structure.hunting]\nmeasure = \"knock\"\nband = 1e-6\n"),
            "does not apply to speed mode",
        ),
        (
            format!("{speed}[structure.reference_feedforward]\nspeed = 1.0\n"),
            "does not apply to speed mode",
        ),
        (
            format!("{p_form}[structure.hunting]\nmeasure = \"freeze\"\nband = 1e-6\n"),
            "needs a speed controller with an integral",
        ),
    ] {
        let e = parse("x", &src, None).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
}

/// The defaults a control engineer relies on: the compensated model is the plant's, and each
/// method is described in the report as it was configured.
#[test]
fn compensation_defaults_come_from_the_plant_and_the_drive() {
    let sc = scenario(
        r#"
duration = 0.1
[drive]
sample_time = 0.002
encoder_resolution = 1e-6
[friction]
model = "stribeck"
static = 0.12
coulomb = 0.06
viscous = 0.02
stribeck_speed = 0.002
[reference]
mode = "position"
amplitude = 0.01
[[structure]]
name = "all"
kind = "standard"
[structure.friction_feedforward]
level = 0.7
source = "measured"
[structure.reference_feedforward]
[structure.hunting]
measure = "knock"
[structure.dither]
amplitude = 0.01
frequency = 50.0
waveform = "square"
"#,
    );
    let c = &sc.structures[0].compensation;
    let f = c.friction_feedforward.unwrap();
    // 70 % of the plant's curve; the Stribeck speed and exponent are not torques.
    assert!((f.curve.coulomb - 0.042).abs() < 1e-15);
    assert!((f.curve.breakaway - 0.084).abs() < 1e-15);
    assert!((f.curve.viscous - 0.014).abs() < 1e-15);
    assert_eq!(f.curve.stribeck_speed, 0.002);
    // Measured source: the band is one encoder quantum per sample, TB q / T = 1e-6 / 0.002.
    assert!((f.zero_speed_band - 5e-4).abs() < 1e-15);
    let r = c.reference_feedforward.unwrap();
    assert_eq!((r.speed_gain, r.acceleration_gain), (1.0, 1.0));
    let stiction_workbench::compensation::HuntingSpec::Knock(k) = c.hunting.unwrap() else {
        panic!("knock expected");
    };
    assert_eq!(k.band, 1e-6);
    assert_eq!((k.coulomb, k.breakaway), (0.06, 0.12));
    // Pmax = 2 mS (no torque limit); rest 10 ms = 5 samples at T = 2 ms.
    assert!((k.max_amplitude - 0.24).abs() < 1e-15);
    assert_eq!((k.max_pulse_samples, k.rest_samples), (10, 5));
    // Zone: what 10 samples at Pmax move without lag, (P - mC) P tau^2 / (2 TM TB mC).
    let tau = 0.02;
    let reach = (0.24 - 0.06) * 0.24 * tau * tau / (2.0 * 0.1 * 1.0 * 0.06);
    assert!(
        (k.zone - reach).abs() < 1e-12 * reach,
        "{} vs {reach}",
        k.zone
    );
    assert_eq!(
        c.describe(),
        [
            "friction feedforward: Stribeck at 70 % of the model, sign from the measured speed",
            "reference feedforward: speed x1, acceleration x1",
            "knock (impulsive) control at rest",
            "dither: 50 Hz square",
        ]
    );
    // It runs.
    sc.run(0).unwrap();
}
