//! The experiment file: TOML with the sections `[problem]`, `[controller]`,
//! `[algorithm]`, `[method]` and `[run]`, each read by its own module with its defaults
//! and checks side by side ([`problem`], [`controller`], [`algorithm`], [`method`],
//! [`run`]; the `--set` overrides in `set`). Every key is optional, with the default
//! given on its field; unknown keys are refused. Loading has two stages: the TOML text
//! (with any `section.key=value` overrides applied) becomes an [`ExperimentFile`], which
//! is then validated and resolved (every default filled in, derived values computed)
//! into an [`Experiment`]. The resolved file is what a run writes to its `config.toml`.
//!
//! The problems and networks know nothing of this file: the arrows run from here down
//! to them (their validation vocabulary is [`crate::validate`]'s).

pub mod algorithm;
pub mod controller;
pub mod method;
pub mod problem;
pub mod run;
mod schema;
mod set;

pub use crate::keys::MAX_COUNT;
pub use crate::validate::{
    Allowed, ConfigError, InvalidKey, UnknownName, first_outside, from_name,
};
pub use algorithm::{Algorithm, AlgorithmConfig, MAX_FULL_COVARIANCE};
pub use controller::ControllerConfig;
pub use method::{MAX_EPISODES, MethodConfig, PostEvaluation};
pub use problem::ProblemConfig;
pub use run::{CHECKPOINT_EVERY, CHECKPOINT_SECONDS, RunConfig};
pub(crate) use schema::{
    describe_schema_error, describe_toml_error, deserialize_section, take_name,
};
pub(crate) use set::parse_value;

use crate::aggregation::Aggregation;
use crate::search::{AnySearch, Encoding, NeatSpec};
use crate::seed::stream;
use crate::variation::Sampling;
use serde::{Deserialize, Serialize};

/// An experiment file as written, before validation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentFile {
    /// What to solve.
    pub problem: ProblemConfig,
    /// The network (none with NEAT, which evolves its own).
    pub controller: Option<ControllerConfig>,
    /// The optimizer.
    pub algorithm: AlgorithmConfig,
    /// The robust-optimization method.
    pub method: MethodConfig,
    /// Seed and threads.
    pub run: RunConfig,
}

/// A validated experiment with every default resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The resolved file: what `config.toml` holds.
    pub file: ExperimentFile,
    /// How genotypes become controllers: the network's shape, or NEAT's interface.
    pub encoding: Encoding,
    /// The optimizer's resolved parameters.
    pub algorithm: Algorithm,
    /// NEE.
    pub nee: usize,
    /// NVE.
    pub nve: usize,
    /// F.
    pub frequency: f64,
    /// The episode budget.
    pub budget: u64,
    /// Test episodes at the end.
    pub test_episodes: usize,
    /// The aggregation of episode scores.
    pub aggregation: Aggregation,
    /// The sampling of the evaluation and post-evaluation matrices.
    pub sampling: Sampling,
    /// What is post-evaluated.
    pub post_evaluation: PostEvaluation,
    /// Evaluation threads (≥ 1).
    pub threads: usize,
    /// The master seed.
    pub seed: u64,
}

/// The embedded default experiment, the one `rone run` runs without a file.
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../../../examples/default.toml");

impl ExperimentFile {
    /// Parses the TOML `text` (from `origin`, named in errors) with `overrides` of the
    /// form `section.key=value` applied on top.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            origin: origin.into(),
            message: describe_toml_error(&e, text),
        })?;
        for text in overrides {
            set::apply_override(&mut table, text)?;
        }
        // The sections chosen by a name are read on their own, so that an error names
        // its key's full path (serde loses it inside a tagged enum).
        let section = |table: &mut toml::Table, name: &str| match table.remove(name) {
            Some(toml::Value::Table(t)) => Ok(Some(t)),
            Some(_) => Err(ConfigError::Schema {
                origin: origin.into(),
                message: format!("`{name}` must be a section ([{name}])"),
            }),
            None => Ok(None),
        };
        let problem = section(&mut table, "problem")?;
        let algorithm = section(&mut table, "algorithm")?;
        let mut file: ExperimentFile = deserialize_section(toml::Value::Table(table), "", origin)?;
        if let Some(t) = problem {
            file.problem = ProblemConfig::from_table(t, origin)?;
        }
        if let Some(t) = algorithm {
            file.algorithm = AlgorithmConfig::from_table(t, origin)?;
        }
        Ok(file)
    }

    /// Validates every value and fills in every default.
    pub fn resolve(&self, origin: &str) -> Result<Experiment, ConfigError> {
        let m = &self.method;
        m.validate(origin)?;
        self.run.validate(origin)?;
        self.problem.validate(origin)?;
        let problem = self.problem.resolved();
        let built = problem.build();
        let (inputs, outputs) = (built.observation_size(), built.action_size());
        let (controller, encoding, algorithm) = if self.algorithm.is_neat() {
            if self.controller.is_some() {
                return Err(ConfigError::Schema {
                    origin: origin.into(),
                    message: "NEAT evolves its own networks: an experiment with \
                              algorithm.name = \"neat\" has no [controller] section"
                        .into(),
                });
            }
            let algorithm = self.algorithm.resolve(0, origin)?;
            let Algorithm::Neat(params) = &algorithm else {
                unreachable!("a NEAT section resolves to NEAT")
            };
            let encoding = Encoding::Neat(NeatSpec {
                inputs,
                outputs,
                bias_input: params.bias_input,
            });
            (None, encoding, algorithm)
        } else {
            let controller = self.controller.clone().unwrap_or_default();
            let network = controller.network(inputs, outputs, origin)?;
            let algorithm = self.algorithm.resolve(network.parameter_count(), origin)?;
            (Some(controller), Encoding::Network(network), algorithm)
        };
        let lambda = algorithm.candidates_per_generation();
        m.check_budget(lambda, origin)?;
        let threads = self.run.resolved_threads();
        let file = ExperimentFile {
            problem,
            controller,
            algorithm: algorithm.to_config(),
            method: m.clone(),
            run: RunConfig {
                threads: threads as i64,
                ..self.run.clone()
            },
        };
        Ok(Experiment {
            file,
            encoding,
            algorithm,
            nee: m.nee as usize,
            nve: m.nve as usize,
            frequency: m.frequency,
            budget: m.budget as u64,
            test_episodes: m.test_episodes as usize,
            aggregation: m.aggregation,
            sampling: m.sampling,
            post_evaluation: m.post_evaluation,
            threads,
            seed: self.run.seed,
        })
    }
}

impl Experiment {
    /// Loads the experiment in `text` (from `origin`) with `overrides` applied.
    pub fn load(text: &str, origin: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        ExperimentFile::parse(text, origin, overrides)?.resolve(origin)
    }

    /// The resolved experiment as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file).expect("an experiment always serialises")
    }

    /// The search, with its initial state drawn from the stream `("init", 0)`.
    pub fn search(&self) -> AnySearch {
        self.algorithm
            .search(&self.encoding, &mut stream(self.seed, "init", 0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::NetworkKind;

    #[test]
    fn empty_file_gives_the_defaults() {
        let e = Experiment::load("", "test", &[]).unwrap();
        assert_eq!(e.encoding.network().unwrap().parameter_count(), 165);
        assert_eq!((e.nee, e.nve, e.frequency), (20, 200, 1.0));
        assert!(e.to_toml().contains("name = \"double-pole\""));
    }

    #[test]
    fn resolved_file_reloads_to_the_same_experiment() {
        let e = Experiment::load("", "test", &["problem.variant=classic-markov".into()]).unwrap();
        let again = Experiment::load(&e.to_toml(), "config.toml", &[]).unwrap();
        assert_eq!(e, again);
        assert_eq!(e.encoding.network().unwrap().inputs, 6);
    }

    #[test]
    fn overrides_apply_with_and_without_quotes() {
        let e = Experiment::load(
            "[method]\nnee = 5\n",
            "t",
            &[
                "method.budget=200000".into(),
                "controller.kind=\"elman\"".into(),
                "method.frequency=0.1".into(),
            ],
        )
        .unwrap();
        assert_eq!((e.budget, e.nee, e.frequency), (200_000, 5, 0.1));
        assert_eq!(e.encoding.network().unwrap().kind, NetworkKind::Elman);
    }

    pub(super) fn error(text: &str, overrides: &[&str]) -> String {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Experiment::load(text, "exp.toml", &overrides)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn unknown_keys_are_named_with_the_allowed_ones() {
        let e = error("[method]\nnees = 3\n", &[]);
        assert!(
            e.contains("exp.toml") && e.contains("nees") && e.contains("`nee`"),
            "{e}"
        );
        let e = error("[problem]\nmass = 3\n", &[]);
        assert!(e.contains("mass") && e.contains("pole1_mass"), "{e}");
        let e = error("", &["runs.seed=3"]);
        assert!(e.contains("runs") && e.contains("method"), "{e}");
        let e = error("[algorithm]\nname = \"nope\"\n", &[]);
        assert!(e.contains("nope") && e.contains("xnes"), "{e}");
    }

    #[test]
    fn bad_values_are_refused() {
        assert!(error("[method]\nnee = \"x\"\n", &[]).contains("method.nee"));
        for (key, value) in [
            ("method.nee", "0"),
            ("method.nve", "0"),
            ("method.budget", "-5"),
            ("method.frequency", "1.5"),
            ("method.frequency", "-0.1"),
            ("problem.pole1_mass", "-1.0"),
            ("method.aggregation", "median"),
            ("method.aggregation", "cvar:0"),
            ("method.sampling", "sobol"),
        ] {
            let e = error("", &[&format!("{key}={value}")]);
            assert!(e.contains(key) && e.contains("expected"), "{e}");
        }
        let e = Experiment::load(
            "[method]\naggregation = \"quantile:0.1\"\nsampling = \"latin-hypercube\"\n",
            "t",
            &[],
        )
        .unwrap();
        assert_eq!(e.aggregation, Aggregation::Quantile(0.1));
        assert_eq!(e.sampling, Sampling::LatinHypercube);
        assert!(e.to_toml().contains("aggregation = \"quantile:0.1\""));
        assert_eq!(
            Experiment::load(&e.to_toml(), "config.toml", &[]).unwrap(),
            e
        );
        assert!(error("[method\n", &[]).contains("not valid TOML"));
        assert!(error("", &["budget"]).contains("section.key=value"));
        // No hidden neurons: a perceptron or a recurrent output layer, not an Elman
        // network or an LSTM.
        for kind in ["elman", "lstm"] {
            let e = error(
                "",
                &[&format!("controller.kind={kind}"), "controller.hidden=0"],
            );
            assert!(e.contains("controller.hidden") && e.contains(kind), "{e}");
        }
        let e = Experiment::load(
            "",
            "t",
            &[
                "controller.kind=feed-forward".into(),
                "controller.hidden=0".into(),
            ],
        )
        .unwrap();
        assert_eq!(e.encoding.network().unwrap().parameter_count(), 4);
    }
}
