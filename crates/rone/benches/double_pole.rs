//! Double-pole control steps per second on one core with the paper's 165-parameter
//! fully recurrent network, over random starts of the extended problem.
//!
//! Run with `cargo bench -p rone --bench double_pole`. Two controllers: one evolved by
//! `rone run` (episodes mostly long, the steady-state cost of a step) and a random one
//! (episodes of a few dozen steps, so episode set-up and lane refills count too). Each
//! is run through the serial evaluator as a run runs it (`evaluator`: the lockstep
//! episodes on the widest vector instructions of this processor, named in the line),
//! then through the lockstep episodes on every instruction set this processor has
//! (`lockstep_avx512`: 16 lanes in two 512-bit registers; `lockstep_avx2`: 8 lanes in
//! two 256-bit registers; `lockstep_portable`: 8 lanes in a plain array), and through
//! the scalar reference episode by episode (`scalar`), all in the same run. Criterion's
//! throughput line reports the steps per second. The first line printed names the
//! processor's vector instruction sets.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rone::eval::Evaluator;
use rone::lanes::Isa;
use rone::net::{Network, NetworkKind, NetworkSpec};
use rone::problems::double_pole::{DoublePole, DoublePoleConfig};
use rone::problems::{Candidate, Problem};
use rone::search::{Encoding, Genotype};
use rone::seed::stream;
use rone::variation::{Conditions, Sampling};
use std::hint::black_box;

const EVOLVED: &str = include_str!("data/dpole-xnes.json");

/// The scalar reference: each episode on its own through `DoublePole::run`; the total
/// of control steps.
fn scalar_steps(
    pole: &DoublePole,
    spec: NetworkSpec,
    params: &[f64],
    starts: &[Conditions],
) -> u64 {
    let mut net = Network::new(spec, params);
    starts
        .iter()
        .map(|c| {
            net.reset();
            let v = &c.values;
            u64::from(
                pole.run(&mut net, [v[0], v[1], v[2], v[3], v[4], v[5]])
                    .steps,
            )
        })
        .sum()
}

fn steps_per_second(c: &mut Criterion) {
    let isas: Vec<&str> = Isa::available().iter().map(|isa| isa.name()).collect();
    println!("vector instruction sets here: {}", isas.join(", "));
    let pole = DoublePole::new(&DoublePoleConfig::default());
    let spec = NetworkSpec::new(NetworkKind::FullyRecurrent, 3, 10, 1);
    let evolved: serde_json::Value = serde_json::from_str(EVOLVED).expect("valid bench data");
    let evolved: Vec<f64> =
        serde_json::from_value(evolved["parameters"].clone()).expect("a parameter vector");
    assert_eq!(evolved.len(), 165);
    let mut rng = stream(7, "bench", 0);
    let random: Vec<f64> = (0..165)
        .map(|_| rand::RngExt::random_range(&mut rng, -1.0..1.0))
        .collect();
    let starts = pole
        .variation_space()
        .sample(Sampling::Uniform, &mut stream(7, "bench", 1), 64);

    let evaluator = Evaluator::new(1).expect("a serial evaluator");
    let encoding = Encoding::Network(spec);
    let mut group = c.benchmark_group("double_pole_steps");
    for (name, params) in [("evolved_165", &evolved), ("random_165", &random)] {
        let steps = scalar_steps(&pole, spec, params, &starts);
        group.throughput(Throughput::Elements(steps));
        let genotype = [Genotype::Vector(params.clone())];
        let widest = Isa::widest().name();
        group.bench_function(format!("{name}/evaluator_{widest}"), |b| {
            b.iter(|| {
                black_box(evaluator.evaluate(
                    &pole,
                    &encoding,
                    black_box(&genotype),
                    black_box(&starts),
                ))
            })
        });
        let candidate = Candidate {
            encoding: &encoding,
            genotype: &genotype[0],
        };
        let mut scores = vec![0.0; starts.len()];
        for isa in Isa::available() {
            group.bench_function(format!("{name}/lockstep_{}", isa.name()), |b| {
                b.iter(|| pole.score_on(isa, candidate, black_box(&starts), &mut scores))
            });
        }
        group.bench_function(format!("{name}/scalar"), |b| {
            b.iter(|| scalar_steps(&pole, spec, black_box(params), black_box(&starts)))
        });
    }
    group.finish();
}

criterion_group!(benches, steps_per_second);
criterion_main!(benches);
