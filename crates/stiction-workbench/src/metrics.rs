//! Metrics of a recorded run (IAE, ISE, ITAE, step-response figures, stick-slip and friction
//! figures), computed from a [`Trace`] at its sampling instants `t_k = kT`, `k = 0..=n`.
//!
//! Notation: `y_k` is the controlled output, the *true* position `a(kT)` in position mode or the
//! true speed `w(kT)` in speed mode; `r_k` the reference; `e_k = r_k - y_k` the control error. The
//! *window* is the steady-state part of the run, the samples with `t_k >= window_start`
//! (default: the second half). Every definition is repeated in the README. A figure that does not
//! apply to the run (no step, no reversal, no load step, ...) is `None`; nothing is ever NaN.

use stiction_design::LoopMode;

use stiction_sim::{FrictionMode, Trace};

/// What the metrics need beyond the trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsConfig {
    /// Speed or position mode (selects `y`).
    pub mode: LoopMode,
    /// Start of the steady-state window in s (default: half the run).
    pub window_start: f64,
    /// Time of a load-torque step, if the test has one (s).
    pub load_step: Option<f64>,
    /// For models without an exact stick mode (LuGre, none): a sample counts as stuck when
    /// `|w| < stick_speed` (per-unit speed). Ignored when the trace has `Stuck` modes.
    pub stick_speed: f64,
    /// `TB` in s (to turn a position reference into a speed for reversal detection).
    pub tb: f64,
    /// Encoder quantum (position unit), if the drive has one: motion of less than one quantum
    /// is not a limit cycle.
    pub encoder_quantum: Option<f64>,
}

/// Default `stick_speed` for dynamic friction: 1e-4 per-unit speed (well below any scenario's
/// reference speed, well above the bristle rate of pre-sliding, see the README).
pub const DEFAULT_STICK_SPEED: f64 = 1e-4;
/// Band of the settling time: 2 % of the step.
pub const SETTLING_BAND: f64 = 0.02;
/// Band of the recovery time after a load step: 10 % of the peak deviation.
pub const RECOVERY_BAND: f64 = 0.1;

/// A detected stick-slip (hunting) limit cycle in the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitCycle {
    /// Half the peak-to-peak excursion of `y` in the window (per-unit).
    pub amplitude: f64,
    /// Mean time between successive upward crossings of the window mean of `y` (s).
    pub period: f64,
}

/// A sustained oscillation in the window that never sticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    /// Half the peak-to-peak excursion of `y` over the last quarter of the window.
    pub amplitude: f64,
    /// Mean time between successive upward crossings of the window mean of `y` in the window's
    /// second half (s).
    pub period: f64,
}

/// Every metric of one run. Units: time in s, errors in the unit of `y` (per-unit position or
/// speed), torque per-unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// `IAE = T sum_{k<n} |e_k|`.
    pub iae: f64,
    /// `ISE = T sum_{k<n} e_k^2`.
    pub ise: f64,
    /// `ITAE = T sum_{k<n} t_k |e_k|`.
    pub itae: f64,
    /// `max_k |e_k|`.
    pub max_abs_error: f64,
    /// `e_n`, the error at the last sample.
    pub final_error: f64,
    /// Mean of `e` over the window.
    pub steady_state_error: f64,
    /// Step figures apply when the reference is constant (`= r_n`) over the window and
    /// `D = r_n - y_0 != 0`: overshoot `100 max(0, max_k (y_k - r_n)/D)` in percent.
    pub overshoot_percent: Option<f64>,
    /// Time from the first sample with `(y - y_0)/D >= 0.1` to the first with `>= 0.9`.
    pub rise_time: Option<f64>,
    /// Time from the step's start `t_0` (first sample with `r_k != y_0`) to the sample after the
    /// last one with `|y_k - r_n| > 0.02 |D|`; `None` if the last sample is outside the band.
    pub settling_time: Option<f64>,
    /// Entries into stick after the first motion (the initial rest is not counted).
    pub stick_phases: usize,
    /// `T` times the number of samples `k < n` at rest after the first motion: stuck, or after
    /// the last sample with `|w| >= stick_speed` (a drive creeping to rest is at rest).
    pub stuck_time: f64,
    /// A stick-slip limit cycle in the window: with a reference constant over the window, at
    /// least 2 entries into stick, at least 3 upward crossings of the window mean of `y`, and a
    /// position excursion about its linear trend over the window of at least one encoder quantum
    /// (less is quantization chatter).
    pub limit_cycle: Option<LimitCycle>,
    /// A sustained oscillation without sticking: with a constant reference over the window, no
    /// stuck sample in it, at least 3 upward crossings of the window mean of `y` in its second
    /// half, a peak-to-peak excursion of `y` over the last quarter at least half that over the
    /// first quarter (not dying out) and above the integration's tolerance (`1e-6` of `max |y|`),
    /// and a position moving at least one encoder quantum.
    pub oscillation: Option<Oscillation>,
    /// Speed mode with a constant reference over the window: RMS of `w - mean(w)` in the window.
    pub speed_ripple_rms: Option<f64>,
    /// Same condition: `max w - min w` in the window.
    pub speed_ripple_pp: Option<f64>,
    /// Number of reversals of the speed reference (sign changes, zeros skipped).
    pub reversals: usize,
    /// Largest, over the reversals, of the longest contiguous stuck stretch within the
    /// reversal's neighbourhood (half-way to the neighbouring reversals, or the run's ends).
    pub flat_spot_duration: Option<f64>,
    /// Largest `|e|` within those neighbourhoods.
    pub reversal_peak_error: Option<f64>,
    /// With a load step at `t_L` (sample `k_L`, first `t_k >= t_L`): `max_{k >= k_L} |e_k - e_{k_L}|`.
    pub load_peak_deviation: Option<f64>,
    /// Time from `t_L` to the sample after the last one with `|e_k - e_{k_L}|` above 10 % of the
    /// peak deviation; `None` if the last sample is still above.
    pub load_recovery_time: Option<f64>,
    /// RMS of the torque reference `m1R` over the run (`k < n`).
    pub torque_ref_rms: f64,
    /// With a constant reference over the window: RMS of `m1R - mean(m1R)` there, the noise
    /// cost (`None` otherwise: with a moving reference it would measure the torque following
    /// the friction).
    pub torque_noise_rms: Option<f64>,
}

/// Names of [`Metrics::fields`], in order.
pub const FIELD_NAMES: [&str; 26] = [
    "iae",
    "ise",
    "itae",
    "max_abs_error",
    "final_error",
    "steady_state_error",
    "overshoot_percent",
    "rise_time",
    "settling_time",
    "stick_phases",
    "stuck_time",
    "limit_cycle",
    "limit_cycle_amplitude",
    "limit_cycle_period",
    "oscillation",
    "oscillation_amplitude",
    "oscillation_period",
    "speed_ripple_rms",
    "speed_ripple_pp",
    "reversals",
    "flat_spot_duration",
    "reversal_peak_error",
    "load_peak_deviation",
    "load_recovery_time",
    "torque_ref_rms",
    "torque_noise_rms",
];

impl Metrics {
    /// The value of the metric `name` (one of [`FIELD_NAMES`]); `None` if it does not apply or
    /// the name is unknown.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.fields()
            .into_iter()
            .find(|(k, _)| *k == name)
            .and_then(|(_, v)| v)
    }

    /// The name of the first metric that is not finite (an overflow), if any. A run with one is a
    /// failed run ([`crate::ScenarioError::Metric`]): no output ever shows it.
    pub fn non_finite(&self) -> Option<&'static str> {
        self.fields()
            .into_iter()
            .find(|(_, v)| v.is_some_and(|v| !v.is_finite()))
            .map(|(k, _)| k)
    }

    /// Names and values of every scalar metric, in a fixed order (for tables, JSON, CSV).
    /// Limit-cycle figures appear as `limit_cycle_amplitude` and `limit_cycle_period`.
    pub fn fields(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("iae", Some(self.iae)),
            ("ise", Some(self.ise)),
            ("itae", Some(self.itae)),
            ("max_abs_error", Some(self.max_abs_error)),
            ("final_error", Some(self.final_error)),
            ("steady_state_error", Some(self.steady_state_error)),
            ("overshoot_percent", self.overshoot_percent),
            ("rise_time", self.rise_time),
            ("settling_time", self.settling_time),
            ("stick_phases", Some(self.stick_phases as f64)),
            ("stuck_time", Some(self.stuck_time)),
            (
                "limit_cycle",
                Some(if self.limit_cycle.is_some() { 1.0 } else { 0.0 }),
            ),
            (
                "limit_cycle_amplitude",
                self.limit_cycle.map(|c| c.amplitude),
            ),
            ("limit_cycle_period", self.limit_cycle.map(|c| c.period)),
            (
                "oscillation",
                Some(if self.oscillation.is_some() { 1.0 } else { 0.0 }),
            ),
            (
                "oscillation_amplitude",
                self.oscillation.map(|c| c.amplitude),
            ),
            ("oscillation_period", self.oscillation.map(|c| c.period)),
            ("speed_ripple_rms", self.speed_ripple_rms),
            ("speed_ripple_pp", self.speed_ripple_pp),
            ("reversals", Some(self.reversals as f64)),
            ("flat_spot_duration", self.flat_spot_duration),
            ("reversal_peak_error", self.reversal_peak_error),
            ("load_peak_deviation", self.load_peak_deviation),
            ("load_recovery_time", self.load_recovery_time),
            ("torque_ref_rms", Some(self.torque_ref_rms)),
            ("torque_noise_rms", self.torque_noise_rms),
        ]
    }
}

fn first_index(t: &[f64], t0: f64) -> usize {
    t.partition_point(|&x| x < t0 - 1e-12)
}

/// `max v - min v` (0 for an empty slice).
fn peak_to_peak(v: &[f64]) -> f64 {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if v.is_empty() { 0.0 } else { hi - lo }
}

/// Indices `i >= max(from, 1)` where `v` crosses `m` upwards (`v[i-1] < m <= v[i]`).
fn upward_crossings(v: &[f64], m: f64, from: usize) -> Vec<usize> {
    (from.max(1)..v.len())
        .filter(|&i| v[i - 1] < m && v[i] >= m)
        .collect()
}

/// Mean time between the first and last of at least two crossings.
fn mean_period(ups: &[usize], dt: f64) -> f64 {
    (ups[ups.len() - 1] - ups[0]) as f64 * dt / (ups.len() - 1) as f64
}

/// `true` if the true position moves by at least one encoder quantum about its least-squares
/// line over the window (always without a quantum).
fn moves_a_quantum(trace: &Trace, win: &std::ops::Range<usize>, cfg: &MetricsConfig) -> bool {
    let Some(q) = cfg.encoder_quantum else {
        return true;
    };
    let a = &trace.position[win.clone()];
    let t = &trace.t[win.clone()];
    let m = a.len() as f64;
    let (tm, am) = (t.iter().sum::<f64>() / m, a.iter().sum::<f64>() / m);
    let (mut stt, mut sta) = (0.0, 0.0);
    for (ti, ai) in t.iter().zip(a) {
        stt += (ti - tm) * (ti - tm);
        sta += (ti - tm) * (ai - am);
    }
    let slope = if stt > 0.0 { sta / stt } else { 0.0 };
    let (lo, hi) =
        t.iter()
            .zip(a)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (ti, ai)| {
                let d = ai - am - slope * (ti - tm);
                (lo.min(d), hi.max(d))
            });
    hi - lo >= q
}

/// Computes every metric of `trace`. An empty or one-sample trace gives zeros and `None`s.
pub fn compute(trace: &Trace, cfg: &MetricsConfig) -> Metrics {
    let len = trace.len();
    let dt = trace.sample_time;
    let y: &[f64] = match cfg.mode {
        LoopMode::Position => &trace.position,
        LoopMode::Speed => &trace.speed,
    };
    let r = &trace.reference;
    let t = &trace.t;
    let e: Vec<f64> = r.iter().zip(y).map(|(r, y)| r - y).collect();
    let n = len.saturating_sub(1); // samples k < n cover [0, nT)
    let (mut iae, mut ise, mut itae) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let a = e[k].abs();
        iae += a * dt;
        ise += e[k] * e[k] * dt;
        itae += t[k] * a * dt;
    }
    let max_abs_error = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let final_error = e.last().copied().unwrap_or(0.0);
    let w0 = first_index(t, cfg.window_start).min(n);
    let win = w0..len;
    let mean = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let steady_state_error = mean(&e[win.clone()]);

    // Step figures.
    let (mut overshoot_percent, mut rise_time, mut settling_time) = (None, None, None);
    if len >= 2 {
        let rn = r[n];
        let y0 = y[0];
        let d = rn - y0;
        let constant = r[win.clone()].iter().all(|&v| v == rn);
        if constant && d != 0.0 {
            let k0 = r.iter().position(|&v| v != y0).unwrap_or(0);
            let peak = y[k0..]
                .iter()
                .fold(f64::NEG_INFINITY, |m, &v| m.max((v - rn) / d));
            overshoot_percent = Some(100.0 * peak.max(0.0));
            let frac = |k: usize| (y[k] - y0) / d;
            let k10 = (k0..len).find(|&k| frac(k) >= 0.1);
            let k90 = (k0..len).find(|&k| frac(k) >= 0.9);
            if let (Some(a), Some(b)) = (k10, k90) {
                rise_time = Some(t[b] - t[a]);
            }
            let band = SETTLING_BAND * d.abs();
            let last_out = (k0..len).rev().find(|&k| (y[k] - rn).abs() > band);
            settling_time = match last_out {
                None => Some(0.0),
                Some(k) if k + 1 < len => Some(t[k + 1] - t[k0]),
                Some(_) => None,
            };
        }
    }

    // Stick classification.
    let exact = trace.mode.contains(&FrictionMode::Stuck);
    let stuck: Vec<bool> = (0..len)
        .map(|k| {
            if exact {
                trace.mode[k] == FrictionMode::Stuck
            } else if matches!(trace.mode.get(k), Some(FrictionMode::Dynamic)) {
                trace.speed[k].abs() < cfg.stick_speed
            } else {
                false
            }
        })
        .collect();
    let first_motion = stuck.iter().position(|s| !s).unwrap_or(len);
    let entries = |range: std::ops::Range<usize>| {
        range
            .filter(|&k| k >= 1 && k > first_motion && stuck[k] && !stuck[k - 1])
            .count()
    };
    let stick_phases = entries(0..len);
    // After the last motion the drive is at rest, stuck or creeping.
    let last_motion = trace
        .speed
        .iter()
        .rposition(|w| w.abs() >= cfg.stick_speed)
        .unwrap_or(0);
    let stuck_time = (first_motion..n)
        .filter(|&k| stuck[k] || k > last_motion)
        .count() as f64
        * dt;

    // Figures of a held reference: with a moving one, the output's crossings and the torque's
    // variation are the reference's own (a sine through zero sticks at each reversal).
    let held = !win.is_empty() && r[win.clone()].iter().all(|&v| v == r[w0]);

    // Limit cycle in the window.
    let mut limit_cycle = None;
    if win.len() >= 3 {
        let yw = &y[win.clone()];
        let ups = upward_crossings(yw, mean(yw), 1);
        if held && entries(win.clone()) >= 2 && ups.len() >= 3 && moves_a_quantum(trace, &win, cfg)
        {
            limit_cycle = Some(LimitCycle {
                amplitude: 0.5 * peak_to_peak(yw),
                period: mean_period(&ups, dt),
            });
        }
    }

    // A sustained oscillation without sticking.
    let mut oscillation = None;
    if win.len() >= 8 && held && !stuck[win.clone()].iter().any(|&s| s) {
        let yw = &y[win.clone()];
        let q = yw.len() / 4;
        let (first, last) = (peak_to_peak(&yw[..q]), peak_to_peak(&yw[yw.len() - q..]));
        let scale = yw.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let ups = upward_crossings(yw, mean(yw), yw.len() / 2);
        if ups.len() >= 3
            && last >= 0.5 * first
            && last > 1e-6 * scale
            && moves_a_quantum(trace, &win, cfg)
        {
            oscillation = Some(Oscillation {
                amplitude: 0.5 * last,
                period: mean_period(&ups, dt),
            });
        }
    }

    // Speed ripple.
    let (mut speed_ripple_rms, mut speed_ripple_pp) = (None, None);
    if cfg.mode == LoopMode::Speed && held {
        let ww = &trace.speed[win.clone()];
        let m = mean(ww);
        let var = ww.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / ww.len() as f64;
        speed_ripple_rms = Some(var.sqrt());
        speed_ripple_pp = Some(peak_to_peak(ww));
    }

    // Reversals of the speed reference.
    let vref: Vec<f64> = match cfg.mode {
        LoopMode::Speed => r.clone(),
        LoopMode::Position => (0..len)
            .map(|k| {
                if k + 1 < len {
                    cfg.tb * (r[k + 1] - r[k]) / dt
                } else {
                    0.0
                }
            })
            .collect(),
    };
    let mut rev: Vec<usize> = Vec::new();
    let mut last_sign = 0.0;
    for (k, &v) in vref.iter().enumerate() {
        if v != 0.0 {
            let s = v.signum();
            if last_sign != 0.0 && s != last_sign {
                rev.push(k);
            }
            last_sign = s;
        }
    }
    let (mut flat_spot_duration, mut reversal_peak_error) = (None, None);
    if !rev.is_empty() {
        let (mut fmax, mut emax) = (0.0f64, 0.0f64);
        for (i, &k) in rev.iter().enumerate() {
            let lo = if i == 0 { k / 2 } else { (rev[i - 1] + k) / 2 };
            let hi = if i + 1 < rev.len() {
                (k + rev[i + 1]) / 2
            } else {
                k + (len - k) / 2
            };
            let mut run = 0usize;
            let mut best = 0usize;
            for &s in &stuck[lo..hi.min(len)] {
                run = if s { run + 1 } else { 0 };
                best = best.max(run);
            }
            fmax = fmax.max(best as f64 * dt);
            emax = e[lo..hi.min(len)].iter().fold(emax, |m, v| m.max(v.abs()));
        }
        flat_spot_duration = Some(fmax);
        reversal_peak_error = Some(emax);
    }

    // Load step.
    let (mut load_peak_deviation, mut load_recovery_time) = (None, None);
    if let Some(tl) = cfg.load_step {
        let kl = first_index(t, tl);
        if kl < len {
            let e0 = e[kl];
            let peak = e[kl..].iter().fold(0.0f64, |m, v| m.max((v - e0).abs()));
            load_peak_deviation = Some(peak);
            let band = RECOVERY_BAND * peak;
            let last_out = (kl..len).rev().find(|&k| (e[k] - e0).abs() > band);
            load_recovery_time = match last_out {
                None => Some(0.0),
                Some(k) if k + 1 < len => Some(t[k + 1] - tl),
                Some(_) => None,
            };
        }
    }

    let u = &trace.torque_ref;
    let torque_ref_rms = if n > 0 {
        (u[..n].iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt()
    } else {
        0.0
    };
    let uw = &u[win.clone()];
    let um = mean(uw);
    let torque_noise_rms = held
        .then(|| (uw.iter().map(|v| (v - um) * (v - um)).sum::<f64>() / uw.len() as f64).sqrt());

    Metrics {
        iae,
        ise,
        itae,
        max_abs_error,
        final_error,
        steady_state_error,
        overshoot_percent,
        rise_time,
        settling_time,
        stick_phases,
        stuck_time,
        limit_cycle,
        oscillation,
        speed_ripple_rms,
        speed_ripple_pp,
        reversals: rev.len(),
        flat_spot_duration,
        reversal_peak_error,
        load_peak_deviation,
        load_recovery_time,
        torque_ref_rms,
        torque_noise_rms,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trace with the given reference and output (position mode: `y` is the position), all
    /// other columns zero, modes from `stuck`.
    fn trace(dt: f64, r: &[f64], y: &[f64], stuck: &[bool]) -> Trace {
        let n = r.len();
        Trace {
            sample_time: dt,
            t: (0..n).map(|k| k as f64 * dt).collect(),
            reference: r.to_vec(),
            position: y.to_vec(),
            position_measured: y.to_vec(),
            speed: y.to_vec(),
            speed_measured: y.to_vec(),
            torque_ref: vec![0.0; n],
            torque: vec![0.0; n],
            friction: vec![0.0; n],
            load: vec![0.0; n],
            cogging: vec![0.0; n],
            mode: stuck
                .iter()
                .map(|&s| {
                    if s {
                        FrictionMode::Stuck
                    } else {
                        FrictionMode::Forward
                    }
                })
                .collect(),
            ..Trace::default()
        }
    }

    fn cfg(mode: LoopMode, window_start: f64) -> MetricsConfig {
        MetricsConfig {
            mode,
            window_start,
            load_step: None,
            stick_speed: DEFAULT_STICK_SPEED,
            tb: 1.0,
            encoder_quantum: None,
        }
    }

    /// A metric that overflows is reported by name (the run then fails, see
    /// `ScenarioError::Metric`); finite metrics report none.
    #[test]
    fn a_non_finite_metric_is_named() {
        let n = 100;
        let tr = trace(1e-3, &vec![1e160; n], &vec![0.0; n], &vec![false; n]);
        let m = compute(&tr, &cfg(LoopMode::Position, 0.05));
        assert!(m.iae.is_finite());
        assert_eq!(m.ise, f64::INFINITY);
        assert_eq!(m.non_finite(), Some("ise"));
        let tr = trace(1e-3, &vec![1.0; n], &vec![0.0; n], &vec![false; n]);
        assert_eq!(
            compute(&tr, &cfg(LoopMode::Position, 0.05)).non_finite(),
            None
        );
    }

    #[test]
    fn integrals_of_a_first_order_step_match_hand_sums() {
        // e_k = q^k for a unit step with y_k = 1 - q^k: IAE = T/(1-q) (geometric series over
        // k < n, truncated), ISE = T/(1-q^2), ITAE = T^2 q/(1-q)^2, each minus the tail beyond n.
        let dt = 0.01;
        let q: f64 = 0.85;
        let n = 400;
        let r = vec![1.0; n + 1];
        let y: Vec<f64> = (0..=n).map(|k| 1.0 - q.powi(k as i32)).collect();
        let tr = trace(dt, &r, &y, &vec![false; n + 1]);
        let m = compute(&tr, &cfg(LoopMode::Position, 2.0));
        let qn = q.powi(n as i32);
        let iae = dt * (1.0 - qn) / (1.0 - q);
        let ise = dt * (1.0 - qn * qn) / (1.0 - q * q);
        // sum_{k<n} k q^k = q (1 - (n) q^(n-1) + (n-1) q^n) / (1-q)^2
        let nf = n as f64;
        let s1 = q * (1.0 - nf * q.powi(n as i32 - 1) + (nf - 1.0) * qn) / (1.0 - q).powi(2);
        let itae = dt * dt * s1;
        assert!((m.iae - iae).abs() < 1e-12, "{} {}", m.iae, iae);
        assert!((m.ise - ise).abs() < 1e-12);
        assert!((m.itae - itae).abs() < 1e-12);
        // monotone: no overshoot; rise 10 %..90 %: first k with q^k <= 0.9 is 1, <= 0.1 is 15
        assert_eq!(m.overshoot_percent, Some(0.0));
        let k90 = (0.1f64.ln() / q.ln()).ceil();
        assert!((m.rise_time.unwrap() - (k90 - 1.0) * dt).abs() < 1e-12);
        // 2 %: last k with q^k > 0.02 is floor(ln 0.02 / ln q) = 24, settles at k = 25
        let ks = (0.02f64.ln() / q.ln()).floor() + 1.0;
        assert!((m.settling_time.unwrap() - ks * dt).abs() < 1e-12);
        assert_eq!(m.max_abs_error, 1.0);
        assert_eq!(m.stick_phases, 0);
        assert!(m.limit_cycle.is_none());
    }

    #[test]
    fn overshoot_and_unsettled_step() {
        let r = [0.0, 2.0, 2.0, 2.0, 2.0, 2.0];
        let y = [0.0, 0.0, 1.0, 2.5, 2.2, 2.0];
        let tr = trace(0.1, &r, &y, &[false; 6]);
        let m = compute(&tr, &cfg(LoopMode::Position, 0.2));
        assert!((m.overshoot_percent.unwrap() - 25.0).abs() < 1e-12);
        // 10 % (0.2) reached at k=2, 90 % (1.8) at k=3
        assert!((m.rise_time.unwrap() - 0.1).abs() < 1e-12);
        // band 0.04: last outside is k=4 (2.2), settles at k=5: t5 - t0(k=1) = 0.4
        assert!((m.settling_time.unwrap() - 0.4).abs() < 1e-12);
        let y2 = [0.0, 0.0, 1.0, 2.5, 2.2, 2.1];
        let m2 = compute(
            &trace(0.1, &r, &y2, &[false; 6]),
            &cfg(LoopMode::Position, 0.2),
        );
        assert_eq!(m2.settling_time, None);
        assert!((m2.final_error + 0.1).abs() < 1e-12);
        // steady-state error: mean over t >= 0.2 (k = 2..5) of e = (1, -0.5, -0.2, -0.1)
        assert!((m2.steady_state_error - 0.05).abs() < 1e-12);
    }

    #[test]
    fn stick_phases_and_limit_cycle_of_a_square_stick_slip_wave() {
        // Speed mode: constant reference 1; speed alternates 5 samples stuck (0) and 5 sliding
        // (2), starting stuck at rest. Period 10 samples, amplitude 1.
        let dt = 0.001;
        let n = 200;
        let y: Vec<f64> = (0..=n)
            .map(|k| if (k / 5) % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        let stuck: Vec<bool> = y.iter().map(|&v| v == 0.0).collect();
        let tr = trace(dt, &vec![1.0; n + 1], &y, &stuck);
        let m = compute(&tr, &cfg(LoopMode::Speed, 0.1));
        // entries into stick at k = 10, 20, ..., 200: 20 (the rest at k = 0..4 not counted)
        assert_eq!(m.stick_phases, 20);
        // stuck samples k in [5, 200): 19 blocks of 5 (k=10..14, ..., 190..194)
        assert!((m.stuck_time - 95.0 * dt).abs() < 1e-12);
        let lc = m.limit_cycle.unwrap();
        assert!((lc.amplitude - 1.0).abs() < 1e-12);
        assert!((lc.period - 10.0 * dt).abs() < 1e-12);
        // ripple over k >= 100 (101 samples: 51 at 0? count exactly)
        let w = &y[100..];
        let mu = w.iter().sum::<f64>() / w.len() as f64;
        let rms = (w.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / w.len() as f64).sqrt();
        assert!((m.speed_ripple_rms.unwrap() - rms).abs() < 1e-12);
        assert!((rms - 1.0).abs() < 0.01); // a square wave of amplitude 1 has RMS ~1
        assert_eq!(m.speed_ripple_pp, Some(2.0));
        assert_eq!(m.reversals, 0);
        assert_eq!(m.flat_spot_duration, None);
    }

    #[test]
    fn flat_spot_at_a_reversal() {
        // Speed mode: reference 1 for k < 50, -1 from 50; speed follows but sticks for k = 50..=61.
        let n = 100;
        let r: Vec<f64> = (0..=n).map(|k| if k < 50 { 1.0 } else { -1.0 }).collect();
        let y: Vec<f64> = (0..=n)
            .map(|k| {
                if k < 50 {
                    1.0
                } else if k <= 61 {
                    0.0
                } else {
                    -1.0
                }
            })
            .collect();
        let stuck: Vec<bool> = (0..=n).map(|k| (50..=61).contains(&k)).collect();
        let mut tr = trace(0.01, &r, &y, &stuck);
        tr.mode[0] = FrictionMode::Forward;
        let m = compute(&tr, &cfg(LoopMode::Speed, 0.5));
        assert_eq!(m.reversals, 1);
        assert!((m.flat_spot_duration.unwrap() - 0.12).abs() < 1e-12);
        assert_eq!(m.reversal_peak_error, Some(1.0));
        assert_eq!(m.stick_phases, 1);
    }

    #[test]
    fn load_step_deviation_and_recovery() {
        // Position error after a load step at t = 0.05: deviation 0, then -1, decaying by halves.
        let dt = 0.01;
        let n = 20;
        let y: Vec<f64> = (0..=n)
            .map(|k| {
                if k <= 5 {
                    0.0
                } else {
                    0.5f64.powi(k as i32 - 6)
                }
            })
            .collect();
        let tr = trace(dt, &vec![0.0; n + 1], &y, &vec![false; n + 1]);
        let mut c = cfg(LoopMode::Position, 0.1);
        c.load_step = Some(0.05);
        let m = compute(&tr, &c);
        assert_eq!(m.load_peak_deviation, Some(1.0));
        // |e| > 0.1 for k = 6..=9 (1, .5, .25, .125); k = 10 gives 0.0625: recovered at t10 - 0.05
        assert!((m.load_recovery_time.unwrap() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn position_mode_reversals_and_dynamic_stick_band() {
        // Position reference a triangle: up for k < 50, down after: one reversal of the speed
        // reference at k = 49 (the first negative forward difference). LuGre modes: stuck where
        // |w| < stick_speed.
        let n = 100;
        let r: Vec<f64> = (0..=n)
            .map(|k| if k < 50 { k as f64 } else { (100 - k) as f64 })
            .collect();
        let mut tr = trace(0.01, &r, &r, &[false; 101]);
        tr.mode = vec![FrictionMode::Dynamic; n + 1];
        tr.speed = (0..=n)
            .map(|k| if (49..=58).contains(&k) { 1e-6 } else { 1.0 })
            .collect();
        let m = compute(&tr, &cfg(LoopMode::Position, 0.5));
        assert_eq!(m.reversals, 1);
        // 10 samples below the band: 0.1 s flat spot, one stick phase
        assert!((m.flat_spot_duration.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(m.stick_phases, 1);
        assert_eq!(m.reversal_peak_error, Some(0.0));
        // a varying reference: no step figures, no speed ripple in position mode
        assert_eq!(m.overshoot_percent, None);
        assert_eq!(m.speed_ripple_rms, None);
    }

    #[test]
    fn speed_mode_step_figures_use_the_speed() {
        let r = [1.0; 5];
        let mut tr = trace(0.1, &r, &[0.0; 5], &[false; 5]);
        tr.speed = vec![0.0, 0.5, 1.2, 1.0, 1.0];
        let m = compute(&tr, &cfg(LoopMode::Speed, 0.2));
        assert!((m.overshoot_percent.unwrap() - 20.0).abs() < 1e-9);
        // 10 % at k = 1, 90 % at k = 2
        assert!((m.rise_time.unwrap() - 0.1).abs() < 1e-12);
        // last outside 2 % is k = 2 (1.2): settled at k = 3, t0 = 0
        assert!((m.settling_time.unwrap() - 0.3).abs() < 1e-12);
        assert!((m.speed_ripple_pp.unwrap() - 0.2).abs() < 1e-12);
    }

    #[test]
    fn field_names_match_fields() {
        let m = compute(
            &trace(0.1, &[0.0; 3], &[0.0; 3], &[false; 3]),
            &cfg(LoopMode::Position, 0.1),
        );
        let names: Vec<&str> = m.fields().iter().map(|(k, _)| *k).collect();
        assert_eq!(names, FIELD_NAMES);
        assert_eq!(m.get("iae"), Some(0.0));
        assert_eq!(m.get("nonsense"), None);
    }

    #[test]
    fn torque_rms() {
        let mut tr = trace(0.1, &[0.0; 5], &[0.0; 5], &[false; 5]);
        tr.torque_ref = vec![3.0, 4.0, 3.0, 4.0, 100.0];
        let m = compute(&tr, &cfg(LoopMode::Position, 0.2));
        // k < 4: sqrt((9+16+9+16)/4) = 5/sqrt 2
        assert!((m.torque_ref_rms - 12.5f64.sqrt()).abs() < 1e-12);
        // window k = 2..4: values 3, 4, 100: mean 107/3
        let u = [3.0, 4.0, 100.0];
        let mu = 107.0 / 3.0;
        let s = (u.iter().map(|v: &f64| (v - mu).powi(2)).sum::<f64>() / 3.0).sqrt();
        assert!((m.torque_noise_rms.unwrap() - s).abs() < 1e-12);
        // A reference that moves in the window: no noise figure.
        tr.reference = vec![0.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            compute(&tr, &cfg(LoopMode::Position, 0.2)).torque_noise_rms,
            None
        );
    }

    #[test]
    fn a_drive_creeping_to_rest_is_at_rest_after_its_last_motion() {
        // Speed 1, 0.5, 0.25, ... halving each sample, never stuck: with the band 1e-4 the last
        // sample at or above it is k = 13 (2^-13 = 1.22e-4; 2^-14 = 6.1e-5), so the samples
        // k = 14..19 (of k < n = 20) are at rest: 6 T.
        let n = 21;
        let dt = 0.01;
        let mut tr = trace(dt, &vec![0.0; n], &vec![0.0; n], &vec![false; n]);
        tr.speed = (0..n).map(|k| 0.5f64.powi(k as i32)).collect();
        let m = compute(&tr, &cfg(LoopMode::Position, 0.1));
        assert!((m.stuck_time - 6.0 * dt).abs() < 1e-12, "{}", m.stuck_time);
        assert_eq!(m.stick_phases, 0);
    }

    #[test]
    fn a_sustained_oscillation_without_sticking_is_reported_and_a_decaying_one_is_not() {
        // y = 1e-3 sin(2 pi 10 t) about a constant reference, never stuck: amplitude 1e-3 (to
        // the sampling of the peaks: 1 kHz, 100 samples a period, within 5e-4 relative),
        // period 0.1 s (to one sample over the 4 periods between the first and last crossing
        // of the window's second half: 2.5e-4 s). The same with a decay exp(-t / 0.1 s) over the 1-s window is not
        // sustained.
        let dt = 1e-3;
        let n = 2001;
        let r = vec![0.0; n];
        let sine: Vec<f64> = (0..n)
            .map(|k| 1e-3 * (std::f64::consts::TAU * 10.0 * k as f64 * dt).sin())
            .collect();
        let tr = trace(dt, &r, &sine, &vec![false; n]);
        let o = compute(&tr, &cfg(LoopMode::Position, 1.0))
            .oscillation
            .unwrap();
        assert!((o.amplitude - 1e-3).abs() < 5e-7, "{o:?}");
        assert!((o.period - 0.1).abs() <= 2.5e-4 + 1e-12, "{o:?}");
        let decaying: Vec<f64> = sine
            .iter()
            .enumerate()
            .map(|(k, v)| v * (-(k as f64 * dt) / 0.1).exp())
            .collect();
        let tr = trace(dt, &r, &decaying, &vec![false; n]);
        assert!(
            compute(&tr, &cfg(LoopMode::Position, 1.0))
                .oscillation
                .is_none()
        );
        // Sticking in the window: a limit cycle's business, not an oscillation.
        let stuck: Vec<bool> = (0..n).map(|k| k == 1500).collect();
        let tr = trace(dt, &r, &sine, &stuck);
        assert!(
            compute(&tr, &cfg(LoopMode::Position, 1.0))
                .oscillation
                .is_none()
        );
    }

    #[test]
    fn chatter_below_one_encoder_quantum_is_not_a_limit_cycle() {
        // The square stick-slip wave of `stick_phases_and_limit_cycle_of_a_square_stick_slip_wave`
        // with an excursion of 0.5e-3 about its mean: a limit cycle with an ideal encoder or a
        // quantum of 0.9e-3 (the excursion is 1e-3 peak to peak, within 1 % once detrended over
        // a window of 7.5 periods), none with a quantum of 2e-3.
        let dt = 1e-3;
        let n = 400;
        let y: Vec<f64> = (0..n)
            .map(|k| if (k / 20) % 2 == 0 { 0.5e-3 } else { -0.5e-3 })
            .collect();
        let stuck: Vec<bool> = (0..n).map(|k| k % 20 >= 5).collect();
        let tr = trace(dt, &vec![0.0; n], &y, &stuck);
        let mut c = cfg(LoopMode::Position, 0.1);
        assert!(compute(&tr, &c).limit_cycle.is_some());
        c.encoder_quantum = Some(0.9e-3);
        assert!(compute(&tr, &c).limit_cycle.is_some());
        c.encoder_quantum = Some(2e-3);
        assert!(compute(&tr, &c).limit_cycle.is_none());
        // The same wave following a sine reference: its crossings are the reference's, not
        // hunting.
        let r: Vec<f64> = (0..n)
            .map(|k| 0.5e-3 * (std::f64::consts::TAU * 25.0 * k as f64 * dt).sin())
            .collect();
        let tr = trace(dt, &r, &y, &stuck);
        assert!(
            compute(&tr, &cfg(LoopMode::Position, 0.1))
                .limit_cycle
                .is_none()
        );
    }
}
