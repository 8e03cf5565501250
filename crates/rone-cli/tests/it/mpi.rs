//! The binary under a real `mpirun` (Open MPI), built with the `mpi` feature:
//! `cargo test -p rone-cli --features mpi`. Runs over 2 and 3 ranks write the bits of
//! one thread, a sweep spreads over the ranks and skips what is done, and a rank killed
//! mid-run ends the run at once with a checkpoint that resumes, on other ranks, to the
//! uninterrupted result.

use crate::common::{rone, stderr, write_small_grid};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `mpirun -np RANKS rone ARGS` in `cwd` (as root too, and on more ranks than cores).
fn mpirun(ranks: usize) -> Command {
    let mut command = Command::new("mpirun");
    command
        .args(["--allow-run-as-root", "--oversubscribe", "-np"])
        .arg(ranks.to_string())
        .arg(env!("CARGO_BIN_EXE_rone"));
    command
}

fn mpirun_output(ranks: usize, args: &[&str], cwd: &Path) -> Output {
    mpirun(ranks)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("mpirun runs (Debian: apt-get install openmpi-bin)")
}

/// best.json and generations.csv of the run folder `dir`.
fn outputs(dir: &Path) -> (String, String) {
    let read = |name| std::fs::read_to_string(dir.join(name)).unwrap();
    (read("best.json"), read("generations.csv"))
}

fn with_settings<'a>(args: &[&'a str], settings: &[&'a str]) -> Vec<&'a str> {
    let mut all = args.to_vec();
    for setting in settings {
        all.extend(["--set", setting]);
    }
    all
}

#[test]
fn runs_over_two_and_three_ranks_write_the_bits_of_one_thread() {
    let dir = tempfile::tempdir().unwrap();
    for (name, algorithm) in [
        ("xnes", &["algorithm.name=xnes", "controller.hidden=3"][..]),
        (
            "sss",
            &[
                "algorithm.name=sss",
                "algorithm.parents=6",
                "controller.hidden=3",
            ],
        ),
        ("neat", &["algorithm.name=neat", "algorithm.population=12"]),
    ] {
        let mut settings = algorithm.to_vec();
        settings.extend(["method.budget=6000", "method.nee=10", "method.nve=40"]);
        let reference = format!("{name}-threads");
        let ran = rone(
            &with_settings(
                &["run", "-q", "--threads", "1", "--out", &reference],
                &settings,
            ),
            dir.path(),
        );
        assert!(ran.status.success(), "{}", stderr(&ran));
        for ranks in [2, 3] {
            let out = format!("{name}-{ranks}-ranks");
            let ran = mpirun_output(
                ranks,
                &with_settings(&["run", "-q", "--threads", "1", "--out", &out], &settings),
                dir.path(),
            );
            assert!(ran.status.success(), "{}", stderr(&ran));
            assert_eq!(
                outputs(&dir.path().join(&out)),
                outputs(&dir.path().join(&reference)),
                "{name} over {ranks} ranks differs from one thread"
            );
            let summary = std::fs::read_to_string(dir.path().join(&out).join("summary.json"));
            assert!(
                summary.unwrap().contains(&format!("\"threads\": {ranks}")),
                "{name}: the summary counts every rank's thread"
            );
        }
    }
}

#[test]
fn a_sweep_over_ranks_runs_every_run_and_then_skips_them() {
    let dir = tempfile::tempdir().unwrap();
    write_small_grid(dir.path(), ["xnes", "sss"]);
    let whole = rone(&["sweep", "grid.toml", "--out", "whole"], dir.path());
    assert!(whole.status.success(), "{}", stderr(&whole));
    let report = |output: &Output| -> serde_json::Value {
        assert!(output.status.success(), "{}", stderr(output));
        serde_json::from_slice(&output.stdout).unwrap()
    };
    let spread = report(&mpirun_output(
        3,
        &["sweep", "grid.toml", "--out", "spread"],
        dir.path(),
    ));
    assert_eq!(
        (spread["runs"].as_u64(), spread["ran"].as_u64()),
        (Some(4), Some(4))
    );
    for name in ["c000-r00", "c000-r01", "c001-r00", "c001-r01"] {
        assert_eq!(
            outputs(&dir.path().join("spread").join(name)),
            outputs(&dir.path().join("whole").join(name)),
            "{name} differs"
        );
    }
    let again = report(&mpirun_output(
        2,
        &["sweep", "grid.toml", "--out", "spread"],
        dir.path(),
    ));
    assert_eq!(
        (again["skipped"].as_u64(), again["ran"].as_u64()),
        (Some(4), Some(0))
    );
    // Shards are for sweeps without MPI.
    let sharded = mpirun_output(
        2,
        &["sweep", "grid.toml", "--out", "spread", "--shard", "0/2"],
        dir.path(),
    );
    assert!(!sharded.status.success());
    assert!(stderr(&sharded).contains("--shard"), "{}", stderr(&sharded));
}

/// The pid of the `rone` process that is rank `rank` of the MPI job started from `cwd`.
fn pid_of_rank(rank: usize, cwd: &Path) -> Option<u32> {
    let wanted = format!("OMPI_COMM_WORLD_RANK={rank}");
    let rone = std::fs::canonicalize(env!("CARGO_BIN_EXE_rone")).ok()?;
    let cwd = std::fs::canonicalize(cwd).ok()?;
    std::fs::read_dir("/proc").ok()?.find_map(|entry| {
        let pid: u32 = entry.ok()?.file_name().to_str()?.parse().ok()?;
        let ours = std::fs::read_link(format!("/proc/{pid}/exe")).ok()? == rone
            && std::fs::read_link(format!("/proc/{pid}/cwd")).ok()? == cwd;
        let environ = std::fs::read(format!("/proc/{pid}/environ")).ok()?;
        let has_rank = environ.split(|&b| b == 0).any(|v| v == wanted.as_bytes());
        (ours && has_rank).then_some(pid)
    })
}

#[test]
fn a_killed_rank_stops_the_run_at_once_and_its_checkpoint_resumes_to_the_same_bits() {
    // mpirun notices the death, names the rank and ends the job; rank 0, told by its
    // SIGTERM, checkpoints the run as it was before the generation.
    let said = interrupt_rank(2, libc::SIGKILL);
    assert!(
        said.contains("rank 2"),
        "the message names the rank: {said}"
    );
}

#[test]
fn a_hung_rank_ends_the_run_after_the_silence_limit_and_its_checkpoint_resumes() {
    // A stopped process answers nothing and dies of nothing: rank 0's silence limit
    // finds it.
    let said = interrupt_rank(1, libc::SIGSTOP);
    assert!(
        said.contains("rank 1 has not answered for 3 s"),
        "the message names the rank: {said}"
    );
}

/// An `mpirun` that is ended, with its ranks, if the test fails before it ends.
struct Job(std::process::Child);

impl Drop for Job {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            // mpirun ends its ranks on SIGTERM (with SIGKILL for those that do not end).
            unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
            let asked = Instant::now();
            while self.0.try_wait().ok().flatten().is_none() {
                if asked.elapsed() > Duration::from_secs(20) {
                    let _ = self.0.kill();
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.0.wait();
        }
    }
}

/// Sends `signal` to rank `rank` of a three-rank run a hundred generations in, checks
/// that the run ends within a minute with a checkpoint and a message saying how to
/// resume, resumes it on two ranks and checks the bits against an uninterrupted run on
/// one thread; returns what the interrupted run said.
fn interrupt_rank(rank: usize, signal: i32) -> String {
    let dir = tempfile::tempdir().unwrap();
    let settings = ["method.budget=400000", "run.checkpoint_every=1"];
    let reference = rone(
        &with_settings(
            &["run", "-q", "--threads", "1", "--out", "reference"],
            &settings,
        ),
        dir.path(),
    );
    assert!(reference.status.success(), "{}", stderr(&reference));

    let mut job = Job(mpirun(3)
        .args(with_settings(
            &["run", "-q", "--threads", "1", "--out", "interrupted"],
            &settings,
        ))
        .env("RONE_RANK_TIMEOUT", "3")
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap());
    let job = &mut job.0;
    let csv = dir.path().join("interrupted/generations.csv");
    let started = Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 100 {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the run never got going"
        );
        assert!(job.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    let victim = pid_of_rank(rank, dir.path()).expect("the rank is running");
    assert!(unsafe { libc::kill(victim as i32, signal) } == 0);
    let signalled = Instant::now();
    let status = loop {
        if let Some(status) = job.try_wait().unwrap() {
            break status;
        }
        assert!(
            signalled.elapsed() < Duration::from_secs(60),
            "the run went on for a minute after a rank was lost"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut said = String::new();
    std::io::Read::read_to_string(&mut job.stderr.take().unwrap(), &mut said).unwrap();
    assert!(!status.success(), "{said}");
    assert!(
        said.contains("checkpoint") && said.contains("--resume interrupted"),
        "the message says how to resume: {said}"
    );
    assert!(
        dir.path().join("interrupted/checkpoint.cbor").is_file(),
        "{said}"
    );

    // Resumed on two ranks: the uninterrupted run's bits.
    let resumed = mpirun_output(2, &["run", "-q", "--resume", "interrupted"], dir.path());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        outputs(&dir.path().join("interrupted")),
        outputs(&dir.path().join("reference"))
    );
    said
}
