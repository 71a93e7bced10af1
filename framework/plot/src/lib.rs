//! Figures of humotion's results as SVG, drawn with plotters.
//!
//! [`plan_svg`] draws a planned hand trajectory: its path seen from above, the side and the
//! front with the obstacles and the clearance kept from them, the speed and acceleration
//! profiles with the via points' times, the hand's clearance over time and, for a 6-DoF
//! plan, its orientation. [`sim_svg`] draws a simulated arm run: the hand against its
//! reference, the joints within their limits, the links' clearance and the tracking error.
//! The figures are SVG: text is `<text>` laid out by the viewer, so no font is needed to
//! draw them. Units on the axes are SI, as everywhere in humotion (the tracking error in mm).

pub mod eval;
pub mod outline;
pub mod panel;
mod plan;
pub mod render;
mod sim;

use std::path::{Path, PathBuf};

use plotters::prelude::RGBColor;

pub use plan::{PlanFigure, plan_svg};
pub use render::{Figure, to_png, to_svg};
pub use sim::{JointTrace, LinkTrace, SimFigure, sim_svg};

/// Why a figure was not drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file name does not say SVG.
    #[error("{}: figures are written as SVG; give a file name ending in .svg", path.display())]
    Format {
        /// The file asked for.
        path: PathBuf,
    },
    /// The data cannot be drawn (no samples, a non-finite value, a bad obstacle).
    #[error("nothing to plot: {0}")]
    Data(String),
    /// Drawing failed.
    #[error("drawing the figure failed: {0}")]
    Draw(String),
}

/// Checks that `path` names an SVG file (before the work whose figure it is).
pub fn require_svg(path: &Path) -> Result<(), PlotError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(()),
        _ => Err(PlotError::Format { path: path.to_path_buf() }),
    }
}

/// Plot colours (matplotlib's "tab10"): the first series, then further ones.
pub(crate) const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Width of one panel (px); figures are three panels wide.
pub(crate) const PANEL_WIDTH: u32 = 520;
/// Height of one panel (px).
pub(crate) const PANEL_HEIGHT: u32 = 440;
