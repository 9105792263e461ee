//! An identified drive in the record's units (SI): what `stiction identify` writes as
//! `model.toml` and replays. The same parameters give the model file's text
//! ([`IdentifiedModel::to_toml`]) and the per-unit [`DriveModel`] ([`IdentifiedModel::drive_model`]);
//! a test checks that reading the text back gives the same model.

use std::fmt::Write as _;

use stiction_sim::friction::{CoulombViscous, LuGre, Stribeck};
use stiction_sim::{FrictionModel, Plant, Signal};

use crate::model::DriveModel;
use crate::units::{UnitSystem, Units};

/// Friction of an identified drive, record units (force or torque; speed unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IdentifiedFriction {
    /// `F = sign(v) coulomb + viscous v`, stuck while the net force is within `coulomb`.
    Coulomb {
        /// Coulomb level.
        coulomb: f64,
        /// Viscous coefficient, force per speed unit.
        viscous: f64,
    },
    /// The Stribeck curve `sign(v) (Fc + (Fs - Fc) exp(-|v/vs|^d)) + Fv v`.
    Stribeck {
        /// Static level `Fs >= Fc`.
        static_level: f64,
        /// Coulomb level `Fc`.
        coulomb: f64,
        /// Viscous `Fv`.
        viscous: f64,
        /// Stribeck speed `vs > 0`, speed unit.
        stribeck_speed: f64,
        /// Exponent `d > 0`.
        exponent: f64,
    },
    /// LuGre with the Stribeck curve above (its viscous part is `sigma2`).
    LuGre {
        /// Static level.
        static_level: f64,
        /// Coulomb level.
        coulomb: f64,
        /// Stribeck speed, speed unit.
        stribeck_speed: f64,
        /// Exponent.
        exponent: f64,
        /// Bristle stiffness, force per position unit.
        sigma0: f64,
        /// Bristle damping, force per speed unit.
        sigma1: f64,
        /// Viscous, force per speed unit.
        sigma2: f64,
    },
}

/// An identified drive, in the record's units.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifiedModel {
    /// Name written into the file.
    pub name: String,
    /// What the model was identified from (written as the file's description).
    pub description: String,
    /// Rotary or linear, with its units.
    pub system: UnitSystem,
    /// Inertia (kg m^2) or mass (kg).
    pub inertia: f64,
    /// Friction.
    pub friction: IdentifiedFriction,
    /// Constant offset force (gravity, measurement offset), written as a constant load.
    pub offset: f64,
    /// Speed base `rated_speed` of the file, speed unit.
    pub rated_speed: f64,
    /// Force base `rated_force` (`rated_torque`).
    pub rated_torque: f64,
    /// Current-loop lag `Tei`, s.
    pub tei: f64,
    /// Sampling time of the drive's controller, s.
    pub sample_time: f64,
    /// Encoder quantum, position unit.
    pub encoder_resolution: Option<f64>,
    /// Extra comment lines written at the top of the file (without `#`).
    pub notes: Vec<String>,
}

fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// An f64 as TOML writes it (the shortest text that reads back to the same value).
fn toml_num(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

impl IdentifiedModel {
    /// The units of the model file: the system with its bases.
    pub fn units(&self) -> Units {
        Units {
            system: self.system,
            speed_base: self.rated_speed,
            torque_base: self.rated_torque,
        }
    }

    /// The per-unit drive model these parameters describe.
    pub fn drive_model(&self) -> DriveModel {
        let u = self.units();
        let t = |v: f64| u.torque_in(v);
        let ps = |v: f64| u.torque_per_speed_in(v);
        let friction = match self.friction {
            IdentifiedFriction::Coulomb { coulomb, viscous } => {
                FrictionModel::CoulombViscous(CoulombViscous {
                    coulomb: t(coulomb),
                    viscous: ps(viscous),
                })
            }
            IdentifiedFriction::Stribeck {
                static_level,
                coulomb,
                viscous,
                stribeck_speed,
                exponent,
            } => FrictionModel::Stribeck(Stribeck {
                breakaway: t(static_level),
                coulomb: t(coulomb),
                viscous: ps(viscous),
                stribeck_speed: u.speed_in(stribeck_speed),
                exponent,
            }),
            IdentifiedFriction::LuGre {
                static_level,
                coulomb,
                stribeck_speed,
                exponent,
                sigma0,
                sigma1,
                sigma2,
            } => FrictionModel::LuGre(LuGre {
                sigma0: ps(sigma0),
                sigma1: ps(sigma1),
                curve: Stribeck {
                    breakaway: t(static_level),
                    coulomb: t(coulomb),
                    viscous: 0.0,
                    stribeck_speed: u.speed_in(stribeck_speed),
                    exponent,
                },
                sigma2: ps(sigma2),
            }),
        };
        DriveModel {
            name: self.name.clone(),
            units: u,
            plant: Plant {
                tm: u.tm(self.inertia),
                tb: u.tb(),
                tei: self.tei,
                torque_limit: None,
                cogging: None,
                load: Signal::Constant(t(self.offset)),
            },
            friction,
            encoder_quantum: self.encoder_resolution.map(|q| u.position_in(q)),
            noise: None,
            computation_delay: false,
        }
    }

    /// The model file: `[units]`, `[drive]`, `[friction]` and, for a non-zero offset, a constant
    /// `[load]`; usable as a scenario's `model = "..."` and by `stiction replay --model`.
    pub fn to_toml(&self) -> String {
        let linear = self.system == UnitSystem::Linear;
        let u = self.units();
        let mut s = String::new();
        for n in &self.notes {
            let _ = writeln!(s, "# {n}");
        }
        let _ = writeln!(s, "name = {}", toml_string(&self.name));
        let _ = writeln!(s, "description = {}", toml_string(&self.description));
        let _ = writeln!(s, "\n[units]");
        match self.system {
            UnitSystem::Linear => {
                let _ = writeln!(s, "system = \"linear\"");
            }
            _ => {
                let _ = writeln!(s, "system = \"rotary\"");
                let _ = writeln!(s, "position = \"{}\"", u.position_unit());
                let _ = writeln!(s, "speed = \"{}\"", u.speed_unit());
            }
        }
        let _ = writeln!(s, "\n[drive]");
        let (inertia, torque) = if linear {
            ("mass", "rated_force")
        } else {
            ("inertia", "rated_torque")
        };
        let _ = writeln!(
            s,
            "{inertia} = {}{}",
            toml_num(self.inertia),
            if linear { "  # kg" } else { "  # kg m^2" }
        );
        let _ = writeln!(
            s,
            "rated_speed = {}  # {} (speed base)",
            toml_num(self.rated_speed),
            u.speed_unit()
        );
        let _ = writeln!(
            s,
            "{torque} = {}  # {} (force base)",
            toml_num(self.rated_torque),
            u.torque_unit()
        );
        let _ = writeln!(s, "tei = {}  # s", toml_num(self.tei));
        let _ = writeln!(s, "sample_time = {}  # s", toml_num(self.sample_time));
        if let Some(q) = self.encoder_resolution {
            let _ = writeln!(
                s,
                "encoder_resolution = {}  # {}",
                toml_num(q),
                u.position_unit()
            );
        }
        let _ = writeln!(s, "\n[friction]");
        let fu = u.torque_unit();
        let su = u.speed_unit();
        let pu = format!("{fu} per {su}");
        // (key, value, unit comment) in the order of the file.
        let keys: Vec<(&str, f64, String)> = match self.friction {
            IdentifiedFriction::Coulomb { coulomb, viscous } => vec![
                ("coulomb", coulomb, fu.to_string()),
                ("viscous", viscous, pu.clone()),
            ],
            IdentifiedFriction::Stribeck {
                static_level,
                coulomb,
                viscous,
                stribeck_speed,
                exponent,
            } => vec![
                ("static", static_level, fu.to_string()),
                ("coulomb", coulomb, fu.to_string()),
                ("viscous", viscous, pu.clone()),
                ("stribeck_speed", stribeck_speed, su.to_string()),
                ("exponent", exponent, String::new()),
            ],
            IdentifiedFriction::LuGre {
                static_level,
                coulomb,
                stribeck_speed,
                exponent,
                sigma0,
                sigma1,
                sigma2,
            } => vec![
                ("static", static_level, fu.to_string()),
                ("coulomb", coulomb, fu.to_string()),
                ("stribeck_speed", stribeck_speed, su.to_string()),
                ("exponent", exponent, String::new()),
                ("sigma0", sigma0, format!("{fu} per ({su} s)")),
                ("sigma1", sigma1, pu.clone()),
                ("sigma2", sigma2, pu.clone()),
            ],
        };
        let model = match self.friction {
            IdentifiedFriction::Coulomb { .. } => "coulomb",
            IdentifiedFriction::Stribeck { .. } => "stribeck",
            IdentifiedFriction::LuGre { .. } => "lugre",
        };
        let _ = writeln!(s, "model = \"{model}\"");
        for (key, v, unit) in keys {
            let _ = if unit.is_empty() {
                writeln!(s, "{key} = {}", toml_num(v))
            } else {
                writeln!(s, "{key} = {}  # {unit}", toml_num(v))
            };
        }
        if self.offset != 0.0 {
            let _ = writeln!(
                s,
                "\n# The constant offset force (gravity or a measurement offset), as a load."
            );
            let _ = writeln!(s, "[load]\nshape = \"constant\"");
            let _ = writeln!(s, "value = {}  # {fu}", toml_num(self.offset));
        }
        s
    }
}
