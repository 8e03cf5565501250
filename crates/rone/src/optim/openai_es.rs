//! OpenAI-ES, the natural-gradient evolution strategy with mirrored sampling and Adam.
//!
//! Reference: T. Salimans, J. Ho, X. Chen, S. Sidor, I. Sutskever, "Evolution Strategies
//! as a Scalable Alternative to Reinforcement Learning", arXiv:1703.03864 (2017), as the
//! paper's lab runs it in its later toolkit: `samples` mirrored pairs θ ± σε_b,
//! ε_b ~ N(0, I); centred ranks over all 2·samples scores, mapped to [−0.5, 0.5]; the
//! weight of pair b is `u(θ+σε_b) − u(θ−σε_b)`; the gradient
//! `g = Σ_b w_b ε_b / (2·samples)`, optionally `g ← g − weight_decay·θ`; and Adam
//! (D. P. Kingma, J. Ba, arXiv:1412.6980, Algorithm 1) ascending g with the
//! bias-corrected step `α √(1−β₂ᵗ)/(1−β₁ᵗ)`.
//!
//! The centre θ is evaluated with the samples, on the same conditions, and becomes the
//! generation's best when it beats every sample (as in the lab's first toolkit); set
//! `evaluate_centre = false` to save those episodes and post-evaluate the best sample
//! only (as in its later evorobotpy2).

use crate::key_group;
use crate::keys::{Choice, Count, DECAY, KeyGroup as _, NON_NEGATIVE, POSITIVE};
use crate::optim::shaping::centred_ranks;
use crate::optim::{AlgorithmEntry, Centred, Optimizer, mirrored_pairs, standard_normal_matrix};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

key_group! {
    /// The static parameters of OpenAI-ES.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct OpenAiEsParams for d {
        /// Mirrored pairs per generation (`sampleSize`); default 20, so λ = 40.
        samples: usize = 20; Count(1);
        /// The noise standard deviation σ (`noiseStdDev`); default 0.02.
        noise_std: f64 = 0.02; POSITIVE;
        /// Adam's step size α; default 0.01.
        step: f64 = 0.01; POSITIVE;
        /// Adam's β₁; default 0.9.
        beta1: f64 = 0.9; DECAY;
        /// Adam's β₂; default 0.999.
        beta2: f64 = 0.999; DECAY;
        /// Adam's ε; default 1e-8.
        epsilon: f64 = 1e-8; POSITIVE;
        /// Weight decay; default 0 (off); the lab's value when on is 0.005.
        weight_decay: f64 = 0.0; NON_NEGATIVE;
        /// Whether the centre is evaluated each generation; default true.
        evaluate_centre: bool = true; Choice;
    }
}

impl Default for OpenAiEsParams {
    fn default() -> Self {
        Self::with(1, &[])
    }
}

impl AlgorithmEntry for OpenAiEs {
    const NAME: &'static str = "openai-es";
    const SUMMARY: &'static str = "OpenAI-ES: mirrored sampling, centred ranks and Adam \
                                   (Salimans et al., arXiv:1703.03864, 2017)";
    type Settings = Centred<OpenAiEsParams>;
    type Search = Self;

    fn candidates_per_generation(settings: &Self::Settings) -> usize {
        2 * settings.params.samples + usize::from(settings.params.evaluate_centre)
    }

    fn search(settings: &Self::Settings, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Self {
        settings.search(d, start, rng, OpenAiEs::new)
    }
}

/// The state of an OpenAI-ES search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OpenAiEs {
    /// The static parameters.
    pub params: OpenAiEsParams,
    /// The centre θ.
    pub centre: Vec<f64>,
    /// Adam's first moment m.
    first_moment: Vec<f64>,
    /// Adam's second moment v.
    second_moment: Vec<f64>,
    /// Adam steps taken, t.
    steps: u64,
    /// The ε_b of the last ask (d×samples, column-major).
    noise: Vec<f64>,
}

impl OpenAiEs {
    /// A search from `centre` with `params`.
    pub fn new(centre: Vec<f64>, params: OpenAiEsParams) -> Self {
        let d = centre.len();
        OpenAiEs {
            params,
            centre,
            first_moment: vec![0.0; d],
            second_moment: vec![0.0; d],
            steps: 0,
            noise: Vec::new(),
        }
    }
}

impl Optimizer for OpenAiEs {
    /// The pairs θ + σε_b, θ − σε_b, for b = 1…samples.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let d = self.centre.len();
        self.noise = standard_normal_matrix(rng, d, self.params.samples);
        let sigma = self.params.noise_std;
        mirrored_pairs(&self.centre, &self.noise, |_, e| sigma * e)
    }

    fn tell(&mut self, fitness: &[f64]) {
        let d = self.centre.len();
        let pairs = self.params.samples;
        assert_eq!(
            fitness.len(),
            2 * pairs,
            "tell needs one fitness per candidate of the last ask"
        );
        let u = centred_ranks(fitness);
        let mut gradient = vec![0.0; d];
        for (b, eps) in self.noise.chunks(d).enumerate() {
            let w = u[2 * b] - u[2 * b + 1];
            gradient.iter_mut().zip(eps).for_each(|(g, e)| *g += w * e);
        }
        let p = &self.params;
        for (g, theta) in gradient.iter_mut().zip(&self.centre) {
            *g = *g / (2 * pairs) as f64 - p.weight_decay * theta;
        }
        // Adam on −g: θ ← θ − α_t m/(√v + ε)
        self.steps += 1;
        let t = self.steps as f64;
        let alpha = p.step * (1.0 - libm::pow(p.beta2, t)).sqrt() / (1.0 - libm::pow(p.beta1, t));
        for (i, g) in gradient.iter().enumerate() {
            let descent = -g;
            let m = &mut self.first_moment[i];
            *m = p.beta1 * *m + (1.0 - p.beta1) * descent;
            let v = &mut self.second_moment[i];
            *v = p.beta2 * *v + (1.0 - p.beta2) * descent * descent;
            self.centre[i] -=
                alpha * self.first_moment[i] / (self.second_moment[i].sqrt() + p.epsilon);
        }
        self.noise.clear();
    }

    /// The noise standard deviation σ, which OpenAI-ES does not adapt.
    fn step_size(&self) -> f64 {
        self.params.noise_std
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(&self.centre)
    }

    fn extra_candidate(&self) -> Option<Vec<f64>> {
        self.params.evaluate_centre.then(|| self.centre.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    /// One pair ε = (1, −2): the better sample θ+σε gets centred rank +½, the other −½,
    /// so g = (½ − (−½))·ε/2 = ε/2, and Adam's bias-corrected first step moves each
    /// coordinate by α·sign(g) (up to ε_Adam).
    #[test]
    fn one_pair_by_hand() {
        let params = OpenAiEsParams {
            samples: 1,
            ..OpenAiEsParams::default()
        };
        let mut es = OpenAiEs::new(vec![0.0, 0.0], params);
        let candidates = es.ask(&mut stream(1, "ask", 0));
        es.noise = vec![1.0, -2.0];
        assert_eq!(candidates.len(), 2);
        es.tell(&[1.0, 0.0]);
        assert!((es.centre[0] - 0.01).abs() < 1e-7, "{:?}", es.centre);
        assert!((es.centre[1] + 0.01).abs() < 1e-7, "{:?}", es.centre);
        assert_eq!(es.extra_candidate(), Some(es.centre.clone()));
    }

    #[test]
    fn mirrored_pairs_and_weight_decay() {
        let params = OpenAiEsParams {
            samples: 3,
            weight_decay: 0.005,
            evaluate_centre: false,
            ..OpenAiEsParams::default()
        };
        let mut es = OpenAiEs::new(vec![1.0; 4], params);
        let c = es.ask(&mut stream(2, "ask", 0));
        for pair in c.chunks(2) {
            for (plus, minus) in pair[0].iter().zip(&pair[1]) {
                assert!((plus - 1.0 + (minus - 1.0)).abs() < 1e-15);
            }
        }
        assert_eq!(es.extra_candidate(), None);
        // With every score equal but the ranks told apart by order, the decay still
        // pulls the centre toward 0 on average: g = Σ w ε/(2·3) − 0.005·θ.
        es.noise = vec![0.0; 12];
        es.tell(&[0.0; 6]);
        assert!(es.centre.iter().all(|&t| t < 1.0), "{:?}", es.centre);
    }
}
