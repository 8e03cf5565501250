//! The library functions behind `rone reproduce` and `rone replay`, which every front
//! door calls: a study reproduced into its folder (once, then skipped), and an episode
//! written as a page.

use rone::config::Experiment;
use rone::run::Run;
use rone_report::replay::{ReplayError, write_page};
use rone_report::reproduce::{NetworkSetUp, ReproduceError, Reproduction, Study, reproduce};

#[test]
fn a_study_is_reproduced_into_its_folder_once() {
    let dir = tempfile::tempdir().unwrap();
    let options = Reproduction {
        study: Study::Figures,
        scale: 0.00015,
        replications: Some(1),
        out: Some(dir.path().join("figs")),
        jobs: 2,
        compare: None,
        redo_foreign: false,
        network: NetworkSetUp::Rone,
    };
    let done = reproduce(&options, None).unwrap();
    assert_eq!((done.sweep.runs, done.sweep.skipped), (5, 0));
    assert_eq!(done.report.rows.len(), 5);
    for file in ["sweep.toml", "study.json", "report.md", "report.json"] {
        assert!(done.folder.join(file).is_file(), "{file}");
    }
    let report = std::fs::read(done.folder.join("report.json")).unwrap();
    let again = reproduce(&options, None).unwrap();
    assert_eq!((again.sweep.runs, again.sweep.skipped), (5, 5));
    assert_eq!(
        std::fs::read(again.folder.join("report.json")).unwrap(),
        report
    );
    for (scale, replications, needle) in [
        (0.0, Some(1), "--scale"),
        (f64::NAN, Some(1), "--scale"),
        (1.0, Some(0), "--replications"),
    ] {
        let e = reproduce(
            &Reproduction {
                scale,
                replications,
                ..options.clone()
            },
            None,
        )
        .unwrap_err();
        assert!(
            matches!(e, ReproduceError::Invalid { .. }) && e.to_string().contains(needle),
            "{e}"
        );
    }
}

#[test]
fn a_study_never_overwrites_a_file_it_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mine");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("swarm.toml"), "# my own notes\n").unwrap();
    let options = Reproduction {
        study: Study::Swarm,
        scale: 0.0001,
        replications: Some(1),
        out: Some(out.clone()),
        jobs: 1,
        compare: None,
        redo_foreign: false,
        network: NetworkSetUp::Rone,
    };
    let e = reproduce(&options, None).unwrap_err();
    assert!(
        matches!(e, ReproduceError::NotOurs { .. }) && e.to_string().contains("swarm.toml"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("swarm.toml")).unwrap(),
        "# my own notes\n"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
}

#[test]
fn an_episode_becomes_a_page_and_a_car_is_sent_to_torcs_trace() {
    let dir = tempfile::tempdir().unwrap();
    let overrides: Vec<String> = ["method.budget=3000", "method.nee=5", "method.nve=20"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let experiment = Experiment::load("", "t", &overrides).unwrap();
    let folder = dir.path().join("run");
    std::fs::create_dir(&folder).unwrap();
    Run::new(&experiment).run(&folder).unwrap();
    let page = dir.path().join("replay.html");
    let frames = write_page(&folder.join("best.json"), 0, &page).unwrap();
    assert!(frames >= 1);
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains(r#""kind":"double-pole""#) && html.contains("(seed 0)"));
    // A car controller: the best.json with the car's problem and interface.
    let text = std::fs::read_to_string(folder.join("best.json")).unwrap();
    let mut file: serde_json::Value = serde_json::from_str(&text).unwrap();
    file["problem"] = serde_json::json!({"name": "car-racing"});
    file["network"] = serde_json::json!({"kind": "feed-forward", "inputs": 12, "hidden": 0,
        "outputs": 2, "activation": "tanh", "output_activation": "tanh"});
    file["parameters"] = serde_json::json!(vec![0.0; 26]);
    let car = dir.path().join("car.json");
    std::fs::write(&car, file.to_string()).unwrap();
    let e = write_page(&car, 0, &dir.path().join("car.html")).unwrap_err();
    assert!(
        matches!(&e, ReplayError::Unavailable { path, .. } if *path == car),
        "{e}"
    );
    assert!(e.to_string().contains("rone torcs trace"), "{e}");
    assert!(!dir.path().join("car.html").exists());
}

#[test]
fn the_study_sweep_files_in_examples_are_what_reproduce_runs() {
    // A cluster runs them with rone sweep (mpirun or a Slurm array); rone reproduce then
    // finds every run finished and writes the study's report.
    for (study, file) in [
        (Study::Table1, "table1.toml"),
        (Study::Table2, "table2.toml"),
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/studies")
            .join(file);
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            study.sweep(1.0, study.replications(), NetworkSetUp::default()),
            "{file} differs from what rone reproduce writes: regenerate it"
        );
    }
}
