//! Planning speed of the fPC planner, in-process (no plugin boundary):
//! - a direct 6-DoF plan (5 s at 100 Hz, with velocities and accelerations);
//! - the same plan as cubic pieces, one evaluation of them, and their samples at 1 kHz and
//!   100 Hz;
//! - obstacle plans on random scenes of the paper's four classes at 10 to 10⁴ samples.
//!
//! Each obstacle benchmark cycles through 200 fixed random scenes of its class, so the
//! figure is a mean over scenes (criterion reports the per-plan time).
//!
//! Run: `cargo bench -p humotion-fpc --bench fpc`

#![allow(clippy::expect_used)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use humotion_fpc::FpcPlanner;
use humotion_scenes::{SceneClass, generate};
use humotion_sdk::{Piece, Pieces, PlanRequest, Planner, PlannerPlugin, Sample};

fn planner(samples: usize) -> FpcPlanner {
    FpcPlanner::from_config(&format!("samples = {samples}\nclearance = 0.2\nseed = 1"), ".".as_ref())
        .expect("embedded basis")
}

fn direct(c: &mut Criterion) {
    let mut planner = planner(1000);
    let mut request = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 100.0);
    request.dof_count = 6;
    request.start.position[3..].copy_from_slice(&[0.1, -0.2, 0.3]);
    request.goal.position[3..].copy_from_slice(&[-0.4, 0.5, 0.9]);
    let mut samples = Vec::new();
    c.bench_function("direct 6-DoF plan, 5 s at 100 Hz", |b| {
        b.iter(|| planner.plan(std::hint::black_box(&request), &mut samples).expect("plans"))
    });
}

/// The compact form (issue 16): the direct 6-DoF plan as cubic pieces, one `at(t)` of it,
/// and its dense samples at 1 kHz written from the pieces.
fn compact(c: &mut Criterion) {
    let mut planner = planner(1000);
    let mut request = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 100.0);
    request.dof_count = 6;
    request.start.position[3..].copy_from_slice(&[0.1, -0.2, 0.3]);
    request.goal.position[3..].copy_from_slice(&[-0.4, 0.5, 0.9]);
    let mut pieces: Vec<Piece> = Vec::new();
    // Planned once here too, so that the benches after this one have pieces when it is
    // filtered out.
    planner.plan_pieces(&request, &mut pieces).expect("plans");
    c.bench_function("direct 6-DoF plan as cubic pieces", |b| {
        b.iter(|| planner.plan_pieces(std::hint::black_box(&request), &mut pieces).expect("plans"))
    });
    let pieces = Pieces::new(6, &pieces, request.duration).expect("valid pieces");
    let mut sample = Sample::default();
    let mut state = 1_u64;
    c.bench_function("at(t), 6 DoFs", |b| {
        b.iter(|| {
            // Times drawn at random over the trajectory (a linear congruential generator),
            // so that neither the piece nor the branch history repeats.
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let t = (state >> 11) as f64 / (1u64 << 53) as f64 * 5.0;
            pieces.at(std::hint::black_box(t), &mut sample);
            std::hint::black_box(&sample);
        })
    });
    let mut dense = vec![Sample::default(); 5001];
    c.bench_function("dense samples from the pieces, 5 s at 1 kHz, 6 DoFs", |b| {
        b.iter(|| pieces.sample_into(1000.0, std::hint::black_box(&mut dense)))
    });
    // The host's samples of the pieces at the request's 100 Hz: two a piece, so each
    // piece's preparation weighs as much as its samples.
    c.bench_function("samples from the pieces, 5 s at 100 Hz, 6 DoFs", |b| {
        b.iter(|| pieces.sample_into(100.0, std::hint::black_box(&mut dense[..501])))
    });
}

fn obstacles(c: &mut Criterion) {
    let mut group = c.benchmark_group("obstacle plan");
    for class in SceneClass::ALL {
        let scenes = generate(class, 200, 7, 0.2, 100.0).expect("valid scene arguments");
        for samples in [10, 100, 1000, 10_000] {
            let mut planner = planner(samples);
            let mut output = Vec::new();
            let mut next = 0;
            group.bench_with_input(
                BenchmarkId::new(format!("class {}", class as u32), samples),
                &samples,
                |b, _| {
                    b.iter(|| {
                        let scene = &scenes[next % scenes.len()];
                        next += 1;
                        // Failures are part of the measurement (they search all candidates).
                        let _ = planner.plan(std::hint::black_box(scene), &mut output);
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = direct, compact, obstacles
}
criterion_main!(benches);
