//! The vocabulary of validation that the experiment file, the problems and the networks
//! share, so that a problem or a network can say what is wrong with its settings without
//! knowing the experiment file: a key outside its range ([`InvalidKey`], [`Allowed`],
//! [`first_outside`]) and a name that is not one of a list ([`from_name`], [`UnknownName`]).
//! The experiment file ([`crate::config`]) turns them into errors that name the file and
//! the section: [`ConfigError`], which the algorithms' keys ([`crate::keys`]) return too.

/// The range a number of a `[problem]` section must be in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Allowed {
    /// Finite and above 0.
    Positive,
    /// Finite and at least 0.
    NonNegative,
}

/// A `[problem]` key with a value that is not allowed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key} = {value}: expected {expected}")]
pub struct InvalidKey {
    /// The key, within its section.
    pub key: &'static str,
    /// The value given, as text.
    pub value: String,
    /// What is allowed.
    pub expected: String,
}

impl InvalidKey {
    /// The `key` whose `value` is not what is `expected`.
    pub fn new(key: &'static str, value: impl Into<String>, expected: impl Into<String>) -> Self {
        InvalidKey {
            key,
            value: value.into(),
            expected: expected.into(),
        }
    }
}

/// The first of `values` (key, value) outside `allowed`.
pub fn first_outside(values: &[(&'static str, f64)], allowed: Allowed) -> Result<(), InvalidKey> {
    let (ok, expected): (fn(f64) -> bool, _) = match allowed {
        Allowed::Positive => (|v| v.is_finite() && v > 0.0, "a positive number"),
        Allowed::NonNegative => (|v| v.is_finite() && v >= 0.0, "a number ≥ 0"),
    };
    match values.iter().find(|(_, v)| !ok(*v)) {
        Some(&(key, value)) => Err(InvalidKey::new(key, value.to_string(), expected)),
        None => Ok(()),
    }
}

/// A name that is not one of a list of allowed names.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} {name:?}: expected one of {}", expected.join(", "))]
pub struct UnknownName {
    /// The kind of thing named ("function", "network kind", an option).
    pub kind: String,
    /// The name given.
    pub name: String,
    /// Every allowed name.
    pub expected: Vec<String>,
}

/// The value named `name` in `all` (pairs of name and value), or an error naming the
/// `kind` of thing and every allowed name.
pub fn from_name<T: Copy>(kind: &str, all: &[(&str, T)], name: &str) -> Result<T, UnknownName> {
    all.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, value)| *value)
        .ok_or_else(|| UnknownName {
            kind: kind.into(),
            name: name.into(),
            expected: all.iter().map(|(n, _)| n.to_string()).collect(),
        })
}

/// The first line of a deserialiser's message, trimmed: toml appends the section's path on
/// lines of its own, and rone's messages give the key's path themselves.
pub(crate) fn first_line(message: &impl std::fmt::Display) -> String {
    message
        .to_string()
        .lines()
        .next()
        .unwrap_or_default()
        .trim()
        .to_string()
}

/// A mistake in an experiment file or an override.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The text is not valid TOML.
    #[error("{origin}: {}", self.detail())]
    Syntax {
        /// Where the text came from (a file name, or "the embedded default").
        origin: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A key is unknown or its value has the wrong type.
    #[error("{origin}: {}", self.detail())]
    Schema {
        /// Where the text came from.
        origin: String,
        /// The key's dotted path and what was wrong.
        message: String,
    },
    /// An override is not of the form `section.key=value`.
    #[error("--set {text:?}: {message}")]
    Override {
        /// The override as given.
        text: String,
        /// What was wrong.
        message: String,
    },
    /// A value is outside what is allowed.
    #[error("{origin}: {}", self.detail())]
    Invalid {
        /// Where the text came from.
        origin: String,
        /// The key's dotted path.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },
}

impl ConfigError {
    /// What is wrong, without where the text came from (for an error inside a file
    /// that names itself, such as a controller file's `problem`).
    pub fn detail(&self) -> String {
        match self {
            ConfigError::Syntax { message, .. } => format!("not valid TOML: {message}"),
            ConfigError::Schema { message, .. } => message.clone(),
            ConfigError::Invalid {
                key,
                value,
                expected,
                ..
            } => format!("{key} = {value} is not allowed: expected {expected}"),
            ConfigError::Override { .. } => self.to_string(),
        }
    }

    /// The error of `key` = `value` from `origin`, which should have been `expected`.
    pub(crate) fn invalid(
        origin: &str,
        key: &str,
        value: &dyn std::fmt::Display,
        expected: &str,
    ) -> Self {
        ConfigError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}
