//! A sweep's report: the table from the runs' summaries, the tests between cells, and
//! unfinished runs left out and named.

use rone::sweep::Sweep;
use rone_report::report::Report;
use rone_report::stats::{CellSummary, mann_whitney};
use std::path::Path;

const SWEEP: &str = r#"
replications = 3
[set]
"method.budget" = 3000
"method.nee" = 5
"method.nve" = 20
"method.test_episodes" = 10
"controller.hidden" = 3
[grid]
"algorithm.name" = ["xnes", "snes", "cmaes"]
"#;

fn best_performance(dir: &Path, name: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join(name).join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    summary["best_performance"].as_f64().unwrap()
}

#[test]
fn the_report_tables_the_finished_runs_and_names_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(SWEEP, Path::new("report-sweep.toml")).unwrap();
    sweep.run(dir.path(), 2).unwrap();
    // A run whose summary is cut short does not count.
    let cut = dir.path().join("c001-r02/summary.json");
    let text = std::fs::read_to_string(&cut).unwrap();
    std::fs::write(&cut, &text[..text.len() / 3]).unwrap();

    let report = Report::of(dir.path(), None).unwrap();
    assert_eq!(report.rows.len(), 3);
    assert_eq!(report.rows[1].missing, ["c001-r02"]);
    let xnes: Vec<f64> = (0..3)
        .map(|r| best_performance(dir.path(), &format!("c000-r{r:02}")))
        .collect();
    let snes: Vec<f64> = (0..2)
        .map(|r| best_performance(dir.path(), &format!("c001-r{r:02}")))
        .collect();
    assert_eq!(report.rows[0].performance, Some(CellSummary::of(&xnes)));
    assert_eq!(report.rows[1].performance.as_ref().unwrap().n, 2);
    assert_eq!(report.rows[0].test.as_ref().unwrap().n, 3);
    assert_eq!(report.rows[0].settings, ["algorithm.name=\"xnes\""]);
    // Three cells, three pairs; the first is xNES against sNES on the finished runs.
    assert_eq!(report.comparisons.len(), 3);
    let (u, p) = mann_whitney(&xnes, &snes);
    assert_eq!((report.comparisons[0].u, report.comparisons[0].p), (u, p));
    assert_eq!(report.comparisons[0].p_bonferroni, (3.0 * p).min(1.0));

    report.write(dir.path()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("| 0 | algorithm.name=\"xnes\" | 3 |"), "{md}");
    assert!(
        md.contains("1 runs not finished") && md.contains("c001-r02"),
        "{md}"
    );
    assert!(md.contains("corrected p"), "{md}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    assert_eq!(json["format"], "rone-report/1");
    assert_eq!(json["rows"][2]["performance"]["n"], 3);
    // The box plot of the three cells, as SVG and PNG.
    let svg = std::fs::read_to_string(dir.path().join("performance.svg")).unwrap();
    for label in ["xnes", "snes", "cmaes", "best performance"] {
        assert!(svg.contains(label), "{label} missing from the box plot");
    }
    let png = std::fs::read(dir.path().join("performance.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "{} bytes",
        png.len()
    );

    // Comparisons across the one key that varies are every pair; across a key no two
    // cells differ in alone, refused with the keys there are.
    let across = Report::of(dir.path(), Some("algorithm.name")).unwrap();
    assert_eq!(across.comparisons, report.comparisons);
    let e = Report::of(dir.path(), Some("method.nee"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--compare method.nee") && e.contains("the cells set: algorithm.name"),
        "{e}"
    );

    // A folder that is not a sweep's is refused.
    let empty = tempfile::tempdir().unwrap();
    let e = Report::of(empty.path(), None).unwrap_err().to_string();
    assert!(e.contains("sweep.json"), "{e}");
}

#[test]
fn a_study_folder_is_reported_beside_the_paper() {
    let dir = tempfile::tempdir().unwrap();
    let text = "replications = 1\n[set]\n\"method.budget\" = 3000\n\"method.nve\" = 20\n\
                \"method.test_episodes\" = 10\n\"controller.hidden\" = 3\n\
                [[cells]]\n\"algorithm.name\" = \"xnes\"\n\"method.frequency\" = 0.0\n\
                \"method.nee\" = 20\n\
                [[cells]]\n\"algorithm.name\" = \"xnes\"\n\"method.frequency\" = 0.1\n\
                \"method.nee\" = 5\n";
    let sweep = Sweep::load(text, Path::new("study.toml")).unwrap();
    sweep.run(dir.path(), 1).unwrap();
    std::fs::write(dir.path().join("study.json"), r#"{"study": "table1"}"#).unwrap();
    let report = Report::of(dir.path(), None).unwrap();
    let paper = report.paper.as_ref().unwrap();
    assert_eq!(paper.cells.len(), 5 * 6);
    let measured: Vec<_> = paper
        .cells
        .iter()
        .filter(|c| c.measured.is_some())
        .collect();
    assert_eq!(measured.len(), 1);
    assert_eq!((measured[0].method, measured[0].column), ("xNES", "0.0"));
    assert_eq!(measured[0].paper, Some(0.521));
    assert_eq!(
        measured[0].measured.as_ref().unwrap().mean,
        best_performance(dir.path(), "c000-r00")
    );
    // The paper's cell is named as the paper names it; the other by its settings.
    assert_eq!(report.rows[0].label, "xNES F 0.0");
    assert!(report.rows[1].label.contains("method.nee=5"));
    assert_eq!(report.comparisons[0].a, "xNES F 0.0");
    let md = report.markdown();
    assert!(
        md.contains("Beside the paper (Table 1)") && md.contains("– / 0.043"),
        "{md}"
    );
    assert!(md.contains("| 0 (xNES F 0.0) |"), "{md}");
}

/// The study of the paper's Figures 6–8 at a tiny budget: every method's best
/// combination, the paper's stated differences checked, the figures named as the paper
/// names the methods.
#[test]
fn the_figures_study_checks_the_papers_findings() {
    use rone_report::reproduce::{NetworkSetUp, Study};
    let dir = tempfile::tempdir().unwrap();
    let text = Study::Figures.sweep(0.0003, 2, NetworkSetUp::Rone).replace(
        "\"method.nve\" = 500",
        "\"method.nve\" = 50\n\"method.test_episodes\" = 10",
    );
    let sweep = Sweep::load(&text, Path::new("figures.toml")).unwrap();
    assert_eq!(sweep.runs.len(), 10);
    sweep.run(dir.path(), 2).unwrap();
    std::fs::write(dir.path().join("study.json"), r#"{"study": "figures"}"#).unwrap();
    let report = Report::of(dir.path(), None).unwrap();
    let labels: Vec<&str> = report.rows.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, ["SSS", "CMA-ES", "xNES", "sNES", "NEAT"]);
    let paper = report.paper.as_ref().unwrap();
    assert_eq!(paper.claims.len(), 10);
    for claim in &paper.claims {
        let c = claim.measured.as_ref().expect("every pair is compared");
        assert!([c.a.as_str(), c.b.as_str()].contains(&claim.a), "{c:?}");
        assert!([c.a.as_str(), c.b.as_str()].contains(&claim.b), "{c:?}");
    }
    let md = report.markdown();
    assert!(
        md.contains("The paper's findings (Figures 6, 7 and 8)"),
        "{md}"
    );
    assert!(md.contains("| CMA-ES | xNES | no difference |"), "{md}");
    assert!(md.contains("| SSS | CMA-ES | CMA-ES better |"), "{md}");
    report.write(dir.path()).unwrap();
    for figure in ["performance", "best-so-far", "best-found"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("{figure}.svg"))).unwrap();
        for label in ["SSS", "CMA-ES", "NEAT"] {
            assert!(svg.contains(label), "{label} missing from {figure}.svg");
        }
    }
}

/// The car study's report: Table 3 beside the paper's, from `table3.json` (here on a
/// double-pole sweep, the report reads only the files).
#[test]
fn the_car_study_reports_table3_in_the_same_conditions() {
    use rone_report::reproduce::{Table3, Table3Row};
    let dir = tempfile::tempdir().unwrap();
    let sweep = Sweep::load(SWEEP, Path::new("car.toml")).unwrap();
    sweep.run(dir.path(), 2).unwrap();
    std::fs::write(dir.path().join("study.json"), r#"{"study": "car"}"#).unwrap();
    let table3 = Table3 {
        seed: 0,
        episodes: 25,
        rows: vec![Table3Row {
            method: "xNES".into(),
            run: "c000-r01".into(),
            performance: 5100.5,
            retest: 5012.25,
        }],
        inferno: 4904.8,
    };
    std::fs::write(
        dir.path().join("table3.json"),
        serde_json::to_string(&table3).unwrap(),
    )
    .unwrap();
    let report = Report::of(dir.path(), None).unwrap();
    assert_eq!(report.table3, Some(table3));
    let md = report.markdown();
    assert!(
        md.contains("| xNES | 5047.128 | 5012.250 | 5100.500 | c000-r01 |"),
        "{md}"
    );
    assert!(md.contains("| CMA-ES | 5078.018 | – | – | – |"), "{md}");
    assert!(
        md.contains("| Inferno | 4658.589 | 4904.800 | – | – |"),
        "{md}"
    );
    assert_eq!(report.rows[0].label, "xNES");
}
