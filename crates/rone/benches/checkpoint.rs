//! The cost of a checkpoint: writing one (CBOR encoding, the atomic write with its two
//! syncs) and reading one back (decoding and the checks against the experiment), for the
//! states of the default experiment (xNES, 165 parameters, with its 165×165 matrix), of
//! CMA-ES on the same network and of NEAT (150 genomes). Each state is a real one: the
//! run is stopped after 50 generations. Run with
//! `cargo bench -p rone --bench checkpoint`.

use criterion::{Criterion, criterion_group, criterion_main};
use rone::checkpoint::Checkpoint;
use rone::config::{DEFAULT_EXPERIMENT, Experiment};
use rone::run::{GenerationRecord, Observer, Run};
use rone::schedule::Budget;
use std::sync::atomic::{AtomicBool, Ordering};

/// Sets the stop flag at the end of generation 50.
struct StopAt50<'a>(&'a AtomicBool);

impl Observer for StopAt50<'_> {
    fn generation(&mut self, record: &GenerationRecord, _: &Budget) {
        if record.generation == 49 {
            self.0.store(true, Ordering::SeqCst);
        }
    }
}

fn checkpoints(c: &mut Criterion) {
    let mut group = c.benchmark_group("checkpoint");
    group.sample_size(30);
    for (name, settings) in [
        ("xnes-165", &[][..]),
        ("cmaes-165", &["algorithm.name=cmaes"][..]),
        ("neat-150", &["algorithm.name=neat"][..]),
    ] {
        let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
        let experiment = Experiment::load(DEFAULT_EXPERIMENT, "default", &settings).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let stop = AtomicBool::new(false);
        Run::new(&experiment)
            .observer(&mut StopAt50(&stop))
            .stop_when(&stop)
            .run(dir.path())
            .unwrap_err();
        let checkpoint = Checkpoint::read(dir.path(), &experiment).unwrap().unwrap();
        eprintln!(
            "{name}: {} bytes",
            std::fs::metadata(Checkpoint::path(dir.path()))
                .unwrap()
                .len()
        );
        group.bench_function(format!("write/{name}"), |b| {
            b.iter(|| checkpoint.write(dir.path()).unwrap())
        });
        group.bench_function(format!("read/{name}"), |b| {
            b.iter(|| Checkpoint::read(dir.path(), &experiment).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, checkpoints);
criterion_main!(benches);
