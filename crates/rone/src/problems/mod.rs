//! The problems controllers are evolved on, behind one interface.
//!
//! An episode is a pure function of (controller parameters, conditions): a problem holds
//! no random generator, clock or mutable state, so serial and threaded evaluation agree
//! bit for bit.

pub mod car_racing;
pub mod classic;
pub mod double_pole;
pub mod external;
pub mod swarm;

use crate::net::Controller;
use crate::search::{Encoding, Genotype};
use crate::variation::{Conditions, VariationSpace};

/// Why an episode could not be run (a simulator that is missing, crashed or hung): the
/// run stops with it and no score is made up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct EpisodeError(pub String);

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
}
