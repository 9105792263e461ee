//! Scenario files: the raw TOML form (serde, unknown keys rejected with the nearest valid key
//! suggested), and its conversion into one validated [`Scenario`].

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::Deserialize;
use stiction_control::{MAX_FIR_TAPS, PositionFirParams};
use stiction_design::{
    DampingOptimum, DesignRequest, Drive, EstimatorKind, ExplicitGains, LoopMode, PositionFir,
    SpeedControllerForm, Structure,
};
use stiction_sim::friction::{CoulombViscous, FrictionModel, Karnopp, LuGre, Stribeck};
use stiction_sim::plant::{Cogging, Plant};
use stiction_sim::{EngineConfig, Noise, Signal};

use crate::compensation::{Compensation, HuntingSpec};
use crate::message::num;
use crate::metrics::{DEFAULT_STICK_SPEED, FIELD_NAMES};
use crate::ranges::{self, schema as sb};
use crate::scenario::{Scenario, StructureSpec};
use crate::units::{RotaryPosition, RotarySpeed, UnitSystem, Units};

mod compensation;
mod diagnose;
mod experiment;
mod plausible;

use diagnose::Doc;

pub use experiment::{controller_request, experiment_schema, load_experiment, parse_experiment};

/// Bad input: the message says which key, which constraint, and where (a front end reports it
/// as bad input: exit code 2 on the command line).
#[derive(Clone, Debug, PartialEq)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

fn bad(msg: impl Into<String>) -> InputError {
    InputError(msg.into())
}

/// A scenario: a drive, its friction, a test (reference, optional load) and the structures to
/// compare. Keys and units: the README's "Scenario files" section.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    #[schemars(length(min = 1, max = ranges::MAX_NAME_CHARS))]
    name: String,
    #[schemars(range(min = sb::DURATION.0, max = sb::DURATION.1))]
    duration: f64,
    description: Option<String>,
    #[serde(default)]
    drive: RawDrive,
    friction: Option<RawFriction>,
    reference: RawSignal,
    load: Option<RawSignal>,
    cogging: Option<RawCogging>,
    metrics: Option<RawMetrics>,
    units: Option<RawUnits>,
    /// A drive model file (`stiction identify` writes one), relative to this file: its
    /// `[units]`, `[drive]`, `[friction]` and `[load]` apply where this file does not give them.
    model: Option<String>,
    /// The structures to compare; absent: every structure of MODEL.md (A, B with each of the
    /// five estimators, C). An empty list is refused: it would compare nothing.
    #[serde(rename = "structure")]
    #[schemars(length(min = 1))]
    structures: Option<Vec<RawStructure>>,
}

impl RawScenario {
    /// The listed structures (none when the key is absent).
    fn listed(&self) -> &[RawStructure] {
        self.structures.as_deref().unwrap_or_default()
    }
}

/// A drive model file: the `[units]`, `[drive]`, `[friction]` and `[load]` tables of a scenario
/// (what `stiction identify` writes as `model.toml`).
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawModel {
    name: Option<String>,
    description: Option<String>,
    units: Option<RawUnits>,
    #[serde(default)]
    drive: RawDrive,
    friction: Option<RawFriction>,
    load: Option<RawSignal>,
}

/// Fills every key of `dst` that is absent from `src` (a scenario's `[drive]` over its model's).
macro_rules! fill_absent {
    ($dst:expr, $src:expr; $($f:ident),* $(,)?) => {
        $( if $dst.$f.is_none() { $dst.$f = $src.$f.take(); } )*
    };
}

impl RawScenario {
    /// Takes the model's tables where this scenario has none, and its `[drive]` keys where this
    /// scenario's `[drive]` does not give them. `[units]` only from the model: the model's values
    /// are in its units.
    fn merge_model(&mut self, model: RawModel, model_path: &str) -> Result<(), InputError> {
        if self.units.is_some() && model.units.is_some() {
            return Err(bad(format!(
                "[units] is given both here and by the model file {model_path}; the model's \
                 values are in its own units, so remove [units] here"
            )));
        }
        if self.units.is_none() {
            self.units = model.units;
        }
        let mut m = model.drive;
        fill_absent!(self.drive, m; tm, tb, tei, sample_time, torque_limit, encoder_resolution,
            noise, seed, tm_error, computation_delay, inertia, rated_torque, rated_speed,
            peak_torque, encoder_counts, mass, rated_force, force_limit);
        if self.friction.is_none() {
            self.friction = model.friction;
        }
        if self.load.is_none() {
            self.load = model.load;
        }
        Ok(())
    }
}

/// `[drive]`: per-unit (`tm`, `tb`), the per-unit physical-units form (`inertia`,
/// `rated_torque`, `rated_speed` in rpm), or with `[units]` SI rotary or linear keys.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawDrive {
    #[schemars(range(min = ranges::TM.lo, max = ranges::TM.hi))]
    tm: Option<f64>,
    #[schemars(range(min = ranges::TB.lo, max = ranges::TB.hi))]
    tb: Option<f64>,
    #[schemars(range(min = ranges::TEI.lo, max = ranges::TEI.hi))]
    tei: Option<f64>,
    #[schemars(range(min = ranges::SAMPLE_TIME.lo, max = ranges::SAMPLE_TIME.hi))]
    sample_time: Option<f64>,
    #[schemars(range(min = sb::LIMIT.0, max = sb::LIMIT.1))]
    torque_limit: Option<f64>,
    // 0 (an ideal encoder) or a quantum in range.
    #[schemars(range(min = 0.0, max = ranges::ENCODER_QUANTUM.hi))]
    #[schemars(extend("anyOf" = [{"maximum": 0.0}, {"minimum": ranges::ENCODER_QUANTUM.lo}]))]
    encoder_resolution: Option<f64>,
    #[schemars(range(min = ranges::NOISE.lo, max = ranges::NOISE.hi))]
    noise: Option<f64>,
    seed: Option<u64>,
    #[schemars(range(min = ranges::TM_ERROR.lo, max = ranges::TM_ERROR.hi))]
    tm_error: Option<f64>,
    computation_delay: Option<bool>,
    // physical-units form
    #[schemars(range(min = sb::INERTIA.0, max = sb::INERTIA.1))]
    inertia: Option<f64>,
    #[schemars(range(min = ranges::RATED_TORQUE.lo, max = ranges::RATED_TORQUE.hi))]
    rated_torque: Option<f64>,
    #[schemars(range(min = sb::RATED_SPEED.0, max = sb::RATED_SPEED.1))]
    rated_speed: Option<f64>,
    #[schemars(range(min = sb::LIMIT.0, max = sb::LIMIT.1))]
    peak_torque: Option<f64>,
    #[schemars(range(min = ranges::ENCODER_COUNTS.lo, max = ranges::ENCODER_COUNTS.hi))]
    encoder_counts: Option<f64>,
    // linear SI form
    #[schemars(range(min = sb::INERTIA.0, max = sb::INERTIA.1))]
    mass: Option<f64>,
    #[schemars(range(min = ranges::RATED_TORQUE.lo, max = ranges::RATED_TORQUE.hi))]
    rated_force: Option<f64>,
    #[schemars(range(min = sb::LIMIT.0, max = sb::LIMIT.1))]
    force_limit: Option<f64>,
}

/// `[units]`: `system` = `per-unit` (default), `rotary` (`position` rad | rev, `speed`
/// rad/s | rpm) or `linear` (m, m/s).
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawUnits {
    system: Option<String>,
    position: Option<String>,
    speed: Option<String>,
}

/// `[friction]`: `model` = none | coulomb | karnopp (default) | stribeck | lugre and its
/// parameters.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawFriction {
    model: Option<String>,
    #[serde(rename = "static")]
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    static_: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    coulomb: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::VISCOUS_ANY))]
    viscous: Option<f64>,
    #[schemars(range(min = sb::STRIBECK_ANY.0, max = sb::STRIBECK_ANY.1))]
    stribeck_speed: Option<f64>,
    #[schemars(range(min = ranges::EXPONENT.lo, max = ranges::EXPONENT.hi))]
    exponent: Option<f64>,
    #[schemars(range(min = sb::SIGMA0_ANY.0, max = sb::SIGMA0_ANY.1))]
    sigma0: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::SIGMA1_ANY))]
    sigma1: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::VISCOUS_ANY))]
    sigma2: Option<f64>,
}

/// A signal (`[reference]`, `[load]`): `shape` = constant | step (default) | ramp | sine |
/// trapezoid | table and the keys of that shape.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawSignal {
    mode: Option<String>,
    shape: Option<String>,
    #[schemars(range(min = -sb::VALUE, max = sb::VALUE))]
    value: Option<f64>,
    #[schemars(range(min = -sb::VALUE, max = sb::VALUE))]
    amplitude: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::DURATION.1))]
    start: Option<f64>,
    #[schemars(range(min = -sb::RATE, max = sb::RATE))]
    slope: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::FREQUENCY))]
    frequency: Option<f64>,
    #[schemars(range(min = ranges::PHASE.lo, max = ranges::PHASE.hi))]
    phase: Option<f64>,
    #[schemars(range(min = -sb::VALUE, max = sb::VALUE))]
    offset: Option<f64>,
    #[schemars(range(min = -sb::VALUE, max = sb::VALUE))]
    distance: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::RATE))]
    max_speed: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::RATE_OF_RATE))]
    acceleration: Option<f64>,
    file: Option<String>,
}

/// `[cogging]`: `amplitude sin(2 pi periods a + phase)`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawCogging {
    #[schemars(range(min = -sb::TORQUE_ANY, max = sb::TORQUE_ANY))]
    amplitude: f64,
    #[schemars(range(min = 0.0, max = sb::PERIODS))]
    periods: f64,
    #[schemars(range(min = ranges::PHASE.lo, max = ranges::PHASE.hi))]
    phase: Option<f64>,
}

/// `[metrics]`: the steady-state window, the stuck-speed band, the headline metric.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawMetrics {
    #[schemars(range(min = 0.0, max = sb::DURATION.1))]
    window_start: Option<f64>,
    #[schemars(range(min = sb::STICK_ANY.0, max = sb::STICK_ANY.1))]
    stick_speed: Option<f64>,
    headline: Option<String>,
}

/// One `[[structure]]`: A (`standard`), B (`acceleration-feedback` with an estimator) or C
/// (`disturbance-observer`), at its default design or with explicit gains.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawStructure {
    #[schemars(length(min = 1, max = ranges::MAX_NAME_CHARS))]
    name: String,
    kind: String,
    estimator: Option<String>,
    #[schemars(range(min = ranges::TIME_CONSTANT.lo, max = ranges::TIME_CONSTANT.hi))]
    te: Option<f64>,
    #[schemars(range(min = ranges::KM.lo, max = ranges::KM.hi))]
    km: Option<f64>,
    #[schemars(range(min = ranges::TIME_CONSTANT.lo, max = ranges::TIME_CONSTANT.hi))]
    tf: Option<f64>,
    #[schemars(range(min = ranges::TIME_CONSTANT.lo, max = ranges::TIME_CONSTANT.hi))]
    teo: Option<f64>,
    #[schemars(range(min = ranges::DAMPING_RATIO.lo, max = ranges::DAMPING_RATIO.hi))]
    d2: Option<f64>,
    #[schemars(range(min = ranges::DAMPING_RATIO.lo, max = ranges::DAMPING_RATIO.hi))]
    d3: Option<f64>,
    #[schemars(range(min = ranges::DAMPING_RATIO.lo, max = ranges::DAMPING_RATIO.hi))]
    d4: Option<f64>,
    #[schemars(range(min = sb::TI.0, max = sb::TI.1))]
    ti: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::KW))]
    kw: Option<f64>,
    #[schemars(range(min = sb::KA.0, max = sb::KA.1))]
    ka: Option<f64>,
    #[schemars(range(min = ranges::MIN_DAMPING.lo, max = ranges::MIN_DAMPING.hi))]
    min_damping: Option<f64>,
    /// B with (9) or (10): the largest rms torque-reference noise of a default design, in the
    /// file's torque unit (default: structure A's on the same drive and encoder).
    #[schemars(range(min = sb::NOISE_BUDGET.0, max = sb::NOISE_BUDGET.1))]
    torque_noise_budget: Option<f64>,
    speed_controller: Option<String>,
    #[schemars(inner(range(min = ranges::FIR_COEFFICIENT.lo, max = ranges::FIR_COEFFICIENT.hi)))]
    speed_filter: Option<Vec<f64>>,
    #[schemars(range(min = sb::OUTPUT_GAIN_ANY.0, max = sb::OUTPUT_GAIN_ANY.1))]
    output_gain: Option<f64>,
    #[schemars(range(min = sb::OUTPUT_LIMIT.0, max = sb::OUTPUT_LIMIT.1))]
    output_limit: Option<f64>,
    injected: Option<RawSignal>,
    friction_feedforward: Option<compensation::RawFrictionFeedforward>,
    lugre_observer: Option<compensation::RawLugreObserver>,
    reference_feedforward: Option<compensation::RawReferenceFeedforward>,
    hunting: Option<compensation::RawHunting>,
    dither: Option<compensation::RawDither>,
}

impl RawStructure {
    /// `ti`, `kw` or `ka` given: the drive's own gains instead of a design.
    fn has_explicit_gains(&self) -> bool {
        self.ti.is_some() || self.kw.is_some() || self.ka.is_some()
    }
}

/// Levenshtein distance (for "did you mean").
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate closest to `word` (ties: first), if reasonably close. A word that begins a
/// candidate is taken as that name cut short (`limit_cycle_amp` -> `limit_cycle_amplitude`, not
/// the nearer `limit_cycle`): the shortest such candidate wins.
pub fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    if word.chars().count() >= 3
        && let Some(c) = candidates
            .iter()
            .filter(|c| c.len() > word.len() && c.starts_with(word))
            .min_by_key(|c| c.len())
    {
        return Some(c);
    }
    candidates
        .iter()
        .map(|c| (edit_distance(word, c), *c))
        .min_by_key(|(d, _)| *d)
        .filter(|(d, c)| *d <= (c.len().max(word.len()) / 2).max(2))
        .map(|(_, c)| c)
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}

/// Turns a TOML error into one line: the file, the position, and the message in the file's terms
/// (the key, what it takes, what was given; for an unknown key the nearest valid one).
fn describe_toml_error(path: &str, src: &str, e: &toml::de::Error, doc: Doc) -> String {
    let pos = e
        .span()
        .map(|s| {
            let (l, c) = line_col(src, s.start);
            format!(" at line {l}, column {c}")
        })
        .unwrap_or_default();
    format!("{path}{pos}: {}", diagnose::toml_message(src, e, doc))
}

/// Turns a JSON error into one line, as [`describe_toml_error`].
fn describe_json_error(path: &str, src: &str, e: &serde_json::Error) -> String {
    let pos = format!(" at line {}, column {}", e.line(), e.column());
    format!(
        "{path}{pos}: {}",
        diagnose::json_message(src, e, Doc::Scenario)
    )
}

fn choose<'a>(field: &str, value: &str, options: &[&'a str]) -> Result<&'a str, InputError> {
    if let Some(o) = options.iter().find(|o| **o == value) {
        return Ok(o);
    }
    let hint = nearest(value, options)
        .map(|s| format!("; did you mean \"{s}\"?"))
        .unwrap_or_default();
    Err(bad(format!(
        "{field} must be one of {}, got \"{value}\"{hint}",
        options.join(" | ")
    )))
}

fn not_for(field: &str, v: &Option<impl Sized>, what: &str) -> Result<(), InputError> {
    if v.is_some() {
        Err(bad(format!("{field} does not apply to {what}")))
    } else {
        Ok(())
    }
}

fn require(field: &str, v: Option<f64>, what: &str) -> Result<f64, InputError> {
    v.ok_or_else(|| bad(format!("{field} is required for {what}")))
}

/// Reads a file of at most `cap` bytes, `Ok(None)` if it holds more: a regular file larger than
/// `cap` is refused by its size, and never more than `cap + 1` bytes are read (a device such as
/// `/dev/zero` or a growing file is refused without exhausting memory).
pub(crate) fn read_bytes_capped(path: &Path, cap: u64) -> std::io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let f = std::fs::File::open(path)?;
    if f.metadata().is_ok_and(|m| m.is_file() && m.len() > cap) {
        return Ok(None);
    }
    let mut buf = Vec::new();
    f.take(cap + 1).read_to_end(&mut buf)?;
    Ok((buf.len() as u64 <= cap).then_some(buf))
}

/// Reads a text file of at most [`ranges::MAX_FILE_BYTES`] bytes (as [`read_bytes_capped`]).
fn read_capped(path: &Path) -> Result<String, String> {
    let buf = read_bytes_capped(path, ranges::MAX_FILE_BYTES)
        .map_err(|e| e.to_string())?
        .ok_or_else(|| {
            format!(
                "larger than {} MiB (the most a scenario or table file may hold)",
                ranges::MAX_FILE_BYTES >> 20
            )
        })?;
    String::from_utf8(buf).map_err(|e| format!("not UTF-8 text: {e}"))
}

/// Reads a `time,value` CSV (an optional header line, comments with `#`), at most
/// [`ranges::MAX_FILE_BYTES`] bytes and [`ranges::MAX_TABLE_ROWS`] rows.
fn read_table(field: &str, path: &Path) -> Result<Vec<(f64, f64)>, InputError> {
    let text = read_capped(path)
        .map_err(|e| bad(format!("{field}: cannot read {}: {e}", path.display())))?;
    let mut out = Vec::new();
    let mut first = true;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        // The first line that is not a comment may be a header.
        let header_allowed = std::mem::replace(&mut first, false);
        if out.len() == ranges::MAX_TABLE_ROWS {
            return Err(bad(format!(
                "{field}: {} has more than {} rows (the most a table may hold)",
                path.display(),
                ranges::MAX_TABLE_ROWS
            )));
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        let parse = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        match (
            cols.len(),
            cols.first().and_then(|s| parse(s)),
            cols.get(1).and_then(|s| parse(s)),
        ) {
            (2, Some(t), Some(v)) => out.push((t, v)),
            _ if header_allowed => {} // header
            _ => {
                return Err(bad(format!(
                    "{field}: {} line {}: expected two finite numbers `time,value`, got `{l}`",
                    path.display(),
                    i + 1
                )));
            }
        }
    }
    Ok(out)
}

/// `sources` collects each table file it reads.
fn signal(
    prefix: &str,
    r: &RawSignal,
    base: Option<&Path>,
    mode: LoopMode,
    tb: f64,
    sources: &mut Vec<PathBuf>,
) -> Result<Signal, InputError> {
    let shape = r.shape.as_deref().unwrap_or("step");
    let shape = choose(
        &format!("{prefix}.shape"),
        shape,
        &["constant", "step", "ramp", "sine", "trapezoid", "table"],
    )?;
    let k = |key: &str| format!("{prefix}.{key}");
    let what = format!("shape \"{shape}\"");
    let allowed: &[&str] = match shape {
        "constant" => &["value"],
        "step" => &["amplitude", "start"],
        "ramp" => &["slope", "start"],
        "sine" => &["amplitude", "frequency", "phase", "offset"],
        "trapezoid" => &["distance", "max_speed", "acceleration", "start"],
        _ => &["file"],
    };
    let present: [(&str, bool); 11] = [
        ("value", r.value.is_some()),
        ("amplitude", r.amplitude.is_some()),
        ("start", r.start.is_some()),
        ("slope", r.slope.is_some()),
        ("frequency", r.frequency.is_some()),
        ("phase", r.phase.is_some()),
        ("offset", r.offset.is_some()),
        ("distance", r.distance.is_some()),
        ("max_speed", r.max_speed.is_some()),
        ("acceleration", r.acceleration.is_some()),
        ("file", r.file.is_some()),
    ];
    for (key, p) in present {
        if p && !allowed.contains(&key) {
            return Err(bad(format!(
                "{} does not apply to {what} (it takes {})",
                k(key),
                allowed.join(", ")
            )));
        }
    }
    let start = r.start.unwrap_or(0.0);
    Ok(match shape {
        "constant" => Signal::Constant(require(&k("value"), r.value, &what)?),
        "step" => Signal::Step {
            amplitude: require(&k("amplitude"), r.amplitude, &what)?,
            start,
        },
        "ramp" => Signal::Ramp {
            slope: require(&k("slope"), r.slope, &what)?,
            start,
        },
        "sine" => Signal::Sine {
            amplitude: require(&k("amplitude"), r.amplitude, &what)?,
            frequency_hz: require(&k("frequency"), r.frequency, &what)?,
            phase: r.phase.unwrap_or(0.0),
            offset: r.offset.unwrap_or(0.0),
        },
        "trapezoid" => {
            let t = Signal::Trapezoid {
                distance: require(&k("distance"), r.distance, &what)?,
                max_speed: require(&k("max_speed"), r.max_speed, &what)?,
                acceleration: require(&k("acceleration"), r.acceleration, &what)?,
                start,
            };
            // In speed mode the reference is the profile's speed w = TB da/dt.
            match mode {
                LoopMode::Position => t,
                LoopMode::Speed => t.speed_profile(tb),
            }
        }
        _ => {
            let f = r.file.as_deref().unwrap_or_default();
            let p = match base {
                Some(b) => b.join(f),
                None => PathBuf::from(f),
            };
            let table = read_table(&k("file"), &p)?;
            sources.push(p);
            Signal::Table(table)
        }
    })
}

fn to_f64_check(field: &str, v: f64, cond: bool, constraint: &str) -> Result<f64, InputError> {
    if v.is_finite() && cond {
        Ok(v)
    } else {
        Err(bad(format!("{field} must be {constraint}, got {}", num(v))))
    }
}

fn structure_of(i: usize, s: &RawStructure) -> Result<Structure, InputError> {
    let p = format!("structure[{i}]");
    let kind = choose(
        &format!("{p}.kind"),
        &s.kind,
        &["standard", "acceleration-feedback", "disturbance-observer"],
    )?;
    match kind {
        "acceleration-feedback" => {
            let e = s.estimator.as_deref().ok_or_else(|| {
                bad(format!(
                    "{p}.estimator is required for kind \"acceleration-feedback\" \
                     (ideal | difference | filtered | double-derivative | observer)"
                ))
            })?;
            let e = choose(
                &format!("{p}.estimator"),
                e,
                &[
                    "ideal",
                    "difference",
                    "filtered",
                    "double-derivative",
                    "observer",
                ],
            )?;
            Ok(Structure::AccelerationFeedback(match e {
                "ideal" => EstimatorKind::Ideal,
                "difference" => EstimatorKind::Difference,
                "filtered" => EstimatorKind::FilteredDifference,
                "double-derivative" => EstimatorKind::DoubleDerivative,
                _ => EstimatorKind::Observer,
            }))
        }
        other => {
            not_for(
                &format!("{p}.estimator"),
                &s.estimator,
                &format!("kind \"{other}\""),
            )?;
            Ok(if other == "standard" {
                Structure::Standard
            } else {
                Structure::DisturbanceObserver
            })
        }
    }
}

/// The controller's output stage in per-unit: `g` (per-unit torque per controller unit) and the
/// limit in controller units (default: the drive's torque limit). A designed structure computes in
/// per-unit torque (`g = 1`, the arithmetic of the per-unit model whatever the file's units); a
/// structure with explicit gains in an SI file computes in the torque unit (N m or N) unless its
/// `output_gain` says otherwise.
fn output_stage(
    p: &str,
    s: &RawStructure,
    units: &Units,
    torque_limit: Option<f64>,
) -> Result<(Option<f64>, Option<f64>), InputError> {
    let explicit = s.has_explicit_gains();
    let g = match s.output_gain {
        Some(g) => {
            let unit = if units.is_per_unit() {
                "p.u. torque per controller unit".to_string()
            } else {
                format!("{} per controller unit", units.torque_unit())
            };
            units.torque_in(to_f64_check(
                &format!("{p}.output_gain"),
                g,
                g > 0.0,
                &format!("> 0 ({unit})"),
            )?)
        }
        None if explicit => units.torque_in(1.0),
        None => 1.0,
    };
    if let Some(l) = s.output_limit {
        to_f64_check(
            &format!("{p}.output_limit"),
            l,
            l > 0.0,
            "> 0 (controller units)",
        )?;
    }
    let limit = s.output_limit.or(torque_limit.map(|l| l / g));
    Ok(((g != 1.0).then_some(g), limit))
}

fn speed_filter(p: &str, c: &[f64]) -> Result<PositionFir<f64>, InputError> {
    PositionFir::try_new(PositionFirParams { coefficients: c }).map_err(|_| {
        let got: Vec<String> = c.iter().map(|v| num(*v)).collect();
        bad(format!(
            "{p}.speed_filter must be 1 to {MAX_FIR_TAPS} finite coefficients [c0, c1, ...] \
             (c0 on the newest position) summing to 1, got [{}]",
            got.join(", ")
        ))
    })
}

fn request(
    i: usize,
    s: &RawStructure,
    drive: Drive,
    mode: LoopMode,
    torque_limit: Option<f64>,
    units: &Units,
) -> Result<DesignRequest, InputError> {
    let p = format!("structure[{i}]");
    let st = structure_of(i, s)?;
    let mut req = DesignRequest::new(drive, mode, st);
    (req.output_gain, req.output_limit) = output_stage(&p, s, units, torque_limit)?;
    if let Some(c) = &s.speed_filter {
        req.speed_filter = Some(speed_filter(&p, c)?);
    }
    let form = match s.speed_controller.as_deref() {
        None => SpeedControllerForm::Ip,
        Some(f) => match choose(&format!("{p}.speed_controller"), f, &["i-p", "pi", "p"])? {
            "pi" => SpeedControllerForm::Pi,
            "p" => SpeedControllerForm::P,
            _ => SpeedControllerForm::Ip,
        },
    };
    req.min_damping = s.min_damping;
    let what = format!("structure \"{}\" ({})", s.name, st.name());
    // `tf` is the structure's own filter: TF1, TF2 or the DOB's TF.
    match st {
        Structure::DisturbanceObserver => req.tf = s.tf,
        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => req.tf1 = s.tf,
        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => req.tf2 = s.tf,
        _ => not_for(
            &format!("{p}.tf"),
            &s.tf,
            &format!("{what}: it has no filter"),
        )?,
    }
    if let Some(tf) = s.tf {
        to_f64_check(&format!("{p}.tf"), tf, tf > 0.0, "> 0")?;
    }
    if st == Structure::AccelerationFeedback(EstimatorKind::Observer) {
        if let Some(teo) = s.teo {
            to_f64_check(&format!("{p}.teo"), teo, teo > 0.0, "> 0")?;
        }
        req.teo = s.teo;
    } else {
        not_for(
            &format!("{p}.teo"),
            &s.teo,
            &format!("{what}: only the observer has Teo"),
        )?;
    }
    if s.d2.is_some() || s.d3.is_some() || s.d4.is_some() {
        let d = DampingOptimum::for_mode(mode);
        let mut opt = DampingOptimum {
            d2: s.d2.unwrap_or(d.d2),
            d3: s.d3.unwrap_or(d.d3),
            d4: s.d4.unwrap_or(d.d4),
        };
        for (k, v) in [
            ("d2", &mut opt.d2),
            ("d3", &mut opt.d3),
            ("d4", &mut opt.d4),
        ] {
            *v = to_f64_check(&format!("{p}.{k}"), *v, *v > 0.0, "> 0")?;
        }
        req.optimum = Some(opt);
    }
    let explicit = s.has_explicit_gains();
    if let Some(b) = s.torque_noise_budget {
        let key = format!("{p}.torque_noise_budget");
        if !st.has_noise_budget() {
            return Err(bad(format!(
                "{key} does not apply to {what}: only the filtered estimators of B (filtered, \
                 double-derivative) have a noise budget"
            )));
        }
        if explicit {
            return Err(bad(format!(
                "{key} does not apply to explicit gains (no design default)"
            )));
        }
        if s.tf.is_some() && (s.te.is_some() || s.km.is_some()) {
            return Err(bad(format!(
                "{key} does not apply with both tf and {} given: the budget chooses one of them",
                if s.te.is_some() { "te" } else { "km" }
            )));
        }
        let unit = if units.is_per_unit() {
            "p.u. torque"
        } else {
            units.torque_unit()
        };
        req.torque_noise_budget = Some(units.torque_in(to_f64_check(
            &key,
            b,
            b > 0.0,
            &format!("> 0 ({unit} rms)"),
        )?));
    }
    if !explicit && form != SpeedControllerForm::Ip {
        return Err(bad(format!(
            "{p}.speed_controller = \"{}\" needs explicit gains (kw{}{}): the damping-optimum \
             design (Table I) is for the i-p form",
            s.speed_controller.as_deref().unwrap_or_default(),
            if form == SpeedControllerForm::P {
                ""
            } else {
                ", ti"
            },
            if mode == LoopMode::Position {
                ", ka"
            } else {
                ""
            },
        )));
    }
    if explicit {
        // Gains in the file's units: in SI, Ka in 1/s, Kw in controller units per speed unit,
        // TI with the integral gain 1/TI in controller units per speed unit per s.
        let (ka_k, w_k) = if units.is_per_unit() {
            (1.0, 1.0)
        } else {
            (units.tb(), units.speed_base)
        };
        let ti = if form == SpeedControllerForm::P {
            not_for(
                &format!("{p}.ti"),
                &s.ti,
                "speed_controller = \"p\" (no integral)",
            )?;
            None
        } else {
            let ti = require(&format!("{p}.ti"), s.ti, "explicit gains (with kw, ka)")?;
            Some(to_f64_check(&format!("{p}.ti"), ti, ti > 0.0, "> 0")? / w_k)
        };
        let kw = require(&format!("{p}.kw"), s.kw, "explicit gains (with ti, ka)")?;
        let kw = to_f64_check(&format!("{p}.kw"), kw, kw >= 0.0, ">= 0")? * w_k;
        let km = s.km.unwrap_or(0.0);
        to_f64_check(&format!("{p}.km"), km, km >= 0.0, ">= 0")?;
        if km > 0.0 && !matches!(st, Structure::AccelerationFeedback(_)) {
            return Err(bad(format!(
                "{p}.km does not apply to {what}: no acceleration feedback"
            )));
        }
        let ka = match mode {
            LoopMode::Position => {
                let ka = require(&format!("{p}.ka"), s.ka, "explicit gains in position mode")?;
                Some(to_f64_check(&format!("{p}.ka"), ka, ka > 0.0, "> 0")? * ka_k)
            }
            LoopMode::Speed => {
                not_for(&format!("{p}.ka"), &s.ka, "speed mode (no position loop)")?;
                None
            }
        };
        not_for(
            &format!("{p}.te"),
            &s.te,
            "explicit gains (te is a design input)",
        )?;
        req.gains = Some(ExplicitGains {
            form,
            ti,
            kw,
            km,
            ka,
        });
    } else {
        if !matches!(st, Structure::AccelerationFeedback(_)) {
            not_for(
                &format!("{p}.te"),
                &s.te,
                &format!("{what}: Te is fixed by TS"),
            )?;
            not_for(
                &format!("{p}.km"),
                &s.km,
                &format!("{what}: no acceleration feedback"),
            )?;
        }
        if let (Some(_), Some(_)) = (s.te, s.km) {
            return Err(bad(format!(
                "{p}: give either te or km, not both (each fixes the other)"
            )));
        }
        if let Some(te) = s.te {
            to_f64_check(&format!("{p}.te"), te, te > 0.0, "> 0")?;
        }
        if let Some(km) = s.km {
            to_f64_check(&format!("{p}.km"), km, km >= 0.0, ">= 0")?;
        }
        req.te = s.te;
        req.km = s.km;
    }
    Ok(req)
}

/// Parses and validates a scenario file's text. `base` is the directory for `table` files.
pub fn parse(path_label: &str, src: &str, base: Option<&Path>) -> Result<Scenario, InputError> {
    parse_as(Format::Toml, path_label, src, base)
}

/// The two forms of a scenario file: the same keys in TOML or in JSON.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TOML (`.toml`, the usual form).
    Toml,
    /// JSON (`.json`): the same tables as objects, `structure` an array of objects.
    Json,
}

impl Format {
    /// JSON for a `.json` file, TOML otherwise.
    pub fn of_path(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => Format::Json,
            _ => Format::Toml,
        }
    }
}

/// Parses and validates a scenario given as TOML or JSON text (as [`parse`]).
pub fn parse_as(
    format: Format,
    path_label: &str,
    src: &str,
    base: Option<&Path>,
) -> Result<Scenario, InputError> {
    parse_collecting(format, path_label, src, base, &mut Vec::new())
}

fn parse_collecting(
    format: Format,
    path_label: &str,
    src: &str,
    base: Option<&Path>,
    sources: &mut Vec<PathBuf>,
) -> Result<Scenario, InputError> {
    let raw: RawScenario = match format {
        Format::Toml => toml::from_str(src)
            .map_err(|e| bad(describe_toml_error(path_label, src, &e, Doc::Scenario)))?,
        Format::Json => {
            serde_json::from_str(src).map_err(|e| bad(describe_json_error(path_label, src, &e)))?
        }
    };
    from_raw(raw, path_label, base, sources)
}

/// A scenario file's text as its value tree (TOML tables read into JSON values), for a front end
/// that edits keys before validation (a sweep). The text must parse as the format.
pub(crate) fn tree(
    format: Format,
    path_label: &str,
    src: &str,
) -> Result<serde_json::Value, InputError> {
    let v = match format {
        Format::Toml => toml::from_str::<toml::Table>(src)
            .map_err(|e| bad(describe_toml_error(path_label, src, &e, Doc::Scenario)))
            .and_then(|t| serde_json::to_value(t).map_err(|e| bad(format!("{path_label}: {e}"))))?,
        Format::Json => {
            serde_json::from_str(src).map_err(|e| bad(describe_json_error(path_label, src, &e)))?
        }
    };
    Ok(v)
}

/// Validates a value tree ([`tree`], possibly edited) through the same conversion as
/// [`parse_as`]: the same keys, constraints, plausibility ranges and messages.
pub(crate) fn parse_tree(
    path_label: &str,
    tree: &serde_json::Value,
    base: Option<&Path>,
) -> Result<Scenario, InputError> {
    let raw = RawScenario::deserialize(tree).map_err(|e| bad(format!("{path_label}: {e}")))?;
    from_raw(raw, path_label, base, &mut Vec::new())
}

/// Whether a value tree has a scenario's shape (its keys and their types), before any value is
/// checked: the message of the first mismatch.
pub(crate) fn check_shape(tree: &serde_json::Value) -> Result<(), String> {
    RawScenario::deserialize(tree)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// A scenario file's text, read as [`load`] reads it (at most 16 MiB).
pub fn read_text(path: &Path) -> Result<String, InputError> {
    read_capped(path).map_err(|e| bad(format!("cannot read {}: {e}", path.display())))
}

/// The raw form of a scenario to the validated one: its drive model merged in, then converted and
/// checked ([`convert`]); the one path of every scenario, whatever its source.
fn from_raw(
    mut raw: RawScenario,
    path_label: &str,
    base: Option<&Path>,
    sources: &mut Vec<PathBuf>,
) -> Result<Scenario, InputError> {
    let model_note = match raw.model.take() {
        Some(m) => {
            let p = match base {
                Some(b) => b.join(&m),
                None => PathBuf::from(&m),
            };
            let label = p.display().to_string();
            let model = read_model(&p)?;
            sources.push(p);
            raw.merge_model(model, &label)
                .map_err(|e| bad(format!("{path_label}: {}", e.0)))?;
            format!(" (with the drive model {label})")
        }
        None => String::new(),
    };
    convert(&raw, base, sources).map_err(|e| bad(format!("{path_label}: {}{model_note}", e.0)))
}

fn read_model(path: &Path) -> Result<RawModel, InputError> {
    let label = path.display().to_string();
    let src = read_capped(path).map_err(|e| bad(format!("cannot read model file {label}: {e}")))?;
    toml::from_str(&src).map_err(|e| bad(describe_toml_error(&label, &src, &e, Doc::Scenario)))
}

/// Reads and validates a drive model file (as [`parse_model`]).
pub fn load_model(path: &Path) -> Result<crate::model::DriveModel, InputError> {
    let label = path.display().to_string();
    let src = read_capped(path).map_err(|e| bad(format!("cannot read model file {label}: {e}")))?;
    parse_model(&label, &src)
}

/// A drive model file's text on its own: the scenario it describes with a constant zero
/// reference, validated as every scenario is (keys, constraints, plausibility ranges), so a model
/// that loads here also loads as the drive of a scenario.
pub fn parse_model(label: &str, src: &str) -> Result<crate::model::DriveModel, InputError> {
    let m: RawModel =
        toml::from_str(src).map_err(|e| bad(describe_toml_error(label, src, &e, Doc::Scenario)))?;
    let raw = RawScenario {
        name: m.name.clone().unwrap_or_else(|| "model".into()),
        duration: 1.0,
        description: m.description.clone(),
        reference: RawSignal {
            shape: Some("constant".into()),
            value: Some(0.0),
            ..RawSignal::default()
        },
        units: m.units,
        drive: m.drive,
        friction: m.friction,
        load: m.load,
        ..RawScenario::default()
    };
    if let Some(l) = &raw.load
        && l.shape.as_deref() != Some("constant")
    {
        return Err(bad(format!(
            "{label}: load.shape must be \"constant\" in a drive model (a constant offset \
                 such as gravity), got \"{}\"",
            l.shape.as_deref().unwrap_or("step")
        )));
    }
    let sc = convert(&raw, None, &mut Vec::new()).map_err(|e| bad(format!("{label}: {}", e.0)))?;
    Ok(crate::model::DriveModel::from_scenario(&sc))
}

/// The JSON Schema (draft 2020-12) of the scenario format, generated from the raw types: what an
/// editor (a TOML language server such as taplo, or a JSON editor) checks a file against.
pub fn schema() -> serde_json::Value {
    let mut v = serde_json::to_value(schemars::schema_for!(RawScenario)).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.insert("title".into(), "stiction scenario".into());
    }
    v
}

/// Reads and validates a scenario file.
pub fn load(path: &Path) -> Result<Scenario, InputError> {
    load_with_sources(path).map(|(sc, _)| sc)
}

/// As [`load`], also returning every file it read: `path` first, then each `table` file (the
/// reference's, then the load's) as it was opened, i.e. joined to `path`'s directory. A front end
/// uses the list to keep its outputs from overwriting its inputs.
pub fn load_with_sources(path: &Path) -> Result<(Scenario, Vec<PathBuf>), InputError> {
    let src = read_capped(path).map_err(|e| bad(format!("cannot read {}: {e}", path.display())))?;
    let mut sources = vec![path.to_path_buf()];
    let sc = parse_collecting(
        Format::of_path(path),
        &path.display().to_string(),
        &src,
        path.parent(),
        &mut sources,
    )?;
    Ok((sc, sources))
}

fn convert(
    raw: &RawScenario,
    base: Option<&Path>,
    sources: &mut Vec<PathBuf>,
) -> Result<Scenario, InputError> {
    let d = &raw.drive;
    let mode = match raw.reference.mode.as_deref() {
        None => LoopMode::Position,
        Some(m) => match choose("reference.mode", m, &["position", "speed"])? {
            "speed" => LoopMode::Speed,
            _ => LoopMode::Position,
        },
    };
    let units = units_of(raw.units.as_ref(), d)?;
    let (tm, tb, torque_limit, quantum) = if units.is_per_unit() {
        per_unit_drive(d)?
    } else {
        si_drive(d, &units)?
    };
    let tm_error = d.tm_error.unwrap_or(0.0);
    to_f64_check("drive.tm_error", tm_error, tm_error > -1.0, "> -1")?;
    let tei = d.tei.unwrap_or(0.5e-3);
    let sample_time = d.sample_time.unwrap_or(1e-3);
    let noise = match d.noise {
        Some(s) if s != 0.0 => Some(Noise {
            std_dev: s,
            seed: d.seed.unwrap_or(1),
        }),
        _ => {
            not_for("drive.seed", &d.seed, "a drive without noise")?;
            None
        }
    };
    let engine = EngineConfig {
        sample_time,
        computation_delay: d.computation_delay.unwrap_or(false),
        encoder_quantum: quantum,
        noise,
        ..EngineConfig::default()
    };
    let friction = friction(raw.friction.as_ref(), tm, &units)?;
    not_for(
        "load.mode",
        &raw.load.as_ref().and_then(|l| l.mode.as_ref()),
        "[load]",
    )?;
    let mut reference = signal("reference", &raw.reference, base, mode, tb, sources)?;
    let mut load = match &raw.load {
        Some(l) => signal("load", l, base, LoopMode::Position, tb, sources)?,
        None => Signal::Constant(0.0),
    };
    // The table rows as written, for the range checks (an SI file's rows are scaled below).
    let rows = |s: &Signal| match s {
        Signal::Table(r) if !units.is_per_unit() => Some(r.clone()),
        _ => None,
    };
    let (reference_table, load_table) = (rows(&reference), rows(&load));
    if !units.is_per_unit() {
        // Positions are per-unit already (the base is one position unit); speeds and torques
        // are divided by their bases. A speed-mode trapezoid is given as a position profile.
        if mode == LoopMode::Speed && !matches!(reference, Signal::TrapezoidSpeed { .. }) {
            reference = reference.scaled(1.0 / units.speed_base);
        }
        load = load.scaled(1.0 / units.torque_base);
    }
    let cogging = raw.cogging.as_ref().map(|c| Cogging {
        amplitude: units.torque_in(c.amplitude),
        periods_per_unit: c.periods,
        phase: c.phase.unwrap_or(0.0),
    });
    let plant = Plant {
        tm,
        tb,
        tei,
        torque_limit,
        cogging,
        load,
    };
    let design_tm = tm * (1.0 + tm_error);
    let ddrive = Drive {
        tm: design_tm,
        tb,
        tei,
        sample_time,
    };
    if raw.structures.as_ref().is_some_and(Vec::is_empty) {
        return Err(bad(
            "structure is an empty list: it would compare no structure; list at least one \
             [[structure]], or leave the key out to compare every structure of MODEL.md (A, B \
             with each of the five estimators, C)",
        ));
    }
    let structures = if raw.structures.is_none() {
        Structure::ALL
            .iter()
            .map(|&s| {
                let mut r = DesignRequest::new(ddrive, mode, s);
                r.output_limit = torque_limit;
                StructureSpec {
                    name: s.name(),
                    request: r,
                    injected: None,
                    compensation: Compensation::default(),
                }
            })
            .collect()
    } else {
        raw.listed()
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let request = request(i + 1, s, ddrive, mode, torque_limit, &units)?;
                let context = compensation::Context {
                    prefix: format!("structure[{}]", i + 1),
                    mode,
                    friction: &friction,
                    units: &units,
                    quantum,
                    drive: ddrive,
                    torque_limit,
                };
                let compensation = compensation::compensation(
                    &context,
                    &compensation::RawCompensation {
                        friction_feedforward: s.friction_feedforward.as_ref(),
                        lugre_observer: s.lugre_observer.as_ref(),
                        reference_feedforward: s.reference_feedforward.as_ref(),
                        hunting: s.hunting.as_ref(),
                        dither: s.dither.as_ref(),
                    },
                )?;
                let form = request.gains.map_or(SpeedControllerForm::Ip, |g| g.form);
                if matches!(compensation.hunting, Some(HuntingSpec::Freeze { .. }))
                    && !form.has_integral()
                {
                    return Err(bad(format!(
                        "structure[{}].hunting.measure = \"{}\" needs a speed controller with \
                         an integral (speed_controller = \"i-p\" or \"pi\")",
                        i + 1,
                        s.hunting.as_ref().map_or("", |h| h.measure.as_str())
                    )));
                }
                Ok(StructureSpec {
                    name: s.name.clone(),
                    request,
                    compensation,
                    injected: match &s.injected {
                        Some(sig) => {
                            not_for(
                                &format!("structure[{}].injected.mode", i + 1),
                                &sig.mode,
                                "an injected signal",
                            )?;
                            Some(signal(
                                &format!("structure[{}].injected", i + 1),
                                sig,
                                base,
                                LoopMode::Position,
                                tb,
                                sources,
                            )?)
                        }
                        None => None,
                    },
                })
            })
            .collect::<Result<Vec<_>, InputError>>()?
    };
    // Every design sees the measurement the engine simulates (the torque-noise budget weighs it).
    let mut structures = structures;
    for spec in &mut structures {
        spec.request.encoder_quantum = engine.encoder_quantum;
        spec.request.position_noise = engine.noise.map(|n| n.std_dev);
    }
    let m = raw.metrics.as_ref();
    let headline = match m.and_then(|m| m.headline.as_deref()) {
        Some(h) => choose("metrics.headline", h, &FIELD_NAMES)?.to_string(),
        None => "iae".to_string(),
    };
    let sc = Scenario {
        name: raw.name.clone(),
        duration: raw.duration,
        mode,
        plant,
        friction,
        engine,
        design_tm,
        reference,
        structures,
        description: raw.description.clone().unwrap_or_default(),
        window_start: m.and_then(|m| m.window_start).unwrap_or(0.5 * raw.duration),
        stick_speed: m
            .and_then(|m| m.stick_speed)
            .unwrap_or(DEFAULT_STICK_SPEED * units.speed_out()),
        headline,
        units,
    };
    sc.validate().map_err(|e| bad(e.to_string()))?;
    plausible::check(
        raw,
        &sc,
        &plausible::FileTables {
            reference: reference_table.as_deref(),
            load: load_table.as_deref(),
        },
    )?;
    Ok(sc)
}

/// The linear SI form's drive keys.
fn linear_keys(d: &RawDrive) -> [(&'static str, Option<f64>); 3] {
    [
        ("drive.mass", d.mass),
        ("drive.rated_force", d.rated_force),
        ("drive.force_limit", d.force_limit),
    ]
}

/// Refuses every present key of `keys`: they do not apply to `what`.
fn none_of(keys: &[(&str, Option<f64>)], what: &str) -> Result<(), InputError> {
    for (key, v) in keys {
        not_for(key, v, what)?;
    }
    Ok(())
}

/// The drive of a per-unit scenario: `tm`, `tb`, or the physical-units form (TM = J wn / Mn,
/// TB = 60 / n: one revolution is the position base, encoder quantum 1 / counts, torque limit
/// peak / rated). Returns `(TM, TB, torque limit, encoder quantum)`.
fn per_unit_drive(d: &RawDrive) -> Result<(f64, f64, Option<f64>, Option<f64>), InputError> {
    none_of(
        &linear_keys(d),
        "a per-unit scenario (the linear SI form needs [units] system = \"linear\")",
    )?;
    let physical = d.inertia.is_some() || d.rated_torque.is_some() || d.rated_speed.is_some();
    let (tm, tb) = if physical {
        not_for(
            "drive.tm",
            &d.tm,
            "the physical-units form (inertia, rated_torque, rated_speed)",
        )?;
        not_for(
            "drive.tb",
            &d.tb,
            "the physical-units form (TB = 60 s / rated_speed)",
        )?;
        let what = "the physical-units form";
        let j = require("drive.inertia", d.inertia, what)?;
        let mn = require("drive.rated_torque", d.rated_torque, what)?;
        let n = require("drive.rated_speed", d.rated_speed, what)?;
        to_f64_check("drive.inertia", j, j > 0.0, "> 0 (kg m^2)")?;
        to_f64_check("drive.rated_torque", mn, mn > 0.0, "> 0 (N m)")?;
        to_f64_check("drive.rated_speed", n, n > 0.0, "> 0 (rpm)")?;
        let wn = n * std::f64::consts::TAU / 60.0;
        (j * wn / mn, 60.0 / n)
    } else {
        not_for(
            "drive.peak_torque",
            &d.peak_torque,
            "the per-unit form (use torque_limit)",
        )?;
        not_for(
            "drive.encoder_counts",
            &d.encoder_counts,
            "the per-unit form (use encoder_resolution)",
        )?;
        (d.tm.unwrap_or(0.1), d.tb.unwrap_or(1.0))
    };
    if let Some(p) = d.peak_torque {
        // Checked here, in the file's own unit: the derived drive.torque_limit is not a key the user wrote.
        to_f64_check("drive.peak_torque", p, p > 0.0, "> 0 (N m)")?;
    }
    let torque_limit = match (d.torque_limit, d.peak_torque) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "give drive.torque_limit or drive.peak_torque, not both",
            ));
        }
        (Some(l), None) => Some(l),
        (None, Some(p)) => Some(p / d.rated_torque.unwrap_or(1.0)),
        (None, None) => None,
    };
    let quantum = match (d.encoder_resolution, d.encoder_counts) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "give drive.encoder_resolution or drive.encoder_counts, not both",
            ));
        }
        (Some(0.0), None) => None,
        (Some(q), None) => Some(q),
        (None, Some(c)) => Some(1.0 / to_f64_check("drive.encoder_counts", c, c >= 1.0, ">= 1")?),
        (None, None) => None,
    };
    Ok((tm, tb, torque_limit, quantum))
}

/// An SI unit system (rotary or linear) with its position and speed units, the keys named under
/// `table` (`units` of a scenario, `axis` of an experiment).
pub(crate) fn si_system(
    table: &str,
    linear: bool,
    position: Option<&str>,
    speed: Option<&str>,
) -> Result<UnitSystem, InputError> {
    let (pk, sk) = (format!("{table}.position"), format!("{table}.speed"));
    if linear {
        choose(&pk, position.unwrap_or("m"), &["m"])?;
        choose(&sk, speed.unwrap_or("m/s"), &["m/s"])?;
        return Ok(UnitSystem::Linear);
    }
    Ok(UnitSystem::Rotary {
        position: match choose(&pk, position.unwrap_or("rad"), &["rad", "rev"])? {
            "rev" => RotaryPosition::Rev,
            _ => RotaryPosition::Rad,
        },
        speed: match choose(&sk, speed.unwrap_or("rad/s"), &["rad/s", "rpm"])? {
            "rpm" => RotarySpeed::Rpm,
            _ => RotarySpeed::RadPerSecond,
        },
    })
}

/// `[units]`: the unit system and its bases (`rated_speed`, `rated_torque` / `rated_force`).
fn units_of(u: Option<&RawUnits>, d: &RawDrive) -> Result<Units, InputError> {
    let Some(u) = u else {
        return Ok(Units::PER_UNIT);
    };
    let system = choose(
        "units.system",
        u.system.as_deref().unwrap_or("per-unit"),
        &["per-unit", "rotary", "linear"],
    )?;
    let what = format!("units.system = \"{system}\"");
    let system = match system {
        "per-unit" => {
            not_for("units.position", &u.position, &what)?;
            not_for("units.speed", &u.speed, &what)?;
            return Ok(Units::PER_UNIT);
        }
        other => si_system(
            "units",
            other == "linear",
            u.position.as_deref(),
            u.speed.as_deref(),
        )?,
    };
    let probe = Units {
        system,
        speed_base: 1.0,
        torque_base: 1.0,
    };
    let (torque_key, torque) = match system {
        UnitSystem::Linear => ("drive.rated_force", d.rated_force),
        _ => ("drive.rated_torque", d.rated_torque),
    };
    let torque_base = require(torque_key, torque, &what)?;
    to_f64_check(
        torque_key,
        torque_base,
        torque_base > 0.0,
        &format!("> 0 ({})", probe.torque_unit()),
    )?;
    let speed_base = require("drive.rated_speed", d.rated_speed, &what)?;
    to_f64_check(
        "drive.rated_speed",
        speed_base,
        speed_base > 0.0,
        &format!("> 0 ({})", probe.speed_unit()),
    )?;
    Ok(Units {
        system,
        speed_base,
        torque_base,
    })
}

/// The drive of an SI scenario: inertia (mass), the bases, the limit, the encoder, all in the
/// file's units. Returns `(TM, TB, torque limit, encoder quantum)` in per-unit.
fn si_drive(d: &RawDrive, u: &Units) -> Result<(f64, f64, Option<f64>, Option<f64>), InputError> {
    let linear = u.system == UnitSystem::Linear;
    let what = if linear {
        "units.system = \"linear\""
    } else {
        "units.system = \"rotary\""
    };
    for (key, v) in [("tm", d.tm), ("tb", d.tb), ("peak_torque", d.peak_torque)] {
        let hint = match key {
            "tm" => " (give the inertia or mass)",
            "tb" => " (TB follows from the position unit and rated_speed)",
            _ => " (use the limit in N m or N)",
        };
        not_for(&format!("drive.{key}"), &v, &format!("{what}{hint}"))?;
    }
    let (inertia_key, inertia, limit_key, limit) = if linear {
        none_of(
            &[
                ("drive.inertia", d.inertia),
                ("drive.rated_torque", d.rated_torque),
                ("drive.torque_limit", d.torque_limit),
                ("drive.encoder_counts", d.encoder_counts),
            ],
            &format!("{what} (linear keys: mass, rated_force, force_limit, encoder_resolution)"),
        )?;
        ("drive.mass", d.mass, "drive.force_limit", d.force_limit)
    } else {
        none_of(
            &linear_keys(d),
            &format!("{what} (rotary keys: inertia, rated_torque, torque_limit)"),
        )?;
        (
            "drive.inertia",
            d.inertia,
            "drive.torque_limit",
            d.torque_limit,
        )
    };
    let j = require(inertia_key, inertia, what)?;
    to_f64_check(
        inertia_key,
        j,
        j > 0.0,
        if linear { "> 0 (kg)" } else { "> 0 (kg m^2)" },
    )?;
    let limit = match limit {
        Some(l) => Some(u.torque_in(to_f64_check(
            limit_key,
            l,
            l > 0.0,
            &format!("> 0 ({})", u.torque_unit()),
        )?)),
        None => None,
    };
    let quantum = match (d.encoder_resolution, d.encoder_counts) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "give drive.encoder_resolution or drive.encoder_counts, not both",
            ));
        }
        (Some(0.0), None) => None,
        (Some(q), None) => Some(u.position_in(to_f64_check(
            "drive.encoder_resolution",
            q,
            q > 0.0,
            &format!("> 0 ({}), or 0 for an ideal encoder", u.position_unit()),
        )?)),
        // Counts per revolution: the quantum is one revolution (in position units) over the counts.
        (None, Some(c)) => Some(u.position_in(
            TAU / u.position_unit_si()
                / to_f64_check(
                    "drive.encoder_counts",
                    c,
                    c >= 1.0,
                    ">= 1 (counts per revolution)",
                )?,
        )),
        (None, None) => None,
    };
    Ok((u.tm(j), u.tb(), limit, quantum))
}

/// The friction model; in an SI scenario every parameter is divided by its base (torques by the
/// torque base, speeds by the speed base, torque-per-speed coefficients times speed / torque base).
/// Defaults are per-unit (fractions of the rated torque and speed).
fn friction(f: Option<&RawFriction>, tm: f64, u: &Units) -> Result<FrictionModel, InputError> {
    let Some(f) = f else {
        return Ok(FrictionModel::Karnopp(Karnopp::default()));
    };
    let model = choose(
        "friction.model",
        f.model.as_deref().unwrap_or("karnopp"),
        &["none", "coulomb", "karnopp", "stribeck", "lugre"],
    )?;
    let what = format!("friction model \"{model}\"");
    let keys: [(&str, bool); 8] = [
        ("static", f.static_.is_some()),
        ("coulomb", f.coulomb.is_some()),
        ("viscous", f.viscous.is_some()),
        ("stribeck_speed", f.stribeck_speed.is_some()),
        ("exponent", f.exponent.is_some()),
        ("sigma0", f.sigma0.is_some()),
        ("sigma1", f.sigma1.is_some()),
        ("sigma2", f.sigma2.is_some()),
    ];
    let allowed: &[&str] = match model {
        "none" => &[],
        "coulomb" => &["coulomb", "viscous"],
        "karnopp" => &["static", "coulomb", "viscous"],
        "stribeck" => &["static", "coulomb", "viscous", "stribeck_speed", "exponent"],
        _ => &[
            "static",
            "coulomb",
            "stribeck_speed",
            "exponent",
            "sigma0",
            "sigma1",
            "sigma2",
        ],
    };
    for (k, p) in keys {
        if p && !allowed.contains(&k) {
            let hint = if model == "lugre" && k == "viscous" {
                " (LuGre's viscous coefficient is sigma2)".to_string()
            } else {
                format!(
                    " (it takes {})",
                    if allowed.is_empty() {
                        "no keys".into()
                    } else {
                        allowed.join(", ")
                    }
                )
            };
            return Err(bad(format!("friction.{k} does not apply to {what}{hint}")));
        }
    }
    let torque = |v: Option<f64>, default: f64| v.map_or(default, |v| u.torque_in(v));
    let per_speed = |v: Option<f64>, default: f64| v.map_or(default, |v| u.torque_per_speed_in(v));
    let ms = torque(f.static_, 0.1);
    let mc = torque(f.coulomb, 0.07);
    let kv = per_speed(f.viscous, 0.01);
    // One of the pair given and the other's default on the wrong side of it: say so, rather
    // than report a `static` the file does not contain.
    if allowed.contains(&"static") {
        let unit = if u.is_per_unit() {
            "p.u."
        } else {
            u.torque_unit()
        };
        let file = |v: f64| num(v * u.torque_out());
        match (f.static_, f.coulomb) {
            (None, Some(c)) if mc > ms => {
                return Err(bad(format!(
                    "friction.coulomb = {} is above the breakaway torque friction.static, which \
                     is not given: its default {} {unit} is below it (static must be >= \
                     coulomb); give friction.static >= {}",
                    num(c),
                    file(ms),
                    num(c)
                )));
            }
            (Some(s), None) if ms < mc => {
                return Err(bad(format!(
                    "friction.static = {} is below the Coulomb torque friction.coulomb, which is \
                     not given: its default {} {unit} is above it (static must be >= coulomb); \
                     give friction.coulomb <= {}",
                    num(s),
                    file(mc),
                    num(s)
                )));
            }
            _ => {}
        }
    }
    let curve = Stribeck {
        breakaway: ms,
        coulomb: mc,
        viscous: kv,
        stribeck_speed: f.stribeck_speed.map_or(0.001, |v| u.speed_in(v)),
        exponent: f.exponent.unwrap_or(2.0),
    };
    Ok(match model {
        "none" => FrictionModel::None,
        "coulomb" => FrictionModel::CoulombViscous(CoulombViscous {
            coulomb: mc,
            viscous: kv,
        }),
        "karnopp" => FrictionModel::Karnopp(Karnopp {
            breakaway: ms,
            coulomb: mc,
            viscous: kv,
        }),
        "stribeck" => FrictionModel::Stribeck(curve),
        _ => {
            let sigma0 = per_speed(f.sigma0, 1e5);
            // Default sigma1 = 2 sqrt(sigma0 TM) critically damps the pre-sliding oscillation.
            let sigma1 = per_speed(f.sigma1, 2.0 * (sigma0.max(0.0) * tm).sqrt());
            FrictionModel::LuGre(LuGre {
                sigma0,
                sigma1,
                curve: Stribeck {
                    viscous: 0.0,
                    ..curve
                },
                sigma2: per_speed(f.sigma2, 0.01),
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_and_nearest() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(nearest("tmm", &["tm", "tb", "tei"]), Some("tm"));
        assert_eq!(
            nearest("sample_tme", &["tm", "sample_time"]),
            Some("sample_time")
        );
        assert_eq!(nearest("zzzzzzzz", &["tm", "tb"]), None);
    }

    #[test]
    fn line_and_column() {
        let s = "a\nbc\ndef";
        assert_eq!(line_col(s, 0), (1, 1));
        assert_eq!(line_col(s, 3), (2, 2));
        assert_eq!(line_col(s, 5), (3, 1));
    }

    #[test]
    fn physical_units_convert_to_per_unit() {
        // J = 0.001 kg m^2, Mn = 1 N m, 3000 rpm: wn = 314.159 rad/s, TM = J wn / Mn = 0.314 s,
        // TB = 60/3000 = 0.02 s; 4096 counts: quantum 1/4096; peak 3 N m: limit 3.
        let src = r#"
name = "phys"
duration = 0.1
[drive]
inertia = 0.001
rated_torque = 1.0
rated_speed = 3000.0
peak_torque = 3.0
encoder_counts = 4096
[reference]
amplitude = 0.01
"#;
        let s = parse("x", src, None).unwrap();
        assert!((s.plant.tm - 0.001 * 3000.0 * std::f64::consts::TAU / 60.0).abs() < 1e-15);
        assert!((s.plant.tb - 0.02).abs() < 1e-15);
        assert_eq!(s.engine.encoder_quantum, Some(1.0 / 4096.0));
        assert_eq!(s.plant.torque_limit, Some(3.0));
    }

    const BASE: &str = "name = \"x\"\nduration = 0.1\n[reference]\namplitude = 0.001\n";

    fn err(extra: &str) -> String {
        parse("f", &format!("{BASE}{extra}"), None).unwrap_err().0
    }

    #[test]
    fn keys_that_do_not_apply_are_named() {
        let st = |body: &str| format!("[[structure]]\nname = \"s\"\n{body}\n");
        let cases = [
            (
                st("kind = \"standard\"\nkm = 0.5"),
                "structure[1].km does not apply",
            ),
            (
                st("kind = \"standard\"\nte = 0.01"),
                "structure[1].te does not apply",
            ),
            (
                st("kind = \"acceleration-feedback\"\nestimator = \"difference\"\ntf = 0.002"),
                "structure[1].tf does not apply",
            ),
            (
                st("kind = \"acceleration-feedback\"\nestimator = \"ideal\"\nte = 0.01\nkm = 0.5"),
                "give either te or km",
            ),
            (
                st("kind = \"acceleration-feedback\""),
                "structure[1].estimator is required",
            ),
            (
                st("kind = \"standard\"\nestimator = \"ideal\""),
                "structure[1].estimator does not apply",
            ),
            (
                st("kind = \"standard\"\nti = 0.001"),
                "structure[1].kw is required",
            ),
            (
                "[drive]\nseed = 3\n".to_string(),
                "drive.seed does not apply",
            ),
            (
                "[drive]\ninertia = 1.0\ntm = 0.1\n".to_string(),
                "drive.tm does not apply to the physical-units form",
            ),
            (
                "[drive]\ninertia = 1.0\nrated_torque = 1.0\n".to_string(),
                "drive.rated_speed is required",
            ),
            (
                "[friction]\nmodel = \"lugre\"\nviscous = 0.01\n".to_string(),
                "sigma2",
            ),
            (
                "[friction]\nmodel = \"lugre\"\ncoulomb = 0.0\n".to_string(),
                "friction.coulomb must be > 0, got 0",
            ),
            (
                "[friction]\nmodel = \"coulomb\"\nstatic = 0.1\n".to_string(),
                "friction.static does not apply",
            ),
            (
                "[drive]\ntm_error = -1.5\n".to_string(),
                "drive.tm_error must be > -1",
            ),
            (
                "[metrics]\nheadline = \"iea\"\n".to_string(),
                "did you mean \"iae\"",
            ),
            (
                "[metrics]\nwindow_start = 0.5\n".to_string(),
                "metrics.window_start must be >= 0 and < duration",
            ),
        ];
        for (extra, want) in cases {
            let e = err(&extra);
            assert!(e.contains(want), "{extra:?}: {e}");
        }
    }

    #[test]
    fn defaults_are_the_projects() {
        let s = parse("f", BASE, None).unwrap();
        assert_eq!((s.plant.tm, s.plant.tb, s.plant.tei), (0.1, 1.0, 0.5e-3));
        assert_eq!(s.engine.sample_time, 1e-3);
        assert_eq!(s.friction, FrictionModel::Karnopp(Karnopp::default()));
        assert_eq!(s.structures.len(), 7);
        assert_eq!(s.mode, LoopMode::Position);
        assert_eq!(s.window_start, 0.05);
        // 20 % model error: the design sees 1.2 TM, the plant keeps TM.
        let s = parse(
            "f",
            &BASE.replace("[reference]", "[drive]\ntm_error = 0.2\n[reference]"),
            None,
        )
        .unwrap();
        assert!((s.design_tm - 0.12).abs() < 1e-15);
        assert_eq!(s.plant.tm, 0.1);
        assert!(
            s.structures
                .iter()
                .all(|x| (x.request.drive.tm - 0.12).abs() < 1e-15)
        );
    }
}
