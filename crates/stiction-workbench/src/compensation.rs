//! The friction compensation methods of one structure, resolved to per-unit numbers: what a
//! scenario's `[structure.friction_feedforward]`, `[structure.lugre_observer]`,
//! `[structure.reference_feedforward]`, `[structure.hunting]` and `[structure.dither]` tables
//! become, and how they are built around a designed cascade.

use stiction_control::{
    Cascade, CompensatedCascade, CompensatedCascadeParams, Dither, DitherParams, DitherWaveform,
    Error, FrictionCurve, FrictionCurveParams, FrictionFeedforward, FrictionFeedforwardParams,
    HuntingMeasure, IntegratorFreeze, IntegratorFreezeParams, Knock, KnockParams, LugreObserver,
    LugreObserverParams, Mode, ReferenceFeedforward, ReferenceFeedforwardParams, SpeedSource,
};
use stiction_design::Drive;

/// Model-based friction feedforward (per-unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionFeedforwardSpec {
    /// The compensated curve (already scaled by the file's `level`).
    pub curve: FrictionCurveParams<f64>,
    /// The speed of the model.
    pub source: SpeedSource,
    /// The zero-speed band (per-unit speed).
    pub zero_speed_band: f64,
    /// The file's `level` (the curve's torques relative to the model they came from; for
    /// reports).
    pub level: f64,
}

/// LuGre observer (per-unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LugreSpec {
    /// The steady-state curve; its `viscous` is `sigma2`.
    pub curve: FrictionCurveParams<f64>,
    /// Bristle stiffness.
    pub sigma0: f64,
    /// Bristle damping.
    pub sigma1: f64,
    /// The speed driving the observer.
    pub source: SpeedSource,
}

/// Speed and acceleration feedforward gains (dimensionless).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceFeedforwardSpec {
    /// `kvf` (0 in speed mode).
    pub speed_gain: f64,
    /// `kaf`.
    pub acceleration_gain: f64,
}

/// The knock controller's settings (per-unit; the drive's `TM`, `TB`, `T`, `Tei` come from the
/// design model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnockSpec {
    /// Target band (per-unit position).
    pub band: f64,
    /// Knock zone (per-unit position).
    pub zone: f64,
    /// The Coulomb torque the pulses are computed for.
    pub coulomb: f64,
    /// The breakaway torque the pulses must exceed.
    pub breakaway: f64,
    /// Largest pulse amplitude (per-unit torque).
    pub max_amplitude: f64,
    /// Longest pulse (samples).
    pub max_pulse_samples: u32,
    /// Samples at rest before a decision.
    pub rest_samples: u32,
    /// At-rest speed band (per-unit speed).
    pub rest_speed: f64,
}

/// A measure against hunting at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HuntingSpec {
    /// Integrator freeze (`dead_band: false`) or dead band, within `band` (per-unit position).
    Freeze {
        /// Target band (per-unit position).
        band: f64,
        /// The position error inside the band counts as zero too.
        dead_band: bool,
    },
    /// Impulsive control.
    Knock(KnockSpec),
}

/// Dither.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DitherSpec {
    /// Amplitude (per-unit torque).
    pub amplitude: f64,
    /// Frequency (Hz).
    pub frequency: f64,
    /// Sine or square.
    pub waveform: DitherWaveform,
}

/// Every compensation of one structure; `Default` is none (the paper's structure alone).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Compensation {
    /// Model-based friction feedforward.
    pub friction_feedforward: Option<FrictionFeedforwardSpec>,
    /// LuGre observer.
    pub lugre: Option<LugreSpec>,
    /// Reference feedforward.
    pub reference_feedforward: Option<ReferenceFeedforwardSpec>,
    /// Hunting measure.
    pub hunting: Option<HuntingSpec>,
    /// Dither.
    pub dither: Option<DitherSpec>,
}

fn source_name(s: SpeedSource) -> &'static str {
    match s {
        SpeedSource::Reference => "reference speed",
        SpeedSource::Measured => "measured speed",
    }
}

impl Compensation {
    /// `true` without any method.
    pub fn is_empty(&self) -> bool {
        *self == Compensation::default()
    }

    /// One line per method, for reports (`friction feedforward: Stribeck, reference speed`).
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(f) = &self.friction_feedforward {
            let c = &f.curve;
            let model = if c.breakaway > c.coulomb {
                "Stribeck"
            } else if c.viscous > 0.0 {
                "Coulomb + viscous"
            } else {
                "Coulomb"
            };
            let level = if f.level == 1.0 {
                String::new()
            } else {
                format!(
                    " at {} % of the model",
                    crate::message::num(100.0 * f.level)
                )
            };
            out.push(format!(
                "friction feedforward: {model}{level}, sign from the {}",
                source_name(f.source)
            ));
        }
        if let Some(l) = &self.lugre {
            out.push(format!(
                "LuGre observer driven by the {}",
                source_name(l.source)
            ));
        }
        if let Some(r) = &self.reference_feedforward {
            out.push(format!(
                "reference feedforward: speed x{}, acceleration x{}",
                crate::message::num(r.speed_gain),
                crate::message::num(r.acceleration_gain)
            ));
        }
        match &self.hunting {
            Some(HuntingSpec::Freeze { dead_band, .. }) => out.push(
                if *dead_band {
                    "dead band near the target"
                } else {
                    "integrator freeze near the target"
                }
                .into(),
            ),
            Some(HuntingSpec::Knock(_)) => out.push("knock (impulsive) control at rest".into()),
            None => {}
        }
        if let Some(d) = &self.dither {
            out.push(format!(
                "dither: {} Hz {}",
                crate::message::num(d.frequency),
                match d.waveform {
                    DitherWaveform::Sine => "sine",
                    DitherWaveform::Square => "square",
                }
            ));
        }
        out
    }

    /// The cascade with these methods, for the design model `drive` (its `TM`, `TB`, `T`, `Tei`
    /// parameterize the reference feedforward and the knock).
    pub fn build(
        &self,
        cascade: Cascade<f64>,
        drive: &Drive,
    ) -> Result<CompensatedCascade<f64>, Error> {
        let t = drive.sample_time;
        let position_mode = matches!(cascade.mode, Mode::Position(_));
        let mut p = CompensatedCascadeParams::new(cascade);
        if let Some(f) = &self.friction_feedforward {
            p.friction_feedforward =
                Some(FrictionFeedforward::try_new(FrictionFeedforwardParams {
                    curve: FrictionCurve::try_new(f.curve)?,
                    zero_speed_band: f.zero_speed_band,
                })?);
            p.friction_source = f.source;
        }
        if let Some(l) = &self.lugre {
            p.lugre = Some(LugreObserver::try_new(LugreObserverParams {
                curve: FrictionCurve::try_new(l.curve)?,
                sigma0: l.sigma0,
                sigma1: l.sigma1,
                sample_time: t,
            })?);
            p.lugre_source = l.source;
        }
        if let Some(r) = &self.reference_feedforward {
            p.reference_feedforward =
                Some(ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
                    position_reference: position_mode,
                    tb_over_t: drive.tb / t,
                    tm_over_t: drive.tm / t,
                    speed_gain: r.speed_gain,
                    acceleration_gain: r.acceleration_gain,
                })?);
        }
        p.hunting = match &self.hunting {
            None => None,
            Some(HuntingSpec::Freeze { band, dead_band }) => Some(HuntingMeasure::Freeze(
                IntegratorFreeze::try_new(IntegratorFreezeParams {
                    band: *band,
                    dead_band: *dead_band,
                })?,
            )),
            Some(HuntingSpec::Knock(k)) => {
                Some(HuntingMeasure::Knock(Knock::try_new(KnockParams {
                    band: k.band,
                    zone: k.zone,
                    coulomb: k.coulomb,
                    breakaway: k.breakaway,
                    tm_tb: drive.tm * drive.tb,
                    sample_time: t,
                    current_lag: drive.tei,
                    max_amplitude: k.max_amplitude,
                    max_pulse_samples: k.max_pulse_samples,
                    rest_samples: k.rest_samples,
                    rest_speed: k.rest_speed,
                })?))
            }
        };
        if let Some(d) = &self.dither {
            p.dither = Some(Dither::try_new(DitherParams {
                amplitude: d.amplitude,
                cycles_per_sample: d.frequency * t,
                waveform: d.waveform,
            })?);
        }
        CompensatedCascade::try_new(p)
    }
}
