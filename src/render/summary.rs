//! The summary of a render: what `alhazen render` prints and writes to
//! `summary.json`, and the statistics it is made of, kept in bounded memory
//! so that a 16384 × 16384 grid needs no per-receiver arrays.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;

use crate::Backend;
use crate::math::compare::ErrorStats;
use crate::problem::Status;
use crate::problem::StatusCounts;
use crate::render::scale::Scale;
use crate::scene::Scene;
use crate::shader::variant::Solver;

/// Bins per decade of [`ErrorHistogram`]: quantiles are upper bin edges,
/// at most 10^(1/100) − 1 ≈ 2.3 % above the exact value.
pub const BINS_PER_DECADE: u32 = 100;
/// Smallest error the histogram resolves (smaller ones share its first bin).
pub const HISTOGRAM_FLOOR: f64 = 1e-20;
const DECADES: u32 = 21;

/// Angular errors in a log histogram: exact count and maximum, median and
/// 99th percentile to within one bin.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorHistogram {
    zeros: u64,
    bins: Vec<u64>,
    /// Errors ≥ 10 rad, infinite or NaN: never hidden.
    overflow: u64,
    max: f64,
    count: u64,
}

impl Default for ErrorHistogram {
    fn default() -> Self {
        ErrorHistogram {
            zeros: 0,
            bins: vec![0; (BINS_PER_DECADE * DECADES) as usize],
            overflow: 0,
            max: 0.0,
            count: 0,
        }
    }
}

impl ErrorHistogram {
    /// Adds one error (radians); NaN counts as +∞.
    pub fn add(&mut self, v: f64) {
        self.count += 1;
        let v = if v.is_nan() { f64::INFINITY } else { v };
        self.max = self.max.max(v);
        if v <= 0.0 {
            self.zeros += 1;
        } else if let Some(bin) = Self::bin(v) {
            self.bins[bin] += 1;
        } else {
            self.overflow += 1;
        }
    }

    fn bin(v: f64) -> Option<usize> {
        let x = (v.max(HISTOGRAM_FLOOR) / HISTOGRAM_FLOOR).log10() * BINS_PER_DECADE as f64;
        let bin = x.floor();
        (bin.is_finite() && bin < (BINS_PER_DECADE * DECADES) as f64).then_some(bin as usize)
    }

    fn upper_edge(bin: usize) -> f64 {
        HISTOGRAM_FLOOR * 10f64.powf((bin + 1) as f64 / BINS_PER_DECADE as f64)
    }

    /// Number of errors added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The nearest-rank `q` quantile, to within one bin (never above the max).
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = self.zeros;
        if seen >= rank {
            return 0.0;
        }
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Self::upper_edge(i).min(self.max);
            }
        }
        self.max
    }

    /// The statistics in the form of [`ErrorStats`].
    pub fn stats(&self) -> ErrorStats {
        ErrorStats {
            count: self.count as usize,
            max: self.max,
            p99: self.quantile(0.99),
            median: self.quantile(0.5),
        }
    }
}

/// The smallest and largest value over lit receivers, and the colour-bar
/// scale its map used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValueRange {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// The map's colour bar (chosen from a preview before the map was
    /// streamed; values outside it take the end colours).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub colour_bar: Option<Scale>,
}

impl ValueRange {
    /// An empty range (min +∞, max −∞) for `add`.
    pub fn empty(colour_bar: Option<Scale>) -> ValueRange {
        ValueRange {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            colour_bar,
        }
    }

    /// Widens the range to `v` if it is finite.
    pub fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
    }

    /// `None` when nothing was added.
    pub fn finished(self) -> Option<ValueRange> {
        (self.min <= self.max).then_some(self)
    }
}

/// One receiver singled out in a summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReceiverRef {
    /// Index in the set (row-major for grids).
    pub index: u64,
    /// Grid column and row (row 0 at the top of the map).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub col_row: Option<[u32; 2]>,
    /// World position of the receiver that was solved.
    pub position: [f64; 3],
    /// Status from the backend.
    pub status: Status,
    /// Status from the CPU reference.
    pub reference_status: Status,
    /// Angular error in radians, when both are lit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
}

/// GPU-vs-CPU comparison of one set for one light.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorSummary {
    /// Angular error (radians) over receivers both call lit. `p99` and
    /// `median` come from a log histogram: upper bin edges, within 2.3 %.
    pub angle: ErrorStats,
    /// Receivers whose statuses differ.
    pub status_mismatches: u64,
    /// Up to [`ErrorSummary::LISTED`] of them.
    pub mismatches: Vec<ReceiverRef>,
    /// The [`ErrorSummary::LISTED`] largest errors, worst first.
    pub worst: Vec<ReceiverRef>,
}

impl ErrorSummary {
    /// How many receivers are listed.
    pub const LISTED: usize = 10;
}

/// One receiver set for one light.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LightSummary {
    /// Index of the light in the scene (0-based).
    pub light: usize,
    /// `point` or `directional`.
    pub kind: &'static str,
    /// Receivers per status.
    pub counts: StatusCounts,
    /// Irradiance over lit receivers, if computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub irradiance: Option<ValueRange>,
    /// Path length over lit receivers, if computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_length: Option<ValueRange>,
    /// The comparison with the CPU reference, if computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorSummary>,
}

/// One receiver set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetSummary {
    /// Its name.
    pub name: String,
    /// `plane`, `environment` or `points`.
    pub kind: &'static str,
    /// `[width, height]` of a grid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolution: Option<[u32; 2]>,
    /// Number of receivers.
    pub receivers: u64,
    /// Per light.
    pub lights: Vec<LightSummary>,
    /// Irradiance summed over lights (scenes with several lights).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_irradiance: Option<ValueRange>,
    /// Files written for this set.
    pub files: Vec<PathBuf>,
}

/// Where the time of a render went, in seconds (`_s`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RenderTimes {
    /// The whole render, files included.
    pub total_s: f64,
    /// Sum of GPU time between the kernel passes' timestamps (`None`
    /// without timestamp queries, or when the GPU did not run).
    pub gpu_kernel_s: Option<f64>,
    /// Wall time of the GPU runs: upload, dispatch, wait, readback.
    pub gpu_wall_s: f64,
    /// The CPU f64 reference (for the error map, or as the backend).
    pub cpu_reference_s: f64,
    /// The colour-bar preview on the CPU.
    pub preview_s: f64,
    /// Colouring and PNG encoding.
    pub png_s: f64,
    /// Raw arrays (`--npz`).
    pub npz_s: f64,
    /// Float maps (`--format exr`).
    pub exr_s: f64,
}

/// Everything a render reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The scene's name.
    pub scene: String,
    /// Where it came from.
    pub source: String,
    /// The GPU adapter, when the GPU ran.
    pub adapter: Option<String>,
    /// The backend that ran.
    pub backend: Backend,
    /// The kernel's solver.
    pub solver: Solver,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Per receiver set.
    pub receivers: Vec<SetSummary>,
    /// Timings.
    pub timing: RenderTimes,
    /// Things the user should know (outputs skipped and why).
    pub notes: Vec<String>,
    /// The scene as it was rendered (resolution overrides applied).
    pub scene_definition: Scene,
}

fn percent(n: u64, total: u64) -> f64 {
    if total == 0 {
        0.0
    } else {
        100.0 * n as f64 / total as f64
    }
}

impl Summary {
    /// The printed summary: a few lines per receiver set.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let on = match &self.adapter {
            Some(a) => format!("GPU {a}"),
            None => "the CPU reference".into(),
        };
        let _ = writeln!(
            s,
            "scene \"{}\" ({}) on {on}, in {:.2} s",
            self.scene, self.source, self.timing.total_s
        );
        for set in &self.receivers {
            let shape = match set.resolution {
                Some([w, h]) => format!("{w} x {h}"),
                None => format!("{} points", set.receivers),
            };
            let _ = writeln!(s, "  {} ({}, {shape}):", set.name, set.kind);
            for l in &set.lights {
                let c = &l.counts;
                let t = c.total();
                let _ = write!(
                    s,
                    "    light {} ({}): {:.1}% lit, {:.1}% shadowed, {:.1}% inside",
                    l.light + 1,
                    l.kind,
                    percent(c.lit, t),
                    percent(c.shadowed, t),
                    percent(c.inside, t)
                );
                if let Some(e) = &l.irradiance {
                    let _ = write!(s, "; irradiance {:.3e} to {:.3e}", e.min, e.max);
                }
                let _ = writeln!(s);
                if let Some(e) = &l.error {
                    let _ = writeln!(
                        s,
                        "      GPU vs CPU f64: max {:.2e} rad, p99 {:.2e}, median {:.2e}; \
                         {} status mismatches",
                        e.angle.max, e.angle.p99, e.angle.median, e.status_mismatches
                    );
                }
            }
        }
        let t = &self.timing;
        if self.adapter.is_some() {
            let kernel = t
                .gpu_kernel_s
                .map_or("n/a".to_string(), |k| format!("{k:.3} s"));
            let _ = writeln!(
                s,
                "  time: GPU kernel {kernel} (GPU runs {:.3} s), CPU reference {:.3} s, \
                 PNG {:.3} s",
                t.gpu_wall_s, t.cpu_reference_s, t.png_s
            );
        } else {
            let _ = writeln!(
                s,
                "  time: CPU reference {:.3} s, PNG {:.3} s",
                t.cpu_reference_s, t.png_s
            );
        }
        for note in &self.notes {
            let _ = writeln!(s, "  note: {note}");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The histogram's quantiles are upper bin edges: at or above the exact
    /// nearest-rank quantile, by at most one bin (10^(1/100) − 1 < 2.33 %).
    const BIN: f64 = 1.0233;

    #[test]
    fn quantiles_are_within_one_bin_above_the_exact_ones() {
        let mut h = ErrorHistogram::default();
        for k in 1..=100 {
            h.add(k as f64 * 1e-6);
        }
        assert_eq!(h.count(), 100);
        for (q, exact) in [(0.5, 50e-6), (0.99, 99e-6), (0.01, 1e-6)] {
            let v = h.quantile(q);
            assert!(v >= exact && v <= exact * BIN, "q {q}: {v:e} vs {exact:e}");
        }
        // Never above the maximum, which is exact.
        let top = 100.0 * 1e-6;
        assert_eq!(h.quantile(1.0), top);
        assert_eq!(h.stats().max, top);
    }

    #[test]
    fn empty_zero_tiny_huge_and_nan_errors() {
        assert_eq!(ErrorHistogram::default().quantile(0.5), 0.0);
        let mut h = ErrorHistogram::default();
        for v in [0.0, 0.0, 0.0, 1e-3] {
            h.add(v);
        }
        assert_eq!(h.quantile(0.5), 0.0);
        assert!(h.quantile(1.0) >= 1e-3);
        // Below the floor: counted in the first bin, at most its edge.
        let mut tiny = ErrorHistogram::default();
        tiny.add(1e-25);
        assert!(tiny.quantile(0.5) <= HISTOGRAM_FLOOR * BIN);
        // Beyond the bins, and NaN: never hidden.
        let mut big = ErrorHistogram::default();
        big.add(1e-7);
        big.add(100.0);
        assert_eq!(big.quantile(1.0), 100.0);
        big.add(f64::NAN);
        assert_eq!(big.stats().max, f64::INFINITY);
        assert_eq!(big.quantile(1.0), f64::INFINITY);
        assert_eq!(big.count(), 3);
    }

    #[test]
    fn value_ranges_ignore_what_is_not_finite() {
        let mut r = ValueRange::empty(None);
        assert_eq!(r.finished(), None);
        for v in [f64::NAN, 3.0, f64::INFINITY, -1.0] {
            r.add(v);
        }
        let r = r.finished().unwrap();
        assert_eq!((r.min, r.max), (-1.0, 3.0));
    }
}
