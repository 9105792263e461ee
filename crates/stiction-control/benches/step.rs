//! Time per control step (`Cascade::update`) for structures A, B with each estimator, and C, in
//! position mode, f32 and f64, with Table I coefficients of the default drive (TM = 0.1 s, TB = 1 s,
//! Tei = 0.5 ms, T = 1 ms) and an output limit with clamping anti-windup; and for the drive's own
//! controller variants: the PI and P speed-controller forms, FIR speed filters (2 and 4 taps), an
//! output gain.
//!
//! The inputs are a recorded closed-loop run (rigid ZOH plant, square-wave position reference,
//! load steps, position noise) replayed through `black_box`, so every iteration sees a new,
//! realistic sample; the state is reset when the 4096-sample recording wraps around, so state and
//! inputs stay consistent.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Instant;
use stiction_control::*;

const LEN: usize = 4096;

fn record<F: Real>(cas: &Cascade<F>) -> Vec<CascadeInput<F>> {
    let d = DRIVE;
    let mut s = CascadeState::default();
    let (mut a, mut w) = (0.0f64, 0.0f64);
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    (0..LEN)
        .map(|k| {
            let reference = if (k / 512) % 2 == 0 { 0.01 } else { -0.005 };
            let load = if (k / 700) % 2 == 0 { 0.1 } else { -0.2 };
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let noise = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-6;
            let accel = 0.0; // mam is only read by the ideal estimator; filled below
            let mut input = CascadeInput {
                reference: c(reference),
                position: c(a + noise),
                measured_accel_torque: c(accel),
                injected: F::ZERO,
            };
            let u = cas.update(&mut s, input).output.to_f64();
            input.measured_accel_torque = c(u - load);
            let acc = (u - load) / d.tm;
            a += d.t / d.tb * w + d.t * d.t / (2.0 * d.tb) * acc;
            w += d.t * acc;
            input
        })
        .collect()
}

/// One control step as a drive's interrupt handler would call it: a real call (not inlined into
/// the benchmark loop, so coefficients are read from memory every time as on the target).
#[inline(never)]
fn control_step<F: Real>(
    cas: &Cascade<F>,
    state: &mut CascadeState<F>,
    input: &CascadeInput<F>,
) -> F {
    cas.update(state, *input).output
}

fn bench_type<F: Real>(c: &mut Criterion, ty: &str) {
    let mut group = c.benchmark_group(format!("step/{ty}"));
    let mut all = structures::<F>(DRIVE, true, Some(3.0));
    all.extend(variants::<F>(DRIVE, true, Some(3.0)));
    for (name, cas) in all {
        let inputs = record(&cas);
        assert!(inputs.iter().all(|i| i.position.is_finite()));
        group.bench_function(name, |b| {
            // iter_custom: state, index and inputs are locals of the timed loop (a plain loop, as
            // in a drive's control task), not captures of criterion's closure.
            b.iter_custom(|iters| {
                let mut s = CascadeState::default();
                let mut k = 0usize;
                let start = Instant::now();
                for _ in 0..iters {
                    if k == LEN {
                        k = 0;
                        s = CascadeState::default();
                    }
                    let input = black_box(&inputs[k]);
                    k += 1;
                    black_box(control_step(&cas, &mut s, input));
                }
                start.elapsed()
            })
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_type::<f32>(c, "f32");
    bench_type::<f64>(c, "f64");
}

criterion_group!(step, benches);
criterion_main!(step);
