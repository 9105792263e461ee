//! The reproducers of "every input answers in bounded time" through the scenario format: each
//! file is parsed, designed and run (every structure) under a wall-clock guard. An input the
//! format refuses (an `Err` from `parse`) also answers; what must not happen is a hang, and a run
//! of a stiff but accepted drive must not fail.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use stiction_workbench::{Failure, parse, run_all};

/// Parses and runs `src`; `None` when the file is refused at input.
fn outcome(label: &str, src: String, limit: Duration) -> Option<Result<(), Failure>> {
    let (tx, rx) = mpsc::channel();
    let label_owned = label.to_string();
    let start = Instant::now();
    std::thread::spawn(move || {
        let r = match parse(&label_owned, &src, None) {
            Err(e) => {
                eprintln!("{label_owned}: refused at input: {e}");
                None
            }
            Ok(sc) => Some(run_all(vec![sc]).map(|_| ())),
        };
        let _ = tx.send(r);
    });
    match rx.recv_timeout(limit) {
        Ok(r) => {
            eprintln!(
                "{label}: {:?} in {:?}",
                r.as_ref().map(|r| r.as_ref().map_err(|e| e.to_string())),
                start.elapsed()
            );
            r
        }
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{label}: no answer within {limit:?}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{label}: panicked"),
    }
}

fn drive(tm: f64, tb: f64, tei: f64, t: f64) -> String {
    format!("[drive]\ntm = {tm:e}\ntb = {tb:e}\ntei = {tei:e}\nsample_time = {t:e}\n")
}

const STRIBECK: &str = "[friction]\nmodel = \"stribeck\"\n";

#[test]
fn tiny_tei_with_stribeck_runs_in_bounded_time() {
    // The explicit slip steps shrank to about Tei: 28 s for 0.2 s simulated at 5e-10.
    for tei in [5e-10, 1e-9] {
        let src = format!(
            "name = \"tei {tei:e}\"\nduration = 0.2\n{}{STRIBECK}[reference]\namplitude = 0.01\n",
            drive(0.1, 1.0, tei, 1e-3)
        );
        if let Some(r) = outcome(&format!("tei = {tei:e}"), src, Duration::from_secs(10)) {
            // Every structure either designs and runs, or is refused as an impossible design.
            assert!(!matches!(r, Err(Failure::Run(_))), "tei = {tei:e}: {r:?}");
        }
    }
}

#[test]
fn overflowing_design_inputs_answer() {
    let explicit = |kw: &str, ti: &str| {
        format!(
            "name = \"gains\"\nduration = 0.05\n[friction]\nmodel = \"none\"\n[reference]\n\
             amplitude = 0.01\n[[structure]]\nname = \"own\"\nkind = \"standard\"\nka = 20\n\
             kw = {kw}\nti = {ti}\n"
        )
    };
    for (label, src) in [
        ("kw = 1e154", explicit("1e154", "0.01")),
        ("ti = 1e-300", explicit("1", "1e-300")),
        (
            "tb = 1e150",
            format!(
                "name = \"tb\"\nduration = 0.05\n{}[reference]\namplitude = 0.01\n",
                drive(0.1, 1e150, 5e-4, 1e-3)
            ),
        ),
        (
            "tb = 1e-300",
            format!(
                "name = \"tb\"\nduration = 0.05\n{}[reference]\namplitude = 0.01\n",
                drive(0.1, 1e-300, 5e-4, 1e-3)
            ),
        ),
    ] {
        if let Some(r) = outcome(label, src, Duration::from_secs(10)) {
            // An impossible design is bad input (exit 2), never a hang.
            assert!(matches!(r, Err(Failure::Input(_))), "{label}: {r:?}");
        }
    }
}

#[test]
fn work_without_bound_ends_in_a_bounded_time() {
    // Cogging far finer than any encoder, a load sine far above the sampling: the work budget
    // stops them (or the format refuses them) in bounded time.
    let base = |extra: &str| {
        format!("name = \"fast\"\nduration = 0.5\n{STRIBECK}[reference]\namplitude = 0.01\n{extra}")
    };
    for (label, src) in [
        (
            "cogging periods = 1e12",
            base("[cogging]\namplitude = 0.01\nperiods = 1e12\n"),
        ),
        (
            "load sine at 1e9 Hz",
            base("[load]\nshape = \"sine\"\namplitude = 0.05\nfrequency = 1e9\n"),
        ),
    ] {
        let _ = outcome(label, src, Duration::from_secs(20));
    }
}
