//! Small raster drawing for the PNG outputs: a canvas with text (8×8 bitmap
//! font), colour bars, legends and a log-log chart. No system fonts are
//! needed, so the output is the same on every machine.

use std::path::Path;

use font8x8::legacy::BASIC_LEGACY;

use crate::error::Result;
use crate::io::write_atomic;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// Black.
pub const BLACK: Rgb = [0, 0, 0];
/// White.
pub const WHITE: Rgb = [255, 255, 255];
/// Light grey for grid lines.
pub const GRID: Rgb = [225, 225, 225];

/// Distinct colours for chart series (Tableau 10).
pub const PALETTE: [Rgb; 10] = [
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
];

/// An RGB raster.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels, top row first.
    pub pixels: Vec<Rgb>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        Canvas {
            width,
            height,
            pixels: vec![background; width as usize * height as usize],
        }
    }

    /// Sets one pixel; coordinates outside the canvas are ignored.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[y as usize * self.width as usize + x as usize] = c;
        }
    }

    /// Fills a rectangle (clipped).
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.set(xx, yy, c);
            }
        }
    }

    /// Outlines a rectangle.
    pub fn stroke_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        self.line(x, y, x + w - 1, y, c);
        self.line(x, y + h - 1, x + w - 1, y + h - 1, c);
        self.line(x, y, x, y + h - 1, c);
        self.line(x + w - 1, y, x + w - 1, y + h - 1, c);
    }

    /// A one-pixel line (Bresenham).
    pub fn line(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            self.set(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Draws ASCII text with its top-left corner at (x, y), each glyph 8×8
    /// pixels times `scale`. Returns the width drawn.
    pub fn text(&mut self, x: i64, y: i64, text: &str, c: Rgb, scale: i64) -> i64 {
        let mut pen = x;
        for ch in text.chars() {
            let code = if (ch as u32) < 128 {
                ch as usize
            } else {
                b'?' as usize
            };
            for (row, bits) in BASIC_LEGACY[code].iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill_rect(pen + col * scale, y + row as i64 * scale, scale, scale, c);
                    }
                }
            }
            pen += 8 * scale;
        }
        pen - x
    }

    /// Width in pixels of `text` at `scale`.
    pub fn text_width(text: &str, scale: i64) -> i64 {
        text.chars().count() as i64 * 8 * scale
    }

    /// A filled square marker centred on (x, y).
    pub fn marker(&mut self, x: i64, y: i64, radius: i64, c: Rgb) {
        self.fill_rect(x - radius, y - radius, 2 * radius + 1, 2 * radius + 1, c);
    }

    /// Converts to an `image` buffer.
    pub fn to_image(&self) -> image::RgbImage {
        let raw: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        image::RgbImage::from_raw(self.width, self.height, raw)
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
    }

    /// Writes the canvas as a PNG, atomically.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let img = self.to_image();
        write_atomic(path, |w| {
            img.write_to(w, image::ImageFormat::Png)
                .map_err(std::io::Error::other)
        })
    }
}

/// Formats a value for an axis or colour-bar label: `1e-6`, `0.01`, `250`.
pub fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10();
    if !(-3.0..5.0).contains(&e) {
        let exp = e.floor() as i32;
        let mant = v / 10f64.powi(exp);
        if (mant - 1.0).abs() < 1e-9 {
            format!("1e{exp}")
        } else {
            format!("{mant:.1}e{exp}")
        }
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Draws a vertical colour bar at (x, y) of size w×h: `colour(t)` for t in
/// [0, 1] from bottom to top, labelled with `ticks` (value, position t) on
/// its right and `label` above it.
pub fn colour_bar(
    canvas: &mut Canvas,
    (x, y, w, h): (i64, i64, i64, i64),
    colour: &dyn Fn(f64) -> Rgb,
    ticks: &[(String, f64)],
    label: &str,
) {
    for row in 0..h {
        let t = 1.0 - row as f64 / (h - 1).max(1) as f64;
        canvas.fill_rect(x, y + row, w, 1, colour(t));
    }
    canvas.stroke_rect(x - 1, y - 1, w + 2, h + 2, BLACK);
    for (text, t) in ticks {
        let ty = y + ((1.0 - t) * (h - 1) as f64).round() as i64;
        canvas.line(x + w, ty, x + w + 4, ty, BLACK);
        canvas.text(x + w + 7, ty - 4, text, BLACK, 1);
    }
    canvas.text(x, y - 14, label, BLACK, 1);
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

impl LogLogChart {
    /// Renders the chart on a new canvas.
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let mut c = Canvas::new(width, height, WHITE);
        let (left, right, top, bottom) = (80i64, 250i64, 70i64, 50i64);
        let (pw, ph) = (width as i64 - left - right, height as i64 - top - bottom);
        let valid = |&(x, y): &(f64, f64)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite();
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied().filter(valid))
            .collect();
        let range = |f: &dyn Fn(&(f64, f64)) -> f64| {
            let lo = all.iter().map(f).fold(f64::INFINITY, f64::min);
            let hi = all.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi.is_finite() {
                (
                    lo.log10().floor(),
                    hi.log10().ceil().max(lo.log10().floor() + 1.0),
                )
            } else {
                (0.0, 1.0)
            }
        };
        let (x0, x1) = range(&|p| p.0);
        let (y0, y1) = range(&|p| p.1);
        let px = |x: f64| left + ((x.log10() - x0) / (x1 - x0) * pw as f64).round() as i64;
        let py = |y: f64| top + ph - ((y.log10() - y0) / (y1 - y0) * ph as f64).round() as i64;
        let decades = |lo: f64, hi: f64| {
            let step = ((hi - lo) / 8.0).ceil().max(1.0) as i64;
            (lo as i64..=hi as i64)
                .step_by(step as usize)
                .collect::<Vec<_>>()
        };
        for e in decades(x0, x1) {
            let x = px(10f64.powi(e as i32));
            c.line(x, top, x, top + ph, GRID);
            let t = format_tick(10f64.powi(e as i32));
            c.text(
                x - Canvas::text_width(&t, 1) / 2,
                top + ph + 6,
                &t,
                BLACK,
                1,
            );
        }
        for e in decades(y0, y1) {
            let y = py(10f64.powi(e as i32));
            c.line(left, y, left + pw, y, GRID);
            let t = format_tick(10f64.powi(e as i32));
            c.text(left - 6 - Canvas::text_width(&t, 1), y - 4, &t, BLACK, 1);
        }
        c.stroke_rect(left, top, pw + 1, ph + 1, BLACK);
        c.text(left, 10, &self.title, BLACK, 2);
        // Subtitle lines wrap at the canvas edge.
        let per_line = ((width as i64 - left - 8) / 8).max(16) as usize;
        let chars: Vec<char> = self.subtitle.chars().collect();
        for (k, line) in chars.chunks(per_line).take(2).enumerate() {
            let line: String = line.iter().collect();
            c.text(left, 30 + 11 * k as i64, &line, [90, 90, 90], 1);
        }
        let xl = &self.x_label;
        c.text(
            left + pw / 2 - Canvas::text_width(xl, 1) / 2,
            top + ph + 24,
            xl,
            BLACK,
            1,
        );
        c.text(4, top - 14, &self.y_label, BLACK, 1);
        for s in &self.series {
            let pts: Vec<(i64, i64)> = s
                .points
                .iter()
                .copied()
                .filter(valid)
                .map(|(x, y)| (px(x), py(y)))
                .collect();
            if matches!(s.style, SeriesStyle::Line | SeriesStyle::LineMarkers) {
                for w in pts.windows(2) {
                    c.line(w[0].0, w[0].1, w[1].0, w[1].1, s.colour);
                }
            }
            if matches!(s.style, SeriesStyle::Markers | SeriesStyle::LineMarkers) {
                for &(x, y) in &pts {
                    c.marker(x, y, 2, s.colour);
                }
            }
        }
        let lx = left + pw + 16;
        for (i, s) in self.series.iter().enumerate() {
            let ly = top + 4 + 14 * i as i64;
            match s.style {
                SeriesStyle::Line => c.fill_rect(lx, ly + 3, 12, 2, s.colour),
                _ => c.marker(lx + 6, ly + 4, 3, s.colour),
            }
            c.text(lx + 18, ly, &s.name, BLACK, 1);
        }
        c
    }
}
