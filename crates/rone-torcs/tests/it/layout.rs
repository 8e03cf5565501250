//! The module's byte offsets against the TORCS 1.3.7 headers: `offsets.cpp` compiled
//! with them prints every offset and size the module uses, and each must equal the
//! module's constant. The headers come from TORCS's Debian source package (no -dev
//! package exists); `TORCS_HEADERS` names its `src` folder. Without it the test says so
//! and is skipped, except under CI (`CI=true`), where `.ci/run` fetches the headers.

use rone_torcs::layout::LAYOUT;
use std::io::Write;
use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_offsets_match_the_torcs_headers() {
    let Some(src) = std::env::var_os("TORCS_HEADERS").map(PathBuf::from) else {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "TORCS_HEADERS must name the TORCS 1.3.7 sources' src folder in CI"
        );
        // Straight to stderr: libtest captures eprintln!, and shows it only if the test fails.
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: TORCS_HEADERS is not set (the TORCS 1.3.7 sources' src folder)"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The headers include <tmath/...>, which TORCS's build exports from libs/math.
    std::os::unix::fs::symlink(src.join("libs/math"), dir.path().join("tmath")).unwrap();
    let program = dir.path().join("offsets");
    let include = |p: PathBuf| format!("-I{}", p.display());
    let output = Command::new("g++")
        .arg(include(src.join("interfaces")))
        .arg(include(src.join("libs/tgf")))
        .arg(include(src.join("linux")))
        .arg(include(dir.path().to_path_buf()))
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/offsets.cpp"))
        .arg("-o")
        .arg(&program)
        .output()
        .expect("g++ runs");
    assert!(
        output.status.success(),
        "offsets.cpp does not compile against {}: {}",
        src.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let output = Command::new(&program).output().unwrap();
    let text = String::from_utf8(output.stdout).unwrap();
    let measured: Vec<(String, usize)> = text
        .lines()
        .map(|line| {
            let (name, value) = line.split_once(' ').unwrap();
            (name.to_string(), value.parse().unwrap())
        })
        .collect();
    for (name, value) in LAYOUT {
        let found = measured.iter().find(|(n, _)| n == name);
        assert_eq!(
            found.map(|(_, v)| *v),
            Some(value),
            "{name}: the module says {value}, the headers {found:?}"
        );
    }
    assert_eq!(
        measured.len(),
        LAYOUT.len(),
        "offsets.cpp prints values the module does not check"
    );
}
