//! Builds the C planner example (examples/c_planner/min_jerk.c) into a plugin library with
//! the `cc` crate, as a C author would with their compiler: strict C11, warnings as errors,
//! against framework/sdk/include/humotion_plugin.h alone. The tests find it through
//! `HUMOTION_C_PLANNER`.

// A build script fails by panicking, with the reason.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("..");
    let source = root.join("examples/c_planner/min_jerk.c");
    let include = root.join("framework/sdk/include");
    println!("cargo:rerun-if-changed={}", source.display());
    println!("cargo:rerun-if-changed={}", include.join("humotion_plugin.h").display());
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("c_planner");
    std::fs::create_dir_all(&out).unwrap();
    let library = out.join("libhumotion_min_jerk.so");
    let compiler = cc::Build::new()
        .cargo_metadata(false)
        .opt_level(2)
        .pic(true)
        .std("c11")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .include(&include)
        .get_compiler();
    let mut command: Command = compiler.to_command();
    command.args(["-pedantic", "-shared", "-o"]).arg(&library).arg(&source).arg("-lm");
    let status = command.status().expect("run the C compiler");
    assert!(status.success(), "building {} failed", source.display());
    println!("cargo:rustc-env=HUMOTION_C_PLANNER={}", library.display());
}
