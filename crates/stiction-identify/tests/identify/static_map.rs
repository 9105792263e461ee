//! Static friction map: stretches found in a synthetic record, Stribeck fit, breakaway.

use stiction_identify::{
    BreakawayOptions, IdentError, StaticPoint, StretchOptions, StribeckParam, breakaway,
    constant_speed_points, fit_stribeck, stribeck,
};

const T: f64 = 1e-3;
// [Fc, Fs, vs, d, Fv, off]
const TRUE: [f64; 6] = [3.0, 4.5, 0.02, 2.0, 8.0, 0.3];

/// Speed levels held 0.3 s each, ramps at 20 m/s^2 between them; force = Stribeck + M a.
fn staircase(levels: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut v, mut a, mut f) = (Vec::new(), Vec::new(), Vec::new());
    let mut prev = 0.0;
    for &level in levels {
        let ramp = ((level - prev).abs() / (20.0 * T)).ceil().max(1.0) as usize;
        let acc = (level - prev) / (ramp as f64 * T);
        for k in 0..ramp {
            let s = prev + acc * k as f64 * T;
            v.push(s);
            a.push(acc);
            f.push(stribeck(&TRUE, s) + 2.5 * acc);
        }
        for _ in 0..300 {
            v.push(level);
            a.push(0.0);
            f.push(stribeck(&TRUE, level));
        }
        prev = level;
    }
    (v, a, f)
}

fn levels() -> Vec<f64> {
    let mags = [0.004, 0.008, 0.012, 0.025, 0.035, 0.05, 0.1, 0.3, 1.0, 2.0];
    mags.iter().flat_map(|&m| [m, -m]).collect()
}

#[test]
fn stretches_are_found_with_their_means() {
    let (v, a, f) = staircase(&levels());
    let pts = constant_speed_points(&v, &a, &f, &StretchOptions::new(T)).unwrap();
    // Every held level above the default 1 % of 2.0 = 0.02 min speed: 0.025 .. 2.0, both signs.
    assert_eq!(pts.len(), 14, "{pts:?}");
    for p in &pts {
        assert!((p.force - stribeck(&TRUE, p.speed)).abs() < 1e-9);
        assert!(p.samples >= 50);
    }
}

#[test]
fn stribeck_curve_is_recovered() {
    let (v, a, f) = staircase(&levels());
    let opts = StretchOptions {
        min_speed: Some(0.001),
        ..StretchOptions::new(T)
    };
    let pts = constant_speed_points(&v, &a, &f, &opts).unwrap();
    assert_eq!(pts.len(), 20);
    let fit = fit_stribeck(&pts).unwrap();
    // Exact points: the optimum is the truth to the solver's tolerance (1e-6 relative allows for
    // the conditioning of vs and d, which enter only through the few low-speed points).
    for (e, want) in fit.parameters.iter().zip(TRUE) {
        assert!(
            (e.value - want).abs() <= 1e-6 * want.abs(),
            "{:?}",
            fit.parameters
        );
    }
    assert!(fit.residual_norm < 1e-8);
}

#[test]
fn points_far_above_the_stribeck_speed_leave_it_undetermined() {
    let mags = [0.3, 0.5, 0.8, 1.0, 1.5, 2.0];
    let pts: Vec<StaticPoint> = mags
        .iter()
        .flat_map(|&m| [m, -m])
        .enumerate()
        .map(|(i, s)| StaticPoint {
            speed: s,
            force: stribeck(&TRUE, s) + 0.01 * ((i * 7) % 5) as f64,
            start: 0,
            samples: 100,
        })
        .collect();
    let fit = fit_stribeck(&pts).unwrap();
    let bad = fit.badly_identified();
    for p in [
        StribeckParam::Static,
        StribeckParam::StribeckSpeed,
        StribeckParam::Exponent,
    ] {
        assert!(
            bad.contains(&p),
            "{p:?} reported as identified: {:?}",
            fit.parameters
        );
    }
    assert!(
        !bad.contains(&StribeckParam::Viscous),
        "{:?}",
        fit.parameters
    );
    for e in &fit.parameters {
        assert!(e.value.is_finite() && e.std.is_none_or(f64::is_finite));
    }
}

#[test]
fn too_few_stretches_are_refused() {
    let pts = vec![
        StaticPoint {
            speed: 1.0,
            force: 1.0,
            start: 0,
            samples: 1
        };
        6
    ];
    assert_eq!(
        fit_stribeck(&pts).unwrap_err(),
        IdentError::TooFewStretches {
            found: 6,
            needed: 7
        }
    );
}

#[test]
fn breakaway_after_rest_per_direction() {
    // 0.2 s at rest while the force ramps to 4.5, then motion; later rest, then negative motion.
    let mut v = vec![0.0; 200];
    let mut f: Vec<f64> = (0..200).map(|k| 4.5 * k as f64 / 199.0).collect();
    v.extend((1..=100).map(|k| 0.01 * k as f64));
    f.extend(std::iter::repeat_n(3.5, 100));
    v.extend(vec![0.0; 150]);
    f.extend((0..150).map(|k| -4.0 * k as f64 / 149.0));
    v.extend((1..=50).map(|k| -0.02 * k as f64));
    f.extend(std::iter::repeat_n(-3.2, 50));
    let b = breakaway(&v, &f, &BreakawayOptions::new(T)).unwrap();
    // Rest band 1 % of 1.0 = 0.01: the first sample above it is the second of the ramp.
    let p = b.positive.unwrap();
    assert_eq!((p.index, p.direction), (201, 1));
    assert_eq!(p.force, 3.5);
    let n = b.negative.unwrap();
    assert_eq!((n.index, n.direction), (450, -1));
    assert_eq!(n.force, 3.2);
    assert_eq!(b.events.len(), 2);
    // Too short a rest: no onset counts.
    let opts = BreakawayOptions {
        rest_duration: 0.5,
        ..BreakawayOptions::new(T)
    };
    let b = breakaway(&v, &f, &opts).unwrap();
    assert!(b.positive.is_none() && b.negative.is_none());
    // Never at rest.
    let b = breakaway(&[1.0; 50], &[1.0; 50], &BreakawayOptions::new(T)).unwrap();
    assert!(b.events.is_empty());
}
