//! The messages of the protocol, as CBOR (ciborium): floats keep their bits.

use rone::search::Genotype;
use rone::sweep::RunOutcome;
use rone::variation::Conditions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What rank 0 tells another rank.
#[derive(Debug, Serialize, Deserialize)]
pub enum Order {
    /// Get ready to run the episodes of one run: its experiment, as `config.toml` holds
    /// it. Answered by [`Report::Ready`] or [`Report::Refused`].
    Run {
        /// The experiment's TOML.
        experiment: String,
    },
    /// The genomes and conditions of a matrix of episodes, split into blocks of
    /// `block_size` episodes of one genome each, numbered row by row.
    Job {
        /// The job's number, in the run.
        job: u64,
        /// The genomes, one row each.
        population: Vec<WireGenotype>,
        /// The conditions, one column each.
        conditions: Matrix,
        /// Episodes per block.
        block_size: usize,
    },
    /// Blocks of the current job to score, each answered by [`Report::Scores`] or
    /// [`Report::Failed`].
    Blocks {
        /// The job.
        job: u64,
        /// The blocks' numbers.
        blocks: Vec<usize>,
    },
    /// Get ready to run runs of a sweep, `jobs` at a time, answered by
    /// [`Report::Ready`].
    Sweep {
        /// The sweep's prepared folder.
        out: PathBuf,
        /// Runs at a time on each rank.
        jobs: usize,
    },
    /// Run (or resume) a run of the sweep, answered by [`Report::RunDone`].
    SweepRun {
        /// The run's index in the sweep.
        index: usize,
        /// Its folder's name in the sweep's folder.
        name: String,
        /// Its experiment's TOML.
        experiment: String,
    },
    /// End: no more work.
    Quit,
}

/// What a rank tells rank 0.
#[derive(Debug, Serialize, Deserialize)]
pub enum Report {
    /// Ready, with `threads` working.
    Ready {
        /// Blocks (or runs) it works on at once.
        threads: usize,
    },
    /// Cannot do the work it was given.
    Refused {
        /// Why.
        why: String,
    },
    /// The scores of a block, in the order of its conditions.
    Scores {
        /// The job.
        job: u64,
        /// The block.
        block: usize,
        /// One per episode.
        scores: Vec<f64>,
    },
    /// A block's episodes could not be run.
    Failed {
        /// The job.
        job: u64,
        /// The block.
        block: usize,
        /// Why.
        why: String,
    },
    /// A run of a sweep ended: `None` if it finished, else why not.
    RunDone {
        /// The run's index in the sweep.
        index: usize,
        /// Why it did not finish, if it did not.
        error: Option<String>,
        /// Whether it stopped on a signal, with a checkpoint.
        stopped: bool,
        /// How it went, if it did not fail.
        outcome: Option<RunOutcome>,
    },
    /// Still working: sent every [`HEARTBEAT`] while a rank has work, so that rank 0
    /// tells a rank that is busy from one that is gone.
    Alive,
}

/// The conditions of a job: sent with it, or one of the [`KEPT_MATRICES`] used last (a
/// generation's matrix stays for 1/F generations, the post-evaluation's for the run).
#[derive(Debug, Serialize, Deserialize)]
pub enum Matrix {
    /// New: keep it as number `id`.
    New {
        /// Its number.
        id: u64,
        /// The conditions.
        conditions: Vec<Conditions>,
    },
    /// The one kept as number `id`.
    Kept {
        /// Its number.
        id: u64,
    },
}

/// Matrices of conditions each rank keeps, the one used longest ago forgotten first.
pub const KEPT_MATRICES: usize = 4;

/// The [`KEPT_MATRICES`] matrices used last, as rank 0 sends them and the other ranks
/// receive them: both sides keep and forget in the same order.
#[derive(Debug, Default)]
pub struct Matrices {
    kept: std::collections::VecDeque<(u64, std::sync::Arc<Vec<Conditions>>)>,
    next_id: u64,
}

impl Matrices {
    /// How rank 0 sends `conditions`: by number if kept, else as new (and kept).
    pub fn send(&mut self, conditions: &[Conditions]) -> Matrix {
        if let Some(at) = self
            .kept
            .iter()
            .position(|(_, c)| c.as_slice() == conditions)
        {
            let id = self.kept[at].0;
            self.used(at);
            return Matrix::Kept { id };
        }
        let id = self.next_id;
        self.next_id += 1;
        self.keep(id, std::sync::Arc::new(conditions.to_vec()));
        Matrix::New {
            id,
            conditions: conditions.to_vec(),
        }
    }

    /// The conditions `matrix` stands for, or `None` for a number no longer kept.
    pub fn receive(&mut self, matrix: Matrix) -> Option<std::sync::Arc<Vec<Conditions>>> {
        match matrix {
            Matrix::New { id, conditions } => {
                let conditions = std::sync::Arc::new(conditions);
                self.keep(id, std::sync::Arc::clone(&conditions));
                Some(conditions)
            }
            Matrix::Kept { id } => {
                let at = self.kept.iter().position(|(kept, _)| *kept == id)?;
                Some(std::sync::Arc::clone(&self.used(at).1))
            }
        }
    }

    /// Marks the matrix at `at` as used last.
    fn used(&mut self, at: usize) -> &(u64, std::sync::Arc<Vec<Conditions>>) {
        let entry = self.kept.remove(at).expect("a kept matrix");
        self.kept.push_back(entry);
        self.kept.back().expect("just kept")
    }

    /// Keeps a new matrix, forgetting the one used longest ago if it must.
    fn keep(&mut self, id: u64, conditions: std::sync::Arc<Vec<Conditions>>) {
        if self.kept.len() == KEPT_MATRICES {
            self.kept.pop_front();
        }
        self.kept.push_back((id, conditions));
    }
}

/// A genotype on the wire: a parameter vector as its floats' little-endian bytes (the
/// same bits, and far cheaper to write and read than a CBOR float each), a NEAT genome
/// as itself.
#[derive(Debug, Serialize, Deserialize)]
pub enum WireGenotype {
    /// A parameter vector.
    Vector(#[serde(with = "float_bytes")] Vec<f64>),
    /// A NEAT genome.
    Neat(rone::neat::genome::Genome),
}

impl From<&Genotype> for WireGenotype {
    fn from(genotype: &Genotype) -> Self {
        match genotype {
            Genotype::Vector(v) => WireGenotype::Vector(v.clone()),
            Genotype::Neat(g) => WireGenotype::Neat(g.clone()),
        }
    }
}

impl From<WireGenotype> for Genotype {
    fn from(genotype: WireGenotype) -> Self {
        match genotype {
            WireGenotype::Vector(v) => Genotype::Vector(v),
            WireGenotype::Neat(g) => Genotype::Neat(g),
        }
    }
}

/// Floats as one CBOR byte string of their little-endian bytes.
mod float_bytes {
    use serde::de::{Error, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(floats: &[f64], serializer: S) -> Result<S::Ok, S::Error> {
        let bytes: Vec<u8> = floats.iter().flat_map(|x| x.to_le_bytes()).collect();
        serializer.serialize_bytes(&bytes)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<f64>, D::Error> {
        struct Floats;
        impl Visitor<'_> for Floats {
            type Value = Vec<f64>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("the bytes of 64-bit floats")
            }
            fn visit_bytes<E: Error>(self, bytes: &[u8]) -> Result<Vec<f64>, E> {
                if !bytes.len().is_multiple_of(8) {
                    return Err(E::custom(format!(
                        "{} bytes, not a whole number of floats",
                        bytes.len()
                    )));
                }
                Ok(bytes
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
                    .collect())
            }
        }
        deserializer.deserialize_bytes(Floats)
    }
}

/// How often a rank at work says it is alive.
pub const HEARTBEAT: std::time::Duration = std::time::Duration::from_secs(1);

/// The CBOR of a message.
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    let mut bytes = Vec::new();
    ciborium::into_writer(message, &mut bytes).expect("writing into memory cannot fail");
    bytes
}

/// The message in `bytes` from rank `from`, or why it is not one.
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8], from: usize) -> Result<T, DecodeError> {
    ciborium::from_reader(bytes).map_err(|e| DecodeError {
        from,
        why: e.to_string(),
    })
}

/// Bytes from a rank that are not a message of rone's protocol ([`decode`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("rank {from} sent a message that is not rone's protocol ({why})")]
pub struct DecodeError {
    /// The rank that sent them.
    pub from: usize,
    /// What the CBOR decoder said.
    pub why: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(seed: u64) -> Vec<Conditions> {
        vec![Conditions {
            values: vec![0.5],
            episode_seed: seed,
        }]
    }

    #[test]
    fn both_sides_keep_and_forget_the_same_matrices() {
        let (mut rank0, mut rank1) = (Matrices::default(), Matrices::default());
        let post = matrix(0);
        let mut sent = 0;
        // The post-evaluation's matrix, used every generation, is never forgotten while
        // a new generation matrix comes each time (F = 1).
        for generation in 1..=20 {
            for conditions in [matrix(generation), post.clone()] {
                let order = rank0.send(&conditions);
                sent += matches!(order, Matrix::New { .. }) as usize;
                let round_trip = encode(&order);
                let received = rank1.receive(decode(&round_trip, 0).unwrap()).unwrap();
                assert_eq!(*received, conditions);
            }
        }
        assert_eq!(sent, 21);
        // A number no longer kept (generation 1's matrix) is refused, not guessed.
        assert!(rank1.receive(Matrix::Kept { id: 0 }).is_none());
    }

    #[test]
    fn parameter_vectors_travel_as_their_bits() {
        let genotype = Genotype::Vector(vec![0.1, -0.0, f64::MIN_POSITIVE, 1e300, f64::NAN]);
        let bytes = encode(&WireGenotype::from(&genotype));
        let back: Genotype = decode::<WireGenotype>(&bytes, 0).unwrap().into();
        let bits = |g: &Genotype| match g {
            Genotype::Vector(v) => v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            Genotype::Neat(_) => unreachable!(),
        };
        assert_eq!(bits(&back), bits(&genotype));
        assert!(bytes.len() < 5 * 8 + 16, "{} bytes", bytes.len());
        let broken = decode::<WireGenotype>(&bytes[..bytes.len() - 3], 0);
        assert!(broken.is_err());
    }
}
