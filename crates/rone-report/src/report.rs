//! `rone report DIR`: the table of a sweep folder. One row per cell (its settings), with
//! the number of finished runs and the mean, median and IQR of their best performance
//! and of their test score; then pairs of cells compared by a two-sided Mann-Whitney U
//! test on the best performance, Bonferroni-corrected for the number of pairs compared:
//! every pair, or with `--compare KEY` the cells that differ in KEY alone. Written as
//! `report.md` (for people), `report.json` (every number, for tools) and the figures as
//! SVG and PNG: `performance` (the box plot of each cell's best performance),
//! `best-so-far` (each cell's best performance so far against the episodes used: the
//! mean over its runs, the band between their quartiles, at 50 points) and `best-found`
//! (the paper's Figure 8: the fraction of each cell's runs whose best controller was
//! found in each tenth of the run, by episodes).
//!
//! A folder made by `rone reproduce` (its `study.json` names the study) also gets the
//! measured table in the paper's layout, each cell's mean beside the paper's; its cells
//! are named as the paper names them, its box plot grouped by the table's columns with
//! one colour per method, and the differences the paper states are checked against the
//! measured tests.
//!
//! A run counts only if its `summary.json` reads back as a finished run's summary with
//! the seed the manifest gives it, and its `generations.csv` ends with the generation
//! the summary counts last; every other run is listed as missing, never mixed into the
//! statistics.

use crate::figures::{
    BoxCategory, Curve, FigureError, band_plot, box_plot, grouped_bars, write_figure,
};
use crate::reproduce::{NetworkSetUp, PaperEntry, PaperTable, Study, TABLE3_INFERNO, Table3};
use crate::stats::{CellSummary, Comparison, StatsError, pairwise};
use rone::files::{
    FileKind, RESULT_LIMIT, ReadError, WriteError, check_writable, read_text, write_atomically,
};
use rone::run::GenerationRecord;
use rone::sweep::{Manifest, SweepError, check_records, lock_sweep_folder};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The significance level of the tests.
pub const ALPHA: f64 = 0.05;

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// The cell, from 0.
    pub cell: usize,
    /// Its name in the comparisons: the paper's for a study's cell, else its settings.
    pub label: String,
    /// Its shorter name in figures: the paper's, else its settings' values.
    #[serde(skip)]
    pub figure_label: String,
    /// Its place in a grouped box plot, (category, series): a study's column and
    /// method (none: a category of its own).
    #[serde(skip)]
    pub figure_group: Option<(String, String)>,
    /// Its settings.
    pub settings: Vec<String>,
    /// The best performance of its finished runs.
    pub performance: Option<CellSummary>,
    /// The test score of its finished runs that have one.
    pub test: Option<CellSummary>,
    /// Runs of the cell not finished (their folder names).
    pub missing: Vec<String>,
    /// The fraction of its finished runs whose best controller was found in each tenth
    /// of the run (by episodes used; empty without finished runs).
    pub best_found: Vec<f64>,
}

/// A sweep's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// `rone-report/1`.
    pub format: &'static str,
    /// The rows, by cell.
    pub rows: Vec<Row>,
    /// The pairwise tests on the best performance, cells with at least one finished run.
    pub comparisons: Vec<Comparison>,
    /// The key the comparisons are across (none: every pair of cells).
    pub compared_across: Option<String>,
    /// The significance level.
    pub alpha: f64,
    /// For a study of the paper: its table beside the measured one.
    pub paper: Option<BesideThePaper>,
    /// For the car study: Table 3 in the same conditions (`table3.json`), if measured.
    pub table3: Option<Table3>,
    /// The best performances of the cells with finished runs, as the box plot groups
    /// them.
    #[serde(skip)]
    pub performances: Vec<BoxCategory>,
    /// Each cell's best-so-far curve.
    #[serde(skip)]
    pub curves: Vec<Curve>,
}

/// A run's best performance so far, (episodes used, best performance) per generation,
/// from its `generations.csv` (rows without a performance skipped; none if unreadable).
fn best_so_far(folder: &Path) -> Vec<(f64, f64)> {
    GenerationRecord::read_csv(&folder.join("generations.csv"))
        .unwrap_or_default()
        .iter()
        .filter_map(|g| Some((g.evaluations as f64, g.best_performance?)))
        .collect()
}

/// The mean and quartile band of `runs` (each a best-so-far series) at 50 points up to
/// the most episodes any run used; a point counts the runs that have a value there.
fn curve(label: String, runs: &[Vec<(f64, f64)>]) -> Option<Curve> {
    let end = runs
        .iter()
        .filter_map(|r| r.last())
        .map(|p| p.0)
        .fold(0.0, f64::max);
    let points: Vec<(f64, f64, f64, f64)> = (1..=50)
        .filter_map(|k| {
            let x = end * f64::from(k) / 50.0;
            let values: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.iter().take_while(|p| p.0 <= x).last().map(|p| p.1))
                .collect();
            (!values.is_empty()).then(|| {
                let s = CellSummary::of(&values);
                (x, s.mean, s.q1, s.q3)
            })
        })
        .collect();
    (!points.is_empty()).then_some((label, points))
}

/// One cell of the paper's table with its measured counterpart.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperCell {
    /// The method's label.
    pub method: &'static str,
    /// The column's value.
    pub column: &'static str,
    /// The paper's mean performance (none where it gives only a figure).
    pub paper: Option<f64>,
    /// The measured best performance (none if no run of the cell finished).
    pub measured: Option<CellSummary>,
}

/// A difference the paper states, checked against the measured one.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClaimCheck {
    /// One method.
    pub a: &'static str,
    /// The other.
    pub b: &'static str,
    /// The method the paper found better, or none if it found no difference.
    pub paper_better: Option<&'static str>,
    /// The measured comparison (none if either cell has no finished run or the pair was
    /// not compared).
    pub measured: Option<Comparison>,
    /// The method measured better: significant, with the higher median.
    pub measured_better: Option<String>,
    /// Whether the measured finding is the paper's (none if not compared).
    pub agrees: Option<bool>,
}

/// A study's measured table in the paper's layout.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BesideThePaper {
    /// The study.
    pub study: Study,
    /// What the columns are.
    pub column_title: &'static str,
    /// The column values.
    pub columns: Vec<&'static str>,
    /// The cells, row by row.
    pub cells: Vec<PaperCell>,
    /// The paper's stated differences, checked.
    pub claims: Vec<ClaimCheck>,
}

/// The JSON document `T` in the file `name` of `dir`, if the file is there; an error
/// naming the file and what is wrong if it is there but is not one.
fn optional_json<T: serde::de::DeserializeOwned>(
    dir: &Path,
    name: &str,
    kind: &'static str,
) -> Result<Option<T>, ReportError> {
    let path = dir.join(name);
    if !path.exists() {
        return Ok(None);
    }
    let text = read_text(&path, kind, RESULT_LIMIT)?;
    serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(&text))
        .map(Some)
        .map_err(|e| ReportError::Malformed {
            path,
            message: describe_json_error(e),
        })
}

/// A JSON error as "in `key`: what was wrong".
fn describe_json_error(e: serde_path_to_error::Error<serde_json::Error>) -> String {
    let path = e.path().to_string();
    if path == "." {
        e.into_inner().to_string()
    } else {
        format!("in `{path}`: {}", e.into_inner())
    }
}

/// What `study.json` holds.
#[derive(Deserialize)]
pub(crate) struct StudyFile {
    /// The study.
    pub(crate) study: Study,
    /// Its set-up; a `study.json` without one was written when every study ran rone's
    /// network.
    #[serde(default = "rones_network")]
    pub(crate) network: NetworkSetUp,
}

/// The set-up of a study folder that records none.
fn rones_network() -> NetworkSetUp {
    NetworkSetUp::Rone
}

/// A folder's `study.json`, if it has one.
pub(crate) fn study_file(dir: &Path) -> Result<Option<StudyFile>, ReportError> {
    optional_json(dir, "study.json", "a study description")
}

/// The study a folder was made for, from its `study.json`.
fn study_of(dir: &Path) -> Result<Option<Study>, ReportError> {
    Ok(study_file(dir)?.map(|s| s.study))
}

/// The paper's entry for a cell with `settings`, if it is one of `table`'s.
fn entry_of<'t>(table: &'t PaperTable, settings: &[String]) -> Option<&'t PaperEntry> {
    table
        .rows
        .iter()
        .flat_map(|(_, entries)| entries)
        .find(|e| e.settings.iter().all(|s| settings.contains(s)))
}

impl BesideThePaper {
    /// `table`'s cells matched with `rows` by their settings, and its claims with
    /// `comparisons` by the cells' labels.
    fn new(table: PaperTable, rows: &[Row], comparisons: &[Comparison]) -> Self {
        let mut cells = Vec::new();
        for (method, entries) in &table.rows {
            for entry in entries {
                let measured = rows
                    .iter()
                    .find(|r| entry.settings.iter().all(|s| r.settings.contains(s)))
                    .and_then(|r| r.performance.clone());
                cells.push(PaperCell {
                    method,
                    column: entry.column,
                    paper: entry.paper,
                    measured,
                });
            }
        }
        let median = |name: &str| {
            rows.iter()
                .find(|r| r.label == name)
                .and_then(|r| r.performance.as_ref())
                .map(|p| p.median)
        };
        let claims = table
            .claims
            .iter()
            .map(|claim| {
                let measured = comparisons
                    .iter()
                    .find(|c| {
                        (c.a == claim.a && c.b == claim.b) || (c.a == claim.b && c.b == claim.a)
                    })
                    .cloned();
                let measured_better = measured.as_ref().filter(|c| c.significant).map(|c| {
                    if median(&c.a) >= median(&c.b) {
                        c.a.clone()
                    } else {
                        c.b.clone()
                    }
                });
                ClaimCheck {
                    a: claim.a,
                    b: claim.b,
                    paper_better: claim.better,
                    agrees: measured
                        .is_some()
                        .then(|| measured_better.as_deref() == claim.better),
                    measured,
                    measured_better,
                }
            })
            .collect();
        BesideThePaper {
            study: table.study,
            column_title: table.column_title,
            columns: table.columns,
            cells,
            claims,
        }
    }
}

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The folder is not a sweep's.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A statistic could not be computed.
    #[error(transparent)]
    Stats(#[from] StatsError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The key to compare across is not a setting of the cells.
    #[error("--compare {key}: no two cells differ in {key} alone (the cells set: {keys})")]
    Compare {
        /// The key asked for.
        key: String,
        /// The keys the cells set.
        keys: String,
    },
    /// A file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A file of the folder is not what it should be.
    #[error("{path}: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A report file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// The first words of every `report.md`.
const MARKDOWN_MARK: &str =
    "# Sweep report\n\nBest performance (each run's best post-evaluated score)";

/// A `report.md` rone wrote.
const MARKDOWN_KIND: FileKind = FileKind::starting_with("a sweep report", MARKDOWN_MARK);

/// A `report.json` rone wrote.
const JSON_KIND: FileKind =
    FileKind::starting_with("a sweep report", "{\n  \"format\": \"rone-report/");

/// What a finished run's summary says.
struct Finished {
    performance: f64,
    test: Option<f64>,
    /// The tenth of the run (0…9, by episodes) in which its best controller was found.
    tenth: usize,
}

/// A finished run's result, if its summary is whole and its seed the expected one.
fn finished_run(folder: &Path, seed: u64) -> Option<Finished> {
    let text = read_text(&folder.join("summary.json"), "a summary", RESULT_LIMIT).ok()?;
    let summary: serde_json::Value = serde_json::from_str(&text).ok()?;
    let whole = summary["format"] == "rone-summary/1" && summary["seed"] == seed;
    let performance = summary["best_performance"]
        .as_f64()
        .filter(|p| p.is_finite())?;
    let found = summary["best_evaluations"].as_f64()?;
    let used = summary["evaluations"].as_f64().filter(|&u| u > 0.0)?;
    // A summary whose generations.csv does not end with its last generation is a
    // damaged run's: missing, not counted.
    check_records(folder).ok()?;
    whole.then(|| Finished {
        performance,
        test: summary["test"]["mean"].as_f64(),
        tenth: ((10.0 * found / used) as usize).min(9),
    })
}

/// A figure's short label of a cell: its settings' values.
fn short_label(settings: &[String]) -> String {
    let values: Vec<&str> = settings
        .iter()
        .map(|s| {
            s.split_once('=')
                .map_or(s.as_str(), |(_, v)| v.trim_matches('"'))
        })
        .collect();
    if values.is_empty() {
        "(base)".into()
    } else {
        values.join(", ")
    }
}

/// The cell label: its settings, or "(base)" for a sweep without a grid.
fn label(settings: &[String]) -> String {
    if settings.is_empty() {
        "(base)".into()
    } else {
        settings.join(", ")
    }
}

/// A number of the paper with 3 decimals, or "–" where it gives none.
fn number(value: Option<f64>) -> String {
    value.map_or("–".into(), |v| format!("{v:.3}"))
}

/// The key of a setting `key=value`.
fn key_of(setting: &str) -> &str {
    setting.split_once('=').map_or(setting, |(k, _)| k)
}

/// Whether two cells' settings differ in `key` and in nothing else.
fn differ_only_in(a: &[String], b: &[String], key: &str) -> bool {
    let others =
        |s: &[String]| -> Vec<String> { s.iter().filter(|s| key_of(s) != key).cloned().collect() };
    a != b && others(a) == others(b)
}

impl Report {
    /// The report of the sweep folder `dir`, comparing every pair of cells, or with
    /// `compare_across = Some(key)` only the cells that differ in `key` alone (Bonferroni
    /// then corrects for those comparisons).
    pub fn of(dir: &Path, compare_across: Option<&str>) -> Result<Self, ReportError> {
        let manifest = Manifest::read(dir)?;
        let paper = study_of(dir)?.map(Study::paper);
        let entry = |settings: &[String]| paper.as_ref().and_then(|t| entry_of(t, settings));
        let mut rows: Vec<Row> = Vec::new();
        let mut samples: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        let mut histories: Vec<Vec<Vec<(f64, f64)>>> = Vec::new();
        let mut tenths: Vec<[usize; 10]> = Vec::new();
        for run in &manifest.runs {
            if rows.last().is_none_or(|r| r.cell != run.cell) {
                rows.push(Row {
                    cell: run.cell,
                    label: entry(&run.settings)
                        .map_or_else(|| label(&run.settings), |e| e.label.clone()),
                    figure_label: entry(&run.settings)
                        .map_or_else(|| short_label(&run.settings), |e| e.label.clone()),
                    figure_group: entry(&run.settings)
                        .filter(|e| !e.group.is_empty())
                        .map(|e| (e.group.clone(), e.method.to_string())),
                    settings: run.settings.clone(),
                    performance: None,
                    test: None,
                    missing: Vec::new(),
                    best_found: Vec::new(),
                });
                samples.push((Vec::new(), Vec::new()));
                histories.push(Vec::new());
                tenths.push([0; 10]);
            }
            let (row, (performance, test)) = (
                rows.last_mut().expect("pushed"),
                samples.last_mut().expect("pushed"),
            );
            match finished_run(&dir.join(&run.name), run.seed) {
                Some(finished) => {
                    performance.push(finished.performance);
                    test.extend(finished.test);
                    tenths.last_mut().expect("pushed")[finished.tenth] += 1;
                    let history = best_so_far(&dir.join(&run.name));
                    histories.last_mut().expect("pushed").push(history);
                }
                None => row.missing.push(run.name.clone()),
            }
        }
        let summary = |values: &[f64]| (!values.is_empty()).then(|| CellSummary::of(values));
        for ((row, (performance, test)), counts) in rows.iter_mut().zip(&samples).zip(&tenths) {
            row.performance = summary(performance);
            row.test = summary(test);
            if !performance.is_empty() {
                let n = performance.len() as f64;
                row.best_found = counts.iter().map(|&c| c as f64 / n).collect();
            }
        }
        // The cells with finished runs and their performances.
        let finished: Vec<(&Row, &Vec<f64>)> = rows
            .iter()
            .zip(&samples)
            .filter(|(_, (p, _))| !p.is_empty())
            .map(|(row, (p, _))| (row, p))
            .collect();
        let groups: Vec<(String, Vec<f64>)> = finished
            .iter()
            .map(|(row, p)| (row.label.clone(), p.to_vec()))
            .collect();
        let comparisons = match compare_across {
            None => pairwise(&groups, |_, _| true, ALPHA)?,
            Some(key) => {
                let settings = |i: usize| &finished[i].0.settings;
                let compared = |i, j| differ_only_in(settings(i), settings(j), key);
                let any_pair = (0..rows.len()).any(|i| {
                    (i + 1..rows.len())
                        .any(|j| differ_only_in(&rows[i].settings, &rows[j].settings, key))
                });
                if !any_pair {
                    let mut keys: Vec<&str> = rows
                        .iter()
                        .flat_map(|r| r.settings.iter().map(|s| key_of(s)))
                        .collect();
                    keys.sort_unstable();
                    keys.dedup();
                    return Err(ReportError::Compare {
                        key: key.to_string(),
                        keys: keys.join(", "),
                    });
                }
                pairwise(&groups, compared, ALPHA)?
            }
        };
        // The box plot's categories in order of appearance.
        let mut performances: Vec<BoxCategory> = Vec::new();
        for (row, p) in &finished {
            let (category, series) = row
                .figure_group
                .clone()
                .unwrap_or_else(|| (row.figure_label.clone(), String::new()));
            match performances.iter_mut().find(|(c, _)| *c == category) {
                Some((_, boxes)) => boxes.push((series, p.to_vec())),
                None => performances.push((category, vec![(series, p.to_vec())])),
            }
        }
        let curves = rows
            .iter()
            .zip(&histories)
            .filter_map(|(row, runs)| curve(row.figure_label.clone(), runs))
            .collect();
        let paper = paper.map(|table| BesideThePaper::new(table, &rows, &comparisons));
        let table3 = optional_json(dir, "table3.json", "a Table 3")?;
        Ok(Report {
            format: "rone-report/1",
            comparisons,
            compared_across: compare_across.map(str::to_string),
            rows,
            alpha: ALPHA,
            paper,
            table3,
            performances,
            curves,
        })
    }

    /// `report.md`.
    pub fn markdown(&self) -> String {
        let mut md = String::from(MARKDOWN_MARK);
        md.push_str(
            " and test score (the chosen controller on fresh conditions), over the finished \
             runs of each cell.\n\n",
        );
        md.push_str("| cell | settings | runs | performance mean | median | IQR | test mean | median | IQR |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|\n");
        let cells = |s: &Option<CellSummary>| match s {
            Some(s) => format!("{:.4} | {:.4} | {:.4}", s.mean, s.median, s.iqr),
            None => "– | – | –".into(),
        };
        for row in &self.rows {
            let runs = row.performance.as_ref().map_or(0, |p| p.n);
            let cell = if row.label == label(&row.settings) {
                row.cell.to_string()
            } else {
                format!("{} ({})", row.cell, row.label)
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} |",
                cell,
                label(&row.settings),
                runs,
                cells(&row.performance),
                cells(&row.test)
            );
        }
        if let Some(paper) = &self.paper {
            let _ = writeln!(
                md,
                "\n## Beside the paper ({})\n\nMean best performance, measured (runs) / the \
                 paper's, by method and {}.\n",
                paper.study.title(),
                paper.column_title
            );
            let _ = writeln!(md, "| method | {} |", paper.columns.join(" | "));
            let _ = writeln!(md, "|---|{}", "---|".repeat(paper.columns.len()));
            for row in paper.cells.chunks(paper.columns.len()) {
                let cells: Vec<String> = row
                    .iter()
                    .map(|c| match &c.measured {
                        Some(m) => format!("{:.3} ({}) / {}", m.mean, m.n, number(c.paper)),
                        None => format!("– / {}", number(c.paper)),
                    })
                    .collect();
                let _ = writeln!(md, "| {} | {} |", row[0].method, cells.join(" | "));
            }
        }
        if let Some(paper) = self.paper.as_ref().filter(|p| !p.claims.is_empty()) {
            let _ = writeln!(
                md,
                "\n## The paper's findings ({})\n\nThe pairs whose difference the paper \
                 states (Mann-Whitney U, Bonferroni, p < 0.05), and what the measured runs \
                 show (the better of a pair: significant, with the higher median).\n\n\
                 | a | b | the paper | corrected p | measured | agrees |\n|---|---|---|---|---|---|",
                paper.study.title()
            );
            let finding = |better: Option<&str>| match better {
                Some(method) => format!("{method} better"),
                None => "no difference".to_string(),
            };
            for claim in &paper.claims {
                let measured = match (&claim.measured, claim.agrees) {
                    (Some(c), Some(agrees)) => format!(
                        "{:.4} | {} | {}",
                        c.p_bonferroni,
                        finding(claim.measured_better.as_deref()),
                        if agrees { "yes" } else { "no" }
                    ),
                    _ => "– | not compared | –".into(),
                };
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} |",
                    claim.a,
                    claim.b,
                    finding(claim.paper_better),
                    measured
                );
            }
        }
        if let (Some(t), Some(paper)) = (&self.table3, &self.paper) {
            let _ = writeln!(
                md,
                "\n## Table 3 in the same conditions\n\nEach method's best controller (its \
                 run with the best performance) and Inferno, raced from the same {} starts \
                 (those of `rone eval --seed {}`): mean fitness, beside the paper's.\n\n\
                 | driver | the paper | measured, same starts | its run's performance | run |\n\
                 |---|---|---|---|---|",
                t.episodes, t.seed
            );
            for cell in &paper.cells {
                let _ = match t.rows.iter().find(|r| r.method == cell.method) {
                    Some(r) => writeln!(
                        md,
                        "| {} | {} | {:.3} | {:.3} | {} |",
                        r.method,
                        number(cell.paper),
                        r.retest,
                        r.performance,
                        r.run
                    ),
                    None => writeln!(
                        md,
                        "| {} | {} | – | – | – |",
                        cell.method,
                        number(cell.paper)
                    ),
                };
            }
            let _ = writeln!(
                md,
                "| Inferno | {TABLE3_INFERNO:.3} | {:.3} | – | – |",
                t.inferno
            );
        }
        let missing: Vec<&String> = self.rows.iter().flat_map(|r| &r.missing).collect();
        if !missing.is_empty() {
            let names: Vec<&str> = missing.iter().map(|s| s.as_str()).collect();
            let _ = writeln!(
                md,
                "\n**{} runs not finished, left out of every statistic:** {}",
                missing.len(),
                names.join(", ")
            );
        }
        let _ = writeln!(
            md,
            "\n## Pairwise comparisons of the best performance\n\nTwo-sided Mann-Whitney U \
             tests{}; p corrected by Bonferroni for {} comparisons; significant when the \
             corrected p < {}.\n",
            self.compared_across
                .as_ref()
                .map_or(String::new(), |k| format!(
                    " between the cells that differ in `{k}` alone"
                )),
            self.comparisons.len(),
            self.alpha
        );
        md.push_str("| a | b | U | p | corrected p | significant |\n|---|---|---|---|---|---|\n");
        for c in &self.comparisons {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.4} | {:.4} | {} |",
                c.a,
                c.b,
                c.u,
                c.p,
                c.p_bonferroni,
                if c.significant { "yes" } else { "no" }
            );
        }
        md
    }

    /// Writes `report.md`, `report.json` and the figures into `dir`, under the sweep
    /// folder's lock; each replaces only a file of its name that rone wrote (a
    /// `report.md` of the user's, or a link of that name, is refused and left as it is).
    pub fn write(&self, dir: &Path) -> Result<(), ReportError> {
        let _lock = lock_sweep_folder(dir)?;
        let markdown = self.markdown();
        let json = serde_json::to_string_pretty(self).expect("a report serialises");
        // Every file is checked before the first is written.
        check_writable(&dir.join("report.md"), &MARKDOWN_KIND)?;
        check_writable(&dir.join("report.json"), &JSON_KIND)?;
        write_atomically(&dir.join("report.md"), markdown.as_bytes(), &MARKDOWN_KIND)?;
        write_atomically(&dir.join("report.json"), json.as_bytes(), &JSON_KIND)?;
        let figure = |name: &str, svg: String| -> Result<(), ReportError> {
            write_figure(dir, name, &svg)?;
            Ok(())
        };
        if !self.performances.is_empty() {
            let boxes: usize = self.performances.iter().map(|(_, b)| b.len()).sum();
            let width = (40 * boxes as u32 + 50 * self.performances.len() as u32 + 100).max(800);
            let svg = box_plot(
                &self.performances,
                "Best performance of each cell's runs",
                "best performance",
                (width, 500),
            )?;
            figure("performance", svg)?;
        }
        if !self.curves.is_empty() {
            let svg = band_plot(
                &self.curves,
                "Best performance so far (mean over runs, quartile band)",
                ("episodes", "best performance"),
                (1000, 600),
            )?;
            figure("best-so-far", svg)?;
        }
        let found: Vec<(String, Vec<f64>)> = self
            .rows
            .iter()
            .filter(|r| !r.best_found.is_empty())
            .map(|r| (r.figure_label.clone(), r.best_found.clone()))
            .collect();
        if !found.is_empty() {
            let tenths: Vec<String> = (1..=10).map(|t| format!("{t}/10")).collect();
            let svg = grouped_bars(
                &found,
                &tenths,
                "When the best controller was found",
                ("tenth of the run (episodes)", "fraction of runs"),
                (1000, 500),
            )?;
            figure("best-found", svg)?;
        }
        Ok(())
    }
}
