//! The robust method on an environment of Python's: the native half of `rone.evolve`
//! (`python/rone/evolve.py`). The library's run loop runs here unchanged, on an
//! experiment whose problem is external (its sizes and variation space, no episodes);
//! each matrix of episodes it asks for is handed to the Python side's pool of worker
//! processes, with each candidate as the body of a controller file and each condition's
//! values and episode seed. The run folder, its checkpoints and its files are the
//! library's, bit for bit whatever the number of workers.
//!
//! A worker that raises or dies, or Ctrl-C, loses the generation under way: the run
//! writes a checkpoint of itself before that generation, stops, and the Python
//! exception is raised (`resume=True` continues the run). An exception raised by the
//! callback stops the run at the end of its generation, with a checkpoint, the same way.

use crate::values::{to_python, toml_table};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rone::body::ControllerBody;
use rone::checkpoint::fingerprint;
use rone::config::{Experiment, ProblemConfig};
use rone::eval::{Episodes, EvaluationError, Returns, block_size};
use rone::files::{CONFIG_LIMIT, read_text};
use rone::problems::{EpisodeError, Problem};
use rone::run::{GenerationRecord, Observer, Run, RunError};
use rone::run_folder::{FolderError, RunFolder, is_finished};
use rone::schedule::Budget;
use rone::search::{Encoding, Genotype};
use rone::variation::Conditions;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

create_exception!(
    rone,
    WorkerError,
    PyRuntimeError,
    "An episode of rone.evolve could not be run: its environment raised, or its worker process died. The message holds the episode and the Python traceback."
);

/// Episodes per task a worker is given at most (one candidate on consecutive
/// conditions), as the library's threads take them.
const TASK_EPISODES: usize = 16;

/// The Python exception that stopped a run, kept to be raised when it has stopped.
type Stopping = Mutex<Option<PyErr>>;

/// Keeps `error` as the reason the run stops, unless one is kept already.
fn keep(stopping: &Stopping, error: PyErr) {
    let mut kept = stopping.lock().unwrap_or_else(|e| e.into_inner());
    kept.get_or_insert(error);
}

/// The episodes of a run, run by the Python side's pool (`rone.evolve._Pool.run`).
struct PoolEpisodes<'a> {
    pool: &'a Py<PyAny>,
    workers: usize,
    stopping: &'a Stopping,
}

impl Episodes for PoolEpisodes<'_> {
    fn evaluate(
        &self,
        _problem: &dyn Problem,
        encoding: &Encoding,
        population: &[Genotype],
        conditions: &[Conditions],
    ) -> Result<Returns, EvaluationError> {
        let bodies: Vec<String> = population
            .iter()
            .map(|genotype| {
                serde_json::to_string(&ControllerBody::new(encoding, genotype))
                    .expect("a controller body serialises")
            })
            .collect();
        let values: Vec<&[f64]> = conditions.iter().map(|c| c.values.as_slice()).collect();
        let seeds: Vec<u64> = conditions.iter().map(|c| c.episode_seed).collect();
        let block = block_size(
            TASK_EPISODES,
            population.len(),
            conditions.len(),
            self.workers.max(1),
        );
        let scores = Python::attach(|py| -> PyResult<Vec<f64>> {
            self.pool
                .call_method1(py, "run", (bodies, values, seeds, block))?
                .extract(py)
        });
        match scores {
            Ok(scores) if scores.len() == population.len() * conditions.len() => {
                Ok(Returns::from_scores(conditions.len(), scores))
            }
            Ok(scores) => Err(EvaluationError::Lost {
                why: format!(
                    "the worker pool returned {} scores for {} episodes",
                    scores.len(),
                    population.len() * conditions.len()
                ),
            }),
            Err(error) => {
                let why = error.to_string();
                keep(self.stopping, error);
                Err(EvaluationError::Lost { why })
            }
        }
    }

    /// The episodes run in Python, where the environment is.
    fn check(&self, _problem: &dyn Problem) -> Result<(), EpisodeError> {
        Ok(())
    }

    fn can_lose_work(&self) -> bool {
        true
    }

    fn threads(&self) -> usize {
        self.workers.max(1)
    }
}

/// Tells the callback of each generation, and stops the run (at the end of the
/// generation, with a checkpoint) on Ctrl-C or an exception of the callback.
struct CallbackObserver<'a> {
    callback: Option<&'a Py<PyAny>>,
    stop: &'a AtomicBool,
    stopping: &'a Stopping,
}

impl Observer for CallbackObserver<'_> {
    fn generation(&mut self, record: &GenerationRecord, budget: &Budget) {
        let told = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(callback) = self.callback {
                let mut row = serde_json::to_value(record).expect("a record serialises");
                row["budget"] = budget.limit().into();
                callback.call1(py, (to_python(py, &row)?,))?;
            }
            Ok(())
        });
        if let Err(error) = told {
            keep(self.stopping, error);
            self.stop.store(true, Ordering::SeqCst);
        }
    }
}

/// The experiment of `sections` (`problem`, `controller`, `algorithm`, `method`, `run`:
/// dicts of their keys), whose problem must be external.
fn experiment(sections: &Bound<'_, PyDict>) -> PyResult<Experiment> {
    let origin = "rone.evolve";
    let table = toml_table(origin, Some(sections))?;
    let text =
        toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("{origin}: {e}")))?;
    let experiment =
        Experiment::load(&text, origin, &[]).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if !matches!(experiment.file.problem, ProblemConfig::External(_)) {
        return Err(PyValueError::new_err(format!(
            "{origin}: the problem must be external (name = \"external\")"
        )));
    }
    Ok(experiment)
}

/// What `resume=True` finds in a run folder (locked, if there is a run to do).
enum Found {
    /// No run: the folder is made, the run starts.
    Nothing(RunFolder),
    /// An unfinished run, to continue from its checkpoint (or from its start).
    Unfinished(RunFolder),
    /// This experiment's finished run: nothing left to do.
    Finished,
}

/// What is in `out` to resume, locked: a folder must hold only a run's files and, if
/// finished, be this experiment's run; a folder that is not there is made.
fn resume_folder(out: &Path, experiment: &Experiment) -> PyResult<Found> {
    let (folder, existed) = RunFolder::open_or_create(out).map_err(|e| folder_error(e, out))?;
    let config = out.join("config.toml");
    if !existed || !config.is_file() {
        return Ok(Found::Nothing(folder));
    }
    if !is_finished(out) {
        return Ok(Found::Unfinished(folder));
    }
    let text = read_text(&config, "a run's config.toml", CONFIG_LIMIT)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let finished = Experiment::load(&text, &config.display().to_string(), &[])
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    if fingerprint(&finished) != fingerprint(experiment) {
        return Err(PyValueError::new_err(format!(
            "{}: holds a finished run of another experiment; choose another out, or \
             force=True to replace it",
            out.display()
        )));
    }
    Ok(Found::Finished)
}

/// A run folder's error as the Python exception it is.
fn folder_error(error: FolderError, out: &Path) -> PyErr {
    match error {
        FolderError::Exists { .. } => PyValueError::new_err(format!(
            "{}: the run folder already exists (choose another out, resume=True to \
             continue it, or force=True to replace it)",
            out.display()
        )),
        FolderError::Io { .. } | FolderError::Write(_) => PyOSError::new_err(error.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A library error as the Python exception it is.
fn run_error(error: RunError, out: &Path) -> PyErr {
    match error {
        RunError::Folder(e) => folder_error(e, out),
        RunError::Io { .. } | RunError::Read(_) | RunError::Write(_) => {
            PyOSError::new_err(error.to_string())
        }
        RunError::Config(_) | RunError::Checkpoint(_) | RunError::Records { .. } => {
            PyValueError::new_err(error.to_string())
        }
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// The exception of a run that stopped (lost a generation, or stopped at the end of
/// one) after `generations` generations because of `stopping`'s exception.
fn stopped(stopping: &Stopping, out: &Path, generations: u64, why: &str) -> PyErr {
    let kept = stopping.lock().unwrap_or_else(|e| e.into_inner()).take();
    let resume = format!(
        "rone.evolve stopped after {generations} generations with a checkpoint in {}; \
         rone.evolve(..., resume=True) continues it",
        out.display()
    );
    Python::attach(|py| match kept {
        Some(error) if error.is_instance_of::<PyKeyboardInterrupt>(py) => error,
        Some(error) if error.is_instance_of::<WorkerError>(py) => {
            let raised = WorkerError::new_err(format!("{}\n{resume}", error.value(py)));
            raised.set_cause(py, Some(error));
            raised
        }
        Some(error) => {
            // The callback's own exception, raised as it was; the run is resumable.
            error
        }
        None => PyRuntimeError::new_err(format!("{why}\n{resume}")),
    })
}

/// Runs (or resumes, or with `force` replaces) the run of `sections` in `out`, its
/// episodes run by `pool` (started here, once the experiment is valid) with `workers`
/// processes, `callback` told of each generation.
#[pyfunction]
#[pyo3(signature = (sections, out, pool, workers, resume, force, callback))]
#[allow(clippy::too_many_arguments)]
pub fn run_external(
    py: Python<'_>,
    sections: &Bound<'_, PyDict>,
    out: PathBuf,
    pool: Py<PyAny>,
    workers: usize,
    resume: bool,
    force: bool,
    callback: Option<Py<PyAny>>,
) -> PyResult<()> {
    let experiment = experiment(sections)?;
    // The workers start (and make their environments) before the folder is touched.
    pool.call_method0(py, "start")?;
    let (folder, resuming) = if resume && !force {
        match resume_folder(&out, &experiment)? {
            Found::Nothing(folder) => (folder, false),
            Found::Unfinished(folder) => (folder, true),
            Found::Finished => return Ok(()),
        }
    } else {
        let (folder, _) = RunFolder::create(&out, force, &[]).map_err(|e| folder_error(e, &out))?;
        (folder, false)
    };
    let stopping = Stopping::default();
    let stop = AtomicBool::new(false);
    let episodes = PoolEpisodes {
        pool: &pool,
        workers,
        stopping: &stopping,
    };
    let mut observer = CallbackObserver {
        callback: callback.as_ref(),
        stop: &stop,
        stopping: &stopping,
    };
    let result = py.detach(|| {
        Run::new(&experiment)
            .episodes(&episodes)
            .observer(&mut observer)
            .resume(resuming)
            .stop_when(&stop)
            .run_in(&folder)
    });
    match result {
        Ok(_) => Ok(()),
        Err(RunError::Interrupted {
            why, generations, ..
        }) => Err(stopped(&stopping, &out, generations, &why)),
        Err(RunError::Stopped { generations, .. }) => Err(stopped(
            &stopping,
            &out,
            generations,
            "the run was asked to stop",
        )),
        Err(other) => Err(run_error(other, &out)),
    }
}

/// Adds the function and the exception to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("WorkerError", m.py().get_type::<WorkerError>())?;
    m.add_function(wrap_pyfunction!(run_external, m)?)
}
