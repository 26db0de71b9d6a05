//! Log-log charts of the stress suite and the report, drawn with `plotters`
//! into a PNG. The labels are Unicode (κ, 2⁻²⁴); the font is embedded (a
//! subset of DejaVu Sans, `assets/fonts/`), so no system font is needed and
//! the chart is the same on every machine.

use std::path::Path;
use std::sync::Arc;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{Error, Result};
use crate::io::{LiveFiles, write_atomic};

pub use crate::render::canvas::Rgb;

/// Distinct colours for chart series (Tableau 10, and two more).
pub const PALETTE: [Rgb; 12] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
    [31, 31, 110],
    [120, 120, 0],
];

/// The embedded font, under the family name the charts use.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
const FAMILY: &str = "alhazen-sans";

/// Registers the embedded font once; false if it does not load.
fn register_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok())
}

/// How a chart series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// One marker per point.
    Markers,
    /// A polyline through the points in order.
    Line,
    /// Markers joined by a polyline.
    LineMarkers,
}

/// One named series of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub colour: Rgb,
    /// (x, y) data; non-positive or non-finite values are not drawn.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: SeriesStyle,
}

/// A log-log chart with decade grid lines, axis labels and a legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LogLogChart {
    /// Title, drawn at the top.
    pub title: String,
    /// Second title line (e.g. the adapter and date).
    pub subtitle: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Data.
    pub series: Vec<Series>,
}

fn valid(&(x, y): &(f64, f64)) -> bool {
    x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()
}

/// Whole decades around the values, at least one.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (1.0, 10.0);
    }
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    (10f64.powf(a), 10f64.powf(b.max(a + 1.0)))
}

/// `v` written as a power of ten with a superscript exponent (`10⁻⁶`) when
/// it is one, else as a short decimal (`0.02`, `2.5e-7`).
pub fn power_of_ten(v: f64) -> String {
    let e = v.abs().log10().round();
    let exact = v > 0.0 && (v / 10f64.powf(e) - 1.0).abs() < 1e-9;
    if !exact || (-2.0..=3.0).contains(&e) {
        return crate::render::canvas::format_tick(v);
    }
    let digits: String = (e as i32)
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect();
    format!("10{digits}")
}

/// A tick label on a log axis.
fn tick(v: &f64) -> String {
    power_of_ten(*v)
}

fn colour(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

impl LogLogChart {
    /// Draws the chart into an RGB buffer of `width` × `height`; the error
    /// says what failed.
    pub fn render(&self, width: u32, height: u32) -> std::result::Result<Vec<u8>, String> {
        if !register_font() {
            return Err("the embedded chart font does not load".into());
        }
        let mut buffer = vec![255u8; width as usize * height as usize * 3];
        self.draw(&mut buffer, width, height)
            .map_err(|e| format!("drawing the chart: {e}"))?;
        Ok(buffer)
    }

    fn draw(
        &self,
        buffer: &mut [u8],
        width: u32,
        height: u32,
    ) -> std::result::Result<(), Box<dyn std::error::Error + '_>> {
        let root = BitMapBackend::with_buffer(buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (header, body) = root.split_vertically(56);
        header.draw_text(
            &self.title,
            &(FAMILY, 20).into_font().color(&BLACK),
            (70, 8),
        )?;
        header.draw_text(
            &self.subtitle,
            &(FAMILY, 12).into_font().color(&RGBColor(90, 90, 90)),
            (70, 34),
        )?;
        let points = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter().copied().filter(valid))
        };
        let (x0, x1) = decades(points().map(|p| p.0));
        let (y0, y1) = decades(points().map(|p| p.1));
        let (plot, legend) = body.split_horizontally(width as i32 - 250);
        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        for s in &self.series {
            let c = colour(s.colour);
            let data: Vec<(f64, f64)> = s.points.iter().copied().filter(valid).collect();
            if matches!(s.style, SeriesStyle::Line | SeriesStyle::LineMarkers) {
                chart.draw_series(LineSeries::new(data.clone(), c.stroke_width(2)))?;
            }
            if matches!(s.style, SeriesStyle::Markers | SeriesStyle::LineMarkers) {
                chart.draw_series(data.iter().map(|&p| Circle::new(p, 2, c.filled())))?;
            }
        }
        self.draw_legend(&legend)?;
        root.present()?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        for (i, s) in self.series.iter().enumerate() {
            let y = 16 + 16 * i as i32;
            let c = colour(s.colour);
            match s.style {
                SeriesStyle::Line => {
                    area.draw(&Rectangle::new([(6, y + 5), (20, y + 7)], c.filled()))?
                }
                _ => area.draw(&Circle::new((13, y + 6), 4, c.filled()))?,
            }
            area.draw_text(&s.name, &(FAMILY, 12).into_font().color(&BLACK), (26, y))?;
        }
        Ok(())
    }

    /// Draws the chart and writes it as a PNG, atomically (its temporary
    /// file listed in `live`).
    pub fn save_png(
        &self,
        path: &Path,
        live: &Arc<LiveFiles>,
        width: u32,
        height: u32,
    ) -> Result<()> {
        let rgb = self.render(width, height).map_err(|e| Error::Write {
            path: path.to_path_buf(),
            error: std::io::Error::other(e),
        })?;
        write_atomic(path, live, |w| {
            let mut encoder = png::Encoder::new(w, width, height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
            writer
                .write_image_data(&rgb)
                .map_err(std::io::Error::other)?;
            writer.finish().map_err(std::io::Error::other)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_of_ten_uses_superscripts_for_exact_powers() {
        assert_eq!(power_of_ten(1e-17), "10⁻¹⁷");
        assert_eq!(power_of_ten(100.0), "100");
        assert_eq!(power_of_ten(2e-7), "2.0e-7");
    }

    #[test]
    fn a_log_log_chart_is_saved() {
        use crate::eval::chart::{LogLogChart, Series, SeriesStyle};
        let chart = LogLogChart {
            title: "error against κ".into(),
            series: vec![Series {
                name: "f32".into(),
                colour: [0, 0, 255],
                points: vec![(1e-8, 1e-7), (1e-3, 1e-2)],
                style: SeriesStyle::Markers,
            }],
            ..Default::default()
        };
        let dir = tempfile::tempdir().unwrap();
        chart
            .save_png(&dir.path().join("chart.png"), &Default::default(), 640, 400)
            .unwrap();
    }
}
