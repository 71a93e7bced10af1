//! The simulated arm under the computed-torque controller: tracking, whole-arm obstacle
//! avoidance through the null space, the projector, the integrators' energy behaviour, the
//! reference interpolation and the capsule distances.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_computed_torque::{ComputedTorque, Params};
use humotion_model::nalgebra::{DVector, Matrix6xX, Vector3};
use humotion_model::{Workspace, human_arm};
use humotion_sdk::{ControlError, ControlInput, Controller, JointState, Obstacle, Sample};
use humotion_sim::{ArmSpec, Integrator, SimError, SimSettings, SimSummary, Simulator, reference_at};

/// A 5 s minimum-jerk reach at 100 Hz from `start` by `delta` (a quintic in time).
fn reach(start: [f64; 3], delta: [f64; 3]) -> Vec<Sample> {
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

struct Setup {
    sim: Simulator,
    spec: ArmSpec,
    trajectory: Vec<Sample>,
}

/// The reach of these tests: 0.15 m forward, 0.05 m in, 0.20 m up from the rest hand position.
fn setup() -> Setup {
    let spec = ArmSpec::human();
    let mut sim = Simulator::new(spec.clone(), SimSettings::default()).unwrap();
    let start = sim.hand_pose(&spec.rest_posture).unwrap().translation.vector;
    let trajectory = reach([start.x, start.y, start.z], [0.15, 0.05, 0.20]);
    Setup { sim, spec, trajectory }
}

fn controller(spec: &ArmSpec, params: &str, obstacles: &[Obstacle]) -> ComputedTorque {
    let params: Params = toml::from_str(params).unwrap();
    ComputedTorque::new(human_arm(), params, &spec.rest_posture, obstacles).unwrap()
}

/// A sphere beside the elbow's path: 6.5 cm out and 2 cm up from where the elbow is at
/// mid-reach without obstacles, radius 3 cm (the upper-arm capsule needs 8 cm).
fn elbow_obstacle(s: &mut Setup) -> Obstacle {
    let mut mid = Vec::new();
    let mut plain = controller(&s.spec, "", &[]);
    s.sim
        .run(&mut plain, &s.trajectory, 3, &[], 0.0, |row| {
            if (row.t - 2.5).abs() < 1e-9 {
                mid = row.q.to_vec();
            }
        })
        .unwrap();
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    arm.update(&mut ws, &mid, &[0.0; 7]).unwrap();
    let elbow = arm.point_position(&ws, &arm.frame("elbow_link").unwrap(), &Vector3::zeros());
    Obstacle::Sphere { center: [elbow.x, elbow.y - 0.065, elbow.z + 0.02], radius: 0.03 }
}

#[test]
fn the_arm_tracks_a_reach_to_micrometres() {
    let mut s = setup();
    let mut c = controller(&s.spec, "", &[]);
    let summary = s.sim.run(&mut c, &s.trajectory, 3, &[], 0.5, |_| {}).unwrap();
    // Measured: final 5.6e-7 m, RMS 2.2e-6 m, max 3.0e-6 m.
    assert!(summary.final_position_error < 1e-5, "{summary:?}");
    assert!(summary.tracking_rms_position < 1e-5, "{summary:?}");
    assert!(summary.max_position_error < 2e-5, "{summary:?}");
    assert!(summary.settled_position_error < 1e-6, "{summary:?}");
    assert!(summary.tracking_rms_orientation < 1e-5, "the held orientation: {summary:?}");
    assert_eq!(summary.steps, 5501);
    assert_eq!(summary.saturated_steps, 0);
    assert_eq!(summary.max_limit_excursion, 0.0);
    assert!(summary.mean_jerk_translation > 0.0 && summary.mean_jerk_translation < 0.2, "{summary:?}");
}

#[test]
fn null_space_repulsion_keeps_the_arm_clear_where_the_plain_controller_collides() {
    let mut s = setup();
    let obstacle = elbow_obstacle(&mut s);
    let run = |s: &mut Setup, params: &str| -> SimSummary {
        let mut c = controller(&s.spec, params, std::slice::from_ref(&obstacle));
        s.sim.run(&mut c, &s.trajectory, 3, std::slice::from_ref(&obstacle), 0.0, |_| {}).unwrap()
    };
    let plain = run(&mut s, "repulsion_gain = 0.0\nlink_repulsion_gain = 0.0");
    let (_, link, _) =
        plain.first_collision.clone().expect("without repulsion the upper arm hits the sphere");
    assert_eq!(link, "upper_arm");
    assert!(plain.min_clearance < -0.005, "{plain:?}");
    let repelled = run(&mut s, "");
    assert!(repelled.first_collision.is_none(), "{repelled:?}");
    assert!(repelled.min_clearance > 0.005, "{repelled:?}");
    // The hand does not feel the elbow being pushed: the projector is dynamically consistent.
    assert!(repelled.tracking_rms_position < 2e-5, "{repelled:?}");
    assert!(repelled.final_position_error < 1e-5, "{repelled:?}");
}

#[test]
fn the_redundancy_follows_a_rollouts_postures_and_keeps_their_clearance() {
    use humotion_geometry::ObstacleSet;
    use humotion_sim::rollout::{ArmRollout, PostureTrack, ROLLOUT_RATE_HZ, RolloutSettings};
    let mut s = setup();
    let obstacle = elbow_obstacle(&mut s);
    let obstacles = std::slice::from_ref(&obstacle);
    // The rollout along the reach, with its null-space push away from the sphere.
    let mut rollout = ArmRollout::new(&s.spec, RolloutSettings::default()).unwrap();
    let held = rollout.hand_rotation(&s.spec.rest_posture).unwrap();
    let step = 1.0 / ROLLOUT_RATE_HZ;
    let poses = (0..=(5.0 * ROLLOUT_RATE_HZ) as usize).map(|i| {
        let t = i as f64 * step;
        let r = reference_at(&s.trajectory, 3, t);
        let mut pose = humotion_model::pose_from_rpy([r.position[0], r.position[1], r.position[2]], [0.0; 3]);
        pose.rotation = held;
        (t, pose)
    });
    let mut track = PostureTrack::new(7);
    let set = ObstacleSet::new(obstacles).unwrap();
    let planned = rollout
        .run_recording(&s.spec.rest_posture, &set, poses, f64::NEG_INFINITY, Some(&mut track))
        .unwrap();
    assert_eq!(track.len(), 251);
    // The clearance along the recorded postures alone is the rollout's own.
    let set_again = ObstacleSet::new(obstacles).unwrap();
    let along = rollout.track_clearance(&track, &set_again).unwrap();
    assert!((along.min_clearance - planned.min_clearance).abs() < 1e-12, "{along:?} vs {planned:?}");
    assert!(planned.min_clearance > 0.005, "the rollout clears the sphere: {planned:?}");
    // Executed without any repulsion in the controller: only the postures steer the elbow.
    s.sim.follow_postures(Some(track.clone())).unwrap();
    let mut c = controller(&s.spec, "repulsion_gain = 0.0\nlink_repulsion_gain = 0.0", obstacles);
    let mut worst: f64 = 0.0;
    let mut expected = vec![0.0; 7];
    let summary = s
        .sim
        .run(&mut c, &s.trajectory, 3, obstacles, 0.0, |row| {
            track.at(row.t, &mut expected);
            worst = row.q.iter().zip(&expected).fold(worst, |w, (q, e)| w.max((q - e).abs()));
        })
        .unwrap();
    s.sim.follow_postures(None).unwrap();
    // Measured: within 0.032 rad of the rollout, 7.7 mm clear where it planned 9.6 mm; the
    // hand to micrometres.
    assert!(worst < 0.05, "the joints stay within {worst} rad of the rollout");
    assert!(summary.first_collision.is_none(), "{summary:?}");
    assert!(
        summary.min_clearance > planned.min_clearance - 0.005,
        "{} vs planned {}",
        summary.min_clearance,
        planned.min_clearance
    );
    assert!(summary.tracking_rms_position < 2e-5 && summary.final_position_error < 1e-5, "{summary:?}");
    // The same controller without the postures hits the sphere (the test above).
    let mut plain = controller(&s.spec, "repulsion_gain = 0.0\nlink_repulsion_gain = 0.0", obstacles);
    let unguided = s.sim.run(&mut plain, &s.trajectory, 3, obstacles, 0.0, |_| {}).unwrap();
    assert!(unguided.first_collision.is_some(), "{unguided:?}");
    // A track for another arm is refused.
    assert!(s.sim.follow_postures(Some(PostureTrack::new(6))).is_err());
}

#[test]
fn a_posture_reference_that_is_not_finite_or_of_another_size_is_refused() {
    let s = setup();
    let mut c = controller(&s.spec, "", &[]);
    let q = s.spec.rest_posture.clone();
    let qd = vec![0.0; 7];
    c.activate(&JointState { position: &q, velocity: &qd }).unwrap();
    let reference = Sample::default();
    let mut torques = vec![0.0; 7];
    let mut posture = q.clone();
    posture[3] = f64::NAN;
    let mut update = |posture: &[f64]| -> Result<(), ControlError> {
        let input = ControlInput {
            time: 0.0,
            period: 1e-3,
            state: JointState { position: &q, velocity: &qd },
            reference: &reference,
            reference_dofs: 3,
            posture_reference: Some(posture),
            obstacles: &[],
        };
        c.update(&input, &mut torques)
    };
    let error = update(&posture).unwrap_err().to_string();
    assert!(
        error.contains("posture reference") && error.contains("`elbow_flexion`") && error.contains("NaN"),
        "{error}"
    );
    let error = update(&q[..6]).unwrap_err().to_string();
    assert!(error.contains("6 joints"), "{error}");
}

#[test]
fn null_space_torques_do_not_accelerate_the_hand_with_the_consistent_projector_only() {
    let spec = ArmSpec::human();
    let q = [0.4, 0.3, 0.1, 1.1, 0.2, 0.1, -0.1];
    let qd = [0.0; 7];
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    arm.update(&mut ws, &q, &qd).unwrap();
    arm.factor_mass_matrix(&mut ws).unwrap();
    let mut jacobian = Matrix6xX::zeros(7);
    arm.frame_jacobian(&ws, &arm.tip(), &mut jacobian);
    let mut reference = Sample::default();
    let hand = arm.frame_pose(&ws, &arm.tip());
    reference.position[..3].copy_from_slice(hand.translation.vector.as_slice());
    reference.position[3..6].copy_from_slice(&humotion_model::rpy_of(&hand.rotation));
    // Two controllers that differ only in posture stiffness: the difference of their torques
    // is a pure null-space torque.
    let hand_acceleration = |projector: &str| {
        let mut torques = [[0.0; 7]; 2];
        for (k, stiffness) in [0.0, 20.0].iter().enumerate() {
            let mut c = controller(
                &spec,
                &format!(
                    "posture_stiffness = {stiffness:.1}\nnull_space = \"{projector}\"\njoint_limits = {}",
                    projector != "paper"
                ),
                &[],
            );
            let state = JointState { position: &q, velocity: &qd };
            c.activate(&state).unwrap();
            let input = ControlInput {
                time: 0.0,
                period: 1e-3,
                state,
                reference: &reference,
                reference_dofs: 6,
                posture_reference: None,
                obstacles: &[],
            };
            c.update(&input, &mut torques[k]).unwrap();
        }
        let mut difference: Vec<f64> = (0..7).map(|i| torques[1][i] - torques[0][i]).collect();
        let size = difference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(size > 0.1, "the posture term must act: {size}");
        arm.solve_mass_matrix(&ws, &mut difference);
        (&jacobian * DVector::from_vec(difference)).norm()
    };
    let consistent = hand_acceleration("dynamically_consistent");
    let paper = hand_acceleration("paper");
    // The consistent law leaves only the residue of its 1e-8 weight of the null space.
    assert!(consistent < 1e-5, "consistent projector moves the hand: {consistent:e}");
    assert!(
        paper > 1e-2 && paper > 1e4 * consistent,
        "the paper's P = I - JJᵀ should leak into the hand: {paper:e}"
    );
}

/// A controller that applies no torque: the arm falls and swings freely.
struct Limp;
impl Controller for Limp {
    fn activate(&mut self, _: &JointState<'_>) -> Result<(), ControlError> {
        Ok(())
    }
    fn update(&mut self, _: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError> {
        torques.fill(0.0);
        Ok(())
    }
}

#[test]
fn the_integrators_keep_energy_without_torque_or_friction() {
    let spec = ArmSpec::human();
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let mut energy_swing = |integrator: Integrator| {
        let settings = SimSettings { integrator, ..SimSettings::default() };
        let mut sim = Simulator::new(spec.clone(), settings).unwrap();
        // From rest with the arm raised forward: it swings down and back for 5 s.
        let raised = [0.6, 0.1, 0.0, 0.3, 0.0, 0.0, 0.0];
        let mut start = Sample::default();
        start.position[..3].copy_from_slice(sim.hand_pose(&raised).unwrap().translation.vector.as_slice());
        let (mut e0, mut worst, mut early, mut kinetic_max) = (f64::NAN, 0.0f64, 0.0, 0.0f64);
        sim.run(&mut Limp, &[start], 3, &[], 5.0, |row| {
            arm.update(&mut ws, row.q, row.qd).unwrap();
            let kinetic = arm.kinetic_energy(&ws);
            let e = kinetic + arm.potential_energy(&ws);
            if e0.is_nan() {
                e0 = e;
            }
            worst = worst.max((e - e0).abs());
            kinetic_max = kinetic_max.max(kinetic);
            if row.t <= 2.5 {
                early = worst;
            }
        })
        .unwrap();
        (worst, early, kinetic_max)
    };
    let (worst, _, kinetic) = energy_swing(Integrator::Rk4);
    assert!(kinetic > 1.0, "the arm must swing: {kinetic} J");
    assert!(worst < 1e-6 * kinetic, "RK4 energy error {worst:e} J");
    let (worst, early, kinetic) = energy_swing(Integrator::SemiImplicitEuler);
    // First order: about 2 % after 2.5 s, 5 % after 5 s on this swing (measured 2.2e-2 and
    // 5.2e-2 J of 2.5 J) — usable for quick runs, which is why RK4 is the default.
    assert!(worst < 4e-2 * kinetic, "semi-implicit Euler energy error {worst:e} J of {kinetic} J");
    assert!(early < 2e-2 * kinetic, "semi-implicit Euler energy error {early:e} J after 2.5 s");
}

#[test]
fn the_reference_interpolant_reproduces_a_quintic_between_samples() {
    let delta = [0.3, -0.2, 0.1];
    let trajectory = reach([0.1, 0.2, 0.3], delta);
    for t in [0.0, 0.013, 1.2345, 2.5, 4.999, 5.0] {
        let r = reference_at(&trajectory, 3, t);
        let s = t / 5.0;
        let p = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
        let v = (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / 5.0;
        let a = (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / 25.0;
        for d in 0..3 {
            assert!((r.position[d] - (trajectory[0].position[d] + delta[d] * p)).abs() < 1e-12, "t {t}");
            assert!((r.velocity[d] - delta[d] * v).abs() < 1e-10, "t {t}");
            assert!((r.acceleration[d] - delta[d] * a).abs() < 1e-8, "t {t}");
        }
    }
    // After the end it holds the goal at rest.
    let after = reference_at(&trajectory, 3, 7.0);
    assert_eq!(after.position, trajectory[500].position);
    assert_eq!(after.velocity, [0.0; 6]);
}

#[test]
fn link_clearances_agree_with_parry_capsules() {
    use parry3d_f64::math::{Pose, Vector};
    use parry3d_f64::shape::{Ball, Capsule};
    let mut s = setup();
    let obstacles = [
        Obstacle::Sphere { center: [0.25, -0.3, -0.1], radius: 0.05 },
        Obstacle::Sphere { center: [0.1, -0.1, -0.3], radius: 0.08 },
    ];
    let spec = ArmSpec::human();
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let mut c = controller(&s.spec, "repulsion_gain = 0.0", &obstacles);
    let mut checked = 0;
    s.sim
        .run(&mut c, &s.trajectory, 3, &obstacles, 0.0, |row| {
            if !((row.t * 1000.0).round() as usize).is_multiple_of(100) {
                return;
            }
            arm.update(&mut ws, row.q, row.qd).unwrap();
            for (k, capsule) in spec.capsules.iter().enumerate() {
                let end = |link: &str| arm.point_position(&ws, &arm.frame(link).unwrap(), &Vector3::zeros());
                let (a, b) = (end(&capsule.from), end(&capsule.to));
                let shape =
                    Capsule::new(Vector::new(a.x, a.y, a.z), Vector::new(b.x, b.y, b.z), capsule.radius);
                for (o, obstacle) in obstacles.iter().enumerate() {
                    let Obstacle::Sphere { center, radius } = obstacle else { unreachable!() };
                    let ball_pose = Pose::from_translation(Vector::new(center[0], center[1], center[2]));
                    let expected = parry3d_f64::query::distance(
                        &Pose::IDENTITY,
                        &shape,
                        &ball_pose,
                        &Ball::new(*radius),
                    )
                    .unwrap()
                    .distance;
                    let ours = row.distances[k * obstacles.len() + o];
                    if expected > 0.0 {
                        assert!((ours - expected).abs() < 1e-12, "{ours} vs parry {expected}");
                    } else {
                        assert!(ours <= 1e-12);
                    }
                }
            }
            checked += 1;
        })
        .unwrap();
    assert_eq!(checked, 51);
}

#[test]
fn bad_trajectories_and_arms_are_refused_with_the_reason() {
    let mut s = setup();
    let mut c = controller(&s.spec, "", &[]);
    let mut bad = s.trajectory.clone();
    bad[10].position[1] = f64::NAN;
    let error = s.sim.run(&mut c, &bad, 3, &[], 0.0, |_| {}).unwrap_err();
    assert!(matches!(error, SimError::Trajectory(ref m) if m.contains("t = 0.1")), "{error}");
    let far = reach([1.5, 0.0, 0.0], [0.1, 0.0, 0.0]);
    let error = s.sim.run(&mut c, &far, 3, &[], 0.0, |_| {}).unwrap_err().to_string();
    assert!(error.contains("start pose") && error.contains("inverse kinematics"), "{error}");
    assert!(s.sim.run(&mut c, &[], 3, &[], 0.0, |_| {}).is_err());

    let mut spec = ArmSpec::human();
    spec.capsules[0].to = "elbow".into();
    let error = Simulator::new(spec, SimSettings::default()).unwrap_err().to_string();
    assert!(error.contains("capsule `upper_arm`") && error.contains("`elbow`"), "{error}");
    let mut spec = ArmSpec::human();
    spec.rest_posture[3] = -1.0;
    let error = Simulator::new(spec, SimSettings::default()).unwrap_err().to_string();
    assert!(error.contains("elbow_flexion"), "{error}");
}

/// A controller that forwards to `inner` and claims to follow moving obstacles as told,
/// but, with `blind`, hands `inner` no obstacle states: it keeps the arm clear of the
/// obstacles only where they were configured.
struct Forwarding {
    inner: ComputedTorque,
    claims: bool,
    blind: bool,
}

impl Controller for Forwarding {
    fn describe(&self) -> humotion_sdk::ControllerInfo {
        humotion_sdk::ControllerInfo { moving_obstacles: self.claims, ..self.inner.describe() }
    }

    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError> {
        self.inner.activate(state)
    }

    fn update(&mut self, input: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError> {
        let seen = if self.blind { &[] } else { input.obstacles };
        self.inner.update(&ControlInput { obstacles: seen, ..*input }, torques)
    }
}

/// The elbow obstacle of [`elbow_obstacle`], written 0.3 m behind where it is (beyond the
/// links' influence distance of 0.15 m) and moving forward past the upper arm to it by
/// t = 2 s.
fn incoming_elbow_ball(s: &mut Setup) -> (Obstacle, humotion_sdk::ObstacleMotion) {
    use humotion_sdk::{MotionKnot, ObstacleMotion};
    let Obstacle::Sphere { center, radius } = elbow_obstacle(s) else { unreachable!() };
    let written = Obstacle::Sphere { center: [center[0] - 0.3, center[1], center[2]], radius };
    let knot = |time: f64, x: f64| MotionKnot { time, offset: [x, 0.0, 0.0] };
    (written, ObstacleMotion::Path(vec![knot(0.0, 0.0), knot(2.0, 0.3)]))
}

#[test]
fn a_ball_moving_into_the_elbow_is_repelled_where_it_is_not_where_it_was_written() {
    use humotion_sim::{Scene, Trajectory};
    let mut s = setup();
    let (ball, motion) = incoming_elbow_ball(&mut s);
    let obstacles = [ball];
    let motions = [motion.clone()];
    let scene = Scene { obstacles: &obstacles, motions: &motions };
    let spec = s.spec.clone();
    let run =
        |s: &mut Setup, params: &str, blind: bool, on_step: &mut dyn FnMut(&humotion_sim::ArmRow<'_>)| {
            let inner = controller(&spec, params, &obstacles);
            let mut c = Forwarding { inner, claims: true, blind };
            let mut reference = Trajectory::new(&s.trajectory, 3).unwrap();
            s.sim.run_following(&mut c, &mut reference, 3, scene, 0.0, on_step).unwrap()
        };
    let plain = run(&mut s, "repulsion_gain = 0.0\nlink_repulsion_gain = 0.0", false, &mut |_| {});
    let (t, link, _) = plain.first_collision.clone().expect("without repulsion the upper arm meets the ball");
    assert_eq!(link, "upper_arm");
    // Measured: first contact at 1.03 s, 2.3 cm deep; told, 6.3 cm clear; blind, 1.7 cm deep.
    assert!(t > 0.5, "where it was written it is far from the arm: {plain:?}");
    // Told where the ball is, the controller pushes the elbow away from it...
    let repelled = run(&mut s, "", false, &mut |_| {});
    assert!(repelled.first_collision.is_none(), "{repelled:?}");
    assert!(repelled.min_clearance > 0.005, "{repelled:?}");
    assert!(repelled.tracking_rms_position < 2e-5, "{repelled:?}");
    // ...and not told, the same controller repels it where it was written and meets it.
    let blind = run(&mut s, "", true, &mut |_| {});
    assert!(blind.first_collision.is_some(), "{blind:?}");
    // The link clearances of every step are against the ball where it is then (parry).
    use parry3d_f64::math::{Pose, Vector};
    use parry3d_f64::shape::{Ball, Capsule};
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let Obstacle::Sphere { center, radius } = obstacles[0] else { unreachable!() };
    let mut checked = 0;
    run(&mut s, "", false, &mut |row| {
        if !((row.t * 1000.0).round() as usize).is_multiple_of(250) {
            return;
        }
        arm.update(&mut ws, row.q, row.qd).unwrap();
        let moved = motion.offset_at(row.t);
        let ball_pose = Pose::from_translation(Vector::new(
            center[0] + moved[0],
            center[1] + moved[1],
            center[2] + moved[2],
        ));
        for (k, capsule) in spec.capsules.iter().enumerate() {
            let end = |link: &str| arm.point_position(&ws, &arm.frame(link).unwrap(), &Vector3::zeros());
            let (a, b) = (end(&capsule.from), end(&capsule.to));
            let shape = Capsule::new(Vector::new(a.x, a.y, a.z), Vector::new(b.x, b.y, b.z), capsule.radius);
            let expected =
                parry3d_f64::query::distance(&Pose::IDENTITY, &shape, &ball_pose, &Ball::new(radius))
                    .unwrap()
                    .distance;
            assert!(
                (row.distances[k] - expected).abs() < 1e-12,
                "t = {}: {} vs parry {expected}",
                row.t,
                row.distances[k]
            );
        }
        checked += 1;
    });
    assert_eq!(checked, 21);
}

#[test]
fn a_moving_scene_is_refused_to_a_controller_that_does_not_follow_it() {
    use humotion_sim::{Scene, Trajectory};
    let mut s = setup();
    let (ball, motion) = incoming_elbow_ball(&mut s);
    let obstacles = [ball];
    let mut c = Forwarding { inner: controller(&s.spec, "", &obstacles), claims: false, blind: false };
    let mut reference = Trajectory::new(&s.trajectory, 3).unwrap();
    let motions = [motion];
    let scene = Scene { obstacles: &obstacles, motions: &motions };
    let error = s.sim.run_following(&mut c, &mut reference, 3, scene, 0.0, |_| {}).unwrap_err();
    assert!(
        matches!(&error, SimError::Controller { message, .. } if message.contains("does not follow moving obstacles")),
        "{error}"
    );
    // A motion per obstacle, each valid.
    let two = [humotion_sdk::ObstacleMotion::Fixed, humotion_sdk::ObstacleMotion::Fixed];
    let error = s
        .sim
        .run_following(&mut c, &mut reference, 3, Scene { obstacles: &obstacles, motions: &two }, 0.0, |_| {})
        .unwrap_err();
    assert!(error.to_string().contains("2 obstacle motions for 1 obstacles"), "{error}");
    let nan = [humotion_sdk::ObstacleMotion::Velocity([f64::NAN, 0.0, 0.0])];
    let error = s
        .sim
        .run_following(&mut c, &mut reference, 3, Scene { obstacles: &obstacles, motions: &nan }, 0.0, |_| {})
        .unwrap_err();
    assert!(error.to_string().contains("obstacles[0]"), "{error}");
    // A scene whose obstacles stand still needs no such claim.
    let summary =
        s.sim.run_following(&mut c, &mut reference, 3, Scene::fixed(&obstacles), 0.0, |_| {}).unwrap();
    assert!(summary.first_collision.is_none(), "{summary:?}");
}
