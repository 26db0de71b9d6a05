//! How to render, and what a render gives back.

use std::path::PathBuf;
use std::sync::Arc;

use crate::Backend;
use crate::grid::BAND_RECEIVERS;
use crate::io::LiveFiles;
use crate::progress::{NoProgress, Progress};
use crate::render::summary::Summary;

/// How to render.
///
/// ```
/// let mut options = alhazen::render::RenderOptions::new("out/quick");
/// options.npz = true;
/// assert!(options.maps);
/// assert_eq!(options.band_receivers, alhazen::grid::BAND_RECEIVERS);
/// ```
#[derive(Clone)]
pub struct RenderOptions {
    /// Directory for the maps and `summary.json`; created if missing.
    pub out_dir: PathBuf,
    /// Also write the raw per-receiver arrays as `.npz`.
    pub npz: bool,
    /// Write the PNG maps (the default). Without them a render gives only
    /// `summary.json` and, with [`RenderOptions::npz`], the arrays: what the
    /// Python package's `render` does when it is given no `out`.
    pub maps: bool,
    /// Also write each grid's data as a 32-bit float OpenEXR per light
    /// (`NAME.exr`): normal as RGB, the mask as A, and the status,
    /// irradiance, path length, incidence and point as channels of their own.
    pub exr: bool,
    /// Overrides the scene's backend.
    pub backend: Option<Backend>,
    /// Told of the work in all, and of each band solved.
    pub progress: Arc<dyn Progress>,
    /// Receivers per band (see [`BAND_RECEIVERS`]): host memory is
    /// proportional to it. Tests lower it to exercise streaming.
    pub band_receivers: u64,
    /// Where the staging directory is listed while the render writes, for
    /// a signal handler ([`LiveFiles::remove_all`]).
    pub live: Arc<LiveFiles>,
}

impl std::fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderOptions")
            .field("out_dir", &self.out_dir)
            .field("npz", &self.npz)
            .field("maps", &self.maps)
            .field("exr", &self.exr)
            .field("backend", &self.backend)
            .field("band_receivers", &self.band_receivers)
            .finish_non_exhaustive()
    }
}

impl RenderOptions {
    /// Options writing to `out_dir`, no `.npz`, the scene's backend, no progress report.
    pub fn new(out_dir: impl Into<PathBuf>) -> RenderOptions {
        RenderOptions {
            out_dir: out_dir.into(),
            npz: false,
            maps: true,
            exr: false,
            backend: None,
            progress: Arc::new(NoProgress),
            band_receivers: BAND_RECEIVERS,
            live: Arc::default(),
        }
    }
}

/// The result of [`crate::render::render`].
#[derive(Debug, Clone)]
pub struct Rendered {
    /// What was done; also written to `summary.json`.
    pub summary: Summary,
    /// Every file written, `summary.json` last.
    pub files: Vec<PathBuf>,
}
