//! Filters against scipy 1.17 (`scripts/make-identify-fixtures.py`, output committed).
//!
//! Tolerances: coefficients within 1e-12 of the largest coefficient of their numerator or
//! denominator (both sides evaluate the same formulas in f64, in nearly the same order: a few
//! ulps, amplified by sums of terms of about that size; an exact zero computed as 5e-17 by scipy
//! has no relative figure). Filtered outputs within 1e-10 of the signal's largest |sample|: the
//! recursion carries coefficient rounding (1e-16) through its noise gain, up to about 1e3 for the
//! narrowest Chebyshev here, over a thousand samples.

use serde_json::Value;
use stiction_identify::{Sos, decimate, sosfilt, sosfiltfilt};

fn data() -> Value {
    serde_json::from_str(include_str!("../data/scipy_filters.json")).unwrap()
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vec).collect()
}

fn assert_sos(got: &Sos, want: &[Vec<f64>], what: &str) {
    assert_eq!(got.sections().len(), want.len(), "{what}: sections");
    for (i, (g, w)) in got.sections().iter().zip(want).enumerate() {
        for part in [0..3, 3..6] {
            let scale = w[part.clone()].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for j in part {
                assert!(
                    (g[j] - w[j]).abs() <= 1e-12 * scale,
                    "{what}: section {i} coefficient {j}: {} vs scipy {}",
                    g[j],
                    w[j]
                );
            }
        }
    }
}

fn assert_signal(got: &[f64], want: &[f64], scale: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let worst = got
        .iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0f64, f64::max);
    assert!(worst <= 1e-10 * scale, "{what}: worst difference {worst:e}");
}

#[test]
fn butterworth_coefficients_match_scipy() {
    let d = data();
    let cases = d["butter"].as_array().unwrap();
    assert!(cases.len() >= 50);
    for c in cases {
        let order = c["order"].as_u64().unwrap() as usize;
        let (fc, fs) = (c["cutoff_hz"].as_f64().unwrap(), c["fs"].as_f64().unwrap());
        let sos = Sos::butterworth_lowpass(order, fc, fs).unwrap();
        assert_sos(
            &sos,
            &rows(&c["sos"]),
            &format!("butter({order}, {fc}, fs={fs})"),
        );
        // A Butterworth low-pass has unit gain at DC.
        assert!(
            (sos.dc_gain() - 1.0).abs() < 1e-9,
            "butter({order}, {fc}): dc gain"
        );
    }
}

#[test]
fn chebyshev_coefficients_match_scipy() {
    let d = data();
    for c in d["cheby1"].as_array().unwrap() {
        let order = c["order"].as_u64().unwrap() as usize;
        let (rp, wn) = (c["ripple_db"].as_f64().unwrap(), c["wn"].as_f64().unwrap());
        let sos = Sos::chebyshev1_lowpass(order, rp, wn).unwrap();
        assert_sos(
            &sos,
            &rows(&c["sos"]),
            &format!("cheby1({order}, {rp}, {wn})"),
        );
    }
}

#[test]
fn sosfilt_and_sosfiltfilt_match_scipy() {
    let d = data();
    let x = vec(&d["signal"]);
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in d["filtfilt"].as_array().unwrap() {
        let order = c["order"].as_u64().unwrap() as usize;
        let (a, b) = (c["a"].as_f64().unwrap(), c["b"].as_f64().unwrap());
        let sos = match c["kind"].as_str().unwrap() {
            "butter" => Sos::butterworth_lowpass(order, a, b).unwrap(),
            _ => Sos::chebyshev1_lowpass(order, a, b).unwrap(),
        };
        let what = format!("{} {order} {a} {b}", c["kind"]);
        assert_signal(
            &sosfilt(&sos, &x).unwrap(),
            &vec(&c["sosfilt"]),
            scale,
            &what,
        );
        assert_signal(
            &sosfiltfilt(&sos, &x).unwrap(),
            &vec(&c["sosfiltfilt"]),
            scale,
            &what,
        );
    }
}

#[test]
fn shortest_accepted_signal_matches_scipy() {
    let d = data();
    let c = &d["short_butter4_100_1000"];
    let x = vec(&c["x"]);
    let sos = Sos::butterworth_lowpass(4, 100.0, 1000.0).unwrap();
    assert_eq!(sos.padlen(), 15);
    assert_eq!(x.len(), sos.padlen() + 1);
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert_signal(
        &sosfiltfilt(&sos, &x).unwrap(),
        &vec(&c["y"]),
        scale,
        "short",
    );
    assert!(sosfiltfilt(&sos, &x[..15]).is_err());
}

#[test]
fn decimate_matches_scipy() {
    let d = data();
    let x = vec(&d["signal"]);
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in d["decimate"].as_array().unwrap() {
        let q = c["q"].as_u64().unwrap() as usize;
        assert_signal(
            &decimate(&x, q).unwrap(),
            &vec(&c["y"]),
            scale,
            &format!("q = {q}"),
        );
    }
}

#[test]
fn padlen_counts_first_order_sections() {
    // Odd order: one first-order section (b2 = a2 = 0), as scipy's ntaps rule.
    assert_eq!(
        Sos::butterworth_lowpass(3, 50.0, 1000.0).unwrap().padlen(),
        12
    );
    assert_eq!(Sos::decimation(10).unwrap().padlen(), 27);
}
