//! Every request answers in bounded time: inputs whose loop matrices are finite but whose norms
//! overflow (or whose iterations would not converge) end in an error or a valid design, never in an
//! endless loop. Each case runs in its own thread under a wall-clock guard, so a regression fails
//! instead of hanging the test run.

use std::sync::mpsc;
use std::time::Duration;

use nalgebra::DMatrix;
use stiction_design::linalg::{discrete_lyapunov, eigenvalues, roots};
use stiction_design::*;

/// Longest any one case may take (debug or optimized build, shared machine).
const GUARD: Duration = Duration::from_secs(10);

/// Runs `f` in a thread and fails the test if it does not return within [`GUARD`].
fn within_guard<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        // A send error only means the guard already gave up.
        let _ = tx.send(f());
    });
    match rx.recv_timeout(GUARD) {
        Ok(v) => v,
        Err(_) => panic!("{what}: no answer within {GUARD:?} (endless loop?)"),
    }
}

/// A design either fails with a typed error or is a design whose numbers are all finite.
fn bounded(what: &str, req: DesignRequest) {
    let r = within_guard(what, move || {
        evaluate(&req).and_then(|d| {
            let a = analyze(&d)?;
            Ok((d, a))
        })
    });
    match r {
        Ok((d, a)) => {
            assert!(
                d.check.max_pole_magnitude.is_finite(),
                "{what}: non-finite pole magnitude"
            );
            assert!(a.noise_gain.is_finite(), "{what}: non-finite H2 gain");
        }
        Err(e) => {
            // Every error has a short message (numbers in exponent form, never 300 digits).
            let msg = e.to_string();
            assert!(!msg.is_empty() && msg.len() < 300, "{what}: {msg}");
            eprintln!("{what}: {e}");
        }
    }
}

fn drive(f: impl FnOnce(&mut Drive)) -> Drive {
    let mut d = Drive::default();
    f(&mut d);
    d
}

fn with_gains(mode: LoopMode, gains: ExplicitGains) -> DesignRequest {
    let mut r = DesignRequest::new(Drive::default(), mode, Structure::Standard);
    r.gains = Some(gains);
    r
}

#[test]
fn explicit_kw_1e154_answers() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        let r = with_gains(mode, ExplicitGains::ip(0.01, 1e154, 0.0, Some(20.0)));
        bounded(&format!("kw = 1e154, {mode:?}"), r);
        // Refused with the overflow named, not accepted as a design.
        let e = within_guard("kw = 1e154", move || design(&r)).unwrap_err();
        assert!(
            matches!(e, DesignError::Overflow { .. }),
            "kw = 1e154 ({mode:?}): {e}"
        );
    }
}

#[test]
fn explicit_ti_1e_300_answers() {
    for mode in [LoopMode::Speed, LoopMode::Position] {
        for form in [SpeedControllerForm::Ip, SpeedControllerForm::Pi] {
            let g = ExplicitGains {
                form,
                ti: Some(1e-300),
                kw: 1.0,
                km: 0.0,
                ka: Some(20.0),
            };
            bounded(
                &format!("ti = 1e-300, {form:?}, {mode:?}"),
                with_gains(mode, g),
            );
        }
    }
}

#[test]
fn extreme_tb_default_designs_answer() {
    for tb in [1e150, 1e-300, 1e300, 1e-150] {
        for mode in [LoopMode::Speed, LoopMode::Position] {
            for s in Structure::ALL {
                let r = DesignRequest::new(drive(|d| d.tb = tb), mode, s);
                bounded(&format!("tb = {tb:e}, {}, {mode:?}", s.name()), r);
            }
        }
    }
}

#[test]
fn extreme_time_constants_answer() {
    // Every drive constant at both ends of what a finite f64 allows: each answers.
    type Set = fn(&mut Drive, f64);
    let fields: [(&str, Set); 4] = [
        ("tm", |d, v| d.tm = v),
        ("tei", |d, v| d.tei = v),
        ("sample_time", |d, v| d.sample_time = v),
        ("tb", |d, v| d.tb = v),
    ];
    for (name, set) in fields {
        for v in [1e-300, 1e300] {
            for mode in [LoopMode::Speed, LoopMode::Position] {
                for s in [
                    Structure::Standard,
                    Structure::AccelerationFeedback(EstimatorKind::Observer),
                    Structure::DisturbanceObserver,
                ] {
                    let r = DesignRequest::new(drive(|d| set(d, v)), mode, s);
                    bounded(&format!("{name} = {v:e}, {}, {mode:?}", s.name()), r);
                }
            }
        }
    }
}

#[test]
fn extreme_explicit_gains_answer() {
    for kw in [1e100, 1e154, 1e200, 1e300, 1e-300] {
        for ti in [1e-300, 1e-150, 1e150, 1e300] {
            for mode in [LoopMode::Speed, LoopMode::Position] {
                let r = with_gains(mode, ExplicitGains::ip(ti, kw, 0.0, Some(1e300)));
                bounded(&format!("kw = {kw:e}, ti = {ti:e}, {mode:?}"), r);
            }
        }
    }
}

#[test]
fn linalg_refuses_overflowing_norms() {
    // Finite entries, squared norms overflow: refused, naming the matrix.
    let m = DMatrix::from_row_slice(2, 2, &[1e154, 1e154, 1.0, 1e-300]);
    let e = within_guard("eigenvalues 1e154", move || eigenvalues(&m)).unwrap_err();
    assert!(matches!(e, DesignError::Overflow { .. }), "{e}");
    let m = DMatrix::from_row_slice(3, 3, &[0.0, 1e200, 0.0, 0.0, 0.0, 1e200, 1.0, 0.0, 0.0]);
    let e = within_guard("eigenvalues 1e200", move || eigenvalues(&m)).unwrap_err();
    assert!(matches!(e, DesignError::Overflow { .. }), "{e}");
    // Polynomial with coefficients spanning the range: companion entries overflow.
    let e = within_guard("roots", || roots(&[1e300, 1.0, 1e-300])).unwrap_err();
    assert!(matches!(e, DesignError::Overflow { .. }), "{e}");
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 1e200, 0.0, 0.5]);
    let q = DMatrix::identity(2, 2);
    let r = within_guard("lyapunov", move || discrete_lyapunov(&a, &q));
    assert!(r.is_err(), "{r:?}");
    // A matrix near the limit whose squared norms are finite still works.
    let m = DMatrix::from_row_slice(2, 2, &[1e150, 0.0, 0.0, -1e150]);
    let ev = within_guard("eigenvalues 1e150", move || eigenvalues(&m)).unwrap();
    assert_eq!(ev.len(), 2);
    assert!((ev[0].norm() - 1e150).abs() < 1e136, "{ev:?}");
}

#[test]
fn matrix_exponential_of_huge_matrices_is_bounded() {
    // The ZOH of a drive whose current loop is 1e300 times faster than the sampling: the
    // exponential returns (the fast mode decays to zero) in bounded time.
    let d = drive(|d| d.tei = 1e-300);
    let p = within_guard("zoh tei = 1e-300", move || d.zoh());
    assert!(p.phi.iter().all(|v| v.is_finite()), "{:?}", p.phi);
    assert_eq!(p.phi[(0, 0)], 0.0);
    let d = drive(|d| d.tm = 1e-300);
    let p = within_guard("zoh tm = 1e-300", move || d.zoh());
    // Speed gain 1e300 per unit torque over one sample: finite or refused downstream, no hang.
    let _ = p;
}
