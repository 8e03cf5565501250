//! The `[problem]` section: which problem, chosen by `problem.name`, with its keys. Each
//! problem's keys, name, defaults and checks are its own section type's, in its module
//! of [`crate::problems`] (its [`ProblemSection`]); the one list of problems,
//! `with_problems!` in [`crate::problems`], makes this section's choice among them: the
//! names, the reading, the checks, the building and the description for a controller
//! file.

use super::schema::{Named, written_table};
use super::{ConfigError, deserialize_section, take_name};
use crate::problems::{Problem, ProblemSection};
use serde::{Deserialize, Serialize};

/// Declares [`ProblemConfig`] and its dispatch from the list of problems.
macro_rules! problem_enum {
    ($($variant:ident : $module:ident :: $section:ident;)*) => {
        /// The `[problem]` section, chosen by `problem.name`. It serialises as the
        /// section: `name`, then the problem's keys.
        #[derive(Clone, Debug, PartialEq)]
        pub enum ProblemConfig {
            $(
                #[doc = concat!(
                    "The section of [`", stringify!($section), "`](crate::problems::",
                    stringify!($module), "::", stringify!($section), ")."
                )]
                $variant(crate::problems::$module::$section),
            )*
        }

        impl ProblemConfig {
            /// The names of the problems, as `problem.name` takes them.
            pub const NAMES: &'static [&'static str] =
                &[$(<crate::problems::$module::$section as ProblemSection>::NAME,)*];

            /// Its `problem.name`.
            pub fn name(&self) -> &'static str {
                match self {
                    $(ProblemConfig::$variant(_) => {
                        <crate::problems::$module::$section as ProblemSection>::NAME
                    })*
                }
            }

            /// The `[problem]` section from its TOML `table` (from `origin`, named in
            /// errors); its values are checked by [`ProblemConfig::from_checked_table`].
            pub fn from_table(mut table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
                let default = ProblemConfig::default();
                let name = take_name(&mut table, "problem", default.name(), origin)?;
                let body = toml::Value::Table(table);
                match name.as_str() {
                    $(<crate::problems::$module::$section as ProblemSection>::NAME => Ok(
                        ProblemConfig::$variant(deserialize_section(body, "problem.", origin)?),
                    ),)*
                    other => Err(ConfigError::invalid(
                        origin,
                        "problem.name",
                        &format_args!("{other:?}"),
                        &format!("one of {}", Self::NAMES.join(", ")),
                    )),
                }
            }

            /// The same problem with its defaults filled in.
            pub fn resolved(&self) -> Self {
                match self {
                    $(ProblemConfig::$variant(c) => ProblemConfig::$variant(c.resolved()),)*
                }
            }

            /// The problem, ready to run episodes.
            pub fn build(&self) -> Box<dyn Problem> {
                match self {
                    $(ProblemConfig::$variant(c) => Box::new(c.build()),)*
                }
            }

            /// The same kind of problem with every key at its default, if it has defaults.
            fn defaults(&self) -> Option<Self> {
                match self {
                    $(ProblemConfig::$variant(c) => c.defaults().map(ProblemConfig::$variant),)*
                }
            }

            pub(super) fn validate(&self, origin: &str) -> Result<(), ConfigError> {
                match self {
                    $(ProblemConfig::$variant(c) => c.validate(),)*
                }
                .map_err(|invalid| ConfigError::Invalid {
                    origin: origin.into(),
                    key: format!("problem.{}", invalid.key),
                    value: invalid.value,
                    expected: invalid.expected,
                })
            }
        }

        impl Serialize for ProblemConfig {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                match self {
                    $(ProblemConfig::$variant(config) => {
                        Named { name: self.name(), keys: config }.serialize(serializer)
                    })*
                }
            }
        }
    };
}

crate::problems::with_problems!(problem_enum);

impl Default for ProblemConfig {
    /// The extended double pole.
    fn default() -> Self {
        ProblemConfig::DoublePole(Default::default())
    }
}

/// Read back from a file rone wrote (a controller file's `problem`, in JSON); errors name
/// the key (`problem.…`).
impl<'de> Deserialize<'de> for ProblemConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let table = written_table(deserializer)?;
        Self::from_table(table, "").map_err(|e| serde::de::Error::custom(e.detail()))
    }
}

impl ProblemConfig {
    /// The `[problem]` section from its TOML table, its values checked as an
    /// experiment's are (the Python package's environments take one).
    pub fn from_checked_table(table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        let problem = Self::from_table(table, origin)?;
        problem.validate(origin)?;
        Ok(problem)
    }

    /// The description saved with a controller: the name, the variant and every
    /// parameter that differs from its default (every key of a problem without
    /// defaults, such as an external one).
    pub fn description(&self) -> serde_json::Value {
        let object = |config: &ProblemConfig| match serde_json::to_value(config) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => unreachable!("a problem serialises to a JSON object"),
        };
        let Some(defaults) = self.defaults() else {
            return serde_json::Value::Object(object(self));
        };
        let defaults = object(&defaults);
        let mut this = object(&self.resolved());
        this.retain(|key, value| {
            key == "name" || key == "variant" || defaults.get(key) != Some(value)
        });
        serde_json::Value::Object(this)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Experiment;

    #[test]
    fn description_keeps_only_non_defaults() {
        let e = Experiment::load("", "t", &["problem.pole1_mass=0.5".into()]).unwrap();
        let d = e.file.problem.description();
        assert_eq!(
            d,
            serde_json::json!({"name": "double-pole", "variant": "extended", "pole1_mass": 0.5})
        );
        let back: ProblemConfig = serde_json::from_value(d).unwrap();
        assert_eq!(back.resolved(), e.file.problem);
    }

    #[test]
    fn bad_car_keys_are_refused_with_the_key() {
        let load = |problem: &str| {
            Experiment::load(
                &format!("[problem]\nname = \"car-racing\"\n{problem}\n"),
                "car.toml",
                &[],
            )
        };
        let e = load("episode_step = 5").unwrap_err().to_string();
        assert!(e.contains("car.toml") && e.contains("episode_step"), "{e}");
        let e = load("max_damage = 0").unwrap_err().to_string();
        assert!(
            e.contains("problem.max_damage") && e.contains("at least 1"),
            "{e}"
        );
        let e = load("timeout = -1.0").unwrap_err().to_string();
        assert!(e.contains("problem.timeout"), "{e}");
        let e = load("setup = \"fast\"").unwrap_err().to_string();
        assert!(e.contains("setup") && e.contains("inferno"), "{e}");
        let e = load("off_track_penalty = \"none\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("squared-fraction"), "{e}");
        let experiment = load("episode_steps = 1000").unwrap();
        assert_eq!(
            (experiment.encoding.inputs(), experiment.encoding.outputs()),
            (12, 2)
        );
    }

    /// CartPole-v1 as rone.evolve describes it.
    const CARTPOLE: &str = "[problem]\nname = \"external\"\nenvironment = \"CartPole-v1\"\n\
        observations = 4\nactions = 2\nparameters = [\n\
        { name = \"length\", low = 0.25, high = 0.75 },\n\
        { name = \"masspole\", low = 0.05, high = 0.2 },\n]\n";

    #[test]
    fn an_external_problem_takes_its_sizes_and_space_from_the_section() {
        let e = Experiment::load(CARTPOLE, "cartpole.toml", &[]).unwrap();
        let network = e.encoding.network().unwrap();
        assert_eq!((network.inputs, network.outputs), (4, 2));
        let problem = e.file.problem.build();
        let names: Vec<&str> = problem
            .variation_space()
            .parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        assert_eq!(names, ["length", "masspole"]);
        assert_eq!(
            Experiment::load(&e.to_toml(), "config.toml", &[]).unwrap(),
            e
        );
        let why = problem.check().unwrap_err().to_string();
        assert!(
            why.contains("rone.evolve") && why.contains("CartPole-v1"),
            "{why}"
        );
    }

    #[test]
    fn bad_external_sections_name_the_key() {
        let error = |text: &str| {
            Experiment::load(text, "x.toml", &[])
                .unwrap_err()
                .to_string()
        };
        let e = error(&CARTPOLE.replace("actions = 2", "actions = 0"));
        assert!(e.contains("problem.actions") && e.contains("from 1"), "{e}");
        let e = error(&CARTPOLE.replace("high = 0.2", "high = 0.01"));
        assert!(
            e.contains("problem.parameters") && e.contains("masspole"),
            "{e}"
        );
        let e = error(&CARTPOLE.replace("masspole", "length"));
        assert!(e.contains("each name once"), "{e}");
        let e = error(&CARTPOLE.replace("observations = 4\n", ""));
        assert!(e.contains("observations"), "{e}");
        let e = error(&CARTPOLE.replace("low = 0.25", "low = 0.25, step = 1"));
        assert!(e.contains("step"), "{e}");
    }
}
