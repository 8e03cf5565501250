//! The problems controllers are evolved on, behind one interface.
//!
//! An episode is a pure function of (controller parameters, conditions): a problem holds
//! no random generator, clock or mutable state, so serial and threaded evaluation agree
//! bit for bit.
//!
//! A problem lives in its own module: its [`Problem`] (episodes, and optionally a
//! replay) and its [`ProblemSection`] (the `[problem]` keys, its name, defaults and
//! checks). `with_problems!` below is the one list of problems, one line each; the
//! experiment file's `[problem]` section ([`crate::config::ProblemConfig`]) is built from
//! it.

pub mod car_racing;
pub mod classic;
pub mod double_pole;
pub mod external;
pub mod swarm;

use crate::net::Controller;
use crate::search::{Encoding, Genotype};
use crate::validate::InvalidKey;
use crate::variation::{Conditions, VariationSpace};

/// The list of problems: for each, its variant name in [`crate::config::ProblemConfig`]
/// and its section type (`module::Type`, which implements [`ProblemSection`]). The macro
/// passes the list to `$callback`, which builds from it what it needs.
macro_rules! with_problems {
    ($callback:ident) => {
        $callback! {
            DoublePole: double_pole::DoublePoleConfig;
            CarRacing: car_racing::CarRacingConfig;
            SwarmForaging: swarm::SwarmConfig;
            External: external::ExternalConfig;
        }
    };
}
pub(crate) use with_problems;

/// A problem's `[problem]` section: its keys (the type's fields, read with serde), its
/// name, its checks and defaults, and the problem it builds.
pub trait ProblemSection:
    Clone + std::fmt::Debug + PartialEq + serde::Serialize + serde::de::DeserializeOwned
{
    /// Its `problem.name`.
    const NAME: &'static str;
    /// The problem it builds.
    type Problem: Problem + 'static;

    /// The problem, ready to run episodes.
    fn build(&self) -> Self::Problem;

    /// Checks every value; on failure names the key and what is allowed.
    fn validate(&self) -> Result<(), InvalidKey>;

    /// The same section with every default that depends on other keys filled in (what
    /// a run's `config.toml` writes).
    fn resolved(&self) -> Self {
        self.clone()
    }

    /// The section of the same kind of problem with every key at its default, from
    /// which a controller file's description keeps only what differs; none for a
    /// problem without defaults, whose every key is described.
    fn defaults(&self) -> Option<Self>;
}

/// Why a problem cannot replay an episode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct NoReplay {
    /// Why, and where the episode can be seen instead.
    pub reason: &'static str,
}

/// Why an episode could not be run (a simulator that is missing, crashed or hung): the
/// run stops with it and no score is made up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{why}")]
pub struct EpisodeError {
    /// What went wrong, naming the simulator and what to do about it.
    pub why: String,
}

impl EpisodeError {
    /// The error of an episode that could not be run because of `why`.
    pub fn new(why: impl Into<String>) -> Self {
        EpisodeError { why: why.into() }
    }
}

/// A candidate controller: how it is encoded and its genotype.
#[derive(Clone, Copy, Debug)]
pub struct Candidate<'a> {
    /// The encoding of the run.
    pub encoding: &'a Encoding,
    /// The candidate's genotype.
    pub genotype: &'a Genotype,
}

impl<'a> Candidate<'a> {
    /// Its controller, reset.
    pub fn controller(&self) -> Box<dyn Controller + 'a> {
        self.encoding.controller(self.genotype)
    }
}

/// A task that scores a controller on one environmental condition per episode.
pub trait Problem: Sync {
    /// The environmental parameters that vary between episodes.
    fn variation_space(&self) -> &VariationSpace;

    /// Number of values the controller observes each step.
    fn observation_size(&self) -> usize;

    /// Number of values the controller sets each step.
    fn action_size(&self) -> usize;

    /// Scores `candidate` in one episode from each of `conditions`, into `scores` (one
    /// per condition; higher is better).
    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError>;

    /// At most how many episodes of one controller [`Problem::score`] should be given at
    /// once: enough to amortise building the controller (and, for lockstep episodes, to
    /// refill the lanes of episodes that end early). The evaluator cuts smaller blocks
    /// where it needs them to keep every thread busy.
    fn block_size(&self) -> usize {
        16
    }

    /// Whether episodes can run on this machine (a simulator outside this process
    /// installed, say), checked before a run's first episode.
    fn check(&self) -> Result<(), EpisodeError> {
        Ok(())
    }

    /// The episode from `conditions` of the controllers `make` builds (one per agent) as
    /// a replay: JSON with its `kind`, its `score` and its `frames`, which `rone replay`
    /// animates.
    fn replay<'c>(
        &self,
        make: &dyn Fn() -> Box<dyn Controller + 'c>,
        conditions: &Conditions,
    ) -> Result<serde_json::Value, NoReplay> {
        let _ = (make, conditions);
        Err(NoReplay {
            reason: "this problem has no replay",
        })
    }
}
