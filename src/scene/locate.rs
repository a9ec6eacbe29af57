//! Between byte spans of the scene text and dotted keys (`fluid[1].max`).
//!
//! Why it exists: toml's deserialisation errors carry a byte span but not the key's path, and
//! the range checks of `validate` know the key but not its line. Both directions walk toml's
//! spanned document tree (`toml::de::DeTable`). Only used on the error path.

use std::ops::Range;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// 1-based line of byte `offset` in `text`.
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The deepest dotted key whose key or value covers `span.start`.
pub(crate) fn key_at(text: &str, span: &Range<usize>) -> Option<String> {
    let document = DeTable::parse(text).ok()?;
    let mut path = String::new();
    walk_table(document.get_ref(), span.start, &mut path);
    (!path.is_empty()).then_some(path)
}

fn walk_table(table: &DeTable<'_>, at: usize, path: &mut String) {
    for (key, value) in table.iter() {
        let in_key = key.span().contains(&at);
        if in_key || covers(value, at) {
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(key.get_ref());
            if !in_key {
                walk_value(value, at, path);
            }
            return;
        }
    }
}

fn walk_value(value: &Spanned<DeValue<'_>>, at: usize, path: &mut String) {
    match value.get_ref() {
        DeValue::Table(table) => walk_table(table, at, path),
        DeValue::Array(items) => {
            if let Some(index) = items.iter().position(|item| covers(item, at)) {
                path.push_str(&format!("[{index}]"));
                walk_value(&items[index], at, path);
            }
        }
        _ => {}
    }
}

/// Whether `at` lies in the value or in any key or value below it: the span of a `[table]` or
/// `[[array]]` covers only its header, not its body.
fn covers(value: &Spanned<DeValue<'_>>, at: usize) -> bool {
    value.span().contains(&at)
        || match value.get_ref() {
            DeValue::Table(table) => table
                .iter()
                .any(|(k, v)| k.span().contains(&at) || covers(v, at)),
            DeValue::Array(items) => items.iter().any(|item| covers(item, at)),
            _ => false,
        }
}

/// The line of the value of dotted `key` (`fluid[1].max`), or of its nearest ancestor present in
/// the file (a derived default has no line of its own; its table may).
pub(crate) fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let document = DeTable::parse(text).ok()?;
    let mut best: Option<usize> = None;
    let mut current: Option<&Spanned<DeValue<'_>>> = None;
    for segment in key.split('.') {
        let (name, index) = match segment.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (segment, None),
        };
        let table = match current.map(|v| v.get_ref()) {
            None => document.get_ref(),
            Some(DeValue::Table(table)) => table,
            Some(_) => break,
        };
        let Some((found_key, value)) = table.iter().find(|(k, _)| k.get_ref() == name) else {
            break;
        };
        best = Some(found_key.span().start);
        current = Some(value);
        if let Some(index) = index {
            match value.get_ref() {
                DeValue::Array(items) if index < items.len() => {
                    let item = &items[index];
                    best = Some(item.span().start);
                    current = Some(item);
                }
                _ => break,
            }
        }
    }
    best.map(|offset| line_of_offset(text, offset))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(text: &str, needle: &str) -> Option<String> {
        let at = text.find(needle).unwrap();
        key_at(text, &(at..at + needle.len()))
    }

    #[test]
    fn spans_map_to_dotted_keys() {
        let text = "[simulation]\nfps = 30\n\n[physics]\nviscosity = 1\n\
                    equation_of_state.kind = \"tait\"\n\n[[fluid]]\nmin = [0, 0, 0]\n\
                    [[fluid]]\nmin = [1, 2, 3]\nmax = [4, 5, 6]\n\
                    [model]\ngrid = { path = \"a\" }\n";
        assert_eq!(key_of(text, "30").as_deref(), Some("simulation.fps"));
        assert_eq!(
            key_of(text, "viscosity").as_deref(),
            Some("physics.viscosity")
        );
        assert_eq!(
            key_of(text, "\"tait\"").as_deref(),
            Some("physics.equation_of_state.kind")
        );
        assert_eq!(key_of(text, "[1, 2, 3]").as_deref(), Some("fluid[1].min"));
        assert_eq!(key_of(text, "5").as_deref(), Some("fluid[1].max[1]"));
        assert_eq!(key_of(text, "\"a\"").as_deref(), Some("model.grid.path"));
        assert_eq!(key_of(text, "[physics]").as_deref(), Some("physics"));
    }

    #[test]
    fn keys_map_to_lines() {
        let text = "[simulation]\nfps = 30\n\n[physics]\nviscosity = 1\n\n[[fluid]]\n\
                    min = [0, 0, 0]\n[[fluid]]\nmax = [4, 5, 6]\n";
        assert_eq!(line_of_key(text, "simulation.fps"), Some(2));
        assert_eq!(line_of_key(text, "physics.viscosity"), Some(5));
        // A derived default's key is not in the file: its table's line.
        assert_eq!(line_of_key(text, "physics.support_radius"), Some(4));
        assert_eq!(line_of_key(text, "fluid[1]"), Some(9));
        assert_eq!(line_of_key(text, "fluid[1].max"), Some(10));
        assert_eq!(line_of_key(text, "collision.distance"), None);
    }
}
