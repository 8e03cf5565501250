//! Car racing in the real TORCS 1.3.7 (the paper's section 2.2): car `car2-trb1` on CG
//! Speedway number 1 (`g-track-1`), every episode a headless `torcs-bin -r` process of
//! its own that drives the car with the rone robot module (the `rone-torcs` crate).
//!
//! The variation space is the start position along the circuit, uniform in
//! [0, 2057.56) m. An episode lasts `episode_steps` physics steps of 2 ms (default
//! 50,000 = 100 simulated seconds: the paper says "50,000 simulation steps (which
//! correspond approximately to 200 s)", but 50,000 steps of TORCS's 2 ms are 100 s,
//! and the paper's own figure for Inferno, 4658.6 m, is what Inferno covers here in
//! 100 s from a standing start, about 9,900 m in 200 s). Its fitness is
//! `f = d·(1 − 0.25·(n_out/N)²)·(1 − 0.25·a)`: d the distance raced in m, n_out the
//! physics steps with the car's centre beyond an edge of the track, N the episode's
//! physics steps and a whether the car spun (see the module's documentation for how
//! each is measured). An episode that ends early (the car eliminated for damage above
//! 10,000 or a lap longer than TORCS allows) keeps its real partial score, and one
//! whose simulation broke down (TORCS reports no finite distance) scores NaN, the
//! worst.
//!
//! The paper prints the off-track factor as `1 − 0.25·n_out²/N`. Taken literally it
//! falls below zero once the car is off the track for 2√N steps (447 of 50,000, under a
//! second), reaching −12,499 for a car always off it, and then rewards driving
//! backwards: measured here, a random controller's episode from 221 m with d = −3 m
//! and 44,595 steps off the track scores +29,800, six times Inferno. Read with the
//! fraction squared, the factor is at most a quarter off, like the tailspin's, which
//! is what the two 0.25s suggest; that is the default (`off_track_penalty =
//! "squared-fraction"`), and `"as-printed"` keeps the literal formula.
//!
//! rone and the module talk across a process and file boundary (the module is loaded
//! into TORCS, GPL-2.0-or-later; this crate keeps its own licence): rone writes an
//! [`EpisodeSpec`] as JSON, names it in the environment variable
//! `RONE_TORCS_EPISODE`, starts TORCS, and reads back the [`EpisodeRecord`] the module
//! writes. Each episode has its own folder (race file, TORCS's local folder, results)
//! in the system's temporary folder, removed afterwards, so parallel episodes never
//! collide. A process that fails, outlives its timeout or writes no record is retried
//! once; a second failure stops the run with the episode named.
//!
//! With `RONE_TORCS_KEEP` set, each episode's folder is kept and named on the standard
//! error, for looking into what TORCS did.
//!
//! Where TORCS is: [`Torcs::locate`] (Debian's paths, or the environment variables
//! `RONE_TORCS_LIBDIR`, `RONE_TORCS_DATADIR` and `RONE_TORCS_MODULE`).

use crate::body::ControllerBody;
use crate::net::Controller;
use crate::problems::{Candidate, EpisodeError, NoReplay, Problem, ProblemSection};
use crate::validate::InvalidKey;
use crate::variation::{Conditions, Parameter, VariationSpace};
use serde::{Deserialize, Serialize};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The track, in TORCS's `road` category.
pub const TRACK: &str = "g-track-1";
/// Its length in m, as TORCS's track loader computes it.
pub const TRACK_LENGTH: f64 = 2057.56;
/// The car.
pub const CAR: &str = "car2-trb1";
/// TORCS's physics step in s.
pub const PHYSICS_STEP: f64 = 0.002;
/// The controller's inputs.
pub const INPUTS: usize = 12;
/// The controller's outputs: steering and accelerate/brake.
pub const OUTPUTS: usize = 2;
/// The environment variable that names an episode's [`EpisodeSpec`] for the module.
pub const EPISODE_VARIABLE: &str = "RONE_TORCS_EPISODE";
/// The module's driver name in TORCS (its library is `drivers/rone/rone.so`).
pub const DRIVER: &str = "rone";
/// The episode description's format tag.
pub const EPISODE_FORMAT: &str = "rone-torcs-episode/1";

/// The car's setup (its wings, gear ratios, brakes, fuel and so on).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CarSetup {
    /// Inferno's own setup for this car (`drivers/inferno/4/default.xml`), so that an
    /// evolved controller and Inferno drive the same car.
    #[default]
    Inferno,
    /// The car's default setup.
    Default,
}

/// Who drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Driver {
    /// A rone controller.
    Controller,
    /// TORCS's stock Inferno robot (driver 4, `car2-trb1`) with its own car setup,
    /// measured by the module like a controller.
    Inferno,
}

/// How gears are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gears {
    /// The paper's rule (its section 3.2), which the paper's Inferno used too.
    #[default]
    Paper,
    /// The driver's own (Inferno's stock gear changes).
    Own,
}

/// How off-track steps reduce the fitness (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OffTrackPenalty {
    /// `1 − 0.25·(n_out/N)²`: at most a quarter off.
    #[default]
    SquaredFraction,
    /// `1 − 0.25·n_out²/N`, as the paper prints it.
    AsPrinted,
}

/// The `[problem]` section of a car-racing experiment (`name = "car-racing"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CarRacingConfig {
    /// Physics steps of 2 ms per episode (50,000: 100 simulated seconds).
    pub episode_steps: u64,
    /// Wall-clock seconds an episode's TORCS process may take before it is stopped (60).
    pub timeout: f64,
    /// The car's setup (`inferno`, the default, or `default`).
    pub setup: CarSetup,
    /// The off-track factor (`squared-fraction`, the default, or `as-printed`).
    pub off_track_penalty: OffTrackPenalty,
    /// Damage above which TORCS eliminates the car, ending the episode (10,000, TORCS's
    /// default; the race file's `maximum dammage`).
    pub max_damage: u32,
}

impl Default for CarRacingConfig {
    fn default() -> Self {
        CarRacingConfig {
            episode_steps: 50_000,
            timeout: 60.0,
            setup: CarSetup::Inferno,
            off_track_penalty: OffTrackPenalty::SquaredFraction,
            max_damage: 10_000,
        }
    }
}

impl ProblemSection for CarRacingConfig {
    const NAME: &'static str = "car-racing";
    type Problem = CarRacing;

    fn build(&self) -> CarRacing {
        CarRacing::new(self)
    }

    fn defaults(&self) -> Option<Self> {
        Some(Self::default())
    }

    /// The first key with an invalid value.
    fn validate(&self) -> Result<(), InvalidKey> {
        if self.episode_steps == 0 {
            return Err(InvalidKey::new(
                "episode_steps",
                "0",
                "at least 1 physics step",
            ));
        }
        if self.max_damage == 0 {
            return Err(InvalidKey::new(
                "max_damage",
                "0",
                "at least 1 (TORCS reads 0 as no limit)",
            ));
        }
        if !(self.timeout.is_finite() && self.timeout > 0.0) {
            return Err(InvalidKey::new(
                "timeout",
                self.timeout.to_string(),
                "a positive number of seconds",
            ));
        }
        Ok(())
    }
}

/// One episode as the module reads it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSpec {
    /// Always [`EPISODE_FORMAT`].
    pub format: String,
    /// Who drives.
    pub driver: Driver,
    /// The controller, for [`Driver::Controller`].
    pub controller: Option<ControllerBody>,
    /// Physics steps of the episode.
    pub steps: u64,
    /// The start position along the track in m, as in the race file.
    pub start: f64,
    /// The car's setup ([`CarSetup::Inferno`] is Inferno's own, which Inferno loads
    /// itself when it drives).
    pub setup: CarSetup,
    /// Litres of fuel at the start in place of what the setup holds (Inferno's: what
    /// Inferno loads for the race), for measurements (`rone torcs baseline --fuel`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fuel: Option<f64>,
    /// The gear rule.
    pub gears: Gears,
    /// Damage above which TORCS eliminates the car.
    pub max_damage: u32,
    /// TORCS's library folder, where Inferno's module is (set by [`Torcs::episode`]).
    pub torcs_libdir: PathBuf,
    /// Where the module writes its [`EpisodeRecord`] (set by [`Torcs::episode`]).
    pub result: PathBuf,
    /// Where the module writes the car's trajectory and the track's edges, if anywhere.
    pub trace: Option<PathBuf>,
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    /// It ran its full length.
    Time,
    /// TORCS eliminated the car for damage.
    Damage,
    /// TORCS eliminated the car for taking too long over a lap (84.5 s plus a tenth of
    /// a second per metre of the track: 290.3 s here).
    LapTime,
    /// The race ended otherwise before the episode's end.
    RaceEnded,
}

/// One episode's measurements, written by the module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRecord {
    /// The start position in m.
    pub start: f64,
    /// Distance raced in m since the episode's first step (NaN, written as null, when
    /// TORCS's simulation broke down).
    #[serde(deserialize_with = "null_as_nan")]
    pub distance: f64,
    /// Physics steps with the car's centre beyond an edge of the track.
    pub off_track_steps: u64,
    /// Physics steps simulated since the start.
    pub steps: u64,
    /// Whether the car spun (see the module).
    pub tailspin: bool,
    /// How it ended.
    pub ending: Ending,
    /// The car's damage at the end.
    pub damage: f64,
    /// Laps completed.
    pub laps: i64,
    /// The highest speed, km/h.
    pub top_speed: f64,
    /// The track's length in m, as TORCS loaded it.
    pub track_length: f64,
}

/// A number written as null (JSON has no NaN) read back as NaN.
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The fitness of an episode of `steps` physics steps (N) with the off-track factor
/// `penalty`: `d·(off-track factor)·(1 − 0.25·a)` (see the module docs).
pub fn fitness(record: &EpisodeRecord, steps: u64, penalty: OffTrackPenalty) -> f64 {
    let (n_out, n) = (record.off_track_steps as f64, steps as f64);
    let off_track = match penalty {
        OffTrackPenalty::SquaredFraction => 1.0 - 0.25 * (n_out / n).powi(2),
        OffTrackPenalty::AsPrinted => 1.0 - 0.25 * n_out * n_out / n,
    };
    let spin = if record.tailspin { 1.0 } else { 0.0 };
    record.distance * off_track * (1.0 - 0.25 * spin)
}

/// Why TORCS cannot be used here.
fn not_usable(message: String) -> EpisodeError {
    EpisodeError::new(message)
}

/// A TORCS 1.3.7 installation with the rone module.
#[derive(Clone, Debug, PartialEq)]
pub struct Torcs {
    /// The library folder (`torcs-bin`, `lib/`, `modules/`, `drivers/`).
    pub libdir: PathBuf,
    /// The data folder (`tracks/`, `cars/`, `drivers/`, `config/`).
    pub datadir: PathBuf,
    /// The rone module, `librone_torcs.so`.
    pub module: PathBuf,
}

/// Debian's library folder for TORCS.
pub const DEBIAN_LIBDIR: &str = "/usr/lib/x86_64-linux-gnu/torcs";
/// Debian's data folder for TORCS.
pub const DEBIAN_DATADIR: &str = "/usr/share/games/torcs";
/// The module's file name as cargo builds it.
pub const MODULE_FILE: &str = "librone_torcs.so";

/// One thing `rone torcs check` looks at: what, where, and what is wrong if anything.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    /// What is looked at.
    pub what: String,
    /// Where.
    pub path: PathBuf,
    /// None if it is there; else what to do.
    pub problem: Option<String>,
}

impl Torcs {
    /// The installation from the environment (`RONE_TORCS_LIBDIR`, `RONE_TORCS_DATADIR`,
    /// `RONE_TORCS_MODULE`), else Debian's folders and the module cargo built beside
    /// the running program: in its folder (`cargo build --release` puts it beside
    /// `rone`), its `deps/` folder or its parent (where `cargo test` leaves it), the
    /// newest of those that exist.
    pub fn from_environment() -> Self {
        let var = |name: &str| std::env::var_os(name).map(PathBuf::from);
        let module = var("RONE_TORCS_MODULE").unwrap_or_else(|| {
            let exe = std::env::current_exe().unwrap_or_default();
            let dir = exe.parent().unwrap_or(Path::new("."));
            let candidates = [
                Some(dir.join(MODULE_FILE)),
                Some(dir.join("deps").join(MODULE_FILE)),
                dir.parent().map(|p| p.join(MODULE_FILE)),
            ];
            let modified = |p: &PathBuf| std::fs::metadata(p).and_then(|m| m.modified()).ok();
            candidates
                .iter()
                .flatten()
                .filter_map(|p| Some((modified(p)?, p.clone())))
                .max()
                .map_or_else(|| dir.join(MODULE_FILE), |(_, p)| p)
        });
        Torcs {
            libdir: var("RONE_TORCS_LIBDIR").unwrap_or_else(|| DEBIAN_LIBDIR.into()),
            datadir: var("RONE_TORCS_DATADIR").unwrap_or_else(|| DEBIAN_DATADIR.into()),
            module,
        }
    }

    /// Everything an episode needs, each with what to do if it is missing.
    pub fn findings(&self) -> Vec<Finding> {
        let install =
            "install TORCS: sudo apt-get install torcs torcs-data (or run tools/torcs-setup)";
        let checks: [(&str, PathBuf, &str); 6] = [
            (
                "the TORCS program",
                self.libdir.join("torcs-bin"),
                "install TORCS: sudo apt-get install torcs (or run tools/torcs-setup)",
            ),
            (
                "TORCS's simulation module",
                self.libdir.join("modules/simu/simuv2.so"),
                install,
            ),
            (
                "the Inferno robot",
                self.libdir.join("drivers/inferno/inferno.so"),
                install,
            ),
            (
                "the track CG Speedway number 1",
                self.datadir.join("tracks/road/g-track-1/g-track-1.xml"),
                "install TORCS's data: sudo apt-get install torcs-data",
            ),
            (
                "the car car2-trb1",
                self.datadir.join("cars/car2-trb1/car2-trb1.xml"),
                "install TORCS's data: sudo apt-get install torcs-data",
            ),
            (
                "the rone robot module",
                self.module.clone(),
                "build it: cargo build --release -p rone-torcs (or set RONE_TORCS_MODULE to its path)",
            ),
        ];
        checks
            .into_iter()
            .map(|(what, path, fix)| Finding {
                what: what.into(),
                problem: (!path.is_file()).then(|| fix.to_string()),
                path,
            })
            .collect()
    }

    /// The installation from the environment, if everything an episode needs is there.
    pub fn locate() -> Result<Self, EpisodeError> {
        let torcs = Torcs::from_environment();
        let missing: Vec<String> = torcs
            .findings()
            .into_iter()
            .filter_map(|f| {
                f.problem
                    .map(|p| format!("{} is missing ({}): {p}", f.what, f.path.display()))
            })
            .collect();
        if missing.is_empty() {
            Ok(torcs)
        } else {
            Err(not_usable(format!(
                "TORCS cannot run here: {}",
                missing.join("; ")
            )))
        }
    }

    /// Runs one episode from `spec` (its `result` is set here), stopping TORCS after
    /// `timeout`; retried once if TORCS fails.
    pub fn episode(
        &self,
        spec: &EpisodeSpec,
        timeout: Duration,
    ) -> Result<EpisodeRecord, EpisodeError> {
        if !(0.0..TRACK_LENGTH).contains(&spec.start) {
            return Err(EpisodeError::new(format!(
                "start position {} m is outside the track, [0, {TRACK_LENGTH}) m (TORCS hangs on it)",
                spec.start
            )));
        }
        match self.attempt(spec, timeout) {
            Ok(record) => Ok(record),
            Err(first) => self.attempt(spec, timeout).map_err(|second| {
                EpisodeError::new(format!(
                    "the episode from {} m failed twice: {first}; then: {second}",
                    spec.start
                ))
            }),
        }
    }

    /// One try at an episode, in a folder of its own.
    fn attempt(&self, spec: &EpisodeSpec, timeout: Duration) -> Result<EpisodeRecord, String> {
        let folder = tempfile::Builder::new()
            .prefix("rone-torcs-")
            .tempdir()
            .map_err(|e| format!("cannot make an episode folder: {e}"))?;
        let dir = folder.path().to_path_buf();
        if std::env::var_os("RONE_TORCS_KEEP").is_some() {
            eprintln!("keeping the episode folder {}", folder.keep().display());
        }
        let dir = dir.as_path();
        let io = |what: &str, e: std::io::Error| format!("{what} in {}: {e}", dir.display());
        // TORCS's library folder as TORCS sees it: the system's, with the module added.
        let overlay = dir.join("libdir");
        let drivers = overlay.join("drivers");
        std::fs::create_dir_all(drivers.join(DRIVER)).map_err(|e| io("cannot make folders", e))?;
        for name in ["lib", "modules"] {
            std::os::unix::fs::symlink(self.libdir.join(name), overlay.join(name))
                .map_err(|e| io("cannot link TORCS's folders", e))?;
        }
        std::os::unix::fs::symlink(&self.module, drivers.join(DRIVER).join("rone.so"))
            .map_err(|e| io("cannot link the module", e))?;
        // The local folder: the race engine's configuration and the driver's file.
        let local = dir.join("local");
        std::fs::create_dir_all(local.join("config")).map_err(|e| io("cannot make folders", e))?;
        std::fs::create_dir_all(local.join("drivers").join(DRIVER))
            .map_err(|e| io("cannot make folders", e))?;
        std::fs::copy(
            self.datadir.join("config/raceengine.xml"),
            local.join("config/raceengine.xml"),
        )
        .map_err(|e| io("cannot copy raceengine.xml", e))?;
        std::fs::write(local.join("drivers/rone/rone.xml"), driver_file())
            .map_err(|e| io("cannot write the driver file", e))?;
        let race = dir.join("race.xml");
        std::fs::write(&race, race_file(spec)).map_err(|e| io("cannot write the race file", e))?;
        let mut spec = spec.clone();
        spec.result = dir.join("record.json");
        spec.torcs_libdir = self.libdir.clone();
        let spec_path = dir.join("episode.json");
        std::fs::write(
            &spec_path,
            serde_json::to_string(&spec).expect("an episode serialises"),
        )
        .map_err(|e| io("cannot write the episode", e))?;
        let log_path = dir.join("torcs.log");
        let log = std::fs::File::create(&log_path).map_err(|e| io("cannot write the log", e))?;
        let mut child = Command::new(self.libdir.join("torcs-bin"))
            .arg("-l")
            .arg(&local)
            .arg("-L")
            .arg(&overlay)
            .arg("-D")
            .arg(&self.datadir)
            .arg("-r")
            .arg(&race)
            .current_dir(&self.datadir)
            .env("LD_LIBRARY_PATH", self.libdir.join("lib"))
            .env(EPISODE_VARIABLE, &spec_path)
            .stdin(Stdio::null())
            .stdout(log.try_clone().map_err(|e| io("cannot write the log", e))?)
            .stderr(log)
            // Its own process group: a Ctrl-C on the terminal reaches rone, which finishes
            // the generation (these episodes included) before it stops.
            .process_group(0)
            .spawn()
            .map_err(|e| {
                format!(
                    "cannot start {}: {e}",
                    self.libdir.join("torcs-bin").display()
                )
            })?;
        let started = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) if started.elapsed() > timeout => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(format!(
                        "TORCS did not finish within {} s and was stopped",
                        timeout.as_secs_f64()
                    ));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(2)),
                Err(e) => return Err(format!("cannot wait for TORCS: {e}")),
            }
        };
        let tail = || {
            let log = std::fs::read_to_string(&log_path).unwrap_or_default();
            let lines: Vec<&str> = log.lines().rev().take(5).collect();
            lines.into_iter().rev().collect::<Vec<_>>().join(" | ")
        };
        if !status.success() {
            return Err(format!(
                "TORCS ended with {status}; its last words: {}",
                tail()
            ));
        }
        let text = std::fs::read_to_string(&spec.result)
            .map_err(|_| format!("TORCS wrote no episode record; its last words: {}", tail()))?;
        let record: EpisodeRecord = serde_json::from_str(&text)
            .map_err(|e| format!("the module's record is not readable ({e}): {text}"))?;
        if let Some(trace) = &spec.trace
            && !trace.is_file()
        {
            return Err(format!("the module wrote no trace to {}", trace.display()));
        }
        Ok(record)
    }
}

/// The module's driver file: two drivers, both `car2-trb1` (0: a rone controller,
/// 1: Inferno measured by the module).
fn driver_file() -> String {
    let robot = |index: usize, name: &str| {
        format!(
            "      <section name=\"{index}\">\n        <attstr name=\"name\" val=\"{name}\"/>\n        \
             <attstr name=\"team\" val=\"rone\"/>\n        <attstr name=\"author\" val=\"rone\"/>\n        \
             <attstr name=\"car name\" val=\"{CAR}\"/>\n      </section>\n"
        )
    };
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<params name=\"rone\" type=\"robotdef\">\n  \
         <section name=\"Robots\">\n    <section name=\"index\">\n{}{}    </section>\n  </section>\n</params>\n",
        robot(0, "rone"),
        robot(1, "rone inferno"),
    )
}

/// The laps of an episode's race: enough that the race never ends before the module
/// ends the episode (at up to 100 m/s, with 2 to spare).
pub fn race_laps(steps: u64) -> u64 {
    (steps as f64 * PHYSICS_STEP * 100.0 / TRACK_LENGTH).ceil() as u64 + 2
}

/// The race file of an episode: the track, one driver, the start position.
fn race_file(spec: &EpisodeSpec) -> String {
    let index = match spec.driver {
        Driver::Controller => 0,
        Driver::Inferno => 1,
    };
    let laps = race_laps(spec.steps);
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<params name="rone" type="param" mode="mw">
  <section name="Header">
    <attstr name="name" val="rone"/>
    <attstr name="description" val="a rone episode"/>
    <attnum name="priority" val="10"/>
  </section>
  <section name="Tracks">
    <attnum name="maximum number" val="1"/>
    <section name="1">
      <attstr name="name" val="{TRACK}"/>
      <attstr name="category" val="road"/>
    </section>
  </section>
  <section name="Races">
    <section name="1"><attstr name="name" val="Race"/></section>
  </section>
  <section name="Race">
    <attnum name="distance" val="0"/>
    <attstr name="type" val="race"/>
    <attstr name="starting order" val="drivers list"/>
    <attstr name="restart" val="yes"/>
    <section name="Starting Grid">
      <attnum name="rows" val="1"/>
      <attnum name="distance to start" val="{start}"/>
      <attnum name="distance between columns" val="20"/>
      <attnum name="offset within a column" val="10"/>
      <attnum name="initial speed" val="0"/>
      <attnum name="initial height" val="0.2"/>
    </section>
    <attnum name="laps" val="{laps}"/>
    <attnum name="maximum dammage" val="{max_damage}"/>
  </section>
  <section name="Drivers">
    <attnum name="maximum number" val="1"/>
    <section name="1">
      <attnum name="idx" val="{index}"/>
      <attstr name="module" val="{DRIVER}"/>
    </section>
  </section>
</params>
"#,
        start = spec.start,
        max_damage = spec.max_damage,
    )
}

/// The car-racing problem.
#[derive(Debug)]
pub struct CarRacing {
    config: CarRacingConfig,
    space: VariationSpace,
    torcs: OnceLock<Result<Torcs, EpisodeError>>,
}

impl CarRacing {
    /// The problem of `config`.
    pub fn new(config: &CarRacingConfig) -> Self {
        CarRacing {
            config: config.clone(),
            space: VariationSpace {
                parameters: vec![Parameter {
                    name: "start".into(),
                    low: 0.0,
                    high: TRACK_LENGTH,
                }],
            },
            torcs: OnceLock::new(),
        }
    }

    /// TORCS, located once.
    fn torcs(&self) -> Result<&Torcs, EpisodeError> {
        self.torcs
            .get_or_init(Torcs::locate)
            .as_ref()
            .map_err(Clone::clone)
    }

    /// The description of an episode of `driver` from `start`.
    pub fn spec(
        &self,
        driver: Driver,
        controller: Option<ControllerBody>,
        start: f64,
    ) -> EpisodeSpec {
        EpisodeSpec {
            format: EPISODE_FORMAT.into(),
            driver,
            controller,
            steps: self.config.episode_steps,
            start,
            setup: self.config.setup,
            fuel: None,
            gears: Gears::Paper,
            max_damage: self.config.max_damage,
            torcs_libdir: PathBuf::new(),
            result: PathBuf::new(),
            trace: None,
        }
    }

    /// Runs the episode of `spec`.
    pub fn run(&self, spec: &EpisodeSpec) -> Result<EpisodeRecord, EpisodeError> {
        let timeout = Duration::from_secs_f64(self.config.timeout);
        self.torcs()?.episode(spec, timeout)
    }

    /// The configuration.
    pub fn config(&self) -> &CarRacingConfig {
        &self.config
    }
}

impl Problem for CarRacing {
    fn variation_space(&self) -> &VariationSpace {
        &self.space
    }

    fn observation_size(&self) -> usize {
        INPUTS
    }

    fn action_size(&self) -> usize {
        OUTPUTS
    }

    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        let body = ControllerBody::new(candidate.encoding, candidate.genotype);
        for (score, condition) in scores.iter_mut().zip(conditions) {
            let spec = self.spec(Driver::Controller, Some(body.clone()), condition.values[0]);
            let record = self.run(&spec)?;
            *score = fitness(
                &record,
                self.config.episode_steps,
                self.config.off_track_penalty,
            );
        }
        Ok(())
    }

    fn check(&self) -> Result<(), EpisodeError> {
        self.torcs().map(|_| ())
    }

    fn replay<'c>(
        &self,
        _: &dyn Fn() -> Box<dyn Controller + 'c>,
        _: &Conditions,
    ) -> Result<serde_json::Value, NoReplay> {
        Err(NoReplay {
            reason: "for car racing, rone torcs trace draws a lap",
        })
    }
}

/// One baseline episode: its record and fitness.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaselineEpisode {
    /// The paper's fitness of the episode.
    pub fitness: f64,
    /// What the module measured.
    #[serde(flatten)]
    pub record: EpisodeRecord,
}

/// A hand-written robot raced from a set of starts (`rone torcs baseline`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Baseline {
    /// The robot.
    pub driver: &'static str,
    /// The car.
    pub car: &'static str,
    /// The car's setup, and its fuel.
    pub setup: String,
    /// The gear rule.
    pub gears: Gears,
    /// The track.
    pub track: &'static str,
    /// Physics steps per episode.
    pub steps: u64,
    /// The seed of the starts (those of `rone eval --seed`).
    pub seed: u64,
    /// Every episode.
    pub episodes: Vec<BaselineEpisode>,
    /// The mean fitness.
    pub fitness: f64,
}

impl CarRacing {
    /// The start positions of `rone eval --seed seed` with `episodes` episodes.
    pub fn starts(&self, seed: u64, episodes: usize) -> Vec<f64> {
        self.space
            .eval_conditions(seed, episodes)
            .iter()
            .map(|c| c.values[0])
            .collect()
    }

    /// Runs every episode of `specs`, `threads` at a time, in order.
    pub fn run_all(
        &self,
        specs: &[EpisodeSpec],
        threads: usize,
    ) -> Result<Vec<EpisodeRecord>, EpisodeError> {
        use rayon::prelude::*;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| EpisodeError::new(format!("cannot start {threads} threads: {e}")))?;
        pool.install(|| specs.par_iter().map(|spec| self.run(spec)).collect())
    }

    /// The race of `rone torcs check`, which shows that TORCS runs: Inferno from the
    /// start line for 5,000 steps (10 simulated seconds) in the default setup.
    pub fn trial_race() -> Result<EpisodeRecord, EpisodeError> {
        let problem = CarRacing::new(&CarRacingConfig {
            episode_steps: 5_000,
            ..CarRacingConfig::default()
        });
        problem.run(&problem.spec(Driver::Inferno, None, 0.0))
    }

    /// Inferno raced from the starts of `rone eval --seed seed`, with `gears`, in the
    /// problem's setup, with `fuel` litres at the start if given.
    pub fn inferno_baseline(
        &self,
        episodes: usize,
        seed: u64,
        gears: Gears,
        fuel: Option<f64>,
        threads: usize,
    ) -> Result<Baseline, EpisodeError> {
        self.check()?;
        let specs: Vec<EpisodeSpec> = self
            .starts(seed, episodes)
            .into_iter()
            .map(|start| EpisodeSpec {
                gears,
                fuel,
                ..self.spec(Driver::Inferno, None, start)
            })
            .collect();
        let records = self.run_all(&specs, threads)?;
        let episodes: Vec<BaselineEpisode> = records
            .into_iter()
            .map(|record| BaselineEpisode {
                fitness: fitness(
                    &record,
                    self.config.episode_steps,
                    self.config.off_track_penalty,
                ),
                record,
            })
            .collect();
        let scores: Vec<f64> = episodes.iter().map(|e| e.fitness).collect();
        Ok(Baseline {
            driver: "inferno (TORCS's driver inferno 4)",
            car: CAR,
            setup: match (self.config.setup, fuel) {
                (CarSetup::Inferno, None) => {
                    "Inferno's own (drivers/inferno/4/default.xml, with the fuel Inferno loads)"
                        .into()
                }
                (CarSetup::Inferno, Some(litres)) => {
                    format!("Inferno's own (drivers/inferno/4/default.xml), {litres} l of fuel")
                }
                (CarSetup::Default, _) => "the car's default".into(),
            },
            gears,
            track: TRACK,
            steps: self.config.episode_steps,
            seed,
            fitness: crate::aggregation::mean(&scores),
            episodes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(distance: f64, off_track_steps: u64, tailspin: bool) -> EpisodeRecord {
        EpisodeRecord {
            start: 0.0,
            distance,
            off_track_steps,
            steps: 50_000,
            tailspin,
            ending: Ending::Time,
            damage: 0.0,
            laps: 2,
            top_speed: 200.0,
            track_length: TRACK_LENGTH,
        }
    }

    #[test]
    fn the_fitness_by_hand() {
        let f = |r: &EpisodeRecord, penalty| fitness(r, 50_000, penalty);
        for penalty in [OffTrackPenalty::SquaredFraction, OffTrackPenalty::AsPrinted] {
            assert_eq!(f(&record(4000.0, 0, false), penalty), 4000.0);
            // A spin costs a quarter.
            assert_eq!(f(&record(4000.0, 0, true), penalty), 3000.0);
        }
        // Half the steps off: 1 − 0.25·0.5² = 0.9375.
        let half = record(4000.0, 25_000, false);
        assert_eq!(f(&half, OffTrackPenalty::SquaredFraction), 3750.0);
        // As printed, 100 steps out of 50,000: 1 − 0.25·10⁴/5·10⁴ = 0.95; past 2√N
        // steps the fitness turns negative, and a car going backwards scores well.
        assert!((f(&record(4000.0, 100, false), OffTrackPenalty::AsPrinted) - 3800.0).abs() < 1e-9);
        assert!(f(&record(4000.0, 500, false), OffTrackPenalty::AsPrinted) < 0.0);
        assert!(f(&record(-3.0, 44_595, false), OffTrackPenalty::AsPrinted) > 29_000.0);
        assert!(
            f(
                &record(-3.0, 44_595, false),
                OffTrackPenalty::SquaredFraction
            ) < 0.0
        );
        // A broken-down simulation: no finite distance, a NaN score.
        let text = serde_json::to_string(&record(f64::NAN, 0, false)).unwrap();
        assert!(text.contains(r#""distance":null"#), "{text}");
        let back: EpisodeRecord = serde_json::from_str(&text).unwrap();
        assert!(f(&back, OffTrackPenalty::SquaredFraction).is_nan());
    }

    #[test]
    fn the_race_file_has_the_start_and_enough_laps() {
        let problem = CarRacing::new(&CarRacingConfig::default());
        let spec = problem.spec(Driver::Inferno, None, 812.5);
        let race = race_file(&spec);
        assert!(race.contains(r#"<attnum name="distance to start" val="812.5"/>"#));
        assert!(race.contains(r#"<attnum name="idx" val="1"/>"#));
        // 100 s at up to 100 m/s is under 5 laps; 7 are asked for.
        assert!(race.contains(r#"<attnum name="laps" val="7"/>"#), "{race}");
        assert!(driver_file().contains(r#"<attstr name="car name" val="car2-trb1"/>"#));
    }

    #[test]
    fn a_start_off_the_track_is_refused_before_torcs_starts() {
        let torcs = Torcs {
            libdir: "/nonexistent".into(),
            datadir: "/nonexistent".into(),
            module: "/nonexistent".into(),
        };
        let problem = CarRacing::new(&CarRacingConfig::default());
        for start in [TRACK_LENGTH, -1.0, 5000.0, f64::NAN] {
            let spec = problem.spec(Driver::Inferno, None, start);
            let e = torcs.episode(&spec, Duration::from_secs(1)).unwrap_err();
            assert!(e.why.contains("outside the track"), "{e}");
        }
        let e = torcs.findings();
        assert!(e.iter().all(|f| f.problem.is_some()));
        assert!(
            e[5].problem
                .as_ref()
                .unwrap()
                .contains("cargo build --release -p rone-torcs")
        );
    }
}
