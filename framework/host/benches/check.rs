//! The host's own check of a planned trajectory, as every plan goes through it before it
//! is accepted, written or published (`checked` in the library): the clearance from the
//! obstacles, the output contract and the metrics. A 5 s reach at 1 kHz (5001 samples)
//! and at 100 Hz against five spheres.
//!
//! Run: `cargo bench -p humotion --bench check`

#![allow(clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use humotion_geometry::ObstacleSet;
use humotion_host::metrics::Metrics;
use humotion_host::verify::{self, Safety};
use humotion_sdk::{Capabilities, Obstacle, PlanRequest, Sample};

/// A smooth reach past the spheres (a minimum-jerk profile along a bent line), with its
/// velocities and accelerations.
fn reach(request: &PlanRequest) -> Vec<Sample> {
    let count = request.sample_count();
    let path =
        |s: f64| [-0.45 + 0.9 * s, 0.05 + 0.3 * (std::f64::consts::PI * s).sin(), 0.05 * s, 0.0, 0.0, 0.0];
    let h = 1e-6;
    (0..count)
        .map(|i| {
            let t = request.sample_time(i, count);
            let u = t / request.duration;
            let s = |u: f64| u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let (before, at, after) = (path(s(u - h)), path(s(u)), path(s(u + h)));
            let scale = 1.0 / request.duration;
            Sample {
                t,
                position: at,
                velocity: std::array::from_fn(|k| (after[k] - before[k]) / (2.0 * h) * scale),
                acceleration: std::array::from_fn(|k| {
                    (after[k] - 2.0 * at[k] + before[k]) / (h * h) * scale * scale
                }),
            }
        })
        .collect()
}

fn check(c: &mut Criterion) {
    let centres =
        [[0.0, 0.0, 0.0], [0.2, 0.5, 0.1], [-0.2, -0.3, 0.2], [0.3, -0.2, -0.3], [-0.3, 0.25, -0.2]];
    let capabilities = Capabilities { obstacles: true, ..Capabilities::default() };
    for rate_hz in [100.0, 1000.0] {
        let mut request = PlanRequest::point_to_point([-0.45, 0.05, 0.0], [0.45, 0.05, 0.05], 5.0, rate_hz);
        request.obstacles = centres.iter().map(|&center| Obstacle::Sphere { center, radius: 0.1 }).collect();
        let obstacles = ObstacleSet::new(&request.obstacles).expect("spheres");
        let samples = reach(&request);
        let safety = Safety { clearance_m: 0.02 };
        let mut group = c.benchmark_group(format!("host check, 5 s at {rate_hz} Hz, 5 spheres"));
        group.bench_function("clearance", |b| {
            b.iter(|| verify::path_clearance(&request, std::hint::black_box(&samples), &obstacles))
        });
        let closest = verify::path_clearance(&request, &samples, &obstacles);
        assert!(
            closest.is_some_and(|c| c.distance > safety.clearance_m),
            "the reach clears the spheres: {closest:?}"
        );
        group.bench_function("contract", |b| {
            b.iter(|| {
                verify::verify(
                    &request,
                    std::hint::black_box(&samples),
                    "bench",
                    capabilities,
                    closest,
                    safety,
                )
                .expect("the reach keeps the contract")
            })
        });
        group.bench_function("metrics", |b| {
            b.iter(|| Metrics::measure(&request, std::hint::black_box(&samples), closest))
        });
        group.bench_function("all three", |b| {
            b.iter(|| {
                let samples = std::hint::black_box(&samples);
                let closest = verify::path_clearance(&request, samples, &obstacles);
                let verdict = verify::verify(&request, samples, "bench", capabilities, closest, safety);
                (verdict.expect("the contract"), Metrics::measure(&request, samples, closest))
            })
        });
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = check
}
criterion_main!(benches);
