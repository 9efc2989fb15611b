//! Where a key is in a TOML text: from a byte span to the dotted key path, and from a dotted
//! key path to a line and column. Uses toml_edit's spans; the scenario itself is never
//! deserialised through it.

use toml_edit::{ImDocument, Item, Value};

/// Line and column (1-based) of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The dotted path of the deepest key whose key or value span contains `offset`.
pub fn path_at(text: &str, offset: usize) -> Option<String> {
    let doc = ImDocument::parse(text.to_owned()).ok()?;
    let mut path = Vec::new();
    descend_item(doc.as_item(), offset, &mut path);
    (!path.is_empty()).then(|| path.join("."))
}

fn contains(span: Option<std::ops::Range<usize>>, offset: usize) -> bool {
    span.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1))
}

fn descend_item(item: &Item, offset: usize, path: &mut Vec<String>) {
    match item {
        Item::Table(t) => {
            for (k, v) in t.iter() {
                let key_span = t.key(k).and_then(|k| k.span());
                let hit = contains(key_span, offset) || contains(v.span(), offset);
                if hit {
                    path.push(k.to_owned());
                    descend_item(v, offset, path);
                    return;
                }
            }
            // A header line `[beam]`: the table's own span.
            for (k, v) in t.iter() {
                if let Item::Table(sub) = v {
                    if contains(sub.span(), offset) {
                        path.push(k.to_owned());
                        descend_item(v, offset, path);
                        return;
                    }
                }
            }
        }
        Item::Value(v) => descend_value(v, offset, path),
        _ => {}
    }
}

fn descend_value(v: &Value, offset: usize, path: &mut Vec<String>) {
    if let Value::InlineTable(t) = v {
        for (k, val) in t.iter() {
            let key_span = t.key(k).and_then(|k| k.span());
            if contains(key_span, offset) || contains(val.span(), offset) {
                path.push(k.to_owned());
                descend_value(val, offset, path);
                return;
            }
        }
    }
}

/// Byte offset of the key (or, failing that, its table header) named by a dotted `path`.
pub fn offset_of(text: &str, path: &str) -> Option<usize> {
    let doc = ImDocument::parse(text.to_owned()).ok()?;
    let mut item = doc.as_item();
    let mut best = None;
    for part in path.split('.') {
        match item {
            Item::Table(t) => {
                let (key, next) = t.get_key_value(part)?;
                best = key.span().map(|s| s.start).or(best);
                if best.is_none() {
                    if let Item::Table(sub) = next {
                        best = sub.span().map(|s| s.start);
                    }
                }
                item = next;
            }
            Item::Value(Value::InlineTable(t)) => {
                let (key, next) = t.get_key_value(part)?;
                best = key.span().map(|s| s.start).or(best);
                item = next;
            }
            _ => return best,
        }
    }
    best
}

/// The spans of the deepest entry of a dotted `path` that `doc` has.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Found {
    /// Span of the key (for a `[table]`, its name in the header).
    pub key: Option<std::ops::Range<usize>>,
    /// Span of the value (none for a `[table]`).
    pub value: Option<std::ops::Range<usize>>,
    /// Whether the whole path was found (else its deepest table).
    pub exact: bool,
}

/// Find `path` in `doc`, or the deepest table on the way to it.
pub fn find(doc: &ImDocument<String>, path: &str) -> Option<Found> {
    let mut item = doc.as_item();
    let mut best: Option<Found> = None;
    for part in path.split('.') {
        let (key, next) = match item {
            Item::Table(t) => t.get_key_value(part),
            Item::Value(Value::InlineTable(t)) => t.get_key_value(part),
            _ => None,
        }
        .map_or((None, None), |(k, v)| (Some(k), Some(v)));
        let (Some(key), Some(next)) = (key, next) else {
            return best.map(|b| Found { exact: false, ..b });
        };
        let value = match next {
            Item::Value(v) => v.span(),
            _ => None,
        };
        let key_span = key.span().or_else(|| match next {
            Item::Table(t) => t.span(),
            _ => None,
        });
        best = Some(Found {
            key: key_span.or_else(|| best.as_ref().and_then(|b| b.key.clone())),
            value,
            exact: true,
        });
        item = next;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "version = 1\n[beam]\nlength = 0.5\n[joint]\nstiffness = \"x\"\n";

    #[test]
    fn finds_paths_and_positions() {
        let off = DOC.find("\"x\"").unwrap();
        assert_eq!(path_at(DOC, off).as_deref(), Some("joint.stiffness"));
        let o = offset_of(DOC, "beam.length").unwrap();
        assert_eq!(line_col(DOC, o), (3, 1));
        assert_eq!(line_col(DOC, 0), (1, 1));
    }
}
