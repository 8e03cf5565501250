//! An experiment file run as `rone run` runs it, watched generation by generation, and
//! its best controller read back from the run folder and tested on fresh conditions, as
//! `rone eval` does. Without arguments it runs the embedded default experiment (the
//! extended double pole, xNES) on a budget of 2·10⁵ episodes.
//!
//! `cargo run --release -p rone --example experiment [EXPERIMENT.toml] [OUT_DIR]`

use rone::config::{DEFAULT_EXPERIMENT, Experiment};
use rone::controller::evaluate;
use rone::run::{GenerationRecord, Observer, Run};
use rone::schedule::Budget;
use std::path::{Path, PathBuf};

/// Prints one line every 20 generations.
struct EveryTwentieth;

impl Observer for EveryTwentieth {
    fn generation(&mut self, record: &GenerationRecord, budget: &Budget) {
        if record.generation.is_multiple_of(20) {
            println!(
                "generation {:>4}: {:>8} of {} episodes, best fitness {:.3}, best performance {}",
                record.generation,
                record.evaluations,
                budget.limit(),
                record.best_fitness,
                record
                    .best_performance
                    .map_or("-".into(), |p| format!("{p:.3}"))
            );
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let experiment = match args.next() {
        Some(path) => Experiment::load(&std::fs::read_to_string(&path)?, &path, &[])?,
        None => Experiment::load(
            DEFAULT_EXPERIMENT,
            "the default experiment",
            &["method.budget=200000".into()],
        )?,
    };
    let out = PathBuf::from(args.next().unwrap_or_else(|| "runs/example".into()));
    let summary = Run::new(&experiment)
        .threads(2)
        .observer(&mut EveryTwentieth)
        .run(&out)?;
    println!(
        "{}: best performance {:.3} at generation {}, {} generations in {:.1} s",
        out.display(),
        summary.best_performance,
        summary.best_generation,
        summary.generations,
        summary.seconds
    );

    // The saved controller, as any later program (or `rone eval`) reads it.
    let tested = evaluate(&Path::new(&out).join("best.json"), 1000, 12345, 2, false)?;
    println!(
        "best.json on {} fresh conditions: mean {:.3} (from {:.3} to {:.3})",
        tested.episodes, tested.performance, tested.min, tested.max
    );
    Ok(())
}
