//! A 5 s simulation at 1 kHz of the human arm tracking a reach under the computed-torque
//! controller, with two obstacles (target: under 50 ms on a 2-core machine).
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use humotion_computed_torque::{ComputedTorque, Params};
use humotion_sdk::{Obstacle, Sample};
use humotion_sim::{ArmSpec, Integrator, SimSettings, Simulator};

/// A minimum-jerk reach of 5 s at 100 Hz from the rest hand position, 0.25 m forward and up.
fn reach(start: [f64; 3]) -> Vec<Sample> {
    let delta = [0.15, 0.05, 0.20];
    (0..=500)
        .map(|i| {
            let t = i as f64 * 0.01;
            let s = t / 5.0;
            let (p, v, a) = (
                10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
                (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / 5.0,
                (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / 25.0,
            );
            let mut sample = Sample { t, ..Sample::default() };
            for d in 0..3 {
                sample.position[d] = start[d] + delta[d] * p;
                sample.velocity[d] = delta[d] * v;
                sample.acceleration[d] = delta[d] * a;
            }
            sample
        })
        .collect()
}

fn simulation(c: &mut Criterion) {
    let spec = ArmSpec::human();
    let mut group = c.benchmark_group("arm simulation");
    group.sample_size(20);
    for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
        let mut sim =
            Simulator::new(spec.clone(), SimSettings { integrator, ..SimSettings::default() }).unwrap();
        let start = sim.hand_pose(&spec.rest_posture).unwrap().translation.vector;
        let trajectory = reach([start.x, start.y, start.z]);
        let obstacles = [
            Obstacle::Sphere { center: [0.1, -0.45, -0.2], radius: 0.05 },
            Obstacle::Sphere { center: [0.6, 0.2, 0.3], radius: 0.05 },
        ];
        let mut controller = ComputedTorque::new(
            humotion_model::human_arm(),
            Params::default(),
            &spec.rest_posture,
            &obstacles,
        )
        .unwrap();
        group.bench_function(format!("5 s at 1 kHz, computed torque, 2 obstacles, {integrator:?}"), |b| {
            b.iter(|| {
                let summary = sim.run(&mut controller, &trajectory, 3, &obstacles, 0.0, |_| {}).unwrap();
                black_box(summary.final_position_error)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, simulation);
criterion_main!(benches);
