//! Every vector algorithm of rone's list, from its `[algorithm]` keys, in a plain ask/tell
//! loop on the 10-dimensional Rastrigin function from x0 = 3·1, σ0 = 2 where the algorithm
//! has one; then one optimizer built directly from its parameters.
//!
//! `cargo run --release -p rone --example ask_tell`

use rone::config::{Algorithm, AlgorithmConfig};
use rone::functions::Function;
use rone::keys::KeyGroup as _;
use rone::optim::{Optimizer, Pgpe, PgpeParams};
use rone::seed::stream;

const D: usize = 10;
const GENERATIONS: u64 = 2000;

/// The best (lowest) value of `function` in `GENERATIONS` generations of `optimizer`,
/// which maximises and is therefore told −f. Generation g draws from the stream
/// ("ask", g) of seed 1, so the loop gives the same numbers on every run.
fn minimise(optimizer: &mut dyn Optimizer, function: Function) -> f64 {
    let mut best = f64::INFINITY;
    for generation in 0..GENERATIONS {
        let candidates = optimizer.ask(&mut stream(1, "ask", generation));
        let values: Vec<f64> = candidates.iter().map(|x| function.value(x)).collect();
        best = values.iter().copied().fold(best, f64::min);
        let fitness: Vec<f64> = values.iter().map(|v| -v).collect();
        optimizer.tell(&fitness);
    }
    best
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("Rastrigin, d = {D}, {GENERATIONS} generations, from x0 = 3·1:");
    for &(name, _) in Algorithm::VECTOR_ALGORITHMS {
        // The keys as an experiment file's [algorithm] section would give them.
        let settings: Vec<String> = match name {
            "cmaes" | "xnes" | "snes" => vec!["sigma0=2".into()],
            _ => Vec::new(),
        };
        let algorithm =
            AlgorithmConfig::from_settings(name, &settings, "ask_tell")?.resolve(D, "ask_tell")?;
        let mut optimizer = algorithm
            .optimizer_from(D, Some(&[3.0; D]), &mut stream(1, "init", 0))
            .expect("a vector algorithm has an optimizer");
        let best = minimise(optimizer.as_mut(), Function::Rastrigin);
        println!(
            "  {name:>10} (λ = {:>3}): best {best:.3e}, step size {:.2e}",
            algorithm.candidates_per_generation(),
            optimizer.step_size()
        );
    }

    // An optimizer from its parameters: the defaults for D dimensions, two keys set.
    let params = PgpeParams::with(D, &[("samples", 50.into()), ("sigma0", 1.0.into())]);
    let mut pgpe = Pgpe::new(vec![3.0; D], params);
    let best = minimise(&mut pgpe, Function::Sphere);
    println!("PGPE with 50 directions on the sphere: best {best:.3e}");
    Ok(())
}
