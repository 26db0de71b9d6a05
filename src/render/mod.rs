//! `alhazen render`: a [`Scene`] in; PNG highlight maps, optional raw
//! arrays (`.npz`) and a summary (`summary.json`) out.
//!
//! [`render()`] only orchestrates. A plan (`plan.rs`) decides what is
//! computed and where it goes; each grid is processed in bands of whole rows
//! ([`crate::grid::Band`]): `bands.rs` solves a band for every light through
//! the backend's [`crate::solve::BandSolver`] (and the CPU reference for the
//! error map), `stats.rs` accumulates the statistics, `maps.rs` colours the
//! rows with the painters of `paint.rs` and streams them into the PNGs, and
//! `arrays.rs` into the `.npz`. Nothing of full resolution is ever held, so
//! memory stays bounded for grids up to 16384 × 16384. The colour bars of
//! irradiance and path length are fixed before streaming starts, from a
//! coarse CPU preview of the same grid (`preview.rs`).
//!
//! # Output files
//!
//! With one light, a grid set `NAME` gives `NAME.OUTPUT.png` for each map.
//! With several lights, every per-light map is `NAME.lightK.OUTPUT.png`
//! (K from 1), and `NAME.irradiance.png` is the irradiance summed over the
//! lights (incoherent light adds). `--npz` adds `NAME.npz` (or
//! `NAME.lightK.npz`) per light, and `--format exr` `NAME.exr` (or
//! `NAME.lightK.exr`), the same data as 32-bit float channels. Points sets have no raster: they give
//! statistics and, with `--npz`, arrays. All files are written atomically.

pub(crate) mod arrays;
pub(crate) mod bands;
pub(crate) mod canvas;
pub(crate) mod exr;
pub(crate) mod key;
pub(crate) mod labels;
pub(crate) mod maps;
pub(crate) mod options;
pub(crate) mod paint;
pub(crate) mod plan;
pub(crate) mod preview;
pub(crate) mod scale;
pub(crate) mod stats;
pub(crate) mod summary;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, sync_channel};
use std::time::Instant;

use crate::Backend;
use crate::error::Result;
use crate::gpu::GpuSolver;
use crate::grid::{Band, Grid};
use crate::io::{PointsReader, Staging, write_atomic};
use crate::scene::{ReceiverSpec, Scene};
use crate::shader::variant::{Precision, ReceiverKind};
use crate::solve::local::local_points;
use crate::solve::{BandSolver, CpuBands, GpuBands};

pub use key::Layout;
pub use options::{RenderOptions, Rendered};
pub use paint::{
    INSIDE, LIT, NO_LIGHT, NO_REFLECTION, NOT_COMPARED, SHADOWED, STATUS_DIFFERS, mask_colour,
    normal_colour,
};
pub use summary::{
    BINS_PER_DECADE, ErrorHistogram, ErrorSummary, HISTOGRAM_FLOOR, LightSummary, ReceiverRef,
    RenderTimes, SetSummary, Summary, ValueRange,
};

use arrays::NpzFiles;
use bands::Bands;
use exr::ExrFiles;
use maps::MapSet;
use paint::LightResults;
use plan::Plan;
use stats::LightStats;

/// Renders `scene` into `options.out_dir`. `gpu` is needed for the GPU
/// backend; with [`Backend::Auto`] and no GPU the CPU reference renders the
/// maps (and the error map, which compares the two, is skipped).
///
/// ```no_run
/// use alhazen::render::{render, RenderOptions};
/// let scene = alhazen::scene::Scene::default_scene()?;
/// let mut gpu = alhazen::GpuSolver::open()?;
/// let rendered = render(&scene, &RenderOptions::new("out"), Some(&mut gpu))?;
/// println!("{}", rendered.summary.report());
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn render(
    scene: &Scene,
    options: &RenderOptions,
    gpu: Option<&mut GpuSolver>,
) -> Result<Rendered> {
    let start = Instant::now();
    scene.validate()?;
    let backend = options.backend.unwrap_or(scene.backend);
    let mut plan = Plan::new(scene, backend, gpu.is_some(), &options.out_dir, options.npz)?;
    check_inputs(scene, plan.precision)?;
    // Nothing is written before every input is known to be good, and
    // nothing replaces an earlier output before every file is complete.
    let staging = Staging::create(&options.out_dir, &options.live)?;
    let stage_dir = staging.path().to_path_buf();
    plan.stage_dir = Some(stage_dir.clone());
    render_staged(scene, options, gpu, &plan, staging, start).map_err(|e| match e {
        // Name the output, not where it was staged.
        crate::Error::Write { path, error } if path.starts_with(&stage_dir) => {
            crate::Error::Write {
                path: options
                    .out_dir
                    .join(path.strip_prefix(&stage_dir).unwrap_or(&path)),
                error,
            }
        }
        e => e,
    })
}

/// [`render`] once its inputs are checked and its staging directory exists.
fn render_staged(
    scene: &Scene,
    options: &RenderOptions,
    gpu: Option<&mut GpuSolver>,
    plan: &Plan,
    staging: Staging,
    start: Instant,
) -> Result<Rendered> {
    let solver: Box<dyn BandSolver + '_> = match (plan.backend, gpu) {
        (Backend::Gpu, Some(gpu)) => {
            Box::new(GpuBands::new(gpu, scene.solver).with_precision(scene.precision))
        }
        _ => Box::new(CpuBands::at(scene.precision)),
    };
    let adapter = solver.adapter();
    let mut renderer = Renderer {
        scene,
        plan,
        options,
        bands: Bands {
            solver,
            reference_time: Default::default(),
        },
        times: RenderTimes::default(),
        files: Vec::new(),
    };
    let grid_work: u64 = scene
        .receivers
        .iter()
        .filter_map(|r| r.resolution())
        .map(|[w, h]| w as u64 * h as u64)
        .sum();
    options
        .progress
        .add_total(grid_work * plan.lights_len() as u64);
    let mut sets = Vec::new();
    for (index, spec) in scene.receivers.iter().enumerate() {
        sets.push(renderer.render_set(index, spec)?);
    }
    options.progress.finish();
    let mut times = renderer.times;
    let solved = renderer.bands.solver.times();
    times.gpu_kernel_s = solved.kernel.map(|k| k.as_secs_f64());
    times.gpu_wall_s = solved.gpu_wall.as_secs_f64();
    times.cpu_reference_s = (solved.cpu + renderer.bands.reference_time).as_secs_f64();
    times.total_s = start.elapsed().as_secs_f64();
    let summary = Summary {
        scene: scene.display_name(),
        source: scene.source.clone(),
        adapter,
        backend: plan.backend,
        solver: scene.solver,
        out_dir: options.out_dir.clone(),
        receivers: sets,
        timing: times,
        notes: plan.notes.clone(),
        scene_definition: scene.clone(),
    };
    let path = options.out_dir.join("summary.json");
    plan.check_output(&path)?;
    write_atomic(&plan.staged(&path), &options.live, |w| {
        serde_json::to_writer_pretty(&mut *w, &summary).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?;
    let mut files = renderer.files;
    files.push(path);
    let names: Vec<&Path> = files
        .iter()
        .filter_map(|f| f.file_name())
        .map(Path::new)
        .collect();
    staging.commit(&names)?;
    Ok(Rendered { summary, files })
}

/// Reads every points file of `scene` through and checks every row (finite,
/// and, for the f32 kernel, within its range), so that a bad file fails the
/// render before anything is written. Errors name the field, e.g.
/// `receivers[2].path`, and the file.
fn check_inputs(scene: &Scene, precision: Precision) -> Result<()> {
    for (index, spec) in scene.receivers.iter().enumerate() {
        let ReceiverSpec::Points(p) = spec else {
            continue;
        };
        let field = format!("receivers[{index}].path");
        let path = scene.resolve(&p.path);
        let mut reader =
            PointsReader::open(&path).map_err(|e| scene.err(field.as_str(), e.to_string()))?;
        let mut chunk = Vec::new();
        let mut first = 0;
        while reader
            .read_chunk(&mut chunk, crate::batch::CHUNK_ROWS)
            .map_err(|e| scene.err(field.as_str(), e.to_string()))?
        {
            if precision == Precision::F32 {
                local_points(&scene.sphere, &chunk).map_err(|(row, e)| {
                    scene.err(
                        field.as_str(),
                        format!("{}: row {} {e}", path.display(), first + row),
                    )
                })?;
            }
            first += chunk.len();
        }
    }
    Ok(())
}

/// The state of one render while its sets are processed.
struct Renderer<'a, 's> {
    scene: &'a Scene,
    plan: &'a Plan,
    options: &'a RenderOptions,
    bands: Bands<'s>,
    times: RenderTimes,
    files: Vec<PathBuf>,
}

impl Renderer<'_, '_> {
    fn render_set(&mut self, index: usize, spec: &ReceiverSpec) -> Result<SetSummary> {
        let sphere = self.scene.sphere;
        let p = match spec {
            ReceiverSpec::Plane(p) => return self.render_grid(spec, p.grid(&sphere)),
            ReceiverSpec::Environment(e) => return self.render_grid(spec, e.grid(&sphere)),
            ReceiverSpec::Points(p) => p,
        };
        let path = self.scene.resolve(&p.path);
        let points = crate::io::read_points(&path)?;
        let local = if self.plan.precision == Precision::F64 {
            points.iter().map(|&p| sphere.to_local(p)).collect()
        } else {
            let local = local_points(&sphere, &points).map_err(|(row, e)| {
                self.scene
                    .err(format!("receivers[{index}].path"), format!("row {row} {e}"))
            })?;
            // Both backends solve the receivers as the f32 kernel sees
            // them, so that their maps and arrays compare.
            local.iter().map(|p| p.as_vec3().as_dvec3()).collect()
        };
        self.options
            .progress
            .add_total(points.len() as u64 * self.plan.lights_len() as u64);
        self.render_points(spec, local)
    }

    fn render_grid(&mut self, spec: &ReceiverSpec, grid: Grid) -> Result<SetSummary> {
        let plan = self.plan;
        let start = Instant::now();
        let preview = (plan.wanted.irradiance || plan.wanted.path_length)
            .then(|| preview::preview(plan, &grid));
        self.times.preview_s += start.elapsed().as_secs_f64();
        let painters = if self.options.maps {
            labels::painters(self.scene, plan, preview.as_ref())
        } else {
            Vec::new()
        };
        let scale = |l: usize, f: fn(&preview::Preview) -> &Vec<scale::Scale>| {
            preview.as_ref().map(|p| f(p)[l])
        };
        let mut stats: Vec<LightStats> = (0..plan.lights_len())
            .map(|l| {
                LightStats::new(
                    scale(l, |p| &p.irradiance).filter(|_| plan.wanted.irradiance),
                    scale(l, |p| &p.path_length).filter(|_| plan.wanted.path_length),
                )
            })
            .collect();
        let multi = plan.wanted.irradiance && plan.lights_len() > 1;
        let mut total = ValueRange::empty(preview.as_ref().map(|p| p.total).filter(|_| multi));
        let name = spec.name();
        let live = &self.options.live;
        let mut npz = NpzFiles::create(
            plan,
            name,
            grid.kind,
            [grid.height as u64, grid.width as u64],
            live,
        )?;
        let size = [grid.width, grid.height];
        let mut exr = ExrFiles::create(plan, name, size, self.options.exr, live)?;
        let maps = MapSet::new(self.scene, plan, spec, &grid, painters)?;
        let (written, png_time) = maps.stream(&self.options.live, |rows| {
            // Band k is coloured and encoded on another thread while band
            // k + 1 is solved here.
            std::thread::scope(|s| {
                let (tx, rx) = sync_channel::<(Band, Vec<LightResults>)>(1);
                let painter = s.spawn(move || -> Result<()> {
                    for (band, results) in rx {
                        rows.write(&band, &results)?;
                    }
                    Ok(())
                });
                let solved = self.solve_grid(
                    &grid,
                    &mut stats,
                    multi.then_some(&mut total),
                    (&mut npz, &mut exr),
                    &tx,
                );
                drop(tx);
                let painted = painter
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                // A solve error first: the painter stops because of it.
                solved.and(painted)
            })
        })?;
        self.times.png_s += png_time.as_secs_f64();
        let mut written = written;
        written.extend(self.finish_npz(npz)?);
        let t = Instant::now();
        written.extend(exr.finish(&self.options.live)?);
        self.times.exr_s += t.elapsed().as_secs_f64();
        self.files.extend(written.iter().cloned());
        Ok(SetSummary {
            name: name.to_string(),
            kind: spec.kind(),
            resolution: Some([grid.width, grid.height]),
            receivers: grid.len(),
            lights: self.summaries(stats),
            total_irradiance: multi.then(|| total.finished()).flatten(),
            files: written,
        })
    }

    /// Solves `grid` band by band: statistics, the summed irradiance (with
    /// several lights) and the arrays here, then each band to `painter`.
    fn solve_grid(
        &mut self,
        grid: &Grid,
        stats: &mut [LightStats],
        mut total: Option<&mut ValueRange>,
        (npz, exr): (&mut NpzFiles, &mut ExrFiles),
        painter: &SyncSender<(Band, Vec<LightResults>)>,
    ) -> Result<()> {
        let plan = self.plan;
        for band_rows in grid.band_rows(self.options.band_receivers.max(1)) {
            let band = grid.band(band_rows);
            let results = self.bands.solve(plan, &band, &*self.options.progress)?;
            for (s, r) in stats.iter_mut().zip(&results) {
                s.accumulate(plan, &band, r);
            }
            if let Some(total) = total.as_deref_mut() {
                for i in 0..band.len() {
                    let sum: f64 = results.iter().map(|r| r.band.irradiance[i]).sum();
                    if sum > 0.0 {
                        total.add(sum);
                    }
                }
            }
            let t = Instant::now();
            npz.append(plan, &band, &results)?;
            self.times.npz_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            exr.append(&band, &results)?;
            self.times.exr_s += t.elapsed().as_secs_f64();
            if painter.send((band, results)).is_err() {
                // The painter failed; its error is the one to report.
                break;
            }
        }
        Ok(())
    }

    fn render_points(
        &mut self,
        spec: &ReceiverSpec,
        local: Vec<glam::DVec3>,
    ) -> Result<SetSummary> {
        let plan = self.plan;
        let n = local.len();
        let mut stats: Vec<LightStats> = (0..plan.lights_len())
            .map(|_| LightStats::new(None, None))
            .collect();
        let mut npz = NpzFiles::create(
            plan,
            spec.name(),
            ReceiverKind::Points,
            [n as u64, 1],
            &self.options.live,
        )?;
        let chunk = self.options.band_receivers.clamp(1, u32::MAX as u64) as usize;
        for (k, part) in local.chunks(chunk).enumerate() {
            let band = Band::points(part.to_vec(), (k * chunk) as u32);
            let results = self.bands.solve(plan, &band, &*self.options.progress)?;
            for (s, r) in stats.iter_mut().zip(&results) {
                s.accumulate(plan, &band, r);
            }
            let t = Instant::now();
            npz.append(plan, &band, &results)?;
            self.times.npz_s += t.elapsed().as_secs_f64();
        }
        let written = self.finish_npz(npz)?;
        self.files.extend(written.iter().cloned());
        Ok(SetSummary {
            name: spec.name().to_string(),
            kind: spec.kind(),
            resolution: None,
            receivers: n as u64,
            lights: self.summaries(stats),
            total_irradiance: None,
            files: written,
        })
    }

    fn finish_npz(&mut self, npz: NpzFiles) -> Result<Vec<PathBuf>> {
        let t = Instant::now();
        let written = npz.finish(&self.options.live)?;
        self.times.npz_s += t.elapsed().as_secs_f64();
        Ok(written)
    }

    fn summaries(&self, stats: Vec<LightStats>) -> Vec<summary::LightSummary> {
        stats
            .into_iter()
            .enumerate()
            .map(|(l, s)| s.summary(self.plan, l))
            .collect()
    }
}
