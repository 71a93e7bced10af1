//! The host's clearance check of a planned trajectory: a 5 s reach at 1 kHz (5001 samples,
//! 5000 segments) against five spheres, and against a box and a capsule, as `verify` runs
//! it before every plan is accepted.
//!
//! Run: `cargo bench -p humotion-geometry --bench clearance`

#![allow(clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use humotion_geometry::ObstacleSet;
use humotion_sdk::{Obstacle, Sample};

fn reach(count: usize) -> Vec<Sample> {
    // A smooth reach past the spheres (minimum-jerk profile along a bent line).
    (0..count)
        .map(|i| {
            let u = i as f64 / (count - 1) as f64;
            let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let mut sample = Sample { t: 5.0 * u, ..Sample::default() };
            sample.position[..3].copy_from_slice(&[
                -0.45 + 0.9 * s,
                0.05 + 0.3 * (std::f64::consts::PI * s).sin(),
                0.05 * s,
            ]);
            sample
        })
        .collect()
}

fn clearance(c: &mut Criterion) {
    let centres =
        [[0.0, 0.0, 0.0], [0.2, 0.3, 0.1], [-0.2, -0.3, 0.2], [0.3, -0.2, -0.3], [-0.3, 0.25, -0.2]];
    let list: Vec<Obstacle> =
        centres.iter().map(|&center| Obstacle::Sphere { center, radius: 0.1 }).collect();
    let obstacles = ObstacleSet::new(&list).expect("spheres");
    for count in [501, 5001] {
        let samples = reach(count);
        c.bench_function(&format!("trajectory clearance, {count} samples, 5 spheres"), |b| {
            b.iter(|| {
                obstacles.trajectory_clearance(std::hint::black_box(&samples), 0.0, &[]).expect("obstacles")
            })
        });
    }
}

fn shapes(c: &mut Criterion) {
    // A table-top box below the reach and a capsule (an upright post) beside it.
    let list = [
        Obstacle::Box {
            center: [0.0, 0.1, -0.25],
            half_extents: [0.5, 0.4, 0.1],
            rotation_rpy: [0.0, 0.0, 0.3],
        },
        Obstacle::Capsule { a: [0.1, -0.25, -0.3], b: [0.1, -0.25, 0.3], radius: 0.05 },
    ];
    let obstacles = ObstacleSet::new(&list).expect("shapes");
    for count in [501, 5001] {
        let samples = reach(count);
        c.bench_function(&format!("trajectory clearance, {count} samples, a box and a capsule"), |b| {
            b.iter(|| {
                obstacles.trajectory_clearance(std::hint::black_box(&samples), 0.0, &[]).expect("obstacles")
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = clearance, shapes
}
criterion_main!(benches);
