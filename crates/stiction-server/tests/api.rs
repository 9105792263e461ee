//! The API through the whole service (tower's `oneshot`): answers, the command line's messages,
//! determinism, and every limit.

use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::Value;
use stiction_server::{Limits, OPENAPI, ROUTES, router};
use stiction_workbench::{Format, input, study};
use tower::ServiceExt;

fn builtin(file: &str) -> &'static str {
    study::FILES
        .iter()
        .find(|(n, _)| *n == file)
        .map(|(_, s)| *s)
        .expect("a built-in scenario")
}

struct Answer {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    body: Vec<u8>,
}

impl Answer {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&self.body)))
    }
    fn error(&self) -> (String, String, Value) {
        let v = self.json();
        let e = &v["error"];
        (
            e["kind"].as_str().unwrap().to_string(),
            e["message"].as_str().unwrap().to_string(),
            e["key"].clone(),
        )
    }
}

async fn call(app: &Router, method: &str, path: &str, ct: Option<&str>, body: Body) -> Answer {
    let mut req = Request::builder().method(method).uri(path);
    if let Some(ct) = ct {
        req = req.header("content-type", ct);
    }
    let r = app
        .clone()
        .oneshot(req.body(body).unwrap())
        .await
        .expect("an answer");
    let status = r.status();
    let headers = r.headers().clone();
    let body = axum::body::to_bytes(r.into_body(), usize::MAX)
        .await
        .unwrap()
        .to_vec();
    Answer {
        status,
        headers,
        body,
    }
}

async fn post(app: &Router, path: &str, ct: &str, body: impl Into<String>) -> Answer {
    call(app, "POST", path, Some(ct), Body::from(body.into())).await
}

async fn toml(app: &Router, path: &str, body: impl Into<String>) -> Answer {
    post(app, path, "application/toml", body).await
}

const SMALL: &str = "name = \"small\"\nduration = 0.2\n[reference]\namplitude = 0.001\n";

#[tokio::test(flavor = "multi_thread")]
async fn routes_answer_and_match_the_openapi_document() {
    let app = router(Limits::default());
    let doc: Value = serde_json::from_str(OPENAPI).expect("the OpenAPI document is JSON");
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let mut documented: Vec<(String, String)> = Vec::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for method in item.as_object().unwrap().keys() {
            documented.push((method.to_uppercase(), path.clone()));
        }
    }
    let mut routes: Vec<(String, String)> = ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    documented.sort();
    routes.sort();
    assert_eq!(documented, routes, "the OpenAPI paths are the routes");
    for (m, p) in ROUTES {
        let a = call(&app, m, p, Some("application/json"), Body::empty()).await;
        assert!(
            a.status != StatusCode::NOT_FOUND && a.status != StatusCode::METHOD_NOT_ALLOWED,
            "{m} {p}: {}",
            a.status
        );
        // Every documented answer of a route is JSON with the error shape when it is not 200.
        if !a.status.is_success() {
            let (kind, _, _) = a.error();
            assert_eq!(kind, "bad_input", "{m} {p}");
        }
    }
    let a = call(&app, "GET", "/api/nothing", None, Body::empty()).await;
    assert_eq!(a.status, StatusCode::NOT_FOUND);
    assert_eq!(a.error().0, "not_found");
    let a = call(&app, "GET", "/api/simulate", None, Body::empty()).await;
    assert_eq!(a.status, StatusCode::METHOD_NOT_ALLOWED);
    assert_eq!(a.error().0, "method_not_allowed");
    let a = call(&app, "GET", "/", None, Body::empty()).await;
    assert!(String::from_utf8_lossy(&a.body).contains("app.js"));
    assert!(
        a.headers["content-security-policy"]
            .to_str()
            .unwrap()
            .contains("default-src 'self'")
    );
}

/// Every built-in scenario simulates; the body is the same whether the work was done or
/// remembered, and the same on a fresh server.
#[tokio::test(flavor = "multi_thread")]
async fn builtin_scenarios_simulate_deterministically() {
    let app = router(Limits::default());
    let scenarios = call(&app, "GET", "/api/scenarios", None, Body::empty()).await;
    let list = scenarios.json()["scenarios"].as_array().unwrap().clone();
    assert_eq!(list.len(), study::FILES.len());
    for (file, src) in study::FILES {
        let a = toml(&app, "/api/simulate", src).await;
        assert_eq!(
            a.status,
            StatusCode::OK,
            "{file}: {}",
            String::from_utf8_lossy(&a.body)
        );
        assert!(
            a.headers["server-timing"]
                .to_str()
                .unwrap()
                .starts_with("work;dur=")
        );
        let v = a.json();
        let n = v["design"].as_array().unwrap().len();
        assert!(n >= 2, "{file}");
        assert_eq!(v["traces"].as_array().unwrap().len(), n);
        assert_eq!(v["metrics"].as_array().unwrap().len(), n);
        let sc = input::parse(file, src, None).unwrap();
        assert_eq!(
            v["samples"],
            (sc.duration / sc.engine.sample_time).ceil() as u64 + 1
        );
        for t in v["traces"].as_array().unwrap() {
            let k = t["k"].as_array().unwrap();
            assert!(k.len() <= Limits::default().default_points);
            assert_eq!(t["output"].as_array().unwrap().len(), k.len());
        }
        // Remembered: the same bytes.
        let again = toml(&app, "/api/simulate", src).await;
        assert_eq!(again.body, a.body, "{file}");
        // The JSON form of /api/scenarios gives the same simulation as the TOML.
        let form = list.iter().find(|b| b["file"] == *file).unwrap()["scenario"].clone();
        let j = post(&app, "/api/simulate", "application/json", form.to_string()).await;
        assert_eq!(j.body, a.body, "{file}: JSON form");
    }
    let fresh = router(Limits::default());
    let src = builtin("low-speed.toml");
    let a = toml(&fresh, "/api/simulate?points=300", src).await;
    let b = toml(&router(Limits::default()), "/api/simulate?points=300", src).await;
    assert_eq!(a.body, b.body);
    for t in a.json()["traces"].as_array().unwrap() {
        assert!(t["k"].as_array().unwrap().len() <= 300);
    }
}

/// The design table is `stiction design --json`'s.
#[tokio::test(flavor = "multi_thread")]
async fn design_rows_are_the_command_lines() {
    let app = router(Limits::default());
    let src = builtin("position-step.toml");
    let a = toml(&app, "/api/design", src).await;
    assert_eq!(a.status, StatusCode::OK);
    let v = a.json();
    let sc = input::parse("x", src, None).unwrap();
    for (i, row) in v["structures"].as_array().unwrap().iter().enumerate() {
        let d = sc.design(i).unwrap();
        let want = stiction_workbench::export::design_json(&sc.structures[i].name, &d, &sc.units);
        assert_eq!(row, &want);
    }
}

/// Errors: 400 for text that is not a scenario, 422 for an invalid value, with the command
/// line's message and the key.
#[tokio::test(flavor = "multi_thread")]
async fn bad_input_has_the_command_lines_message_and_key() {
    let app = router(Limits::default());
    let cli = |src: &str, f: Format| input::parse_as(f, "scenario", src, None).unwrap_err().0;
    let cases: [(&str, StatusCode, Option<&str>); 6] = [
        (
            "name = \"x\"\nduration = 1\n[drive]\ntm = -1\n[reference]\namplitude = 1\n",
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("drive.tm"),
        ),
        (
            "name = \"x\"\nduration = 1\n[drve]\ntm = 1\n",
            StatusCode::BAD_REQUEST,
            Some("drve"),
        ),
        (
            "name = \"x\"\nduration = [1\n",
            StatusCode::BAD_REQUEST,
            None,
        ),
        (
            "name = \"x\"\nduration = \"long\"\n[reference]\namplitude = 1\n",
            StatusCode::BAD_REQUEST,
            None,
        ),
        (
            "name = \"x\"\nduration = 1e308\n[reference]\namplitude = 1\n",
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("duration"),
        ),
        (
            "name = \"x\"\nduration = 1\n[friction]\nmodel = \"stribek\"\n[reference]\namplitude = 1\n",
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("friction.model"),
        ),
    ];
    for (src, status, key) in cases {
        let a = toml(&app, "/api/simulate", src).await;
        assert_eq!(a.status, status, "{src}");
        let (kind, message, k) = a.error();
        assert_eq!(kind, "bad_input");
        assert_eq!(message, cli(src, Format::Toml), "{src}");
        assert_eq!(k.as_str(), key, "{src}");
    }
    // JSON the same way.
    let src = r#"{"name": "x", "duration": 1, "drive": {"tm": -1}, "reference": {"amplitude": 1}}"#;
    let a = post(&app, "/api/design", "application/json", src).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(a.error().1, cli(src, Format::Json));
    // An impossible design names the structure and its key.
    let src = format!(
        "{SMALL}[[structure]]\nname = \"A\"\nkind = \"standard\"\n[[structure]]\nname = \"B\"\n\
         kind = \"acceleration-feedback\"\nestimator = \"ideal\"\nte = 10\n"
    );
    let a = toml(&app, "/api/simulate", &src).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    let (kind, message, key) = a.error();
    assert_eq!(kind, "bad_input");
    assert!(
        message.contains("design impossible") && message.contains("`te` = 10"),
        "{message}"
    );
    assert_eq!(key, "structure[2].te");
    // The query: only `points`, in its range.
    let a = toml(&app, "/api/simulate?points=3", SMALL).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        a.error()
            .1
            .contains("points must be an integer in [12, 20000]")
    );
    let a = toml(&app, "/api/simulate?pionts=300", SMALL).await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    // Neither TOML nor JSON.
    let a = post(&app, "/api/simulate", "image/png", SMALL).await;
    assert_eq!(a.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_eq!(a.error().0, "unsupported_media_type");
}

/// Nothing from the file system: a drive model file and table signals are refused before the
/// parser could open them, wherever they stand.
#[tokio::test(flavor = "multi_thread")]
async fn file_references_are_refused() {
    let app = router(Limits::default());
    let structure = "[[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let cases = [
        (format!("model = \"/etc/passwd\"\n{SMALL}"), "model"),
        (
            "name = \"x\"\nduration = 1\n[reference]\nshape = \"table\"\nfile = \"/dev/zero\"\n"
                .to_string(),
            "reference.shape",
        ),
        (
            "name = \"x\"\nduration = 1\n[reference]\nfile = \"/etc/passwd\"\n".to_string(),
            "reference.file",
        ),
        (
            format!("{SMALL}[load]\nshape = \"table\"\nfile = \"../../secret.csv\"\n"),
            "load.shape",
        ),
        (
            format!(
                "{SMALL}{structure}[[structure]]\nname = \"B\"\nkind = \"standard\"\n\
                 [structure.injected]\nshape = \"table\"\nfile = \"x.csv\"\n"
            ),
            "structure[2].injected.shape",
        ),
    ];
    for (src, key) in &cases {
        for path in [
            "/api/simulate",
            "/api/design",
            "/api/scenario",
            "/api/simulate/csv",
        ] {
            let a = toml(&app, path, src.clone()).await;
            assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY, "{path}: {src}");
            let (kind, message, k) = a.error();
            assert_eq!(kind, "bad_input");
            assert_eq!(k, *key);
            assert!(message.contains("reads no files"), "{message}");
        }
    }
    let json = r#"{"scenarios": [{"json": {"name": "x", "duration": 1, "model": "m.toml", "reference": {"amplitude": 1}}}]}"#;
    let a = post(&app, "/api/compare", "application/json", json).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(a.error().2, "scenarios[1].model");
}

/// The scenario format's JSON Schema names files in exactly the places the server checks: the
/// top-level `model` and the `file` of a signal, and a signal stands only at `reference`,
/// `load` and `structure[].injected`. A new file key in the format fails here first.
#[test]
fn the_file_guard_covers_every_file_key_of_the_format() {
    let schema = stiction_workbench::schema();
    let defs = schema["$defs"].as_object().unwrap();
    let refers = |v: &Value, target: &str| v.to_string().contains(&format!("#/$defs/{target}\""));
    let mut with_file: Vec<&str> = defs
        .iter()
        .filter(|(_, d)| d["properties"].get("file").is_some())
        .map(|(n, _)| n.as_str())
        .collect();
    with_file.sort();
    assert_eq!(
        with_file,
        ["RawSignal"],
        "the definitions with a `file` key"
    );
    let mut signal_at: Vec<String> = Vec::new();
    for (k, p) in schema["properties"].as_object().unwrap() {
        if refers(p, "RawSignal") {
            signal_at.push(k.clone());
        }
    }
    for (name, d) in defs {
        for (k, p) in d["properties"].as_object().into_iter().flatten() {
            if refers(p, "RawSignal") {
                signal_at.push(format!("{name}.{k}"));
            }
        }
    }
    signal_at.sort();
    assert_eq!(
        signal_at,
        ["RawStructure.injected", "load", "reference"],
        "where a signal (and so a table file) may stand; the server checks {:?}",
        stiction_server::intake::SIGNALS
    );
    let top: Vec<&String> = schema["properties"].as_object().unwrap().keys().collect();
    assert!(top.iter().any(|k| *k == "model"));
    // `model` elsewhere is a friction or compensation model's name, not a file.
    for (name, d) in defs {
        if let Some(m) = d["properties"].get("model") {
            assert!(
                name.contains("Friction") || name.contains("Feedforward") || name.contains("Lugre"),
                "{name}.model: {m}"
            );
        }
    }
}

/// Limits: the body (413), the samples (422 with the numbers), deep nesting, huge numbers and
/// malformed bodies (400, never a panic).
#[tokio::test(flavor = "multi_thread")]
async fn request_limits_answer_with_their_numbers() {
    let app = router(Limits::default());
    let big = format!("{SMALL}# {}\n", "x".repeat(1 << 20));
    let a = toml(&app, "/api/simulate", big.clone()).await;
    assert_eq!(a.status, StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(a.error().0, "too_large");
    assert!(a.error().1.contains("1048576 bytes"));
    // A body of unknown length is cut while reading.
    let chunks = futures_stream(big.into_bytes());
    let a = call(
        &app,
        "POST",
        "/api/simulate",
        Some("application/toml"),
        Body::from_stream(chunks),
    )
    .await;
    assert_eq!(a.status, StatusCode::PAYLOAD_TOO_LARGE);
    // Samples: 7 structures x 1e6 + 1.
    let src = "name = \"long\"\nduration = 1000\n[drive]\nsample_time = 0.001\n[reference]\namplitude = 0.001\n";
    let a = toml(&app, "/api/simulate", src).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    let (_, m, key) = a.error();
    assert_eq!(key, "duration");
    assert!(
        m.contains("7 structures x 1000001 samples = 7000007 samples"),
        "{m}"
    );
    assert!(m.contains("limit of 2000000"), "{m}");
    // Nesting, in both forms.
    let deep_json = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let a = post(&app, "/api/simulate", "application/json", deep_json).await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    assert!(a.error().1.contains("nested deeper than 32"));
    let deep_toml = format!("name = \"x\"\na = {}", "[".repeat(200_000));
    let a = toml(&app, "/api/simulate", deep_toml).await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    let deep_compare = format!(
        "{{\"scenarios\": {}{}}}",
        "[".repeat(50_000),
        "]".repeat(50_000)
    );
    let a = post(&app, "/api/compare", "application/json", deep_compare).await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    // Huge and odd numbers.
    for src in [
        "name = \"x\"\nduration = 1e400\n[reference]\namplitude = 1\n",
        "name = \"x\"\nduration = inf\n[reference]\namplitude = 1\n",
        "name = \"x\"\nduration = nan\n[reference]\namplitude = 1\n",
        "name = \"x\"\nduration = 1\n[drive]\nseed = 99999999999999999999999\n[reference]\namplitude = 1\n",
    ] {
        let a = toml(&app, "/api/simulate", src).await;
        assert!(
            a.status == StatusCode::BAD_REQUEST || a.status == StatusCode::UNPROCESSABLE_ENTITY,
            "{src}: {}",
            a.status
        );
        assert_eq!(a.error().0, "bad_input");
    }
    let a = post(
        &app,
        "/api/simulate",
        "application/json",
        r#"{"name": "x", "duration": 1e999}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    // Not UTF-8, empty, not a table.
    let a = call(
        &app,
        "POST",
        "/api/design",
        Some("application/toml"),
        Body::from(vec![0xff, 0xfe, 0x00]),
    )
    .await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
    for body in ["", "[1, 2]", "\"text\"", "null"] {
        let a = post(&app, "/api/simulate", "application/json", body).await;
        assert_eq!(a.status, StatusCode::BAD_REQUEST, "{body:?}");
    }
    let a = post(
        &app,
        "/api/compare",
        "application/json",
        r#"{"scenarios": [{"builtin": "nope.toml"}]}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(a.error().1.contains("low-speed.toml"));
    let a = post(
        &app,
        "/api/replay",
        "application/json",
        r#"{"experiment": 1}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::BAD_REQUEST);
}

fn futures_stream(
    bytes: Vec<u8>,
) -> impl futures_core::Stream<Item = Result<Vec<u8>, std::io::Error>> + Send {
    struct Chunks(Vec<u8>, usize);
    impl futures_core::Stream for Chunks {
        type Item = Result<Vec<u8>, std::io::Error>;
        fn poll_next(
            mut self: std::pin::Pin<&mut Self>,
            _: &mut std::task::Context<'_>,
        ) -> std::task::Poll<Option<Self::Item>> {
            let at = self.1;
            if at >= self.0.len() {
                return std::task::Poll::Ready(None);
            }
            let end = (at + 64 * 1024).min(self.0.len());
            self.1 = end;
            std::task::Poll::Ready(Some(Ok(self.0[at..end].to_vec())))
        }
    }
    Chunks(bytes, 0)
}

/// A long run stops at the time limit (503), and a request past the run and waiting places is
/// refused at once (503 busy).
#[tokio::test(flavor = "multi_thread")]
async fn time_limit_and_busy_are_503() {
    let limits = Limits {
        time_limit: Duration::from_millis(300),
        max_running: 1,
        max_waiting: 0,
        ..Limits::default()
    };
    let app = router(limits);
    // One structure, 1e6 samples of stick-slip: seconds of work.
    let slow = "name = \"slow\"\nduration = 2000\n[drive]\nsample_time = 0.002\n[friction]\n\
                model = \"stribeck\"\n[reference]\nmode = \"speed\"\namplitude = 0.001\n\
                [[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let t0 = Instant::now();
    let first = {
        let app = app.clone();
        tokio::spawn(async move { toml(&app, "/api/simulate", slow).await })
    };
    tokio::time::sleep(Duration::from_millis(100)).await;
    let second = toml(&app, "/api/simulate", SMALL).await;
    assert_eq!(second.status, StatusCode::SERVICE_UNAVAILABLE);
    let (kind, message, _) = second.error();
    assert_eq!(kind, "busy");
    assert!(
        message.contains("1 runs in progress and 0 waiting"),
        "{message}"
    );
    assert_eq!(second.headers["retry-after"], "1");
    let first = first.await.unwrap();
    assert_eq!(first.status, StatusCode::SERVICE_UNAVAILABLE);
    let (kind, message, _) = first.error();
    assert_eq!(kind, "time_limit");
    assert!(message.contains("time limit of 0.3 s"), "{message}");
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());
    // The slot is free again.
    let a = toml(&app, "/api/simulate", SMALL).await;
    assert_eq!(a.status, StatusCode::OK);
}

/// A body that stops arriving is answered 408 within the time limit.
#[tokio::test(flavor = "multi_thread")]
async fn a_slow_body_is_408() {
    struct Stalls(bool);
    impl futures_core::Stream for Stalls {
        type Item = Result<Vec<u8>, std::io::Error>;
        fn poll_next(
            mut self: std::pin::Pin<&mut Self>,
            _: &mut std::task::Context<'_>,
        ) -> std::task::Poll<Option<Self::Item>> {
            if self.0 {
                return std::task::Poll::Pending;
            }
            self.0 = true;
            std::task::Poll::Ready(Some(Ok(b"name = ".to_vec())))
        }
    }
    let app = router(Limits {
        time_limit: Duration::from_millis(200),
        ..Limits::default()
    });
    let t0 = Instant::now();
    let a = call(
        &app,
        "POST",
        "/api/simulate",
        Some("application/toml"),
        Body::from_stream(Stalls(false)),
    )
    .await;
    assert_eq!(a.status, StatusCode::REQUEST_TIMEOUT);
    assert_eq!(a.error().0, "timeout");
    assert!(t0.elapsed() < Duration::from_secs(2));
}

#[tokio::test(flavor = "multi_thread")]
async fn csv_has_every_sample_of_every_structure() {
    let app = router(Limits::default());
    let a = toml(&app, "/api/simulate/csv", SMALL).await;
    assert_eq!(a.status, StatusCode::OK);
    assert!(
        a.headers["content-disposition"]
            .to_str()
            .unwrap()
            .contains("small.csv")
    );
    let text = String::from_utf8(a.body).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!(
            "structure,{}",
            stiction_workbench::export::CSV_COLUMNS.join(",")
        )
    );
    // 7 structures x (0.2 s / 1 ms + 1) samples.
    assert_eq!(lines.count(), 7 * 201);
    let long = "name = \"l\"\nduration = 100\n[drive]\nsample_time = 0.001\n[reference]\namplitude = 0.001\n";
    let a = toml(&app, "/api/simulate/csv", long).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(a.error().1.contains("700007 rows"));
}

#[tokio::test(flavor = "multi_thread")]
async fn scenario_forms_and_compare() {
    let app = router(Limits::default());
    let a = toml(&app, "/api/scenario", builtin("virtual-lab.toml")).await;
    assert_eq!(a.status, StatusCode::OK);
    let v = a.json();
    // Its TOML reads back to the same scenario.
    let back = input::parse("x", v["toml"].as_str().unwrap(), None).unwrap();
    let orig = input::parse("x", builtin("virtual-lab.toml"), None).unwrap();
    assert_eq!(back, orig);
    let req = serde_json::json!({"scenarios": [
        {"builtin": "low-speed.toml"},
        {"toml": SMALL},
        {"json": v["scenario"]},
    ]});
    let a = post(&app, "/api/compare", "application/json", req.to_string()).await;
    assert_eq!(
        a.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&a.body)
    );
    let c = a.json();
    assert_eq!(c["scenarios"].as_array().unwrap().len(), 3);
    assert_eq!(c["table"]["columns"][0]["headline"], "speed_ripple_rms");
    let a_row = &c["table"]["rows"][0];
    assert_eq!(a_row["structure"], "A");
    // A's low-speed ripple as the study's main table has it (README: 7.69e-4).
    let ripple = a_row["values"][0].as_f64().unwrap();
    assert!((ripple - 7.69e-4).abs() < 5e-6, "{ripple}");
}

#[tokio::test(flavor = "multi_thread")]
async fn replay_from_memory_is_the_command_lines() {
    let app = router(Limits::default());
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/axis");
    let read = |f: &str| std::fs::read_to_string(format!("{dir}/{f}")).unwrap();
    let req = serde_json::json!({
        "experiment": read("run1.toml"),
        "record": read("run1.csv"),
        "model": read("true-model.toml"),
        "points": 500,
    });
    let a = post(&app, "/api/replay", "application/json", req.to_string()).await;
    assert_eq!(
        a.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&a.body)
    );
    let v = a.json();
    let exp = input::load_experiment(std::path::Path::new(&format!("{dir}/run1.toml"))).unwrap();
    let model = input::load_model(std::path::Path::new(&format!("{dir}/true-model.toml"))).unwrap();
    let r = stiction_workbench::replay::replay(&exp, &model).unwrap();
    assert_eq!(
        v["errors"]["position_error_percent"].as_f64().unwrap(),
        r.errors.position_error_percent
    );
    assert_eq!(
        v["errors"]["control_error_percent"].as_f64().unwrap(),
        r.errors.control_error_percent
    );
    assert!(v["traces"]["k"].as_array().unwrap().len() <= 500);
    // A broken record names the record.
    let bad = serde_json::json!({
        "experiment": read("run1.toml"),
        "record": "t,position\n0,1\n",
        "model": read("true-model.toml"),
    });
    let a = post(&app, "/api/replay", "application/json", bad.to_string()).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(a.error().1.contains("record"), "{}", a.error().1);
}
