//! NEAT as a whole and the classic protocol: the population size holds exactly; NEAT
//! solves XOR, the sanity problem NEAT users expect (Stanley & Miikkulainen 2002,
//! section 4.2: 4,755 evaluations on average, every one of 100 runs solved); and it
//! solves the classic double pole with velocities (their section 5.1: 3,600 evaluations
//! on average); and a DPNV solution is what the protocol says it is.

use rand::RngExt as _;
use rone::classic::{Classic, ClassicReport, Task};
use rone::config::AlgorithmConfig;
use rone::neat::population::{Neat, NeatParams};
use rone::seed::stream;

fn classic(task: Task, algorithm: &str, settings: &[&str], runs: usize, cap: u64) -> ClassicReport {
    let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
    let algorithm = AlgorithmConfig::from_settings(algorithm, &settings, "test").unwrap();
    Classic::new(
        task,
        &algorithm,
        &task.default_controller(),
        runs,
        0,
        cap,
        "test",
    )
    .unwrap()
    .run()
}

#[test]
fn the_population_size_holds_exactly_whatever_the_fitness() {
    for (size, fitness_kind) in [(150, 0), (37, 1), (20, 2)] {
        let params = NeatParams {
            population: size,
            add_node: 0.2,
            add_connection: 0.3,
            ..NeatParams::default()
        };
        let mut neat = Neat::new(3, 2, params, &mut stream(5, "init", 0));
        let mut rng = stream(5, "fitness", 0);
        for g in 0..40 {
            assert_eq!(neat.population.len(), size, "generation {g}");
            // Random, all equal, or with NaNs and infinities.
            let fitness: Vec<f64> = (0..size)
                .map(|i| match fitness_kind {
                    0 => rng.random::<f64>(),
                    1 => 1.0,
                    _ if i % 3 == 0 => f64::NAN,
                    _ if i % 5 == 0 => f64::NEG_INFINITY,
                    _ => rng.random::<f64>() * 10.0,
                })
                .collect();
            neat.tell(&fitness, &mut stream(5, "tell", g));
        }
        assert_eq!(neat.population.len(), size);
    }
}

/// Measured: 10 of 10 seeds solved, 5,939 evaluations on average.
#[test]
fn neat_solves_xor_in_most_runs_within_a_few_thousand_evaluations() {
    let report = classic(Task::Xor, "neat", &[], 10, 15_000);
    let runs: Vec<Option<u64>> = report.runs.iter().map(|r| r.evaluations).collect();
    println!("XOR evaluations to solve: {runs:?}");
    assert!(report.solved >= 8, "{runs:?}");
    assert!(report.mean.unwrap() < 10_000.0, "{report:?}");
}

/// Measured over 10 seeds: all solved, 3,965 evaluations on average.
#[test]
fn neat_solves_the_classic_double_pole_with_velocities() {
    let report = classic(Task::Dpv, "neat", &[], 5, 100_000);
    let runs: Vec<Option<u64>> = report.runs.iter().map(|r| r.evaluations).collect();
    println!("DPV evaluations to solve: {runs:?}");
    assert!(report.solved >= 4, "{runs:?}");
    for run in report.runs.iter().filter(|r| r.evaluations.is_some()) {
        assert!(run.generalisation.unwrap() <= 625);
        assert_eq!(run.evaluations, Some(run.evaluations_spent));
    }
}

/// CMA-ES on DPNV with a small recurrent network (measured: 2 of these 20 seeds solved
/// within 5,000 evaluations, and 67 of 280 seeds in all, about a quarter): the
/// evaluations of a solved run are whole generations, and its champion generalises to
/// at least 200 of the 625 starts.
#[test]
fn a_dpnv_solution_passes_both_tests_and_counts_whole_generations() {
    let settings: Vec<String> = vec![];
    let algorithm = AlgorithmConfig::from_settings("cmaes", &settings, "test").unwrap();
    let controller = rone::config::ControllerConfig {
        hidden: 1,
        ..Task::Dpnv.default_controller()
    };
    let report = Classic::new(Task::Dpnv, &algorithm, &controller, 20, 0, 5_000, "test")
        .unwrap()
        .run();
    let lambda = report
        .algorithm
        .get("population")
        .and_then(toml::Value::as_integer)
        .unwrap_or_else(|| panic!("{:?}", report.algorithm)) as u64;
    assert!(report.solved >= 1, "{report:?}");
    for run in &report.runs {
        match run.evaluations {
            Some(evaluations) => {
                assert_eq!(evaluations % lambda, 0, "{run:?}");
                assert_eq!(evaluations, run.generations * lambda, "{run:?}");
                assert!(
                    (200..=625).contains(&run.generalisation.unwrap()),
                    "{run:?}"
                );
            }
            None => assert!(run.evaluations_spent <= 5_000 && run.generalisation.is_none()),
        }
    }
}

/// IPOP CMA-ES solves the classic double pole with velocities in every run (measured:
/// 10 of 10, 4,866 evaluations on average, median 2,756; without restarts 5 of 10).
#[test]
fn ipop_cmaes_solves_every_dpv_run() {
    let report = classic(Task::Dpv, "cmaes", &["restarts=ipop"], 10, 1_000_000);
    let runs: Vec<Option<u64>> = report.runs.iter().map(|r| r.evaluations).collect();
    println!("DPV evaluations to solve: {runs:?}");
    assert_eq!(report.solved, 10, "{runs:?}");
    assert!(report.runs.iter().any(|r| !r.restarts.is_empty()));
}
