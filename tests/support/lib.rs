//! Shared helpers of the end-to-end tests: building and finding the real artifacts (the
//! `humotion` binary, the plugin `cdylib`s), the published basis, scratch directories.

// Test support: failing loudly, with a message, is its job.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// Packages whose artifacts the tests run: the CLI, the fPC plugin and the test plugins.
const PACKAGES: &[&str] = &[
    "humotion",
    "humotion-fpc",
    "humotion-dmp",
    "humotion-computed-torque",
    "humotion-test-misbehaving",
    "humotion-test-wrong-abi",
    "humotion-test-no-entry",
    "humotion-test-old-style",
];

/// Where the build put the binaries and libraries of the profile these tests run under.
#[derive(Debug)]
pub struct Artifacts {
    /// `target/<profile>`.
    pub dir: PathBuf,
}

impl Artifacts {
    /// The `humotion` executable.
    pub fn humotion(&self) -> PathBuf {
        self.dir.join(format!("humotion{}", std::env::consts::EXE_SUFFIX))
    }

    /// The library of plugin `name` (e.g. `fpc` → `libhumotion_fpc.so`).
    pub fn plugin(&self, name: &str) -> PathBuf {
        self.dir.join(humotion_host::plugin::library_file_name(name))
    }

    /// The robot-side example of `humotion-transport`.
    pub fn robot_side_example(&self) -> PathBuf {
        self.dir.join("examples").join(format!("robot_side{}", std::env::consts::EXE_SUFFIX))
    }

    /// A `humotion` command with a clean plugin path.
    pub fn command(&self) -> Command {
        let mut command = Command::new(self.humotion());
        command.env_remove(humotion_host::plugin::PLUGIN_PATH_VARIABLE);
        command
    }
}

/// Builds (once per test process) the binary and plugin libraries for the profile the tests
/// were built with. `cargo test` builds libraries as `rlib`s for tests only, so the `cdylib`s
/// and the binary are built here with a nested `cargo build` (cargo releases its lock while
/// tests run).
pub fn artifacts() -> &'static Artifacts {
    static ARTIFACTS: OnceLock<Artifacts> = OnceLock::new();
    ARTIFACTS.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // target/<profile>/deps/<test> → target/<profile>
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("test executable under target/<profile>/deps")
            .to_path_buf();
        let target = dir.parent().expect("target directory").to_path_buf();
        let profile = dir.file_name().and_then(|p| p.to_str()).unwrap_or("debug").to_owned();
        let mut command = Command::new(env!("CARGO"));
        command.arg("build").arg("--quiet").arg("--target-dir").arg(&target);
        match profile.as_str() {
            "debug" => {}
            "release" => {
                command.arg("--release");
            }
            other => {
                command.args(["--profile", other]);
            }
        }
        for package in PACKAGES {
            command.args(["-p", package]);
        }
        command.current_dir(workspace_root());
        // Straight to the terminal (the test harness captures `eprintln!`): the first test of
        // each binary waits for this build, which can take minutes on a clean checkout.
        tell(&format!(
            "humotion-tests: building the CLI, the plugins and the robot-side example ({profile} profile) for the end-to-end tests"
        ));
        let output = command.output().expect("run cargo build");
        assert!(
            output.status.success(),
            "building the test artifacts failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        // The README's robot-side example, run by the streaming tests.
        let mut example = Command::new(env!("CARGO"));
        example.args(["build", "--quiet", "-p", "humotion-transport", "--example", "robot_side"]);
        example.arg("--target-dir").arg(&target).current_dir(workspace_root());
        match profile.as_str() {
            "debug" => {}
            "release" => {
                example.arg("--release");
            }
            other => {
                example.args(["--profile", other]);
            }
        }
        let output = example.output().expect("run cargo build");
        assert!(
            output.status.success(),
            "building the robot-side example failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        Artifacts { dir }
    })
}

/// The repository root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is inside the workspace").to_path_buf()
}

/// The published human basis at `../shared/data/fPC_dataset.mat`, if present. When it is
/// missing, a CI run (`CI=true`) fails; a local run skips with a message.
pub fn published_basis() -> Option<PathBuf> {
    let path = workspace_root().join("../shared/data/fPC_dataset.mat");
    if path.is_file() {
        return Some(path);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{} is missing: CI needs the published basis (see ../shared/data/README.md)", path.display());
    }
    tell(&format!("SKIPPED: {} is missing; the checks on the published basis did not run", path.display()));
    None
}

/// Writes a line to the test run's stderr past the harness's capture, so that it is seen
/// without `--nocapture` (skips, long builds).
pub fn tell(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// A fresh scratch directory under the target directory, named after the test.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = artifacts().dir.join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch directory");
    dir
}

/// Runs `command`, returning its output with stdout and stderr as text.
pub fn run(command: &mut Command) -> (Output, String, String) {
    let output = command.output().expect("run humotion");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    (output, stdout, stderr)
}

/// Euclidean norm of the first three entries.
pub fn norm3(v: &[f64]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Waits until `child` (spawned with piped stderr) writes a stderr line containing
/// `marker` — how the long-running commands say they are subscribed; on a loaded machine a
/// fixed sleep is not enough. Every other line is echoed to the test's stderr as
/// `label: line` and sent on the returned channel, for tests that assert on messages.
pub fn await_stderr_line(
    child: &mut std::process::Child,
    marker: &'static str,
    label: &'static str,
) -> std::sync::mpsc::Receiver<String> {
    use std::io::{BufRead, BufReader};
    let stderr = child.stderr.take().expect("piped stderr");
    let (ready, signal) = std::sync::mpsc::channel();
    let (lines_out, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains(marker) {
                let _ = ready.send(());
            } else {
                eprintln!("{label}: {line}");
                let _ = lines_out.send(line);
            }
        }
    });
    signal
        .recv_timeout(std::time::Duration::from_secs(30))
        .unwrap_or_else(|_| panic!("{label} did not print `{marker}` within 30 s"));
    lines
}
