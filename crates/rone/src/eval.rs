//! Evaluation of genomes × conditions into a matrix of episode scores, serially or on
//! threads.
//!
//! Work is split into blocks of episodes of one genome (at most the size the problem
//! prefers, [`Problem::block_size`], and small enough to give every thread work), each
//! scored by one call of [`Problem::score`]; each block writes its own slots of the
//! score matrix, and every reduction over the matrix runs afterwards in a fixed order,
//! so the result is bit-identical for any number of threads.
//!
//! [`Episodes`] is what the run loop asks for: this process's threads ([`Evaluator`]) or
//! anything else that fills the same matrix, as the ranks of an MPI job do (the
//! `rone-mpi` crate), with the same blocks and so the same bits.

use crate::aggregation::Aggregation;
use crate::problems::{Candidate, EpisodeError, Problem};
use crate::search::{Encoding, Genotype};
use crate::variation::Conditions;
use rayon::prelude::*;

/// The cores this process may run on (its affinity and quota counted).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The most threads rone starts for one pool (of a run's episodes, or of a sweep's runs
/// at a time): four for each core ([`cores`]). More never runs faster, and a mistyped
/// count must not start thousands of threads.
pub fn max_threads() -> usize {
    4 * cores()
}

/// A thread count beyond [`max_threads`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{asked} threads are more than this machine runs at once: at most {max} (four for each of \
     its {cores} cores), or 0 for one per core"
)]
pub struct TooManyThreads {
    /// The threads asked for.
    pub asked: usize,
    /// The most allowed.
    pub max: usize,
    /// The machine's cores.
    pub cores: usize,
}

/// The threads to use for `threads`: itself, or one per core for 0; at most
/// [`max_threads`].
pub fn threads_or_cores(threads: usize) -> Result<usize, TooManyThreads> {
    match threads {
        0 => Ok(cores()),
        n if n <= max_threads() => Ok(n),
        asked => Err(TooManyThreads {
            asked,
            max: max_threads(),
            cores: cores(),
        }),
    }
}

/// Episode scores, one row per genome and one column per condition.
#[derive(Clone, Debug, PartialEq)]
pub struct Returns {
    columns: usize,
    scores: Vec<f64>,
}

impl Returns {
    /// A matrix of `columns` conditions per row holding `scores`, row after row.
    pub fn from_scores(columns: usize, scores: Vec<f64>) -> Self {
        Returns { columns, scores }
    }

    /// The scores of genome `genome`, one per condition.
    pub fn row(&self, genome: usize) -> &[f64] {
        &self.scores[genome * self.columns..(genome + 1) * self.columns]
    }

    /// Number of genomes.
    pub fn rows(&self) -> usize {
        self.scores.len().checked_div(self.columns).unwrap_or(0)
    }

    /// Number of episodes in the matrix.
    pub fn episodes(&self) -> u64 {
        self.scores.len() as u64
    }

    /// Each genome's scores aggregated (its fitness on these conditions); a row with a
    /// NaN aggregates to NaN, which the optimizers rank last.
    pub fn aggregate(&self, aggregation: Aggregation) -> Vec<f64> {
        (0..self.rows())
            .map(|g| aggregation.of(self.row(g)))
            .collect()
    }
}

/// Why a matrix of episodes could not be filled.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvaluationError {
    /// An episode could not be run.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// Part of what runs the episodes was lost midway (a rank of an MPI job died or
    /// stopped answering, or the job is being stopped): the generation cannot finish.
    #[error("{why}")]
    Lost {
        /// What was lost, and why.
        why: String,
    },
}

/// Scores every genome of a population on every condition: the run loop's view of
/// whatever runs its episodes.
pub trait Episodes {
    /// Scores every genome of `population` (controllers by `encoding`) on every
    /// condition of `conditions`, one row per genome.
    fn evaluate(
        &self,
        problem: &dyn Problem,
        encoding: &Encoding,
        population: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EvaluationError>;

    /// Whether `problem`'s episodes can run here, checked before a run's first episode:
    /// the problem's own check, unless the episodes run outside the library (where an
    /// external problem's do).
    fn check(&self, problem: &dyn Problem) -> Result<(), EpisodeError> {
        problem.check()
    }

    /// Whether a generation can be lost midway ([`EvaluationError::Lost`]), so that the
    /// run loop keeps the search's state from before each generation to checkpoint it.
    fn can_lose_work(&self) -> bool {
        false
    }

    /// Threads evaluating episodes, over every process.
    fn threads(&self) -> usize;
}

/// Episodes per block for `genomes` rows of `columns` conditions on `threads` threads:
/// blocks of equal size, at most `preferred` unless that leaves fewer than two blocks per
/// thread (then smaller, so that every thread has work). Any split gives the same scores:
/// an episode's score depends on its genome and condition only.
pub fn block_size(preferred: usize, genomes: usize, columns: usize, threads: usize) -> usize {
    let wanted = if threads > 1 { 2 * threads } else { 1 };
    let wanted_per_genome = wanted.div_ceil(genomes.max(1));
    let blocks = columns
        .div_ceil(preferred.max(1))
        .max(wanted_per_genome)
        .min(columns.max(1));
    columns.div_ceil(blocks).max(1)
}

/// Runs episodes on the calling thread or on a pool of threads.
#[derive(Debug)]
pub struct Evaluator {
    pool: Option<rayon::ThreadPool>,
}

impl Evaluator {
    /// An evaluator on `threads` threads (1: serial, on the calling thread).
    pub fn new(threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()?,
            )
        } else {
            None
        };
        Ok(Evaluator { pool })
    }

    /// Threads of the pool (1: serial).
    pub fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or(1, rayon::ThreadPool::current_num_threads)
    }

    /// Scores every genome of `population` (controllers by `encoding`) on every
    /// condition, or says why an episode could not be run.
    pub fn evaluate(
        &self,
        problem: &dyn Problem,
        encoding: &Encoding,
        population: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EpisodeError> {
        let columns = conditions.len();
        let mut scores = vec![0.0; population.len() * columns];
        if columns == 0 {
            return Ok(Returns { columns, scores });
        }
        let block_size = block_size(
            problem.block_size(),
            population.len(),
            columns,
            self.threads(),
        );
        let run_block = |genome: usize, block: usize, out: &mut [f64]| {
            let start = block * block_size;
            let candidate = Candidate {
                encoding,
                genotype: &population[genome],
            };
            problem.score(candidate, &conditions[start..start + out.len()], out)
        };
        match &self.pool {
            None => {
                for (genome, row) in scores.chunks_mut(columns).enumerate() {
                    for (block, out) in row.chunks_mut(block_size).enumerate() {
                        run_block(genome, block, out)?;
                    }
                }
            }
            Some(pool) => pool.install(|| {
                scores
                    .par_chunks_mut(columns)
                    .enumerate()
                    .try_for_each(|(genome, row)| {
                        row.par_chunks_mut(block_size)
                            .enumerate()
                            .try_for_each(|(block, out)| run_block(genome, block, out))
                    })
            })?,
        }
        Ok(Returns { columns, scores })
    }
}

impl Episodes for Evaluator {
    fn evaluate(
        &self,
        problem: &dyn Problem,
        encoding: &Encoding,
        population: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EvaluationError> {
        Ok(Evaluator::evaluate(
            self, problem, encoding, population, conditions,
        )?)
    }

    fn threads(&self) -> usize {
        Evaluator::threads(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_equal_at_most_the_preference_and_give_every_thread_work() {
        let serial = |preferred, genomes, columns| block_size(preferred, genomes, columns, 1);
        let two = |preferred, genomes, columns| block_size(preferred, genomes, columns, 2);
        // A generation of 19 genomes on 20 or 100 conditions: one block per genome.
        assert_eq!(two(128, 19, 20), 20);
        assert_eq!(two(128, 19, 100), 100);
        assert_eq!(two(128, 19, 300), 100);
        // One genome's post-evaluation: two blocks per thread at least.
        assert_eq!(two(128, 1, 200), 50);
        assert_eq!(two(128, 1, 1000), 125);
        assert_eq!(serial(128, 1, 200), 100);
        assert_eq!(serial(128, 1, 64), 64);
        // Never an empty block, whatever the preference.
        assert_eq!(two(128, 1, 3), 1);
        assert_eq!(two(0, 5, 7), 1);
        assert_eq!(serial(16, 1, 1), 1);
    }
}
