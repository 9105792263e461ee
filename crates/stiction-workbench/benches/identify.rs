//! The measured-data path on the example axis (`examples/axis`, 25 s at 1 kHz): a replay of the
//! record with the true drive, and the output-error Stribeck fit (grid and both stages, every
//! simulation included). Targets: replay under 20 ms, the fit under 10 s. The true drive is
//! `examples/axis/true-model.toml`.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use stiction_workbench::experiment::Experiment;
use stiction_workbench::input::{load_experiment, load_model};
use stiction_workbench::replay::replay;

fn examples() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/axis")
}

fn experiment() -> Experiment {
    load_experiment(&examples().join("run1.toml")).unwrap()
}

fn bench(c: &mut Criterion) {
    let exp = experiment();
    let model = load_model(&examples().join("true-model.toml")).unwrap();
    c.bench_function("replay 25 s at 1 kHz (Stribeck)", |b| {
        b.iter(|| replay(&exp, &model).unwrap())
    });
    let mut g = c.benchmark_group("output-error");
    g.sample_size(10);
    g.bench_function(
        "identify: IDIM-LS, static map, Stribeck fit, 25 s at 1 kHz",
        |b| b.iter(|| stiction_workbench::identify::identify(&exp, None).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
