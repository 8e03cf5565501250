//! Sweeps: a grid of experiment settings × replications, expanded into runs that go in
//! parallel, skip what is finished and resume cleanly after an interruption.
//!
//! A sweep file (TOML):
//!
//! ```toml
//! experiment = "dpole-xnes.toml"   # the base experiment, relative to this file
//!                                   # (default: the embedded default experiment)
//! replications = 10                 # runs per cell (default 1)
//! seed = 1                          # replication r runs with seed + r (default 1)
//!
//! [set]                             # settings applied to every run
//! "method.budget" = 200_000
//!
//! [grid]                            # every combination of these values is a cell
//! "algorithm.name" = ["xnes", "cmaes"]
//! "method.frequency" = [0.0, 0.1, 1.0]
//! ```
//!
//! Cells that are not a grid's combinations are listed one by one instead, each a table
//! of settings (with a `[grid]` as well, every listed cell is crossed with the grid):
//!
//! ```toml
//! [[cells]]
//! "algorithm.name" = "sss"
//! "method.frequency" = 0.1
//!
//! [[cells]]
//! "algorithm.name" = "xnes"
//! "method.nee" = 100
//! ```
//!
//! Cells are numbered in the order of the listed cells, then of the grid's combinations
//! (keys sorted by name, the last varying fastest); run `c<cell>-r<replication>` of the output folder is cell c's
//! replication r, with seed `seed + r` in every cell (so cells compare on the same
//! seeds), and one evaluation thread (the runs themselves go in parallel). The folder's
//! `sweep.json` holds the base experiment, the common settings and every run with its
//! own; a folder that holds another sweep's is refused.
//!
//! A run is recognised by its experiment, not by the bytes of its files: a run folder
//! is this run's when its `config.toml` reads as the same experiment (the same resolved
//! keys and values, those that change a result; a key an older rone did not write
//! stands at its default, and comments do not count). A run is finished when its
//! `summary.json` reads back and its `generations.csv` holds the generations the summary
//! counts. An interrupted run is resumed from its checkpoint, or from its start if it
//! has none, and ends as an uninterrupted run would. A run folder of another
//! experiment, or a damaged one, stops the sweep before any run starts, naming it; it
//! is never removed ([`SweepOptions::redo_foreign`] moves it aside, to
//! `NAME.foreign`, and runs the run again). Asked to stop, every run in progress stops
//! at the end of its generation with a checkpoint, and no new run starts.
//!
//! **Two sweeps at once.** Every run folder is locked while a process works in it
//! ([`RunFolder`]), and a run is judged (finished, to resume, new) only under its lock.
//! A second `rone sweep` of the same folder (in another terminal, or another job of a
//! cluster) therefore never runs a run twice or writes into one in progress: it skips
//! the runs another process holds ([`SweepReport::elsewhere`]) and runs the others, so
//! the two share the work. The sweep folder's own files (moving runs aside,
//! `sweep.sbatch`, the report) are written under the folder's lock.
//!
//! **Shards.** A sweep can be cut into N deterministic shares ([`Shard`], `K/N`: the
//! runs whose index is K modulo N) run as separate processes, on one machine or on the
//! nodes of a cluster sharing the folder (a Slurm job array: [`slurm_script`]). The
//! shards write `sweep.json` once between them ([`crate::files::publish_once`]) and
//! each only its own run folders; when all are done the folder is the unsharded
//! sweep's, and its report the same.

use crate::checkpoint::{Checkpoint, differences, fingerprint};
use crate::config::{ConfigError, DEFAULT_EXPERIMENT, Experiment, describe_toml_error};
use crate::files::{
    CONFIG_LIMIT, FileKind, FolderLock, LOCK_FILE, LockError, MANIFEST_LIMIT, RESULT_LIMIT,
    ReadError, WriteError, is_publish_temporary, publish_once, read_tail, read_text,
    write_atomically,
};
use crate::run::{Run, RunError};
use crate::run_folder::{FolderError, RunFolder, is_finished, run_folder_files};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The most runs a sweep may have.
pub const MAX_RUNS: usize = 100_000;

/// The manifest's format tag.
pub const FORMAT: &str = "rone-sweep/1";

/// Why a sweep could not be expanded or run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The sweep file is not valid.
    #[error("{origin}: {message}")]
    Invalid {
        /// The sweep file.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A run's experiment is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The output folder holds another sweep's results.
    #[error(
        "{folder}: the folder holds the results of another sweep (its sweep.json lists other runs); choose another --out"
    )]
    OtherSweep {
        /// The output folder.
        folder: PathBuf,
    },
    /// A run failed.
    #[error("run {name}: {source}")]
    Run {
        /// The run's folder name.
        name: String,
        /// The cause.
        source: RunError,
    },
    /// The output folder is not empty and holds no sweep.
    #[error(
        "{folder}: not a sweep folder: it holds {entry:?} and no sweep.json; choose another --out"
    )]
    NotSweep {
        /// The folder.
        folder: PathBuf,
        /// An entry that is not a sweep's.
        entry: String,
    },
    /// A file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A run folder holds files that are not rone's.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// The sweep was asked to stop and did, its runs in progress after a checkpoint.
    #[error(
        "{folder}: the sweep stopped, its runs in progress with a checkpoint; run the same rone sweep command again to resume"
    )]
    Stopped {
        /// The sweep folder.
        folder: PathBuf,
    },
    /// The threads of the runs could not be started.
    #[error("cannot start {jobs} parallel runs")]
    Threads {
        /// The parallel runs asked for.
        jobs: usize,
    },
    /// A file of the sweep folder could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The sweep folder is in use by another process for longer than rone waits.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// A run's folder holds a run of another experiment.
    #[error(
        "{}: holds a run of another experiment ({differences}); the sweep stops and leaves it \
         as it is: move it away, or run the sweep with --redo-foreign to move it aside to \
         {}.foreign and run it again",
        folder.display(), folder.file_name().unwrap_or_default().to_string_lossy()
    )]
    Foreign {
        /// The run's folder.
        folder: PathBuf,
        /// How the experiments differ.
        differences: String,
    },
    /// A run's folder is damaged: its files do not agree.
    #[error("{}: damaged ({why}); the sweep stops and leaves it as it is: move it away", folder.display())]
    Damaged {
        /// The run's folder.
        folder: PathBuf,
        /// What does not agree.
        why: String,
    },
}

/// The sweep file as written.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    experiment: Option<String>,
    replications: Option<i64>,
    seed: Option<u64>,
    set: Option<toml::Table>,
    cells: Option<Vec<toml::Table>>,
    grid: Option<toml::Table>,
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    /// Its folder's name, `c<cell>-r<replication>`.
    pub name: String,
    /// The cell, from 0.
    pub cell: usize,
    /// The replication, from 0.
    pub replication: usize,
    /// The cell's grid settings, `section.key=value`.
    pub settings: Vec<String>,
    /// The run's seed.
    pub seed: u64,
}

/// The manifest, `sweep.json`: what the sweep is and every run of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// The base experiment's text.
    pub base: String,
    /// The settings of every run (`[set]`), `section.key=value`.
    pub set: Vec<String>,
    /// The runs, cell by cell.
    pub runs: Vec<SweepRun>,
}

/// Whether `name` is the name a sweep gives a run's folder, `c<cell>-r<replication>`:
/// one plain name inside the sweep folder.
pub fn is_run_name(name: &str) -> bool {
    let digits = |part: &str| !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit());
    name.strip_prefix('c')
        .and_then(|rest| rest.split_once("-r"))
        .is_some_and(|(cell, replication)| digits(cell) && digits(replication))
}

impl Manifest {
    /// Reads the manifest of the sweep folder `dir`; every run's folder it names is a
    /// plain name inside `dir` ([`is_run_name`]).
    pub fn read(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join("sweep.json");
        let text = read_text(&path, "a sweep manifest", MANIFEST_LIMIT)?;
        let invalid = |message: String| SweepError::Invalid {
            origin: path.display().to_string(),
            message,
        };
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("not a {FORMAT} sweep manifest: {e}")))?;
        if manifest.format != FORMAT {
            return Err(invalid(format!(
                "a sweep manifest of format {:?}, but this rone reads {FORMAT}",
                manifest.format
            )));
        }
        if let Some(run) = manifest.runs.iter().find(|r| !is_run_name(&r.name)) {
            return Err(invalid(format!(
                "run {:?}: not the name of a run's folder (c<cell>-r<replication>, inside the \
                 sweep folder)",
                run.name
            )));
        }
        Ok(manifest)
    }
}

/// An expanded sweep: every run with its resolved experiment.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The base experiment's text.
    pub base: String,
    /// The settings of every run.
    pub set: Vec<String>,
    /// The runs, cell by cell, replications in order.
    pub runs: Vec<(SweepRun, Experiment)>,
}

/// A deterministic share of a sweep's runs, `K/N`: the runs whose index in the sweep
/// (cell by cell, replications in order, from 0) is K modulo N. The N shards `0/N` …
/// `N−1/N` hold every run once, and a cell's replications spread over the shards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, from 0.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// Every run: `0/1`.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether the run of index `run` is this shard's.
    pub fn holds(self, run: usize) -> bool {
        run % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A text that is not a shard (`K/N`, with 0 ≤ K < N).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{text:?}: a shard is K/N, with 0 ≤ K < N (as in 0/4)")]
pub struct InvalidShard {
    /// The text given.
    pub text: String,
}

impl std::str::FromStr for Shard {
    type Err = InvalidShard;

    /// `K/N`, with 0 ≤ K < N.
    fn from_str(text: &str) -> Result<Self, InvalidShard> {
        let wrong = || InvalidShard { text: text.into() };
        let (index, count) = text.split_once('/').ok_or_else(wrong)?;
        let index: usize = index.trim().parse().map_err(|_| wrong())?;
        let count: usize = count.trim().parse().map_err(|_| wrong())?;
        if index >= count || count > MAX_RUNS {
            return Err(wrong());
        }
        Ok(Shard { index, count })
    }
}

/// What a sweep did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SweepReport {
    /// The shard run (`K/N`), if only a share of the sweep was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// Runs in the sweep, or in the shard.
    pub runs: usize,
    /// Runs found finished and skipped.
    pub skipped: usize,
    /// Runs found interrupted and continued from their checkpoint.
    pub resumed: usize,
    /// Runs found interrupted before their first checkpoint, and run again from the
    /// start.
    pub redone: usize,
    /// Runs run now (the resumed and redone included).
    pub ran: usize,
    /// Runs found in progress in another process (another `rone sweep` of this folder),
    /// left to it.
    pub elsewhere: usize,
    /// The folders of another experiment moved aside (`--redo-foreign`), as
    /// `NAME → NAME.foreign`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub moved: Vec<String>,
}

impl SweepReport {
    /// Counts one run's outcome.
    pub fn count(&mut self, outcome: RunOutcome) {
        match outcome {
            RunOutcome::Finished => self.skipped += 1,
            RunOutcome::Elsewhere => self.elsewhere += 1,
            RunOutcome::New | RunOutcome::Resumed | RunOutcome::Redone => {
                self.ran += 1;
                self.resumed += usize::from(outcome == RunOutcome::Resumed);
                self.redone += usize::from(outcome == RunOutcome::Redone);
            }
        }
    }
}

/// How one run of a sweep went ([`run_in`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RunOutcome {
    /// It was finished already (by another process meanwhile, if [`Sweep::pending`]
    /// had listed it).
    Finished,
    /// Another process held its folder: left to it.
    Elsewhere,
    /// Run from the start in a new folder.
    New,
    /// Continued from its checkpoint.
    Resumed,
    /// Interrupted before its first checkpoint, and run again from the start.
    Redone,
}

/// How a sweep runs ([`Sweep::run_shard`]).
#[derive(Clone, Copy, Debug)]
pub struct SweepOptions<'a> {
    /// Runs at a time.
    pub jobs: usize,
    /// The share of the runs to run.
    pub shard: Shard,
    /// When set (by a signal handler), every run in progress stops at the end of its
    /// generation with a checkpoint, and no new run starts.
    pub stop: Option<&'a AtomicBool>,
    /// Move a run folder of another experiment aside (to `NAME.foreign`) and run the run
    /// again, rather than stop.
    pub redo_foreign: bool,
}

impl Default for SweepOptions<'_> {
    fn default() -> Self {
        SweepOptions {
            jobs: 1,
            shard: Shard::WHOLE,
            stop: None,
            redo_foreign: false,
        }
    }
}

impl Sweep {
    /// Reads and expands the sweep file at `path`.
    pub fn read(path: &Path) -> Result<Self, SweepError> {
        let text = read_text(path, "a sweep file", CONFIG_LIMIT)?;
        Self::load(&text, path)
    }

    /// The default results folder of the sweep file at `path`: `sweeps/STEM`.
    pub fn default_folder(path: &Path) -> PathBuf {
        let stem = path
            .file_stem()
            .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from("sweeps").join(stem)
    }

    /// Expands the sweep file `text`; `path` names it in errors and anchors the base
    /// experiment's path.
    pub fn load(text: &str, path: &Path) -> Result<Self, SweepError> {
        let origin = path.display().to_string();
        let invalid = |message: String| SweepError::Invalid {
            origin: origin.clone(),
            message,
        };
        let file: SweepFile = toml::from_str(text).map_err(|e| {
            invalid(
                describe_toml_error(&e, text)
                    + " (keys: experiment, replications, seed, [set], [[cells]], [grid])",
            )
        })?;
        let (base, base_origin) = match &file.experiment {
            Some(name) => {
                let base_path = path.parent().unwrap_or(Path::new(".")).join(name);
                let text =
                    read_text(&base_path, "an experiment file", CONFIG_LIMIT).map_err(|e| {
                        SweepError::Invalid {
                            origin: origin.clone(),
                            message: format!("its experiment: {e}"),
                        }
                    })?;
                (text, base_path.display().to_string())
            }
            None => (
                DEFAULT_EXPERIMENT.to_string(),
                "the embedded default experiment".to_string(),
            ),
        };
        let replications = match file.replications {
            None => 1,
            Some(r) if r >= 1 => r as usize,
            Some(r) => return Err(invalid(format!("replications = {r}: expected at least 1"))),
        };
        let seed = file.seed.unwrap_or(1);
        if seed
            .checked_add(replications as u64 - 1)
            .is_none_or(|last| last > i64::MAX as u64)
        {
            return Err(invalid(format!(
                "seed = {seed} with {replications} replications gives seeds beyond \
                 9223372036854775807, the largest a run can have (TOML's integers are signed \
                 64-bit)"
            )));
        }
        let setting = |key: &str, value: &toml::Value| format!("{key}={value}");
        let common: Vec<String> = file
            .set
            .iter()
            .flatten()
            .map(|(k, v)| setting(k, v))
            .collect();
        // A key given twice would leave one of its values unused.
        let given = |table: &Option<toml::Table>, key: &str| {
            table.as_ref().is_some_and(|t| t.contains_key(key))
        };
        for key in file.grid.iter().flat_map(|g| g.keys()) {
            if given(&file.set, key) {
                return Err(invalid(format!(
                    "\"{key}\" is in [set] and in [grid]: give it in one place"
                )));
            }
        }
        for key in file.cells.iter().flatten().flat_map(|c| c.keys()) {
            for (table, name) in [(&file.set, "[set]"), (&file.grid, "[grid]")] {
                if given(table, key) {
                    return Err(invalid(format!(
                        "\"{key}\" is in [[cells]] and in {name}: give it in one place"
                    )));
                }
            }
        }
        // The cells: each listed cell (or the base alone) × every combination of the
        // grid's values.
        let mut cells: Vec<Vec<String>> = match &file.cells {
            None => vec![Vec::new()],
            Some(listed) if listed.is_empty() => {
                return Err(invalid(
                    "cells = [] lists no cell: give each [[cells]] table its settings, or \
                     leave cells out"
                        .into(),
                ));
            }
            Some(listed) => {
                if let Some(c) = listed.iter().position(|cell| cell.is_empty()) {
                    return Err(invalid(format!(
                        "[[cells]] number {} has no settings",
                        c + 1
                    )));
                }
                listed
                    .iter()
                    .map(|cell| cell.iter().map(|(k, v)| setting(k, v)).collect())
                    .collect()
            }
        };
        // The number of runs, before any is expanded.
        let mut grid_sizes = file.grid.iter().flatten().map(|(_, v)| match v {
            toml::Value::Array(values) => values.len().max(1),
            _ => 1,
        });
        let runs = grid_sizes
            .try_fold(cells.len(), |n, size| n.checked_mul(size))
            .and_then(|n| n.checked_mul(replications))
            .filter(|&n| n <= MAX_RUNS);
        if runs.is_none() {
            return Err(invalid(format!(
                "more than {MAX_RUNS} runs (cells × replications): split the study into \
                 several sweeps"
            )));
        }
        if let Some(grid) = &file.grid {
            if grid.is_empty() {
                return Err(invalid(
                    "the [grid] is empty: give each key a list of values, or leave [grid] out \
                     to replicate the base experiment"
                        .into(),
                ));
            }
            for (key, values) in grid {
                let values = match values {
                    toml::Value::Array(values) if !values.is_empty() => values,
                    toml::Value::Array(_) => {
                        return Err(invalid(format!("grid.\"{key}\" has no values")));
                    }
                    _ => {
                        return Err(invalid(format!(
                            "grid.\"{key}\" must be a list of values, as in [0.1, 1.0]"
                        )));
                    }
                };
                cells = cells
                    .into_iter()
                    .flat_map(|cell| {
                        values.iter().map(move |v| {
                            let mut cell = cell.clone();
                            cell.push(setting(key, v));
                            cell
                        })
                    })
                    .collect();
            }
        }
        let mut runs = Vec::with_capacity(cells.len() * replications);
        for (c, settings) in cells.iter().enumerate() {
            for r in 0..replications {
                let run = SweepRun {
                    name: format!("c{c:03}-r{r:02}"),
                    cell: c,
                    replication: r,
                    settings: settings.clone(),
                    seed: seed + r as u64,
                };
                let mut overrides = common.clone();
                overrides.extend(settings.iter().cloned());
                overrides.push(format!("run.seed={}", run.seed));
                overrides.push("run.threads=1".into());
                let origin = format!("{base_origin} with {origin}'s settings {settings:?}");
                let experiment = Experiment::load(&base, &origin, &overrides)?;
                runs.push((run, experiment));
            }
        }
        Ok(Sweep {
            base,
            set: common,
            runs,
        })
    }

    /// Makes `out` this sweep's folder: creates it with the sweep's `sweep.json`, or
    /// checks that the `sweep.json` it holds is this sweep's.
    pub fn prepare(&self, out: &Path) -> Result<(), SweepError> {
        std::fs::create_dir_all(out).map_err(|source| SweepError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        let manifest = Manifest {
            format: FORMAT.into(),
            base: self.base.clone(),
            set: self.set.clone(),
            runs: self.runs.iter().map(|(r, _)| r.clone()).collect(),
        };
        let manifest_path = out.join("sweep.json");
        if !manifest_path.exists() && self.check_new_folder(out)? {
            let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
            // Written once: shards of the sweep may be preparing the folder at the same
            // time, and the one that publishes first wins.
            publish_once(&manifest_path, text.as_bytes()).map_err(|source| SweepError::Io {
                path: manifest_path.clone(),
                source,
            })?;
        }
        if Manifest::read(out)? != manifest {
            return Err(SweepError::OtherSweep {
                folder: out.to_path_buf(),
            });
        }
        Ok(())
    }

    /// Checks that `out`, which had no `sweep.json`, may become this sweep's folder: it
    /// holds nothing yet but, for `rone reproduce`, experiment files, and the temporary
    /// files of shards publishing `sweep.json`. `Ok(false)`: a `sweep.json` appeared
    /// meanwhile (another shard published it).
    fn check_new_folder(&self, out: &Path) -> Result<bool, SweepError> {
        let io = |source| SweepError::Io {
            path: out.to_path_buf(),
            source,
        };
        for entry in std::fs::read_dir(out).map_err(io)? {
            let path = entry.map_err(io)?.path();
            let name = path.file_name().unwrap_or_default().to_string_lossy();
            let experiment = path.is_file() && path.extension().is_some_and(|e| e == "toml");
            if experiment || name == LOCK_FILE || is_publish_temporary(&name, "sweep.json") {
                continue;
            }
            if out.join("sweep.json").exists() {
                return Ok(false);
            }
            return Err(SweepError::NotSweep {
                folder: out.to_path_buf(),
                entry: name.into(),
            });
        }
        Ok(true)
    }

    /// Prepares `array.out` as this sweep's folder ([`Sweep::prepare`]) and writes into
    /// it `sweep.sbatch`, the batch script of `array` ([`slurm_script`]); returns its
    /// path. A `sweep.sbatch` there that rone did not write is refused.
    pub fn write_slurm_script(&self, array: &SlurmArray<'_>) -> Result<PathBuf, SweepError> {
        let script = slurm_script(array).map_err(|e| SweepError::Invalid {
            origin: "the command line".into(),
            message: e.to_string(),
        })?;
        self.prepare(array.out)?;
        let path = array.out.join("sweep.sbatch");
        let _lock = lock_sweep_folder(array.out)?;
        write_atomically(&path, script.as_bytes(), &SLURM_KIND)?;
        Ok(path)
    }

    /// Runs every run not finished in `out` (see [`Sweep::prepare`]), `jobs` at a time.
    pub fn run(&self, out: &Path, jobs: usize) -> Result<SweepReport, SweepError> {
        self.run_shard(
            out,
            &SweepOptions {
                jobs,
                ..SweepOptions::default()
            },
        )
    }

    /// Runs the runs of `options.shard` not finished in `out`, `options.jobs` at a time.
    /// Shards of one sweep may run at the same time, as separate processes on any
    /// machines sharing the folder: they write `sweep.json` once between them and never
    /// the same run folder; so may two processes of the same shard (each skips the runs
    /// the other holds). Stopped ([`SweepOptions::stop`]), the result is
    /// [`SweepError::Stopped`].
    pub fn run_shard(
        &self,
        out: &Path,
        options: &SweepOptions<'_>,
    ) -> Result<SweepReport, SweepError> {
        self.prepare(out)?;
        let pending = self.pending(out, options.shard, options.redo_foreign)?;
        let outcomes = self.run_in_order(out, &pending.runs, options)?;
        let mut report = pending.report;
        for outcome in outcomes {
            report.count(outcome?);
        }
        Ok(report)
    }

    /// Runs `runs` on `options.jobs` threads of their own, each taking the next run in
    /// order when it has finished one (so that at most `jobs` runs are ever in progress,
    /// whatever a run does with threads), and none after a run has failed; the outcomes
    /// of the runs taken, in the order of `runs`.
    fn run_in_order(
        &self,
        out: &Path,
        runs: &[usize],
        options: &SweepOptions<'_>,
    ) -> Result<Vec<Result<RunOutcome, SweepError>>, SweepError> {
        let next = AtomicUsize::new(0);
        let failed = AtomicBool::new(false);
        let outcomes = std::sync::Mutex::new(Vec::with_capacity(runs.len()));
        let work = || {
            while !failed.load(Ordering::SeqCst) {
                let position = next.fetch_add(1, Ordering::SeqCst);
                let Some(&index) = runs.get(position) else {
                    break;
                };
                let outcome = self.run_one(out, index, options.stop);
                failed.fetch_or(outcome.is_err(), Ordering::SeqCst);
                let mut outcomes = outcomes.lock().unwrap_or_else(|e| e.into_inner());
                outcomes.push((position, outcome));
            }
        };
        std::thread::scope(|scope| {
            for _ in 0..options.jobs.max(1).min(runs.len()) {
                std::thread::Builder::new()
                    .name("rone-sweep-run".into())
                    .spawn_scoped(scope, work)
                    .map_err(|_| SweepError::Threads { jobs: options.jobs })?;
            }
            Ok::<(), SweepError>(())
        })?;
        let mut outcomes = outcomes.into_inner().unwrap_or_else(|e| e.into_inner());
        outcomes.sort_by_key(|&(position, _)| position);
        Ok(outcomes.into_iter().map(|(_, outcome)| outcome).collect())
    }

    /// The runs of `shard` still to do in the prepared folder `out` ([`Sweep::prepare`]),
    /// checked before any of them runs: a run folder that holds what rone did not write,
    /// a run of another experiment or a damaged run stops the sweep here, with nothing
    /// changed (with `redo_foreign`, the folders of another experiment are moved aside,
    /// once every run has been checked). The report counts the runs found finished;
    /// the others are counted as they run.
    pub fn pending(
        &self,
        out: &Path,
        shard: Shard,
        redo_foreign: bool,
    ) -> Result<Pending, SweepError> {
        let mut runs = Vec::new();
        let mut foreign = Vec::new();
        let mut report = SweepReport {
            shard: (shard != Shard::WHOLE).then(|| shard.to_string()),
            runs: 0,
            skipped: 0,
            resumed: 0,
            redone: 0,
            ran: 0,
            elsewhere: 0,
            moved: Vec::new(),
        };
        for (index, (sweep_run, experiment)) in self.runs.iter().enumerate() {
            if !shard.holds(index) {
                continue;
            }
            report.runs += 1;
            let folder = out.join(&sweep_run.name);
            match folder_state(&folder, experiment)? {
                FolderState::Finished => report.skipped += 1,
                FolderState::Foreign(differences) if redo_foreign => {
                    foreign.push((folder, differences));
                    runs.push(index);
                }
                FolderState::Foreign(differences) => {
                    return Err(SweepError::Foreign {
                        folder,
                        differences,
                    });
                }
                FolderState::New | FolderState::Unfinished { .. } => runs.push(index),
            }
        }
        if !foreign.is_empty() {
            let _lock = lock_sweep_folder(out)?;
            for (folder, _) in foreign {
                report.moved.push(move_aside(&folder)?);
            }
        }
        Ok(Pending { runs, report })
    }

    /// Runs (or resumes) the run of index `index` in the folder `out` ([`run_in`]).
    pub fn run_one(
        &self,
        out: &Path,
        index: usize,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SweepError> {
        let (sweep_run, experiment) = self.runs.get(index).ok_or_else(|| SweepError::Invalid {
            origin: out.display().to_string(),
            message: format!("the sweep has no run {index}"),
        })?;
        run_in(out, &sweep_run.name, experiment, stop)
    }
}

/// What a run's folder holds, for a sweep.
#[derive(Clone, Debug, PartialEq)]
enum FolderState {
    /// Nothing yet: no folder, or one without a `config.toml`.
    New,
    /// This run, unfinished; with a checkpoint, or to start again.
    Unfinished {
        /// Whether it has a checkpoint.
        checkpoint: bool,
    },
    /// This run, finished.
    Finished,
    /// A run of another experiment, and how they differ.
    Foreign(String),
}

/// What the run folder `folder` of `experiment` holds (reading only): refused if it
/// holds anything rone did not write, or a finished run whose files do not agree.
fn folder_state(folder: &Path, experiment: &Experiment) -> Result<FolderState, SweepError> {
    if std::fs::symlink_metadata(folder).is_err() {
        return Ok(FolderState::New);
    }
    run_folder_files(folder)?;
    let config = folder.join("config.toml");
    if std::fs::symlink_metadata(&config).is_err() {
        return Ok(FolderState::New);
    }
    if let Some(differences) = differs(&config, experiment) {
        return Ok(FolderState::Foreign(differences));
    }
    if is_finished(folder) {
        check_records(folder)?;
        return Ok(FolderState::Finished);
    }
    Ok(FolderState::Unfinished {
        checkpoint: std::fs::symlink_metadata(Checkpoint::path(folder)).is_ok(),
    })
}

/// How the experiment of the run's `config.toml` at `config` differs from `experiment`
/// in what changes a result ([`fingerprint`]), if it does.
fn differs(config: &Path, experiment: &Experiment) -> Option<String> {
    let found = read_text(config, "a run's config.toml", CONFIG_LIMIT)
        .map_err(|e| e.to_string())
        .and_then(|text| {
            Experiment::load(&text, &config.display().to_string(), &[]).map_err(|e| e.to_string())
        });
    match found {
        Ok(found) if fingerprint(&found) == fingerprint(experiment) => None,
        Ok(found) => Some(differences(
            &fingerprint(&found),
            &fingerprint(experiment),
            "the folder",
        )),
        Err(why) => Some(format!(
            "its config.toml does not read as an experiment: {why}"
        )),
    }
}

/// Checks that a finished run's `generations.csv` holds the generations its
/// `summary.json` counts: its last row is whole and is the last generation's.
pub fn check_records(folder: &Path) -> Result<(), SweepError> {
    let damaged = |why: String| SweepError::Damaged {
        folder: folder.to_path_buf(),
        why,
    };
    let summary = read_text(&folder.join("summary.json"), "a summary", RESULT_LIMIT)?;
    let generations = serde_json::from_str::<serde_json::Value>(&summary)
        .ok()
        .and_then(|v| v["generations"].as_u64())
        .ok_or_else(|| damaged("its summary.json counts no generations".into()))?;
    let tail = read_tail(&folder.join("generations.csv"), "a generations.csv", 4096)?;
    let tail = String::from_utf8_lossy(&tail);
    let last = tail
        .strip_suffix('\n')
        .and_then(|rows| rows.rsplit('\n').next())
        .and_then(|row| row.split(',').next())
        .map(str::to_string);
    let expected = generations.checked_sub(1).map(|g| g.to_string());
    let whole = match &expected {
        Some(g) => last.as_ref() == Some(g),
        // No generation: the header alone.
        None => last.as_deref() == Some("generation"),
    };
    if !whole {
        return Err(damaged(format!(
            "its summary.json counts {generations} generations, but the last row of its \
             generations.csv is not generation {}",
            expected.unwrap_or_else(|| "none".into())
        )));
    }
    Ok(())
}

/// Moves the run folder `folder` aside, to `NAME.foreign` (or `NAME.foreign-2`, … if
/// taken), once it is locked (a folder in use is not moved); says what moved where.
fn move_aside(folder: &Path) -> Result<String, SweepError> {
    let name = folder.file_name().unwrap_or_default().to_string_lossy();
    let aside = (1..)
        .map(|i| match i {
            1 => folder.with_file_name(format!("{name}.foreign")),
            i => folder.with_file_name(format!("{name}.foreign-{i}")),
        })
        .find(|p| std::fs::symlink_metadata(p).is_err())
        .expect("some numbered name is free");
    let held = RunFolder::open(folder)?;
    std::fs::rename(folder, &aside).map_err(|source| SweepError::Io {
        path: folder.to_path_buf(),
        source,
    })?;
    drop(held);
    Ok(format!(
        "{name} → {}",
        aside.file_name().unwrap_or_default().to_string_lossy()
    ))
}

/// Locks the sweep folder `out` for writing its own files, waiting up to a minute for
/// another process that holds it (writing its report, moving runs aside).
pub fn lock_sweep_folder(out: &Path) -> Result<FolderLock, SweepError> {
    let started = std::time::Instant::now();
    loop {
        match FolderLock::acquire(out) {
            Err(LockError::Held { .. }) if started.elapsed().as_secs() < 60 => {
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            other => return Ok(other?),
        }
    }
}

/// Runs `experiment`, the sweep's run `name`, in its folder in the sweep folder `out`,
/// judged under the folder's lock: skipped if it is finished, left to the process that
/// holds it if another does ([`RunOutcome::Elsewhere`]), resumed if it is unfinished,
/// run from the start if it is new. A folder of another experiment is refused. Stops at
/// the end of a generation with a checkpoint when `stop` is set, or before it starts if
/// it is already set.
pub fn run_in(
    out: &Path,
    name: &str,
    experiment: &Experiment,
    stop: Option<&AtomicBool>,
) -> Result<RunOutcome, SweepError> {
    if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
        return Err(SweepError::Stopped {
            folder: out.to_path_buf(),
        });
    }
    let path = out.join(name);
    let failed = |source| match source {
        RunError::Stopped { .. } => SweepError::Stopped {
            folder: out.to_path_buf(),
        },
        source => SweepError::Run {
            name: name.to_string(),
            source,
        },
    };
    let folder = match RunFolder::open_or_create(&path) {
        Ok((folder, _)) => folder,
        Err(FolderError::Lock(LockError::Held { .. })) => return Ok(RunOutcome::Elsewhere),
        Err(e) => return Err(e.into()),
    };
    let (outcome, resume) = match folder_state(&path, experiment)? {
        FolderState::Finished => return Ok(RunOutcome::Finished),
        FolderState::Foreign(differences) => {
            return Err(SweepError::Foreign {
                folder: path,
                differences,
            });
        }
        FolderState::New => {
            folder.clear()?;
            (RunOutcome::New, false)
        }
        FolderState::Unfinished { checkpoint: true } => (RunOutcome::Resumed, true),
        FolderState::Unfinished { checkpoint: false } => (RunOutcome::Redone, true),
    };
    let mut run = Run::new(experiment).resume(resume);
    if let Some(stop) = stop {
        run = run.stop_when(stop);
    }
    run.run_in(&folder).map_err(failed)?;
    Ok(outcome)
}

/// The runs of a sweep (or shard) still to do ([`Sweep::pending`]).
#[derive(Clone, Debug)]
pub struct Pending {
    /// Their indices in the sweep's runs, in order.
    pub runs: Vec<usize>,
    /// The report so far: the runs found finished, the folders moved aside.
    pub report: SweepReport,
}

/// A Slurm job array that runs a sweep, one shard per array task ([`slurm_script`]).
#[derive(Clone, Copy, Debug)]
pub struct SlurmArray<'a> {
    /// The `rone` program, as the nodes reach it.
    pub rone: &'a Path,
    /// The sweep file.
    pub sweep: &'a Path,
    /// The results folder, on a file system every node shares.
    pub out: &'a Path,
    /// Array tasks: the sweep's shards.
    pub tasks: usize,
    /// Cores of each task, which runs as many runs at a time.
    pub cpus: usize,
    /// Each task's wall-time limit, in Slurm's notation (`HH:MM:SS`, `D-HH:MM:SS`, …).
    pub time: &'a str,
}

/// The first line after the shebang of a batch script [`slurm_script`] writes.
pub const SLURM_HEADER: &str = "# Written by rone sweep --slurm.";

/// A batch script [`slurm_script`] wrote.
const SLURM_KIND: FileKind = FileKind::starting_with(
    "a batch script",
    "#!/bin/bash\n# Written by rone sweep --slurm.\n",
);

/// Why a job array cannot be written ([`slurm_script`]): the option at fault and what
/// it allows.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SlurmScriptError {
    /// Too few or too many array tasks.
    #[error("--slurm {tasks}: from 1 to {MAX_RUNS} array tasks")]
    Tasks {
        /// The tasks asked for.
        tasks: usize,
    },
    /// Too few or too many cores a task.
    #[error("--jobs {cpus}: from 1 to 4096 cores a task")]
    Cpus {
        /// The cores asked for.
        cpus: usize,
    },
    /// A path a batch script cannot hold on one line.
    #[error(
        "{what} {path:?}: a path with a newline or another control character cannot go \
         into a batch script"
    )]
    ControlCharacter {
        /// Which path ("the sweep file", "the rone program").
        what: &'static str,
        /// The path.
        path: String,
    },
    /// An output folder Slurm's `--output` cannot hold.
    #[error(
        "--out {out:?}: the folder of a Slurm sweep needs a path without spaces, quotes, \
         backslashes or %, which Slurm's --output cannot hold"
    )]
    Out {
        /// The folder.
        out: String,
    },
    /// A wall time not in Slurm's notation.
    #[error("--time {time:?}: a wall time in Slurm's notation, as 12:00:00 or 2-00:00:00")]
    Time {
        /// The time given.
        time: String,
    },
}

/// Why a job array cannot be written.
fn check_array(array: &SlurmArray<'_>) -> Result<(), SlurmScriptError> {
    if !(1..=MAX_RUNS).contains(&array.tasks) {
        return Err(SlurmScriptError::Tasks { tasks: array.tasks });
    }
    if !(1..=4096).contains(&array.cpus) {
        return Err(SlurmScriptError::Cpus { cpus: array.cpus });
    }
    for (what, path) in [
        ("the sweep file", array.sweep),
        ("the rone program", array.rone),
    ] {
        if path.to_string_lossy().chars().any(char::is_control) {
            return Err(SlurmScriptError::ControlCharacter {
                what,
                path: path.display().to_string(),
            });
        }
    }
    let out = array.out.display().to_string();
    if out
        .chars()
        .any(|c| c.is_whitespace() || matches!(c, '\'' | '"' | '%' | '\\'))
    {
        return Err(SlurmScriptError::Out { out });
    }
    let time_ok = !array.time.is_empty()
        && array.time.len() <= 20
        && array
            .time
            .bytes()
            .all(|b| b.is_ascii_digit() || b == b':' || b == b'-');
    if !time_ok {
        return Err(SlurmScriptError::Time {
            time: array.time.to_string(),
        });
    }
    Ok(())
}

/// The batch script of `array`: `sbatch` runs it as array tasks 0…N−1, task K running
/// `rone sweep SWEEP --out OUT --shard K/N --jobs C`. Slurm sends SIGTERM two minutes
/// before the time limit, so each run in progress stops with a checkpoint; submitting
/// the script again resumes the sweep where it stopped.
pub fn slurm_script(array: &SlurmArray<'_>) -> Result<String, SlurmScriptError> {
    check_array(array)?;
    let quote = |path: &Path| format!("'{}'", path.display().to_string().replace('\'', "'\\''"));
    let name: String = array
        .sweep
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let log = array.out.join("slurm-%A_%a.out");
    Ok(format!(
        "#!/bin/bash\n\
         {SLURM_HEADER}\n\
         # The sweep {sweep} as {tasks} array tasks of {cpus} cores, one shard each.\n\
         # Submit with: sbatch {script}; submit again to resume after a time limit.\n\
         #SBATCH --job-name=rone-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --time={time}\n\
         #SBATCH --output={log}\n\
         #SBATCH --signal=B:TERM@120\n\
         exec {rone} sweep {sweep} --out {out} \\\n    \
         --shard \"$SLURM_ARRAY_TASK_ID/{tasks}\" --jobs {cpus}\n",
        sweep = quote(array.sweep),
        tasks = array.tasks,
        cpus = array.cpus,
        script = quote(&array.out.join("sweep.sbatch")),
        last = array.tasks - 1,
        time = array.time,
        log = log.display(),
        rone = quote(array.rone),
        out = quote(array.out),
    ))
}
