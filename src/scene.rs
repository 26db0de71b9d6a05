//! Scene description and validation: the sphere, the light, the mapping
//! from world coordinates to sphere-local coordinates, and scene files.
//!
//! Every solver in the crate works on the unit sphere at the origin. The
//! world-to-local map `(X - C) / R` is done here, on the host, in f64, so that
//! a sphere far from the origin costs no accuracy on the GPU.
//!
//! A [`Scene`] is what `alhazen render` reads from TOML: the sphere, one or
//! more lights, receiver sets (plane grids, environment grids, `.npy`
//! points), the outputs wanted, the backend and the solver. Every table
//! rejects unknown keys, and [`Scene::validate`] checks every value, naming
//! the offending field in [`Error::Scene`]. The README documents the format.

use std::path::{Path, PathBuf};

use glam::{DVec3, DVec4};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kernel::{Output, Solver};
use crate::solve::Backend;

/// What a receiver sees of the sphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Status {
    /// The receiver sees the light reflected at exactly one point.
    Lit = 0,
    /// The receiver is in the sphere's shadow: no point of the sphere is seen
    /// by both the light and the receiver.
    Shadowed = 1,
    /// The receiver is inside the sphere or on its surface.
    Inside = 2,
}

impl Status {
    /// All statuses, in code order.
    pub const ALL: [Status; 3] = [Status::Lit, Status::Shadowed, Status::Inside];

    /// Decodes the `u8`/`u32` code written by the kernel and to `.npz` files.
    pub fn from_code(code: u32) -> Option<Status> {
        match code {
            0 => Some(Status::Lit),
            1 => Some(Status::Shadowed),
            2 => Some(Status::Inside),
            _ => None,
        }
    }

    /// The code written by the kernel and to `.npz` files.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Lower-case name, as used in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Status::Lit => "lit",
            Status::Shadowed => "shadowed",
            Status::Inside => "inside",
        }
    }
}

/// A sphere in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Centre C.
    pub centre: DVec3,
    /// Radius R > 0.
    pub radius: f64,
}

impl Default for Sphere {
    fn default() -> Self {
        Sphere::UNIT
    }
}

impl Sphere {
    /// The unit sphere at the origin.
    pub const UNIT: Sphere = Sphere {
        centre: DVec3::ZERO,
        radius: 1.0,
    };

    /// A validated sphere: finite centre, finite radius > 0.
    pub fn new(centre: DVec3, radius: f64) -> Result<Sphere> {
        let sphere = Sphere { centre, radius };
        sphere.validate()?;
        Ok(sphere)
    }

    /// Checks that the centre is finite and the radius is finite and > 0.
    pub fn validate(&self) -> Result<()> {
        if !self.centre.is_finite() {
            return Err(Error::InvalidInput(format!(
                "sphere centre {} is not finite",
                self.centre
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::InvalidInput(format!(
                "sphere radius {} must be finite and > 0",
                self.radius
            )));
        }
        Ok(())
    }

    /// Sphere-local coordinates `(p - C) / R` of a world point, in f64.
    pub fn to_local(&self, p: DVec3) -> DVec3 {
        (p - self.centre) / self.radius
    }

    /// World point `C + R n` of a sphere-local point.
    pub fn to_world(&self, n: DVec3) -> DVec3 {
        self.centre + self.radius * n
    }
}

/// A light in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Light {
    /// A point light at this position.
    Point(DVec3),
    /// A light at infinity in this direction (from the scene towards the light).
    Directional(DVec3),
}

/// A light in sphere-local homogeneous form: `w = 1` for a point light at
/// `xyz`, `w = 0` for a directional light towards unit `xyz`. This is the form
/// that the WGSL `reflection_point` takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalLight(pub DVec4);

impl LocalLight {
    /// True for a light at infinity.
    pub fn is_directional(&self) -> bool {
        self.0.w == 0.0
    }

    /// Position (point light) or unit direction (directional light).
    pub fn xyz(&self) -> DVec3 {
        self.0.truncate()
    }

    /// The same light rounded to f32, as the GPU kernel receives it.
    pub fn to_f32(&self) -> [f32; 4] {
        let v = self.0.as_vec4();
        [v.x, v.y, v.z, v.w]
    }

    /// The f32-rounded light widened back to f64: the exact input the kernel sees.
    pub fn rounded_to_f32(&self) -> LocalLight {
        LocalLight(self.0.as_vec4().as_dvec4())
    }
}

/// A validated sphere and light: the fixed part of a reflection problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    /// The sphere.
    pub sphere: Sphere,
    /// The light.
    pub light: Light,
}

impl Setup {
    /// Validates a sphere and light: finite values, R > 0, a point light
    /// strictly outside the sphere, a non-zero direction.
    pub fn new(sphere: Sphere, light: Light) -> Result<Setup> {
        sphere.validate()?;
        let setup = Setup { sphere, light };
        setup.local_light()?;
        Ok(setup)
    }

    /// The light in sphere-local homogeneous form, computed in f64.
    pub fn local_light(&self) -> Result<LocalLight> {
        match self.light {
            Light::Point(p) => {
                if !p.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light position {p} is not finite"
                    )));
                }
                let local = self.sphere.to_local(p);
                let distance = local.length();
                if distance.is_nan() || distance <= 1.0 {
                    return Err(Error::LightInsideSphere { distance });
                }
                if !local.as_vec3().is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light position {p} is too far from the sphere for f32 \
                         ({distance:e} radii); use a directional light"
                    )));
                }
                Ok(LocalLight(local.extend(1.0)))
            }
            Light::Directional(d) => {
                if !d.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light direction {d} is not finite"
                    )));
                }
                let len = d.length();
                if len == 0.0 || !len.is_finite() {
                    return Err(Error::InvalidInput(format!(
                        "light direction {d} has zero or non-finite length"
                    )));
                }
                Ok(LocalLight((d / len).extend(0.0)))
            }
        }
    }
}

/// The built-in default scene, also shipped as `scenes/default.toml`: what
/// bare `alhazen` renders.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../scenes/default.toml");

/// Longest side of a grid, in receivers.
pub const MAX_GRID_SIDE: u32 = 16384;

/// Most receiver evaluations (receivers × lights, over all receiver sets)
/// in one scene: four full-size 16384 × 16384 grids.
pub const MAX_SCENE_WORK: u64 = 1 << 30;

/// Most lights in one scene.
pub const MAX_LIGHTS: usize = 16;

/// Longest receiver-set name; names become file names.
pub const MAX_NAME_LEN: usize = 64;

/// A scene: what `alhazen render` reads from a TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name shown in summaries and map keys; defaults to the file stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The mirrored sphere.
    pub sphere: Sphere,
    /// One or more lights (`[[lights]]` tables).
    pub lights: Vec<SceneLight>,
    /// One or more receiver sets (`[[receivers]]` tables).
    pub receivers: Vec<ReceiverSpec>,
    /// What to compute and write; see [`SceneOutput`].
    #[serde(default = "SceneOutput::defaults")]
    pub outputs: Vec<SceneOutput>,
    /// Where to solve.
    #[serde(default)]
    pub backend: Backend,
    /// The kernel's root finder.
    #[serde(default)]
    pub solver: Solver,
    /// Where the scene came from, for messages: a path or `built-in default`.
    #[serde(skip)]
    pub source: String,
    /// Directory that relative paths in the scene are resolved against.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// One light of a scene: exactly one of `position` (a point light) and
/// `direction` (a light at infinity, from the scene towards the light).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneLight {
    /// Position of a point light, world coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<DVec3>,
    /// Direction towards a light at infinity (any non-zero length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<DVec3>,
    /// Point light: radiant intensity (power per steradian). Directional
    /// light: irradiance of the beam, normal to it. Default 1.
    #[serde(default = "one")]
    pub intensity: f64,
}

fn one() -> f64 {
    1.0
}

impl SceneLight {
    /// The light, or a message about what is wrong and the field it names.
    fn light(&self) -> std::result::Result<Light, (&'static str, String)> {
        match (self.position, self.direction) {
            (Some(p), None) => Ok(Light::Point(p)),
            (None, Some(d)) => Ok(Light::Directional(d)),
            (Some(_), Some(_)) => Err((
                "position",
                "give either `position` (a point light) or `direction` (a light at \
                 infinity), not both"
                    .into(),
            )),
            (None, None) => Err((
                "position",
                "missing: give `position` (a point light) or `direction` (a light at infinity)"
                    .into(),
            )),
        }
    }
}

/// A set of receivers: a `[[receivers]]` table, told apart by its `kind`.
///
/// It is read through [`ReceiverTable`] (one flat table of every key) so
/// that a wrongly typed value is reported at its key; a key that does not
/// belong to the kind is an error naming it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "ReceiverTable")]
pub enum ReceiverSpec {
    /// A rectangular grid on a plane (a wall, a floor).
    Plane(PlaneSpec),
    /// An equirectangular (latitude-longitude) map of directions.
    Environment(EnvironmentSpec),
    /// Points read from an (n, 3) `.npy` file.
    Points(PointsSpec),
}

/// A plane grid: the parallelogram `corner + a·edge_u + b·edge_v`, a, b in
/// [0, 1], sampled at cell centres. In the maps `edge_u` runs left to right
/// and `edge_v` bottom to top, so `corner` is the bottom-left corner and the
/// plane is seen from the side that `edge_u × edge_v` points to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// Name used in file names; defaults to `plane`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Bottom-left corner, world coordinates.
    pub corner: DVec3,
    /// Edge from the corner to the bottom-right corner.
    pub edge_u: DVec3,
    /// Edge from the corner to the top-left corner.
    pub edge_v: DVec3,
    /// Receivers along `edge_u` and along `edge_v`: `[width, height]`.
    pub resolution: [u32; 2],
}

/// An environment grid: receivers at `radius` from `centre` in every
/// direction, in an equirectangular map. Columns run in longitude from −180°
/// (left) to +180° (right), 0° being `forward`, +90° being `up × forward`;
/// rows run in latitude from +90° (`up`, top) to −90° (bottom).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    /// Name used in file names; defaults to `environment`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Centre of the map, world coordinates (often the sphere centre).
    pub centre: DVec3,
    /// Distance of the receivers from `centre`.
    pub radius: f64,
    /// `[width, height]`; 2:1 gives square pixels in angle.
    pub resolution: [u32; 2],
    /// The map's north pole; default +z.
    #[serde(default = "default_up")]
    pub up: DVec3,
    /// Longitude 0 (the map's centre column); default +x. Only its part
    /// perpendicular to `up` counts.
    #[serde(default = "default_forward")]
    pub forward: DVec3,
}

fn default_up() -> DVec3 {
    DVec3::Z
}

fn default_forward() -> DVec3 {
    DVec3::X
}

/// Receivers read from a float32 or float64 `.npy` array of shape (n, 3),
/// world coordinates. They have no raster, so they give no PNG maps: only
/// the summary and, with `--npz`, the raw arrays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointsSpec {
    /// Name used in file names; defaults to `points`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The `.npy` file, relative to the scene file's directory.
    pub path: PathBuf,
}

/// The kinds of receiver sets, as written in `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReceiverSetKind {
    /// [`PlaneSpec`].
    Plane,
    /// [`EnvironmentSpec`].
    Environment,
    /// [`PointsSpec`].
    Points,
}

/// Every key a `[[receivers]]` table may have; [`ReceiverSpec`] is made
/// from it, checking that the keys fit the kind.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReceiverTable {
    /// Which kind of set.
    pub kind: ReceiverSetKind,
    /// See [`PlaneSpec::name`].
    pub name: Option<String>,
    /// Plane: [`PlaneSpec::corner`].
    pub corner: Option<DVec3>,
    /// Plane: [`PlaneSpec::edge_u`].
    pub edge_u: Option<DVec3>,
    /// Plane: [`PlaneSpec::edge_v`].
    pub edge_v: Option<DVec3>,
    /// Plane and environment: `[width, height]`.
    pub resolution: Option<[u32; 2]>,
    /// Environment: [`EnvironmentSpec::centre`].
    pub centre: Option<DVec3>,
    /// Environment: [`EnvironmentSpec::radius`].
    pub radius: Option<f64>,
    /// Environment: [`EnvironmentSpec::up`].
    pub up: Option<DVec3>,
    /// Environment: [`EnvironmentSpec::forward`].
    pub forward: Option<DVec3>,
    /// Points: [`PointsSpec::path`].
    pub path: Option<PathBuf>,
}

impl TryFrom<ReceiverTable> for ReceiverSpec {
    type Error = String;

    fn try_from(t: ReceiverTable) -> std::result::Result<Self, String> {
        let kind = match t.kind {
            ReceiverSetKind::Plane => "plane",
            ReceiverSetKind::Environment => "environment",
            ReceiverSetKind::Points => "points",
        };
        let present = [
            ("corner", t.corner.is_some()),
            ("edge_u", t.edge_u.is_some()),
            ("edge_v", t.edge_v.is_some()),
            ("resolution", t.resolution.is_some()),
            ("centre", t.centre.is_some()),
            ("radius", t.radius.is_some()),
            ("up", t.up.is_some()),
            ("forward", t.forward.is_some()),
            ("path", t.path.is_some()),
        ];
        let allowed: &[&str] = match t.kind {
            ReceiverSetKind::Plane => &["corner", "edge_u", "edge_v", "resolution"],
            ReceiverSetKind::Environment => &["centre", "radius", "resolution", "up", "forward"],
            ReceiverSetKind::Points => &["path"],
        };
        if let Some((key, _)) = present
            .iter()
            .find(|(key, on)| *on && !allowed.contains(key))
        {
            return Err(format!(
                "unknown field `{key}` for kind = \"{kind}\", expected one of `kind`, `name`, `{}`",
                allowed.join("`, `")
            ));
        }
        let missing = |key: &str| format!("missing field `{key}` for kind = \"{kind}\"");
        Ok(match t.kind {
            ReceiverSetKind::Plane => ReceiverSpec::Plane(PlaneSpec {
                name: t.name,
                corner: t.corner.ok_or_else(|| missing("corner"))?,
                edge_u: t.edge_u.ok_or_else(|| missing("edge_u"))?,
                edge_v: t.edge_v.ok_or_else(|| missing("edge_v"))?,
                resolution: t.resolution.ok_or_else(|| missing("resolution"))?,
            }),
            ReceiverSetKind::Environment => ReceiverSpec::Environment(EnvironmentSpec {
                name: t.name,
                centre: t.centre.ok_or_else(|| missing("centre"))?,
                radius: t.radius.ok_or_else(|| missing("radius"))?,
                resolution: t.resolution.ok_or_else(|| missing("resolution"))?,
                up: t.up.unwrap_or_else(default_up),
                forward: t.forward.unwrap_or_else(default_forward),
            }),
            ReceiverSetKind::Points => ReceiverSpec::Points(PointsSpec {
                name: t.name,
                path: t.path.ok_or_else(|| missing("path"))?,
            }),
        })
    }
}

impl ReceiverSpec {
    /// The kind, as written in the scene file.
    pub fn kind(&self) -> &'static str {
        match self {
            ReceiverSpec::Plane(_) => "plane",
            ReceiverSpec::Environment(_) => "environment",
            ReceiverSpec::Points(_) => "points",
        }
    }

    /// The name used in file names: `name`, or the kind.
    pub fn name(&self) -> &str {
        let name = match self {
            ReceiverSpec::Plane(p) => &p.name,
            ReceiverSpec::Environment(e) => &e.name,
            ReceiverSpec::Points(p) => &p.name,
        };
        name.as_deref().unwrap_or(self.kind())
    }

    /// `[width, height]` of a grid; `None` for points.
    pub fn resolution(&self) -> Option<[u32; 2]> {
        match self {
            ReceiverSpec::Plane(p) => Some(p.resolution),
            ReceiverSpec::Environment(e) => Some(e.resolution),
            ReceiverSpec::Points(_) => None,
        }
    }

    fn resolution_mut(&mut self) -> Option<&mut [u32; 2]> {
        match self {
            ReceiverSpec::Plane(p) => Some(&mut p.resolution),
            ReceiverSpec::Environment(e) => Some(&mut e.resolution),
            ReceiverSpec::Points(_) => None,
        }
    }
}

/// One thing a scene asks for: a kernel [`Output`] (named by
/// [`Output::name`]) or `error`, the GPU-vs-CPU angular error map, which
/// needs the CPU reference and the GPU's normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum SceneOutput {
    /// A per-receiver output of the kernel.
    Kernel(Output),
    /// The angular error of the GPU's normal against the CPU f64 reference.
    Error,
}

impl SceneOutput {
    /// Every output a scene can ask for.
    pub fn all() -> Vec<SceneOutput> {
        let mut all: Vec<SceneOutput> = Output::ALL.iter().map(|&o| Self::Kernel(o)).collect();
        all.push(SceneOutput::Error);
        all
    }

    /// What a scene without `outputs` gets.
    pub fn defaults() -> Vec<SceneOutput> {
        vec![
            SceneOutput::Kernel(Output::Normal),
            SceneOutput::Kernel(Output::Mask),
            SceneOutput::Kernel(Output::Irradiance),
            SceneOutput::Error,
        ]
    }

    /// The name, as in scene files and output file names.
    pub fn name(self) -> &'static str {
        match self {
            SceneOutput::Kernel(o) => o.name(),
            SceneOutput::Error => "error",
        }
    }
}

impl TryFrom<String> for SceneOutput {
    type Error = String;

    fn try_from(name: String) -> std::result::Result<Self, String> {
        SceneOutput::all()
            .into_iter()
            .find(|o| o.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = SceneOutput::all().iter().map(|o| o.name()).collect();
                format!(
                    "unknown output `{name}`, expected one of {}",
                    names.join(", ")
                )
            })
    }
}

impl From<SceneOutput> for String {
    fn from(o: SceneOutput) -> String {
        o.name().to_string()
    }
}

/// One validated light with its intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LitSetup {
    /// Sphere and light.
    pub setup: Setup,
    /// See [`SceneLight::intensity`].
    pub intensity: f64,
}

impl Scene {
    /// Parses and validates a scene from TOML text. `source` names it in
    /// messages and `base_dir` resolves its relative paths.
    pub fn from_toml(text: &str, source: &str, base_dir: &Path) -> Result<Scene> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| Error::BadFile {
            path: PathBuf::from(source),
            message: format!("not a valid scene: {e}"),
        })?;
        scene.source = source.to_string();
        scene.base_dir = base_dir.to_path_buf();
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::BadFile {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let base_dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Scene::from_toml(&text, &path.display().to_string(), &base_dir)
    }

    /// The built-in default scene ([`DEFAULT_SCENE_TOML`]).
    pub fn default_scene() -> Result<Scene> {
        Scene::from_toml(DEFAULT_SCENE_TOML, "built-in default", Path::new("."))
    }

    /// The name shown in summaries: `name`, else the file stem of `source`.
    pub fn display_name(&self) -> String {
        if let Some(name) = &self.name {
            return name.clone();
        }
        Path::new(&self.source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty() && self.source != "built-in default")
            .unwrap_or_else(|| "default".into())
    }

    /// Sets the resolution of every grid, e.g. for a quick preview.
    pub fn set_grid_resolution(&mut self, resolution: [u32; 2]) -> Result<()> {
        for r in &mut self.receivers {
            if let Some(res) = r.resolution_mut() {
                *res = resolution;
            }
        }
        self.validate()
    }

    /// True when the scene asks for `output`.
    pub fn wants(&self, output: SceneOutput) -> bool {
        self.outputs.contains(&output)
    }

    /// The validated lights with the sphere.
    pub fn setups(&self) -> Result<Vec<LitSetup>> {
        self.lights
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let light = l
                    .light()
                    .map_err(|(f, m)| self.err(format!("lights[{i}].{f}"), m))?;
                let field = match light {
                    Light::Point(_) => "position",
                    Light::Directional(_) => "direction",
                };
                let setup = Setup::new(self.sphere, light)
                    .map_err(|e| self.err(format!("lights[{i}].{field}"), e.to_string()))?;
                Ok(LitSetup {
                    setup,
                    intensity: l.intensity,
                })
            })
            .collect()
    }

    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Scene {
            scene: self.source.clone(),
            field: field.into(),
            message: message.into(),
        }
    }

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
                format!("{} is not finite", self.sphere.centre),
            ));
        }
        if !(self.sphere.radius.is_finite() && self.sphere.radius > 0.0) {
            return Err(self.err(
                "sphere.radius",
                format!("{} must be finite and > 0", self.sphere.radius),
            ));
        }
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
                    format!("{} must be finite and > 0", l.intensity),
                ));
            }
        }
        self.setups()?;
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
        if self.outputs.is_empty() {
            return Err(self.err("outputs", "ask for at least one output"));
        }
        Ok(())
    }

    fn validate_receivers(&self, i: usize, r: &ReceiverSpec) -> Result<()> {
        let field = |f: &str| format!("receivers[{i}].{f}");
        let finite = |f: &str, v: DVec3| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(self.err(field(f), format!("{v} is not finite")))
            }
        };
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
            ReceiverSpec::Plane(p) => {
                finite("corner", p.corner)?;
                finite("edge_u", p.edge_u)?;
                finite("edge_v", p.edge_v)?;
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
            }
            ReceiverSpec::Environment(e) => {
                finite("centre", e.centre)?;
                if !(e.radius.is_finite() && e.radius > 0.0) {
                    return Err(self.err(
                        field("radius"),
                        format!("{} must be finite and > 0", e.radius),
                    ));
                }
                finite("up", e.up)?;
                finite("forward", e.forward)?;
                if e.up.length() == 0.0 {
                    return Err(self.err(field("up"), "has zero length"));
                }
                let up = e.up.normalize();
                let forward = e.forward - e.forward.dot(up) * up;
                if forward.length() <= 1e-9 * e.forward.length() || forward.length().is_nan() {
                    return Err(self.err(
                        field("forward"),
                        format!("{} is zero or parallel to up {}", e.forward, e.up),
                    ));
                }
                self.within_f32(&field("centre"), e.centre)?;
                self.within_f32(&field("radius"), e.centre + e.radius * up)?;
            }
            ReceiverSpec::Points(p) => {
                if p.path.as_os_str().is_empty() {
                    return Err(self.err(field("path"), "must not be empty"));
                }
            }
        }
        Ok(())
    }

    /// Receivers are sent to the GPU in sphere-local f32.
    fn within_f32(&self, field: &str, p: DVec3) -> Result<()> {
        let local = self.sphere.to_local(p);
        if local.as_vec3().is_finite() && local.length() < 1e30 {
            Ok(())
        } else {
            Err(self.err(
                field,
                format!(
                    "{p} is {:e} radii from the sphere, beyond f32 range",
                    local.length()
                ),
            ))
        }
    }

    /// The `.npy` path of a points set, resolved against [`Scene::base_dir`].
    pub fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.base_dir.join(path)
        }
    }
}
