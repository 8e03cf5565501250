//! The problems controllers are evolved on, behind one interface.
//!
//! An episode is a pure function of (controller parameters, conditions): a problem holds
//! no random generator, clock or mutable state, so serial and threaded evaluation agree
//! bit for bit. A problem is asked for a *block* of episodes of one genome at a time, so
//! that a problem can run the block in lockstep (several episodes per instruction)
//! without any change to the run loop or the evaluator.

pub mod classic;
pub mod double_pole;

use crate::net::{Controller, Network, NetworkSpec};
use crate::variation::{Conditions, VariationSpace};

/// A task that scores a controller on one environmental condition per episode.
pub trait Problem: Sync {
    /// The environmental parameters that vary between episodes.
    fn variation_space(&self) -> &VariationSpace;

    /// Number of values the controller observes each step.
    fn observation_size(&self) -> usize;

    /// Number of values the controller sets each step.
    fn action_size(&self) -> usize;

    /// Runs one episode of `controller` (already reset) from `conditions`; returns its
    /// score (higher is better).
    fn episode(&self, controller: &mut dyn Controller, conditions: &Conditions) -> f64;

    /// Runs one episode per condition for the genome `params` of shape `spec`, writing
    /// the scores into `scores` (same length as `conditions`). The default runs them one
    /// after the other; a problem may override it to run them in lockstep.
    fn episodes(
        &self,
        spec: &NetworkSpec,
        params: &[f64],
        conditions: &[Conditions],
        scores: &mut [f64],
    ) {
        let mut network = Network::new(*spec, params);
        for (score, condition) in scores.iter_mut().zip(conditions) {
            network.reset();
            *score = self.episode(&mut network, condition);
        }
    }
}
