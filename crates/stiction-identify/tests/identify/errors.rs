//! Every error path of the public API returns its typed error.

use stiction_identify::{
    BreakawayOptions, IdentError, IdimOptions, Param, RigidModel, Sos, StaticPoint, StretchOptions,
    breakaway, constant_speed_points, decimate, decimation_lowpass, filtered_motion, fit_stribeck,
    idim_ls, sosfilt, sosfiltfilt,
};

use crate::common::{SYMMETRIC, record};

fn invalid(r: Result<impl std::fmt::Debug, IdentError>, field: &str) {
    match r {
        Err(IdentError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
        other => panic!("expected InvalidParameter({field}), got {other:?}"),
    }
}

#[test]
fn filter_designs_refuse_bad_parameters() {
    invalid(Sos::butterworth_lowpass(0, 10.0, 1000.0), "order");
    invalid(Sos::butterworth_lowpass(17, 10.0, 1000.0), "order");
    invalid(Sos::butterworth_lowpass(2, 0.0, 1000.0), "cutoff_hz");
    invalid(Sos::butterworth_lowpass(2, 500.0, 1000.0), "cutoff_hz");
    invalid(Sos::butterworth_lowpass(2, f64::NAN, 1000.0), "cutoff_hz");
    invalid(Sos::butterworth_lowpass(2, 10.0, -1.0), "sample_rate_hz");
    invalid(Sos::chebyshev1_lowpass(2, 0.0, 0.5), "ripple_db");
    invalid(Sos::chebyshev1_lowpass(2, 1.0, 1.0), "normalized_cutoff");
    invalid(
        Sos::chebyshev1_lowpass(2, 1.0, f64::NAN),
        "normalized_cutoff",
    );
    invalid(Sos::decimation(0), "q");
    invalid(decimate(&[0.0; 100], 0), "q");
    invalid(Sos::new(vec![]), "sections");
    invalid(Sos::new(vec![[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]]), "sections");
    invalid(
        Sos::new(vec![[f64::NAN, 0.0, 0.0, 1.0, 0.0, 0.0]]),
        "sections",
    );
}

#[test]
fn filtering_refuses_bad_signals() {
    let sos = Sos::butterworth_lowpass(4, 100.0, 1000.0).unwrap();
    let mut x = vec![1.0; 50];
    x[7] = f64::INFINITY;
    assert_eq!(
        sosfilt(&sos, &x).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "x",
            index: 7
        }
    );
    assert_eq!(
        sosfiltfilt(&sos, &x).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "x",
            index: 7
        }
    );
    match sosfiltfilt(&sos, &[1.0; 15]).unwrap_err() {
        IdentError::TooShort {
            len: 15,
            needed: 16,
            ..
        } => {}
        e => panic!("{e}"),
    }
    assert!(matches!(
        decimation_lowpass(&[1.0; 27], 4),
        Err(IdentError::TooShort { needed: 28, .. })
    ));
    // Finite input whose filtering overflows.
    let big: Vec<f64> = (0..100)
        .map(|k| if k % 2 == 0 { 1.7e308 } else { -1.7e308 })
        .collect();
    assert!(matches!(
        sosfiltfilt(&sos, &big),
        Err(IdentError::NonFiniteResult { .. })
    ));
}

#[test]
fn idim_refuses_bad_records_and_options() {
    let r = record(SYMMETRIC, 1e-3, 1e-6, 0.0, 1);
    let o = IdimOptions::new(1e-3);
    assert!(matches!(
        idim_ls(&r.position, &r.force[1..], &o),
        Err(IdentError::LengthMismatch { .. })
    ));
    let mut f = r.force.clone();
    f[10] = f64::NAN;
    assert_eq!(
        idim_ls(&r.position, &f, &o).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "force",
            index: 10
        }
    );
    let mut p = r.position.clone();
    p[3] = f64::NAN;
    assert_eq!(
        idim_ls(&p, &r.force, &o).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "position",
            index: 3
        }
    );
    invalid(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                decimation: 0,
                ..o.clone()
            },
        ),
        "decimation",
    );
    invalid(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                speed_deadband: Some(-1.0),
                ..o.clone()
            },
        ),
        "speed_deadband",
    );
    invalid(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                sample_time: 0.0,
                ..o.clone()
            },
        ),
        "sample_time",
    );
    invalid(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                lowpass_hz: 600.0,
                ..o.clone()
            },
        ),
        "cutoff_hz",
    );
    invalid(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                lowpass_order: 0,
                ..o.clone()
            },
        ),
        "order",
    );
    assert!(matches!(
        idim_ls(&r.position[..60], &r.force[..60], &o),
        Err(IdentError::TooShort {
            field: "position",
            ..
        })
    ));
    assert!(matches!(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                edge_samples: Some(usize::MAX),
                ..o.clone()
            }
        ),
        Err(IdentError::TooShort { .. })
    ));
    assert!(matches!(
        idim_ls(
            &r.position,
            &r.force,
            &IdimOptions {
                decimation: 2000,
                ..o.clone()
            }
        ),
        Err(IdentError::TooFewRows { .. })
    ));
    // At rest: nothing moves.
    let rest = vec![0.0; 2000];
    match idim_ls(&rest, &rest, &o).unwrap_err() {
        IdentError::RankDeficient { name, .. } => assert_eq!(name, "coulomb"),
        e => panic!("{e}"),
    }
    assert!(matches!(
        filtered_motion(&[0.0; 10], 1e-3, 100.0, 4),
        Err(IdentError::TooShort { .. })
    ));
}

#[test]
fn constant_speed_leaves_the_inertia_badly_identified() {
    // Constant speed in both directions (no acceleration between the strokes' samples kept):
    // the acceleration column is rounding noise, so its estimate has a huge relative std.
    let t = 1e-3;
    let mut x = Vec::new();
    let mut f = Vec::new();
    for k in 0..3000 {
        let tk = k as f64 * t;
        x.push(0.5 * tk + 0.001 * (tk * 2.0).sin());
        f.push(8.0 * (0.5 + 0.002 * (tk * 2.0).cos()) + 3.0);
    }
    let o = IdimOptions {
        decimation: 1,
        model: RigidModel::Symmetric,
        ..IdimOptions::new(t)
    };
    match idim_ls(&x, &f, &o) {
        Ok(res) => {
            let bad = res.badly_identified();
            assert!(
                bad.contains(&Param::Inertia) || bad.contains(&Param::Coulomb),
                "{:?}",
                res.parameters
            );
        }
        Err(e) => assert!(matches!(e, IdentError::RankDeficient { .. }), "{e}"),
    }
}

#[test]
fn static_map_refuses_bad_input() {
    let o = StretchOptions::new(1e-3);
    let v = vec![1.0; 100];
    assert!(matches!(
        constant_speed_points(&v, &v[1..], &v, &o),
        Err(IdentError::LengthMismatch { .. })
    ));
    assert!(matches!(
        constant_speed_points(&v, &v, &v[1..], &o),
        Err(IdentError::LengthMismatch { .. })
    ));
    let mut bad = v.clone();
    bad[5] = f64::NAN;
    assert_eq!(
        constant_speed_points(&v, &v, &bad, &o).unwrap_err(),
        IdentError::NonFiniteInput {
            field: "force",
            index: 5
        }
    );
    invalid(
        constant_speed_points(
            &v,
            &v,
            &v,
            &StretchOptions {
                sample_time: 0.0,
                ..o.clone()
            },
        ),
        "sample_time",
    );
    invalid(
        constant_speed_points(
            &v,
            &v,
            &v,
            &StretchOptions {
                min_duration: -1.0,
                ..o.clone()
            },
        ),
        "min_duration",
    );
    invalid(
        constant_speed_points(
            &v,
            &v,
            &v,
            &StretchOptions {
                speed_band: 0.0,
                ..o.clone()
            },
        ),
        "speed_band",
    );
    invalid(
        constant_speed_points(
            &v,
            &v,
            &v,
            &StretchOptions {
                accel_tol: Some(-1.0),
                ..o.clone()
            },
        ),
        "accel_tol",
    );
    invalid(
        constant_speed_points(
            &v,
            &v,
            &v,
            &StretchOptions {
                min_speed: Some(f64::NAN),
                ..o.clone()
            },
        ),
        "min_speed",
    );
    let pt = |s: f64, f: f64| StaticPoint {
        speed: s,
        force: f,
        start: 0,
        samples: 10,
    };
    let mut pts: Vec<StaticPoint> = (1..=8)
        .map(|k| pt(k as f64 * if k % 2 == 0 { 1.0 } else { -1.0 }, 1.0))
        .collect();
    pts[2].speed = 0.0;
    invalid(fit_stribeck(&pts), "points.speed");
    pts[2] = pt(3.0, f64::NAN);
    assert!(matches!(
        fit_stribeck(&pts),
        Err(IdentError::NonFiniteInput { .. })
    ));
    // All points at one |speed|: sign and speed columns are collinear.
    let same: Vec<StaticPoint> = (0..8)
        .map(|k| pt(if k % 2 == 0 { 1.0 } else { -1.0 }, 2.0))
        .collect();
    assert!(matches!(
        fit_stribeck(&same),
        Err(IdentError::RankDeficient { .. })
    ));
    // Forces that overflow the fit: a typed error, not a number.
    let huge: Vec<StaticPoint> = (1..=8)
        .map(|k| pt(k as f64, 1e308 * if k % 2 == 0 { 1.0 } else { -1.0 }))
        .collect();
    match fit_stribeck(&huge) {
        Ok(fit) => assert!(fit.parameters.iter().all(|e| e.value.is_finite())),
        Err(e) => assert!(
            matches!(e, IdentError::Fit(_) | IdentError::NonFiniteResult { .. }),
            "{e}"
        ),
    }
}

#[test]
fn breakaway_refuses_bad_input() {
    let o = BreakawayOptions::new(1e-3);
    let v = vec![0.0; 10];
    assert!(matches!(
        breakaway(&v, &v[1..], &o),
        Err(IdentError::LengthMismatch { .. })
    ));
    let mut bad = v.clone();
    bad[1] = f64::NAN;
    assert!(matches!(
        breakaway(&bad, &v, &o),
        Err(IdentError::NonFiniteInput {
            field: "speed",
            index: 1
        })
    ));
    invalid(
        breakaway(
            &v,
            &v,
            &BreakawayOptions {
                rest_duration: 0.0,
                ..o.clone()
            },
        ),
        "rest_duration",
    );
    invalid(
        breakaway(
            &v,
            &v,
            &BreakawayOptions {
                sample_time: f64::NAN,
                ..o.clone()
            },
        ),
        "sample_time",
    );
    invalid(
        breakaway(
            &v,
            &v,
            &BreakawayOptions {
                rest_band: Some(-0.1),
                ..o.clone()
            },
        ),
        "rest_band",
    );
}

#[test]
fn errors_name_the_problem() {
    let e = sosfiltfilt(
        &Sos::butterworth_lowpass(4, 100.0, 1000.0).unwrap(),
        &[0.0; 3],
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("3 samples") && msg.contains("16 needed"),
        "{msg}"
    );
}
