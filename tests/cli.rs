//! The `humotion` binary as a user runs it: plan, batch, fpca, help, and every bad input
//! rejected with a message naming file, line and field.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use humotion_basis::{Basis, Recording};
use humotion_tests::{artifacts, run, scratch_dir, workspace_root};

const PLAN: &str = r#"[planner]
plugin = "fpc"

[planner.params]
samples = 300
clearance = 0.1
seed = 7

[task]
start = [-0.30, 0.50, 0.30]
goal = [0.30, -0.50, -0.30]
duration = 5.0
rate_hz = 100

[[obstacles]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.15
"#;

/// `text` up to its first `[[obstacles]]`: for planners that do not avoid obstacles.
fn without_obstacles(text: &str) -> String {
    text.split("[[obstacles]]").next().unwrap_or(text).to_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn plan_prints_a_summary_and_exits_zero() {
    let dir = scratch_dir("plan_summary");
    let config = write(&dir, "plan.toml", PLAN);
    let (out, stdout, stderr) = run(artifacts().command().arg("plan").arg(&config));
    assert!(out.status.success(), "{stderr}");
    for expected in [
        "status:        ok",
        "planning time:",
        "path length:",
        "min clearance:",
        "via points:",
        "final error:",
    ] {
        assert!(stdout.contains(expected), "missing `{expected}` in:\n{stdout}");
    }
}

#[test]
fn plan_out_writes_the_csv_contract() {
    let dir = scratch_dir("plan_out");
    let config = write(&dir, "plan.toml", PLAN);
    let csv = dir.join("traj.csv");
    let (out, _, stderr) = run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv));
    assert!(out.status.success(), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,x,y,z,vx,vy,vz,ax,ay,az\n"));
    let recording = Recording::read_csv(&csv).unwrap();
    assert_eq!(recording.t.len(), 501);
    assert_eq!(recording.t[500], 5.0);
    let last: Vec<f64> = (0..3).map(|d| recording.dofs[d][500]).collect();
    assert!((last[0] - 0.3).abs() < 1e-12 && (last[1] + 0.5).abs() < 1e-12 && (last[2] + 0.3).abs() < 1e-12);
    // Six DoFs add the orientation columns.
    let six = PLAN.replace(
        "rate_hz = 100",
        "rate_hz = 100\nstart_orientation = [0.1, 0.2, 0.3]\ngoal_orientation = [0.0, -0.4, 0.5]",
    );
    let config = write(&dir, "six.toml", &six);
    let (out, _, stderr) = run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv));
    assert!(out.status.success(), "{stderr}");
    let header = std::fs::read_to_string(&csv).unwrap().lines().next().unwrap().to_owned();
    assert_eq!(header, "t,x,y,z,vx,vy,vz,ax,ay,az,roll,pitch,yaw,vroll,vpitch,vyaw,aroll,apitch,ayaw");
}

#[test]
fn a_planning_failure_exits_one_and_says_so() {
    let dir = scratch_dir("plan_failure");
    let text =
        PLAN.replace("seed = 7", "seed = 7\nworkspace = { min = [0.0, 0.0, 0.0], max = [0.0, 0.0, 0.0] }");
    let config = write(&dir, "fail.toml", &text);
    let (out, stdout, stderr) = run(artifacts().command().arg("plan").arg(&config));
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("planning failed") && stderr.contains("no collision-free trajectory"),
        "{stderr}"
    );
}

/// Each bad configuration: (what to change, exit code, fragments the message must contain).
#[test]
fn bad_configurations_are_rejected_naming_file_line_and_field() {
    let dir = scratch_dir("bad_configs");
    let cases: Vec<(&str, String, i32, Vec<&str>)> = vec![
        ("malformed TOML", PLAN.replace("duration = 5.0", "duration = = 5.0"), 2, vec!["bad.toml:12:"]),
        (
            "NaN coordinate",
            PLAN.replace("start = [-0.30, 0.50, 0.30]", "start = [-0.3, nan, 0.30]"),
            2,
            vec!["bad.toml:10: task.start[1]: NaN is not accepted: expected a finite number"],
        ),
        (
            "two coordinates",
            PLAN.replace("goal = [0.30, -0.50, -0.30]", "goal = [0.3, 0.1]"),
            2,
            vec!["bad.toml:11: task.goal: expected 3 numbers [x, y, z], got 2"],
        ),
        (
            "a coordinate of the wrong type",
            PLAN.replace("goal = [0.30, -0.50, -0.30]", "goal = [0.3, \"left\", 0.1]"),
            2,
            vec!["bad.toml:11: task.goal[1]: invalid type: string \"left\""],
        ),
        (
            "negative duration",
            PLAN.replace("duration = 5.0", "duration = -5.0"),
            2,
            vec!["bad.toml:12: task.duration: -5 is not accepted", "seconds > 0"],
        ),
        (
            "too many samples",
            PLAN.replace("duration = 5.0", "duration = 1000.0").replace("rate_hz = 100", "rate_hz = 1e5"),
            2,
            vec!["bad.toml:13: task.rate_hz:", "more than the limit"],
        ),
        (
            "a rate beyond the physical range",
            PLAN.replace("rate_hz = 100", "rate_hz = 1e12"),
            2,
            vec!["bad.toml:13: task.rate_hz: 1e12 is not accepted", "<= 1e5"],
        ),
        (
            "less than one sample interval",
            PLAN.replace("rate_hz = 100", "rate_hz = 1e-300"),
            2,
            vec!["bad.toml:13: task.rate_hz:", "less than one sample interval"],
        ),
        (
            "a huge but finite coordinate",
            PLAN.replace("goal = [0.30, -0.50, -0.30]", "goal = [0.30, -0.50, -3e284]"),
            2,
            vec!["bad.toml:11: task.goal[2]: -3e284 is not accepted", "within ±1e3"],
        ),
        (
            "a huge obstacle",
            PLAN.replace("radius = 0.15", "radius = 1e200"),
            2,
            vec!["bad.toml:18: obstacles[0].radius:", "<= 1e3"],
        ),
        (
            "unknown task key",
            PLAN.replace("rate_hz = 100", "rate_hz = 100\nspeed = 3"),
            2,
            vec!["bad.toml:14: task.speed: unknown field `speed`"],
        ),
        (
            "unknown shape",
            PLAN.replace("shape = \"sphere\"", "shape = \"torus\""),
            2,
            vec!["bad.toml:16: obstacles[0].shape: unknown shape `torus`"],
        ),
        (
            "negative radius",
            PLAN.replace("radius = 0.15", "radius = -0.15"),
            2,
            vec!["bad.toml:18: obstacles[0].radius: -0.15 is not accepted"],
        ),
        (
            "a field of another shape",
            PLAN.replace("radius = 0.15", "radius = 0.15\nhalf_extents = [1, 1, 1]"),
            2,
            vec!["bad.toml:19: obstacles[0].half_extents: a sphere has no `half_extents`"],
        ),
        (
            "a shape without its size",
            PLAN.replace("radius = 0.15\n", ""),
            2,
            vec!["bad.toml:15: obstacles[0]: a sphere needs `radius`"],
        ),
        ("missing task", PLAN.split("[task]").next().unwrap().to_owned(), 2, vec!["missing [task]"]),
        (
            "missing plugin",
            PLAN.replace("plugin = \"fpc\"", "plugin = \"nope\""),
            3,
            vec!["bad.toml: [planner]: plugin `nope` not found", "libhumotion_nope"],
        ),
        (
            "transport without a service",
            format!("[transport]\nserve = 1\n\n{PLAN}"),
            2,
            vec!["bad.toml:1: transport.service: missing field `service`"],
        ),
        (
            "unknown transport key",
            format!("[transport]\nservice = \"humotion/x\"\nrate = 3\n\n{PLAN}"),
            2,
            vec!["bad.toml:3: transport.rate: unknown field `rate`"],
        ),
        (
            "start inside an obstacle",
            PLAN.replace("center = [0.0, 0.0, 0.0]", "center = [-0.3, 0.5, 0.3]"),
            2,
            vec!["bad.toml:9: task: invalid request: start", "inside obstacles[0]"],
        ),
    ];
    for (what, text, code, fragments) in cases {
        let config = write(&dir, "bad.toml", &text);
        let (out, _, stderr) = run(artifacts().command().arg("plan").arg(&config));
        assert_eq!(out.status.code(), Some(code), "{what}: {stderr}");
        for fragment in fragments {
            assert!(stderr.contains(fragment), "{what}: `{fragment}` not in `{stderr}`");
        }
        assert!(!stderr.contains("invalid request: invalid request"), "{what}: doubled prefix in `{stderr}`");
        assert_eq!(stderr.lines().count(), 1, "{what}: one line, got `{stderr}`");
    }
}

/// A rejected plugin parameter is invalid input (exit 2) at the line where the key was
/// written, for every shipped planner; a plugin built against the first ABI layout, which
/// cannot name the key, is reported at its parameter table.
#[test]
fn plugin_parameter_errors_point_at_their_line() {
    let dir = scratch_dir("parameter_errors");
    let dmp = PLAN.replace("plugin = \"fpc\"", "plugin = \"dmp\"").replace("samples = 300\n", "");
    let old_style = PLAN
        .replace("plugin = \"fpc\"", "plugin = \"old_style\"")
        .replace("samples = 300\nclearance = 0.1\nseed = 7", "speed_scale = 1\ncolour = 2");
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "fpc: unknown key",
            PLAN.replace("samples = 300", "sampels = 300"),
            "bad.toml:5: planner.params.sampels: unknown field `sampels`",
        ),
        (
            "fpc: wrong type",
            PLAN.replace("samples = 300", "samples = \"many\""),
            "bad.toml:5: planner.params.samples: invalid type: string \"many\"",
        ),
        (
            "fpc: out of range",
            PLAN.replace("samples = 300", "samples = 0"),
            "bad.toml:5: planner.params.samples: 0 is not accepted",
        ),
        (
            "fpc: negative clearance",
            PLAN.replace("clearance = 0.1", "clearance = -1"),
            "bad.toml:6: planner.params.clearance: -1 is not accepted",
        ),
        (
            "fpc: inline table",
            PLAN.replace("seed = 7", "seed = 7\nworkspace = { min = [0, 0, 0], max = [1, 1] }"),
            "bad.toml:8: planner.params.workspace.max: invalid length 2",
        ),
        (
            "fpc: corrupt basis",
            PLAN.replace("seed = 7", "seed = 7\nbasis = \"corrupt.mat\""),
            "bad.toml:8: planner.params.basis: ",
        ),
        ("dmp: unknown key", dmp.clone(), "bad.toml:6: planner.params.seed: unknown field `seed`"),
        (
            "dmp: out of range",
            dmp.replace("seed = 7", "step = 5.0"),
            "bad.toml:6: planner.params.step: 5 s is not accepted",
        ),
        (
            "plugin's own table",
            PLAN.replace("[task]", "[planner.fpc]\nsecond_stage = 3\n\n[task]"),
            "bad.toml:10: planner.fpc.second_stage: invalid type: integer `3`",
        ),
        ("old-style plugin", old_style, "bad.toml:4: planner.params: unknown field `colour`"),
    ];
    write(&dir, "corrupt.mat", "MATLAB 5.0 MAT-file, truncated");
    for (what, text, fragment) in cases {
        let config = write(&dir, "bad.toml", &text);
        let (out, _, stderr) =
            run(artifacts().command().arg("plan").arg(&config).env("HUMOTION_PLUGIN_PATH", &artifacts().dir));
        assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
        assert!(stderr.contains(fragment), "{what}: `{fragment}` not in `{stderr}`");
        assert_eq!(stderr.lines().count(), 1, "{what}: one line, got `{stderr}`");
    }
    // The old-style plugin plans when its parameters are right: the appended slot broke nothing.
    let accepted = PLAN
        .replace("plugin = \"fpc\"", "plugin = \"old_style\"")
        .replace("samples = 300\nclearance = 0.1\nseed = 7", "speed_scale = 1")
        .replace("[[obstacles]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.15\n", "");
    let config = write(&dir, "ok.toml", &accepted);
    let (out, stdout, stderr) =
        run(artifacts().command().arg("plan").arg(&config).env("HUMOTION_PLUGIN_PATH", &artifacts().dir));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("old_style 0.0.1"), "{stdout}");
}

/// The README's promise: swapping planners is one edit of `plugin`.
#[test]
fn the_demo_swaps_planners_by_editing_plugin_alone() {
    let dir = scratch_dir("demo_swap");
    let demo = std::fs::read_to_string(workspace_root().join("scenarios/demo.toml")).unwrap();
    assert!(demo.contains("plugin = \"fpc\""));
    for plugin in ["fpc", "dmp"] {
        let config =
            write(&dir, "demo.toml", &demo.replace("plugin = \"fpc\"", &format!("plugin = \"{plugin}\"")));
        let (out, stdout, stderr) = run(artifacts().command().arg("plan").arg(&config));
        assert!(out.status.success(), "{plugin}: {stderr}");
        assert!(stdout.contains(&format!("planner:       {plugin} ")), "{plugin}: {stdout}");
        assert!(stderr.is_empty(), "{plugin}: no warnings expected, got `{stderr}`");
    }
    // A misspelt table is not silently ignored.
    let typo = demo.replace("[planner.fpc]", "[planner.fcp]");
    let config = write(&dir, "typo.toml", &typo);
    let (out, _, stderr) = run(artifacts().command().arg("plan").arg(&config));
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("warning:") && stderr.contains("[planner.fcp] is not used"), "{stderr}");
}

#[test]
fn plugin_failures_exit_three_without_crashing_the_host() {
    let dir = scratch_dir("plugin_failures");
    let wrong_abi = PLAN.replace(
        "plugin = \"fpc\"",
        &format!("plugin = {:?}", artifacts().plugin("wrong_abi").display().to_string()),
    );
    let panicking = without_obstacles(PLAN)
        .replace("plugin = \"fpc\"", "plugin = \"misbehaving\"")
        .replace("samples = 300\nclearance = 0.1\nseed = 7", "mode = \"panic_on_plan\"");
    for (what, text, fragment) in [
        ("wrong ABI", wrong_abi, "ABI version 999 does not match"),
        ("panicking plugin", panicking, "planner panicked: deliberate panic inside plan_pieces()"),
    ] {
        let config = write(&dir, "plugin.toml", &text);
        let (out, _, stderr) = run(artifacts()
            .command()
            .arg("plan")
            .arg(&config)
            .env("HUMOTION_PLUGIN_PATH", &artifacts().dir)
            .env("RUST_BACKTRACE", "0"));
        assert_eq!(out.status.code(), Some(3), "{what}: {stderr}");
        assert!(stderr.contains(fragment), "{what}: `{fragment}` not in `{stderr}`");
        assert!(stderr.contains("plugin.toml"), "{what}: the file is named: `{stderr}`");
    }
}

/// `humotion plan … | head -1`: a reader that goes away ends the command quietly.
#[test]
fn a_closed_stdout_ends_quietly_with_exit_zero() {
    let mut child = artifacts()
        .command()
        .arg("plan")
        .arg(workspace_root().join("scenarios/demo.toml"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the summary is written: every write gets EPIPE.
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    assert!(stderr.is_empty(), "no panic, no message: `{stderr}`");
}

/// `listen --timeout` has its own exit status, so scripts can tell "nothing came" apart.
#[test]
fn listen_times_out_with_exit_four() {
    let service = format!("humotion/test/timeout-{}", std::process::id());
    let (out, _, stderr) = run(artifacts().command().args(["listen", &service, "--timeout", "0.2"]));
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("nothing arrived for 0.2 s"), "{stderr}");
}

#[test]
fn plugins_are_found_through_humotion_plugin_path() {
    let dir = scratch_dir("plugin_path");
    let plugins = dir.join("plugins");
    std::fs::create_dir_all(&plugins).unwrap();
    std::fs::copy(
        artifacts().plugin("misbehaving"),
        plugins.join(humotion_host::plugin::library_file_name("elsewhere")),
    )
    .unwrap();
    let config = write(
        &dir,
        "plan.toml",
        &without_obstacles(PLAN)
            .replace("plugin = \"fpc\"", "plugin = \"elsewhere\"")
            .replace("samples = 300\nclearance = 0.1\nseed = 7", ""),
    );
    let (out, _, stderr) = run(artifacts().command().arg("plan").arg(&config));
    assert_eq!(out.status.code(), Some(3), "not found without the path: {stderr}");
    assert!(stderr.contains("plugin `elsewhere` not found: no libhumotion_elsewhere.so in"), "{stderr}");
    // Found through the path, but a library found by name must carry that name.
    let (out, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).env("HUMOTION_PLUGIN_PATH", &plugins));
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains(
            "libhumotion_elsewhere.so: asked for plugin `elsewhere`, but the library is plugin `misbehaving`"
        ),
        "{stderr}"
    );
    // The path comes before the executable's directory, which holds the original.
    let copy = plugins.join(humotion_host::plugin::library_file_name("misbehaving"));
    std::fs::copy(artifacts().plugin("misbehaving"), &copy).unwrap();
    let config = write(
        &dir,
        "plan.toml",
        &std::fs::read_to_string(&config).unwrap().replace("elsewhere", "misbehaving"),
    );
    let (out, stdout, stderr) =
        run(artifacts().command().arg("plan").arg(&config).env("HUMOTION_PLUGIN_PATH", &plugins));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("planner:       misbehaving 0.0.1"), "{stdout}");
    assert!(stdout.contains(&format!("library:       {}", copy.display())), "{stdout}");
}

#[test]
fn batch_reports_every_scenario_and_goes_on_past_bad_ones() {
    let dir = scratch_dir("batch");
    let text = r#"[planner]
plugin = "fpc"
[planner.params]
samples = 200
clearance = 0.1

[[scenario]]
id = "clear"
start = [0.0, 0.0, 0.0]
goal = [0.3, 0.2, 0.1]
duration = 2.0
rate_hz = 50

[[scenario]]
id = "broken"
start = [0.0, 0.0, 0.0]
goal = [0.3, 0.2]
duration = 2.0
rate_hz = 50

[[scenario]]
id = "around"
start = [-0.4, 0.0, 0.0]
goal = [0.4, 0.0, 0.0]
duration = 3.0
rate_hz = 50
[[scenario.obstacles]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.1

[[scenario]]
id = "impossible"
start = [-0.4, 0.0, 0.0]
goal = [0.4, 0.0, 0.0]
duration = 3.0
rate_hz = 50
[[scenario.obstacles]]
shape = "sphere"
center = [0.45, 0.0, 0.0]
radius = 0.1
"#;
    let config = write(&dir, "batch.toml", text);
    let out_dir = dir.join("out");
    let (out, stdout, stderr) =
        run(artifacts().command().arg("batch").arg(&config).arg("--out").arg(&out_dir));
    assert!(out.status.success(), "{stderr}");
    assert!(
        stdout.contains("4 scenarios: 2 ok, 0 unsafe, 0 failed, 2 error; planning time median"),
        "{stdout}"
    );
    let summary = std::fs::read_to_string(out_dir.join("summary.csv")).unwrap();
    let rows: Vec<Vec<&str>> = summary.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0][..6],
        ["id", "status", "plan_us", "final_error_m", "path_length_m", "min_clearance_m"]
    );
    assert_eq!((rows[1][0], rows[1][1]), ("clear", "ok"));
    assert_eq!((rows[2][0], rows[2][1]), ("broken", "error"));
    assert!(
        summary
            .lines()
            .nth(2)
            .unwrap()
            .contains("batch.toml:17: scenario[1].goal: expected 3 numbers [x, y, z], got 2"),
        "{summary}"
    );
    assert_eq!((rows[3][0], rows[3][1]), ("around", "ok"));
    assert!(rows[3][5].parse::<f64>().unwrap() >= 0.1 - 1e-5, "clearance {}", rows[3][5]);
    assert!(rows[3][3].parse::<f64>().unwrap() < 1e-12, "final error {}", rows[3][3]);
    assert_eq!((rows[4][0], rows[4][1]), ("impossible", "error"));
    let trajectories = std::fs::read_to_string(out_dir.join("trajectories.csv")).unwrap();
    assert!(trajectories.starts_with("id,t,x,y,z,"));
    assert_eq!(trajectories.lines().filter(|l| l.starts_with("clear,")).count(), 101);
    assert_eq!(trajectories.lines().filter(|l| l.starts_with("around,")).count(), 151);

    // The summary alone: the same rows, and the earlier batch's trajectories.csv removed
    // rather than left beside a summary it does not belong to.
    let (out, stdout, stderr) = run(artifacts()
        .command()
        .arg("batch")
        .arg(&config)
        .arg("--out")
        .arg(&out_dir)
        .arg("--no-trajectories"));
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("trajectories.csv of an earlier batch"), "{stderr}");
    assert!(stdout.contains("4 scenarios: 2 ok, 0 unsafe, 0 failed, 2 error;"), "{stdout}");
    assert!(!stdout.contains("trajectories.csv"), "{stdout}");
    assert!(!out_dir.join("trajectories.csv").exists());
    let again = std::fs::read_to_string(out_dir.join("summary.csv")).unwrap();
    let statuses = |text: &str| -> Vec<String> {
        text.lines().map(|l| l.split(',').take(2).collect::<Vec<_>>().join(",")).collect()
    };
    assert_eq!(statuses(&again), statuses(&summary));
}

#[test]
fn fpca_recovers_a_known_basis_from_curves_synthesised_from_it() {
    // Known basis: zero-mean orthonormal functions; scores orthogonal across recordings, so
    // the sample covariance is diagonal and its eigenfunctions are exactly the truth.
    let dir = scratch_dir("fpca");
    let samples = 101;
    let h = 1.0 / (samples - 1) as f64;
    let w: Vec<f64> = (0..samples).map(|i| if i == 0 || i + 1 == samples { h / 2.0 } else { h }).collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).zip(&w).map(|((x, y), w)| x * y * w).sum::<f64>();
    let mut truth: Vec<Vec<f64>> = vec![vec![1.0; samples]];
    for k in 1..=3 {
        let mut f: Vec<f64> =
            (0..samples).map(|i| (std::f64::consts::PI * k as f64 * i as f64 * h).cos()).collect();
        for g in truth.clone() {
            let c = dot(&f, &g) / dot(&g, &g);
            f.iter_mut().zip(&g).for_each(|(x, y)| *x -= c * y);
        }
        let n = dot(&f, &f).sqrt();
        f.iter_mut().for_each(|x| *x /= n);
        truth.push(f);
    }
    truth.remove(0);
    let sigmas = [0.2, 0.05, 0.01];
    // Orthogonal, centred scores: rows of a Hadamard-like ±1 pattern.
    let count = 8;
    let score = |k: usize, j: usize| if (j >> k) & 1 == 0 { 1.0 } else { -1.0 };
    for j in 0..count {
        let t: Vec<f64> = (0..samples).map(|i| 1.5 * i as f64 * h).collect();
        let curve: Vec<f64> = (0..samples)
            .map(|i| 0.1 * j as f64 + (0..3).map(|k| sigmas[k] * score(k, j) * truth[k][i]).sum::<f64>())
            .collect();
        let recording = Recording { t, dofs: vec![curve.clone(), curve.iter().map(|x| -x).collect(), curve] };
        std::fs::write(dir.join(format!("r{j}.csv")), recording.to_csv()).unwrap();
    }
    let out = dir.join("basis.txt");
    let (status, stdout, stderr) = run(artifacts()
        .command()
        .args(["fpca", "--components", "3", "--samples"])
        .arg(samples.to_string())
        .arg(&dir)
        .arg("--out")
        .arg(&out));
    assert!(status.status.success(), "{stderr}");
    assert!(stdout.contains("explained variance"), "{stdout}");
    let basis = Basis::load(&out).unwrap();
    for k in 0..3 {
        let found = &basis.dof(0).functions[k + 1];
        let sign = if dot(found, &truth[k]) < 0.0 { -1.0 } else { 1.0 };
        let worst = found.iter().zip(&truth[k]).map(|(a, b)| (sign * a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-5, "component {} differs by {worst:e}", k + 1);
    }
    let variance = basis.dof(0).explained_variance.clone().unwrap();
    let total: f64 = sigmas.iter().map(|s| s * s).sum();
    assert!((variance[0] - sigmas[0] * sigmas[0] / total).abs() < 1e-4, "{variance:?}");
}

#[test]
fn every_command_explains_itself() {
    let (out, stdout, _) = run(artifacts().command().arg("--help"));
    assert!(out.status.success());
    for command in ["plan", "batch", "listen", "fpca", "synth-reaches", "scenes"] {
        assert!(stdout.contains(command), "--help lists {command}");
        let (out, help, _) = run(artifacts().command().args([command, "--help"]));
        assert!(out.status.success() && help.len() > 200, "{command} --help: {help}");
    }
    let (_, plan_help, _) = run(artifacts().command().args(["plan", "--help"]));
    assert!(plan_help.contains("t,x,y,z,vx,vy,vz,ax,ay,az"), "{plan_help}");
}

#[test]
fn the_shipped_scenarios_plan() {
    let root = workspace_root();
    let (out, stdout, stderr) = run(artifacts().command().arg("plan").arg(root.join("scenarios/demo.toml")));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("status:        ok"), "{stdout}");
    for class in 1..=4 {
        let file = root.join(format!("scenarios/class{class}.toml"));
        let out_dir = scratch_dir(&format!("class{class}"));
        let (out, stdout, stderr) =
            run(artifacts().command().arg("batch").arg(&file).arg("--out").arg(&out_dir));
        assert!(out.status.success(), "{}: {stderr}", file.display());
        assert!(stdout.contains(" 0 error"), "{stdout}");
    }
}

/// A planner whose field is too weak goes straight through a sphere: the host's own check
/// catches it, whatever the planner claims. `plan` exits 1 naming obstacle, depth and time;
/// `--write-unsafe` still writes the file but never exits 0; `batch` says `unsafe`.
#[test]
fn a_path_through_an_obstacle_is_never_ok() {
    let dir = scratch_dir("unsafe_plan");
    let through = r#"[planner]
plugin = "dmp"
[planner.params]
clearance = 0.02
[planner.dmp]
lambda = 0.0
[task]
start = [-0.5, 0.0, 0.0]
goal = [0.5, 0.0, 0.0]
duration = 2.0
rate_hz = 100
[[obstacles]]
shape = "sphere"
center = [0.0, 0.03, 0.0]
radius = 0.3
"#;
    let config = write(&dir, "through.toml", through);
    let csv = dir.join("through.csv");
    let (out, stdout, stderr) = run(artifacts().command().arg("plan").arg(&config));
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stdout.is_empty(), "no `status: ok` summary for an unsafe plan: {stdout}");
    assert!(
        stderr.contains(
            "through.toml: unsafe plan: the path enters obstacles[0] (sphere) 0.2700 m deep at t = "
        ),
        "{stderr}"
    );
    let (out, _, _) = run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv));
    assert_eq!(out.status.code(), Some(1));
    assert!(!csv.exists(), "an unsafe trajectory is not written without --write-unsafe");
    let (out, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv).arg("--write-unsafe"));
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 202, "written on request");

    let batch = through
        .replace("[task]", "[[scenario]]\nid = \"through\"")
        .replace("[[obstacles]]", "[[scenario.obstacles]]");
    let config = write(&dir, "batch.toml", &batch);
    let (out, stdout, stderr) =
        run(artifacts().command().arg("batch").arg(&config).arg("--out").arg(dir.join("b")));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("1 scenarios: 0 ok, 1 unsafe"), "{stdout}");
    let summary = std::fs::read_to_string(dir.join("b/summary.csv")).unwrap();
    let row = summary.lines().nth(1).unwrap();
    assert!(row.starts_with("through,unsafe,"), "{row}");
    assert!(row.contains(",-0.27"), "the clearance column is the signed depth: {row}");
    assert!(row.ends_with("0.2700 m deep at t = 0.9348 s"), "{row}");
    let trajectories = std::fs::read_to_string(dir.join("b/trajectories.csv")).unwrap();
    assert_eq!(trajectories.lines().count(), 1, "only the header: {trajectories}");
}
