//! Running scenarios x structures in parallel (rayon), in a deterministic result order.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::metrics::Metrics;
use crate::scenario::{Run, Scenario, ScenarioError};

/// Why a command failed: bad input (exit 2) or a failed run (exit 1).
#[derive(Debug)]
pub enum Failure {
    /// The input is wrong (syntax, keys, values, an impossible design).
    Input(String),
    /// The input was fine but a run or an output failed.
    Run(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Input(s) | Failure::Run(s) => f.write_str(s),
        }
    }
}

impl Failure {
    /// Process exit code.
    pub fn code(&self) -> i32 {
        match self {
            Failure::Input(_) => 2,
            Failure::Run(_) => 1,
        }
    }
}

impl std::error::Error for Failure {}

impl From<crate::input::InputError> for Failure {
    fn from(e: crate::input::InputError) -> Self {
        Failure::Input(e.0)
    }
}

/// One structure's result.
pub struct StructureResult {
    /// The run (design + trace).
    pub run: Run,
    /// Its metrics.
    pub metrics: Metrics,
}

/// One scenario's results, structures in file order.
pub struct ScenarioResult {
    /// The scenario.
    pub scenario: Scenario,
    /// One entry per structure.
    pub structures: Vec<StructureResult>,
}

fn one(sc: &Scenario, i: usize) -> Result<StructureResult, Failure> {
    let scenario_err = |e: ScenarioError| {
        let msg = format!("scenario \"{}\": {e}", sc.name);
        if e.is_input_error() {
            Failure::Input(msg)
        } else {
            Failure::Run(msg)
        }
    };
    let design = sc.design(i).map_err(scenario_err)?;
    if design.forced && design.check.max_pole_magnitude >= 1.0 {
        return Err(Failure::Input(format!(
            "scenario \"{}\": structure \"{}\": the explicit gains give an unstable exact discrete \
             loop (largest |z| = {:.6} >= 1); refusing to simulate it (`stiction design` shows the poles)",
            sc.name, sc.structures[i].name, design.check.max_pole_magnitude
        )));
    }
    let run = sc.run_design(i, design).map_err(scenario_err)?;
    let metrics = sc.metrics(&run.trace);
    Ok(StructureResult { run, metrics })
}

/// Runs every structure of every scenario, in parallel (rayon); results in input order, so the
/// same input gives the same results whatever the thread count.
pub fn run_all(scenarios: Vec<Scenario>) -> Result<Vec<ScenarioResult>, Failure> {
    run_all_with_progress(scenarios, &|_, _| {})
}

/// [`run_all`], calling `progress(done, total)` after each structure's run (from worker threads,
/// in completion order) so that a front end can show progress.
pub fn run_all_with_progress(
    scenarios: Vec<Scenario>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<ScenarioResult>, Failure> {
    run_all_with(scenarios, progress, &|_, r| Ok(r))
}

/// What a front end does with one finished structure, in the worker thread, before the next run
/// starts there: write its CSV, keep a reduced trace. Called with the scenario and the result.
pub type Finish<'a> =
    dyn Fn(&Scenario, StructureResult) -> Result<StructureResult, Failure> + Sync + 'a;

/// [`run_all_with_progress`], handing every structure's result to `finish` as soon as it is
/// done; what `finish` returns is kept. So a long run can be streamed to a file and dropped
/// instead of every trace waiting in memory for the last run.
pub fn run_all_with(
    scenarios: Vec<Scenario>,
    progress: &(dyn Fn(usize, usize) + Sync),
    finish: &Finish<'_>,
) -> Result<Vec<ScenarioResult>, Failure> {
    let jobs: Vec<(usize, usize)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(s, sc)| (0..sc.structures.len()).map(move |i| (s, i)))
        .collect();
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let results: Vec<Result<StructureResult, Failure>> = jobs
        .par_iter()
        .map(|&(s, i)| {
            let r = one(&scenarios[s], i).and_then(|r| finish(&scenarios[s], r));
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            r
        })
        .collect();
    let mut it = results.into_iter();
    let mut out = Vec::with_capacity(scenarios.len());
    for sc in scenarios {
        let mut structures = Vec::with_capacity(sc.structures.len());
        for _ in 0..sc.structures.len() {
            // Every job produced exactly one result, in job order; the first failure wins.
            match it.next() {
                Some(r) => structures.push(r?),
                None => return Err(Failure::Run("internal: missing result".into())),
            }
        }
        out.push(ScenarioResult {
            scenario: sc,
            structures,
        });
    }
    Ok(out)
}
