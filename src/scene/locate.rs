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
