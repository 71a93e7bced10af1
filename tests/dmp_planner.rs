//! The DMP baseline through its real plugin: conformance (with the properties it does not
//! promise skipped), reproduction of its demonstration, generalisation, the potential field.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_conformance::{Options, Outcome, run};
use humotion_dmp::{DEFAULT_DEMONSTRATION, read_demonstration};
use humotion_geometry::ObstacleSet;
use humotion_host::plugin::{LoadError, PlannerLibrary, PluginPlanner};
use humotion_sdk::{Obstacle, PlanError, PlanRequest, Planner, Sample};
use humotion_tests::{artifacts, norm3, run as run_command, scratch_dir, workspace_root};

fn dmp(params: &str) -> PluginPlanner {
    PlannerLibrary::open(&artifacts().plugin("dmp")).unwrap().configure(params, ".".as_ref()).unwrap()
}

fn plan(planner: &mut PluginPlanner, request: &PlanRequest) -> Vec<Sample> {
    let mut samples = Vec::new();
    planner.plan(request, &mut samples).unwrap_or_else(|e| panic!("{e}"));
    samples
}

fn final_error(samples: &[Sample], request: &PlanRequest) -> f64 {
    let last = samples.last().unwrap();
    norm3(&[
        last.position[0] - request.goal.position[0],
        last.position[1] - request.goal.position[1],
        last.position[2] - request.goal.position[2],
    ])
}

#[test]
fn the_dmp_plugin_conforms_and_skips_only_what_it_does_not_promise() {
    let mut planner = dmp("");
    let report = run(&mut planner, &Options::default());
    assert!(report.failures.is_empty(), "{report}");
    let skipped: Vec<&str> =
        report.checks.iter().filter(|(_, o)| matches!(o, Outcome::Skipped(_))).map(|(n, _)| *n).collect();
    assert_eq!(skipped.len(), 5, "{report}");
    for expected in [
        "goal state is met exactly",
        "moving start",
        "forced via points",
        "collision_free",
        "where they move",
    ] {
        assert!(skipped.iter().any(|s| s.contains(expected)), "`{expected}` should be skipped:\n{report}");
    }
}

#[test]
fn it_reproduces_its_demonstration() {
    let demo = read_demonstration(DEFAULT_DEMONSTRATION, "demo.csv".as_ref()).unwrap();
    let last = demo.t.len() - 1;
    let mut request = PlanRequest::point_to_point(
        [demo.y[0][0], demo.y[1][0], demo.y[2][0]],
        [demo.y[0][last], demo.y[1][last], demo.y[2][last]],
        demo.duration(),
        200.0,
    );
    request.dof_count = 6;
    for d in 3..6 {
        request.start.position[d] = demo.y[d][0];
        request.goal.position[d] = demo.y[d][last];
    }
    let samples = plan(&mut dmp(""), &request);
    assert_eq!(samples.len(), demo.t.len());
    let worst = samples
        .iter()
        .enumerate()
        .map(|(k, s)| (0..6).map(|d| (s.position[d] - demo.y[d][k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    // Measured 2.8e-4 (m and rad) with 21 mollifiers and RK4 at 1 ms.
    assert!(worst < 5e-4, "largest deviation from the demonstration {worst:e}");
}

#[test]
fn it_generalises_to_new_goals_and_durations_smoothly() {
    let mut planner = dmp("");
    for (goal, duration) in [([0.4, 0.1, 0.3], 2.0), ([-0.2, -0.4, 0.1], 3.0), ([0.1, 0.5, -0.3], 1.2)] {
        let request = PlanRequest::point_to_point([-0.2, 0.2, -0.1], goal, duration, 100.0);
        let samples = plan(&mut planner, &request);
        let error = final_error(&samples, &request);
        assert!(error < 0.01, "final error {error} for goal {goal:?}");
        assert!(error > 1e-9, "a DMP does not hit the goal exactly; {error} suggests the goal was forced");
        // One bell: the speed starts and ends near rest and crosses half its peak exactly
        // twice (ripples, which the paper attributes to the basis functions, stay below).
        let speed: Vec<f64> = samples.iter().map(|s| norm3(&s.velocity)).collect();
        let peak = speed.iter().copied().fold(0.0, f64::max);
        assert!(speed[0] < 0.05 * peak && speed[speed.len() - 1] < 0.05 * peak, "starts and ends near rest");
        let crossings = speed.windows(2).filter(|w| (w[0] < 0.5 * peak) != (w[1] < 0.5 * peak)).count();
        assert_eq!(crossings, 2, "goal {goal:?}: the speed profile is not a single bell");
        // Jerk: measured about 13× that of a minimum-jerk reach of the same length and
        // duration (the paper's Table 2-4 show the DMP's jerk several times the fPC's).
        let dt = 0.01;
        let jerk = samples
            .windows(2)
            .map(|w| {
                norm3(&[
                    (w[1].acceleration[0] - w[0].acceleration[0]) / dt,
                    (w[1].acceleration[1] - w[0].acceleration[1]) / dt,
                    (w[1].acceleration[2] - w[0].acceleration[2]) / dt,
                ])
            })
            .sum::<f64>()
            / (samples.len() - 1) as f64;
        let length = norm3(&[goal[0] + 0.2, goal[1] - 0.2, goal[2] + 0.1]);
        // Mean |jerk| of a minimum-jerk reach: L/T³ · ∫|60 − 360 s + 360 s²| ds = L/T³ · 23.09.
        let minimum = length / duration.powi(3) * 23.09;
        assert!(jerk < 20.0 * minimum, "mean jerk {jerk} vs minimum-jerk {minimum}");
    }
}

#[test]
fn the_potential_field_clears_an_obstacle_the_plain_dmp_hits() {
    let mut request = PlanRequest::point_to_point([-0.4, 0.0, 0.0], [0.4, 0.05, 0.0], 2.0, 100.0);
    request.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.0, 0.0], radius: 0.1 }];
    let obstacles = ObstacleSet::new(&request.obstacles).unwrap();
    let distance = |samples: &[Sample]| {
        obstacles.polyline_distance(samples.iter().map(|s| [s.position[0], s.position[1], s.position[2]])).0
    };
    let plain = plan(&mut dmp("lambda = 0\nclearance = 0.05"), &request);
    // Signed: the plain reach goes 0.07 m deep into the sphere.
    let depth = -distance(&plain);
    assert!(depth > 0.05, "without the field the reach passes through the sphere ({depth} m deep)");
    let coupled = plan(&mut dmp("lambda = 1\nbeta = 2\nclearance = 0.05"), &request);
    let clearance = distance(&coupled);
    assert!(clearance > 0.03, "with the field the reach keeps {clearance} m from the sphere");
}

#[test]
fn the_field_reacts_to_an_obstacle_where_it_is_and_how_it_moves() {
    use humotion_sdk::ObstacleMotion;
    // A ball crosses the reach along y and meets the plain reach half-way, at t = 1 s.
    let mut request = PlanRequest::point_to_point([-0.4, 0.0, 0.0], [0.4, 0.05, 0.0], 2.0, 1000.0);
    request.obstacles = vec![Obstacle::Sphere { center: [0.0, -0.5, 0.0], radius: 0.08 }];
    request.obstacle_motions = vec![ObstacleMotion::Velocity([0.0, 0.5, 0.0])];
    let set = ObstacleSet::new(&request.obstacles).unwrap();
    // Distance from the ball where it is at each sample's time.
    let clearance = |samples: &[Sample]| {
        samples
            .iter()
            .map(|s| {
                let o = request.obstacle_motions[0].offset_at(s.t);
                set.signed_distance_to(0, [s.position[0] - o[0], s.position[1] - o[1], s.position[2] - o[2]])
            })
            .fold(f64::INFINITY, f64::min)
    };
    let params = "lambda = 1\nbeta = 2\nclearance = 0.05";
    let plain = plan(&mut dmp("lambda = 0\nclearance = 0.05"), &request);
    assert!(clearance(&plain) < 0.0, "the plain reach must meet the ball ({} m)", clearance(&plain));
    let reacting = plan(&mut dmp(params), &request);
    // Coupled to the ball frozen where it is written, the reach does not avoid it.
    let mut frozen = request.clone();
    frozen.obstacle_motions.clear();
    let blind = plan(&mut dmp(params), &frozen);
    assert!(
        clearance(&blind) < 0.0,
        "coupled to the frozen ball the reach still meets it ({} m)",
        clearance(&blind)
    );
    assert!(clearance(&reacting) > 0.02, "coupled to the moving ball it keeps {} m", clearance(&reacting));
}

#[test]
fn a_demonstration_file_with_positions_only_is_learned() {
    let dir = scratch_dir("dmp_demonstration");
    let file = dir.join("reach.csv");
    // A minimum-jerk reach, positions only, at uneven times.
    let mut text = String::from("t,x,y,z\n");
    let times: Vec<f64> = (0..=120).map(|k| 1.2 * (k as f64 / 120.0).powf(1.1)).collect();
    for t in &times {
        let s = t / 1.2;
        let m = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        text.push_str(&format!("{t},{},{},{}\n", 0.1 + 0.3 * m, -0.2 + 0.1 * m, 0.05 - 0.2 * m));
    }
    std::fs::write(&file, text).unwrap();
    let mut planner = dmp(&format!("demonstration = {:?}", file.display().to_string()));
    let request = PlanRequest::point_to_point([0.1, -0.2, 0.05], [0.4, -0.1, -0.15], 1.2, 100.0);
    let samples = plan(&mut planner, &request);
    let mid = &samples[60];
    let expected = [0.1 + 0.3 * 0.5, -0.2 + 0.1 * 0.5, 0.05 - 0.2 * 0.5];
    let error =
        norm3(&[mid.position[0] - expected[0], mid.position[1] - expected[1], mid.position[2] - expected[2]]);
    assert!(error < 2e-3, "mid-reach deviates {error} m from the minimum-jerk demonstration");
    // Orientation was not demonstrated: 6-DoF requests are refused, not guessed.
    let mut six = request.clone();
    six.dof_count = 6;
    let error = planner.plan(&six, &mut Vec::new()).unwrap_err();
    assert!(matches!(error, PlanError::InvalidRequest(_)), "{error}");
}

#[test]
fn bad_parameters_are_rejected_by_name() {
    let library = PlannerLibrary::open(&artifacts().plugin("dmp")).unwrap();
    for (params, key, fragment) in [
        ("kk = 3", "kk", "unknown field `kk`"),
        ("beta = 0.5", "beta", "0.5 is not accepted: expected a number from 1 to 100"),
        ("k = 1e300", "k", "expected a number > 0 and ≤ 1e9"),
        ("lambda = 1e300", "lambda", "expected a number from 0 to 1e9"),
        ("clearance = 1e300", "clearance", "expected metres from 0 to 1e3"),
        ("basis = \"wavelet\"", "basis", "unknown variant `wavelet`"),
        ("step = 0.5", "step", "expected at most 0.1 s"),
        ("demonstration = \"/nonexistent.csv\"", "demonstration", "/nonexistent.csv"),
    ] {
        let error = library.configure(params, ".".as_ref()).unwrap_err();
        let LoadError::InvalidParams { key: Some(named), message, .. } = &error else {
            panic!("{params}: not a keyed parameter error: {error}");
        };
        assert_eq!(named, key, "{params}: {error}");
        assert!(message.contains(fragment), "{params}: {error}");
    }
}

#[test]
/// The demo's swap is in tests/cli.rs; here a whole batch of the paper's scenes.
fn swapping_the_plugin_in_a_batch_file_just_works() {
    let root = workspace_root();
    let dir = scratch_dir("dmp_swap");
    let class = std::fs::read_to_string(root.join("scenarios/class2.toml")).unwrap();
    let swapped = class.replace("plugin = \"fpc\"", "plugin = \"dmp\"");
    let batch = dir.join("class2-dmp.toml");
    std::fs::write(&batch, swapped).unwrap();
    let (out, stdout, stderr) =
        run_command(artifacts().command().arg("batch").arg(&batch).arg("--out").arg(dir.join("out")));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("100 scenarios: 100 ok"), "{stdout}");
}

#[test]
fn the_exact_and_runge_kutta_integrators_agree() {
    let mut free = PlanRequest::point_to_point([-0.3, 0.2, 0.1], [0.35, -0.25, -0.1], 2.5, 100.0);
    let mut around = free.clone();
    around.obstacles = vec![Obstacle::Sphere { center: [0.02, 0.0, 0.0], radius: 0.08 }];
    // Around the obstacle the exact integrator ramps the coupling over each step (second order)
    // where RK4 re-evaluates it: measured 1.9e-4 m apart (a held coupling: 2.8e-3 m).
    for (request, tolerance) in [(&mut free, 1e-6), (&mut around, 1e-3)] {
        let exact = plan(&mut dmp("integrator = \"exact\"\nclearance = 0.05"), request);
        let rk4 = plan(&mut dmp("integrator = \"rk4\"\nclearance = 0.05"), request);
        let worst = exact
            .iter()
            .zip(&rk4)
            .map(|(a, b)| {
                norm3(&[
                    a.position[0] - b.position[0],
                    a.position[1] - b.position[1],
                    a.position[2] - b.position[2],
                ])
            })
            .fold(0.0, f64::max);
        assert!(
            worst < tolerance,
            "{} obstacles: integrators differ by {worst:e} m",
            request.obstacles.len()
        );
    }
}

#[test]
fn the_default_field_keeps_the_clearance_where_ginesis_gain_does_not() {
    // The paper's class 2 (one sphere r = 0.2 m, 0.2 m clearance; every straight reach crosses
    // the margin). With λ = 10 (the default) the DMP stays outside the margin; with the
    // reference code's λ = 1 most reaches enter it and meet the field's near-surface pushes.
    // (scenarios/compare.sh: 0.0 % against 60.8 % of 1000 scenes.)
    let scenes =
        humotion_scenes::generate(humotion_scenes::SceneClass::OneLarge, 40, 11, 0.2, 100.0).unwrap();
    let inside = |params: &str| {
        let mut planner = dmp(params);
        scenes
            .iter()
            .filter(|scene| {
                let obstacles = ObstacleSet::new(&scene.obstacles).unwrap();
                let samples = plan(&mut planner, scene);
                let (distance, _) = obstacles
                    .polyline_distance(samples.iter().map(|s| [s.position[0], s.position[1], s.position[2]]));
                distance < 0.2 - 1e-6
            })
            .count()
    };
    let (default, reference) = (inside(""), inside("lambda = 1"));
    assert!(default <= 1, "the default field lets {default} of 40 reaches into the margin");
    assert!(reference >= 15, "λ = 1 lets only {reference} of 40 reaches into the margin");
}
