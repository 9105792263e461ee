//! The damping optimum (double ratios optimum), eq. (7), and Table I.

use crate::error::{DesignError, positive};

/// Which loop the cascade closes: the speed loop only, or the position loop around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LoopMode {
    /// Reference is the speed `wR`; the P position controller is absent.
    Speed,
    /// Reference is the position `aR`; `wR = Ka (aR - am)`.
    Position,
}

/// Characteristic ratios of the damping optimum,
/// `A(s) = 1 + Te s + D2 Te^2 s^2 + D3 D2^2 Te^3 s^3 + D4 D3^2 D2^3 Te^4 s^4`
/// (`D_i = a_i a_{i-2} / a_{i-1}^2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampingOptimum {
    /// `D2` (dimensionless, > 0). 0.5 is the "optimum"; 0.38 makes the 4th-order loop critically damped.
    pub d2: f64,
    /// `D3` (dimensionless, > 0).
    pub d3: f64,
    /// `D4` (dimensionless, > 0); unused by 3rd-order (speed) loops.
    pub d4: f64,
}

impl Default for DampingOptimum {
    /// All ratios 0.5 (the speed-loop default).
    fn default() -> Self {
        Self::SPEED
    }
}

impl DampingOptimum {
    /// Speed-loop default: `D2 = D3 = D4 = 0.5`.
    pub const SPEED: Self = Self {
        d2: 0.5,
        d3: 0.5,
        d4: 0.5,
    };
    /// Position-loop default: `D2 = 0.38` (no overshoot), `D3 = D4 = 0.5`.
    pub const POSITION: Self = Self {
        d2: 0.38,
        d3: 0.5,
        d4: 0.5,
    };

    /// The default ratios for a loop mode.
    pub fn for_mode(mode: LoopMode) -> Self {
        match mode {
            LoopMode::Speed => Self::SPEED,
            LoopMode::Position => Self::POSITION,
        }
    }

    /// Validated ratios (all finite and > 0).
    pub fn try_new(d2: f64, d3: f64, d4: f64) -> Result<Self, DesignError> {
        Ok(Self {
            d2: positive("d2", d2)?,
            d3: positive("d3", d3)?,
            d4: positive("d4", d4)?,
        })
    }

    /// Coefficients `[a0, a1, ..., a_order]` (ascending powers of `s`) of the target polynomial of
    /// `order` (1..=4) with equivalent time constant `te`.
    pub fn polynomial(&self, te: f64, order: usize) -> Vec<f64> {
        let d = [self.d2, self.d3, self.d4];
        let mut a = vec![1.0, te];
        for i in 2..=order.min(4) {
            // D_i = a_i a_{i-2} / a_{i-1}^2
            let next = d[i - 2] * a[i - 1] * a[i - 1] / a[i - 2];
            a.push(next);
        }
        a.truncate(order + 1);
        a
    }

    /// Product that links `TS` and `Te` when `Km = 0`: `Te = TS / ratio` with
    /// `ratio = D3 D2` (speed) or `D4 D3 D2` (position).
    pub fn ts_ratio(&self, mode: LoopMode) -> f64 {
        match mode {
            LoopMode::Speed => self.d3 * self.d2,
            LoopMode::Position => self.d4 * self.d3 * self.d2,
        }
    }
}

/// Which free parameter fixes the design of one Table I column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FreeParameter {
    /// `Km = 0`, `Te` follows from `TS` (structures A and C).
    None,
    /// Acceleration feedback with a given equivalent time constant `Te` (s); `Km` follows.
    Te(f64),
    /// Acceleration feedback with a given gain `Km >= 0`; `Te` follows.
    Km(f64),
}

/// Controller parameters of one column of Table I.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Equivalent time constant of the closed loop `Te` (s).
    pub te: f64,
    /// Integral time of the modified PI speed controller `TI` (s).
    pub ti: f64,
    /// Speed feedback gain `Kw` (per-unit torque per per-unit speed).
    pub kw: f64,
    /// Acceleration-torque feedback gain `Km` (dimensionless), 0 without acceleration feedback.
    pub km: f64,
    /// Position gain `Ka` (per-unit speed per per-unit position); `None` in speed mode.
    pub ka: Option<f64>,
    /// Sum of small time constants used, `TS` (s).
    pub ts: f64,
}

/// Table I of the paper: damping-optimum tuning of the cascade for a loop with mechanical time
/// constant `tm`, position base time `tb`, sum of small time constants `ts`.
///
/// The general column ("with Km") contains the `Km = 0` column as the special case
/// `Te = TS/(D3 D2)` (speed) or `TS/(D4 D3 D2)` (position); both are computed by the same formulas:
///
/// | | speed | position |
/// |---|---|---|
/// | TI | `D3 D2^2 Te^3 / (TM TS)` | `D4 D3^2 D2^3 Te^3 / (TM TS)` |
/// | Kw | `Te / TI` | `D2 Te / TI` |
/// | Km | `TS/(D3 D2 Te) - 1` | `TS/(D4 D3 D2 Te) - 1` |
/// | Ka | - | `TB / Te` |
pub fn table_one(
    mode: LoopMode,
    optimum: &DampingOptimum,
    tm: f64,
    tb: f64,
    ts: f64,
    free: FreeParameter,
) -> Result<Tuning, DesignError> {
    let tm = positive("tm", tm)?;
    let tb = positive("tb", tb)?;
    let ts = positive("ts", ts)?;
    let DampingOptimum { d2, d3, d4 } = *optimum;
    let ratio = optimum.ts_ratio(mode);
    let te_max = ts / ratio;
    let (te, km) = match free {
        FreeParameter::None => (te_max, 0.0),
        FreeParameter::Te(te) => {
            let te = positive("te", te)?;
            let km = te_max / te - 1.0;
            if km < 0.0 {
                return Err(DesignError::NegativeKm { te, km, te_max });
            }
            (te, km)
        }
        FreeParameter::Km(km) => {
            let km = crate::error::finite("km", km)?;
            if km < 0.0 {
                return Err(DesignError::OutOfRange {
                    field: "km",
                    value: km,
                    constraint: "km >= 0 (acceleration feedback must add inertia, not remove it)",
                });
            }
            (te_max / (1.0 + km), km)
        }
    };
    let (ti, kw, ka) = match mode {
        LoopMode::Speed => {
            let ti = d3 * d2 * d2 * te.powi(3) / (tm * ts);
            (ti, te / ti, None)
        }
        LoopMode::Position => {
            let ti = d4 * d3 * d3 * d2.powi(3) * te.powi(3) / (tm * ts);
            (ti, d2 * te / ti, Some(tb / te))
        }
    };
    Ok(Tuning {
        te,
        ti,
        kw,
        km,
        ka,
        ts,
    })
}

/// Equivalent continuous characteristic polynomial, eqs. (5)-(6), ascending powers of `s`:
///
/// `Aw(s) = TI TM TS s^3 + TI TM (1+Km) s^2 + TI Kw s + 1` (speed),
/// `Aa(s) = TI TM TS TB s^4 + TI TM TB (1+Km) s^3 + TI TB Kw s^2 + TB s + Ka` (position).
pub fn characteristic_polynomial(tuning: &Tuning, tm: f64, tb: f64) -> Vec<f64> {
    let Tuning {
        ti, kw, km, ka, ts, ..
    } = *tuning;
    match ka {
        None => vec![1.0, ti * kw, ti * tm * (1.0 + km), ti * tm * ts],
        Some(ka) => vec![
            ka,
            tb,
            ti * tb * kw,
            ti * tm * tb * (1.0 + km),
            ti * tm * ts * tb,
        ],
    }
}

/// A polynomial divided by its constant term (so that `A(0) = 1`).
pub fn normalized(poly: &[f64]) -> Vec<f64> {
    let c0 = poly[0];
    poly.iter().map(|c| c / c0).collect()
}
