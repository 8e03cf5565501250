//! What the binary's end-to-end tests share: running `rone`, its messages, and a small
//! sweep file.

use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Output};

/// Runs `rone` with `args` in the folder `cwd`.
pub fn rone(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rone"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

/// Says that a test is skipped because `missing` (a tool or a service, and how to get
/// it) is not here; in CI (`CI=true`), whose `.ci/run` provides it, fails instead.
pub fn skip_outside_ci(missing: &str) {
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{missing}: CI must have it"
    );
    // Straight to stderr: libtest captures eprintln!, and shows it only if the test fails.
    let _ = writeln!(std::io::stderr(), "SKIPPED: {missing}");
}

/// What a command said on stderr.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Writes `grid.toml` into `dir`: a sweep of two replications of the two algorithms
/// named, each run a few thousand episodes of the default experiment's double pole.
pub fn write_small_grid(dir: &Path, algorithms: [&str; 2]) {
    let [a, b] = algorithms;
    std::fs::write(
        dir.join("grid.toml"),
        format!(
            "replications = 2\n[set]\n\"method.budget\" = 3000\n\"method.nee\" = 5\n\
             \"method.nve\" = 20\n\"controller.hidden\" = 3\n\
             [grid]\n\"algorithm.name\" = [\"{a}\", \"{b}\"]\n"
        ),
    )
    .unwrap();
}
