//! Statistics of one receiver set for one light, accumulated band by band in
//! bounded memory: counts, value ranges, the error histogram and the worst
//! receivers.

use crate::grid::{Band, receiver_position};
use crate::problem::{Sphere, Status, StatusCounts};
use crate::render::paint::LightResults;
use crate::render::plan::Plan;
use crate::render::scale::Scale;
use crate::render::summary::{ErrorHistogram, ErrorSummary, LightSummary, ReceiverRef, ValueRange};
use crate::shader::variant::ReceiverKind;

/// The statistics of one set and one light.
#[derive(Debug, Clone)]
pub struct LightStats {
    counts: StatusCounts,
    irradiance: ValueRange,
    path_length: ValueRange,
    histogram: ErrorHistogram,
    mismatches: u64,
    mismatch_list: Vec<ReceiverRef>,
    worst: Vec<ReceiverRef>,
}

/// Errors order the worst list, NaN (and a missing error) first.
fn error_key(x: &ReceiverRef) -> f64 {
    match x.error {
        Some(e) if !e.is_nan() => e,
        _ => f64::INFINITY,
    }
}

/// The [`ReceiverRef`] of receiver `i` of `band`.
fn receiver_ref(
    band: &Band,
    sphere: &Sphere,
    r: &LightResults,
    i: usize,
    error: Option<f64>,
) -> ReceiverRef {
    let p = match band.kind {
        ReceiverKind::Points => band.points[i].as_vec3(),
        _ => receiver_position(band.kind, &band.geometry, &band.table, &[], i as u32),
    };
    let (index, col_row) = match band.kind {
        ReceiverKind::Points => (band.first_row as u64 + i as u64, None),
        _ => {
            let w = band.width as usize;
            let row = band.first_row + (i / w) as u32;
            (
                row as u64 * w as u64 + (i % w) as u64,
                Some([(i % w) as u32, row]),
            )
        }
    };
    ReceiverRef {
        index,
        col_row,
        position: sphere.to_world(p.as_dvec3()).to_array(),
        status: r.band.status[i],
        reference_status: r.reference[i].status,
        error,
    }
}

impl LightStats {
    /// Empty statistics; the scales are those of the maps' colour bars.
    pub fn new(irradiance: Option<Scale>, path_length: Option<Scale>) -> LightStats {
        LightStats {
            counts: StatusCounts::default(),
            irradiance: ValueRange::empty(irradiance),
            path_length: ValueRange::empty(path_length),
            histogram: ErrorHistogram::default(),
            mismatches: 0,
            mismatch_list: Vec::new(),
            worst: Vec::new(),
        }
    }

    /// Adds one band's results.
    pub fn accumulate(&mut self, plan: &Plan, band: &Band, r: &LightResults) {
        let b = &r.band;
        for (i, &s) in b.status.iter().enumerate() {
            self.counts.add(s);
            if s != Status::Lit {
                continue;
            }
            if plan.wanted.irradiance {
                self.irradiance.add(b.irradiance[i]);
            }
            if plan.wanted.path_length {
                self.path_length.add(b.path_length[i]);
            }
        }
        if plan.error {
            self.accumulate_errors(&plan.lights[0].sphere, band, r);
        }
    }

    fn accumulate_errors(&mut self, sphere: &Sphere, band: &Band, r: &LightResults) {
        for (i, &e) in r.error.iter().enumerate() {
            if r.band.status[i] != r.reference[i].status {
                self.mismatches += 1;
                if self.mismatch_list.len() < ErrorSummary::LISTED {
                    self.mismatch_list
                        .push(receiver_ref(band, sphere, r, i, None));
                }
                continue;
            }
            if e.is_nan() && r.band.status[i] != Status::Lit {
                continue;
            }
            self.histogram.add(e);
            let full = self.worst.len() >= ErrorSummary::LISTED;
            let smallest = self.worst.last().and_then(|w| w.error).unwrap_or(0.0);
            if !full || e > smallest || e.is_nan() {
                self.worst.push(receiver_ref(band, sphere, r, i, Some(e)));
                self.worst
                    .sort_by(|a, b| error_key(b).total_cmp(&error_key(a)));
                self.worst.truncate(ErrorSummary::LISTED);
            }
        }
    }

    /// The summary of light `light`.
    pub fn summary(self, plan: &Plan, light: usize) -> LightSummary {
        LightSummary {
            light,
            kind: if plan.light(light).is_directional() {
                "directional"
            } else {
                "point"
            },
            counts: self.counts,
            irradiance: plan
                .wanted
                .irradiance
                .then(|| self.irradiance.finished())
                .flatten(),
            path_length: plan
                .wanted
                .path_length
                .then(|| self.path_length.finished())
                .flatten(),
            error: plan.error.then(|| ErrorSummary {
                angle: self.histogram.stats(),
                status_mismatches: self.mismatches,
                mismatches: self.mismatch_list,
                worst: self.worst,
            }),
        }
    }
}
