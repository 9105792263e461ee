//! The torque-noise budget on the two drives of the built-in study whose measurement is not ideal
//! (`scenarios/position-move.toml`: T = 2 ms, quantum 2e-6; `scenarios/virtual-lab.toml`: design
//! TM = 0.12 s, TB = 0.02 s, quantum 1e-4, noise 2.5e-5): the defaults of (9) and (10) without a
//! budget and with the default one (structure A's noise), and how a tighter budget trades
//! stiffness for noise. The table of the README (`cargo run --release --example noise_budget`).
use stiction_design::defaults::torque_noise_budget;
use stiction_design::*;

fn main() -> Result<(), DesignError> {
    let drives = [
        (
            "position move",
            Drive {
                tm: 0.1,
                tb: 1.0,
                tei: 5e-4,
                sample_time: 2e-3,
            },
            2e-6,
            0.0,
        ),
        (
            "virtual laboratory",
            Drive {
                tm: 0.12,
                tb: 0.02,
                tei: 5e-4,
                sample_time: 1e-3,
            },
            1e-4,
            2.5e-5,
        ),
    ];
    println!(
        "| drive | structure | budget | filter (ms) | Km | Ka/TI (1/s) | sigma_m1R (p.u.) | / A's |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, drive, q, n) in drives {
        let request = |s: Structure, budget: Option<f64>| {
            let mut r = DesignRequest::new(drive, LoopMode::Position, s);
            r.encoder_quantum = Some(q);
            r.position_noise = Some(n);
            r.torque_noise_budget = budget;
            r
        };
        let noise = |d: &Design| {
            d.closed_loop()?
                .torque_noise_rms(d.request.position_noise_rms())
        };
        let a = design(&request(Structure::Standard, None))?;
        let a_noise = noise(&a)?;
        let row = |s: &str, budget: &str, d: &Design| -> Result<(), DesignError> {
            let f = d.filters.tf1.or(d.filters.tf2);
            let sigma = noise(d)?;
            println!(
                "| {name} | {s} | {budget} | {} | {:.2} | {:.3e} | {:.4} | {:.2} |",
                f.map_or("-".into(), |v| format!("{:.0}", v * 1e3)),
                d.tuning.km,
                d.tuning.ka.unwrap_or(1.0) / d.tuning.ti,
                sigma,
                sigma / a_noise
            );
            Ok(())
        };
        row("A", "-", &a)?;
        for e in [
            EstimatorKind::FilteredDifference,
            EstimatorKind::DoubleDerivative,
        ] {
            let s = Structure::AccelerationFeedback(e);
            let opt = DampingOptimum::for_mode(LoopMode::Position);
            let default = torque_noise_budget(&request(s, None), &opt)?.unwrap_or(f64::NAN);
            row(&s.name(), "none", &design(&request(s, Some(f64::MAX)))?)?;
            row(
                &s.name(),
                &format!("A's, {default:.4}"),
                &design(&request(s, None))?,
            )?;
            let b = 0.5 * a_noise;
            row(
                &s.name(),
                &format!("0.5 A's, {b:.4}"),
                &design(&request(s, Some(b)))?,
            )?;
        }
    }
    Ok(())
}
