//! The optimizers on the standard test functions in 10 dimensions, against the reference
//! medians of the guide's table (docs/algorithms.md, "Checking an algorithm": purecma with
//! the tutorial's step-size rule for CMA-ES, from tools/purecma-reference.py; a
//! transcription of the JMLR algorithms for the NES; evaluations to f ≤ 1e-8
//! over 25 seeds; x0 = 0.5·1 for sphere and ellipsoid, 0 for Rosenbrock; σ0 = 0.5; the
//! default λ and learning rates), through the same code that `rone functions` runs.
//!
//! The tolerance is ±10% of the reference median, the bound the guide states. Over 25 seeds the median's own spread is a few percent, so a faithful
//! implementation passes, while a wrong learning rate, weight or update (each of which
//! moves these numbers by far more) fails. The seeds are fixed, so the test is
//! deterministic.

use rone::config::AlgorithmConfig;
use rone::functions::{Benchmark, BenchmarkReport, Function};

fn benchmark(algorithm: &str, function: Function) -> BenchmarkReport {
    benchmark_with(algorithm, function, &[])
}

fn benchmark_with(algorithm: &str, function: Function, settings: &[&str]) -> BenchmarkReport {
    let x0 = if function == Function::Rosenbrock {
        0.0
    } else {
        0.5
    };
    let mut settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
    settings.push("sigma0=0.5".into());
    let algorithm = AlgorithmConfig::from_settings(algorithm, &settings, "test")
        .unwrap()
        .resolve(10, "test")
        .unwrap();
    Benchmark {
        algorithm,
        function,
        dim: 10,
        runs: 25,
        target: 1e-8,
        max_evaluations: 100_000,
        x0: Some(x0),
        seed: 0,
    }
    .run()
    .unwrap()
}

fn check(algorithm: &str, function: Function, reference: f64, at_least_solved: usize) {
    let report = benchmark(algorithm, function);
    let median = report.median.expect("some runs are solved");
    println!(
        "{algorithm} {function:?}: median {median} evaluations, {} of 25 solved (reference {reference})",
        report.solved
    );
    assert!(
        report.solved >= at_least_solved,
        "{algorithm} {function:?}: {} solved",
        report.solved
    );
    let ratio = median / reference;
    assert!(
        (0.9..=1.1).contains(&ratio),
        "{algorithm} {function:?}: median {median}, reference {reference}"
    );
}

#[test]
fn cmaes_sphere() {
    check("cmaes", Function::Sphere, 1240.0, 25);
}

#[test]
fn cmaes_ellipsoid() {
    check("cmaes", Function::Ellipsoid, 5720.0, 25);
}

#[test]
fn cmaes_rosenbrock() {
    check("cmaes", Function::Rosenbrock, 6060.0, 23);
}

#[test]
fn xnes_sphere() {
    check("xnes", Function::Sphere, 5720.0, 25);
}

#[test]
fn xnes_ellipsoid() {
    check("xnes", Function::Ellipsoid, 8450.0, 25);
}

#[test]
fn xnes_rosenbrock() {
    check("xnes", Function::Rosenbrock, 10170.0, 25);
}

#[test]
fn snes_sphere() {
    check("snes", Function::Sphere, 1780.0, 25);
}

#[test]
fn snes_ellipsoid() {
    check("snes", Function::Ellipsoid, 2620.0, 25);
}

/// A separable method cannot follow Rosenbrock's curved valley to 1e-8.
#[test]
fn snes_does_not_solve_rosenbrock() {
    let report = benchmark("snes", Function::Rosenbrock);
    assert_eq!(report.solved, 0, "{:?}", report.runs);
}

/// Active CMA (negative weights for the worst half) learns the ellipsoid's scaling
/// faster: the tutorial's reason for it. Measured: 4,040 against 5,640.
#[test]
fn active_cmaes_is_faster_on_the_ellipsoid() {
    let passive = benchmark("cmaes", Function::Ellipsoid).median.unwrap();
    let active = benchmark_with("cmaes", Function::Ellipsoid, &["active=true"]);
    assert_eq!(active.solved, 25);
    let active = active.median.unwrap();
    assert!(
        active < 0.85 * passive,
        "active {active}, passive {passive}"
    );
}

/// IPOP and BIPOP CMA-ES on 10-D Rastrigin, the set-up of docs/algorithms.md (x0 = 3·1,
/// σ0 = 2, target 1e-8; 10 seeds, from 1): every run solved, as pycma 4.6 solves
/// every one (measured medians: pycma IPOP 60,833 and BIPOP 102,392 evaluations over
/// 50 seeds; rone 81,930 and 124,748, and with active CMA, pycma's default, 54,940 and
/// 79,643; on these 10 seeds IPOP needs at most 85,710 and BIPOP 215,069). Without
/// restarts CMA-ES gets stuck in a local minimum (0 of these 10 within 200,000).
#[test]
fn cmaes_restarts_solve_rastrigin() {
    let run = |settings: &[&str], max_evaluations| {
        let mut settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
        settings.push("sigma0=2".into());
        let algorithm = AlgorithmConfig::from_settings("cmaes", &settings, "test")
            .unwrap()
            .resolve(10, "test")
            .unwrap();
        Benchmark {
            algorithm,
            function: Function::Rastrigin,
            dim: 10,
            runs: 10,
            target: 1e-8,
            max_evaluations,
            x0: Some(3.0),
            seed: 1,
        }
        .run()
        .unwrap()
    };
    for strategy in ["ipop", "bipop"] {
        let report = run(&[&format!("restarts={strategy}")], 10_000_000);
        println!("{strategy}: median {:?}", report.median);
        assert_eq!(report.solved, 10, "{strategy}: {:?}", report.runs);
        assert!(
            report.runs.iter().any(|r| !r.restarts.is_empty()),
            "{strategy}: solved without a restart"
        );
    }
    let plain = run(&[], 200_000);
    assert!(plain.solved <= 3, "{:?}", plain.runs);
}
