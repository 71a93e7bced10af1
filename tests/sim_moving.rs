//! The arm among moving obstacles: the computed-torque controller plugin told where each
//! obstacle is every period (across the C ABI), and `humotion sim` executing a reach around
//! a moving ball planned once and replanned online at the control rate.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use humotion_host::plugin::ControllerLibrary;
use humotion_sdk::abi::*;
use humotion_sdk::{ControlInput, Controller, ControllerSetup, JointState, Obstacle, ObstacleState, Sample};
use humotion_tests::{artifacts, run, scratch_dir, workspace_root};

fn summary(dir: &Path) -> toml::Table {
    std::fs::read_to_string(dir.join("summary.toml")).unwrap().parse().unwrap()
}

fn number(table: &toml::Table, key: &str) -> f64 {
    match &table[key] {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        other => panic!("{key} = {other:?}"),
    }
}

const REST: [f64; 7] = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];

fn setup(obstacles: &[Obstacle]) -> ControllerSetup<'_> {
    ControllerSetup {
        params_toml: "",
        base_dir: ".",
        urdf: humotion_model::HUMAN_ARM_URDF,
        base_link: "chest",
        tip_link: "hand",
        rest_posture: &REST,
        obstacles,
    }
}

/// Torques of the plugin configured with `obstacles`, told `states`, at a posture whose
/// forearm and upper arm are within the links' influence distance of the obstacles below.
fn torques(library: &ControllerLibrary, obstacles: &[Obstacle], states: &[ObstacleState]) -> [f64; 7] {
    let mut controller = library.configure(&setup(obstacles)).unwrap();
    let q = [0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1];
    let qd = [0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1];
    let state = JointState { position: &q, velocity: &qd };
    controller.activate(&state).unwrap();
    let mut reference = Sample { t: 0.2, ..Sample::default() };
    reference.position[..3].copy_from_slice(&[0.4, -0.15, -0.1]);
    let input = ControlInput {
        time: 0.2,
        period: 1e-3,
        state,
        reference: &reference,
        reference_dofs: 3,
        posture_reference: None,
        obstacles: states,
    };
    let mut torques = [0.0; 7];
    controller.update(&input, &mut torques).unwrap();
    torques
}

fn close(a: &[f64; 7], b: &[f64; 7]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + y.abs()))
}

#[test]
fn the_controller_plugin_repels_obstacles_where_they_are_told_to_be() {
    let library = ControllerLibrary::open(&artifacts().plugin("computed_torque")).unwrap();
    // A ball and a box by the forearm, as configured and 4 cm farther in +y.
    let shift = [0.0, 0.04, -0.01];
    let written = [
        Obstacle::Sphere { center: [0.3, -0.32, -0.1], radius: 0.05 },
        Obstacle::Box {
            center: [0.15, -0.35, -0.15],
            half_extents: [0.03, 0.03, 0.03],
            rotation_rpy: [0.0, 0.0, 0.3],
        },
    ];
    let moved: Vec<Obstacle> = written.iter().map(|o| o.translated(shift)).collect();
    let at_rest = ObstacleState { offset: shift, velocity: [0.0; 3] };
    let configured_there = torques(&library, &moved, &[]);
    let told = torques(&library, &written, &[at_rest, at_rest]);
    let where_written = torques(&library, &written, &[]);
    // Told where they moved, the plugin pushes as if configured there, not as where written.
    assert!(close(&told, &configured_there), "{told:?} vs {configured_there:?}");
    assert!(!close(&told, &where_written), "the states changed nothing: {told:?}");
    // The link repulsion damps the approach relative to the obstacle: an obstacle coming
    // at the links pushes harder than one standing.
    let coming = ObstacleState { offset: shift, velocity: [0.0, 0.5, 0.0] };
    let approaching = torques(&library, &written, &[coming, coming]);
    assert!(!close(&approaching, &told), "the velocity changed nothing: {approaching:?}");

    let mut controller = library.configure(&setup(&written)).unwrap();
    assert!(controller.describe().moving_obstacles, "{:?}", controller.describe());
    let q = REST;
    let qd = [0.0; 7];
    let state = JointState { position: &q, velocity: &qd };
    controller.activate(&state).unwrap();
    let reference = Sample::default();
    let input = ControlInput {
        time: 0.0,
        period: 1e-3,
        state,
        reference: &reference,
        reference_dofs: 3,
        posture_reference: None,
        obstacles: &[at_rest],
    };
    let mut out = [0.0; 7];
    // One state per configured obstacle, each finite, refused by name otherwise.
    let error = controller.update(&input, &mut out).unwrap_err().to_string();
    assert!(error.contains("1 obstacle states for the 2 obstacles"), "{error}");
    let nan = ObstacleState { offset: [f64::NAN, 0.0, 0.0], velocity: [0.0; 3] };
    let error = controller
        .update(&ControlInput { obstacles: &[at_rest, nan], ..input }, &mut out)
        .unwrap_err()
        .to_string();
    assert!(error.contains("obstacle state 1 is not finite"), "{error}");
}

#[test]
fn older_hosts_send_no_obstacle_states_and_older_controllers_claim_none() {
    let path = artifacts().plugin("computed_torque");
    let library = ControllerLibrary::open(&path).unwrap();
    let written = [Obstacle::Sphere { center: [0.3, -0.32, -0.1], radius: 0.05 }];
    let where_written = torques(&library, &written, &[]);
    // The raw table, as a host built before the field would call it.
    let lib = unsafe { libloading::Library::new(&path) }.unwrap();
    // SAFETY: the entry symbol's documented type.
    let entry: libloading::Symbol<'_, HmControllerEntry> =
        unsafe { lib.get(CONTROLLER_ENTRY_SYMBOL) }.unwrap();
    // SAFETY: the entry returns a static table.
    let table = unsafe { &*entry() };
    let obstacles = encode_obstacles(&written);
    let mut message = HmMessage::default();
    let mut key = HmMessage::default();
    let raw_setup = humotion_tests::raw_human_arm_setup(&REST, &obstacles, &mut key);
    let mut instance: *mut std::ffi::c_void = std::ptr::null_mut();
    // SAFETY: valid arguments for the call.
    assert_eq!(
        unsafe { (table.configure)(&raw_setup, &mut instance, &mut message) },
        0,
        "{}",
        message.text()
    );
    // An older host's info ends before `capabilities`: described, and the field untouched.
    let mut info = HmControllerInfo {
        struct_size: CONTROLLER_INFO_V1_SIZE,
        description: HmMessage::default(),
        capabilities: 0xdead,
    };
    // SAFETY: a live instance and an info slot of the size given.
    assert_eq!(unsafe { (table.describe)(instance, &mut info) }, 0);
    assert!(info.description.text().contains("Cartesian computed torque"), "{}", info.description.text());
    assert_eq!(info.capabilities, 0xdead, "written past an older host's struct");
    info.struct_size = size_of::<HmControllerInfo>();
    // SAFETY: as above, the full size.
    assert_eq!(unsafe { (table.describe)(instance, &mut info) }, 0);
    assert_eq!(info.capabilities, CONTROLLER_CAPABILITY_MOVING_OBSTACLES);

    let q = [0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1];
    let qd = [0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1];
    let state = HmJointState { dof_count: 7, position: q.as_ptr(), velocity: qd.as_ptr() };
    // SAFETY: a live instance and valid arrays.
    assert_eq!(unsafe { (table.activate)(instance, &state, &mut message) }, 0, "{}", message.text());
    let mut reference = Sample { t: 0.2, ..Sample::default() };
    reference.position[..3].copy_from_slice(&[0.4, -0.15, -0.1]);
    let moved = [ObstacleState { offset: [0.0, 0.04, -0.01], velocity: [0.0; 3] }];
    let input = |struct_size: usize| HmControlInput {
        struct_size,
        time: 0.2,
        period: 1e-3,
        state,
        reference,
        reference_dofs: 3,
        posture_reference: std::ptr::null(),
        obstacle_states: moved.as_ptr(),
        obstacle_state_count: 1,
    };
    let update = |raw: &HmControlInput, message: &mut HmMessage| {
        let mut torques = [0.0; 7];
        // SAFETY: a live instance, valid arrays, 7 writable torques.
        let status = unsafe { (table.update)(instance, raw, torques.as_mut_ptr(), 7, message) };
        assert_eq!(status, 0, "{}", message.text());
        torques
    };
    // A host of the previous version ends before the states: the obstacles where written.
    let older = update(&input(CONTROL_INPUT_V2_SIZE), &mut message);
    assert!(close(&older, &where_written), "{older:?} vs {where_written:?}");
    let current = update(&input(size_of::<HmControlInput>()), &mut message);
    assert!(!close(&current, &where_written), "the states were not read: {current:?}");
    // SAFETY: the instance is not used again.
    unsafe { (table.destroy)(instance) };
}

#[test]
fn sim_executes_a_reach_around_a_moving_ball_planned_once_and_replanned_online() {
    let dir = scratch_dir("sim-moving");
    let config = workspace_root().join("scenarios/online/arm_turning_ball.toml");
    let sim = |name: &str, flags: &[&str]| {
        let out = dir.join(name);
        let (output, stdout, stderr) =
            run(artifacts().command().arg("sim").arg(&config).args(flags).arg("--out").arg(&out));
        (output.status.code(), summary(&out), stdout, stderr)
    };
    // Planned once with the ball's path known, for the arm: its rollout takes the ball
    // where it is at each pose, and the controller follows the rollout's postures.
    let (code, once, stdout, stderr) = sim("once", &[]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert_eq!(once["planned_for_arm"].as_bool(), Some(true));
    assert_eq!(once["followed_planned_postures"].as_bool(), Some(true));
    assert!(number(&once, "planned_link_clearance_m") > 0.0, "{once:?}");
    assert!(number(&once, "hand_clearance_m") >= 0.05 - 1e-9, "{once:?}");
    assert_eq!(once["collided"].as_bool(), Some(false), "{once:?}");
    // Replanned online, each cycle knowing only where the ball is and how fast it moves.
    let (code, online, stdout, stderr) = sim("online", &["--replan"]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert!(stdout.contains("replanning:    3000 cycles at 1000 Hz"), "{stdout}");
    assert_eq!(online["replanned_online"].as_bool(), Some(true));
    assert_eq!(online["prediction"].as_str(), Some("velocity"));
    // The ball turned: the first plan had to be replaced (measured: 2 plans in all).
    assert!(number(&online, "replanned_cycles") >= 2.0, "{online:?}");
    assert_eq!(number(&online, "refused_cycles"), 0.0, "{online:?}");
    // The executed reference kept the hand's clearance from the ball where it was, and
    // the arm followed it to the goal with no link touching the ball.
    assert!(number(&online, "hand_clearance_m") >= 0.05 - 1e-9, "{online:?}");
    assert!(number(&online, "reference_final_error_m") < 1e-9, "{online:?}");
    assert_eq!(online["collided"].as_bool(), Some(false), "{online:?}");
    assert!(number(&online, "min_clearance_m") > 0.0, "{online:?}");
    assert!(number(&online, "final_position_error_m") < 5e-3, "{online:?}");
    assert_eq!(online["status"].as_str(), Some("ok"));
    // arm.csv has one row per step, the links' distances in it against the moving ball.
    let csv = std::fs::read_to_string(dir.join("online/arm.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3501);
    // With the motions known exactly the replanner has nothing to replace.
    let (code, exact, stdout, stderr) = sim("exact", &["--replan", "--prediction", "exact"]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert_eq!(number(&exact, "replanned_cycles"), 1.0, "{exact:?}");
    assert!(number(&exact, "hand_clearance_m") >= 0.05 - 1e-9, "{exact:?}");
    // The DMP is not replanned: its rollout reacts as it goes, which sim without --replan runs.
    let dmp = dir.join("dmp.toml");
    let text = std::fs::read_to_string(&config).unwrap().replace("plugin = \"fpc\"", "plugin = \"dmp\"");
    std::fs::write(&dmp, text).unwrap();
    let (output, _, stderr) = run(artifacts().command().arg("sim").arg(&dmp).arg("--replan"));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("without --replan"), "{stderr}");
    let (output, stdout, stderr) =
        run(artifacts().command().arg("sim").arg(&dmp).arg("--out").arg(dir.join("dmp")));
    assert!(output.status.code().is_some_and(|c| c <= 1), "{stdout}{stderr}");
    assert!(stdout.contains("min link clearance"), "{stdout}");
    // --prediction belongs to --replan.
    let (output, _, stderr) =
        run(artifacts().command().arg("sim").arg(&config).args(["--prediction", "exact"]));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--replan"), "{stderr}");
}

#[test]
fn sim_subscribe_refuses_moving_obstacles_by_their_key() {
    let dir = scratch_dir("sim-moving-subscribe");
    let config = dir.join("serve.toml");
    std::fs::write(
        &config,
        "[controller]\nplugin = \"computed_torque\"\n\n[[obstacles]]\nshape = \"sphere\"\ncenter = [0.3, -0.3, 0.0]\nradius = 0.05\nvelocity = [0.1, 0.0, 0.0]\n",
    )
    .unwrap();
    let (output, _, stderr) =
        run(artifacts().command().arg("sim").arg(&config).args(["--subscribe", "hm-never"]));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("obstacles[0].velocity"), "{stderr}");
    assert!(stderr.contains("without a [task]"), "{stderr}");
}
