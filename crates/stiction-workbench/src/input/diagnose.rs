//! Deserialization errors in the file's own terms: the key path of the offending value
//! (`drive.sample_time`, `structure[2].name`), what the key takes (a number in s, true or false,
//! a string in quotes) and what the file gave, instead of serde's
//! `invalid type: string "2ms", expected f64` or the TOML parser's `invalid float, expected
//! nothing`.
//!
//! serde's messages carry no key, only a position; the key is found again from the position in
//! the source (TOML: the parser's spans; JSON: a small tolerant scan), so the raw types keep
//! plain serde derives.

use toml::de::{DeTable, DeValue};

use super::{nearest, si_system};
use crate::message::num;
use crate::units::Units;

/// Which file a message is about: a scenario (or drive model), whose keys have known units, or
/// another file (an experiment), whose messages give the type only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Doc {
    Scenario,
    Other,
}

/// One step of a key path.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// A key path as every message writes it: `structure[2].friction_feedforward.level` (array
/// elements counted from 1, as structures are).
fn path_text(p: &[Seg]) -> String {
    let mut s = String::new();
    for seg in p {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{}]", i + 1)),
        }
    }
    s
}

/// A key or a value of the source: its path, its byte span `start..end`, and what it is.
#[derive(Debug)]
struct Entry {
    path: Vec<Seg>,
    start: usize,
    end: usize,
    /// The span is the key's, not the value's.
    key: bool,
    /// The value is a table or an array.
    container: bool,
    /// The text of a string value.
    text: Option<String>,
}

impl Entry {
    fn contains(&self, i: usize) -> bool {
        self.start <= i && i < self.end
    }
}

/// How deep the scans below follow nested tables and arrays (a scenario nests three levels; a
/// deeper file must not exhaust the stack).
const MAX_DEPTH: usize = 32;

fn toml_entries(src: &str) -> Vec<Entry> {
    fn table(t: &DeTable<'_>, path: &[Seg], out: &mut Vec<Entry>) {
        if path.len() > MAX_DEPTH {
            return;
        }
        for (k, v) in t.iter() {
            let mut p = path.to_vec();
            p.push(Seg::Key(k.get_ref().to_string()));
            let ks = k.span();
            out.push(Entry {
                path: p.clone(),
                start: ks.start,
                end: ks.end,
                key: true,
                container: false,
                text: None,
            });
            value(v.get_ref(), v.span(), p, out);
        }
    }
    fn value(v: &DeValue<'_>, span: std::ops::Range<usize>, path: Vec<Seg>, out: &mut Vec<Entry>) {
        let container = matches!(v, DeValue::Table(_) | DeValue::Array(_));
        out.push(Entry {
            path: path.clone(),
            start: span.start,
            end: span.end,
            key: false,
            container,
            text: match v {
                DeValue::String(s) => Some(s.to_string()),
                _ => None,
            },
        });
        match v {
            DeValue::Table(t) => table(t, &path, out),
            DeValue::Array(_) if path.len() > MAX_DEPTH => {}
            DeValue::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    let mut p = path.clone();
                    p.push(Seg::Index(i));
                    value(x.get_ref(), x.span(), p, out);
                }
            }
            _ => {}
        }
    }
    // Recoverable: a malformed value (`0.1.2`) stays in the tree with its span.
    let (doc, _) = DeTable::parse_recoverable(src);
    let mut out = Vec::new();
    table(doc.get_ref(), &[], &mut out);
    out
}

/// A tolerant scan of JSON text that records every key and value with its span, as far as the
/// text is well formed.
struct JsonScan<'a> {
    s: &'a [u8],
    i: usize,
    out: Vec<Entry>,
}

impl JsonScan<'_> {
    fn ws(&mut self) {
        while self.s.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    /// A string starting at `self.i` (a `"`): its text, the scan moved past it.
    fn string(&mut self) -> Option<String> {
        let mut text = Vec::new();
        self.i += 1;
        loop {
            match *self.s.get(self.i)? {
                b'"' => {
                    self.i += 1;
                    return Some(String::from_utf8_lossy(&text).into_owned());
                }
                b'\\' => {
                    text.push(*self.s.get(self.i + 1)?);
                    self.i += 2;
                }
                c => {
                    text.push(c);
                    self.i += 1;
                }
            }
        }
    }

    fn push(&mut self, path: &[Seg], start: usize, key: bool, container: bool) -> usize {
        self.out.push(Entry {
            path: path.to_vec(),
            start,
            end: usize::MAX,
            key,
            container,
            text: None,
        });
        self.out.len() - 1
    }

    /// One value at `path`; `None` where the text stops being JSON (the entries open there keep
    /// an open end).
    fn value(&mut self, path: &[Seg]) -> Option<()> {
        if path.len() > MAX_DEPTH {
            return None;
        }
        self.ws();
        let start = self.i;
        match *self.s.get(self.i)? {
            open @ (b'{' | b'[') => {
                let e = self.push(path, start, false, true);
                self.i += 1;
                let close = if open == b'{' { b'}' } else { b']' };
                let mut n = 0;
                loop {
                    self.ws();
                    if *self.s.get(self.i)? == close {
                        self.i += 1;
                        break;
                    }
                    let mut p = path.to_vec();
                    if open == b'{' {
                        if *self.s.get(self.i)? != b'"' {
                            return None;
                        }
                        let ks = self.i;
                        let k = self.string()?;
                        p.push(Seg::Key(k));
                        let ke = self.push(&p, ks, true, false);
                        self.out[ke].end = self.i;
                        self.ws();
                        if *self.s.get(self.i)? != b':' {
                            return None;
                        }
                        self.i += 1;
                    } else {
                        p.push(Seg::Index(n));
                    }
                    self.value(&p)?;
                    n += 1;
                    self.ws();
                    match *self.s.get(self.i)? {
                        b',' => self.i += 1,
                        c if c == close => {
                            self.i += 1;
                            break;
                        }
                        _ => return None,
                    }
                }
                self.out[e].end = self.i;
            }
            b'"' => {
                let e = self.push(path, start, false, false);
                let text = self.string();
                self.out[e].end = self.i;
                self.out[e].text = Some(text?);
            }
            _ => {
                // A number or a literal: everything up to the next delimiter.
                let e = self.push(path, start, false, false);
                while self
                    .s
                    .get(self.i)
                    .is_some_and(|c| !b",:]}[{\" \t\r\n".contains(c))
                {
                    self.i += 1;
                }
                self.out[e].end = self.i;
                if self.i == start {
                    return None;
                }
            }
        }
        Some(())
    }
}

fn json_entries(src: &str) -> Vec<Entry> {
    let mut scan = JsonScan {
        s: src.as_bytes(),
        i: 0,
        out: Vec::new(),
    };
    scan.value(&[]);
    scan.out
}

/// The smallest entry among `candidates`.
fn smallest<'a>(candidates: impl Iterator<Item = &'a Entry>) -> Option<&'a Entry> {
    candidates.min_by_key(|e| e.end.saturating_sub(e.start))
}

/// What the file says about its units: the names used in a key's unit.
struct Ctx {
    units: Units,
    speed_mode: bool,
    doc: Doc,
}

fn ctx(entries: &[Entry], doc: Doc) -> Ctx {
    let text = |path: &str| {
        entries
            .iter()
            .find(|e| !e.key && path_text(&e.path) == path)
            .and_then(|e| e.text.clone())
    };
    let system = text("units.system");
    let units = match system.as_deref() {
        Some(s @ ("rotary" | "linear")) => si_system(
            "units",
            s == "linear",
            text("units.position").as_deref(),
            text("units.speed").as_deref(),
        )
        .map(|system| Units {
            system,
            speed_base: 1.0,
            torque_base: 1.0,
        })
        .unwrap_or_default(),
        _ => Units::PER_UNIT,
    };
    Ctx {
        units,
        speed_mode: text("reference.mode").as_deref() == Some("speed"),
        doc,
    }
}

/// The unit of a numeric key.
enum Unit {
    /// `in s`, `in N m`.
    In(String),
    /// A word on what the number is (`a relative error: 0.2 = 20 %`).
    Note(&'static str),
    /// A plain number.
    Plain,
}

impl Unit {
    fn text(&self) -> String {
        match self {
            Unit::In(u) => format!(" in {u}"),
            Unit::Note(n) => format!(" ({n})"),
            Unit::Plain => " (no unit)".into(),
        }
    }
}

/// The unit of the numeric key at `path` in a scenario file (`None`: not a numeric key this
/// table knows).
fn unit(path: &[Seg], c: &Ctx) -> Option<Unit> {
    if c.doc != Doc::Scenario {
        return None;
    }
    let keys: Vec<&str> = path
        .iter()
        .filter_map(|s| match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        })
        .collect();
    let (&last, parents) = keys.split_last()?;
    let parent = parents.last().copied().unwrap_or("");
    let group = keys.first().copied().unwrap_or("");
    let u = &c.units;
    let pu = u.is_per_unit();
    let si = |per_unit: &str, unit: String| Unit::In(if pu { per_unit.to_string() } else { unit });
    let torque = || si("p.u. torque (1 = the rated torque)", u.torque_unit().into());
    let speed = || si("p.u. speed (1 = the rated speed)", u.speed_unit().into());
    let position = || si("p.u. position", u.position_unit().into());
    let per_speed = || {
        si(
            "p.u. torque per p.u. speed",
            format!("{} per {}", u.torque_unit(), u.speed_unit()),
        )
    };
    let seconds = || Unit::In("s".into());
    let signal = |of_position: bool| -> String {
        if pu {
            return "p.u.".into();
        }
        if of_position {
            u.position_unit().into()
        } else if group == "load" || parent == "load" {
            u.torque_unit().into()
        } else {
            u.speed_unit().into()
        }
    };
    Some(match (parent, last) {
        ("", "duration") => seconds(),
        ("drive", "tm" | "tb" | "tei" | "sample_time") => seconds(),
        ("drive", "torque_limit") => torque(),
        ("drive", "force_limit" | "rated_force") => Unit::In("N".into()),
        ("drive", "encoder_resolution" | "noise") => position(),
        ("drive", "seed") => Unit::Plain,
        ("drive", "tm_error") => Unit::Note("a relative error: 0.2 = 20 %"),
        ("drive", "inertia") => Unit::In("kg m^2".into()),
        ("drive", "mass") => Unit::In("kg".into()),
        ("drive", "rated_torque" | "peak_torque") => Unit::In("N m".into()),
        ("drive", "rated_speed") if pu => Unit::In("rpm".into()),
        ("drive", "rated_speed") => Unit::In(u.speed_unit().into()),
        ("drive", "encoder_counts") => Unit::In("counts per revolution".into()),
        ("friction" | "friction_feedforward" | "lugre_observer" | "hunting", "static")
        | ("friction" | "friction_feedforward" | "lugre_observer" | "hunting", "coulomb")
        | ("hunting", "max_amplitude")
        | ("dither", "amplitude")
        | ("cogging", "amplitude") => torque(),
        (
            "friction" | "friction_feedforward" | "lugre_observer",
            "viscous" | "sigma1" | "sigma2",
        ) => per_speed(),
        ("friction" | "lugre_observer", "sigma0") => si(
            "p.u. torque per p.u. position",
            format!("{} per ({} s)", u.torque_unit(), u.speed_unit()),
        ),
        ("friction" | "friction_feedforward" | "lugre_observer", "stribeck_speed")
        | ("friction_feedforward", "zero_speed_band")
        | ("hunting", "rest_speed")
        | ("metrics", "stick_speed") => speed(),
        (_, "exponent") => Unit::Note("the Stribeck curve's exponent"),
        (_, "level") => Unit::Note("times the plant's friction, 1 = as modelled"),
        ("hunting", "band" | "zone") => position(),
        ("hunting", "max_pulse_samples") => Unit::In("samples".into()),
        ("hunting", "rest_time") | ("metrics", "window_start") => seconds(),
        ("reference_feedforward", "speed" | "acceleration") => {
            Unit::Note("a feedforward gain, 1 = the full reference")
        }
        ("cogging", "periods") => si(
            "periods per p.u. position",
            format!("periods per {}", u.position_unit()),
        ),
        (_, "phase") => Unit::In("rad".into()),
        (_, "frequency") => Unit::In("Hz".into()),
        ("structure", "te" | "tf" | "teo") => seconds(),
        ("structure", "km" | "d2" | "d3" | "d4" | "min_damping") => Unit::Plain,
        ("structure", "ti") if pu => seconds(),
        ("structure", "ti") => Unit::Note("1/TI in controller units per speed unit per s"),
        ("structure", "kw") => si(
            "p.u. torque per p.u. speed",
            format!("controller units per {}", u.speed_unit()),
        ),
        ("structure", "ka") => si("p.u. speed per p.u. position", "1/s".into()),
        ("structure", "torque_noise_budget") => {
            si("p.u. torque rms", format!("{} rms", u.torque_unit()))
        }
        ("structure", "output_gain") => Unit::In(format!(
            "{} per controller unit",
            if pu { "p.u. torque" } else { u.torque_unit() }
        )),
        ("structure", "output_limit") => Unit::In("controller units".into()),
        ("injected", "value" | "amplitude" | "offset") => Unit::In("controller units".into()),
        ("injected", "slope") => Unit::In("controller units/s".into()),
        ("reference" | "load" | "injected", "start") => seconds(),
        ("reference" | "load", "value" | "amplitude" | "offset") => {
            let of_position = group == "reference" && !c.speed_mode;
            Unit::In(signal(of_position))
        }
        ("reference" | "load", "slope") => {
            let of_position = group == "reference" && !c.speed_mode;
            Unit::In(format!("{}/s", signal(of_position)))
        }
        ("reference" | "load" | "injected", "distance") => Unit::In(signal(true)),
        ("reference" | "load" | "injected", "max_speed") => Unit::In(format!("{}/s", signal(true))),
        ("reference" | "load" | "injected", "acceleration") => {
            Unit::In(format!("{}/s^2", signal(true)))
        }
        _ => return None,
    })
}

/// serde's `expected ...` in words, with the key's unit for a number.
fn expected_text(expected: &str, unit: Option<&Unit>) -> String {
    let u = unit.map(Unit::text).unwrap_or_default();
    match expected {
        "f64" | "f32" => format!("a number{u}"),
        "u64" | "u32" | "u16" | "u8" | "usize" => format!("a whole number >= 0{u}"),
        "i64" | "i32" | "i16" | "i8" | "isize" => format!("a whole number{u}"),
        "a boolean" => "true or false".into(),
        "a string" => "a string in quotes".into(),
        "a sequence" => "a list [...]".into(),
        s if s.starts_with("struct ") || s == "a map" => "a table".into(),
        other => other.into(),
    }
}

/// serde's description of what the file gave (`string "2ms"`, ``integer `1` ``) in words.
fn got_text(got: &str) -> String {
    let inner = |s: &str| s.trim_matches('`').to_string();
    if let Some(s) = got.strip_prefix("string ") {
        format!("the string {s}")
    } else if let Some(s) = got.strip_prefix("integer ") {
        format!("the integer {}", inner(s))
    } else if let Some(s) = got.strip_prefix("floating point ") {
        format!("the number {}", inner(s))
    } else if let Some(s) = got.strip_prefix("boolean ") {
        inner(s)
    } else {
        match got {
            "sequence" => "a list".into(),
            "map" => "a table".into(),
            other => other.into(),
        }
    }
}

/// Units a number may be written with by mistake, and their factor to seconds.
const TIME_SUFFIXES: [(&str, f64); 6] = [
    ("s", 1.0),
    ("ms", 1e-3),
    ("us", 1e-6),
    ("µs", 1e-6),
    ("ns", 1e-9),
    ("min", 60.0),
];

/// For a number written with its unit or in quotes (`"2ms"`, `"0.5"`), how to write it.
fn quantity_hint(text: &str, unit: Option<&Unit>) -> String {
    let t = text.trim();
    let split = (0..=t.len())
        .rev()
        .filter(|&i| t.is_char_boundary(i))
        .find(|&i| t[..i].trim().parse::<f64>().is_ok_and(f64::is_finite));
    let Some(i) = split else {
        return String::new();
    };
    let v: f64 = t[..i].trim().parse().unwrap_or_default();
    let suffix = t[i..].trim();
    if suffix.is_empty() {
        return format!("; write the number without quotes: {}", t[..i].trim());
    }
    // Only a unit after the number (`ms`, `N m`, `rad/s`), not any text.
    if !suffix.starts_with(char::is_alphabetic)
        || !suffix
            .chars()
            .all(|c| c.is_alphanumeric() || " /^".contains(c))
    {
        return String::new();
    }
    match unit {
        Some(Unit::In(u)) if u == "s" => TIME_SUFFIXES
            .iter()
            .find(|(s, _)| *s == suffix)
            .map(|(_, f)| format!("; write {} for {t}", num(v * f)))
            .unwrap_or_else(|| "; write the number of seconds, without a unit".into()),
        Some(Unit::In(u)) if u == suffix => format!("; write {} (the unit {u} is implied)", num(v)),
        _ => "; write the number alone, without a unit".into(),
    }
}

/// Why a TOML number (`raw`) does not parse, from the parser's message.
fn number_syntax(msg: &str, raw: &str) -> Option<&'static str> {
    let points = raw.matches('.').count();
    let point_after_exponent = raw.find(['e', 'E']).is_some_and(|i| raw[i..].contains('.'));
    let foreign = raw
        .chars()
        .any(|c| !(c.is_ascii_digit() || "+-.eE_".contains(c)));
    Some(match msg.split(", expected").next().unwrap_or(msg) {
        "invalid float" if foreign || (points < 2 && !point_after_exponent) => {
            "a number holds only digits, one decimal point, an exponent and signs"
        }
        "invalid float" => "a number has one decimal point at most, and none after its exponent",
        "invalid exponent" => "the exponent after `e` needs digits (1e-3, 2e4)",
        "invalid mantissa" => "TOML needs a digit before the decimal point (0.5, not .5)",
        "invalid fraction" => "TOML needs a digit after the decimal point (5.0, not 5.)",
        "unexpected leading zero" => "TOML numbers have no leading zero (1.5, not 01.5)",
        "`_` may only go between digits" => "`_` may only go between digits",
        "redundant numeric sign" => "a number has one sign at most",
        "invalid integer number"
        | "invalid hexadecimal number"
        | "invalid octal number"
        | "invalid binary number"
        | "invalid number" => "",
        _ => return None,
    })
}

/// The message of one deserialization error at `entry` (the key or value it is about, if found).
fn reword(msg: &str, entry: Option<&Entry>, src: &str, c: &Ctx) -> String {
    let msg = msg.trim();
    let path = entry.map(|e| e.path.as_slice()).unwrap_or_default();
    let key = path_text(path);
    let unit = unit(path, c);
    let raw = entry
        .filter(|e| !e.container && e.end <= src.len())
        .map(|e| src[e.start..e.end].trim());
    // unknown field `tmm`, expected `tm` or `tb`...
    if let Some((name, rest)) = msg
        .strip_prefix("unknown field `")
        .and_then(|r| r.find('`').map(|e| (&r[..e], &r[e..])))
    {
        let expected: Vec<&str> = rest.split('`').skip(2).step_by(2).collect();
        let table = path_text(path.split_last().map_or(&[][..], |(_, p)| p));
        let place = if table.is_empty() {
            " at the top level".to_string()
        } else {
            format!(" in `{table}`")
        };
        return match nearest(name, &expected) {
            Some(s) => format!("unknown key `{name}`{place}; did you mean `{s}`?"),
            None => format!(
                "unknown key `{name}`{place}; valid keys here: {}",
                expected.join(", ")
            ),
        };
    }
    if let Some(name) = msg
        .strip_prefix("missing field `")
        .and_then(|r| r.strip_suffix('`'))
    {
        return if key.is_empty() {
            format!("the required key `{name}` is missing")
        } else {
            format!("`{key}` lacks the required key `{name}`")
        };
    }
    // invalid type: string "2ms", expected f64 (or invalid value: ...)
    if let Some(rest) = msg
        .strip_prefix("invalid type: ")
        .or_else(|| msg.strip_prefix("invalid value: "))
        && let Some((got, expected)) = rest.rsplit_once(", expected ")
    {
        let what = if key.is_empty() {
            "the value".to_string()
        } else {
            key.clone()
        };
        let hint = match (got.strip_prefix("string "), expected) {
            (Some(s), "f64" | "f32") => quantity_hint(s.trim_matches('"'), unit.as_ref()),
            _ => String::new(),
        };
        return format!(
            "{what} must be {}, got {}{hint}",
            expected_text(expected, unit.as_ref()),
            got_text(got)
        );
    }
    // The parser's own messages: a malformed number, an unquoted word.
    let why = number_syntax(msg, raw.unwrap_or_default());
    if raw == Some("")
        && let Some(u) = &unit
    {
        return format!("{key} has no value; it takes a number{}", u.text());
    }
    if let Some(raw) = raw {
        let takes = unit
            .as_ref()
            .map(|u| format!("{key} takes a number{}", u.text()));
        if msg.starts_with("string values must be quoted") {
            return match takes {
                Some(t) => format!("{key} = {raw}: {t}{}", quantity_hint(raw, unit.as_ref())),
                None => format!("{key} = {raw}: a string needs quotes: {key} = \"{raw}\""),
            };
        }
        let why = why.filter(|w| !w.is_empty()).map(|w| format!(": {w}"));
        if let Some(t) = takes
            .as_ref()
            .filter(|_| why.is_some() || raw.parse::<f64>().is_err())
        {
            return format!(
                "{key} = {raw} is not a number{}; {t}, written like 0.1, -2.5e-3 or 1000",
                why.unwrap_or_default()
            );
        }
        if let Some(why) = why {
            return format!("{key} = {raw} is not a number{why}");
        }
        // `tm = 1,5`: a decimal comma.
        let after = entry.map_or("", |e| src.get(e.end..).unwrap_or_default());
        if msg.starts_with("unexpected key or value")
            && raw
                .trim_start_matches(['-', '+'])
                .chars()
                .all(|c| c.is_ascii_digit())
            && !raw.is_empty()
            && let Some(digits) = after.strip_prefix(',').map(|a| {
                a.chars()
                    .take_while(char::is_ascii_digit)
                    .collect::<String>()
            })
            && !digits.is_empty()
        {
            return format!(
                "{key} = {raw},{digits}: a number's decimal separator is a point: {key} = \
                 {raw}.{digits}"
            );
        }
    }
    let msg = msg.strip_suffix(", expected nothing").unwrap_or(msg);
    if key.is_empty() {
        msg.to_string()
    } else {
        format!("{key}: {msg}")
    }
}

/// A TOML error's message in the file's terms (the position is given separately).
pub(super) fn toml_message(src: &str, e: &toml::de::Error, doc: Doc) -> String {
    let entries = toml_entries(src);
    let c = ctx(&entries, doc);
    let msg = e.message();
    let entry = e.span().and_then(|span| {
        if msg.starts_with("missing field") {
            // The span is the table's (its header); an empty span is the whole document.
            smallest(
                entries
                    .iter()
                    .filter(|x| x.container && !x.key && x.contains(span.start)),
            )
        } else {
            // A malformed number may be reported just past its end (`1e`, `5.`).
            smallest(entries.iter().filter(|x| x.contains(span.start))).or_else(|| {
                entries
                    .iter()
                    .find(|x| !x.key && !x.container && x.end == span.start)
            })
        }
    });
    reword(msg, entry, src, &c)
}

/// A JSON error's message in the file's terms. serde_json reports the position of the last
/// character it read: the end of a scalar, the `{` of a table where a number was expected.
pub(super) fn json_message(src: &str, e: &serde_json::Error, doc: Doc) -> String {
    let entries = json_entries(src);
    let c = ctx(&entries, doc);
    let full = e.to_string();
    let msg = match full.rfind(" at line ") {
        Some(i) => &full[..i],
        None => &full,
    };
    let line_start = src
        .split_inclusive('\n')
        .take(e.line().saturating_sub(1))
        .map(str::len)
        .sum::<usize>();
    // The last character read (`None` before the first).
    let last = (line_start + e.column()).checked_sub(1);
    let entry = last.and_then(|at| {
        let containing = |x: &&Entry| x.contains(at);
        if msg.starts_with("missing field") {
            return smallest(
                entries
                    .iter()
                    .filter(|x| x.container && !x.key)
                    .filter(containing),
            );
        }
        if e.classify() == serde_json::error::Category::Syntax {
            // A malformed number ends just before where the parser stopped.
            return smallest(entries.iter().filter(|x| !x.container).filter(containing))
                .or_else(|| entries.iter().find(|x| !x.container && x.end == at))
                .or_else(|| smallest(entries.iter().filter(containing)));
        }
        entries
            .iter()
            .find(|x| !x.key && x.container && x.start == at + 1)
            .or_else(|| smallest(entries.iter().filter(|x| !x.container).filter(containing)))
            .or_else(|| smallest(entries.iter().filter(containing)))
    });
    let raw_number = entry.is_some_and(|x| {
        let t = &src[x.start..x.end.min(src.len())];
        !x.container
            && !t.starts_with('"')
            && t.starts_with(|ch: char| ch.is_ascii_digit() || ch == '-' || ch == '.')
            && t.parse::<f64>().is_err()
    });
    if raw_number && e.classify() == serde_json::error::Category::Syntax {
        // serde_json says "invalid number" or "expected `,` or `}`" for `1e` or `0.1.2`.
        return reword("invalid number", entry, src, &c);
    }
    reword(msg, entry, src, &c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_scan_finds_keys_and_values() {
        let src = r#"{"drive": {"tm": "2ms"}, "structure": [{"name": "a"}, {"name": 3}]}"#;
        let e = json_entries(src);
        let find = |p: &str, key: bool| {
            e.iter()
                .find(|x| path_text(&x.path) == p && x.key == key)
                .map(|x| &src[x.start..x.end])
        };
        assert_eq!(find("drive.tm", false), Some("\"2ms\""));
        assert_eq!(find("drive.tm", true), Some("\"tm\""));
        assert_eq!(find("structure[2].name", false), Some("3"));
        assert_eq!(find("structure[1]", false), Some(r#"{"name": "a"}"#));
        // Malformed text: what was read so far is kept, the open table unfinished.
        let e = json_entries(r#"{"drive": {"tm": 0.1.2, "tb": 1}}"#);
        assert!(e.iter().any(|x| path_text(&x.path) == "drive.tm" && !x.key));
        // Deep nesting stops the scan, not the stack.
        let deep = format!("{}{}", "[".repeat(1 << 20), "]".repeat(1 << 20));
        assert!(json_entries(&deep).len() <= MAX_DEPTH + 2);
        let deep = format!("a = {}{}", "[".repeat(1 << 16), "]".repeat(1 << 16));
        let _ = toml_entries(&deep);
    }

    #[test]
    fn quantities_written_with_a_unit() {
        let s = Some(Unit::In("s".into()));
        assert_eq!(quantity_hint("2ms", s.as_ref()), "; write 0.002 for 2ms");
        assert_eq!(quantity_hint("1.5 s", s.as_ref()), "; write 1.5 for 1.5 s");
        assert_eq!(
            quantity_hint("0.5", s.as_ref()),
            "; write the number without quotes: 0.5"
        );
        assert_eq!(quantity_hint("fast", s.as_ref()), "");
        let nm = Some(Unit::In("N m".into()));
        assert_eq!(
            quantity_hint("0.2 N m", nm.as_ref()),
            "; write 0.2 (the unit N m is implied)"
        );
    }
}
