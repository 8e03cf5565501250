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
//! run's resolved experiment; any other run folder (interrupted, half-written, corrupt)
//! is removed and run again, so no partial result enters the statistics.

use crate::config::{ConfigError, DEFAULT_EXPERIMENT, Experiment};
use crate::run::{RunError, create_run_folder, run};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// The thread pool could not be built.
    #[error("cannot start {0} parallel runs")]
    Threads(usize),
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
        let text = std::fs::read_to_string(&path).map_err(|source| SweepError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str::<Manifest>(&text)
            .ok()
            .filter(|m| m.format == FORMAT)
            .ok_or_else(|| SweepError::Invalid {
                origin: path.display().to_string(),
                message: format!("not a {FORMAT} sweep manifest"),
            })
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

/// What a sweep did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SweepReport {
    /// Runs in the sweep.
    pub runs: usize,
    /// Runs found finished and skipped.
    pub skipped: usize,
    /// Runs found incomplete or corrupt, removed and run again.
    pub redone: usize,
    /// Runs run now (the redone included).
    pub ran: usize,
}

impl Sweep {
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
                e.message()
                    .lines()
                    .next()
                    .unwrap_or("not a valid sweep file")
                    .to_string()
                    + " (keys: experiment, replications, seed, [set], [[cells]], [grid])",
            )
        })?;
        let (base, base_origin) = match &file.experiment {
            Some(name) => {
                let base_path = path.parent().unwrap_or(Path::new(".")).join(name);
                let text =
                    std::fs::read_to_string(&base_path).map_err(|source| SweepError::Io {
                        path: base_path.clone(),
                        source,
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
        match std::fs::read_to_string(&manifest_path) {
            Ok(text) => {
                let existing: Option<Manifest> = serde_json::from_str(&text).ok();
                if existing.as_ref() != Some(&manifest) {
                    return Err(SweepError::OtherSweep(out.to_path_buf()));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
                std::fs::write(&manifest_path, text).map_err(|source| SweepError::Io {
                    path: manifest_path.clone(),
                    source,
                })?;
            }
            Err(source) => {
                return Err(SweepError::Io {
                    path: manifest_path,
                    source,
                });
            }
        }
        Ok(())
    }

    /// Runs every run not finished in `out` (see [`Sweep::prepare`]), `jobs` at a time.
    pub fn run(&self, out: &Path, jobs: usize) -> Result<SweepReport, SweepError> {
        self.prepare(out)?;
        let mut todo = Vec::new();
        let (mut skipped, mut redone) = (0, 0);
        for (sweep_run, experiment) in &self.runs {
            let folder = out.join(&sweep_run.name);
            if finished(&folder, experiment) {
                skipped += 1;
            } else {
                redone += usize::from(folder.exists());
                todo.push((sweep_run, experiment, folder));
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.max(1))
            .build()
            .map_err(|_| SweepError::Threads(jobs))?;
        pool.install(|| {
            todo.par_iter()
                .try_for_each(|(sweep_run, experiment, folder)| {
                    let failed = |source| SweepError::Run {
                        name: sweep_run.name.clone(),
                        source,
                    };
                    create_run_folder(folder, true).map_err(failed)?;
                    run(experiment, folder, &mut ()).map_err(failed)?;
                    Ok::<(), SweepError>(())
                })
        })?;
        Ok(SweepReport {
            runs: self.runs.len(),
            skipped,
            redone,
            ran: todo.len(),
        })
    }
}

/// Whether `folder` holds a finished run of `experiment`: a summary that reads back and
/// the experiment's own resolved configuration.
fn finished(folder: &Path, experiment: &Experiment) -> bool {
    let read = |name: &str| std::fs::read_to_string(folder.join(name)).ok();
    let summary_ok = read("summary.json")
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .is_some_and(|v| v["format"] == "rone-summary/1" && v["best_performance"].is_number());
    let config_ok = read("config.toml").is_some_and(|text| text == experiment.to_toml());
    summary_ok && config_ok && folder.join("best.json").is_file()
}
