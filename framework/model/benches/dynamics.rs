//! Speed of the dynamics algorithms on the 7-DoF human arm (targets: RNEA and mass matrix
//! under 1.5 µs each on a 2-core machine; Pinocchio does about 0.7 µs each).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use humotion_model::nalgebra::Matrix6xX;
use humotion_model::{Workspace, human_arm};

fn dynamics(c: &mut Criterion) {
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let q = [0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1];
    let qd = [0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1];
    let qdd = [1.0, 0.5, -0.5, 2.0, 0.3, -0.4, 0.2];
    let tip = arm.tip();
    let mut tau = [0.0; 7];
    let mut group = c.benchmark_group("7-DoF human arm");
    group.bench_function("forward kinematics + velocities", |b| {
        b.iter(|| arm.update_unchecked(&mut ws, black_box(&q), black_box(&qd)))
    });
    group.bench_function("RNEA (from q, q̇, q̈)", |b| {
        b.iter(|| {
            arm.update_unchecked(&mut ws, black_box(&q), black_box(&qd));
            arm.inverse_dynamics(&mut ws, black_box(&qdd), &mut tau);
            black_box(tau[0])
        })
    });
    // From q alone, as Pinocchio's crba(q) and computeFrameJacobian(q): the pass at rest.
    group.bench_function("mass matrix, CRBA (from q)", |b| {
        b.iter(|| {
            arm.update_at_rest_unchecked(&mut ws, black_box(&q));
            black_box(arm.mass_matrix(&mut ws)[(0, 0)])
        })
    });
    let mut jacobian = Matrix6xX::zeros(7);
    group.bench_function("hand Jacobian (from q)", |b| {
        b.iter(|| {
            arm.update_at_rest_unchecked(&mut ws, black_box(&q));
            arm.frame_jacobian(&ws, &tip, &mut jacobian);
            black_box(jacobian[(0, 0)])
        })
    });
    group.bench_function("forward dynamics (from q, q̇, τ)", |b| {
        let torques = [1.0, 2.0, 0.5, 1.0, 0.1, 0.1, 0.05];
        b.iter(|| {
            arm.update_unchecked(&mut ws, black_box(&q), black_box(&qd));
            arm.forward_dynamics(&mut ws, black_box(&torques), &mut tau).ok();
            black_box(tau[0])
        })
    });
    group.finish();
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
