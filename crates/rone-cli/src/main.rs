//! `rone`: the command-line tool. It parses arguments, calls the library and maps
//! errors to messages and exit codes; everything else lives in the `rone` crate.

use anyhow::Result;
use clap::builder::PossibleValuesParser;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rone::classic::{Classic, Task};
use rone::config::{Algorithm, AlgorithmConfig, ControllerConfig, Experiment};
use rone::eval::threads_or_cores;
use rone::functions::{Benchmark, Function};
use rone::net::NetworkKind;
use rone::problems::ProblemSection as _;
use rone::problems::car_racing::{CarRacing, CarRacingConfig, CarSetup, Gears, Torcs};
use rone::run::{GenerationRecord, Observer, Run, RunError, Start, prepare};
use rone::run_folder::RunFolder;
use rone::schedule::Budget;
use rone::sweep::{Shard, SlurmArray, Sweep, SweepError, SweepOptions};
use rone_mpi::{Cluster, Transport};
use rone_report::replay::write_page;
use rone_report::report::Report;
use rone_report::reproduce::{NetworkSetUp, Reproduction, Study, reproduce};
use rone_report::trace::{LapDriver, trace_lap};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// `eprintln!` that never panics: a message to a closed stderr is dropped.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

#[cfg(feature = "mpi")]
mod cluster;
#[cfg(test)]
mod docs;

/// Robust neuroevolution: evolve neural controllers that keep working when the
/// conditions change (Pagliuca & Nolfi's method).
#[derive(Parser)]
#[command(name = "rone", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evolve a controller: runs an experiment file, or the embedded default without one.
    Run(RunArgs),
    /// Post-evaluate a saved controller on fresh conditions of its problem; prints JSON.
    Eval {
        /// A controller file (rone-controller/1), such as a run's best.json.
        controller: PathBuf,
        /// Number of episodes.
        #[arg(long, default_value_t = 1000)]
        episodes: usize,
        /// Seed of the conditions (the stream ("eval", 0) of this seed).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Evaluation threads, 0 = one per core.
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Also print every episode: its conditions (in the order of "parameters"), its
        /// episode seed and its score.
        #[arg(long)]
        each: bool,
    },
    /// Run an algorithm on a standard test function for several seeds; prints JSON with
    /// each run's evaluations to the target and the median, min and max over solved runs.
    Functions(FunctionsArgs),
    /// The classic protocol: runs an algorithm until it solves the classic double pole
    /// with velocities (dpv), without (dpnv), or XOR (xor); prints JSON with each run's
    /// evaluations to solve and generalisation, and the mean and median over solved runs.
    Classic(ClassicArgs),
    /// Run a sweep: a grid of experiment settings × replications, in parallel, skipping
    /// finished runs and redoing interrupted ones; prints JSON with what it did.
    Sweep(SweepArgs),
    /// Reproduce one of the paper's studies (table1: methods × F; table2: methods × NEE;
    /// fig6, fig7, fig8: each method with its best F and NEE, one study with one folder;
    /// car: Table 3 and Figure 9 in TORCS, with Inferno; swarm: Figure 10) at any scale of
    /// its budget: runs the sweep, then writes its report beside the paper's numbers.
    Reproduce {
        /// The study: table1, table2, fig6, fig7, fig8, car or swarm.
        study: Study,
        /// Multiplies every run's budget (1.0 = the paper's: 32·10⁶ episodes, 10⁶ for
        /// car, 1.5·10⁶ for swarm).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Runs per cell (default: the paper's, 40; 20 for car, 30 for swarm).
        #[arg(long)]
        replications: Option<usize>,
        /// The results folder (default: studies/STUDY-scaleSCALE, the study being
        /// table1, table2, figures, car or swarm; with --network rone or paper,
        /// studies/STUDY-rone-network-scaleSCALE or STUDY-paper-network-scaleSCALE).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs at a time, 0 = one per core.
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Compare only the cells that differ in this key alone (as in
        /// method.frequency); default: every pair.
        #[arg(long, value_name = "KEY")]
        compare: Option<String>,
        /// A run folder that holds a run of another experiment is moved aside (to
        /// NAME.foreign) and the run run again; without it, the study stops and names it.
        #[arg(long)]
        redo_foreign: bool,
        /// The set-up of every method but NEAT: by-method (each method with the set-up
        /// that reproduces its row: CMA-ES with the paper's network, SSS with rone's and
        /// weights in ±1, xNES and sNES with rone's; docs/networks.md), rone (tanh
        /// units, a bias per neuron, SSS in ±8) or paper (logistic units, a bias input,
        /// actions centred on 0.5, as examples/<problem>-paper-network.toml; SSS in ±8).
        #[arg(long, default_value = "by-method")]
        network: NetworkSetUp,
    },
    /// Watch an episode of a saved controller: writes one self-contained HTML page that
    /// animates it (the swarm in its arena, or the cart and poles), with play, pause,
    /// speed, a time slider and the score over time.
    Replay {
        /// A controller file (a run's best.json) of the swarm or the double pole.
        controller: PathBuf,
        /// The episode: the first of `rone eval --seed S`'s conditions.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The page to write.
        #[arg(long, default_value = "replay.html")]
        out: PathBuf,
    },
    /// Car racing in TORCS 1.3.7: check what it needs, race Inferno, trace a lap.
    Torcs {
        #[command(subcommand)]
        command: TorcsCommand,
    },
    /// Write a sweep folder's report: report.md (the table per cell, with mean, median
    /// and IQR, and the pairwise Mann-Whitney U tests, Bonferroni-corrected) and
    /// report.json (every number), and the figures (box plot, best so far, when the best
    /// was found) as SVG and PNG.
    Report {
        /// The sweep's results folder.
        dir: PathBuf,
        /// Compare only the cells that differ in this key alone (as in
        /// method.frequency); default: every pair.
        #[arg(long, value_name = "KEY")]
        compare: Option<String>,
    },
}

/// `rone torcs …`.
#[derive(Subcommand)]
enum TorcsCommand {
    /// Say what car racing needs and whether it is here, in plain words; if all is
    /// there, race Inferno for 10 simulated seconds to show that TORCS runs.
    Check,
    /// Race TORCS's stock Inferno robot (driver 4, car2-trb1, its own setup) from the
    /// starts `rone eval --seed S --episodes N` uses; prints JSON with every episode
    /// and the mean fitness.
    Baseline {
        /// The robot: inferno.
        #[arg(long, default_value = "inferno")]
        driver: String,
        /// Number of episodes.
        #[arg(long, default_value_t = 25)]
        episodes: usize,
        /// Seed of the starts (as `rone eval --seed`).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Gears: paper (the paper's rule, as its Inferno) or own (Inferno's stock gears).
        #[arg(long, default_value = "paper")]
        gears: String,
        /// Physics steps of 2 ms per episode.
        #[arg(long, default_value_t = 50_000)]
        steps: u64,
        /// The car's setup: inferno (Inferno's own) or default (the car's).
        #[arg(long, default_value = "inferno")]
        setup: String,
        /// Litres of fuel at the start (default: what Inferno loads for the race);
        /// with --setup inferno.
        #[arg(long)]
        fuel: Option<f64>,
        /// TORCS processes at a time, 0 = one per core.
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Draw one lap: the track's edges and the car's trajectory coloured by speed, as
    /// lap.svg and lap.png (and the trace, lap.csv), for a controller or for Inferno.
    Trace {
        /// A car-racing controller file (a run's best.json); leave out with --inferno.
        controller: Option<PathBuf>,
        /// Trace Inferno instead.
        #[arg(long)]
        inferno: bool,
        /// Start position along the track, m.
        #[arg(long, default_value_t = 0.0)]
        start: f64,
        /// Output folder (default: the controller's folder, or the current one).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The arguments of `rone sweep`.
#[derive(clap::Args)]
struct SweepArgs {
    /// The sweep file (TOML).
    sweep: PathBuf,
    /// The results folder (default: sweeps/<sweep file's name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs at a time, 0 = one per core (with --slurm: the cores of each array task,
    /// 0 = 1).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Run only the share K/N of the runs (those whose index is K modulo N), so that N
    /// processes, on any machines sharing the folder, run the sweep between them.
    #[arg(long, value_name = "K/N", conflicts_with = "slurm")]
    shard: Option<Shard>,
    /// Run nothing: prepare the folder and write into it sweep.sbatch, a Slurm batch
    /// script that runs the sweep as TASKS array tasks, one shard each.
    #[arg(long, value_name = "TASKS")]
    slurm: Option<usize>,
    /// With --slurm: each array task's wall-time limit, as Slurm writes it.
    #[arg(long, default_value = "24:00:00", requires = "slurm")]
    time: String,
    /// A run folder that holds a run of another experiment is moved aside (to
    /// NAME.foreign) and the run run again; without it, the sweep stops and names it.
    #[arg(long)]
    redo_foreign: bool,
}

/// The arguments of `rone classic`.
#[derive(clap::Args)]
struct ClassicArgs {
    /// The task: dpv, dpnv or xor.
    task: Task,
    /// The algorithm (its `algorithm.name`).
    #[arg(long, default_value = "neat", value_parser = algorithm_names(Algorithm::NAMES.iter().copied()))]
    algorithm: String,
    /// Independent runs; run r has the seed S + r.
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// The seed S of run 0.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Evaluations allowed per run.
    #[arg(long, default_value_t = 1_000_000)]
    max_evals: u64,
    /// The network the vector algorithms evolve: feed-forward, elman, fully-recurrent or
    /// lstm (NEAT grows its own). Default: the task's (dpv: a perceptron, feed-forward
    /// with 0 hidden; dpnv: fully-recurrent with 2 hidden; xor: feed-forward with 2).
    #[arg(long)]
    kind: Option<NetworkKind>,
    /// Its hidden neurons (default: the task's).
    #[arg(long)]
    hidden: Option<i64>,
    /// Sets an algorithm key, e.g. --set population=1000.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    settings: Vec<String>,
}

/// The algorithms `names` as the values of `--algorithm`, with their summaries as help.
fn algorithm_names(names: impl IntoIterator<Item = &'static str>) -> PossibleValuesParser {
    PossibleValuesParser::new(names.into_iter().map(|name| {
        clap::builder::PossibleValue::new(name).help(Algorithm::summary(name).unwrap_or_default())
    }))
}

/// The arguments of `rone functions`.
#[derive(clap::Args)]
struct FunctionsArgs {
    /// The algorithm (its `algorithm.name`).
    #[arg(long, default_value = "cmaes", value_parser = algorithm_names(Algorithm::VECTOR_ALGORITHMS.iter().map(|&(name, _)| name)))]
    algorithm: String,
    /// The function: sphere, ellipsoid (condition 1e6), rosenbrock or rastrigin.
    #[arg(long, default_value = "sphere")]
    function: Function,
    /// The dimension n.
    #[arg(long, default_value_t = 10)]
    dim: usize,
    /// Independent runs; run r has the seed S + r.
    #[arg(long, default_value_t = 25)]
    runs: usize,
    /// A run is solved when its best value is at most this.
    #[arg(long, default_value_t = 1e-8)]
    target: f64,
    /// Evaluations allowed per run.
    #[arg(long, default_value_t = 100_000)]
    max_evals: u64,
    /// Start every run at x0·(1, …, 1) (default: the algorithm's own initialisation).
    #[arg(long, allow_negative_numbers = true)]
    x0: Option<f64>,
    /// The initial step size (the same as --set sigma0=V).
    #[arg(long)]
    sigma0: Option<f64>,
    /// The seed S of run 0.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Sets an algorithm key, e.g. --set variant=lab or --set active=true.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    settings: Vec<String>,
}

/// The arguments of `rone run`.
#[derive(clap::Args)]
struct RunArgs {
    /// The experiment file (TOML); without it, the embedded default
    /// (examples/default.toml).
    experiment: Option<PathBuf>,
    /// The run folder to create (default: runs/EXPERIMENT-seedN, numbered if taken).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the interrupted run in this folder from its last checkpoint, with the
    /// experiment of its config.toml (only --threads, --quiet may be given with it).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["experiment", "out", "seed", "overrides", "force"])]
    resume: Option<PathBuf>,
    /// The master seed (the same as --set run.seed=N), from 0 to 2^63 − 1.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    seed: Option<u64>,
    /// Evaluation threads, 0 = one per core (the same as --set run.threads=N).
    #[arg(long)]
    threads: Option<usize>,
    /// Overrides a key of the experiment file, e.g. --set method.budget=200000.
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    overrides: Vec<String>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// Replace the run folder if it exists and is a rone run folder (holding nothing
    /// but a run's own files).
    #[arg(long)]
    force: bool,
}

/// The exit status of a run or sweep stopped by SIGINT or SIGTERM after a checkpoint:
/// EX_TEMPFAIL of sysexits.h, "try again later", since resuming finishes it.
const STOPPED: u8 = 75;

/// A flag that SIGINT, SIGTERM and SIGHUP set, so that a run stops at the end of its generation
/// with a checkpoint; a second signal ends the process at once (exit status 128 + the
/// signal's number) or, if it is writing a file, as soon as the file is whole, which
/// leaves the last checkpoint valid and no temporary behind. A thread says on the
/// terminal what the stop will do.
fn stop_on_signals() -> Result<&'static AtomicBool> {
    stop_flag(true)
}

/// Set once a run has spent its budget ([`Observer::finishing`]): a stop then waits for
/// its final post-evaluation and test, and the run ends with its summary.
static FINISHING: AtomicBool = AtomicBool::new(false);

/// [`stop_on_signals`], saying on the terminal what the stop will do if `say`.
fn stop_flag(say: bool) -> Result<&'static AtomicBool> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    static STOP: AtomicBool = AtomicBool::new(false);
    // Registered once: a second handler would end the process on the first signal.
    static REGISTERED: std::sync::OnceLock<std::io::Result<()>> = std::sync::OnceLock::new();
    let registered = REGISTERED.get_or_init(|| {
        // SIGHUP: the terminal of an interactive run was closed.
        for signal in [SIGINT, SIGTERM, SIGHUP] {
            let handler = move || {
                if STOP.swap(true, Ordering::SeqCst) {
                    rone::files::exit_after_writes(128 + signal);
                }
            };
            // SAFETY: the handler only touches atomics and calls `_exit`, both
            // async-signal-safe.
            unsafe { signal_hook::low_level::register(signal, handler) }?;
        }
        if say {
            std::thread::spawn(|| {
                while !STOP.load(Ordering::SeqCst) {
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
                if FINISHING.load(Ordering::SeqCst) {
                    say!(
                        "\nthe budget is spent: the run ends when its final test does, with its \
                         summary; a second signal stops at once, and resuming then repeats the test"
                    );
                } else {
                    say!(
                        "\nstopping at the end of this generation, with a checkpoint (a run in its \
                         final test ends with its summary instead; a second signal stops at once)"
                    );
                }
            });
        }
        Ok(())
    });
    if let Err(e) = registered {
        anyhow::bail!("cannot handle signals: {e}");
    }
    Ok(&STOP)
}

/// How long a rank of an MPI job that owes rank 0 work may say nothing before the run
/// or sweep ends with a message naming it: `RONE_RANK_TIMEOUT` seconds, 60 by default
/// (a rank at work says it is alive every second, however long its episodes).
fn rank_timeout() -> Result<std::time::Duration> {
    const NAME: &str = "RONE_RANK_TIMEOUT";
    match std::env::var(NAME) {
        Err(std::env::VarError::NotPresent) => Ok(std::time::Duration::from_secs(60)),
        Ok(text) => match text.trim().parse::<u64>() {
            Ok(seconds @ 2..=604_800) => Ok(std::time::Duration::from_secs(seconds)),
            _ => anyhow::bail!(
                "{NAME}={text:?}: a whole number of seconds, from 2 to 604800 (a week)"
            ),
        },
        Err(e) => anyhow::bail!("{NAME}: {e}"),
    }
}

/// The error of a run or sweep, or none if it was stopped by a signal (said on stderr).
fn stopped_or(result: Result<()>) -> Result<Option<u8>> {
    match result {
        Err(e)
            if matches!(e.downcast_ref(), Some(RunError::Stopped { .. }))
                || matches!(e.downcast_ref(), Some(SweepError::Stopped { .. })) =>
        {
            say!("{e}");
            Ok(Some(STOPPED))
        }
        other => other.map(|()| None),
    }
}

/// A progress bar on the terminal: generation, episodes/budget, best performance, ETA.
struct Progress(ProgressBar);

impl Observer for Progress {
    fn finishing(&mut self) {
        FINISHING.store(true, Ordering::SeqCst);
        self.0
            .set_message("the budget is spent: the final post-evaluation and test");
    }

    fn generation(&mut self, record: &GenerationRecord, budget: &Budget) {
        self.0.set_length(budget.limit());
        self.0.set_position(budget.used());
        self.0.set_message(match record.best_performance {
            Some(p) => format!("gen {}  best performance {p:.4}", record.generation),
            None => format!(
                "gen {}  best fitness {:.4}",
                record.generation, record.best_fitness
            ),
        });
    }
}

fn run_command(args: RunArgs, ranks: Option<&dyn Transport>) -> Result<()> {
    let RunArgs {
        experiment,
        out,
        resume,
        seed,
        threads,
        mut overrides,
        quiet,
        force,
    } = args;
    overrides.extend(seed.map(|s| format!("run.seed={s}")));
    overrides.extend(threads.map(|t| format!("run.threads={t}")));
    let start = match &resume {
        Some(dir) => Start::Resume(dir),
        None => Start::New {
            experiment: experiment.as_deref(),
            out: out.as_deref(),
            force,
        },
    };
    match prepare(start, &overrides)? {
        Some(prepared) => {
            if !prepared.removed.is_empty() {
                let names: Vec<String> = prepared
                    .removed
                    .iter()
                    .map(|f| {
                        f.file_name()
                            .unwrap_or_default()
                            .to_string_lossy()
                            .into_owned()
                    })
                    .collect();
                say!(
                    "{}: --force removed the run it held ({}) to start a new one",
                    prepared.folder.path().display(),
                    names.join(", ")
                );
            }
            for notice in &prepared.notices {
                say!("{notice}");
            }
            run_experiment(
                &prepared.experiment,
                &prepared.folder,
                quiet,
                prepared.resume,
                ranks,
            )
        }
        None => {
            let dir = resume.expect("only a resumed run can be finished already");
            say!("{}: the run is already finished", dir.display());
            Ok(())
        }
    }
}

/// Runs (or with `resume`, continues) `experiment` in `out` with a progress bar unless
/// `quiet`, stopping with a checkpoint on SIGINT or SIGTERM; its episodes on this
/// process's threads, or over the ranks of an MPI job (this being rank 0).
fn run_experiment(
    experiment: &Experiment,
    folder: &RunFolder,
    quiet: bool,
    resume: bool,
    ranks: Option<&dyn Transport>,
) -> Result<()> {
    let out = folder.path();
    let stop = stop_on_signals()?;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(experiment.budget)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}  ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut progress = Progress(bar);
    let cluster = match ranks {
        Some(transport) => Some(Cluster::start(
            transport,
            experiment,
            Some(stop),
            rank_timeout()?,
        )?),
        None => None,
    };
    let mut run = Run::new(experiment)
        .observer(&mut progress)
        .resume(resume)
        .stop_when(stop);
    if let Some(cluster) = &cluster {
        run = run.episodes(cluster);
    }
    let result = run.run_in(folder);
    let traffic = ranks.zip(cluster).map(|(t, c)| (t.size(), c.traffic()));
    progress.0.finish_and_clear();
    let summary = result?;
    if let (Some((ranks, traffic)), false) = (traffic, quiet) {
        let per = |bytes: u64| bytes / summary.generations.max(1);
        say!(
            "{ranks} ranks, {} threads: rank 0 sent {} and received {} bytes a generation",
            summary.threads,
            per(traffic.sent),
            per(traffic.received)
        );
    }
    if !quiet {
        say!(
            "{}: {} generations, {} episodes; best performance {:.4} (generation {}){}",
            out.display(),
            summary.generations,
            summary.evaluations,
            summary.best_performance,
            summary.best_generation,
            summary.test.map_or(String::new(), |t| format!(
                ", test score {:.4} on {} fresh episodes",
                t.mean, t.episodes
            ))
        );
    }
    Ok(())
}

fn eval_command(path: &Path, episodes: usize, seed: u64, threads: usize, each: bool) -> Result<()> {
    let evaluation = rone::controller::evaluate(path, episodes, seed, threads, each)?;
    emit(&serde_json::to_string_pretty(&evaluation)?)?;
    Ok(())
}

/// Checks `--runs` of `rone functions` and `rone classic`: from 1 to a sweep's most.
fn check_runs(runs: usize) -> Result<()> {
    anyhow::ensure!(
        (1..=rone::sweep::MAX_RUNS).contains(&runs),
        "--runs {runs}: from 1 to {}",
        rone::sweep::MAX_RUNS
    );
    Ok(())
}

fn functions_command(args: FunctionsArgs) -> Result<()> {
    anyhow::ensure!(args.dim >= 1, "--dim must be at least 1");
    check_runs(args.runs)?;
    anyhow::ensure!(args.target.is_finite(), "--target must be a finite number");
    anyhow::ensure!(
        args.x0.is_none_or(f64::is_finite),
        "--x0 must be a finite number"
    );
    let mut settings = args.settings;
    // `{:?}` writes a float as TOML reads it (1e308, not 309 digits).
    settings.extend(args.sigma0.map(|s| format!("sigma0={s:?}")));
    let origin = "the command line";
    let algorithm = AlgorithmConfig::from_settings(&args.algorithm, &settings, origin)?
        .resolve(args.dim, origin)?;
    let report = Benchmark {
        algorithm,
        function: args.function,
        dim: args.dim,
        runs: args.runs,
        target: args.target,
        max_evaluations: args.max_evals,
        x0: args.x0,
        seed: args.seed,
    }
    .run()?;
    emit(&serde_json::to_string_pretty(&report)?)?;
    Ok(())
}

fn classic_command(args: ClassicArgs) -> Result<()> {
    check_runs(args.runs)?;
    let origin = "the command line";
    let default = args.task.default_controller();
    let controller = ControllerConfig {
        kind: args.kind.unwrap_or(default.kind),
        hidden: args.hidden.unwrap_or(default.hidden),
        ..default
    };
    let algorithm = AlgorithmConfig::from_settings(&args.algorithm, &args.settings, origin)?;
    let report = Classic::new(
        args.task,
        &algorithm,
        &controller,
        args.runs,
        args.seed,
        args.max_evals,
        origin,
    )?
    .run();
    emit(&serde_json::to_string_pretty(&report)?)?;
    Ok(())
}

fn sweep_command(args: SweepArgs, ranks: Option<&dyn Transport>) -> Result<()> {
    let jobs = threads_or_cores(args.jobs).map_err(|e| anyhow::anyhow!("--jobs: {e}"))?;
    let sweep = Sweep::read(&args.sweep)?;
    let out = args
        .out
        .unwrap_or_else(|| Sweep::default_folder(&args.sweep));
    if let Some(transport) = ranks {
        if args.shard.is_some() || args.slurm.is_some() {
            anyhow::bail!(
                "under mpirun a sweep spreads over the ranks; --shard and --slurm are for \
                 sweeps without MPI"
            );
        }
        let report = rone_mpi::sweep::sweep(
            transport,
            &sweep,
            &out,
            jobs,
            args.redo_foreign,
            Some(stop_on_signals()?),
            rank_timeout()?,
        )?;
        emit(&serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    if let Some(tasks) = args.slurm {
        let script = sweep.write_slurm_script(&SlurmArray {
            rone: &std::env::current_exe()?,
            sweep: &std::path::absolute(&args.sweep)?,
            out: &std::path::absolute(&out)?,
            tasks,
            cpus: args.jobs.max(1),
            time: &args.time,
        })?;
        say!(
            "{}: submit with: sbatch {}",
            script.display(),
            script.display()
        );
        return Ok(());
    }
    let report = sweep.run_shard(
        &out,
        &SweepOptions {
            jobs,
            shard: args.shard.unwrap_or(Shard::WHOLE),
            stop: Some(stop_on_signals()?),
            redo_foreign: args.redo_foreign,
        },
    )?;
    emit(&serde_json::to_string_pretty(&report)?)?;
    Ok(())
}

fn reproduce_command(options: &Reproduction) -> Result<()> {
    let done = reproduce(options, Some(stop_on_signals()?))?;
    say!(
        "{}: {} runs ({} already finished)",
        done.folder.display(),
        done.sweep.runs,
        done.sweep.skipped
    );
    say_report(&done.folder, &done.report);
    Ok(())
}

fn report_command(dir: &Path, compare: Option<&str>) -> Result<()> {
    let report = Report::of(dir, compare)?;
    report.write(dir)?;
    say_report(dir, &report);
    Ok(())
}

/// Says on stderr where the report of `dir` is and what it holds.
fn say_report(dir: &Path, report: &Report) {
    let missing: usize = report.rows.iter().map(|r| r.missing.len()).sum();
    say!(
        "{}: {} cells, {} comparisons{}",
        dir.join("report.md").display(),
        report.rows.len(),
        report.comparisons.len(),
        if missing > 0 {
            format!("; {missing} runs not finished, left out")
        } else {
            String::new()
        }
    );
}

fn replay_command(path: &Path, seed: u64, out: &Path) -> Result<()> {
    let frames = write_page(path, seed, out)?;
    say!("{}: {frames} frames", out.display());
    Ok(())
}

fn torcs_command(command: TorcsCommand) -> Result<()> {
    match command {
        TorcsCommand::Check => {
            let torcs = Torcs::from_environment();
            let findings = torcs.findings();
            for f in &findings {
                match &f.problem {
                    None => emit(&format!("ok       {} ({})", f.what, f.path.display()))?,
                    Some(fix) => emit(&format!(
                        "MISSING  {} ({}): {fix}",
                        f.what,
                        f.path.display()
                    ))?,
                }
            }
            let missing = findings.iter().filter(|f| f.problem.is_some()).count();
            anyhow::ensure!(
                missing == 0,
                "{missing} of {} things are missing",
                findings.len()
            );
            let record = CarRacing::trial_race()?;
            emit(&format!(
                "ok       TORCS races: Inferno drove {:.1} m in 10 simulated seconds",
                record.distance
            ))
        }
        TorcsCommand::Baseline {
            driver,
            episodes,
            seed,
            gears,
            steps,
            setup,
            fuel,
            threads,
        } => {
            anyhow::ensure!(
                driver == "inferno",
                "--driver {driver}: the only baseline driver is inferno"
            );
            anyhow::ensure!(
                (1..=rone::config::MAX_EPISODES as usize).contains(&episodes),
                "--episodes {episodes}: from 1 to {}",
                rone::config::MAX_EPISODES
            );
            let gears = rone::config::from_name(
                "--gears",
                &[("paper", Gears::Paper), ("own", Gears::Own)],
                &gears,
            )
            .map_err(anyhow::Error::msg)?;
            let setup = rone::config::from_name(
                "--setup",
                &[
                    ("inferno", CarSetup::Inferno),
                    ("default", CarSetup::Default),
                ],
                &setup,
            )
            .map_err(anyhow::Error::msg)?;
            if let Some(litres) = fuel {
                anyhow::ensure!(
                    litres > 0.0 && litres <= 85.0,
                    "--fuel {litres}: expected litres in (0, 85], the tank of car2-trb1"
                );
                anyhow::ensure!(
                    setup == CarSetup::Inferno,
                    "--fuel: the car's default setup keeps its own fuel; use it with --setup inferno"
                );
            }
            let config = CarRacingConfig {
                episode_steps: steps,
                setup,
                ..CarRacingConfig::default()
            };
            config.validate().map_err(|invalid| {
                anyhow::anyhow!(
                    "--{} {}: expected {}",
                    invalid.key,
                    invalid.value,
                    invalid.expected
                )
            })?;
            let baseline = CarRacing::new(&config).inferno_baseline(
                episodes,
                seed,
                gears,
                fuel,
                threads_or_cores(threads).map_err(|e| anyhow::anyhow!("--threads: {e}"))?,
            )?;
            emit(&serde_json::to_string_pretty(&baseline)?)?;
            Ok(())
        }
        TorcsCommand::Trace {
            controller,
            inferno,
            start,
            out,
        } => {
            let driver = match (&controller, inferno) {
                (Some(path), false) => LapDriver::Controller(path),
                (None, true) => LapDriver::Inferno,
                _ => anyhow::bail!("give a controller file or --inferno, not both"),
            };
            let lap = trace_lap(driver, start, out.as_deref())?;
            say!(
                "{}: {} raced {:.1} m ({} laps), top speed {:.0} km/h",
                lap.png.display(),
                lap.who,
                lap.distance,
                lap.laps,
                lap.top_speed
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let command = Cli::parse().command;
    #[cfg(feature = "mpi")]
    if cluster::launched_by_mpi() {
        return cluster::main(command);
    }
    exit_status(execute(command, None))
}

/// Runs `command`, `rone run` and `rone sweep` over `ranks` when given (this being rank
/// 0 of an MPI job); `Some(status)`: stopped by a signal, with a checkpoint.
fn execute(command: Command, ranks: Option<&dyn Transport>) -> Result<Option<u8>> {
    let stoppable = matches!(
        command,
        Command::Run(_) | Command::Sweep(_) | Command::Reproduce { .. }
    );
    let result = match command {
        Command::Run(args) => run_command(args, ranks),
        Command::Eval {
            controller,
            episodes,
            seed,
            threads,
            each,
        } => eval_command(&controller, episodes, seed, threads, each),
        Command::Functions(args) => functions_command(args),
        Command::Classic(args) => classic_command(args),
        Command::Sweep(args) => sweep_command(args, ranks),
        Command::Torcs { command } => torcs_command(command),
        Command::Replay {
            controller,
            seed,
            out,
        } => replay_command(&controller, seed, &out),
        Command::Report { dir, compare } => report_command(&dir, compare.as_deref()),
        Command::Reproduce {
            study,
            scale,
            replications,
            out,
            jobs,
            compare,
            redo_foreign,
            network,
        } => reproduce_command(&Reproduction {
            study,
            scale,
            replications,
            out,
            jobs,
            compare,
            redo_foreign,
            network,
        }),
    };
    if stoppable {
        stopped_or(result)
    } else {
        result.map(|()| None)
    }
}

/// Writes `text` and a line end to stdout; if its reader has gone (a closed pipe, as
/// `rone eval … | head` leaves), the rest is dropped quietly.
fn emit(text: &str) -> Result<()> {
    use std::io::Write as _;
    match writeln!(std::io::stdout().lock(), "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}")),
    }
}

/// The exit status of a command's result, its error said on stderr.
fn exit_status(result: Result<Option<u8>>) -> ExitCode {
    match result {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(status)) => ExitCode::from(status),
        Err(error) => {
            say_error(&error);
            ExitCode::FAILURE
        }
    }
}

/// Says `error` on stderr: the chain of causes, each once (many errors already print
/// their cause).
fn say_error(error: &anyhow::Error) {
    let mut message = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !message.contains(&cause) {
            message = format!("{message}: {cause}");
        }
    }
    say!("error: {message}");
}
