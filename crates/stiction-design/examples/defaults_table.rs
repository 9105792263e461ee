//! Prints the default design of every structure and estimator in both modes, with the exact-loop
//! figures (the table of the README).
use stiction_design::*;

fn main() -> Result<(), DesignError> {
    let drive = Drive::default();
    println!(
        "| mode | structure | filter (ms) | Km | Te (ms) | TI (s) | Kw | Ka | max abs(z) | dominant zeta | least zeta | overshoot % | noise gain | LF stiffness |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in Structure::ALL {
            let d = design(&DesignRequest::new(drive, mode, s))?;
            let a = analyze(&d)?;
            let f = d.filters;
            let filt =
                f.tf.or(f.tf1)
                    .or(f.tf2)
                    .or(f.teo)
                    .map_or("-".to_string(), |v| format!("{:.0}", v * 1e3));
            println!(
                "| {:?} | {} | {} | {:.2} | {:.3} | {:.4e} | {:.2} | {} | {:.5} | {:.3} | {:.3} | {:.2} | {:.4e} | {:.4e} |",
                mode,
                s.name(),
                filt,
                d.tuning.km,
                d.tuning.te * 1e3,
                d.tuning.ti,
                d.tuning.kw,
                d.tuning.ka.map_or("-".into(), |k| format!("{k:.2}")),
                d.check.max_pole_magnitude,
                d.check.dominant_damping,
                d.check.least_damping,
                a.step.overshoot_percent,
                a.noise_gain,
                a.stiffness.low_frequency
            );
        }
    }
    Ok(())
}
