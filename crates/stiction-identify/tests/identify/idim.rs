//! IDIM-LS on synthetic rigid-axis records (`common::record`: analytic trapezoid-speed motion,
//! force from a known law, 1 kHz, position quantized to 1 um).
//!
//! Tolerances: the trapezoid's acceleration steps by 20 m/s^2 at once while the 100 Hz low-pass
//! smears the estimated acceleration over about 10 ms, so rows near each corner carry an equation
//! error of up to M * 10 m/s^2. Inside a motion segment it is nearly symmetric about the corner and
//! averages out; at a segment's ends (motion starting from or ending at rest) IDIM-LS leaves
//! `fs / lowpass_hz` rows out. What remains, measured here for decimations 1, 4 and 10 with and
//! without noise: at most 0.3 % on M and Fv, 1.7 % on Fc and 0.015 N on the offset. The bounds
//! are about twice that, rounded: 1 % on M and Fv, 3 % on Fc, 0.06 N on the offset
//! (quantization to 1 um changes the estimates by less than 1e-10).

use stiction_identify::{IdentError, IdimOptions, Param, RigidModel, filtered_motion, idim_ls};

use crate::common::{SYMMETRIC, Truth, record};

const T: f64 = 1e-3;
const QUANTUM: f64 = 1e-6;

fn options(model: RigidModel, decimation: usize) -> IdimOptions {
    IdimOptions {
        model,
        decimation,
        ..IdimOptions::new(T)
    }
}

fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

#[test]
fn symmetric_model_recovers_the_force_law() {
    for (noise, seed) in [(0.0, 1), (0.5, 2), (0.5, 3)] {
        let r = record(SYMMETRIC, T, QUANTUM, noise, seed);
        for q in [1, 4, 10] {
            let res = idim_ls(&r.position, &r.force, &options(RigidModel::Symmetric, q)).unwrap();
            let v = |p| res.value(p).unwrap();
            let what = format!("noise {noise}, q = {q}: {:?}", res.parameters);
            assert!(rel(v(Param::Inertia), SYMMETRIC.inertia) < 0.01, "{what}");
            assert!(
                rel(v(Param::Viscous), SYMMETRIC.viscous_pos) < 0.01,
                "{what}"
            );
            assert!(
                rel(v(Param::Coulomb), SYMMETRIC.coulomb_pos) < 0.03,
                "{what}"
            );
            assert!((v(Param::Offset) - SYMMETRIC.offset).abs() < 0.06, "{what}");
            assert!(res.badly_identified().is_empty(), "{what}");
            // Rows, indices and plot columns agree.
            assert_eq!(res.sample_index.len(), res.rows);
            for col in [&res.speed, &res.acceleration, &res.force, &res.force_model] {
                assert_eq!(col.len(), res.rows);
            }
            assert!(
                res.sample_index
                    .windows(2)
                    .all(|w| w[1] > w[0] && (w[1] - w[0]) % q == 0)
            );
            assert!(*res.sample_index.last().unwrap() < r.position.len() - res.edge_samples);
            assert!(res.condition_number >= 1.0 && res.scaled_condition_number >= 1.0);
        }
    }
}

#[test]
fn asymmetric_model_recovers_both_directions() {
    let truth = Truth {
        viscous_pos: 9.0,
        coulomb_pos: 3.4,
        viscous_neg: 7.0,
        coulomb_neg: 2.5,
        offset: 0.0,
        ..SYMMETRIC
    };
    let r = record(truth, T, QUANTUM, 0.5, 4);
    let res = idim_ls(&r.position, &r.force, &options(RigidModel::Asymmetric, 4)).unwrap();
    let v = |p| res.value(p).unwrap();
    let what = format!("{:?}", res.parameters);
    assert!(rel(v(Param::Inertia), truth.inertia) < 0.01, "{what}");
    assert!(
        rel(v(Param::ViscousPositive), truth.viscous_pos) < 0.01,
        "{what}"
    );
    assert!(
        rel(v(Param::ViscousNegative), truth.viscous_neg) < 0.01,
        "{what}"
    );
    assert!(
        rel(v(Param::CoulombPositive), truth.coulomb_pos) < 0.03,
        "{what}"
    );
    assert!(
        rel(v(Param::CoulombNegative), truth.coulomb_neg) < 0.04,
        "{what}"
    );
    assert_eq!(res.value(Param::Offset), None);
}

#[test]
fn asymmetric_model_absorbs_an_offset_into_the_coulomb_levels() {
    // Symmetric friction with an offset: Fc+ shows as Fc + off, Fc- as Fc - off.
    let r = record(SYMMETRIC, T, QUANTUM, 0.0, 5);
    let res = idim_ls(&r.position, &r.force, &options(RigidModel::Asymmetric, 4)).unwrap();
    let (p, n) = (
        res.value(Param::CoulombPositive).unwrap(),
        res.value(Param::CoulombNegative).unwrap(),
    );
    assert!(((p - n) / 2.0 - SYMMETRIC.offset).abs() < 0.06, "{p} {n}");
    assert!(
        ((p + n) / 2.0 - SYMMETRIC.coulomb_pos).abs() < 0.09,
        "{p} {n}"
    );
}

#[test]
fn one_direction_only_names_the_unexcited_parameter() {
    let r = record(SYMMETRIC, T, QUANTUM, 0.0, 6);
    // Fold the motion onto positive positions increasing: keep only the first positive stroke.
    let n = r.speed.iter().position(|&v| v < 0.0).unwrap();
    let (pos, force) = (&r.position[..n], &r.force[..n]);
    let err = idim_ls(pos, force, &options(RigidModel::Asymmetric, 1)).unwrap_err();
    match err {
        IdentError::RankDeficient { name, reason, .. } => {
            assert_eq!(name, "coulomb_negative");
            assert!(reason.contains("negative-speed"));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn filtered_motion_of_a_parabola_is_exact_inside() {
    // A zero-phase filter with unit DC gain maps t^2 to t^2 + const away from the ends, so the
    // central differences give 2 c t and 2 c exactly (to rounding, 1e-9 here).
    let c = 0.5;
    let x: Vec<f64> = (0..2000).map(|k| c * (k as f64 * T).powi(2)).collect();
    let m = filtered_motion(&x, T, 50.0, 4).unwrap();
    for k in 200..1800 {
        let t = k as f64 * T;
        assert!((m.speed[k] - 2.0 * c * t).abs() < 1e-9, "speed at {k}");
        assert!(
            (m.acceleration[k] - 2.0 * c).abs() < 1e-6,
            "acceleration at {k}"
        );
    }
}

#[test]
fn default_rules() {
    use stiction_identify::{default_decimation, default_edge_samples, default_lowpass_hz};
    assert_eq!(default_lowpass_hz(1e-3), 100.0);
    assert_eq!(default_lowpass_hz(1e-2), 10.0);
    assert_eq!(default_decimation(1e-3, 100.0), 10);
    assert_eq!(default_decimation(1e-3, 450.0), 2);
    assert_eq!(default_decimation(1e-3, 800.0), 1);
    assert_eq!(default_edge_samples(1e-3, 100.0), 30);
    assert_eq!(default_edge_samples(1e-3, 400.0), 10);
    let o = IdimOptions::new(1e-3);
    assert_eq!(
        (o.lowpass_order, o.decimation, o.model),
        (4, 10, RigidModel::Symmetric)
    );
}
