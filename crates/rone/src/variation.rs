//! Variation spaces and the matrices of environmental conditions sampled from them.
//!
//! A problem declares its *variation space*: NP named environmental parameters, each with
//! a range. One *condition* is one sampled row (one value per parameter, plus a seed for
//! any in-episode randomness); a *condition matrix* holds one row per episode. The
//! evaluation matrix (EVM, NEE rows), the post-evaluation matrix (PEVM, NVE rows) and the
//! test set are all condition matrices, drawn from different named streams
//! (Pagliuca & Nolfi, section 2.5).

use crate::seed::Rng;
use rand::seq::SliceRandom as _;
use rand::{Rng as _, RngExt as _};
use serde::{Deserialize, Serialize};

/// How a condition matrix is drawn (`method.sampling`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// Every value uniform in its range, independently (the paper).
    #[default]
    Uniform,
    /// Latin hypercube (McKay, Beckman & Conover 1979): each parameter's range is cut
    /// into as many equal strata as there are rows, and every stratum holds exactly one
    /// row's value (uniform within it), the strata assigned to rows by an independent
    /// random permutation per parameter. Fewer rows cover the space more evenly.
    LatinHypercube,
}

/// One environmental parameter and the range it is sampled from, uniformly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

    /// The `episodes` conditions on which `rone eval --seed seed` tests a controller:
    /// uniform samples from the seed's stream ("eval", 0), so that every tool that
    /// tests on "the starts of seed S" (a baseline robot, a replay) tests on the same.
    pub fn eval_conditions(&self, seed: u64, episodes: usize) -> Vec<Conditions> {
        self.sample(
            Sampling::Uniform,
            &mut crate::seed::stream(seed, "eval", 0),
            episodes,
        )
    }

    /// Samples `rows` conditions, each parameter uniform in its range, by `sampling`.
    pub fn sample(&self, sampling: Sampling, rng: &mut Rng, rows: usize) -> Vec<Conditions> {
        match sampling {
            Sampling::Uniform => (0..rows)
                .map(|_| Conditions {
                    values: self
                        .parameters
                        .iter()
                        .map(|p| p.low + (p.high - p.low) * rng.random::<f64>())
                        .collect(),
                    episode_seed: rng.next_u64(),
                })
                .collect(),
            Sampling::LatinHypercube => {
                let mut rows: Vec<Conditions> = (0..rows)
                    .map(|_| Conditions {
                        values: Vec::with_capacity(self.len()),
                        episode_seed: rng.next_u64(),
                    })
                    .collect();
                let n = rows.len();
                let mut strata: Vec<usize> = (0..n).collect();
                for p in &self.parameters {
                    strata.shuffle(rng);
                    for (row, &stratum) in rows.iter_mut().zip(&strata) {
                        let u = (stratum as f64 + rng.random::<f64>()) / n as f64;
                        row.values.push(p.low + (p.high - p.low) * u);
                    }
                }
                rows
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    /// a in [−2, 2] and b in [5, 6].
    fn two_parameters() -> VariationSpace {
        let parameter = |name: &str, low, high| Parameter {
            name: name.into(),
            low,
            high,
        };
        VariationSpace {
            parameters: vec![parameter("a", -2.0, 2.0), parameter("b", 5.0, 6.0)],
        }
    }

    #[test]
    fn samples_stay_in_their_ranges() {
        let space = two_parameters();
        let rows = space.sample(Sampling::Uniform, &mut stream(3, "test", 0), 1000);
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

    #[test]
    fn a_latin_hypercube_puts_one_row_in_every_stratum_of_every_parameter() {
        let space = two_parameters();
        for n in [1, 7, 50] {
            let rows = space.sample(
                Sampling::LatinHypercube,
                &mut stream(4, "test", n as u64),
                n,
            );
            assert_eq!(rows.len(), n);
            for (k, p) in space.parameters.iter().enumerate() {
                let mut strata: Vec<usize> = rows
                    .iter()
                    .map(|r| ((r.values[k] - p.low) / (p.high - p.low) * n as f64) as usize)
                    .collect();
                strata.sort_unstable();
                assert_eq!(
                    strata,
                    (0..n).collect::<Vec<_>>(),
                    "{} with {n} rows",
                    p.name
                );
            }
        }
        // The same stream gives the same matrix; the strata are not in row order.
        let a = space.sample(Sampling::LatinHypercube, &mut stream(4, "test", 0), 50);
        let b = space.sample(Sampling::LatinHypercube, &mut stream(4, "test", 0), 50);
        assert_eq!(a, b);
        assert!(a.windows(2).any(|w| w[1].values[0] < w[0].values[0]));
    }
}
