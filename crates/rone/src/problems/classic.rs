//! The classic double-pole benchmarks the field measures itself by (spec: the Gomez /
//! Stanley protocol): balancing from the standard start, with velocities (DPV) or
//! without (DPNV), scored by evaluations to a solution.
//!
//! - DPV: the classic physics ([`DoublePoleVariant::ClassicMarkov`]), start (0, 0, 0.07, 0, 0, 0);
//!   solved when a controller balances 100,000 steps.
//! - DPNV: no velocity inputs ([`DoublePoleVariant::ClassicNonmarkov`]); evolution maximises
//!   Gruau's anti-jiggle fitness over 1000 steps ([`gruau_fitness`]); solved when the
//!   generation's champion balances 100,000 steps and then 1000 steps from at least 200
//!   of the 625 generalisation starts ([`generalisation_starts`]).

use super::double_pole::{DoublePole, DoublePoleConfig, DoublePoleVariant, State};
use crate::net::Controller;

/// The standard start: the long pole at 0.07 rad (about 4°), everything else at rest.
pub const STANDARD_START: State = [0.0, 0.0, 0.07, 0.0, 0.0, 0.0];

/// Steps a solution must balance.
pub const SOLVED_STEPS: u32 = 100_000;

/// The double pole of `variant` with episodes of `max_steps`.
pub fn classic_pole(variant: DoublePoleVariant, max_steps: u32) -> DoublePole {
    DoublePole::new(&DoublePoleConfig {
        max_steps,
        ..DoublePoleConfig::for_variant(variant)
    })
}

/// Gruau's fitness of one 1000-step episode of `controller` (reset first) on `pole`
/// (episodes of 1000 steps) from `start`: with t the steps balanced,
/// `F = 0.1·t/1000 + 0.9·0.75/J` when t > 100, else `0.1·t/1000`, where J sums
/// `|x| + |ẋ| + |θ1| + |θ̇1|` (SI values) over the last 100 balanced steps.
pub fn gruau_fitness(pole: &DoublePole, controller: &mut dyn Controller, start: State) -> f64 {
    controller.reset();
    let mut last = [0.0; 100];
    let mut count = 0usize;
    let outcome = pole.run_watched(controller, start, |s, failed| {
        if !failed {
            last[count % 100] = s[0].abs() + s[1].abs() + s[2].abs() + s[3].abs();
            count += 1;
        }
    });
    let t = f64::from(outcome.balanced);
    let f1 = 0.1 * t / 1000.0;
    if outcome.balanced > 100 {
        f1 + 0.9 * 0.75 / last.iter().sum::<f64>()
    } else {
        f1
    }
}

/// The 625 generalisation starts: every combination of 5 levels of x, ẋ, θ1 and θ̇1
/// (the short pole at rest), in the order x, ẋ, θ1, θ̇1 with the last varying fastest.
pub fn generalisation_starts() -> Vec<State> {
    let levels = |a: f64, b: f64| [-a, -b, 0.0, b, a];
    let mut starts = Vec::with_capacity(625);
    for x in levels(1.944, 1.08) {
        for x_dot in levels(1.215, 0.675) {
            for theta in levels(0.0565, 0.0314) {
                for theta_dot in levels(0.1351, 0.0750) {
                    starts.push([x, x_dot, theta, theta_dot, 0.0, 0.0]);
                }
            }
        }
    }
    starts
}

/// How many of the 625 generalisation starts `controller` balances for the whole of an
/// episode of `pole` (episodes of 1000 steps).
pub fn generalisation(pole: &DoublePole, controller: &mut dyn Controller) -> usize {
    generalisation_starts()
        .into_iter()
        .filter(|&start| balances(pole, controller, start))
        .count()
}

/// Whether `controller` (reset first) balances a whole episode of `pole` from `start`.
pub fn balances(pole: &DoublePole, controller: &mut dyn Controller, start: State) -> bool {
    controller.reset();
    let outcome = pole.run(controller, start);
    outcome.balanced == outcome.steps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A controller that always pushes with `force` (an action in [−1, 1]).
    struct Constant([f64; 1]);

    impl Controller for Constant {
        fn reset(&mut self) {}
        fn step(&mut self, _: &[f64]) -> &[f64] {
            &self.0
        }
    }

    #[test]
    fn the_generalisation_set_has_625_distinct_starts_on_the_published_levels() {
        let starts = generalisation_starts();
        assert_eq!(starts.len(), 625);
        let distinct: std::collections::BTreeSet<String> =
            starts.iter().map(|s| format!("{s:?}")).collect();
        assert_eq!(distinct.len(), 625);
        assert_eq!(starts[0], [-1.944, -1.215, -0.0565, -0.1351, 0.0, 0.0]);
        assert_eq!(starts[312], [0.0; 6]);
        assert!(starts.iter().all(|s| s[4] == 0.0 && s[5] == 0.0));
    }

    #[test]
    fn gruau_fitness_by_hand() {
        // Doing nothing, the poles fall: t is the steps until the first failure, and
        // with t ≤ 100 the fitness is 0.1·t/1000.
        let pole = classic_pole(DoublePoleVariant::ClassicNonmarkov, 1000);
        let t = pole.run(&mut Constant([0.0]), STANDARD_START).balanced;
        assert!(t <= 100, "{t}");
        let f = gruau_fitness(&pole, &mut Constant([0.0]), STANDARD_START);
        assert_eq!(f, 0.1 * f64::from(t) / 1000.0);
    }

    #[test]
    fn gruau_fitness_sums_the_last_hundred_steps() {
        // Without gravity and without a push, a cart started at 0.01 m/s glides and
        // nothing falls: 1000 steps balanced, and J is the sum over the last 100 states.
        let pole = DoublePole::new(&DoublePoleConfig {
            gravity: 0.0,
            max_steps: 1000,
            ..DoublePoleConfig::for_variant(DoublePoleVariant::ClassicNonmarkov)
        });
        let start = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0];
        let mut states = Vec::new();
        let outcome = pole.run_watched(&mut Constant([0.0]), start, |s, _| states.push(*s));
        assert_eq!(outcome.balanced, 1000);
        let j: f64 = states[900..]
            .iter()
            .map(|s| s[0].abs() + s[1].abs() + s[2].abs() + s[3].abs())
            .sum();
        assert!(j > 0.0);
        let expected = 0.1 + 0.9 * 0.75 / j;
        let f = gruau_fitness(&pole, &mut Constant([0.0]), start);
        assert!(
            (f - expected).abs() <= 1e-12 * expected,
            "{f} vs {expected}"
        );
    }

    #[test]
    fn balancing_is_judged_on_the_whole_episode() {
        let pole = classic_pole(DoublePoleVariant::ClassicMarkov, 1000);
        assert!(balances(&pole, &mut Constant([0.0]), [0.0; 6]));
        assert!(!balances(&pole, &mut Constant([0.0]), STANDARD_START));
        assert_eq!(generalisation(&pole, &mut Constant([1.0])), 0);
    }
}
