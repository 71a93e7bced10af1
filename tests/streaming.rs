//! Trajectory streaming between real `humotion` processes over real iceoryx2 shared memory:
//! `plan --publish` in one process, `listen` in others.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use humotion_tests::{artifacts, await_stderr_line, run, scratch_dir, workspace_root};

/// A service name no other test run uses (process id and test name).
fn service(test: &str) -> String {
    format!("humotion/tests/{}/{test}", std::process::id())
}

fn listener(service: &str, out: &std::path::Path, count: u64) -> Child {
    let child = artifacts()
        .command()
        .args(["listen", service, "--count", &count.to_string(), "--timeout", "20", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start listener");
    subscribed(child)
}

/// Waits until a `listen` process says it is subscribed.
fn subscribed(mut child: Child) -> Child {
    await_stderr_line(&mut child, "listening on", "listener");
    child
}

/// Waits for `child`, killing it after `limit`, and returns its stdout and stderr.
fn finish(mut child: Child, limit: Duration) -> (bool, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let output = child.wait_with_output().unwrap();
            let text = format!(
                "{}{}",
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
            return (status.success(), text);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            return (false, "killed after the time limit".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn plan_out_and_listen_out_write_identical_files_for_several_listeners_and_a_late_one() {
    let dir = scratch_dir("streaming-identical");
    let service = service("identical");
    let demo = workspace_root().join("scenarios/demo.toml");
    let early: Vec<_> = (0..2)
        .map(|k| dir.join(format!("early{k}.csv")))
        .map(|path| (listener(&service, &path, 1), path))
        .collect();
    // Both are subscribed (`listener` waits for it) before the plan is published.
    let planned = dir.join("planned.csv");
    let publisher = artifacts()
        .command()
        .args(["plan"])
        .arg(&demo)
        .args(["--publish", &service, "--serve", "3", "--out"])
        .arg(&planned)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let late_path = dir.join("late.csv");
    let late = listener(&service, &late_path, 1);
    for (child, path) in early.into_iter().chain([(late, late_path)]) {
        let (ok, text) = finish(child, Duration::from_secs(20));
        assert!(ok, "{}: {text}", path.display());
        assert!(text.contains("sequence 1: 501 samples of 3 DoFs from fpc"), "{text}");
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&planned).unwrap(), "{}", path.display());
    }
    let (ok, text) = finish(publisher, Duration::from_secs(20));
    assert!(ok, "{text}");
}

#[test]
fn a_listener_with_nothing_to_hear_times_out_with_the_service_named() {
    let service = service("silent");
    let (output, _, stderr) =
        run(artifacts().command().args(["listen", &service, "--count", "1", "--timeout", "0.2"]));
    assert!(!output.status.success());
    assert!(stderr.contains(&service) && stderr.contains("nothing arrived"), "{stderr}");
}

#[test]
fn a_bad_service_name_fails_before_planning() {
    let demo = workspace_root().join("scenarios/demo.toml");
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&demo).args(["--publish", "", "--serve", "0"]));
    assert!(!output.status.success());
    assert!(stderr.contains("not a valid service name"), "{stderr}");
}

fn spawn_plan(service: &str, serve: &str) -> Child {
    artifacts()
        .command()
        .arg("plan")
        .arg(workspace_root().join("scenarios/demo.toml"))
        .args(["--publish", service, "--serve", serve])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_batch_named_by_its_transport_section_streams_every_trajectory_in_order() {
    let dir = scratch_dir("streaming-batch");
    let service = service("batch");
    let scenes = dir.join("scenes.toml");
    let (output, _, stderr) = run(artifacts()
        .command()
        .args(["scenes", "--class", "2", "--count", "6", "--seed", "4", "--samples", "100", "--out"])
        .arg(&scenes));
    assert!(output.status.success(), "{stderr}");
    let text = std::fs::read_to_string(&scenes).unwrap();
    std::fs::write(&scenes, format!("[transport]\nservice = \"{service}\"\nserve = 2\n\n{text}")).unwrap();
    let listener = subscribed(
        artifacts()
            .command()
            .args(["listen", &service, "--count", "6", "--timeout", "20"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let (output, _, stderr) =
        run(artifacts().command().arg("batch").arg(&scenes).arg("--out").arg(dir.join("out")));
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("published 6 trajectories"), "{stderr}");
    let (ok, text) = finish(listener, Duration::from_secs(20));
    assert!(ok, "{text}");
    for k in 1..=6 {
        assert!(text.contains(&format!("sequence {k}: 501 samples")), "{k}: {text}");
    }
    assert!(!text.contains("missed"), "{text}");
}

#[test]
fn a_killed_listener_leaves_nothing_that_stops_the_next_one() {
    let dir = scratch_dir("streaming-killed-listener");
    let service = service("killed-listener");
    // Several listeners die without closing their ports (SIGKILL) ...
    for _ in 0..3 {
        let mut doomed = listener(&service, &dir.join("doomed.csv"), 1);
        std::thread::sleep(Duration::from_millis(200));
        doomed.kill().unwrap();
        doomed.wait().unwrap();
    }
    // ... and a restarted listener and a publisher work on the same service.
    let received = dir.join("received.csv");
    let restarted = listener(&service, &received, 1);
    let publisher = spawn_plan(&service, "2");
    let (ok, text) = finish(restarted, Duration::from_secs(20));
    assert!(ok, "{text}");
    assert!(text.contains("sequence 1: 501 samples"), "{text}");
    let (ok, text) = finish(publisher, Duration::from_secs(20));
    assert!(ok, "{text}");
}

#[test]
fn a_listener_keeps_working_across_a_publisher_restart_and_a_killed_publisher() {
    let service = service("publisher-restart");
    let listener = subscribed(
        artifacts()
            .command()
            .args(["listen", &service, "--count", "3", "--timeout", "20"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // A publisher that exits normally, one killed while it serves, and a third.
    let (ok, text) = finish(spawn_plan(&service, "0.3"), Duration::from_secs(20));
    assert!(ok, "{text}");
    let mut killed = spawn_plan(&service, "30");
    std::thread::sleep(Duration::from_millis(1500));
    killed.kill().unwrap();
    killed.wait().unwrap();
    let (ok, text) = finish(spawn_plan(&service, "0.5"), Duration::from_secs(20));
    assert!(ok, "{text}");
    let (ok, text) = finish(listener, Duration::from_secs(20));
    assert!(ok, "{text}");
    assert_eq!(text.matches("sequence 1: 501 samples").count(), 3, "{text}");
    assert_eq!(text.matches("(publisher restarted)").count(), 2, "{text}");
}

#[test]
fn the_readmes_robot_side_example_receives_a_published_plan() {
    let service = service("robot-side");
    let robot = std::process::Command::new(artifacts().robot_side_example())
        .args([service.as_str(), "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the example");
    std::thread::sleep(Duration::from_millis(300));
    let publisher = spawn_plan(&service, "2");
    let (ok, text) = finish(robot, Duration::from_secs(20));
    assert!(ok, "{text}");
    // The demo ends at its goal, [0.30, -0.50, -0.30].
    assert!(
        text.contains("trajectory 1 from fpc: 501 samples at 100 Hz, ends at [0.3000, -0.5000, -0.3000] m"),
        "{text}"
    );
    let (ok, text) = finish(publisher, Duration::from_secs(20));
    assert!(ok, "{text}");
}

#[test]
fn a_listener_killed_mid_stream_is_replaced_by_one_that_gets_the_latest() {
    let dir = scratch_dir("streaming-mid-stream");
    let service = service("mid-stream");
    let scenes = dir.join("scenes.toml");
    let (output, _, stderr) = run(artifacts()
        .command()
        .args(["scenes", "--class", "1", "--count", "4", "--seed", "8", "--samples", "100", "--out"])
        .arg(&scenes));
    assert!(output.status.success(), "{stderr}");
    // The first listener wants more than the batch sends, so it is still running (and has
    // received some) when it is killed.
    let mut first = subscribed(
        artifacts()
            .command()
            .args(["listen", &service, "--count", "100", "--timeout", "30"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let batch = artifacts()
        .command()
        .arg("batch")
        .arg(&scenes)
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--publish", &service, "--serve", "8"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    first.kill().unwrap();
    let output = first.wait_with_output().unwrap();
    let heard = String::from_utf8_lossy(&output.stdout);
    assert!(heard.contains("sequence 1:"), "the first listener heard the stream: {heard}");
    // Its replacement, started while the batch still serves, gets the latest trajectory.
    let (ok, text) = finish(listener(&service, &dir.join("latest.csv"), 1), Duration::from_secs(20));
    assert!(ok, "{text}");
    assert!(text.contains("sequence 4: 501 samples"), "{text}");
    let (ok, text) = finish(batch, Duration::from_secs(30));
    assert!(ok, "{text}");
}
