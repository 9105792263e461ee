//! Lab records: the evenly sampled signals of a servo axis experiment (a time column and named
//! columns: position, reference, control signal, an injected test signal...), read from CSV or a
//! MATLAB MAT-file (level 5 / v7, compressed variables included).
//!
//! A [`RecordRequest`] names the time column, the required and optional columns and the scalars
//! (single values stored beside the data, e.g. a force gain); only those are kept in memory, in
//! request order. Every record is checked the same way, whatever its source: at least 2 and at
//! most [`MAX_RECORD_SAMPLES`] samples, every column as long as the time column, every value
//! finite, the time strictly increasing and evenly sampled: each interval within
//! `time_tolerance` (relative, [`DEFAULT_TIME_TOLERANCE`] = 1 %) of the nominal interval
//! `(t_last - t_0) / (n - 1)`.
//!
//! - **CSV**: a header row (names trimmed, quoted names allowed), comma-delimited; blank lines
//!   and lines starting with `#` are skipped; a comment `# name = value` before the header gives a
//!   scalar. Rows are numbered from 1 (the first data row) and errors give the file line too.
//! - **MAT-file** level 5 (MATLAB `-v6`, `-v7`, scipy `savemat`), little or big endian, variables
//!   uncompressed or zlib-compressed (`miCOMPRESSED`). A column is a real numeric vector
//!   (N x 1 or 1 x N; double, single, logical or an integer class, converted to `f64`, 64-bit
//!   integers beyond 2^53 rounded); a scalar is a real numeric 1 x 1 variable (never a column:
//!   a record has at least 2 samples). v7.3 files (HDF5) are refused with the advice to save with
//!   `-v7`.
//!
//! Bounded input: a file of more than [`MAX_RECORD_BYTES`] is refused without reading it all; a
//! compressed variable is inflated only as far as its header unless it is requested, a requested
//! one at most to the size its header declares (a stream that inflates further, a zip bomb, is
//! refused), and all of a file's inflated data at most to [`MAX_INFLATED_BYTES`]. Any byte
//! sequence gives a record or a [`RecordError`], never a panic.

use std::fmt;
use std::io::{self, Read, Write};
use std::path::Path;

use crate::input::nearest;
use crate::message::num;

/// The default `time_tolerance`: each sampling interval within 1 % of the nominal one.
pub const DEFAULT_TIME_TOLERANCE: f64 = 0.01;
/// The largest record file read (256 MiB).
pub const MAX_RECORD_BYTES: u64 = 256 << 20;
/// The most samples a record may hold (as the engine's scenario limit, 1e6 samples).
pub const MAX_RECORD_SAMPLES: usize = 1_000_000;
/// The most bytes a MAT-file's compressed variables may inflate to, all together (512 MiB).
pub const MAX_INFLATED_BYTES: u64 = 512 << 20;

/// How much of a compressed variable is inflated to read its header (name, class, dimensions).
const MAT_HEADER_PREFIX: u64 = 4096;
/// Names listed in a message about a missing column.
const MAX_LISTED: usize = 20;

/// What to read from a record file.
#[derive(Clone, Copy, Debug)]
pub struct RecordRequest<'a> {
    /// The time column.
    pub time: &'a str,
    /// Columns that must be present.
    pub columns: &'a [&'a str],
    /// Columns kept if present.
    pub optional: &'a [&'a str],
    /// Scalars that must be present.
    pub scalars: &'a [&'a str],
    /// Relative tolerance of each sampling interval against the nominal one, in `[0, 1)`.
    pub time_tolerance: f64,
}

impl<'a> RecordRequest<'a> {
    /// The time column and the required columns; no optional columns or scalars, the default
    /// tolerance.
    pub fn new(time: &'a str, columns: &'a [&'a str]) -> Self {
        RecordRequest {
            time,
            columns,
            optional: &[],
            scalars: &[],
            time_tolerance: DEFAULT_TIME_TOLERANCE,
        }
    }

    /// The requested columns: time, required, optional; each name once.
    fn wanted(&self) -> Vec<(&'a str, bool)> {
        let mut out: Vec<(&str, bool)> = vec![(self.time, true)];
        let all = self.columns.iter().map(|c| (*c, true));
        for (c, required) in all.chain(self.optional.iter().map(|c| (*c, false))) {
            if !out.iter().any(|(o, _)| *o == c) {
                out.push((c, required));
            }
        }
        out
    }

    fn wants(&self, name: &str) -> bool {
        self.time == name
            || self.columns.contains(&name)
            || self.optional.contains(&name)
            || self.scalars.contains(&name)
    }
}

/// A record file's format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordFormat {
    /// Comma-separated values with a header row.
    Csv,
    /// MATLAB MAT-file, level 5 (v6, v7).
    Mat,
}

impl RecordFormat {
    /// By extension, `.csv` or `.mat` in either case.
    pub fn of(path: &Path) -> Option<RecordFormat> {
        let ext = path.extension()?.to_str()?;
        if ext.eq_ignore_ascii_case("csv") {
            Some(RecordFormat::Csv)
        } else if ext.eq_ignore_ascii_case("mat") {
            Some(RecordFormat::Mat)
        } else {
            None
        }
    }
}

/// Where a value is in a record: the data row (1-based: the first sample is row 1) and, in a CSV
/// file, the file line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Row {
    /// The data row, from 1.
    pub row: usize,
    /// The file line (CSV), from 1.
    pub line: Option<usize>,
}

impl fmt::Display for Row {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "row {}", self.row)?;
        match self.line {
            Some(l) => write!(f, " (line {l})"),
            None => Ok(()),
        }
    }
}

/// A record refused: every message names the file, and the column and row where they apply.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be read.
    #[error("cannot read record {file}: {reason}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// The file is larger than [`MAX_RECORD_BYTES`].
    #[error("{file}: larger than {} MiB (the most a record file may hold)", MAX_RECORD_BYTES >> 20)]
    TooLarge {
        /// The file.
        file: String,
    },
    /// Neither `.csv` nor `.mat`.
    #[error("{file}: a record is a .csv or .mat file (either case), got {found}")]
    Extension {
        /// The file.
        file: String,
        /// The extension found (`".txt"`) or `no extension`.
        found: String,
    },
    /// `time_tolerance` outside `[0, 1)`.
    #[error(
        "{file}: time_tolerance must be in [0, 1) (relative to the nominal interval), got {}",
        num(*.value)
    )]
    Tolerance {
        /// The file.
        file: String,
        /// The tolerance given.
        value: f64,
    },
    /// Nothing in the file (no header row, no variable).
    #[error("{file}: the file is empty (a record needs a time column of at least 2 samples)")]
    Empty {
        /// The file.
        file: String,
    },
    /// A requested column is not in the file.
    #[error(
        "{file}: no column \"{column}\"{}; the file has {}",
        did_you_mean(.suggestion), listed(.kind, .available)
    )]
    MissingColumn {
        /// The file.
        file: String,
        /// The column requested.
        column: String,
        /// The file's columns (CSV) or variables (MAT-file).
        available: Vec<String>,
        /// `"columns"` or `"variables"`.
        kind: &'static str,
        /// The nearest name, if close.
        suggestion: Option<String>,
    },
    /// A requested scalar is not in the file.
    #[error(
        "{file}: no scalar \"{name}\"{}; the file has {}{}",
        did_you_mean(.suggestion), listed("scalars", .available), csv_scalar_note(*.csv)
    )]
    MissingScalar {
        /// The file.
        file: String,
        /// The scalar requested.
        name: String,
        /// The file's scalars.
        available: Vec<String>,
        /// The nearest name, if close.
        suggestion: Option<String>,
        /// The file is a CSV file.
        csv: bool,
    },
    /// A CSV field that is not a number.
    #[error("{file}: column \"{column}\", {at}: \"{text}\" is not a number")]
    NotANumber {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Where.
        at: Row,
        /// The field's text.
        text: String,
    },
    /// A NaN or infinite value.
    #[error(
        "{file}: column \"{column}\", {at}: {} (every value of a record must be finite)",
        num(*.value)
    )]
    NonFinite {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Where.
        at: Row,
        /// The value.
        value: f64,
    },
    /// A CSV row with more or fewer fields than the header.
    #[error("{file}: {at} has {found} fields, the header has {expected}{}", no_value(.column))]
    FieldCount {
        /// The file.
        file: String,
        /// Where.
        at: Row,
        /// Fields in the row.
        found: usize,
        /// Fields in the header.
        expected: usize,
        /// The first column without a value (a row too short).
        column: Option<String>,
    },
    /// A column not as long as the time column.
    #[error(
        "{file}: column \"{column}\" has {len} samples, the time column \"{time}\" has {time_len}"
    )]
    LengthMismatch {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Its samples.
        len: usize,
        /// The time column.
        time: String,
        /// Its samples.
        time_len: usize,
    },
    /// Fewer than 2 samples.
    #[error("{file}: {} (a record needs at least 2 samples)", samples_found(.column, *.samples))]
    TooFewSamples {
        /// The file.
        file: String,
        /// The time column.
        column: String,
        /// Samples found.
        samples: usize,
    },
    /// More than [`MAX_RECORD_SAMPLES`] samples.
    #[error(
        "{file}: column \"{column}\" has more than {MAX_RECORD_SAMPLES} samples (the most a record may hold, as a scenario)"
    )]
    TooManySamples {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// A time sample not after the one before.
    #[error(
        "{file}: the time column \"{column}\" is not strictly increasing at {at}: {} after {}",
        num(*.value), num(*.previous)
    )]
    NotIncreasing {
        /// The file.
        file: String,
        /// The time column.
        column: String,
        /// Where (the later sample).
        at: Row,
        /// The sample before.
        previous: f64,
        /// The sample at `at`.
        value: f64,
    },
    /// A sampling interval further than the tolerance from the nominal one.
    #[error(
        "{file}: the time column \"{column}\" is not evenly sampled at {at}: the interval from \
         the row before is {}, the nominal interval (t_last - t_0)/(n - 1) is {}, and each \
         interval must be within {} % of it",
        num(*.interval), num(*.nominal), num(.tolerance * 100.0)
    )]
    Uneven {
        /// The file.
        file: String,
        /// The time column.
        column: String,
        /// Where (the end of the interval).
        at: Row,
        /// The interval found.
        interval: f64,
        /// `(t_last - t_0) / (n - 1)`.
        nominal: f64,
        /// The relative tolerance.
        tolerance: f64,
    },
    /// A CSV column name twice in the header.
    #[error(
        "{file}: column \"{column}\" appears twice in the header (fields {first} and {second})"
    )]
    Duplicate {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// Its first field, from 1.
        first: usize,
        /// Its second field, from 1.
        second: usize,
    },
    /// A CSV header of one field with a `;`: the file is not comma-separated.
    #[error(
        "{file}: line {line}: the header is one field \"{header}\"; a record's columns are separated by commas (,), not semicolons"
    )]
    Semicolon {
        /// The file.
        file: String,
        /// The header's line.
        line: usize,
        /// The header.
        header: String,
    },
    /// A CSV file the reader cannot split into fields.
    #[error("{file}: line {line}: {reason}")]
    Csv {
        /// The file.
        file: String,
        /// The line.
        line: usize,
        /// Why.
        reason: String,
    },
    /// A MAT-file variable requested as a column that is not a real numeric vector.
    #[error(
        "{file}: variable \"{column}\" is {what}, not a column (a real numeric N x 1 or 1 x N vector){hint}"
    )]
    NotAVector {
        /// The file.
        file: String,
        /// The variable.
        column: String,
        /// What it is (`a 3x3 double matrix`, `a 1x1 struct`, `a 1x20 char array (text)`).
        what: String,
        /// Advice, if any.
        hint: String,
    },
    /// A MAT-file variable requested as a scalar that is not a real numeric 1 x 1 value.
    #[error("{file}: variable \"{name}\" is {what}, not a scalar (a real numeric 1x1 value)")]
    NotAScalar {
        /// The file.
        file: String,
        /// The variable.
        name: String,
        /// What it is.
        what: String,
    },
    /// A MAT-file version other than level 5.
    #[error("{file}: MAT-file {version} is not supported; save with -v7")]
    MatVersion {
        /// The file.
        file: String,
        /// The version found (`v7.3 (HDF5)`).
        version: String,
    },
    /// A MAT-file whose structure is broken (truncated, inconsistent sizes, unknown types).
    #[error("{file}: malformed MAT-file at byte {offset}{}: {reason}", in_variable(.variable))]
    MatFormat {
        /// The file.
        file: String,
        /// The byte offset of the data element.
        offset: usize,
        /// The variable, once its name is known.
        variable: Option<String>,
        /// Why.
        reason: String,
    },
    /// Compressed variables inflating beyond [`MAX_INFLATED_BYTES`] in all.
    #[error(
        "{file}{}: the compressed variables inflate to more than {} MiB (the most a record file \
         may inflate to)",
        in_variable(.variable), MAX_INFLATED_BYTES >> 20
    )]
    InflateLimit {
        /// The file.
        file: String,
        /// The variable being inflated, once its name is known.
        variable: Option<String>,
    },
}

fn did_you_mean(s: &Option<String>) -> String {
    s.as_ref()
        .map(|s| format!("; did you mean \"{s}\"?"))
        .unwrap_or_default()
}

fn no_value(column: &Option<String>) -> String {
    column
        .as_ref()
        .map(|c| format!(" (no value for column \"{c}\")"))
        .unwrap_or_default()
}

fn in_variable(v: &Option<String>) -> String {
    v.as_ref()
        .map(|v| format!(" (variable \"{v}\")"))
        .unwrap_or_default()
}

fn samples_found(time: &str, n: usize) -> String {
    match n {
        0 => "no data rows".to_string(),
        1 => format!("the time column \"{time}\" has 1 sample"),
        n => format!("the time column \"{time}\" has {n} samples"),
    }
}

fn csv_scalar_note(csv: bool) -> &'static str {
    if csv {
        " (a CSV record gives a scalar as a comment before the header: `# force_gain = 12.5`)"
    } else {
        ""
    }
}

fn listed(kind: &str, names: &[String]) -> String {
    if names.is_empty() {
        return format!("no {kind}");
    }
    let shown: Vec<&str> = names.iter().take(MAX_LISTED).map(String::as_str).collect();
    let more = if names.len() > MAX_LISTED {
        format!(", ... ({} in all)", names.len())
    } else {
        String::new()
    };
    format!("{kind} {}{more}", shown.join(", "))
}

fn suggest(name: &str, names: &[String]) -> Option<String> {
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    nearest(name, &names).map(str::to_string)
}

/// A lab record: the time column, the requested columns (in request order) and scalars.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    label: String,
    time_name: String,
    time: Vec<f64>,
    columns: Vec<(String, Vec<f64>)>,
    scalars: Vec<(String, f64)>,
}

impl Record {
    /// Reads a record file: `.csv` or `.mat` (either case) by its extension, at most
    /// [`MAX_RECORD_BYTES`].
    pub fn load(path: &Path, req: &RecordRequest) -> Result<Record, RecordError> {
        let file = path.display().to_string();
        let format = RecordFormat::of(path).ok_or_else(|| RecordError::Extension {
            file: file.clone(),
            found: path.extension().map_or("no extension".to_string(), |e| {
                format!("\".{}\"", e.to_string_lossy())
            }),
        })?;
        let bytes = crate::input::read_bytes_capped(path, MAX_RECORD_BYTES)
            .map_err(|e| RecordError::Read {
                file: file.clone(),
                reason: e.to_string(),
            })?
            .ok_or_else(|| RecordError::TooLarge { file: file.clone() })?;
        Record::parse(&file, &bytes, format, req)
    }

    /// A record from a file's bytes (`label` names it in messages), as [`Record::load`].
    pub fn parse(
        label: &str,
        bytes: &[u8],
        format: RecordFormat,
        req: &RecordRequest,
    ) -> Result<Record, RecordError> {
        check_tolerance(label, req)?;
        if bytes.len() as u64 > MAX_RECORD_BYTES {
            return Err(RecordError::TooLarge {
                file: label.to_string(),
            });
        }
        match format {
            RecordFormat::Csv => parse_csv(label, bytes, req),
            RecordFormat::Mat => parse_mat(label, bytes, req),
        }
    }

    /// A record from data in memory (a synthesized record, a test), with the checks of a file:
    /// the requested columns are taken from `columns` (the others dropped), the requested scalars
    /// from `scalars`; `label` names the record in messages.
    pub fn from_columns(
        label: &str,
        time: Vec<f64>,
        columns: Vec<(String, Vec<f64>)>,
        scalars: Vec<(String, f64)>,
        req: &RecordRequest,
    ) -> Result<Record, RecordError> {
        check_tolerance(label, req)?;
        let mut columns: Vec<Option<(String, Vec<f64>)>> = columns.into_iter().map(Some).collect();
        let mut names: Vec<String> = vec![req.time.to_string()];
        names.extend(columns.iter().flatten().map(|(n, _)| n.clone()));
        let mut kept = Vec::new();
        for (name, required) in req.wanted().into_iter().skip(1) {
            match columns
                .iter_mut()
                .find(|c| c.as_ref().is_some_and(|c| c.0 == name))
            {
                Some(c) => kept.extend(c.take()),
                None if required => return Err(missing_column(label, name, names, "columns")),
                None => {}
            }
        }
        let mut found = Vec::new();
        for name in req.scalars {
            let v = scalars.iter().find(|(n, _)| n == name).ok_or_else(|| {
                let available: Vec<String> = scalars.iter().map(|(n, _)| n.clone()).collect();
                RecordError::MissingScalar {
                    file: label.to_string(),
                    name: name.to_string(),
                    suggestion: suggest(name, &available),
                    available,
                    csv: false,
                }
            })?;
            found.push(v.clone());
        }
        finish(label, req, time, kept, found, None)
    }

    /// The label (the file's path) the record was read from.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// Samples per column (at least 2).
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Always `false`: a record has at least 2 samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The name of the time column.
    pub fn time_name(&self) -> &str {
        &self.time_name
    }

    /// The time column.
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// The nominal sampling interval `(t_last - t_0) / (n - 1)`.
    pub fn sample_time(&self) -> f64 {
        let n = self.time.len();
        (self.time[n - 1] - self.time[0]) / (n - 1) as f64
    }

    /// A requested column (or the time column) by name; `None` for an optional column the file
    /// did not have.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        if name == self.time_name {
            return Some(&self.time);
        }
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// The columns other than time, in request order (optional ones the file lacked left out).
    pub fn columns(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.columns.iter().map(|(n, v)| (n.as_str(), v.as_slice()))
    }

    /// A requested scalar by name.
    pub fn scalar(&self, name: &str) -> Option<f64> {
        self.scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// The record as CSV, readable by [`Record::load`]: each scalar as a comment `# name = value`,
    /// the header row (time, then the columns), then one row per sample; numbers with the
    /// shortest digits that read back to the same `f64`.
    pub fn write_csv(&self, w: impl Write) -> io::Result<()> {
        let mut w = io::BufWriter::new(w);
        for (name, v) in &self.scalars {
            writeln!(w, "# {name} = {}", Exact(*v))?;
        }
        write!(w, "{}", CsvName(&self.time_name))?;
        for (name, _) in &self.columns {
            write!(w, ",{}", CsvName(name))?;
        }
        writeln!(w)?;
        for (i, t) in self.time.iter().enumerate() {
            write!(w, "{}", Exact(*t))?;
            for (_, c) in &self.columns {
                write!(w, ",{}", Exact(c[i]))?;
            }
            writeln!(w)?;
        }
        w.flush()
    }
}

/// A number with the shortest digits that round-trip, in exponent form for very small or large
/// magnitudes; `-0` keeps its sign.
struct Exact(f64);

impl fmt::Display for Exact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v == 0.0 || (1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// A CSV header field, quoted when it would not read back as itself.
struct CsvName<'a>(&'a str);

impl fmt::Display for CsvName<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        let plain = !s.is_empty()
            && s.trim() == s
            && !s.starts_with('#')
            && !s.contains([',', '"', '\n', '\r']);
        if plain {
            f.write_str(s)
        } else {
            write!(f, "\"{}\"", s.replace('"', "\"\""))
        }
    }
}

fn check_tolerance(label: &str, req: &RecordRequest) -> Result<(), RecordError> {
    if (0.0..1.0).contains(&req.time_tolerance) {
        Ok(())
    } else {
        Err(RecordError::Tolerance {
            file: label.to_string(),
            value: req.time_tolerance,
        })
    }
}

fn missing_column(
    label: &str,
    column: &str,
    available: Vec<String>,
    kind: &'static str,
) -> RecordError {
    RecordError::MissingColumn {
        file: label.to_string(),
        column: column.to_string(),
        suggestion: suggest(column, &available),
        available,
        kind,
    }
}

/// The checks every record passes, whatever its source; `lines` maps a CSV row to its line.
fn finish(
    label: &str,
    req: &RecordRequest,
    time: Vec<f64>,
    columns: Vec<(String, Vec<f64>)>,
    scalars: Vec<(String, f64)>,
    lines: Option<&[usize]>,
) -> Result<Record, RecordError> {
    let file = || label.to_string();
    let at = |i: usize| Row {
        row: i + 1,
        line: lines.and_then(|l| l.get(i).copied()),
    };
    let n = time.len();
    if n < 2 {
        return Err(RecordError::TooFewSamples {
            file: file(),
            column: req.time.to_string(),
            samples: n,
        });
    }
    let all =
        std::iter::once((req.time, &time)).chain(columns.iter().map(|(c, v)| (c.as_str(), v)));
    for (name, v) in all {
        if v.len() > MAX_RECORD_SAMPLES {
            return Err(RecordError::TooManySamples {
                file: file(),
                column: name.to_string(),
            });
        }
        if v.len() != n {
            return Err(RecordError::LengthMismatch {
                file: file(),
                column: name.to_string(),
                len: v.len(),
                time: req.time.to_string(),
                time_len: n,
            });
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(RecordError::NonFinite {
                file: file(),
                column: name.to_string(),
                at: at(i),
                value: v[i],
            });
        }
    }
    for i in 1..n {
        if time[i] <= time[i - 1] {
            return Err(RecordError::NotIncreasing {
                file: file(),
                column: req.time.to_string(),
                at: at(i),
                previous: time[i - 1],
                value: time[i],
            });
        }
    }
    let nominal = (time[n - 1] - time[0]) / (n - 1) as f64;
    let tol = req.time_tolerance;
    for i in 1..n {
        let dt = time[i] - time[i - 1];
        // A NaN deviation (an interval overflowing to infinity) fails too.
        let within = (dt - nominal).abs() <= tol * nominal;
        if !within {
            return Err(RecordError::Uneven {
                file: file(),
                column: req.time.to_string(),
                at: at(i),
                interval: dt,
                nominal,
                tolerance: tol,
            });
        }
    }
    Ok(Record {
        label: label.to_string(),
        time_name: req.time.to_string(),
        time,
        columns,
        scalars,
    })
}

// ---------------------------------------------------------------------------------------------
// CSV

fn parse_csv(label: &str, bytes: &[u8], req: &RecordRequest) -> Result<Record, RecordError> {
    let file = || label.to_string();
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    // Blank lines and comments before the header; `# name = value` gives a scalar.
    let (mut start, mut skipped) = (0, 0);
    let mut scalars: Vec<(String, f64)> = Vec::new();
    while start < bytes.len() {
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| start + e + 1);
        let line = String::from_utf8_lossy(&bytes[start..end]);
        let line = line.trim();
        if !line.is_empty() && !line.starts_with('#') {
            break;
        }
        if let Some((k, v)) = line.strip_prefix('#').and_then(|c| c.split_once('=')) {
            let k = k.trim();
            if let (false, Ok(v)) = (k.is_empty(), v.trim().parse::<f64>()) {
                scalars.push((k.to_string(), v));
            }
        }
        start = end;
        skipped += 1;
    }
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(&bytes[start..]);
    let line_of = |r: &csv::ByteRecord| r.position().map_or(0, |p| p.line() as usize) + skipped;
    let csv_err = |e: csv::Error| RecordError::Csv {
        file: file(),
        line: e.position().map_or(0, |p| p.line() as usize) + skipped,
        reason: e.to_string(),
    };
    let mut records = rdr.byte_records();
    let header = loop {
        match records.next() {
            None => return Err(RecordError::Empty { file: file() }),
            Some(r) => {
                let r = r.map_err(csv_err)?;
                if r.iter().any(|f| !f.is_empty()) {
                    break r;
                }
            }
        }
    };
    let names: Vec<String> = header
        .iter()
        .map(|f| String::from_utf8_lossy(unquote(f)).trim().to_string())
        .collect();
    if names.len() == 1 && names[0].contains(';') {
        return Err(RecordError::Semicolon {
            file: file(),
            line: line_of(&header),
            header: names[0].clone(),
        });
    }
    // The requested columns: name, field index, values.
    let mut slots: Vec<(&str, usize, Vec<f64>)> = Vec::new();
    for (name, required) in req.wanted() {
        let mut at = names.iter().enumerate().filter(|(_, n)| *n == name);
        match (at.next(), at.next()) {
            (Some((i, _)), None) => slots.push((name, i, Vec::new())),
            (Some((i, _)), Some((j, _))) => {
                return Err(RecordError::Duplicate {
                    file: file(),
                    column: name.to_string(),
                    first: i + 1,
                    second: j + 1,
                });
            }
            (None, _) if required => {
                return Err(missing_column(label, name, names.clone(), "columns"));
            }
            (None, _) => {}
        }
    }
    let mut found = Vec::new();
    for name in req.scalars {
        let v = scalars.iter().find(|(n, _)| n == name).ok_or_else(|| {
            let available: Vec<String> = scalars.iter().map(|(n, _)| n.clone()).collect();
            RecordError::MissingScalar {
                file: file(),
                name: name.to_string(),
                suggestion: suggest(name, &available),
                available,
                csv: true,
            }
        })?;
        found.push(v.clone());
    }
    let mut lines: Vec<usize> = Vec::new();
    for r in records {
        let r = r.map_err(csv_err)?;
        if r.iter().all(|f| f.is_empty()) {
            continue;
        }
        let at = Row {
            row: lines.len() + 1,
            line: Some(line_of(&r)),
        };
        if lines.len() >= MAX_RECORD_SAMPLES {
            return Err(RecordError::TooManySamples {
                file: file(),
                column: req.time.to_string(),
            });
        }
        if r.len() != names.len() {
            return Err(RecordError::FieldCount {
                file: file(),
                at,
                found: r.len(),
                expected: names.len(),
                column: names.get(r.len()).cloned(),
            });
        }
        for (name, i, values) in &mut slots {
            let field = unquote(r.get(*i).unwrap_or_default());
            let v = std::str::from_utf8(field)
                .ok()
                .and_then(|s| s.parse::<f64>().ok());
            match v {
                Some(v) => values.push(v),
                None => {
                    return Err(RecordError::NotANumber {
                        file: file(),
                        column: name.to_string(),
                        at,
                        text: String::from_utf8_lossy(field).into_owned(),
                    });
                }
            }
        }
        lines.push(at.line.unwrap_or(0));
    }
    let mut slots = slots.into_iter();
    let time = slots.next().map(|s| s.2).unwrap_or_default();
    let columns = slots.map(|(n, _, v)| (n.to_string(), v)).collect();
    finish(label, req, time, columns, found, Some(&lines))
}

/// A field without the quotes the CSV reader left (a quote after a space: `t, "position"`).
fn unquote(f: &[u8]) -> &[u8] {
    match f {
        [b'"', inner @ .., b'"'] => inner,
        f => f,
    }
}

// ---------------------------------------------------------------------------------------------
// MAT-file level 5

/// Data type numbers of the MAT-file format.
const MI_INT8: u32 = 1;
const MI_UINT32: u32 = 6;
const MI_INT32: u32 = 5;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// A variable of a MAT-file: its header and, if requested and usable, its values.
struct MatVar {
    name: String,
    class: u8,
    complex: bool,
    logical: bool,
    dims: Vec<u64>,
    values: Option<Vec<f64>>,
}

impl MatVar {
    fn numeric(&self) -> bool {
        (6..=15).contains(&self.class)
    }

    fn numel(&self) -> u64 {
        self.dims
            .iter()
            .try_fold(1u64, |a, &d| a.checked_mul(d))
            .unwrap_or(u64::MAX)
    }

    fn is_vector(&self) -> bool {
        self.dims.iter().filter(|&&d| d != 1).count() <= 1
    }

    /// Usable as a column or scalar: real numeric, a vector, at most [`MAX_RECORD_SAMPLES`].
    fn readable(&self) -> bool {
        self.numeric()
            && !self.complex
            && self.is_vector()
            && self.numel() <= MAX_RECORD_SAMPLES as u64
    }

    /// What the variable is, for a message: `a 3x3 double matrix`, `a 1x1 struct`.
    fn describe(&self) -> String {
        let dims: Vec<String> = self.dims.iter().map(u64::to_string).collect();
        let dims = dims.join("x");
        let class = match self.class {
            1 => return format!("a {dims} cell array"),
            2 => return format!("a {dims} struct"),
            3 => return format!("a {dims} object"),
            4 => return format!("a {dims} char array (text)"),
            5 => return format!("a {dims} sparse matrix"),
            16 => return "a function handle".to_string(),
            17 => return "an object of a class (a string, table, datetime or other)".to_string(),
            6 => "double",
            7 => "single",
            8 => "int8",
            9 if self.logical => "logical",
            9 => "uint8",
            10 => "int16",
            11 => "uint16",
            12 => "int32",
            13 => "uint32",
            14 => "int64",
            _ => "uint64",
        };
        let complex = if self.complex { "complex " } else { "" };
        let kind = if self.numel() == 1 {
            "scalar"
        } else if self.is_vector() {
            "vector"
        } else if self.dims.len() == 2 {
            "matrix"
        } else {
            "array"
        };
        format!("a {dims} {complex}{class} {kind}")
    }
}

/// A reason a MAT-file is malformed, without the file and offset.
type MatResult<T> = Result<T, String>;

fn read_u32(d: &[u8], at: usize, little: bool) -> MatResult<u32> {
    let b: [u8; 4] = at
        .checked_add(4)
        .and_then(|e| d.get(at..e))
        .and_then(|b| b.try_into().ok())
        .ok_or_else(|| format!("truncated: a 4-byte field at {at} of {} bytes", d.len()))?;
    Ok(if little {
        u32::from_le_bytes(b)
    } else {
        u32::from_be_bytes(b)
    })
}

/// One data element of `d` at `at`: its type, its data, where its data ends and where the next
/// element starts (8-byte aligned; a compressed element's successor starts at its end).
fn element(d: &[u8], at: usize, little: bool) -> MatResult<(u32, &[u8], usize, usize)> {
    let first = read_u32(d, at, little)?;
    if first >> 16 != 0 {
        // Small data element: type and size in the first 4 bytes, the data in the next 4.
        let (ty, n) = (first & 0xFFFF, (first >> 16) as usize);
        if n > 4 {
            return Err(format!("a small data element of {n} bytes (at most 4)"));
        }
        let data = d
            .get(at + 4..at + 4 + n)
            .ok_or("truncated small data element")?;
        let next = (at + 8).min(d.len());
        return Ok((ty, data, at + 4 + n, next));
    }
    let n = read_u32(d, at + 4, little)? as usize;
    let start = at + 8;
    let end = start
        .checked_add(n)
        .filter(|&e| e <= d.len())
        .ok_or_else(|| {
            format!(
                "truncated: a data element declares {n} bytes, {} remain",
                d.len().saturating_sub(start)
            )
        })?;
    let next = (end.div_ceil(8) * 8).min(d.len());
    Ok((first, &d[start..end], end, next))
}

/// The header of a `miMATRIX` element's data `d`: the variable (without values) and where its
/// real part starts.
fn matrix_header(d: &[u8], little: bool) -> MatResult<(MatVar, usize)> {
    let (ty, flags, _, at) = element(d, 0, little)?;
    if ty != MI_UINT32 || flags.len() != 8 {
        return Err(format!(
            "array flags of type {ty} and {} bytes (miUINT32, 8 bytes)",
            flags.len()
        ));
    }
    let word = read_u32(flags, 0, little)?;
    let class = (word & 0xFF) as u8;
    if !(1..=17).contains(&class) {
        return Err(format!("unknown array class {class}"));
    }
    let mut var = MatVar {
        name: String::new(),
        class,
        complex: word & 0x800 != 0,
        logical: word & 0x200 != 0,
        dims: Vec::new(),
        values: None,
    };
    let mut at = at;
    if class != 17 {
        let (ty, dims, _, next) = element(d, at, little)?;
        if ty != MI_INT32 || dims.len() < 8 || !dims.len().is_multiple_of(4) {
            return Err(format!(
                "dimensions of type {ty} and {} bytes (miINT32, at least 2)",
                dims.len()
            ));
        }
        for i in 0..dims.len() / 4 {
            let v = read_u32(dims, 4 * i, little)? as i32;
            var.dims
                .push(u64::try_from(v).map_err(|_| format!("dimension {v} < 0"))?);
        }
        at = next;
    }
    let (ty, name, _, next) = element(d, at, little)?;
    if ty != MI_INT8 {
        return Err(format!("a name of type {ty} (miINT8)"));
    }
    var.name = String::from_utf8_lossy(name)
        .trim_end_matches('\0')
        .to_string();
    Ok((var, next))
}

/// The real part of a numeric variable, converted to `f64`.
fn matrix_values(var: &MatVar, d: &[u8], at: usize, little: bool) -> MatResult<Vec<f64>> {
    let (ty, data, _, _) = element(d, at, little)?;
    let size = match ty {
        1 | 2 => 1,
        3 | 4 => 2,
        5..=7 => 4,
        9 | 12 | 13 => 8,
        _ => return Err(format!("numeric data of unknown type {ty}")),
    };
    let numel = var.numel();
    if data.len() as u64 != numel.saturating_mul(size) {
        return Err(format!(
            "{} bytes of data for {} elements of {size} bytes",
            data.len(),
            numel
        ));
    }
    let chunks = data.chunks_exact(size as usize);
    let word = |c: &[u8]| -> [u8; 8] {
        let mut b = [0u8; 8];
        b[..c.len()].copy_from_slice(c);
        b
    };
    // Each chunk has `size` bytes: read it in the file's byte order.
    let conv = |c: &[u8]| -> f64 {
        let mut b = word(c);
        if !little {
            b[..c.len()].reverse();
        }
        let u = u64::from_le_bytes(b);
        match ty {
            1 => f64::from(u as u8 as i8),
            2 => f64::from(u as u8),
            3 => f64::from(u as u16 as i16),
            4 => f64::from(u as u16),
            5 => f64::from(u as u32 as i32),
            6 => f64::from(u as u32),
            7 => f64::from(f32::from_bits(u as u32)),
            9 => f64::from_bits(u),
            12 => u as i64 as f64,
            _ => u as f64,
        }
    };
    Ok(chunks.map(conv).collect())
}

fn parse_mat(label: &str, b: &[u8], req: &RecordRequest) -> Result<Record, RecordError> {
    let file = || label.to_string();
    if b.is_empty() {
        return Err(RecordError::Empty { file: file() });
    }
    let bad = |offset: usize, variable: Option<&str>, reason: String| RecordError::MatFormat {
        file: file(),
        offset,
        variable: variable.map(str::to_string),
        reason,
    };
    let version = |v: &str| RecordError::MatVersion {
        file: file(),
        version: v.to_string(),
    };
    if b.starts_with(b"MATLAB 7.3") {
        return Err(version("v7.3 (HDF5)"));
    }
    let little = match b.get(126..128) {
        Some(b"IM") => true,
        Some(b"MI") => false,
        _ if b.starts_with(b"MATLAB") && b.len() < 128 => {
            return Err(bad(0, None, "shorter than its 128-byte header".to_string()));
        }
        _ if b.starts_with(b"MATLAB") => {
            return Err(bad(
                126,
                None,
                "no endian indicator (IM or MI) in the 128-byte header".to_string(),
            ));
        }
        _ => return Err(version("level 4, or not a MAT-file (no level 5 header)")),
    };
    let v = u16::from_le_bytes([b[124], b[125]]);
    let v = if little { v } else { v.swap_bytes() };
    match v {
        0x0100 => {}
        0x0200 => return Err(version("v7.3 (HDF5)")),
        v => return Err(version(&format!("of version 0x{v:04x}"))),
    }
    let mut vars: Vec<MatVar> = Vec::new();
    let mut inflated: u64 = 0;
    let mut at = 128;
    // A variable this reader cannot parse (MATLAB's function workspace, an object it does not
    // know, another element type) is skipped by its length: the file's other variables are still
    // read. If a requested name is then missing, that variable may have been it: its error is
    // the answer.
    let mut skipped: Option<RecordError> = None;
    while b.len().saturating_sub(at) >= 8 {
        let (ty, data, end, next) = element(b, at, little).map_err(|r| bad(at, None, r))?;
        let var = match ty {
            MI_MATRIX => {
                let parsed = matrix_header(data, little);
                let this = at;
                at = next;
                match parsed {
                    Ok((mut var, data_at)) => {
                        if req.wants(&var.name) && var.readable() {
                            let values = matrix_values(&var, data, data_at, little)
                                .map_err(|r| bad(this, Some(&var.name), r))?;
                            var.values = Some(values);
                        }
                        var
                    }
                    Err(r) => {
                        skipped.get_or_insert(bad(this, None, r));
                        continue;
                    }
                }
            }
            MI_COMPRESSED => {
                let this = at;
                at = end;
                match inflate_variable(data, little, req, &mut inflated) {
                    Ok(var) => var,
                    Err(Inflate::Limit(variable)) => {
                        return Err(RecordError::InflateLimit {
                            file: file(),
                            variable,
                        });
                    }
                    // A requested variable that is malformed is an error; another one is skipped.
                    Err(Inflate::Bad(Some(name), r)) if req.wants(&name) => {
                        return Err(bad(this, Some(&name), r));
                    }
                    Err(Inflate::Bad(name, r)) => {
                        skipped.get_or_insert(bad(this, name.as_deref(), r));
                        continue;
                    }
                }
            }
            ty => {
                skipped.get_or_insert(bad(
                    at,
                    None,
                    format!("a data element of type {ty} (a variable is miMATRIX or miCOMPRESSED)"),
                ));
                at = next;
                continue;
            }
        };
        // A name given twice: the first one counts.
        if !var.name.is_empty() && !vars.iter().any(|v| v.name == var.name) {
            vars.push(var);
        }
    }
    let missing = std::iter::once(&req.time)
        .chain(req.columns)
        .chain(req.scalars)
        .any(|n| !vars.iter().any(|v| v.name == *n));
    match skipped {
        Some(e) if missing => Err(e),
        _ => mat_record(label, vars, req),
    }
}

enum Inflate {
    /// Malformed: the variable's name if known, why.
    Bad(Option<String>, String),
    /// Beyond [`MAX_INFLATED_BYTES`] (in the variable named, if known).
    Limit(Option<String>),
}

/// A `miCOMPRESSED` element: its header inflated, and its whole data if it is requested and
/// usable (at most the size its header declares, within the file's budget `inflated`).
fn inflate_variable(
    data: &[u8],
    little: bool,
    req: &RecordRequest,
    inflated: &mut u64,
) -> Result<MatVar, Inflate> {
    let bad = |name: Option<&str>, r: String| Inflate::Bad(name.map(str::to_string), r);
    let mut z = libflate::zlib::Decoder::new(data)
        .map_err(|e| bad(None, format!("compressed data: {e}")))?;
    let mut buf = Vec::new();
    // Reads at most `n` more bytes, within the file's budget.
    let mut more = |buf: &mut Vec<u8>, n: u64, name: Option<&str>| -> Result<(), Inflate> {
        let room = MAX_INFLATED_BYTES - *inflated;
        let before = buf.len() as u64;
        (&mut z)
            .take(n.min(room + 1))
            .read_to_end(buf)
            .map_err(|e| bad(name, format!("compressed data: {e}")))?;
        *inflated += buf.len() as u64 - before;
        if *inflated > MAX_INFLATED_BYTES {
            *inflated = MAX_INFLATED_BYTES;
            return Err(Inflate::Limit(name.map(str::to_string)));
        }
        Ok(())
    };
    more(&mut buf, MAT_HEADER_PREFIX, None)?;
    let ty = read_u32(&buf, 0, little).map_err(|r| bad(None, r))?;
    let declared = u64::from(read_u32(&buf, 4, little).map_err(|r| bad(None, r))?);
    if ty != MI_MATRIX {
        return Err(bad(
            None,
            format!("a compressed element of type {ty} (miMATRIX)"),
        ));
    }
    // The prefix holds the header, not necessarily the whole element.
    let total = 8 + declared;
    let inner = &buf[8..buf.len().min(total as usize)];
    let (mut var, data_at) = matrix_header(inner, little).map_err(|r| bad(None, r))?;
    if !(req.wants(&var.name) && var.readable()) {
        return Ok(var);
    }
    let name = var.name.clone();
    // The header, the real part's tag, its values of at most 8 bytes each, the padding.
    let most = data_at as u64 + 16 + var.numel() * 8;
    if declared > most {
        return Err(bad(
            Some(&name),
            format!(
                "declares {declared} bytes, more than its {} need",
                var.describe()
            ),
        ));
    }
    if total + 1 > buf.len() as u64 {
        let rest = total + 1 - buf.len() as u64;
        more(&mut buf, rest, Some(&name))?;
    }
    if buf.len() as u64 > total {
        return Err(bad(
            Some(&name),
            format!("the compressed data inflates to more than the {total} bytes it declares"),
        ));
    }
    if (buf.len() as u64) < total {
        return Err(bad(
            Some(&name),
            format!(
                "the compressed data inflates to {} of the {total} bytes it declares",
                buf.len()
            ),
        ));
    }
    let values =
        matrix_values(&var, &buf[8..], data_at, little).map_err(|r| bad(Some(&name), r))?;
    var.values = Some(values);
    Ok(var)
}

/// The requested columns and scalars of a MAT-file's variables.
fn mat_record(
    label: &str,
    mut vars: Vec<MatVar>,
    req: &RecordRequest,
) -> Result<Record, RecordError> {
    let file = || label.to_string();
    let names: Vec<String> = vars.iter().map(|v| v.name.clone()).collect();
    let mut found = Vec::new();
    for name in req.scalars {
        let v = vars.iter().find(|v| v.name == *name).ok_or_else(|| {
            let available: Vec<String> = vars
                .iter()
                .filter(|v| v.readable() && v.numel() == 1)
                .map(|v| v.name.clone())
                .collect();
            RecordError::MissingScalar {
                file: file(),
                name: name.to_string(),
                suggestion: suggest(name, &names),
                available,
                csv: false,
            }
        })?;
        match (&v.values, v.numel()) {
            (Some(x), 1) if x.len() == 1 => found.push((name.to_string(), x[0])),
            _ => {
                return Err(RecordError::NotAScalar {
                    file: file(),
                    name: name.to_string(),
                    what: v.describe(),
                });
            }
        }
    }
    let mut time = Vec::new();
    let mut columns = Vec::new();
    for (k, (name, required)) in req.wanted().into_iter().enumerate() {
        let Some(v) = vars.iter_mut().find(|v| v.name == name) else {
            if required {
                return Err(missing_column(label, name, names, "variables"));
            }
            continue;
        };
        let not_a_vector = |hint: &str| RecordError::NotAVector {
            file: file(),
            column: name.to_string(),
            what: v.describe(),
            hint: hint.to_string(),
        };
        if !(v.numeric() && !v.complex && v.is_vector()) {
            return Err(not_a_vector(""));
        }
        if v.numel() > MAX_RECORD_SAMPLES as u64 {
            return Err(RecordError::TooManySamples {
                file: file(),
                column: name.to_string(),
            });
        }
        if k > 0 && v.numel() == 1 && time.len() != 1 {
            return Err(not_a_vector("; request it as a scalar"));
        }
        let values = v.values.take().unwrap_or_default();
        if k == 0 {
            time = values;
        } else {
            columns.push((name.to_string(), values));
        }
    }
    finish(label, req, time, columns, found, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_in_csv() {
        for v in [
            0.1,
            -0.0,
            1e-300,
            5e-324,
            1e300,
            123456.789,
            1.0 / 3.0,
            -2.5e-5,
        ] {
            let s = Exact(v).to_string();
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} -> {s}");
        }
        assert_eq!(CsvName("a,b").to_string(), "\"a,b\"");
        assert_eq!(CsvName("say \"x\"").to_string(), "\"say \"\"x\"\"\"");
        assert_eq!(CsvName("position").to_string(), "position");
    }

    #[test]
    fn variables_are_described() {
        let v = |class, dims: &[u64]| MatVar {
            name: "x".into(),
            class,
            complex: false,
            logical: false,
            dims: dims.to_vec(),
            values: None,
        };
        assert_eq!(v(6, &[3, 3]).describe(), "a 3x3 double matrix");
        assert_eq!(v(10, &[1, 5]).describe(), "a 1x5 int16 vector");
        assert_eq!(v(6, &[1, 1]).describe(), "a 1x1 double scalar");
        assert_eq!(v(6, &[2, 2, 2]).describe(), "a 2x2x2 double array");
        assert_eq!(v(2, &[1, 1]).describe(), "a 1x1 struct");
        assert_eq!(v(4, &[1, 7]).describe(), "a 1x7 char array (text)");
        assert_eq!(v(1, &[1, 2]).describe(), "a 1x2 cell array");
    }
}
