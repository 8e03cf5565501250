//! Swarm foraging (the paper's section 2.3): ten marXbot robots with one controller
//! collect food and bring it to a nest while their energy runs out outside it, in a 2D
//! kinematic simulation like the paper's lab simulator (spec: swarm-foraging.md).
//!
//! [`world`]: the arena, nest, food, robots and the rules of a step; [`senses`]: the
//! controller's inputs (infrared, camera, ground, energy).

pub mod senses;
pub mod world;

use crate::net::Controller;
use crate::problems::{Candidate, EpisodeError, NoReplay, Problem, ProblemSection};
use crate::seed::stream;
use crate::validate::{Allowed, InvalidKey, first_outside};
use crate::variation::{Conditions, Parameter, VariationSpace};
use rand::RngExt as _;
use rand::seq::SliceRandom as _;
use senses::{INPUTS, Scratch};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use world::{World, WorldParams};

/// The controller's outputs: left and right wheel, front (red) and rear (blue) LEDs.
pub const OUTPUTS: usize = 4;

/// The `[problem]` section of a swarm experiment (`name = "swarm-foraging"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwarmConfig {
    /// Robots, all with the same controller (10).
    pub robots: u32,
    /// The arena's side, m (5).
    pub arena: f64,
    /// The nest's diameter, m (0.8).
    pub nest_diameter: f64,
    /// The least distance from the nest's edge to a wall, m (1).
    pub nest_margin: f64,
    /// The side of the square around the nest where the robots start, m (1).
    pub start_square: f64,
    /// A robot's diameter, m (0.34).
    pub robot_diameter: f64,
    /// Distance between the wheels, m (0.104).
    pub axle: f64,
    /// Top wheel speed, m/s (0.5, the lab simulator's for foraging).
    pub top_speed: f64,
    /// Steps of 100 ms per episode (1000).
    pub steps: u32,
    /// Items a robot can carry (left out: any number, as the lab code).
    pub capacity: Option<u32>,
}

impl Default for SwarmConfig {
    fn default() -> Self {
        SwarmConfig {
            robots: 10,
            arena: 5.0,
            nest_diameter: 0.8,
            nest_margin: 1.0,
            start_square: 1.0,
            robot_diameter: 0.34,
            axle: 0.104,
            top_speed: 0.5,
            steps: 1000,
            capacity: None,
        }
    }
}

impl SwarmConfig {
    /// Places for robots' centres in the start square (offsets from the nest's centre)
    /// that surely fit: a hexagonal lattice of robots touching, from one corner, then
    /// stretched to fill the square (which only parts them further).
    fn start_places(&self) -> Vec<(f64, f64)> {
        let (d, side) = (self.robot_diameter, self.start_square);
        let half = side / 2.0;
        let row_gap = d * 3f64.sqrt() / 2.0;
        let rows = (side / row_gap + 1e-9).floor() as usize + 1;
        let mut places = Vec::new();
        for row in 0..rows {
            let shift = if row % 2 == 1 { d / 2.0 } else { 0.0 };
            let per_row = ((side - shift) / d + 1e-9).floor() as usize + 1;
            for k in 0..per_row {
                places.push((shift + d * k as f64, row_gap * row as f64));
            }
        }
        let extent = |f: fn(&(f64, f64)) -> f64| places.iter().map(f).fold(0.0, f64::max);
        let (wide, tall) = (extent(|p| p.0), extent(|p| p.1));
        let stretch = |v: f64, extent: f64| if extent > 0.0 { v * side / extent } else { v };
        places
            .iter()
            .map(|&(x, y)| (-half + stretch(x, wide), -half + stretch(y, tall)))
            .collect()
    }

    /// The world's constants.
    fn world_params(&self) -> WorldParams {
        WorldParams {
            arena: self.arena,
            nest_radius: self.nest_diameter / 2.0,
            robot_radius: self.robot_diameter / 2.0,
            axle: self.axle,
            top_speed: self.top_speed,
            capacity: self.capacity,
            ..WorldParams::default()
        }
    }
}

/// The swarm-foraging problem: one controller copied into every robot, each copy with
/// its own state; the score of an episode is the items released in the nest.
///
/// The variation space: the nest's centre (x, y, uniform where its edge is at least
/// `nest_margin` from the walls), then for each robot its offset from the nest's centre
/// (x, y, uniform in the start square) and heading (uniform in [0, 2π)). A robot that
/// would overlap one placed before it is drawn again, from the condition's own episode
/// seed, until it fits; should that take 1,000 draws (ten discs of 0.34 m with centres in
/// a 1 m square come close to jamming), all the robots take places of a hexagonal
/// lattice of touching robots in the start square instead, in an order drawn from the
/// seed. A condition always gives the same start. The start square bounds the robots'
/// centres.
#[derive(Clone, Debug)]
pub struct SwarmForaging {
    config: SwarmConfig,
    space: VariationSpace,
}

impl SwarmForaging {
    /// The problem of `config` (validated by the experiment's loading).
    pub fn new(config: &SwarmConfig) -> Self {
        let nest_low = config.nest_margin + config.nest_diameter / 2.0;
        let half = config.start_square / 2.0;
        let parameter = |name: String, low, high| Parameter { name, low, high };
        let mut parameters = vec![
            parameter("nest_x".into(), nest_low, config.arena - nest_low),
            parameter("nest_y".into(), nest_low, config.arena - nest_low),
        ];
        for k in 0..config.robots {
            parameters.push(parameter(format!("robot{k}_x"), -half, half));
            parameters.push(parameter(format!("robot{k}_y"), -half, half));
            parameters.push(parameter(format!("robot{k}_heading"), 0.0, TAU));
        }
        SwarmForaging {
            config: config.clone(),
            space: VariationSpace { parameters },
        }
    }

    /// The world at the start of the episode of `conditions`.
    pub fn start(&self, conditions: &Conditions) -> World {
        let v = &conditions.values;
        let nest = (v[0], v[1]);
        let d = self.config.robot_diameter;
        let half = self.config.start_square / 2.0;
        let mut rng = stream(conditions.episode_seed, "swarm-start", 0);
        let mut poses: Vec<(f64, f64, f64)> = Vec::with_capacity(self.config.robots as usize);
        let free = |poses: &[(f64, f64, f64)], x: f64, y: f64| {
            poses
                .iter()
                .all(|p| (p.0 - x).powi(2) + (p.1 - y).powi(2) >= d * d)
        };
        for k in 0..self.config.robots as usize {
            let (mut dx, mut dy) = (v[2 + 3 * k], v[3 + 3 * k]);
            let heading = v[4 + 3 * k];
            let mut draws = 0;
            while !free(&poses, nest.0 + dx, nest.1 + dy) && draws < 1000 {
                dx = rng.random_range(-half..=half);
                dy = rng.random_range(-half..=half);
                draws += 1;
            }
            if !free(&poses, nest.0 + dx, nest.1 + dy) {
                // Jammed (discs this dense can leave no room for the last ones): every
                // robot takes a place of the lattice instead, in a random order.
                let mut places = self.config.start_places();
                places.shuffle(&mut rng);
                poses = places
                    .iter()
                    .zip(v[4..].iter().step_by(3))
                    .map(|(&(a, b), &heading)| (nest.0 + a, nest.1 + b, heading))
                    .collect();
                break;
            }
            poses.push((nest.0 + dx, nest.1 + dy, heading));
        }
        World::new(self.config.world_params(), nest, &poses)
    }

    /// Runs the episode of `conditions` with one copy of `controller` per robot (from
    /// `make`), calling `watch` with the world at the start and after every step;
    /// returns the items released.
    pub fn episode<'c>(
        &self,
        make: &dyn Fn() -> Box<dyn Controller + 'c>,
        conditions: &Conditions,
        watch: &mut dyn FnMut(&World),
    ) -> f64 {
        let mut world = self.start(conditions);
        let n = world.robots.len();
        let mut controllers: Vec<Box<dyn Controller + 'c>> = (0..n).map(|_| make()).collect();
        let mut wheels = vec![(0.0, 0.0); n];
        let mut leds = vec![(false, false); n];
        let mut scratch = Scratch::default();
        watch(&world);
        for _ in 0..self.config.steps {
            for (i, controller) in controllers.iter_mut().enumerate() {
                let inputs: [f64; INPUTS] = senses::inputs(&world, i, &mut scratch);
                let out = controller.step(&inputs);
                wheels[i] = (out[0], out[1]);
                leds[i] = (out[2] > 0.0, out[3] > 0.0);
            }
            world.step(&wheels, &leds);
            watch(&world);
        }
        f64::from(world.released)
    }
}

impl ProblemSection for SwarmConfig {
    const NAME: &'static str = "swarm-foraging";
    type Problem = SwarmForaging;

    fn build(&self) -> SwarmForaging {
        SwarmForaging::new(self)
    }

    fn defaults(&self) -> Option<Self> {
        Some(Self::default())
    }

    /// The first key with an invalid value.
    fn validate(&self) -> Result<(), InvalidKey> {
        let positive = [
            ("arena", self.arena),
            ("nest_diameter", self.nest_diameter),
            ("robot_diameter", self.robot_diameter),
            ("axle", self.axle),
            ("top_speed", self.top_speed),
        ];
        first_outside(&positive, Allowed::Positive)?;
        let non_negative = [
            ("nest_margin", self.nest_margin),
            ("start_square", self.start_square),
        ];
        first_outside(&non_negative, Allowed::NonNegative)?;
        if !(1..=1000).contains(&self.robots) {
            return Err(InvalidKey::new(
                "robots",
                self.robots.to_string(),
                "from 1 to 1000 robots",
            ));
        }
        if !(1..=10_000_000).contains(&self.steps) {
            return Err(InvalidKey::new(
                "steps",
                self.steps.to_string(),
                "from 1 to 10000000 steps",
            ));
        }
        if self.arena < self.nest_diameter + 2.0 * self.nest_margin {
            return Err(InvalidKey::new(
                "nest_diameter",
                self.nest_diameter.to_string(),
                format!(
                    "a nest that fits {} m from the walls of a {} m arena (at most {} m)",
                    self.nest_margin,
                    self.arena,
                    self.arena - 2.0 * self.nest_margin
                ),
            ));
        }
        let places = self.start_places().len();
        if self.robots as usize > places {
            return Err(InvalidKey::new(
                "robots",
                self.robots.to_string(),
                format!(
                    "robots that fit, not overlapping, in the {} m start square around the nest \
                     (at most {} robots of {} m)",
                    self.start_square, places, self.robot_diameter
                ),
            ));
        }
        let reach = self.start_square / 2.0 + self.robot_diameter / 2.0;
        if reach > self.nest_margin + self.nest_diameter / 2.0 {
            return Err(InvalidKey::new(
                "start_square",
                self.start_square.to_string(),
                "a start square whose robots stay inside the arena wherever the nest is",
            ));
        }
        Ok(())
    }
}

impl Problem for SwarmForaging {
    fn variation_space(&self) -> &VariationSpace {
        &self.space
    }

    fn observation_size(&self) -> usize {
        INPUTS
    }

    fn action_size(&self) -> usize {
        OUTPUTS
    }

    fn score(
        &self,
        candidate: Candidate<'_>,
        conditions: &[Conditions],
        scores: &mut [f64],
    ) -> Result<(), EpisodeError> {
        for (score, condition) in scores.iter_mut().zip(conditions) {
            *score = self.episode(&|| candidate.controller(), condition, &mut |_| {});
        }
        Ok(())
    }

    /// The arena, the nest, and per step every robot's pose, LEDs, load and energy, the
    /// cells emptied in that step and the items released so far.
    fn replay<'c>(
        &self,
        make: &dyn Fn() -> Box<dyn Controller + 'c>,
        conditions: &Conditions,
    ) -> Result<serde_json::Value, NoReplay> {
        let mut frames = Vec::with_capacity(self.config.steps as usize + 1);
        let mut food: Option<Vec<bool>> = None;
        let score = self.episode(make, conditions, &mut |world| {
            let eaten: Vec<usize> = match &food {
                Some(before) => (0..before.len())
                    .filter(|&c| before[c] && !world.food[c])
                    .collect(),
                None => Vec::new(),
            };
            food = Some(world.food.clone());
            let robots: Vec<serde_json::Value> = world
                .robots
                .iter()
                .map(|r| {
                    serde_json::json!([
                        r.x,
                        r.y,
                        r.heading,
                        r.front_led,
                        r.rear_led,
                        r.carried,
                        r.energy
                    ])
                })
                .collect();
            frames.push(serde_json::json!({
                "robots": robots, "eaten": eaten, "released": world.released
            }));
        });
        let params = self.config.world_params();
        Ok(serde_json::json!({
            "kind": "swarm-foraging",
            "arena": params.arena,
            "cell": params.cell,
            "nest": [conditions.values[0], conditions.values[1]],
            "nest_radius": params.nest_radius,
            "robot_radius": params.robot_radius,
            "dt": params.dt,
            "score": score,
            "frames": frames,
        }))
    }
}
