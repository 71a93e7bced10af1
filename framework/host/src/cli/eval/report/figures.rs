//! The evaluation's figures, drawn from the gathered results as SVG and PNG.

use std::collections::BTreeMap;
use std::path::Path;

use humotion_plot::eval::{
    BoxFigure, BoxGroup, DensityFigure, DensityLine, JointsFigure, PathPanel, PathsFigure, SpeedProfileFigure,
};
use humotion_plot::panel::Series;
use humotion_scenes::SceneClass;
use humotion_sdk::PlanRequest;

use super::{CLEARANCE, Design, PlanRow, float, median, successful};
use crate::cli::Failure;

/// The pointwise median of `profiles`.
fn median_profile(profiles: &[Vec<f64>]) -> Vec<(f64, f64)> {
    (0..=100)
        .map(|i| (i as f64 / 100.0, median(&profiles.iter().map(|p| p[i]).collect::<Vec<_>>())))
        .collect()
}

/// The basis mean trajectory's speed profile (positions' mean functions, differenced).
fn basis_profile(basis: Option<&Path>) -> Result<Vec<(f64, f64)>, Failure> {
    let basis = match basis {
        Some(path) => humotion_basis::Basis::load(path).map_err(|e| Failure::input(e.to_string()))?,
        None => humotion_basis::Basis::embedded_default().map_err(|e| Failure::input(e.to_string()))?,
    };
    let n = basis.samples();
    let speed: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (0..3.min(basis.dof_count()))
                .map(|d| {
                    let f = &basis.dof(d).functions[0];
                    ((f[b] - f[a]) / (b - a) as f64).powi(2)
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let peak = speed.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    Ok(speed.iter().enumerate().map(|(k, s)| (k as f64 / (n - 1).max(1) as f64, s / peak)).collect())
}

/// Writes the five figures into `figures` (SVG and PNG each); returns their names.
#[allow(clippy::too_many_arguments)]
pub(super) fn write(
    figures: &Path,
    design: &Design,
    scenes: &[Vec<PlanRequest>],
    plans: &[PlanRow],
    profiles: &BTreeMap<&'static str, Vec<Vec<f64>>>,
    example_paths: &BTreeMap<(u32, &'static str), Vec<(f64, f64)>>,
    arm_joints: &BTreeMap<&'static str, Vec<BTreeMap<String, String>>>,
    basis: Option<&Path>,
) -> Result<Vec<String>, Failure> {
    let mut figure_files = Vec::new();
    let mut save = |name: &str,
                    svg: Result<String, humotion_plot::PlotError>,
                    png: Result<Vec<u8>, humotion_plot::PlotError>| {
        let svg = svg.map_err(|e| Failure::input(format!("figure {name}: {e}")))?;
        let png = png.map_err(|e| Failure::input(format!("figure {name}: {e}")))?;
        crate::cli::write_file(&figures.join(format!("{name}.svg")), svg.as_bytes())?;
        crate::cli::write_file(&figures.join(format!("{name}.png")), &png)?;
        figure_files.push(name.to_owned());
        Ok::<(), Failure>(())
    };
    let density_figure = DensityFigure {
        lines: SceneClass::ALL
            .iter()
            .map(|class| DensityLine {
                label: class.label(),
                points: design
                    .samples
                    .iter()
                    .map(|n| {
                        let rows: Vec<&PlanRow> = plans
                            .iter()
                            .filter(|p| p.planner == "fpc" && p.class == *class && p.samples == *n)
                            .collect();
                        let failed = rows.iter().filter(|p| !p.ok).count();
                        let times: Vec<f64> = rows.iter().filter(|p| p.ok).map(|p| p.plan_us).collect();
                        (*n as f64, 100.0 * failed as f64 / rows.len().max(1) as f64, median(&times))
                    })
                    .collect(),
            })
            .collect(),
    };
    save("density", humotion_plot::to_svg(&density_figure), humotion_plot::to_png(&density_figure))?;
    let mut speed = vec![Series::new("basis mean", basis_profile(basis)?)];
    for (planner, label) in [("fpc", "fPC (median)"), ("dmp", "DMP (median)")] {
        if let Some(p) = profiles.get(planner).filter(|p| !p.is_empty()) {
            speed.push(Series::new(label, median_profile(p)));
        }
    }
    let speed_figure =
        SpeedProfileFigure { caption: "normalised speed profiles (all classes)".into(), profiles: speed };
    save("speed_profiles", humotion_plot::to_svg(&speed_figure), humotion_plot::to_png(&speed_figure))?;
    let paths_figure = PathsFigure {
        panels: SceneClass::ALL
            .iter()
            .map(|class| {
                let scene = &scenes[*class as usize - 1][0];
                let paths = ["fpc", "dmp"]
                    .iter()
                    .filter_map(|p| {
                        example_paths
                            .get(&(*class as u32, *p))
                            .map(|path| Series::new(if *p == "fpc" { "fPC" } else { "DMP" }, path.clone()))
                    })
                    .collect();
                PathPanel {
                    caption: format!("{}, scene c{}-0000, from above", class.label(), *class as u32),
                    obstacles: scene.obstacles.clone(),
                    clearance: CLEARANCE,
                    paths,
                    start: (scene.start.position[0], scene.start.position[1]),
                    goal: (scene.goal.position[0], scene.goal.position[1]),
                }
            })
            .collect(),
    };
    save("paths", humotion_plot::to_svg(&paths_figure), humotion_plot::to_png(&paths_figure))?;
    let jerk_figure = BoxFigure {
        caption: "mean jerk of the plans".into(),
        y_label: "mean jerk (m/s³)".into(),
        groups: SceneClass::ALL
            .iter()
            .map(|class| BoxGroup {
                label: format!("class {}", *class as u32),
                boxes: vec![
                    ("fPC".into(), successful(plans, design, *class, "fpc", &|p| p.jerk)),
                    ("DMP".into(), successful(plans, design, *class, "dmp", &|p| p.jerk)),
                ],
            })
            .collect(),
    };
    save("jerk", humotion_plot::to_svg(&jerk_figure), humotion_plot::to_png(&jerk_figure))?;
    let chain = humotion_model::human_arm();
    let joint_panels: Vec<(String, Vec<Series>)> = ["fpc", "dmp"]
        .iter()
        .filter_map(|planner| {
            let rows = arm_joints.get(planner)?;
            let joints = chain
                .joints()
                .iter()
                .map(|j| {
                    let column = format!("q_{}", j.name);
                    let points = rows
                        .iter()
                        .step_by(5)
                        .map(|r| (float(r, "t"), (float(r, &column) - j.lower) / (j.upper - j.lower)))
                        .collect();
                    Series::new(&j.name, points)
                })
                .collect();
            let task = design.tasks[0].file_stem().map_or(String::new(), |s| s.to_string_lossy().into());
            Some((format!("{task}, planned by {}", if *planner == "fpc" { "fPC" } else { "DMP" }), joints))
        })
        .collect();
    let joints_figure = JointsFigure { panels: joint_panels };
    save("arm_joints", humotion_plot::to_svg(&joints_figure), humotion_plot::to_png(&joints_figure))?;

    Ok(figure_files)
}
