//! The self-contained `report.html`: design table, metrics table, inline SVG, and a short reading
//! of each scenario generated from the measured numbers.

use std::fmt::Write as _;

use stiction_workbench::Scenario;

use crate::output::{cell, main_rows, sig3};
use stiction_workbench::ScenarioResult;

pub use stiction_workbench::describe::setup_text;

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
    html_table_marked(header, rows, &[])
}

/// A table whose cells `(row, column)` in `best` are marked as the best value of their column
/// (`class="best"`: bold on a tint, explained where the table is introduced).
pub fn html_table_marked(header: &[&str], rows: &[Vec<String>], best: &[(usize, usize)]) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr></thead><tbody>");
    for (i, r) in rows.iter().enumerate() {
        s.push_str("<tr>");
        for (j, c) in r.iter().enumerate() {
            if j == 0 {
                let _ = write!(s, "<th>{}</th>", esc(c));
            } else if best.contains(&(i, j)) {
                let _ = write!(s, "<td class=\"best\">{}</td>", esc(c));
            } else {
                let _ = write!(s, "<td>{}</td>", esc(c));
            }
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// The best realizable value of each column: the smallest magnitude (lower is better for every
/// metric the tables show) among the rows that are candidates (`candidate(row)`), all ties
/// marked; `-` cells (does not occur) count as 0 for a limit-cycle or oscillation amplitude
/// column (`absent_is_zero(column)`) and are skipped otherwise.
pub fn best_cells(
    values: &[Vec<Option<f64>>],
    candidate: impl Fn(usize) -> bool,
    absent_is_zero: impl Fn(usize) -> bool,
) -> Vec<(usize, usize)> {
    let columns = values.first().map_or(0, Vec::len);
    let mut out = Vec::new();
    for j in 0..columns {
        let v = |i: usize| -> Option<f64> {
            let x = values[i][j].map(f64::abs);
            if x.is_none() && absent_is_zero(j) {
                Some(0.0)
            } else {
                x
            }
        };
        let best = (0..values.len())
            .filter(|&i| candidate(i))
            .filter_map(v)
            .min_by(f64::total_cmp);
        if let Some(b) = best {
            // Ties at the shown precision: the same 3 significant digits.
            let shown = sig3(b);
            for i in (0..values.len()).filter(|&i| candidate(i)) {
                if v(i).is_some_and(|x| sig3(x) == shown) {
                    out.push((i, j + 1));
                }
            }
        }
    }
    out
}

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

/// `label [unit]` for a metric in the report: the file's units in an SI scenario, per-unit ones
/// (`p.u.`, `s`) otherwise.
fn html_label(sc: &Scenario, name: &str, label: &str) -> String {
    match stiction_workbench::export::metric_unit_any(sc, name) {
        Some(u) => format!("{label} [{u}]"),
        None => label.to_string(),
    }
}

/// The header of a scenario's metrics table in the report, every column with its unit.
fn html_main_header(sr: &ScenarioResult) -> Vec<String> {
    let mut h = vec!["structure".to_string()];
    h.extend(
        crate::output::MAIN_COLUMNS
            .iter()
            .map(|(t, k)| html_label(&sr.scenario, k, t)),
    );
    h
}

/// The start of a self-contained HTML page, through `<body>`: the one style of every report.
pub fn page_start(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{}</title><style>\
         body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:0.8em 0;font-size:0.85em}}\
         th,td{{border:1px solid #bbb;padding:3px 7px}}td{{text-align:right}}\
         td{{white-space:nowrap}}thead th{{background:#eee}}\
         td.best{{font-weight:bold;background:#e3ecfa}}.note{{color:#555}}\
         svg{{max-width:100%;height:auto}}details{{overflow-x:auto}}</style></head><body>\n",
        esc(title)
    )
}

/// An SVG document without its XML prolog, to inline into a page.
pub fn inline_svg(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |i| &svg[i..])
}

/// A figure inline, without its XML prolog, with its caption.
fn figure_html(f: &crate::plot::Figure) -> String {
    format!(
        "<figure>{}<figcaption class=\"note\">{} (<code>{}</code>)</figcaption></figure>\n",
        inline_svg(&f.svg),
        esc(&f.caption),
        esc(&f.file)
    )
}

/// The whole report.
pub fn html(results: &[ScenarioResult], figures: &[Vec<crate::plot::Figure>]) -> String {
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
             metric ({}); - where it does not occur; in bold the best value of each column among \
             the structures that can be built (not B/ideal).</p>",
            esc(&crate::output::study_legend(results))
        );
        let hr: Vec<&str> = h.iter().map(String::as_str).collect();
        let shared = crate::output::shared(results);
        let values: Vec<Vec<Option<f64>>> = (0..rows.len())
            .map(|i| {
                shared
                    .iter()
                    .map(|sr| headline_value(&sr.structures[i], &sr.scenario.headline))
                    .collect()
            })
            .collect();
        let best = best_cells(
            &values,
            |i| !is_reference(&shared[0].structures[i]),
            |_| false,
        );
        s.push_str(&html_table_marked(&hr, &rows, &best));
    }
    for (sr, figs) in results.iter().zip(figures) {
        let sc = &sr.scenario;
        let _ = writeln!(s, "<h2>{}</h2>", esc(&labelled(&sc.name)));
        let _ = writeln!(s, "<p class=\"note\">{}</p>", esc(&setup_text(sc)));
        if !sc.description.is_empty() {
            let _ = writeln!(s, "<p>{}</p>", esc(&sc.description));
        }
        s.push_str("<h3>Design</h3>");
        let designs: Vec<&stiction_design::Design> =
            sr.structures.iter().map(|r| &r.run.design).collect();
        let values: Vec<serde_json::Value> = sc
            .structures
            .iter()
            .zip(&designs)
            .map(|(st, d)| stiction_workbench::export::design_json(&st.name, d, &sc.units))
            .collect();
        let (h, rows) = crate::output::design_table(sc, &designs, &values);
        let h: Vec<&str> = h.iter().map(String::as_str).collect();
        s.push_str(&html_table(&h, &rows));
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
        s.push_str(
            "<h3>Metrics</h3>\n<p class=\"note\">In bold the best value of each column among the \
             structures that can be built.</p>",
        );
        let h = html_main_header(sr);
        let h: Vec<&str> = h.iter().map(String::as_str).collect();
        let values: Vec<Vec<Option<f64>>> = sr
            .structures
            .iter()
            .map(|r| {
                crate::output::MAIN_COLUMNS
                    .iter()
                    .map(|(_, k)| r.metrics.get(k))
                    .collect()
            })
            .collect();
        let best = best_cells(
            &values,
            |i| !is_reference(&sr.structures[i]),
            |j| crate::output::MAIN_COLUMNS[j].1 == "limit_cycle_amplitude",
        );
        s.push_str(&html_table_marked(&h, &main_rows(sr), &best));
        let _ = writeln!(s, "<p><b>Reading.</b> {}</p>", esc(&reading(sr)));
        // Every metric, for the record (definitions in the README): one row per metric, one
        // column per structure, so that it fits the page however many metrics there are.
        let mut h = vec!["metric"];
        h.extend(sr.structures.iter().map(|r| r.run.structure.as_str()));
        let fields: Vec<_> = sr.structures.iter().map(|r| r.metrics.fields()).collect();
        let rows: Vec<Vec<String>> = stiction_workbench::metrics::FIELD_NAMES
            .iter()
            .enumerate()
            .map(|(k, n)| {
                let mut row = vec![html_label(sc, n, n)];
                row.extend(fields.iter().map(|f| cell(f[k].1)));
                row
            })
            .collect();
        s.push_str("<details><summary>All metrics</summary>");
        s.push_str(&html_table(&h, &rows));
        s.push_str("</details>\n");
        // The time responses, then the views of the exact loops and the friction curve.
        if let Some((time, rest)) = figs.split_first() {
            s.push_str(&figure_html(time));
            s.push_str(
                "<h3>Loop analysis</h3>\n<p class=\"note\">The exact sampled-data loop of each \
                 structure's design (docs/MODEL.md section 10): friction off, no torque limit.</p>\n",
            );
            for f in rest {
                s.push_str(&figure_html(f));
            }
        }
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

    /// The structure that can be built with the lowest IAE.
    fn best_realizable_iae(sr: &ScenarioResult) -> &stiction_workbench::StructureResult {
        sr.structures
            .iter()
            .filter(|r| !is_reference(r))
            .min_by(|x, y| x.metrics.iae.total_cmp(&y.metrics.iae))
            .unwrap()
    }

    const STEP: &str = "name = \"step\"\nduration = 0.2\n[reference]\namplitude = 0.01\n[metrics]\nheadline = \"iae\"\n";

    #[test]
    fn the_reading_leads_with_the_headline_and_sets_the_ideal_estimate_apart() {
        let sr = study_of(STEP);
        let text = reading(&sr);
        assert!(text.starts_with("Headline metric iae"), "{text}");
        // The best realizable structure is named, never B/ideal; B/ideal is called a reference.
        let best = best_realizable_iae(&sr);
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
    fn best_cells_mark_the_smallest_magnitude_among_candidates_with_ties() {
        let v = vec![
            vec![Some(3.0), None, Some(-1e-3)],
            vec![Some(1.0), Some(2.0), Some(5e-4)],
            vec![Some(2.0), None, Some(-5.0004e-4)],
            vec![Some(0.5), Some(0.1), None],
        ];
        // Row 3 is a reference (not a candidate); column 1 counts "-" as 0.
        let best = best_cells(&v, |i| i != 3, |j| j == 1);
        assert_eq!(best, vec![(1, 1), (0, 2), (2, 2), (1, 3), (2, 3)]);
    }

    #[test]
    fn the_report_marks_the_best_realizable_values_and_transposes_all_metrics() {
        let sr = study_of(STEP);
        let html = html(std::slice::from_ref(&sr), &[Vec::new()]);
        // The IAE column: the best realizable structure's value is marked, B/ideal's never.
        let best = best_realizable_iae(&sr);
        assert!(html.contains(&format!(
            "<td class=\"best\">{}</td>",
            cell(Some(best.metrics.iae))
        )));
        let ideal = sr.structures.iter().find(|r| is_reference(r)).unwrap();
        assert!(
            !html.contains(&format!(
                "<td class=\"best\">{}</td>",
                cell(Some(ideal.metrics.iae))
            )) || cell(Some(ideal.metrics.iae)) == cell(Some(best.metrics.iae))
        );
        // All metrics: one row per metric, one column per structure, units in the labels.
        let all = &html[html.find("<summary>All metrics</summary>").unwrap()..];
        let all = &all[..all.find("</table>").unwrap()];
        assert_eq!(
            all.matches("<tr>").count(),
            1 + stiction_workbench::metrics::FIELD_NAMES.len()
        );
        assert!(all.contains("<th>iae [p.u. s]</th>"));
        assert!(all.contains("<th>settling_time [s]</th>"));
        let first_row = &all[all.find("<tbody><tr>").unwrap()..];
        let first_row = &first_row[..first_row.find("</tr>").unwrap()];
        assert_eq!(first_row.matches("<td").count(), sr.structures.len());
    }

    #[test]
    fn the_design_table_shows_damping_noise_gain_and_stiffness() {
        let sr = study_of(STEP);
        let html = html(std::slice::from_ref(&sr), &[Vec::new()]);
        let design = &html[html.find("<h3>Design</h3>").unwrap()..];
        let design = &design[..design.find("</table>").unwrap()];
        for h in ["damping", "noise gain", "stiffness(0)", "max |z|"] {
            assert!(design.contains(&format!("<th>{h}</th>")), "{h}");
        }
        let a = &sr.structures[0].run.design;
        let an = stiction_design::analyze(a).unwrap();
        let row = &design[design.find("<th>A</th>").unwrap()..];
        let row = &row[..row.find("</tr>").unwrap()];
        assert!(row.contains(&format!("<td>{}</td>", cell(Some(a.check.least_damping)))));
        assert!(
            row.contains(&format!("<td>{}</td>", cell(Some(an.noise_gain)))),
            "{row}"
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
