//! templates/planner-plugin and templates/controller-plugin as an outside author uses them:
//! copied out of the repository's tree of crates, the SDK path pointed at this checkout,
//! built and tested with their own `cargo test --locked` (whose test runs `humotion
//! check-plugin` on the built library).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;
use std::process::Command;

use humotion_tests::{artifacts, scratch_dir, tell, workspace_root};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

fn build_and_test(template: &str) -> String {
    let source = workspace_root().join("templates").join(template);
    let crate_dir = scratch_dir(&format!("template-{template}")).join("my-plugin");
    copy_dir(&source, &crate_dir);
    // What the author does first: point the humotion dependencies at their checkout.
    let manifest = crate_dir.join("Cargo.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    assert!(text.contains("path = \"../../framework/sdk\""), "the template depends on the SDK by path");
    let framework = workspace_root().join("framework");
    std::fs::write(&manifest, text.replace("../../framework", &framework.display().to_string())).unwrap();
    // One target directory for both templates and every run: they share the SDK's build.
    let target = artifacts().dir.parent().unwrap().join("templates");
    tell(&format!("humotion-tests: building and testing templates/{template} outside the workspace"));
    let output = Command::new(env!("CARGO"))
        .args(["test", "--locked", "--quiet"])
        .current_dir(&crate_dir)
        .env("CARGO_TARGET_DIR", &target)
        .env("HUMOTION", artifacts().humotion())
        .env_remove("HUMOTION_PLUGIN_PATH")
        .env_remove("RUSTFLAGS")
        .output()
        .unwrap();
    let text =
        format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "templates/{template}: cargo test failed:\n{text}");
    text
}

/// Where the templates' libraries are built (the target directory of [`build_and_test`]).
fn built() -> std::path::PathBuf {
    artifacts().dir.parent().unwrap().join("templates").join("debug")
}

#[test]
fn the_planner_template_builds_and_passes_check_plugin_outside_the_workspace() {
    let text = build_and_test("planner-plugin");
    assert!(text.contains("test result: ok. 3 passed"), "{text}");
    // And the host finds it by name, as a configuration names it.
    let dir = scratch_dir("template-planner-by-name");
    let config = dir.join("plan.toml");
    std::fs::write(
        &config,
        "[planner]\nplugin = \"template_planner\"\n[planner.params]\nmax_speed = 2.0\n\
         [task]\nstart = [-0.3, 0.4, 0.2]\ngoal = [0.3, 0.1, -0.1]\nduration = 2.0\nrate_hz = 100\n",
    )
    .unwrap();
    let (output, stdout, stderr) = humotion_tests::run(
        artifacts().command().arg("plan").arg(&config).env("HUMOTION_PLUGIN_PATH", built()),
    );
    assert!(output.status.success(), "{stderr}");
    assert!(
        stdout.contains("planner:       template_planner 0.1.0 (minimum-jerk quintics, at most 2 m/s)"),
        "{stdout}"
    );
    assert!(stdout.contains("status:        ok"), "{stdout}");
}

#[test]
fn the_controller_template_builds_and_passes_check_plugin_outside_the_workspace() {
    let text = build_and_test("controller-plugin");
    assert!(text.contains("test result: ok. 1 passed"), "{text}");
    // And `humotion sim` drives the human arm with it, found by name.
    let dir = scratch_dir("template-controller-by-name");
    let config = dir.join("sim.toml");
    std::fs::write(
        &config,
        "[planner]\nplugin = \"fpc\"\n[task]\nstart = [0.4054, -0.1624, -0.1735]\ngoal = [0.55, -0.1, 0.05]\n\
         duration = 3.0\nrate_hz = 100\n[controller]\nplugin = \"template_controller\"\n",
    )
    .unwrap();
    let (output, stdout, stderr) = humotion_tests::run(
        artifacts().command().arg("sim").arg(&config).env("HUMOTION_PLUGIN_PATH", built()),
    );
    assert!(output.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("status: ok"), "{stdout}");
}
