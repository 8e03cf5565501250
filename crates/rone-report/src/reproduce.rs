//! The paper's studies as presets (`rone reproduce table1|table2|fig6|fig7|fig8`): the
//! sweep of the paper's settings (spec: method.md) at any scale of its budget, and the
//! paper's numbers to set the measured ones beside.
//!
//! - Table 1: the extended double pole, the five methods × F ∈ {0, 0.01, 0.02, 0.04,
//!   0.1, 1}, NEE 20, NVE 500, 32·10⁶ episodes per run, 40 replications.
//! - Table 2: the same with F = 1 and NEE ∈ {1, 10, 20, 50, 100, 200, 500, 1000}.
//! - Figures 6, 7 and 8: one study, each method with its best combination (SSS F 0.1
//!   NEE 20; CMA-ES F 0.04 NEE 20; xNES F 1 NEE 100; sNES F 1 NEE 100; NEAT F 0.02
//!   NEE 20); Figure 6 is its box plot, 7 its best-so-far curves, 8 when each run's best
//!   was found. The three names share one results folder, so the second runs nothing
//!   new. The paper's means for these cells are in its Tables 1 and 2, and its text
//!   states which pairs of methods differ (Mann-Whitney U, Bonferroni, p < 0.05).
//!
//! - Table 3 and Figure 9 (`car`): car racing in TORCS 1.3.7, the five methods with
//!   NEE 3, NVE 25, F 0.05, 10⁶ episodes per run, 20 replications; `rone reproduce car`
//!   then re-tests each method's best controller and Inferno on one set of starts
//!   (`table3.json`), which the report sets beside the paper's Table 3.
//!
//! - Figure 10 (`swarm`): swarm foraging, the five methods with NEE 6, NVE 20, F 0.05,
//!   1.5·10⁶ episodes per run, 30 replications; the paper gives its results only as a
//!   box plot, and states that CMA-ES, xNES and sNES beat SSS and NEAT.
//!
//! `--scale` multiplies the budget and nothing else; the controller is the paper's
//! fully recurrent 3-10-1 network (12-10-2 for the car, 15-10-4 for the swarm), each
//! method with its reference defaults and, by default, the set-up that reproduces its
//! row ([`NetworkSetUp::ByMethod`]: CMA-ES with the paper's units, SSS with its weights
//! in ±1).

use crate::report::{Report, ReportError};
use rone::config::ProblemConfig;
use rone::controller::{ControllerError, ControllerFile};
use rone::eval::{Evaluator, threads_or_cores};
use rone::files::{
    CONFIG_LIMIT, FileKind, RESULT_LIMIT, WriteError, check_writable, create_folder, read_text,
    write_atomically,
};
use rone::problems::EpisodeError;
use rone::problems::car_racing::{CarRacing, CarRacingConfig, Gears};
use rone::sweep::{Manifest, Sweep, SweepError, SweepOptions, SweepReport, lock_sweep_folder};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// A study of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Study {
    /// Table 1: performance by method and frequency F.
    Table1,
    /// Table 2: performance by method and NEE.
    Table2,
    /// Figures 6, 7 and 8: each method with its best combination of F and NEE.
    Figures,
    /// Table 3 and Figure 9: car racing in TORCS, each method's best controller
    /// against Inferno.
    Car,
    /// Figure 10: swarm foraging, the five methods.
    Swarm,
}

/// The methods in the paper's row order: (label, `algorithm.name`).
const METHODS: [(&str, &str); 5] = [
    ("SSS", "sss"),
    ("CMA-ES", "cmaes"),
    ("xNES", "xnes"),
    ("sNES", "snes"),
    ("NEAT", "neat"),
];

/// Table 3: the performance of each method's best car controller (rows in the order of
/// [`METHODS`]).
const TABLE3: [f64; 5] = [4860.633, 5078.018, 5047.128, 4918.661, 4581.371];

/// Table 3's Inferno.
pub const TABLE3_INFERNO: f64 = 4658.589;

/// The paper's car-racing settings (its section 4.2) as the base experiment of the
/// car study; the sweep sets the budget, seed and algorithm.
const CAR_EXPERIMENT: &str =
    "# rone reproduce car: the paper's car-racing settings (its section 4.2).
[problem]
name = \"car-racing\"

[method]
nee = 3
nve = 25
frequency = 0.05
test_episodes = 25
";

/// One measured cell the paper reports: its settings and the paper's mean performance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperEntry {
    /// The method's label.
    pub method: &'static str,
    /// The cell's label in reports: the method and [`PaperEntry::group`].
    pub label: String,
    /// The column's key and value, as in "F 0.1" (empty for a table of one column): the
    /// cells of a group share a category of the box plot.
    pub group: String,
    /// The column's label.
    pub column: &'static str,
    /// The cell's settings, `section.key=value` as a sweep writes them.
    pub settings: Vec<String>,
    /// The paper's mean performance (none where the paper gives only a figure).
    pub paper: Option<f64>,
}

/// A pair of methods the paper compares, and what it found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperClaim {
    /// One method's label.
    pub a: &'static str,
    /// The other's.
    pub b: &'static str,
    /// The method the paper found better (Bonferroni-corrected p < 0.05), or none if it
    /// found no difference.
    pub better: Option<&'static str>,
}

/// A table of the paper: one row per method, one entry per column.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperTable {
    /// The study.
    pub study: Study,
    /// What the columns are.
    pub column_title: &'static str,
    /// The column labels.
    pub columns: Vec<&'static str>,
    /// (method label, its entries by column).
    pub rows: Vec<(&'static str, Vec<PaperEntry>)>,
    /// The pairs of methods whose difference the paper states.
    pub claims: Vec<PaperClaim>,
}

/// Table 1's frequencies and means (rows in the order of [`METHODS`]).
const TABLE1: ([&str; 6], [[f64; 6]; 5]) = (
    ["0.0", "0.01", "0.02", "0.04", "0.1", "1.0"],
    [
        [0.043, 0.269, 0.313, 0.332, 0.335, 0.151],
        [0.364, 0.510, 0.549, 0.571, 0.570, 0.455],
        [0.521, 0.536, 0.554, 0.555, 0.552, 0.567],
        [0.325, 0.376, 0.388, 0.384, 0.442, 0.483],
        [0.174, 0.191, 0.194, 0.174, 0.165, 0.166],
    ],
);

/// Table 2's values of NEE and means.
const TABLE2: ([&str; 8], [[f64; 8]; 5]) = (
    ["1", "10", "20", "50", "100", "200", "500", "1000"],
    [
        [0.099, 0.213, 0.151, 0.123, 0.091, 0.085, 0.082, 0.088],
        [0.125, 0.413, 0.455, 0.477, 0.483, 0.504, 0.441, 0.412],
        [0.087, 0.508, 0.567, 0.605, 0.607, 0.600, 0.558, 0.517],
        [0.139, 0.421, 0.483, 0.500, 0.507, 0.484, 0.475, 0.465],
        [0.068, 0.153, 0.166, 0.150, 0.138, 0.120, 0.083, 0.064],
    ],
);

/// Figure 6's best combinations, (F, NEE) per method, and where the paper's mean for
/// each is: its Table 1 (NEE 20) or Table 2 (F = 1).
const BEST: [(&str, &str); 5] = [
    ("0.1", "20"),
    ("0.04", "20"),
    ("1.0", "100"),
    ("1.0", "100"),
    ("0.02", "20"),
];

/// Figure 6's findings (the paper's section 4.1): CMA-ES and xNES beat the other three
/// and do not differ; sNES beats SSS and NEAT; SSS and NEAT do not differ.
/// Each (a, b, the better of the two or none).
const FIGURE6_CLAIMS: [(&str, &str, Option<&str>); 10] = [
    ("SSS", "CMA-ES", Some("CMA-ES")),
    ("SSS", "xNES", Some("xNES")),
    ("SSS", "sNES", Some("sNES")),
    ("SSS", "NEAT", None),
    ("CMA-ES", "xNES", None),
    ("CMA-ES", "sNES", Some("CMA-ES")),
    ("CMA-ES", "NEAT", Some("CMA-ES")),
    ("xNES", "sNES", Some("xNES")),
    ("xNES", "NEAT", Some("xNES")),
    ("sNES", "NEAT", Some("sNES")),
];

/// Figure 10's findings (the paper's section 4.3): CMA-ES, xNES and sNES beat SSS and
/// NEAT (the paper states no other pair).
const FIGURE10_CLAIMS: [(&str, &str, Option<&str>); 6] = [
    ("SSS", "CMA-ES", Some("CMA-ES")),
    ("SSS", "xNES", Some("xNES")),
    ("SSS", "sNES", Some("sNES")),
    ("CMA-ES", "NEAT", Some("CMA-ES")),
    ("xNES", "NEAT", Some("xNES")),
    ("sNES", "NEAT", Some("sNES")),
];

/// The paper's swarm settings (its section 4.3) as the base experiment of the swarm
/// study; the sweep sets the budget, seed and algorithm.
const SWARM_EXPERIMENT: &str =
    "# rone reproduce swarm: the paper's swarm-foraging settings (its section 4.3).
[problem]
name = \"swarm-foraging\"

[method]
nee = 6
nve = 20
frequency = 0.05
test_episodes = 100
";

/// The settings of a cell: the method, F and NEE.
fn cell(name: &str, frequency: &str, nee: &str) -> Vec<String> {
    vec![
        format!("algorithm.name={name:?}"),
        format!("method.frequency={frequency}"),
        format!("method.nee={nee}"),
    ]
}

/// The paper's mean for method `m` at (F, NEE), from Table 1 or Table 2.
fn paper_mean(m: usize, frequency: &str, nee: &str) -> Option<f64> {
    let in_table1 = TABLE1.0.iter().position(|&f| f == frequency);
    let in_table2 = TABLE2.0.iter().position(|&n| n == nee);
    match (nee, frequency) {
        ("20", _) if in_table1.is_some() => in_table1.map(|c| TABLE1.1[m][c]),
        (_, "1.0") => in_table2.map(|c| TABLE2.1[m][c]),
        _ => None,
    }
}

/// Table 3 in the same conditions, as `rone reproduce car` measures it into
/// `table3.json`: each method's best controller (the run with the best performance) and
/// Inferno, raced from one set of starts (those of `rone eval --seed`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table3 {
    /// The seed of the starts.
    pub seed: u64,
    /// Episodes each.
    pub episodes: usize,
    /// One row per method with a finished run, in the paper's order.
    pub rows: Vec<Table3Row>,
    /// Inferno's mean fitness on the same starts.
    pub inferno: f64,
}

/// One method's best controller in [`Table3`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table3Row {
    /// The method's label.
    pub method: String,
    /// The run it comes from.
    pub run: String,
    /// Its performance in its run (on the run's post-evaluation starts).
    pub performance: f64,
    /// Its mean fitness on the common starts.
    pub retest: f64,
}

impl Study {
    /// Every study by its names on the command line.
    pub const ALL: [(&'static str, Study); 7] = [
        ("table1", Study::Table1),
        ("table2", Study::Table2),
        ("fig6", Study::Figures),
        ("fig7", Study::Figures),
        ("fig8", Study::Figures),
        ("car", Study::Car),
        ("swarm", Study::Swarm),
    ];

    /// The paper's budget per run, in episodes.
    pub fn budget(self) -> f64 {
        match self {
            Study::Car => 1e6,
            Study::Swarm => 1.5e6,
            _ => 32e6,
        }
    }

    /// The paper's replications per cell.
    pub fn replications(self) -> usize {
        match self {
            Study::Car => 20,
            Study::Swarm => 30,
            _ => 40,
        }
    }

    /// The base experiment of the study's sweep, (file name, text), if not the
    /// embedded default.
    pub fn base_experiment(self) -> Option<(&'static str, &'static str)> {
        match self {
            Study::Car => Some(("car.toml", CAR_EXPERIMENT)),
            Study::Swarm => Some(("swarm.toml", SWARM_EXPERIMENT)),
            _ => None,
        }
    }

    /// The paper's numbers for the study (spec: method.md).
    pub fn paper(self) -> PaperTable {
        let entries = |m: usize, name: &str| -> Vec<PaperEntry> {
            let label = METHODS[m].0;
            let entry = |column, frequency, nee| {
                let group = match self {
                    Study::Table1 => format!("F {frequency}"),
                    Study::Table2 => format!("NEE {nee}"),
                    Study::Figures | Study::Car | Study::Swarm => String::new(),
                };
                PaperEntry {
                    method: label,
                    label: format!("{label} {group}").trim_end().to_string(),
                    group,
                    column,
                    settings: cell(name, frequency, nee),
                    paper: paper_mean(m, frequency, nee),
                }
            };
            match self {
                Study::Table1 => TABLE1.0.iter().map(|&f| entry(f, f, "20")).collect(),
                Study::Table2 => TABLE2.0.iter().map(|&n| entry(n, "1.0", n)).collect(),
                Study::Figures => vec![entry("best combination", BEST[m].0, BEST[m].1)],
                Study::Car => vec![PaperEntry {
                    method: label,
                    label: label.to_string(),
                    group: String::new(),
                    column: "best controller",
                    settings: vec![format!("algorithm.name={name:?}")],
                    paper: Some(TABLE3[m]),
                }],
                Study::Swarm => vec![PaperEntry {
                    method: label,
                    label: label.to_string(),
                    group: String::new(),
                    column: "best performance",
                    settings: vec![format!("algorithm.name={name:?}")],
                    paper: None,
                }],
            }
        };
        let (column_title, columns, claims) = match self {
            Study::Table1 => ("F (NEE 20)", TABLE1.0.to_vec(), Vec::new()),
            Study::Table2 => ("NEE (F 1)", TABLE2.0.to_vec(), Vec::new()),
            Study::Figures => (
                "its best combination of F and NEE (Figure 6)",
                vec!["best combination"],
                FIGURE6_CLAIMS
                    .iter()
                    .map(|&(a, b, better)| PaperClaim { a, b, better })
                    .collect(),
            ),
            Study::Car => (
                "the mean of its runs' best performances (the paper's column: its best controller)",
                vec!["best controller"],
                Vec::new(),
            ),
            Study::Swarm => (
                "the mean of its runs' best performances (the paper shows them in Figure 10 only)",
                vec!["best performance"],
                FIGURE10_CLAIMS
                    .iter()
                    .map(|&(a, b, better)| PaperClaim { a, b, better })
                    .collect(),
            ),
        };
        PaperTable {
            study: self,
            column_title,
            columns,
            rows: METHODS
                .iter()
                .enumerate()
                .map(|(m, &(label, name))| (label, entries(m, name)))
                .collect(),
            claims,
        }
    }

    /// The sweep file of the study with the budget scaled by `scale` and `replications`
    /// runs per cell: every cell of the paper's table, row by row.
    pub fn sweep(self, scale: f64, replications: usize, network: NetworkSetUp) -> String {
        let budget = (self.budget() * scale).round() as u64;
        let experiment = self.base_experiment().map_or(String::new(), |(name, _)| {
            format!("experiment = {name:?}\n")
        });
        let with = match network {
            NetworkSetUp::ByMethod => ", each method with the set-up that reproduces its row",
            NetworkSetUp::Rone => ", with rone's network",
            NetworkSetUp::Paper => ", with the paper's network",
        };
        let mut text = format!(
            "# rone reproduce {study}: the paper's {title} at {scale} of its budget{with}.\n\
             {experiment}replications = {replications}\nseed = 1\n\n[set]\n\
             \"method.budget\" = {budget}\n",
            study = self.name(),
            title = self.title(),
        );
        let quoted = |setting: &str| {
            let (key, value) = setting.split_once('=').expect("a setting is key=value");
            format!("\"{key}\" = {value}\n")
        };
        if self.base_experiment().is_none() {
            text.push_str("\"method.nve\" = 500\n");
        }
        for (&(_, name), (_, entries)) in METHODS.iter().zip(self.paper().rows) {
            let set_up = network.settings(self, name);
            for entry in entries {
                text.push_str("\n[[cells]]\n");
                entry
                    .settings
                    .iter()
                    .chain(&set_up)
                    .for_each(|s| text.push_str(&quoted(s)));
            }
        }
        text
    }

    /// The method label of `algorithm.name` `name`.
    pub fn method_label(name: &str) -> Option<&'static str> {
        METHODS
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(label, _)| *label)
    }

    /// The study's name: `table1`, `table2`, `figures`, `car` or `swarm`.
    pub fn name(self) -> &'static str {
        match self {
            Study::Table1 => "table1",
            Study::Table2 => "table2",
            Study::Figures => "figures",
            Study::Car => "car",
            Study::Swarm => "swarm",
        }
    }

    /// What the study is in the paper.
    pub fn title(self) -> &'static str {
        match self {
            Study::Table1 => "Table 1",
            Study::Table2 => "Table 2",
            Study::Figures => "Figures 6, 7 and 8",
            Study::Car => "Table 3 and Figure 9",
            Study::Swarm => "Figure 10",
        }
    }
}

impl std::str::FromStr for Study {
    type Err = rone::config::UnknownName;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        rone::config::from_name("study", &Study::ALL, name)
    }
}

/// The set-up of a study's methods other than NEAT, which evolves networks of its own
/// (`rone reproduce --network`). Measured at the paper's budget on the double pole in
/// docs/networks.md.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetworkSetUp {
    /// Each method with the set-up that reproduces its row of the paper: CMA-ES with the
    /// paper's network, SSS with rone's and its weights in ±1 (`algorithm.weight_range`),
    /// xNES and sNES with rone's.
    #[default]
    ByMethod,
    /// rone's default network for every method: tanh units, a bias per neuron, the
    /// outputs as actions; SSS's weights in the paper's ±8.
    Rone,
    /// The paper's network for every method: logistic units, a bias input (0.5, as in the
    /// lab's double pole; 1.0 for the swarm, as in its robot simulator) and the actions
    /// centred on ½ (`examples/<problem>-paper-network.toml`); SSS's weights in ±8.
    Paper,
}

impl NetworkSetUp {
    /// Every set-up by name.
    pub const ALL: [(&'static str, NetworkSetUp); 3] = [
        ("by-method", NetworkSetUp::ByMethod),
        ("rone", NetworkSetUp::Rone),
        ("paper", NetworkSetUp::Paper),
    ];

    /// The settings of this set-up for the method `name` (its `algorithm.name`) in
    /// `study`, as `key=value`; none for NEAT.
    pub fn settings(self, study: Study, name: &str) -> Vec<String> {
        let papers_network = || {
            let bias = if study == Study::Swarm { "1.0" } else { "0.5" };
            vec![
                "controller.activation=\"logistic\"".into(),
                "controller.output_activation=\"logistic\"".into(),
                format!("controller.bias_input={bias}"),
                "controller.action=\"centred\"".into(),
            ]
        };
        match (self, name) {
            (_, "neat") | (NetworkSetUp::Rone, _) => Vec::new(),
            (NetworkSetUp::Paper, _) | (NetworkSetUp::ByMethod, "cmaes") => papers_network(),
            (NetworkSetUp::ByMethod, "sss") => vec!["algorithm.weight_range=1.0".into()],
            (NetworkSetUp::ByMethod, _) => Vec::new(),
        }
    }

    /// The set-up's name, as `--network` takes it.
    pub fn name(self) -> &'static str {
        NetworkSetUp::ALL
            .iter()
            .find(|(_, set_up)| *set_up == self)
            .map(|(name, _)| *name)
            .expect("every set-up is named")
    }

    /// What the default results folder's name holds after the study's name.
    fn folder_suffix(self) -> &'static str {
        match self {
            NetworkSetUp::ByMethod => "",
            NetworkSetUp::Rone => "-rone-network",
            NetworkSetUp::Paper => "-paper-network",
        }
    }
}

impl std::str::FromStr for NetworkSetUp {
    type Err = rone::config::UnknownName;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        rone::config::from_name("network", &NetworkSetUp::ALL, name)
    }
}

/// What to reproduce and how much of it (`rone reproduce`'s options).
#[derive(Clone, Debug, PartialEq)]
pub struct Reproduction {
    /// The study.
    pub study: Study,
    /// The factor on every run's budget (1.0: the paper's).
    pub scale: f64,
    /// Runs per cell; `None`: the paper's ([`Study::replications`]).
    pub replications: Option<usize>,
    /// The results folder; `None`: `studies/STUDY-scaleSCALE` (with `-rone-network` or
    /// `-paper-network` after STUDY for those set-ups).
    pub out: Option<PathBuf>,
    /// Runs at a time, 0 = one per core.
    pub jobs: usize,
    /// Compare only the cells that differ in this key alone; `None`: every pair.
    pub compare: Option<String>,
    /// Move a run folder of another experiment aside and run it again
    /// ([`SweepOptions::redo_foreign`]).
    pub redo_foreign: bool,
    /// The set-up of the methods other than NEAT.
    pub network: NetworkSetUp,
}

/// A study reproduced: where, what the sweep did, and its report.
#[derive(Debug)]
pub struct Reproduced {
    /// The results folder.
    pub folder: PathBuf,
    /// What the sweep ran and skipped.
    pub sweep: SweepReport,
    /// The report written into the folder.
    pub report: Report,
}

/// Why a study could not be reproduced.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// An option is outside what is allowed.
    #[error("{why}")]
    Invalid {
        /// What was wrong with the option.
        why: String,
    },
    /// A folder could not be made.
    #[error("{}: cannot make the folder: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file could not be written, or is not rone's to replace.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The folder holds a file of the name the study writes, with other contents.
    #[error(
        "{}: exists and is not the study's base experiment; choose another --out",
        path.display()
    )]
    NotOurs {
        /// The file.
        path: PathBuf,
    },
    /// The sweep failed or was stopped.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A best controller could not be read.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// An episode of Table 3 could not be raced.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// The report could not be made.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The folder holds this study with another set-up.
    #[error(
        "{}: holds this study with --network {recorded} (its study.json); give \
         --network {recorded} to resume it, or another --out",
        folder.display()
    )]
    OtherSetUp {
        /// The study's folder.
        folder: PathBuf,
        /// The set-up its `study.json` records.
        recorded: &'static str,
    },
}

/// Refuses to run `study` with `set_up` in `folder` if the folder's `study.json` records
/// the same study with another set-up (whose runs the sweep would otherwise report as
/// another sweep's, without saying which option resumes them).
fn check_set_up(folder: &Path, study: Study, set_up: NetworkSetUp) -> Result<(), ReproduceError> {
    match crate::report::study_file(folder) {
        Ok(Some(recorded)) if recorded.study == study && recorded.network != set_up => {
            Err(ReproduceError::OtherSetUp {
                folder: folder.to_path_buf(),
                recorded: recorded.network.name(),
            })
        }
        _ => Ok(()),
    }
}

/// A study's sweep file, as [`Study::sweep`] writes it.
const SWEEP_FILE_KIND: FileKind =
    FileKind::starting_with("a study's sweep file", "# rone reproduce ");

/// A study's base experiment, written once (never replaced).
const BASE_KIND: FileKind = FileKind::created_once("a study's base experiment");

/// A `study.json`: it reads as a study's description.
const STUDY_KIND: FileKind = FileKind::recognised_by("a study description", |head| {
    serde_json::from_slice::<serde_json::Value>(head)
        .is_ok_and(|v| v.get("study").is_some() && v.get("scale").is_some())
});

/// A `table3.json`: it reads as a [`Table3`].
const TABLE3_KIND: FileKind = FileKind::recognised_by("a Table 3", |head| {
    serde_json::from_slice::<Table3>(head).is_ok()
});

/// Reproduces a study (`rone reproduce`): writes its sweep (and base experiment) and
/// `study.json` into the folder, runs the sweep (skipping finished runs; `stop` stops it
/// as [`Sweep::run_shard`] does), measures Table 3 for the car study
/// (`table3.json`, see [`table3`]), and writes the report.
pub fn reproduce(
    options: &Reproduction,
    stop: Option<&AtomicBool>,
) -> Result<Reproduced, ReproduceError> {
    let (study, scale, jobs) = (options.study, options.scale, options.jobs);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(ReproduceError::Invalid {
            why: "--scale must be a positive number (1.0 = the paper's budget)".into(),
        });
    }
    if study.budget() * scale > 1e15 {
        return Err(ReproduceError::Invalid {
            why: format!(
                "--scale {scale}: a budget of {:e} episodes a run; at most 10¹⁵ (the paper's \
             is {:e})",
                study.budget() * scale,
                study.budget()
            ),
        });
    }
    let replications = options.replications.unwrap_or(study.replications());
    if replications < 1 {
        return Err(ReproduceError::Invalid {
            why: "--replications must be at least 1".into(),
        });
    }
    let out = options.out.clone().unwrap_or_else(|| {
        PathBuf::from("studies").join(format!(
            "{}{}-scale{scale}",
            study.name(),
            options.network.folder_suffix()
        ))
    });
    let jobs = threads_or_cores(jobs).map_err(|e| ReproduceError::Invalid {
        why: format!("--jobs: {e}"),
    })?;
    let text = study.sweep(scale, replications, options.network);
    let sweep_path = out.join("sweep.toml");
    let study_path = out.join("study.json");
    // Every file the study writes is checked before the first is written.
    check_writable(&sweep_path, &SWEEP_FILE_KIND)?;
    check_writable(&study_path, &STUDY_KIND)?;
    check_set_up(&out, study, options.network)?;
    let base = study
        .base_experiment()
        .map(|(name, base)| (out.join(name), base));
    if let Some((path, base)) = &base {
        // A file of that name that rone did not write (it would hold the same text) is
        // never overwritten.
        match read_text(path, "an experiment file", CONFIG_LIMIT) {
            Ok(existing) if existing != *base => {
                return Err(ReproduceError::NotOurs { path: path.clone() });
            }
            Ok(_) => {}
            Err(_) => check_writable(path, &BASE_KIND)?,
        }
    }
    create_folder(&out).map_err(|source| ReproduceError::Folder {
        path: out.clone(),
        source,
    })?;
    if let Some((path, base)) = &base
        && std::fs::symlink_metadata(path).is_err()
    {
        write_atomically(path, base.as_bytes(), &BASE_KIND)?;
    }
    let sweep = Sweep::load(&text, &sweep_path)?;
    sweep.prepare(&out)?;
    let description = serde_json::json!({
        "study": study, "scale": scale, "replications": replications,
        "network": options.network,
    });
    {
        let _lock = lock_sweep_folder(&out)?;
        write_atomically(&sweep_path, text.as_bytes(), &SWEEP_FILE_KIND)?;
        write_atomically(
            &study_path,
            serde_json::to_string_pretty(&description)
                .expect("a study serialises")
                .as_bytes(),
            &STUDY_KIND,
        )?;
    }
    let running = SweepOptions {
        jobs,
        stop,
        redo_foreign: options.redo_foreign,
        ..SweepOptions::default()
    };
    let done = sweep.run_shard(&out, &running)?;
    if study == Study::Car {
        let table3 = table3(&out, jobs)?;
        let _lock = lock_sweep_folder(&out)?;
        write_atomically(
            &out.join("table3.json"),
            serde_json::to_string_pretty(&table3)
                .expect("a table serialises")
                .as_bytes(),
            &TABLE3_KIND,
        )?;
    }
    let report = Report::of(&out, options.compare.as_deref())?;
    report.write(&out)?;
    Ok(Reproduced {
        folder: out,
        sweep: done,
        report,
    })
}

/// Table 3 in the same conditions: each cell's best run's controller (by its
/// `summary.json`'s best performance) and Inferno, raced from the 25 starts of
/// `rone eval --seed 0` on `threads` threads.
pub fn table3(dir: &Path, threads: usize) -> Result<Table3, ReproduceError> {
    const EPISODES: usize = 25;
    const SEED: u64 = 0;
    let manifest = Manifest::read(dir)?;
    let performance = |run: &str| -> Option<f64> {
        let summary = dir.join(run).join("summary.json");
        let text = read_text(&summary, "a summary", RESULT_LIMIT).ok()?;
        serde_json::from_str::<serde_json::Value>(&text).ok()?["best_performance"].as_f64()
    };
    let evaluator = Evaluator::new(threads).map_err(|e| ReproduceError::Invalid {
        why: format!("cannot start the evaluation threads: {e}"),
    })?;
    let mut rows = Vec::new();
    // Inferno races the episodes the controllers raced.
    let mut car = CarRacingConfig::default();
    let mut cells: Vec<usize> = manifest.runs.iter().map(|r| r.cell).collect();
    cells.dedup();
    for cell in cells {
        let best = manifest
            .runs
            .iter()
            .filter(|r| r.cell == cell)
            .filter_map(|r| Some((performance(&r.name)?, r)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let Some((performance, run)) = best else {
            continue;
        };
        let (controller, problem) = ControllerFile::read(&dir.join(&run.name).join("best.json"))?;
        if let ProblemConfig::CarRacing(config) = &problem {
            car = config.clone();
        }
        let scores = controller.scores(problem.build().as_ref(), SEED, EPISODES, &evaluator)?;
        let name = run
            .settings
            .iter()
            .find_map(|s| s.strip_prefix("algorithm.name="))
            .map(|n| n.trim_matches('"'))
            .unwrap_or_default();
        rows.push(Table3Row {
            method: Study::method_label(name).unwrap_or(name).to_string(),
            run: run.name.clone(),
            performance,
            retest: rone::aggregation::mean(&scores),
        });
    }
    let inferno =
        CarRacing::new(&car).inferno_baseline(EPISODES, SEED, Gears::Paper, None, threads)?;
    Ok(Table3 {
        seed: SEED,
        episodes: EPISODES,
        rows,
        inferno: inferno.fitness,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rone::sweep::Sweep;
    use std::path::Path;

    #[test]
    fn the_papers_network_is_the_example_files_and_leaves_neat_alone() {
        use rone::config::Experiment;
        use rone::net::{ActionMap, Activation, NetworkSpec};
        let units = |spec: &NetworkSpec| {
            (
                spec.activation,
                spec.output_activation,
                spec.bias_input,
                spec.action,
            )
        };
        let text = Study::Table1.sweep(0.5, 1, NetworkSetUp::Paper);
        assert!(text.starts_with("# rone reproduce table1: "), "{text}");
        let sweep = Sweep::load(&text, Path::new("t1.toml")).unwrap();
        let paper = (
            Activation::Logistic,
            Activation::Logistic,
            Some(0.5),
            ActionMap::Centred,
        );
        for (run, e) in &sweep.runs {
            match e.encoding.network() {
                Some(spec) => assert_eq!(units(spec), paper, "{}", run.name),
                None => assert!(run.settings.contains(&"algorithm.name=\"neat\"".into())),
            }
        }
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
        for (study, problem) in [
            (Study::Table1, "dpole"),
            (Study::Car, "car"),
            (Study::Swarm, "swarm"),
        ] {
            let path = examples.join(format!("{problem}-paper-network.toml"));
            let text = std::fs::read_to_string(&path).unwrap();
            let example = Experiment::load(&text, &path.display().to_string(), &[]).unwrap();
            let settings = NetworkSetUp::Paper.settings(study, "cmaes");
            let set = Experiment::load(&text, "set", &settings).unwrap();
            let (example, set) = (example.encoding.network(), set.encoding.network());
            assert_eq!(example.map(units), set.map(units), "{problem}");
        }
    }

    #[test]
    fn by_default_each_method_gets_the_set_up_that_reproduces_its_row() {
        use rone::config::Algorithm;
        use rone::net::Activation;
        assert_eq!(NetworkSetUp::default(), NetworkSetUp::ByMethod);
        let dir = tempfile::tempdir().unwrap();
        for study in [Study::Figures, Study::Car, Study::Swarm] {
            if let Some((name, base)) = study.base_experiment() {
                std::fs::write(dir.path().join(name), base).unwrap();
            }
            let text = study.sweep(0.01, 1, NetworkSetUp::ByMethod);
            let sweep = Sweep::load(&text, &dir.path().join("sweep.toml")).unwrap();
            assert_eq!(sweep.runs.len(), 5);
            for (run, e) in &sweep.runs {
                let units = e.encoding.network().map(|spec| spec.activation);
                match &e.algorithm {
                    Algorithm::Cmaes { .. } => assert_eq!(units, Some(Activation::Logistic)),
                    Algorithm::Sss(params) => {
                        assert_eq!(units, Some(Activation::Tanh));
                        assert_eq!(params.weight_range, 1.0);
                    }
                    Algorithm::Neat { .. } => assert_eq!(units, None),
                    _ => assert_eq!(units, Some(Activation::Tanh), "{}", run.name),
                }
            }
        }
        // The other two set-ups: one network for every method, SSS in the paper's ±8.
        for (set_up, activation) in [
            (NetworkSetUp::Rone, Activation::Tanh),
            (NetworkSetUp::Paper, Activation::Logistic),
        ] {
            let text = Study::Figures.sweep(0.01, 1, set_up);
            for (_, e) in &Sweep::load(&text, Path::new("s.toml")).unwrap().runs {
                if let Some(spec) = e.encoding.network() {
                    assert_eq!(spec.activation, activation);
                }
                if let Algorithm::Sss(params) = &e.algorithm {
                    assert_eq!(params.weight_range, 8.0);
                }
            }
        }
    }

    #[test]
    fn the_studies_expand_to_the_papers_settings() {
        let sweep = Sweep::load(
            &Study::Table1.sweep(0.5, 3, NetworkSetUp::Rone),
            Path::new("t1.toml"),
        )
        .unwrap();
        assert_eq!(sweep.runs.len(), 5 * 6 * 3);
        for (_, e) in &sweep.runs {
            assert_eq!((e.budget, e.nee, e.nve), (16_000_000, 20, 500));
        }
        // SSS's cells, one replication each: the six frequencies in order.
        let frequencies: Vec<f64> = sweep.runs[..18]
            .iter()
            .step_by(3)
            .map(|(_, e)| e.frequency)
            .collect();
        assert_eq!(frequencies, [0.0, 0.01, 0.02, 0.04, 0.1, 1.0]);
        let sweep = Sweep::load(
            &Study::Table2.sweep(0.01, 1, NetworkSetUp::Rone),
            Path::new("t2.toml"),
        )
        .unwrap();
        assert_eq!(sweep.runs.len(), 5 * 8);
        assert!(
            sweep
                .runs
                .iter()
                .all(|(_, e)| e.frequency == 1.0 && e.budget == 320_000 && e.nve == 500)
        );
        let nees: Vec<usize> = sweep.runs[..8].iter().map(|(_, e)| e.nee).collect();
        assert_eq!(nees, [1, 10, 20, 50, 100, 200, 500, 1000]);
        // The figures: each method's best combination, in the paper's row order.
        let sweep = Sweep::load(
            &Study::Figures.sweep(0.001, 2, NetworkSetUp::Rone),
            Path::new("f.toml"),
        )
        .unwrap();
        let cells: Vec<(String, f64, usize, u64)> = sweep
            .runs
            .iter()
            .step_by(2)
            .map(|(_, e)| {
                let name = serde_json::to_value(&e.algorithm).unwrap()["name"].to_string();
                (
                    name.trim_matches('"').to_string(),
                    e.frequency,
                    e.nee,
                    e.budget,
                )
            })
            .collect();
        let expected = [
            ("sss", 0.1, 20),
            ("cmaes", 0.04, 20),
            ("xnes", 1.0, 100),
            ("snes", 1.0, 100),
            ("neat", 0.02, 20),
        ];
        for (got, want) in cells.iter().zip(expected) {
            assert_eq!(
                (got.0.as_str(), got.1, got.2, got.3),
                (want.0, want.1, want.2, 32_000)
            );
        }
        assert_eq!(cells.len(), 5);
    }

    #[test]
    fn the_car_study_runs_the_five_methods_on_the_papers_car_settings() {
        let dir = tempfile::tempdir().unwrap();
        let (name, base) = Study::Car.base_experiment().unwrap();
        std::fs::write(dir.path().join(name), base).unwrap();
        let text = Study::Car.sweep(0.01, Study::Car.replications(), NetworkSetUp::Rone);
        let sweep = Sweep::load(&text, &dir.path().join("sweep.toml")).unwrap();
        assert_eq!(sweep.runs.len(), 5 * 20);
        for (_, e) in &sweep.runs {
            assert_eq!((e.budget, e.nee, e.nve, e.frequency), (10_000, 3, 25, 0.05));
            assert_eq!(e.test_episodes, 25);
            let problem = serde_json::to_value(&e.file.problem).unwrap();
            assert_eq!(problem["name"], "car-racing");
        }
        let table = Study::Car.paper();
        assert_eq!(table.rows[1].1[0].paper, Some(5078.018));
        assert_eq!(Study::method_label("cmaes"), Some("CMA-ES"));
        assert_eq!("car".parse::<Study>(), Ok(Study::Car));
    }

    #[test]
    fn the_swarm_study_runs_the_five_methods_on_the_papers_swarm_settings() {
        let dir = tempfile::tempdir().unwrap();
        let (name, base) = Study::Swarm.base_experiment().unwrap();
        std::fs::write(dir.path().join(name), base).unwrap();
        let text = Study::Swarm.sweep(0.01, Study::Swarm.replications(), NetworkSetUp::Rone);
        let sweep = Sweep::load(&text, &dir.path().join("sweep.toml")).unwrap();
        assert_eq!(sweep.runs.len(), 5 * 30);
        for (_, e) in &sweep.runs {
            assert_eq!((e.budget, e.nee, e.nve, e.frequency), (15_000, 6, 20, 0.05));
            let problem = serde_json::to_value(&e.file.problem).unwrap();
            assert_eq!(problem["name"], "swarm-foraging");
        }
        let table = Study::Swarm.paper();
        assert!(table.rows.iter().all(|r| r.1[0].paper.is_none()));
        assert_eq!(table.claims.len(), 6);
        assert_eq!("swarm".parse::<Study>(), Ok(Study::Swarm));
    }

    #[test]
    fn the_papers_numbers_are_where_the_paper_prints_them() {
        for study in [
            Study::Table1,
            Study::Table2,
            Study::Figures,
            Study::Car,
            Study::Swarm,
        ] {
            let table = study.paper();
            assert_eq!(table.rows.len(), 5);
            assert!(table.rows.iter().all(|r| r.1.len() == table.columns.len()));
        }
        let table = Study::Table2.paper();
        assert_eq!(table.rows[2].0, "xNES");
        assert_eq!(table.rows[2].1[4].paper, Some(0.607));
        // Figure 6's cells: SSS from Table 1 (F 0.1), xNES from Table 2 (NEE 100),
        // NEAT from Table 1 (F 0.02).
        let figures = Study::Figures.paper();
        let means: Vec<f64> = figures.rows.iter().map(|r| r.1[0].paper.unwrap()).collect();
        assert_eq!(means, [0.335, 0.571, 0.607, 0.507, 0.194]);
        assert_eq!(figures.claims.len(), 10);
        assert_eq!(
            figures.claims.iter().filter(|c| c.better.is_none()).count(),
            2
        );
        assert_eq!("table1".parse::<Study>(), Ok(Study::Table1));
        assert_eq!("fig7".parse::<Study>(), Ok(Study::Figures));
        let error = "table3".parse::<Study>().unwrap_err();
        assert_eq!(
            (error.kind.as_str(), error.name.as_str()),
            ("study", "table3")
        );
        let listed = |name: &str| error.expected.iter().any(|n| n == name);
        assert!(listed("table2") && listed("fig8"), "{error}");
    }
}
