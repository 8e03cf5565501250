//! Episodes in the real TORCS 1.3.7 with the module: a hand-written controller, Inferno,
//! bad input and a tiny evolution. They need TORCS (`apt-get install torcs
//! torcs-data`); without it each says so and is skipped, except under CI (`CI=true`),
//! where TORCS is installed by `.ci/run` and a missing TORCS fails.

use rone::controller::{ControllerBody, NetworkController};
use rone::net::{Activation, NetworkKind, NetworkSpec};
use rone::problems::car_racing::{
    CarRacing, CarRacingConfig, Driver, Ending, Gears, TRACK_LENGTH, Torcs, fitness,
};

/// TORCS, or none (and why) when it is not installed outside CI.
fn torcs() -> Option<Torcs> {
    match Torcs::locate() {
        Ok(torcs) => Some(torcs),
        Err(e) if std::env::var("CI").as_deref() != Ok("true") => {
            eprintln!("SKIPPED: {e}");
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
        network: NetworkSpec {
            kind: NetworkKind::FeedForward,
            inputs: 12,
            hidden: 0,
            outputs: 2,
            activation: Activation::Tanh,
            output_activation: Activation::Tanh,
        },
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
        assert_eq!(fitness(&record, 15_000), record.distance);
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
