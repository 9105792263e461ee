//! `stiction`: design, analysis, simulation and comparison of friction compensation in servo
//! drives. See the repository README for the scenario file format, the commands and the metrics.

mod lab;
mod output;
mod plot;
mod progress;
mod report;
mod sweep;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use progress::run_prepared;
use stiction_workbench::{Failure, Scenario, StructureResult, export, input, prepare, slug, study};

#[derive(Parser)]
#[command(
    name = "stiction",
    version,
    about = "Friction compensation in servo drives: damping-optimum design, exact sampled-data \
             analysis, exact stick-slip simulation, comparison of structures A, B and C",
    after_help = "Without a subcommand: runs the built-in study (like `stiction compare --out out`).\n\n\
Examples:\n  stiction                                  # built-in study -> out/report.html\n  \
stiction init                             # a starter scenario of your drive -> drive.toml\n  \
stiction design scenarios/position-step.toml\n  \
stiction design scenarios/position-step.toml --json > design.json\n  \
stiction simulate scenarios/low-speed.toml --out runs/low-speed\n  \
stiction compare --out report                # the built-in study\n  \
stiction compare a.toml b.toml --out cmp\n\n\
Exit codes: 0 success, 2 bad input (syntax, unknown key, invalid value, impossible design), \
1 failed run."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Widest terminal table in characters (0: no limit); wider tables wrap their headers and
    /// split into blocks of columns.
    #[arg(long, global = true, default_value_t = output::DEFAULT_WIDTH)]
    width: usize,
}

#[derive(Subcommand)]
enum Command {
    /// Write a commented starter scenario (a drive in SI units, a move, structures A, B with the
    /// observer, C and A with friction feedforward) to edit into your own drive.
    #[command(
        after_help = "Example:\n  stiction init my-axis.toml\n  stiction simulate my-axis.toml --out out/my-axis"
    )]
    Init {
        /// The file to write; an existing file is never overwritten.
        #[arg(default_value = "drive.toml")]
        file: PathBuf,
    },
    /// Per structure: Table I parameters, TS, polynomial beside its target, continuous and exact
    /// discrete poles, largest |z|, noise gain, low-frequency stiffness.
    #[command(after_help = "Example:\n  stiction design scenarios/position-step.toml --json")]
    Design {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Simulate every structure: DIR/<structure>.csv, DIR/metrics.json, DIR/<scenario>.svg and
    /// the loop and friction figures (DIR/<scenario>.poles.svg, ...).
    #[command(
        after_help = "Example:\n  stiction simulate scenarios/reversal.toml --out out/reversal"
    )]
    Simulate {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Output directory (replaced atomically; nothing written on failure). An existing
        /// non-empty folder is replaced only if stiction wrote it (it holds .stiction-output).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
        /// No tables on the terminal: only errors (the files are written as usual).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run scenarios (default: the built-in study) and write DIR/report.html, DIR/metrics.json
    /// and five SVG figures per scenario.
    #[command(
        after_help = "Examples:\n  stiction compare --out out\n  stiction compare scenarios/load-step.toml --out out/load"
    )]
    Compare {
        /// Scenario files; none: the built-in study.
        files: Vec<PathBuf>,
        /// Output directory (replaced atomically; nothing written on failure). An existing
        /// non-empty folder is replaced only if stiction wrote it (it holds .stiction-output).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
        /// No tables on the terminal: only errors (the files are written as usual).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Sweep numeric keys of a scenario over a grid or seeded draws, every structure at every
    /// point: DIR/points.csv, DIR/points.parquet, DIR/summary.json, heat maps, DIR/report.html.
    #[command(after_help = "Examples:\n  \
stiction sweep drive.toml --param drive.tm_error=-0.3:0.3:7 --param friction.static=0.05:0.2:4 --out sw\n  \
stiction sweep drive.toml --param friction.static=uniform:0.05:0.2 --samples 1000 --seed 1 --out mc\n  \
stiction sweep drive.toml --param drive.tm_error=-0.3:0.3:61 --shard 0/4 --out part0\n\n\
A grid START:STOP:N has N values from START to STOP, both included (N = 1: START). Keys as \
written in the file (structure[N] counts from 1). At most 1e6 points.")]
    Sweep {
        /// Scenario file (TOML or JSON).
        file: PathBuf,
        /// KEY=START:STOP:N (a grid), KEY=uniform:LO:HI or KEY=normal:MEAN:STD (seeded draws);
        /// repeat for more keys.
        #[arg(long = "param", required = true)]
        params: Vec<String>,
        /// Draws per grid point (with a uniform or normal parameter).
        #[arg(long)]
        samples: Option<usize>,
        /// Seed of the draws (default 1).
        #[arg(long)]
        seed: Option<u64>,
        /// Metric of the summary and the heat maps (default: the scenario's headline).
        #[arg(long)]
        metric: Option<String>,
        /// Run only part I of N (0 <= I < N): the points i with i mod N = I.
        #[arg(long)]
        shard: Option<String>,
        /// Output directory (replaced atomically, as for simulate).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
        /// No table on the terminal: only errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Merge the outputs of every shard of one sweep into the outputs of one unsharded run.
    #[command(after_help = "Example:\n  stiction merge part0 part1 part2 part3 --out sw")]
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory (replaced atomically, as for simulate).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
        /// No table on the terminal: only errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Every structure of a scenario run as a lab record would log it: DIR/<structure>.csv
    /// (t, reference, position as measured, control and injected in controller units).
    #[command(after_help = "Example:\n  stiction record examples/axis/lab.toml --out records")]
    Record {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Output directory (replaced atomically, as for simulate).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
    },
    /// Simulate a recorded experiment with a drive model and compare: DIR/replay.json (relative
    /// errors), DIR/replay.csv, DIR/replay.svg.
    #[command(
        after_help = "Example:\n  stiction replay examples/axis/run1.toml --model ident/model.toml --out replay"
    )]
    Replay {
        /// Experiment file (TOML).
        experiment: PathBuf,
        /// Drive model file (TOML; `stiction identify` writes one).
        #[arg(long)]
        model: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
    },
    /// Identify the drive and its friction from an experiment: DIR/model.toml (a drive model for
    /// scenarios and replays), DIR/identification.json, DIR/report.html.
    #[command(
        after_help = "Examples:\n  stiction identify examples/axis/run1.toml --out ident\n  stiction identify examples/axis/run1.toml --validate examples/axis/run2.toml --out ident"
    )]
    Identify {
        /// Experiment file (TOML).
        experiment: PathBuf,
        /// Another experiment of the same axis to replay the identified model on.
        #[arg(long)]
        validate: Option<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it is a non-empty folder stiction did not write.
        #[arg(long)]
        force: bool,
    },
    /// The interactive workbench in a browser: an HTTP server with the page and its JSON API
    /// (see the README's "stiction serve"); prints the address, runs until Ctrl-C.
    #[command(
        after_help = "Examples:\n  stiction serve\n  stiction serve --port 0   # a free port"
    )]
    Serve {
        /// Port (0: a free one, printed).
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Address to listen on: loopback unless another is asked for.
        #[arg(long, default_value = "127.0.0.1")]
        bind: std::net::IpAddr,
    },
    /// Print the JSON Schema of the scenario format (for editors: see the README).
    #[command(after_help = "Example:\n  stiction schema > stiction.schema.json")]
    Schema {
        /// The schema of the experiment format instead.
        #[arg(long)]
        experiment: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    output::set_width(cli.width);
    let r = match cli.command {
        None => compare(&[], Path::new("out"), false, false),
        Some(Command::Init { file }) => init(&file),
        Some(Command::Design { file, json }) => design(&file, json),
        Some(Command::Simulate {
            file,
            out,
            force,
            quiet,
        }) => simulate(&file, &out, force, quiet),
        Some(Command::Compare {
            files,
            out,
            force,
            quiet,
        }) => compare(&files, &out, force, quiet),
        Some(Command::Sweep {
            file,
            params,
            samples,
            seed,
            metric,
            shard,
            out,
            force,
            quiet,
        }) => sweep::sweep(&sweep::SweepArgs {
            file: &file,
            params: &params,
            samples,
            seed,
            metric: metric.as_deref(),
            shard: shard.as_deref(),
            out: &out,
            force,
            quiet,
        })
        .and_then(|s| if quiet { Ok(()) } else { print(&s) }),
        Some(Command::Merge {
            dirs,
            out,
            force,
            quiet,
        }) => sweep::merge(&dirs, &out, force).and_then(|s| if quiet { Ok(()) } else { print(&s) }),
        Some(Command::Record { file, out, force }) => {
            lab::record(&file, &out, force).and_then(|s| print(&s))
        }
        Some(Command::Replay {
            experiment,
            model,
            out,
            force,
        }) => lab::replay(&experiment, &model, &out, force).and_then(|s| print(&s)),
        Some(Command::Identify {
            experiment,
            validate,
            out,
            force,
        }) => lab::identify(&experiment, validate.as_deref(), &out, force).and_then(|s| print(&s)),
        Some(Command::Serve { port, bind }) => serve(bind, port),
        Some(Command::Schema { experiment }) => serde_json::to_string_pretty(&if experiment {
            input::experiment_schema()
        } else {
            stiction_workbench::schema()
        })
        .map_err(|e| Failure::Run(e.to_string()))
        .and_then(|s| print(&format!("{s}\n"))),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {f}");
            ExitCode::from(f.code() as u8)
        }
    }
}

fn serve(bind: std::net::IpAddr, port: u16) -> Result<(), Failure> {
    let limits = stiction_server::Limits::default();
    stiction_server::serve_blocking(bind, port, limits, |addr| {
        let _ = print(&format!(
            "stiction serve: http://{addr}/ (Ctrl-C stops it)\n"
        ));
    })
    .map_err(|e| Failure::Run(e.to_string()))
}

fn print(s: &str) -> Result<(), Failure> {
    let mut o = std::io::stdout().lock();
    o.write_all(s.as_bytes())
        .and_then(|_| o.flush())
        .map_err(|e| Failure::Run(format!("cannot write to stdout: {e}")))
}

fn design(file: &Path, json: bool) -> Result<(), Failure> {
    let sc = input::load(file)?;
    let mut designs = Vec::new();
    // The checks of a run (an unstable loop of explicit gains is refused): a design shown is
    // one `simulate` runs.
    for i in 0..sc.structures.len() {
        designs.push(
            sc.prepare(i)
                .map_err(|e| Failure::Input(format!("{}: {e}", file.display())))?,
        );
    }
    // One analysis per structure (design_json runs analyze()), shared by both outputs.
    let values: Vec<serde_json::Value> = sc
        .structures
        .iter()
        .zip(&designs)
        .map(|(s, d)| export::design_json(&s.name, d, &sc.units))
        .collect();
    if json {
        let v = serde_json::json!({
            "scenario": sc.name,
            "mode": export::mode_name(&sc),
            "structures": values,
        });
        let mut s = serde_json::to_string_pretty(&v).map_err(|e| Failure::Run(e.to_string()))?;
        s.push('\n');
        return print(&s);
    }
    let mut s = format!("{} ({} mode)\n\n", sc.name, export::mode_name(&sc));
    if !sc.units.is_per_unit() {
        s.push_str(&format!(
            "units: position {}, speed {}, torque {}\n\n",
            sc.units.position_unit(),
            sc.units.speed_unit(),
            sc.units.torque_unit()
        ));
    }
    let refs: Vec<&stiction_design::Design> = designs.iter().collect();
    let (header, rows) = output::design_table(&sc, &refs, &values);
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    s.push_str(&output::table(&header, &rows));
    for (st, (d, v)) in sc.structures.iter().zip(designs.iter().zip(&values)) {
        let c = &d.coefficients;
        let own = c.form != stiction_design::SpeedControllerForm::Ip
            || c.speed_filter.is_some()
            || c.output_gain != 1.0;
        let controller = if own {
            output::hang(
                "  controller:               ",
                &format!(
                    "{} form, speed {}, output gain {} (the table's gains are torque gains: \
                     controller gains times the output gain)",
                    export::form_name(c.form),
                    c.speed_filter.map_or("by eq. (1)".to_string(), |f| format!(
                        "by a FIR filter {:?} on the position",
                        f.coefficients()
                    )),
                    c.output_gain
                ),
                " ",
            )
        } else {
            String::new()
        };
        let or_dash = |t: String| if t.is_empty() { "-".to_string() } else { t };
        s.push_str(&format!("\n{}\n{controller}", st.name));
        for (label, list) in [
            (
                "polynomial (ascending s): ",
                or_dash(fmt_list(&d.polynomial)),
            ),
            ("target A(s):              ", or_dash(fmt_list(&d.target))),
            (
                "continuous poles (1/s):   ",
                or_dash(fmt_poles(v.get("continuous_poles"))),
            ),
            (
                "discrete poles:           ",
                fmt_poles(v.get("discrete_poles")),
            ),
        ] {
            s.push_str(&output::hang(&format!("  {label}"), &list, ", "));
        }
    }
    print(&s)
}

/// The structure's filter time constants as `TF1 = 0.002` (`-` for none), MODEL.md's symbols.
fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.6e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_poles(v: Option<&serde_json::Value>) -> String {
    let Some(a) = v.and_then(|v| v.as_array()) else {
        return "-".into();
    };
    a.iter()
        .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
        .map(|(re, im)| {
            if im == 0.0 {
                format!("{re:.5}")
            } else {
                format!("{re:.5}{im:+.5}j")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The starter scenario of `stiction init`.
const STARTER: &str = include_str!("starter.toml");

/// Writes the starter scenario to `file`, which must not exist yet.
fn init(file: &Path) -> Result<(), Failure> {
    // `create_new`: an existing file (or one created meanwhile) is never replaced.
    let mut f = match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(file)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(Failure::Input(format!(
                "{} already exists; stiction init never overwrites a file: give another name \
                 (stiction init my-drive.toml) or remove it first",
                file.display()
            )));
        }
        Err(e) => {
            return Err(Failure::Input(format!(
                "cannot create {}: {e}",
                file.display()
            )));
        }
    };
    f.write_all(STARTER.as_bytes())
        .and_then(|_| f.flush())
        .map_err(|e| Failure::Run(format!("cannot write {}: {e}", file.display())))?;
    let stem = file
        .file_stem()
        .map_or("drive".into(), |s| s.to_string_lossy().into_owned());
    print(&format!(
        "wrote {f}: a starter scenario (a 3000 rpm servo drive in SI units, a slow move, \
         structures A, B observer, C, A + friction feedforward)\nedit the keys marked EDIT, \
         then:\n  stiction design {f}\n  stiction simulate {f} --out out/{stem}\n",
        f = file.display()
    ))
}

fn simulate(file: &Path, out: &Path, force: bool, quiet: bool) -> Result<(), Failure> {
    let (sc, inputs) = input::load_with_sources(file)?;
    let dest = output::Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    // Every bad input (designs included) is found before the output folder is touched. The CSVs
    // are then streamed into it as the runs finish; each run keeps only a trace reduced to what
    // the figure shows.
    let prepared = prepare(vec![sc])?;
    let staging = dest.begin()?;
    let finish = |sc: &Scenario, r: StructureResult| {
        staging.stream(&format!("{}.csv", slug(&r.run.structure)), |w| {
            export::write_csv(w, sc, &r)
        })?;
        Ok(plot::keep_for_plot(sc, r))
    };
    let results = run_prepared(prepared, &finish, quiet)?;
    let sr = &results[0];
    let figures = plot::figures(sr).map_err(Failure::Run)?;
    staging.stream("metrics.json", |w| {
        serde_json::to_writer_pretty(&mut *w, &export::scenario_json(sr))?;
        w.write_all(b"\n")
    })?;
    for f in &figures {
        staging.write(&f.file, f.svg.as_bytes())?;
    }
    staging.commit()?;
    if quiet {
        return Ok(());
    }
    print(&format!(
        "{}\n{}\nall metrics\n{}\nwrote {} files to {}\n",
        sr.scenario.name,
        output::main_table(sr),
        output::all_metrics_table(sr),
        sr.structures.len() + 1 + figures.len(),
        out.display()
    ))
}

fn compare(files: &[PathBuf], out: &Path, force: bool, quiet: bool) -> Result<(), Failure> {
    let mut scenarios: Vec<Scenario> = Vec::new();
    let mut inputs: Vec<PathBuf> = Vec::new();
    if files.is_empty() {
        scenarios = study::builtin()?;
    }
    for f in files {
        let (sc, read) = input::load_with_sources(f)?;
        scenarios.push(sc);
        inputs.extend(read);
    }
    let dest = output::Out {
        dir: out,
        force,
        inputs: &inputs,
    };
    dest.check()?;
    // Every bad input (names, designs) is found before any run starts.
    let prepared = prepare(scenarios)?;
    let results = run_prepared(prepared, &|sc, r| Ok(plot::keep_for_plot(sc, r)), quiet)?;
    // Figures in parallel too (each is independent); collected in order.
    use rayon::prelude::*;
    let figures: Vec<Vec<plot::Figure>> = results
        .par_iter()
        .map(plot::figures)
        .collect::<Result<_, _>>()
        .map_err(Failure::Run)?;
    let mut files_out: Vec<(String, Vec<u8>)> = Vec::new();
    for f in figures.iter().flatten() {
        files_out.push((f.file.clone(), f.svg.clone().into_bytes()));
    }
    let js = serde_json::json!({
        "scenarios": results.iter().map(export::scenario_json).collect::<Vec<_>>(),
    });
    let mut js = serde_json::to_string_pretty(&js).map_err(|e| Failure::Run(e.to_string()))?;
    js.push('\n');
    files_out.push(("metrics.json".into(), js.into_bytes()));
    files_out.push((
        "report.html".into(),
        report::html(&results, &figures).into_bytes(),
    ));
    dest.write(&files_out)?;
    if quiet {
        return Ok(());
    }
    let mut s = String::new();
    for sr in &results {
        s.push_str(&format!("{}\n", report::labelled(&sr.scenario.name)));
        s.push_str(&output::main_table(sr));
        s.push_str("\nall metrics\n");
        s.push_str(&output::all_metrics_table(sr));
        s.push('\n');
    }
    s.push_str(&output::study_table(&results));
    s.push_str(&format!("report: {}\n", out.join("report.html").display()));
    print(&s)
}
