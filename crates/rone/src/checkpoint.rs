//! Checkpoints: everything a run needs to continue exactly where it was, written into
//! the run folder as `checkpoint.cbor` at generation boundaries (see [`crate::run`] for
//! when), so that a run killed at any instant and resumed writes, byte for byte, the
//! files of a run never interrupted.
//!
//! What a checkpoint holds ([`Checkpoint`]): the search's whole state (any algorithm,
//! NEAT's population, species and innovation history included), the generations done and
//! the episodes used, the best controller so far with its performance, the last
//! generation's candidates when only the last generation is post-evaluated, and how much
//! of `generations.csv` belongs to it (its length and FNV-1a hash). The random streams
//! need no position: each is derived from the run seed by (purpose, generation)
//! ([`crate::seed`]), and so is the evaluation matrix in force ([`crate::schedule`]).
//! It also holds the resolved experiment it belongs to, less the keys that do not change
//! a run's result (`run.threads`, `run.checkpoint_every`, `run.checkpoint_seconds`), so a
//! resume can say which keys differ.
//!
//! The file: the line `rone-checkpoint/1`, the payload's length and FNV-1a hash (8 bytes
//! each, little-endian), then the payload in CBOR (RFC 8949, readable by any CBOR
//! library; unlike JSON it keeps every f64 exactly, NaN and infinities included). A
//! reader refuses a file of another format version, one whose length or hash do not
//! match (damaged), one whose state does not fit the experiment, and one of another
//! experiment, each with its own message.

use crate::config::{Experiment, PostEvaluation};
use crate::files::{
    CHECKPOINT_LIMIT, FileKind, ReadError, TABLE_LIMIT, WriteError, read_bytes, read_head,
    write_atomically,
};
use crate::search::{AnySearch, Encoding, Genotype};
use crate::seed::{FNV1A_START, fnv1a_extend};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The format tag of this version, the file's first line.
pub const FORMAT: &str = "rone-checkpoint/1";

/// The checkpoint's file name in a run folder.
pub const FILE: &str = "checkpoint.cbor";

/// A checkpoint file, of this format version or another: it starts with its format line.
pub const CHECKPOINT_KIND: FileKind = FileKind::starting_with("a checkpoint", "rone-checkpoint/");

/// The best controller so far.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// Its genotype.
    pub genotype: Genotype,
    /// Its performance (post-evaluation score).
    pub performance: f64,
    /// Its fitness in its generation.
    pub fitness: f64,
    /// The generation it was born in.
    pub generation: u64,
    /// Episodes used when it was found.
    pub evaluations: u64,
}

/// The last generation's candidates and fitness, kept when only the last generation is
/// post-evaluated (`method.post_evaluation = "last-generation"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastGeneration {
    /// The generation.
    pub generation: u64,
    /// Its candidates, the extra one included.
    pub candidates: Vec<Genotype>,
    /// Their fitness.
    pub fitness: Vec<f64>,
}

/// A run's state at a generation boundary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The version of rone that wrote it.
    pub rone: String,
    /// The experiment it belongs to ([`fingerprint`]).
    pub experiment: String,
    /// Generations done: the next one to run.
    pub generation: u64,
    /// Episodes used.
    pub evaluations: u64,
    /// Wall-clock seconds the run had taken.
    pub seconds: f64,
    /// The search.
    pub search: AnySearch,
    /// The best controller so far.
    pub best: Option<Best>,
    /// The last generation, when only it is post-evaluated.
    pub last_generation: Option<LastGeneration>,
    /// The length of `generations.csv` at this checkpoint, in bytes.
    pub csv_bytes: u64,
    /// The FNV-1a hash of those bytes.
    pub csv_hash: u64,
}

/// Why a checkpoint could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CheckpointError {
    /// The file could not be read or written.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The file is not a checkpoint.
    #[error("{path}: not a rone checkpoint (it does not start with the line {FORMAT})")]
    NotCheckpoint {
        /// The file.
        path: PathBuf,
    },
    /// The file is a checkpoint of another format version.
    #[error(
        "{path}: a checkpoint of format {found}, but this rone reads {FORMAT}; resume it with the rone that wrote it"
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// Its format.
        found: String,
    },
    /// The file is damaged.
    #[error("{path}: the checkpoint is damaged ({why}); start the run again")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The checkpoint belongs to another experiment.
    #[error("{path}: a checkpoint of another experiment: {differences}")]
    OtherExperiment {
        /// The file.
        path: PathBuf,
        /// The keys that differ.
        differences: String,
    },
}

/// The experiment as a checkpoint records it: the resolved file without the keys that
/// do not change a run's result.
pub fn fingerprint(experiment: &Experiment) -> String {
    let mut file = experiment.file.clone();
    file.run.threads = 0;
    file.run.checkpoint_every = 0;
    file.run.checkpoint_seconds = 0.0;
    toml::to_string(&file).expect("an experiment always serialises")
}

/// The keys of two experiments' TOML that differ, as "key (a in THEIRS, b here)" (THEIRS
/// being `theirs_name`, as "the checkpoint"), at most three.
pub fn differences(theirs: &str, here: &str, theirs_name: &str) -> String {
    fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, String)>) {
        for (key, value) in table {
            let key = format!("{prefix}{key}");
            match value {
                toml::Value::Table(t) => flatten(&format!("{key}."), t, out),
                v => out.push((key, v.to_string())),
            }
        }
    }
    let keys = |text: &str| {
        let mut out = Vec::new();
        flatten("", &text.parse().unwrap_or_default(), &mut out);
        out
    };
    let (a, b) = (keys(theirs), keys(here));
    let value = |all: &[(String, String)], key: &str| {
        all.iter()
            .find(|(k, _)| k == key)
            .map_or("nothing".to_string(), |(_, v)| v.clone())
    };
    let mut names: Vec<&String> = a.iter().chain(&b).map(|(k, _)| k).collect();
    names.sort();
    names.dedup();
    let differing: Vec<String> = names
        .into_iter()
        .filter(|k| value(&a, k) != value(&b, k))
        .map(|k| {
            format!(
                "{k} ({} in {theirs_name}, {} here)",
                value(&a, k),
                value(&b, k)
            )
        })
        .collect();
    match differing.len() {
        0 => "it was written for a different form of the same settings".into(),
        n if n > 3 => format!(
            "{} and {} more keys differ",
            differing[..3].join(", "),
            n - 3
        ),
        _ => differing.join(", "),
    }
}

impl Checkpoint {
    /// The checkpoint's path in the run folder `dir`.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(FILE)
    }

    /// The file's bytes: the format line, the payload's length and hash, the payload.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut payload = Vec::new();
        ciborium::into_writer(self, &mut payload).expect("a checkpoint always serialises");
        let mut bytes = Vec::with_capacity(FORMAT.len() + 17 + payload.len());
        bytes.extend_from_slice(FORMAT.as_bytes());
        bytes.push(b'\n');
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&fnv1a_extend(FNV1A_START, &payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        bytes
    }

    /// The file's header at the start of `bytes` (at least its first 81 bytes, or all of
    /// a shorter file): where the payload starts, its length and its hash.
    fn header(bytes: &[u8], path: &Path) -> Result<(usize, u64, u64), CheckpointError> {
        let Some(newline) = bytes.iter().take(64).position(|&b| b == b'\n') else {
            return Err(CheckpointError::NotCheckpoint {
                path: path.to_path_buf(),
            });
        };
        let line = String::from_utf8_lossy(&bytes[..newline]);
        if line != FORMAT {
            return Err(match line.strip_prefix("rone-checkpoint/") {
                Some(_) => CheckpointError::Version {
                    path: path.to_path_buf(),
                    found: line.into_owned(),
                },
                None => CheckpointError::NotCheckpoint {
                    path: path.to_path_buf(),
                },
            });
        }
        let start = newline + 17;
        let Some(header) = bytes.get(newline + 1..start) else {
            return Err(CheckpointError::Damaged {
                path: path.to_path_buf(),
                why: format!(
                    "{} bytes after its first line, fewer than its 16-byte header",
                    bytes.len() - newline - 1
                ),
            });
        };
        let word = |i: usize| u64::from_le_bytes(header[i..i + 8].try_into().expect("8 bytes"));
        Ok((start, word(0), word(8)))
    }

    /// The checkpoint in `bytes` (a file's contents; `path` names it in errors), checked
    /// for format, length and hash but not yet against an experiment.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Checkpoint, CheckpointError> {
        let damaged = |why: String| CheckpointError::Damaged {
            path: path.to_path_buf(),
            why,
        };
        let (start, length, hash) = Self::header(bytes, path)?;
        let payload = &bytes[start..];
        if payload.len() as u64 != length {
            return Err(damaged(format!(
                "its header promises {length} bytes of state but {} follow",
                payload.len()
            )));
        }
        if fnv1a_extend(FNV1A_START, payload) != hash {
            return Err(damaged("its state does not match its hash".into()));
        }
        Self::from_payload(payload).map_err(damaged)
    }

    /// The checkpoint in a CBOR `payload`; the reason if it is not one.
    fn from_payload(payload: &[u8]) -> Result<Checkpoint, String> {
        ciborium::from_reader(payload).map_err(|e| format!("its state does not decode: {e}"))
    }

    /// Checks that the checkpoint belongs to `experiment` and that its state fits it (the
    /// search of its algorithm, with the state's dimensions; genotypes of its encoding).
    pub fn check(&self, experiment: &Experiment, path: &Path) -> Result<(), CheckpointError> {
        let here = fingerprint(experiment);
        // The same experiment written by another version of rone (a key it did not
        // write standing at its default) reads back to the same fingerprint.
        let same = self.experiment == here
            || Experiment::load(&self.experiment, "the checkpoint's experiment", &[])
                .is_ok_and(|theirs| fingerprint(&theirs) == here);
        if !same {
            return Err(CheckpointError::OtherExperiment {
                path: path.to_path_buf(),
                differences: differences(&self.experiment, &here, "the checkpoint"),
            });
        }
        self.check_state(experiment)
            .map_err(|why| CheckpointError::Damaged {
                path: path.to_path_buf(),
                why,
            })
    }

    /// The reason the state does not fit `experiment`, if it does not.
    fn check_state(&self, experiment: &Experiment) -> Result<(), String> {
        self.search
            .check_fits(&experiment.search())
            .map_err(|e| e.to_string())?;
        if let (AnySearch::Neat(neat), Encoding::Neat(spec)) = (&self.search, &experiment.encoding)
        {
            neat.check(spec.inputs, spec.outputs)
                .map_err(|e| e.to_string())?;
        }
        let fits = |g: &Genotype| match (&experiment.encoding, g) {
            (Encoding::Network(spec), Genotype::Vector(v)) => v.len() == spec.parameter_count(),
            (Encoding::Neat(spec), Genotype::Neat(genome)) => {
                genome.check(spec.inputs, spec.outputs).is_ok()
            }
            _ => false,
        };
        if let Some(best) = &self.best
            && !fits(&best.genotype)
        {
            return Err("its best controller does not fit the experiment's network".into());
        }
        if let Some(last) = &self.last_generation
            && (last.candidates.len() != last.fitness.len() || !last.candidates.iter().all(fits))
        {
            return Err("its last generation does not fit the experiment".into());
        }
        if self.evaluations > experiment.budget {
            return Err(format!(
                "it has used {} episodes, more than the budget of {}",
                self.evaluations, experiment.budget
            ));
        }
        self.check_counters(experiment)
    }

    /// The reason the counters and the best do not fit together (every generation
    /// costs episodes; a generation's best is post-evaluated, or only the last
    /// generation is), if they do not.
    fn check_counters(&self, experiment: &Experiment) -> Result<(), String> {
        let generations = self.generation;
        if generations > self.evaluations {
            return Err(format!(
                "it counts {generations} generations in {} episodes, but every generation \
                 costs episodes",
                self.evaluations
            ));
        }
        if !(self.seconds.is_finite() && self.seconds >= 0.0) {
            return Err(format!("it has run for {} seconds", self.seconds));
        }
        if self.csv_bytes > TABLE_LIMIT {
            return Err(format!(
                "it counts {} bytes of generations.csv",
                self.csv_bytes
            ));
        }
        let started = generations > 0;
        if !started && self.evaluations > 0 {
            return Err(format!(
                "it counts {} episodes before its first generation",
                self.evaluations
            ));
        }
        match experiment.post_evaluation {
            PostEvaluation::Best => {
                if self.last_generation.is_some() {
                    return Err("it keeps a last generation that this method does not".into());
                }
                match &self.best {
                    None if started => {
                        Err(format!("it has no best after {generations} generations"))
                    }
                    Some(_) if !started => Err("it has a best before any generation".into()),
                    Some(best)
                        if best.generation >= generations
                            || best.evaluations > self.evaluations =>
                    {
                        Err(format!(
                            "its best is of generation {} after {} episodes, after its own \
                             {generations} generations and {} episodes",
                            best.generation, best.evaluations, self.evaluations
                        ))
                    }
                    _ => Ok(()),
                }
            }
            PostEvaluation::LastGeneration => {
                if self.best.is_some() {
                    return Err("it has a best before the last generation is post-evaluated".into());
                }
                match &self.last_generation {
                    None if started => Err(format!(
                        "it keeps no last generation after {generations} generations"
                    )),
                    Some(last) if last.generation >= generations => Err(format!(
                        "its last generation is {}, after its own {generations}",
                        last.generation
                    )),
                    _ => Ok(()),
                }
            }
        }
    }

    /// Writes the checkpoint atomically into the run folder `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), CheckpointError> {
        Ok(write_atomically(
            &Self::path(dir),
            &self.to_bytes(),
            &CHECKPOINT_KIND,
        )?)
    }

    /// The checkpoint of the run folder `dir`, checked against `experiment`; none if the
    /// folder has none.
    pub fn read(dir: &Path, experiment: &Experiment) -> Result<Option<Self>, CheckpointError> {
        let path = Self::path(dir);
        if !path.exists() {
            return Ok(None);
        }
        // The header first: a file that is not a whole checkpoint is refused before the
        // rest of it is read.
        let (prefix, size) = read_head(&path, "a checkpoint", 81)?;
        let (start, length, _) = Self::header(&prefix, &path)?;
        if size != start as u64 + length {
            return Err(CheckpointError::Damaged {
                path,
                why: format!(
                    "its header promises {length} bytes of state but {} follow",
                    size.saturating_sub(start as u64)
                ),
            });
        }
        let bytes = read_bytes(&path, "a checkpoint", CHECKPOINT_LIMIT)?;
        let checkpoint = Self::from_bytes(&bytes, &path)?;
        checkpoint.check(experiment, &path)?;
        Ok(Some(checkpoint))
    }
}
