//! The progress bar of long runs: on stderr, only when it is a terminal and the work has taken
//! more than a second (`STICTION_PROGRESS_DELAY_MS` shortens the delay; the tests use it).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use stiction_workbench::{Failure, Finish, Prepared, ScenarioResult, run_prepared as run};

/// A bar counting `total` items, drawn once the work has taken the delay (never when `quiet`
/// or when stderr is not a terminal); cleared when dropped.
pub struct Bar {
    pb: ProgressBar,
    tty: bool,
    delay: Duration,
    shown: AtomicBool,
    start: Instant,
}

impl Bar {
    /// A bar of `total` items named `unit` (`runs`, `points`).
    pub fn new(total: usize, unit: &str, quiet: bool) -> Bar {
        let pb = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
        if let Ok(style) =
            ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {unit} {{elapsed}}"))
        {
            pb.set_style(style);
        }
        Bar {
            pb,
            tty: !quiet && std::io::stderr().is_terminal(),
            delay: std::env::var("STICTION_PROGRESS_DELAY_MS")
                .ok()
                .and_then(|v| v.parse::<u64>().ok())
                .map_or(Duration::from_secs(1), Duration::from_millis),
            shown: AtomicBool::new(false),
            start: Instant::now(),
        }
    }

    /// One more item done (from any thread).
    pub fn inc(&self) {
        if self.tty && !self.shown.load(Ordering::Relaxed) && self.start.elapsed() >= self.delay {
            self.shown.store(true, Ordering::Relaxed);
            self.pb.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.pb.inc(1);
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
    }
}

/// [`stiction_workbench::run_prepared`] with the progress bar (none when `quiet`).
pub fn run_prepared(
    prepared: Prepared,
    finish: &Finish<'_>,
    quiet: bool,
) -> Result<Vec<ScenarioResult>, Failure> {
    let total: usize = prepared
        .scenarios()
        .iter()
        .map(|s| s.structures.len())
        .sum();
    let bar = Bar::new(total, "runs", quiet);
    run(prepared, &|_, _| bar.inc(), finish)
}
