//! The stress suite's table and its error-against-κ chart.

use std::fmt::Write as _;

use super::types::{
    CHART_ERROR_FLOOR_RAD, Candidate, Category, CategoryRow, Outcome, PointResult, StressReport,
};
use crate::eval::chart::{LogLogChart, PALETTE, Series, SeriesStyle};
use crate::math::compare::ErrorStats;
use crate::problem::Status;

impl StressReport {
    /// True when every row passed.
    pub fn passed(&self) -> bool {
        self.rows.iter().all(|r| r.passed)
    }

    /// Points where some solver failed.
    pub fn failures(&self) -> Vec<&PointResult> {
        self.points
            .iter()
            .filter(|p| {
                !p.reference.ok || p.gpu.is_some_and(|g| !g.ok) || p.gpu_f64.is_some_and(|g| !g.ok)
            })
            .collect()
    }

    /// The table, one row per category and solver, as printed by `alhazen stress`.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<22} {:<18} {:>6} {:>5} {:>10} {:>8} {:>10} {:>11} {:>4}",
            "category",
            "solver",
            "points",
            "lit",
            "max error",
            "max/tol",
            "p99 error",
            "mismatches",
            "pass"
        );
        for r in &self.rows {
            let mismatches = if r.mismatches_outside_band > 0 {
                format!("{}({}!)", r.mismatches, r.mismatches_outside_band)
            } else {
                r.mismatches.to_string()
            };
            // Three decimals say nothing about the f64 reference's ratios.
            let ratio = if r.max_ratio < 1e-3 {
                format!("{:.1e}", r.max_ratio)
            } else {
                format!("{:.3}", r.max_ratio)
            };
            let _ = writeln!(
                out,
                "{:<22} {:<18} {:>6} {:>5} {:>10.2e} {:>8} {:>10.2e} {:>11} {:>4}",
                r.category.map_or("all", Category::name),
                r.candidate.name(),
                r.points,
                r.lit,
                r.max_error,
                ratio,
                r.p99_error,
                mismatches,
                if r.passed { "ok" } else { "FAIL" }
            );
        }
        out
    }

    /// Error against κ for both solvers, with their tolerance lines.
    pub fn chart(&self) -> LogLogChart {
        let mut series = Vec::new();
        let kappas: Vec<f64> = self
            .points
            .iter()
            .map(|p| p.kappa)
            .filter(|k| k.is_finite() && *k > 0.0)
            .collect();
        let lo = kappas.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = kappas.iter().copied().fold(0.0, f64::max);
        for (i, candidate) in [Candidate::Gpu, Candidate::GpuF64, Candidate::Reference]
            .into_iter()
            .enumerate()
        {
            let points: Vec<(f64, f64)> = self
                .points
                .iter()
                .filter_map(|p| {
                    let o = p.outcome(candidate)?;
                    o.error
                        .is_finite()
                        .then(|| (p.kappa, o.error.max(CHART_ERROR_FLOOR_RAD)))
                })
                .collect();
            if points.is_empty() {
                continue;
            }
            series.push(Series {
                name: format!("{} error", candidate.name()),
                colour: PALETTE[2 * i],
                points,
                style: SeriesStyle::Markers,
            });
            if lo <= hi {
                let line = (0..=64)
                    .map(|j| {
                        let k = lo * (hi / lo).powf(j as f64 / 64.0);
                        (k, candidate.tolerance(k))
                    })
                    .collect();
                series.push(Series {
                    name: format!("{} tolerance", candidate.name()),
                    colour: PALETTE[2 * i + 1],
                    points: line,
                    style: SeriesStyle::Line,
                });
            }
        }
        LogLogChart {
            title: "alhazen stress: angular error against conditioning κ".into(),
            subtitle: format!(
                "{}, {}",
                self.date,
                self.adapter.as_deref().unwrap_or("no GPU")
            ),
            x_label: format!(
                "κ: how far N turns (rad) when S or L moves by 2⁻²⁴ of its length; \
                 errors below {} are drawn at it",
                crate::eval::chart::power_of_ten(CHART_ERROR_FLOOR_RAD)
            ),
            y_label: "angle to the truth (rad)".into(),
            series,
        }
    }
}

fn row_for(
    points: &[&PointResult],
    category: Option<Category>,
    candidate: Candidate,
) -> Option<CategoryRow> {
    let outcomes: Vec<(&PointResult, &Outcome)> = points
        .iter()
        .filter_map(|p| Some((*p, p.outcome(candidate)?)))
        .collect();
    if outcomes.is_empty() {
        return None;
    }
    let errors: Vec<f64> = outcomes
        .iter()
        .filter(|(_, o)| !o.error.is_nan())
        .map(|(_, o)| o.error)
        .collect();
    let stats = ErrorStats::from_values(&errors);
    let max_ratio = outcomes
        .iter()
        .filter(|(_, o)| !o.error.is_nan())
        .map(|(_, o)| o.error / o.tolerance)
        .fold(0.0, f64::max);
    let mismatches = outcomes
        .iter()
        .filter(|(p, o)| o.status != p.status)
        .count();
    let mismatches_outside_band = outcomes
        .iter()
        .filter(|(p, o)| o.status != p.status && !p.in_status_band)
        .count();
    Some(CategoryRow {
        category,
        candidate,
        points: outcomes.len(),
        lit: outcomes
            .iter()
            .filter(|(p, _)| p.status == Status::Lit)
            .count(),
        max_error: stats.max,
        max_ratio,
        p99_error: stats.p99,
        mismatches,
        mismatches_outside_band,
        passed: outcomes.iter().all(|(_, o)| o.ok),
    })
}

/// One row per category present and solver, then one per solver over all.
pub(super) fn rows(points: &[PointResult]) -> Vec<CategoryRow> {
    let mut categories: Vec<Category> = points.iter().map(|p| p.category).collect();
    categories.sort();
    categories.dedup();
    let mut rows = Vec::new();
    for candidate in [Candidate::Gpu, Candidate::GpuF64, Candidate::Reference] {
        for &category in &categories {
            let in_category: Vec<&PointResult> =
                points.iter().filter(|p| p.category == category).collect();
            rows.extend(row_for(&in_category, Some(category), candidate));
        }
        let all: Vec<&PointResult> = points.iter().collect();
        rows.extend(row_for(&all, None, candidate));
    }
    rows
}
