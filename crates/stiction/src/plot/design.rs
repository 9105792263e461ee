//! The views of each structure's exact discrete loop (friction off, no torque limit): the
//! z-plane pole map beside the damping-optimum target, the dynamic stiffness from the load
//! torque to the position, and the unit step response with its overshoot and 2 % settling time.
//!
//! Structures whose loops are the same (the methods beyond the paper act outside the designed
//! linear loop: a structure with friction feedforward has the loop of the structure it is added
//! to) are drawn once, named together.

use stiction_design::{Analysis, LoopMode};
use stiction_workbench::ScenarioResult;

use super::canvas::{self, Frame, FrameSpec, LEGEND_PX, Overlay, TITLE_PX, label_areas};
use super::style::{self, CONTEXT, Look, SECONDARY};
use super::ticks::{Axis, sig2};
use super::time::{OVERLAY_MAX, WIDTH, range, row_label, wrap};

/// A curve and its marked points.
type Marked = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// One distinct exact loop and the structures that have it.
pub struct Loop {
    /// The structures' names, in file order.
    pub names: Vec<String>,
    /// The look of the first of them.
    pub look: Look,
    /// Its analysis.
    pub analysis: Analysis,
    /// Its damping-optimum target poles in the z-plane, `z = exp(s T)`, as `(re, im)`.
    pub target: Vec<(f64, f64)>,
    /// The acceptance limit of its damping.
    pub min_damping: f64,
}

impl Loop {
    /// The label: the first name, and how many more share the loop.
    pub fn label(&self) -> String {
        match self.names.len() {
            1 => self.names[0].clone(),
            n => format!("{} (+{} with this loop)", self.names[0], n - 1),
        }
    }

    /// Every name, as the `data-structure` of its elements.
    pub fn key(&self) -> String {
        self.names.join("|")
    }
}

/// The distinct loops of a scenario's structures (a structure whose analysis failed is left
/// out: it was not simulated either).
pub fn loops(sr: &ScenarioResult) -> Vec<Loop> {
    let mut out: Vec<Loop> = Vec::new();
    for (i, r) in sr.structures.iter().enumerate() {
        let Ok(a) = stiction_design::analyze(&r.run.design) else {
            continue;
        };
        if let Some(l) = out
            .iter_mut()
            .find(|l| l.analysis.closed_loop == a.closed_loop && l.analysis.target == a.target)
        {
            l.names.push(r.run.structure.clone());
            continue;
        }
        let t = r.run.design.request.drive.sample_time;
        let target = if a.target.len() > 1 {
            stiction_design::linalg::roots(&a.target)
                .map(|s| s.iter().map(|p| exp(p.re * t, p.im * t)).collect())
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        out.push(Loop {
            names: vec![r.run.structure.clone()],
            look: style::look(i),
            min_damping: a.check.min_damping,
            analysis: a,
            target,
        });
    }
    out
}

/// `exp(re + j im)` as `(re, im)`.
fn exp(re: f64, im: f64) -> (f64, f64) {
    let m = re.exp();
    (m * im.cos(), m * im.sin())
}

/// The note under a design figure naming the structures that share a loop.
fn shared_note(loops: &[Loop]) -> Vec<String> {
    loops
        .iter()
        .filter(|l| l.names.len() > 1)
        .map(|l| format!("one loop: {}", l.names.join(", ")))
        .collect()
}

/// Writes the notes at the bottom of a figure from `y` (the first line from `x0`, room for a
/// key before it); returns the height used.
fn notes(ov: &mut Overlay, x0: f64, y: f64, lines: &[String]) -> f64 {
    let mut k = 0;
    for l in lines {
        for line in wrap(l, WIDTH as f64 - 40.0 - (x0 - 20.0), LEGEND_PX - 1.0, 4) {
            let x = if k == 0 { x0 } else { 20.0 };
            ov.text(
                x,
                y + 10.0 + 19.0 * k as f64,
                &line,
                LEGEND_PX - 1.0,
                "start",
                "#444444",
            );
            k += 1;
        }
    }
    19.0 * k as f64
}

fn note_lines(lines: &[String]) -> usize {
    lines
        .iter()
        .map(|l| wrap(l, WIDTH as f64 - 40.0, LEGEND_PX - 1.0, 4).len())
        .sum()
}

/// The damping contour `zeta` in the upper z half-plane: `z = exp(wn T (-zeta + j sqrt(1 -
/// zeta^2)))` up to the angle pi.
fn damping_contour(zeta: f64) -> Vec<(f64, f64)> {
    let q = (1.0 - zeta * zeta).max(1e-12).sqrt();
    let end = std::f64::consts::PI / q;
    (0..=120)
        .map(|k| {
            let x = end * k as f64 / 120.0;
            exp(-zeta * x, q * x)
        })
        .collect()
}

/// The pole map: one square z-plane per distinct loop, its exact discrete poles (crosses in the
/// structure's colour) over the damping-optimum target poles (open circles), the unit circle
/// and the acceptance contour of the damping.
pub fn poles_svg(title: &str, loops: &[Loop]) -> Result<String, String> {
    let n = loops.len().max(1);
    let cols = n.clamp(1, 4);
    let rows = n.div_ceil(cols);
    let w = WIDTH as f64;
    let cell_w = ((w - 20.0) / cols as f64).min(330.0);
    let axis = || Axis::fixed(-1.1, 1.1, &[-1.0, -0.5, 0.0, 0.5, 1.0], 1);
    let probe = FrameSpec::new("", axis(), axis(), "Re z".into(), "Im z".into());
    let (xh, yw) = label_areas(&probe);
    let (mt, mr, mb, ml) = probe.margin;
    let plot = cell_w - (yw + mr + ml) as f64;
    let title_h = 3.0 * (TITLE_PX + 4.0) + 4.0;
    let cell_h = title_h + plot + (xh + mt + mb) as f64;
    let zeta = loops.first().map_or(0.3, |l| l.min_damping);
    let mut lines = vec![format!(
        "exact discrete poles; target poles z = exp(sT) of the damping-optimum \
         polynomial; the unit circle; dotted: damping \u{3b6} = {zeta} (poles |z| \u{2265} 0.2 must \
         lie inside it)"
    )];
    lines.extend(shared_note(loops));
    let top = 42.0;
    let h = top + rows as f64 * cell_h + 12.0 + 19.0 * note_lines(&lines) as f64 + 8.0;
    canvas::figure(WIDTH, h as u32, title, |root, ov| {
        for (k, l) in loops.iter().enumerate() {
            let (r, c) = (k / cols, k % cols);
            let x0 = 10.0 + c as f64 * cell_w;
            let y0 = top + r as f64 * cell_h;
            let chk = &l.analysis.check;
            let mut names = wrap(&l.label(), cell_w - 20.0, TITLE_PX, 2);
            if names.len() < 2 {
                names.insert(0, String::new());
            }
            names.push(format!(
                "max |z| {:.3}, least \u{3b6} {:.2}",
                chk.max_pole_magnitude, chk.least_damping
            ));
            for (j, line) in names.iter().enumerate() {
                let last = j + 1 == names.len();
                ov.text(
                    x0 + yw as f64 + 0.5 * plot,
                    y0 + 8.0 + j as f64 * (TITLE_PX + 4.0),
                    line,
                    if last { LEGEND_PX - 1.0 } else { TITLE_PX },
                    "middle",
                    if last { "#444444" } else { "#000000" },
                );
            }
            let area = root.clone().shrink(
                (x0 as u32, (y0 + title_h) as u32),
                (cell_w as u32, (cell_h - title_h) as u32),
            );
            let f = ov.frame(
                &area,
                &FrameSpec::new("", axis(), axis(), "Re z".into(), "Im z".into()),
            )?;
            let circle: Vec<(f64, f64)> = (0..=180)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 180.0;
                    (a.cos(), a.sin())
                })
                .collect();
            ov.guide_path(&f, &circle, "#404040", "");
            let upper = damping_contour(zeta);
            let lower: Vec<(f64, f64)> = upper.iter().map(|&(x, y)| (x, -y)).collect();
            ov.guide_path(&f, &upper, "#808080", "2 3");
            ov.guide_path(&f, &lower, "#808080", "2 3");
            ov.guide(&f, (-1.1, 0.0), (1.1, 0.0), "#B0B0B0", "");
            ov.guide(&f, (0.0, -1.1), (0.0, 1.1), "#B0B0B0", "");
            for &(re, im) in &l.target {
                ov.target_pole(&f, re, im, &l.key());
            }
            for p in &l.analysis.check.poles {
                ov.pole(&f, p.re, p.im, &l.look, &l.key());
            }
        }
        let y = top + rows as f64 * cell_h + 6.0;
        ov.key_symbol(26.0, y + 10.0, true);
        ov.key_symbol(46.0, y + 10.0, false);
        notes(ov, 62.0, y, &lines);
        Ok(())
    })
}

/// Shared-axes panels of one curve per loop, overlaid up to [`OVERLAY_MAX`] loops (one legend
/// above), else one small panel per loop (four to a row) with the others faint behind it.
struct Curves<'a> {
    title: &'a str,
    x: Axis,
    y: Axis,
    x_desc: String,
    y_desc: String,
    panel: &'static str,
    /// Per loop: the curve and its marked points.
    curves: Vec<Marked>,
    /// Per loop: a thin secondary curve (none: empty) and what it is.
    secondary: Vec<Vec<(f64, f64)>>,
    secondary_name: &'a str,
    /// Per loop: its label in the legend or panel title.
    labels: Vec<String>,
    /// Drawn under the curves of every panel.
    decor: &'a dyn Fn(&mut Overlay, &Frame),
    /// Drawn over the curves of one loop (marks of its figures).
    marks: &'a dyn Fn(&mut Overlay, &Frame, usize),
    notes: Vec<String>,
}

fn curves_svg(loops: &[Loop], c: &Curves) -> Result<String, String> {
    let w = WIDTH as f64;
    let n = loops.len();
    let top = 42.0;
    let has_secondary = c.secondary.iter().any(|s| !s.is_empty());
    if n <= OVERLAY_MAX {
        let mut entries: Vec<(String, Look, bool)> = loops
            .iter()
            .zip(&c.labels)
            .map(|(l, s)| (s.replace('\n', ": "), l.look, true))
            .collect();
        if has_secondary {
            entries.push((c.secondary_name.to_string(), SECONDARY, false));
        }
        let legend = canvas::legend_layout(w - 40.0, &entries);
        let panel_h = 380.0;
        let y0 = top + legend.height + 6.0;
        let h = y0 + panel_h + 19.0 * note_lines(&c.notes) as f64 + 12.0;
        return canvas::figure(WIDTH, h as u32, c.title, |root, ov| {
            ov.legend(20.0, top - 2.0, w - 40.0, &entries);
            let area = root.clone().shrink((0, y0 as u32), (WIDTH, panel_h as u32));
            let f = ov.frame(
                &area,
                &FrameSpec::new(
                    "",
                    c.x.clone(),
                    c.y.clone(),
                    c.x_desc.clone(),
                    c.y_desc.clone(),
                ),
            )?;
            (c.decor)(ov, &f);
            for (k, l) in loops.iter().enumerate() {
                if !c.secondary[k].is_empty() {
                    ov.curve(&f, &c.secondary[k], &SECONDARY, "secondary", &l.key());
                }
            }
            for (k, l) in loops.iter().enumerate() {
                ov.curve(&f, &c.curves[k].0, &l.look, c.panel, &l.key());
                ov.markers(&f, &c.curves[k].1, &l.look, 4.5, &l.key());
                (c.marks)(ov, &f, k);
            }
            notes(ov, 20.0, y0 + panel_h, &c.notes);
            Ok(())
        });
    }
    let cols = 4;
    let rows = n.div_ceil(cols);
    let cell_w = (w - 20.0) / cols as f64;
    let title_h = 2.0 * canvas::ROW_H + 6.0;
    let cell_h = title_h + 190.0;
    let key: Vec<(String, Look, bool)> = if has_secondary {
        vec![
            (c.secondary_name.to_string(), SECONDARY, false),
            ("the other loops".to_string(), CONTEXT, false),
        ]
    } else {
        vec![("the other loops".to_string(), CONTEXT, false)]
    };
    let legend_h = canvas::ROW_H + 6.0;
    let bottom = 52.0;
    let h =
        top + legend_h + rows as f64 * cell_h + bottom + 19.0 * note_lines(&c.notes) as f64 + 8.0;
    canvas::figure(WIDTH, h as u32, c.title, |root, ov| {
        ov.legend(20.0, top - 2.0, w - 40.0, &key);
        for (k, l) in loops.iter().enumerate() {
            let (r, col) = (k / cols, k % cols);
            let last_row = r + 1 == rows || k + cols >= n;
            let x0 = 10.0 + col as f64 * cell_w;
            let y0 = top + legend_h + r as f64 * cell_h;
            row_label(
                ov,
                canvas::Rect {
                    x0: x0 + 6.0,
                    y0,
                    x1: x0 + cell_w - 6.0,
                    y1: y0 + title_h - 2.0,
                },
                &c.labels[k],
                &l.look,
            );
            let hh = cell_h - title_h + if last_row { bottom } else { 0.0 };
            let area = root.clone().shrink(
                (x0 as u32, (y0 + title_h) as u32),
                (cell_w as u32, hh as u32),
            );
            let mut spec = FrameSpec::new(
                "",
                c.x.clone(),
                c.y.clone(),
                if last_row {
                    c.x_desc.clone()
                } else {
                    String::new()
                },
                if col == 0 {
                    c.y_desc.clone()
                } else {
                    String::new()
                },
            );
            spec.x_labels = last_row;
            spec.margin = (4, 10, 2, 2);
            let f = ov.frame(&area, &spec)?;
            (c.decor)(ov, &f);
            for (j, other) in loops.iter().enumerate() {
                if j != k {
                    ov.curve(&f, &c.curves[j].0, &CONTEXT, "context", &other.key());
                }
            }
            if !c.secondary[k].is_empty() {
                ov.curve(&f, &c.secondary[k], &SECONDARY, "secondary", &l.key());
            }
            ov.curve(&f, &c.curves[k].0, &l.look, c.panel, &l.key());
            ov.markers(&f, &c.curves[k].1, &l.look, 4.5, &l.key());
            (c.marks)(ov, &f, k);
        }
        notes(
            ov,
            20.0,
            top + legend_h + rows as f64 * cell_h + bottom - 4.0,
            &c.notes,
        );
        Ok(())
    })
}

/// The dynamic stiffness `|m2 / a|` from the load torque to the position over frequency,
/// log-log, its minimum (the weak spot) marked.
pub fn stiffness_svg(title: &str, sr: &ScenarioResult, loops: &[Loop]) -> Result<String, String> {
    let u = &sr.scenario.units;
    let k = u.torque_out();
    let unit = if u.is_per_unit() {
        "p.u.".to_string()
    } else {
        format!("{}/{}", u.torque_unit(), u.position_unit())
    };
    let two_pi = std::f64::consts::TAU;
    let curves: Vec<Marked> = loops
        .iter()
        .map(|l| {
            let s = &l.analysis.position_stiffness;
            let pts: Vec<(f64, f64)> = s
                .omega
                .iter()
                .zip(&s.stiffness)
                .map(|(w, v)| (w / two_pi, v * k))
                .collect();
            (pts, vec![(s.omega_at_minimum / two_pi, s.minimum * k)])
        })
        .collect();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let (mut f0, mut f1) = (f64::INFINITY, 0.0f64);
    for (c, _) in &curves {
        for &(f, v) in c {
            lo = lo.min(v);
            hi = hi.max(v);
            f0 = f0.min(f);
            f1 = f1.max(f);
        }
    }
    let labels: Vec<String> = loops
        .iter()
        .map(|l| {
            let s = &l.analysis.position_stiffness;
            format!(
                "{}\nmin {} at {} Hz",
                l.label(),
                sig2(s.minimum * k),
                sig2(s.omega_at_minimum / two_pi)
            )
        })
        .collect();
    let mode_note = match sr.scenario.mode {
        LoopMode::Position => {
            "position loop: the integral action makes the stiffness grow \
                               without bound towards zero frequency"
        }
        LoopMode::Speed => {
            "speed loop: the position is not controlled; at zero frequency the \
                            stiffness tends to TB/TI (the integral of the speed error)"
        }
    };
    let mut notes = vec![format!(
        "load torque m2 per position deviation a of the exact discrete loop (friction off), up to \
         the Nyquist frequency; marked: the minimum; {mode_note}"
    )];
    notes.extend(shared_note(loops));
    curves_svg(
        loops,
        &Curves {
            title,
            x: Axis::log(f0, f1),
            y: Axis::log(lo, hi),
            x_desc: "f (Hz)".into(),
            y_desc: format!("|m2 / a| ({unit})"),
            panel: "stiffness",
            secondary: vec![Vec::new(); loops.len()],
            secondary_name: "",
            curves,
            labels,
            decor: &|_, _| {},
            marks: &|_, _, _| {},
            notes,
        },
    )
}

/// The unit step response of each exact loop (reference step, friction off), with the 2 %
/// band, the overshoot (the peak marked) and the settling time (a vertical line).
pub fn step_svg(title: &str, sr: &ScenarioResult, loops: &[Loop]) -> Result<String, String> {
    let ms = 1e3;
    let curves: Vec<Marked> =
        loops
            .iter()
            .map(|l| {
                let s = &l.analysis.step;
                let pts: Vec<(f64, f64)> = s
                    .time
                    .iter()
                    .zip(&s.output)
                    .map(|(t, y)| (t * ms, *y))
                    .collect();
                let peak = pts.iter().copied().fold((0.0, f64::NEG_INFINITY), |a, p| {
                    if p.1 > a.1 { p } else { a }
                });
                let marked = if s.overshoot_percent > 0.05 {
                    vec![peak]
                } else {
                    Vec::new()
                };
                (pts, marked)
            })
            .collect();
    let secondary: Vec<Vec<(f64, f64)>> = loops
        .iter()
        .map(|l| {
            l.analysis.continuous_step.as_ref().map_or(Vec::new(), |c| {
                let horizon = l.analysis.step.time.last().copied().unwrap_or(0.0);
                let step = (c.time.len() / 600).max(1);
                c.time
                    .iter()
                    .zip(&c.output)
                    .step_by(step)
                    .filter(|(t, _)| **t <= horizon)
                    .map(|(t, y)| (t * ms, *y))
                    .collect()
            })
        })
        .collect();
    // Up to twice the longest settling time (the horizon of 20 Te is mostly the final value).
    let horizon = curves
        .iter()
        .filter_map(|c| c.0.last().map(|p| p.0))
        .fold(0.0, f64::max);
    let slowest = loops
        .iter()
        .map(|l| {
            l.analysis
                .step
                .settling_time_2pc
                .map_or(horizon, |t| t * ms)
        })
        .fold(0.0, f64::max);
    let t1 = (2.0 * slowest).clamp(horizon.min(1e-9), horizon);
    let cut = |v: &mut Vec<(f64, f64)>| v.retain(|p| p.0 <= t1);
    let mut curves = curves;
    for c in &mut curves {
        cut(&mut c.0);
    }
    let mut secondary = secondary;
    for c in &mut secondary {
        cut(c);
    }
    let (lo, hi) = range(
        curves
            .iter()
            .map(|c| c.0.as_slice())
            .chain(secondary.iter().map(Vec::as_slice)),
    );
    let labels: Vec<String> = loops
        .iter()
        .map(|l| {
            let s = &l.analysis.step;
            format!(
                "{}\novershoot {} %, ts {}",
                l.label(),
                sig2(s.overshoot_percent),
                s.settling_time_2pc
                    .map_or("beyond the horizon".into(), |t| format!(
                        "{} ms",
                        sig2(t * ms)
                    ))
            )
        })
        .collect();
    let settle: Vec<Option<f64>> = loops
        .iter()
        .map(|l| l.analysis.step.settling_time_2pc.map(|t| t * ms))
        .collect();
    let looks: Vec<Look> = loops.iter().map(|l| l.look).collect();
    let (sym, name) = match sr.scenario.mode {
        LoopMode::Position => ("a", "position"),
        LoopMode::Speed => ("w", "speed"),
    };
    let mut notes = vec![format!(
        "{name} after a unit reference step at the sampling instants (exact discrete loop, \
         friction off, no torque limit); shaded: \u{b1}2 % of the final value; marked: the peak \
         and the 2 % settling time ts"
    )];
    notes.extend(shared_note(loops));
    curves_svg(
        loops,
        &Curves {
            title,
            x: Axis::linear(0.0, t1, 8, false),
            y: Axis::linear(lo.min(0.0), hi.max(1.05), 6, true),
            x_desc: "t (ms)".into(),
            y_desc: format!("{sym} / step"),
            panel: "step",
            curves,
            secondary,
            secondary_name: "continuous 1/A(s) of the design (the damping optimum's promise)",
            labels,
            decor: &|ov, f| {
                ov.band(f, 0.98, 1.02);
                ov.guide(f, (f.x.lo, 1.0), (f.x.hi, 1.0), "#909090", "");
            },
            marks: &|ov, f, k| {
                if let Some(t) = settle[k] {
                    let mut l = looks[k];
                    l.width = 1.5;
                    ov.guide(f, (t, f.y.lo), (t, 1.0), &style::hex(l.colour), "3 2");
                }
            },
            notes,
        },
    )
}
