//! Shared helpers of the end-to-end tests: building and finding the real artifacts (the
//! `humotion` binary, the plugin `cdylib`s), the published basis, scratch directories.

// Test support: failing loudly, with a message, is its job.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

/// docs/plugins.md, whose Rust examples run here as doc tests (its other code blocks are
/// compiled or run by tests/plugins_doc.rs).
#[doc = include_str!("../../docs/plugins.md")]
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags, rustdoc::bare_urls)]
pub mod plugins_guide {}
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

/// A child process whose stdout and stderr lines arrive on one channel as it writes them,
/// so that a test waits for what the process says (subscribed, published, received) instead
/// of sleeping, and for its exit instead of polling.
#[derive(Debug)]
pub struct Watched {
    child: std::process::Child,
    lines: std::sync::mpsc::Receiver<String>,
    /// Every line received so far, for messages and the final text.
    seen: Vec<String>,
    label: String,
}

impl Watched {
    /// Spawns `command` with both streams piped.
    pub fn spawn(command: &mut Command, label: &str) -> Self {
        use std::io::{BufRead, BufReader};
        use std::process::Stdio;
        let mut child = command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn");
        let (sender, lines) = std::sync::mpsc::channel();
        let stdout = child.stdout.take().expect("piped stdout");
        let stderr = child.stderr.take().expect("piped stderr");
        let forward = |stream: Box<dyn std::io::Read + Send>, sender: std::sync::mpsc::Sender<String>| {
            std::thread::spawn(move || {
                for line in BufReader::new(stream).lines().map_while(Result::ok) {
                    if sender.send(line).is_err() {
                        break;
                    }
                }
            });
        };
        forward(Box::new(stdout), sender.clone());
        forward(Box::new(stderr), sender);
        Self { child, lines, seen: Vec::new(), label: label.to_owned() }
    }

    /// Waits until the process writes a line containing `marker` (on either stream) and
    /// returns it; panics, with everything it wrote, when `limit` passes or it exits first.
    pub fn wait_for(&mut self, marker: &str, limit: std::time::Duration) -> String {
        let deadline = std::time::Instant::now() + limit;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(marker) {
                        return line;
                    }
                }
                Err(_) => panic!(
                    "{} did not write `{marker}` within {limit:?}; it wrote:\n{}",
                    self.label,
                    self.seen.join("\n")
                ),
            }
        }
    }

    /// Kills the process (SIGKILL) and reaps it; returns what it wrote.
    pub fn kill(mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.seen.extend(self.lines.try_iter());
        self.seen.join("\n")
    }

    /// Waits for the process to close its streams and exit, at most `limit` (then it is
    /// killed); returns whether it succeeded and everything it wrote.
    pub fn finish(self, limit: std::time::Duration) -> (bool, String) {
        let (code, text) = self.finish_code(limit);
        (code == Some(0), text)
    }

    /// [`Watched::finish`] with the exit code (`None` when killed by a signal or the limit).
    pub fn finish_code(mut self, limit: std::time::Duration) -> (Option<i32>, String) {
        let deadline = std::time::Instant::now() + limit;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => self.seen.push(line),
                // Both streams closed: the process has exited (or closed them to exit).
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    let status = self.child.wait().expect("wait");
                    return (status.code(), self.seen.join("\n"));
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    self.seen.push(format!("killed after the time limit of {limit:?}"));
                    return (None, self.seen.join("\n"));
                }
            }
        }
    }
}

/// The wire protocol's test vector (docs/wire-protocol.md): five samples with t = 0.25 i,
/// position [t, -t, t/2, 0.1, 0.2, 0.3], velocity 1, acceleration 0, and the message
/// `humotion_transport::encode` makes of them (publisher 7, sequence 1, planner `fpc`,
/// 6 DoFs, period 0.25 s).
pub fn wire_test_vector() -> (Vec<humotion_sdk::Sample>, Vec<u8>) {
    let samples: Vec<humotion_sdk::Sample> = (0..5)
        .map(|i| {
            let t = f64::from(i) * 0.25;
            humotion_sdk::Sample {
                t,
                position: [t, -t, 0.5 * t, 0.1, 0.2, 0.3],
                velocity: [1.0; 6],
                acceleration: [0.0; 6],
            }
        })
        .collect();
    let message = humotion_transport::encode(7, 1, "fpc", 6, 0.25, &samples);
    (samples, message)
}

/// The pieces message of docs/wire-protocol.md's test vector: publisher 7, sequence 1,
/// planner `fpc`, 3 DoFs, sample period 0.25 s, over [0, 1] s in two pieces split at 0.5 s
/// of x = t − t³, y = 0.2 + 0.5 t², z = 0.3 (the second piece re-expanded about 0.5 s).
/// Returns the trajectory and the encoded message (`tests/fuzz/corpus/wire_pieces/two_pieces.bin`).
pub fn pieces_test_vector() -> (humotion_sdk::PiecewiseCubic, Vec<u8>) {
    let mut pieces = humotion_sdk::PiecewiseCubic::new(3).unwrap();
    pieces.push(0.0, 0.5, &[[0.0, 1.0, 0.0, -1.0], [0.2, 0.0, 0.5, 0.0], [0.3, 0.0, 0.0, 0.0]]).unwrap();
    pieces
        .push(0.5, 1.0, &[[0.375, 0.25, -1.5, -1.0], [0.325, 0.5, 0.5, 0.0], [0.3, 0.0, 0.0, 0.0]])
        .unwrap();
    let info = humotion_transport::TrajectoryInfo {
        planner: "fpc",
        dof_count: 3,
        sample_period: 0.25,
        status: humotion_transport::TrajectoryStatus::Planned,
    };
    let message = humotion_transport::encode_pieces(7, 1, &info, &pieces.view().unwrap());
    (pieces, message)
}

/// Builds tests/plugins/c_broken/broken_table.c with `define` into `dir`.
pub fn broken_c_plugin(dir: &Path, define: &str) -> PathBuf {
    let source = workspace_root().join("tests/plugins/c_broken/broken_table.c");
    let library = dir.join(format!("lib{}.so", define.to_lowercase()));
    let status = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-shared", "-fPIC", "-O1", "-Wall", "-Werror"])
        .arg(format!("-D{define}"))
        .arg("-o")
        .arg(&library)
        .arg(&source)
        .status()
        .expect("a C compiler (cc) is needed to build the broken C plugins");
    assert!(status.success(), "cc failed for {define}");
    library
}

/// The points of every `<polyline>` of an SVG document, in document order, read with
/// roxmltree (an XML parser we did not write: the document must be well formed and an
/// `svg`).
pub fn svg_polylines(svg: &str) -> Vec<Vec<(f64, f64)>> {
    let document = roxmltree::Document::parse(svg).expect("the figure is well-formed XML");
    assert_eq!(document.root_element().tag_name().name(), "svg");
    document
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .map(|n| {
            n.attribute("points")
                .expect("a polyline has points")
                .split_whitespace()
                .map(|pair| {
                    let (x, y) = pair.split_once(',').expect("x,y");
                    (x.parse().expect("a number"), y.parse().expect("a number"))
                })
                .collect()
        })
        .collect()
}

/// `humotion sim`'s test reach: 3 s from the rest hand position (the arm's IK start) forward and up.
pub const ARM_REACH: &str = r#"
[planner]
plugin = "fpc"
[planner.params]
samples = 200
clearance = 0.1
seed = 3
[task]
start = [0.4054, -0.1624, -0.1735]
goal = [0.55, -0.1, 0.05]
duration = 3.0
rate_hz = 100
[controller]
plugin = "computed_torque"
"#;

/// The raw C-ABI setup of a controller on humotion's human arm (chest to hand, empty
/// parameters), as a host passes it: for the tests that call a controller plugin's table
/// directly (older-host sizes, appended fields). The pointers borrow `rest`, `obstacles`
/// and `error_key`, which must outlive the configure call.
pub fn raw_human_arm_setup(
    rest: &[f64],
    obstacles: &[humotion_sdk::abi::HmObstacle],
    error_key: *mut humotion_sdk::abi::HmMessage,
) -> humotion_sdk::abi::HmControllerSetup {
    use humotion_sdk::abi::{HmControllerSetup, HmStr};
    HmControllerSetup {
        struct_size: size_of::<HmControllerSetup>(),
        params_toml: HmStr::new(""),
        base_dir: HmStr::new("."),
        urdf: HmStr::new(humotion_model::HUMAN_ARM_URDF),
        base_link: HmStr::new("chest"),
        tip_link: HmStr::new("hand"),
        rest_posture: rest.as_ptr(),
        rest_posture_count: rest.len(),
        obstacles: if obstacles.is_empty() { std::ptr::null() } else { obstacles.as_ptr() },
        obstacle_count: obstacles.len(),
        error_key,
    }
}
