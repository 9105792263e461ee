//! The measured-data commands: `record` (a synthetic lab record from a scenario), `replay` (an
//! experiment simulated with a drive model) and `identify`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde_json::json;
use stiction_workbench::experiment::Experiment;
use stiction_workbench::export::{self, Num};
use stiction_workbench::replay::Replay;
use stiction_workbench::{Failure, Scenario, StructureResult, input, prepare, slug};

use crate::output::Out;
use crate::plot::{self, XyPanel};
use crate::progress::run_prepared;

/// `stiction record SCENARIO --out DIR`: every structure's run as a lab record, `DIR/<structure>.csv`.
pub fn record(file: &Path, out: &Path, force: bool) -> Result<String, Failure> {
    let (sc, inputs) = input::load_with_sources(file)?;
    let dest = Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    let prepared = prepare(vec![sc])?;
    let staging = dest.begin()?;
    let finish = |sc: &Scenario, r: StructureResult| {
        let i = sc
            .structures
            .iter()
            .position(|s| s.name == r.run.structure)
            .unwrap_or(0);
        staging.stream(&format!("{}.csv", slug(&r.run.structure)), |w| {
            export::write_record_csv(w, sc, i, &r)
        })?;
        // The record is all this command writes: keep nothing of the trace.
        let mut r = r;
        r.run.trace = Default::default();
        Ok(r)
    };
    let results = run_prepared(prepared, &finish, false)?;
    staging.commit()?;
    let names: Vec<String> = results[0]
        .structures
        .iter()
        .map(|r| format!("{}.csv", slug(&r.run.structure)))
        .collect();
    Ok(format!(
        "{}: wrote {} record{} to {}: {}\n",
        results[0].scenario.name,
        names.len(),
        if names.len() == 1 { "" } else { "s" },
        out.display(),
        names.join(", ")
    ))
}

/// The replay's figures: position, speed and control, measured against simulated, and their
/// differences.
pub fn replay_svg(exp: &Experiment, r: &Replay) -> Result<String, String> {
    let u = exp.axis.units();
    let (pu, su) = (u.position_unit(), u.speed_unit());
    let diff = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x - y).collect() };
    let t = &r.time;
    let pos_m = exp.position();
    let ctl_m = exp.control();
    let p = |title: &str, y: String, lines: Vec<(String, Vec<(f64, f64)>)>| XyPanel {
        title: title.into(),
        x_label: "t (s)".into(),
        y_label: y,
        lines,
        points: Vec::new(),
    };
    let panels = vec![
        p(
            "position",
            format!("position ({pu})"),
            vec![
                ("measured".into(), plot::series(t, pos_m)),
                ("simulated".into(), plot::series(t, &r.position)),
            ],
        ),
        p(
            "position: measured - simulated (filtered)",
            format!("({pu})"),
            vec![(
                "difference".into(),
                plot::series(
                    t,
                    &diff(&r.position_filtered_measured, &r.position_filtered),
                ),
            )],
        ),
        p(
            "speed (filtered position, central differences)",
            format!("speed ({su})"),
            vec![
                ("measured".into(), plot::series(t, &r.speed_measured)),
                ("simulated".into(), plot::series(t, &r.speed)),
            ],
        ),
        p(
            "speed: measured - simulated",
            format!("({su})"),
            vec![(
                "difference".into(),
                plot::series(t, &diff(&r.speed_measured, &r.speed)),
            )],
        ),
        p(
            "control signal",
            "controller units".into(),
            vec![
                ("measured".into(), plot::series(t, ctl_m)),
                ("simulated".into(), plot::series(t, &r.control)),
            ],
        ),
        p(
            "control: measured - simulated",
            "controller units".into(),
            vec![(
                "difference".into(),
                plot::series(t, &diff(ctl_m, &r.control)),
            )],
        ),
    ];
    plot::xy_svg(&format!("replay: {}", exp.name), &panels)
}

/// The replay's CSV: the measured and simulated signals side by side.
pub fn write_replay_csv<W: std::io::Write>(
    w: &mut W,
    exp: &Experiment,
    r: &Replay,
) -> std::io::Result<()> {
    let u = exp.axis.units();
    let (pu, su, fu) = (u.position_unit(), u.speed_unit(), u.torque_unit());
    writeln!(
        w,
        "t [s],position_measured [{pu}],position_simulated [{pu}],speed_measured [{su}],\
         speed_simulated [{su}],control_measured,control_simulated,force_simulated [{fu}],\
         friction_simulated [{fu}]"
    )?;
    let (pm, cm) = (exp.position(), exp.control());
    for k in 0..r.time.len() {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{}",
            Num(r.time[k]),
            Num(pm[k]),
            Num(r.position[k]),
            Num(r.speed_measured[k]),
            Num(r.speed[k]),
            Num(cm[k]),
            Num(r.control[k]),
            Num(r.force[k]),
            Num(r.friction[k]),
        )?;
    }
    Ok(())
}

/// `stiction replay EXPERIMENT --model MODEL --out DIR`.
pub fn replay(
    exp_file: &Path,
    model_file: &Path,
    out: &Path,
    force: bool,
) -> Result<String, Failure> {
    let exp = input::load_experiment(exp_file)?;
    let model = input::load_model(model_file)?;
    let mut inputs: Vec<PathBuf> = exp.sources.clone();
    inputs.push(model_file.to_path_buf());
    let dest = Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    dest.check()?;
    let r = stiction_workbench::replay::replay(&exp, &model)?;
    let svg = replay_svg(&exp, &r).map_err(Failure::Run)?;
    let mut js = json!({
        "experiment": exp.name,
        "model": model.name,
        "samples": r.time.len(),
    });
    if let (Some(o), serde_json::Value::Object(e)) = (js.as_object_mut(), errors_json(&r)) {
        o.extend(e);
    }
    let staging = dest.begin()?;
    staging.stream("replay.csv", |w| write_replay_csv(w, &exp, &r))?;
    staging.stream("replay.json", |w| {
        serde_json::to_writer_pretty(&mut *w, &js)?;
        w.write_all(b"\n")
    })?;
    staging.write("replay.svg", svg.as_bytes())?;
    staging.commit()?;
    Ok(format!(
        "replay of {} with {}: position error {:.4} %, speed error {:.4} %, control error {:.4} %\nwrote replay.json, replay.csv, replay.svg to {}\n",
        exp.name,
        model.name,
        r.errors.position_error_percent,
        r.errors.speed_error_percent,
        r.errors.control_error_percent,
        out.display()
    ))
}

use stiction_sim::Friction as _;
use stiction_workbench::export::{errors_json, identification_json};
use stiction_workbench::identify::{Identification, MethodResult, Parameter};

/// The force figure (measured against IDIM-LS's reconstruction, residuals) and the friction
/// curve of every method's model with the static-map points.
fn identification_svg(exp: &Experiment, id: &Identification) -> Result<String, String> {
    let u = exp.axis.units();
    let (fu, su) = (u.torque_unit(), u.speed_unit());
    let t: Vec<f64> = id.idim_force.iter().map(|x| x.0).collect();
    let y: Vec<f64> = id.idim_force.iter().map(|x| x.1).collect();
    let yh: Vec<f64> = id.idim_force.iter().map(|x| x.2).collect();
    let res: Vec<f64> = y.iter().zip(&yh).map(|(a, b)| a - b).collect();
    let vmax = id
        .chosen()
        .replay
        .speed_measured
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(
            id.static_points
                .iter()
                .fold(0.0f64, |m, p| m.max(p.0.abs())),
        )
        .max(1e-12);
    let curve = |m: &MethodResult| -> Vec<(f64, f64)> {
        let dm = m.model.drive_model();
        let (ws, ms) = (dm.units.speed_out(), dm.units.torque_out());
        let off = m.model.offset;
        (-400..=400)
            .filter(|&k| k != 0)
            .map(|k| {
                let v = vmax * k as f64 / 400.0;
                (v, dm.friction.steady_state(v / ws) * ms + off)
            })
            .collect()
    };
    let panels = vec![
        XyPanel {
            title: "IDIM-LS: measured and reconstructed force (decimated)".into(),
            x_label: "t (s)".into(),
            y_label: format!("force ({fu})"),
            lines: vec![
                ("measured".into(), plot::series(&t, &y)),
                ("model".into(), plot::series(&t, &yh)),
            ],
            points: Vec::new(),
        },
        XyPanel {
            title: "IDIM-LS residual".into(),
            x_label: "t (s)".into(),
            y_label: format!("({fu})"),
            lines: vec![("measured - model".into(), plot::series(&t, &res))],
            points: Vec::new(),
        },
        XyPanel {
            title: "friction curve (with the offset)".into(),
            x_label: format!("speed ({su})"),
            y_label: format!("force ({fu})"),
            lines: id
                .methods
                .iter()
                .map(|m| {
                    (
                        format!("{} ({})", m.method.name(), m.friction.name()),
                        curve(m),
                    )
                })
                .collect(),
            points: if id.static_points.is_empty() {
                Vec::new()
            } else {
                vec![("static map points".into(), id.static_points.clone())]
            },
        },
    ];
    plot::xy_svg(&format!("identification: {}", exp.name), &panels)
}

/// A parameter's value, std and relative std (%) as table cells (`-` where there is none).
fn value_cells(p: &Parameter) -> [String; 3] {
    [
        format!("{}", Num(p.value)),
        p.std.map_or("-".into(), |v| format!("{}", Num(v))),
        p.rel_std_percent.map_or("-".into(), |v| format!("{v:.2}")),
    ]
}

fn cond(c: Option<f64>) -> String {
    c.map_or("- (rank deficient)".into(), |c| format!("{c:.3}"))
}

fn report_html(exp: &Experiment, id: &Identification, id_svg: &str, replay_svg: &str) -> String {
    use crate::report::{esc, html_table};
    use std::fmt::Write as _;
    let u = exp.axis.units();
    let mut s = crate::report::page_start("stiction: identification");
    let _ = writeln!(s, "<h1>Identification: {}</h1>", esc(&exp.name));
    if !exp.description.is_empty() {
        let _ = writeln!(s, "<p>{}</p>", esc(&exp.description));
    }
    let _ = writeln!(
        s,
        "<p class=\"note\">Record {} ({} samples at {} s). Units: position {}, speed {}, force {}. \
         IDIM-LS: zero-phase Butterworth of order {} at {} Hz, decimation {}. A relative standard \
         deviation above 10 % marks a badly identified parameter.</p>",
        esc(exp.record.label()),
        exp.record.len(),
        Num(exp.controller.sample_time),
        u.position_unit(),
        u.speed_unit(),
        u.torque_unit(),
        exp.identify.lowpass_order,
        Num(exp.identify.lowpass_hz),
        exp.identify.decimation
    );
    for m in &id.methods {
        let _ = writeln!(
            s,
            "<h2>{} ({})</h2><p class=\"note\">relative error {:.3} %, condition number {}{}; \
             replay: position {:.4} %, speed {:.4} %, control {:.4} %</p>",
            m.method.name(),
            m.friction.name(),
            m.relative_error_percent,
            cond(m.condition_number),
            m.simulations
                .map_or(String::new(), |n| format!(", {n} simulations")),
            m.replay.errors.position_error_percent,
            m.replay.errors.speed_error_percent,
            m.replay.errors.control_error_percent,
        );
        let rows: Vec<Vec<String>> = m
            .parameters
            .iter()
            .map(|p| {
                let bad = if p.is_badly_identified() {
                    " (badly identified)"
                } else {
                    ""
                };
                let mut row = vec![format!("{}{bad}", p.name)];
                row.extend(value_cells(p));
                row
            })
            .collect();
        s.push_str(&html_table(
            &["parameter", "value", "std", "rel. std (%)"],
            &rows,
        ));
    }
    let c = id.chosen();
    let _ = writeln!(
        s,
        "<p>The model written to <code>model.toml</code> is the {} result ({} friction).</p>",
        c.method.name(),
        c.friction.name()
    );
    if let Some((name, r)) = &id.validation {
        let _ = writeln!(
            s,
            "<h2>Cross-validation</h2><p>The model replayed on <b>{}</b>: position {:.4} %, speed \
             {:.4} %, control {:.4} %.</p>",
            esc(name),
            r.errors.position_error_percent,
            r.errors.speed_error_percent,
            r.errors.control_error_percent
        );
    }
    s.push_str("<h2>Force and friction</h2><figure>");
    s.push_str(crate::report::inline_svg(id_svg));
    s.push_str("</figure>\n<h2>Replay of the chosen model</h2><figure>");
    s.push_str(crate::report::inline_svg(replay_svg));
    s.push_str("</figure>\n</body></html>\n");
    s
}

/// A scenario on the identified drive (`model = "model.toml"`): a slow sine position reference
/// through zero speed (peak speed 5 % of the model's speed base, 0.5 Hz, four periods), every
/// structure at its default design. The test where friction compensation shows: the reversals.
pub fn compare_scenario(
    exp: &Experiment,
    model: &stiction_workbench::identified::IdentifiedModel,
) -> String {
    let u = model.units();
    let f = 0.5;
    let amplitude = 0.05 * model.rated_speed * u.speed_unit_si()
        / u.position_unit_si()
        / (std::f64::consts::TAU * f);
    format!(
        "# The structures compared on the drive identified from \"{name}\" (model.toml).\n\
         # Edit the test below, add [[structure]] tables, or give [drive] keys (noise, say).\n\
         name = \"structures on the identified drive\"\n\
         description = \"identified from {name}; a slow sine through zero speed, peak speed 5 % of \
         the speed base\"\n\
         duration = 8.0\n\
         model = \"model.toml\"\n\n\
         [reference]\n\
         shape = \"sine\"\n\
         amplitude = {amplitude:?}  # {pu}\n\
         frequency = {f:?}  # Hz\n\n\
         [metrics]\n\
         window_start = 2.0\n",
        name = exp.name.replace('\\', "\\\\").replace('"', "\\\""),
        pu = u.position_unit(),
    )
}

/// `stiction identify EXPERIMENT --out DIR [--validate OTHER]`.
pub fn identify(
    exp_file: &Path,
    validate: Option<&Path>,
    out: &Path,
    force: bool,
) -> Result<String, Failure> {
    let exp = input::load_experiment(exp_file)?;
    let other = match validate {
        Some(p) => Some(input::load_experiment(p)?),
        None => None,
    };
    let mut inputs: Vec<PathBuf> = exp.sources.clone();
    if let Some(o) = &other {
        inputs.extend(o.sources.iter().cloned());
    }
    let dest = Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    dest.check()?;
    let id = stiction_workbench::identify::identify(&exp, other.as_ref())?;
    let c = id.chosen();
    let model = id.chosen_model(&exp);
    let model_text = model.to_toml();
    let compare_text = compare_scenario(&exp, &model);
    let id_svg = identification_svg(&exp, &id).map_err(Failure::Run)?;
    let rp_svg = replay_svg(&exp, &c.replay).map_err(Failure::Run)?;
    let html = report_html(&exp, &id, &id_svg, &rp_svg);
    let mut js = serde_json::to_string_pretty(&identification_json(&exp, &id))
        .map_err(|e| Failure::Run(e.to_string()))?;
    js.push('\n');
    dest.write(&[
        ("model.toml".into(), model_text.into_bytes()),
        ("compare.toml".into(), compare_text.into_bytes()),
        ("identification.json".into(), js.into_bytes()),
        ("report.html".into(), html.into_bytes()),
    ])?;
    let mut s = format!("{}\n", exp.name);
    for m in &id.methods {
        s.push_str(&format!(
            "\n{} ({}): relative error {:.3} %, condition number {}{}\n",
            m.method.name(),
            m.friction.name(),
            m.relative_error_percent,
            cond(m.condition_number),
            m.simulations
                .map_or(String::new(), |n| format!(", {n} simulations"))
        ));
        let rows: Vec<Vec<String>> = m
            .parameters
            .iter()
            .map(|p| {
                let mut row = vec![p.name.clone()];
                row.extend(value_cells(p));
                row.push(if p.is_badly_identified() {
                    "BAD".into()
                } else {
                    String::new()
                });
                row
            })
            .collect();
        s.push_str(&crate::output::table(
            &["parameter", "value", "std", "rel std %", ""],
            &rows,
        ));
    }
    s.push_str(&format!(
        "\nreplay of the model ({}): position error {:.4} %, speed error {:.4} %, control error {:.4} %\n",
        c.method.name(),
        c.replay.errors.position_error_percent,
        c.replay.errors.speed_error_percent,
        c.replay.errors.control_error_percent
    ));
    if let Some((name, r)) = &id.validation {
        s.push_str(&format!(
            "validation on {name}: position error {:.4} %, speed error {:.4} %, control error {:.4} %\n",
            r.errors.position_error_percent, r.errors.speed_error_percent, r.errors.control_error_percent
        ));
    }
    s.push_str(&format!(
        "wrote model.toml, identification.json, report.html to {}\n",
        out.display()
    ));
    Ok(s)
}
