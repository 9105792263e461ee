//! The plausibility pass: every numeric key of a scenario file against its range
//! ([`crate::ranges`]), after the file has been converted and its hard constraints (finite, sign,
//! `static >= coulomb`, ...) checked. Values are checked in the model's units (an SI value divided
//! by its base); messages give the range in the file's unit and the value as written.

use stiction_design::LoopMode;
use stiction_sim::Signal;

use super::{InputError, RawScenario, RawSignal, bad};
use crate::ranges::{self, Range};
use crate::scenario::Scenario;
use crate::units::UnitSystem;

/// The unscaled table rows of the reference and the load (as written in their files) where they
/// differ from the scenario's (an SI file); `None`: the scenario's own rows.
pub(super) struct FileTables<'a> {
    pub reference: Option<&'a [(f64, f64)]>,
    pub load: Option<&'a [(f64, f64)]>,
}

/// How a signal's keys are ranged: its values, the factor to the model's units, their unit, and
/// whether it is a position profile (whose rates are speeds and accelerations of the drive).
struct Class {
    values: Range,
    to_range: f64,
    unit: String,
    position: bool,
    load: bool,
}

fn opt(key: &str, v: Option<f64>, to_range: f64, r: &Range, unit: &str) -> Result<(), InputError> {
    match v {
        Some(v) => ranges::check(key, v, to_range, r, unit).map_err(bad),
        None => Ok(()),
    }
}

struct Pass<'a> {
    sc: &'a Scenario,
    t: f64,
    tb: f64,
    tm: f64,
    duration: f64,
}

impl Pass<'_> {
    fn signal(
        &self,
        prefix: &str,
        r: &RawSignal,
        class: &Class,
        table: Option<&[(f64, f64)]>,
    ) -> Result<(), InputError> {
        let k = |key: &str| format!("{prefix}.{key}");
        let (f, u) = (class.to_range, class.unit.as_str());
        for (key, v) in [
            ("value", r.value),
            ("amplitude", r.amplitude),
            ("offset", r.offset),
            ("distance", r.distance),
        ] {
            opt(&k(key), v, f, &class.values, u)?;
        }
        opt(
            &k("start"),
            r.start,
            1.0,
            &ranges::start(self.duration),
            "s",
        )?;
        opt(
            &k("slope"),
            r.slope,
            f,
            &ranges::slope(&class.values, self.duration),
            &format!("{u}/s"),
        )?;
        opt(
            &k("frequency"),
            r.frequency,
            1.0,
            &ranges::frequency(self.t, class.load),
            "Hz",
        )?;
        opt(&k("phase"), r.phase, 1.0, &ranges::PHASE, "rad")?;
        let (speed, acceleration) = if class.position {
            (
                ranges::profile_speed(self.tb),
                ranges::profile_acceleration(self.tb, self.tm),
            )
        } else {
            (
                ranges::rate(&class.values, self.t),
                ranges::rate_of_rate(&class.values, self.t),
            )
        };
        opt(&k("max_speed"), r.max_speed, f, &speed, &format!("{u}/s"))?;
        opt(
            &k("acceleration"),
            r.acceleration,
            f,
            &acceleration,
            &format!("{u}/s^2"),
        )?;
        if let Some(rows) = table {
            let file = r.file.as_deref().unwrap_or_default();
            for (i, &(time, value)) in rows.iter().enumerate() {
                let row = format!("{} ({file} row {})", k("file"), i + 1);
                ranges::check(&format!("{row}: time"), time, 1.0, &ranges::TABLE_TIME, "s")
                    .map_err(bad)?;
                ranges::check(&format!("{row}: value"), value, f, &class.values, u).map_err(bad)?;
            }
        }
        Ok(())
    }
}

/// The rows of a table signal.
fn rows(s: &Signal) -> Option<&[(f64, f64)]> {
    match s {
        Signal::Table(r) => Some(r.as_slice()),
        _ => None,
    }
}

/// Checks every numeric key of `raw` against its range; `sc` is its converted scenario (the
/// drive's `T`, `TB`, `TM`, the units, each structure's output gain).
pub(super) fn check(
    raw: &RawScenario,
    sc: &Scenario,
    tables: &FileTables<'_>,
) -> Result<(), InputError> {
    let u = &sc.units;
    let per_unit = u.is_per_unit();
    let p = Pass {
        sc,
        t: sc.engine.sample_time,
        tb: sc.plant.tb,
        tm: sc.plant.tm,
        duration: sc.duration,
    };
    let (kt, kw, kps) = (
        u.torque_in(1.0),
        u.speed_in(1.0),
        u.torque_per_speed_in(1.0),
    );
    let (torque, speed, position) = if per_unit {
        ("p.u. torque", "p.u. speed", "p.u. position")
    } else {
        (u.torque_unit(), u.speed_unit(), u.position_unit())
    };
    let per_speed = if per_unit {
        "p.u.".to_string()
    } else {
        format!("{torque} per {speed}")
    };
    let d = &raw.drive;

    // [drive]: T and Tei, then TM and TB (as written, or set by the physical keys).
    opt(
        "drive.sample_time",
        d.sample_time,
        1.0,
        &ranges::SAMPLE_TIME,
        "s",
    )?;
    opt("drive.tei", d.tei, 1.0, &ranges::TEI, "s")?;
    opt("drive.tm", d.tm, 1.0, &ranges::TM, "s")?;
    opt("drive.tb", d.tb, 1.0, &ranges::TB, "s")?;
    let linear = u.system == UnitSystem::Linear;
    let (base_key, base, base_unit) = if linear {
        ("drive.rated_force", d.rated_force, "N")
    } else {
        ("drive.rated_torque", d.rated_torque, "N m")
    };
    opt(base_key, base, 1.0, &ranges::RATED_TORQUE, base_unit)?;
    if let Some(n) = d.rated_speed {
        let unit = if per_unit { "rpm" } else { speed };
        // TB = c / n: n's range is c over TB's.
        let c = p.tb * n;
        let range = Range {
            lo: c / ranges::TB.hi,
            hi: c / ranges::TB.lo,
            why: ranges::TB.why,
        };
        ranges::check_why(
            "drive.rated_speed",
            n,
            1.0,
            &range,
            &format!(
                "it sets TB = one position unit over the rated speed, {} s here; {}",
                crate::message::num(p.tb),
                ranges::TB.why
            ),
            unit,
        )
        .map_err(bad)?;
    }
    let (mass_key, mass, mass_unit, tm_rule) = if linear {
        ("drive.mass", d.mass, "kg", "TM = m vn / Fn")
    } else {
        ("drive.inertia", d.inertia, "kg m^2", "TM = J wn / Mn")
    };
    if let Some(j) = mass {
        ranges::check_why(
            mass_key,
            j,
            p.tm / j,
            &ranges::TM,
            &format!(
                "it sets {tm_rule}, {} s here; {}",
                crate::message::num(p.tm),
                ranges::TM.why
            ),
            mass_unit,
        )
        .map_err(bad)?;
    }
    let limit_key = if linear {
        ("drive.force_limit", d.force_limit)
    } else {
        ("drive.torque_limit", d.torque_limit)
    };
    opt(limit_key.0, limit_key.1, kt, &ranges::TORQUE_LIMIT, torque)?;
    if let Some(mn) = d.rated_torque.filter(|_| per_unit) {
        opt(
            "drive.peak_torque",
            d.peak_torque,
            1.0 / mn,
            &ranges::TORQUE_LIMIT,
            "N m",
        )?;
    }
    opt(
        "drive.encoder_resolution",
        d.encoder_resolution.filter(|q| *q != 0.0),
        1.0,
        &ranges::ENCODER_QUANTUM,
        position,
    )?;
    opt(
        "drive.encoder_counts",
        d.encoder_counts,
        1.0,
        &ranges::ENCODER_COUNTS,
        "counts per revolution",
    )?;
    opt("drive.noise", d.noise, 1.0, &ranges::NOISE, position)?;
    opt("drive.tm_error", d.tm_error, 1.0, &ranges::TM_ERROR, "")?;

    // [friction]
    if let Some(f) = &raw.friction {
        opt(
            "friction.static",
            f.static_,
            kt,
            &ranges::FRICTION_TORQUE,
            torque,
        )?;
        opt(
            "friction.coulomb",
            f.coulomb,
            kt,
            &ranges::FRICTION_TORQUE,
            torque,
        )?;
        opt(
            "friction.viscous",
            f.viscous,
            kps,
            &ranges::VISCOUS,
            &per_speed,
        )?;
        opt(
            "friction.stribeck_speed",
            f.stribeck_speed,
            kw,
            &ranges::STRIBECK_SPEED,
            speed,
        )?;
        opt("friction.exponent", f.exponent, 1.0, &ranges::EXPONENT, "")?;
        let sigma0_unit = if per_unit {
            "p.u.".to_string()
        } else {
            format!("{per_speed} s")
        };
        let sigma1_unit = if per_unit {
            "p.u.".to_string()
        } else {
            format!("{torque} s per {speed}")
        };
        opt(
            "friction.sigma0",
            f.sigma0,
            kps,
            &ranges::SIGMA0,
            &sigma0_unit,
        )?;
        opt(
            "friction.sigma1",
            f.sigma1,
            kps,
            &ranges::SIGMA1,
            &sigma1_unit,
        )?;
        opt(
            "friction.sigma2",
            f.sigma2,
            kps,
            &ranges::VISCOUS,
            &per_speed,
        )?;
    }

    // [cogging]
    if let Some(c) = &raw.cogging {
        ranges::check(
            "cogging.amplitude",
            c.amplitude,
            kt,
            &ranges::TORQUE,
            torque,
        )
        .map_err(bad)?;
        ranges::check(
            "cogging.periods",
            c.periods,
            1.0,
            &ranges::cogging_periods(p.tb, p.t),
            &format!("per {position}"),
        )
        .map_err(bad)?;
        opt("cogging.phase", c.phase, 1.0, &ranges::PHASE, "rad")?;
    }

    // [reference], [load]
    let position_class = Class {
        values: ranges::position(p.duration, p.tb),
        to_range: 1.0,
        unit: position.to_string(),
        position: true,
        load: false,
    };
    let trapezoid = raw.reference.shape.as_deref() == Some("trapezoid");
    let reference = match sc.mode {
        LoopMode::Position => position_class,
        // A speed-mode trapezoid is written as its position profile.
        LoopMode::Speed if trapezoid => position_class,
        LoopMode::Speed => Class {
            values: ranges::SPEED,
            to_range: kw,
            unit: speed.to_string(),
            position: false,
            load: false,
        },
    };
    p.signal(
        "reference",
        &raw.reference,
        &reference,
        tables.reference.or(rows(&sc.reference)),
    )?;
    if let Some(l) = &raw.load {
        let class = Class {
            values: ranges::TORQUE,
            to_range: kt,
            unit: torque.to_string(),
            position: false,
            load: true,
        };
        p.signal("load", l, &class, tables.load.or(rows(&sc.plant.load)))?;
    }

    // [metrics]
    if let Some(m) = &raw.metrics {
        opt(
            "metrics.stick_speed",
            m.stick_speed,
            kw,
            &ranges::STICK_SPEED,
            speed,
        )?;
    }

    // [[structure]]
    for (i, (s, spec)) in raw.listed().iter().zip(&p.sc.structures).enumerate() {
        let k = |key: &str| format!("structure[{}].{key}", i + 1);
        let g = spec.request.output_gain.unwrap_or(1.0);
        for (key, v) in [("te", s.te), ("tf", s.tf), ("teo", s.teo)] {
            opt(&k(key), v, 1.0, &ranges::TIME_CONSTANT, "s")?;
        }
        opt(&k("km"), s.km, 1.0, &ranges::KM, "")?;
        for (key, v) in [("d2", s.d2), ("d3", s.d3), ("d4", s.d4)] {
            opt(&k(key), v, 1.0, &ranges::DAMPING_RATIO, "")?;
        }
        opt(
            &k("min_damping"),
            s.min_damping,
            1.0,
            &ranges::MIN_DAMPING,
            "",
        )?;
        opt(
            &k("torque_noise_budget"),
            s.torque_noise_budget,
            kt,
            &ranges::TORQUE_NOISE_BUDGET,
            &format!("{torque} rms"),
        )?;
        let gain_unit = if per_unit {
            "p.u. torque per controller unit".to_string()
        } else {
            format!("{torque} per controller unit")
        };
        opt(
            &k("output_gain"),
            s.output_gain,
            kt,
            &ranges::OUTPUT_GAIN,
            &gain_unit,
        )?;
        opt(
            &k("output_limit"),
            s.output_limit,
            g,
            &ranges::TORQUE_LIMIT,
            "controller units",
        )?;
        // Explicit gains in the file's units: in SI, `kw` per speed unit, `ti` with `1/ti` per
        // speed unit per s, `ka` in 1/s; ranged as torque gains (times the output gain).
        let (ka_k, w_k) = if per_unit {
            (1.0, 1.0)
        } else {
            (u.tb(), u.speed_base)
        };
        let (ti_unit, kw_unit, ka_unit) = if per_unit {
            (
                "s".to_string(),
                "controller units per p.u. speed".to_string(),
                "p.u. speed per p.u. position",
            )
        } else {
            (
                format!("{speed} s per controller unit"),
                format!("controller units per {speed}"),
                "1/s",
            )
        };
        opt(
            &k("ti"),
            s.ti,
            1.0 / (w_k * g),
            &ranges::ti(p.tm, p.t),
            &ti_unit,
        )?;
        opt(&k("kw"), s.kw, w_k * g, &ranges::kw(p.tm, p.t), &kw_unit)?;
        opt(&k("ka"), s.ka, ka_k, &ranges::ka(p.tb, p.t), ka_unit)?;
        for (j, c) in s.speed_filter.iter().flatten().enumerate() {
            ranges::check(
                &format!("{}[{j}]", k("speed_filter")),
                *c,
                1.0,
                &ranges::FIR_COEFFICIENT,
                "",
            )
            .map_err(bad)?;
        }
        if let Some(sig) = &s.injected {
            let class = Class {
                values: ranges::injected(g),
                to_range: 1.0,
                unit: "controller units".to_string(),
                position: false,
                load: false,
            };
            let table = spec.injected.as_ref().and_then(rows);
            p.signal(&k("injected"), sig, &class, table)?;
        }
    }
    Ok(())
}
