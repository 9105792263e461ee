//! Data forms of results shared by every front end: the per-structure CSV, the metrics and design
//! JSON. Deterministic: the same results give the same bytes.

use serde_json::{Value, json};
use stiction_design::linalg::roots;
use stiction_design::{Design, LoopMode, SpeedControllerForm, analyze};

use crate::run::{ScenarioResult, StructureResult};
use crate::scenario::Scenario;
use crate::units::Units;

/// Number formatting shared by CSV and tables: shortest round-trip digits, exponent form for very
/// small or large magnitudes. Deterministic.
pub fn num(v: f64) -> String {
    Num(v).to_string()
}

/// [`num`] as a `Display` value, written without an intermediate string.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 {
            f.write_str("0")
        } else if (1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// Columns of the per-structure CSV.
pub const CSV_COLUMNS: [&str; 11] = [
    "t",
    "reference",
    "position",
    "speed",
    "speed_measured",
    "torque_ref",
    "torque",
    "friction",
    "load",
    "accel_estimate",
    "disturbance_estimate",
];

/// Unit of each [`CSV_COLUMNS`] entry in a scenario's units.
pub fn csv_units(sc: &Scenario) -> [&'static str; 11] {
    let u = &sc.units;
    let (p, w, m) = (u.position_unit(), u.speed_unit(), u.torque_unit());
    let r = match sc.mode {
        LoopMode::Position => p,
        LoopMode::Speed => w,
    };
    ["s", r, p, w, w, m, m, m, m, m, m]
}

/// The CSV header: the column names, in an SI scenario each with its unit (`position [rev]`).
pub fn csv_header(sc: &Scenario) -> String {
    if sc.units.is_per_unit() {
        return CSV_COLUMNS.join(",");
    }
    CSV_COLUMNS
        .iter()
        .zip(csv_units(sc))
        .map(|(c, u)| format!("{c} [{u}]"))
        .collect::<Vec<_>>()
        .join(",")
}

/// One CSV per structure, every sampling instant, in the scenario's units; empty cells where the
/// structure has no estimate. In memory; [`write_csv`] streams the same bytes.
pub fn csv(sc: &Scenario, r: &StructureResult) -> String {
    let mut out = Vec::with_capacity(r.run.trace.len() * 120);
    // Writing into a Vec cannot fail, and the bytes are ASCII.
    let _ = write_csv(&mut out, sc, r);
    String::from_utf8(out).unwrap_or_default()
}

/// Writes the CSV of one structure to `w` row by row (no copy of the trace, no string per value):
/// what a front end uses to stream a long run to a file.
pub fn write_csv<W: std::io::Write>(
    w: &mut W,
    sc: &Scenario,
    r: &StructureResult,
) -> std::io::Result<()> {
    let tr = &r.run.trace;
    // The estimate columns are found by name: the controller reports them only when they exist.
    let nc = tr.channel_names.len();
    let col = |name: &str| tr.channel_names.iter().position(|n| *n == name);
    let (ae, de) = (col("accel_estimate"), col("disturbance_estimate"));
    writeln!(w, "{}", csv_header(sc))?;
    for k in 0..tr.len() {
        write!(
            w,
            "{},{},{},{},{},{},{},{},{},",
            Num(tr.t[k]),
            Num(tr.reference[k]),
            Num(tr.position[k]),
            Num(tr.speed[k]),
            Num(tr.speed_measured[k]),
            Num(tr.torque_ref[k]),
            Num(tr.torque[k]),
            Num(tr.friction[k]),
            Num(tr.load[k]),
        )?;
        if let Some(j) = ae {
            write!(w, "{}", Num(tr.channels[k * nc + j]))?;
        }
        w.write_all(b",")?;
        if let Some(j) = de {
            write!(w, "{}", Num(tr.channels[k * nc + j]))?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

fn opt(v: Option<f64>) -> Value {
    match v {
        Some(x) if x.is_finite() => json!(x),
        _ => Value::Null,
    }
}

/// Metrics of one structure as a JSON object (`null` where a metric does not apply).
pub fn metrics_json(r: &StructureResult) -> Value {
    let mut m = serde_json::Map::new();
    for (k, v) in r.metrics.fields() {
        // Counts as integers and the flag as a boolean; every other metric a number or null.
        let value = match k {
            "stick_phases" => json!(r.metrics.stick_phases),
            "reversals" => json!(r.metrics.reversals),
            "limit_cycle" => json!(r.metrics.limit_cycle.is_some()),
            "oscillation" => json!(r.metrics.oscillation.is_some()),
            _ => opt(v),
        };
        m.insert(k.into(), value);
    }
    json!({
        "name": r.run.structure,
        "structure": r.run.design.request.structure.name(),
        "metrics": Value::Object(m),
    })
}

/// Metrics of one scenario.
pub fn scenario_json(sr: &ScenarioResult) -> Value {
    let sc = &sr.scenario;
    let mut v = json!({
        "scenario": sc.name,
        "mode": mode_name(sc),
        "duration": sc.duration,
        "window_start": sc.window_start,
        "structures": sr.structures.iter().map(metrics_json).collect::<Vec<_>>(),
    });
    if !sc.units.is_per_unit()
        && let Some(o) = v.as_object_mut()
    {
        let units: serde_json::Map<String, Value> = crate::metrics::FIELD_NAMES
            .iter()
            .filter_map(|n| metric_unit(sc, n).map(|u| ((*n).to_string(), Value::from(u))))
            .collect();
        o.insert("units".into(), Value::Object(units));
    }
    v
}

/// `position` or `speed`.
pub fn mode_name(sc: &Scenario) -> &'static str {
    match sc.mode {
        LoopMode::Position => "position",
        LoopMode::Speed => "speed",
    }
}

fn poles(v: impl Iterator<Item = (f64, f64)>) -> Value {
    Value::Array(v.map(|(re, im)| json!([re, im])).collect())
}

/// Design and analysis of one structure as JSON (`design --json`), gains in the scenario's units
/// ([`DesignUnits`]; an SI scenario also gets a `units` object naming them).
pub fn design_json(name: &str, d: &Design, units: &Units) -> Value {
    let k = DesignUnits::of(units, d.request.mode);
    let t = &d.tuning;
    let an = analyze(d).ok();
    let cpoles = match &an {
        Some(a) => poles(a.continuous_poles.iter().map(|p| (p.re, p.im))),
        None => roots(&d.polynomial)
            .map(|p| poles(p.iter().map(|p| (p.re, p.im))))
            .unwrap_or(Value::Null),
    };
    let mut v = json!({
        "name": name,
        "structure": d.request.structure.name(),
        "te": opt(d.te()),
        "ti": t.ti * k.ti,
        "kw": t.kw * k.kw,
        "ka": opt(t.ka.map(|ka| ka * k.ka)),
        "km": t.km,
        "ts": t.ts,
        "filters": {
            "tf": opt(d.filters.tf), "tf1": opt(d.filters.tf1),
            "tf2": opt(d.filters.tf2), "teo": opt(d.filters.teo),
        },
        "d2": d.optimum.d2, "d3": d.optimum.d3, "d4": d.optimum.d4,
        "speed_controller": form_name(d.coefficients.form),
        "speed_filter": d.coefficients.speed_filter.map(|f| f.coefficients().to_vec()),
        "output_gain": d.coefficients.output_gain,
        "polynomial": d.polynomial,
        "target": d.target,
        "continuous_poles": cpoles,
        "discrete_poles": poles(d.check.poles.iter().map(|p| (p.re, p.im))),
        "max_pole_magnitude": d.check.max_pole_magnitude,
        "dominant_damping": d.check.dominant_damping,
        "least_damping": d.check.least_damping,
        "accepted": d.check.accepted,
        "explicit_gains": d.forced,
        "noise_gain": opt(an.as_ref().map(|a| a.noise_gain * k.noise_gain)),
        "stiffness_low_frequency": opt(an.as_ref().map(|a| a.stiffness.low_frequency * k.stiffness)),
        "stiffness_minimum": opt(an.as_ref().map(|a| a.stiffness.minimum * k.stiffness)),
        "discrete_overshoot_percent": opt(an.as_ref().map(|a| a.step.overshoot_percent)),
        "discrete_settling_time": opt(an.as_ref().and_then(|a| a.step.settling_time_2pc)),
    });
    if !units.is_per_unit()
        && let Some(o) = v.as_object_mut()
    {
        o.insert("units".into(), k.names());
    }
    v
}

/// The scenario key's name of a speed-controller form (`i-p`, `pi`, `p`).
pub fn form_name(f: SpeedControllerForm) -> &'static str {
    match f {
        SpeedControllerForm::Pi => "pi",
        SpeedControllerForm::P => "p",
        _ => "i-p",
    }
}

/// Factors from the design's per-unit gains to the scenario's units, and the unit names.
///
/// With speed base `wn`, torque base `Mn` and `TB` (see [`crate::units`]): `Ka` in 1/s is
/// `Ka_pu / TB`; `Kw` in torque per speed unit is `Kw_pu Mn / wn`; `TI` keeps the paper's form
/// (the integral gain is `1/TI`, in torque per speed unit per s): `TI = TI_pu wn / Mn`; the noise
/// gain (position noise to `m1R`) in torque per position unit is `Mn` times the per-unit one, the
/// stiffness (load torque per position, or per speed in speed mode) `Mn` or `Mn / wn` times.
/// Times (`Te`, `TS`, filters) and `Km` are the same in every unit system.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignUnits {
    /// Factor of `Ka`.
    pub ka: f64,
    /// Factor of `Kw`.
    pub kw: f64,
    /// Factor of `TI`.
    pub ti: f64,
    /// Factor of the noise gain.
    pub noise_gain: f64,
    /// Factor of the stiffness.
    pub stiffness: f64,
    units: Units,
    mode: LoopMode,
}

impl DesignUnits {
    /// The factors for a scenario's units and loop mode (all 1 in per-unit).
    pub fn of(u: &Units, mode: LoopMode) -> Self {
        if u.is_per_unit() {
            return Self {
                ka: 1.0,
                kw: 1.0,
                ti: 1.0,
                noise_gain: 1.0,
                stiffness: 1.0,
                units: *u,
                mode,
            };
        }
        Self {
            ka: 1.0 / u.tb(),
            kw: u.torque_per_speed_out(),
            ti: 1.0 / u.torque_per_speed_out(),
            noise_gain: u.torque_out(),
            stiffness: match mode {
                LoopMode::Position => u.torque_out(),
                LoopMode::Speed => u.torque_per_speed_out(),
            },
            units: *u,
            mode,
        }
    }

    /// Unit names of `ka`, `kw`, `ti`, `noise_gain`, `stiffness` (`-` where per-unit).
    pub fn labels(&self) -> [String; 5] {
        let u = &self.units;
        if u.is_per_unit() {
            return ["-".into(), "-".into(), "s".into(), "-".into(), "-".into()];
        }
        let (p, w, m) = (u.position_unit(), u.speed_unit(), u.torque_unit());
        [
            "1/s".into(),
            format!("{m}/({w})"),
            format!("s ({w})/({m})"),
            format!("{m}/{p}"),
            match self.mode {
                LoopMode::Position => format!("{m}/{p}"),
                LoopMode::Speed => format!("{m}/({w})"),
            },
        ]
    }

    fn names(&self) -> Value {
        let [ka, kw, ti, noise, stiffness] = self.labels();
        let u = &self.units;
        json!({
            "position": u.position_unit(), "speed": u.speed_unit(), "torque": u.torque_unit(),
            "ka": ka, "kw": kw, "ti": ti, "noise_gain": noise, "stiffness": stiffness,
        })
    }
}

/// The unit of metric `name` (one of [`crate::metrics::FIELD_NAMES`]) in an SI scenario's units
/// (`rev s` for a position IAE), `None` for a per-unit scenario and for dimensionless metrics
/// (counts, the flag, percentages). `y` is the controlled output: a position in position mode, a
/// speed in speed mode.
pub fn metric_unit(sc: &Scenario, name: &str) -> Option<String> {
    if sc.units.is_per_unit() {
        return None;
    }
    metric_unit_any(sc, name)
}

/// The unit of metric `name` in any scenario: the file's units in SI, `p.u.` (and `s`, `%`) in a
/// per-unit scenario; `None` for counts and flags.
pub fn metric_unit_any(sc: &Scenario, name: &str) -> Option<String> {
    let u = &sc.units;
    let pu = u.is_per_unit();
    let pick = |si: &'static str| if pu { "p.u." } else { si };
    let y = pick(match sc.mode {
        LoopMode::Position => u.position_unit(),
        LoopMode::Speed => u.speed_unit(),
    });
    Some(match name {
        "overshoot_percent" => "%".to_string(),
        "iae" => format!("{y} s"),
        "ise" => format!("({y})^2 s"),
        "itae" => format!("{y} s^2"),
        "max_abs_error"
        | "final_error"
        | "steady_state_error"
        | "limit_cycle_amplitude"
        | "oscillation_amplitude"
        | "reversal_peak_error"
        | "load_peak_deviation" => y.to_string(),
        "rise_time" | "settling_time" | "stuck_time" | "limit_cycle_period"
        | "oscillation_period" | "flat_spot_duration" | "load_recovery_time" => "s".to_string(),
        "speed_ripple_rms" | "speed_ripple_pp" => pick(u.speed_unit()).to_string(),
        "torque_ref_rms" | "torque_noise_rms" => pick(u.torque_unit()).to_string(),
        _ => return None,
    })
}

/// `label [unit]` for metric `name` in an SI scenario, `label` otherwise.
pub fn metric_label(sc: &Scenario, name: &str, label: &str) -> String {
    match metric_unit(sc, name) {
        Some(unit) => format!("{label} [{unit}]"),
        None => label.to_string(),
    }
}

/// Columns of a synthesized lab record ([`write_record_csv`]).
pub const RECORD_COLUMNS: [&str; 7] = [
    "t",
    "reference",
    "position",
    "control",
    "injected",
    "speed",
    "friction",
];

/// Writes structure `i`'s run as a lab record would log it: `t` (s), `reference` (position or
/// speed unit), `position` (as measured: encoder quantum and noise), `control` (what was applied,
/// controller output plus injected, in controller units), `injected` (controller units), and two
/// columns a lab does not have, the true `speed` and `friction` (for checking an
/// identification). A record of an experiment that never happened: the input of
/// `stiction identify` and `stiction replay` before the drive is in the lab.
pub fn write_record_csv<W: std::io::Write>(
    w: &mut W,
    sc: &Scenario,
    i: usize,
    r: &StructureResult,
) -> std::io::Result<()> {
    let tr = &r.run.trace;
    let nc = tr.channel_names.len();
    let j = tr.channel_names.iter().position(|n| *n == "output");
    // The trace's controller channels are in the file's torque unit: back to controller units.
    let g = r.run.design.request.output_gain.unwrap_or(1.0) * sc.units.torque_out();
    let injected = sc.structures[i].injected.as_ref();
    writeln!(w, "{}", RECORD_COLUMNS.join(","))?;
    for k in 0..tr.len() {
        let inj = injected.map_or(0.0, |s| s.value(tr.t[k]));
        let u = j.map_or(0.0, |j| tr.channels[k * nc + j] / g);
        writeln!(
            w,
            "{},{},{},{},{},{},{}",
            Num(tr.t[k]),
            Num(tr.reference[k]),
            Num(tr.position_measured[k]),
            Num(-((-u) - inj)),
            Num(inj),
            Num(tr.speed[k]),
            Num(tr.friction[k]),
        )?;
    }
    Ok(())
}

/// The replay errors as JSON.
pub fn errors_json(r: &crate::replay::Replay) -> Value {
    json!({
        "position_error_percent": r.errors.position_error_percent,
        "speed_error_percent": r.errors.speed_error_percent,
        "control_error_percent": r.errors.control_error_percent,
    })
}

fn parameter_json(p: &crate::identify::Parameter) -> Value {
    json!({
        "name": p.name,
        "value": p.value,
        "std": p.std,
        "rel_std_percent": p.rel_std_percent,
    })
}

fn method_json(m: &crate::identify::MethodResult) -> Value {
    let mut v = json!({
        "method": m.method.name(),
        "friction": m.friction.name(),
        "parameters": m.parameters.iter().map(parameter_json).collect::<Vec<_>>(),
        "relative_error_percent": m.relative_error_percent,
        "condition_number": m.condition_number,
        "badly_identified": m.parameters.iter().filter(|p| p.is_badly_identified()).map(|p| p.name.clone()).collect::<Vec<_>>(),
        "replay": errors_json(&m.replay),
    });
    if let (Some(o), Some(n)) = (v.as_object_mut(), m.simulations) {
        o.insert("simulations".into(), json!(n));
    }
    v
}

/// An identification as JSON (`identification.json` of `stiction identify`): every method's
/// parameters with their standard deviations, errors and replay errors, the chosen model (written
/// as `model.toml`), the breakaway forces and the validation on another record.
pub fn identification_json(
    exp: &crate::experiment::Experiment,
    id: &crate::identify::Identification,
) -> Value {
    let u = exp.axis.units();
    let c = id.chosen();
    let mut v = json!({
        "experiment": exp.name,
        "units": {"position": u.position_unit(), "speed": u.speed_unit(), "force": u.torque_unit()},
        "methods": id.methods.iter().map(method_json).collect::<Vec<_>>(),
        "model": {"file": "model.toml", "method": c.method.name(), "friction": c.friction.name()},
        "breakaway": {"positive": id.breakaway.0, "negative": id.breakaway.1},
    });
    if let (Some(o), Value::Object(e)) = (v.as_object_mut(), errors_json(&c.replay)) {
        o.extend(e);
    }
    if let (Some(o), Some((name, r))) = (v.as_object_mut(), &id.validation) {
        let mut e = errors_json(r);
        if let Some(eo) = e.as_object_mut() {
            eo.insert("experiment".into(), json!(name));
        }
        o.insert("validation".into(), e);
    }
    v
}
