//! The figures of `humotion eval`: sampling density, speed profiles, example paths, jerk
//! distributions and an arm's joints, each a [`Figure`] drawn as SVG and PNG.

use humotion_sdk::Obstacle;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::COLOURS;
use crate::panel::{self, Marker, Series};
use crate::render::Figure;

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// One class's line of the sampling-density figure.
#[derive(Debug, Clone, PartialEq)]
pub struct DensityLine {
    /// Legend label (the class).
    pub label: String,
    /// (samples, failure rate in %, median planning time in µs) per sampling density.
    pub points: Vec<(f64, f64, f64)>,
}

/// Failure rate and planning time against the number of via-point samples (paper Fig. 1).
#[derive(Debug, Clone, PartialEq)]
pub struct DensityFigure {
    /// One line per obstacle class.
    pub lines: Vec<DensityLine>,
}

impl Figure for DensityFigure {
    fn size(&self) -> (u32, u32) {
        (1100, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        let panels = root.split_evenly((1, 2));
        let samples = || self.lines.iter().flat_map(|l| l.points.iter().map(|p| p.0));
        let (n0, n1) = samples().fold((f64::INFINITY, 0.0_f64), |(lo, hi), n| (lo.min(n), hi.max(n)));
        let (n0, n1) = (n0.max(1.0) / 1.5, n1.max(1.0) * 1.5);
        let worst = self.lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)).fold(0.0_f64, f64::max);
        let mut chart = ChartBuilder::on(&panels[0])
            .caption("failure rate", ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d((n0..n1).log_scale(), 0.0..(worst * 1.1).max(1.0))?;
        chart
            .configure_mesh()
            .x_desc("via-point samples")
            .y_desc("failed plans (%)")
            .light_line_style(WHITE)
            .draw()?;
        for (i, line) in self.lines.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(line.points.iter().map(|p| (p.0, p.1)), colour.stroke_width(2)))?
                .label(line.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            chart.draw_series(line.points.iter().map(|p| Circle::new((p.0, p.1), 3, colour.filled())))?;
        }
        panel::legend_at(&mut chart, SeriesLabelPosition::UpperRight)?;
        let times = || {
            self.lines.iter().flat_map(|l| l.points.iter().map(|p| p.2)).filter(|t| t.is_finite() && *t > 0.0)
        };
        let (t0, t1) = times().fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| (lo.min(t), hi.max(t)));
        let (t0, t1) = if t0 <= t1 { (t0 / 1.5, t1 * 1.5) } else { (1.0, 10.0) };
        let mut chart = ChartBuilder::on(&panels[1])
            .caption("planning time", ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d((n0..n1).log_scale(), (t0..t1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("via-point samples")
            .y_desc("median planning time (µs)")
            .light_line_style(WHITE)
            .draw()?;
        for (i, line) in self.lines.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let points: Vec<(f64, f64)> =
                line.points.iter().filter(|p| p.2.is_finite() && p.2 > 0.0).map(|p| (p.0, p.2)).collect();
            chart
                .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))?
                .label(line.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            chart.draw_series(points.iter().map(|p| Circle::new(*p, 3, colour.filled())))?;
        }
        panel::legend_at(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    }
}

/// Speed profiles on normalised axes: time over the duration, speed over its peak.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfileFigure {
    /// The caption.
    pub caption: String,
    /// The profiles (labelled).
    pub profiles: Vec<Series>,
}

impl Figure for SpeedProfileFigure {
    fn size(&self) -> (u32, u32) {
        (640, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        panel::against(root, &self.caption, "time / duration", "speed / peak speed", &self.profiles, &[], &[])
    }
}

/// One panel of [`PathsFigure`]: an example scene seen from above.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPanel {
    /// The panel's caption (the class and scene).
    pub caption: String,
    /// The scene's obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Clearance the planners kept (m).
    pub clearance: f64,
    /// The planners' paths, projected on x–y.
    pub paths: Vec<Series>,
    /// Start and goal (x, y).
    pub start: (f64, f64),
    /// The goal.
    pub goal: (f64, f64),
}

/// Example paths, one panel per class.
#[derive(Debug, Clone, PartialEq)]
pub struct PathsFigure {
    /// The panels, drawn side by side (two rows of two for four).
    pub panels: Vec<PathPanel>,
}

impl Figure for PathsFigure {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(2).max(1) as u32;
        (1040, 460 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        let areas = root.split_evenly((self.panels.len().div_ceil(2).max(1), 2));
        for (area, p) in areas.iter().zip(&self.panels) {
            panel::projection(
                area,
                &p.caption,
                (0, 1),
                &p.paths,
                &p.obstacles,
                p.clearance,
                &[Marker::start(p.start), Marker::goal(p.goal)],
            )?;
        }
        Ok(())
    }
}

/// One group of boxes in [`BoxFigure`]: a class, with one box per planner.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxGroup {
    /// The group's label.
    pub label: String,
    /// (planner, values) per box.
    pub boxes: Vec<(String, Vec<f64>)>,
}

/// Distributions as box plots: the box from the first to the third quartile, the median
/// across it, whiskers to the 5th and 95th percentiles; on a log scale.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxFigure {
    /// The caption.
    pub caption: String,
    /// The quantity and its unit.
    pub y_label: String,
    /// The groups, left to right.
    pub groups: Vec<BoxGroup>,
}

/// The `q`-quantile of sorted `values` (linear between order statistics).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let position = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, fraction) = (position.floor() as usize, position.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + fraction * (next - sorted[i])
}

impl Figure for BoxFigure {
    fn size(&self) -> (u32, u32) {
        (160 + 180 * self.groups.len() as u32, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        let positive = || {
            self.groups
                .iter()
                .flat_map(|g| g.boxes.iter().flat_map(|b| b.1.iter().copied()))
                .filter(|v| v.is_finite() && *v > 0.0)
        };
        let (lo, hi) = positive().fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (lo, hi) = if lo <= hi { (lo / 1.5, hi * 1.5) } else { (0.1, 10.0) };
        let groups = self.groups.len().max(1) as f64;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.caption, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..groups, (lo..hi).log_scale())?;
        let labels: Vec<String> = self.groups.iter().map(|g| g.label.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(self.groups.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - x.floor() - 0.5).abs() < 0.26 {
                    labels.get(i).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(self.y_label.as_str())
            .light_line_style(WHITE)
            .draw()?;
        let mut legend_done = vec![false; COLOURS.len()];
        for (g, group) in self.groups.iter().enumerate() {
            let width = 0.8 / group.boxes.len().max(1) as f64;
            for (b, (planner, values)) in group.boxes.iter().enumerate() {
                let mut sorted: Vec<f64> =
                    values.iter().copied().filter(|v| v.is_finite() && *v > 0.0).collect();
                if sorted.is_empty() {
                    continue;
                }
                sorted.sort_by(f64::total_cmp);
                let q = |p: f64| quantile(&sorted, p);
                let colour = COLOURS[b % COLOURS.len()];
                let left = g as f64 + 0.1 + b as f64 * width + 0.1 * width;
                let right = left + 0.8 * width;
                let middle = 0.5 * (left + right);
                let drawn = chart.draw_series(std::iter::once(Rectangle::new(
                    [(left, q(0.25)), (right, q(0.75))],
                    colour.mix(0.35).filled(),
                )))?;
                if !legend_done[b] {
                    legend_done[b] = true;
                    drawn.label(planner.as_str()).legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.mix(0.35).filled())
                    });
                }
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(left, q(0.5)), (right, q(0.5))],
                    colour.stroke_width(2),
                )))?;
                for (from, to) in [(0.05, 0.25), (0.75, 0.95)] {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(middle, q(from)), (middle, q(to))],
                        colour.stroke_width(1),
                    )))?;
                }
            }
        }
        panel::legend_at(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

/// Joint positions over time in panels side by side (one per run), each joint within its
/// range (0 = lower limit, 1 = upper).
#[derive(Debug, Clone, PartialEq)]
pub struct JointsFigure {
    /// (caption, joints) per panel; each joint's points are (t, position in its range).
    pub panels: Vec<(String, Vec<Series>)>,
}

impl Figure for JointsFigure {
    fn size(&self) -> (u32, u32) {
        (560 * self.panels.len().max(1) as u32, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (area, (caption, joints)) in areas.iter().zip(&self.panels) {
            panel::over_time(
                area,
                caption,
                "position in range (0 = lower, 1 = upper limit)",
                joints,
                &[],
                &[("limit", 0.0), ("limit", 1.0)],
            )?;
        }
        Ok(())
    }
}
