//! Server time of one slider change: `POST /api/simulate` of a built-in scenario (low-speed.toml:
//! 7 structures, 2 s at 2 ms), through the whole service (body, parse, design, runs, metrics,
//! reduced traces, JSON) with tower's `oneshot`, and the design alone.

use criterion::{Criterion, criterion_group, criterion_main};
use tower::ServiceExt;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use stiction_server::{Limits, router};

fn source(file: &str) -> &'static str {
    stiction_workbench::study::FILES
        .iter()
        .find(|(n, _)| *n == file)
        .map(|(_, s)| *s)
        .expect("a built-in scenario")
}

fn post(path: &str, body: String) -> Request<Body> {
    Request::post(path)
        .header("content-type", "application/toml")
        .body(Body::from(body))
        .expect("a request")
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    let app = router(Limits::default());
    let base = source("low-speed.toml");
    let mut g = c.benchmark_group("slider");
    g.sample_size(50);
    for (name, path) in [
        ("simulate low-speed.toml", "/api/simulate"),
        ("design low-speed.toml", "/api/design"),
    ] {
        let mut i = 0u32;
        g.bench_function(name, |b| {
            b.to_async(&rt).iter(|| {
                // A slider change: a new Tm every time, as the page sends it.
                i += 1;
                let body = base.replace(
                    "tm = 0.1",
                    &format!("tm = {}", 0.1 + 1e-4 * f64::from(i % 50)),
                );
                let app = app.clone();
                async move {
                    let r = app.oneshot(post(path, body)).await.expect("an answer");
                    assert_eq!(r.status(), StatusCode::OK);
                    axum::body::to_bytes(r.into_body(), usize::MAX)
                        .await
                        .expect("a body")
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
