//! The `rone` binary end to end: a short run writes every output, `rone eval` reads its
//! controller, and bad input ends with a clear message and a non-zero exit.

use crate::common::{rone, skip_outside_ci, stderr, write_small_grid};
use std::path::Path;
use std::process::{Command, Output};

/// A failure: non-zero exit, a message that contains every one of `needles`, no panic.
fn fails_with(output: &Output, needles: &[&str]) {
    let message = stderr(output);
    assert!(
        !output.status.success(),
        "expected a failure, got success: {message}"
    );
    assert!(
        !message.contains("panicked"),
        "a panic instead of a message: {message}"
    );
    for needle in needles {
        assert!(
            message.contains(needle),
            "{needle:?} missing from: {message}"
        );
    }
}

const SHORT: [&str; 6] = [
    "--set",
    "method.budget=6000",
    "--set",
    "method.nve=50",
    "--set",
    "method.test_episodes=100",
];

#[test]
fn run_then_eval() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "run",
        "--out",
        "r",
        "--quiet",
        "--seed",
        "3",
        "--threads",
        "2",
    ];
    args.extend(SHORT);
    let output = rone(&args, dir.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let run = dir.path().join("r");
    for file in [
        "config.toml",
        "generations.csv",
        "best.json",
        "summary.json",
    ] {
        assert!(run.join(file).is_file(), "{file} missing");
    }
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("budget = 6000")
            && config.contains("seed = 3")
            && config.contains("eta_sigma"),
        "{config}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary["evaluations"].as_u64().unwrap() <= 6000);
    assert_eq!(summary["test"]["episodes"], 100);

    let output = rone(
        &["eval", "r/best.json", "--episodes", "50", "--seed", "9"],
        dir.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["episodes"], 50);
    for key in ["performance", "std", "min", "max"] {
        let value = report[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing"));
        assert!((0.0..=1.0).contains(&value), "{key} = {value}");
    }
    // The same seed gives the same report; the thread count does not matter.
    let again = rone(
        &[
            "eval",
            "r/best.json",
            "--episodes",
            "50",
            "--seed",
            "9",
            "--threads",
            "1",
        ],
        dir.path(),
    );
    assert_eq!(output.stdout, again.stdout);

    // An existing run folder is never overwritten unless asked.
    let mut args = vec!["run", "--out", "r", "--quiet"];
    args.extend(SHORT);
    fails_with(
        &rone(&args, dir.path()),
        &["r", "already exists", "--force"],
    );
    args.push("--force");
    assert!(rone(&args, dir.path()).status.success());
}

#[test]
fn run_with_an_experiment_file_and_the_default_folder() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("exp.toml"),
        "[problem]\nvariant = \"classic-markov\"\n[method]\nbudget = 6000\nnve = 20\n",
    )
    .unwrap();
    let output = rone(&["run", "exp.toml", "--quiet"], dir.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let best: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.path().join("runs/exp-seed1/best.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(best["problem"]["variant"], "classic-markov");
    assert_eq!(best["network"]["inputs"], 6);
    // A second run picks a fresh numbered folder.
    assert!(
        rone(&["run", "exp.toml", "--quiet"], dir.path())
            .status
            .success()
    );
    assert!(dir.path().join("runs/exp-seed1-2/best.json").is_file());
}

#[test]
fn bad_input_gets_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    fails_with(
        &rone(&["run", "missing.toml"], p),
        &["missing.toml", "cannot read"],
    );
    std::fs::write(p.join("typo.toml"), "[method]\nnees = 3\n").unwrap();
    fails_with(
        &rone(&["run", "typo.toml"], p),
        &["typo.toml", "nees", "`nee`", "`budget`"],
    );
    std::fs::write(p.join("type.toml"), "[method]\nnee = \"many\"\n").unwrap();
    fails_with(
        &rone(&["run", "type.toml"], p),
        &["type.toml", "method.nee"],
    );
    std::fs::write(p.join("syntax.toml"), "[method\n").unwrap();
    fails_with(&rone(&["run", "syntax.toml"], p), &["syntax.toml", "TOML"]);
    for (set, key) in [
        ("method.nee=0", "method.nee"),
        ("method.nve=0", "method.nve"),
        ("method.budget=-1", "method.budget"),
        ("method.budget=100", "method.budget"),
        ("method.frequency=2", "method.frequency"),
        ("algorithm.name=cma", "cma"),
        ("problem.variant=long", "long"),
    ] {
        fails_with(&rone(&["run", "--set", set, "--out", "x"], p), &[key]);
    }
    assert!(
        !p.join("x").exists(),
        "a refused experiment must not leave a run folder"
    );

    std::fs::write(p.join("other.json"), r#"{"format": "something-else/2"}"#).unwrap();
    fails_with(
        &rone(&["eval", "other.json"], p),
        &["other.json", "rone-controller/1", "something-else/2"],
    );
    fails_with(
        &rone(&["eval", "nothing.json"], p),
        &["nothing.json", "cannot read"],
    );
    let wrong_size = r#"{"format": "rone-controller/1", "problem": {"name": "double-pole"},
        "network": {"kind": "fully-recurrent", "inputs": 3, "hidden": 10, "outputs": 1, "activation": "tanh", "output_activation": "tanh"},
        "parameters": [0.1, 0.2], "performance": 0.5, "fitness": 0.5, "generation": 0, "evaluations": 0, "seed": 1}"#;
    std::fs::write(p.join("short.json"), wrong_size).unwrap();
    fails_with(
        &rone(&["eval", "short.json"], p),
        &["short.json", "2 parameters", "165"],
    );
}

#[test]
fn every_algorithm_runs_the_extended_double_pole_and_writes_the_same_outputs() {
    let dir = tempfile::tempdir().unwrap();
    for (name, extra) in [
        ("xnes", "algorithm.variant=lab"),
        ("snes", "algorithm.variant=textbook"),
        ("cmaes", "algorithm.active=true"),
        ("sss", "algorithm.parents=10"),
        ("openai-es", "controller.kind=lstm"),
        ("neat", "algorithm.population=50"),
    ] {
        let algorithm = format!("algorithm.name={name}");
        let mut args = vec![
            "run", "--out", name, "--quiet", "--set", &algorithm, "--set", extra,
        ];
        args.extend(SHORT);
        let output = rone(&args, dir.path());
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let folder = dir.path().join(name);
        for file in [
            "config.toml",
            "generations.csv",
            "best.json",
            "summary.json",
        ] {
            assert!(folder.join(file).exists(), "{name}: no {file}");
        }
        let config = std::fs::read_to_string(folder.join("config.toml")).unwrap();
        assert!(
            config.contains(&format!("name = \"{name}\"")),
            "{name}: {config}"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap())
                .unwrap();
        assert!(summary["evaluations"].as_u64().unwrap() <= 6000, "{name}");
        assert!(summary["generations"].as_u64().unwrap() >= 1, "{name}");
        // The saved controller reloads and evaluates.
        let output = rone(
            &["eval", &format!("{name}/best.json"), "--episodes", "20"],
            dir.path(),
        );
        assert!(output.status.success(), "{name}: {}", stderr(&output));
    }
}

#[test]
fn functions_prints_a_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let output = rone(
        &[
            "functions",
            "--algorithm",
            "cmaes",
            "--function",
            "ellipsoid",
            "--dim",
            "5",
            "--runs",
            "4",
            "--x0",
            "0.5",
            "--sigma0",
            "0.5",
            "--seed",
            "3",
        ],
        dir.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    assert_eq!(runs[0]["seed"], 3);
    assert_eq!(report["solved"], 4);
    let solved: Vec<u64> = runs
        .iter()
        .map(|r| r["evaluations_to_target"].as_u64().unwrap())
        .collect();
    assert!(
        runs.iter()
            .all(|r| r["final_value"].as_f64().unwrap() <= 1e-8)
    );
    assert_eq!(report["min"].as_u64(), solved.iter().min().copied());
    assert_eq!(report["max"].as_u64(), solved.iter().max().copied());
    let mut sorted = solved.clone();
    sorted.sort_unstable();
    assert_eq!(
        report["median"].as_f64().unwrap(),
        (sorted[1] + sorted[2]) as f64 / 2.0
    );
    assert_eq!(report["algorithm"]["name"], "cmaes");
    assert_eq!(report["algorithm"]["sigma0"], 0.5);

    // A run that cannot reach the target within its evaluations is reported as such.
    let output = rone(
        &[
            "functions",
            "--algorithm",
            "snes",
            "--function",
            "rosenbrock",
            "--runs",
            "2",
            "--max-evals",
            "2000",
        ],
        dir.path(),
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["solved"], 0);
    assert!(report["median"].is_null() && report["runs"][0]["evaluations_to_target"].is_null());

    // The names come from the list of algorithms, PGPE's among them.
    fails_with(
        &rone(&["functions", "--algorithm", "nes"], dir.path()),
        &["--algorithm", "nes", "cmaes", "pgpe"],
    );
    fails_with(
        &rone(&["functions", "--set", "population=1"], dir.path()),
        &["algorithm.population", "from 2 to 1000000"],
    );
    fails_with(
        &rone(&["functions", "--function", "sphre"], dir.path()),
        &["sphre", "rosenbrock"],
    );
    // NEAT evolves networks, not vectors: it is not one of the choices here.
    fails_with(
        &rone(&["functions", "--algorithm", "neat"], dir.path()),
        &["'neat'", "--algorithm", "cmaes"],
    );
}

#[test]
fn a_neat_controller_holds_its_genome_and_bad_genomes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let mut args = vec![
        "run",
        "--out",
        "n",
        "--quiet",
        "--set",
        "algorithm.name=neat",
        "--set",
        "algorithm.population=40",
    ];
    args.extend(SHORT);
    let output = rone(&args, p);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = std::fs::read_to_string(p.join("n/best.json")).unwrap();
    let best: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(best["network"]["kind"], "neat");
    assert_eq!(best["network"]["inputs"], 3);
    assert_eq!(best["network"]["bias_input"], 1.0);
    let nodes = best["genome"]["nodes"].as_array().unwrap();
    let kinds: Vec<&str> = nodes.iter().map(|n| n["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds[..5], ["input", "input", "input", "bias", "output"]);
    let connections = best["genome"]["connections"].as_array().unwrap();
    assert!(connections.len() >= 4);
    for key in ["innovation", "from", "to", "weight", "enabled"] {
        assert!(connections[0].get(key).is_some(), "no {key}");
    }
    assert!(
        best["activation_order"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!(4))
    );
    assert!(best.get("parameters").is_none());
    assert!(
        rone(&["eval", "n/best.json", "--episodes", "10"], p)
            .status
            .success()
    );

    // Edits that break the genome, each refused with what is wrong.
    let edit = |name: &str, change: &dyn Fn(&mut serde_json::Value)| {
        let mut value = best.clone();
        change(&mut value);
        std::fs::write(p.join(name), value.to_string()).unwrap();
        rone(&["eval", name], p)
    };
    fails_with(
        &edit("malformed.json", &|v| {
            v["genome"]["connections"] = "none".into()
        }),
        &["malformed.json", "genome.connections"],
    );
    fails_with(
        &edit("dangling.json", &|v| {
            v["genome"]["connections"][0]["from"] = 999.into()
        }),
        &["dangling.json", "node 999"],
    );
    fails_with(
        &edit("duplicate.json", &|v| {
            let first = v["genome"]["connections"][0].clone();
            v["genome"]["connections"]
                .as_array_mut()
                .unwrap()
                .insert(1, first);
        }),
        &["duplicate.json", "innovation number", "twice"],
    );
    fails_with(
        &edit("order.json", &|v| {
            v["activation_order"] = serde_json::json!([])
        }),
        &["order.json", "activation_order"],
    );
    fails_with(
        &edit("kind.json", &|v| {
            v["genome"]["nodes"][0]["kind"] = "output".into()
        }),
        &["kind.json", "inputs"],
    );
    fails_with(
        &edit("extra.json", &|v| v["network"]["hidden"] = 3.into()),
        &["extra.json", "network.hidden"],
    );
}

#[test]
fn classic_prints_runs_until_solved() {
    let dir = tempfile::tempdir().unwrap();
    let output = rone(
        &["classic", "xor", "--runs", "3", "--seed", "4"],
        dir.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["task"], "xor");
    assert_eq!(report["algorithm"]["name"], "neat");
    assert_eq!(report["algorithm"]["recurrent"], false);
    assert!(report["network"].is_null());
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    assert_eq!(runs[2]["seed"], 6);
    let solved: Vec<f64> = runs
        .iter()
        .filter_map(|r| r["evaluations"].as_f64())
        .collect();
    assert_eq!(report["solved"], solved.len());
    assert!(!solved.is_empty());
    let mean = solved.iter().sum::<f64>() / solved.len() as f64;
    assert!((report["mean"].as_f64().unwrap() - mean).abs() < 1e-9);
    assert!(report["median"].as_f64().is_some());

    // A vector algorithm on the double pole with velocities, its default perceptron.
    let output = rone(
        &[
            "classic",
            "dpv",
            "--algorithm",
            "cmaes",
            "--runs",
            "2",
            "--max-evals",
            "3000",
        ],
        dir.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["network"]["kind"], "feed-forward");
    assert_eq!(report["network"]["hidden"], 0);
    assert_eq!(report["network"]["inputs"], 6);
    for run in report["runs"].as_array().unwrap() {
        assert!(run["evaluations_spent"].as_u64().unwrap() <= 3000);
        assert_eq!(
            run["evaluations"].is_null(),
            run["generalisation"].is_null()
        );
    }

    fails_with(
        &rone(&["classic", "dpvv"], dir.path()),
        &["dpvv", "dpv", "dpnv", "xor"],
    );
    fails_with(
        &rone(
            &[
                "classic",
                "dpnv",
                "--algorithm",
                "xnes",
                "--kind",
                "elman",
                "--hidden",
                "0",
            ],
            dir.path(),
        ),
        &["controller.hidden", "elman"],
    );
    fails_with(
        &rone(&["classic", "xor", "--set", "threshold=-1"], dir.path()),
        &["algorithm.threshold", "positive"],
    );
}

#[test]
fn sweep_runs_a_grid_and_skips_what_is_done() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::write(
        p.join("base.toml"),
        "[method]\nbudget = 3000\nnee = 5\nnve = 20\n[controller]\nhidden = 3\n",
    )
    .unwrap();
    std::fs::write(
        p.join("grid.toml"),
        "experiment = \"base.toml\"\nreplications = 2\n[grid]\n\"method.frequency\" = [0.0, 1.0]\n",
    )
    .unwrap();
    let output = rone(&["sweep", "grid.toml", "--jobs", "2"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["runs"], 4);
    assert_eq!(report["ran"], 4);
    assert!(p.join("sweeps/grid/c001-r01/summary.json").is_file());
    assert!(p.join("sweeps/grid/sweep.json").is_file());
    let again = rone(&["sweep", "grid.toml"], p);
    let report: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(
        (report["skipped"].as_u64(), report["ran"].as_u64()),
        (Some(4), Some(0))
    );
    fails_with(
        &rone(&["sweep", "nothing.toml"], p),
        &["nothing.toml", "cannot read"],
    );
    let output = rone(
        &["report", "sweeps/grid", "--compare", "method.frequency"],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let md = std::fs::read_to_string(p.join("sweeps/grid/report.md")).unwrap();
    assert!(
        md.contains("between the cells that differ in `method.frequency` alone"),
        "{md}"
    );
    fails_with(
        &rone(&["report", "sweeps/grid", "--compare", "method.nee"], p),
        &["--compare method.nee", "method.frequency"],
    );
}

/// A sweep run as the array tasks of its Slurm batch script, each a separate process
/// with the variables Slurm sets, all at once: the report of the unsharded sweep.
#[test]
fn a_sweep_sharded_by_its_batch_script_reports_as_the_unsharded_one() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_small_grid(p, ["xnes", "sss"]);
    let output = rone(
        &["sweep", "grid.toml", "--slurm", "3", "--out", "sharded"],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("sbatch"), "{}", stderr(&output));
    let script = p.join("sharded/sweep.sbatch");
    let tasks: Vec<_> = (0..3)
        .map(|k| {
            Command::new("bash")
                .arg(&script)
                .env("SLURM_ARRAY_TASK_ID", k.to_string())
                .env("SLURM_ARRAY_TASK_COUNT", "3")
                .env("SLURM_CPUS_PER_TASK", "1")
                .current_dir(p)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let tasks: Vec<Output> = tasks
        .into_iter()
        .map(|task| task.wait_with_output().unwrap())
        .collect();
    for (k, task) in tasks.iter().enumerate() {
        assert!(task.status.success(), "task {k}: {}", stderr(task));
        let report: serde_json::Value = serde_json::from_slice(&task.stdout).unwrap();
        assert_eq!(report["shard"], format!("{k}/3"));
    }
    let output = rone(&["sweep", "grid.toml", "--out", "whole", "--jobs", "2"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    for folder in ["sharded", "whole"] {
        let output = rone(&["report", folder], p);
        assert!(output.status.success(), "{}", stderr(&output));
    }
    for file in ["report.json", "report.md", "sweep.json"] {
        assert_eq!(
            std::fs::read(p.join("sharded").join(file)).unwrap(),
            std::fs::read(p.join("whole").join(file)).unwrap(),
            "{file}"
        );
    }
    fails_with(
        &rone(&["sweep", "grid.toml", "--shard", "3/3"], p),
        &["3/3", "K/N"],
    );
    fails_with(
        &rone(&["sweep", "grid.toml", "--shard", "0/2", "--slurm", "2"], p),
        &["--slurm"],
    );
}

#[test]
fn the_figures_study_runs_once_for_its_three_figures() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let args = ["--scale", "0.00015", "--replications", "1", "--out", "figs"];
    let output = rone(&[&["reproduce", "fig6"][..], &args].concat(), p);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("5 runs (0 already finished)"));
    let output = rone(&[&["reproduce", "fig8"][..], &args].concat(), p);
    assert!(stderr(&output).contains("5 runs (5 already finished)"));
    let md = std::fs::read_to_string(p.join("figs/report.md")).unwrap();
    assert!(md.contains("Beside the paper (Figures 6, 7 and 8)"), "{md}");
    assert!(
        md.contains("| xNES | 0.") && md.contains("/ 0.607 |"),
        "{md}"
    );
    for figure in ["performance", "best-so-far", "best-found"] {
        assert!(p.join("figs").join(format!("{figure}.png")).is_file());
    }
    // Another study in the same folder is refused, and the folder keeps its study.
    let output = rone(&[&["reproduce", "table1"][..], &args].concat(), p);
    fails_with(&output, &["another sweep"]);
    let study = std::fs::read_to_string(p.join("figs/study.json")).unwrap();
    assert!(study.contains("\"figures\""), "{study}");
    assert!(study.contains("\"network\": \"by-method\""), "{study}");
    fails_with(&rone(&["reproduce", "fig9"], p), &["fig9", "fig6"]);
    // The paper's network: a study of its own, recorded in its folder; NEAT keeps its
    // own networks.
    let paper = [&["reproduce", "fig6", "--network", "paper"][..], &args].concat();
    fails_with(&rone(&paper, p), &["figs", "--network by-method"]);
    let mut paper = paper;
    *paper.last_mut().unwrap() = "figs-paper";
    let output = rone(&paper, p);
    assert!(output.status.success(), "{}", stderr(&output));
    let study = std::fs::read_to_string(p.join("figs-paper/study.json")).unwrap();
    assert!(study.contains("\"network\": \"paper\""), "{study}");
    let sweep = std::fs::read_to_string(p.join("figs-paper/sweep.toml")).unwrap();
    assert_eq!(
        sweep.matches("\"controller.bias_input\" = 0.5").count(),
        4,
        "{sweep}"
    );
    fails_with(
        &rone(&["reproduce", "fig6", "--network", "lab"], p),
        &["lab", "by-method", "rone", "paper"],
    );
    // The same study with another set-up in its folder is named with the option that
    // resumes it, and the folder is left as it was; so is a folder of a rone that
    // recorded no set-up (every study then ran rone's network).
    let before = std::fs::read_to_string(p.join("figs-paper/sweep.toml")).unwrap();
    let default = [&["reproduce", "fig6"][..], &args[..5], &["figs-paper"]].concat();
    fails_with(&rone(&default, p), &["figs-paper", "--network paper"]);
    let now = std::fs::read_to_string(p.join("figs-paper/sweep.toml")).unwrap();
    assert_eq!(now, before);
    let study_json = p.join("figs-paper/study.json");
    let mut recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&study_json).unwrap()).unwrap();
    recorded.as_object_mut().unwrap().remove("network");
    std::fs::write(&study_json, recorded.to_string()).unwrap();
    fails_with(&rone(&default, p), &["figs-paper", "--network rone"]);
}

/// Whether TORCS is installed; outside CI (`CI=true`), a test that needs it says so and
/// is skipped.
fn torcs_installed() -> bool {
    match rone::problems::car_racing::Torcs::locate() {
        Ok(_) => true,
        Err(e) => {
            skip_outside_ci(&e.to_string());
            false
        }
    }
}

#[test]
fn torcs_check_baseline_and_trace() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    if !torcs_installed() {
        // Without TORCS the check names what is missing and fails.
        let output = rone(&["torcs", "check"], p);
        assert!(!output.status.success());
        return;
    }
    let output = rone(&["torcs", "check"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        text.contains("ok       TORCS races: Inferno drove"),
        "{text}"
    );
    let output = rone(
        &[
            "torcs",
            "baseline",
            "--episodes",
            "2",
            "--seed",
            "3",
            "--steps",
            "5000",
        ],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let baseline: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let episodes = baseline["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 2);
    let mean =
        (episodes[0]["fitness"].as_f64().unwrap() + episodes[1]["fitness"].as_f64().unwrap()) / 2.0;
    assert!((baseline["fitness"].as_f64().unwrap() - mean).abs() < 1e-9);
    assert_eq!(baseline["gears"], "paper");
    assert!(
        baseline["setup"]
            .as_str()
            .unwrap()
            .contains("Inferno's own")
    );
    // 10 s from a standing start: a few hundred metres.
    assert!(
        episodes
            .iter()
            .all(|e| (200.0..600.0).contains(&e["distance"].as_f64().unwrap()))
    );
    fails_with(
        &rone(&["torcs", "baseline", "--driver", "berniw"], p),
        &["--driver berniw", "inferno"],
    );
    fails_with(
        &rone(&["torcs", "baseline", "--gears", "auto"], p),
        &["auto", "paper", "own"],
    );
    fails_with(
        &rone(&["torcs", "baseline", "--fuel", "90"], p),
        &["--fuel 90", "(0, 85]"],
    );
    fails_with(
        &rone(
            &["torcs", "baseline", "--fuel", "20", "--setup", "default"],
            p,
        ),
        &["--fuel", "--setup inferno"],
    );
    fails_with(
        &rone(&["torcs", "baseline", "--setup", "race"], p),
        &["race", "inferno", "default"],
    );
    let output = rone(
        &[
            "torcs",
            "trace",
            "--inferno",
            "--start",
            "500",
            "--out",
            "lap",
        ],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let png = std::fs::read(p.join("lap/lap.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{}",
        png.len()
    );
    let svg = std::fs::read_to_string(p.join("lap/lap.svg")).unwrap();
    assert!(svg.contains("km/h") && svg.contains("CG Speedway 1"));
    fails_with(
        &rone(&["torcs", "trace"], p),
        &["controller file or --inferno"],
    );
}

/// Debian's Chromium, or none (and why) outside CI.
fn chromium() -> Option<&'static str> {
    let path = "/usr/bin/chromium";
    if Path::new(path).is_file() {
        Some(path)
    } else {
        skip_outside_ci(&format!("no Chromium at {path} (apt-get install chromium)"));
        None
    }
}

/// Chromium, headless, on `page` for `budget` ms of virtual time, with `args`.
fn headless(chromium: &str, page: &Path, budget: u32, args: &[&str], profile: &Path) -> Output {
    Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--virtual-time-budget={budget}"))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs")
}

#[test]
fn a_replay_plays_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::write(
        p.join("swarm.toml"),
        "[problem]\nname = \"swarm-foraging\"\n[method]\nnee = 6\nnve = 20\nbudget = 160\n\
         test_episodes = 0\n",
    )
    .unwrap();
    let output = rone(&["run", "swarm.toml", "--out", "swarm"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let output = rone(
        &[
            "replay",
            "swarm/best.json",
            "--seed",
            "3",
            "--out",
            "swarm.html",
        ],
        p,
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("1001 frames"));
    let page = p.join("swarm.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page needs no network"
    );
    // The double pole too.
    let output = rone(&["run", "--set", "method.budget=3000", "--out", "pole"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let output = rone(&["replay", "pole/best.json", "--out", "pole.html"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let pole_frames: u32 = stderr(&output)
        .split(": ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    fails_with(&rone(&["replay", "missing.json"], p), &["missing.json"]);
    let Some(chromium) = chromium() else { return };
    for (name, frames) in [("swarm.html", 1001), ("pole.html", pole_frames)] {
        // The page loads without errors and its animation advances.
        let dom = headless(
            chromium,
            &p.join(name),
            3000,
            &["--dump-dom"],
            &p.join("profile"),
        );
        let dom = String::from_utf8_lossy(&dom.stdout).into_owned();
        let frame: u32 = dom
            .split("rone replay, frame ")
            .nth(1)
            .and_then(|rest| rest.split('<').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| {
                panic!(
                    "{name}: no frame in its title: {}",
                    &dom[..dom.len().min(300)]
                )
            });
        // At 50 frames a simulated second, 3 s advance it to frame 10 or its end.
        assert!(
            frame >= 10.min(frames - 1) && frame > 0,
            "{name}: the animation did not advance (frame {frame} of {frames})"
        );
        assert!(!dom.contains("<title>error"), "{name}: {dom}");
    }
    // A screenshot of the swarm shows the arena, the nest and the robots: of its first
    // frames, where the episode's conditions put the robots whatever the controller
    // (later frames depend on what the controller evolved, and the robots may then stand
    // on the nest). They start around the nest and cover most of it: seed 3 leaves 2,844
    // of its pixels visible, seeds 1 to 5 from 1,961 to 2,844 (measured).
    let shot = p.join("shot.png");
    headless(
        chromium,
        &page,
        30,
        &[
            "--window-size=700,960",
            &format!("--screenshot={}", shot.display()),
        ],
        &p.join("profile"),
    );
    let image = resvg::tiny_skia::Pixmap::decode_png(&std::fs::read(&shot).unwrap()).unwrap();
    let count = |rgb: (u8, u8, u8)| {
        image
            .pixels()
            .iter()
            .filter(|px| (px.red(), px.green(), px.blue()) == rgb)
            .count()
    };
    // Robot bodies (#f2c14e), the nest (#9a9a9a) and the arena's floor (#e8f0d8).
    assert!(
        count((0xf2, 0xc1, 0x4e)) > 2000,
        "robots: {}",
        count((0xf2, 0xc1, 0x4e))
    );
    assert!(
        count((0x9a, 0x9a, 0x9a)) > 1500,
        "nest: {}",
        count((0x9a, 0x9a, 0x9a))
    );
    assert!(
        count((0xe8, 0xf0, 0xd8)) > 50_000,
        "floor: {}",
        count((0xe8, 0xf0, 0xd8))
    );
}

/// A finished small run of the default experiment in `dir/name`.
fn small_run(dir: &Path, name: &str) {
    let mut args = vec!["run", "--out", name, "--quiet"];
    args.extend(SHORT);
    let output = rone(&args, dir);
    assert!(output.status.success(), "{}", stderr(&output));
}

/// What is at `path`: a link's target, or a file's bytes (none if nothing is there).
fn state(path: &Path) -> Option<Result<std::path::PathBuf, Vec<u8>>> {
    let meta = std::fs::symlink_metadata(path).ok()?;
    Some(if meta.is_symlink() {
        Ok(std::fs::read_link(path).unwrap())
    } else if meta.is_file() {
        Err(std::fs::read(path).unwrap())
    } else {
        Err(Vec::new())
    })
}

/// Makes the FIFO `path`.
fn fifo(path: &Path) {
    let name = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(name.as_ptr(), 0o600) }, 0);
}

/// Every command that writes, pointed at a file rone did not write (the user's, its
/// own input, a link, a FIFO, a figure or report of the user's), refuses and leaves
/// the file, the link and its target as they were; pointed at its own output, it
/// replaces it.
#[test]
fn no_command_writes_over_a_file_rone_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    small_run(p, "r");
    std::fs::write(p.join("notes.md"), "my notes").unwrap();
    std::fs::write(p.join("outside.txt"), "elsewhere").unwrap();
    std::os::unix::fs::symlink(p.join("outside.txt"), p.join("page.html")).unwrap();
    fifo(&p.join("pipe.html"));
    write_small_grid(p, ["xnes", "sss"]);
    let output = rone(&["sweep", "grid.toml", "--out", "s"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    std::fs::create_dir(p.join("t")).unwrap();
    std::os::unix::fs::symlink(p.join("outside.txt"), p.join("t/report.md")).unwrap();
    std::fs::create_dir(p.join("study")).unwrap();
    std::fs::write(p.join("study/sweep.toml"), "# my sweep\n").unwrap();
    let cases: [(&str, &[&str], &str, &[&str]); 9] = [
        (
            "a replay over its own controller",
            &["replay", "r/best.json", "--out", "r/best.json"],
            "r/best.json",
            &["is the controller file being replayed"],
        ),
        (
            "a replay over a run's config.toml",
            &["replay", "r/best.json", "--out", "r/config.toml"],
            "r/config.toml",
            &["r/config.toml", "not a replay page written by rone"],
        ),
        (
            "a replay over the user's notes",
            &["replay", "r/best.json", "--out", "notes.md"],
            "notes.md",
            &["notes.md", "not a replay page written by rone"],
        ),
        (
            "a replay through a link",
            &["replay", "r/best.json", "--out", "page.html"],
            "page.html",
            &["page.html", "is a symbolic link"],
        ),
        (
            "a replay into a FIFO",
            &["replay", "r/best.json", "--out", "pipe.html"],
            "pipe.html",
            &["pipe.html", "is a FIFO"],
        ),
        (
            "a report over the user's report.md",
            &["report", "s"],
            "s/report.md",
            &["s/report.md", "not a sweep report written by rone"],
        ),
        (
            "a report over the user's figure",
            &["report", "s"],
            "s/performance.png",
            &["s/performance.png", "not a PNG figure drawn by rone"],
        ),
        (
            "a study over the user's sweep file",
            &[
                "reproduce",
                "table1",
                "--scale",
                "0.001",
                "--replications",
                "1",
                "--out",
                "study",
            ],
            "study/sweep.toml",
            &[
                "study/sweep.toml",
                "not a study's sweep file written by rone",
            ],
        ),
        (
            "a forced run over its own experiment file",
            &["run", "r/config.toml", "--out", "r", "--force"],
            "r/config.toml",
            &["r/config.toml", "which this command reads"],
        ),
    ];
    for (name, args, protected, needles) in cases {
        let path = p.join(protected);
        match protected {
            "s/report.md" => std::fs::write(&path, "# My own report\n").unwrap(),
            "s/performance.png" => {
                let _ = std::fs::remove_file(p.join("s/report.md"));
                std::fs::write(&path, "my picture").unwrap();
            }
            _ => {}
        }
        let before = (state(&path), state(&p.join("outside.txt")));
        let output = rone(args, p);
        assert!(!output.status.success(), "{name}: it succeeded");
        let message = stderr(&output);
        assert!(!message.contains("panicked"), "{name}: {message}");
        for needle in needles {
            assert!(
                message.contains(needle),
                "{name}: {needle:?} missing from {message}"
            );
        }
        assert_eq!(
            (state(&path), state(&p.join("outside.txt"))),
            before,
            "{name}: the file was changed"
        );
        assert!(
            state(&p.join(format!("{protected}.tmp"))).is_none(),
            "{name}: a temporary was left"
        );
    }
    // A report through a link named report.md, to a file outside the sweep folder.
    std::fs::remove_file(p.join("s/performance.png")).unwrap();
    std::fs::remove_file(p.join("s/report.md")).unwrap();
    std::os::unix::fs::symlink(p.join("outside.txt"), p.join("s/report.md")).unwrap();
    let output = rone(&["report", "s"], p);
    assert!(
        stderr(&output).contains("is a symbolic link"),
        "{}",
        stderr(&output)
    );
    assert_eq!(
        std::fs::read_to_string(p.join("outside.txt")).unwrap(),
        "elsewhere"
    );
    // rone's own outputs are replaced.
    std::fs::remove_file(p.join("s/report.md")).unwrap();
    for _ in 0..2 {
        let output = rone(&["report", "s"], p);
        assert!(output.status.success(), "{}", stderr(&output));
        let output = rone(&["replay", "r/best.json", "--out", "mine.html"], p);
        assert!(output.status.success(), "{}", stderr(&output));
    }
}

/// `--force` works on the run folder however it is named (`.`, `DIR/.`, a link to it)
/// and says what it removed; the folder that is removed from stays.
#[test]
fn force_resolves_its_folder_and_says_what_it_removed() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    small_run(p, "r");
    std::os::unix::fs::symlink(p.join("r"), p.join("latest")).unwrap();
    for (cwd, out) in [("r", "."), ("", "r/."), ("", "latest")] {
        let mut args = vec!["run", "--out", out, "--force", "--quiet", "--seed", "4"];
        args.extend(SHORT);
        let output = rone(&args, &p.join(cwd));
        let message = stderr(&output);
        assert!(output.status.success(), "{out}: {message}");
        assert!(
            message.contains(
                "--force removed the run it held (best.json, config.toml, \
                              generations.csv, summary.json)"
            ),
            "{out}: {message}"
        );
        assert!(p.join("r/summary.json").is_file(), "{out}: no new run");
        assert!(
            std::fs::symlink_metadata(p.join("latest"))
                .unwrap()
                .is_symlink()
        );
        let config = std::fs::read_to_string(p.join("r/config.toml")).unwrap();
        assert!(config.contains("seed = 4"), "{out}: {config}");
    }
}

/// A write that fails midway (a full disk, here a file-size limit) leaves the file it
/// would have replaced as it was and no temporary.
#[test]
fn a_failed_write_leaves_the_old_file_whole() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    small_run(p, "r");
    let output = rone(&["replay", "r/best.json", "--out", "page.html"], p);
    assert!(output.status.success(), "{}", stderr(&output));
    let before = std::fs::read(p.join("page.html")).unwrap();
    assert!(before.len() > 4 << 10, "a page of {} bytes", before.len());
    let limited = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 4; exec '{}' replay r/best.json --seed 3 --out page.html",
            env!("CARGO_BIN_EXE_rone")
        ))
        .current_dir(p)
        .output()
        .unwrap();
    fails_with(&limited, &["page.html", "File too large"]);
    assert_eq!(std::fs::read(p.join("page.html")).unwrap(), before);
    assert!(!p.join("page.html.tmp").exists(), "a temporary was left");
}

/// Absurd input ends at once with a message naming what is wrong and what is allowed:
/// no abort, no panic, no hang, no thousands of threads.
#[test]
fn absurd_input_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    small_run(p, "r");
    write_small_grid(p, ["xnes", "sss"]);
    fifo(&p.join("fifo.toml"));
    std::fs::write(
        p.join("line\nbreak.toml"),
        std::fs::read(p.join("grid.toml")).unwrap(),
    )
    .unwrap();
    let deep = format!("{}b=1", "a.".repeat(60_000));
    let cases: [(&[&str], &[&str]); 12] = [
        (
            &["run", "--set", "run.threads=100000"],
            &["run.threads", "at most"],
        ),
        (&["run", "--threads", "100000"], &["run.threads", "at most"]),
        (
            &["sweep", "grid.toml", "--jobs", "100000"],
            &["--jobs", "at most"],
        ),
        (
            &["eval", "r/best.json", "--episodes", "10000000000"],
            &["10000000000 episodes", "1000000"],
        ),
        (
            &["eval", "r/best.json", "--threads", "100000"],
            &["100000 threads"],
        ),
        (&["run", "--set", &deep], &["60001 parts", "at most 8"]),
        (
            &["run", "--set", "method.nee=20\nmethod.nve=5"],
            &["line break"],
        ),
        (&["run", "fifo.toml"], &["fifo.toml", "is a FIFO"]),
        (&["sweep", "fifo.toml"], &["fifo.toml", "is a FIFO"]),
        (
            &[
                "run",
                "--set",
                "algorithm.name=neat",
                "--set",
                "algorithm.population=100000",
                "--set",
                "method.nee=100000",
            ],
            &["method.nee", "one generation may hold"],
        ),
        (
            &["sweep", "line\nbreak.toml", "--slurm", "2"],
            &["newline", "batch script"],
        ),
        (
            &["torcs", "baseline", "--episodes", "10000000000"],
            &["--episodes 10000000000"],
        ),
    ];
    for (args, needles) in cases {
        let mut args = args.to_vec();
        if args[0] == "run" {
            args.extend(["--out", "refused"]);
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_rone"))
            .args(&args)
            .current_dir(p)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while child.try_wait().unwrap().is_none() {
            if std::time::Instant::now() > deadline {
                child.kill().unwrap();
                panic!("{args:?} did not end in a minute");
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        fails_with(&child.wait_with_output().unwrap(), needles);
        assert!(!p.join("refused").exists(), "{args:?} made a run folder");
    }
    // A step size that overflows: a named error, and no controller of null parameters.
    let mut args = vec![
        "run",
        "--out",
        "diverged",
        "--set",
        "algorithm.sigma0=1e308",
    ];
    args.extend(SHORT);
    fails_with(
        &rone(&args, p),
        &["generation 0", "diverged", "not all finite"],
    );
    assert!(!p.join("diverged/best.json").exists());
}

/// The README's first command (`cargo run --release -- run`) builds the `rone` binary
/// and what it links, nothing else: the workspace's default members leave out the
/// Python package's crate and the TORCS module, and nothing the binary depends on, by
/// any path of the lock file (every feature and build script included), is PyO3.
#[test]
fn the_first_command_builds_no_python_and_no_torcs_module() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let read = |name: &str| -> toml::Table {
        std::fs::read_to_string(root.join(name))
            .unwrap()
            .parse()
            .unwrap()
    };
    let workspace = read("Cargo.toml");
    let defaults: Vec<&str> = workspace["workspace"]["default-members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert!(defaults.contains(&"crates/rone-cli"), "{defaults:?}");
    for left_out in ["crates/rone-py", "crates/rone-torcs"] {
        assert!(
            !defaults.contains(&left_out),
            "{left_out} is built by cargo run"
        );
    }
    let lock = read("Cargo.lock");
    let packages = lock["package"].as_array().unwrap();
    let dependencies = |name: &str| -> Vec<String> {
        packages
            .iter()
            .filter(|p| p["name"].as_str() == Some(name))
            .flat_map(|p| p.get("dependencies").and_then(|d| d.as_array()).cloned())
            .flatten()
            .map(|d| d.as_str().unwrap().split(' ').next().unwrap().to_string())
            .collect()
    };
    let mut seen = std::collections::BTreeSet::new();
    let mut next = vec!["rone-cli".to_string()];
    while let Some(name) = next.pop() {
        if seen.insert(name.clone()) {
            next.extend(dependencies(&name));
        }
    }
    assert!(seen.contains("rone") && seen.contains("clap"), "{seen:?}");
    for crate_name in ["pyo3", "pyo3-ffi", "numpy", "rone-py", "rone-torcs"] {
        assert!(
            !seen.contains(crate_name),
            "the binary depends on {crate_name}"
        );
    }
}
