//! sNES, the separable natural evolution strategy.
//!
//! Reference: D. Wierstra, T. Schaul, T. Glasmachers, Y. Sun, J. Peters, J. Schmidhuber,
//! "Natural Evolution Strategies", JMLR 15:949–980 (2014), Algorithm 6 (SNES), with the
//! defaults of its Table 1. Lines tagged `[A6.n]` follow line n of Algorithm 6.
//!
//! The search distribution is N(μ, diag(σ²)); candidates are `z_k = μ + σ ⊙ s_k`.
//!
//! **The lab variant** (`variant = "lab"`) is the sNES of the paper's lab code: weights
//! linear in rank over the top half ([`lab_linear_weights`], no −1/λ baseline) and a mean
//! step without σ, `μ ← μ + η_μ Σ w_k s_k`. Its σ learning rate, `0.6(3 + ln d)/(3√d)`,
//! equals Table 1's.

use crate::key_group;
use crate::keys::{Choice, Count, KeyGroup as _, POSITIVE};
use crate::optim::shaping::{lab_linear_weights, nes_utilities, ranking};
use crate::optim::{AlgorithmEntry, Centred};
use crate::optim::{Optimizer, Variant, default_population, standard_normal_matrix};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

key_group! {
    /// The static parameters of sNES.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct SnesParams for d {
        /// `textbook` (Algorithm 6) or `lab` (the paper's lab code, see the module docs).
        variant: Variant = Variant::Textbook; Choice;
        /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
        population: usize = default_population(d); Count(2);
        /// Learning rate of the mean η_μ; default 1.
        eta_mu: f64 = 1.0; POSITIVE;
        /// Learning rate of the step sizes η_σ; default `(3 + ln d)/(5√d)` (Table 1).
        eta_sigma: f64 = (3.0 + libm::log(d as f64)) / (5.0 * (d as f64).sqrt()); POSITIVE;
        /// Initial step size of every coordinate; default 1.
        sigma0: f64 = 1.0; POSITIVE;
    }
}

impl SnesParams {
    /// The defaults of `variant` for dimension `d` (the same for both variants).
    pub fn defaults(d: usize, variant: Variant) -> Self {
        Self::with(d, &[("variant", variant.into())])
    }
}

impl AlgorithmEntry for Snes {
    const NAME: &'static str = "snes";
    const SUMMARY: &'static str = "sNES, the separable natural evolution strategy \
                                   (Wierstra et al., JMLR 2014, Algorithm 6)";
    type Settings = Centred<SnesParams>;
    type Search = Self;

    fn candidates_per_generation(settings: &Self::Settings) -> usize {
        settings.params.population
    }

    fn search(settings: &Self::Settings, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Self {
        settings.search(d, start, rng, Snes::new)
    }
}

/// The state of an sNES search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snes {
    /// The static parameters.
    pub params: SnesParams,
    /// The mean μ.
    pub mean: Vec<f64>,
    /// The step size of each coordinate σ.
    pub sigma: Vec<f64>,
    /// The standard-normal samples of the last ask (d×λ, column-major).
    samples: Vec<f64>,
    /// The utilities for ranks 1…λ.
    utilities: Vec<f64>,
}

impl Snes {
    /// A search from `mean` with `params` [A6.1].
    pub fn new(mean: Vec<f64>, params: SnesParams) -> Self {
        let utilities = match params.variant {
            Variant::Textbook => nes_utilities(params.population),
            Variant::Lab => lab_linear_weights(params.population),
        };
        Snes {
            sigma: vec![params.sigma0; mean.len()],
            params,
            mean,
            samples: Vec::new(),
            utilities,
        }
    }
}

impl Optimizer for Snes {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let d = self.mean.len();
        // [A6.4] s_k ~ N(0, I)
        self.samples = standard_normal_matrix(rng, d, self.params.population);
        // [A6.5] z_k = μ + σ ⊙ s_k
        self.samples
            .chunks(d)
            .map(|s| {
                s.iter()
                    .zip(self.mean.iter().zip(&self.sigma))
                    .map(|(s, (m, sigma))| m + sigma * s)
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, fitness: &[f64]) {
        let d = self.mean.len();
        assert_eq!(
            fitness.len() * d,
            self.samples.len(),
            "tell needs one fitness per candidate of the last ask"
        );
        // [A6.7] sort by fitness; [A6.8] ∇μ = Σ u_k s_k, ∇σ = Σ u_k (s_k² − 1)
        let mut grad_mu = vec![0.0; d];
        let mut grad_sigma = vec![0.0; d];
        for (&u, &k) in self.utilities.iter().zip(&ranking(fitness)) {
            let s = &self.samples[k * d..(k + 1) * d];
            for i in 0..d {
                grad_mu[i] += u * s[i];
                grad_sigma[i] += u * (s[i] * s[i] - 1.0);
            }
        }
        for i in 0..d {
            // [A6.9] μ ← μ + η_μ σ ⊙ ∇μ (the lab variant drops σ)
            let scale = match self.params.variant {
                Variant::Textbook => self.sigma[i],
                Variant::Lab => 1.0,
            };
            self.mean[i] += self.params.eta_mu * scale * grad_mu[i];
            // [A6.10] σ ← σ ⊙ exp(η_σ/2 ∇σ)
            self.sigma[i] *= libm::exp(0.5 * self.params.eta_sigma * grad_sigma[i]);
        }
        self.samples.clear();
    }

    fn step_size(&self) -> f64 {
        self.sigma.iter().sum::<f64>() / self.sigma.len() as f64
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(&self.mean)
    }

    fn step_sizes(&self) -> Option<&[f64]> {
        Some(&self.sigma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_table_1() {
        let p = SnesParams::defaults(165, Variant::Textbook);
        assert_eq!(p.population, 19);
        assert!((p.eta_sigma - (3.0 + libm::log(165.0)) / (5.0 * 165f64.sqrt())).abs() < 1e-15);
        let lab = SnesParams::defaults(165, Variant::Lab);
        let lab_code = 0.6 * (3.0 + libm::log(165.0)) / 3.0 / 165f64.sqrt();
        assert!((lab.eta_sigma - lab_code).abs() < 1e-15);
    }
}
