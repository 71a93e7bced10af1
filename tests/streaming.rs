//! Trajectory streaming between real `humotion` processes over real iceoryx2 shared memory:
//! `plan --publish` in one process, `listen` in others.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use humotion_tests::{artifacts, run, scratch_dir, workspace_root};

/// A service name no other test run uses (process id and test name).
fn service(test: &str) -> String {
    format!("humotion/tests/{}/{test}", std::process::id())
}

fn listener(service: &str, out: &std::path::Path, count: u64) -> Child {
    artifacts()
        .command()
        .args(["listen", service, "--count", &count.to_string(), "--timeout", "20", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start listener")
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
    // Listeners subscribe before the plan is published (give them a moment to start).
    std::thread::sleep(Duration::from_millis(300));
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
