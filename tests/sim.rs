//! `humotion sim` end to end: the real binary plans with the fPC plugin, loads the
//! computed-torque controller plugin and simulates the arm; and the two-process path, where
//! `sim --subscribe` executes what `plan --publish` sends over iceoryx2 and publishes the
//! arm state back.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;
use std::time::Duration;

use humotion_tests::{Watched, artifacts, run, scratch_dir};
use humotion_transport::arm_state::ArmStateSubscriber;

use humotion_tests::ARM_REACH as REACH;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn summary(dir: &Path) -> toml::Table {
    std::fs::read_to_string(dir.join("summary.toml")).unwrap().parse().unwrap()
}

fn number(table: &toml::Table, key: &str) -> f64 {
    table[key].as_float().unwrap_or_else(|| panic!("{key} in {table:?}"))
}

#[test]
fn sim_tracks_a_planned_reach_and_writes_the_arm_and_its_summary() {
    let dir = scratch_dir("sim-reach");
    let config = write(&dir, "reach.toml", REACH);
    let out = dir.join("out");
    let (output, stdout, stderr) = run(artifacts().command().arg("sim").arg(&config).arg("--out").arg(&out));
    assert!(output.status.success(), "{stderr}");
    assert!(stdout.contains("final hand error"), "{stdout}");
    let s = summary(&out);
    // Measured: final 4.1e-7 m, RMS 3.7e-6 m.
    assert!(number(&s, "final_position_error_m") < 1e-5, "{s:?}");
    assert!(number(&s, "tracking_rms_position_m") < 2e-5, "{s:?}");
    assert_eq!(s["collided"].as_bool(), Some(false));
    assert_eq!(s["steps"].as_integer(), Some(3501), "3 s + 0.5 s settling at 1 kHz");
    assert_eq!(s["planner"].as_str(), Some("fpc"));
    let csv = std::fs::read_to_string(out.join("arm.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 1 + 3 * 7 + 12, "{header:?}");
    assert_eq!(header[1], "q_shoulder_flexion");
    assert_eq!(header[header.len() - 1], "ref_yaw");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 3501);
    // At t = 3 s the hand is at the goal; the reference column says the same.
    let at_goal = &rows[3000];
    let hand = &at_goal[22..25];
    let reference = &at_goal[28..31];
    for (h, (r, g)) in hand.iter().zip(reference.iter().zip([0.55, -0.1, 0.05])) {
        assert!((h - g).abs() < 1e-4 && (r - g).abs() < 1e-9, "{hand:?} {reference:?}");
    }
}

#[test]
fn an_obstacle_by_the_elbow_is_kept_clear_by_the_arm_aware_plan_and_by_the_controller() {
    let dir = scratch_dir("sim-elbow");
    // The fPC planner keeps the hand 0.1 m from the sphere; the sphere sits where the upper
    // arm passes on this reach.
    let scene = "\n[[obstacles]]\nshape = \"sphere\"\ncenter = [0.12, -0.27, -0.10]\nradius = 0.03\n";
    // A collision is never ok: the run exits 1 and says which link hit what, when.
    let run_with = |name: &str, params: &str, code: i32| {
        let config = write(&dir, &format!("{name}.toml"), &format!("{REACH}{params}{scene}"));
        let out = dir.join(name);
        let (output, stdout, stderr) =
            run(artifacts().command().arg("sim").arg(&config).arg("--out").arg(&out));
        assert_eq!(output.status.code(), Some(code), "{stdout}{stderr}");
        (summary(&out), stdout)
    };
    let hand_only = "[arm]\nplan_for_arm = false\n";
    let no_repulsion = "[controller.params]\nrepulsion_gain = 0.0\nlink_repulsion_gain = 0.0\n";
    let (plain, stdout) = run_with("plain", &format!("{no_repulsion}{hand_only}"), 1);
    assert!(stdout.contains("status: FAILED\n  - link `upper_arm` entered obstacles[0] at t = "), "{stdout}");
    assert_eq!(plain["status"].as_str(), Some("failed"));
    assert_eq!(plain["planned_for_arm"].as_bool(), Some(false));
    // The defaults: the plan made for the arm (whose rollout assumes the controller's link
    // repulsion), executed with it.
    let (planned, stdout) = run_with("planned", "", 0);
    assert!(stdout.contains("status: ok"), "{stdout}");
    assert_eq!(planned["planned_for_arm"].as_bool(), Some(true));
    assert!(number(&planned, "min_clearance_m") > 0.0, "{planned:?}");
    // The controller alone, on the hand-only plan.
    let (repelled, stdout) = run_with("repelled", hand_only, 0);
    assert!(stdout.contains("status: ok"), "{stdout}");
    assert_eq!(repelled["status"].as_str(), Some("ok"));
    assert_eq!(plain["collided"].as_bool(), Some(true), "{plain:?}");
    assert_eq!(repelled["collided"].as_bool(), Some(false), "{repelled:?}");
    assert!(number(&repelled, "min_clearance_m") > 0.0);
    assert!(number(&repelled, "tracking_rms_position_m") < 1e-4, "{repelled:?}");
}

#[test]
fn sim_subscribe_executes_a_published_plan_and_publishes_the_arm_state() {
    let dir = scratch_dir("sim-two-process");
    let config = write(&dir, "reach.toml", REACH);
    let service = format!("humotion/tests/{}/sim", std::process::id());
    let mut states = ArmStateSubscriber::open(&format!("{service}/arm_state")).unwrap();
    let mut sim = Watched::spawn(
        artifacts().command().arg("sim").arg(&config).args([
            "--subscribe",
            &service,
            "--count",
            "1",
            "--timeout",
            "60",
        ]),
        "sim",
    );
    sim.wait_for("simulating trajectories from", Duration::from_secs(30));
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).args(["--publish", &service, "--serve", "0.5"]));
    assert!(output.status.success(), "{stderr}");
    let state = states.next(Duration::from_secs(60)).unwrap().expect("an arm state arrives");
    let header = *state.header();
    assert_eq!(header.trajectory_sequence, 1);
    assert_eq!(header.status, 0);
    assert_eq!(header.joint_count, 7);
    assert_eq!(header.step_count, 3501);
    assert_eq!(header.joint_names().next(), Some("shoulder_flexion"));
    assert!(header.final_position_error < 1e-5, "{header:?}");
    assert!(header.tracking_rms < 2e-5, "{header:?}");
    let last = state.row(3000).unwrap();
    assert!((last.hand[0] - 0.55).abs() < 1e-4 && (last.hand[2] - 0.05).abs() < 1e-4, "{last:?}");
    assert!((last.t - 3.0).abs() < 1e-9);
    drop(state);
    let (ok, text) = sim.finish(Duration::from_secs(60));
    assert!(ok, "{text}");
}

#[test]
fn bad_simulation_files_name_the_problem() {
    let dir = scratch_dir("sim-errors");
    let cases = [
        ("no-controller", REACH.replace("[controller]\nplugin = \"computed_torque\"\n", ""), "[controller]"),
        ("unknown-controller", REACH.replace("\"computed_torque\"", "\"pid\""), "plugin `pid` not found"),
        (
            "planner-as-controller",
            REACH.replace("\"computed_torque\"", "\"fpc\""),
            "not a humotion controller plugin",
        ),
        (
            "bad-gain",
            format!("{REACH}[controller.params]\nposition_stiffness = -1.0\n"),
            "position_stiffness",
        ),
        ("bad-arm-key", format!("{REACH}[arm]\nrate = 1000\n"), "arm.rate"),
        ("bad-integrator", format!("{REACH}[arm]\nintegrator = \"euler\"\n"), "rk4"),
        (
            "unreachable",
            REACH.replace("start = [0.4054, -0.1624, -0.1735]", "start = [1.4, -0.16, -0.17]"),
            "start pose",
        ),
    ];
    for (name, text, expected) in cases {
        let config = write(&dir, &format!("{name}.toml"), &text);
        let (output, _, stderr) = run(artifacts().command().arg("sim").arg(&config));
        assert!(!output.status.success(), "{name} should fail");
        assert!(stderr.contains(expected), "{name}: expected `{expected}` in: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
}

/// A controller parameter the plugin rejects is invalid input at the line where it was
/// written, in the shared table or the plugin's own.
#[test]
fn controller_parameter_errors_point_at_their_line() {
    let dir = scratch_dir("sim-parameter-errors");
    let lines = REACH.lines().count();
    let cases = [
        (
            format!("{REACH}[controller.params]\nposition_stiffness = -1.0\n"),
            format!(":{}: controller.params.position_stiffness: -1 is not accepted", lines + 2),
        ),
        (
            format!("{REACH}[controller.computed_torque]\nrepulsion_gain = 1.0\nposture_stifness = 1.0\n"),
            format!(
                ":{}: controller.computed_torque.posture_stifness: unknown field `posture_stifness`",
                lines + 3
            ),
        ),
        (
            // Repulsion points are resolved against the robot only when there are obstacles.
            format!(
                "{REACH}[[obstacles]]\nshape = \"sphere\"\ncenter = [0.9, 0.6, 0.6]\nradius = 0.05\n[controller.params]\nrepulsion_points = [{{ link = \"wing\", offset = [0, 0, 0] }}]\n"
            ),
            format!(":{}: controller.params.repulsion_points[0].link:", lines + 6),
        ),
    ];
    for (text, expected) in cases {
        let config = write(&dir, "bad.toml", &text);
        let (output, _, stderr) = run(artifacts().command().arg("sim").arg(&config));
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&format!("bad.toml{expected}")), "expected `{expected}` in: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
    }
}

#[test]
fn the_controller_plugin_through_the_c_abi_gives_the_in_process_torques_bit_for_bit() {
    use humotion_computed_torque::ComputedTorque;
    use humotion_host::plugin::ControllerLibrary;
    use humotion_sdk::{
        ControlInput, Controller, ControllerPlugin, ControllerSetup, JointState, Obstacle, Sample,
    };
    let rest = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];
    let obstacles = [Obstacle::Sphere { center: [0.3, -0.3, -0.1], radius: 0.05 }];
    let setup = ControllerSetup {
        params_toml: "position_stiffness = 300.0\nrepulsion_gain = 2.0\n",
        base_dir: ".",
        urdf: humotion_model::HUMAN_ARM_URDF,
        base_link: "chest",
        tip_link: "hand",
        rest_posture: &rest,
        obstacles: &obstacles,
    };
    let library = ControllerLibrary::open(&artifacts().plugin("computed_torque")).unwrap();
    assert_eq!(library.name(), "computed_torque");
    let mut plugin = library.configure(&setup).unwrap();
    let mut local = ComputedTorque::configure(&setup).unwrap();
    assert!(plugin.describe().description.contains("3 repulsion points"), "{:?}", plugin.describe());
    let q = [0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1];
    let qd = [0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1];
    let state = JointState { position: &q, velocity: &qd };
    // Update before activate is refused by both.
    let mut reference = Sample { t: 0.2, ..Sample::default() };
    reference.position[..6].copy_from_slice(&[0.4, -0.15, -0.1, 1.5, 0.1, 1.5]);
    reference.velocity[..3].copy_from_slice(&[0.1, 0.0, 0.05]);
    let input = ControlInput {
        time: 0.2,
        period: 1e-3,
        state,
        reference: &reference,
        reference_dofs: 6,
        posture_reference: None,
        obstacles: &[],
    };
    let mut torques = [[0.0; 7]; 2];
    assert!(plugin.update(&input, &mut torques[0]).is_err());
    plugin.activate(&state).unwrap();
    local.activate(&state).unwrap();
    plugin.update(&input, &mut torques[0]).unwrap();
    local.update(&input, &mut torques[1]).unwrap();
    assert_eq!(torques[0], torques[1]);
    assert!(torques[0].iter().any(|t| t.abs() > 0.1));
    // A posture reference crosses too: the same torques on both sides, not those without it.
    let posture = [0.25, 0.1, 0.3, 1.3, 0.1, 0.0, 0.0];
    let guided = ControlInput { posture_reference: Some(&posture), ..input };
    let mut guided_torques = [[0.0; 7]; 2];
    plugin.update(&guided, &mut guided_torques[0]).unwrap();
    local.update(&guided, &mut guided_torques[1]).unwrap();
    assert_eq!(guided_torques[0], guided_torques[1]);
    assert_ne!(guided_torques[0], torques[0]);
    let mut broken = posture;
    broken[2] = f64::INFINITY;
    let error = plugin
        .update(&ControlInput { posture_reference: Some(&broken), ..input }, &mut guided_torques[0])
        .unwrap_err()
        .to_string();
    assert!(error.contains("posture reference of joint `shoulder_rotation`"), "{error}");
    // Bad input crosses the boundary as a typed error naming the problem.
    let nan = [f64::NAN; 7];
    let bad = ControlInput { state: JointState { position: &nan, velocity: &qd }, ..input };
    let error = plugin.update(&bad, &mut torques[0]).unwrap_err().to_string();
    assert!(error.contains("shoulder_flexion"), "{error}");
    // Bad parameters are refused at configure time with the key named.
    let wrong = ControllerSetup { params_toml: "posture_stifness = 1.0", ..setup };
    let error = library.configure(&wrong).unwrap_err().to_string();
    assert!(error.contains("posture_stifness"), "{error}");
}

#[test]
fn sim_subscribe_reports_a_trajectory_it_cannot_execute_and_goes_on() {
    let dir = scratch_dir("sim-unreachable");
    let reachable = write(&dir, "reach.toml", REACH);
    // Planned fine, but its start is 1 m beyond the arm's reach.
    let unreachable = write(
        &dir,
        "far.toml",
        &REACH.replace("start = [0.4054, -0.1624, -0.1735]", "start = [1.4, -0.16, -0.17]"),
    );
    let service = format!("humotion/tests/{}/sim-unreachable", std::process::id());
    let mut states = ArmStateSubscriber::open(&format!("{service}/arm_state")).unwrap();
    let mut sim = Watched::spawn(
        artifacts().command().arg("sim").arg(&reachable).args([
            "--subscribe",
            &service,
            "--count",
            "2",
            "--timeout",
            "60",
        ]),
        "sim",
    );
    sim.wait_for("simulating trajectories from", Duration::from_secs(30));
    for (config, status) in [(&unreachable, 1), (&reachable, 0)] {
        let (output, _, stderr) = run(artifacts().command().arg("plan").arg(config).args([
            "--publish",
            &service,
            "--serve",
            "0.5",
        ]));
        assert!(output.status.success(), "{stderr}");
        let state = states.next(Duration::from_secs(60)).unwrap().expect("an arm state arrives");
        assert_eq!(state.header().status, status, "{:?}", state.header());
        if status == 1 {
            assert!(state.header().final_position_error.is_nan());
        } else {
            assert!(state.header().final_position_error < 1e-5);
        }
    }
    // It went on after the refusal, and says at the end that not everything was executed.
    let (code, text) = sim.finish_code(Duration::from_secs(60));
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("sequence 1: refused: trajectory: start pose"), "{text}");
    assert!(text.contains("of 2 trajectories, 1 were refused and 0 executed with problems"), "{text}");
}

#[test]
fn sim_drives_another_robot_from_its_own_urdf() {
    // The KUKA iiwa of pybullet_data (vendored in framework/model/robots), with its joint
    // damping: the same host, planner and controller, configured by [arm].
    let urdf = humotion_tests::workspace_root().join("framework/model/robots/kuka_iiwa.urdf");
    let rest = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0];
    let arm = humotion_model::Chain::from_urdf_file(&urdf, Some("lbr_iiwa_link_0"), Some("lbr_iiwa_link_7"))
        .unwrap();
    let mut ws = humotion_model::Workspace::new(&arm);
    arm.update(&mut ws, &rest, &[0.0; 7]).unwrap();
    let start = arm.frame_pose(&ws, &arm.tip()).translation.vector;
    let goal = start + humotion_model::nalgebra::Vector3::new(0.1, 0.15, -0.1);
    let config = format!(
        "[planner]\nplugin = \"fpc\"\n[task]\nstart = [{}, {}, {}]\ngoal = [{}, {}, {}]\nduration = 3.0\nrate_hz = 100\n\
         [controller]\nplugin = \"computed_torque\"\n[arm]\nurdf = \"{}\"\nbase_link = \"lbr_iiwa_link_0\"\n\
         tip_link = \"lbr_iiwa_link_7\"\nrest_posture = {rest:?}\n\
         [[arm.capsules]]\nname = \"elbow_to_wrist\"\nfrom = \"lbr_iiwa_link_4\"\nto = \"lbr_iiwa_link_6\"\nradius = 0.07\n",
        start.x,
        start.y,
        start.z,
        goal.x,
        goal.y,
        goal.z,
        urdf.display()
    );
    let dir = scratch_dir("sim-iiwa");
    let path = write(&dir, "iiwa.toml", &config);
    let out = dir.join("out");
    let (output, _, stderr) = run(artifacts().command().arg("sim").arg(&path).arg("--out").arg(&out));
    assert!(output.status.success(), "{stderr}");
    let s = summary(&out);
    assert!(number(&s, "final_position_error_m") < 1e-4, "{s:?}");
    assert!(number(&s, "tracking_rms_position_m") < 1e-4, "{s:?}");
    let header = std::fs::read_to_string(out.join("arm.csv")).unwrap();
    assert!(header.lines().next().unwrap().starts_with("t,q_lbr_iiwa_joint_1,"));
}

/// A 2 s reach by `offset` from the hand at rest posture `rest`: the summary and stdout.
fn reach_from_posture(name: &str, rest: [f64; 7], offset: [f64; 3]) -> (toml::Table, String) {
    let arm = humotion_model::human_arm();
    let mut ws = humotion_model::Workspace::new(&arm);
    arm.update(&mut ws, &rest, &[0.0; 7]).unwrap();
    let start = arm.frame_pose(&ws, &arm.tip()).translation.vector;
    let goal = start + humotion_model::nalgebra::Vector3::from(offset);
    let config = format!(
        "[planner]\nplugin = \"fpc\"\n[task]\nstart = [{}, {}, {}]\ngoal = [{}, {}, {}]\nduration = 2.0\nrate_hz = 100\n\
         [controller]\nplugin = \"computed_torque\"\n[arm]\nrest_posture = {rest:?}\n",
        start.x, start.y, start.z, goal.x, goal.y, goal.z
    );
    let dir = scratch_dir(name);
    let path = write(&dir, "reach.toml", &config);
    let out = dir.join("out");
    let (output, stdout, stderr) = run(artifacts().command().arg("sim").arg(&path).arg("--out").arg(&out));
    assert!(output.status.success(), "{stdout}{stderr}");
    (summary(&out), stdout)
}

/// Shoulder gimbal lock: abduction 90°, the flexion and rotation axes aligned.
const GIMBAL_LOCK: [f64; 7] = [0.3, std::f64::consts::FRAC_PI_2, 0.0, 1.0, 0.0, 0.0, 0.0];

#[test]
fn the_arm_moves_out_of_shoulder_gimbal_lock() {
    // The massless links' inertia keeps the mass matrix regular there (before, its smallest
    // eigenvalue was 3e-17 and forward dynamics blew up): the reach is tracked to micrometres.
    let (s, stdout) = reach_from_posture("sim-gimbal-lock", GIMBAL_LOCK, [-0.05, 0.05, -0.05]);
    assert!(stdout.contains("status: ok"), "{stdout}");
    assert!(number(&s, "final_position_error_m") < 1e-4, "{s:?}");
    assert!(number(&s, "tracking_rms_position_m") < 1e-4, "{s:?}");
}

#[test]
fn joints_stay_within_their_limits_and_the_hand_still_arrives() {
    // From gimbal lock the other way, shoulder rotation and wrist deviation run into their
    // limits: they are held there, the other joints keep the hand's position, and the held
    // orientation gives (before, the joints went past their limits).
    let (s, stdout) = reach_from_posture("sim-joint-limits", GIMBAL_LOCK, [0.05, -0.05, 0.05]);
    assert!(stdout.contains("status: ok"), "{stdout}");
    assert!(number(&s, "max_limit_excursion_rad") <= 0.01, "{s:?}");
    assert!(number(&s, "final_position_error_m") < 1e-3, "{s:?}");
    assert!(number(&s, "final_orientation_error_rad") > 0.1, "the orientation gave: {s:?}");
}

#[test]
fn sim_subscribe_refuses_a_scene_whose_arm_state_does_not_fit_the_format() {
    // 3 capsules × 1400 obstacles = 4200 distances per step, past the format's 4096.
    let dir = scratch_dir("sim-too-many-distances");
    let mut text = REACH.to_owned();
    for i in 0..1400 {
        text.push_str(&format!(
            "[[obstacles]]\nshape = \"sphere\"\ncenter = [{}, 5.0, 5.0]\nradius = 0.01\n",
            i as f64 * 0.05
        ));
    }
    let config = write(&dir, "crowded.toml", &text);
    let service = format!("humotion/tests/{}/sim-crowded", std::process::id());
    let (output, _, stderr) =
        run(artifacts().command().arg("sim").arg(&config).args(["--subscribe", &service, "--timeout", "5"]));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("crowded.toml: cannot publish its arm state: 3 capsules × 1400 obstacles are 4200 distances per step; the arm-state format carries at most 4096"),
        "{stderr}"
    );
}

#[test]
fn listen_writes_the_arm_state_as_sim_out_writes_arm_csv() {
    // A daily-living task with obstacles: the rows carry every capsule's distance from each.
    let dir = scratch_dir("sim-listen-arm-state");
    let config = humotion_tests::workspace_root().join("scenarios/daily_living/exultation_path.toml");
    let service = format!("humotion/tests/{}/sim-listen", std::process::id());
    let csv = dir.join("arm_state.csv");
    let sim_out = dir.join("sim");
    // The listener first: the arm-state service does not exist yet, its name says what it is.
    let mut listen = Watched::spawn(
        artifacts()
            .command()
            .args(["listen", &format!("{service}/arm_state"), "--count", "1", "--timeout", "60"])
            .arg("--out")
            .arg(&csv),
        "listen",
    );
    listen.wait_for("listening on", Duration::from_secs(30));
    let mut sim = Watched::spawn(
        artifacts()
            .command()
            .arg("sim")
            .arg(&config)
            .args(["--subscribe", &service, "--count", "1", "--timeout", "60"])
            .arg("--out")
            .arg(&sim_out),
        "sim",
    );
    sim.wait_for("simulating trajectories from", Duration::from_secs(30));
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).args(["--publish", &service, "--serve", "2"]));
    assert!(output.status.success(), "{stderr}");
    let (ok, text) = listen.finish(Duration::from_secs(60));
    assert!(ok, "{text}");
    assert!(text.contains("steps of 7 joints for trajectory 1, ok"), "{text}");
    let (ok, text) = sim.finish(Duration::from_secs(60));
    assert!(ok, "{text}");
    let written = std::fs::read_to_string(&csv).unwrap();
    let expected = std::fs::read_to_string(sim_out.join("arm.csv")).unwrap();
    let header: Vec<&str> = written.lines().next().unwrap().split(',').collect();
    let obstacles = 1;
    assert_eq!(header.len(), 1 + 3 * 7 + 12 + 3 * obstacles, "{header:?}");
    assert_eq!((header[1], header[22], header[34]), ("q_shoulder_flexion", "hand_x", "d_upper_arm_0"));
    assert!(written == expected, "listen's CSV is sim --out's arm.csv, byte for byte");
    assert!(written.lines().count() > 1000);
}

/// An obstacle on the upper arm where the motion starts: no hand trajectory helps, and the
/// planner says which link is in the way.
#[test]
fn an_obstacle_on_the_arm_at_the_start_is_reported_with_the_link() {
    let dir = scratch_dir("sim-arm-blocked");
    // The rest posture's upper-arm capsule passes through this point (mid upper arm).
    let scene = "\n[[obstacles]]\nshape = \"sphere\"\ncenter = [0.0, -0.2, -0.14]\nradius = 0.03\n";
    let config = write(&dir, "blocked.toml", &format!("{REACH}{scene}"));
    let (output, stdout, stderr) = run(artifacts().command().arg("sim").arg(&config));
    assert_eq!(output.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("that both the hand and the arm clear") && stderr.contains("`upper_arm`"),
        "{stderr}"
    );
}

/// Random reaches with an obstacle beside the upper arm or forearm, away from the hand's
/// path (`humotion_sim::scenes`, as `scenarios/elbow_side.sh` measures on 100): with the
/// defaults, no run touches the obstacle with a link and the hand arrives; a scene the
/// planner finds no trajectory for is refused before anything moves, naming the link.
#[test]
fn random_elbow_side_obstacles_are_cleared_by_the_whole_arm() {
    use humotion_computed_torque::{ComputedTorque, Params};
    use humotion_sdk::{Obstacle, Planner, PlannerPlugin};
    let dir = scratch_dir("sim-elbow-side");
    let mut planner =
        humotion_fpc::FpcPlanner::from_config("samples = 1000\nclearance = 0.1\nseed = 1", Path::new("."))
            .unwrap();
    let mut plan = |request: &humotion_sdk::PlanRequest| {
        let mut samples = Vec::new();
        planner.plan(request, &mut samples).ok().map(|_| samples)
    };
    let spec = humotion_sim::ArmSpec::human();
    let params = Params { repulsion_gain: 0.0, ..Params::default() };
    let (mut ok, mut refused, mut hand_only_collisions, mut scenes) = (0, 0, 0, 0);
    let mut seed = 0;
    while scenes < 8 {
        seed += 1;
        let mut controller =
            ComputedTorque::new(humotion_model::human_arm(), params.clone(), &spec.rest_posture, &[])
                .unwrap();
        let Some(scene) =
            humotion_sim::scenes::elbow_side_scene(seed, 0.1, &mut plan, &mut controller).unwrap()
        else {
            continue;
        };
        scenes += 1;
        let r = &scene.request;
        let v = |s: &[f64]| format!("[{}, {}, {}]", s[0], s[1], s[2]);
        let Obstacle::Sphere { center, radius } = &r.obstacles[0] else { unreachable!() };
        let text = format!(
            "[planner]\nplugin = \"fpc\"\n[planner.params]\nclearance = 0.1\n[planner.fpc]\nsamples = 1000\nseed = 1\n[task]\nstart = {}\nstart_orientation = {}\ngoal = {}\ngoal_orientation = {}\nduration = 3.0\nrate_hz = 100\n[[obstacles]]\nshape = \"sphere\"\ncenter = {}\nradius = {radius}\n[controller]\nplugin = \"computed_torque\"\n",
            v(&r.start.position[..3]),
            v(&r.start.position[3..]),
            v(&r.goal.position[..3]),
            v(&r.goal.position[3..]),
            v(center),
        );
        let config = write(&dir, &format!("scene_{seed}.toml"), &text);
        let out = dir.join(format!("scene_{seed}"));
        let (output, stdout, stderr) =
            run(artifacts().command().arg("sim").arg(&config).arg("--out").arg(&out));
        if output.status.success() {
            let s = summary(&out);
            assert_eq!(s["collided"].as_bool(), Some(false), "seed {seed}: {s:?}");
            assert!(number(&s, "final_position_error_m") < 0.005, "seed {seed}: {s:?}");
            assert_eq!(s["planned_for_arm"].as_bool(), Some(true));
            assert_eq!(s["followed_planned_postures"].as_bool(), Some(true), "seed {seed}: {s:?}");
            assert!(number(&s, "planned_link_clearance_m") >= 0.005 - 1e-6, "seed {seed}: {s:?}");
            ok += 1;
        } else {
            // Only a refused plan may fail, never a run that touches the obstacle.
            assert!(stderr.contains("that both the hand and the arm clear"), "seed {seed}: {stdout}{stderr}");
            refused += 1;
        }
        // The same scene planned for the hand alone, no repulsion: does a link collide?
        let bare = write(
            &dir,
            &format!("bare_{seed}.toml"),
            &format!(
                "{text}[controller.params]\nrepulsion_gain = 0.0\nlink_repulsion_gain = 0.0\n[arm]\nplan_for_arm = false\n"
            ),
        );
        let (_, stdout, _) = run(artifacts().command().arg("sim").arg(&bare));
        hand_only_collisions += usize::from(stdout.contains("COLLISION"));
    }
    eprintln!(
        "{ok} of {scenes} ok, {refused} refused; planned for the hand alone, {hand_only_collisions} collide"
    );
    assert!(ok >= 6, "{ok} of {scenes} scenes ok ({refused} refused)");
    assert!(
        hand_only_collisions >= 5,
        "the scenes must need whole-arm avoidance: {hand_only_collisions} of {scenes}"
    );
}

/// Random elbow-side scene 1350 (`scenarios/elbow_side.sh`): the planned postures pass the
/// shoulder's coordinate singularity (abduction 90°, flexion and rotation axes aligned),
/// where the mass matrix has an eigenvalue of only the intermediate links' 1e-4 kg·m².
/// There, without `limit_feedback`, `shoulder_rotation` crept 0.018 rad past its limit
/// although every commanded acceleration was within its bounds: the torque held over the
/// 1 ms period gave a different acceleration. With the defaults the joint stays inside.
#[test]
fn following_postures_through_the_shoulders_singularity_keeps_the_joint_limits() {
    let dir = scratch_dir("sim-gimbal");
    let scene = r#"
[planner]
plugin = "fpc"
[planner.params]
clearance = 0.1
[planner.fpc]
samples = 1000
seed = 1
[task]
start = [0.405378, -0.162376, -0.173519]
start_orientation = [1.572328, 0.184047, 1.740061]
goal = [0.237320, -0.629763, 0.038766]
goal_orientation = [4.270853, 0.044940, 3.353631]
duration = 3
rate_hz = 100
[[obstacles]]
shape = "sphere"
center = [-0.045016, -0.322209, 0.010183]
radius = 0.035588
[controller]
plugin = "computed_torque"
"#;
    let run_with = |name: &str, params: &str| {
        let config = write(&dir, &format!("{name}.toml"), &format!("{scene}{params}"));
        let out = dir.join(name);
        let (output, stdout, stderr) =
            run(artifacts().command().arg("sim").arg(&config).arg("--out").arg(&out));
        (output.status.code(), summary(&out), format!("{stdout}{stderr}"))
    };
    let (code, s, log) = run_with("default", "");
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(s["followed_planned_postures"].as_bool(), Some(true), "{s:?}");
    assert_eq!(s["collided"].as_bool(), Some(false), "{s:?}");
    // Measured: 0 (held at its margin of 0.005 rad).
    assert!(number(&s, "max_limit_excursion_rad") < 1e-3, "{s:?}");
    assert!(number(&s, "final_position_error_m") < 1e-4, "{s:?}");
    // Without the correction the limit is passed, and the run says which joint and when.
    let (code, s, log) = run_with("no_feedback", "[controller.params]\nlimit_feedback = false\n");
    assert_eq!(code, Some(1), "{log}");
    assert!(log.contains("joint `shoulder_rotation` went"), "{log}");
    assert!(number(&s, "max_limit_excursion_rad") > 0.01, "{s:?}");
}

/// The control input's appended `posture_reference` through the raw C ABI of the real
/// cdylib: read when the host's struct covers it, ignored (not read, even when the bytes
/// after the v1 struct hold a pointer) when an older host sends the v1 size.
#[test]
fn an_older_hosts_control_input_reads_as_no_posture_reference() {
    use humotion_sdk::abi::*;
    let path = artifacts().plugin("computed_torque");
    // SAFETY: our own plugin, built for this ABI.
    let library = unsafe { libloading::Library::new(&path) }.unwrap();
    // SAFETY: the entry symbol's type is fixed by the controller ABI.
    let entry = unsafe {
        library.get::<unsafe extern "C" fn() -> *const HmControllerVTable>(CONTROLLER_ENTRY_SYMBOL)
    }
    .unwrap();
    // SAFETY: the plugin returns a static table.
    let table = unsafe { &*entry() };
    let rest = humotion_sim::ArmSpec::human().rest_posture;
    let mut message = HmMessage::default();
    let setup = humotion_tests::raw_human_arm_setup(&rest, &[], std::ptr::null_mut());
    let mut instance: *mut std::ffi::c_void = std::ptr::null_mut();
    // SAFETY: valid arguments for the call.
    assert_eq!(unsafe { (table.configure)(&setup, &mut instance, &mut message) }, 0, "{}", message.text());
    let velocity = [0.0; 7];
    let state = HmJointState { dof_count: 7, position: rest.as_ptr(), velocity: velocity.as_ptr() };
    // SAFETY: a live instance and valid arrays.
    assert_eq!(unsafe { (table.activate)(instance, &state, &mut message) }, 0, "{}", message.text());
    let broken = [f64::NAN; 7];
    let input = |struct_size: usize| HmControlInput {
        struct_size,
        time: 0.0,
        period: 1e-3,
        state,
        reference: humotion_sdk::Sample::default(),
        reference_dofs: 3,
        posture_reference: broken.as_ptr(),
        obstacle_states: std::ptr::null(),
        obstacle_state_count: 0,
    };
    let mut torques = [0.0; 7];
    let update = |raw: &HmControlInput, torques: &mut [f64; 7], message: &mut HmMessage| {
        // SAFETY: a live instance, valid arrays, 7 writable torques.
        unsafe { (table.update)(instance, raw, torques.as_mut_ptr(), 7, message) }
    };
    // A current host's NaN posture is read and refused...
    assert_ne!(update(&input(size_of::<HmControlInput>()), &mut torques, &mut message), 0);
    assert!(message.text().contains("posture reference"), "{}", message.text());
    // ...an older host's struct ends before it: no reference, finite torques.
    assert_eq!(update(&input(CONTROL_INPUT_V1_SIZE), &mut torques, &mut message), 0, "{}", message.text());
    assert!(torques.iter().all(|t| t.is_finite()), "{torques:?}");
    // ...and smaller than v1 is an ABI error.
    assert_ne!(update(&input(CONTROL_INPUT_V1_SIZE - 1), &mut torques, &mut message), 0);
    // SAFETY: the instance is not used again.
    unsafe { (table.destroy)(instance) };
}
