//! SVG figures (plotters): controlled output with reference, torque reference, friction torque,
//! and a zoom on the zero-speed region; one colour per structure.

use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;
use stiction_design::LoopMode;
use stiction_sim::Trace;
use stiction_workbench::{Scenario, StructureResult};

use stiction_workbench::ScenarioResult;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the shipped DejaVu Sans as `sans-serif` (ab_glyph has no system fonts).
fn register() {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Colour of structure `i`.
pub fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Min/max decimation to at most ~`2 * buckets` points, keeping every peak (what a pixel column
/// would show). Points `(t, v)` in time order, restricted to `[t0, t1]`.
fn decimate(t: &[f64], v: &[f64], t0: f64, t1: f64, buckets: usize) -> Vec<(f64, f64)> {
    let idx: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= t0 && t[k] <= t1).collect();
    if idx.len() <= 2 * buckets {
        return idx.iter().map(|&k| (t[k], v[k])).collect();
    }
    let per = idx.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in idx.chunks(per) {
        let (mut kmin, mut kmax) = (chunk[0], chunk[0]);
        for &k in chunk {
            if v[k] < v[kmin] {
                kmin = k;
            }
            if v[k] > v[kmax] {
                kmax = k;
            }
        }
        let (a, b) = if kmin <= kmax {
            (kmin, kmax)
        } else {
            (kmax, kmin)
        };
        out.push((t[a], v[a]));
        if b != a {
            out.push((t[b], v[b]));
        }
    }
    out
}

/// Tick label: 0 for values that are rounding noise against the axis span, else 3 significant
/// digits.
fn tick(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let d = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.2e}")
    }
}

fn range(series: &[Vec<(f64, f64)>]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(_, v) in s {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.06 * span
    } else {
        lo.abs().max(1e-9) * 0.1
    };
    (lo - pad, hi + pad)
}

/// name, colour, points, dashed
type Series = (String, RGBColor, Vec<(f64, f64)>, bool);

struct Panel {
    title: String,
    y_label: String,
    t0: f64,
    t1: f64,
    series: Vec<Series>,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Debug| format!("plot: {x:?}");
    let pts: Vec<Vec<(f64, f64)>> = p.series.iter().map(|s| s.2.clone()).collect();
    let (lo, hi) = range(&pts);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(70)
        .build_cartesian_2d(p.t0..p.t1, lo..hi)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(&p.y_label)
        .label_style(("sans-serif", 11))
        .axis_desc_style(("sans-serif", 12))
        .y_label_formatter(&|v| tick(*v, hi - lo))
        .x_labels(8)
        .y_labels(6)
        .draw()
        .map_err(|x| e(&x))?;
    for (name, c, pts, dashed) in &p.series {
        let style = ShapeStyle::from(c).stroke_width(1);
        let s = if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.iter().copied(), 6, 4, style))
                .map_err(|x| e(&x))?
        } else {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(|x| e(&x))?
        };
        let c2 = *c;
        s.label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c2));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 11))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(&x))?;
    Ok(())
}

/// The zoom window: around the first reversal of the speed reference if there is one, else the
/// first quarter of the steady-state window of the metrics.
fn zoom_window(sr: &ScenarioResult) -> (f64, f64, String) {
    zoom_of(&sr.scenario, &sr.structures[0].run.trace)
}

/// [`zoom_window`] from one structure's trace (the reference is the same for all of them).
fn zoom_of(sc: &Scenario, tr: &Trace) -> (f64, f64, String) {
    let n = tr.len();
    let v: Vec<f64> = match sc.mode {
        LoopMode::Speed => tr.reference.clone(),
        LoopMode::Position => (0..n)
            .map(|k| {
                if k + 1 < n {
                    tr.reference[k + 1] - tr.reference[k]
                } else {
                    0.0
                }
            })
            .collect(),
    };
    let mut last = 0.0;
    let mut revs = Vec::new();
    for (k, &x) in v.iter().enumerate() {
        if x != 0.0 {
            if last != 0.0 && x.signum() != last {
                revs.push(tr.t[k]);
            }
            last = x.signum();
        }
    }
    if let Some(&tr0) = revs.first() {
        // From just before the reversal to well after the end of the flat spot.
        let span = revs
            .get(1)
            .map_or(sc.duration - tr0, |t1| t1 - tr0)
            .min(tr0);
        let a = (tr0 - 0.03 * span).max(0.0);
        let b = (tr0 + 0.12 * span).min(sc.duration);
        return (
            a,
            b,
            format!("zoom: speed w around the first reversal (t = {tr0:.3} s)"),
        );
    }
    // The first quarter of the steady-state window: a few stick-slip cycles, readable.
    let b = sc.window_start + 0.25 * (sc.duration - sc.window_start);
    (
        sc.window_start,
        b,
        format!(
            "zoom: speed w, start of the steady-state window ({} s to {} s)",
            sc.window_start, b
        ),
    )
}

/// Runs up to this many samples are plotted from the full trace.
pub const PLOT_SAMPLES: usize = 40_000;

/// A long trace reduced to what the figures show, so that a finished run need not be kept whole
/// (the CSV is written from the full trace before): in each of [`PLOT_SAMPLES`]` / 4` buckets of
/// the run, and of the zoom window, the first sample and the samples where a plotted signal
/// (reference, position, speed, torque reference, friction) has its minimum or maximum. The
/// min/max decimation of the figures then finds the same peaks. `None` for a short run.
fn reduce(sc: &Scenario, tr: &Trace) -> Option<Trace> {
    let n = tr.len();
    if n <= PLOT_SAMPLES {
        return None;
    }
    let buckets = PLOT_SAMPLES / 4;
    let series: [&[f64]; 5] = [
        &tr.reference,
        &tr.position,
        &tr.speed,
        &tr.torque_ref,
        &tr.friction,
    ];
    let mut keep = Vec::with_capacity(4 * PLOT_SAMPLES);
    let mut pick = |lo: usize, hi: usize, series: &[&[f64]]| {
        if hi <= lo {
            return;
        }
        let per = (hi - lo).div_ceil(buckets).max(1);
        let mut a = lo;
        while a < hi {
            let b = (a + per).min(hi);
            keep.push(a);
            for v in series {
                let (mut kmin, mut kmax) = (a, a);
                for k in a..b {
                    if v[k] < v[kmin] {
                        kmin = k;
                    }
                    if v[k] > v[kmax] {
                        kmax = k;
                    }
                }
                keep.push(kmin);
                keep.push(kmax);
            }
            a = b;
        }
    };
    pick(0, n, &series);
    let (z0, z1, _) = zoom_of(sc, tr);
    let lo = tr.t.partition_point(|&t| t < z0);
    let hi = tr.t.partition_point(|&t| t <= z1);
    pick(lo, hi, &[&tr.speed]);
    keep.push(n - 1);
    keep.sort_unstable();
    keep.dedup();
    let col = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let nc = tr.channel_names.len();
    Some(Trace {
        sample_time: tr.sample_time,
        t: col(&tr.t),
        reference: col(&tr.reference),
        position: col(&tr.position),
        position_measured: col(&tr.position_measured),
        speed: col(&tr.speed),
        speed_measured: col(&tr.speed_measured),
        torque_ref: col(&tr.torque_ref),
        torque: col(&tr.torque),
        friction: col(&tr.friction),
        load: col(&tr.load),
        cogging: col(&tr.cogging),
        mode: keep.iter().map(|&k| tr.mode[k]).collect(),
        channel_names: tr.channel_names.clone(),
        channels: keep
            .iter()
            .flat_map(|&k| {
                tr.channels
                    .get(k * nc..(k + 1) * nc)
                    .unwrap_or(&[])
                    .iter()
                    .copied()
            })
            .collect(),
        steps: tr.steps,
        rejected_steps: tr.rejected_steps,
        stiff_slip_steps: tr.stiff_slip_steps,
        work: tr.work,
    })
}

/// A finished run as the figures need it: its trace [`reduce`]d when it is long (metrics and CSV
/// come from the full trace before).
pub fn keep_for_plot(sc: &Scenario, mut r: StructureResult) -> StructureResult {
    if let Some(small) = reduce(sc, &r.run.trace) {
        r.run.trace = small;
    }
    r
}

/// The figure of one scenario (all structures overlaid), as an SVG document.
pub fn scenario_svg(sr: &ScenarioResult) -> Result<String, String> {
    register();
    let sc = &sr.scenario;
    let (w, h) = (960u32, 1240u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| format!("plot: {x:?}"))?;
        let (head, body) = root.split_vertically(30);
        head.draw(&Text::new(
            crate::report::labelled(&sc.name),
            (10, 6),
            ("sans-serif", 18).into_font(),
        ))
        .map_err(|x| format!("plot: {x:?}"))?;
        let areas = body.split_evenly((4, 1));
        let buckets = 700;
        let t_end = sc.duration;
        let u = &sc.units;
        let (pos, spd, trq) = (u.position_unit(), u.speed_unit(), u.torque_unit());
        let (out_label, out_name) = match sc.mode {
            LoopMode::Position => (format!("position a ({pos})"), "position a and reference aR"),
            LoopMode::Speed => (format!("speed w ({spd})"), "speed w and reference wR"),
        };
        let named =
            |f: &dyn Fn(&stiction_workbench::StructureResult) -> &Vec<f64>, t0: f64, t1: f64| {
                sr.structures
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let tr = &r.run.trace;
                        (
                            r.run.structure.clone(),
                            colour(i),
                            decimate(&tr.t, f(r), t0, t1, buckets),
                            false,
                        )
                    })
                    .collect::<Vec<_>>()
            };
        let tr0 = &sr.structures[0].run.trace;
        let mut s1 = vec![(
            "reference".to_string(),
            BLACK,
            decimate(&tr0.t, &tr0.reference, 0.0, t_end, buckets),
            true,
        )];
        s1.extend(named(
            &|r| match sc.mode {
                LoopMode::Position => &r.run.trace.position,
                LoopMode::Speed => &r.run.trace.speed,
            },
            0.0,
            t_end,
        ));
        let (z0, z1, ztitle) = zoom_window(sr);
        let panels = [
            Panel {
                title: out_name.into(),
                y_label: out_label,
                t0: 0.0,
                t1: t_end,
                series: s1,
            },
            Panel {
                title: "torque reference m1R".into(),
                y_label: format!("m1R ({trq})"),
                t0: 0.0,
                t1: t_end,
                series: named(&|r| &r.run.trace.torque_ref, 0.0, t_end),
            },
            Panel {
                title: "friction torque mf".into(),
                y_label: format!("mf ({trq})"),
                t0: 0.0,
                t1: t_end,
                series: named(&|r| &r.run.trace.friction, 0.0, t_end),
            },
            Panel {
                title: ztitle,
                y_label: format!("w ({spd})"),
                t0: z0,
                t1: z1,
                series: named(&|r| &r.run.trace.speed, z0, z1),
            },
        ];
        for (a, p) in areas.iter().zip(panels.iter()) {
            draw_panel(a, p)?;
        }
        root.present().map_err(|x| format!("plot: {x:?}"))?;
    }
    Ok(svg)
}

/// A panel of a lab figure: lines (time series already reduced by [`series`], or curves) and
/// marked points, against any x quantity.
pub struct XyPanel {
    /// Caption.
    pub title: String,
    /// x axis label with unit.
    pub x_label: String,
    /// y axis label with unit.
    pub y_label: String,
    /// Named lines.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
    /// Named point sets (drawn as circles).
    pub points: Vec<(String, Vec<(f64, f64)>)>,
}

/// A time series reduced by min/max decimation to what a figure shows (every peak kept).
pub fn series(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    match (t.first(), t.last()) {
        (Some(&a), Some(&b)) => decimate(t, v, a, b, 1200),
        _ => Vec::new(),
    }
}

/// The x extent of point sets (no padding: time axes start and end with the data).
fn x_span(sets: &[Vec<(f64, f64)>]) -> (f64, f64) {
    let (lo, hi) = sets
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi > lo => (lo, hi),
        (true, true) => (lo - 1.0, hi + 1.0),
        _ => (-1.0, 1.0),
    }
}

/// A figure of stacked [`XyPanel`]s, as an SVG document.
pub fn xy_svg(title: &str, panels: &[XyPanel]) -> Result<String, String> {
    register();
    let (w, h) = (960u32, 60 + 300 * panels.len() as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        let e = |x: &dyn std::fmt::Debug| format!("plot: {x:?}");
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(|x| e(&x))?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (area, p) in areas.iter().zip(panels) {
            let sets: Vec<Vec<(f64, f64)>> = p
                .lines
                .iter()
                .chain(&p.points)
                .map(|(_, s)| s.clone())
                .collect();
            let (x0, x1) = x_span(&sets);
            let (y0, y1) = range(&sets);
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc(&p.x_label)
                .y_desc(&p.y_label)
                .label_style(("sans-serif", 11))
                .axis_desc_style(("sans-serif", 12))
                .y_label_formatter(&|v| tick(*v, y1 - y0))
                .x_label_formatter(&|v| tick(*v, x1 - x0))
                .x_labels(8)
                .y_labels(6)
                .draw()
                .map_err(|x| e(&x))?;
            for (i, (name, pts)) in p.lines.iter().enumerate() {
                let c = colour(i);
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().copied(),
                        ShapeStyle::from(c).stroke_width(1),
                    ))
                    .map_err(|x| e(&x))?
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
            }
            for (i, (name, pts)) in p.points.iter().enumerate() {
                let c = colour(p.lines.len() + i);
                chart
                    .draw_series(
                        pts.iter()
                            .map(|&(x, y)| Circle::new((x, y), 3, ShapeStyle::from(c).filled())),
                    )
                    .map_err(|x| e(&x))?
                    .label(name.as_str())
                    .legend(move |(x, y)| Circle::new((x + 9, y), 3, ShapeStyle::from(c).filled()));
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 11))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|x| e(&x))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let t: Vec<f64> = (0..10_000).map(|k| k as f64).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|x| (x * 0.01).sin() + if *x == 5000.0 { 9.0 } else { 0.0 })
            .collect();
        let d = decimate(&t, &v, 0.0, 1e9, 100);
        assert!(d.len() <= 200);
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        let max = d.iter().fold(f64::NEG_INFINITY, |m, p| m.max(p.1));
        assert_eq!(max, v[5000]);
    }

    /// The reduced trace keeps, in every bucket of the run, each plotted signal's minimum and
    /// maximum and the bucket's first sample: what the figures' min/max decimation draws.
    #[test]
    fn reduce_keeps_every_buckets_extremes() {
        let sc = stiction_workbench::scenario::default_step(0.01);
        let n = 3 * PLOT_SAMPLES + 17;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        // Deterministic, irregular signals (a chirp plus a sawtooth).
        let sig = |a: f64, b: f64| -> Vec<f64> {
            t.iter()
                .map(|&x| (a * x * x).sin() + ((b * x) % 1.0) - 0.5)
                .collect()
        };
        let tr = Trace {
            sample_time: 1e-3,
            reference: vec![0.01; n],
            position: sig(0.3, 7.0),
            position_measured: sig(0.3, 7.0),
            speed: sig(1.1, 3.0),
            speed_measured: sig(1.1, 3.0),
            torque_ref: sig(2.3, 5.0),
            torque: sig(2.3, 5.0),
            friction: sig(0.7, 11.0),
            load: vec![0.0; n],
            cogging: vec![0.0; n],
            mode: vec![stiction_sim::FrictionMode::Free; n],
            channel_names: vec![],
            channels: vec![],
            t,
            ..Trace::default()
        };
        let r = reduce(&sc, &tr).unwrap();
        assert!(r.len() < n / 2 && r.len() > PLOT_SAMPLES / 4);
        assert_eq!(r.t.last(), tr.t.last());
        let per = n.div_ceil(PLOT_SAMPLES / 4);
        for (full, small) in [
            (&tr.position, &r.position),
            (&tr.speed, &r.speed),
            (&tr.torque_ref, &r.torque_ref),
            (&tr.friction, &r.friction),
        ] {
            for a in (0..n).step_by(per) {
                let b = (a + per).min(n);
                let (t0, t1) = (tr.t[a], tr.t[b - 1]);
                let extremes = |v: &[f64]| {
                    v.iter()
                        .fold((f64::MAX, f64::MIN), |(lo, hi), y| (lo.min(*y), hi.max(*y)))
                };
                let (i0, i1) = (
                    r.t.partition_point(|x| *x < t0),
                    r.t.partition_point(|x| *x <= t1),
                );
                assert_eq!(
                    extremes(&full[a..b]),
                    extremes(&small[i0..i1]),
                    "bucket at {t0}"
                );
            }
        }
        // A short run is not reduced.
        let mut short = tr.clone();
        short.t.truncate(PLOT_SAMPLES);
        assert!(reduce(&sc, &short).is_none());
    }
}
