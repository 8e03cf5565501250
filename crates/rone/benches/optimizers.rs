//! The optimizers' own work per generation: one ask + tell with the default λ, at
//! n = 165 (the paper's network) and n = 1000, for CMA-ES and xNES (and sNES beside
//! them). Run with `cargo bench -p rone --bench optimizers`.
//!
//! The fitness is the sphere, whose cost (O(nλ)) is negligible beside the updates. Each
//! search first runs 50 generations so that its matrices are no longer the identity; the
//! measured iterations then run generation after generation, so CMA-ES's lazy
//! eigendecomposition is amortised as in a real run. `cmaes` decomposes C at the
//! tutorial's interval (rone's default, every ⌊1/(10n(c₁+c_μ))⌋+1 generations: 2 at
//! n = 165, 9 at n = 1000); `cmaes-pycma-gap` at pycma's five times longer one
//! (⌊0.5/(n(c₁+c_μ))⌋+1: 10 and 43), to compare with pycma on equal terms.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rone::functions::Function;
use rone::optim::{Cmaes, CmaesParams, Optimizer, Snes, SnesParams, Variant, Xnes, XnesParams};
use rone::seed::stream;
use std::hint::black_box;

fn generation(optimizer: &mut dyn Optimizer, g: u64) {
    let population = optimizer.ask(&mut stream(1, "ask", g));
    let fitness: Vec<f64> = population
        .iter()
        .map(|x| -Function::Sphere.value(x))
        .collect();
    optimizer.tell(black_box(&fitness));
}

fn ask_tell(c: &mut Criterion) {
    let mut group = c.benchmark_group("ask+tell");
    group.sample_size(20);
    for n in [165, 1000] {
        let start = vec![1.0; n];
        let tutorial = CmaesParams::defaults(n, Variant::Textbook);
        let pycma_gap = CmaesParams {
            eigen_interval: (0.5 / (n as f64 * (tutorial.c_1 + tutorial.c_mu))).floor() as u64 + 1,
            ..tutorial.clone()
        };
        let optimizers: [(&str, Box<dyn Optimizer>); 4] = [
            ("cmaes", Box::new(Cmaes::new(start.clone(), tutorial))),
            (
                "cmaes-pycma-gap",
                Box::new(Cmaes::new(start.clone(), pycma_gap)),
            ),
            (
                "xnes",
                Box::new(Xnes::new(
                    start.clone(),
                    XnesParams::defaults(n, Variant::Textbook),
                )),
            ),
            (
                "snes",
                Box::new(Snes::new(
                    start.clone(),
                    SnesParams::defaults(n, Variant::Textbook),
                )),
            ),
        ];
        for (name, mut optimizer) in optimizers {
            for g in 0..50 {
                generation(optimizer.as_mut(), g);
            }
            let mut g = 50;
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    generation(optimizer.as_mut(), g);
                    g += 1;
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, ask_tell);
criterion_main!(benches);
