//! The run loop through its public interface: the method's guarantees, the outputs, the
//! budget, and determinism across thread counts.

use rone::config::{DEFAULT_EXPERIMENT, Experiment};
use rone::eval::Evaluator;
use rone::problems::double_pole::{DoublePole, DoublePoleConfig};
use rone::problems::{Candidate, EpisodeError, Problem};
use rone::run::Run;
use rone::search::Genotype;
use rone::variation::{Conditions, VariationSpace};
use std::sync::Mutex;

/// The double pole, recording every episode: a signature of the controller (its
/// answers to three fixed observations, which tell random genomes apart) and the
/// conditions.
struct Recorder {
    inner: DoublePole,
    calls: Mutex<Vec<(Vec<f64>, Conditions)>>,
}

impl Problem for Recorder {
    fn variation_space(&self) -> &VariationSpace {
        self.inner.variation_space()
    }
    fn observation_size(&self) -> usize {
        self.inner.observation_size()
    }
    fn action_size(&self) -> usize {
        self.inner.action_size()
    }
    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        let mut controller = candidate.controller();
        let signature: Vec<f64> = [[0.1, -0.2, 0.3], [-0.4, 0.5, 0.2], [0.3, 0.3, -0.1]]
            .iter()
            .map(|obs| controller.step(obs)[0])
            .collect();
        let mut calls = self.calls.lock().unwrap();
        calls.extend(conditions.iter().map(|c| (signature.clone(), c.clone())));
        self.inner.score(candidate, conditions, scores)
    }
}

fn experiment(overrides: &[&str]) -> Experiment {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Experiment::load("", "test", &overrides).unwrap()
}

#[test]
fn the_method_holds_in_a_real_run_for_every_algorithm() {
    for algorithm in [
        &["algorithm.name=xnes", "controller.hidden=3"][..],
        &["algorithm.name=cmaes", "controller.hidden=3"],
        &["algorithm.name=snes", "controller.hidden=3"],
        &[
            "algorithm.name=sss",
            "algorithm.parents=6",
            "controller.hidden=3",
        ],
        &[
            "algorithm.name=openai-es",
            "algorithm.samples=4",
            "controller.hidden=3",
        ],
        &["algorithm.name=neat", "algorithm.population=12"],
        &[
            "algorithm.name=cmaes",
            "controller.hidden=3",
            "method.aggregation=cvar:0.3",
            "method.sampling=latin-hypercube",
        ],
    ] {
        the_method_holds(algorithm);
    }
}

fn the_method_holds(algorithm: &[&str]) {
    let name = algorithm[0];
    let mut overrides = algorithm.to_vec();
    overrides.extend([
        "method.nee=5",
        "method.nve=7",
        "method.frequency=0.25",
        "method.test_episodes=0",
        "method.budget=3000",
        "run.threads=1",
    ]);
    let e = experiment(&overrides);
    let lambda = e.algorithm.candidates_per_generation();
    let generation_cost = (lambda * 5 + 7) as u64;
    let dir = tempfile::tempdir().unwrap();
    let recorder = Recorder {
        inner: DoublePole::new(&DoublePoleConfig::default()),
        calls: Mutex::new(Vec::new()),
    };
    let summary = Run::new(&e).problem(&recorder).run(dir.path()).unwrap();
    let episodes = recorder.calls.into_inner().unwrap();

    // The budget counts exactly the episodes run, and a generation never overruns it.
    assert_eq!(summary.evaluations, episodes.len() as u64);
    assert_eq!(summary.generations, 3000 / generation_cost);
    assert!(summary.evaluations <= 3000 && 3000 - summary.evaluations < generation_cost);

    // On one thread, episodes run in order: each generation's λ candidates on NEE = 5
    // conditions each, then the post-evaluation on NVE = 7. Group them per genome.
    let per_generation = lambda + 1;
    let mut calls: Vec<(Vec<f64>, Vec<Conditions>)> = Vec::new();
    let mut rest = &episodes[..];
    while !rest.is_empty() {
        for length in std::iter::repeat_n(5, lambda).chain([7]) {
            let (genome, after) = rest.split_at(length);
            assert!(genome.iter().all(|(s, _)| *s == genome[0].0), "{name}");
            calls.push((
                genome[0].0.clone(),
                genome.iter().map(|(_, c)| c.clone()).collect(),
            ));
            rest = after;
        }
    }
    assert_eq!(
        calls.len() as u64,
        summary.generations * per_generation as u64
    );
    let mut matrices = Vec::new();
    let pevm = &calls[lambda].1;
    for (g, generation) in calls.chunks(per_generation).enumerate() {
        let (evaluations, post) = generation.split_at(lambda);
        let evm = &evaluations[0].1;
        assert_eq!(evm.len(), 5);
        assert!(
            evaluations.iter().all(|(_, c)| c == evm),
            "{name} generation {g}: candidates saw different conditions"
        );
        assert_eq!(
            &post[0].1, pevm,
            "{name} generation {g}: the post-evaluation matrix changed"
        );
        // The post-evaluated genome is one of the generation's candidates.
        assert!(evaluations.iter().any(|(p, _)| *p == post[0].0), "{name}");
        assert!(
            evm.iter().all(|row| !pevm.contains(row)),
            "generation {g} shares a row with the PEVM"
        );
        matrices.push(evm.clone());
    }
    // F = 0.25: a new matrix exactly every 4 generations.
    for g in 1..matrices.len() {
        assert_eq!(
            matrices[g] != matrices[g - 1],
            g % 4 == 0,
            "{name} generation {g}"
        );
    }
    // SSS: the parents of each generation are survivors of the last one, evaluated again
    // on the new generation's conditions.
    if name == "algorithm.name=sss" {
        for (g, pair) in calls
            .chunks(per_generation)
            .collect::<Vec<_>>()
            .windows(2)
            .enumerate()
        {
            let (before, after) = (pair[0], pair[1]);
            for (parent, _) in &after[..lambda / 2] {
                assert!(
                    before[..lambda].iter().any(|(p, _)| p == parent),
                    "generation {}: a parent that was not a candidate of generation {g}",
                    g + 1
                );
            }
        }
    }

    // The outputs agree with what ran.
    let csv = std::fs::read_to_string(dir.path().join("generations.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "generation,evaluations,best_fitness,mean_fitness,performance,best_performance,step_size"
    );
    assert_eq!(rows.len() as u64, summary.generations + 1);
    let cells: Vec<&str> = rows.last().unwrap().split(',').collect();
    // The step size: none for NEAT (an empty cell).
    assert_eq!(cells[6].is_empty(), name == "algorithm.name=neat", "{name}");
    let last: Vec<f64> = cells[..6].iter().map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[1] as u64, summary.evaluations);
    assert_eq!(last[5], summary.best_performance);
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("best.json")).unwrap())
            .unwrap();
    assert_eq!(best["format"], "rone-controller/1");
    assert_eq!(
        best["performance"].as_f64().unwrap(),
        summary.best_performance
    );
    // best.json holds the best post-evaluated genome, and its performance is its PEVM mean.
    let (controller, _) = rone::controller::ControllerFile::read(&dir.path().join("best.json"))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(controller.body.encoding(), e.encoding);
    let genotype = controller.body.genotype();
    match &genotype {
        Genotype::Vector(params) => assert_eq!(
            params.len(),
            e.encoding.network().unwrap().parameter_count()
        ),
        Genotype::Neat(genome) => assert!(genome.check(3, 1).is_ok()),
    }
    let returns = Evaluator::new(1)
        .unwrap()
        .evaluate(
            &DoublePole::new(&DoublePoleConfig::default()),
            &e.encoding,
            &[genotype],
            pevm,
        )
        .unwrap();
    assert_eq!(
        returns.aggregate(e.aggregation)[0],
        summary.best_performance
    );
    let config = std::fs::read_to_string(dir.path().join("config.toml")).unwrap();
    assert_eq!(Experiment::load(&config, "config.toml", &[]).unwrap(), e);
    assert!(dir.path().join("summary.json").exists());
}

#[test]
fn same_seed_same_best_on_one_and_two_threads() {
    for algorithm in [
        &["algorithm.name=xnes"][..],
        &["algorithm.name=neat"],
        &[
            "algorithm.name=cmaes",
            "algorithm.restarts=bipop",
            "algorithm.max_generations=8",
        ],
    ] {
        same_seed_same_best(algorithm);
    }
}

fn same_seed_same_best(algorithm: &[&str]) {
    let outputs: Vec<(String, String)> = [1, 2]
        .iter()
        .map(|threads| {
            let threads_key = format!("run.threads={threads}");
            let mut overrides = algorithm.to_vec();
            overrides.extend([
                "method.budget=20000",
                "method.nee=10",
                "method.nve=50",
                &threads_key,
            ]);
            let e = experiment(&overrides);
            let dir = tempfile::tempdir().unwrap();
            let summary = Run::new(&e).run(dir.path()).unwrap();
            assert_eq!(summary.threads, *threads);
            let read = |name| std::fs::read_to_string(dir.path().join(name)).unwrap();
            (read("best.json"), read("generations.csv"))
        })
        .collect();
    assert_eq!(
        outputs[0].0, outputs[1].0,
        "{algorithm:?}: best.json differs between 1 and 2 threads"
    );
    assert_eq!(
        outputs[0].1, outputs[1].1,
        "{algorithm:?}: generations.csv differs between 1 and 2 threads"
    );
    // And a different seed gives a different run.
    let mut overrides = algorithm.to_vec();
    overrides.extend([
        "method.budget=20000",
        "method.nee=10",
        "method.nve=50",
        "run.seed=2",
    ]);
    let e = experiment(&overrides);
    let dir = tempfile::tempdir().unwrap();
    Run::new(&e).run(dir.path()).unwrap();
    assert_ne!(
        std::fs::read_to_string(dir.path().join("best.json")).unwrap(),
        outputs[0].0,
        "{algorithm:?}"
    );
}

#[test]
fn evolution_improves_on_the_first_generation() {
    let e = experiment(&["method.budget=150000", "run.threads=2"]);
    let dir = tempfile::tempdir().unwrap();
    let summary = Run::new(&e).run(dir.path()).unwrap();
    let generations =
        rone::run::GenerationRecord::read_csv(&dir.path().join("generations.csv")).unwrap();
    let first = generations[0].performance.unwrap();
    assert!(
        summary.best_performance > first + 0.02,
        "no progress: {first} → {}",
        summary.best_performance
    );
}

#[test]
fn post_evaluating_the_last_generation_chooses_among_its_candidates() {
    let e = experiment(&[
        "method.post_evaluation=last-generation",
        "method.aggregation=min",
        "method.nee=5",
        "method.nve=30",
        "method.budget=4000",
        "method.test_episodes=0",
        "controller.hidden=3",
    ]);
    let lambda = e.algorithm.candidates_per_generation() as u64;
    let dir = tempfile::tempdir().unwrap();
    let summary = Run::new(&e).run(dir.path()).unwrap();
    // Every generation costs λ·NEE; the last one's λ·NVE post-evaluations were held back.
    assert_eq!(
        summary.evaluations,
        summary.generations * lambda * 5 + lambda * 30
    );
    assert!(summary.evaluations <= 4000 && 4000 - summary.evaluations < lambda * 5);
    assert_eq!(summary.best_generation, summary.generations - 1);
    assert_eq!(summary.best_evaluations, summary.evaluations);
    // No generation's performance is measured on the way.
    let csv = std::fs::read_to_string(dir.path().join("generations.csv")).unwrap();
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        assert!(cells[4].is_empty() && cells[5].is_empty(), "{row}");
    }
    // best.json's performance is its worst score on the post-evaluation conditions.
    let (controller, problem) =
        rone::controller::ControllerFile::read(&dir.path().join("best.json")).unwrap();
    let pevm = rone::schedule::Schedule::new(
        e.seed,
        problem.build().variation_space().clone(),
        (e.nee, e.nve),
        e.frequency,
        e.sampling,
    )
    .post_evaluation_matrix();
    let returns = Evaluator::new(1)
        .unwrap()
        .evaluate(
            &DoublePole::new(&DoublePoleConfig::default()),
            &e.encoding,
            &[controller.body.genotype()],
            &pevm,
        )
        .unwrap();
    let worst = returns.row(0).iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(worst, summary.best_performance);
    // A budget too small for one generation and the held-back post-evaluation is refused.
    let small = Experiment::load(
        "",
        "test",
        &[
            "method.post_evaluation=last-generation".into(),
            "method.budget=300".into(),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        small.contains("method.budget") && small.contains("last-generation"),
        "{small}"
    );
}

#[test]
fn a_generations_file_reads_back_and_a_bad_row_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("generations.csv");
    std::fs::write(
        &path,
        "generation,evaluations,best_fitness,mean_fitness,performance,best_performance,step_size\n\
         0,88,1.5,0.5,1.25,1.25,\n1,176,2.5,1.0,,1.25,0.9\n2,x,1,1,1,1,1\n",
    )
    .unwrap();
    let e = rone::run::GenerationRecord::read_csv(&path).unwrap_err();
    assert!(
        matches!(&e, rone::run::RecordsError::Row { row: 4, text, .. } if text == "2,x,1,1,1,1,1"),
        "{e}"
    );
    assert!(e.to_string().contains("generations.csv: row 4"), "{e}");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.lines().take(3).collect::<Vec<_>>().join("\n")).unwrap();
    let rows = rone::run::GenerationRecord::read_csv(&path).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[0].performance, rows[0].step_size), (Some(1.25), None));
    assert_eq!((rows[1].performance, rows[1].step_size), (None, Some(0.9)));
    assert_eq!(rows[1].evaluations, 176);
}

/// Stops the run (through its stop flag) at the end of the generations listed.
struct StopAt<'a> {
    flag: &'a std::sync::atomic::AtomicBool,
    at: u64,
}

impl rone::run::Observer for StopAt<'_> {
    fn generation(&mut self, record: &rone::run::GenerationRecord, _: &rone::schedule::Budget) {
        if record.generation + 1 == self.at {
            self.flag.store(true, std::sync::atomic::Ordering::SeqCst);
        }
    }
}

#[test]
fn runs_stopped_and_resumed_write_the_files_of_uninterrupted_runs() {
    use rone::run::RunError;
    use std::sync::atomic::AtomicBool;
    let files = |dir: &std::path::Path| -> Vec<String> {
        ["best.json", "generations.csv", "summary.json"]
            .iter()
            .map(|f| {
                let text = std::fs::read_to_string(dir.join(f)).unwrap();
                text.lines()
                    .filter(|l| !l.contains("\"seconds\""))
                    .collect::<Vec<_>>()
                    .join("\n")
            })
            .collect()
    };
    for settings in [
        &["method.post_evaluation=last-generation"][..],
        &["method.frequency=0.1", "method.sampling=latin-hypercube"],
        &["method.frequency=0", "method.aggregation=\"min\""],
        &["algorithm.name=neat", "algorithm.population=20"],
        &[
            "algorithm.name=sss",
            "run.checkpoint_every=0",
            "run.checkpoint_seconds=0",
        ],
        &[
            "algorithm.name=cmaes",
            "algorithm.restarts=bipop",
            "algorithm.max_generations=5",
        ],
    ] {
        let mut all = vec![
            "method.nee=3",
            "method.nve=10",
            "method.budget=6000",
            "method.test_episodes=10",
            "run.checkpoint_every=4",
        ];
        if !settings[0].starts_with("algorithm.name=neat") {
            all.push("controller.hidden=2");
        }
        all.extend(settings);
        let e = experiment(&all);
        let reference = tempfile::tempdir().unwrap();
        Run::new(&e).run(reference.path()).unwrap();
        let generations = std::fs::read_to_string(reference.path().join("generations.csv"))
            .unwrap()
            .lines()
            .count() as u64
            - 1;
        let resumed = tempfile::tempdir().unwrap();
        // Stopped three times, at a quarter, a half and three quarters of the run.
        for (i, at) in [generations / 4, generations / 2, 3 * generations / 4]
            .into_iter()
            .enumerate()
        {
            let flag = AtomicBool::new(false);
            let error = Run::new(&e)
                .observer(&mut StopAt { flag: &flag, at })
                .resume(i > 0)
                .stop_when(&flag)
                .run(resumed.path())
                .unwrap_err();
            assert!(
                matches!(error, RunError::Stopped { generations, .. } if generations == at),
                "{settings:?}: {error}"
            );
        }
        Run::new(&e).resume(true).run(resumed.path()).unwrap();
        assert_eq!(
            files(reference.path()),
            files(resumed.path()),
            "{settings:?}"
        );
    }
}

#[test]
fn restarts_keep_the_budget_exact_and_grow_the_population_within_one_run() {
    let e = experiment(&[
        "algorithm.name=cmaes",
        "algorithm.restarts=ipop",
        "algorithm.max_generations=4",
        "controller.hidden=3",
        "method.nee=3",
        "method.nve=5",
        "method.test_episodes=0",
        "method.budget=4000",
        "run.threads=1",
    ]);
    let lambda0 = e.algorithm.candidates_per_generation();
    let dir = tempfile::tempdir().unwrap();
    let recorder = Recorder {
        inner: DoublePole::new(&DoublePoleConfig::default()),
        calls: Mutex::new(Vec::new()),
    };
    let summary = Run::new(&e).problem(&recorder).run(dir.path()).unwrap();
    let episodes = recorder.calls.into_inner().unwrap().len() as u64;
    assert_eq!(summary.evaluations, episodes);
    // Every run lasts 4 generations, then the population doubles.
    let populations: Vec<usize> = (0..summary.generations)
        .map(|g| lambda0 << (g / 4).min(9))
        .collect();
    let restarts: Vec<(u64, usize)> = summary
        .restarts
        .iter()
        .map(|r| (r.generation, r.population))
        .collect();
    let expected: Vec<(u64, usize)> = (1..)
        .map(|k| (4 * k, lambda0 << k))
        .take_while(|(g, _)| *g < summary.generations)
        .collect();
    assert!(expected.len() >= 2, "{restarts:?}");
    assert_eq!(restarts, expected);
    // The budget: each generation costs its λ·NEE + NVE, the one that would not fit is
    // not started, and nothing else runs.
    let csv = std::fs::read_to_string(dir.path().join("generations.csv")).unwrap();
    let used: Vec<u64> = csv
        .lines()
        .skip(1)
        .map(|row| row.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let mut total = 0;
    for (g, lambda) in populations.iter().enumerate() {
        total += (lambda * 3 + 5) as u64;
        assert_eq!(used[g], total, "generation {g}");
    }
    assert_eq!(total, summary.evaluations);
    let next = populations.len() as u64;
    let next_cost = ((lambda0 << (next / 4).min(9)) * 3 + 5) as u64;
    assert!(summary.evaluations <= 4000 && 4000 - summary.evaluations < next_cost);
    // The run's config.toml is the same experiment, restarts included.
    let config = std::fs::read_to_string(dir.path().join("config.toml")).unwrap();
    assert!(config.contains("restarts = \"ipop\""), "{config}");
    assert_eq!(Experiment::load(&config, "config.toml", &[]).unwrap(), e);
}

/// Two short runs' files, byte for byte (their SHA-256, committed; `summary.json`
/// without its wall-clock line): sNES with every generation's best post-evaluated, and
/// SSS with only the last generation's. A change to what a run writes fails here. Both
/// algorithms' updates are element by element, with no matrix products whose rounding
/// could depend on the processor.
#[test]
fn short_runs_write_the_files_they_always_wrote() {
    use sha2::{Digest, Sha256};
    let runs: [(&[&str], [&str; 4]); 2] = [
        (
            &["algorithm.name=snes"],
            [
                "a44b1d1c23e7ce1c8926b911cc3566d1272747115e7bda4451edf63f19832faa",
                "cd99d62599523038b880608ea438124f069027b8603e02052777080d70bc094e",
                "0a1305f5434ecfaf39e0792d88a19762e1763aef656955d0e8e9f5f72b260ebe",
                "3d1b68084f1192769fe5683e97ae14ffebe88e86a289be33e990caa00c91edc0",
            ],
        ),
        (
            &[
                "algorithm.name=sss",
                "algorithm.parents=6",
                "method.post_evaluation=last-generation",
            ],
            [
                "315bcd57298f78dc398fa4961087c0e60e8564ded938520835ff75ad2c2d4466",
                "6ebbcc7159ac384788d6536a3d37c3148c2a1787aa04d668a642f4419c632281",
                "da0980c4eac7930804502aad7babac34ce1563915ea39d016aa52a65f4dd0f17",
                "9708dfff7d8406c7bce59e2d354aa66c6ab95f9677dc8c4b93d0c1c5f21a80d0",
            ],
        ),
    ];
    for (settings, digests) in runs {
        let overrides: Vec<String> = settings
            .iter()
            .chain(&[
                "controller.hidden=3",
                "method.budget=10000",
                "run.threads=1",
            ])
            .map(|s| s.to_string())
            .collect();
        let e = Experiment::load(DEFAULT_EXPERIMENT, "the default experiment", &overrides).unwrap();
        let dir = tempfile::tempdir().unwrap();
        Run::new(&e).run(dir.path()).unwrap();
        let read = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap();
        let summary: String = read("summary.json")
            .lines()
            .filter(|line| !line.contains("\"seconds\""))
            .map(|line| format!("{line}\n"))
            .collect();
        let files = [
            read("best.json"),
            read("generations.csv"),
            read("config.toml"),
            summary,
        ];
        for (name, (text, digest)) in [
            "best.json",
            "generations.csv",
            "config.toml",
            "summary.json",
        ]
        .iter()
        .zip(files.iter().zip(digests))
        {
            let found: String = Sha256::digest(text.as_bytes())
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(found, digest, "{settings:?}: {name}");
        }
    }
}
