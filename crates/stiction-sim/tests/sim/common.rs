//! Shared test helpers: Table I gains and small controllers written independently of the crate.

use stiction_sim::{Controller, Measurement};

/// Table I, position loop, Km = 0, for the plant (TM, TB, Tei) at sampling time T:
/// TS = T + Tei, Te = TS/(D4 D3 D2), TI = D3 D2^2 Te^2 / TM, Kw = D2 Te / TI, Ka = TB / Te.
pub struct Gains {
    pub ka: f64,
    pub t_over_ti: f64,
    pub kw: f64,
}

pub fn table_one_position(tm: f64, tb: f64, tei: f64, t: f64) -> Gains {
    let (d2, d3, d4) = (0.38, 0.5, 0.5);
    let ts = t + tei;
    let te = ts / (d4 * d3 * d2);
    let ti = d3 * d2 * d2 * te * te / tm;
    let kw = d2 * te / ti;
    Gains {
        ka: tb / te,
        t_over_ti: t / ti,
        kw,
    }
}

/// P position + modified PI speed controller exactly as MODEL.md:
/// wR = Ka (aR - am); wm = (TB/T)(am - am_prev); I += (T/TI)(wR - wm); m1R = I - Kw wm.
/// (`speed` comes from the engine's measurement, which is eq. (1).)
pub struct PPi {
    pub g: Gains,
    pub integral: f64,
    pub last: [f64; 3],
}

impl PPi {
    pub fn new(g: Gains) -> Self {
        Self {
            g,
            integral: 0.0,
            last: [0.0; 3],
        }
    }
}

impl Controller for PPi {
    fn update(&mut self, m: &Measurement) -> f64 {
        let wr = self.g.ka * (m.reference - m.position);
        self.integral += self.g.t_over_ti * (wr - m.speed);
        let p = -self.g.kw * m.speed;
        self.last = [wr, self.integral, p];
        self.integral + p
    }
    fn channels(&self) -> &[&'static str] {
        &["speed_ref", "integral", "proportional"]
    }
    fn report(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.last);
    }
}

/// Open-loop torque reference from a function of the sample.
pub struct OpenLoop<F: FnMut(&Measurement) -> f64>(pub F);

impl<F: FnMut(&Measurement) -> f64> Controller for OpenLoop<F> {
    fn update(&mut self, m: &Measurement) -> f64 {
        (self.0)(m)
    }
}

/// Largest absolute value.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Largest absolute difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}
