//! One full control update of the computed-torque controller on the 7-DoF human arm, with
//! and without obstacles (target: under 10 µs on a 2-core machine).
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use humotion_computed_torque::{ComputedTorque, Params};
use humotion_sdk::{ControlInput, Controller, JointState, Obstacle, Sample};

fn update(c: &mut Criterion) {
    let rest = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];
    let q = [0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1];
    let qd = [0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1];
    let obstacles = [
        Obstacle::Sphere { center: [0.3, -0.1, 0.0], radius: 0.05 },
        Obstacle::Sphere { center: [0.0, -0.4, -0.15], radius: 0.05 },
    ];
    let mut group = c.benchmark_group("computed-torque update, 7-DoF human arm");
    for (label, scene) in
        [("no obstacles", &obstacles[..0]), ("2 obstacles, 3 repulsion points", &obstacles[..])]
    {
        let mut controller =
            ComputedTorque::new(humotion_model::human_arm(), Params::default(), &rest, scene).unwrap();
        let (position, rpy) = controller.hand_pose(&q);
        controller.activate(&JointState { position: &q, velocity: &qd }).unwrap();
        let mut reference = Sample::default();
        reference.position[..3].copy_from_slice(&position);
        reference.position[3..6].copy_from_slice(&rpy);
        reference.velocity[..3].copy_from_slice(&[0.1, -0.05, 0.02]);
        reference.acceleration[..3].copy_from_slice(&[0.5, 0.2, -0.1]);
        let mut torques = [0.0; 7];
        group.bench_function(label, |b| {
            b.iter(|| {
                let input = ControlInput {
                    time: 0.0,
                    period: 1e-3,
                    state: JointState { position: black_box(&q), velocity: black_box(&qd) },
                    reference: &reference,
                    reference_dofs: 6,
                    posture_reference: None,
                    obstacles: &[],
                };
                controller.update(&input, &mut torques).unwrap();
                black_box(torques[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
