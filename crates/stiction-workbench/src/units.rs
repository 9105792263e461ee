//! Units of a scenario: per-unit (the model's own), or SI, rotary or linear. The engine and the
//! design always work in per-unit; a scenario written in SI is converted on the way in (by
//! [`crate::input`]) and its results on the way out (traces, metrics, design gains), with the one
//! table of bases below.
//!
//! Bases of an SI scenario (every quantity of the file is `base x per-unit value`):
//!
//! | quantity | base | rotary | linear |
//! |---|---|---|---|
//! | position | 1 position unit | rad or rev | m |
//! | speed | `rated_speed` | rad/s or rpm | m/s |
//! | torque / force | `rated_torque` / `rated_force` | N m | N |
//! | time | 1 s | s | s |
//!
//! Hence `TM = J wn / Mn` (`wn` the rated speed in rad/s; linear: `m vn / Fn`) and
//! `TB = 1 position unit / rated speed` in s (rotary in rev and rpm: `TB = 60 / n`). Compound
//! quantities follow: viscous friction in torque per speed unit (`kv = kv_SI wn / Mn`), LuGre's `z`
//! in speed unit times s (`sigma0`, `sigma1`, `sigma2` in torque per speed unit (per s for
//! `sigma0`), each times `wn / Mn`).

use std::f64::consts::TAU;

/// Which unit system a scenario is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UnitSystem {
    /// The model's per-unit quantities (MODEL.md); the default.
    #[default]
    PerUnit,
    /// SI, rotary: kg m^2, N m, positions in rad or rev, speeds in rad/s or rpm.
    Rotary {
        /// Position unit.
        position: RotaryPosition,
        /// Speed unit.
        speed: RotarySpeed,
    },
    /// SI, linear: kg, N, m, m/s.
    Linear,
}

/// Position unit of a rotary scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RotaryPosition {
    /// Radian.
    Rad,
    /// Revolution (`2 pi` rad).
    Rev,
}

/// Speed unit of a rotary scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RotarySpeed {
    /// Radian per second.
    RadPerSecond,
    /// Revolution per minute (`2 pi / 60` rad/s).
    Rpm,
}

/// The unit system with its bases: per-unit value `x` means `x * base` in the file's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// The unit system.
    pub system: UnitSystem,
    /// Speed base in the file's speed unit (`rated_speed`; 1 in per-unit).
    pub speed_base: f64,
    /// Torque (force) base in N m (N) (`rated_torque` / `rated_force`; 1 in per-unit).
    pub torque_base: f64,
}

impl Default for Units {
    fn default() -> Self {
        Self::PER_UNIT
    }
}

impl Units {
    /// Per-unit: every base 1.
    pub const PER_UNIT: Units = Units {
        system: UnitSystem::PerUnit,
        speed_base: 1.0,
        torque_base: 1.0,
    };

    /// `true` for the model's own per-unit quantities (then nothing is converted).
    pub fn is_per_unit(&self) -> bool {
        self.system == UnitSystem::PerUnit
    }

    /// Name of the position unit (`p.u.`, `rad`, `rev`, `m`).
    pub fn position_unit(&self) -> &'static str {
        match self.system {
            UnitSystem::PerUnit => "p.u.",
            UnitSystem::Rotary {
                position: RotaryPosition::Rad,
                ..
            } => "rad",
            UnitSystem::Rotary {
                position: RotaryPosition::Rev,
                ..
            } => "rev",
            UnitSystem::Linear => "m",
        }
    }

    /// Name of the speed unit (`p.u.`, `rad/s`, `rpm`, `m/s`).
    pub fn speed_unit(&self) -> &'static str {
        match self.system {
            UnitSystem::PerUnit => "p.u.",
            UnitSystem::Rotary {
                speed: RotarySpeed::RadPerSecond,
                ..
            } => "rad/s",
            UnitSystem::Rotary {
                speed: RotarySpeed::Rpm,
                ..
            } => "rpm",
            UnitSystem::Linear => "m/s",
        }
    }

    /// Name of the torque (force) unit (`p.u.`, `N m`, `N`).
    pub fn torque_unit(&self) -> &'static str {
        match self.system {
            UnitSystem::PerUnit => "p.u.",
            UnitSystem::Rotary { .. } => "N m",
            UnitSystem::Linear => "N",
        }
    }

    /// One position unit in rad (rotary) or m (linear); 1 in per-unit.
    pub fn position_unit_si(&self) -> f64 {
        match self.system {
            UnitSystem::Rotary {
                position: RotaryPosition::Rev,
                ..
            } => TAU,
            _ => 1.0,
        }
    }

    /// One speed unit in rad/s (rotary) or m/s (linear); 1 in per-unit.
    pub fn speed_unit_si(&self) -> f64 {
        match self.system {
            UnitSystem::Rotary {
                speed: RotarySpeed::Rpm,
                ..
            } => TAU / 60.0,
            _ => 1.0,
        }
    }

    /// `TB = 1 position unit / rated speed` in s.
    pub fn tb(&self) -> f64 {
        self.position_unit_si() / (self.speed_base * self.speed_unit_si())
    }

    /// `TM = J wn / Mn` from the inertia (kg m^2) or mass (kg).
    pub fn tm(&self, inertia: f64) -> f64 {
        inertia * self.speed_base * self.speed_unit_si() / self.torque_base
    }

    /// Positions: per-unit value of a file value (the position base is one position unit).
    pub fn position_in(&self, v: f64) -> f64 {
        v
    }

    /// Speeds: per-unit value of a file value.
    pub fn speed_in(&self, v: f64) -> f64 {
        v / self.speed_base
    }

    /// Torques: per-unit value of a file value.
    pub fn torque_in(&self, v: f64) -> f64 {
        v / self.torque_base
    }

    /// Torque per speed (viscous friction, LuGre's coefficients): per-unit value of a file value.
    pub fn torque_per_speed_in(&self, v: f64) -> f64 {
        v * self.speed_base / self.torque_base
    }

    /// Factor from per-unit speed to the file's speed unit.
    pub fn speed_out(&self) -> f64 {
        self.speed_base
    }

    /// Factor from per-unit torque to the file's torque unit.
    pub fn torque_out(&self) -> f64 {
        self.torque_base
    }

    /// Factor from per-unit torque per per-unit speed (`Kw`) to the file's torque per speed unit.
    pub fn torque_per_speed_out(&self) -> f64 {
        self.torque_base / self.speed_base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotary_rev_rpm_is_the_revolution_base_form() {
        // 3000 rpm, 1 N m, J = 1e-3 kg m^2: wn = 100 pi rad/s, TM = J wn / Mn, TB = 60/n.
        let u = Units {
            system: UnitSystem::Rotary {
                position: RotaryPosition::Rev,
                speed: RotarySpeed::Rpm,
            },
            speed_base: 3000.0,
            torque_base: 1.0,
        };
        assert!((u.tb() - 0.02).abs() < 1e-16);
        assert!((u.tm(1e-3) - 1e-3 * 100.0 * std::f64::consts::PI).abs() < 1e-15);
        // rad and rad/s: TB = 1 rad / wn.
        let u = Units {
            system: UnitSystem::Rotary {
                position: RotaryPosition::Rad,
                speed: RotarySpeed::RadPerSecond,
            },
            speed_base: 200.0,
            torque_base: 2.0,
        };
        assert_eq!(u.tb(), 1.0 / 200.0);
        assert_eq!(u.tm(0.01), 0.01 * 200.0 / 2.0);
        assert_eq!(u.torque_per_speed_in(0.5), 0.5 * 200.0 / 2.0);
    }
}
