//! The truth at each point with its conditioning κ and boundary band, and
//! the judgement of a solver's answer against it (see the module docs of
//! [`crate::eval::stress`]).

use std::f64::consts::{FRAC_PI_2, PI};

use glam::DVec3;

use super::types::{
    Candidate, Conditioned, F32_ROUNDING_UNIT, Outcome, STATUS_BAND_ROUNDING_UNITS,
};
use crate::error::{Error, Result};
use crate::math::compare::{angle_between, pair_error};
use crate::math::real::V3;
use crate::math::truth;
use crate::math::twin::norm2_minus_one;
use crate::problem::{LocalLight, Status};

/// Signed angle of S from the terminator, σ − α_l − α_s, in f64 (negative on
/// the lit side). For reports and coverage checks; the truth decides the
/// status itself.
pub fn terminator_margin(s: DVec3, light: &LocalLight) -> f64 {
    let sigma = angle_between(s, light.xyz());
    let cap = |v: DVec3| norm2_minus_one(V3::from(v)).max(0.0).sqrt().atan();
    let alpha_l = if light.is_directional() {
        FRAC_PI_2
    } else {
        cap(light.xyz())
    };
    sigma - alpha_l - cap(s)
}

/// Radial, in-plane tangent and plane-normal unit vectors of `x` in the
/// plane of S and L (any orthonormal pair when S ∥ L).
fn perturbation_axes(x: DVec3, plane_normal: Option<DVec3>) -> [DVec3; 3] {
    let r = x.normalize();
    let n = plane_normal.unwrap_or_else(|| r.any_orthogonal_vector().normalize());
    [r, n.cross(r).normalize(), n]
}

/// The 12 (10 for a directional light) inputs at `scale` rounding units
/// from (s, light).
fn perturbations(s: DVec3, light: &LocalLight, scale: f64) -> Vec<(DVec3, LocalLight)> {
    let l = light.xyz();
    let n = s.cross(l);
    let n = (n.length() > 0.0).then(|| n.normalize());
    let eps = scale * F32_ROUNDING_UNIT;
    let mut out = Vec::with_capacity(12);
    for axis in perturbation_axes(s, n) {
        for sign in [1.0, -1.0] {
            out.push((s + sign * eps * s.length() * axis, *light));
        }
    }
    let light_axes = perturbation_axes(l, n);
    // Lengthening a direction changes nothing: only turn it.
    let first = usize::from(light.is_directional());
    for axis in &light_axes[first..] {
        for sign in [1.0, -1.0] {
            let moved = l + sign * eps * l.length() * *axis;
            out.push((s, LocalLight(moved.extend(light.0.w))));
        }
    }
    out
}

/// The truth's status at perturbed inputs; `None` when the perturbation
/// has pushed the light onto or into the sphere, where the problem itself
/// ends (a boundary like any other).
fn perturbed_status(s: DVec3, light: &LocalLight) -> Result<Option<Status>> {
    match truth::status(s, light) {
        Ok(status) => Ok(Some(status)),
        Err(Error::LightInsideSphere { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// True when turning S or the light by `scale` rounding units within their
/// plane can carry S through the point exactly behind the sphere (σ = π),
/// which is in the shadow whatever the distances.
fn turns_past_the_antipode(s: DVec3, light: &LocalLight, scale: f64) -> bool {
    let sigma = angle_between(s, light.xyz());
    PI - sigma <= (scale * F32_ROUNDING_UNIT).atan()
}

/// The truth at `s` with its conditioning κ and boundary band (see the
/// module docs).
///
/// The band is where the truth's status changes somewhere along the
/// perturbations of up to 64 rounding units, not only at their ends. Along
/// each of them σ and the distances change monotonically, so the status can
/// change at most once, except where an in-plane turn carries S through the
/// antipode σ = π: there a lit S, far from both the sphere and the axis
/// behind it in absolute terms, can still be a fraction of a rounding unit
/// of angle away from the shadow on the axis (a receiver 1e20 radii away and
/// 1e12 radii off the axis is lit, but a turn of 2⁻²⁶ rad puts it in the
/// shadow). Both are checked.
pub fn condition(s: DVec3, light: &LocalLight) -> Result<Conditioned> {
    let truth = truth::solve(s, light)?;
    let mut in_status_band = truth.status == Status::Lit
        && turns_past_the_antipode(s, light, STATUS_BAND_ROUNDING_UNITS);
    for scale in [STATUS_BAND_ROUNDING_UNITS, 1.0] {
        for (ps, pl) in perturbations(s, light, scale) {
            in_status_band |= perturbed_status(ps, &pl)? != Some(truth.status);
        }
    }
    let mut kappa = f64::NAN;
    if truth.status == Status::Lit {
        kappa = 0.0;
        for (ps, pl) in perturbations(s, light, 1.0) {
            // Perturbations that leave the lit region have no N to compare.
            if perturbed_status(ps, &pl)? == Some(Status::Lit) {
                let moved = truth::solve(ps, &pl)?;
                kappa = kappa.max(angle_between(moved.normal, truth.normal));
            }
        }
    }
    Ok(Conditioned {
        truth,
        kappa,
        in_status_band,
    })
}

/// Judges one solver's answer at a point against the truth.
pub fn judge(candidate: Candidate, c: &Conditioned, status: Status, normal: DVec3) -> Outcome {
    let tolerance = candidate.tolerance(if c.kappa.is_nan() { 0.0 } else { c.kappa });
    if status != c.truth.status {
        return Outcome {
            status,
            error: f64::NAN,
            tolerance,
            ok: c.in_status_band,
        };
    }
    if status != Status::Lit {
        return Outcome {
            status,
            error: f64::NAN,
            tolerance,
            ok: true,
        };
    }
    // A NaN normal for a lit point is the worst error there is.
    let error = pair_error((normal, status), (c.truth.normal, c.truth.status));
    Outcome {
        status,
        error,
        tolerance,
        ok: error <= tolerance,
    }
}
