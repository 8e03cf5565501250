//! SSS, the stochastic steady state (μ+μ) evolution strategy.
//!
//! Reference: P. Pagliuca, N. Milano, S. Nolfi, "Maximizing adaptive power in
//! neuroevolution", PLoS ONE 13(7): e0198788 (2018), and the robust-optimization paper's
//! section 2.4. Each generation every one of the μ parents makes one offspring; parents
//! and offspring are evaluated on the same conditions (the parents again, because their
//! old scores are stale once the conditions change); the best μ of the 2μ become the
//! parents, ties going to the offspring.
//!
//! Mutation: each gene mutates with probability `mutation_rate`; a mutated gene is, with
//! probability `replace_probability`, replaced by a value uniform in ±`weight_range`,
//! else perturbed (uniformly in ±`perturbation_size`, as in the lab code, or by a
//! Gaussian of that standard deviation). Genes are initialised uniformly in and kept to
//! [−`weight_range`, `weight_range`]. With `fitness_noise` = ν > 0 each score becomes
//! `f + f·U(−ν, ν)` before selection (the "stochastic" of the name).

use crate::key_group;
use crate::keys::{Choice, Count, KeyGroup as _, NON_NEGATIVE, POSITIVE, PROBABILITY};
use crate::optim::AlgorithmEntry;
use crate::optim::Optimizer;
use crate::optim::shaping::rank_key;
use crate::seed::Rng;
use rand::RngExt as _;
use serde::{Deserialize, Serialize};

/// How a mutated gene that is not replaced is perturbed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mutation {
    /// Uniform in ±size (the lab code).
    #[default]
    Uniform,
    /// Gaussian with standard deviation size.
    Gaussian,
}

key_group! {
    /// The static parameters of SSS.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct SssParams for d {
        /// μ, parents (and offspring) per generation; default 20.
        parents: usize = 20; Count(1);
        /// Probability that a gene mutates; default 0.03.
        mutation_rate: f64 = 0.03; PROBABILITY;
        /// Probability that a mutated gene is replaced rather than perturbed; default 0.5.
        replace_probability: f64 = 0.5; PROBABILITY;
        /// The perturbation's distribution, `uniform` or `gaussian`; default uniform.
        perturbation: Mutation = Mutation::Uniform; Choice;
        /// The perturbation's half-width (uniform) or standard deviation (Gaussian); 0.1.
        perturbation_size: f64 = 0.1; NON_NEGATIVE;
        /// Genes are initialised in and bounded to ±this; default 8 (the paper).
        weight_range: f64 = 8.0; POSITIVE;
        /// Relative fitness noise ν; default 0 (off).
        fitness_noise: f64 = 0.0; NON_NEGATIVE;
    }
}

impl Default for SssParams {
    fn default() -> Self {
        Self::with(1, &[])
    }
}

impl AlgorithmEntry for Sss {
    const NAME: &'static str = "sss";
    const SUMMARY: &'static str = "the stochastic steady state (μ+μ) strategy \
                                   (Pagliuca, Milano & Nolfi, PLoS ONE 2018)";
    type Settings = SssParams;
    type Search = Self;

    fn candidates_per_generation(settings: &Self::Settings) -> usize {
        2 * settings.parents
    }

    /// Every parent starts at `start`, or uniform in ±`weight_range`.
    fn search(settings: &Self::Settings, d: usize, start: Option<&[f64]>, rng: &mut Rng) -> Self {
        match start {
            Some(start) => {
                Sss::from_parents(vec![start.to_vec(); settings.parents], settings.clone())
            }
            None => Sss::new(d, settings.clone(), rng),
        }
    }
}

/// The state of an SSS search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sss {
    /// The static parameters.
    pub params: SssParams,
    /// The μ parents.
    pub parents: Vec<Vec<f64>>,
    /// The offspring of the last ask, one per parent.
    offspring: Vec<Vec<f64>>,
    /// The noise factors U(−ν, ν) of the last ask, one per candidate.
    noise: Vec<f64>,
}

impl Sss {
    /// A search of `d` genes with `params`, the parents uniform in ±`weight_range`.
    pub fn new(d: usize, params: SssParams, rng: &mut Rng) -> Self {
        let range = params.weight_range;
        let parents = (0..params.parents)
            .map(|_| (0..d).map(|_| rng.random_range(-range..=range)).collect())
            .collect();
        Self::from_parents(parents, params)
    }

    /// A search from the given parents (one per `params.parents`), clamped to the bounds.
    pub fn from_parents(mut parents: Vec<Vec<f64>>, params: SssParams) -> Self {
        assert_eq!(
            parents.len(),
            params.parents,
            "one parent per params.parents"
        );
        let range = params.weight_range;
        for gene in parents.iter_mut().flatten() {
            *gene = gene.clamp(-range, range);
        }
        Sss {
            params,
            parents,
            offspring: Vec::new(),
            noise: Vec::new(),
        }
    }

    /// `parent` with each gene mutated with probability `mutation_rate`.
    fn mutate(&self, parent: &[f64], rng: &mut Rng) -> Vec<f64> {
        let p = &self.params;
        let range = p.weight_range;
        parent
            .iter()
            .map(|&gene| {
                if rng.random::<f64>() >= p.mutation_rate {
                    return gene;
                }
                if rng.random::<f64>() < p.replace_probability {
                    return rng.random_range(-range..=range);
                }
                let step = match p.perturbation {
                    Mutation::Uniform => {
                        rng.random_range(-p.perturbation_size..=p.perturbation_size)
                    }
                    Mutation::Gaussian => p.perturbation_size * crate::seed::standard_normal(rng),
                };
                (gene + step).clamp(-range, range)
            })
            .collect()
    }
}

impl Optimizer for Sss {
    /// The μ parents followed by their μ offspring, in parent order.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        self.offspring = self
            .parents
            .iter()
            .map(|parent| self.mutate(parent, rng))
            .collect();
        let nu = self.params.fitness_noise;
        self.noise = (0..2 * self.parents.len())
            .map(|_| {
                if nu > 0.0 {
                    rng.random_range(-nu..=nu)
                } else {
                    0.0
                }
            })
            .collect();
        self.parents
            .iter()
            .chain(&self.offspring)
            .cloned()
            .collect()
    }

    /// The best μ of the 2μ survive; ties go to the offspring, then to the lower index.
    fn tell(&mut self, fitness: &[f64]) {
        let mu = self.parents.len();
        assert_eq!(
            fitness.len(),
            2 * mu,
            "tell needs one fitness per candidate of the last ask"
        );
        let score = |k: usize| rank_key(fitness[k] + fitness[k] * self.noise[k]);
        let is_parent = |k: usize| k < mu;
        let mut order: Vec<usize> = (0..2 * mu).collect();
        order.sort_by(|&a, &b| {
            score(b)
                .total_cmp(&score(a))
                .then(is_parent(a).cmp(&is_parent(b)))
                .then(a.cmp(&b))
        });
        let mut offspring = std::mem::take(&mut self.offspring);
        let survivors = order[..mu]
            .iter()
            .map(|&k| {
                if is_parent(k) {
                    self.parents[k].clone()
                } else {
                    std::mem::take(&mut offspring[k - mu])
                }
            })
            .collect();
        self.parents = survivors;
    }

    /// The perturbation size, which SSS does not adapt.
    fn step_size(&self) -> f64 {
        self.params.perturbation_size
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    fn sss(parents: Vec<Vec<f64>>, params: SssParams) -> Sss {
        let count = parents.len();
        Sss::from_parents(
            parents,
            SssParams {
                parents: count,
                ..params
            },
        )
    }

    #[test]
    fn the_best_mu_of_two_mu_survive_ties_to_the_offspring() {
        let parents: Vec<Vec<f64>> = (0..4).map(|i| vec![i as f64]).collect();
        let mut s = sss(
            parents,
            SssParams {
                mutation_rate: 1.0,
                replace_probability: 1.0,
                ..SssParams::default()
            },
        );
        let candidates = s.ask(&mut stream(1, "ask", 0));
        // Parents 0..4, then offspring 4..8. The fourth place is a tie between parent 1
        // and offspring 6: the offspring takes it. NaN is the worst.
        let fitness = [1.0, 2.0, 0.5, f64::NAN, 9.0, 5.0, 2.0, 3.0];
        s.tell(&fitness);
        let expected: Vec<Vec<f64>> = [4, 5, 7, 6]
            .iter()
            .map(|&k| candidates[k].clone())
            .collect();
        assert_eq!(s.parents, expected);
    }

    #[test]
    fn parents_are_asked_again_every_generation() {
        let mut s = Sss::new(
            5,
            SssParams {
                parents: 6,
                ..SssParams::default()
            },
            &mut stream(2, "init", 0),
        );
        for g in 0..20 {
            let candidates = s.ask(&mut stream(2, "ask", g));
            assert_eq!(candidates.len(), 12);
            assert_eq!(
                candidates[..6],
                s.parents[..],
                "generation {g}: the parents come first"
            );
            let fitness: Vec<f64> = candidates
                .iter()
                .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
                .collect();
            s.tell(&fitness);
        }
    }

    /// Over 10⁵ genes, the mutated fraction, the replaced share and the perturbation
    /// sizes match their parameters within four standard errors, and no gene leaves the
    /// bounds.
    #[test]
    fn mutation_rate_and_bounds_hold_statistically() {
        let d = 100_000;
        for perturbation in [Mutation::Uniform, Mutation::Gaussian] {
            let params = SssParams {
                parents: 1,
                mutation_rate: 0.03,
                perturbation,
                ..SssParams::default()
            };
            // Start at the bound, so that any perturbation outward must be clamped.
            let parent = vec![8.0; d];
            let s = Sss::from_parents(vec![parent.clone()], params.clone());
            let child = s.mutate(&parent, &mut stream(3, "mutate", 0));
            assert!(
                child.iter().all(|g| (-8.0..=8.0).contains(g)),
                "{perturbation:?}: bounds"
            );
            let changed = child.iter().filter(|&&g| g != 8.0).count() as f64;
            // A perturbation outward is clamped back to 8.0 and looks unchanged: about a
            // quarter of the mutations. Expected changed fraction: rate·(½ + ½·½).
            let p = 0.03 * 0.75;
            let se = (p * (1.0 - p) / d as f64).sqrt();
            let fraction = changed / d as f64;
            assert!(
                (fraction - p).abs() < 4.0 * se,
                "{perturbation:?}: {fraction} vs {p}"
            );

            let mid = vec![0.0; d];
            let child = s.mutate(&mid, &mut stream(4, "mutate", 0));
            let steps: Vec<f64> = child.iter().copied().filter(|&g| g != 0.0).collect();
            let p = 0.03;
            let se = (p * (1.0 - p) / d as f64).sqrt();
            assert!(
                (steps.len() as f64 / d as f64 - p).abs() < 4.0 * se,
                "{perturbation:?}: rate"
            );
            // Replacements are uniform in ±8: about half land beyond ±1, which a
            // perturbation of size 0.1 never reaches (Gaussian: beyond 10σ).
            let replaced = steps.iter().filter(|g| g.abs() > 1.0).count() as f64;
            let expected = steps.len() as f64 * 0.5 * (7.0 / 8.0);
            assert!(
                (replaced - expected).abs() < 4.0 * expected.sqrt(),
                "{perturbation:?}: replaced {replaced} vs {expected}"
            );
            if perturbation == Mutation::Uniform {
                let small = steps.iter().filter(|g| g.abs() <= 0.1).count() as f64;
                let expected = steps.len() as f64 * (0.5 + 0.5 * 0.1 / 8.0);
                assert!(
                    (small - expected).abs() < 4.0 * expected.sqrt(),
                    "perturbed {small} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn fitness_noise_is_relative_and_off_by_default() {
        let mut quiet = Sss::new(
            3,
            SssParams {
                parents: 50,
                ..SssParams::default()
            },
            &mut stream(5, "init", 0),
        );
        quiet.ask(&mut stream(5, "ask", 0));
        assert!(quiet.noise.iter().all(|&n| n == 0.0));
        let mut noisy = Sss::new(
            3,
            SssParams {
                parents: 50,
                fitness_noise: 0.2,
                ..SssParams::default()
            },
            &mut stream(5, "init", 0),
        );
        noisy.ask(&mut stream(5, "ask", 0));
        assert!(noisy.noise.iter().all(|n| n.abs() <= 0.2));
        assert!(noisy.noise.iter().any(|n| n.abs() > 0.1));
    }
}
