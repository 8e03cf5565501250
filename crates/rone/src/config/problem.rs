//! The `[problem]` section: which problem, chosen by `problem.name`, with its keys. Each
//! problem's keys, defaults and checks are its own configuration type's (in
//! [`crate::problems`]); this section chooses among them, builds the problem, and
//! describes it for a controller file.

use super::{ConfigError, deserialize_section, take_name};
use crate::problems::Problem;
use crate::problems::car_racing::{CarRacing, CarRacingConfig};
use crate::problems::double_pole::{DoublePole, DoublePoleConfig};
use crate::problems::external::{External, ExternalConfig};
use crate::problems::swarm::{SwarmConfig, SwarmForaging};
use serde::{Deserialize, Serialize};

/// The `[problem]` section, chosen by `problem.name`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum ProblemConfig {
    /// Double-pole balancing (`double-pole`, the default).
    DoublePole(DoublePoleConfig),
    /// Car racing in TORCS (`car-racing`).
    CarRacing(CarRacingConfig),
    /// Swarm foraging (`swarm-foraging`).
    SwarmForaging(SwarmConfig),
    /// An environment outside rone (`external`), whose episodes whoever runs the
    /// experiment supplies (the Python package's `rone.evolve`).
    External(ExternalConfig),
}

impl Default for ProblemConfig {
    fn default() -> Self {
        ProblemConfig::DoublePole(DoublePoleConfig::default())
    }
}

impl ProblemConfig {
    /// The `[problem]` section from its TOML table.
    pub(super) fn from_table(mut table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        let name = take_name(&mut table, "problem", "double-pole", origin)?;
        let body = toml::Value::Table(table);
        match name.as_str() {
            "double-pole" => Ok(ProblemConfig::DoublePole(deserialize_section(
                body, "problem.", origin,
            )?)),
            "car-racing" => Ok(ProblemConfig::CarRacing(deserialize_section(
                body, "problem.", origin,
            )?)),
            "swarm-foraging" => Ok(ProblemConfig::SwarmForaging(deserialize_section(
                body, "problem.", origin,
            )?)),
            "external" => Ok(ProblemConfig::External(deserialize_section(
                body, "problem.", origin,
            )?)),
            other => Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "problem.name".into(),
                value: format!("{other:?}"),
                expected: "double-pole, car-racing, swarm-foraging or external (rone.evolve's)"
                    .into(),
            }),
        }
    }

    /// The `[problem]` section from its TOML table, its values checked as an
    /// experiment's are (the Python package's environments take one).
    pub fn from_checked_table(table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        let problem = Self::from_table(table, origin)?;
        problem.validate(origin)?;
        Ok(problem)
    }

    /// The same problem with its defaults filled in.
    pub fn resolved(&self) -> Self {
        match self {
            ProblemConfig::DoublePole(c) => ProblemConfig::DoublePole(c.resolved()),
            ProblemConfig::CarRacing(c) => ProblemConfig::CarRacing(c.clone()),
            ProblemConfig::SwarmForaging(c) => ProblemConfig::SwarmForaging(c.clone()),
            ProblemConfig::External(c) => ProblemConfig::External(c.clone()),
        }
    }

    /// The problem, ready to run episodes.
    pub fn build(&self) -> Box<dyn Problem> {
        match self {
            ProblemConfig::DoublePole(c) => Box::new(DoublePole::new(c)),
            ProblemConfig::CarRacing(c) => Box::new(CarRacing::new(c)),
            ProblemConfig::SwarmForaging(c) => Box::new(SwarmForaging::new(c)),
            ProblemConfig::External(c) => Box::new(External::new(c)),
        }
    }

    /// The description saved with a controller: the name, the variant and every
    /// parameter that differs from the variant's default (every key of an external
    /// problem, which has no defaults).
    pub fn description(&self) -> serde_json::Value {
        let defaults = match self {
            ProblemConfig::External(_) => {
                return serde_json::to_value(self).expect("a problem serialises");
            }
            ProblemConfig::DoublePole(c) => {
                ProblemConfig::DoublePole(DoublePoleConfig::for_variant(c.variant))
            }
            ProblemConfig::CarRacing(_) => ProblemConfig::CarRacing(CarRacingConfig::default()),
            ProblemConfig::SwarmForaging(_) => ProblemConfig::SwarmForaging(SwarmConfig::default()),
        };
        let object = |config: &ProblemConfig| match serde_json::to_value(config) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => unreachable!("a problem serialises to a JSON object"),
        };
        let defaults = object(&defaults);
        let mut this = object(&self.resolved());
        this.retain(|key, value| {
            key == "name" || key == "variant" || defaults.get(key) != Some(value)
        });
        serde_json::Value::Object(this)
    }

    pub(super) fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        match self {
            ProblemConfig::DoublePole(c) => c.validate(),
            ProblemConfig::CarRacing(c) => c.validate(),
            ProblemConfig::SwarmForaging(c) => c.validate(),
            ProblemConfig::External(c) => c.validate(),
        }
        .map_err(|invalid| ConfigError::Invalid {
            origin: origin.into(),
            key: format!("problem.{}", invalid.key),
            value: invalid.value,
            expected: invalid.expected,
        })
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
