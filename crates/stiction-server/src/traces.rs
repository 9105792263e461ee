//! Traces reduced for plotting: a bounded number of samples per curve, chosen so that every
//! curve keeps its extremes (a stick-slip spike or a flat spot survives the reduction).

use serde::Serialize;
use stiction_design::LoopMode;
use stiction_sim::Trace;
use stiction_workbench::Scenario;
use stiction_workbench::view::{self, ZoomOn, ZoomWindow};

/// One structure's curves at the kept samples `k` (time `k T`), values as `f32` (plotting
/// precision, short JSON). `output` is the controlled variable (position or speed), `error` the
/// reference minus it.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct Curves {
    /// Structure name.
    pub name: String,
    /// Sample indices kept, increasing.
    pub k: Vec<u32>,
    /// Reference.
    pub reference: Vec<f32>,
    /// Controlled variable.
    pub output: Vec<f32>,
    /// Reference minus controlled variable.
    pub error: Vec<f32>,
    /// Torque reference `m1R`.
    pub torque_ref: Vec<f32>,
    /// Friction torque.
    pub friction: Vec<f32>,
    /// Speed `w`.
    pub speed: Vec<f32>,
}

/// The zoom window on the zero-speed region (the same rule as the command line's figures):
/// around the first reversal of the speed reference, else the first quarter of the steady-state
/// window of the metrics.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct Zoom {
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// What it shows.
    pub title: String,
}

/// The zoom window of a scenario from one of its traces ([`ZoomWindow::of`], the rule of the
/// command line's figures), with the range of its samples in `tr`.
pub fn zoom(sc: &Scenario, tr: &Trace) -> (Zoom, (usize, usize)) {
    let w = ZoomWindow::of(sc, tr);
    let title = match w.on {
        ZoomOn::Reversal { t } => format!("speed around the first reversal (t = {t:.3} s)"),
        ZoomOn::SteadyState => format!(
            "speed at the start of the steady-state window ({} s to {:.3} s)",
            w.t0, w.t1
        ),
    };
    (
        Zoom {
            t0: w.t0,
            t1: w.t1,
            title,
        },
        w.samples(tr),
    )
}

/// The samples of `lo..hi` kept for at most `points` per curve: all of them if they fit, else in
/// each of `(points - 1) / (1 + 2 signals.len())` buckets the first sample and the minimum and
/// maximum of each signal ([`view::push_extremes`]), and the last sample; increasing.
pub fn keep(signals: &[&[f64]], lo: usize, hi: usize, points: usize) -> Vec<u32> {
    let n = hi.saturating_sub(lo);
    if n <= points {
        return (lo..hi).map(|k| k as u32).collect();
    }
    let buckets = ((points - 1) / (1 + 2 * signals.len())).max(1);
    let mut kept = Vec::with_capacity(points);
    view::push_extremes(signals, lo, hi, buckets, &mut kept);
    kept.sort_unstable();
    kept.dedup();
    if kept.last().is_none_or(|&k| k + 1 < hi) {
        kept.push(hi - 1);
    }
    kept.into_iter().map(|k| k as u32).collect()
}

/// A structure's curves over the samples `lo..hi`, at most `points` per curve.
pub fn curves(
    name: &str,
    sc: &Scenario,
    tr: &Trace,
    lo: usize,
    hi: usize,
    points: usize,
) -> Curves {
    let output: &[f64] = match sc.mode {
        LoopMode::Position => &tr.position,
        LoopMode::Speed => &tr.speed,
    };
    let error: Vec<f64> = tr
        .reference
        .iter()
        .zip(output)
        .map(|(r, y)| r - y)
        .collect();
    let k = keep(
        &[output, &error, &tr.torque_ref, &tr.friction, &tr.speed],
        lo,
        hi.min(tr.len()),
        points,
    );
    let at = |v: &[f64]| {
        k.iter()
            .map(|&i| v[i as usize] as f32)
            .collect::<Vec<f32>>()
    };
    Curves {
        name: name.to_string(),
        reference: at(&tr.reference),
        output: at(output),
        error: at(&error),
        torque_ref: at(&tr.torque_ref),
        friction: at(&tr.friction),
        speed: at(&tr.speed),
        k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_is_bounded_and_keeps_every_extreme() {
        let n = 100_000;
        let mut a: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
        a[31_337] = 50.0;
        let b: Vec<f64> = (0..n).map(|k| -(k as f64)).collect();
        for points in [12, 100, 1000, 5000] {
            let k = keep(&[&a, &b], 0, n, points);
            assert!(k.len() <= points, "{} > {points}", k.len());
            assert!(k.windows(2).all(|w| w[0] < w[1]));
            assert_eq!(*k.last().unwrap() as usize, n - 1);
            assert!(k.contains(&31_337));
        }
        assert_eq!(keep(&[&a], 10, 20, 100), (10..20).collect::<Vec<u32>>());
    }
}
