//! Compares the TS rules on the exact discrete loop: each estimator's filter lag added to TS
//! (the crate's rule) or left out (TS = T + Tei), at the same Km. Prints the largest |z| and the
//! least damping of each (`cargo run --release --example ts_rule`).
use stiction_design::*;

fn main() -> Result<(), DesignError> {
    let drive = Drive::default();
    println!(
        "| mode | structure | filter (ms) | Km | with lag in TS: max abs(z) / least zeta | without: max abs(z) / least zeta |"
    );
    println!("|---|---|---|---|---|---|");
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let opt = DampingOptimum::for_mode(mode);
        for s in [
            Structure::AccelerationFeedback(EstimatorKind::FilteredDifference),
            Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative),
            Structure::AccelerationFeedback(EstimatorKind::Observer),
            Structure::DisturbanceObserver,
        ] {
            for n in [2.0, 4.0, 8.0] {
                let km = if s == Structure::DisturbanceObserver {
                    0.0
                } else {
                    0.5
                };
                let tf = n * drive.sample_time;
                let mut r = DesignRequest::new(drive, mode, s);
                match s {
                    Structure::DisturbanceObserver => r.tf = Some(tf),
                    Structure::AccelerationFeedback(EstimatorKind::FilteredDifference) => {
                        r.tf1 = Some(tf)
                    }
                    Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative) => {
                        r.tf2 = Some(tf)
                    }
                    _ => r.teo = Some(tf),
                }
                let base = drive.sample_time + drive.tei;
                let free = if km > 0.0 {
                    FreeParameter::Km(km)
                } else {
                    FreeParameter::None
                };
                let mut out = Vec::new();
                for ts in [base + tf, base] {
                    let t = table_one(mode, &opt, drive.tm, drive.tb, ts, free)?;
                    let mut q = r;
                    q.gains = Some(ExplicitGains::ip(t.ti, t.kw, t.km, t.ka));
                    let d = evaluate(&q)?;
                    out.push(format!(
                        "{:.4} / {:.3}",
                        d.check.max_pole_magnitude, d.check.least_damping
                    ));
                }
                println!(
                    "| {mode:?} | {} | {n} | {km} | {} | {} |",
                    s.name(),
                    out[0],
                    out[1]
                );
            }
        }
    }
    Ok(())
}
