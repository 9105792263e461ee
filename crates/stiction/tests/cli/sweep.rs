//! End-to-end tests of `stiction sweep` and `stiction merge`: the grid and the draws as stated,
//! the same bytes whatever the thread count and however the sweep is sharded, impossible and
//! invalid points recorded, bad parameters refused before anything is written, the summary
//! against the table.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::{bin, checked_in_chromium};

/// A short position step with hunting (Karnopp friction, mS > mC) and three structures; B's `te`
/// is given so that a sweep of it can make its design impossible.
const SCENARIO: &str = r#"name = "sweep test"
duration = 0.3

[drive]
sample_time = 0.002

[friction]
model = "karnopp"
static = 0.15
coulomb = 0.05

[reference]
shape = "step"
amplitude = 2e-5

[metrics]
headline = "iae"

[[structure]]
name = "A"
kind = "standard"

[[structure]]
name = "B/ideal"
kind = "acceleration-feedback"
estimator = "ideal"

[[structure]]
name = "C"
kind = "disturbance-observer"
"#;

fn scenario(dir: &Path) -> PathBuf {
    let p = dir.join("drive.toml");
    std::fs::write(&p, SCENARIO).unwrap();
    p
}

/// Runs `stiction sweep FILE ARGS --out OUT -q` with `threads` rayon threads; asserts success.
fn sweep(file: &Path, args: &[&str], out: &Path, threads: &str) {
    let o = bin()
        .arg("sweep")
        .arg(file)
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Every file of a folder with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs between {a:?} and {b:?}");
    }
}

/// The table as header and string cells.
fn table(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rd = csv::Reader::from_path(dir.join("points.csv")).unwrap();
    let header = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_grid_is_what_start_stop_n_says() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let out = tmp.path().join("o");
    sweep(
        &f,
        &[
            "--param",
            "drive.tm_error=-0.3:0.3:4",
            "--param",
            "friction.static=0.1:0.2:3",
            "--param",
            "structure[2].d2=0.4:9:1",
        ],
        &out,
        "2",
    );
    let (header, rows) = table(&out);
    assert_eq!(
        header[..7],
        [
            "point",
            "drive.tm_error",
            "friction.static",
            "structure[2].d2",
            "structure",
            "status",
            "message"
        ]
    );
    assert_eq!(header.len(), 7 + 26);
    assert_eq!(rows.len(), 4 * 3 * 3);
    // linspace(-0.3, 0.3, 4) and linspace(0.1, 0.2, 3), the first key slowest; N = 1 gives START.
    let step = 0.6 / 3.0;
    let tm: Vec<f64> = (0..4)
        .map(|k| if k == 3 { 0.3 } else { -0.3 + k as f64 * step })
        .collect();
    let st = [0.1, 0.1 + 0.05, 0.2];
    for (r, row) in rows.iter().enumerate() {
        let point = r / 3;
        assert_eq!(row[0], point.to_string());
        assert_eq!(row[1].parse::<f64>().unwrap(), tm[point / 3], "row {r}");
        assert_eq!(row[2].parse::<f64>().unwrap(), st[point % 3], "row {r}");
        assert_eq!(row[3], "0.4");
        assert_eq!(row[4], ["A", "B/ideal", "C"][r % 3]);
        assert_eq!(row[5], "ok", "{row:?}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["points"], 36 / 3);
    assert_eq!(s["params"][0]["grid"], "linspace");
    assert_eq!(s["shard"], Value::Null);
    assert_eq!(s["metric"], "iae");
    assert!(out.join("heatmap.a.svg").is_file());
    assert!(out.join("points.parquet").is_file());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("4 values from -0.300 to 0.300"),
        "the report states the grid"
    );
}

#[test]
fn seeded_draws_are_reproducible_byte_for_byte_and_stated() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let args = [
        "--param",
        "friction.static=uniform:0.08:0.2",
        "--param",
        "drive.tm_error=normal:0:0.1",
        "--samples",
        "40",
        "--seed",
        "7",
        "--metric",
        "limit_cycle",
    ];
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    sweep(&f, &args, &a, "2");
    sweep(&f, &args, &b, "1");
    assert_same_files(&a, &b);
    let mut other = args;
    other[7] = "8";
    sweep(&f, &other, &c, "2");
    assert_ne!(
        std::fs::read(a.join("points.csv")).unwrap(),
        std::fs::read(c.join("points.csv")).unwrap(),
        "another seed, other draws"
    );
    let s = json(&a.join("summary.json"));
    assert_eq!(s["params"][0]["distribution"], "uniform");
    assert_eq!(s["params"][0]["lo"], 0.08);
    assert_eq!(s["params"][1]["distribution"], "normal");
    assert_eq!(s["params"][1]["std"], 0.1);
    assert_eq!(
        (s["samples"].as_u64(), s["seed"].as_u64()),
        (Some(40), Some(7))
    );
    let (_, rows) = table(&a);
    assert_eq!(rows.len(), 40 * 3);
    for r in &rows {
        let v: f64 = r[1].parse().unwrap();
        assert!((0.08..0.2).contains(&v), "{v}");
    }
    let html = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert!(html.contains("uniform on [0.0800, 0.200), 40 draws, seed 7"));
    assert!(html.contains("normal, mean 0, standard deviation 0.100, 40 draws, seed 7"));
}

#[test]
fn the_same_bytes_with_one_and_two_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    // More points than one chunk, so that the chunks' order matters.
    let args = ["--param", "drive.tm_error=-0.3:0.3:600"];
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    sweep(&f, &args, &a, "1");
    sweep(&f, &args, &b, "2");
    assert_same_files(&a, &b);
    assert!(
        a.join("metric.svg").is_file(),
        "one key: the metric against it"
    );
}

#[test]
fn three_shards_merged_are_one_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let args = [
        "--param",
        "drive.tm_error=-0.5:0.5:5",
        "--param",
        "friction.static=0.02:0.3:4",
        "--param",
        "friction.coulomb=uniform:0.03:0.06",
        "--samples",
        "3",
    ];
    let whole = tmp.path().join("whole");
    sweep(&f, &args, &whole, "2");
    let mut shards = Vec::new();
    for i in 0..3 {
        let d = tmp.path().join(format!("part{i}"));
        let mut a = args.to_vec();
        let shard = format!("{i}/3");
        a.extend(["--shard", shard.as_str()]);
        sweep(&f, &a, &d, "2");
        let s = json(&d.join("summary.json"));
        assert_eq!(s["shard"]["index"], i);
        assert_eq!(s["shard"]["points"], 20);
        let (_, rows) = table(&d);
        assert!(rows.iter().all(|r| r[0].parse::<usize>().unwrap() % 3 == i));
        shards.push(d);
    }
    let merged = tmp.path().join("merged");
    // Any order of the folders.
    let o = bin()
        .arg("merge")
        .args([&shards[2], &shards[0], &shards[1]])
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "points.csv",
        "points.parquet",
        "summary.json",
        "report.html",
    ] {
        assert!(files(&merged).contains_key(name), "{name}");
    }
    assert_same_files(&whole, &merged);
    // A missing shard, a shard twice, another sweep's shard: bad input, nothing written.
    let refused = |dirs: &[&PathBuf], expect: &str| {
        let out = tmp.path().join("refused");
        let o = bin()
            .arg("merge")
            .args(dirs)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{dirs:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(expect), "{e}");
        assert!(!out.exists());
    };
    refused(&[&shards[0], &shards[1]], "shard 2/3 missing");
    refused(&[&shards[0], &shards[1], &shards[1]], "are both shard 1/3");
    let other = tmp.path().join("other");
    let mut a = args.to_vec();
    a[1] = "drive.tm_error=-0.5:0.4:5";
    a.extend(["--shard", "2/3"]);
    sweep(&f, &a, &other, "2");
    refused(
        &[&shards[0], &shards[1], &other],
        "are not shards of the same sweep",
    );
    refused(&[&whole, &shards[0]], "shard");
}

#[test]
fn impossible_and_invalid_points_are_recorded_not_fatal() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let out = tmp.path().join("o");
    // friction.static below the Coulomb level 0.05 is refused by the scenario's own rule; a te of
    // B so small that Km would be negative makes B's design impossible (A and C still run).
    sweep(
        &f,
        &[
            "--param",
            "friction.static=0.01:0.15:3",
            "--param",
            "structure[2].te=1e-6:0.02:2",
        ],
        &out,
        "2",
    );
    let (_, rows) = table(&out);
    assert_eq!(rows.len(), 3 * 2 * 3);
    // Columns: point, the two keys, structure, status, message, then the metrics.
    let status = |point: usize, s: usize| {
        let r = &rows[point * 3 + s];
        (r[4].clone(), r[5].clone())
    };
    for (s, row) in rows[..3].iter().enumerate() {
        let (st, msg) = status(0, s);
        assert_eq!(st, "invalid");
        assert!(
            msg.contains("friction.static must be >= friction.coulomb"),
            "{msg}"
        );
        assert!(row[6].is_empty(), "no metrics for an invalid point");
    }
    // Point 2: static 0.08, te = 1e-6.
    assert_eq!(status(2, 0).0, "ok");
    let (st, msg) = status(2, 1);
    assert_eq!(st, "impossible", "{msg}");
    assert!(!msg.is_empty());
    assert_eq!(status(3, 1).0, "ok", "te = 0.02 is possible");
    let s = json(&out.join("summary.json"));
    let b = &s["structures"][1];
    assert_eq!(b["status"]["invalid"], 2);
    assert_eq!(b["status"]["impossible"], 2);
    assert_eq!(b["status"]["ok"], 2);
    assert_eq!(b["first_failure"]["point"], 0);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("First point not ok"));
}

/// `stiction sweep ARGS` must exit 2 naming `expect`, and write nothing.
fn assert_bad_param(tmp: &Path, args: &[&str], expect: &[&str]) {
    let f = scenario(tmp);
    let out = tmp.join("never");
    let o = bin()
        .arg("sweep")
        .arg(&f)
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for x in expect {
        assert!(e.contains(x), "{args:?}: expected `{x}` in {e}");
    }
    assert!(!out.exists(), "nothing written for {args:?}");
    assert!(
        std::fs::read_dir(tmp).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".never")),
        "no staging folder left"
    );
}

#[test]
fn bad_params_exit_2_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    assert_bad_param(
        t,
        &["--param", "drive.tmerror=0:1:3"],
        &["--param drive.tmerror: unknown key drive.tmerror; did you mean drive.tm_error?"],
    );
    assert_bad_param(
        t,
        &["--param", "friction.model=0:1:3"],
        &["friction.model is not a number (it takes a string)"],
    );
    assert_bad_param(
        t,
        &["--param", "drive.tm_error=0:1:0"],
        &["--param drive.tm_error: N must be a whole number in [1, 1e6], got `0`"],
    );
    assert_bad_param(
        t,
        &["--param", "drive.tm_error=0:x:3"],
        &["drive.tm_error: STOP must be a finite number, got `x`"],
    );
    assert_bad_param(
        t,
        &["--param", "friction.static=uniform:0.2:0.1"],
        &["friction.static: uniform:LO:HI needs LO < HI"],
    );
    assert_bad_param(
        t,
        &["--param", "friction.static=normal:0.2:-1"],
        &["friction.static: normal:MEAN:STD needs STD > 0"],
    );
    assert_bad_param(
        t,
        &["--param", "friction.static=uniform:0.1:0.2"],
        &["needs the number of draws"],
    );
    assert_bad_param(
        t,
        &["--param", "structure[4].km=0:1:3"],
        &["structure[4]", "N must be in [1, 3]"],
    );
    assert_bad_param(
        t,
        &["--param", "cogging.amplitude=0:1:3"],
        &["cogging.amplitude", "periods"],
    );
    assert_bad_param(
        t,
        &[
            "--param",
            "drive.tm_error=0:1:1000",
            "--param",
            "friction.static=0.1:0.2:1001",
        ],
        &["1001000 points", "at most 1e6"],
    );
    assert_bad_param(
        t,
        &["--param", "drive.tm_error=0:1:3", "--metric", "iea"],
        &["--metric", "did you mean iae?"],
    );
    assert_bad_param(
        t,
        &["--param", "drive.tm_error=0:1:3", "--shard", "3/3"],
        &["--shard", "I in [0, N - 1]"],
    );
}

#[test]
fn the_summary_is_the_worst_case_and_the_p95_of_the_table() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let out = tmp.path().join("o");
    sweep(
        &f,
        &[
            "--param",
            "drive.tm_error=-0.4:0.4:9",
            "--param",
            "friction.static=0.02:0.25:5",
            "--metric",
            "final_error",
        ],
        &out,
        "2",
    );
    let (header, rows) = table(&out);
    let col = header.iter().position(|h| h == "final_error").unwrap();
    let s = json(&out.join("summary.json"));
    for (k, name) in ["A", "B/ideal", "C"].iter().enumerate() {
        let mine: Vec<(usize, f64)> = rows
            .iter()
            .filter(|r| r[3] == *name && r[4] == "ok" && !r[col].is_empty())
            .map(|r| (r[0].parse().unwrap(), r[col].parse().unwrap()))
            .collect();
        let mut mags: Vec<f64> = mine.iter().map(|(_, v)| v.abs()).collect();
        mags.sort_by(f64::total_cmp);
        let rank = (95 * mags.len()).div_ceil(100);
        let worst = mine
            .iter()
            .fold(None::<(usize, f64)>, |w, &(p, v)| match w {
                Some((_, x)) if x.abs() >= v.abs() => w,
                _ => Some((p, v)),
            })
            .unwrap();
        let got = &s["structures"][k];
        assert_eq!(got["name"], *name);
        assert_eq!(got["applies"], mine.len());
        assert_eq!(got["p95"].as_f64().unwrap(), mags[rank - 1]);
        assert_eq!(got["worst"]["point"], worst.0);
        assert_eq!(got["worst"]["value"].as_f64().unwrap(), worst.1);
        assert_eq!(got["status"]["invalid"], 9, "static 0.02 < coulomb 0.05");
        let mean = mine.iter().map(|(_, v)| v).sum::<f64>() / mine.len() as f64;
        assert_eq!(got["mean"].as_f64().unwrap(), mean);
    }
}

#[test]
fn out_is_refused_before_any_point_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let user = tmp.path().join("mine");
    std::fs::create_dir(&user).unwrap();
    std::fs::write(user.join("notes.txt"), "keep").unwrap();
    let o = bin()
        .arg("sweep")
        .arg(&f)
        .args(["--param", "drive.tm_error=0:0.1:2", "--out"])
        .arg(&user)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(user.join("notes.txt")).unwrap(),
        "keep"
    );
    // The scenario file inside --out: refused even with --force.
    let o = bin()
        .arg("sweep")
        .arg(&f)
        .args(["--param", "drive.tm_error=0:0.1:2", "--force", "--out"])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(f.is_file());
}

/// The sweep's `report.html` in headless Chromium at 1400 px: no page error, no table wider than
/// the window, every figure drawn. Skipped without Chromium unless `STICTION_REQUIRE_BROWSER`.
#[test]
fn the_sweep_report_renders_in_headless_chromium() {
    let tmp = tempfile::tempdir().unwrap();
    let f = scenario(tmp.path());
    let out = tmp.path().join("o");
    sweep(
        &f,
        &[
            "--param",
            "drive.tm_error=-0.3:0.3:5",
            "--param",
            "friction.static=0.02:0.3:5",
        ],
        &out,
        "2",
    );
    let check = r#"<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type)), true);
window.addEventListener('load', () => {
  const vw = document.documentElement.clientWidth;
  const tables = [...document.querySelectorAll('table')].map(t => t.getBoundingClientRect().right);
  const figures = [...document.querySelectorAll('figure svg')].map(s => {
    const r = s.getBoundingClientRect();
    return { width: r.width, height: r.height, cells: s.querySelectorAll('rect.cell').length };
  });
  const out = document.createElement('pre');
  out.id = 'stiction-check';
  out.textContent = JSON.stringify({ viewport: vw, page_width: document.documentElement.scrollWidth,
    tables, figures, errors: window.__errors });
  document.body.appendChild(out);
});
</script>"#;
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let Some(v) = checked_in_chromium(&html, check, tmp.path()) else {
        return;
    };
    assert!(v["errors"].as_array().unwrap().is_empty(), "{v}");
    let vw = v["viewport"].as_f64().unwrap();
    assert!(
        v["page_width"].as_f64().unwrap() <= vw,
        "the page scrolls sideways"
    );
    for t in v["tables"].as_array().unwrap() {
        assert!(
            t.as_f64().unwrap() <= vw + 0.5,
            "a table wider than the page"
        );
    }
    let figures = v["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 3, "a heat map per structure");
    for f in figures {
        assert!(f["width"].as_f64().unwrap() > 300.0 && f["height"].as_f64().unwrap() > 200.0);
        assert_eq!(f["cells"], 25, "{f}");
    }
}
