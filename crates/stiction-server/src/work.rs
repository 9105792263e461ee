//! The work of a simulation request: every structure designed and run in parallel (the
//! workbench's rayon pool), its trace reduced in the worker and dropped there, designs and runs
//! remembered ([`crate::memo`]). Errors as the command line's `prepare` and `run_prepared` word
//! and order them: the first bad input in structure order wins over any failed run.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use serde::ser::Error as _;
use serde_json::{Value, json};
use stiction_design::Design;
use stiction_workbench::{Failure, Scenario, ScenarioError, StructureResult, export};

use crate::api::Deadline;
use crate::error::ApiError;
use crate::memo::Memo;
use crate::traces::{self, Zoom};

/// A design and its row of the design table.
type Designed = Result<(Design, Value), ScenarioError>;

/// What a finished run leaves: its metrics (as `metrics.json` has them) and its reduced curves,
/// written as JSON in the worker that ran it (the answer only copies them).
pub struct Outcome {
    /// `{name, structure, metrics}`.
    pub metrics: Value,
    /// The whole run, reduced ([`traces::Curves`] as JSON).
    pub curves: String,
    /// The zoom window, at full resolution where it fits ([`traces::Curves`] as JSON).
    pub zoom_curves: String,
    /// The zoom window.
    pub zoom: Zoom,
}

impl Outcome {
    fn bytes(&self) -> usize {
        // The two curve sets as JSON text, and the metrics.
        self.curves.len() + self.zoom_curves.len() + 4096
    }
}

/// A run's outcome, or the error of writing its curves as JSON (an internal error of the answer).
type Written = Result<Arc<Outcome>, serde_json::Error>;

/// The remembered designs and runs of one server.
pub struct Memory {
    designs: Memo<Designed>,
    runs: Memo<Outcome>,
    /// What the last design and the last run of a structure took to compute (s), by scenario and
    /// structure name: the order in which the structures of the next request are given out.
    costs: Mutex<HashMap<String, [f64; 2]>>,
}

impl Memory {
    /// A memory of about `bytes` (a quarter for designs, the rest for runs).
    pub fn new(bytes: usize) -> Self {
        Memory {
            designs: Memo::new(bytes / 4),
            runs: Memo::new(bytes - bytes / 4),
            costs: Mutex::new(HashMap::new()),
        }
    }

    /// Notes that part `part` (0 design, 1 run) of structure `i` took `seconds`.
    fn took(&self, sc: &Scenario, i: usize, part: usize, seconds: f64) {
        if let Ok(mut c) = self.costs.lock() {
            // A drag goes on with the same scenario and structures: a handful of entries.
            if c.len() >= 1024 {
                c.clear();
            }
            c.entry(cost_key(sc, i)).or_insert([f64::INFINITY; 2])[part] = seconds;
        }
    }

    /// The expected time of structure `i`'s work: its design and its run unless remembered (the
    /// last time each took; unknown: infinite, first).
    fn expected(&self, sc: &Scenario, i: usize, design_key: &str, run_remembered: bool) -> f64 {
        let [design, run] = self
            .costs
            .lock()
            .ok()
            .and_then(|c| c.get(&cost_key(sc, i)).copied())
            .unwrap_or([f64::INFINITY; 2]);
        let design = if self.designs.contains(design_key) {
            0.0
        } else {
            design
        };
        let run = if run_remembered { 0.0 } else { run };
        design + run
    }

    /// `(entries, bytes, hits, misses)` of the designs and of the runs.
    pub fn stats(&self) -> [(usize, usize, u64, u64); 2] {
        [self.designs.stats(), self.runs.stats()]
    }

    /// Structure `i` of `sc` designed and checked for a run ([`Scenario::prepare`]) with its
    /// design row; `key` is its [`design_key`] for a run.
    fn design(&self, sc: &Scenario, i: usize, key: &str) -> Arc<Designed> {
        self.designed(sc, i, true, key)
    }

    /// Structure `i` of `sc` designed and analysed as `stiction design` does
    /// ([`Scenario::design`]: explicit gains with an unstable loop are shown, not refused).
    pub fn analysed(&self, sc: &Scenario, i: usize) -> Arc<Designed> {
        self.designed(sc, i, false, &design_key(sc, i, false))
    }

    /// [`Memory::analysed`] for every structure of `sc`, in parallel, the designs that took
    /// longest last time given out first; in structure order.
    pub fn analysed_all(&self, sc: &Scenario) -> Vec<Arc<Designed>> {
        let keys: Vec<String> = (0..sc.structures.len())
            .map(|i| design_key(sc, i, false))
            .collect();
        let order = self.longest_first(sc, &keys, &|_| true);
        in_order(&order, &|i| self.designed(sc, i, false, &keys[i]))
    }

    /// The structures of `sc` ordered by their expected time, longest first (`keys`: their
    /// design keys, `remembered(i)`: whether structure `i`'s run needs no work); a stable sort
    /// keeps the structure order among equals.
    fn longest_first(
        &self,
        sc: &Scenario,
        keys: &[String],
        remembered: &dyn Fn(usize) -> bool,
    ) -> Vec<usize> {
        let expected: Vec<f64> = (0..keys.len())
            .map(|i| self.expected(sc, i, &keys[i], remembered(i)))
            .collect();
        let mut order: Vec<usize> = (0..keys.len()).collect();
        order.sort_by(|&a, &b| expected[b].total_cmp(&expected[a]));
        order
    }

    fn designed(&self, sc: &Scenario, i: usize, for_run: bool, key: &str) -> Arc<Designed> {
        let s = &sc.structures[i];
        if let Some(d) = self.designs.get(key) {
            return d;
        }
        let t0 = Instant::now();
        let d = if for_run { sc.prepare(i) } else { sc.design(i) };
        let d: Designed = d.map(|d| {
            let row = export::design_json(&s.name, &d, &sc.units);
            (d, row)
        });
        self.took(sc, i, 0, t0.elapsed().as_secs_f64());
        let d = Arc::new(d);
        self.designs.put(key.to_string(), d.clone(), 16 * 1024);
        d
    }

    /// Structure `i`'s run with `design`, reduced to `points` per curve; `key` is its
    /// [`run_key`].
    fn run(
        &self,
        sc: &Scenario,
        i: usize,
        design: &Design,
        points: usize,
        key: &str,
    ) -> Result<Written, ScenarioError> {
        if let Some(o) = self.runs.get(key) {
            return Ok(Ok(o));
        }
        let t0 = Instant::now();
        let run = sc.run_design(i, design.clone())?;
        let metrics = sc.checked_metrics(i, &run.trace)?;
        let r = StructureResult { run, metrics };
        let tr = &r.run.trace;
        let (zoom, (lo, hi)) = traces::zoom(sc, tr);
        let json = |lo, hi| {
            let c = traces::curves(&r.run.structure, sc, tr, lo, hi, points);
            // About 80 bytes per kept sample (an index and six f32 values): one allocation
            // instead of the doublings of a growing buffer.
            let mut out = Vec::with_capacity(80 * c.k.len() + 256);
            serde_json::to_writer(&mut out, &c)?;
            String::from_utf8(out).map_err(|e| serde_json::Error::custom(e.to_string()))
        };
        let (curves, zoom_curves) = match (json(0, tr.len()), json(lo, hi)) {
            (Ok(c), Ok(z)) => (c, z),
            (Err(e), _) | (_, Err(e)) => return Ok(Err(e)),
        };
        let o = Arc::new(Outcome {
            metrics: export::metrics_json(&r),
            curves,
            zoom_curves,
            zoom,
        });
        // Only a finished run is remembered: a failure (the deadline among them) is not.
        self.runs.put(key.to_string(), o.clone(), o.bytes());
        self.took(sc, i, 1, t0.elapsed().as_secs_f64());
        Ok(Ok(o))
    }
}

/// Everything a design of structure `i` depends on, and what it is for (a run, or the design
/// table).
fn design_key(sc: &Scenario, i: usize, for_run: bool) -> String {
    let s = &sc.structures[i];
    format!(
        "{for_run}\u{1}{:?}\u{1}{}\u{1}{:?}",
        s.request, s.name, sc.units
    )
}

/// The name under which the costs of structure `i`'s work are noted.
fn cost_key(sc: &Scenario, i: usize) -> String {
    format!("{}\u{1}{}", sc.name, sc.structures[i].name)
}

/// Everything a run of structure `i` depends on, and the curve length: the drive, friction,
/// engine (without the request's deadline), test, units, metrics settings and the structure.
fn run_key(sc: &Scenario, i: usize, points: usize) -> String {
    let mut engine = sc.engine;
    engine.budget.deadline = None;
    format!(
        "{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{:?}\u{1}{points}",
        sc.plant,
        sc.friction,
        engine,
        sc.reference,
        sc.duration,
        sc.design_tm,
        sc.mode,
        sc.units,
        sc.window_start,
        sc.stick_speed,
        sc.structures[i],
    )
}

/// A scenario error as the workbench's `run` words it (`scenario "NAME": ...`).
pub fn failure_of(sc: &Scenario, e: &ScenarioError) -> Failure {
    let m = format!("scenario \"{}\": {e}", sc.name);
    if e.is_input_error() {
        Failure::Input(m)
    } else {
        Failure::Run(m)
    }
}

/// `task(i)` for every `i` in `order`, on every thread of the pool, each thread taking the next
/// one of `order` when it is free (the longest first keeps the threads busy to the end); the
/// results in index order.
fn in_order<R: Send>(order: &[usize], task: &(dyn Fn(usize) -> R + Sync)) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let threads = rayon::current_num_threads().clamp(1, order.len().max(1));
    let mut done: Vec<(usize, R)> = (0..threads)
        .into_par_iter()
        .flat_map_iter(|_| {
            let mut mine = Vec::new();
            while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                mine.push((i, task(i)));
            }
            mine
        })
        .collect();
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// Every structure of `sc` designed, then run by `run` (in parallel, a structure's run right
/// after its design, the structures that took longest last time first); the first design error
/// in structure order, else the first run error. `remembered(i)`: whether `run` has structure
/// `i`'s run remembered.
pub fn per_structure<T: Send>(
    sc: &Scenario,
    memory: &Memory,
    remembered: &(dyn Fn(usize) -> bool + Sync),
    run: &(dyn Fn(usize, &Design) -> Result<T, ScenarioError> + Sync),
) -> Result<Vec<(Arc<Designed>, T)>, Failure> {
    type Done<T> = (Arc<Designed>, Option<Result<T, ScenarioError>>);
    let n = sc.structures.len();
    let keys: Vec<String> = (0..n).map(|i| design_key(sc, i, true)).collect();
    let order = memory.longest_first(sc, &keys, remembered);
    let done: Vec<Done<T>> = in_order(&order, &|i| {
        let d = memory.design(sc, i, &keys[i]);
        let r = match d.as_ref() {
            Ok((design, _)) => Some(run(i, design)),
            Err(_) => None,
        };
        (d, r)
    });
    if let Some(e) = done.iter().find_map(|(d, _)| d.as_ref().as_ref().err()) {
        return Err(failure_of(sc, e));
    }
    let mut out = Vec::with_capacity(done.len());
    for (d, r) in done {
        match r {
            Some(Ok(t)) => out.push((d, t)),
            Some(Err(e)) => return Err(failure_of(sc, &e)),
            None => return Err(Failure::Run("internal: a design is missing".into())),
        }
    }
    Ok(out)
}

/// The answer of `/api/simulate` up to its curves, which follow as `traces` (the reduced curves of
/// each structure) and `zoom` (the [`Zoom`] window with its own `traces`): see
/// [`Memory::simulate`].
#[derive(Serialize)]
struct Simulated<'a> {
    scenario: &'a str,
    mode: &'static str,
    duration: f64,
    window_start: f64,
    sample_time: f64,
    samples: usize,
    headline: &'a str,
    units: Value,
    design: Vec<&'a Value>,
    metrics: Vec<&'a Value>,
}

/// `object` (a struct with fields) written as JSON without its closing `}`: more fields follow.
fn open_object(out: &mut Vec<u8>, object: &impl Serialize) -> serde_json::Result<()> {
    serde_json::to_writer(&mut *out, object)?;
    out.pop();
    Ok(())
}

/// `,"key":[a,b,...]` of JSON texts.
fn json_list<'a>(out: &mut Vec<u8>, key: &str, items: impl Iterator<Item = &'a str>) {
    out.extend_from_slice(b",\"");
    out.extend_from_slice(key.as_bytes());
    out.extend_from_slice(b"\":[");
    for (i, item) in items.enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(item.as_bytes());
    }
    out.push(b']');
}

/// Unit names of a scenario's results (`p.u.` in per-unit).
pub fn units_json(sc: &Scenario) -> Value {
    let u = &sc.units;
    if u.is_per_unit() {
        return json!({"position": "p.u.", "speed": "p.u.", "torque": "p.u.", "per_unit": true});
    }
    json!({
        "position": u.position_unit(), "speed": u.speed_unit(), "torque": u.torque_unit(),
        "per_unit": false,
    })
}

/// Samples of one run of `sc`.
pub fn samples(sc: &Scenario) -> u64 {
    (sc.duration / sc.engine.sample_time).ceil() as u64 + 1
}

impl Memory {
    /// The simulation of `sc` as the page draws it: design rows, metrics, reduced traces and
    /// the zoom, as JSON. `map` turns a workbench failure into the answer's error.
    pub fn simulate(
        &self,
        mut sc: Scenario,
        points: usize,
        deadline: Deadline,
        map: &dyn Fn(Failure, &Scenario) -> ApiError,
    ) -> Result<Vec<u8>, ApiError> {
        sc.engine.budget.deadline = Some(deadline.at);
        let keys: Vec<String> = (0..sc.structures.len())
            .map(|i| run_key(&sc, i, points))
            .collect();
        let remembered = |i: usize| self.runs.contains(&keys[i]);
        let run = |i: usize, d: &Design| self.run(&sc, i, d, points, &keys[i]);
        let done = per_structure(&sc, self, &remembered, &run).map_err(|f| map(f, &sc))?;
        let internal = |e: &serde_json::Error| ApiError::Internal {
            message: format!("cannot write the answer: {e}"),
        };
        let rows: Vec<&Value> = done
            .iter()
            .filter_map(|(d, _)| d.as_ref().as_ref().ok().map(|(_, row)| row))
            .collect();
        let mut outcomes: Vec<&Outcome> = Vec::with_capacity(done.len());
        for (_, o) in &done {
            outcomes.push(o.as_ref().map_err(internal)?.as_ref());
        }
        let zoom = outcomes.first().map(|o| o.zoom.clone()).unwrap_or(Zoom {
            t0: 0.0,
            t1: sc.duration,
            title: String::new(),
        });
        let head = Simulated {
            scenario: &sc.name,
            mode: export::mode_name(&sc),
            duration: sc.duration,
            window_start: sc.window_start,
            sample_time: sc.engine.sample_time,
            samples: samples(&sc) as usize,
            headline: &sc.headline,
            units: units_json(&sc),
            design: rows,
            metrics: outcomes.iter().map(|o| &o.metrics).collect(),
        };
        // The curves were written as JSON in the workers: copied, not written again.
        let curves: usize = outcomes
            .iter()
            .map(|o| o.curves.len() + o.zoom_curves.len() + 2)
            .sum();
        let mut out = Vec::with_capacity(curves + 16 * 1024);
        open_object(&mut out, &head).map_err(|e| internal(&e))?;
        json_list(
            &mut out,
            "traces",
            outcomes.iter().map(|o| o.curves.as_str()),
        );
        out.extend_from_slice(b",\"zoom\":");
        open_object(&mut out, &zoom).map_err(|e| internal(&e))?;
        let zoomed = outcomes.iter().map(|o| o.zoom_curves.as_str());
        json_list(&mut out, "traces", zoomed);
        out.extend_from_slice(b"}}");
        Ok(out)
    }

    /// Every structure's CSV (the command line's columns and units) in one file, a first
    /// column naming the structure. Runs are not remembered here (their rows are the answer).
    pub fn csv(
        &self,
        mut sc: Scenario,
        deadline: Deadline,
        map: &dyn Fn(Failure, &Scenario) -> ApiError,
    ) -> Result<Vec<u8>, ApiError> {
        sc.engine.budget.deadline = Some(deadline.at);
        let rows = |i: usize, d: &Design| -> Result<Vec<u8>, ScenarioError> {
            let run = sc.run_design(i, d.clone())?;
            let metrics = sc.checked_metrics(i, &run.trace)?;
            let r = StructureResult { run, metrics };
            let text = export::csv(&sc, &r);
            let name = r.run.structure.replace('"', "\"\"");
            let mut out = Vec::with_capacity(text.len() + r.run.trace.len() * (name.len() + 3));
            for line in text.lines().skip(1) {
                out.extend_from_slice(b"\"");
                out.extend_from_slice(name.as_bytes());
                out.extend_from_slice(b"\",");
                out.extend_from_slice(line.as_bytes());
                out.push(b'\n');
            }
            Ok(out)
        };
        let done = per_structure(&sc, self, &|_| false, &rows).map_err(|f| map(f, &sc))?;
        let mut out = format!("structure,{}\n", export::csv_header(&sc)).into_bytes();
        for (_, b) in done {
            out.extend_from_slice(&b);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_given_out_in_any_order_comes_back_in_index_order() {
        for order in [vec![], vec![0], vec![3, 1, 0, 2], vec![6, 5, 4, 3, 2, 1, 0]] {
            let done = in_order(&order, &|i| i * 10);
            let mut expected: Vec<usize> = order.iter().map(|i| i * 10).collect();
            expected.sort_unstable();
            assert_eq!(done, expected);
        }
    }
}
