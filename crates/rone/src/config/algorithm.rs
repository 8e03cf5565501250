//! The `[algorithm]` section: which optimizer, with which parameters. Every key is
//! optional; the defaults are each reference's, computed for the network's dimension d
//! (see each optimizer's docs), and the resolved values are written to a run's
//! `config.toml`.
//!
//! The algorithms and their keys come from one list ([`crate::registry`]); each declares
//! its keys once, in its own module ([`crate::key_group`]). `init_range` (distribution
//! methods): the initial centre is uniform in ±init_range (default 1, the paper's
//! section 2.4: "initialized in the range [−1.0, 1.0]"), the weights unbounded. SSS and
//! NEAT initialise and bound their weights by their `weight_range` (8).
//!
//! NEAT (`name = "neat"`) evolves its own networks, so an experiment with NEAT has no
//! `[controller]` section.

use super::schema::{Named, written_table};
use super::{ConfigError, parse_value, take_name};
use crate::keys::{KeyDoc, KeyGroup, Keys, unknown_key};
use crate::neat::population::{Neat, NeatParams};
use crate::net::NetworkSpec;
use crate::optim::AlgorithmEntry;
use crate::optim::Optimizer;
use crate::search::{AnySearch, Encoding};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// The `[algorithm]` section as written: the algorithm's `name` and the keys set, not yet
/// checked against their ranges (that needs d: [`AlgorithmConfig::resolve`]). It
/// serialises as the section, `name` first.
#[derive(Clone, Debug, PartialEq)]
pub struct AlgorithmConfig {
    name: String,
    keys: toml::Table,
}

impl Default for AlgorithmConfig {
    /// xNES with its defaults.
    fn default() -> Self {
        AlgorithmConfig {
            name: "xnes".into(),
            keys: toml::Table::new(),
        }
    }
}

/// Declares [`Algorithm`] and its dispatch from the list of [`crate::with_algorithms`].
macro_rules! algorithm_enum {
    ($($variant:ident : $ty:ty, $python:literal $(+ $extra:ident($extra_ty:ty))?;)*) => {
        /// An optimizer with every parameter resolved. It serialises to its `[algorithm]`
        /// section: `name`, then its keys in order.
        #[derive(Clone, Debug, PartialEq)]
        pub enum Algorithm {
            $(
                #[doc = concat!("The resolved keys of ", stringify!($variant), " (`rone.", $python, "` in Python).")]
                $variant(<$ty as AlgorithmEntry>::Settings),
            )*
            /// NEAT, which evolves its own networks.
            Neat(NeatParams),
        }

        impl Algorithm {
            /// The names of the algorithms, as `algorithm.name` takes them.
            pub const NAMES: &'static [&'static str] =
                &[$(<$ty as AlgorithmEntry>::NAME,)* "neat"];

            /// The vector algorithms' names and one-line summaries.
            pub const VECTOR_ALGORITHMS: &'static [(&'static str, &'static str)] =
                &[$((<$ty as AlgorithmEntry>::NAME, <$ty as AlgorithmEntry>::SUMMARY),)*];

            /// Its `algorithm.name`.
            pub fn name(&self) -> &'static str {
                match self {
                    $(Algorithm::$variant(_) => <$ty as AlgorithmEntry>::NAME,)*
                    Algorithm::Neat(_) => "neat",
                }
            }

            /// The one-line summary of algorithm `name` (what it is and its reference), if
            /// it is one.
            pub fn summary(name: &str) -> Option<&'static str> {
                match name {
                    $(<$ty as AlgorithmEntry>::NAME => Some(<$ty as AlgorithmEntry>::SUMMARY),)*
                    "neat" => Some(Neat::SUMMARY),
                    _ => None,
                }
            }

            /// The keys of algorithm `name` in order, if it is one: the rows of the
            /// guide's table of keys.
            pub fn key_docs(name: &str) -> Option<Vec<KeyDoc>> {
                match name {
                    $(<$ty as AlgorithmEntry>::NAME => {
                        Some(<<$ty as AlgorithmEntry>::Settings as KeyGroup>::key_docs())
                    })*
                    "neat" => Some(NeatParams::key_docs()),
                    _ => None,
                }
            }

            /// Whether algorithm `name` keeps a d×d matrix (xNES, CMA-ES).
            fn full_covariance(name: &str) -> bool {
                match name {
                    $(<$ty as AlgorithmEntry>::NAME => <$ty as AlgorithmEntry>::FULL_COVARIANCE,)*
                    _ => false,
                }
            }

            /// Algorithm `name` (one of [`Algorithm::NAMES`]) from its `keys`.
            fn take_keys(name: &str, keys: &mut Keys) -> Result<Self, ConfigError> {
                Ok(match name {
                    $(<$ty as AlgorithmEntry>::NAME => {
                        Algorithm::$variant(KeyGroup::take_keys(keys)?)
                    })*
                    _ => {
                        let params = NeatParams::take_keys(keys)?;
                        params.check_ranges(keys)?;
                        Algorithm::Neat(params)
                    }
                })
            }

            /// Candidates evaluated per generation (an evaluated centre included).
            pub fn candidates_per_generation(&self) -> usize {
                match self {
                    $(Algorithm::$variant(s) => <$ty as AlgorithmEntry>::candidates_per_generation(s),)*
                    Algorithm::Neat(params) => params.population,
                }
            }

            /// The keys `config.toml` leaves out.
            fn unwritten_keys(&self) -> &'static [&'static str] {
                match self {
                    $(Algorithm::$variant(s) => <$ty as AlgorithmEntry>::unwritten_keys(s),)*
                    Algorithm::Neat(_) => &[],
                }
            }

            /// The search of a vector algorithm for `d` parameters starting at `start`
            /// (the centre of a distribution, or every SSS parent), or, without it,
            /// initialised from `rng`; none for NEAT, which searches genomes. It
            /// serialises (the Python package's optimizers hold it).
            pub fn vector_search(
                &self,
                d: usize,
                start: Option<&[f64]>,
                rng: &mut Rng,
            ) -> Option<AnySearch> {
                match self {
                    $(Algorithm::$variant(s) => Some(AnySearch::from(<$ty as AlgorithmEntry>::search(s, d, start, rng))),)*
                    Algorithm::Neat(_) => None,
                }
            }
        }
    };
}

crate::with_algorithms!(algorithm_enum);

impl Serialize for Algorithm {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        macro_rules! named {
            ($($variant:ident : $ty:ty, $python:literal $(+ $extra:ident($extra_ty:ty))?;)*) => {
                match self {
                    $(Algorithm::$variant(settings) => Named { name: self.name(), keys: settings }.serialize(serializer),)*
                    Algorithm::Neat(settings) => Named { name: "neat", keys: settings }.serialize(serializer),
                }
            };
        }
        crate::with_algorithms!(named)
    }
}

impl Serialize for AlgorithmConfig {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(self.keys.len() + 1))?;
        map.serialize_entry("name", &self.name)?;
        for (key, value) in &self.keys {
            map.serialize_entry(key, value)?;
        }
        map.end()
    }
}

/// Read back from a file rone wrote (a report, a Python optimizer's state).
impl<'de> Deserialize<'de> for AlgorithmConfig {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let table = written_table(deserializer)?;
        AlgorithmConfig::from_table(table, "the saved [algorithm] section")
            .map_err(serde::de::Error::custom)
    }
}

impl AlgorithmConfig {
    /// The names of the algorithms.
    pub const NAMES: &'static [&'static str] = Algorithm::NAMES;

    /// The algorithm's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether the algorithm is NEAT, which evolves its own networks.
    pub fn is_neat(&self) -> bool {
        self.name == "neat"
    }

    /// The value of `key` as written, if it is set.
    pub fn get(&self, key: &str) -> Option<&toml::Value> {
        self.keys.get(key)
    }

    /// Sets `key` to `value` unless it is set.
    pub fn set_default(&mut self, key: &str, value: impl Into<toml::Value>) {
        self.keys.entry(key).or_insert_with(|| value.into());
    }

    /// Validates the section and resolves its defaults for dimension `d`; a generation of
    /// more than [`NetworkSpec::MAX_PARAMETERS`] numbers (λ·d) is refused.
    pub fn resolve(&self, d: usize, origin: &str) -> Result<Algorithm, ConfigError> {
        if Algorithm::full_covariance(&self.name) && d > MAX_FULL_COVARIANCE {
            let scalable: Vec<&str> = Algorithm::NAMES
                .iter()
                .copied()
                .filter(|&name| name != "neat" && !Algorithm::full_covariance(name))
                .collect();
            return Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "algorithm.name".into(),
                value: format!("{:?} for {d} parameters", self.name),
                expected: format!(
                    "at most {MAX_FULL_COVARIANCE} parameters for an algorithm that keeps a d×d \
                     matrix; {} scale to more",
                    scalable.join(", ")
                ),
            });
        }
        let mut keys = Keys::new(self.keys.clone(), d, origin);
        let algorithm = Algorithm::take_keys(&self.name, &mut keys)?;
        let known = Algorithm::key_docs(&self.name).expect("a known name");
        keys.finish(&self.name, &known)?;
        let lambda = algorithm.candidates_per_generation();
        if lambda.saturating_mul(d) > NetworkSpec::MAX_PARAMETERS {
            return Err(ConfigError::invalid(
                origin,
                "algorithm.population",
                &lambda,
                &format!(
                    "fewer candidates or parameters: {lambda} candidates of {d} parameters are \
                     more than {} numbers a generation",
                    NetworkSpec::MAX_PARAMETERS
                ),
            ));
        }
        Ok(algorithm)
    }

    /// The `[algorithm]` section from its TOML table (its `name` and its keys); a name or
    /// a key the algorithm does not have is an error.
    pub fn from_table(mut table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        let name = take_name(&mut table, "algorithm", "xnes", origin)?;
        let Some(known) = Algorithm::key_docs(&name) else {
            return Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "algorithm.name".into(),
                value: format!("{name:?}"),
                expected: format!("one of {}", Self::NAMES.join(", ")),
            });
        };
        if let Some(key) = table
            .keys()
            .find(|k| !known.iter().any(|doc| doc.key == *k))
        {
            return Err(unknown_key(origin, &name, key, &known));
        }
        Ok(AlgorithmConfig { name, keys: table })
    }

    /// The section `name = "<name>"` with `settings` of the form `key=value` (keys of the
    /// section, with or without the `algorithm.` prefix), as `rone functions` takes them;
    /// `origin` names where they came from in errors.
    pub fn from_settings(
        name: &str,
        settings: &[String],
        origin: &str,
    ) -> Result<Self, ConfigError> {
        let mut table = toml::Table::new();
        table.insert("name".into(), toml::Value::String(name.into()));
        for text in settings {
            let (key, value) = text.split_once('=').ok_or_else(|| ConfigError::Override {
                text: text.clone(),
                message: "expected key=value".into(),
            })?;
            let key = key.trim();
            let key = key.strip_prefix("algorithm.").unwrap_or(key);
            table.insert(key.into(), parse_value(value.trim()));
        }
        Self::from_table(table, origin)
    }
}

impl Algorithm {
    /// Whether the algorithm evolves its own networks (NEAT) rather than the parameter
    /// vector of a fixed one.
    pub fn evolves_topology(&self) -> bool {
        matches!(self, Algorithm::Neat(_))
    }

    /// The `[algorithm]` section with every value filled in.
    pub fn to_config(&self) -> AlgorithmConfig {
        let toml::Value::Table(mut keys) =
            toml::Value::try_from(self).expect("an algorithm always serialises")
        else {
            unreachable!("an algorithm serialises to a table")
        };
        let name = keys.remove("name").expect("an algorithm writes its name");
        for key in self.unwritten_keys() {
            keys.remove(*key);
        }
        AlgorithmConfig {
            name: name.as_str().expect("a name").into(),
            keys,
        }
    }

    /// The search for controllers of `encoding` (which
    /// [`Experiment`](super::Experiment) derives from this algorithm), its initial
    /// state drawn from `rng`.
    ///
    /// # Panics
    /// If NEAT is given a fixed network's encoding, or a vector optimizer NEAT's.
    pub fn search(&self, encoding: &Encoding, rng: &mut Rng) -> AnySearch {
        match (self, encoding) {
            (Algorithm::Neat(params), Encoding::Neat(spec)) => {
                AnySearch::Neat(Neat::new(spec.inputs, spec.outputs, params.clone(), rng))
            }
            (_, Encoding::Network(spec)) => self
                .vector_search(spec.parameter_count(), None, rng)
                .expect("a vector optimizer for a fixed network"),
            _ => panic!("a vector optimizer for NEAT's networks"),
        }
    }

    /// The vector optimizer for `d` parameters starting at `start` (the centre of a
    /// distribution, or every SSS parent), or, without it, initialised from `rng`;
    /// none for NEAT, which searches genomes.
    pub fn optimizer_from(
        &self,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
    ) -> Option<Box<dyn Optimizer>> {
        self.vector_search(d, start, rng)?.into_optimizer()
    }
}

/// The most parameters xNES and CMA-ES may search: each keeps d×d matrices (800 MB each
/// at this size).
pub const MAX_FULL_COVARIANCE: usize = 10_000;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Experiment;
    use crate::config::tests::error;
    use crate::neat::genome::WeightScheme;
    use crate::search::NeatSpec;

    #[test]
    fn every_algorithm_resolves_and_reloads_to_the_same_experiment() {
        for settings in [
            &["algorithm.name=xnes", "algorithm.variant=lab"][..],
            &["algorithm.name=snes"],
            &["algorithm.name=snes", "algorithm.variant=lab"],
            &["algorithm.name=cmaes"],
            &["algorithm.name=cmaes", "algorithm.active=true"],
            &["algorithm.name=cmaes", "algorithm.variant=lab"],
            &["algorithm.name=cmaes", "algorithm.evaluate_centre=true"],
            &["algorithm.name=sss", "algorithm.perturbation=gaussian"],
            &["algorithm.name=openai-es", "algorithm.weight_decay=0.005"],
            &["algorithm.name=openai-es", "controller.kind=lstm"],
            &["algorithm.name=neat", "algorithm.recurrent=false"],
        ] {
            let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
            let e = Experiment::load("", "t", &settings).unwrap();
            let again = Experiment::load(&e.to_toml(), "config.toml", &[]).unwrap();
            assert_eq!(e, again, "{settings:?}");
        }
        let e = Experiment::load("", "t", &["algorithm.name=cmaes".into()]).unwrap();
        let toml = e.to_toml();
        for key in [
            "c_sigma",
            "d_sigma",
            "c_c",
            "c_1",
            "c_mu",
            "eigen_interval",
            "active = false",
        ] {
            assert!(toml.contains(key), "config.toml lacks {key}:\n{toml}");
        }
        // Off, the centre's key stays out of config.toml (runs from before it read the
        // same); on, the centre is one more candidate a generation.
        assert!(!toml.contains("evaluate_centre"), "{toml}");
        let lambda = e.algorithm.candidates_per_generation();
        let settings = [
            "algorithm.name=cmaes".into(),
            "algorithm.evaluate_centre=true".into(),
        ];
        let centre = Experiment::load("", "t", &settings).unwrap();
        assert!(centre.to_toml().contains("evaluate_centre = true"));
        assert_eq!(centre.algorithm.candidates_per_generation(), lambda + 1);
    }

    #[test]
    fn neat_has_the_paper_defaults_and_no_controller_section() {
        let e = Experiment::load("[algorithm]\nname = \"neat\"\n", "t", &[]).unwrap();
        let Algorithm::Neat(params) = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(*params, crate::neat::population::NeatParams::default());
        assert_eq!(
            e.encoding,
            Encoding::Neat(NeatSpec {
                inputs: 3,
                outputs: 1,
                bias_input: 1.0
            })
        );
        let toml = e.to_toml();
        assert!(!toml.contains("[controller]"), "{toml}");
        for key in [
            "c3 = 0.4",
            "threshold = 3.0",
            "stagnation = 15",
            "weight_range = 8.0",
        ] {
            assert!(toml.contains(key), "config.toml lacks {key}:\n{toml}");
        }
        // Left out, init_range follows a smaller weight_range.
        let e = Experiment::load(
            "[algorithm]\nname = \"neat\"\nweight_range = 4.0\n",
            "t",
            &[],
        )
        .unwrap();
        let Algorithm::Neat(params) = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(params.genome.init_range, 4.0);
        let e = error(
            "[algorithm]\nname = \"neat\"\n[controller]\nhidden = 5\n",
            &[],
        );
        assert!(e.contains("NEAT") && e.contains("[controller]"), "{e}");
    }

    #[test]
    fn neat_reference_details_are_keys_left_out_of_config_toml_when_off() {
        let default = Experiment::load("[algorithm]\nname = \"neat\"\n", "t", &[]).unwrap();
        let toml = default.to_toml();
        for key in [
            "weight_scheme",
            "mate_average",
            "delta_coding",
            "stagnation_penalty",
        ] {
            assert!(!toml.contains(key), "{key} written while off:\n{toml}");
        }
        let text = "[algorithm]\nname = \"neat\"\nweight_scheme = \"reference\"\n\
                    mate_average = 0.4\ndelta_coding = 20\nstagnation_penalty = 0.01\n";
        let e = Experiment::load(text, "t", &[]).unwrap();
        let Algorithm::Neat(params) = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(params.genome.weight_scheme, WeightScheme::Reference);
        assert_eq!(
            (
                params.mate_average,
                params.delta_coding,
                params.stagnation_penalty
            ),
            (0.4, 20, 0.01)
        );
        let toml = e.to_toml();
        assert!(toml.contains("weight_scheme = \"reference\""), "{toml}");
        assert_eq!(Experiment::load(&toml, "t", &[]).unwrap(), e);
        let message = error(
            "[algorithm]\nname = \"neat\"\nweight_scheme = \"cold\"\n",
            &[],
        );
        assert!(
            message.contains("weight_scheme") && message.contains("reference"),
            "{message}"
        );
    }

    #[test]
    fn bad_algorithm_parameters_name_the_key_and_the_range() {
        for (settings, key, expected) in [
            (
                &["algorithm.population=1"][..],
                "algorithm.population",
                "from 2 to 1000000",
            ),
            (
                &[
                    "algorithm.name=cmaes",
                    "algorithm.population=10",
                    "algorithm.parents=11",
                ],
                "algorithm.parents",
                "at most the population λ = 10",
            ),
            (
                &["algorithm.sigma0=0"],
                "algorithm.sigma0",
                "a positive number",
            ),
            (
                &["algorithm.name=cmaes", "algorithm.sigma0=-1"],
                "algorithm.sigma0",
                "a positive number",
            ),
            (
                &["algorithm.name=sss", "algorithm.mutation_rate=1.5"],
                "algorithm.mutation_rate",
                "[0, 1]",
            ),
            (
                &["algorithm.name=sss", "algorithm.mutation_rate=-0.1"],
                "algorithm.mutation_rate",
                "[0, 1]",
            ),
            (
                &["algorithm.name=sss", "algorithm.parents=0"],
                "algorithm.parents",
                "from 1 to 1000000",
            ),
            (
                &["algorithm.name=openai-es", "algorithm.beta2=1.0"],
                "algorithm.beta2",
                "[0, 1)",
            ),
            (
                &[
                    "algorithm.name=cmaes",
                    "algorithm.variant=lab",
                    "algorithm.active=true",
                ],
                "algorithm.active",
                "lab",
            ),
            (
                &["algorithm.name=cmaes", "algorithm.c_1=2"],
                "algorithm.c_1",
                "(0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.population=1"],
                "algorithm.population",
                "from 2 to 1000000",
            ),
            (
                &["algorithm.name=neat", "algorithm.threshold=0"],
                "algorithm.threshold",
                "a positive number",
            ),
            (
                &["algorithm.name=neat", "algorithm.c3=-0.4"],
                "algorithm.c3",
                "≥ 0",
            ),
            (
                &["algorithm.name=neat", "algorithm.add_node=1.5"],
                "algorithm.add_node",
                "[0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.survival=0"],
                "algorithm.survival",
                "(0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.stagnation=0"],
                "algorithm.stagnation",
                "from 1 to 1000000",
            ),
            (
                &["algorithm.name=neat", "algorithm.weight_range=-8"],
                "algorithm.weight_range",
                "a positive number",
            ),
            (
                &["algorithm.name=neat", "algorithm.init_range=9"],
                "algorithm.init_range",
                "at most weight_range = 8",
            ),
            (
                &["algorithm.name=neat", "algorithm.bias_input=inf"],
                "algorithm.bias_input",
                "a finite number",
            ),
        ] {
            let e = error("", settings);
            assert!(e.contains(key) && e.contains(expected), "{settings:?}: {e}");
        }
        let e = error("", &["algorithm.variant=pybrain"]);
        assert!(
            e.contains("algorithm.variant")
                && e.contains("pybrain")
                && e.contains("textbook")
                && e.contains("lab"),
            "{e}"
        );
        let e = error("", &["algorithm.name=sss", "algorithm.sigma0=1"]);
        assert!(e.contains("sigma0") && e.contains("mutation_rate"), "{e}");
        let e = error("", &["algorithm.name=neat", "algorithm.delta=3"]);
        assert!(
            e.contains("algorithm.delta") && e.contains("threshold"),
            "{e}"
        );
    }
}
