//! The report crate's integration tests, one module per subject, in one test binary.

mod commands;
mod report;
