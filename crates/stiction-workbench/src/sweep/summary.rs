//! Per structure over a sweep: how many points were ok, invalid, impossible or failed, the worst
//! case and the 95th percentile of the chosen metric, and its heat map over the first two swept
//! keys. Everything is accumulated row by row in bounded memory: the metric's values go to a
//! spill file, from which the percentile is selected exactly (a radix selection in four passes
//! over the file, 64 Ki counters).

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};

use serde_json::{Value, json};

use super::spec::{Range, Spec};
use super::table::{Row, Status};

/// What "worst" means: the largest magnitude `|v|` among the points where the metric applies
/// (every metric is better smaller; the signed errors by their size), the first such point on
/// a tie.
pub const WORST_CASE: &str = "the largest magnitude |v| of the metric over the points where it \
                              applies (the signed errors final_error and steady_state_error by \
                              their size), the first such point on a tie";

/// How the percentile is taken.
pub const PERCENTILE: &str = "the 95th percentile of |v| by nearest rank: the ceil(0.95 n)-th \
                              smallest of the n magnitudes where the metric applies";

/// The worst point of a structure.
#[derive(Clone, Debug, PartialEq)]
pub struct Worst {
    /// The metric's value there (signed as computed).
    pub value: f64,
    /// The point's index.
    pub point: usize,
    /// The point's value of each swept key.
    pub values: Vec<f64>,
}

/// The first point of a structure that was not ok.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstFailure {
    /// The point's index.
    pub point: usize,
    /// What became of it.
    pub status: Status,
    /// Why.
    pub message: String,
}

/// One structure over the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct StructureSummary {
    /// The structure's name.
    pub name: String,
    /// Rows per [`Status`], in [`Status::ALL`] order.
    pub counts: [usize; 4],
    /// Ok rows where the metric applies.
    pub applies: usize,
    /// The worst case ([`WORST_CASE`]).
    pub worst: Option<Worst>,
    /// The 95th percentile of `|v|` ([`PERCENTILE`]).
    pub p95: Option<f64>,
    /// The mean of the metric where it applies (for a flag, the share of points where it is
    /// true: `limit_cycle`'s, the share that hunts).
    pub mean: Option<f64>,
    /// The first point that was not ok.
    pub first_failure: Option<FirstFailure>,
}

impl StructureSummary {
    /// As JSON, the key values of the worst point named by `keys`.
    pub fn to_json(&self, keys: &[&str]) -> Value {
        let mut counts = serde_json::Map::new();
        for (s, n) in Status::ALL.iter().zip(self.counts) {
            counts.insert(s.as_str().into(), n.into());
        }
        json!({
            "name": self.name,
            "rows": self.counts.iter().sum::<usize>(),
            "status": counts,
            "applies": self.applies,
            "worst": self.worst.as_ref().map(|w| json!({
                "value": w.value,
                "point": w.point,
                "values": keys.iter().zip(&w.values)
                    .map(|(k, v)| ((*k).to_string(), Value::from(*v)))
                    .collect::<serde_json::Map<_, _>>(),
            })),
            "p95": self.p95,
            "mean": self.mean,
            "first_failure": self.first_failure.as_ref().map(|f| json!({
                "point": f.point, "status": f.status.as_str(), "message": f.message,
            })),
        })
    }
}

/// The rank of the 95th percentile among `n` values by nearest rank: `ceil(0.95 n)` (1-based).
pub fn p95_rank(n: usize) -> usize {
    (95 * n).div_ceil(100)
}

/// Accumulates the summaries row by row.
pub struct SummaryBuilder {
    metric: usize,
    acc: Vec<StructureSummary>,
    /// Sums of the values, in row order (the same order, so the same mean, for every shard split).
    sums: Vec<f64>,
    spill: BufWriter<File>,
}

impl SummaryBuilder {
    /// Summaries of the metric number `metric` (in [`crate::metrics::FIELD_NAMES`]) for
    /// `structures`; `spill` is an empty file opened for reading and writing (the caller removes
    /// it afterwards).
    pub fn new(metric: usize, structures: &[String], spill: File) -> Self {
        SummaryBuilder {
            metric,
            acc: structures
                .iter()
                .map(|n| StructureSummary {
                    name: n.clone(),
                    counts: [0; 4],
                    applies: 0,
                    worst: None,
                    p95: None,
                    mean: None,
                    first_failure: None,
                })
                .collect(),
            sums: vec![0.0; structures.len()],
            spill: BufWriter::with_capacity(1 << 16, spill),
        }
    }

    /// Adds one row.
    pub fn push(&mut self, r: &Row) -> std::io::Result<()> {
        let Some(s) = self.acc.iter().position(|a| a.name == r.structure) else {
            return Err(std::io::Error::other(format!(
                "unknown structure {}",
                r.structure
            )));
        };
        let a = &mut self.acc[s];
        let k = Status::ALL.iter().position(|x| *x == r.status).unwrap_or(0);
        a.counts[k] += 1;
        if r.status != Status::Ok {
            if a.first_failure.is_none() {
                a.first_failure = Some(FirstFailure {
                    point: r.point,
                    status: r.status,
                    message: r.message.clone(),
                });
            }
            return Ok(());
        }
        let Some(v) = r.metrics.get(self.metric).copied().flatten() else {
            return Ok(());
        };
        a.applies += 1;
        self.sums[s] += v;
        if a.worst.as_ref().is_none_or(|w| v.abs() > w.value.abs()) {
            a.worst = Some(Worst {
                value: v,
                point: r.point,
                values: r.values.clone(),
            });
        }
        self.spill.write_all(&(s as u32).to_le_bytes())?;
        self.spill.write_all(&v.abs().to_bits().to_le_bytes())
    }

    /// The summaries, each with its percentile selected from the spill file.
    pub fn finish(self) -> std::io::Result<Vec<StructureSummary>> {
        let SummaryBuilder {
            mut acc,
            spill,
            sums,
            ..
        } = self;
        let mut file = spill.into_inner().map_err(|e| e.into_error())?;
        for (s, a) in acc.iter_mut().enumerate() {
            if a.applies > 0 {
                a.mean = Some(sums[s] / a.applies as f64);
                let bits = select(&mut file, s as u32, p95_rank(a.applies))?;
                a.p95 = Some(f64::from_bits(bits));
            }
        }
        Ok(acc)
    }
}

/// The `k`-th smallest (1-based) of the magnitudes of structure `s` in the spill file: the bits
/// of a non-negative float order as the float does, so four passes of 16 bits each, every pass
/// counting the next 16 bits of the values that share the prefix found so far, end at the exact
/// value.
fn select(file: &mut File, s: u32, mut k: usize) -> std::io::Result<u64> {
    let mut prefix = 0u64;
    for pass in 0..4u32 {
        let shift = 48 - 16 * pass;
        let mut hist = vec![0usize; 1 << 16];
        file.seek(SeekFrom::Start(0))?;
        let mut r = BufReader::with_capacity(1 << 16, &mut *file);
        let mut rec = [0u8; 12];
        loop {
            match r.read_exact(&mut rec) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
                Err(e) => return Err(e),
            }
            let (who, bits) = rec.split_at(4);
            if u32::from_le_bytes(who.try_into().unwrap_or_default()) != s {
                continue;
            }
            let bits = u64::from_le_bytes(bits.try_into().unwrap_or_default());
            // The bits above this pass must be the prefix (none above the first pass).
            if pass > 0 && bits >> (shift + 16) != prefix >> (shift + 16) {
                continue;
            }
            hist[((bits >> shift) & 0xFFFF) as usize] += 1;
        }
        let mut below = 0;
        let mut found = None;
        for (b, &c) in hist.iter().enumerate() {
            if below + c >= k {
                found = Some(b as u64);
                break;
            }
            below += c;
        }
        let Some(b) = found else {
            return Err(std::io::Error::other(
                "percentile: fewer values than counted",
            ));
        };
        k -= below;
        prefix |= b << shift;
    }
    Ok(prefix)
}

/// Grid values up to this many get a cell each; a longer grid is binned.
pub const MAX_CELLS: usize = 60;
/// Bins of a drawn key's axis.
pub const DRAW_BINS: usize = 20;

/// One axis of a heat map.
#[derive(Clone, Debug, PartialEq)]
pub enum HeatAxis {
    /// A cell per grid value.
    Values(Vec<f64>),
    /// `n` equal bins over `[lo, hi]` (a long grid, or draws: their range).
    Bins {
        /// Lower edge.
        lo: f64,
        /// Upper edge.
        hi: f64,
        /// Number of bins.
        n: usize,
    },
}

impl HeatAxis {
    /// Number of cells.
    pub fn len(&self) -> usize {
        match self {
            HeatAxis::Values(v) => v.len(),
            HeatAxis::Bins { n, .. } => *n,
        }
    }

    /// Whether the axis has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The edges of cell `k`: half-way to the neighbouring grid values (a single value: 10 % of
    /// its size, or 0.5, either side); not a number for a cell the axis does not have.
    pub fn edges(&self, k: usize) -> (f64, f64) {
        match self {
            HeatAxis::Values(v) => {
                let Some(&x) = v.get(k) else {
                    return (f64::NAN, f64::NAN);
                };
                let half = |a: f64, b: f64| 0.5 * (b - a).abs();
                let left = if k > 0 {
                    half(v[k - 1], x)
                } else if v.len() > 1 {
                    half(x, v[1])
                } else if x != 0.0 {
                    0.1 * x.abs()
                } else {
                    0.5
                };
                let right = if k + 1 < v.len() {
                    half(x, v[k + 1])
                } else {
                    left
                };
                if v.len() > 1 && v[v.len() - 1] < v[0] {
                    (x - right, x + left)
                } else {
                    (x - left, x + right)
                }
            }
            HeatAxis::Bins { lo, hi, n } => {
                let w = (hi - lo) / *n as f64;
                (lo + w * k as f64, lo + w * (k + 1) as f64)
            }
        }
    }

    fn bin(&self, grid_index: Option<usize>, v: f64) -> usize {
        match (self, grid_index) {
            (HeatAxis::Values(_), Some(k)) => k,
            (HeatAxis::Bins { lo, hi, n }, _) if hi > lo => {
                let f = ((v - lo) / (hi - lo) * *n as f64).floor();
                (f.max(0.0) as usize).min(n - 1)
            }
            _ => 0,
        }
    }
}

/// One cell of a heat map: the rows that fell in it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cell {
    /// Rows.
    pub rows: u32,
    /// Rows that were not ok (invalid, impossible, failed).
    pub not_ok: u32,
    /// Ok rows where the metric applies.
    pub applies: u32,
    /// The worst value among them ([`WORST_CASE`]).
    pub worst: Option<f64>,
}

/// The chosen metric per structure over the first swept key (and the second, if any): the
/// worst value of the points in each cell, so that with more keys a cell shows the worst over
/// the others.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// The first key and its axis.
    pub x: (String, HeatAxis),
    /// The second key and its axis, if two or more keys are swept.
    pub y: Option<(String, HeatAxis)>,
    /// The structures, in order.
    pub structures: Vec<String>,
    metric: usize,
    spec: Spec,
    /// `cells[(s * ny + iy) * nx + ix]`.
    cells: Vec<Cell>,
}

impl HeatMap {
    /// An empty map of the metric number `metric` for `structures` over the sweep `spec`.
    pub fn new(spec: &Spec, structures: &[String], metric: usize) -> HeatMap {
        let axis = |j: usize| -> Option<(String, HeatAxis)> {
            let p = spec.params().get(j)?;
            let a = match p.range {
                Range::Grid { n, .. } if n <= MAX_CELLS => {
                    HeatAxis::Values((0..n).map(|k| p.range.grid_value(k)).collect())
                }
                Range::Grid { start, stop, .. } => HeatAxis::Bins {
                    lo: start.min(stop),
                    hi: start.max(stop),
                    n: MAX_CELLS,
                },
                Range::Uniform { lo, hi } => HeatAxis::Bins {
                    lo,
                    hi,
                    n: DRAW_BINS,
                },
                Range::Normal { .. } => {
                    // The draws' own range: they are known from the seed before any run.
                    let (lo, hi) = (0..spec.points()).fold((f64::MAX, f64::MIN), |(lo, hi), i| {
                        let v = spec.values(i)[j];
                        (lo.min(v), hi.max(v))
                    });
                    HeatAxis::Bins {
                        lo,
                        hi: if hi > lo { hi } else { lo + 1.0 },
                        n: DRAW_BINS,
                    }
                }
            };
            Some((p.key.as_str().to_string(), a))
        };
        let x = axis(0).unwrap_or_else(|| (String::new(), HeatAxis::Values(vec![0.0])));
        let y = axis(1);
        let n = x.1.len() * y.as_ref().map_or(1, |y| y.1.len()) * structures.len();
        HeatMap {
            x,
            y,
            structures: structures.to_vec(),
            metric,
            spec: spec.clone(),
            cells: vec![Cell::default(); n],
        }
    }

    /// The metric's number in [`crate::metrics::FIELD_NAMES`].
    pub fn metric(&self) -> usize {
        self.metric
    }

    fn ny(&self) -> usize {
        self.y.as_ref().map_or(1, |y| y.1.len())
    }

    /// Cell `(ix, iy)` of structure `s`.
    pub fn cell(&self, s: usize, ix: usize, iy: usize) -> Cell {
        let nx = self.x.1.len();
        self.cells
            .get((s * self.ny() + iy) * nx + ix)
            .copied()
            .unwrap_or_default()
    }

    /// Adds one row.
    pub fn push(&mut self, r: &Row) {
        let Some(s) = self.structures.iter().position(|n| *n == r.structure) else {
            return;
        };
        let (idx, _) = self.spec.coordinates(r.point);
        let at = |j: usize| idx.get(j).copied().flatten();
        let ix = self
            .x
            .1
            .bin(at(0), r.values.first().copied().unwrap_or(0.0));
        let iy = match &self.y {
            Some((_, a)) => a.bin(at(1), r.values.get(1).copied().unwrap_or(0.0)),
            None => 0,
        };
        let nx = self.x.1.len();
        let k = (s * self.ny() + iy) * nx + ix;
        let Some(c) = self.cells.get_mut(k) else {
            return;
        };
        c.rows += 1;
        if r.status != Status::Ok {
            c.not_ok += 1;
            return;
        }
        if let Some(v) = r.metrics.get(self.metric).copied().flatten() {
            c.applies += 1;
            if c.worst.is_none_or(|w| v.abs() > w.abs()) {
                c.worst = Some(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::spec::Param;
    use super::*;
    use crate::metrics::FIELD_NAMES;

    fn row(point: usize, structure: &str, status: Status, iae: Option<f64>) -> Row {
        let mut metrics = vec![None; FIELD_NAMES.len()];
        metrics[0] = iae;
        Row {
            point,
            values: vec![point as f64],
            structure: structure.into(),
            status,
            message: if status == Status::Ok {
                String::new()
            } else {
                format!("why {point}")
            },
            metrics,
        }
    }

    #[test]
    fn worst_case_and_p95_by_hand() {
        // Structure A: |v| = 3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5, 8, 9, 7, 9, 3, 2, 3, 8, 4 (20
        // values, one of them negative: -9 at point 5), a point where the metric does not apply
        // and an impossible point. Sorted: 1 1 2 2 3 3 3 3 4 4 5 5 5 6 7 8 8 9 9 9; nearest rank
        // ceil(0.95 * 20) = 19: the 19th smallest is 9. The worst is the first |v| = 9: -9 at
        // point 5. Structure B: values 0.5, 0.25 and a failed run: rank ceil(1.9) = 2 -> 0.5.
        let digits = [
            3., 1., 4., 1., 5., -9., 2., 6., 5., 3., 5., 8., 9., 7., 9., 3., 2., 3., 8., 4.,
        ];
        let names = vec!["A".to_string(), "B".to_string()];
        let spill = tempfile::tempfile().unwrap();
        let mut b = SummaryBuilder::new(0, &names, spill);
        for (i, d) in digits.iter().enumerate() {
            b.push(&row(i, "A", Status::Ok, Some(*d))).unwrap();
        }
        b.push(&row(20, "A", Status::Ok, None)).unwrap();
        b.push(&row(21, "A", Status::Impossible, None)).unwrap();
        b.push(&row(0, "B", Status::Ok, Some(0.5))).unwrap();
        b.push(&row(1, "B", Status::Failed, None)).unwrap();
        b.push(&row(2, "B", Status::Ok, Some(-0.25))).unwrap();
        let s = b.finish().unwrap();
        assert_eq!(s[0].counts, [21, 0, 1, 0]);
        assert_eq!(s[0].applies, 20);
        assert_eq!(s[0].p95, Some(9.0));
        let w = s[0].worst.as_ref().unwrap();
        assert_eq!((w.value, w.point, w.values.clone()), (-9.0, 5, vec![5.0]));
        assert_eq!(s[0].first_failure.as_ref().unwrap().point, 21);
        // 3+1+4+1+5-9+2+6+5+3+5+8+9+7+9+3+2+3+8+4 = 79.
        assert_eq!(s[0].mean, Some(79.0 / 20.0));
        assert_eq!(s[1].counts, [2, 0, 0, 1]);
        assert_eq!(s[1].p95, Some(0.5));
        assert_eq!(s[1].worst.as_ref().unwrap().value, 0.5);
        assert_eq!(s[1].first_failure.as_ref().unwrap().status, Status::Failed);
        assert_eq!(p95_rank(1), 1);
        assert_eq!(p95_rank(100), 95);
        assert_eq!(p95_rank(101), 96);
    }

    #[test]
    fn the_radix_selection_agrees_with_sorting() {
        // Magnitudes across many decades, ties, zeros and subnormals.
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut vals = Vec::new();
        for i in 0..3000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = match i % 7 {
                0 => 0.0,
                1 => 5e-324,
                2 => 1.5,
                _ => f64::from_bits(x >> 2) % 1e12,
            };
            vals.push(v);
        }
        let names = vec!["A".to_string()];
        let mut b = SummaryBuilder::new(0, &names, tempfile::tempfile().unwrap());
        for (i, v) in vals.iter().enumerate() {
            b.push(&row(i, "A", Status::Ok, Some(*v))).unwrap();
        }
        let mut f = b.spill.into_inner().unwrap();
        let mut sorted = vals.clone();
        sorted.sort_by(f64::total_cmp);
        for k in [1, 2, 428, 429, 1500, 2850, 2999, 3000] {
            assert_eq!(
                f64::from_bits(select(&mut f, 0, k).unwrap()),
                sorted[k - 1],
                "k = {k}"
            );
        }
    }

    #[test]
    fn heat_map_cells_keep_the_worst_and_count_failures() {
        let spec = Spec::new(
            vec![
                Param::parse("a=0:1:2").unwrap(),
                Param::parse("b=0:2:3").unwrap(),
                Param::parse("c=5:6:2").unwrap(),
            ],
            None,
            None,
        )
        .unwrap();
        let names = vec!["A".to_string()];
        let mut h = HeatMap::new(&spec, &names, 0);
        assert_eq!(h.x.1, HeatAxis::Values(vec![0.0, 1.0]));
        for i in 0..spec.points() {
            let values = spec.values(i);
            let status = if i == 7 {
                Status::Impossible
            } else {
                Status::Ok
            };
            let mut r = row(i, "A", status, Some(-(i as f64)));
            r.values = values;
            h.push(&r);
        }
        // Point i = (ia * 3 + ib) * 2 + ic; cell (ia, ib) holds ic = 0, 1: the worst is the
        // larger |v|, the odd point.
        let c = h.cell(0, 1, 2);
        assert_eq!((c.rows, c.applies, c.worst), (2, 2, Some(-11.0)));
        let c = h.cell(0, 1, 0);
        assert_eq!(
            (c.rows, c.not_ok, c.applies, c.worst),
            (2, 1, 1, Some(-6.0))
        );
        assert_eq!(HeatAxis::Values(vec![0.0, 1.0, 2.0]).edges(0), (-0.5, 0.5));
        assert_eq!(
            HeatAxis::Bins {
                lo: 0.0,
                hi: 2.0,
                n: 4
            }
            .edges(3),
            (1.5, 2.0)
        );
    }
}
