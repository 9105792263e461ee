//! The Levenberg-Marquardt wrapper: exact fits, counted and bounded evaluations, errors.

use std::cell::Cell;

use nalgebra::DMatrix;
use stiction_identify::{FitError, FitOptions, Termination, fit, fit_batched, solve};

fn decay(t: &[f64], a: f64, b: f64) -> Vec<f64> {
    t.iter().map(|t| a * (-b * t).exp()).collect()
}

#[test]
fn exact_data_are_fitted_and_every_evaluation_counted() {
    let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.1).collect();
    let y = decay(&t, 3.0, 0.49);
    let calls = Cell::new(0usize);
    let res = fit(
        |p: &[f64], r: &mut [f64]| -> Result<(), ()> {
            calls.set(calls.get() + 1);
            for ((ri, ti), yi) in r.iter_mut().zip(&t).zip(&y) {
                *ri = p[0] * (-p[1] * p[1] * ti).exp() - yi;
            }
            Ok(())
        },
        &[1.0, 0.2],
        t.len(),
        &FitOptions::default(),
    )
    .unwrap();
    assert!(
        (res.x[0] - 3.0).abs() < 1e-9 && (res.x[1].abs() - 0.7).abs() < 1e-9,
        "{:?}",
        res.x
    );
    assert_eq!(res.evaluations, calls.get());
    assert!(res.evaluations <= 1000);
    assert!(res.residual_norm < 1e-9);
    assert_ne!(res.termination, Termination::MaxEvaluations);
}

#[test]
fn linear_model_std_equals_least_squares_std() {
    // For residuals linear in x the forward-difference Jacobian is exact to rounding, so the
    // std must equal the QR least-squares std (1e-5: difference steps of 1.5e-8 relative).
    let n = 30;
    let w = DMatrix::from_fn(n, 3, |i, j| ((i * (j + 2)) as f64 * 0.37).sin() + j as f64);
    let y: Vec<f64> = (0..n)
        .map(|i| (i as f64 * 0.9).cos() + 0.1 * i as f64)
        .collect();
    let ls = solve(&w, &y).unwrap();
    let res = fit(
        |p: &[f64], r: &mut [f64]| -> Result<(), ()> {
            for (i, ri) in r.iter_mut().enumerate() {
                *ri = (0..3).map(|j| w[(i, j)] * p[j]).sum::<f64>() - y[i];
            }
            Ok(())
        },
        &[0.0, 0.0, 0.0],
        n,
        &FitOptions::default(),
    )
    .unwrap();
    for j in 0..3 {
        assert!((res.x[j] - ls.theta[j]).abs() < 1e-8 * ls.theta[j].abs().max(1.0));
        let s = res.std[j].unwrap();
        assert!(
            (s - ls.std[j]).abs() < 1e-5 * ls.std[j],
            "{s} vs {}",
            ls.std[j]
        );
    }
}

#[test]
fn budget_is_never_exceeded() {
    let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.2).collect();
    let y = decay(&t, 3.0, 0.49);
    for max in [5, 6, 9, 17] {
        let calls = Cell::new(0usize);
        let res = fit(
            |p: &[f64], r: &mut [f64]| -> Result<(), ()> {
                calls.set(calls.get() + 1);
                for ((ri, ti), yi) in r.iter_mut().zip(&t).zip(&y) {
                    *ri = p[0] * (-p[1] * p[1] * ti).exp() - yi;
                }
                Ok(())
            },
            &[0.1, 5.0],
            t.len(),
            &FitOptions {
                max_evaluations: max,
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(
            calls.get() <= max && res.evaluations == calls.get(),
            "{max}: {}",
            calls.get()
        );
        if max <= 6 {
            // Start and one Jacobian (3) leave no evaluation for a step before the final
            // Jacobian's reserve (2).
            assert_eq!(res.termination, Termination::MaxEvaluations);
        }
        assert!(res.x.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn bounds_hold() {
    let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.2).collect();
    let y = decay(&t, 3.0, 0.49);
    let f = |p: &[f64], r: &mut [f64]| -> Result<(), ()> {
        for ((ri, ti), yi) in r.iter_mut().zip(&t).zip(&y) {
            *ri = p[0] * (-p[1] * p[1] * ti).exp() - yi;
        }
        Ok(())
    };
    let opts = FitOptions {
        lower: vec![0.0, 0.1],
        upper: vec![2.5, 2.0],
        ..FitOptions::default()
    };
    let res = fit(f, &[1.0, 1.0], t.len(), &opts).unwrap();
    assert!(res.x[0] <= 2.5 && res.x[0] > 2.4, "{:?}", res.x);
    assert!(res.x[1] >= 0.1 && res.x[1] <= 2.0);
    assert_eq!(res.std[0], None, "at its bound: no std");
    // Lower bound only and upper only.
    let opts = FitOptions {
        lower: vec![3.2, f64::NEG_INFINITY],
        upper: vec![],
        ..FitOptions::default()
    };
    let res = fit(f, &[4.0, 1.0], t.len(), &opts).unwrap();
    assert!(res.x[0] >= 3.2, "{:?}", res.x);
}

#[test]
fn batched_and_single_fits_are_identical() {
    let t: Vec<f64> = (0..25).map(|k| k as f64 * 0.15).collect();
    let y: Vec<f64> = decay(&t, 2.0, 1.69)
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.01 * (i as f64).sin())
        .collect();
    let one = |p: &[f64], r: &mut [f64]| {
        for ((ri, ti), yi) in r.iter_mut().zip(&t).zip(&y) {
            *ri = p[0] * (-p[1] * p[1] * ti).exp() - yi;
        }
    };
    let a = fit(
        |p: &[f64], r: &mut [f64]| -> Result<(), ()> {
            one(p, r);
            Ok(())
        },
        &[1.0, 1.0],
        25,
        &FitOptions::default(),
    )
    .unwrap();
    let batches = Cell::new(0usize);
    let b = fit_batched(
        |ps: &[f64], out: &mut [f64]| -> Result<(), ()> {
            batches.set(batches.get() + 1);
            for (p, r) in ps.chunks(2).zip(out.chunks_mut(25)) {
                one(p, r);
            }
            Ok(())
        },
        &[1.0, 1.0],
        25,
        &FitOptions::default(),
    )
    .unwrap();
    assert_eq!(a, b);
    assert!(
        batches.get() < b.evaluations,
        "Jacobian points come in batches"
    );
}

#[test]
fn errors_are_typed() {
    let opts = FitOptions::default();
    let nan = fit(
        |_: &[f64], r: &mut [f64]| -> Result<(), ()> {
            r[1] = f64::NAN;
            Ok(())
        },
        &[1.0],
        3,
        &opts,
    );
    assert!(matches!(
        nan,
        Err(FitError::NonFinite {
            evaluation: 1,
            index: 1,
            ..
        })
    ));
    let user = fit(|_: &[f64], _: &mut [f64]| Err("boom"), &[1.0], 3, &opts);
    assert_eq!(user.unwrap_err(), FitError::Residual("boom"));
    let ok = |_: &[f64], r: &mut [f64]| -> Result<(), ()> {
        r.fill(1.0);
        Ok(())
    };
    for (x0, m, o) in [
        (vec![], 3, opts.clone()),
        (vec![1.0], 0, opts.clone()),
        (vec![f64::NAN], 3, opts.clone()),
        (
            vec![1.0],
            3,
            FitOptions {
                max_evaluations: 2,
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                relative_step: 0.0,
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                tolerance: -1.0,
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                lower: vec![0.0, 0.0],
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                lower: vec![2.0],
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                lower: vec![0.0],
                upper: vec![1.0],
                ..opts.clone()
            },
        ),
        (
            vec![1.0],
            3,
            FitOptions {
                lower: vec![2.0],
                upper: vec![1.0],
                ..opts.clone()
            },
        ),
    ] {
        assert!(
            matches!(fit(ok, &x0, m, &o), Err(FitError::Invalid { .. })),
            "{x0:?} {m} {o:?}"
        );
    }
    // A constant residual: the parameter is not determined, so no std.
    let res = fit(ok, &[1.0], 3, &opts).unwrap();
    assert_eq!(res.std, vec![None]);
}
