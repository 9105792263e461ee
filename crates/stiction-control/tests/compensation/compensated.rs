//! `CompensatedCascade`: without compensation it is the cascade bit for bit; the combinations it
//! refuses; the breakdown adds up; the knock's torque reaches `m1R`.

use super::assert_same;
use crate::common::*;
use crate::{RigidPlant, Rng, bench_structures};
use stiction_control::*;

fn ka<F: Real>(cas: &Cascade<F>) -> F {
    match cas.mode {
        Mode::Position(p) => p.ka,
        Mode::Speed => F::ZERO,
    }
}

/// Check that the compensation part of a breakdown is empty.
#[track_caller]
fn assert_nothing_added<F: Real>(o: &CompensatedCascadeOutput<F>, at: &str) {
    let zero = F::ZERO;
    assert!(
        o.friction_feedforward == zero
            && o.acceleration_feedforward == zero
            && o.dither == zero
            && o.compensation == zero
            && o.speed_feedforward == zero
            && o.lugre.is_none()
            && o.knock.is_none()
            && !o.integral_held,
        "{at}: {o:?}"
    );
}

/// With no compensation the step is `Cascade::update` bit for bit (breakdown and state, signed
/// zeros included), for every benchmark structure and variant in both modes, with and without a
/// limit that cuts, in closed loop with reference steps in both directions, load steps, position
/// noise and an injected signal (the pattern of `bit_identical_to_before`).
fn no_compensation_is_the_cascade<F: Real>() {
    let mut rng = Rng(29);
    for position in [false, true] {
        for limit in [None, Some(0.3)] {
            for (name, cas) in bench_structures::<F>(position, limit) {
                let comp = CompensatedCascade::try_new(CompensatedCascadeParams::new(cas)).unwrap();
                assert_eq!(comp.params(), CompensatedCascadeParams::new(cas));
                let mut s = CompensatedCascadeState::default();
                let mut plain = CascadeState::default();
                let mut plant = RigidPlant::default();
                for k in 0..1500 {
                    let reference = match k {
                        0..10 => 0.0,
                        10..700 => 0.02,
                        _ => -0.01,
                    };
                    let load = if k > 400 { 0.05 } else { 0.0 };
                    let noise = if k > 20 { 1e-6 * rng.next() } else { 0.0 };
                    let inp = CascadeInput {
                        reference: c::<F>(reference),
                        position: c(plant.a + noise),
                        measured_accel_torque: c(0.25 * rng.next()),
                        injected: if k % 3 == 0 {
                            F::ZERO
                        } else {
                            c(1e-3 * rng.next())
                        },
                    };
                    let o = comp.update(&mut s, inp);
                    let p = cas.update(&mut plain, inp);
                    let at = format!("{name} position {position} {limit:?} k {k}");
                    assert_same(&o.cascade, &p, &at);
                    assert_same(&s.cascade, &plain, &at);
                    assert_nothing_added(&o, &at);
                    plant.step(DRIVE, o.cascade.output.to_f64(), load);
                }
            }
        }
    }
    // Scripted signed zeros: the drive exactly on a position reference that moves down
    // (`aR - am = +0` while the reference speed is negative), and references of -0.
    for position in [false, true] {
        let cas = cascade::<F>(DRIVE, position, 0.0, DRIVE.t + DRIVE.tei, None, None, None);
        let comp = CompensatedCascade::try_new(CompensatedCascadeParams::new(cas)).unwrap();
        let mut s = CompensatedCascadeState::default();
        let mut plain = CascadeState::default();
        let script = [
            (0.01, 0.01),
            (0.005, 0.005),
            (0.005, 0.005),
            (-0.0, 0.005),
            (-0.0, 0.0),
            (-0.0, -0.0),
            (-0.005, -0.005),
            (0.0, -0.005),
        ];
        for (k, &(r, a)) in script.iter().enumerate() {
            let inp = CascadeInput {
                reference: c::<F>(r),
                position: c(a),
                ..Default::default()
            };
            let o = comp.update(&mut s, inp);
            let p = cas.update(&mut plain, inp);
            let at = format!("scripted, position {position} k {k}");
            assert_same(&o.cascade, &p, &at);
            assert_same(&s.cascade, &plain, &at);
        }
    }
}

#[test]
fn no_compensation_is_the_cascade_f64() {
    no_compensation_is_the_cascade::<f64>();
}

#[test]
fn no_compensation_is_the_cascade_f32() {
    no_compensation_is_the_cascade::<f32>();
}

/// The combinations `try_new` refuses, and the parts it re-validates.
#[test]
fn refused_combinations() {
    let d = DRIVE;
    let ts = d.t + d.tei;
    let position = cascade::<f64>(d, true, 0.0, ts, None, None, Some(3.0));
    let speed = cascade::<f64>(d, false, 0.0, ts, None, None, Some(3.0));
    let p_form = with_form(position, SpeedControllerForm::P);
    let freeze = HuntingMeasure::Freeze(
        IntegratorFreeze::try_new(IntegratorFreezeParams {
            band: 1e-5,
            dead_band: false,
        })
        .unwrap(),
    );
    let knocks = HuntingMeasure::Knock(knock::<f64>(d, 0.0));
    let make = |cas: Cascade<f64>, f: &dyn Fn(&mut CompensatedCascadeParams<f64>)| {
        let mut p = CompensatedCascadeParams::new(cas);
        f(&mut p);
        CompensatedCascade::try_new(p)
    };
    let hunting = Err(Error::Inconsistent(Param::HuntingMeasure));
    // A hunting measure needs a position target; the freeze needs an integral to hold.
    assert_eq!(make(speed, &|p| p.hunting = Some(freeze)), hunting);
    assert_eq!(make(speed, &|p| p.hunting = Some(knocks)), hunting);
    assert_eq!(make(p_form, &|p| p.hunting = Some(freeze)), hunting);
    assert!(make(p_form, &|p| p.hunting = Some(knocks)).is_ok());
    assert!(make(position, &|p| p.hunting = Some(freeze)).is_ok());
    assert!(
        make(with_form(position, SpeedControllerForm::Pi), &|p| p
            .hunting =
            Some(freeze))
        .is_ok()
    );
    assert_eq!(
        Error::Inconsistent(Param::HuntingMeasure).to_string(),
        "hunting measure needs position mode and a speed controller with an integral"
    );
    // The reference feedforward's kind must be the cascade's mode.
    let rff = |position_reference: bool, speed_gain: f64| {
        ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
            position_reference,
            tb_over_t: 1000.0,
            tm_over_t: 100.0,
            speed_gain,
            acceleration_gain: 1.0,
        })
        .unwrap()
    };
    let kind = Err(Error::Inconsistent(Param::ReferenceKind));
    assert_eq!(
        make(position, &|p| p.reference_feedforward =
            Some(rff(false, 0.0))),
        kind
    );
    assert_eq!(
        make(speed, &|p| p.reference_feedforward = Some(rff(true, 0.0))),
        kind
    );
    assert_eq!(
        make(speed, &|p| p.reference_feedforward = Some(rff(true, 1.0))),
        kind
    );
    assert!(make(speed, &|p| p.reference_feedforward = Some(rff(false, 0.0))).is_ok());
    assert!(
        make(position, &|p| p.reference_feedforward =
            Some(rff(true, 1.0)))
        .is_ok()
    );
    // Parts changed past their constructors are re-validated.
    let cv = default_curve::<f64>(2.0);
    assert_eq!(
        make(position, &|p| p.friction_feedforward =
            Some(FrictionFeedforward {
                curve: cv,
                zero_speed_band: -1.0
            })),
        Err(Error::Negative(Param::ZeroSpeedBand))
    );
    assert_eq!(
        make(position, &|p| p.lugre = Some(LugreObserver {
            sigma0: 0.0,
            ..lugre(d)
        })),
        Err(Error::NotPositive(Param::LugreSigma0))
    );
    assert_eq!(
        make(position, &|p| p.dither = Some(Dither {
            amplitude: 0.1,
            cycles_per_sample: 0.75,
            waveform: DitherWaveform::Sine
        })),
        Err(Error::OutOfRange(Param::DitherFrequency))
    );
    assert_eq!(
        make(position, &|p| p.hunting =
            Some(HuntingMeasure::Knock(Knock {
                zone: 0.0,
                ..knock::<f64>(d, 0.0)
            }))),
        Err(Error::OutOfRange(Param::KnockZone))
    );
    assert_eq!(
        make(position, &|p| p.reference_feedforward =
            Some(ReferenceFeedforward {
                speed_gain: -1.0,
                ..rff(true, 1.0)
            })),
        Err(Error::Negative(Param::SpeedFeedforwardGain))
    );
    // And the cascade itself.
    let mut bad = position;
    bad.speed_controller.kw = f64::NAN;
    assert_eq!(make(bad, &|_| {}), Err(Error::NonFinite(Param::Kw)));
}

/// Every method at once (the freeze as the hunting measure, so the speed controller's output is
/// the torque), output gain `g = 2`, in closed loop with the stick-slip plant and a moving
/// reference: the breakdown adds up exactly. `mcomp = ((m_ff + mf_LuGre) + mff) + md`, the
/// controller's feedforward is `mcomp / g` (exact for a power of 2), `wR = Ka (aR - am) + wff`,
/// `u = I + ((P - Km mae/g + m2e/g) + mcomp/g)`, `m1R = g u`; each part equals the component
/// stepped alone on the speed of its source.
fn breakdown_adds_up<F: Real>(source: SpeedSource) {
    let d = DRIVE;
    let g = 2.0;
    let cas = with_gain(
        cascade::<F>(d, true, 0.0, d.t + d.tei, None, None, Some(3.0)),
        g,
    );
    let all = compensations::<F>(d, Some(3.0), 0.0).pop().unwrap().1;
    let freeze = HuntingMeasure::Freeze(
        IntegratorFreeze::try_new(IntegratorFreezeParams {
            band: c(1e-5),
            dead_band: false,
        })
        .unwrap(),
    );
    let comp = CompensatedCascade::try_new(CompensatedCascadeParams {
        cascade: cas,
        friction_source: source,
        lugre_source: source,
        hunting: Some(freeze),
        ..all.params()
    })
    .unwrap();
    let (ff, lugre, rff, dither) = (
        comp.friction_feedforward.unwrap(),
        comp.lugre.unwrap(),
        comp.reference_feedforward.unwrap(),
        comp.dither.unwrap(),
    );
    let mut s = CompensatedCascadeState::default();
    let (mut ls, mut rs, mut ds) = Default::default();
    let mut plant = StickSlipPlant::default();
    let inv = c::<F>(1.0 / g);
    let mut held = 0;
    for k in 0..3000 {
        let reference = 0.01 * (k as f64 * 2e-3).sin() + if k > 1500 { 2e-3 } else { 0.0 };
        let inp = CascadeInput {
            reference: c::<F>(reference),
            position: c(plant.a),
            ..Default::default()
        };
        let o = comp.update(&mut s, inp);
        let at = format!("{source:?} k {k}");
        let r = rff.update(&mut rs, inp.reference);
        assert_eq!(
            (
                o.reference_speed,
                o.speed_feedforward,
                o.acceleration_feedforward
            ),
            (r.reference_speed, r.speed, r.torque),
            "{at}"
        );
        let w = match source {
            SpeedSource::Reference => r.reference_speed,
            SpeedSource::Measured => o.cascade.speed_meas,
        };
        assert_eq!(o.friction_feedforward, ff.update(w), "{at}");
        let l = lugre.update(&mut ls, w);
        assert_eq!(o.lugre, Some(l), "{at}");
        assert_eq!(o.dither, dither.update(&mut ds), "{at}");
        let sum = ((o.friction_feedforward + l.friction) + o.acceleration_feedforward) + o.dither;
        assert_eq!(o.compensation, sum, "{at}");
        let sc = o.cascade.speed_controller;
        assert_eq!(sc.feedforward, o.compensation * inv, "{at}");
        assert_eq!(sc.feedforward, o.compensation / c(g), "{at}");
        let e = inp.reference - inp.position;
        assert_eq!(
            o.cascade.speed_ref,
            ka(&cas) * e + o.speed_feedforward,
            "{at}"
        );
        let rest = (sc.proportional + sc.acceleration + sc.disturbance) + sc.feedforward;
        assert_eq!(sc.unlimited, sc.integral + rest, "{at}");
        assert_eq!(o.cascade.controller_output, sc.output, "{at}");
        assert_eq!(o.cascade.output, c::<F>(g) * o.cascade.applied, "{at}");
        assert_eq!(o.integral_held, e.abs() <= c(1e-5), "{at}");
        held += o.integral_held as usize;
        plant.step(d, o.cascade.output.to_f64(), 0.0);
    }
    // The run crosses the freeze's band both ways: both branches were checked.
    assert!(
        held > 100 && held < 2900,
        "{source:?}: integral held in {held} samples"
    );
}

#[test]
fn breakdown_adds_up_f64() {
    breakdown_adds_up::<f64>(SpeedSource::Reference);
    breakdown_adds_up::<f64>(SpeedSource::Measured);
}

#[test]
fn breakdown_adds_up_f32() {
    breakdown_adds_up::<f32>(SpeedSource::Reference);
    breakdown_adds_up::<f32>(SpeedSource::Measured);
}

/// While the knock acts, its torque replaces the limited output including every feedforward:
/// `m1R = pulse` (then 0), with `g = 2` (`u = pulse / g`, exact) and also through structure C, whose
/// DOB advances with the applied pulse; an injected signal still adds after it
/// (`m1R = g (pulse/g + injected)`).
#[test]
fn knock_torque_reaches_the_output() {
    let d = DRIVE;
    let ts = d.t + d.tei;
    let g = 2.0;
    let k = Knock::try_new(KnockParams {
        rest_samples: 3,
        ..knock::<f64>(d, 0.0).params()
    })
    .unwrap();
    let e = 5e-5;
    // The error the cascade forms, aR - am (not exactly e).
    let (n, pulse) = k.pulse(0.5 - (0.5 - e)).unwrap();
    let all = compensations::<f64>(d, Some(3.0), 0.0).pop().unwrap().1;
    for dob in [None, Some(dob::<f64>(d, 5e-3))] {
        for injected in [0.0, 0.01] {
            let cas = with_gain(cascade::<f64>(d, true, 0.0, ts, None, dob, Some(3.0)), g);
            let comp = CompensatedCascade::try_new(CompensatedCascadeParams {
                cascade: cas,
                hunting: Some(HuntingMeasure::Knock(k)),
                ..all.params()
            })
            .unwrap();
            let mut s = CompensatedCascadeState::default();
            let mut pulses = 0;
            for step in 0..40 {
                // At rest from the first sample (the reference held): the pulse at sample 2.
                let inp = CascadeInput {
                    reference: 0.5,
                    position: 0.5 - e,
                    injected,
                    ..Default::default()
                };
                let o = comp.update(&mut s, inp);
                let knock = o.knock.unwrap();
                let at = format!("dob {} injected {injected} step {step}", dob.is_some());
                if !knock.active {
                    assert!(step < 2, "{at}");
                    continue;
                }
                // The feedforward terms are computed and reported (at rest with the reference
                // held only the dither is nonzero) but not applied.
                assert_eq!(o.compensation, o.dither, "{at}");
                assert_eq!(o.cascade.controller_output, knock.torque / g, "{at}");
                assert_eq!(o.cascade.applied, knock.torque / g + injected, "{at}");
                assert_eq!(o.cascade.output, g * (knock.torque / g + injected), "{at}");
                assert_eq!(s.cascade.torque_ref_prev, o.cascade.output, "{at}");
                if injected == 0.0 {
                    assert_eq!(o.cascade.output, knock.torque, "{at}");
                }
                if knock.torque != 0.0 {
                    assert_eq!(knock.torque, pulse, "{at}");
                    pulses += 1;
                }
            }
            // The drive does not move in the script: pulse, wait 3 samples at rest, pulse, ...
            assert!(pulses >= 2 * n as usize, "{pulses}");
        }
    }
}
