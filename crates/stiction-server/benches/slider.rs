//! Server time of one slider change on low-speed.toml (7 structures, 2 s at 2 ms): `POST
//! /api/simulate` through the whole service (body, parse, design, runs, metrics, reduced traces,
//! JSON) with tower's `oneshot`, for each kind of change the page sends:
//!
//! - a drive key (`drive.tm`): every design and every run redone;
//! - a friction key (`friction.coulomb`): the designs remembered, every run redone;
//! - one structure's key (`te` of B/difference): one design and one run redone;
//! - a value seen before (dragging back): everything remembered;
//!
//! and `POST /api/design` after a drive change. Every changing value is new, so nothing is
//! remembered that a real drag would not have.
//!
//! After criterion's figures, `cargo bench` checks the target: the median server time of each
//! kind of change over 101 new values must be under 10 ms, or the bench fails and names the
//! change. (Run as a test, with `cargo test --all-targets`, it only runs each case once.)

use std::cell::Cell;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::http::{Request, StatusCode};
use criterion::{Criterion, criterion_group, criterion_main};
use stiction_server::{Limits, router};
use tower::ServiceExt;

fn source(file: &str) -> &'static str {
    stiction_workbench::study::FILES
        .iter()
        .find(|(n, _)| *n == file)
        .map(|(_, s)| *s)
        .expect("a built-in scenario")
}

/// low-speed.toml with its seven structures listed, as the page sends it once one is edited.
fn listed(base: &str, te: Option<f64>) -> String {
    let mut s = base.to_string();
    let b = |e: &str| format!("kind = \"acceleration-feedback\"\nestimator = \"{e}\"\n");
    for (name, kind) in [
        ("A", "kind = \"standard\"\n".to_string()),
        ("B/ideal", b("ideal")),
        ("B/difference", b("difference")),
        ("B/filtered-difference", b("filtered")),
        ("B/double-derivative", b("double-derivative")),
        ("B/observer", b("observer")),
        ("C", "kind = \"disturbance-observer\"\n".to_string()),
    ] {
        s.push_str(&format!("\n[[structure]]\nname = \"{name}\"\n{kind}"));
        if let (Some(te), "B/difference") = (te, name) {
            s.push_str(&format!("te = {te}\n"));
        }
    }
    s
}

/// The server's median time per slider change must be under this.
const TARGET: Duration = Duration::from_millis(10);

/// A kind of slider change: its name, the route, and a body with a value not sent before.
type Change<'a> = (&'a str, &'a str, Box<dyn Fn() -> String + 'a>);

fn changes<'a>(base: &'a str, i: &'a Cell<u64>) -> Vec<Change<'a>> {
    let next = move || {
        i.set(i.get() + 1);
        i.get() as f64
    };
    vec![
        (
            "drive key (all redone)",
            "/api/simulate",
            Box::new(move || {
                base.replace("tm = 0.1\n", &format!("tm = {}\n", 0.1 + 1e-7 * next()))
            }),
        ),
        (
            "friction key (runs redone)",
            "/api/simulate",
            Box::new(move || {
                base.replace(
                    "coulomb = 0.07\n",
                    &format!("coulomb = {}\n", 0.07 - 1e-8 * next()),
                )
            }),
        ),
        (
            "one structure's te (one redone)",
            "/api/simulate",
            Box::new(move || listed(base, Some(0.008 + 1e-9 * next()))),
        ),
        (
            "value seen before (all remembered)",
            "/api/simulate",
            Box::new(move || listed(base, Some(0.008))),
        ),
        (
            "design only, drive key",
            "/api/design",
            Box::new(move || {
                base.replace("tm = 0.1\n", &format!("tm = {}\n", 0.2 + 1e-7 * next()))
            }),
        ),
    ]
}

/// One request through the whole service, its body read.
async fn answer(app: axum::Router, path: &str, body: String) {
    let req = Request::post(path)
        .header("content-type", "application/toml")
        .body(Body::from(body))
        .expect("a request");
    let r = app.oneshot(req).await.expect("an answer");
    assert_eq!(r.status(), StatusCode::OK);
    axum::body::to_bytes(r.into_body(), usize::MAX)
        .await
        .expect("a body");
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    let app = router(Limits::default());
    let base = source("low-speed.toml");
    assert!(base.contains("tm = 0.1\n") && base.contains("coulomb = 0.07\n"));
    let i = Cell::new(0u64);
    let cases = changes(base, &i);
    let mut g = c.benchmark_group("slider low-speed.toml");
    g.sample_size(30);
    for (name, path, body) in &cases {
        g.bench_function(*name, |b| {
            b.to_async(&rt).iter(|| answer(app.clone(), path, body()))
        });
    }
    g.finish();

    // The target, on a fresh server (nothing remembered but what each change itself brings):
    // only when benchmarking, not in a test run.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let app = router(Limits::default());
    let mut over = Vec::new();
    println!("target check: median server time of 101 changes of each kind (target {TARGET:?})");
    for (name, path, body) in &cases {
        for _ in 0..5 {
            rt.block_on(answer(app.clone(), path, body()));
        }
        let mut times: Vec<Duration> = (0..101)
            .map(|_| {
                let body = body();
                let t0 = Instant::now();
                rt.block_on(answer(app.clone(), path, body));
                t0.elapsed()
            })
            .collect();
        times.sort();
        let p50 = times[50];
        println!(
            "  {name:<36} p50 {:>7.3} ms, p90 {:>7.3} ms",
            p50.as_secs_f64() * 1e3,
            times[90].as_secs_f64() * 1e3
        );
        if p50 >= TARGET {
            over.push(format!("{name}: {:.3} ms", p50.as_secs_f64() * 1e3));
        }
    }
    assert!(
        over.is_empty(),
        "median server time over the {TARGET:?} target: {}",
        over.join(", ")
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
