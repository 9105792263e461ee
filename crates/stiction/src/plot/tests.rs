//! The figures as a reader sees them: well-formed SVG, one curve per structure, legends outside
//! the plot areas, the error panel, the poles where the design has them.

use super::canvas::Rect;
use super::time::{PLOT_SAMPLES, decimate, reduce};
use super::xml::{self, Element};
use super::*;
use stiction_sim::Trace;

fn run(src: &str) -> ScenarioResult {
    let sc = stiction_workbench::parse("t", src, None).unwrap();
    stiction_workbench::run_all(vec![sc]).unwrap().remove(0)
}

/// A position step, three structures: overlaid panels.
const POSITION: &str = "name = \"pos\"\nduration = 0.4\n[drive]\nsample_time = 0.002\n\
    [reference]\nmode = \"position\"\nshape = \"step\"\namplitude = 2e-5\n\
    [[structure]]\nname = \"A\"\nkind = \"standard\"\n\
    [[structure]]\nname = \"B obs\"\nkind = \"acceleration-feedback\"\nestimator = \"observer\"\n\
    [[structure]]\nname = \"C\"\nkind = \"disturbance-observer\"\n";

/// A speed run of every structure of the paper (seven): small multiples.
const SPEED: &str = "name = \"spd\"\nduration = 0.3\n[friction]\nmodel = \"stribeck\"\n\
    [reference]\nmode = \"speed\"\namplitude = 0.002\n";

fn doc(svg: &str) -> Element {
    let d = xml::parse(svg).unwrap_or_else(|e| panic!("not well formed: {e}"));
    assert_eq!(d.name, "svg");
    d
}

fn class<'a>(d: &'a Element, c: &str) -> Vec<&'a Element> {
    d.all()
        .into_iter()
        .filter(|e| e.attr("class") == c)
        .collect()
}

fn rect_of(e: &Element) -> Rect {
    let n = |k: &str| e.attr(k).parse::<f64>().unwrap();
    Rect {
        x0: n("x"),
        y0: n("y"),
        x1: n("x") + n("width"),
        y1: n("y") + n("height"),
    }
}

/// Every legend's box, and every point its samples and texts are drawn at, lie outside every
/// plot area.
fn assert_legends_outside(d: &Element, need_legend: bool) {
    let areas: Vec<Rect> = class(d, "plot-area").into_iter().map(rect_of).collect();
    assert!(!areas.is_empty());
    let legends = class(d, "legend");
    assert!(!need_legend || !legends.is_empty(), "a legend");
    for g in legends {
        let b = g.nums("data-bbox");
        let bbox = Rect {
            x0: b[0],
            y0: b[1],
            x1: b[0] + b[2],
            y1: b[1] + b[3],
        };
        for a in &areas {
            assert!(!bbox.overlaps(a), "legend {bbox:?} over plot area {a:?}");
        }
        for e in g.all().into_iter().skip(1) {
            let (x, y) = if e.name == "text" {
                (e.nums("x")[0], e.nums("y")[0])
            } else if let Some(t) = e.attrs.get("transform") {
                let v: Vec<f64> = t
                    .trim_start_matches("translate(")
                    .trim_end_matches(')')
                    .split(' ')
                    .map(|s| s.parse().unwrap())
                    .collect();
                (v[0], v[1])
            } else {
                let d = e.attr("d");
                let p: Vec<f64> = d[1..d.find('L').unwrap()]
                    .trim()
                    .split(',')
                    .map(|s| s.parse().unwrap())
                    .collect();
                (p[0], p[1])
            };
            assert!(
                x >= bbox.x0 - 1.0
                    && x <= bbox.x1 + 1.0
                    && y >= bbox.y0 - 1.0
                    && y <= bbox.y1 + 1.0,
                "{} at ({x}, {y}) outside its legend {bbox:?}",
                e.name
            );
        }
    }
}

/// The curves of a panel: their structures, in order.
fn curves_of(d: &Element, panel: &str) -> Vec<String> {
    class(d, "curve")
        .into_iter()
        .filter(|e| e.attr("data-panel") == panel)
        .map(|e| e.attr("data-structure").to_string())
        .collect()
}

#[test]
fn every_figure_is_well_formed_with_its_legend_outside_the_plots() {
    for src in [POSITION, SPEED] {
        let sr = run(src);
        let figs = figures(&sr).unwrap();
        assert_eq!(figs.len(), 5);
        let files: Vec<&str> = figs.iter().map(|f| f.file.as_str()).collect();
        let s = slug(&sr.scenario.name);
        assert_eq!(
            files,
            [
                format!("{s}.svg"),
                format!("{s}.poles.svg"),
                format!("{s}.stiffness.svg"),
                format!("{s}.step.svg"),
                format!("{s}.friction.svg"),
            ]
        );
        for f in &figs {
            let d = doc(&f.svg);
            assert_legends_outside(&d, !f.file.ends_with(".poles.svg"));
            // No element outside the figure.
            let (w, h) = (d.nums("width")[0], d.nums("height")[0]);
            for a in class(&d, "plot-area") {
                let r = rect_of(a);
                assert!(
                    r.x0 >= 0.0 && r.y0 >= 0.0 && r.x1 <= w && r.y1 <= h,
                    "{}",
                    f.file
                );
            }
        }
    }
}

#[test]
fn time_figures_have_one_curve_per_structure_in_every_panel() {
    for src in [POSITION, SPEED] {
        let sr = run(src);
        let d = doc(&figures(&sr).unwrap()[0].svg);
        let names: Vec<String> = sr
            .structures
            .iter()
            .map(|r| r.run.structure.clone())
            .collect();
        for panel in ["output", "error", "torque", "zoom"] {
            let mut got = curves_of(&d, panel);
            got.retain(|n| n != "reference");
            assert_eq!(got, names, "panel {panel}");
        }
        // The overlay has a panel of its own for the friction torque; the small multiples draw
        // it under each row's torque reference.
        assert_eq!(curves_of(&d, "friction"), names);
        // The reference is drawn in the output and the zoom panels.
        let refs = class(&d, "curve")
            .into_iter()
            .filter(|e| e.attr("data-structure") == "reference")
            .count();
        let per = if names.len() > time::OVERLAY_MAX {
            names.len()
        } else {
            1
        };
        assert_eq!(refs, 2 * per);
    }
}

/// In a position scenario the error panel shows `aR - a`, on an axis of its own scale: the
/// 2e-5 step's error is not squeezed into the range of the position.
#[test]
fn position_scenarios_have_an_error_panel_on_its_own_scale() {
    let sr = run(POSITION);
    let svg = &figures(&sr).unwrap()[0].svg;
    let d = doc(svg);
    assert!(d.all_text().contains("error e = aR \u{2212} a"));
    assert!(d.all_text().contains("zoom: position a"));
    let error = class(&d, "curve")
        .into_iter()
        .find(|e| e.attr("data-panel") == "error")
        .unwrap();
    // Its path spans a good part of its panel's height.
    let ys: Vec<f64> = error
        .attr("d")
        .split(['M', 'L'])
        .filter(|s| !s.is_empty())
        .map(|p| p.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let span =
        ys.iter().fold(f64::MIN, |a, b| a.max(*b)) - ys.iter().fold(f64::MAX, |a, b| a.min(*b));
    assert!(span > 40.0, "{span} px");
    // Its axis carries the common power of ten, its tick labels none.
    assert!(
        d.all_text().contains("(\u{d7}1e-5 p.u.)"),
        "exponent in the axis label"
    );
    // In speed mode the error is wR - w, and the zoom shows the speed.
    let d = doc(&figures(&run(SPEED)).unwrap()[0].svg);
    assert!(d.all_text().contains("e = wR \u{2212} w"));
    assert!(!d.all_text().contains("aR"));
}

/// The crosses of the pole map are at the poles of `ClosedLoop::poles` of each design, within
/// the SVG's rounding (0.01 px), read back through the plot area's axes.
#[test]
fn the_pole_map_shows_the_poles_of_each_exact_loop() {
    let sr = run(POSITION);
    let figs = figures(&sr).unwrap();
    let d = doc(&figs[1].svg);
    let areas = class(&d, "plot-area");
    assert_eq!(areas.len(), 3, "one z-plane per distinct loop");
    for (r, area) in sr.structures.iter().zip(&areas) {
        let name = &r.run.structure;
        let want = r.run.design.closed_loop().unwrap().poles().unwrap();
        let rect = rect_of(area);
        let (xr, yr) = (area.nums("data-x"), area.nums("data-y"));
        let got: Vec<(f64, f64)> = class(&d, "pole")
            .into_iter()
            .filter(|e| e.attr("data-structure") == name)
            .map(|e| {
                let t = e.attr("transform");
                let v: Vec<f64> = t[10..t.len() - 1]
                    .split(' ')
                    .map(|s| s.parse().unwrap())
                    .collect();
                (
                    xr[0] + (v[0] - rect.x0) / (rect.x1 - rect.x0) * (xr[1] - xr[0]),
                    yr[0] + (rect.y1 - v[1]) / (rect.y1 - rect.y0) * (yr[1] - yr[0]),
                )
            })
            .collect();
        assert_eq!(got.len(), want.len(), "{name}");
        let px = (xr[1] - xr[0]) / (rect.x1 - rect.x0);
        for p in &want {
            assert!(
                got.iter()
                    .any(|g| (g.0 - p.re).abs() <= 0.01 * px && (g.1 - p.im).abs() <= 0.01 * px),
                "{name}: pole {p} not drawn ({got:?})"
            );
        }
        // The target poles of the damping optimum beside them.
        let targets = class(&d, "target")
            .into_iter()
            .filter(|e| e.attr("data-structure") == name)
            .count();
        assert_eq!(targets, r.run.design.target.len() - 1, "{name}");
    }
}

/// Structures with the same linear loop (methods beyond the paper) share one pole map, one
/// stiffness curve and one step response, named together.
#[test]
fn structures_with_one_loop_are_drawn_once_and_named_together() {
    let src = "name = \"ff\"\nduration = 0.2\n[reference]\nmode = \"speed\"\namplitude = 0.01\n\
        [[structure]]\nname = \"A\"\nkind = \"standard\"\n\
        [[structure]]\nname = \"A + FF\"\nkind = \"standard\"\n\
        [structure.friction_feedforward]\nsource = \"reference\"\n\
        [[structure]]\nname = \"C\"\nkind = \"disturbance-observer\"\n";
    let sr = run(src);
    let figs = figures(&sr).unwrap();
    for f in &figs[1..4] {
        let d = doc(&f.svg);
        let keys: Vec<String> = class(
            &d,
            if f.file.contains("poles") {
                "pole"
            } else {
                "curve"
            },
        )
        .into_iter()
        .filter(|e| !matches!(e.attr("data-panel"), "secondary" | "context"))
        .map(|e| e.attr("data-structure").to_string())
        .collect();
        assert!(
            keys.contains(&"A|A + FF".to_string()),
            "{}: {keys:?}",
            f.file
        );
        assert!(keys.contains(&"C".to_string()), "{}", f.file);
        assert!(!keys.contains(&"A".to_string()), "{}", f.file);
        assert!(d.all_text().contains("one loop: A, A + FF"), "{}", f.file);
    }
}

/// The stiffness figure plots the design's load-to-position stiffness; the step figure marks
/// each loop's settling time; the friction figure both slip branches of the model.
#[test]
fn the_loop_views_show_the_analysis() {
    let sr = run(POSITION);
    let figs = figures(&sr).unwrap();
    let d = doc(&figs[2].svg);
    assert_eq!(curves_of(&d, "stiffness"), ["A", "B obs", "C"]);
    let area = class(&d, "plot-area")[0];
    assert_eq!(area.attr("data-log"), "true true");
    let d = doc(&figs[3].svg);
    assert_eq!(curves_of(&d, "step"), ["A", "B obs", "C"]);
    for r in &sr.structures {
        let a = stiction_design::analyze(&r.run.design).unwrap();
        let ts = a.step.settling_time_2pc.unwrap() * 1e3;
        assert!(
            d.all_text().contains(&format!("ts {} ms", ticks::sig2(ts))),
            "{}",
            r.run.structure
        );
    }
    let d = doc(&figs[4].svg);
    assert_eq!(curves_of(&d, "forward").len(), 1);
    assert_eq!(curves_of(&d, "backward").len(), 1);
    assert_eq!(curves_of(&d, "stuck").len(), 1, "Karnopp sticks");
}

#[test]
fn figures_are_the_same_bytes_twice() {
    let a = figures(&run(SPEED)).unwrap();
    let b = figures(&run(SPEED)).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.svg, y.svg, "{}", x.file);
    }
}

#[test]
fn lab_figures_are_well_formed_with_legends_outside() {
    let t: Vec<f64> = (0..500).map(|k| k as f64 * 1e-3).collect();
    let y: Vec<f64> = t.iter().map(|x| (20.0 * x).sin() * 1e-4).collect();
    let svg = xy_svg(
        "lab",
        &[XyPanel {
            title: "position".into(),
            x_label: "t (s)".into(),
            y_label: "position (rev)".into(),
            lines: vec![("measured".into(), series(&t, &y))],
            points: vec![("points".into(), vec![(0.1, 0.0), (0.2, 1e-5)])],
        }],
    )
    .unwrap();
    let d = doc(&svg);
    assert_legends_outside(&d, true);
    assert!(d.all_text().contains("position (\u{d7}1e-4 rev)"));
    assert_eq!(class(&d, "curve").len(), 1);
}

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
    let buckets = PLOT_SAMPLES / 4;
    for (full, small) in [
        (&tr.position, &r.position),
        (&tr.speed, &r.speed),
        (&tr.torque_ref, &r.torque_ref),
        (&tr.friction, &r.friction),
    ] {
        for part in 0..buckets {
            let (a, b) = (part * n / buckets, (part + 1) * n / buckets);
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
