//! The self-contained `report.html`: design table, metrics table, inline SVG, and a short reading
//! of each scenario generated from the measured numbers.

use std::fmt::Write as _;

use stiction_sim::FrictionModel;
use stiction_workbench::Scenario;

use crate::output::{cell, main_rows};
use stiction_workbench::ScenarioResult;
use stiction_workbench::export::{mode_name, num};

/// The friction model in words with its parameters.
pub fn friction_text(f: &FrictionModel) -> String {
    match f {
        FrictionModel::None => "none".into(),
        FrictionModel::CoulombViscous(c) => {
            format!("Coulomb + viscous, mC = {}, kv = {}", c.coulomb, c.viscous)
        }
        FrictionModel::Karnopp(k) => format!(
            "Karnopp static + Coulomb + viscous, mS = {}, mC = {}, kv = {}",
            k.breakaway, k.coulomb, k.viscous
        ),
        FrictionModel::Stribeck(c) => format!(
            "Stribeck, mS = {}, mC = {}, kv = {}, wS = {}, exponent {}",
            c.breakaway, c.coulomb, c.viscous, c.stribeck_speed, c.exponent
        ),
        FrictionModel::LuGre(l) => format!(
            "LuGre, sigma0 = {}, sigma1 = {}, sigma2 = {}, mS = {}, mC = {}, wS = {}, exponent {}",
            l.sigma0,
            l.sigma1,
            l.sigma2,
            l.curve.breakaway,
            l.curve.coulomb,
            l.curve.stribeck_speed,
            l.curve.exponent
        ),
    }
}

/// One line on the drive and the test.
pub fn setup_text(sc: &Scenario) -> String {
    let mut t = format!(
        "{} mode, {} s; TM = {} s (design TM = {} s), TB = {} s, Tei = {} s, T = {} s",
        mode_name(sc),
        sc.duration,
        sc.plant.tm,
        sc.design_tm,
        sc.plant.tb,
        sc.plant.tei,
        sc.engine.sample_time
    );
    if let Some(l) = sc.plant.torque_limit {
        let _ = write!(t, ", torque limit {l}");
    }
    if let Some(q) = sc.engine.encoder_quantum {
        let _ = write!(t, ", encoder quantum {}", num(q));
    }
    if let Some(n) = sc.engine.noise {
        let _ = write!(t, ", position noise {} (seed {})", num(n.std_dev), n.seed);
    }
    if let Some(c) = sc.plant.cogging {
        let _ = write!(
            t,
            ", cogging {} x sin(2 pi {} a + {})",
            c.amplitude, c.periods_per_unit, c.phase
        );
    }
    let _ = write!(t, "; friction: {}.", friction_text(&sc.friction));
    let u = &sc.units;
    if !u.is_per_unit() {
        let _ = write!(
            t,
            " These are the per-unit model's values; results are in {} (position), {} (speed) \
             and {} (torque), with the bases rated speed {} {} and rated torque {} {}.",
            u.position_unit(),
            u.speed_unit(),
            u.torque_unit(),
            num(u.speed_base),
            u.speed_unit(),
            num(u.torque_base),
            u.torque_unit()
        );
    }
    t
}

/// The scenario name marked as simulated (once).
pub fn labelled(name: &str) -> String {
    if name.contains("simulated") {
        name.to_string()
    } else {
        format!("{name} (simulated)")
    }
}

pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub fn html_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for (j, c) in r.iter().enumerate() {
            if j == 0 {
                let _ = write!(s, "<th>{}</th>", esc(c));
            } else {
                let _ = write!(s, "<td>{}</td>", esc(c));
            }
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// Design rows: Te, TI, Kw, Km, Ka, TS, filters, largest |z|, accepted.
pub fn design_rows(sr: &ScenarioResult) -> Vec<Vec<String>> {
    sr.structures
        .iter()
        .map(|r| {
            let d = &r.run.design;
            let t = &d.tuning;
            vec![
                r.run.structure.clone(),
                cell(d.te()),
                cell(Some(t.ti)),
                cell(Some(t.kw)),
                cell(Some(t.km)),
                cell(t.ka),
                cell(Some(t.ts)),
                crate::output::filters(d),
                format!("{:.4}", d.check.max_pole_magnitude),
                if d.forced {
                    "explicit gains".into()
                } else if d.check.accepted {
                    "yes".into()
                } else {
                    "no".into()
                },
            ]
        })
        .collect()
}

/// Design table header.
pub const DESIGN_HEADER: [&str; 10] = [
    "structure",
    "Te (s)",
    "TI (s)",
    "Kw",
    "Km",
    "Ka",
    "TS (s)",
    "filter (s)",
    "max |z|",
    "accepted",
];

/// `true` for a structure that cannot be built on a drive: B with the measured (ideal)
/// acceleration torque, the paper's design assumption. It is a reference, not a candidate.
fn is_reference(r: &stiction_workbench::StructureResult) -> bool {
    r.run.design.request.structure
        == stiction_design::Structure::AccelerationFeedback(stiction_design::EstimatorKind::Ideal)
}

/// The headline metric of a structure, by magnitude. A limit cycle or oscillation that does not
/// occur counts as amplitude 0 (the best outcome), not as a missing value.
fn headline_value(r: &stiction_workbench::StructureResult, h: &str) -> Option<f64> {
    let absent_is_zero = matches!(h, "limit_cycle_amplitude" | "oscillation_amplitude");
    r.metrics
        .get(h)
        .map(f64::abs)
        .or(absent_is_zero.then_some(0.0))
}

/// Which compensated structures (methods beyond the paper) beat A on the headline, and which
/// make it worse; empty when the scenario has none.
fn compensation_sentence(sr: &ScenarioResult) -> String {
    let h = sr.scenario.headline.as_str();
    let s = &sr.structures;
    let Some(a) = headline_value(&s[0], h) else {
        return String::new();
    };
    // Within 10 % of A counts as the same: a tenth is well beyond the run-to-run spread of a
    // changed design and well below the differences the methods make.
    let (mut better, mut same, mut worse) = (Vec::new(), Vec::new(), Vec::new());
    for (i, r) in s.iter().enumerate().skip(1) {
        if sr.scenario.structures[i].compensation.is_empty() {
            continue;
        }
        let Some(v) = headline_value(r, h) else {
            continue;
        };
        let item = format!("{} ({})", r.run.structure, cell(Some(v)));
        if v < 0.9 * a {
            better.push(item);
        } else if v > 1.1 * a {
            worse.push(item);
        } else {
            same.push(item);
        }
    }
    let mut out = String::new();
    if !better.is_empty() {
        let _ = write!(out, " Compensation better than A: {}.", better.join(", "));
    }
    if !same.is_empty() {
        let _ = write!(out, " Within 10 % of A: {}.", same.join(", "));
    }
    if !worse.is_empty() {
        let _ = write!(out, " Compensation worse than A: {}.", worse.join(", "));
    }
    out
}

/// The headline metric's sentence: the best structure that can be built, against A, and the
/// reference structure beside it. Lower is better for every headline metric (by magnitude for
/// a signed one).
fn headline_sentence(sr: &ScenarioResult) -> String {
    let s = &sr.structures;
    let h = sr.scenario.headline.as_str();
    let label = stiction_workbench::export::metric_label(&sr.scenario, h, h);
    let value = |r: &stiction_workbench::StructureResult| headline_value(r, h);
    let a = &s[0];
    let best = s
        .iter()
        .filter(|r| !is_reference(r))
        .filter_map(|r| value(r).map(|v| (r, v)))
        .min_by(|x, y| x.1.total_cmp(&y.1));
    let Some((best, v)) = best else {
        return format!("Headline metric {label}: does not occur in this run.");
    };
    let mut out = format!(
        "Headline metric {label}: lowest for {} ({}), against {} for {}.",
        best.run.structure,
        cell(Some(v)),
        cell(value(a)),
        a.run.structure
    );
    for r in s.iter().filter(|r| is_reference(r)) {
        let _ = write!(
            out,
            " {} ({}) is a reference, not a candidate: it needs the measured acceleration torque.",
            r.run.structure,
            cell(value(r))
        );
    }
    out
}

/// A few sentences on what the numbers of one scenario show.
pub fn reading(sr: &ScenarioResult) -> String {
    let s = &sr.structures;
    let a = &s[0];
    let band = sr.scenario.stick_speed;
    if s.iter()
        .all(|r| r.run.trace.speed.iter().all(|w| w.abs() < band))
    {
        return format!(
            "No structure moved: every speed stayed below the stuck-speed band {}.",
            cell(Some(band))
        );
    }
    let mut out = headline_sentence(sr);
    out.push_str(&compensation_sentence(sr));
    let best = s
        .iter()
        .filter(|r| !is_reference(r))
        .min_by(|x, y| x.metrics.iae.total_cmp(&y.metrics.iae))
        .unwrap_or(a);
    let _ = write!(
        out,
        " Lowest IAE of the structures that can be built: {} ({} against {} for {}).",
        best.run.structure,
        cell(Some(best.metrics.iae)),
        cell(Some(a.metrics.iae)),
        a.run.structure
    );
    let m = &a.metrics;
    let _ = write!(
        out,
        " {} sticks {} time(s) after the first motion, {} s stuck in total",
        a.run.structure,
        m.stick_phases,
        cell(Some(m.stuck_time))
    );
    match m.limit_cycle {
        Some(c) => {
            let _ = write!(
                out,
                ", and ends in a stick-slip limit cycle (amplitude {}, period {} s).",
                cell(Some(c.amplitude)),
                cell(Some(c.period))
            );
        }
        None => out.push('.'),
    }
    if let Some(f) = m.flat_spot_duration {
        let _ = write!(
            out,
            " At the speed reversal it stays stuck for {} s (flat spot), peak error {}.",
            cell(Some(f)),
            cell(m.reversal_peak_error)
        );
    }
    if let Some(p) = m.load_peak_deviation {
        let _ = write!(
            out,
            " After the load step it deviates by {} and recovers {}.",
            cell(Some(p)),
            match m.load_recovery_time {
                Some(t) => format!("in {} s", cell(Some(t))),
                None => "not within the run".into(),
            }
        );
    }
    let cycles: Vec<&str> = s
        .iter()
        .filter(|r| r.metrics.limit_cycle.is_some())
        .map(|r| r.run.structure.as_str())
        .collect();
    if cycles.is_empty() {
        out.push_str(" No structure ends in a limit cycle.");
    } else {
        let _ = write!(out, " Limit cycles: {}.", cycles.join(", "));
    }
    let oscillating: Vec<&str> = s
        .iter()
        .filter(|r| r.metrics.oscillation.is_some())
        .map(|r| r.run.structure.as_str())
        .collect();
    if !oscillating.is_empty() {
        let _ = write!(
            out,
            " Sustained oscillation without sticking: {}.",
            oscillating.join(", ")
        );
    }
    // The noise cost applies with a constant reference only (metrics: `torque_noise_rms`).
    let noisiest = s
        .iter()
        .filter_map(|r| r.metrics.torque_noise_rms.map(|v| (r, v)))
        .max_by(|x, y| x.1.total_cmp(&y.1));
    if let Some((r, v)) = noisiest {
        let _ = write!(
            out,
            " Largest torque-reference variation in the window (noise cost): {} ({}).",
            r.run.structure,
            cell(Some(v))
        );
    }
    out
}

/// The start of a self-contained HTML page, through `<body>`: the one style of every report.
pub fn page_start(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{}</title><style>\
         body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:0.8em 0;font-size:0.85em}}\
         th,td{{border:1px solid #bbb;padding:3px 7px}}td{{text-align:right}}\
         thead th{{background:#eee}}.note{{color:#555}}svg{{max-width:100%;height:auto}}\
         details{{overflow-x:auto}}</style></head><body>\n",
        esc(title)
    )
}

/// An SVG document without its XML prolog, to inline into a page.
pub fn inline_svg(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |i| &svg[i..])
}

/// The whole report.
pub fn html(results: &[ScenarioResult], svgs: &[String]) -> String {
    let mut s = page_start("stiction: friction compensation comparison (simulated)");
    s.push_str(
        "<h1>Friction compensation: comparison of structures A, B, C</h1>\n\
         <p class=\"note\">All results are <b>simulated</b> (stiction-sim: exact stick-slip, \
         sampled-data engine, the stiction-control cascade). Drives and friction parameters are \
         the project's choices, not measurements. Structures: A = P position + modified PI speed \
         controller; B = A + acceleration-torque feedback Km with the named estimator; C = A + \
         disturbance observer. Metric definitions: see the README.</p>\n",
    );
    if let Some((h, rows)) = crate::output::study_rows(results) {
        let _ = writeln!(
            s,
            "<h2>Main table</h2>\n<p class=\"note\">One column per scenario with its headline \
             metric ({}); - where it does not occur.</p>",
            esc(&crate::output::study_legend(results))
        );
        let hr: Vec<&str> = h.iter().map(String::as_str).collect();
        s.push_str(&html_table(&hr, &rows));
    }
    for (sr, svg) in results.iter().zip(svgs) {
        let sc = &sr.scenario;
        let _ = writeln!(s, "<h2>{}</h2>", esc(&labelled(&sc.name)));
        let _ = writeln!(s, "<p class=\"note\">{}</p>", esc(&setup_text(sc)));
        if !sc.description.is_empty() {
            let _ = writeln!(s, "<p>{}</p>", esc(&sc.description));
        }
        s.push_str("<h3>Design</h3>");
        s.push_str(&html_table(&DESIGN_HEADER, &design_rows(sr)));
        let methods: Vec<Vec<String>> = sc
            .structures
            .iter()
            .filter(|st| !st.compensation.is_empty())
            .map(|st| vec![st.name.clone(), st.compensation.describe().join("; ")])
            .collect();
        if !methods.is_empty() {
            s.push_str(
                "<h3>Compensation</h3>\n<p class=\"note\">Methods beyond the paper added to the \
                 designed structure (docs/MODEL.md section 13); the design table is the structure \
                 without them.</p>",
            );
            s.push_str(&html_table(&["structure", "methods"], &methods));
        }
        s.push_str("<h3>Metrics</h3>");
        let h = crate::output::main_header(sr);
        let h: Vec<&str> = h.iter().map(String::as_str).collect();
        s.push_str(&html_table(&h, &main_rows(sr)));
        let _ = writeln!(s, "<p><b>Reading.</b> {}</p>", esc(&reading(sr)));
        // Every metric, for the record (definitions in the README).
        let labels: Vec<String> = stiction_workbench::metrics::FIELD_NAMES
            .iter()
            .map(|n| stiction_workbench::export::metric_label(&sr.scenario, n, n))
            .collect();
        let mut h = vec!["structure"];
        h.extend(labels.iter().map(String::as_str));
        let rows: Vec<Vec<String>> = sr
            .structures
            .iter()
            .map(|r| {
                let mut row = vec![r.run.structure.clone()];
                row.extend(r.metrics.fields().iter().map(|(_, v)| cell(*v)));
                row
            })
            .collect();
        s.push_str("<details><summary>All metrics</summary>");
        s.push_str(&html_table(&h, &rows));
        s.push_str("</details>\n");
        // Inline the SVG without its XML prolog.
        let body = inline_svg(svg);
        s.push_str("<figure>");
        s.push_str(body);
        s.push_str("</figure>\n");
    }
    s.push_str("</body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study_of(src: &str) -> ScenarioResult {
        let sc = stiction_workbench::parse("t", src, None).unwrap();
        stiction_workbench::run_all(vec![sc]).unwrap().remove(0)
    }

    const STEP: &str = "name = \"step\"\nduration = 0.2\n[reference]\namplitude = 0.01\n[metrics]\nheadline = \"iae\"\n";

    #[test]
    fn the_reading_leads_with_the_headline_and_sets_the_ideal_estimate_apart() {
        let sr = study_of(STEP);
        let text = reading(&sr);
        assert!(text.starts_with("Headline metric iae"), "{text}");
        // The best realizable structure is named, never B/ideal; B/ideal is called a reference.
        let best = sr
            .structures
            .iter()
            .filter(|r| !is_reference(r))
            .min_by(|x, y| x.metrics.iae.total_cmp(&y.metrics.iae))
            .unwrap();
        assert!(
            text.contains(&format!("lowest for {} (", best.run.structure)),
            "{text}"
        );
        assert!(
            text.contains("B/ideal (") && text.contains("is a reference, not a candidate"),
            "{text}"
        );
    }

    #[test]
    fn the_reading_says_when_no_structure_moved() {
        let mut sr = study_of(STEP);
        for r in &mut sr.structures {
            r.run.trace.speed.iter_mut().for_each(|w| *w = 0.0);
        }
        assert!(reading(&sr).starts_with("No structure moved"));
    }
}
