//! xNES, the exponential natural evolution strategy.
//!
//! Reference: D. Wierstra, T. Schaul, T. Glasmachers, Y. Sun, J. Peters, J. Schmidhuber,
//! "Natural Evolution Strategies", JMLR 15:949–980 (2014), Algorithm 5 (xNES), with the
//! default learning rates of its Table 1. Lines tagged `[A5.n]` follow line n of
//! Algorithm 5 as printed.
//!
//! The search distribution is N(μ, σ²BBᵀ) with det B = 1; candidates are
//! `z_k = μ + σ B s_k`, `s_k ~ N(0, I)`.
//!
//! The shape update [A5.14] `B ← B expm(η_B/2 · G_B)` is computed exactly without an
//! eigendecomposition of a d×d matrix: G_B is a multiple of I plus `S diag(u) Sᵀ`, of
//! rank at most λ, whose exponential is taken in the span of the samples
//! ([`times_expm_low_rank`]); a generation costs O(d²λ), not O(d³).
//!
//! **The lab variant** (`variant = "lab"`) is the xNES of the paper's lab code (after
//! PyBrain): one log-covariance A, sampling `z = μ + expm(A) s`, updated additively
//! `A ← A + η (Σ_k w_k s_k s_kᵀ − I)` with the lab's recombination weights
//! ([`lab_weights`]: the top half only, no −1/λ baseline), η = ½·min(1/d, 1/4), and A
//! reset to 0 when `Σ|A_ij|/d ≥ 100`. Writing `A = ln σ·I + log B` splits that update
//! exactly into this module's σ line [A5.13] and an additive step on log B, with
//! η_σ = η_B = 2η = min(1/d, 1/4); that is how it is computed here.

use crate::key_group;
use crate::keys::{Choice, Count, KeyGroup as _, POSITIVE};
use crate::optim::linalg::{View, identity, product, symmetric_expm, times_expm_low_rank};
use crate::optim::shaping::{lab_weights, nes_utilities, ranking};
use crate::optim::{AlgorithmEntry, Centred};
use crate::optim::{Optimizer, Variant, default_population, standard_normal_matrix};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

key_group! {
    /// The static parameters of xNES.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct XnesParams for d {
        /// `textbook` (Algorithm 5) or `lab` (the paper's lab code, see the module docs).
        variant: Variant = Variant::Textbook; Choice;
        /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
        population: usize = default_population(d); Count(2);
        /// Learning rate of the mean η_μ; default 1 (Table 1).
        eta_mu: f64 = 1.0; POSITIVE;
        /// Learning rate of the step size η_σ; default `3(3 + ln d)/(5 d √d)` (Table 1), or
        /// `min(1/d, 1/4)` for the lab variant.
        eta_sigma: f64 = default_eta(d, variant); POSITIVE;
        /// Learning rate of the shape η_B; default the same as η_σ's.
        eta_b: f64 = default_eta(d, variant); POSITIVE;
        /// Initial step size σ; default 1 (the paper: "the step-size can be set to 1.0").
        sigma0: f64 = 1.0; POSITIVE;
    }
}

/// The default η_σ and η_B of `variant` for dimension `d`.
fn default_eta(d: usize, variant: Variant) -> f64 {
    let dim = d as f64;
    match variant {
        Variant::Textbook => 3.0 * (3.0 + libm::log(dim)) / (5.0 * dim * dim.sqrt()),
        Variant::Lab => (1.0 / dim).min(0.25),
    }
}

impl XnesParams {
    /// The defaults of `variant` for dimension `d`.
    pub fn defaults(d: usize, variant: Variant) -> Self {
        Self::with(d, &[("variant", variant.into())])
    }
}

impl AlgorithmEntry for Xnes {
    const NAME: &'static str = "xnes";
    const SUMMARY: &'static str = "xNES, the exponential natural evolution strategy \
                                   (Wierstra et al., JMLR 2014, Algorithm 5)";
    type Settings = Centred<XnesParams>;
    type Search = Self;
    const FULL_COVARIANCE: bool = true;

    fn candidates_per_generation(settings: &Self::Settings) -> usize {
        settings.params.population
    }

    fn search(settings: &Self::Settings, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Self {
        settings.search(d, start, rng, Xnes::new)
    }
}

/// The state of an xNES search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Xnes {
    /// The static parameters.
    pub params: XnesParams,
    /// The mean μ.
    pub mean: Vec<f64>,
    /// The step size σ.
    pub sigma: f64,
    /// The shape matrix B (d×d, column-major), det B = 1.
    pub b: Vec<f64>,
    /// The lab variant's log B (traceless, column-major); empty for the textbook one.
    log_b: Vec<f64>,
    /// The standard-normal samples s_k of the last ask (d×λ, column-major).
    samples: Vec<f64>,
    /// The utilities u_k for ranks 1…λ.
    utilities: Vec<f64>,
}

impl Xnes {
    /// A search from `mean` with `params`; B starts as the identity [A5.1].
    pub fn new(mean: Vec<f64>, params: XnesParams) -> Self {
        let d = mean.len();
        let (utilities, log_b) = match params.variant {
            Variant::Textbook => (nes_utilities(params.population), Vec::new()),
            Variant::Lab => (
                lab_weights(params.population, params.population / 2),
                vec![0.0; d * d],
            ),
        };
        Xnes {
            sigma: params.sigma0,
            b: identity(d),
            params,
            mean,
            log_b,
            samples: Vec::new(),
            utilities,
        }
    }

    fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The lab variant's divergence reset: A = ln σ·I + log B back to σ0·I when
    /// `Σ|A_ij|/d ≥ 100`.
    fn reset_if_diverged(&mut self) {
        let d = self.dim();
        let log_sigma = libm::log(self.sigma);
        let size: f64 = (0..d * d)
            .map(|k| (self.log_b[k] + if k % (d + 1) == 0 { log_sigma } else { 0.0 }).abs())
            .sum::<f64>()
            / d as f64;
        if size >= 100.0 || !size.is_finite() {
            self.sigma = self.params.sigma0;
            self.log_b = vec![0.0; d * d];
            self.b = identity(d);
        }
    }
}

impl Optimizer for Xnes {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let (d, lambda) = (self.dim(), self.params.population);
        // [A5.4] s_k ~ N(0, I)
        self.samples = standard_normal_matrix(rng, d, lambda);
        // [A5.5] z_k = μ + σ B s_k
        let z = product(
            View::new(&self.b, d, d),
            View::new(&self.samples, d, lambda),
        );
        z.chunks(d)
            .map(|column| {
                column
                    .iter()
                    .zip(&self.mean)
                    .map(|(z, m)| m + self.sigma * z)
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, fitness: &[f64]) {
        let (d, lambda) = (self.dim(), self.params.population);
        assert_eq!(
            fitness.len() * d,
            self.samples.len(),
            "tell needs one fitness per candidate of the last ask"
        );
        // [A5.7] sort by fitness, best first; u_k goes to the k-th best
        let mut u = vec![0.0; lambda];
        for (&utility, &k) in self.utilities.iter().zip(&ranking(fitness)) {
            u[k] = utility;
        }
        // [A5.8] G_δ = Σ u_k s_k
        let mut g_delta = vec![0.0; d];
        for (column, &u) in self.samples.chunks(d).zip(&u) {
            g_delta
                .iter_mut()
                .zip(column)
                .for_each(|(g, s)| *g += u * s);
        }
        // [A5.9] G_M = Σ u_k (s_k s_kᵀ − I) = S diag(u) Sᵀ − (Σu) I, and
        // [A5.10] G_σ = tr(G_M)/d = (Σ u_k ‖s_k‖² − d Σu)/d
        let total_utility: f64 = u.iter().sum();
        let g_sigma = self
            .samples
            .chunks(d)
            .zip(&u)
            .map(|(s, u)| u * s.iter().map(|v| v * v).sum::<f64>())
            .sum::<f64>()
            / d as f64
            - total_utility;
        // [A5.12] μ ← μ + η_μ σ B G_δ
        let step = product(View::new(&self.b, d, d), View::new(&g_delta, d, 1));
        let rate = self.params.eta_mu * self.sigma;
        self.mean
            .iter_mut()
            .zip(&step)
            .for_each(|(m, s)| *m += rate * s);
        // [A5.13] σ ← σ exp(η_σ/2 · G_σ)
        self.sigma *= libm::exp(0.5 * self.params.eta_sigma * g_sigma);
        // [A5.11] G_B = G_M − G_σ I = S diag(u) Sᵀ − (Σu + G_σ) I
        let scale = 0.5 * self.params.eta_b;
        let shift = total_utility + g_sigma;
        match self.params.variant {
            Variant::Textbook => {
                // [A5.14] B ← B expm(η_B/2 · G_B) = e^{−η_B/2 (Σu + G_σ)} B expm(η_B/2 S diag(u) Sᵀ),
                // the identity part commuting; the low-rank part costs O(d²λ), not O(d³).
                // A failed expm (only possible with non-finite samples) leaves B as it is.
                let m: Vec<f64> = u.iter().map(|u| scale * u).collect();
                if let Some(b) = times_expm_low_rank(&self.b, d, &self.samples, lambda, &m) {
                    let factor = libm::exp(-scale * shift);
                    self.b = b.iter().map(|v| v * factor).collect();
                }
            }
            Variant::Lab => {
                // The lab's additive step on the log-covariance, then B = expm(log B).
                let mut weighted = self.samples.clone();
                for (column, &u) in weighted.chunks_mut(d).zip(&u) {
                    column.iter_mut().for_each(|s| *s *= u);
                }
                let mut g_b = product(
                    View::new(&weighted, d, lambda),
                    View::new(&self.samples, d, lambda).t(),
                );
                for i in 0..d {
                    g_b[i * d + i] -= shift;
                }
                self.log_b
                    .iter_mut()
                    .zip(&g_b)
                    .for_each(|(a, g)| *a += scale * g);
                if let Some(b) = symmetric_expm(&self.log_b, d) {
                    self.b = b;
                }
                self.reset_if_diverged();
            }
        }
        self.samples.clear();
    }

    fn step_size(&self) -> f64 {
        self.sigma
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(&self.mean)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    #[test]
    fn defaults_follow_table_1_and_the_lab_code() {
        let p = XnesParams::defaults(165, Variant::Textbook);
        assert_eq!(p.population, 4 + 15);
        let expected = 3.0 * (3.0 + libm::log(165.0)) / (5.0 * 165.0 * 165f64.sqrt());
        assert!((p.eta_sigma - expected).abs() < 1e-15 && p.eta_b == p.eta_sigma);
        assert_eq!(XnesParams::defaults(10, Variant::Textbook).population, 10);
        let lab = XnesParams::defaults(165, Variant::Lab);
        assert_eq!((lab.eta_sigma, lab.eta_b), (1.0 / 165.0, 1.0 / 165.0));
        assert_eq!(XnesParams::defaults(2, Variant::Lab).eta_b, 0.25);
    }

    #[test]
    fn shape_keeps_unit_determinant() {
        let d = 5;
        for variant in [Variant::Textbook, Variant::Lab] {
            let mut xnes = Xnes::new(vec![1.0; d], XnesParams::defaults(d, variant));
            for g in 0..50 {
                let pop = xnes.ask(&mut stream(1, "ask", g));
                let fitness: Vec<f64> = pop
                    .iter()
                    .map(|x| {
                        -x.iter()
                            .enumerate()
                            .map(|(i, v)| (i + 1) as f64 * v * v)
                            .sum::<f64>()
                    })
                    .collect();
                xnes.tell(&fitness);
            }
            // |det B| = |det R| for B = QR; B stays a rotation of a positive definite matrix.
            let (_, r) = crate::optim::linalg::thin_qr(View::new(&xnes.b, d, d));
            let det: f64 = (0..d).map(|i| r[i * d + i]).product::<f64>().abs();
            assert!((det - 1.0).abs() < 1e-9, "{variant:?}: |det B| = {det}");
        }
    }
}
