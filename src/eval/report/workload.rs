//! The report's workload: the default scene's environment map as one grid.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::gpu::params::KernelParams;
use crate::problem::Setup;
use crate::scene::{ReceiverSpec, Scene};

/// The report's workload: the built-in default scene's environment map
/// (directions at 6 radii around the ball, its lamp), at `width × height`.
#[derive(Debug, Clone)]
pub struct Workload {
    /// The sphere and the light.
    pub setup: Setup,
    /// Kernel parameters of the whole grid as one dispatch.
    pub params: KernelParams,
    /// The environment grid's table (binding 1).
    pub table: Vec<[f32; 2]>,
    /// The same table in f64, for the f64 end-to-end kernel.
    pub table_f64: Vec<[f64; 2]>,
    /// The same receivers as sphere-local f32 points, bit for bit
    /// ([`crate::grid::receiver_position`]), for points rows and the CPU.
    pub points: Vec<Vec3>,
}

impl Workload {
    /// The default scene's environment map at `width × height`.
    pub fn default_scene(width: u32, height: u32) -> Result<Workload> {
        let mut scene = Scene::default_scene()?;
        let spec = scene
            .receivers
            .iter_mut()
            .find_map(|r| match r {
                ReceiverSpec::Environment(e) => Some(e),
                _ => None,
            })
            .ok_or_else(|| Error::InvalidInput("default scene has no environment map".into()))?;
        spec.resolution = [width, height];
        let spec = spec.clone();
        let lit = scene
            .setups()?
            .into_iter()
            .next()
            .ok_or_else(|| Error::InvalidInput("default scene has no light".into()))?;
        let grid = spec.grid(&scene.sphere);
        let band = grid.band(0..height);
        let light = lit.setup.local_light()?;
        let mut params = band.params(&light, &scene.sphere, lit.intensity);
        params.count = width * height;
        Ok(Workload {
            setup: lit.setup,
            params,
            points: band.positions(),
            table: band.table,
            table_f64: band.table_f64,
        })
    }

    /// Number of receivers.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no receivers.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
