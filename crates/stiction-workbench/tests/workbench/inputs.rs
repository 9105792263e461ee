//! Every bad input is found before any run starts, whatever the order of structures and
//! scenarios: names are checked like keys (a slug, a length cap, unique file names), every
//! structure of every scenario is designed before the first run, and a run fails only by
//! diverging (a run that goes non-finite or a metric that overflows is a failed run, never an
//! output).

use std::path::Path;

use stiction_sim::Signal;
use stiction_workbench::scenario::default_step;
use stiction_workbench::{Failure, Scenario, parse, prepare, run_all};

const STEP: &str = "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n";

fn refused(src: &str) -> String {
    match parse("f", src, None) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

fn structure(name: &str) -> String {
    format!("[[structure]]\nname = \"{name}\"\nkind = \"standard\"\n")
}

#[test]
fn names_are_checked_like_keys() {
    for name in ["名前", "-", "//"] {
        let e = refused(&STEP.replace("name = \"x\"", &format!("name = \"{name}\"")));
        assert!(
            e.contains(&format!(
                "name must be a name with an ASCII letter or digit (its letters and digits give \
                 the scenario's file names, e.g. its SVG), got \"{name}\""
            )),
            "{e}"
        );
        let e = refused(&format!("{STEP}{}", structure(name)));
        assert!(
            e.contains("structure[1].name must be a name with an ASCII letter or digit"),
            "{e}"
        );
    }
    // At most 64 characters: a 300-character name is refused at input, not when its file is
    // written after every run.
    let long = "s".repeat(300);
    let e = refused(&format!("{STEP}{}", structure(&long)));
    assert!(
        e.contains(
            "structure[1].name must be at most 64 characters (it gives the structure's CSV file \
             name), got a name of 300 characters"
        ),
        "{e}"
    );
    let e = refused(&STEP.replace("name = \"x\"", &format!("name = \"{}\"", "n".repeat(65))));
    assert!(e.contains("name must be at most 64 characters"), "{e}");
    parse(
        "f",
        &format!(
            "{}{}",
            STEP.replace("name = \"x\"", &format!("name = \"{}\"", "n".repeat(64))),
            structure(&"s".repeat(64))
        ),
        None,
    )
    .unwrap();
    // Unique slugs within a scenario: `B obs` and `b-obs` would write the same CSV file.
    let e = refused(&format!(
        "{STEP}{}{}",
        structure("B obs"),
        structure("b-obs")
    ));
    assert!(
        e.contains("structure[2].name must be distinct from the other names after slugging"),
        "{e}"
    );
    // Unique slugs across the scenarios of one comparison (their SVG files).
    let a = parse(
        "a",
        &STEP.replace("name = \"x\"", "name = \"Step 1\""),
        None,
    )
    .unwrap();
    let b = parse(
        "b",
        &STEP.replace("name = \"x\"", "name = \"step-1\""),
        None,
    )
    .unwrap();
    match prepare(vec![a, b]) {
        Err(Failure::Input(e)) => assert!(
            e.contains("scenarios \"Step 1\" and \"step-1\" have the same file name step-1.svg"),
            "{e}"
        ),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    }
}

/// A load table that reverses a load above the breakaway torque every 0.1 us: every structure's
/// run fails (more than 1000 stick-slip switches within one sample) although every value is in
/// its range.
fn failing_load(dir: &Path) -> String {
    let rows: String = (0..3000)
        .map(|i| {
            format!(
                "{:e},{}\n",
                i as f64 * 1e-7,
                if i % 2 == 0 { -0.5 } else { 0.5 }
            )
        })
        .collect();
    std::fs::write(dir.join("load.csv"), rows).unwrap();
    "[load]\nshape = \"table\"\nfile = \"load.csv\"\n".to_string()
}

/// Structure B with the ideal estimator and a `te` that needs `Km < 0`: impossible to design.
const IMPOSSIBLE: &str = "[[structure]]\nname = \"B\"\nkind = \"acceleration-feedback\"\nestimator = \"ideal\"\nte = 0.1\n";

fn code(r: Result<Vec<stiction_workbench::ScenarioResult>, Failure>) -> (i32, String) {
    match r {
        Ok(_) => (0, String::new()),
        Err(f) => (f.code(), f.to_string()),
    }
}

#[test]
fn an_impossible_design_is_bad_input_whatever_the_order() {
    let dir = tempfile::tempdir().unwrap();
    let load = failing_load(dir.path());
    let sc = |body: &str| -> Scenario {
        parse("f", &format!("{STEP}{load}{body}"), Some(dir.path())).unwrap()
    };
    // The run of A alone fails: exit 1.
    let (c, e) = code(run_all(vec![sc(&structure("A"))]));
    assert_eq!(c, 1, "{e}");
    assert!(
        e.contains("structure \"A\": run failed: more than 1000 friction mode switches"),
        "{e}"
    );
    // With an impossible design beside it, in either order, the input is bad: exit 2, before any
    // run.
    for body in [
        format!("{}{IMPOSSIBLE}", structure("A")),
        format!("{IMPOSSIBLE}{}", structure("A")),
    ] {
        let (c, e) = code(run_all(vec![sc(&body)]));
        assert_eq!(c, 2, "{e}");
        assert!(e.contains("structure \"B\": design impossible"), "{e}");
    }
    // The same across scenarios.
    let good = parse(
        "g",
        &format!("{STEP}{IMPOSSIBLE}").replace("name = \"x\"", "name = \"y\""),
        None,
    )
    .unwrap();
    for order in [false, true] {
        let (a, b) = (sc(&structure("A")), good.clone());
        let v = if order { vec![b, a] } else { vec![a, b] };
        let (c, e) = code(run_all(v));
        assert_eq!(c, 2, "{e}");
    }
}

/// Explicit gains with an unstable exact loop: bad input before any run, even beside a structure
/// whose run fails.
#[test]
fn unstable_explicit_gains_are_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let load = failing_load(dir.path());
    let unstable =
        "[[structure]]\nname = \"U\"\nkind = \"standard\"\nti = 1e-5\nkw = 33\nka = 60\n";
    for body in [
        format!("{}{unstable}", structure("A")),
        format!("{unstable}{}", structure("A")),
    ] {
        let sc = parse("f", &format!("{STEP}{load}{body}"), Some(dir.path())).unwrap();
        let (c, e) = code(run_all(vec![sc]));
        assert_eq!(c, 2, "{e}");
        assert!(
            e.contains("structure \"U\": the explicit gains give an unstable exact"),
            "{e}"
        );
    }
}

/// An overflowing ISE (a constant reference of 1e160 with a torque limit), built
/// directly (the file format refuses the value): a failed run naming the metric and the
/// structure, never `inf` in an output.
#[test]
fn an_overflowing_metric_is_a_failed_run() {
    let mut sc = default_step(0.0);
    sc.duration = 0.2;
    sc.window_start = 0.1;
    sc.reference = Signal::Constant(1e160);
    sc.plant.torque_limit = Some(1.0);
    sc.structures.truncate(1);
    sc.structures[0].request.output_limit = Some(1.0);
    sc.validate().unwrap();
    match run_all(vec![sc]) {
        Err(Failure::Run(e)) => assert_eq!(
            e,
            "scenario \"default drive, small position step\": structure \"A\": run failed: the \
             metric ise is not finite (it overflowed); the run's errors are too large to sum"
        ),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a non-finite metric reached the results"),
    }
}

fn refused_json(src: &str) -> String {
    match stiction_workbench::parse_as(stiction_workbench::Format::Json, "f.json", src, None) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

/// A string where a number belongs: the key, the type, the unit, and how to write it; in TOML
/// and in JSON, for time, torque and integer keys.
#[test]
fn a_string_for_a_number_names_the_key_the_type_and_the_unit() {
    let e = refused(&format!("{STEP}[drive]\nsample_time = \"2ms\"\n"));
    assert_eq!(
        e,
        "f at line 6, column 15: drive.sample_time must be a number in s, got the string \"2ms\"; \
         write 0.002 for 2ms"
    );
    let e = refused_json(
        r#"{"name": "x", "duration": 0.1, "reference": {"amplitude": 0.001},
            "drive": {"sample_time": "2ms"}}"#,
    );
    assert!(e.starts_with("f.json at line 2, column"), "{e}");
    assert!(
        e.ends_with(
            "drive.sample_time must be a number in s, got the string \"2ms\"; write 0.002 for 2ms"
        ),
        "{e}"
    );
    // The unit follows the file's units; a number in quotes is written without them.
    let si = "[units]\nsystem = \"rotary\"\nspeed = \"rpm\"\n[drive]\ninertia = 1e-4\n\
              rated_torque = 1.0\nrated_speed = 3000.0\n";
    let e = refused(&format!("{STEP}{si}[friction]\ncoulomb = \"0.05 N m\"\n"));
    assert!(
        e.ends_with("friction.coulomb must be a number in N m, got the string \"0.05 N m\"; write 0.05 (the unit N m is implied)"),
        "{e}"
    );
    let e = refused(&format!("{STEP}[friction]\nviscous = \"0.01\"\n"));
    assert!(
        e.ends_with("friction.viscous must be a number in p.u. torque per p.u. speed, got the string \"0.01\"; write the number without quotes: 0.01"),
        "{e}"
    );
    let e = refused(&format!(
        "{STEP}{}tf = \"fast\"\n",
        structure("C").replace("standard", "disturbance-observer")
    ));
    assert!(
        e.ends_with("structure[1].tf must be a number in s, got the string \"fast\""),
        "{e}"
    );
    // Other types: an integer, a boolean, a string, a table.
    let e = refused(&format!("{STEP}[drive]\nnoise = 1e-6\nseed = -3\n"));
    assert!(
        e.ends_with("drive.seed must be a whole number >= 0 (no unit), got the integer -3"),
        "{e}"
    );
    let e = refused(&format!("{STEP}[drive]\ncomputation_delay = 1\n"));
    assert!(
        e.ends_with("drive.computation_delay must be true or false, got the integer 1"),
        "{e}"
    );
    let e = refused(&format!(
        "{STEP}[[structure]]\nname = 3\nkind = \"standard\"\n"
    ));
    assert!(
        e.ends_with("structure[1].name must be a string in quotes, got the integer 3"),
        "{e}"
    );
    let e = refused(&STEP.replace("duration = 0.1", "duration = 0.1\ndrive = 3"));
    assert!(
        e.ends_with("drive must be a table, got the integer 3"),
        "{e}"
    );
    // A missing key names its table, an unknown one too.
    let e = refused(&format!(
        "{STEP}{}[[structure]]\nname = \"b\"\n",
        structure("a")
    ));
    assert!(
        e.ends_with("`structure[2]` lacks the required key `kind`"),
        "{e}"
    );
    let e = refused(&format!("{STEP}[drive]\nsampel_time = 0.001\n"));
    assert!(
        e.ends_with("unknown key `sampel_time` in `drive`; did you mean `sample_time`?"),
        "{e}"
    );
    // Written without quotes: the parser's "string values must be quoted", said for a number.
    let e = refused(&format!("{STEP}[drive]\ntei = 500us\n"));
    assert!(
        e.ends_with("drive.tei = 500us: drive.tei takes a number in s; write 5e-4 for 500us"),
        "{e}"
    );
}

/// A malformed number: what is wrong with it, in TOML and JSON (never "expected nothing").
#[test]
fn a_malformed_number_is_explained() {
    let e = refused(&format!("{STEP}[drive]\ntm = 0.1.2\n"));
    assert_eq!(
        e,
        "f at line 6, column 9: drive.tm = 0.1.2 is not a number: a number has one decimal point \
         at most, and none after its exponent; drive.tm takes a number in s, written like 0.1, \
         -2.5e-3 or 1000"
    );
    let e = refused(&format!("{STEP}[drive]\ntm = 1e\n"));
    assert!(
        e.contains(
            "drive.tm = 1e is not a number: the exponent after `e` needs digits (1e-3, 2e4)"
        ),
        "{e}"
    );
    let e = refused(&format!("{STEP}[drive]\ntm = .5\n"));
    assert!(
        e.contains("TOML needs a digit before the decimal point (0.5, not .5)"),
        "{e}"
    );
    let e = refused(&format!("{STEP}[drive]\ntm = 0.1x\n"));
    assert!(
        e.contains(
            "drive.tm = 0.1x is not a number: a number holds only digits, one decimal point, an \
             exponent and signs"
        ),
        "{e}"
    );
    let e = refused(&format!("{STEP}[drive]\ntm = 0,1\n"));
    assert!(
        e.ends_with("drive.tm = 0,1: a number's decimal separator is a point: drive.tm = 0.1"),
        "{e}"
    );
    for json in [
        r#"{"name": "x", "duration": 0.1, "reference": {"amplitude": 0.001}, "drive": {"tm": 1e}}"#,
        r#"{"name": "x", "duration": 0.1, "reference": {"amplitude": 0.001}, "drive": {"tm": 0.1.2}}"#,
    ] {
        let e = refused_json(json);
        assert!(e.contains("drive.tm = "), "{e}");
        assert!(
            e.contains(" is not a number; drive.tm takes a number in s, written like 0.1"),
            "{e}"
        );
    }
    for e in [
        refused(&format!("{STEP}[drive]\ntm = 0.1.2\n")),
        refused(&format!("{STEP}[drive]\ntm = 1_\n")),
    ] {
        assert!(!e.contains("expected nothing"), "{e}");
    }
}

/// A duration over the sample limit: the sample count, the limit, the longest duration at this
/// sampling time.
#[test]
fn a_too_long_duration_gives_the_longest_allowed() {
    let e = refused(&format!(
        "{}[drive]\nsample_time = 0.002\n",
        STEP.replace("duration = 0.1", "duration = 5000")
    ));
    assert_eq!(
        e,
        "f: duration must be at most 1e6 samples of drive.sample_time = 0.002 s (their trace is \
         about 160 MB): at this sampling time the longest duration is 2000 s; shorten the \
         duration or lengthen the sampling time, got 5000 s, 2.5e6 samples"
    );
}

/// One of `static` and `coulomb` given, the other's default on the wrong side of it.
#[test]
fn a_coulomb_level_above_the_default_static_says_static_was_not_given() {
    let e = refused(&format!("{STEP}[friction]\ncoulomb = 0.2\n"));
    assert_eq!(
        e,
        "f: friction.coulomb = 0.2 is above the breakaway torque friction.static, which is not \
         given: its default 0.1 p.u. is below it (static must be >= coulomb); give \
         friction.static >= 0.2"
    );
    let e = refused(&format!(
        "{STEP}[friction]\nmodel = \"stribeck\"\nstatic = 0.05\n"
    ));
    assert!(
        e.contains("friction.static = 0.05 is below the Coulomb torque friction.coulomb, which is not given: its default 0.07 p.u. is above it"),
        "{e}"
    );
    // In an SI file the default is said in the file's unit (0.1 times the rated torque).
    let si = "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 1e-3\nrated_torque = 2.0\n\
              rated_speed = 300.0\n";
    let e = refused(&format!("{STEP}{si}[friction]\ncoulomb = 0.5\n"));
    assert!(e.contains("its default 0.2 N m is below it"), "{e}");
    // Both given: the plain constraint.
    let e = refused(&format!("{STEP}[friction]\nstatic = 0.1\ncoulomb = 0.2\n"));
    assert!(
        e.contains("friction.static must be >= friction.coulomb (0.2), got 0.1"),
        "{e}"
    );
}

/// A metric name cut short suggests the name it begins.
#[test]
fn a_mistyped_metric_suggests_the_nearest_name() {
    let e = refused(&format!(
        "{STEP}[metrics]\nheadline = \"limit_cycle_amp\"\n"
    ));
    assert!(
        e.ends_with("got \"limit_cycle_amp\"; did you mean \"limit_cycle_amplitude\"?"),
        "{e}"
    );
    let e = refused(&format!("{STEP}[metrics]\nheadline = \"flat_spot\"\n"));
    assert!(e.ends_with("did you mean \"flat_spot_duration\"?"), "{e}");
}

/// No admissible default: what the search saw and what to give instead.
#[test]
fn no_admissible_default_says_what_to_change() {
    let obs = "[[structure]]\nname = \"obs\"\nkind = \"acceleration-feedback\"\n\
               estimator = \"observer\"\n";
    let design = |extra: &str| -> String {
        let sc = parse("f", &format!("{STEP}{obs}{extra}"), None).unwrap();
        sc.design(0).unwrap_err().to_string()
    };
    // min_damping above what any Km reaches.
    assert_eq!(
        design("min_damping = 0.6\n"),
        "structure \"obs\": design impossible: no default `teo` for B/observer: of `teo` = 0.001 \
         to 0.02 s, none reaches the damping 0.6 demanded by `min_damping` (the best reaches \
         0.500); lower `min_damping` to at most 0.500, or give `teo` and `km` (or `te`)"
    );
    // A Km whose loop is unstable whatever Teo.
    assert_eq!(
        design("km = 2.5\n"),
        "structure \"obs\": design impossible: no default `teo` for B/observer with `km` = 2.5: \
         of `teo` = 0.001 to 0.02 s, none gives a stable loop; give a smaller `km` (or a `te`)"
    );
    // C's filter: the file's key `tf`, no `km`.
    let sc = parse(
        "f",
        &format!(
            "{STEP}[[structure]]\nname = \"c\"\nkind = \"disturbance-observer\"\nmin_damping = 0.7\n"
        ),
        None,
    )
    .unwrap();
    let e = sc.design(0).unwrap_err().to_string();
    assert!(
        e.ends_with("none reaches the damping 0.7 demanded by `min_damping` (the best reaches 0.659); lower `min_damping` to at most 0.659, or give `tf`"),
        "{e}"
    );
}

/// `structure = []` compares nothing: refused, in TOML and JSON (absent: every structure).
#[test]
fn an_empty_structure_list_is_refused() {
    let want = "structure is an empty list: it would compare no structure";
    let e = refused(&STEP.replace("duration = 0.1", "duration = 0.1\nstructure = []"));
    assert!(e.contains(want), "{e}");
    let e = refused_json(
        r#"{"name": "x", "duration": 0.1, "reference": {"amplitude": 0.001}, "structure": []}"#,
    );
    assert!(e.starts_with("f.json: "), "{e}");
    assert!(e.contains(want), "{e}");
    assert!(
        e.contains("leave the key out to compare every structure"),
        "{e}"
    );
    assert_eq!(parse("f", STEP, None).unwrap().structures.len(), 7);
}

/// Finding the key of an error follows deep nesting only so far: a deeply nested file is refused
/// with a message, never a stack overflow.
#[test]
fn deeply_nested_files_are_refused_with_a_message() {
    let deep = format!(
        "{{\"name\": {}{}}}",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let e = refused_json(&deep);
    assert!(e.starts_with("f.json at line 1"), "{e}");
    let deep = format!(
        "{STEP}[drive]\ntm = {}{}\n",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let e = refused(&deep);
    assert!(e.starts_with("f at line"), "{e}");
}
