//! rone over the ranks of an MPI job: one run's episodes spread over every rank, or a
//! sweep's runs, with the same bits as on one machine.
//!
//! **A run** (`mpirun -np N rone run …`): rank 0 runs the run loop and writes the
//! outputs, through a [`Cluster`], the [`Episodes`](rone::eval::Episodes) of the whole
//! job. Each generation it sends the genotypes and conditions to every rank once
//! ([`wire::Order::Job`]); the matrix is cut into the blocks the threaded evaluator would
//! cut for as many threads as the job has ([`rone::eval::block_size`]), and the blocks
//! are handed out one at a time as ranks finish them (each rank holds one more than it
//! has threads, so it never waits for work), rank 0's own threads taking their share;
//! only scores come back. An episode's score depends on its genome and condition alone,
//! so the outputs are the bits of a run on one thread. Other ranks [`serve`].
//!
//! **A sweep** (`mpirun -np N rone sweep …`): rank 0 prepares the folder and hands the
//! runs not yet finished to the ranks one at a time ([`sweep`]), each rank running
//! `--jobs` at a time on its own threads; what is finished is skipped and what was
//! interrupted resumed, as on one machine.
//!
//! **Faults.** A rank at work says it is alive every [`wire::HEARTBEAT`]; one that owes
//! rank 0 work and says nothing for the silence limit ends the run with
//! [`EvaluationError::Lost`](rone::eval::EvaluationError::Lost), naming it; so does a
//! stop signal mid-generation (under `mpirun`, usually because a rank died and mpirun is
//! ending the job). The run then writes a checkpoint of its state before the generation
//! and says how to resume, on any number of ranks. No score is ever made up.
//!
//! The protocol runs over any [`Transport`]: MPI (the `mpi` feature, through rsmpi), or
//! in-process channels ([`transport::Local`]) for the tests, which need no MPI.

mod cluster;
pub mod sweep;
pub mod transport;
pub mod wire;

pub use cluster::{Cluster, MpiError, Traffic, quit_all, serve};
pub use transport::Transport;
