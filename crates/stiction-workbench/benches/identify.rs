//! The measured-data path on the example axis (`examples/axis`, 25 s at 1 kHz): a replay of the
//! record with the true drive, and the output-error Stribeck fit (grid and both stages, every
//! simulation included). Targets: replay under 20 ms, the fit under 10 s.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use stiction_workbench::experiment::Experiment;
use stiction_workbench::input::{load_experiment, parse_model};
use stiction_workbench::replay::replay;

const TRUE_DRIVE: &str = r#"
name = "true drive"
[units]
system = "linear"
[drive]
mass = 8.0
rated_force = 200.0
rated_speed = 0.2
tei = 0.0005
sample_time = 0.001
encoder_resolution = 1e-6
[friction]
model = "stribeck"
static = 25.0
coulomb = 18.0
viscous = 60.0
stribeck_speed = 0.002
exponent = 2.0
[load]
shape = "constant"
value = 1.5
"#;

fn experiment() -> Experiment {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/axis/run1.toml");
    load_experiment(&p).unwrap()
}

fn bench(c: &mut Criterion) {
    let exp = experiment();
    let model = parse_model("true drive", TRUE_DRIVE).unwrap();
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
