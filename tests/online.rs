//! Online replanning through the real fPC plugin: every cycle replans from the current
//! reference state, the reference stays C² across every switch, moving obstacles are
//! cleared where they truly are, and a failed replan keeps the last valid plan.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_host::plugin::{PlannerLibrary, PluginPlanner};
use humotion_online::{Adoption, CycleOutcome, OnlineError, OnlineSettings, Pace, Prediction, run};
use humotion_sdk::{
    MotionKnot, Obstacle, ObstacleMotion, PieceBuffer, PlanError, PlanReport, PlanRequest, Planner,
    PlannerInfo, SampleBuffer,
};
use humotion_tests::artifacts;

fn fpc(params: &str) -> PluginPlanner {
    PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap().configure(params, ".".as_ref()).unwrap()
}

fn settings(clearance: f64, prediction: Prediction) -> OnlineSettings {
    OnlineSettings {
        rate_hz: 200.0,
        clearance_m: clearance,
        final_hold_s: 0.05,
        prediction,
        ..Default::default()
    }
}

/// A reach along x in 2 s and a ball crossing it along y, meeting the straight reach at 1 s.
fn crossing(motion: ObstacleMotion, written_y: f64) -> PlanRequest {
    let mut task = PlanRequest::point_to_point([-0.3, 0.3, 0.0], [0.3, 0.3, 0.0], 2.0, 200.0);
    task.obstacles = vec![Obstacle::Sphere { center: [0.0, written_y, 0.0], radius: 0.08 }];
    task.obstacle_motions = vec![motion];
    task
}

/// The largest jump of the executed reference between cycles, per derivative order, scaled
/// by the period (what a C² reference sampled at that rate can do: bounded by its next
/// derivative times the period).
fn largest_steps(samples: &[humotion_sdk::Sample]) -> [f64; 3] {
    let mut worst = [0.0_f64; 3];
    for w in samples.windows(2) {
        let dt = w[1].t - w[0].t;
        for d in 0..3 {
            worst[0] = worst[0].max((w[1].position[d] - w[0].position[d]).abs() / dt);
            worst[1] = worst[1].max((w[1].velocity[d] - w[0].velocity[d]).abs() / dt);
            worst[2] = worst[2].max((w[1].acceleration[d] - w[0].acceleration[d]).abs() / dt);
        }
    }
    worst
}

#[test]
fn a_plan_that_stays_clear_is_kept_and_one_that_does_not_is_replaced_smoothly() {
    let mut planner = fpc("");
    let task = PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 200.0);
    let online =
        run(&mut planner, &task, settings(0.0, Prediction::Exact), Pace::AsFastAsPossible, |_, _| {})
            .unwrap();
    let s = &online.summary;
    assert_eq!(online.executed.len(), 401);
    assert_eq!(online.executed.last().unwrap().t, 2.0);
    // Nothing in the way: the first plan stays in force, every cycle checks it.
    assert_eq!((s.replanned, s.failed + s.rejected), (1, 0), "{s:?}");
    assert_eq!(s.valid + s.held + 1, s.cycles);
    assert!(s.final_error_m < 1e-9, "{s:?}");
    // A ball that turns onto the path: the plan is replaced when the ball makes it unsafe,
    // from the reference state (checked to 1e-9 m, 1e-6 m/s, 1e-4 m/s² before adoption), so
    // the stitched reference has no jumps.
    let clearance = 0.05;
    let task = crossing(turning(), 0.15);
    let mut planner = fpc(&format!("clearance = {clearance}\nsamples = 300"));
    let mut switches = Vec::new();
    let record_switch = |c: &humotion_online::CycleRecord, r: &humotion_online::Replanner| {
        if c.outcome == CycleOutcome::Replanned && c.time > 0.0 {
            let (start, samples) = r.plan_samples();
            switches.push(humotion_sdk::Sample { t: start, ..samples[0] });
        }
    };
    let online = run(
        &mut planner,
        &task,
        settings(clearance, Prediction::ConstantVelocity),
        Pace::AsFastAsPossible,
        record_switch,
    )
    .unwrap();
    let s = &online.summary;
    assert!(s.min_clearance_m >= clearance - 1e-6, "{s:?}");
    assert!(s.final_error_m < 1e-9, "{s:?}");
    assert!(s.replanned > 1, "{s:?}");
    assert_switches_are_c2(&online, &switches);
}

/// At every switch the new plan starts from the executed reference at that instant: the
/// first sample of the adopted plan equals the stitched reference's sample there.
fn assert_switches_are_c2(online: &humotion_online::OnlineRun, switches: &[humotion_sdk::Sample]) {
    assert!(!switches.is_empty());
    for first in switches {
        let k = (first.t * 200.0).round() as usize;
        let executed = &online.executed[k];
        assert!((executed.t - first.t).abs() < 1e-12);
        for d in 0..3 {
            assert!((executed.position[d] - first.position[d]).abs() <= 1e-9, "{executed:?} {first:?}");
            assert!((executed.velocity[d] - first.velocity[d]).abs() <= 1e-6, "{executed:?} {first:?}");
            assert!(
                (executed.acceleration[d] - first.acceleration[d]).abs() <= 1e-4,
                "{executed:?} {first:?}"
            );
        }
    }
    let [speed, acceleration, _] = largest_steps(&online.executed);
    assert!(speed < 2.0 && acceleration < 20.0, "{speed} {acceleration}");
}

#[test]
fn a_crossing_ball_is_cleared_where_it_truly_is() {
    let clearance = 0.05;
    for speed in [0.3, 0.6, 1.0] {
        let task = crossing(ObstacleMotion::Velocity([0.0, speed, 0.0]), 0.3 - speed);
        let mut planner = fpc(&format!("clearance = {clearance}\nsamples = 200"));
        let online = run(
            &mut planner,
            &task,
            settings(clearance, Prediction::ConstantVelocity),
            Pace::AsFastAsPossible,
            |_, _| {},
        )
        .unwrap();
        let s = &online.summary;
        assert!(s.min_clearance_m >= clearance - 1e-6, "{speed} m/s: {s:?}");
        assert!(s.final_error_m < 1e-9, "{speed} m/s: {s:?}");
        assert_eq!(s.failed + s.rejected, 0, "{speed} m/s: {s:?}");
    }
}

/// A ball written 0.15 m below the reach that heads away along −y, then turns at 0.6 s and
/// crosses the reach at 1 s, where the straight reach is then: a constant-velocity
/// prediction made at the start sends it away for good.
fn turning() -> ObstacleMotion {
    ObstacleMotion::Path(vec![
        MotionKnot { time: 0.0, offset: [0.0; 3] },
        MotionKnot { time: 0.6, offset: [0.0, -0.18, 0.0] },
        MotionKnot { time: 2.0, offset: [0.0, 0.975, 0.0] },
    ])
}

#[test]
fn replanning_clears_a_ball_that_turns_where_planning_once_does_not() {
    let clearance = 0.05;
    let task = crossing(turning(), 0.15);
    let params = format!("clearance = {clearance}\nsamples = 300");
    let online_settings = settings(clearance, Prediction::ConstantVelocity);
    let online = run(&mut fpc(&params), &task, online_settings, Pace::AsFastAsPossible, |_, _| {}).unwrap();
    assert!(online.summary.min_clearance_m >= 0.0, "online: {:?}", online.summary);
    // Planning once = no cycle after the first: a final hold as long as the motion.
    let once_settings = OnlineSettings { final_hold_s: task.duration, ..online_settings };
    let once = run(&mut fpc(&params), &task, once_settings, Pace::AsFastAsPossible, |_, _| {}).unwrap();
    assert_eq!(once.summary.replanned, 1, "{:?}", once.summary);
    assert!(
        once.summary.min_clearance_m < 0.0,
        "planning once must meet the turning ball: {:?}",
        once.summary
    );
    assert!(online.summary.min_clearance_m >= clearance - 1e-6, "online: {:?}", online.summary);
}

/// The real fPC plugin, failing every second plan (not the first).
struct Flaky {
    inner: PluginPlanner,
    calls: usize,
}

impl Planner for Flaky {
    fn describe(&self) -> PlannerInfo {
        self.inner.describe()
    }
    fn plan(&mut self, request: &PlanRequest, out: &mut dyn SampleBuffer) -> Result<PlanReport, PlanError> {
        self.inner.plan(request, out)
    }
    fn offers_pieces(&self) -> bool {
        self.inner.offers_pieces()
    }
    fn plan_pieces(
        &mut self,
        request: &PlanRequest,
        out: &mut dyn PieceBuffer,
    ) -> Result<PlanReport, PlanError> {
        self.calls += 1;
        if self.calls.is_multiple_of(2) {
            return Err(PlanError::NoSolution("deliberately".into()));
        }
        self.inner.plan_pieces(request, out)
    }
}

#[test]
fn a_failed_replan_keeps_the_last_valid_plan() {
    let clearance = 0.05;
    // Predicted at constant velocity, a ball that turns keeps invalidating the plan in force.
    let task = crossing(turning(), 0.15);
    let mut flaky = Flaky { inner: fpc(&format!("clearance = {clearance}\nsamples = 300")), calls: 0 };
    let online = run(
        &mut flaky,
        &task,
        settings(clearance, Prediction::ConstantVelocity),
        Pace::AsFastAsPossible,
        |_, _| {},
    )
    .unwrap();
    let s = &online.summary;
    assert!(s.failed > 0 && s.replanned > 1, "{s:?}");
    assert!(
        online.cycles.iter().any(|c| matches!(&c.outcome, CycleOutcome::Failed(PlanError::NoSolution(_))))
    );
    assert!(s.final_error_m < 1e-9, "{s:?}");
}

#[test]
fn a_planner_that_cannot_start_moving_is_refused() {
    let mut dmp =
        PlannerLibrary::open(&artifacts().plugin("dmp")).unwrap().configure("", ".".as_ref()).unwrap();
    let task = crossing(ObstacleMotion::Velocity([0.0, 0.6, 0.0]), -0.3);
    let error = run(&mut dmp, &task, settings(0.05, Prediction::Exact), Pace::AsFastAsPossible, |_, _| {})
        .unwrap_err();
    assert!(matches!(&error, OnlineError::Planner(m) if m.contains("moving_start")), "{error}");
    let bad = OnlineSettings { rate_hz: f64::NAN, ..settings(0.05, Prediction::Exact) };
    let error = run(&mut fpc(""), &task, bad, Pace::AsFastAsPossible, |_, _| {}).unwrap_err();
    assert!(matches!(&error, OnlineError::Settings("rate_hz", _)), "{error}");
}

#[test]
fn switching_every_cycle_to_a_plan_that_is_its_own_continuation_changes_nothing() {
    // The C example plans minimum-jerk quintics: the rest of a quintic is the quintic of the
    // rest of the motion, so replanning and switching every cycle executes the first plan.
    let library = std::path::Path::new(env!("HUMOTION_C_PLANNER"));
    let mut quintic = PlannerLibrary::open(library).unwrap().configure("", ".".as_ref()).unwrap();
    let mut task = PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 200.0);
    task.start.velocity[..3].copy_from_slice(&[0.1, 0.0, -0.05]);
    let every = OnlineSettings { adoption: Adoption::EveryCycle, ..settings(0.0, Prediction::Exact) };
    let online = run(&mut quintic, &task, every, Pace::AsFastAsPossible, |_, _| {}).unwrap();
    assert_eq!(online.summary.replanned + online.summary.held, online.summary.cycles, "{:?}", online.summary);
    let mut once = Vec::new();
    quintic.plan(&task, &mut once).unwrap();
    assert_eq!(once.len(), online.executed.len());
    let worst = once
        .iter()
        .zip(&online.executed)
        .flat_map(|(a, b)| (0..3).map(move |d| (a.position[d] - b.position[d]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "the stitched quintics drift {worst} m from the single plan");
}

mod two_processes {
    use std::time::Duration;

    use humotion_tests::{Watched, artifacts, scratch_dir, workspace_root};

    const LIMIT: Duration = Duration::from_secs(60);

    fn service(test: &str) -> String {
        format!("humotion/tests/{}/{test}", std::process::id())
    }

    /// `humotion replan SCENE --obstacles SERVICE` (and `extra`), once it waits for states.
    fn replanner(service: &str, extra: &[&str]) -> Watched {
        let scene = workspace_root().join("scenarios/online/turning_ball.toml");
        let mut command = artifacts().command();
        command.arg("replan").arg(scene).args(["--obstacles", service, "--timeout", "30"]).args(extra);
        let mut child = Watched::spawn(&mut command, "replanner");
        child.wait_for("waiting for obstacle states", LIMIT);
        child
    }

    fn player(service: &str) -> Watched {
        let scene = workspace_root().join("scenarios/online/turning_ball.toml");
        let mut command = artifacts().command();
        command.arg("obstacles").arg(scene).args(["--publish", service, "--rate-hz", "500"]);
        Watched::spawn(&mut command, "obstacle player")
    }

    #[test]
    fn obstacles_arriving_over_iceoryx2_are_cleared_in_real_time() {
        let service = service("turning-ball");
        let dir = scratch_dir("online-two-processes");
        let out = dir.join("executed.csv");
        let replan = replanner(&service, &["--out", out.to_str().unwrap(), "--rate-hz", "500"]);
        let (ok, played) = player(&service).finish(LIMIT);
        assert!(ok, "{played}");
        let (ok, text) = replan.finish(LIMIT);
        assert!(ok, "{text}");
        assert!(text.contains("status:        ok"), "{text}");
        assert!(text.contains(&format!("from `{service}`")), "{text}");
        // The ball turned onto the reach: the plan was replaced at least once.
        let replanned: usize = text
            .lines()
            .find_map(|l| l.strip_prefix("cycles:"))
            .and_then(|l| l.split(": ").nth(1))
            .and_then(|l| l.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no cycle count in {text}"));
        assert!(replanned >= 2, "{text}");
        let rows = std::fs::read_to_string(&out).unwrap().lines().count();
        assert_eq!(rows, 1 + 1001, "2 s at 500 Hz and the header");
    }

    #[test]
    fn every_adopted_plan_is_published_from_its_start_time() {
        let service = service("published-plans");
        let dir = scratch_dir("online-published");
        let last = dir.join("last.csv");
        let mut command = artifacts().command();
        command.args([
            "listen",
            &service,
            "--count",
            "2",
            "--timeout",
            "30",
            "--out",
            last.to_str().unwrap(),
        ]);
        let mut listener = Watched::spawn(&mut command, "listener");
        listener.wait_for("listening on", LIMIT);
        let scene = workspace_root().join("scenarios/online/turning_ball.toml");
        let mut command = artifacts().command();
        command.arg("replan").arg(scene).args(["--publish", &service, "--rate-hz", "500"]);
        let (ok, text) = Watched::spawn(&mut command, "replanner").finish(LIMIT);
        assert!(ok, "{text}");
        assert!(text.contains(&format!("published:     2 plans on `{service}`")), "{text}");
        let (ok, heard) = listener.finish(LIMIT);
        assert!(ok, "{heard}");
        // The second plan starts where the first was replaced, and ends with the motion.
        let csv = std::fs::read_to_string(&last).unwrap();
        let times: Vec<f64> =
            csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
        let (first, end) = (times[0], *times.last().unwrap());
        assert!(first > 0.1 && first < 1.0, "the replacement starts at {first} s\n{heard}");
        assert!((end - 2.0).abs() < 1e-9, "{end}");
        assert_eq!(times.len(), ((2.0 - first) * 500.0).round() as usize + 1);
    }

    #[test]
    fn a_tracker_that_dies_ends_the_run_with_the_service_named() {
        let service = service("dead-tracker");
        let replan = replanner(&service, &["--stale-after", "0.1"]);
        let mut tracker = player(&service);
        // Killed (SIGKILL) once it has published: no state arrives after that.
        tracker.wait_for("publishing", LIMIT);
        tracker.kill();
        let (code, text) = replan.finish_code(LIMIT);
        assert_eq!(code, Some(3), "{text}");
        assert!(text.contains(&format!("no state from `{service}`")) && text.contains("stopped"), "{text}");
    }
}

#[test]
fn the_benchmark_runs_from_one_command_and_writes_its_tables() {
    let dir = humotion_tests::scratch_dir("bench-online");
    let out = dir.join("bench");
    let (output, stdout, stderr) = humotion_tests::run(artifacts().command().args([
        "bench-online",
        "--scenes",
        "3",
        "--classes",
        "sweep,crossing",
        "--rate-hz",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(output.status.success(), "{stdout}{stderr}");
    let csv = std::fs::read_to_string(out.join("scenes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 3 * 4, "{csv}");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert_eq!(summary, stdout.trim_end().to_owned() + "\n");
    for method in ["fPC online", "fPC once", "fPC once, exact motions", "DMP online"] {
        assert_eq!(summary.matches(&format!("| {method} |")).count(), 2, "{summary}");
    }
    // Every fPC online row: planned, and no collision (the target, on these scenes).
    for row in csv.lines().filter(|l| l.contains(",fpc-online,")) {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!((fields[3], fields[4]), ("1", "0"), "{row}");
    }
    let (output, _, stderr) = humotion_tests::run(artifacts().command().args([
        "bench-online",
        "--classes",
        "spiral",
        "--out",
        "x",
    ]));
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr.contains("unknown class `spiral`"), "{stderr}");
}

#[test]
fn bad_motions_are_refused_naming_file_line_and_field() {
    let dir = humotion_tests::scratch_dir("online-bad-motions");
    let base =
        std::fs::read_to_string(humotion_tests::workspace_root().join("scenarios/online/turning_ball.toml"))
            .unwrap();
    // The knot at 2 s: its own line in the file.
    let knot_line = base.lines().position(|l| l.contains("{ time = 2.0,")).unwrap() + 1;
    let still = base.split("path = [").next().unwrap().to_owned();
    let cases: Vec<(&str, String, &str, Vec<String>)> = vec![
        (
            "knot times out of order",
            base.replace("{ time = 0.6, offset", "{ time = 2.5, offset"),
            "plan",
            vec![
                format!("bad.toml:{knot_line}: obstacles[0].path[2].time"),
                "after the previous knot".into(),
            ],
        ),
        (
            "a velocity of two numbers",
            still.clone() + "velocity = [0.1, 0.2]\n",
            "plan",
            vec!["obstacles[0].velocity: expected 3 numbers".into()],
        ),
        (
            "a NaN velocity",
            still.clone() + "velocity = [0.0, nan, 0.0]\n",
            "plan",
            vec!["obstacles[0].velocity[1]: NaN is not accepted".into()],
        ),
        (
            "a velocity and a path",
            base.replace("path = [", "velocity = [0.1, 0.0, 0.0]\npath = ["),
            "plan",
            vec!["obstacles[0].path: an obstacle moves either at a `velocity` or along a `path`".into()],
        ),
        (
            "a knot with a center and an offset",
            base.replace(
                "{ time = 0.6, offset = [0.0, -0.18, 0.0] }",
                "{ time = 0.6, offset = [0.0, -0.18, 0.0], center = [0, 0, 0] }",
            ),
            "plan",
            vec!["obstacles[0].path[1]: a path knot gives its `time` and either `center`".into()],
        ),
        (
            "a planner that does not claim moving obstacles",
            // The C example takes no parameters: its [planner] alone, then the task.
            format!("[planner]\nplugin = {:?}\n\n", env!("HUMOTION_C_PLANNER"))
                + &base[base.find("[task]").unwrap()..],
            "plan",
            vec!["does not take obstacles into account".into()],
        ),
        (
            "streaming a planner that is not replanned",
            base.replace("plugin = \"fpc\"", "plugin = \"dmp\""),
            "replan --cycles c.csv",
            vec!["--cycles: planner `dmp` is not replanned (it does not accept a moving start)".into()],
        ),
    ];
    for (what, text, command, expected) in cases {
        let file = dir.join("bad.toml");
        std::fs::write(&file, &text).unwrap();
        let mut words = command.split(' ');
        let mut run = artifacts().command();
        run.arg(words.next().unwrap()).arg(&file).args(words);
        let (output, stdout, stderr) = humotion_tests::run(&mut run);
        assert_eq!(output.status.code(), Some(2), "{what}: {stdout}{stderr}");
        for fragment in expected {
            assert!(stderr.contains(&fragment), "{what}: `{fragment}` not in {stderr}");
        }
    }
}

#[test]
fn the_dmp_reacts_online_through_its_coupling() {
    // The turning ball with the DMP: one rollout whose coupling sees the ball where it is.
    let dir = humotion_tests::scratch_dir("online-dmp");
    let base =
        std::fs::read_to_string(humotion_tests::workspace_root().join("scenarios/online/turning_ball.toml"))
            .unwrap();
    let file = dir.join("dmp.toml");
    std::fs::write(&file, base.replace("plugin = \"fpc\"", "plugin = \"dmp\"")).unwrap();
    let out = dir.join("dmp.csv");
    let (output, stdout, stderr) =
        humotion_tests::run(artifacts().command().arg("replan").arg(&file).arg("--out").arg(&out));
    assert!(stdout.contains("mode:          reacting, not replanned"), "{stdout}{stderr}");
    // Whatever it did is measured where the ball was: ok and exit 0 only when it kept clear.
    let clearance: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("min clearance: "))
        .and_then(|l| l.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert_eq!(output.status.success(), clearance >= 0.05, "{stdout}{stderr}");
    assert_eq!(stdout.contains("status:        ok"), clearance >= 0.05, "{stdout}");
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 1 + 2001);
}
