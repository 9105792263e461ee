//! The handlers of `/api/*`. Each request's work runs on a blocking thread (the runs use the
//! workbench's rayon pool) behind the admission and run limits of [`crate::Limits`].

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::extract::{RawQuery, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use http_body_util::{BodyExt, LengthLimitError, Limited};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use stiction_sim::Trace;
use stiction_workbench::{
    Failure, Format, Run, Scenario, StructureResult, export, input, message, prepare, run_prepared,
    slug, study,
};
use tokio::sync::Semaphore;

use crate::Limits;
use crate::error::ApiError;
use crate::intake::{self, LABEL};
use crate::traces;
use crate::work::{self, Memory};

/// Shared by every request.
#[derive(Clone)]
pub struct AppState(Arc<Inner>);

struct Inner {
    limits: Limits,
    /// Requests admitted to run or wait (`max_running + max_waiting`).
    admission: Arc<Semaphore>,
    /// Requests running.
    running: Arc<Semaphore>,
    /// `GET /api/scenarios`, built once.
    scenarios: Bytes,
    /// Designs and runs remembered.
    memory: Memory,
}

impl AppState {
    /// The state for `limits`.
    pub fn new(limits: Limits) -> Self {
        let scenarios = Bytes::from(scenarios_json());
        AppState(Arc::new(Inner {
            admission: Arc::new(Semaphore::new(limits.max_running + limits.max_waiting)),
            running: Arc::new(Semaphore::new(limits.max_running.max(1))),
            memory: Memory::new(limits.memory_bytes),
            limits,
            scenarios,
        }))
    }

    fn limits(&self) -> &Limits {
        &self.0.limits
    }

    /// The remembered designs and runs.
    pub fn memory(&self) -> &Memory {
        &self.0.memory
    }

    /// Runs `work` on a blocking thread once a run slot is free: refused at once (503) when every
    /// slot and waiting place is taken, or when no slot frees within the time limit; the work
    /// gets the deadline of its runs and is answered 503 past the time limit.
    async fn run<T: Send + 'static>(
        &self,
        work: impl FnOnce(Deadline) -> Result<T, ApiError> + Send + 'static,
    ) -> Result<T, ApiError> {
        let l = &self.0.limits;
        let busy = || ApiError::Busy {
            running: l.max_running,
            waiting: l.max_waiting,
        };
        let _admitted = self
            .0
            .admission
            .clone()
            .try_acquire_owned()
            .map_err(|_| busy())?;
        let slot = tokio::time::timeout(l.time_limit, self.0.running.clone().acquire_owned())
            .await
            .map_err(|_| busy())?
            .map_err(|_| busy())?;
        let deadline = Deadline::after(l.time_limit);
        let task = tokio::task::spawn_blocking(move || {
            // The slot is held until the work is really done, even if the answer went out.
            let _slot = slot;
            work(deadline)
        });
        // The runs stop themselves at the deadline; this bounds the rest (design, analysis,
        // serialization) with some grace.
        let grace = l.time_limit + Duration::from_millis(500).max(l.time_limit / 2);
        match tokio::time::timeout(grace, task).await {
            Ok(Ok(r)) => r,
            Ok(Err(e)) => Err(ApiError::Internal {
                message: format!("a worker failed: {e}"),
            }),
            Err(_) => Err(ApiError::TimeLimit {
                seconds: l.time_limit.as_secs_f64(),
            }),
        }
    }
}

/// When a request's runs must stop, and the limit it came from (for the message).
#[derive(Clone, Copy, Debug)]
pub struct Deadline {
    /// The instant.
    pub at: Instant,
    /// The time limit it is the end of.
    pub limit: Duration,
}

impl Deadline {
    /// `limit` from now.
    pub fn after(limit: Duration) -> Self {
        Deadline {
            at: Instant::now() + limit,
            limit,
        }
    }

    fn passed(&self) -> bool {
        Instant::now() >= self.at
    }

    fn error(&self) -> ApiError {
        ApiError::TimeLimit {
            seconds: self.limit.as_secs_f64(),
        }
    }
}

/// A request's scenario as text and the form its content type names: the body read within the
/// limits, then checked to be UTF-8.
async fn scenario_text(
    st: &AppState,
    headers: &HeaderMap,
    body: Body,
) -> Result<(String, Format), ApiError> {
    let bytes = read_body(
        headers,
        body,
        st.limits().max_body_bytes,
        st.limits().time_limit,
    )
    .await?;
    let format = intake::format_of(headers)?;
    Ok((intake::text(&bytes)?.to_string(), format))
}

/// The body, at most `limit` bytes (413 past it, by the declared length or while reading),
/// arriving within `within` (408 past it: a slow sender holds no connection for long).
async fn read_body(
    headers: &HeaderMap,
    body: Body,
    limit: usize,
    within: Duration,
) -> Result<Bytes, ApiError> {
    tokio::time::timeout(within, read_body_now(headers, body, limit))
        .await
        .unwrap_or(Err(ApiError::SlowBody {
            seconds: within.as_secs_f64(),
        }))
}

async fn read_body_now(headers: &HeaderMap, body: Body, limit: usize) -> Result<Bytes, ApiError> {
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(ApiError::TooLarge { limit });
    }
    match Limited::new(body, limit).collect().await {
        Ok(c) => Ok(c.to_bytes()),
        Err(e) if e.downcast_ref::<LengthLimitError>().is_some() => {
            Err(ApiError::TooLarge { limit })
        }
        Err(e) => Err(ApiError::unparsable(
            None,
            format!("the request body could not be read: {e}"),
        )),
    }
}

fn json_response(status: StatusCode, body: Vec<u8>) -> Response {
    let mut r = (status, body).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

fn to_json<T: Serialize>(v: &T) -> Result<Vec<u8>, ApiError> {
    serde_json::to_vec(v).map_err(|e| ApiError::Internal {
        message: format!("cannot write the answer: {e}"),
    })
}

/// The query's `points` (curve length), the only query key of the run endpoints.
fn points(query: Option<&str>, limits: &Limits) -> Result<usize, ApiError> {
    let mut points = limits.default_points;
    for pair in query
        .unwrap_or_default()
        .split('&')
        .filter(|p| !p.is_empty())
    {
        let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
        if k != "points" {
            return Err(ApiError::unparsable(
                Some(k),
                format!("unknown query key `{k}`; the only one here is `points`"),
            ));
        }
        let (lo, hi) = (MIN_POINTS, limits.max_points);
        points = v
            .parse::<usize>()
            .ok()
            .filter(|p| (lo..=hi).contains(p))
            .ok_or_else(|| {
                ApiError::invalid(
                    "points",
                    format!(
                        "points must be an integer in [{lo}, {hi}] (samples per curve), got {v}"
                    ),
                )
            })?;
    }
    Ok(points)
}

/// Fewest samples per curve a request may ask for.
pub const MIN_POINTS: usize = 12;

/// Samples of every run of `scenarios`, refused past the limit (422, with the numbers).
fn check_samples(scenarios: &[Scenario], limits: &Limits) -> Result<(), ApiError> {
    let mut total: u64 = 0;
    let mut parts = Vec::new();
    for sc in scenarios {
        let per = (sc.duration / sc.engine.sample_time).ceil() as u64 + 1;
        let n = sc.structures.len() as u64;
        total = total.saturating_add(per.saturating_mul(n));
        parts.push(format!("{n} structures x {per} samples"));
    }
    if total > limits.max_samples {
        return Err(ApiError::invalid(
            "duration",
            format!(
                "{LABEL}: the request would simulate {} = {total} samples, more than the \
                 server's limit of {} (duration / drive.sample_time + 1 per structure): shorten \
                 duration, raise drive.sample_time or list fewer structures, or use `stiction \
                 simulate`",
                parts.join(" + "),
                limits.max_samples
            ),
        ));
    }
    Ok(())
}

/// A workbench [`Failure`]: bad input (422, with the key it names), a run that ran out of time
/// (503), or a failed run (422).
fn failure(f: Failure, sc: &[Scenario], deadline: Deadline) -> ApiError {
    match f {
        Failure::Input(m) => ApiError::Invalid {
            key: message::structure_key(&m, sc).or_else(|| intake::key_of(&m)),
            message: m,
        },
        Failure::Run(_) if deadline.passed() => deadline.error(),
        Failure::Run(m) => ApiError::RunFailed { message: m },
    }
}

// ---------------------------------------------------------------------------------------------
// GET /api/scenarios, GET /api/limits

/// The built-in study: file, name, description, structure names, its TOML source and its JSON
/// form (what the page edits).
fn scenarios_json() -> Vec<u8> {
    let list: Vec<Value> = study::FILES
        .iter()
        .map(|(file, src)| {
            let form = intake::to_value(src, Format::Toml).unwrap_or(Value::Null);
            let sc = input::parse(&format!("scenarios/{file}"), src, None).ok();
            json!({
                "file": file,
                "name": sc.as_ref().map(|s| s.name.clone()),
                "description": sc.as_ref().map(|s| s.description.clone()),
                "mode": sc.as_ref().map(export::mode_name),
                "structures": sc.as_ref().map(|s| s.structures.iter().map(|t| t.name.clone()).collect::<Vec<_>>()),
                "source": src,
                "scenario": form,
            })
        })
        .collect();
    serde_json::to_vec(&json!({ "scenarios": list })).unwrap_or_default()
}

/// `GET /api/scenarios`.
pub async fn scenarios(State(st): State<AppState>) -> Response {
    json_response(StatusCode::OK, st.0.scenarios.to_vec())
}

/// `GET /api/limits`.
pub async fn limits(State(st): State<AppState>) -> Response {
    let l = st.limits();
    let body = json!({
        "max_body_bytes": l.max_body_bytes,
        "max_replay_bytes": l.max_replay_bytes,
        "max_samples": l.max_samples,
        "max_csv_samples": l.max_csv_samples,
        "time_limit_s": l.time_limit.as_secs_f64(),
        "max_running": l.max_running,
        "max_waiting": l.max_waiting,
        "default_points": l.default_points,
        "min_points": MIN_POINTS,
        "max_points": l.max_points,
        "max_nesting": intake::MAX_NESTING,
    });
    json_response(StatusCode::OK, body.to_string().into_bytes())
}

// ---------------------------------------------------------------------------------------------
// POST /api/scenario: validation and the two forms

/// `POST /api/scenario`: a scenario (TOML or JSON) validated, and given back in its JSON form
/// (the keys as written) and as TOML text.
pub async fn scenario(State(st): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    let r = async {
        let (src, format) = scenario_text(&st, &headers, body).await?;
        st.run(move |_| {
            let (sc, form) = intake::scenario(&src, format)?;
            let toml = intake::to_toml(&form)?;
            to_json(&json!({
                "name": sc.name,
                "mode": export::mode_name(&sc),
                "structures": sc.structures.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
                "units": work::units_json(&sc),
                "scenario": form,
                "toml": toml,
            }))
        })
        .await
    }
    .await;
    answer(r)
}

fn answer(r: Result<Vec<u8>, ApiError>) -> Response {
    match r {
        Ok(b) => json_response(StatusCode::OK, b),
        Err(e) => e.into_response(),
    }
}

// ---------------------------------------------------------------------------------------------
// POST /api/design

/// `POST /api/design`: the design table of every structure (`stiction design --json`).
pub async fn design(State(st): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    let r = async {
        let (src, format) = scenario_text(&st, &headers, body).await?;
        let st2 = st.clone();
        st.run(move |deadline| {
            let (sc, _) = intake::scenario(&src, format)?;
            let scs = [sc];
            let sc = &scs[0];
            let rows: Vec<Value> = st2
                .memory()
                .analysed_all(sc)
                .iter()
                .map(|d| match d.as_ref() {
                    Ok((_, row)) => Ok(row.clone()),
                    Err(e) => Err(failure(work::failure_of(sc, e), &scs, deadline)),
                })
                .collect::<Result<_, _>>()?;
            to_json(&json!({
                "scenario": sc.name,
                "mode": export::mode_name(sc),
                "units": work::units_json(sc),
                "structures": rows,
            }))
        })
        .await
    }
    .await;
    answer(r)
}

// ---------------------------------------------------------------------------------------------
// POST /api/simulate, POST /api/simulate/csv

async fn run_endpoint(
    st: AppState,
    query: Option<String>,
    headers: HeaderMap,
    body: Body,
    csv: bool,
) -> Result<Response, ApiError> {
    let limits = st.limits().clone();
    let bytes = read_body(&headers, body, limits.max_body_bytes, limits.time_limit).await?;
    let format = intake::format_of(&headers)?;
    let points = points(query.as_deref(), &limits)?;
    let src = intake::text(&bytes)?.to_string();
    let (sc, _) = intake::scenario(&src, format)?;
    check_samples(std::slice::from_ref(&sc), &limits)?;
    let state = st.clone();
    if !csv {
        let t0 = Instant::now();
        let b = st
            .run(move |d| {
                state.0.memory.simulate(sc, points, d, &|f, sc| {
                    failure(f, std::slice::from_ref(sc), d)
                })
            })
            .await?;
        let mut r = json_response(StatusCode::OK, b);
        // The time is a header, not part of the body: the same input gives the same body.
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        if let Ok(v) = HeaderValue::from_str(&format!("work;dur={ms:.2}")) {
            r.headers_mut().insert("server-timing", v);
        }
        return Ok(r);
    }
    let per = work::samples(&sc);
    let total = per.saturating_mul(sc.structures.len() as u64);
    if total > limits.max_csv_samples {
        return Err(ApiError::invalid(
            "duration",
            format!(
                "{LABEL}: the CSV would hold {} structures x {per} samples = {total} rows, more \
                 than the server's limit of {} for a download: use `stiction simulate` for it",
                sc.structures.len(),
                limits.max_csv_samples
            ),
        ));
    }
    let name = slug(&sc.name);
    let b = st
        .run(move |d| {
            state
                .0
                .memory
                .csv(sc, d, &|f, sc| failure(f, std::slice::from_ref(sc), d))
        })
        .await?;
    let mut r = (StatusCode::OK, b).into_response();
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/csv; charset=utf-8"),
    );
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}.csv\"")) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(r)
}

/// `POST /api/simulate`: design, metrics and reduced traces of every structure.
pub async fn simulate(
    State(st): State<AppState>,
    RawQuery(q): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Response {
    run_endpoint(st, q, headers, body, false)
        .await
        .unwrap_or_else(IntoResponse::into_response)
}

/// `POST /api/simulate/csv`: every sample of every structure as CSV.
pub async fn simulate_csv(State(st): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    run_endpoint(st, None, headers, body, true)
        .await
        .unwrap_or_else(IntoResponse::into_response)
}

// ---------------------------------------------------------------------------------------------
// POST /api/compare

/// One scenario of a comparison: a built-in file, TOML text, or the JSON form.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
enum CompareItem {
    Builtin(String),
    Toml(String),
    Json(Value),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CompareRequest {
    #[serde(default)]
    scenarios: Vec<CompareItem>,
}

fn compare_scenarios(req: CompareRequest) -> Result<Vec<Scenario>, ApiError> {
    if req.scenarios.is_empty() {
        return study::builtin().map_err(|e| ApiError::Internal { message: e.0 });
    }
    req.scenarios
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let at = |e: ApiError| match e {
                ApiError::Invalid { key, message } => ApiError::Invalid {
                    key: key.map(|k| format!("scenarios[{}].{k}", i + 1)),
                    message: format!("scenarios[{}]: {message}", i + 1),
                },
                ApiError::Unparsable { key, message } => ApiError::Unparsable {
                    key,
                    message: format!("scenarios[{}]: {message}", i + 1),
                },
                e => e,
            };
            match item {
                CompareItem::Builtin(f) => {
                    let src = study::FILES
                        .iter()
                        .find(|(n, _)| n == f)
                        .map(|(_, s)| *s)
                        .ok_or_else(|| {
                            ApiError::invalid(
                                &format!("scenarios[{}].builtin", i + 1),
                                format!(
                                    "scenarios[{}].builtin must be one of {}, got \"{f}\"",
                                    i + 1,
                                    study::FILES.map(|(n, _)| n).join(" | ")
                                ),
                            )
                        })?;
                    intake::scenario(src, Format::Toml)
                        .map(|(s, _)| s)
                        .map_err(at)
                }
                CompareItem::Toml(src) => intake::scenario(src, Format::Toml)
                    .map(|(s, _)| s)
                    .map_err(at),
                CompareItem::Json(v) => intake::scenario_from_value(v).map_err(at),
            }
        })
        .collect()
}

/// `POST /api/compare`: several scenarios (none: the built-in study), every structure's metrics,
/// and the main table (each scenario's headline metric per structure).
pub async fn compare(State(st): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    let r = async {
        let limits = st.limits().clone();
        let bytes = read_body(&headers, body, limits.max_body_bytes, limits.time_limit).await?;
        if intake::format_of(&headers)? != Format::Json {
            return Err(ApiError::UnsupportedMediaType {
                got:
                    "a TOML body (POST /api/compare takes application/json: {\"scenarios\": [...]})"
                        .into(),
            });
        }
        let src = intake::text(&bytes)?;
        intake::check_nesting(src, Format::Json)?;
        let req: CompareRequest = if src.trim().is_empty() {
            CompareRequest { scenarios: vec![] }
        } else {
            serde_json::from_str(src).map_err(|e| {
                ApiError::unparsable(
                    None,
                    format!(
                        "request: {e}; expected {{\"scenarios\": [{{\"builtin\": FILE}} | \
                         {{\"toml\": TEXT}} | {{\"json\": SCENARIO}}, ...]}}"
                    ),
                )
            })?
        };
        let scenarios = compare_scenarios(req)?;
        check_samples(&scenarios, &limits)?;
        st.run(move |deadline| compare_blocking(scenarios, deadline))
            .await
    }
    .await;
    answer(r)
}

/// The comparison of `scenarios` (their metrics and the main table).
pub fn compare_blocking(
    mut scenarios: Vec<Scenario>,
    deadline: Deadline,
) -> Result<Vec<u8>, ApiError> {
    for sc in &mut scenarios {
        sc.engine.budget.deadline = Some(deadline.at);
    }
    let copy = scenarios.clone();
    let prepared = prepare(scenarios).map_err(|f| failure(f, &copy, deadline))?;
    let finish = |_: &Scenario, r: StructureResult| {
        Ok(StructureResult {
            run: Run {
                trace: Trace::default(),
                ..r.run
            },
            metrics: r.metrics,
        })
    };
    let results =
        run_prepared(prepared, &|_, _| {}, &finish).map_err(|f| failure(f, &copy, deadline))?;
    let mut rows: Vec<String> = Vec::new();
    for sr in &results {
        for s in &sr.structures {
            if !rows.contains(&s.run.structure) {
                rows.push(s.run.structure.clone());
            }
        }
    }
    let table_rows: Vec<Value> = rows
        .iter()
        .map(|name| {
            let values: Vec<Value> = results
                .iter()
                .map(|sr| {
                    sr.structures
                        .iter()
                        .find(|s| &s.run.structure == name)
                        .and_then(|s| {
                            s.metrics
                                .fields()
                                .into_iter()
                                .find(|(k, _)| *k == sr.scenario.headline)
                                .and_then(|(_, v)| v)
                        })
                        .filter(|v| v.is_finite())
                        .map_or(Value::Null, Value::from)
                })
                .collect();
            json!({"structure": name, "values": values})
        })
        .collect();
    to_json(&json!({
        "scenarios": results.iter().map(|sr| {
            let mut v = export::scenario_json(sr);
            if let Some(o) = v.as_object_mut() {
                o.insert("headline".into(), sr.scenario.headline.clone().into());
            }
            v
        }).collect::<Vec<_>>(),
        "table": {
            "columns": results.iter().map(|sr| json!({
                "scenario": sr.scenario.name, "headline": sr.scenario.headline,
            })).collect::<Vec<_>>(),
            "rows": table_rows,
        },
    }))
}

// ---------------------------------------------------------------------------------------------
// POST /api/replay

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplayRequest {
    /// The experiment file's text (TOML).
    experiment: String,
    /// The record: CSV text.
    record: String,
    /// The drive model file's text (TOML).
    model: String,
    points: Option<usize>,
}

#[derive(Serialize)]
struct ReplayCurves {
    k: Vec<u32>,
    position_measured: Vec<f32>,
    position_simulated: Vec<f32>,
    speed_measured: Vec<f32>,
    speed_simulated: Vec<f32>,
    control_measured: Vec<f32>,
    control_simulated: Vec<f32>,
}

/// `POST /api/replay`: an experiment's record (CSV, in the request) replayed with a drive model
/// (`stiction replay`): the relative errors and the measured and simulated curves.
pub async fn replay(State(st): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    let r = async {
        let limits = st.limits().clone();
        let bytes = read_body(&headers, body, limits.max_replay_bytes, limits.time_limit).await?;
        if intake::format_of(&headers)? != Format::Json {
            return Err(ApiError::UnsupportedMediaType {
                got: "a TOML body (POST /api/replay takes application/json: {\"experiment\", \
                      \"record\", \"model\"})"
                    .into(),
            });
        }
        let src = intake::text(&bytes)?;
        intake::check_nesting(src, Format::Json)?;
        let req: ReplayRequest = serde_json::from_str(src).map_err(|e| {
            ApiError::unparsable(
                None,
                format!(
                    "request: {e}; expected {{\"experiment\": TOML, \"record\": CSV, \"model\": \
                     TOML, \"points\": N}}"
                ),
            )
        })?;
        let points = match req.points {
            None => limits.default_points,
            Some(p) if (MIN_POINTS..=limits.max_points).contains(&p) => p,
            Some(p) => {
                return Err(ApiError::invalid(
                    "points",
                    format!(
                        "points must be an integer in [{MIN_POINTS}, {}] (samples per curve), got {p}",
                        limits.max_points
                    ),
                ));
            }
        };
        for (key, text) in [("experiment", &req.experiment), ("model", &req.model)] {
            intake::check_nesting(text, Format::Toml).map_err(|e| match e {
                ApiError::Unparsable { message, .. } => ApiError::Unparsable {
                    key: Some(key.into()),
                    message: message.replacen(LABEL, key, 1),
                },
                e => e,
            })?;
        }
        st.run(move |deadline| replay_blocking(req, points, &limits, deadline))
            .await
    }
    .await;
    answer(r)
}

fn replay_blocking(
    req: ReplayRequest,
    points: usize,
    limits: &Limits,
    deadline: Deadline,
) -> Result<Vec<u8>, ApiError> {
    let input_err = |m: String| ApiError::Invalid {
        key: intake::key_of(&m),
        message: m,
    };
    let exp = input::parse_experiment(
        "experiment",
        &req.experiment,
        "record.csv",
        req.record.as_bytes(),
    )
    .map_err(|e| input_err(e.0))?;
    let model = input::parse_model("model", &req.model).map_err(|e| input_err(e.0))?;
    let n = exp.record.len() as u64;
    if n > limits.max_samples {
        return Err(ApiError::invalid(
            "record",
            format!(
                "record: {n} samples, more than the server's limit of {}",
                limits.max_samples
            ),
        ));
    }
    let setup = stiction_workbench::replay::ReplaySetup::new(
        &exp,
        model.units,
        model.plant.tm,
        model.plant.tei,
    )
    .map_err(|f| match f {
        Failure::Input(m) => input_err(m),
        Failure::Run(m) => ApiError::RunFailed { message: m },
    })?
    .with_budget(stiction_sim::WorkBudget {
        deadline: Some(deadline.at),
        ..Default::default()
    });
    let r = setup.run(&model).map_err(|f| match f {
        Failure::Input(m) => input_err(m),
        Failure::Run(_) if deadline.passed() => deadline.error(),
        Failure::Run(m) => ApiError::RunFailed { message: m },
    })?;
    let pos = exp.position();
    let ctl = exp.control();
    let k = traces::keep(
        &[
            pos,
            &r.position,
            &r.speed_measured,
            &r.speed,
            ctl,
            &r.control,
        ],
        0,
        r.time.len().min(pos.len()),
        points,
    );
    let at = |v: &[f64]| {
        k.iter()
            .map(|&i| v.get(i as usize).copied().unwrap_or(0.0) as f32)
            .collect::<Vec<f32>>()
    };
    let u = exp.axis.units();
    to_json(&json!({
        "experiment": exp.name,
        "model": model.name,
        "samples": r.time.len(),
        "sample_time": exp.controller.sample_time,
        "units": {"position": u.position_unit(), "speed": u.speed_unit()},
        "errors": {
            "position_error_percent": r.errors.position_error_percent,
            "speed_error_percent": r.errors.speed_error_percent,
            "control_error_percent": r.errors.control_error_percent,
        },
        "traces": ReplayCurves {
            position_measured: at(pos),
            position_simulated: at(&r.position),
            speed_measured: at(&r.speed_measured),
            speed_simulated: at(&r.speed),
            control_measured: at(ctl),
            control_simulated: at(&r.control),
            k,
        },
    }))
}

// ---------------------------------------------------------------------------------------------
// Fallbacks

/// Unknown routes: 404 as JSON.
pub async fn not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::NotFound {
        path: uri.path().to_string(),
    }
}

/// A known route with another method: 405 as JSON.
pub async fn method_not_allowed(method: axum::http::Method) -> ApiError {
    ApiError::MethodNotAllowed {
        method: method.to_string(),
    }
}
