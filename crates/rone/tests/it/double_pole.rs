//! The double pole against the golden trajectories of the authors' own C++ code
//! (tests/data/dpole_reference.txt), and its episode rules.

use rone::net::{Network, NetworkKind, NetworkSpec};
use rone::problems::double_pole::{DoublePole, DoublePoleConfig, DoublePoleVariant, State};
use rone::problems::{Candidate, Problem};
use rone::search::{Encoding, Genotype};
use rone::variation::Conditions;

const REFERENCE: &str = include_str!("../data/dpole_reference.txt");

/// The start states listed in the reference file's header.
const STARTS: [State; 3] = [
    [0.0, 0.0, 0.07, 0.0, 0.0, 0.0],
    [0.1, -0.2, 0.05, 0.1, -0.03, 0.02],
    [1.0, 0.5, -0.08, 0.1, 0.09, -0.1],
];

struct Row {
    t: u32,
    state: State,
    obs: [f64; 3],
    reward: u32,
    done: bool,
}

fn field<'a>(line: &'a str, key: &str) -> &'a str {
    let start = line
        .find(&format!(" {key}="))
        .map(|i| i + key.len() + 2)
        .or_else(|| line.strip_prefix(&format!("{key}=")).map(|_| key.len() + 1));
    let rest = &line[start.unwrap_or_else(|| panic!("no {key} in {line}"))..];
    rest.split(' ').next().unwrap()
}

fn parse() -> Vec<(f64, Vec<Row>)> {
    let mut cases: Vec<(f64, Vec<Row>)> = Vec::new();
    for line in REFERENCE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        if let Some(rest) = line.strip_prefix("case ") {
            let action = rest.split_whitespace().nth(2).unwrap().parse().unwrap();
            cases.push((action, Vec::new()));
            continue;
        }
        let num = |k| field(line, k).parse::<f64>().unwrap();
        let obs: Vec<f64> = field(line, "obs")
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        cases.last_mut().unwrap().1.push(Row {
            t: field(line, "t").parse().unwrap(),
            state: [
                num("x"),
                num("xd"),
                num("th1"),
                num("th1d"),
                num("th2"),
                num("th2d"),
            ],
            obs: [obs[0], obs[1], obs[2]],
            reward: field(line, "r").parse().unwrap(),
            done: field(line, "done") == "1",
        });
    }
    cases
}

#[test]
fn matches_the_golden_trajectories() {
    let pole = DoublePole::new(&DoublePoleConfig::default());
    let cases = parse();
    assert_eq!(cases.len(), 3);
    let mut checked = 0;
    for ((action, rows), start) in cases.iter().zip(STARTS) {
        let mut state = start;
        let mut t = 0;
        for row in rows {
            while t < row.t {
                pole.step(&mut state, *action);
                t += 1;
            }
            for (i, (got, want)) in state.iter().zip(&row.state).enumerate() {
                assert!(
                    (got - want).abs() < 1e-8,
                    "action {action} t={t} component {i}: {got} vs {want}"
                );
            }
            let mut obs = [0.0; 3];
            pole.observe(&state, &mut obs);
            for (got, want) in obs.iter().zip(&row.obs) {
                assert!((got - want).abs() < 1e-6, "obs at t={t}: {got} vs {want}");
            }
            assert_eq!(pole.failed(&state), row.done, "done flag at t={t}");
            assert_eq!(row.reward, u32::from(!row.done));
            checked += 1;
        }
    }
    assert_eq!(checked, 22);
}

/// A network whose output is the constant tanh(b): bias b, every weight 0.
fn constant_controller(action: f64) -> (NetworkSpec, Vec<f64>) {
    let spec = NetworkSpec::new(NetworkKind::FeedForward, 3, 1, 1);
    let mut params = vec![0.0; spec.parameter_count()];
    params[1] = libm::atanh(action);
    (spec, params)
}

#[test]
fn episode_scores_balanced_steps_and_zero_on_the_failing_step() {
    let pole = DoublePole::new(&DoublePoleConfig::default());
    // Case 0 of the reference fails on step 37: 36 balanced steps out of 1000.
    let (spec, params) = constant_controller(0.0);
    let mut net = Network::new(spec, &params);
    let outcome = pole.run(&mut net, STARTS[0]);
    assert_eq!((outcome.balanced, outcome.steps), (36, 37));
    assert_eq!(outcome.score, 0.036);
    // Through the Problem interface, from a condition row.
    let conditions = Conditions {
        values: STARTS[0].to_vec(),
        episode_seed: 0,
    };
    let (encoding, genotype) = (Encoding::Network(spec), Genotype::Vector(params));
    let candidate = Candidate {
        encoding: &encoding,
        genotype: &genotype,
    };
    let mut scores = [0.0];
    pole.score(candidate, &[conditions], &mut scores).unwrap();
    assert_eq!(scores, [0.036]);
}

#[test]
fn thresholds_and_non_finite_states_fail() {
    let pole = DoublePole::new(&DoublePoleConfig::default());
    let ok = [2.4, 0.0, 0.628329, 0.0, -0.628329, 0.0];
    assert!(!pole.failed(&ok));
    assert!(pole.failed(&[2.4001, 0.0, 0.0, 0.0, 0.0, 0.0]));
    assert!(pole.failed(&[0.0, 0.0, 0.62833, 0.0, 0.0, 0.0]));
    assert!(pole.failed(&[0.0, 0.0, 0.0, 0.0, -0.62833, 0.0]));
    assert!(pole.failed(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]));
    // A controller that outputs NaN fails at once instead of "balancing" forever.
    let (spec, mut params) = constant_controller(0.0);
    params[1] = f64::NAN;
    let mut net = Network::new(spec, &params);
    assert_eq!(pole.run(&mut net, STARTS[1]).score, 0.0);
}

#[test]
fn variants_set_the_second_pole_and_the_inputs() {
    let classic = DoublePoleConfig::for_variant(DoublePoleVariant::ClassicMarkov);
    assert_eq!(
        (
            classic.pole2_mass,
            classic.pole2_half_length,
            classic.velocity_inputs
        ),
        (Some(0.01), Some(0.05), Some(true))
    );
    let pole = DoublePole::new(&classic);
    assert_eq!(pole.observation_size(), 6);
    let mut obs = [0.0; 6];
    pole.observe(&[0.48, 1.0, 0.052, -2.0, 0.104, 0.5], &mut obs);
    let want = [0.1, 0.5, 0.1, -1.0, 0.2, 0.25];
    assert!(
        obs.iter().zip(want).all(|(o, w)| (o - w).abs() < 1e-7),
        "{obs:?}"
    );
    let nonmarkov = DoublePole::new(&DoublePoleConfig::for_variant(
        DoublePoleVariant::ClassicNonmarkov,
    ));
    assert_eq!(nonmarkov.observation_size(), 3);
    assert_eq!(nonmarkov.variation_space().len(), 6);
    // The classic short pole is much easier to hold than the extended one: with no force,
    // from the same tilt of pole 1, the classic system falls at a different time.
    let (spec, params) = constant_controller(0.0);
    let mut net = Network::new(spec, &params);
    let extended = DoublePole::new(&DoublePoleConfig::default())
        .run(&mut net, STARTS[0])
        .steps;
    net.reset();
    let classic_steps = nonmarkov.run(&mut net, STARTS[0]).steps;
    assert_ne!(extended, classic_steps);
}

#[test]
fn paper_text_values_are_options() {
    let text = DoublePoleConfig {
        pole1_mass: 0.5,
        theta1_range: 0.0472,
        ..DoublePoleConfig::default()
    };
    let pole = DoublePole::new(&text);
    let theta1 = &pole.variation_space().parameters[2];
    assert_eq!(
        (theta1.name.as_str(), theta1.low, theta1.high),
        ("theta1", -0.0472, 0.0472)
    );
    let mut a = STARTS[1];
    let mut b = STARTS[1];
    pole.step(&mut a, 0.5);
    DoublePole::new(&DoublePoleConfig::default()).step(&mut b, 0.5);
    assert_ne!(a, b, "the heavier first pole changes the dynamics");
}
