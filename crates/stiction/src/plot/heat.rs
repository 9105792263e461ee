//! The figures of a sweep: per structure a heat map of the chosen metric over the first two
//! swept keys (each cell the worst value of its points, so that with more keys it is the worst
//! over the others), every structure on one colour scale; with one key, the metric against it,
//! one curve per structure.

use stiction_workbench::slug;
use stiction_workbench::sweep::{Finished, HeatAxis, HeatMap};

use super::canvas::{self, FrameSpec, LEGEND_PX, TICK_PX};
use super::ticks::{Axis, short};
use super::{Figure, XyPanel, xy_svg};

const W: u32 = 900;
const H: u32 = 620;

/// The colour ramp, light (small values) to dark (large, the worse): the project's own anchors,
/// in about even steps of lightness, so that the map also reads in grey scale.
const RAMP: [(f64, f64, f64); 5] = [
    (252.0, 238.0, 185.0),
    (250.0, 196.0, 118.0),
    (232.0, 124.0, 78.0),
    (180.0, 55.0, 78.0),
    (84.0, 24.0, 76.0),
];

/// Fill of a cell where the metric does not apply (or every point failed).
const NO_VALUE: &str = "#D4D4D4";

/// The ramp's colour at `t` in `[0, 1]`.
fn colour(t: f64) -> String {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (RAMP.len() - 1) as f64;
    let k = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - k as f64;
    let (a, b) = (RAMP[k], RAMP[k + 1]);
    let c = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    format!("#{:02X}{:02X}{:02X}", c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

/// The colour scale of |metric| shared by every structure: logarithmic when the values are
/// positive and span two decades or more, else linear.
struct Scale {
    axis: Axis,
}

impl Scale {
    fn of(heat: &HeatMap) -> Option<Scale> {
        let mut vals = Vec::new();
        for s in 0..heat.structures.len() {
            for iy in 0..ny(heat) {
                for ix in 0..heat.x.1.len() {
                    if let Some(v) = heat.cell(s, ix, iy).worst {
                        vals.push(v.abs());
                    }
                }
            }
        }
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if vals.is_empty() {
            return None;
        }
        let axis = if lo > 0.0 && hi / lo >= 100.0 {
            Axis::log(lo, hi)
        } else {
            Axis::linear(lo, hi, 6, true)
        };
        Some(Scale { axis })
    }

    /// Where `v` (a magnitude) sits on the scale, 0 to 1.
    fn t(&self, v: f64) -> f64 {
        let a = &self.axis;
        let c = a.coord(v).unwrap_or(a.lo);
        (c - a.lo) / (a.hi - a.lo)
    }
}

fn ny(heat: &HeatMap) -> usize {
    heat.y.as_ref().map_or(1, |y| y.1.len())
}

/// The outer edges of an axis.
fn span(a: &HeatAxis) -> (f64, f64) {
    (0..a.len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
        let (e0, e1) = a.edges(k);
        (lo.min(e0.min(e1)), hi.max(e0.max(e1)))
    })
}

/// Cell `k` of an axis in words (`drive.tm_error = 0.1`, `friction.static in [0.1, 0.15)`).
fn where_text(key: &str, a: &HeatAxis, k: usize) -> String {
    match a {
        HeatAxis::Values(v) => format!("{key} = {}", short(v[k])),
        HeatAxis::Bins { .. } => {
            let (e0, e1) = a.edges(k);
            format!("{key} in [{}, {})", short(e0), short(e1))
        }
    }
}

/// The centre of cell `k`.
fn centre(a: &HeatAxis, k: usize) -> f64 {
    match a {
        HeatAxis::Values(v) => v[k],
        HeatAxis::Bins { .. } => {
            let (e0, e1) = a.edges(k);
            0.5 * (e0 + e1)
        }
    }
}

/// What "does not apply" means for a metric, where it says something (` (no limit cycle)`).
fn not_applying(metric: &str) -> &'static str {
    match metric {
        m if m.starts_with("limit_cycle_") => " (no limit cycle)",
        m if m.starts_with("oscillation_") => " (no sustained oscillation)",
        "overshoot_percent" | "rise_time" | "settling_time" => " (no step)",
        "speed_ripple_rms" | "speed_ripple_pp" => " (no constant speed)",
        "flat_spot_duration" | "reversal_peak_error" => " (no reversal)",
        "load_peak_deviation" | "load_recovery_time" => " (no load step)",
        "torque_noise_rms" => " (the reference moves)",
        _ => "",
    }
}

/// The figures of a finished sweep (none for a sweep without points).
pub fn figures(fin: &Finished) -> Result<Vec<Figure>, String> {
    let h = &fin.header;
    let heat = &fin.heat;
    if fin
        .summaries
        .iter()
        .all(|s| s.counts.iter().sum::<usize>() == 0)
    {
        return Ok(Vec::new());
    }
    let unit = h.metric_unit.clone().unwrap_or_default();
    let keys = h.keys();
    let others = keys.get(2..).map(|k| k.join(", ")).unwrap_or_default();
    let Some((ykey, yaxis)) = &heat.y else {
        return one_key(fin, &unit).map(|f| vec![f]);
    };
    let (xkey, xaxis) = &heat.x;
    let scale = Scale::of(heat);
    let signed = matches!(h.metric.as_str(), "final_error" | "steady_state_error");
    let bar_name = if signed {
        format!("|{}|", h.metric)
    } else {
        h.metric.clone()
    };
    let mut out = Vec::new();
    for (s, name) in heat.structures.iter().enumerate() {
        let title = format!(
            "{}: {} of {name} over {xkey} and {ykey}",
            crate::report::labelled(&h.scenario),
            h.metric
        );
        let svg = canvas::figure(W, H, &title, |root, ov| {
            let area = root.clone().shrink((0, 50), (W - 150, H - 50 - 44));
            let (x0, x1) = span(xaxis);
            let (y0, y1) = span(yaxis);
            let x = Axis::linear(x0, x1, 8, false);
            let y = Axis::linear(y0, y1, 6, false);
            let (xd, yd) = (x.label(xkey, ""), y.label(ykey, ""));
            let f = ov.frame(&area, &FrameSpec::new("", x, y, xd, yd))?;
            for iy in 0..yaxis.len() {
                for ix in 0..xaxis.len() {
                    let c = heat.cell(s, ix, iy);
                    if c.rows == 0 {
                        continue;
                    }
                    let fill = match (c.worst, &scale) {
                        (Some(v), Some(sc)) => colour(sc.t(v.abs())),
                        _ => NO_VALUE.to_string(),
                    };
                    let value = c.worst.map_or("does not apply".into(), |v| {
                        format!("worst {} {}", short(v), unit)
                            .trim_end()
                            .to_string()
                    });
                    let failed = if c.not_ok > 0 {
                        format!(", {} not ok (points.csv says why)", c.not_ok)
                    } else {
                        String::new()
                    };
                    let tip = format!(
                        "{}, {}: {} ({} points{failed})",
                        where_text(xkey, xaxis, ix),
                        where_text(ykey, yaxis, iy),
                        value,
                        c.rows
                    );
                    let attrs = format!(
                        "data-structure=\"{}\" data-x=\"{}\" data-y=\"{}\" data-value=\"{}\" \
                         data-rows=\"{}\" data-not-ok=\"{}\"",
                        canvas::esc(name),
                        centre(xaxis, ix),
                        centre(yaxis, iy),
                        c.worst.map_or(String::new(), |v| v.to_string()),
                        c.rows,
                        c.not_ok
                    );
                    let (a0, a1) = xaxis.edges(ix);
                    let (b0, b1) = yaxis.edges(iy);
                    ov.cell(&f, (a0, b0), (a1, b1), &fill, &attrs, &tip);
                    if c.not_ok > 0
                        && let (Some(p), Some(q)) = (f.px(a0, b0), f.px(a1, b1))
                    {
                        let r = (0.25 * (p.0 - q.0).abs().min((p.1 - q.1).abs())).clamp(2.5, 8.0);
                        ov.cross(0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1), r);
                    }
                }
            }
            // The colour bar, shared by every structure's map.
            let (bx, top, bottom) = (f.rect.x1 + 34.0, f.rect.y0, f.rect.y1);
            let label = if unit.is_empty() {
                bar_name.clone()
            } else {
                format!("{bar_name} ({unit})")
            };
            ov.text(
                W as f64 - 10.0,
                top - 16.0,
                &label,
                LEGEND_PX,
                "end",
                "#222222",
            );
            match &scale {
                Some(sc) => {
                    let steps = 60;
                    let step_h = (bottom - top) / steps as f64;
                    for k in 0..steps {
                        let t = (k as f64 + 0.5) / steps as f64;
                        let y = bottom - (k + 1) as f64 * step_h;
                        ov.swatch(bx, y, 18.0, step_h + 0.6, &colour(t), "none");
                    }
                    let a = &sc.axis;
                    for (t, l) in a.ticks.iter().zip(&a.labels) {
                        let y = bottom - (t - a.lo) / (a.hi - a.lo) * (bottom - top);
                        ov.swatch(bx + 18.0, y, 5.0, 0.01, "none", "#444444");
                        ov.text(bx + 27.0, y, l, TICK_PX, "start", "#222222");
                    }
                    if !a.log && (a.exponent != 0 || a.offset != 0.0) {
                        ov.text(
                            bx - 6.0,
                            bottom + 20.0,
                            &a.label("", ""),
                            TICK_PX,
                            "start",
                            "#222222",
                        );
                    }
                }
                None => ov.text(bx, top + 10.0, "no values", TICK_PX, "start", "#222222"),
            }
            let mut note = format!(
                "Each cell: the worst {} of its points (largest |value|); grey: does not apply{}; \
                 \u{d7}: a point was invalid, impossible or failed.",
                h.metric,
                not_applying(&h.metric)
            );
            if !others.is_empty() {
                note.push_str(&format!(" Worst over {others}."));
            }
            let lines = super::time::wrap(&note, W as f64 - 40.0, LEGEND_PX, 2);
            for (k, l) in lines.iter().enumerate() {
                let y = H as f64 - 34.0 + k as f64 * canvas::ROW_H * 0.85;
                ov.text(20.0, y, l, LEGEND_PX, "start", "#444444");
            }
            Ok(())
        })?;
        out.push(Figure {
            file: format!("heatmap.{}.svg", slug(name)),
            caption: format!(
                "{} of {name} over {xkey} and {ykey}: each cell the worst of its points{}, on the \
                 colour scale of every structure; a cross marks a point that was invalid, \
                 impossible or failed.",
                h.metric,
                if others.is_empty() {
                    String::new()
                } else {
                    format!(" (over {others} too)")
                }
            ),
            svg,
        });
    }
    Ok(out)
}

/// A sweep over one key: the worst value per cell against the key, a curve per structure, and
/// the cells with a point that was not ok marked at the bottom.
fn one_key(fin: &Finished, unit: &str) -> Result<Figure, String> {
    let h = &fin.header;
    let heat = &fin.heat;
    let (key, axis) = &heat.x;
    let mut lines = Vec::new();
    let mut failed = Vec::new();
    for (s, name) in heat.structures.iter().enumerate() {
        let mut pts = Vec::new();
        for k in 0..axis.len() {
            let c = heat.cell(s, k, 0);
            // A cell where the metric does not apply breaks the curve (a non-finite value is not
            // drawn) instead of joining its neighbours across it.
            pts.push((centre(axis, k), c.worst.unwrap_or(f64::NAN)));
            if c.not_ok > 0 {
                failed.push(centre(axis, k));
            }
        }
        lines.push((name.clone(), pts));
    }
    let floor = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let floor = if floor.is_finite() { floor } else { 0.0 };
    let mut points = Vec::new();
    if !failed.is_empty() {
        failed.sort_by(f64::total_cmp);
        failed.dedup();
        points.push((
            "a point not ok (invalid, impossible or failed)".to_string(),
            failed.into_iter().map(|x| (x, floor)).collect(),
        ));
    }
    let y_label = if unit.is_empty() {
        h.metric.clone()
    } else {
        format!("{} ({unit})", h.metric)
    };
    let title = format!(
        "{}: {} over {key}",
        crate::report::labelled(&h.scenario),
        h.metric
    );
    let svg = xy_svg(
        &title,
        &[XyPanel {
            title: String::new(),
            x_label: key.clone(),
            y_label,
            lines,
            points,
        }],
    )?;
    Ok(Figure {
        file: "metric.svg".into(),
        caption: format!(
            "{} of every structure over {key} (the worst of the points in each cell); markers at \
             the bottom: a point that was invalid, impossible or failed.",
            h.metric
        ),
        svg,
    })
}

#[cfg(test)]
mod tests {
    use super::super::xml;
    use super::*;
    use stiction_workbench::input::Format;
    use stiction_workbench::sweep::{Output, Param, Shard, Spec, Sweep};

    const SRC: &str = "name = \"heat\"\nduration = 0.2\n[drive]\nsample_time = 0.002\n\
        [friction]\nstatic = 0.15\ncoulomb = 0.05\n[reference]\namplitude = 2e-5\n\
        [[structure]]\nname = \"A\"\nkind = \"standard\"\n\
        [[structure]]\nname = \"C\"\nkind = \"disturbance-observer\"\n";

    fn finished(params: &[&str]) -> Finished {
        let p = params.iter().map(|s| Param::parse(s).unwrap()).collect();
        let sw = Sweep::parse(
            Format::Toml,
            "t",
            SRC,
            None,
            Spec::new(p, None, None).unwrap(),
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mut out =
            Output::create(dir.path(), sw.header("iae", "").unwrap(), Shard::ALL).unwrap();
        sw.run(Shard::ALL, &|_| {}, &mut |rows| out.push(&rows))
            .unwrap();
        out.finish().unwrap()
    }

    #[test]
    fn a_heat_map_draws_every_cell_in_its_plot_area_with_its_worst_value() {
        // static 0.02 is below the Coulomb level: a row of invalid cells, crossed.
        let fin = finished(&["drive.tm_error=-0.3:0.3:4", "friction.static=0.02:0.2:3"]);
        let figs = figures(&fin).unwrap();
        assert_eq!(
            figs.iter().map(|f| f.file.as_str()).collect::<Vec<_>>(),
            ["heatmap.a.svg", "heatmap.c.svg"]
        );
        let scale = Scale::of(&fin.heat).unwrap();
        for (s, f) in figs.iter().enumerate() {
            let d = xml::parse(&f.svg).unwrap_or_else(|e| panic!("not well formed: {e}"));
            let all = d.all();
            let area = all.iter().find(|e| e.attr("class") == "plot-area").unwrap();
            let n = |e: &xml::Element, k: &str| e.attr(k).parse::<f64>().unwrap();
            let (ax0, ay0) = (n(area, "x"), n(area, "y"));
            let (ax1, ay1) = (ax0 + n(area, "width"), ay0 + n(area, "height"));
            let cells: Vec<_> = all.iter().filter(|e| e.attr("class") == "cell").collect();
            assert_eq!(cells.len(), 12);
            for c in &cells {
                let (x, y) = (n(c, "x"), n(c, "y"));
                assert!(
                    x >= ax0 - 0.6 && x + n(c, "width") <= ax1 + 0.6,
                    "inside in x"
                );
                assert!(
                    y >= ay0 - 0.6 && y + n(c, "height") <= ay1 + 0.6,
                    "inside in y"
                );
                assert_eq!(c.attr("data-structure"), fin.heat.structures[s]);
            }
            for iy in 0..3 {
                for ix in 0..4 {
                    let c = &cells[iy * 4 + ix];
                    let want = fin.heat.cell(s, ix, iy);
                    match want.worst {
                        Some(v) => {
                            assert_eq!(c.attr("data-value").parse::<f64>().unwrap(), v);
                            assert_eq!(c.attr("fill"), colour(scale.t(v.abs())));
                        }
                        None => assert_eq!(c.attr("fill"), NO_VALUE),
                    }
                }
            }
            let crosses = all.iter().filter(|e| e.attr("class") == "not-ok").count();
            assert_eq!(crosses, 4, "the four cells of static 0.02");
        }
    }

    #[test]
    fn one_key_draws_the_metric_against_it() {
        let fin = finished(&["drive.tm_error=-0.3:0.3:5"]);
        let figs = figures(&fin).unwrap();
        assert_eq!(figs.len(), 1);
        assert_eq!(figs[0].file, "metric.svg");
        let d = xml::parse(&figs[0].svg).unwrap();
        let curves = d
            .all()
            .into_iter()
            .filter(|e| e.attr("class") == "curve")
            .count();
        assert_eq!(curves, 2, "one curve per structure");
    }

    #[test]
    fn the_ramp_runs_from_light_to_dark() {
        let lum = |c: &str| {
            let v = |i: usize| u8::from_str_radix(&c[i..i + 2], 16).unwrap() as f64;
            0.2126 * v(1) + 0.7152 * v(3) + 0.0722 * v(5)
        };
        let l: Vec<f64> = (0..=20).map(|k| lum(&colour(k as f64 / 20.0))).collect();
        assert!(l.windows(2).all(|w| w[1] < w[0]), "{l:?}");
        assert_eq!(colour(-1.0), colour(0.0));
        assert_eq!(colour(f64::NAN), colour(0.0));
    }
}
