//! Shared test and benchmark fixtures: the project's default drive, Table I coefficients, and
//! independently built filter/observer coefficients (matrix exponential by scaling and squaring,
//! Ackermann's formula). These are test-side constructions, not the design crate's.
#![allow(dead_code, clippy::needless_range_loop)] // index loops read like the matrix algebra

use stiction_control::*;

/// The default drive of docs/MODEL.md: TM = 0.1 s, TB = 1 s, Tei = 0.5 ms, T = 1 ms.
#[derive(Clone, Copy, Debug)]
pub struct Drive {
    pub tm: f64,
    pub tb: f64,
    pub tei: f64,
    pub t: f64,
}

pub const DRIVE: Drive = Drive {
    tm: 0.1,
    tb: 1.0,
    tei: 0.5e-3,
    t: 1e-3,
};

pub fn c<F: Real>(x: f64) -> F {
    F::from_f64(x)
}

/// 5x5 matrix (systems of up to 4 states plus one input, zero-padded).
pub type M5 = [[f64; 5]; 5];

fn mul(a: &M5, b: &M5) -> M5 {
    let mut r = [[0.0; 5]; 5];
    for i in 0..5 {
        for j in 0..5 {
            r[i][j] = (0..5).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// exp(a) by scaling and squaring with a 20-term Taylor series (plenty for |a|/2^s <= 0.5).
pub fn expm(a: &M5) -> M5 {
    let norm: f64 = a
        .iter()
        .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut s = 0;
    while norm / f64::from(1u32 << s) > 0.5 {
        s += 1;
    }
    let scale = f64::from(1u32 << s);
    let mut x = [[0.0; 5]; 5];
    for i in 0..5 {
        for j in 0..5 {
            x[i][j] = a[i][j] / scale;
        }
    }
    let mut term = [[0.0; 5]; 5];
    let mut sum = [[0.0; 5]; 5];
    for i in 0..5 {
        term[i][i] = 1.0;
        sum[i][i] = 1.0;
    }
    for k in 1..=20 {
        term = mul(&term, &x);
        for i in 0..5 {
            for j in 0..5 {
                term[i][j] /= k as f64;
                sum[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..s {
        sum = mul(&sum, &sum);
    }
    sum
}

/// Exact ZOH discretization of `dx/dt = A x + B u` (n <= 4 states): `(phi, gamma)`.
pub fn zoh(a: &[[f64; 4]; 4], b: &[f64; 4], n: usize, t: f64) -> ([[f64; 4]; 4], [f64; 4]) {
    let mut m = [[0.0; 5]; 5];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = a[i][j] * t;
        }
        m[i][n] = b[i] * t;
    }
    let e = expm(&m);
    let mut phi = [[0.0; 4]; 4];
    let mut gamma = [0.0; 4];
    for i in 0..n {
        for j in 0..n {
            phi[i][j] = e[i][j];
        }
        gamma[i] = e[i][n];
    }
    (phi, gamma)
}

/// Solve `m x = rhs` (n <= 4) by Gaussian elimination with partial pivoting.
pub fn solve(m: &[[f64; 4]; 4], rhs: &[f64; 4], n: usize) -> [f64; 4] {
    let mut a = *m;
    let mut b = *rhs;
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, p);
        b.swap(col, p);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| a[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    x
}

fn mat_mul4(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4], n: usize) -> [[f64; 4]; 4] {
    let mut r = [[0.0; 4]; 4];
    for i in 0..n {
        for j in 0..n {
            r[i][j] = (0..n).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// Current-estimator gain `l` that puts every eigenvalue of `(I - l c) phi` at `r` (Ackermann on
/// the predictor form `phi - (phi l) c`, which has the same eigenvalues).
pub fn current_gain(phi: &[[f64; 4]; 4], c: &[f64; 4], n: usize, r: f64) -> [f64; 4] {
    // Observability matrix rows c phi^i, and p(phi) = (phi - r I)^n.
    let mut obs = [[0.0; 4]; 4];
    let mut row = *c;
    for o in obs.iter_mut().take(n) {
        *o = row;
        let mut next = [0.0; 4];
        for j in 0..n {
            next[j] = (0..n).map(|k| row[k] * phi[k][j]).sum();
        }
        row = next;
    }
    let mut shifted = *phi;
    for (i, s) in shifted.iter_mut().enumerate().take(n) {
        s[i] -= r;
    }
    let mut p = [[0.0; 4]; 4];
    for (i, pi) in p.iter_mut().enumerate().take(n) {
        pi[i] = 1.0;
    }
    for _ in 0..n {
        p = mat_mul4(&p, &shifted, n);
    }
    // L_p = p(phi) O^-1 e_n; then l = phi^-1 L_p.
    let mut en = [0.0; 4];
    en[n - 1] = 1.0;
    let q = solve(&obs, &en, n);
    let mut lp = [0.0; 4];
    for i in 0..n {
        lp[i] = (0..n).map(|k| p[i][k] * q[k]).sum();
    }
    solve(phi, &lp, n)
}

/// Observer (13) on the rigid model `x = (a, w, d)` (d = mf + m2, the whole disturbance):
/// `TB da/dt = w`, `TM dw/dt = u - d`, `dd/dt = 0`, ZOH; `mae = u - d`. Poles all at `r`.
pub fn observer3(d: Drive, r: f64) -> Observer<f64> {
    let mut a = [[0.0; 4]; 4];
    a[0][1] = 1.0 / d.tb;
    a[1][2] = -1.0 / d.tm;
    let b = [0.0, 1.0 / d.tm, 0.0, 0.0];
    let (phi, gamma) = zoh(&a, &b, 3, d.t);
    let c = [1.0, 0.0, 0.0, 0.0];
    let l = current_gain(&phi, &c, 3, r);
    Observer::try_new(ObserverParams {
        n: 3,
        phi,
        gamma,
        c,
        l,
        out: [0.0, 0.0, -1.0, 0.0],
        out_u: 1.0,
    })
    .unwrap()
}

/// Observer (13) with the current loop: `x = (a, w, m1, d)`, `Tei dm1/dt = u - m1`; `mae = m1 - d`.
pub fn observer4(d: Drive, r: f64) -> Observer<f64> {
    let mut a = [[0.0; 4]; 4];
    a[0][1] = 1.0 / d.tb;
    a[1][2] = 1.0 / d.tm;
    a[1][3] = -1.0 / d.tm;
    a[2][2] = -1.0 / d.tei;
    let b = [0.0, 0.0, 1.0 / d.tei, 0.0];
    let (phi, gamma) = zoh(&a, &b, 4, d.t);
    let c = [1.0, 0.0, 0.0, 0.0];
    let l = current_gain(&phi, &c, 4, r);
    Observer::try_new(ObserverParams {
        n: 4,
        phi,
        gamma,
        c,
        l,
        out: [0.0, 0.0, 1.0, -1.0],
        out_u: 0.0,
    })
    .unwrap()
}

/// The `(I - l c) phi` error matrix of an observer (for checking the construction itself).
pub fn error_matrix(o: &Observer<f64>) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for i in 0..o.n {
        for j in 0..o.n {
            m[i][j] = (0..o.n)
                .map(|k| ((i == k) as u8 as f64 - o.l[i] * o.c[k]) * o.phi[k][j])
                .sum();
        }
    }
    m
}

pub fn observer_to<F: Real>(o: &Observer<f64>) -> Observer<F> {
    Observer::try_new(ObserverParams {
        n: o.n,
        phi: o.phi.map(|r| r.map(c)),
        gamma: o.gamma.map(c),
        c: o.c.map(c),
        l: o.l.map(c),
        out: o.out.map(c),
        out_u: c(o.out_u),
    })
    .unwrap()
}

/// (9) with the exact-ramp gain: `pole = exp(-T/TF1)`, `gain = (TM/T)(1 - pole)`.
pub fn filtered<F: Real>(d: Drive, tf1: f64) -> AccelerationEstimator<F> {
    let pole = (-d.t / tf1).exp();
    AccelerationEstimator::FilteredDifference(
        FilteredDifferenceEstimator::try_new(FilteredDifferenceEstimatorParams {
            pole: c(pole),
            gain: c(d.tm / d.t * (1.0 - pole)),
        })
        .unwrap(),
    )
}

/// (10): numerator `g (1 - z^-1)^2`, denominator the poles `exp(s T)` of `1 + TF2 s + TF2^2 s^2 / 2`
/// (`s = (-1 +- j)/TF2`), and `g = TM TB (1 + a1 + a2) / T^2` so that a constant position
/// acceleration gives exactly `TM TB alpha`.
pub fn double_derivative<F: Real>(d: Drive, tf2: f64) -> AccelerationEstimator<F> {
    let r = (-d.t / tf2).exp();
    let th = d.t / tf2;
    let a1 = -2.0 * r * th.cos();
    let a2 = r * r;
    let g = d.tm * d.tb * (1.0 + a1 + a2) / (d.t * d.t);
    AccelerationEstimator::DoubleDerivative(
        Biquad::try_new(BiquadParams {
            b: [c(g), c(-2.0 * g), c(g)],
            a: [c(a1), c(a2)],
        })
        .unwrap(),
    )
}

pub fn difference<F: Real>(d: Drive) -> AccelerationEstimator<F> {
    AccelerationEstimator::Difference(
        DifferenceEstimator::try_new(DifferenceEstimatorParams {
            tm_over_t: c(d.tm / d.t),
        })
        .unwrap(),
    )
}

/// Damping optimum, Table I (D3 = D4 = 0.5, D2 = 0.38 in position mode, 0.5 in speed mode).
/// Structure A: `km = 0`; with an estimator: `km` given, `Te` from it. `ts` the sum of small lags.
pub fn cascade<F: Real>(
    d: Drive,
    position: bool,
    km: f64,
    ts: f64,
    estimator: Option<AccelerationEstimator<F>>,
    dob: Option<DisturbanceObserver<F>>,
    torque_limit: Option<f64>,
) -> Cascade<F> {
    let (d3, d4) = (0.5, 0.5);
    let (te, ti, kw, ka);
    if position {
        let d2 = 0.38;
        te = ts / (d4 * d3 * d2 * (1.0 + km));
        ti = if km == 0.0 {
            d3 * d2 * d2 * te * te / d.tm
        } else {
            d4 * d3 * d3 * d2 * d2 * d2 * te * te * te / (d.tm * ts)
        };
        kw = d2 * te / ti;
        ka = d.tb / te;
    } else {
        let d2 = 0.5;
        te = ts / (d3 * d2 * (1.0 + km));
        ti = if km == 0.0 {
            d2 * te * te / d.tm
        } else {
            d3 * d2 * d2 * te * te * te / (d.tm * ts)
        };
        kw = te / ti;
        ka = 1.0;
    }
    let mode = if position {
        Mode::Position(PositionP::try_new(PositionPParams { ka: c(ka) }).unwrap())
    } else {
        Mode::Speed
    };
    Cascade::try_new(CascadeParams {
        mode,
        differentiator: SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            tb_over_t: c(d.tb / d.t),
            fir: None,
        })
        .unwrap(),
        speed_controller: SpeedController::try_new(SpeedControllerParams {
            form: SpeedControllerForm::Ip,
            t_over_ti: c(d.t / ti),
            kw: c(kw),
            km: c(km),
            output_limit: torque_limit.map(c),
            anti_windup: AntiWindup::Clamp,
        })
        .unwrap(),
        estimator,
        dob,
        output_gain: F::ONE,
    })
    .unwrap()
}

/// DOB (12) with filter time constant `tf`: `q = exp(-T/TF)`, `g = TM/TF`.
pub fn dob<F: Real>(d: Drive, tf: f64) -> DisturbanceObserver<F> {
    DisturbanceObserver::try_new(DisturbanceObserverParams {
        pole: c((-d.t / tf).exp()),
        gain: c(d.tm / tf),
    })
    .unwrap()
}

/// The cascade with another speed-controller form (`t_over_ti = 0` for `P`).
pub fn with_form<F: Real>(cas: Cascade<F>, form: SpeedControllerForm) -> Cascade<F> {
    let sc = cas.speed_controller;
    let t_over_ti = if form.has_integral() {
        sc.t_over_ti
    } else {
        F::ZERO
    };
    Cascade::try_new(CascadeParams {
        speed_controller: SpeedController::try_new(SpeedControllerParams {
            form,
            t_over_ti,
            ..sc.params()
        })
        .unwrap(),
        ..cas.params()
    })
    .unwrap()
}

/// The cascade with a FIR filter on the position before differencing.
pub fn with_fir<F: Real>(cas: Cascade<F>, taps: &[f64]) -> Cascade<F> {
    let coefficients: Vec<F> = taps.iter().map(|&x| c(x)).collect();
    let fir = PositionFir::try_new(PositionFirParams {
        coefficients: &coefficients,
    })
    .unwrap();
    Cascade::try_new(CascadeParams {
        differentiator: SpeedDifferentiator::try_new(SpeedDifferentiatorParams {
            fir: Some(fir),
            ..cas.differentiator.params()
        })
        .unwrap(),
        ..cas.params()
    })
    .unwrap()
}

/// The cascade in controller units with `output_gain = g`: every controller gain and the limit
/// divided by `g`, so that the torque loop is the same (bit for bit when `g` is a power of 2).
pub fn with_gain<F: Real>(cas: Cascade<F>, g: f64) -> Cascade<F> {
    let sc = cas.speed_controller;
    let inv = c::<F>(1.0 / g);
    Cascade::try_new(CascadeParams {
        speed_controller: SpeedController::try_new(SpeedControllerParams {
            t_over_ti: sc.t_over_ti * inv,
            kw: sc.kw * inv,
            output_limit: sc.output_limit.map(|l| l * inv),
            ..sc.params()
        })
        .unwrap(),
        output_gain: c(g),
        ..cas.params()
    })
    .unwrap()
}

/// The drive's own controller variants of the benchmark and the linearity tests: the PI and P
/// forms, FIR speed filters, an output gain. All are stable closed loops on the default drive (a
/// FIR adds lag to the speed loop: B + C with the uniform 4-tap average [0.25; 4] is unstable, the
/// front-weighted [0.4, 0.3, 0.2, 0.1] is not).
pub fn variants<F: Real>(
    d: Drive,
    position: bool,
    limit: Option<f64>,
) -> Vec<(&'static str, Cascade<F>)> {
    let all = structures::<F>(d, position, limit);
    let a = all[0].1;
    let bc = all[8].1;
    vec![
        ("A-pi", with_form(a, SpeedControllerForm::Pi)),
        ("A-p", with_form(a, SpeedControllerForm::P)),
        ("A-fir2", with_fir(a, &[0.5, 0.5])),
        ("A-gain2", with_gain(a, 2.0)),
        (
            "B-observer4+C-pi-fir4",
            with_fir(
                with_form(bc, SpeedControllerForm::Pi),
                &[0.4, 0.3, 0.2, 0.1],
            ),
        ),
    ]
}

/// Every structure of the benchmark and the linearity tests, with a name.
pub fn structures<F: Real>(
    d: Drive,
    position: bool,
    limit: Option<f64>,
) -> Vec<(&'static str, Cascade<F>)> {
    let ts = d.t + d.tei;
    let km = 1.0;
    let obs = |o: Observer<f64>| Some(AccelerationEstimator::Observer(observer_to::<F>(&o)));
    // Observer poles at exp(-T/Teo), Teo = 1 ms: well faster than the loop (Te = 3 ms at Km = 1).
    let teo = 1e-3;
    let r = (-d.t / teo).exp();
    vec![
        ("A", cascade(d, position, 0.0, ts, None, None, limit)),
        (
            "B-ideal",
            cascade(
                d,
                position,
                km,
                ts,
                Some(AccelerationEstimator::Ideal),
                None,
                limit,
            ),
        ),
        // (8) at Km = 1 is unstable as an exact sampled loop; Km = 0.2 is not.
        (
            "B-difference",
            cascade(d, position, 0.2, ts, Some(difference(d)), None, limit),
        ),
        (
            "B-filtered",
            cascade(
                d,
                position,
                km,
                ts + 2e-3,
                Some(filtered(d, 2e-3)),
                None,
                limit,
            ),
        ),
        (
            "B-double-derivative",
            cascade(
                d,
                position,
                km,
                ts + 2e-3,
                Some(double_derivative(d, 2e-3)),
                None,
                limit,
            ),
        ),
        // The 3-state observer outputs m1R[k-1] - d: feeding back -Km of it puts a controller pole
        // at z = -Km, so Km = 1 is marginal; Km = 0.5.
        (
            "B-observer3",
            cascade(d, position, 0.5, ts, obs(observer3(d, r)), None, limit),
        ),
        (
            "B-observer4",
            cascade(d, position, km, ts, obs(observer4(d, r)), None, limit),
        ),
        (
            "C",
            cascade(d, position, 0.0, ts, None, Some(dob(d, 5e-3)), limit),
        ),
        (
            "B-observer4+C",
            cascade(
                d,
                position,
                km,
                ts,
                obs(observer4(d, r)),
                Some(dob(d, 5e-3)),
                limit,
            ),
        ),
    ]
}

// ---------------------------------------------------------------------------------------------
// Friction compensation fixtures (the default friction of docs/MODEL.md).

/// Default friction: `mC = 0.07`, `mS = 0.1`, `kv = 0.01`, `wS = 0.001`.
pub const COULOMB: f64 = 0.07;
pub const BREAKAWAY: f64 = 0.1;
pub const VISCOUS: f64 = 0.01;
pub const STRIBECK_SPEED: f64 = 1e-3;

/// The default Stribeck curve with exponent `d`.
pub fn default_curve<F: Real>(exponent: f64) -> FrictionCurve<F> {
    FrictionCurve::try_new(FrictionCurveParams {
        coulomb: c(COULOMB),
        breakaway: c(BREAKAWAY),
        viscous: c(VISCOUS),
        stribeck_speed: c(STRIBECK_SPEED),
        exponent: c(exponent),
    })
    .unwrap()
}

/// LuGre observer on the default curve with the plant defaults: `sigma0 = 1e5`,
/// `sigma1 = 2 sqrt(sigma0 TM) = 200` (critical pre-sliding damping), `sigma2 = kv`.
pub fn lugre<F: Real>(d: Drive) -> LugreObserver<F> {
    let sigma0 = 1e5;
    LugreObserver::try_new(LugreObserverParams {
        curve: default_curve(2.0),
        sigma0: c(sigma0),
        sigma1: c(2.0 * (sigma0 * d.tm).sqrt()),
        sample_time: c(d.t),
    })
    .unwrap()
}

/// Knock for the default drive and friction: band 1e-5, zone 1.5e-4 (inside the 1.86e-4 that the
/// longest, strongest pulse moves without lag), `Pmax = 2 mS`, at most 10 samples, at rest after
/// 10 samples with `|wm| <= rest_speed`.
pub fn knock<F: Real>(d: Drive, rest_speed: f64) -> Knock<F> {
    Knock::try_new(KnockParams {
        band: c(1e-5),
        zone: c(1.5e-4),
        coulomb: c(COULOMB),
        breakaway: c(BREAKAWAY),
        tm_tb: c(d.tm * d.tb),
        sample_time: c(d.t),
        current_lag: c(d.tei),
        max_amplitude: c(2.0 * BREAKAWAY),
        max_pulse_samples: 10,
        rest_samples: 10,
        rest_speed: c(rest_speed),
    })
    .unwrap()
}

/// Every compensation method on structure A in position mode, one at a time and all together
/// (the knock as the hunting measure: the freeze and the knock exclude each other; its band
/// 2e-6, two counts of the benchmark's 2^-20 encoder, so that it pulses there).
/// `rest_speed` of the knock: 0 for an exact encoder, above the noise otherwise.
pub fn compensations<F: Real>(
    d: Drive,
    limit: Option<f64>,
    rest_speed: f64,
) -> Vec<(&'static str, CompensatedCascade<F>)> {
    let a = cascade::<F>(d, true, 0.0, d.t + d.tei, None, None, limit);
    let friction = FrictionFeedforward::try_new(FrictionFeedforwardParams {
        curve: default_curve(2.0),
        zero_speed_band: c(2e-4),
    })
    .unwrap();
    let reference = ReferenceFeedforward::try_new(ReferenceFeedforwardParams {
        position_reference: true,
        tb_over_t: c(d.tb / d.t),
        tm_over_t: c(d.tm / d.t),
        speed_gain: F::ONE,
        acceleration_gain: F::ONE,
    })
    .unwrap();
    let freeze = IntegratorFreeze::try_new(IntegratorFreezeParams {
        band: c(1e-5),
        dead_band: false,
    })
    .unwrap();
    // 50 Hz at T = 1 ms, a fifth of the breakaway torque.
    let dither = Dither::try_new(DitherParams {
        amplitude: c(0.02),
        cycles_per_sample: c(0.05),
        waveform: DitherWaveform::Sine,
    })
    .unwrap();
    let knock = Knock::try_new(KnockParams {
        band: c(2e-6),
        ..knock(d, rest_speed).params()
    })
    .unwrap();
    let base = CompensatedCascadeParams::new(a);
    let build = |p: CompensatedCascadeParams<F>| CompensatedCascade::try_new(p).unwrap();
    vec![
        (
            "A+friction-stribeck",
            build(CompensatedCascadeParams {
                friction_feedforward: Some(friction),
                ..base
            }),
        ),
        (
            "A+lugre",
            build(CompensatedCascadeParams {
                lugre: Some(lugre(d)),
                lugre_source: SpeedSource::Measured,
                ..base
            }),
        ),
        (
            "A+reference",
            build(CompensatedCascadeParams {
                reference_feedforward: Some(reference),
                ..base
            }),
        ),
        (
            "A+freeze",
            build(CompensatedCascadeParams {
                hunting: Some(HuntingMeasure::Freeze(freeze)),
                ..base
            }),
        ),
        (
            "A+knock",
            build(CompensatedCascadeParams {
                hunting: Some(HuntingMeasure::Knock(knock)),
                ..base
            }),
        ),
        (
            "A+dither",
            build(CompensatedCascadeParams {
                dither: Some(dither),
                ..base
            }),
        ),
        (
            "A+all",
            build(CompensatedCascadeParams {
                friction_feedforward: Some(friction),
                friction_source: SpeedSource::Reference,
                lugre: Some(lugre(d)),
                lugre_source: SpeedSource::Measured,
                reference_feedforward: Some(reference),
                hunting: Some(HuntingMeasure::Knock(knock)),
                dither: Some(dither),
                ..base
            }),
        ),
    ]
}

/// Rigid drive with Karnopp friction (stuck while `|net| <= mS`, sliding against
/// `mC sign(w) + kv w`), the torque held over the sample, 100 explicit substeps per sample with
/// the stop located within its substep. A source of realistic inputs (the drive sticks, rests,
/// hunts), not an accurate simulation.
#[derive(Clone, Copy, Debug, Default)]
pub struct StickSlipPlant {
    pub a: f64,
    pub w: f64,
}

impl StickSlipPlant {
    pub fn step(&mut self, d: Drive, m1: f64, m2: f64) {
        let n = 100;
        let h = d.t / n as f64;
        let net = m1 - m2;
        for _ in 0..n {
            if self.w == 0.0 && net.abs() <= BREAKAWAY {
                continue;
            }
            let dir = if self.w != 0.0 {
                self.w.signum()
            } else {
                net.signum()
            };
            let acc = (net - dir * COULOMB - VISCOUS * self.w) / d.tm;
            let next = self.w + h * acc;
            if self.w != 0.0 && next * dir <= 0.0 {
                let stop = -self.w / acc;
                self.a += self.w * stop / (2.0 * d.tb);
                self.w = 0.0;
            } else {
                self.a += h * (self.w + next) / (2.0 * d.tb);
                self.w = next;
            }
        }
    }
}
