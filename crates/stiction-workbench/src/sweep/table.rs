//! The tidy table of a sweep, one row per point and structure: `point`, each swept key's value,
//! `structure`, `status`, `message`, then every metric of [`FIELD_NAMES`]. Written as CSV
//! (numbers in shortest round-trip form, so reading the CSV back gives the same values bit for
//! bit) and, with the `parquet` feature, as Parquet with the same columns.

use std::io::{Read, Write};

use crate::export::Num;
use crate::metrics::FIELD_NAMES;

/// What became of one structure at one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Designed, simulated, metrics computed.
    Ok,
    /// The point's scenario is refused (a value out of its range, a constraint between keys):
    /// the message is the scenario file's.
    Invalid,
    /// The structure cannot be designed for this point (or its explicit gains are unstable).
    Impossible,
    /// The run failed (diverged, a metric overflowed).
    Failed,
}

impl Status {
    /// Every status, in the order of the summaries.
    pub const ALL: [Status; 4] = [
        Status::Ok,
        Status::Invalid,
        Status::Impossible,
        Status::Failed,
    ];

    /// The status as written in the table.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Invalid => "invalid",
            Status::Impossible => "impossible",
            Status::Failed => "failed",
        }
    }

    /// Reads [`Status::as_str`] back.
    pub fn parse(s: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|x| x.as_str() == s)
    }
}

/// How a metric is written: most are real numbers, two are counts and two flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricKind {
    /// A real number.
    Real,
    /// A whole number (`stick_phases`, `reversals`).
    Count,
    /// `true` or `false` (`limit_cycle`, `oscillation`).
    Flag,
}

/// The kind of the metric `name`.
pub fn metric_kind(name: &str) -> MetricKind {
    match name {
        "stick_phases" | "reversals" => MetricKind::Count,
        "limit_cycle" | "oscillation" => MetricKind::Flag,
        _ => MetricKind::Real,
    }
}

/// One row: one structure at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The point's index in the whole sweep.
    pub point: usize,
    /// The point's value of each swept key, in parameter order.
    pub values: Vec<f64>,
    /// The structure's name.
    pub structure: String,
    /// What became of it.
    pub status: Status,
    /// Why, when the status is not `ok` (empty otherwise).
    pub message: String,
    /// Every metric in [`FIELD_NAMES`] order (`None` where it does not apply, or not `ok`).
    pub metrics: Vec<Option<f64>>,
}

/// The columns of the table of a sweep over `keys`.
pub fn columns(keys: &[&str]) -> Vec<String> {
    let mut c = vec!["point".to_string()];
    c.extend(keys.iter().map(|k| k.to_string()));
    c.extend(["structure", "status", "message"].map(String::from));
    c.extend(FIELD_NAMES.iter().map(|n| n.to_string()));
    c
}

/// A bad table file (what `merge` reads back).
#[derive(Debug)]
pub struct TableError(pub String);

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for TableError {}

/// The CSV form, row by row.
pub struct CsvTable<W: Write> {
    w: csv::Writer<W>,
    keys: usize,
}

impl<W: Write> CsvTable<W> {
    /// Starts the table: writes the header.
    pub fn new(w: W, keys: &[&str]) -> std::io::Result<Self> {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(w);
        w.write_record(columns(keys))
            .map_err(std::io::Error::other)?;
        Ok(CsvTable {
            w,
            keys: keys.len(),
        })
    }

    /// Writes one row.
    pub fn push(&mut self, r: &Row) -> std::io::Result<()> {
        let mut cell = String::new();
        let e = std::io::Error::other;
        let mut field = |w: &mut csv::Writer<W>, f: &dyn Fn(&mut String)| {
            cell.clear();
            f(&mut cell);
            w.write_field(cell.as_bytes()).map_err(e)
        };
        debug_assert_eq!(r.values.len(), self.keys);
        field(&mut self.w, &|s| s.push_str(&r.point.to_string()))?;
        for v in &r.values {
            field(&mut self.w, &|s| s.push_str(&Num(*v).to_string()))?;
        }
        self.w.write_field(&r.structure).map_err(e)?;
        self.w.write_field(r.status.as_str()).map_err(e)?;
        self.w.write_field(&r.message).map_err(e)?;
        for (name, v) in FIELD_NAMES.iter().zip(&r.metrics) {
            field(&mut self.w, &|s| {
                if let Some(v) = v {
                    s.push_str(&metric_text(name, *v));
                }
            })?;
        }
        self.w.write_record(None::<&[u8]>).map_err(e)
    }

    /// Flushes the table and returns the writer.
    pub fn finish(self) -> std::io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// A metric's value as written in the CSV.
fn metric_text(name: &str, v: f64) -> String {
    match metric_kind(name) {
        MetricKind::Real => Num(v).to_string(),
        MetricKind::Count => format!("{}", v as u64),
        MetricKind::Flag => (v != 0.0).to_string(),
    }
}

/// Reads a table written by [`CsvTable`] over `keys`, row by row; `label` names the file in
/// errors.
pub fn read_csv<R: Read>(
    r: R,
    keys: &[&str],
    label: &str,
) -> Result<impl Iterator<Item = Result<Row, TableError>> + use<R>, TableError> {
    let mut rd = csv::ReaderBuilder::new().from_reader(r);
    let want = columns(keys);
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| TableError(format!("{label}: {e}")))?
        .iter()
        .map(String::from)
        .collect();
    if header != want {
        return Err(TableError(format!(
            "{label}: the columns are not those of this sweep (expected {})",
            want.join(",")
        )));
    }
    let label = label.to_string();
    let keys: Vec<String> = keys.iter().map(|k| k.to_string()).collect();
    let nk = keys.len();
    Ok(rd.into_records().map(move |rec| {
        let rec = rec.map_err(|e| TableError(format!("{label}: {e}")))?;
        let line = rec.position().map_or(0, |p| p.line());
        let bad = |what: &str| TableError(format!("{label} line {line}: {what}"));
        let cell = |j: usize| rec.get(j).unwrap_or("");
        let real = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        let point = cell(0)
            .parse::<usize>()
            .map_err(|_| bad("point is not an index"))?;
        let values = (0..nk)
            .map(|j| real(cell(1 + j)).ok_or_else(|| bad(&format!("{} is not a number", keys[j]))))
            .collect::<Result<Vec<_>, _>>()?;
        let status = Status::parse(cell(nk + 2)).ok_or_else(|| bad("unknown status"))?;
        let metrics = FIELD_NAMES
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let s = cell(nk + 4 + j);
                if s.is_empty() {
                    return Ok(None);
                }
                let v = match metric_kind(name) {
                    MetricKind::Real => real(s),
                    MetricKind::Count => s.parse::<u64>().ok().map(|c| c as f64),
                    MetricKind::Flag => match s {
                        "true" => Some(1.0),
                        "false" => Some(0.0),
                        _ => None,
                    },
                };
                v.map(Some)
                    .ok_or_else(|| bad(&format!("{name} is not a value: {s}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Row {
            point,
            values,
            structure: cell(nk + 1).to_string(),
            status,
            message: cell(nk + 3).to_string(),
            metrics,
        })
    }))
}

#[cfg(feature = "parquet")]
pub use parquet_table::ParquetTable;

#[cfg(feature = "parquet")]
mod parquet_table {
    use std::io::Write;
    use std::sync::Arc;

    use parquet::basic::{LogicalType, Repetition, Type as Physical};
    use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
    use parquet::file::metadata::KeyValue;
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::types::Type;

    use super::{MetricKind, Row, columns, metric_kind};
    use crate::metrics::FIELD_NAMES;

    /// Rows per row group: what is buffered before a group is written (a few MiB whatever the
    /// number of points).
    const GROUP_ROWS: usize = 16_384;

    fn err(e: parquet::errors::ParquetError) -> std::io::Error {
        std::io::Error::other(e.to_string())
    }

    /// One column's buffered values and definition levels (1 present, 0 null).
    enum Column {
        Int(Vec<i64>, Vec<i16>),
        Real(Vec<f64>, Vec<i16>),
        Flag(Vec<bool>, Vec<i16>),
        Text(Vec<ByteArray>, Vec<i16>),
    }

    impl Column {
        /// A metric's value, or a null.
        fn push_metric(&mut self, m: Option<f64>) {
            let d = match self {
                Column::Real(v, d) => {
                    v.extend(m);
                    d
                }
                Column::Int(v, d) => {
                    v.extend(m.map(|x| x as i64));
                    d
                }
                Column::Flag(v, d) => {
                    v.extend(m.map(|x| x != 0.0));
                    d
                }
                Column::Text(_, d) => d,
            };
            d.push(i16::from(m.is_some()));
        }

        fn clear(&mut self) {
            match self {
                Column::Int(v, d) => (v.clear(), d.clear()),
                Column::Real(v, d) => (v.clear(), d.clear()),
                Column::Flag(v, d) => (v.clear(), d.clear()),
                Column::Text(v, d) => (v.clear(), d.clear()),
            };
        }
    }

    /// The Parquet form: the columns of the CSV, `point` and the counts as INT64, keys and real
    /// metrics as DOUBLE, flags as BOOLEAN, the texts as UTF-8 strings (`message` and the metrics
    /// null where the CSV cell is empty); uncompressed, no dictionary, so that the same rows give
    /// the same bytes.
    pub struct ParquetTable<W: Write + Send> {
        w: SerializedFileWriter<W>,
        /// Each column's buffer and whether it is required (never null).
        cols: Vec<(Column, bool)>,
        rows: usize,
    }

    impl<W: Write + Send> ParquetTable<W> {
        /// Starts the file; `metadata` (key, value) pairs go into its footer.
        pub fn new(w: W, keys: &[&str], metadata: Vec<(String, String)>) -> std::io::Result<Self> {
            let names = columns(keys);
            let nk = keys.len();
            let mut fields = Vec::new();
            let mut cols = Vec::new();
            for (j, name) in names.iter().enumerate() {
                let (physical, logical, required, col) = if j == 0 {
                    (Physical::INT64, None, true, Column::Int(vec![], vec![]))
                } else if j <= nk {
                    (Physical::DOUBLE, None, true, Column::Real(vec![], vec![]))
                } else if j <= nk + 3 {
                    let string = Some(LogicalType::String);
                    (
                        Physical::BYTE_ARRAY,
                        string,
                        j < nk + 3,
                        Column::Text(vec![], vec![]),
                    )
                } else {
                    match metric_kind(name) {
                        MetricKind::Real => {
                            (Physical::DOUBLE, None, false, Column::Real(vec![], vec![]))
                        }
                        MetricKind::Count => {
                            (Physical::INT64, None, false, Column::Int(vec![], vec![]))
                        }
                        MetricKind::Flag => {
                            (Physical::BOOLEAN, None, false, Column::Flag(vec![], vec![]))
                        }
                    }
                };
                let t = Type::primitive_type_builder(name, physical)
                    .with_repetition(if required {
                        Repetition::REQUIRED
                    } else {
                        Repetition::OPTIONAL
                    })
                    .with_logical_type(logical)
                    .build()
                    .map_err(err)?;
                fields.push(Arc::new(t));
                cols.push((col, required));
            }
            let schema = Type::group_type_builder("sweep")
                .with_fields(fields)
                .build()
                .map_err(err)?;
            let props = WriterProperties::builder()
                .set_dictionary_enabled(false)
                .set_created_by(format!("stiction {}", env!("CARGO_PKG_VERSION")))
                .set_key_value_metadata(Some(
                    metadata
                        .into_iter()
                        .map(|(k, v)| KeyValue::new(k, v))
                        .collect(),
                ))
                .build();
            let w = SerializedFileWriter::new(w, Arc::new(schema), Arc::new(props)).map_err(err)?;
            Ok(ParquetTable { w, cols, rows: 0 })
        }

        /// Buffers one row (a full row group is written out).
        pub fn push(&mut self, r: &Row) -> std::io::Result<()> {
            let nk = r.values.len();
            let mut it = self.cols.iter_mut().map(|(c, _)| c);
            let mut next = || {
                it.next()
                    .ok_or_else(|| std::io::Error::other("column count"))
            };
            if let Column::Int(v, d) = next()? {
                v.push(r.point as i64);
                d.push(1);
            }
            for x in &r.values {
                if let Column::Real(v, d) = next()? {
                    v.push(*x);
                    d.push(1);
                }
            }
            for (s, optional) in [
                (r.structure.as_str(), false),
                (r.status.as_str(), false),
                (r.message.as_str(), true),
            ] {
                if let Column::Text(v, d) = next()? {
                    if optional && s.is_empty() {
                        d.push(0);
                    } else {
                        v.push(ByteArray::from(s));
                        d.push(1);
                    }
                }
            }
            for m in &r.metrics {
                next()?.push_metric(*m);
            }
            debug_assert_eq!(nk + 4 + FIELD_NAMES.len(), self.cols.len());
            self.rows += 1;
            if self.rows == GROUP_ROWS {
                self.flush()?;
            }
            Ok(())
        }

        fn flush(&mut self) -> std::io::Result<()> {
            if self.rows == 0 {
                return Ok(());
            }
            let mut g = self.w.next_row_group().map_err(err)?;
            for (c, required) in &mut self.cols {
                let Some(mut cw) = g.next_column().map_err(err)? else {
                    return Err(std::io::Error::other(
                        "parquet: fewer columns than buffered",
                    ));
                };
                // A required column takes no definition levels.
                let levels = |d: &[i16]| if *required { None } else { Some(d.to_vec()) };
                match c {
                    Column::Int(v, d) => {
                        let l = levels(d);
                        cw.typed::<Int64Type>().write_batch(v, l.as_deref(), None)
                    }
                    Column::Real(v, d) => {
                        let l = levels(d);
                        cw.typed::<DoubleType>().write_batch(v, l.as_deref(), None)
                    }
                    Column::Flag(v, d) => {
                        let l = levels(d);
                        cw.typed::<BoolType>().write_batch(v, l.as_deref(), None)
                    }
                    Column::Text(v, d) => {
                        let l = levels(d);
                        cw.typed::<ByteArrayType>()
                            .write_batch(v, l.as_deref(), None)
                    }
                }
                .map_err(err)?;
                cw.close().map_err(err)?;
                c.clear();
            }
            g.close().map_err(err)?;
            self.rows = 0;
            Ok(())
        }

        /// Writes the last row group and the footer; returns the writer.
        pub fn finish(mut self) -> std::io::Result<W> {
            self.flush()?;
            self.w.into_inner().map_err(err)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(point: usize, status: Status, m: Option<f64>) -> Row {
        let mut metrics = vec![None; FIELD_NAMES.len()];
        metrics[0] = m;
        metrics[9] = m.map(|_| 3.0);
        metrics[11] = m.map(|_| 1.0);
        Row {
            point,
            values: vec![0.1 + point as f64 * 1e-17, -3e-300],
            structure: "B/filtered, \"quoted\"".into(),
            status,
            message: if status == Status::Ok {
                String::new()
            } else {
                "line one,\nline two".into()
            },
            metrics,
        }
    }

    #[test]
    fn the_csv_reads_back_bit_for_bit() {
        let rows = vec![
            row(0, Status::Ok, Some(1.0 / 3.0)),
            row(1, Status::Impossible, None),
            row(2, Status::Ok, Some(6.02e23)),
        ];
        let keys = ["drive.tm_error", "structure[2].km"];
        let mut t = CsvTable::new(Vec::new(), &keys).unwrap();
        for r in &rows {
            t.push(r).unwrap();
        }
        let bytes = t.finish().unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(
            text.starts_with("point,drive.tm_error,structure[2].km,structure,status,message,iae,")
        );
        assert!(text.contains(",3,"), "a count is a whole number: {text}");
        assert!(text.contains(",true,"), "a flag is a boolean: {text}");
        let back: Vec<Row> = read_csv(bytes.as_slice(), &keys, "t")
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(back, rows);
        assert!(read_csv(bytes.as_slice(), &["other"], "t").is_err());
    }

    #[cfg(feature = "parquet")]
    #[test]
    fn the_parquet_file_holds_the_rows_of_the_csv() {
        use parquet::file::reader::{FileReader, SerializedFileReader};
        use parquet::record::Field;
        let rows: Vec<Row> = (0..40_000)
            .map(|i| {
                row(
                    i,
                    if i % 7 == 3 {
                        Status::Failed
                    } else {
                        Status::Ok
                    },
                    (i % 7 != 3).then_some(i as f64 * 0.5),
                )
            })
            .collect();
        let keys = ["drive.tm_error", "structure[2].km"];
        let mut t = ParquetTable::new(Vec::new(), &keys, vec![("k".into(), "v".into())]).unwrap();
        for r in &rows {
            t.push(r).unwrap();
        }
        let bytes = t.finish().unwrap();
        let mut again =
            ParquetTable::new(Vec::new(), &keys, vec![("k".into(), "v".into())]).unwrap();
        for r in &rows {
            again.push(r).unwrap();
        }
        assert_eq!(
            again.finish().unwrap(),
            bytes,
            "the same rows give the same bytes"
        );
        let f = tempfile::tempfile().unwrap();
        std::io::Write::write_all(&mut &f, &bytes).unwrap();
        let rd = SerializedFileReader::new(f).unwrap();
        let meta = rd.metadata().file_metadata();
        assert_eq!(meta.num_rows(), rows.len() as i64);
        assert!(rd.metadata().num_row_groups() >= 3);
        let kv = meta.key_value_metadata().unwrap();
        assert_eq!(
            (kv[0].key.as_str(), kv[0].value.as_deref()),
            ("k", Some("v"))
        );
        let names = columns(&keys);
        for (r, got) in rows.iter().zip(rd.get_row_iter(None).unwrap()) {
            let got = got.unwrap();
            let cells: Vec<(&String, &Field)> = got.get_column_iter().collect();
            assert_eq!(cells.len(), names.len());
            assert_eq!(cells[0].1, &Field::Long(r.point as i64));
            assert_eq!(cells[1].1, &Field::Double(r.values[0]));
            assert_eq!(cells[3].1, &Field::Str(r.structure.clone()));
            assert_eq!(cells[4].1, &Field::Str(r.status.as_str().into()));
            let msg = if r.message.is_empty() {
                Field::Null
            } else {
                Field::Str(r.message.clone())
            };
            assert_eq!(cells[5].1, &msg);
            for (j, m) in r.metrics.iter().enumerate() {
                let want = match (m, metric_kind(FIELD_NAMES[j])) {
                    (None, _) => Field::Null,
                    (Some(x), MetricKind::Real) => Field::Double(*x),
                    (Some(x), MetricKind::Count) => Field::Long(*x as i64),
                    (Some(x), MetricKind::Flag) => Field::Bool(*x != 0.0),
                };
                assert_eq!(cells[6 + j].0, FIELD_NAMES[j]);
                assert_eq!(
                    cells[6 + j].1,
                    &want,
                    "{} of point {}",
                    FIELD_NAMES[j],
                    r.point
                );
            }
        }
    }
}
