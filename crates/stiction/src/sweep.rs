//! `stiction sweep` and `stiction merge`: a scenario over a grid or seeded draws of its numeric
//! keys (the workbench's `sweep` module), written as the table (CSV, Parquet), `summary.json`,
//! the heat maps and `report.html`; the shards of a sweep merged into the outputs of one run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use stiction_workbench::Failure;
use stiction_workbench::sweep::{
    Finished, Merge, Output, Param, Range, Shard, Spec, Status, Sweep, SweepError,
};

use crate::output::{Out, Staging, sig3};
use crate::report::{esc, html_table, page_start};

/// A sweep error as a command's failure: bad input (exit 2) names the option it came from.
fn failure(e: SweepError) -> Failure {
    let msg = match &e {
        SweepError::Param { .. } => format!("--param {e}"),
        SweepError::Shard(_) => format!("--shard: {e}"),
        SweepError::Metric(_) => format!("--metric: {e}"),
        _ => e.to_string(),
    };
    if e.is_input_error() {
        Failure::Input(msg)
    } else {
        Failure::Run(msg)
    }
}

/// The options of `stiction sweep`.
pub struct SweepArgs<'a> {
    /// The scenario file.
    pub file: &'a Path,
    /// `--param KEY=RANGE`, in order.
    pub params: &'a [String],
    /// `--samples`.
    pub samples: Option<usize>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--metric` (default: the scenario's headline).
    pub metric: Option<&'a str>,
    /// `--shard I/N`.
    pub shard: Option<&'a str>,
    /// `--out`.
    pub out: &'a Path,
    /// `--force`.
    pub force: bool,
    /// `--quiet`.
    pub quiet: bool,
}

/// `stiction sweep`: every bad input (the file, each parameter, the metric, the shard, the
/// output folder) is refused before the first point runs.
pub fn sweep(a: &SweepArgs) -> Result<String, Failure> {
    let params = a
        .params
        .iter()
        .map(|p| Param::parse(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(failure)?;
    let spec = Spec::new(params, a.samples, a.seed).map_err(failure)?;
    let shard = a
        .shard
        .map(Shard::parse)
        .transpose()
        .map_err(failure)?
        .unwrap_or(Shard::ALL);
    let (sweep, inputs) = Sweep::load(a.file, spec).map_err(failure)?;
    let metric = a
        .metric
        .map_or_else(|| sweep.nominal().headline.clone(), str::to_string);
    let setup = crate::report::setup_text(sweep.nominal());
    let header = sweep.header(&metric, &setup).map_err(failure)?;
    let dest = Out {
        dir: a.out,
        force: a.force,
        inputs: &inputs,
    };
    let staging = dest.begin()?;
    let mut output = Output::create(&staging.path(""), header, shard).map_err(failure)?;
    let total = stiction_workbench::sweep::shard_points(shard, sweep.spec().points());
    let bar = crate::progress::Bar::new(total, "points", a.quiet);
    sweep
        .run(shard, &|_| bar.inc(), &mut |rows| output.push(&rows))
        .map_err(failure)?;
    drop(bar);
    let fin = output.finish().map_err(failure)?;
    finish(&staging, &fin)?;
    staging.commit()?;
    Ok(terminal(&fin, a.out))
}

/// `stiction merge`: the shards' outputs, read back row by row in point order, written as the
/// outputs of one unsharded run.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<String, Failure> {
    let m = Merge::open(dirs).map_err(failure)?;
    let inputs = m.inputs();
    let dest = Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    let staging = dest.begin()?;
    let mut output =
        Output::create(&staging.path(""), m.header().clone(), Shard::ALL).map_err(failure)?;
    m.run(&mut |rows| output.push(&rows)).map_err(failure)?;
    let fin = output.finish().map_err(failure)?;
    finish(&staging, &fin)?;
    staging.commit()?;
    Ok(terminal(&fin, out))
}

/// The figures and the report, beside the table and the summary.
fn finish(staging: &Staging, fin: &Finished) -> Result<(), Failure> {
    let figures = crate::plot::heat::figures(fin).map_err(Failure::Run)?;
    for f in &figures {
        staging.write(&f.file, f.svg.as_bytes())?;
    }
    staging.write("report.html", report(fin, &figures).as_bytes())
}

/// A parameter in words.
fn range_text(p: &Param, spec: &Spec) -> String {
    match p.range {
        Range::Grid { start, n: 1, .. } => format!("the one value {}", sig3(start)),
        Range::Grid { start, stop, n } => format!(
            "{n} values from {} to {} (evenly spaced, both included)",
            sig3(start),
            sig3(stop)
        ),
        Range::Uniform { lo, hi } => format!(
            "uniform on [{}, {}), {} draws, seed {}",
            sig3(lo),
            sig3(hi),
            spec.samples().unwrap_or(0),
            spec.seed().unwrap_or(1)
        ),
        Range::Normal { mean, std } => format!(
            "normal, mean {}, standard deviation {}, {} draws, seed {}",
            sig3(mean),
            sig3(std),
            spec.samples().unwrap_or(0),
            spec.seed().unwrap_or(1)
        ),
    }
}

/// The summary table: one row per structure.
fn summary_rows(fin: &Finished) -> (Vec<String>, Vec<Vec<String>>) {
    let h = &fin.header;
    let keys = h.keys();
    let unit = h
        .metric_unit
        .as_ref()
        .map_or(String::new(), |u| format!(" [{u}]"));
    let mut header: Vec<String> = vec!["structure".into()];
    header.extend(Status::ALL.iter().map(|s| s.as_str().to_string()));
    header.push("applies".into());
    header.push(format!("worst {}{unit}", h.metric));
    header.push(format!("worst at ({})", keys.join(", ")));
    header.push(format!("p95 |{}|{unit}", h.metric));
    header.push(format!("mean{unit}"));
    let rows = fin
        .summaries
        .iter()
        .map(|s| {
            let mut r = vec![s.name.clone()];
            r.extend(s.counts.iter().map(|c| c.to_string()));
            r.push(s.applies.to_string());
            match &s.worst {
                Some(w) => {
                    r.push(sig3(w.value));
                    let at: Vec<String> = w.values.iter().map(|v| sig3(*v)).collect();
                    r.push(format!("{} (point {})", at.join(", "), w.point));
                }
                None => r.extend(["-".to_string(), "-".to_string()]),
            }
            r.push(s.p95.map_or("-".into(), sig3));
            r.push(s.mean.map_or("-".into(), sig3));
            r
        })
        .collect();
    (header, rows)
}

/// `report.html`: what was swept, the summary, the first failures and the figures.
fn report(fin: &Finished, figures: &[crate::plot::Figure]) -> String {
    let h = &fin.header;
    let spec = &h.spec;
    let mut s = page_start(&format!("stiction sweep: {}", h.scenario));
    let _ = writeln!(
        s,
        "<h1>Sweep: {}</h1>\n<p class=\"note\">All results are <b>simulated</b>: every structure \
         designed and simulated at every point. Scenario file <code>{}</code>; as written: {}.</p>",
        esc(&crate::report::labelled(&h.scenario)),
        esc(&h.file),
        esc(&h.setup)
    );
    if !h.description.is_empty() {
        let _ = writeln!(s, "<p>{}</p>", esc(&h.description));
    }
    let rows: Vec<Vec<String>> = spec
        .params()
        .iter()
        .map(|p| vec![p.key.as_str().to_string(), range_text(p, spec)])
        .collect();
    s.push_str("<h2>Parameters</h2>\n");
    s.push_str(&html_table(&["key", "values"], &rows));
    let n = h.structures.len();
    let mut note = format!(
        "{} points (the grid, the first key varying slowest{}) \u{d7} {n} structures.",
        spec.points(),
        if spec.samples().is_some() {
            ", times the draws at each grid point; draw s uses the same random numbers at every \
             grid point"
        } else {
            ""
        }
    );
    if !fin.shard.is_all() {
        let _ = write!(
            note,
            " This folder is shard {}/{}: the points i with i mod {} = {} \
             ({} points); <code>stiction merge</code> combines the shards.",
            fin.shard.index,
            fin.shard.count,
            fin.shard.count,
            fin.shard.index,
            stiction_workbench::sweep::shard_points(fin.shard, spec.points())
        );
    }
    let _ = writeln!(s, "<p class=\"note\">{note}</p>");
    let _ = writeln!(
        s,
        "<h2>Summary: {}</h2>\n<p class=\"note\">Rows per status (ok; invalid: the point's \
         value refused, as the scenario file would be; impossible: no design; failed: the run \
         diverged). Worst: {}. p95: {}. Mean: over the points where the metric applies (of a flag such as \
         limit_cycle, the share of points where it is true).</p>",
        esc(&h.metric),
        esc(stiction_workbench::sweep::WORST_CASE),
        esc(stiction_workbench::sweep::PERCENTILE)
    );
    let (head, rows) = summary_rows(fin);
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    s.push_str(&html_table(&head, &rows));
    let failures: Vec<Vec<String>> = fin
        .summaries
        .iter()
        .filter_map(|st| {
            st.first_failure.as_ref().map(|f| {
                vec![
                    st.name.clone(),
                    f.point.to_string(),
                    f.status.as_str().to_string(),
                    f.message.clone(),
                ]
            })
        })
        .collect();
    if !failures.is_empty() {
        s.push_str(
            "<h3>First point not ok, per structure</h3>\n<p class=\"note\">Every such point is \
             in <code>points.csv</code> with its status and message.</p>",
        );
        s.push_str(&html_table(
            &["structure", "point", "status", "message"],
            &failures,
        ));
    }
    if !figures.is_empty() {
        s.push_str("<h2>Figures</h2>\n");
    }
    for f in figures {
        let _ = writeln!(
            s,
            "<figure>{}<figcaption class=\"note\">{} (<code>{}</code>)</figcaption></figure>",
            crate::report::inline_svg(&f.svg),
            esc(&f.caption),
            esc(&f.file)
        );
    }
    s.push_str(
        "<p class=\"note\">Data: <code>points.csv</code> and <code>points.parquet</code> (one row \
         per point and structure: the point, each key's value, the structure, its status and \
         message, every metric), <code>summary.json</code> (this summary and the sweep's \
         description).</p>\n</body></html>\n",
    );
    s
}

/// The terminal's summary.
fn terminal(fin: &Finished, out: &Path) -> String {
    let (head, rows) = summary_rows(fin);
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    format!(
        "{}: {} points{}\n{}wrote {} to {}\n",
        fin.header.scenario,
        fin.header.spec.points(),
        if fin.shard.is_all() {
            String::new()
        } else {
            format!(", shard {}/{}", fin.shard.index, fin.shard.count)
        },
        crate::output::table(&head, &rows),
        "points.csv, points.parquet, summary.json, report.html",
        out.display()
    )
}
