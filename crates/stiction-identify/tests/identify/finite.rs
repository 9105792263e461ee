//! No NaN or infinity ever comes out: on random inputs every function returns finite numbers or
//! a typed error, and never panics.

use nalgebra::DMatrix;
use proptest::prelude::*;
use stiction_identify::{
    BreakawayOptions, FitOptions, IdimOptions, RigidModel, Sos, StaticPoint, StretchOptions,
    breakaway, constant_speed_points, decimate, fit, fit_stribeck, idim_ls, solve, sosfiltfilt,
};

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -10.0..10.0f64,
        2 => -1e6..1e6f64,
        1 => Just(0.0),
        1 => -1e300..1e300f64,
        1 => any::<f64>(),
    ]
}

fn signal(max: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(value(), 0..max)
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn idim_is_finite_or_an_error(
        pos in signal(600),
        force in signal(600),
        walk in prop::collection::vec(-1.0..1.0f64, 300..600),
        use_walk in any::<bool>(),
        lowpass in 1.0..600.0f64,
        order in 0usize..8,
        decimation in 0usize..15,
        asym in any::<bool>(),
        edge in prop::option::of(0usize..300),
        band in prop::option::of(-0.1..1.0f64),
    ) {
        // Either random samples or a random walk (a plausible motion).
        let (p, f) = if use_walk {
            let mut x = 0.0;
            let p: Vec<f64> = walk.iter().map(|d| { x += d * 1e-3; x }).collect();
            let f: Vec<f64> = walk.iter().map(|d| 3.0 * d).collect();
            (p, f)
        } else {
            (pos, force)
        };
        let o = IdimOptions {
            lowpass_hz: lowpass,
            lowpass_order: order,
            decimation,
            model: if asym { RigidModel::Asymmetric } else { RigidModel::Symmetric },
            edge_samples: edge,
            speed_deadband: band,
            ..IdimOptions::new(1e-3)
        };
        if let Ok(r) = idim_ls(&p, &f, &o) {
            for e in &r.parameters {
                prop_assert!(e.value.is_finite() && e.std.is_finite());
                prop_assert!(e.rel_std_percent.is_none_or(f64::is_finite));
            }
            prop_assert!(r.condition_number.is_finite() && r.relative_error_percent.is_finite());
            prop_assert!(r.sigma.is_finite() && r.speed_deadband.is_finite());
            for c in [&r.speed, &r.acceleration, &r.force, &r.force_model] {
                prop_assert!(finite(c));
            }
        }
    }

    #[test]
    fn filters_are_finite_or_an_error(x in signal(300), order in 0usize..18, fc in -10.0..600.0f64, q in 0usize..20) {
        if let Ok(sos) = Sos::butterworth_lowpass(order, fc, 1000.0) {
            prop_assert!(sos.sections().iter().all(|s| finite(s)));
            if let Ok(y) = sosfiltfilt(&sos, &x) {
                prop_assert!(finite(&y) && y.len() == x.len());
            }
        }
        if let Ok(y) = decimate(&x, q) {
            prop_assert!(finite(&y) && y.len() == x.len().div_ceil(q));
        }
    }

    #[test]
    fn least_squares_is_finite_or_an_error(rows in 0usize..30, cols in 0usize..5, data in signal(200)) {
        let mut it = data.iter().copied().cycle();
        if data.is_empty() { return Ok(()); }
        let w = DMatrix::from_fn(rows, cols, |_, _| it.next().unwrap());
        let y: Vec<f64> = (0..rows).map(|_| it.next().unwrap()).collect();
        if let Ok(s) = solve(&w, &y) {
            prop_assert!(finite(&s.theta) && finite(&s.std) && finite(&s.residual));
            prop_assert!(finite(s.covariance.as_slice()) && s.sigma2.is_finite());
            prop_assert!(s.condition_number.is_finite() && s.relative_error_percent.is_finite());
            prop_assert!(s.rel_std_percent.iter().all(|r| r.is_none_or(f64::is_finite)));
        }
    }

    #[test]
    fn static_map_is_finite_or_an_error(v in signal(400), a in signal(400), f in signal(400), dur in 0.0..0.05f64) {
        let n = v.len().min(a.len()).min(f.len());
        let o = StretchOptions { min_duration: dur, ..StretchOptions::new(1e-3) };
        if let Ok(pts) = constant_speed_points(&v[..n], &a[..n], &f[..n], &o) {
            for p in &pts {
                prop_assert!(p.speed.is_finite() && p.force.is_finite());
            }
        }
        let pts: Vec<StaticPoint> = v.iter().zip(&f).map(|(&s, &g)| StaticPoint { speed: s, force: g, start: 0, samples: 1 }).collect();
        if let Ok(fit) = fit_stribeck(&pts[..pts.len().min(40)]) {
            prop_assert!(fit.residual_norm.is_finite());
            for e in &fit.parameters {
                prop_assert!(e.value.is_finite() && e.std.is_none_or(f64::is_finite));
                prop_assert!(e.rel_std_percent.is_none_or(f64::is_finite));
            }
        }
        if let Ok(b) = breakaway(&v[..n], &f[..n], &BreakawayOptions { rest_duration: 0.002, ..BreakawayOptions::new(1e-3) }) {
            prop_assert!(b.events.iter().all(|e| e.force.is_finite()) && b.rest_band.is_finite());
        }
    }

    #[test]
    fn lm_is_finite_or_an_error(x0 in prop::collection::vec(value(), 1..4), c in signal(20), max in 0usize..60) {
        if c.is_empty() { return Ok(()); }
        let m = c.len();
        let o = FitOptions { max_evaluations: max, ..FitOptions::default() };
        let res = fit(|p: &[f64], r: &mut [f64]| -> Result<(), ()> {
            for (i, ri) in r.iter_mut().enumerate() {
                *ri = p.iter().enumerate().map(|(j, pj)| pj.powi(j as i32 + 1) * (i as f64 + 1.0).powi(j as i32)).sum::<f64>() - c[i];
            }
            Ok(())
        }, &x0, m, &o);
        if let Ok(r) = res {
            prop_assert!(finite(&r.x) && finite(&r.residuals) && r.residual_norm.is_finite());
            prop_assert!(r.std.iter().all(|s| s.is_none_or(f64::is_finite)));
            prop_assert!(r.evaluations <= max);
        }
    }
}
