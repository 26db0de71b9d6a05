//! The uniform parameters of a dispatch ([`KernelParams`]): one constructor
//! per receiver kind, which map the sphere, the light and world-space grids
//! to the sphere-local values the kernel reads, in f64, and round them to
//! f32 (and keep them in f64 for the f64 end-to-end kernel).

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use crate::error::Result;
use crate::math::reference;
use crate::problem::{LocalLight, Setup, Sphere, WorldPoint};
use crate::shader::variant::Precision;

/// Uniform parameters of one dispatch, in both precisions: the kernel's
/// uniform (`struct Params` in `shaders/kernel.wgsl`) is written from it in
/// the layout of the variant's precision, 160 bytes for f32 and 320 for f64
/// end to end ([`KernelParams::uniform_size`], [`KernelParams::write_to`]).
#[derive(Debug, Clone, Copy, PartialEq, Zeroable)]
pub struct KernelParams {
    /// Sphere-local light, homogeneous: w = 1 point, w = 0 directional.
    /// Set it, and the three prepared fields after it, with
    /// `KernelParams::set_light` (or a constructor): the kernel
    /// reads the prepared fields, not this one, for the solve.
    pub(crate) light: [f32; 4],
    /// The prepared light's scaled direction, w = 0 (see
    /// [`crate::math::twin::PreparedLight`]). Set with `KernelParams::set_light`.
    pub(crate) light_dir: [f32; 4],
    /// The prepared light's unit direction, w = 0.
    pub(crate) light_u: [f32; 4],
    /// The prepared light's distance terms: 1/d, 1 − 1/d, tan(α/2), 1 − tan(α/2).
    pub(crate) light_terms: [f32; 4],
    /// Grid origin (plane: first cell's corner; env: map centre), sphere-local.
    pub(crate) origin: [f32; 4],
    /// Plane: step between columns. Env: map x axis × map radius.
    pub(crate) axis_u: [f32; 4],
    /// Plane: step between rows. Env: map y axis × map radius.
    pub(crate) axis_v: [f32; 4],
    /// Env: map z (up) axis × map radius.
    pub(crate) axis_w: [f32; 4],
    /// World sphere centre (xyz) and radius (w).
    pub(crate) sphere: [f32; 4],
    /// Receivers in this dispatch.
    pub(crate) count: u32,
    /// Grids: the grid row of the dispatch's first receiver (grid dispatches
    /// cover whole rows: `count` is a multiple of `width`). Points: unused.
    pub(crate) first: u32,
    /// Grid columns.
    pub(crate) width: u32,
    /// Point light intensity, or directional beam irradiance.
    pub(crate) intensity: f32,
    /// The same light (prepared in f64 from the light as given, not rounded),
    /// grid and sphere in f64, for the f64 end-to-end kernel: light,
    /// light_dir, light_u, light_terms, origin, axis_u, axis_v, sphere, axis_w.
    pub(crate) wide: [[f64; 4]; 9],
}

/// `struct Params` of the f32 kernels.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub(crate) struct UniformF32 {
    light: [f32; 4],
    light_dir: [f32; 4],
    light_u: [f32; 4],
    light_terms: [f32; 4],
    origin: [f32; 4],
    axis_u: [f32; 4],
    axis_v: [f32; 4],
    axis_w: [f32; 4],
    sphere: [f32; 4],
    count: u32,
    first: u32,
    width: u32,
    intensity: f32,
}

const _: () = assert!(std::mem::size_of::<UniformF32>() == 160);

/// `struct Params` of the f64 end-to-end kernels: `WideParams`, the four
/// words, and the padding to the struct's 32-byte alignment.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub(crate) struct UniformF64 {
    wide: [[f64; 4]; 9],
    count: u32,
    first: u32,
    width: u32,
    intensity: f32,
    padding: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<UniformF64>() == 320);

/// The uniform of one dispatch, in its precision's layout.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Uniform {
    F32(UniformF32),
    F64(UniformF64),
}

impl Uniform {
    /// The bytes to write into the uniform buffer.
    pub(crate) fn as_bytes(&self) -> &[u8] {
        match self {
            Uniform::F32(u) => bytemuck::bytes_of(u),
            Uniform::F64(u) => bytemuck::bytes_of(u),
        }
    }
}

/// Indices into [`KernelParams`]'s `wide` block (`struct WideParams`).
mod wide {
    pub const LIGHT: usize = 0;
    pub const LIGHT_DIR: usize = 1;
    pub const LIGHT_U: usize = 2;
    pub const LIGHT_TERMS: usize = 3;
    pub const ORIGIN: usize = 4;
    pub const AXIS_U: usize = 5;
    pub const AXIS_V: usize = 6;
    pub const SPHERE: usize = 7;
    pub const AXIS_W: usize = 8;
}

impl KernelParams {
    /// Parameters for a points dispatch of `count` receivers (read from the
    /// `receivers` binding, see [`pack_receivers`](crate::gpu::pack_receivers)),
    /// with the sphere and the light of `setup`, the light made local to
    /// the sphere here in f64.
    ///
    /// ```
    /// use alhazen::{KernelParams, Light, Setup, Sphere};
    /// use glam::DVec3;
    /// let sphere = Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap();
    /// let setup = Setup::new(sphere, Light::Point(DVec3::new(10.0, 0.0, 6.0))).unwrap();
    /// let params = KernelParams::points(&setup, 1.0, 4).unwrap();
    /// assert_eq!(params.count(), 4);
    /// assert_eq!(params.light(), [0.0, 0.0, 3.0, 1.0]);
    /// ```
    pub fn points(setup: &Setup, intensity: f32, count: u32) -> Result<Self> {
        let light = setup.local_light()?;
        Ok(KernelParams::local(&light, &setup.sphere, intensity, count))
    }

    /// [`KernelParams::points`] of a light already made local to `sphere`
    /// (the crate's own callers, which prepare it once).
    pub(crate) fn local(light: &LocalLight, sphere: &Sphere, intensity: f32, count: u32) -> Self {
        let mut params = KernelParams {
            sphere: sphere_f32(sphere),
            count,
            intensity,
            ..Zeroable::zeroed()
        };
        let c = sphere.centre;
        params.wide[wide::SPHERE] = [c.x, c.y, c.z, sphere.radius];
        params.set_light(light);
        params
    }

    /// Parameters for a plane-grid dispatch over the grid rows `rows`
    /// (`count` = width × rows). The grid is given in world coordinates and
    /// mapped to sphere-local f32 here, in f64.
    ///
    /// ```
    /// use alhazen::gpu::PlaneGrid;
    /// use alhazen::{KernelParams, Light, Setup, Sphere, WorldPoint};
    /// use glam::DVec3;
    /// let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 2.0).unwrap();
    /// let setup = Setup::new(sphere, Light::Directional(DVec3::Z)).unwrap();
    /// let floor = PlaneGrid {
    ///     corner: WorldPoint(DVec3::new(-4.0, -4.0, 0.0)),
    ///     step_u: DVec3::new(0.5, 0.0, 0.0),
    ///     step_v: DVec3::new(0.0, 0.5, 0.0),
    ///     width: 16,
    /// };
    /// let params = KernelParams::plane_grid(&setup, 1.0, &floor, 0..16).unwrap();
    /// assert_eq!((params.count(), params.width(), params.first_row()), (256, 16, 0));
    /// ```
    pub fn plane_grid(
        setup: &Setup,
        intensity: f32,
        grid: &PlaneGrid,
        rows: Range<u32>,
    ) -> Result<Self> {
        let mut params = KernelParams::points(setup, intensity, 0)?;
        params.set_plane_geometry(&setup.sphere, grid, rows);
        Ok(params)
    }

    /// Parameters for an environment-grid dispatch over the grid rows
    /// `rows`. The `grid_table` binding holds the (cos, sin) of each
    /// column's longitude, then of each row's latitude
    /// ([`env_grid_table`]); receiver (col, row) is at `centre +
    /// cos(lat) (cos(lon) axes[0] + sin(lon) axes[1]) + sin(lat) axes[2]`.
    ///
    /// ```
    /// use alhazen::gpu::EnvGrid;
    /// use alhazen::{KernelParams, Light, Setup, Sphere, WorldPoint};
    /// use glam::DVec3;
    /// let setup = Setup::new(Sphere::UNIT, Light::Directional(DVec3::Z)).unwrap();
    /// let sky = EnvGrid {
    ///     centre: WorldPoint(DVec3::ZERO),
    ///     axes: [DVec3::X * 10.0, DVec3::Y * 10.0, DVec3::Z * 10.0],
    ///     width: 64,
    /// };
    /// let params = KernelParams::env_grid(&setup, 1.0, &sky, 8..16).unwrap();
    /// assert_eq!((params.count(), params.first_row()), (512, 8));
    /// ```
    pub fn env_grid(
        setup: &Setup,
        intensity: f32,
        grid: &EnvGrid,
        rows: Range<u32>,
    ) -> Result<Self> {
        let mut params = KernelParams::points(setup, intensity, 0)?;
        params.set_env_geometry(&setup.sphere, grid, rows);
        Ok(params)
    }

    /// Sets the plane-grid fields (origin, axes, width, first row, count).
    pub(crate) fn set_plane_geometry(
        &mut self,
        sphere: &Sphere,
        grid: &PlaneGrid,
        rows: Range<u32>,
    ) {
        let r = sphere.radius;
        let origin = sphere.local(grid.corner).get();
        self.origin = local_f32x4(origin, 1.0);
        self.axis_u = local_f32x4(grid.step_u / r, 0.0);
        self.axis_v = local_f32x4(grid.step_v / r, 0.0);
        self.wide[wide::ORIGIN] = origin.extend(1.0).to_array();
        self.wide[wide::AXIS_U] = (grid.step_u / r).extend(0.0).to_array();
        self.wide[wide::AXIS_V] = (grid.step_v / r).extend(0.0).to_array();
        self.set_rows(grid.width, rows);
    }

    /// Sets the environment-grid fields (centre, axes, width, first row, count).
    pub(crate) fn set_env_geometry(&mut self, sphere: &Sphere, grid: &EnvGrid, rows: Range<u32>) {
        let r = sphere.radius;
        let centre = sphere.local(grid.centre).get();
        self.origin = local_f32x4(centre, 1.0);
        self.axis_u = local_f32x4(grid.axes[0] / r, 0.0);
        self.axis_v = local_f32x4(grid.axes[1] / r, 0.0);
        self.axis_w = local_f32x4(grid.axes[2] / r, 0.0);
        self.wide[wide::ORIGIN] = centre.extend(1.0).to_array();
        for (i, axis) in [wide::AXIS_U, wide::AXIS_V, wide::AXIS_W]
            .into_iter()
            .zip(grid.axes)
        {
            self.wide[i] = (axis / r).extend(0.0).to_array();
        }
        self.set_rows(grid.width, rows);
    }

    /// These parameters (light, sphere, intensity) with the grid geometry
    /// (origin, axes, width, first row, in f32 and f64) of `geometry`.
    pub(crate) fn with_geometry_of(mut self, geometry: &KernelParams) -> KernelParams {
        self.origin = geometry.origin;
        self.axis_u = geometry.axis_u;
        self.axis_v = geometry.axis_v;
        self.axis_w = geometry.axis_w;
        self.width = geometry.width;
        self.first = geometry.first;
        for i in [wide::ORIGIN, wide::AXIS_U, wide::AXIS_V, wide::AXIS_W] {
            self.wide[i] = geometry.wide[i];
        }
        self
    }

    /// The f64 sphere-local position of plane-grid receiver (`col`, `row`),
    /// as the f64 end-to-end kernel generates it (`grid_plane`).
    pub(crate) fn plane_position_f64(&self, col: u32, row: u32) -> DVec3 {
        let v = |a: [f64; 4]| DVec3::new(a[0], a[1], a[2]);
        let (fc, fr) = (col as f64 + 0.5, row as f64 + 0.5);
        v(self.wide[wide::ORIGIN])
            + fc * v(self.wide[wide::AXIS_U])
            + fr * v(self.wide[wide::AXIS_V])
    }

    /// The f64 sphere-local position of environment-grid receiver (`col`,
    /// `row`) from the f64 grid table, as the f64 end-to-end kernel
    /// generates it (`receiver_position`).
    pub(crate) fn env_position_f64(&self, table: &[[f64; 2]], col: u32, row: u32) -> DVec3 {
        let v = |a: [f64; 4]| DVec3::new(a[0], a[1], a[2]);
        let lon = table[col as usize];
        let lat = table[(self.width + row) as usize];
        let horizontal = lon[0] * v(self.wide[wide::AXIS_U]) + lon[1] * v(self.wide[wide::AXIS_V]);
        v(self.wide[wide::ORIGIN]) + lat[0] * horizontal + lat[1] * v(self.wide[wide::AXIS_W])
    }

    fn set_rows(&mut self, width: u32, rows: Range<u32>) {
        self.width = width;
        self.first = rows.start;
        self.count = width.saturating_mul(rows.end.saturating_sub(rows.start));
    }

    /// Sets the light and its terms, prepared on the host in f64 from the
    /// f32-rounded light ([`reference::prepared_light_uniform`]) and rounded to f32, and for the
    /// f64 end-to-end kernel prepared in f64 from the light as given.
    pub(crate) fn set_light(&mut self, light: &LocalLight) {
        let w = reference::prepared(light);
        let v4 = |v: crate::math::real::V3<f64>, w: f64| [v.x, v.y, v.z, w];
        let t = w.terms;
        self.wide[wide::LIGHT] = light.0.to_array();
        self.wide[wide::LIGHT_DIR] = v4(w.dir, 0.0);
        self.wide[wide::LIGHT_U] = v4(w.u, 0.0);
        self.wide[wide::LIGHT_TERMS] = [
            t.inv,
            t.one_minus_inv,
            t.tan_half_cap,
            t.one_minus_tan_half_cap,
        ];
        self.light = light.to_f32();
        [self.light_dir, self.light_u, self.light_terms] = reference::prepared_light_uniform(light);
    }

    /// Bytes of the kernel's uniform (`struct Params`) in `precision`: 160
    /// for f32, 320 for f64 end to end (a test checks them against the
    /// modules).
    ///
    /// ```
    /// use alhazen::{KernelParams, Precision};
    /// assert_eq!(KernelParams::uniform_size(Precision::F32), 160);
    /// assert_eq!(KernelParams::uniform_size(Precision::F64), 320);
    /// ```
    pub fn uniform_size(precision: Precision) -> u64 {
        match precision {
            Precision::F32 => std::mem::size_of::<UniformF32>() as u64,
            Precision::F64 => std::mem::size_of::<UniformF64>() as u64,
        }
    }

    /// The uniform in `precision`'s layout.
    pub(crate) fn uniform(&self, precision: Precision) -> Uniform {
        match precision {
            Precision::F32 => Uniform::F32(UniformF32 {
                light: self.light,
                light_dir: self.light_dir,
                light_u: self.light_u,
                light_terms: self.light_terms,
                origin: self.origin,
                axis_u: self.axis_u,
                axis_v: self.axis_v,
                axis_w: self.axis_w,
                sphere: self.sphere,
                count: self.count,
                first: self.first,
                width: self.width,
                intensity: self.intensity,
            }),
            Precision::F64 => Uniform::F64(UniformF64 {
                wide: self.wide,
                count: self.count,
                first: self.first,
                width: self.width,
                intensity: self.intensity,
                padding: [0; 4],
            }),
        }
    }

    /// Writes these parameters through `queue` at the start of `buffer` (a
    /// uniform of at least [`KernelParams::uniform_size`] bytes, usage
    /// `UNIFORM | COPY_DST`), in the layout of a kernel of `precision`: for
    /// an engine that dispatches [`Kernel::pipeline`](crate::Kernel::pipeline)
    /// with a bind group of its own.
    pub fn write_to(&self, queue: &wgpu::Queue, buffer: &wgpu::Buffer, precision: Precision) {
        queue.write_buffer(buffer, 0, self.uniform(precision).as_bytes());
    }

    /// Receivers in the dispatch.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Grids: the grid row of the dispatch's first receiver.
    pub fn first_row(&self) -> u32 {
        self.first
    }

    /// Grids: columns.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// The sphere-local homogeneous light, rounded to f32.
    pub fn light(&self) -> [f32; 4] {
        self.light
    }
}

/// A plane grid in world coordinates: receiver (col, row) is at
/// `corner + (col + ½) step_u + (row + ½) step_v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneGrid {
    /// Corner of the grid's first cell (column 0, row 0).
    pub corner: WorldPoint,
    /// World step between columns.
    pub step_u: DVec3,
    /// World step between rows.
    pub step_v: DVec3,
    /// Columns.
    pub width: u32,
}

/// An equirectangular environment grid in world coordinates: receiver
/// (col, row) is at `centre + cos(lat) (cos(lon) axes[0] + sin(lon)
/// axes[1]) + sin(lat) axes[2]`, with (lon, lat) from the grid table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvGrid {
    /// Centre of the map.
    pub centre: WorldPoint,
    /// World axes times the map radius: longitude 0, longitude +90°, up.
    pub axes: [DVec3; 3],
    /// Columns.
    pub width: u32,
}

/// The `grid_table` binding of an environment grid, in one precision: the
/// (cos, sin) of each column's longitude, then of each row's latitude, as
/// `vec2<f32>` or, for an f64 end-to-end kernel, `vec2<f64>`.
#[derive(Debug, Clone, PartialEq)]
pub enum GridTable {
    /// `vec2<f32>`, 8 bytes each.
    F32(Vec<[f32; 2]>),
    /// `vec2<f64>`, 16 bytes each.
    F64(Vec<[f64; 2]>),
}

impl GridTable {
    /// The precision of the layout.
    pub fn precision(&self) -> Precision {
        match self {
            GridTable::F32(_) => Precision::F32,
            GridTable::F64(_) => Precision::F64,
        }
    }

    /// Entries: columns, then rows.
    pub fn len(&self) -> usize {
        match self {
            GridTable::F32(v) => v.len(),
            GridTable::F64(v) => v.len(),
        }
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bytes to upload.
    pub fn as_bytes(&self) -> &[u8] {
        match self {
            GridTable::F32(v) => bytemuck::cast_slice(v),
            GridTable::F64(v) => bytemuck::cast_slice(v),
        }
    }
}

/// The `grid_table` binding of an environment grid of `precision` from the
/// longitudes of its columns and the latitudes of its rows (radians;
/// longitude 0 along the grid's `axes[0]`, +90° along `axes[1]`, latitude
/// +90° along `axes[2]`, see [`EnvGrid`]).
///
/// ```
/// use alhazen::Precision;
/// use alhazen::gpu::{GridTable, env_grid_table};
/// let table = env_grid_table(&[0.0], &[std::f64::consts::FRAC_PI_2], Precision::F32);
/// let GridTable::F32(entries) = &table else { unreachable!() };
/// assert_eq!(entries[0], [1.0, 0.0]);
/// assert_eq!(table.len(), 2);
/// ```
pub fn env_grid_table(longitudes: &[f64], latitudes: &[f64], precision: Precision) -> GridTable {
    match precision {
        Precision::F32 => GridTable::F32(env_table_f32(longitudes, latitudes)),
        Precision::F64 => GridTable::F64(env_table_f64(longitudes, latitudes)),
    }
}

/// The entries of [`env_grid_table`] in f32 (the crate's bands keep both).
pub(crate) fn env_table_f32(longitudes: &[f64], latitudes: &[f64]) -> Vec<[f32; 2]> {
    let cos_sin = |a: &f64| [a.cos() as f32, a.sin() as f32];
    longitudes.iter().chain(latitudes).map(cos_sin).collect()
}

/// The entries of [`env_grid_table`] in f64.
pub(crate) fn env_table_f64(longitudes: &[f64], latitudes: &[f64]) -> Vec<[f64; 2]> {
    let cos_sin = |a: &f64| [a.cos(), a.sin()];
    longitudes.iter().chain(latitudes).map(cos_sin).collect()
}

pub(crate) fn local_f32x4(v: DVec3, w: f32) -> [f32; 4] {
    let v = v.as_vec3();
    [v.x, v.y, v.z, w]
}

fn sphere_f32(sphere: &Sphere) -> [f32; 4] {
    let c = sphere.centre.as_vec3();
    [c.x, c.y, c.z, sphere.radius as f32]
}
