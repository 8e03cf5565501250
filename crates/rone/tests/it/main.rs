//! The library's integration tests, one module per subject, in one test binary (one link
//! of the library instead of one per file). `cargo test -p rone --test it lockstep` runs
//! one module.

mod architecture;
mod classic;
mod commands;
mod double_pole;
mod examples;
mod hostile;
mod lanes;
mod lockstep;
mod optimizers;
mod references;
mod run;
mod swarm;
mod sweep;
