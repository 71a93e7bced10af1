//! Hostile input, as a careless or malicious user would type it: every command ends with
//! exit 1, 2 or 3 and one line naming the problem, within bounded time and memory. Each case
//! here crashed, hung, exhausted memory or passed as ok before the host checked it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::time::Duration;

use humotion_tests::{Watched, artifacts, broken_c_plugin, scratch_dir, workspace_root};

/// Runs humotion with `args` for at most 60 s; returns its exit code and everything it wrote.
fn humotion(args: &[&str], label: &str) -> (Option<i32>, String) {
    let mut command = artifacts().command();
    command.args(args).env("RUST_BACKTRACE", "1");
    Watched::spawn(&mut command, label).finish_code(Duration::from_secs(60))
}

/// Asserts a refusal: exit `code`, one line on stderr containing every fragment, no panic.
fn refused(args: &[&str], code: i32, fragments: &[&str]) {
    let label = args.join(" ");
    let (status, text) = humotion(args, &label);
    assert_eq!(status, Some(code), "{label}: {text}");
    assert_eq!(text.lines().count(), 1, "{label}: one line, got:\n{text}");
    assert!(!text.contains("panicked") && !text.contains('\u{1b}'), "{label}: {text}");
    for fragment in fragments {
        assert!(text.contains(fragment), "{label}: `{fragment}` not in `{text}`");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn demo_path() -> String {
    workspace_root().join("scenarios/demo.toml").display().to_string()
}

fn demo() -> String {
    std::fs::read_to_string(workspace_root().join("scenarios/demo.toml")).unwrap()
}

#[test]
fn files_that_are_not_regular_or_too_large_are_refused_without_reading_them() {
    let dir = scratch_dir("hostile_files");
    refused(&["plan", "/dev/zero"], 2, &["/dev/zero: cannot read: is not a regular file"]);
    refused(&["plan", dir.to_str().unwrap()], 2, &["is a directory"]);
    let fifo = dir.join("fifo.toml");
    let _ = std::fs::remove_file(&fifo);
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    refused(&["plan", fifo.to_str().unwrap()], 2, &["fifo.toml: cannot read: is not a regular file"]);
    // A sparse file: 9 MiB by its size, nothing on disk; refused from its size alone.
    let huge = dir.join("huge.toml");
    std::fs::File::create(&huge).unwrap().set_len(9 << 20).unwrap();
    refused(
        &["plan", huge.to_str().unwrap()],
        2,
        &["huge.toml: cannot read: is 9437184 bytes", "limit of 8388608"],
    );
    let basis =
        write(&dir, "basis.toml", &demo().replace("[planner.fpc]", "[planner.fpc]\nbasis = \"/dev/zero\""));
    refused(&["plan", basis.to_str().unwrap()], 2, &["planner.fpc.basis", "not a regular file"]);
}

#[test]
fn sizes_beyond_the_memory_budget_are_refused_before_allocating() {
    let dir = scratch_dir("hostile_sizes");
    let long = write(
        &dir,
        "long.toml",
        &demo().replace("duration = 5.0", "duration = 1000.0").replace("rate_hz = 100", "rate_hz = 50000"),
    );
    refused(&["plan", long.to_str().unwrap()], 2, &["a plan of 50000001 samples", "budget of 2.0 GiB"]);
    refused(
        &["--memory-budget", "64KiB", "plan", &demo_path()],
        2,
        &["a plan of 501 samples (5 s at 100 Hz) would need about 148.7 KiB", "budget of 64.0 KiB"],
    );
    let out = |name: &str| dir.join(name).display().to_string();
    refused(
        &["scenes", "--class", "1", "--count", "100000000", "--out", &out("x.toml")],
        2,
        &["100000000 scenes would need"],
    );
    refused(
        &["fpca", "--samples", "1000000000", "--out", &out("b.txt"), &out("")],
        2,
        &["an fPCA grid of 1000000000 points"],
    );
    refused(
        &["synth-reaches", "--count", "100000000", "--out", &out("r")],
        2,
        &["100000000 synthetic reaches"],
    );
    // Scenes that cannot be drawn used to be searched for without end.
    let scenes = |flag: &str, value: &str| {
        ["scenes", "--class", "4", "--count", "10", flag, value, "--out", &out("s.toml")].map(str::to_owned)
    };
    let args = scenes("--clearance", "1e300");
    refused(&args.each_ref().map(String::as_str), 2, &["a clearance of 1e300 m is not accepted"]);
    let args = scenes("--rate-hz", "1e300");
    refused(&args.each_ref().map(String::as_str), 2, &["a rate of 1e300 Hz is not accepted"]);
    let dmp = demo().replace("plugin = \"fpc\"", "plugin = \"dmp\"");
    let tiny_step = write(&dir, "step.toml", &dmp.replace("k = 1050.0", "k = 1050.0\nstep = 1e-9"));
    refused(&["plan", tiny_step.to_str().unwrap()], 2, &["planner.dmp.step", "expected at least 1e-6 s"]);
    let long_rollout = write(
        &dir,
        "rollout.toml",
        &dmp.replace("k = 1050.0", "k = 1050.0\nstep = 1e-5").replace("duration = 5.0", "duration = 3600.0"),
    );
    refused(&["plan", long_rollout.to_str().unwrap()], 2, &["3.600e8 steps, more than the limit of 5e6"]);
    let sim =
        std::fs::read_to_string(workspace_root().join("scenarios/daily_living/block_sun_free.toml")).unwrap();
    for (key, value, fragment) in [("rate_hz", "1e9", "arm.rate_hz"), ("settle", "1e9", "arm.settle")] {
        let text = format!("{sim}\n[arm]\n{key} = {value}\n");
        let path = write(&dir, "sim.toml", &text);
        refused(&["sim", path.to_str().unwrap()], 2, &[fragment, "is not accepted"]);
    }
    refused(&["plan", &demo_path(), "--publish", "x", "--serve", "1e300"], 2, &["--serve must be"]);
}

#[test]
fn scenario_ids_are_plain_unique_names() {
    let dir = scratch_dir("hostile_ids");
    let scenario = |id: &str| {
        format!(
            "[[scenario]]\nid = {id}\nstart = [-0.4, 0.0, 0.0]\ngoal = [0.4, 0.0, 0.0]\nduration = 3.0\nrate_hz = 50\n"
        )
    };
    let header = "[planner]\nplugin = \"fpc\"\n";
    for (what, ids, fragments) in [
        ("a bare CR", vec![r#""a\rb""#], vec!["scenario[0].id", "contains '\\r'"]),
        ("a formula", vec![r#""=HYPERLINK(1)""#], vec!["starts with '='", "formulas"]),
        ("a leading minus", vec![r#""-1+2""#], vec!["starts with '-'"]),
        ("an at sign", vec![r#""@SUM(A1)""#], vec!["starts with '@'"]),
        (
            "duplicates",
            vec![r#""reach""#, r#""other""#, r#""reach""#],
            vec!["batch.toml:16: scenario[2].id", "already the id of scenario[0] (line 4)"],
        ),
    ] {
        let text = format!("{header}{}", ids.iter().map(|id| scenario(id)).collect::<String>());
        let path = write(&dir, "batch.toml", &text);
        let out = dir.join("out");
        refused(&["batch", path.to_str().unwrap(), "--out", out.to_str().unwrap()], 2, &fragments);
        assert!(!out.join("summary.csv").exists(), "{what}: nothing written");
    }
}

#[test]
fn outputs_never_overwrite_an_input_or_a_loaded_library_or_follow_a_link() {
    let dir = scratch_dir("hostile_outputs");
    let config = write(&dir, "plan.toml", &demo());
    let config = config.to_str().unwrap();
    refused(&["plan", config, "--out", config], 2, &["refusing to write: is an input of this run"]);
    // Renamed over, a device would become a file (as root, /dev/null for everyone).
    refused(
        &["plan", config, "--out", "/dev/null"],
        2,
        &["/dev/null: refusing to write: is not a regular file"],
    );
    assert_eq!(std::fs::read_to_string(config).unwrap(), demo(), "the configuration is intact");
    let library = artifacts().plugin("fpc");
    let before = std::fs::read(&library).unwrap();
    refused(
        &["plan", config, "--out", library.to_str().unwrap()],
        2,
        &["refusing to write: is loaded by this process"],
    );
    assert!(std::fs::read(&library).unwrap() == before, "the library is intact");
    let basis = dir.join("basis.txt");
    let text =
        std::fs::read_to_string(workspace_root().join("framework/basis/data/default_basis.txt")).unwrap();
    std::fs::write(&basis, &text).unwrap();
    let with_basis = write(
        &dir,
        "with_basis.toml",
        &demo().replace("[planner.fpc]", "[planner.fpc]\nbasis = \"basis.txt\""),
    );
    refused(
        &["plan", with_basis.to_str().unwrap(), "--out", basis.to_str().unwrap()],
        2,
        &["is an input of this run"],
    );
    assert_eq!(std::fs::read_to_string(&basis).unwrap(), text, "the basis a parameter names is intact");
    let target = dir.join("elsewhere.csv");
    std::fs::write(&target, "precious").unwrap();
    let link = dir.join("link.csv");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&target, &link).unwrap();
    refused(&["plan", config, "--out", link.to_str().unwrap()], 2, &["is a symbolic link"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
    // A batch directory whose summary.csv is a link out of it.
    let out = dir.join("batch_out");
    std::fs::create_dir_all(&out).unwrap();
    let _ = std::fs::remove_file(out.join("summary.csv"));
    std::os::unix::fs::symlink(&target, out.join("summary.csv")).unwrap();
    let batch = write(
        &dir,
        "batch.toml",
        "[planner]\nplugin = \"fpc\"\n[[scenario]]\nid = \"a\"\nstart = [-0.4, 0.0, 0.0]\ngoal = [0.4, 0.0, 0.0]\nduration = 3.0\nrate_hz = 50\n",
    );
    refused(
        &["batch", batch.to_str().unwrap(), "--out", out.to_str().unwrap()],
        2,
        &["summary.csv: refusing to write"],
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
    let leftovers: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "no temporary files left: {leftovers:?}");
}

#[test]
fn broken_plugin_files_and_tables_are_refused_before_anything_is_called() {
    let dir = scratch_dir("hostile_plugins");
    let plan_with = |plugin: &Path, name: &str| {
        let text = demo()
            .split("[[obstacles]]")
            .next()
            .unwrap()
            .replace("plugin = \"fpc\"", &format!("plugin = {:?}", plugin.display().to_string()));
        write(&dir, name, &text)
    };
    // Cut short as an interrupted copy leaves it: SIGBUS once mapped, so refused before.
    let whole = std::fs::read(artifacts().plugin("fpc")).unwrap();
    let truncated = dir.join("libhumotion_truncated.so");
    std::fs::write(&truncated, &whole[..whole.len() * 2 / 3]).unwrap();
    let config = plan_with(&truncated, "truncated.toml");
    refused(
        &["plan", config.to_str().unwrap()],
        3,
        &["libhumotion_truncated.so: cannot open plugin library: truncated"],
    );
    let text = dir.join("libhumotion_text.so");
    std::fs::write(&text, "#!/bin/sh\necho this is a script, not a library, and it is long enough\n")
        .unwrap();
    let config = plan_with(&text, "text.toml");
    refused(&["plan", config.to_str().unwrap()], 3, &["not an ELF file"]);
    let object = dir.join("object.o");
    assert!(
        std::process::Command::new("cc")
            .args(["-c", "-o"])
            .arg(&object)
            .arg(workspace_root().join("tests/plugins/c_broken/broken_table.c"))
            .status()
            .unwrap()
            .success()
    );
    let config = plan_with(&object, "object.toml");
    refused(&["plan", config.to_str().unwrap()], 3, &["a relocatable object (.o)"]);
    // A library whose dependency is gone: the loader's own words (dlerror) are in the message.
    let source = workspace_root().join("tests/plugins/c_broken/broken_table.c");
    let dependency = dir.join("libhumotion_gone_dependency.so");
    std::fs::write(dir.join("gone.c"), "int gone(void) { return 1; }\n").unwrap();
    let cc = |args: &[&std::ffi::OsStr]| {
        assert!(std::process::Command::new("cc").args(args).current_dir(&dir).status().unwrap().success());
    };
    cc(&["-shared".as_ref(), "-fPIC".as_ref(), "-o".as_ref(), dependency.as_os_str(), "gone.c".as_ref()]);
    let needs = dir.join("libneeds_gone.so");
    cc(&[
        "-shared".as_ref(),
        "-fPIC".as_ref(),
        "-o".as_ref(),
        needs.as_os_str(),
        source.as_os_str(),
        "-Wl,--no-as-needed".as_ref(),
        "-L.".as_ref(),
        "-lhumotion_gone_dependency".as_ref(),
    ]);
    std::fs::remove_file(&dependency).unwrap();
    let config = plan_with(&needs, "needs.toml");
    refused(
        &["plan", config.to_str().unwrap()],
        3,
        &[
            "cannot open plugin library: dlopen failed: libhumotion_gone_dependency.so: cannot open shared object file",
        ],
    );
    for (define, fragment) in [
        ("BROKEN_NAME", "invalid plugin table: the plugin's name is missing (null or empty)"),
        ("BROKEN_PLAN", "invalid plugin table: the `plan` function pointer is null"),
        ("BROKEN_SIZE", "invalid plugin table: planner table of 16 bytes"),
        ("BROKEN_UTF8", "invalid plugin table: the plugin's name is not UTF-8"),
        (
            "BROKEN_RULE",
            "invalid plugin table: the plugin's name \"Broken-1\" is not a plugin name: a plugin name starts with a lowercase ASCII letter",
        ),
    ] {
        let library = broken_c_plugin(&dir, define);
        let config = plan_with(&library, "c.toml");
        refused(&["plan", config.to_str().unwrap()], 3, &[fragment]);
    }
}

#[test]
fn a_plugin_anyone_can_replace_is_named_in_a_warning() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch_dir("hostile_writable");
    let open = dir.join("open");
    std::fs::create_dir_all(&open).unwrap();
    let library = open.join(humotion_host::plugin::library_file_name("fpc"));
    std::fs::copy(artifacts().plugin("fpc"), &library).unwrap();
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    let mut command = artifacts().command();
    command.arg("plan").arg(demo_path()).env(humotion_host::plugin::PLUGIN_PATH_VARIABLE, &open);
    let (code, text) = Watched::spawn(&mut command, "plan").finish_code(Duration::from_secs(60));
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("warning:") && text.contains("a directory every user can write to"), "{text}");
    let mut command = artifacts().command();
    command
        .current_dir(&dir)
        .arg("plan")
        .arg(demo_path())
        .env(humotion_host::plugin::PLUGIN_PATH_VARIABLE, "open");
    let (code, text) = Watched::spawn(&mut command, "plan").finish_code(Duration::from_secs(60));
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("relative directory of HUMOTION_PLUGIN_PATH"), "{text}");
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// A simulation of the KUKA iiwa (framework/model/robots) with its URDF passed through
/// `edit`; returns the configuration's path.
fn iiwa_sim(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let original =
        std::fs::read_to_string(workspace_root().join("framework/model/robots/kuka_iiwa.urdf")).unwrap();
    let urdf = write(dir, &format!("{name}.urdf"), &edit(original));
    // The hand's rest position at rest_posture, from the unedited arm; a 0.2 m reach from it.
    let config = format!(
        "[planner]\nplugin = \"fpc\"\n[task]\nstart = [0.40664, 0.0, 0.96818]\ngoal = [0.50664, 0.15, 0.86818]\nduration = 3.0\nrate_hz = 100\n\
         [controller]\nplugin = \"computed_torque\"\n[arm]\nurdf = \"{}\"\nbase_link = \"lbr_iiwa_link_0\"\n\
         tip_link = \"lbr_iiwa_link_7\"\nrest_posture = [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]\n",
        urdf.display()
    );
    write(dir, &format!("{name}.toml"), &config)
}

#[test]
fn impossible_robots_are_refused_at_load_naming_the_joint_or_link() {
    let dir = scratch_dir("hostile_urdf");
    let first_limits = r#"lower="-2.96705972839" upper="2.96705972839""#;
    type Edit<'a> = Box<dyn Fn(String) -> String + 'a>;
    let cases: [(&str, Edit<'_>, &[&str]); 5] = [
        (
            "inverted",
            Box::new(|u| u.replacen(first_limits, r#"lower="1" upper="-1""#, 1)),
            &["joint `lbr_iiwa_joint_1` has inverted limits: lower 1 > upper -1"],
        ),
        (
            "negative_mass",
            Box::new(|u| u.replacen(r#"<mass value="4"/>"#, r#"<mass value="-4"/>"#, 1)),
            &["link `lbr_iiwa_link_1`: mass -4"],
        ),
        (
            "negative_effort",
            Box::new(|u| u.replacen(r#"effort="300""#, r#"effort="-300""#, 1)),
            &["joint `lbr_iiwa_joint_1` has a negative effort limit"],
        ),
        ("not_xml", Box::new(|u| u[..u.len() / 2].to_owned()), &["URDF"]),
        (
            "negative_inertia",
            Box::new(|u| u.replacen(r#"ixx="0.1""#, r#"ixx="-0.1""#, 1)),
            &["link `lbr_iiwa_link_1`: inertia is not positive semi-definite"],
        ),
    ];
    for (name, edit, fragments) in cases {
        let config = iiwa_sim(&dir, name, edit);
        refused(&["sim", config.to_str().unwrap()], 2, fragments);
    }
}

#[test]
fn a_run_that_leaves_its_limits_saturates_or_misses_the_goal_is_not_ok() {
    let dir = scratch_dir("hostile_sim");
    let out = dir.join("out");
    let sim = |config: &Path| {
        let mut command = artifacts().command();
        command.arg("sim").arg(config).arg("--out").arg(&out);
        Watched::spawn(&mut command, "sim").finish_code(Duration::from_secs(120))
    };
    // Within the edited limits at rest, but the reach needs more of joint 2 than they allow:
    // a controller that ignores limits takes it past them, and the run is not ok.
    let tight_limits = |u: String| {
        u.replacen(r#"lower="-2.09439510239" upper="2.09439510239""#, r#"lower="0.55" upper="0.65""#, 1)
    };
    let tight = iiwa_sim(&dir, "tight", tight_limits);
    let careless = write(
        &dir,
        "careless.toml",
        &std::fs::read_to_string(&tight).unwrap().replace(
            "[controller]\nplugin = \"computed_torque\"\n",
            "[controller]\nplugin = \"computed_torque\"\n[controller.params]\njoint_limits = false\n",
        ),
    );
    let (code, text) = sim(&careless);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("status: FAILED") && text.contains("joint `lbr_iiwa_joint_2` went"), "{text}");
    let summary = std::fs::read_to_string(out.join("summary.toml")).unwrap();
    assert!(summary.contains("status = \"failed\"") && summary.contains("lbr_iiwa_joint_2"), "{summary}");
    // The default controller keeps joint 2 inside them; the other joints make up for it.
    let (code, text) = sim(&tight);
    assert!(!text.contains("went"), "{text}");
    let summary: toml::Table = std::fs::read_to_string(out.join("summary.toml")).unwrap().parse().unwrap();
    assert!(summary["max_limit_excursion_rad"].as_float().unwrap() <= 0.01, "{summary:?}");
    assert_eq!(code, Some(0), "{text}");
    // Motors of a toy: every torque saturates and the hand falls short.
    let weak = iiwa_sim(&dir, "weak", |u| u.replace(r#"effort="300""#, r#"effort="0.5""#));
    let (code, text) = sim(&weak);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("torques saturated in"), "{text}");
    assert!(text.contains("the hand missed the goal by"), "{text}");
    // The same reach with the real arm is ok.
    let (code, text) = sim(&iiwa_sim(&dir, "real", |u| u));
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("status: ok"), "{text}");
}

/// The fuzzers' checked-in seeds (tests/fuzz/corpus) are valid inputs, so fuzzing starts
/// deep inside each parser rather than at its first check; the wire seed is the encoder's
/// output for a fixed trajectory (regenerate with HUMOTION_REGENERATE_SEEDS=1).
#[test]
fn the_fuzz_seeds_are_valid_inputs_of_their_parsers() {
    let corpus = workspace_root().join("tests/fuzz/corpus");
    let files = |target: &str| {
        let mut found: Vec<PathBuf> =
            std::fs::read_dir(corpus.join(target)).unwrap().map(|e| e.unwrap().path()).collect();
        found.sort();
        assert!(!found.is_empty(), "no seeds for {target}");
        found
    };
    for path in files("config") {
        let text = std::fs::read_to_string(&path).unwrap();
        let source = || humotion_host::config::Source::new(&path, text.clone());
        let parsed = humotion_host::config::PlanConfig::parse(source())
            .map(|_| ())
            .or_else(|_| humotion_host::config::BatchConfig::parse(source()).map(|_| ()))
            .or_else(|_| humotion_host::config::SimConfig::parse(source()).map(|_| ()));
        assert!(parsed.is_ok(), "{}: {parsed:?}", path.display());
    }
    for path in files("basis_mat") {
        let basis = humotion_basis::Basis::from_mat_bytes(&std::fs::read(&path).unwrap(), &path);
        assert!(basis.is_ok(), "{}: {basis:?}", path.display());
    }
    for path in files("basis_text") {
        let basis = humotion_basis::Basis::from_text(&std::fs::read_to_string(&path).unwrap(), &path);
        assert!(basis.is_ok(), "{}: {basis:?}", path.display());
    }
    for path in files("urdf") {
        let chain =
            humotion_model::Chain::from_urdf_str(&std::fs::read_to_string(&path).unwrap(), None, None);
        assert!(chain.is_ok(), "{}: {chain:?}", path.display());
    }
    let (samples, message) = humotion_tests::wire_test_vector();
    let seed = corpus.join("wire/five_samples.bin");
    if std::env::var_os("HUMOTION_REGENERATE_SEEDS").is_some() {
        std::fs::write(&seed, &message).unwrap();
    }
    assert_eq!(std::fs::read(&seed).ok().as_deref(), Some(message.as_slice()), "{} is stale", seed.display());
    let split = size_of::<humotion_transport::TrajectoryHeader>();
    let (header, decoded) = humotion_transport::decode(&message[..split], &message[split..]).unwrap();
    assert_eq!((header.sequence, decoded.as_slice()), (1, samples.as_slice()));
    // One flipped bit anywhere is caught.
    for byte in [0, 20, split + 9, message.len() - 1] {
        let mut corrupt = message.clone();
        corrupt[byte] ^= 0x10;
        assert!(humotion_transport::decode(&corrupt[..split], &corrupt[split..]).is_err(), "byte {byte}");
    }
}

/// A corrupt basis that makes the MAT-file parser panic, a zlib bomb, a cut file: one line
/// each, naming the file, with no backtrace or debug dump.
#[test]
fn corrupt_basis_files_give_one_clear_line() {
    use std::io::Write;
    let dir = scratch_dir("hostile_basis");
    let seed = std::fs::read(workspace_root().join("tests/fuzz/corpus/basis_mat/small_plain.mat")).unwrap();
    let mut corrupt = seed.clone();
    // Found by fuzzing: matrw panics on this byte (it reads it as a size and slices past the end).
    corrupt[136] = 0;
    let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    encoder.write_all(&vec![0u8; 200 << 20]).unwrap();
    let bomb_data = encoder.finish().unwrap();
    let mut bomb = seed[..128].to_vec();
    bomb.extend_from_slice(&15u32.to_le_bytes());
    bomb.extend_from_slice(&(bomb_data.len() as u32).to_le_bytes());
    bomb.extend_from_slice(&bomb_data);
    let text =
        std::fs::read_to_string(workspace_root().join("tests/fuzz/corpus/basis_text/small.txt")).unwrap();
    let garbled = text.replacen("0.6 0.3", "0.6 zebra", 1).into_bytes();
    for (name, bytes, fragment) in [
        ("garbled.txt", garbled, "garbled.txt:6: `variance` needs 2 numbers"),
        ("panics.mat", corrupt, "the MAT-file parser failed on corrupt data"),
        ("bomb.mat", bomb, "inflates to more than 67108864 bytes"),
        ("cut.mat", seed[..seed.len() / 2].to_vec(), "claims"),
    ] {
        std::fs::write(dir.join(name), &bytes).unwrap();
        let config = write(
            &dir,
            "plan.toml",
            &demo().replace("[planner.fpc]", &format!("[planner.fpc]\nbasis = {name:?}")),
        );
        refused(&["plan", config.to_str().unwrap()], 2, &["planner.fpc.basis", name, fragment]);
    }
}
