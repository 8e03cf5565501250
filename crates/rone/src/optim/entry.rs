//! What a vector algorithm of rone's list ([`crate::registry`]) says of itself: its
//! [`AlgorithmEntry`], and [`Centred`], the settings every distribution method shares.

use crate::keys::{KeyDoc, KeyGroup, Keys, NON_NEGATIVE, Rule};
use crate::seed::Rng;
use crate::validate::ConfigError;
use rand::RngExt as _;
use serde::Serialize;

/// A vector algorithm of the list: what the `[algorithm]` section, the run and the
/// Python package need of it.
pub trait AlgorithmEntry {
    /// Its `algorithm.name`.
    const NAME: &'static str;
    /// What it is and its reference, in one line (the CLI's help, the Python docs).
    const SUMMARY: &'static str;
    /// Its resolved keys: what `config.toml` writes after `name`, in order.
    type Settings: KeyGroup + Clone + std::fmt::Debug + PartialEq + Serialize;
    /// Whether it keeps a d×d matrix, so that d is bounded by
    /// [`MAX_FULL_COVARIANCE`](crate::config::MAX_FULL_COVARIANCE).
    const FULL_COVARIANCE: bool = false;

    /// Candidates evaluated per generation (an evaluated centre included).
    fn candidates_per_generation(settings: &Self::Settings) -> usize;

    /// The search it starts: itself, or, for an algorithm that may restart, a
    /// [`MaybeRestarting`](super::MaybeRestarting) of itself (a run's search state, `AnySearch`, is made from it).
    type Search;

    /// The search of `d` parameters from `start` (the centre of a distribution, every
    /// parent of a population) or, without one, from the algorithm's own initialisation
    /// drawn from `rng`.
    fn search(
        settings: &Self::Settings,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
    ) -> Self::Search;

    /// The keys `config.toml` leaves out for these settings (none but for CMA-ES with
    /// restarts, whose λ-dependent keys are each run's own).
    fn unwritten_keys(_settings: &Self::Settings) -> &'static [&'static str] {
        &[]
    }
}

/// The settings of a distribution method: its parameters and the initial centre's range.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Centred<P> {
    /// The optimizer's parameters.
    #[serde(flatten)]
    pub params: P,
    /// Half-width of the initial centre's uniform range.
    pub init_range: f64,
}

impl<P: KeyGroup> KeyGroup for Centred<P> {
    fn take_keys(keys: &mut Keys) -> Result<Self, ConfigError> {
        Ok(Centred {
            params: P::take_keys(keys)?,
            init_range: NON_NEGATIVE.take(keys, "init_range", || 1.0)?,
        })
    }

    fn key_docs() -> Vec<KeyDoc> {
        let mut docs = P::key_docs();
        docs.extend(Rule::<f64>::docs(
            &NON_NEGATIVE,
            "init_range",
            &[
                "Half-width of the initial centre's uniform range; default 1 (the paper's \
               section 2.4: \"initialized in the range [−1.0, 1.0]\").",
            ],
        ));
        docs
    }
}

impl<P: Clone> Centred<P> {
    /// The search `new` makes of the initial centre ([`Centred::centre`]) and the
    /// parameters.
    pub fn search<S>(
        &self,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
        new: impl FnOnce(Vec<f64>, P) -> S,
    ) -> S {
        new(self.centre(d, start, rng), self.params.clone())
    }

    /// The initial centre: `start`, or uniform in ±`init_range` from `rng`.
    pub fn centre(&self, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Vec<f64> {
        match start {
            Some(start) => start.to_vec(),
            None => (0..d)
                .map(|_| self.init_range * rng.random_range(-1.0..=1.0))
                .collect(),
        }
    }
}
