//! Swarm foraging through its public interface: starts, determinism, a hand-written
//! swarm against random ones, and bad world parameters.

use rone::net::{Controller, Network, NetworkKind, NetworkSpec};
use rone::problems::Problem;
use rone::problems::swarm::{SwarmConfig, SwarmForaging};
use rone::seed::stream;
use rone::variation::Sampling;

/// A hand-written forager. Off the nest, it circles until its ground sensors find the
/// nest; on it, it turns on the spot by an amount that changes every trip (so that the
/// trips fan out), drives straight out for 20, 30 or 40 steps (1 to 2 m) unless
/// something is close ahead, then backs up along the same line until its ground sensors
/// are over the nest again (its centre has crossed into it first and released what it
/// carried), or gives up after 60 steps and seeks again. It turns on the spot from
/// anything close ahead while seeking. Its clock is its own state.
struct Shuttle {
    phase: Phase,
    count: u32,
    trip: u32,
    outputs: [f64; 4],
}

#[derive(Clone, Copy, PartialEq)]
enum Phase {
    Seek,
    Turn,
    Out,
    Back,
}

impl Controller for Shuttle {
    fn reset(&mut self) {
        (self.phase, self.count, self.trip) = (Phase::Seek, 0, 0);
    }

    fn step(&mut self, inputs: &[f64]) -> &[f64] {
        let on_nest = inputs[12] > 0.5 && inputs[13] > 0.5;
        let blocked = inputs[0] > 0.2 || inputs[1] > 0.2 || inputs[7] > 0.2;
        self.count += 1;
        let wheels = match self.phase {
            Phase::Seek if on_nest => self.then(Phase::Turn, (0.0, 0.0)),
            Phase::Seek if blocked => (-1.0, 1.0),
            Phase::Seek => (1.0, 0.7),
            Phase::Turn if self.count > 1 + self.trip % 7 => self.then(Phase::Out, (0.0, 0.0)),
            Phase::Turn => (-1.0, 1.0),
            Phase::Out if blocked || self.count > 20 + 10 * (self.trip % 3) => {
                self.then(Phase::Back, (0.0, 0.0))
            }
            Phase::Out => (1.0, 1.0),
            Phase::Back if on_nest => {
                self.trip += 1;
                self.then(Phase::Turn, (0.0, 0.0))
            }
            Phase::Back if self.count > 60 => self.then(Phase::Seek, (0.0, 0.0)),
            Phase::Back => (-1.0, -1.0),
        };
        self.outputs = [wheels.0, wheels.1, 1.0, -1.0];
        &self.outputs
    }
}

impl Shuttle {
    /// Moves to `phase` with its clock at 0, driving `wheels` this step.
    fn then(&mut self, phase: Phase, wheels: (f64, f64)) -> (f64, f64) {
        (self.phase, self.count) = (phase, 0);
        wheels
    }
}

fn shuttle() -> Box<dyn Controller> {
    Box::new(Shuttle {
        phase: Phase::Seek,
        count: 0,
        trip: 0,
        outputs: [0.0; 4],
    })
}

fn conditions(problem: &SwarmForaging, seed: u64, n: usize) -> Vec<rone::variation::Conditions> {
    problem
        .variation_space()
        .sample(Sampling::Uniform, &mut stream(seed, "test", 0), n)
}

#[test]
fn robots_start_in_the_square_around_the_nest_without_overlapping() {
    let config = SwarmConfig::default();
    let problem = SwarmForaging::new(&config);
    assert_eq!(problem.variation_space().len(), 2 + 3 * 10);
    assert_eq!((problem.observation_size(), problem.action_size()), (15, 4));
    for c in conditions(&problem, 1, 200) {
        let world = problem.start(&c);
        let (nx, ny) = world.nest;
        assert!((1.4..=3.6).contains(&nx) && (1.4..=3.6).contains(&ny));
        for (k, r) in world.robots.iter().enumerate() {
            assert!((r.x - nx).abs() <= 0.5 + 1e-12 && (r.y - ny).abs() <= 0.5 + 1e-12);
            for o in &world.robots[k + 1..] {
                assert!(libm::hypot(o.x - r.x, o.y - r.y) >= 0.34 - 1e-12);
            }
        }
        assert_eq!(
            problem.start(&c),
            world,
            "a condition always gives the same start"
        );
    }
}

#[test]
fn episodes_are_deterministic_and_a_hand_written_swarm_forages() {
    let problem = SwarmForaging::new(&SwarmConfig::default());
    let starts = conditions(&problem, 2, 4);
    let mut hand = Vec::new();
    for c in &starts {
        let mut trace = Vec::new();
        let score = problem.episode(&shuttle, c, &mut |w| trace.push(w.released));
        assert_eq!(trace.len(), 1001);
        let again = problem.episode(&shuttle, c, &mut |_| {});
        assert_eq!(score, again);
        hand.push(score);
    }
    // Random networks: the paper's fully recurrent 15-10-4, weights uniform in ±1.
    let spec = NetworkSpec::new(NetworkKind::FullyRecurrent, 15, 10, 4);
    let mut random = Vec::new();
    for k in 0..8 {
        use rand::RngExt;
        let mut rng = stream(9, "random-swarm", k);
        let params: Vec<f64> = (0..spec.parameter_count())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let make = || Box::new(Network::new(spec, &params)) as Box<dyn Controller>;
        random.push(problem.episode(&make, &starts[(k % 4) as usize], &mut |_| {}));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!("hand-written {hand:?}, random {random:?}");
    assert!(mean(&hand) >= 30.0, "{hand:?}");
    assert!(
        mean(&random) < mean(&hand) / 3.0,
        "{random:?} against {hand:?}"
    );
}

#[test]
fn bad_world_parameters_are_refused_before_any_episode() {
    let load = |problem: &str| {
        rone::config::Experiment::load(
            &format!("[problem]\nname = \"swarm-foraging\"\n{problem}\n"),
            "swarm.toml",
            &[],
        )
    };
    let e = load("robots = 0").unwrap_err().to_string();
    assert!(
        e.contains("problem.robots") && e.contains("from 1 to 1000 robots"),
        "{e}"
    );
    // A hexagonal lattice of 0.34 m robots fits 3 + 3 + 3 + 3 centres in 1 m.
    let e = load("robots = 13").unwrap_err().to_string();
    assert!(
        e.contains("problem.robots") && e.contains("at most 12"),
        "{e}"
    );
    assert!(load("robots = 12").is_ok());
    let e = load("nest_diameter = 3.5").unwrap_err().to_string();
    assert!(
        e.contains("problem.nest_diameter") && e.contains("at most 3"),
        "{e}"
    );
    let e = load("robot_diameter = -1.0").unwrap_err().to_string();
    assert!(e.contains("problem.robot_diameter"), "{e}");
    let e = load("start_square = 3.0").unwrap_err().to_string();
    assert!(e.contains("problem.start_square"), "{e}");
    let e = load("robts = 3").unwrap_err().to_string();
    assert!(e.contains("robts"), "{e}");
    let e = load("").unwrap();
    assert_eq!((e.encoding.inputs(), e.encoding.outputs()), (15, 4));
}

#[test]
fn a_tiny_evolution_improves_on_its_first_generation() {
    let experiment = rone::config::Experiment::load(
        "[problem]\nname = \"swarm-foraging\"\n\
         [method]\nnee = 6\nnve = 20\nfrequency = 0.05\nbudget = 1500\ntest_episodes = 0\n\
         [run]\nseed = 2\nthreads = 2\n",
        "tiny-swarm.toml",
        &[],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = rone::run::Run::new(&experiment).run(dir.path()).unwrap();
    let generations =
        rone::run::GenerationRecord::read_csv(&dir.path().join("generations.csv")).unwrap();
    let first = generations[0].performance.unwrap();
    eprintln!(
        "first generation {first}, best {}",
        summary.best_performance
    );
    assert!(summary.generations >= 8, "{}", summary.generations);
    assert!(summary.best_performance > first, "{generations:?}");
}
