//! Variation spaces and the matrices of environmental conditions sampled from them.
//!
//! A problem declares its *variation space*: NP named environmental parameters, each with
//! a range. One *condition* is one sampled row (one value per parameter, plus a seed for
//! any in-episode randomness); a *condition matrix* holds one row per episode. The
//! evaluation matrix (EVM, NEE rows), the post-evaluation matrix (PEVM, NVE rows) and the
//! test set are all condition matrices, drawn from different named streams
//! (Pagliuca & Nolfi, section 2.5).

use crate::seed::Rng;
use rand::{Rng as _, RngExt as _};
use serde::Serialize;

/// One environmental parameter and the range it is sampled from, uniformly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    /// The parameter's name, e.g. `theta1`.
    pub name: String,
    /// The lower end of the range.
    pub low: f64,
    /// The upper end of the range.
    pub high: f64,
}

/// The environmental parameters a problem varies between episodes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VariationSpace {
    /// The parameters, in the order of a condition's values.
    pub parameters: Vec<Parameter>,
}

/// One sampled environmental condition: the initial state of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditions {
    /// One value per parameter of the variation space, in its order.
    pub values: Vec<f64>,
    /// A seed for randomness inside the episode (sensor noise and the like); problems
    /// without such randomness ignore it.
    pub episode_seed: u64,
}

impl VariationSpace {
    /// Number of environmental parameters (NP).
    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    /// Whether the space has no parameters (every episode starts the same way).
    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }

    /// Samples `rows` conditions, each parameter uniform in its range.
    pub fn sample(&self, rng: &mut Rng, rows: usize) -> Vec<Conditions> {
        (0..rows)
            .map(|_| Conditions {
                values: self
                    .parameters
                    .iter()
                    .map(|p| p.low + (p.high - p.low) * rng.random::<f64>())
                    .collect(),
                episode_seed: rng.next_u64(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    #[test]
    fn samples_stay_in_their_ranges() {
        let space = VariationSpace {
            parameters: vec![
                Parameter {
                    name: "a".into(),
                    low: -2.0,
                    high: 2.0,
                },
                Parameter {
                    name: "b".into(),
                    low: 5.0,
                    high: 6.0,
                },
            ],
        };
        let rows = space.sample(&mut stream(3, "test", 0), 1000);
        assert_eq!(rows.len(), 1000);
        for row in &rows {
            assert!((-2.0..2.0).contains(&row.values[0]));
            assert!((5.0..6.0).contains(&row.values[1]));
        }
        let mean_a = rows.iter().map(|r| r.values[0]).sum::<f64>() / 1000.0;
        assert!(
            mean_a.abs() < 0.2,
            "uniform on [-2, 2] has mean 0, got {mean_a}"
        );
    }
}
