//! Identification and replay on records synthesized by the engine from known parameters: the
//! scenario path (a scenario file with the drive's own controller, encoder quantum and noise)
//! writes the record, the experiment path reads it back, identifies and replays it.

use std::path::{Path, PathBuf};

use stiction_workbench::StructureResult;
use stiction_workbench::experiment::Experiment;
use stiction_workbench::export::write_record_csv;
use stiction_workbench::identified::{IdentifiedFriction, IdentifiedModel};
use stiction_workbench::identify::{Identification, identify};
use stiction_workbench::input::{load_experiment, load_model, parse, parse_model};
use stiction_workbench::replay::replay;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/axis")
}

/// Runs structure `i` of the scenario `src` (table files relative to the example folder) and
/// writes its record to `dir/name.csv`.
fn synthesize(src: &str, dir: &Path, name: &str) {
    let sc = parse("synthetic", src, Some(&examples())).unwrap_or_else(|e| panic!("{e}"));
    for i in 0..sc.structures.len() {
        let run = sc.run(i).unwrap();
        let metrics = sc.metrics(&run.trace);
        let r = StructureResult { run, metrics };
        let mut f = std::fs::File::create(dir.join(format!("{name}{i}.csv"))).unwrap();
        write_record_csv(&mut f, &sc, i, &r).unwrap();
    }
}

fn experiment(dir: &Path, name: &str, body: &str) -> Experiment {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, body).unwrap();
    load_experiment(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn value(id: &Identification, method: usize, name: &str) -> (f64, f64) {
    let p = id.methods[method]
        .parameters
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no parameter {name}"));
    (p.value, p.std.unwrap())
}

/// A linear axis at 1 kHz under P position / P speed with a 2-tap FIR filter, +-10 V at 20 N/V,
/// 1 um encoder with 0.2 um noise, Coulomb + viscous friction and a 1.5 N offset.
const LINEAR: &str = r#"
name = "linear P/P"
duration = 25.0
[units]
system = "linear"
[drive]
mass = 8.0
rated_force = 200.0
rated_speed = 0.2
tei = 0.0001
sample_time = 0.001
encoder_resolution = 1e-6
noise = 2e-7
seed = 11
[friction]
model = "coulomb"
coulomb = 18.0
viscous = 60.0
[load]
shape = "constant"
value = 1.5
[reference]
shape = "table"
file = "reference.csv"
[[structure]]
name = "pp"
kind = "standard"
speed_controller = "p"
ka = 40.0
kw = 60.0
speed_filter = [0.5, 0.5]
output_gain = 20.0
output_limit = 10.0
"#;

const LINEAR_EXPERIMENT: &str = r#"
name = "linear P/P"
[record]
file = "pp0.csv"
time = "t"
position = "position"
reference = "reference"
control = "control"
[axis]
kind = "linear"
encoder_resolution = 1e-6
tei = 0.0001
[controller]
speed_controller = "p"
ka = 40.0
kw = 60.0
speed_filter = [0.5, 0.5]
output_gain = 20.0
output_limit = 10.0
[identify]
method = "idim-ls"
friction = "coulomb"
"#;

/// Every parameter within three of its own standard deviations of the truth.
fn assert_within_3_std(id: &Identification, truth: &[(&str, f64)]) {
    for (name, t) in truth {
        let (v, s) = value(id, 0, name);
        assert!(
            (v - t).abs() <= 3.0 * s,
            "{name}: {v} +- {s} vs true {t} ({} std)",
            (v - t).abs() / s
        );
        assert!(s < 0.05 * t.abs().max(1.0), "{name}: std {s} too large");
    }
}

#[test]
fn idim_ls_recovers_a_linear_axis_under_p_position_p_speed_with_fir() {
    let dir = tempfile::tempdir().unwrap();
    synthesize(LINEAR, dir.path(), "pp");
    let exp = experiment(dir.path(), "pp", LINEAR_EXPERIMENT);
    let id = identify(&exp, None).unwrap();
    assert_within_3_std(
        &id,
        &[
            ("mass", 8.0),
            ("viscous", 60.0),
            ("coulomb", 18.0),
            ("offset", 1.5),
        ],
    );
    assert!(id.methods[0].condition_number.unwrap() < 100.0);
}

#[test]
fn idim_ls_recovers_a_rotary_axis_under_the_papers_cascade() {
    // Bases of 1 rad/s and 1 N m: the per-unit design is the SI one. Structure A at its default
    // design (Table I, i-p); its gains go into the experiment as the drive's controller.
    let scenario = r#"
name = "rotary A"
duration = 25.0
[units]
system = "rotary"
[drive]
inertia = 0.1
rated_torque = 1.0
rated_speed = 1.0
tei = 0.0001
sample_time = 0.001
encoder_resolution = 1e-5
noise = 2e-6
seed = 3
[friction]
model = "coulomb"
coulomb = 0.07
viscous = 0.01
[load]
shape = "constant"
value = 0.02
[reference]
shape = "table"
file = "reference.csv"
[[structure]]
name = "A"
kind = "standard"
"#;
    let sc = parse("a", scenario, Some(&examples())).unwrap();
    let d = sc.design(0).unwrap();
    let g = stiction_workbench::export::design_json("A", &d, &sc.units);
    let gain = |k: &str| g[k].as_f64().unwrap();
    let dir = tempfile::tempdir().unwrap();
    synthesize(scenario, dir.path(), "a");
    let exp = experiment(
        dir.path(),
        "a",
        &format!(
            r#"
name = "rotary A"
[record]
file = "a0.csv"
time = "t"
position = "position"
reference = "reference"
control = "control"
[axis]
kind = "rotary"
encoder_resolution = 1e-5
tei = 0.0001
[controller]
speed_controller = "i-p"
ka = {}
kw = {}
ti = {}
output_gain = 1.0
[identify]
friction = "coulomb"
"#,
            gain("ka"),
            gain("kw"),
            gain("ti")
        ),
    );
    let id = identify(&exp, None).unwrap();
    assert_within_3_std(
        &id,
        &[
            ("inertia", 0.1),
            ("viscous", 0.01),
            ("coulomb", 0.07),
            ("offset", 0.02),
        ],
    );
}

/// The example axis (Stribeck friction) without noise: the record of `lab.toml`'s drive.
fn stribeck_scenario(noise: bool) -> String {
    let lab = std::fs::read_to_string(examples().join("lab.toml")).unwrap();
    if noise {
        lab
    } else {
        lab.replace("noise = 2e-7           # m\nseed = 7\n", "")
    }
}

fn stribeck_experiment(file: &str, injected: bool) -> String {
    format!(
        r#"
name = "example axis"
[record]
file = "{file}"
time = "t"
position = "position"
reference = "reference"
control = "control"
{}
[axis]
kind = "linear"
encoder_resolution = 1e-6
tei = 0.0005
[controller]
sample_time = 0.001
speed_controller = "p"
ka = 40.0
kw = 60.0
speed_filter = [0.5, 0.5]
output_gain = 20.0
output_limit = 10.0
[identify]
method = ["idim-ls", "static-map", "output-error"]
friction = "stribeck"
"#,
        if injected {
            "injected = \"injected\""
        } else {
            ""
        }
    )
}

#[test]
fn replaying_a_synthetic_record_with_the_true_model_reproduces_it() {
    // Both runs of the example, the second with test pulses injected; the true model without
    // noise (the record has none either): the replay is the same computation on data that went
    // through the record's CSV, the experiment's units and the model file. 1e-9 relative: the
    // control column is written back from the trace's force unit (one rounding).
    let dir = tempfile::tempdir().unwrap();
    synthesize(&stribeck_scenario(false), dir.path(), "run");
    let model = load_model(&examples().join("true-model.toml")).unwrap();
    for (i, injected) in [(0, false), (1, true)] {
        let exp = experiment(
            dir.path(),
            &format!("e{i}"),
            &stribeck_experiment(&format!("run{i}.csv"), injected),
        );
        let r = replay(&exp, &model).unwrap();
        let e = r.errors;
        for (what, v) in [
            ("position", e.position_error_percent),
            ("speed", e.speed_error_percent),
            ("control", e.control_error_percent),
        ] {
            assert!(v <= 1e-7, "run {i}: {what} error {v} % > 1e-9 relative");
        }
        let q = exp.position();
        let scale = super::max_abs(q);
        assert!(super::max_diff(q, &r.position) <= 1e-9 * scale);
        let u = exp.control();
        assert!(super::max_diff(u, &r.control) <= 1e-9 * super::max_abs(u));
    }
}

#[test]
fn output_error_recovers_the_stribeck_parameters() {
    let dir = tempfile::tempdir().unwrap();
    synthesize(&stribeck_scenario(true), dir.path(), "run");
    let exp = experiment(dir.path(), "e", &stribeck_experiment("run0.csv", false));
    let id = identify(&exp, None).unwrap();
    let oe = id.methods.last().unwrap();
    assert_eq!(oe.method.name(), "output-error");
    assert!(oe.simulations.unwrap() <= 200);
    let get = |n: &str| oe.parameters.iter().find(|p| p.name == n).unwrap().value;
    for (name, truth, tol) in [
        ("static", 25.0, 0.02),
        ("coulomb", 18.0, 0.02),
        ("viscous", 60.0, 0.02),
        ("stribeck_speed", 0.002, 0.10),
        ("exponent", 2.0, 0.15),
        ("mass", 8.0, 0.01),
    ] {
        let v = get(name);
        assert!(
            ((v - truth) / truth).abs() <= tol,
            "{name}: {v} vs true {truth} (tolerance {} %)",
            100.0 * tol
        );
    }
    assert!(oe.replay.errors.control_error_percent < 5.0);
}

#[test]
fn the_model_file_reads_back_as_the_model_it_was_written_from() {
    for friction in [
        IdentifiedFriction::Coulomb {
            coulomb: 18.25,
            viscous: 61.5,
        },
        IdentifiedFriction::Stribeck {
            static_level: 24.9,
            coulomb: 18.1,
            viscous: 59.7,
            stribeck_speed: 0.00213,
            exponent: 1.87,
        },
        IdentifiedFriction::LuGre {
            static_level: 24.9,
            coulomb: 18.1,
            stribeck_speed: 0.00213,
            exponent: 1.87,
            sigma0: 2.1e6,
            sigma1: 8.1e3,
            sigma2: 59.7,
        },
    ] {
        let m = IdentifiedModel {
            name: "axis \"1\"".into(),
            description: "from a record".into(),
            system: stiction_workbench::UnitSystem::Linear,
            inertia: 8.03,
            friction,
            offset: -1.45,
            rated_speed: 0.21,
            rated_torque: 200.0,
            tei: 5e-4,
            sample_time: 1e-3,
            encoder_resolution: Some(1e-6),
            notes: vec!["a note".into()],
        };
        let text = m.to_toml();
        let read = parse_model("model.toml", &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let direct = m.drive_model();
        assert_eq!(read.units, direct.units);
        assert_eq!(read.encoder_quantum, direct.encoder_quantum);
        assert_eq!(read.plant.tb, direct.plant.tb);
        assert!((read.plant.tm - direct.plant.tm).abs() <= 1e-15 * direct.plant.tm);
        assert_eq!(read.plant.load, direct.plant.load);
        assert_eq!(
            format!("{:?}", read.friction),
            format!("{:?}", direct.friction)
        );
    }
}

#[test]
fn the_asymmetric_model_sees_the_offset_in_its_coulomb_levels() {
    // The drive of LINEAR: Coulomb 18 N both ways and a 1.5 N offset. Without an offset column
    // the asymmetric model takes it into its Coulomb levels: 19.5 N forward, 16.5 N backward;
    // the model file holds their mean and half difference again.
    let dir = tempfile::tempdir().unwrap();
    synthesize(LINEAR, dir.path(), "pp");
    let exp = experiment(
        dir.path(),
        "pp",
        &LINEAR_EXPERIMENT.replace("friction = \"coulomb\"", "friction = \"asymmetric\""),
    );
    let id = identify(&exp, None).unwrap();
    assert_within_3_std(
        &id,
        &[
            ("mass", 8.0),
            ("viscous_positive", 60.0),
            ("coulomb_positive", 19.5),
            ("viscous_negative", 60.0),
            ("coulomb_negative", 16.5),
        ],
    );
    let m = &id.chosen().model;
    assert!((m.offset - 1.5).abs() < 0.01, "{}", m.offset);
    match m.friction {
        IdentifiedFriction::Coulomb { coulomb, viscous } => {
            assert!((coulomb - 18.0).abs() < 0.02 && (viscous - 60.0).abs() < 0.2);
        }
        f => panic!("{f:?}"),
    }
    assert!(m.to_toml().contains("viscous"));
}

#[test]
fn output_error_fits_lugre_friction() {
    // The example drive with LuGre friction (the Stribeck curve of lab.toml, bristles of
    // sigma0 = 2e6 N/m and sigma1 = 8e3 N s/m). The curve's levels come back within 5 % (seen:
    // 3.5 % on the static level), the mass within 2 %; the bristle parameters, which act over
    // about 10 um of pre-sliding (seen within 25 %), within a factor of two: a 1 um encoder
    // barely resolves them. The fit must not make the replay worse than IDIM-LS does.
    let lab = std::fs::read_to_string(examples().join("lab.toml"))
        .unwrap()
        .replace("model = \"stribeck\"", "model = \"lugre\"")
        .replace(
            "viscous = 60.0         # N per m/s",
            "sigma2 = 60.0\nsigma0 = 2e6\nsigma1 = 8e3",
        );
    let dir = tempfile::tempdir().unwrap();
    synthesize(&lab, dir.path(), "run");
    let exp = experiment(
        dir.path(),
        "e",
        &stribeck_experiment("run0.csv", false)
            .replace("friction = \"stribeck\"", "friction = \"lugre\""),
    );
    let id = identify(&exp, None).unwrap();
    let oe = id.methods.last().unwrap();
    let get = |n: &str| oe.parameters.iter().find(|p| p.name == n).unwrap().value;
    for (name, truth, tol) in [
        ("static", 25.0, 0.05),
        ("coulomb", 18.0, 0.05),
        ("sigma2", 60.0, 0.05),
        ("mass", 8.0, 0.02),
    ] {
        let v = get(name);
        assert!(((v - truth) / truth).abs() <= tol, "{name}: {v} vs {truth}");
    }
    for (name, truth) in [("sigma0", 2e6), ("sigma1", 8e3)] {
        let v = get(name);
        assert!(v > 0.5 * truth && v < 2.0 * truth, "{name}: {v} vs {truth}");
    }
    assert!(
        oe.replay.errors.control_error_percent <= id.methods[0].replay.errors.control_error_percent
    );
}

#[test]
fn a_speed_mode_record_replays_with_its_pi_speed_controller() {
    // No position loop: the record's reference is a speed (m/s), the drive a PI speed controller
    // (kw in V per m/s, ti with the integral gain 1/ti in V per m/s per s).
    let scenario = r#"
name = "speed mode"
duration = 4.0
[units]
system = "linear"
[drive]
mass = 8.0
rated_force = 200.0
rated_speed = 0.2
tei = 0.0005
sample_time = 0.001
encoder_resolution = 1e-6
[friction]
model = "stribeck"
static = 25.0
coulomb = 18.0
viscous = 60.0
stribeck_speed = 0.002
exponent = 2.0
[load]
shape = "constant"
value = 1.5
[reference]
mode = "speed"
shape = "sine"
amplitude = 0.02
frequency = 0.5
[[structure]]
name = "pi"
kind = "standard"
speed_controller = "pi"
kw = 60.0
ti = 0.5
output_gain = 20.0
output_limit = 10.0
"#;
    let dir = tempfile::tempdir().unwrap();
    synthesize(scenario, dir.path(), "s");
    let exp = experiment(
        dir.path(),
        "s",
        r#"
name = "speed mode"
[record]
file = "s0.csv"
time = "t"
position = "position"
reference = "reference"
reference_kind = "speed"
control = "control"
[axis]
kind = "linear"
tei = 0.0005
[controller]
speed_controller = "pi"
kw = 60.0
ti = 0.5
output_gain = 20.0
output_limit = 10.0
"#,
    );
    let model = load_model(&examples().join("true-model.toml")).unwrap();
    let r = replay(&exp, &model).unwrap();
    let q = exp.position();
    assert!(super::max_diff(q, &r.position) <= 1e-9 * super::max_abs(q));
    let u = exp.control();
    assert!(super::max_diff(u, &r.control) <= 1e-9 * super::max_abs(u));
}

#[test]
fn a_record_in_millimetres_replays_as_the_same_record_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    synthesize(&stribeck_scenario(false), dir.path(), "run");
    // run0.csv with its position and reference columns in mm.
    let text = std::fs::read_to_string(dir.path().join("run0.csv")).unwrap();
    let mut lines = text.lines();
    let mut mm = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        for i in [1, 2] {
            f[i] = format!("{:?}", 1e3 * f[i].parse::<f64>().unwrap());
        }
        mm.push_str(&f.join(","));
        mm.push('\n');
    }
    std::fs::write(dir.path().join("mm.csv"), mm).unwrap();
    let model = load_model(&examples().join("true-model.toml")).unwrap();
    let m = replay(
        &experiment(dir.path(), "m", &stribeck_experiment("run0.csv", false)),
        &model,
    )
    .unwrap();
    let exp_mm = experiment(
        dir.path(),
        "mm",
        &stribeck_experiment("mm.csv", false).replace(
            "control = \"control\"",
            "control = \"control\"\nposition_scale = 1e-3\nreference_scale = 1e-3",
        ),
    );
    let mm = replay(&exp_mm, &model).unwrap();
    assert!(super::max_diff(&m.position, &mm.position) <= 1e-12);
    assert!(super::max_diff(&m.control, &mm.control) <= 1e-9 * super::max_abs(&m.control));
    assert!((m.errors.control_error_percent - mm.errors.control_error_percent).abs() < 1e-6);
}
