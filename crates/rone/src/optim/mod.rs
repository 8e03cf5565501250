//! Optimizers in the ask/tell form: an optimizer proposes candidates and is told their
//! fitness; it never runs an episode. The run loop owns evaluation, post-evaluation,
//! budgets and records, once for every algorithm.
//!
//! Fitness is maximised everywhere; a NaN or infinite fitness ranks below every finite
//! one ([`shaping::ranking`]).

pub mod shaping;
pub mod xnes;

use crate::seed::Rng;

pub use xnes::{Xnes, XnesParams};

/// An evolutionary algorithm over real-valued genomes.
pub trait Optimizer: Send {
    /// The candidates of the next generation, drawing any randomness from `rng`.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>>;

    /// Updates the search from the fitness (maximised) of the candidates of the last
    /// [`ask`](Optimizer::ask), in the same order.
    fn tell(&mut self, fitness: &[f64]);

    /// The current overall step size (σ for the distribution methods).
    fn step_size(&self) -> f64;
}
