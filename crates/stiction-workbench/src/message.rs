//! The one number format of every message (errors and refusals, whichever crate found them):
//! shortest round-trip digits, plain for magnitudes in `[1e-3, 1e5)`, exponent form otherwise, so
//! `1e308` reads `1e308` (never a 309-digit number) and `1e-9` reads `1e-9`. Data outputs (CSV,
//! tables, JSON) keep their own format ([`crate::export::num`]).

/// `v` for a message.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-3..1e5).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` rounded to `digits` significant digits, as [`num`] (a bound converted to the file's units).
pub fn num_sig(v: f64, digits: usize) -> String {
    let d = digits.max(1) - 1;
    num(format!("{v:.d$e}").parse().unwrap_or(v))
}

/// `v` with `decimals` decimals (a pole magnitude near 1: `1.000001`), as [`num_sig`] with as many
/// significant digits when it is `1e5` or more in magnitude.
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() < 1e5 {
        format!("{v:.decimals$}")
    } else {
        num_sig(v, decimals + 1)
    }
}

/// The key an input error names, for a front end that reports it apart from the text
/// (`label` is the file's name as given at the start of the message): the first word after the
/// label when it is a key of one of the file kinds (`drive.tm must be > 0`), a table in brackets
/// (`[units] is given both ...`), or a key in backquotes.
pub fn key_of(label: &str, message: &str) -> Option<String> {
    let rest = message
        .strip_prefix(label)
        .and_then(|r| r.strip_prefix(": "))
        .unwrap_or(message);
    let first = rest.split([' ', ':', ',']).next().unwrap_or_default();
    let table = first.split(['.', '[']).next().unwrap_or_default();
    if is_key(first) && rest.len() > first.len() && TOP_KEYS.contains(&table) {
        return Some(first.to_string());
    }
    if rest.starts_with('[') {
        return rest
            .split(']')
            .next()
            .map(|t| t.trim_start_matches('[').to_string());
    }
    rest.split('`')
        .nth(1)
        .filter(|k| is_key(k))
        .map(str::to_string)
}

/// The key of a design failure (`structure "NAME": ...`), by the structure's place in the first
/// of `scenarios` that has it: `structure[i]` (1-based), with the key the message names after it
/// in backquotes (`` `te` = 10 `` gives `structure[i].te`). `None` when the message names no
/// structure of theirs. The server's and the Python package's key of such a failure.
pub fn structure_key(message: &str, scenarios: &[crate::Scenario]) -> Option<String> {
    scenarios
        .iter()
        .find_map(|sc| structure_key_among(message, sc.structures.iter().map(|s| s.name.as_str())))
}

/// [`structure_key`] among one scenario's structure names, in file order.
fn structure_key_among<'a>(
    message: &str,
    names: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let rest = message.split("structure \"").nth(1)?;
    let name = rest.split('"').next()?;
    let i = names.into_iter().position(|n| n == name)?;
    let key = rest
        .split('`')
        .nth(1)
        .filter(|k| !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_'));
    Some(match key {
        Some(k) => format!("structure[{}].{k}", i + 1),
        None => format!("structure[{}]", i + 1),
    })
}

/// The top-level keys and tables of a scenario, a drive model and an experiment file: a
/// message's first word is a key when it starts with one of them.
const TOP_KEYS: [&str; 16] = [
    "name",
    "duration",
    "description",
    "model",
    "drive",
    "friction",
    "reference",
    "load",
    "cogging",
    "metrics",
    "units",
    "structure",
    "record",
    "axis",
    "controller",
    "identify",
];

/// `drive.tm`, `structure[2].te`, `name`: lower-case words, digits, `_`, `.`, `[n]`.
pub fn is_key(s: &str) -> bool {
    !s.is_empty()
        && s.starts_with(|c: char| c.is_ascii_lowercase())
        && s.chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "_.[]".contains(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_design_failure_names_the_structure_by_its_place() {
        let names = ["A", "B/ideal", "C"];
        let m = "x.toml: scenario \"s\": structure \"B/ideal\": design impossible: `te` = 10 s";
        assert_eq!(
            structure_key_among(m, names).as_deref(),
            Some("structure[2].te")
        );
        let m = "scenario \"s\": structure \"C\": the exact loop is unstable";
        assert_eq!(
            structure_key_among(m, names).as_deref(),
            Some("structure[3]")
        );
        assert_eq!(
            structure_key_among("structure \"D\": unstable", names),
            None
        );
        assert_eq!(structure_key_among("drive.tm must be > 0", names), None);
    }

    #[test]
    fn numbers_in_messages_are_compact() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-1e308), "-1e308");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(1e-9), "1e-9");
        assert_eq!(num(1e6), "1e6");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(0.07), "0.07");
        assert_eq!(num(20000.0), "20000");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num_sig(31415.926535, 6), "31415.9");
        assert_eq!(num_sig(1.0 / 3.0 * 1e-7, 6), "3.33333e-8");
        assert_eq!(fixed(1.0000012, 6), "1.000001");
        assert_eq!(fixed(4.727_827_597_979_15e17, 6), "4.727828e17");
    }
}
