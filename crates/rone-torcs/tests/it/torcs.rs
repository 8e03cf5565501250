//! Episodes in the real TORCS 1.3.7 with the module: a hand-written controller, Inferno,
//! bad input and a tiny evolution. They need TORCS (`apt-get install torcs
//! torcs-data`); without it each says so and is skipped, except under CI (`CI=true`),
//! where TORCS is installed by `.ci/run` and a missing TORCS fails.

use rone::controller::{ControllerBody, NetworkController};
use rone::net::{NetworkKind, NetworkSpec};
use rone::problems::car_racing::{
    CarRacing, CarRacingConfig, Driver, Ending, Gears, OffTrackPenalty, TRACK_LENGTH, Torcs,
    fitness,
};
use std::io::Write;

/// TORCS, or none (and why) when it is not installed outside CI.
fn torcs() -> Option<Torcs> {
    match Torcs::locate() {
        Ok(torcs) => Some(torcs),
        Err(e) if std::env::var("CI").as_deref() != Ok("true") => {
            // Straight to stderr: libtest captures eprintln!, and shows it only if the test fails.
            let _ = writeln!(std::io::stderr(), "SKIPPED: {e}");
            None
        }
        Err(e) => panic!("TORCS must be installed in CI: {e}"),
    }
}

/// A perceptron that steers towards the centre line and along the track, at a
/// moderate speed (about 75 km/h, where its throttle and its speed input balance).
fn centre_line_driver() -> ControllerBody {
    let mut steer = [0.0; 12];
    let mut pedal = [0.0; 12];
    steer[0] = -2.0; // near the left edge: steer right
    steer[1] = 2.0; // near the right edge: steer left
    steer[2] = 2.0 * std::f64::consts::PI; // the track turns left of the car: steer left
    pedal[3] = -2.0; // faster: less throttle, then brake
    let mut parameters = vec![-std::f64::consts::PI, 0.5];
    parameters.extend(steer);
    parameters.extend(pedal);
    ControllerBody::Network(NetworkController {
        network: NetworkSpec::new(NetworkKind::FeedForward, 12, 0, 2),
        parameters,
    })
}

#[test]
fn a_centre_line_driver_completes_episodes_from_two_starts() {
    let Some(_) = torcs() else { return };
    let problem = CarRacing::new(&CarRacingConfig {
        episode_steps: 15_000,
        ..CarRacingConfig::default()
    });
    for start in [0.0, 1234.5] {
        let spec = problem.spec(Driver::Controller, Some(centre_line_driver()), start);
        let record = problem.run(&spec).unwrap();
        eprintln!("{record:?}");
        assert_eq!(record.ending, Ending::Time);
        assert!(
            (record.track_length - TRACK_LENGTH).abs() < 0.01,
            "{record:?}"
        );
        // The episode ends at the first robot step (every 10 or 11 physics steps) at or
        // after its 15,000 physics steps.
        assert!((15_000..15_011).contains(&record.steps), "{record:?}");
        // 30 s at up to about 75 km/h, from a standing start.
        assert!((300.0..700.0).contains(&record.distance), "{record:?}");
        assert_eq!(record.off_track_steps, 0, "{record:?}");
        assert!(!record.tailspin);
        assert_eq!(
            fitness(&record, 15_000, OffTrackPenalty::SquaredFraction),
            record.distance
        );
    }
}

#[test]
fn inferno_races_in_the_same_conditions() {
    let Some(_) = torcs() else { return };
    let problem = CarRacing::new(&CarRacingConfig::default());
    for gears in [Gears::Paper, Gears::Own] {
        let mut spec = problem.spec(Driver::Inferno, None, 0.0);
        spec.gears = gears;
        let record = problem.run(&spec).unwrap();
        eprintln!("{gears:?}: {record:?}");
        assert_eq!(record.ending, Ending::Time);
        assert!((50_000..50_011).contains(&record.steps), "{record:?}");
    }
}

/// The car's setup and fuel reach TORCS when Inferno drives (measured over 100 s from
/// 25 starts: 4,905 m with its own setup and the race's fuel, 4,829 with a full tank,
/// 4,820 in the car's default setup).
#[test]
fn inferno_in_another_setup_or_with_a_full_tank_covers_less_ground() {
    let Some(_) = torcs() else { return };
    let problem = CarRacing::new(&CarRacingConfig {
        episode_steps: 20_000,
        ..CarRacingConfig::default()
    });
    let distance = |setup, fuel| {
        let spec = rone::problems::car_racing::EpisodeSpec {
            setup,
            fuel,
            ..problem.spec(Driver::Inferno, None, 300.0)
        };
        problem.run(&spec).unwrap().distance
    };
    use rone::problems::car_racing::CarSetup;
    let own = distance(CarSetup::Inferno, None);
    let full = distance(CarSetup::Inferno, Some(85.0));
    let default = distance(CarSetup::Default, None);
    eprintln!("own {own} m, full tank {full} m, default setup {default} m");
    assert!(full < own && default < own, "{own} {full} {default}");
    assert_eq!(own, distance(CarSetup::Inferno, None), "deterministic");
}

#[test]
fn a_torcs_that_hangs_or_fails_is_retried_once_then_reported_with_its_episode() {
    let Some(torcs) = torcs() else { return };
    let problem = CarRacing::new(&CarRacingConfig::default());
    let spec = problem.spec(Driver::Inferno, None, 100.0);
    // Past its timeout: stopped, twice.
    let e = torcs
        .episode(&spec, std::time::Duration::from_millis(1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("from 100 m failed twice") && e.contains("did not finish within 0.001 s"),
        "{e}"
    );
    // A module that is not one: TORCS races no driver and writes no record.
    let bogus = tempfile::NamedTempFile::new().unwrap();
    let broken = Torcs {
        module: bogus.path().to_path_buf(),
        ..torcs
    };
    let e = broken
        .episode(&spec, std::time::Duration::from_secs(20))
        .unwrap_err()
        .to_string();
    assert!(e.contains("failed twice") && e.contains("TORCS"), "{e}");
    // No made-up score: the run stops with the reason.
    let hang = rone::config::Experiment::load(
        "[problem]\nname = \"car-racing\"\ntimeout = 0.001\n[method]\nnee = 1\nnve = 1\n\
         budget = 100\ntest_episodes = 0\n[run]\nthreads = 1\n",
        "hang.toml",
        &[],
    )
    .unwrap();
    let e = rone::run::Run::new(&hang)
        .problem(&problem_with_timeout(0.001))
        .run(tempfile::tempdir().unwrap().path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("did not finish within"), "{e}");
}

fn problem_with_timeout(timeout: f64) -> CarRacing {
    CarRacing::new(&CarRacingConfig {
        timeout,
        ..CarRacingConfig::default()
    })
}

/// A few generations of xNES on 30-second episodes: the best controller's performance
/// beats the first generation's best.
#[test]
fn a_tiny_evolution_improves_on_its_first_generation() {
    let Some(_) = torcs() else { return };
    let dir = tempfile::tempdir().unwrap();
    let experiment = rone::config::Experiment::load(
        "[problem]\nname = \"car-racing\"\nepisode_steps = 15000\n\
         [controller]\nkind = \"feed-forward\"\nhidden = 4\n\
         [method]\nnee = 3\nnve = 5\nfrequency = 0.05\nbudget = 1200\ntest_episodes = 0\n\
         [run]\nseed = 3\nthreads = 2\n",
        "tiny-car.toml",
        &[],
    )
    .unwrap();
    let summary = rone::run::Run::new(&experiment).run(dir.path()).unwrap();
    let generations =
        rone::run::GenerationRecord::read_csv(&dir.path().join("generations.csv")).unwrap();
    let first = generations[0].performance.unwrap();
    eprintln!(
        "first generation {first}, best {}",
        summary.best_performance
    );
    assert!(summary.generations >= 10, "{}", summary.generations);
    assert!(summary.best_performance > first, "{generations:?}");
}

/// A perceptron with constant outputs: steering `steer`, pedal `pedal` (tanh values).
fn constant_driver(steer: f64, pedal: f64) -> ControllerBody {
    let ControllerBody::Network(mut c) = centre_line_driver() else {
        unreachable!("a network")
    };
    c.parameters.iter_mut().for_each(|p| *p = 0.0);
    c.parameters[0] = libm::atanh(steer);
    c.parameters[1] = libm::atanh(pedal);
    ControllerBody::Network(c)
}

#[test]
fn eliminated_cars_keep_their_real_partial_scores() {
    let Some(_) = torcs() else { return };
    // Braking on the grid for 320 s: TORCS eliminates a car whose lap lasts too long.
    let problem = CarRacing::new(&CarRacingConfig {
        episode_steps: 160_000,
        ..CarRacingConfig::default()
    });
    let spec = problem.spec(Driver::Controller, Some(constant_driver(0.0, -0.99)), 300.0);
    let record = problem.run(&spec).unwrap();
    eprintln!("{record:?}");
    assert_eq!(record.ending, Ending::LapTime, "{record:?}");
    assert!(
        record.steps < 160_000 && record.distance.abs() < 1.0,
        "{record:?}"
    );
    // Full throttle, nearly straight on: into the walls, again and again, until the
    // damage passes the limit (here 2,000 for a short test).
    let problem = CarRacing::new(&CarRacingConfig {
        episode_steps: 160_000,
        max_damage: 2_000,
        ..CarRacingConfig::default()
    });
    let spec = problem.spec(Driver::Controller, Some(constant_driver(0.1, 0.99)), 0.0);
    let record = problem.run(&spec).unwrap();
    eprintln!("{record:?}");
    assert_eq!(record.ending, Ending::Damage, "{record:?}");
    assert!(
        record.damage > 2_000.0 && record.steps < 145_000,
        "{record:?}"
    );
    assert!(record.distance > 10.0, "{record:?}");
}
