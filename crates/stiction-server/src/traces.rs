//! Traces reduced for plotting: a bounded number of samples per curve, chosen so that every
//! curve keeps its extremes (a stick-slip spike or a flat spot survives the reduction).

use serde::Serialize;
use stiction_design::LoopMode;
use stiction_sim::Trace;
use stiction_workbench::Scenario;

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

/// The zoom window of a scenario from one of its traces (the reference is the same for all).
pub fn zoom(sc: &Scenario, tr: &Trace) -> Zoom {
    let n = tr.len();
    let speed_ref = |k: usize| match sc.mode {
        LoopMode::Speed => tr.reference[k],
        LoopMode::Position if k + 1 < n => tr.reference[k + 1] - tr.reference[k],
        LoopMode::Position => 0.0,
    };
    let mut last = 0.0f64;
    let mut reversals = Vec::new();
    for k in 0..n {
        let x = speed_ref(k);
        if x != 0.0 {
            if last != 0.0 && x.signum() != last {
                reversals.push(tr.t[k]);
                if reversals.len() == 2 {
                    break;
                }
            }
            last = x.signum();
        }
    }
    if let Some(&r0) = reversals.first() {
        let span = reversals
            .get(1)
            .map_or(sc.duration - r0, |r1| r1 - r0)
            .min(r0);
        return Zoom {
            t0: (r0 - 0.03 * span).max(0.0),
            t1: (r0 + 0.12 * span).min(sc.duration),
            title: format!("speed around the first reversal (t = {r0:.3} s)"),
        };
    }
    let t1 = sc.window_start + 0.25 * (sc.duration - sc.window_start);
    Zoom {
        t0: sc.window_start,
        t1,
        title: format!(
            "speed at the start of the steady-state window ({} s to {t1:.3} s)",
            sc.window_start
        ),
    }
}

/// The samples of `lo..hi` kept for at most `points` per curve: all of them if they fit, else in
/// each of `(points - 1) / 11` buckets the first sample and the minimum and maximum of each of
/// the five plotted signals, and the last sample.
pub fn keep(signals: &[&[f64]], lo: usize, hi: usize, points: usize) -> Vec<u32> {
    let n = hi.saturating_sub(lo);
    if n <= points {
        return (lo..hi).map(|k| k as u32).collect();
    }
    let per_bucket = 1 + 2 * signals.len();
    let buckets = ((points - 1) / per_bucket).max(1);
    let mut out: Vec<u32> = Vec::with_capacity(points);
    let mut picked: Vec<usize> = Vec::with_capacity(per_bucket);
    for b in 0..buckets {
        let a = lo + b * n / buckets;
        let e = lo + (b + 1) * n / buckets;
        if a >= e {
            continue;
        }
        picked.clear();
        picked.push(a);
        for s in signals {
            let (mut imin, mut imax) = (a, a);
            for k in a..e {
                if s[k] < s[imin] {
                    imin = k;
                }
                if s[k] > s[imax] {
                    imax = k;
                }
            }
            picked.push(imin);
            picked.push(imax);
        }
        picked.sort_unstable();
        picked.dedup();
        out.extend(picked.iter().map(|&k| k as u32));
    }
    if out.last().is_none_or(|&k| (k as usize) + 1 < hi) {
        out.push((hi - 1) as u32);
    }
    out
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

/// The samples of a trace inside `[t0, t1]`.
pub fn window(tr: &Trace, t0: f64, t1: f64) -> (usize, usize) {
    (
        tr.t.partition_point(|&t| t < t0),
        tr.t.partition_point(|&t| t <= t1),
    )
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
