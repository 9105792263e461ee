//! The ZOH plant against the analytic solution of the lag and the two integrators.

use stiction_design::Drive;

/// Analytic state after `t` from `(m1, w, a)` with held `u = m1R` and load `m2`:
/// m1(t) = u + (m1_0 - u) e^{-t/Tei}
/// w(t)  = w0 + [ (u - m2) t - (u - m1_0) Tei (1 - e^{-t/Tei}) ] / TM
/// a(t)  = a0 + [ w0 t + ( (u - m2) t^2/2 - (u - m1_0) Tei (t - Tei (1 - e^{-t/Tei})) ) / TM ] / TB
fn analytic(d: &Drive, x: [f64; 3], u: f64, m2: f64, t: f64) -> [f64; 3] {
    let [m10, w0, a0] = x;
    let e = (-t / d.tei).exp();
    let m1 = u + (m10 - u) * e;
    let w = w0 + ((u - m2) * t - (u - m10) * d.tei * (1.0 - e)) / d.tm;
    let a = a0
        + (w0 * t + ((u - m2) * t * t / 2.0 - (u - m10) * d.tei * (t - d.tei * (1.0 - e))) / d.tm)
            / d.tb;
    [m1, w, a]
}

#[test]
fn zoh_equals_analytic_solution() {
    for d in [
        Drive::default(),
        Drive::try_new(0.02, 0.5, 2e-3, 2.5e-4).unwrap(),
        Drive::try_new(1.0, 3.0, 1e-4, 5e-3).unwrap(),
    ] {
        let p = d.zoh();
        let x0 = [0.3, -0.2, 0.7];
        let (u, m2) = (0.9, 0.25);
        let xs = nalgebra::Vector3::from(x0);
        let num = p.phi * xs + p.gamma_torque * u + p.gamma_load * m2;
        let ana = analytic(&d, x0, u, m2, d.sample_time);
        for i in 0..3 {
            // Both are exact; the matrix exponential is accurate to a few ulps of the largest term.
            let scale = ana[i].abs().max(1.0);
            assert!(
                (num[i] - ana[i]).abs() <= 1e-13 * scale,
                "{d:?} state {i}: {} vs {}",
                num[i],
                ana[i]
            );
        }
        // Superposition over many steps: 1000 steps of T equal one analytic solution over 1000 T
        // (the inputs are held throughout), error accumulation bounded by ~1e-11.
        let mut x = xs;
        for _ in 0..1000 {
            x = p.phi * x + p.gamma_torque * u + p.gamma_load * m2;
        }
        let ana = analytic(&d, x0, u, m2, 1000.0 * d.sample_time);
        for i in 0..3 {
            let scale = ana[i].abs().max(1.0);
            assert!(
                (x[i] - ana[i]).abs() <= 1e-10 * scale,
                "{d:?} 1000 steps, state {i}: {} vs {}",
                x[i],
                ana[i]
            );
        }
    }
}

#[test]
fn drive_rejects_bad_fields() {
    use stiction_design::DesignError;
    assert!(matches!(
        Drive::try_new(0.0, 1.0, 1e-3, 1e-3),
        Err(DesignError::NotPositive { field: "tm", .. })
    ));
    assert!(matches!(
        Drive::try_new(0.1, f64::NAN, 1e-3, 1e-3),
        Err(DesignError::NonFinite { field: "tb", .. })
    ));
    assert!(matches!(
        Drive::try_new(0.1, 1.0, -1e-3, 1e-3),
        Err(DesignError::NotPositive { field: "tei", .. })
    ));
    assert!(matches!(
        Drive::try_new(0.1, 1.0, 1e-3, f64::INFINITY),
        Err(DesignError::NonFinite {
            field: "sample_time",
            ..
        })
    ));
}
