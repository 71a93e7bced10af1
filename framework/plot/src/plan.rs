//! The figure of a planned trajectory.

use humotion_geometry::ObstacleSet;
use humotion_sdk::{Obstacle, ObstacleMotion, Sample, ViaPoint};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::panel::{self, Marker, Series};
use crate::render::Figure;
use crate::{PANEL_HEIGHT, PANEL_WIDTH, PlotError};

/// A planned trajectory and what it was planned around.
#[derive(Debug, Clone, Copy)]
pub struct PlanFigure<'a> {
    /// The figure's title (the planner and the configuration, say).
    pub title: &'a str,
    /// The trajectory's samples.
    pub samples: &'a [Sample],
    /// 3 (hand position) or 6 (position and roll, pitch, yaw).
    pub dof_count: usize,
    /// The obstacles of the request, where they are at t = 0.
    pub obstacles: &'a [Obstacle],
    /// How they move (empty: they stand still, else one per obstacle). Moving obstacles are
    /// outlined where they are at t = 0, with the path of their reference point over the
    /// motion; the clearance panel takes each where it is at each sample's time.
    pub motions: &'a [ObstacleMotion],
    /// Clearance the plan keeps from obstacle surfaces (m); drawn around each obstacle.
    pub clearance: f64,
    /// Via points of the plan (sampled by the planner or forced by the request).
    pub via_points: &'a [ViaPoint],
}

/// Draws `figure` as an SVG document: a row of path projections (x–y from above,
/// x–z from the side, y–z from the front), a row of profiles (speed, acceleration and
/// clearance against time) and, for 6 DoFs, a row of orientation, angular rate and angular
/// acceleration.
pub fn plan_svg(figure: &PlanFigure<'_>) -> Result<String, PlotError> {
    let data_error = PlotError::Data;
    let samples = figure.samples;
    if samples.len() < 2 {
        return Err(data_error(format!("{} samples; a trajectory needs 2 or more", samples.len())));
    }
    if figure.dof_count != 3 && figure.dof_count != 6 {
        return Err(data_error(format!("{} DoFs; expected 3 or 6", figure.dof_count)));
    }
    let dofs = figure.dof_count;
    if let Some(s) = samples.iter().find(|s| {
        !s.t.is_finite()
            || s.position[..dofs]
                .iter()
                .chain(&s.velocity[..dofs])
                .chain(&s.acceleration[..dofs])
                .any(|v| !v.is_finite())
    }) {
        return Err(data_error(format!("the sample at t = {} s is not finite", s.t)));
    }
    let obstacles = ObstacleSet::new(figure.obstacles).map_err(data_error)?;
    if !figure.motions.is_empty() && figure.motions.len() != figure.obstacles.len() {
        return Err(data_error(format!(
            "{} obstacle motions for {} obstacles",
            figure.motions.len(),
            figure.obstacles.len()
        )));
    }
    let rows = if dofs == 6 { 3 } else { 2 };
    crate::to_svg(&PlanDrawing { figure, obstacles, rows })
}

/// `figure` (checked) as something to draw.
struct PlanDrawing<'f, 'a> {
    figure: &'f PlanFigure<'a>,
    obstacles: ObstacleSet,
    rows: u32,
}

impl Figure for PlanDrawing<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (3 * PANEL_WIDTH, self.rows * PANEL_HEIGHT + 40)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let figure = self.figure;
        let (samples, dofs, obstacles, rows) = (figure.samples, figure.dof_count, &self.obstacles, self.rows);
        let root = root.titled(figure.title, ("sans-serif", 22))?;
        let panels = root.split_evenly((rows as usize, 3));

        let hand: Vec<[f64; 3]> =
            samples.iter().map(|s| [s.position[0], s.position[1], s.position[2]]).collect();
        let (start, goal) = (hand[0], hand[hand.len() - 1]);
        let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
        let tracks = panel::moving_tracks(figure.obstacles, figure.motions, &times);
        for (area, (axes, caption)) in panels.iter().zip([
            ((0, 1), "path from above (x–y)"),
            ((0, 2), "path from the side (x–z)"),
            ((1, 2), "path from the front (y–z)"),
        ]) {
            let project = |p: &[f64; 3]| (p[axes.0], p[axes.1]);
            let mut paths = vec![Series::new("hand", hand.iter().map(project).collect())];
            paths.extend(
                tracks.iter().map(|(name, track)| Series::new(name, track.iter().map(project).collect())),
            );
            let mut markers = vec![Marker::start(project(&start)), Marker::goal(project(&goal))];
            markers.extend(
                figure.via_points.iter().enumerate().map(|(i, v)| Marker::via(project(&v.position), i + 1)),
            );
            panel::projection(area, caption, axes, &paths, figure.obstacles, figure.clearance, &markers)?;
        }

        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let over_time = |f: &dyn Fn(&Sample) -> f64| samples.iter().map(|s| (s.t, f(s))).collect::<Vec<_>>();
        let via_times: Vec<f64> = figure.via_points.iter().map(|v| v.time).collect();
        panel::over_time(
            &panels[3],
            "speed",
            "speed (m/s)",
            &[Series::new("|v|", over_time(&|s| norm(&s.velocity[..3])))],
            &via_times,
            &[],
        )?;
        panel::over_time(
            &panels[4],
            "acceleration",
            "acceleration (m/s²)",
            &[Series::new("|a|", over_time(&|s| norm(&s.acceleration[..3])))],
            &via_times,
            &[],
        )?;
        if obstacles.is_empty() {
            panel::note(&panels[5], "clearance", "no obstacles")?;
        } else {
            let clearance = over_time(&|s| {
                let p = [s.position[0], s.position[1], s.position[2]];
                if figure.motions.is_empty() {
                    return obstacles.signed_distance(p).0;
                }
                // Each obstacle where it is at this sample's time.
                (0..obstacles.len())
                    .map(|o| {
                        let offset = figure.motions[o].offset_at(s.t);
                        obstacles.signed_distance_to(o, std::array::from_fn(|d| p[d] - offset[d]))
                    })
                    .fold(f64::INFINITY, f64::min)
            });
            let required = format!("required ({} m)", figure.clearance);
            let levels = [(required.as_str(), figure.clearance), ("surface (0 m)", 0.0)];
            panel::over_time(
                &panels[5],
                "clearance from the nearest obstacle",
                "clearance (m)",
                &[Series::new("hand", clearance)],
                &via_times,
                if figure.clearance > 0.0 { &levels } else { &levels[1..] },
            )?;
        }
        if dofs == 6 {
            let angle = |i: usize| over_time(&|s| s.position[i]);
            panel::over_time(
                &panels[6],
                "orientation",
                "angle (rad)",
                &[
                    Series::new("roll", angle(3)),
                    Series::new("pitch", angle(4)),
                    Series::new("yaw", angle(5)),
                ],
                &via_times,
                &[],
            )?;
            panel::over_time(
                &panels[7],
                "angular rate",
                "rate of roll, pitch, yaw (rad/s)",
                &[Series::new("|ṙpy|", over_time(&|s| norm(&s.velocity[3..6])))],
                &via_times,
                &[],
            )?;
            panel::over_time(
                &panels[8],
                "angular acceleration",
                "(rad/s²)",
                &[Series::new("|r̈py|", over_time(&|s| norm(&s.acceleration[3..6])))],
                &via_times,
                &[],
            )?;
        }
        Ok(())
    }
}
