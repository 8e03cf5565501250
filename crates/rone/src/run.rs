//! The run loop: ask → evaluate on the generation's conditions → tell → post-evaluate the
//! generation's best → record, until the budget is spent; then test the chosen
//! controller on fresh conditions. It drives any [`Search`](crate::search::Search): a vector optimizer or NEAT
//! (every genome of whose population, elites included, is evaluated each generation).
//!
//! An optimizer's extra candidate (an evaluated distribution centre) is evaluated with
//! the population on the same conditions, may be the generation's best, and counts
//! against the budget; it is not told.
//!
//! A generation starts only if all of its episodes (λ·NEE evaluations plus NVE
//! post-evaluations) fit in what is left of the budget, so a run never exceeds it; the
//! episodes used are counted exactly and reported.
//!
//! With `method.post_evaluation = "last-generation"` (beyond the paper), no generation's
//! best is post-evaluated; instead every candidate of the last generation is, at the end,
//! and the run keeps the one with the best performance. The λ·NVE episodes that takes
//! are held back from the budget from the start; the generations' performance cells stay
//! empty.

use crate::aggregation::mean;
use crate::config::{Experiment, PostEvaluation};
use crate::controller::{ControllerBody, ControllerFile, FORMAT};
use crate::eval::Evaluator;
use crate::optim::shaping::ranking;
use crate::problems::{EpisodeError, Problem};
use crate::schedule::{Budget, Schedule};
use crate::search::Genotype;
use crate::seed::stream;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The output folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The output folder exists and overwriting was not asked for.
    #[error(
        "{0}: the run folder already exists (choose another --out, or --force to overwrite it)"
    )]
    Exists(PathBuf),
    /// An episode could not be run.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// The thread pool could not be built.
    #[error("cannot start {threads} evaluation threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// The cause.
        message: String,
    },
}

/// One row of `generations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GenerationRecord {
    /// The generation, from 0.
    pub generation: u64,
    /// Episodes used so far, this generation's post-evaluation included.
    pub evaluations: u64,
    /// The best fitness of the generation.
    pub best_fitness: f64,
    /// The mean fitness of the generation's population (the candidates told).
    pub mean_fitness: f64,
    /// The performance (post-evaluation score) of the generation's best (none when only
    /// the last generation is post-evaluated).
    pub performance: Option<f64>,
    /// The best performance so far (none before any post-evaluation).
    pub best_performance: Option<f64>,
    /// The optimizer's step size after this generation (none for NEAT; an empty cell).
    pub step_size: Option<f64>,
}

impl GenerationRecord {
    /// The rows of the `generations.csv` at `path`; the error names the file and row.
    pub fn read_csv(path: &Path) -> Result<Vec<GenerationRecord>, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        text.lines()
            .enumerate()
            .skip(1)
            .map(|(n, row)| {
                let bad = || {
                    format!(
                        "{}: row {} is not a generation: {row:?}",
                        path.display(),
                        n + 1
                    )
                };
                let cells: Vec<&str> = row.split(',').collect();
                if cells.len() != 7 {
                    return Err(bad());
                }
                let optional = |i: usize| -> Result<Option<f64>, String> {
                    match cells[i] {
                        "" => Ok(None),
                        cell => cell.parse().map(Some).map_err(|_| bad()),
                    }
                };
                Ok(GenerationRecord {
                    generation: cells[0].parse().map_err(|_| bad())?,
                    evaluations: cells[1].parse().map_err(|_| bad())?,
                    best_fitness: cells[2].parse().map_err(|_| bad())?,
                    mean_fitness: cells[3].parse().map_err(|_| bad())?,
                    performance: optional(4)?,
                    best_performance: optional(5)?,
                    step_size: optional(6)?,
                })
            })
            .collect()
    }
}

/// Scores of one controller on a set of conditions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScoreSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Mean score.
    pub mean: f64,
    /// Standard deviation (population).
    pub std: f64,
    /// Lowest score.
    pub min: f64,
    /// Highest score.
    pub max: f64,
}

impl ScoreSummary {
    /// Summarises `scores`.
    pub fn of(scores: &[f64]) -> Self {
        let m = mean(scores);
        let var = scores.iter().map(|s| (s - m).powi(2)).sum::<f64>() / scores.len() as f64;
        ScoreSummary {
            episodes: scores.len(),
            mean: m,
            std: var.sqrt(),
            min: scores.iter().copied().fold(f64::INFINITY, f64::min),
            max: scores.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// `summary.json`: the run's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// `rone-summary/1`.
    pub format: &'static str,
    /// Generations run.
    pub generations: u64,
    /// Episodes used (evaluation plus post-evaluation).
    pub evaluations: u64,
    /// The budget.
    pub budget: u64,
    /// The best performance: the run's result, comparable with the paper's tables.
    pub best_performance: f64,
    /// The fitness of the controller with the best performance.
    pub best_fitness: f64,
    /// The generation that controller was born in.
    pub best_generation: u64,
    /// Episodes used when it was found.
    pub best_evaluations: u64,
    /// The chosen controller on fresh test conditions, outside the budget: an unbiased
    /// estimate (the best performance is biased upwards by selection on the PEVM).
    pub test: Option<ScoreSummary>,
    /// The master seed.
    pub seed: u64,
    /// Evaluation threads used.
    pub threads: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Told of each generation as it finishes (a progress bar, a log).
pub trait Observer {
    /// Called after each generation with the episodes used and the budget.
    fn generation(&mut self, record: &GenerationRecord, budget: &Budget);
}

/// An observer that does nothing.
impl Observer for () {
    fn generation(&mut self, _: &GenerationRecord, _: &Budget) {}
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A CSV cell: the value, or empty.
fn cell(value: Option<f64>) -> String {
    value.map_or(String::new(), |v| v.to_string())
}

/// Writes `contents` to `path` through a temporary file, so a reader never sees half.
fn write_atomically(path: &Path, contents: &str) -> Result<(), RunError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, contents).map_err(io_error(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_error(path))
}

/// Creates the run folder `out`; an existing one is an error unless `force`.
pub fn create_run_folder(out: &Path, force: bool) -> Result<(), RunError> {
    if out.exists() {
        if !force {
            return Err(RunError::Exists(out.to_path_buf()));
        }
        std::fs::remove_dir_all(out).map_err(io_error(out))?;
    }
    std::fs::create_dir_all(out).map_err(io_error(out))
}

/// Runs `experiment`, writing its outputs into the existing folder `out`.
pub fn run(
    experiment: &Experiment,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<Summary, RunError> {
    run_on(
        experiment,
        experiment.file.problem.build().as_ref(),
        out,
        observer,
    )
}

/// Runs `experiment` on `problem` (the experiment's own problem, or one that wraps it to
/// watch the episodes), writing its outputs into the existing folder `out`.
pub fn run_on(
    experiment: &Experiment,
    problem: &dyn Problem,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<Summary, RunError> {
    let started = Instant::now();
    problem.check()?;
    let encoding = &experiment.encoding;
    let mut search = experiment.search();
    let evaluator = Evaluator::new(experiment.threads).map_err(|e| RunError::Threads {
        threads: experiment.threads,
        message: e.to_string(),
    })?;
    let schedule = Schedule::new(
        experiment.seed,
        problem.variation_space().clone(),
        (experiment.nee, experiment.nve),
        experiment.frequency,
        experiment.sampling,
    );
    let post_matrix = schedule.post_evaluation_matrix();
    let mut budget = Budget::new(experiment.budget);

    write_atomically(&out.join("config.toml"), &experiment.to_toml())?;
    let csv_path = out.join("generations.csv");
    let mut csv =
        std::io::BufWriter::new(std::fs::File::create(&csv_path).map_err(io_error(&csv_path))?);
    writeln!(
        csv,
        "generation,evaluations,best_fitness,mean_fitness,performance,best_performance,step_size"
    )
    .map_err(io_error(&csv_path))?;

    let mut best: Option<(ControllerFile, Genotype)> = None;
    // Keeps `candidate` if its performance beats the best so far, writing best.json.
    let keep_if_better = |best: &mut Option<(ControllerFile, Genotype)>,
                          candidate: &Genotype,
                          performance: f64,
                          fitness: f64,
                          generation: u64,
                          used: u64|
     -> Result<(), RunError> {
        if best.as_ref().is_none_or(|b| performance > b.0.performance) {
            let controller = ControllerFile {
                format: FORMAT.into(),
                problem: experiment.file.problem.description(),
                body: ControllerBody::new(encoding, candidate),
                performance,
                fitness,
                generation,
                evaluations: used,
                seed: experiment.seed,
            };
            write_atomically(&out.join("best.json"), &controller.to_json())?;
            *best = Some((controller, candidate.clone()));
        }
        Ok(())
    };
    let every_generation = experiment.post_evaluation == PostEvaluation::Best;
    let reserve = if every_generation {
        0
    } else {
        (experiment.algorithm.candidates_per_generation() * experiment.nve) as u64
    };
    let mut last_generation: Option<(u64, Vec<Genotype>, Vec<f64>)> = None;
    let mut generation = 0u64;
    let mut matrix = schedule.evaluation_matrix(0);
    let mut epoch = schedule.epoch(0);
    loop {
        let mut candidates = search.ask(&mut stream(experiment.seed, "ask", generation));
        let told = candidates.len();
        candidates.extend(search.extra_candidate());
        let post_cost = if every_generation { experiment.nve } else { 0 };
        let cost = (candidates.len() * experiment.nee + post_cost) as u64;
        if !budget.fits(cost + reserve) {
            break;
        }
        if schedule.epoch(generation) != epoch {
            epoch = schedule.epoch(generation);
            matrix = schedule.evaluation_matrix(generation);
        }
        let returns = evaluator.evaluate(problem, encoding, &candidates, &matrix)?;
        budget.charge(returns.episodes());
        let fitness = returns.aggregate(experiment.aggregation);
        let champion = ranking(&fitness)[0];
        search.tell(
            &fitness[..told],
            &mut stream(experiment.seed, "tell", generation),
        );
        let performance = if every_generation {
            let post = evaluator.evaluate(
                problem,
                encoding,
                &candidates[champion..=champion],
                &post_matrix,
            )?;
            budget.charge(post.episodes());
            let performance = experiment.aggregation.of(post.row(0));
            keep_if_better(
                &mut best,
                &candidates[champion],
                performance,
                fitness[champion],
                generation,
                budget.used(),
            )?;
            Some(performance)
        } else {
            None
        };
        let record = GenerationRecord {
            generation,
            evaluations: budget.used(),
            best_fitness: fitness[champion],
            mean_fitness: mean(&fitness[..told]),
            performance,
            best_performance: best.as_ref().map(|b| b.0.performance),
            step_size: search.step_size(),
        };
        writeln!(
            csv,
            "{},{},{},{},{},{},{}",
            record.generation,
            record.evaluations,
            record.best_fitness,
            record.mean_fitness,
            cell(record.performance),
            cell(record.best_performance),
            cell(record.step_size)
        )
        .and_then(|()| csv.flush())
        .map_err(io_error(&csv_path))?;
        observer.generation(&record, &budget);
        if !every_generation {
            last_generation = Some((generation, candidates, fitness));
        }
        generation += 1;
    }
    if let Some((g, candidates, fitness)) = last_generation {
        let post = evaluator.evaluate(problem, encoding, &candidates, &post_matrix)?;
        budget.charge(post.episodes());
        let performance = post.aggregate(experiment.aggregation);
        let chosen = ranking(&performance)[0];
        keep_if_better(
            &mut best,
            &candidates[chosen],
            performance[chosen],
            fitness[chosen],
            g,
            budget.used(),
        )?;
    }

    let (best, best_genotype) =
        best.expect("validation guarantees that the first generation fits in the budget");
    let test = if experiment.test_episodes > 0 {
        let matrix = schedule.test_matrix(experiment.test_episodes);
        let scores = evaluator.evaluate(
            problem,
            encoding,
            std::slice::from_ref(&best_genotype),
            &matrix,
        )?;
        Some(ScoreSummary::of(scores.row(0)))
    } else {
        None
    };
    let summary = Summary {
        format: "rone-summary/1",
        generations: generation,
        evaluations: budget.used(),
        budget: budget.limit(),
        best_performance: best.performance,
        best_fitness: best.fitness,
        best_generation: best.generation,
        best_evaluations: best.evaluations,
        test,
        seed: experiment.seed,
        threads: experiment.threads,
        seconds: started.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&summary).expect("a summary always serialises");
    write_atomically(&out.join("summary.json"), &json)?;
    Ok(summary)
}
