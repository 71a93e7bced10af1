//! Streaming processes, including killed ones, leave no shared memory behind once the
//! survivors have cleaned up after the dead.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Duration;

use humotion_tests::{Watched, artifacts, run, workspace_root};

/// iceoryx2's files in the POSIX shared-memory filesystem.
fn shared_memory_files() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|entries| {
            entries.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
        })
        .unwrap_or_default();
    names.retain(|n| n.starts_with("iox2_"));
    names.sort();
    names
}

#[test]
fn killed_publishers_and_listeners_leave_no_shared_memory_behind() {
    let service = format!("humotion/tests/{}/cleanup", std::process::id());
    // Opening any service removes dead nodes' leftovers (earlier tests kill processes too):
    // count after one such open.
    let _ = run(artifacts().command().args(["listen", &service, "--count", "1", "--timeout", "0.1"]));
    let before = shared_memory_files();
    let demo = workspace_root().join("scenarios/demo.toml");
    let limit = Duration::from_secs(30);
    let mut listener = Watched::spawn(
        artifacts().command().args(["listen", &service, "--count", "10", "--timeout", "30"]),
        "listener",
    );
    listener.wait_for("listening on", limit);
    let mut publisher = Watched::spawn(
        artifacts().command().arg("plan").arg(&demo).args(["--publish", &service, "--serve", "30"]),
        "publisher",
    );
    // Both ends are in use: published, and received.
    publisher.wait_for("serving for", limit);
    listener.wait_for("sequence 1:", limit);
    let during = shared_memory_files();
    assert!(during.len() > before.len(), "the service has segments while it runs: {during:?}");
    publisher.kill();
    listener.kill();
    // The next process to use the service removes what the dead left, and its own on exit.
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&demo).args(["--publish", &service, "--serve", "0"]));
    assert!(output.status.success(), "{stderr}");
    let after = shared_memory_files();
    assert_eq!(after, before, "shared memory left behind");
}
