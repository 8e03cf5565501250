//! Sweeps end to end: expansion, parallel runs, resumption after an interruption with
//! the same results as an uninterrupted sweep, and bad sweep files.

use rone::sweep::{Shard, SlurmArray, Sweep, SweepError, SweepOptions, slurm_script};
use std::path::Path;

const SWEEP: &str = r#"
replications = 2
seed = 5

[set]
"method.budget" = 3000
"method.nee" = 5
"method.nve" = 20
"method.test_episodes" = 10
"controller.hidden" = 3

[grid]
"algorithm.name" = ["xnes", "snes"]
"method.frequency" = [0.5]
"#;

fn load(text: &str) -> Result<Sweep, SweepError> {
    Sweep::load(text, Path::new("test-sweep.toml"))
}

/// Everything a run wrote that does not depend on the clock.
fn results(folder: &Path) -> Vec<String> {
    let read = |name: &str| std::fs::read_to_string(folder.join(name)).unwrap();
    let mut summary: serde_json::Value = serde_json::from_str(&read("summary.json")).unwrap();
    summary["seconds"] = serde_json::Value::Null;
    vec![
        read("best.json"),
        read("generations.csv"),
        read("config.toml"),
        summary.to_string(),
    ]
}

#[test]
fn a_sweep_expands_its_grid_and_resumes_to_the_same_results() {
    let sweep = load(SWEEP).unwrap();
    let names: Vec<&str> = sweep.runs.iter().map(|(r, _)| r.name.as_str()).collect();
    assert_eq!(names, ["c000-r00", "c000-r01", "c001-r00", "c001-r01"]);
    let (run, experiment) = &sweep.runs[3];
    assert_eq!(run.seed, 6);
    assert_eq!(
        run.settings,
        ["algorithm.name=\"snes\"", "method.frequency=0.5"]
    );
    assert_eq!(experiment.seed, 6);
    assert_eq!(experiment.threads, 1);
    assert_eq!(experiment.budget, 3000);

    let whole = tempfile::tempdir().unwrap();
    let report = sweep.run(whole.path(), 2).unwrap();
    assert_eq!((report.runs, report.ran, report.skipped), (4, 4, 0));

    // Interrupted: one run never finished, one half-wrote its summary, one never began.
    let resumed = tempfile::tempdir().unwrap();
    sweep.run(resumed.path(), 2).unwrap();
    let dir = resumed.path();
    std::fs::remove_file(dir.join("c001-r00/summary.json")).unwrap();
    let half = std::fs::read_to_string(dir.join("c000-r01/summary.json")).unwrap();
    std::fs::write(dir.join("c000-r01/summary.json"), &half[..half.len() / 2]).unwrap();
    std::fs::remove_dir_all(dir.join("c001-r01")).unwrap();
    let report = sweep.run(dir, 1).unwrap();
    assert_eq!(
        (report.skipped, report.redone, report.ran),
        (1, 2, 3),
        "{report:?}"
    );
    for name in names {
        assert_eq!(
            results(&whole.path().join(name)),
            results(&dir.join(name)),
            "{name} differs after resuming"
        );
    }
    // A finished sweep is left as it is.
    let report = sweep.run(dir, 2).unwrap();
    assert_eq!((report.skipped, report.ran), (4, 0));

    // A folder that holds another sweep's runs is refused.
    let other = load(&SWEEP.replace("seed = 5", "seed = 9")).unwrap();
    let error = other.run(dir, 2).unwrap_err().to_string();
    assert!(error.contains("another sweep"), "{error}");
}

/// With one job, one run at a time, in order: each run begins (its `config.toml`) after
/// the one before has ended (its `summary.json`).
#[test]
fn one_job_runs_one_run_at_a_time_in_order() {
    let text = SWEEP
        .replace("replications = 2", "replications = 3")
        .replace("\"controller.hidden\" = 3", "\"controller.hidden\" = 10");
    let sweep = load(&text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    sweep.run(dir.path(), 1).unwrap();
    let modified = |run: &str, file: &str| {
        let path = dir.path().join(run).join(file);
        std::fs::metadata(&path).unwrap().modified().unwrap()
    };
    let names: Vec<&str> = sweep.runs.iter().map(|(r, _)| r.name.as_str()).collect();
    for pair in names.windows(2) {
        assert!(
            modified(pair[0], "summary.json") <= modified(pair[1], "config.toml"),
            "{} began before {} ended",
            pair[1],
            pair[0]
        );
    }
}

#[test]
fn listed_cells_are_crossed_with_the_grid_in_order() {
    let sweep = load(
        "[[cells]]\n\"algorithm.name\" = \"sss\"\n\"method.frequency\" = 0.1\n\n\
         [[cells]]\n\"algorithm.name\" = \"xnes\"\n\"method.nee\" = 100\n\n\
         [grid]\n\"method.nve\" = [10, 20]\n",
    )
    .unwrap();
    let cells: Vec<(usize, Vec<String>)> = sweep
        .runs
        .iter()
        .map(|(r, _)| (r.cell, r.settings.clone()))
        .collect();
    let settings = |s: &[&str]| s.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(
        cells,
        [
            (
                0,
                settings(&[
                    "algorithm.name=\"sss\"",
                    "method.frequency=0.1",
                    "method.nve=10"
                ])
            ),
            (
                1,
                settings(&[
                    "algorithm.name=\"sss\"",
                    "method.frequency=0.1",
                    "method.nve=20"
                ])
            ),
            (
                2,
                settings(&["algorithm.name=\"xnes\"", "method.nee=100", "method.nve=10"])
            ),
            (
                3,
                settings(&["algorithm.name=\"xnes\"", "method.nee=100", "method.nve=20"])
            ),
        ]
    );
    let (_, sss) = &sweep.runs[0];
    assert_eq!((sss.frequency, sss.nve), (0.1, 10));
    let (_, xnes) = &sweep.runs[3];
    assert_eq!((xnes.nee, xnes.nve), (100, 20));
}

#[test]
fn bad_sweep_files_are_refused_with_the_reason() {
    let message = |text: &str| load(text).unwrap_err().to_string();
    let e = message("[grid]\n\"method.nees\" = [1, 2]\n");
    assert!(e.contains("nees") && e.contains("`nee`"), "{e}");
    let e = message("[grid]\n");
    assert!(
        e.contains("test-sweep.toml") && e.contains("[grid] is empty"),
        "{e}"
    );
    let e = message("[grid]\n\"method.nee\" = []\n");
    assert!(e.contains("grid.\"method.nee\" has no values"), "{e}");
    let e = message("[grid]\n\"method.nee\" = 3\n");
    assert!(e.contains("must be a list"), "{e}");
    let e = message("cells = []\n");
    assert!(e.contains("lists no cell"), "{e}");
    let e = message("[[cells]]\n\"method.nee\" = 2\n[[cells]]\n");
    assert!(e.contains("[[cells]] number 2 has no settings"), "{e}");
    let e = message("[[cells]]\n\"method.nee\" = 2\n[grid]\n\"method.nee\" = [1]\n");
    assert!(e.contains("in [[cells]] and in [grid]"), "{e}");
    let e = message("[set]\n\"method.nee\" = 2\n[grid]\n\"method.nee\" = [1]\n");
    assert!(e.contains("in [set] and in [grid]"), "{e}");
    let e = message("[[cells]]\n\"method.neee\" = 2\n");
    assert!(e.contains("neee"), "{e}");
    let e = message("replicas = 3\n");
    assert!(e.contains("replicas") && e.contains("replications"), "{e}");
    let e = message("replications = 0\n");
    assert!(e.contains("replications = 0"), "{e}");
    let e = message("experiment = \"missing.toml\"\n");
    assert!(e.contains("missing.toml"), "{e}");
    let e = message("[set]\n\"method.budget\" = 10\n");
    assert!(e.contains("method.budget"), "{e}");
}

#[test]
fn shards_hold_every_run_once_and_bad_ones_are_refused() {
    let shards: Vec<Shard> = (0..3).map(|k| format!("{k}/3").parse().unwrap()).collect();
    for run in 0..20 {
        assert_eq!(shards.iter().filter(|s| s.holds(run)).count(), 1, "{run}");
    }
    assert_eq!(shards[2].to_string(), "2/3");
    assert!(Shard::WHOLE.holds(7));
    for bad in ["3/3", "0/0", "1", "a/2", "-1/2", "1/2/3", ""] {
        let e = bad.parse::<Shard>().unwrap_err();
        assert_eq!(e.text, bad);
        assert!(e.to_string().contains("K/N"), "{bad}: {e}");
    }
}

#[test]
fn shards_run_at_once_write_the_unsharded_sweep() {
    let sweep = load(SWEEP).unwrap();
    let whole = tempfile::tempdir().unwrap();
    sweep.run(whole.path(), 2).unwrap();
    let sharded = tempfile::tempdir().unwrap();
    let out = sharded.path().join("sweep");
    // Three shards at the same time, each preparing the folder: sweep.json once.
    let reports: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..3)
            .map(|k| {
                let (sweep, out) = (&sweep, &out);
                scope.spawn(move || {
                    let shard = format!("{k}/3").parse().unwrap();
                    let options = SweepOptions {
                        shard,
                        ..SweepOptions::default()
                    };
                    sweep.run_shard(out, &options).unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let ran: Vec<usize> = reports.iter().map(|r| r.ran).collect();
    assert_eq!(ran, [2, 1, 1]);
    assert_eq!(reports[1].shard.as_deref(), Some("1/3"));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["c000-r00", "c000-r01", "c001-r00", "c001-r01", "sweep.json"]
    );
    assert_eq!(
        std::fs::read(out.join("sweep.json")).unwrap(),
        std::fs::read(whole.path().join("sweep.json")).unwrap()
    );
    for (run, _) in &sweep.runs {
        assert_eq!(
            results(&whole.path().join(&run.name)),
            results(&out.join(&run.name)),
            "{} differs",
            run.name
        );
    }
    // Run again, each shard skips its own; the whole sweep skips them all.
    let options = SweepOptions {
        shard: "2/3".parse().unwrap(),
        ..SweepOptions::default()
    };
    let again = sweep.run_shard(&out, &options).unwrap();
    assert_eq!((again.runs, again.skipped, again.ran), (1, 1, 0));
    assert_eq!(sweep.run(&out, 2).unwrap().skipped, 4);
}

#[test]
fn the_slurm_script_runs_one_shard_per_array_task() {
    let array = SlurmArray {
        rone: Path::new("/opt/rone/bin/rone"),
        sweep: Path::new("/home/me/study's.toml"),
        out: Path::new("/scratch/me/study"),
        tasks: 8,
        cpus: 4,
        time: "2-00:00:00",
    };
    let script = slurm_script(&array).unwrap();
    for needle in [
        "#!/bin/bash\n",
        "#SBATCH --array=0-7\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --time=2-00:00:00\n",
        "#SBATCH --output=/scratch/me/study/slurm-%A_%a.out\n",
        "#SBATCH --signal=B:TERM@120\n",
        "exec '/opt/rone/bin/rone' sweep '/home/me/study'\\''s.toml' --out '/scratch/me/study'",
        "--shard \"$SLURM_ARRAY_TASK_ID/8\" --jobs 4\n",
    ] {
        assert!(script.contains(needle), "{needle}\n{script}");
    }
    for (bad, needle) in [
        (SlurmArray { tasks: 0, ..array }, "--slurm 0"),
        (SlurmArray { cpus: 0, ..array }, "--jobs 0"),
        (
            SlurmArray {
                time: "1 day",
                ..array
            },
            "--time",
        ),
        (
            SlurmArray {
                out: Path::new("/scratch/my study"),
                ..array
            },
            "--out",
        ),
    ] {
        let e = slurm_script(&bad).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
}

#[test]
fn a_batch_script_of_the_users_is_never_overwritten() {
    let sweep = load(SWEEP).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let array = SlurmArray {
        rone: Path::new("/usr/bin/rone"),
        sweep: Path::new("/tmp/s.toml"),
        out: &out,
        tasks: 2,
        cpus: 1,
        time: "1:00:00",
    };
    let path = sweep.write_slurm_script(&array).unwrap();
    assert_eq!(path, out.join("sweep.sbatch"));
    assert!(out.join("sweep.json").is_file());
    // rone's own is rewritten; a user's is refused and kept.
    let again = SlurmArray { tasks: 3, ..array };
    sweep.write_slurm_script(&again).unwrap();
    assert!(
        std::fs::read_to_string(&path)
            .unwrap()
            .contains("--array=0-2")
    );
    std::fs::write(&path, "#!/bin/sh\n# my own\n").unwrap();
    let e = sweep.write_slurm_script(&array).unwrap_err();
    assert!(matches!(e, SweepError::Write(_)), "{e}");
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "#!/bin/sh\n# my own\n"
    );
}

/// A finished run whose `generations.csv` was cut short (its summary whole) is a
/// damaged run: the sweep stops and names it, before any run, and changes nothing;
/// it never counts it as finished.
#[test]
fn a_finished_run_with_cut_records_is_named_damaged_and_left_alone() {
    let sweep = load(SWEEP).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    sweep.run(out, 2).unwrap();
    let csv = out.join("c001-r00/generations.csv");
    let rows = std::fs::read_to_string(&csv).unwrap();
    for kept in [1, 3, rows.lines().count() - 1] {
        let cut: String = rows.lines().take(kept).map(|l| format!("{l}\n")).collect();
        std::fs::write(&csv, &cut).unwrap();
        std::fs::remove_file(out.join("c000-r00/summary.json")).unwrap_or(());
        let error = sweep.run(out, 2).unwrap_err().to_string();
        assert!(
            error.contains("c001-r00") && error.contains("damaged"),
            "{kept} rows: {error}"
        );
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), cut);
        assert!(
            !out.join("c000-r00/summary.json").exists(),
            "a run started before the sweep stopped"
        );
    }
    // A row cut in the middle is damage too.
    std::fs::write(&csv, &rows[..rows.len() - 5]).unwrap();
    assert!(
        sweep
            .run(out, 2)
            .unwrap_err()
            .to_string()
            .contains("damaged")
    );
    std::fs::write(&csv, &rows).unwrap();
    let report = sweep.run(out, 2).unwrap();
    assert_eq!((report.ran, report.skipped), (1, 3), "{report:?}");
}

/// The comparison of the two networks in the guide (docs/networks.md): its paper cells
/// are the example file's network, its other cells rone's default one.
#[test]
fn the_networks_study_compares_the_example_networks() {
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let path = examples.join("studies/networks-cmaes.toml");
    let sweep = Sweep::load(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    assert_eq!(sweep.runs.len(), 30);
    let network = |file: &str| {
        let path = examples.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let e = rone::config::Experiment::load(&text, file, &[]).unwrap();
        *e.encoding.network().unwrap()
    };
    let (paper, rone) = (
        network("dpole-paper-network.toml"),
        network("dpole-cmaes.toml"),
    );
    for (i, (run, e)) in sweep.runs.iter().enumerate() {
        let want = if i < 15 { paper } else { rone };
        assert_eq!(e.encoding.network(), Some(&want), "{}", run.name);
        assert_eq!((e.budget, e.nee), (8_000_000, 20), "{}", run.name);
    }
}
