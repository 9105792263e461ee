//! The servo plant of MODEL.md: current-loop lag, inertia, position; load torque and cogging.

use crate::error::{ParamError, finite, positive};
use crate::signal::Signal;

/// Position-periodic disturbance torque (cogging, ripple):
/// `m_cog(a) = amplitude * sin(2 pi periods_per_unit a + phase)`.
///
/// It acts on the disturbance side, like the load: `TM dw/dt = m1 - mf - m2 - m_cog`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cogging {
    /// Amplitude, per-unit torque, finite.
    pub amplitude: f64,
    /// Periods per unit of position `a`, finite.
    pub periods_per_unit: f64,
    /// Phase in rad, finite.
    pub phase: f64,
}

impl Cogging {
    /// Cogging torque at position `a`.
    #[inline]
    pub fn torque(&self, a: f64) -> f64 {
        self.amplitude * (core::f64::consts::TAU * self.periods_per_unit * a + self.phase).sin()
    }
    /// `d m_cog / da`.
    #[inline]
    pub fn slope(&self, a: f64) -> f64 {
        let k = core::f64::consts::TAU * self.periods_per_unit;
        self.amplitude * k * (k * a + self.phase).cos()
    }
}

/// Plant parameters (continuous time):
///
/// ```text
/// Tei dm1/dt = u - m1            u = m1R held by the ZOH, clamped to +-torque_limit
/// TM  dw/dt  = m1 - mf - m2(t) - m_cog(a)
/// TB  da/dt  = w
/// ```
///
/// Defaults (the project's, not the paper's): `TM = 0.1 s`, `TB = 1 s`, `Tei = 0.5 ms`, no limit,
/// no load, no cogging.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    /// Mechanical time constant `TM` in s, `> 0`.
    pub tm: f64,
    /// Base time of position `TB` in s, `> 0`.
    pub tb: f64,
    /// Equivalent lag of the closed current loop `Tei` in s, `> 0`.
    pub tei: f64,
    /// Symmetric limit on the torque reference, applied before the ZOH: `|u| <= limit`, `> 0`.
    pub torque_limit: Option<f64>,
    /// Position-periodic disturbance.
    pub cogging: Option<Cogging>,
    /// Load torque `m2(t)`, per-unit.
    pub load: Signal,
}

impl Default for Plant {
    fn default() -> Self {
        Self {
            tm: 0.1,
            tb: 1.0,
            tei: 0.5e-3,
            torque_limit: None,
            cogging: None,
            load: Signal::Constant(0.0),
        }
    }
}

impl Plant {
    /// Checks every parameter once.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("plant.tm", self.tm)?;
        positive("plant.tb", self.tb)?;
        positive("plant.tei", self.tei)?;
        if let Some(l) = self.torque_limit {
            positive("plant.torque_limit", l)?;
        }
        if let Some(c) = &self.cogging {
            finite("plant.cogging.amplitude", c.amplitude)?;
            finite("plant.cogging.periods_per_unit", c.periods_per_unit)?;
            finite("plant.cogging.phase", c.phase)?;
        }
        self.load.validate("plant.load")?;
        Ok(())
    }

    /// The torque reference after the limit.
    #[inline]
    pub fn limit(&self, m1r: f64) -> f64 {
        match self.torque_limit {
            Some(l) => m1r.clamp(-l, l),
            None => m1r,
        }
    }

    /// Cogging torque at position `a` (0 without cogging).
    #[inline]
    pub fn cogging_torque(&self, a: f64) -> f64 {
        match &self.cogging {
            Some(c) => c.torque(a),
            None => 0.0,
        }
    }
}

/// Initial plant state (default: at rest, all zero, stuck if the friction model can stick).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InitialState {
    /// Motor torque `m1`, per-unit.
    pub torque: f64,
    /// Speed `w`, per-unit.
    pub speed: f64,
    /// Position `a`, per-unit.
    pub position: f64,
    /// LuGre bristle deflection `z` (ignored by static models).
    pub bristle: f64,
}

impl InitialState {
    /// Checks that every field is finite.
    pub fn validate(&self) -> Result<(), ParamError> {
        finite("initial.torque", self.torque)?;
        finite("initial.speed", self.speed)?;
        finite("initial.position", self.position)?;
        finite("initial.bristle", self.bristle)?;
        Ok(())
    }
}
