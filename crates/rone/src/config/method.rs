//! The `[method]` section: the paper's robust-optimization method (NEE, NVE, F, the
//! budget, the final test), and rone's choices beside it (the aggregation of episode
//! scores, the sampling of the condition matrices, what is post-evaluated), with their
//! defaults and checks.

use super::ConfigError;
use crate::aggregation::Aggregation;
use crate::variation::Sampling;
use serde::{Deserialize, Serialize};

/// The `[method]` section: the paper's robust-optimization method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MethodConfig {
    /// NEE, evaluation episodes per candidate (20).
    pub nee: i64,
    /// NVE, post-evaluation episodes of each generation's best (200).
    pub nve: i64,
    /// F in [0, 1]: the evaluation conditions change every round(1/F) generations,
    /// never for 0 (1).
    pub frequency: f64,
    /// Episodes allowed, evaluation plus post-evaluation (2,000,000).
    pub budget: i64,
    /// Fresh test episodes of the chosen controller at the end, outside the budget (1000).
    pub test_episodes: i64,
    /// How a candidate's episode scores become its fitness, and the post-evaluated
    /// best's its performance: `mean` (default), `min`, `quantile:q`, `cvar:a` or
    /// `mean-minus-std:k` (see [`crate::aggregation`]).
    pub aggregation: Aggregation,
    /// How the evaluation and post-evaluation matrices are drawn: `uniform` (default,
    /// the paper) or `latin-hypercube`.
    pub sampling: Sampling,
    /// What is post-evaluated: each generation's `best` (default, the paper), or every
    /// candidate of the `last-generation` at the end.
    pub post_evaluation: PostEvaluation,
}

/// What the method post-evaluates (`method.post_evaluation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PostEvaluation {
    /// Each generation's best, on the NVE conditions (the paper).
    #[default]
    Best,
    /// Every candidate of the last generation, at the end of the run.
    LastGeneration,
}

impl Default for MethodConfig {
    fn default() -> Self {
        MethodConfig {
            nee: 20,
            nve: 200,
            frequency: 1.0,
            budget: 2_000_000,
            test_episodes: 1000,
            aggregation: Aggregation::Mean,
            sampling: Sampling::Uniform,
            post_evaluation: PostEvaluation::Best,
        }
    }
}

/// The most episodes `method.nee`, `method.nve` and `method.test_episodes` may be, and
/// `rone eval --episodes`.
pub const MAX_EPISODES: i64 = 1_000_000;

/// The most episodes one generation may hold (λ·NEE, and λ·NVE when the last
/// generation is post-evaluated): a score matrix of 800 MB.
pub const MAX_GENERATION_EPISODES: u64 = 100_000_000;

impl MethodConfig {
    /// Checks every value, but not that the budget holds a generation (see
    /// [`MethodConfig::check_budget`]).
    pub(super) fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let invalid = |key: &str, value: &dyn std::fmt::Display, expected: &str| {
            Err(ConfigError::invalid(origin, key, value, expected))
        };
        if !(1..=MAX_EPISODES).contains(&self.nee) {
            return invalid(
                "method.nee",
                &self.nee,
                "from 1 to 1000000 evaluation episodes",
            );
        }
        if !(1..=MAX_EPISODES).contains(&self.nve) {
            return invalid(
                "method.nve",
                &self.nve,
                "from 1 to 1000000 post-evaluation episodes",
            );
        }
        if !(0.0..=1.0).contains(&self.frequency) {
            return invalid(
                "method.frequency",
                &self.frequency,
                "a frequency F in [0, 1]",
            );
        }
        if self.budget < 1 {
            return invalid(
                "method.budget",
                &self.budget,
                "a positive number of episodes",
            );
        }
        if !(0..=MAX_EPISODES).contains(&self.test_episodes) {
            return invalid(
                "method.test_episodes",
                &self.test_episodes,
                "from 0 to 1000000 episodes",
            );
        }
        Ok(())
    }

    /// Checks that the budget holds at least one generation of `lambda` candidates.
    pub(super) fn check_budget(&self, lambda: usize, origin: &str) -> Result<(), ConfigError> {
        let per_candidate = match self.post_evaluation {
            PostEvaluation::Best => self.nee,
            PostEvaluation::LastGeneration => self.nee.max(self.nve),
        };
        let matrix = (lambda as u64).saturating_mul(per_candidate as u64);
        if matrix > MAX_GENERATION_EPISODES {
            return Err(ConfigError::invalid(
                origin,
                "method.nee",
                &self.nee,
                &format!(
                    "fewer episodes a generation: {lambda} candidates × {per_candidate} \
                     episodes are more than the {MAX_GENERATION_EPISODES} one generation may hold"
                ),
            ));
        }
        let (generation, formula) = match self.post_evaluation {
            PostEvaluation::Best => (
                lambda * self.nee as usize + self.nve as usize,
                "λ·NEE + NVE",
            ),
            PostEvaluation::LastGeneration => (
                lambda * (self.nee + self.nve) as usize,
                "λ·(NEE + NVE) with post_evaluation = \"last-generation\"",
            ),
        };
        if self.budget < generation as i64 {
            return Err(ConfigError::invalid(
                origin,
                "method.budget",
                &self.budget,
                &format!("at least one generation's episodes, {formula} = {generation}"),
            ));
        }
        Ok(())
    }
}
