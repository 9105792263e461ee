//! What the figures and the page show of a run: the zoom window against the reversal times of
//! analytic references, and the kept extremes against a brute-force scan of every part.

use proptest::prelude::*;
use stiction_sim::Trace;
use stiction_workbench::view::push_extremes;
use stiction_workbench::{ZoomOn, ZoomWindow, parse};

const T: f64 = 0.002;

fn trace(duration: f64, reference: impl Fn(f64) -> f64) -> Trace {
    let n = (duration / T).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * T).collect();
    Trace {
        sample_time: T,
        reference: t.iter().map(|&x| reference(x)).collect(),
        t,
        ..Trace::default()
    }
}

fn scenario(mode: &str, duration: f64) -> stiction_workbench::Scenario {
    parse(
        "zoom",
        &format!(
            "name = \"zoom\"\nduration = {duration}\n[drive]\nsample_time = {T}\n\
             [reference]\nmode = \"{mode}\"\namplitude = 0.001\n[metrics]\nwindow_start = 1\n"
        ),
        None,
    )
    .unwrap()
}

#[test]
fn zoom_window_is_placed_on_the_first_reversal_of_the_speed_reference() {
    // Speed mode, wR = sin(pi t): the sign changes at t = 1 and t = 2. The first sample of the
    // new sign is within one sample after each (sin(pi) rounds to +1.2e-16).
    let sc = scenario("speed", 2.5);
    let w = ZoomWindow::of(&sc, &trace(2.5, |t| (std::f64::consts::PI * t).sin()));
    let ZoomOn::Reversal { t } = w.on else {
        panic!("a reversal: {w:?}")
    };
    assert!((1.0..=1.0 + T + 1e-12).contains(&t), "{t}");
    // The span to the next reversal (one second, within two samples) and no longer than t.
    let span = 1.0;
    assert!((w.t0 - (t - 0.03 * span)).abs() <= 0.03 * 2.0 * T, "{w:?}");
    assert!((w.t1 - (t + 0.12 * span)).abs() <= 0.12 * 2.0 * T, "{w:?}");

    // Position mode, the position sin(pi t): the speed cos(pi t) reverses at t = 0.5, and the
    // first difference r[k+1] - r[k] below zero is the one centred after 0.5: k T = 0.5 exactly.
    let sc = scenario("position", 2.5);
    let tr = trace(2.5, |t| (std::f64::consts::PI * t).sin());
    let w = ZoomWindow::of(&sc, &tr);
    assert_eq!(w.on, ZoomOn::Reversal { t: tr.t[250] });
    assert_eq!(tr.t[250], 0.5);
    // The next reversal is at 1.5: a span of 1, cut to the time before the first (0.5).
    assert!((w.t0 - 0.5 * (1.0 - 0.03)).abs() < 1e-12, "{w:?}");
    assert!((w.t1 - 0.5 * (1.0 + 0.12)).abs() < 1e-12, "{w:?}");
    let (lo, hi) = w.samples(&tr);
    assert!(tr.t[lo] >= w.t0 && tr.t[lo - 1] < w.t0);
    assert!(tr.t[hi - 1] <= w.t1 && tr.t[hi] > w.t1);

    // A single reversal: the span is the rest of the run (cut to the time before it).
    let sc = scenario("speed", 3.0);
    let w = ZoomWindow::of(&sc, &trace(3.0, |t| if t < 2.0 { 1.0 } else { -1.0 }));
    assert_eq!(w.on, ZoomOn::Reversal { t: 2.0 });
    assert!((w.t0 - (2.0 - 0.03)).abs() < 1e-12 && (w.t1 - (2.0 + 0.12)).abs() < 1e-12);
}

#[test]
fn zoom_window_without_a_reversal_is_the_start_of_the_steady_state_window() {
    // A constant reference, and one that starts at zero (zeros are no sign).
    for reference in [|_: f64| 0.001, |t: f64| if t < 0.1 { 0.0 } else { -0.001 }] {
        let sc = scenario("speed", 3.0);
        let w = ZoomWindow::of(&sc, &trace(3.0, reference));
        assert_eq!(w.on, ZoomOn::SteadyState);
        assert_eq!((w.t0, w.t1), (1.0, 1.0 + 0.25 * 2.0));
    }
}

proptest! {
    #[test]
    fn kept_samples_have_every_parts_extremes(
        signals in prop::collection::vec(prop::collection::vec(-3i32..4, 1..400), 1..4),
        lo_frac in 0.0f64..1.0,
        hi_frac in 0.0f64..1.0,
        buckets in 0usize..60,
    ) {
        let n = signals.iter().map(Vec::len).min().unwrap();
        let signals: Vec<Vec<f64>> = signals.iter().map(|s| s[..n].iter().map(|&v| v as f64).collect()).collect();
        let refs: Vec<&[f64]> = signals.iter().map(Vec::as_slice).collect();
        let (mut lo, mut hi) = ((lo_frac * n as f64) as usize, (hi_frac * n as f64) as usize);
        if lo > hi {
            std::mem::swap(&mut lo, &mut hi);
        }
        let mut keep = Vec::new();
        push_extremes(&refs, lo, hi, buckets, &mut keep);
        let parts = buckets.min(hi - lo);
        prop_assert!(keep.len() <= parts * (1 + 2 * refs.len()));
        prop_assert!(keep.iter().all(|k| (lo..hi).contains(k)));
        // Every part, by its definition: its first sample kept, and the extremes of every signal
        // over the kept samples in it are those over all its samples.
        for p in 0..parts {
            let (a, e) = (lo + p * (hi - lo) / parts, lo + (p + 1) * (hi - lo) / parts);
            prop_assert!(e > a);
            prop_assert!(keep.contains(&a));
            let inside: Vec<usize> = keep.iter().copied().filter(|k| (a..e).contains(k)).collect();
            for s in &refs {
                let full = s[a..e].iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
                let kept = inside.iter().fold((f64::MAX, f64::MIN), |(l, h), &k| (l.min(s[k]), h.max(s[k])));
                prop_assert_eq!(full, kept);
            }
        }
        if parts == 0 {
            prop_assert!(keep.is_empty());
        }
    }
}
