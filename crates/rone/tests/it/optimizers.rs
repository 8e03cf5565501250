//! The conformance suite every algorithm of rone's list passes, as the run holds it (an
//! [`AnySearch`] built from its `[algorithm]` keys), its variants included: ask returns
//! λ candidates of the right dimension (with the extra one, as many as the run budgets);
//! the same seed gives the same run; a search serialised mid-way and restored continues
//! identically; and it makes progress on the sphere within a small budget.

use rone::config::{Algorithm, AlgorithmConfig};
use rone::functions::Function;
use rone::search::{AnySearch, Genotype, Search};
use rone::seed::stream;

const D: usize = 8;

fn sphere(population: &[Vec<f64>]) -> Vec<f64> {
    population
        .iter()
        .map(|x| -Function::Sphere.value(x))
        .collect()
}

/// Runs `generations` of ask/tell on the sphere from seed `seed`, returning every
/// population asked for.
fn trace(
    search: &mut AnySearch,
    seed: u64,
    generations: std::ops::Range<u64>,
) -> Vec<Vec<Vec<f64>>> {
    generations
        .map(|g| {
            let population = ask(search, &mut stream(seed, "ask", g));
            search.tell(&sphere(&population), &mut stream(seed, "tell", g));
            population
        })
        .collect()
}

/// The vectors a search asks for.
fn ask(search: &mut AnySearch, rng: &mut rone::seed::Rng) -> Vec<Vec<f64>> {
    search
        .ask(rng)
        .into_iter()
        .map(|g| match g {
            Genotype::Vector(v) => v,
            Genotype::Neat(_) => panic!("a vector algorithm asks vectors"),
        })
        .collect()
}

fn conformance(name: &str, make: impl Fn() -> AnySearch, lambda: usize) {
    // ask returns λ candidates of dimension d
    let mut o = make();
    let population = ask(&mut o, &mut stream(1, "ask", 0));
    let extra = usize::from(o.extra_candidate().is_some());
    assert_eq!(population.len() + extra, lambda, "{name}: λ");
    assert!(population.iter().all(|x| x.len() == D), "{name}: dimension");
    o.tell(&sphere(&population), &mut stream(1, "tell", 0));

    // the same seed gives the same run; another seed another
    let (mut a, mut b, mut c) = (make(), make(), make());
    assert_eq!(
        trace(&mut a, 7, 0..30),
        trace(&mut b, 7, 0..30),
        "{name}: same seed"
    );
    assert_ne!(
        trace(&mut c, 8, 0..30),
        trace(&mut make(), 7, 0..30),
        "{name}: other seed"
    );
    assert_eq!(a, b, "{name}: same state");

    // serialised mid-way and restored, it continues identically
    let json = serde_json::to_string(&a).unwrap();
    let mut restored: AnySearch = serde_json::from_str(&json).unwrap();
    assert_eq!(restored, a, "{name}: restored state");
    assert_eq!(
        trace(&mut a, 7, 30..60),
        trace(&mut restored, 7, 30..60),
        "{name}: continues"
    );
    assert_eq!(a, restored, "{name}: same state after");

    // progress on the sphere: the search's centre (or, for a search without one, the best
    // of its last generation) beats the first generation's best by far. The centre, not
    // the last generation's best, where there is one: the lab's sNES still samples with a
    // wide σ after 300 generations, so its last generation's best missed the mark from
    // 25 of 40 seeds while its centre was near the optimum.
    let mut o = make();
    let first = ask(&mut o, &mut stream(3, "ask", 0));
    let start = first
        .iter()
        .map(|x| Function::Sphere.value(x))
        .fold(f64::INFINITY, f64::min);
    o.tell(&sphere(&first), &mut stream(3, "tell", 0));
    let last = trace(&mut o, 3, 1..300).pop().unwrap();
    let end = match o.centre() {
        Some(centre) => Function::Sphere.value(centre),
        None => last
            .iter()
            .map(|x| Function::Sphere.value(x))
            .fold(f64::INFINITY, f64::min),
    };
    assert!(
        end < start / 10.0,
        "{name}: sphere {start} → {end} in 300 generations"
    );
}

/// The settings each algorithm is checked with beyond its defaults: its variants, and
/// for SSS and OpenAI-ES a step that makes progress on the sphere within the budget.
fn variants(name: &str) -> Vec<Vec<&'static str>> {
    let mut sets = match name {
        "xnes" | "snes" => vec![vec!["variant=lab"]],
        "cmaes" => vec![
            vec!["active=true"],
            vec!["variant=lab"],
            vec!["evaluate_centre=true"],
        ],
        "sss" => vec![vec!["parents=10", "mutation_rate=0.2"]],
        "openai-es" => vec![vec!["step=0.1"], vec!["step=0.1", "evaluate_centre=false"]],
        "pgpe" => vec![vec!["evaluate_centre=true"]],
        _ => vec![],
    };
    if !matches!(name, "sss" | "openai-es") {
        sets.insert(0, vec![]);
    }
    sets
}

/// Every algorithm of the list, from its `[algorithm]` keys as a run reads them, each
/// variant started at x0 = 2·1, conforms; its generation is as many candidates as the
/// run budgets for it.
#[test]
fn every_listed_algorithm_conforms() {
    assert_eq!(
        Algorithm::VECTOR_ALGORITHMS.len() + 1,
        Algorithm::NAMES.len()
    );
    for &(name, _) in Algorithm::VECTOR_ALGORITHMS {
        for settings in variants(name) {
            let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
            let algorithm = AlgorithmConfig::from_settings(name, &settings, "test")
                .unwrap()
                .resolve(D, "test")
                .unwrap();
            let make = || {
                algorithm
                    .vector_search(D, Some(&[2.0; D]), &mut stream(1, "init", 0))
                    .unwrap()
            };
            let label = format!("{name} {settings:?}");
            conformance(&label, make, algorithm.candidates_per_generation());
        }
    }
}

/// NEAT, beside the list, has no vector optimizer.
#[test]
fn neat_is_not_a_vector_optimizer() {
    let neat = AlgorithmConfig::from_settings("neat", &[], "test")
        .unwrap()
        .resolve(D, "test")
        .unwrap();
    assert!(
        neat.optimizer_from(D, None, &mut stream(1, "init", 0))
            .is_none()
    );
}
