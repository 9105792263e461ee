//! Experiment files: the raw TOML form and its conversion into a validated [`Experiment`].

use std::path::Path;

use schemars::JsonSchema;
use serde::Deserialize;
use stiction_design::{DesignRequest, Drive, LoopMode, SpeedControllerForm};

use super::{
    Doc, InputError, RawStructure, bad, choose, describe_toml_error, not_for, read_capped, request,
    si_system, speed_filter, to_f64_check,
};
use crate::experiment::{
    Axis, Columns, DriveController, Experiment, FrictionKind, IdentifySpec, Method,
};
use crate::message::num;
use crate::record::{DEFAULT_TIME_TOLERANCE, Record, RecordFormat, RecordRequest};
use crate::units::{UnitSystem, Units};
use stiction_identify::{default_decimation, default_lowpass_hz};

/// An experiment file. Keys: the README's "Experiment files" section.
#[derive(Deserialize, JsonSchema, Debug)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    name: String,
    description: Option<String>,
    record: RawRecordSpec,
    axis: RawAxis,
    controller: RawController,
    identify: Option<RawIdentify>,
}

/// `[record]`: the file and the names of its columns.
#[derive(Deserialize, JsonSchema, Debug)]
#[serde(deny_unknown_fields)]
struct RawRecordSpec {
    file: String,
    time: String,
    position: String,
    reference: Option<String>,
    /// `position` (default) or `speed`.
    reference_kind: Option<String>,
    control: String,
    injected: Option<String>,
    /// Relative tolerance of the sampling intervals (default 0.01).
    time_tolerance: Option<f64>,
    /// Position unit per unit of the position column (default 1; 1e-3 for a record in mm).
    position_scale: Option<f64>,
    /// Reference unit per unit of the reference column (default 1).
    reference_scale: Option<f64>,
}

/// `[axis]`.
#[derive(Deserialize, JsonSchema, Debug)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    kind: String,
    position: Option<String>,
    speed: Option<String>,
    encoder_resolution: Option<f64>,
    tei: Option<f64>,
}

/// A number, or the name of a scalar variable of the record that holds it.
#[derive(Deserialize, JsonSchema, Debug, Clone)]
#[serde(untagged)]
enum NumOrVar {
    Num(f64),
    Var(String),
}

/// `[controller]`: the drive's controller as it ran (the explicit-gain keys of a `[[structure]]`).
#[derive(Deserialize, JsonSchema, Debug)]
#[serde(deny_unknown_fields)]
struct RawController {
    sample_time: Option<NumOrVar>,
    speed_controller: Option<String>,
    ka: Option<NumOrVar>,
    kw: Option<NumOrVar>,
    ti: Option<NumOrVar>,
    speed_filter: Option<Vec<f64>>,
    output_gain: Option<NumOrVar>,
    output_limit: Option<NumOrVar>,
}

/// One method or a list of them.
#[derive(Deserialize, JsonSchema, Debug)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

/// `[identify]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawIdentify {
    method: Option<OneOrMany>,
    friction: Option<String>,
    lowpass_hz: Option<f64>,
    lowpass_order: Option<i64>,
    decimation: Option<i64>,
    position_weight: Option<f64>,
    max_simulations: Option<i64>,
    rated_speed: Option<f64>,
    rated_torque: Option<f64>,
    rated_force: Option<f64>,
}

/// JSON Schema of the experiment format.
pub fn experiment_schema() -> serde_json::Value {
    let mut v = serde_json::to_value(schemars::schema_for!(RawExperiment)).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.insert("title".into(), "stiction experiment".into());
    }
    v
}

/// Reads and validates an experiment file and its record.
pub fn load_experiment(path: &Path) -> Result<Experiment, InputError> {
    let label = path.display().to_string();
    let src = read_capped(path).map_err(|e| bad(format!("cannot read {label}: {e}")))?;
    let raw: RawExperiment =
        toml::from_str(&src).map_err(|e| bad(describe_toml_error(&label, &src, &e, Doc::Other)))?;
    let file = path.parent().map_or_else(
        || raw.record.file.clone().into(),
        |b| b.join(&raw.record.file),
    );
    let source = RecordSource::File(&file);
    convert(&raw, path, source).map_err(|e| {
        if e.0.starts_with(&label) {
            e
        } else {
            bad(format!("{label}: {}", e.0))
        }
    })
}

/// An experiment from memory: the experiment file's text and its record's bytes (a CSV, or a
/// MAT-file when `record_label` ends in `.mat`), checked as [`load_experiment`] checks files;
/// nothing is read from the file system (a server's upload). `record.file` of the text is not
/// opened; `label` and `record_label` name the two in messages.
pub fn parse_experiment(
    label: &str,
    src: &str,
    record_label: &str,
    record: &[u8],
) -> Result<Experiment, InputError> {
    let raw: RawExperiment =
        toml::from_str(src).map_err(|e| bad(describe_toml_error(label, src, &e, Doc::Other)))?;
    let source = RecordSource::Bytes {
        label: record_label,
        bytes: record,
    };
    convert(&raw, Path::new(label), source).map_err(|e| {
        if e.0.starts_with(label) {
            e
        } else {
            bad(format!("{label}: {}", e.0))
        }
    })
}

/// Where an experiment's record comes from: its file, or bytes in memory.
enum RecordSource<'a> {
    File(&'a Path),
    Bytes { label: &'a str, bytes: &'a [u8] },
}

fn system_of(a: &RawAxis) -> Result<UnitSystem, InputError> {
    let kind = choose("axis.kind", &a.kind, &["linear", "rotary"])?;
    si_system(
        "axis",
        kind == "linear",
        a.position.as_deref(),
        a.speed.as_deref(),
    )
}

fn convert(
    raw: &RawExperiment,
    path: &Path,
    source: RecordSource<'_>,
) -> Result<Experiment, InputError> {
    if raw.name.trim().is_empty() {
        return Err(bad("name must be non-empty, got \"\""));
    }
    let r = &raw.record;
    let mode = match choose(
        "record.reference_kind",
        r.reference_kind.as_deref().unwrap_or("position"),
        &["position", "speed"],
    )? {
        "speed" => LoopMode::Speed,
        _ => LoopMode::Position,
    };
    if mode == LoopMode::Speed && r.reference.is_none() {
        return Err(bad(
            "record.reference is required for record.reference_kind = \"speed\"",
        ));
    }
    let tol = r.time_tolerance.unwrap_or(DEFAULT_TIME_TOLERANCE);
    to_f64_check(
        "record.time_tolerance",
        tol,
        tol > 0.0 && tol <= 0.5,
        "in (0, 0.5] (relative to the sampling interval)",
    )?;
    let mut required = vec![r.position.as_str(), r.control.as_str()];
    required.extend(r.reference.as_deref());
    required.extend(r.injected.as_deref());
    for (i, a) in required.iter().enumerate() {
        if required[..i].contains(a) || *a == r.time {
            return Err(bad(format!(
                "record: the column \"{a}\" is named for two signals; each signal needs its own column"
            )));
        }
    }
    let c = &raw.controller;
    let vars: Vec<&str> = [
        &c.sample_time,
        &c.ka,
        &c.kw,
        &c.ti,
        &c.output_gain,
        &c.output_limit,
    ]
    .into_iter()
    .filter_map(|v| match v {
        Some(NumOrVar::Var(s)) => Some(s.as_str()),
        _ => None,
    })
    .collect();
    let mut scales = Vec::new();
    for (key, column, v) in [
        ("position_scale", Some(&r.position), r.position_scale),
        ("reference_scale", r.reference.as_ref(), r.reference_scale),
    ] {
        if let Some(k) = v {
            to_f64_check(
                &format!("record.{key}"),
                k,
                k != 0.0 && k.abs() >= 1e-12 && k.abs() <= 1e12,
                "non-zero, with |scale| in [1e-12, 1e12] (the file's unit per record unit)",
            )?;
            let column = column.ok_or_else(|| {
                bad(format!(
                    "record.{key} does not apply without record.reference"
                ))
            })?;
            scales.push((column.clone(), k));
        }
    }
    let request = RecordRequest {
        time: &r.time,
        columns: &required,
        optional: &[],
        scalars: &vars,
        time_tolerance: tol,
    };
    let (record, sources) = match source {
        RecordSource::File(file) => (
            Record::load(file, &request),
            vec![path.to_path_buf(), file.to_path_buf()],
        ),
        RecordSource::Bytes { label, bytes } => {
            let format = RecordFormat::of(Path::new(label)).unwrap_or(RecordFormat::Csv);
            (Record::parse(label, bytes, format, &request), Vec::new())
        }
    };
    let record = record.map_err(|e| bad(format!("record.file: {e}")))?;
    let record = if scales.is_empty() {
        record
    } else {
        let columns = record
            .columns()
            .map(|(name, v)| {
                let k = scales.iter().find(|(c, _)| c == name).map_or(1.0, |s| s.1);
                (name.to_string(), v.iter().map(|x| x * k).collect())
            })
            .collect();
        let scalars = vars
            .iter()
            .filter_map(|n| record.scalar(n).map(|v| (n.to_string(), v)))
            .collect();
        Record::from_columns(
            record.label(),
            record.time().to_vec(),
            columns,
            scalars,
            &request,
        )
        .map_err(|e| bad(format!("record.file: {e}")))?
    };
    let resolve = |key: &str, v: &Option<NumOrVar>| -> Result<Option<f64>, InputError> {
        match v {
            None => Ok(None),
            Some(NumOrVar::Num(x)) => Ok(Some(*x)),
            Some(NumOrVar::Var(name)) => record.scalar(name).map(Some).ok_or_else(|| {
                bad(format!(
                    "controller.{key}: the record has no scalar variable \"{name}\""
                ))
            }),
        }
    };
    let a = &raw.axis;
    let system = system_of(a)?;
    let probe = Units {
        system,
        speed_base: 1.0,
        torque_base: 1.0,
    };
    if let Some(q) = a.encoder_resolution {
        to_f64_check(
            "axis.encoder_resolution",
            q,
            q >= 0.0,
            &format!(">= 0 ({}; 0 for an ideal encoder)", probe.position_unit()),
        )?;
    }
    if let Some(tei) = a.tei {
        to_f64_check("axis.tei", tei, tei > 0.0 && tei <= 1.0, "in (0, 1] s")?;
    }
    let axis = Axis {
        system,
        encoder_resolution: a.encoder_resolution.filter(|q| *q > 0.0),
        tei: a.tei,
    };
    let rec_t = record.sample_time();
    let sample_time = match resolve("sample_time", &c.sample_time)? {
        Some(t) => {
            to_f64_check("controller.sample_time", t, t > 0.0, "> 0 (s)")?;
            if ((t - rec_t) / t).abs() > tol {
                return Err(bad(format!(
                    "controller.sample_time = {} s but the record is sampled every {} s: the \
                     replay runs the controller once per record sample, so the two must agree \
                     (within record.time_tolerance = {})",
                    num(t),
                    num(rec_t),
                    num(tol)
                )));
            }
            t
        }
        None => rec_t,
    };
    let form = match c.speed_controller.as_deref() {
        None => SpeedControllerForm::P,
        Some(f) => match choose("controller.speed_controller", f, &["i-p", "pi", "p"])? {
            "i-p" => SpeedControllerForm::Ip,
            "pi" => SpeedControllerForm::Pi,
            _ => SpeedControllerForm::P,
        },
    };
    let ka = resolve("ka", &c.ka)?;
    match (mode, ka) {
        (LoopMode::Position, None) => {
            return Err(bad(
                "controller.ka is required: the reference is a position (record.reference_kind \
                 = \"position\"), so the drive ran a P position controller (1/s)",
            ));
        }
        (LoopMode::Speed, Some(_)) => {
            not_for("controller.ka", &ka, "record.reference_kind = \"speed\"")?;
        }
        (_, Some(k)) => {
            to_f64_check("controller.ka", k, k > 0.0, "> 0 (1/s)")?;
        }
        _ => {}
    }
    let kw = resolve("kw", &c.kw)?
        .ok_or_else(|| bad("controller.kw is required (controller units per speed unit)"))?;
    to_f64_check(
        "controller.kw",
        kw,
        kw >= 0.0,
        ">= 0 (controller units per speed unit)",
    )?;
    let ti = resolve("ti", &c.ti)?;
    if form == SpeedControllerForm::P {
        not_for(
            "controller.ti",
            &ti,
            "speed_controller = \"p\" (no integral)",
        )?;
    } else {
        let t = ti.ok_or_else(|| {
            bad("controller.ti is required for speed_controller = \"i-p\" or \"pi\"")
        })?;
        to_f64_check("controller.ti", t, t > 0.0, "> 0")?;
    }
    if let Some(f) = &c.speed_filter {
        speed_filter("controller", f)?;
    }
    let output_gain = resolve("output_gain", &c.output_gain)?.ok_or_else(|| {
        bad(format!(
            "controller.output_gain is required: {} per controller unit (the drive's gain from \
             the logged control signal to the force or torque)",
            probe.torque_unit()
        ))
    })?;
    to_f64_check(
        "controller.output_gain",
        output_gain,
        output_gain > 0.0,
        &format!("> 0 ({} per controller unit)", probe.torque_unit()),
    )?;
    let output_limit = resolve("output_limit", &c.output_limit)?;
    if let Some(l) = output_limit {
        to_f64_check(
            "controller.output_limit",
            l,
            l > 0.0,
            "> 0 (controller units)",
        )?;
    }
    let controller = DriveController {
        sample_time,
        form,
        ka,
        kw,
        ti,
        speed_filter: c.speed_filter.clone(),
        output_gain,
        output_limit,
    };
    let identify = identify_spec(raw.identify.as_ref(), sample_time, system)?;
    let columns = Columns {
        time: r.time.clone(),
        position: r.position.clone(),
        reference: r.reference.clone(),
        control: r.control.clone(),
        injected: r.injected.clone(),
    };
    Ok(Experiment {
        name: raw.name.clone(),
        description: raw.description.clone().unwrap_or_default(),
        path: path.to_path_buf(),
        record,
        columns,
        mode,
        axis,
        controller,
        identify,
        sources,
    })
}

fn identify_spec(
    raw: Option<&RawIdentify>,
    sample_time: f64,
    system: UnitSystem,
) -> Result<IdentifySpec, InputError> {
    let default = RawIdentify::default();
    let r = raw.unwrap_or(&default);
    let friction = match choose(
        "identify.friction",
        r.friction.as_deref().unwrap_or("coulomb"),
        &["coulomb", "asymmetric", "stribeck", "lugre"],
    )? {
        "asymmetric" => FrictionKind::Asymmetric,
        "stribeck" => FrictionKind::Stribeck,
        "lugre" => FrictionKind::LuGre,
        _ => FrictionKind::Coulomb,
    };
    let names: Vec<String> = match &r.method {
        None => match friction {
            FrictionKind::Coulomb | FrictionKind::Asymmetric => vec!["idim-ls".into()],
            _ => vec!["idim-ls".into(), "output-error".into()],
        },
        Some(OneOrMany::One(m)) => vec![m.clone()],
        Some(OneOrMany::Many(v)) => v.clone(),
    };
    if names.is_empty() {
        return Err(bad(
            "identify.method must name at least one method (idim-ls | output-error | static-map)",
        ));
    }
    let mut methods = Vec::new();
    for n in &names {
        let m = match choose(
            "identify.method",
            n,
            &["idim-ls", "output-error", "static-map"],
        )? {
            "output-error" => Method::OutputError,
            "static-map" => Method::StaticMap,
            _ => Method::IdimLs,
        };
        if methods.contains(&m) {
            return Err(bad(format!("identify.method names \"{n}\" twice")));
        }
        methods.push(m);
    }
    // IDIM-LS starts the output-error fit and gives the static map its filtered motion.
    methods.sort_by_key(|m| match m {
        Method::IdimLs => 0,
        Method::StaticMap => 1,
        Method::OutputError => 2,
    });
    if methods.contains(&Method::OutputError)
        && matches!(friction, FrictionKind::Coulomb | FrictionKind::Asymmetric)
    {
        return Err(bad(format!(
            "identify.method \"output-error\" fits the nonlinear friction parameters: it needs \
             identify.friction = \"stribeck\" or \"lugre\", got \"{}\" (whose parameters IDIM-LS \
             identifies linearly)",
            friction.name()
        )));
    }
    if friction == FrictionKind::LuGre && !methods.contains(&Method::OutputError) {
        return Err(bad(
            "identify.friction = \"lugre\" needs identify.method \"output-error\" (the bristle \
             parameters show only in a simulation of the experiment)",
        ));
    }
    let fs = 1.0 / sample_time;
    let lowpass_hz = match r.lowpass_hz {
        Some(f) => to_f64_check(
            "identify.lowpass_hz",
            f,
            f > 0.0 && f < 0.5 * fs,
            &format!(
                "in (0, {}) Hz (below half the sampling rate)",
                num(0.5 * fs)
            ),
        )?,
        None => default_lowpass_hz(sample_time),
    };
    let lowpass_order = match r.lowpass_order {
        Some(n) if (1..=8).contains(&n) => n as usize,
        Some(n) => {
            return Err(bad(format!(
                "identify.lowpass_order must be an integer in [1, 8], got {n}"
            )));
        }
        None => 4,
    };
    let decimation = match r.decimation {
        Some(n) if (1..=1000).contains(&n) => n as usize,
        Some(n) => {
            return Err(bad(format!(
                "identify.decimation must be an integer in [1, 1000], got {n}"
            )));
        }
        None => default_decimation(sample_time, lowpass_hz),
    };
    let position_weight = r.position_weight.unwrap_or(0.0);
    to_f64_check(
        "identify.position_weight",
        position_weight,
        (0.0..=1e6).contains(&position_weight),
        "in [0, 1e6] (weight of the position error against the control error)",
    )?;
    let max_simulations = match r.max_simulations {
        Some(n) if (80..=10_000).contains(&n) => n as usize,
        Some(n) => {
            return Err(bad(format!(
                "identify.max_simulations must be an integer in [80, 10000] (a grid of 24 and two fits \
                 of up to 9 parameters), got {n}"
            )));
        }
        None => 200,
    };
    let linear = system == UnitSystem::Linear;
    let (torque_key, wrong_key) = if linear {
        ("rated_force", "rated_torque")
    } else {
        ("rated_torque", "rated_force")
    };
    let (given, wrong) = if linear {
        (r.rated_force, r.rated_torque)
    } else {
        (r.rated_torque, r.rated_force)
    };
    not_for(
        &format!("identify.{wrong_key}"),
        &wrong,
        &format!(
            "a {} axis (use identify.{torque_key})",
            if linear { "linear" } else { "rotary" }
        ),
    )?;
    for (k, v) in [("rated_speed", r.rated_speed), (torque_key, given)] {
        if let Some(v) = v {
            to_f64_check(&format!("identify.{k}"), v, v > 0.0, "> 0")?;
        }
    }
    Ok(IdentifySpec {
        methods,
        friction,
        lowpass_hz,
        lowpass_order,
        decimation,
        position_weight,
        max_simulations,
        rated_speed: r.rated_speed,
        rated_torque: given,
    })
}

/// The design request of the drive's own controller (explicit gains, structure A) for a drive
/// model in `units`: the gains converted from the axis's units to the model's per-unit bases as
/// a scenario's explicit gains are.
pub fn controller_request(
    c: &DriveController,
    drive: Drive,
    mode: LoopMode,
    units: &Units,
) -> Result<DesignRequest, InputError> {
    let s = RawStructure {
        name: "drive".into(),
        kind: "standard".into(),
        speed_controller: Some(
            match c.form {
                SpeedControllerForm::Ip => "i-p",
                SpeedControllerForm::Pi => "pi",
                SpeedControllerForm::P => "p",
            }
            .into(),
        ),
        ka: c.ka,
        kw: Some(c.kw),
        ti: c.ti,
        speed_filter: c.speed_filter.clone(),
        output_gain: Some(c.output_gain),
        output_limit: c.output_limit,
        ..RawStructure::default()
    };
    request(0, &s, drive, mode, None, units)
        .map_err(|e| bad(e.0.replace("structure[0].", "controller.")))
}
