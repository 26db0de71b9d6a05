//! The receiver sets of a scene: plane grids, environment grids and `.npy`
//! points, each read through one flat `[[receivers]]` table so that a
//! wrongly typed value is reported at its key and a key that does not belong
//! to the kind is an error naming it.

use std::path::PathBuf;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::grid::Grid;
use crate::problem::Sphere;

/// A set of receivers: a `[[receivers]]` table, told apart by its `kind`.
///
/// It is read through [`ReceiverTable`] (one flat table of every key) so
/// that a wrongly typed value is reported at its key; a key that does not
/// belong to the kind is an error naming it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "ReceiverTable")]
#[non_exhaustive]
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

impl PlaneSpec {
    /// The receiver grid of this set.
    pub fn grid(&self, sphere: &Sphere) -> Grid {
        Grid::plane(
            self.corner,
            self.edge_u,
            self.edge_v,
            self.resolution,
            sphere,
        )
    }
}

impl EnvironmentSpec {
    /// The receiver grid of this set.
    pub fn grid(&self, sphere: &Sphere) -> Grid {
        Grid::environment(
            self.centre,
            self.radius,
            self.up,
            self.forward,
            self.resolution,
            sphere,
        )
    }
}

impl ReceiverSpec {
    /// The grid of a plane or environment set; `None` for points.
    pub fn grid(&self, sphere: &Sphere) -> Option<Grid> {
        match self {
            ReceiverSpec::Plane(p) => Some(p.grid(sphere)),
            ReceiverSpec::Environment(e) => Some(e.grid(sphere)),
            ReceiverSpec::Points(_) => None,
        }
    }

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

    pub(crate) fn resolution_mut(&mut self) -> Option<&mut [u32; 2]> {
        match self {
            ReceiverSpec::Plane(p) => Some(&mut p.resolution),
            ReceiverSpec::Environment(e) => Some(&mut e.resolution),
            ReceiverSpec::Points(_) => None,
        }
    }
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
