//! `stiction`: design, analysis, simulation and comparison of friction compensation.

use stiction_sim::metrics::{self, MetricsConfig};
use stiction_sim::scenario;

fn main() -> anyhow::Result<()> {
    let sc = scenario::default_step(0.001);
    sc.validate()?;
    println!("{}", sc.name);
    for i in 0..sc.structures.len() {
        let run = match sc.run(i) {
            Ok(r) => r,
            Err(e) => {
                println!("{:<24} {e}", sc.structures[i].name);
                continue;
            }
        };
        let m = metrics::compute(
            &run.trace,
            &MetricsConfig {
                mode: sc.mode,
                window_start: 0.5 * sc.duration,
                load_step: None,
                stick_speed: metrics::DEFAULT_STICK_SPEED,
                tb: sc.plant.tb,
            },
        );
        let t = &run.design.tuning;
        println!(
            "{:<24} Te={:.3e} TI={:.3e} Kw={:.4} Km={:.3} Ka={:.2} max|z|={:.4} final_err={:.3e} stick={} IAE={:.3e}",
            run.structure,
            t.te,
            t.ti,
            t.kw,
            t.km,
            t.ka.unwrap_or(f64::NAN),
            run.design.check.max_pole_magnitude,
            m.final_error,
            m.stick_phases,
            m.iae
        );
    }
    Ok(())
}
