//! `humotion eval --quick`: the report with its tables and statistics, the raw CSVs, and
//! figures that are valid SVG (read by roxmltree) and PNG (decoded by the png crate) and
//! hold the data of the CSVs.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::Path;

use humotion_tests::{artifacts, run, scratch_dir, svg_polylines, workspace_root};

fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| header.iter().map(|h| h.to_string()).zip(l.split(',').map(str::to_owned)).collect())
        .collect()
}

/// Largest distance (px) of `pixels` from the affine map of `data` fitted on its extremes.
fn affine_error(data: &[f64], pixels: &[f64]) -> f64 {
    let (lo, hi) = (0..data.len()).fold((0, 0), |(lo, hi), i| {
        (if data[i] < data[lo] { i } else { lo }, if data[i] > data[hi] { i } else { hi })
    });
    if data[hi] == data[lo] {
        let spread =
            pixels.iter().copied().fold(f64::MIN, f64::max) - pixels.iter().copied().fold(f64::MAX, f64::min);
        return spread;
    }
    let scale = (pixels[hi] - pixels[lo]) / (data[hi] - data[lo]);
    data.iter().zip(pixels).map(|(d, p)| (pixels[lo] + scale * (d - data[lo]) - p).abs()).fold(0.0, f64::max)
}

#[test]
fn eval_quick_writes_the_report_its_statistics_csvs_and_figures() {
    let dir = scratch_dir("eval-quick");
    let out = dir.join("report");
    let (output, stdout, stderr) = run(artifacts()
        .command()
        .current_dir(workspace_root())
        .args(["eval", "--quick", "--jobs", "2", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{stdout}{stderr}");
    // The duration is stated before the run.
    assert!(stderr.contains("320 plans and 10 arm runs on 2 jobs; estimated"), "{stderr}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for part in [
        "## (a) Sampling density",
        "## (b) fPC (1000 samples) against the DMP",
        "## (c) The arm on the daily-living tasks",
        "Kruskal–Wallis",
        "| 1 | mean jerk (m/s³) |",
        "(exact)",
        "![sampling density](figures/density.svg)",
    ] {
        assert!(report.contains(part), "{part} missing from:\n{report}");
    }
    // The statistics are computed, not left blank.
    assert!(report.matches("H = ").count() >= 6, "{report}");
    // The raw results: every plan and run.
    let density = csv_rows(&out.join("density.csv"));
    assert_eq!(density.len(), 4 * 20 * 3);
    let comparison = csv_rows(&out.join("comparison.csv"));
    assert_eq!(comparison.len(), 4 * 20 * 2);
    let arm = csv_rows(&out.join("arm.csv"));
    assert_eq!(arm.len(), 10);
    assert!(arm.iter().filter(|r| r["planner"] == "fpc").all(|r| r["status"] == "ok"), "{arm:?}");
    // The report's table rows agree with the CSV: class 1 at 10 samples.
    let class1: Vec<_> = density.iter().filter(|r| r["class"] == "1" && r["samples"] == "10").collect();
    let failed = class1.iter().filter(|r| r["status"] != "ok").count();
    assert!(report.contains(&format!("| 1 | 10 | 20 | {failed} |")), "{report}");

    // Figures: valid SVG and PNG, of the data.
    for name in ["density", "speed_profiles", "paths", "jerk", "arm_joints"] {
        let svg = std::fs::read_to_string(out.join("figures").join(format!("{name}.svg"))).unwrap();
        assert!(!svg_polylines(&svg).is_empty() || name == "jerk", "{name}");
        let png = std::fs::File::open(out.join("figures").join(format!("{name}.png"))).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(png)).read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert!(info.width >= 500 && info.height >= 400, "{name}: {}×{}", info.width, info.height);
        // The first series' colour is drawn (not a blank canvas).
        let blue = pixels.chunks(3).filter(|p| p == &[31, 119, 180]).count();
        assert!(blue > 200, "{name}: {blue} pixels of the first series");
    }
    // The failure-rate lines are the CSV's failure rates: affine in the rate vertically and
    // in log N horizontally, one map for all four classes.
    let svg = std::fs::read_to_string(out.join("figures/density.svg")).unwrap();
    let lines: Vec<Vec<(f64, f64)>> = svg_polylines(&svg).into_iter().filter(|l| l.len() == 3).collect();
    assert!(lines.len() >= 8, "4 failure-rate and 4 time lines: {}", lines.len());
    let (mut rates, mut ys, mut logs, mut xs) = (vec![], vec![], vec![], vec![]);
    for (class, line) in (1..=4).zip(&lines[..4]) {
        for (samples, (x, y)) in [10, 100, 1000].iter().zip(line) {
            let rows: Vec<_> = density
                .iter()
                .filter(|r| r["class"] == class.to_string() && r["samples"] == samples.to_string())
                .collect();
            let failed = rows.iter().filter(|r| r["status"] != "ok").count();
            rates.push(100.0 * failed as f64 / rows.len() as f64);
            ys.push(*y);
            logs.push(f64::from(*samples).log10());
            xs.push(*x);
        }
    }
    assert!(affine_error(&logs, &xs) <= 1.0, "{xs:?}");
    if rates.iter().any(|r| *r != rates[0]) {
        assert!(affine_error(&rates, &ys) <= 1.0, "{rates:?} {ys:?}");
    }
}

#[test]
fn eval_refuses_bad_arguments_before_running() {
    let dir = scratch_dir("eval-refused");
    for (args, expected) in [
        (vec!["--jobs", "0"], "--jobs 0 is not accepted"),
        (vec!["--tasks", "/nonexistent/tasks"], "/nonexistent/tasks: the daily-living tasks"),
        (vec!["--basis", "/nonexistent/basis.mat"], "/nonexistent/basis.mat"),
    ] {
        let (output, stdout, stderr) = run(artifacts()
            .command()
            .current_dir(workspace_root())
            .args(["eval", "--quick", "--out"])
            .arg(dir.join("out"))
            .args(&args));
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stdout}{stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!dir.join("out/report.md").exists());
    }
}
