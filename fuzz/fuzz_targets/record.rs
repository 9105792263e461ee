//! The lab-record loaders on arbitrary bytes: MAT-file and CSV. Never a panic; every input
//! either becomes a checked record or an error naming the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stiction_workbench::record::{Record, RecordFormat, RecordRequest};

fuzz_target!(|data: &[u8]| {
    let req = RecordRequest {
        optional: &["control", "counts", "injected"],
        scalars: &["force_gain"],
        ..RecordRequest::new("t", &["position"])
    };
    for format in [RecordFormat::Mat, RecordFormat::Csv] {
        if let Err(e) = Record::parse("fuzz", data, format, &req) {
            assert!(e.to_string().starts_with("fuzz"));
        }
    }
});
