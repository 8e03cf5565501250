//! The module's own work in one robot step, without TORCS: the 12 inputs from a car
//! state, one step of the paper-style fully recurrent 12-10-2 network, the commands and
//! the gear rule. A 100-simulated-second episode has about 4,800 robot steps. Run with
//! `cargo bench -p rone-torcs --bench robot_step`.

use criterion::{Criterion, criterion_group, criterion_main};
use rone::net::{Network, NetworkKind, NetworkSpec};
use rone::seed::stream;
use rone_torcs::drive::{Sensed, Shape, Turn, commands, gear, inputs};
use std::hint::black_box;

fn robot_step(c: &mut Criterion) {
    use rand::RngExt;
    let spec = NetworkSpec::new(NetworkKind::FullyRecurrent, 12, 10, 2);
    let mut rng = stream(1, "bench", 0);
    let params: Vec<f64> = (0..spec.parameter_count())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut network = Network::new(spec, &params);
    let mut sensed = Sensed {
        to_left: 6.0,
        to_right: 9.0,
        width: 15.0,
        angle: 0.05,
        speed: 40.0,
        current: Shape {
            turn: Turn::Straight,
            radius: 0.0,
        },
        next: Shape {
            turn: Turn::Left,
            radius: 100.0,
        },
    };
    let mut current_gear = 3;
    c.bench_function("robot_step_12_10_2", |b| {
        b.iter(|| {
            sensed.angle = -sensed.angle;
            let command = commands(network.step(&inputs(black_box(&sensed))));
            current_gear = gear(current_gear, sensed.speed * 3.6);
            black_box((command, current_gear))
        })
    });
}

criterion_group!(benches, robot_step);
criterion_main!(benches);
