//! DMP speed, in-process: learning from a 5 s demonstration, and a 5 s rollout at a 1 kHz
//! internal step (RK4 and the exact integrator) with 0, 1 and 5 spherical obstacles, output
//! at 100 Hz and at 1 kHz.
//!
//! Run: `cargo bench -p humotion-dmp --bench dmp`

#![allow(clippy::expect_used)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use humotion_basis::Recording;
use humotion_dmp::basis::{BasisKind, PhaseBasis};
use humotion_dmp::dmp::{Demonstration, Dmp, Gains};
use humotion_dmp::{DEFAULT_DEMONSTRATION, DmpPlanner, read_demonstration};
use humotion_sdk::{Obstacle, PlanRequest, Planner, PlannerPlugin};

fn demonstration_of(seconds: f64) -> Demonstration {
    // The embedded demonstration, time-stretched to `seconds`.
    let demo =
        read_demonstration(DEFAULT_DEMONSTRATION, "demo.csv".as_ref()).expect("embedded demonstration");
    let stretch = seconds / demo.duration();
    let recording = Recording { t: demo.t.iter().map(|t| t * stretch).collect(), dofs: demo.y.clone() };
    Demonstration::from_positions(&recording, 5000).expect("derivatives")
}

fn learning(c: &mut Criterion) {
    let demo = demonstration_of(5.0);
    let gains = Gains { k: 1050.0, alpha: 4.0 };
    c.bench_function("learn from a 5 s demonstration (6 DoFs, 5000 samples, 21 mollifiers)", |b| {
        b.iter(|| {
            Dmp::learn(std::hint::black_box(&demo), gains, PhaseBasis::new(BasisKind::Mollifier, 21, 4.0))
                .expect("learns")
        })
    });
}

fn rollout(c: &mut Criterion) {
    let centres =
        [[0.0, 0.0, 0.0], [0.2, 0.3, 0.1], [-0.2, -0.3, 0.2], [0.3, -0.2, -0.3], [-0.3, 0.25, -0.2]];
    for integrator in ["rk4", "exact"] {
        let mut group = c.benchmark_group(format!("5 s rollout at 1 kHz, 3 DoFs, {integrator}"));
        let params = format!("clearance = 0.05\nintegrator = \"{integrator}\"");
        let mut planner = DmpPlanner::from_config(&params, ".".as_ref()).expect("embedded demonstration");
        for count in [0, 1, 5] {
            let mut request =
                PlanRequest::point_to_point([-0.45, 0.05, 0.0], [0.45, -0.05, 0.05], 5.0, 100.0);
            request.obstacles =
                centres[..count].iter().map(|&center| Obstacle::Sphere { center, radius: 0.1 }).collect();
            let mut samples = Vec::new();
            group.bench_with_input(BenchmarkId::new("obstacles", count), &count, |b, _| {
                b.iter(|| planner.plan(std::hint::black_box(&request), &mut samples).expect("plans"))
            });
            // Output at the integration rate: the states copied into 5001 samples.
            request.rate_hz = 1000.0;
            group.bench_with_input(BenchmarkId::new("obstacles, 1 kHz output", count), &count, |b, _| {
                b.iter(|| planner.plan(std::hint::black_box(&request), &mut samples).expect("plans"))
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = learning, rollout
}
criterion_main!(benches);
