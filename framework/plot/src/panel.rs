//! The panels figures are made of: a path projection with obstacles, a quantity against
//! time, and a note where there is nothing to draw. Generic over the plotters backend.

use humotion_sdk::Obstacle;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::COLOURS;
use crate::outline::outline;

/// A named polyline in panel coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y) in the panel's units.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series labelled `label`.
    pub fn new(label: &str, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), points }
    }
}

/// A marked point of a path projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Where (panel units).
    pub at: (f64, f64),
    /// What it marks.
    pub kind: MarkerKind,
}

/// What a [`Marker`] marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// The path's start.
    Start,
    /// The path's goal.
    Goal,
    /// The n-th via point (from 1).
    Via(usize),
}

impl Marker {
    /// The start at `at`.
    pub fn start(at: (f64, f64)) -> Self {
        Self { at, kind: MarkerKind::Start }
    }
    /// The goal at `at`.
    pub fn goal(at: (f64, f64)) -> Self {
        Self { at, kind: MarkerKind::Goal }
    }
    /// Via point `number` at `at`.
    pub fn via(at: (f64, f64), number: usize) -> Self {
        Self { at, kind: MarkerKind::Via(number) }
    }
}

type Result<DB> = std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

const OBSTACLE: RGBColor = RGBColor(110, 110, 110);
/// Margin around a chart, and the room for its axis labels (px).
const MARGIN: u32 = 12;
const X_LABELS: u32 = 36;
const Y_LABELS: u32 = 56;
const AXIS_NAMES: [&str; 3] = ["x (m)", "y (m)", "z (m)"];

/// A range holding `values` with 5 % room on each side (and 1 mm at least).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = (0.05 * (hi - lo)).max(1e-3);
    (lo - pad, hi + pad)
}

/// The plane of coordinates `axes` with `paths`, the obstacles' outlines (filled) and those
/// outlines grown by `clearance` (a line), and `markers`; both axes on one scale.
pub fn projection<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    axes: (usize, usize),
    paths: &[Series],
    obstacles: &[Obstacle],
    clearance: f64,
    markers: &[Marker],
) -> Result<DB> {
    let bodies: Vec<Vec<(f64, f64)>> = obstacles.iter().map(|o| outline(o, axes, 0.0)).collect();
    let grown: Vec<Vec<(f64, f64)>> = if clearance > 0.0 {
        obstacles.iter().map(|o| outline(o, axes, clearance)).collect()
    } else {
        Vec::new()
    };
    let everything = || {
        paths
            .iter()
            .flat_map(|s| s.points.iter())
            .chain(grown.iter().flatten())
            .chain(bodies.iter().flatten())
            .chain(markers.iter().map(|m| &m.at))
    };
    let (x0, x1) = range(everything().map(|p| p.0));
    let (y0, y1) = range(everything().map(|p| p.1));
    // One scale (metres per pixel) on both axes, so that a sphere is drawn round: the range
    // that needs less room is widened about its centre to fill the plotting area.
    let area = area.titled(caption, ("sans-serif", 16))?;
    let (w, h) = area.dim_in_pixel();
    let (plot_w, plot_h) = (
        (f64::from(w) - f64::from(2 * MARGIN + Y_LABELS)).max(1.0),
        (f64::from(h) - f64::from(2 * MARGIN + X_LABELS)).max(1.0),
    );
    let scale = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (half_w, half_h) = (0.5 * scale * plot_w, 0.5 * scale * plot_h);
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(cx - half_w..cx + half_w, cy - half_h..cy + half_h)?;
    chart
        .configure_mesh()
        .x_desc(AXIS_NAMES[axes.0])
        .y_desc(AXIS_NAMES[axes.1])
        .light_line_style(WHITE)
        .draw()?;
    for (i, body) in bodies.iter().enumerate() {
        let drawn = chart.draw_series(std::iter::once(Polygon::new(body.clone(), OBSTACLE.mix(0.35))))?;
        if i == 0 {
            drawn
                .label("obstacle")
                .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], OBSTACLE.mix(0.35).filled()));
        }
    }
    for (i, ring) in grown.iter().enumerate() {
        let mut closed = ring.clone();
        closed.extend(ring.first().copied());
        let drawn = chart.draw_series(std::iter::once(PathElement::new(closed, OBSTACLE.stroke_width(1))))?;
        if i == 0 {
            drawn
                .label(format!("clearance {clearance} m"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], OBSTACLE.stroke_width(1)));
        }
    }
    for (i, series) in paths.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(series.points.iter().copied(), colour.stroke_width(2)))?
            .label(series.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
    }
    for marker in markers {
        match marker.kind {
            MarkerKind::Start => {
                chart
                    .draw_series(std::iter::once(Circle::new(marker.at, 5, COLOURS[2].filled())))?
                    .label("start")
                    .legend(|(x, y)| Circle::new((x + 8, y), 5, COLOURS[2].filled()));
            }
            MarkerKind::Goal => {
                chart
                    .draw_series(std::iter::once(Cross::new(marker.at, 6, COLOURS[1].stroke_width(2))))?
                    .label("goal")
                    .legend(|(x, y)| Cross::new((x + 8, y), 6, COLOURS[1].stroke_width(2)));
            }
            MarkerKind::Via(n) => {
                let drawn = chart.draw_series(std::iter::once(TriangleMarker::new(
                    marker.at,
                    7,
                    COLOURS[3].filled(),
                )))?;
                if n == 1 {
                    drawn
                        .label("via point")
                        .legend(|(x, y)| TriangleMarker::new((x + 8, y), 7, COLOURS[3].filled()));
                }
                chart.draw_series(std::iter::once(Text::new(
                    format!(" {n}"),
                    marker.at,
                    ("sans-serif", 13),
                )))?;
            }
        }
    }
    let drawn: Vec<(f64, f64)> = paths
        .iter()
        .flat_map(|p| p.points.iter().copied())
        .chain(bodies.iter().flatten().copied())
        .chain(markers.iter().map(|m| m.at))
        .collect();
    legend(&mut chart, &drawn)
}

/// The legend, in the corner of the plot where fewest of `points` lie (the corner's third
/// of the range each way).
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
) -> Result<DB> {
    let (x, y) = (chart.x_range(), chart.y_range());
    let third = |v: f64, lo: f64, hi: f64| ((v - lo) / (hi - lo) * 3.0).floor();
    let corners = [
        (SeriesLabelPosition::UpperRight, 2.0, 2.0),
        (SeriesLabelPosition::UpperLeft, 0.0, 2.0),
        (SeriesLabelPosition::LowerRight, 2.0, 0.0),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
    ];
    let crowd = |cx: f64, cy: f64| {
        points.iter().filter(|p| third(p.0, x.start, x.end) == cx && third(p.1, y.start, y.end) == cy).count()
    };
    let position = corners
        .iter()
        .min_by_key(|c| crowd(c.1, c.2))
        .map_or(SeriesLabelPosition::UpperRight, |c| c.0.clone());
    legend_at(chart, position)
}

/// The legend at `position`, see-through enough to show what it covers.
pub(crate) fn legend_at<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<DB> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 12))
        .background_style(WHITE.mix(0.7))
        .border_style(BLACK.mix(0.3))
        .draw()
}

/// `series` against time, with vertical lines at `marks` (the via points' times) and
/// horizontal lines at `levels` (label, value; the first red, the others grey).
pub fn over_time<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_label: &str,
    series: &[Series],
    marks: &[f64],
    levels: &[(&str, f64)],
) -> Result<DB> {
    against(area, caption, "t (s)", y_label, series, marks, levels)
}

/// [`over_time`] with another quantity, named `x_label`, along the horizontal axis.
pub fn against<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    marks: &[f64],
    levels: &[(&str, f64)],
) -> Result<DB> {
    let (t0, t1) = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (y0, y1) =
        range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).chain(levels.iter().map(|l| l.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS + 8)
        .build_cartesian_2d(t0..t1, y0..y1)?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).light_line_style(WHITE).draw()?;
    for (i, &t) in marks.iter().enumerate() {
        let drawn = chart
            .draw_series(std::iter::once(PathElement::new(vec![(t, y0), (t, y1)], COLOURS[3].mix(0.6))))?;
        if i == 0 {
            drawn
                .label("via point")
                .legend(|(x, y)| PathElement::new(vec![(x + 8, y - 6), (x + 8, y + 6)], COLOURS[3]));
        }
    }
    for (i, (label, level)) in levels.iter().enumerate() {
        let colour = if i == 0 { COLOURS[1] } else { OBSTACLE };
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(t0, *level), (t1, *level)],
                colour.mix(0.8),
            )))?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
    }
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
    }
    let drawn: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(levels.iter().flat_map(|l| [(t0, l.1), (0.5 * (t0 + t1), l.1), (t1, l.1)]))
        .collect();
    legend(&mut chart, &drawn)
}

/// A panel with a caption and one line of text, where there is nothing to draw.
pub fn note<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, caption: &str, text: &str) -> Result<DB> {
    let area = area.titled(caption, ("sans-serif", 16))?;
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        text.to_string(),
        (w as i32 / 2, h as i32 / 2),
        ("sans-serif", 15).into_font().color(&BLACK.mix(0.6)).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(())
}

/// Where each moving obstacle's reference point is at `times`, with its legend entry (the
/// obstacles themselves are outlined where they are at t = 0).
pub(crate) fn moving_tracks(
    obstacles: &[humotion_sdk::Obstacle],
    motions: &[humotion_sdk::ObstacleMotion],
    times: &[f64],
) -> Vec<(String, Vec<[f64; 3]>)> {
    obstacles
        .iter()
        .zip(motions)
        .enumerate()
        .filter(|(_, (_, motion))| !motion.is_fixed())
        .map(|(i, (obstacle, motion))| {
            let anchor = obstacle.reference_point();
            let track = times
                .iter()
                .map(|&t| {
                    let offset = motion.offset_at(t);
                    std::array::from_fn(|d| anchor[d] + offset[d])
                })
                .collect();
            (format!("obstacles[{i}], drawn at t = 0, moves"), track)
        })
        .collect()
}
