//! Cost of IDIM-LS on a 25 000-sample record (1 kHz, order-4 Butterworth at 100 Hz, decimation
//! 10, symmetric model), and of its two filter stages alone.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stiction_identify::*;

/// 25 s of trapezoid-speed strokes (0.5 and 1.5 m/s, 20 m/s^2), force from a known law,
/// position quantized to 1 um.
fn record() -> (Vec<f64>, Vec<f64>) {
    let t = 1e-3;
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let mut pos = Vec::with_capacity(25_000);
    let mut force = Vec::with_capacity(25_000);
    for k in 0..25_000 {
        let phase = (k % 5000) as f64 * t;
        let top = if (k / 5000) % 2 == 0 { 0.5 } else { 1.5 };
        let target = if phase < 2.5 { top } else { -top };
        let a = ((target - v) / t).clamp(-20.0, 20.0);
        let s = v.signum() * (v.abs() > 1e-9) as u8 as f64;
        force.push(2.5 * a + 8.0 * v + 3.0 * s + 0.7);
        pos.push((x / 1e-6).round() * 1e-6);
        x += v * t + 0.5 * a * t * t;
        v += a * t;
    }
    (pos, force)
}

fn bench(c: &mut Criterion) {
    let (pos, force) = record();
    let options = IdimOptions {
        lowpass_hz: 100.0,
        lowpass_order: 4,
        decimation: 10,
        model: RigidModel::Symmetric,
        ..IdimOptions::new(1e-3)
    };
    c.bench_function("idim_ls 25000 samples, q = 10", |b| {
        b.iter(|| idim_ls(black_box(&pos), black_box(&force), &options).unwrap())
    });
    c.bench_function("filtered_motion 25000 samples", |b| {
        b.iter(|| filtered_motion(black_box(&pos), 1e-3, 100.0, 4).unwrap())
    });
    c.bench_function("decimation_lowpass 25000 samples, q = 10", |b| {
        b.iter(|| decimation_lowpass(black_box(&force), 10).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
