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
//! A run is finished when its `summary.json` reads back and its `config.toml` is the
//! run's resolved experiment. An interrupted run (its `config.toml` the run's) is
//! resumed from its checkpoint, or from its start if it has none, and ends as an
//! uninterrupted run would; a run folder of another configuration is removed (only if
//! it holds nothing but a run's own files) and run again, so no partial result enters
//! the statistics. Asked to stop ([`Sweep::run_with`]), every run in progress stops at
//! the end of its generation with a checkpoint, and no new run starts.
//!
//! **Shards.** A sweep can be cut into N deterministic shares ([`Shard`], `K/N`: the
//! runs whose index is K modulo N) run as separate processes, on one machine or on the
//! nodes of a cluster sharing the folder (a Slurm job array: [`slurm_script`]). The
//! shards write `sweep.json` once between them ([`crate::files::publish_once`]) and
//! each only its own run folders; when all are done the folder is the unsharded
//! sweep's, and its report the same.

use crate::checkpoint::Checkpoint;
use crate::config::{ConfigError, DEFAULT_EXPERIMENT, Experiment, describe_toml_error};
use crate::files::{
    CONFIG_LIMIT, FolderError, MANIFEST_LIMIT, ReadError, is_publish_temporary, publish_once,
    read_text, run_folder_files, write_atomically,
};
use crate::run::{Control, RunError, create_run_folder, is_finished, run_with};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The most runs a sweep may have.
pub const MAX_RUNS: usize = 100_000;

/// The manifest's format tag.
pub const FORMAT: &str = "rone-sweep/1";

/// Why a sweep could not be expanded or run.
#[derive(Debug, thiserror::Error)]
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
        "{0}: the folder holds the results of another sweep (its sweep.json lists other runs); choose another --out"
    )]
    OtherSweep(PathBuf),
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
        "{0}: the sweep stopped, its runs in progress with a checkpoint; run the same rone sweep command again to resume"
    )]
    Stopped(PathBuf),
    /// The thread pool could not be built.
    #[error("cannot start {0} parallel runs")]
    Threads(usize),
    /// A file rone would write exists and is not rone's.
    #[error("{}: exists and was not written by rone; move it away or choose another --out", .0.display())]
    NotOurs(PathBuf),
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

impl Manifest {
    /// Reads the manifest of the sweep folder `dir`.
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

impl std::str::FromStr for Shard {
    type Err = String;

    /// `K/N`, with 0 ≤ K < N.
    fn from_str(text: &str) -> Result<Self, String> {
        let wrong = || format!("{text:?}: a shard is K/N, with 0 ≤ K < N (as in 0/4)");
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
    /// Runs found interrupted before their first checkpoint, or of another
    /// configuration, and run again from the start.
    pub redone: usize,
    /// Runs run now (the resumed and redone included).
    pub ran: usize,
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
            return Err(SweepError::OtherSweep(out.to_path_buf()));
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
            if experiment || is_publish_temporary(&name, "sweep.json") {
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
        let script = slurm_script(array).map_err(|message| SweepError::Invalid {
            origin: "the command line".into(),
            message,
        })?;
        self.prepare(array.out)?;
        let path = array.out.join("sweep.sbatch");
        if std::fs::symlink_metadata(&path).is_ok() {
            let ours = std::fs::read(&path).is_ok_and(|bytes| {
                String::from_utf8_lossy(&bytes).lines().nth(1) == Some(SLURM_HEADER)
            });
            if !ours {
                return Err(SweepError::NotOurs(path));
            }
        }
        write_atomically(&path, script.as_bytes()).map_err(|source| SweepError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(path)
    }

    /// Runs every run not finished in `out` (see [`Sweep::prepare`]), `jobs` at a time.
    pub fn run(&self, out: &Path, jobs: usize) -> Result<SweepReport, SweepError> {
        self.run_with(out, jobs, None)
    }

    /// [`Sweep::run`], stopping early when `stop` is set: every run in progress stops at
    /// the end of its generation with a checkpoint, no new run starts, and the result is
    /// [`SweepError::Stopped`].
    pub fn run_with(
        &self,
        out: &Path,
        jobs: usize,
        stop: Option<&AtomicBool>,
    ) -> Result<SweepReport, SweepError> {
        self.run_shard(out, jobs, Shard::WHOLE, stop)
    }

    /// [`Sweep::run_with`] for the runs of `shard` only. Shards of one sweep may run at
    /// the same time, as separate processes on any machines sharing the folder: they
    /// write `sweep.json` once between them and never the same run folder.
    pub fn run_shard(
        &self,
        out: &Path,
        jobs: usize,
        shard: Shard,
        stop: Option<&AtomicBool>,
    ) -> Result<SweepReport, SweepError> {
        self.prepare(out)?;
        let pending = self.pending(out, shard)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.max(1))
            .build()
            .map_err(|_| SweepError::Threads(jobs))?;
        pool.install(|| {
            pending
                .runs
                .par_iter()
                .try_for_each(|run| self.run_one(out, run, stop))
        })?;
        Ok(pending.report)
    }

    /// The runs of `shard` still to do in the prepared folder `out` ([`Sweep::prepare`]),
    /// and the report of running them.
    pub fn pending(&self, out: &Path, shard: Shard) -> Result<Pending, SweepError> {
        let mut runs = Vec::new();
        let mut report = SweepReport {
            shard: (shard != Shard::WHOLE).then(|| shard.to_string()),
            runs: 0,
            skipped: 0,
            resumed: 0,
            redone: 0,
            ran: 0,
        };
        for (index, (sweep_run, experiment)) in self.runs.iter().enumerate() {
            if !shard.holds(index) {
                continue;
            }
            report.runs += 1;
            let folder = out.join(&sweep_run.name);
            if finished(&folder, experiment) {
                report.skipped += 1;
                continue;
            }
            // Continued in place if it is this run's; otherwise started again.
            let resume = folder.exists() && {
                run_folder_files(&folder)?;
                has_config(&folder, experiment)
            };
            if resume && Checkpoint::path(&folder).exists() {
                report.resumed += 1;
            } else if folder.exists() {
                report.redone += 1;
            }
            runs.push(PendingRun { index, resume });
        }
        report.ran = runs.len();
        Ok(Pending { runs, report })
    }

    /// Runs (or resumes) the pending run `run` in the folder `out`, on its experiment's
    /// threads, stopping at the end of a generation with a checkpoint when `stop` is set.
    pub fn run_one(
        &self,
        out: &Path,
        run: &PendingRun,
        stop: Option<&AtomicBool>,
    ) -> Result<(), SweepError> {
        let (sweep_run, experiment) =
            self.runs
                .get(run.index)
                .ok_or_else(|| SweepError::Invalid {
                    origin: out.display().to_string(),
                    message: format!("the sweep has no run {}", run.index),
                })?;
        run_in(out, &sweep_run.name, experiment, run.resume, stop)
    }
}

/// Runs `experiment`, the sweep's run `name`, in its folder in the sweep folder `out`: a
/// new one, or with `resume` the one there, continued; stops at the end of a generation
/// with a checkpoint when `stop` is set, or before it starts if it is already set.
pub fn run_in(
    out: &Path,
    name: &str,
    experiment: &Experiment,
    resume: bool,
    stop: Option<&AtomicBool>,
) -> Result<(), SweepError> {
    if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
        return Err(SweepError::Stopped(out.to_path_buf()));
    }
    let folder = out.join(name);
    let failed = |source| match source {
        RunError::Stopped { .. } => SweepError::Stopped(out.to_path_buf()),
        source => SweepError::Run {
            name: name.to_string(),
            source,
        },
    };
    if !resume {
        create_run_folder(&folder, true).map_err(failed)?;
    }
    let control = Control { resume, stop };
    let problem = experiment.file.problem.build();
    run_with(experiment, problem.as_ref(), &folder, &mut (), control).map_err(failed)?;
    Ok(())
}

/// A run of a sweep still to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PendingRun {
    /// Its index in the sweep's runs.
    pub index: usize,
    /// Whether it continues the folder it has (from its checkpoint, if any), rather than
    /// start in a new one.
    pub resume: bool,
}

/// The runs of a sweep (or shard) still to do ([`Sweep::pending`]).
#[derive(Clone, Debug)]
pub struct Pending {
    /// The runs, in the sweep's order.
    pub runs: Vec<PendingRun>,
    /// What running them all reports.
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

/// Why a job array cannot be written.
fn check_array(array: &SlurmArray<'_>) -> Result<(), String> {
    if !(1..=MAX_RUNS).contains(&array.tasks) {
        return Err(format!(
            "--slurm {}: from 1 to {MAX_RUNS} array tasks",
            array.tasks
        ));
    }
    if !(1..=4096).contains(&array.cpus) {
        return Err(format!(
            "--jobs {}: from 1 to 4096 cores a task",
            array.cpus
        ));
    }
    let out = array.out.display().to_string();
    if out
        .chars()
        .any(|c| c.is_whitespace() || matches!(c, '\'' | '"' | '%' | '\\'))
    {
        return Err(format!(
            "--out {out:?}: the folder of a Slurm sweep needs a path without spaces, quotes, \
             backslashes or %, which Slurm's --output cannot hold"
        ));
    }
    let time_ok = !array.time.is_empty()
        && array.time.len() <= 20
        && array
            .time
            .bytes()
            .all(|b| b.is_ascii_digit() || b == b':' || b == b'-');
    if !time_ok {
        return Err(format!(
            "--time {:?}: a wall time in Slurm's notation, as 12:00:00 or 2-00:00:00",
            array.time
        ));
    }
    Ok(())
}

/// The batch script of `array`: `sbatch` runs it as array tasks 0…N−1, task K running
/// `rone sweep SWEEP --out OUT --shard K/N --jobs C`. Slurm sends SIGTERM two minutes
/// before the time limit, so each run in progress stops with a checkpoint; submitting
/// the script again resumes the sweep where it stopped.
pub fn slurm_script(array: &SlurmArray<'_>) -> Result<String, String> {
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

/// Whether `folder`'s `config.toml` is `experiment`'s resolved configuration.
fn has_config(folder: &Path, experiment: &Experiment) -> bool {
    read_text(
        &folder.join("config.toml"),
        "a run's config.toml",
        CONFIG_LIMIT,
    )
    .is_ok_and(|text| text == experiment.to_toml())
}

/// Whether `folder` holds a finished run of `experiment`: a summary that reads back and
/// the experiment's own resolved configuration.
fn finished(folder: &Path, experiment: &Experiment) -> bool {
    is_finished(folder) && has_config(folder, experiment)
}
