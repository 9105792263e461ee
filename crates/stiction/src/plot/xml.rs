//! A small XML reader for the figure tests: checks that a document is well formed (one root,
//! every tag closed in order, attributes quoted and not repeated, entities known) and gives
//! its elements with their attributes.

use std::collections::BTreeMap;

/// One element: name, attributes, its text and its children.
#[derive(Debug, Default)]
pub struct Element {
    /// Tag name.
    pub name: String,
    /// Attributes (entities decoded).
    pub attrs: BTreeMap<String, String>,
    /// Children.
    pub children: Vec<Element>,
    /// Text content directly inside (entities decoded).
    pub text: String,
}

impl Element {
    /// Every element of the tree, depth first (this one first).
    pub fn all(&self) -> Vec<&Element> {
        let mut v = vec![self];
        for c in &self.children {
            v.extend(c.all());
        }
        v
    }

    /// An attribute (empty if absent).
    pub fn attr(&self, k: &str) -> &str {
        self.attrs.get(k).map_or("", String::as_str)
    }

    /// An attribute as numbers separated by spaces or commas.
    pub fn nums(&self, k: &str) -> Vec<f64> {
        self.attr(k)
            .split([' ', ','])
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap_or(f64::NAN))
            .collect()
    }

    /// The element's own text and its children's.
    pub fn all_text(&self) -> String {
        let mut s = self.text.clone();
        for c in &self.children {
            s.push_str(&c.all_text());
        }
        s
    }
}

fn decode(s: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..].find(';').ok_or("unterminated entity")? + i;
        let ent = &rest[i + 1..end];
        out.push(match ent {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ if ent.starts_with("#x") => u32::from_str_radix(&ent[2..], 16)
                .ok()
                .and_then(char::from_u32)
                .ok_or(format!("bad entity &{ent};"))?,
            _ if ent.starts_with('#') => ent[1..]
                .parse::<u32>()
                .ok()
                .and_then(char::from_u32)
                .ok_or(format!("bad entity &{ent};"))?,
            _ => return Err(format!("unknown entity &{ent};")),
        });
        rest = &rest[end + 1..];
    }
    if rest.contains('<') {
        return Err("'<' in text".into());
    }
    out.push_str(rest);
    Ok(out)
}

fn name_ok(n: &str) -> bool {
    !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | ':' | '.'))
        && !n.starts_with(|c: char| c.is_ascii_digit() || c == '-')
}

/// Parses a document (an optional `<?xml ...?>` prolog, then one root element).
pub fn parse(doc: &str) -> Result<Element, String> {
    let mut s = doc.trim_start();
    if s.starts_with("<?xml") {
        let e = s.find("?>").ok_or("unterminated prolog")?;
        s = s[e + 2..].trim_start();
    }
    let mut stack: Vec<Element> = vec![Element::default()];
    while !s.is_empty() {
        if let Some(rest) = s.strip_prefix("<!--") {
            let e = rest.find("-->").ok_or("unterminated comment")?;
            s = &rest[e + 3..];
            continue;
        }
        if let Some(rest) = s.strip_prefix("</") {
            let e = rest.find('>').ok_or("unterminated end tag")?;
            let name = rest[..e].trim();
            let el = stack.pop().ok_or("end tag without start")?;
            if el.name != name {
                return Err(format!("</{name}> closes <{}>", el.name));
            }
            stack
                .last_mut()
                .ok_or("end tag without start")?
                .children
                .push(el);
            s = &rest[e + 1..];
            continue;
        }
        if let Some(rest) = s.strip_prefix('<') {
            let e = rest.find('>').ok_or("unterminated tag")?;
            let mut body = &rest[..e];
            let empty = body.ends_with('/');
            if empty {
                body = &body[..body.len() - 1];
            }
            let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
            let name = &body[..name_end];
            if !name_ok(name) {
                return Err(format!("bad tag name {name:?}"));
            }
            let mut el = Element {
                name: name.to_string(),
                ..Element::default()
            };
            let mut a = body[name_end..].trim_start();
            while !a.is_empty() {
                let eq = a
                    .find('=')
                    .ok_or(format!("attribute without value in <{name}>"))?;
                let key = a[..eq].trim();
                if !name_ok(key) {
                    return Err(format!("bad attribute name {key:?} in <{name}>"));
                }
                let v = a[eq + 1..].trim_start();
                let q = v.chars().next().ok_or("attribute without value")?;
                if q != '"' && q != '\'' {
                    return Err(format!("unquoted attribute {key} in <{name}>"));
                }
                let end = v[1..].find(q).ok_or("unterminated attribute")? + 1;
                let val = decode(&v[1..end])?;
                if el.attrs.insert(key.to_string(), val).is_some() {
                    return Err(format!("repeated attribute {key} in <{name}>"));
                }
                a = v[end + 1..].trim_start();
            }
            s = &rest[e + 1..];
            if empty {
                stack.last_mut().ok_or("no parent")?.children.push(el);
            } else {
                stack.push(el);
            }
            continue;
        }
        let e = s.find('<').unwrap_or(s.len());
        let text = decode(&s[..e])?;
        if stack.len() == 1 && !text.trim().is_empty() {
            return Err("text outside the root".into());
        }
        let top = stack.last_mut().ok_or("text outside the root")?;
        top.text.push_str(&text);
        s = &s[e..];
    }
    if stack.len() != 1 {
        return Err(format!(
            "unclosed <{}>",
            stack.last().map_or("", |e| e.name.as_str())
        ));
    }
    let mut doc = stack.pop().ok_or("empty")?;
    if doc.children.len() != 1 {
        return Err(format!("{} root elements", doc.children.len()));
    }
    Ok(doc.children.remove(0))
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn well_formed_and_broken_documents() {
        let d = parse("<?xml version=\"1.0\"?><svg a=\"1\"><g><path d='M0,0'/>x &amp; y</g></svg>")
            .unwrap();
        assert_eq!(d.name, "svg");
        assert_eq!(d.all().len(), 3);
        assert_eq!(d.children[0].text, "x & y");
        for bad in [
            "<svg><g></svg>",
            "<svg a=1/>",
            "<svg a=\"1\" a=\"2\"/>",
            "<svg>&nbsp;</svg>",
            "<svg/><svg/>",
            "<svg>",
            "<svg>a < b</svg>",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
