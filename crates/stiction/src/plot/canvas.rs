//! A figure: plotters draws the background, the axes, their ticks and labels and the titles;
//! the curves, markers, reference bands and legends are written as SVG elements of their own
//! over it, because plotters' SVG backend has neither dash patterns nor groups, and its integer
//! coordinates would round the pole map. Every such element carries a class (`plot-area`,
//! `curve`, `marker`, `pole`, `legend`) and the structure it belongs to, so that the tests can
//! check what a figure shows.

use std::fmt::Write as _;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::style::{Look, hex, marker_path};
use super::ticks::Axis;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the shipped DejaVu Sans as `sans-serif` (ab_glyph has no system fonts).
pub fn register() {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Text sizes in px as the browser renders them.
pub const TICK_PX: f64 = 14.0;
/// Axis descriptions.
pub const LABEL_PX: f64 = 14.0;
/// Panel titles.
pub const TITLE_PX: f64 = 15.0;
/// Figure titles.
pub const HEAD_PX: f64 = 18.0;
/// Legends and annotations.
pub const LEGEND_PX: f64 = 14.0;

/// A plotters font that renders at `px` (its SVG backend writes `size / 1.24`).
pub fn font(px: f64) -> FontDesc<'static> {
    ("sans-serif", px * 1.24).into_font()
}

/// Width of `text` at `px` (the shipped font's metrics; browsers' sans-serif is close).
pub fn text_width(text: &str, px: f64) -> f64 {
    register();
    font(px)
        .box_size(text)
        .map_or(0.6 * px * text.chars().count() as f64, |(w, _)| w as f64)
}

/// XML text escaping.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// An [`Axis`] as a plotters coordinate: its range, its ticks as the bold grid lines and its
/// minor positions as the light ones (plotters' own key points are not the axis' ticks).
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl Ticked {
    fn of(a: &Axis) -> Self {
        Self {
            lo: a.lo,
            hi: a.hi,
            ticks: a.ticks.clone(),
            minor: a.minor.clone(),
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + ((limit.1 - limit.0) as f64 * t + 1e-3).floor() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// A rectangle in px.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl Rect {
    /// Whether two rectangles overlap (touching edges do not).
    #[cfg(test)]
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
}

/// One panel's plot area and its axes: maps values to px.
#[derive(Clone, Debug)]
pub struct Frame {
    /// x axis.
    pub x: Axis,
    /// y axis.
    pub y: Axis,
    /// The plot area.
    pub rect: Rect,
    /// The clip path id of the plot area.
    clip: String,
}

impl Frame {
    /// The px position of a value pair (`None` where a log axis cannot show it).
    pub fn px(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let (cx, cy) = (self.x.coord(x)?, self.y.coord(y)?);
        let r = &self.rect;
        Some((
            r.x0 + (cx - self.x.lo) / (self.x.hi - self.x.lo) * (r.x1 - r.x0),
            r.y1 - (cy - self.y.lo) / (self.y.hi - self.y.lo) * (r.y1 - r.y0),
        ))
    }
}

/// What a panel's axes show.
pub struct FrameSpec<'a> {
    /// Caption above the plot area (none: no caption).
    pub title: &'a str,
    /// x axis.
    pub x: Axis,
    /// y axis.
    pub y: Axis,
    /// x axis description (empty: none).
    pub x_desc: String,
    /// y axis description (empty: none).
    pub y_desc: String,
    /// Tick labels on the x axis.
    pub x_labels: bool,
    /// Tick labels on the y axis.
    pub y_labels: bool,
    /// Space between the area's edge and the panel (top, right, bottom, left).
    pub margin: (u32, u32, u32, u32),
}

impl FrameSpec<'_> {
    /// A panel with both axes labelled.
    pub fn new(title: &str, x: Axis, y: Axis, x_desc: String, y_desc: String) -> FrameSpec<'_> {
        FrameSpec {
            title,
            x,
            y,
            x_desc,
            y_desc,
            x_labels: true,
            y_labels: true,
            margin: (6, 16, 4, 6),
        }
    }
}

/// The heights of the x label area and the width of the y label area of a panel (px).
pub fn label_areas(spec: &FrameSpec) -> (u32, u32) {
    let xh = match (spec.x_labels, spec.x_desc.is_empty()) {
        (true, false) => 48,
        (true, true) => 26,
        (false, _) => 4,
    };
    let ylabel_w = spec
        .y
        .labels
        .iter()
        .map(|l| text_width(l, TICK_PX))
        .fold(0.0, f64::max);
    let yw = if spec.y_labels {
        ylabel_w as u32 + 14 + if spec.y_desc.is_empty() { 0 } else { 24 }
    } else {
        4
    };
    (xh, yw)
}

/// The SVG elements written over plotters' drawing.
#[derive(Default)]
pub struct Overlay {
    prefix: String,
    defs: String,
    body: String,
    clips: usize,
}

/// Polylines as one SVG path (`M x,y L x,y ...` per run).
fn path_d(runs: &[Vec<(f64, f64)>]) -> String {
    let mut s = String::new();
    for r in runs.iter().filter(|r| r.len() > 1) {
        for (i, (x, y)) in r.iter().enumerate() {
            let _ = write!(s, "{}{x:.1},{y:.1}", if i == 0 { "M" } else { "L" });
        }
    }
    s
}

/// The stroke attributes of a look.
fn stroke(l: &Look) -> String {
    let mut s = format!(
        "stroke=\"{}\" stroke-width=\"{}\" stroke-linejoin=\"round\" stroke-linecap=\"butt\"",
        hex(l.colour),
        l.width
    );
    if !l.dash.is_empty() {
        let _ = write!(s, " stroke-dasharray=\"{}\"", l.dash);
    }
    s
}

impl Overlay {
    /// Draws a panel's axes with plotters and returns its frame; the plot area is outlined.
    pub fn frame(&mut self, area: &Area, spec: &FrameSpec) -> Result<Frame, String> {
        let e = |x: &dyn std::fmt::Debug| format!("plot: {x:?}");
        let (mt, mr, mb, ml) = spec.margin;
        let mut b = ChartBuilder::on(area);
        b.margin_top(mt)
            .margin_right(mr)
            .margin_bottom(mb)
            .margin_left(ml);
        if !spec.title.is_empty() {
            b.caption(spec.title, font(TITLE_PX));
        }
        let (xh, yw) = label_areas(spec);
        b.x_label_area_size(xh).y_label_area_size(yw);
        let (x, y) = (&spec.x, &spec.y);
        let mut chart = b
            .build_cartesian_2d(Ticked::of(x), Ticked::of(y))
            .map_err(|x| e(&x))?;
        let xf = |v: &f64| {
            if spec.x_labels {
                x.format(*v)
            } else {
                String::new()
            }
        };
        let yf = |v: &f64| {
            if spec.y_labels {
                y.format(*v)
            } else {
                String::new()
            }
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(LABEL_PX))
            .bold_line_style(RGBColor(0xD8, 0xD8, 0xD8))
            .light_line_style(RGBColor(0xEE, 0xEE, 0xEE))
            .axis_style(RGBColor(0x70, 0x70, 0x70))
            .x_label_offset(0)
            .set_all_tick_mark_size(4);
        if !spec.x_desc.is_empty() {
            mesh.x_desc(spec.x_desc.as_str());
        }
        if !spec.y_desc.is_empty() {
            mesh.y_desc(spec.y_desc.as_str());
        }
        mesh.draw().map_err(|x| e(&x))?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let rect = Rect {
            x0: xr.start as f64,
            y0: yr.start as f64,
            x1: (xr.end - 1) as f64,
            y1: (yr.end - 1) as f64,
        };
        self.clips += 1;
        let clip = format!("{}-c{}", self.prefix, self.clips);
        let _ = write!(
            self.defs,
            "<clipPath id=\"{clip}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
            rect.x0 - 1.0,
            rect.y0 - 1.0,
            rect.x1 - rect.x0 + 2.0,
            rect.y1 - rect.y0 + 2.0
        );
        let _ = writeln!(
            self.body,
            "<rect class=\"plot-area\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" \
             data-x=\"{} {}\" data-y=\"{} {}\" data-log=\"{} {}\" fill=\"none\" \
             stroke=\"#707070\" stroke-width=\"1\"/>",
            rect.x0,
            rect.y0,
            rect.x1 - rect.x0,
            rect.y1 - rect.y0,
            x.lo,
            x.hi,
            y.lo,
            y.hi,
            x.log,
            y.log
        );
        Ok(Frame {
            x: spec.x.clone(),
            y: spec.y.clone(),
            rect,
            clip,
        })
    }

    /// A curve through value pairs (split where a log axis cannot show a point), clipped to the
    /// plot area; `panel` and `name` say what it is (`name` also as its tooltip).
    pub fn curve(&mut self, f: &Frame, pts: &[(f64, f64)], l: &Look, panel: &str, name: &str) {
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for &(x, y) in pts {
            match f.px(x, y) {
                Some(p) => runs.last_mut().map_or((), |r| r.push(p)),
                None => runs.push(Vec::new()),
            }
        }
        let d = path_d(&runs);
        if d.is_empty() {
            return;
        }
        let _ = writeln!(
            self.body,
            "<path class=\"curve\" data-panel=\"{}\" data-structure=\"{}\" clip-path=\"url(#{})\" \
             fill=\"none\" {} d=\"{d}\"><title>{}</title></path>",
            esc(panel),
            esc(name),
            f.clip,
            stroke(l),
            esc(name)
        );
    }

    /// Markers of `look` at value pairs.
    pub fn markers(&mut self, f: &Frame, pts: &[(f64, f64)], l: &Look, r: f64, name: &str) {
        let shape = marker_path(l.marker, r);
        for &(x, y) in pts {
            if let Some((px, py)) = f.px(x, y) {
                self.marker_at(px, py, &shape, l, name, "marker");
            }
        }
    }

    fn marker_at(&mut self, px: f64, py: f64, shape: &str, l: &Look, name: &str, class: &str) {
        let _ = writeln!(
            self.body,
            "<path class=\"{class}\" data-structure=\"{}\" transform=\"translate({px:.2} {py:.2})\" \
             fill=\"{}\" stroke=\"#FFFFFF\" stroke-width=\"0.8\" d=\"{shape}\"/>",
            esc(name),
            hex(l.colour)
        );
    }

    /// A pole: a cross (the control engineer's pole symbol) in the structure's colour.
    pub fn pole(&mut self, f: &Frame, re: f64, im: f64, l: &Look, name: &str) {
        let Some((px, py)) = f.px(re, im) else { return };
        let _ = writeln!(
            self.body,
            "<path class=\"pole\" data-structure=\"{}\" transform=\"translate({px:.2} {py:.2})\" \
             fill=\"none\" stroke=\"{}\" stroke-width=\"2\" d=\"M-5,-5L5,5M-5,5L5,-5\"/>",
            esc(name),
            hex(l.colour)
        );
    }

    /// A target pole: an open circle.
    pub fn target_pole(&mut self, f: &Frame, re: f64, im: f64, name: &str) {
        let Some((px, py)) = f.px(re, im) else { return };
        let _ = writeln!(
            self.body,
            "<circle class=\"target\" data-structure=\"{}\" cx=\"{px:.2}\" cy=\"{py:.2}\" r=\"6\" \
             fill=\"none\" stroke=\"#000000\" stroke-width=\"1.2\"/>",
            esc(name)
        );
    }

    /// A straight line between two value pairs in a plain style (guides: limits, marks).
    pub fn guide(&mut self, f: &Frame, a: (f64, f64), b: (f64, f64), colour: &str, dash: &str) {
        self.guide_path(f, &[a, b], colour, dash);
    }

    /// A polyline through value pairs in a plain style (the unit circle, a damping contour).
    pub fn guide_path(&mut self, f: &Frame, pts: &[(f64, f64)], colour: &str, dash: &str) {
        let run: Vec<(f64, f64)> = pts.iter().filter_map(|p| f.px(p.0, p.1)).collect();
        let d = path_d(&[run]);
        if d.is_empty() {
            return;
        }
        let dash = if dash.is_empty() {
            String::new()
        } else {
            format!(" stroke-dasharray=\"{dash}\"")
        };
        let _ = writeln!(
            self.body,
            "<path class=\"guide\" clip-path=\"url(#{})\" fill=\"none\" stroke=\"{colour}\" \
             stroke-width=\"1.2\"{dash} d=\"{d}\"/>",
            f.clip
        );
    }

    /// A key symbol at px: the pole cross (`pole`) or the target circle (otherwise).
    pub fn key_symbol(&mut self, x: f64, y: f64, pole: bool) {
        let _ = if pole {
            writeln!(
                self.body,
                "<path class=\"key\" transform=\"translate({x:.1} {y:.1})\" fill=\"none\" \
                 stroke=\"#333333\" stroke-width=\"2\" d=\"M-5,-5L5,5M-5,5L5,-5\"/>"
            )
        } else {
            writeln!(
                self.body,
                "<circle class=\"key\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"none\" \
                 stroke=\"#000000\" stroke-width=\"1.2\"/>"
            )
        };
    }

    /// A shaded band between two y values over the whole x range.
    pub fn band(&mut self, f: &Frame, y0: f64, y1: f64) {
        let (Some(p), Some(q)) = (f.px(f.x.lo, y0), f.px(f.x.hi, y1)) else {
            return;
        };
        let (top, bottom) = (p.1.min(q.1), p.1.max(q.1));
        let _ = writeln!(
            self.body,
            "<rect class=\"band\" clip-path=\"url(#{})\" x=\"{:.1}\" y=\"{top:.1}\" \
             width=\"{:.1}\" height=\"{:.1}\" fill=\"#000000\" fill-opacity=\"0.10\"/>",
            f.clip,
            f.rect.x0,
            f.rect.x1 - f.rect.x0,
            bottom - top
        );
    }

    /// A filled rectangle between two value pairs, clipped to the plot area (a heat map's
    /// cell): `attrs` say what it shows (the tests read them), `title` is its tooltip.
    pub fn cell(
        &mut self,
        f: &Frame,
        a: (f64, f64),
        b: (f64, f64),
        fill: &str,
        attrs: &str,
        title: &str,
    ) {
        let (Some(p), Some(q)) = (f.px(a.0, a.1), f.px(b.0, b.1)) else {
            return;
        };
        let _ = writeln!(
            self.body,
            "<rect class=\"cell\" {attrs} clip-path=\"url(#{})\" x=\"{:.1}\" y=\"{:.1}\" \
             width=\"{:.1}\" height=\"{:.1}\" fill=\"{fill}\" stroke=\"#FFFFFF\" \
             stroke-width=\"0.5\"><title>{}</title></rect>",
            f.clip,
            p.0.min(q.0),
            p.1.min(q.1),
            (p.0 - q.0).abs(),
            (p.1 - q.1).abs(),
            esc(title)
        );
    }

    /// A cross of half-size `r` px centred at px (a heat-map cell with a point that was not
    /// ok).
    pub fn cross(&mut self, x: f64, y: f64, r: f64) {
        let _ = writeln!(
            self.body,
            "<path class=\"not-ok\" transform=\"translate({x:.1} {y:.1})\" fill=\"none\" \
             stroke=\"#222222\" stroke-width=\"1.4\" d=\"M{n:.1},{n:.1}L{r:.1},{r:.1}M{n:.1},{r:.1}L{r:.1},{n:.1}\"/>",
            n = -r
        );
    }

    /// A filled rectangle at px (a colour bar's step, a legend swatch).
    pub fn swatch(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: &str) {
        let _ = writeln!(
            self.body,
            "<rect class=\"swatch\" x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" \
             height=\"{h:.1}\" fill=\"{fill}\" stroke=\"{stroke}\" stroke-width=\"0.6\"/>"
        );
    }

    /// Text at px (`anchor`: start, middle or end), vertically centred on `y`.
    pub fn text(&mut self, x: f64, y: f64, s: &str, px: f64, anchor: &str, colour: &str) {
        let _ = writeln!(
            self.body,
            "<text x=\"{x:.1}\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"{px}\" \
             text-anchor=\"{anchor}\" fill=\"{colour}\">{}</text>",
            y + 0.36 * px,
            esc(s)
        );
    }

    /// A legend sample: a short line in `look` with its marker in the middle.
    fn sample(&mut self, x: f64, y: f64, l: &Look, name: &str, marker: bool) {
        let _ = writeln!(
            self.body,
            "<path class=\"sample\" data-structure=\"{}\" fill=\"none\" {} d=\"M{x:.1},{y:.1} \
             L{:.1},{y:.1}\"/>",
            esc(name),
            stroke(l),
            x + SAMPLE_W
        );
        if marker {
            let shape = marker_path(l.marker, 4.5);
            self.marker_at(x + SAMPLE_W / 2.0, y, &shape, l, name, "marker");
        }
    }

    /// A legend, entries flowing in rows within `width` from `(x, y)`: each a line sample (with
    /// its marker when `markers`) and its name. Returns its height.
    pub fn legend(&mut self, x: f64, y: f64, width: f64, entries: &[(String, Look, bool)]) -> f64 {
        let lay = legend_layout(width, entries);
        let _ = writeln!(
            self.body,
            "<g class=\"legend\" data-bbox=\"{x:.1} {y:.1} {:.1} {:.1}\">",
            lay.width, lay.height
        );
        for ((name, l, marker), (ex, ey)) in entries.iter().zip(&lay.at) {
            let cy = y + ey + ROW_H / 2.0;
            self.sample(x + ex, cy, l, name, *marker);
            self.text(
                x + ex + SAMPLE_W + 6.0,
                cy,
                name,
                LEGEND_PX,
                "start",
                "#222222",
            );
        }
        self.body.push_str("</g>\n");
        lay.height
    }

    /// A label with a line sample: the sample at the left of the first line, the text lines
    /// beside it (a small multiple's row or panel label). Returns its height.
    pub fn label_block(&mut self, x: f64, y: f64, lines: &[String], l: &Look, name: &str) -> f64 {
        let h = ROW_H * lines.len().max(1) as f64;
        let w = SAMPLE_W
            + 6.0
            + lines
                .iter()
                .map(|s| text_width(s, LEGEND_PX))
                .fold(0.0, f64::max);
        let _ = writeln!(
            self.body,
            "<g class=\"legend\" data-bbox=\"{x:.1} {y:.1} {w:.1} {h:.1}\">"
        );
        self.sample(x, y + ROW_H / 2.0, l, name, true);
        for (k, line) in lines.iter().enumerate() {
            self.text(
                x + SAMPLE_W + 6.0,
                y + ROW_H / 2.0 + ROW_H * k as f64,
                line,
                LEGEND_PX,
                "start",
                "#222222",
            );
        }
        self.body.push_str("</g>\n");
        h
    }

    /// The finished document: plotters' drawing with the overlay's definitions and elements.
    fn finish(&self, svg: &str) -> String {
        let end = svg.rfind("</svg>").unwrap_or(svg.len());
        let mut out = String::with_capacity(svg.len() + self.body.len() + self.defs.len() + 64);
        out.push_str(&svg[..end]);
        out.push_str("<defs>");
        out.push_str(&self.defs);
        out.push_str("</defs>\n");
        out.push_str(&self.body);
        out.push_str(&svg[end..]);
        out
    }
}

/// Legend sample length (px).
pub const SAMPLE_W: f64 = 34.0;
/// Legend row height (px).
pub const ROW_H: f64 = 22.0;

/// Where a legend's entries go.
pub struct LegendLayout {
    /// Offsets of each entry from the legend's corner.
    pub at: Vec<(f64, f64)>,
    /// Width used.
    pub width: f64,
    /// Height used.
    pub height: f64,
}

/// Entries flowing in rows within `width`.
pub fn legend_layout(width: f64, entries: &[(String, Look, bool)]) -> LegendLayout {
    let (mut cx, mut cy, mut used) = (0.0, 0.0, 0.0f64);
    let mut at = Vec::with_capacity(entries.len());
    for (name, _, _) in entries {
        let w = SAMPLE_W + 6.0 + text_width(name, LEGEND_PX) + 22.0;
        if cx > 0.0 && cx + w > width {
            cx = 0.0;
            cy += ROW_H;
        }
        at.push((cx, cy));
        cx += w;
        used = used.max(cx);
    }
    LegendLayout {
        at,
        width: used.min(width),
        height: if entries.is_empty() { 0.0 } else { cy + ROW_H },
    }
}

/// Draws a figure of `w` x `h` px with its title at the top left: `draw` gets the white root
/// area and the overlay. The overlay's element ids start with the title's slug, so that figures
/// inlined into one page do not share ids.
pub fn figure(
    w: u32,
    h: u32,
    title: &str,
    draw: impl FnOnce(&Area, &mut Overlay) -> Result<(), String>,
) -> Result<String, String> {
    register();
    let mut svg = String::new();
    let mut ov = Overlay {
        prefix: stiction_workbench::slug(title),
        ..Overlay::default()
    };
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| format!("plot: {x:?}"))?;
        root.draw(&Text::new(title.to_string(), (10, 8), font(HEAD_PX)))
            .map_err(|x| format!("plot: {x:?}"))?;
        draw(&root, &mut ov)?;
        root.present().map_err(|x| format!("plot: {x:?}"))?;
    }
    Ok(ov.finish(&svg))
}
