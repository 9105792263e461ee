//! SVG figures (plotters and SVG elements of their own, see `canvas`): per scenario the time
//! responses (`time`), the views of each structure's exact discrete loop (`design`: pole map,
//! dynamic stiffness, step response) and the friction curve of the model (`friction`); and the
//! panels of the lab figures ([`xy_svg`]).

mod canvas;
mod design;
mod friction;
pub mod heat;
mod style;
mod ticks;
mod time;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod xml;

use stiction_workbench::{ScenarioResult, slug};

use canvas::FrameSpec;
use ticks::Axis;
pub use time::keep_for_plot;
use time::{WIDTH, decimate, range};

/// One figure file of a scenario.
pub struct Figure {
    /// File name, next to the report.
    pub file: String,
    /// What it shows, one sentence.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

/// Every figure of a scenario: the time responses first (`<slug>.svg`), then the pole map,
/// the dynamic stiffness, the step response and the friction curve (`<slug>.poles.svg`, ...; a
/// slug has no dot, so no two scenarios' files clash).
pub fn figures(sr: &ScenarioResult) -> Result<Vec<Figure>, String> {
    let s = slug(&sr.scenario.name);
    let name = crate::report::labelled(&sr.scenario.name);
    let loops = design::loops(sr);
    let fig = |kind: &str, caption: String, svg: String| Figure {
        file: if kind.is_empty() {
            format!("{s}.svg")
        } else {
            format!("{s}.{kind}.svg")
        },
        caption,
        svg,
    };
    let time_caption = if sr.structures.len() > time::OVERLAY_MAX {
        "Time responses, one row per structure with shared axes: the controlled variable with its \
         reference, the error, the torque reference with the friction torque, and a zoom."
    } else {
        "Time responses: the controlled variable with its reference, the error, the torque \
         reference, the friction torque, and a zoom on the controlled variable."
    };
    Ok(vec![
        fig("", time_caption.into(), time::scenario_svg(sr)?),
        fig(
            "poles",
            "Poles of each structure's exact discrete loop (crosses) and the damping-optimum \
             target poles (circles) in the z-plane."
                .into(),
            design::poles_svg(
                &format!("{name}: poles of the exact discrete loops"),
                &loops,
            )?,
        ),
        fig(
            "stiffness",
            "Dynamic stiffness: load torque per position deviation of each exact loop over \
             frequency."
                .into(),
            design::stiffness_svg(&format!("{name}: dynamic stiffness"), sr, &loops)?,
        ),
        fig(
            "step",
            "Unit step response of each exact loop without friction, with its overshoot and 2 % \
             settling time."
                .into(),
            design::step_svg(
                &format!("{name}: step response of the exact loops"),
                sr,
                &loops,
            )?,
        ),
        fig(
            "friction",
            "The friction model of the scenario: friction torque against speed in both \
             directions."
                .into(),
            friction::friction_svg(&format!("{name}: friction curve"), sr)?,
        ),
    ])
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
    /// Named point sets (drawn as markers).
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
fn x_span(sets: &[&[(f64, f64)]]) -> (f64, f64) {
    let (lo, hi) = sets
        .iter()
        .copied()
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

/// Splits an axis description `name (unit)` into its parts (no unit: empty).
fn split_label(s: &str) -> (String, String) {
    match (s.rfind(" ("), s.ends_with(')')) {
        (Some(i), true) => (s[..i].to_string(), s[i + 2..s.len() - 1].to_string()),
        _ => (s.to_string(), String::new()),
    }
}

/// A figure of stacked [`XyPanel`]s, each with its legend above it, as an SVG document.
pub fn xy_svg(title: &str, panels: &[XyPanel]) -> Result<String, String> {
    let w = WIDTH as f64;
    let entries: Vec<Vec<(String, style::Look, bool)>> = panels
        .iter()
        .map(|p| {
            let mut e: Vec<(String, style::Look, bool)> = p
                .lines
                .iter()
                .enumerate()
                .map(|(i, (n, _))| (n.clone(), style::look(i), false))
                .collect();
            e.extend(p.points.iter().enumerate().map(|(i, (n, _))| {
                let mut l = style::look(p.lines.len() + i);
                l.dash = "1 100";
                (n.clone(), l, true)
            }));
            e
        })
        .collect();
    let panel_h = 300.0;
    let heights: Vec<f64> = entries
        .iter()
        .map(|e| canvas::legend_layout(w - 40.0, e).height + 4.0 + panel_h)
        .collect();
    let h = 42.0 + heights.iter().sum::<f64>() + 8.0;
    canvas::figure(WIDTH, h as u32, title, |root, ov| {
        let mut y0 = 42.0;
        for ((p, e), hh) in panels.iter().zip(&entries).zip(&heights) {
            let lh = ov.legend(20.0, y0, w - 40.0, e);
            let sets: Vec<&[(f64, f64)]> = p
                .lines
                .iter()
                .chain(&p.points)
                .map(|(_, s)| s.as_slice())
                .collect();
            let (x0, x1) = x_span(&sets);
            let (lo, hi) = range(sets);
            let x = Axis::linear(x0, x1, 8, false);
            let y = Axis::linear(lo, hi, 5, true);
            let (xq, xu) = split_label(&p.x_label);
            let (yq, yu) = split_label(&p.y_label);
            let (xd, yd) = (x.label(&xq, &xu), y.label(&yq, &yu));
            let area = root
                .clone()
                .shrink((0, (y0 + lh + 4.0) as u32), (WIDTH, panel_h as u32));
            let f = ov.frame(&area, &FrameSpec::new(&p.title, x, y, xd, yd))?;
            for (i, (name, pts)) in p.lines.iter().enumerate() {
                ov.curve(&f, pts, &style::look(i), &p.title, name);
            }
            for (i, (name, pts)) in p.points.iter().enumerate() {
                let l = style::look(p.lines.len() + i);
                ov.markers(&f, pts, &l, 3.5, name);
            }
            y0 += hh;
        }
        Ok(())
    })
}
