//! What a sweep varies: each parameter's grid or distribution, the number of draws and their
//! seed; the values of every point, computed from the point's index alone (so that any part of a
//! sweep, on any machine and thread, gets the same values), and the shards of a sweep.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde_json::{Value, json};

use super::key::Key;
use super::{MAX_POINTS, SweepError};
use crate::message::num;

/// How one key varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Range {
    /// `START:STOP:N`: `N` values from `START` to `STOP`, both included, evenly spaced (as
    /// `numpy.linspace`); `N = 1` gives `START`. `START > STOP` runs downwards.
    Grid {
        /// First value.
        start: f64,
        /// Last value.
        stop: f64,
        /// Number of values, `>= 1`.
        n: usize,
    },
    /// `uniform:LO:HI`: seeded draws uniform on `[LO, HI)`, `LO < HI`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// `normal:MEAN:STD`: seeded Gaussian draws, `STD > 0`.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
}

impl Range {
    /// A grid (not a draw).
    pub fn is_grid(&self) -> bool {
        matches!(self, Range::Grid { .. })
    }

    /// Checks the range's own constraints (what [`Param::parse`] checks, for a range built in
    /// code): finite numbers, `1 <= N <= 1e6`, `START != STOP` when `N > 1`, `LO < HI`, `STD > 0`.
    pub fn check(&self) -> Result<(), String> {
        let finite = |what: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("{what} must be a finite number, got {v}"))
            }
        };
        match *self {
            Range::Grid { start, stop, n } => {
                finite("START", start)?;
                finite("STOP", stop)?;
                if !(1..=MAX_POINTS).contains(&n) {
                    return Err(format!(
                        "N must be a whole number in [1, {}], got `{n}`",
                        num(MAX_POINTS as f64)
                    ));
                }
                if n > 1 && start == stop {
                    return Err(format!(
                        "START = STOP = {} with N = {n} repeats one value: give N = 1",
                        num(start)
                    ));
                }
            }
            Range::Uniform { lo, hi } => {
                finite("LO", lo)?;
                finite("HI", hi)?;
                if lo >= hi {
                    return Err(format!(
                        "uniform:LO:HI needs LO < HI, got LO = {} and HI = {} (for one value \
                         use the grid {}:{}:1)",
                        num(lo),
                        num(hi),
                        num(lo),
                        num(lo)
                    ));
                }
            }
            Range::Normal { mean, std } => {
                finite("MEAN", mean)?;
                finite("STD", std)?;
                if std <= 0.0 {
                    return Err(format!("normal:MEAN:STD needs STD > 0, got {}", num(std)));
                }
            }
        }
        Ok(())
    }

    /// The range as written on the command line.
    pub fn text(&self) -> String {
        match *self {
            Range::Grid { start, stop, n } => format!("{}:{}:{n}", num(start), num(stop)),
            Range::Uniform { lo, hi } => format!("uniform:{}:{}", num(lo), num(hi)),
            Range::Normal { mean, std } => format!("normal:{}:{}", num(mean), num(std)),
        }
    }

    /// The `k`-th of a grid's values (`k < n`).
    pub fn grid_value(&self, k: usize) -> f64 {
        match *self {
            Range::Grid { start, n, .. } if n <= 1 || k == 0 => start,
            Range::Grid { stop, n, .. } if k + 1 >= n => stop,
            Range::Grid { start, stop, n } => start + k as f64 * ((stop - start) / (n - 1) as f64),
            _ => f64::NAN,
        }
    }
}

/// One `KEY=RANGE` of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The key, as written in the scenario file.
    pub key: Key,
    /// How it varies.
    pub range: Range,
}

const FORMS: &str = "KEY=START:STOP:N (a grid), KEY=uniform:LO:HI or KEY=normal:MEAN:STD (draws)";

impl Param {
    /// Parses `KEY=START:STOP:N`, `KEY=uniform:LO:HI` or `KEY=normal:MEAN:STD`. Every error names
    /// the parameter, what it must be and what was given.
    pub fn parse(text: &str) -> Result<Param, SweepError> {
        let Some((k, r)) = text.split_once('=') else {
            return Err(SweepError::param(
                text,
                format!("expected {FORMS}, got no `=`"),
            ));
        };
        let key = Key::parse(k.trim()).map_err(|m| SweepError::param(k, m))?;
        let name = key.as_str().to_string();
        let err = |m: String| SweepError::param(&name, m);
        let parts: Vec<&str> = r.split(':').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(err(format!("expected {FORMS}, got `{r}`")));
        }
        let number = |what: &str, s: &str| -> Result<f64, SweepError> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("{what} must be a finite number, got `{s}`")))
        };
        let range = match parts[0] {
            "uniform" => Range::Uniform {
                lo: number("LO", parts[1])?,
                hi: number("HI", parts[2])?,
            },
            "normal" => Range::Normal {
                mean: number("MEAN", parts[1])?,
                std: number("STD", parts[2])?,
            },
            d if d.parse::<f64>().is_err()
                && crate::input::nearest(d, &["uniform", "normal"]).is_some() =>
            {
                return Err(err(format!(
                    "unknown distribution `{d}`; did you mean {}? (uniform:LO:HI, normal:MEAN:STD                      or a grid START:STOP:N)",
                    crate::input::nearest(d, &["uniform", "normal"]).unwrap_or("uniform")
                )));
            }
            _ => {
                let (start, stop) = (number("START", parts[0])?, number("STOP", parts[1])?);
                let n = parts[2]
                    .parse::<usize>()
                    .ok()
                    .filter(|n| (1..=MAX_POINTS).contains(n))
                    .ok_or_else(|| {
                        err(format!(
                            "N must be a whole number in [1, {}], got `{}`",
                            num(MAX_POINTS as f64),
                            parts[2]
                        ))
                    })?;
                Range::Grid { start, stop, n }
            }
        };
        range.check().map_err(err)?;
        Ok(Param { key, range })
    }

    /// The parameter as written (`drive.tm_error=-0.3:0.3:7`).
    pub fn text(&self) -> String {
        format!("{}={}", self.key, self.range.text())
    }
}

/// One part of a sweep: the points `i` with `i mod count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, `0 <= index < count`.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (`0 <= I < N`, `1 <= N <= 1e6`).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || {
            SweepError::Shard(format!(
                "a shard is I/N with N in [1, {}] parts and I in [0, N - 1] (points i with i mod \
                 N = I), got `{text}`",
                num(MAX_POINTS as f64)
            ))
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || count > MAX_POINTS || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether point `i` belongs to this part (no point does for a shard that is not `I/N`
    /// with `I < N`).
    pub fn has(&self, i: usize) -> bool {
        self.count > 0 && i % self.count == self.index
    }

    /// The whole sweep, not a part of it.
    pub fn is_all(&self) -> bool {
        self.count == 1
    }
}

/// The points of a sweep: the grid of every `START:STOP:N` parameter (the first one varying
/// slowest), and at each grid point `samples` seeded draws of the distribution parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    params: Vec<Param>,
    samples: Option<usize>,
    seed: Option<u64>,
    points: usize,
}

impl Spec {
    /// Checks the parameters together: at least one, each key once, `samples` given exactly when
    /// a parameter is a distribution (`seed` only then, default 1), at most [`MAX_POINTS`] points.
    pub fn new(
        params: Vec<Param>,
        samples: Option<usize>,
        seed: Option<u64>,
    ) -> Result<Spec, SweepError> {
        if params.is_empty() {
            return Err(SweepError::Samples(format!(
                "a sweep needs at least one parameter: {FORMS}"
            )));
        }
        for (i, p) in params.iter().enumerate() {
            p.range
                .check()
                .map_err(|m| SweepError::param(p.key.as_str(), m))?;
            if params[..i].iter().any(|q| q.key == p.key) {
                return Err(SweepError::param(
                    p.key.as_str(),
                    "given twice: sweep each key once".into(),
                ));
            }
        }
        let draws = params.iter().any(|p| !p.range.is_grid());
        match (draws, samples) {
            (true, None) => {
                return Err(SweepError::Samples(
                    "a distribution parameter (uniform, normal) needs the number of draws: \
                     samples N in [1, 1e6]"
                        .into(),
                ));
            }
            (false, Some(_)) => {
                return Err(SweepError::Samples(
                    "samples applies to draws: give a parameter KEY=uniform:LO:HI or \
                     KEY=normal:MEAN:STD (a grid has its N)"
                        .into(),
                ));
            }
            (true, Some(n)) if !(1..=MAX_POINTS).contains(&n) => {
                return Err(SweepError::Samples(format!(
                    "samples must be in [1, {}], got {n}",
                    num(MAX_POINTS as f64)
                )));
            }
            _ => {}
        }
        if !draws && seed.is_some() {
            return Err(SweepError::Samples(
                "seed applies to draws: give a parameter KEY=uniform:LO:HI or KEY=normal:MEAN:STD"
                    .into(),
            ));
        }
        let mut points: u128 = samples.unwrap_or(1) as u128;
        for p in &params {
            if let Range::Grid { n, .. } = p.range {
                points = points.saturating_mul(n as u128);
            }
        }
        if points > MAX_POINTS as u128 {
            return Err(SweepError::TooManyPoints { points });
        }
        Ok(Spec {
            params,
            samples,
            seed: if draws { Some(seed.unwrap_or(1)) } else { None },
            points: points as usize,
        })
    }

    /// The parameters, in order.
    pub fn params(&self) -> &[Param] {
        &self.params
    }

    /// Draws per grid point, if any parameter is a distribution.
    pub fn samples(&self) -> Option<usize> {
        self.samples
    }

    /// The seed of the draws, if any.
    pub fn seed(&self) -> Option<u64> {
        self.seed
    }

    /// Number of points.
    pub fn points(&self) -> usize {
        self.points
    }

    /// Point `i`'s index in each grid parameter (`None` for a distribution) and its draw.
    pub fn coordinates(&self, i: usize) -> (Vec<Option<usize>>, usize) {
        let per = self.samples.unwrap_or(1);
        let (mut g, s) = (i / per, i % per);
        let mut idx = vec![None; self.params.len()];
        for (j, p) in self.params.iter().enumerate().rev() {
            if let Range::Grid { n, .. } = p.range {
                idx[j] = Some(g % n);
                g /= n;
            }
        }
        (idx, s)
    }

    /// The values of point `i` (`i < points`), one per parameter. Draw `s` of every grid point
    /// uses the same random numbers (ChaCha8 from the seed, stream `s`): a difference between two
    /// grid points is the grid's, not the draws'.
    pub fn values(&self, i: usize) -> Vec<f64> {
        let (idx, s) = self.coordinates(i);
        let mut rng = None;
        self.params
            .iter()
            .zip(idx)
            .map(|(p, k)| match (&p.range, k) {
                (r @ Range::Grid { .. }, Some(k)) => r.grid_value(k),
                (r, _) => {
                    let rng = rng.get_or_insert_with(|| {
                        let mut r = ChaCha8Rng::seed_from_u64(self.seed.unwrap_or(1));
                        r.set_stream(s as u64);
                        r
                    });
                    match *r {
                        Range::Uniform { lo, hi } => lo + (hi - lo) * rng.random::<f64>(),
                        Range::Normal { mean, std } => {
                            let z: f64 = StandardNormal.sample(rng);
                            mean + std * z
                        }
                        Range::Grid { .. } => f64::NAN,
                    }
                }
            })
            .collect()
    }

    /// The description of the sweep in its outputs (and what `merge` reads back).
    pub fn to_json(&self) -> Value {
        let params: Vec<Value> = self
            .params
            .iter()
            .map(|p| match p.range {
                Range::Grid { start, stop, n } => json!({
                    "key": p.key.as_str(), "grid": "linspace", "start": start, "stop": stop, "n": n,
                }),
                Range::Uniform { lo, hi } => json!({
                    "key": p.key.as_str(), "distribution": "uniform", "lo": lo, "hi": hi,
                }),
                Range::Normal { mean, std } => json!({
                    "key": p.key.as_str(), "distribution": "normal", "mean": mean, "std": std,
                }),
            })
            .collect();
        json!({
            "params": params,
            "samples": self.samples,
            "seed": self.seed,
            "points": self.points,
        })
    }

    /// Reads [`Spec::to_json`] back.
    pub fn from_json(v: &Value) -> Result<Spec, String> {
        let f = |p: &Value, k: &str| -> Result<f64, String> {
            p.get(k)
                .and_then(Value::as_f64)
                .ok_or_else(|| format!("params: `{k}` missing"))
        };
        let mut params = Vec::new();
        for p in v
            .get("params")
            .and_then(Value::as_array)
            .ok_or("no `params` list")?
        {
            let key = Key::parse(
                p.get("key")
                    .and_then(Value::as_str)
                    .ok_or("params: no key")?,
            )?;
            let range = match p.get("distribution").and_then(Value::as_str) {
                Some("uniform") => Range::Uniform {
                    lo: f(p, "lo")?,
                    hi: f(p, "hi")?,
                },
                Some("normal") => Range::Normal {
                    mean: f(p, "mean")?,
                    std: f(p, "std")?,
                },
                Some(d) => return Err(format!("unknown distribution `{d}`")),
                None => Range::Grid {
                    start: f(p, "start")?,
                    stop: f(p, "stop")?,
                    n: p.get("n")
                        .and_then(Value::as_u64)
                        .ok_or("params: `n` missing")? as usize,
                },
            };
            params.push(Param { key, range });
        }
        let samples = v.get("samples").and_then(Value::as_u64).map(|n| n as usize);
        let seed = v.get("seed").and_then(Value::as_u64);
        let spec = Spec::new(params, samples, seed).map_err(|e| e.to_string())?;
        if v.get("points").and_then(Value::as_u64) != Some(spec.points as u64) {
            return Err("`points` does not match the parameters".into());
        }
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(start: f64, stop: f64, n: usize) -> Range {
        Range::Grid { start, stop, n }
    }

    #[test]
    fn parameters_parse_in_their_three_forms() {
        let p = Param::parse("drive.tm_error=-0.3:0.3:7").unwrap();
        assert_eq!(p.key.as_str(), "drive.tm_error");
        assert_eq!(p.range, grid(-0.3, 0.3, 7));
        assert_eq!(
            Param::parse("friction.static=uniform:0.05:0.2")
                .unwrap()
                .range,
            Range::Uniform { lo: 0.05, hi: 0.2 }
        );
        assert_eq!(
            Param::parse("structure[2].km=normal:1:0.1").unwrap().range,
            Range::Normal {
                mean: 1.0,
                std: 0.1
            }
        );
        assert_eq!(
            Param::parse("duration=2:1:3").unwrap().range,
            grid(2.0, 1.0, 3)
        );
    }

    #[test]
    fn bad_parameters_name_the_key_and_the_constraint() {
        let msg = |s: &str| Param::parse(s).unwrap_err().to_string();
        assert!(
            msg("drive.tm=0:1:0")
                .starts_with("drive.tm: N must be a whole number in [1, 1e6], got `0`")
        );
        assert!(msg("drive.tm=0:1:2.5").contains("N must be a whole number"));
        assert!(msg("drive.tm=a:1:3").contains("drive.tm: START must be a finite number, got `a`"));
        assert!(msg("drive.tm=0:inf:3").contains("STOP must be a finite number"));
        assert!(msg("drive.tm=uniform:2:1").contains("drive.tm: uniform:LO:HI needs LO < HI"));
        assert!(msg("drive.tm=normal:1:0").contains("STD > 0, got 0"));
        assert!(
            msg("drive.tm=unifrom:1:2")
                .contains("unknown distribution `unifrom`; did you mean uniform?")
        );
        assert!(msg("drive.tm=gamma:1:2").contains("START must be a finite number, got `gamma`"));
        assert!(msg("drive.tm=0:1").contains("expected KEY=START:STOP:N"));
        assert!(msg("drive.tm").contains("got no `=`"));
        assert!(msg("drive.tm=1:1:3").contains("repeats one value"));
    }

    #[test]
    fn the_grid_is_linspace_inclusive_and_n_1_gives_start() {
        let spec = Spec::new(vec![Param::parse("duration=1:2:5").unwrap()], None, None).unwrap();
        let v: Vec<f64> = (0..spec.points()).map(|i| spec.values(i)[0]).collect();
        assert_eq!(v, [1.0, 1.25, 1.5, 1.75, 2.0]);
        let spec = Spec::new(
            vec![Param::parse("duration=0.1:0.7:7").unwrap()],
            None,
            None,
        )
        .unwrap();
        let v: Vec<f64> = (0..7).map(|i| spec.values(i)[0]).collect();
        // numpy.linspace(0.1, 0.7, 7): start + k * step, the end exactly.
        let step = (0.7 - 0.1) / 6.0;
        for (k, x) in v.iter().enumerate() {
            let want = if k == 6 { 0.7 } else { 0.1 + k as f64 * step };
            assert_eq!(*x, want, "k = {k}");
        }
        let one = Spec::new(vec![Param::parse("duration=3:9:1").unwrap()], None, None).unwrap();
        assert_eq!(one.points(), 1);
        assert_eq!(one.values(0), [3.0]);
        let down = Spec::new(vec![Param::parse("duration=2:1:3").unwrap()], None, None).unwrap();
        assert_eq!(
            (0..3).map(|i| down.values(i)[0]).collect::<Vec<_>>(),
            [2.0, 1.5, 1.0]
        );
    }

    #[test]
    fn the_first_parameter_varies_slowest_and_draws_repeat_per_grid_point() {
        let spec = Spec::new(
            vec![
                Param::parse("a=0:1:2").unwrap(),
                Param::parse("b=10:30:3").unwrap(),
                Param::parse("c=uniform:0:1").unwrap(),
            ],
            Some(4),
            Some(7),
        )
        .unwrap();
        assert_eq!(spec.points(), 24);
        let v: Vec<Vec<f64>> = (0..24).map(|i| spec.values(i)).collect();
        assert_eq!((v[0][0], v[0][1]), (0.0, 10.0));
        assert_eq!((v[4][0], v[4][1]), (0.0, 20.0));
        assert_eq!((v[12][0], v[12][1]), (1.0, 10.0));
        // Draw s is the same at every grid point, and differs between draws.
        for g in 0..6 {
            for s in 0..4 {
                assert_eq!(v[g * 4 + s][2], v[s][2]);
            }
        }
        assert_ne!(v[0][2], v[1][2]);
    }

    #[test]
    fn draws_are_reproducible_and_follow_their_distribution() {
        let n = 10_000;
        let spec = |seed| {
            Spec::new(
                vec![
                    Param::parse("a=uniform:2:5").unwrap(),
                    Param::parse("b=normal:-1:0.5").unwrap(),
                ],
                Some(n),
                Some(seed),
            )
            .unwrap()
        };
        let (s1, s2) = (spec(42), spec(42));
        let draws: Vec<Vec<f64>> = (0..n).map(|i| s1.values(i)).collect();
        for (i, d) in draws.iter().enumerate() {
            let again = s2.values(i);
            assert_eq!(d[0].to_bits(), again[0].to_bits());
            assert_eq!(d[1].to_bits(), again[1].to_bits());
        }
        assert_ne!(spec(43).values(0), draws[0]);
        let stats = |j: usize| {
            let m = draws.iter().map(|d| d[j]).sum::<f64>() / n as f64;
            let v = draws.iter().map(|d| (d[j] - m).powi(2)).sum::<f64>() / (n - 1) as f64;
            (m, v.sqrt())
        };
        // Uniform on [2, 5): mean 3.5, std 3/sqrt(12) = 0.866. Standard errors for 10 000 draws:
        // of the mean std/100 = 0.0087, of the std std sqrt((kurtosis - 1)/(4n)) = 0.0039 with
        // the uniform's kurtosis 1.8. Tolerance: 5 standard errors (a false alarm about 1 in
        // 1.7 million).
        let (m, s) = stats(0);
        let sd = 3.0 / 12f64.sqrt();
        assert!((m - 3.5).abs() < 5.0 * sd / 100.0, "uniform mean {m}");
        assert!(
            (s - sd).abs() < 5.0 * sd * (0.8f64 / (4.0 * n as f64)).sqrt(),
            "uniform std {s}"
        );
        assert!(draws.iter().all(|d| (2.0..5.0).contains(&d[0])));
        // Normal(-1, 0.5): standard errors 0.005 of the mean, 0.5/sqrt(2n) = 0.0035 of the std.
        let (m, s) = stats(1);
        assert!((m + 1.0).abs() < 5.0 * 0.5 / 100.0, "normal mean {m}");
        assert!(
            (s - 0.5).abs() < 5.0 * 0.5 / (2.0 * n as f64).sqrt(),
            "normal std {s}"
        );
        // About 68.3 % within one std (binomial standard error 0.47 %).
        let within = draws.iter().filter(|d| (d[1] + 1.0).abs() < 0.5).count() as f64 / n as f64;
        assert!(
            (within - 0.6827).abs() < 5.0 * 0.0047,
            "within one std {within}"
        );
    }

    #[test]
    fn samples_seed_and_size_are_checked_together() {
        let g = || vec![Param::parse("a=0:1:3").unwrap()];
        let u = || vec![Param::parse("a=uniform:0:1").unwrap()];
        assert!(Spec::new(u(), None, None).is_err());
        assert!(Spec::new(g(), Some(3), None).is_err());
        assert!(Spec::new(g(), None, Some(3)).is_err());
        assert!(Spec::new(u(), Some(0), None).is_err());
        assert_eq!(Spec::new(u(), Some(5), None).unwrap().seed(), Some(1));
        let big = vec![
            Param::parse("a=0:1:1000").unwrap(),
            Param::parse("b=0:1:1001").unwrap(),
        ];
        assert!(matches!(
            Spec::new(big, None, None),
            Err(SweepError::TooManyPoints { points: 1_001_000 })
        ));
        let twice = vec![
            Param::parse("a=0:1:2").unwrap(),
            Param::parse("a=0:2:2").unwrap(),
        ];
        assert!(
            Spec::new(twice, None, None)
                .unwrap_err()
                .to_string()
                .contains("given twice")
        );
        let spec = Spec::new(
            vec![
                Param::parse("a=0:1:3").unwrap(),
                Param::parse("b=normal:0:1").unwrap(),
            ],
            Some(2),
            Some(9),
        )
        .unwrap();
        assert_eq!(Spec::from_json(&spec.to_json()).unwrap(), spec);
    }

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/3", "0/0", "1", "a/3", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let s = Shard::parse("1/3").unwrap();
        assert_eq!((0..7).filter(|&i| s.has(i)).collect::<Vec<_>>(), [1, 4]);
    }
}
