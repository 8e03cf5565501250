//! The TORCS module's integration tests, one module per subject, in one test binary.

mod layout;
mod torcs;
