//! An algorithm's keys, declared once: [`key_group!`](crate::key_group) turns one list of
//! fields (name, type, default as a function of d and of the fields before it, allowed
//! values, doc line) into the resolved struct, its reading from an `[algorithm]` table with
//! every check ([`KeyGroup::take_keys`]) and its rows of the guide's table of keys
//! ([`KeyGroup::key_docs`]).
//!
//! A key left out takes its default; a key set is checked by its [`Rule`] and named, with
//! what is allowed, when it fails.

use crate::validate::{ConfigError, first_line};
use serde::de::DeserializeOwned;

/// The most any count of an `[algorithm]` section (a population, parents, samples) may
/// be.
pub const MAX_COUNT: i64 = 1_000_000;

/// The keys of an `[algorithm]` section being read: each group takes its own, and what is
/// left at the end is unknown.
#[derive(Debug)]
pub struct Keys<'a> {
    table: toml::Table,
    d: usize,
    origin: &'a str,
}

/// One row of the guide's table of an algorithm's keys.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyDoc {
    /// The key.
    pub key: &'static str,
    /// What values it allows ("a positive number", "an integer from 2 to 1000000").
    pub allowed: String,
    /// Its doc line: its meaning and default.
    pub doc: String,
}

impl<'a> Keys<'a> {
    /// The keys of `table` (the section without its `name`), for `d` parameters, from
    /// `origin` (named in errors).
    pub fn new(table: toml::Table, d: usize, origin: &'a str) -> Self {
        Keys { table, d, origin }
    }

    /// The number of parameters searched, d.
    pub fn dimension(&self) -> usize {
        self.d
    }

    /// Where the keys came from, for errors.
    pub fn origin(&self) -> &'a str {
        self.origin
    }

    /// Whether `key` is set.
    pub fn contains(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    /// Takes `key` out, read as `T`, if it is set; a value of another type is an error
    /// naming the key.
    pub fn take<T: DeserializeOwned>(&mut self, key: &str) -> Result<Option<T>, ConfigError> {
        let Some(value) = self.table.remove(key) else {
            return Ok(None);
        };
        T::deserialize(value)
            .map(Some)
            .map_err(|e| ConfigError::Schema {
                origin: self.origin.into(),
                message: format!("in `algorithm.{key}`: {}", first_line(&e)),
            })
    }

    /// The value of `key`, read as `T`, if it is set, leaving it in place.
    pub fn peek<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>, ConfigError> {
        let mut copy = Keys::new(toml::Table::new(), self.d, self.origin);
        if let Some(value) = self.table.get(key) {
            copy.table.insert(key.into(), value.clone());
        }
        copy.take(key)
    }

    /// The error of `key` = `value`, which should have been `expected`.
    pub fn invalid(&self, key: &str, value: impl std::fmt::Display, expected: &str) -> ConfigError {
        ConfigError::invalid(self.origin, &format!("algorithm.{key}"), &value, expected)
    }

    /// Fails on the first key no group took: `name`'s keys are `known`.
    pub fn finish(self, name: &str, known: &[KeyDoc]) -> Result<(), ConfigError> {
        match self.table.keys().next() {
            None => Ok(()),
            Some(key) => Err(unknown_key(self.origin, name, key, known)),
        }
    }
}

/// The error of a key `key` that algorithm `name` (whose keys are `known`) does not have.
pub(crate) fn unknown_key(origin: &str, name: &str, key: &str, known: &[KeyDoc]) -> ConfigError {
    let names: Vec<String> = known.iter().map(|k| format!("`{}`", k.key)).collect();
    ConfigError::Schema {
        origin: origin.into(),
        message: format!(
            "in `algorithm.{key}`: unknown key `{key}` of {name}, expected one of {}",
            names.join(", ")
        ),
    }
}

/// How a key of type `T` is read and checked.
pub trait Rule<T> {
    /// The key's value: as set in `keys` (taken out and checked), else `default()`.
    fn take(
        &self,
        keys: &mut Keys,
        key: &'static str,
        default: impl FnOnce() -> T,
    ) -> Result<T, ConfigError>;

    /// The key's rows of the table of keys (one, or a nested group's).
    fn docs(&self, key: &'static str, doc: &[&str]) -> Vec<KeyDoc>;
}

/// The doc comment's lines as one line.
fn join(doc: &[&str]) -> String {
    doc.iter().map(|l| l.trim()).collect::<Vec<_>>().join(" ")
}

/// A rule that checks one value read as `Raw`.
trait Check<T> {
    /// What is read.
    type Raw: DeserializeOwned + std::fmt::Display + Copy;
    /// The value, or what is allowed.
    fn check(&self, raw: Self::Raw) -> Option<T>;
    /// What is allowed, as the errors and the guide say it.
    fn allowed(&self) -> String;
}

macro_rules! rule_from_check {
    ($rule:ty, $t:ty) => {
        impl Rule<$t> for $rule {
            fn take(
                &self,
                keys: &mut Keys,
                key: &'static str,
                default: impl FnOnce() -> $t,
            ) -> Result<$t, ConfigError> {
                match keys.take::<<Self as Check<$t>>::Raw>(key)? {
                    None => Ok(default()),
                    Some(raw) => Check::<$t>::check(self, raw)
                        .ok_or_else(|| keys.invalid(key, raw, &Check::<$t>::allowed(self))),
                }
            }

            fn docs(&self, key: &'static str, doc: &[&str]) -> Vec<KeyDoc> {
                vec![KeyDoc {
                    key,
                    allowed: Check::<$t>::allowed(self),
                    doc: join(doc),
                }]
            }
        }
    };
}

/// An integer from the minimum to [`MAX_COUNT`].
#[derive(Clone, Copy, Debug)]
pub struct Count(pub i64);

impl Count {
    fn allowed(&self) -> String {
        format!("an integer from {} to {MAX_COUNT}", self.0)
    }
}

impl Check<usize> for Count {
    type Raw = i64;
    fn check(&self, raw: i64) -> Option<usize> {
        (self.0..=MAX_COUNT).contains(&raw).then_some(raw as usize)
    }
    fn allowed(&self) -> String {
        Count::allowed(self)
    }
}

impl Check<u64> for Count {
    type Raw = i64;
    fn check(&self, raw: i64) -> Option<u64> {
        (self.0..=MAX_COUNT).contains(&raw).then_some(raw as u64)
    }
    fn allowed(&self) -> String {
        Count::allowed(self)
    }
}

impl Check<Option<u64>> for Count {
    type Raw = i64;
    fn check(&self, raw: i64) -> Option<Option<u64>> {
        (self.0..=MAX_COUNT)
            .contains(&raw)
            .then_some(Some(raw as u64))
    }
    fn allowed(&self) -> String {
        Count::allowed(self)
    }
}

rule_from_check!(Count, usize);
rule_from_check!(Count, u64);
rule_from_check!(Count, Option<u64>);

/// A finite number between two ends, each open or closed.
#[derive(Clone, Copy, Debug)]
pub struct Number {
    /// The lower end.
    pub low: f64,
    /// The upper end (infinite for none).
    pub high: f64,
    /// Whether `low` itself is allowed.
    pub low_closed: bool,
    /// Whether `high` itself is allowed.
    pub high_closed: bool,
}

/// A number > 0.
pub const POSITIVE: Number = Number::new((0.0, f64::INFINITY), (false, false));
/// A number ≥ 0.
pub const NON_NEGATIVE: Number = Number::new((0.0, f64::INFINITY), (true, false));
/// A number in [0, 1].
pub const PROBABILITY: Number = Number::new((0.0, 1.0), (true, true));
/// A number in (0, 1].
pub const RATE: Number = Number::new((0.0, 1.0), (false, true));
/// A number in [0, 1), as Adam's β.
pub const DECAY: Number = Number::new((0.0, 1.0), (true, false));
/// Any finite number.
pub const FINITE: Number = Number::new((f64::NEG_INFINITY, f64::INFINITY), (false, false));

impl Number {
    /// The numbers from `low` to `high`, each end in or out as `closed` says.
    pub const fn new((low, high): (f64, f64), (low_closed, high_closed): (bool, bool)) -> Self {
        Number {
            low,
            high,
            low_closed,
            high_closed,
        }
    }
}

impl Check<f64> for Number {
    type Raw = f64;
    fn check(&self, v: f64) -> Option<f64> {
        let above = if self.low_closed {
            v >= self.low
        } else {
            v > self.low
        };
        let below = if self.high_closed {
            v <= self.high
        } else {
            v < self.high
        };
        (v.is_finite() && above && below).then_some(v)
    }

    fn allowed(&self) -> String {
        match (self.low, self.high.is_finite()) {
            (f64::NEG_INFINITY, false) => "a finite number".into(),
            (0.0, false) if !self.low_closed => "a positive number".into(),
            (low, false) if self.low_closed => format!("a number ≥ {low}"),
            (low, false) => format!("a number > {low}"),
            (low, _) => format!(
                "a number in {}{low}, {}{}",
                if self.low_closed { "[" } else { "(" },
                self.high,
                if self.high_closed { "]" } else { ")" }
            ),
        }
    }
}

rule_from_check!(Number, f64);

/// One of a type's values, as its name (an enumeration) or `true`/`false`; serde's
/// message names the values allowed.
#[derive(Clone, Copy, Debug)]
pub struct Choice;

impl<T: DeserializeOwned> Rule<T> for Choice {
    fn take(
        &self,
        keys: &mut Keys,
        key: &'static str,
        default: impl FnOnce() -> T,
    ) -> Result<T, ConfigError> {
        Ok(keys.take(key)?.unwrap_or_else(default))
    }

    fn docs(&self, key: &'static str, doc: &[&str]) -> Vec<KeyDoc> {
        let allowed = if std::any::type_name::<T>() == "bool" {
            "true or false"
        } else {
            "a name"
        };
        vec![KeyDoc {
            key,
            allowed: allowed.into(),
            doc: join(doc),
        }]
    }
}

/// The keys of a nested [`KeyGroup`], flattened into the section (its default is the
/// group's own).
#[derive(Clone, Copy, Debug)]
pub struct Group;

impl<T: KeyGroup> Rule<T> for Group {
    fn take(
        &self,
        keys: &mut Keys,
        _key: &'static str,
        _default: impl FnOnce() -> T,
    ) -> Result<T, ConfigError> {
        T::take_keys(keys)
    }

    fn docs(&self, _key: &'static str, _doc: &[&str]) -> Vec<KeyDoc> {
        T::key_docs()
    }
}

/// A set of keys declared by [`key_group!`](crate::key_group).
pub trait KeyGroup: Sized {
    /// Takes the group's keys out of `keys`, checked, each left out at its default.
    fn take_keys(keys: &mut Keys) -> Result<Self, ConfigError>;

    /// The group's rows of the table of keys, in order.
    fn key_docs() -> Vec<KeyDoc>;

    /// The group for `d` parameters with `keys` set and the rest at their defaults.
    ///
    /// # Panics
    /// If a key is unknown or its value not allowed (the callers pass their own
    /// constants).
    fn with(d: usize, keys: &[(&str, toml::Value)]) -> Self {
        let table = keys
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        let mut keys = Keys::new(table, d, "defaults");
        let group = Self::take_keys(&mut keys).expect("the keys given are allowed");
        keys.finish("the group", &Self::key_docs())
            .expect("the keys given are the group's");
        group
    }
}

/// Declares a struct of keys once: each field with its doc comment, its type, its default
/// (an expression that may use the dimension, bound to the name given after `for`, and the
/// fields above it) and its rule, then, after a comma, any `serde(…)` attribute of the
/// field:
///
/// ```text
/// key_group! {
///     /// The static parameters of xNES.
///     #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
///     pub struct XnesParams for d {
///         /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
///         population: usize = 4 + (3.0 * libm::log(d as f64)).floor() as usize; Count(2);
///     }
/// }
/// ```
///
/// It implements [`KeyGroup`] for the struct.
#[macro_export]
macro_rules! key_group {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident for $d:ident {
            $(
                $(#[doc = $doc:literal])+
                $field:ident : $ty:ty = $default:expr ; $rule:expr $(, serde($($serde:tt)*))? ;
            )*
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $(
                $(#[doc = $doc])+
                $(#[serde($($serde)*)])?
                pub $field: $ty,
            )*
        }

        impl $crate::keys::KeyGroup for $name {
            #[allow(unused_variables, clippy::redundant_closure)]
            fn take_keys(
                keys: &mut $crate::keys::Keys,
            ) -> Result<Self, $crate::validate::ConfigError> {
                let $d = keys.dimension();
                $(
                    let $field: $ty =
                        $crate::keys::Rule::<$ty>::take(&$rule, keys, stringify!($field), || $default)?;
                )*
                Ok($name { $($field),* })
            }

            fn key_docs() -> Vec<$crate::keys::KeyDoc> {
                let mut docs = Vec::new();
                $(
                    docs.extend($crate::keys::Rule::<$ty>::docs(
                        &$rule,
                        stringify!($field),
                        &[$($doc),+],
                    ));
                )*
                docs
            }
        }
    };
}
