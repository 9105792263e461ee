//! Synthetic records: analytic trapezoid-speed motion of a rigid axis and a known force law.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// True parameters of the synthetic axis (force units N, position m).
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub inertia: f64,
    pub viscous_pos: f64,
    pub coulomb_pos: f64,
    pub viscous_neg: f64,
    pub coulomb_neg: f64,
    pub offset: f64,
}

pub const SYMMETRIC: Truth = Truth {
    inertia: 2.5,
    viscous_pos: 8.0,
    coulomb_pos: 3.0,
    viscous_neg: 8.0,
    coulomb_neg: 3.0,
    offset: 0.7,
};

/// A piecewise-constant acceleration profile: (duration s, acceleration m/s^2).
pub fn trapezoid_profile() -> Vec<(f64, f64)> {
    let a = 20.0;
    let mut segs = Vec::new();
    for _ in 0..2 {
        for v in [0.2, 0.5, 1.0, 2.0] {
            segs.push((v / a, a)); // 0 -> +v
            segs.push((0.4, 0.0));
            segs.push((2.0 * v / a, -a)); // +v -> -v
            segs.push((0.4, 0.0));
            segs.push((v / a, a)); // -v -> 0
            segs.push((0.2, 0.0)); // rest
        }
    }
    segs
}

/// Exact (position, speed, acceleration) at time `t` of the profile, from rest at 0.
pub fn motion_at(segs: &[(f64, f64)], t: f64) -> (f64, f64, f64) {
    let (mut t0, mut x, mut v) = (0.0, 0.0, 0.0);
    for &(d, a) in segs {
        if t < t0 + d {
            let s = t - t0;
            return (x + v * s + 0.5 * a * s * s, v + a * s, a);
        }
        x += v * d + 0.5 * a * d * d;
        v += a * d;
        t0 += d;
    }
    (x + v * (t - t0), v, 0.0)
}

/// A record: position quantized to `quantum` (0: none), force from the law plus Gaussian noise of
/// `noise` (N), sampled every `t`.
pub struct Record {
    pub position: Vec<f64>,
    pub speed: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub force: Vec<f64>,
}

pub fn record(truth: Truth, t: f64, quantum: f64, noise: f64, seed: u64) -> Record {
    let segs = trapezoid_profile();
    let duration: f64 = segs.iter().map(|s| s.0).sum();
    let n = (duration / t).floor() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut r = Record {
        position: Vec::with_capacity(n),
        speed: Vec::with_capacity(n),
        acceleration: Vec::with_capacity(n),
        force: Vec::with_capacity(n),
    };
    for k in 0..n {
        let (x, v, a) = motion_at(&segs, k as f64 * t);
        let q = if quantum > 0.0 {
            (x / quantum).round() * quantum
        } else {
            x
        };
        let fric = if v > 1e-12 {
            truth.viscous_pos * v + truth.coulomb_pos
        } else if v < -1e-12 {
            truth.viscous_neg * v - truth.coulomb_neg
        } else {
            0.0
        };
        let f = truth.inertia * a + fric + truth.offset + noise * normal.sample(&mut rng);
        r.position.push(q);
        r.speed.push(v);
        r.acceleration.push(a);
        r.force.push(f);
    }
    r
}
