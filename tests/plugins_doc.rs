//! Every code block of docs/plugins.md is compiled or run: Rust blocks are doc tests of this
//! crate (support/lib.rs includes the guide); here the C blocks are compiled into plugins
//! and loaded, the shell blocks run (with `humotion` on PATH and HUMOTION_CHECKOUT set), the
//! TOML blocks parsed (or written as the file a `<!-- file: NAME -->` comment names), and
//! each text block compared with the output of the command its `<!-- output of: … -->`
//! comment names. A block of any other kind fails the test.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;
use std::process::Command;

use humotion_host::plugin::PlannerLibrary;
use humotion_sdk::{PlanRequest, Planner};
use humotion_tests::{artifacts, scratch_dir, workspace_root};

/// A fenced block: its language, its text, the HTML comment on the line before it (if any)
/// and its first line number.
struct Block {
    language: String,
    text: String,
    comment: Option<String>,
    line: usize,
}

fn blocks() -> Vec<Block> {
    let doc = std::fs::read_to_string(workspace_root().join("docs/plugins.md")).unwrap();
    let lines: Vec<&str> = doc.lines().collect();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if let Some(language) = lines[i].strip_prefix("```") {
            let start = i + 1;
            let end = (start..lines.len()).find(|&j| lines[j] == "```").expect("a closed fence");
            let comment = lines[..i]
                .iter()
                .rev()
                .find(|l| !l.trim().is_empty())
                .and_then(|l| l.strip_prefix("<!-- "))
                .and_then(|l| l.strip_suffix(" -->"))
                .map(str::to_owned);
            blocks.push(Block {
                language: language.to_owned(),
                text: lines[start..end].join("\n") + "\n",
                comment,
                line: start,
            });
            i = end + 1;
        } else {
            i += 1;
        }
    }
    blocks
}

fn shell(script: &str, dir: &Path) -> (bool, String) {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut dirs = vec![artifacts().dir.clone()];
    dirs.extend(std::env::split_paths(&path));
    let output = Command::new("bash")
        .args(["-euo", "pipefail", "-c", script])
        .current_dir(dir)
        .env("PATH", std::env::join_paths(dirs).unwrap())
        .env("HUMOTION_CHECKOUT", workspace_root())
        .env_remove("HUMOTION_PLUGIN_PATH")
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .unwrap();
    let text =
        format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    (output.status.success(), text)
}

#[test]
fn every_code_block_of_the_plugin_guide_is_checked() {
    let files = scratch_dir("plugins-doc");
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for (n, block) in blocks().iter().enumerate() {
        let at = format!("docs/plugins.md:{}", block.line);
        *counts.entry(block.language.clone()).or_default() += 1;
        match (block.language.as_str(), block.comment.as_deref()) {
            // Doc tests of this crate.
            ("rust", _) => {}
            ("toml", Some(comment)) => {
                let name =
                    comment.strip_prefix("file: ").unwrap_or_else(|| panic!("{at}: comment `{comment}`"));
                block.text.parse::<toml::Table>().unwrap_or_else(|e| panic!("{at}: not TOML: {e}"));
                std::fs::write(files.join(name), &block.text).unwrap();
            }
            ("toml", None) => {
                let table =
                    block.text.parse::<toml::Table>().unwrap_or_else(|e| panic!("{at}: not TOML: {e}"));
                // A plugin's manifest: the crate types and library name the host needs.
                let lib = &table["lib"];
                let types = lib["crate-type"].as_array().unwrap();
                assert!(types.iter().any(|t| t.as_str() == Some("cdylib")), "{at}: a cdylib");
                assert!(lib["name"].as_str().unwrap().starts_with("humotion_"), "{at}: libhumotion_NAME");
            }
            ("text", Some(comment)) => {
                let command =
                    comment.strip_prefix("output of: ").unwrap_or_else(|| panic!("{at}: `{comment}`"));
                let (_, output) = shell(command, &files);
                assert_eq!(output, block.text, "{at}: `{command}` printed something else");
            }
            ("sh", None) => {
                let dir = scratch_dir(&format!("plugins-doc-sh-{n}"));
                let (ok, output) = shell(&block.text, &dir);
                assert!(ok, "{at}: the shell block failed:\n{}\n{output}", block.text);
            }
            ("c", None) => compile_and_load(&block.text, &at, n),
            (language, comment) => panic!("{at}: a ```{language} block ({comment:?}) that nothing checks"),
        }
    }
    // The guide has each kind; a rename of a fence language would otherwise skip its check.
    for (language, at_least) in [("rust", 2), ("c", 1), ("sh", 3), ("toml", 2), ("text", 1)] {
        assert!(counts.get(language).copied().unwrap_or(0) >= at_least, "{language} blocks: {counts:?}");
    }
}

/// Builds a C block as a plugin with warnings as errors, loads it, and plans a reach with it.
fn compile_and_load(source: &str, at: &str, n: usize) {
    let dir = scratch_dir(&format!("plugins-doc-c-{n}"));
    let file = dir.join("plugin.c");
    std::fs::write(&file, source).unwrap();
    let library = dir.join("libhumotion_skeleton.so");
    let status = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC", "-shared", "-I"])
        .arg(workspace_root().join("framework/sdk/include"))
        .arg("-o")
        .arg(&library)
        .arg(&file)
        .status()
        .unwrap();
    assert!(status.success(), "{at}: the C block does not compile cleanly");
    let library = PlannerLibrary::open(&library).unwrap_or_else(|e| panic!("{at}: {e}"));
    let mut planner = library.configure("", ".".as_ref()).unwrap_or_else(|e| panic!("{at}: {e}"));
    assert!(library.configure("x = 1", ".".as_ref()).is_err(), "{at}: parameters are refused");
    let request = PlanRequest::point_to_point([0.1, 0.2, 0.3], [0.4, 0.5, 0.6], 1.0, 1.0);
    let mut samples = Vec::new();
    planner.plan(&request, &mut samples).unwrap_or_else(|e| panic!("{at}: {e}"));
    assert_eq!(samples.len(), 2);
    assert_eq!(
        (&samples[0].position[..3], &samples[1].position[..3]),
        (&[0.1, 0.2, 0.3][..], &[0.4, 0.5, 0.6][..])
    );
}
