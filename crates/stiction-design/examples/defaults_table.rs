//! Prints the default design of every structure and estimator in both modes with the figures of
//! its exact discrete loop: the table of the README (`cargo run --release --example defaults_table`).
use stiction_design::*;

fn main() -> Result<(), DesignError> {
    let drive = Drive::default();
    println!(
        "| mode | structure | filter (ms) | Km | Te (ms) | TI (s) | Kw | Ka | max abs(z) | dominant zeta | least zeta | overshoot % (cont. / discrete) | settling 2 % / Te | noise gain | stiffness at 0.1 rad/s | min stiffness |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for s in Structure::ALL {
            let d = design(&DesignRequest::new(drive, mode, s))?;
            let a = analyze(&d)?;
            let f = d.filters;
            let filt = f
                .tf
                .or(f.tf1)
                .or(f.tf2)
                .or(f.teo)
                .map_or("-".to_string(), |v| {
                    let name = match s {
                        Structure::DisturbanceObserver => "TF",
                        Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => "TF1",
                        Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => "TF2",
                        _ => "Teo",
                    };
                    format!("{name} = {:.0}", v * 1e3)
                });
            println!(
                "| {} | {} | {} | {:.2} | {:.3} | {:.4e} | {:.2} | {} | {:.5} | {:.3} | {:.3} | {:.2} / {:.3} | {:.2} | {:.4e} | {:.3e} | {:.3e} at {:.0} rad/s |",
                if mode == LoopMode::Speed {
                    "speed"
                } else {
                    "position"
                },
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
                a.continuous_step
                    .as_ref()
                    .map_or(f64::NAN, |c| c.overshoot_percent),
                a.step.overshoot_percent,
                a.step
                    .settling_time_2pc
                    .map_or(f64::NAN, |t| t / d.tuning.te),
                a.noise_gain,
                a.stiffness.low_frequency,
                a.stiffness.minimum,
                a.stiffness.omega_at_minimum,
            );
        }
    }
    Ok(())
}
