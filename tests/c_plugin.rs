//! The C planner example (examples/c_planner/min_jerk.c, built by build.rs with the `cc`
//! crate against humotion_plugin.h): loaded through the real ABI, it passes the conformance
//! suite, its via-point solution is the minimum-jerk one, and `humotion plan` finds it by
//! name and by path and points at a parameter it rejects.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use humotion_conformance::{Options, Outcome, run};
use humotion_host::plugin::PlannerLibrary;
use humotion_sdk::{PlanRequest, Planner, Sample, ViaPoint};
use humotion_tests::{artifacts, scratch_dir};

fn library() -> PathBuf {
    PathBuf::from(env!("HUMOTION_C_PLANNER"))
}

fn planner() -> humotion_host::plugin::PluginPlanner {
    PlannerLibrary::open(&library()).unwrap().configure("# no parameters\n", ".".as_ref()).unwrap()
}

fn plan(request: &PlanRequest) -> Vec<Sample> {
    let mut samples = Vec::new();
    planner().plan(request, &mut samples).unwrap();
    samples
}

#[test]
fn the_c_planner_passes_the_conformance_suite_through_the_abi() {
    let library = PlannerLibrary::open(&library()).unwrap();
    assert_eq!((library.name(), library.version()), ("min_jerk", "0.1.0"));
    let mut planner = library.configure("", ".".as_ref()).unwrap();
    let report = run(&mut planner, &Options::default());
    assert!(report.failures.is_empty(), "{report}");
    // It claims everything but obstacles: only the (three) obstacle checks are skipped.
    let skipped: Vec<&str> =
        report.checks.iter().filter(|(_, o)| matches!(o, Outcome::Skipped(_))).map(|(n, _)| *n).collect();
    assert_eq!(skipped.len(), 3, "{report}");
    assert!(skipped.iter().all(|n| n.contains("obstacle")), "{report}");
}

/// The rest-to-rest minimum-jerk reach of one DoF: p0 + Δ (10 s³ − 15 s⁴ + 6 s⁵).
fn min_jerk(p0: f64, p1: f64, duration: f64, t: f64) -> [f64; 3] {
    let (s, d) = (t / duration, p1 - p0);
    [
        p0 + d * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5)),
        d * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration,
        d * (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / duration.powi(2),
    ]
}

fn assert_on_min_jerk(samples: &[Sample], request: &PlanRequest) {
    for s in samples {
        for d in 0..request.dof_count {
            let expected =
                min_jerk(request.start.position[d], request.goal.position[d], request.duration, s.t);
            let got = [s.position[d], s.velocity[d], s.acceleration[d]];
            for k in 0..3 {
                assert!((got[k] - expected[k]).abs() < 1e-9, "t = {}, DoF {d}: {got:?} vs {expected:?}", s.t);
            }
        }
    }
}

#[test]
fn without_via_points_it_is_the_minimum_jerk_quintic() {
    let mut request = PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 100.0);
    request.dof_count = 6;
    request.goal.position[3..].copy_from_slice(&[0.5, -0.2, 1.0]);
    assert_on_min_jerk(&plan(&request), &request);
}

#[test]
fn via_points_on_the_minimum_jerk_path_leave_it_unchanged() {
    // The minimum-jerk path through points that the unconstrained optimum passes anyway is
    // that optimum: a check of the via-point solution (C4 continuity at each via point).
    let mut request = PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 100.0);
    let on_path = |t: f64| -> [f64; 3] {
        std::array::from_fn(|d| min_jerk(request.start.position[d], request.goal.position[d], 2.0, t)[0])
    };
    request.via_points =
        [0.3, 0.55, 1.2, 1.77].iter().map(|&t| ViaPoint { position: on_path(t), time: t }).collect();
    assert_on_min_jerk(&plan(&request), &request);
}

#[test]
fn via_points_off_the_path_are_passed_with_continuous_jerk() {
    let mut request = PlanRequest::point_to_point([0.0; 3], [0.3, 0.0, 0.0], 1.0, 1000.0);
    request.via_points = vec![ViaPoint { position: [0.2, 0.1, 0.05], time: 0.4 }];
    let samples = plan(&request);
    let at = samples.iter().position(|s| (s.t - 0.4).abs() < 1e-12).unwrap();
    assert!((samples[at].position[1] - 0.1).abs() < 1e-12);
    // Jerk is continuous at the via point (C4): extrapolated from either side, from the
    // accelerations' differences, it agrees; a C2 spline through the point would jump.
    let h = 1e-3;
    let jerk = |i: usize| (samples[i].acceleration[1] - samples[i - 1].acceleration[1]) / h;
    let left = 1.5 * jerk(at) - 0.5 * jerk(at - 1);
    let right = 1.5 * jerk(at + 1) - 0.5 * jerk(at + 2);
    assert!((left - right).abs() < 1e-3 * left.abs().max(1.0), "jerk {left} before, {right} after");
    assert!(left.abs() > 1.0, "a via point off the path bends it: jerk {left}");
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const TASK: &str = "[task]\nstart = [-0.30, 0.50, 0.30]\ngoal = [0.30, -0.50, -0.30]\nduration = 2.0\nrate_hz = 100\n\
                    [[task.via_points]]\nposition = [0.0, 0.2, 0.1]\ntime = 0.8\n";

#[test]
fn humotion_plan_loads_it_by_name_and_by_path() {
    let dir = scratch_dir("c-plugin-plan");
    let plugins = dir.join("plugins");
    std::fs::create_dir_all(&plugins).unwrap();
    std::fs::copy(library(), plugins.join("libhumotion_min_jerk.so")).unwrap();
    let by_name = write(&dir, "by_name.toml", &format!("[planner]\nplugin = \"min_jerk\"\n{TASK}"));
    let out = dir.join("by_name.csv");
    let (output, stdout, stderr) = humotion_tests::run(
        artifacts()
            .command()
            .arg("plan")
            .arg(&by_name)
            .arg("--out")
            .arg(&out)
            .env("HUMOTION_PLUGIN_PATH", &plugins),
    );
    assert!(output.status.success(), "{stderr}");
    assert!(stdout.is_empty() && stderr.contains("wrote 201 samples"), "{stderr}");
    let csv = std::fs::read_to_string(&out).unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!((last[0], last[1], last[2], last[3]), (2.0, 0.3, -0.5, -0.3), "ends exactly at the goal");
    let by_path = write(
        &dir,
        "by_path.toml",
        &format!("[planner]\nplugin = \"./plugins/libhumotion_min_jerk.so\"\n{TASK}"),
    );
    let (output, stdout, stderr) = humotion_tests::run(artifacts().command().arg("plan").arg(&by_path));
    assert!(output.status.success(), "{stderr}");
    assert!(stdout.contains("status:        ok"), "{stdout}");
    assert!(stdout.contains("planner:       min_jerk 0.1.0 (minimum-jerk quintics"), "{stdout}");
}

#[test]
fn a_parameter_it_rejects_is_named_at_its_line() {
    let dir = scratch_dir("c-plugin-params");
    let path = library().display().to_string();
    let config = write(
        &dir,
        "params.toml",
        &format!("[planner]\nplugin = {path:?}\n[planner.params]\nstiffness = 3\n{TASK}"),
    );
    let (output, _, stderr) = humotion_tests::run(artifacts().command().arg("plan").arg(&config));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("params.toml:4"), "points at the line: {stderr}");
    assert!(stderr.contains("stiffness"), "{stderr}");
    assert!(stderr.contains("min_jerk takes no parameters"), "{stderr}");
}
