//! The NEAT population: speciation by compatibility distance, explicit fitness sharing,
//! offspring allotted to species in proportion to their summed adjusted fitness (the
//! population size held exactly), stagnation, species elitism, crossover with
//! interspecies mating, and mutation (Stanley & Miikkulainen 2002, sections 3.3 and 4.1);
//! and, off by default, three details of the NEAT reference code (NEAT 1.2.1): the
//! stagnation penalty, delta coding and weight-averaging crossover ([`NeatParams`]); its
//! weight mutation is the genomes' [`WeightScheme`](super::genome::WeightScheme).
//!
//! One generation: [`Neat::population`] is evaluated by the caller (every genome, elites
//! included, on the current conditions), then [`Neat::tell`] speciates it, shares the
//! fitness and breeds the next population.

use super::genome::{Genome, GenomeError, GenomeParams, Innovations, Mating, crossover, distance};
use crate::key_group;
use crate::keys::{
    Count, FINITE, Group, KeyGroup as _, Keys, NON_NEGATIVE, POSITIVE, PROBABILITY, RATE,
};
use crate::optim::shaping::{rank_key, ranking};
use crate::seed::Rng;
use crate::validate::ConfigError;
use rand::RngExt as _;
use serde::{Deserialize, Serialize};

key_group! {
    /// NEAT's parameters; the defaults are the paper's section 4.1.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct NeatParams for d {
        /// Genomes per generation (150).
        population: usize = 150; Count(2);
        /// Compatibility coefficient of excess genes c1 (1.0).
        c1: f64 = 1.0; NON_NEGATIVE;
        /// Compatibility coefficient of disjoint genes c2 (1.0).
        c2: f64 = 1.0; NON_NEGATIVE;
        /// Compatibility coefficient of the mean weight difference c3 (0.4).
        c3: f64 = 0.4; NON_NEGATIVE;
        /// Compatibility threshold δt (3.0).
        threshold: f64 = 3.0; POSITIVE;
        /// A species whose best fitness has not improved for this many generations has no
        /// offspring, unless it holds the population's best genome (15).
        stagnation: u64 = 15; Count(1);
        /// The champion of a species with more than this many members is copied unchanged (5).
        elitism_size: usize = 5; Count(0);
        /// Parents are drawn from this best fraction of each species (0.2).
        survival: f64 = 0.2; RATE;
        /// Probability that an offspring's weights are mutated (0.8).
        weight_mutation: f64 = 0.8; PROBABILITY;
        /// Fraction of offspring made by mutation without crossover (0.25).
        mutation_only: f64 = 0.25; PROBABILITY;
        /// Probability that a crossover takes its second parent from another species (0.001).
        interspecies: f64 = 0.001; PROBABILITY;
        /// Probability of an add-node mutation (0.03).
        add_node: f64 = 0.03; PROBABILITY;
        /// Probability of an add-connection mutation (0.05).
        add_connection: f64 = 0.05; PROBABILITY;
        /// The genome operations' settings.
        genome: GenomeParams = unreachable!("a group reads its own keys"); Group, serde(flatten);
        /// The bias unit's constant value (1.0).
        bias_input: f64 = 1.0; FINITE;
        /// The factor on the fitness of a species that has stagnated: 0 (the default,
        /// section 4.1) gives it no offspring unless it holds the population's best genome;
        /// the NEAT reference code multiplies the fitness of every stagnant species by 0.01
        /// (its `adjust_fitness`), which shrinks it instead.
        stagnation_penalty: f64 = 0.0; PROBABILITY, serde(default, skip_serializing_if = "is_off");
        /// Delta coding (the NEAT reference code's `epoch`): after this many generations
        /// without a new best fitness in the population, the two species with the best
        /// genomes get half the offspring each, every one a copy of their champion (one
        /// exact, the others with their weights mutated, or with probability 0.2 a new
        /// connection); 0 (the default; section 4.1 has none) never. The reference code
        /// uses its dropoff age + 5 = 20.
        delta_coding: u64 = 0; Count(0), serde(default, skip_serializing_if = "is_zero");
        /// Probability that a crossover averages the weights of matching genes (the NEAT
        /// reference code's `mate_multipoint_avg_prob`, 0.4 in its experiments); 0 (the
        /// default; section 3.2) takes each from either parent at random.
        mate_average: f64 = 0.0; PROBABILITY, serde(default, skip_serializing_if = "is_off");
    }
}

impl NeatParams {
    /// Fails unless the genomes' `init_range` is at most their `weight_range`.
    pub(crate) fn check_ranges(&self, keys: &Keys) -> Result<(), ConfigError> {
        self.genome.check_ranges(keys)
    }
}

/// A probability or factor at 0, left out of a run's config.toml (the keys that came
/// after version 0.1's first runs, so that the configuration of those runs still reads
/// as theirs).
fn is_off(value: &f64) -> bool {
    *value == 0.0
}

/// A count at 0, left out likewise.
fn is_zero(value: &u64) -> bool {
    *value == 0
}

impl Default for NeatParams {
    fn default() -> Self {
        Self::with(0, &[])
    }
}

/// A species.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Species {
    /// Its number, in order of appearance.
    pub id: u64,
    /// The genome new genomes are compared with: a member of the last generation.
    pub representative: Genome,
    /// Indices of its members in the population being told.
    pub members: Vec<usize>,
    /// The best fitness any member has had.
    pub best_fitness: f64,
    /// The generation of that best fitness.
    pub improved: u64,
}

/// A NEAT search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Neat {
    /// The parameters.
    pub params: NeatParams,
    /// The genomes to evaluate.
    pub population: Vec<Genome>,
    /// The species of the last generation told.
    pub species: Vec<Species>,
    innovations: Innovations,
    generation: u64,
    next_species: u64,
    /// The best fitness the population has had, and the generations since it was set
    /// (delta coding).
    #[serde(default = "no_record")]
    record: (f64, u64),
}

/// No record yet.
fn no_record() -> (f64, u64) {
    (f64::NEG_INFINITY, 0)
}

impl Neat {
    /// What it is and its reference, in one line (as the vector algorithms'
    /// [`AlgorithmEntry::SUMMARY`](crate::optim::AlgorithmEntry::SUMMARY)).
    pub const SUMMARY: &'static str = "NEAT: evolving the topology and the weights of \
        networks, with speciation (Stanley & Miikkulainen, Evolutionary Computation 2002)";

    /// A population of initial genomes (inputs and bias wired to the outputs, weights
    /// uniform in ±`weight_range`).
    pub fn new(inputs: usize, outputs: usize, params: NeatParams, rng: &mut Rng) -> Self {
        let population = (0..params.population)
            .map(|_| Genome::initial(inputs, outputs, &params.genome, rng))
            .collect();
        Neat {
            params,
            population,
            species: Vec::new(),
            innovations: Innovations::new(inputs, outputs),
            generation: 0,
            next_species: 0,
            record: no_record(),
        }
    }

    /// Puts every genome in the first species whose representative is within δt, or in a
    /// new species of its own.
    fn speciate(&mut self) {
        let p = &self.params;
        for s in &mut self.species {
            s.members.clear();
        }
        for (i, genome) in self.population.iter().enumerate() {
            let found = self
                .species
                .iter_mut()
                .find(|s| distance(genome, &s.representative, p.c1, p.c2, p.c3) < p.threshold);
            match found {
                Some(s) => s.members.push(i),
                None => {
                    self.species.push(Species {
                        id: self.next_species,
                        representative: genome.clone(),
                        members: vec![i],
                        best_fitness: f64::NEG_INFINITY,
                        improved: self.generation,
                    });
                    self.next_species += 1;
                }
            }
        }
        self.species.retain(|s| !s.members.is_empty());
    }

    /// Checks a state read back (a checkpoint's) for a network of `inputs` and `outputs`:
    /// the population's size, every genome and species representative well formed, no
    /// species improved after the current generation.
    pub fn check(&self, inputs: usize, outputs: usize) -> Result<(), NeatStateError> {
        if self.population.len() != self.params.population {
            return Err(NeatStateError::Population {
                found: self.population.len(),
                expected: self.params.population,
            });
        }
        let genomes = self
            .population
            .iter()
            .chain(self.species.iter().map(|s| &s.representative));
        for genome in genomes {
            genome.check(inputs, outputs)?;
        }
        if self.species.iter().any(|s| s.improved > self.generation) {
            return Err(NeatStateError::SpeciesImprovedLater);
        }
        Ok(())
    }

    /// Breeds the next population from the fitness (maximised; NaN the worst) of every
    /// genome of [`Neat::population`], in order.
    pub fn tell(&mut self, fitness: &[f64], rng: &mut Rng) {
        assert_eq!(
            fitness.len(),
            self.population.len(),
            "one fitness per genome"
        );
        let p = self.params.clone();
        let score: Vec<f64> = fitness.iter().map(|&f| rank_key(f)).collect();
        self.speciate();
        let champion = ranking(fitness)[0];
        // Shared fitness needs non-negative values: negative ones are shifted up so the
        // worst is 0; non-negative ones (every rone problem's) are used as they are.
        let floor = score
            .iter()
            .copied()
            .filter(|f| f.is_finite())
            .fold(0.0, f64::min);
        let shifted = |i: usize| {
            if score[i].is_finite() {
                score[i] - floor
            } else {
                0.0
            }
        };
        // Each species' members by fitness, best first; stagnation.
        let generation = self.generation;
        let mut shares = Vec::new();
        for s in &mut self.species {
            s.members
                .sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
            let best = score[s.members[0]];
            if best > s.best_fitness {
                s.best_fitness = best;
                s.improved = generation;
            }
            let stagnant = generation - s.improved >= p.stagnation;
            // Explicit fitness sharing: adjusted fitness = fitness / species size.
            let adjusted: f64 =
                s.members.iter().map(|&i| shifted(i)).sum::<f64>() / s.members.len() as f64;
            shares.push(share(
                adjusted,
                stagnant,
                s.members.contains(&champion),
                p.stagnation_penalty,
            ));
        }
        let species_best: Vec<f64> = self.species.iter().map(|s| score[s.members[0]]).collect();
        let delta_coded = self.delta_coding(score[champion], &species_best);
        let delta_coding = delta_coded.is_some();
        let offspring = delta_coded.unwrap_or_else(|| allot(&shares, p.population));
        // The next population.
        self.innovations.next_generation();
        let mut next = Vec::with_capacity(p.population);
        for (s, &count) in self.species.iter().zip(&offspring) {
            if count == 0 {
                continue;
            }
            let mut made = 0;
            if delta_coding {
                // Delta coding: every offspring from the champion.
                let champion = &self.population[s.members[0]];
                next.push(champion.clone());
                for _ in 1..count {
                    let mut child = champion.clone();
                    if p.add_connection == 0.0 || rng.random::<f64>() < 0.8 {
                        child.mutate_weights(&p.genome, rng);
                    } else {
                        child.add_connection(&mut self.innovations, &p.genome, rng);
                    }
                    next.push(child);
                }
                continue;
            }
            if s.members.len() > p.elitism_size {
                next.push(self.population[s.members[0]].clone());
                made += 1;
            }
            let parents =
                &s.members[..((s.members.len() as f64 * p.survival).ceil() as usize).max(1)];
            while made < count {
                let mother = parents[rng.random_range(0..parents.len())];
                let mut child = if rng.random::<f64>() < p.mutation_only {
                    self.population[mother].clone()
                } else {
                    let father = if rng.random::<f64>() < p.interspecies && self.species.len() > 1 {
                        let other = &self.species[rng.random_range(0..self.species.len())];
                        other.members[0]
                    } else {
                        parents[rng.random_range(0..parents.len())]
                    };
                    let (fitter, other) = if score[father] > score[mother] {
                        (father, mother)
                    } else {
                        (mother, father)
                    };
                    let mating = Mating {
                        equal: score[father] == score[mother],
                        average: p.mate_average > 0.0 && rng.random::<f64>() < p.mate_average,
                    };
                    crossover(
                        &self.population[fitter],
                        &self.population[other],
                        mating,
                        rng,
                    )
                };
                if rng.random::<f64>() < p.add_node {
                    child.add_node(&mut self.innovations, rng);
                }
                if rng.random::<f64>() < p.add_connection {
                    child.add_connection(&mut self.innovations, &p.genome, rng);
                }
                if rng.random::<f64>() < p.weight_mutation {
                    child.mutate_weights(&p.genome, rng);
                }
                next.push(child);
                made += 1;
            }
        }
        // Representatives for the next generation: a random member of this one.
        for s in &mut self.species {
            let member = s.members[rng.random_range(0..s.members.len())];
            s.representative = self.population[member].clone();
        }
        // A species without offspring dies out.
        let mut counts = offspring.iter();
        self.species
            .retain(|_| counts.next().is_some_and(|&c| c > 0));
        debug_assert_eq!(next.len(), p.population);
        self.population = next;
        self.generation += 1;
    }
}

impl Neat {
    /// Delta coding's offspring per species, if this generation (whose best fitness is
    /// `best`, and each species' `species_best`) is due for it: half the population to
    /// the species with the best genome, the rest to the one with the second best (all
    /// to the first if it is alone), and both count as improved now. Keeps the record
    /// of the best fitness.
    fn delta_coding(&mut self, best: f64, species_best: &[f64]) -> Option<Vec<usize>> {
        let (record, since) = &mut self.record;
        if best > *record {
            (*record, *since) = (best, 0);
        } else {
            *since += 1;
        }
        let due = self.params.delta_coding;
        if due == 0 || *since < due {
            return None;
        }
        *since = 0;
        let mut order: Vec<usize> = (0..self.species.len()).collect();
        // Species are sorted by their best member, the earlier first on ties.
        order.sort_by(|&a, &b| species_best[b].total_cmp(&species_best[a]).then(a.cmp(&b)));
        let total = self.params.population;
        let mut offspring = vec![0; self.species.len()];
        match order[..] {
            [only] => offspring[only] = total,
            [first, second, ..] => {
                offspring[first] = total / 2;
                offspring[second] = total - total / 2;
            }
            [] => unreachable!("a told population has a species"),
        }
        for &s in &order[..order.len().min(2)] {
            self.species[s].improved = self.generation;
        }
        Some(offspring)
    }
}

/// A species' share of the offspring: its `adjusted` fitness, or, `stagnant`, none
/// unless it `holds_champion` (a `penalty` of 0, section 4.1), or its fitness times
/// `penalty` (the reference code).
fn share(adjusted: f64, stagnant: bool, holds_champion: bool, penalty: f64) -> Option<f64> {
    match (stagnant, penalty > 0.0) {
        (false, _) => Some(adjusted),
        (true, true) => Some(adjusted * penalty),
        (true, false) => holds_champion.then_some(adjusted),
    }
}

/// Offspring per species in proportion to `shares` (None: no offspring), summing to
/// exactly `total` by largest remainders (ties to the earlier species). With all shares
/// 0, the reproducing species share equally.
fn allot(shares: &[Option<f64>], total: usize) -> Vec<usize> {
    let weights: Vec<f64> = if shares.iter().flatten().any(|&s| s > 0.0) {
        shares.iter().map(|s| s.unwrap_or(0.0)).collect()
    } else {
        shares
            .iter()
            .map(|s| if s.is_some() { 1.0 } else { 0.0 })
            .collect()
    };
    let sum: f64 = weights.iter().sum();
    let exact: Vec<f64> = weights.iter().map(|w| w / sum * total as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut left = total - counts.iter().sum::<usize>();
    let mut order: Vec<usize> = (0..exact.len()).collect();
    order.sort_by(|&a, &b| {
        (exact[b] - exact[b].floor())
            .total_cmp(&(exact[a] - exact[a].floor()))
            .then(a.cmp(&b))
    });
    for &i in order.iter().cycle() {
        if left == 0 {
            break;
        }
        if weights[i] > 0.0 {
            counts[i] += 1;
            left -= 1;
        }
    }
    counts
}

/// Why a NEAT state read back (a checkpoint's) is not one the experiment can continue
/// ([`Neat::check`]).
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NeatStateError {
    /// The population is not of the experiment's size.
    #[error("its NEAT population has {found} genomes, not {expected}")]
    Population {
        /// Genomes in the state.
        found: usize,
        /// Genomes the experiment's NEAT keeps.
        expected: usize,
    },
    /// A genome or species representative is malformed.
    #[error("a NEAT genome is malformed: {0}")]
    Genome(#[from] GenomeError),
    /// A species records an improvement after the current generation.
    #[error("a NEAT species improved after the current generation")]
    SpeciesImprovedLater,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    #[test]
    fn offspring_are_allotted_in_proportion_summing_exactly() {
        assert_eq!(allot(&[Some(1.0), Some(3.0)], 8), vec![2, 6]);
        // Remainders: exact 3.33…, 3.33…, 3.33… → the earlier species first.
        assert_eq!(allot(&[Some(1.0), Some(1.0), Some(1.0)], 10), vec![4, 3, 3]);
        // A stagnant species (None) gets nothing; all-zero shares split equally.
        assert_eq!(allot(&[None, Some(0.0), Some(0.0)], 5), vec![0, 3, 2]);
        for total in [1, 7, 150] {
            let counts = allot(&[Some(0.3), None, Some(2.5), Some(0.01)], total);
            assert_eq!(counts.iter().sum::<usize>(), total);
            assert_eq!(counts[1], 0);
        }
    }

    #[test]
    fn a_stagnant_species_keeps_a_hundredth_of_its_share_with_the_penalty() {
        // Section 4.1: no offspring, unless it holds the population's best.
        assert_eq!(share(1.0, true, false, 0.0), None);
        assert_eq!(share(1.0, true, true, 0.0), Some(1.0));
        // The reference code: fitness × 0.01, the champion's species too.
        assert_eq!(share(2.0, true, true, 0.01), Some(0.02));
        assert_eq!(share(2.0, false, false, 0.01), Some(2.0));
        // Shares 0.02 and 2 of 150: exact 1.485 and 148.515, floors 1 and 148, the one
        // left to the larger remainder (0.515): 1 and 149.
        assert_eq!(allot(&[Some(0.02), Some(2.0)], 150), vec![1, 149]);
    }

    #[test]
    fn delta_coding_gives_the_two_best_species_half_each_from_their_champions() {
        // Every genome its own species (δt tiny), no structural mutations, and weight
        // mutations that leave the weights as they are: every offspring of delta coding
        // is then its champion exactly.
        let params = NeatParams {
            population: 10,
            threshold: 1e-9,
            add_node: 0.0,
            add_connection: 0.0,
            delta_coding: 3,
            genome: GenomeParams {
                perturb_probability: 1.0,
                perturbation: 0.0,
                ..NeatParams::default().genome
            },
            ..NeatParams::default()
        };
        let mut neat = Neat::new(3, 1, params, &mut stream(4, "init", 0));
        // Genome i has fitness i every generation: the record (9) is set in the first
        // generation, and the third after it without a new record is due.
        let fitness: Vec<f64> = (0..10).map(f64::from).collect();
        for g in 0..3 {
            neat.tell(&fitness, &mut stream(4, "tell", g));
            assert_eq!(neat.record, (9.0, g), "generation {g}");
        }
        let before = neat.population.clone();
        neat.tell(&fitness, &mut stream(4, "tell", 3));
        assert_eq!(neat.record, (9.0, 0));
        let copies = |i: usize| neat.population.iter().filter(|g| **g == before[i]).count();
        assert_eq!((copies(9), copies(8)), (5, 5));
        // Both species count as improved at that generation.
        let improved: Vec<u64> = neat.species.iter().map(|s| s.improved).collect();
        assert_eq!(improved, [3, 3]);
    }

    #[test]
    fn the_champion_of_a_large_species_is_copied_unchanged() {
        // The initial genomes differ in weights only, so most are within δt of each
        // other: the champion's species is large, and its best genome survives as it is.
        let mut neat = Neat::new(3, 1, NeatParams::default(), &mut stream(2, "init", 0));
        let fitness: Vec<f64> = (0..150).map(|i| ((i * 37) % 150) as f64).collect();
        let best = ranking(&fitness)[0];
        let champion = neat.population[best].clone();
        neat.tell(&fitness, &mut stream(2, "tell", 0));
        let species = neat.species.iter().find(|s| s.members.contains(&best));
        assert!(species.unwrap().members.len() > 5);
        assert!(neat.population.contains(&champion));
    }
}
