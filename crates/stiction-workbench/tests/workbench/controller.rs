//! The drive's own controller in a scenario file: the `pi` and `p` speed-controller forms, a FIR
//! speed filter, the output gain and limit, an injected test signal.
//!
//! The exact discrete loop that `stiction-design` builds for such a controller (the ZOH plant and
//! the probed controller step) against the engine running the same controller without friction:
//! two independent computations of one linear sampled loop. Tolerance 1e-9 of the response's peak:
//! without friction the engine takes its closed-form slip path, exact to rounding (its ZOH test
//! holds to 1e-9 relative against the matrix exponential).

use stiction_workbench::{Scenario, parse};

fn scenario(body: &str) -> Scenario {
    let src = format!("name = \"drive\"\nduration = 0.25\n{body}");
    parse("drive", &src, None).unwrap_or_else(|e| panic!("{e}\n{src}"))
}

/// Every structure of `sc` (friction off, a unit-free step reference): the simulated controlled
/// output equals the exact loop's step response at every sample.
fn assert_exact_loop(sc: &Scenario, unit_step: f64) {
    for i in 0..sc.structures.len() {
        let design = sc.design(i).unwrap();
        assert!(
            design.check.max_pole_magnitude < 1.0,
            "{}",
            sc.structures[i].name
        );
        let an = stiction_design::analyze(&design).unwrap();
        let run = sc.run_design(i, design).unwrap();
        let y = match sc.mode {
            stiction_design::LoopMode::Position => &run.trace.position,
            stiction_design::LoopMode::Speed => &run.trace.speed,
        };
        let n = an.step.output.len().min(y.len());
        assert!(n >= 100);
        let peak = an.step.output.iter().fold(0.0f64, |m, v| m.max(v.abs())) * unit_step;
        assert!(peak > 0.0);
        for (k, (yk, m)) in y.iter().zip(&an.step.output).take(n).enumerate() {
            let model = m * unit_step;
            assert!(
                (yk - model).abs() <= 1e-9 * peak,
                "{}: k = {k}: simulated {yk} vs exact loop {model}",
                sc.structures[i].name,
            );
        }
    }
}

#[test]
fn pi_and_p_forms_match_their_exact_discrete_loop() {
    // Position mode: P position + PI speed, P position + P speed, with and without a FIR filter
    // and an output gain (a drive computing in volts: 0.2 p.u. torque per volt).
    let sc = scenario(
        r#"
[friction]
model = "none"
[reference]
amplitude = 0.01
[[structure]]
name = "P + PI"
kind = "standard"
speed_controller = "pi"
ka = 25
kw = 4
ti = 0.02
[[structure]]
name = "P + P"
kind = "standard"
speed_controller = "p"
ka = 20
kw = 6
[[structure]]
name = "P + PI, FIR, volts"
kind = "standard"
speed_controller = "pi"
ka = 25
kw = 20
ti = 0.004
speed_filter = [0.5, 0.5]
output_gain = 0.2
[[structure]]
name = "P + P, FIR 3"
kind = "standard"
speed_controller = "p"
ka = 15
kw = 5
speed_filter = [0.5, 0.3, 0.2]
"#,
    );
    assert_exact_loop(&sc, 0.01);
    // Speed mode: PI and P speed loops.
    let sc = scenario(
        r#"
[friction]
model = "none"
[reference]
mode = "speed"
amplitude = 0.1
[[structure]]
name = "PI"
kind = "standard"
speed_controller = "pi"
kw = 3
ti = 0.01
[[structure]]
name = "P"
kind = "standard"
speed_controller = "p"
kw = 5
[[structure]]
name = "i-p, FIR"
kind = "standard"
kw = 3
ti = 0.01
speed_filter = [0.6, 0.4]
"#,
    );
    assert_exact_loop(&sc, 0.1);
}

/// A designed structure with an output gain keeps its loop: Table I gains are divided by `g`, so
/// the torque reference (and every trajectory) is that of the design without it, to rounding.
#[test]
fn output_gain_of_a_designed_structure_keeps_the_loop() {
    let base = "[reference]\namplitude = 0.002\n[[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let a = scenario(base);
    let b = scenario(&format!("{base}output_gain = 0.25\n"));
    let (ra, rb) = (a.run(0).unwrap(), b.run(0).unwrap());
    let peak = ra
        .trace
        .torque_ref
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 0..ra.trace.len() {
        assert!(
            (ra.trace.torque_ref[k] - rb.trace.torque_ref[k]).abs() <= 1e-9 * peak,
            "k = {k}"
        );
    }
    // The controller's own output is in its units: u = m1R / g.
    let u = rb.trace.channel("output").unwrap();
    for (uk, m) in u.iter().zip(&rb.trace.torque_ref) {
        assert!((uk * 0.25 - m).abs() <= 1e-15);
    }
}

/// The injected signal is added after the limit, in controller units: `m1R = g (u + injected)`,
/// sample by sample, and `u` alone respects the limit.
#[test]
fn injected_signal_is_added_after_the_limit() {
    let sc = scenario(
        r#"
[drive]
torque_limit = 0.5
[reference]
amplitude = 0.001
[[structure]]
name = "P + P"
kind = "standard"
speed_controller = "p"
ka = 20
kw = 6
output_gain = 0.5
output_limit = 0.6
[structure.injected]
shape = "sine"
amplitude = 0.3
frequency = 40
"#,
    );
    let run = sc.run(0).unwrap();
    let tr = &run.trace;
    let u = tr.channel("output").unwrap();
    let mut injected_seen = 0.0f64;
    for (k, (uk, (t, m))) in u.iter().zip(tr.t.iter().zip(&tr.torque_ref)).enumerate() {
        let inj = 0.3 * (std::f64::consts::TAU * 40.0 * t).sin();
        injected_seen = injected_seen.max(inj.abs());
        assert!(uk.abs() <= 0.6, "k = {k}: u = {uk}");
        let want = 0.5 * (uk + inj);
        assert!((m - want).abs() <= 1e-15, "k = {k}: {m} vs {want}");
    }
    assert!(injected_seen > 0.29);
}

/// Bad input for the new keys: the key, the constraint, the accepted values.
#[test]
fn bad_controller_keys_are_refused_with_the_key() {
    let st = |extra: &str| {
        format!(
            "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n[[structure]]\nname = \"s\"\n\
             kind = \"standard\"\n{extra}"
        )
    };
    let cases = [
        (
            "speed_controller = \"pid\"\n",
            "structure[1].speed_controller must be one of i-p | pi | p, got \"pid\"",
        ),
        (
            "speed_controller = \"pi\"\n",
            "structure[1].speed_controller = \"pi\" needs explicit gains (kw, ti, ka)",
        ),
        (
            "speed_controller = \"p\"\nka = 10\nkw = 2\nti = 0.01\n",
            "structure[1].ti does not apply to speed_controller = \"p\"",
        ),
        (
            "speed_filter = []\n",
            "structure[1].speed_filter must be 1 to 8 finite coefficients",
        ),
        (
            "speed_filter = [0.5, 0.6]\n",
            "summing to 1, got [0.5, 0.6]",
        ),
        (
            "speed_filter = [0.5, nan]\n",
            "structure[1].speed_filter must be",
        ),
        (
            "speed_filter = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.2]\n",
            "must be 1 to 8",
        ),
        (
            "output_gain = 0\n",
            "structure[1].output_gain must be > 0 (p.u. torque per controller unit), got 0",
        ),
        ("output_gain = -2\n", "structure[1].output_gain must be > 0"),
        (
            "output_limit = -1\n",
            "structure[1].output_limit must be > 0 (controller units), got -1",
        ),
        (
            "[structure.injected]\nshape = \"sine\"\namplitude = 1\nfrequency = -3\n",
            "structure[1].injected.frequency must be >= 0, got -3",
        ),
        (
            "[structure.injected]\nshape = \"stepp\"\n",
            "did you mean \"step\"",
        ),
        ("speed_filtr = [1.0]\n", "did you mean `speed_filter`?"),
    ];
    for (extra, want) in cases {
        let e = parse("f", &st(extra), None).unwrap_err().to_string();
        assert!(e.contains(want), "{extra}-> {e}\nwant: {want}");
    }
}
