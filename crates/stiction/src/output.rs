//! File formats (CSV, JSON, terminal tables) and the atomic output directory.

use std::path::{Path, PathBuf};

use stiction_design::Design;
use stiction_workbench::export::{csv, scenario_json};
use stiction_workbench::{Failure, ScenarioResult, slug};

/// A plain text table (first column left-aligned, the rest right-aligned).
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let nc = header.len();
    let mut w: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for r in rows {
        for (j, c) in r.iter().enumerate().take(nc) {
            w[j] = w[j].max(c.chars().count());
        }
    }
    let mut s = String::new();
    let line = |s: &mut String, cells: &[String]| {
        for (j, c) in cells.iter().enumerate().take(nc) {
            let pad = w[j] - c.chars().count();
            if j == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        s.push('\n');
    };
    line(
        &mut s,
        &header.iter().map(|h| h.to_string()).collect::<Vec<_>>(),
    );
    let total: usize = w.iter().sum::<usize>() + 2 * (nc - 1);
    s.push_str(&"-".repeat(total));
    s.push('\n');
    for r in rows {
        line(&mut s, r);
    }
    s
}

/// The filter constants a design uses (`TF1 = 2.00e-3, ...`), `-` for none.
pub fn filters(d: &Design) -> String {
    let f = &d.filters;
    let parts: Vec<String> = [("TF1", f.tf1), ("TF2", f.tf2), ("Teo", f.teo), ("TF", f.tf)]
        .iter()
        .filter_map(|(n, v)| v.map(|v| format!("{n} = {}", cell(Some(v)))))
        .collect();
    if parts.is_empty() {
        "-".into()
    } else {
        parts.join(", ")
    }
}

/// Short numeric cell: 3 significant digits, `-` for `None`.
pub fn cell(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(0.0) => "0".into(),
        Some(x) if x.fract() == 0.0 && x.abs() < 1e6 => format!("{x}"),
        Some(x) if (1e-2..1e4).contains(&x.abs()) => format!("{x:.3}"),
        Some(x) => format!("{x:.2e}"),
    }
}

/// Columns of the main metrics table.
pub const MAIN_COLUMNS: [(&str, &str); 10] = [
    ("IAE", "iae"),
    ("max|e|", "max_abs_error"),
    ("ss err", "steady_state_error"),
    ("stick", "stick_phases"),
    ("stuck s", "stuck_time"),
    ("cycle amp", "limit_cycle_amplitude"),
    ("ripple rms", "speed_ripple_rms"),
    ("flat s", "flat_spot_duration"),
    ("load peak", "load_peak_deviation"),
    ("m1R noise", "torque_noise_rms"),
];

/// Rows of the main table for one scenario.
pub fn main_rows(sr: &ScenarioResult) -> Vec<Vec<String>> {
    sr.structures
        .iter()
        .map(|r| {
            let f = r.metrics.fields();
            let get = |key: &str| f.iter().find(|(k, _)| *k == key).and_then(|(_, v)| *v);
            let mut row = vec![r.run.structure.clone()];
            row.extend(MAIN_COLUMNS.iter().map(|(_, k)| cell(get(k))));
            row
        })
        .collect()
}

/// The main table of one scenario as text.
pub fn main_table(sr: &ScenarioResult) -> String {
    let mut h = vec!["structure"];
    h.extend(MAIN_COLUMNS.iter().map(|(t, _)| *t));
    table(&h, &main_rows(sr))
}

/// Every metric of one scenario (one row per metric, one column per structure), the terminal's
/// counterpart of the report's "All metrics"; `-` where a metric does not apply.
pub fn all_metrics_table(sr: &ScenarioResult) -> String {
    let mut h = vec!["metric"];
    h.extend(sr.structures.iter().map(|r| r.run.structure.as_str()));
    let fields: Vec<_> = sr.structures.iter().map(|r| r.metrics.fields()).collect();
    let rows: Vec<Vec<String>> = stiction_workbench::metrics::FIELD_NAMES
        .iter()
        .map(|name| {
            let mut row = vec![(*name).to_string()];
            let get =
                |f: &[(&str, Option<f64>)]| f.iter().find(|(k, _)| k == name).and_then(|(_, v)| *v);
            row.extend(fields.iter().map(|f| match (*name, get(f)) {
                ("limit_cycle", Some(v)) => (if v != 0.0 { "yes" } else { "no" }).into(),
                (_, v) => cell(v),
            }));
            row
        })
        .collect();
    table(&h, &rows)
}

/// Checks `--out` before anything runs: it must name a directory (not `.` or `..`), not be an
/// existing file, and its nearest existing ancestor must be a directory (missing parents are
/// created by [`write_atomic`]).
pub fn check_out(dir: &Path) -> Result<(), Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Input(format!(
            "--out {} exists and is not a directory",
            dir.display()
        )));
    }
    if dir.file_name().is_none() {
        return Err(Failure::Input(format!(
            "--out {} must name a directory (not `.` or `..`)",
            dir.display()
        )));
    }
    if let Some(a) = dir.ancestors().skip(1).find(|a| a.exists())
        && !a.is_dir()
    {
        return Err(Failure::Input(format!(
            "--out {}: {} is not a directory",
            dir.display(),
            a.display()
        )));
    }
    Ok(())
}

/// Writes `files` (name, contents) into `dir` atomically: everything goes into a fresh temporary
/// directory beside `dir`, which then replaces `dir`. On any failure nothing is left behind and an
/// existing `dir` is untouched.
pub fn write_atomic(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), Failure> {
    let io = |what: &str, p: &Path, e: std::io::Error| {
        Failure::Run(format!("{what} {}: {e}", p.display()))
    };
    check_out(dir)?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // `--out out/reversal` on a fresh checkout: the parent is created, only after every run succeeded.
    std::fs::create_dir_all(&parent).map_err(|e| io("cannot create", &parent, e))?;
    let base = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent.join(format!(".{base}.tmp-{}", std::process::id()));
    let old = parent.join(format!(".{base}.old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).map_err(|e| io("cannot create", &tmp, e))?;
    let result = (|| {
        for (name, data) in files {
            let p = tmp.join(name);
            std::fs::write(&p, data).map_err(|e| io("cannot write", &p, e))?;
        }
        if dir.exists() {
            std::fs::rename(dir, &old).map_err(|e| io("cannot move aside", dir, e))?;
            if let Err(e) = std::fs::rename(&tmp, dir) {
                let _ = std::fs::rename(&old, dir);
                return Err(io("cannot rename into", dir, e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&tmp, dir).map_err(|e| io("cannot rename into", dir, e))?;
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// `<slug>.csv` per structure, `metrics.json`, `<scenario-slug>.svg`.
pub fn simulate_files(sr: &ScenarioResult, svg: String) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = sr
        .structures
        .iter()
        .map(|r| {
            (
                format!("{}.csv", slug(&r.run.structure)),
                csv(&sr.scenario, r).into_bytes(),
            )
        })
        .collect();
    let mut js = serde_json::to_string_pretty(&scenario_json(sr)).unwrap_or_default();
    js.push('\n');
    files.push(("metrics.json".into(), js.into_bytes()));
    files.push((format!("{}.svg", slug(&sr.scenario.name)), svg.into_bytes()));
    files
}

/// Short label of a scenario: its name up to the first ` (`.
pub fn short_name(name: &str) -> &str {
    name.split(" (").next().unwrap_or(name)
}

/// The study's main table: one row per structure, one column per scenario holding that
/// scenario's headline metric. `None` unless every scenario has the same structures.
pub fn study_rows(results: &[ScenarioResult]) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let first = results.first()?;
    let names: Vec<&str> = first
        .structures
        .iter()
        .map(|r| r.run.structure.as_str())
        .collect();
    let same = results.iter().all(|r| {
        r.structures.len() == names.len()
            && r.structures
                .iter()
                .zip(&names)
                .all(|(a, b)| a.run.structure == *b)
    });
    if !same {
        return None;
    }
    let mut header = vec!["structure".to_string()];
    header.extend(
        results
            .iter()
            .map(|r| short_name(&r.scenario.name).to_string()),
    );
    let rows = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let mut row = vec![n.to_string()];
            row.extend(
                results
                    .iter()
                    .map(|r| cell(r.structures[i].metrics.get(&r.scenario.headline))),
            );
            row
        })
        .collect();
    Some((header, rows))
}

/// Which metric each column of [`study_rows`] shows.
pub fn study_legend(results: &[ScenarioResult]) -> String {
    results
        .iter()
        .map(|r| format!("{}: {}", short_name(&r.scenario.name), r.scenario.headline))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The main table as text (empty if the scenarios do not share their structures).
pub fn study_table(results: &[ScenarioResult]) -> String {
    match study_rows(results) {
        Some((h, rows)) => {
            let hr: Vec<&str> = h.iter().map(String::as_str).collect();
            format!(
                "main table (headline metric per scenario; - = does not occur)\n{}columns: {}\n",
                table(&hr, &rows),
                study_legend(results)
            )
        }
        None => String::new(),
    }
}
