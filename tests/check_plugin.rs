//! `humotion check-plugin` on real libraries: the shipped planners and controller and the C
//! example pass everything they claim; the misbehaving test plugin fails with the rows of
//! its misbehaviour; a plugin that crashes fails its rows without ending the check.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use humotion_tests::{artifacts, broken_c_plugin, run, scratch_dir};

fn check(library: &Path, params: Option<&str>) -> (Option<i32>, String, String) {
    let mut command = artifacts().command();
    command.arg("check-plugin").arg(library);
    if let Some(params) = params {
        // A directory per parameter text: scratch directories start empty, and checks run
        // in parallel.
        let id: String = params.chars().filter(char::is_ascii_alphanumeric).collect();
        let file = scratch_dir(&format!("check-plugin-params-{id}")).join("params.toml");
        std::fs::write(&file, params).unwrap();
        command.arg("--params").arg(file);
    }
    let (output, stdout, stderr) = run(&mut command);
    (output.status.code(), stdout, stderr)
}

fn assert_holds(library: &Path, params: Option<&str>, summary: &str) {
    let (code, stdout, stderr) = check(library, params);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert!(!stdout.contains("FAIL"), "{stdout}");
    assert!(stdout.contains(summary), "{stdout}");
    assert!(stdout.contains("every claimed capability holds"), "{stdout}");
}

#[test]
fn the_shipped_planners_hold_every_claim() {
    assert_holds(&artifacts().plugin("fpc"), None, "planner `fpc`: 20 passed, 0 skipped");
    // The DMP claims orientation and obstacles only; what it does not claim is skipped.
    assert_holds(&artifacts().plugin("dmp"), None, "planner `dmp`: 13 passed, 7 skipped");
}

#[test]
fn the_shipped_controller_holds_every_claim_on_the_human_arm() {
    assert_holds(&artifacts().plugin("computed_torque"), None, "controller `computed_torque`: 9 passed");
}

#[test]
fn the_c_example_holds_every_claim() {
    let library = Path::new(env!("HUMOTION_C_PLANNER"));
    let (code, stdout, _) = check(library, None);
    assert_eq!(code, Some(0), "{stdout}");
    assert!(stdout.contains("claims: orientation, via_points, exact_goal, moving_start"), "{stdout}");
    assert!(stdout.contains("planner `min_jerk`: 15 passed, 5 skipped (not claimed), 0 failed"), "{stdout}");
}

#[test]
fn a_plugin_name_is_resolved_as_the_configuration_resolves_it() {
    // `fpc` is found next to the executable, as `plugin = "fpc"` would be.
    let (output, stdout, stderr) = run(artifacts().command().args(["check-plugin", "fpc"]));
    assert!(output.status.success(), "{stderr}");
    assert!(stdout.contains(&format!("from {}", artifacts().plugin("fpc").display())), "{stdout}");
}

#[test]
fn each_misbehaviour_fails_its_own_rows() {
    let library = artifacts().plugin("misbehaving");
    let cases: &[(&str, &[&str])] = &[
        (
            "panic_on_create",
            &["FAIL  starts with the given parameters", "failed to start (status 5): deliberate panic"],
        ),
        (
            "panic_on_plan",
            &[
                "FAIL  samples are timed at the requested rate, ending exactly at the duration: plan failed: planner panicked",
                "pass  no check crashed the process",
            ],
        ),
        (
            "nan_samples",
            &["FAIL  every plan passes the host's output checks", "non-finite value in sample 100"],
        ),
        ("backwards_time", &["FAIL  samples are timed at the requested rate", "sample 31 at t = -1"]),
        (
            "short_output",
            &["FAIL  fills exactly the buffer it asks for", "asked for buffers of [200] samples"],
        ),
        ("ignore_obstacles", &["FAIL  the path keeps the clearance from every obstacle", "obstacles[0]"]),
        ("miss_goal", &["FAIL  goal state is met exactly: goal error: position 9.99"]),
        (
            "ignore_motion",
            &[
                "claims: obstacles, exact_goal, collision_free, moving_obstacles",
                "FAIL  the path keeps the clearance from obstacles where they move (moving_obstacles): the path comes within -0.0800 m of obstacles[0] where it is at t = 1.000 s",
            ],
        ),
        ("ignore_arm", &["FAIL  keeps a described arm's links clear", "the arm's `upper_arm` comes -"]),
        (
            "pieces_gap",
            &[
                "FAIL  returns cubic pieces that join",
                "plan_pieces: internal planner error: the planner's pieces: they do not join: position jumps by up to 1.000e-3",
            ],
        ),
        // Behaves, but accepts any parameter and leaves velocities unwritten.
        (
            "linear",
            &[
                "FAIL  rejects an unknown parameter and names it: accepted `humotion_check_unknown_key = 1`",
                "FAIL  fills exactly the buffer it asks for",
                "left values of sample 0 unwritten",
            ],
        ),
    ];
    for (mode, expected) in cases {
        let (code, stdout, stderr) = check(&library, Some(&format!("mode = {mode:?}\n")));
        assert_eq!(code, Some(1), "{mode}: {stdout}{stderr}");
        for fragment in *expected {
            assert!(stdout.contains(fragment), "{mode}: `{fragment}` not in\n{stdout}");
        }
        assert!(stderr.contains("checks failed") || stderr.contains("check failed"), "{mode}: {stderr}");
    }
}

#[test]
fn a_plugin_that_crashes_fails_its_rows_and_the_check_goes_on() {
    let dir = scratch_dir("check-plugin-crash");
    let library = broken_c_plugin(&dir, "CRASH_IN_PLAN");
    let (code, stdout, _) = check(&library, None);
    assert_eq!(code, Some(1), "{stdout}");
    assert!(stdout.contains("pass  starts with the given parameters"), "{stdout}");
    assert!(
        stdout.contains("FAIL  samples are timed at the requested rate, ending exactly at the duration: the check's process was killed by signal 11 (SIGSEGV"),
        "{stdout}"
    );
    // The rows after a crash still ran, and the summary counts the crashes.
    assert!(stdout.contains("FAIL  no check crashed the process:"), "{stdout}");
    assert!(stdout.contains("planner `broken`:"), "{stdout}");
}

#[test]
fn what_is_not_a_plugin_or_not_parameters_is_refused_by_name() {
    let (code, _, stderr) = check(&artifacts().plugin("no_entry"), None);
    assert_eq!(code, Some(3), "{stderr}");
    assert!(stderr.contains("not a humotion planner or controller plugin: no `humotion_planner_v1` or `humotion_controller_v1` symbol"), "{stderr}");
    let (code, _, stderr) = check(&artifacts().plugin("fpc"), Some("samples = [1,"));
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("not a TOML table of parameters"), "{stderr}");
}
