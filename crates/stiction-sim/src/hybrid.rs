//! Exact stick-slip integration of the plant between two instants with a constant input `u`.
//!
//! Modes: [`FrictionMode::Stuck`] (speed exactly 0, position constant, `m1` follows its exact
//! exponential), [`FrictionMode::Forward`] / [`FrictionMode::Backward`] (slip on one branch of the
//! friction curve, Dormand-Prince 8(5,3) with error control; where the slip dynamics are stiff
//! the current loop exactly and Dormand-Prince 5(4) or RODAS4 on the mechanics), [`FrictionMode::Free`] (no friction model), [`FrictionMode::Dynamic`] (LuGre,
//! Rosenbrock 4(3)). Every mode switch is located inside
//! the step: breakaway by bisection on the analytic stick solution (or in closed form for a
//! piecewise-constant load), the slip end `w = 0` by safeguarded Newton iteration on re-integrated
//! steps, each to [`IntegratorConfig::event_tolerance`]. Integration also stops at every breakpoint
//! of the load signal.

use std::time::Instant;

use crate::error::{LikelyCause, ParamError, SimError, WorkKind, positive};
use crate::friction::{Friction, LuGre};
use crate::ode;
use crate::plant::{InitialState, Plant};
use crate::signal::Signal;

/// Friction mode of the plant at an instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrictionMode {
    /// `w = 0` exactly, friction balances the net torque (`|m1 - m2 - m_cog| <= mS`).
    Stuck,
    /// Slip on the forward branch (`w >= 0`).
    Forward,
    /// Slip on the backward branch (`w <= 0`).
    Backward,
    /// No friction model (no stick mode).
    Free,
    /// Dynamic (LuGre) friction: no stick mode, bristle state instead.
    Dynamic,
}

impl FrictionMode {
    /// Numeric code for tables: Stuck 0, Forward 1, Backward -1, Free 2, Dynamic 3.
    pub fn code(self) -> i8 {
        match self {
            FrictionMode::Stuck => 0,
            FrictionMode::Forward => 1,
            FrictionMode::Backward => -1,
            FrictionMode::Free => 2,
            FrictionMode::Dynamic => 3,
        }
    }
    fn direction(self) -> f64 {
        match self {
            FrictionMode::Forward => 1.0,
            FrictionMode::Backward => -1.0,
            _ => 0.0,
        }
    }
}

/// Plant state: motor torque `m1`, speed `w`, position `a`, LuGre bristle deflection `z`, mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Motor torque `m1`, per-unit.
    pub m1: f64,
    /// Speed `w`, per-unit (exactly 0 while stuck).
    pub w: f64,
    /// Position `a`, per-unit.
    pub a: f64,
    /// LuGre bristle deflection `z` (0 for static models).
    pub z: f64,
    /// Friction mode.
    pub mode: FrictionMode,
}

/// Accuracy settings of the integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorConfig {
    /// Relative tolerance of the local error per step, `> 0`. Default `1e-8`.
    pub rtol: f64,
    /// Absolute tolerance (per-unit) of the local error per step, `> 0`. Default `1e-11`.
    pub atol: f64,
    /// Fixed step size in s instead of error control (for convergence studies); each interval
    /// between stops is split into equal steps of at most this size. Default `None`.
    pub fixed_step: Option<f64>,
    /// Time tolerance in s of located events (breakaway, `w` reaching 0), `> 0`. Default `1e-12`.
    pub event_tolerance: f64,
    /// Maximum number of mode switches inside one call (one sampling interval), `>= 1`. Default 1000.
    pub max_events_per_sample: u32,
    /// Integrator of the slip phases (static friction models). Default
    /// [`SlipIntegrator::Auto`].
    pub slip_integrator: SlipIntegrator,
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-11,
            fixed_step: None,
            event_tolerance: 1e-12,
            max_events_per_sample: 1000,
            slip_integrator: SlipIntegrator::Auto,
        }
    }
}

/// Which method integrates a slip phase that has no closed form.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SlipIntegrator {
    /// Per step, by the rates of the slip dynamics against the interval length `T` (the sampling
    /// time), with the limit `STIFF_SLIP_RATIO / T`:
    /// - `|d mf/dw|/TM` above it (stiff friction, e.g. a tiny `TM`): the current loop exactly and
    ///   RODAS4 on the mechanics (`w`, `a`);
    /// - else `1/Tei` above it (a current loop much faster than the sampling): the current loop
    ///   exactly and Dormand-Prince 5(4) on the mechanics;
    /// - else Dormand-Prince 8(5,3) on `(m1, w, a)` (the project's drives: `T/Tei <= 4`).
    #[default]
    Auto,
    /// Always Dormand-Prince 8(5,3) on `(m1, w, a)` (explicit: its steps shrink to about `Tei` when
    /// the current loop is far faster than the sampling).
    Explicit,
    /// Always the current loop exactly and RODAS4 (L-stable, linearly implicit, order 4(3)) on
    /// the mechanics.
    Stiff,
}

/// The method of one slip step.
/// The constant input of one slip interval: the integrator, the torque reference `u` held over
/// it, and the direction of slip (`+1` forward, `-1` backward, `0` free).
#[derive(Clone, Copy, Debug)]
struct Slip {
    method: SlipStep,
    u: f64,
    dir: f64,
}

/// Where a step starts: the time, the state `(m1, w, a)` and its derivative there.
#[derive(Clone, Copy, Debug)]
struct StepStart<'a> {
    t: f64,
    y: &'a [f64; 3],
    f: &'a [f64; 3],
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SlipStep {
    /// Dormand-Prince 8(5,3) on `(m1, w, a)`.
    Explicit,
    /// Current loop exact, Dormand-Prince 5(4) on the mechanics (each stage also evaluates the
    /// current loop's transient: the lower order is cheaper there).
    SplitExplicit,
    /// Current loop exact, RODAS4 on the mechanics.
    SplitImplicit,
}

impl SlipStep {
    /// The step controller's factor `0.9 err^(-1/q)` in `[0.2, 5]`, `q` the order of the method's
    /// error estimate in `h`: 8 for DOP853 and 4 for RODAS4 by square roots, 5 for Dormand-Prince
    /// 5(4) by `powf` unless the clamp decides (`(0.9/5)^5 = 1.9e-4`).
    #[inline]
    fn step_factor(self, err: f64) -> f64 {
        match self {
            SlipStep::Explicit => (0.9 / err.sqrt().sqrt().sqrt()).clamp(0.2, 5.0),
            SlipStep::SplitExplicit if err < 1.9e-4 => 5.0,
            SlipStep::SplitExplicit => (0.9 * err.powf(-0.2)).clamp(0.2, 5.0),
            SlipStep::SplitImplicit => (0.9 / err.sqrt().sqrt()).clamp(0.2, 5.0),
        }
    }
}

/// The limit of [`SlipIntegrator::Auto`]: a rate (`1/Tei` or `|d mf/dw|/TM`) times the interval `T`
/// above this makes a slip step stiff. Dormand-Prince 8(5,3) on `(m1, w, a)` (real stability
/// boundary `h rate = 6.4`) would then need more than `T rate / 6.4 = 1.6` steps per interval for
/// stability alone, and many more for accuracy once the rate's mode is excited. The project's
/// drives have `T/Tei = 2` or `4` and a default Stribeck curve `T max|d mf/dw| / TM = 0.26` or
/// `0.51`: they keep the explicit path.
pub const STIFF_SLIP_RATIO: f64 = 10.0;

/// How often (in work units, see [`Hybrid::work`]) a set deadline is compared with the clock.
pub const DEADLINE_CHECK_INTERVAL: u64 = 1024;

impl IntegratorConfig {
    /// Checks every parameter once.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("integrator.rtol", self.rtol)?;
        positive("integrator.atol", self.atol)?;
        if let Some(h) = self.fixed_step {
            positive("integrator.fixed_step", h)?;
        }
        positive("integrator.event_tolerance", self.event_tolerance)?;
        if self.max_events_per_sample == 0 {
            return Err(ParamError::new(
                "integrator.max_events_per_sample",
                ">= 1",
                0.0,
            ));
        }
        Ok(())
    }
}

/// The hybrid integrator for one plant and friction model. Holds the step-size memory between calls.
#[derive(Clone, Debug)]
pub struct Hybrid<'p, F: Friction> {
    plant: &'p Plant,
    friction: &'p F,
    cfg: IntegratorConfig,
    breakaway: Option<f64>,
    lugre: Option<LuGre>,
    /// `(mC, kv)` when the slip dynamics is linear (affine friction branch, no cogging) and has a
    /// closed-form solution.
    linear: Option<(f64, f64)>,
    load_constant: bool,
    load_linear: bool,
    /// No load torque and no cogging (`m2 = m_cog = +0` everywhere): the slip right-hand side
    /// leaves out their subtraction, which changes no bit (`x - 0 = x`).
    unloaded: bool,
    inv_tei: f64,
    inv_tm: f64,
    inv_tb: f64,
    /// `sup |d mf/dw| / TM` of the friction model (infinite if unknown).
    slope_bound_over_tm: f64,
    /// Length of the current `advance` interval (the sampling time in a run).
    interval: f64,
    h: f64,
    /// Upper bound of the first step of the next slip phase: the controller's proposal after the
    /// first step of the last one (`INFINITY` before any). A phase starts where the input has just
    /// jumped (a new sample, a breakaway), so the step memory from the smooth end of the last
    /// interval would be rejected there; the last start's proposal is not.
    h_first: f64,
    events: u32,
    last_event: Option<(f64, FrictionMode)>,
    /// Number of accepted integration steps so far (diagnostics).
    pub steps: u64,
    /// Number of rejected integration steps so far (diagnostics).
    pub rejected: u64,
    /// Accepted slip steps with the current loop taken exactly so far (diagnostics: the stiff
    /// path of [`SlipIntegrator`]).
    pub stiff_slip_steps: u64,
    /// Work spent so far by kind (indexed by `WorkKind as usize`).
    work: [u64; WorkKind::COUNT],
    total_work: u64,
    max_work: u64,
    deadline: Option<Instant>,
    /// Total work at which the budget and the deadline are checked next.
    next_check: u64,
}

impl<'p, F: Friction> Hybrid<'p, F> {
    /// Builds the integrator, validating the plant, the friction model and the settings.
    pub fn new(
        plant: &'p Plant,
        friction: &'p F,
        cfg: IntegratorConfig,
    ) -> Result<Self, ParamError> {
        plant.validate()?;
        friction.validate()?;
        cfg.validate()?;
        Ok(Self {
            plant,
            friction,
            cfg,
            breakaway: friction.breakaway(),
            lugre: friction.lugre().copied(),
            linear: match friction.affine_slip() {
                // the closed form has two distinct rates 1/Tei and kv/TM
                Some((mc, kv))
                    if plant.cogging.is_none()
                        && (kv / plant.tm - 1.0 / plant.tei).abs() > 1e-6 / plant.tei =>
                {
                    Some((mc, kv))
                }
                _ => None,
            },
            load_constant: plant.load.is_piecewise_constant(),
            load_linear: plant.load.is_piecewise_linear(),
            unloaded: plant.cogging.is_none()
                && matches!(plant.load, Signal::Constant(v) if v.to_bits() == 0),
            inv_tei: 1.0 / plant.tei,
            inv_tm: 1.0 / plant.tm,
            inv_tb: 1.0 / plant.tb,
            slope_bound_over_tm: friction.slip_slope_bound() / plant.tm,
            interval: 0.0,
            h: plant.tei * 0.1,
            h_first: f64::INFINITY,
            events: 0,
            last_event: None,
            steps: 0,
            rejected: 0,
            stiff_slip_steps: 0,
            work: [0; WorkKind::COUNT],
            total_work: 0,
            max_work: u64::MAX,
            deadline: None,
            next_check: 0,
        })
    }

    /// Bounds the work of all later calls: at most `max_work` work units in total (see
    /// [`Hybrid::work`]), else [`SimError::StepBudget`]; and, if set, the `deadline`, compared with
    /// the clock every [`DEADLINE_CHECK_INTERVAL`] work units (and at the first one), else
    /// [`SimError::Deadline`]. Default: unbounded, no deadline.
    pub fn set_budget(&mut self, max_work: u64, deadline: Option<Instant>) {
        self.max_work = max_work;
        self.deadline = deadline;
        self.next_check = self.total_work;
    }

    /// Work spent so far: every integration step attempt (accepted or rejected, DOP853 or
    /// RODAS4), every evaluation of an event search (zero-speed location, dip search, breakaway
    /// search) and every stick phase or closed-form slip piece counts one unit.
    pub fn work(&self) -> u64 {
        self.total_work
    }

    /// Work spent so far of one kind.
    pub fn work_of(&self, kind: WorkKind) -> u64 {
        self.work[kind as usize]
    }

    /// Adds `n` work units of `kind` and, when due, checks the budget and the deadline.
    #[inline]
    fn spend(&mut self, kind: WorkKind, n: u64, t: f64) -> Result<(), SimError> {
        self.work[kind as usize] += n;
        self.total_work = self.total_work.saturating_add(n);
        if self.total_work >= self.next_check {
            self.check_budget(t)?;
        }
        Ok(())
    }

    /// The likely cause of an exhausted budget whose work went mostly into `mostly`.
    fn likely_cause(&self, mostly: WorkKind) -> LikelyCause {
        let (tei, tm, sample_time) = (self.plant.tei, self.plant.tm, self.interval);
        let fast = |rate: f64| rate * sample_time > STIFF_SLIP_RATIO;
        let slip_rate = self.inv_tei.max(self.slope_bound_over_tm);
        let cogging_rate = self.plant.cogging.as_ref().map_or(0.0, |c| {
            (core::f64::consts::TAU * c.periods_per_unit * c.amplitude * self.inv_tm * self.inv_tb)
                .abs()
                .sqrt()
        });
        if mostly == WorkKind::Events {
            LikelyCause::Chattering { sample_time }
        } else if mostly == WorkKind::Slip && fast(slip_rate) {
            LikelyCause::StiffSlip {
                tei,
                tm,
                sample_time,
            }
        } else if fast(cogging_rate) {
            LikelyCause::FastCogging {
                periods_per_unit: self.plant.cogging.map_or(0.0, |c| c.periods_per_unit),
                sample_time,
            }
        } else if let crate::Signal::Sine { frequency_hz, .. } = self.plant.load
            && frequency_hz * sample_time > 1.0
        {
            LikelyCause::FastLoad {
                frequency_hz,
                sample_time,
            }
        } else {
            LikelyCause::Unresolved {
                tei,
                tm,
                sample_time,
            }
        }
    }

    #[cold]
    fn check_budget(&mut self, t: f64) -> Result<(), SimError> {
        if self.total_work > self.max_work {
            let mostly = WorkKind::ALL
                .into_iter()
                .max_by_key(|k| self.work[*k as usize])
                .unwrap_or(WorkKind::Slip);
            return Err(SimError::StepBudget {
                limit: self.max_work,
                time: t,
                mostly,
                cause: self.likely_cause(mostly),
            });
        }
        if let Some(d) = self.deadline
            && Instant::now() >= d
        {
            return Err(SimError::Deadline {
                time: t,
                work: self.total_work,
            });
        }
        let next = if self.deadline.is_some() {
            self.total_work.saturating_add(DEADLINE_CHECK_INTERVAL)
        } else {
            u64::MAX
        };
        self.next_check = next.min(self.max_work.saturating_add(1));
        Ok(())
    }

    /// The plant state for an initial condition: `Stuck` if the model can stick, `w = 0` and the net
    /// torque at `t` is within `mS`; otherwise the slip branch of the sign of `w` (or of the net torque).
    pub fn initial_state(&self, init: &InitialState, t: f64) -> PlantState {
        let mut s = PlantState {
            m1: init.torque,
            w: init.speed,
            a: init.position,
            z: init.bristle,
            mode: FrictionMode::Free,
        };
        s.mode = if self.lugre.is_some() {
            FrictionMode::Dynamic
        } else if let Some(ms) = self.breakaway {
            let net = self.net(t, s.m1, s.a);
            if s.w > 0.0 || (s.w == 0.0 && net > ms) {
                FrictionMode::Forward
            } else if s.w < 0.0 || net < -ms {
                FrictionMode::Backward
            } else {
                FrictionMode::Stuck
            }
        } else {
            FrictionMode::Free
        };
        if s.mode != FrictionMode::Dynamic {
            s.z = 0.0;
        }
        s
    }

    /// Net driving torque `m1 - m2(t) - m_cog(a)`.
    #[inline]
    pub fn net(&self, t: f64, m1: f64, a: f64) -> f64 {
        m1 - self.plant.load.value(t) - self.plant.cogging_torque(a)
    }

    /// Friction torque `mf` in state `s` at time `t` (while stuck: the balancing torque).
    pub fn friction_torque(&self, t: f64, s: &PlantState) -> f64 {
        match s.mode {
            FrictionMode::Stuck => self.net(t, s.m1, s.a),
            FrictionMode::Forward | FrictionMode::Backward => {
                self.friction.slip(s.w, s.mode.direction())
            }
            FrictionMode::Free => 0.0,
            FrictionMode::Dynamic => self.lugre.as_ref().map_or(0.0, |l| l.torque(s.w, s.z)),
        }
    }

    /// Advances `s` from `t0` to `t1 > t0` with the constant (already limited) torque reference `u`.
    pub fn advance(
        &mut self,
        s: &mut PlantState,
        u: f64,
        t0: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        self.events = 0;
        self.interval = t1 - t0;
        let mut t = t0;
        while t < t1 {
            // Stop at the load's next non-smooth instant inside the interval.
            let stop = match self.plant.load.next_breakpoint(t) {
                Some(b) if b < t1 => b,
                _ => t1,
            };
            while t < stop {
                t = match s.mode {
                    FrictionMode::Stuck => self.stuck(s, u, t, stop)?,
                    FrictionMode::Forward | FrictionMode::Backward | FrictionMode::Free => {
                        match self.linear {
                            Some((mc, kv)) if self.load_constant => {
                                self.slip_exact(s, u, t, stop, mc, kv)?
                            }
                            _ => self.slip(s, u, t, stop)?,
                        }
                    }
                    FrictionMode::Dynamic => match self.lugre {
                        Some(l) => self.dynamic(&l, s, u, t, stop)?,
                        // A caller-built state (the fields are public) can claim the dynamic mode
                        // for a static model: an input error, not a panic.
                        None => {
                            return Err(SimError::Param(ParamError::new(
                                "state.mode",
                                "Dynamic only with the LuGre friction model (code 3)",
                                f64::from(FrictionMode::Dynamic.code()),
                            )));
                        }
                    },
                };
            }
            // A load step may end a stick phase: `stuck` checks the net torque at the start of the
            // next piece.
            t = stop;
        }
        if !(s.m1.is_finite() && s.w.is_finite() && s.a.is_finite() && s.z.is_finite()) {
            return Err(SimError::NonFinite {
                what: "plant state",
                time: t1,
            });
        }
        Ok(())
    }

    /// The last mode switch so far: its time in s and the mode entered.
    pub fn last_event(&self) -> Option<(f64, FrictionMode)> {
        self.last_event
    }

    fn count_event(&mut self, t: f64, mode: FrictionMode) -> Result<(), SimError> {
        self.last_event = Some((t, mode));
        self.events += 1;
        if self.events > self.cfg.max_events_per_sample {
            return Err(SimError::TooManyEvents {
                limit: self.cfg.max_events_per_sample,
                time: t,
            });
        }
        Ok(())
    }

    /// Resolves a switch exactly at `t`: a stuck state whose net torque already exceeds `mS` (after a
    /// load step at `t`) breaks away now.
    pub fn settle(&mut self, s: &mut PlantState, t: f64) {
        if s.mode == FrictionMode::Stuck {
            self.check_breakaway_now(s, t);
            if s.mode != FrictionMode::Stuck {
                self.last_event = Some((t, s.mode));
            }
        }
    }

    fn check_breakaway_now(&self, s: &mut PlantState, t: f64) {
        let ms = self.breakaway.unwrap_or(0.0);
        let net = self.net(t, s.m1, s.a);
        if net > ms {
            s.mode = FrictionMode::Forward;
        } else if net < -ms {
            s.mode = FrictionMode::Backward;
        }
    }

    /// Stick phase on `[t, end]`: exact solution, breakaway located. Returns the time reached.
    fn stuck(&mut self, s: &mut PlantState, u: f64, t: f64, end: f64) -> Result<f64, SimError> {
        self.spend(WorkKind::ClosedForm, 1, t)?;
        let ms = self.breakaway.unwrap_or(0.0);
        let m10 = s.m1;
        let c = m10 - u;
        let tei = self.plant.tei;
        let load = &self.plant.load;
        let cog = self.plant.cogging_torque(s.a);
        let m1_at = |tau: f64| u + c * (-tau / tei).exp();
        let excess = |tau: f64| (m1_at(tau) - load.value(t + tau) - cog).abs() - ms;
        let span = end - t;
        if excess(0.0) > 0.0 {
            // Already beyond mS (e.g. after a load step): break away at once.
            self.check_breakaway_now(s, t);
            if s.mode != FrictionMode::Stuck {
                self.count_event(t, s.mode)?;
                return Ok(t);
            }
        }
        let mut evals = 0u64; // evaluations of the breakaway search
        let breakaway = if self.load_constant {
            // m1 is monotone from m1_0 towards u: it leaves [L - mS, L + mS] through one level.
            let l = load.value(t) + cog;
            let target = if c < 0.0 { l + ms } else { l - ms };
            let ratio = if c == 0.0 { 0.0 } else { (target - u) / c };
            if ratio > 0.0 && ratio <= 1.0 {
                let tau = -tei * ratio.ln();
                if tau <= span {
                    // Closed form up to rounding; make sure the excess is reached (|net| > mS).
                    let mut tau = tau.max(0.0);
                    let mut k = 0;
                    while excess(tau) <= 0.0 && k < 64 && tau < span {
                        tau = (tau + self.cfg.event_tolerance * 0.01).min(span);
                        k += 1;
                    }
                    evals += k;
                    if excess(tau) > 0.0 { Some(tau) } else { None }
                } else {
                    None
                }
            } else {
                None
            }
        } else {
            // Candidate points splitting [0, span]. For an affine load the net torque (exponential +
            // affine) has at most one extremum, found in closed form, so each piece is monotone and a
            // crossing shows at its end. For a curved load (sine, trapezoid) the pieces (16 per
            // interval, at least 64 per sine period) are searched with the curvature bound
            // |net''| <= |m1_0 - u|/Tei^2 + max|m2''|: a piece whose ends are below mS by more than
            // M2 width^2 / 8 cannot cross inside; others are halved, left first. Only an excursion
            // above mS narrower than the event tolerance can be missed.
            let mut cands = [0.0f64; 72];
            let mut n = 0;
            let curvature = if self.load_linear {
                let q = load.derivative(t + 0.5 * span);
                // d/dtau net = -(c/Tei) e^{-tau/Tei} - q = 0
                if c != 0.0 {
                    let e = -q * tei / c;
                    if e > 0.0 && e < 1.0 {
                        let tau = -tei * e.ln();
                        if tau > 0.0 && tau < span {
                            cands[n] = tau;
                            n += 1;
                        }
                    }
                }
                None
            } else {
                let per = match load {
                    crate::Signal::Sine { frequency_hz, .. } => {
                        (span * frequency_hz * 64.0).ceil() as usize
                    }
                    _ => 0,
                };
                let m = per.clamp(16, 71);
                for i in 1..m {
                    cands[n] = span * i as f64 / m as f64;
                    n += 1;
                }
                Some(c.abs() / (tei * tei) + load.curvature_bound())
            };
            cands[n] = span;
            n += 1;
            let tol = self.cfg.event_tolerance;
            let mut lo = 0.0;
            let mut e_lo = excess(0.0);
            let mut found = None;
            let mut budget = 4096u32;
            for &cand in &cands[..n] {
                let e_c = excess(cand);
                if let Some(m2) = curvature {
                    if let Some(tau) =
                        first_crossing(&excess, lo, cand, e_lo, e_c, m2, tol, &mut budget)
                    {
                        found = Some(tau);
                        break;
                    }
                } else if e_c > 0.0 {
                    // bisection keeps excess(lo) <= 0 < excess(hi)
                    let mut hi = cand;
                    while hi - lo > tol {
                        let mid = 0.5 * (lo + hi);
                        if mid <= lo || mid >= hi {
                            break;
                        }
                        evals += 1;
                        if excess(mid) > 0.0 {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    found = Some(hi);
                    break;
                }
                lo = cand;
                e_lo = e_c;
            }
            evals += n as u64 + u64::from(4096 - budget);
            found
        };
        self.spend(WorkKind::Events, evals, t)?;
        match breakaway {
            Some(tau) => {
                let tb = if tau >= span { end } else { t + tau };
                s.m1 = m1_at(tau);
                let net = s.m1 - load.value(tb) - cog;
                s.mode = if net > 0.0 {
                    FrictionMode::Forward
                } else {
                    FrictionMode::Backward
                };
                self.count_event(tb, s.mode)?;
                Ok(tb)
            }
            None => {
                s.m1 = m1_at(span);
                Ok(end)
            }
        }
    }

    // Forced inline (with `SlipRhs`, `LugreRhs`): the stages of a step then share common
    // subexpressions such as the friction's exponential.
    #[inline(always)]
    fn rhs_slip(&self, t: f64, y: &[f64; 3], u: f64, dir: f64) -> [f64; 3] {
        let mf = self.friction.slip(y[1], dir);
        // The speed's rate is the end of each stage's chain of dependent operations: without
        // load and cogging, two subtractions of +0 less.
        let net = if self.unloaded {
            y[0] - mf
        } else {
            let m2 = self.plant.load.value_inlined(t);
            let cog = self.plant.cogging_torque(y[2]);
            y[0] - mf - m2 - cog
        };
        [
            (u - y[0]) * self.inv_tei,
            net * self.inv_tm,
            y[1] * self.inv_tb,
        ]
    }

    #[inline]
    fn error_norm<const N: usize>(&self, y0: &[f64; N], y1: &[f64; N], e: &[f64; N]) -> f64 {
        let mut sum = 0.0;
        for i in 0..N {
            let sc = self.cfg.atol + self.cfg.rtol * y0[i].abs().max(y1[i].abs());
            let r = e[i] / sc;
            sum += r * r;
        }
        (sum / N as f64).sqrt()
    }

    /// Next step size within `[t, end]`.
    #[inline]
    fn step_size(&self, t: f64, end: f64) -> f64 {
        let rest = end - t;
        match self.cfg.fixed_step {
            Some(hf) => rest / (rest / hf - 1e-9).ceil().max(1.0),
            None => {
                // Stretch the last step up to 10 % instead of leaving a sliver.
                if self.h * 1.1 >= rest { rest } else { self.h }
            }
        }
    }

    /// The method of every slip step of the current interval when it does not depend on the
    /// speed (always on the project's drives: then the explicit path pays nothing per step).
    fn fixed_slip_method(&self) -> Option<SlipStep> {
        let limit = STIFF_SLIP_RATIO / self.interval;
        match self.cfg.slip_integrator {
            SlipIntegrator::Explicit => Some(SlipStep::Explicit),
            SlipIntegrator::Stiff => Some(SlipStep::SplitImplicit),
            SlipIntegrator::Auto if self.slope_bound_over_tm <= limit => {
                Some(if self.inv_tei > limit {
                    SlipStep::SplitExplicit
                } else {
                    SlipStep::Explicit
                })
            }
            SlipIntegrator::Auto => None,
        }
    }

    /// The method of a slip step of the current interval from speed `w` under
    /// [`SlipIntegrator::Auto`] when the friction's slope bound could make it stiff (else
    /// [`Hybrid::fixed_slip_method`] decides).
    fn slip_method(&self, w: f64, dir: f64) -> SlipStep {
        let limit = STIFF_SLIP_RATIO / self.interval;
        if self.friction.slip_slope(w, dir).abs() * self.inv_tm > limit {
            SlipStep::SplitImplicit
        } else if self.inv_tei > limit {
            SlipStep::SplitExplicit
        } else {
            SlipStep::Explicit
        }
    }

    /// One slip step of size `h` from `(t, y)` with `f0 = f(t, y)` (`StepOut::f` is `f` at the
    /// end, the next step's `f0`; `StepOut::err` the local error estimate). `None` if the RODAS4
    /// matrix is singular at this `h`.
    ///
    /// [`SlipStep::Explicit`]: Dormand-Prince 8(5,3) on `(m1, w, a)`. The split steps take the
    /// current loop exactly, `m1 = u + d E`, `d = m1(t) - u`, `E = exp(-tau/Tei)`, and integrate
    /// the mechanics in the variables `v = w - phi`, `b = a - psi` that remove its transient
    /// exactly: `phi = (d Tei/TM)(1 - E)`, `psi = (d Tei/(TM TB))(tau - Tei (1 - E))`, so
    ///
    /// ```text
    /// TM dv/dtau = u - mf(v + phi) - m2(t + tau) - m_cog(b + psi),   TB db/dtau = v
    /// ```
    ///
    /// has no `1/Tei` rate (the current loop only shifts the friction's and cogging's arguments by
    /// at most `|d| Tei/TM`), by Dormand-Prince 5(4) or RODAS4 (Jacobian at the step start).
    #[inline]
    fn slip_step(&self, s: Slip, from: StepStart<'_>, h: f64) -> Option<ode::StepOut<3>> {
        if s.method == SlipStep::Explicit {
            Some(self.explicit_step(s, from, h))
        } else {
            self.split_step(s, from, h)
        }
    }

    /// One Dormand-Prince 8(5,3) step on `(m1, w, a)`, the right-hand side inlined into every
    /// stage ([`SlipRhs`]: a closure there ends up called per stage, about 20 % more
    /// instructions on the benches).
    #[inline]
    fn explicit_step(&self, s: Slip, from: StepStart<'_>, h: f64) -> ode::StepOut<3> {
        let (Slip { u, dir, .. }, StepStart { t, y, f: f0 }) = (s, from);
        ode::dop853(&mut SlipRhs { hy: self, u, dir }, t, y, f0, h)
    }

    /// The split slip step of [`Hybrid::slip_step`] (`implicit`: RODAS4 on the mechanics).
    #[inline(never)]
    fn split_step(&self, s: Slip, from: StepStart<'_>, h: f64) -> Option<ode::StepOut<3>> {
        let implicit = s.method == SlipStep::SplitImplicit;
        let (Slip { u, dir, .. }, StepStart { t, y, f: f0 }) = (s, from);
        let (tei, inv_tei, inv_tm, inv_tb) =
            (self.plant.tei, self.inv_tei, self.inv_tm, self.inv_tb);
        let d = y[0] - u;
        let k = d * tei * inv_tm; // phi(inf)
        // (E, phi, psi) at tau
        let transient = move |tau: f64| {
            let om = -(-tau * inv_tei).exp_m1(); // 1 - E
            (1.0 - om, k * om, k * inv_tb * (tau - tei * om))
        };
        let plant = self.plant;
        let friction = self.friction;
        // The mechanics in (v, b), tau from the step start.
        let mut g = |tau: f64, z: &[f64; 2]| {
            let (_, phi, psi) = transient(tau);
            let mf = friction.slip(z[0] + phi, dir);
            let m2 = plant.load.value(t + tau);
            let cog = plant.cogging_torque(z[1] + psi);
            [(u - mf - m2 - cog) * inv_tm, z[0] * inv_tb]
        };
        let z0 = [y[1], y[2]];
        // dv/dtau at 0 = dw/dt - dphi/dtau(0) = dw/dt - d/TM; db/dtau = da/dt at 0 (psi'(0) = 0).
        let g0 = [f0[1] - d * inv_tm, f0[2]];
        let out = if !implicit {
            ode::dopri5(&mut g, 0.0, &z0, &g0, h)
        } else {
            // J = [[-p, -q], [1/TB, 0]], p = mf'(w)/TM, q = m_cog'(a)/TM; (c I - J) x = r by
            // elimination of x1.
            let p = friction.slip_slope(y[1], dir) * inv_tm;
            let q = plant.cogging.as_ref().map_or(0.0, |c| c.slope(y[2])) * inv_tm;
            let c = 1.0 / (ode::RODAS_GAMMA * h);
            let ic = 1.0 / c;
            let piv = 1.0 / (c + p + q * inv_tb * ic);
            if !(piv.is_finite() && ic.is_finite()) {
                return None;
            }
            let solve = |r: &mut [f64; 2]| {
                let x0 = (r[0] - q * r[1] * ic) * piv;
                *r = [x0, (r[1] + x0 * inv_tb) * ic];
            };
            // d/dtau of the mechanics at the step start: the load's rate, and the current loop's
            // shift of the friction and cogging arguments by its secant over the step (its
            // tangent d/TM at tau = 0 holds only while h << Tei; it settles within Tei).
            let (_, phi_h, psi_h) = transient(h);
            let dfdt = [
                -(plant.load.derivative(t) + (p * phi_h + q * psi_h) * plant.tm / h) * inv_tm,
                0.0,
            ];
            let mut o = ode::rodas4(&mut g, &solve, 0.0, &z0, &g0, &dfdt, h);
            o.f = g(h, &o.y);
            o
        };
        let (e, phi, psi) = transient(h);
        Some(ode::StepOut {
            y: [u + d * e, out.y[0] + phi, out.y[1] + psi],
            f: [
                -d * e * inv_tei,
                out.f[0] + d * e * inv_tm,
                out.f[1] + phi * inv_tb,
            ],
            err: [0.0, out.err[0], out.err[1]],
        })
    }

    /// [`Hybrid::slip_step`] for the event searches: a singular RODAS4 matrix (at one exact `h`)
    /// gives a NaN state, which ends the run with [`SimError::NonFinite`] instead of a panic.
    #[inline]
    fn slip_eval(&self, s: Slip, from: StepStart<'_>, h: f64) -> ([f64; 3], [f64; 3]) {
        match self.slip_step(s, from, h) {
            Some(out) => (out.y, out.f),
            None => ([f64::NAN; 3], [f64::NAN; 3]),
        }
    }

    /// Slip (or frictionless) phase on `[t, end]` until `end` or until `w` reaches 0.
    fn slip(&mut self, s: &mut PlantState, u: f64, t0: f64, end: f64) -> Result<f64, SimError> {
        let dir = s.mode.direction();
        let events = self.breakaway.is_some() && dir != 0.0;
        let mut t = t0;
        let mut y = [s.m1, s.w, s.a];
        let mut f0 = self.rhs_slip(t, &y, u, dir);
        let mut rejected_last = false;
        let mut first = true;
        self.h = self.h.min(self.h_first);
        let fixed = self.fixed_slip_method();
        while t < end {
            let h = self.step_size(t, end);
            if h.is_nan() || h <= 1e-15 * t.abs().max(1e-3) {
                return Err(SimError::StepUnderflow { time: t });
            }
            let method = fixed.unwrap_or_else(|| self.slip_method(y[1], dir));
            let stiff = method != SlipStep::Explicit;
            let out = if stiff {
                self.spend(WorkKind::StiffSlip, 1, t)?;
                let from = StepStart { t, y: &y, f: &f0 };
                let Some(out) = self.split_step(Slip { method, u, dir }, from, h) else {
                    self.h = h * 0.5;
                    self.rejected += 1;
                    continue;
                };
                out
            } else {
                self.spend(WorkKind::Slip, 1, t)?;
                self.explicit_step(Slip { method, u, dir }, StepStart { t, y: &y, f: &f0 }, h)
            };
            let err = self.error_norm(&y, &out.y, &out.err);
            if self.cfg.fixed_step.is_none() {
                if !err.is_finite() {
                    self.h = h * 0.2;
                    if !out.y.iter().all(|v| v.is_finite()) && h < 1e-14 {
                        return Err(SimError::NonFinite {
                            what: "plant state",
                            time: t,
                        });
                    }
                    continue;
                }
                let fac = method.step_factor(err);
                // RODAS4: no growth right after a rejection
                let fac = if method == SlipStep::SplitImplicit && err <= 1.0 && rejected_last {
                    fac.min(1.0)
                } else {
                    fac
                };
                if err > 1.0 {
                    self.h = h * fac.min(0.9);
                    self.rejected += 1;
                    rejected_last = true;
                    continue;
                }
                rejected_last = false;
                if first {
                    self.h_first = next_h(self.h, h, fac);
                    first = false;
                }
                // Keep the step memory when this step was shortened by a stop.
                self.h = next_h(self.h, h, fac);
            }
            self.steps += 1;
            if stiff {
                self.stiff_slip_steps += 1;
            }
            if events {
                // w = 0 at the step end, or (both ends on the branch) inside the step at an interior
                // minimum of dir*w: the end signs alone miss a dip through 0 and back.
                let mut evals = 0;
                let hit = if out.y[1] * dir <= 0.0 {
                    Some((h, out.y))
                } else if dir * f0[1] < 0.0 && dir * out.f[1] > 0.0 {
                    self.dip_below_zero(
                        Slip { method, u, dir },
                        StepStart { t, y: &y, f: &f0 },
                        h,
                        (out.y[1], out.f[1]),
                        &mut evals,
                    )
                } else {
                    None
                };
                if let Some((h_hit, y_hit)) = hit {
                    let (tau, ye) = self.locate_zero_speed(
                        Slip { method, u, dir },
                        StepStart { t, y: &y, f: &f0 },
                        h_hit,
                        &y_hit,
                        &mut evals,
                    );
                    self.spend(WorkKind::Events, evals, t)?;
                    let te = if tau >= h { t + h } else { t + tau };
                    self.zero_speed(s, te, ye[0], ye[2])?;
                    return Ok(te);
                }
                self.spend(WorkKind::Events, evals, t)?;
            }
            t = if h == end - t { end } else { t + h };
            y = out.y;
            f0 = out.f;
        }
        s.m1 = y[0];
        s.w = y[1];
        s.a = y[2];
        Ok(end)
    }

    /// `w` has reached 0 at `te` (position `a`, torque `m1`): stick if `|net| <= mS`, else slip on.
    fn zero_speed(&mut self, s: &mut PlantState, te: f64, m1: f64, a: f64) -> Result<(), SimError> {
        s.m1 = m1;
        s.w = 0.0;
        s.a = a;
        let net = self.net(te, m1, a);
        let ms = self.breakaway.unwrap_or(0.0);
        s.mode = if net.abs() <= ms {
            FrictionMode::Stuck
        } else if net > 0.0 {
            FrictionMode::Forward
        } else {
            FrictionMode::Backward
        };
        self.count_event(te, s.mode)
    }

    /// Within an accepted step of size `h` from `(t, y0)` to `y1` (`wdot1 = dw/dt` there) where
    /// `phi = dir * w` is positive at both ends, decreasing at the start and increasing at the end
    /// (an interior minimum): does the solution dip to `phi <= 0` inside? Returns the first evaluated
    /// `(tau, y(tau))` with `phi <= 0`, which brackets the zero with the step start.
    ///
    /// Screen: the cubic Hermite interpolant of `phi` from both ends' values and slopes; a minimum
    /// above half the smaller end value is taken as no dip (an accepted step resolves the solution
    /// far better than that). Otherwise the minimum is searched by regula falsi (Illinois) on `phi'`
    /// over re-integrated steps from the step start (the solution itself, not an interpolant),
    /// starting at the interpolant's minimum; it stops with no dip once convexity bounds the minimum
    /// above 0 (`phi(tau) - 2 |phi'(tau)| bracket > 0`), the bracket is below `1e-9 h`, or after 40
    /// evaluations. A dip deeper than the local error is found; a touch of 0 within rounding may
    /// not be.
    fn dip_below_zero(
        &self,
        s: Slip,
        from: StepStart<'_>,
        h: f64,
        end: (f64, f64),
        evals: &mut u64,
    ) -> Option<(f64, [f64; 3])> {
        let (dir, StepStart { y: y0, f: f0, .. }) = (s.dir, from);
        let (w1, wdot1) = end;
        let (p0, p1) = (dir * y0[1], dir * w1);
        let (mut d_lo, mut d_hi) = (dir * f0[1], dir * wdot1);
        // Hermite cubic on s in [0, 1]: p'(s) = a s^2 + b s + c, p'(0) < 0 < p'(1): one root inside.
        let (hd0, hd1) = (h * d_lo, h * d_hi);
        let a = 6.0 * (p0 - p1) + 3.0 * (hd0 + hd1);
        let b = 6.0 * (p1 - p0) - 4.0 * hd0 - 2.0 * hd1;
        let (mut s_lo, mut s_hi) = (0.0, 1.0);
        for _ in 0..50 {
            let m = 0.5 * (s_lo + s_hi);
            if (a * m + b) * m + hd0 < 0.0 {
                s_lo = m;
            } else {
                s_hi = m;
            }
        }
        let sm = 0.5 * (s_lo + s_hi);
        let (s2, s3) = (sm * sm, sm * sm * sm);
        let pm = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + sm) * hd0
            + (3.0 * s2 - 2.0 * s3) * p1
            + (s3 - s2) * hd1;
        if pm > 0.5 * p0.min(p1) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, h);
        let mut tau = sm * h;
        let mut side = 0i8; // Illinois: which end was kept last
        for _ in 0..40 {
            if !(tau > lo && tau < hi) {
                tau = 0.5 * (lo + hi);
            }
            *evals += 1;
            let (y_tau, f_tau) = self.slip_eval(s, from, tau);
            let phi = dir * y_tau[1];
            if phi <= 0.0 || phi.is_nan() {
                return Some((tau, y_tau));
            }
            let d = dir * f_tau[1];
            if d < 0.0 {
                lo = tau;
                d_lo = d;
                if side == -1 {
                    d_hi *= 0.5;
                }
                side = -1;
            } else {
                hi = tau;
                d_hi = d;
                if side == 1 {
                    d_lo *= 0.5;
                }
                side = 1;
            }
            if hi - lo <= 1e-9 * h || phi - 2.0 * d.abs() * (hi - lo) > 0.0 {
                break;
            }
            tau = lo + (hi - lo) * d_lo / (d_lo - d_hi);
        }
        None
    }

    /// Finds the first `tau` in `(0, h]` where `dir * w` reaches 0, by safeguarded Newton iteration on
    /// the integrated solution (each evaluation a single step of the slip's method, of size `tau`
    /// from the step start),
    /// to a bracket width of `event_tolerance`. Returns `tau` and the state there.
    fn locate_zero_speed(
        &self,
        s: Slip,
        from: StepStart<'_>,
        h: f64,
        y1: &[f64; 3],
        evals: &mut u64,
    ) -> (f64, [f64; 3]) {
        let (dir, StepStart { y: y0, .. }) = (s.dir, from);
        let phi0 = dir * y0[1];
        let phi1 = dir * y1[1];
        // secant start (phi0 >= 0 >= phi1)
        let guess = if phi0 > phi1 {
            h * phi0 / (phi0 - phi1)
        } else {
            h
        };
        let mut y_hi = *y1;
        let tau = bracketed_newton(
            |tau| {
                let (y_tau, f_tau) = self.slip_eval(s, from, tau);
                (dir * y_tau[1], dir * f_tau[1], y_tau)
            },
            0.0,
            h,
            guess,
            self.cfg.event_tolerance,
            &mut y_hi,
            evals,
        );
        (tau, y_hi)
    }

    /// Slip (or frictionless) phase on `[t0, end]` by the closed-form solution of the linear slip
    /// dynamics: constant `u` and load, affine friction branch `dir mC + kv w`, no cogging.
    ///
    /// ```text
    /// m1 = u + d E,  E = exp(-tau/Tei),  d = m1(0) - u,  F = u - dir mC - m2
    /// alpha = kv/TM, K = d / (TM (alpha - 1/Tei)), e = exp(-alpha tau),
    /// p1 = (1 - e)/alpha, p2 = (tau - p1)/alpha       (series in alpha tau when small; kv = 0 gives
    ///                                                  p1 = tau, p2 = tau^2/2)
    /// w          = w0 e + (F/TM) p1 + K (E - e)
    /// TB (a - a0) = w0 p1 + (F/TM) p2 + K (Tei (1 - E) - p1)
    /// ```
    ///
    /// `w` has at most one extremum in the piece (found in closed form), so the first zero is
    /// bracketed exactly and located by safeguarded Newton iteration to `event_tolerance`.
    fn slip_exact(
        &mut self,
        s: &mut PlantState,
        u: f64,
        t0: f64,
        end: f64,
        mc: f64,
        kv: f64,
    ) -> Result<f64, SimError> {
        let dir = s.mode.direction();
        let events = self.breakaway.is_some() && dir != 0.0;
        let tei = self.plant.tei;
        let tm = self.plant.tm;
        let inv_tb = self.inv_tb;
        let c = dir * mc;
        let m2 = self.plant.load.value(t0);
        let f = u - c - m2;
        let (m10, w0, a0) = (s.m1, s.w, s.a);
        let d = m10 - u;
        let alpha = kv / tm;
        let beta = 1.0 / tei;
        let k = d / (tm * (alpha - beta));
        let ftm = f / tm;
        // TM w'(0) without the viscous part, computed directly so that the sign of w right after a
        // breakaway (w0 = 0) is exact.
        let g0 = m10 - c - m2;
        let eval = |tau: f64| -> [f64; 4] {
            let y = beta * tau;
            let gb = -(-y).exp_m1(); // 1 - E
            let x = alpha * tau;
            let ga = -(-x).exp_m1(); // 1 - e
            // p1 = (1 - e)/alpha, p2 = (tau - p1)/alpha, dq = q - p1 with q = (E - e)/(alpha - beta);
            // series for small rates times tau (kv = 0 included), closed forms otherwise.
            let (p1, p2) = if x < 1e-3 {
                (
                    tau * (1.0 - x / 2.0 + x * x / 6.0 - x * x * x / 24.0),
                    tau * tau * (0.5 - x / 6.0 + x * x / 24.0 - x * x * x / 120.0),
                )
            } else {
                let p1 = ga / alpha;
                (p1, (tau - p1) / alpha)
            };
            let dq = if x.max(y) < 1e-3 {
                // -b t^2/2 + (ab + b^2) t^3/6 - (a^2 b + a b^2 + b^3) t^4/24 + b(a^3+a^2b+ab^2+b^3) t^5/120
                let (a, b) = (alpha, beta);
                tau * tau
                    * (-b / 2.0
                        + tau
                            * ((a * b + b * b) / 6.0
                                + tau
                                    * (-(a * a * b + a * b * b + b * b * b) / 24.0
                                        + tau
                                            * b
                                            * (a * a * a + a * a * b + a * b * b + b * b * b)
                                            / 120.0)))
            } else {
                (ga - gb) / (alpha - beta) - p1
            };
            let m1 = u + d * (1.0 - gb);
            let w = w0 * (1.0 - ga) + (g0 * p1 + d * dq) / tm;
            let da = w0 * p1 + ftm * p2 + k * (tei * gb - p1);
            let wdot = (m1 - c - kv * w - m2) / tm;
            [m1, w, a0 + da * inv_tb, wdot]
        };
        self.steps += 1;
        self.spend(WorkKind::ClosedForm, 1, t0)?;
        let span = end - t0;
        if events {
            // extremum of w: w' = e (alpha (K - w0) + F/TM) - K beta E = 0
            let r = (alpha * (k - w0) + ftm) / (k * beta);
            let ext = if k != 0.0 && r > 0.0 {
                -r.ln() / (beta - alpha)
            } else {
                -1.0
            };
            let mut lo = 0.0;
            for cand in [ext, span] {
                if !(cand > lo && cand <= span) {
                    continue;
                }
                let yc = eval(cand);
                if dir * yc[1] <= 0.0 {
                    let mut y_hi = yc;
                    let mut evals = 0;
                    let tau = bracketed_newton(
                        |tau| {
                            let y = eval(tau);
                            (dir * y[1], dir * y[3], y)
                        },
                        lo,
                        cand,
                        0.5 * (lo + cand),
                        self.cfg.event_tolerance,
                        &mut y_hi,
                        &mut evals,
                    );
                    self.spend(WorkKind::Events, evals, t0)?;
                    let te = if tau >= span { end } else { t0 + tau };
                    self.zero_speed(s, te, y_hi[0], y_hi[2])?;
                    return Ok(te);
                }
                lo = cand;
            }
        }
        let y = eval(span);
        s.m1 = y[0];
        s.w = y[1];
        s.a = y[2];
        Ok(end)
    }

    #[inline(always)]
    fn rhs_lugre(&self, l: &LuGre, t: f64, y: &[f64; 4], u: f64) -> [f64; 4] {
        // y = [m1, w, a, zeta = sigma0 z]
        let w = y[1];
        let g = l.curve.level(w);
        let zr = w - w.abs() * y[3] / g;
        let mf = y[3] + l.sigma1 * zr + l.sigma2 * w;
        let m2 = self.plant.load.value(t);
        let cog = self.plant.cogging_torque(y[2]);
        [
            (u - y[0]) * self.inv_tei,
            (y[0] - mf - m2 - cog) * self.inv_tm,
            w * self.inv_tb,
            l.sigma0 * zr,
        ]
    }

    /// LuGre phase on `[t, end]` with RODAS4 (L-stable), adaptive.
    fn dynamic(
        &mut self,
        l: &LuGre,
        s: &mut PlantState,
        u: f64,
        t0: f64,
        end: f64,
    ) -> Result<f64, SimError> {
        let mut t = t0;
        let mut y = [s.m1, s.w, s.a, l.sigma0 * s.z];
        let mut rejected_last = false;
        while t < end {
            self.spend(WorkKind::Dynamic, 1, t)?;
            let h = self.step_size(t, end);
            if h.is_nan() || h <= 1e-15 * t.abs().max(1e-3) {
                return Err(SimError::StepUnderflow { time: t });
            }
            let f0 = self.rhs_lugre(l, t, &y, u);
            let w = y[1];
            let (g, dg) = l.curve.level_and_derivative(w);
            let dq = w.signum() / g - w.abs() * dg / (g * g);
            let dzr_dw = 1.0 - y[3] * dq;
            let dzr_dz = -w.abs() / g;
            let dcog = self.plant.cogging.as_ref().map_or(0.0, |c| c.slope(y[2]));
            let Some(solver) = LugreSolver::new(
                1.0 / (ode::RODAS_GAMMA * h),
                self.inv_tei,
                self.inv_tm,
                self.inv_tb,
                -(l.sigma1 * dzr_dw + l.sigma2) * self.inv_tm,
                -dcog * self.inv_tm,
                -(1.0 + l.sigma1 * dzr_dz) * self.inv_tm,
                l.sigma0 * dzr_dw,
                l.sigma0 * dzr_dz,
            ) else {
                self.h = h * 0.5;
                self.rejected += 1;
                continue;
            };
            let dm2 = self.plant.load.derivative(t);
            let dfdt = [0.0, -dm2 * self.inv_tm, 0.0, 0.0];
            let out = ode::rodas4(
                &mut LugreRhs { hy: self, l, u },
                &|b| solver.solve(b),
                t,
                &y,
                &f0,
                &dfdt,
                h,
            );
            let err = self.error_norm(&y, &out.y, &out.err);
            if self.cfg.fixed_step.is_none() {
                if !err.is_finite() {
                    self.h = h * 0.2;
                    self.rejected += 1;
                    rejected_last = true;
                    continue;
                }
                // err^(-1/4) without powf
                let fac = (0.9 / err.sqrt().sqrt()).clamp(0.2, 5.0);
                if err > 1.0 {
                    self.h = h * fac.min(0.9);
                    self.rejected += 1;
                    rejected_last = true;
                    continue;
                }
                // no growth right after a rejection (Hairer's rule, avoids thrashing)
                let fac = if rejected_last { fac.min(1.0) } else { fac };
                rejected_last = false;
                self.h = next_h(self.h, h, fac);
            }
            self.steps += 1;
            t = if h == end - t { end } else { t + h };
            y = out.y;
        }
        s.m1 = y[0];
        s.w = y[1];
        s.a = y[2];
        s.z = y[3] / l.sigma0;
        Ok(end)
    }
}

/// The slip right-hand side as an [`ode::Rhs`], inlined into every Dormand-Prince stage.
struct SlipRhs<'a, 'p, F: Friction> {
    hy: &'a Hybrid<'p, F>,
    u: f64,
    dir: f64,
}

impl<F: Friction> ode::Rhs<3> for SlipRhs<'_, '_, F> {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &[f64; 3]) -> [f64; 3] {
        self.hy.rhs_slip(t, y, self.u, self.dir)
    }
}

/// The LuGre right-hand side as an [`ode::Rhs`], inlined into every RODAS4 stage.
struct LugreRhs<'a, 'p, F: Friction> {
    hy: &'a Hybrid<'p, F>,
    l: &'a LuGre,
    u: f64,
}

impl<F: Friction> ode::Rhs<4> for LugreRhs<'_, '_, F> {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &[f64; 4]) -> [f64; 4] {
        self.hy.rhs_lugre(self.l, t, y, self.u)
    }
}

/// Solver of `(c I - J) x = r` for the sparsity of the LuGre Jacobian in `y = [m1, w, a, zeta]`:
///
/// ```text
/// J = [ -1/Tei  0    0    0   ]
///     [  1/TM   j11  j12  j13 ]
///     [  0      1/TB 0    0   ]
///     [  0      j31  0    j33 ]
/// ```
///
/// by elimination of `x0`, `x2`, `x3` into the `x1` row: about 20 flops, no pivoting needed
/// (`c + 1/Tei > 0`, `c - j33 >= c > 0` since `j33 = -sigma0 |w| / g <= 0`).
struct LugreSolver {
    i0: f64,
    ic: f64,
    i3: f64,
    d: f64,
    j10: f64,
    j12: f64,
    j13: f64,
    j21: f64,
    j31: f64,
}

impl LugreSolver {
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn new(
        c: f64,
        inv_tei: f64,
        inv_tm: f64,
        inv_tb: f64,
        j11: f64,
        j12: f64,
        j13: f64,
        j31: f64,
        j33: f64,
    ) -> Option<Self> {
        let i0 = 1.0 / (c + inv_tei);
        let ic = 1.0 / c;
        let i3 = 1.0 / (c - j33);
        let piv = c - j11 - j12 * inv_tb * ic - j13 * j31 * i3;
        let d = 1.0 / piv;
        if !(d.is_finite() && i0.is_finite() && i3.is_finite()) {
            return None;
        }
        Some(Self {
            i0,
            ic,
            i3,
            d,
            j10: inv_tm,
            j12,
            j13,
            j21: inv_tb,
            j31,
        })
    }

    #[inline]
    fn solve(&self, r: &mut [f64; 4]) {
        let x0 = r[0] * self.i0;
        let x1 =
            (r[1] + self.j10 * x0 + self.j12 * r[2] * self.ic + self.j13 * r[3] * self.i3) * self.d;
        let x2 = (r[2] + self.j21 * x1) * self.ic;
        let x3 = (r[3] + self.j31 * x1) * self.i3;
        *r = [x0, x1, x2, x3];
    }
}

/// Step-size memory after an accepted step `h` (possibly shortened by a stop below the memory
/// `mem`) with the controller factor `fac`: a shortened step does not shrink the memory unless its
/// own error asks for it.
#[inline]
fn next_h(mem: f64, h: f64, fac: f64) -> f64 {
    let proposed = h * fac;
    if h < mem {
        mem.min(proposed.max(h))
    } else {
        proposed
    }
}

/// First `tau` in `(a, b]` where `excess(tau) > 0`, given `excess(a) <= 0`, for a function whose
/// curvature is bounded by `m2`: a piece is cleared when both ends are below 0 by more than
/// `m2 (b - a)^2 / 8` (the largest overshoot of such a function between two points), otherwise it is
/// halved, left half first; a crossing is narrowed to `tol`. `budget` caps the evaluations (a
/// tangential touch of mS would otherwise refine to `tol` everywhere along it); when exhausted the
/// piece is judged by its end values.
#[allow(clippy::too_many_arguments)]
fn first_crossing(
    excess: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    ea: f64,
    eb: f64,
    m2: f64,
    tol: f64,
    budget: &mut u32,
) -> Option<f64> {
    let w = b - a;
    if ea.max(eb) + m2 * w * w / 8.0 <= 0.0 {
        return None;
    }
    if w <= tol || *budget == 0 {
        return if eb > 0.0 { Some(b) } else { None };
    }
    let m = 0.5 * (a + b);
    if m <= a || m >= b {
        return if eb > 0.0 { Some(b) } else { None };
    }
    *budget -= 1;
    let em = excess(m);
    first_crossing(excess, a, m, ea, em, m2, tol, budget)
        .or_else(|| first_crossing(excess, m, b, em, eb, m2, tol, budget))
}

/// First root of `phi` in `(lo, hi]` with `phi(lo) >= 0 >= phi(hi)` (`phi(lo) = 0` allowed at a slip
/// start), by Newton iteration safeguarded by bisection, until the bracket is narrower than `tol`.
/// `f(tau)` returns `(phi, dphi/dtau, state)`. Returns the upper bracket end (where `phi <= 0`, the
/// speed has reached zero) and leaves its state in `state_hi`.
#[allow(clippy::too_many_arguments)]
fn bracketed_newton<Y: Copy>(
    mut f: impl FnMut(f64) -> (f64, f64, Y),
    mut lo: f64,
    mut hi: f64,
    guess: f64,
    tol: f64,
    state_hi: &mut Y,
    evals: &mut u64,
) -> f64 {
    let mut s = guess;
    for _ in 0..200 {
        if hi - lo <= tol {
            break;
        }
        if !(s > lo && s < hi) {
            s = 0.5 * (lo + hi);
        }
        *evals += 1;
        let (phi, dphi, y) = f(s);
        if phi > 0.0 {
            lo = s;
        } else {
            hi = s;
            *state_hi = y;
        }
        if hi - lo <= tol {
            break;
        }
        let mut next = if dphi != 0.0 {
            s - phi / dphi
        } else {
            0.5 * (lo + hi)
        };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        } else if (next - s).abs() < 0.5 * tol {
            // Newton has converged: probe just across the root to close the bracket.
            next = if phi > 0.0 {
                (next + 0.5 * tol).min(0.5 * (s + hi))
            } else {
                (next - 0.5 * tol).max(0.5 * (s + lo))
            };
        }
        s = next;
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_search_finds_a_narrow_excursion_between_grid_points() {
        // g = 1e-6 - (M/2)(tau - 0.37)^2 with M = 1e4: above 0 only for |tau - 0.37| < sqrt(2e-10),
        // invisible at the piece ends 0 and 1.
        let m2: f64 = 1e4;
        let root = 0.37 - (2e-6 / m2).sqrt();
        let evals = std::cell::Cell::new(0u32);
        let g = |tau: f64| {
            evals.set(evals.get() + 1);
            1e-6 - 0.5 * m2 * (tau - 0.37) * (tau - 0.37)
        };
        let mut budget = 4096;
        let found = first_crossing(&g, 0.0, 1.0, g(0.0), g(1.0), m2, 1e-12, &mut budget).unwrap();
        assert!(found >= root && found - root <= 1e-12, "{found} vs {root}");
        // a bump that stays below 0 is cleared, without exhausting the budget
        let h = |tau: f64| -1e-6 - 0.5 * m2 * (tau - 0.37) * (tau - 0.37);
        let mut budget = 4096;
        assert_eq!(
            first_crossing(&h, 0.0, 1.0, h(0.0), h(1.0), m2, 1e-12, &mut budget),
            None
        );
        assert!(budget > 3000, "used {} evaluations", 4096 - budget);
    }

    #[test]
    fn structured_lugre_solve_matches_dense_elimination() {
        let (c, b0, j10, j21) = (4000.0, 2000.0, 10.0, 1.0);
        let (j11, j12, j13, j31, j33) = (-2000.0, -3.0, -40.0, 1e5, -7e4);
        let sol = LugreSolver::new(c, b0, j10, j21, j11, j12, j13, j31, j33).unwrap();
        let m = [
            [c + b0, 0.0, 0.0, 0.0],
            [-j10, c - j11, -j12, -j13],
            [0.0, -j21, c, 0.0],
            [0.0, -j31, 0.0, c - j33],
        ];
        let r = [1.0, -2.0, 0.5, 3.0];
        let mut x = r;
        sol.solve(&mut x);
        for i in 0..4 {
            let mx: f64 = (0..4).map(|j| m[i][j] * x[j]).sum();
            assert!(
                (mx - r[i]).abs() <= 1e-12 * r[i].abs().max(1.0),
                "row {i}: {mx} vs {}",
                r[i]
            );
        }
    }
}
