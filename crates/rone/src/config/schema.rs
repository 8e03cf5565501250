//! Reading the sections of a TOML document: each key's dotted path in an error, TOML's
//! syntax errors shown readably, and the `name` key that chooses a section's kind.

use super::ConfigError;
use crate::validate::first_line;

/// A deserialisation error as "in `section.key`: what was wrong", with `prefix` before
/// the path (for documents nested in others). Only the first line of the message is
/// kept: toml appends the section path on a line of its own, and the path is given.
pub(crate) fn describe_schema_error<E: std::fmt::Display>(
    error: serde_path_to_error::Error<E>,
    prefix: &str,
) -> String {
    let path = error.path().to_string();
    let message = first_line(&error.into_inner());
    let path = if path == "." {
        prefix.trim_end_matches('.').to_string()
    } else {
        format!("{prefix}{path}")
    };
    if path.is_empty() {
        message
    } else {
        format!("in `{path}`: {message}")
    }
}

/// A TOML syntax error in `text`: the parser's own message with the line shown, or, when
/// the line is too long to show (a hostile or machine-made file), its line and column.
pub(crate) fn describe_toml_error(error: &toml::de::Error, text: &str) -> String {
    const SHOWN: usize = 200;
    let Some(span) = error.span() else {
        return error.message().to_string();
    };
    let before = &text[..span.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_length = text[line_start..]
        .find('\n')
        .unwrap_or(text.len() - line_start);
    if line_length <= SHOWN {
        return error.to_string();
    }
    let column = before[line_start..].chars().count() + 1;
    format!(
        "TOML parse error at line {line}, column {column} (a line of {line_length} bytes): {}",
        error.message().trim()
    )
}

/// Deserialises `value`, naming in an error the key's path after `prefix` (such as
/// `"algorithm."`) and `origin`.
pub(crate) fn deserialize_section<T: serde::de::DeserializeOwned>(
    value: toml::Value,
    prefix: &str,
    origin: &str,
) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(value).map_err(|e| ConfigError::Schema {
        origin: origin.into(),
        message: describe_schema_error(e, prefix),
    })
}

/// Takes the `name` key out of a section chosen by it, defaulting to `default`.
pub(crate) fn take_name(
    table: &mut toml::Table,
    section: &str,
    default: &str,
    origin: &str,
) -> Result<String, ConfigError> {
    match table.remove("name") {
        None => Ok(default.into()),
        Some(toml::Value::String(name)) => Ok(name),
        Some(other) => Err(ConfigError::Invalid {
            origin: origin.into(),
            key: format!("{section}.name"),
            value: other.to_string(),
            expected: "a name in quotes".into(),
        }),
    }
}

/// A section chosen by its `name`, serialised as the section: `name`, then its keys.
#[derive(serde::Serialize)]
pub(crate) struct Named<'a, T> {
    /// The section's `name`.
    pub name: &'static str,
    /// Its keys.
    #[serde(flatten)]
    pub keys: &'a T,
}

/// A section read back from a file rone wrote (a report, a controller file's `problem`,
/// a Python optimizer's state), in its order, where a key left out may be written as
/// null.
pub(crate) fn written_table<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<toml::Table, D::Error> {
    struct Written;
    impl<'de> serde::de::Visitor<'de> for Written {
        type Value = toml::Table;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a section of keys")
        }

        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<toml::Table, A::Error> {
            let mut table = toml::Table::new();
            while let Some((key, value)) = map.next_entry::<String, Option<toml::Value>>()? {
                if let Some(value) = value {
                    table.insert(key, value);
                }
            }
            Ok(table)
        }
    }
    deserializer.deserialize_map(Written)
}
