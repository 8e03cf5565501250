//! The swarm's world: a walled square arena, a nest, a grid of food cells and
//! differential-drive disc robots, stepped kinematically as the paper's lab simulator
//! does (no rigid-body engine).
//!
//! Rules, every step of `dt` (0.1 s):
//! - Each robot in index order moves by its wheel speeds (midpoint rule: it turns half
//!   its rotation, advances, turns the other half). A move that would overlap a wall or
//!   another robot (at that robot's current pose) is undone: the robot keeps its pose
//!   for this step.
//! - A robot whose centre is in the nest has energy 1; outside, its energy drops by
//!   `energy_drop` (0.01) a step, down to 0.
//! - A robot with energy above 0 whose centre enters a cell that still holds food takes
//!   it (up to `capacity`, unlimited by default as in the lab code).
//! - A robot whose centre enters the nest releases everything it carries: the swarm's
//!   score is the items released.
//!
//! The arena spans [0, side]² with its walls on the edges; cell (i, j) spans
//! [i·cell, (i+1)·cell) × [j·cell, (j+1)·cell).

/// The world's constants (the `[problem]` keys of the swarm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldParams {
    /// The arena's side, m (5).
    pub arena: f64,
    /// The nest's radius, m (0.4).
    pub nest_radius: f64,
    /// A robot's radius, m (0.17).
    pub robot_radius: f64,
    /// Distance between the wheels, m (0.104).
    pub axle: f64,
    /// Top wheel speed, m/s (0.5).
    pub top_speed: f64,
    /// Step, s (0.1).
    pub dt: f64,
    /// Side of a food cell, m (0.25).
    pub cell: f64,
    /// Energy lost per step outside the nest (0.01).
    pub energy_drop: f64,
    /// Items a robot can carry (none: any number).
    pub capacity: Option<u32>,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            arena: 5.0,
            nest_radius: 0.4,
            robot_radius: 0.17,
            axle: 0.104,
            top_speed: 0.5,
            dt: 0.1,
            cell: 0.25,
            energy_drop: 0.01,
            capacity: None,
        }
    }
}

/// One robot's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robot {
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Heading, rad (0 along +x, counter-clockwise).
    pub heading: f64,
    /// Energy, 0…1.
    pub energy: f64,
    /// Items carried.
    pub carried: u32,
    /// Whether its front LEDs are on (red).
    pub front_led: bool,
    /// Whether its rear LEDs are on (blue).
    pub rear_led: bool,
}

/// The world during an episode.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// The constants.
    pub params: WorldParams,
    /// The nest's centre, m.
    pub nest: (f64, f64),
    /// The robots.
    pub robots: Vec<Robot>,
    /// Whether each cell (row-major, `cells_per_side`²) still holds its item.
    pub food: Vec<bool>,
    /// Items released in the nest so far.
    pub released: u32,
}

impl World {
    /// A world with food in every cell and the robots at `poses` (x, y, heading), each
    /// with energy 1, carrying nothing, LEDs off.
    pub fn new(params: WorldParams, nest: (f64, f64), poses: &[(f64, f64, f64)]) -> Self {
        let cells = (params.arena / params.cell).round() as usize;
        World {
            nest,
            robots: poses
                .iter()
                .map(|&(x, y, heading)| Robot {
                    x,
                    y,
                    heading,
                    energy: 1.0,
                    carried: 0,
                    front_led: false,
                    rear_led: false,
                })
                .collect(),
            food: vec![true; cells * cells],
            released: 0,
            params,
        }
    }

    /// Cells along a side.
    pub fn cells_per_side(&self) -> usize {
        (self.params.arena / self.params.cell).round() as usize
    }

    /// The index of the cell holding (x, y), if it is in the arena.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let n = self.cells_per_side();
        let (i, j) = (
            (x / self.params.cell).floor(),
            (y / self.params.cell).floor(),
        );
        (i >= 0.0 && j >= 0.0 && (i as usize) < n && (j as usize) < n)
            .then(|| j as usize * n + i as usize)
    }

    /// Whether (x, y) is in the nest.
    pub fn in_nest(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.nest.0, y - self.nest.1);
        dx * dx + dy * dy <= self.params.nest_radius * self.params.nest_radius
    }

    /// Whether a robot of the world's radius at (x, y) would overlap a wall or a robot
    /// other than `me`.
    pub fn collides(&self, me: usize, x: f64, y: f64) -> bool {
        let r = self.params.robot_radius;
        if x < r || y < r || x > self.params.arena - r || y > self.params.arena - r {
            return true;
        }
        let reach = 2.0 * r;
        self.robots.iter().enumerate().any(|(k, o)| {
            k != me && {
                let (dx, dy) = (o.x - x, o.y - y);
                // Cull far robots before the exact test.
                dx.abs() < reach && dy.abs() < reach && dx * dx + dy * dy < reach * reach
            }
        })
    }

    /// One step: robot `i` drives with wheel commands `wheels[i]` (each −1…1, a
    /// fraction of the top speed) and sets its LEDs to `leds[i]`; then the energy, food
    /// and nest rules apply (see the module docs).
    pub fn step(&mut self, wheels: &[(f64, f64)], leds: &[(bool, bool)]) {
        let p = self.params;
        for i in 0..self.robots.len() {
            let (left, right) = wheels[i];
            let (vl, vr) = (
                left.clamp(-1.0, 1.0) * p.top_speed,
                right.clamp(-1.0, 1.0) * p.top_speed,
            );
            let (speed, turn) = ((vl + vr) / 2.0, (vr - vl) / p.axle);
            let r = self.robots[i];
            let mid = r.heading + turn * p.dt / 2.0;
            let (x, y) = (
                r.x + speed * p.dt * libm::cos(mid),
                r.y + speed * p.dt * libm::sin(mid),
            );
            if !self.collides(i, x, y) {
                let (was_in_nest, old_cell) = (self.in_nest(r.x, r.y), self.cell_of(r.x, r.y));
                let robot = &mut self.robots[i];
                robot.x = x;
                robot.y = y;
                robot.heading = (r.heading + turn * p.dt).rem_euclid(std::f64::consts::TAU);
                let robot = *robot;
                let in_nest = self.in_nest(x, y);
                let cell = self.cell_of(x, y);
                if cell != old_cell
                    && let Some(c) = cell
                    && self.food[c]
                    && robot.energy > 0.0
                    && p.capacity.is_none_or(|cap| robot.carried < cap)
                {
                    self.food[c] = false;
                    self.robots[i].carried += 1;
                }
                if in_nest && !was_in_nest {
                    self.released += self.robots[i].carried;
                    self.robots[i].carried = 0;
                }
            }
            let in_nest = self.in_nest(self.robots[i].x, self.robots[i].y);
            let robot = &mut self.robots[i];
            robot.energy = if in_nest {
                1.0
            } else {
                (robot.energy - p.energy_drop).max(0.0)
            };
            (robot.front_led, robot.rear_led) = leds[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(poses: &[(f64, f64, f64)]) -> World {
        World::new(WorldParams::default(), (2.5, 2.5), poses)
    }

    #[test]
    fn a_robot_drives_straight_and_turns_on_the_spot() {
        let mut w = world(&[(1.0, 1.0, 0.0)]);
        w.step(&[(1.0, 1.0)], &[(true, false)]);
        assert!((w.robots[0].x - 1.05).abs() < 1e-12 && w.robots[0].y == 1.0);
        assert!(w.robots[0].front_led && !w.robots[0].rear_led);
        // Opposite wheels: a turn of 2·0.5/0.104·0.1 rad in place.
        w.step(&[(-1.0, 1.0)], &[(false, false)]);
        assert!((w.robots[0].x - 1.05).abs() < 1e-12);
        assert!((w.robots[0].heading - 0.1 / 0.104).abs() < 1e-12);
    }

    #[test]
    fn moves_into_walls_or_robots_are_undone() {
        // At the wall: a robot 0.18 m from x = 0 facing it cannot move 0.05 m closer.
        let mut w = world(&[(0.18, 1.0, std::f64::consts::PI), (1.0, 1.0, 0.0)]);
        w.step(&[(1.0, 1.0), (0.0, 0.0)], &[(false, false); 2]);
        assert_eq!((w.robots[0].x, w.robots[0].y), (0.18, 1.0));
        // Two robots 0.36 m apart, face to face: the first cannot close to 0.31 m.
        let mut w = world(&[(1.0, 1.0, 0.0), (1.36, 1.0, std::f64::consts::PI)]);
        w.step(&[(1.0, 1.0), (0.0, 0.0)], &[(false, false); 2]);
        assert_eq!(w.robots[0].x, 1.0);
        // Moving away is fine.
        w.step(&[(-1.0, -1.0), (0.0, 0.0)], &[(false, false); 2]);
        assert!((w.robots[0].x - 0.95).abs() < 1e-12);
    }

    #[test]
    fn energy_food_and_release() {
        // Start in the nest, drive out along +x at 0.05 m a step.
        let mut w = world(&[(2.5, 2.5, 0.0)]);
        let forward = [(1.0, 1.0)];
        let off = [(false, false)];
        for _ in 0..21 {
            w.step(&forward, &off);
        }
        // 1.05 m later, x = 3.55: in the nest for the first 8 steps (0.4 m), energy
        // 1 − 0.01 a step for the 13 outside.
        let r = w.robots[0];
        assert!((r.x - 3.55).abs() < 1e-9);
        assert!(
            (r.energy - (1.0 - 0.01 * 13.0)).abs() < 1e-9,
            "{}",
            r.energy
        );
        // Cells entered at x = 2.75, 3.0, 3.25 and 3.5 (the first inside the nest): 4
        // items; the start cell was never entered.
        assert_eq!(r.carried, 4);
        assert_eq!(w.food.iter().filter(|f| !**f).count(), 4);
        // Back 0.75 m to x = 2.8: into the nest at x = 2.9, through emptied cells.
        for _ in 0..15 {
            w.step(&[(-1.0, -1.0)], &off);
        }
        assert_eq!((w.released, w.robots[0].carried), (4, 0));
        assert_eq!(w.robots[0].energy, 1.0);
    }

    #[test]
    fn no_energy_no_collection_and_capacity() {
        let mut w = world(&[(0.5, 0.5, 0.0)]);
        w.robots[0].energy = 0.0;
        for _ in 0..10 {
            w.step(&[(1.0, 1.0)], &[(false, false)]);
        }
        assert_eq!(w.robots[0].carried, 0);
        let mut w = World::new(
            WorldParams {
                capacity: Some(2),
                ..WorldParams::default()
            },
            (2.5, 2.5),
            &[(0.5, 0.5, 0.0)],
        );
        for _ in 0..30 {
            w.step(&[(1.0, 1.0)], &[(false, false)]);
        }
        assert_eq!(w.robots[0].carried, 2);
        assert_eq!(w.cell_of(0.1, 0.3), Some(20));
        assert_eq!(w.cell_of(5.1, 0.3), None);
    }
}
