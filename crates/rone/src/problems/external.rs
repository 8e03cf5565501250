//! A problem whose episodes run outside the library (`problem.name = "external"`): the
//! experiment names the environment, its sizes and its variation space, and whoever
//! runs the experiment supplies the episodes through an [`crate::eval::Episodes`]. The
//! Python package's `rone.evolve` runs rone's method this way on any Gymnasium
//! environment, its episodes in Python worker processes; the run loop, the schedule of
//! conditions, the checkpoints and the run folder stay the library's.
//!
//! On its own the problem has no episodes: `rone run` and `rone eval` of such an
//! experiment or controller stop, before any episode, with an error that says where
//! its episodes run.

use super::{Candidate, EpisodeError, NoReplay, Problem, ProblemSection};
use crate::net::Controller;
use crate::validate::InvalidKey;
use crate::variation::{Conditions, Parameter, VariationSpace};
use serde::{Deserialize, Serialize};

/// The `[problem]` section of an external problem (`name = "external"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalConfig {
    /// What the environment is (a Gymnasium id, say), for the record.
    pub environment: String,
    /// Values the controller observes each step.
    pub observations: u64,
    /// Values the controller sets each step.
    pub actions: u64,
    /// The environmental parameters varied between episodes, in the order of a
    /// condition's values (none: every episode differs only by its episode seed).
    #[serde(default)]
    pub parameters: Vec<Parameter>,
}

/// The most values a controller of an external problem observes or sets.
const MAX_SIZE: u64 = 1 << 20;

impl ProblemSection for ExternalConfig {
    const NAME: &'static str = "external";
    type Problem = External;

    fn build(&self) -> External {
        External::new(self)
    }

    /// None: every key of an external problem is its own.
    fn defaults(&self) -> Option<Self> {
        None
    }

    /// Checks every value.
    fn validate(&self) -> Result<(), InvalidKey> {
        if self.environment.trim().is_empty() {
            return Err(InvalidKey::new(
                "environment",
                format!("{:?}", self.environment),
                "the environment's name",
            ));
        }
        for (key, size) in [
            ("observations", self.observations),
            ("actions", self.actions),
        ] {
            if !(1..=MAX_SIZE).contains(&size) {
                return Err(InvalidKey::new(
                    key,
                    size.to_string(),
                    format!("from 1 to {MAX_SIZE}"),
                ));
            }
        }
        for (i, p) in self.parameters.iter().enumerate() {
            let value = || {
                format!(
                    "{{ name = {:?}, low = {}, high = {} }}",
                    p.name, p.low, p.high
                )
            };
            if p.name.trim().is_empty() || self.parameters[..i].iter().any(|q| q.name == p.name) {
                return Err(InvalidKey::new(
                    "parameters",
                    value(),
                    "parameters with names, each name once",
                ));
            }
            if !(p.low.is_finite() && p.high.is_finite() && p.low <= p.high) {
                return Err(InvalidKey::new(
                    "parameters",
                    value(),
                    "finite ranges with low ≤ high",
                ));
            }
        }
        Ok(())
    }
}

/// An external problem: its sizes and variation space, no episodes of its own.
#[derive(Clone, Debug)]
pub struct External {
    environment: String,
    observations: usize,
    actions: usize,
    space: VariationSpace,
}

impl External {
    /// The problem of `config` (validated).
    pub fn new(config: &ExternalConfig) -> Self {
        External {
            environment: config.environment.clone(),
            observations: config.observations as usize,
            actions: config.actions as usize,
            space: VariationSpace {
                parameters: config.parameters.clone(),
            },
        }
    }

    /// The error of running one of its episodes here.
    fn elsewhere(&self) -> EpisodeError {
        EpisodeError::new(format!(
            "problem.name = \"external\" ({}): its episodes run where the environment is, \
             in Python through rone.evolve, not in rone itself",
            self.environment
        ))
    }
}

impl Problem for External {
    fn variation_space(&self) -> &VariationSpace {
        &self.space
    }

    fn observation_size(&self) -> usize {
        self.observations
    }

    fn action_size(&self) -> usize {
        self.actions
    }

    fn score(&self, _: Candidate<'_>, _: &[Conditions], _: &mut [f64]) -> Result<(), EpisodeError> {
        Err(self.elsewhere())
    }

    fn check(&self) -> Result<(), EpisodeError> {
        Err(self.elsewhere())
    }

    fn replay<'c>(
        &self,
        _: &dyn Fn() -> Box<dyn Controller + 'c>,
        _: &Conditions,
    ) -> Result<serde_json::Value, NoReplay> {
        Err(NoReplay {
            reason: "its environment is outside rone (problem.name = \"external\"); \
                     replay it where it runs, in Python",
        })
    }
}
