//! The statistics of the paper's tables: per cell the number of runs, mean, median and
//! interquartile range, and between cells two-sided Mann-Whitney U tests with
//! Bonferroni's correction for the number of comparisons (Pagliuca & Nolfi, section 3).
//!
//! The p-value is exact when both samples have at most 8 values and no ties: twice the
//! probability, counted over every arrangement of the two samples' ranks, of a U at least
//! as large as the larger observed one. Otherwise it is statrs's normal approximation
//! with continuity correction and the tie correction of the variance (an exact p-value
//! with one tiny and one large sample would cost far more and differ little). statrs
//! 0.19.1's exact p-value is not used: when the first sample is not the larger, it
//! returns the probability of the complement (1.0 for two fully separated samples of 6,
//! where the exact value is 2/924).

use rone::aggregation::{Aggregation, mean};
use serde::Serialize;
use statrs::stats_tests::Alternative;
use statrs::stats_tests::mannwhitneyu::{MannWhitneyUMethod, mannwhitneyu};

/// The summary of one cell's values (one value per run).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CellSummary {
    /// Number of values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Their median.
    pub median: f64,
    /// The first quartile.
    pub q1: f64,
    /// The third quartile.
    pub q3: f64,
    /// q3 − q1.
    pub iqr: f64,
}

impl CellSummary {
    /// The summary of `values` (at least one, none NaN), quartiles interpolated linearly
    /// between order statistics.
    pub fn of(values: &[f64]) -> Self {
        let quantile = |q| Aggregation::Quantile(q).of(values);
        let (q1, q3) = (quantile(0.25), quantile(0.75));
        CellSummary {
            n: values.len(),
            mean: mean(values),
            median: quantile(0.5),
            q1,
            q3,
            iqr: q3 - q1,
        }
    }
}

/// One pairwise comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The first group's name.
    pub a: String,
    /// The second group's name.
    pub b: String,
    /// U of the first group: the number of pairs (x from a, y from b) with x > y, ties
    /// counting ½.
    pub u: f64,
    /// The two-sided p-value.
    pub p: f64,
    /// p multiplied by the number of comparisons, at most 1.
    pub p_bonferroni: f64,
    /// Whether the corrected p-value is below the significance level.
    pub significant: bool,
}

/// Why a test could not be made.
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StatsError {
    /// A group has no values.
    #[error("group {group:?} has no values")]
    Empty {
        /// The group's name.
        group: String,
    },
    /// A group has a NaN.
    #[error("group {group:?} has a value that is not a number")]
    NotANumber {
        /// The group's name.
        group: String,
    },
}

/// Two-sided U and p of `a` against `b` (see the module docs for the method).
pub fn mann_whitney(a: &[f64], b: &[f64]) -> (f64, f64) {
    // U of a: the pairs (x from a, y from b) with x > y, ties counting ½.
    let greater = a.iter().flat_map(|x| b.iter().map(move |y| (x, y)));
    let u: f64 = greater
        .map(|(x, y)| match x.partial_cmp(y) {
            Some(std::cmp::Ordering::Greater) => 1.0,
            Some(std::cmp::Ordering::Equal) => 0.5,
            _ => 0.0,
        })
        .sum();
    let mut all: Vec<f64> = a.iter().chain(b).copied().collect();
    all.sort_by(f64::total_cmp);
    let ties = all.windows(2).any(|w| w[0] == w[1]);
    let p = if ties || a.len() > 8 || b.len() > 8 {
        let method = MannWhitneyUMethod::AsymptoticInclContinuityCorrection;
        mannwhitneyu(a, b, method, Alternative::TwoSided)
            .expect("non-empty samples without NaN, checked by the caller")
            .1
    } else {
        let larger = u.max((a.len() * b.len()) as f64 - u) as usize;
        (2.0 * exact_upper_tail(larger, a.len(), b.len())).min(1.0)
    };
    (u, p)
}

/// P(U ≥ u) for samples of sizes m and n without ties under the null hypothesis: the
/// share of the C(m + n, m) rank arrangements with U ≥ u, counted by the recurrence on
/// the largest value, N(m, n, u) = N(m − 1, n, u − n) + N(m, n − 1, u) (it is from the
/// first sample and beats all n of the second, or from the second).
fn exact_upper_tail(u: usize, m: usize, n: usize) -> f64 {
    // counts[i][j][v]: arrangements of i values of the first sample and j of the second
    // with U = v.
    let mut counts = vec![vec![Vec::<f64>::new(); n + 1]; m + 1];
    for i in 0..=m {
        for j in 0..=n {
            counts[i][j] = if i == 0 || j == 0 {
                vec![1.0]
            } else {
                let mut here = vec![0.0; i * j + 1];
                for (v, c) in counts[i - 1][j].iter().enumerate() {
                    here[v + j] += c;
                }
                for (v, c) in counts[i][j - 1].iter().enumerate() {
                    here[v] += c;
                }
                here
            };
        }
    }
    let all = &counts[m][n];
    all.iter().skip(u).sum::<f64>() / all.iter().sum::<f64>()
}

/// The pairs (i < j) of `groups` (name, values) for which `compared(i, j)` holds, in
/// order (0 with 1, 0 with 2, …), with Bonferroni's correction for the number of pairs
/// compared and significance at `alpha`.
pub fn pairwise(
    groups: &[(String, Vec<f64>)],
    compared: impl Fn(usize, usize) -> bool,
    alpha: f64,
) -> Result<Vec<Comparison>, StatsError> {
    for (name, values) in groups {
        if values.is_empty() {
            return Err(StatsError::Empty {
                group: name.clone(),
            });
        }
        if values.iter().any(|v| v.is_nan()) {
            return Err(StatsError::NotANumber {
                group: name.clone(),
            });
        }
    }
    let pairs: Vec<(usize, usize)> = (0..groups.len())
        .flat_map(|i| (i + 1..groups.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| compared(i, j))
        .collect();
    Ok(pairs
        .iter()
        .map(|&(i, j)| {
            let ((a, xs), (b, ys)) = (&groups[i], &groups[j]);
            let (u, p) = mann_whitney(xs, ys);
            let p_bonferroni = (p * pairs.len() as f64).min(1.0);
            Comparison {
                a: a.clone(),
                b: b.clone(),
                u,
                p,
                p_bonferroni,
                significant: p_bonferroni < alpha,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tolerance: f64) {
        assert!((a - b).abs() <= tolerance, "{a} vs {b}");
    }

    #[test]
    fn the_u_test_on_hand_checked_samples() {
        // Small, no ties: exact. U = 17 of the 20 pairs; 14 of the 126 ways to split
        // the 9 ranks into 5 and 4 give U ≥ 17 or U ≤ 3, so p = 14/126 (scipy: 0.1111).
        let male = [19.0, 22.0, 16.0, 29.0, 24.0];
        let female = [20.0, 11.0, 17.0, 12.0];
        let (u, p) = mann_whitney(&male, &female);
        assert_eq!(u, 17.0);
        close(p, 14.0 / 126.0, 1e-12);
        // Larger: the normal approximation with continuity correction. Ten values each,
        // a = 1…10, b = 6…15 shifted by 0.5 (no ties): U = Σ pairs with a > b = 10;
        // μ = 50, σ = √(10·10·21/12) = 13.2288; z = (50 − 10 − 0.5)/σ = 2.98593;
        // p = 2·(1 − Φ(z)) = 0.0028273.
        let a: Vec<f64> = (1..=10).map(f64::from).collect();
        let b: Vec<f64> = (6..=15).map(|v| f64::from(v) + 0.5).collect();
        let (u, p) = mann_whitney(&a, &b);
        assert_eq!(u, 10.0);
        close(p, 0.0028273, 1e-7);
        // Swapping the samples keeps p and gives the complementary U.
        let (u_ba, p_ba) = mann_whitney(&b, &a);
        assert_eq!(u_ba, 90.0);
        close(p_ba, p, 1e-15);
        // Exact with equal sizes (where statrs 0.19.1 errs): two fully separated samples
        // of 6 are 2 of the C(12, 6) = 924 arrangements, either way round; of 5 and 5,
        // 2 of 252. With one value of the first above one of the second (U = 1), the
        // arrangements with U ≤ 1 or U ≥ 24 are 4: p = 4/252.
        let (low, high) = (
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            [7.0, 8.0, 9.0, 10.0, 11.0, 12.0],
        );
        assert_eq!(mann_whitney(&low, &high), (0.0, 2.0 / 924.0));
        assert_eq!(mann_whitney(&high, &low), (36.0, 2.0 / 924.0));
        assert_eq!(mann_whitney(&high[..5], &low[..5]).0, 25.0);
        close(mann_whitney(&high[..5], &low[..5]).1, 2.0 / 252.0, 1e-15);
        let (u, p) = mann_whitney(&[1.0, 2.0, 3.0, 4.0, 5.5], &[5.0, 6.0, 7.0, 8.0, 9.0]);
        assert_eq!(u, 1.0);
        close(p, 4.0 / 252.0, 1e-15);
    }

    #[test]
    fn bonferroni_multiplies_by_the_number_of_pairs() {
        let a: Vec<f64> = (1..=10).map(f64::from).collect();
        let b: Vec<f64> = (6..=15).map(|v| f64::from(v) + 0.5).collect();
        let c: Vec<f64> = (1..=10).map(|v| f64::from(v) + 0.25).collect();
        let groups = vec![
            ("a".into(), a.clone()),
            ("b".into(), b.clone()),
            ("c".into(), c),
        ];
        let comparisons = pairwise(&groups, |_, _| true, 0.05).unwrap();
        assert_eq!(comparisons.len(), 3);
        let (_, p) = mann_whitney(&a, &b);
        assert_eq!(
            (comparisons[0].a.as_str(), comparisons[0].b.as_str()),
            ("a", "b")
        );
        close(comparisons[0].p_bonferroni, 3.0 * p, 1e-15);
        assert!(comparisons[0].significant);
        // a and c are nearly the same: not significant, and the correction caps at 1.
        let ac = &comparisons[1];
        assert!(
            !ac.significant && ac.p_bonferroni <= 1.0 && ac.p > 0.5,
            "{ac:?}"
        );
        // Only the pairs with the first group: two comparisons, p doubled.
        let with_a = pairwise(&groups, |i, _| i == 0, 0.05).unwrap();
        assert_eq!(with_a.len(), 2);
        assert_eq!(with_a[1].b, "c");
        close(with_a[0].p_bonferroni, 2.0 * p, 1e-15);
        assert_eq!(
            pairwise(
                &[("x".into(), vec![]), ("y".into(), vec![1.0])],
                |_, _| true,
                0.05
            ),
            Err(StatsError::Empty { group: "x".into() })
        );
        assert_eq!(
            pairwise(&[("x".into(), vec![f64::NAN])], |_, _| true, 0.05),
            Err(StatsError::NotANumber { group: "x".into() })
        );
    }

    #[test]
    fn a_cell_summary_by_hand() {
        let s = CellSummary::of(&[0.4, 0.1, 0.9, 0.6, 0.5]);
        assert_eq!(s.n, 5);
        close(s.mean, 0.5, 1e-15);
        close(s.median, 0.5, 1e-15);
        close(s.q1, 0.4, 1e-15);
        close(s.q3, 0.6, 1e-15);
        close(s.iqr, 0.2, 1e-15);
    }
}
