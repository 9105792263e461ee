//! Lab records against an independent writer: the fixtures of `data/` were written by
//! `scripts/make-record-fixtures.py` (scipy.io.savemat, numpy's `%.17g`), and each value is
//! compared with the one computed here from the same formulas. Every bad record is refused with
//! a message naming the file, the column and the row; no byte sequence makes a loader panic.

use std::f64::consts::PI;
use std::io::Write;
use std::path::{Path, PathBuf};

use proptest::prelude::*;
use stiction_workbench::record::{
    DEFAULT_TIME_TOLERANCE, MAX_RECORD_BYTES, MAX_RECORD_SAMPLES, Record, RecordError,
    RecordFormat, RecordRequest,
};

const N: usize = 1001;
const COLUMNS: [&str; 7] = [
    "position",
    "reference",
    "control",
    "counts",
    "encoder",
    "current",
    "injected",
];

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/workbench/data")
        .join(name)
}

fn full_request() -> RecordRequest<'static> {
    RecordRequest {
        scalars: &["force_gain"],
        ..RecordRequest::new("t", &COLUMNS)
    }
}

/// The fixture's columns from the script's formulas (`control` within rounding of `sin`).
fn expected(name: &str, k: usize) -> f64 {
    let kf = k as f64;
    let t = kf * 1e-3;
    match name {
        "t" => t,
        "position" => (k % 250) as f64 / 1024.0,
        "reference" => {
            if k >= 100 {
                0.25
            } else {
                0.0
            }
        }
        "control" => (2.0 * PI * 5.0 * t).sin(),
        "counts" => ((7 * k) % 2001) as f64 - 1000.0,
        "encoder" => 1000.0 * kf - 500000.0,
        "current" => kf / 8.0,
        "injected" => ((k % 16) as f64 - 8.0) / 4.0,
        _ => unreachable!("{name}"),
    }
}

fn check_fixture(r: &Record) {
    assert_eq!(r.len(), N);
    assert_eq!(r.scalar("force_gain"), Some(12.5));
    assert!(
        (r.sample_time() - 1e-3).abs() < 1e-18,
        "{}",
        r.sample_time()
    );
    let names: Vec<&str> = r.columns().map(|(n, _)| n).collect();
    assert_eq!(names, COLUMNS);
    for name in std::iter::once("t").chain(COLUMNS) {
        let col = r.column(name).unwrap();
        for (k, &v) in col.iter().enumerate() {
            let want = expected(name, k);
            if name == "control" {
                assert!(
                    (v - want).abs() <= 1e-15 * want.abs().max(1e-300),
                    "{name}[{k}]"
                );
            } else {
                assert_eq!(v, want, "{name}[{k}]");
            }
        }
    }
}

fn bits(r: &Record) -> Vec<(String, Vec<u64>)> {
    std::iter::once((r.time_name(), r.time()))
        .chain(r.columns())
        .map(|(n, v)| (n.to_string(), v.iter().map(|x| x.to_bits()).collect()))
        .collect()
}

#[test]
fn fixtures_read_as_written() {
    let req = full_request();
    let plain = Record::load(&data("record.mat"), &req).unwrap();
    let packed = Record::load(&data("record-compressed.mat"), &req).unwrap();
    let csv = Record::load(&data("record.csv"), &req).unwrap();
    for r in [&plain, &packed, &csv] {
        check_fixture(r);
    }
    // The same doubles in all three (`%.17g` round-trips).
    assert_eq!(bits(&plain), bits(&packed));
    assert_eq!(bits(&plain), bits(&csv));
    assert_eq!(plain.scalar("force_gain"), csv.scalar("force_gain"));
}

#[test]
fn only_requested_columns_are_kept_and_optional_ones_may_be_absent() {
    let req = RecordRequest {
        optional: &["speed", "control"],
        ..RecordRequest::new("t", &["position"])
    };
    for f in ["record.mat", "record-compressed.mat", "record.csv"] {
        let r = Record::load(&data(f), &req).unwrap();
        let names: Vec<&str> = r.columns().map(|(n, _)| n).collect();
        assert_eq!(names, ["position", "control"], "{f}");
        assert!(r.column("speed").is_none());
        assert!(r.column("reference").is_none());
        assert_eq!(r.column("t").unwrap().len(), N);
        assert_eq!(r.scalar("force_gain"), None);
    }
}

#[test]
fn extension_is_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["R.MAT", "r.Csv"] {
        let src = if name.ends_with("MAT") {
            "record.mat"
        } else {
            "record.csv"
        };
        let p = dir.path().join(name);
        std::fs::copy(data(src), &p).unwrap();
        check_fixture(&Record::load(&p, &full_request()).unwrap());
    }
    assert_eq!(
        RecordFormat::of(Path::new("a.CSV")),
        Some(RecordFormat::Csv)
    );
    assert_eq!(RecordFormat::of(Path::new("a.txt")), None);
}

#[test]
fn write_csv_round_trips_exactly() {
    let req = full_request();
    let r = Record::load(&data("record-compressed.mat"), &req).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("copy.csv");
    let mut out = Vec::new();
    r.write_csv(&mut out).unwrap();
    std::fs::write(&p, &out).unwrap();
    let back = Record::load(&p, &req).unwrap();
    assert_eq!(bits(&back), bits(&r));
    assert_eq!(back.scalar("force_gain"), Some(12.5));
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.starts_with("# force_gain = 12.5\nt,position,reference,control,"),
        "{text:.80}"
    );

    // Extreme and awkward values and names.
    let t: Vec<f64> = (0..3).map(|k| k as f64 * 1e-300).collect();
    let cols = vec![
        ("a,b".to_string(), vec![-0.0, 5e-324, 1e308]),
        (
            "say \"x\"".to_string(),
            vec![1.0 / 3.0, -2.5e-5, 123456789.125],
        ),
    ];
    let names = ["a,b", "say \"x\""];
    let req = RecordRequest::new("time", &names);
    let r = Record::from_columns("mem", t, cols, vec![], &req).unwrap();
    let mut out = Vec::new();
    r.write_csv(&mut out).unwrap();
    let back = Record::parse("copy", &out, RecordFormat::Csv, &req).unwrap();
    assert_eq!(bits(&back), bits(&r));
}

#[test]
fn csv_accepts_comments_quotes_bom_crlf_and_blank_lines() {
    let src = "\u{feff}# a comment\r\n\r\n#  gain= 2.5\r\n\" t \" , \"pos\"\r\n0,1\r\n# between\r\n0.001, 2 \r\n0.002,3\r\n\r\n\r\n";
    let req = RecordRequest {
        scalars: &["gain"],
        ..RecordRequest::new("t", &["pos"])
    };
    let r = Record::parse("mem.csv", src.as_bytes(), RecordFormat::Csv, &req).unwrap();
    assert_eq!(r.column("pos").unwrap(), [1.0, 2.0, 3.0]);
    assert_eq!(r.time(), [0.0, 0.001, 0.002]);
    assert_eq!(r.scalar("gain"), Some(2.5));
}

#[test]
fn from_columns_checks_as_a_file() {
    let t: Vec<f64> = (0..5).map(|k| k as f64 * 0.5).collect();
    let req = RecordRequest::new("t", &["x"]);
    let cols = |x: Vec<f64>| vec![("x".to_string(), x), ("unused".to_string(), vec![0.0; 5])];
    let r = Record::from_columns("synth", t.clone(), cols(vec![1.0; 5]), vec![], &req).unwrap();
    assert_eq!(r.sample_time(), 0.5);
    assert!(r.column("unused").is_none());
    let e = Record::from_columns("synth", t.clone(), cols(vec![1.0; 4]), vec![], &req)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "synth: column \"x\" has 4 samples, the time column \"t\" has 5"
    );
    let e = Record::from_columns(
        "synth",
        t,
        cols(vec![1.0, 1.0, f64::INFINITY, 1.0, 1.0]),
        vec![],
        &req,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "synth: column \"x\", row 3: inf (every value of a record must be finite)"
    );
    let many = vec![0.0; MAX_RECORD_SAMPLES + 1];
    let t: Vec<f64> = (0..=MAX_RECORD_SAMPLES).map(|k| k as f64).collect();
    let e = Record::from_columns("big", t, vec![("x".into(), many)], vec![], &req).unwrap_err();
    assert!(matches!(e, RecordError::TooManySamples { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("big: column \"t\" has more than 1000000 samples"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Bad records

/// Writes `src` into a temporary `name` and loads it: the error's message.
fn csv_error(name: &str, src: &str, req: &RecordRequest) -> (String, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, src).unwrap();
    let e = match Record::load(&p, req) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    };
    let file = p.display().to_string();
    assert!(e.starts_with(&file), "{e}");
    (e, p)
}

fn csv_err(src: &str, columns: &[&str]) -> String {
    csv_error("bad.csv", src, &RecordRequest::new("t", columns)).0
}

fn mat_err(bytes: &[u8], req: &RecordRequest) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.mat");
    std::fs::write(&p, bytes).unwrap();
    match Record::load(&p, req) {
        Ok(_) => panic!("accepted"),
        Err(e) => {
            let e = e.to_string();
            assert!(e.starts_with(&p.display().to_string()), "{e}");
            e
        }
    }
}

fn has(e: &str, parts: &[&str]) {
    for p in parts {
        assert!(e.contains(p), "{p:?} not in: {e}");
    }
}

#[test]
fn missing_columns_are_listed_with_the_nearest_name() {
    let req = RecordRequest::new("t", &["postion"]);
    for f in ["record.mat", "record-compressed.mat"] {
        let e = Record::load(&data(f), &req).unwrap_err().to_string();
        has(
            &e,
            &[
                f,
                "no column \"postion\"; did you mean \"position\"?; the file has variables ",
                "t, position, reference, control",
            ],
        );
    }
    let e = Record::load(&data("record.csv"), &req)
        .unwrap_err()
        .to_string();
    has(
        &e,
        &[
            "record.csv: no column \"postion\"; did you mean \"position\"?",
            "the file has columns t, position, reference, control, counts, encoder, current, \
             injected",
        ],
    );
    let e = csv_err("time,x\n0,1\n1,2\n", &["x"]);
    has(&e, &["no column \"t\"", "the file has columns time, x"]);
}

#[test]
fn missing_and_non_scalar_scalars_are_named() {
    let req = RecordRequest {
        scalars: &["force_gian"],
        ..RecordRequest::new("t", &["position"])
    };
    for f in ["record.mat", "record-compressed.mat"] {
        let e = Record::load(&data(f), &req).unwrap_err().to_string();
        has(
            &e,
            &[
                f,
                "no scalar \"force_gian\"; did you mean \"force_gain\"?; the file has scalars \
                 force_gain",
            ],
        );
    }
    let e = Record::load(&data("record.csv"), &req)
        .unwrap_err()
        .to_string();
    has(
        &e,
        &[
            "no scalar \"force_gian\"",
            "scalars force_gain",
            "`# force_gain = 12.5`",
        ],
    );
    let req = RecordRequest {
        scalars: &["position"],
        ..RecordRequest::new("t", &[])
    };
    for f in ["record.mat", "record-compressed.mat"] {
        let e = Record::load(&data(f), &req).unwrap_err().to_string();
        has(
            &e,
            &[
                f,
                "variable \"position\" is a 1001x1 double vector, not a scalar (a real numeric \
                 1x1 value)",
            ],
        );
    }
}

#[test]
fn variables_that_are_not_vectors_say_what_they_are() {
    let cases = [
        ("gains", "is a 3x3 double matrix, not a column"),
        ("note", "is a 1x20 char array (text), not a column"),
        ("setup", "is a 1x1 struct, not a column"),
        ("channels", "is a 2x1 cell array, not a column"),
        (
            "force_gain",
            "is a 1x1 double scalar, not a column (a real numeric N x 1 or 1 x N vector); request \
             it as a scalar",
        ),
    ];
    for f in ["record.mat", "record-compressed.mat"] {
        for (name, what) in cases {
            let names = [name];
            let e = Record::load(&data(f), &RecordRequest::new("t", &names))
                .unwrap_err()
                .to_string();
            has(&e, &[f, &format!("variable \"{name}\" {what}")]);
        }
    }
}

#[test]
fn values_that_are_not_numbers_are_shown() {
    let e = csv_err("t,x,y\n0,1,2\n0.001,abc,3\n", &["x"]);
    has(
        &e,
        &["column \"x\", row 2 (line 3): \"abc\" is not a number"],
    );
    let e = csv_err("# c\nt,x\n0,1\n0.001,\n", &["x"]);
    has(&e, &["column \"x\", row 2 (line 4): \"\" is not a number"]);
    // A column not requested is not read.
    let src = "t,x,y\n0,1,a\n0.001,2,b\n";
    Record::parse(
        "ok",
        src.as_bytes(),
        RecordFormat::Csv,
        &RecordRequest::new("t", &["x"]),
    )
    .unwrap();
}

#[test]
fn non_finite_values_are_refused_with_their_row() {
    let e = csv_err("t,x\n0,1\n0.001,NaN\n0.002,1\n", &["x"]);
    has(
        &e,
        &["column \"x\", row 2 (line 3): NaN (every value of a record must be finite)"],
    );
    let e = csv_err("t,x\n0,1\ninf,1\n", &["x"]);
    has(&e, &["column \"t\", row 2 (line 3): inf"]);
    // In a MAT-file: position[10] = 10/1024 becomes a NaN (row 11).
    let mut b = std::fs::read(data("record.mat")).unwrap();
    let name = find(&b, b"position", 0);
    let at = find(&b, &(10.0f64 / 1024.0).to_le_bytes(), name);
    b[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    let e = mat_err(&b, &RecordRequest::new("t", &["position"]));
    has(&e, &["column \"position\", row 11: NaN"]);
}

fn find(hay: &[u8], needle: &[u8], from: usize) -> usize {
    from + hay[from..]
        .windows(needle.len())
        .position(|w| w == needle)
        .unwrap()
}

#[test]
fn columns_of_different_lengths_are_refused() {
    let e = csv_err("t,x,y\n0,1,2\n0.001,1\n", &["x"]);
    has(
        &e,
        &["row 2 (line 3) has 2 fields, the header has 3 (no value for column \"y\")"],
    );
    let e = csv_err("t,x\n0,1\n0.001,1,5\n", &["x"]);
    has(&e, &["row 2 (line 3) has 3 fields, the header has 2"]);
    let e = Record::load(&data("record-lengths.mat"), &full_request())
        .unwrap_err()
        .to_string();
    has(
        &e,
        &[
            "record-lengths.mat: column \"reference\" has 1000 samples, the time column \"t\" has \
           1001",
        ],
    );
}

#[test]
fn empty_files_and_too_few_samples_are_refused() {
    for src in ["", "\n\n", "# only a comment\n"] {
        let e = csv_err(src, &["x"]);
        has(&e, &["the file is empty"]);
    }
    let e = mat_err(b"", &RecordRequest::new("t", &["x"]));
    has(&e, &["the file is empty"]);
    let e = csv_err("t,x\n", &["x"]);
    has(&e, &["no data rows (a record needs at least 2 samples)"]);
    let e = csv_err("t,x\n0,1\n\n", &["x"]);
    has(
        &e,
        &["the time column \"t\" has 1 sample (a record needs at least 2 samples)"],
    );
    // A 1x1 variable as the time column.
    let e = Record::load(&data("record.mat"), &RecordRequest::new("force_gain", &[]))
        .unwrap_err()
        .to_string();
    has(&e, &["the time column \"force_gain\" has 1 sample"]);
}

#[test]
fn time_must_increase_strictly() {
    let e = csv_err("t,x\n0,1\n0.002,1\n0.001,1\n", &["x"]);
    has(
        &e,
        &["the time column \"t\" is not strictly increasing at row 3 (line 4): 0.001 after 0.002"],
    );
    let e = csv_err("t,x\n0,1\n0,1\n", &["x"]);
    has(&e, &["at row 2 (line 3): 0 after 0"]);
}

#[test]
fn time_must_be_evenly_sampled_within_the_tolerance() {
    let mut src = String::from("t,x\n");
    for k in 0..=10 {
        let t = if k == 5 { 0.0052 } else { k as f64 * 1e-3 };
        src.push_str(&format!("{t},0\n"));
    }
    let e = csv_err(&src, &["x"]);
    has(
        &e,
        &[
            "the time column \"t\" is not evenly sampled at row 6 (line 7): the interval from the \
             row before is 0.0011999999999999997,",
            "the nominal interval (t_last - t_0)/(n - 1) is 0.001, and each interval must be \
             within 1 % of it",
        ],
    );
    assert_eq!(DEFAULT_TIME_TOLERANCE, 0.01);
    let loose = RecordRequest {
        time_tolerance: 0.25,
        ..RecordRequest::new("t", &["x"])
    };
    Record::parse("loose", src.as_bytes(), RecordFormat::Csv, &loose).unwrap();
    for bad in [-0.1, 1.0, f64::NAN] {
        let req = RecordRequest {
            time_tolerance: bad,
            ..RecordRequest::new("t", &["x"])
        };
        let e = Record::parse("tol", src.as_bytes(), RecordFormat::Csv, &req).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("tol: time_tolerance must be in [0, 1)"),
            "{e}"
        );
    }
}

#[test]
fn csv_header_problems_are_named() {
    let e = csv_err("t;x\n0;1\n0.001;1\n", &["x"]);
    has(
        &e,
        &[
            "line 1: the header is one field \"t;x\"; a record's columns are separated by commas (,), \
           not semicolons",
        ],
    );
    let e = csv_err("t,x,x\n0,1,1\n", &["x"]);
    has(
        &e,
        &["column \"x\" appears twice in the header (fields 2 and 3)"],
    );
    let many = format!("t,x\n{}", "0,0\n".repeat(MAX_RECORD_SAMPLES + 1));
    let e = csv_err(&many, &["x"]);
    has(&e, &["column \"t\" has more than 1000000 samples"]);
}

#[test]
fn unreadable_oversized_and_misnamed_files_are_refused() {
    let req = RecordRequest::new("t", &["x"]);
    let dir = tempfile::tempdir().unwrap();
    let gone = dir.path().join("gone.csv");
    let e = Record::load(&gone, &req).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("cannot read record {}:", gone.display())),
        "{e}"
    );
    // A sparse file one byte over the cap: refused by its size, never read.
    let big = dir.path().join("big.mat");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_RECORD_BYTES + 1)
        .unwrap();
    let e = Record::load(&big, &req).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: larger than 256 MiB (the most a record file may hold)",
            big.display()
        )
    );
    for (name, found) in [("r.txt", "\".txt\""), ("record", "no extension")] {
        let p = dir.path().join(name);
        let e = Record::load(&p, &req).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: a record is a .csv or .mat file (either case), got {found}",
                p.display()
            )
        );
    }
}

#[test]
fn other_mat_versions_are_refused_with_advice() {
    let req = RecordRequest::new("t", &["position"]);
    // v7.3: an HDF5 file behind a MAT-file header of version 0x0200.
    let mut b = std::fs::read(data("record.mat")).unwrap();
    b[124..126].copy_from_slice(&0x0200u16.to_le_bytes());
    let e = mat_err(&b, &req);
    has(
        &e,
        &["MAT-file v7.3 (HDF5) is not supported; save with -v7"],
    );
    let mut h = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .".to_vec();
    h.resize(512, b' ');
    h.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    let e = mat_err(&h, &req);
    has(
        &e,
        &["MAT-file v7.3 (HDF5) is not supported; save with -v7"],
    );
    let e = mat_err(&[0u8; 300], &req);
    has(
        &e,
        &["MAT-file level 4, or not a MAT-file (no level 5 header) is not supported"],
    );
}

#[test]
fn malformed_mat_files_are_refused() {
    let req = full_request();
    for f in ["record.mat", "record-compressed.mat"] {
        let b = std::fs::read(data(f)).unwrap();
        let e = mat_err(&b[..b.len() - 100], &req);
        has(&e, &["malformed MAT-file at byte ", "truncated"]);
        let e = mat_err(&b[..100], &req);
        has(
            &e,
            &["malformed MAT-file at byte 0: shorter than its 128-byte header"],
        );
    }
}

// ---------------------------------------------------------------------------------------------
// MAT-files written here (an independent writer of the few elements needed): big endian, and a
// compressed variable that inflates beyond what it declares.

fn tag(out: &mut Vec<u8>, le: bool, ty: u32, n: usize) {
    for v in [ty, n as u32] {
        out.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
    }
}

fn pad(out: &mut Vec<u8>) {
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

/// A double column vector as a `miMATRIX` element (tag included).
fn matrix(le: bool, name: &str, values: &[f64]) -> Vec<u8> {
    let mut body = Vec::new();
    tag(&mut body, le, 6, 8);
    for v in [6u32, 0] {
        body.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
    }
    tag(&mut body, le, 5, 8);
    for v in [values.len() as i32, 1] {
        body.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
    }
    tag(&mut body, le, 1, name.len());
    body.extend_from_slice(name.as_bytes());
    pad(&mut body);
    tag(&mut body, le, 9, 8 * values.len());
    for v in values {
        body.extend_from_slice(&if le { v.to_le_bytes() } else { v.to_be_bytes() });
    }
    let mut out = Vec::new();
    tag(&mut out, le, 14, body.len());
    out.extend(body);
    out
}

fn header(le: bool) -> Vec<u8> {
    let mut h = b"MATLAB 5.0 MAT-file, written by stiction's tests".to_vec();
    h.resize(124, b' ');
    h[116..124].fill(0);
    h.extend_from_slice(&if le {
        0x0100u16.to_le_bytes()
    } else {
        0x0100u16.to_be_bytes()
    });
    h.extend_from_slice(if le { b"IM" } else { b"MI" });
    h
}

fn compressed(le: bool, element: &[u8]) -> Vec<u8> {
    let mut z = libflate::zlib::Encoder::new(Vec::new()).unwrap();
    z.write_all(element).unwrap();
    let z = z.finish().into_result().unwrap();
    let mut out = Vec::new();
    tag(&mut out, le, 15, z.len());
    out.extend(z);
    out
}

#[test]
fn big_endian_and_hand_written_files_read_the_same() {
    let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.01).collect();
    let x: Vec<f64> = (0..50).map(|k| (k as f64).sqrt()).collect();
    let req = RecordRequest::new("time", &["x"]);
    let mut records = Vec::new();
    for le in [true, false] {
        for zip in [false, true] {
            let mut b = header(le);
            for (name, v) in [("time", &t), ("x", &x)] {
                let m = matrix(le, name, v);
                b.extend(if zip { compressed(le, &m) } else { m });
            }
            let r = Record::parse("hand.mat", &b, RecordFormat::Mat, &req).unwrap();
            assert_eq!(r.column("x").unwrap(), x.as_slice(), "le {le} zip {zip}");
            records.push(r);
        }
    }
    assert!(records.windows(2).all(|w| w[0] == w[1]));
}

#[test]
fn a_compressed_variable_inflating_beyond_its_size_is_refused() {
    let t: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let mut b = header(true);
    b.extend(matrix(true, "t", &t));
    let mut bomb = matrix(true, "position", &t);
    // 8 MiB of zeros behind the element, compressed to a few kB.
    bomb.resize(bomb.len() + (8 << 20), 0);
    let packed = compressed(true, &bomb);
    assert!(packed.len() < 64 << 10, "{}", packed.len());
    b.extend(packed);
    let e = mat_err(&b, &RecordRequest::new("t", &["position"]));
    has(
        &e,
        &[
            "(variable \"position\"): the compressed data inflates to more than the 864 bytes it declares",
        ],
    );
    // Not requested: only its header is inflated.
    Record::parse(
        "ok.mat",
        &b,
        RecordFormat::Mat,
        &RecordRequest::new("t", &[]),
    )
    .unwrap();
}

// ---------------------------------------------------------------------------------------------
// Any bytes: a record or an error, never a panic.

fn fixture_bytes() -> [Vec<u8>; 3] {
    ["record.mat", "record-compressed.mat", "record.csv"].map(|f| std::fs::read(data(f)).unwrap())
}

fn parse_any(bytes: &[u8]) {
    let req = full_request();
    for format in [RecordFormat::Mat, RecordFormat::Csv] {
        let _ = Record::parse("fuzz", bytes, format, &req);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        parse_any(&bytes);
        // Behind a valid header too.
        let mut b = header(true);
        b.extend_from_slice(&bytes);
        parse_any(&b);
    }

    #[test]
    fn truncated_and_mutated_fixtures_never_panic(
        which in 0usize..3,
        cut in 0.0f64..1.0,
        edits in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..8),
    ) {
        let files = fixture_bytes();
        let b = &files[which];
        parse_any(&b[..(cut * b.len() as f64) as usize]);
        let mut m = b.clone();
        for (at, v) in edits {
            let i = (at * m.len() as f64) as usize;
            m[i] = v;
        }
        parse_any(&m);
    }
}

#[test]
fn a_variable_the_reader_cannot_parse_is_skipped_unless_a_requested_name_is_missing() {
    // MATLAB may append variables this reader does not know (its function workspace, objects):
    // here, after the fixture's variables, elements of 16 bytes it cannot parse: in the
    // uncompressed file a miMATRIX with malformed array flags and an element of an unknown type
    // (elements padded to 8 bytes), in the compressed one a miCOMPRESSED element that does not
    // inflate (elements unpadded).
    for (f, types) in [
        ("record.mat", [14u32, 99]),
        ("record-compressed.mat", [15, 15]),
    ] {
        let mut b = std::fs::read(data(f)).unwrap();
        if f == "record.mat" {
            b.resize(b.len().div_ceil(8) * 8, 0);
        }
        let at = b.len();
        for ty in types {
            b.extend_from_slice(&ty.to_le_bytes());
            b.extend_from_slice(&16u32.to_le_bytes());
            b.extend_from_slice(&[0xAB; 16]);
        }
        let r = Record::parse(f, &b, RecordFormat::Mat, &full_request()).unwrap();
        check_fixture(&r);
        // A name the file lacks: the skipped variable may have been it, so its error is given.
        let e = Record::parse(
            f,
            &b,
            RecordFormat::Mat,
            &RecordRequest::new("t", &["nowhere"]),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(f) && e.contains(&format!("malformed MAT-file at byte {at}")),
            "{e}"
        );
    }
}
