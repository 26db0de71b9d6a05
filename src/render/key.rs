//! The key panel beside each map, the layout of a map image, and the image
//! itself streamed row by row into a `png` stream, so that a 16384 × 16384
//! map never exists in memory.

use std::collections::BTreeMap;
use std::io::Write;

use serde::Serialize;

use crate::render::canvas::{self, BLACK, Canvas, Rgb, WHITE};
use crate::render::scale::{BACKGROUND, Colormap, Scale, gradient_colour};

/// The key panel beside a map.
#[derive(Debug, Clone)]
pub struct Key {
    /// Large title: what the map shows.
    pub title: String,
    /// Short lines: the receivers, the light, how to read the map.
    pub lines: Vec<String>,
    /// Colour bar or swatches.
    pub legend: Legend,
}

/// How a key explains the colours.
#[derive(Debug, Clone)]
pub enum Legend {
    /// A vertical colour bar with ticks, and swatches for special colours.
    Bar {
        /// The colormap.
        gradient: Colormap,
        /// Values along the bar.
        scale: Scale,
        /// Label above the bar.
        label: String,
        /// Special colours and their meaning.
        extras: Vec<(Rgb, String)>,
    },
    /// Colour swatches with labels.
    Swatches(Vec<(Rgb, String)>),
}

/// Width of the key panel, in panel pixels (before its scale).
pub const PANEL_WIDTH: u32 = 216;
/// Smallest height of the key panel, in panel pixels.
pub const PANEL_MIN_HEIGHT: u32 = 320;
/// Small grids are enlarged until the map is at least this tall...
pub const MIN_MAP_HEIGHT: u32 = 320;
/// ...unless that would make it wider than this.
pub const MAX_ENLARGED_WIDTH: u32 = 4096;
/// One key-panel pixel becomes `scale` × `scale` image pixels, with
/// `scale` = max(1, map height / this): the key grows with the map.
pub const PANEL_SCALE_HEIGHT: u32 = 1024;

/// Characters of text that fit on one line of the key panel.
const PANEL_CHARS: usize = ((PANEL_WIDTH - 16) / 8) as usize;

/// The geometry of one map image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Layout {
    /// Grid columns.
    pub grid_width: u32,
    /// Grid rows.
    pub grid_height: u32,
    /// Each receiver is drawn as `zoom` × `zoom` pixels.
    pub zoom: u32,
    /// Each key-panel pixel is drawn as `panel_scale` × `panel_scale` pixels.
    pub panel_scale: u32,
    /// Width of the map part: `grid_width × zoom`.
    pub map_width: u32,
    /// Height of the map part: `grid_height × zoom`.
    pub map_height: u32,
    /// Image width: map and panel.
    pub width: u32,
    /// Image height: the taller of the map and the panel.
    pub height: u32,
}

impl Layout {
    /// The layout of a map of `grid_width` × `grid_height` receivers.
    pub fn new(grid_width: u32, grid_height: u32) -> Layout {
        let (w, h) = (grid_width.max(1), grid_height.max(1));
        let zoom = MIN_MAP_HEIGHT
            .div_ceil(h)
            .min((MAX_ENLARGED_WIDTH / w).max(1))
            .max(1);
        let (map_width, map_height) = (w * zoom, h * zoom);
        let panel_scale = (map_height / PANEL_SCALE_HEIGHT).max(1);
        Layout {
            grid_width: w,
            grid_height: h,
            zoom,
            panel_scale,
            map_width,
            map_height,
            width: map_width + PANEL_WIDTH * panel_scale,
            height: map_height.max(PANEL_MIN_HEIGHT * panel_scale),
        }
    }

    /// The PNG encoder for this layout: 8-bit RGB.
    pub fn encoder<W: Write>(&self, w: W) -> png::Encoder<'static, W> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        encoder
    }
}

/// Splits `text` into lines of at most `width` characters at spaces,
/// keeping a line that fits (and its indentation) as it is.
fn wrap(text: &str, width: usize) -> Vec<String> {
    if text.len() <= width {
        return vec![text.to_string()];
    }
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

impl Key {
    /// Draws the panel at its base scale: [`PANEL_WIDTH`] × `height`.
    pub fn draw(&self, height: u32) -> Canvas {
        let mut c = Canvas::new(PANEL_WIDTH, height, BACKGROUND);
        let h = height as i64;
        c.line(0, 0, 0, h - 1, [200, 200, 200]);
        let x = 10;
        let title_scale = if Canvas::text_width(&self.title, 2) <= PANEL_WIDTH as i64 - 2 * x {
            2
        } else {
            1
        };
        c.text(x, 10, &self.title, BLACK, title_scale);
        let mut y = 12 + 8 * title_scale + 10;
        for line in self.lines.iter().flat_map(|l| wrap(l, PANEL_CHARS)) {
            c.text(x, y, &line, [60, 60, 60], 1);
            y += 11;
        }
        y += 8;
        match &self.legend {
            Legend::Swatches(items) => {
                for (colour, label) in items {
                    if *colour != BACKGROUND {
                        c.fill_rect(x, y, 14, 10, *colour);
                        c.stroke_rect(x, y, 14, 10, [90, 90, 90]);
                    }
                    c.text(x + 20, y + 1, label, BLACK, 1);
                    y += 15;
                }
            }
            Legend::Bar {
                gradient,
                scale,
                label,
                extras,
            } => {
                let extras_height = 15 * extras.len() as i64;
                let top = y + 16;
                let bottom = h - 12 - extras_height - 6;
                let bar_height = (bottom - top).max(20);
                let gradient = *gradient;
                canvas::colour_bar(
                    &mut c,
                    (x + 2, top, 22, bar_height),
                    &|t| gradient_colour(gradient, t),
                    &scale.ticks(),
                    label,
                );
                let mut ey = top + bar_height + 10;
                for (colour, text) in extras {
                    c.fill_rect(x, ey, 14, 10, *colour);
                    c.stroke_rect(x, ey, 14, 10, [90, 90, 90]);
                    c.text(x + 20, ey + 1, text, BLACK, 1);
                    ey += 15;
                }
            }
        }
        c
    }
}

/// One map image being streamed: its layout, its drawn key panel and the
/// row it is at. Rows go to any `Write` (a `png::StreamWriter`).
#[derive(Debug, Clone)]
pub struct MapImage {
    /// The layout.
    pub layout: Layout,
    panel: Canvas,
    /// Marker pixels over the map, by image row: (x, colour).
    overlay: BTreeMap<u32, Vec<(u32, Rgb)>>,
    next_grid_row: u32,
    row: Vec<u8>,
}

impl MapImage {
    /// A map with this layout and key.
    pub fn new(layout: Layout, key: &Key) -> MapImage {
        let panel = key.draw(layout.height.div_ceil(layout.panel_scale));
        MapImage {
            layout,
            panel,
            overlay: BTreeMap::new(),
            next_grid_row: 0,
            row: Vec::with_capacity(layout.width as usize * 3),
        }
    }

    /// Marks grid position (`col`, `row`) (fractional, in receivers) with a
    /// cross and a label, drawn over the map in black and white so that it
    /// shows on any colour. Call before writing rows.
    pub fn mark(&mut self, col: f64, row: f64, label: &str) {
        const SENTINEL: Rgb = [1, 2, 3];
        let s = self.layout.panel_scale as i64;
        let zoom = self.layout.zoom as f64;
        let (x0, y0) = ((col * zoom).round() as i64, (row * zoom).round() as i64);
        // The cross stays on the point; the label goes to whichever side
        // keeps it inside the map.
        let label_width = Canvas::text_width(label, 1);
        let (cx, cy) = (label_width + 12, 20i64);
        let mut c = Canvas::new(2 * cx as u32 + 1, 2 * cy as u32 + 1, SENTINEL);
        for d in -1..=1 {
            c.line(cx - 7, cy + d, cx + 7, cy + d, BLACK);
            c.line(cx + d, cy - 7, cx + d, cy + 7, BLACK);
        }
        c.line(cx - 6, cy, cx + 6, cy, WHITE);
        c.line(cx, cy - 6, cx, cy + 6, WHITE);
        let right = x0 + (11 + label_width) * s < self.layout.map_width as i64;
        let below = y0 < 10 * s;
        let tx = if right {
            cx + 11
        } else {
            cx - 11 - label_width
        };
        let ty = if below { cy + 8 } else { cy - 3 };
        for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
            c.text(tx + dx, ty + dy, label, BLACK, 1);
        }
        c.text(tx, ty, label, WHITE, 1);
        for (i, &px) in c.pixels.iter().enumerate() {
            if px == SENTINEL {
                continue;
            }
            let (u, v) = ((i % c.width as usize) as i64, (i / c.width as usize) as i64);
            for (a, b) in (0..s).flat_map(|a| (0..s).map(move |b| (a, b))) {
                let x = x0 + (u - cx) * s + a;
                let y = y0 + (v - cy) * s + b;
                if (0..self.layout.map_width as i64).contains(&x)
                    && (0..self.layout.map_height as i64).contains(&y)
                {
                    self.overlay
                        .entry(y as u32)
                        .or_default()
                        .push((x as u32, px));
                }
            }
        }
    }

    fn apply_overlay(&mut self, y: u32) {
        if let Some(pixels) = self.overlay.get(&y) {
            for &(x, c) in pixels {
                let i = x as usize * 3;
                self.row[i..i + 3].copy_from_slice(&c);
            }
        }
    }

    fn push_panel_row(&mut self, y: u32) {
        let s = self.layout.panel_scale;
        let base = (y / s) as usize * self.panel.width as usize;
        for px in &self.panel.pixels[base..base + self.panel.width as usize] {
            for _ in 0..s {
                self.row.extend_from_slice(px);
            }
        }
    }

    /// Writes the image rows of the next grid row, given the colour of each
    /// of its receivers.
    pub fn write_grid_row(&mut self, out: &mut impl Write, colours: &[Rgb]) -> std::io::Result<()> {
        let zoom = self.layout.zoom;
        for k in 0..zoom {
            self.row.clear();
            for c in colours {
                for _ in 0..zoom {
                    self.row.extend_from_slice(c);
                }
            }
            let y = self.next_grid_row * zoom + k;
            self.apply_overlay(y);
            self.push_panel_row(y);
            out.write_all(&self.row)?;
        }
        self.next_grid_row += 1;
        Ok(())
    }

    /// Writes the rows below the map, where the key panel is taller.
    pub fn finish(&mut self, out: &mut impl Write) -> std::io::Result<()> {
        for y in self.layout.map_height..self.layout.height {
            self.row.clear();
            for _ in 0..self.layout.map_width {
                self.row.extend_from_slice(&BACKGROUND);
            }
            self.push_panel_row(y);
            out.write_all(&self.row)?;
        }
        Ok(())
    }
}
