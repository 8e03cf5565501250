//! The conformance suite every optimizer passes, the lab variants included: ask returns
//! λ candidates of the right dimension; the same seed gives the same run; a search
//! serialised mid-way and restored continues identically; and it makes progress on the
//! sphere within a small budget.

use rone::config::AlgorithmConfig;
use rone::functions::Function;
use rone::optim::{
    Cmaes, CmaesParams, OpenAiEs, OpenAiEsParams, Optimizer, Snes, SnesParams, Sss, SssParams,
    Variant, Xnes, XnesParams,
};
use rone::seed::stream;
use serde::Serialize;
use serde::de::DeserializeOwned;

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
    optimizer: &mut dyn Optimizer,
    seed: u64,
    generations: std::ops::Range<u64>,
) -> Vec<Vec<Vec<f64>>> {
    generations
        .map(|g| {
            let population = optimizer.ask(&mut stream(seed, "ask", g));
            optimizer.tell(&sphere(&population));
            population
        })
        .collect()
}

fn conformance<O>(name: &str, make: impl Fn() -> O, lambda: usize)
where
    O: Optimizer + Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
{
    // ask returns λ candidates of dimension d
    let mut o = make();
    let population = o.ask(&mut stream(1, "ask", 0));
    assert_eq!(population.len(), lambda, "{name}: λ");
    assert!(population.iter().all(|x| x.len() == D), "{name}: dimension");
    o.tell(&sphere(&population));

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
    let mut restored: O = serde_json::from_str(&json).unwrap();
    assert_eq!(restored, a, "{name}: restored state");
    assert_eq!(
        trace(&mut a, 7, 30..60),
        trace(&mut restored, 7, 30..60),
        "{name}: continues"
    );
    assert_eq!(a, restored, "{name}: same state after");

    // progress on the sphere: the best of the last generation beats the first's by far
    let mut o = make();
    let first = o.ask(&mut stream(3, "ask", 0));
    let start = first
        .iter()
        .map(|x| Function::Sphere.value(x))
        .fold(f64::INFINITY, f64::min);
    o.tell(&sphere(&first));
    let last = trace(&mut o, 3, 1..300).pop().unwrap();
    let end = last
        .iter()
        .map(|x| Function::Sphere.value(x))
        .fold(f64::INFINITY, f64::min);
    assert!(
        end < start / 10.0,
        "{name}: sphere {start} → {end} in 300 generations"
    );
}

fn x0() -> Vec<f64> {
    vec![2.0; D]
}

#[test]
fn xnes_conforms() {
    for variant in [Variant::Textbook, Variant::Lab] {
        let params = XnesParams::defaults(D, variant);
        let lambda = params.population;
        conformance(
            &format!("xNES {variant:?}"),
            || Xnes::new(x0(), params.clone()),
            lambda,
        );
    }
}

#[test]
fn snes_conforms() {
    for variant in [Variant::Textbook, Variant::Lab] {
        let params = SnesParams::defaults(D, variant);
        let lambda = params.population;
        conformance(
            &format!("sNES {variant:?}"),
            || Snes::new(x0(), params.clone()),
            lambda,
        );
    }
}

#[test]
fn cmaes_conforms() {
    let mut active = CmaesParams::defaults(D, Variant::Textbook);
    active.active = true;
    for params in [
        CmaesParams::defaults(D, Variant::Textbook),
        active,
        CmaesParams::defaults(D, Variant::Lab),
    ] {
        let lambda = params.population;
        let name = format!("CMA-ES {:?} active={}", params.variant, params.active);
        conformance(&name, || Cmaes::new(x0(), params.clone()), lambda);
    }
}

#[test]
fn sss_conforms() {
    let params = SssParams {
        parents: 10,
        mutation_rate: 0.2,
        ..SssParams::default()
    };
    conformance(
        "SSS",
        || Sss::new(D, params.clone(), &mut stream(1, "init", 0)),
        20,
    );
}

#[test]
fn openai_es_conforms() {
    let params = OpenAiEsParams {
        step: 0.1,
        ..OpenAiEsParams::default()
    };
    conformance("OpenAI-ES", || OpenAiEs::new(x0(), params.clone()), 40);
}

/// The optimizers the experiment file builds are these same ones, for every name.
#[test]
fn every_name_builds_its_optimizer() {
    for name in ["xnes", "snes", "cmaes", "sss", "openai-es"] {
        let algorithm = AlgorithmConfig::from_settings(name, &[], "test")
            .unwrap()
            .resolve(D, "test")
            .unwrap();
        let mut optimizer = algorithm
            .optimizer_from(D, None, &mut stream(1, "init", 0))
            .unwrap();
        let mut population = optimizer.ask(&mut stream(1, "ask", 0));
        population.extend(optimizer.extra_candidate());
        assert_eq!(
            population.len(),
            algorithm.candidates_per_generation(),
            "{name}"
        );
    }
    let neat = AlgorithmConfig::from_settings("neat", &[], "test")
        .unwrap()
        .resolve(D, "test")
        .unwrap();
    assert!(
        neat.optimizer_from(D, None, &mut stream(1, "init", 0))
            .is_none()
    );
}
