//! The library functions behind `rone run`, `rone eval` and `rone sweep`, which every
//! front door (the CLI, Python, MPI) calls: a run prepared from a file, the default or a
//! folder to resume; a saved controller post-evaluated; a sweep read from its file.

use rone::controller::{ControllerEvaluationError, ControllerFile, evaluate};
use rone::eval::Evaluator;
use rone::run::{Run, RunError, Start, default_folder, prepare};
use rone::run_folder::FolderError;
use rone::sweep::Sweep;
use std::path::{Path, PathBuf};

const SMALL: [&str; 4] = [
    "method.budget=3000",
    "method.nee=5",
    "method.nve=20",
    "method.test_episodes=10",
];

fn small() -> Vec<String> {
    SMALL.iter().map(|s| s.to_string()).collect()
}

/// A finished small run of the default experiment in `folder`.
fn finished_run(folder: &Path) {
    let prepared = prepare(
        Start::New {
            experiment: None,
            out: Some(folder),
            force: false,
        },
        &small(),
    )
    .unwrap()
    .unwrap();
    Run::new(&prepared.experiment)
        .run_in(&prepared.folder)
        .unwrap();
}

#[test]
fn a_new_run_is_prepared_from_a_file_or_the_default_with_its_overrides() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mine.toml");
    std::fs::write(&file, "[method]\nnee = 7\n").unwrap();
    let out = dir.path().join("a");
    let start = Start::New {
        experiment: Some(&file),
        out: Some(&out),
        force: false,
    };
    let prepared = prepare(start, &["method.nve=30".into()]).unwrap().unwrap();
    assert_eq!((prepared.experiment.nee, prepared.experiment.nve), (7, 30));
    assert_eq!(prepared.folder.path(), out);
    assert!(out.is_dir() && !prepared.resume);
    // The folder exists now: refused, and left as it is.
    let e = prepare(start, &[]).unwrap_err();
    assert!(
        matches!(e, RunError::Folder(FolderError::Exists { .. })),
        "{e}"
    );
    // The embedded default, and a bad override named with its origin.
    let out = dir.path().join("b");
    let default = Start::New {
        experiment: None,
        out: Some(&out),
        force: false,
    };
    let prepared = prepare(default, &[]).unwrap().unwrap();
    assert_eq!(prepared.experiment.budget, 2_000_000);
    let e = prepare(default, &["method.nee=0".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the embedded default experiment with the command line's settings")
            && e.contains("method.nee"),
        "{e}"
    );
    let missing = dir.path().join("missing.toml");
    let e = prepare(
        Start::New {
            experiment: Some(&missing),
            out: None,
            force: false,
        },
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("missing.toml"), "{e}");
    assert_eq!(
        default_folder(Some(Path::new("/somewhere/dpole.toml")), 3),
        PathBuf::from("runs/dpole-seed3")
    );
    assert_eq!(default_folder(None, 1), PathBuf::from("runs/default-seed1"));
}

#[test]
fn an_external_problem_is_refused_before_its_folder_and_its_controllers_too() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cartpole.toml");
    std::fs::write(
        &file,
        "[problem]\nname = \"external\"\nenvironment = \"CartPole-v1\"\n\
         observations = 4\nactions = 2\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let start = Start::New {
        experiment: Some(&file),
        out: Some(&out),
        force: false,
    };
    let e = prepare(start, &[]).unwrap_err().to_string();
    assert!(
        e.contains("rone.evolve") && e.contains("CartPole-v1"),
        "{e}"
    );
    assert!(!out.exists());
    let best = dir.path().join("best.json");
    let network = r#"{"kind": "feed-forward", "inputs": 4, "hidden": 0, "outputs": 2,
        "activation": "tanh", "output_activation": "tanh"}"#;
    std::fs::write(
        &best,
        format!(
            r#"{{"format": "rone-controller/1", "problem": {{"name": "external",
            "environment": "CartPole-v1", "observations": 4, "actions": 2}},
            "network": {network}, "parameters": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
            "performance": 500.0, "fitness": 500.0, "generation": 5, "evaluations": 420,
            "seed": 1}}"#
        ),
    )
    .unwrap();
    let e = evaluate(&best, 5, 1, 1, false).unwrap_err().to_string();
    assert!(e.contains("rone.evolve"), "{e}");
}

#[test]
fn a_run_to_resume_must_be_a_run_and_a_finished_one_is_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let e = prepare(Start::Resume(dir.path()), &[]).unwrap_err();
    assert!(
        matches!(e, RunError::Folder(FolderError::NotRunFolder { .. })),
        "{e}"
    );
    let run = dir.path().join("run");
    finished_run(&run);
    let before = std::fs::read(run.join("generations.csv")).unwrap();
    assert!(prepare(Start::Resume(&run), &[]).unwrap().is_none());
    assert_eq!(std::fs::read(run.join("generations.csv")).unwrap(), before);
    // Unfinished (no summary): resumed with the experiment of its config.toml.
    std::fs::remove_file(run.join("summary.json")).unwrap();
    let prepared = prepare(Start::Resume(&run), &[]).unwrap().unwrap();
    assert!(prepared.resume);
    assert_eq!(prepared.experiment.budget, 3000);
    // A file that is not a run's: refused, not touched.
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    let e = prepare(Start::Resume(&run), &[]).unwrap_err().to_string();
    assert!(e.contains("notes.txt"), "{e}");
}

#[test]
fn a_saved_controller_is_evaluated_on_the_conditions_of_its_seed() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    finished_run(&run);
    let best = run.join("best.json");
    let evaluation = evaluate(&best, 40, 5, 2, false).unwrap();
    let (file, problem) = ControllerFile::read(&best).unwrap();
    let scores = file
        .scores(problem.build().as_ref(), 5, 40, &Evaluator::new(1).unwrap())
        .unwrap();
    assert_eq!(evaluation.episodes, 40);
    assert_eq!(evaluation.performance, rone::aggregation::mean(&scores));
    assert_eq!(evaluation.problem, file.problem);
    assert_eq!((&evaluation.each, &evaluation.parameters), (&None, &None));
    // With each episode: the conditions of the seed, in order, and their scores.
    let each = evaluate(&best, 40, 5, 1, true).unwrap();
    let conditions = problem.build().variation_space().eval_conditions(5, 40);
    let episodes = each.each.as_ref().unwrap();
    assert_eq!(episodes.len(), 40);
    for ((episode, condition), score) in episodes.iter().zip(&conditions).zip(&scores) {
        assert_eq!(episode.conditions, condition.values);
        assert_eq!(episode.episode_seed, condition.episode_seed);
        assert_eq!(episode.score, *score);
    }
    assert_eq!(
        each.parameters.as_deref().unwrap(),
        ["x", "x_dot", "theta1", "theta1_dot", "theta2", "theta2_dot"]
    );
    assert_eq!(each.performance, evaluation.performance);
    // Another seed, other conditions; the same seed, the same scores on any threads.
    assert_ne!(evaluate(&best, 40, 6, 1, false).unwrap(), evaluation);
    assert_eq!(evaluate(&best, 40, 5, 1, false).unwrap(), evaluation);
    for episodes in [0, 10_000_000_000] {
        assert!(matches!(
            evaluate(&best, episodes, 5, 1, false),
            Err(ControllerEvaluationError::Episodes { episodes: n }) if n == episodes
        ));
    }
    let e = evaluate(&run.join("summary.json"), 10, 0, 1, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("summary.json") && e.contains("rone-controller/1"),
        "{e}"
    );
}

#[test]
fn a_sweep_is_read_from_its_file_with_its_default_folder() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grid.toml");
    std::fs::write(
        &path,
        "replications = 2\n[grid]\n\"method.nee\" = [5, 10]\n",
    )
    .unwrap();
    let sweep = Sweep::read(&path).unwrap();
    assert_eq!(sweep.runs.len(), 4);
    assert_eq!(Sweep::default_folder(&path), PathBuf::from("sweeps/grid"));
    let e = Sweep::read(&dir.path().join("none.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.toml"), "{e}");
}

#[test]
fn a_controller_whose_scores_are_not_numbers_is_written_and_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    finished_run(&run);
    let (mut file, _) = ControllerFile::read(&run.join("best.json")).unwrap();
    file.performance = f64::NAN;
    file.fitness = f64::NAN;
    let text = file.to_json();
    assert!(text.contains("\"performance\": null"), "{text}");
    let (back, _) = ControllerFile::from_text(&text, "nan.json").unwrap();
    assert!(back.performance.is_nan() && back.fitness.is_nan());
    assert_eq!(back.body, file.body);
    // A parameter is never null.
    let bad = text.replacen(
        "\"parameters\": [\n    ",
        "\"parameters\": [\n    null, ",
        1,
    );
    assert_ne!(bad, text);
    let e = ControllerFile::from_text(&bad, "bad.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("parameters"), "{e}");
}
