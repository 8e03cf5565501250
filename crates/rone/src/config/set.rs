//! The `--set section.key=value` overrides of an experiment file, applied to its TOML
//! table before it is read.

use super::ConfigError;

/// Parses `value` as a TOML value, or takes it as a string when it is not one
/// (`--set problem.variant=classic-markov` needs no quotes).
pub(crate) fn parse_value(value: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()))
}

/// The most parts a dotted key may have: the deepest key of an experiment file has
/// three (`problem.parameters.…` is set as a whole).
pub const MAX_KEY_PARTS: usize = 8;

/// Applies one `section.key=value` override to `table`.
pub(super) fn apply_override(table: &mut toml::Table, text: &str) -> Result<(), ConfigError> {
    let err = |message: &str| ConfigError::Override {
        text: text.chars().take(200).collect(),
        message: message.into(),
    };
    if text.contains(['\n', '\r']) {
        return Err(err(
            "a setting is one line: it holds a line break (give each key its own --set)",
        ));
    }
    let (path, value) = text
        .split_once('=')
        .ok_or_else(|| err("expected section.key=value"))?;
    let keys: Vec<&str> = path.trim().split('.').collect();
    if keys.len() < 2 || keys.iter().any(|k| k.is_empty()) {
        return Err(err("the key must be dotted, as in method.budget=200000"));
    }
    if keys.len() > MAX_KEY_PARTS {
        return Err(err(&format!(
            "a key of {} parts; an experiment's keys have at most {MAX_KEY_PARTS}",
            keys.len()
        )));
    }
    let (last, sections) = keys.split_last().expect("at least two keys");
    let mut current = table;
    for section in sections {
        let entry = current
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = entry
            .as_table_mut()
            .ok_or_else(|| err(&format!("`{section}` is not a section")))?;
    }
    current.insert(last.to_string(), parse_value(value.trim()));
    Ok(())
}
