//! A sweep of 1000 points of a 1-s scenario (structure A at T = 1 ms, a small step with
//! Karnopp friction: hunting), every point parsed, designed, simulated and measured, on one
//! thread and on two: the parallel speed-up of `Sweep::run` (target: at least 1.8 on 2 cores).

use criterion::{Criterion, criterion_group, criterion_main};
use stiction_workbench::input::Format;
use stiction_workbench::sweep::{Param, Shard, Spec, Sweep};

const SCENARIO: &str = "name = \"one structure, 1 s\"\nduration = 1.0\n\
    [friction]\nmodel = \"karnopp\"\nstatic = 0.15\ncoulomb = 0.05\n\
    [reference]\nshape = \"step\"\namplitude = 2e-5\n\
    [[structure]]\nname = \"A\"\nkind = \"standard\"\n";

fn sweep() -> Sweep {
    let params = vec![
        Param::parse("drive.tm_error=-0.5:0.5:40").unwrap(),
        Param::parse("friction.static=0.06:0.3:25").unwrap(),
    ];
    let spec = Spec::new(params, None, None).unwrap();
    Sweep::parse(Format::Toml, "bench", SCENARIO, None, spec).unwrap()
}

fn bench(c: &mut Criterion) {
    let sw = sweep();
    let mut g = c.benchmark_group("sweep 1000 points of 1 s");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("{threads} thread(s)"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let mut rows = 0usize;
                    sw.run::<()>(Shard::ALL, &|_| {}, &mut |r| {
                        rows += r.len();
                        Ok(())
                    })
                    .unwrap();
                    rows
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
