//! Parameter sweeps and Monte Carlo robustness maps: a scenario's numeric keys varied over a grid
//! or seeded draws, every structure designed and simulated at every point, the results as one
//! tidy table (CSV, Parquet), per structure the worst case and the 95th percentile of a metric,
//! and its heat map over the first two keys.
//!
//! A point's scenario is the file's value tree with the swept keys set, validated through the
//! one conversion of every scenario ([`crate::parse_as`]'s): a value out of range gets the file's
//! own message. Points run in parallel (rayon) in ordered chunks, so the results stream out in
//! point order and the same sweep gives the same bytes whatever the thread count; only metrics
//! are kept, never a trace. A sweep splits into shards (points `i` with `i mod N = I`) whose
//! outputs [`Merge`] combines into the bytes of one unsharded run.

mod key;
mod spec;
mod summary;
mod table;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::{Value, json};

pub use key::{Key, NumberKind};
pub use spec::{Param, Range, Shard, Spec};
pub use summary::{
    Cell, DRAW_BINS, FirstFailure, HeatAxis, HeatMap, MAX_CELLS, PERCENTILE, StructureSummary,
    SummaryBuilder, WORST_CASE, Worst, p95_rank,
};
#[cfg(feature = "parquet")]
pub use table::ParquetTable;
pub use table::{CsvTable, MetricKind, Row, Status, TableError, columns, metric_kind, read_csv};

use crate::input::{self, Format, InputError};
use crate::metrics::FIELD_NAMES;
use crate::scenario::Scenario;

/// The most points a sweep may have (grid sizes times draws): what bounds its time and its
/// output (a million rows per structure).
pub const MAX_POINTS: usize = 1_000_000;

/// Points per ordered chunk: run in parallel, then handed out in order (what is held in memory
/// at once: their metrics, not their traces).
pub const CHUNK: usize = 512;

/// The table, as CSV.
pub const POINTS_CSV: &str = "points.csv";
/// The table, as Parquet.
pub const POINTS_PARQUET: &str = "points.parquet";
/// The sweep's description and per-structure summaries.
pub const SUMMARY_JSON: &str = "summary.json";

/// Why a sweep cannot start (bad input) or its outputs could not be written or read.
#[derive(Debug)]
pub enum SweepError {
    /// A parameter is wrong: its syntax, its key (unknown, not numeric) or its range.
    Param {
        /// The parameter's key (or the text as given, if no key could be read).
        param: String,
        /// What is wrong, with the constraint and what was given.
        message: String,
    },
    /// The number of draws, the seed or the set of parameters is wrong.
    Samples(String),
    /// More than [`MAX_POINTS`] points.
    TooManyPoints {
        /// How many the parameters give.
        points: u128,
    },
    /// A bad shard `I/N`.
    Shard(String),
    /// An unknown metric name.
    Metric(String),
    /// The scenario file itself is bad.
    Input(InputError),
    /// Shard outputs that do not make one sweep.
    Merge(String),
    /// An output could not be written or read.
    Io(String),
}

impl SweepError {
    pub(crate) fn param(param: &str, message: String) -> SweepError {
        SweepError::Param {
            param: param.trim().to_string(),
            message,
        }
    }

    /// Bad input (exit 2 on the command line), as opposed to an output that failed.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, SweepError::Io(_))
    }
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepError::Param { param, message } => {
                let own = message.starts_with(param.as_str());
                if own {
                    f.write_str(message)
                } else {
                    write!(f, "{param}: {message}")
                }
            }
            SweepError::TooManyPoints { points } => write!(
                f,
                "the parameters give {points} points: a sweep has at most 1e6 (grid sizes times \
                 samples); use fewer values or draws"
            ),
            SweepError::Samples(m)
            | SweepError::Shard(m)
            | SweepError::Metric(m)
            | SweepError::Merge(m)
            | SweepError::Io(m) => f.write_str(m),
            SweepError::Input(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SweepError {}

impl From<InputError> for SweepError {
    fn from(e: InputError) -> Self {
        SweepError::Input(e)
    }
}

fn io(what: &str, p: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io(format!("{what} {}: {e}", p.display()))
}

/// The number of the metric `name` in [`FIELD_NAMES`], or an error listing them.
pub fn metric_index(name: &str) -> Result<usize, SweepError> {
    FIELD_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
        let hint = input::nearest(name, &FIELD_NAMES)
            .map(|n| format!("; did you mean {n}?"))
            .unwrap_or_default();
        SweepError::Metric(format!(
            "metric must be one of {}, got `{name}`{hint}",
            FIELD_NAMES.join(", ")
        ))
    })
}

thread_local! {
    /// The trace buffers of this worker's last run ([`Sweep::point`]).
    static SPARE_TRACE: std::cell::Cell<Option<stiction_sim::Trace>> =
        const { std::cell::Cell::new(None) };
}

/// A sweep over one scenario file: its value tree, the parameters and the nominal scenario.
pub struct Sweep {
    tree: Value,
    label: String,
    base: Option<PathBuf>,
    spec: Spec,
    kinds: Vec<NumberKind>,
    nominal: Scenario,
}

impl Sweep {
    /// A sweep over the scenario text `src` (TOML or JSON; `base` the folder of its table and
    /// model files). The file must be a valid scenario as written, and every parameter's key a
    /// number of the format that this file can hold.
    pub fn parse(
        format: Format,
        label: &str,
        src: &str,
        base: Option<&Path>,
        spec: Spec,
    ) -> Result<Sweep, SweepError> {
        let nominal = input::parse_as(format, label, src, base)?;
        let tree = input::tree(format, label, src)?;
        let schema = input::schema();
        let mut kinds = Vec::new();
        for p in spec.params() {
            kinds.push(
                p.key
                    .check(&schema, &tree)
                    .map_err(|m| SweepError::param(p.key.as_str(), m))?,
            );
        }
        let sweep = Sweep {
            tree,
            label: label.to_string(),
            base: base.map(Path::to_path_buf),
            spec,
            kinds,
            nominal,
        };
        // Each key set must still give a scenario's shape (a [cogging] table needs its periods);
        // the values themselves are each point's to check.
        for (p, kind) in sweep.spec.params().iter().zip(&sweep.kinds) {
            let mut t = sweep.tree.clone();
            let placeholder = match kind {
                NumberKind::Real => Value::from(0.0),
                NumberKind::Unsigned => Value::from(0u64),
            };
            p.key
                .set(&mut t, placeholder)
                .and_then(|_| input::check_shape(&t))
                .map_err(|m| {
                    SweepError::param(
                        p.key.as_str(),
                        format!("setting it leaves the scenario incomplete: {m}"),
                    )
                })?;
        }
        Ok(sweep)
    }

    /// [`Sweep::parse`] of a file; also returns every file the nominal scenario read (the
    /// file, its table and model files), so that a front end never overwrites one.
    pub fn load(path: &Path, spec: Spec) -> Result<(Sweep, Vec<PathBuf>), SweepError> {
        let (_, sources) = input::load_with_sources(path)?;
        let src = input::read_text(path)?;
        let sweep = Sweep::parse(
            Format::of_path(path),
            &path.display().to_string(),
            &src,
            path.parent(),
            spec,
        )?;
        Ok((sweep, sources))
    }

    /// The points.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The scenario as written in the file.
    pub fn nominal(&self) -> &Scenario {
        &self.nominal
    }

    /// The file's name as given.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The structures' names, in the file's order.
    pub fn structures(&self) -> Vec<String> {
        self.nominal
            .structures
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }

    /// The keys, as written.
    pub fn keys(&self) -> Vec<&str> {
        self.spec.params().iter().map(|p| p.key.as_str()).collect()
    }

    /// The scenario with the swept keys set to `values` (one per parameter), validated as the
    /// file would be: the message of a refused value is the file's, without the file's name.
    pub fn scenario_at(&self, values: &[f64]) -> Result<Scenario, String> {
        let mut t = self.tree.clone();
        for ((p, kind), &v) in self.spec.params().iter().zip(&self.kinds).zip(values) {
            let value = match kind {
                NumberKind::Real => Value::from(v),
                NumberKind::Unsigned => {
                    // u64::MAX as f64 rounds up to 2^64, which does not fit.
                    if v.fract() != 0.0 || !(0.0..18_446_744_073_709_551_616.0).contains(&v) {
                        return Err(format!(
                            "{} takes a whole number in [0, 2^64), got {}",
                            p.key,
                            crate::message::num(v)
                        ));
                    }
                    Value::from(v as u64)
                }
            };
            p.key.set(&mut t, value)?;
        }
        input::parse_tree(&self.label, &t, self.base.as_deref()).map_err(|e| {
            let prefix = format!("{}: ", self.label);
            e.0.strip_prefix(&prefix).unwrap_or(&e.0).to_string()
        })
    }

    /// Point `i`: its scenario, then every structure designed, simulated and measured; one row
    /// per structure whatever happens (a refused value, an impossible design or a failed run is
    /// a row with its status and message).
    pub fn point(&self, i: usize) -> Vec<Row> {
        let values = self.spec.values(i);
        let names = self.structures();
        let row = |structure: &str, status, message: String, metrics| Row {
            point: i,
            values: values.clone(),
            structure: structure.to_string(),
            status,
            message,
            metrics,
        };
        let none = || vec![None; FIELD_NAMES.len()];
        let sc = match self.scenario_at(&values) {
            Ok(sc) => sc,
            Err(m) => {
                return names
                    .iter()
                    .map(|n| row(n, Status::Invalid, m.clone(), none()))
                    .collect();
            }
        };
        (0..sc.structures.len())
            .map(|s| {
                let name = &sc.structures[s].name;
                let design = match sc.prepare(s) {
                    Ok(d) => d,
                    Err(e) => return row(name, Status::Impossible, e.to_string(), none()),
                };
                // Each worker thread keeps one trace's buffers from run to run: allocating and
                // freeing them per point made the allocator hand the memory back to the system
                // and fault it in again, which cost the most with two threads.
                let buffer = SPARE_TRACE.with(|t| t.take()).unwrap_or_default();
                let result = sc.run_design_reusing(s, design, buffer).and_then(|run| {
                    let m = sc.checked_metrics(s, &run.trace);
                    SPARE_TRACE.with(|t| t.set(Some(run.trace)));
                    m
                });
                match result {
                    Ok(m) => row(
                        name,
                        Status::Ok,
                        String::new(),
                        m.fields().into_iter().map(|(_, v)| v).collect(),
                    ),
                    Err(e) if e.is_input_error() => {
                        row(name, Status::Impossible, e.to_string(), none())
                    }
                    Err(e) => row(name, Status::Failed, e.to_string(), none()),
                }
            })
            .collect()
    }

    /// Runs the points of `shard` in parallel, [`CHUNK`] at a time, and hands each point's rows
    /// to `sink` in point order; `progress(done)` after each point (from worker threads). A
    /// chunk's rows go to `sink` while the next chunk runs, so writing them costs no parallelism.
    pub fn run<E: Send>(
        &self,
        shard: Shard,
        progress: &(dyn Fn(usize) + Sync),
        sink: &mut (dyn FnMut(Vec<Row>) -> Result<(), E> + Send),
    ) -> Result<(), E> {
        // A shard that is not I/N with I < N (built in code, not parsed) has no point.
        let total = if shard.index >= shard.count {
            0
        } else {
            self.spec.points()
        };
        let step = shard.count.max(1);
        let done = std::sync::atomic::AtomicUsize::new(0);
        let mut next = shard.index;
        let mut pending: Vec<Vec<Row>> = Vec::new();
        loop {
            let block: Vec<usize> = (next..total).step_by(step).take(CHUNK).collect();
            if block.is_empty() && pending.is_empty() {
                return Ok(());
            }
            next = block.last().map_or(total, |l| l + step);
            let (rows, written) = rayon::join(
                || {
                    block
                        .par_iter()
                        .map(|&i| {
                            let r = self.point(i);
                            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                            r
                        })
                        .collect::<Vec<_>>()
                },
                || pending.drain(..).try_for_each(&mut *sink),
            );
            written?;
            pending = rows;
        }
    }

    /// The description of this sweep in its outputs, for the metric `metric` (a name of
    /// [`FIELD_NAMES`]); `setup` is a front end's one line on the nominal drive.
    pub fn header(&self, metric: &str, setup: &str) -> Result<Header, SweepError> {
        metric_index(metric)?;
        let sc = &self.nominal;
        Ok(Header {
            scenario: sc.name.clone(),
            file: self.label.clone(),
            description: sc.description.clone(),
            setup: setup.to_string(),
            structures: self.structures(),
            metric: metric.to_string(),
            metric_unit: crate::export::metric_unit_any(sc, metric),
            spec: self.spec.clone(),
        })
    }
}

/// Number of points of `shard` in a sweep of `total` points.
pub fn shard_points(shard: Shard, total: usize) -> usize {
    if shard.count == 0 || shard.index >= total.min(shard.count) {
        0
    } else {
        (total - shard.index).div_ceil(shard.count)
    }
}

/// What every output of a sweep states about it (the same for all its shards).
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file as given.
    pub file: String,
    /// The scenario's description.
    pub description: String,
    /// One line on the nominal drive and test.
    pub setup: String,
    /// The structures, in order.
    pub structures: Vec<String>,
    /// The metric of the summaries and heat maps.
    pub metric: String,
    /// Its unit in the file's units, if it has one.
    pub metric_unit: Option<String>,
    /// The points.
    pub spec: Spec,
}

impl Header {
    /// The keys, as written.
    pub fn keys(&self) -> Vec<&str> {
        self.spec.params().iter().map(|p| p.key.as_str()).collect()
    }

    /// The key-value metadata of the Parquet file.
    pub fn metadata(&self, shard: Shard) -> Vec<(String, String)> {
        vec![(
            "stiction.sweep".to_string(),
            self.json(shard, None).to_string(),
        )]
    }

    /// `summary.json`: this description, the shard, and the summaries (if any).
    pub fn json(&self, shard: Shard, summaries: Option<&[StructureSummary]>) -> Value {
        let mut v = json!({
            "scenario": {
                "name": self.scenario,
                "file": self.file,
                "description": self.description,
                "setup": self.setup,
                "structures": self.structures,
            },
            "metric": self.metric,
            "metric_unit": self.metric_unit,
            "worst_case": WORST_CASE,
            "percentile": PERCENTILE,
            "draws": "each draw s of every grid point uses the same random numbers: ChaCha8 \
                      seeded with seed, stream s, one number per distribution parameter in order \
                      (uniform: LO + (HI - LO) u; normal: MEAN + STD z, z by rand_distr's \
                      StandardNormal)",
            "grid": "linspace: START + k (STOP - START)/(N - 1), k = 0..N-1, STOP exactly at k = \
                     N - 1; N = 1 gives START; the first parameter varies slowest",
            "shard": if shard.is_all() { Value::Null } else {
                json!({"index": shard.index, "count": shard.count,
                       "rule": format!("points i with i mod {} = {}", shard.count, shard.index),
                       "points": shard_points(shard, self.spec.points())})
            },
        });
        let keys = self.keys();
        if let (Some(o), Value::Object(s)) = (v.as_object_mut(), self.spec.to_json()) {
            for (k, x) in s {
                o.insert(k, x);
            }
            if let Some(sum) = summaries {
                o.insert(
                    "structures".into(),
                    sum.iter().map(|s| s.to_json(&keys)).collect(),
                );
            }
        }
        v
    }

    /// Reads the description back from a `summary.json`, with its shard.
    pub fn from_json(v: &Value) -> Result<(Header, Shard), String> {
        let s = |o: &Value, k: &str| -> Result<String, String> {
            o.get(k)
                .and_then(Value::as_str)
                .map(str::to_string)
                .ok_or_else(|| format!("`{k}` missing"))
        };
        let sc = v.get("scenario").ok_or("`scenario` missing")?;
        let structures = sc
            .get("structures")
            .and_then(Value::as_array)
            .ok_or("`scenario.structures` missing")?
            .iter()
            .map(|n| {
                n.as_str()
                    .map(str::to_string)
                    .ok_or("a structure is not a name")
            })
            .collect::<Result<Vec<_>, _>>()?;
        let shard = match v.get("shard") {
            None | Some(Value::Null) => Shard::ALL,
            Some(o) => Shard {
                index: o
                    .get("index")
                    .and_then(Value::as_u64)
                    .ok_or("`shard.index` missing")? as usize,
                count: o
                    .get("count")
                    .and_then(Value::as_u64)
                    .ok_or("`shard.count` missing")? as usize,
            },
        };
        if shard.count == 0 || shard.index >= shard.count {
            return Err("`shard` is not I/N with I < N".into());
        }
        Ok((
            Header {
                scenario: s(sc, "name")?,
                file: s(sc, "file")?,
                description: s(sc, "description")?,
                setup: s(sc, "setup")?,
                structures,
                metric: s(v, "metric")?,
                metric_unit: v
                    .get("metric_unit")
                    .and_then(Value::as_str)
                    .map(str::to_string),
                spec: Spec::from_json(v)?,
            },
            shard,
        ))
    }
}

/// The files of a sweep (or of one shard) being written into a folder: the table as CSV and
/// Parquet, row by row, and at the end `summary.json`; the heat map accumulated on the way.
pub struct Output {
    dir: PathBuf,
    header: Header,
    shard: Shard,
    csv: CsvTable<BufWriter<File>>,
    #[cfg(feature = "parquet")]
    parquet: ParquetTable<BufWriter<File>>,
    summary: SummaryBuilder,
    heat: HeatMap,
    spill: PathBuf,
    expected: usize,
    points: usize,
}

/// A finished [`Output`]: what a front end draws and reports.
pub struct Finished {
    /// The sweep.
    pub header: Header,
    /// The part of it.
    pub shard: Shard,
    /// Per structure.
    pub summaries: Vec<StructureSummary>,
    /// The heat map of the metric.
    pub heat: HeatMap,
    /// `summary.json` as written.
    pub summary_json: Value,
}

impl Output {
    /// Starts the files in `dir` (an existing folder, the front end's staging folder).
    pub fn create(dir: &Path, header: Header, shard: Shard) -> Result<Output, SweepError> {
        let metric = metric_index(&header.metric)?;
        let create = |name: &str| -> Result<BufWriter<File>, SweepError> {
            let p = dir.join(name);
            File::create(&p)
                .map(|f| BufWriter::with_capacity(1 << 16, f))
                .map_err(|e| io("cannot write", &p, e))
        };
        let keys = header.keys();
        let csv = CsvTable::new(create(POINTS_CSV)?, &keys)
            .map_err(|e| io("cannot write", &dir.join(POINTS_CSV), e))?;
        #[cfg(feature = "parquet")]
        let parquet = ParquetTable::new(create(POINTS_PARQUET)?, &keys, header.metadata(shard))
            .map_err(|e| io("cannot write", &dir.join(POINTS_PARQUET), e))?;
        let spill = dir.join(".metric-values.tmp");
        let f = File::options()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&spill)
            .map_err(|e| io("cannot write", &spill, e))?;
        let summary = SummaryBuilder::new(metric, &header.structures, f);
        let heat = HeatMap::new(&header.spec, &header.structures, metric);
        Ok(Output {
            dir: dir.to_path_buf(),
            expected: shard_points(shard, header.spec.points()),
            header,
            shard,
            csv,
            #[cfg(feature = "parquet")]
            parquet,
            summary,
            heat,
            spill,
            points: 0,
        })
    }

    /// Adds one point's rows (in point order).
    pub fn push(&mut self, rows: &[Row]) -> Result<(), SweepError> {
        let e = |name: &str, err: std::io::Error| io("cannot write", &self.dir.join(name), err);
        for r in rows {
            self.csv.push(r).map_err(|x| e(POINTS_CSV, x))?;
            #[cfg(feature = "parquet")]
            self.parquet.push(r).map_err(|x| e(POINTS_PARQUET, x))?;
            self.summary
                .push(r)
                .map_err(|x| e(".metric-values.tmp", x))?;
            self.heat.push(r);
        }
        self.points += 1;
        Ok(())
    }

    /// Closes the table files, selects the percentiles, writes `summary.json`.
    pub fn finish(self) -> Result<Finished, SweepError> {
        use std::io::Write as _;
        let dir = self.dir;
        if self.points != self.expected {
            return Err(SweepError::Io(format!(
                "{}: {} points written, {} expected",
                dir.display(),
                self.points,
                self.expected
            )));
        }
        let e = |name: &str, err: std::io::Error| io("cannot write", &dir.join(name), err);
        self.csv
            .finish()
            .and_then(|mut w| w.flush())
            .map_err(|x| e(POINTS_CSV, x))?;
        #[cfg(feature = "parquet")]
        self.parquet
            .finish()
            .and_then(|mut w| w.flush())
            .map_err(|x| e(POINTS_PARQUET, x))?;
        let summaries = self.summary.finish();
        let _ = std::fs::remove_file(&self.spill);
        let summaries = summaries.map_err(|x| e(".metric-values.tmp", x))?;
        let summary_json = self.header.json(self.shard, Some(&summaries));
        let mut text = serde_json::to_string_pretty(&summary_json)
            .map_err(|x| SweepError::Io(x.to_string()))?;
        text.push('\n');
        std::fs::write(dir.join(SUMMARY_JSON), text).map_err(|x| e(SUMMARY_JSON, x))?;
        Ok(Finished {
            header: self.header,
            shard: self.shard,
            summaries,
            heat: self.heat,
            summary_json,
        })
    }
}

/// The outputs of the shards of one sweep, to be combined into the outputs of the whole sweep.
pub struct Merge {
    header: Header,
    /// `tables[I]`: the CSV of shard `I`.
    tables: Vec<PathBuf>,
}

impl Merge {
    /// Reads each folder's `summary.json`: the folders must be every shard `0..N` of one sweep,
    /// each once (the same file, parameters, metric and structures).
    pub fn open(dirs: &[PathBuf]) -> Result<Merge, SweepError> {
        let mut found: Vec<(Header, Shard, PathBuf)> = Vec::new();
        for d in dirs {
            let p = d.join(SUMMARY_JSON);
            let text = input::read_text(&p).map_err(|e| {
                SweepError::Merge(format!("{}: not a sweep output: {e}", d.display()))
            })?;
            let v: Value = serde_json::from_str(&text)
                .map_err(|e| SweepError::Merge(format!("{}: {e}", p.display())))?;
            let (h, s) = Header::from_json(&v)
                .map_err(|e| SweepError::Merge(format!("{}: {e}", p.display())))?;
            found.push((h, s, d.clone()));
        }
        let Some((first, s0, d0)) = found.first().cloned() else {
            return Err(SweepError::Merge("no folder to merge".into()));
        };
        let n = s0.count;
        let mut tables: Vec<Option<PathBuf>> = vec![None; n];
        for (h, s, d) in &found {
            if *h != first {
                return Err(SweepError::Merge(format!(
                    "{} and {} are not shards of the same sweep (their scenario, parameters, \
                     metric or structures differ)",
                    d0.display(),
                    d.display()
                )));
            }
            if s.count != n {
                return Err(SweepError::Merge(format!(
                    "{} is shard {}/{} but {} is shard {}/{}: the shards of one sweep have one N",
                    d0.display(),
                    s0.index,
                    n,
                    d.display(),
                    s.index,
                    s.count
                )));
            }
            if let Some(prev) = &tables[s.index] {
                return Err(SweepError::Merge(format!(
                    "{} and {} are both shard {}/{n}",
                    prev.display(),
                    d.display(),
                    s.index
                )));
            }
            tables[s.index] = Some(d.join(POINTS_CSV));
        }
        let missing: Vec<String> = (0..n)
            .filter(|&i| tables[i].is_none())
            .map(|i| format!("{i}/{n}"))
            .collect();
        if !missing.is_empty() {
            return Err(SweepError::Merge(format!(
                "shard {} missing: a merge needs every shard 0/{n} to {}/{n}",
                missing.join(", "),
                n - 1
            )));
        }
        Ok(Merge {
            header: first,
            tables: tables.into_iter().flatten().collect(),
        })
    }

    /// The sweep.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Every file read.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut v = self.tables.clone();
        v.extend(
            self.tables
                .iter()
                .filter_map(|t| t.parent().map(|d| d.join(SUMMARY_JSON))),
        );
        v
    }

    /// Hands every point's rows to `sink` in point order, reading the shards' tables in turn
    /// (point `i` is in shard `i mod N`), each row checked against the sweep: its point, its
    /// structure, its values.
    pub fn run(
        &self,
        sink: &mut dyn FnMut(Vec<Row>) -> Result<(), SweepError>,
    ) -> Result<(), SweepError> {
        let keys = self.header.keys();
        let mut readers = Vec::new();
        for t in &self.tables {
            let f =
                File::open(t).map_err(|e| SweepError::Merge(format!("{}: {e}", t.display())))?;
            let label = t.display().to_string();
            let rows = read_csv(std::io::BufReader::new(f), &keys, &label)
                .map_err(|e| SweepError::Merge(e.0))?;
            readers.push((label, rows));
        }
        let n = readers.len();
        let spec = &self.header.spec;
        let names = &self.header.structures;
        for i in 0..spec.points() {
            let (label, rows) = &mut readers[i % n];
            let values = spec.values(i);
            let mut point = Vec::with_capacity(names.len());
            for name in names {
                let r = rows
                    .next()
                    .ok_or_else(|| {
                        SweepError::Merge(format!("{label}: ends before point {i} ({name})"))
                    })?
                    .map_err(|e| SweepError::Merge(e.0))?;
                let same = r.values.len() == values.len()
                    && r.values
                        .iter()
                        .zip(&values)
                        .all(|(a, b)| a.to_bits() == b.to_bits());
                if r.point != i || r.structure != *name || !same {
                    return Err(SweepError::Merge(format!(
                        "{label}: expected point {i} of structure {name} with the sweep's values, \
                         found point {} of {}",
                        r.point, r.structure
                    )));
                }
                point.push(r);
            }
            sink(point)?;
        }
        for (label, rows) in &mut readers {
            if rows.next().is_some() {
                return Err(SweepError::Merge(format!(
                    "{label}: rows beyond the sweep's points"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "name = \"s\"\nduration = 0.05\n[reference]\nshape = \"step\"\namplitude = 1e-3\n\
                       [[structure]]\nname = \"A\"\nkind = \"standard\"\n[[structure]]\nname = \"B\"\n\
                       kind = \"acceleration-feedback\"\nestimator = \"ideal\"\n";

    fn sweep(params: &[&str]) -> Result<Sweep, SweepError> {
        let p = params
            .iter()
            .map(|s| Param::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        Sweep::parse(Format::Toml, "s.toml", SRC, None, Spec::new(p, None, None)?)
    }

    #[test]
    fn a_point_is_the_file_with_its_keys_set_and_validated_as_the_file() {
        let s = sweep(&["drive.tm_error=-0.2:0.2:3", "structure[2].km=0.5:1:2"]).unwrap();
        let sc = s.scenario_at(&[0.2, 0.5]).unwrap();
        assert!((sc.design_tm - 0.1 * 1.2).abs() < 1e-15);
        assert_eq!(sc.structures[1].request.km, Some(0.5));
        // The nominal tree gives the nominal scenario.
        let text = crate::parse("s.toml", SRC, None).unwrap();
        let tree = input::parse_tree(
            "s.toml",
            &input::tree(Format::Toml, "s", SRC).unwrap(),
            None,
        )
        .unwrap();
        assert_eq!(format!("{text:?}"), format!("{tree:?}"));
        // A value out of range: the file's own message, without the file's name.
        let e = s.scenario_at(&[-2.0, 0.5]).unwrap_err();
        assert!(e.starts_with("drive.tm_error must be > -1"), "{e}");
    }

    #[test]
    fn an_impossible_or_invalid_point_is_a_row_not_an_error() {
        let s = sweep(&["drive.tm_error=-2:0:2"]).unwrap();
        let rows = s.point(0);
        assert_eq!(rows.len(), 2);
        assert!(rows.iter().all(|r| r.status == Status::Invalid));
        assert!(rows[0].message.contains("drive.tm_error"));
        let rows = s.point(1);
        assert!(rows.iter().all(|r| r.status == Status::Ok), "{rows:?}");
        assert!(rows[0].metrics[0].is_some());
        // te making Km < 0: the design of B is impossible, A still runs.
        let s = sweep(&["structure[2].te=1e-6:1e-6:1"]).unwrap();
        let rows = s.point(0);
        assert_eq!(rows[0].status, Status::Ok);
        assert_eq!(rows[1].status, Status::Impossible, "{rows:?}");
        assert!(!rows[1].message.is_empty());
    }

    #[test]
    fn bad_keys_are_bad_input_naming_the_key() {
        let e = sweep(&["drive.tmerror=0:1:2"]).err().unwrap().to_string();
        assert!(
            e.starts_with("drive.tmerror: unknown key drive.tmerror; did you mean drive.tm_error?"),
            "{e}"
        );
        let e = sweep(&["friction.model=0:1:2"]).err().unwrap().to_string();
        assert!(e.contains("friction.model is not a number"), "{e}");
        let e = sweep(&["cogging.amplitude=0:1:2"])
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.starts_with("cogging.amplitude: setting it leaves the scenario incomplete"),
            "{e}"
        );
        assert!(e.contains("periods"), "{e}");
        let e = sweep(&["structure[3].km=0:1:2"]).err().unwrap().to_string();
        assert!(e.contains("N must be in [1, 2]"), "{e}");
        assert!(
            matches!(metric_index("iea"), Err(SweepError::Metric(m)) if m.contains("did you mean iae?"))
        );
    }

    #[test]
    fn a_json_file_sweeps_as_its_toml_twin() {
        let json = r#"{"name": "s", "duration": 0.05, "reference": {"shape": "step", "amplitude": 1e-3},
            "structure": [{"name": "A", "kind": "standard"},
                          {"name": "B", "kind": "acceleration-feedback", "estimator": "ideal"}]}"#;
        let spec = || {
            Spec::new(
                vec![Param::parse("friction.static=0.08:0.2:3").unwrap()],
                None,
                None,
            )
            .unwrap()
        };
        let j = Sweep::parse(Format::Json, "s.json", json, None, spec()).unwrap();
        let t = Sweep::parse(Format::Toml, "s.toml", SRC, None, spec()).unwrap();
        for i in 0..3 {
            assert_eq!(j.point(i), t.point(i));
        }
    }

    #[test]
    fn whole_number_keys_take_whole_numbers() {
        let src = SRC.replace("[reference]", "[drive]\nnoise = 1e-7\n[reference]");
        let spec = Spec::new(vec![Param::parse("drive.seed=1:2:3").unwrap()], None, None).unwrap();
        let s = Sweep::parse(Format::Toml, "s", &src, None, spec).unwrap();
        assert_eq!(s.scenario_at(&[2.0]).unwrap().engine.noise.unwrap().seed, 2);
        assert!(
            s.scenario_at(&[1.5])
                .unwrap_err()
                .contains("drive.seed takes a whole number")
        );
    }

    #[test]
    fn run_hands_out_points_in_order_and_a_shard_its_own() {
        let s = sweep(&["drive.tm_error=-0.1:0.1:5"]).unwrap();
        let mut seen = Vec::new();
        s.run::<()>(Shard::ALL, &|_| {}, &mut |rows| {
            seen.push(rows[0].point);
            Ok(())
        })
        .unwrap();
        assert_eq!(seen, [0, 1, 2, 3, 4]);
        seen.clear();
        s.run::<()>(Shard { index: 1, count: 2 }, &|_| {}, &mut |rows| {
            seen.push(rows[0].point);
            Ok(())
        })
        .unwrap();
        assert_eq!(seen, [1, 3]);
        assert_eq!(shard_points(Shard { index: 1, count: 2 }, 5), 2);
        assert_eq!(shard_points(Shard { index: 4, count: 7 }, 3), 0);
        // Built in code rather than parsed: a shard that is not I/N with I < N has no point, and
        // a range out of its constraints is refused by the spec.
        for bad in [Shard { index: 0, count: 0 }, Shard { index: 3, count: 2 }] {
            let mut n = 0;
            s.run::<()>(bad, &|_| {}, &mut |_| {
                n += 1;
                Ok(())
            })
            .unwrap();
            assert_eq!((n, shard_points(bad, 5)), (0, 0));
        }
        let key = Key::parse("duration").unwrap();
        for range in [
            Range::Grid {
                start: 0.0,
                stop: 1.0,
                n: 0,
            },
            Range::Grid {
                start: f64::NAN,
                stop: 1.0,
                n: 2,
            },
            Range::Uniform { lo: 1.0, hi: 1.0 },
            Range::Normal {
                mean: 0.0,
                std: -1.0,
            },
        ] {
            let p = Param {
                key: key.clone(),
                range,
            };
            assert!(matches!(
                Spec::new(vec![p], Some(2), None),
                Err(SweepError::Param { .. })
            ));
        }
    }
}
