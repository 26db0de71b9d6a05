//! Comparison and statistics: one solver's results against another's (the
//! GPU against the CPU reference, any solver against the truth). This is the
//! one place where an angular error between two results is computed.
//!
//! Angular error is `atan2(|a × b|, a · b)` in f64, which stays accurate for
//! tiny angles where `acos(a · b)` loses half the digits.

use glam::DVec3;
use serde::Serialize;

use crate::problem::Status;

/// Angle between two vectors in radians, accurate for tiny angles.
pub fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The angular error of one receiver between a result under test and the
/// reference: NaN unless both call it lit, +∞ for a lit NaN normal (never
/// hidden). The one definition every comparison in the crate uses.
///
/// ```
/// use alhazen::math::compare::pair_error;
/// use alhazen::Status;
/// use glam::DVec3;
/// assert_eq!(pair_error((DVec3::X, Status::Lit), (DVec3::X, Status::Lit)), 0.0);
/// assert!(pair_error((DVec3::X, Status::Lit), (DVec3::X, Status::Shadowed)).is_nan());
/// assert_eq!(pair_error((DVec3::NAN, Status::Lit), (DVec3::X, Status::Lit)), f64::INFINITY);
/// ```
pub fn pair_error(test: (DVec3, Status), reference: (DVec3, Status)) -> f64 {
    if test.1 != Status::Lit || reference.1 != Status::Lit {
        return f64::NAN;
    }
    let e = angle_between(test.0, reference.0);
    if e.is_nan() { f64::INFINITY } else { e }
}

/// Summary statistics of a sample of non-negative values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Number of values.
    pub count: usize,
    /// Largest value (0 for an empty sample).
    pub max: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Median (nearest rank).
    pub median: f64,
}

impl ErrorStats {
    /// Statistics of `values`; NaNs count as +∞ so that they are never hidden.
    pub fn from_values(values: &[f64]) -> ErrorStats {
        let mut sorted: Vec<f64> = values
            .iter()
            .map(|&v| if v.is_nan() { f64::INFINITY } else { v })
            .collect();
        sorted.sort_by(f64::total_cmp);
        let rank = |q: f64| -> f64 {
            if sorted.is_empty() {
                return 0.0;
            }
            let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
            sorted[i]
        };
        ErrorStats {
            count: sorted.len(),
            max: sorted.last().copied().unwrap_or(0.0),
            p99: rank(0.99),
            median: rank(0.5),
        }
    }
}

/// One receiver where two results differ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Discrepancy {
    /// Receiver index.
    pub index: usize,
    /// Status of the result under test.
    pub status: Status,
    /// Status of the reference.
    pub reference_status: Status,
    /// Angular error in radians (NaN when the statuses differ).
    pub error: f64,
}

/// GPU-vs-CPU comparison of one set of receivers.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Comparison {
    /// Angular error over receivers that both call lit.
    pub error: ErrorStats,
    /// Number of receivers whose statuses differ.
    pub status_mismatches: usize,
    /// Up to [`Comparison::LISTED`] receivers whose statuses differ.
    pub mismatches: Vec<Discrepancy>,
    /// Up to [`Comparison::LISTED`] receivers with the largest errors, worst first.
    pub worst: Vec<Discrepancy>,
    /// Per-receiver angular error (NaN where not both lit).
    #[serde(skip)]
    pub per_receiver: Vec<f64>,
}

impl Comparison {
    /// How many mismatches and worst receivers are listed.
    pub const LISTED: usize = 10;

    /// Compares `(normal, status)` pairs against the reference's.
    pub fn new(test: &[(DVec3, Status)], reference: &[(DVec3, Status)]) -> Comparison {
        let mut per_receiver = Vec::with_capacity(test.len());
        let mut errors = Vec::new();
        let mut mismatches = Vec::new();
        let mut status_mismatches = 0;
        for (index, (&(n, status), &(m, reference_status))) in
            test.iter().zip(reference).enumerate()
        {
            if status != reference_status {
                status_mismatches += 1;
                if mismatches.len() < Self::LISTED {
                    mismatches.push(Discrepancy {
                        index,
                        status,
                        reference_status,
                        error: f64::NAN,
                    });
                }
                per_receiver.push(f64::NAN);
            } else {
                let e = pair_error((n, status), (m, reference_status));
                if !e.is_nan() {
                    errors.push(e);
                }
                per_receiver.push(e);
            }
        }
        let mut order: Vec<usize> = (0..per_receiver.len())
            .filter(|&i| !per_receiver[i].is_nan())
            .collect();
        order.sort_by(|&a, &b| per_receiver[b].total_cmp(&per_receiver[a]));
        let worst = order
            .iter()
            .take(Self::LISTED)
            .map(|&index| Discrepancy {
                index,
                status: test[index].1,
                reference_status: reference[index].1,
                error: per_receiver[index],
            })
            .collect();
        Comparison {
            error: ErrorStats::from_values(&errors),
            status_mismatches,
            mismatches,
            worst,
            per_receiver,
        }
    }
}
