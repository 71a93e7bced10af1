//! The figure of a simulated arm run: where the hand went against its reference, the joints
//! against their limits, the links' clearance and the hand's tracking error.

use humotion_sdk::Obstacle;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::panel::{self, Marker, Series};
use crate::render::Figure;
use crate::{PANEL_HEIGHT, PANEL_WIDTH, PlotError};

/// One joint's positions over a run, with its limits.
#[derive(Debug, Clone, Copy)]
pub struct JointTrace<'a> {
    /// The joint's name.
    pub name: &'a str,
    /// Lower and upper limit (rad or m; infinite for none).
    pub limits: (f64, f64),
    /// Its position at each of the figure's times.
    pub positions: &'a [f64],
}

/// One link's clearance over a run.
#[derive(Debug, Clone, Copy)]
pub struct LinkTrace<'a> {
    /// The link's (capsule's) name.
    pub name: &'a str,
    /// Its signed distance from the nearest obstacle surface at each time (m).
    pub clearance: &'a [f64],
}

/// A simulated run.
#[derive(Debug, Clone, Copy)]
pub struct SimFigure<'a> {
    /// The figure's title.
    pub title: &'a str,
    /// The times of the recorded steps (s).
    pub times: &'a [f64],
    /// The simulated hand's position at each time (m).
    pub hand: &'a [[f64; 3]],
    /// The reference the controller tracked at each time (m).
    pub reference: &'a [[f64; 3]],
    /// The joints.
    pub joints: &'a [JointTrace<'a>],
    /// The links checked against obstacles (empty without obstacles).
    pub links: &'a [LinkTrace<'a>],
    /// The scene's obstacles, where they are at t = 0.
    pub obstacles: &'a [Obstacle],
    /// How they move (empty: they stand still, else one per obstacle): moving ones are
    /// outlined where they are at t = 0, with the path of their reference point.
    pub motions: &'a [humotion_sdk::ObstacleMotion],
    /// Clearance the plan kept between hand and obstacles (m), drawn around them.
    pub hand_clearance: f64,
    /// Clearance planned for the links (m; 0 for none), drawn on the links' panel.
    pub link_clearance: f64,
}

/// Draws `figure` as an SVG document: the hand's path and its reference from above, the
/// side and the front; the joints' positions within their ranges (0 at the lower limit, 1
/// at the upper); each link's clearance; and the hand's distance from its reference.
pub fn sim_svg(figure: &SimFigure<'_>) -> Result<String, PlotError> {
    let n = figure.times.len();
    if n < 2 {
        return Err(PlotError::Data(format!("{n} recorded steps; a run needs 2 or more")));
    }
    let lengths_agree = figure.hand.len() == n
        && figure.reference.len() == n
        && figure.joints.iter().all(|j| j.positions.len() == n)
        && figure.links.iter().all(|l| l.clearance.len() == n);
    if !lengths_agree {
        return Err(PlotError::Data(format!("every trace needs one value for each of the {n} times")));
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(figure.times)
        || figure.hand.iter().chain(figure.reference).any(|p| !finite(p))
        || figure.joints.iter().any(|j| !finite(j.positions))
    {
        return Err(PlotError::Data("a time, hand position or joint position is not finite".into()));
    }
    crate::to_svg(&SimDrawing { figure })
}

/// `figure` (checked) as something to draw.
struct SimDrawing<'f, 'a> {
    figure: &'f SimFigure<'a>,
}

impl Figure for SimDrawing<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (3 * PANEL_WIDTH, 2 * PANEL_HEIGHT + 40)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let figure = self.figure;
        let n = figure.times.len();
        let root = root.titled(figure.title, ("sans-serif", 22))?;
        let panels = root.split_evenly((2, 3));
        let (start, goal) = (figure.reference[0], figure.reference[n - 1]);
        let tracks = panel::moving_tracks(figure.obstacles, figure.motions, figure.times);
        for (area, (axes, caption)) in panels.iter().zip([
            ((0, 1), "hand from above (x–y)"),
            ((0, 2), "hand from the side (x–z)"),
            ((1, 2), "hand from the front (y–z)"),
        ]) {
            let project = |p: &[f64; 3]| (p[axes.0], p[axes.1]);
            let mut paths = vec![
                Series::new("arm's hand", figure.hand.iter().map(project).collect()),
                Series::new("reference", figure.reference.iter().map(project).collect()),
            ];
            paths.extend(
                tracks.iter().map(|(name, track)| Series::new(name, track.iter().map(project).collect())),
            );
            panel::projection(
                area,
                caption,
                axes,
                &paths,
                figure.obstacles,
                figure.hand_clearance,
                &[Marker::start(project(&start)), Marker::goal(project(&goal))],
            )?;
        }
        let over_time =
            |values: &mut dyn Iterator<Item = f64>| figure.times.iter().copied().zip(values).collect();
        let joints: Vec<Series> = figure
            .joints
            .iter()
            .filter(|j| j.limits.0.is_finite() && j.limits.1.is_finite() && j.limits.1 > j.limits.0)
            .map(|j| {
                let (lo, hi) = j.limits;
                Series::new(j.name, over_time(&mut j.positions.iter().map(|q| (q - lo) / (hi - lo))))
            })
            .collect();
        if joints.is_empty() {
            panel::note(&panels[3], "joints within their limits", "no joint has finite limits")
        } else {
            panel::over_time(
                &panels[3],
                "joints within their limits",
                "position in range (0 = lower, 1 = upper limit)",
                &joints,
                &[],
                &[("limit", 0.0), ("limit", 1.0)],
            )
        }?;
        if figure.links.is_empty() {
            panel::note(&panels[4], "link clearance", "no obstacles")?;
        } else {
            let links: Vec<Series> = figure
                .links
                .iter()
                .map(|l| Series::new(l.name, over_time(&mut l.clearance.iter().copied())))
                .collect();
            let planned = format!("planned ({} m)", figure.link_clearance);
            let levels = [(planned.as_str(), figure.link_clearance), ("surface (0 m)", 0.0)];
            panel::over_time(
                &panels[4],
                "link clearance from the nearest obstacle",
                "clearance (m)",
                &links,
                &[],
                if figure.link_clearance > 0.0 { &levels } else { &levels[1..] },
            )?;
        }
        let error = figure.hand.iter().zip(figure.reference).map(|(h, r)| {
            1e3 * ((h[0] - r[0]).powi(2) + (h[1] - r[1]).powi(2) + (h[2] - r[2]).powi(2)).sqrt()
        });
        panel::over_time(
            &panels[5],
            "hand's distance from the reference",
            "tracking error (mm)",
            &[Series::new("|hand − reference|", over_time(&mut error.into_iter()))],
            &[],
            &[],
        )?;
        Ok(())
    }
}
