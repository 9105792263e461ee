//! An identification experiment: a lab record, what its columns are, the axis and its units, and
//! the drive's own controller as it ran. Read from an experiment file by
//! [`crate::input::load_experiment`]; replayed by [`crate::replay`] and identified by
//! [`crate::identify`].

use std::path::PathBuf;

use stiction_design::{LoopMode, SpeedControllerForm};

use crate::record::Record;
use crate::units::{UnitSystem, Units};

/// The record's columns, by the names the experiment file gave them.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    /// Time, s.
    pub time: String,
    /// Measured position (encoder), position unit.
    pub position: String,
    /// Position reference (position unit) or speed reference (speed unit); `None`: zero.
    pub reference: Option<String>,
    /// The signal applied to the drive as logged, controller units (controller output plus the
    /// injected signal, if any).
    pub control: String,
    /// The test signal added to the controller output, controller units; `None`: none.
    pub injected: Option<String>,
}

/// The drive's own controller as it ran: a P position controller (position mode) and a speed
/// controller of form i-p, pi or p, in the axis's units and the controller's own units (volts,
/// say): `Ka` in 1/s, `Kw` in controller units per speed unit, `TI` with the integral gain `1/TI`
/// in controller units per speed unit per s, `output_gain` in N m (rotary) or N (linear) per
/// controller unit, `output_limit` in controller units.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveController {
    /// Sampling time `T`, s (the record's sampling interval).
    pub sample_time: f64,
    /// Speed controller form.
    pub form: SpeedControllerForm,
    /// Position gain `Ka`, 1/s (position mode only).
    pub ka: Option<f64>,
    /// Speed gain `Kw`, controller units per speed unit, `>= 0`.
    pub kw: f64,
    /// Integral time `TI`, speed unit s per controller unit (forms i-p and pi).
    pub ti: Option<f64>,
    /// FIR filter on the position before differencing, `c0` on the newest sample, summing to 1.
    pub speed_filter: Option<Vec<f64>>,
    /// Force (torque) per controller unit, `> 0`.
    pub output_gain: f64,
    /// Limit of the controller output, controller units (before the injected signal is added).
    pub output_limit: Option<f64>,
}

/// Identification methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Inverse dynamic model, least squares.
    IdimLs,
    /// Closed-loop output error (simulation of the experiment, Levenberg-Marquardt).
    OutputError,
    /// Static friction map from the constant-speed stretches of the record.
    StaticMap,
}

impl Method {
    /// The name used in files (`idim-ls`, `output-error`, `static-map`).
    pub fn name(self) -> &'static str {
        match self {
            Method::IdimLs => "idim-ls",
            Method::OutputError => "output-error",
            Method::StaticMap => "static-map",
        }
    }
}

/// Friction model to identify.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrictionKind {
    /// Viscous + Coulomb + offset.
    Coulomb,
    /// Viscous and Coulomb separately for positive and negative speed.
    Asymmetric,
    /// Stribeck curve: static level, Stribeck speed, exponent on top of Coulomb + viscous.
    Stribeck,
    /// LuGre: the Stribeck curve and the bristle parameters `sigma0`, `sigma1`.
    LuGre,
}

impl FrictionKind {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            FrictionKind::Coulomb => "coulomb",
            FrictionKind::Asymmetric => "asymmetric",
            FrictionKind::Stribeck => "stribeck",
            FrictionKind::LuGre => "lugre",
        }
    }
}

/// The `[identify]` settings, defaults resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifySpec {
    /// Methods, in the order they run (IDIM-LS first: it starts the others).
    pub methods: Vec<Method>,
    /// Friction model.
    pub friction: FrictionKind,
    /// Zero-phase Butterworth low-pass of the position, Hz.
    pub lowpass_hz: f64,
    /// Its order.
    pub lowpass_order: usize,
    /// Parallel decimation factor of IDIM-LS.
    pub decimation: usize,
    /// Output error: weight of the position error against the control error (0: control only).
    pub position_weight: f64,
    /// Output error: most simulations of the fit.
    pub max_simulations: usize,
    /// Speed base of the written model file, speed unit (`None`: from the record).
    pub rated_speed: Option<f64>,
    /// Torque (force) base of the written model file (`None`: from the controller's limit).
    pub rated_torque: Option<f64>,
}

/// The axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// Rotary or linear, with its position and speed units.
    pub system: UnitSystem,
    /// Encoder quantum, position unit (`None`: not given).
    pub encoder_resolution: Option<f64>,
    /// Current-loop lag `Tei`, s (`None`: not given).
    pub tei: Option<f64>,
}

impl Axis {
    /// The axis's units with every base 1 (the record's own units).
    pub fn units(&self) -> Units {
        Units {
            system: self.system,
            speed_base: 1.0,
            torque_base: 1.0,
        }
    }
}

/// A validated experiment.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The experiment file.
    pub path: PathBuf,
    /// The record (only the columns named below are kept).
    pub record: Record,
    /// Column names.
    pub columns: Columns,
    /// Whether `reference` is a position or a speed reference.
    pub mode: LoopMode,
    /// The axis.
    pub axis: Axis,
    /// The drive's controller.
    pub controller: DriveController,
    /// Identification settings.
    pub identify: IdentifySpec,
    /// Every file read: the experiment file, then the record.
    pub sources: Vec<PathBuf>,
}

impl Experiment {
    /// Measured position, position unit.
    pub fn position(&self) -> &[f64] {
        self.column(&self.columns.position)
    }
    /// Logged control signal, controller units.
    pub fn control(&self) -> &[f64] {
        self.column(&self.columns.control)
    }
    /// The reference column, or `None` (zero).
    pub fn reference(&self) -> Option<&[f64]> {
        self.columns.reference.as_deref().map(|c| self.column(c))
    }
    /// The injected column, or `None`.
    pub fn injected(&self) -> Option<&[f64]> {
        self.columns.injected.as_deref().map(|c| self.column(c))
    }
    /// Force (torque) applied, `output_gain x control`, in N (N m).
    pub fn force(&self) -> Vec<f64> {
        let g = self.controller.output_gain;
        self.control().iter().map(|u| g * u).collect()
    }
    fn column(&self, name: &str) -> &[f64] {
        // Every column name of `columns` was required when the record was loaded.
        self.record.column(name).unwrap_or(&[])
    }
}
