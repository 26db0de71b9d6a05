//! Small raster drawing for the key panels of the maps: a canvas with text
//! (an 8×8 bitmap font, ASCII) and colour bars. No system fonts are needed,
//! so the maps are the same on every machine. (The charts of the stress
//! suite and the report are drawn with `plotters`, in `crate::eval::chart`.)

use font8x8::legacy::BASIC_LEGACY;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// Black.
pub const BLACK: Rgb = [0, 0, 0];
/// White.
pub const WHITE: Rgb = [255, 255, 255];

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short_and_exact_where_they_can_be() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(1e-6), "1e-6");
        assert_eq!(format_tick(2.5e-7), "2.5e-7");
        assert_eq!(format_tick(0.01), "0.01");
        assert_eq!(format_tick(0.001), "0.001");
        assert_eq!(format_tick(250.0), "250");
        assert_eq!(format_tick(12.5), "12.5");
        assert_eq!(format_tick(-0.5), "-0.5");
        assert_eq!(format_tick(1e5), "1e5");
        assert_eq!(format_tick(123_456.0), "1.2e5");
        assert_eq!(format_tick(10.0), "10");
    }

    #[test]
    fn text_is_eight_pixels_a_glyph_and_clipped() {
        let mut c = Canvas::new(20, 10, WHITE);
        assert_eq!(c.text(0, 0, "abc", BLACK, 1), 24);
        assert_eq!(Canvas::text_width("abc", 2), 48);
        assert!(c.pixels.contains(&BLACK));
        c.set(-1, 50, BLACK); // outside: ignored
    }
}
