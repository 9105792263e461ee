//! The time responses of a scenario: the controlled variable with its reference, the error
//! `e = reference - output`, the torque reference, the friction torque and a zoom on the
//! controlled variable. Up to [`OVERLAY_MAX`] structures are overlaid (one legend above the
//! panels); more get one row each with shared axes (small multiples), which stays readable
//! with ten structures where ten overlaid stick-slip traces do not.

use stiction_design::LoopMode;
use stiction_sim::Trace;
use stiction_workbench::view::{self, ZoomOn, ZoomWindow};
use stiction_workbench::{Scenario, ScenarioResult, StructureResult};

use super::canvas::{self, FrameSpec, Overlay, Rect, TITLE_PX};
use super::style::{self, Look, REFERENCE, SECONDARY};
use super::ticks::Axis;

/// Overlays up to this many structures; more are drawn as small multiples.
pub const OVERLAY_MAX: usize = 4;

/// Min/max decimation to at most ~`2 * buckets` points, keeping every peak (what a pixel column
/// would show). Points `(t, v)` in time order, restricted to `[t0, t1]`.
pub fn decimate(t: &[f64], v: &[f64], t0: f64, t1: f64, buckets: usize) -> Vec<(f64, f64)> {
    let idx: Vec<usize> = (0..t.len().min(v.len()))
        .filter(|&k| t[k] >= t0 && t[k] <= t1)
        .collect();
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

/// The zoom window of a scenario from one structure's trace ([`ZoomWindow::of`]), with its
/// description.
pub fn zoom_of(sc: &Scenario, tr: &Trace) -> (f64, f64, String) {
    let w = ZoomWindow::of(sc, tr);
    let desc = match w.on {
        ZoomOn::Reversal { t } => format!("at the first reversal (t = {t:.3} s)"),
        ZoomOn::SteadyState => format!(
            "at the start of the steady-state window ({} s to {} s)",
            w.t0,
            super::ticks::short(w.t1)
        ),
    };
    (w.t0, w.t1, desc)
}

/// Runs up to this many samples are plotted from the full trace.
pub const PLOT_SAMPLES: usize = 40_000;

/// A long trace reduced to what the figures show, so that a finished run need not be kept whole
/// (the CSV is written from the full trace before): in each of [`PLOT_SAMPLES`]` / 4` buckets of
/// the run, and of the zoom window, the first sample and the samples where a plotted signal
/// (reference, position, speed, torque reference, friction, error) has its minimum or maximum
/// ([`view::push_extremes`]). The min/max decimation of the figures then finds the same peaks.
/// `None` for a short run.
pub fn reduce(sc: &Scenario, tr: &Trace) -> Option<Trace> {
    let n = tr.len();
    if n <= PLOT_SAMPLES {
        return None;
    }
    let buckets = PLOT_SAMPLES / 4;
    // The error reference - output is drawn too: its extremes are not those of its parts.
    let output = match sc.mode {
        LoopMode::Position => &tr.position,
        LoopMode::Speed => &tr.speed,
    };
    let error: Vec<f64> = tr
        .reference
        .iter()
        .zip(output)
        .map(|(r, y)| r - y)
        .collect();
    let series: [&[f64]; 6] = [
        &tr.reference,
        &tr.position,
        &tr.speed,
        &tr.torque_ref,
        &tr.friction,
        &error,
    ];
    let mut keep = Vec::with_capacity(4 * PLOT_SAMPLES);
    view::push_extremes(&series, 0, n, buckets, &mut keep);
    let zoom = ZoomWindow::of(sc, tr);
    let (lo, hi) = zoom.samples(tr);
    view::push_extremes(
        &[&tr.speed, &tr.position, &tr.reference],
        lo,
        hi,
        buckets,
        &mut keep,
    );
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

/// The lowest and highest value of point sets, padded by 3 % of the span.
pub fn range<'a>(sets: impl IntoIterator<Item = &'a [(f64, f64)]>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in sets {
        for &(_, v) in s {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = 0.03 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The signals of the figure.
#[derive(Clone, Copy, PartialEq)]
enum Signal {
    Output,
    Error,
    TorqueRef,
    Friction,
}

/// Names and units of the signals of a scenario.
struct Names {
    output: &'static str,
    output_symbol: &'static str,
    reference_symbol: &'static str,
    output_unit: String,
    torque_unit: String,
}

impl Names {
    fn of(sc: &Scenario) -> Self {
        let u = &sc.units;
        match sc.mode {
            LoopMode::Position => Names {
                output: "position",
                output_symbol: "a",
                reference_symbol: "aR",
                output_unit: u.position_unit().to_string(),
                torque_unit: u.torque_unit().to_string(),
            },
            LoopMode::Speed => Names {
                output: "speed",
                output_symbol: "w",
                reference_symbol: "wR",
                output_unit: u.speed_unit().to_string(),
                torque_unit: u.torque_unit().to_string(),
            },
        }
    }
}

fn signal(sc: &Scenario, tr: &Trace, s: Signal) -> Vec<f64> {
    let out = match sc.mode {
        LoopMode::Position => &tr.position,
        LoopMode::Speed => &tr.speed,
    };
    match s {
        Signal::Output => out.clone(),
        Signal::Error => tr.reference.iter().zip(out).map(|(r, y)| r - y).collect(),
        Signal::TorqueRef => tr.torque_ref.clone(),
        Signal::Friction => tr.friction.clone(),
    }
}

/// A time window and the decimated series of every structure in it.
struct Window {
    t0: f64,
    t1: f64,
    /// Per structure.
    series: Vec<Vec<(f64, f64)>>,
    reference: Vec<(f64, f64)>,
}

fn window(sr: &ScenarioResult, s: Signal, t0: f64, t1: f64, buckets: usize) -> Window {
    let sc = &sr.scenario;
    let series = sr
        .structures
        .iter()
        .map(|r| {
            let tr = &r.run.trace;
            decimate(&tr.t, &signal(sc, tr, s), t0, t1, buckets)
        })
        .collect();
    let tr0 = &sr.structures[0].run.trace;
    Window {
        t0,
        t1,
        series,
        reference: decimate(&tr0.t, &tr0.reference, t0, t1, buckets),
    }
}

/// Staggered marker positions along a curve: `count` per curve, shifted by the structure's
/// index so that markers of overlaid curves do not sit on each other.
fn marker_points(pts: &[(f64, f64)], t0: f64, t1: f64, i: usize, n: usize) -> Vec<(f64, f64)> {
    let count = 6;
    (0..count)
        .filter_map(|k| {
            let t = t0 + (t1 - t0) * (k as f64 + (i as f64 + 0.5) / n.max(1) as f64) / count as f64;
            let j = pts.partition_point(|p| p.0 < t);
            pts.get(j.min(pts.len().saturating_sub(1))).copied()
        })
        .collect()
}

/// The figure of one scenario, as an SVG document.
pub fn scenario_svg(sr: &ScenarioResult) -> Result<String, String> {
    if sr.structures.len() <= OVERLAY_MAX {
        overlay_svg(sr)
    } else {
        multiples_svg(sr)
    }
}

/// Width of every figure (the report's column, shown 1:1).
pub const WIDTH: u32 = 1080;

fn overlay_svg(sr: &ScenarioResult) -> Result<String, String> {
    let sc = &sr.scenario;
    let nm = Names::of(sc);
    let n = sr.structures.len();
    let (z0, z1, zdesc) = zoom_of(sc, &sr.structures[0].run.trace);
    let mut entries = vec![(
        format!("reference {}", nm.reference_symbol),
        REFERENCE,
        false,
    )];
    entries.extend(
        sr.structures
            .iter()
            .enumerate()
            .map(|(i, r)| (r.run.structure.clone(), style::look(i), true)),
    );
    let w = WIDTH as f64;
    let legend = canvas::legend_layout(w - 40.0, &entries);
    let top = 40.0 + legend.height + 6.0;
    let panel_h = 236.0;
    let h = (top + 5.0 * panel_h + 6.0) as u32;
    let (o, sy, ou) = (nm.output, nm.output_symbol, &nm.output_unit);
    let quantity = format!("{o} {sy}");
    let panels: [(String, Signal, bool, &str, &str); 5] = [
        (
            format!("{o} {sy} and reference {}", nm.reference_symbol),
            Signal::Output,
            false,
            &quantity,
            ou,
        ),
        (
            format!("error e = {} \u{2212} {sy}", nm.reference_symbol),
            Signal::Error,
            false,
            "error e",
            ou,
        ),
        (
            "torque reference m1R".into(),
            Signal::TorqueRef,
            false,
            "m1R",
            &nm.torque_unit,
        ),
        (
            "friction torque mf".into(),
            Signal::Friction,
            false,
            "mf",
            &nm.torque_unit,
        ),
        (
            format!("zoom: {o} {sy}, {zdesc}"),
            Signal::Output,
            true,
            &quantity,
            ou,
        ),
    ];
    canvas::figure(WIDTH, h, &crate::report::labelled(&sc.name), |root, ov| {
        ov.legend(20.0, 38.0, w - 40.0, &entries);
        for (k, (title, s, zoom, q, unit)) in panels.iter().enumerate() {
            let (t0, t1) = if *zoom { (z0, z1) } else { (0.0, sc.duration) };
            let win = window(sr, *s, t0, t1, 700);
            let with_ref = *s == Signal::Output;
            let mut sets: Vec<&[(f64, f64)]> = win.series.iter().map(Vec::as_slice).collect();
            if with_ref {
                sets.push(&win.reference);
            }
            let (lo, hi) = range(sets);
            let y = Axis::linear(lo, hi, 5, true);
            let x = Axis::linear(win.t0, win.t1, 8, false);
            let y_desc = y.label(q, unit);
            let area = root.clone().shrink(
                (0, (top + k as f64 * panel_h) as u32),
                (WIDTH, panel_h as u32),
            );
            let f = ov.frame(&area, &FrameSpec::new(title, x, y, "t (s)".into(), y_desc))?;
            let panel = panel_name(*s, *zoom);
            if with_ref {
                ov.curve(&f, &win.reference, &REFERENCE, panel, "reference");
            }
            for (i, (r, pts)) in sr.structures.iter().zip(&win.series).enumerate() {
                let l = style::look(i);
                ov.curve(&f, pts, &l, panel, &r.run.structure);
                ov.markers(
                    &f,
                    &marker_points(pts, win.t0, win.t1, i, n),
                    &l,
                    4.0,
                    &r.run.structure,
                );
            }
        }
        Ok(())
    })
}

/// The zoom's description without its times (the axis shows them).
fn zoom_short(desc: &str) -> String {
    let d = desc.split(" (").next().unwrap_or(desc);
    d.replace("at the start of the steady-state window", "steady state")
}

fn panel_name(s: Signal, zoom: bool) -> &'static str {
    match (s, zoom) {
        (Signal::Output, false) => "output",
        (Signal::Output, true) => "zoom",
        (Signal::Error, _) => "error",
        (Signal::TorqueRef, _) => "torque",
        (Signal::Friction, _) => "friction",
    }
}

/// `s` in lines no wider than `width` px at `px`: broken at `\n`, else between words or after
/// a `/` or `-` (at most `max` lines, the last one cut with an ellipsis).
pub fn wrap(s: &str, width: f64, px: f64, max: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for para in s.split('\n') {
        // Pieces that may end a line: words with their space, and parts ending in / or -.
        let mut pieces: Vec<String> = Vec::new();
        let mut cur = String::new();
        for ch in para.chars() {
            cur.push(ch);
            if matches!(ch, ' ' | '/' | '-') {
                pieces.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            pieces.push(cur);
        }
        let mut line = String::new();
        for p in pieces {
            let next = format!("{line}{p}");
            if !line.is_empty() && canvas::text_width(next.trim_end(), px) > width {
                lines.push(line.trim_end().to_string());
                line = p;
            } else {
                line = next;
            }
        }
        lines.push(line.trim_end().to_string());
    }
    if lines.len() > max {
        lines.truncate(max);
        if let Some(l) = lines.last_mut() {
            l.push('\u{2026}');
        }
    }
    for l in &mut lines {
        while canvas::text_width(l, px) > width && l.chars().count() > 2 {
            let mut c: Vec<char> = l.chars().collect();
            c.truncate(c.len() - 2);
            *l = c.into_iter().collect::<String>() + "\u{2026}";
        }
    }
    lines
}

/// Label of a small multiple: the structure's line sample and its name, wrapped into `width`,
/// vertically centred in `[y0, y1]`.
pub fn row_label(ov: &mut Overlay, r: Rect, name: &str, l: &Look) {
    let text_w = r.x1 - r.x0 - canvas::SAMPLE_W - 6.0;
    let max = (((r.y1 - r.y0) / canvas::ROW_H).floor() as usize).max(1);
    let lines = wrap(name, text_w, canvas::LEGEND_PX, max);
    let h = canvas::ROW_H * lines.len() as f64;
    let y = 0.5 * (r.y0 + r.y1 - h);
    ov.label_block(r.x0, y, &lines, l, name);
}

fn multiples_svg(sr: &ScenarioResult) -> Result<String, String> {
    let sc = &sr.scenario;
    let nm = Names::of(sc);
    let n = sr.structures.len();
    let (z0, z1, zdesc) = zoom_of(sc, &sr.structures[0].run.trace);
    let (o, sy, ou) = (nm.output, nm.output_symbol, nm.output_unit.as_str());
    let tu = nm.torque_unit.as_str();
    let buckets = 260;
    let full = |s| window(sr, s, 0.0, sc.duration, buckets);
    let out = full(Signal::Output);
    let err = full(Signal::Error);
    let trq = full(Signal::TorqueRef);
    let fric = full(Signal::Friction);
    let zoom = window(sr, Signal::Output, z0, z1, buckets);
    let axis = |sets: Vec<&[(f64, f64)]>| {
        let (lo, hi) = range(sets);
        Axis::linear(lo, hi, 3, true)
    };
    let with_ref = |w: &Window| -> Vec<Vec<(f64, f64)>> {
        let mut v = w.series.clone();
        v.push(w.reference.clone());
        v
    };
    let y_out = axis(with_ref(&out).iter().map(Vec::as_slice).collect());
    let y_err = axis(err.series.iter().map(Vec::as_slice).collect());
    let y_trq = axis(
        trq.series
            .iter()
            .chain(&fric.series)
            .map(Vec::as_slice)
            .collect(),
    );
    let y_zoom = axis(with_ref(&zoom).iter().map(Vec::as_slice).collect());
    let columns: [(String, &Axis, &str); 4] = [
        (format!("{o} {}", y_out.label(sy, ou)), &y_out, "output"),
        (
            format!(
                "error {}",
                y_err.label(&format!("e = {} \u{2212} {sy}", nm.reference_symbol), ou)
            ),
            &y_err,
            "error",
        ),
        (
            format!("torque {}", y_trq.label("m1R, mf", tu)),
            &y_trq,
            "torque",
        ),
        (
            format!("zoom, {}:\n{}", zoom_short(&zdesc), y_zoom.label(sy, ou)),
            &y_zoom,
            "zoom",
        ),
    ];
    let w = WIDTH as f64;
    let key = vec![
        (
            format!("reference {}", nm.reference_symbol),
            REFERENCE,
            false,
        ),
        (
            "friction torque mf (torque column)".to_string(),
            SECONDARY,
            false,
        ),
    ];
    let label_w = 176.0;
    let col_w = (w - label_w - 8.0) / 4.0;
    let top = 40.0 + canvas::ROW_H + 8.0 + 3.0 * (TITLE_PX + 3.0) + 8.0;
    let row_h = 100.0;
    let bottom = 52.0;
    let h = (top + n as f64 * row_h + bottom) as u32;
    let title = format!(
        "{}: one row per structure, shared axes",
        crate::report::labelled(&sc.name)
    );
    canvas::figure(WIDTH, h, &title, |root, ov| {
        ov.legend(20.0, 38.0, w - 40.0, &key);
        for (c, (title, _, _)) in columns.iter().enumerate() {
            let x = label_w + c as f64 * col_w + 0.5 * col_w;
            let lines = wrap(title, col_w - 12.0, TITLE_PX, 3);
            for (k, line) in lines.iter().enumerate() {
                ov.text(
                    x,
                    40.0 + canvas::ROW_H + 14.0 + k as f64 * (TITLE_PX + 3.0),
                    line,
                    TITLE_PX,
                    "middle",
                    "#000000",
                );
            }
        }
        for (i, r) in sr.structures.iter().enumerate() {
            let l = style::look(i);
            let last = i + 1 == n;
            let y0 = top + i as f64 * row_h;
            let hh = row_h + if last { bottom } else { 0.0 };
            row_label(
                ov,
                Rect {
                    x0: 8.0,
                    y0,
                    x1: label_w - 6.0,
                    y1: y0 + row_h,
                },
                &r.run.structure,
                &l,
            );
            for (c, (_, y, panel)) in columns.iter().enumerate() {
                let (t0, t1) = if c == 3 { (z0, z1) } else { (0.0, sc.duration) };
                let x = Axis::linear(t0, t1, if c == 3 { 3 } else { 4 }, false);
                let area = root.clone().shrink(
                    ((label_w + c as f64 * col_w) as u32, y0 as u32),
                    (col_w as u32, hh as u32),
                );
                let mut spec = FrameSpec::new(
                    "",
                    x,
                    (*y).clone(),
                    if last { "t (s)".into() } else { String::new() },
                    String::new(),
                );
                spec.x_labels = last;
                spec.margin = (6, 10, 2, 2);
                let f = ov.frame(&area, &spec)?;
                let name = &r.run.structure;
                match c {
                    0 => {
                        ov.curve(&f, &out.reference, &REFERENCE, panel, "reference");
                        ov.curve(&f, &out.series[i], &l, panel, name);
                    }
                    1 => ov.curve(&f, &err.series[i], &l, panel, name),
                    2 => {
                        ov.curve(&f, &fric.series[i], &SECONDARY, "friction", name);
                        ov.curve(&f, &trq.series[i], &l, panel, name);
                    }
                    _ => {
                        ov.curve(&f, &zoom.reference, &REFERENCE, panel, "reference");
                        ov.curve(&f, &zoom.series[i], &l, panel, name);
                    }
                }
            }
        }
        Ok(())
    })
}
