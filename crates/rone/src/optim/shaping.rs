//! Ranking and the rank-based fitness shaping shared by the optimizers. Every shaping
//! depends on ranks only, so any monotone change of the fitness leaves a search unchanged.

/// The value a fitness is compared by: itself if finite, else −∞, so that NaN and
/// infinite values rank below every finite value.
pub fn rank_key(fitness: f64) -> f64 {
    if fitness.is_finite() {
        fitness
    } else {
        f64::NEG_INFINITY
    }
}

/// Indices of `fitness` from best to worst by [`rank_key`]; ties keep index order, so the
/// ranking is deterministic.
pub fn ranking(fitness: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..fitness.len()).collect();
    order.sort_by(|&a, &b| rank_key(fitness[b]).total_cmp(&rank_key(fitness[a])));
    order
}

/// The NES utilities of Wierstra et al. (2014), section 3.1 and Algorithms 5 and 6:
/// for rank k = 1…λ (best first)
/// `u_k = max(0, ln(λ/2 + 1) − ln k) / Σ_j max(0, ln(λ/2 + 1) − ln j) − 1/λ`.
/// They sum to 0.
pub fn nes_utilities(lambda: usize) -> Vec<f64> {
    let top = libm::log(lambda as f64 / 2.0 + 1.0);
    let raw: Vec<f64> = (1..=lambda)
        .map(|k| (top - libm::log(k as f64)).max(0.0))
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter()
        .map(|r| r / total - 1.0 / lambda as f64)
        .collect()
}

/// The recombination weights of the paper's lab code (from PyBrain), used by its CMA-ES
/// and xNES: for rank k (best first) `ln(μ + 1) − ln k` for k ≤ μ, 0 after, normalised
/// to sum 1. The lab's μ is ⌊λ/2⌋.
pub fn lab_weights(lambda: usize, mu: usize) -> Vec<f64> {
    let raw: Vec<f64> = (1..=lambda)
        .map(|k| {
            if k <= mu {
                libm::log((mu + 1) as f64) - libm::log(k as f64)
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|r| r / total).collect()
}

/// The weights of the paper's lab sNES: for rank k (best first) `μ + 1 − k` for
/// k ≤ μ = ⌊λ/2⌋, 0 after, normalised to sum 1 (linear in rank over the top half).
pub fn lab_linear_weights(lambda: usize) -> Vec<f64> {
    let mu = lambda / 2;
    let total = (mu * (mu + 1) / 2) as f64;
    (1..=lambda)
        .map(|k| {
            if k <= mu {
                (mu + 1 - k) as f64 / total
            } else {
                0.0
            }
        })
        .collect()
}

/// Centred ranks (Salimans et al. 2017): the worst of n scores gets −0.5, the best +0.5,
/// evenly spaced between, in the order of `fitness`.
pub fn centred_ranks(fitness: &[f64]) -> Vec<f64> {
    let n = fitness.len();
    let mut ranks = vec![0.0; n];
    if n < 2 {
        return ranks;
    }
    for (position, &index) in ranking(fitness).iter().enumerate() {
        ranks[index] = (n - 1 - position) as f64 / (n - 1) as f64 - 0.5;
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranking_puts_non_finite_last() {
        let order = ranking(&[0.5, f64::NAN, 2.0, f64::INFINITY, -1.0, 2.0]);
        assert_eq!(order, vec![2, 5, 0, 4, 1, 3]);
    }

    #[test]
    fn utilities_sum_to_zero_and_decrease() {
        for lambda in [4, 10, 19, 100] {
            let u = nes_utilities(lambda);
            assert!(u.iter().sum::<f64>().abs() < 1e-12);
            assert!(u.windows(2).all(|w| w[0] >= w[1]));
            assert!(u[0] > 0.0 && u[lambda - 1] == -1.0 / lambda as f64);
        }
    }

    #[test]
    fn lab_weights_cover_the_top_half() {
        for lambda in [4, 5, 19] {
            for w in [lab_weights(lambda, lambda / 2), lab_linear_weights(lambda)] {
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                assert!(w.windows(2).all(|p| p[0] > p[1] || p[1] == 0.0));
                assert_eq!(w.iter().filter(|&&x| x > 0.0).count(), lambda / 2);
            }
        }
        // μ = 2: ln 3 − ln 1 and ln 3 − ln 2, normalised; 2/3 and 1/3.
        let w = lab_weights(4, 2);
        assert!((w[0] - libm::log(3.0) / (2.0 * libm::log(3.0) - libm::log(2.0))).abs() < 1e-15);
        assert_eq!(lab_linear_weights(4)[..2], [2.0 / 3.0, 1.0 / 3.0]);
    }

    #[test]
    fn centred_ranks_span_half_to_half() {
        let r = centred_ranks(&[3.0, f64::NAN, 7.0, 1.0, 5.0]);
        assert_eq!(r, vec![0.0, -0.5, 0.5, -0.25, 0.25]);
    }
}
