//! The built plugin library through `humotion check-plugin`: on humotion's human arm in the
//! simulator. Needs the `humotion` executable: `HUMOTION=/path/to/humotion`, or on PATH.

use std::path::PathBuf;
use std::process::Command;

use humotion_sdk::ControllerPlugin;
use humotion_template_controller::TemplateController;

fn humotion() -> PathBuf {
    std::env::var_os("HUMOTION").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("humotion"))
}

/// The plugin library cargo built next to this test's directory (target/<profile>).
fn library() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let profile_dir = exe.parent().and_then(|deps| deps.parent()).expect("target/<profile>/deps");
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
