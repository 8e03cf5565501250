//! A sharded sweep submitted to a real Slurm cluster as the job array `rone sweep
//! --slurm` writes, with `sbatch --wait`: its report is the unsharded sweep's. The
//! cluster is the one-node cluster of `tools/slurm-one-node`, which `.ci/run` starts;
//! outside CI (`CI=true`), without a cluster the test says so and is skipped.

use crate::common::{rone, skip_outside_ci, stderr, write_small_grid};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Whether a Slurm cluster answers here.
fn cluster() -> bool {
    let up = Command::new("sinfo")
        .args(["--noheader", "--responding"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty());
    if !up {
        skip_outside_ci("no Slurm cluster answers (tools/slurm-one-node starts one)");
    }
    up
}

#[test]
fn a_sweep_submitted_as_a_job_array_reports_as_the_unsharded_one() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_small_grid(p, ["xnes", "snes"]);
    let sharded = p.join("sharded");
    let out = sharded.to_str().unwrap();
    let output = rone(
        &[
            "sweep",
            "grid.toml",
            "--slurm",
            "3",
            "--time",
            "0:10:00",
            "--out",
            out,
        ],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let mut sbatch = Command::new("sbatch")
        .arg("--wait")
        .arg(sharded.join("sweep.sbatch"))
        .current_dir(p)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(600);
    while sbatch.try_wait().unwrap().is_none() {
        assert!(
            Instant::now() < deadline,
            "the job array did not end in 10 minutes"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let submitted = sbatch.wait_with_output().unwrap();
    let log = |k: usize| {
        std::fs::read_dir(&sharded)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|path| {
                path.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .ends_with(&format!("_{k}.out"))
            })
            .map(|path| std::fs::read_to_string(path).unwrap())
            .unwrap_or_else(|| format!("no log of task {k}"))
    };
    assert!(
        submitted.status.success(),
        "sbatch: {}{}\ntask logs:\n{}\n{}\n{}",
        String::from_utf8_lossy(&submitted.stdout),
        stderr(&submitted),
        log(0),
        log(1),
        log(2)
    );
    for k in 0..3 {
        assert!(
            log(k).contains(&format!("\"shard\": \"{k}/3\"")),
            "{}",
            log(k)
        );
    }
    let output = rone(&["sweep", "grid.toml", "--out", "whole", "--jobs", "2"], p);
    assert!(output.status.success());
    for folder in ["sharded", "whole"] {
        assert!(rone(&["report", folder], p).status.success());
    }
    for file in ["report.json", "report.md", "sweep.json"] {
        assert_eq!(
            std::fs::read(sharded.join(file)).unwrap(),
            std::fs::read(p.join("whole").join(file)).unwrap(),
            "{file}"
        );
    }
}
