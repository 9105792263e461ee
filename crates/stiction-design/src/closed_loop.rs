//! The exact sampled-data loop of a cascade (friction off, no torque limit) and its check.
//!
//! The closed loop is built by probing the actual `Cascade::update` of `stiction-control` with unit
//! vectors (the step is exactly linear without a torque limit) and composing it with the exact ZOH
//! plant, so the model is the code that runs, not a re-derivation of it.

use nalgebra::{Complex, DMatrix, DVector};
use stiction_control::{Cascade, CascadeInput, CascadeState};

use crate::error::DesignError;
use crate::linalg::{
    balanced, balanced_with_scaling, certainly_unstable, discrete_damping, discrete_lyapunov,
    eigenvalues_of, eigenvalues_of_balanced,
};
use crate::optimum::LoopMode;
use crate::plant::Drive;

/// The matrix named in the errors of the poles.
const POLES_OF: &str = "the closed-loop matrix A";

/// Input index of the reference (`aR` in position mode, `wR` in speed mode, per-unit).
pub const INPUT_REFERENCE: usize = 0;
/// Input index of the load torque `m2` (per-unit; held over the interval).
pub const INPUT_LOAD: usize = 1;
/// Input index of the position-measurement noise `n` (`am[k] = a(kT) + n[k]`, per-unit).
pub const INPUT_NOISE: usize = 2;
/// Output index of the torque reference `m1R[k]`.
pub const OUTPUT_TORQUE_REF: usize = 0;
/// Output index of the motor torque `m1(kT)`.
pub const OUTPUT_TORQUE: usize = 1;
/// Output index of the speed `w(kT)`.
pub const OUTPUT_SPEED: usize = 2;
/// Output index of the measured speed `wm[k]` (eq. 1, what the controller sees, noise included).
pub const OUTPUT_MEASURED_SPEED: usize = 3;
/// Output index of the position `a(kT)` (position mode only).
pub const OUTPUT_POSITION: usize = 4;

/// A frequency response, or why it does not exist.
pub(crate) type Response = Result<Complex<f64>, DesignError>;

/// Poles below this magnitude decay by 5x or more per sample and do not count for the damping
/// criterion (their damping ratio is meaningless for the loop's behaviour).
pub const SIGNIFICANT_POLE: f64 = 0.2;

/// What one state of [`ClosedLoop`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// Plant motor torque `m1(kT)`.
    MotorTorque,
    /// Plant speed `w(kT)`.
    Speed,
    /// Plant position `a(kT)` (position mode only).
    Position,
    /// Entry `i` of `CascadeState::export`; `relative` = position-like and stored minus `a(kT)`
    /// (speed mode).
    Controller {
        /// Index in the export order.
        index: usize,
        /// Held relative to `a(kT)` (speed mode, position-like entry).
        relative: bool,
    },
}

/// The exact discrete closed loop `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + D u[k]` at the
/// sampling instants, with inputs `u = (reference, load, noise)` and outputs
/// `y = (m1R, m1, w, wm[, a])` (see the `INPUT_*` / `OUTPUT_*` indices).
///
/// State order: plant `m1, w` (then `a` in position mode), then the controller states in the order
/// of `CascadeState::export` for this cascade. In speed mode the absolute position is removed by
/// construction: `a` is not a state and every position-like controller entry (differentiator
/// `am[k-1]`, biquad taps, observer position) is held relative to `a(kT)`; the loop is invariant
/// under a common shift of all positions, so nothing is lost. [`ClosedLoop::state_vector`] maps a
/// plant state and a `CascadeState` to `x`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoop {
    /// Loop mode.
    pub mode: LoopMode,
    /// Sampling time (s).
    pub sample_time: f64,
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix (columns: reference, load, noise).
    pub b: DMatrix<f64>,
    /// Output matrix (rows: m1R, m1, w, wm[, a]).
    pub c: DMatrix<f64>,
    /// Feedthrough.
    pub d: DMatrix<f64>,
    /// Meaning of each state.
    pub states: Vec<StateKind>,
    /// Speed mode, where the position is not a state: the position increment
    /// `a((k+1)T) - a(kT) = inc_c x[k] + inc_d u[k]` as `(inc_c, inc_d)`; `None` in position mode.
    pub position_increment: Option<(DVector<f64>, DVector<f64>)>,
}

struct Prober<'a> {
    mode: LoopMode,
    plant: crate::plant::ZohPlant,
    cascade: &'a Cascade<f64>,
    nc: usize,
    position_like: [bool; CascadeState::<f64>::MAX_STATES],
}

impl Prober<'_> {
    fn np(&self) -> usize {
        match self.mode {
            LoopMode::Speed => 2,
            LoopMode::Position => 3,
        }
    }

    /// One exact step of plant + controller from the (reduced) state `x` and inputs `u`:
    /// `x_next` into `xn` (`np + nc` entries), the outputs and the position (increment) into `y`.
    fn step(&self, x: &[f64], u: [f64; 3], xn: &mut [f64], y: &mut [f64; 5]) {
        let np = self.np();
        let (m1, w) = (x[0], x[1]);
        let a = if np == 3 { x[2] } else { 0.0 };
        let mut xc = [0.0; CascadeState::<f64>::MAX_STATES];
        xc[..self.nc].copy_from_slice(&x[np..np + self.nc]);
        // Speed mode: a = 0 in the reduced frame, so relative entries are absolute ones.
        let mut st = CascadeState::default();
        st.import(self.cascade, &xc[..self.nc]);
        let am = a + u[INPUT_NOISE];
        let out = self.cascade.update(
            &mut st,
            CascadeInput {
                reference: u[INPUT_REFERENCE],
                position: am,
                // Ideal estimator: the measured acceleration torque m1 - m2 (friction off).
                measured_accel_torque: m1 - u[INPUT_LOAD],
                injected: 0.0,
            },
        );
        let m1r = out.output;
        st.export(self.cascade, &mut xc[..self.nc]);
        let p = &self.plant;
        let xp = nalgebra::Vector3::new(m1, w, a);
        let next = p.phi * xp + p.gamma_torque * m1r + p.gamma_load * u[INPUT_LOAD];
        xn[0] = next[0];
        xn[1] = next[1];
        if np == 3 {
            xn[2] = next[2];
        }
        for (i, v) in xc[..self.nc].iter().enumerate() {
            let shift = if np == 2 && self.position_like[i] {
                next[2]
            } else {
                0.0
            };
            xn[np + i] = v - shift;
        }
        // In speed mode the last is not an output of the loop: the position increment, split
        // off by `ClosedLoop::new`.
        *y = [
            m1r,
            m1,
            w,
            out.speed_meas,
            if np == 3 { a } else { next[2] },
        ];
    }
}

impl ClosedLoop {
    /// Builds the exact closed loop of `cascade` (its torque limit is ignored: small-signal loop)
    /// around the ZOH plant of `drive`.
    pub fn new(drive: &Drive, mode: LoopMode, cascade: &Cascade<f64>) -> Result<Self, DesignError> {
        drive.validate()?;
        Self::around(drive, mode, cascade, drive.zoh())
    }

    /// [`ClosedLoop::new`] around `plant`, the ZOH plant of `drive` (`drive.zoh()`, validated):
    /// a search that builds many loops on one drive discretizes it once.
    pub(crate) fn around(
        drive: &Drive,
        mode: LoopMode,
        cascade: &Cascade<f64>,
        plant: crate::plant::ZohPlant,
    ) -> Result<Self, DesignError> {
        let mut cascade = *cascade;
        cascade.speed_controller.output_limit = None;
        match (&cascade.mode, mode) {
            (stiction_control::Mode::Speed, LoopMode::Speed)
            | (stiction_control::Mode::Position(_), LoopMode::Position) => {}
            _ => {
                return Err(DesignError::OutOfRange {
                    field: "mode",
                    value: f64::NAN,
                    constraint: "the cascade's mode must match the analysed loop mode",
                });
            }
        }
        let nc = cascade.state_len();
        let mut position_like = [false; CascadeState::<f64>::MAX_STATES];
        CascadeState::default().position_like(&cascade, &mut position_like);
        let pr = Prober {
            mode,
            plant,
            cascade: &cascade,
            nc,
            position_like,
        };
        let np = pr.np();
        let n = np + nc;
        // Outputs (the position in position mode; in speed mode its increment, kept apart).
        let ny = if np == 3 { 5 } else { 4 };
        const MAX_ORDER: usize = 3 + CascadeState::<f64>::MAX_STATES;
        let zero = [0.0; MAX_ORDER];
        let (mut x0, mut y0) = ([0.0; MAX_ORDER], [0.0; 5]);
        pr.step(&zero[..n], [0.0; 3], &mut x0[..n], &mut y0);
        let (x0, y0) = (&x0[..n], &y0[..]);
        if x0.iter().chain(y0).any(|v| !v.is_finite()) {
            // 0 * inf in the plant or the controller coefficients.
            return Err(DesignError::Overflow {
                what: "the plant and controller step at rest",
                largest: f64::INFINITY,
            });
        }
        if x0.iter().chain(y0).any(|v| *v != 0.0) {
            return Err(DesignError::Numerical(
                "controller step is not linear (offset at zero)",
            ));
        }
        let mut a = DMatrix::zeros(n, n);
        let mut c = DMatrix::zeros(ny, n);
        let mut inc_c = DVector::zeros(n);
        let (mut xn, mut y) = ([0.0; MAX_ORDER], [0.0; 5]);
        let mut e = [0.0; MAX_ORDER];
        for j in 0..n {
            e[j] = 1.0;
            pr.step(&e[..n], [0.0; 3], &mut xn[..n], &mut y);
            e[j] = 0.0;
            a.column_mut(j).copy_from_slice(&xn[..n]);
            c.column_mut(j).copy_from_slice(&y[..ny]);
            inc_c[j] = y[4];
        }
        let mut b = DMatrix::zeros(n, 3);
        let mut d = DMatrix::zeros(ny, 3);
        let mut inc_d = DVector::zeros(3);
        for j in 0..3 {
            let mut u = [0.0; 3];
            u[j] = 1.0;
            pr.step(&zero[..n], u, &mut xn[..n], &mut y);
            b.column_mut(j).copy_from_slice(&xn[..n]);
            d.column_mut(j).copy_from_slice(&y[..ny]);
            inc_d[j] = y[4];
        }
        if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
            return Err(DesignError::Overflow {
                what: "the closed-loop matrix A or B",
                largest: a.iter().chain(b.iter()).fold(0.0, |m, v| m.max(v.abs())),
            });
        }
        let position_increment = (np == 2).then_some((inc_c, inc_d));
        let mut states = vec![StateKind::MotorTorque, StateKind::Speed];
        if np == 3 {
            states.push(StateKind::Position);
        }
        for (index, &p) in position_like[..nc].iter().enumerate() {
            states.push(StateKind::Controller {
                index,
                relative: np == 2 && p,
            });
        }
        Ok(Self {
            mode,
            sample_time: drive.sample_time,
            a,
            b,
            c,
            d,
            states,
            position_increment,
        })
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// The state vector `x` for a plant state `(m1, w, a)` and a controller state (primed or all
    /// zero), in this loop's order (speed mode: position-like entries minus `a`).
    pub fn state_vector(
        &self,
        cascade: &Cascade<f64>,
        plant: [f64; 3],
        controller: &CascadeState<f64>,
    ) -> DVector<f64> {
        let mut xc = [0.0; CascadeState::<f64>::MAX_STATES];
        let nc = controller.export(cascade, &mut xc);
        let mut pl = [false; CascadeState::<f64>::MAX_STATES];
        controller.position_like(cascade, &mut pl);
        let mut x = Vec::with_capacity(self.order());
        x.push(plant[0]);
        x.push(plant[1]);
        let relative = self.mode == LoopMode::Speed;
        if !relative {
            x.push(plant[2]);
        }
        for i in 0..nc {
            x.push(if relative && pl[i] {
                xc[i] - plant[2]
            } else {
                xc[i]
            });
        }
        DVector::from_vec(x)
    }

    /// Poles (eigenvalues of `A`) by balanced real Schur, sorted by decreasing `|z|`.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, DesignError> {
        eigenvalues_of(POLES_OF, &self.a)
    }

    /// Simulates `n` samples from `x0` with the input sequence `u(k)`; returns the outputs `y[k]`.
    pub fn simulate(
        &self,
        x0: &DVector<f64>,
        n: usize,
        mut u: impl FnMut(usize) -> [f64; 3],
    ) -> Vec<DVector<f64>> {
        let mut x = x0.clone();
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let uk = DVector::from_row_slice(&u(k));
            out.push(&self.c * &x + &self.d * &uk);
            x = &self.a * &x + &self.b * &uk;
        }
        out
    }

    /// `(zI - A)^-1 b` for the input column `input` at `z = exp(j w T)`, and that `z`.
    fn resolvent(
        &self,
        input: usize,
        omega: f64,
    ) -> Result<(DVector<Complex<f64>>, Complex<f64>), DesignError> {
        let n = self.order();
        let z = Complex::from_polar(1.0, omega * self.sample_time);
        let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            let dij = if i == j { z } else { Complex::new(0.0, 0.0) };
            dij - Complex::new(self.a[(i, j)], 0.0)
        });
        let bcol =
            DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(self.b[(i, input)], 0.0));
        let x = m
            .lu()
            .solve(&bcol)
            .ok_or(DesignError::Numerical("frequency on a pole"))?;
        Ok((x, z))
    }

    /// Frequency response `y_out/u_in` at `z = exp(j w T)`.
    pub fn frequency_response(
        &self,
        input: usize,
        output: usize,
        omega: f64,
    ) -> Result<Complex<f64>, DesignError> {
        let (x, _) = self.resolvent(input, omega)?;
        Ok(self.output_of(&x, input, output))
    }

    /// The response of `output` for the resolvent `x` of `input`.
    fn output_of(&self, x: &DVector<Complex<f64>>, input: usize, output: usize) -> Complex<f64> {
        let mut g = Complex::new(self.d[(output, input)], 0.0);
        for i in 0..self.order() {
            g += x[i] * self.c[(output, i)];
        }
        g
    }

    /// A speed loop's position response from its increment's response `g` at `z`: the sum of
    /// the increments, `g / (z - 1)`; refused at zero frequency.
    fn position_from_increment(g: Complex<f64>, z: Complex<f64>) -> Response {
        let den = z - Complex::new(1.0, 0.0);
        if den.norm() == 0.0 {
            return Err(DesignError::Numerical(
                "the position of a speed loop at zero frequency",
            ));
        }
        Ok(g / den)
    }

    /// Frequency response from `input` to the position `a(kT)` at `z = exp(j w T)`, in both
    /// modes: the output [`OUTPUT_POSITION`] in position mode; in speed mode, where the position
    /// is not a state, the response of its increment over `z - 1` (the sum of the increments).
    /// `w > 0` in speed mode (the position of a speed loop has its pole at `z = 1`).
    pub fn position_response(&self, input: usize, omega: f64) -> Result<Complex<f64>, DesignError> {
        let Some((inc_c, inc_d)) = &self.position_increment else {
            return self.frequency_response(input, OUTPUT_POSITION, omega);
        };
        let (x, z) = self.resolvent(input, omega)?;
        let mut g = Complex::new(inc_d[input], 0.0);
        for i in 0..x.len() {
            g += x[i] * inc_c[i];
        }
        Self::position_from_increment(g, z)
    }

    /// H2 norm (root of the sum of squared impulse-response samples) from `input` to `output`:
    /// `sqrt(D^2 + b' Wo b)`, `Wo = A' Wo A + c' c` (discrete Lyapunov). For white noise of variance
    /// `s^2` per sample at the input, the output's standard deviation is `s` times this.
    pub fn h2_norm(&self, input: usize, output: usize) -> Result<f64, DesignError> {
        let c = self.c.row(output).into_owned();
        let q = c.transpose() * &c;
        let wo = discrete_lyapunov(&self.a, &q)?;
        let b = self.b.column(input).into_owned();
        let dd = self.d[(output, input)];
        let v = dd * dd + (b.transpose() * wo * &b)[(0, 0)];
        if v.is_finite() && v >= 0.0 {
            Ok(v.sqrt())
        } else {
            Err(DesignError::Numerical("negative or non-finite H2 norm"))
        }
    }
}

impl ClosedLoop {
    /// The rms torque-reference noise `sigma_m1R` (per-unit torque) for white position noise of rms
    /// `position_noise_rms` per sample at [`INPUT_NOISE`] (it enters as `am[k] = a(kT) + n[k]`):
    /// the H2 gain to [`OUTPUT_TORQUE_REF`] times the noise rms. Exactly 0 without noise.
    pub fn torque_noise_rms(&self, position_noise_rms: f64) -> Result<f64, DesignError> {
        if position_noise_rms == 0.0 {
            return Ok(0.0);
        }
        Ok(self.h2_norm(INPUT_NOISE, OUTPUT_TORQUE_REF)? * position_noise_rms)
    }
}

/// The frequency responses of one input of a loop at many frequencies, from the Hessenberg form
/// of the balanced `A` computed once (`D^-1 A D = Q H Q^T`, `D` the balancing's powers of two,
/// nalgebra's Householder reduction): at each `z`, `zI - H` is upper Hessenberg, and an
/// elimination with partial pivoting between neighbouring rows (O(n^2)) replaces an LU
/// factorization of `zI - A` (O(n^3)). The input is taken as `Q^T D^-1 b` and the outputs as
/// `c D Q`, so the resolvent itself is never transformed back.
pub(crate) struct FrequencySweep<'a> {
    lp: &'a ClosedLoop,
    input: usize,
    /// `H`, row-major.
    h: Vec<f64>,
    /// `Q^T D^-1 b` of the input.
    b: Vec<f64>,
    /// `c D Q`, one row per output, row-major.
    c: Vec<f64>,
    /// `inc_c^T D Q` of the position increment (speed mode).
    inc: Option<Vec<f64>>,
    /// `zI - H` during the elimination, row-major.
    w: Vec<Complex<f64>>,
    /// The resolvent in the Hessenberg basis, `(zI - H)^-1 Q^T D^-1 b`, at the last `z`.
    y: Vec<Complex<f64>>,
    z: Complex<f64>,
}

impl<'a> FrequencySweep<'a> {
    /// The sweep of `input` of `lp`.
    pub(crate) fn new(lp: &'a ClosedLoop, input: usize) -> Result<Self, DesignError> {
        let n = lp.order();
        // Balanced first (D^-1 A D, powers of two): the loops' states differ in scale by orders
        // of magnitude, and the output's sum c x then cancels far less.
        let (a, s) = balanced_with_scaling(POLES_OF, &lp.a)?;
        let (q, h) = nalgebra::linalg::Hessenberg::new(a).unpack();
        let b = q.transpose() * DVector::from_fn(n, |i, _| lp.b[(i, input)] / s[i]);
        let c = DMatrix::from_fn(lp.c.nrows(), n, |o, i| lp.c[(o, i)] * s[i]) * &q;
        let inc = lp.position_increment.as_ref().map(|(inc_c, _)| {
            let inc_c = DVector::from_fn(n, |i, _| inc_c[i] * s[i]);
            (inc_c.transpose() * &q).iter().copied().collect()
        });
        Ok(FrequencySweep {
            lp,
            input,
            h: (0..n * n).map(|k| h[(k / n, k % n)]).collect(),
            b: b.iter().copied().collect(),
            c: (0..c.len()).map(|k| c[(k / n, k % n)]).collect(),
            inc,
            w: vec![Complex::new(0.0, 0.0); n * n],
            y: vec![Complex::new(0.0, 0.0); n],
            z: Complex::new(1.0, 0.0),
        })
    }

    /// Solves for the resolvent at `z = exp(j omega T)`.
    fn at(&mut self, omega: f64) -> Result<(), DesignError> {
        let n = self.y.len();
        let z = Complex::from_polar(1.0, omega * self.lp.sample_time);
        let (w, y) = (&mut self.w, &mut self.y);
        for (k, (wk, hk)) in w.iter_mut().zip(&self.h).enumerate() {
            let diag = if k / n == k % n {
                z
            } else {
                Complex::new(0.0, 0.0)
            };
            *wk = diag - *hk;
        }
        for (yk, bk) in y.iter_mut().zip(&self.b) {
            *yk = Complex::new(*bk, 0.0);
        }
        let singular = DesignError::Numerical("frequency on a pole");
        for k in 0..n.saturating_sub(1) {
            // Column k has one entry below the diagonal (row k + 1).
            if w[(k + 1) * n + k].norm_sqr() > w[k * n + k].norm_sqr() {
                for j in k..n {
                    w.swap(k * n + j, (k + 1) * n + j);
                }
                y.swap(k, k + 1);
            }
            let pivot = w[k * n + k];
            if pivot.norm_sqr() == 0.0 {
                return Err(singular);
            }
            let l = w[(k + 1) * n + k] / pivot;
            for j in k + 1..n {
                let u = w[k * n + j];
                w[(k + 1) * n + j] -= l * u;
            }
            let yk = y[k];
            y[k + 1] -= l * yk;
        }
        for k in (0..n).rev() {
            let mut s = y[k];
            for j in k + 1..n {
                s -= w[k * n + j] * y[j];
            }
            let pivot = w[k * n + k];
            if pivot.norm_sqr() == 0.0 {
                return Err(singular);
            }
            y[k] = s / pivot;
        }
        if y.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(singular);
        }
        self.z = z;
        Ok(())
    }

    /// `c y` for the row `c`, plus the feedthrough `d`.
    fn combine(&self, c: &[f64], d: f64) -> Complex<f64> {
        let mut g = Complex::new(d, 0.0);
        for (yi, ci) in self.y.iter().zip(c) {
            g += yi * *ci;
        }
        g
    }

    /// [`ClosedLoop::frequency_response`] of `output` and [`ClosedLoop::position_response`] of
    /// the sweep's input at `omega`, from one resolvent (up to rounding: an elimination in the
    /// Hessenberg basis instead of an LU factorization in the loop's). The position's own error (a
    /// speed loop at zero frequency) is the second value's.
    pub(crate) fn output_and_position_response(
        &mut self,
        output: usize,
        omega: f64,
    ) -> Result<(Complex<f64>, Response), DesignError> {
        self.at(omega)?;
        let n = self.y.len();
        let (lp, input) = (self.lp, self.input);
        let row = |o: usize| &self.c[o * n..(o + 1) * n];
        let g = self.combine(row(output), lp.d[(output, input)]);
        let position = match (&self.inc, &lp.position_increment) {
            (Some(inc), Some((_, inc_d))) => {
                ClosedLoop::position_from_increment(self.combine(inc, inc_d[input]), self.z)
            }
            _ => Ok(self.combine(row(OUTPUT_POSITION), lp.d[(OUTPUT_POSITION, input)])),
        };
        Ok((g, position))
    }
}

/// Stability and damping of the exact discrete loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopCheck {
    /// Poles, sorted by decreasing `|z|`.
    pub poles: Vec<Complex<f64>>,
    /// Largest `|z|`.
    pub max_pole_magnitude: f64,
    /// Damping ratio of the dominant pole (largest `|z|`), from `s = ln(z)/T`.
    pub dominant_damping: f64,
    /// The dominant complex pair: its upper pole (largest `|z|` with `Im z > 0`), if any.
    pub dominant_pair: Option<Complex<f64>>,
    /// Damping ratio of `dominant_pair`.
    pub dominant_pair_damping: Option<f64>,
    /// Least damping ratio among the significant poles (`|z| >= SIGNIFICANT_POLE`).
    pub least_damping: f64,
    /// `|z|` of that least damped pole.
    pub least_damped_magnitude: f64,
    /// The acceptance limit used.
    pub min_damping: f64,
    /// `max_pole_magnitude < 1` and `least_damping >= min_damping`.
    pub accepted: bool,
}

impl LoopCheck {
    /// Evaluates the poles of `lp`.
    pub fn of(lp: &ClosedLoop, min_damping: f64) -> Result<Self, DesignError> {
        Ok(Self::of_poles(lp.poles()?, lp.sample_time, min_damping))
    }

    /// [`LoopCheck::of`], or `None` when the loop is proven unstable without its poles
    /// ([`certainly_unstable`]): refused either way, at a fraction of the cost of a real Schur
    /// form. The check, when there is one, is [`LoopCheck::of`]'s bit for bit.
    pub fn unless_unstable(lp: &ClosedLoop, min_damping: f64) -> Result<Option<Self>, DesignError> {
        let b = balanced(POLES_OF, &lp.a)?;
        if certainly_unstable(&b) {
            return Ok(None);
        }
        let poles = eigenvalues_of_balanced(b)?;
        Ok(Some(Self::of_poles(poles, lp.sample_time, min_damping)))
    }

    /// The check of the poles `poles` (sorted by decreasing `|z|`) of a loop sampled at `t`.
    pub(crate) fn of_poles(poles: Vec<Complex<f64>>, t: f64, min_damping: f64) -> Self {
        let max_pole_magnitude = poles.first().map_or(0.0, |p| p.norm());
        let dominant_damping = poles.first().map_or(1.0, |p| discrete_damping(*p, t));
        let mut least_damping = 1.0;
        let mut least_damped_magnitude = 0.0;
        for p in &poles {
            if p.norm() >= SIGNIFICANT_POLE {
                let z = discrete_damping(*p, t);
                if z < least_damping {
                    least_damping = z;
                    least_damped_magnitude = p.norm();
                }
            }
        }
        let dominant_pair = poles.iter().copied().find(|p| p.im > 0.0);
        let dominant_pair_damping = dominant_pair.map(|p| discrete_damping(p, t));
        let accepted = max_pole_magnitude < 1.0 && least_damping >= min_damping;
        Self {
            poles,
            max_pole_magnitude,
            dominant_damping,
            dominant_pair,
            dominant_pair_damping,
            least_damping,
            least_damped_magnitude,
            min_damping,
            accepted,
        }
    }

    /// `Ok` when accepted, else the error saying why.
    pub fn require(&self, structure: &str) -> Result<(), DesignError> {
        if self.max_pole_magnitude >= 1.0 {
            return Err(DesignError::Unstable {
                structure: structure.to_string(),
                max_pole_magnitude: self.max_pole_magnitude,
            });
        }
        if self.least_damping < self.min_damping {
            return Err(DesignError::PoorlyDamped {
                structure: structure.to_string(),
                damping: self.least_damping,
                limit: self.min_damping,
                pole_magnitude: self.least_damped_magnitude,
            });
        }
        Ok(())
    }
}

/// Builds the loop of `cascade` and checks it.
pub fn check(
    drive: &Drive,
    mode: LoopMode,
    cascade: &Cascade<f64>,
    min_damping: f64,
) -> Result<LoopCheck, DesignError> {
    LoopCheck::of(&ClosedLoop::new(drive, mode, cascade)?, min_damping)
}
