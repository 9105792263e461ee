//! A bounded load test on loopback: a server on port 0 in this process, 32 clients sending slider
//! changes (`POST /api/simulate` of low-speed.toml, a new friction value each time, so every run
//! is redone) for 10 s (`STICTION_LOAD_SECONDS` sets another length in (0, 60] s, other values
//! refused). Every answer is 200 or the documented 503 (busy); the latency percentiles, the 503
//! count and the resident memory before and after are printed (`--nocapture`).

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::Client;
use hyper_util::rt::TokioExecutor;
use stiction_server::{Limits, Server};

const CLIENTS: usize = 32;

/// Resident memory of this process (server and clients), MiB.
fn resident_mib() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .unwrap_or(0.0);
    pages * 4096.0 / (1 << 20) as f64
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thirty_two_clients_get_answers_or_documented_503s() {
    let seconds: f64 = match std::env::var("STICTION_LOAD_SECONDS") {
        Err(_) => 10.0,
        Ok(s) => s
            .parse()
            .ok()
            .filter(|s: &f64| *s > 0.0 && *s <= 60.0)
            .unwrap_or_else(|| panic!("STICTION_LOAD_SECONDS must be in (0, 60] s, got {s:?}")),
    };
    let server = Server::bind(IpAddr::V4(Ipv4Addr::LOCALHOST), 0, Limits::default())
        .await
        .expect("a loopback port");
    let addr: SocketAddr = server.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let serving = tokio::spawn(server.run_until(async {
        let _ = stopped.await;
    }));
    let base = stiction_workbench::study::FILES
        .iter()
        .find(|(n, _)| *n == "low-speed.toml")
        .map(|(_, s)| *s)
        .unwrap();
    assert!(base.contains("coulomb = 0.07"));
    let client: Client<_, Full<Bytes>> = Client::builder(TokioExecutor::new()).build_http();
    let url: hyper::Uri = format!("http://{addr}/api/simulate").parse().unwrap();
    let rss_before = resident_mib();
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let counter = Arc::new(AtomicU64::new(0));
    let mut tasks = Vec::new();
    for _ in 0..CLIENTS {
        let (client, url, counter) = (client.clone(), url.clone(), counter.clone());
        tasks.push(tokio::spawn(async move {
            let mut latencies = Vec::new();
            let (mut busy, mut other) = (0u64, Vec::new());
            while Instant::now() < end {
                let i = counter.fetch_add(1, Ordering::Relaxed);
                // A slider drag: a value not sent before, so the runs are redone.
                let body = base.replace(
                    "coulomb = 0.07",
                    &format!("coulomb = {}", 0.05 + 1e-6 * i as f64),
                );
                let req = hyper::Request::post(url.clone())
                    .header("content-type", "application/toml")
                    .body(Full::new(Bytes::from(body)))
                    .unwrap();
                let t0 = Instant::now();
                match client.request(req).await {
                    Ok(r) => {
                        let status = r.status().as_u16();
                        let body = r.into_body().collect().await.map(|b| b.to_bytes());
                        let ms = t0.elapsed().as_secs_f64() * 1e3;
                        match (status, body) {
                            (200, Ok(_)) => latencies.push(ms),
                            (503, Ok(b)) if String::from_utf8_lossy(&b).contains("\"busy\"") => {
                                busy += 1
                            }
                            (s, b) => other.push(format!("{s}: {b:?}")),
                        }
                    }
                    Err(e) => other.push(format!("client error: {e}")),
                }
            }
            (latencies, busy, other)
        }));
    }
    let mut latencies = Vec::new();
    let (mut busy, mut other) = (0u64, Vec::new());
    for t in tasks {
        let (l, b, o) = t.await.unwrap();
        latencies.extend(l);
        busy += b;
        other.extend(o);
    }
    let rss_after = resident_mib();
    let _ = stop.send(());
    serving.await.unwrap().unwrap();
    latencies.sort_by(f64::total_cmp);
    println!(
        "load: {CLIENTS} clients for {seconds} s: {} answers 200 ({:.1}/s), {busy} answers 503 busy, \
         latency p50 {:.1} ms, p90 {:.1} ms, p99 {:.1} ms, max {:.1} ms; resident memory {:.1} MiB \
         before, {:.1} MiB after",
        latencies.len(),
        latencies.len() as f64 / seconds,
        percentile(&latencies, 0.5),
        percentile(&latencies, 0.9),
        percentile(&latencies, 0.99),
        percentile(&latencies, 1.0),
        rss_before,
        rss_after,
    );
    assert!(
        other.is_empty(),
        "answers other than 200 and 503 busy: {other:?}"
    );
    assert!(!latencies.is_empty(), "no request succeeded");
    // The memory is bounded: remembered runs are capped (64 MiB), traces are dropped per run.
    assert!(
        rss_after - rss_before < 400.0,
        "resident memory grew from {rss_before:.0} to {rss_after:.0} MiB"
    );
}
