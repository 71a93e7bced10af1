//! `humotion check-plugin LIBRARY`: every claimed capability of a planner or controller
//! library, checked through the real ABI, as a pass/fail table.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use humotion_host::check::{self, Library, Outcome};
use humotion_sdk::Capabilities;

use super::{EXIT_PLAN_FAILED, Failure, say};

/// Check a planner or controller plugin library: what it claims, and whether it holds.
///
/// Loads LIBRARY (a path, or a plugin name searched as `plugin = "NAME"` is), shows its
/// name, version and claims, and runs every check of its kind through the real ABI, each in
/// its own process (a crash fails its row; the check goes on): planners get the conformance
/// suite (boundary states, moving starts, orientation, via points, obstacle clearance,
/// malformed requests, determinism) and the host's output checks, buffer and ABI probes;
/// controllers are run on humotion's human arm in the simulator. Checks of capabilities the
/// plugin does not claim are skipped and say so.
///
/// Exit status: 0 when every check of what the plugin claims passed, 1 when one failed,
/// 2 for a bad --params file, 3 when LIBRARY is not a loadable humotion plugin.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The plugin library (`path/libhumotion_NAME.so`) or a plugin name.
    library: String,
    /// The plugin's parameters: a TOML file holding what `[planner.params]` (or
    /// `[controller.params]`) would.
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// The clearance (m) the planner keeps from obstacles with these parameters, for the
    /// clearance check of planners that guarantee one (default: the parameters' `clearance`,
    /// else 0.2).
    #[arg(long, value_name = "METRES")]
    clearance: Option<f64>,
    /// Longest time one check may take (s) before it counts as hung and fails.
    #[arg(long, value_name = "SECONDS", default_value_t = 120.0)]
    check_timeout: f64,
    /// Internal: run one check in this process and print its result.
    #[arg(long, hide = true)]
    row: Option<usize>,
    /// Internal: the kind of plugin `--row` checks.
    #[arg(long, hide = true)]
    kind: Option<String>,
}

/// Runs `humotion check-plugin`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let cwd = std::env::current_dir().map_err(|e| Failure::input(format!("current directory: {e}")))?;
    let path = humotion_host::plugin::resolve(&args.library, &cwd).map_err(Failure::plugin)?;
    let params = match &args.params {
        Some(file) => {
            let text = humotion_sdk::files::read_to_string(file, humotion_sdk::files::CONFIG_LIMIT)
                .map_err(|e| Failure::io(file, e))?;
            text.parse::<toml::Table>().map_err(|e| {
                Failure::input(format!("{}: not a TOML table of parameters: {}", file.display(), e.message()))
            })?;
            text
        }
        None => String::new(),
    };
    let options = humotion_conformance::Options {
        clearance: match args.clearance {
            Some(c) if c.is_finite() && c >= 0.0 => c,
            Some(c) => {
                return Err(Failure::input(format!("--clearance {c}: expected a length in metres >= 0")));
            }
            None => params
                .parse::<toml::Table>()
                .ok()
                .and_then(|t| {
                    t.get("clearance").and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                })
                .unwrap_or(humotion_conformance::Options::default().clearance),
        },
        ..humotion_conformance::Options::default()
    };
    let libraries = check::open(&path).map_err(Failure::plugin)?;
    if let (Some(row), Some(kind)) = (args.row, &args.kind) {
        return run_one(&libraries, kind, row, &params, &options);
    }
    if !(args.check_timeout.is_finite() && args.check_timeout > 0.0) {
        return Err(Failure::input(format!("--check-timeout {}: expected seconds > 0", args.check_timeout)));
    }
    let timeout = Duration::from_secs_f64(args.check_timeout.min(86_400.0));
    let mut failed = 0;
    for library in &libraries {
        failed += check_kind(args, &path, library, &options, timeout)?;
    }
    if failed > 0 {
        return Err(Failure {
            status: EXIT_PLAN_FAILED,
            message: format!(
                "{}: {failed} check{} failed",
                path.display(),
                if failed == 1 { "" } else { "s" }
            ),
        });
    }
    Ok(())
}

/// The child's side: one row, printed as `about` and `outcome` lines.
fn run_one(
    libraries: &[Library],
    kind: &str,
    row: usize,
    params: &str,
    options: &humotion_conformance::Options,
) -> Result<(), Failure> {
    let base = std::env::current_dir().unwrap_or_default();
    let result = libraries
        .iter()
        .find_map(|library| match (library, kind) {
            (Library::Planner(l), "planner") => {
                Some(check::planner::run_row(*l, params, &base, options, row))
            }
            (Library::Controller(l), "controller") => {
                Some(check::controller::run_row(*l, params, &base, row))
            }
            _ => None,
        })
        .ok_or_else(|| Failure::input(format!("the library holds no {kind} plugin")))?;
    if let Some(about) = &result.about {
        say!("about\t{}\t{}", about.capabilities.to_bits(), one_line(&about.description))?;
    }
    let (word, detail) = match &result.outcome {
        Outcome::Passed => ("pass", String::new()),
        Outcome::Skipped(why) => ("skip", (*why).to_owned()),
        Outcome::Failed(why) => ("fail", one_line(why)),
    };
    say!("outcome\t{word}\t{detail}")
}

fn one_line(text: &str) -> String {
    text.replace(['\n', '\t'], " ")
}

/// Checks one kind of plugin in `library`, printing the table; the number of failures.
fn check_kind(
    args: &Args,
    path: &Path,
    library: &Library,
    options: &humotion_conformance::Options,
    timeout: Duration,
) -> Result<usize, Failure> {
    let (kind, name, version, abi, rows) = match library {
        Library::Planner(l) => {
            ("planner", l.name(), l.version(), humotion_sdk::abi::PLANNER_ABI_VERSION, check::planner::rows())
        }
        Library::Controller(l) => (
            "controller",
            l.name(),
            l.version(),
            humotion_sdk::abi::CONTROLLER_ABI_VERSION,
            check::controller::ROWS.to_vec(),
        ),
    };
    say!("{kind} `{name}` {version} (ABI v{abi}) from {}", path.display())?;
    let (mut passed, mut skipped, mut failed, mut crashed) = (0, 0, 0, 0);
    for (index, row) in rows.iter().enumerate() {
        let result = in_child(args, path, kind, index, options, timeout);
        if let Some(about) = &result.about {
            say!("  about:  {}", about.description)?;
            if kind == "planner" {
                let (claimed, lacking) = claims(about.capabilities);
                say!("  claims: {}", if claimed.is_empty() { "nothing".into() } else { claimed.join(", ") })?;
                say!("  lacks:  {}", if lacking.is_empty() { "nothing".into() } else { lacking.join(", ") })?;
            }
        }
        match &result.verdict {
            Verdict::Pass => {
                passed += 1;
                say!("  pass  {row}")?;
            }
            Verdict::Skip(why) => {
                skipped += 1;
                say!("  skip  {row}: {why}")?;
            }
            Verdict::Fail(why) => {
                failed += 1;
                crashed += usize::from(why.starts_with(CRASH));
                say!("  FAIL  {row}: {why}")?;
            }
        }
        if index == 0 && !matches!(result.verdict, Verdict::Pass) {
            say!("  (the other checks need a plugin that starts; not run)")?;
            return Ok(failed);
        }
    }
    // Every call above ran in a process of its own: a crash there failed its row.
    if crashed == 0 {
        passed += 1;
        say!("  pass  no check crashed the process (panics and faults stay inside the plugin)")?;
    } else {
        failed += 1;
        say!("  FAIL  no check crashed the process: {crashed} did")?;
    }
    say!(
        "{kind} `{name}`: {passed} passed, {skipped} skipped (not claimed), {failed} failed{}",
        if failed == 0 { ": every claimed capability holds" } else { "" }
    )?;
    Ok(failed)
}

/// The names of the capabilities `c` claims and lacks.
fn claims(c: Capabilities) -> (Vec<&'static str>, Vec<&'static str>) {
    let all = [
        ("orientation", c.orientation),
        ("obstacles", c.obstacles),
        ("via_points", c.via_points),
        ("exact_goal", c.exact_goal),
        ("moving_start", c.moving_start),
        ("collision_free", c.collision_free),
        ("arm", c.arm),
        ("moving_obstacles", c.moving_obstacles),
    ];
    let claimed = all.iter().filter(|(_, on)| *on).map(|(n, _)| *n).collect();
    let lacking = all.iter().filter(|(_, on)| !*on).map(|(n, _)| *n).collect();
    (claimed, lacking)
}

/// How a row that ended its process begins.
const CRASH: &str = "the check's process ";

/// A row's result as the parent sees it.
enum Verdict {
    Pass,
    Skip(String),
    Fail(String),
}

struct ChildResult {
    verdict: Verdict,
    about: Option<check::About>,
}

impl From<Verdict> for ChildResult {
    fn from(verdict: Verdict) -> Self {
        Self { verdict, about: None }
    }
}

/// Runs one row in a child `humotion check-plugin --row` and reads its result; a child that
/// dies, hangs or prints no result fails the row with what happened.
fn in_child(
    args: &Args,
    path: &Path,
    kind: &str,
    row: usize,
    options: &humotion_conformance::Options,
    timeout: Duration,
) -> ChildResult {
    let exe = match std::env::current_exe() {
        Ok(exe) => exe,
        Err(e) => return Verdict::Fail(format!("cannot find the humotion executable: {e}")).into(),
    };
    let mut command = Command::new(exe);
    command
        .arg("check-plugin")
        .arg(path)
        .args(["--kind", kind, "--row", &row.to_string(), "--clearance", &options.clearance.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(params) = &args.params {
        command.arg("--params").arg(params);
    }
    let mut child = match command.spawn() {
        Ok(child) => child,
        Err(e) => return Verdict::Fail(format!("cannot start the check's process: {e}")).into(),
    };
    // Both pipes drained while waiting, so a chatty plugin cannot block its process.
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            if let Some(pipe) = pipe {
                let _ = pipe.take(1 << 20).read_to_string(&mut text);
            }
            text
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if start.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Verdict::Fail(format!("waiting for the check's process: {e}")).into(),
        }
    };
    let (stdout, stderr) = (stdout.join().unwrap_or_default(), stderr.join().unwrap_or_default());
    let Some(status) = status else {
        return Verdict::Fail(format!("{CRASH}did not finish within {} s (hung)", timeout.as_secs_f64()))
            .into();
    };
    let mut result = ChildResult { verdict: Verdict::Fail(String::new()), about: None };
    let mut got_outcome = false;
    for line in stdout.lines() {
        let mut parts = line.splitn(3, '\t');
        match (parts.next(), parts.next(), parts.next()) {
            (Some("about"), Some(bits), Some(description)) => {
                result.about = Some(check::About {
                    description: description.to_owned(),
                    capabilities: Capabilities::from_bits(bits.parse().unwrap_or(0)),
                });
            }
            (Some("outcome"), Some(word), detail) => {
                let detail = detail.unwrap_or_default().to_owned();
                result.verdict = match word {
                    "pass" => Verdict::Pass,
                    "skip" => Verdict::Skip(detail),
                    _ => Verdict::Fail(detail),
                };
                got_outcome = true;
            }
            _ => {}
        }
    }
    if got_outcome && status.success() {
        return result;
    }
    use std::os::unix::process::ExitStatusExt;
    let how = match status.signal() {
        Some(signal) => format!("was killed by signal {signal}{}", signal_name(signal)),
        None => format!("exited with status {}", status.code().unwrap_or(-1)),
    };
    let last = stderr.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("no message");
    Verdict::Fail(format!("{CRASH}{how} inside the plugin, without a result (last words: {last})")).into()
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        4 => " (SIGILL)",
        6 => " (SIGABRT: an abort, e.g. a panic that crossed the ABI)",
        7 => " (SIGBUS)",
        8 => " (SIGFPE)",
        11 => " (SIGSEGV: an invalid memory access)",
        _ => "",
    }
}
