//! Colour-bar scales and colormaps, shared by the maps and their keys.

use serde::Serialize;

use crate::render::canvas::{self, Rgb, WHITE};

/// Background of the padding and the key panel.
pub const BACKGROUND: Rgb = WHITE;

/// The colormaps of the maps and their keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colormap {
    /// Irradiance.
    Inferno,
    /// Path length and the error map.
    Viridis,
    /// Incidence.
    Cividis,
}

/// Entries of a colormap's table: finer than the 8-bit output, so that a
/// table colour is within one step of the spline's in each channel.
const TABLE_LEN: usize = 4096;

impl Colormap {
    fn gradient(self) -> colorous::Gradient {
        match self {
            Colormap::Inferno => colorous::INFERNO,
            Colormap::Viridis => colorous::VIRIDIS,
            Colormap::Cividis => colorous::CIVIDIS,
        }
    }

    /// The colormap sampled at [`TABLE_LEN`] points, computed once: the maps
    /// colour hundreds of millions of pixels, and the spline is slow.
    fn table(self) -> &'static [Rgb] {
        static TABLES: [std::sync::OnceLock<Vec<Rgb>>; 3] =
            [const { std::sync::OnceLock::new() }; 3];
        TABLES[self as usize].get_or_init(|| {
            (0..TABLE_LEN)
                .map(|i| {
                    let c = self
                        .gradient()
                        .eval_continuous(i as f64 / (TABLE_LEN - 1) as f64);
                    [c.r, c.g, c.b]
                })
                .collect()
        })
    }
}

/// The colour at `t` in 0..1 of a colormap (0 for a non-finite `t`).
pub fn gradient_colour(map: Colormap, t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    map.table()[(t * (TABLE_LEN - 1) as f64).round() as usize]
}

/// How values map to positions 0..1 along a colour bar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "scale", rename_all = "snake_case")]
pub enum Scale {
    /// log10(v) from `lo` to `hi` (both > 0).
    Log {
        /// Value at the bottom of the bar.
        lo: f64,
        /// Value at the top.
        hi: f64,
    },
    /// v from `lo` to `hi`.
    Linear {
        /// Value at the bottom of the bar.
        lo: f64,
        /// Value at the top.
        hi: f64,
    },
}

impl Scale {
    /// Position of `v` along the bar, clamped to 0..1.
    pub fn position(&self, v: f64) -> f64 {
        let t = match *self {
            Scale::Log { lo, hi } => (v / lo).log10() / (hi / lo).log10(),
            Scale::Linear { lo, hi } => (v - lo) / (hi - lo),
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// A log scale for positive `samples`: from the 2nd percentile (at most
    /// six decades below the top) to the largest, widened to 1-2-5 values.
    pub fn log_from_samples(samples: &[f64]) -> Scale {
        let mut v: Vec<f64> = samples
            .iter()
            .copied()
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        if v.is_empty() {
            return Scale::Log { lo: 1e-3, hi: 1.0 };
        }
        v.sort_by(f64::total_cmp);
        let hi = v[v.len() - 1];
        let lo = v[(v.len() - 1) / 50].max(hi * 1e-6);
        let (lo, hi) = (nice_below(lo), nice_above(hi));
        let lo = if lo < hi { lo } else { hi / 10.0 };
        Scale::Log { lo, hi }
    }

    /// A linear scale for finite `samples`, widened to round values.
    pub fn linear_from_samples(samples: &[f64]) -> Scale {
        let finite = samples.iter().copied().filter(|x| x.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        if !(lo.is_finite() && hi.is_finite()) {
            return Scale::Linear { lo: 0.0, hi: 1.0 };
        }
        let step = nice_step(((hi - lo) / 5.0).max(hi.abs() * 1e-6).max(1e-12));
        let (lo, hi) = ((lo / step).floor() * step, (hi / step).ceil() * step);
        let hi = if hi > lo { hi } else { lo + step };
        Scale::Linear { lo, hi }
    }

    /// Tick labels and their positions: decades (and 2, 5 when the range
    /// is narrow) or round steps, plus the two ends.
    pub fn ticks(&self) -> Vec<(String, f64)> {
        let mut values = Vec::new();
        match *self {
            Scale::Log { lo, hi } => {
                let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
                let decades = b - a;
                let step = (decades / 8).max(1);
                let mantissas: &[f64] = if decades <= 2 {
                    &[1.0, 2.0, 5.0]
                } else {
                    &[1.0]
                };
                for e in (a..=b).step_by(step as usize) {
                    for m in mantissas {
                        values.push(m * 10f64.powi(e));
                    }
                }
            }
            Scale::Linear { lo, hi } => {
                let step = nice_step((hi - lo) / 5.0);
                let mut k = (lo / step).ceil();
                while k * step <= hi + step * 1e-9 {
                    values.push(k * step);
                    k += 1.0;
                }
            }
        }
        let (lo, hi) = match *self {
            Scale::Log { lo, hi } | Scale::Linear { lo, hi } => (lo, hi),
        };
        let mut ticks: Vec<(String, f64)> = vec![(canvas::format_tick(lo), 0.0)];
        for v in values {
            let t = self.position(v);
            if v > lo && v < hi && ticks.iter().all(|(_, u)| (t - u).abs() > 0.06) {
                ticks.push((canvas::format_tick(v), t));
            }
        }
        ticks.retain(|(_, t)| (1.0 - t).abs() > 0.06);
        ticks.push((canvas::format_tick(hi), 1.0));
        ticks
    }
}

/// 1, 2 or 5 × 10ᵏ, the smallest at or above `v` (> 0).
fn nice_above(v: f64) -> f64 {
    let e = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * e)
        .find(|&x| x >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * e)
}

/// 1, 2 or 5 × 10ᵏ, the largest at or below `v` (> 0).
fn nice_below(v: f64) -> f64 {
    let e = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * e)
        .find(|&x| x <= v * (1.0 + 1e-12))
        .unwrap_or(e)
}

/// A round step (1, 2 or 5 × 10ᵏ) close to `v`.
fn nice_step(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    nice_above(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_colour_clamps_and_maps_nan_to_the_start() {
        use crate::render::scale::{Colormap, gradient_colour};
        assert_eq!(gradient_colour(Colormap::Inferno, 0.0), [0, 0, 4]);
        assert_eq!(gradient_colour(Colormap::Inferno, f64::NAN), [0, 0, 4]);
    }

    #[test]
    fn colormap_tables_are_within_one_step_of_the_spline() {
        for map in [Colormap::Inferno, Colormap::Viridis, Colormap::Cividis] {
            for i in 0..=10_000 {
                let t = i as f64 / 10_000.0;
                let c = map.gradient().eval_continuous(t);
                let table = gradient_colour(map, t);
                for (a, b) in table.iter().zip([c.r, c.g, c.b]) {
                    assert!(
                        a.abs_diff(b) <= 1,
                        "{map:?} at {t}: {table:?} against {c:?}"
                    );
                }
            }
        }
    }

    fn assert_ticks_ordered(ticks: &[(String, f64)]) {
        assert!(ticks.len() >= 2, "{ticks:?}");
        assert_eq!(ticks[0].1, 0.0, "{ticks:?}");
        assert_eq!(ticks[ticks.len() - 1].1, 1.0, "{ticks:?}");
        for w in ticks.windows(2) {
            assert!(
                w[1].1 - w[0].1 > 0.06 - 1e-12,
                "crowded or unordered: {ticks:?}"
            );
        }
    }

    #[test]
    fn log_ticks_are_decades_between_the_ends() {
        let ticks = Scale::Log { lo: 1e-9, hi: 1e-3 }.ticks();
        assert_ticks_ordered(&ticks);
        let labels: Vec<&str> = ticks.iter().map(|t| t.0.as_str()).collect();
        assert_eq!(
            labels,
            ["1e-9", "1e-8", "1e-7", "1e-6", "1e-5", "1e-4", "0.001"]
        );
        // A narrow range gets 2 and 5 as well.
        let narrow = Scale::Log { lo: 1.0, hi: 100.0 }.ticks();
        assert_ticks_ordered(&narrow);
        assert!(narrow.iter().any(|t| t.0 == "5"), "{narrow:?}");
    }

    #[test]
    fn linear_ticks_are_round_steps() {
        let ticks = Scale::Linear { lo: 0.0, hi: 90.0 }.ticks();
        assert_ticks_ordered(&ticks);
        let labels: Vec<&str> = ticks.iter().map(|t| t.0.as_str()).collect();
        assert_eq!(labels, ["0", "20", "40", "60", "80", "90"]);
    }

    #[test]
    fn positions_clamp_and_nan_takes_the_bottom() {
        let s = Scale::Log { lo: 1e-3, hi: 1.0 };
        assert_eq!(s.position(1e-6), 0.0);
        assert_eq!(s.position(10.0), 1.0);
        assert!((s.position(0.031_622_776_601_683_79) - 0.5).abs() < 1e-12);
        assert_eq!(s.position(f64::NAN), 0.0);
        assert_eq!(Scale::Linear { lo: 0.0, hi: 4.0 }.position(1.0), 0.25);
    }

    #[test]
    fn scales_from_samples_cover_them_with_round_ends() {
        let samples: Vec<f64> = (1..=1000).map(f64::from).collect();
        let Scale::Log { lo, hi } = Scale::log_from_samples(&samples) else {
            unreachable!()
        };
        // From the 2nd percentile (20) down to a 1-2-5 value, up to 1000.
        assert_eq!((lo, hi), (20.0, 1000.0));
        let Scale::Linear { lo, hi } = Scale::linear_from_samples(&[0.3, 7.9, f64::NAN]) else {
            unreachable!()
        };
        assert!(
            lo <= 0.3 && hi >= 7.9 && lo >= 0.0 && hi <= 10.0,
            "{lo} {hi}"
        );
        // Nothing positive: a default decade range.
        assert_eq!(
            Scale::log_from_samples(&[0.0, -1.0]),
            Scale::Log { lo: 1e-3, hi: 1.0 }
        );
    }
}
