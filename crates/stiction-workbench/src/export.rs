//! Data forms of results shared by every front end: the per-structure CSV, the metrics and design
//! JSON. Deterministic: the same results give the same bytes.

use std::fmt::Write as _;

use serde_json::{Value, json};
use stiction_design::linalg::roots;
use stiction_design::{Design, LoopMode, analyze};

use crate::run::{ScenarioResult, StructureResult};
use crate::scenario::Scenario;

/// Number formatting shared by CSV and tables: shortest round-trip digits, exponent form for very
/// small or large magnitudes. Deterministic.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-4..1e7).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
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

/// One CSV per structure, every sampling instant; empty cells where the structure has no estimate.
pub fn csv(r: &StructureResult) -> String {
    let tr = &r.run.trace;
    // The estimate columns are found by name: the controller reports them only when they exist.
    let ae = tr.channel("accel_estimate");
    let de = tr.channel("disturbance_estimate");
    let mut s = String::with_capacity(tr.len() * 120);
    s.push_str(&CSV_COLUMNS.join(","));
    s.push('\n');
    for k in 0..tr.len() {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},",
            num(tr.t[k]),
            num(tr.reference[k]),
            num(tr.position[k]),
            num(tr.speed[k]),
            num(tr.speed_measured[k]),
            num(tr.torque_ref[k]),
            num(tr.torque[k]),
            num(tr.friction[k]),
            num(tr.load[k]),
        );
        if let Some(a) = &ae {
            s.push_str(&num(a[k]));
        }
        s.push(',');
        if let Some(d) = &de {
            s.push_str(&num(d[k]));
        }
        s.push('\n');
    }
    s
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
    json!({
        "scenario": sc.name,
        "mode": mode_name(sc),
        "duration": sc.duration,
        "window_start": sc.window_start,
        "structures": sr.structures.iter().map(metrics_json).collect::<Vec<_>>(),
    })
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

/// Design and analysis of one structure as JSON (`design --json`).
pub fn design_json(name: &str, d: &Design) -> Value {
    let t = &d.tuning;
    let an = analyze(d).ok();
    let cpoles = match &an {
        Some(a) => poles(a.continuous_poles.iter().map(|p| (p.re, p.im))),
        None => roots(&d.polynomial)
            .map(|p| poles(p.iter().map(|p| (p.re, p.im))))
            .unwrap_or(Value::Null),
    };
    json!({
        "name": name,
        "structure": d.request.structure.name(),
        "te": t.te,
        "ti": t.ti,
        "kw": t.kw,
        "ka": opt(t.ka),
        "km": t.km,
        "ts": t.ts,
        "filters": {
            "tf": opt(d.filters.tf), "tf1": opt(d.filters.tf1),
            "tf2": opt(d.filters.tf2), "teo": opt(d.filters.teo),
        },
        "d2": d.optimum.d2, "d3": d.optimum.d3, "d4": d.optimum.d4,
        "polynomial": d.polynomial,
        "target": d.target,
        "continuous_poles": cpoles,
        "discrete_poles": poles(d.check.poles.iter().map(|p| (p.re, p.im))),
        "max_pole_magnitude": d.check.max_pole_magnitude,
        "dominant_damping": d.check.dominant_damping,
        "least_damping": d.check.least_damping,
        "accepted": d.check.accepted,
        "explicit_gains": d.forced,
        "noise_gain": opt(an.as_ref().map(|a| a.noise_gain)),
        "stiffness_low_frequency": opt(an.as_ref().map(|a| a.stiffness.low_frequency)),
        "stiffness_minimum": opt(an.as_ref().map(|a| a.stiffness.minimum)),
        "discrete_overshoot_percent": opt(an.as_ref().map(|a| a.step.overshoot_percent)),
        "discrete_settling_time": opt(an.as_ref().and_then(|a| a.step.settling_time_2pc)),
    })
}
