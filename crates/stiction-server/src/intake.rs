//! A scenario from a request body: the content type says TOML or JSON, the text is checked for
//! nesting and for file references (the API never reads the file system), then parsed and
//! validated by the workbench exactly as the command line does, and its error classified.

use axum::http::{HeaderMap, header};
use serde_json::Value;
use stiction_workbench::{Format, Scenario, input};

use crate::error::ApiError;

/// Deepest nesting of arrays and tables accepted in a request (a scenario needs 4): checked on
/// the text before any parser sees it, so no parser recurses deeply on request input.
pub const MAX_NESTING: usize = 32;

/// The label a scenario of a request carries in messages (where a file would have its path).
pub const LABEL: &str = "scenario";

/// The scenario format named by a request's content type: TOML for `application/toml`,
/// `text/toml`, `application/x-toml`, `text/plain` or none (as a file without `.json`), JSON for
/// `application/json`; anything else is refused.
pub fn format_of(headers: &HeaderMap) -> Result<Format, ApiError> {
    let Some(v) = headers.get(header::CONTENT_TYPE) else {
        return Ok(Format::Toml);
    };
    let raw = String::from_utf8_lossy(v.as_bytes()).to_string();
    let mime = raw
        .split(';')
        .next()
        .unwrap_or_default()
        .trim()
        .to_ascii_lowercase();
    match mime.as_str() {
        "application/toml" | "text/toml" | "application/x-toml" | "text/plain" | "" => {
            Ok(Format::Toml)
        }
        "application/json" => Ok(Format::Json),
        _ => Err(ApiError::UnsupportedMediaType { got: raw }),
    }
}

/// The body as UTF-8 text.
pub fn text(body: &[u8]) -> Result<&str, ApiError> {
    std::str::from_utf8(body).map_err(|e| {
        ApiError::unparsable(
            None,
            format!(
                "{LABEL}: the body is not UTF-8 text (invalid byte at offset {})",
                e.valid_up_to()
            ),
        )
    })
}

/// Refuses text nested deeper than [`MAX_NESTING`] arrays or tables. Strings and comments are
/// skipped (TOML's four string forms, JSON's strings, `#` comments); the scan is linear and does
/// not allocate.
pub fn check_nesting(src: &str, format: Format) -> Result<(), ApiError> {
    let b = src.as_bytes();
    let (mut i, mut depth, mut line) = (0usize, 0usize, 1usize);
    let toml = format == Format::Toml;
    while i < b.len() {
        match b[i] {
            b'\n' => line += 1,
            b'#' if toml => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            q @ (b'"' | b'\'') if toml || q == b'"' => {
                let triple = toml && b[i..].starts_with(&[q, q, q]);
                let escapes = q == b'"';
                i += if triple { 3 } else { 1 };
                while i < b.len() {
                    if escapes && b[i] == b'\\' {
                        i += 2;
                        continue;
                    }
                    if b[i] == b'\n' {
                        line += 1;
                        if !triple {
                            break;
                        }
                    }
                    if b[i] == q && (!triple || b[i..].starts_with(&[q, q, q])) {
                        i += if triple { 3 } else { 1 };
                        break;
                    }
                    i += 1;
                }
                continue;
            }
            b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(ApiError::unparsable(
                        None,
                        format!(
                            "{LABEL} at line {line}: nested deeper than {MAX_NESTING} arrays or \
                             tables (the most the server accepts; a scenario needs 4)"
                        ),
                    ));
                }
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// The scenario text as a JSON value (a TOML document converted key by key), for the checks
/// below and for the page's form. A syntax error is answered with the workbench's message.
pub fn to_value(src: &str, format: Format) -> Result<Value, ApiError> {
    check_nesting(src, format)?;
    let v = match format {
        Format::Toml => toml::from_str::<toml::Table>(src)
            .ok()
            .and_then(|t| serde_json::to_value(t).ok()),
        Format::Json => serde_json::from_str::<Value>(src).ok(),
    };
    match v {
        Some(v @ Value::Object(_)) => Ok(v),
        // The workbench's parser words the error (line, column) as the command line does.
        _ => Err(match input::parse_as(format, LABEL, src, None) {
            Err(e) => classify(&e.0),
            Ok(_) => ApiError::unparsable(None, format!("{LABEL}: not a table of keys")),
        }),
    }
}

/// The keys of a scenario that name files: the top-level `model` and the `file` of a `table`
/// signal in these places (`structure[].injected` in every structure). The workbench's JSON
/// Schema is checked against this list by a test, so a new file key cannot slip past it.
pub const SIGNALS: [&str; 3] = ["reference", "load", "structure[].injected"];

/// Refuses every key that would make the parser read a file: `model = "..."` and a signal of
/// shape `table` (its `file`). The API's inputs stay in memory.
pub fn refuse_files(v: &Value) -> Result<(), ApiError> {
    let why = "the server reads no files: a request carries the whole scenario";
    if v.get("model").is_some() {
        return Err(ApiError::invalid(
            "model",
            format!(
                "{LABEL}: model (a drive model file) is not accepted by the server ({why}); copy \
                 the model's [units], [drive] and [friction] tables into the scenario"
            ),
        ));
    }
    let mut signals: Vec<(String, &Value)> = Vec::new();
    for s in ["reference", "load"] {
        if let Some(x) = v.get(s) {
            signals.push((s.to_string(), x));
        }
    }
    if let Some(Value::Array(a)) = v.get("structure") {
        for (i, st) in a.iter().enumerate() {
            if let Some(x) = st.get("injected") {
                signals.push((format!("structure[{}].injected", i + 1), x));
            }
        }
    }
    for (key, s) in signals {
        let table = s.get("shape").and_then(Value::as_str) == Some("table");
        if table || s.get("file").is_some() {
            let k = if table {
                format!("{key}.shape")
            } else {
                format!("{key}.file")
            };
            return Err(ApiError::invalid(
                &k,
                format!(
                    "{LABEL}: {key}: a table signal (shape = \"table\", file = ...) is not \
                     accepted by the server ({why}); use another shape here, or `stiction \
                     simulate` for a table"
                ),
            ));
        }
    }
    Ok(())
}

/// A validated scenario from request text, with the command line's messages; no file is read.
pub fn scenario(src: &str, format: Format) -> Result<(Scenario, Value), ApiError> {
    let v = to_value(src, format)?;
    refuse_files(&v)?;
    let sc = input::parse_as(format, LABEL, src, None).map_err(|e| classify(&e.0))?;
    Ok((sc, v))
}

/// A scenario from its JSON form (the page's and `/api/compare`'s), as [`scenario`].
pub fn scenario_from_value(v: &Value) -> Result<Scenario, ApiError> {
    if !v.is_object() {
        return Err(ApiError::unparsable(
            None,
            format!("{LABEL}: a scenario is a JSON object of keys"),
        ));
    }
    refuse_files(v)?;
    let src = serde_json::to_string(v).map_err(|e| ApiError::Internal {
        message: e.to_string(),
    })?;
    input::parse_as(Format::Json, LABEL, &src, None).map_err(|e| classify(&e.0))
}

/// A workbench parse error as 400 (the text is not a scenario: syntax, an unknown key, a wrong
/// type; the parser gives a line and column) or 422 (a value is invalid), with the key it names.
pub fn classify(message: &str) -> ApiError {
    let at_line = format!("{LABEL} at line ");
    if message.starts_with(&at_line) {
        let key = message
            .split('`')
            .nth(1)
            .filter(|k| message.contains("unknown key `") && is_key(k));
        return ApiError::Unparsable {
            key: key.map(str::to_string),
            message: message.to_string(),
        };
    }
    ApiError::Invalid {
        key: key_of(message),
        message: message.to_string(),
    }
}

/// The key a value error names ([`stiction_workbench::message::key_of`] after the label).
pub fn key_of(message: &str) -> Option<String> {
    stiction_workbench::message::key_of(LABEL, message)
}

fn is_key(s: &str) -> bool {
    stiction_workbench::message::is_key(s)
}

/// The scenario's JSON form as TOML text (for the page's download).
pub fn to_toml(v: &Value) -> Result<String, ApiError> {
    toml::to_string_pretty(v).map_err(|e| {
        ApiError::unparsable(
            None,
            format!("{LABEL}: cannot be written as TOML: {e} (a null value?)"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_found_in_the_workbench_messages() {
        assert_eq!(
            key_of("scenario: drive.tm must be > 0, got -1").as_deref(),
            Some("drive.tm")
        );
        assert_eq!(
            key_of("scenario: structure[2].te must be in [1e-7, 1e4] s, got 0").as_deref(),
            Some("structure[2].te")
        );
        assert_eq!(
            key_of("scenario: [units] is given both here").as_deref(),
            Some("units")
        );
        assert_eq!(key_of("something else entirely"), None);
    }

    #[test]
    fn nesting_is_counted_outside_strings_and_comments() {
        let deep = format!("a = {}{}", "[".repeat(40), "]".repeat(40));
        assert!(check_nesting(&deep, Format::Toml).is_err());
        let quoted = format!("a = \"{}\" # {}\n", "[".repeat(40), "{".repeat(40));
        assert!(check_nesting(&quoted, Format::Toml).is_ok());
        let literal = format!("a = '''\n{}\n'''", "[".repeat(40));
        assert!(check_nesting(&literal, Format::Toml).is_ok());
        let json = format!("{{\"a\": \"{}\\\"{}\"}}", "[".repeat(40), "{".repeat(40));
        assert!(check_nesting(&json, Format::Json).is_ok());
        let deep_json = format!("{}{}", "[".repeat(33), "]".repeat(33));
        assert!(check_nesting(&deep_json, Format::Json).is_err());
    }
}
