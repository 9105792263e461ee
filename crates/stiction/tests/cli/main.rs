//! End-to-end tests of the `stiction` command line: every shipped scenario, golden metrics, one
//! test per bad-input class, and CSV/JSON parsed back against the documented schema.

mod serve;
mod sweep;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stiction"))
}

/// Runs `cmd`, asserts success, returns stdout.
fn stdout_ok(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenarios_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const CSV_COLUMNS: &str = "t,reference,position,speed,speed_measured,torque_ref,torque,friction,load,accel_estimate,disturbance_estimate";

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Parses a CSV written by `simulate`: header, then rows of 11 cells (numbers or empty).
fn parse_csv(path: &Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let mut rd = csv::ReaderBuilder::new().from_path(path).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|c| {
                    if c.is_empty() {
                        None
                    } else {
                        let v: f64 = c.parse().unwrap();
                        assert!(v.is_finite());
                        Some(v)
                    }
                })
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn every_shipped_scenario_simulates_and_parses_back() {
    let files = shipped();
    assert_eq!(files.len(), 9, "the built-in study has nine scenarios");
    let tmp = tempfile::tempdir().unwrap();
    for f in &files {
        let out = tmp.path().join(f.file_stem().unwrap());
        bin()
            .arg("simulate")
            .arg(f)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        let m = json(&out.join("metrics.json"));
        let structures = m["structures"].as_array().unwrap();
        let src = std::fs::read_to_string(f).unwrap();
        // Every structure of MODEL.md runs in each scenario that lists none (A, B with all five
        // estimators, C); a scenario with its own list runs that list.
        let listed = src.matches("[[structure]]").count();
        let expected = if listed == 0 { 7 } else { listed };
        assert_eq!(structures.len(), expected, "{}", f.display());
        let t_sample: f64 = src
            .lines()
            .find_map(|l| l.trim().strip_prefix("sample_time = "))
            .map_or(1e-3, |v| v.parse().unwrap());
        let mode = m["mode"].as_str().unwrap().to_string();
        for s in structures {
            let name = s["name"].as_str().unwrap();
            let kind = s["structure"].as_str().unwrap();
            let slug = stiction_workbench::slug(name);
            let (header, rows) = parse_csv(&out.join(format!("{slug}.csv")));
            assert_eq!(header.join(","), CSV_COLUMNS);
            let duration = m["duration"].as_f64().unwrap();
            let n = (duration / t_sample - 1e-9).ceil() as usize;
            assert_eq!(rows.len(), n + 1, "one row per sampling instant");
            for (k, r) in rows.iter().enumerate() {
                assert_eq!(r.len(), 11);
                assert!((r[0].unwrap() - k as f64 * t_sample).abs() < 1e-12);
                for c in &r[..9] {
                    assert!(c.is_some(), "plant columns are never empty");
                }
                assert_eq!(
                    r[9].is_some(),
                    kind.starts_with("B/"),
                    "{name}: accel_estimate"
                );
                assert_eq!(r[10].is_some(), kind == "C", "{name}: disturbance_estimate");
            }
            // IAE recomputed from the CSV (its numbers round-trip exactly): T sum_{k<n} |r - y|.
            let yi = if mode == "position" { 2 } else { 3 };
            let iae: f64 = rows[..n]
                .iter()
                .map(|r| (r[1].unwrap() - r[yi].unwrap()).abs() * t_sample)
                .sum();
            let got = s["metrics"]["iae"].as_f64().unwrap();
            assert!(
                (iae - got).abs() <= 1e-12 * got.abs().max(1e-300),
                "{name}: {iae} vs {got}"
            );
            for (k, v) in s["metrics"].as_object().unwrap() {
                match k.as_str() {
                    "stick_phases" | "reversals" => assert!(v.is_u64(), "{k}: {v}"),
                    "limit_cycle" | "oscillation" => assert!(v.is_boolean(), "{k}: {v}"),
                    _ => assert!(v.is_null() || v.as_f64().is_some_and(f64::is_finite), "{k}"),
                }
            }
            assert_eq!(
                s["metrics"].as_object().unwrap().len(),
                stiction_workbench::metrics::FIELD_NAMES.len()
            );
        }
        let svg = std::fs::read_dir(&out)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|e| e == "svg")
            })
            .count();
        // The time responses, the pole map, the stiffness, the step response, the friction curve.
        assert_eq!(svg, 5);
    }
}

/// The text output of `design` lists each structure's filter constants (MODEL.md symbols), the
/// same values as the JSON `filters` to the 3 significant digits the table prints.
#[test]
fn design_text_lists_the_filter_constants() {
    let f = scenarios_dir().join("reversal.toml");
    let text = stdout_ok(bin().arg("design").arg(&f));
    let js: Value =
        serde_json::from_str(&stdout_ok(bin().arg("design").arg(&f).arg("--json"))).unwrap();
    assert!(text.contains("filter (s)"));
    let mut seen = 0;
    for s in js["structures"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        // The table may be split into blocks of columns: the structure's row in each.
        let line = text
            .lines()
            .filter(|l| l.split_whitespace().next() == Some(name))
            .collect::<Vec<_>>()
            .join(" ");
        for (key, sym) in [("tf1", "TF1"), ("tf2", "TF2"), ("teo", "Teo"), ("tf", "TF")] {
            let tag = format!(" {sym} = ");
            match s["filters"][key].as_f64() {
                Some(v) => {
                    let i = line
                        .find(&tag)
                        .unwrap_or_else(|| panic!("{name}: no {sym} in {line}"));
                    let shown: f64 = line[i + tag.len()..]
                        .split([' ', ','])
                        .next()
                        .unwrap()
                        .parse()
                        .unwrap();
                    assert!(
                        (shown - v).abs() <= 5e-3 * v.abs(),
                        "{name} {sym}: {shown} vs {v}"
                    );
                    seen += 1;
                }
                None => assert!(!line.contains(&tag), "{name}: unexpected {sym} in {line}"),
            }
        }
    }
    // reversal.toml has every structure: TF1, TF2, Teo and the DOB's TF.
    assert_eq!(seen, 4);
}

#[test]
fn design_json_matches_the_schema() {
    for f in shipped() {
        let out = bin().arg("design").arg(&f).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", f.display());
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        for s in v["structures"].as_array().unwrap() {
            for key in [
                "name",
                "te",
                "ti",
                "kw",
                "ka",
                "km",
                "ts",
                "polynomial",
                "target",
                "continuous_poles",
                "discrete_poles",
                "max_pole_magnitude",
            ] {
                assert!(s.get(key).is_some(), "{key} missing");
            }
            let poles = s["discrete_poles"].as_array().unwrap();
            let maxz = poles
                .iter()
                .map(|p| {
                    let p = p.as_array().unwrap();
                    assert_eq!(p.len(), 2, "poles are [re, im]");
                    p[0].as_f64().unwrap().hypot(p[1].as_f64().unwrap())
                })
                .fold(0.0f64, f64::max);
            let reported = s["max_pole_magnitude"].as_f64().unwrap();
            assert!((maxz - reported).abs() < 1e-12);
            assert!(reported < 1.0, "every default design is stable");
            let poly: Vec<f64> = serde_json::from_value(s["polynomial"].clone()).unwrap();
            let target: Vec<f64> = serde_json::from_value(s["target"].clone()).unwrap();
            assert_eq!(poly.len(), target.len());
            // Designed by Table I (no explicit gains): the normalized polynomial is the damping
            // optimum's target coefficient by coefficient.
            for (a, b) in poly.iter().zip(&target) {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-30), "{a} vs {b}");
            }
            let cp = s["continuous_poles"].as_array().unwrap();
            assert_eq!(cp.len(), poly.len() - 1);
        }
    }
    // The text form names the same columns.
    let f = scenarios_dir().join("position-step.toml");
    let text = stdout_ok(bin().arg("design").arg(&f));
    assert!(text.contains("max |z|") && text.contains("noise gain"));
}

#[test]
fn compare_builtin_study_is_deterministic_and_self_contained() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    for (d, threads) in [(&a, "2"), (&b, "1")] {
        // Same bytes whatever the number of worker threads.
        let out = bin()
            .env("RAYON_NUM_THREADS", threads)
            .arg("compare")
            .arg("--out")
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success());
        // No progress bar when stderr is not a terminal.
        assert!(
            out.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let mut names: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.contains(&"report.html".to_string()));
    assert!(names.contains(&"metrics.json".to_string()));
    // Five figures per scenario.
    assert_eq!(names.iter().filter(|n| n.ends_with(".svg")).count(), 45);
    for n in &names {
        assert_eq!(
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
            "{n} differs between two runs"
        );
    }
    let html = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 45, "figures inline");
    // Figures inlined into one page share no element id (their clip paths).
    let ids: Vec<&str> = html
        .split(" id=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    let unique: std::collections::BTreeSet<&str> = ids.iter().copied().collect();
    assert!(
        !ids.is_empty() && unique.len() == ids.len(),
        "duplicate ids"
    );
    assert!(!html.contains("src=\"http"), "no external resources");
    assert!(html.contains("simulated"));
    assert!(html.contains("Reading."));
    // Files given explicitly give the same metrics as the embedded copies.
    let c = tmp.path().join("c");
    let mut cmd = bin();
    cmd.arg("compare");
    for f in shipped_in_study_order() {
        cmd.arg(f);
    }
    cmd.arg("--out").arg(&c).assert().success();
    assert_eq!(
        std::fs::read(a.join("metrics.json")).unwrap(),
        std::fs::read(c.join("metrics.json")).unwrap()
    );
}

fn shipped_in_study_order() -> Vec<PathBuf> {
    stiction_workbench::study::FILES
        .iter()
        .map(|(n, _)| scenarios_dir().join(n))
        .collect()
}

/// The main table of the built-in study (3 significant digits: the tolerance of this golden test
/// is half a unit in the third digit; counts are exact). The runs are deterministic, so on this
/// machine the numbers are reproduced bit for bit; another libm may move a last digit of the
/// stick-slip figures, which are sensitive by nature (UPDATE_EXPECT=1 regenerates after review).
#[test]
fn golden_main_table_of_the_builtin_study() {
    let tmp = tempfile::tempdir().unwrap();
    let out = bin()
        .arg("compare")
        .arg("--out")
        .arg(tmp.path().join("o"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let table: String = text
        .lines()
        .filter(|l| !l.starts_with("report:"))
        .collect::<Vec<_>>()
        .join("\n");
    expect_test::expect_file!["golden/study.txt"].assert_eq(&table);
}

/// The README's study table (between its markers) is the golden main table, cell for cell, and
/// its column legend the golden legend: the README cannot drift from what `compare` prints (the
/// golden test above ties the golden file to the binary).
#[test]
fn readme_study_table_is_the_golden_main_table() {
    let golden = include_str!("golden/study.txt");
    let main = &golden[golden.rfind("main table (").expect("golden main table")..];
    let lines: Vec<&str> = main.lines().skip(1).collect();
    // The header may be wrapped onto lines above the rule; every column is right-aligned (the
    // first left-aligned), so a column's header lines end where its cells end.
    let rule = lines
        .iter()
        .position(|l| l.starts_with("---"))
        .expect("rule");
    let first_row = lines[rule + 1];
    let mut edges = Vec::new();
    let mut in_cell = false;
    for (i, c) in first_row.char_indices() {
        if c != ' ' && !in_cell {
            in_cell = true;
        } else if c == ' ' && in_cell {
            in_cell = false;
            edges.push(i);
        }
    }
    edges.push(first_row.len());
    // Column 0 is left-aligned: it ends at its widest cell.
    edges[0] = lines[rule + 1..]
        .iter()
        .take_while(|l| !l.starts_with("columns: "))
        .filter_map(|l| l.split(' ').next())
        .map(str::len)
        .max()
        .unwrap_or(0);
    let mut header = vec![String::new(); edges.len()];
    for l in &lines[..rule] {
        let mut start = 0;
        for (j, &end) in edges.iter().enumerate() {
            let piece = l.get(start..end.min(l.len())).unwrap_or("").trim();
            if !piece.is_empty() {
                let h = &mut header[j];
                if !h.is_empty() && !h.ends_with('-') && !h.ends_with('/') {
                    h.push(' ');
                }
                h.push_str(piece);
            }
            start = end;
        }
    }
    let mut golden_rows = vec![header];
    let mut golden_legend = String::new();
    for l in &lines[rule + 1..] {
        if let Some(rest) = l.strip_prefix("columns: ") {
            golden_legend = rest.to_string();
        } else if let Some(rest) = l.strip_prefix("  ") {
            // The legend's continuation lines.
            golden_legend.push(' ');
            golden_legend.push_str(rest.trim_start());
        } else if !l.trim().is_empty() {
            golden_rows.push(l.split_whitespace().map(String::from).collect());
        }
    }
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap();
    let a = readme.find("<!-- study-table:begin -->").unwrap();
    let b = readme.find("<!-- study-table:end -->").unwrap();
    let block = &readme[a..b];
    let readme_rows: Vec<Vec<String>> = block
        .lines()
        .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    assert_eq!(
        readme_rows, golden_rows,
        "README study table != golden main table"
    );
    let legend = block
        .lines()
        .find_map(|l| l.strip_prefix("Columns (headline metric of each scenario): "))
        .expect("README legend")
        .replace("\\_", "_");
    assert_eq!(legend, golden_legend);
}

/// Expected physics, independent of the snapshot: what each scenario is about shows in A.
#[test]
fn structure_a_shows_each_phenomenon() {
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("o");
    bin().arg("compare").arg("--out").arg(&o).assert().success();
    let m = json(&o.join("metrics.json"));
    let sc = |name: &str| -> Value {
        m["scenarios"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["scenario"].as_str().unwrap().starts_with(name))
            .unwrap()["structures"][0]["metrics"]
            .clone()
    };
    let low = sc("low constant speed");
    assert!(
        low["limit_cycle"].as_bool().unwrap(),
        "stick-slip at low speed"
    );
    assert!(low["stick_phases"].as_f64().unwrap() >= 10.0);
    let rev = sc("speed reversal");
    assert!(
        rev["flat_spot_duration"].as_f64().unwrap() >= 0.02,
        "flat spot at reversal"
    );
    let step = sc("small position step");
    assert!(
        step["limit_cycle"].as_bool().unwrap(),
        "hunting at the target"
    );
    let mv = sc("position move");
    assert!(
        mv["stick_phases"].as_f64().unwrap() >= 1.0,
        "sticks at the end of the move"
    );
    let load = sc("load-torque step");
    assert!(load["load_peak_deviation"].as_f64().unwrap() > 0.0);
}

/// The shipped position move is what its file says: within rated speed and torque (1.0 per-unit)
/// for every structure, so the torque limit (set at rated) never clamps, and A stops within one
/// encoder quantum (2e-6) of the target. Margins: the profile's own torque is TM TB a + friction =
/// 0.1 * 7 + 0.079 = 0.78, measured peaks are 0.78..0.87, so 1.0 fails only if the scenario or the
/// designs change materially; a clamped sample would read exactly 1.0 and fail `< 1.0`.
#[test]
fn position_move_stays_within_rated_speed_and_torque() {
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("o");
    bin()
        .arg("simulate")
        .arg(scenarios_dir().join("position-move.toml"))
        .arg("--out")
        .arg(&o)
        .assert()
        .success();
    let col = |h: &[String], name: &str| h.iter().position(|c| c == name).unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(&o).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        n += 1;
        let (h, rows) = parse_csv(&p);
        let (tr, w) = (col(&h, "torque_ref"), col(&h, "speed"));
        let peak = |i: usize| rows.iter().map(|r| r[i].unwrap().abs()).fold(0.0, f64::max);
        assert!(peak(tr) < 1.0, "{}: peak |m1R| {}", p.display(), peak(tr));
        assert!(peak(w) < 1.0, "{}: peak |w| {}", p.display(), peak(w));
        if p.file_name().unwrap() == "a.csv" {
            let last = rows.last().unwrap();
            let err = last[col(&h, "reference")].unwrap() - last[col(&h, "position")].unwrap();
            assert!(err.abs() < 2e-6, "A ends {err} from the target");
            assert_eq!(last[w].unwrap(), 0.0, "A is stuck at the end");
        }
    }
    assert_eq!(n, 7, "one CSV per structure");
}

// ---- bad input: one test per class; message, exit code 2, and --out absent ----

fn assert_bad(file_text: &str, expect: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "bad.toml", file_text);
    for cmd in ["simulate", "compare"] {
        let out = tmp.path().join(format!("out-{cmd}"));
        let o = bin()
            .arg(cmd)
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        for e in expect {
            assert!(err.contains(e), "{cmd}: expected `{e}` in: {err}");
        }
        assert!(o.stdout.is_empty(), "{cmd}: no partial output");
        assert!(!out.exists(), "--out must stay absent");
        // no temporary directory left behind either
        let left: Vec<_> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
    // `design` reports the same input errors with exit code 2.
    let o = bin().arg("design").arg(&f).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty(), "design: no partial output");
}

const GOOD: &str = r#"
name = "t"
duration = 0.2
[drive]
tm = 0.1
[reference]
mode = "position"
amplitude = 0.001
[[structure]]
name = "A"
kind = "standard"
"#;

#[test]
fn good_base_file_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let text = stdout_ok(
        bin()
            .arg("simulate")
            .arg(&f)
            .arg("--out")
            .arg(tmp.path().join("o")),
    );
    // The terminal lists every metric (not only the main table's), one line each, as in report.html.
    for name in stiction_workbench::metrics::FIELD_NAMES {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "{name} missing in:\n{text}"
        );
    }
}

#[test]
fn bad_toml_syntax_reports_line_and_column() {
    let text = GOOD.replace("tm = 0.1", "tm = = 0.1");
    assert_bad(&text, &["bad.toml at line 5, column"]);
}

#[test]
fn unknown_key_suggests_the_nearest() {
    assert_bad(
        &GOOD.replace("tm = 0.1", "tmm = 0.1"),
        &["unknown key `tmm`", "did you mean `tm`?"],
    );
    assert_bad(
        &GOOD.replace("amplitude = 0.001", "amplitud = 0.001"),
        &["unknown key `amplitud`", "did you mean `amplitude`?"],
    );
}

/// The messages of the workbench's input tests reach the command line: exit 2, nothing on
/// stdout, nothing written.
#[test]
fn wrong_types_and_malformed_numbers_exit_2() {
    assert_bad(
        &GOOD.replace("tm = 0.1", "tm = 0.1\nsample_time = \"2ms\""),
        &["drive.sample_time must be a number in s, got the string \"2ms\"; write 0.002 for 2ms"],
    );
    assert_bad(
        &GOOD.replace("tm = 0.1", "tm = 0.1.2"),
        &["drive.tm = 0.1.2 is not a number"],
    );
    assert_bad(
        &format!("{GOOD}[friction]\ncoulomb = 0.2\n"),
        &["friction.static, which is not given: its default 0.1 p.u. is below it"],
    );
    assert_bad(
        &GOOD.replace("duration = 0.2", "duration = 2000"),
        &[
            "at this sampling time the longest duration is 1000 s",
            "got 2000 s, 2e6 samples",
        ],
    );
}

#[test]
fn unknown_choice_suggests_the_nearest() {
    assert_bad(
        &GOOD.replace("kind = \"standard\"", "kind = \"standart\""),
        &[
            "structure[1].kind must be one of",
            "did you mean \"standard\"?",
        ],
    );
}

#[test]
fn invalid_value_names_key_and_constraint() {
    assert_bad(
        &GOOD.replace("tm = 0.1", "tm = -1.0"),
        &["drive.tm must be > 0, got -1"],
    );
    assert_bad(
        &format!("{GOOD}\n[friction]\nmodel = \"karnopp\"\nstatic = 0.05\ncoulomb = 0.07\n"),
        &["friction.static must be >= friction.coulomb (0.07), got 0.05"],
    );
    assert_bad(
        &GOOD.replace("amplitude = 0.001", "amplitude = 0.001\nslope = 2.0"),
        &["reference.slope does not apply to shape \"step\""],
    );
}

/// Each error names the key the user wrote (not a derived or internal parameter).
#[test]
fn errors_name_the_key_written_in_the_file() {
    // LuGre's viscous coefficient is `sigma2`, not `viscous`.
    assert_bad(
        &format!("{GOOD}\n[friction]\nmodel = \"lugre\"\nsigma2 = -1.0\n"),
        &["friction.sigma2 must be >= 0, got -1"],
    );
    // Physical-units drive: the peak torque is checked as written, not as the derived torque_limit.
    let physical = GOOD.replace(
        "tm = 0.1",
        "inertia = 0.001\nrated_torque = 1.0\nrated_speed = 3000.0\npeak_torque = -2.0",
    );
    assert_bad(&physical, &["drive.peak_torque must be > 0 (N m), got -2"]);
    // The structure's filter and observer time constants carry the structure[i] prefix.
    let dob = GOOD.replace(
        "kind = \"standard\"",
        "kind = \"disturbance-observer\"\ntf = -1.0",
    );
    assert_bad(&dob, &["structure[1].tf must be > 0, got -1"]);
    let obs = GOOD.replace(
        "kind = \"standard\"",
        "kind = \"acceleration-feedback\"\nestimator = \"observer\"\nteo = 0.0",
    );
    assert_bad(&obs, &["structure[1].teo must be > 0, got 0"]);
}

/// `--out out/reversal` on a fresh checkout: missing parents are created; an `--out` that cannot
/// be a directory is refused with exit 2 before anything runs (the built-in study would take
/// seconds; here it must not even start, so nothing is written and the file is untouched).
#[test]
fn out_parents_are_created_and_bad_out_is_refused_first() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let out = tmp.path().join("a").join("b").join("run");
    bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert!(out.join("metrics.json").is_file());
    assert!(out.join("a.csv").is_file());
    let file = write(tmp.path(), "taken", "keep");
    for (target, msg) in [
        (file.clone(), "exists and is not a directory".to_string()),
        (
            file.join("x"),
            format!("{} is not a directory", file.display()),
        ),
    ] {
        for args in [vec!["compare"], vec!["simulate", f.to_str().unwrap()]] {
            let o = bin()
                .args(&args)
                .arg("--out")
                .arg(&target)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(&msg), "{args:?}: expected `{msg}` in: {err}");
            assert!(
                o.stdout.is_empty(),
                "nothing ran: {}",
                String::from_utf8_lossy(&o.stdout)
            );
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
}

#[test]
fn impossible_design_is_explained() {
    // te larger than the Km = 0 value needs Km < 0.
    let text = GOOD.replace(
        "name = \"A\"\nkind = \"standard\"",
        "name = \"B\"\nkind = \"acceleration-feedback\"\nestimator = \"ideal\"\nte = 0.1",
    );
    assert_bad(&text, &["structure \"B\"", "design impossible", "< 0"]);
}

#[test]
fn unstable_designed_loop_is_explained() {
    // B with the simple difference (8) at Km = 1 is unstable as an exact
    // sampled loop on the default drive (largest |z| about 1.19).
    let text = GOOD.replace(
        "name = \"A\"\nkind = \"standard\"",
        "name = \"B diff\"\nkind = \"acceleration-feedback\"\nestimator = \"difference\"\nkm = 1.0",
    );
    assert_bad(
        &text,
        &["structure \"B diff\"", "unstable", "largest |z| = 1.19"],
    );
}

#[test]
fn unstable_explicit_gains_are_refused() {
    // TI = 1e-5 s is far too aggressive for T = 1 ms: the exact discrete loop is unstable.
    let text = GOOD.replace(
        "kind = \"standard\"",
        "kind = \"standard\"\nti = 1e-5\nkw = 33.0\nka = 60.0",
    );
    let expect = [
        "structure \"A\": the explicit gains give an unstable exact discrete loop (largest |z| = ",
        "poles on or outside the unit circle: ",
    ];
    // `design` refuses it as `simulate` does (exit 2, nothing on stdout): no figure of an
    // unstable loop means anything.
    assert_bad(&text, &expect);
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "u.toml", &text);
    for json in [false, true] {
        let mut cmd = bin();
        cmd.arg("design").arg(&f);
        if json {
            cmd.arg("--json");
        }
        let o = cmd.output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        for e in expect {
            assert!(err.contains(e), "{err}");
        }
    }
}

/// Explicit gains: `Te` is the one the gains give (`TB/Ka` in position mode, the `s` coefficient of
/// the loop's polynomial), not the design rule's; none for the p form.
#[test]
fn design_shows_the_te_of_explicit_gains() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(
        tmp.path(),
        "g.toml",
        "name = \"g\"\nduration = 0.1\n[reference]\namplitude = 0.001\n[[structure]]\nname = \"G\"\n\
         kind = \"standard\"\nti = 0.01\nkw = 10\nka = 40\n[[structure]]\nname = \"P\"\n\
         kind = \"standard\"\nspeed_controller = \"p\"\nkw = 6\nka = 20\n",
    );
    let v: Value =
        serde_json::from_str(&stdout_ok(bin().arg("design").arg(&f).arg("--json"))).unwrap();
    let s = &v["structures"];
    // TB = 1 s, Ka = 40: Te = TB/Ka = 0.025 s (the rule's would be 4 TS = 6 ms).
    assert!(
        (s[0]["te"].as_f64().unwrap() - 0.025).abs() < 1e-15,
        "{}",
        s[0]["te"]
    );
    assert!((s[0]["polynomial"][1].as_f64().unwrap() - 0.025).abs() < 1e-15);
    assert!((s[0]["target"][1].as_f64().unwrap() - 0.025).abs() < 1e-15);
    assert_eq!(s[1]["te"], Value::Null);
    let text = stdout_ok(bin().arg("design").arg(&f));
    let row = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name) && l.contains("1.50e-3"))
            .unwrap_or_else(|| panic!("{text}"))
            .split_whitespace()
            .nth(1)
            .unwrap()
            .to_string()
    };
    assert_eq!(row("G "), "0.0250");
    assert_eq!(row("P "), "-");
}

#[test]
fn failed_run_exits_1_and_writes_nothing() {
    // A valid file whose run fails: a load table that reverses a load above the breakaway torque
    // every 0.1 us makes the drive stick and slip more than 1000 times within one sample.
    let tmp = tempfile::tempdir().unwrap();
    let rows: String = (0..3000)
        .map(|i| {
            format!(
                "{:e},{}\n",
                i as f64 * 1e-7,
                if i % 2 == 0 { -0.5 } else { 0.5 }
            )
        })
        .collect();
    write(tmp.path(), "load.csv", &format!("time,value\n{rows}"));
    let text = format!("{GOOD}\n[load]\nshape = \"table\"\nfile = \"load.csv\"\n");
    let f = write(tmp.path(), "f.toml", &text);
    let out = tmp.path().join("o");
    let o = bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("run failed"), "{err}");
    assert!(
        err.contains("friction mode switches within one sample"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn existing_out_is_replaced_only_on_success() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    // A folder stiction wrote (so it may be replaced), with a file added since.
    let good = write(tmp.path(), "good.toml", GOOD);
    bin()
        .arg("simulate")
        .arg(&good)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    std::fs::write(out.join("keep.txt"), "old").unwrap();
    let bad = write(
        tmp.path(),
        "bad.toml",
        &GOOD.replace("tm = 0.1", "tm = 0.0"),
    );
    bin()
        .arg("simulate")
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2);
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).unwrap(),
        "old"
    );
    bin()
        .arg("simulate")
        .arg(&good)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert!(!out.join("keep.txt").exists());
    assert!(out.join("metrics.json").exists());
}

#[test]
fn table_reference_reads_a_csv_file() {
    let tmp = tempfile::tempdir().unwrap();
    write(
        tmp.path(),
        "ref.csv",
        "time,value\n0,0\n0.05,0.001\n0.2,0.001\n",
    );
    let text = GOOD.replace("amplitude = 0.001", "shape = \"table\"\nfile = \"ref.csv\"");
    let f = write(tmp.path(), "t.toml", &text);
    let out = tmp.path().join("o");
    bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let (_, rows) = parse_csv(&out.join("a.csv"));
    // linear interpolation of the table at t = 0.025: 0.0005
    assert!((rows[25][1].unwrap() - 0.0005).abs() < 1e-15);
    assert_eq!(rows[100][1], Some(0.001));
}

#[test]
fn help_has_examples() {
    assert!(stdout_ok(bin().arg("--help")).contains("Examples:"));
    assert!(stdout_ok(bin().args(["compare", "--help"])).contains("Example"));
}

/// The progress bar: on a terminal (a pseudo-terminal from `script`) it appears once the work has
/// taken longer than the delay (shortened to 0 here by STICTION_PROGRESS_DELAY_MS); without a
/// terminal it never does, whatever the delay. Skipped where `script` (util-linux) is missing.
#[test]
fn progress_bar_only_on_a_terminal() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let o = bin()
        .env("STICTION_PROGRESS_DELAY_MS", "0")
        .arg("compare")
        .arg(&f)
        .arg("--out")
        .arg(tmp.path().join("a"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stderr.is_empty(), "no bar without a terminal");
    let exe = env!("CARGO_BIN_EXE_stiction");
    let cmdline = format!(
        "STICTION_PROGRESS_DELAY_MS=0 {exe} compare {} --out {}",
        f.display(),
        tmp.path().join("b").display()
    );
    let Ok(o) = std::process::Command::new("script")
        .args(["-qec", &cmdline, "/dev/null"])
        .output()
    else {
        eprintln!("`script` not available: terminal case skipped");
        return;
    };
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("1/1 runs"), "{text}");
}

#[test]
fn compare_refuses_scenarios_with_the_same_file_name() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let out = tmp.path().join("o");
    let o = bin()
        .arg("compare")
        .arg(&f)
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("same file name"));
    assert!(!out.exists());
    let o = bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(".")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

// ---- what --out may replace: a stiction output, an empty folder, or anything with --force;
// never a folder holding an input ----

const MARKER: &str = ".stiction-output";

/// Every entry under `dir`: relative path -> contents (`None` for a folder, the target for a
/// symbolic link).
fn snapshot(dir: &Path) -> std::collections::BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut m = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            let t = std::fs::symlink_metadata(&p).unwrap().file_type();
            let v = if t.is_symlink() {
                Some(
                    std::fs::read_link(&p)
                        .unwrap()
                        .into_os_string()
                        .into_encoded_bytes(),
                )
            } else if t.is_dir() {
                stack.push(p);
                None
            } else {
                Some(std::fs::read(&p).unwrap())
            };
            m.insert(rel, v);
        }
    }
    m
}

/// Runs `cmd` and asserts a refusal: exit 2, each of `expect` in the message, nothing ran, and
/// nothing under `root` was written, changed or removed.
fn assert_refused(cmd: &mut Command, root: &Path, expect: &[&str]) {
    let before = snapshot(root);
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected `{e}` in: {err}");
    }
    assert!(
        o.stdout.is_empty(),
        "nothing ran: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(snapshot(root), before, "{err}");
}

/// A folder of the user's: a file and a subfolder.
fn user_folder(dir: &Path) {
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    write(dir, "notes.txt", "mine");
    write(&dir.join("sub"), "data.csv", "1,2\n");
}

fn assert_stiction_output(dir: &Path) {
    assert!(dir.join("metrics.json").is_file(), "{}", dir.display());
    let m = std::fs::read_to_string(dir.join(MARKER)).unwrap();
    assert_eq!(
        m,
        format!(
            "stiction output folder, written by stiction {}; a later --out run may replace this \
             folder and everything in it\n",
            env!("CARGO_PKG_VERSION")
        )
    );
}

#[test]
fn foreign_out_folder_is_refused_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let out = tmp.path().join("results");
    user_folder(&out);
    let name = out.display().to_string();
    for cmd in ["simulate", "compare"] {
        assert_refused(
            bin().arg(cmd).arg(&f).arg("--out").arg(&out),
            tmp.path(),
            &[&name, "not empty", "not written by stiction", "--force"],
        );
    }
}

#[test]
fn foreign_out_folder_is_replaced_with_force() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    for cmd in ["simulate", "compare"] {
        let out = tmp.path().join(format!("results-{cmd}"));
        user_folder(&out);
        bin()
            .arg(cmd)
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .arg("--force")
            .assert()
            .success();
        assert!(!out.join("notes.txt").exists() && !out.join("sub").exists());
        assert_stiction_output(&out);
    }
}

#[test]
fn empty_out_folder_is_replaced() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    for cmd in ["simulate", "compare"] {
        let out = tmp.path().join(format!("empty-{cmd}"));
        std::fs::create_dir(&out).unwrap();
        bin()
            .arg(cmd)
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        assert_stiction_output(&out);
    }
}

#[test]
fn stiction_output_is_replaced_on_a_second_run() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), "ok.toml", GOOD);
    let out = tmp.path().join("o");
    let run = |cmd: &str| {
        bin()
            .arg(cmd)
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
    };
    run("simulate");
    assert_stiction_output(&out);
    assert!(out.join("a.csv").is_file());
    // Whatever was added since goes with it; a compare output replaces a simulate output.
    write(&out, "extra.txt", "added");
    run("simulate");
    assert_stiction_output(&out);
    assert!(!out.join("extra.txt").exists());
    run("compare");
    assert_stiction_output(&out);
    assert!(out.join("report.html").is_file() && !out.join("a.csv").exists());
}

/// `simulate my/scenario.toml --out my` must never delete the scenario: refused even
/// with --force and even when `my` is a stiction output, whatever the spelling of the folder or the
/// file (absolute, `..`, a symbolic link): paths are compared after canonicalization.
#[test]
fn scenario_inside_out_is_refused_even_with_force() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let my = root.join("my");
    std::fs::create_dir(&my).unwrap();
    write(&my, "scenario.toml", GOOD);
    let abs = my.display().to_string();
    let mut cases: Vec<(&str, &str)> = vec![
        ("my/scenario.toml", "my"),
        ("my/scenario.toml", &abs),
        ("my/scenario.toml", "./my/../my"),
        ("my/scenario.toml", "new/../my"),
    ];
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("my", root.join("link")).unwrap();
        std::os::unix::fs::symlink("my/scenario.toml", root.join("s.toml")).unwrap();
        cases.extend([
            ("my/scenario.toml", "link"),
            ("link/scenario.toml", "my"),
            ("s.toml", "my"),
        ]);
    }
    for marked in [false, true] {
        if marked {
            write(&my, MARKER, "stiction output folder\n");
        }
        for (file, out) in &cases {
            for cmd in ["simulate", "compare"] {
                for force in [false, true] {
                    let mut c = bin();
                    c.current_dir(root).args([cmd, file, "--out", out]);
                    if force {
                        c.arg("--force");
                    }
                    let inside = format!("{file} is inside --out {out}");
                    assert_refused(&mut c, root, &[&inside, "even with --force"]);
                }
            }
        }
    }
}

/// A table file a scenario reads (reference or load) is an input too.
#[test]
fn table_file_inside_out_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let ok = write(root, "ok.toml", GOOD);
    let o = root.join("o");
    bin()
        .arg("simulate")
        .arg(&ok)
        .arg("--out")
        .arg(&o)
        .assert()
        .success();
    let table = "time,value\n0,0\n0.05,0.001\n0.2,0.001\n";
    write(root, "outside.csv", table);
    write(&o, "inside.csv", table);
    let reference = GOOD.replace(
        "amplitude = 0.001",
        "shape = \"table\"\nfile = \"o/inside.csv\"",
    );
    let load = format!(
        "{}\n[load]\nshape = \"table\"\nfile = \"o/inside.csv\"\n",
        GOOD.replace(
            "amplitude = 0.001",
            "shape = \"table\"\nfile = \"outside.csv\""
        )
    );
    for (name, text) in [("ref.toml", reference), ("load.toml", load)] {
        let f = write(root, name, &text);
        for cmd in ["simulate", "compare"] {
            for force in [false, true] {
                let mut c = bin();
                c.arg(cmd).arg(&f).arg("--out").arg(&o);
                if force {
                    c.arg("--force");
                }
                assert_refused(&mut c, root, &["o/inside.csv is inside --out"]);
            }
        }
    }
    // The same table outside --out is fine.
    let f = write(
        root,
        "fine.toml",
        &GOOD.replace(
            "amplitude = 0.001",
            "shape = \"table\"\nfile = \"outside.csv\"",
        ),
    );
    bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&o)
        .assert()
        .success();
    assert!(!o.join("inside.csv").exists());
}

/// `--out` naming the current folder by its absolute path, or a folder holding it, is refused even
/// with --force (replacing it would delete the folder the user works in); `.` and `..` are refused
/// outright.
#[test]
fn out_as_the_absolute_current_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let cwd = root.join("work");
    std::fs::create_dir(&cwd).unwrap();
    write(&cwd, "scenario.toml", GOOD);
    write(&cwd, "notes.txt", "mine");
    let elsewhere = write(root, "other.toml", GOOD);
    for cmd in ["simulate", "compare"] {
        for force in [false, true] {
            let mut c = bin();
            c.current_dir(&cwd)
                .args([cmd, "scenario.toml", "--out"])
                .arg(&cwd);
            if force {
                c.arg("--force");
            }
            assert_refused(&mut c, root, &["is the current folder or holds it"]);
        }
        // Whatever it holds, the working folder (or its parent) is never replaced, even with
        // --force and an input elsewhere.
        for out in [cwd.clone(), root.to_path_buf()] {
            assert_refused(
                bin()
                    .current_dir(&cwd)
                    .arg(cmd)
                    .arg(&elsewhere)
                    .arg("--out")
                    .arg(&out)
                    .arg("--force"),
                root,
                &["is the current folder or holds it"],
            );
        }
        for out in [".", "..", "./"] {
            assert_refused(
                bin()
                    .current_dir(&cwd)
                    .args([cmd, "scenario.toml", "--out", out, "--force"]),
                root,
                &["must name a directory"],
            );
        }
    }
}

/// Plain `stiction` and `compare` without --out write `out` in the current folder: a user's own
/// `out` folder is refused (before the study runs), replaced with `compare --force`, and from then
/// on is a stiction output.
#[test]
fn compare_default_out_refuses_a_user_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    write(root, "ok.toml", GOOD);
    user_folder(&root.join("out"));
    let msg = ["--out out: the folder is not empty", "--force"];
    assert_refused(bin().current_dir(root), root, &msg);
    assert_refused(bin().current_dir(root).arg("compare"), root, &msg);
    assert_refused(
        bin().current_dir(root).args(["compare", "ok.toml"]),
        root,
        &msg,
    );
    stdout_ok(
        bin()
            .current_dir(root)
            .args(["compare", "ok.toml", "--force"]),
    );
    assert!(!root.join("out/notes.txt").exists());
    assert!(root.join("out/report.html").is_file());
    assert_stiction_output(&root.join("out"));
    stdout_ok(bin().current_dir(root).args(["compare", "ok.toml"]));
    assert_stiction_output(&root.join("out"));
}

#[test]
fn schema_prints_the_workbench_schema() {
    let out = stdout_ok(bin().arg("schema"));
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v, stiction_workbench::schema());
    assert_eq!(v["additionalProperties"], Value::Bool(false));
    assert!(v["properties"]["drive"].is_object());
}

/// A scenario in rotary SI units: CSV columns carry the units, the design table names the unit of
/// every gain, and a JSON copy of the file gives the same run.
#[test]
fn si_scenario_outputs_say_their_units() {
    let dir = tempfile::tempdir().unwrap();
    let toml_src = "name = \"si\"\nduration = 0.05\n[units]\nsystem = \"rotary\"\nposition = \"rev\"\n\
                    speed = \"rpm\"\n[drive]\ninertia = 2e-4\nrated_torque = 1.5\nrated_speed = 3000\n\
                    [friction]\nstatic = 0.15\ncoulomb = 0.1\nviscous = 1e-5\n[reference]\namplitude = 0.01\n\
                    [[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let f = dir.path().join("si.toml");
    std::fs::write(&f, toml_src).unwrap();
    let out = dir.path().join("out");
    // Without a width limit every header is on one line.
    let text = stdout_ok(
        bin()
            .arg("simulate")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .args(["--width", "0"]),
    );
    assert!(
        text.contains("IAE [rev s]") && text.contains("m1R noise [N m]"),
        "{text}"
    );
    assert!(text.contains("torque_ref_rms [N m]"), "{text}");
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["units"]["iae"], "rev s");
    assert_eq!(m["units"]["speed_ripple_rms"], "rpm");
    let svg = std::fs::read_to_string(out.join("si.svg")).unwrap();
    assert!(svg.contains("position a (rev)") && svg.contains("m1R (N m)"));
    let csv = std::fs::read_to_string(out.join("a.csv")).unwrap();
    assert!(
        csv.starts_with(
            "t [s],reference [rev],position [rev],speed [rpm],speed_measured [rpm],torque_ref [N m],"
        ),
        "{}",
        csv.lines().next().unwrap()
    );
    let design = stdout_ok(bin().arg("design").arg(&f));
    assert!(
        design.contains("units: position rev, speed rpm, torque N m"),
        "{design}"
    );
    assert!(
        design.contains("Kw (N m/(rpm))") && design.contains("Ka (1/s)"),
        "{design}"
    );
    let v: toml::Value = toml::from_str(toml_src).unwrap();
    let j = dir.path().join("si.json");
    std::fs::write(&j, serde_json::to_string(&v).unwrap()).unwrap();
    let out_j = dir.path().join("out-json");
    stdout_ok(bin().arg("simulate").arg(&j).arg("--out").arg(&out_j));
    assert_eq!(csv, std::fs::read_to_string(out_j.join("a.csv")).unwrap());
}

/// `stiction design` reports on a drive's existing controller (p form, FIR speed filter, output
/// gain): the exact discrete poles and the largest |z|, no damping-optimum polynomial, and the
/// controller's form in text and JSON.
#[test]
fn design_reports_on_a_drives_own_controller() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("pp.toml");
    std::fs::write(
        &f,
        "name = \"P/P drive\"\nduration = 0.2\n[reference]\namplitude = 0.01\n[[structure]]\n\
         name = \"P + P\"\nkind = \"standard\"\nspeed_controller = \"p\"\nka = 20\nkw = 6\n\
         speed_filter = [0.5, 0.5]\noutput_gain = 0.5\n",
    )
    .unwrap();
    let text = stdout_ok(bin().arg("design").arg(&f));
    assert!(
        text.contains("p form, speed by a FIR filter [0.5, 0.5]"),
        "{text}"
    );
    assert!(text.contains("polynomial (ascending s): -"), "{text}");
    let v: Value =
        serde_json::from_str(&stdout_ok(bin().arg("design").arg(&f).arg("--json"))).unwrap();
    let s = &v["structures"][0];
    assert_eq!(s["speed_controller"], "p");
    assert_eq!(s["output_gain"], 0.5);
    assert_eq!(s["ti"], Value::Null);
    // Torque gains: Kw = 6 controller units per p.u. speed times 0.5 p.u. torque per unit.
    assert_eq!(s["kw"], 3.0);
    let poles = s["discrete_poles"].as_array().unwrap();
    assert_eq!(
        poles.len(),
        5,
        "plant m1, w, a; differentiator am[k-1]; one FIR difference"
    );
    let maxz = s["max_pole_magnitude"].as_f64().unwrap();
    assert!(maxz > 0.9 && maxz < 1.0, "{maxz}");
}

/// Bad input for the drive's own controller and the units: exit 2, the key and the constraint,
/// nothing written, for `design`, `simulate` and `compare`.
#[test]
fn bad_controller_and_unit_keys_exit_2_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let st = "[[structure]]\nname = \"s\"\nkind = \"standard\"\n";
    let cases = [
        (
            format!("{st}speed_controller = \"pid\"\n"),
            "structure[1].speed_controller must be one of i-p | pi | p",
        ),
        (
            format!("{st}speed_filter = []\n"),
            "structure[1].speed_filter must be 1 to 8 finite coefficients",
        ),
        (
            format!("{st}output_gain = 0\n"),
            "structure[1].output_gain must be > 0",
        ),
        (
            "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_torque = 1\nrated_speed = 100\nmass = 2\n"
                .to_string(),
            "drive.mass does not apply to units.system = \"rotary\"",
        ),
    ];
    for (i, (extra, want)) in cases.iter().enumerate() {
        let body = format!("name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n{extra}");
        let f = write(root, &format!("bad{i}.toml"), &body);
        let out = root.join(format!("out{i}"));
        assert_refused(bin().arg("design").arg(&f), root, &[want]);
        for cmd in ["simulate", "compare"] {
            assert_refused(bin().arg(cmd).arg(&f).arg("--out").arg(&out), root, &[want]);
        }
        assert!(!out.exists());
    }
}

/// A run longer than the figures need: the CSV is streamed whole (every sample), the figure is
/// drawn from the reduced trace, and the metrics are those of the full run (60 s of a 0.5 Hz sine:
/// 59 reversals).
#[test]
fn long_run_streams_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "long.toml",
        "name = \"long\"\nduration = 60\n[reference]\nmode = \"speed\"\nshape = \"sine\"\n\
         amplitude = 0.02\nfrequency = 0.5\n[[structure]]\nname = \"A\"\nkind = \"standard\"\n",
    );
    let out = dir.path().join("out");
    let text = stdout_ok(bin().arg("simulate").arg(&f).arg("--out").arg(&out));
    assert!(text.contains("wrote 7 files"), "{text}");
    let csv = std::fs::read_to_string(out.join("a.csv")).unwrap();
    // Samples k = 0..=60000 plus the header.
    assert_eq!(csv.lines().count(), 60_002);
    assert!(csv.lines().last().unwrap().starts_with("60,"));
    let svg = std::fs::read_to_string(out.join("long.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.len() > 10_000);
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["structures"][0]["metrics"]["reversals"], 59);
}

/// The values that used to hang `design`, run without bound or end as a failed run
/// (exit 1) are bad input: exit 2 from `design`, `simulate` and `compare`, with the key, the
/// range and the reason, nothing written.
#[test]
fn implausible_values_exit_2_and_write_nothing() {
    let st = "name = \"A\"\nkind = \"standard\"";
    let cases = [
        (
            GOOD.replace("tm = 0.1", "tm = 0.1\ntei = 1e-9"),
            "drive.tei must be in [1e-7, 1] s (a current loop faster than 0.1 us or slower than \
             1 s is not a servo drive), got 1e-9",
        ),
        (
            GOOD.replace("tm = 0.1", "tb = 1e150"),
            "drive.tb must be in [1e-6, 1e6] s",
        ),
        (
            GOOD.replace("tm = 0.1", "tb = 1e-300"),
            "drive.tb must be in [1e-6, 1e6] s",
        ),
        (
            GOOD.replace("tm = 0.1", "encoder_resolution = 5e-324"),
            "drive.encoder_resolution must be in [1e-12, 10] p.u. position",
        ),
        (
            format!("{GOOD}\n[friction]\nviscous = 1e98\n"),
            "friction.viscous must be in [0, 100]",
        ),
        (
            format!("{GOOD}\n[load]\nshape = \"constant\"\nvalue = -1e308\n"),
            "load.value must be in [-100, 100] p.u. torque (at most 100 times the rated \
             torque), got -1e308",
        ),
        (
            GOOD.replace(st, &format!("{st}\nti = 5e-4\nkw = 1e154\nka = 38")),
            "structure[1].kw must be in [0, 10000]",
        ),
        (
            GOOD.replace(st, &format!("{st}\nti = 1e-300\nkw = 20\nka = 38")),
            "structure[1].ti must be in [1e-9, 1000] s",
        ),
        (
            format!("{GOOD}\n[cogging]\namplitude = 0.02\nperiods = 1e12\n"),
            "cogging.periods must be in [0, 10000] per p.u. position",
        ),
        (
            format!("{GOOD}\n[load]\nshape = \"sine\"\namplitude = 0.1\nfrequency = 1e9\n"),
            "load.frequency must be in [0, 5000] Hz",
        ),
        (
            format!("{GOOD}\n[friction]\nmodel = \"lugre\"\nsigma0 = 1e300\nsigma1 = 0.0\n"),
            "friction.sigma0 must be in [1, 1e10]",
        ),
        // The overflowing ISE: a constant reference of 1e160 with a torque limit.
        (
            GOOD.replace("tm = 0.1", "tm = 0.1\ntorque_limit = 1.0")
                .replace("amplitude = 0.001", "shape = \"constant\"\nvalue = 1e160"),
            "reference.value must be in [-20, 20] p.u. position",
        ),
    ];
    for (text, want) in &cases {
        let t = std::time::Instant::now();
        assert_bad(text, &[want]);
        assert!(t.elapsed().as_secs() < 20, "{want}");
    }
}

/// A table file is read up to 16 MiB: `/dev/zero` is refused at once, not read until memory runs
/// out.
#[test]
fn a_table_file_is_read_with_a_size_cap() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let text = GOOD.replace(
        "amplitude = 0.001",
        "shape = \"table\"\nfile = \"/dev/zero\"",
    );
    let t = std::time::Instant::now();
    assert_bad(
        &text,
        &[
            "reference.file: cannot read /dev/zero",
            "larger than 16 MiB",
        ],
    );
    assert!(t.elapsed().as_secs() < 20);
    let tmp = tempfile::tempdir().unwrap();
    assert_refused(
        bin().arg("design").arg("/dev/zero"),
        tmp.path(),
        &["cannot read /dev/zero: larger than 16 MiB"],
    );
}

/// One structure whose run fails and one impossible to design: every structure is designed
/// before any run starts, so `simulate`, `compare` and `design` say 2 whatever the order.
#[test]
fn exit_code_does_not_depend_on_the_order_of_structures() {
    let tmp = tempfile::tempdir().unwrap();
    let rows: String = (0..3000)
        .map(|i| {
            format!(
                "{:e},{}\n",
                i as f64 * 1e-7,
                if i % 2 == 0 { -0.5 } else { 0.5 }
            )
        })
        .collect();
    write(tmp.path(), "load.csv", &rows);
    let load = "[load]\nshape = \"table\"\nfile = \"load.csv\"\n";
    let a = "[[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let b = "[[structure]]\nname = \"B\"\nkind = \"acceleration-feedback\"\nestimator = \"ideal\"\nte = 0.1\n";
    let head = "name = \"t\"\nduration = 0.2\n[reference]\namplitude = 0.001\n";
    // A alone: its run fails (exit 1); `design` has nothing to object to.
    let f = write(tmp.path(), "a.toml", &format!("{head}{load}{a}"));
    let out = tmp.path().join("o");
    let o = bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(!out.exists());
    bin().arg("design").arg(&f).assert().success();
    for (i, body) in [format!("{a}{b}"), format!("{b}{a}")].iter().enumerate() {
        let f = write(
            tmp.path(),
            &format!("ab{i}.toml"),
            &format!("{head}{load}{body}"),
        );
        let want = ["structure \"B\"", "design impossible"];
        assert_refused(bin().arg("design").arg(&f), tmp.path(), &want);
        for cmd in ["simulate", "compare"] {
            assert_refused(
                bin().arg(cmd).arg(&f).arg("--out").arg(&out),
                tmp.path(),
                &want,
            );
        }
    }
    // Across files of one comparison too.
    let fa = write(tmp.path(), "fa.toml", &format!("{head}{load}{a}"));
    let fb = write(
        tmp.path(),
        "fb.toml",
        &format!("{head}{b}").replace("name = \"t\"", "name = \"u\""),
    );
    for files in [[&fa, &fb], [&fb, &fa]] {
        assert_refused(
            bin().arg("compare").args(files).arg("--out").arg(&out),
            tmp.path(),
            &["design impossible"],
        );
    }
}

/// Scenario and structure names are checked like keys, before anything runs.
#[test]
fn bad_names_exit_2_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let long = "s".repeat(300);
    let cases = [
        (
            GOOD.replace("name = \"t\"", "name = \"名前\""),
            "name must be a name with an ASCII letter or digit",
        ),
        (
            GOOD.replace("name = \"t\"", "name = \"-\""),
            "name must be a name with an ASCII letter or digit",
        ),
        (
            GOOD.replace("name = \"A\"", &format!("name = \"{long}\"")),
            "structure[1].name must be at most 64 characters (it gives the structure's CSV file \
             name), got a name of 300 characters",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let f = write(root, &format!("n{i}.toml"), text);
        let out = root.join(format!("out{i}"));
        assert_refused(bin().arg("design").arg(&f), root, &[want]);
        for cmd in ["simulate", "compare"] {
            assert_refused(bin().arg(cmd).arg(&f).arg("--out").arg(&out), root, &[want]);
        }
    }
    // Two scenarios without ASCII letters or digits no longer collide in a hidden `.svg`: each is
    // refused by itself.
    let a = write(
        root,
        "a.toml",
        &GOOD.replace("name = \"t\"", "name = \"名前\""),
    );
    let b = write(
        root,
        "b.toml",
        &GOOD.replace("name = \"t\"", "name = \"-\""),
    );
    assert_refused(
        bin()
            .arg("compare")
            .arg(&a)
            .arg(&b)
            .arg("--out")
            .arg(root.join("o")),
        root,
        &["a.toml: name must be a name with an ASCII letter or digit"],
    );
}

fn examples_axis() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/axis")
}

/// Runs `cmd`, asserts exit code 2 (bad input), no stdout, returns stderr.
fn stderr_bad_input(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stderr).unwrap()
}

#[test]
fn example_records_are_what_record_makes_of_the_lab_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    stdout_ok(
        bin()
            .arg("record")
            .arg(examples_axis().join("lab.toml"))
            .arg("--out")
            .arg(&out),
    );
    for name in ["run1.csv", "run2.csv"] {
        let made = std::fs::read(out.join(name)).unwrap();
        let shipped = std::fs::read(examples_axis().join(name)).unwrap();
        assert!(
            made == shipped,
            "examples/axis/{name} is not what `stiction record examples/axis/lab.toml` writes: \
             regenerate it"
        );
    }
}

#[test]
fn identify_replay_and_compare_on_the_example_axis() {
    let dir = tempfile::tempdir().unwrap();
    let id = dir.path().join("ident");
    let text = stdout_ok(
        bin()
            .arg("identify")
            .arg(examples_axis().join("run1.toml"))
            .arg("--validate")
            .arg(examples_axis().join("run2.toml"))
            .arg("--out")
            .arg(&id),
    );
    assert!(text.contains("output-error (stribeck)"), "{text}");
    let js = json(&id.join("identification.json"));
    let methods = js["methods"].as_array().unwrap();
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["idim-ls", "static-map", "output-error"]);
    for m in methods {
        assert!(m["relative_error_percent"].as_f64().unwrap().is_finite());
        for p in m["parameters"].as_array().unwrap() {
            assert!(p["name"].is_string() && p["value"].as_f64().unwrap().is_finite());
            assert!(p["std"].is_null() || p["std"].as_f64().unwrap() >= 0.0);
        }
    }
    let idim: Vec<&str> = methods[0]["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(idim, ["mass", "viscous", "coulomb", "offset"]);
    assert!(methods[2]["simulations"].as_u64().unwrap() <= 200);
    for k in [
        "position_error_percent",
        "speed_error_percent",
        "control_error_percent",
    ] {
        assert!(js[k].as_f64().unwrap() >= 0.0, "{k}");
        assert!(js["validation"][k].as_f64().unwrap() >= 0.0, "{k}");
    }
    // The identified drive reproduces the record about as well as the true one (2 % of the
    // control signal is the encoder and noise).
    assert!(js["control_error_percent"].as_f64().unwrap() < 3.0);
    let html = std::fs::read_to_string(id.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Cross-validation"));
    // The model replays, and the scenario written beside it compares the structures on it.
    let rp = dir.path().join("replay");
    stdout_ok(
        bin()
            .arg("replay")
            .arg(examples_axis().join("run2.toml"))
            .arg("--model")
            .arg(id.join("model.toml"))
            .arg("--out")
            .arg(&rp),
    );
    let r = json(&rp.join("replay.json"));
    assert!(r["position_error_percent"].as_f64().unwrap() < 0.1);
    assert!(rp.join("replay.csv").exists() && rp.join("replay.svg").exists());
    let cmp = dir.path().join("cmp");
    let t = stdout_ok(
        bin()
            .arg("compare")
            .arg(id.join("compare.toml"))
            .arg("--out")
            .arg(&cmp),
    );
    assert!(t.contains("structures on the identified drive"), "{t}");
}

#[test]
fn bad_experiments_and_records_are_refused_with_the_key_file_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let run1 = std::fs::read_to_string(examples_axis().join("run1.toml")).unwrap();
    let csv = examples_axis().join("run1.csv");
    let base = run1.replace(
        "file = \"run1.csv\"",
        &format!("file = {:?}", csv.display().to_string()),
    );
    let cases = [
        (
            base.replace("control = \"control\"", "control = \"vir\""),
            "\"vir\"",
        ),
        (
            base.replace("kw = 60.0", "kw = -1.0"),
            "controller.kw must be >= 0",
        ),
        (
            base.replace("kind = \"linear\"", "kind = \"planar\""),
            "axis.kind must be one of",
        ),
        (
            base.replace("lowpass_hz = 100", "lowpass_hz = 900"),
            "identify.lowpass_hz",
        ),
        (
            base.replace("sample_time = 0.001", "sample_time = 0.002"),
            "controller.sample_time",
        ),
        (
            base.replace("output_gain = 20.0", "output_gain = \"kf\""),
            "scalar",
        ),
        (
            base.replace("friction = \"stribeck\"", "friction = \"stribek\""),
            "did you mean \"stribeck\"",
        ),
        (
            base.replace("[axis]", "[axis]\nmass = 3.0"),
            "unknown key `mass`",
        ),
        (
            base.replace("decimation = 10", "decimation = 10\nmax_simulations = 10"),
            "identify.max_simulations must be an integer in [80, 10000]",
        ),
        (
            base.replace("decimation = 10", "decimation = 0"),
            "identify.decimation must be an integer in [1, 1000]",
        ),
        (
            base.replace("decimation = 10", "decimation = 10\nlowpass_order = 9"),
            "identify.lowpass_order must be an integer in [1, 8]",
        ),
        (
            base.replace("decimation = 10", "decimation = 10\nrated_torque = 5.0"),
            "identify.rated_torque does not apply",
        ),
        (
            base.replace("time = \"t\"", "time = \"t\"\ntime_tolerance = 0.9"),
            "record.time_tolerance must be in (0, 0.5]",
        ),
        (
            base.replace("time = \"t\"", "time = \"t\"\nposition_scale = 0.0"),
            "record.position_scale must be non-zero",
        ),
        (
            base.replace("tei = 0.0005", "tei = 2.0"),
            "axis.tei must be in (0, 1] s",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let p = write(dir.path(), &format!("e{i}.toml"), text);
        let out = dir.path().join(format!("out{i}"));
        let e = stderr_bad_input(bin().arg("identify").arg(&p).arg("--out").arg(&out));
        assert!(e.contains(want), "case {i}: {e}");
        assert!(!out.exists(), "case {i}: output written");
    }
    // A record with a NaN: the file, the column and the row.
    let bad_csv = write(
        dir.path(),
        "bad.csv",
        "t,position,reference,control\n0,0,0,0\n0.001,NaN,0,0\n0.002,0,0,0\n",
    );
    let text = base.replace(
        &format!("file = {:?}", csv.display().to_string()),
        &format!("file = {:?}", bad_csv.display().to_string()),
    );
    let p = write(dir.path(), "nan.toml", &text);
    let e = stderr_bad_input(
        bin()
            .arg("replay")
            .arg(&p)
            .arg("--model")
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("o")),
    );
    assert!(
        e.contains("bad.csv") && e.contains("position") && e.contains("row 2"),
        "{e}"
    );
}

/// What docs/MODEL.md (section 13) reads from the compensation scenarios of the built-in study,
/// as relations that fail if the methods stop doing what is claimed.
#[test]
fn compensation_study_shows_what_the_model_document_says() {
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("o");
    bin().arg("compare").arg("--out").arg(&o).assert().success();
    let m = json(&o.join("metrics.json"));
    let sc = |name: &str| -> Vec<(String, Value)> {
        m["scenarios"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["scenario"].as_str().unwrap().starts_with(name))
            .unwrap()["structures"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["name"].as_str().unwrap().to_string(),
                    s["metrics"].clone(),
                )
            })
            .collect()
    };
    let get = |v: &[(String, Value)], s: &str, k: &str| -> Value {
        v.iter().find(|(n, _)| n == s).unwrap().1[k].clone()
    };
    let f = |v: &[(String, Value)], s: &str, k: &str| get(v, s, k).as_f64().unwrap();

    let low = sc("compensation at low speed");
    let ripple = |s: &str| f(&low, s, "speed_ripple_rms");
    let a = ripple("A");
    // The reference sign changes nothing (within 5 %), the measured sign removes the stick-slip.
    assert!((ripple("A + FF reference sign") / a - 1.0).abs() < 0.05);
    assert!(
        get(&low, "A + FF reference sign", "limit_cycle")
            .as_bool()
            .unwrap()
    );
    for s in ["A + FF measured", "A + FF 70 %", "A + LuGre observer"] {
        assert!(ripple(s) < 1e-2 * a, "{s}: {}", ripple(s));
        assert_eq!(f(&low, s, "stick_phases"), 0.0, "{s}");
    }
    // Over-compensation: a sustained oscillation without sticking.
    assert!(get(&low, "A + FF 130 %", "oscillation").as_bool().unwrap());
    assert_eq!(f(&low, "A + FF 130 %", "stick_phases"), 0.0);
    // The Coulomb + viscous model leaves the Stribeck hump: worse than A.
    assert!(ripple("A + Coulomb-viscous FF") > a);

    let rest = sc("compensation at rest");
    let q = 1e-6;
    assert!(get(&rest, "A", "limit_cycle").as_bool().unwrap());
    for s in ["A + integrator freeze", "A + dead band"] {
        assert!(get(&rest, s, "limit_cycle").as_bool().unwrap(), "{s}");
    }
    assert!(!get(&rest, "A + knock", "limit_cycle").as_bool().unwrap());
    assert!(f(&rest, "A + knock", "final_error").abs() <= q);

    let mv = sc("compensation in a move");
    let iae = |s: &str| f(&mv, s, "iae");
    assert!(iae("A + speed FF") < iae("A") / 20.0);
    // Acceleration and friction feedforward add little beyond the speed feedforward (within 5 %).
    for s in [
        "A + speed and acceleration FF",
        "A + reference and friction FF",
    ] {
        assert!((iae(s) / iae("A + speed FF") - 1.0).abs() < 0.05, "{s}");
    }
}

/// The Chromium to render with: `STICTION_CHROMIUM`, else `chromium` on the PATH or Debian's
/// `/usr/bin/chromium`. `None` when there is none.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("STICTION_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|d| d.join("chromium"))
        .chain([PathBuf::from("/usr/bin/chromium")])
        .find(|p| p.is_file())
}

/// `html` with the script `check` put first in its head, loaded in headless Chromium at
/// 1400 x 1000 px from a file in `dir`: the JSON the script writes into `<pre id="stiction-check">`.
/// `None`, with a line saying the check was skipped, where there is no Chromium, unless
/// `STICTION_REQUIRE_BROWSER` is set (CI), which makes that a failure.
fn checked_in_chromium(html: &str, check: &str, dir: &Path) -> Option<Value> {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("STICTION_REQUIRE_BROWSER").is_none(),
            "STICTION_REQUIRE_BROWSER is set but no chromium was found"
        );
        eprintln!("browser check skipped: no chromium (install Debian's chromium to run it)");
        return None;
    };
    let head = html.find("<head>").expect("a head") + "<head>".len();
    let page = dir.join("checked.html");
    std::fs::write(&page, format!("{}{check}{}", &html[..head], &html[head..])).unwrap();
    let out = std::process::Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--window-size=1400,1000",
            "--virtual-time-budget=20000",
            "--dump-dom",
        ])
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    let a = dom
        .find("<pre id=\"stiction-check\">")
        .expect("the page check ran")
        + "<pre id=\"stiction-check\">".len();
    let b = a + dom[a..].find("</pre>").unwrap();
    let json = dom[a..b]
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    Some(serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}")))
}

/// The page check run inside the browser: errors are collected from the first script on, then,
/// once the page has loaded (every `<details>` opened), the layout at the window's width is
/// measured and written into the page as JSON, which `--dump-dom` prints.
const PAGE_CHECK: &str = r#"<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type)), true);
const __consoleError = console.error;
console.error = (...a) => { window.__errors.push(a.join(' ')); __consoleError(...a); };
window.addEventListener('load', () => {
  document.querySelectorAll('details').forEach(d => d.open = true);
  const vw = document.documentElement.clientWidth;
  const tables = [...document.querySelectorAll('table')].map(t => {
    const r = t.getBoundingClientRect();
    return { right: r.right, width: r.width };
  });
  const figures = [...document.querySelectorAll('figure')].map(f => {
    const s = f.querySelector('svg');
    if (!s) return { svg: false };
    const r = s.getBoundingClientRect();
    return { svg: true, width: r.width, height: r.height,
             marks: s.querySelectorAll('path, polyline, line, circle, rect').length };
  });
  const out = document.createElement('pre');
  out.id = 'stiction-check';
  out.textContent = JSON.stringify({
    viewport: vw, page_width: document.documentElement.scrollWidth,
    tables, figures, errors: window.__errors });
  document.body.appendChild(out);
});
</script>"#;

/// `report.html` in headless Chromium at 1400 px: every figure is there and drawn, no console or
/// page error, no table wider than the viewport, no horizontal scrolling. Skipped (and said so)
/// without Chromium, unless `STICTION_REQUIRE_BROWSER` is set (CI), which makes that a failure.
#[test]
fn report_renders_in_headless_chromium_at_1400_px() {
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("o");
    bin().arg("compare").arg("--out").arg(&o).assert().success();
    let html = std::fs::read_to_string(o.join("report.html")).unwrap();
    let Some(v) = checked_in_chromium(&html, PAGE_CHECK, tmp.path()) else {
        return;
    };
    let errors = v["errors"].as_array().unwrap();
    assert!(errors.is_empty(), "page errors: {errors:?}");
    let vw = v["viewport"].as_f64().unwrap();
    assert!(vw > 1300.0 && vw <= 1400.0, "viewport {vw}");
    assert!(
        v["page_width"].as_f64().unwrap() <= vw,
        "the page scrolls sideways"
    );
    let tables = v["tables"].as_array().unwrap();
    assert!(tables.len() >= 3 * 9, "{} tables", tables.len());
    for (i, t) in tables.iter().enumerate() {
        assert!(
            t["right"].as_f64().unwrap() <= vw + 0.5,
            "table {i} is wider than the page: {t}"
        );
    }
    let figures = v["figures"].as_array().unwrap();
    assert!(figures.len() >= 9, "{} figures", figures.len());
    for (i, f) in figures.iter().enumerate() {
        assert!(f["svg"].as_bool().unwrap(), "figure {i} has no svg");
        assert!(
            f["width"].as_f64().unwrap() > 100.0 && f["height"].as_f64().unwrap() > 100.0,
            "figure {i} is not drawn: {f}"
        );
        assert!(
            f["marks"].as_f64().unwrap() > 10.0,
            "figure {i} is empty: {f}"
        );
    }
}

/// `stiction init` writes the starter scenario (default `drive.toml`), which runs as written, and
/// never overwrites a file.
#[test]
fn init_writes_a_starter_that_runs_and_never_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let said = stdout_ok(bin().current_dir(root).arg("init"));
    let f = root.join("drive.toml");
    assert!(said.starts_with("wrote drive.toml"), "{said}");
    assert!(
        said.contains("stiction simulate drive.toml --out out/drive"),
        "{said}"
    );
    let text = std::fs::read_to_string(&f).unwrap();
    // An SI drive from a data sheet, a test, A, B with the observer, C, one compensation method.
    for key in [
        "system = \"rotary\"",
        "rated_speed = ",
        "rated_torque = ",
        "inertia = ",
        "encoder_counts = ",
        "sample_time = ",
        "[reference]",
        "kind = \"standard\"",
        "estimator = \"observer\"",
        "kind = \"disturbance-observer\"",
        "[structure.friction_feedforward]",
    ] {
        assert!(text.contains(key), "starter lacks {key}");
    }
    let sc = stiction_workbench::load(&f).unwrap();
    assert_eq!(sc.structures.len(), 4);
    assert!(!sc.units.is_per_unit());
    // It runs as written: design and simulate succeed, every structure writes its CSV.
    stdout_ok(bin().current_dir(root).args(["design", "drive.toml"]));
    let out = root.join("out/drive");
    stdout_ok(bin().arg("simulate").arg(&f).arg("--out").arg(&out));
    for csv in [
        "a.csv",
        "b-observer.csv",
        "c.csv",
        "a-friction-feedforward.csv",
    ] {
        assert!(out.join(csv).is_file(), "{csv}");
    }
    // A second init refuses: exit 2, a clear message, nothing on stdout, the file untouched.
    std::fs::write(&f, "# my edits\n").unwrap();
    for args in [vec!["init"], vec!["init", "drive.toml"]] {
        let o = bin().current_dir(root).args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(o.stdout.is_empty());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("drive.toml already exists; stiction init never overwrites a file"),
            "{err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "# my edits\n");
    // Another name is written as given.
    stdout_ok(bin().current_dir(root).args(["init", "axis 2.toml"]));
    assert_eq!(
        std::fs::read_to_string(root.join("axis 2.toml")).unwrap(),
        text
    );
}

/// `--quiet`: no tables, the files written as usual; errors still said.
#[test]
fn quiet_prints_only_errors() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "good.toml", GOOD);
    let out = dir.path().join("sim");
    let o = bin()
        .arg("simulate")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty());
    assert!(out.join("a.csv").is_file() && out.join("metrics.json").is_file());
    let cmp = dir.path().join("cmp");
    let o = bin()
        .arg("compare")
        .arg(&f)
        .arg("--out")
        .arg(&cmp)
        .arg("-q")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty());
    assert!(cmp.join("report.html").is_file());
    let bad = write(
        dir.path(),
        "bad.toml",
        &GOOD.replace("tm = 0.1", "tm = -1.0"),
    );
    let o = bin()
        .arg("simulate")
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("b"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    assert!(String::from_utf8_lossy(&o.stderr).contains("drive.tm must be > 0, got -1"));
}

/// Terminal tables are at most 120 characters wide: a scenario of 10 structures (the 9 of
/// compensation-low-speed.toml and B with the observer) splits its "all metrics" table into
/// blocks of columns (each with the metric names), and every structure's value of every metric
/// is still there once; `--width 0` puts each table in one block.
#[test]
fn terminal_tables_fit_120_columns() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(scenarios_dir().join("compensation-low-speed.toml")).unwrap();
    let f = write(
        dir.path(),
        "ten.toml",
        &format!(
            "{src}\n[[structure]]\nname = \"B observer\"\nkind = \"acceleration-feedback\"\n\
             estimator = \"observer\"\n"
        ),
    );
    let text = stdout_ok(
        bin()
            .arg("simulate")
            .arg(&f)
            .arg("--out")
            .arg(dir.path().join("o")),
    );
    let widest = text.lines().map(|l| l.chars().count()).max().unwrap();
    assert!(widest <= 120, "{widest}:\n{text}");
    let sc = stiction_workbench::load(&f).unwrap();
    assert_eq!(sc.structures.len(), 10);
    let all = &text[text.find("all metrics\n").unwrap()..];
    for metric in stiction_workbench::metrics::FIELD_NAMES {
        let cells: usize = all
            .lines()
            .filter(|l| l.split_whitespace().next() == Some(metric))
            .map(|l| l.split_whitespace().count() - 1)
            .sum();
        assert_eq!(cells, 10, "{metric}: one value per structure\n{all}");
    }
    let blocks = all.lines().filter(|l| l.starts_with("metric ")).count();
    assert!(blocks >= 2, "{all}");
    for s in &sc.structures {
        assert!(all.contains(&s.name), "{} not in a header:\n{all}", s.name);
    }
    // The design table of the same scenario too.
    let design = stdout_ok(bin().arg("design").arg(&f));
    let widest = design.lines().map(|l| l.chars().count()).max().unwrap();
    assert!(widest <= 120, "{widest}:\n{design}");
    // No limit: one block, wider than 120.
    let wide = stdout_ok(
        bin()
            .arg("simulate")
            .arg(&f)
            .arg("--out")
            .arg(dir.path().join("o"))
            .args(["--width", "0"]),
    );
    let all = &wide[wide.find("all metrics\n").unwrap()..];
    assert_eq!(all.lines().filter(|l| l.starts_with("metric ")).count(), 1);
    assert!(wide.lines().any(|l| l.chars().count() > 120));
}
