//! The protocol over in-process ranks (threads, [`Local`]): the same bits as one thread,
//! a silent rank ending the run with a checkpoint that resumes to the uninterrupted
//! result, and a sweep spread over ranks. The same code runs over MPI in rone-cli's
//! tests under a real `mpirun`.

use rone::config::Experiment;
use rone::run::{Run, RunError};
use rone::sweep::Sweep;
use rone_mpi::transport::Local;
use rone_mpi::{Cluster, Transport, quit_all, serve};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

fn experiment(settings: &[&str]) -> Experiment {
    let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
    Experiment::load("", "test", &settings).unwrap()
}

/// best.json and generations.csv of the run in `dir`.
fn outputs(dir: &Path) -> (String, String) {
    let read = |name| std::fs::read_to_string(dir.join(name)).unwrap();
    (read("best.json"), read("generations.csv"))
}

/// Runs `experiment` in `dir` over `ranks` in-process ranks, the others serving over
/// `transports[1..]`; returns rank 0's result.
fn run_over(
    transports: &[impl Transport + Sync],
    experiment: &Experiment,
    dir: &Path,
    resume: bool,
) -> Result<rone::run::Summary, RunError> {
    std::thread::scope(|scope| {
        for transport in &transports[1..] {
            scope.spawn(move || serve(transport, None).unwrap());
        }
        let cluster =
            Cluster::start(&transports[0], experiment, None, Duration::from_secs(2)).unwrap();
        let result = Run::new(experiment)
            .episodes(&cluster)
            .resume(resume)
            .run(dir);
        quit_all(&transports[0]);
        result
    })
}

#[test]
fn runs_over_one_two_and_three_ranks_give_the_bits_of_one_thread() {
    for algorithm in [
        &["algorithm.name=xnes", "controller.hidden=3"][..],
        &[
            "algorithm.name=sss",
            "algorithm.parents=6",
            "controller.hidden=3",
        ],
        &["algorithm.name=neat", "algorithm.population=12"],
        // Restarts change λ between generations.
        &[
            "algorithm.name=cmaes",
            "algorithm.restarts=ipop",
            "algorithm.max_generations=3",
            "controller.hidden=2",
        ],
    ] {
        let mut settings = algorithm.to_vec();
        settings.extend(["method.budget=6000", "method.nee=10", "method.nve=40"]);
        let mut one_thread = settings.clone();
        one_thread.push("run.threads=1");
        let reference = tempfile::tempdir().unwrap();
        let e = experiment(&one_thread);
        Run::new(&e).run(reference.path()).unwrap();
        for (ranks, threads) in [(1, 1), (2, 1), (3, 2)] {
            let mut spread = settings.clone();
            let threads = format!("run.threads={threads}");
            spread.push(&threads);
            let e = experiment(&spread);
            let dir = tempfile::tempdir().unwrap();
            let summary = run_over(&Local::job(ranks), &e, dir.path(), false).unwrap();
            assert_eq!(summary.threads, ranks * e.threads, "{algorithm:?}");
            assert_eq!(
                outputs(dir.path()),
                outputs(reference.path()),
                "{algorithm:?} over {ranks} ranks differs from one thread"
            );
        }
    }
}

/// A rank that works normally until it has sent `sends` messages, then says nothing
/// more (as a hung rank or a lost node), while still reading what it is sent.
struct GoesSilent {
    rank: Local,
    sends_left: AtomicUsize,
}

impl Transport for GoesSilent {
    fn rank(&self) -> usize {
        self.rank.rank()
    }
    fn size(&self) -> usize {
        self.rank.size()
    }
    fn send(&self, to: usize, bytes: &[u8]) {
        let left = self.sends_left.load(Ordering::SeqCst);
        if left > 0 {
            self.sends_left.store(left - 1, Ordering::SeqCst);
            self.rank.send(to, bytes);
        }
    }
    fn try_receive(&self) -> Option<(usize, Vec<u8>)> {
        self.rank.try_receive()
    }
}

#[test]
fn a_silent_rank_ends_the_run_with_a_checkpoint_that_resumes_to_the_same_bits() {
    let settings = [
        "algorithm.name=xnes",
        "controller.hidden=3",
        "method.budget=8000",
        "method.nee=10",
        "method.nve=40",
        "run.threads=1",
        // No periodic checkpoint: the one the run leaves is the one it writes on losing
        // the rank.
        "run.checkpoint_every=0",
        "run.checkpoint_seconds=0",
    ];
    let e = experiment(&settings);
    let reference = tempfile::tempdir().unwrap();
    Run::new(&e).run(reference.path()).unwrap();

    let transports: Vec<GoesSilent> = Local::job(3)
        .into_iter()
        .map(|rank| GoesSilent {
            sends_left: AtomicUsize::new(if rank.rank() == 2 { 40 } else { usize::MAX }),
            rank,
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let error = run_over(&transports, &e, dir.path(), false).unwrap_err();
    let message = error.to_string();
    assert!(
        matches!(error, RunError::Interrupted { generations, .. } if generations > 0),
        "{message}"
    );
    assert!(
        message.contains("rank 2 has not answered for 2 s"),
        "{message}"
    );
    assert!(message.contains("--resume"), "{message}");
    assert!(started.elapsed() < Duration::from_secs(60));
    assert!(rone::checkpoint::Checkpoint::path(dir.path()).exists());

    // Resumed on one rank (here: its threads), the run ends as if never interrupted.
    Run::new(&e).resume(true).run(dir.path()).unwrap();
    assert_eq!(outputs(dir.path()), outputs(reference.path()));
}

#[test]
fn a_sweep_over_ranks_runs_each_run_once_and_skips_what_is_done() {
    let text = r#"
replications = 3
seed = 5
[set]
"method.budget" = 3000
"method.nee" = 5
"method.nve" = 20
"controller.hidden" = 3
[grid]
"algorithm.name" = ["xnes", "sss"]
"#;
    let sweep = Sweep::load(text, Path::new("test-sweep.toml")).unwrap();
    let whole = tempfile::tempdir().unwrap();
    sweep.run(whole.path(), 2).unwrap();
    let spread = tempfile::tempdir().unwrap();
    let over_ranks = |jobs| {
        let transports = Local::job(3);
        std::thread::scope(|scope| {
            for transport in &transports[1..] {
                scope.spawn(move || serve(transport, None).unwrap());
            }
            let report = rone_mpi::sweep::sweep(
                &transports[0],
                &sweep,
                spread.path(),
                jobs,
                false,
                None,
                Duration::from_secs(30),
            );
            quit_all(&transports[0]);
            report.unwrap()
        })
    };
    let report = over_ranks(1);
    assert_eq!((report.runs, report.ran, report.skipped), (6, 6, 0));
    for (run, _) in &sweep.runs {
        assert_eq!(
            outputs(&spread.path().join(&run.name)),
            outputs(&whole.path().join(&run.name)),
            "{} differs",
            run.name
        );
    }
    let again = over_ranks(2);
    assert_eq!((again.runs, again.ran, again.skipped), (6, 0, 6));
}
