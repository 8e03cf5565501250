//! rone: robust neuroevolution.
//!
//! Evolves neural-network controllers that keep working, immediately, when the
//! conditions they meet change, with the method of P. Pagliuca and S. Nolfi, "Robust
//! optimization through neuroevolution", PLoS ONE 14(3): e0213193 (2019): each candidate
//! is evaluated on a few sampled conditions shared by its whole generation, the
//! conditions change across generations with frequency F, and each generation's best is
//! post-evaluated on a fixed independent set to pick the run's result.
//!
//! The parts, from the bottom up (the layers are a test, `tests/it/architecture.rs`, and
//! a chapter of the guide, `docs/architecture.md`): [`seed`] (named random streams),
//! [`validate`] (the vocabulary of invalid values), [`keys`] (an algorithm's keys,
//! declared once), [`files`] (bounded reads, atomic writes that replace only what rone
//! wrote, folder locks), [`aggregation`] (episode scores into fitness),
//! [`variation`] (condition spaces and matrices), [`schedule`] (which conditions each
//! generation uses, the budget), [`lanes`] (SIMD lanes chosen at run time), [`net`]
//! (controllers), [`optim`] (ask/tell optimizers), [`neat`] (NEAT's genomes, networks
//! and population), [`registry`] (the one list of vector algorithms), [`search`] (genotypes, their encodings, the vector optimizers and
//! NEAT behind one interface), [`body`] (a controller's network or genome, as a file
//! holds it), [`problems`], [`eval`] (serial and threaded evaluation); above them
//! [`config`] (the experiment file), [`controller`] (the saved controller format),
//! [`checkpoint`], [`run_folder`] (a run's files, their marks and its lock), [`run`]
//! (the run loop), [`sweep`], [`functions`] (test functions
//! and their benchmark) and [`classic`] (the classic protocol: runs until solved on the
//! double poles and XOR).

pub mod aggregation;
pub mod body;
pub mod checkpoint;
pub mod classic;
pub mod config;
pub mod controller;
pub mod eval;
pub mod files;
pub mod functions;
pub mod keys;
pub mod lanes;
pub mod neat;
pub mod net;
pub mod optim;
pub mod problems;
pub mod registry;
pub mod run;
pub mod run_folder;
pub mod schedule;
pub mod search;
pub mod seed;
pub mod sweep;
pub mod validate;
pub mod variation;
