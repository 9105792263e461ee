//! Cost of a design (Table I + discretization + exact-loop check, with and without the default
//! search), of building the exact loop, and of the full analysis.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stiction_design::*;

fn bench(c: &mut Criterion) {
    let drive = Drive::default();
    let a = DesignRequest::new(drive, LoopMode::Position, Structure::Standard);
    c.bench_function("design A position", |b| {
        b.iter(|| design(black_box(&a)).unwrap())
    });
    let mut fixed = DesignRequest::new(
        drive,
        LoopMode::Position,
        Structure::AccelerationFeedback(EstimatorKind::Observer),
    );
    fixed.km = Some(0.5);
    fixed.teo = Some(1e-3);
    c.bench_function("design B/observer position, km and teo given", |b| {
        b.iter(|| design(black_box(&fixed)).unwrap())
    });
    let search = DesignRequest::new(
        drive,
        LoopMode::Position,
        Structure::AccelerationFeedback(EstimatorKind::Observer),
    );
    c.bench_function("design B/observer position, default search", |b| {
        b.iter(|| design(black_box(&search)).unwrap())
    });
    let d = design(&fixed).unwrap();
    c.bench_function("ClosedLoop::new B/observer position", |b| {
        b.iter(|| ClosedLoop::new(&drive, LoopMode::Position, black_box(&d.cascade)).unwrap())
    });
    c.bench_function("analyze B/observer position", |b| {
        b.iter(|| analyze(black_box(&d)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
