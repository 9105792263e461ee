//! Digital low-pass filters as second-order sections and zero-phase filtering, computed as
//! `scipy.signal` computes them (`butter`, `cheby1`, `sosfilt`, `sosfiltfilt`, `decimate`), so
//! records identified here and in a Python notebook agree to rounding.

use std::f64::consts::PI;

use crate::error::{IdentError, check_finite, check_positive};

/// Largest filter order accepted by the designs (scipy has no limit; beyond 16 sections of a
/// low-pass are numerically meaningless for identification).
pub const MAX_ORDER: usize = 16;

/// Order of the decimation (anti-aliasing) filter, as `scipy.signal.decimate` (`ftype='iir'`).
pub const DECIMATION_ORDER: usize = 8;

/// Pass-band ripple of the decimation filter (dB), as `scipy.signal.decimate`.
pub const DECIMATION_RIPPLE_DB: f64 = 0.05;

/// Cut-off of the decimation filter as a fraction of the new Nyquist frequency (`0.8 / q` of the
/// old one), as `scipy.signal.decimate`.
pub const DECIMATION_CUTOFF: f64 = 0.8;

/// A digital filter as cascaded second-order sections in scipy's layout: each row
/// `[b0, b1, b2, a0, a1, a2]` is `(b0 + b1 z^-1 + b2 z^-2) / (a0 + a1 z^-1 + a2 z^-2)`, `a0 = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    sections: Vec<[f64; 6]>,
}

impl Sos {
    /// Wraps given sections; at least one, every coefficient finite, every `a0 = 1` (as scipy's
    /// `sosfilt` requires).
    pub fn new(sections: Vec<[f64; 6]>) -> Result<Sos, IdentError> {
        if sections.is_empty() {
            return Err(IdentError::InvalidParameter {
                field: "sections",
                value: 0.0,
                constraint: "at least one section",
            });
        }
        for s in &sections {
            if let Some(v) = s.iter().find(|v| !v.is_finite()) {
                return Err(IdentError::InvalidParameter {
                    field: "sections",
                    value: *v,
                    constraint: "every coefficient finite",
                });
            }
            if s[3] != 1.0 {
                return Err(IdentError::InvalidParameter {
                    field: "sections",
                    value: s[3],
                    constraint: "a0 = 1 in every section",
                });
            }
        }
        Ok(Sos { sections })
    }

    /// The sections, first applied first.
    pub fn sections(&self) -> &[[f64; 6]] {
        &self.sections
    }

    /// `scipy.signal.butter(order, cutoff_hz, fs=sample_rate_hz, output='sos')`: Butterworth
    /// low-pass by the bilinear transform with the cut-off pre-warped (exactly -3 dB at
    /// `cutoff_hz`). `order` in `1..=16`, `0 < cutoff_hz < sample_rate_hz / 2`.
    pub fn butterworth_lowpass(
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<Sos, IdentError> {
        check_order(order)?;
        check_positive("sample_rate_hz", sample_rate_hz)?;
        let wn = 2.0 * cutoff_hz / sample_rate_hz;
        if !(cutoff_hz.is_finite() && wn > 0.0 && wn < 1.0) {
            return Err(IdentError::InvalidParameter {
                field: "cutoff_hz",
                value: cutoff_hz,
                constraint: "0 < cutoff_hz < sample_rate_hz / 2",
            });
        }
        // buttap: p = -exp(i pi m / (2N)), m = -N+1, -N+3, ..., N-1; k = 1.
        let n = order as f64;
        let poles: Vec<C> = ms(order)
            .map(|m| {
                let theta = PI * m / (2.0 * n);
                C::new(-theta.cos(), -theta.sin())
            })
            .collect();
        Ok(Sos {
            sections: digital_lowpass(&poles, 1.0, wn),
        })
    }

    /// `scipy.signal.cheby1(order, ripple_db, normalized_cutoff, output='sos')`: Chebyshev type I
    /// low-pass, `ripple_db` of pass-band ripple, cut-off (where the gain leaves the ripple band)
    /// as a fraction of the Nyquist frequency. `order` in `1..=16`, `ripple_db > 0`,
    /// `0 < normalized_cutoff < 1`.
    pub fn chebyshev1_lowpass(
        order: usize,
        ripple_db: f64,
        normalized_cutoff: f64,
    ) -> Result<Sos, IdentError> {
        check_order(order)?;
        check_positive("ripple_db", ripple_db)?;
        if !(normalized_cutoff > 0.0 && normalized_cutoff < 1.0) {
            return Err(IdentError::InvalidParameter {
                field: "normalized_cutoff",
                value: normalized_cutoff,
                constraint: "0 < normalized_cutoff < 1 (1 = Nyquist)",
            });
        }
        // cheb1ap: poles on an ellipse, p = -sinh(mu + i theta).
        let eps = (10f64.powf(0.1 * ripple_db) - 1.0).sqrt();
        let n = order as f64;
        let mu = 1.0 / n * (1.0 / eps).asinh();
        let poles: Vec<C> = ms(order)
            .map(|m| {
                let theta = PI * m / (2.0 * n);
                C::new(-(mu.sinh() * theta.cos()), -(mu.cosh() * theta.sin()))
            })
            .collect();
        let mut k = poles
            .iter()
            .fold(C::new(1.0, 0.0), |acc, p| acc * p.neg())
            .re;
        if order.is_multiple_of(2) {
            k /= (1.0 + eps * eps).sqrt();
        }
        if !k.is_finite() {
            return Err(IdentError::InvalidParameter {
                field: "ripple_db",
                value: ripple_db,
                constraint: "small enough for a finite gain",
            });
        }
        Ok(Sos {
            sections: digital_lowpass(&poles, k, normalized_cutoff),
        })
    }

    /// The decimation filter of `scipy.signal.decimate(x, q, ftype='iir')`: Chebyshev I of order
    /// 8, 0.05 dB ripple, cut-off `0.8 / q` of the Nyquist frequency. `q >= 1`.
    pub fn decimation(q: usize) -> Result<Sos, IdentError> {
        if q == 0 {
            return Err(IdentError::InvalidParameter {
                field: "q",
                value: 0.0,
                constraint: "decimation factor >= 1",
            });
        }
        Sos::chebyshev1_lowpass(
            DECIMATION_ORDER,
            DECIMATION_RIPPLE_DB,
            DECIMATION_CUTOFF / q as f64,
        )
    }

    /// Samples of odd extension `sosfiltfilt` adds at each end (scipy's default `padlen`):
    /// `3 * (2 * sections + 1 - min(#(b2 == 0), #(a2 == 0)))`. A signal needs more samples.
    pub fn padlen(&self) -> usize {
        let b2_zero = self.sections.iter().filter(|s| s[2] == 0.0).count();
        let a2_zero = self.sections.iter().filter(|s| s[5] == 0.0).count();
        3 * (2 * self.sections.len() + 1 - b2_zero.min(a2_zero))
    }

    /// Gain at zero frequency, `prod(sum(b) / sum(a))` over the sections.
    pub fn dc_gain(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| (s[0] + s[1] + s[2]) / (s[3] + s[4] + s[5]))
            .product()
    }

    /// `scipy.signal.sosfilt_zi`: the state of every section for a unit step in steady state
    /// (multiply by the first sample to start without a transient).
    pub fn steady_state(&self) -> Vec<[f64; 2]> {
        let mut scale = 1.0;
        self.sections
            .iter()
            .map(|s| {
                let (b0, b1, b2, a1, a2) = (s[0], s[1], s[2], s[4], s[5]);
                // lfilter_zi: solve (I - A^T) zi = b[1:] - a[1:] b0 for the 2x2 companion A.
                let (r0, r1) = (b1 - a1 * b0, b2 - a2 * b0);
                let z0 = (r0 + r1) / (1.0 + a1 + a2);
                let z1 = r1 - a2 * z0;
                let zi = [scale * z0, scale * z1];
                scale *= (b0 + b1 + b2) / (s[3] + a1 + a2);
                zi
            })
            .collect()
    }
}

fn check_order(order: usize) -> Result<(), IdentError> {
    if (1..=MAX_ORDER).contains(&order) {
        Ok(())
    } else {
        Err(IdentError::InvalidParameter {
            field: "order",
            value: order as f64,
            constraint: "1 <= order <= 16",
        })
    }
}

/// `m = -N+1, -N+3, ..., N-1` (numpy's `arange(-N+1, N, 2)`).
fn ms(order: usize) -> impl Iterator<Item = f64> {
    let n = order as i64;
    (0..n).map(move |i| (-n + 1 + 2 * i) as f64)
}

/// lp2lp_zpk to the pre-warped cut-off, bilinear_zpk at fs = 2, zpk2sos (`pairing='nearest'`)
/// of an all-pole analog prototype (`poles`, gain `k`), as scipy's `iirfilter` does.
fn digital_lowpass(analog_poles: &[C], k: f64, wn: f64) -> Vec<[f64; 6]> {
    let order = analog_poles.len();
    let fs2 = 4.0;
    let warped = 2.0 * 2.0 * (PI * wn / 2.0).tan();
    let p: Vec<C> = analog_poles.iter().map(|p| p.scale(warped)).collect();
    let k = k * warped.powi(order as i32);
    let prod = p
        .iter()
        .fold(C::new(1.0, 0.0), |acc, p| acc * (C::new(fs2, 0.0) - *p));
    let k = k * (C::new(1.0, 0.0) / prod).re;
    let pz: Vec<C> = p
        .iter()
        .map(|p| (C::new(fs2, 0.0) + *p) / (C::new(fs2, 0.0) - *p))
        .collect();
    // Every analog zero is at infinity: all digital zeros at z = -1.
    let mut zeros = vec![-1.0; order];
    let mut poles = pz;
    let n_sections = order.div_ceil(2);
    if !order.is_multiple_of(2) {
        poles.push(C::new(0.0, 0.0));
        zeros.push(0.0);
    }
    // _cplxreal: complex poles once (positive imaginary part), sorted by real then |imag|;
    // then the real ones, ascending.
    let tol = 100.0 * f64::EPSILON;
    let is_real = |z: &C| z.im.abs() <= tol * z.abs();
    let mut complex: Vec<C> = poles
        .iter()
        .filter(|z| !is_real(z) && z.im > 0.0)
        .copied()
        .collect();
    complex.sort_by(|a, b| {
        a.re.total_cmp(&b.re)
            .then(a.im.abs().total_cmp(&b.im.abs()))
    });
    let mut reals: Vec<f64> = poles.iter().filter(|z| is_real(z)).map(|z| z.re).collect();
    reals.sort_by(f64::total_cmp);
    let mut p: Vec<C> = complex;
    p.extend(reals.iter().map(|&r| C::new(r, 0.0)));
    zeros.sort_by(f64::total_cmp);

    // Digital: the "worst" pole is the one closest to the unit circle.
    let worst = |p: &[C], only_real: bool| -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, z) in p.iter().enumerate() {
            if only_real && z.im != 0.0 {
                continue;
            }
            let d = (1.0 - z.abs()).abs();
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((i, d));
            }
        }
        best.map(|(i, _)| i)
    };
    let nearest_zero = |z: &[f64], to: C| -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, &zr) in z.iter().enumerate() {
            let d = (zr - to.re).hypot(to.im);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    };
    let mut sos = vec![[0.0; 6]; n_sections];
    // Sections built from the last: the worst poles end up last.
    for si in (0..n_sections).rev() {
        let Some(i1) = worst(&p, false) else { break };
        let p1 = p.remove(i1);
        let reals_left = p.iter().any(|z| z.im == 0.0);
        if p1.im == 0.0 && !reals_left {
            // Last remaining real pole: a first-order section.
            let z1 = zeros.remove(nearest_zero(&zeros, p1));
            sos[si] = [1.0, -z1, 0.0, 1.0, -p1.re, 0.0];
            continue;
        }
        let a = if p1.im == 0.0 {
            let i2 = worst(&p, true).unwrap_or(0);
            let p2 = p.remove(i2).re;
            [1.0, -(p1.re + p2), p1.re * p2]
        } else {
            [1.0, -(p1.re + p1.re), p1.re * p1.re + p1.im * p1.im]
        };
        let b = if zeros.is_empty() {
            [0.0, 0.0, 1.0]
        } else {
            let z1 = zeros.remove(nearest_zero(&zeros, p1));
            if zeros.is_empty() {
                [0.0, 1.0, -z1]
            } else {
                let z2 = zeros.remove(nearest_zero(&zeros, p1));
                [1.0, -z2 + -z1, z1 * z2]
            }
        };
        sos[si] = [b[0], b[1], b[2], a[0], a[1], a[2]];
    }
    for c in &mut sos[0][..3] {
        *c *= k;
    }
    sos
}

/// `scipy.signal.sosfilt(sos, x)`: the cascade from rest (zero state), direct form II
/// transposed in every section.
pub fn sosfilt(sos: &Sos, x: &[f64]) -> Result<Vec<f64>, IdentError> {
    check_finite("x", x)?;
    let mut y = x.to_vec();
    let mut zi = vec![[0.0; 2]; sos.sections.len()];
    run(&sos.sections, &mut zi, y.iter_mut());
    finite_out("sosfilt output", y)
}

/// `scipy.signal.sosfiltfilt(sos, x)` with its defaults: odd extension by `sos.padlen()` samples at
/// each end, forward pass from `sosfilt_zi` times the first extended sample, backward pass from
/// `sosfilt_zi` times the last forward output, extension removed. Zero phase, squared magnitude.
/// `x` needs more than `padlen` samples ([`IdentError::TooShort`]).
pub fn sosfiltfilt(sos: &Sos, x: &[f64]) -> Result<Vec<f64>, IdentError> {
    check_finite("x", x)?;
    let edge = sos.padlen();
    if x.len() <= edge {
        return Err(IdentError::TooShort {
            field: "x",
            len: x.len(),
            needed: edge + 1,
            reason: "zero-phase filtering extends the signal by padlen samples reflected about \
                     each end, which needs more than padlen samples",
        });
    }
    let n = x.len();
    let mut ext = Vec::with_capacity(n + 2 * edge);
    let (first, last) = (x[0], x[n - 1]);
    ext.extend((1..=edge).rev().map(|i| 2.0 * first - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=edge).map(|i| 2.0 * last - x[n - 1 - i]));
    let zi = sos.steady_state();
    let mut state: Vec<[f64; 2]> = zi.iter().map(|z| [z[0] * ext[0], z[1] * ext[0]]).collect();
    run(&sos.sections, &mut state, ext.iter_mut());
    let y0 = ext[ext.len() - 1];
    for (s, z) in state.iter_mut().zip(&zi) {
        *s = [z[0] * y0, z[1] * y0];
    }
    run(&sos.sections, &mut state, ext.iter_mut().rev());
    ext.truncate(edge + n);
    ext.drain(..edge);
    finite_out("sosfiltfilt output", ext)
}

/// The zero-phase decimation filter of [`decimate`] without the down-sampling: every column of a
/// regression filtered this way keeps its sample indices (and the equation between columns).
/// `q >= 1`; `x` needs more than 27 samples (the filter's padlen).
pub fn decimation_lowpass(x: &[f64], q: usize) -> Result<Vec<f64>, IdentError> {
    let sos = Sos::decimation(q)?;
    sosfiltfilt(&sos, x)
}

/// `scipy.signal.decimate(x, q, ftype='iir', zero_phase=True)`: [`decimation_lowpass`], then every
/// `q`-th sample from the first (`ceil(len / q)` samples). `q = 1` filters too, as scipy does.
pub fn decimate(x: &[f64], q: usize) -> Result<Vec<f64>, IdentError> {
    let y = decimation_lowpass(x, q)?;
    Ok(y.into_iter().step_by(q).collect())
}

/// The cascade over `samples`, in place, from `state` (left at the final state).
fn run<'a>(
    sections: &[[f64; 6]],
    state: &mut [[f64; 2]],
    samples: impl Iterator<Item = &'a mut f64>,
) {
    for v in samples {
        let mut x = *v;
        for (s, z) in sections.iter().zip(state.iter_mut()) {
            let y = s[0] * x + z[0];
            z[0] = s[1] * x - s[4] * y + z[1];
            z[1] = s[2] * x - s[5] * y;
            x = y;
        }
        *v = x;
    }
}

fn finite_out(what: &'static str, y: Vec<f64>) -> Result<Vec<f64>, IdentError> {
    if y.iter().all(|v| v.is_finite()) {
        Ok(y)
    } else {
        Err(IdentError::NonFiniteResult { what })
    }
}

/// The few complex operations the designs need (numpy's arithmetic).
#[derive(Debug, Clone, Copy, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    fn neg(self) -> C {
        C::new(-self.re, -self.im)
    }
    fn scale(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }
}

impl std::ops::Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
}

impl std::ops::Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
}

impl std::ops::Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

impl std::ops::Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        // Smith's algorithm, as numpy: no overflow of the squared denominator.
        if o.re.abs() >= o.im.abs() {
            let r = o.im / o.re;
            let d = o.re + o.im * r;
            C::new((self.re + self.im * r) / d, (self.im - self.re * r) / d)
        } else {
            let r = o.re / o.im;
            let d = o.re * r + o.im;
            C::new((self.re * r + self.im) / d, (self.im * r - self.re) / d)
        }
    }
}
