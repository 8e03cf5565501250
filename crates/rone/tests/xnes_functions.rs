//! xNES on the standard test functions in 10 dimensions, against the reference medians
//! of spec/algorithms.md (evaluations to f ≤ 1e-8 over 25 seeds; x0 = 0.5·1 for sphere
//! and ellipsoid, 0 for Rosenbrock; σ0 = 0.5; the default λ and learning rates).
//!
//! The tolerance is ±10% of the reference median: the spec's bound for a correct
//! transcription. Over 25 seeds the median's own spread is a few percent (the runs of
//! one function differ by about ±10% from each other, and the median of 25 shrinks that
//! by about five), so a faithful implementation passes with room, while a wrong learning
//! rate, utility or update (each of which moves these numbers by far more) fails.

use rone::functions::{Function, minimise};
use rone::optim::{Xnes, XnesParams};
use rone::seed::stream;

fn median_evaluations(function: Function, x0: f64) -> (u64, usize) {
    let d = 10;
    let mut solved: Vec<u64> = (0..25)
        .filter_map(|seed| {
            let params = XnesParams {
                sigma0: 0.5,
                ..XnesParams::defaults(d)
            };
            let mut xnes = Xnes::new(vec![x0; d], params);
            minimise(&mut xnes, function, 1e-8, 100_000, |g| {
                stream(seed, "ask", g)
            })
            .evaluations_to_target
        })
        .collect();
    solved.sort_unstable();
    (solved[solved.len() / 2], solved.len())
}

fn check(function: Function, x0: f64, reference: f64) {
    let (median, solved) = median_evaluations(function, x0);
    println!(
        "{function:?}: median {median} evaluations over {solved} solved runs (reference {reference})"
    );
    assert_eq!(solved, 25, "{function:?}: every run must reach 1e-8");
    let ratio = median as f64 / reference;
    assert!(
        (0.9..=1.1).contains(&ratio),
        "{function:?}: median {median}, reference {reference}"
    );
}

#[test]
fn sphere_10d() {
    check(Function::Sphere, 0.5, 5720.0);
}

#[test]
fn ellipsoid_10d() {
    check(Function::Ellipsoid, 0.5, 8450.0);
}

#[test]
fn rosenbrock_10d() {
    check(Function::Rosenbrock, 0.0, 10170.0);
}
