//! Running scenarios x structures in parallel (rayon), in a deterministic result order.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use stiction_design::Design;

use crate::metrics::Metrics;
use crate::scenario::{Run, Scenario, ScenarioError, slug};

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

/// A [`ScenarioError`] of scenario `sc` as a [`Failure`] (bad input or failed run).
fn failure(sc: &Scenario, e: ScenarioError) -> Failure {
    let msg = format!("scenario \"{}\": {e}", sc.name);
    if e.is_input_error() {
        Failure::Input(msg)
    } else {
        Failure::Run(msg)
    }
}

/// Scenarios whose every structure is designed and checked ([`prepare`]): what [`run_prepared`]
/// runs.
pub struct Prepared {
    scenarios: Vec<Scenario>,
    /// `designs[s][i]`: structure `i` of scenario `s`.
    designs: Vec<Vec<Design>>,
}

impl Prepared {
    /// The scenarios, in input order.
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// The design of structure `i` of scenario `s`.
    pub fn design(&self, s: usize, i: usize) -> &Design {
        &self.designs[s][i]
    }
}

/// Finds every bad input before any run starts: scenario names that give the same file name, and
/// every structure of every scenario designed and checked ([`Scenario::prepare`], in parallel).
/// The first error in input order is returned (always a [`Failure::Input`]), so what is reported
/// does not depend on the order in which designs or runs finish.
pub fn prepare(scenarios: Vec<Scenario>) -> Result<Prepared, Failure> {
    for (i, a) in scenarios.iter().enumerate() {
        if let Some(b) = scenarios[..i]
            .iter()
            .find(|b| slug(&b.name) == slug(&a.name))
        {
            return Err(Failure::Input(format!(
                "scenarios \"{}\" and \"{}\" have the same file name {}.svg: give them distinct names",
                b.name,
                a.name,
                slug(&a.name)
            )));
        }
    }
    let jobs = jobs(&scenarios);
    let results: Vec<Result<Design, Failure>> = jobs
        .par_iter()
        .map(|&(s, i)| {
            scenarios[s]
                .prepare(i)
                .map_err(|e| failure(&scenarios[s], e))
        })
        .collect();
    let mut it = results.into_iter();
    let mut designs = Vec::with_capacity(scenarios.len());
    for sc in &scenarios {
        let mut d = Vec::with_capacity(sc.structures.len());
        for _ in 0..sc.structures.len() {
            match it.next() {
                Some(r) => d.push(r?),
                None => return Err(Failure::Run("internal: missing design".into())),
            }
        }
        designs.push(d);
    }
    Ok(Prepared { scenarios, designs })
}

/// `(scenario, structure)` for every structure, in input order.
fn jobs(scenarios: &[Scenario]) -> Vec<(usize, usize)> {
    scenarios
        .iter()
        .enumerate()
        .flat_map(|(s, sc)| (0..sc.structures.len()).map(move |i| (s, i)))
        .collect()
}

/// Runs structure `i` of `sc` with its prepared design; a non-finite metric fails the run.
fn one(sc: &Scenario, i: usize, design: Design) -> Result<StructureResult, Failure> {
    let run = sc.run_design(i, design).map_err(|e| failure(sc, e))?;
    let metrics = sc
        .checked_metrics(i, &run.trace)
        .map_err(|e| failure(sc, e))?;
    Ok(StructureResult { run, metrics })
}

/// Runs every structure of every scenario, in parallel (rayon); results in input order, so the
/// same input gives the same results whatever the thread count. Every bad input (including an
/// impossible design) is found first, before any run starts ([`prepare`]).
pub fn run_all(scenarios: Vec<Scenario>) -> Result<Vec<ScenarioResult>, Failure> {
    run_all_with_progress(scenarios, &|_, _| {})
}

/// [`run_all`], calling `progress(done, total)` after each structure's run (from worker threads,
/// in completion order) so that a front end can show progress.
pub fn run_all_with_progress(
    scenarios: Vec<Scenario>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<ScenarioResult>, Failure> {
    run_prepared(prepare(scenarios)?, progress, &|_, r| Ok(r))
}

/// What a front end does with one finished structure, in the worker thread, before the next run
/// starts there: write its CSV, keep a reduced trace. Called with the scenario and the result;
/// what it returns is kept.
pub type Finish<'a> =
    dyn Fn(&Scenario, StructureResult) -> Result<StructureResult, Failure> + Sync + 'a;

/// Runs prepared scenarios ([`prepare`]) as [`run_all_with_progress`] does, handing every
/// structure's result to `finish` as soon as it is done (so a long run can be streamed to a file
/// and dropped instead of every trace waiting in memory for the last run). A failure here is a
/// failed run (a run that diverged, a metric that overflowed, an output that could not be
/// written).
pub fn run_prepared(
    prepared: Prepared,
    progress: &(dyn Fn(usize, usize) + Sync),
    finish: &Finish<'_>,
) -> Result<Vec<ScenarioResult>, Failure> {
    let Prepared { scenarios, designs } = prepared;
    let jobs: Vec<(usize, usize, Design)> = designs
        .into_iter()
        .enumerate()
        .flat_map(|(s, d)| d.into_iter().enumerate().map(move |(i, d)| (s, i, d)))
        .collect();
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let results: Vec<Result<StructureResult, Failure>> = jobs
        .into_par_iter()
        .map(|(s, i, design)| {
            let r = one(&scenarios[s], i, design).and_then(|r| finish(&scenarios[s], r));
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
