//! The progress bar of long runs: on stderr, only when it is a terminal and the work has taken
//! more than a second (`STICTION_PROGRESS_DELAY_MS` shortens the delay; the tests use it).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use stiction_workbench::{Failure, Finish, Prepared, ScenarioResult, run_prepared as run};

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
    let pb = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed}") {
        pb.set_style(style);
    }
    let tty = !quiet && std::io::stderr().is_terminal();
    let delay = std::env::var("STICTION_PROGRESS_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .map_or(Duration::from_secs(1), Duration::from_millis);
    let shown = AtomicBool::new(false);
    let start = Instant::now();
    let progress = |_: usize, _: usize| {
        if tty && !shown.load(Ordering::Relaxed) && start.elapsed() >= delay {
            shown.store(true, Ordering::Relaxed);
            pb.set_draw_target(ProgressDrawTarget::stderr());
        }
        pb.inc(1);
    };
    let r = run(prepared, &progress, finish);
    pb.finish_and_clear();
    r
}
