//! [`Scene::validate`]: every value of a scene checked, the first offending
//! field named.

use glam::DVec3;

use super::format::{MAX_GRID_SIDE, MAX_LIGHTS, MAX_NAME_LEN, MAX_SCENE_WORK, Scene};
use super::receivers::{EnvironmentSpec, PlaneSpec, ReceiverSpec};
use crate::error::Result;
use crate::problem::local_f32;
use crate::problem::{short, short_f64};

impl Scene {
    /// Checks every value, naming the first offending field.
    pub fn validate(&self) -> Result<()> {
        if let Some(name) = &self.name
            && name.trim().is_empty()
        {
            return Err(self.err("name", "must not be empty"));
        }
        if !self.sphere.centre.is_finite() {
            return Err(self.err(
                "sphere.centre",
                format!("{} is not finite", short(self.sphere.centre)),
            ));
        }
        if !(self.sphere.radius.is_finite() && self.sphere.radius > 0.0) {
            return Err(self.err(
                "sphere.radius",
                format!("{} must be finite and > 0", short_f64(self.sphere.radius)),
            ));
        }
        self.validate_lights()?;
        self.validate_receiver_sets()?;
        if self.outputs.is_empty() {
            return Err(self.err("outputs", "ask for at least one output"));
        }
        if self.solver.is_benchmark_only() {
            return Err(self.err(
                "solver",
                format!(
                    "\"{}\" is a benchmark variant of `alhazen report` that computes no reflection",
                    self.solver.name()
                ),
            ));
        }
        Ok(())
    }

    fn validate_lights(&self) -> Result<()> {
        if self.lights.is_empty() {
            return Err(self.err("lights", "give at least one [[lights]] table"));
        }
        if self.lights.len() > MAX_LIGHTS {
            return Err(self.err(
                "lights",
                format!("{} lights, at most {MAX_LIGHTS}", self.lights.len()),
            ));
        }
        for (i, l) in self.lights.iter().enumerate() {
            if !(l.intensity.is_finite() && l.intensity > 0.0) {
                return Err(self.err(
                    format!("lights[{i}].intensity"),
                    format!("{} must be finite and > 0", short_f64(l.intensity)),
                ));
            }
        }
        self.setups().map(|_| ())
    }

    fn validate_receiver_sets(&self) -> Result<()> {
        if self.receivers.is_empty() {
            return Err(self.err("receivers", "give at least one [[receivers]] table"));
        }
        let mut work = 0u64;
        for (i, r) in self.receivers.iter().enumerate() {
            self.validate_receivers(i, r)?;
            if let Some([w, h]) = r.resolution() {
                work += w as u64 * h as u64 * self.lights.len() as u64;
            }
            if let Some(j) = self.receivers[..i]
                .iter()
                .position(|o| o.name() == r.name())
            {
                return Err(self.err(
                    format!("receivers[{i}].name"),
                    format!(
                        "`{}` is also the name of receivers[{j}]; give each receiver set \
                         a distinct `name`",
                        r.name()
                    ),
                ));
            }
        }
        if work > MAX_SCENE_WORK {
            return Err(self.err(
                "receivers",
                format!(
                    "{work} receivers × lights in all, at most {MAX_SCENE_WORK}; \
                     lower the resolutions"
                ),
            ));
        }
        Ok(())
    }

    fn validate_receivers(&self, i: usize, r: &ReceiverSpec) -> Result<()> {
        let field = |f: &str| format!("receivers[{i}].{f}");
        let name = r.name();
        if name.is_empty()
            || name.len() > MAX_NAME_LEN
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(self.err(
                field("name"),
                format!(
                    "`{name}` must be 1 to {MAX_NAME_LEN} letters, digits, `_` or `-` \
                     (it names the output files)"
                ),
            ));
        }
        if let Some([w, h]) = r.resolution()
            && !((1..=MAX_GRID_SIDE).contains(&w) && (1..=MAX_GRID_SIDE).contains(&h))
        {
            return Err(self.err(
                field("resolution"),
                format!("{w} × {h}: each side must be 1 to {MAX_GRID_SIDE}"),
            ));
        }
        match r {
            ReceiverSpec::Plane(p) => self.validate_plane(i, p),
            ReceiverSpec::Environment(e) => self.validate_environment(i, e),
            ReceiverSpec::Points(p) if p.path.as_os_str().is_empty() => {
                Err(self.err(field("path"), "must not be empty"))
            }
            ReceiverSpec::Points(_) => Ok(()),
        }
    }

    fn finite(&self, field: String, v: DVec3) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("{v} is not finite")))
        }
    }

    fn validate_plane(&self, i: usize, p: &PlaneSpec) -> Result<()> {
        let field = |f: &str| format!("receivers[{i}].{f}");
        self.finite(field("corner"), p.corner)?;
        self.finite(field("edge_u"), p.edge_u)?;
        self.finite(field("edge_v"), p.edge_v)?;
        for (f, e) in [("edge_u", p.edge_u), ("edge_v", p.edge_v)] {
            if e.length() == 0.0 || !e.length().is_finite() {
                return Err(self.err(field(f), format!("{e} has zero or infinite length")));
            }
        }
        let normal = p.edge_u.normalize().cross(p.edge_v.normalize()).length();
        if normal < 1e-9 {
            return Err(self.err(
                field("edge_v"),
                "is parallel to edge_u: the plane is degenerate",
            ));
        }
        for (f, v) in [
            ("corner", p.corner),
            ("edge_u", p.corner + p.edge_u),
            ("edge_v", p.corner + p.edge_v),
        ] {
            self.within_f32(&field(f), v)?;
        }
        Ok(())
    }

    fn validate_environment(&self, i: usize, e: &EnvironmentSpec) -> Result<()> {
        let field = |f: &str| format!("receivers[{i}].{f}");
        self.finite(field("centre"), e.centre)?;
        if !(e.radius.is_finite() && e.radius > 0.0) {
            return Err(self.err(
                field("radius"),
                format!("{} must be finite and > 0", short_f64(e.radius)),
            ));
        }
        self.finite(field("up"), e.up)?;
        self.finite(field("forward"), e.forward)?;
        if e.up.length() == 0.0 {
            return Err(self.err(field("up"), "has zero length"));
        }
        let up = e.up.normalize();
        let forward = e.forward - e.forward.dot(up) * up;
        if forward.length() <= 1e-9 * e.forward.length() || forward.length().is_nan() {
            return Err(self.err(
                field("forward"),
                format!(
                    "{} is zero or parallel to up {}",
                    short(e.forward),
                    short(e.up)
                ),
            ));
        }
        self.within_f32(&field("centre"), e.centre)?;
        self.within_f32(&field("radius"), e.centre + e.radius * up)
    }

    /// Receivers are sent to the GPU in sphere-local f32 ([`local_f32`]).
    fn within_f32(&self, field: &str, p: DVec3) -> Result<()> {
        local_f32(self.sphere.to_local(p))
            .map(|_| ())
            .map_err(|e| self.err(field, format!("{p} {e}")))
    }
}
