//! What a robot senses: the controller's 15 inputs (the paper's 16 count its bias
//! unit; rone's networks have a bias per neuron instead), each in [0, 1].
//!
//! | # | input | model |
//! |---|---|---|
//! | 0–7 | infrared | the mean of 8 groups of 4 adjacent sensors of a ring of 36 |
//! | 8, 9 | camera, front-left 45° sector | the fraction of it that shows red, then blue |
//! | 10, 11 | camera, front-right 45° sector | the same |
//! | 12, 13 | ground, left and right | 1 over the nest, else 0 |
//! | 14 | energy | the robot's energy |
//!
//! Infrared: sensor k (0…35) looks out from the body's edge at −15° + 10°·k from the
//! heading; it sees walls and other robots within `IR_RANGE` (0.1 m) of the body, its
//! activation 1 − d/0.1 for the nearest at distance d along its ray (linear), 0 beyond.
//! Group g takes the 4 sensors from number ⌊4.5·g⌋, so the groups are centred at 0°,
//! 40°, 90°, 130°, 180°, 220°, 270° and 310°, and the sensors at 65°, 155°, 245° and
//! 335° belong to none (the paper does not say which 32 of the 36 it groups).
//!
//! Camera (omnidirectional, unlimited range in the arena): another robot covers the
//! angles within asin(r/d) of its bearing, d the distance between centres. It shows the
//! observer its front LEDs (red when on) if the observer is within 90° of its heading,
//! else its rear LEDs (blue when on); unlit, it shows neither. Nearer robots occlude
//! farther ones. The front-left sector spans 0…45° from the heading (to the left), the
//! front-right −45…0°.
//!
//! Ground: two sensors under the body, 0.1 m ahead of the centre and 0.08 m to each
//! side.
//!
//! Only what can matter gets the exact geometry: infrared tests the walls only when the
//! robot is within r + 0.1 m of one, and a robot only if its centre is within 2r + 0.1 m
//! and only with the sensors within asin(r/d) of its bearing (the rays are radial),
//! and the camera skips robots more than 75° off the heading (at least 2r away, a robot
//! spans at most 30° either side of its bearing, so it cannot reach the ±45° sectors).

use super::world::World;
use std::f64::consts::FRAC_PI_4;

/// The controller's inputs.
pub const INPUTS: usize = 15;
/// Infrared range beyond the body, m.
pub const IR_RANGE: f64 = 0.1;
/// tan 75°: beyond 75° off the heading a robot is out of the camera's sectors.
const TAN_75: f64 = 3.732_050_807_568_877;
/// Ground sensors: ahead of the centre and to each side, m.
const GROUND_AHEAD: f64 = 0.1;
const GROUND_SIDE: f64 = 0.08;

/// The distance along the ray from (ox, oy) in direction (ux, uy) to the nearest wall
/// of the arena [0, side]², from inside it.
fn ray_to_walls(side: f64, (ox, oy): (f64, f64), (ux, uy): (f64, f64)) -> f64 {
    let along = |o: f64, u: f64| {
        if u > 0.0 {
            (side - o) / u
        } else if u < 0.0 {
            -o / u
        } else {
            f64::INFINITY
        }
    };
    along(ox, ux).min(along(oy, uy)).max(0.0)
}

/// The distance along the ray (origin o, unit direction u) to the circle of centre c and
/// radius r, if it hits it ahead.
fn ray_to_circle(o: (f64, f64), u: (f64, f64), c: (f64, f64), r: f64) -> Option<f64> {
    let (fx, fy) = (o.0 - c.0, o.1 - c.1);
    let b = fx * u.0 + fy * u.1;
    let q = fx * fx + fy * fy - r * r;
    let disc = b * b - q;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t).or_else(|| (q < 0.0).then_some(0.0))
}

/// Cosine and sine of each infrared sensor's angle from the heading.
fn sensor_directions() -> &'static [(f64, f64); 36] {
    static DIRECTIONS: std::sync::OnceLock<[(f64, f64); 36]> = std::sync::OnceLock::new();
    DIRECTIONS.get_or_init(|| {
        std::array::from_fn(|k| {
            let a = (-15.0 + 10.0 * k as f64).to_radians();
            (libm::cos(a), libm::sin(a))
        })
    })
}

/// The 36 infrared activations of robot `i`.
pub fn infrared(world: &World, i: usize) -> [f64; 36] {
    let heading = world.robots[i].heading;
    infrared_facing(world, i, (libm::cos(heading), libm::sin(heading)))
}

/// [`infrared`] with the robot's heading as (cos, sin).
fn infrared_facing(world: &World, i: usize, (hc, hs): (f64, f64)) -> [f64; 36] {
    let me = world.robots[i];
    let r = world.params.robot_radius;
    let side = world.params.arena;
    let cull = 2.0 * r + IR_RANGE;
    // Walls and robots that can be within range of the body at all.
    let near_wall = me.x.min(me.y).min(side - me.x).min(side - me.y) < r + IR_RANGE;
    let mut nearest = [f64::INFINITY; 36];
    let ray = |k: usize| {
        let (c, s) = sensor_directions()[k];
        let u = (hc * c - hs * s, hs * c + hc * s);
        (u, (me.x + r * u.0, me.y + r * u.1))
    };
    if near_wall {
        for (k, d) in nearest.iter_mut().enumerate() {
            let (u, o) = ray(k);
            *d = ray_to_walls(side, o, u);
        }
    }
    for (j, other) in world.robots.iter().enumerate() {
        let (dx, dy) = (other.x - me.x, other.y - me.y);
        if j == i || dx.abs() >= cull || dy.abs() >= cull {
            continue;
        }
        // The rays are radial: one at angle φ passes within d·|sin(φ − β)| of the other's
        // centre (bearing β, distance d), so only the sensors within asin(r/d) of β
        // can see it.
        let d = (dx * dx + dy * dy).sqrt();
        let bearing = libm::atan2(dy * hc - dx * hs, dx * hc + dy * hs).to_degrees();
        let half = libm::asin((r / d).min(1.0)).to_degrees();
        let first = ((bearing - half + 15.0) / 10.0).ceil() as i64;
        let last = ((bearing + half + 15.0) / 10.0).floor() as i64;
        for k in first..=last {
            let k = k.rem_euclid(36) as usize;
            let (u, o) = ray(k);
            if let Some(t) = ray_to_circle(o, u, (other.x, other.y), r) {
                nearest[k] = nearest[k].min(t);
            }
        }
    }
    nearest.map(|t| (1.0 - t / IR_RANGE).max(0.0))
}

/// What the camera shows of another robot: its angular interval (relative to the
/// observer's heading), its distance and its colour.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Seen {
    low: f64,
    high: f64,
    distance: f64,
    red: bool,
    blue: bool,
}

/// Scratch space for the camera, reused between steps.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    seen: Vec<Seen>,
    covered: Vec<(f64, f64)>,
}

/// The length of [low, high] not covered by the (sorted, disjoint) intervals.
fn uncovered(low: f64, high: f64, covered: &[(f64, f64)]) -> f64 {
    let mut free = high - low;
    for &(a, b) in covered {
        free -= (b.min(high) - a.max(low)).max(0.0);
    }
    free.max(0.0)
}

/// Adds [low, high] to the sorted, disjoint intervals, merging.
fn cover(covered: &mut Vec<(f64, f64)>, low: f64, high: f64) {
    covered.push((low, high));
    covered.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged = 0;
    for k in 1..covered.len() {
        if covered[k].0 <= covered[merged].1 {
            covered[merged].1 = covered[merged].1.max(covered[k].1);
        } else {
            merged += 1;
            covered[merged] = covered[k];
        }
    }
    covered.truncate(merged + 1);
}

/// The camera's 4 units of robot `i`: red and blue fractions of the front-left sector,
/// then of the front-right one.
pub fn camera(world: &World, i: usize, scratch: &mut Scratch) -> [f64; 4] {
    let heading = world.robots[i].heading;
    camera_facing(world, i, (libm::cos(heading), libm::sin(heading)), scratch)
}

/// [`camera`] with the robot's heading as (cos, sin).
fn camera_facing(world: &World, i: usize, (hc, hs): (f64, f64), scratch: &mut Scratch) -> [f64; 4] {
    let me = world.robots[i];
    let r = world.params.robot_radius;
    scratch.seen.clear();
    for (j, other) in world.robots.iter().enumerate() {
        if j == i {
            continue;
        }
        let (dx, dy) = (other.x - me.x, other.y - me.y);
        // In the observer's frame: ahead and to the left. Another robot is at least 2r
        // away, so at most 30° wide either side of its bearing: beyond 75° off the
        // heading it cannot reach the front ±45° sectors.
        let (ahead, left) = (dx * hc + dy * hs, dy * hc - dx * hs);
        if ahead <= 0.0 || left.abs() > ahead * TAN_75 {
            continue;
        }
        let distance = (dx * dx + dy * dy).sqrt();
        if distance <= r {
            continue;
        }
        let bearing = libm::atan2(left, ahead);
        let half = libm::asin(r / distance);
        // Which side of the other robot faces the observer.
        let facing = -(dx * libm::cos(other.heading) + dy * libm::sin(other.heading)) > 0.0;
        scratch.seen.push(Seen {
            low: bearing - half,
            high: bearing + half,
            distance,
            red: facing && other.front_led,
            blue: !facing && other.rear_led,
        });
    }
    scratch
        .seen
        .sort_by(|a, b| a.distance.total_cmp(&b.distance));
    let mut out = [0.0; 4];
    for (s, (from, to)) in [(0.0, FRAC_PI_4), (-FRAC_PI_4, 0.0)]
        .into_iter()
        .enumerate()
    {
        scratch.covered.clear();
        for seen in &scratch.seen {
            let (low, high) = (seen.low.max(from), seen.high.min(to));
            if low >= high {
                continue;
            }
            let visible = uncovered(low, high, &scratch.covered) / FRAC_PI_4;
            if seen.red {
                out[2 * s] += visible;
            }
            if seen.blue {
                out[2 * s + 1] += visible;
            }
            cover(&mut scratch.covered, low, high);
        }
    }
    out.map(|v| v.min(1.0))
}

/// The controller's inputs for robot `i` (see the module docs).
pub fn inputs(world: &World, i: usize, scratch: &mut Scratch) -> [f64; INPUTS] {
    let me = world.robots[i];
    let (c, s) = (libm::cos(me.heading), libm::sin(me.heading));
    let ir = infrared_facing(world, i, (c, s));
    let cam = camera_facing(world, i, (c, s), scratch);
    let ground = |side: f64| {
        let x = me.x + GROUND_AHEAD * c - side * GROUND_SIDE * s;
        let y = me.y + GROUND_AHEAD * s + side * GROUND_SIDE * c;
        if world.in_nest(x, y) { 1.0 } else { 0.0 }
    };
    let mut out = [0.0; INPUTS];
    for (g, unit) in out[..8].iter_mut().enumerate() {
        let first = (4.5 * g as f64).floor() as usize;
        *unit = ir[first..first + 4].iter().sum::<f64>() / 4.0;
    }
    out[8..12].copy_from_slice(&cam);
    out[12] = ground(1.0);
    out[13] = ground(-1.0);
    out[14] = me.energy;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problems::swarm::world::WorldParams;
    use std::f64::consts::PI;

    fn world(poses: &[(f64, f64, f64)]) -> World {
        World::new(WorldParams::default(), (2.5, 2.5), poses)
    }

    #[test]
    fn infrared_sees_a_wall_ahead_at_its_distance() {
        // Facing the wall x = 0 from 0.22 m: the body's edge is 0.05 m from it.
        let w = world(&[(0.22, 2.0, PI)]);
        let ir = infrared(&w, 0);
        // Sensors 1 and 2 look 5° either side of the heading, from the body's edge in
        // their direction: 0.22/cos 5° − 0.17 m to the wall.
        let expected = 1.0 - (0.22 / libm::cos(5f64.to_radians()) - 0.17) / 0.1;
        assert!((ir[1] - expected).abs() < 1e-9, "{}", ir[1]);
        assert!((ir[2] - expected).abs() < 1e-9);
        // Sideways and behind: nothing within range.
        assert_eq!(ir[10], 0.0);
        assert_eq!(ir[19], 0.0);
        // Far from every wall: all zero.
        assert!(
            infrared(&world(&[(2.5, 2.5, 0.3)]), 0)
                .iter()
                .all(|&v| v == 0.0)
        );
    }

    #[test]
    fn infrared_sees_a_robot_and_the_groups_average_four_sensors() {
        // Another robot 0.40 m ahead: the gap between bodies is 0.06 m.
        let w = world(&[(2.0, 2.0, 0.0), (2.40, 2.0, 0.0)]);
        let ir = infrared(&w, 0);
        // The ray at 5° from the edge point: solved exactly it is a little longer
        // than 0.06 m; the nearer, the brighter.
        assert!(ir[1] > 0.3 && ir[1] < 0.41, "{}", ir[1]);
        assert_eq!(ir[1], ir[2], "symmetric about the heading");
        assert!(ir[0] < ir[1]);
        let inputs = inputs(&w, 0, &mut Scratch::default());
        assert!((inputs[0] - ir[0..4].iter().sum::<f64>() / 4.0).abs() < 1e-12);
        assert_eq!(inputs[4], 0.0, "nothing behind");
        // A robot beyond the range: nothing.
        let far = world(&[(2.0, 2.0, 0.0), (2.5, 2.0, 0.0)]);
        assert!(infrared(&far, 0).iter().all(|&v| v == 0.0));
    }

    #[test]
    fn the_camera_sees_lit_robots_in_its_sectors_and_nearer_ones_hide_farther_ones() {
        // A robot 1 m ahead and a little to the left, facing the observer, front LEDs
        // red: it covers 2·asin(0.17) of the front-left sector.
        let mut w = world(&[(1.0, 1.0, 0.0), (2.0, 1.0 + 0.2, PI)]);
        w.robots[1].front_led = true;
        let cam = camera(&w, 0, &mut Scratch::default());
        let d = libm::hypot(1.0, 0.2);
        let bearing = libm::atan2(0.2, 1.0);
        let half = libm::asin(0.17 / d);
        // Its interval is inside 0…45° except the part below 0°.
        let expected = ((bearing + half).min(FRAC_PI_4) - (bearing - half).max(0.0)) / FRAC_PI_4;
        assert!((cam[0] - expected).abs() < 1e-12, "{cam:?}");
        assert!(
            (cam[2]
                - ((0.0f64).min(bearing + half) - (bearing - half).max(-FRAC_PI_4)).max(0.0)
                    / FRAC_PI_4)
                .abs()
                < 1e-12
        );
        assert_eq!(
            (cam[1], cam[3]),
            (0.0, 0.0),
            "its rear is away from the observer"
        );
        // Seen from behind, it shows its rear: blue only if its rear LEDs are on.
        w.robots[1].heading = 0.0;
        let cam = camera(&w, 0, &mut Scratch::default());
        assert_eq!(cam, [0.0; 4]);
        w.robots[1].rear_led = true;
        assert!(camera(&w, 0, &mut Scratch::default())[1] > 0.0);
        // An unlit robot right in front hides the lit one behind it.
        let mut w = world(&[(1.0, 1.0, 0.0), (1.5, 1.0, 0.0), (2.5, 1.0, PI)]);
        w.robots[2].front_led = true;
        assert_eq!(camera(&w, 0, &mut Scratch::default()), [0.0; 4]);
        w.robots[1].y = 2.5;
        let cam = camera(&w, 0, &mut Scratch::default());
        assert!(cam[0] > 0.0 && cam[2] > 0.0 && (cam[0] - cam[2]).abs() < 1e-12);
    }

    #[test]
    fn ground_and_energy() {
        let w = world(&[(2.5, 2.5, 0.0), (0.5, 0.5, 0.0), (2.5 - 0.45, 2.5, 0.0)]);
        let mut scratch = Scratch::default();
        let i0 = inputs(&w, 0, &mut scratch);
        assert_eq!((i0[12], i0[13], i0[14]), (1.0, 1.0, 1.0));
        assert_eq!(&inputs(&w, 1, &mut scratch)[12..14], &[0.0, 0.0]);
        // Just outside the nest, facing in: the sensors 0.1 m ahead are inside.
        assert_eq!(&inputs(&w, 2, &mut scratch)[12..14], &[1.0, 1.0]);
        assert!(
            inputs(&w, 0, &mut scratch)
                .iter()
                .all(|v| (0.0..=1.0).contains(v))
        );
    }

    #[test]
    fn intervals_cover_and_uncover() {
        let mut covered = Vec::new();
        cover(&mut covered, 0.0, 1.0);
        cover(&mut covered, 2.0, 3.0);
        cover(&mut covered, 0.5, 2.5);
        assert_eq!(covered, [(0.0, 3.0)]);
        assert_eq!(uncovered(-1.0, 4.0, &covered), 2.0);
        assert_eq!(
            ray_to_circle((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), 0.5),
            Some(1.5)
        );
        assert_eq!(
            ray_to_circle((0.0, 0.0), (-1.0, 0.0), (2.0, 0.0), 0.5),
            None
        );
        assert_eq!(ray_to_walls(5.0, (1.0, 1.0), (-1.0, 0.0)), 1.0);
    }
}
