//! The `rone` binary's end-to-end tests, one module per subject, in one test binary;
//! `mpi` only in the build with the `mpi` feature (`cargo test -p rone-cli --features
//! mpi`).

mod cli;
mod common;
#[cfg(feature = "mpi")]
mod mpi;
mod processors;
mod resume;
mod slurm;
