//! Time per control step (`Cascade::update`) for structures A, B with each estimator, and C, in
//! position mode, f32 and f64, with Table I coefficients of the default drive (TM = 0.1 s, TB = 1 s,
//! Tei = 0.5 ms, T = 1 ms) and an output limit with clamping anti-windup; for the drive's own
//! controller variants: the PI and P speed-controller forms, FIR speed filters (2 and 4 taps), an
//! output gain; and (`CompensatedCascade::update`) for structure A with each friction compensation
//! method and with all of them, plus the knock's pulse decision alone.
//!
//! The inputs are a recorded closed-loop run (square-wave position reference, load steps) replayed
//! through `black_box`, so every iteration sees a new, realistic sample; the state is reset when
//! the 4096-sample recording wraps around, so state and inputs stay consistent. The paper's
//! structures run on the rigid ZOH plant with position noise; the compensated ones on a
//! stick-slip plant with the default friction and an encoder of 2^-20, so that the drive sticks
//! and rests where the hunting measures act.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Instant;
use stiction_control::*;

const LEN: usize = 4096;

/// What a benchmark case steps: the cascade alone or with compensation.
trait Controller<F: Real> {
    type State: Default;
    fn step(&self, state: &mut Self::State, input: CascadeInput<F>) -> F;
}

impl<F: Real> Controller<F> for Cascade<F> {
    type State = CascadeState<F>;
    #[inline(always)]
    fn step(&self, state: &mut Self::State, input: CascadeInput<F>) -> F {
        self.update(state, input).output
    }
}

impl<F: Real> Controller<F> for CompensatedCascade<F> {
    type State = CompensatedCascadeState<F>;
    #[inline(always)]
    fn step(&self, state: &mut Self::State, input: CascadeInput<F>) -> F {
        self.update(state, input).cascade.output
    }
}

/// The plant of a recording.
#[derive(Clone, Copy)]
enum Plant {
    /// Rigid, loads 0.1 / -0.2, position noise of 1e-6.
    Rigid,
    /// Stick-slip with the default friction, loads 0.03 / -0.03 (below the breakaway torque, as
    /// the knock assumes), positions quantized to 2^-20.
    StickSlip,
}

fn record<F: Real, C: Controller<F>>(cas: &C, plant: Plant) -> Vec<CascadeInput<F>> {
    let d = DRIVE;
    let mut s = C::State::default();
    let (mut a, mut w) = (0.0f64, 0.0f64);
    let mut stick = StickSlipPlant::default();
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let q = 2.0f64.powi(-20);
    (0..LEN)
        .map(|k| {
            let reference = if (k / 512) % 2 == 0 { 0.01 } else { -0.005 };
            let load = match plant {
                Plant::Rigid if (k / 700) % 2 == 0 => 0.1,
                Plant::Rigid => -0.2,
                Plant::StickSlip if (k / 700) % 2 == 0 => 0.03,
                Plant::StickSlip => -0.03,
            };
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let noise = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-6;
            let position = match plant {
                Plant::Rigid => a + noise,
                Plant::StickSlip => (stick.a / q).round() * q,
            };
            let accel = 0.0; // mam is only read by the ideal estimator; filled below
            let mut input = CascadeInput {
                reference: c(reference),
                position: c(position),
                measured_accel_torque: c(accel),
                injected: F::ZERO,
            };
            let u = cas.step(&mut s, input).to_f64();
            input.measured_accel_torque = c(u - load);
            match plant {
                Plant::Rigid => {
                    let acc = (u - load) / d.tm;
                    a += d.t / d.tb * w + d.t * d.t / (2.0 * d.tb) * acc;
                    w += d.t * acc;
                }
                Plant::StickSlip => stick.step(d, u, load),
            }
            input
        })
        .collect()
}

/// One control step as a drive's interrupt handler would call it: a real call (not inlined into
/// the benchmark loop, so coefficients are read from memory every time as on the target).
#[inline(never)]
fn control_step<F: Real, C: Controller<F>>(
    cas: &C,
    state: &mut C::State,
    input: &CascadeInput<F>,
) -> F {
    cas.step(state, *input)
}

fn bench_case<F: Real, C: Controller<F>>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    cas: &C,
    plant: Plant,
) {
    let inputs = record(cas, plant);
    assert!(inputs.iter().all(|i| i.position.is_finite()));
    group.bench_function(name, |b| {
        // iter_custom: state, index and inputs are locals of the timed loop (a plain loop, as
        // in a drive's control task), not captures of criterion's closure.
        b.iter_custom(|iters| {
            let mut s = C::State::default();
            let mut k = 0usize;
            let start = Instant::now();
            for _ in 0..iters {
                if k == LEN {
                    k = 0;
                    s = C::State::default();
                }
                let input = black_box(&inputs[k]);
                k += 1;
                black_box(control_step(cas, &mut s, input));
            }
            start.elapsed()
        })
    });
}

fn bench_type<F: Real>(c: &mut Criterion, ty: &str) {
    let mut group = c.benchmark_group(format!("step/{ty}"));
    let mut all = structures::<F>(DRIVE, true, Some(3.0));
    all.extend(variants::<F>(DRIVE, true, Some(3.0)));
    for (name, cas) in all {
        bench_case(&mut group, name, &cas, Plant::Rigid);
    }
    group.finish();
}

fn bench_compensated<F: Real>(c: &mut Criterion, ty: &str) {
    let mut group = c.benchmark_group(format!("compensated/{ty}"));
    // The encoder resolves rest exactly: the knock's rest speed 0.
    let all = compensations::<F>(DRIVE, Some(3.0), 0.0);
    for (name, comp) in &all {
        // What the recording exercises: samples with the integral held, with the knock acting,
        // and pulse decisions.
        let mut s = CompensatedCascadeState::<F>::default();
        let (mut held, mut active, mut pulses) = (0, 0, 0);
        for input in record(comp, Plant::StickSlip) {
            let before = s.knock.phase;
            let o = comp.update(&mut s, input);
            let knock = o.knock.unwrap_or_default();
            held += o.integral_held as usize;
            active += knock.active as usize;
            pulses += (before != KnockPhase::Pulse && knock.torque != F::ZERO) as usize;
        }
        eprintln!("{ty} {name}: integral held {held}, knock active {active}, pulses {pulses}");
        bench_case(&mut group, name, comp, Plant::StickSlip);
    }
    // The knock's decision (the step that computes a pulse) alone: distances across its range,
    // from the band to the zone.
    let knock = knock::<F>(DRIVE, 0.0);
    let distances: Vec<F> = (0..64)
        .map(|i| F::from_f64(1e-5 * 15f64.powf(i as f64 / 63.0)))
        .collect();
    group.bench_function("knock-pulse", |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for i in 0..iters {
                let d = black_box(distances[i as usize % distances.len()]);
                black_box(knock.pulse(d));
            }
            start.elapsed()
        })
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_type::<f32>(c, "f32");
    bench_type::<f64>(c, "f64");
    bench_compensated::<f32>(c, "f32");
    bench_compensated::<f64>(c, "f64");
}

criterion_group!(step, benches);
criterion_main!(step);
