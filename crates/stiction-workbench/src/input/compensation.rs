//! The compensation tables of a `[[structure]]`: `friction_feedforward`, `lugre_observer`,
//! `reference_feedforward`, `hunting`, `dither`. Each key is checked against its constraint and
//! its plausibility range here, in the file's units; defaults come from the plant's friction
//! model and the drive.

use schemars::JsonSchema;
use serde::Deserialize;
use stiction_control::{DitherWaveform, FrictionCurveParams, MAX_KNOCK_SAMPLES, SpeedSource};
use stiction_design::{Drive, LoopMode};
use stiction_sim::FrictionModel;

use super::{InputError, bad, choose, not_for};
use crate::compensation::{
    Compensation, DitherSpec, FrictionFeedforwardSpec, HuntingSpec, KnockSpec, LugreSpec,
    ReferenceFeedforwardSpec,
};
use crate::message::num;
use crate::ranges::{self, Range, schema as sb};
use crate::units::Units;

/// The compensated friction level relative to the model: `[0, 10]`.
const LEVEL: Range = Range {
    lo: 0.0,
    hi: 10.0,
    why: "a compensation of at most 10 times the modelled friction",
};
/// Feedforward gains: `[0, 2]`.
const FEEDFORWARD_GAIN: Range = Range {
    lo: 0.0,
    hi: 2.0,
    why: "1 feeds the whole reference forward; beyond 2 it is no longer a feedforward",
};
/// Default largest knock amplitude, in breakaway torques.
const KNOCK_AMPLITUDE_FACTOR: f64 = 2.0;
/// Default longest knock pulse (samples).
const KNOCK_PULSE_SAMPLES: u32 = 10;
/// Default time at rest before the knock decides (s).
const KNOCK_REST_TIME: f64 = 0.01;
/// Defaults of the LuGre observer when the plant is not LuGre (the project's LuGre default).
const LUGRE_SIGMA0: f64 = 1e5;

/// `[structure.friction_feedforward]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFrictionFeedforward {
    model: Option<String>,
    #[schemars(range(min = LEVEL.lo, max = LEVEL.hi))]
    level: Option<f64>,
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
    source: Option<String>,
    #[schemars(range(min = 0.0, max = sb::STRIBECK_ANY.1))]
    zero_speed_band: Option<f64>,
}

/// `[structure.lugre_observer]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLugreObserver {
    #[schemars(range(min = LEVEL.lo, max = LEVEL.hi))]
    level: Option<f64>,
    #[serde(rename = "static")]
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    static_: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    coulomb: Option<f64>,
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
    source: Option<String>,
}

/// `[structure.reference_feedforward]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawReferenceFeedforward {
    #[schemars(range(min = FEEDFORWARD_GAIN.lo, max = FEEDFORWARD_GAIN.hi))]
    speed: Option<f64>,
    #[schemars(range(min = FEEDFORWARD_GAIN.lo, max = FEEDFORWARD_GAIN.hi))]
    acceleration: Option<f64>,
}

/// `[structure.hunting]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawHunting {
    pub(super) measure: String,
    #[schemars(range(min = 0.0, max = sb::VALUE))]
    band: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::VALUE))]
    zone: Option<f64>,
    #[serde(rename = "static")]
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    static_: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    coulomb: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    max_amplitude: Option<f64>,
    #[schemars(range(min = 1, max = MAX_KNOCK_SAMPLES))]
    max_pulse_samples: Option<u32>,
    #[schemars(range(min = 0.0, max = sb::DURATION.1))]
    rest_time: Option<f64>,
    #[schemars(range(min = 0.0, max = sb::STRIBECK_ANY.1))]
    rest_speed: Option<f64>,
}

/// `[structure.dither]`.
#[derive(Deserialize, JsonSchema, Debug, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDither {
    #[schemars(range(min = 0.0, max = sb::TORQUE_ANY))]
    amplitude: f64,
    #[schemars(range(min = 0.0, max = sb::FREQUENCY))]
    frequency: f64,
    waveform: Option<String>,
}

/// The compensation tables of one `[[structure]]`.
pub(super) struct RawCompensation<'a> {
    pub friction_feedforward: Option<&'a RawFrictionFeedforward>,
    pub lugre_observer: Option<&'a RawLugreObserver>,
    pub reference_feedforward: Option<&'a RawReferenceFeedforward>,
    pub hunting: Option<&'a RawHunting>,
    pub dither: Option<&'a RawDither>,
}

/// What the defaults and checks need of the scenario.
pub(super) struct Context<'a> {
    /// `structure[i]`.
    pub prefix: String,
    pub mode: LoopMode,
    /// The plant's friction (per-unit).
    pub friction: &'a FrictionModel,
    pub units: &'a Units,
    /// Encoder quantum (per-unit position), if the drive has an encoder.
    pub quantum: Option<f64>,
    /// The design model (its `TM`, `TB`, `T`).
    pub drive: Drive,
    /// The drive's torque limit (per-unit), if any.
    pub torque_limit: Option<f64>,
}

/// The plant's static curve: `(curve, has a Stribeck speed)`, `None` without friction.
fn plant_curve(f: &FrictionModel) -> Option<(FrictionCurveParams<f64>, bool)> {
    let curve = |ms, mc, kv, ws, d| FrictionCurveParams {
        coulomb: mc,
        breakaway: ms,
        viscous: kv,
        stribeck_speed: ws,
        exponent: d,
    };
    match f {
        FrictionModel::None => None,
        FrictionModel::CoulombViscous(c) => {
            Some((curve(c.coulomb, c.coulomb, c.viscous, 1e-3, 2.0), false))
        }
        FrictionModel::Karnopp(k) => {
            Some((curve(k.breakaway, k.coulomb, k.viscous, 1e-3, 2.0), false))
        }
        FrictionModel::Stribeck(s) => Some((
            curve(
                s.breakaway,
                s.coulomb,
                s.viscous,
                s.stribeck_speed,
                s.exponent,
            ),
            true,
        )),
        FrictionModel::LuGre(l) => Some((
            curve(
                l.curve.breakaway,
                l.curve.coulomb,
                l.sigma2,
                l.curve.stribeck_speed,
                l.curve.exponent,
            ),
            true,
        )),
    }
}

struct Keys<'a> {
    c: &'a Context<'a>,
    table: &'static str,
}

impl Keys<'_> {
    fn key(&self, k: &str) -> String {
        format!("{}.{}.{k}", self.c.prefix, self.table)
    }

    /// `value` (file units) checked against `range` (model units, `to_model` per file unit).
    fn ranged(
        &self,
        k: &str,
        v: Option<f64>,
        to_model: f64,
        range: &Range,
        unit: &str,
    ) -> Result<Option<f64>, InputError> {
        match v {
            None => Ok(None),
            Some(v) => {
                ranges::check(&self.key(k), v, to_model, range, unit).map_err(bad)?;
                Ok(Some(v * to_model))
            }
        }
    }

    fn torque(&self, k: &str, v: Option<f64>) -> Result<Option<f64>, InputError> {
        let u = self.c.units;
        self.ranged(
            k,
            v,
            u.torque_in(1.0),
            &ranges::FRICTION_TORQUE,
            &unit_torque(u),
        )
    }

    fn per_speed(&self, k: &str, v: Option<f64>) -> Result<Option<f64>, InputError> {
        let u = self.c.units;
        let unit = if u.is_per_unit() {
            "p.u. torque per p.u. speed".to_string()
        } else {
            format!("{} per {}", u.torque_unit(), u.speed_unit())
        };
        self.ranged(k, v, u.torque_per_speed_in(1.0), &ranges::VISCOUS, &unit)
    }

    fn speed(&self, k: &str, v: Option<f64>, range: &Range) -> Result<Option<f64>, InputError> {
        let u = self.c.units;
        self.ranged(k, v, u.speed_in(1.0), range, &unit_speed(u))
    }

    fn position(&self, k: &str, v: Option<f64>) -> Result<Option<f64>, InputError> {
        let u = self.c.units;
        let range = Range {
            lo: 1e-12,
            hi: 1e3,
            why: "a band between 1e-12 and 1000 position units",
        };
        self.ranged(k, v, u.position_in(1.0), &range, &unit_position(u))
    }

    /// None of the `(key, given)` may be given: `key does not apply to {what} ({why})`.
    fn none_of(&self, keys: &[(&str, bool)], what: &str, why: &str) -> Result<(), InputError> {
        match keys.iter().find(|(_, given)| *given) {
            Some((key, _)) => Err(bad(format!(
                "{} does not apply to {what} ({why})",
                self.key(key)
            ))),
            None => Ok(()),
        }
    }

    /// `static >= coulomb` (both per-unit), worded in the file's torque unit.
    fn breakaway_not_below_coulomb(&self, ms: f64, mc: f64) -> Result<(), InputError> {
        if ms >= mc {
            return Ok(());
        }
        let tu = self.c.units.torque_in(1.0);
        Err(bad(format!(
            "{} must be >= the Coulomb torque {} {}, got {}",
            self.key("static"),
            num(mc / tu),
            unit_torque(self.c.units),
            num(ms / tu)
        )))
    }

    fn level(&self, v: Option<f64>) -> Result<f64, InputError> {
        Ok(self.ranged("level", v, 1.0, &LEVEL, "")?.unwrap_or(1.0))
    }

    fn source(&self, v: Option<&str>, default: SpeedSource) -> Result<SpeedSource, InputError> {
        Ok(match v {
            None => default,
            Some(s) => match choose(&self.key("source"), s, &["reference", "measured"])? {
                "measured" => SpeedSource::Measured,
                _ => SpeedSource::Reference,
            },
        })
    }
}

fn unit_torque(u: &Units) -> String {
    if u.is_per_unit() {
        "p.u. torque".into()
    } else {
        u.torque_unit().into()
    }
}

fn unit_speed(u: &Units) -> String {
    if u.is_per_unit() {
        "p.u. speed".into()
    } else {
        u.speed_unit().into()
    }
}

fn unit_position(u: &Units) -> String {
    if u.is_per_unit() {
        "p.u. position".into()
    } else {
        u.position_unit().into()
    }
}

const STRIBECK_SPEED: Range = ranges::STRIBECK_SPEED;
/// A speed band (zero-speed band, at-rest band): up to 10 times the rated speed.
const SPEED_BAND: Range = Range {
    lo: 0.0,
    hi: 10.0,
    why: "at most 10 times the rated speed",
};

fn friction_feedforward(
    c: &Context<'_>,
    r: &RawFrictionFeedforward,
) -> Result<FrictionFeedforwardSpec, InputError> {
    let k = Keys {
        c,
        table: "friction_feedforward",
    };
    let plant = plant_curve(c.friction);
    let default_model = match plant {
        Some((_, true)) => "stribeck",
        _ => "coulomb-viscous",
    };
    let model = choose(
        &k.key("model"),
        r.model.as_deref().unwrap_or(default_model),
        &["coulomb", "coulomb-viscous", "stribeck"],
    )?;
    let what = format!("friction_feedforward model \"{model}\"");
    if model != "stribeck" {
        k.none_of(
            &[
                ("static", r.static_.is_some()),
                ("stribeck_speed", r.stribeck_speed.is_some()),
                ("exponent", r.exponent.is_some()),
            ],
            &what,
            "only \"stribeck\" has a breakaway hump",
        )?;
    }
    if model == "coulomb" {
        not_for(&k.key("viscous"), &r.viscous, &what)?;
    }
    let level = k.level(r.level)?;
    let mc = k.torque("coulomb", r.coulomb)?;
    let ms = k.torque("static", r.static_)?;
    let kv = k.per_speed("viscous", r.viscous)?;
    let ws = k.speed("stribeck_speed", r.stribeck_speed, &STRIBECK_SPEED)?;
    let d = k.ranged("exponent", r.exponent, 1.0, &ranges::EXPONENT, "")?;
    let base = plant.map(|p| p.0);
    let need = |key: &str| {
        bad(format!(
            "{} is required: the plant has no friction model to take it from",
            k.key(key)
        ))
    };
    let mc = match (mc, base) {
        (Some(v), _) => v,
        (None, Some(b)) => b.coulomb,
        (None, None) => return Err(need("coulomb")),
    };
    let mut curve = FrictionCurveParams {
        coulomb: mc,
        breakaway: mc,
        viscous: 0.0,
        stribeck_speed: 1e-3,
        exponent: 2.0,
    };
    if model != "coulomb" {
        curve.viscous = kv.or(base.map(|b| b.viscous)).unwrap_or(0.0);
    }
    if model == "stribeck" {
        curve.breakaway = match (ms, base) {
            (Some(v), _) => v,
            (None, Some(b)) => b.breakaway,
            (None, None) => return Err(need("static")),
        };
        curve.stribeck_speed = match (ws, plant) {
            (Some(v), _) => v,
            (None, Some((b, true))) => b.stribeck_speed,
            _ => {
                return Err(bad(format!(
                    "{} is required for {what}: the plant's friction model has no Stribeck speed",
                    k.key("stribeck_speed")
                )));
            }
        };
        curve.exponent = d
            .or(plant.and_then(|(b, s)| s.then_some(b.exponent)))
            .unwrap_or(2.0);
        k.breakaway_not_below_coulomb(curve.breakaway, curve.coulomb)?;
    }
    curve.coulomb *= level;
    curve.breakaway *= level;
    curve.viscous *= level;
    let source = k.source(r.source.as_deref(), SpeedSource::Reference)?;
    // Default band: the measured speed's resolution (one encoder quantum per sample), so a
    // drive at rest with one count of chatter is not compensated with the full level.
    let default_band = match (source, c.quantum) {
        (SpeedSource::Measured, Some(q)) => c.drive.tb * q / c.drive.sample_time,
        _ => 0.0,
    };
    let zero_speed_band = k
        .speed("zero_speed_band", r.zero_speed_band, &SPEED_BAND)?
        .unwrap_or(default_band);
    Ok(FrictionFeedforwardSpec {
        curve,
        source,
        zero_speed_band,
        level,
    })
}

fn lugre(c: &Context<'_>, r: &RawLugreObserver) -> Result<LugreSpec, InputError> {
    let k = Keys {
        c,
        table: "lugre_observer",
    };
    let level = k.level(r.level)?;
    let plant = plant_curve(c.friction);
    let (plant_sigma0, plant_sigma1) = match c.friction {
        FrictionModel::LuGre(l) => (Some(l.sigma0), Some(l.sigma1)),
        _ => (None, None),
    };
    let need = |key: &str| {
        bad(format!(
            "{} is required: the plant has no friction model to take it from",
            k.key(key)
        ))
    };
    let base = plant.map(|p| p.0);
    let mc = k.torque("coulomb", r.coulomb)?;
    let mc = match (mc, base) {
        (Some(v), _) => v,
        (None, Some(b)) => b.coulomb,
        (None, None) => return Err(need("coulomb")),
    };
    if mc <= 0.0 {
        return Err(bad(format!(
            "{} must be > 0 (the LuGre level g(w) >= mC must be positive), got {}",
            k.key("coulomb"),
            num(mc / c.units.torque_in(1.0))
        )));
    }
    let ms = k
        .torque("static", r.static_)?
        .or(base.map(|b| b.breakaway))
        .unwrap_or(mc);
    k.breakaway_not_below_coulomb(ms, mc)?;
    let ws = k
        .speed("stribeck_speed", r.stribeck_speed, &STRIBECK_SPEED)?
        .or(plant.and_then(|(b, s)| s.then_some(b.stribeck_speed)));
    let ws = match ws {
        Some(v) => v,
        None if ms > mc => {
            return Err(bad(format!(
                "{} is required: the plant's friction model has no Stribeck speed",
                k.key("stribeck_speed")
            )));
        }
        None => 1e-3,
    };
    let d = k
        .ranged("exponent", r.exponent, 1.0, &ranges::EXPONENT, "")?
        .or(plant.and_then(|(b, s)| s.then_some(b.exponent)))
        .unwrap_or(2.0);
    let kps = c.units.torque_per_speed_in(1.0);
    let sigma_unit = if c.units.is_per_unit() {
        "p.u.".to_string()
    } else {
        format!("{} per {} s", c.units.torque_unit(), c.units.speed_unit())
    };
    let sigma0 = k
        .ranged("sigma0", r.sigma0, kps, &ranges::SIGMA0, &sigma_unit)?
        .or(plant_sigma0)
        .unwrap_or(LUGRE_SIGMA0);
    // Default sigma1: the plant's, or 2 sqrt(sigma0 TM) (critically damped pre-sliding), the
    // scenario format's LuGre default.
    let sigma1 = k
        .ranged("sigma1", r.sigma1, kps, &ranges::SIGMA1, &sigma_unit)?
        .or(plant_sigma1)
        .unwrap_or(2.0 * (sigma0 * c.drive.tm).sqrt());
    let sigma2 = k
        .per_speed("sigma2", r.sigma2)?
        .or(base.map(|b| b.viscous))
        .unwrap_or(0.0);
    Ok(LugreSpec {
        curve: FrictionCurveParams {
            coulomb: level * mc,
            breakaway: level * ms,
            viscous: level * sigma2,
            stribeck_speed: ws,
            exponent: d,
        },
        sigma0: level * sigma0,
        sigma1: level * sigma1,
        source: k.source(r.source.as_deref(), SpeedSource::Measured)?,
    })
}

fn reference_feedforward(
    c: &Context<'_>,
    r: &RawReferenceFeedforward,
) -> Result<ReferenceFeedforwardSpec, InputError> {
    let k = Keys {
        c,
        table: "reference_feedforward",
    };
    let speed = k.ranged("speed", r.speed, 1.0, &FEEDFORWARD_GAIN, "")?;
    let acceleration = k.ranged("acceleration", r.acceleration, 1.0, &FEEDFORWARD_GAIN, "")?;
    let speed_gain = match c.mode {
        LoopMode::Position => speed.unwrap_or(1.0),
        LoopMode::Speed => {
            if speed.is_some_and(|v| v != 0.0) {
                return Err(bad(format!(
                    "{} does not apply to speed mode (the reference is the speed; only \
                     acceleration feedforward applies)",
                    k.key("speed")
                )));
            }
            0.0
        }
    };
    Ok(ReferenceFeedforwardSpec {
        speed_gain,
        acceleration_gain: acceleration.unwrap_or(1.0),
    })
}

fn hunting(c: &Context<'_>, r: &RawHunting) -> Result<HuntingSpec, InputError> {
    let k = Keys {
        c,
        table: "hunting",
    };
    let measure = choose(
        &k.key("measure"),
        &r.measure,
        &["freeze", "dead-band", "knock"],
    )?;
    if c.mode != LoopMode::Position {
        return Err(bad(format!(
            "{} does not apply to speed mode (hunting at rest is a positioning problem)",
            k.key("measure")
        )));
    }
    let band = match (k.position("band", r.band)?, c.quantum) {
        (Some(b), _) => b,
        (None, Some(q)) => q,
        (None, None) => {
            return Err(bad(format!(
                "{} is required: the drive has no encoder quantum to take it from \
                 (drive.encoder_resolution)",
                k.key("band")
            )));
        }
    };
    let what = format!("hunting measure \"{measure}\"");
    if measure != "knock" {
        k.none_of(
            &[
                ("zone", r.zone.is_some()),
                ("static", r.static_.is_some()),
                ("coulomb", r.coulomb.is_some()),
                ("max_amplitude", r.max_amplitude.is_some()),
                ("max_pulse_samples", r.max_pulse_samples.is_some()),
                ("rest_time", r.rest_time.is_some()),
                ("rest_speed", r.rest_speed.is_some()),
            ],
            &what,
            "a knock setting",
        )?;
        return Ok(HuntingSpec::Freeze {
            band,
            dead_band: measure == "dead-band",
        });
    }
    let base = plant_curve(c.friction).map(|p| p.0);
    let mc = k.torque("coulomb", r.coulomb)?.or(base.map(|b| b.coulomb));
    let mc = match mc {
        Some(v) if v > 0.0 => v,
        _ => {
            return Err(bad(format!(
                "{} must be > 0 (the pulse is computed for the Coulomb friction; the plant \
                 gives none)",
                k.key("coulomb")
            )));
        }
    };
    let ms = k
        .torque("static", r.static_)?
        .or(base.map(|b| b.breakaway))
        .unwrap_or(mc);
    let tu = c.units.torque_in(1.0);
    let tunit = unit_torque(c.units);
    k.breakaway_not_below_coulomb(ms, mc)?;
    let limit = c.torque_limit.unwrap_or(f64::INFINITY);
    let max_amplitude = match k.torque("max_amplitude", r.max_amplitude)? {
        Some(v) => v,
        None => (KNOCK_AMPLITUDE_FACTOR * ms).min(limit),
    };
    if !(max_amplitude > ms && max_amplitude <= limit) {
        return Err(bad(format!(
            "{} must be in ({}, {}] {tunit} (above the breakaway torque, within the torque \
             limit), got {}",
            k.key("max_amplitude"),
            num(ms / tu),
            num(limit / tu),
            num(max_amplitude / tu)
        )));
    }
    let max_pulse_samples = r.max_pulse_samples.unwrap_or(KNOCK_PULSE_SAMPLES);
    if !(1..=MAX_KNOCK_SAMPLES).contains(&max_pulse_samples) {
        return Err(bad(format!(
            "{} must be in [1, {MAX_KNOCK_SAMPLES}] samples, got {max_pulse_samples}",
            k.key("max_pulse_samples")
        )));
    }
    let t = c.drive.sample_time;
    let rest_time = r.rest_time.unwrap_or(KNOCK_REST_TIME);
    let rest_range = Range {
        lo: t,
        hi: MAX_KNOCK_SAMPLES as f64 * t,
        why: "between one and 1000 sampling times",
    };
    ranges::check(&k.key("rest_time"), rest_time, 1.0, &rest_range, "s").map_err(bad)?;
    let rest_samples = ((rest_time / t).round() as u32).clamp(1, MAX_KNOCK_SAMPLES);
    let rest_speed = k
        .speed("rest_speed", r.rest_speed, &SPEED_BAND)?
        .unwrap_or(0.0);
    let pulse_reach = |p: f64| {
        let tau = max_pulse_samples as f64 * t;
        (p - mc) * p * tau * tau / (2.0 * c.drive.tm * c.drive.tb * mc)
    };
    // Default zone: what the longest, strongest pulse moves (beyond it one pulse cannot reach).
    let zone = k
        .position("zone", r.zone)?
        .unwrap_or_else(|| pulse_reach(max_amplitude).max(2.0 * band));
    if zone <= band {
        let pu = c.units.position_in(1.0);
        return Err(bad(format!(
            "{} must be > the band {} {}, got {}",
            k.key("zone"),
            num(band / pu),
            unit_position(c.units),
            num(zone / pu)
        )));
    }
    Ok(HuntingSpec::Knock(KnockSpec {
        band,
        zone,
        coulomb: mc,
        breakaway: ms,
        max_amplitude,
        max_pulse_samples,
        rest_samples,
        rest_speed,
    }))
}

fn dither(c: &Context<'_>, r: &RawDither) -> Result<DitherSpec, InputError> {
    let k = Keys { c, table: "dither" };
    let amplitude = k
        .ranged(
            "amplitude",
            Some(r.amplitude),
            c.units.torque_in(1.0),
            &ranges::FRICTION_TORQUE,
            &unit_torque(c.units),
        )?
        .unwrap_or(0.0);
    let t = c.drive.sample_time;
    let f = Range {
        lo: 1e-3 / t,
        hi: 0.5 / t,
        why: "a dither between 1e-3 of the sampling rate and the Nyquist frequency 1/(2T)",
    };
    ranges::check(&k.key("frequency"), r.frequency, 1.0, &f, "Hz").map_err(bad)?;
    let waveform = match r.waveform.as_deref() {
        None => DitherWaveform::Sine,
        Some(w) => match choose(&k.key("waveform"), w, &["sine", "square"])? {
            "square" => DitherWaveform::Square,
            _ => DitherWaveform::Sine,
        },
    };
    Ok(DitherSpec {
        amplitude,
        frequency: r.frequency,
        waveform,
    })
}

/// The validated compensation of one structure.
pub(super) fn compensation(
    c: &Context<'_>,
    r: &RawCompensation<'_>,
) -> Result<Compensation, InputError> {
    Ok(Compensation {
        friction_feedforward: r
            .friction_feedforward
            .map(|f| friction_feedforward(c, f))
            .transpose()?,
        lugre: r.lugre_observer.map(|l| lugre(c, l)).transpose()?,
        reference_feedforward: r
            .reference_feedforward
            .map(|f| reference_feedforward(c, f))
            .transpose()?,
        hunting: r.hunting.map(|h| hunting(c, h)).transpose()?,
        dither: r.dither.map(|d| dither(c, d)).transpose()?,
    })
}
