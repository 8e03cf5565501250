//! A problem of one's own evolved with rone's robust method: a controller that must steer
//! a point mass to a target it sees, under a drag coefficient and a target that change
//! from episode to episode (the environmental conditions). Each candidate is evaluated on
//! NEE conditions shared by its generation, each generation's best is post-evaluated on
//! NVE fixed conditions, and the run keeps the best by that performance, then tests it on
//! fresh conditions, as `rone run` does.
//!
//! `cargo run --release -p rone --example custom_problem [OUT_DIR]`

use rone::config::Experiment;
use rone::problems::{Candidate, EpisodeError, Problem};
use rone::run::Run;
use rone::variation::{Conditions, VariationSpace};

/// The experiment: an `external` problem gives the sizes and the conditions' ranges; the
/// rest is an ordinary experiment file.
const EXPERIMENT: &str = r#"
[problem]
name = "external"
environment = "point-mass"
observations = 2
actions = 1
parameters = [
    { name = "target", low = -1.0, high = 1.0 },
    { name = "drag", low = 0.0, high = 0.5 },
]

[controller]
kind = "fully-recurrent"
hidden = 4

[algorithm]
name = "pgpe"

[method]
nee = 8
nve = 50
frequency = 1.0
budget = 400_000
"#;

/// Steps of 0.05 s in an episode.
const STEPS: usize = 100;

/// The point mass: it starts at rest at 0; the controller sees the target's offset and
/// the velocity and sets a force in [−1, 1]; the score is minus the mean distance to the
/// target over the episode's second half.
struct PointMass {
    space: VariationSpace,
}

impl Problem for PointMass {
    fn variation_space(&self) -> &VariationSpace {
        &self.space
    }

    fn observation_size(&self) -> usize {
        2
    }

    fn action_size(&self) -> usize {
        1
    }

    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        let mut controller = candidate.controller();
        for (score, condition) in scores.iter_mut().zip(conditions) {
            let (target, drag) = (condition.values[0], condition.values[1]);
            let (mut x, mut v, mut distance) = (0.0, 0.0, 0.0);
            controller.reset();
            for step in 0..STEPS {
                let force = controller.step(&[target - x, v])[0];
                v += 0.05 * (force - drag * v);
                x += 0.05 * v;
                if step >= STEPS / 2 {
                    distance += (target - x).abs();
                }
            }
            *score = -distance / (STEPS / 2) as f64;
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "runs/point-mass".into());
    let experiment = Experiment::load(EXPERIMENT, "the point-mass experiment", &[])?;
    let problem = PointMass {
        space: experiment.file.problem.build().variation_space().clone(),
    };
    let summary = Run::new(&experiment)
        .problem(&problem)
        .threads(2)
        .run(std::path::Path::new(&out))?;
    println!(
        "{out}: best performance {:.4} (minus the mean distance to the target) after {} of \
         {} episodes",
        summary.best_performance, summary.evaluations, summary.budget
    );
    if let Some(test) = &summary.test {
        println!(
            "  on {} fresh conditions: mean {:.4}, worst {:.4}",
            test.episodes, test.mean, test.min
        );
    }
    Ok(())
}
