//! rone-report: what a study's finished runs say, and the commands that end in a
//! picture, a page or a report. It reads result files and drives the library's sweeps,
//! never a run's own loop, so its dependencies (statistics, plotting) stay out of the
//! library.
//!
//! [`stats`]: the summary of a table cell (mean, median, IQR) and the pairwise
//! Mann-Whitney U tests with Bonferroni's correction that the paper reports; [`report`]:
//! a sweep folder's table and tests, as `report.md` and `report.json`; [`reproduce`]: the
//! paper's studies as sweeps, and its tables to compare with, reproduced in one call;
//! [`trace`]: a car's lap in TORCS as a picture; [`replay`]: an episode as an animated
//! page; [`figures`]: the plots, as SVG and PNG.

pub mod figures;
pub mod replay;
pub mod report;
pub mod reproduce;
pub mod stats;
pub mod trace;
