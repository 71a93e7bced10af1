//! Trajectory streaming between real `humotion` processes over real iceoryx2 shared memory:
//! `plan --publish` in one process, `listen` in others. Every step waits for what the other
//! process says (subscribed, published, received), never for a fixed time.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Duration;

use humotion_tests::{Watched, artifacts, run, scratch_dir, workspace_root};

/// Long enough for any step on a loaded CI machine; the tests never wait it out on success.
const LIMIT: Duration = Duration::from_secs(30);

/// A service name no other test run uses (process id and test name).
fn service(test: &str) -> String {
    format!("humotion/tests/{}/{test}", std::process::id())
}

/// A `listen` process, returned once it says it is subscribed.
fn listen(service: &str, args: &[&str]) -> Watched {
    let mut command = artifacts().command();
    command.args(["listen", service]).args(args);
    let mut child = Watched::spawn(&mut command, "listener");
    child.wait_for("listening on", LIMIT);
    child
}

/// A listener that writes its trajectories to `out` and stops after `count`.
fn listener(service: &str, out: &std::path::Path, count: u64) -> Watched {
    let out = out.to_str().unwrap();
    listen(service, &["--count", &count.to_string(), "--timeout", "20", "--out", out])
}

/// `plan scenarios/demo.toml --publish SERVICE --serve SERVE`, returned once it has published.
fn publish_plan(service: &str, serve: &str) -> Watched {
    let mut command = artifacts().command();
    command.arg("plan").arg(workspace_root().join("scenarios/demo.toml")).args([
        "--publish",
        service,
        "--serve",
        serve,
    ]);
    let mut child = Watched::spawn(&mut command, "publisher");
    child.wait_for("serving for", LIMIT);
    child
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
    let mut command = artifacts().command();
    command.arg("plan").arg(&demo).args(["--publish", &service, "--serve", "10", "--out"]).arg(&planned);
    let mut publisher = Watched::spawn(&mut command, "publisher");
    // The late listener joins after the trajectory was published, while it is served.
    publisher.wait_for("serving for", LIMIT);
    let late_path = dir.join("late.csv");
    let late = listener(&service, &late_path, 1);
    for (child, path) in early.into_iter().chain([(late, late_path)]) {
        let (ok, text) = child.finish(LIMIT);
        assert!(ok, "{}: {text}", path.display());
        assert!(text.contains("sequence 1: 501 samples of 3 DoFs from fpc"), "{text}");
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&planned).unwrap(), "{}", path.display());
    }
    // It serves for 10 s so that a slow late listener still joins in time; not waited out.
    publisher.kill();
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
    let listener = listen(&service, &["--count", "6", "--timeout", "20"]);
    let (output, _, stderr) =
        run(artifacts().command().arg("batch").arg(&scenes).arg("--out").arg(dir.join("out")));
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("published 6 trajectories"), "{stderr}");
    let (ok, text) = listener.finish(LIMIT);
    assert!(ok, "{text}");
    for k in 1..=6 {
        assert!(text.contains(&format!("sequence {k}: 501 samples")), "{k}: {text}");
    }
    assert!(!text.contains("missed"), "{text}");
    // The same batch as cubic pieces, by `[transport] message`.
    let text = std::fs::read_to_string(&scenes).unwrap();
    let pieces_service = format!("{service}/pieces");
    std::fs::write(
        &scenes,
        text.replace(
            &format!("service = \"{service}\""),
            &format!("service = \"{pieces_service}\"\nmessage = \"pieces\""),
        ),
    )
    .unwrap();
    let listener = listen(&pieces_service, &["--wire", "pieces", "--count", "6", "--timeout", "20"]);
    let (output, _, stderr) =
        run(artifacts().command().arg("batch").arg(&scenes).arg("--out").arg(dir.join("out_pieces")));
    assert!(output.status.success(), "{stderr}");
    let (ok, text) = listener.finish(LIMIT);
    assert!(ok, "{text}");
    for k in 1..=6 {
        assert!(text.contains(&format!("sequence {k}: ")) && !text.contains("samples of"), "{k}: {text}");
    }
    assert_eq!(text.matches("cubic pieces of 3 DoFs").count(), 6, "{text}");
    // Pieces or samples, the batch's files are the same trajectories.
    let trajectories = |d: &str| std::fs::read_to_string(dir.join(d).join("trajectories.csv")).unwrap();
    assert_eq!(trajectories("out"), trajectories("out_pieces"));
}

#[test]
fn a_killed_listener_leaves_nothing_that_stops_the_next_one() {
    let dir = scratch_dir("streaming-killed-listener");
    let service = service("killed-listener");
    // Several listeners die without closing their ports (SIGKILL) ...
    // (each subscribed: `listener` returns once it says so).
    for _ in 0..3 {
        listener(&service, &dir.join("doomed.csv"), 1).kill();
    }
    // ... and a restarted listener and a publisher work on the same service.
    let received = dir.join("received.csv");
    let restarted = listener(&service, &received, 1);
    let publisher = publish_plan(&service, "2");
    let (ok, text) = restarted.finish(LIMIT);
    assert!(ok, "{text}");
    assert!(text.contains("sequence 1: 501 samples"), "{text}");
    let (ok, text) = publisher.finish(LIMIT);
    assert!(ok, "{text}");
}

#[test]
fn a_listener_keeps_working_across_a_publisher_restart_and_a_killed_publisher() {
    let service = service("publisher-restart");
    let mut listener = listen(&service, &["--count", "3", "--timeout", "20"]);
    // A publisher that exits normally, one killed while it serves, and a third; each one's
    // trajectory is received before the next starts.
    let mut heard = Vec::new();
    let (ok, text) = publish_plan(&service, "0.3").finish(LIMIT);
    assert!(ok, "{text}");
    heard.push(listener.wait_for("sequence 1: 501 samples", LIMIT));
    let killed = publish_plan(&service, "30");
    heard.push(listener.wait_for("sequence 1: 501 samples", LIMIT));
    killed.kill();
    let third = publish_plan(&service, "0.5");
    heard.push(listener.wait_for("sequence 1: 501 samples", LIMIT));
    let (ok, text) = third.finish(LIMIT);
    assert!(ok, "{text}");
    let (ok, text) = listener.finish(LIMIT);
    assert!(ok, "{text}");
    assert!(!heard[0].contains("(a publisher not heard from before)"), "{heard:?}");
    assert!(heard[1..].iter().all(|l| l.contains("(a publisher not heard from before)")), "{heard:?}");
}

#[test]
fn the_readmes_robot_side_example_receives_a_published_plan() {
    let service = service("robot-side");
    let mut command = std::process::Command::new(artifacts().robot_side_example());
    command.args([service.as_str(), "1"]);
    let mut robot = Watched::spawn(&mut command, "robot side");
    robot.wait_for("subscribed to", LIMIT);
    let publisher = publish_plan(&service, "2");
    let (ok, text) = robot.finish(LIMIT);
    assert!(ok, "{text}");
    // The demo ends at its goal, [0.30, -0.50, -0.30].
    assert!(
        text.contains("trajectory 1 from fpc: 501 samples at 100 Hz, ends at [0.3000, -0.5000, -0.3000] m"),
        "{text}"
    );
    let (ok, text) = publisher.finish(LIMIT);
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
    let mut first = listen(&service, &["--count", "100", "--timeout", "30"]);
    let mut command = artifacts().command();
    command.arg("batch").arg(&scenes).arg("--out").arg(dir.join("out")).args([
        "--publish",
        &service,
        "--serve",
        "10",
    ]);
    let mut batch = Watched::spawn(&mut command, "batch");
    // Killed once it has heard the stream begin.
    first.wait_for("sequence 1:", LIMIT);
    first.kill();
    // Its replacement, started once the batch has published all and while it serves, gets
    // the latest trajectory.
    batch.wait_for("published 4 trajectories", LIMIT);
    let (ok, text) = listener(&service, &dir.join("latest.csv"), 1).finish(LIMIT);
    assert!(ok, "{text}");
    assert!(text.contains("sequence 4: 501 samples"), "{text}");
    batch.kill();
}

/// The second message type end to end: `plan --publish --wire pieces` sends the fPC plan's
/// cubic pieces (a batch's `[transport] message = "pieces"` is tested above); a listener that
/// expects them (and a late one, which finds out what the service carries) writes the same
/// CSV bytes from the pieces as `plan --out` writes, and `--form samples` with pieces on the
/// wire, or the DMP (which has no pieces), is refused before planning.
#[test]
fn cubic_pieces_on_the_wire_give_the_same_files_as_the_plan() {
    let dir = scratch_dir("streaming-pieces");
    let service = service("pieces");
    let demo = workspace_root().join("scenarios/demo.toml");
    let early_path = dir.join("early.csv");
    let out = early_path.to_str().unwrap();
    let early = listen(&service, &["--wire", "pieces", "--count", "1", "--timeout", "20", "--out", out]);
    let planned = dir.join("planned.csv");
    let mut command = artifacts().command();
    command
        .arg("plan")
        .arg(&demo)
        .args(["--publish", &service, "--wire", "pieces", "--serve", "10", "--out"])
        .arg(&planned);
    let mut publisher = Watched::spawn(&mut command, "publisher");
    publisher.wait_for("cubic pieces on", LIMIT);
    // Joins late, without --wire: the existing service says it carries pieces.
    let late_path = dir.join("late.csv");
    let late = listener(&service, &late_path, 1);
    for (child, path) in [(early, early_path), (late, late_path)] {
        let (ok, text) = child.finish(LIMIT);
        assert!(ok, "{}: {text}", path.display());
        assert!(
            text.contains("(cubic pieces)") && text.contains("cubic pieces of 3 DoFs over 0 to 5 s from fpc"),
            "{text}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&planned).unwrap(), "{}", path.display());
    }
    publisher.kill();
    let refused = |extra: &[&str], config: &std::path::Path, expected: &str| {
        let (output, _, stderr) = run(artifacts()
            .command()
            .arg("plan")
            .arg(config)
            .args(["--publish", &format!("{service}/refused"), "--wire", "pieces"])
            .args(extra));
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(expected), "{stderr}");
    };
    refused(&["--form", "samples"], &demo, "not with --form samples");
    let dmp = dir.join("dmp.toml");
    std::fs::write(
        &dmp,
        std::fs::read_to_string(&demo).unwrap().replace("plugin = \"fpc\"", "plugin = \"dmp\""),
    )
    .unwrap();
    refused(&[], &dmp, "the planner `dmp`");
}
