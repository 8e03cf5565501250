//! The same bits on every processor: short runs of every algorithm, on the double pole
//! (their `best.json` and `generations.csv`) and on a test function or the classic XOR
//! (what `rone functions` and `rone classic` print), each with the SHA-256 digest of its
//! output committed here.
//!
//! Natively, every machine that runs the tests checks the digests on its own processor,
//! on the widest instruction set it has (AVX-512 where there is one). Under QEMU's
//! user-mode emulation (`qemu-x86_64 -cpu MODEL`, Debian's `qemu-user`), one machine
//! checks them again as a baseline x86-64 (`qemu64`: SSE2 only, so the portable lanes
//! and kernels, and glibc's code for processors without FMA), an x86-64-v2 (`Nehalem`)
//! and an AVX2 machine with FMA (`Haswell`: the AVX2 lanes and kernels). QEMU 7.2 emulates
//! no AVX-512, so its paths are checked natively only, on a machine that has it, and
//! against the other instruction sets' on the same machine by the lanes' and the
//! kernels' own tests.
//!
//! A change that is meant to change a run's bits changes these digests, once, on
//! purpose; the failure message lists the digests found.

use crate::common::skip_outside_ci;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::process::Command;

/// One short run and the digest of what it writes.
struct Case {
    /// What it runs, for messages.
    name: &'static str,
    /// The command.
    runs: Runs,
    /// SHA-256 of its output, in hexadecimal.
    digest: &'static str,
}

/// What a case runs, and which of its output is hashed.
enum Runs {
    /// `rone run` of the default experiment (the double pole) for a few generations, with
    /// these settings: its `best.json` then its `generations.csv`.
    DoublePole(&'static [&'static str]),
    /// The same of the swarm (examples/swarm-xnes.toml), a few short episodes.
    Swarm,
    /// Another command of `rone`: its standard output.
    Prints(&'static [&'static str]),
}

impl Runs {
    /// The arguments of `rone`.
    fn args(&self) -> Vec<String> {
        let settings: Vec<&str> = match self {
            Runs::DoublePole(settings) => settings
                .iter()
                .chain(&[
                    "method.budget=3000",
                    "method.nve=50",
                    "method.test_episodes=50",
                ])
                .copied()
                .collect(),
            Runs::Swarm => vec![
                "method.budget=60",
                "method.nee=2",
                "method.nve=2",
                "method.test_episodes=2",
                "problem.steps=100",
            ],
            Runs::Prints(args) => return args.iter().map(|a| a.to_string()).collect(),
        };
        let mut args = vec!["run".to_string()];
        if let Runs::Swarm = self {
            args.push(
                root()
                    .join("examples/swarm-xnes.toml")
                    .display()
                    .to_string(),
            );
        }
        for setting in settings.iter().chain(&["run.threads=1"]) {
            args.extend(["--set".to_string(), setting.to_string()]);
        }
        args.extend(["--quiet".to_string(), "--out=run".to_string()]);
        args
    }
}

/// The test-function runs: two seeds of the 50-dimensional Rosenbrock function (its
/// tails of 2 rows beyond the kernels' tiles of 16, 8 and 4).
macro_rules! functions {
    ($algorithm:literal $(, $arg:literal)*) => {
        Runs::Prints(&["functions", "--algorithm", $algorithm, "--function", "rosenbrock",
            "--dim", "50", "--runs", "2", "--max-evals", "3000" $(, $arg)*])
    };
}

const CASES: &[Case] = &[
    Case {
        name: "xNES, double pole",
        runs: Runs::DoublePole(&["algorithm.name=xnes"]),
        digest: "4e974f32c07c4a5e9b59334b7aaf0e6902dfccf00aaa0b1e274a65e9fa1f007f",
    },
    Case {
        name: "xNES (lab), double pole",
        runs: Runs::DoublePole(&["algorithm.name=xnes", "algorithm.variant=lab"]),
        digest: "ee52e77495e07c8be395250f1b8cc27c87ce1ac53c7e419c64a1862de91ea450",
    },
    Case {
        name: "sNES, double pole",
        runs: Runs::DoublePole(&["algorithm.name=snes"]),
        digest: "e176a156650134453e8a64a7489bd98ca07998119a0da1c64a7bb9c07f94c7ef",
    },
    Case {
        name: "CMA-ES, double pole",
        runs: Runs::DoublePole(&["algorithm.name=cmaes"]),
        digest: "469223102d3229753edbaafacb25ae6193c9fff30eed1856d9b1506f75989528",
    },
    Case {
        name: "CMA-ES (lab), double pole",
        runs: Runs::DoublePole(&["algorithm.name=cmaes", "algorithm.variant=lab"]),
        digest: "979a63f86bbb91c89851e5b5ae4a739447e9f2b6d795531b333b52f5e0244db4",
    },
    Case {
        name: "SSS, double pole",
        runs: Runs::DoublePole(&["algorithm.name=sss"]),
        digest: "8af80556b8ca52b6847b3d4c50835670a786405ba05e0cc1126b6076819624ce",
    },
    Case {
        name: "OpenAI-ES with an LSTM, double pole",
        runs: Runs::DoublePole(&[
            "algorithm.name=openai-es",
            "algorithm.samples=10",
            "controller.kind=lstm",
            "controller.hidden=4",
        ]),
        digest: "93a64f6b7a269f3befce9923bd81ca84eba57e7e2c96c269cbf1e27c1844c044",
    },
    Case {
        name: "PGPE, double pole",
        runs: Runs::DoublePole(&["algorithm.name=pgpe"]),
        digest: "73f3c498bff3c500c91e1dd8dba49181416d324a27e6be718207d9ccee8acd95",
    },
    Case {
        name: "NEAT, double pole",
        runs: Runs::DoublePole(&["algorithm.name=neat", "algorithm.population=40"]),
        digest: "8a33984f30a5b466fcc4a80677f70dd26cc159ce2ec275955d588b01923ac590",
    },
    Case {
        name: "xNES, swarm",
        runs: Runs::Swarm,
        digest: "405743ca3c65e252b8683cdd18e5659392c315f334fbb0d3214e3093ac968f61",
    },
    Case {
        name: "xNES, Rosenbrock",
        runs: functions!("xnes"),
        digest: "d91d7dd27f22ad6b4c99c7b5454810ff8b10626bd3e237a25b27ffd57805e1a6",
    },
    Case {
        name: "xNES (lab), Rosenbrock",
        runs: functions!("xnes", "--set", "variant=lab"),
        digest: "ff7bd46336f3b13de4dba7c0b135df1c920d77e1b139fa764600ea9f75750424",
    },
    Case {
        name: "sNES, Rosenbrock",
        runs: functions!("snes"),
        digest: "b6500f6f52b3c74ba35b7589cf4bfc64f0d3b0cb4a192e739423ed86e55bfe84",
    },
    Case {
        name: "CMA-ES, Rosenbrock",
        runs: functions!("cmaes"),
        digest: "2c0bfafe9afb37eccf69b80288dd34cf0d29100f9ebec59e18e8662942e74349",
    },
    Case {
        name: "CMA-ES with IPOP restarts, Rosenbrock",
        runs: functions!(
            "cmaes",
            "--set",
            "restarts=ipop",
            "--set",
            "max_generations=10"
        ),
        digest: "ec45ee57b06bc5cec28ad7c13e5d56a391b79c93975d48cacf16b261d7ac49fc",
    },
    Case {
        name: "CMA-ES with BIPOP restarts, Rosenbrock",
        runs: functions!(
            "cmaes",
            "--set",
            "restarts=bipop",
            "--set",
            "max_generations=10"
        ),
        digest: "23561b478ec01fd8e0204c9e6f60a385a5c4bf0086d00909083ba6428583832b",
    },
    Case {
        name: "SSS, Rosenbrock",
        runs: functions!("sss"),
        digest: "20b14745c848c7e43e87982bc53101ca3cfc2549f4e3aa0c102c9bc3d3d751e5",
    },
    Case {
        name: "OpenAI-ES, Rosenbrock",
        runs: functions!("openai-es"),
        digest: "dcf77dca16a7a427c2e27cb42dc338c5efc06f89d7aa2d087cd5c8f3fb134575",
    },
    Case {
        name: "PGPE, Rosenbrock",
        runs: functions!("pgpe"),
        digest: "88e47a0bcc5e0ba1fe347c62fd02f108e437a638cf545a4a310704b224c30313",
    },
    Case {
        name: "NEAT, classic XOR",
        runs: Runs::Prints(&[
            "classic",
            "xor",
            "--algorithm",
            "neat",
            "--runs",
            "2",
            "--max-evals",
            "3000",
        ]),
        digest: "16c6240b7b509496c8c53c99e096965ed7840d59e34635651be7b8ae6411a7c2",
    },
];

/// The repository's root, where `examples/` is.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .parent()
        .unwrap()
}

/// The hexadecimal SHA-256 of what `case` writes, run by `runner` (the binary itself,
/// or QEMU with a processor model) in a fresh folder.
fn digest(case: &Case, runner: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(runner[0])
        .args(&runner[1..])
        .args(case.runs.args())
        .current_dir(dir.path())
        .output()
        .expect("the binary runs");
    assert!(
        output.status.success(),
        "{} under {runner:?}: {}",
        case.name,
        String::from_utf8_lossy(&output.stderr)
    );
    let mut hash = Sha256::new();
    if let Runs::Prints(_) = case.runs {
        hash.update(&output.stdout);
    } else {
        for file in ["best.json", "generations.csv"] {
            hash.update(std::fs::read(dir.path().join("run").join(file)).unwrap());
        }
    }
    hash.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Runs every case with `runner` and fails, listing every case's digest, if one differs
/// from the committed one.
fn check(runner: &[&str]) {
    let found: Vec<(&Case, String)> = CASES.iter().map(|c| (c, digest(c, runner))).collect();
    let wrong: Vec<&str> = found
        .iter()
        .filter(|(c, d)| c.digest != d)
        .map(|(c, _)| c.name)
        .collect();
    let listing: String = found
        .iter()
        .map(|(c, d)| format!("{}: {d}\n", c.name))
        .collect();
    assert!(
        wrong.is_empty(),
        "under {runner:?}, other bytes than the committed ones from {wrong:?}; found:\n{listing}"
    );
}

#[test]
fn every_algorithm_writes_the_committed_bytes_on_this_processor() {
    check(&[env!("CARGO_BIN_EXE_rone")]);
}

/// The processor models QEMU runs the binary as: a baseline x86-64, an x86-64-v2 and an
/// AVX2 machine with FMA.
const MODELS: [&str; 3] = ["qemu64", "Nehalem", "Haswell"];

#[test]
fn every_algorithm_writes_the_committed_bytes_under_qemu_s_processor_models() {
    // The models are x86-64 processors: elsewhere, the native test is the check.
    if !cfg!(target_arch = "x86_64") {
        return;
    }
    let qemu = "qemu-x86_64";
    if Command::new(qemu).arg("--version").output().is_err() {
        skip_outside_ci(&format!("no {qemu} (apt-get install qemu-user)"));
        return;
    }
    for model in MODELS {
        check(&[qemu, "-cpu", model, env!("CARGO_BIN_EXE_rone")]);
    }
}
