//! The PNG maps of one grid: one atomic file and one `png` stream per map,
//! fed band by band (rows coloured and encoded in parallel, one map per
//! core), then finished and committed together.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::{Band, Grid};
use crate::io::{AtomicFile, LiveFiles};
use crate::render::key::{Layout, MapImage};
use crate::render::labels::{key_lines, mark_lights};
use crate::render::paint::{LightResults, Painter};
use crate::render::plan::Plan;
use crate::scene::{ReceiverSpec, Scene};

fn png_err(path: &Path) -> impl Fn(png::EncodingError) -> Error + '_ {
    move |e| Error::Write {
        path: path.to_path_buf(),
        error: std::io::Error::other(e),
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Write {
        path: path.to_path_buf(),
        error: source,
    }
}

/// The maps of one grid: what each shows, where it goes, its image.
#[derive(Debug)]
pub struct MapSet {
    layout: Layout,
    painters: Vec<Painter>,
    paths: Vec<PathBuf>,
    /// Where each map is written until the render commits.
    staged: Vec<PathBuf>,
    images: Vec<MapImage>,
}

/// Where the bands of a grid go: every map's stream.
pub trait BandRows {
    /// Colours the rows of `band` from every light's results and encodes them.
    fn write(&mut self, band: &Band, results: &[LightResults]) -> Result<()>;
}

/// [`BandRows`] over the open streams of a [`MapSet`].
struct RowWriter<'a, S> {
    images: &'a mut [MapImage],
    painters: &'a [Painter],
    paths: &'a [PathBuf],
    streams: &'a mut [S],
    time: Duration,
}

impl MapSet {
    /// The maps of `grid` (receiver set `spec`) drawn by `painters`, with
    /// their keys; fails if a map would overwrite an input.
    pub fn new(
        scene: &Scene,
        plan: &Plan,
        spec: &ReceiverSpec,
        grid: &Grid,
        painters: Vec<Painter>,
    ) -> Result<MapSet> {
        let layout = Layout::new(grid.width, grid.height);
        let paths: Vec<PathBuf> = painters
            .iter()
            .map(|p| plan.map_path(spec.name(), p))
            .collect();
        for p in &paths {
            plan.check_output(p)?;
        }
        let images = painters
            .iter()
            .map(|p| {
                let key = p.key(key_lines(scene, spec, &layout, p.light()));
                let mut image = MapImage::new(layout, &key);
                mark_lights(scene, spec, grid, &mut image, p.light());
                image
            })
            .collect();
        let staged = paths.iter().map(|p| plan.staged(p)).collect();
        Ok(MapSet {
            layout,
            painters,
            paths,
            staged,
            images,
        })
    }

    /// Opens every map's file and PNG stream, lets `fill` write the bands,
    /// then finishes and commits every file; returns the files and the time
    /// spent on PNG.
    pub fn stream(
        mut self,
        live: &Arc<LiveFiles>,
        fill: impl FnOnce(&mut (dyn BandRows + Send)) -> Result<()>,
    ) -> Result<(Vec<PathBuf>, Duration)> {
        let mut files: Vec<AtomicFile> = self
            .staged
            .iter()
            .map(|p| AtomicFile::create(p, live))
            .collect::<Result<_>>()?;
        let layout = self.layout;
        let paths = std::mem::take(&mut self.paths);
        let mut writers = Vec::with_capacity(files.len());
        for (file, path) in files.iter_mut().zip(&paths) {
            let writer = layout.encoder(file.writer()).write_header();
            writers.push(writer.map_err(png_err(path))?);
        }
        let mut streams = Vec::with_capacity(writers.len());
        for (writer, path) in writers.iter_mut().zip(&paths) {
            streams.push(writer.stream_writer().map_err(png_err(path))?);
        }
        let mut rows = RowWriter {
            images: &mut self.images,
            painters: &self.painters,
            paths: &paths,
            streams: &mut streams[..],
            time: Duration::ZERO,
        };
        fill(&mut rows)?;
        let time = rows.time;
        let start = Instant::now();
        for ((image, mut stream), path) in self.images.iter_mut().zip(streams).zip(&paths) {
            image.finish(&mut stream).map_err(io_err(path))?;
            stream.finish().map_err(png_err(path))?;
        }
        for (writer, path) in writers.into_iter().zip(&paths) {
            writer.finish().map_err(png_err(path))?;
        }
        for file in files {
            file.commit()?;
        }
        Ok((paths, time + start.elapsed()))
    }
}

impl<S: std::io::Write + Send> BandRows for RowWriter<'_, S> {
    /// One map per core.
    fn write(&mut self, band: &Band, results: &[LightResults]) -> Result<()> {
        let start = Instant::now();
        let width = band.width as usize;
        self.images
            .par_iter_mut()
            .zip(self.streams.par_iter_mut())
            .zip(self.painters.par_iter().zip(self.paths))
            .try_for_each(|((image, stream), (painter, path))| {
                let mut colours = Vec::with_capacity(width);
                for row in 0..band.rows as usize {
                    colours.clear();
                    colours.extend(
                        (row * width..(row + 1) * width).map(|i| painter.colour(results, i)),
                    );
                    image
                        .write_grid_row(stream, &colours)
                        .map_err(io_err(path))?;
                }
                Ok::<(), Error>(())
            })?;
        self.time += start.elapsed();
        Ok(())
    }
}
