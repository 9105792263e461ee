//! Identification of a drive from an experiment: IDIM-LS (inverse dynamic model, least squares),
//! the static friction map, and the closed-loop output-error fit (the experiment replayed under
//! the drive's own controller, Levenberg-Marquardt on the friction parameters, started from
//! IDIM-LS). The numerics are `stiction-identify`'s; this module feeds them the record, builds
//! the identified model in the record's units and replays it.

use rayon::prelude::*;
use stiction_identify::{
    BreakawayOptions, Estimate, FitOptions, IdimOptions, IdimResult, Param, RigidModel,
    StretchOptions, StribeckParam, breakaway, constant_speed_points, fit_batched, fit_stribeck,
    idim_ls_filtered,
};

use crate::experiment::{Experiment, FrictionKind, Method};
use crate::identified::{IdentifiedFriction, IdentifiedModel};
use crate::replay::{Replay, ReplaySetup};
use crate::run::Failure;
use crate::units::UnitSystem;

/// One estimated parameter, in the record's units.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Name (`mass` or `inertia`, `viscous`, `coulomb`, `offset`, `static`, ...).
    pub name: String,
    /// Estimate.
    pub value: f64,
    /// Standard deviation (`None` where the problem does not give one).
    pub std: Option<f64>,
    /// `100 std / |value|` (`None` for a zero value or without a std).
    pub rel_std_percent: Option<f64>,
}

impl Parameter {
    fn new(name: &str, value: f64, std: Option<f64>) -> Self {
        let std = std.filter(|s| s.is_finite());
        Self {
            name: name.into(),
            value,
            std,
            rel_std_percent: std
                .filter(|_| value != 0.0)
                .map(|s| 100.0 * s / value.abs())
                .filter(|r| r.is_finite()),
        }
    }
    /// A relative standard deviation above 10 %: badly identified.
    pub fn is_badly_identified(&self) -> bool {
        self.rel_std_percent.is_some_and(|r| r > 10.0)
    }
}

/// The result of one method.
#[derive(Clone, Debug)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// The friction model it identified (IDIM-LS: coulomb or asymmetric; the static map:
    /// stribeck).
    pub friction: FrictionKind,
    /// Estimates.
    pub parameters: Vec<Parameter>,
    /// `100 ||y - y_hat|| / ||y||` of the method's own fit (IDIM-LS: the decimated force; the
    /// static map: the map's points; output error: the control signal).
    pub relative_error_percent: f64,
    /// Condition number of the problem (IDIM-LS: the observation matrix; the others: the
    /// Jacobian at the optimum, its columns scaled to unit norm); `None` where it is rank
    /// deficient.
    pub condition_number: Option<f64>,
    /// Simulations the method ran (output error only).
    pub simulations: Option<usize>,
    /// The model the method gives, and its replay on the experiment.
    pub model: IdentifiedModel,
    /// Replay of `model` on the experiment.
    pub replay: Replay,
}

/// Everything `stiction identify` reports.
#[derive(Clone, Debug)]
pub struct Identification {
    /// The methods in the order they ran.
    pub methods: Vec<MethodResult>,
    /// Index into `methods` of the model written as the result (the last one that identifies
    /// the requested friction model).
    pub chosen: usize,
    /// IDIM-LS's decimated samples for the figures: time, measured and reconstructed force.
    pub idim_force: Vec<(f64, f64, f64)>,
    /// The static map's points (speed, mean force), if it ran.
    pub static_points: Vec<(f64, f64)>,
    /// Breakaway force per direction from the onsets of motion, if any.
    pub breakaway: (Option<f64>, Option<f64>),
    /// Cross-validation: the chosen model replayed on another experiment.
    pub validation: Option<(String, Replay)>,
}

impl Identification {
    /// The chosen method's result.
    pub fn chosen(&self) -> &MethodResult {
        &self.methods[self.chosen]
    }

    /// The chosen model as written to its file: described by its method, its friction model and
    /// the record it came from.
    pub fn chosen_model(&self, exp: &Experiment) -> crate::identified::IdentifiedModel {
        let c = self.chosen();
        let mut model = c.model.clone();
        model.description = format!(
            "identified by {} ({} friction) from {}",
            c.method.name(),
            c.friction.name(),
            exp.record.label()
        );
        model
    }
}

/// The force at the sample instants as the central differences of the position see it, from the
/// logged control. The control `u[k]` is held over `[kT, (k+1)T)`; the current loop (first-order
/// lag `Tei`) gives the motor force, exactly for a held input: `m1[k+1] = g u[k] + (m1[k] -
/// g u[k]) e`, `e = exp(-T/Tei)`, and its mean over the interval `mbar[k] = g u[k] + (m1[k] -
/// g u[k]) (Tei/T) (1 - e)`. The second difference of the position at `kT` is `T^2 / M` times
/// the mean force of the two intervals around `kT` (less friction), so the force of row `k` is
/// `(mbar[k-1] + mbar[k]) / 2`: centred on `kT` like the differences. (`m1(kT)` itself would
/// lag them by half a sample, which biases the inertia by about `Fv T / 2`.)
pub fn motor_force(exp: &Experiment) -> Vec<f64> {
    let held = exp.force();
    let t = exp.controller.sample_time;
    let tei = exp.axis.tei.unwrap_or(DEFAULT_TEI);
    let e = (-t / tei).exp();
    let mean_factor = tei / t * (1.0 - e);
    let mut out = Vec::with_capacity(held.len());
    let mut m1 = held.first().copied().unwrap_or(0.0);
    let mut prev_mean = None;
    for &f in &held {
        let mean = f + (m1 - f) * mean_factor;
        out.push(match prev_mean {
            Some(p) => 0.5 * (p + mean),
            None => mean,
        });
        prev_mean = Some(mean);
        m1 = f + (m1 - f) * e;
    }
    out
}

fn inertia_name(exp: &Experiment) -> &'static str {
    if exp.axis.system == UnitSystem::Linear {
        "mass"
    } else {
        "inertia"
    }
}

fn param_name(exp: &Experiment, p: Param) -> String {
    match p {
        Param::Inertia => inertia_name(exp).into(),
        other => other.name().into(),
    }
}

/// The current-loop lag used when the experiment does not give one (the scenario default).
pub const DEFAULT_TEI: f64 = 0.5e-3;

/// Bases of the written model: `rated_speed` (given, or the largest filtered speed of the record
/// rounded up to two significant digits) and `rated_force` (given, or the force at the
/// controller's output limit, or the largest force of the record rounded up likewise).
fn bases(exp: &Experiment, speed: &[f64], force: &[f64]) -> (f64, f64) {
    let up2 = |v: f64| {
        if !(v.is_finite() && v > 0.0) {
            return 1.0;
        }
        let e = 10f64.powf(v.log10().floor() - 1.0);
        (v / e).ceil() * e
    };
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let speed_base = exp
        .identify
        .rated_speed
        .unwrap_or_else(|| up2(max_abs(speed)));
    let force_base = exp.identify.rated_torque.unwrap_or_else(|| {
        exp.controller
            .output_limit
            .map(|l| l * exp.controller.output_gain)
            .unwrap_or_else(|| up2(max_abs(force)))
    });
    (speed_base, force_base)
}

/// The rigid-body and friction levels a model is built on (IDIM-LS's, or a fit's).
#[derive(Clone, Copy)]
struct Base {
    inertia: f64,
    viscous: f64,
    coulomb: f64,
    offset: f64,
}

fn template(
    exp: &Experiment,
    base: &Base,
    bases: (f64, f64),
    friction: IdentifiedFriction,
) -> IdentifiedModel {
    IdentifiedModel {
        name: format!("identified: {}", exp.name),
        description: String::new(),
        system: exp.axis.system,
        inertia: base.inertia,
        friction,
        offset: base.offset,
        rated_speed: bases.0,
        rated_torque: bases.1,
        tei: exp.axis.tei.unwrap_or(DEFAULT_TEI),
        sample_time: exp.controller.sample_time,
        encoder_resolution: exp.axis.encoder_resolution,
        notes: Vec::new(),
    }
}

/// An IDIM-LS estimate (every parameter of the model it ran is there).
fn estimate(r: &IdimResult, p: Param) -> f64 {
    r.value(p).unwrap_or(0.0)
}

fn parameters_of(exp: &Experiment, est: &[Estimate]) -> Vec<Parameter> {
    est.iter()
        .map(|e| Parameter::new(&param_name(exp, e.param), e.value, Some(e.std)))
        .collect()
}

/// Identifies `exp` with its `[identify]` settings; `validate`, if given, is replayed with the
/// chosen model.
pub fn identify(
    exp: &Experiment,
    validate: Option<&Experiment>,
) -> Result<Identification, Failure> {
    let spec = &exp.identify;
    let t = exp.controller.sample_time;
    let force = motor_force(exp);
    let input = |e: stiction_identify::IdentError| Failure::Input(format!("{}: {e}", exp.name));
    let motion =
        stiction_identify::filtered_motion(exp.position(), t, spec.lowpass_hz, spec.lowpass_order)
            .map_err(input)?;
    let bases = bases(exp, &motion.speed, &force);
    let mut methods = Vec::new();
    // IDIM-LS always runs: it starts the output-error fit and gives the static map its inertia.
    let rigid = if spec.friction == FrictionKind::Asymmetric {
        RigidModel::Asymmetric
    } else {
        RigidModel::Symmetric
    };
    let idim = idim_ls_filtered(
        &motion,
        &force,
        &IdimOptions {
            sample_time: t,
            lowpass_hz: spec.lowpass_hz,
            lowpass_order: spec.lowpass_order,
            decimation: spec.decimation,
            model: rigid,
            edge_samples: None,
            speed_deadband: None,
        },
    )
    .map_err(input)?;
    let base = match rigid {
        RigidModel::Symmetric => Base {
            inertia: estimate(&idim, Param::Inertia),
            viscous: estimate(&idim, Param::Viscous),
            coulomb: estimate(&idim, Param::Coulomb),
            offset: estimate(&idim, Param::Offset),
        },
        RigidModel::Asymmetric => {
            let (cp, cn) = (
                estimate(&idim, Param::CoulombPositive),
                estimate(&idim, Param::CoulombNegative),
            );
            Base {
                inertia: estimate(&idim, Param::Inertia),
                viscous: 0.5
                    * (estimate(&idim, Param::ViscousPositive)
                        + estimate(&idim, Param::ViscousNegative)),
                coulomb: 0.5 * (cp + cn),
                offset: 0.5 * (cp - cn),
            }
        }
    };
    if !base.inertia.is_finite() || base.inertia <= 0.0 {
        return Err(Failure::Input(format!(
            "{}: IDIM-LS gives a {} of {} <= 0: the record does not excite the acceleration \
             (use bang-bang accelerations, both directions)",
            exp.name,
            inertia_name(exp),
            base.inertia
        )));
    }
    let mut coulomb_model = template(
        exp,
        &base,
        bases,
        IdentifiedFriction::Coulomb {
            coulomb: base.coulomb.max(0.0),
            viscous: base.viscous.max(0.0),
        },
    );
    if rigid == RigidModel::Asymmetric {
        coulomb_model.notes.push(format!(
            "Asymmetric friction: viscous {} (positive speed) and {} (negative speed); a \
             scenario's friction is symmetric, so the file holds their mean, and the Coulomb \
             levels' difference is the offset.",
            estimate(&idim, Param::ViscousPositive),
            estimate(&idim, Param::ViscousNegative)
        ));
    }
    let coulomb_drive = coulomb_model.drive_model();
    let setup = ReplaySetup::with_measured(
        exp,
        coulomb_drive.units,
        coulomb_drive.plant.tm,
        coulomb_drive.plant.tei,
        Some((motion.position.clone(), motion.speed.clone())),
    )?;
    let replay0 = setup.run(&coulomb_drive)?;
    let idim_force = idim
        .sample_index
        .iter()
        .zip(idim.force.iter().zip(&idim.force_model))
        .map(|(&k, (&y, &yh))| (k as f64 * t, y, yh))
        .collect();
    methods.push(MethodResult {
        method: Method::IdimLs,
        friction: if rigid == RigidModel::Asymmetric {
            FrictionKind::Asymmetric
        } else {
            FrictionKind::Coulomb
        },
        parameters: parameters_of(exp, &idim.parameters),
        relative_error_percent: idim.relative_error_percent,
        condition_number: Some(idim.condition_number).filter(|c| c.is_finite()),
        simulations: None,
        model: coulomb_model.clone(),
        replay: replay0,
    });
    let mut static_points = Vec::new();
    let mut breakaway_forces = (None, None);
    // The output-error fit starts from IDIM-LS, with the static map's Coulomb, viscous and
    // offset where it determined them, and the breakaway force as the static level.
    let mut start = base;
    let mut breakaway_level = None;
    if spec.methods.contains(&Method::StaticMap) {
        let points = constant_speed_points(
            &motion.speed,
            &motion.acceleration,
            &force,
            &StretchOptions::new(t),
        )
        .map_err(input)?;
        let map = fit_stribeck(&points).map_err(input)?;
        let onset = breakaway(&motion.speed, &force, &BreakawayOptions::new(t)).map_err(input)?;
        static_points = points.iter().map(|p| (p.speed, p.force)).collect();
        breakaway_forces = (
            onset.positive.map(|e| e.force),
            onset.negative.map(|e| e.force),
        );
        let v = |p| map.value(p);
        let (fc, fs) = (v(StribeckParam::Coulomb), v(StribeckParam::Static));
        let (vs, d) = (v(StribeckParam::StribeckSpeed), v(StribeckParam::Exponent));
        let model = template(
            exp,
            &Base {
                offset: v(StribeckParam::Offset),
                ..base
            },
            bases,
            IdentifiedFriction::Stribeck {
                static_level: fs.max(fc).max(0.0),
                coulomb: fc.max(0.0),
                viscous: v(StribeckParam::Viscous).max(0.0),
                stribeck_speed: vs,
                exponent: d,
            },
        );
        for (p, slot) in [
            (StribeckParam::Coulomb, &mut start.coulomb),
            (StribeckParam::Viscous, &mut start.viscous),
            (StribeckParam::Offset, &mut start.offset),
        ] {
            if let Some(e) = map
                .parameters
                .iter()
                .find(|e| e.param == p && e.std.is_some())
            {
                *slot = e.value;
            }
        }
        // Breakaway to the positive side at Fs + off, to the negative at Fs - off.
        breakaway_level = match breakaway_forces {
            (Some(p), Some(n)) => Some(0.5 * (p + n)),
            (Some(p), None) => Some(p - start.offset),
            (None, Some(n)) => Some(n + start.offset),
            (None, None) => None,
        };
        let replay = setup.run(&model.drive_model())?;
        let norm_f = points.iter().map(|p| p.force * p.force).sum::<f64>().sqrt();
        methods.push(MethodResult {
            method: Method::StaticMap,
            friction: FrictionKind::Stribeck,
            parameters: map
                .parameters
                .iter()
                .map(|e| Parameter::new(e.param.name(), e.value, e.std))
                .collect(),
            relative_error_percent: if norm_f > 0.0 {
                100.0 * map.residual_norm / norm_f
            } else {
                0.0
            },
            condition_number: map.condition_number,
            simulations: None,
            model,
            replay,
        });
    }
    if spec.methods.contains(&Method::OutputError) {
        methods.push(output_error(
            exp,
            &setup,
            &start,
            bases,
            breakaway_level,
            &motion.speed,
        )?);
    }
    let chosen = methods.len() - 1;
    let validation = match validate {
        Some(v) => {
            let m = methods[chosen].model.drive_model();
            let r = crate::replay::replay(v, &m)?;
            Some((v.name.clone(), r))
        }
        None => None,
    };
    Ok(Identification {
        methods,
        chosen,
        idim_force,
        static_points,
        breakaway: breakaway_forces,
        validation,
    })
}

/// The parameters of the output-error fit and how each maps from the fit's variable `x`
/// (positive ones as `p0 exp(x)`, the offset as `p0 + scale x`).
#[derive(Clone, Copy)]
enum Scale {
    Log(f64),
    Linear(f64, f64),
}

impl Scale {
    fn value(self, x: f64) -> f64 {
        match self {
            Scale::Log(p0) => p0 * x.clamp(-30.0, 30.0).exp(),
            Scale::Linear(p0, s) => p0 + s * x,
        }
    }
    /// `dp/dx` at `x` (for the standard deviation of `p` from that of `x`).
    fn slope(self, x: f64) -> f64 {
        match self {
            Scale::Log(_) => self.value(x),
            Scale::Linear(_, s) => s,
        }
    }
}

/// Stribeck speeds tried before the output-error fit.
const GRID_POINTS: usize = 24;

fn output_error(
    exp: &Experiment,
    setup: &ReplaySetup,
    base: &Base,
    bases: (f64, f64),
    breakaway_level: Option<f64>,
    speed: &[f64],
) -> Result<MethodResult, Failure> {
    let spec = &exp.identify;
    let vmax = speed.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    let coulomb0 = base.coulomb.max(1e-9);
    let fs0 = breakaway_level
        .filter(|b| *b > 1.02 * coulomb0)
        .unwrap_or(1.3 * coulomb0);
    let d0 = 2.0;
    let viscous0 = base.viscous.max(1e-9 * coulomb0 / vmax);
    let lugre = spec.friction == FrictionKind::LuGre;
    // Names, scales: inertia, viscous, coulomb, offset, static excess (Fs - Fc), vs, d
    // [, sigma0, sigma1].
    let mut names = vec![
        inertia_name(exp).to_string(),
        if lugre {
            "sigma2".into()
        } else {
            "viscous".into()
        },
        "coulomb".into(),
        "offset".into(),
        "static".into(),
        "stribeck_speed".into(),
        "exponent".into(),
    ];
    let mut scales = vec![
        Scale::Log(base.inertia),
        Scale::Log(viscous0),
        Scale::Log(coulomb0),
        Scale::Linear(base.offset, 0.05 * coulomb0),
        Scale::Log((fs0 - coulomb0).max(0.05 * coulomb0)),
        Scale::Log(vmax),
        Scale::Log(d0),
    ];
    if lugre {
        // Bristle stiffness: the static level reached over about ten encoder counts (of 1 um
        // without a quantum); damping critical against the mass.
        let q = exp.axis.encoder_resolution.unwrap_or(1e-6);
        let sigma0 = fs0 / (10.0 * q);
        names.push("sigma0".into());
        names.push("sigma1".into());
        scales.push(Scale::Log(sigma0));
        scales.push(Scale::Log(2.0 * (sigma0 * base.inertia).sqrt()));
    }
    let model_of = |x: &[f64]| -> IdentifiedModel {
        let p: Vec<f64> = scales.iter().zip(x).map(|(s, &x)| s.value(x)).collect();
        let friction = if lugre {
            IdentifiedFriction::LuGre {
                static_level: p[2] + p[4],
                coulomb: p[2],
                stribeck_speed: p[5],
                exponent: p[6],
                sigma0: p[7],
                sigma1: p[8],
                sigma2: p[1],
            }
        } else {
            IdentifiedFriction::Stribeck {
                static_level: p[2] + p[4],
                coulomb: p[2],
                viscous: p[1],
                stribeck_speed: p[5],
                exponent: p[6],
            }
        };
        template(
            exp,
            &Base {
                inertia: p[0],
                viscous: p[1],
                coulomb: p[2],
                offset: p[3],
            },
            bases,
            friction,
        )
    };
    let measured = setup.measured_control();
    let norm_u = measured
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
        .max(1e-300);
    let qm = setup.measured_position_filtered();
    let norm_q = qm.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    let w = spec.position_weight;
    let n = measured.len();
    let rows = if w > 0.0 { 2 * n } else { n };
    // A candidate whose simulation fails gets large residuals: the fit steps back from it.
    // The fit simulates an ideal encoder: with the quantum the control signal is a discontinuous
    // function of the parameters, which a finite-difference Jacobian cannot follow. The replay of
    // the result uses the experiment's encoder.
    let ideal = |x: &[f64]| {
        let mut m = model_of(x).drive_model();
        m.encoder_quantum = None;
        m
    };
    let residuals = |x: &[f64], out: &mut [f64]| match setup.simulate(&ideal(x)) {
        Ok(sim) => {
            for k in 0..n {
                out[k] = (sim.control[k] - measured[k]) / norm_u;
            }
            if w > 0.0 {
                for k in 0..n {
                    out[n + k] = w * (sim.position[k] - qm[k]) / norm_q;
                }
            }
        }
        Err(_) => out.iter_mut().for_each(|r| *r = 1.0),
    };
    let np = scales.len();
    // A fit of the parameters `active` (indices into `x`), the others held at `x_start`. The
    // points of a Jacobian are simulated in parallel; results land by index (deterministic).
    let stage = |active: &[usize], x_start: &[f64], budget: usize| {
        let embed = |sub: &[f64]| {
            let mut x = x_start.to_vec();
            for (k, &j) in active.iter().enumerate() {
                x[j] = sub[k];
            }
            x
        };
        let evaluate = |points: &[f64], out: &mut [f64]| -> Result<(), std::convert::Infallible> {
            out.par_chunks_mut(rows)
                .zip(points.par_chunks(active.len()))
                .for_each(|(o, p)| residuals(&embed(p), o));
            Ok(())
        };
        let sub0: Vec<f64> = active.iter().map(|&j| x_start[j]).collect();
        fit_batched(
            evaluate,
            &sub0,
            rows,
            &FitOptions {
                max_evaluations: budget,
                // Relative steps of 1e-3 in the log-parameters: the simulated control is exact
                // to the integrator's tolerance, not to rounding, so sqrt(eps) steps would
                // difference noise.
                relative_step: 1e-3,
                tolerance: 1e-8,
                ..FitOptions::default()
            },
        )
        .map(|r| (embed(&r.x), r))
        .map_err(|e| Failure::Run(format!("{}: output-error fit: {e}", exp.name)))
    };
    // The Stribeck speed from a grid first: the control error is far from convex in it (a
    // slightly wrong Stribeck speed shifts every stick-slip event of a slow move), with a
    // minimum about 20 % wide. The best of 24 speeds spaced by a factor 1.16 from 0.2 % to 6 %
    // of the largest speed, simulated in parallel, starts the fit.
    let grid: Vec<Vec<f64>> = (0..GRID_POINTS)
        .map(|i| {
            let mut x = vec![0.0; np];
            x[5] = 0.002f64.ln() + (30.0f64).ln() * i as f64 / (GRID_POINTS - 1) as f64;
            x
        })
        .collect();
    let costs: Vec<f64> = grid
        .par_iter()
        .map(|x| {
            let mut r = vec![0.0; rows];
            residuals(x, &mut r);
            r.iter().map(|v| v * v).sum::<f64>()
        })
        .collect();
    let best = (0..grid.len()).fold(0, |b, i| if costs[i] < costs[b] { i } else { b });
    // First the nonlinear parameters alone (the linear ones held at IDIM-LS and the static
    // map), then every parameter from there: the joint fit from the start wanders along the
    // valley where the Coulomb, static and viscous levels trade off.
    let nonlinear: Vec<usize> = (4..np).collect();
    let all: Vec<usize> = (0..np).collect();
    let budget = spec.max_simulations - grid.len();
    let (x1, r1) = stage(&nonlinear, &grid[best], budget / 2)?;
    let (x, r) = stage(&all, &x1, budget - r1.evaluations)?;
    let r = stiction_identify::FitResult {
        x,
        evaluations: r.evaluations + r1.evaluations + grid.len(),
        ..r
    };
    let model = model_of(&r.x);
    let replay = setup.run(&model.drive_model())?;
    let mut parameters: Vec<Parameter> = names
        .iter()
        .zip(&scales)
        .zip(r.x.iter().zip(&r.std))
        .map(|((name, s), (&x, std))| {
            let v = s.value(x);
            Parameter::new(name, v, std.map(|sd| sd * s.slope(x).abs()))
        })
        .collect();
    // `static` is fitted as its excess over the Coulomb level: report the level itself.
    let fc = parameters[2].value;
    let excess = parameters[4].clone();
    parameters[4] = Parameter::new("static", fc + excess.value, excess.std);
    Ok(MethodResult {
        method: Method::OutputError,
        friction: spec.friction,
        parameters,
        relative_error_percent: replay.errors.control_error_percent,
        condition_number: r.condition_number,
        simulations: Some(r.evaluations),
        model,
        replay,
    })
}
