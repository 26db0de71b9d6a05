//! The report's outputs: Markdown tables, JSON and the error-against-time
//! chart.

use std::path::Path;
use std::sync::Arc;

use super::types::Report;
use crate::error::{Error, Result};
use crate::eval::chart::{LogLogChart, PALETTE, Series, SeriesStyle};
use crate::io::{LiveFiles, write_atomic};

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

impl Report {
    /// The report as Markdown tables.
    pub fn to_markdown(&self) -> String {
        let mut md = String::new();
        md.push_str(&format!(
            "Measured {} on **{}**, {} CPU threads. Scene: {}.\n\n",
            self.date, self.adapter, self.cpu_threads, self.scene
        ));
        md.push_str("| variant | receivers | outputs | size | receivers n | compile ms | kernel ms (median [min, max]) | wall ms (median [min, max]) | ns / receiver | throughput / floor |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.timing {
            let kernel = r.kernel.map_or("–".into(), |k| {
                format!("{:.3} [{:.3}, {:.3}]", k.median_ms, k.min_ms, k.max_ms)
            });
            md.push_str(&format!(
                "| {} | {} | {} | {}² | {} | {} | {} | {:.3} [{:.3}, {:.3}] | {:.2} | {} |\n",
                r.name,
                r.receivers,
                r.outputs,
                r.size,
                r.count,
                fmt_opt(r.compile_ms, 1),
                kernel,
                r.wall.median_ms,
                r.wall.min_ms,
                r.wall.max_ms,
                r.ns_per_receiver,
                fmt_opt(r.throughput_vs_floor, 2),
            ));
        }
        md.push_str("\n| job | receivers n | wall ms (median [min, max]) | kernel ms (median [min, max]) | ns / receiver | kernel ns / receiver | wall / kernel |\n|---|---|---|---|---|---|---|\n");
        for j in &self.jobs {
            let kernel = j.kernel.map_or("–".into(), |k| {
                format!("{:.3} [{:.3}, {:.3}]", k.median_ms, k.min_ms, k.max_ms)
            });
            md.push_str(&format!(
                "| {} | {} | {:.3} [{:.3}, {:.3}] | {} | {:.2} | {} | {} |\n",
                j.name,
                j.count,
                j.wall.median_ms,
                j.wall.min_ms,
                j.wall.max_ms,
                kernel,
                j.ns_per_receiver,
                fmt_opt(j.kernel_ns_per_receiver, 2),
                j.wall_over_kernel
                    .map_or("–".into(), |r| format!("{r:.2}×")),
            ));
        }
        md.push_str("\n| variant | workload | max error (rad) | worst error/tolerance | p99 | median | status mismatches |\n|---|---|---|---|---|---|---|\n");
        for e in &self.errors {
            md.push_str(&format!(
                "| {} | {} | {:.2e} | {} | {:.2e} | {:.2e} | {} |\n",
                e.name,
                e.workload,
                e.error.max,
                e.worst_over_tolerance
                    .map_or("–".to_string(), |r| if r < 1e3 {
                        format!("{r:.3}")
                    } else {
                        format!("{r:.2e}")
                    }),
                e.error.p99,
                e.error.median,
                e.status_mismatches
            ));
        }
        md.push_str("\n| target | measured | required | met |\n|---|---|---|---|\n");
        for t in &self.targets {
            md.push_str(&format!(
                "| {} | {:.2}× | {:.1}× | {} |\n",
                t.description,
                t.measured,
                t.required,
                if t.met { "yes" } else { "**no**" }
            ));
        }
        for n in &self.not_available {
            md.push_str(&format!("\nNot available: {n}\n"));
        }
        md
    }

    /// The error-against-time chart: one point per variant and size (grid
    /// rows, max error on the default scene grid), the Pareto front joined.
    pub fn chart(&self) -> LogLogChart {
        // The reference has zero error against itself; draw it at this floor.
        const REFERENCE_ERROR_FLOOR: f64 = 1e-16;
        let error_of = |name: &str| {
            if name.starts_with("cpu f64 reference") {
                return Some(REFERENCE_ERROR_FLOOR);
            }
            self.errors
                .iter()
                .find(|e| e.name == name && e.workload.starts_with("default scene grid"))
                .map(|e| e.error.max.max(REFERENCE_ERROR_FLOOR))
        };
        let mut names: Vec<&str> = Vec::new();
        for r in &self.timing {
            if !names.contains(&r.name.as_str()) {
                names.push(&r.name);
            }
        }
        let mut all = Vec::new();
        let mut series = Vec::new();
        for name in &names {
            let Some(err) = error_of(name) else { continue };
            let points: Vec<(f64, f64)> = self
                .timing
                .iter()
                .filter(|r| r.name == *name && (r.receivers == "grid" || r.name.starts_with("cpu")))
                .map(|r| (r.ns_per_receiver, err))
                .collect();
            all.extend(points.iter().copied());
            series.push(Series {
                name: name.to_string(),
                colour: PALETTE[series.len() % PALETTE.len()],
                points,
                style: SeriesStyle::Markers,
            });
        }
        let mut front: Vec<(f64, f64)> = all
            .iter()
            .copied()
            .filter(|&(t, e)| {
                !all.iter()
                    .any(|&(t2, e2)| (t2 <= t && e2 < e) || (t2 < t && e2 <= e))
            })
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series {
            name: "Pareto front".into(),
            colour: [0, 0, 0],
            points: front,
            style: SeriesStyle::Line,
        });
        LogLogChart {
            title: "Error against run time".into(),
            subtitle: format!(
                "{} - {} (reference drawn at 10⁻¹⁶)",
                self.adapter, self.date
            ),
            x_label: "time per receiver (ns; GPU kernel time, CPU wall time)".into(),
            y_label: "max angular error (rad)".into(),
            series,
        }
    }

    /// Writes `report.md`, `report.json` and `error_vs_time.png` into `dir`,
    /// each atomically, its temporary file listed in `live`.
    pub fn write(&self, dir: &Path, live: &Arc<LiveFiles>) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write {
            path: dir.to_path_buf(),
            error: source,
        })?;
        let md = self.to_markdown();
        write_atomic(&dir.join("report.md"), live, |w| {
            std::io::Write::write_all(w, md.as_bytes())
        })?;
        let json = serde_json::to_string_pretty(self).map_err(|e| Error::Write {
            path: dir.join("report.json"),
            error: std::io::Error::other(e),
        })?;
        write_atomic(&dir.join("report.json"), live, |w| {
            std::io::Write::write_all(w, json.as_bytes())
        })?;
        self.chart()
            .save_png(&dir.join("error_vs_time.png"), live, 1000, 640)
    }
}
