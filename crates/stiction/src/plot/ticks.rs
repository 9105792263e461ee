//! Axis ticks: round values at 1, 2 or 5 times a power of ten, one label format per axis (the
//! same decimals on every tick), a common power of ten and, for a narrow range far from zero,
//! a common offset named in the axis label instead of on every tick; decades on log axes.

/// One axis: its range, its ticks and how its labels read.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Lower end of the axis (for a log axis, of `log10` of the value).
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Tick positions (axis coordinates).
    pub ticks: Vec<f64>,
    /// Positions of the light grid lines (log axes: 2..9 times each decade).
    pub minor: Vec<f64>,
    /// Tick labels, one per tick.
    pub labels: Vec<String>,
    /// Labels are `(v - offset) / 10^exponent`.
    pub exponent: i32,
    /// Subtracted from every value before scaling (0 unless the range is narrow and far from 0).
    pub offset: f64,
    /// Decimals of every label.
    pub decimals: usize,
    /// Log axis: coordinates are `log10` of the values.
    pub log: bool,
}

/// The tick step of `span` for about `count` ticks: 1, 2 or 5 times a power of ten.
fn step(span: f64, count: usize) -> f64 {
    let raw = span / count.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

/// A finite, non-empty range (a single value is widened around itself).
fn sane(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if hi > lo && (hi - lo) > 1e-12 * lo.abs().max(hi.abs()) {
        return (lo, hi);
    }
    let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
    (lo - d, hi + d)
}

/// The decimal digit count that shows `step` (scaled) exactly: 0 for 1, 2, 5 and their
/// multiples of ten, 1 for 0.5, 2 for 0.05.
fn decimals_of(step: f64) -> usize {
    let d = -(step.log10() + 1e-9).floor();
    d.max(0.0) as usize
}

impl Axis {
    /// A linear axis over `[lo, hi]` with about `count` ticks. `snap`: the axis ends at the ticks
    /// around the range (value axes); otherwise it is the range itself (time axes).
    pub fn linear(lo: f64, hi: f64, count: usize, snap: bool) -> Axis {
        let (lo, hi) = sane(lo, hi);
        let s = step(hi - lo, count);
        // k steps, divided by the exact integer 1/s below 1 so that 0.4996 reads 0.4996.
        let at = |k: f64| {
            if s < 1.0 {
                k / (1.0 / s).round()
            } else {
                k * s
            }
        };
        let (lo, hi) = if snap {
            (at((lo / s + 1e-9).floor()), at((hi / s - 1e-9).ceil()))
        } else {
            (lo, hi)
        };
        let first = (lo / s - 1e-9).ceil() as i64;
        let last = (hi / s + 1e-9).floor() as i64;
        let ticks: Vec<f64> = (first..=last).map(|k| at(k as f64)).collect();
        // A narrow range far from zero: the labels count from a round offset near the middle.
        let span = hi - lo;
        let big = lo.abs().max(hi.abs());
        let offset = if span < 1e-2 * big {
            // A round number near the middle, at the next power of ten above the span (divided
            // by an exact power of ten, so that it prints as it reads).
            let e = span.log10().floor() as i32 + 1;
            let mid = 0.5 * (lo + hi);
            if e < 0 {
                let k = 10f64.powi(-e);
                (mid * k).round() / k
            } else {
                let k = 10f64.powi(e);
                (mid / k).round() * k
            }
        } else {
            0.0
        };
        let big = ticks
            .iter()
            .fold(0.0f64, |m, t| m.max((t - offset).abs()))
            .max(s);
        let exponent = if (1e-2..1e4).contains(&big) {
            0
        } else {
            (big.log10() + 1e-9).floor() as i32
        };
        let decimals = decimals_of(s / 10f64.powi(exponent));
        let mut axis = Axis {
            lo,
            hi,
            ticks,
            minor: Vec::new(),
            labels: Vec::new(),
            exponent,
            offset,
            decimals,
            log: false,
        };
        axis.labels = axis.ticks.iter().map(|&t| axis.format(t)).collect();
        axis
    }

    /// A log axis over the positive values `[lo, hi]`: whole decades, ticks at the decades
    /// (every second or third one on a wide range), light lines at 2..9 times each decade.
    pub fn log(lo: f64, hi: f64) -> Axis {
        let (lo, hi) = if lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite() {
            (lo, hi)
        } else if hi > 0.0 && hi.is_finite() {
            (hi / 10.0, hi * 10.0)
        } else {
            (0.1, 10.0)
        };
        let a = (lo.log10() + 1e-9).floor();
        let b = (hi.log10() - 1e-9).ceil().max(a + 1.0);
        let every = ((b - a) / 8.0).ceil().max(1.0) as i64;
        let ticks: Vec<f64> = (a as i64..=b as i64)
            .filter(|k| k.rem_euclid(every) == 0)
            .map(|k| k as f64)
            .collect();
        let minor = if every == 1 {
            (a as i64..b as i64)
                .flat_map(|k| (2..10).map(move |m| k as f64 + (m as f64).log10()))
                .collect()
        } else {
            (a as i64..b as i64).map(|k| k as f64).collect()
        };
        let mut axis = Axis {
            lo: a,
            hi: b,
            ticks,
            minor,
            labels: Vec::new(),
            exponent: 0,
            offset: 0.0,
            decimals: 0,
            log: true,
        };
        axis.labels = axis.ticks.iter().map(|&t| axis.format(t)).collect();
        axis
    }

    /// A fixed linear axis with the given ticks (the pole map's unit square).
    pub fn fixed(lo: f64, hi: f64, ticks: &[f64], decimals: usize) -> Axis {
        let mut axis = Axis {
            lo,
            hi,
            ticks: ticks.to_vec(),
            minor: Vec::new(),
            labels: Vec::new(),
            exponent: 0,
            offset: 0.0,
            decimals,
            log: false,
        };
        axis.labels = axis.ticks.iter().map(|&t| axis.format(t)).collect();
        axis
    }

    /// The axis coordinate of a value (`log10` on a log axis; `None` for a value a log axis
    /// cannot show).
    pub fn coord(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        if self.log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    }

    /// The label of the axis coordinate `c`, in this axis' one format.
    pub fn format(&self, c: f64) -> String {
        if self.log {
            return power_of_ten(c.round() as i32);
        }
        let v = (c - self.offset) / 10f64.powi(self.exponent);
        let d = self.decimals;
        let s = format!("{v:.d$}");
        // No "-0" or "-0.00".
        if s.trim_start_matches('-')
            .chars()
            .all(|ch| ch == '0' || ch == '.')
        {
            s.trim_start_matches('-').to_string()
        } else {
            s.replace('-', "\u{2212}")
        }
    }

    /// The axis label: `quantity (unit)`, with the common offset and power of ten:
    /// `a \u{2212} 0.5 (\u{d7}1e-6 p.u.)`.
    pub fn label(&self, quantity: &str, unit: &str) -> String {
        let mut q = quantity.to_string();
        if self.offset != 0.0 {
            let o = self.offset;
            let mag = format!("{:.12}", o.abs());
            let mag = mag.trim_end_matches('0').trim_end_matches('.');
            q = format!("{q} {} {mag}", if o > 0.0 { "\u{2212}" } else { "+" });
        }
        let scale = if self.exponent != 0 {
            format!("\u{d7}1e{} ", self.exponent)
        } else {
            String::new()
        };
        if unit.is_empty() && scale.is_empty() {
            q
        } else {
            format!("{q} ({scale}{unit})").replace(" )", ")")
        }
    }
}

/// `10` with a superscript exponent.
pub fn power_of_ten(e: i32) -> String {
    const SUP: [char; 10] = [
        '\u{2070}', '\u{b9}', '\u{b2}', '\u{b3}', '\u{2074}', '\u{2075}', '\u{2076}', '\u{2077}',
        '\u{2078}', '\u{2079}',
    ];
    let mut s = String::from("10");
    if e < 0 {
        s.push('\u{207b}');
    }
    for ch in e.unsigned_abs().to_string().chars() {
        s.push(SUP[ch.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// A number for an annotation: 3 significant digits, plain between 1e-3 and 1e4, else with an
/// exponent (`1.20e-5`).
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if (1e-3..1e4).contains(&a) {
        let d = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.2e}")
    }
}

/// A number for a legend: 2 significant digits, plain between 1e-3 and 1e5 (`0.23`, `20`,
/// `7400`), else with an exponent (`1.2e-5`).
pub fn sig2(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if (1e-3..1e5).contains(&a) {
        let e = a.log10().floor() as i32;
        let d = (1 - e).max(0) as usize;
        let r = 10f64.powi(e - 1);
        format!("{:.d$}", (v / r).round() * r)
    } else {
        format!("{v:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_of_a_small_range_share_one_exponent() {
        let a = Axis::linear(0.0, 3e-3, 4, true);
        assert_eq!(a.labels, ["0", "1", "2", "3"]);
        assert_eq!(a.exponent, -3);
        assert_eq!(a.label("e", "p.u."), "e (\u{d7}1e-3 p.u.)");
        assert_eq!((a.lo, a.hi), (0.0, 3e-3));
    }

    #[test]
    fn every_label_of_an_axis_has_the_same_decimals() {
        for (lo, hi) in [
            (0.0, 0.5),
            (-0.0031, 0.0052),
            (-2.3e-5, 6.1e-5),
            (0.07, 0.31),
            (-1.5, 2.5),
            (12.0, 480.0),
            (0.0, 3.0),
            (-4.2e5, 1.3e6),
            (0.4996, 0.5002),
        ] {
            let a = Axis::linear(lo, hi, 5, true);
            assert!(a.lo <= lo && a.hi >= hi, "{lo} {hi}: {a:?}");
            assert!(a.ticks.len() >= 3 && a.ticks.len() <= 11, "{a:?}");
            let dec = |s: &str| s.split('.').nth(1).map_or(0, str::len);
            let d = dec(&a.labels[0]);
            assert!(a.labels.iter().all(|l| dec(l) == d), "{:?}", a.labels);
            // No label mixes in an exponent: the power of ten is the axis label's.
            assert!(a.labels.iter().all(|l| !l.contains('e')), "{:?}", a.labels);
            // The labels read back as the ticks.
            for (t, l) in a.ticks.iter().zip(&a.labels) {
                let v: f64 = l.replace('\u{2212}', "-").parse().unwrap();
                let back = v * 10f64.powi(a.exponent) + a.offset;
                assert!((back - t).abs() <= 1e-9 * (a.hi - a.lo), "{t} vs {l}");
            }
        }
        let a = Axis::linear(0.0, 0.5, 5, true);
        assert_eq!(a.labels, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5"]);
        assert_eq!(a.label("position a", "p.u."), "position a (p.u.)");
        let a = Axis::linear(-2.0e-5, 6.0e-5, 4, true);
        assert_eq!(a.exponent, -5);
        assert_eq!(a.labels, ["\u{2212}2", "0", "2", "4", "6"]);
    }

    #[test]
    fn a_narrow_range_far_from_zero_counts_from_an_offset() {
        let a = Axis::linear(0.499_994, 0.500_004, 4, true);
        assert_eq!(a.offset, 0.5);
        assert_eq!(a.exponent, -5);
        assert_eq!(a.labels, ["\u{2212}1.0", "\u{2212}0.5", "0.0", "0.5"]);
        assert_eq!(a.label("a", "p.u."), "a \u{2212} 0.5 (\u{d7}1e-5 p.u.)");
    }

    #[test]
    fn legend_numbers_have_two_significant_digits() {
        assert_eq!(sig2(0.227), "0.23");
        assert_eq!(sig2(20.04), "20");
        assert_eq!(sig2(7448.0), "7400");
        assert_eq!(sig2(0.0159), "0.016");
        assert_eq!(sig2(1.23e-5), "1.2e-5");
        assert_eq!(sig2(0.0), "0");
    }

    #[test]
    fn a_time_axis_keeps_its_range() {
        let a = Axis::linear(1.0, 1.5, 5, false);
        assert_eq!((a.lo, a.hi), (1.0, 1.5));
        assert_eq!(a.labels, ["1.0", "1.1", "1.2", "1.3", "1.4", "1.5"]);
    }

    #[test]
    fn log_axes_label_decades_as_powers_of_ten() {
        let a = Axis::log(0.016, 250.0);
        assert_eq!((a.lo, a.hi), (-2.0, 3.0));
        assert_eq!(
            a.labels,
            [
                "10\u{207b}\u{b2}",
                "10\u{207b}\u{b9}",
                "10\u{2070}",
                "10\u{b9}",
                "10\u{b2}",
                "10\u{b3}"
            ]
        );
        assert_eq!(a.minor.len(), 5 * 8);
        assert_eq!(a.coord(100.0), Some(2.0));
        assert_eq!(a.coord(-1.0), None);
        // A wide range labels every second decade.
        let a = Axis::log(1e-3, 1e9);
        assert!(a.ticks.len() <= 9, "{:?}", a.ticks);
    }
}
