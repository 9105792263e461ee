//! Analysis of a design on its exact sampled-data loop: step response, dynamic stiffness, H2
//! noise gain, beside the continuous step of the damping-optimum target.

use nalgebra::{Complex, DMatrix, DVector};

use crate::closed_loop::*;
use crate::error::DesignError;
use crate::linalg::roots;
use crate::optimum::LoopMode;
use crate::tuning::Design;

/// Step-response figures of a sampled response `y[k]` tending to `final_value`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResponse {
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Controlled output (speed in speed mode, position in position mode).
    pub output: Vec<f64>,
    /// Torque reference `m1R[k]`.
    pub torque_ref: Vec<f64>,
    /// Overshoot above the final value, percent (0 when monotone from below).
    pub overshoot_percent: f64,
    /// First time after which the output stays within 2 % of the final value (s); `None` if not
    /// within the horizon.
    pub settling_time_2pc: Option<f64>,
}

impl StepResponse {
    /// Figures from samples at times `time` with final value `final_value` (must be non-zero).
    pub fn from_samples(
        time: Vec<f64>,
        output: Vec<f64>,
        torque_ref: Vec<f64>,
        final_value: f64,
    ) -> Self {
        let peak = output
            .iter()
            .fold(f64::NEG_INFINITY, |m, v| m.max(v / final_value));
        let overshoot_percent = ((peak - 1.0) * 100.0).max(0.0);
        let mut settling = None;
        for (i, v) in output.iter().enumerate().rev() {
            if (v / final_value - 1.0).abs() > 0.02 {
                settling = time.get(i + 1).copied();
                break;
            }
            if i == 0 {
                settling = Some(time[0]);
            }
        }
        Self {
            time,
            output,
            torque_ref,
            overshoot_percent,
            settling_time_2pc: settling,
        }
    }
}

/// Unit-step response of `1/A(s)` (`poly` ascending, `A(0) = 1`) at `n` instants `0, h, ..., (n-1)h`,
/// exact: the controllable companion form in the normalized time `t/te` (coefficients `a_i/te^i`,
/// well scaled) and the matrix exponential of its augmented matrix over one step `h`.
pub fn continuous_step(
    poly: &[f64],
    te: f64,
    h: f64,
    n: usize,
) -> Result<StepResponse, DesignError> {
    let order = poly.len().saturating_sub(1);
    if order == 0
        || poly.iter().any(|c| !c.is_finite())
        || !(te.is_finite() && te > 0.0)
        || !(h.is_finite() && h > 0.0)
    {
        return Err(DesignError::Numerical(
            "continuous_step needs a finite polynomial of order >= 1",
        ));
    }
    let b: Vec<f64> = poly
        .iter()
        .enumerate()
        .map(|(i, a)| a / te.powi(i as i32))
        .collect();
    let lead = b[order];
    let mut m = DMatrix::<f64>::zeros(order + 1, order + 1);
    for i in 0..order - 1 {
        m[(i, i + 1)] = 1.0;
    }
    for j in 0..order {
        m[(order - 1, j)] = -b[j] / lead;
    }
    m[(order - 1, order)] = 1.0; // input column
    let e = crate::linalg::expm(&(m * (h / te)));
    if e.iter().any(|v| !v.is_finite()) {
        return Err(DesignError::Overflow {
            what: "the transition matrix of the continuous step (companion form)",
            largest: e.iter().fold(0.0, |a, v| a.max(v.abs())),
        });
    }
    // phi row-major, so that each new state is one contiguous dot product.
    let phi: Vec<f64> = (0..order * order)
        .map(|k| e[(k / order, k % order)])
        .collect();
    let gam: Vec<f64> = (0..order).map(|i| e[(i, order)]).collect();
    let mut x = vec![0.0; order];
    let mut next = vec![0.0; order];
    let mut time = Vec::with_capacity(n);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        time.push(k as f64 * h);
        // y = x1 / lead (the normalized A has constant term b0 = 1)
        out.push(x[0] / lead);
        // x <- phi x + gam, summed over the columns in order (as a column-wise gemv does)
        for ((ni, row), g) in next.iter_mut().zip(phi.chunks_exact(order)).zip(&gam) {
            let mut acc = row[0] * x[0];
            for (a, xj) in row.iter().zip(&x).skip(1) {
                acc += a * xj;
            }
            *ni = acc + g;
        }
        std::mem::swap(&mut x, &mut next);
    }
    Ok(StepResponse::from_samples(time, out, Vec::new(), 1.0))
}

/// Dynamic stiffness: load torque over the deviation it causes (position in position mode, speed in
/// speed mode), `1/|G(exp(j w T))|`, on a frequency grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Stiffness {
    /// Angular frequencies (rad/s), logarithmic from `omega_min` to Nyquist `pi/T`.
    pub omega: Vec<f64>,
    /// `|G|`: compliance (deviation per unit load torque).
    pub compliance: Vec<f64>,
    /// `1/|G|`.
    pub stiffness: Vec<f64>,
    /// Stiffness at the lowest grid frequency.
    pub low_frequency: f64,
    /// Smallest stiffness on the grid (the resonance-like weak spot) and its frequency.
    pub minimum: f64,
    /// Frequency of the minimum (rad/s).
    pub omega_at_minimum: f64,
}

impl Stiffness {
    /// The stiffness of compliances `|G|` on the grid `omega`.
    fn of(omega: Vec<f64>, compliance: Vec<f64>) -> Self {
        let stiffness: Vec<f64> = compliance.iter().map(|g| 1.0 / g).collect();
        let (imin, minimum) =
            stiffness
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |acc, (i, s)| if s < acc.1 { (i, s) } else { acc },
                );
        Self {
            low_frequency: stiffness[0],
            minimum,
            omega_at_minimum: omega[imin],
            omega,
            compliance,
            stiffness,
        }
    }
}

/// Everything the linear analysis reports for one design.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// Equivalent continuous polynomial (normalized), ascending.
    pub polynomial: Vec<f64>,
    /// Target polynomial, ascending.
    pub target: Vec<f64>,
    /// Roots of the continuous polynomial (1/s).
    pub continuous_poles: Vec<Complex<f64>>,
    /// The exact discrete loop.
    pub closed_loop: ClosedLoop,
    /// Its pole check.
    pub check: LoopCheck,
    /// Unit reference step of the exact discrete loop (sampled).
    pub step: StepResponse,
    /// Unit step of the continuous equivalent `1/A(s)` of the design's polynomial (fine grid,
    /// `Te/200`): what the damping optimum promises. `None` without a polynomial (the p form).
    pub continuous_step: Option<StepResponse>,
    /// Load-torque stiffness of the controlled output (position, or speed in speed mode).
    pub stiffness: Stiffness,
    /// Load-torque stiffness of the position in both modes (load torque per position deviation;
    /// the same as `stiffness` in position mode): what holds the axis against a disturbance.
    pub position_stiffness: Stiffness,
    /// H2 gain from position noise (white, per sample) to the torque reference `m1R`.
    pub noise_gain: f64,
}

/// Options of [`analyze_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisOptions {
    /// Step-response horizon in multiples of `Te` (default 20).
    pub horizon_te: f64,
    /// Number of frequencies of the stiffness grid (default 200).
    pub frequencies: usize,
    /// Lowest frequency of the grid (rad/s, default 0.1).
    pub omega_min: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            horizon_te: 20.0,
            frequencies: 200,
            omega_min: 0.1,
        }
    }
}

/// [`analyze_with`] with default options.
pub fn analyze(design: &Design) -> Result<Analysis, DesignError> {
    analyze_with(design, &AnalysisOptions::default())
}

/// Full linear analysis of a design. Errors if the exact loop is unstable (the step response,
/// stiffness and H2 gain of an unstable loop do not exist).
pub fn analyze_with(design: &Design, opt: &AnalysisOptions) -> Result<Analysis, DesignError> {
    let drive = &design.request.drive;
    let mode = design.request.mode;
    let lp = ClosedLoop::new(drive, mode, &design.cascade)?;
    let check = LoopCheck::of(&lp, design.check.min_damping)?;
    if check.max_pole_magnitude >= 1.0 {
        return Err(DesignError::Unstable {
            structure: design.request.structure.name(),
            max_pole_magnitude: check.max_pole_magnitude,
        });
    }
    let t = drive.sample_time;
    let n = ((opt.horizon_te * design.tuning.te / t).ceil() as usize).clamp(10, 1_000_000);
    let x0 = DVector::zeros(lp.order());
    let ys = lp.simulate(&x0, n, |_| [1.0, 0.0, 0.0]);
    let out_idx = match mode {
        LoopMode::Speed => OUTPUT_SPEED,
        LoopMode::Position => OUTPUT_POSITION,
    };
    let time: Vec<f64> = (0..n).map(|k| k as f64 * t).collect();
    let step = StepResponse::from_samples(
        time,
        ys.iter().map(|y| y[out_idx]).collect(),
        ys.iter().map(|y| y[OUTPUT_TORQUE_REF]).collect(),
        1.0,
    );
    let nyq = std::f64::consts::PI / t;
    let m = opt.frequencies.max(2);
    let omega_min = opt.omega_min.max(1e-9).min(nyq / 10.0);
    // Stop just short of Nyquist (z = -1 exactly can be a pole of a differencing estimator).
    let omega: Vec<f64> = (0..m)
        .map(|i| omega_min * (nyq * 0.999 / omega_min).powf(i as f64 / (m - 1) as f64))
        .collect();
    let mut compliance = Vec::with_capacity(m);
    let mut sweep = FrequencySweep::new(&lp, INPUT_LOAD)?;
    let position_stiffness = match mode {
        LoopMode::Position => {
            for &w in &omega {
                compliance.push(sweep.output_and_position_response(out_idx, w)?.0.norm());
            }
            None
        }
        LoopMode::Speed => {
            // One resolvent per frequency for both; the position's errors come after every
            // frequency of the speed's, as when the two were computed one after the other.
            let mut position = Vec::with_capacity(m);
            for &w in &omega {
                let (g, p) = sweep.output_and_position_response(out_idx, w)?;
                compliance.push(g.norm());
                position.push(p);
            }
            let position = position
                .into_iter()
                .map(|p| p.map(|p| p.norm()))
                .collect::<Result<Vec<f64>, DesignError>>()?;
            Some(position)
        }
    };
    let stiffness = Stiffness::of(omega.clone(), compliance);
    let position_stiffness = match position_stiffness {
        None => stiffness.clone(),
        Some(compliance) => Stiffness::of(omega, compliance),
    };
    let noise_gain = lp.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF)?;
    let te = design.tuning.te;
    let n_c = (opt.horizon_te * 200.0).ceil() as usize;
    // A controller without a damping-optimum equivalent (the p form) has no polynomial.
    let (continuous_step, continuous_poles) = if design.polynomial.is_empty() {
        (None, Vec::new())
    } else {
        (
            Some(continuous_step(
                &design.polynomial,
                te,
                te / 200.0,
                n_c.max(10),
            )?),
            roots(&design.polynomial)?,
        )
    };
    Ok(Analysis {
        polynomial: design.polynomial.clone(),
        target: design.target.clone(),
        continuous_poles,
        closed_loop: lp,
        check,
        step,
        continuous_step,
        stiffness,
        position_stiffness,
        noise_gain,
    })
}
