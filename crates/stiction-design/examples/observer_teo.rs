//! The observer's `Teo` trade-off at `Km = 0.6`: noise gain (position noise to `m1R`) and dynamic
//! stiffness against `Teo`, beside A, B/ideal and B/difference
//! (`cargo run --release --example observer_teo`).
use stiction_design::*;
fn main() {
    let drive = Drive::default();
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let a = analyze(&design(&DesignRequest::new(drive, mode, Structure::Standard)).unwrap())
            .unwrap();
        println!(
            "{mode:?} A noise {:.3e} minstiff {:.3e}",
            a.noise_gain, a.stiffness.minimum
        );
        for n in [1, 2, 3, 4, 6, 8, 12, 16] {
            let mut r = DesignRequest::new(
                drive,
                mode,
                Structure::AccelerationFeedback(EstimatorKind::Observer),
            );
            r.km = Some(0.6);
            r.teo = Some(n as f64 * 1e-3);
            let d = design(&r).unwrap();
            let an = analyze(&d).unwrap();
            println!(
                "  teo={n}ms noise {:.3e} ({:.2}x A) minstiff {:.3e} at {:.0} lf {:.3e} maxz {:.4}",
                an.noise_gain,
                an.noise_gain / a.noise_gain,
                an.stiffness.minimum,
                an.stiffness.omega_at_minimum,
                an.stiffness.low_frequency,
                d.check.max_pole_magnitude
            );
        }
        for (k, s) in [
            (0.6, EstimatorKind::Ideal),
            (0.3, EstimatorKind::Difference),
        ] {
            let mut r = DesignRequest::new(drive, mode, Structure::AccelerationFeedback(s));
            r.km = Some(k);
            let an = analyze(&design(&r).unwrap()).unwrap();
            println!(
                "  {s:?} km={k} noise {:.3e} minstiff {:.3e}",
                an.noise_gain, an.stiffness.minimum
            );
        }
    }
}
