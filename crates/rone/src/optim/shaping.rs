//! Ranking and rank-based fitness shaping shared by the optimizers.

/// Indices of `fitness` from best to worst. NaN and infinite values rank below every
/// finite value; ties keep index order, so the ranking is deterministic.
pub fn ranking(fitness: &[f64]) -> Vec<usize> {
    let key = |f: f64| if f.is_finite() { f } else { f64::NEG_INFINITY };
    let mut order: Vec<usize> = (0..fitness.len()).collect();
    order.sort_by(|&a, &b| key(fitness[b]).total_cmp(&key(fitness[a])));
    order
}

/// The NES utilities of Wierstra et al. (2014), section 3.1 and Algorithms 5 and 6:
/// for rank k = 1…λ (best first)
/// `u_k = max(0, ln(λ/2 + 1) − ln k) / Σ_j max(0, ln(λ/2 + 1) − ln j) − 1/λ`.
/// They sum to 0.
pub fn nes_utilities(lambda: usize) -> Vec<f64> {
    let top = (lambda as f64 / 2.0 + 1.0).ln();
    let raw: Vec<f64> = (1..=lambda)
        .map(|k| (top - (k as f64).ln()).max(0.0))
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter()
        .map(|r| r / total - 1.0 / lambda as f64)
        .collect()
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
}
