//! Physical units end to end: one drive written in per-unit, in rotary SI and in linear SI gives
//! the same trajectories after scaling by the bases (positions by 1 position unit, speeds by the
//! rated speed, torques by the rated torque or force).
//!
//! Tolerance 1e-12 per-unit: of each signal's peak, and for speeds and torques at least of the
//! rated value (1 p.u., the natural scale of a per-unit quantity). The SI files are converted to
//! per-unit numbers that differ from the per-unit file's by rounding only (a few ulp, e.g.
//! `2 pi / 60` in rpm); the engine maps such differences to differences of about the same order,
//! except where LuGre's stiff bristle state (`sigma0 = 1e5`) amplifies them, which stays near 1e-13
//! of the rated torque while the friction peak is only 0.09 p.u.

use stiction_workbench::{Scenario, ScenarioResult, parse, run_all};

fn run(src: &str) -> ScenarioResult {
    let sc: Scenario = parse("units", src, None).unwrap_or_else(|e| panic!("{e}\n{src}"));
    run_all(vec![sc]).unwrap().remove(0)
}

fn peak(v: &[f64]) -> f64 {
    crate::max_abs(v).max(1e-300)
}

/// Compares every structure's trace of `si` (scaled back by `speed_base`, `torque_base`) with the
/// per-unit run.
fn assert_same(pu: &ScenarioResult, si: &ScenarioResult, speed_base: f64, torque_base: f64) {
    assert_eq!(pu.structures.len(), si.structures.len());
    for (a, b) in pu.structures.iter().zip(&si.structures) {
        let (ta, tb) = (&a.run.trace, &b.run.trace);
        assert_eq!(ta.len(), tb.len());
        let back = |v: &[f64], k: f64| v.iter().map(|x| x / k).collect::<Vec<_>>();
        let position_ref = match pu.scenario.mode {
            stiction_design::LoopMode::Position => 1.0,
            stiction_design::LoopMode::Speed => speed_base,
        };
        for (name, x, y, rated) in [
            (
                "reference",
                &ta.reference,
                back(&tb.reference, position_ref),
                position_ref != 1.0,
            ),
            ("position", &ta.position, tb.position.clone(), false),
            ("speed", &ta.speed, back(&tb.speed, speed_base), true),
            (
                "speed_measured",
                &ta.speed_measured,
                back(&tb.speed_measured, speed_base),
                true,
            ),
            (
                "torque_ref",
                &ta.torque_ref,
                back(&tb.torque_ref, torque_base),
                true,
            ),
            ("torque", &ta.torque, back(&tb.torque, torque_base), true),
            (
                "friction",
                &ta.friction,
                back(&tb.friction, torque_base),
                true,
            ),
            ("load", &ta.load, back(&tb.load, torque_base), true),
        ] {
            let err = crate::max_diff(x, &y);
            let scale = if rated { peak(x).max(1.0) } else { peak(x) };
            assert!(
                err <= 1e-12 * scale,
                "{}: {name} differs by {err:e} (peak {:e})",
                a.run.structure,
                peak(x)
            );
        }
        // The metrics are computed on the converted trace: an error metric scales with its unit.
        let (ia, ib) = (a.metrics.iae, b.metrics.iae);
        let k = position_ref;
        assert!((ib / k - ia).abs() <= 1e-9 * ia.abs(), "iae {ia} vs {ib}");
        let (ra, rb) = (a.metrics.torque_ref_rms, b.metrics.torque_ref_rms);
        assert!((rb / torque_base - ra).abs() <= 1e-9 * ra.abs());
    }
}

const STRUCTURES: &str = r#"
[[structure]]
name = "A"
kind = "standard"
[[structure]]
name = "B"
kind = "acceleration-feedback"
estimator = "observer"
[[structure]]
name = "C"
kind = "disturbance-observer"
"#;

/// Position step against Karnopp friction with a load step, an encoder and a torque limit:
/// per-unit `TM = 0.1 s`, `TB = 0.02 s`.
#[test]
fn position_mode_per_unit_rotary_and_linear_agree() {
    let pu = format!(
        r#"
name = "pu"
duration = 0.3
[drive]
tm = 0.1
tb = 0.02
torque_limit = 1.5
encoder_resolution = 1e-5
[friction]
model = "stribeck"
static = 0.1
coulomb = 0.07
viscous = 0.01
stribeck_speed = 0.001
[reference]
amplitude = 0.002
[load]
amplitude = 0.03
start = 0.15
[cogging]
amplitude = 0.005
periods = 36
{STRUCTURES}"#
    );
    let pu = run(&pu);
    // Rotary, rev and rpm: rated 3000 rpm (TB = 60/3000 = 0.02 s), rated torque 1.7 N m,
    // J = TM Mn / wn with wn = 100 pi rad/s.
    let (n, mn) = (3000.0, 1.7);
    let j = 0.1 * mn / (n * std::f64::consts::TAU / 60.0);
    let rotary = format!(
        r#"
name = "rotary"
duration = 0.3
[units]
system = "rotary"
position = "rev"
speed = "rpm"
[drive]
inertia = {j:e}
rated_torque = {mn}
rated_speed = {n}
torque_limit = {tl:e}
encoder_resolution = 1e-5
[friction]
model = "stribeck"
static = {ms:e}
coulomb = {mc:e}
viscous = {kv:e}
stribeck_speed = {ws:e}
[reference]
amplitude = 0.002
[load]
amplitude = {ml:e}
start = 0.15
[cogging]
amplitude = {mg:e}
periods = 36
{STRUCTURES}"#,
        tl = 1.5 * mn,
        ms = 0.1 * mn,
        mc = 0.07 * mn,
        kv = 0.01 * mn / n,
        ws = 0.001 * n,
        ml = 0.03 * mn,
        mg = 0.005 * mn,
    );
    assert_same(&pu, &run(&rotary), n, mn);
    // Linear: rated 0.5 m/s, so one position unit (1 m) takes TB = 2 s at rated speed: scale the
    // per-unit drive to TB = 2 for this one (the same drive with a different position base).
    let pu2 = run(&format!(
        r#"
name = "pu2"
duration = 0.3
[drive]
tm = 0.1
tb = 2.0
torque_limit = 1.5
encoder_resolution = 1e-5
[friction]
model = "karnopp"
static = 0.1
coulomb = 0.07
viscous = 0.01
[reference]
amplitude = 0.002
[load]
amplitude = 0.03
start = 0.15
{STRUCTURES}"#
    ));
    let (v, f) = (0.5, 80.0);
    let linear = format!(
        r#"
name = "linear"
duration = 0.3
[units]
system = "linear"
[drive]
mass = {m:e}
rated_force = {f}
rated_speed = {v}
force_limit = {fl:e}
encoder_resolution = 1e-5
[friction]
model = "karnopp"
static = {ms:e}
coulomb = {mc:e}
viscous = {kv:e}
[reference]
amplitude = 0.002
[load]
amplitude = {ml:e}
start = 0.15
{STRUCTURES}"#,
        m = 0.1 * f / v,
        fl = 1.5 * f,
        ms = 0.1 * f,
        mc = 0.07 * f,
        kv = 0.01 * f / v,
        ml = 0.03 * f,
    );
    assert_same(&pu2, &run(&linear), v, f);
}

/// The per-unit LuGre speed-mode scenario with base time `tb`.
fn lugre_per_unit(tb: f64) -> String {
    format!(
        r#"
name = "pu"
duration = 0.4
[drive]
tm = 0.1
tb = {tb:e}
[friction]
model = "lugre"
static = 0.1
coulomb = 0.07
stribeck_speed = 0.001
sigma0 = 1e5
sigma1 = 150
sigma2 = 0.01
[reference]
mode = "speed"
shape = "sine"
amplitude = 0.02
frequency = 4
[metrics]
stick_speed = 1e-4
{STRUCTURES}"#
    )
}

/// Speed mode with LuGre friction (its `sigma` coefficients scale as torque per speed) and a sine
/// speed reference through zero: per-unit against rotary rad, rad/s and against linear.
#[test]
fn speed_mode_lugre_per_unit_rotary_and_linear_agree() {
    let pu = run(&lugre_per_unit(0.005));
    // rad/s with rated 200 rad/s: TB = 1/200 = 0.005 s; rated torque 3 N m.
    let (w, mn) = (200.0, 3.0);
    let k = mn / w;
    let rotary = format!(
        r#"
name = "rotary"
duration = 0.4
[units]
system = "rotary"
[drive]
inertia = {j:e}
rated_torque = {mn}
rated_speed = {w}
[friction]
model = "lugre"
static = {ms:e}
coulomb = {mc:e}
stribeck_speed = {ws:e}
sigma0 = {s0:e}
sigma1 = {s1:e}
sigma2 = {s2:e}
[reference]
mode = "speed"
shape = "sine"
amplitude = {a:e}
frequency = 4
[metrics]
stick_speed = {st:e}
{STRUCTURES}"#,
        j = 0.1 * mn / w,
        ms = 0.1 * mn,
        mc = 0.07 * mn,
        ws = 0.001 * w,
        s0 = 1e5 * k,
        s1 = 150.0 * k,
        s2 = 0.01 * k,
        a = 0.02 * w,
        st = 1e-4 * w,
    );
    assert_same(&pu, &run(&rotary), w, mn);
    // Linear, rated 1/0.005 = 200 m/s would be odd; the same TB with 0.2 m/s needs a 1 mm
    // position unit, which SI does not have: compare against per-unit TB = 1 / 0.2 = 5 s instead.
    let pu5 = run(&lugre_per_unit(5.0));
    let (v, f) = (0.2, 120.0);
    let k = f / v;
    let linear = format!(
        r#"
name = "linear"
duration = 0.4
[units]
system = "linear"
[drive]
mass = {m:e}
rated_force = {f}
rated_speed = {v}
[friction]
model = "lugre"
static = {ms:e}
coulomb = {mc:e}
stribeck_speed = {ws:e}
sigma0 = {s0:e}
sigma1 = {s1:e}
sigma2 = {s2:e}
[reference]
mode = "speed"
shape = "sine"
amplitude = {a:e}
frequency = 4
[metrics]
stick_speed = {st:e}
{STRUCTURES}"#,
        m = 0.1 * f / v,
        ms = 0.1 * f,
        mc = 0.07 * f,
        ws = 0.001 * v,
        s0 = 1e5 * k,
        s1 = 150.0 * k,
        s2 = 0.01 * k,
        a = 0.02 * v,
        st = 1e-4 * v,
    );
    assert_same(&pu5, &run(&linear), v, f);
}

/// The exact discrete design of an SI scenario is the per-unit one, with its gains reported in the
/// file's units: `Ka = Ka_pu / TB` (1/s), `Kw = Kw_pu Mn / wn`, `TI = TI_pu wn / Mn`.
#[test]
fn design_gains_are_reported_in_the_files_units() {
    let pu = parse(
        "pu",
        "name = \"pu\"\nduration = 0.1\n[drive]\ntm = 0.1\ntb = 0.02\n[reference]\namplitude = 0.01\n",
        None,
    )
    .unwrap();
    let si = parse(
        "si",
        &format!(
            "name = \"si\"\nduration = 0.1\n[units]\nsystem = \"rotary\"\nposition = \"rev\"\nspeed = \"rpm\"\n\
             [drive]\ninertia = {:e}\nrated_torque = 2.0\nrated_speed = 3000\n[reference]\namplitude = 0.01\n",
            0.1 * 2.0 / (100.0 * std::f64::consts::PI)
        ),
        None,
    )
    .unwrap();
    for i in 0..pu.structures.len() {
        let (a, b) = (pu.design(i).unwrap(), si.design(i).unwrap());
        let ja = stiction_workbench::export::design_json("x", &a, &pu.units);
        let jb = stiction_workbench::export::design_json("x", &b, &si.units);
        let g = |j: &serde_json::Value, k: &str| j[k].as_f64().unwrap();
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs());
        assert!(close(g(&jb, "ka"), g(&ja, "ka") / 0.02));
        assert!(close(g(&jb, "kw"), g(&ja, "kw") * 2.0 / 3000.0));
        assert!(close(g(&jb, "ti"), g(&ja, "ti") * 3000.0 / 2.0));
        assert!(close(g(&jb, "te"), g(&ja, "te")));
        assert_eq!(jb["units"]["kw"], "N m/(rpm)");
        assert!(ja.get("units").is_none());
    }
}

/// Keys of another unit system, or of the per-unit form, are refused with the key named.
#[test]
fn mixed_unit_systems_are_refused() {
    let base = "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n";
    let cases = [
        (
            "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_torque = 1\nrated_speed = 100\nmass = 1\n",
            "drive.mass does not apply to units.system = \"rotary\"",
        ),
        (
            "[units]\nsystem = \"linear\"\n[drive]\nmass = 1\nrated_force = 10\nrated_speed = 1\ninertia = 0.1\n",
            "drive.inertia does not apply to units.system = \"linear\"",
        ),
        (
            "[units]\nsystem = \"linear\"\n[drive]\nmass = 1\nrated_force = 10\nrated_speed = 1\ntm = 0.1\n",
            "drive.tm does not apply to units.system = \"linear\"",
        ),
        (
            "[drive]\nforce_limit = 3\n",
            "drive.force_limit does not apply to a per-unit scenario",
        ),
        (
            "[units]\nsystem = \"linear\"\nposition = \"rev\"\n[drive]\nmass = 1\nrated_force = 10\nrated_speed = 1\n",
            "units.position must be one of m, got \"rev\"",
        ),
        (
            "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_speed = 100\n",
            "drive.rated_torque is required for units.system = \"rotary\"",
        ),
        ("[units]\nsystem = \"rotory\"\n", "did you mean \"rotary\""),
        (
            "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_torque = 2\nrated_speed = 100\ntorque_limit = -4\n",
            "drive.torque_limit must be > 0 (N m), got -4",
        ),
    ];
    for (extra, want) in cases {
        let src = format!("{base}{extra}");
        let e = parse("f", &src, None).unwrap_err().to_string();
        assert!(e.contains(want), "{extra}\n-> {e}\nwant: {want}");
    }
    // A validation error after conversion still shows the file's value (N m, not per-unit).
    let src = format!(
        "{base}[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_torque = 2\nrated_speed = 100\n\
         [friction]\nstatic = 0.1\ncoulomb = 0.3\n"
    );
    let e = parse("f", &src, None).unwrap_err().to_string();
    assert!(
        e.contains("friction.static must be >= friction.coulomb (0.3), got 0.1"),
        "{e}"
    );
}
