//! The controller file, format `rone-controller/1`: a JSON object that other tools can
//! read, holding everything needed to rebuild and re-run an evolved controller.
//!
//! ```json
//! {
//!   "format": "rone-controller/1",
//!   "problem": {"name": "double-pole", "variant": "extended"},
//!   "network": {"kind": "fully-recurrent", "inputs": 3, "hidden": 10, "outputs": 1,
//!               "activation": "tanh", "output_activation": "tanh"},
//!   "parameters": [0.12, -0.5, ...],
//!   "performance": 0.61, "fitness": 0.65, "generation": 812, "evaluations": 471000,
//!   "seed": 1
//! }
//! ```
//!
//! - `problem`: the problem's name and variant and every parameter that differs from
//!   that variant's default (keys as in the experiment file's `[problem]` section).
//! - `network`: the shape; `parameters` the flat vector in the layout of [`crate::net`].
//!
//! A NEAT controller has, in place of `network` and `parameters`, NEAT's interface, the
//! genome and the order its neurons are evaluated in (see [`crate::neat::network`]):
//!
//! ```json
//! {
//!   "network": {"kind": "neat", "inputs": 3, "outputs": 1, "bias_input": 1.0},
//!   "genome": {
//!     "nodes": [{"id": 0, "kind": "input"}, …, {"id": 3, "kind": "bias"},
//!               {"id": 4, "kind": "output"}, {"id": 9, "kind": "hidden"}],
//!     "connections": [{"innovation": 0, "from": 0, "to": 4, "weight": 1.3,
//!                      "enabled": true}, …]
//!   },
//!   "activation_order": [9, 4]
//! }
//! ```
//!
//! Node ids: the inputs 0…I−1, the bias I, the outputs I+1…I+O, then hidden neurons;
//! nodes are listed by id and connections by innovation number. `activation_order` is
//! derived from the genome (a reader checks that it matches): each step, the listed
//! neurons are computed in that order, a connection from a neuron later in the order
//! (or from itself) reading its value of the previous step.
//! - `performance`: its aggregated score (the mean, unless `method.aggregation` says
//!   otherwise) on the run's post-evaluation conditions; `fitness`: the same on the
//!   evaluation conditions of its generation; `generation` (from 0) and
//!   `evaluations` (episodes used by the run when it was found); `seed`: the run's seed.

use crate::aggregation::ScoreSummary;
pub use crate::body::{
    ControllerBody, NeatController, NeatKind, NeatNetworkSpec, NetworkController,
};
use crate::config::{ProblemConfig, describe_schema_error};
use crate::eval::{Evaluator, threads_or_cores};
use crate::files::{CONTROLLER_LIMIT, FileKind, ReadError, read_text};
use crate::problems::{EpisodeError, Problem};
use crate::variation::Conditions;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag of this version.
pub const FORMAT: &str = "rone-controller/1";

/// A controller file rone wrote (of this format version or another): its JSON starts
/// with the format tag.
pub const CONTROLLER_KIND: FileKind =
    FileKind::starting_with("a controller file", "{\n  \"format\": \"rone-controller/");

/// A saved controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The problem it was evolved on (see the module docs).
    pub problem: serde_json::Value,
    /// The network and its genotype.
    #[serde(flatten)]
    pub body: ControllerBody,
    /// Aggregated score on the post-evaluation conditions (`null` in the file when it is
    /// not a number: JSON holds no NaN).
    #[serde(deserialize_with = "nan_if_null")]
    pub performance: f64,
    /// Aggregated score on its generation's evaluation conditions (`null` likewise).
    #[serde(deserialize_with = "nan_if_null")]
    pub fitness: f64,
    /// The generation it was born in, from 0.
    pub generation: u64,
    /// Episodes the run had used when it was found.
    pub evaluations: u64,
    /// The run's master seed.
    pub seed: u64,
}

/// A score that a file holds as `null` when it is NaN (serde_json writes a NaN so).
fn nan_if_null<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}

/// The keys a controller file may hold (a fixed network's or a NEAT network's).
const KEYS: [&str; 11] = [
    "format",
    "problem",
    "network",
    "parameters",
    "genome",
    "activation_order",
    "performance",
    "fitness",
    "generation",
    "evaluations",
    "seed",
];

/// A hint for a JSON error at a NaN or an infinity, which JSON cannot hold.
fn non_finite_hint(text: &str, error: &serde_json::Error) -> &'static str {
    let at = text
        .lines()
        .nth(error.line().saturating_sub(1))
        .and_then(|line| line.get(error.column().saturating_sub(1)..))
        .unwrap_or_default()
        .trim_start_matches('-');
    let number_out_of_range = error.to_string().starts_with("number out of range");
    if number_out_of_range || at.starts_with("NaN") || at.starts_with("Infinity") {
        " (every number must be finite: JSON holds no NaN or infinity)"
    } else {
        ""
    }
}

/// Why a controller file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The file is not a controller of this format.
    #[error("{path}: not a {FORMAT} controller file: {message}")]
    Format {
        /// The file.
        path: String,
        /// What was wrong.
        message: String,
    },
}

impl ControllerFile {
    /// Reads and checks the controller at `path`: its format tag, problem, and that the
    /// parameter vector fits the network.
    pub fn read(path: &Path) -> Result<(Self, ProblemConfig), ControllerError> {
        let text = read_text(path, "a controller file", CONTROLLER_LIMIT)?;
        Self::from_text(&text, &path.display().to_string())
    }

    /// The controller in `text` (from the file `name`), checked as [`ControllerFile::read`]
    /// checks it.
    pub fn from_text(text: &str, name: &str) -> Result<(Self, ProblemConfig), ControllerError> {
        let name = name.to_string();
        let format = |message: String| ControllerError::Format {
            path: name.clone(),
            message,
        };
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| format(format!("invalid JSON: {e}{}", non_finite_hint(text, &e))))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(format(format!("its format is {other:?}"))),
            None => return Err(format("it has no \"format\" field".into())),
        }
        if let Some(object) = value.as_object()
            && let Some(key) = object.keys().find(|k| !KEYS.contains(&k.as_str()))
        {
            return Err(format(format!(
                "unknown key {key:?}: a controller file holds {}",
                KEYS.join(", ")
            )));
        }
        // The body on its own first, so that an error names its key (inside the
        // untagged body, serde would only say that no kind of body matched).
        let neat = value.pointer("/network/kind").and_then(|k| k.as_str()) == Some("neat");
        let describe = |e| format(describe_schema_error(e, ""));
        if neat {
            serde_path_to_error::deserialize::<_, NeatController>(&value).map_err(describe)?;
        } else {
            serde_path_to_error::deserialize::<_, NetworkController>(&value).map_err(describe)?;
        }
        let file: ControllerFile = serde_path_to_error::deserialize(value).map_err(describe)?;
        let problem =
            ProblemConfig::deserialize(&file.problem).map_err(|e| format(e.to_string()))?;
        file.body.check().map_err(|e| format(e.to_string()))?;
        let built = problem.build();
        let encoding = file.body.encoding();
        if (built.observation_size(), built.action_size())
            != (encoding.inputs(), encoding.outputs())
        {
            return Err(format(format!(
                "its network has {} inputs and {} outputs, but the problem has {} and {}",
                encoding.inputs(),
                encoding.outputs(),
                built.observation_size(),
                built.action_size()
            )));
        }
        Ok((file, problem))
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a controller always serialises")
    }

    /// The controller's scores on `episodes` conditions of `problem` drawn from the
    /// stream `("eval", 0)` of `seed`: the episodes of `rone eval --seed`.
    pub fn scores(
        &self,
        problem: &dyn Problem,
        seed: u64,
        episodes: usize,
        evaluator: &Evaluator,
    ) -> Result<Vec<f64>, EpisodeError> {
        let conditions = problem.variation_space().eval_conditions(seed, episodes);
        self.scores_on(problem, &conditions, evaluator)
    }

    /// The controller's scores on `conditions` of `problem`, one per condition.
    pub fn scores_on(
        &self,
        problem: &dyn Problem,
        conditions: &[Conditions],
        evaluator: &Evaluator,
    ) -> Result<Vec<f64>, EpisodeError> {
        let returns = evaluator.evaluate(
            problem,
            &self.body.encoding(),
            &[self.body.genotype()],
            conditions,
        )?;
        Ok(returns.row(0).to_vec())
    }
}

/// A saved controller post-evaluated on fresh conditions of its problem: what
/// `rone eval` prints (its fields in alphabetical order, as the JSON has them).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// The controller file.
    pub controller: String,
    /// Every episode, in order (with `each`): its conditions, in the order of
    /// `parameters`, its episode seed and its score.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub each: Option<Vec<EpisodeScore>>,
    /// Episodes run.
    pub episodes: usize,
    /// The highest score.
    pub max: f64,
    /// The lowest score.
    pub min: f64,
    /// The names of the conditions' values (with `each`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Vec<String>>,
    /// The mean score.
    pub performance: f64,
    /// The problem, as the file describes it.
    pub problem: serde_json::Value,
    /// The seed of the conditions.
    pub seed: u64,
    /// The scores' standard deviation (population).
    pub std: f64,
}

/// One episode of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeScore {
    /// The values of its conditions, one per parameter of the variation space.
    pub conditions: Vec<f64>,
    /// Its seed for randomness inside the episode.
    pub episode_seed: u64,
    /// Its score.
    pub score: f64,
}

/// Why a saved controller could not be evaluated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerEvaluationError {
    /// The controller file could not be used.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// No episodes, or too many, were asked for.
    #[error("{episodes} episodes: from 1 to {max}", max = crate::config::MAX_EPISODES)]
    Episodes {
        /// The episodes asked for.
        episodes: usize,
    },
    /// The evaluation threads could not be started.
    #[error("cannot start the evaluation threads: {why}")]
    Threads {
        /// Why they could not.
        why: String,
    },
    /// An episode could not be run.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
}

/// Post-evaluates the controller at `path` on `episodes` conditions of its problem from
/// `seed` (see [`ControllerFile::scores`]) on `threads` threads (0: one per core), with
/// `each` episode's conditions and score too.
pub fn evaluate(
    path: &Path,
    episodes: usize,
    seed: u64,
    threads: usize,
    each: bool,
) -> Result<Evaluation, ControllerEvaluationError> {
    if !(1..=crate::config::MAX_EPISODES as usize).contains(&episodes) {
        return Err(ControllerEvaluationError::Episodes { episodes });
    }
    let threads = threads_or_cores(threads)
        .map_err(|e| ControllerEvaluationError::Threads { why: e.to_string() })?;
    let (controller, problem_config) = ControllerFile::read(path)?;
    let problem = problem_config.build();
    let evaluator = Evaluator::new(threads)
        .map_err(|e| ControllerEvaluationError::Threads { why: e.to_string() })?;
    problem.check()?;
    let space = problem.variation_space();
    let conditions = space.eval_conditions(seed, episodes);
    let scores = controller.scores_on(problem.as_ref(), &conditions, &evaluator)?;
    let every_episode = each.then(|| {
        conditions
            .into_iter()
            .zip(&scores)
            .map(|(conditions, &score)| EpisodeScore {
                conditions: conditions.values,
                episode_seed: conditions.episode_seed,
                score,
            })
            .collect()
    });
    let parameters = each.then(|| space.parameters.iter().map(|p| p.name.clone()).collect());
    let scores = ScoreSummary::of(&scores);
    Ok(Evaluation {
        controller: path.display().to_string(),
        each: every_episode,
        episodes: scores.episodes,
        max: scores.max,
        min: scores.min,
        parameters,
        performance: scores.mean,
        problem: controller.problem,
        seed,
        std: scores.std,
    })
}
