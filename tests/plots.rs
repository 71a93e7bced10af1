//! `humotion plan --plot`: the figure is well-formed SVG (read back by roxmltree, an XML
//! parser we did not write) and its lines are the plan's data, compared point by point with
//! the CSV the same run writes.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use humotion_tests::{ARM_REACH, artifacts, run, scratch_dir, svg_polylines};

/// A 5 s reach around a sphere: the fPC planner needs a via point.
const AROUND: &str = r#"[planner]
plugin = "fpc"
[planner.params]
samples = 300
clearance = 0.1
seed = 7
[task]
start = [-0.30, 0.50, 0.30]
goal = [0.30, -0.50, -0.30]
duration = 5.0
rate_hz = 100
[[obstacles]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.15
[[obstacles]]
shape = "box"
center = [0.4, 0.3, 0.0]
half_extents = [0.05, 0.1, 0.2]
rotation = [0.0, 0.0, 0.5]
"#;

/// Rows of the trajectory CSV, header skipped.
fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// The affine map from `data` to `pixels` fitted on the extreme data values, and the largest
/// distance (px) of any drawn point from it; the map's scale (px per unit).
fn affine_fit(data: &[f64], pixels: &[f64]) -> (f64, f64) {
    let (lo, hi) = (0..data.len()).fold((0, 0), |(lo, hi), i| {
        (if data[i] < data[lo] { i } else { lo }, if data[i] > data[hi] { i } else { hi })
    });
    let scale = (pixels[hi] - pixels[lo]) / (data[hi] - data[lo]);
    let worst = data
        .iter()
        .zip(pixels)
        .map(|(d, p)| (pixels[lo] + scale * (d - data[lo]) - p).abs())
        .fold(0.0, f64::max);
    (scale, worst)
}

#[test]
fn a_plans_figure_draws_its_path_profiles_and_clearance_from_the_data() {
    let dir = scratch_dir("plot-plan");
    let config = dir.join("around.toml");
    std::fs::write(&config, AROUND).unwrap();
    let (svg, csv) = (dir.join("plan.svg"), dir.join("plan.csv"));
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv).arg("--plot").arg(&svg));
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains(&format!("drew the plan to {}", svg.display())), "{stderr}");
    let data = rows(&csv);
    let text = std::fs::read_to_string(&svg).unwrap();
    for caption in ["path from above (x–y)", "speed", "clearance from the nearest obstacle", "via point"] {
        assert!(text.contains(caption), "{caption}");
    }
    // The lines of one point per sample: three projections, speed, acceleration, clearance.
    let lines: Vec<Vec<(f64, f64)>> =
        svg_polylines(&text).into_iter().filter(|l| l.len() == data.len()).collect();
    assert_eq!(lines.len(), 6, "{} samples", data.len());
    let column = |c: usize| data.iter().map(|r| r[c]).collect::<Vec<f64>>();
    let (t, x, y, z) = (column(0), column(1), column(2), column(3));
    for (line, (a, b)) in lines[..3].iter().zip([(&x, &y), (&x, &z), (&y, &z)]) {
        let (px, py): (Vec<f64>, Vec<f64>) = line.iter().copied().unzip();
        let (scale_x, off_x) = affine_fit(a, &px);
        let (scale_y, off_y) = affine_fit(b, &py);
        // Pixels are whole numbers: every point within a pixel of the data's place.
        assert!(off_x <= 1.0 && off_y <= 1.0, "{off_x} {off_y} px");
        // One scale on both axes (y grows downwards in SVG), so that a sphere looks round.
        assert!((scale_x + scale_y).abs() / scale_x.abs() < 0.02, "{scale_x} vs {scale_y} px/m");
    }
    let speed: Vec<f64> = data.iter().map(|r| (r[4] * r[4] + r[5] * r[5] + r[6] * r[6]).sqrt()).collect();
    let (pt, pv): (Vec<f64>, Vec<f64>) = lines[3].iter().copied().unzip();
    assert!(affine_fit(&t, &pt).1 <= 1.0 && affine_fit(&speed, &pv).1 <= 1.0);
}

#[test]
fn a_moving_obstacles_path_is_drawn_and_the_clearance_is_from_where_it_is() {
    let dir = scratch_dir("plot-moving");
    let config = dir.join("crossing.toml");
    // A ball crossing a 2 s reach at 0.4 m/s.
    let scene = r#"[planner]
plugin = "fpc"
[planner.params]
samples = 300
clearance = 0.05
seed = 7
[task]
start = [-0.30, 0.30, 0.0]
goal = [0.30, 0.30, 0.0]
duration = 2.0
rate_hz = 100
[[obstacles]]
shape = "sphere"
center = [0.0, 0.7, 0.0]
radius = 0.08
velocity = [0.0, -0.4, 0.0]
"#;
    std::fs::write(&config, scene).unwrap();
    let (svg, csv) = (dir.join("plan.svg"), dir.join("plan.csv"));
    let (output, _, stderr) =
        run(artifacts().command().arg("plan").arg(&config).arg("--out").arg(&csv).arg("--plot").arg(&svg));
    assert!(output.status.success(), "{stderr}");
    let data = rows(&csv);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("obstacles[0], drawn at t = 0, moves"), "the legend names the moving ball");
    // One point per sample: three projections of the hand and three of the ball's path,
    // speed, acceleration, clearance.
    let lines: Vec<Vec<(f64, f64)>> =
        svg_polylines(&text).into_iter().filter(|l| l.len() == data.len()).collect();
    assert_eq!(lines.len(), 9, "{} samples", data.len());
    // The ball's path from above: x stays 0, y falls 0.4 m/s, on the hand's scale.
    let (hand, ball) = (&lines[0], &lines[1]);
    let (hx, hy): (Vec<f64>, Vec<f64>) = hand.iter().copied().unzip();
    let (scale_x, _) = affine_fit(&data.iter().map(|r| r[1]).collect::<Vec<_>>(), &hx);
    let (scale_y, _) = affine_fit(&data.iter().map(|r| r[2]).collect::<Vec<_>>(), &hy);
    let ball_y: Vec<f64> = data.iter().map(|r| 0.7 - 0.4 * r[0]).collect();
    let (by, bx): (Vec<f64>, Vec<f64>) =
        (ball.iter().map(|p| p.1).collect(), ball.iter().map(|p| p.0).collect());
    assert!(bx.iter().all(|x| (x - bx[0]).abs() <= 1.0), "the ball's x stays put");
    let (ball_scale, off) = affine_fit(&ball_y, &by);
    assert!(
        off <= 1.0 && (ball_scale - scale_y).abs() / scale_y.abs() < 0.02,
        "{ball_scale} vs {scale_y} ({scale_x})"
    );
    // The clearance line is the distance from the ball where it is at each sample.
    let clearance: Vec<f64> = data
        .iter()
        .map(|r| ((r[1]).powi(2) + (r[2] - (0.7 - 0.4 * r[0])).powi(2) + r[3].powi(2)).sqrt() - 0.08)
        .collect();
    let (_, pv): (Vec<f64>, Vec<f64>) = lines[8].iter().copied().unzip();
    assert!(affine_fit(&clearance, &pv).1 <= 1.0, "the clearance drawn is not from the moving ball");
    assert!(clearance.iter().all(|c| *c >= 0.05 - 1e-9));
}

#[test]
fn a_figure_that_is_not_svg_is_refused_before_planning() {
    let dir = scratch_dir("plot-refused");
    let config = dir.join("around.toml");
    std::fs::write(&config, AROUND).unwrap();
    let png = dir.join("plan.png");
    let (output, stdout, stderr) =
        run(artifacts().command().arg("plan").arg(&config).arg("--plot").arg(&png));
    assert_eq!(output.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stderr.contains(&format!("{}: figures are written as SVG", png.display())), "{stderr}");
    assert!(stdout.is_empty() && !png.exists(), "nothing planned, nothing written: {stdout}");
}

/// The sim tests' reach with a sphere where the upper arm passes (as in tests/sim.rs).
fn arm_run() -> String {
    format!("{ARM_REACH}[[obstacles]]\nshape = \"sphere\"\ncenter = [0.12, -0.27, -0.10]\nradius = 0.03\n")
}

#[test]
fn a_runs_figure_draws_the_hand_the_joints_and_the_links_from_the_run() {
    let dir = scratch_dir("plot-sim");
    let config = dir.join("arm.toml");
    std::fs::write(&config, arm_run()).unwrap();
    let (svg, out) = (dir.join("run.svg"), dir.join("out"));
    let (output, stdout, stderr) =
        run(artifacts().command().arg("sim").arg(&config).arg("--out").arg(&out).arg("--plot").arg(&svg));
    assert!(output.status.success(), "{stdout}{stderr}");
    assert!(stderr.contains(&format!("drew the run to {}", svg.display())), "{stderr}");
    let csv = std::fs::read_to_string(out.join("arm.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let all = rows(&out.join("arm.csv"));
    // 3501 steps, every second one drawn.
    let drawn: Vec<&Vec<f64>> = all.iter().step_by(2).collect();
    let text = std::fs::read_to_string(&svg).unwrap();
    for caption in
        ["hand from above (x–y)", "joints within their limits", "link clearance", "shoulder_rotation"]
    {
        assert!(text.contains(caption), "{caption}");
    }
    let lines: Vec<Vec<(f64, f64)>> =
        svg_polylines(&text).into_iter().filter(|l| l.len() == drawn.len()).collect();
    // Hand and reference in three projections, 7 joints, 3 links, the tracking error.
    assert_eq!(lines.len(), 6 + 7 + 3 + 1, "{} drawn steps of {}", drawn.len(), all.len());
    let column = |name: &str| {
        let c = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name}"));
        drawn.iter().map(|r| r[c]).collect::<Vec<f64>>()
    };
    let (px, py): (Vec<f64>, Vec<f64>) = lines[0].iter().copied().unzip();
    assert!(affine_fit(&column("hand_x"), &px).1 <= 1.0 && affine_fit(&column("hand_y"), &py).1 <= 1.0);
    // The joints' lines are their positions (rescaled to their ranges): affine in q.
    for (j, name) in ["shoulder_flexion", "shoulder_abduction", "shoulder_rotation"].iter().enumerate() {
        let (pt, pq): (Vec<f64>, Vec<f64>) = lines[6 + j].iter().copied().unzip();
        assert!(affine_fit(&column("t"), &pt).1 <= 1.0);
        assert!(affine_fit(&column(&format!("q_{name}")), &pq).1 <= 1.0, "{name}");
    }
    let (_, pd): (Vec<f64>, Vec<f64>) = lines[13].iter().copied().unzip();
    assert!(affine_fit(&column("d_upper_arm_0"), &pd).1 <= 1.0);
}

#[test]
fn sim_refuses_a_figure_that_is_not_svg_and_one_with_subscribe() {
    let dir = scratch_dir("plot-sim-refused");
    let config = dir.join("arm.toml");
    std::fs::write(&config, arm_run()).unwrap();
    let (output, _, stderr) =
        run(artifacts().command().arg("sim").arg(&config).arg("--plot").arg(dir.join("run.pdf")));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("figures are written as SVG"), "{stderr}");
    let (output, _, stderr) = run(artifacts()
        .command()
        .arg("sim")
        .arg(&config)
        .args(["--subscribe", "humotion/tests/plot", "--plot"])
        .arg(dir.join("run.svg")));
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--plot") && stderr.contains("--subscribe"), "{stderr}");
}
