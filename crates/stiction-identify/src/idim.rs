//! IDIM-LS: the inverse dynamic model of a rigid axis, linear in its parameters, sampled along a
//! closed-loop record and solved by least squares.

use nalgebra::DMatrix;

use crate::error::{IdentError, check_finite, check_positive};
use crate::filter::{Sos, decimation_lowpass, sosfiltfilt};
use crate::lsq;

/// Rest band of the sign columns when the caller gives none, as a fraction of the largest
/// |speed| of the kept samples.
pub const DEFAULT_DEADBAND_FRACTION: f64 = 0.01;

/// Relative standard deviation (%) above which a parameter counts as badly identified.
pub const BAD_REL_STD_PERCENT: f64 = 10.0;

/// Which friction law the inverse model carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RigidModel {
    /// `tau = M q'' + Fv q' + Fc sign(q') + off`: parameters inertia, viscous, coulomb, offset.
    #[default]
    Symmetric,
    /// Per direction: `tau = M q'' + Fv+ q' + Fc+` for `q' > 0`, `tau = M q'' + Fv- q' - Fc-` for
    /// `q' < 0`; no offset (with both Coulomb levels it is not identifiable: an offset `off` shows
    /// as `Fc+ + off` and `Fc- - off`, so for a symmetric drive `off = (Fc+ - Fc-) / 2`).
    Asymmetric,
}

impl RigidModel {
    /// The parameters in regressor column order.
    pub fn params(self) -> &'static [Param] {
        match self {
            RigidModel::Symmetric => &[
                Param::Inertia,
                Param::Viscous,
                Param::Coulomb,
                Param::Offset,
            ],
            RigidModel::Asymmetric => &[
                Param::Inertia,
                Param::ViscousPositive,
                Param::CoulombPositive,
                Param::ViscousNegative,
                Param::CoulombNegative,
            ],
        }
    }
}

/// A parameter of the rigid-axis model. Units are the caller's: with force (or torque) `F`,
/// position `x`, time in s: inertia `F s^2 / x`, viscous `F s / x`, Coulomb and offset `F`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// `M`, force per acceleration.
    Inertia,
    /// `Fv`, force per speed (both directions).
    Viscous,
    /// `Fc` (>= 0 for ordinary friction), force.
    Coulomb,
    /// `off`, constant force (e.g. gravity or a current offset), positive like the force.
    Offset,
    /// `Fv+`, force per speed for positive speeds.
    ViscousPositive,
    /// `Fc+` (>= 0 for ordinary friction), force for positive speeds.
    CoulombPositive,
    /// `Fv-`, force per speed for negative speeds.
    ViscousNegative,
    /// `Fc-` (>= 0 for ordinary friction: the force is `-Fc-` there), force for negative speeds.
    CoulombNegative,
}

impl Param {
    /// Lower-case name: `inertia`, `viscous`, `coulomb`, `offset`, `viscous_positive`,
    /// `coulomb_positive`, `viscous_negative`, `coulomb_negative`.
    pub fn name(self) -> &'static str {
        match self {
            Param::Inertia => "inertia",
            Param::Viscous => "viscous",
            Param::Coulomb => "coulomb",
            Param::Offset => "offset",
            Param::ViscousPositive => "viscous_positive",
            Param::CoulombPositive => "coulomb_positive",
            Param::ViscousNegative => "viscous_negative",
            Param::CoulombNegative => "coulomb_negative",
        }
    }
}

/// How to identify; build with [`IdimOptions::new`] (the default rules) and change fields.
#[derive(Debug, Clone, PartialEq)]
pub struct IdimOptions {
    /// Sampling period of the record `T` (s), > 0.
    pub sample_time: f64,
    /// Cut-off of the zero-phase Butterworth on the position (Hz), `0 < lowpass_hz < 1/(2T)`.
    pub lowpass_hz: f64,
    /// Order of that Butterworth (before doubling by the forward-backward pass), 1..=16.
    pub lowpass_order: usize,
    /// Parallel decimation factor `q >= 1`: every column and the force filtered by the zero-phase
    /// Chebyshev I of `scipy.signal.decimate` (cut-off `0.8/q` of Nyquist), every `q`-th row kept;
    /// `1`: no filter, every row.
    pub decimation: usize,
    /// The friction law.
    pub model: RigidModel,
    /// Samples dropped at each end after differentiation; `None`: [`default_edge_samples`].
    pub edge_samples: Option<usize>,
    /// Rest band of the speed (caller's speed units, >= 0): inside it the sign is 0 and the
    /// decimated row is left out (at rest the force is static friction, which the model does not
    /// describe). `None`: 1 % of the largest |speed| of the kept samples.
    pub speed_deadband: Option<f64>,
}

impl IdimOptions {
    /// The default rules for a record sampled every `sample_time` seconds: low-pass
    /// [`default_lowpass_hz`], order 4, decimation [`default_decimation`], symmetric model, default
    /// edge and dead band.
    pub fn new(sample_time: f64) -> IdimOptions {
        let lowpass_hz = default_lowpass_hz(sample_time);
        IdimOptions {
            sample_time,
            lowpass_hz,
            lowpass_order: 4,
            decimation: default_decimation(sample_time, lowpass_hz),
            model: RigidModel::Symmetric,
            edge_samples: None,
            speed_deadband: None,
        }
    }
}

/// Default position low-pass: `min(fs / 10, 100 Hz)`. At least ten times the few-Hz motion of an
/// identification run, at most a tenth of the sampling rate so the central differences are
/// accurate (their gain is within 7 % of the exact derivative's up to `fs / 10`).
pub fn default_lowpass_hz(sample_time: f64) -> f64 {
    (0.1 / sample_time).min(100.0)
}

/// Default decimation, the IDIM-LS rule: with the position low-pass at `5 w_dyn` and the
/// decimation filter's pass band `0.8 fs / (2 q)` at `2 w_dyn`, `q = 0.4 fs / (2 lowpass / 5)
/// = fs / lowpass_hz`, rounded, at least 1 (10 at 1 kHz and 100 Hz). The decimation filter then
/// also removes what lies between `2 w_dyn` and the low-pass: the torque ripple the controller
/// rejects and the rigid model cannot explain.
pub fn default_decimation(sample_time: f64, lowpass_hz: f64) -> usize {
    let q = (1.0 / (sample_time * lowpass_hz)).round();
    if q.is_finite() && q >= 1.0 {
        q.min(1e6) as usize
    } else {
        1
    }
}

/// Default edge: `max(10, ceil(3 fs / lowpass_hz))` samples at each end, three periods of the
/// cut-off (where the zero-phase filter's end transients have decayed) and more than the two
/// samples the nested central differences need.
pub fn default_edge_samples(sample_time: f64, lowpass_hz: f64) -> usize {
    let n = (3.0 / (sample_time * lowpass_hz)).ceil();
    if n.is_finite() {
        (n.min(1e9) as usize).max(10)
    } else {
        10
    }
}

/// Position, speed and acceleration after the zero-phase low-pass, at full rate.
#[derive(Debug, Clone, PartialEq)]
pub struct FilteredMotion {
    /// Filtered position `q_hat` (caller's position units).
    pub position: Vec<f64>,
    /// `q'`: central difference `(q_hat[k+1] - q_hat[k-1]) / (2T)`; one-sided at both ends.
    pub speed: Vec<f64>,
    /// `q''`: the same central difference of the speed; one-sided at both ends.
    pub acceleration: Vec<f64>,
}

/// `q_hat = sosfiltfilt(butter(order, lowpass_hz, fs = 1/T), position)`, and its speed and
/// acceleration by central differences. Needs at least 3 samples and more than the filter's
/// padlen.
pub fn filtered_motion(
    position: &[f64],
    sample_time: f64,
    lowpass_hz: f64,
    order: usize,
) -> Result<FilteredMotion, IdentError> {
    check_positive("sample_time", sample_time)?;
    check_finite("position", position)?;
    let sos = Sos::butterworth_lowpass(order, lowpass_hz, 1.0 / sample_time)?;
    let q = sosfiltfilt(&sos, position).map_err(|e| rename(e, "position"))?;
    if q.len() < 3 {
        return Err(IdentError::TooShort {
            field: "position",
            len: q.len(),
            needed: 3,
            reason: "central differences need three samples",
        });
    }
    let speed = central_difference(&q, sample_time);
    let acceleration = central_difference(&speed, sample_time);
    let out = FilteredMotion {
        position: q,
        speed,
        acceleration,
    };
    for (what, v) in [
        ("filtered position", &out.position),
        ("speed", &out.speed),
        ("acceleration", &out.acceleration),
    ] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(IdentError::NonFiniteResult { what });
        }
    }
    Ok(out)
}

fn central_difference(x: &[f64], t: f64) -> Vec<f64> {
    let n = x.len();
    let mut d = Vec::with_capacity(n);
    d.push((x[1] - x[0]) / t);
    d.extend(x.windows(3).map(|w| (w[2] - w[0]) / (2.0 * t)));
    d.push((x[n - 1] - x[n - 2]) / t);
    d
}

fn rename(e: IdentError, field: &'static str) -> IdentError {
    match e {
        IdentError::TooShort {
            len,
            needed,
            reason,
            ..
        } => IdentError::TooShort {
            field,
            len,
            needed,
            reason,
        },
        IdentError::NonFiniteInput { index, .. } => IdentError::NonFiniteInput { field, index },
        e => e,
    }
}

/// One identified parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Which parameter.
    pub param: Param,
    /// Its estimate (units in [`Param`]).
    pub value: f64,
    /// Its standard deviation from the least-squares covariance (same units).
    pub std: f64,
    /// `100 std / |value|` (%); `None` when the value is exactly 0.
    pub rel_std_percent: Option<f64>,
}

/// The result of [`idim_ls`]; every number finite.
#[derive(Debug, Clone, PartialEq)]
pub struct IdimResult {
    /// The model identified.
    pub model: RigidModel,
    /// Estimates in [`RigidModel::params`] order.
    pub parameters: Vec<Estimate>,
    /// Condition number of the (decimated) regressor `W` as built, unscaled.
    pub condition_number: f64,
    /// Condition number with every column of `W` scaled to unit norm.
    pub scaled_condition_number: f64,
    /// `100 ||Y - W theta|| / ||Y||` (%).
    pub relative_error_percent: f64,
    /// Residual standard deviation `sqrt(||e||^2 / (rows - params))` (force units).
    pub sigma: f64,
    /// Rows of the least-squares problem.
    pub rows: usize,
    /// Samples dropped at each end.
    pub edge_samples: usize,
    /// The rest band used (speed units).
    pub speed_deadband: f64,
    /// Index into the original record of every row.
    pub sample_index: Vec<usize>,
    /// Speed of every row (after the decimation filter when `decimation > 1`).
    pub speed: Vec<f64>,
    /// Acceleration of every row (likewise).
    pub acceleration: Vec<f64>,
    /// Measured force of every row (likewise).
    pub force: Vec<f64>,
    /// Model force `W theta` of every row.
    pub force_model: Vec<f64>,
}

impl IdimResult {
    /// Parameters whose relative standard deviation exceeds 10 % or does not exist (value 0).
    pub fn badly_identified(&self) -> Vec<Param> {
        self.parameters
            .iter()
            .filter(|e| e.rel_std_percent.is_none_or(|r| r > BAD_REL_STD_PERCENT))
            .map(|e| e.param)
            .collect()
    }

    /// The estimate of `param`, if the model has it.
    pub fn value(&self, param: Param) -> Option<f64> {
        self.parameters
            .iter()
            .find(|e| e.param == param)
            .map(|e| e.value)
    }
}

/// IDIM-LS on an evenly sampled record of `position` (caller's position units) and `force` (the
/// motor force or torque, caller's units), one sample per instant.
///
/// Steps: [`filtered_motion`]; `edge_samples` dropped at each end; the regressor `W` (columns in
/// [`RigidModel::params`] order: acceleration, speed or per-direction speed, sign or
/// per-direction sign, 1) and `Y = force`; rows inside the speed dead band left out, the others
/// in motion segments (runs outside the band); with `decimation > 1` every column and `Y` of each
/// segment through [`decimation_lowpass`] (the sign columns are built from the speed before that
/// filter, then filtered like every other column, so the filtered equation holds exactly) and
/// every `decimation`-th row kept, except `ceil(fs / lowpass_hz)` rows at each end of a segment;
/// [`lsq::solve_named`]. The crate README gives the reasons.
pub fn idim_ls(
    position: &[f64],
    force: &[f64],
    options: &IdimOptions,
) -> Result<IdimResult, IdentError> {
    let motion = filtered_motion(
        position,
        options.sample_time,
        options.lowpass_hz,
        options.lowpass_order,
    )?;
    idim_ls_filtered(&motion, force, options)
}

/// [`idim_ls`] on a position already low-passed and differenced: `motion` must be
/// `filtered_motion(position, options.sample_time, options.lowpass_hz, options.lowpass_order)`
/// (for a caller that needs the filtered motion itself too, so the filter runs once).
pub fn idim_ls_filtered(
    motion: &FilteredMotion,
    force: &[f64],
    options: &IdimOptions,
) -> Result<IdimResult, IdentError> {
    let position = &motion.position;
    if position.len() != force.len() {
        return Err(IdentError::LengthMismatch {
            a: "position",
            len_a: position.len(),
            b: "force",
            len_b: force.len(),
        });
    }
    check_finite("force", force)?;
    if options.decimation == 0 {
        return Err(IdentError::InvalidParameter {
            field: "decimation",
            value: 0.0,
            constraint: "decimation >= 1",
        });
    }
    let n = position.len();
    let edge = options
        .edge_samples
        .unwrap_or_else(|| default_edge_samples(options.sample_time, options.lowpass_hz));
    let params = options.model.params();
    let min_len = edge
        .max(2)
        .saturating_mul(2)
        .saturating_add(params.len() + 1);
    if n < min_len {
        return Err(IdentError::TooShort {
            field: "position",
            len: n,
            needed: min_len,
            reason: "the edges dropped at both ends must leave more rows than parameters",
        });
    }
    let lo = edge.max(2);
    let hi = n - lo;
    let v = &motion.speed[lo..hi];
    let a = &motion.acceleration[lo..hi];
    let y = &force[lo..hi];
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let band = match options.speed_deadband {
        Some(b) if b.is_finite() && b >= 0.0 => b,
        Some(b) => {
            return Err(IdentError::InvalidParameter {
                field: "speed_deadband",
                value: b,
                constraint: "finite and >= 0",
            });
        }
        None => DEFAULT_DEADBAND_FRACTION * vmax,
    };
    let sign = |s: f64| {
        if s > band {
            1.0
        } else if s < -band {
            -1.0
        } else {
            0.0
        }
    };
    let mut columns: Vec<Vec<f64>> = match options.model {
        RigidModel::Symmetric => vec![
            a.to_vec(),
            v.to_vec(),
            v.iter().map(|&s| sign(s)).collect(),
            vec![1.0; v.len()],
        ],
        RigidModel::Asymmetric => vec![
            a.to_vec(),
            v.iter()
                .map(|&s| if sign(s) > 0.0 { s } else { 0.0 })
                .collect(),
            v.iter()
                .map(|&s| if sign(s) > 0.0 { 1.0 } else { 0.0 })
                .collect(),
            v.iter()
                .map(|&s| if sign(s) < 0.0 { s } else { 0.0 })
                .collect(),
            v.iter()
                .map(|&s| if sign(s) < 0.0 { -1.0 } else { 0.0 })
                .collect(),
        ],
    };
    let moving: Vec<bool> = v.iter().map(|&s| sign(s) != 0.0).collect();
    let q = options.decimation;
    // Parallel decimation on each motion segment (a run of rows outside the dead band) by
    // itself: at rest the force is static friction, which the model does not describe, and a
    // filter across a stick phase would carry that force into the kept rows beside it. A
    // segment too short for the filter's edge extension is left out.
    let guard = (1.0 / (options.sample_time * options.lowpass_hz)).ceil() as usize;
    let mut speed_rows = v.to_vec();
    let mut y_rows = y.to_vec();
    let mut rows: Vec<usize> = Vec::new();
    let mut i = 0;
    while i < v.len() {
        if !moving[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < v.len() && moving[i] {
            i += 1;
        }
        let seg = start..i;
        if q > 1 {
            let f = |x: &[f64]| decimation_lowpass(x, q);
            let Ok(fv) = f(&v[seg.clone()]) else {
                continue;
            };
            speed_rows[seg.clone()].copy_from_slice(&fv);
            let fy = f(&y[seg.clone()]).map_err(|e| rename(e, "force"))?;
            y_rows[seg.clone()].copy_from_slice(&fy);
            for c in &mut columns {
                let fc = f(&c[seg.clone()]).map_err(|e| rename(e, "position"))?;
                c[seg.clone()].copy_from_slice(&fc);
            }
        }
        // Every q-th row of the record (one grid for all segments), without the `guard` rows
        // at each end of the segment, where the low-passed acceleration still carries the
        // smeared start or stop of the motion.
        let inner = (seg.start + guard)..seg.end.saturating_sub(guard);
        rows.extend(inner.filter(|k| k % q == 0));
    }
    check_excitation(options.model, &rows, v, band)?;
    if rows.len() <= params.len() {
        return Err(IdentError::TooFewRows {
            rows: rows.len(),
            columns: params.len(),
        });
    }
    let w = DMatrix::from_fn(rows.len(), params.len(), |i, j| columns[j][rows[i]]);
    let yv: Vec<f64> = rows.iter().map(|&i| y_rows[i]).collect();
    let names: Vec<&str> = params.iter().map(|p| p.name()).collect();
    let sol = lsq::solve_named(&w, &yv, &names)?;
    let force_model: Vec<f64> = (w * nalgebra::DVector::from_column_slice(&sol.theta))
        .iter()
        .copied()
        .collect();
    if force_model.iter().any(|x| !x.is_finite()) {
        return Err(IdentError::NonFiniteResult {
            what: "model force",
        });
    }
    let parameters = params
        .iter()
        .enumerate()
        .map(|(j, &param)| Estimate {
            param,
            value: sol.theta[j],
            std: sol.std[j],
            rel_std_percent: sol.rel_std_percent[j],
        })
        .collect();
    Ok(IdimResult {
        model: options.model,
        parameters,
        condition_number: sol.condition_number,
        scaled_condition_number: sol.scaled_condition_number,
        relative_error_percent: sol.relative_error_percent,
        sigma: sol.sigma2.sqrt(),
        rows: rows.len(),
        edge_samples: lo,
        speed_deadband: band,
        sample_index: rows.iter().map(|&i| i + lo).collect(),
        speed: rows.iter().map(|&i| speed_rows[i]).collect(),
        acceleration: rows.iter().map(|&i| columns[0][i]).collect(),
        force: yv,
        force_model,
    })
}

/// A direction without moving rows leaves its columns zero: say which, before least squares
/// reports a bare rank deficiency.
fn check_excitation(
    model: RigidModel,
    rows: &[usize],
    v: &[f64],
    band: f64,
) -> Result<(), IdentError> {
    let pos = rows.iter().any(|&i| v[i] > band);
    let neg = rows.iter().any(|&i| v[i] < -band);
    let missing = match model {
        RigidModel::Symmetric if !pos && !neg => Some((2, Param::Coulomb, "no moving samples")),
        RigidModel::Asymmetric if !pos => Some((
            2,
            Param::CoulombPositive,
            "no positive-speed samples outside the dead band",
        )),
        RigidModel::Asymmetric if !neg => Some((
            4,
            Param::CoulombNegative,
            "no negative-speed samples outside the dead band",
        )),
        _ => None,
    };
    match missing {
        Some((column, param, reason)) => Err(IdentError::RankDeficient {
            column,
            name: param.name().to_string(),
            reason: reason.to_string(),
        }),
        None => Ok(()),
    }
}
