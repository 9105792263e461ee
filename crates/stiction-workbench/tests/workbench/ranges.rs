//! Plausibility ranges of the scenario format: every numeric key has one (a value just outside is
//! refused with the key, the range and the reason; the bound itself is accepted), SI values are
//! checked in per-unit and reported in the file's units, the schema carries bounds for every
//! number, table and scenario files are read with a size cap; and the values that used to hang, overflow or fail a run are
//! refused at input.

use std::path::Path;

use stiction_workbench::{parse, schema};

const STEP: &str = "name = \"x\"\nduration = 0.2\n[reference]\namplitude = 0.001\n";
const NAME: &str = "name = \"x\"\nduration = 0.2\n";

/// The default drive (T = 1 ms, TB = 1 s, TM = 0.1 s, duration 0.2 s): `(file with V for the
/// value, key, a value outside, the bound or a value inside)`.
fn cases() -> Vec<(String, &'static str, &'static str, &'static str)> {
    let s = |body: &str| format!("{STEP}[[structure]]\nname = \"s\"\n{body}\n");
    let b = |est: &str, body: &str| {
        s(&format!(
            "kind = \"acceleration-feedback\"\nestimator = \"{est}\"\n{body}"
        ))
    };
    let physical = "[drive]\ninertia = 1e-3\nrated_torque = 1\nrated_speed = 3000\n";
    let rotary = "[units]\nsystem = \"rotary\"\n[drive]\ninertia = 0.01\nrated_torque = 2\nrated_speed = 100\n";
    let linear =
        "[units]\nsystem = \"linear\"\n[drive]\nmass = 2\nrated_force = 100\nrated_speed = 1\n";
    let reference = |body: &str| format!("{NAME}[reference]\n{body}\n");
    let load = |body: &str| format!("{STEP}[load]\n{body}\n");
    vec![
        // [drive], per-unit
        (format!("{STEP}[drive]\ntm = V"), "drive.tm", "1e-6", "1e4"),
        (format!("{STEP}[drive]\ntb = V"), "drive.tb", "2e6", "1e-6"),
        (
            format!("{STEP}[drive]\ntei = V"),
            "drive.tei",
            "1e-9",
            "1e-7",
        ),
        (
            format!("{STEP}[drive]\nsample_time = V"),
            "drive.sample_time",
            "5e-7",
            "1e-6",
        ),
        (
            format!("{STEP}[drive]\ntorque_limit = V"),
            "drive.torque_limit",
            "1e-4",
            "100",
        ),
        (
            format!("{STEP}[drive]\nencoder_resolution = V"),
            "drive.encoder_resolution",
            "5e-324",
            "1e-12",
        ),
        (
            format!("{STEP}[drive]\nencoder_resolution = V"),
            "drive.encoder_resolution",
            "11",
            "0",
        ),
        (
            format!("{STEP}[drive]\nnoise = V"),
            "drive.noise",
            "11",
            "10",
        ),
        (
            format!("{STEP}[drive]\ntm_error = V"),
            "drive.tm_error",
            "100",
            "-0.99",
        ),
        // [drive], the physical-units form of a per-unit file
        (
            format!("{STEP}[drive]\ninertia = V\nrated_torque = 1\nrated_speed = 3000"),
            "drive.inertia",
            "100",
            "1",
        ),
        (
            format!("{STEP}[drive]\ninertia = 1e-3\nrated_torque = V\nrated_speed = 3000"),
            "drive.rated_torque",
            "1e9",
            "1e-2",
        ),
        (
            format!("{STEP}[drive]\ninertia = 1e-3\nrated_torque = 1\nrated_speed = V"),
            "drive.rated_speed",
            "1e-5",
            "3000",
        ),
        (
            format!("{STEP}{physical}peak_torque = V"),
            "drive.peak_torque",
            "200",
            "100",
        ),
        (
            format!("{STEP}{physical}encoder_counts = V"),
            "drive.encoder_counts",
            "2e12",
            "1e12",
        ),
        // [drive], SI: ranges in per-unit, values in N m, N, kg
        (
            format!("{STEP}{rotary}torque_limit = V"),
            "drive.torque_limit",
            "300",
            "200",
        ),
        (
            format!("{STEP}{linear}force_limit = V"),
            "drive.force_limit",
            "1e5",
            "1e4",
        ),
        (
            format!(
                "{STEP}[units]\nsystem = \"linear\"\n[drive]\nmass = V\nrated_force = 100\nrated_speed = 1"
            ),
            "drive.mass",
            "1e7",
            "1e5",
        ),
        (
            format!(
                "{STEP}[units]\nsystem = \"linear\"\n[drive]\nmass = 1e-8\nrated_force = V\nrated_speed = 1"
            ),
            "drive.rated_force",
            "1e-7",
            "1e-6",
        ),
        (
            format!("{STEP}{rotary}noise = V"),
            "drive.noise",
            "11",
            "10",
        ),
        // [friction]
        (
            format!("{STEP}[friction]\nstatic = V\ncoulomb = 0.07"),
            "friction.static",
            "101",
            "100",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"coulomb\"\ncoulomb = V"),
            "friction.coulomb",
            "101",
            "100",
        ),
        (
            format!("{STEP}[friction]\nviscous = V"),
            "friction.viscous",
            "1e98",
            "100",
        ),
        (
            format!("{STEP}{rotary}[friction]\nviscous = V"),
            "friction.viscous",
            "3",
            "2",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"stribeck\"\nstribeck_speed = V"),
            "friction.stribeck_speed",
            "1e-7",
            "10",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"stribeck\"\nexponent = V"),
            "friction.exponent",
            "20",
            "0.1",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"lugre\"\nsigma0 = V"),
            "friction.sigma0",
            "1e300",
            "1e10",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"lugre\"\nsigma1 = V"),
            "friction.sigma1",
            "1e9",
            "1e8",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"lugre\"\nsigma2 = V"),
            "friction.sigma2",
            "101",
            "100",
        ),
        // [cogging]: periods at most 10 TB/T
        (
            format!("{STEP}[cogging]\namplitude = V\nperiods = 36"),
            "cogging.amplitude",
            "101",
            "-100",
        ),
        (
            format!("{STEP}[cogging]\namplitude = 0.01\nperiods = V"),
            "cogging.periods",
            "1e12",
            "1e4",
        ),
        (
            format!("{STEP}[cogging]\namplitude = 0.01\nperiods = V"),
            "cogging.periods",
            "-1",
            "0",
        ),
        (
            format!("{STEP}[cogging]\namplitude = 0.01\nperiods = 36\nphase = V"),
            "cogging.phase",
            "7",
            "-6.28",
        ),
        // [reference] in position mode: values within 100 duration/TB = 20
        (
            reference("shape = \"constant\"\nvalue = V"),
            "reference.value",
            "1e160",
            "20",
        ),
        (
            reference("amplitude = V"),
            "reference.amplitude",
            "-21",
            "-20",
        ),
        (
            reference("amplitude = 0.001\nstart = V"),
            "reference.start",
            "0.3",
            "0.2",
        ),
        (
            reference("shape = \"ramp\"\nslope = V"),
            "reference.slope",
            "101",
            "100",
        ),
        (
            reference("shape = \"sine\"\namplitude = 0.1\nfrequency = V"),
            "reference.frequency",
            "501",
            "500",
        ),
        (
            reference("shape = \"sine\"\namplitude = 0.1\nfrequency = 1\nphase = V"),
            "reference.phase",
            "7",
            "6.28",
        ),
        (
            reference("shape = \"sine\"\namplitude = 0.1\nfrequency = 1\noffset = V"),
            "reference.offset",
            "21",
            "20",
        ),
        (
            reference("shape = \"trapezoid\"\ndistance = V\nmax_speed = 1\nacceleration = 10"),
            "reference.distance",
            "21",
            "20",
        ),
        (
            reference("shape = \"trapezoid\"\ndistance = 1\nmax_speed = V\nacceleration = 10"),
            "reference.max_speed",
            "101",
            "100",
        ),
        (
            reference("shape = \"trapezoid\"\ndistance = 1\nmax_speed = V\nacceleration = 10"),
            "reference.max_speed",
            "1e-10",
            "1e-9",
        ),
        // the torque TM TB acceleration at most 100
        (
            reference("shape = \"trapezoid\"\ndistance = 1\nmax_speed = 1\nacceleration = V"),
            "reference.acceleration",
            "1001",
            "1000",
        ),
        // [reference] in speed mode: speeds at most 100 (a trapezoid is its position profile)
        (
            reference("mode = \"speed\"\nshape = \"constant\"\nvalue = V"),
            "reference.value",
            "101",
            "100",
        ),
        (
            reference("mode = \"speed\"\nshape = \"ramp\"\nslope = V"),
            "reference.slope",
            "501",
            "500",
        ),
        (
            reference(
                "mode = \"speed\"\nshape = \"trapezoid\"\ndistance = 1\nmax_speed = V\nacceleration = 10",
            ),
            "reference.max_speed",
            "101",
            "100",
        ),
        // [load]: torques at most 100, frequencies at most 10 times the Nyquist frequency
        (
            load("shape = \"constant\"\nvalue = V"),
            "load.value",
            "-1e308",
            "-100",
        ),
        (
            load("amplitude = 0.1\nstart = V"),
            "load.start",
            "-0.1",
            "0",
        ),
        (
            load("shape = \"sine\"\namplitude = 0.1\nfrequency = V"),
            "load.frequency",
            "1e9",
            "5000",
        ),
        (
            load("shape = \"trapezoid\"\ndistance = 1\nmax_speed = V\nacceleration = 1e3"),
            "load.max_speed",
            "2e5",
            "1e5",
        ),
        (
            load("shape = \"trapezoid\"\ndistance = 1\nmax_speed = 10\nacceleration = V"),
            "load.acceleration",
            "2e8",
            "1e8",
        ),
        (
            load("shape = \"ramp\"\nslope = V"),
            "load.slope",
            "-501",
            "-500",
        ),
        // [metrics]
        (
            format!("{STEP}[metrics]\nstick_speed = V"),
            "metrics.stick_speed",
            "2",
            "1e-9",
        ),
        // [[structure]]: time constants, ratios, gains relative to the drive
        (b("ideal", "te = V"), "structure[1].te", "1e-8", "1e-7"),
        (b("ideal", "km = V"), "structure[1].km", "101", "100"),
        (
            b("filtered", "torque_noise_budget = V"),
            "structure[1].torque_noise_budget",
            "101",
            "1e-6",
        ),
        (
            b("double-derivative", "torque_noise_budget = V"),
            "structure[1].torque_noise_budget",
            "5e-7",
            "100",
        ),
        (
            s("kind = \"disturbance-observer\"\ntf = V"),
            "structure[1].tf",
            "2e4",
            "1e4",
        ),
        (b("observer", "teo = V"), "structure[1].teo", "1e-8", "1e4"),
        (
            s("kind = \"standard\"\nd2 = V"),
            "structure[1].d2",
            "0.001",
            "10",
        ),
        (
            s("kind = \"standard\"\nd3 = V"),
            "structure[1].d3",
            "11",
            "0.01",
        ),
        (b("ideal", "d4 = V"), "structure[1].d4", "11", "10"),
        (
            s("kind = \"standard\"\nmin_damping = V"),
            "structure[1].min_damping",
            "0.995",
            "0.99",
        ),
        // TI in [1e-4 T^2/TM, 1e8 T^2/TM] = [1e-9, 1e3] s, Kw <= 100 TM/T = 1e4, Ka in
        // [1e-6, 100] TB/T = [1e-3, 1e5]
        (
            s("kind = \"standard\"\nti = V\nkw = 20\nka = 38"),
            "structure[1].ti",
            "1e-300",
            "1e-9",
        ),
        (
            s("kind = \"standard\"\nti = V\nkw = 20\nka = 38"),
            "structure[1].ti",
            "2e3",
            "1e3",
        ),
        (
            s("kind = \"standard\"\nti = 5e-4\nkw = V\nka = 38"),
            "structure[1].kw",
            "1e154",
            "1e4",
        ),
        (
            s("kind = \"standard\"\nti = 5e-4\nkw = 20\nka = V"),
            "structure[1].ka",
            "2e5",
            "1e-3",
        ),
        // as torque gains: kw = 1e4 is 10 times too much with an output gain of 10
        (
            s("kind = \"standard\"\nti = 5e-4\nkw = V\nka = 38\noutput_gain = 10"),
            "structure[1].kw",
            "1e4",
            "1e3",
        ),
        (
            s("kind = \"standard\"\noutput_gain = V"),
            "structure[1].output_gain",
            "1e10",
            "1e9",
        ),
        (
            s("kind = \"standard\"\noutput_limit = V"),
            "structure[1].output_limit",
            "101",
            "1e-3",
        ),
        (
            s("kind = \"standard\"\noutput_limit = V\noutput_gain = 0.01"),
            "structure[1].output_limit",
            "1e5",
            "1e4",
        ),
        (
            s("kind = \"standard\"\n[structure.injected]\nshape = \"constant\"\nvalue = V"),
            "structure[1].injected.value",
            "101",
            "100",
        ),
        (
            s(
                "kind = \"standard\"\n[structure.injected]\nshape = \"sine\"\namplitude = 0.1\nfrequency = V",
            ),
            "structure[1].injected.frequency",
            "501",
            "500",
        ),
        // SI explicit gains: ka in 1/s, within [1e-6, 100]/T
        (
            format!(
                "{STEP}{rotary}[[structure]]\nname = \"s\"\nkind = \"standard\"\nti = 1\nkw = 0.01\nka = V\n"
            ),
            "structure[1].ka",
            "2e5",
            "1e5",
        ),
    ]
}

#[test]
fn every_numeric_key_has_a_range() {
    for (text, key, bad, good) in cases() {
        let src = text.replace('V', bad);
        let e = match parse("f", &src, None) {
            Ok(_) => panic!("{key} = {bad} accepted:\n{src}"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.starts_with(&format!("f: {key} must be in [")),
            "{key} = {bad}: {e}"
        );
        // The value as written (in the messages' number format).
        let got: f64 = e.rsplit("got ").next().unwrap().parse().unwrap();
        assert_eq!(got, bad.parse::<f64>().unwrap(), "{key} = {bad}: {e}");
        let src = text.replace('V', good);
        if let Err(e) = parse("f", &src, None) {
            panic!("{key} = {good} refused: {e}\n{src}");
        }
    }
}

/// The duration and the metrics window: their ranges follow the sampling time and the duration.
#[test]
fn duration_and_window_are_ranged() {
    let e = refused(&STEP.replace("duration = 0.2", "duration = 1e4"));
    assert!(
        e.contains(
            "f: duration must be at most 1e6 samples of drive.sample_time = 0.001 s (their trace \
             is about 160 MB): at this sampling time the longest duration is 1000 s"
        ),
        "{e}"
    );
    assert!(e.ends_with("got 10000 s, 1e7 samples"), "{e}");
    let e = refused(&STEP.replace("duration = 0.2", "duration = 1e-3"));
    assert!(
        e.contains(
            "duration must be at least two samples of drive.sample_time = 0.001 s, i.e. >= \
             0.002 s, got 0.001"
        ),
        "{e}"
    );
    parse(
        "f",
        &STEP.replace("duration = 0.2", "duration = 1000"),
        None,
    )
    .unwrap();
    let e = refused(&format!("{STEP}[metrics]\nwindow_start = 0.2\n"));
    assert!(
        e.contains("metrics.window_start must be >= 0 and < duration (0.2), got 0.2"),
        "{e}"
    );
}

#[test]
fn speed_filter_coefficients_are_ranged() {
    let st = format!(
        "{STEP}[[structure]]\nname = \"s\"\nkind = \"standard\"\nspeed_controller = \"p\"\nkw = 20\nka = 38\n"
    );
    let e = refused(&format!("{st}speed_filter = [101, -100]\n"));
    assert!(
        e.contains("structure[1].speed_filter[0] must be in [-100, 100] (a position filter summing to 1 with coefficients of at most 100), got 101"),
        "{e}"
    );
    parse("f", &format!("{st}speed_filter = [100, -99]\n"), None).unwrap();
}

fn refused(src: &str) -> String {
    match parse("f", src, None) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

/// The values that used to hang the design, run without bound, or end as a failed run,
/// are bad input: each names its key, the range in the file's units and why.
#[test]
fn values_that_used_to_hang_or_overflow_are_refused_at_input() {
    let st = "[[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    let cases = [
        (
            format!("{STEP}[drive]\ntei = 1e-9\n"),
            "f: drive.tei must be in [1e-7, 1] s (a current loop faster than 0.1 us or slower \
             than 1 s is not a servo drive), got 1e-9",
        ),
        (
            format!("{STEP}[drive]\ntb = 1e150\n"),
            "drive.tb must be in [1e-6, 1e6] s",
        ),
        (
            format!("{STEP}[drive]\ntb = 1e-300\n"),
            "drive.tb must be in [1e-6, 1e6] s",
        ),
        (
            format!("{STEP}{st}ti = 1e-300\nkw = 20\nka = 38\n"),
            "structure[1].ti must be in [1e-9, 1000] s",
        ),
        (
            format!("{STEP}{st}ti = 5e-4\nkw = 1e154\nka = 38\n"),
            "structure[1].kw must be in [0, 10000]",
        ),
        (
            format!("{STEP}[drive]\nencoder_resolution = 5e-324\n"),
            "drive.encoder_resolution must be in [1e-12, 10] p.u. position",
        ),
        (
            format!("{STEP}[friction]\nviscous = 1e98\n"),
            "friction.viscous must be in [0, 100]",
        ),
        (
            format!("{STEP}[load]\nshape = \"constant\"\nvalue = -1e308\n"),
            "load.value must be in [-100, 100] p.u. torque",
        ),
        (
            format!("{STEP}[cogging]\namplitude = 0.02\nperiods = 1e12\n"),
            "cogging.periods must be in [0, 10000] per p.u. position (at rated speed the \
             cogging frequency periods/TB must be at most 10 times the sampling rate 1/T)",
        ),
        (
            format!("{STEP}[load]\nshape = \"sine\"\namplitude = 0.1\nfrequency = 1e9\n"),
            "load.frequency must be in [0, 5000] Hz",
        ),
        (
            format!("{STEP}[friction]\nmodel = \"lugre\"\nsigma0 = 1e300\nsigma1 = 0.0\n"),
            "friction.sigma0 must be in [1, 1e10]",
        ),
        // The overflowing ISE of a constant reference 1e160 (with a torque limit).
        (
            format!(
                "{NAME}[drive]\ntorque_limit = 1\n[reference]\nshape = \"constant\"\nvalue = 1e160\n"
            ),
            "reference.value must be in [-20, 20] p.u. position",
        ),
    ];
    for (src, want) in cases {
        let e = refused(&src);
        assert!(e.contains(want), "{src}\n-> {e}\nwant: {want}");
        assert!(e.len() < 400, "compact: {e}");
    }
}

/// SI values are checked in per-unit: the range follows the bases, and the message gives it in
/// the file's unit with the value as written.
#[test]
fn si_values_are_ranged_in_per_unit_and_reported_in_the_files_units() {
    let rotary = format!(
        "{STEP}[units]\nsystem = \"rotary\"\nspeed = \"rpm\"\n[drive]\ninertia = 0.01\nrated_torque = 2.5\nrated_speed = 3000\n"
    );
    let e = refused(&format!(
        "{rotary}[friction]\ncoulomb = 300\nstatic = 300\n"
    ));
    assert!(
        e.contains(
            "friction.static must be in [0, 250] N m (at most 100 times the rated torque), got 300"
        ),
        "{e}"
    );
    let e = refused(&format!(
        "{rotary}[friction]\nmodel = \"stribeck\"\nstribeck_speed = 1e-3\n"
    ));
    assert!(
        e.contains("friction.stribeck_speed must be in [0.003, 30000] rpm"),
        "{e}"
    );
    // The inertia sets TM = J wn / Mn: its range is TM's over wn / Mn.
    let e = refused(&format!(
        "{STEP}[units]\nsystem = \"rotary\"\n[drive]\ninertia = 1e9\nrated_torque = 1\nrated_speed = 100\n"
    ));
    assert!(
        e.contains(
            "drive.inertia must be in [1e-7, 100] kg m^2 (it sets TM = J wn / Mn, 1e11 s here;"
        ),
        "{e}"
    );
    let e = refused(&format!(
        "{STEP}[units]\nsystem = \"linear\"\n[drive]\nmass = 1\nrated_force = 10\nrated_speed = 1e-7\n"
    ));
    assert!(
        e.contains("drive.rated_speed must be in [1e-6, 1e6] m/s (it sets TB = one position unit over the rated speed, 1e7 s here;"),
        "{e}"
    );
}

#[test]
fn table_values_and_times_are_ranged_and_files_are_capped() {
    let dir = tempfile::tempdir().unwrap();
    let table = |name: &str, rows: &str| {
        std::fs::write(dir.path().join(name), rows).unwrap();
    };
    let with = |signal: &str, file: &str| {
        format!("{NAME}[reference]\n{signal}shape = \"table\"\nfile = \"{file}\"\n")
    };
    let parse_in = |src: &str| parse("f", src, Some(dir.path())).map_err(|e| e.to_string());
    table("ok.csv", "time,value\n0,0\n0.1,20\n");
    parse_in(&with("", "ok.csv")).unwrap();
    table("far.csv", "time,value\n0,0\n0.1,21\n");
    let e = parse_in(&with("", "far.csv")).unwrap_err();
    assert!(
        e.contains("reference.file (far.csv row 2): value must be in [-20, 20] p.u. position"),
        "{e}"
    );
    table("late.csv", "0,0\n2e6,1\n");
    let e = parse_in(&with("", "late.csv")).unwrap_err();
    assert!(
        e.contains("reference.file (late.csv row 2): time must be in [0, 1e6] s"),
        "{e}"
    );
    // A speed table in an SI file: the rows as written (rpm), ranged in per-unit.
    table("rpm.csv", "0,0\n0.1,400000\n");
    let e = parse_in(&format!(
        "{NAME}[units]\nsystem = \"rotary\"\nspeed = \"rpm\"\n[drive]\ninertia = 0.01\nrated_torque = 1\nrated_speed = 3000\n\
         [reference]\nmode = \"speed\"\nshape = \"table\"\nfile = \"rpm.csv\"\n"
    ))
    .unwrap_err();
    assert!(
        e.contains("value must be in [-3e5, 3e5] rpm (at most 100 times the rated speed), got 4e5"),
        "{e}"
    );
    // At most 1e6 rows.
    let rows: String = (0..=1_000_000).map(|i| format!("{i},0\n")).collect();
    table("long.csv", &rows);
    let e = parse_in(&with("", "long.csv")).unwrap_err();
    assert!(e.contains("has more than 1000000 rows"), "{e}");
    // A device that never ends is read up to the cap only.
    if Path::new("/dev/zero").exists() {
        let t = std::time::Instant::now();
        let e = parse_in(&with("", "/dev/zero")).unwrap_err();
        assert!(e.contains("larger than 16 MiB"), "{e}");
        assert!(t.elapsed().as_secs() < 10);
        let e = stiction_workbench::load(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("larger than 16 MiB"), "{e}");
    }
}

/// Every number of the schema has a minimum and a maximum, and the reproducers fail it too (an
/// editor flags them while typing).
#[test]
fn the_schema_bounds_every_number() {
    let s = schema();
    let mut numbers = 0;
    fn walk(v: &serde_json::Value, path: &str, numbers: &mut usize) {
        match v {
            serde_json::Value::Object(o) => {
                let is_number = match o.get("type") {
                    Some(serde_json::Value::String(t)) => t == "number",
                    Some(serde_json::Value::Array(a)) => a.iter().any(|t| t == "number"),
                    _ => false,
                };
                if is_number {
                    *numbers += 1;
                    assert!(
                        o.get("minimum").is_some_and(|m| m.is_number())
                            && o.get("maximum").is_some_and(|m| m.is_number()),
                        "{path}: {v}"
                    );
                }
                for (k, x) in o {
                    walk(x, &format!("{path}/{k}"), numbers);
                }
            }
            serde_json::Value::Array(a) => {
                for x in a {
                    walk(x, path, numbers);
                }
            }
            _ => {}
        }
    }
    walk(&s, "", &mut numbers);
    assert!(numbers >= 50, "{numbers} numeric keys");
    let validator = jsonschema::validator_for(&s).unwrap();
    let json = |src: &str| -> serde_json::Value {
        let v: toml::Value = toml::from_str(src).unwrap();
        serde_json::to_value(v).unwrap()
    };
    assert!(validator.is_valid(&json(STEP)));
    let st = "[[structure]]\nname = \"A\"\nkind = \"standard\"\n";
    for bad in [
        format!("{STEP}[drive]\ntei = 1e-9\n"),
        format!("{STEP}[drive]\ntb = 1e150\n"),
        format!("{STEP}[drive]\ntb = 1e-300\n"),
        format!("{STEP}[drive]\nencoder_resolution = 5e-324\n"),
        format!("{STEP}[friction]\nviscous = 1e98\n"),
        format!("{STEP}[load]\nshape = \"constant\"\nvalue = -1e308\n"),
        format!("{STEP}{st}ti = 1e-300\nkw = 20\nka = 38\n"),
        format!("{STEP}{st}ti = 5e-4\nkw = 1e154\nka = 38\n"),
        format!("{STEP}[load]\nshape = \"sine\"\namplitude = 0.1\nfrequency = 1e9\n"),
        format!("{STEP}[cogging]\namplitude = 0.02\nperiods = 1e14\n"),
        format!("{STEP}{st}speed_filter = [1e3, -999]\n"),
        format!(
            "name = \"{}\"\nduration = 0.2\n[reference]\namplitude = 0.001\n",
            "n".repeat(65)
        ),
    ] {
        assert!(!validator.is_valid(&json(&bad)), "schema accepts:\n{bad}");
    }
    // 0 is an ideal encoder.
    assert!(validator.is_valid(&json(&format!("{STEP}[drive]\nencoder_resolution = 0\n"))));
}

/// The README's range columns are the code's ranges (they cannot drift apart).
#[test]
fn the_readme_tables_give_the_codes_ranges() {
    use stiction_workbench::ranges::{self, Range};
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap();
    // The README's number style: plain in [0.01, 1000), exponent form otherwise.
    let n = |x: f64| {
        if x == 0.0 || (0.01..1000.0).contains(&x.abs()) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    };
    let cases: [(&str, Range); 20] = [
        ("`tm`", ranges::TM),
        ("`tb`", ranges::TB),
        ("`tei`", ranges::TEI),
        ("`sample_time`", ranges::SAMPLE_TIME),
        ("`torque_limit`", ranges::TORQUE_LIMIT),
        ("`noise`", ranges::NOISE),
        ("`tm_error`", ranges::TM_ERROR),
        ("`rated_torque` / `rated_force`", ranges::RATED_TORQUE),
        ("`encoder_counts`", ranges::ENCODER_COUNTS),
        ("`static`", ranges::FRICTION_TORQUE),
        ("`coulomb`", ranges::FRICTION_TORQUE),
        ("`viscous`", ranges::VISCOUS),
        ("`stribeck_speed`", ranges::STRIBECK_SPEED),
        ("`exponent`", ranges::EXPONENT),
        ("`sigma0`", ranges::SIGMA0),
        ("`sigma1`", ranges::SIGMA1),
        ("`sigma2`", ranges::VISCOUS),
        ("`te`", ranges::TIME_CONSTANT),
        ("`km`", ranges::KM),
        ("`min_damping`", ranges::MIN_DAMPING),
    ];
    for (key, r) in cases {
        let want = format!("`[{}, {}]`", n(r.lo), n(r.hi));
        let rows: Vec<&str> = readme
            .lines()
            .filter(|l| l.starts_with(&format!("| {key} |")))
            .collect();
        assert!(!rows.is_empty(), "{key}: no README row");
        for row in rows {
            assert!(row.contains(&want), "{key}: {want} not in {row}");
        }
    }
    for (key, r) in [
        ("`d2`, `d3`, `d4`", ranges::DAMPING_RATIO),
        ("`tf`", ranges::TIME_CONSTANT),
        ("`teo`", ranges::TIME_CONSTANT),
        ("`encoder_resolution`", ranges::ENCODER_QUANTUM),
        ("`output_gain`", ranges::OUTPUT_GAIN),
        ("`torque_noise_budget`", ranges::TORQUE_NOISE_BUDGET),
    ] {
        let want = format!("`[{}, {}]`", n(r.lo), n(r.hi));
        assert!(
            readme
                .lines()
                .any(|l| l.starts_with(&format!("| {key} |")) && l.contains(&want)),
            "{key}: {want}"
        );
    }
}
