//! Where a key path sits in a TOML document, and the key path of a parse error.

use toml::de::DeValue;

/// Where a key path sits in the document (1-based line), if it can be found. Parts are
/// separated by `.`; a number indexes an array (`initial.1`, `disturbance.parts.0`).
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let parts: Vec<&str> = path.split('.').collect();
    line_of_parts(text, &parts)
}

/// [`line_of`] for a path given as its parts (for keys that contain dots themselves,
/// such as a sweep's `grid."controllers.ppf.c"`). The deepest part found gives the line.
pub fn line_of_parts(text: &str, parts: &[&str]) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut cur: Option<&DeValue<'_>> = None;
    let mut span = None;
    for p in parts {
        let found = match cur {
            None => doc
                .get_ref()
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == *p)
                .map(|(_, v)| v),
            Some(DeValue::Table(t)) => t
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == *p)
                .map(|(_, v)| v),
            Some(DeValue::Array(a)) => p.parse::<usize>().ok().and_then(|i| a.get(i)),
            Some(_) => None,
        };
        let Some(v) = found else { break };
        span = Some(v.span());
        cur = Some(v.get_ref());
    }
    let start = span?.start;
    Some(text.get(..start)?.matches('\n').count() + 1)
}

/// The key path of the deepest key or value whose span contains byte `offset` (array
/// elements by index), e.g. `controllers.ppf.gain.gama` for an unknown-field error.
pub fn path_at(text: &str, offset: usize) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    // A `[header]` table's span covers only its header, so tables are searched whether
    // or not their own span contains the offset.
    fn find(v: &DeValue<'_>, offset: usize) -> Option<Vec<String>> {
        match v {
            DeValue::Table(t) => t.iter().find_map(|(k, v)| {
                let key = || k.get_ref().to_string();
                if k.span().contains(&offset) {
                    return Some(vec![key()]);
                }
                if let Some(mut p) = find(v.get_ref(), offset) {
                    p.insert(0, key());
                    return Some(p);
                }
                v.span().contains(&offset).then(|| vec![key()])
            }),
            DeValue::Array(a) => a.iter().enumerate().find_map(|(i, v)| {
                if let Some(mut p) = find(v.get_ref(), offset) {
                    p.insert(0, i.to_string());
                    return Some(p);
                }
                v.span().contains(&offset).then(|| vec![i.to_string()])
            }),
            _ => None,
        }
    }
    let doc = DeTable::parse(text).ok()?;
    let path = find(&DeValue::Table(doc.into_inner()), offset)?;
    Some(path.join("."))
}

/// The key path and line of a TOML deserialization error.
///
/// Errors inside internally tagged tables (`kind = ...`: plant, disturbance, sign, inner
/// gain) carry the span of the whole table; the offending key is then found from the
/// message: the field named by `unknown field` / `missing field`, or the value named by
/// `invalid type` / `invalid value`.
pub fn locate_error(text: &str, e: &toml::de::Error) -> (Option<String>, Option<usize>) {
    use toml::de::{DeTable, DeValue};
    let line_at = |off: usize| text.get(..off).map(|pre| pre.matches('\n').count() + 1);
    let Some(span) = e.span() else {
        return (None, None);
    };
    let mut key = path_at(text, span.start);
    let mut line = line_at(span.start);
    let msg = e.message();
    let quoted = |m: &str| m.split('`').nth(1).map(str::to_string);
    if msg.starts_with("missing field")
        && let Some(field) = quoted(msg)
    {
        let key = Some(match key {
            Some(k) => format!("{k}.{field}"),
            None => field,
        });
        return (key, line);
    }
    let want = if msg.starts_with("unknown field") {
        quoted(msg).map(Want::Field)
    } else if let Some(rest) = msg
        .strip_prefix("invalid type: ")
        .or_else(|| msg.strip_prefix("invalid value: "))
    {
        let found = rest.split(", expected").next().unwrap_or("");
        found
            .strip_prefix("string \"")
            .and_then(|v| v.strip_suffix('"'))
            .map(|v| Want::Value(format!("s:{v}")))
            .or_else(|| quoted(found).map(|v| Want::Value(format!("n:{v}"))))
    } else {
        None
    };
    let (Some(want), Some(path)) = (want, key.clone()) else {
        return (key, line);
    };
    let Ok(doc) = DeTable::parse(text) else {
        return (key, line);
    };
    // The table the error points at.
    let mut cur = DeValue::Table(doc.into_inner());
    for p in path.split('.') {
        let next = match &cur {
            DeValue::Table(t) => t
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == p)
                .map(|(_, v)| v.get_ref().clone()),
            DeValue::Array(a) => p
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get(i))
                .map(|v| v.get_ref().clone()),
            _ => None,
        };
        match next {
            Some(v) => cur = v,
            None => return (key, line),
        }
    }
    let mut sub = Vec::new();
    if let Some(off) = search(&cur, &want, &mut sub) {
        key = Some(format!("{path}.{}", sub.join(".")));
        line = line_at(off).or(line);
    }
    (key, line)
}

/// The scalar written at dotted key path `path` of TOML `text`, as written (numbers,
/// strings, booleans); `None` for tables, arrays or a path that is not there.
pub(crate) fn value_at(text: &str, path: &str) -> Option<String> {
    let doc: toml::Table = toml::from_str(text).ok()?;
    let mut parts = path.split('.');
    let mut v = doc.get(parts.next()?)?;
    for p in parts {
        v = match v {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    match v {
        toml::Value::Float(x) => Some(x.to_string()),
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::String(s) => Some(format!("{s:?}")),
        toml::Value::Boolean(b) => Some(b.to_string()),
        _ => None,
    }
}

// What a parse error message names: a field, or the unexpected value as serde prints it.: a field, or the unexpected value as serde prints it.
enum Want {
    Field(String),
    Value(String),
}

fn matches(v: &DeValue<'_>, want: &str) -> bool {
    match v {
        DeValue::String(s) => want.strip_prefix("s:") == Some(s.as_ref()),
        DeValue::Integer(i) => want.strip_prefix("n:").is_some_and(|w| {
            i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|n| n.to_string())
                == Some(w.to_string())
        }),
        DeValue::Float(f) => want.strip_prefix("n:").is_some_and(|w| {
            let a = f.as_str().parse::<f64>().ok();
            a.is_some() && a == w.parse::<f64>().ok()
        }),
        DeValue::Boolean(b) => want.strip_prefix("n:") == Some(if *b { "true" } else { "false" }),
        _ => false,
    }
}
// One entry of a table (named `part`) or array: the field itself when it is the one
// named (`field`), its value when it matches, else a hit inside it.
fn visit(
    part: String,
    field: Option<usize>,
    v: &toml::Spanned<DeValue<'_>>,
    want: &Want,
    path: &mut Vec<String>,
) -> Option<usize> {
    path.push(part);
    let hit = field
        .or_else(|| match want {
            Want::Value(w) if matches(v.get_ref(), w) => Some(v.span().start),
            _ => None,
        })
        .or_else(|| search(v.get_ref(), want, path));
    if hit.is_none() {
        path.pop();
    }
    hit
}
// Depth-first: the first key (or value) inside that table that the message names.
fn search(v: &DeValue<'_>, want: &Want, path: &mut Vec<String>) -> Option<usize> {
    match v {
        DeValue::Table(t) => t.iter().find_map(|(k, v)| {
            let field = match want {
                Want::Field(f) if k.get_ref().as_ref() == f => Some(k.span().start),
                _ => None,
            };
            visit(k.get_ref().to_string(), field, v, want, path)
        }),
        DeValue::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, v)| visit(i.to_string(), None, v, want, path)),
        _ => None,
    }
}
