//! Nothing in a control cycle allocates: a controller's `update` and an fPC plan into a
//! reused buffer, counted by a global allocator. Only this test binary's allocations are
//! counted, so both run in-process: a plugin `cdylib` has its own allocator.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use humotion_computed_torque::ComputedTorque;
use humotion_fpc::FpcPlanner;
use humotion_sdk::{
    ControlInput, Controller, ControllerPlugin, ControllerSetup, JointState, Obstacle, PlanRequest, Planner,
    PlannerPlugin, Sample,
};

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: forwards to the system allocator; the counter is thread-local, so other tests'
// threads do not disturb a count.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        let _ = LARGEST.try_with(|c| c.set(c.get().max(layout.size())));
        // SAFETY: as the caller guarantees.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as the caller guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        let _ = LARGEST.try_with(|c| c.set(c.get().max(new_size)));
        // SAFETY: as the caller guarantees.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Allocations made by `body` on this thread.
fn allocations(body: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    body();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn a_controller_update_allocates_nothing() {
    let arm = humotion_sim::ArmSpec::human();
    let obstacles = [Obstacle::Sphere { center: [0.2, -0.3, 0.0], radius: 0.05 }];
    let setup = ControllerSetup {
        params_toml: "",
        base_dir: ".",
        urdf: &arm.urdf,
        base_link: &arm.base_link,
        tip_link: &arm.tip_link,
        rest_posture: &arm.rest_posture,
        obstacles: &obstacles,
    };
    let mut controller = ComputedTorque::configure(&setup).unwrap();
    let q = arm.rest_posture.clone();
    let qd = vec![0.01; q.len()];
    let state = JointState { position: &q, velocity: &qd };
    controller.activate(&state).unwrap();
    let mut reference = Sample::default();
    reference.position[..3].copy_from_slice(&controller.hand_pose(&q).0);
    let mut torques = vec![0.0; q.len()];
    // The second half follows a posture reference (its first update stores it).
    let posture: Vec<f64> = q.iter().map(|v| v + 0.01).collect();
    let count = allocations(|| {
        for step in 0..1000 {
            reference.position[0] += 1e-5;
            let input = ControlInput {
                time: step as f64 * 1e-3,
                period: 1e-3,
                state,
                reference: &reference,
                reference_dofs: 3,
                posture_reference: (step >= 500).then_some(posture.as_slice()),
                obstacles: &[],
            };
            controller.update(&input, &mut torques).unwrap();
        }
    });
    assert!(torques.iter().all(|t| t.is_finite()));
    assert_eq!(count, 0, "1000 updates allocated {count} times");
}

#[test]
fn an_fpc_plan_into_a_reused_buffer_allocates_nothing() {
    let mut planner = FpcPlanner::from_config("", std::path::Path::new(".")).unwrap();
    let direct = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 1000.0);
    let mut six = direct.clone();
    six.dof_count = 6;
    six.goal.position[3..].copy_from_slice(&[0.2, -0.1, 0.3]);
    // A leg around an obstacle: the via-point search reuses its scratch too; only the
    // report's list of via points is new (one allocation, handed to the caller).
    let mut around = direct.clone();
    around.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.0, 0.0], radius: 0.15 }];
    let mut samples = Vec::new();
    for (name, request, expected) in
        [("direct", &direct, 0), ("six DoFs", &six, 0), ("around a sphere", &around, 1)]
    {
        let report = planner.plan(request, &mut samples).unwrap();
        let count = allocations(|| {
            for _ in 0..100 {
                planner.plan(request, &mut samples).unwrap();
            }
        });
        assert_eq!(samples.len(), 5001, "{name}");
        assert_eq!(report.via_points.len(), expected, "{name}");
        assert_eq!(count, 100 * expected as u64, "{name}: 100 plans allocated {count} times");
    }
}

/// With `--publish`, a planner writes its samples straight into the loaned shared memory:
/// no buffer of the trajectory's size is allocated on the way, and what a subscriber
/// receives is bit for bit what the planner writes into a `Vec`.
#[test]
fn a_plan_published_through_a_loan_is_written_in_place_in_shared_memory() {
    use humotion_transport::{TrajectoryInfo, TrajectoryPublisher, TrajectoryStatus, TrajectorySubscriber};
    let service = format!("humotion/tests/{}/zero-copy", std::process::id());
    let mut publisher = TrajectoryPublisher::open(&service).unwrap();
    let mut subscriber = TrajectorySubscriber::open(&service).unwrap();
    let mut planner = FpcPlanner::from_config("", std::path::Path::new(".")).unwrap();
    // 10 001 samples: 1.5 MB of trajectory.
    let request = PlanRequest::point_to_point([-0.3, 0.2, 0.1], [0.3, -0.2, 0.2], 10.0, 1000.0);
    let mut reference = Vec::new();
    planner.plan(&request, &mut reference).unwrap();
    let trajectory_bytes = reference.len() * size_of::<Sample>();
    // Warm the loan path once (iceoryx2 grows its segment on the first large loan).
    let mut warm = publisher.loan();
    humotion_host::plan_into(&mut planner, &request, Default::default(), &mut warm).unwrap();
    drop(warm);
    let mut loan = publisher.loan();
    LARGEST.with(|c| c.set(0));
    let result = humotion_host::plan_into(&mut planner, &request, Default::default(), &mut loan).unwrap();
    let largest = LARGEST.with(Cell::get);
    assert!(result.verdict.is_ok());
    assert!(
        largest < trajectory_bytes / 10,
        "the largest allocation while planning into the loan was {largest} bytes; the trajectory is {trajectory_bytes}"
    );
    let info = TrajectoryInfo {
        planner: "fpc",
        dof_count: 3,
        sample_period: 1e-3,
        status: TrajectoryStatus::Planned,
    };
    loan.seal(&info).unwrap().send().unwrap();
    let received = subscriber.next(Some(std::time::Duration::from_secs(5))).unwrap().unwrap();
    assert_eq!(received.samples(), reference.as_slice());
}
