//! Time signals for references and load torques.
//!
//! A [`Signal`] is a function of time `t` in s (per-unit value). Each shape knows its non-smooth
//! instants ([`Signal::next_breakpoint`]) so that the integrator can stop exactly there: a load-torque
//! step acts at its own time, not at the next sample.

use crate::error::{ParamError, finite, non_negative, positive};

/// A scalar signal of time. All values per-unit, times in s.
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    /// `value` for all `t`.
    Constant(f64),
    /// `0` for `t < start`, `amplitude` for `t >= start`.
    Step {
        /// Height of the step.
        amplitude: f64,
        /// Time of the step in s.
        start: f64,
    },
    /// `0` for `t < start`, `slope * (t - start)` after (slope per s).
    Ramp {
        /// Rate of change per s.
        slope: f64,
        /// Time in s where the ramp leaves 0.
        start: f64,
    },
    /// `offset + amplitude * sin(2 pi frequency_hz t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency in Hz, `>= 0`.
        frequency_hz: f64,
        /// Phase in rad.
        phase: f64,
        /// Constant offset.
        offset: f64,
    },
    /// Point-to-point position profile from 0 to `distance` starting at `start`: constant acceleration
    /// `acceleration` up to `max_speed`, cruise, symmetric deceleration (triangular if `max_speed` is not
    /// reached). `distance` may be negative. The value is the position; [`Signal::derivative`] is the
    /// speed profile, [`Signal::speed_profile`] turns it into a speed-mode reference.
    Trapezoid {
        /// Signed travel, per-unit position.
        distance: f64,
        /// Cruise speed limit, `> 0` (per-unit position per s).
        max_speed: f64,
        /// Acceleration and deceleration, `> 0` (per-unit position per s^2).
        acceleration: f64,
        /// Start time in s.
        start: f64,
    },
    /// Linear interpolation of `(time, value)` points; constant outside. Times strictly increasing.
    Table(Vec<(f64, f64)>),
    /// The time derivative of a [`Signal::Trapezoid`] (its speed profile, per s). Built by
    /// [`Signal::speed_profile`].
    TrapezoidSpeed {
        /// Signed travel.
        distance: f64,
        /// Cruise speed limit, `> 0`.
        max_speed: f64,
        /// Acceleration, `> 0`.
        acceleration: f64,
        /// Start time in s.
        start: f64,
    },
}

impl Default for Signal {
    fn default() -> Self {
        Signal::Constant(0.0)
    }
}

/// Phase times of a trapezoid: (end of acceleration, end of cruise, end) relative to start, and the
/// peak speed (signed).
fn trapezoid_phases(distance: f64, max_speed: f64, acceleration: f64) -> (f64, f64, f64, f64) {
    let d = distance.abs();
    let s = distance.signum();
    // Triangular profile if the speed limit is not reached within half the distance.
    let (v, t1) = if max_speed * max_speed / acceleration >= d {
        let t1 = (d / acceleration).sqrt();
        (acceleration * t1, t1)
    } else {
        (max_speed, max_speed / acceleration)
    };
    let cruise = if v > 0.0 { (d - v * t1) / v } else { 0.0 };
    let t2 = t1 + cruise.max(0.0);
    (t1, t2, t2 + t1, s * v)
}

impl Signal {
    /// Checks every parameter once (finite values, positive rates, increasing table times). An
    /// error names the signal (`name`, e.g. `plant.load`) and the offending field in
    /// [`ParamError::field`]: `plant.load.max_speed must be > 0, got 0`.
    pub fn validate(&self, name: &'static str) -> Result<(), ParamError> {
        let finite = |field: &'static str, v: f64| finite(name, v).map_err(|e| e.at(field));
        let positive = |field: &'static str, v: f64| positive(name, v).map_err(|e| e.at(field));
        match self {
            Signal::Constant(v) => {
                finite("value", *v)?;
            }
            Signal::Step { amplitude, start } => {
                finite("amplitude", *amplitude)?;
                finite("start", *start)?;
            }
            Signal::Ramp { slope, start } => {
                finite("slope", *slope)?;
                finite("start", *start)?;
            }
            Signal::Sine {
                amplitude,
                frequency_hz,
                phase,
                offset,
            } => {
                finite("amplitude", *amplitude)?;
                non_negative(name, *frequency_hz).map_err(|e| e.at("frequency_hz"))?;
                finite("phase", *phase)?;
                finite("offset", *offset)?;
            }
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            }
            | Signal::TrapezoidSpeed {
                distance,
                max_speed,
                acceleration,
                start,
            } => {
                finite("distance", *distance)?;
                positive("max_speed", *max_speed)?;
                positive("acceleration", *acceleration)?;
                finite("start", *start)?;
            }
            Signal::Table(points) => {
                if points.is_empty() {
                    return Err(ParamError::new(name, "a non-empty table", 0.0));
                }
                for (i, &(t, v)) in points.iter().enumerate() {
                    finite("time", t)?;
                    finite("value", v)?;
                    if i > 0 && t <= points[i - 1].0 {
                        return Err(ParamError::new(name, "strictly increasing", t).at("time"));
                    }
                }
            }
        }
        Ok(())
    }

    /// The speed-mode reference belonging to a position profile: for a [`Signal::Trapezoid`] its speed
    /// profile scaled by `tb` (per-unit speed `w = TB da/dt`); other signals are returned unchanged.
    pub fn speed_profile(&self, tb: f64) -> Signal {
        match *self {
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            } => Signal::TrapezoidSpeed {
                distance: distance * tb,
                max_speed: max_speed * tb,
                acceleration: acceleration * tb,
                start,
            },
            _ => self.clone(),
        }
    }

    /// The same signal times `k` (a change of unit): every value, slope, amplitude, offset and
    /// travel is multiplied by `k`, the times are kept. For a trapezoid, `distance`, `max_speed` and
    /// `acceleration` scale together, so its switching times do not move.
    pub fn scaled(&self, k: f64) -> Signal {
        match self {
            Signal::Constant(v) => Signal::Constant(v * k),
            Signal::Step { amplitude, start } => Signal::Step {
                amplitude: amplitude * k,
                start: *start,
            },
            Signal::Ramp { slope, start } => Signal::Ramp {
                slope: slope * k,
                start: *start,
            },
            Signal::Sine {
                amplitude,
                frequency_hz,
                phase,
                offset,
            } => Signal::Sine {
                amplitude: amplitude * k,
                frequency_hz: *frequency_hz,
                phase: *phase,
                offset: offset * k,
            },
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            } => Signal::Trapezoid {
                distance: distance * k,
                max_speed: max_speed * k,
                acceleration: acceleration * k,
                start: *start,
            },
            Signal::TrapezoidSpeed {
                distance,
                max_speed,
                acceleration,
                start,
            } => Signal::TrapezoidSpeed {
                distance: distance * k,
                max_speed: max_speed * k,
                acceleration: acceleration * k,
                start: *start,
            },
            Signal::Table(rows) => Signal::Table(rows.iter().map(|&(t, v)| (t, v * k)).collect()),
        }
    }

    /// Value at time `t` (s).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        self.value_inlined(t)
    }

    /// [`Signal::value`], forced inline (the slip right-hand side: every Dormand-Prince stage).
    #[inline(always)]
    pub(crate) fn value_inlined(&self, t: f64) -> f64 {
        match self {
            Signal::Constant(v) => *v,
            Signal::Step { amplitude, start } => {
                if t >= *start {
                    *amplitude
                } else {
                    0.0
                }
            }
            Signal::Ramp { slope, start } => {
                if t > *start {
                    slope * (t - start)
                } else {
                    0.0
                }
            }
            Signal::Sine {
                amplitude,
                frequency_hz,
                phase,
                offset,
            } => offset + amplitude * (core::f64::consts::TAU * frequency_hz * t + phase).sin(),
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            } => {
                let (t1, t2, t3, v) = trapezoid_phases(*distance, *max_speed, *acceleration);
                let acc = acceleration * distance.signum();
                let s = t - start;
                if s <= 0.0 {
                    0.0
                } else if s < t1 {
                    0.5 * acc * s * s
                } else if s < t2 {
                    0.5 * acc * t1 * t1 + v * (s - t1)
                } else if s < t3 {
                    let r = t3 - s;
                    distance - 0.5 * acc * r * r
                } else {
                    *distance
                }
            }
            Signal::TrapezoidSpeed {
                distance,
                max_speed,
                acceleration,
                start,
            } => trapezoid_speed(*distance, *max_speed, *acceleration, t - start),
            Signal::Table(points) => table_value(points, t),
        }
    }

    /// Time derivative at `t` (right derivative at breakpoints), per s.
    pub fn derivative(&self, t: f64) -> f64 {
        match self {
            Signal::Constant(_) | Signal::Step { .. } => 0.0,
            Signal::Ramp { slope, start } => {
                if t >= *start {
                    *slope
                } else {
                    0.0
                }
            }
            Signal::Sine {
                amplitude,
                frequency_hz,
                phase,
                ..
            } => {
                let wf = core::f64::consts::TAU * frequency_hz;
                amplitude * wf * (wf * t + phase).cos()
            }
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            } => trapezoid_speed(*distance, *max_speed, *acceleration, t - start),
            Signal::TrapezoidSpeed {
                distance,
                max_speed,
                acceleration,
                start,
            } => {
                let (t1, t2, t3, _) = trapezoid_phases(*distance, *max_speed, *acceleration);
                let s = t - start;
                let acc = acceleration * distance.signum();
                if s < 0.0 || s >= t3 {
                    0.0
                } else if s < t1 {
                    acc
                } else if s < t2 {
                    0.0
                } else {
                    -acc
                }
            }
            Signal::Table(points) => {
                let i = points.partition_point(|p| p.0 <= t);
                if i == 0 || i == points.len() {
                    0.0
                } else {
                    let (t0, v0) = points[i - 1];
                    let (t1, v1) = points[i];
                    (v1 - v0) / (t1 - t0)
                }
            }
        }
    }

    /// The first instant strictly after `t` where the signal or its derivative is not smooth
    /// (a step, a ramp start, a table point, a trapezoid phase change), if any.
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let after = |b: f64| if b > t { Some(b) } else { None };
        match self {
            Signal::Constant(_) | Signal::Sine { .. } => None,
            Signal::Step { start, .. } | Signal::Ramp { start, .. } => after(*start),
            Signal::Trapezoid {
                distance,
                max_speed,
                acceleration,
                start,
            }
            | Signal::TrapezoidSpeed {
                distance,
                max_speed,
                acceleration,
                start,
            } => {
                let (t1, t2, t3, _) = trapezoid_phases(*distance, *max_speed, *acceleration);
                [0.0, t1, t2, t3]
                    .into_iter()
                    .map(|p| start + p)
                    .find(|&b| b > t)
            }
            Signal::Table(points) => {
                let i = points.partition_point(|p| p.0 <= t);
                points.get(i).map(|p| p.0)
            }
        }
    }

    /// Upper bound of `|d^2/dt^2 value|` between breakpoints (0 for piecewise-affine signals).
    pub fn curvature_bound(&self) -> f64 {
        match self {
            Signal::Sine {
                amplitude,
                frequency_hz,
                ..
            } => {
                let wf = core::f64::consts::TAU * frequency_hz;
                amplitude.abs() * wf * wf
            }
            Signal::Trapezoid { acceleration, .. } => *acceleration,
            _ => 0.0,
        }
    }

    /// True if the signal is affine between consecutive breakpoints (then the integrator can find
    /// the extremum of the net torque in stick analytically).
    pub fn is_piecewise_linear(&self) -> bool {
        matches!(
            self,
            Signal::Constant(_)
                | Signal::Step { .. }
                | Signal::Ramp { .. }
                | Signal::Table(_)
                | Signal::TrapezoidSpeed { .. }
        )
    }

    /// True if the signal is constant between consecutive breakpoints.
    pub fn is_piecewise_constant(&self) -> bool {
        match self {
            Signal::Constant(_) | Signal::Step { .. } => true,
            Signal::Ramp { slope, .. } => *slope == 0.0,
            Signal::Sine {
                amplitude,
                frequency_hz,
                ..
            } => *amplitude == 0.0 || *frequency_hz == 0.0,
            Signal::Table(points) => points.windows(2).all(|w| w[0].1 == w[1].1),
            _ => false,
        }
    }
}

fn trapezoid_speed(distance: f64, max_speed: f64, acceleration: f64, s: f64) -> f64 {
    let (t1, t2, t3, v) = trapezoid_phases(distance, max_speed, acceleration);
    let acc = acceleration * distance.signum();
    if s <= 0.0 || s >= t3 {
        0.0
    } else if s < t1 {
        acc * s
    } else if s < t2 {
        v
    } else {
        acc * (t3 - s)
    }
}

fn table_value(points: &[(f64, f64)], t: f64) -> f64 {
    let i = points.partition_point(|p| p.0 <= t);
    if i == 0 {
        points[0].1
    } else if i == points.len() {
        points[i - 1].1
    } else {
        let (t0, v0) = points[i - 1];
        let (t1, v1) = points[i];
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A change of unit: `scaled(k).value(t) = k value(t)` at every time, with the breakpoints
    /// kept. To rounding: a few ulp of `k` times the terms' size (every term here is at most 1 in
    /// magnitude; a sine's offset and amplitude terms may cancel, so the bound is on the terms, not
    /// on the value).
    #[test]
    fn scaled_signal_is_the_signal_times_k() {
        let trapezoid = Signal::Trapezoid {
            distance: 0.3,
            max_speed: 0.9,
            acceleration: 7.0,
            start: 0.05,
        };
        for sig in [
            Signal::Constant(0.2),
            Signal::Step {
                amplitude: -0.3,
                start: 0.1,
            },
            Signal::Ramp {
                slope: 0.7,
                start: 0.02,
            },
            Signal::Sine {
                amplitude: 0.4,
                frequency_hz: 3.0,
                phase: 0.3,
                offset: 0.1,
            },
            trapezoid.clone(),
            trapezoid.speed_profile(0.02),
            Signal::Table(vec![(0.0, 0.0), (0.2, 1.0), (0.5, -0.5)]),
        ] {
            let k = 314.159;
            let s = sig.scaled(k);
            for i in 0..400 {
                let t = i as f64 * 0.0017;
                let (a, b) = (s.value(t), k * sig.value(t));
                assert!(
                    (a - b).abs() <= 8.0 * f64::EPSILON * k,
                    "{sig:?} t={t}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn trapezoid_derivative_matches_finite_difference_and_ends_at_distance() {
        for sig in [
            Signal::Trapezoid {
                distance: 0.5,
                max_speed: 1.0,
                acceleration: 10.0,
                start: 0.1,
            },
            Signal::Trapezoid {
                distance: -0.05,
                max_speed: 1.0,
                acceleration: 10.0,
                start: 0.0,
            },
        ] {
            let h = 1e-6;
            for i in 0..200 {
                let t = 0.0137 + i as f64 * 0.0051;
                let fd = (sig.value(t + h) - sig.value(t - h)) / (2.0 * h);
                assert!((fd - sig.derivative(t)).abs() < 1e-4, "t={t}");
            }
            let Signal::Trapezoid { distance, .. } = sig else {
                unreachable!()
            };
            assert_eq!(sig.value(100.0), distance);
            // speed profile is the derivative, its derivative the acceleration
            let sp = sig.speed_profile(1.0);
            for i in 0..50 {
                let t = 0.011 + i as f64 * 0.0173;
                assert!((sp.value(t) - sig.derivative(t)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn table_interpolates_and_reports_breakpoints() {
        let s = Signal::Table(vec![(0.0, 0.0), (1.0, 2.0), (3.0, 2.0)]);
        s.validate("x").unwrap();
        assert_eq!(s.value(-1.0), 0.0);
        assert_eq!(s.value(0.5), 1.0);
        assert_eq!(s.value(2.0), 2.0);
        assert_eq!(s.value(9.0), 2.0);
        assert_eq!(s.derivative(0.5), 2.0);
        assert_eq!(s.next_breakpoint(0.0), Some(1.0));
        assert_eq!(s.next_breakpoint(1.0), Some(3.0));
        assert_eq!(s.next_breakpoint(3.0), None);
        let bad = Signal::Table(vec![(0.0, 0.0), (0.0, 1.0)]);
        let e = bad.validate("load").unwrap_err();
        assert_eq!((e.param, e.field), ("load", Some("time")));
        assert_eq!(
            e.to_string(),
            "load.time must be strictly increasing, got 0"
        );
    }

    #[test]
    fn step_acts_at_its_time() {
        let s = Signal::Step {
            amplitude: 0.3,
            start: 0.0105,
        };
        assert_eq!(s.value(0.0104999), 0.0);
        assert_eq!(s.value(0.0105), 0.3);
        assert_eq!(s.next_breakpoint(0.01), Some(0.0105));
        assert_eq!(s.next_breakpoint(0.0105), None);
    }
}
