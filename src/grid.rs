//! Receiver grids on the host: a plane or environment receiver set of a
//! scene turned into the sphere-local f32 parameters of the kernel's grid
//! modes, in f64, and cut into [`Band`]s of whole rows so that memory is
//! bounded whatever the resolution. A band is the grid's dispatch started at
//! its first row, so banding changes no receiver.
//!
//! [`receiver_position`] is the f32 CPU twin of the WGSL `receiver_position`
//! in `kernel.wgsl`, with the same operations in the same order, so that the
//! CPU reference is evaluated at exactly the receivers the GPU solved (a
//! driver that fuses multiply-adds may differ by an ulp).

use std::f64::consts::PI;
use std::ops::Range;

use glam::{DVec3, Vec3};

use crate::gpu::kernel::pack_local;
use crate::gpu::params::{EnvGrid, KernelParams, PlaneGrid, env_table_f32, env_table_f64};
use crate::problem::{LocalLight, Sphere, WorldPoint};
use crate::shader::variant::ReceiverKind;

/// Default receivers per band (a band is at least one row): 2¹⁸ keeps the
/// host arrays of a band, for all outputs and the reference, near 50 MiB.
pub const BAND_RECEIVERS: u64 = 1 << 18;

/// A plane or environment grid of receivers, in world coordinates (f64).
///
/// A grid is solved in bands of whole rows ([`Grid::band_rows`],
/// [`Grid::band`]), each through a [`BandSolver`](crate::solve::BandSolver):
/// on the GPU the kernel generates the receivers itself from the band's
/// parameters, on the CPU from the same f64 positions.
///
/// ```
/// use alhazen::glam::DVec3;
/// use alhazen::grid::{BAND_RECEIVERS, Grid};
/// use alhazen::solve::{BandLight, BandSolver, CpuBands, Wanted};
/// use alhazen::{Light, Precision, Setup, Sphere, Status};
///
/// // A ball 1 m up under a lamp, and the 8 m × 8 m floor around it.
/// let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 0.5)?;
/// let setup = Setup::new(sphere, Light::Point(DVec3::new(1.0, 0.0, 3.0)))?;
/// let floor = Grid::plane(DVec3::new(-4.0, -4.0, 0.0), DVec3::X * 8.0, DVec3::Y * 8.0, [64, 64], &sphere);
/// let light = BandLight { light: setup.local_light()?, sphere, intensity: 1.0 };
/// let wanted = Wanted { normal: true, irradiance: true, ..Default::default() };
/// let mut cpu = CpuBands::at(Precision::F64);
/// let mut lit = 0;
/// for rows in floor.band_rows(BAND_RECEIVERS) {
///     let solved = cpu.solve_band(&floor.band(rows), &light, wanted)?;
///     lit += solved.status.iter().filter(|&&s| s == Status::Lit).count();
/// }
/// assert!(lit > 0 && lit < 64 * 64);
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// [`ReceiverKind::PlaneGrid`] or [`ReceiverKind::EnvGrid`].
    pub kind: ReceiverKind,
    /// Columns.
    pub width: u32,
    /// Rows; row 0 is the top row of the map.
    pub height: u32,
    /// Plane: top-left corner of the map. Environment: the centre.
    origin: DVec3,
    /// Plane: step between columns. Environment: longitude 0 × radius.
    axis_u: DVec3,
    /// Plane: step between rows (downwards). Environment: longitude +90° × radius.
    axis_v: DVec3,
    /// Environment: up × radius.
    axis_w: DVec3,
    /// The sphere, for the world-to-local map.
    sphere: Sphere,
}

impl Grid {
    /// A plane grid: the parallelogram `corner + a·edge_u + b·edge_v`
    /// sampled at `[width, height]` cell centres. Row 0 (the map's top row)
    /// runs along `corner + edge_v`, so that `edge_v` points up in the map.
    ///
    /// ```
    /// use alhazen::grid::Grid;
    /// use alhazen::Sphere;
    /// use glam::DVec3;
    /// let g = Grid::plane(DVec3::ZERO, DVec3::X, DVec3::Y, [2, 2], &Sphere::UNIT);
    /// assert_eq!(g.world_position(0, 1), DVec3::new(0.25, 0.25, 0.0));
    /// ```
    pub fn plane(
        corner: DVec3,
        edge_u: DVec3,
        edge_v: DVec3,
        [width, height]: [u32; 2],
        sphere: &Sphere,
    ) -> Grid {
        Grid {
            kind: ReceiverKind::PlaneGrid,
            width,
            height,
            origin: corner + edge_v,
            axis_u: edge_u / width as f64,
            axis_v: -edge_v / height as f64,
            axis_w: DVec3::ZERO,
            sphere: *sphere,
        }
    }

    /// An equirectangular grid of receivers at `radius` from `centre`:
    /// columns in longitude from −180° to 180°, 0° along the part of
    /// `forward` perpendicular to `up`, rows in latitude from `up` down.
    pub fn environment(
        centre: DVec3,
        radius: f64,
        up: DVec3,
        forward: DVec3,
        [width, height]: [u32; 2],
        sphere: &Sphere,
    ) -> Grid {
        let up = up.normalize();
        let forward = (forward - forward.dot(up) * up).normalize();
        let east = up.cross(forward);
        Grid {
            kind: ReceiverKind::EnvGrid,
            width,
            height,
            origin: centre,
            axis_u: forward * radius,
            axis_v: east * radius,
            axis_w: up * radius,
            sphere: *sphere,
        }
    }

    /// Number of receivers.
    pub fn len(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// True when the grid has no receivers (never, for a validated scene).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows per band of at most `band_receivers` receivers, at least one.
    pub fn rows_per_band(&self, band_receivers: u64) -> u32 {
        (band_receivers / self.width.max(1) as u64).clamp(1, self.height.max(1) as u64) as u32
    }

    /// The bands covering the grid, top to bottom, each of at most
    /// `band_receivers` receivers (and at least one row).
    pub fn band_rows(&self, band_receivers: u64) -> impl Iterator<Item = Range<u32>> + '_ {
        let step = self.rows_per_band(band_receivers);
        (0..self.height)
            .step_by(step as usize)
            .map(move |r| r..(r + step).min(self.height))
    }

    /// Longitude of column `col` (radians, −π..π, cell centres).
    pub fn longitude(&self, col: u32) -> f64 {
        -PI + (col as f64 + 0.5) * (2.0 * PI / self.width as f64)
    }

    /// Latitude of row `row` (radians, π/2 at the top, cell centres).
    pub fn latitude(&self, row: u32) -> f64 {
        PI / 2.0 - (row as f64 + 0.5) * (PI / self.height as f64)
    }

    /// For an environment grid, the fractional (column, row) where the
    /// direction `dir` (from the centre) falls; `None` for a plane grid.
    pub fn direction_position(&self, dir: DVec3) -> Option<(f64, f64)> {
        if self.kind != ReceiverKind::EnvGrid || dir.length() == 0.0 {
            return None;
        }
        let d = dir.normalize();
        let lon = d.dot(self.axis_v).atan2(d.dot(self.axis_u));
        let lat = (d.dot(self.axis_w.normalize())).clamp(-1.0, 1.0).asin();
        Some((
            (lon + PI) / (2.0 * PI) * self.width as f64,
            (PI / 2.0 - lat) / PI * self.height as f64,
        ))
    }

    /// The exact world position of receiver (`col`, `row`), in f64. The
    /// receivers solved are this position rounded through the f32
    /// sphere-local parameters (see [`Band::positions`]).
    pub fn world_position(&self, col: u32, row: u32) -> DVec3 {
        match self.kind {
            ReceiverKind::EnvGrid => {
                let (lon, lat) = (self.longitude(col), self.latitude(row));
                self.origin
                    + lat.cos() * (lon.cos() * self.axis_u + lon.sin() * self.axis_v)
                    + lat.sin() * self.axis_w
            }
            _ => self.origin + (col as f64 + 0.5) * self.axis_u + (row as f64 + 0.5) * self.axis_v,
        }
    }

    /// The band of rows `rows`: the grid's kernel geometry and table, in
    /// sphere-local f32, with `first` at the band's first receiver. The
    /// receivers are those of a dispatch over the whole grid, bit for bit,
    /// however the grid is cut into bands.
    pub fn band(&self, rows: Range<u32>) -> Band {
        let mut geometry: KernelParams = bytemuck::Zeroable::zeroed();
        let mut table = Vec::new();
        let mut table_f64 = Vec::new();
        let corner = WorldPoint(self.origin);
        if self.kind == ReceiverKind::EnvGrid {
            let grid = EnvGrid {
                centre: corner,
                axes: [self.axis_u, self.axis_v, self.axis_w],
                width: self.width,
            };
            geometry.set_env_geometry(&self.sphere, &grid, rows.clone());
            // Every column's longitude, then every row's latitude: W + H
            // entries, at most 256 KiB.
            let lon: Vec<f64> = (0..self.width).map(|c| self.longitude(c)).collect();
            let lat: Vec<f64> = (0..self.height).map(|r| self.latitude(r)).collect();
            table = env_table_f32(&lon, &lat);
            table_f64 = env_table_f64(&lon, &lat);
        } else {
            let grid = PlaneGrid {
                corner,
                step_u: self.axis_u,
                step_v: self.axis_v,
                width: self.width,
            };
            geometry.set_plane_geometry(&self.sphere, &grid, rows.clone());
        }
        geometry.count = 0;
        Band {
            kind: self.kind,
            first_row: rows.start,
            rows: rows.end - rows.start,
            width: self.width,
            geometry,
            table,
            table_f64,
            points: Vec::new(),
        }
    }
}

/// A band of receivers: whole rows of a grid, or a chunk of a points set.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Where the receivers come from.
    pub kind: ReceiverKind,
    /// Grid: index of the band's first row. Points: index of the first point.
    pub first_row: u32,
    /// Grid: rows in the band. Points: 1.
    pub rows: u32,
    /// Grid: columns. Points: the number of points.
    pub width: u32,
    /// Kernel parameters with the grid geometry (`origin`, `axis_*`,
    /// `width`) and `first` (the band's first row in the grid) set,
    /// and the light, sphere and count not.
    pub geometry: KernelParams,
    /// Environment grids: (cos, sin) of each column's longitude, then of
    /// each row's latitude (the `grid_table` binding).
    pub table: Vec<[f32; 2]>,
    /// Environment grids: the same table in f64, for the f64 end-to-end kernel.
    pub table_f64: Vec<[f64; 2]>,
    /// Points: sphere-local receivers in f64; the GPU gets them rounded to
    /// f32 ([`Band::packed_points`]), the CPU solves them as they are.
    pub points: Vec<DVec3>,
}

impl Band {
    /// A band of sphere-local points, the first being point `first` of its set.
    pub fn points(points: Vec<DVec3>, first: u32) -> Band {
        Band {
            kind: ReceiverKind::Points,
            first_row: first,
            rows: 1,
            width: points.len() as u32,
            geometry: bytemuck::Zeroable::zeroed(),
            table: Vec::new(),
            table_f64: Vec::new(),
            points,
        }
    }

    /// Receivers in the band.
    pub fn len(&self) -> usize {
        match self.kind {
            ReceiverKind::Points => self.points.len(),
            _ => self.rows as usize * self.width as usize,
        }
    }

    /// True when the band has no receivers.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kernel parameters of this band for one light.
    pub fn params(&self, light: &LocalLight, sphere: &Sphere, intensity: f64) -> KernelParams {
        KernelParams::local(light, sphere, intensity as f32, 0).with_geometry_of(&self.geometry)
    }

    /// Points: the receivers rounded to f32 and padded, as uploaded.
    pub fn packed_points(&self) -> Vec<[f32; 4]> {
        pack_local(self.points.iter().copied())
    }

    /// The sphere-local f32 position of every receiver of the band, as the
    /// kernel computes it ([`receiver_position`]), in band order.
    pub fn positions(&self) -> Vec<Vec3> {
        match self.kind {
            ReceiverKind::Points => self.points.iter().map(|p| p.as_vec3()).collect(),
            _ => (0..self.len() as u32)
                .map(|i| receiver_position(self.kind, &self.geometry, &self.table, &[], i))
                .collect(),
        }
    }

    /// The receivers in f64 as the f64 end-to-end kernel takes them: points
    /// exactly as given, grid receivers generated in f64 (from the f64 grid
    /// parameters and, for environment grids, the f64 table).
    pub fn positions_f64(&self) -> Vec<DVec3> {
        let (g, w) = (&self.geometry, self.width);
        let at = |i: u32| (i % w, g.first + i / w);
        match self.kind {
            ReceiverKind::PlaneGrid => (0..self.len() as u32)
                .map(|i| g.plane_position_f64(at(i).0, at(i).1))
                .collect(),
            ReceiverKind::EnvGrid => (0..self.len() as u32)
                .map(|i| g.env_position_f64(&self.table_f64, at(i).0, at(i).1))
                .collect(),
            ReceiverKind::Points => self.exact_positions(),
        }
    }

    /// Points: the receivers in f64, padded, as an f64 end-to-end kernel
    /// reads them.
    pub fn packed_points_f64(&self) -> Vec<[f64; 4]> {
        self.points
            .iter()
            .map(|p| p.extend(0.0).to_array())
            .collect()
    }

    /// The receivers in f64 as a CPU solver takes them: points exactly as
    /// given, grid receivers at their f32 positions (those the GPU solves).
    pub fn exact_positions(&self) -> Vec<DVec3> {
        match self.kind {
            ReceiverKind::Points => self.points.clone(),
            _ => self.positions().iter().map(|p| p.as_dvec3()).collect(),
        }
    }
}

/// The f32 twin of `receiver_position` in `shaders/kernel.wgsl`: the
/// sphere-local position of receiver `i` of a dispatch with `params`
/// (grids: column `i % width` of row `params.first + i / width`, as the
/// shader's row-wise dispatch numbers them), operation for operation.
/// `table` is the `grid_table` binding of an environment grid, `points` the
/// `receivers` binding of a points dispatch.
pub fn receiver_position(
    kind: ReceiverKind,
    params: &KernelParams,
    table: &[[f32; 2]],
    points: &[[f32; 4]],
    i: u32,
) -> Vec3 {
    let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    match kind {
        ReceiverKind::Points => v(points[i as usize]),
        ReceiverKind::PlaneGrid => {
            let col = (i % params.width) as f32 + 0.5;
            let row = (params.first + i / params.width) as f32 + 0.5;
            v(params.origin) + col * v(params.axis_u) + row * v(params.axis_v)
        }
        ReceiverKind::EnvGrid => {
            let lon = table[(i % params.width) as usize];
            let lat = table[(params.width + params.first + i / params.width) as usize];
            let horizontal = lon[0] * v(params.axis_u) + lon[1] * v(params.axis_v);
            v(params.origin) + lat[0] * horizontal + lat[1] * v(params.axis_w)
        }
    }
}
