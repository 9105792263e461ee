//! The sampled-data engine: plant + friction between samples, a controller called once per sample.
//!
//! Timing (MODEL.md "Conventions"): at `t = kT` the engine samples the position `am[k]`, forms
//! `wm[k] = (TB/T)(am[k] - am[k-1])` with `am[-1] = am[0]`, evaluates the reference at `kT`, calls
//! the controller, and holds its output `m1R[k]` (limited by the plant's torque limit) over
//! `[kT, (k+1)T)`. With `computation_delay` the output of sample `k` is applied over
//! `[(k+1)T, (k+2)T)` instead (`m1R[-1] = 0`). The run starts at rest and stuck unless an
//! [`InitialState`] says otherwise.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::error::{ParamError, SimError, positive};
use crate::friction::{Friction, FrictionModel};
use crate::hybrid::{FrictionMode, Hybrid, IntegratorConfig};
use crate::plant::{InitialState, Plant};
use crate::signal::Signal;

/// What the controller sees at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Sample index `k`.
    pub k: usize,
    /// Sample time `t = kT` in s.
    pub t: f64,
    /// Reference at `kT` (`aR` in position mode, `wR` in speed mode; the engine does not care).
    pub reference: f64,
    /// Measured position `am[k]`: `a(kT)` plus noise, quantized to the encoder quantum if configured.
    pub position: f64,
    /// Measured speed `wm[k] = (TB/T)(am[k] - am[k-1])`, eq. (1), `wm[0] = 0`.
    pub speed: f64,
    /// Ideal measured acceleration torque `mam = m1 - mf - m2 - m_cog = TM dw/dt` at `kT`
    /// (0 while stuck).
    pub accel_torque: f64,
}

/// A digital controller called once per sampling time.
pub trait Controller {
    /// Torque reference `m1R[k]` from the measurement at sample `k`.
    fn update(&mut self, m: &Measurement) -> f64;
    /// Names of the reported channels (its breakdown), fixed for the controller's life.
    fn channels(&self) -> &[&'static str] {
        &[]
    }
    /// Writes the breakdown of the last update into `out` (`out.len() == channels().len()`).
    fn report(&self, out: &mut [f64]) {
        let _ = out;
    }
}

/// Gaussian position-measurement noise with a fixed seed (ChaCha8, deterministic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Standard deviation, per-unit position, `>= 0`.
    pub std_dev: f64,
    /// Seed of the generator.
    pub seed: u64,
}

/// Default integration work allowed per sample of a run (see [`WorkBudget::max_steps`]): the
/// project's runs take 1 to 15 steps per sample (benches), so this only stops runaway runs.
pub const DEFAULT_STEPS_PER_SAMPLE: u64 = 2000;

/// Bounds on the work of one run, so that every accepted input answers in bounded time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorkBudget {
    /// Most integration work units of one run: every step attempt (accepted or rejected,
    /// DOP853 or RODAS4), every event-search evaluation, every stick phase or closed-form slip
    /// piece counts one ([`crate::Hybrid::work`]). `None` (default): [`DEFAULT_STEPS_PER_SAMPLE`]
    /// times the number of samples. Exceeded: [`SimError::StepBudget`], naming the likely cause.
    pub max_steps: Option<u64>,
    /// Wall-clock instant after which the run stops with [`SimError::Deadline`] (for a server):
    /// compared with the clock at the first work unit and then every
    /// [`crate::DEADLINE_CHECK_INTERVAL`] units. Default none.
    pub deadline: Option<std::time::Instant>,
}

impl WorkBudget {
    /// The step limit of a run of `samples` samples.
    pub fn limit(&self, samples: usize) -> u64 {
        self.max_steps
            .unwrap_or_else(|| DEFAULT_STEPS_PER_SAMPLE.saturating_mul(samples as u64))
    }
}

/// Engine settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EngineConfig {
    /// Sampling time `T` in s, `> 0`. Default 1 ms (the project's).
    pub sample_time: f64,
    /// Integrator accuracy.
    pub integrator: IntegratorConfig,
    /// Apply the output one sample late. Default `false`.
    pub computation_delay: bool,
    /// Encoder quantum (per-unit position), `> 0`: `am = quantum * round(a / quantum)`. Default none.
    pub encoder_quantum: Option<f64>,
    /// Measurement noise added to `a` before quantization. Default none.
    pub noise: Option<Noise>,
    /// Initial plant state. Default: at rest, zero.
    pub initial: InitialState,
    /// Work bound and deadline of a run. Default: [`DEFAULT_STEPS_PER_SAMPLE`] per sample, no
    /// deadline.
    pub budget: WorkBudget,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            sample_time: 1e-3,
            integrator: IntegratorConfig::default(),
            computation_delay: false,
            encoder_quantum: None,
            noise: None,
            initial: InitialState::default(),
            budget: WorkBudget::default(),
        }
    }
}

impl EngineConfig {
    /// Checks every parameter once.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("engine.sample_time", self.sample_time)?;
        self.integrator.validate()?;
        if let Some(q) = self.encoder_quantum {
            positive("engine.encoder_quantum", q)?;
        }
        if let Some(n) = self.noise {
            crate::error::non_negative("engine.noise.std_dev", n.std_dev)?;
        }
        if self.budget.max_steps == Some(0) {
            return Err(ParamError::new("engine.budget.max_steps", ">= 1", 0.0));
        }
        self.initial.validate()?;
        Ok(())
    }
}

/// Largest number of samples of one run (`n + 1 <= MAX_SAMPLES`): bounds the trace's memory
/// (about 100 bytes per sample without channels, 1 GB at the limit) and keeps `n + 1` far from
/// overflow for any finite duration.
pub const MAX_SAMPLES: usize = 10_000_000;

/// Per-sample record of a run (columns of equal length `n + 1`, sample `k` at `t = kT`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Sampling time `T` in s.
    pub sample_time: f64,
    /// `t = kT`, s.
    pub t: Vec<f64>,
    /// Reference at `kT`.
    pub reference: Vec<f64>,
    /// True position `a(kT)`.
    pub position: Vec<f64>,
    /// Measured position `am[k]`.
    pub position_measured: Vec<f64>,
    /// True speed `w(kT)`.
    pub speed: Vec<f64>,
    /// Measured speed `wm[k]`.
    pub speed_measured: Vec<f64>,
    /// Torque reference applied over `[kT, (k+1)T)` (after delay and limit).
    pub torque_ref: Vec<f64>,
    /// Motor torque `m1(kT)`.
    pub torque: Vec<f64>,
    /// Friction torque `mf(kT)` (while stuck: the balancing torque).
    pub friction: Vec<f64>,
    /// Load torque `m2(kT)`.
    pub load: Vec<f64>,
    /// Cogging torque `m_cog(a(kT))`.
    pub cogging: Vec<f64>,
    /// Friction mode at `kT` (after any switch exactly at `kT`).
    pub mode: Vec<FrictionMode>,
    /// Names of the controller's channels.
    pub channel_names: Vec<&'static str>,
    /// Controller channels, row-major: sample `k`, channel `j` at `k * channel_names.len() + j`.
    pub channels: Vec<f64>,
    /// Accepted integration steps in the run (diagnostics).
    pub steps: u64,
    /// Rejected integration steps in the run (diagnostics).
    pub rejected_steps: u64,
    /// Accepted slip steps with the current loop taken exactly (the stiff path of
    /// [`crate::SlipIntegrator`]; diagnostics, included in `steps`).
    pub stiff_slip_steps: u64,
    /// Work units of the run as counted by the budget ([`WorkBudget::max_steps`]).
    pub work: u64,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// The column of channel `name`, if the controller reported it.
    pub fn channel(&self, name: &str) -> Option<Vec<f64>> {
        let nc = self.channel_names.len();
        let j = self.channel_names.iter().position(|n| *n == name)?;
        Some(self.channels.iter().skip(j).step_by(nc).copied().collect())
    }

    /// Empties the trace for a run of `n` samples, keeping its buffers: every column cleared with
    /// room for `n`, the channels zeroed, the counts reset.
    fn reset(&mut self, n: usize, names: &[&'static str], sample_time: f64) {
        self.sample_time = sample_time;
        for v in [
            &mut self.t,
            &mut self.reference,
            &mut self.position,
            &mut self.position_measured,
            &mut self.speed,
            &mut self.speed_measured,
            &mut self.torque_ref,
            &mut self.torque,
            &mut self.friction,
            &mut self.load,
            &mut self.cogging,
        ] {
            v.clear();
            v.reserve(n);
        }
        self.mode.clear();
        self.mode.reserve(n);
        self.channel_names.clear();
        self.channel_names.extend_from_slice(names);
        self.channels.clear();
        self.channels.resize(n * names.len(), 0.0);
        self.steps = 0;
        self.rejected_steps = 0;
        self.stiff_slip_steps = 0;
        self.work = 0;
    }
}

/// Plant + friction model + settings, validated once; runs controllers.
#[derive(Clone, Debug)]
pub struct Engine<F: Friction = FrictionModel> {
    plant: Plant,
    friction: F,
    config: EngineConfig,
}

impl<F: Friction> Engine<F> {
    /// Validates and builds the engine.
    pub fn new(plant: Plant, friction: F, config: EngineConfig) -> Result<Self, ParamError> {
        plant.validate()?;
        friction.validate()?;
        config.validate()?;
        Ok(Self {
            plant,
            friction,
            config,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
    /// The friction model.
    pub fn friction(&self) -> &F {
        &self.friction
    }
    /// The settings.
    pub fn config(&self) -> &EngineConfig {
        &self.config
    }

    /// Runs `controller` against `reference` over `[0, duration]`: samples `k = 0..=n` with
    /// `n = ceil(duration / T)` (a duration within 1e-9 T of a multiple of T counts as that multiple).
    /// At most [`MAX_SAMPLES`] samples (`duration <= (MAX_SAMPLES - 1) T`), else a [`ParamError`]
    /// naming `run.duration`. Stops with an error naming the time if an output or a state becomes
    /// non-finite; nothing non-finite is recorded. Bounded work: more integration work than
    /// [`EngineConfig::budget`] allows ends in [`SimError::StepBudget`] (naming the likely
    /// cause), a passed deadline in [`SimError::Deadline`].
    pub fn run<C: Controller + ?Sized>(
        &self,
        controller: &mut C,
        reference: &Signal,
        duration: f64,
    ) -> Result<Trace, SimError> {
        self.run_reusing(controller, reference, duration, Trace::default())
    }

    /// [`Engine::run`] recording into the buffers of `trace` (its contents are replaced): a
    /// caller with many short runs (a sweep) keeps one trace per thread instead of allocating
    /// and freeing one per run.
    pub fn run_reusing<C: Controller + ?Sized>(
        &self,
        controller: &mut C,
        reference: &Signal,
        duration: f64,
        mut trace: Trace,
    ) -> Result<Trace, SimError> {
        positive("run.duration", duration)?;
        reference.validate("run.reference")?;
        let dt = self.config.sample_time;
        // Bound the sample count in f64 before the cast (a cast saturates, `n + 1` would overflow
        // and a huge `with_capacity` aborts).
        let intervals = (duration / dt - 1e-9).ceil().max(0.0);
        if intervals >= MAX_SAMPLES as f64 {
            return Err(ParamError::new(
                "run.duration",
                "<= (10^7 - 1) engine.sample_time (at most 10^7 samples)",
                duration,
            )
            .into());
        }
        let n = intervals as usize;
        let names = controller.channels().to_vec();
        let nc = names.len();
        trace.reset(n + 1, &names, dt);
        let mut hybrid = Hybrid::new(&self.plant, &self.friction, self.config.integrator)?;
        hybrid.set_budget(self.config.budget.limit(n + 1), self.config.budget.deadline);
        let mut state = hybrid.initial_state(&self.config.initial, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.noise.map_or(0, |n| n.seed));
        let normal = match self.config.noise {
            Some(n) if n.std_dev > 0.0 => Some(Normal::new(0.0, n.std_dev).map_err(|_| {
                ParamError::new("engine.noise.std_dev", "finite and >= 0", n.std_dev)
            })?),
            _ => None,
        };
        let tb_over_t = self.plant.tb / dt;
        let mut am_prev = f64::NAN;
        let mut pending = 0.0; // output waiting one sample when computation_delay is on
        for k in 0..=n {
            let t = k as f64 * dt;
            hybrid.settle(&mut state, t);
            let mut am = state.a;
            if let Some(nd) = &normal {
                am += nd.sample(&mut rng);
            }
            if let Some(q) = self.config.encoder_quantum {
                am = q * (am / q).round();
            }
            let wm = if k == 0 {
                0.0
            } else {
                tb_over_t * (am - am_prev)
            };
            am_prev = am;
            // Signals are validated, but a finite signal can still overflow (a ramp of slope 1e308);
            // checked before they reach the measurement, the controller or the trace.
            let m2 = self.plant.load.value(t);
            if !m2.is_finite() {
                return Err(SimError::NonFinite {
                    what: "load torque",
                    time: t,
                });
            }
            let r = reference.value(t);
            if !r.is_finite() {
                return Err(SimError::NonFinite {
                    what: "reference",
                    time: t,
                });
            }
            let cog = self.plant.cogging_torque(state.a);
            let mf = hybrid.friction_torque(t, &state);
            // exactly 0 while stuck (friction balances the net torque by definition)
            let ma = if state.mode == FrictionMode::Stuck {
                0.0
            } else {
                state.m1 - mf - m2 - cog
            };
            // Nothing non-finite reaches the controller or the trace (the state itself is checked
            // after every interval; derived quantities such as wm may still overflow).
            if !(am.is_finite() && wm.is_finite() && ma.is_finite() && mf.is_finite()) {
                return Err(SimError::NonFinite {
                    what: "measurement",
                    time: t,
                });
            }
            let meas = Measurement {
                k,
                t,
                reference: r,
                position: am,
                speed: wm,
                accel_torque: ma,
            };
            let out = controller.update(&meas);
            if !out.is_finite() {
                return Err(SimError::NonFinite {
                    what: "controller output",
                    time: t,
                });
            }
            let row = &mut trace.channels[k * nc..(k + 1) * nc];
            controller.report(row);
            if !row.iter().all(|v| v.is_finite()) {
                return Err(SimError::NonFinite {
                    what: "controller channel",
                    time: t,
                });
            }
            let applied = if self.config.computation_delay {
                core::mem::replace(&mut pending, out)
            } else {
                out
            };
            let u = self.plant.limit(applied);
            trace.t.push(t);
            trace.reference.push(meas.reference);
            trace.position.push(state.a);
            trace.position_measured.push(am);
            trace.speed.push(state.w);
            trace.speed_measured.push(wm);
            trace.torque_ref.push(u);
            trace.torque.push(state.m1);
            trace.friction.push(mf);
            trace.load.push(m2);
            trace.cogging.push(cog);
            trace.mode.push(state.mode);
            if k < n {
                hybrid.advance(&mut state, u, t, (k + 1) as f64 * dt)?;
            }
        }
        trace.steps = hybrid.steps;
        trace.rejected_steps = hybrid.rejected;
        trace.stiff_slip_steps = hybrid.stiff_slip_steps;
        trace.work = hybrid.work();
        Ok(trace)
    }
}
