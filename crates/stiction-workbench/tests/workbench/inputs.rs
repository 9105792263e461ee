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
