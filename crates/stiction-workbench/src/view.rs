//! What the figures and the page show of a run, the same for every front end: the zoom window on
//! the zero-speed region, and the samples of a long trace kept for plotting so that every extreme
//! of the plotted signals survives (a stick-slip spike, a flat spot).

use stiction_design::LoopMode;
use stiction_sim::Trace;

use crate::Scenario;

/// The zoom window on the zero-speed region of a scenario's runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZoomWindow {
    /// Start, s.
    pub t0: f64,
    /// End, s (`t0 <= t1 <= duration`; equal only for a reversal at the run's last sample).
    pub t1: f64,
    /// What the window shows.
    pub on: ZoomOn,
}

/// What a [`ZoomWindow`] is placed on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ZoomOn {
    /// The first reversal of the speed reference, at `t` s: the window runs from just before it
    /// to well after the end of the flat spot that follows.
    Reversal {
        /// Time of the reversal, s.
        t: f64,
    },
    /// No reversal: the first quarter of the steady-state window of the metrics (a few
    /// stick-slip cycles at a constant reference).
    SteadyState,
}

impl ZoomWindow {
    /// The window of a scenario from one of its traces (the reference, and so the window, is the
    /// same for every structure). The speed reference is the reference itself in speed mode and
    /// its sample-to-sample difference in position mode; a reversal is a change of its sign,
    /// zeros skipped.
    pub fn of(sc: &Scenario, tr: &Trace) -> Self {
        let n = tr.len();
        let speed_ref = |k: usize| match sc.mode {
            LoopMode::Speed => tr.reference[k],
            LoopMode::Position if k + 1 < n => tr.reference[k + 1] - tr.reference[k],
            LoopMode::Position => 0.0,
        };
        let mut last = 0.0f64;
        let mut reversals = [0.0f64; 2];
        let mut found = 0;
        for k in 0..n {
            let x = speed_ref(k);
            if x != 0.0 {
                if last != 0.0 && x.signum() != last {
                    reversals[found] = tr.t[k];
                    found += 1;
                    if found == 2 {
                        break;
                    }
                }
                last = x.signum();
            }
        }
        if found > 0 {
            let r0 = reversals[0];
            // Up to the next reversal (or the end), and no longer than the time before it.
            let span = if found == 2 {
                reversals[1] - r0
            } else {
                sc.duration - r0
            }
            .min(r0);
            return ZoomWindow {
                t0: (r0 - 0.03 * span).max(0.0),
                t1: (r0 + 0.12 * span).min(sc.duration),
                on: ZoomOn::Reversal { t: r0 },
            };
        }
        ZoomWindow {
            t0: sc.window_start,
            t1: sc.window_start + 0.25 * (sc.duration - sc.window_start),
            on: ZoomOn::SteadyState,
        }
    }

    /// The samples of `tr` inside the window, as the range `lo..hi` of indices.
    pub fn samples(&self, tr: &Trace) -> (usize, usize) {
        (
            tr.t.partition_point(|&t| t < self.t0),
            tr.t.partition_point(|&t| t <= self.t1),
        )
    }
}

/// Pushes onto `keep`, for each of `buckets` parts of the samples `lo..hi` (as equal as whole
/// samples allow: part `b` starts at `lo + b (hi - lo) / buckets`; at most `hi - lo` parts), its
/// first sample and the samples where each of `signals` has its minimum and its maximum in it
/// (the first of equal values). Unsorted and with repeats: the caller sorts and deduplicates
/// once. A plot of the kept samples has the same extremes as the full signals in every part;
/// `1 + 2 signals.len()` samples per part at most.
///
/// Every signal must hold at least `hi` samples. Nothing is pushed for an empty range or for
/// `buckets == 0`.
pub fn push_extremes(
    signals: &[&[f64]],
    lo: usize,
    hi: usize,
    buckets: usize,
    keep: &mut Vec<usize>,
) {
    let n = hi.saturating_sub(lo);
    let parts = buckets.min(n);
    for b in 0..parts {
        let a = lo + b * n / parts;
        let e = lo + (b + 1) * n / parts;
        keep.push(a);
        for s in signals {
            let (mut imin, mut imax) = (a, a);
            for (k, &v) in (a + 1..e).zip(&s[a + 1..e]) {
                if v < s[imin] {
                    imin = k;
                }
                if v > s[imax] {
                    imax = k;
                }
            }
            keep.push(imin);
            keep.push(imax);
        }
    }
}
