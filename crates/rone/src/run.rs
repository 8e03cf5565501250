//! The run loop: ask → evaluate on the generation's conditions → tell → post-evaluate the
//! generation's best → record, until the budget is spent; then test the chosen
//! controller on fresh conditions. It drives any [`Search`]: a vector optimizer or NEAT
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
//!
//! **Checkpoints and resuming.** At the end of a generation the loop writes a
//! [`Checkpoint`] into the run folder when `run.checkpoint_every` generations have passed
//! since the run began (a multiple of it), when `run.checkpoint_seconds` of wall time
//! have passed since the last one, or when it is asked to stop ([`Run::stop_when`]); it
//! first syncs `generations.csv` to disk, so the rows the checkpoint counts are there.
//! Resumed ([`Run::resume`]), a run continues from the folder's checkpoint (or from
//! the start, if it has none): `generations.csv` is cut back to the checkpoint's rows,
//! `best.json` rewritten from its best, and every later generation is the one an
//! uninterrupted run would have run, so the files come out byte for byte the same. Every
//! check a resume makes (the checkpoint against the experiment, its counters, the rows
//! of `generations.csv`) passes before the first file is written, so a refused resume
//! changes nothing. When the run ends its checkpoint is removed, after `summary.json`
//! is written. The loop works in a [`RunFolder`], which this process holds locked.
//!
//! **Its parts.** A [`Run`] is set up step by step (its problem, its threads or another
//! evaluator, an observer, resume and stop), then [`Run::run_in`] drives the run's state
//! (the search, the generation, the budget, the best, the last generation and the
//! records) through four steps: `start` (a new run, or one resumed from its checkpoint),
//! `step` (one generation), `checkpoint` (when the checkpoint policy says one is due, or
//! on a stop) and `finish` (the final post-evaluation, the test and `summary.json`).
//!
//! **A diverging search** (a candidate whose parameters are not all finite, as when a
//! step size overflows) ends the run with [`RunError::Diverged`] at that generation:
//! `best.json` keeps the best found before it, never parameters that are not numbers.
//!
//! **Episodes elsewhere.** The loop asks an [`Episodes`] for its matrices: this
//! process's threads (the default, or [`Run::threads`]) or the ranks of an MPI job
//! ([`Run::episodes`] with the `rone-mpi` crate's cluster), with the same bits. One that can lose a generation
//! midway (a rank dies or stops answering) makes the loop keep the search's state from
//! before each generation; on the loss it writes a checkpoint of the run as it was before
//! that generation and ends with [`RunError::Interrupted`], so that no score is made up
//! and resuming reruns the generation.

pub use crate::aggregation::ScoreSummary;
use crate::aggregation::mean;
use crate::checkpoint::{Best, Checkpoint, CheckpointError, LastGeneration, fingerprint};
use crate::config::{ConfigError, DEFAULT_EXPERIMENT, Experiment, PostEvaluation};
use crate::controller::{CONTROLLER_KIND, ControllerBody, ControllerFile, FORMAT};
use crate::eval::{Episodes, EvaluationError, Evaluator, Returns};
use crate::files::{
    CONFIG_LIMIT, ReadError, TABLE_LIMIT, WriteError, create_new, read_text, sync_folder,
    write_atomically,
};
use crate::optim::Restart;
use crate::optim::shaping::{rank_key, ranking};
use crate::problems::{EpisodeError, Problem};
use crate::run_folder::{
    CONFIG_KIND, CSV_HEADER, FolderError, RunFolder, SUMMARY_FORMAT, SUMMARY_KIND, is_finished,
    run_folder_files,
};
use crate::schedule::{Budget, Schedule};
use crate::search::{AnySearch, Genotype, Search};
use crate::seed::stream;
use crate::seed::{FNV1A_START, fnv1a_extend};
use crate::variation::Conditions;
use serde::Serialize;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The output folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The run folder could not be made, opened, locked or cleared.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// A file of the run could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The checkpoint could not be read or written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// `generations.csv` does not hold the rows the checkpoint counts.
    #[error(
        "{path}: does not hold the {bytes} bytes of rows the checkpoint counts ({why}); it was changed after the run wrote it"
    )]
    Records {
        /// The file.
        path: PathBuf,
        /// Its length at the checkpoint.
        bytes: u64,
        /// What differs.
        why: String,
    },
    /// The run was asked to stop and did, after a checkpoint.
    #[error(
        "stopped after {generations} generations, with a checkpoint; resume with: rone run --resume {}",
        folder.display()
    )]
    Stopped {
        /// The run folder.
        folder: PathBuf,
        /// Generations done.
        generations: u64,
    },
    /// An episode could not be run.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// What runs the episodes was lost midway through a generation (see
    /// [`EvaluationError::Lost`]); the checkpoint holds the run as it was before it.
    #[error(
        "{why}; the run stopped with a checkpoint after {generations} generations; resume with: rone run --resume {} (under MPI: mpirun -np N rone run --resume …, on any number of ranks)",
        folder.display()
    )]
    Interrupted {
        /// What was lost.
        why: String,
        /// The run folder.
        folder: PathBuf,
        /// Generations done, which the checkpoint holds.
        generations: u64,
    },
    /// The experiment is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The search asked for candidates whose parameters are not all finite numbers
    /// (its step size overflowed): the run ends, its best so far in `best.json`.
    #[error(
        "generation {generation}: the search diverged: it asked for a candidate whose parameters \
         are not all finite numbers{step}; the run ends here, {best}",
        step = step_size.map_or(String::new(), |s| format!(" (its step size is {s})")),
        best = if *has_best {
            format!("its best controller so far in {}", folder.join("best.json").display())
        } else {
            "before it found any controller".to_string()
        }
    )]
    Diverged {
        /// The run folder.
        folder: PathBuf,
        /// The generation.
        generation: u64,
        /// The search's step size then.
        step_size: Option<f64>,
        /// Whether `best.json` holds a controller.
        has_best: bool,
    },
    /// The checkpoint leaves no generation to run and no best controller.
    #[error(
        "{folder}: its checkpoint leaves no generation to run in the budget and holds no best \
         controller; it was not written by this run"
    )]
    NoBest {
        /// The run folder.
        folder: PathBuf,
    },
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
    /// The record as a row of `generations.csv`, with its line end.
    fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}\n",
            self.generation,
            self.evaluations,
            self.best_fitness,
            self.mean_fitness,
            cell(self.performance),
            cell(self.best_performance),
            cell(self.step_size)
        )
    }

    /// The rows of the `generations.csv` at `path`; the error names the file and row.
    pub fn read_csv(path: &Path) -> Result<Vec<GenerationRecord>, RecordsError> {
        let text = read_text(path, "a generations.csv", TABLE_LIMIT)?;
        if text.lines().next() != CSV_HEADER.lines().next() {
            return Err(RecordsError::Header {
                path: path.to_path_buf(),
            });
        }
        text.lines()
            .enumerate()
            .skip(1)
            .map(|(n, row)| {
                let bad = || RecordsError::Row {
                    path: path.to_path_buf(),
                    row: n + 1,
                    text: row.into(),
                };
                let cells: Vec<&str> = row.split(',').collect();
                if cells.len() != 7 {
                    return Err(bad());
                }
                let optional = |i: usize| -> Result<Option<f64>, RecordsError> {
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

/// Why a `generations.csv` could not be read ([`GenerationRecord::read_csv`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordsError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Its first line is not the header rone writes.
    #[error(
        "{}: not a generations.csv: its first line is not the header {:?}",
        path.display(),
        CSV_HEADER.trim_end()
    )]
    Header {
        /// The file.
        path: PathBuf,
    },
    /// A row is not a generation's.
    #[error("{}: row {row} is not a generation: {text:?}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// The row's line number, from 1 for the header.
        row: usize,
        /// The row.
        text: String,
    },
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
    /// Evaluation threads used, over every rank of an MPI job.
    pub threads: usize,
    /// Wall-clock seconds, over every session of a resumed run (the time lost to an
    /// interruption after its last checkpoint aside).
    pub seconds: f64,
    /// Each restart of CMA-ES with `algorithm.restarts` set: the generation it came
    /// after, the criterion that ended the run before it, its λ and σ0.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub restarts: Vec<Restart>,
}

/// Told of each generation as it finishes (a progress bar, a log).
pub trait Observer {
    /// Called after each generation with the episodes used and the budget.
    fn generation(&mut self, record: &GenerationRecord, budget: &Budget);

    /// Called once the budget is spent, before the final post-evaluation (of the last
    /// generation, if it is the one post-evaluated) and the test: from here the run
    /// ends with its summary, not at the end of a generation.
    fn finishing(&mut self) {}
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

/// `generations.csv` as it is written: its length and hash so far, which a checkpoint
/// records.
struct Records {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    bytes: u64,
    hash: u64,
}

impl Records {
    /// A new `generations.csv` at `path`, with its header.
    fn create(path: PathBuf) -> Result<Self, RunError> {
        let file = create_new(&path)?;
        let mut records = Records {
            file: std::io::BufWriter::new(file),
            path,
            bytes: 0,
            hash: FNV1A_START,
        };
        records.append(CSV_HEADER)?;
        Ok(records)
    }

    /// The `generations.csv` at `path`, checked to start with `bytes` bytes that hash
    /// to `hash` (the checkpoint's record of them), and nothing changed yet: [`Records::cut`]
    /// then cuts it back to them, to be continued.
    fn check(path: PathBuf, bytes: u64, hash: u64) -> Result<Self, RunError> {
        let mismatch = |why: String| RunError::Records {
            path: path.clone(),
            bytes,
            why,
        };
        if bytes < CSV_HEADER.len() as u64 {
            return Err(mismatch("fewer than its header's".into()));
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(io_error(&path))?;
        let meta = file.metadata().map_err(io_error(&path))?;
        if !meta.is_file() {
            return Err(mismatch("it is not a regular file".into()));
        }
        let length = meta.len();
        if length < bytes {
            return Err(mismatch(format!("it has only {length}")));
        }
        let mut found = FNV1A_START;
        let mut buffer = vec![0; 1 << 16];
        let mut prefix = (&mut file).take(bytes);
        loop {
            let n = prefix.read(&mut buffer).map_err(io_error(&path))?;
            if n == 0 {
                break;
            }
            found = fnv1a_extend(found, &buffer[..n]);
        }
        if found != hash {
            return Err(mismatch("their hash differs".into()));
        }
        Ok(Records {
            file: std::io::BufWriter::new(file),
            path,
            bytes,
            hash,
        })
    }

    /// Cuts the checked file ([`Records::check`]) back to the checkpoint's rows.
    fn cut(mut self) -> Result<Self, RunError> {
        let file = self.file.get_mut();
        file.set_len(self.bytes).map_err(io_error(&self.path))?;
        file.seek(std::io::SeekFrom::End(0))
            .map_err(io_error(&self.path))?;
        Ok(self)
    }

    /// Appends `text` and flushes it.
    fn append(&mut self, text: &str) -> Result<(), RunError> {
        self.file
            .write_all(text.as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(io_error(&self.path))?;
        self.bytes += text.len() as u64;
        self.hash = fnv1a_extend(self.hash, text.as_bytes());
        Ok(())
    }

    /// Syncs the rows written to disk.
    fn sync(&mut self) -> Result<(), RunError> {
        self.file
            .get_ref()
            .sync_data()
            .map_err(io_error(&self.path))
    }
}

/// How a run starts (`rone run`): a new run, or an interrupted one resumed.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// A new run.
    New {
        /// The experiment file; `None`: the embedded default ([`DEFAULT_EXPERIMENT`]).
        experiment: Option<&'a Path>,
        /// The run folder to create; `None`: [`default_folder`].
        out: Option<&'a Path>,
        /// Replace the folder if it exists and is a rone run folder.
        force: bool,
    },
    /// The interrupted run in this folder, with the experiment of its `config.toml`.
    Resume(&'a Path),
}

/// A run ready to start: its experiment, its folder (locked), and whether it resumes.
#[derive(Debug)]
pub struct Prepared {
    /// The experiment, with the overrides applied.
    pub experiment: Experiment,
    /// The run folder: created for a new run, the one to resume otherwise.
    pub folder: RunFolder,
    /// Whether the run continues from the folder's checkpoint.
    pub resume: bool,
    /// The files `--force` removed, of the run the folder held.
    pub removed: Vec<PathBuf>,
    /// What the user should know before the run starts (a temporary file a killed
    /// process left).
    pub notices: Vec<String>,
}

/// The default run folder of the experiment file `experiment` (`None`: the embedded
/// default) with `seed`: `runs/STEM-seedN`, with -2, -3, … if it is taken.
pub fn default_folder(experiment: Option<&Path>, seed: u64) -> PathBuf {
    let stem = match experiment {
        Some(path) => path
            .file_stem()
            .map_or("run".into(), |s| s.to_string_lossy().into_owned()),
        None => "default".into(),
    };
    let base = PathBuf::from("runs").join(format!("{stem}-seed{seed}"));
    (1..)
        .map(|i| {
            if i == 1 {
                base.clone()
            } else {
                PathBuf::from(format!("{}-{i}", base.display()))
            }
        })
        .find(|p| !p.exists())
        .expect("some numbered folder is free")
}

/// Prepares a run as `rone run` does: loads its experiment with `overrides`
/// (`section.key=value`) applied, checks that its episodes can run here, and creates
/// and locks its folder ([`RunFolder::create`]; with `force`, an existing run folder's
/// files are removed, unless one is the experiment file), or locks the folder to resume
/// and checks that it holds a run and nothing but a run's files. Nothing is written
/// before every check has passed. `Ok(None)`: the run to resume is already finished.
pub fn prepare(start: Start<'_>, overrides: &[String]) -> Result<Option<Prepared>, RunError> {
    match start {
        Start::Resume(dir) => {
            let folder = RunFolder::open(dir)?;
            if is_finished(dir) {
                return Ok(None);
            }
            let config = dir.join("config.toml");
            let text = read_text(&config, "a run's config.toml", CONFIG_LIMIT)?;
            let experiment = Experiment::load(&text, &config.display().to_string(), overrides)?;
            Ok(Some(Prepared {
                experiment,
                notices: stale_temporaries(dir),
                folder,
                resume: true,
                removed: Vec::new(),
            }))
        }
        Start::New {
            experiment: path,
            out,
            force,
        } => {
            let (text, origin) = match path {
                Some(path) => (
                    read_text(path, "an experiment file", CONFIG_LIMIT)?,
                    path.display().to_string(),
                ),
                None => (
                    DEFAULT_EXPERIMENT.to_string(),
                    "the embedded default experiment".into(),
                ),
            };
            let origin = if overrides.is_empty() {
                origin
            } else {
                format!("{origin} with the command line's settings")
            };
            let experiment = Experiment::load(&text, &origin, overrides)?;
            // A problem whose episodes cannot run here stops the run before its folder.
            experiment.file.problem.build().check()?;
            let path = out.map_or_else(|| default_folder(path, experiment.seed), Path::to_path_buf);
            let inputs: Vec<&Path> = start_inputs(&start);
            let (folder, removed) = RunFolder::create(&path, force, &inputs)?;
            Ok(Some(Prepared {
                experiment,
                folder,
                resume: false,
                removed,
                notices: Vec::new(),
            }))
        }
    }
}

/// The files a new run reads (its experiment file), which `--force` must not remove.
fn start_inputs<'a>(start: &Start<'a>) -> Vec<&'a Path> {
    match start {
        Start::New {
            experiment: Some(path),
            ..
        } => vec![*path],
        _ => Vec::new(),
    }
}

/// What the temporary files in the run folder `dir` say: a process was killed while it
/// wrote the file (they are never read; the next write of the file replaces them).
fn stale_temporaries(dir: &Path) -> Vec<String> {
    run_folder_files(dir)
        .unwrap_or_default()
        .into_iter()
        .filter(|f| f.extension().is_some_and(|e| e == "tmp"))
        .map(|tmp| {
            let file = tmp.with_extension("");
            let name = file.file_name().unwrap_or_default().to_string_lossy();
            let kept = if file.exists() {
                format!("{name} as it was before that write")
            } else {
                format!("no {name}")
            };
            format!(
                "{}: an unfinished write of {name}, left by a process killed while writing it; \
                 it is not used: the run resumes with {kept}",
                tmp.display()
            )
        })
        .collect()
}

/// A run of an experiment, set up step by step and then run in its folder: the one way
/// every front door (the CLI, sweeps, MPI, Python) starts or resumes a run.
///
/// ```no_run
/// use rone::config::{DEFAULT_EXPERIMENT, Experiment};
/// use rone::run::Run;
///
/// let experiment = Experiment::load(DEFAULT_EXPERIMENT, "the default experiment", &[])?;
/// let summary = Run::new(&experiment).threads(2).run(std::path::Path::new("runs/mine"))?;
/// println!("best performance {}", summary.best_performance);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// A problem of one's own, evolved with the robust method: each episode draws a target
/// from [−0.5, 0.5], which the controller sees and must answer. The experiment's
/// `[problem]` is an external one (its sizes and the target's range); the [`Problem`]
/// given to [`Run::problem`] plays the episodes.
///
/// ```
/// use rone::config::Experiment;
/// use rone::problems::{Candidate, EpisodeError, Problem};
/// use rone::run::Run;
/// use rone::variation::{Conditions, VariationSpace};
///
/// struct Echo(VariationSpace);
///
/// impl Problem for Echo {
///     fn variation_space(&self) -> &VariationSpace {
///         &self.0
///     }
///     fn observation_size(&self) -> usize {
///         1
///     }
///     fn action_size(&self) -> usize {
///         1
///     }
///     fn score(
///         &self,
///         candidate: Candidate<'_>,
///         conditions: &[Conditions],
///         scores: &mut [f64],
///     ) -> Result<(), EpisodeError> {
///         let mut controller = candidate.controller();
///         for (score, condition) in scores.iter_mut().zip(conditions) {
///             let target = condition.values[0];
///             controller.reset();
///             *score = -(controller.step(&[target])[0] - target).abs();
///         }
///         Ok(())
///     }
/// }
///
/// let experiment = Experiment::load(
///     r#"
///     [problem]
///     name = "external"
///     environment = "echo"
///     observations = 1
///     actions = 1
///     parameters = [{ name = "target", low = -0.5, high = 0.5 }]
///     [controller]
///     kind = "feed-forward"
///     hidden = 2
///     [method]
///     nee = 5
///     nve = 20
///     budget = 20_000
///     "#,
///     "echo.toml",
///     &[],
/// )?;
/// // The target's range as the experiment gives it.
/// let echo = Echo(experiment.file.problem.build().variation_space().clone());
/// let out = tempfile::tempdir()?;
/// let summary = Run::new(&experiment).problem(&echo).run(out.path())?;
/// assert!(summary.best_performance > -0.05, "{}", summary.best_performance);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Run<'a> {
    experiment: &'a Experiment,
    problem: Option<&'a dyn Problem>,
    episodes: Option<&'a dyn Episodes>,
    observer: Option<&'a mut dyn Observer>,
    threads: Option<usize>,
    resume: bool,
    stop: Option<&'a AtomicBool>,
}

impl<'a> Run<'a> {
    /// A new run of `experiment`, on its own problem, on `run.threads` threads, told to
    /// no observer.
    pub fn new(experiment: &'a Experiment) -> Self {
        Run {
            experiment,
            problem: None,
            episodes: None,
            observer: None,
            threads: None,
            resume: false,
            stop: None,
        }
    }

    /// Runs the episodes on `problem` in place of the experiment's own (one that wraps
    /// it to watch the episodes, say).
    pub fn problem(mut self, problem: &'a dyn Problem) -> Self {
        self.problem = Some(problem);
        self
    }

    /// Runs the episodes on `threads` threads of this process in place of the
    /// experiment's `run.threads` (unless [`Run::episodes`] gives them to another).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = Some(threads);
        self
    }

    /// Has `episodes` run the episodes (the ranks of an MPI job, a pool of Python
    /// workers): the outputs are the same bits whatever runs them. If it loses a
    /// generation midway, the run writes a checkpoint of its state before that
    /// generation and ends with [`RunError::Interrupted`].
    pub fn episodes(mut self, episodes: &'a dyn Episodes) -> Self {
        self.episodes = Some(episodes);
        self
    }

    /// Tells `observer` of each generation as it finishes.
    pub fn observer(mut self, observer: &'a mut dyn Observer) -> Self {
        self.observer = Some(observer);
        self
    }

    /// With `true`, continues the run in the folder from its checkpoint (from the start
    /// if it has none) rather than starting a new one.
    pub fn resume(mut self, resume: bool) -> Self {
        self.resume = resume;
        self
    }

    /// Once `stop` is set (by a signal handler), stops at the end of the generation in
    /// progress, after a checkpoint, with [`RunError::Stopped`].
    pub fn stop_when(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// Runs in the folder `out`: for a new run one that is empty or absent
    /// ([`RunFolder::empty`]), resumed the run's own ([`RunFolder::open`]).
    pub fn run(self, out: &Path) -> Result<Summary, RunError> {
        let folder = RunFolder::for_run(out, self.resume)?;
        self.run_in(&folder)
    }

    /// Runs in `folder`, which this process holds locked.
    ///
    /// A new run needs a folder that holds no run's files yet. Resumed, every check (the
    /// checkpoint against the experiment, `generations.csv` against the checkpoint)
    /// passes before any file is written, so a refused resume changes nothing; a folder
    /// without a checkpoint starts again from the start.
    pub fn run_in(self, folder: &RunFolder) -> Result<Summary, RunError> {
        let started = Instant::now();
        let experiment = self.experiment;
        let own_problem;
        let problem = match self.problem {
            Some(problem) => problem,
            None => {
                own_problem = experiment.file.problem.build();
                own_problem.as_ref()
            }
        };
        let own_evaluator;
        let evaluator = match self.episodes {
            Some(episodes) => episodes,
            None => {
                let threads = self.threads.unwrap_or(experiment.threads);
                own_evaluator = Evaluator::new(threads).map_err(|e| RunError::Threads {
                    threads,
                    message: e.to_string(),
                })?;
                &own_evaluator
            }
        };
        let mut no_observer = ();
        let observer = self.observer.unwrap_or(&mut no_observer);
        evaluator.check(problem)?;
        let context = RunContext::new(experiment, problem, evaluator, folder.path(), started);
        let mut state = RunState::start(&context, folder, self.resume)?;
        let mut policy = CheckpointPolicy::of(experiment);
        while state.step(&context, observer)? {
            let stop = self.stop.is_some_and(|s| s.load(Ordering::SeqCst));
            if stop || policy.due(state.generation) {
                state.checkpoint(&context)?;
                policy.written();
            }
            if stop {
                return Err(RunError::Stopped {
                    folder: context.out.to_path_buf(),
                    generations: state.generation,
                });
            }
        }
        observer.finishing();
        state.finish(&context)
    }
}

/// Whether `performance` beats the best so far, compared as fitness is ranked (NaN and
/// infinities the worst).
fn beats(performance: f64, best: Option<&Best>) -> bool {
    best.is_none_or(|b| rank_key(performance) > rank_key(b.performance))
}

/// What a run holds fixed for its life: the experiment, its problem and evaluator, the
/// folder, and the schedule of conditions.
struct RunContext<'a> {
    experiment: &'a Experiment,
    problem: &'a dyn Problem,
    evaluator: &'a dyn Episodes,
    out: &'a Path,
    schedule: Schedule,
    /// The fixed conditions of the post-evaluation.
    post_matrix: Vec<Conditions>,
    /// The experiment as its checkpoints record it.
    fingerprint: String,
    /// When this process took the run up.
    started: Instant,
}

impl<'a> RunContext<'a> {
    fn new(
        experiment: &'a Experiment,
        problem: &'a dyn Problem,
        evaluator: &'a dyn Episodes,
        out: &'a Path,
        started: Instant,
    ) -> Self {
        let schedule = Schedule::new(
            experiment.seed,
            problem.variation_space().clone(),
            (experiment.nee, experiment.nve),
            experiment.frequency,
            experiment.sampling,
        );
        RunContext {
            experiment,
            problem,
            evaluator,
            out,
            post_matrix: schedule.post_evaluation_matrix(),
            schedule,
            fingerprint: fingerprint(experiment),
            started,
        }
    }

    /// Whether every generation's best is post-evaluated (else only the last
    /// generation's candidates are, at the end).
    fn every_generation(&self) -> bool {
        self.experiment.post_evaluation == PostEvaluation::Best
    }

    /// Scores `candidates` on `conditions`.
    fn evaluate(
        &self,
        candidates: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EvaluationError> {
        self.evaluator.evaluate(
            self.problem,
            &self.experiment.encoding,
            candidates,
            conditions,
        )
    }

    /// Writes `best.json`, the controller file of `best`.
    fn write_best(&self, best: &Best) -> Result<(), RunError> {
        let experiment = self.experiment;
        let file = ControllerFile {
            format: FORMAT.into(),
            problem: experiment.file.problem.description(),
            body: ControllerBody::new(&experiment.encoding, &best.genotype),
            performance: best.performance,
            fitness: best.fitness,
            generation: best.generation,
            evaluations: best.evaluations,
            seed: experiment.seed,
        };
        let path = self.out.join("best.json");
        write_atomically(&path, file.to_json().as_bytes(), &CONTROLLER_KIND)?;
        Ok(())
    }
}

/// When a run writes a checkpoint between generations: every `every` generations, and
/// once `interval` seconds have passed since the last one (0 turns either off).
struct CheckpointPolicy {
    every: u64,
    interval: f64,
    last: Instant,
}

impl CheckpointPolicy {
    fn of(experiment: &Experiment) -> Self {
        CheckpointPolicy {
            every: experiment.file.run.checkpoint_every as u64,
            interval: experiment.file.run.checkpoint_seconds,
            last: Instant::now(),
        }
    }

    /// Whether a checkpoint is due after `generations` generations.
    fn due(&self, generations: u64) -> bool {
        (self.every > 0 && generations.is_multiple_of(self.every))
            || (self.interval > 0.0 && self.last.elapsed().as_secs_f64() >= self.interval)
    }

    /// Notes that a checkpoint was just written.
    fn written(&mut self) {
        self.last = Instant::now();
    }
}

/// A run between two generations: what its checkpoint holds, and the conditions of the
/// current epoch.
struct RunState {
    search: AnySearch,
    /// Generations run.
    generation: u64,
    budget: Budget,
    best: Option<Best>,
    /// The last generation, where only it is post-evaluated.
    last_generation: Option<LastGeneration>,
    records: Records,
    /// Seconds the run ran before this process took it up.
    seconds_before: f64,
    epoch: u64,
    matrix: Vec<Conditions>,
}

/// What a lost evaluation may have changed, as it was before the evaluation: the run's
/// checkpoint then holds it so.
struct Before {
    search: AnySearch,
    budget: Budget,
    best: Option<Best>,
}

impl RunState {
    /// The run in `folder`: resumed from its checkpoint when `resume` and it has one,
    /// else a new run (resumed before its first checkpoint, it starts again).
    fn start(context: &RunContext<'_>, folder: &RunFolder, resume: bool) -> Result<Self, RunError> {
        let out = context.out;
        if resume {
            if let Some(checkpoint) = Checkpoint::read(out, context.experiment)? {
                return Self::resume(context, checkpoint);
            }
            folder.clear()?;
        } else if run_folder_files(out)?
            .iter()
            .any(|f| *f != folder.lock_path())
        {
            return Err(FolderError::Exists {
                path: out.to_path_buf(),
            }
            .into());
        }
        let experiment = context.experiment;
        let config = out.join("config.toml");
        write_atomically(&config, experiment.to_toml().as_bytes(), &CONFIG_KIND)?;
        let records = Records::create(out.join("generations.csv"))?;
        sync_folder(out).map_err(io_error(out))?;
        Ok(RunState {
            search: experiment.search(),
            generation: 0,
            budget: Budget::new(experiment.budget),
            best: None,
            last_generation: None,
            records,
            seconds_before: 0.0,
            epoch: context.schedule.epoch(0),
            matrix: context.schedule.evaluation_matrix(0),
        })
    }

    /// The run of `checkpoint`, its `generations.csv` checked against it before anything
    /// is written, then cut back to it and `best.json` written from it.
    fn resume(context: &RunContext<'_>, checkpoint: Checkpoint) -> Result<Self, RunError> {
        let csv_path = context.out.join("generations.csv");
        let records = Records::check(csv_path, checkpoint.csv_bytes, checkpoint.csv_hash)?;
        match &checkpoint.best {
            Some(b) => context.write_best(b)?,
            None => remove_if_present(&context.out.join("best.json"))?,
        }
        let generation = checkpoint.generation;
        Ok(RunState {
            search: checkpoint.search,
            generation,
            budget: Budget::resumed(context.experiment.budget, checkpoint.evaluations),
            best: checkpoint.best,
            last_generation: checkpoint.last_generation,
            records: records.cut()?,
            seconds_before: checkpoint.seconds,
            epoch: context.schedule.epoch(generation),
            matrix: context.schedule.evaluation_matrix(generation),
        })
    }

    /// Seconds the run has run, in this process and before.
    fn seconds(&self, context: &RunContext<'_>) -> f64 {
        self.seconds_before + context.started.elapsed().as_secs_f64()
    }

    /// What a lost evaluation from here would rewind to.
    fn before(&self) -> Before {
        Before {
            search: self.search.clone(),
            budget: self.budget,
            best: self.best.clone(),
        }
    }

    /// Runs one generation: asks for its candidates, scores them on the epoch's
    /// conditions, tells the search, post-evaluates the best (where every generation's
    /// is) and records the generation. `false`, with nothing run, when the budget has no
    /// room for it.
    fn step(
        &mut self,
        context: &RunContext<'_>,
        observer: &mut dyn Observer,
    ) -> Result<bool, RunError> {
        let experiment = context.experiment;
        let generation = self.generation;
        let mut before = context.evaluator.can_lose_work().then(|| self.before());
        let seed = experiment.seed;
        let mut candidates = self.search.ask(&mut stream(seed, "ask", generation));
        let told = candidates.len();
        candidates.extend(self.search.extra_candidate());
        if !candidates.iter().all(Genotype::is_finite) {
            return Err(RunError::Diverged {
                folder: context.out.to_path_buf(),
                generation,
                step_size: self.search.step_size(),
                has_best: self.best.is_some(),
            });
        }
        let post_cost = if context.every_generation() {
            experiment.nve
        } else {
            0
        };
        let cost = (candidates.len() * experiment.nee + post_cost) as u64;
        // Post-evaluating the last generation's candidates at the end needs room for
        // this generation's (their number may change with restarts).
        let reserve = if context.every_generation() {
            0
        } else {
            (candidates.len() * experiment.nve) as u64
        };
        if !self.budget.fits(cost + reserve) {
            return Ok(false);
        }
        if context.schedule.epoch(generation) != self.epoch {
            self.epoch = context.schedule.epoch(generation);
            self.matrix = context.schedule.evaluation_matrix(generation);
        }
        let returns = match context.evaluate(&candidates, &self.matrix) {
            Ok(returns) => returns,
            Err(e) => return Err(self.interrupted(context, e, before.take())),
        };
        self.budget.charge(returns.episodes());
        let fitness = returns.aggregate(experiment.aggregation);
        let champion = ranking(&fitness)[0];
        self.search
            .tell(&fitness[..told], &mut stream(seed, "tell", generation));
        let performance = if context.every_generation() {
            let champions = &candidates[champion..=champion];
            let post = match context.evaluate(champions, &context.post_matrix) {
                Ok(post) => post,
                Err(e) => return Err(self.interrupted(context, e, before.take())),
            };
            self.budget.charge(post.episodes());
            let performance = experiment.aggregation.of(post.row(0));
            let found = Best {
                genotype: candidates[champion].clone(),
                performance,
                fitness: fitness[champion],
                generation,
                evaluations: self.budget.used(),
            };
            self.keep_if_better(context, found)?;
            Some(performance)
        } else {
            None
        };
        let record = GenerationRecord {
            generation,
            evaluations: self.budget.used(),
            best_fitness: fitness[champion],
            mean_fitness: mean(&fitness[..told]),
            performance,
            best_performance: self.best.as_ref().map(|b| b.performance),
            step_size: self.search.step_size(),
        };
        self.records.append(&record.csv_row())?;
        observer.generation(&record, &self.budget);
        if !context.every_generation() {
            self.last_generation = Some(LastGeneration {
                generation,
                candidates,
                fitness,
            });
        }
        self.generation += 1;
        Ok(true)
    }

    /// Keeps `found` as the best if it beats the best so far, writing `best.json`.
    fn keep_if_better(&mut self, context: &RunContext<'_>, found: Best) -> Result<(), RunError> {
        if beats(found.performance, self.best.as_ref()) {
            context.write_best(&found)?;
            self.best = Some(found);
        }
        Ok(())
    }

    /// Writes the checkpoint of the run as it stands, its records synced first.
    fn checkpoint(&mut self, context: &RunContext<'_>) -> Result<(), RunError> {
        self.records.sync()?;
        Checkpoint {
            rone: env!("CARGO_PKG_VERSION").into(),
            experiment: context.fingerprint.clone(),
            generation: self.generation,
            evaluations: self.budget.used(),
            seconds: self.seconds(context),
            search: self.search.clone(),
            best: self.best.clone(),
            last_generation: self.last_generation.clone(),
            csv_bytes: self.records.bytes,
            csv_hash: self.records.hash,
        }
        .write(context.out)?;
        Ok(())
    }

    /// The run's error for an evaluation's `error`. A lost evaluation first checkpoints
    /// the run as `before` holds it (none where the evaluator cannot lose work).
    fn interrupted(
        &mut self,
        context: &RunContext<'_>,
        error: EvaluationError,
        before: Option<Before>,
    ) -> RunError {
        match (error, before) {
            (EvaluationError::Episode(e), _) => RunError::Episode(e),
            (EvaluationError::Lost { why }, None) => RunError::Episode(EpisodeError::new(why)),
            (EvaluationError::Lost { why }, Some(before)) => {
                self.search = before.search;
                self.budget = before.budget;
                self.best = before.best;
                match self.checkpoint(context) {
                    Ok(()) => RunError::Interrupted {
                        why,
                        folder: context.out.to_path_buf(),
                        generations: self.generation,
                    },
                    Err(e) => e,
                }
            }
        }
    }

    /// Ends the run once its budget is spent: post-evaluates the last generation (where
    /// only it is post-evaluated), tests the best, writes `summary.json` and removes the
    /// checkpoint. Lost here, the run checkpoints its state after the last generation:
    /// resumed, it goes straight to this final post-evaluation and test.
    fn finish(mut self, context: &RunContext<'_>) -> Result<Summary, RunError> {
        let experiment = context.experiment;
        let mut before = Some(self.before());
        if let Some(last) = self.last_generation.clone() {
            let post = match context.evaluate(&last.candidates, &context.post_matrix) {
                Ok(post) => post,
                Err(e) => return Err(self.interrupted(context, e, before.take())),
            };
            self.budget.charge(post.episodes());
            let performance = post.aggregate(experiment.aggregation);
            let chosen = ranking(&performance)[0];
            let found = Best {
                genotype: last.candidates[chosen].clone(),
                performance: performance[chosen],
                fitness: last.fitness[chosen],
                generation: last.generation,
                evaluations: self.budget.used(),
            };
            self.keep_if_better(context, found)?;
        }
        // Validation makes the first generation fit in the budget; only a checkpoint that
        // this run did not write can leave none.
        let best = self.best.clone().ok_or_else(|| RunError::NoBest {
            folder: context.out.to_path_buf(),
        })?;
        let test = if experiment.test_episodes > 0 {
            let matrix = context.schedule.test_matrix(experiment.test_episodes);
            let scores = match context.evaluate(std::slice::from_ref(&best.genotype), &matrix) {
                Ok(scores) => scores,
                Err(e) => return Err(self.interrupted(context, e, before.take())),
            };
            Some(ScoreSummary::of(scores.row(0)))
        } else {
            None
        };
        let summary = Summary {
            format: SUMMARY_FORMAT,
            generations: self.generation,
            evaluations: self.budget.used(),
            budget: self.budget.limit(),
            best_performance: best.performance,
            best_fitness: best.fitness,
            best_generation: best.generation,
            best_evaluations: best.evaluations,
            test,
            seed: experiment.seed,
            threads: context.evaluator.threads(),
            seconds: self.seconds(context),
            restarts: self.search.restarts().to_vec(),
        };
        let json = serde_json::to_string_pretty(&summary).expect("a summary always serialises");
        let summary_path = context.out.join("summary.json");
        write_atomically(&summary_path, json.as_bytes(), &SUMMARY_KIND)?;
        remove_if_present(&Checkpoint::path(context.out))?;
        Ok(summary)
    }
}

/// Removes the file `path` (one of the run's own) if it is there.
fn remove_if_present(path: &Path) -> Result<(), RunError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io_error(path)(e)),
        _ => Ok(()),
    }
}
