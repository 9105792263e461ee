//! The JSON Schema of the scenario format against the files: every shipped scenario validates,
//! a file with an unknown key or a wrong type does not; and a scenario written as JSON is the same
//! scenario as its TOML.

use std::path::Path;

use stiction_workbench::{Format, parse, parse_as, schema};

fn scenarios() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    assert!(v.len() >= 6, "scenarios/ holds the built-in study");
    v
}

fn as_json(toml_src: &str) -> serde_json::Value {
    let v: toml::Value = toml::from_str(toml_src).unwrap();
    serde_json::to_value(v).unwrap()
}

#[test]
fn every_shipped_scenario_validates_against_the_schema() {
    let validator = jsonschema::validator_for(&schema()).unwrap();
    for (path, src) in scenarios() {
        let v = as_json(&src);
        let errors: Vec<String> = validator.iter_errors(&v).map(|e| e.to_string()).collect();
        assert!(errors.is_empty(), "{path}: {errors:?}");
    }
}

#[test]
fn unknown_keys_and_wrong_types_do_not_validate() {
    let validator = jsonschema::validator_for(&schema()).unwrap();
    let base = "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n";
    assert!(validator.is_valid(&as_json(base)));
    for bad in [
        format!("{base}tmm = 1\n"),
        format!("{base}[drive]\ntmm = 0.1\n"),
        format!("{base}[[structure]]\nname = \"A\"\nkind = \"standard\"\nkw = \"fast\"\n"),
        "name = \"x\"\nduration = \"long\"\n[reference]\namplitude = 0.001\n".to_string(),
        "name = 3\nduration = 0.1\n[reference]\namplitude = 0.001\n".to_string(),
        "name = \"x\"\n[reference]\namplitude = 0.001\n".to_string(),
        format!("{base}[friction]\nstatic = true\n"),
    ] {
        assert!(!validator.is_valid(&as_json(&bad)), "accepted:\n{bad}");
    }
}

#[test]
fn a_json_scenario_is_the_same_scenario_as_its_toml() {
    for (path, src) in scenarios() {
        if src.contains("shape = \"table\"") {
            continue; // table files are read relative to the scenario's folder
        }
        let json = serde_json::to_string_pretty(&as_json(&src)).unwrap();
        let a = parse(&path, &src, None).unwrap();
        let b = parse_as(Format::Json, &path, &json, None).unwrap();
        assert_eq!(a, b, "{path}");
    }
    // JSON errors name the position and suggest the nearest key, as TOML errors do.
    let e = parse_as(
        Format::Json,
        "s.json",
        "{\"name\": \"x\", \"duration\": 0.1, \"reference\": {\"amplitude\": 0.001},\n \"drive\": {\"sampel_time\": 0.001}}",
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("s.json at line 2, column"), "{e}");
    assert!(e.contains("did you mean `sample_time`?"), "{e}");
}

#[test]
fn the_example_experiments_validate_against_the_experiment_schema() {
    let schema = stiction_workbench::input::experiment_schema();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/axis");
    for name in ["run1.toml", "run2.toml"] {
        let v = as_json(&std::fs::read_to_string(dir.join(name)).unwrap());
        let errors: Vec<String> = validator.iter_errors(&v).map(|e| e.to_string()).collect();
        assert!(errors.is_empty(), "{name}: {errors:?}");
        let mut bad = v.clone();
        bad["axis"]["mass"] = 3.0.into();
        assert!(
            !validator.is_valid(&bad),
            "{name}: an unknown key validates"
        );
    }
}
