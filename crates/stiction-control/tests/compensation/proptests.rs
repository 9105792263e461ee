//! No step of a `CompensatedCascade` with every method enabled panics or returns a non-finite
//! value, for finite bounded inputs and states and valid coefficients, in f32 and f64 (the style
//! of `components_never_non_finite` and `structures_never_non_finite`).

use crate::common::*;
use crate::{bench_structures, bounded};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use stiction_control::*;

/// The methods' coefficients, drawn in f64 (converted for f32; every range keeps its strict
/// inequalities after rounding to f32).
#[derive(Clone, Debug)]
struct Methods {
    /// `mC`, `mS / mC`, `kv`, `wS`, `d`.
    curve: [f64; 5],
    zero_speed_band: f64,
    measured: (bool, bool),
    /// `sigma0`, `sigma1`, `T`.
    lugre: [f64; 3],
    /// `TM/T`, `kvf`, `kaf`.
    reference: [f64; 3],
    hunting: Hunting,
    /// Amplitude, cycles per sample, square.
    dither: (f64, f64, bool),
}

#[derive(Clone, Debug)]
enum Hunting {
    Freeze {
        band: f64,
        dead_band: bool,
    },
    /// `band`, `zone / band`, `TM TB`, `Tei`, `Pmax / mS`, `rest_speed`; samples.
    Knock([f64; 6], u32, u32),
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi).prop_map(|e| 10f64.powf(e))
}

fn methods() -> impl Strategy<Value = Methods> {
    let curve = (
        log_uniform(-3.0, 0.0),
        1.0..3.0f64,
        prop_oneof![Just(0.0), 0.0..1.0f64],
        log_uniform(-5.0, 0.0),
        prop_oneof![Just(2.0), 0.2..4.0f64],
    )
        .prop_map(|(a, b, c, d, e)| [a, b, c, d, e]);
    let hunting = prop_oneof![
        (log_uniform(-7.0, -1.0), any::<bool>())
            .prop_map(|(band, dead_band)| Hunting::Freeze { band, dead_band }),
        (
            log_uniform(-7.0, -3.0),
            1.5..100.0f64,
            log_uniform(-3.0, 1.0),
            prop_oneof![Just(0.0), 0.0..1e-2f64],
            1.01..10.0f64,
            prop_oneof![Just(0.0), 0.0..1e-2f64],
            1u32..=MAX_KNOCK_SAMPLES,
            1u32..=20,
        )
            .prop_map(|(b, z, i, l, p, r, n, rest)| Hunting::Knock(
                [b, z, i, l, p, r],
                n,
                rest
            )),
    ];
    (
        curve,
        prop_oneof![Just(0.0), 0.0..1e-2f64],
        (any::<bool>(), any::<bool>()),
        (log_uniform(-1.0, 7.0), 0.0..1e3f64, log_uniform(-5.0, -2.0)),
        (log_uniform(-2.0, 4.0), 0.0..2.0f64, 0.0..2.0f64),
        hunting,
        (0.0..1.0f64, 1e-4..=0.5f64, any::<bool>()),
    )
        .prop_map(
            |(curve, zero_speed_band, measured, (s0, s1, t), (tm, kvf, kaf), hunting, dither)| {
                Methods {
                    curve,
                    zero_speed_band,
                    measured,
                    lugre: [s0, s1, t],
                    reference: [tm, kvf, kaf],
                    hunting,
                    dither,
                }
            },
        )
}

/// Every method on `cas` (position mode). A freeze on a speed controller without an integral
/// (refused) becomes a knock with the same band.
fn build<F: Real>(m: &Methods, cas: Cascade<F>) -> CompensatedCascade<F> {
    let [mc, ratio, kv, ws, d] = m.curve;
    let curve = FrictionCurve::try_new(FrictionCurveParams {
        coulomb: c(mc),
        breakaway: c(mc * ratio),
        viscous: c(kv),
        stribeck_speed: c(ws),
        exponent: c(d),
    })
    .unwrap();
    let source = |measured| {
        if measured {
            SpeedSource::Measured
        } else {
            SpeedSource::Reference
        }
    };
    let knock = |k: [f64; 6], n: u32, rest: u32| {
        let [band, zone, tm_tb, lag, pmax, rest_speed] = k;
        HuntingMeasure::Knock(
            Knock::try_new(KnockParams {
                band: c(band),
                zone: c(band * zone),
                coulomb: curve.coulomb,
                breakaway: curve.breakaway,
                tm_tb: c(tm_tb),
                sample_time: c(m.lugre[2]),
                current_lag: c(lag),
                max_amplitude: curve.breakaway * c(pmax),
                max_pulse_samples: n,
                rest_samples: rest,
                rest_speed: c(rest_speed),
            })
            .unwrap(),
        )
    };
    let hunting = match m.hunting {
        Hunting::Freeze { band, .. } if !cas.speed_controller.form.has_integral() => {
            knock([band, 10.0, 0.1, 5e-4, 2.0, 0.0], 10, 3)
        }
        Hunting::Freeze { band, dead_band } => HuntingMeasure::Freeze(
            IntegratorFreeze::try_new(IntegratorFreezeParams {
                band: c(band),
                dead_band,
            })
            .unwrap(),
        ),
        Hunting::Knock(k, n, rest) => knock(k, n, rest),
    };
    let (amplitude, f, square) = m.dither;
    CompensatedCascade::try_new(CompensatedCascadeParams {
        cascade: cas,
        friction_feedforward: Some(
            FrictionFeedforward::try_new(FrictionFeedforwardParams {
                curve,
                zero_speed_band: c(m.zero_speed_band),
            })
            .unwrap(),
        ),
        friction_source: source(m.measured.0),
        lugre: Some(
            LugreObserver::try_new(LugreObserverParams {
                curve,
                sigma0: c(m.lugre[0]),
                sigma1: c(m.lugre[1]),
                sample_time: c(m.lugre[2]),
            })
            .unwrap(),
        ),
        lugre_source: source(m.measured.1),
        reference_feedforward: Some(
            ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
                position_reference: true,
                tb_over_t: cas.differentiator.tb_over_t,
                tm_over_t: c(m.reference[0]),
                speed_gain: c(m.reference[1]),
                acceleration_gain: c(m.reference[2]),
            })
            .unwrap(),
        ),
        hunting: Some(hunting),
        dither: Some(
            Dither::try_new(DitherParams {
                amplitude: c(amplitude),
                cycles_per_sample: c(f),
                waveform: if square {
                    DitherWaveform::Square
                } else {
                    DitherWaveform::Sine
                },
            })
            .unwrap(),
        ),
    })
    .unwrap()
}

/// Every number of the breakdown and of the next state is finite.
fn check<F: Real>(
    comp: &CompensatedCascade<F>,
    o: &CompensatedCascadeOutput<F>,
    s: &CompensatedCascadeState<F>,
) -> Result<(), TestCaseError> {
    let cs = &o.cascade;
    let sc = &cs.speed_controller;
    let l = o.lugre.unwrap();
    let k = o.knock.unwrap_or_default();
    let values = [
        cs.output,
        cs.applied,
        cs.controller_output,
        cs.speed_ref,
        cs.speed_meas,
        sc.integral,
        sc.proportional,
        sc.feedforward,
        sc.unlimited,
        o.reference_speed,
        o.speed_feedforward,
        o.friction_feedforward,
        o.acceleration_feedforward,
        o.dither,
        o.compensation,
        l.z,
        l.z_rate,
        l.friction,
        k.torque,
        s.lugre.z,
        s.dither.phase,
        s.reference.reference_prev,
        s.reference.speed_prev,
        s.knock.amplitude,
    ];
    prop_assert!(values.iter().all(|v| v.is_finite()), "{:?}", o);
    let mut next = [F::ZERO; CascadeState::<f64>::MAX_STATES];
    s.cascade.export(&comp.cascade, &mut next);
    prop_assert!(next.iter().all(|v| v.is_finite()), "{:?}", s);
    Ok(())
}

/// One input sample: `[reference, position, mam, injected]` and how the position moves:
/// 0 a new position, 1 held (the drive at rest), 2 held with the reference near it (within
/// +-1e-3: the hunting measures' zone and band).
type Sample = ([f64; 4], u8);

fn run<F: Real>(comp: &CompensatedCascade<F>, seq: &[Sample]) -> Result<(), TestCaseError> {
    // From rest over the sequence (the knock's phases follow the inputs).
    let mut s = CompensatedCascadeState::default();
    let mut position = 0.0;
    for &(x, how) in seq {
        if how == 0 {
            position = x[1];
        }
        let reference = if how == 2 {
            position + 1e-6 * x[0]
        } else {
            x[0]
        };
        let o = comp.update(
            &mut s,
            CascadeInput {
                reference: c(reference),
                position: c(position),
                measured_accel_torque: c(x[2]),
                injected: c(x[3]),
            },
        );
        check(comp, &o, &s)?;
    }
    // One step from bounded states of every part (the knock in each phase).
    let n = comp.cascade.state_len();
    for (i, &(x, how)) in seq.iter().enumerate() {
        let v = |j: usize| seq[(i + j) % seq.len()].0[j % 4];
        let state: Vec<F> = (0..n).map(|j| c(v(j))).collect();
        let mut s = CompensatedCascadeState::default();
        s.cascade.import(&comp.cascade, &state);
        s.lugre.z = c(1e-3 * v(1));
        s.dither.phase = c((v(2).abs() / 1e3).min(0.999));
        s.reference = ReferenceFeedforwardState {
            reference_prev: c(v(3)),
            speed_prev: c(v(4)),
            primed: true,
        };
        s.knock = KnockState {
            phase: [KnockPhase::Track, KnockPhase::Pulse, KnockPhase::Wait][how as usize],
            remaining: (v(5).abs() as u32) % (MAX_KNOCK_SAMPLES + 1),
            amplitude: c(1e-3 * v(6)),
            rest_count: (v(7).abs() as u32) % 21,
            decided_error: c(1e-6 * v(8)),
            decided: v(9) > 0.0,
        };
        let o = comp.update(
            &mut s,
            CascadeInput {
                reference: c(v(10) + if how == 2 { 0.0 } else { x[0] }),
                position: c(v(10) + 1e-6 * x[1]),
                measured_accel_torque: c(x[2]),
                injected: c(x[3]),
            },
        );
        check(comp, &o, &s)?;
    }
    Ok(())
}

/// Failures are kept next to this file (`proptests.proptest-regressions`): the default looks for
/// a `lib.rs` or `main.rs` above it, which a module of an integration test does not have.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

fn sample() -> impl Strategy<Value = Sample> {
    (prop::array::uniform4(bounded()), 0u8..3)
}

proptest! {
    #![proptest_config(config(256))]

    /// Random coefficients of every method on each benchmark structure in position mode (with and
    /// without a limit), bounded inputs and states.
    #[test]
    fn compensated_step_never_non_finite(
        m in methods(),
        which in 0usize..14,
        limited in any::<bool>(),
        seq in prop::collection::vec(sample(), 1..64),
    ) {
        let limit = limited.then_some(2.0);
        let cas = bench_structures::<f64>(true, limit)[which].1;
        run(&build(&m, cas), &seq)?;
        let cas = bench_structures::<f32>(true, limit)[which].1;
        run(&build(&m, cas), &seq)?;
    }
}

proptest! {
    #![proptest_config(config(64))]

    /// The fixture with every method (default friction, LuGre, reference feedforward, knock,
    /// dither) and the same with the freeze, on every benchmark structure in closed loop with the
    /// stick-slip plant, random held references within +-1e-3 (steps of the size the hunting
    /// measures act on) and loads below the breakaway torque, for 400 samples.
    #[test]
    fn compensated_structures_never_non_finite(
        seq in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 1..400),
        limited in any::<bool>(),
    ) {
        let limit = limited.then_some(2.0);
        fn closed<F: Real>(comp: &CompensatedCascade<F>, seq: &[[f64; 3]]) -> Result<(), TestCaseError> {
            let mut s = CompensatedCascadeState::default();
            let mut plant = StickSlipPlant::default();
            let mut reference = 0.0;
            for x in seq {
                if x[1] > 0.6 {
                    reference = 1e-3 * x[0];
                }
                let o = comp.update(&mut s, CascadeInput {
                    reference: c(reference),
                    position: c(plant.a),
                    measured_accel_torque: c(x[1]),
                    injected: c(0.01 * x[1]),
                });
                check(comp, &o, &s)?;
                plant.step(DRIVE, o.cascade.output.to_f64(), 0.05 * x[2]);
            }
            Ok(())
        }
        fn all<F: Real>(limit: Option<f64>, seq: &[[f64; 3]]) -> Result<(), TestCaseError> {
            let fixture = compensations::<F>(DRIVE, limit, 0.0).pop().unwrap().1;
            let freeze = HuntingMeasure::Freeze(IntegratorFreeze::try_new(IntegratorFreezeParams {
                band: c(1e-5), dead_band: true,
            }).unwrap());
            for (_, cas) in bench_structures::<F>(true, limit) {
                let p = CompensatedCascadeParams { cascade: cas, ..fixture.params() };
                closed(&CompensatedCascade::try_new(p).unwrap(), seq)?;
                if cas.speed_controller.form.has_integral() {
                    let p = CompensatedCascadeParams { hunting: Some(freeze), ..p };
                    closed(&CompensatedCascade::try_new(p).unwrap(), seq)?;
                }
            }
            Ok(())
        }
        all::<f64>(limit, &seq)?;
        all::<f32>(limit, &seq)?;
    }
}
