//! The standard test functions of continuous optimisation, used to check the optimizers
//! against published numbers (they are minimised; the optimizers maximise `−f`).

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
                    10f64.powf(exponent) * v * v
                })
                .sum(),
            Function::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            Function::Rastrigin => {
                10.0 * n as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                        .sum::<f64>()
            }
        }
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Minimisation {
    /// Function evaluations until the best value first reached the target, if it did.
    pub evaluations_to_target: Option<u64>,
    /// Function evaluations spent.
    pub evaluations: u64,
    /// The best value found.
    pub best_value: f64,
}

/// Minimises `function` with `optimizer` (which maximises, so it is told `−f`), drawing
/// the samples of generation g from `rng(g)`, until the best value is at most `target` or
/// `max_evaluations` are spent (a generation is counted whole).
pub fn minimise(
    optimizer: &mut dyn crate::optim::Optimizer,
    function: Function,
    target: f64,
    max_evaluations: u64,
    mut rng: impl FnMut(u64) -> crate::seed::Rng,
) -> Minimisation {
    let mut evaluations = 0;
    let mut best_value = f64::INFINITY;
    let mut generation = 0;
    while evaluations < max_evaluations {
        let population = optimizer.ask(&mut rng(generation));
        let values: Vec<f64> = population.iter().map(|x| function.value(x)).collect();
        evaluations += population.len() as u64;
        best_value = values.iter().copied().fold(best_value, f64::min);
        let fitness: Vec<f64> = values.iter().map(|v| -v).collect();
        optimizer.tell(&fitness);
        if best_value <= target {
            return Minimisation {
                evaluations_to_target: Some(evaluations),
                evaluations,
                best_value,
            };
        }
        generation += 1;
    }
    Minimisation {
        evaluations_to_target: None,
        evaluations,
        best_value,
    }
}
