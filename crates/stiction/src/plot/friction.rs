//! The friction curve of a scenario's model: the slip friction `mf(w)` in both directions over
//! the speeds the runs reach, the stuck range `|mf| <= mS` at `w = 0` for the models with a
//! stick mode, and a zoom on the Stribeck hump where it is narrower than the speeds reached.

use plotters::style::RGBColor;
use stiction_sim::{Friction, FrictionModel};
use stiction_workbench::ScenarioResult;

use super::canvas::{self, FrameSpec, Overlay};
use super::style::{Look, Marker};
use super::ticks::{Axis, short};
use super::time::{WIDTH, range};

/// The slip curve.
pub const SLIP: Look = Look {
    colour: RGBColor(0x22, 0x22, 0x22),
    dash: "",
    marker: Marker::Circle,
    width: 2.0,
};

/// The stuck range at zero speed.
pub const STUCK: Look = Look {
    colour: RGBColor(0x52, 0x2E, 0x9E),
    dash: "5 3",
    marker: Marker::Circle,
    width: 2.5,
};

/// The Stribeck speed of the model, if it has a hump.
fn stribeck_speed(f: &FrictionModel) -> Option<f64> {
    match f {
        FrictionModel::Stribeck(c) if c.breakaway > c.coulomb => Some(c.stribeck_speed),
        FrictionModel::LuGre(l) if l.curve.breakaway > l.curve.coulomb => {
            Some(l.curve.stribeck_speed)
        }
        _ => None,
    }
}

/// The Coulomb level of the model.
fn coulomb(f: &FrictionModel) -> Option<f64> {
    match f {
        FrictionModel::None => None,
        FrictionModel::CoulombViscous(c) => Some(c.coulomb),
        FrictionModel::Karnopp(k) => Some(k.coulomb),
        FrictionModel::Stribeck(c) => Some(c.coulomb),
        FrictionModel::LuGre(l) => Some(l.curve.coulomb),
    }
}

/// The forward and backward branches over `(0, wmax]` (per-unit), denser near zero, in the
/// file's units.
pub fn branches(f: &FrictionModel, wmax: f64, ws: f64, ms: f64) -> [Vec<(f64, f64)>; 2] {
    let n = 400;
    let pts = |dir: f64| {
        (1..=n)
            .map(|k| {
                let w = dir * wmax * (k as f64 / n as f64).powi(2);
                (w * ws, f.slip(w, dir) * ms)
            })
            .collect::<Vec<_>>()
    };
    [pts(1.0), pts(-1.0)]
}

/// The friction figure of a scenario.
pub fn friction_svg(title: &str, sr: &ScenarioResult) -> Result<String, String> {
    let sc = &sr.scenario;
    let f = &sc.friction;
    let u = &sc.units;
    let (ws, ms) = (u.speed_out(), u.torque_out());
    // The speeds the runs reach (per-unit), at least a few Stribeck speeds.
    let reached = sr
        .structures
        .iter()
        .flat_map(|r| r.run.trace.speed.iter())
        .fold(0.0f64, |m, w| m.max(w.abs()))
        / ws;
    let hump = stribeck_speed(f);
    let wmax = reached.max(hump.map_or(0.0, |s| 4.0 * s)).max(1e-6) * 1.05;
    let mut spans = vec![(wmax, "over the speeds the runs reach".to_string())];
    if let Some(s) = hump.filter(|s| 12.0 * s < wmax) {
        spans.push((
            6.0 * s,
            format!("zoom: the Stribeck hump (wS = {})", short(s * ws)),
        ));
    }
    let stuck = f.breakaway();
    let (su, tu) = (u.speed_unit(), u.torque_unit());
    let mut entries = vec![(
        "slip friction mf(w), both directions".to_string(),
        SLIP,
        false,
    )];
    if let Some(b) = stuck {
        entries.push((
            format!(
                "at w = 0: stuck while |m1 \u{2212} m2 \u{2212} mcog| \u{2264} mS = {} (mf balances it)",
                short(b * ms)
            ),
            STUCK,
            false,
        ));
    }
    let mut note = match f {
        FrictionModel::LuGre(_) => {
            "LuGre: the steady-state sliding friction; the bristles deflect elastically below \
             breakaway (pre-sliding), there is no stick mode"
                .to_string()
        }
        FrictionModel::None => "no friction".to_string(),
        _ => String::new(),
    };
    if let Some(c) = coulomb(f) {
        if !note.is_empty() {
            note.push_str("; ");
        }
        note.push_str(&format!(
            "dotted: the Coulomb level \u{b1}mC = \u{b1}{}",
            short(c * ms)
        ));
    }
    let w = WIDTH as f64;
    let legend = canvas::legend_layout(w - 40.0, &entries);
    let top = 42.0 + legend.height + 4.0;
    let panel_h = 400.0;
    let h = top + panel_h + 34.0;
    let pw = WIDTH / spans.len() as u32;
    canvas::figure(WIDTH, h as u32, title, |root, ov: &mut Overlay| {
        ov.legend(20.0, 40.0, w - 40.0, &entries);
        for (k, (span, what)) in spans.iter().enumerate() {
            let [fwd, bwd] = branches(f, *span, ws, ms);
            let mut sets: Vec<&[(f64, f64)]> = vec![&fwd, &bwd];
            let stuck_pts = stuck.map(|b| vec![(0.0, -b * ms), (0.0, b * ms)]);
            if let Some(s) = &stuck_pts {
                sets.push(s);
            }
            let (lo, hi) = range(sets);
            let lim = lo.abs().max(hi.abs());
            let x = Axis::linear(-span * ws, span * ws, 6, true);
            let y = Axis::linear(-lim, lim, 6, true);
            let area = root
                .clone()
                .shrink((k as u32 * pw, top as u32), (pw, panel_h as u32));
            let xd = x.label("speed w", su);
            let yd = y.label("friction torque mf", tu);
            let fr = ov.frame(&area, &FrameSpec::new(what, x, y, xd, yd))?;
            ov.guide(&fr, (fr.x.lo, 0.0), (fr.x.hi, 0.0), "#B0B0B0", "");
            ov.guide(&fr, (0.0, fr.y.lo), (0.0, fr.y.hi), "#B0B0B0", "");
            if let Some(c) = coulomb(f) {
                for s in [1.0, -1.0] {
                    ov.guide(
                        &fr,
                        (fr.x.lo, s * c * ms),
                        (fr.x.hi, s * c * ms),
                        "#808080",
                        "2 3",
                    );
                }
            }
            if let Some(s) = &stuck_pts {
                ov.curve(&fr, s, &STUCK, "stuck", "stuck");
                ov.markers(&fr, s, &STUCK, 4.5, "breakaway");
            }
            ov.curve(&fr, &fwd, &SLIP, "forward", "forward");
            ov.curve(&fr, &bwd, &SLIP, "backward", "backward");
        }
        if !note.is_empty() {
            ov.text(
                20.0,
                top + panel_h + 14.0,
                &note,
                canvas::LEGEND_PX - 1.0,
                "start",
                "#444444",
            );
        }
        Ok(())
    })
}
