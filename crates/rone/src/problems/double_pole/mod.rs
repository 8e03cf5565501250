//! Double-pole balancing: a cart on a track with two poles hinged side by side, in the
//! form of Wieland (1991) with the constants of the paper's lab code (spec:
//! double-pole.md).
//!
//! Variants:
//! - `extended` (the paper's section 2.1, the default): second pole half of the first
//!   (0.05 kg, half-length 0.25 m), observations without velocities
//!   `(x/4.8, θ1/0.52, θ2/0.52)`, every episode from a varied initial state.
//! - `classic-markov`: second pole 1/10 of the first (0.01 kg, 0.05 m), observations with
//!   velocities `(x/4.8, ẋ/2, θ1/0.52, θ̇1/2, θ2/0.52, θ̇2/2)`.
//! - `classic-nonmarkov`: the classic second pole, observations without velocities.
//!
//! Where the paper's text and the authors' code disagree the defaults follow the code,
//! and the text's values are options: `pole1_mass = 0.5` (code: 0.1) and
//! `theta1_range = 0.0472` (code: 0.10472 for both poles).
//!
//! Physics, per pole i: `t_i = μp·θ̇_i/(m_i l_i)`,
//! `F̃_i = m_i l_i θ̇_i² sin θ_i + ¾ m_i cos θ_i (t_i + g sin θ_i)`,
//! `m̃_i = m_i (1 − ¾ cos² θ_i)`; `ẍ = (F + F̃_1 + F̃_2)/(M + m̃_1 + m̃_2)`,
//! `θ̈_i = −(3/(4 l_i))(ẍ cos θ_i + g sin θ_i + t_i)`, with g = −9.8 and no cart friction
//! (the reference codes define μc but never use it). Each control step is two classical
//! RK4 steps of τ = 0.01 s; the force is 10·a for the controller's tanh output a.
//! Observations and actions pass through `f32`, as in the reference code; the state is
//! `f64`. sin and cos come from the pure-Rust `libm` (a port of musl's), not the system's
//! C library, whose results can differ in the last bit between machines (glibc picks
//! its code path by processor): an episode is then the same on every machine. An episode lasts up to 1000 steps and fails when `|x| > 2.4` or either
//! `|θ| > 0.628329` rad (36°); each step scores 1, the failing step 0, and the episode's
//! score is the balanced steps over the maximum.

mod lockstep;

pub use lockstep::LaneState;

use crate::lanes::Isa;
use crate::net::Controller;
use crate::problems::{Candidate, EpisodeError, NoReplay, Problem, ProblemSection};
use crate::validate::{Allowed, InvalidKey, first_outside};
use crate::variation::{Conditions, Parameter, VariationSpace};
use serde::{Deserialize, Serialize};

/// Which double-pole problem.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoublePoleVariant {
    /// The paper's extended non-Markovian problem.
    #[default]
    Extended,
    /// The classic problem with velocity inputs (DPV's physics).
    ClassicMarkov,
    /// The classic problem without velocity inputs (DPNV's physics).
    ClassicNonmarkov,
}

/// Every constant of the double pole; the `[problem]` section of an experiment file.
/// Fields left out take the defaults of the authors' code; the three marked "by variant"
/// take the variant's value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoublePoleConfig {
    /// The variant (default `extended`).
    pub variant: DoublePoleVariant,
    /// Cart mass M in kg (1.0).
    pub cart_mass: f64,
    /// Mass of pole 1 in kg (0.1; the paper's text says 0.5).
    pub pole1_mass: f64,
    /// Half-length of pole 1 in m (0.5).
    pub pole1_half_length: f64,
    /// Mass of pole 2 in kg (by variant: 0.05 extended, 0.01 classic).
    pub pole2_mass: Option<f64>,
    /// Half-length of pole 2 in m (by variant: 0.25 extended, 0.05 classic).
    pub pole2_half_length: Option<f64>,
    /// Hinge friction μp (2e-6).
    pub hinge_friction: f64,
    /// Gravity g in m/s², negative (−9.8).
    pub gravity: f64,
    /// Force in N for a full action (10).
    pub force: f64,
    /// RK4 step τ in s (0.01).
    pub tau: f64,
    /// RK4 steps per control step (2).
    pub substeps: u32,
    /// Control steps of a full episode (1000).
    pub max_steps: u32,
    /// The track's half-length in m: the episode fails beyond it (2.4).
    pub track_limit: f64,
    /// The largest pole angle in rad before failure (0.628329, 36°).
    pub angle_limit: f64,
    /// Whether the controller observes the velocities (by variant: only `classic-markov`).
    pub velocity_inputs: Option<bool>,
    /// Initial x uniform in ±this, m (1.944).
    pub x_range: f64,
    /// Initial ẋ uniform in ±this, m/s (1.215).
    pub x_dot_range: f64,
    /// Initial θ1 uniform in ±this, rad (0.10472; the paper's text says 0.0472).
    pub theta1_range: f64,
    /// Initial θ̇1 uniform in ±this, rad/s (0.135088).
    pub theta1_dot_range: f64,
    /// Initial θ2 uniform in ±this, rad (0.10472).
    pub theta2_range: f64,
    /// Initial θ̇2 uniform in ±this, rad/s (0.135088).
    pub theta2_dot_range: f64,
}

impl Default for DoublePoleConfig {
    fn default() -> Self {
        DoublePoleConfig {
            variant: DoublePoleVariant::Extended,
            cart_mass: 1.0,
            pole1_mass: 0.1,
            pole1_half_length: 0.5,
            pole2_mass: None,
            pole2_half_length: None,
            hinge_friction: 0.000002,
            gravity: -9.8,
            force: 10.0,
            tau: 0.01,
            substeps: 2,
            max_steps: 1000,
            track_limit: 2.4,
            angle_limit: 0.628329,
            velocity_inputs: None,
            x_range: 1.944,
            x_dot_range: 1.215,
            theta1_range: 0.10472,
            theta1_dot_range: 0.135088,
            theta2_range: 0.10472,
            theta2_dot_range: 0.135088,
        }
    }
}

impl DoublePoleConfig {
    /// The defaults of `variant`.
    pub fn for_variant(variant: DoublePoleVariant) -> Self {
        DoublePoleConfig {
            variant,
            ..Self::default()
        }
        .resolved()
    }
}

impl ProblemSection for DoublePoleConfig {
    const NAME: &'static str = "double-pole";
    type Problem = DoublePole;

    fn build(&self) -> DoublePole {
        DoublePole::new(self)
    }

    /// The defaults of its variant.
    fn defaults(&self) -> Option<Self> {
        Some(Self::for_variant(self.variant))
    }

    /// The same configuration with the variant's values filled in.
    fn resolved(&self) -> Self {
        let classic = self.variant != DoublePoleVariant::Extended;
        DoublePoleConfig {
            pole2_mass: Some(self.pole2_mass.unwrap_or(if classic { 0.01 } else { 0.05 })),
            pole2_half_length: Some(self.pole2_half_length.unwrap_or(if classic {
                0.05
            } else {
                0.25
            })),
            velocity_inputs: Some(
                self.velocity_inputs
                    .unwrap_or(self.variant == DoublePoleVariant::ClassicMarkov),
            ),
            ..self.clone()
        }
    }

    /// Checks every constant; on failure names the key and what is allowed.
    fn validate(&self) -> Result<(), InvalidKey> {
        let r = self.resolved();
        let positive = [
            ("cart_mass", r.cart_mass),
            ("pole1_mass", r.pole1_mass),
            ("pole1_half_length", r.pole1_half_length),
            ("pole2_mass", r.pole2_mass.unwrap_or_default()),
            ("pole2_half_length", r.pole2_half_length.unwrap_or_default()),
            ("tau", r.tau),
            ("track_limit", r.track_limit),
            ("angle_limit", r.angle_limit),
        ];
        first_outside(&positive, Allowed::Positive)?;
        let non_negative = [
            ("hinge_friction", r.hinge_friction),
            ("force", r.force),
            ("x_range", r.x_range),
            ("x_dot_range", r.x_dot_range),
            ("theta1_range", r.theta1_range),
            ("theta1_dot_range", r.theta1_dot_range),
            ("theta2_range", r.theta2_range),
            ("theta2_dot_range", r.theta2_dot_range),
        ];
        first_outside(&non_negative, Allowed::NonNegative)?;
        if !r.gravity.is_finite() {
            return Err(InvalidKey::new(
                "gravity",
                r.gravity.to_string(),
                "a finite number (−9.8 in the reference)",
            ));
        }
        if !(1..=1000).contains(&r.substeps) {
            return Err(InvalidKey::new(
                "substeps",
                r.substeps.to_string(),
                "from 1 to 1000",
            ));
        }
        if !(1..=10_000_000).contains(&r.max_steps) {
            return Err(InvalidKey::new(
                "max_steps",
                r.max_steps.to_string(),
                "from 1 to 10000000 control steps",
            ));
        }
        Ok(())
    }
}

/// The cart-pole state `(x, ẋ, θ1, θ̇1, θ2, θ̇2)` in SI units.
pub type State = [f64; 6];

/// What one episode did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Control steps balanced (the failing step not included).
    pub balanced: u32,
    /// Control steps simulated, the failing one included.
    pub steps: u32,
    /// The episode's score, balanced / max_steps.
    pub score: f64,
}

/// The double-pole problem, ready to run episodes.
#[derive(Clone, Debug)]
pub struct DoublePole {
    config: DoublePoleConfig,
    masses: [f64; 2],
    half_lengths: [f64; 2],
    velocity_inputs: bool,
    space: VariationSpace,
    divisions: lockstep::Divisions,
}

impl DoublePole {
    /// The problem described by `config` (validated by the caller).
    pub fn new(config: &DoublePoleConfig) -> Self {
        let config = config.resolved();
        let masses = [config.pole1_mass, config.pole2_mass.unwrap_or_default()];
        let half_lengths = [
            config.pole1_half_length,
            config.pole2_half_length.unwrap_or_default(),
        ];
        let ranges = [
            ("x", config.x_range),
            ("x_dot", config.x_dot_range),
            ("theta1", config.theta1_range),
            ("theta1_dot", config.theta1_dot_range),
            ("theta2", config.theta2_range),
            ("theta2_dot", config.theta2_dot_range),
        ];
        let space = VariationSpace {
            parameters: ranges
                .iter()
                .map(|&(name, r)| Parameter {
                    name: name.into(),
                    low: -r,
                    high: r,
                })
                .collect(),
        };
        let velocity_inputs = config.velocity_inputs.unwrap_or_default();
        DoublePole {
            config,
            masses,
            half_lengths,
            velocity_inputs,
            space,
            divisions: lockstep::Divisions::new(masses, half_lengths),
        }
    }

    /// The state derivative for a force `force` in N (Wieland's equations, module docs),
    /// summed in the equations' order: `(F + F̃_1 + F̃_2) / (M + m̃_1 + m̃_2)`.
    #[inline]
    fn derivatives(&self, force: f64, s: &State) -> State {
        let g = self.config.gravity;
        let mu_p = self.config.hinge_friction;
        // For pole i: sin θ_i, cos θ_i, t_i, F̃_i and m̃_i.
        let pole = |i: usize| {
            let (m, l) = (self.masses[i], self.half_lengths[i]);
            let (theta, theta_dot) = (s[2 + 2 * i], s[3 + 2 * i]);
            let (sin, cos) = libm::sincos(theta);
            let t = mu_p * theta_dot / (m * l);
            let effective_force =
                m * l * theta_dot * theta_dot * sin + 0.75 * m * cos * (t + g * sin);
            let effective_mass = m * (1.0 - 0.75 * cos * cos);
            (sin, cos, t, effective_force, effective_mass)
        };
        let (p1, p2) = (pole(0), pole(1));
        let x_acc = (force + p1.3 + p2.3) / (self.config.cart_mass + p1.4 + p2.4);
        let theta_acc = |(sin, cos, t, ..): (f64, f64, f64, f64, f64), l: f64| {
            -0.75 * (x_acc * cos + g * sin + t) / l
        };
        [
            s[1],
            x_acc,
            s[3],
            theta_acc(p1, self.half_lengths[0]),
            s[5],
            theta_acc(p2, self.half_lengths[1]),
        ]
    }

    /// One classical RK4 step of τ, summed in the reference code's order.
    fn rk4(&self, force: f64, y: &State) -> State {
        let tau = self.config.tau;
        let (half, sixth) = (tau * 0.5, tau / 6.0);
        let along = |d: &State, h: f64| -> State { std::array::from_fn(|i| y[i] + h * d[i]) };
        let k1 = self.derivatives(force, y);
        let k2 = self.derivatives(force, &along(&k1, half));
        let k3 = self.derivatives(force, &along(&k2, half));
        let k4 = self.derivatives(force, &along(&k3, tau));
        std::array::from_fn(|i| y[i] + sixth * (k1[i] + k4[i] + 2.0 * (k2[i] + k3[i])))
    }

    /// Advances `state` by one control step under the action `action` in [−1, 1].
    pub fn step(&self, state: &mut State, action: f64) {
        let force = self.config.force * f64::from(action as f32);
        for _ in 0..self.config.substeps {
            *state = self.rk4(force, state);
        }
    }

    /// Control steps of a full episode.
    pub fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// Whether `state` is outside the limits; a non-finite state always is.
    pub fn failed(&self, s: &State) -> bool {
        let angle = self.config.angle_limit;
        !(s[0].abs() <= self.config.track_limit && s[2].abs() <= angle && s[4].abs() <= angle)
    }

    /// Writes the controller's observation of `s` into `obs`.
    pub fn observe(&self, s: &State, obs: &mut [f64]) {
        for (o, &(component, scale)) in obs.iter_mut().zip(self.observed()) {
            *o = f64::from((s[component] / scale) as f32);
        }
    }

    /// What the controller observes: each input's state component and the scale it is
    /// divided by, with or without the velocities.
    fn observed(&self) -> &'static [(usize, f64)] {
        if self.velocity_inputs {
            &[(0, 4.8), (1, 2.0), (2, 0.52), (3, 2.0), (4, 0.52), (5, 2.0)]
        } else {
            &[(0, 4.8), (2, 0.52), (4, 0.52)]
        }
    }

    /// Runs one episode of `controller` (already reset) from `start`.
    pub fn run<C: Controller + ?Sized>(&self, controller: &mut C, start: State) -> Outcome {
        self.run_watched(controller, start, |_, _| {})
    }

    /// [`DoublePole::run`], calling `watch` with the state after every step and whether
    /// the poles fell in it (the state of a failing step is the episode's last).
    pub fn run_watched<C: Controller + ?Sized>(
        &self,
        controller: &mut C,
        start: State,
        mut watch: impl FnMut(&State, bool),
    ) -> Outcome {
        let mut state = start;
        let mut obs = [0.0; 6];
        let obs = &mut obs[..self.observation_size()];
        let max_steps = self.config.max_steps;
        let mut balanced = 0;
        let mut steps = 0;
        while steps < max_steps {
            self.observe(&state, obs);
            let action = controller.step(obs)[0];
            self.step(&mut state, action);
            steps += 1;
            let failed = self.failed(&state);
            watch(&state, failed);
            if failed {
                break;
            }
            balanced += 1;
        }
        Outcome {
            balanced,
            steps,
            score: f64::from(balanced) / f64::from(max_steps),
        }
    }
}

impl Problem for DoublePole {
    fn variation_space(&self) -> &VariationSpace {
        &self.space
    }

    fn observation_size(&self) -> usize {
        self.observed().len()
    }

    fn action_size(&self) -> usize {
        1
    }

    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        self.score_on(Isa::widest(), candidate, conditions, scores);
        Ok(())
    }

    /// Eight episodes per lane of the widest vectors (16 lanes), so that lanes whose
    /// episode fails early are refilled and few lanes idle at a block's end.
    fn block_size(&self) -> usize {
        128
    }

    /// The track, the poles' lengths, and per step the cart's position and the two
    /// poles' angles.
    fn replay<'c>(
        &self,
        make: &dyn Fn() -> Box<dyn Controller + 'c>,
        conditions: &Conditions,
    ) -> Result<serde_json::Value, NoReplay> {
        let v = &conditions.values;
        let start = [v[0], v[1], v[2], v[3], v[4], v[5]];
        let mut frames = vec![serde_json::json!([start[0], start[2], start[4]])];
        let outcome = self.run_watched(make().as_mut(), start, |s, failed| {
            if !failed {
                frames.push(serde_json::json!([s[0], s[2], s[4]]));
            }
        });
        Ok(serde_json::json!({
            "kind": "double-pole",
            "dt": self.config.tau * f64::from(self.config.substeps),
            "track": self.config.track_limit,
            "poles": [2.0 * self.half_lengths[0], 2.0 * self.half_lengths[1]],
            "score": outcome.score,
            "frames": frames,
        }))
    }
}
