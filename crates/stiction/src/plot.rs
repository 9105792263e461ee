//! SVG figures (plotters): controlled output with reference, torque reference, friction torque,
//! and a zoom on the zero-speed region; one colour per structure.

use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;
use stiction_design::LoopMode;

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
    let sc = &sr.scenario;
    let tr = &sr.structures[0].run.trace;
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
}
