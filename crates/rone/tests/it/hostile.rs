//! Hostile input, table-driven: every file rone reads (experiment, sweep, controller,
//! checkpoint, `generations.csv`, `sweep.json`), truncated, of the wrong types or sizes,
//! with unknown keys, NaN and infinities, of another experiment or a future format, of
//! 100 MB, nested 10⁵ levels deep, gives an error that names the file and what is wrong:
//! never a panic, never a hang, never an exhausted memory.

use rone::checkpoint::Checkpoint;
use rone::config::{Experiment, ExperimentFile};
use rone::controller::ControllerFile;
use rone::run::{GenerationRecord, Run};
use rone::sweep::{Manifest, Sweep};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// A case: its name, what it reads (giving the error's text), what the error must say.
type Case<'a> = (&'a str, Box<dyn Fn() -> String + 'a>, &'a [&'a str]);

fn check(cases: Vec<Case>) {
    for (name, read, needles) in cases {
        let message = read();
        for needle in needles {
            assert!(
                message.contains(needle),
                "{name}: {needle:?} missing from: {message}"
            );
        }
        assert!(
            message.len() < 600,
            "{name}: a message of {} bytes",
            message.len()
        );
    }
}

/// A sparse file of 100 MB (no disk is used for its zeros).
fn huge(path: &Path) {
    std::fs::File::create(path)
        .unwrap()
        .set_len(100 << 20)
        .unwrap();
}

fn nested(open: &str, close: &str) -> String {
    format!("{}{}", open.repeat(100_000), close.repeat(100_000))
}

#[test]
fn experiment_and_sweep_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let load = |text: String| {
        move || {
            Experiment::load(&text, "exp.toml", &[])
                .map(|_| "accepted".to_string())
                .unwrap_or_else(|e| e.to_string())
        }
    };
    let sweep = |text: String| {
        let path = p.join("sweep.toml");
        move || {
            Sweep::load(&text, &path)
                .map(|_| "accepted".to_string())
                .unwrap_or_else(|e| e.to_string())
        }
    };
    huge(&p.join("huge.toml"));
    let read = |name: &str| {
        let path = p.join(name);
        move || {
            rone::files::read_text(&path, "an experiment file", 1 << 20)
                .unwrap_err()
                .to_string()
        }
    };
    std::fs::write(p.join("base-huge.toml"), "").unwrap();
    huge(&p.join("base-huge.toml"));
    let file = ExperimentFile {
        run: rone::config::RunConfig {
            seed: u64::MAX,
            ..Default::default()
        },
        ..Default::default()
    };
    let cases: Vec<Case> =
        vec![
        (
            "truncated",
            Box::new(load("[method]\nnee = ".into())),
            &["exp.toml", "TOML", "line 2"],
        ),
        (
            "wrong type",
            Box::new(load("[method]\nnee = \"many\"\n".into())),
            &["exp.toml", "method.nee", "string"],
        ),
        (
            "unknown key",
            Box::new(load("[method]\nnees = 3\n".into())),
            &["exp.toml", "nees", "`nee`"],
        ),
        (
            "unknown section",
            Box::new(load("[methods]\nnee = 3\n".into())),
            &["exp.toml", "methods"],
        ),
        (
            "wrong size",
            Box::new(load("[controller]\nhidden = -4\n".into())),
            &["controller.hidden = -4"],
        ),
        (
            "bias input not a number",
            Box::new(load("[controller]\nbias_input = nan\n".into())),
            &["exp.toml", "controller.bias_input = NaN", "finite"],
        ),
        (
            "unknown action",
            Box::new(load("[controller]\naction = \"centered\"\n".into())),
            &["exp.toml", "controller.action", "`centred`"],
        ),
        (
            "absurd network",
            Box::new(load("[controller]\nhidden = 1000000000000\n".into())),
            &["controller.hidden = 1000000000000", "at most 100000"],
        ),
        (
            "absurd population",
            Box::new(load("[algorithm]\npopulation = 1000000000000\n".into())),
            &["algorithm.population = 1000000000000", "1000000"],
        ),
        (
            "absurd generation",
            Box::new(load("[algorithm]\nname = \"snes\"\npopulation = 1000000\n".into())),
            &["algorithm.population", "numbers a generation"],
        ),
        (
            "too many parameters for a covariance",
            Box::new(load("[controller]\nhidden = 200\n".into())),
            &["xnes", "at most 10000 parameters"],
        ),
        (
            "absurd episodes",
            Box::new(load("[method]\nnee = 1000000000\n".into())),
            &["method.nee = 1000000000"],
        ),
        (
            "absurd swarm",
            Box::new(load("[problem]\nname = \"swarm-foraging\"\nrobots = 4000000000\n".into())),
            &["problem.robots = 4000000000"],
        ),
        (
            "absurd episode length",
            Box::new(load("[problem]\nmax_steps = 4000000000\n".into())),
            &["problem.max_steps = 4000000000"],
        ),
        (
            "NaN",
            Box::new(load("[method]\nfrequency = nan\n".into())),
            &["method.frequency = NaN", "[0, 1]"],
        ),
        (
            "infinity",
            Box::new(load("[problem]\ncart_mass = inf\n".into())),
            &["problem.cart_mass = inf"],
        ),
        (
            "seed beyond TOML",
            Box::new(load("[run]\nseed = 9223372036854775808\n".into())),
            &["exp.toml", "TOML", "line 2"],
        ),
        (
            "seed beyond i64",
            Box::new(move || file.resolve("exp.toml").unwrap_err().to_string()),
            &["run.seed = 18446744073709551615", "9223372036854775807"],
        ),
        (
            "negative checkpoint interval",
            Box::new(load("[run]\ncheckpoint_seconds = -1.0\n".into())),
            &["run.checkpoint_seconds"],
        ),
        (
            "100 MB",
            Box::new(read("huge.toml")),
            &["huge.toml", "104857600 bytes", "an experiment file"],
        ),
        ("folder", Box::new(read(".")), &["not a regular file"]),
        (
            "nested arrays",
            Box::new(load(format!("a = {}", nested("[", "]")))),
            &["exp.toml", "line 1", "recurse"],
        ),
        (
            "nested tables",
            Box::new(load(format!("a = {}", nested("{b = ", "}")))),
            &["exp.toml", "line 1", "recurse"],
        ),
        (
            "sweep: truncated",
            Box::new(sweep("[grid]\n\"method.nee\" = [1, ".into())),
            &["sweep.toml", "TOML"],
        ),
        (
            "sweep: unknown key",
            Box::new(sweep("replication = 3\n".into())),
            &["sweep.toml", "replication", "replications"],
        ),
        (
            "sweep: wrong type",
            Box::new(sweep("replications = \"two\"\n".into())),
            &["sweep.toml", "replications"],
        ),
        (
            "sweep: wrong size",
            Box::new(sweep("replications = 0\n".into())),
            &["sweep.toml", "replications = 0"],
        ),
        (
            "sweep: grid not a list",
            Box::new(sweep("[grid]\n\"method.nee\" = 3\n".into())),
            &["grid.\"method.nee\"", "list"],
        ),
        (
            "sweep: a bad setting",
            Box::new(sweep("[grid]\n\"method.nee\" = [0]\n".into())),
            &["method.nee = 0"],
        ),
        (
            "sweep: too many runs",
            Box::new(sweep(
                "replications = 1000\n[grid]\n\"method.nee\" = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n\
                 \"method.nve\" = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]\n"
                    .into(),
            )),
            &["sweep.toml", "more than 100000 runs"],
        ),
        (
            "sweep: nested",
            Box::new(sweep(format!("a = {}", nested("[", "]")))),
            &["sweep.toml", "recurse"],
        ),
        (
            "sweep: 100 MB base",
            Box::new(sweep("experiment = \"base-huge.toml\"\n".into())),
            &["base-huge.toml", "104857600 bytes"],
        ),
        (
            "sweep: seed overflow",
            Box::new(sweep(
                "seed = 9223372036854775807\nreplications = 2\n".into(),
            )),
            &["sweep.toml", "seeds beyond 9223372036854775807"],
        ),
    ];
    check(cases);
}

#[test]
fn controller_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let good = r#"{"format": "rone-controller/1", "problem": {"name": "double-pole"},
        "network": {"kind": "feed-forward", "inputs": 3, "hidden": 0, "outputs": 1, "activation": "tanh", "output_activation": "tanh"},
        "parameters": [0.1, 0.2, 0.3, 0.4], "performance": 0.5, "fitness": 0.5, "generation": 0, "evaluations": 0, "seed": 1}"#;
    ControllerFile::from_text(good, "good.json").expect("the reference controller reads");
    let parse = |text: String| {
        move || {
            ControllerFile::from_text(&text, "c.json")
                .map(|_| "accepted".to_string())
                .unwrap_or_else(|e| e.to_string())
        }
    };
    let with = |from: &str, to: &str| parse(good.replacen(from, to, 1));
    huge(&p.join("huge.json"));
    let huge_path = p.join("huge.json");
    let cases: Vec<Case> = vec![
        (
            "truncated",
            Box::new(parse(good[..good.len() / 2].into())),
            &["c.json", "invalid JSON", "EOF"],
        ),
        (
            "wrong type",
            Box::new(with("[0.1, 0.2, 0.3, 0.4]", "\"weights\"")),
            &["c.json", "parameters", "sequence"],
        ),
        (
            "wrong type inside",
            Box::new(with("0.2,", "true,")),
            &["c.json", "parameters[1]"],
        ),
        (
            "wrong size",
            Box::new(with("0.3, 0.4]", "0.3]")),
            &["c.json", "3 parameters", "needs 4"],
        ),
        (
            "unknown key",
            Box::new(with("\"seed\": 1", "\"seed\": 1, \"sed\": 2")),
            &["c.json", "unknown key \"sed\""],
        ),
        (
            "unknown network key",
            Box::new(with("\"hidden\": 0", "\"hidden\": 0, \"layers\": 2")),
            &["c.json", "layers"],
        ),
        ("NaN", Box::new(with("0.2,", "NaN,")), &["c.json", "finite"]),
        (
            "infinity",
            Box::new(with("0.2,", "1e999,")),
            &["c.json", "finite"],
        ),
        (
            "negative infinity",
            Box::new(with("0.2,", "-Infinity,")),
            &["c.json", "finite"],
        ),
        (
            "null",
            Box::new(with("0.2,", "null,")),
            &["c.json", "parameters[1]"],
        ),
        (
            "other problem",
            Box::new(with("double-pole", "triple-pole")),
            &["c.json", "triple-pole"],
        ),
        (
            "future format",
            Box::new(with("rone-controller/1", "rone-controller/2")),
            &["c.json", "rone-controller/2"],
        ),
        (
            "absurd network",
            Box::new(with("\"hidden\": 0", "\"hidden\": 13338333333391626")),
            &["c.json", "too large", "at most 100000"],
        ),
        (
            "wrong interface",
            Box::new(parse(
                good.replacen("\"inputs\": 3", "\"inputs\": 4", 1)
                    .replacen("0.4]", "0.4, 0.5]", 1),
            )),
            &["c.json", "4 inputs", "3"],
        ),
        (
            "nested",
            Box::new(parse(nested("[", "]"))),
            &["c.json", "recursion limit"],
        ),
        (
            "100 MB",
            Box::new(move || ControllerFile::read(&huge_path).unwrap_err().to_string()),
            &["huge.json", "104857600 bytes", "a controller file"],
        ),
    ];
    check(cases);
}

/// An experiment of a few quick generations in `dir`, stopped after 5 with a checkpoint.
fn stopped_run(dir: &Path, settings: &[&str]) -> Experiment {
    let mut overrides: Vec<String> = [
        "controller.hidden=2",
        "method.nee=2",
        "method.nve=5",
        "method.budget=20000",
        "method.test_episodes=5",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    overrides.extend(settings.iter().map(|s| s.to_string()));
    let experiment = Experiment::load("", "exp.toml", &overrides).unwrap();
    struct StopAt<'a>(&'a AtomicBool, u64);
    impl rone::run::Observer for StopAt<'_> {
        fn generation(&mut self, record: &rone::run::GenerationRecord, _: &rone::schedule::Budget) {
            if record.generation + 1 == self.1 {
                self.0.store(true, Ordering::SeqCst);
            }
        }
    }
    let stop = AtomicBool::new(false);
    let error = Run::new(&experiment)
        .observer(&mut StopAt(&stop, 5))
        .stop_when(&stop)
        .run(dir)
        .unwrap_err();
    assert!(
        error.to_string().contains("stopped after 5 generations"),
        "{error}"
    );
    experiment
}

/// Resumes the run in `dir` with `experiment`: "accepted" if it finishes, else why not.
fn resume_in(dir: &Path, experiment: &Experiment) -> String {
    Run::new(experiment)
        .resume(true)
        .run(dir)
        .map(|_| "accepted".to_string())
        .unwrap_or_else(|e| e.to_string())
}

#[test]
fn checkpoints_and_records() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let experiment = stopped_run(p, &[]);
    let path = Checkpoint::path(p);
    let bytes = std::fs::read(&path).unwrap();
    let checkpoint = Checkpoint::from_bytes(&bytes, &path).unwrap();
    let resume = |e: &Experiment| resume_in(p, e);
    let with_file = |bytes: Vec<u8>| {
        let (path, experiment) = (path.clone(), experiment.clone());
        move || {
            std::fs::write(&path, &bytes).unwrap();
            resume(&experiment)
        }
    };
    let other = Experiment::load(
        "",
        "exp.toml",
        &[
            "controller.hidden=2".into(),
            "method.nee=3".into(),
            "method.nve=5".into(),
            "method.budget=20000".into(),
            "method.test_episodes=5".into(),
        ],
    )
    .unwrap();
    // A state of another dimension under this experiment's fingerprint and a valid hash.
    let forged = {
        let bigger = Experiment::load("", "exp.toml", &["controller.hidden=3".into()]).unwrap();
        let mut c = checkpoint.clone();
        c.search = bigger.search();
        c.to_bytes()
    };
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    let mut future = bytes.clone();
    future[16] = b'2';
    // A payload of 10⁵ nested CBOR arrays behind a valid header and hash.
    let deep = {
        let payload = vec![0x81u8; 100_000];
        let mut b = b"rone-checkpoint/1\n".to_vec();
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        let hash = payload.iter().fold(0xCBF2_9CE4_8422_2325u64, |h, &x| {
            (h ^ u64::from(x)).wrapping_mul(0x0000_0100_0000_01B3)
        });
        b.extend_from_slice(&hash.to_le_bytes());
        b.extend_from_slice(&payload);
        b
    };
    let big = {
        let path = path.clone();
        let experiment = experiment.clone();
        move || {
            let mut b = bytes.clone();
            b.truncate(34);
            std::fs::write(&path, &b).unwrap();
            std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .unwrap()
                .set_len(100 << 20)
                .unwrap();
            resume(&experiment)
        }
    };
    let bytes = std::fs::read(&path).unwrap();
    let cases: Vec<Case> = vec![
        (
            "truncated",
            Box::new(with_file(bytes[..bytes.len() - 10].to_vec())),
            &["checkpoint.cbor", "damaged", "promises"],
        ),
        (
            "header cut",
            Box::new(with_file(bytes[..25].to_vec())),
            &["checkpoint.cbor", "damaged", "header"],
        ),
        (
            "a flipped bit",
            Box::new(with_file(flipped)),
            &["checkpoint.cbor", "damaged", "hash"],
        ),
        (
            "future format",
            Box::new(with_file(future)),
            &["checkpoint.cbor", "rone-checkpoint/2", "rone-checkpoint/1"],
        ),
        (
            "not a checkpoint",
            Box::new(with_file(b"{\"generation\": 3}".to_vec())),
            &[
                "checkpoint.cbor",
                "not a checkpoint rone wrote",
                "left as it is",
            ],
        ),
        (
            "wrong sizes",
            Box::new(with_file(forged)),
            &["checkpoint.cbor", "dimension"],
        ),
        (
            "nested",
            Box::new(with_file(deep)),
            &["checkpoint.cbor", "damaged", "decode"],
        ),
        (
            "100 MB",
            Box::new(big),
            &["checkpoint.cbor", "damaged", "promises"],
        ),
        (
            "another experiment",
            Box::new({
                let (path, bytes) = (path.clone(), bytes.clone());
                move || {
                    std::fs::write(&path, &bytes).unwrap();
                    resume(&other)
                }
            }),
            &[
                "checkpoint.cbor",
                "another experiment",
                "method.nee (2 in the checkpoint, 3 here)",
            ],
        ),
    ];
    check(cases);
    // generations.csv changed after the checkpoint: refused, not continued.
    std::fs::write(&path, &bytes).unwrap();
    let csv = p.join("generations.csv");
    let rows = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, rows.replacen("\n0,", "\n0;", 1)).unwrap();
    let message = resume(&experiment);
    assert!(
        message.contains("generations.csv") && message.contains("hash"),
        "{message}"
    );
    std::fs::write(&csv, &rows[..rows.len() / 2]).unwrap();
    let message = resume(&experiment);
    assert!(message.contains("it has only"), "{message}");
    // With the records whole again, the run resumes and finishes.
    std::fs::write(&csv, &rows).unwrap();
    assert_eq!(resume(&experiment), "accepted");

    // A generations.csv read for a report.
    let records = |text: &str| {
        std::fs::write(&csv, text).unwrap();
        GenerationRecord::read_csv(&csv).unwrap_err().to_string()
    };
    let header =
        "generation,evaluations,best_fitness,mean_fitness,performance,best_performance,step_size\n";
    for (text, needle) in [
        (format!("{header}0,10,0.5"), "row 2"),
        (format!("{header}0,10,half,0.5,,,"), "row 2"),
        (format!("{header}0,10,0.5,0.5,,,,,"), "row 2"),
    ] {
        let message = records(&text);
        assert!(
            message.contains("generations.csv") && message.contains(needle),
            "{message}"
        );
    }
    huge(&csv);
    let message = GenerationRecord::read_csv(&csv).unwrap_err().to_string();
    assert!(message.contains("not a generations.csv"), "{message}");
}

/// Every file of the folder `dir`, by name, with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap_or_default())
        })
        .collect();
    files.sort();
    files
}

/// Checkpoints with a correct header and hash but counters, a best or a record that no
/// run writes: each refused with its reason, and the refusal changes no file of the
/// folder (not `best.json`, which a resume rewrites from the checkpoint only once every
/// check has passed).
#[test]
fn crafted_checkpoints_are_refused_and_a_refusal_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let experiment = stopped_run(p, &[]);
    let path = Checkpoint::path(p);
    let good = Checkpoint::from_bytes(&std::fs::read(&path).unwrap(), &path).unwrap();
    // best.json is newer than the checkpoint, as it usually is.
    std::fs::write(
        p.join("best.json"),
        std::fs::read_to_string(p.join("best.json"))
            .unwrap()
            .replacen("\"seed\": 1", "\"seed\": 1 ", 1),
    )
    .unwrap();
    let resume = || resume_in(p, &experiment);
    type Craft = fn(&mut Checkpoint);
    let cases: [(&str, Craft, &[&str]); 9] = [
        (
            "no best",
            |c| c.best = None,
            &["no best after 5 generations"],
        ),
        (
            "a best before any generation",
            |c| {
                c.generation = 0;
                c.evaluations = 0;
            },
            &["a best before any generation"],
        ),
        (
            "episodes before the first generation",
            |c| {
                c.generation = 0;
                c.best = None;
            },
            &["episodes before its first generation"],
        ),
        (
            "more generations than episodes",
            |c| c.generation = c.evaluations + 1,
            &["generations in"],
        ),
        (
            "a best from the future",
            |c| c.best.as_mut().unwrap().generation = 99,
            &["its best is of generation 99"],
        ),
        (
            "more than the budget",
            |c| c.evaluations = u64::MAX,
            &["more than the budget"],
        ),
        ("no time", |c| c.seconds = f64::NAN, &["NaN seconds"]),
        (
            "records shorter than their header",
            |c| {
                c.csv_bytes = 0;
                c.csv_hash = 0xCBF2_9CE4_8422_2325;
            },
            &["generations.csv", "fewer than its header"],
        ),
        (
            "records beyond any table",
            |c| c.csv_bytes = u64::MAX,
            &["bytes of generations.csv"],
        ),
    ];
    for (name, craft, needles) in cases {
        let mut crafted = good.clone();
        craft(&mut crafted);
        std::fs::write(&path, crafted.to_bytes()).unwrap();
        let before = snapshot(p);
        let message = resume();
        for needle in needles {
            assert!(
                message.contains(needle),
                "{name}: {needle:?} missing from: {message}"
            );
        }
        assert_eq!(
            snapshot(p),
            before,
            "{name}: the refusal changed the folder"
        );
    }
    // The checkpoint as the run wrote it resumes, and finishes.
    std::fs::write(&path, good.to_bytes()).unwrap();
    assert_eq!(resume(), "accepted");
}

#[test]
fn sweep_manifests() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let manifest = |text: &str| {
        std::fs::write(p.join("sweep.json"), text).unwrap();
        Manifest::read(p).unwrap_err().to_string()
    };
    let good = r#"{"format": "rone-sweep/1", "base": "", "set": [], "runs": []}"#;
    std::fs::write(p.join("sweep.json"), good).unwrap();
    Manifest::read(p).unwrap();
    for (text, needles) in [
        (good[..20].to_string(), &["sweep.json", "EOF"][..]),
        (good.replace("[]}", "3}"), &["sweep.json", "invalid type"]),
        (
            good.replace("rone-sweep/1", "rone-sweep/2"),
            &["sweep.json", "rone-sweep/2"],
        ),
        (
            good.replace("\"base\": \"\"", &format!("\"base\": {}", nested("[", "]"))),
            &["sweep.json", "invalid type"],
        ),
    ] {
        let message = manifest(&text);
        for needle in needles {
            assert!(
                message.contains(needle),
                "{needle:?} missing from: {message}"
            );
        }
    }
    // Every run's folder a manifest names stays inside the sweep folder.
    for name in [
        "../../home",
        "/etc",
        "c000-r00/../../x",
        "",
        ".",
        "c1-r",
        "c-r1",
    ] {
        let run = format!(
            r#"{{"name": {name:?}, "cell": 0, "replication": 0, "settings": [], "seed": 1}}"#
        );
        let message = manifest(&good.replace("\"runs\": []", &format!("\"runs\": [{run}]")));
        assert!(
            message.contains("not the name of a run's folder"),
            "{name}: {message}"
        );
    }
    huge(&p.join("sweep.json"));
    let message = Manifest::read(p).unwrap_err().to_string();
    assert!(message.contains("104857600 bytes"), "{message}");
}
