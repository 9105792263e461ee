//! The static friction map: constant-speed stretches of a record give points (speed, force), a
//! Stribeck curve is fitted to them; and the breakaway force at the first motion after rest.

use std::convert::Infallible;

use nalgebra::DMatrix;

use crate::error::{IdentError, check_finite, check_positive};
use crate::lm::{self, FitOptions, Termination};
use crate::lsq;

/// Default `accel_tol` as a fraction of the largest |acceleration|.
pub const DEFAULT_ACCEL_FRACTION: f64 = 0.05;
/// Default `min_speed` as a fraction of the largest |speed|.
pub const DEFAULT_MIN_SPEED_FRACTION: f64 = 0.01;
/// Default `speed_band`: relative deviation from the stretch mean.
pub const DEFAULT_SPEED_BAND: f64 = 0.05;
/// Default `min_duration` (s).
pub const DEFAULT_MIN_DURATION: f64 = 0.05;
/// Relative standard deviation (%) above which a Stribeck parameter counts as badly identified.
pub const BAD_REL_STD_PERCENT: f64 = 10.0;

/// How to find constant-speed stretches. `None` fields take their rule from the data.
#[derive(Debug, Clone, PartialEq)]
pub struct StretchOptions {
    /// Sampling period `T` (s), > 0.
    pub sample_time: f64,
    /// Largest |acceleration| inside a stretch (caller's units); `None`: 5 % of the largest
    /// |acceleration| of the record.
    pub accel_tol: Option<f64>,
    /// Smallest |speed| of a stretch; `None`: 1 % of the largest |speed| of the record.
    pub min_speed: Option<f64>,
    /// Largest relative deviation of a sample's speed from the running mean of its stretch.
    pub speed_band: f64,
    /// Shortest stretch (s).
    pub min_duration: f64,
}

impl StretchOptions {
    /// The defaults: tolerances from the data, band 5 %, 50 ms.
    pub fn new(sample_time: f64) -> StretchOptions {
        StretchOptions {
            sample_time,
            accel_tol: None,
            min_speed: None,
            speed_band: DEFAULT_SPEED_BAND,
            min_duration: DEFAULT_MIN_DURATION,
        }
    }
}

/// One constant-speed stretch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPoint {
    /// Mean speed (caller's units, signed).
    pub speed: f64,
    /// Mean force (caller's units).
    pub force: f64,
    /// First sample index of the stretch.
    pub start: usize,
    /// Samples in the stretch.
    pub samples: usize,
}

/// Constant-speed stretches of a full-rate record: runs of samples with `|accel| <= accel_tol`,
/// `|speed| >= min_speed`, one sign, and each speed within `speed_band` (relative) of the mean of
/// the stretch so far, lasting at least `min_duration`. Each gives its mean speed and force.
pub fn constant_speed_points(
    speed: &[f64],
    acceleration: &[f64],
    force: &[f64],
    options: &StretchOptions,
) -> Result<Vec<StaticPoint>, IdentError> {
    same_len("speed", speed, "acceleration", acceleration)?;
    same_len("speed", speed, "force", force)?;
    check_finite("speed", speed)?;
    check_finite("acceleration", acceleration)?;
    check_finite("force", force)?;
    check_positive("sample_time", options.sample_time)?;
    check_positive("min_duration", options.min_duration)?;
    if !(options.speed_band > 0.0 && options.speed_band.is_finite()) {
        return Err(IdentError::InvalidParameter {
            field: "speed_band",
            value: options.speed_band,
            constraint: "finite and > 0",
        });
    }
    let amax = acceleration.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let vmax = speed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let accel_tol = tolerance(
        "accel_tol",
        options.accel_tol,
        DEFAULT_ACCEL_FRACTION * amax,
    )?;
    let min_speed = tolerance(
        "min_speed",
        options.min_speed,
        DEFAULT_MIN_SPEED_FRACTION * vmax,
    )?;
    let min_samples =
        ((options.min_duration / options.sample_time).ceil()).clamp(1.0, 1e12) as usize;
    let mut points = Vec::new();
    // The open stretch: start, count, sums of speed and force.
    let mut open: Option<(usize, usize, f64, f64)> = None;
    let close = |open: Option<(usize, usize, f64, f64)>, points: &mut Vec<StaticPoint>| {
        if let Some((start, count, sv, sf)) = open
            && count >= min_samples
        {
            points.push(StaticPoint {
                speed: sv / count as f64,
                force: sf / count as f64,
                start,
                samples: count,
            });
        }
    };
    for k in 0..speed.len() {
        let (v, a, f) = (speed[k], acceleration[k], force[k]);
        let admissible = a.abs() <= accel_tol && v.abs() >= min_speed && v != 0.0;
        let fits = |(_, count, sv, _): (usize, usize, f64, f64)| {
            let mean = sv / count as f64;
            mean.signum() == v.signum() && (v - mean).abs() <= options.speed_band * mean.abs()
        };
        match open {
            Some(o) if admissible && fits(o) => open = Some((o.0, o.1 + 1, o.2 + v, o.3 + f)),
            _ => {
                close(open.take(), &mut points);
                if admissible {
                    open = Some((k, 1, v, f));
                }
            }
        }
    }
    close(open, &mut points);
    Ok(points)
}

fn same_len(a: &'static str, x: &[f64], b: &'static str, y: &[f64]) -> Result<(), IdentError> {
    if x.len() == y.len() {
        Ok(())
    } else {
        Err(IdentError::LengthMismatch {
            a,
            len_a: x.len(),
            b,
            len_b: y.len(),
        })
    }
}

fn tolerance(field: &'static str, given: Option<f64>, default: f64) -> Result<f64, IdentError> {
    match given {
        None => Ok(default),
        Some(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Some(v) => Err(IdentError::InvalidParameter {
            field,
            value: v,
            constraint: "finite and >= 0",
        }),
    }
}

/// A parameter of the Stribeck curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StribeckParam {
    /// `Fc`, Coulomb force.
    Coulomb,
    /// `Fs`, static (zero-speed limit) force.
    Static,
    /// `vs`, Stribeck speed (speed units, > 0).
    StribeckSpeed,
    /// `d`, Stribeck exponent (dimensionless).
    Exponent,
    /// `Fv`, viscous coefficient (force per speed).
    Viscous,
    /// `off`, force offset.
    Offset,
}

impl StribeckParam {
    /// The parameters in fit order.
    pub const ALL: [StribeckParam; 6] = [
        StribeckParam::Coulomb,
        StribeckParam::Static,
        StribeckParam::StribeckSpeed,
        StribeckParam::Exponent,
        StribeckParam::Viscous,
        StribeckParam::Offset,
    ];

    /// Lower-case name: `coulomb`, `static`, `stribeck_speed`, `exponent`, `viscous`, `offset`.
    pub fn name(self) -> &'static str {
        match self {
            StribeckParam::Coulomb => "coulomb",
            StribeckParam::Static => "static",
            StribeckParam::StribeckSpeed => "stribeck_speed",
            StribeckParam::Exponent => "exponent",
            StribeckParam::Viscous => "viscous",
            StribeckParam::Offset => "offset",
        }
    }
}

/// One fitted Stribeck parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StribeckEstimate {
    /// Which parameter.
    pub param: StribeckParam,
    /// Its value.
    pub value: f64,
    /// Its standard deviation from the Jacobian at the optimum; `None` when the points do not
    /// determine it.
    pub std: Option<f64>,
    /// `100 std / |value|` (%); `None` when `std` is `None` or the value is 0.
    pub rel_std_percent: Option<f64>,
}

/// The Stribeck curve `F(v) = sign(v) (Fc + (Fs - Fc) exp(-|v/vs|^d)) + Fv v + off` fitted to
/// static points.
#[derive(Debug, Clone, PartialEq)]
pub struct StribeckFit {
    /// Estimates in [`StribeckParam::ALL`] order.
    pub parameters: Vec<StribeckEstimate>,
    /// `||F_model - F||` over the points (force units).
    pub residual_norm: f64,
    /// Residual evaluations used by the fit.
    pub evaluations: usize,
    /// Condition number of the fit's Jacobian at the optimum, columns scaled to unit norm
    /// (`None`: rank deficient).
    pub condition_number: Option<f64>,
    /// Why the fit stopped.
    pub termination: Termination,
}

impl StribeckFit {
    /// Parameters the points do not determine: no standard deviation, or above 10 %.
    pub fn badly_identified(&self) -> Vec<StribeckParam> {
        self.parameters
            .iter()
            .filter(|e| e.rel_std_percent.is_none_or(|r| r > BAD_REL_STD_PERCENT))
            .map(|e| e.param)
            .collect()
    }

    /// The value of `param`.
    pub fn value(&self, param: StribeckParam) -> f64 {
        self.parameters
            .iter()
            .find(|e| e.param == param)
            .map_or(0.0, |e| e.value)
    }

    /// The curve at speed `v`.
    pub fn force(&self, v: f64) -> f64 {
        let p: Vec<f64> = self.parameters.iter().map(|e| e.value).collect();
        stribeck(&p, v)
    }
}

/// `sign(v) (Fc + (Fs - Fc) exp(-|v/vs|^d)) + Fv v + off`, `p = [Fc, Fs, vs, d, Fv, off]`.
pub fn stribeck(p: &[f64], v: f64) -> f64 {
    let s = if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    };
    s * (p[0] + (p[1] - p[0]) * (-(v / p[2]).abs().powf(p[3])).exp()) + p[4] * v + p[5]
}

/// Fits the Stribeck curve to `points` (at least 7, more than the parameters) by
/// Levenberg-Marquardt ([`lm::fit`]), started from the linear fit `Fc sign(v) + Fv v + off`
/// (without `off` when every point has one sign) with `Fs = 1.2 Fc`, `vs` the smallest |point
/// speed| and `d = 2`. Bounds: `vs` in `[1e-3, 10] x` the smallest/largest |point speed|, `d` in
/// `[0.5, 5]`. Standard deviations from the Jacobian at the optimum; what the points cannot
/// determine is reported without one ([`StribeckFit::badly_identified`]), not as a number.
pub fn fit_stribeck(points: &[StaticPoint]) -> Result<StribeckFit, IdentError> {
    const N: usize = 6;
    if points.len() <= N {
        return Err(IdentError::TooFewStretches {
            found: points.len(),
            needed: N + 1,
        });
    }
    let v: Vec<f64> = points.iter().map(|p| p.speed).collect();
    let f: Vec<f64> = points.iter().map(|p| p.force).collect();
    check_finite("points.speed", &v)?;
    check_finite("points.force", &f)?;
    if let Some(i) = v.iter().position(|&x| x == 0.0) {
        return Err(IdentError::InvalidParameter {
            field: "points.speed",
            value: i as f64,
            constraint: "no point at zero speed (index given as value)",
        });
    }
    let vmin = v.iter().fold(f64::INFINITY, |m, x| m.min(x.abs()));
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let sign = |x: f64| if x > 0.0 { 1.0 } else { -1.0 };
    let both = v.iter().any(|&x| x > 0.0) && v.iter().any(|&x| x < 0.0);
    let cols = if both { 3 } else { 2 };
    let w = DMatrix::from_fn(v.len(), cols, |i, j| match j {
        0 => sign(v[i]),
        1 => v[i],
        _ => 1.0,
    });
    let lin = lsq::solve(&w, &f)?;
    let fc0 = lin.theta[0];
    let off0 = if both { lin.theta[2] } else { 0.0 };
    let x0 = [fc0, 1.2 * fc0, vmin, 2.0, lin.theta[1], off0];
    let inf = f64::INFINITY;
    let options = FitOptions {
        max_evaluations: 4000,
        lower: vec![-inf, -inf, 1e-3 * vmin, 0.5, -inf, -inf],
        upper: vec![inf, inf, 10.0 * vmax, 5.0, inf, inf],
        ..FitOptions::default()
    };
    let res = lm::fit(
        |p: &[f64], r: &mut [f64]| -> Result<(), Infallible> {
            for ((ri, &vi), &fi) in r.iter_mut().zip(&v).zip(&f) {
                *ri = stribeck(p, vi) - fi;
            }
            Ok(())
        },
        &x0,
        v.len(),
        &options,
    )
    .map_err(|e| IdentError::Fit(e.to_string()))?;
    let parameters = StribeckParam::ALL
        .iter()
        .enumerate()
        .map(|(j, &param)| {
            let value = res.x[j];
            let std = res.std[j];
            let rel_std_percent = std
                .map(|s| 100.0 * s / value.abs())
                .filter(|r| value != 0.0 && r.is_finite());
            StribeckEstimate {
                param,
                value,
                std,
                rel_std_percent,
            }
        })
        .collect();
    Ok(StribeckFit {
        parameters,
        residual_norm: res.residual_norm,
        evaluations: res.evaluations,
        condition_number: res.condition_number,
        termination: res.termination,
    })
}

/// How to find the breakaway.
#[derive(Debug, Clone, PartialEq)]
pub struct BreakawayOptions {
    /// Sampling period `T` (s), > 0.
    pub sample_time: f64,
    /// Rest band of the speed (caller's units); `None`: 1 % of the largest |speed|.
    pub rest_band: Option<f64>,
    /// Shortest rest before an onset counts (s), > 0; default 0.1 s.
    pub rest_duration: f64,
}

impl BreakawayOptions {
    /// Defaults: rest band from the data, 0.1 s of rest.
    pub fn new(sample_time: f64) -> BreakawayOptions {
        BreakawayOptions {
            sample_time,
            rest_band: None,
            rest_duration: 0.1,
        }
    }
}

/// One onset of motion after rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreakawayEvent {
    /// The first sample outside the rest band.
    pub index: usize,
    /// `|force|` there (caller's units).
    pub force: f64,
    /// Direction of the motion: `+1` or `-1`.
    pub direction: i8,
}

/// Breakaway per direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakaway {
    /// The first onset toward positive speeds, if any.
    pub positive: Option<BreakawayEvent>,
    /// The first onset toward negative speeds, if any.
    pub negative: Option<BreakawayEvent>,
    /// Every onset, in time order.
    pub events: Vec<BreakawayEvent>,
    /// The rest band used.
    pub rest_band: f64,
}

/// The breakaway force: `|force|` at the first sample where the speed leaves the rest band after
/// at least `rest_duration` inside it, per direction (`None` without such an onset).
pub fn breakaway(
    speed: &[f64],
    force: &[f64],
    options: &BreakawayOptions,
) -> Result<Breakaway, IdentError> {
    same_len("speed", speed, "force", force)?;
    check_finite("speed", speed)?;
    check_finite("force", force)?;
    check_positive("sample_time", options.sample_time)?;
    check_positive("rest_duration", options.rest_duration)?;
    let vmax = speed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let band = tolerance(
        "rest_band",
        options.rest_band,
        DEFAULT_MIN_SPEED_FRACTION * vmax,
    )?;
    let need = ((options.rest_duration / options.sample_time).ceil()).clamp(1.0, 1e12) as usize;
    let mut events = Vec::new();
    let mut rest = 0usize;
    for (k, (&v, &f)) in speed.iter().zip(force).enumerate() {
        if v.abs() <= band {
            rest += 1;
            continue;
        }
        if rest >= need {
            events.push(BreakawayEvent {
                index: k,
                force: f.abs(),
                direction: if v > 0.0 { 1 } else { -1 },
            });
        }
        rest = 0;
    }
    Ok(Breakaway {
        positive: events.iter().find(|e| e.direction > 0).copied(),
        negative: events.iter().find(|e| e.direction < 0).copied(),
        events,
        rest_band: band,
    })
}
