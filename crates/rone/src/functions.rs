//! The standard test functions of continuous optimisation, used to check the optimizers
//! against published numbers (they are minimised; the optimizers maximise `−f`), and the
//! benchmark that `rone functions` runs: R independent runs of one algorithm on one
//! function, summarised by the evaluations each needed to reach a target.

use crate::config::{Algorithm, AlgorithmConfig, from_name};
use crate::optim::{Optimizer, Restart};
use crate::seed::{Rng, stream};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A test function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Function {
    /// `Σ x_i²`.
    Sphere,
    /// `Σ 10^(6(i−1)/(n−1)) x_i²`, condition number 1e6.
    Ellipsoid,
    /// `Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)²`, minimum 0 at (1, …, 1).
    Rosenbrock,
    /// `10 n + Σ (x_i² − 10 cos 2π x_i)`.
    Rastrigin,
}

impl Function {
    /// Every function, by its name.
    pub const ALL: [(&'static str, Function); 4] = [
        ("sphere", Function::Sphere),
        ("ellipsoid", Function::Ellipsoid),
        ("rosenbrock", Function::Rosenbrock),
        ("rastrigin", Function::Rastrigin),
    ];

    /// The value at `x`.
    pub fn value(self, x: &[f64]) -> f64 {
        let n = x.len();
        match self {
            Function::Sphere => x.iter().map(|v| v * v).sum(),
            Function::Ellipsoid => x
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let exponent = if n > 1 {
                        6.0 * i as f64 / (n - 1) as f64
                    } else {
                        0.0
                    };
                    libm::pow(10.0, exponent) * v * v
                })
                .sum(),
            Function::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            Function::Rastrigin => {
                10.0 * n as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * libm::cos(2.0 * std::f64::consts::PI * v))
                        .sum::<f64>()
            }
        }
    }
}

impl std::str::FromStr for Function {
    type Err = crate::validate::UnknownName;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        from_name("function", &Function::ALL, name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert_eq!(Function::Sphere.value(&[1.0, 2.0]), 5.0);
        assert_eq!(Function::Ellipsoid.value(&[1.0, 1.0]), 1.0 + 1e6);
        assert_eq!(Function::Rosenbrock.value(&[1.0; 5]), 0.0);
        assert_eq!(Function::Rosenbrock.value(&[0.0, 0.0]), 1.0);
        assert!(Function::Rastrigin.value(&[0.0; 3]).abs() < 1e-12);
    }
}

/// How one minimisation run went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Minimisation {
    /// Function evaluations until the best value first reached the target, if it did.
    pub evaluations_to_target: Option<u64>,
    /// Function evaluations spent.
    pub evaluations: u64,
    /// The best value found.
    pub best_value: f64,
    /// The optimizer's restarts (with restarts only).
    pub restarts: Vec<Restart>,
}

/// Minimises `function` with `optimizer` (which maximises, so it is told `−f`), drawing
/// the samples of generation g from `rng(g)`, until the best value is at most `target` or
/// `max_evaluations` are spent (a generation is counted whole).
pub fn minimise(
    optimizer: &mut dyn Optimizer,
    function: Function,
    target: f64,
    max_evaluations: u64,
    mut rng: impl FnMut(u64) -> Rng,
) -> Minimisation {
    let mut evaluations = 0;
    let mut best_value = f64::INFINITY;
    let mut generation = 0;
    while evaluations < max_evaluations {
        let mut candidates = optimizer.ask(&mut rng(generation));
        let told = candidates.len();
        candidates.extend(optimizer.extra_candidate());
        let values: Vec<f64> = candidates.iter().map(|x| function.value(x)).collect();
        evaluations += candidates.len() as u64;
        best_value = values.iter().copied().fold(best_value, f64::min);
        let fitness: Vec<f64> = values[..told].iter().map(|v| -v).collect();
        optimizer.tell(&fitness);
        if best_value <= target {
            return Minimisation {
                evaluations_to_target: Some(evaluations),
                evaluations,
                best_value,
                restarts: optimizer.restarts().to_vec(),
            };
        }
        generation += 1;
    }
    Minimisation {
        evaluations_to_target: None,
        evaluations,
        best_value,
        restarts: optimizer.restarts().to_vec(),
    }
}

/// What a benchmark runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Benchmark {
    /// The algorithm, resolved for `dim`.
    pub algorithm: Algorithm,
    /// The function.
    pub function: Function,
    /// Its dimension n.
    pub dim: usize,
    /// Independent runs R; run r has the master seed `seed + r`.
    pub runs: usize,
    /// A run is solved when its best value is at most this.
    pub target: f64,
    /// Evaluations allowed per run.
    pub max_evaluations: u64,
    /// Every coordinate of the start point; without it, the algorithm's own
    /// initialisation from the stream `("init", 0)` of the run's seed.
    pub x0: Option<f64>,
    /// The master seed of run 0.
    pub seed: u64,
}

/// One run of a benchmark.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchmarkRun {
    /// The run's master seed.
    pub seed: u64,
    /// Evaluations until the target was reached; null if it was not.
    pub evaluations_to_target: Option<u64>,
    /// Evaluations spent.
    pub evaluations: u64,
    /// The best value found.
    pub final_value: f64,
    /// Each restart (with `restarts` set): when, why the run before it ended, its λ
    /// and σ0.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub restarts: Vec<Restart>,
}

/// A benchmark's result, as `rone functions` prints it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchmarkReport {
    /// The algorithm with every parameter resolved.
    pub algorithm: AlgorithmConfig,
    /// The function.
    pub function: Function,
    /// Its dimension.
    pub dim: usize,
    /// The target value.
    pub target: f64,
    /// Evaluations allowed per run.
    pub max_evaluations: u64,
    /// The start point's coordinate, if one was given.
    pub x0: Option<f64>,
    /// Each run, in seed order.
    pub runs: Vec<BenchmarkRun>,
    /// Runs that reached the target.
    pub solved: usize,
    /// Median evaluations to the target over the solved runs (null if none).
    pub median: Option<f64>,
    /// Fewest evaluations to the target over the solved runs.
    pub min: Option<u64>,
    /// Most evaluations to the target over the solved runs.
    pub max: Option<u64>,
}

/// The median of sorted `values`: the middle one, or the mean of the middle two.
pub(crate) fn median(sorted: &[u64]) -> Option<f64> {
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2] as f64),
        _ => Some((sorted[n / 2 - 1] + sorted[n / 2]) as f64 / 2.0),
    }
}

/// The test functions take parameter vectors, which NEAT does not search.
#[derive(Debug, thiserror::Error)]
#[error(
    "NEAT evolves networks, not parameter vectors: the test functions take {}",
    crate::config::Algorithm::VECTOR_ALGORITHMS
        .iter()
        .map(|(name, _)| *name)
        .collect::<Vec<_>>()
        .join(", ")
)]
pub struct NotAVectorOptimizer;

impl Benchmark {
    /// Runs every run (in parallel on rayon's pool; the results do not depend on it).
    pub fn run(&self) -> Result<BenchmarkReport, NotAVectorOptimizer> {
        if self.algorithm.evolves_topology() {
            return Err(NotAVectorOptimizer);
        }
        let runs: Vec<BenchmarkRun> = (0..self.runs as u64)
            .into_par_iter()
            .map(|r| {
                let seed = self.seed + r;
                let start = self.x0.map(|x0| vec![x0; self.dim]);
                let mut optimizer = self
                    .algorithm
                    .optimizer_from(self.dim, start.as_deref(), &mut stream(seed, "init", 0))
                    .expect("checked above: a vector optimizer");
                let m = minimise(
                    optimizer.as_mut(),
                    self.function,
                    self.target,
                    self.max_evaluations,
                    |g| stream(seed, "ask", g),
                );
                BenchmarkRun {
                    seed,
                    evaluations_to_target: m.evaluations_to_target,
                    evaluations: m.evaluations,
                    final_value: m.best_value,
                    restarts: m.restarts,
                }
            })
            .collect();
        let mut solved: Vec<u64> = runs
            .iter()
            .filter_map(|r| r.evaluations_to_target)
            .collect();
        solved.sort_unstable();
        Ok(BenchmarkReport {
            algorithm: self.algorithm.to_config(),
            function: self.function,
            dim: self.dim,
            target: self.target,
            max_evaluations: self.max_evaluations,
            x0: self.x0,
            solved: solved.len(),
            median: median(&solved),
            min: solved.first().copied(),
            max: solved.last().copied(),
            runs,
        })
    }
}
