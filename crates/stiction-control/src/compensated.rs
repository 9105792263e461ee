//! A cascade (structure A, B or C) with the friction compensation methods beyond the paper.

use crate::cascade::{Extras, Measured};
use crate::{
    Cascade, CascadeInput, CascadeOutput, CascadeState, Dither, DitherState, Error,
    FrictionFeedforward, HuntingMeasure, KnockInput, KnockOutput, KnockState, LugreObserver,
    LugreObserverOutput, LugreObserverState, Mode, Param, Real, ReferenceFeedforward,
    ReferenceFeedforwardParams, ReferenceFeedforwardState,
};

/// Which speed drives a friction compensation's model (its sign, its Stribeck level).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SpeedSource {
    /// The reference speed: `wR[k]` in speed mode, `(TB/T)(aR[k] - aR[k-1])` in position mode
    /// (see [`ReferenceFeedforward`]). Knows the intended direction before the drive moves and
    /// does not chatter with measurement noise; wrong when the drive does not follow.
    #[default]
    Reference,
    /// The measured speed `wm[k]`: follows the actual motion, but is zero while the drive sticks
    /// (no breakaway help) and carries the encoder's quantization.
    Measured,
}

/// Parameters of [`CompensatedCascade`]: the cascade and the methods added to it (each `None` or
/// absent when not used).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompensatedCascadeParams<F> {
    /// The structure (A, B, C or B+C), in speed or position mode.
    pub cascade: Cascade<F>,
    /// Model-based friction feedforward.
    pub friction_feedforward: Option<FrictionFeedforward<F>>,
    /// The speed of the friction feedforward's model.
    pub friction_source: SpeedSource,
    /// LuGre observer, its estimate fed forward.
    pub lugre: Option<LugreObserver<F>>,
    /// The speed driving the LuGre observer.
    pub lugre_source: SpeedSource,
    /// Speed and acceleration feedforward from the reference (`position_reference` must match
    /// the cascade's mode).
    pub reference_feedforward: Option<ReferenceFeedforward<F>>,
    /// A measure against hunting at rest (position mode, a speed controller with an integral).
    pub hunting: Option<HuntingMeasure<F>>,
    /// Dither torque.
    pub dither: Option<Dither<F>>,
}

impl<F: Real> CompensatedCascadeParams<F> {
    /// The cascade alone.
    pub fn new(cascade: Cascade<F>) -> Self {
        Self {
            cascade,
            friction_feedforward: None,
            friction_source: SpeedSource::Reference,
            lugre: None,
            lugre_source: SpeedSource::Reference,
            reference_feedforward: None,
            hunting: None,
            dither: None,
        }
    }
}

/// A [`Cascade`] with friction compensation (see `docs/MODEL.md`, "Methods beyond the paper").
/// Per sample `k`, after the cascade has measured `wm[k]`:
///
/// ```text
/// wR   = Ka (aR - am) + wff                          (position mode; wff: reference feedforward)
/// mcomp = m_ff(w_src) + mf_hat_LuGre(w_src) + mff_accel + md       (per-unit torque)
/// u    = speed controller (..., ff = mcomp / g, integral held by a freeze or the knock)
/// m1R  = g (u + injected)      or, while the knock acts,  m1R = g (pulse/g + injected)
/// ```
///
/// All additions are torques or speeds entering before the output limit; the knock replaces the
/// limited output. Every method combines with A, B, C and B+C; the speed feedforward and the
/// hunting measures need position mode, the freeze an integral. The linear analysis of
/// `stiction-design` is of the [`Cascade`] alone: the feedforward terms do not change the loop's
/// poles, the others are nonlinear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompensatedCascade<F> {
    /// See [`CompensatedCascadeParams::cascade`].
    pub cascade: Cascade<F>,
    /// See [`CompensatedCascadeParams::friction_feedforward`].
    pub friction_feedforward: Option<FrictionFeedforward<F>>,
    /// See [`CompensatedCascadeParams::friction_source`].
    pub friction_source: SpeedSource,
    /// See [`CompensatedCascadeParams::lugre`].
    pub lugre: Option<LugreObserver<F>>,
    /// See [`CompensatedCascadeParams::lugre_source`].
    pub lugre_source: SpeedSource,
    /// See [`CompensatedCascadeParams::reference_feedforward`].
    pub reference_feedforward: Option<ReferenceFeedforward<F>>,
    /// See [`CompensatedCascadeParams::hunting`].
    pub hunting: Option<HuntingMeasure<F>>,
    /// See [`CompensatedCascadeParams::dither`].
    pub dither: Option<Dither<F>>,
    /// The reference differencing used for the reference speed (the feedforward's, or one with
    /// zero gains).
    reference: ReferenceFeedforward<F>,
}

/// State of a [`CompensatedCascade`]. `Default` is the drive at rest.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CompensatedCascadeState<F> {
    /// The cascade's.
    pub cascade: CascadeState<F>,
    /// The reference differencing (previous reference and reference speed).
    pub reference: ReferenceFeedforwardState<F>,
    /// The LuGre observer's bristle deflection.
    pub lugre: LugreObserverState<F>,
    /// The knock controller's phase.
    pub knock: KnockState<F>,
    /// The dither's phase.
    pub dither: DitherState<F>,
}

/// Breakdown of one [`CompensatedCascade`] step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CompensatedCascadeOutput<F> {
    /// The cascade's breakdown; `output` is `m1R[k]`.
    pub cascade: CascadeOutput<F>,
    /// `wr[k]`, the reference speed (per-unit speed).
    pub reference_speed: F,
    /// `wff[k]`, added to the speed reference (per-unit speed).
    pub speed_feedforward: F,
    /// `m_ff[k]`, the model-based friction feedforward (per-unit torque).
    pub friction_feedforward: F,
    /// The LuGre observer's step, when there is one.
    pub lugre: Option<LugreObserverOutput<F>>,
    /// `mff[k]`, the acceleration feedforward (per-unit torque).
    pub acceleration_feedforward: F,
    /// `md[k]`, the dither (per-unit torque).
    pub dither: F,
    /// `mcomp[k]`, the sum of the torque additions (per-unit torque).
    pub compensation: F,
    /// `true` when a hunting measure held the integral.
    pub integral_held: bool,
    /// The knock controller's output, when there is one.
    pub knock: Option<KnockOutput<F>>,
}

impl<F: Real> CompensatedCascade<F> {
    /// Validated constructor: every part, and the combinations (the speed feedforward and the
    /// hunting measures need position mode, the freeze an integral, the reference feedforward's
    /// reference kind the cascade's mode).
    pub fn try_new(params: CompensatedCascadeParams<F>) -> Result<Self, Error> {
        let position_mode = matches!(params.cascade.mode, Mode::Position(_));
        let reference = match params.reference_feedforward {
            Some(r) => r,
            None => ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
                position_reference: position_mode,
                tb_over_t: params.cascade.differentiator.tb_over_t,
                tm_over_t: F::ONE,
                speed_gain: F::ZERO,
                acceleration_gain: F::ZERO,
            })?,
        };
        let s = Self {
            cascade: params.cascade,
            friction_feedforward: params.friction_feedforward,
            friction_source: params.friction_source,
            lugre: params.lugre,
            lugre_source: params.lugre_source,
            reference_feedforward: params.reference_feedforward,
            hunting: params.hunting,
            dither: params.dither,
            reference,
        };
        s.validate()?;
        Ok(s)
    }

    /// The parameters this was built from.
    pub fn params(&self) -> CompensatedCascadeParams<F> {
        CompensatedCascadeParams {
            cascade: self.cascade,
            friction_feedforward: self.friction_feedforward,
            friction_source: self.friction_source,
            lugre: self.lugre,
            lugre_source: self.lugre_source,
            reference_feedforward: self.reference_feedforward,
            hunting: self.hunting,
            dither: self.dither,
        }
    }

    /// Check every part and the combinations.
    pub fn validate(&self) -> Result<(), Error> {
        self.cascade.validate()?;
        let position_mode = matches!(self.cascade.mode, Mode::Position(_));
        if let Some(f) = &self.friction_feedforward {
            f.validate()?;
        }
        if let Some(l) = &self.lugre {
            l.validate()?;
        }
        self.reference.validate()?;
        if self.reference.position_reference != position_mode {
            return Err(Error::Inconsistent(Param::ReferenceKind));
        }
        if let Some(h) = &self.hunting {
            h.validate()?;
            let needs_integral = matches!(h, HuntingMeasure::Freeze(_));
            if !position_mode
                || (needs_integral && !self.cascade.speed_controller.form.has_integral())
            {
                return Err(Error::Inconsistent(Param::HuntingMeasure));
            }
        }
        if let Some(d) = &self.dither {
            d.validate()?;
        }
        Ok(())
    }

    /// One control step at sample `k` (see the type's documentation for the order).
    #[inline]
    pub fn update(
        &self,
        state: &mut CompensatedCascadeState<F>,
        input: CascadeInput<F>,
    ) -> CompensatedCascadeOutput<F> {
        let r = self.reference.update(&mut state.reference, input.reference);
        let dither = match &self.dither {
            Some(d) => d.update(&mut state.dither),
            None => F::ZERO,
        };
        let mut friction_feedforward = F::ZERO;
        let mut lugre = None;
        let mut knock = None;
        let mut integral_held = false;
        let mut compensation = F::ZERO;
        let lugre_state = &mut state.lugre;
        let knock_state = &mut state.knock;
        let cascade = self
            .cascade
            .update_with(&mut state.cascade, input, |m: Measured<F>| {
                let source = |s: SpeedSource| match s {
                    SpeedSource::Reference => r.reference_speed,
                    SpeedSource::Measured => m.speed_meas,
                };
                if let Some(f) = &self.friction_feedforward {
                    friction_feedforward = f.update(source(self.friction_source));
                }
                let mut torque = friction_feedforward;
                if let Some(l) = &self.lugre {
                    let o = l.update(lugre_state, source(self.lugre_source));
                    torque = torque + o.friction;
                    lugre = Some(o);
                }
                torque = torque + r.torque + dither;
                compensation = torque;
                let mut x = Extras {
                    // Without a reference feedforward nothing is added, not `0 * wr`: that is -0
                    // for a falling reference, and `add_signed_zero(+0, -0)` gives a speed
                    // reference of -0 where the cascade alone has +0.
                    speed_offset: if self.reference_feedforward.is_some() {
                        r.speed
                    } else {
                        F::ZERO
                    },
                    torque,
                    ..Extras::NONE
                };
                match &self.hunting {
                    None => {}
                    Some(HuntingMeasure::Freeze(f)) => {
                        x.hold_integral = f.update(m.position_error);
                        x.dead_band = f.dead_band && x.hold_integral;
                    }
                    Some(HuntingMeasure::Knock(k)) => {
                        let o = k.update(
                            knock_state,
                            KnockInput {
                                position_error: m.position_error,
                                speed: m.speed_meas,
                            },
                        );
                        if o.active {
                            x.hold_integral = true;
                            x.output_override = Some(o.torque);
                        }
                        knock = Some(o);
                    }
                }
                integral_held = x.hold_integral;
                x
            });
        CompensatedCascadeOutput {
            cascade,
            reference_speed: r.reference_speed,
            speed_feedforward: r.speed,
            friction_feedforward,
            lugre,
            acceleration_feedforward: r.torque,
            dither,
            compensation,
            integral_held,
            knock,
        }
    }
}
