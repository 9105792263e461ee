//! Keys of a scenario file as written (`drive.tm_error`, `friction.static`, `structure[2].km`):
//! parsed, checked against the format's JSON Schema (a numeric key of a known table) and set in
//! a scenario's value tree.

use serde_json::Value;

use crate::input::nearest;

/// A key path as written in a scenario file: table names and the key joined by `.`, a list
/// entry by its 1-based position (`structure[2].km`, as the file's error messages count).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Key {
    text: String,
    segments: Vec<Segment>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
struct Segment {
    name: String,
    /// 0-based entry of a list.
    index: Option<usize>,
}

/// The number a key takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumberKind {
    /// A real number.
    Real,
    /// A whole number from 0 (the noise seed).
    Unsigned,
}

const SYNTAX: &str = "a key is written as in the scenario file: table.key (drive.tm_error), or \
                      list[N].key with N counted from 1 (structure[2].km)";

impl Key {
    /// Parses `drive.tm_error`, `structure[2].km`, `structure[1].speed_filter[3]`.
    pub fn parse(text: &str) -> Result<Key, String> {
        let mut segments = Vec::new();
        for part in text.split('.') {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => {
                    let n = rest
                        .strip_suffix(']')
                        .and_then(|n| n.parse::<usize>().ok())
                        .filter(|&n| n >= 1)
                        .ok_or_else(|| {
                            format!(
                                "{part}: an entry is [N] with N a whole number from 1; {SYNTAX}"
                            )
                        })?;
                    (name, Some(n - 1))
                }
                None => (part, None),
            };
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(format!("`{text}` is not a key: {SYNTAX}"));
            }
            segments.push(Segment {
                name: name.to_string(),
                index,
            });
        }
        Ok(Key {
            text: text.to_string(),
            segments,
        })
    }

    /// The key as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Checks that the key names a number of the scenario format (`schema`, [`crate::schema`])
    /// that the file `tree` can hold: a list entry the file lists, a table the file has or may
    /// add. Says which kind of number it takes.
    pub fn check(&self, schema: &Value, tree: &Value) -> Result<NumberKind, String> {
        let defs = schema.get("$defs");
        let mut node = resolve(schema, defs);
        let mut doc = Some(tree);
        let mut path = String::new();
        let last = self.segments.len() - 1;
        for (k, seg) in self.segments.iter().enumerate() {
            let Some(props) = node.get("properties").and_then(Value::as_object) else {
                return Err(format!(
                    "{path} is {}, not a table: it has no key {}",
                    describe(node),
                    seg.name
                ));
            };
            let table = if path.is_empty() {
                "the top level".to_string()
            } else {
                format!("[{path}]")
            };
            let Some(child) = props.get(&seg.name) else {
                let names: Vec<&str> = props.keys().map(String::as_str).collect();
                let hint = nearest(&seg.name, &names)
                    .map(|n| format!("; did you mean {}?", join(&path, n)))
                    .unwrap_or_default();
                return Err(format!(
                    "unknown key {}{hint} (the keys of {table}: {})",
                    join(&path, &seg.name),
                    names.join(", ")
                ));
            };
            path = join(&path, &seg.name);
            node = resolve(child, defs);
            doc = doc.and_then(|d| d.get(&seg.name));
            let is_list = types(node).contains(&"array");
            match (seg.index, is_list) {
                (Some(i), true) => {
                    let len = doc.and_then(Value::as_array).map_or(0, Vec::len);
                    if i >= len {
                        return Err(if len == 0 {
                            format!(
                                "{path}[{}]: the file lists no {path} entries (without them a \
                                 scenario compares its defaults); list them in the file to sweep \
                                 a key of one",
                                i + 1
                            )
                        } else {
                            format!(
                                "{path}[{}]: the file lists {len} {path} entries: N must be in \
                                 [1, {len}]",
                                i + 1
                            )
                        });
                    }
                    doc = doc.and_then(|d| d.get(i));
                    path = format!("{path}[{}]", i + 1);
                    node = match node.get("items") {
                        Some(items) => resolve(items, defs),
                        None => return Err(format!("{path}: the format describes no entries")),
                    };
                }
                (Some(_), false) => {
                    return Err(format!(
                        "{path} is {}, not a list: write it without [N]",
                        describe(node)
                    ));
                }
                (None, true) => {
                    return Err(format!(
                        "{path} is a list: name one entry, {path}[N]{} with N from 1",
                        if k < last { ".key" } else { "" }
                    ));
                }
                (None, false) => {}
            }
        }
        let t = types(node);
        if t.contains(&"number") {
            Ok(NumberKind::Real)
        } else if t.contains(&"integer") {
            Ok(NumberKind::Unsigned)
        } else {
            Err(format!(
                "{path} is not a number (it takes {}): only numeric keys can be swept",
                describe(node)
            ))
        }
    }

    /// Sets the key to `value` in `tree`, adding the tables it names where the file has none
    /// (the list entries it names exist: [`Key::check`]).
    pub fn set(&self, tree: &mut Value, value: Value) -> Result<(), String> {
        let mut node = tree;
        let last = self.segments.len() - 1;
        for (k, seg) in self.segments.iter().enumerate() {
            if !node.is_object() {
                *node = Value::Object(serde_json::Map::new());
            }
            let Value::Object(map) = node else {
                return Err(format!("{}: not a table", self.text));
            };
            if k == last && seg.index.is_none() {
                map.insert(seg.name.clone(), value);
                return Ok(());
            }
            let child = map.entry(seg.name.clone()).or_insert(Value::Null);
            node = match seg.index {
                Some(i) => match child.get_mut(i) {
                    Some(e) => e,
                    None => return Err(format!("{}: the file has no such entry", self.text)),
                },
                None => child,
            };
            if k == last {
                *node = value;
                return Ok(());
            }
        }
        Ok(())
    }
}

impl std::fmt::Display for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

/// A schema node with its reference followed (`$ref`, or the one table of an optional one,
/// `anyOf: [{$ref}, {type: null}]`).
fn resolve<'a>(mut node: &'a Value, defs: Option<&'a Value>) -> &'a Value {
    // Bounded: the format's references are at most a few levels deep.
    for _ in 0..8 {
        if let Some(r) = node.get("$ref").and_then(Value::as_str) {
            match r
                .strip_prefix("#/$defs/")
                .and_then(|n| defs.and_then(|d| d.get(n)))
            {
                Some(d) => node = d,
                None => return node,
            }
        } else if node.get("type").is_none()
            && let Some(a) = node.get("anyOf").and_then(Value::as_array)
            && let Some(t) = a
                .iter()
                .find(|t| t.get("type") != Some(&Value::from("null")))
        {
            node = t;
        } else {
            return node;
        }
    }
    node
}

/// The JSON types a schema node takes.
fn types(node: &Value) -> Vec<&str> {
    match node.get("type") {
        Some(Value::String(s)) => vec![s.as_str()],
        Some(Value::Array(a)) => a.iter().filter_map(Value::as_str).collect(),
        _ if node.get("properties").is_some() => vec!["object"],
        _ => Vec::new(),
    }
}

/// What a schema node takes, in words.
fn describe(node: &Value) -> String {
    let t: Vec<&str> = types(node).into_iter().filter(|t| *t != "null").collect();
    match t.first().copied() {
        Some("string") => "a string".into(),
        Some("boolean") => "true or false".into(),
        Some("object") => "a table".into(),
        Some("array") => "a list".into(),
        Some("number") | Some("integer") => "a number".into(),
        _ => "not a value".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> Value {
        serde_json::json!({
            "name": "x", "duration": 1.0,
            "drive": {"tm": 0.1},
            "reference": {"amplitude": 1e-3},
            "structure": [{"name": "A", "kind": "standard"}, {"name": "B", "kind": "acceleration-feedback", "estimator": "ideal", "speed_filter": [0.5, 0.5]}]
        })
    }

    fn check(k: &str) -> Result<NumberKind, String> {
        Key::parse(k)?.check(&crate::schema(), &tree())
    }

    #[test]
    fn numeric_keys_of_the_format_are_accepted() {
        assert_eq!(check("drive.tm_error"), Ok(NumberKind::Real));
        assert_eq!(check("friction.static"), Ok(NumberKind::Real));
        assert_eq!(check("duration"), Ok(NumberKind::Real));
        assert_eq!(check("structure[2].km"), Ok(NumberKind::Real));
        assert_eq!(check("structure[2].speed_filter[1]"), Ok(NumberKind::Real));
        assert_eq!(check("drive.seed"), Ok(NumberKind::Unsigned));
        assert_eq!(
            check("structure[1].friction_feedforward.level"),
            Ok(NumberKind::Real)
        );
    }

    #[test]
    fn other_keys_are_refused_with_the_reason() {
        let e = check("drive.tmerror").unwrap_err();
        assert!(
            e.contains("unknown key drive.tmerror; did you mean drive.tm_error?"),
            "{e}"
        );
        assert!(
            check("friction.model")
                .unwrap_err()
                .contains("not a number (it takes a string)")
        );
        assert!(
            check("drive.computation_delay")
                .unwrap_err()
                .contains("true or false")
        );
        assert!(check("drive").unwrap_err().contains("a table"));
        assert!(
            check("structure.km")
                .unwrap_err()
                .contains("name one entry")
        );
        let e = check("structure[3].km").unwrap_err();
        assert!(
            e.contains("lists 2 structure entries: N must be in [1, 2]"),
            "{e}"
        );
        assert!(check("drive.tm[1]").unwrap_err().contains("not a list"));
        assert!(check("drive.tm.x").unwrap_err().contains("not a table"));
        assert!(Key::parse("structure[0].km").is_err());
        assert!(Key::parse("drive..tm").is_err());
        assert!(Key::parse("drive.tm error").is_err());
        let e = Key::parse("structure[1].km")
            .unwrap()
            .check(&crate::schema(), &serde_json::json!({"name": "x"}))
            .unwrap_err();
        assert!(e.contains("lists no structure entries"), "{e}");
    }

    #[test]
    fn set_adds_missing_tables_and_replaces_values() {
        let mut t = tree();
        Key::parse("friction.static")
            .unwrap()
            .set(&mut t, Value::from(0.2))
            .unwrap();
        Key::parse("structure[2].speed_filter[2]")
            .unwrap()
            .set(&mut t, Value::from(0.25))
            .unwrap();
        Key::parse("drive.tm")
            .unwrap()
            .set(&mut t, Value::from(0.3))
            .unwrap();
        assert_eq!(t["friction"]["static"], 0.2);
        assert_eq!(
            t["structure"][1]["speed_filter"],
            serde_json::json!([0.5, 0.25])
        );
        assert_eq!(t["drive"]["tm"], 0.3);
    }
}
