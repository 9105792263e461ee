//! A scenario in words for people (reports, tables, a sweep's summary): one number format of 3
//! significant digits, the friction model with its parameters, the drive and the test in one
//! line. Every front end uses these, so the same scenario reads the same everywhere.

use std::fmt::Write as _;

use stiction_sim::FrictionModel;

use crate::export::mode_name;
use crate::scenario::Scenario;

/// A number to 3 significant digits, one rule for every table and text: integers below 1e6 as
/// they are (counts), `[0.01, 999.5)` in fixed notation with the decimals that give 3 significant
/// digits (`0.0440`, `1.23`, `123`), anything else as `1.23e-5`, `1.23e4`.
pub fn sig3(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if x.fract() == 0.0 && x.abs() < 1e6 {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-2..999.5).contains(&a) {
        // The rounded value decides the decimals: 9.996 has 3 significant digits as 10.0.
        let e = a.log10().floor() as i32;
        let mut decimals = (2 - e).max(0) as usize;
        let rounded: f64 = format!("{a:.decimals$}").parse().unwrap_or(a);
        if rounded >= 10f64.powi(e + 1) {
            decimals = decimals.saturating_sub(1);
        }
        return format!("{x:.decimals$}");
    }
    format!("{x:.2e}")
}

/// The friction model in words with its parameters.
pub fn friction_text(f: &FrictionModel) -> String {
    let g = sig3;
    match f {
        FrictionModel::None => "none".into(),
        FrictionModel::CoulombViscous(c) => {
            format!(
                "Coulomb + viscous, mC = {}, kv = {}",
                g(c.coulomb),
                g(c.viscous)
            )
        }
        FrictionModel::Karnopp(k) => format!(
            "Karnopp static + Coulomb + viscous, mS = {}, mC = {}, kv = {}",
            g(k.breakaway),
            g(k.coulomb),
            g(k.viscous)
        ),
        FrictionModel::Stribeck(c) => format!(
            "Stribeck, mS = {}, mC = {}, kv = {}, wS = {}, exponent {}",
            g(c.breakaway),
            g(c.coulomb),
            g(c.viscous),
            g(c.stribeck_speed),
            g(c.exponent)
        ),
        FrictionModel::LuGre(l) => format!(
            "LuGre, sigma0 = {}, sigma1 = {}, sigma2 = {}, mS = {}, mC = {}, wS = {}, exponent {}",
            g(l.sigma0),
            g(l.sigma1),
            g(l.sigma2),
            g(l.curve.breakaway),
            g(l.curve.coulomb),
            g(l.curve.stribeck_speed),
            g(l.curve.exponent)
        ),
    }
}

/// One line on the drive and the test.
pub fn setup_text(sc: &Scenario) -> String {
    let g = sig3;
    let mut t = format!(
        "{} mode, {} s; TM = {} s (design TM = {} s), TB = {} s, Tei = {} s, T = {} s",
        mode_name(sc),
        g(sc.duration),
        g(sc.plant.tm),
        g(sc.design_tm),
        g(sc.plant.tb),
        g(sc.plant.tei),
        g(sc.engine.sample_time)
    );
    if let Some(l) = sc.plant.torque_limit {
        let _ = write!(t, ", torque limit {}", g(l));
    }
    if let Some(q) = sc.engine.encoder_quantum {
        let _ = write!(t, ", encoder quantum {}", g(q));
    }
    if let Some(n) = sc.engine.noise {
        let _ = write!(t, ", position noise {} (seed {})", g(n.std_dev), n.seed);
    }
    if let Some(c) = sc.plant.cogging {
        let _ = write!(
            t,
            ", cogging {} x sin(2 pi {} a + {})",
            g(c.amplitude),
            g(c.periods_per_unit),
            g(c.phase)
        );
    }
    let _ = write!(t, "; friction: {}.", friction_text(&sc.friction));
    let u = &sc.units;
    if !u.is_per_unit() {
        let _ = write!(
            t,
            " These are the per-unit model's values; results are in {} (position), {} (speed) \
             and {} (torque), with the bases rated speed {} {} and rated torque {} {}.",
            u.position_unit(),
            u.speed_unit(),
            u.torque_unit(),
            g(u.speed_base),
            u.speed_unit(),
            g(u.torque_base),
            u.torque_unit()
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::sig3;

    #[test]
    fn three_significant_digits_in_one_rule() {
        for (x, want) in [
            (0.0, "0"),
            (56.0, "56"),
            (0.044, "0.0440"),
            (0.0123456, "0.0123"),
            (0.123456, "0.123"),
            (1.23456, "1.23"),
            (12.3456, "12.3"),
            (123.456, "123"),
            (1234.56, "1.23e3"),
            (999.6, "1.00e3"),
            (9.996, "10.0"),
            (0.09996, "0.100"),
            (-0.5, "-0.500"),
            (0.0012345, "1.23e-3"),
            (12345.6, "1.23e4"),
            (0.09999689416376312, "0.100"),
        ] {
            assert_eq!(sig3(x), want, "{x}");
        }
    }
}
