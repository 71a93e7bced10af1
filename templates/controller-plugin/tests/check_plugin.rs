//! The built plugin library through `humotion check-plugin`: on humotion's human arm in the
//! simulator. Needs the `humotion` executable: `HUMOTION=/path/to/humotion`, or on PATH.

use std::path::PathBuf;
use std::process::Command;

use humotion_sdk::ControllerPlugin;
use humotion_template_controller::TemplateController;

fn humotion() -> PathBuf {
    std::env::var_os("HUMOTION").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("humotion"))
}

/// The plugin library, built here: `cargo test` builds the crate as an `rlib` for its
/// tests, not the `cdylib` the host loads, so the test asks cargo for it (into the target
/// directory and profile this test was built in).
fn library() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let profile_dir = exe.parent().and_then(|deps| deps.parent()).expect("target/<profile>/deps");
    let target = profile_dir.parent().expect("the target directory");
    let mut cargo = Command::new(env!("CARGO"));
    cargo.args(["build", "--lib", "--quiet", "--target-dir"]).arg(target);
    match profile_dir.file_name().and_then(|p| p.to_str()) {
        Some("debug") | None => {}
        Some("release") => {
            cargo.arg("--release");
        }
        Some(other) => {
            cargo.args(["--profile", other]);
        }
    }
    let status = cargo.current_dir(env!("CARGO_MANIFEST_DIR")).status().expect("run cargo build");
    assert!(status.success(), "cargo build --lib failed");
    profile_dir.join(format!(
        "{}humotion_{}{}",
        std::env::consts::DLL_PREFIX,
        TemplateController::NAME,
        std::env::consts::DLL_SUFFIX
    ))
}

#[test]
fn check_plugin_passes_every_check() {
    let library = library();
    assert!(library.is_file(), "{} was not built", library.display());
    let output = Command::new(humotion()).arg("check-plugin").arg(&library).output().unwrap_or_else(|e| {
        panic!("cannot run `{}` ({e}): set HUMOTION to the humotion executable", humotion().display())
    });
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}{}", String::from_utf8_lossy(&output.stderr));
    assert!(stdout.contains("every claimed capability holds"), "{stdout}");
}
