//! How a candidate's episode scores become one number (Pagliuca & Nolfi, section 2: the
//! method leaves the aggregation open; the paper uses the mean). The same aggregation
//! gives the fitness (on the evaluation matrix) and the performance (on the
//! post-evaluation matrix), so that selection and the choice of the run's controller
//! measure the same thing.
//!
//! | `method.aggregation` | value over the n scores |
//! |---|---|
//! | `mean` (default) | the arithmetic mean |
//! | `min` | the worst score |
//! | `quantile:q`, q ∈ [0, 1] | the q-quantile, interpolated linearly between order statistics (x₍ₕ₎ with h = q·(n − 1), 0-based) |
//! | `cvar:a`, a ∈ (0, 1] | the mean of the worst ⌈a·n⌉ scores (conditional value at risk) |
//! | `mean-minus-std:k`, k ≥ 0 | mean − k·std (population standard deviation) |
//!
//! A NaN score makes the aggregate NaN, which the optimizers rank last.

use serde::{Deserialize, Serialize};
use std::fmt;

/// An aggregation of episode scores (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Aggregation {
    /// The mean.
    #[default]
    Mean,
    /// The worst score.
    Min,
    /// The q-quantile.
    Quantile(f64),
    /// The mean of the worst fraction a.
    Cvar(f64),
    /// The mean minus k standard deviations.
    MeanMinusStd(f64),
}

/// The arithmetic mean, summed in index order.
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Scores of one controller on a set of conditions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScoreSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Mean score.
    pub mean: f64,
    /// Standard deviation (population).
    pub std: f64,
    /// Lowest score.
    pub min: f64,
    /// Highest score.
    pub max: f64,
}

impl ScoreSummary {
    /// Summarises `scores`.
    pub fn of(scores: &[f64]) -> Self {
        let m = mean(scores);
        let var = scores.iter().map(|s| (s - m).powi(2)).sum::<f64>() / scores.len() as f64;
        ScoreSummary {
            episodes: scores.len(),
            mean: m,
            std: var.sqrt(),
            min: scores.iter().copied().fold(f64::INFINITY, f64::min),
            max: scores.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

impl Aggregation {
    /// The aggregate of `scores` (at least one).
    pub fn of(self, scores: &[f64]) -> f64 {
        if scores.iter().any(|s| s.is_nan()) {
            return f64::NAN;
        }
        let sorted = || {
            let mut s = scores.to_vec();
            s.sort_by(f64::total_cmp);
            s
        };
        match self {
            Aggregation::Mean => mean(scores),
            Aggregation::Min => scores.iter().copied().fold(f64::INFINITY, f64::min),
            Aggregation::Quantile(q) => {
                let s = sorted();
                let h = q * (s.len() - 1) as f64;
                let (low, high) = (h.floor() as usize, h.ceil() as usize);
                s[low] + (h - low as f64) * (s[high] - s[low])
            }
            Aggregation::Cvar(a) => {
                let s = sorted();
                let worst = ((a * s.len() as f64).ceil() as usize).clamp(1, s.len());
                mean(&s[..worst])
            }
            Aggregation::MeanMinusStd(k) => {
                let m = mean(scores);
                let var = scores.iter().map(|s| (s - m).powi(2)).sum::<f64>() / scores.len() as f64;
                m - k * var.sqrt()
            }
        }
    }
}

impl fmt::Display for Aggregation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Aggregation::Mean => write!(f, "mean"),
            Aggregation::Min => write!(f, "min"),
            Aggregation::Quantile(q) => write!(f, "quantile:{q}"),
            Aggregation::Cvar(a) => write!(f, "cvar:{a}"),
            Aggregation::MeanMinusStd(k) => write!(f, "mean-minus-std:{k}"),
        }
    }
}

impl From<Aggregation> for String {
    fn from(a: Aggregation) -> String {
        a.to_string()
    }
}

/// A text that is not an aggregation.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{text:?} is not an aggregation: expected mean, min, quantile:q (q in [0, 1]), \
     cvar:a (a in (0, 1]) or mean-minus-std:k (k ≥ 0)"
)]
pub struct InvalidAggregation {
    /// The text given.
    pub text: String,
}

impl TryFrom<String> for Aggregation {
    type Error = InvalidAggregation;

    fn try_from(text: String) -> Result<Self, InvalidAggregation> {
        text.parse()
    }
}

impl std::str::FromStr for Aggregation {
    type Err = InvalidAggregation;

    fn from_str(text: &str) -> Result<Self, InvalidAggregation> {
        let bad = || InvalidAggregation { text: text.into() };
        let (name, argument) = match text.split_once(':') {
            Some((name, value)) => (name, Some(value.trim().parse::<f64>().map_err(|_| bad())?)),
            None => (text, None),
        };
        let within = |v: f64, ok: bool| {
            if ok && v.is_finite() {
                Ok(v)
            } else {
                Err(bad())
            }
        };
        match (name.trim(), argument) {
            ("mean", None) => Ok(Aggregation::Mean),
            ("min", None) => Ok(Aggregation::Min),
            ("quantile", Some(q)) => within(q, (0.0..=1.0).contains(&q)).map(Aggregation::Quantile),
            ("cvar", Some(a)) => within(a, a > 0.0 && a <= 1.0).map(Aggregation::Cvar),
            ("mean-minus-std", Some(k)) => within(k, k >= 0.0).map(Aggregation::MeanMinusStd),
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_aggregation_by_hand() {
        let scores = [0.4, 0.1, 0.9, 0.6, 0.5];
        let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        close(Aggregation::Mean.of(&scores), 0.5);
        close(Aggregation::Min.of(&scores), 0.1);
        // Sorted 0.1 0.4 0.5 0.6 0.9: h = 0.25·4 = 1 → 0.4; h = 0.1·4 = 0.4 → 0.1 + 0.4·0.3.
        close(Aggregation::Quantile(0.25).of(&scores), 0.4);
        close(Aggregation::Quantile(0.1).of(&scores), 0.22);
        close(Aggregation::Quantile(0.5).of(&scores), 0.5);
        close(Aggregation::Quantile(1.0).of(&scores), 0.9);
        // ⌈0.4·5⌉ = 2 worst: (0.1 + 0.4)/2; a = 1 is the mean.
        close(Aggregation::Cvar(0.4).of(&scores), 0.25);
        close(Aggregation::Cvar(1.0).of(&scores), 0.5);
        close(Aggregation::Cvar(0.01).of(&scores), 0.1);
        // Population variance: (0.01 + 0.16 + 0.16 + 0.01 + 0)/5 = 0.068.
        close(
            Aggregation::MeanMinusStd(2.0).of(&scores),
            0.5 - 2.0 * 0.068f64.sqrt(),
        );
        for a in [
            Aggregation::Mean,
            Aggregation::Min,
            Aggregation::Quantile(0.5),
            Aggregation::Cvar(0.5),
            Aggregation::MeanMinusStd(1.0),
        ] {
            assert!(a.of(&[0.3, f64::NAN]).is_nan(), "{a}");
            assert_eq!(a.to_string().parse::<Aggregation>(), Ok(a));
        }
    }

    #[test]
    fn bad_names_and_arguments_are_refused() {
        for text in [
            "median",
            "quantile",
            "quantile:1.5",
            "cvar:0",
            "cvar:x",
            "mean-minus-std:-1",
            "min:3",
            "quantile:nan",
        ] {
            let e = text.parse::<Aggregation>().unwrap_err();
            assert_eq!(e.text, text);
            assert!(e.to_string().contains("cvar:a"), "{e}");
        }
    }
}
