//! PGPE with ClipUp: policy gradients with parameter-based exploration, symmetric
//! sampling, centred ranks, and the clipped-momentum optimizer ClipUp on the centre.
//!
//! References: F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters,
//! J. Schmidhuber, "Parameter-exploring policy gradients", Neural Networks 23(4):551–559
//! (2010), section 4 (symmetric sampling); N. E. Toklu, P. Liskowski, R. K. Srivastava,
//! "ClipUp: a simple and powerful optimizer for distribution-based policy evolution",
//! PPSN XVI (2020), Algorithm 1. The form is EvoTorch's `PGPE` (its default, with ClipUp),
//! which users of the method know: fitness shaped by centred ranks over all 2N
//! candidates rather than Sehnke's raw rewards and baseline, and the gradients divided
//! by the number of directions N. Lines tagged `[Sn]` follow equation n of Sehnke et al.
//! section 4.1 as EvoTorch computes it, `[Cn]` line n of ClipUp's Algorithm 1.
//!
//! The distribution is N(μ, diag(σ²)); each generation draws N directions ε_b ~ N(0, I)
//! and evaluates the pair μ + σ⊙ε_b, μ − σ⊙ε_b. With u⁺_b, u⁻_b the pair's centred ranks
//! (in [−½, ½], the best +½):
//!
//! - `∇μ = Σ_b (u⁺_b − u⁻_b)/2 · σ⊙ε_b / N` \[S1\];
//! - `∇σ = Σ_b (u⁺_b + u⁻_b)/2 · ((σ⊙ε_b)² − σ²)/σ / N` \[S2\];
//! - ClipUp on μ: `g = α ∇μ/‖∇μ‖` \[C1\], `v ← clip(m v + g, v_max)` \[C2\] (clip scales a
//!   vector longer than v_max down to v_max), `μ ← μ + v` \[C3\];
//! - `σ ← σ + η_σ ∇σ`, each coordinate kept within `σ(1 ± c)` of its old value (c is
//!   `stdev_max_change`, 0.2 as in EvoTorch and Ha's implementation).
//!
//! A generation whose ∇μ is zero (every pair scored alike) takes no ClipUp step (EvoTorch
//! would divide by zero); the velocity then carries on, decayed by m.

use crate::key_group;
use crate::keys::{Choice, Count, DECAY, POSITIVE, PROBABILITY};
use crate::optim::shaping::centred_ranks;
use crate::optim::{AlgorithmEntry, Centred, Optimizer, mirrored_pairs, standard_normal_matrix};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

key_group! {
    /// The static parameters of PGPE with ClipUp.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct PgpeParams for d {
        /// Directions N per generation, each a mirrored pair; default 20, so λ = 40.
        samples: usize = 20; Count(1);
        /// ClipUp's step size α, the length of each normalised gradient step (EvoTorch's
        /// `center_learning_rate`); default 0.05.
        step: f64 = 0.05; POSITIVE;
        /// ClipUp's maximum speed v_max, the longest step the centre takes; default
        /// twice `step` (as in ClipUp's paper and EvoTorch).
        max_speed: f64 = 2.0 * step; POSITIVE;
        /// ClipUp's momentum m; default 0.9.
        momentum: f64 = 0.9; PROBABILITY;
        /// Initial standard deviation σ of every coordinate; default 0.1.
        sigma0: f64 = 0.1; POSITIVE;
        /// Learning rate of the standard deviations η_σ; default 0.1.
        stdev_learning_rate: f64 = 0.1; POSITIVE;
        /// The largest relative change of a standard deviation in one generation;
        /// default 0.2.
        stdev_max_change: f64 = 0.2; DECAY;
        /// Whether the centre μ is evaluated each generation (and may be its best);
        /// default false, as in EvoTorch.
        evaluate_centre: bool = false; Choice;
    }
}

impl AlgorithmEntry for Pgpe {
    const NAME: &'static str = "pgpe";
    const SUMMARY: &'static str = "PGPE with symmetric sampling, centred ranks and ClipUp \
                                   (Sehnke et al., Neural Networks 2010; Toklu et al., PPSN 2020)";
    type Settings = Centred<PgpeParams>;
    type Search = Self;

    fn candidates_per_generation(settings: &Self::Settings) -> usize {
        2 * settings.params.samples + usize::from(settings.params.evaluate_centre)
    }

    fn search(settings: &Self::Settings, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Self {
        settings.search(d, start, rng, Pgpe::new)
    }
}

/// The state of a PGPE search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pgpe {
    /// The static parameters.
    pub params: PgpeParams,
    /// The centre μ.
    pub centre: Vec<f64>,
    /// The standard deviation of each coordinate σ.
    pub sigma: Vec<f64>,
    /// ClipUp's velocity v.
    velocity: Vec<f64>,
    /// The ε_b of the last ask (d×N, column-major).
    noise: Vec<f64>,
}

impl Pgpe {
    /// A search from `centre` with `params`: σ = `sigma0` everywhere, v = 0.
    pub fn new(centre: Vec<f64>, params: PgpeParams) -> Self {
        let d = centre.len();
        Pgpe {
            sigma: vec![params.sigma0; d],
            velocity: vec![0.0; d],
            params,
            centre,
            noise: Vec::new(),
        }
    }

    /// Learns from the scores of the last ask's candidates, drawn from `self.noise`:
    /// the update of the module docs.
    fn learn(&mut self, fitness: &[f64]) {
        let d = self.centre.len();
        let directions = self.params.samples;
        let u = centred_ranks(fitness);
        let mut grad_mu = vec![0.0; d];
        let mut grad_sigma = vec![0.0; d];
        for (b, eps) in self.noise.chunks(d).enumerate() {
            let (plus, minus) = (u[2 * b], u[2 * b + 1]);
            for i in 0..d {
                let scaled = self.sigma[i] * eps[i];
                grad_mu[i] += (plus - minus) / 2.0 * scaled;
                let sigma = self.sigma[i];
                grad_sigma[i] += (plus + minus) / 2.0 * ((scaled * scaled - sigma * sigma) / sigma);
            }
        }
        let n = directions as f64;
        // [S1], [S2]: the sums over directions, divided by N
        grad_mu.iter_mut().for_each(|g| *g /= n);
        grad_sigma.iter_mut().for_each(|g| *g /= n);

        let p = &self.params;
        // [C1] g = α ∇μ/‖∇μ‖
        let norm = grad_mu.iter().map(|g| g * g).sum::<f64>().sqrt();
        let scale = if norm > 0.0 { p.step / norm } else { 0.0 };
        // [C2] v ← clip(m v + g, v_max)
        for (v, g) in self.velocity.iter_mut().zip(&grad_mu) {
            *v = p.momentum * *v + scale * g;
        }
        let speed = self.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
        if speed > p.max_speed {
            let ratio = p.max_speed / speed;
            self.velocity.iter_mut().for_each(|v| *v *= ratio);
        }
        // [C3] μ ← μ + v
        for (m, v) in self.centre.iter_mut().zip(&self.velocity) {
            *m += v;
        }
        // σ ← σ + η_σ ∇σ, within σ(1 ± c)
        for (sigma, g) in self.sigma.iter_mut().zip(&grad_sigma) {
            let (low, high) = (
                *sigma * (1.0 - p.stdev_max_change),
                *sigma * (1.0 + p.stdev_max_change),
            );
            *sigma = (*sigma + p.stdev_learning_rate * g).clamp(low, high);
        }
    }
}

impl Optimizer for Pgpe {
    /// The pairs μ + σ⊙ε_b, μ − σ⊙ε_b, for b = 1…N.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let d = self.centre.len();
        self.noise = standard_normal_matrix(rng, d, self.params.samples);
        mirrored_pairs(&self.centre, &self.noise, |i, e| self.sigma[i] * e)
    }

    fn tell(&mut self, fitness: &[f64]) {
        assert_eq!(
            fitness.len(),
            2 * self.params.samples,
            "tell needs one fitness per candidate of the last ask"
        );
        self.learn(fitness);
        self.noise.clear();
    }

    /// The mean of the standard deviations σ.
    fn step_size(&self) -> f64 {
        self.sigma.iter().sum::<f64>() / self.sigma.len() as f64
    }

    fn extra_candidate(&self) -> Option<Vec<f64>> {
        self.params.evaluate_centre.then(|| self.centre.clone())
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(&self.centre)
    }

    fn step_sizes(&self) -> Option<&[f64]> {
        Some(&self.sigma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::keys::KeyGroup as _;
    use crate::seed::stream;

    fn params(samples: usize) -> PgpeParams {
        PgpeParams::with(2, &[("samples", (samples as i64).into())])
    }

    /// One direction ε = (1, −2), σ = 0.1, the plus end better: u⁺ = ½, u⁻ = −½, so
    /// ∇μ = σε/1 = (0.1, −0.2) and ∇σ = 0; ClipUp's first step is α∇μ/‖∇μ‖, of length
    /// α = 0.05 below v_max = 0.1.
    #[test]
    fn one_direction_by_hand() {
        let mut pgpe = Pgpe::new(vec![0.0, 0.0], params(1));
        let candidates = pgpe.ask(&mut stream(1, "ask", 0));
        assert_eq!(candidates.len(), 2);
        pgpe.noise = vec![1.0, -2.0];
        pgpe.tell(&[1.0, 0.0]);
        let unit = [1.0 / 5f64.sqrt(), -2.0 / 5f64.sqrt()];
        for (centre, unit) in pgpe.centre.iter().zip(unit) {
            assert!((centre - 0.05 * unit).abs() < 1e-15, "{:?}", pgpe.centre);
        }
        assert_eq!(pgpe.sigma, [0.1, 0.1]);
        assert_eq!(pgpe.extra_candidate(), None);
    }

    /// Steps in one direction build momentum until the speed reaches v_max, and no
    /// further: α(1 + m + m² + …) → 10α > v_max = 2α.
    #[test]
    fn the_speed_is_clipped_at_max_speed() {
        let mut pgpe = Pgpe::new(vec![0.0, 0.0], params(1));
        let mut speeds = Vec::new();
        for g in 0..6 {
            pgpe.ask(&mut stream(1, "ask", g));
            pgpe.noise = vec![1.0, 0.0];
            let before = pgpe.centre[0];
            pgpe.tell(&[1.0, 0.0]);
            speeds.push(pgpe.centre[0] - before);
        }
        assert!((speeds[0] - 0.05).abs() < 1e-15, "{speeds:?}");
        assert!((speeds[1] - 0.05 * 1.9).abs() < 1e-15, "{speeds:?}");
        assert!(
            speeds[2..].iter().all(|s| (s - 0.1).abs() < 1e-15),
            "{speeds:?}"
        );
    }

    /// When both ends of the directions with the larger noise score best, σ grows, by
    /// at most 20% a generation; when they score worst, it shrinks, by at most 20%.
    #[test]
    fn sigma_follows_the_ranks_within_its_limit() {
        for (better_far, grows) in [(true, true), (false, false)] {
            let mut pgpe = Pgpe::new(vec![0.0], {
                let mut p = PgpeParams::with(1, &[("samples", 2.into())]);
                p.stdev_learning_rate = 100.0;
                p
            });
            pgpe.ask(&mut stream(1, "ask", 0));
            pgpe.noise = vec![3.0, 0.1];
            let scores = if better_far {
                [4.0, 3.0, 1.0, 2.0]
            } else {
                [1.0, 2.0, 4.0, 3.0]
            };
            pgpe.tell(&scores);
            let expected = if grows { 0.12 } else { 0.08 };
            assert!((pgpe.sigma[0] - expected).abs() < 1e-15, "{:?}", pgpe.sigma);
        }
    }

    /// The reference: EvoTorch's `PGPE` (with ClipUp) on the sphere in 5 dimensions, 40
    /// generations in each of two set-ups (its defaults, and other values of every key),
    /// recorded by tools/pgpe-reference.py. From each of EvoTorch's populations (the
    /// noise ε_b = (x⁺_b − μ)/σ) and their fitness, rone's update gives EvoTorch's centre
    /// and standard deviations, to rounding.
    #[test]
    fn the_updates_are_evotorchs() {
        let reference: serde_json::Value =
            serde_json::from_str(include_str!("../../tests/data/pgpe_evotorch.json")).unwrap();
        let numbers = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        for setup in reference["setups"].as_array().unwrap() {
            let keys: Vec<(&str, toml::Value)> = setup["keys"]
                .as_object()
                .unwrap()
                .iter()
                .map(|(k, v)| {
                    let value = match v.as_i64() {
                        Some(i) => toml::Value::Integer(i),
                        None => toml::Value::Float(v.as_f64().unwrap()),
                    };
                    (k.as_str(), value)
                })
                .collect();
            let params = PgpeParams::with(5, &keys);
            let mut pgpe = Pgpe::new(numbers(&setup["centre"]), params);
            for (g, generation) in setup["generations"].as_array().unwrap().iter().enumerate() {
                let population: Vec<Vec<f64>> = generation["population"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(numbers)
                    .collect();
                pgpe.noise = population
                    .iter()
                    .step_by(2)
                    .flat_map(|plus| {
                        plus.iter()
                            .zip(pgpe.centre.iter().zip(&pgpe.sigma))
                            .map(|(x, (m, s))| (x - m) / s)
                            .collect::<Vec<f64>>()
                    })
                    .collect();
                pgpe.tell(&numbers(&generation["fitness"]));
                for (name, ours, theirs) in [
                    ("centre", &pgpe.centre, numbers(&generation["centre"])),
                    ("sigma", &pgpe.sigma, numbers(&generation["sigma"])),
                ] {
                    for (a, b) in ours.iter().zip(&theirs) {
                        assert!(
                            (a - b).abs() <= 1e-12,
                            "generation {g}: {name} {ours:?} against {theirs:?}"
                        );
                    }
                }
            }
        }
    }
}
