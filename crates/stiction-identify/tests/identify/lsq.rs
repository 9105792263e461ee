//! Least squares against exact solutions and Monte Carlo statistics.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use stiction_identify::{IdentError, solve, solve_named};

fn regressor(rows: usize, seed: u64) -> DMatrix<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Columns of very different scales (like acceleration, speed, sign, 1).
    let scales = [50.0, 2.0, 1.0, 0.1];
    DMatrix::from_fn(rows, 4, |_, j| {
        scales[j] * (rng.random_range(-1.0..1.0) + (j == 3) as u8 as f64)
    })
}

#[test]
fn noise_free_data_give_the_parameters_to_rounding() {
    let theta = [2.5, -8.0, 3.0, 0.7];
    for seed in 0..20 {
        let w = regressor(200, seed);
        let y: Vec<f64> = (0..200)
            .map(|i| (0..4).map(|j| w[(i, j)] * theta[j]).sum())
            .collect();
        let s = solve(&w, &y).unwrap();
        for (got, want) in s.theta.iter().zip(theta) {
            // Scaled condition below 10, column scales 500 apart: rounding of y well below
            // 1e-12 relative.
            assert!((got - want).abs() <= 1e-12 * want.abs(), "{:?}", s.theta);
        }
        assert!(s.relative_error_percent < 1e-12);
        assert!(s.condition_number > 1e2 && s.scaled_condition_number < 10.0);
    }
}

#[test]
fn reported_std_matches_monte_carlo_and_three_sigma_coverage() {
    // Fixed W, 4000 noise draws: the sample std of each estimate (relative error about
    // 1/sqrt(2 * 4000) = 1.1 %) agrees with the reported std (itself from sigma^2, 0.7 % per draw
    // with 196 dof, averaged) within 10 %; 99.73 % of the estimates fall within 3 reported std
    // (binomial std of the fraction 0.08 %): at least 99.3 %.
    let theta = [2.5, -8.0, 3.0, 0.7];
    let w = regressor(200, 99);
    let clean: Vec<f64> = (0..200)
        .map(|i| (0..4).map(|j| w[(i, j)] * theta[j]).sum())
        .collect();
    let normal = Normal::new(0.0, 0.3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let trials = 4000;
    let mut est: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(trials)).collect();
    let mut reported = [0.0; 4];
    let mut inside = 0usize;
    for _ in 0..trials {
        let y: Vec<f64> = clean.iter().map(|c| c + normal.sample(&mut rng)).collect();
        let s = solve(&w, &y).unwrap();
        for j in 0..4 {
            est[j].push(s.theta[j]);
            reported[j] += s.std[j] / trials as f64;
            if (s.theta[j] - theta[j]).abs() <= 3.0 * s.std[j] {
                inside += 1;
            }
        }
    }
    for j in 0..4 {
        let mean = est[j].iter().sum::<f64>() / trials as f64;
        let var = est[j].iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (trials - 1) as f64;
        let ratio = var.sqrt() / reported[j];
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "column {j}: Monte Carlo / reported std = {ratio}"
        );
    }
    let coverage = inside as f64 / (4 * trials) as f64;
    assert!(coverage >= 0.993, "3-sigma coverage {coverage}");
}

#[test]
fn covariance_is_sigma2_times_inverse_normal_matrix() {
    let w = regressor(50, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let y: Vec<f64> = (0..50).map(|_| rng.random_range(-1.0..1.0)).collect();
    let s = solve(&w, &y).unwrap();
    // Independent: normal equations (fine for this well-scaled check at 1e-8).
    let wtw = w.transpose() * &w;
    let inv = wtw.try_inverse().unwrap();
    let e2: f64 = s.residual.iter().map(|e| e * e).sum();
    assert!((s.sigma2 - e2 / 46.0).abs() <= 1e-12 * s.sigma2);
    for i in 0..4 {
        for j in 0..4 {
            let want = s.sigma2 * inv[(i, j)];
            assert!((s.covariance[(i, j)] - want).abs() <= 1e-8 * want.abs().max(1e-300));
        }
        assert!((s.std[i] - s.covariance[(i, i)].sqrt()).abs() <= 1e-14 * s.std[i]);
    }
}

#[test]
fn zero_estimate_has_no_relative_std() {
    let w = regressor(20, 5);
    let s = solve(&w, &[0.0; 20]).unwrap();
    assert!(s.theta.iter().all(|t| *t == 0.0));
    assert!(s.rel_std_percent.iter().all(Option::is_none));
    assert_eq!(s.relative_error_percent, 0.0);
}

#[test]
fn rank_deficiency_names_the_column() {
    let mut w = regressor(30, 6);
    for i in 0..30 {
        w[(i, 2)] = 3.0 * w[(i, 0)] - w[(i, 1)];
    }
    let y = vec![1.0; 30];
    match solve_named(&w, &y, &["a", "b", "c", "d"]).unwrap_err() {
        IdentError::RankDeficient { column, name, .. } => {
            assert_eq!((column, name.as_str()), (2, "c"))
        }
        e => panic!("{e}"),
    }
    let mut z = regressor(30, 6);
    z.column_mut(1).fill(0.0);
    match solve(&z, &y).unwrap_err() {
        IdentError::RankDeficient {
            column,
            name,
            reason,
        } => {
            assert_eq!((column, name.as_str()), (1, "column 1"));
            assert!(reason.contains("zero"));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn too_few_rows_non_finite_and_mismatch_are_refused() {
    let w = regressor(4, 7);
    assert_eq!(
        solve(&w, &[1.0; 4]).unwrap_err(),
        IdentError::TooFewRows {
            rows: 4,
            columns: 4
        }
    );
    let w = regressor(10, 7);
    assert!(matches!(
        solve(&w, &[1.0; 9]),
        Err(IdentError::LengthMismatch { .. })
    ));
    let mut y = vec![1.0; 10];
    y[3] = f64::NAN;
    assert_eq!(
        solve(&w, &y).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "Y",
            index: 3
        }
    );
    let mut w2 = w.clone();
    w2[(2, 1)] = f64::INFINITY;
    assert!(matches!(
        solve(&w2, &[1.0; 10]),
        Err(IdentError::NonFiniteInput { field: "W", .. })
    ));
    // Huge but finite data: scaled internally, or refused as overflowing; never inf out.
    let big = w.map(|v| v * 1e300);
    match solve(&big, &[1e300; 10]) {
        Ok(s) => assert!(s.std.iter().chain(&s.theta).all(|v| v.is_finite())),
        Err(e) => assert!(matches!(e, IdentError::NonFiniteResult { .. })),
    }
}
