//! Swarm episodes per second on one core: 10 robots, 1000 steps, each robot stepping
//! its own copy of the paper's fully recurrent 15-10-4 network (random weights in ±1).
//! Run with `cargo bench -p rone --bench swarm`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::RngExt;
use rone::net::{Controller, Network, NetworkKind, NetworkSpec};
use rone::problems::Problem;
use rone::problems::swarm::{SwarmConfig, SwarmForaging};
use rone::seed::stream;
use rone::variation::Sampling;
use std::hint::black_box;

fn episodes(c: &mut Criterion) {
    let problem = SwarmForaging::new(&SwarmConfig::default());
    let spec = NetworkSpec::new(NetworkKind::FullyRecurrent, 15, 10, 4);
    let mut rng = stream(1, "bench", 0);
    let params: Vec<f64> = (0..spec.parameter_count())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let starts = problem
        .variation_space()
        .sample(Sampling::Uniform, &mut stream(1, "bench", 1), 8);
    let make = || Box::new(Network::new(spec, &params)) as Box<dyn Controller>;
    let mut group = c.benchmark_group("swarm");
    group.sample_size(20);
    group.throughput(Throughput::Elements(starts.len() as u64));
    group.bench_function("episodes_10_robots_1000_steps", |b| {
        b.iter(|| {
            for start in &starts {
                black_box(problem.episode(&make, start, &mut |_| {}));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, episodes);
criterion_main!(benches);
