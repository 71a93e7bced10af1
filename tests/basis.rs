//! The bases: the published MAT-file, humotion's text format, corrupt input, and the
//! embedded default rebuilt from its generator.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use humotion_basis::{Basis, BasisError, Recording};
use humotion_fpca::fpca;
use humotion_fpca::synthetic::{DEFAULT_COUNT, DEFAULT_SEED, ReachModel};
use humotion_tests::{published_basis, scratch_dir};

#[test]
fn the_published_basis_loads_in_metres() {
    let Some(path) = published_basis() else { return };
    let basis = Basis::load(&path).unwrap();
    assert_eq!((basis.dof_count(), basis.components(), basis.samples()), (6, 5, 256));
    // ../shared/data/README.md: mean-trajectory ranges in millimetres.
    let range = |d: usize| {
        let s0 = &basis.dof(d).functions[0];
        (
            s0.iter().copied().fold(f64::INFINITY, f64::min),
            s0.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let close = |(lo, hi): (f64, f64), (a, b): (f64, f64)| (lo - a).abs() < 1e-4 && (hi - b).abs() < 1e-4;
    assert!(close(range(0), (-0.0376, 0.2035)), "x {:?}", range(0));
    assert!(close(range(1), (-0.1104, 0.0125)), "y {:?}", range(1));
    assert!(close(range(2), (-0.0444, 0.0120)), "z {:?}", range(2));
}

#[test]
fn a_corrupt_mat_file_is_an_error_naming_the_file() {
    let Some(path) = published_basis() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let dir = scratch_dir("corrupt_mat");
    for (name, data) in [
        ("truncated.mat", bytes[..bytes.len() / 3].to_vec()),
        ("garbage.mat", [&bytes[..128], &[0xAB; 4096][..]].concat()),
        ("header_only.mat", bytes[..128].to_vec()),
    ] {
        let file = dir.join(name);
        std::fs::write(&file, data).unwrap();
        let error = Basis::load(&file).unwrap_err();
        assert!(matches!(error, BasisError::MatFile { .. }), "{name}: {error}");
        assert!(error.to_string().contains(name), "{error}");
    }
}

#[test]
fn the_text_format_round_trips_losslessly() {
    let basis = match published_basis() {
        Some(path) => Basis::load(&path).unwrap(),
        None => Basis::embedded_default().unwrap(),
    };
    let file = scratch_dir("text_round_trip").join("basis.txt");
    basis.save(&file, "round trip").unwrap();
    let reloaded = Basis::load(&file).unwrap();
    for d in 0..basis.dof_count() {
        assert_eq!(reloaded.dof(d).functions, basis.dof(d).functions);
    }
}

#[test]
fn malformed_text_bases_report_the_line() {
    let text = Basis::embedded_default().unwrap().to_text("");
    let mut lines: Vec<&str> = text.lines().collect();
    lines[9] = "0.1 0.2 nan-ish 0.4 0.5 0.6";
    let error = Basis::from_text(&lines.join("\n"), Path::new("b.txt")).unwrap_err().to_string();
    assert!(error.starts_with("b.txt:10:"), "{error}");
    let error = Basis::from_text("humotion-basis 2\n", Path::new("b.txt")).unwrap_err().to_string();
    assert!(error.contains("humotion-basis 1"), "{error}");
    // A corrupt header must not make the reader allocate without bound.
    let huge = "humotion-basis 1\nsamples 99999999999999\ncomponents 5\ndofs 3\n";
    let error = Basis::from_text(huge, Path::new("b.txt")).unwrap_err().to_string();
    assert!(error.contains("samples must be in"), "{error}");
}

#[test]
fn the_embedded_default_is_what_its_generator_and_fpca_produce() {
    // The same pipeline as `humotion synth-reaches` + `humotion fpca`, through the CSV text
    // the CLI writes and reads.
    let recordings: Vec<Recording> = ReachModel::default()
        .generate(DEFAULT_COUNT, DEFAULT_SEED)
        .iter()
        .map(|r| Recording::parse_csv(&r.to_csv(), Path::new("reach.csv")).unwrap())
        .collect();
    let rebuilt = fpca::extract(&recordings, 5, 256, 0.0).unwrap().basis;
    let embedded = Basis::embedded_default().unwrap();
    for d in 0..6 {
        for (a, b) in rebuilt.dof(d).functions.iter().zip(&embedded.dof(d).functions) {
            let worst = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-9, "DoF {d} differs by {worst:e}; rebuild the default (README)");
        }
    }
}
