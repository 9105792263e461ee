use stiction_design::*;
fn main() {
    let drive = Drive::default();
    for mode in [LoopMode::Speed, LoopMode::Position] {
        println!("== {mode:?}");
        let show = |label: String, r: DesignRequest| match evaluate(&r) {
            Ok(d) => println!(
                "{label:40} te={:.4e} km={:.3} ts={:.2e} max|z|={:.5} dom_z={:.3} least_z={:.3}@{:.3}",
                d.tuning.te,
                d.tuning.km,
                d.tuning.ts,
                d.check.max_pole_magnitude,
                d.check.dominant_damping,
                d.check.least_damping,
                d.check.least_damped_magnitude
            ),
            Err(e) => println!("{label:40} ERR {e}"),
        };
        for s in Structure::ALL {
            show(
                format!("{} default", s.name()),
                DesignRequest::new(drive, mode, s),
            );
        }
        for km in [0.25, 0.5, 1.0, 2.0] {
            for est in EstimatorKind::ALL {
                let mut r = DesignRequest::new(drive, mode, Structure::AccelerationFeedback(est));
                r.km = Some(km);
                show(format!("B/{} km={km}", est.name()), r);
            }
        }
        for tf in [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0] {
            let mut r = DesignRequest::new(drive, mode, Structure::DisturbanceObserver);
            r.tf = Some(tf * 1e-3);
            show(format!("C tf={tf}ms"), r);
            for km in [0.5, 1.0, 2.0] {
                let mut r = DesignRequest::new(
                    drive,
                    mode,
                    Structure::AccelerationFeedback(EstimatorKind::FilteredDifference),
                );
                r.tf1 = Some(tf * 1e-3);
                r.km = Some(km);
                show(format!("B/9 tf1={tf}ms km={km}"), r);
                let mut r = DesignRequest::new(
                    drive,
                    mode,
                    Structure::AccelerationFeedback(EstimatorKind::DoubleDerivative),
                );
                r.tf2 = Some(tf * 1e-3);
                r.km = Some(km);
                show(format!("B/10 tf2={tf}ms km={km}"), r);
                let mut r = DesignRequest::new(
                    drive,
                    mode,
                    Structure::AccelerationFeedback(EstimatorKind::Observer),
                );
                r.teo = Some(tf * 1e-3);
                r.km = Some(km);
                show(format!("B/13 teo={tf}ms km={km}"), r);
            }
        }
    }
}
