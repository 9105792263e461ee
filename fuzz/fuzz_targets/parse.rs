//! The scenario parser on arbitrary text: TOML and JSON. Never a panic; every input either
//! becomes a validated scenario or an error message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stiction_workbench::{Format, parse_as};

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    for format in [Format::Toml, Format::Json] {
        if let Err(e) = parse_as(format, "fuzz", src, None) {
            // A message names what is wrong: never empty.
            assert!(!e.to_string().is_empty());
        }
    }
});
