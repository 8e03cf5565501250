//! The classic protocol, `rone classic`: independent runs of an algorithm until a task
//! is solved (or a cap on evaluations), as the field reports NEAT, CMA-ES and their
//! peers (spec: double-pole.md). No robust method here: every candidate is scored from
//! the same start, and every evaluation counts.
//!
//! - `dpv`, the double pole with velocities: a candidate's fitness is the number of
//!   steps it balances from the standard start in an episode of up to 100,000 steps;
//!   the run is solved by the first candidate that balances all of them (evaluations:
//!   those of earlier generations plus its place in its generation).
//! - `dpnv`, without velocities: the fitness is Gruau's over 1000 steps; after each
//!   generation the champion is tested, and the run is solved when it balances 100,000
//!   steps and then 1000 steps from at least 200 of the 625 generalisation starts
//!   (evaluations: every candidate of the generations so far).
//! - `xor`: NEAT's sanity problem; the fitness is `(4 − Σ|o − t|)²` over the four
//!   patterns, with o = (a + 1)/2 of the action a, one step per pattern from a reset
//!   network; solved by the first candidate with every o on the right side of ½.
//!
//! DPV and DPNV report for each solved run the solver's generalisation: how many of the
//! 625 starts it balances for 1000 steps.

use crate::aggregation::mean;
use crate::config::{Algorithm, AlgorithmConfig, ConfigError, ControllerConfig, from_name};
use crate::functions::median;
use crate::net::{Controller, NetworkKind, NetworkSpec};
use crate::optim::Restart;
use crate::optim::shaping::ranking;
use crate::problems::classic::{
    SOLVED_STEPS, STANDARD_START, balances, classic_pole, generalisation, gruau_fitness,
};
use crate::problems::double_pole::{DoublePole, DoublePoleVariant};
use crate::search::{AnySearch, Encoding, NeatSpec, Search};
use crate::seed::stream;
use rayon::prelude::*;
use serde::Serialize;

/// The tasks of the classic protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// The classic double pole with velocities.
    Dpv,
    /// The classic double pole without velocities, Gruau's fitness.
    Dpnv,
    /// XOR.
    Xor,
}

/// The four XOR patterns and their targets.
const XOR: [([f64; 2], f64); 4] = [
    ([0.0, 0.0], 0.0),
    ([0.0, 1.0], 1.0),
    ([1.0, 0.0], 1.0),
    ([1.0, 1.0], 0.0),
];

/// Minimum generalisation of a DPNV solution (of 625 starts).
const DPNV_GENERALISATION: usize = 200;

impl Task {
    /// Every task by name.
    pub const ALL: [(&'static str, Task); 3] =
        [("dpv", Task::Dpv), ("dpnv", Task::Dpnv), ("xor", Task::Xor)];

    /// Inputs and outputs of the task's controllers.
    pub fn interface(self) -> (usize, usize) {
        match self {
            Task::Dpv => (6, 1),
            Task::Dpnv => (3, 1),
            Task::Xor => (2, 1),
        }
    }

    /// The network the vector algorithms evolve unless told otherwise: for DPV a
    /// perceptron (feed-forward without hidden neurons, the smallest that solves it;
    /// the published CMA-ES figure is for a network without hidden units), for DPNV a fully recurrent network with 2 hidden
    /// neurons, for XOR a feed-forward one with 2; tanh throughout.
    pub fn default_controller(self) -> ControllerConfig {
        let (kind, hidden) = match self {
            Task::Dpv => (NetworkKind::FeedForward, 0),
            Task::Dpnv => (NetworkKind::FullyRecurrent, 2),
            Task::Xor => (NetworkKind::FeedForward, 2),
        };
        ControllerConfig {
            kind,
            hidden,
            ..ControllerConfig::default()
        }
    }

    /// NEAT's bias unit in the NEAT reference code's experiments: 0.5 on the double
    /// pole (spec: double-pole.md), 1 on XOR.
    fn neat_bias(self) -> f64 {
        match self {
            Task::Dpv | Task::Dpnv => 0.5,
            Task::Xor => 1.0,
        }
    }

    /// Whether NEAT may add recurrent connections: not for XOR, a one-step problem
    /// where they could only read the reset state (as in NEAT's own XOR experiments).
    fn neat_recurrent(self) -> bool {
        self != Task::Xor
    }
}

impl std::str::FromStr for Task {
    type Err = crate::validate::UnknownName;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        from_name("task", &Task::ALL, name)
    }
}

/// A run's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassicRun {
    /// The run's seed.
    pub seed: u64,
    /// Evaluations until solved (null if not within the cap).
    pub evaluations: Option<u64>,
    /// The solver's generalisation, of 625 starts (double pole only; null if unsolved).
    pub generalisation: Option<usize>,
    /// Evaluations spent.
    pub evaluations_spent: u64,
    /// Generations run.
    pub generations: u64,
    /// Each restart (CMA-ES with `restarts` set).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub restarts: Vec<Restart>,
}

/// What `rone classic` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassicReport {
    /// The task.
    pub task: Task,
    /// The algorithm with every parameter resolved.
    pub algorithm: AlgorithmConfig,
    /// The fixed network of the vector algorithms (null for NEAT).
    pub network: Option<NetworkSpec>,
    /// The cap on evaluations per run.
    pub max_evaluations: u64,
    /// Each run, in seed order.
    pub runs: Vec<ClassicRun>,
    /// Runs solved.
    pub solved: usize,
    /// Mean evaluations to solve, over solved runs.
    pub mean: Option<f64>,
    /// Median evaluations to solve, over solved runs.
    pub median: Option<f64>,
    /// Mean generalisation over solved runs (double pole).
    pub mean_generalisation: Option<f64>,
}

/// A classic benchmark: `runs` runs of `algorithm` on `task`, run r with seed S + r.
#[derive(Clone, Debug, PartialEq)]
pub struct Classic {
    /// The task.
    pub task: Task,
    /// The resolved algorithm.
    pub algorithm: Algorithm,
    /// How its genotypes become controllers.
    pub encoding: Encoding,
    /// Independent runs.
    pub runs: usize,
    /// The seed S of run 0.
    pub seed: u64,
    /// Evaluations allowed per run; a generation that would pass it is not started.
    pub max_evaluations: u64,
}

/// The poles of the double-pole tasks.
struct Poles {
    /// The task's physics with 100,000-step episodes (DPV's fitness, DPNV's test).
    long: DoublePole,
    /// The same with 1000-step episodes (Gruau's fitness, generalisation).
    short: DoublePole,
}

impl Classic {
    /// The benchmark of `algorithm` on `task`; the vector algorithms evolve the network
    /// `controller`. NEAT's `bias_input` and `recurrent`, unless set, are those of the
    /// task's reference experiments (0.5 and true on the double poles, 1 and false on
    /// XOR).
    pub fn new(
        task: Task,
        algorithm: &AlgorithmConfig,
        controller: &ControllerConfig,
        runs: usize,
        seed: u64,
        max_evaluations: u64,
        origin: &str,
    ) -> Result<Self, ConfigError> {
        let (inputs, outputs) = task.interface();
        let mut algorithm = algorithm.clone();
        if algorithm.is_neat() {
            algorithm.set_default("bias_input", task.neat_bias());
            algorithm.set_default("recurrent", task.neat_recurrent());
        }
        let network = controller.network(inputs, outputs, origin)?;
        let algorithm = algorithm.resolve(network.parameter_count(), origin)?;
        let encoding = match &algorithm {
            Algorithm::Neat(params) => Encoding::Neat(NeatSpec {
                inputs,
                outputs,
                bias_input: params.bias_input,
            }),
            _ => Encoding::Network(network),
        };
        Ok(Classic {
            task,
            algorithm,
            encoding,
            runs,
            seed,
            max_evaluations,
        })
    }

    /// Runs every run (in parallel on rayon's pool; the results do not depend on it).
    pub fn run(&self) -> ClassicReport {
        let runs: Vec<ClassicRun> = (0..self.runs as u64)
            .into_par_iter()
            .map(|r| self.one_run(self.seed + r))
            .collect();
        let mut solved: Vec<u64> = runs.iter().filter_map(|r| r.evaluations).collect();
        solved.sort_unstable();
        let mean = |values: &[f64]| (!values.is_empty()).then(|| mean(values));
        let generalisations: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.generalisation.map(|g| g as f64))
            .collect();
        ClassicReport {
            task: self.task,
            algorithm: self.algorithm.to_config(),
            network: self.encoding.network().copied(),
            max_evaluations: self.max_evaluations,
            solved: solved.len(),
            mean: mean(&solved.iter().map(|&e| e as f64).collect::<Vec<_>>()),
            median: median(&solved),
            mean_generalisation: mean(&generalisations),
            runs,
        }
    }

    fn one_run(&self, seed: u64) -> ClassicRun {
        let variant = match self.task {
            Task::Dpnv => DoublePoleVariant::ClassicNonmarkov,
            Task::Dpv | Task::Xor => DoublePoleVariant::ClassicMarkov,
        };
        let poles = Poles {
            long: classic_pole(variant, SOLVED_STEPS),
            short: classic_pole(variant, 1000),
        };
        let mut search = self
            .algorithm
            .search(&self.encoding, &mut stream(seed, "init", 0));
        let mut spent = 0u64;
        let mut generation = 0u64;
        let result =
            |evaluations, generalisation, spent, generations, search: &AnySearch| ClassicRun {
                seed,
                evaluations,
                generalisation,
                evaluations_spent: spent,
                generations,
                restarts: search.restarts().to_vec(),
            };
        loop {
            let mut candidates = search.ask(&mut stream(seed, "ask", generation));
            let told = candidates.len();
            candidates.extend(search.extra_candidate());
            if spent + candidates.len() as u64 > self.max_evaluations {
                return result(None, None, spent, generation, &search);
            }
            let mut fitness = Vec::with_capacity(candidates.len());
            for (i, candidate) in candidates.iter().enumerate() {
                let mut controller = self.encoding.controller(candidate);
                let (f, solved) = self.score(&poles, controller.as_mut());
                if solved {
                    let generalisation = (self.task == Task::Dpv)
                        .then(|| generalisation(&poles.short, controller.as_mut()));
                    let at = spent + i as u64 + 1;
                    return result(Some(at), generalisation, at, generation + 1, &search);
                }
                fitness.push(f);
            }
            spent += candidates.len() as u64;
            generation += 1;
            if self.task == Task::Dpnv {
                let champion = ranking(&fitness)[0];
                let mut controller = self.encoding.controller(&candidates[champion]);
                if balances(&poles.long, controller.as_mut(), STANDARD_START) {
                    let count = generalisation(&poles.short, controller.as_mut());
                    if count >= DPNV_GENERALISATION {
                        return result(Some(spent), Some(count), spent, generation, &search);
                    }
                }
            }
            search.tell(&fitness[..told], &mut stream(seed, "tell", generation - 1));
        }
    }

    /// A candidate's fitness, and whether it solves the task on its own (DPV, XOR).
    fn score(&self, poles: &Poles, controller: &mut dyn Controller) -> (f64, bool) {
        match self.task {
            Task::Dpv => {
                controller.reset();
                let balanced = poles.long.run(controller, STANDARD_START).balanced;
                (f64::from(balanced), balanced == SOLVED_STEPS)
            }
            Task::Dpnv => (
                gruau_fitness(&poles.short, controller, STANDARD_START),
                false,
            ),
            Task::Xor => {
                let mut error = 0.0;
                let mut solved = true;
                for (inputs, target) in XOR {
                    controller.reset();
                    let o = (controller.step(&inputs)[0] + 1.0) / 2.0;
                    error += (o - target).abs();
                    solved &= (o - target).abs() < 0.5;
                }
                ((4.0 - error).powi(2), solved)
            }
        }
    }
}
