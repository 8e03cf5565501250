//! What the module computes each robot step, free of TORCS: the controller's 12 inputs
//! from the car's state, the car's commands from the controller's 2 outputs, the
//! paper's gear rule, and the episode's measurements.
//!
//! The inputs (the paper's section 2.2), each in [0, 1]:
//!
//! | # | input | mapping |
//! |---|---|---|
//! | 0 | nearness to the left edge | 0.8·(1 − toLeft/width), clamped: 0 at the right edge, 0.8 at the left edge, above 0.8 with the car's centre beyond it (the paper's convention), 1 a quarter width beyond |
//! | 1 | nearness to the right edge | the same with toRight |
//! | 2 | angle to the track | (α + π)/2π, α = the track's heading at the car minus the car's yaw, in [−π, π]: 0.5 aligned, above 0.5 when the track turns left of the car |
//! | 3 | speed | forward speed / 300 km/h, clamped |
//! | 4, 5 | class of the current segment | straight 0 0, right 0 1, left 1 0 (the paper's codes) |
//! | 6, 7 | its curvature, left and right | 50 m / radius on the side it turns to, clamped (60 m: 0.83, 100 m: 0.5, 200 m: 0.25), 0 on the other side and on straights |
//! | 8, 9 | class of the next segment | as 4, 5 |
//! | 10, 11 | its curvature, left and right | as 6, 7 |
//!
//! The paper's "left or right angle curvature" is read as two inputs per segment, left
//! and right, which makes its 12 inputs; a "segment" is a run of TORCS's track pieces
//! of one type and radius, and the next one is the first piece ahead that differs.
//!
//! The outputs, read as tanh values in [−1, 1]: the first is the steering (positive to
//! the left, as TORCS's); the second, mapped to p = (o + 1)/2, accelerates by 2(p − ½)
//! above ½ and brakes by 2(½ − p) below.
//!
//! Measurements: the distance raced since the first step; the physics steps with the
//! car's centre beyond either edge (a robot step, about 21 ms, accounts for the physics
//! steps since the last one); and a tailspin, the car's heading more than 45° from its
//! direction of travel at more than 5 m/s (sliding sideways or backwards).

use std::f64::consts::PI;

/// Speed that maps to 1: 300 km/h in m/s.
const FULL_SPEED: f64 = 300.0 / 3.6;
/// Radius that maps to curvature 1, m.
const TIGHT_RADIUS: f64 = 50.0;
/// The slip angle beyond which the car is spinning, rad.
const SPIN_ANGLE: f64 = PI / 4.0;
/// The speed above which a slip counts, m/s.
const SPIN_SPEED: f64 = 5.0;

/// Which way a segment turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turn {
    /// A straight.
    Straight,
    /// A right-hand turn.
    Right,
    /// A left-hand turn.
    Left,
}

/// A segment's shape: its turn and radius (m; ignored on straights).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Which way it turns.
    pub turn: Turn,
    /// Its radius, m.
    pub radius: f64,
}

/// What the module reads of the car and the track each step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensed {
    /// Distance from the car's centre to the left edge, m (negative beyond it).
    pub to_left: f64,
    /// Distance to the right edge, m (negative beyond it).
    pub to_right: f64,
    /// The track's width here, m.
    pub width: f64,
    /// The track's heading at the car minus the car's yaw, rad, any value.
    pub angle: f64,
    /// Forward speed, m/s.
    pub speed: f64,
    /// The current segment.
    pub current: Shape,
    /// The next segment of another shape.
    pub next: Shape,
}

/// `angle` wrapped into [−π, π].
pub fn wrap(angle: f64) -> f64 {
    let wrapped = (angle + PI).rem_euclid(2.0 * PI) - PI;
    if wrapped == -PI && angle > 0.0 {
        PI
    } else {
        wrapped
    }
}

/// The class code and left and right curvature of a segment.
fn shape_inputs(shape: Shape) -> [f64; 4] {
    let curvature = (TIGHT_RADIUS / shape.radius).clamp(0.0, 1.0);
    match shape.turn {
        Turn::Straight => [0.0, 0.0, 0.0, 0.0],
        Turn::Right => [0.0, 1.0, 0.0, curvature],
        Turn::Left => [1.0, 0.0, curvature, 0.0],
    }
}

/// The controller's 12 inputs (see the module docs).
pub fn inputs(s: &Sensed) -> [f64; 12] {
    let near = |to_edge: f64| (0.8 * (1.0 - to_edge / s.width)).clamp(0.0, 1.0);
    let current = shape_inputs(s.current);
    let next = shape_inputs(s.next);
    [
        near(s.to_left),
        near(s.to_right),
        (wrap(s.angle) + PI) / (2.0 * PI),
        (s.speed / FULL_SPEED).clamp(0.0, 1.0),
        current[0],
        current[1],
        current[2],
        current[3],
        next[0],
        next[1],
        next[2],
        next[3],
    ]
}

/// The car's commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commands {
    /// Steering, −1…1, positive to the left.
    pub steer: f64,
    /// Accelerator, 0…1.
    pub accel: f64,
    /// Brake, 0…1.
    pub brake: f64,
}

/// The commands of the controller's outputs (see the module docs).
pub fn commands(outputs: &[f64]) -> Commands {
    let steer = outputs[0].clamp(-1.0, 1.0);
    let pedal = ((outputs[1].clamp(-1.0, 1.0) + 1.0) / 2.0).clamp(0.0, 1.0);
    Commands {
        steer,
        accel: (2.0 * (pedal - 0.5)).max(0.0),
        brake: (2.0 * (0.5 - pedal)).max(0.0),
    }
}

/// Up one gear above these speeds, km/h, from gear 1…5 (the paper's section 2.2).
const UP: [f64; 5] = [67.0, 114.0, 166.0, 212.0, 246.0];
/// Down one gear below these speeds, km/h, from gear 6…2.
const DOWN: [f64; 5] = [232.0, 198.0, 152.0, 100.0, 53.0];

/// The paper's gear rule: from `gear` at `speed_kmh`, the gear to engage (1 from
/// neutral or reverse; at most 6).
pub fn gear(gear: i32, speed_kmh: f64) -> i32 {
    match gear {
        g if g < 1 => 1,
        g @ 1..=5 if speed_kmh > UP[(g - 1) as usize] => g + 1,
        g @ 2..=6 if speed_kmh < DOWN[(6 - g) as usize] => g - 1,
        g => g.min(6),
    }
}

/// The episode's measurements so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    /// `_distRaced` at the first step.
    first_distance: Option<f64>,
    /// Distance raced since the first step, m.
    pub distance: f64,
    /// Physics steps with the car's centre off the track.
    pub off_track_steps: u64,
    /// Physics steps since the start.
    pub steps: u64,
    /// Whether the car has spun.
    pub tailspin: bool,
    /// The highest forward speed, km/h.
    pub top_speed: f64,
}

/// One robot step's observations for the tally.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Physics steps since the start (simulated time / 2 ms).
    pub steps: u64,
    /// TORCS's `_distRaced`, m.
    pub distance_raced: f64,
    /// Whether the car's centre is beyond an edge.
    pub off_track: bool,
    /// Forward and leftward speed in the car's frame, m/s.
    pub velocity: (f64, f64),
}

impl Tally {
    /// Adds a robot step.
    pub fn observe(&mut self, o: Observation) {
        let first = *self.first_distance.get_or_insert(o.distance_raced);
        self.distance = o.distance_raced - first;
        let elapsed = o.steps.saturating_sub(self.steps);
        if o.off_track {
            self.off_track_steps += elapsed;
        }
        self.steps = self.steps.max(o.steps);
        let (forward, left) = o.velocity;
        let speed = libm::hypot(forward, left);
        if speed > SPIN_SPEED && libm::atan2(left, forward).abs() > SPIN_ANGLE {
            self.tailspin = true;
        }
        self.top_speed = self.top_speed.max(forward * 3.6);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight() -> Shape {
        Shape {
            turn: Turn::Straight,
            radius: 0.0,
        }
    }

    fn centred() -> Sensed {
        Sensed {
            to_left: 7.5,
            to_right: 7.5,
            width: 15.0,
            angle: 0.0,
            speed: 0.0,
            current: straight(),
            next: Shape {
                turn: Turn::Left,
                radius: 100.0,
            },
        }
    }

    #[test]
    fn inputs_on_the_centre_line_of_a_straight_before_a_left_turn() {
        let i = inputs(&centred());
        assert_eq!(
            i,
            [0.4, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0]
        );
        assert!(i.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn edges_read_0_8_on_the_edge_and_more_beyond() {
        let at = |to_left: f64| {
            inputs(&Sensed {
                to_left,
                to_right: 15.0 - to_left,
                ..centred()
            })
        };
        assert_eq!(at(0.0)[0], 0.8);
        assert!((at(15.0)[1] - 0.8).abs() < 1e-12);
        assert_eq!(at(15.0)[0], 0.0);
        assert!(at(-1.0)[0] > 0.8 && at(-1.0)[0] < 1.0);
        assert_eq!(at(-20.0)[0], 1.0);
        assert_eq!(at(35.0)[1], 1.0);
    }

    #[test]
    fn angle_and_speed_inputs() {
        let with = |angle: f64, speed: f64| {
            inputs(&Sensed {
                angle,
                speed,
                ..centred()
            })
        };
        assert_eq!(with(PI / 2.0, 0.0)[2], 0.75);
        assert_eq!(with(-PI / 2.0, 0.0)[2], 0.25);
        // 3π/2 to the left is π/2 to the right.
        assert!((with(1.5 * PI, 0.0)[2] - 0.25).abs() < 1e-12);
        assert!((with(0.0, 150.0 / 3.6)[3] - 0.5).abs() < 1e-12);
        assert_eq!(with(0.0, 100.0)[3], 1.0);
        assert_eq!(with(0.0, -3.0)[3], 0.0);
        assert_eq!(wrap(3.0 * PI), PI);
        assert!((wrap(-2.5 * PI) + 0.5 * PI).abs() < 1e-12);
    }

    #[test]
    fn classes_and_curvatures_of_both_segments() {
        let s = Sensed {
            current: Shape {
                turn: Turn::Right,
                radius: 60.0,
            },
            next: Shape {
                turn: Turn::Left,
                radius: 200.0,
            },
            ..centred()
        };
        let i = inputs(&s);
        assert_eq!(&i[4..8], &[0.0, 1.0, 0.0, 50.0 / 60.0]);
        assert_eq!(&i[8..12], &[1.0, 0.0, 0.25, 0.0]);
        // Tighter than 50 m saturates.
        let tight = Shape {
            turn: Turn::Left,
            radius: 20.0,
        };
        assert_eq!(
            inputs(&Sensed {
                current: tight,
                ..s
            })[6],
            1.0
        );
    }

    #[test]
    fn outputs_to_commands() {
        assert_eq!(
            commands(&[0.3, 0.0]),
            Commands {
                steer: 0.3,
                accel: 0.0,
                brake: 0.0
            }
        );
        let full = commands(&[2.0, 1.0]);
        assert_eq!((full.steer, full.accel, full.brake), (1.0, 1.0, 0.0));
        let brake = commands(&[-1.0, -0.5]);
        assert_eq!((brake.steer, brake.accel, brake.brake), (-1.0, 0.0, 0.5));
        let gentle = commands(&[0.0, 0.2]);
        assert!((gentle.accel - 0.2).abs() < 1e-12 && gentle.brake == 0.0);
    }

    /// The paper's logistic motor neurons through `action = "centred"`: steering in
    /// [−1, 1] for outputs in [0, 1]; the pedal accelerates above 0.5 and brakes below,
    /// in proportion to the distance from 0.5 (section 2.2).
    #[test]
    fn the_papers_outputs_to_commands() {
        let centred =
            |outputs: [f64; 2]| commands(&outputs.map(|o| rone::net::ActionMap::Centred.apply(o)));
        let c = centred([0.75, 0.875]);
        assert_eq!((c.steer, c.accel, c.brake), (0.5, 0.75, 0.0));
        let c = centred([0.0, 0.25]);
        assert_eq!((c.steer, c.accel, c.brake), (-1.0, 0.0, 0.5));
        let c = centred([0.5, 0.5]);
        assert_eq!((c.steer, c.accel, c.brake), (0.0, 0.0, 0.0));
        let c = centred([1.0, 0.0]);
        assert_eq!((c.steer, c.accel, c.brake), (1.0, 0.0, 1.0));
    }

    #[test]
    fn the_papers_gear_rule() {
        assert_eq!(gear(0, 0.0), 1);
        assert_eq!(gear(-1, 30.0), 1);
        assert_eq!(gear(1, 60.0), 1);
        assert_eq!(gear(1, 68.0), 2);
        assert_eq!(gear(2, 60.0), 2, "between 53 and 114 gear 2 holds");
        assert_eq!(gear(2, 52.0), 1);
        assert_eq!(gear(3, 99.0), 2);
        assert_eq!(gear(5, 247.0), 6);
        assert_eq!(gear(6, 300.0), 6);
        assert_eq!(gear(6, 231.0), 5);
        assert_eq!(gear(4, 160.0), 4);
        // Accelerating through every threshold climbs one gear a step, then holds.
        let mut g = 0;
        for kmh in [0.0, 70.0, 120.0, 170.0, 215.0, 250.0, 250.0] {
            g = gear(g, kmh);
        }
        assert_eq!(g, 6);
        assert_eq!(gear(7, 100.0), 6);
    }

    #[test]
    fn the_tally_counts_off_track_physics_steps_and_spins() {
        let mut t = Tally::default();
        let step = |steps, distance_raced, off_track, velocity| Observation {
            steps,
            distance_raced,
            off_track,
            velocity,
        };
        // Raced distance starts at minus the start offset; only the change counts.
        t.observe(step(0, -812.0, false, (0.0, 0.0)));
        t.observe(step(10, -811.0, false, (20.0, 1.0)));
        t.observe(step(21, -809.5, true, (20.0, 2.0)));
        t.observe(step(31, -808.0, true, (20.0, 2.0)));
        assert_eq!(t.distance, 4.0);
        assert_eq!((t.off_track_steps, t.steps), (21, 31));
        assert!(!t.tailspin);
        assert!((t.top_speed - 72.0).abs() < 1e-9);
        // Sliding at 50° is a spin; slow sliding is not.
        t.observe(step(41, -807.0, false, (2.0, 2.5)));
        assert!(!t.tailspin);
        t.observe(step(52, -806.0, false, (10.0, 12.0)));
        assert!(t.tailspin);
        // Backwards at speed too.
        let mut back = Tally::default();
        back.observe(step(0, 0.0, false, (-8.0, 0.0)));
        assert!(back.tailspin);
    }
}
