//! Every experiment file in examples/ loads, so the files users start from stay valid.

use rone::config::Experiment;

#[test]
fn every_example_loads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            Experiment::load(&text, &path.display().to_string(), &[])
                .unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 5, "found {count} examples");
}

#[test]
fn the_commented_example_is_the_default() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let full = std::fs::read_to_string(dir.join("dpole-xnes.toml")).unwrap();
    assert_eq!(
        Experiment::load(&full, "dpole-xnes.toml", &[]).unwrap(),
        Experiment::load("", "empty", &[]).unwrap()
    );
    let default = rone::config::DEFAULT_EXPERIMENT;
    assert_eq!(
        Experiment::load(default, "default", &[]).unwrap(),
        Experiment::load("", "empty", &[]).unwrap()
    );
}
