//! Drawing a figure as SVG or PNG from one description: a [`Figure`] draws itself on any
//! plotters backend. Text is laid out with DejaVu Sans, embedded, so that SVG and PNG have
//! the same layout on any machine.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::PlotError;

/// Something drawn on a drawing area of its own size.
pub trait Figure {
    /// Width and height (px).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root` (already filled white).
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Registers the embedded font under the family names the figures use (once).
pub(crate) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "the embedded DejaVu Sans font cannot be read".to_string())
        })
        .clone()
        .map_err(PlotError::Draw)
}

fn drawn<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// `figure` as an SVG document.
pub fn to_svg(figure: &impl Figure) -> Result<String, PlotError> {
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(drawn)?;
        figure.draw(&root).map_err(drawn)?;
        root.present().map_err(drawn)?;
    }
    Ok(svg)
}

/// `figure` as a PNG image (8-bit RGB).
pub fn to_png(figure: &impl Figure) -> Result<Vec<u8>, PlotError> {
    ensure_font()?;
    let (w, h) = figure.size();
    let mut pixels = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawn)?;
        figure.draw(&root).map_err(drawn)?;
        root.present().map_err(drawn)?;
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(drawn)?;
        writer.write_image_data(&pixels).map_err(drawn)?;
        writer.finish().map_err(drawn)?;
    }
    Ok(bytes)
}
