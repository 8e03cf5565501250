//! Optimizers in the ask/tell form: an optimizer proposes candidates and is told their
//! fitness; it never runs an episode. The run loop owns evaluation, post-evaluation,
//! budgets and records, once for every algorithm.
//!
//! Fitness is maximised everywhere; a NaN or infinite fitness ranks below every finite
//! one ([`shaping::ranking`]).
//!
//! The algorithms, each after one reference cited in its module: [`cmaes`] (CMA-ES),
//! [`xnes`] (xNES), [`snes`] (sNES), [`sss`] (the stochastic steady state (μ+μ)
//! strategy), [`openai_es`] (OpenAI-ES) and [`pgpe`] (PGPE with ClipUp); [`restarts`] restarts CMA-ES with a growing
//! population (IPOP, BIPOP). Where the paper's lab code differs from the
//! reference, the lab's form is a [`Variant`].

pub mod cmaes;
mod entry;
pub mod linalg;
pub mod openai_es;
pub mod pgpe;
pub mod restarts;
pub mod shaping;
pub mod snes;
pub mod sss;
pub mod xnes;

use crate::seed::Rng;
use serde::{Deserialize, Serialize};

pub use cmaes::{Cmaes, CmaesParams};
pub use entry::{AlgorithmEntry, Centred};
pub use openai_es::{OpenAiEs, OpenAiEsParams};
pub use pgpe::{Pgpe, PgpeParams};
pub use restarts::{
    MaybeRestarting, Restart, RestartParams, RestartStateError, RestartStrategy, Restarting,
    Termination,
};
pub use snes::{Snes, SnesParams};
pub use sss::{Mutation, Sss, SssParams};
pub use xnes::{Xnes, XnesParams};

/// An evolutionary algorithm over real-valued genomes, asked for a generation's
/// candidates and told their fitness (maximised).
///
/// An ask/tell loop with CMA-ES on a test function, −‖x − 1‖² in 10 dimensions; every
/// generation draws from its own named stream of the seed, so the loop is reproducible:
///
/// ```
/// use rone::optim::{Cmaes, CmaesParams, Optimizer, Variant};
/// use rone::seed::stream;
///
/// let n = 10;
/// let mut cmaes = Cmaes::new(vec![0.0; n], CmaesParams::defaults(n, Variant::Textbook));
/// let fitness = |x: &[f64]| -x.iter().map(|v| (v - 1.0).powi(2)).sum::<f64>();
/// let mut best = f64::NEG_INFINITY;
/// for generation in 0..400 {
///     let candidates = cmaes.ask(&mut stream(1, "ask", generation));
///     let scores: Vec<f64> = candidates.iter().map(|x| fitness(x)).collect();
///     best = scores.iter().copied().fold(best, f64::max);
///     cmaes.tell(&scores);
/// }
/// assert!(best > -1e-8, "the optimum is 0: {best}");
/// assert!(cmaes.step_size() < 1e-3);
/// ```
pub trait Optimizer: Send {
    /// The candidates of the next generation, drawing any randomness from `rng`.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>>;

    /// Updates the search from the fitness (maximised) of the candidates of the last
    /// [`ask`](Optimizer::ask), in the same order.
    fn tell(&mut self, fitness: &[f64]);

    /// The current overall step size (σ for the distribution methods, the mean
    /// mutation size for SSS).
    fn step_size(&self) -> f64;

    /// A candidate to evaluate beside the population on the same conditions and that
    /// may be chosen as the generation's best, but is not told (the centre of a
    /// distribution, when the algorithm evaluates it). None by default.
    fn extra_candidate(&self) -> Option<Vec<f64>> {
        None
    }

    /// The restarts so far, for a search that restarts ([`restarts`]); none by default.
    fn restarts(&self) -> &[Restart] {
        &[]
    }

    /// The centre of the search distribution (a mean, OpenAI-ES's and PGPE's centre);
    /// none for a search that keeps a population instead (SSS), the default.
    fn centre(&self) -> Option<&[f64]> {
        None
    }

    /// The step size of each coordinate, for a separable search (sNES, PGPE); none by
    /// default.
    fn step_sizes(&self) -> Option<&[f64]> {
        None
    }
}

/// A boxed optimizer is one (a search state that is boxed for its size, as a restarting
/// CMA-ES).
impl<T: Optimizer + ?Sized> Optimizer for Box<T> {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        (**self).ask(rng)
    }

    fn tell(&mut self, fitness: &[f64]) {
        (**self).tell(fitness)
    }

    fn step_size(&self) -> f64 {
        (**self).step_size()
    }

    fn extra_candidate(&self) -> Option<Vec<f64>> {
        (**self).extra_candidate()
    }

    fn restarts(&self) -> &[Restart] {
        (**self).restarts()
    }

    fn centre(&self) -> Option<&[f64]> {
        (**self).centre()
    }

    fn step_sizes(&self) -> Option<&[f64]> {
        (**self).step_sizes()
    }
}

/// The default population of the NES and CMA-ES for `d` parameters, `4 + ⌊3 ln d⌋`.
pub fn default_population(d: usize) -> usize {
    4 + (3.0 * libm::log(d as f64)).floor() as usize
}

/// Which form of an algorithm to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The algorithm as its reference prints it (the default).
    #[default]
    Textbook,
    /// The form in the paper's lab code, where it differs; see each algorithm's docs.
    Lab,
}

impl From<Variant> for toml::Value {
    fn from(variant: Variant) -> Self {
        toml::Value::String(
            match variant {
                Variant::Textbook => "textbook",
                Variant::Lab => "lab",
            }
            .into(),
        )
    }
}

/// The mirrored pairs of a generation: for each direction ε (a column of `noise`, as
/// long as `centre`), `centre + δ` then `centre − δ`, where δ_i = `offset(i, ε_i)`.
pub(crate) fn mirrored_pairs(
    centre: &[f64],
    noise: &[f64],
    offset: impl Fn(usize, f64) -> f64,
) -> Vec<Vec<f64>> {
    noise
        .chunks(centre.len())
        .flat_map(|eps| {
            let delta: Vec<f64> = eps.iter().enumerate().map(|(i, &e)| offset(i, e)).collect();
            let plus = centre.iter().zip(&delta).map(|(m, x)| m + x).collect();
            let minus = centre.iter().zip(&delta).map(|(m, x)| m - x).collect();
            [plus, minus]
        })
        .collect()
}

/// `columns` standard-normal vectors of length `rows`, as a column-major matrix.
pub(crate) fn standard_normal_matrix(rng: &mut Rng, rows: usize, columns: usize) -> Vec<f64> {
    crate::seed::standard_normals(rng, rows * columns)
}
