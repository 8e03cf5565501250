//! The lockstep double pole (many episodes of one controller at once, one lane each)
//! against the scalar episode it must reproduce bit for bit: every state of every step,
//! the length and the score, for every network kind, the three variants, random,
//! evolved and pathological controllers, every instruction set this processor has at
//! each of its widths, and
//! blocks of every size, so that lanes end and are refilled in every pattern. States are
//! compared by their bits, except that any NaN matches any NaN (IEEE 754 and the
//! compiler leave a NaN's payload open).

use rone::config::{Experiment, ProblemConfig};
use rone::controller::ControllerFile;
use rone::lanes::{Isa, Kernel, Lanes, Mask, Simd};
use rone::net::lockstep::LaneController;
use rone::net::{Activation, Controller, NetworkKind, NetworkSpec};
use rone::problems::double_pole::{DoublePole, DoublePoleConfig, DoublePoleVariant, State};
use rone::problems::{Candidate, EpisodeError, Problem, ProblemSection as _};
use rone::run::Run;
use rone::search::{Encoding, Genotype};
use rone::seed::stream;
use rone::variation::{Conditions, Sampling, VariationSpace};
use std::path::Path;

/// A state's bits, with every NaN the same.
fn canonical(state: &State) -> [u64; 6] {
    state.map(|v| {
        if v.is_nan() {
            f64::NAN.to_bits()
        } else {
            v.to_bits()
        }
    })
}

/// What one episode did: its length, a digest of every state it went through (the
/// failing one included) and its score's bits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Trace {
    steps: u32,
    digest: u64,
    score: u64,
}

impl Trace {
    fn push(&mut self, state: &State) {
        for bits in canonical(state) {
            self.digest = (self.digest ^ bits).wrapping_mul(0x0000_0100_0000_01b3);
        }
        self.steps += 1;
    }
}

/// The scalar episode from `start` as [`DoublePole::run`] (the reference) plays it, every
/// state it goes through (the failing one included) traced and given to `watch`.
fn scalar_trace(
    pole: &DoublePole,
    controller: &mut dyn Controller,
    start: State,
    mut watch: impl FnMut(&State),
) -> Trace {
    controller.reset();
    let mut trace = Trace::default();
    let outcome = pole.run_watched(controller, start, |state, _| {
        trace.push(state);
        watch(state);
    });
    assert_eq!(trace.steps, outcome.steps, "a state for every step");
    trace.score = outcome.score.to_bits();
    trace
}

/// The lockstep episodes of one controller on one backend, each traced.
struct Traced<'a> {
    pole: &'a DoublePole,
    encoding: &'a Encoding,
    genotype: &'a Genotype,
    starts: &'a [Conditions],
}

impl Kernel for Traced<'_> {
    type Output = Vec<Trace>;

    #[inline(always)]
    fn run<S: Simd>(self, simd: S) -> Vec<Trace> {
        let mut controller = self.encoding.lane_controller(simd, self.genotype);
        lockstep_traces(simd, self.pole, &mut controller, self.starts)
    }
}

// Inlined into the instruction set's entry (`Isa::run_at`), as the library's own
// kernels are: a generic function that is not inlined there is compiled without the
// instruction set, and each of its lane operations becomes a call (ten times slower).
#[inline(always)]
fn lockstep_traces<S: Simd>(
    simd: S,
    pole: &DoublePole,
    controller: &mut impl LaneController<S>,
    starts: &[Conditions],
) -> Vec<Trace> {
    let mut traces = vec![Trace::default(); starts.len()];
    let mut scores = vec![f64::NAN; starts.len()];
    pole.score_lanes_watched(simd, controller, starts, &mut scores, |i, s| {
        traces[i].push(s)
    });
    for (trace, score) in traces.iter_mut().zip(&scores) {
        trace.score = score.to_bits();
    }
    traces
}

fn start_of(c: &Conditions) -> State {
    std::array::from_fn(|i| c.values[i])
}

/// Checks the lockstep episodes of `genotype` on every backend against the scalar ones
/// from `starts`, in blocks of `block` conditions; returns the scalar traces.
fn check(
    pole: &DoublePole,
    controller: (&Encoding, &Genotype),
    starts: &[Conditions],
    block: usize,
    what: &str,
) -> Vec<Trace> {
    let want = scalar_traces(pole, controller, starts);
    check_against(&want, pole, controller, starts, block, what);
    want
}

/// The scalar episodes of `genotype` from `starts`, in a share per core.
fn scalar_traces(
    pole: &DoublePole,
    (encoding, genotype): (&Encoding, &Genotype),
    starts: &[Conditions],
) -> Vec<Trace> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|scope| {
        let shares: Vec<_> = starts
            .chunks(starts.len().div_ceil(cores).max(1))
            .map(|share| {
                scope.spawn(move || {
                    let mut controller = encoding.controller(genotype);
                    share
                        .iter()
                        .map(|c| scalar_trace(pole, controller.as_mut(), start_of(c), |_| {}))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        shares
            .into_iter()
            .flat_map(|share| share.join().expect("a scalar share"))
            .collect()
    })
}

/// Checks the lockstep episodes of `genotype` on every backend, in blocks of `block`
/// conditions, against `want`, the scalar traces from `starts`.
fn check_against(
    want: &[Trace],
    pole: &DoublePole,
    (encoding, genotype): (&Encoding, &Genotype),
    starts: &[Conditions],
    block: usize,
    what: &str,
) {
    for isa in Isa::available() {
        for (b, starts) in starts.chunks(block).enumerate() {
            let want = &want[b * block..][..starts.len()];
            for &width in isa.widths() {
                let traced = Traced {
                    pole,
                    encoding,
                    genotype,
                    starts,
                };
                let got = isa.run_at(width, traced);
                if let Some(i) = (0..starts.len()).find(|&i| got[i] != want[i]) {
                    panic!(
                        "{what}, {} {width:?}, block {b} of {block}: episode {i} from {:?}: lockstep {:?}, scalar {:?}",
                        isa.name(),
                        starts[i].values,
                        got[i],
                        want[i]
                    );
                }
            }
        }
    }
}

fn spec(kind: NetworkKind, inputs: usize) -> NetworkSpec {
    let hidden = if kind == NetworkKind::Lstm { 4 } else { 10 };
    NetworkSpec::new(kind, inputs, hidden, 1)
}

fn random_parameters(count: usize, scale: f64, seed: u64) -> Vec<f64> {
    let mut rng = stream(seed, "lockstep-test", 0);
    (0..count)
        .map(|_| scale * rand::RngExt::random_range(&mut rng, -1.0..1.0))
        .collect()
}

fn pole_of(variant: DoublePoleVariant) -> DoublePole {
    DoublePole::new(&DoublePoleConfig::for_variant(variant))
}

fn starts(pole: &DoublePole, seed: u64, count: usize) -> Vec<Conditions> {
    pole.variation_space()
        .sample(Sampling::Uniform, &mut stream(seed, "starts", 0), count)
}

const VARIANTS: [DoublePoleVariant; 3] = [
    DoublePoleVariant::Extended,
    DoublePoleVariant::ClassicMarkov,
    DoublePoleVariant::ClassicNonmarkov,
];
const KINDS: [NetworkKind; 4] = [
    NetworkKind::FeedForward,
    NetworkKind::Elman,
    NetworkKind::FullyRecurrent,
    NetworkKind::Lstm,
];

#[test]
fn random_and_pathological_controllers_match_the_scalar_episodes() {
    for (v, variant) in VARIANTS.into_iter().enumerate() {
        let pole = pole_of(variant);
        let starts = starts(&pole, v as u64, 10_000);
        for (k, kind) in KINDS.into_iter().enumerate() {
            let spec = spec(kind, pole.observation_size());
            let encoding = Encoding::Network(spec);
            let n = spec.parameter_count();
            let seed = (10 * v + k) as u64;
            let mut not_a_number = random_parameters(n, 1.0, seed);
            not_a_number[n / 2] = f64::NAN;
            let mut infinite = random_parameters(n, 1.0, seed);
            infinite[n - 1] = f64::INFINITY;
            for (name, params) in [
                ("random", random_parameters(n, 1.0, seed)),
                ("small", random_parameters(n, 1e-3, seed)),
                ("saturated", random_parameters(n, 1000.0, seed)),
                ("zero", vec![0.0; n]),
                ("NaN", not_a_number),
                ("infinite", infinite),
            ] {
                let what = format!("{variant:?} {kind:?} {name}");
                let genotype = Genotype::Vector(params);
                check(&pole, (&encoding, &genotype), &starts, 500, &what);
            }
        }
    }
}

/// The paper's units (logistic neurons, a bias input of 0.5, the action centred on ½)
/// on every kind, random and saturated.
#[test]
fn the_papers_units_match_the_scalar_episodes() {
    let pole = pole_of(DoublePoleVariant::Extended);
    let starts = starts(&pole, 40, 2_000);
    for (k, kind) in KINDS.into_iter().enumerate() {
        let spec = NetworkSpec {
            activation: Activation::Logistic,
            output_activation: Activation::Logistic,
            bias_input: Some(0.5),
            action: rone::net::ActionMap::Centred,
            ..spec(kind, pole.observation_size())
        };
        let encoding = Encoding::Network(spec);
        let n = spec.parameter_count();
        for (name, scale) in [("random", 4.0), ("saturated", 1000.0)] {
            let genotype = Genotype::Vector(random_parameters(n, scale, 50 + k as u64));
            let what = format!("paper's units {kind:?} {name}");
            check(&pole, (&encoding, &genotype), &starts, 500, &what);
        }
    }
}

/// Controllers evolved by rone (its scalar path, before lockstep episodes existed) on
/// each variant: episodes that balance for hundreds of steps and end at every length.
#[test]
fn evolved_controllers_match_the_scalar_episodes() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/evolved");
    let mut files: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "evolved controllers in {}",
        folder.display()
    );
    for (f, path) in files.iter().enumerate() {
        let (file, problem) = ControllerFile::read(path).unwrap();
        let ProblemConfig::DoublePole(config) = problem else {
            panic!("{}: not a double-pole controller", path.display());
        };
        let pole = DoublePole::new(&config);
        let (encoding, genotype) = (file.body.encoding(), file.body.genotype());
        let starts = starts(&pole, 100 + f as u64, 10_000);
        let traces = check(
            &pole,
            (&encoding, &genotype),
            &starts,
            1_000,
            &path.display().to_string(),
        );
        // The controller is a real one: it balances some episodes for hundreds of steps
        // and fails others early, so lanes are refilled at very different steps.
        let lengths = traces.iter().map(|t| t.steps);
        let (shortest, longest) = (lengths.clone().min().unwrap(), lengths.max().unwrap());
        assert!(
            shortest < 50 && longest >= 200,
            "{}: {shortest}..{longest}",
            path.display()
        );
    }
}

/// The evolved fully recurrent controller of the default experiment, its pole and its
/// episode length.
fn default_controller() -> (DoublePole, u32, Encoding, Genotype) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/evolved/extended-fully-recurrent.json");
    let (file, problem) = ControllerFile::read(&path).unwrap();
    let ProblemConfig::DoublePole(config) = problem else {
        panic!("not a double-pole controller");
    };
    let max_steps = config.resolved().max_steps;
    let (encoding, genotype) = (file.body.encoding(), file.body.genotype());
    (DoublePole::new(&config), max_steps, encoding, genotype)
}

/// Blocks of every size around the lane counts, including the empty block, with one
/// controller whose episodes end at very different steps, against one scalar pass.
#[test]
fn every_block_size_matches_the_scalar_episodes() {
    let (pole, _, encoding, genotype) = default_controller();
    let starts = starts(&pole, 7, 200);
    let candidate = Candidate {
        encoding: &encoding,
        genotype: &genotype,
    };
    let traces = scalar_traces(&pole, (&encoding, &genotype), &starts);
    let want: Vec<u64> = traces.iter().map(|t| t.score).collect();
    for block in (1..=18).chain([23, 31, 32, 33, 40, 47, 48, 49, 64, 100]) {
        let what = format!("blocks of {block}");
        check_against(
            &traces,
            &pole,
            (&encoding, &genotype),
            &starts,
            block,
            &what,
        );
        // And through the entry point the run loop uses, at the width it chooses.
        for isa in Isa::available() {
            let mut scores = vec![f64::NAN; starts.len()];
            for (conditions, out) in starts.chunks(block).zip(scores.chunks_mut(block)) {
                pole.score_on(isa, candidate, conditions, out);
            }
            let got: Vec<u64> = scores.iter().map(|s| s.to_bits()).collect();
            assert_eq!(got, want, "{what}, scores through score_on({})", isa.name());
        }
    }
    // No conditions, no episodes.
    for isa in Isa::available() {
        pole.score_on(isa, candidate, &[], &mut []);
    }
}

/// Lanes ending together, one lane surviving the rest, and episodes of one step, in
/// every position of the block.
#[test]
fn lanes_refilled_in_every_pattern_match_the_scalar_episodes() {
    let (pole, max_steps, encoding, genotype) = default_controller();
    let condition = |values: State| Conditions {
        values: values.to_vec(),
        episode_seed: 0,
    };
    // The cart at rest, balanced by the controller to the end; the first pole beyond the
    // angle limit, failing on the first step.
    let balanced = condition([0.0; 6]);
    let one_step = condition([0.0, 0.0, 0.7, 0.0, 0.0, 0.0]);
    let early = starts(&pole, 11, 1)[0].clone();
    let lengths = |starts: &[Conditions], what: &str| -> Vec<u32> {
        check(&pole, (&encoding, &genotype), starts, starts.len(), what)
            .iter()
            .map(|t| t.steps)
            .collect()
    };
    assert_eq!(
        lengths(std::slice::from_ref(&balanced), "at rest"),
        [max_steps]
    );
    assert_eq!(
        lengths(std::slice::from_ref(&one_step), "beyond the limit"),
        [1]
    );
    let early_length = lengths(std::slice::from_ref(&early), "early failure")[0];
    assert!(early_length > 1 && early_length < 100, "{early_length}");
    for count in [1, 7, 8, 9, 16, 17, 33] {
        // All lanes end at once: on the first step, early, and at the time limit.
        for start in [&one_step, &early, &balanced] {
            let same = vec![start.clone(); count];
            lengths(&same, &format!("{count} alike"));
        }
        // One lane survives the others, wherever it is, and the others are refilled
        // with episodes of one step while it runs.
        for survivor in 0..count {
            let mut starts = vec![one_step.clone(); count];
            starts[survivor] = balanced.clone();
            let got = lengths(&starts, &format!("{count}, survivor {survivor}"));
            assert_eq!(got[survivor], max_steps);
        }
        // Lengths alternating between one step, an early failure and the time limit.
        let mixed: Vec<Conditions> = (0..count)
            .map(|i| [&one_step, &early, &balanced][i % 3].clone())
            .collect();
        lengths(&mixed, &format!("{count} mixed"));
    }
}

/// Drives every lane with its own constant action, the lane's index into `actions`.
struct ConstantActions<S: Simd> {
    actions: [Lanes<S>; 1],
}

impl<S: Simd> LaneController<S> for ConstantActions<S> {
    fn reset_lane(&mut self, _: usize) {}

    fn step(&mut self, _: &[Lanes<S>], _: Mask<S>) -> &[Lanes<S>] {
        &self.actions
    }
}

/// The start states and actions of the golden trajectories' three cases
/// (tests/data/dpole_reference.txt, also checked against the scalar path in
/// the double_pole module).
const GOLDEN: [(State, f64); 3] = [
    ([0.0, 0.0, 0.07, 0.0, 0.0, 0.0], 0.0),
    ([0.1, -0.2, 0.05, 0.1, -0.03, 0.02], 0.5),
    ([1.0, 0.5, -0.08, 0.1, 0.09, -0.1], -1.0),
];

/// Every state of the golden trajectories' episodes, through the lanes of one backend.
struct GoldenLanes<'a>(&'a DoublePole);

impl Kernel for GoldenLanes<'_> {
    type Output = Vec<Vec<State>>;

    #[inline(always)]
    fn run<S: Simd>(self, simd: S) -> Vec<Vec<State>> {
        let starts: Vec<Conditions> = GOLDEN
            .iter()
            .map(|(start, _)| Conditions {
                values: start.to_vec(),
                episode_seed: 0,
            })
            .collect();
        let mut actions = Lanes::splat(simd, 0.0);
        for (lane, (_, action)) in GOLDEN.iter().enumerate() {
            actions.set(lane, *action);
        }
        let mut controller = ConstantActions { actions: [actions] };
        let mut states = vec![Vec::new(); GOLDEN.len()];
        let mut scores = [0.0; GOLDEN.len()];
        self.0
            .score_lanes_watched(simd, &mut controller, &starts, &mut scores, |i, s| {
                states[i].push(*s)
            });
        states
    }
}

/// A scalar controller with a constant action.
struct Constant([f64; 1]);

impl Controller for Constant {
    fn reset(&mut self) {}

    fn step(&mut self, _: &[f64]) -> &[f64] {
        &self.0
    }
}

#[test]
fn the_golden_trajectories_come_out_of_every_backend() {
    let pole = pole_of(DoublePoleVariant::Extended);
    // The reference file's final rows: each case fails on this step.
    let golden_ends = [37, 14, 10];
    for (isa, width) in Isa::available()
        .into_iter()
        .flat_map(|isa| isa.widths().iter().map(move |&width| (isa, width)))
    {
        let lanes = isa.run_at(width, GoldenLanes(&pole));
        for (case, (start, action)) in GOLDEN.iter().enumerate() {
            let mut scalar = Vec::new();
            let trace = scalar_trace(&pole, &mut Constant([*action]), *start, |s| {
                scalar.push(canonical(s))
            });
            let lane: Vec<[u64; 6]> = lanes[case].iter().map(canonical).collect();
            assert_eq!(lane, scalar, "{} {width:?} case {case}", isa.name());
            assert_eq!(
                trace.steps, golden_ends[case],
                "case {case} fails where the file says"
            );
        }
    }
}

/// The double pole scored one episode at a time by the scalar path: the reference.
struct ScalarDoublePole(DoublePole);

impl Problem for ScalarDoublePole {
    fn variation_space(&self) -> &VariationSpace {
        self.0.variation_space()
    }

    fn observation_size(&self) -> usize {
        self.0.observation_size()
    }

    fn action_size(&self) -> usize {
        self.0.action_size()
    }

    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        let mut controller = candidate.controller();
        for (score, c) in scores.iter_mut().zip(conditions) {
            controller.reset();
            *score = self.0.run(controller.as_mut(), start_of(c)).score;
        }
        Ok(())
    }
}

/// The default run (shortened) writes the same files through the lockstep episodes as
/// through the scalar ones, on one thread and on two.
#[test]
fn a_run_writes_the_same_files_as_with_scalar_episodes() {
    for threads in [1, 2] {
        let overrides = [
            "method.budget=150000".to_string(),
            format!("run.threads={threads}"),
        ];
        let experiment = Experiment::load("", "test", &overrides).unwrap();
        let ProblemConfig::DoublePole(config) = &experiment.file.problem else {
            panic!("the default problem is the double pole");
        };
        let scalar = ScalarDoublePole(DoublePole::new(config));
        let (lockstep_dir, scalar_dir) =
            (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        Run::new(&experiment).run(lockstep_dir.path()).unwrap();
        Run::new(&experiment)
            .problem(&scalar)
            .run(scalar_dir.path())
            .unwrap();
        for name in ["best.json", "generations.csv", "config.toml"] {
            let read = |dir: &Path| std::fs::read_to_string(dir.join(name)).unwrap();
            assert_eq!(
                read(lockstep_dir.path()),
                read(scalar_dir.path()),
                "{name} on {threads} threads"
            );
        }
    }
}
