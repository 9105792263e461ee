//! `stiction._native`: the workbench's scenarios, designs, runs, comparisons, sweeps and
//! experiments for the `stiction` Python package. Every scenario is built by the workbench's one
//! parser, and every result comes from the same functions as the command line's; the Rust work
//! runs with the GIL released. Results cross as JSON text (designs, metrics) and as column bytes
//! (traces, sweep tables) that the Python side views as numpy arrays without a copy.

#![forbid(unsafe_code)]

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};
use rayon::prelude::*;
use stiction_workbench::sweep::{self, Param, Shard, Spec, SweepError};
use stiction_workbench::{Failure, Format, Scenario, describe, export, input, message, study};

/// Why a call failed, before it becomes a Python exception (built with the GIL held).
enum Error {
    /// Bad input (the command line's exit 2): `label` is the file's name at the start of the text,
    /// `key` the key it names where the text alone does not tell (a structure by its place).
    Input {
        label: String,
        message: String,
        key: Option<String>,
    },
    /// The input was fine but a run failed.
    Run(String),
}

impl Error {
    fn input(label: &str, message: impl Into<String>) -> Self {
        Error::Input {
            label: label.to_string(),
            message: message.into(),
            key: None,
        }
    }

    /// A failure of designing or running `scenarios`: a design failure names its structure as
    /// `structure[i]` (the server's key for it too).
    fn of_design(label: &str, f: Failure, scenarios: &[Scenario]) -> Self {
        let mut e = Error::of_failure(label, f);
        if let Error::Input { message, key, .. } = &mut e {
            *key = message::structure_key(message, scenarios);
        }
        e
    }

    fn of_failure(label: &str, f: Failure) -> Self {
        match f {
            Failure::Input(m) => Error::input(label, m),
            Failure::Run(m) => Error::Run(m),
        }
    }

    fn of_sweep(label: &str, e: SweepError) -> Self {
        match e {
            SweepError::Input(i) => Error::input(label, i.0),
            e if e.is_input_error() => Error::input("", e.to_string()),
            e => Error::Run(e.to_string()),
        }
    }

    /// The Python exception: `stiction.InputError(message, key, constraint)` or
    /// `stiction.RunError(message)` (classes of `stiction._errors`).
    fn into_py(self, py: Python<'_>) -> PyErr {
        let made = (|| -> PyResult<Bound<'_, PyAny>> {
            let m = py.import("stiction._errors")?;
            match self {
                Error::Input {
                    label,
                    message,
                    key,
                } => {
                    let key = key.or_else(|| message::key_of(&label, &message));
                    let constraint = constraint_of(&label, key.as_deref(), &message);
                    m.getattr("InputError")?
                        .call1((message.as_str(), key, constraint))
                }
                Error::Run(message) => m.getattr("RunError")?.call1((message.as_str(),)),
            }
        })();
        match made {
            Ok(e) => PyErr::from_value(e),
            Err(e) => e,
        }
    }
}

/// The message without the file's name and the key: what the key must be and what it got
/// (`must be in (0, 1e3] s, got -1`).
fn constraint_of(label: &str, key: Option<&str>, message: &str) -> String {
    let mut rest = message;
    if !label.is_empty()
        && let Some(r) = rest.strip_prefix(label)
    {
        rest = r.strip_prefix(": ").unwrap_or(r);
    }
    if let Some(k) = key
        && let Some(r) = rest.strip_prefix(k)
        && r.starts_with([' ', ':'])
    {
        rest = r.trim_start_matches(':').trim_start();
    }
    rest.to_string()
}

type Result<T> = std::result::Result<T, Error>;

fn format_of(name: &str) -> PyResult<Format> {
    match name {
        "toml" => Ok(Format::Toml),
        "json" => Ok(Format::Json),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "format must be \"toml\" or \"json\", got {other:?}"
        ))),
    }
}

fn format_name(f: Format) -> &'static str {
    match f {
        Format::Toml => "toml",
        Format::Json => "json",
    }
}

fn json_text(v: &serde_json::Value) -> Result<String> {
    serde_json::to_string(v).map_err(|e| Error::Run(e.to_string()))
}

// ---------------------------------------------------------------------------------------------
// Columns

/// One column of a table handed to Python.
enum Column {
    /// Little-endian f64 (`numpy.float64`); NaN where a value is absent.
    F64(Vec<f64>),
    /// Little-endian i64 (`numpy.int64`).
    I64(Vec<i64>),
    /// Text.
    Str(Vec<String>),
}

/// `[(name, kind, data)]`: kind `"f8"` or `"i8"` with the values' bytes, or `"str"` with a list.
fn columns_py<'py>(py: Python<'py>, cols: Vec<(String, Column)>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (name, c) in cols {
        match c {
            Column::F64(v) => {
                let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                out.append((name, "f8", PyBytes::new(py, &b)))?;
            }
            Column::I64(v) => {
                let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                out.append((name, "i8", PyBytes::new(py, &b)))?;
            }
            Column::Str(v) => out.append((name, "str", PyList::new(py, v)?))?,
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Scenario

/// A validated scenario and the text it was read from (what a copy or a sweep is built from).
#[pyclass(frozen, module = "stiction._native", name = "Scenario")]
struct PyScenario {
    sc: Scenario,
    source: String,
    format: Format,
    label: String,
    base: Option<PathBuf>,
}

impl PyScenario {
    fn parse_text(
        text: String,
        format: Format,
        label: String,
        base: Option<PathBuf>,
    ) -> Result<PyScenario> {
        let sc = input::parse_as(format, &label, &text, base.as_deref())
            .map_err(|e| Error::input(&label, e.0))?;
        Ok(PyScenario {
            sc,
            source: text,
            format,
            label,
            base,
        })
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file (TOML, or JSON by its extension); `table` and
    /// `model` files are found beside it.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyScenario> {
        py.detach(|| {
            let label = path.display().to_string();
            let sc = input::load(&path).map_err(|e| Error::input(&label, e.0))?;
            let text = input::read_text(&path).map_err(|e| Error::input(&label, e.0))?;
            Ok(PyScenario {
                sc,
                source: text,
                format: Format::of_path(&path),
                label,
                base: path.parent().map(|p| p.to_path_buf()),
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    /// Validates a scenario given as text.
    #[staticmethod]
    #[pyo3(signature = (text, format = "toml", label = "<string>".to_string(), base = None))]
    fn parse(
        py: Python<'_>,
        text: String,
        format: &str,
        label: String,
        base: Option<PathBuf>,
    ) -> PyResult<PyScenario> {
        let format = format_of(format)?;
        py.detach(|| PyScenario::parse_text(text, format, label, base))
            .map_err(|e| e.into_py(py))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.sc.name
    }

    #[getter]
    fn description(&self) -> &str {
        &self.sc.description
    }

    #[getter]
    fn mode(&self) -> &'static str {
        export::mode_name(&self.sc)
    }

    #[getter]
    fn duration(&self) -> f64 {
        self.sc.duration
    }

    #[getter]
    fn headline(&self) -> &str {
        &self.sc.headline
    }

    #[getter]
    fn structures(&self) -> Vec<String> {
        self.sc.structures.iter().map(|s| s.name.clone()).collect()
    }

    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    #[getter]
    fn format(&self) -> &'static str {
        format_name(self.format)
    }

    #[getter]
    fn label(&self) -> &str {
        &self.label
    }

    #[getter]
    fn base(&self) -> Option<PathBuf> {
        self.base.clone()
    }

    /// Units of the trace columns and of the metrics, as JSON.
    fn units_json(&self, py: Python<'_>) -> PyResult<String> {
        let sc = &self.sc;
        let cols: serde_json::Map<String, serde_json::Value> = export::CSV_COLUMNS
            .iter()
            .zip(export::csv_units(sc))
            .map(|(c, u)| (c.to_string(), u.into()))
            .collect();
        let metrics: serde_json::Map<String, serde_json::Value> =
            stiction_workbench::metrics::FIELD_NAMES
                .iter()
                .filter_map(|n| export::metric_unit_any(sc, n).map(|u| (n.to_string(), u.into())))
                .collect();
        json_text(&serde_json::json!({
            "per_unit": sc.units.is_per_unit(),
            "columns": cols,
            "metrics": metrics,
        }))
        .map_err(|e| e.into_py(py))
    }

    /// The design and exact analysis of every structure (`stiction design --json`), as JSON.
    fn design_json(&self, py: Python<'_>) -> PyResult<String> {
        py.detach(|| {
            let sc = &self.sc;
            let rows: Vec<Result<serde_json::Value>> = (0..sc.structures.len())
                .into_par_iter()
                .map(|i| {
                    sc.prepare(i)
                        .map(|d| export::design_json(&sc.structures[i].name, &d, &sc.units))
                        .map_err(|e| {
                            let f = Failure::Input(format!("{}: {e}", self.label));
                            Error::of_design(&self.label, f, std::slice::from_ref(sc))
                        })
                })
                .collect();
            // The first error in structure order, whichever thread finished first.
            let rows = rows.into_iter().collect::<Result<Vec<_>>>()?;
            json_text(&serde_json::json!({
                "scenario": sc.name,
                "mode": export::mode_name(sc),
                "structures": rows,
            }))
        })
        .map_err(|e| e.into_py(py))
    }

    /// Designs and simulates every structure: `[(name, columns, metrics JSON)]`, in file order;
    /// the columns are every sample of the trace in the scenario's units.
    fn simulate<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Vec<(String, Bound<'py, PyList>, String)>> {
        let label = self.label.clone();
        let results = py
            .detach(|| {
                let mut r = stiction_workbench::run_all(vec![self.sc.clone()])
                    .map_err(|f| Error::of_design(&label, f, std::slice::from_ref(&self.sc)))?;
                let sr = r.pop().ok_or_else(|| Error::Run("no result".into()))?;
                sr.structures
                    .into_iter()
                    .map(|s| {
                        let m = json_text(&export::metrics_json(&s))?;
                        Ok((s.run.structure.clone(), trace_columns(&s.run.trace), m))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .map_err(|e| e.into_py(py))?;
        results
            .into_iter()
            .map(|(n, cols, m)| Ok((n, columns_py(py, cols)?, m)))
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, {} mode, {} structures)",
            self.sc.name,
            export::mode_name(&self.sc),
            self.sc.structures.len()
        )
    }
}

/// Every column of a trace: the CSV's, then the controller's own channels.
fn trace_columns(tr: &stiction_sim::Trace) -> Vec<(String, Column)> {
    let mut cols: Vec<(String, Column)> = [
        ("t", &tr.t),
        ("reference", &tr.reference),
        ("position", &tr.position),
        ("speed", &tr.speed),
        ("speed_measured", &tr.speed_measured),
        ("torque_ref", &tr.torque_ref),
        ("torque", &tr.torque),
        ("friction", &tr.friction),
        ("load", &tr.load),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), Column::F64(v.clone())))
    .collect();
    let nc = tr.channel_names.len();
    for (j, name) in tr.channel_names.iter().enumerate() {
        let v: Vec<f64> = (0..tr.len()).map(|k| tr.channels[k * nc + j]).collect();
        cols.push((name.to_string(), Column::F64(v)));
    }
    cols
}

/// The built-in study's file names, in report order.
#[pyfunction]
fn builtin_names() -> Vec<&'static str> {
    study::FILES.iter().map(|(n, _)| *n).collect()
}

/// A built-in scenario's text.
#[pyfunction]
fn builtin_source(name: &str) -> PyResult<&'static str> {
    study::FILES
        .iter()
        .find(|(n, _)| *n == name || n.strip_suffix(".toml") == Some(name))
        .map(|(_, s)| *s)
        .ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no built-in scenario {name:?}: one of {}",
                builtin_names().join(", ")
            ))
        })
}

/// Several scenarios compared: every structure's metrics and the main table, as JSON.
#[pyfunction]
fn compare(py: Python<'_>, scenarios: Vec<PyRef<'_, PyScenario>>) -> PyResult<String> {
    let scs: Vec<Scenario> = scenarios.iter().map(|s| s.sc.clone()).collect();
    let label = scenarios
        .first()
        .map(|s| s.label.clone())
        .unwrap_or_default();
    py.detach(|| {
        let prepared = stiction_workbench::prepare(scs.clone())
            .map_err(|f| Error::of_design(&label, f, &scs))?;
        let finish = |_: &Scenario, r: stiction_workbench::StructureResult| {
            Ok(stiction_workbench::StructureResult {
                run: stiction_workbench::Run {
                    trace: stiction_sim::Trace::default(),
                    ..r.run
                },
                metrics: r.metrics,
            })
        };
        let results = stiction_workbench::run_prepared(prepared, &|_, _| {}, &finish)
            .map_err(|f| Error::of_failure(&label, f))?;
        let v: Vec<serde_json::Value> = results
            .iter()
            .map(|sr| {
                let mut v = export::scenario_json(sr);
                if let Some(o) = v.as_object_mut() {
                    o.insert("headline".into(), sr.scenario.headline.clone().into());
                }
                v
            })
            .collect();
        json_text(&serde_json::Value::Array(v))
    })
    .map_err(|e| e.into_py(py))
}

// ---------------------------------------------------------------------------------------------
// Sweep

/// A sweep over one scenario's keys: the grid or the seeded draws, and its points run.
#[pyclass(frozen, module = "stiction._native", name = "Sweep")]
struct PySweep {
    sweep: sweep::Sweep,
    params: Vec<String>,
    samples: Option<usize>,
    seed: Option<u64>,
}

impl PySweep {
    fn check_batch(&self, start: usize, stop: usize) -> PyResult<()> {
        let total = self.sweep.spec().points();
        if start > stop || stop > total {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "points {start}..{stop}: need 0 <= start <= stop <= {total} (the sweep's points)"
            )));
        }
        Ok(())
    }

    /// The rows of the points `start..stop`, run in parallel, in point order.
    fn batch(&self, start: usize, stop: usize) -> Vec<sweep::Row> {
        (start..stop)
            .into_par_iter()
            .flat_map_iter(|i| self.sweep.point(i))
            .collect()
    }
}

#[pymethods]
impl PySweep {
    /// `params`: `KEY=START:STOP:N`, `KEY=uniform:LO:HI` or `KEY=normal:MEAN:STD`, as
    /// `stiction sweep --param` takes them.
    #[new]
    #[pyo3(signature = (scenario, params, samples = None, seed = None))]
    fn new(
        py: Python<'_>,
        scenario: PyRef<'_, PyScenario>,
        params: Vec<String>,
        samples: Option<usize>,
        seed: Option<u64>,
    ) -> PyResult<PySweep> {
        let (src, format, label, base) = (
            scenario.source.clone(),
            scenario.format,
            scenario.label.clone(),
            scenario.base.clone(),
        );
        py.detach(|| {
            let parsed = params
                .iter()
                .map(|p| Param::parse(p))
                .collect::<std::result::Result<Vec<_>, _>>()
                .map_err(|e| Error::of_sweep(&label, e))?;
            let spec = Spec::new(parsed, samples, seed).map_err(|e| Error::of_sweep(&label, e))?;
            let sweep = sweep::Sweep::parse(format, &label, &src, base.as_deref(), spec)
                .map_err(|e| Error::of_sweep(&label, e))?;
            Ok(PySweep {
                sweep,
                params,
                samples,
                seed,
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    /// Number of points (grid sizes times draws).
    #[getter]
    fn points(&self) -> usize {
        self.sweep.spec().points()
    }

    /// The swept keys, in parameter order.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.sweep.keys().iter().map(|k| k.to_string()).collect()
    }

    #[getter]
    fn params(&self) -> Vec<String> {
        self.params.clone()
    }

    #[getter]
    fn samples(&self) -> Option<usize> {
        self.samples
    }

    #[getter]
    fn seed(&self) -> Option<u64> {
        self.sweep.spec().seed().or(self.seed)
    }

    #[getter]
    fn structures(&self) -> Vec<String> {
        self.sweep.structures()
    }

    /// The metric columns and their kinds (`real`, `count`, `flag`).
    #[staticmethod]
    fn metric_kinds() -> Vec<(&'static str, &'static str)> {
        stiction_workbench::metrics::FIELD_NAMES
            .iter()
            .map(|n| {
                let k = match sweep::metric_kind(n) {
                    sweep::MetricKind::Real => "real",
                    sweep::MetricKind::Count => "count",
                    sweep::MetricKind::Flag => "flag",
                };
                (*n, k)
            })
            .collect()
    }

    /// The rows of the points `start..stop` (a batch), run in parallel and in point order:
    /// the columns of the sweep table.
    fn rows<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        stop: usize,
    ) -> PyResult<Bound<'py, PyList>> {
        self.check_batch(start, stop)?;
        let cols = py.detach(|| {
            let rows = self.batch(start, stop);
            table_columns(&self.sweep.keys(), &rows)
        });
        columns_py(py, cols)
    }

    /// The rows of shard `index/count` (the points `i` with `i mod count == index`; every point
    /// when `count` is 1), as `rows`.
    #[pyo3(signature = (index = 0, count = 1))]
    fn shard<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        count: usize,
    ) -> PyResult<Bound<'py, PyList>> {
        let shard = shard_of(py, index, count)?;
        let cols = py.detach(|| {
            let mut rows = Vec::new();
            let Ok(()) =
                self.sweep
                    .run::<std::convert::Infallible>(shard, &|_| {}, &mut |mut r| {
                        rows.append(&mut r);
                        Ok(())
                    });
            table_columns(&self.sweep.keys(), &rows)
        });
        columns_py(py, cols)
    }

    /// Runs shard `index/count` (every point when `count` is 1) into the folder `dir` (created;
    /// it must be empty if it exists), streaming as `stiction sweep` does: `points.csv`,
    /// `points.parquet` and `summary.json` (for `metric`, default the headline), the same bytes.
    /// Returns `summary.json`'s text.
    #[pyo3(signature = (dir, metric = None, index = 0, count = 1))]
    fn write(
        &self,
        py: Python<'_>,
        dir: PathBuf,
        metric: Option<String>,
        index: usize,
        count: usize,
    ) -> PyResult<String> {
        let shard = shard_of(py, index, count)?;
        py.detach(|| {
            let label = dir.display().to_string();
            if dir.exists() {
                let empty = std::fs::read_dir(&dir)
                    .map(|mut d| d.next().is_none())
                    .unwrap_or(false);
                if !empty {
                    return Err(Error::input(
                        "",
                        format!("dir: {label} must be a new or empty folder"),
                    ));
                }
            }
            std::fs::create_dir_all(&dir)
                .map_err(|e| Error::Run(format!("cannot create {label}: {e}")))?;
            let nominal = self.sweep.nominal();
            let metric = metric.unwrap_or_else(|| nominal.headline.clone());
            let header = self
                .sweep
                .header(&metric, &describe::setup_text(nominal))
                .map_err(|e| Error::of_sweep("", e))?;
            let mut out =
                sweep::Output::create(&dir, header, shard).map_err(|e| Error::of_sweep("", e))?;
            self.sweep
                .run(shard, &|_| {}, &mut |rows| out.push(&rows))
                .map_err(|e| Error::of_sweep("", e))?;
            let fin = out.finish().map_err(|e| Error::of_sweep("", e))?;
            let mut text = serde_json::to_string_pretty(&fin.summary_json)
                .map_err(|e| Error::Run(e.to_string()))?;
            text.push('\n');
            Ok(text)
        })
        .map_err(|e: Error| e.into_py(py))
    }

    /// The table of the points `start..stop` as CSV text, byte for byte what `stiction sweep`
    /// writes to `points.csv` for them.
    fn csv(&self, py: Python<'_>, start: usize, stop: usize) -> PyResult<String> {
        self.check_batch(start, stop)?;
        py.detach(|| {
            let rows = self.batch(start, stop);
            let mut out = Vec::new();
            let keys = self.sweep.keys();
            let mut t =
                sweep::CsvTable::new(&mut out, &keys).map_err(|e| Error::Run(e.to_string()))?;
            for r in &rows {
                t.push(r).map_err(|e| Error::Run(e.to_string()))?;
            }
            t.finish().map_err(|e| Error::Run(e.to_string()))?;
            String::from_utf8(out).map_err(|e| Error::Run(e.to_string()))
        })
        .map_err(|e| e.into_py(py))
    }
}

/// The shard `index/count` as `--shard` takes it, checked by the workbench.
fn shard_of(py: Python<'_>, index: usize, count: usize) -> PyResult<Shard> {
    Shard::parse(&format!("{index}/{count}")).map_err(|e| Error::of_sweep("", e).into_py(py))
}

/// The sweep table's columns: `point`, each key, `structure`, `status`, `message`, the metrics
/// (NaN where absent; counts and flags as numbers, typed on the Python side).
fn table_columns(keys: &[&str], rows: &[sweep::Row]) -> Vec<(String, Column)> {
    let mut cols = vec![(
        "point".to_string(),
        Column::I64(rows.iter().map(|r| r.point as i64).collect()),
    )];
    for (j, k) in keys.iter().enumerate() {
        cols.push((
            k.to_string(),
            Column::F64(rows.iter().map(|r| r.values[j]).collect()),
        ));
    }
    cols.push((
        "structure".into(),
        Column::Str(rows.iter().map(|r| r.structure.clone()).collect()),
    ));
    cols.push((
        "status".into(),
        Column::Str(rows.iter().map(|r| r.status.as_str().to_string()).collect()),
    ));
    cols.push((
        "message".into(),
        Column::Str(rows.iter().map(|r| r.message.clone()).collect()),
    ));
    for (j, n) in stiction_workbench::metrics::FIELD_NAMES.iter().enumerate() {
        cols.push((
            n.to_string(),
            Column::F64(
                rows.iter()
                    .map(|r| r.metrics[j].unwrap_or(f64::NAN))
                    .collect(),
            ),
        ));
    }
    cols
}

// ---------------------------------------------------------------------------------------------
// Experiments and drive models

/// A drive model file (`stiction identify`'s `model.toml`, or written by hand).
#[pyclass(frozen, module = "stiction._native", name = "DriveModel")]
struct PyDriveModel {
    model: stiction_workbench::model::DriveModel,
    source: String,
    label: String,
}

#[pymethods]
impl PyDriveModel {
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyDriveModel> {
        let label = path.display().to_string();
        py.detach(|| {
            let model = input::load_model(&path).map_err(|e| Error::input(&label, e.0))?;
            let source = input::read_text(&path).map_err(|e| Error::input(&label, e.0))?;
            Ok(PyDriveModel {
                model,
                source,
                label: label.clone(),
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    #[staticmethod]
    #[pyo3(signature = (text, label = "<string>".to_string()))]
    fn parse(py: Python<'_>, text: String, label: String) -> PyResult<PyDriveModel> {
        py.detach(|| {
            let model = input::parse_model(&label, &text).map_err(|e| Error::input(&label, e.0))?;
            Ok(PyDriveModel {
                model,
                source: text,
                label: label.clone(),
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }

    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    #[getter]
    fn label(&self) -> &str {
        &self.label
    }
}

/// An experiment: its file and its record (CSV or MAT-file).
#[pyclass(frozen, module = "stiction._native", name = "Experiment")]
struct PyExperiment {
    exp: stiction_workbench::experiment::Experiment,
    label: String,
}

#[pymethods]
impl PyExperiment {
    /// Reads an experiment file and the record it names (beside it).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyExperiment> {
        let label = path.display().to_string();
        py.detach(|| {
            let exp = input::load_experiment(&path).map_err(|e| Error::input(&label, e.0))?;
            Ok(PyExperiment {
                exp,
                label: label.clone(),
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    /// An experiment from memory: the experiment file's text and the record's bytes
    /// (`record_label` ending in `.mat` for a MAT-file, CSV otherwise).
    #[staticmethod]
    #[pyo3(signature = (text, record, label = "<string>".to_string(), record_label = "record.csv".to_string()))]
    fn parse(
        py: Python<'_>,
        text: String,
        record: Vec<u8>,
        label: String,
        record_label: String,
    ) -> PyResult<PyExperiment> {
        py.detach(|| {
            let exp = input::parse_experiment(&label, &text, &record_label, &record)
                .map_err(|e| Error::input(&label, e.0))?;
            Ok(PyExperiment {
                exp,
                label: label.clone(),
            })
        })
        .map_err(|e: Error| e.into_py(py))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.exp.name
    }

    #[getter]
    fn samples(&self) -> usize {
        self.exp.record.len()
    }

    /// The identification (`stiction identify`): its JSON and the chosen model's file text.
    #[pyo3(signature = (validate = None))]
    fn identify(
        &self,
        py: Python<'_>,
        validate: Option<PyRef<'_, PyExperiment>>,
    ) -> PyResult<(String, String)> {
        let other = validate.as_ref().map(|v| &v.exp);
        py.detach(|| {
            let id = stiction_workbench::identify::identify(&self.exp, other)
                .map_err(|f| Error::of_failure(&self.label, f))?;
            let model = id.chosen_model(&self.exp).to_toml();
            Ok((
                json_text(&export::identification_json(&self.exp, &id))?,
                model,
            ))
        })
        .map_err(|e: Error| e.into_py(py))
    }

    /// The record replayed with `model` (`stiction replay`): the errors as JSON and the measured
    /// and simulated columns.
    fn replay<'py>(
        &self,
        py: Python<'py>,
        model: PyRef<'_, PyDriveModel>,
    ) -> PyResult<(String, Bound<'py, PyList>)> {
        let m = &model.model;
        let (errors, cols) = py
            .detach(|| {
                let r = stiction_workbench::replay::replay(&self.exp, m)
                    .map_err(|f| Error::of_failure(&self.label, f))?;
                let n = r.time.len();
                let cut = |v: &[f64]| v[..n.min(v.len())].to_vec();
                let cols = vec![
                    ("t".to_string(), Column::F64(r.time.clone())),
                    (
                        "position_measured".to_string(),
                        Column::F64(cut(self.exp.position())),
                    ),
                    ("position".to_string(), Column::F64(r.position.clone())),
                    (
                        "speed_measured".to_string(),
                        Column::F64(r.speed_measured.clone()),
                    ),
                    ("speed".to_string(), Column::F64(r.speed.clone())),
                    (
                        "control_measured".to_string(),
                        Column::F64(cut(self.exp.control())),
                    ),
                    ("control".to_string(), Column::F64(r.control.clone())),
                    ("force".to_string(), Column::F64(r.force.clone())),
                    ("friction".to_string(), Column::F64(r.friction.clone())),
                ];
                let mut e = export::errors_json(&r);
                if let Some(o) = e.as_object_mut() {
                    o.insert("samples".into(), n.into());
                }
                Ok((json_text(&e)?, cols))
            })
            .map_err(|e: Error| e.into_py(py))?;
        Ok((errors, columns_py(py, cols)?))
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PySweep>()?;
    m.add_class::<PyDriveModel>()?;
    m.add_class::<PyExperiment>()?;
    m.add_function(wrap_pyfunction!(builtin_names, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_source, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add("MAX_POINTS", sweep::MAX_POINTS)?;
    Ok(())
}
