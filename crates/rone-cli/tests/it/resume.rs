//! A run survives being killed: `rone run` (and `rone sweep`) started as a child process
//! and killed with SIGKILL at instants spread over its life, some of them inside a
//! checkpoint write (forced by the crash hook `RONE_TEST_CRASH`), each time resumed, ends
//! with the same `best.json`, `generations.csv` and `summary.json` (its wall-clock field
//! aside) as a run never interrupted; SIGTERM stops a run within a generation with a
//! checkpoint; `--force` never removes what rone did not write.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn rone(args: &[&str], cwd: &Path, env: &[(&str, &str)]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rone"))
        .args(args)
        .current_dir(cwd)
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

fn finish(child: Child) -> (ExitStatus, String) {
    let output = child.wait_with_output().expect("the child ends");
    (
        output.status,
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn succeeds(child: Child) {
    let (status, stderr) = finish(child);
    assert!(status.success(), "{stderr}");
}

/// Rows of data in the `generations.csv` files under `dir` (0 where there is none).
fn rows(dir: &Path) -> usize {
    let count = |csv: PathBuf| {
        std::fs::read_to_string(csv).map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    match std::fs::read_dir(dir) {
        Ok(entries) => {
            count(dir.join("generations.csv"))
                + entries
                    .flatten()
                    .filter(|e| e.path().is_dir())
                    .map(|e| count(e.path().join("generations.csv")))
                    .sum::<usize>()
        }
        Err(_) => 0,
    }
}

/// Kills `child` with SIGKILL once `dir` holds `target` rows; whether it was still
/// running then.
fn kill_at(mut child: Child, dir: &Path, target: usize) -> bool {
    let deadline = Instant::now() + Duration::from_secs(600);
    while rows(dir) < target && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    running
}

/// The files of a finished run that must not depend on interruptions: `best.json`,
/// `generations.csv`, and `summary.json` without its wall-clock line.
fn results(run: &Path) -> Vec<(String, String)> {
    ["best.json", "generations.csv", "summary.json"]
        .iter()
        .map(|name| {
            let text = std::fs::read_to_string(run.join(name))
                .unwrap_or_else(|e| panic!("{}: {e}", run.join(name).display()));
            let text: Vec<&str> = text
                .lines()
                .filter(|l| !l.trim_start().starts_with("\"seconds\""))
                .collect();
            (name.to_string(), text.join("\n"))
        })
        .collect()
}

fn assert_same_results(reference: &Path, resumed: &Path) {
    for ((name, a), (_, b)) in results(reference).iter().zip(results(resumed)) {
        assert!(
            *a == b,
            "{name} of {} differs from the uninterrupted run's",
            resumed.display()
        );
    }
    assert!(
        !resumed.join("checkpoint.cbor").exists(),
        "a finished run keeps no checkpoint"
    );
}

/// An experiment of about 150 short generations with `algorithm`.
fn experiment(dir: &Path, algorithm: &str) -> &'static str {
    let (controller, algorithm_keys) = if algorithm == "neat" {
        ("", "population = 40\n")
    } else {
        ("[controller]\nhidden = 3\n", "")
    };
    let text = format!(
        "{controller}[algorithm]\nname = \"{algorithm}\"\n{algorithm_keys}\
         [method]\nnee = 4\nnve = 20\nbudget = 30000\ntest_episodes = 20\n\
         [run]\ncheckpoint_every = 7\nthreads = 2\n"
    );
    std::fs::write(dir.join("exp.toml"), text).unwrap();
    "exp.toml"
}

/// Runs `exp` uninterrupted into `reference`, then again into `killed`, killed with
/// SIGKILL at `fractions` of the reference's rows and once inside the second checkpoint
/// write at `stage`, resumed after each kill; the resumed run's results must be the
/// reference's. Returns how many kills interrupted a running process.
fn killed_and_resumed(p: &Path, exp: &str, fractions: &[f64], stage: &str) -> usize {
    succeeds(rone(&["run", exp, "--out", "reference", "-q"], p, &[]));
    let total = rows(&p.join("reference"));
    let killed = p.join("killed");
    let mut interrupted = 0;
    // A kill inside a checkpoint write, forced by the crash hook.
    let hook = format!("checkpoint.cbor:2:{stage}");
    let (status, stderr) = finish(rone(
        &["run", exp, "--out", "killed", "-q"],
        p,
        &[("RONE_TEST_CRASH", &hook)],
    ));
    assert!(!status.success(), "the crash hook did not fire: {stderr}");
    interrupted += 1;
    for &fraction in fractions {
        let target = ((total as f64 * fraction) as usize).max(1);
        let child = rone(&["run", "--resume", "killed", "-q"], p, &[]);
        interrupted += usize::from(kill_at(child, &killed, target));
    }
    succeeds(rone(&["run", "--resume", "killed", "-q"], p, &[]));
    assert_same_results(&p.join("reference"), &killed);
    interrupted
}

/// Writes into `dir` `exp.toml` (xNES, [`experiment`]) and the sweep `grid.toml` of it
/// with xNES and SSS, `replications` runs each.
fn write_grid(dir: &Path, replications: usize) {
    experiment(dir, "xnes");
    let grid = format!(
        "experiment = \"exp.toml\"\nreplications = {replications}\n\
         [grid]\n\"algorithm.name\" = [\"xnes\", \"sss\"]\n"
    );
    std::fs::write(dir.join("grid.toml"), grid).unwrap();
}

fn kills_for(algorithm: &str, stage: &str) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let exp = experiment(p, algorithm);
    let interrupted = killed_and_resumed(p, exp, &[0.01, 0.3, 0.55, 0.8], stage);
    assert!(
        interrupted >= 4,
        "{algorithm}: only {interrupted} of 5 kills hit a running process"
    );
}

#[test]
fn xnes_survives_kills() {
    kills_for("xnes", "written");
}

#[test]
fn cmaes_survives_kills() {
    kills_for("cmaes", "synced");
}

#[test]
fn sss_survives_kills() {
    kills_for("sss", "renamed");
}

#[test]
fn openai_es_survives_kills() {
    kills_for("openai-es", "written");
}

#[test]
fn neat_survives_kills() {
    kills_for("neat", "synced");
}

#[test]
fn a_sweep_survives_kills() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_grid(p, 2);
    let sweep = |out| ["sweep", "grid.toml", "--out", out, "--jobs", "2"];
    succeeds(rone(&sweep("reference"), p, &[]));
    let total = rows(&p.join("reference"));
    let killed = p.join("killed");
    let (status, _) = finish(rone(
        &sweep("killed"),
        p,
        &[("RONE_TEST_CRASH", "checkpoint.cbor:3:renamed")],
    ));
    assert!(!status.success(), "the crash hook did not fire");
    let mut interrupted = 1;
    for fraction in [0.2, 0.5, 0.75] {
        let child = rone(&sweep("killed"), p, &[]);
        interrupted += usize::from(kill_at(child, &killed, (total as f64 * fraction) as usize));
    }
    assert!(
        interrupted >= 3,
        "only {interrupted} of 4 kills hit the sweep"
    );
    succeeds(rone(&sweep("killed"), p, &[]));
    for run in ["c000-r00", "c000-r01", "c001-r00", "c001-r01"] {
        assert_same_results(&p.join("reference").join(run), &killed.join(run));
    }
}

#[test]
fn sigterm_stops_within_a_generation_with_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let exp = experiment(p, "xnes");
    succeeds(rone(&["run", exp, "--out", "reference", "-q"], p, &[]));
    let child = rone(&["run", exp, "--out", "stopped", "-q"], p, &[]);
    let stopped = p.join("stopped");
    while rows(&stopped) < 40 {
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) with the pid of a child not yet waited for.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let at_signal = rows(&stopped);
    let (status, stderr) = finish(child);
    assert_eq!(status.code(), Some(75), "{stderr}");
    assert!(
        stderr.contains("rone run --resume stopped"),
        "the message names the resume command: {stderr}"
    );
    // The generation in flight finishes; the next does not start (one more row may
    // have been written between reading the rows and the signal).
    let after = rows(&stopped);
    assert!(
        after <= at_signal + 2,
        "{after} rows after the stop, {at_signal} at the signal"
    );
    assert!(stopped.join("checkpoint.cbor").is_file());
    assert!(!stopped.join("summary.json").exists());
    succeeds(rone(&["run", "--resume", "stopped", "-q"], p, &[]));
    assert_same_results(&p.join("reference"), &stopped);
    // A finished run resumed again does nothing.
    let (status, stderr) = finish(rone(&["run", "--resume", "stopped"], p, &[]));
    assert!(
        status.success() && stderr.contains("already finished"),
        "{stderr}"
    );
}

#[test]
fn force_removes_only_rone_run_folders() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let short = ["--set", "method.budget=3000", "--set", "method.nee=5", "-q"];
    let run = |out: &str| {
        let mut args = vec!["run", "--out", out, "--force"];
        args.extend(short);
        finish(rone(&args, p, &[]))
    };
    // A folder of the user's: refused, and everything in it kept.
    std::fs::create_dir(p.join("home")).unwrap();
    std::fs::write(p.join("home/thesis.tex"), "years of work").unwrap();
    let (status, stderr) = run("home");
    assert!(!status.success());
    assert!(
        stderr.contains("not a rone run folder") && stderr.contains("thesis.tex"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(p.join("home/thesis.tex")).unwrap(),
        "years of work"
    );
    // A run folder with a file added by the user: refused too.
    let (status, stderr) = run("done");
    assert!(status.success(), "{stderr}");
    std::fs::write(p.join("done/notes.md"), "mine").unwrap();
    let (status, stderr) = run("done");
    assert!(!status.success() && stderr.contains("notes.md"), "{stderr}");
    assert!(p.join("done/notes.md").is_file() && p.join("done/best.json").is_file());
    // A folder holding a subfolder: refused.
    std::fs::create_dir(p.join("nested")).unwrap();
    std::fs::create_dir(p.join("nested/data")).unwrap();
    let (status, stderr) = run("nested");
    assert!(!status.success() && stderr.contains("\"data\""), "{stderr}");
    assert!(p.join("nested/data").is_dir());
    // A rone run folder is replaced.
    std::fs::remove_file(p.join("done/notes.md")).unwrap();
    let (status, stderr) = run("done");
    assert!(status.success(), "{stderr}");
    // --resume refuses an unfinished run's folder with foreign files, and one that is
    // not a run's.
    std::fs::remove_file(p.join("done/summary.json")).unwrap();
    std::fs::write(p.join("done/notes.md"), "mine").unwrap();
    let (status, stderr) = finish(rone(&["run", "--resume", "done"], p, &[]));
    assert!(!status.success() && stderr.contains("notes.md"), "{stderr}");
    let (status, stderr) = finish(rone(&["run", "--resume", "home"], p, &[]));
    assert!(
        !status.success() && stderr.contains("no config.toml"),
        "{stderr}"
    );
}

#[test]
fn a_second_signal_stops_at_once_and_the_last_checkpoint_stays_valid() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    // Slow generations (300 swarm episodes each), a checkpoint after each.
    let text = "[problem]\nname = \"swarm-foraging\"\n[controller]\nhidden = 2\n\
                [algorithm]\nname = \"sss\"\nparents = 2\n\
                [method]\nnee = 1\nnve = 300\nbudget = 3000\ntest_episodes = 0\n\
                [run]\ncheckpoint_every = 1\nthreads = 2\n";
    std::fs::write(p.join("slow.toml"), text).unwrap();
    let signal = |child: &Child, signal| {
        let pid = libc::pid_t::try_from(child.id()).unwrap();
        // SAFETY: kill(2) with the pid of a child not yet waited for.
        assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    };
    let child = rone(&["run", "slow.toml", "--out", "run", "-q"], p, &[]);
    while rows(&p.join("run")) < 2 {
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(&child, libc::SIGTERM);
    std::thread::sleep(Duration::from_millis(150));
    signal(&child, libc::SIGTERM);
    let (status, stderr) = finish(child);
    assert_eq!(status.code(), Some(143), "{stderr}");
    // The checkpoint it left resumes; a single signal then stops gracefully after it.
    let child = rone(&["run", "--resume", "run", "-q"], p, &[]);
    let before = rows(&p.join("run"));
    while rows(&p.join("run")) <= before {
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(&child, libc::SIGINT);
    let (status, stderr) = finish(child);
    assert_eq!(status.code(), Some(75), "{stderr}");
}

/// Writes into `dir` the sweep `grid.toml` of two quick replications of `exp.toml`.
fn write_two_quick_runs(dir: &Path) {
    std::fs::write(
        dir.join("exp.toml"),
        "[controller]\nhidden = 2\n[method]\nbudget = 3000\nnee = 5\nnve = 20\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("grid.toml"),
        "experiment = \"exp.toml\"\nreplications = 2\n",
    )
    .unwrap();
}

/// The JSON report of `rone` with `args` in `dir`, which must succeed.
fn report_of(args: &[&str], dir: &Path) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_rone"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn a_sweep_never_removes_what_rone_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_two_quick_runs(p);
    // An output folder of the user's, neither empty nor a sweep's: refused, kept.
    std::fs::create_dir(p.join("home")).unwrap();
    std::fs::write(p.join("home/thesis.tex"), "years of work").unwrap();
    let (status, stderr) = finish(rone(&["sweep", "grid.toml", "--out", "home"], p, &[]));
    assert!(
        !status.success() && stderr.contains("not a sweep folder") && stderr.contains("thesis.tex"),
        "{stderr}"
    );
    assert!(!p.join("home/sweep.json").exists());
    // A run folder holding a file of the user's, or a config.toml rone did not write:
    // the sweep stops, naming it, and changes nothing, --redo-foreign or not.
    succeeds(rone(&["sweep", "grid.toml", "--out", "s"], p, &[]));
    let run = p.join("s/c000-r01");
    std::fs::remove_file(run.join("summary.json")).unwrap();
    std::fs::write(run.join("plot.py"), "mine").unwrap();
    let (status, stderr) = finish(rone(&["sweep", "grid.toml", "--out", "s"], p, &[]));
    assert!(!status.success() && stderr.contains("plot.py"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(run.join("plot.py")).unwrap(),
        "mine"
    );
    std::fs::remove_file(run.join("plot.py")).unwrap();
    std::fs::write(run.join("config.toml"), "# edited\n").unwrap();
    for redo in [&[][..], &["--redo-foreign"]] {
        let mut args = vec!["sweep", "grid.toml", "--out", "s"];
        args.extend(redo);
        let (status, stderr) = finish(rone(&args, p, &[]));
        assert!(
            !status.success() && stderr.contains("config.toml") && stderr.contains("left as it is"),
            "{stderr}"
        );
        assert_eq!(
            std::fs::read_to_string(run.join("config.toml")).unwrap(),
            "# edited\n"
        );
    }
}

/// The resolved experiment of `run`'s config.toml with `edit` applied to its text.
fn edit_config(run: &Path, edit: impl Fn(&str) -> String) {
    let config = run.join("config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, edit(&text)).unwrap();
}

/// Every file of the folder `dir` and of its subfolders, by path, with its bytes.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                folders.push(path);
            } else {
                files.push((path.clone(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn a_finished_run_is_recognised_by_its_experiment_not_its_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_two_quick_runs(p);
    succeeds(rone(&["sweep", "grid.toml", "--out", "s"], p, &[]));
    // A comment of the user's, and a key an older rone did not write (at its default):
    // the same experiment, so the runs are finished and nothing is touched.
    edit_config(&p.join("s/c000-r00"), |t| {
        format!("# seed 1 of my study\n{t}")
    });
    edit_config(&p.join("s/c000-r01"), |t| {
        t.lines()
            .filter(|l| !l.starts_with("checkpoint_seconds"))
            .map(|l| format!("{l}\n"))
            .collect()
    });
    let before = tree(&p.join("s"));
    let report = report_of(&["sweep", "grid.toml", "--out", "s"], p);
    assert_eq!(
        (report["skipped"].as_u64(), report["ran"].as_u64()),
        (Some(2), Some(0))
    );
    assert_eq!(tree(&p.join("s")), before, "a finished run was touched");
    // Another experiment in a run's folder: the sweep stops before any run, names it,
    // and changes nothing.
    let run = p.join("s/c000-r01");
    edit_config(&run, |t| t.replace("nee = 5", "nee = 6"));
    std::fs::remove_file(p.join("s/c000-r00/summary.json")).unwrap();
    let before = tree(&p.join("s"));
    let (status, stderr) = finish(rone(&["sweep", "grid.toml", "--out", "s"], p, &[]));
    assert!(
        !status.success()
            && stderr.contains("c000-r01")
            && stderr.contains("another experiment")
            && stderr.contains("method.nee (6 in the folder, 5 here)")
            && stderr.contains("--redo-foreign"),
        "{stderr}"
    );
    assert_eq!(
        tree(&p.join("s")),
        before,
        "a refused sweep changed the folder"
    );
    // With --redo-foreign it is moved aside, whole, and run again.
    let foreign: Vec<(PathBuf, Vec<u8>)> = tree(&run);
    let report = report_of(&["sweep", "grid.toml", "--out", "s", "--redo-foreign"], p);
    assert_eq!(report["moved"][0], "c000-r01 → c000-r01.foreign");
    assert_eq!(report["ran"], 2);
    let aside = p.join("s/c000-r01.foreign");
    let moved: Vec<(PathBuf, Vec<u8>)> = tree(&aside)
        .into_iter()
        .map(|(path, bytes)| (run.join(path.strip_prefix(&aside).unwrap()), bytes))
        .collect();
    assert_eq!(moved, foreign);
    assert!(run.join("summary.json").is_file());
}

#[test]
fn two_sweeps_of_one_folder_share_its_runs_and_run_each_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_grid(p, 3);
    let sweep = |out| {
        Command::new(env!("CARGO_BIN_EXE_rone"))
            .args(["sweep", "grid.toml", "--out", out, "--jobs", "1"])
            .current_dir(p)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let reference = sweep("reference").wait_with_output().unwrap();
    assert!(reference.status.success());
    // The same sweep started twice on one folder, as a user in a second terminal would.
    let (first, second) = (sweep("shared"), sweep("shared"));
    let reports: Vec<serde_json::Value> = [first, second]
        .into_iter()
        .map(|child| {
            let output = child.wait_with_output().unwrap();
            assert!(
                output.status.success(),
                "{}",
                String::from_utf8_lossy(&output.stderr)
            );
            serde_json::from_slice(&output.stdout).unwrap()
        })
        .collect();
    let count = |key: &str| {
        reports
            .iter()
            .map(|r| r[key].as_u64().unwrap())
            .sum::<u64>()
    };
    // Between them every run ran once: each run is either run, or left to the other, or
    // found finished, by each.
    assert_eq!(count("ran"), 6, "{reports:?}");
    assert_eq!(
        count("ran") + count("elsewhere") + count("skipped"),
        12,
        "{reports:?}"
    );
    for c in 0..2 {
        for r in 0..3 {
            let run = format!("c{c:03}-r{r:02}");
            assert_same_results(
                &p.join("reference").join(&run),
                &p.join("shared").join(&run),
            );
        }
    }
}

#[test]
fn a_run_in_progress_cannot_be_resumed_or_replaced_by_another_process() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let exp = experiment(p, "xnes");
    let long = [
        "run",
        exp,
        "--out",
        "run",
        "-q",
        "--set",
        "method.budget=300000",
    ];
    let child = rone(&long, p, &[]);
    while rows(&p.join("run")) < 10 {
        std::thread::sleep(Duration::from_millis(2));
    }
    for args in [
        &["run", "--resume", "run", "-q"][..],
        &["run", exp, "--out", "run", "--force", "-q"],
    ] {
        let (status, stderr) = finish(rone(args, p, &[]));
        let pid = format!("in use by process {} (rone)", child.id());
        assert!(
            !status.success() && stderr.contains(&pid),
            "{args:?}: {stderr}"
        );
    }
    succeeds(child);
    assert!(p.join("run/summary.json").is_file());
}

#[test]
fn a_second_signal_during_a_checkpoint_write_ends_the_process_when_the_write_is_whole() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let exp = experiment(p, "xnes");
    succeeds(rone(&["run", exp, "--out", "reference", "-q"], p, &[]));
    // The first checkpoint write, which the first signal asks for, waits 3 s after its
    // bytes are written, long enough for the second signal to arrive in the middle.
    let child = rone(
        &[
            "run",
            exp,
            "--out",
            "run",
            "-q",
            "--set",
            "run.checkpoint_every=0",
        ],
        p,
        &[("RONE_TEST_CRASH", "checkpoint.cbor:1:pause-written")],
    );
    let run = p.join("run");
    while rows(&run) < 10 {
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) with the pid of a child not yet waited for.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let deadline = Instant::now() + Duration::from_secs(60);
    while !run.join("checkpoint.cbor.tmp").exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        run.join("checkpoint.cbor.tmp").exists(),
        "no checkpoint write began"
    );
    // SAFETY: as above.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let (status, stderr) = finish(child);
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(
        run.join("checkpoint.cbor").is_file(),
        "the checkpoint was not finished"
    );
    assert!(
        !run.join("checkpoint.cbor.tmp").exists(),
        "a temporary was left"
    );
    succeeds(rone(&["run", "--resume", "run", "-q"], p, &[]));
    assert_same_results(&p.join("reference"), &run);
}

#[test]
fn a_signal_in_the_final_test_says_the_run_ends_with_its_summary() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let exp = experiment(p, "xnes");
    succeeds(rone(&["run", exp, "--out", "reference", "-q"], p, &[]));
    let generations = rows(&p.join("reference"));
    // A final test of 300,000 episodes: seconds, in which the signal arrives.
    let child = rone(
        &[
            "run",
            exp,
            "--out",
            "run",
            "-q",
            "--set",
            "method.test_episodes=300000",
        ],
        p,
        &[],
    );
    let run = p.join("run");
    while rows(&run) < generations {
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        !run.join("summary.json").exists(),
        "the test ended too soon"
    );
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) with the pid of a child not yet waited for.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let (status, stderr) = finish(child);
    assert!(status.success(), "{stderr}");
    assert!(
        stderr.contains("the budget is spent: the run ends when its final test does"),
        "{stderr}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["test"]["episodes"], 300_000);
    assert!(!run.join("checkpoint.cbor").exists());
}
