//! The page in headless Chromium, driven over WebDriver (Debian's chromium-driver): it loads and
//! draws, a slider moved with the keyboard changes the design table, a plot and the address, a
//! friction feedforward added to a structure changes the metrics and the address (and a reload
//! of the address shows it again), an uploaded scenario with an error shows the server's
//! message, the console has no error, and a screenshot is saved. Skipped (and said so) without
//! Chromium and its driver, unless `STICTION_REQUIRE_BROWSER` is set (CI), which makes that a
//! failure.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::{ClientBuilder, Locator, key::Key};
use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::Client as HttpClient;
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use serde_json::{Value, json};
use stiction_server::{Limits, Server};

fn find(env: &str, candidates: &[&str]) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(env) {
        return Some(PathBuf::from(p));
    }
    candidates.iter().map(PathBuf::from).find(|p| p.is_file())
}

/// Ends the driver when the test ends, whatever happens.
struct Driver(Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    TcpListener::bind((Ipv4Addr::LOCALHOST, 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

async fn until<T, F, Fut>(what: &str, timeout: Duration, mut f: F) -> T
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let end = Instant::now() + timeout;
    loop {
        if let Some(v) = f().await {
            return v;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The design table's text once it has the seven structures' rows; `None` before.
async fn design_text(c: &fantoccini::Client) -> Option<String> {
    let rows = c.find_all(Locator::Css("#design tbody tr")).await.ok()?;
    if rows.len() != 7 {
        return None;
    }
    text_of(c, "design").await
}

/// Reloads the page's address and waits (up to 30 s, named `what`) until it shows the same
/// metrics, and the same design table where one is given.
async fn reload_shows(c: &fantoccini::Client, what: &str, metrics: &str, design: Option<&str>) {
    c.refresh().await.unwrap();
    until(what, Duration::from_secs(30), || async {
        settled_metrics(c).await.filter(|m| m == metrics)?;
        match design {
            Some(d) => design_text(c).await.filter(|t| t == d).map(|_| ()),
            None => Some(()),
        }
    })
    .await
}

/// The page's record of its updates (`window.stictionTimings`), oldest first.
async fn timings(c: &fantoccini::Client) -> Vec<Value> {
    let v = c
        .execute("return window.stictionTimings;", vec![])
        .await
        .unwrap();
    v.as_array().cloned().unwrap_or_default()
}

/// The text of the element with id `id`; `None` while there is none.
async fn text_of(c: &fantoccini::Client, id: &str) -> Option<String> {
    c.find(Locator::Id(id)).await.ok()?.text().await.ok()
}

/// The headline metrics' text once the page is idle (no request in flight, the text the same
/// twice in a row) and without an error shown; `None` while not.
async fn settled_metrics(c: &fantoccini::Client) -> Option<String> {
    let read = || async {
        let busy = c
            .find(Locator::Id("status"))
            .await
            .ok()?
            .attr("class")
            .await
            .ok()?
            .unwrap_or_default()
            .contains("busy");
        let error_hidden = c
            .find(Locator::Id("error"))
            .await
            .ok()?
            .attr("hidden")
            .await
            .ok()?
            .is_some();
        let text = text_of(c, "metrics").await?;
        (!busy && error_hidden && !text.is_empty()).then_some(text)
    };
    let first = read().await?;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let second = read().await?;
    (first == second).then_some(second)
}

/// Runs `script` in the page, then waits (up to 30 s, named `what`) until the page is idle
/// again; its settled metrics.
async fn script_then_idle(c: &fantoccini::Client, script: &str, what: &str) -> String {
    c.execute(script, vec![]).await.unwrap();
    // The script's changes are under way before the page is asked whether it is idle.
    tokio::time::sleep(Duration::from_millis(400)).await;
    until(what, Duration::from_secs(30), || settled_metrics(c)).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn page_follows_a_slider_and_shows_upload_errors_in_headless_chromium() {
    let browser = find(
        "STICTION_CHROMIUM",
        &["/usr/bin/chromium", "/usr/bin/chromium-browser"],
    );
    let driver = find("STICTION_CHROMEDRIVER", &["/usr/bin/chromedriver"]);
    let (Some(browser), Some(driver)) = (browser, driver) else {
        assert!(
            std::env::var_os("STICTION_REQUIRE_BROWSER").is_none(),
            "STICTION_REQUIRE_BROWSER is set but chromium or chromedriver was not found"
        );
        eprintln!(
            "browser check skipped: no chromium or chromedriver (install Debian's chromium and \
             chromium-driver to run it)"
        );
        return;
    };
    let server = Server::bind(IpAddr::V4(Ipv4Addr::LOCALHOST), 0, Limits::default())
        .await
        .unwrap();
    let addr: SocketAddr = server.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let serving = tokio::spawn(server.run_until(async {
        let _ = stopped.await;
    }));

    let port = free_port();
    let _driver = Driver(
        Command::new(&driver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts"),
    );
    let profile = tempfile::tempdir().unwrap();
    let caps: serde_json::Map<String, Value> = serde_json::from_value(json!({
        "goog:chromeOptions": {
            "binary": browser,
            "args": [
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--window-size=1400,1000",
                format!("--user-data-dir={}", profile.path().display()),
            ],
        },
        "goog:loggingPrefs": {"browser": "ALL"},
    }))
    .unwrap();
    let webdriver = format!("http://127.0.0.1:{port}");
    let mut builder = ClientBuilder::new(HttpConnector::new());
    builder.capabilities(caps);
    let c = until("chromedriver", Duration::from_secs(20), || async {
        builder.connect(&webdriver).await.ok()
    })
    .await;

    c.goto(&format!("http://{addr}/#s=low-speed.toml"))
        .await
        .unwrap();
    // Loaded: seven design rows and the plots drawn.
    let before = until("the design table", Duration::from_secs(30), || {
        design_text(&c)
    })
    .await;
    let plot_points = |c: &fantoccini::Client| {
        let c = c.clone();
        async move {
            c.find(Locator::Css("svg[data-panel=output] polyline.curve"))
                .await
                .ok()?
                .attr("points")
                .await
                .ok()?
        }
    };
    let points_before = until("a response curve", Duration::from_secs(10), || {
        plot_points(&c)
    })
    .await;
    assert!(points_before.split(' ').count() > 100, "the curve is drawn");
    let poles = c.find_all(Locator::Css("#poles path.pole")).await.unwrap();
    assert!(poles.len() >= 7 * 3, "{} poles drawn", poles.len());

    // Move the TM slider with the keyboard, as a person would.
    let slider = c
        .find(Locator::Css("[data-key='drive.tm'] input[type=range]"))
        .await
        .unwrap();
    for _ in 0..30 {
        slider.send_keys(&Key::Right.to_string()).await.unwrap();
    }
    let after = until("a new design table", Duration::from_secs(30), || {
        let c = c.clone();
        let before = before.clone();
        async move { design_text(&c).await.filter(|t| *t != before) }
    })
    .await;
    assert_ne!(after, before);
    let points_after = until("a new response curve", Duration::from_secs(30), || {
        let c = c.clone();
        let old = points_before.clone();
        async move { plot_points(&c).await.filter(|p| *p != old) }
    })
    .await;
    assert_ne!(points_after, points_before);
    let url = c.current_url().await.unwrap();
    assert!(
        url.fragment().unwrap_or_default().contains("drive.tm="),
        "the state is in the address: {url}"
    );
    let tm: f64 = slider
        .prop("value")
        .await
        .unwrap()
        .unwrap()
        .parse()
        .unwrap();
    assert!(tm > 0.0);

    // The page's latency: one slider step at a time on the drive (every design and every run
    // redone), each once the page is idle, timed by the page from the change to the painted
    // frame that shows its answer.
    until("an idle page", Duration::from_secs(30), || {
        settled_metrics(&c)
    })
    .await;
    const STEPS: usize = 15;
    for _ in 0..STEPS {
        let seen = timings(&c).await.len();
        slider.send_keys(&Key::Right.to_string()).await.unwrap();
        until("the step's update", Duration::from_secs(10), || async {
            (timings(&c).await.len() > seen).then_some(())
        })
        .await;
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let all = timings(&c).await;
    let steps = &all[all.len() - STEPS..];
    let median_and_max = |field: &str| {
        let mut v: Vec<f64> = steps.iter().map(|t| t[field].as_f64().unwrap()).collect();
        v.sort_by(f64::total_cmp);
        (v[STEPS / 2], v[STEPS - 1])
    };
    let (paint, paint_max) = median_and_max("change_to_paint");
    let (request, _) = median_and_max("request");
    let (server, _) = median_and_max("server");
    let (render, _) = median_and_max("render");
    eprintln!(
        "page update after one drive.tm step ({STEPS} steps): median {paint:.1} ms (slowest \
         {paint_max:.1} ms); request {request:.1} ms, server {server:.1} ms, drawing {render:.1} ms"
    );
    assert!(
        paint < 100.0,
        "the page updates {paint:.1} ms after a change (median), over the 100 ms target: {steps:?}"
    );
    // Five steps in one event turn are one request: one answer drawn.
    let step = "const s = document.querySelector(\"[data-key='drive.tm'] input[type=range]\");\
                const step = () => { s.value = Number(s.value) - 1;\
                s.dispatchEvent(new Event('input', { bubbles: true })); };";
    let seen = timings(&c).await.len();
    script_then_idle(
        &c,
        &format!("{step} for (let i = 0; i < 5; i++) step();"),
        "an idle page after five steps",
    )
    .await;
    assert_eq!(timings(&c).await.len(), seen + 1, "one answer for one turn");

    // A drag: 20 steps 5 ms apart (pointer events come about that fast). The changes made while
    // a request is in flight go together when it answers, and the view the drag ends at is the
    // view of its last value: the same tables as its address loaded afresh.
    let seen = timings(&c).await.len();
    let metrics_dragged = script_then_idle(
        &c,
        &format!("{step} for (let i = 1; i <= 20; i++) setTimeout(step, 5 * i);"),
        "an idle page after the drag",
    )
    .await;
    let design_dragged = design_text(&c).await.unwrap();
    let all = timings(&c).await;
    let drag: Vec<f64> = all[seen..]
        .iter()
        .map(|t| t["change_to_paint"].as_f64().unwrap())
        .collect();
    assert!(!drag.is_empty() && drag.len() <= 20, "{drag:?}");
    eprintln!(
        "a drag of 20 steps 5 ms apart on drive.tm: {} answers drawn, from a change to the \
         painted frame {:.1} ms at most, the last {:.1} ms",
        drag.len(),
        drag.iter().copied().fold(0.0, f64::max),
        drag.last().unwrap()
    );
    reload_shows(
        &c,
        "the drag's view after a reload",
        &metrics_dragged,
        Some(&design_dragged),
    )
    .await;

    // Add a friction feedforward to structure A from the page: the request succeeds, the
    // metrics change, the address carries the new table, its level slider moves it, and a
    // reload of the address shows the same view.
    let metrics_before = until("settled metrics", Duration::from_secs(30), || {
        settled_metrics(&c)
    })
    .await;
    c.find(Locator::Css("[data-key='structure[1].add'] select"))
        .await
        .unwrap()
        .select_by_value("friction_feedforward")
        .await
        .unwrap();
    let level = until(
        "the friction feedforward's controls",
        Duration::from_secs(10),
        || {
            let c = c.clone();
            async move {
                c.find(Locator::Css(
                    "[data-key='structure[1].friction_feedforward.level'] input[type=range]",
                ))
                .await
                .ok()
            }
        },
    )
    .await;
    let metrics_ff = until(
        "metrics with the feedforward",
        Duration::from_secs(30),
        || {
            let c = c.clone();
            let old = metrics_before.clone();
            async move { settled_metrics(&c).await.filter(|m| *m != old) }
        },
    )
    .await;
    assert!(metrics_ff.starts_with("structure"), "{metrics_ff}");
    let url = c.current_url().await.unwrap();
    let fragment = url.fragment().unwrap_or_default().to_string();
    assert!(
        fragment.contains("structure.1.friction_feedforward="),
        "the new table is in the address: {url}"
    );
    for _ in 0..10 {
        level.send_keys(&Key::Left.to_string()).await.unwrap();
    }
    let metrics_level = until("metrics at a lower level", Duration::from_secs(30), || {
        let c = c.clone();
        let old = metrics_ff.clone();
        async move { settled_metrics(&c).await.filter(|m| *m != old) }
    })
    .await;
    let url = c.current_url().await.unwrap();
    assert!(
        url.fragment()
            .unwrap_or_default()
            .contains("structure.1.friction_feedforward.level=0.9"),
        "the level is in the address: {url}"
    );
    reload_shows(&c, "the same metrics after a reload", &metrics_level, None).await;
    let value = c
        .find(Locator::Css(
            "[data-key='structure[1].friction_feedforward.level'] input[type=number]",
        ))
        .await
        .unwrap()
        .prop("value")
        .await
        .unwrap();
    assert_eq!(value.as_deref(), Some("0.9"));

    // An experiment record against its replay: the example axis's first run with the model it
    // was made with. The three errors are shown, and the three measured-against-replayed plots.
    let axis =
        std::fs::canonicalize(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/axis")).unwrap();
    for (input, file) in [
        ("replay-experiment", "run1.toml"),
        ("replay-record", "run1.csv"),
        ("replay-model", "true-model.toml"),
    ] {
        c.find(Locator::Id(input))
            .await
            .unwrap()
            .send_keys(&axis.join(file).display().to_string())
            .await
            .unwrap();
    }
    c.find(Locator::Id("replay-run"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let replay = until("the replay", Duration::from_secs(30), || {
        let c = c.clone();
        async move {
            let t = text_of(&c, "replay-result").await?;
            t.contains("position error").then_some(t)
        }
    })
    .await;
    assert!(
        replay.contains("speed error") && replay.contains("control error"),
        "{replay}"
    );
    let plots = c
        .find_all(Locator::Css("#replay-result svg"))
        .await
        .unwrap();
    assert_eq!(plots.len(), 3);
    for svg in plots {
        let lines = svg.find_all(Locator::Css("polyline.curve")).await.unwrap();
        assert_eq!(lines.len(), 2, "measured and replayed");
        for l in lines {
            let points = l.attr("points").await.unwrap().unwrap_or_default();
            assert!(points.split(' ').count() > 100, "a curve is drawn");
        }
    }

    // Upload a scenario with a bad value: the server's message appears, its control is marked.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "name = \"bad\"\nduration = 1\n[drive]\ntm = -1\n[reference]\namplitude = 0.001\n",
    )
    .unwrap();
    c.find(Locator::Id("upload"))
        .await
        .unwrap()
        .send_keys(&bad.display().to_string())
        .await
        .unwrap();
    let message = until("the upload's error", Duration::from_secs(20), || {
        let c = c.clone();
        async move {
            let e = c.find(Locator::Id("error")).await.ok()?;
            let t = e.text().await.ok()?;
            t.contains("drive.tm must be > 0").then_some(t)
        }
    })
    .await;
    assert!(message.contains("bad.toml"), "{message}");

    // No console error on the way (a 4xx the page asked for is not one: the upload's 422 is
    // logged by Chromium as a failed resource, so those are told apart by their text).
    let session = c.session_id().await.unwrap().unwrap();
    let http: HttpClient<_, Full<Bytes>> = HttpClient::builder(TokioExecutor::new()).build_http();
    let req = hyper::Request::post(format!("{webdriver}/session/{session}/se/log"))
        .header("content-type", "application/json")
        .body(Full::new(Bytes::from(r#"{"type":"browser"}"#)))
        .unwrap();
    let logs = http
        .request(req)
        .await
        .unwrap()
        .into_body()
        .collect()
        .await
        .unwrap();
    let logs: Value = serde_json::from_slice(&logs.to_bytes()).unwrap();
    let errors: Vec<&Value> = logs["value"]
        .as_array()
        .map(|a| a.iter().collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .filter(|e| {
            !e["message"]
                .as_str()
                .unwrap_or_default()
                .contains("status of 422")
        })
        .collect();
    assert!(errors.is_empty(), "console errors: {errors:?}");

    // The screenshot shows the friction feedforward's controls (the upload failed: the view is
    // the one before it), the controls' panel scrolled to them and the page not.
    c.execute(
        "const m = document.querySelector(\"[data-method='structure[1].friction_feedforward']\");\
         document.getElementById('controls').scrollTop = m.offsetTop - 250;",
        vec![],
    )
    .await
    .unwrap();
    let png = c.screenshot().await.unwrap();
    let shot = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("stiction-serve-page.png");
    std::fs::write(&shot, &png).unwrap();
    eprintln!("screenshot: {}", shot.display());
    assert!(png.len() > 10_000);

    c.close().await.unwrap();
    let _ = stop.send(());
    serving.await.unwrap().unwrap();
}
