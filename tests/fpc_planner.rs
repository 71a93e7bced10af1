//! The fPC planner's own promises, through the real plugin: boundary conditions, continuous
//! collision avoidance, via points, the published basis' human-like profile, honest failures.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_geometry::ObstacleSet;
use humotion_host::plugin::{PlannerLibrary, PluginPlanner};
use humotion_scenes::{SceneClass, generate};
use humotion_sdk::{
    MotionKnot, Obstacle, ObstacleMotion, PlanError, PlanRequest, PlanStage, Planner, Sample, ViaPoint,
};
use humotion_tests::{artifacts, norm3, published_basis};

fn fpc(params: &str) -> PluginPlanner {
    PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap().configure(params, ".".as_ref()).unwrap()
}

fn plan(planner: &mut PluginPlanner, request: &PlanRequest) -> (Vec<Sample>, humotion_sdk::PlanReport) {
    let mut samples = Vec::new();
    let report = planner.plan(request, &mut samples).unwrap_or_else(|e| panic!("{e}"));
    (samples, report)
}

fn point(s: &Sample) -> [f64; 3] {
    [s.position[0], s.position[1], s.position[2]]
}

/// Largest deviation between a sampled state and a boundary state, per derivative order.
fn boundary_error(s: &Sample, state: &humotion_sdk::BoundaryState, dofs: usize) -> [f64; 3] {
    let max = |a: &[f64; 6], b: &[f64; 6]| (0..dofs).map(|d| (a[d] - b[d]).abs()).fold(0.0, f64::max);
    [
        max(&s.position, &state.position),
        max(&s.velocity, &state.velocity),
        max(&s.acceleration, &state.acceleration),
    ]
}

fn moving_six_dof_request() -> PlanRequest {
    let mut r = PlanRequest::point_to_point([-0.25, 0.35, 0.1], [0.3, -0.2, -0.2], 3.0, 100.0);
    r.dof_count = 6;
    r.start.position[3..].copy_from_slice(&[0.2, -0.1, 0.4]);
    r.goal.position[3..].copy_from_slice(&[-0.3, 0.6, -0.2]);
    r.start.velocity = [0.2, -0.1, 0.05, 0.3, 0.0, -0.2];
    r.start.acceleration = [0.5, 0.2, -0.4, 0.0, 1.0, 0.3];
    r.goal.velocity = [0.0, 0.05, 0.0, 0.0, 0.0, 0.1];
    r.goal.acceleration = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0];
    r
}

#[test]
fn every_dof_meets_position_velocity_and_acceleration_at_both_ends() {
    let mut bases = vec![String::new()];
    if let Some(path) = published_basis() {
        bases.push(format!("basis = {:?}", path.display().to_string()));
    }
    for params in bases {
        let mut planner = fpc(&params);
        let request = moving_six_dof_request();
        let (samples, report) = plan(&mut planner, &request);
        assert_eq!(report.stage, PlanStage::Direct);
        let [p0, v0, a0] = boundary_error(&samples[0], &request.start, 6);
        let [p1, v1, a1] = boundary_error(&samples[samples.len() - 1], &request.goal, 6);
        assert!(p0 < 1e-13 && p1 < 1e-13, "{params}: position errors {p0:e} {p1:e}");
        assert!(v0 < 1e-10 && v1 < 1e-10, "{params}: velocity errors {v0:e} {v1:e}");
        assert!(a0 < 1e-8 && a1 < 1e-8, "{params}: acceleration errors {a0:e} {a1:e}");
    }
}

#[test]
fn velocities_and_accelerations_are_the_derivatives_of_the_positions() {
    // Sampled at 1 kHz, central differences must match the reported derivatives.
    let mut planner = fpc("");
    let request = PlanRequest { rate_hz: 1000.0, ..moving_six_dof_request() };
    let (s, _) = plan(&mut planner, &request);
    let dt = 1e-3;
    for i in (1..s.len() - 1).step_by(97) {
        for d in 0..6 {
            let velocity = (s[i + 1].position[d] - s[i - 1].position[d]) / (2.0 * dt);
            let acceleration = (s[i + 1].velocity[d] - s[i - 1].velocity[d]) / (2.0 * dt);
            assert!((velocity - s[i].velocity[d]).abs() < 1e-4, "velocity of DoF {d} at sample {i}");
            assert!(
                (acceleration - s[i].acceleration[d]).abs() < 1e-2,
                "acceleration of DoF {d} at sample {i}"
            );
        }
    }
}

#[test]
fn the_final_error_on_the_published_basis_is_at_floating_point_level() {
    let Some(path) = published_basis() else { return };
    let mut planner = fpc(&format!("basis = {:?}\nseed = 3", path.display().to_string()));
    for scene in generate(SceneClass::ThreeLarge, 20, 5, 0.2, 100.0).unwrap() {
        let (samples, _) = plan(&mut planner, &scene);
        let last = samples.last().unwrap();
        let error = norm3(&[
            last.position[0] - scene.goal.position[0],
            last.position[1] - scene.goal.position[1],
            last.position[2] - scene.goal.position[2],
        ]);
        assert!(error < 1e-13, "final error {error:e} m");
    }
}

#[test]
fn no_output_segment_of_any_class_touches_an_inflated_obstacle() {
    let mut planner = fpc("samples = 1000\nclearance = 0.2\nseed = 11");
    let mut searched = 0;
    for class in SceneClass::ALL {
        for scene in generate(class, 30, 2, 0.2, 100.0).unwrap() {
            let obstacles = ObstacleSet::new(&scene.obstacles).unwrap();
            let (samples, report) = plan(&mut planner, &scene);
            if report.stage != PlanStage::Direct {
                searched += 1;
            }
            // Between two samples the curve deviates from the chord by at most
            // dt²/8 · max |a|; allow that (a few micrometres at 100 Hz).
            let max_acceleration = samples.iter().map(|s| norm3(&s.acceleration)).fold(0.0, f64::max);
            let tolerance = 0.01_f64.powi(2) / 8.0 * max_acceleration + 1e-9;
            let (distance, index) = obstacles.polyline_distance(samples.iter().map(point));
            assert!(
                distance >= 0.2 - tolerance,
                "{}: path within {distance} m of obstacle {index:?}",
                class.label()
            );
        }
    }
    assert!(searched > 100, "the scenes must exercise the via-point search ({searched} of 120 did)");
}

#[test]
fn nothing_passes_through_an_obstacle_between_sparse_samples() {
    // The plan does not depend on the output rate: planned at 2 Hz (11 samples for 5 s, whose
    // chords could cut through a sphere), the dense 1 kHz sampling of the same plan keeps the
    // clearance everywhere, and the two agree at the shared instants.
    let mut planner = fpc("seed = 4");
    for scene in generate(SceneClass::OneLarge, 10, 9, 0.2, 2.0).unwrap() {
        let (sparse, _) = plan(&mut planner, &scene);
        let dense_request = PlanRequest { rate_hz: 1000.0, ..scene.clone() };
        let (dense, _) = plan(&mut planner, &dense_request);
        let obstacles = ObstacleSet::new(&scene.obstacles).unwrap();
        let (distance, _) = obstacles.polyline_distance(dense.iter().map(point));
        assert!(distance >= 0.2 - 1e-6, "dense path within {distance} m");
        for s in &sparse {
            let matching = &dense[(s.t * 1000.0).round() as usize];
            assert!((0..3).all(|d| (matching.position[d] - s.position[d]).abs() < 1e-12));
        }
    }
}

#[test]
fn other_parry_shapes_are_avoided_too() {
    let mut planner = fpc("clearance = 0.1");
    let mut request = PlanRequest::point_to_point([-0.4, 0.0, 0.0], [0.4, 0.0, 0.0], 4.0, 100.0);
    request.obstacles = vec![
        Obstacle::Box {
            center: [0.0, 0.0, 0.0],
            half_extents: [0.05, 0.2, 0.2],
            rotation_rpy: [0.0, 0.0, 0.4],
        },
        Obstacle::Capsule { a: [0.2, -0.3, 0.15], b: [0.2, 0.3, 0.15], radius: 0.04 },
        Obstacle::ConvexHull {
            points: vec![[-0.2, 0.1, -0.1], [-0.1, 0.1, -0.1], [-0.15, 0.2, -0.1], [-0.15, 0.15, 0.05]],
        },
    ];
    let (samples, report) = plan(&mut planner, &request);
    assert_ne!(report.stage, PlanStage::Direct, "the box blocks the straight reach");
    let (distance, _) =
        ObstacleSet::new(&request.obstacles).unwrap().polyline_distance(samples.iter().map(point));
    assert!(distance >= 0.1 - 1e-5, "path within {distance} m of a shape");
}

#[test]
fn forced_via_points_are_passed_at_their_times_with_continuous_derivatives() {
    let mut planner = fpc("");
    let mut request = PlanRequest::point_to_point([-0.3, 0.3, 0.0], [0.3, -0.3, 0.1], 4.0, 1000.0);
    request.via_points = vec![
        ViaPoint { position: [0.0, 0.4, 0.3], time: 1.5 },
        ViaPoint { position: [0.2, 0.1, 0.2], time: 2.5 },
    ];
    let (samples, report) = plan(&mut planner, &request);
    assert_eq!(report.via_points, request.via_points);
    assert_eq!(report.stage, PlanStage::Direct);
    for via in &request.via_points {
        let i = (via.time * 1000.0).round() as usize;
        let s = &samples[i];
        assert!((s.t - via.time).abs() < 1e-12);
        assert!(
            (0..3).all(|d| (s.position[d] - via.position[d]).abs() < 1e-12),
            "missed {via:?}: {:?}",
            s.position
        );
    }
    // At a forced via point the velocity is the central difference of its neighbours and the
    // acceleration is zero; the sample at the via time starts the next segment, the one just
    // before ends the previous one: together they show position and velocity continuity.
    let waypoints =
        [([-0.3, 0.3, 0.0], 0.0), ([0.0, 0.4, 0.3], 1.5), ([0.2, 0.1, 0.2], 2.5), ([0.3, -0.3, 0.1], 4.0)];
    for w in 1..3 {
        let i = (waypoints[w].1 * 1000.0_f64).round() as usize;
        let s = &samples[i];
        for d in 0..3 {
            let expected =
                (waypoints[w + 1].0[d] - waypoints[w - 1].0[d]) / (waypoints[w + 1].1 - waypoints[w - 1].1);
            assert!(
                (s.velocity[d] - expected).abs() < 1e-9,
                "via velocity DoF {d}: {} vs {expected}",
                s.velocity[d]
            );
            assert!(s.acceleration[d].abs() < 1e-8, "via acceleration DoF {d}: {}", s.acceleration[d]);
            let before = &samples[i - 1];
            // Taylor steps over 1 ms: a jump in position or velocity would show as an error of
            // its own size; continuous ones leave errors of order jerk · dt² (≲ 1e-4 here).
            let predicted = before.position[d] + 1e-3 * before.velocity[d] + 0.5e-6 * before.acceleration[d];
            assert!((predicted - s.position[d]).abs() < 1e-7, "position continuity DoF {d}");
            let step = (before.velocity[d] + 1e-3 * before.acceleration[d] - s.velocity[d]).abs();
            assert!(step < 1e-4, "velocity continuity DoF {d}: {step}");
        }
    }
}

#[test]
fn a_sampled_via_point_follows_the_papers_timing_and_velocity_rules() {
    let mut planner = fpc("seed = 2");
    let mut request = PlanRequest::point_to_point([-0.4, 0.0, 0.0], [0.4, 0.1, 0.0], 5.0, 100.0);
    request.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.05, 0.0], radius: 0.1 }];
    let (samples, report) = plan(&mut planner, &request);
    assert_eq!(report.stage, PlanStage::OneViaPoint);
    let via = report.via_points[0];
    let (s, g) = ([-0.4, 0.0, 0.0], [0.4, 0.1, 0.0]);
    let (a, b) = (
        norm3(&[via.position[0] - s[0], via.position[1] - s[1], via.position[2] - s[2]]),
        norm3(&[g[0] - via.position[0], g[1] - via.position[1], g[2] - via.position[2]]),
    );
    assert!((via.time - 5.0 * a / (a + b)).abs() < 1e-12, "via time proportional to path length");
    // At the via point: velocity = mean velocity (goal − start)/T, acceleration = 0. The
    // sample nearest the via time is checked through the derivatives' continuity bound.
    let i = samples.iter().position(|x| x.t >= via.time).unwrap();
    let (before, after) = (&samples[i - 1], &samples[i]);
    let fraction = (via.time - before.t) / (after.t - before.t);
    for d in 0..3 {
        let velocity = before.velocity[d] + fraction * (after.velocity[d] - before.velocity[d]);
        assert!((velocity - (g[d] - s[d]) / 5.0).abs() < 2e-3, "via velocity on DoF {d}: {velocity}");
    }
}

#[test]
fn the_published_basis_gives_a_bell_shaped_speed_profile() {
    let Some(path) = published_basis() else { return };
    let mut planner = fpc(&format!("basis = {:?}", path.display().to_string()));
    let request = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 100.0);
    let (samples, _) = plan(&mut planner, &request);
    let speed: Vec<f64> = samples.iter().map(|s| norm3(&s.velocity)).collect();
    let (peak, peak_speed) =
        speed.iter().copied().enumerate().fold((0, 0.0), |b, (i, v)| if v > b.1 { (i, v) } else { b });
    let length: f64 = samples
        .windows(2)
        .map(|w| {
            norm3(&[
                w[1].position[0] - w[0].position[0],
                w[1].position[1] - w[0].position[1],
                w[1].position[2] - w[0].position[2],
            ])
        })
        .sum();
    let timing = samples[peak].t / 5.0;
    let ratio = peak_speed / (length / 5.0);
    // ../shared/data/README.md: peak at about 52 %, peak speed about 2.0 × mean.
    assert!((0.50..0.54).contains(&timing), "peak at {timing}");
    assert!((1.95..2.05).contains(&ratio), "peak/mean {ratio}");
    // Unimodal: speed rises to the peak and falls after it.
    assert!(speed[..peak].windows(2).all(|w| w[1] >= w[0] - 1e-12), "speed rises monotonically");
    assert!(speed[peak..].windows(2).all(|w| w[1] <= w[0] + 1e-12), "speed falls monotonically");
}

#[test]
fn no_collision_free_candidate_is_reported_as_a_failure() {
    // A sampling box far from the reach: every candidate's path crosses the sphere.
    let mut planner =
        fpc("samples = 50\nworkspace = { min = [-0.01, -0.01, -0.01], max = [0.01, 0.01, 0.01] }");
    let mut request = PlanRequest::point_to_point([-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], 3.0, 100.0);
    request.obstacles = vec![
        Obstacle::Sphere { center: [0.0, 0.3, 0.0], radius: 0.1 },
        Obstacle::Sphere { center: [0.0, -0.05, 0.0], radius: 0.02 },
    ];
    let error = planner.plan(&request, &mut Vec::new()).unwrap_err();
    let PlanError::NoSolution(message) = &error else { panic!("expected no solution, got {error}") };
    assert!(message.contains("no collision-free trajectory"), "{message}");
    assert!(message.contains("50 one-via-point candidates"), "{message}");
}

#[test]
fn the_second_stage_is_used_and_reported_when_one_via_point_is_not_enough() {
    // With a small sample budget, a single via point often fails in class-1 scenes while
    // the second stage (pairs of via points) still finds a way.
    let mut one_only = fpc("samples = 5\nsecond_stage = false\nseed = 5");
    let mut two_stage = fpc("samples = 5\nseed = 5");
    let mut found = 0;
    for scene in generate(SceneClass::FiveSmall, 100, 3, 0.2, 100.0).unwrap() {
        let one = one_only.plan(&scene, &mut Vec::new());
        let mut samples = Vec::new();
        let two = two_stage.plan(&scene, &mut samples);
        match (&one, &two) {
            (Err(PlanError::NoSolution(_)), Ok(report)) => {
                found += 1;
                assert_eq!(
                    report.stage,
                    PlanStage::TwoViaPoints,
                    "the report says the second stage was used"
                );
                assert!(report.via_points.len() >= 2);
                let (d, _) =
                    ObstacleSet::new(&scene.obstacles).unwrap().polyline_distance(samples.iter().map(point));
                assert!(d >= 0.2 - 1e-5, "two-via path within {d} m");
            }
            (Ok(a), Ok(b)) => assert_eq!(a, b, "when one via point suffices, the second stage is not used"),
            (Err(PlanError::NoSolution(_)), Err(PlanError::NoSolution(_))) => {}
            other => panic!("unexpected outcomes {other:?}"),
        }
    }
    assert!(found >= 3, "only {found} scenes needed the second stage");
}

#[test]
fn starts_goals_and_via_points_inside_obstacles_are_rejected_by_name() {
    let mut planner = fpc("clearance = 0.1");
    let mut request = PlanRequest::point_to_point([0.0, 0.0, 0.0], [0.5, 0.0, 0.0], 2.0, 100.0);
    request.obstacles = vec![
        Obstacle::Sphere { center: [0.5, 0.5, 0.5], radius: 0.05 },
        Obstacle::Sphere { center: [0.02, 0.0, 0.0], radius: 0.1 },
    ];
    let error = planner.plan(&request, &mut Vec::new()).unwrap_err().to_string();
    assert!(error.contains("start") && error.contains("inside obstacles[1]"), "{error}");
    request.obstacles = vec![Obstacle::Sphere { center: [0.65, 0.0, 0.0], radius: 0.1 }];
    let error = planner.plan(&request, &mut Vec::new()).unwrap_err().to_string();
    assert!(error.contains("goal") && error.contains("inside the clearance of 0.1 m"), "{error}");
    request.obstacles = vec![Obstacle::Sphere { center: [0.25, 0.3, 0.0], radius: 0.1 }];
    request.via_points = vec![ViaPoint { position: [0.25, 0.3, 0.05], time: 1.0 }];
    let error = planner.plan(&request, &mut Vec::new()).unwrap_err().to_string();
    assert!(error.contains("via_points[0]"), "{error}");
}

#[test]
fn plans_are_deterministic_for_a_seed_and_depend_on_it() {
    let scenes = generate(SceneClass::FiveSmall, 8, 3, 0.2, 50.0).unwrap();
    let run = |seed: u64| -> Vec<Vec<ViaPoint>> {
        let mut planner = fpc(&format!("seed = {seed}"));
        scenes.iter().map(|s| plan(&mut planner, s).1.via_points).collect()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2), "different seeds draw different candidates");
}

/// The compact form (`plan_pieces` through the plugin's C ABI: the plan's cubic pieces) and
/// the dense samples of the same plan agree at every sample time (the plugin writes its
/// samples from its pieces, so exactly; `at` finds the piece itself, so to rounding), for a direct
/// plan, a plan with via points (several legs) and a 6-DoF plan with via points (merged
/// breaks); the pieces join with continuous position, velocity and acceleration.
#[test]
fn the_compact_form_is_the_dense_plan() {
    use humotion_sdk::{Piece, Pieces};
    let mut bases = vec![String::new()];
    if let Some(path) = published_basis() {
        bases.push(format!("basis = {:?}", path.display().to_string()));
    }
    let around = {
        let mut r = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 1000.0);
        r.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.0, 0.0], radius: 0.2 }];
        r
    };
    let six_around = {
        let mut r = moving_six_dof_request();
        r.obstacles = vec![Obstacle::Sphere { center: [0.03, 0.07, -0.05], radius: 0.1 }];
        r
    };
    for params in bases {
        let mut planner = fpc(&format!("samples = 500\nclearance = 0.05\n{params}"));
        assert!(planner.offers_pieces());
        let mut pieces: Vec<Piece> = Vec::new();
        let mut legs = Vec::new();
        for request in [moving_six_dof_request(), around.clone(), six_around.clone()] {
            let mut dense = Vec::new();
            let report = planner.plan(&request, &mut dense).unwrap();
            let compact_report = planner.plan_pieces(&request, &mut pieces).unwrap();
            assert_eq!(report, compact_report);
            legs.push(report.via_points.len());
            let compact = Pieces::new(request.dof_count, &pieces, request.duration).unwrap();
            assert_eq!(compact.span(), (0.0, request.duration));
            let jumps = compact.largest_jumps();
            assert!(jumps[0] < 1e-12 && jumps[1] < 1e-9 && jumps[2] < 1e-6, "jumps at the breaks: {jumps:?}");
            let mut at = Sample::default();
            let (mut position, mut velocity, mut acceleration) = (0.0_f64, 0.0_f64, 0.0_f64);
            for s in &dense {
                compact.at(s.t, &mut at);
                for d in 0..request.dof_count {
                    position = position.max((at.position[d] - s.position[d]).abs());
                    velocity = velocity.max((at.velocity[d] - s.velocity[d]).abs());
                    acceleration = acceleration.max((at.acceleration[d] - s.acceleration[d]).abs());
                }
            }
            // Rounding: at a knot time one side may take the piece to the left at its end and
            // the other the piece to the right at its start, and the basis' splines join
            // there to its rounding (measured: 2e-16 m, 5e-12 m/s, 6e-16 m/s²).
            assert!(
                position < 1e-12 && velocity < 1e-10 && acceleration < 1e-8,
                "{:?}: {position:e} {velocity:e} {acceleration:e} ({} via points)",
                request.dof_count,
                report.via_points.len()
            );
            // And the host-side dense writer gives the same samples as `at`.
            let mut resampled = vec![Sample::default(); dense.len()];
            compact.sample_into(request.rate_hz, &mut resampled);
            for (r, s) in resampled.iter().zip(&dense) {
                assert!((r.t - s.t).abs() < 1e-12);
                compact.at(r.t, &mut at);
                assert_eq!(
                    (r.position, r.velocity, r.acceleration),
                    (at.position, at.velocity, at.acceleration)
                );
            }
            // The plugin writes its samples from the same pieces with the same sampler: the
            // host's samples of the pieces that crossed the ABI are the plugin's, bit for bit.
            assert_eq!(resampled, dense);
        }
        // The cases meant: a direct plan, then via points (several legs) in 3 and 6 DoFs.
        assert!(legs[0] == 0 && legs[1] >= 1 && legs[2] >= 1, "via points per case: {legs:?}");
    }
}

/// A reach along x in 2 s with a ball crossing it along y at `speed` (m/s), meeting the
/// straight path half-way; as a constant velocity, or as a path that stops and turns back.
fn crossing(speed: f64, as_path: bool) -> PlanRequest {
    let mut request = PlanRequest::point_to_point([-0.3, 0.3, 0.0], [0.3, 0.3, 0.0], 2.0, 2000.0);
    let start_y = 0.3 - speed * 1.0;
    request.obstacles = vec![Obstacle::Sphere { center: [0.0, start_y, 0.0], radius: 0.08 }];
    request.obstacle_motions = vec![if as_path {
        ObstacleMotion::Path(vec![
            MotionKnot { time: 0.0, offset: [0.0; 3] },
            MotionKnot { time: 1.2, offset: [0.0, 1.2 * speed, 0.0] },
            MotionKnot { time: 1.7, offset: [0.05, 0.9 * speed, 0.0] },
        ])
    } else {
        ObstacleMotion::Velocity([0.0, speed, 0.0])
    }];
    request
}

/// The smallest signed distance of the samples from the obstacles where they are at each
/// sample's time (an independent check, sample by sample).
fn moving_clearance(request: &PlanRequest, samples: &[Sample]) -> f64 {
    let set = ObstacleSet::new(&request.obstacles).unwrap();
    samples
        .iter()
        .flat_map(|s| {
            (0..request.obstacles.len()).map(|i| {
                let o = request.obstacle_motion(i).offset_at(s.t);
                let p = point(s);
                set.signed_distance_to(i, [p[0] - o[0], p[1] - o[1], p[2] - o[2]])
            })
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn obstacles_that_move_are_cleared_where_they_are_at_every_instant() {
    let clearance = 0.05;
    let mut planner = fpc(&format!("clearance = {clearance}"));
    for speed in [0.2, 0.5, 1.0] {
        for as_path in [false, true] {
            let request = crossing(speed, as_path);
            let (samples, report) = plan(&mut planner, &request);
            // Sampled at 2 kHz: every sample keeps the clearance from the ball where it is then.
            let distance = moving_clearance(&request, &samples);
            assert!(
                distance >= clearance - 1e-9,
                "speed {speed}, path {as_path}: {distance} m from the moving ball ({report:?})"
            );
            assert!(
                report.stage != PlanStage::Direct,
                "the direct reach meets the ball: it had to go around"
            );
            assert!(boundary_error(samples.last().unwrap(), &request.goal, 3)[0] < 1e-9);
            // The same plan made for the ball frozen where it is written goes through it.
            let mut frozen = request.clone();
            frozen.obstacle_motions.clear();
            let (blind, _) = plan(&mut planner, &frozen);
            assert!(
                moving_clearance(&request, &blind) < clearance,
                "speed {speed}, path {as_path}: planning for the frozen ball happens to be clear, the test shows nothing"
            );
        }
    }
}

#[test]
fn a_goal_where_a_moving_obstacle_will_be_is_rejected_at_that_time() {
    let mut planner = fpc("clearance = 0.05");
    let mut request = crossing(0.5, false);
    // The ball sits on the goal at the end: 0.5 m/s along y for 2 s from 1 m below it.
    request.obstacles = vec![Obstacle::Sphere { center: [0.3, -0.7, 0.0], radius: 0.08 }];
    let error = planner.plan(&request, &mut Vec::new()).unwrap_err();
    let PlanError::InvalidRequest(message) = &error else { panic!("{error}") };
    assert!(message.contains("goal") && message.contains("t = 2 s"), "{message}");
    // Frozen where it is written it is 1 m away, and the reach is planned.
    request.obstacle_motions.clear();
    plan(&mut planner, &request);
}

/// The links' clearance (m) along `samples` from `obstacles` moving as `motions` say, by the
/// host's own kinematic rollout of the human arm from `start_posture`.
fn arm_clearance(
    samples: &[Sample],
    start_posture: &[f64],
    obstacles: &[Obstacle],
    motions: &[humotion_sdk::ObstacleMotion],
) -> f64 {
    use humotion_sim::rollout::{ArmRollout, ROLLOUT_RATE_HZ, RolloutSettings};
    let spec = humotion_sim::ArmSpec::human();
    let mut rollout = ArmRollout::new(&spec, RolloutSettings::default()).unwrap();
    rollout.set_motions(motions);
    let held = rollout.hand_rotation(start_posture).unwrap();
    let end = samples.last().unwrap().t;
    let count = (end * ROLLOUT_RATE_HZ).ceil() as usize + 1;
    let poses = (0..count).map(|i| {
        let t = (i as f64 / ROLLOUT_RATE_HZ).min(end);
        let s = humotion_sim::reference_at(samples, 3, t);
        let mut pose = humotion_model::pose_from_rpy([s.position[0], s.position[1], s.position[2]], [0.0; 3]);
        pose.rotation = held;
        (t, pose)
    });
    let set = ObstacleSet::new(obstacles).unwrap();
    rollout.run(start_posture, &set, poses, f64::NEG_INFINITY).unwrap().min_clearance
}

#[test]
fn the_arm_aware_plan_keeps_the_links_clear_of_a_ball_where_it_moves() {
    // The human arm's reach of the simulation tests; a ball 0.3 m behind the upper arm's
    // way that moves forward into it by t = 1 s (the upper arm meets it there without
    // avoidance: `humotion sim` without repulsion collides at 0.58 s).
    let mut request = PlanRequest::point_to_point([0.4054, -0.1624, -0.1735], [0.55, -0.1, 0.05], 3.0, 100.0);
    request.obstacles = vec![Obstacle::Sphere { center: [-0.18, -0.27, -0.10], radius: 0.03 }];
    let knot = |time: f64, x: f64| MotionKnot { time, offset: [x, 0.0, 0.0] };
    request.obstacle_motions = vec![ObstacleMotion::Path(vec![knot(0.0, 0.0), knot(1.0, 0.3)])];
    let spec = humotion_sim::ArmSpec::human();
    let mut sim = humotion_sim::Simulator::new(spec.clone(), humotion_sim::SimSettings::default()).unwrap();
    let start = Sample { position: request.start.position, ..Sample::default() };
    let posture = sim.initial_posture(&start, 3).unwrap();
    let link_clearance = 0.01;
    request.arm = Some(std::sync::Arc::new(spec.describe(posture.clone(), link_clearance)));
    let mut planner = fpc("samples = 200\nclearance = 0.1\nseed = 3\n");
    let (aware, _) = plan(&mut planner, &request);
    let motions = request.obstacle_motions.clone();
    let kept = arm_clearance(&aware, &posture, &request.obstacles, &motions);
    // The planner's own rollout samples the plan's knots, this one the samples: a few mm.
    // Measured: 0.0117 m kept; the frozen ball's plan 0.0041 m.
    assert!(kept >= link_clearance - 2e-3, "the arm-aware plan keeps {kept} m");
    // The same request with the ball frozen where it is written: the plan the arm check
    // accepts for that scene brings a link into the ball as it truly moves.
    let frozen = PlanRequest { obstacle_motions: Vec::new(), ..request.clone() };
    let (blind, _) = plan(&mut planner, &frozen);
    let met = arm_clearance(&blind, &posture, &request.obstacles, &motions);
    assert!(met < link_clearance, "the plan for the frozen ball keeps {met} m: the motion mattered nothing");
    // The hand's own plan keeps its clearance from the ball where it is at every instant.
    assert!(moving_clearance(&request, &aware) >= 0.1 - 1e-9);
}
