//! The `[run]` section: the master seed, the evaluation threads and how often a
//! checkpoint is written, none of which but the seed changes a result.

use super::ConfigError;
use serde::{Deserialize, Serialize};

/// The `[run]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// The master seed of every random stream (1).
    pub seed: u64,
    /// Evaluation threads; 0 = one per core (0). Results do not depend on it.
    pub threads: i64,
    /// A checkpoint is written every this many generations; 0 = not by count
    /// (CHECKPOINT_EVERY). Results do not depend on it.
    pub checkpoint_every: i64,
    /// A checkpoint is written at the end of the first generation this many seconds of
    /// wall time after the last one; 0 = not by time (CHECKPOINT_SECONDS). Results do
    /// not depend on it.
    pub checkpoint_seconds: f64,
}

/// The default of `run.checkpoint_every`.
pub const CHECKPOINT_EVERY: i64 = 0;
/// The default of `run.checkpoint_seconds`.
pub const CHECKPOINT_SECONDS: f64 = 60.0;

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            seed: 1,
            threads: 0,
            checkpoint_every: CHECKPOINT_EVERY,
            checkpoint_seconds: CHECKPOINT_SECONDS,
        }
    }
}

impl RunConfig {
    /// Checks every value.
    pub(super) fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let invalid = |key: &str, value: &dyn std::fmt::Display, expected: &str| {
            Err(ConfigError::invalid(origin, key, value, expected))
        };
        if self.threads < 0 {
            return invalid("run.threads", &self.threads, "0 (one per core) or more");
        }
        if let Err(e) = crate::eval::threads_or_cores(self.threads as usize) {
            return invalid(
                "run.threads",
                &self.threads,
                &format!(
                    "at most {} (four for each of this machine's {} cores), or 0 for one per \
                     core; when resuming a run of a larger machine, give --threads",
                    e.max, e.cores
                ),
            );
        }
        if self.seed > i64::MAX as u64 {
            return invalid(
                "run.seed",
                &self.seed,
                "a seed from 0 to 9223372036854775807 (TOML's integers are signed 64-bit)",
            );
        }
        if self.checkpoint_every < 0 {
            return invalid(
                "run.checkpoint_every",
                &self.checkpoint_every,
                "0 (not by count) or a number of generations",
            );
        }
        let seconds = self.checkpoint_seconds;
        if !(seconds.is_finite() && seconds >= 0.0) {
            return invalid(
                "run.checkpoint_seconds",
                &seconds,
                "0 (not by time) or a number of seconds",
            );
        }
        Ok(())
    }

    /// The evaluation threads: `threads`, or one per core for 0 (checked by
    /// [`RunConfig::validate`]).
    pub(super) fn resolved_threads(&self) -> usize {
        crate::eval::threads_or_cores(self.threads as usize).unwrap_or_else(|e| e.max)
    }
}
