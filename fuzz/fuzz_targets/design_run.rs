//! Parse, design every structure and run a short simulation: never a panic, never a hang, and
//! nothing non-finite in a result. The run is cut to at most 200 samples so that one input stays
//! short; the work bound of long runs is the engine's own (tested in the crates).
#![no_main]

use libfuzzer_sys::fuzz_target;
use stiction_workbench::{Format, parse_as};

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    // Table files are not read here (no base folder): inputs are self-contained.
    let Ok(mut sc) = parse_as(Format::Toml, "fuzz", src, None) else {
        return;
    };
    let t = sc.engine.sample_time;
    if sc.duration > 200.0 * t {
        sc.duration = 200.0 * t;
        sc.window_start = sc.window_start.min(0.5 * sc.duration);
        if sc.validate().is_err() {
            return;
        }
    }
    for i in 0..sc.structures.len() {
        let Ok(design) = sc.design(i) else {
            continue;
        };
        if let Ok(run) = sc.run_design(i, design) {
            let m = sc.metrics(&run.trace);
            for (name, v) in m.fields() {
                if let Some(v) = v {
                    assert!(v.is_finite(), "{name} = {v}");
                }
            }
        }
    }
});
