//! `alhazen render`: a [`Scene`] in; PNG highlight maps, optional raw
//! arrays (`.npz`) and a summary (`summary.json`) out.
//!
//! Each grid is processed in bands of whole rows ([`crate::maps::Band`]):
//! for each band and each light the backend solves the band, the CPU
//! reference solves the same f32 receivers when the error map is wanted,
//! every map's rows are coloured and pushed into its PNG stream, and the
//! statistics are accumulated. Nothing of full resolution is ever held, so
//! memory stays bounded for grids up to 16384 × 16384. The colour bars of
//! irradiance and path length are fixed before streaming starts, from a
//! coarse CPU preview of the same grid.
//!
//! # Output files
//!
//! With one light, a grid set `NAME` gives `NAME.OUTPUT.png` for each map.
//! With several lights, every per-light map is `NAME.lightK.OUTPUT.png`
//! (K from 1), and `NAME.irradiance.png` is the irradiance summed over the
//! lights (incoherent light adds). `--npz` adds `NAME.npz` (or
//! `NAME.lightK.npz`) per light. Points sets have no raster: they give
//! statistics and, with `--npz`, arrays. All files are written atomically.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::DVec3;
use indicatif::ProgressBar;
use rayon::prelude::*;

use crate::compare::angle_between;
use crate::error::{Error, Result};
use crate::gpu::{GpuSolver, Job};
use crate::io::{AtomicFile, write_atomic};
use crate::kernel::{LightKind, Output, ReceiverKind, Variant, pack_receivers};
use crate::maps::{Band, Grid, Layout, LightResults, MapImage, Painter, Scale, receiver_position};
use crate::optics::optics;
use crate::reference::{self, Reflection};
use crate::scene::{LitSetup, LocalLight, ReceiverSpec, Scene, SceneOutput, Status};
use crate::solve::Backend;
use crate::summary::{
    ErrorHistogram, ErrorSummary, LightSummary, ReceiverRef, SetSummary, StatusCounts, Summary,
    Timing, ValueRange,
};

/// How to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Directory for the maps and `summary.json`; created if missing.
    pub out_dir: PathBuf,
    /// Also write the raw per-receiver arrays as `.npz`.
    pub npz: bool,
    /// Overrides the scene's backend.
    pub backend: Option<Backend>,
    /// Advanced by one per receiver and light solved; its length is set here.
    pub progress: ProgressBar,
    /// Receivers per band (see [`crate::maps::BAND_RECEIVERS`]): host
    /// memory is proportional to it. Tests lower it to exercise streaming.
    pub band_receivers: u64,
}

impl RenderOptions {
    /// Options writing to `out_dir`, no `.npz`, the scene's backend, no progress bar.
    pub fn new(out_dir: impl Into<PathBuf>) -> RenderOptions {
        RenderOptions {
            out_dir: out_dir.into(),
            npz: false,
            backend: None,
            progress: ProgressBar::hidden(),
            band_receivers: crate::maps::BAND_RECEIVERS,
        }
    }
}

/// The result of [`render`].
#[derive(Debug, Clone)]
pub struct Rendered {
    /// What was done; also written to `summary.json`.
    pub summary: Summary,
    /// Every file written, `summary.json` last.
    pub files: Vec<PathBuf>,
}

/// Which per-receiver quantities the scene needs.
#[derive(Debug, Clone, Copy, Default)]
struct Needs {
    normal: bool,
    point: bool,
    path_length: bool,
    incidence: bool,
    irradiance: bool,
    error: bool,
}

impl Needs {
    fn world(&self) -> bool {
        self.point || self.path_length || self.incidence || self.irradiance
    }
}

/// Statistics of one receiver set for one light, accumulated band by band.
#[derive(Debug, Clone)]
struct LightStats {
    counts: StatusCounts,
    irradiance: ValueRange,
    path_length: ValueRange,
    histogram: ErrorHistogram,
    mismatches: u64,
    mismatch_list: Vec<ReceiverRef>,
    worst: Vec<ReceiverRef>,
}

/// Renders `scene` into `options.out_dir`. `gpu` is needed for the GPU
/// backend; with [`Backend::Auto`] and no GPU the CPU reference renders the
/// maps (and the error map, which compares the two, is skipped).
pub fn render(
    scene: &Scene,
    options: &RenderOptions,
    gpu: Option<&mut GpuSolver>,
) -> Result<Rendered> {
    let start = Instant::now();
    scene.validate()?;
    let setups = scene.setups()?;
    let backend = options.backend.unwrap_or(scene.backend);
    let mut notes = Vec::new();
    let gpu = match (backend, gpu) {
        (Backend::Cpu, _) => None,
        (_, Some(gpu)) => Some(gpu),
        (Backend::Gpu, None) => {
            return Err(Error::NoAdapter {
                backend: "GPU".into(),
            });
        }
        (Backend::Auto, None) => {
            notes.push("no GPU: the maps come from the CPU reference".into());
            None
        }
    };
    let wants = |o: Output| scene.wants(SceneOutput::Kernel(o));
    let mut needs = Needs {
        normal: wants(Output::Normal),
        point: wants(Output::Point),
        path_length: wants(Output::PathLength),
        incidence: wants(Output::Incidence),
        irradiance: wants(Output::Irradiance),
        error: scene.wants(SceneOutput::Error),
    };
    if needs.error && gpu.is_none() {
        needs.error = false;
        notes.push(
            "the error map compares the GPU with the CPU reference; it was skipped because \
             the CPU rendered the maps"
                .into(),
        );
    }
    std::fs::create_dir_all(&options.out_dir).map_err(|source| Error::Write {
        path: options.out_dir.clone(),
        source,
    })?;
    let mut renderer = Renderer {
        scene,
        lights: setups
            .iter()
            .map(|s| s.setup.local_light())
            .collect::<Result<_>>()?,
        setups,
        adapter: gpu.as_ref().map(|g| g.context.describe()),
        gpu,
        needs,
        options,
        timing: Timing::default(),
        kernel_time: None,
        // Every input, so that no output overwrites one.
        inputs: std::iter::once(PathBuf::from(&scene.source))
            .chain(scene.receivers.iter().filter_map(|r| match r {
                ReceiverSpec::Points(p) => Some(scene.resolve(&p.path)),
                _ => None,
            }))
            .collect(),
        files: Vec::new(),
    };
    let total_work: u64 = scene
        .receivers
        .iter()
        .filter_map(|r| r.resolution())
        .map(|[w, h]| w as u64 * h as u64)
        .sum::<u64>()
        * renderer.setups.len() as u64;
    options.progress.set_length(total_work);
    let mut sets = Vec::new();
    for (index, spec) in scene.receivers.iter().enumerate() {
        sets.push(renderer.render_set(index, spec)?);
    }
    options.progress.finish_and_clear();
    let mut timing = renderer.timing;
    timing.gpu_kernel_s = renderer.kernel_time.map(|d| d.as_secs_f64());
    timing.total_s = start.elapsed().as_secs_f64();
    let summary = Summary {
        scene: scene.display_name(),
        source: scene.source.clone(),
        adapter: renderer.adapter.clone(),
        backend: if renderer.gpu.is_some() {
            Backend::Gpu
        } else {
            Backend::Cpu
        },
        solver: scene.solver,
        out_dir: options.out_dir.clone(),
        receivers: sets,
        timing,
        notes,
        scene_definition: scene.clone(),
    };
    let path = options.out_dir.join("summary.json");
    renderer.check_output(&path)?;
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(&mut *w, &summary).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?;
    let mut files = renderer.files;
    files.push(path);
    Ok(Rendered { summary, files })
}

struct Renderer<'a> {
    scene: &'a Scene,
    setups: Vec<LitSetup>,
    lights: Vec<LocalLight>,
    adapter: Option<String>,
    gpu: Option<&'a mut GpuSolver>,
    needs: Needs,
    options: &'a RenderOptions,
    timing: Timing,
    kernel_time: Option<Duration>,
    inputs: Vec<PathBuf>,
    files: Vec<PathBuf>,
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn fmt_vec(v: DVec3) -> String {
    let f = |x: f64| crate::plot::format_tick((x * 1e4).round() / 1e4);
    format!("({}, {}, {})", f(v.x), f(v.y), f(v.z))
}

impl Renderer<'_> {
    fn check_output(&self, path: &Path) -> Result<()> {
        let inputs: Vec<&Path> = self.inputs.iter().map(|p| p.as_path()).collect();
        crate::io::refuse_overwrite(path, &inputs)
    }

    fn lights_len(&self) -> usize {
        self.setups.len()
    }

    /// `NAME.` or `NAME.lightK.` for a per-light file.
    fn file_stem(&self, set: &str, light: Option<usize>) -> String {
        match light {
            Some(l) if self.lights_len() > 1 => format!("{set}.light{}", l + 1),
            _ => set.to_string(),
        }
    }

    fn variant(&self, kind: ReceiverKind) -> Result<Variant> {
        let n = self.needs;
        let mut outputs = vec![Output::Mask];
        for (wanted, output) in [
            (n.normal || n.error, Output::Normal),
            (n.point, Output::Point),
            (n.path_length, Output::PathLength),
            (n.incidence, Output::Incidence),
            (n.irradiance, Output::Irradiance),
        ] {
            if wanted {
                outputs.push(output);
            }
        }
        Ok(Variant::new(kind, &outputs)?.with_solver(self.scene.solver))
    }

    /// Solves one band for one light on the backend, and with the CPU
    /// reference when the error map is wanted.
    fn solve_band(&mut self, band: &Band, l: usize) -> Result<LightResults> {
        let sphere = self.scene.sphere;
        let light = self.lights[l];
        let intensity = self.setups[l].intensity;
        let needs = self.needs;
        let mut r = LightResults::default();
        let variant = self.variant(band.kind)?.with_light(LightKind::of(&light));
        if let Some(gpu) = self.gpu.as_deref_mut() {
            let job = Job {
                params: band.params(&light, &sphere, intensity),
                total: band.len() as u64,
                receivers: (band.kind == ReceiverKind::Points).then_some(&band.points[..]),
                table: (band.kind == ReceiverKind::EnvGrid).then_some(&band.table[..]),
            };
            let (data, stats) = gpu.run_collect(&variant, &job)?;
            self.timing.gpu_wall_s += stats.wall_time.as_secs_f64();
            if let Some(k) = stats.kernel_time {
                *self.kernel_time.get_or_insert(Duration::ZERO) += k;
            }
            r.status = data
                .mask
                .iter()
                .map(|&m| {
                    Status::from_code(m)
                        .ok_or_else(|| Error::Gpu(format!("the kernel wrote status code {m}")))
                })
                .collect::<Result<_>>()?;
            let v3 = |v: &[f32; 4]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            r.normal = data.normal.iter().map(v3).collect();
            r.point = data.point.iter().map(v3).collect();
            r.path_length = data.path_length.iter().map(|&x| x as f64).collect();
            r.cos_incidence = data.incidence.iter().map(|&x| x as f64).collect();
            r.irradiance = data.irradiance.iter().map(|&x| x as f64).collect();
            if needs.error {
                let t = Instant::now();
                // The light exactly as the kernel received it, so that the
                // error is the solver's alone.
                let seen = light.rounded_to_f32();
                let local: Vec<DVec3> = band.positions().iter().map(|p| p.as_dvec3()).collect();
                r.reference = reference::reflection_points(&local, &seen);
                r.error = r
                    .status
                    .iter()
                    .zip(&r.normal)
                    .zip(&r.reference)
                    .map(|((&s, &n), re)| {
                        if s == Status::Lit && re.status == Status::Lit {
                            angle_between(n, re.normal)
                        } else {
                            f64::NAN
                        }
                    })
                    .collect();
                self.timing.cpu_reference_s += secs(t);
            }
        } else {
            let t = Instant::now();
            let local: Vec<DVec3> = band.positions().iter().map(|p| p.as_dvec3()).collect();
            let refl = reference::reflection_points(&local, &light);
            r.status = refl.iter().map(|x| x.status).collect();
            if needs.normal {
                r.normal = refl.iter().map(|x| x.normal).collect();
            }
            if needs.world() {
                let o: Vec<_> = local
                    .par_iter()
                    .zip(&refl)
                    .map(|(&s, x)| optics(s, &light, x, &sphere, intensity))
                    .collect();
                if needs.point {
                    r.point = o.iter().map(|x| x.point).collect();
                }
                if needs.path_length {
                    r.path_length = o.iter().map(|x| x.path_length).collect();
                }
                if needs.incidence {
                    r.cos_incidence = o.iter().map(|x| x.cos_incidence).collect();
                }
                if needs.irradiance {
                    r.irradiance = o.iter().map(|x| x.irradiance).collect();
                }
            }
            self.timing.cpu_reference_s += secs(t);
        }
        self.options.progress.inc(band.len() as u64);
        Ok(r)
    }

    fn solve_lights(&mut self, band: &Band) -> Result<Vec<LightResults>> {
        (0..self.lights_len())
            .map(|l| self.solve_band(band, l))
            .collect()
    }

    /// Colour bars for irradiance (per light, and the total) and path
    /// length, from a coarse grid of the same receivers on the CPU.
    fn preview(&mut self, grid: &Grid) -> (Vec<Scale>, Scale, Vec<Scale>) {
        let t = Instant::now();
        let n = self.lights_len();
        let (row_step, col_step) = ((grid.height / 96).max(1), (grid.width / 192).max(1));
        let rows: Vec<u32> = (0..grid.height).step_by(row_step as usize).collect();
        let sphere = self.scene.sphere;
        // Per sample: irradiance and path length for each light.
        let samples: Vec<Vec<[f64; 2]>> = rows
            .par_iter()
            .flat_map_iter(|&row| {
                let band = grid.band(row..row + 1);
                let positions = band.positions();
                (0..grid.width)
                    .step_by(col_step as usize)
                    .map(|c| positions[c as usize].as_dvec3())
                    .collect::<Vec<_>>()
            })
            .map(|s| {
                self.lights
                    .iter()
                    .zip(&self.setups)
                    .map(|(light, setup)| {
                        let reflection = reference::reflection_point(s, light);
                        let o = optics(s, light, &reflection, &sphere, setup.intensity);
                        [o.irradiance, o.path_length]
                    })
                    .collect()
            })
            .collect();
        let column = |l: usize, k: usize| samples.iter().map(|s| s[l][k]).collect::<Vec<f64>>();
        let irradiance = (0..n)
            .map(|l| Scale::log_from_samples(&column(l, 0)))
            .collect();
        let totals: Vec<f64> = samples
            .iter()
            .map(|s| s.iter().map(|x| x[0]).sum())
            .collect();
        let path = (0..n)
            .map(|l| Scale::linear_from_samples(&column(l, 1)))
            .collect();
        self.timing.preview_s += secs(t);
        (irradiance, Scale::log_from_samples(&totals), path)
    }

    fn key_lines(&self, spec: &ReceiverSpec, layout: &Layout, light: Option<usize>) -> Vec<String> {
        let mut lines = vec![
            format!("scene: {}", self.scene.display_name()),
            format!("receivers: {}", spec.name()),
        ];
        let [w, h] = spec.resolution().unwrap_or_default();
        match spec {
            ReceiverSpec::Plane(_) => {
                lines.push(format!("plane grid {w} x {h}"));
                lines.push("left to right: edge_u".into());
                lines.push("bottom to top: edge_v".into());
            }
            ReceiverSpec::Environment(e) => {
                lines.push(format!("lat-long map {w} x {h}"));
                lines.push(format!("at {} around", crate::plot::format_tick(e.radius)));
                lines.push(fmt_vec(e.centre));
                lines.push("left to right:".into());
                lines.push(" longitude -180..180".into());
                lines.push(" (0 = forward)".into());
                lines.push("top to bottom:".into());
                lines.push(" latitude 90..-90".into());
                lines.push(" (90 = up)".into());
            }
            ReceiverSpec::Points(_) => {}
        }
        if layout.zoom > 1 {
            let z = layout.zoom;
            lines.push(format!("1 receiver = {z} x {z} px"));
        }
        let n = self.lights_len();
        let mut describe = |l: usize| {
            let which = if n > 1 {
                format!("light {} of {n}: ", l + 1)
            } else {
                String::new()
            };
            match self.scene.lights[l].position {
                Some(p) => {
                    lines.push(format!("{which}point light at"));
                    lines.push(fmt_vec(p));
                }
                None => {
                    lines.push(format!("{which}directional light"));
                    let d = self.scene.lights[l].direction.unwrap_or_default();
                    lines.push(format!("towards {}", fmt_vec(d)));
                }
            }
        };
        match light {
            Some(l) => describe(l),
            None => lines.push(format!("{n} lights")),
        }
        lines
    }

    /// Marks the lights on an environment map, where the map's centre sees them.
    fn mark_lights(
        &self,
        spec: &ReceiverSpec,
        grid: &Grid,
        image: &mut MapImage,
        light: Option<usize>,
    ) {
        let ReceiverSpec::Environment(e) = spec else {
            return;
        };
        let n = self.lights_len();
        for (l, scene_light) in self.scene.lights.iter().enumerate() {
            if light.is_some_and(|k| k != l) {
                continue;
            }
            let dir = match (scene_light.position, scene_light.direction) {
                (Some(p), _) => p - e.centre,
                (None, Some(d)) => d,
                (None, None) => continue,
            };
            if let Some((col, row)) = grid.direction_position(dir) {
                let label = if n > 1 {
                    format!("light {}", l + 1)
                } else {
                    "light".to_string()
                };
                image.mark(col, row, &label);
            }
        }
    }

    fn render_set(&mut self, index: usize, spec: &ReceiverSpec) -> Result<SetSummary> {
        let sphere = self.scene.sphere;
        match spec {
            ReceiverSpec::Plane(p) => self.render_grid(spec, Grid::plane(p, &sphere)),
            ReceiverSpec::Environment(e) => self.render_grid(spec, Grid::environment(e, &sphere)),
            ReceiverSpec::Points(p) => {
                let path = self.scene.resolve(&p.path);
                let points = crate::io::read_points(&path)?;
                let local: Vec<DVec3> = points.iter().map(|&x| sphere.to_local(x)).collect();
                if let Some((row, x)) = local
                    .iter()
                    .enumerate()
                    .find(|(_, x)| !x.as_vec3().is_finite())
                {
                    return Err(Error::Scene {
                        scene: self.scene.source.clone(),
                        field: format!("receivers[{index}].path"),
                        message: format!(
                            "row {row} is {:e} radii from the sphere, beyond f32 range",
                            x.length()
                        ),
                    });
                }
                let work = points.len() as u64 * self.lights_len() as u64;
                self.options.progress.inc_length(work);
                self.render_points(spec, pack_receivers(&local))
            }
        }
    }

    fn new_stats(&self, irradiance: Option<Scale>, path: Option<Scale>) -> LightStats {
        LightStats {
            counts: StatusCounts::default(),
            irradiance: ValueRange::empty(irradiance),
            path_length: ValueRange::empty(path),
            histogram: ErrorHistogram::default(),
            mismatches: 0,
            mismatch_list: Vec::new(),
            worst: Vec::new(),
        }
    }

    fn accumulate(&self, stats: &mut LightStats, band: &Band, r: &LightResults) {
        let needs = self.needs;
        for (i, &s) in r.status.iter().enumerate() {
            stats.counts.add(s);
            if s != Status::Lit {
                continue;
            }
            if needs.irradiance {
                stats.irradiance.add(r.irradiance[i]);
            }
            if needs.path_length {
                stats.path_length.add(r.path_length[i]);
            }
        }
        if !needs.error {
            return;
        }
        let sphere = self.scene.sphere;
        let receiver = |i: usize, error: Option<f64>| {
            let p = receiver_position(
                band.kind,
                &band.geometry,
                &band.table,
                &band.points,
                i as u32,
            );
            let (index, col_row) = match band.kind {
                ReceiverKind::Points => (band.first_row as u64 + i as u64, None),
                _ => {
                    let w = band.width as usize;
                    let row = band.first_row + (i / w) as u32;
                    (
                        row as u64 * w as u64 + (i % w) as u64,
                        Some([(i % w) as u32, row]),
                    )
                }
            };
            ReceiverRef {
                index,
                col_row,
                position: sphere.to_world(p.as_dvec3()).to_array(),
                status: r.status[i],
                reference_status: r.reference[i].status,
                error,
            }
        };
        for (i, &e) in r.error.iter().enumerate() {
            if r.status[i] != r.reference[i].status {
                stats.mismatches += 1;
                if stats.mismatch_list.len() < ErrorSummary::LISTED {
                    stats.mismatch_list.push(receiver(i, None));
                }
                continue;
            }
            if e.is_nan() && r.status[i] != Status::Lit {
                continue;
            }
            stats.histogram.add(e);
            let full = stats.worst.len() >= ErrorSummary::LISTED;
            let smallest = stats.worst.last().and_then(|w| w.error).unwrap_or(0.0);
            if !full || e > smallest || e.is_nan() {
                stats.worst.push(receiver(i, Some(e)));
                stats.worst.sort_by(|a, b| {
                    let key = |x: &ReceiverRef| {
                        x.error.map_or(
                            f64::INFINITY,
                            |e| if e.is_nan() { f64::INFINITY } else { e },
                        )
                    };
                    key(b).total_cmp(&key(a))
                });
                stats.worst.truncate(ErrorSummary::LISTED);
            }
        }
    }

    fn light_summaries(&self, stats: Vec<LightStats>) -> Vec<LightSummary> {
        stats
            .into_iter()
            .enumerate()
            .map(|(l, s)| LightSummary {
                light: l,
                kind: if self.lights[l].is_directional() {
                    "directional"
                } else {
                    "point"
                },
                counts: s.counts,
                irradiance: if self.needs.irradiance {
                    s.irradiance.finished()
                } else {
                    None
                },
                path_length: if self.needs.path_length {
                    s.path_length.finished()
                } else {
                    None
                },
                error: self.needs.error.then(|| ErrorSummary {
                    angle: s.histogram.stats(),
                    status_mismatches: s.mismatches,
                    mismatches: s.mismatch_list,
                    worst: s.worst,
                }),
            })
            .collect()
    }

    fn painters(&mut self, grid: &Grid) -> Vec<Painter> {
        let n = self.lights_len();
        let needs = self.needs;
        let scene = self.scene;
        let (irradiance, total, path) = if needs.irradiance || needs.path_length {
            self.preview(grid)
        } else {
            (Vec::new(), Scale::Log { lo: 1e-3, hi: 1.0 }, Vec::new())
        };
        let mut painters = Vec::new();
        for l in 0..n {
            let wants = |o: Output| scene.wants(SceneOutput::Kernel(o));
            if wants(Output::Normal) {
                painters.push(Painter::Normal(l));
            }
            if wants(Output::Mask) {
                painters.push(Painter::Mask(l));
            }
            if needs.irradiance {
                painters.push(Painter::Irradiance(l, irradiance[l]));
            }
            if needs.path_length {
                painters.push(Painter::PathLength(l, path[l]));
            }
            if needs.incidence {
                painters.push(Painter::Incidence(l));
            }
            if needs.error {
                painters.push(Painter::Error(l));
            }
        }
        if needs.irradiance && n > 1 {
            painters.push(Painter::TotalIrradiance(total));
        }
        painters
    }

    fn map_path(&self, set: &str, painter: &Painter) -> PathBuf {
        let stem = match painter {
            Painter::TotalIrradiance(_) => set.to_string(),
            p => self.file_stem(set, p.light()),
        };
        self.options
            .out_dir
            .join(format!("{stem}.{}.png", painter.output_name()))
    }

    fn render_grid(&mut self, spec: &ReceiverSpec, grid: Grid) -> Result<SetSummary> {
        let name = spec.name().to_string();
        let layout = Layout::new(grid.width, grid.height);
        let painters = self.painters(&grid);
        let paths: Vec<PathBuf> = painters.iter().map(|p| self.map_path(&name, p)).collect();
        for p in &paths {
            self.check_output(p)?;
        }
        let mut images: Vec<MapImage> = painters
            .iter()
            .map(|p| {
                let mut image =
                    MapImage::new(layout, &p.key(self.key_lines(spec, &layout, p.light())));
                self.mark_lights(spec, &grid, &mut image, p.light());
                image
            })
            .collect();
        let mut stats: Vec<LightStats> = (0..self.lights_len())
            .map(|l| {
                let scale = |want: bool, pick: &dyn Fn(&Painter) -> Option<Scale>| {
                    want.then(|| painters.iter().find_map(pick)).flatten()
                };
                self.new_stats(
                    scale(self.needs.irradiance, &|p| match p {
                        Painter::Irradiance(k, s) if *k == l => Some(*s),
                        _ => None,
                    }),
                    scale(self.needs.path_length, &|p| match p {
                        Painter::PathLength(k, s) if *k == l => Some(*s),
                        _ => None,
                    }),
                )
            })
            .collect();
        let mut total = ValueRange::empty(painters.iter().find_map(|p| match p {
            Painter::TotalIrradiance(s) => Some(*s),
            _ => None,
        }));
        let mut npz = self.npz_sets(&name, grid.kind, [grid.height as u64, grid.width as u64])?;

        let png_err = |path: &Path| {
            let path = path.to_path_buf();
            move |e: png::EncodingError| Error::Write {
                path: path.clone(),
                source: std::io::Error::other(e),
            }
        };
        let mut files: Vec<AtomicFile> = paths
            .iter()
            .map(|p| AtomicFile::create(p))
            .collect::<Result<_>>()?;
        let mut writers = Vec::with_capacity(files.len());
        for (file, path) in files.iter_mut().zip(&paths) {
            writers.push(
                layout
                    .encoder(file.writer())
                    .write_header()
                    .map_err(png_err(path))?,
            );
        }
        let mut streams = Vec::with_capacity(writers.len());
        for (writer, path) in writers.iter_mut().zip(&paths) {
            streams.push(writer.stream_writer().map_err(png_err(path))?);
        }

        for rows in grid.band_rows(self.options.band_receivers.max(1)) {
            let band = grid.band(rows);
            let results = self.solve_lights(&band)?;
            for (s, r) in stats.iter_mut().zip(&results) {
                self.accumulate(s, &band, r);
            }
            if self.needs.irradiance && results.len() > 1 {
                for i in 0..band.len() {
                    let sum: f64 = results.iter().map(|r| r.irradiance[i]).sum();
                    if sum > 0.0 {
                        total.add(sum);
                    }
                }
            }
            let t = Instant::now();
            let width = band.width as usize;
            images
                .par_iter_mut()
                .zip(streams.par_iter_mut())
                .zip(painters.par_iter().zip(&paths))
                .try_for_each(|((image, stream), (painter, path))| {
                    let mut colours = Vec::with_capacity(width);
                    for row in 0..band.rows as usize {
                        colours.clear();
                        colours.extend(
                            (row * width..(row + 1) * width).map(|i| painter.colour(&results, i)),
                        );
                        image
                            .write_grid_row(stream, &colours)
                            .map_err(|source| Error::Write {
                                path: path.clone(),
                                source,
                            })?;
                    }
                    Ok::<(), Error>(())
                })?;
            self.timing.png_s += secs(t);
            self.append_npz(&mut npz, &band, &results)?;
        }

        let t = Instant::now();
        for ((image, mut stream), path) in images.iter_mut().zip(streams).zip(&paths) {
            image.finish(&mut stream).map_err(|source| Error::Write {
                path: path.clone(),
                source,
            })?;
            stream.finish().map_err(png_err(path))?;
        }
        for (writer, path) in writers.into_iter().zip(&paths) {
            writer.finish().map_err(png_err(path))?;
        }
        for file in files {
            file.commit()?;
        }
        self.timing.png_s += secs(t);
        let mut written = paths;
        written.extend(self.finish_npz(npz)?);
        self.files.extend(written.iter().cloned());
        Ok(SetSummary {
            name,
            kind: spec.kind(),
            resolution: Some([grid.width, grid.height]),
            receivers: grid.len(),
            lights: self.light_summaries(stats),
            total_irradiance: (self.lights_len() > 1 && self.needs.irradiance)
                .then(|| total.finished())
                .flatten(),
            files: written,
        })
    }

    fn render_points(&mut self, spec: &ReceiverSpec, packed: Vec<[f32; 4]>) -> Result<SetSummary> {
        let name = spec.name().to_string();
        let n = packed.len();
        let mut stats: Vec<LightStats> = (0..self.lights_len())
            .map(|_| self.new_stats(None, None))
            .collect();
        let mut npz = self.npz_sets(&name, ReceiverKind::Points, [n as u64, 1])?;
        let chunk = self.options.band_receivers.clamp(1, u32::MAX as u64) as usize;
        for (k, part) in packed.chunks(chunk).enumerate() {
            let band = Band::points(part.to_vec(), (k * chunk) as u32);
            let results = self.solve_lights(&band)?;
            for (s, r) in stats.iter_mut().zip(&results) {
                self.accumulate(s, &band, r);
            }
            self.append_npz(&mut npz, &band, &results)?;
        }
        let written = self.finish_npz(npz)?;
        self.files.extend(written.iter().cloned());
        Ok(SetSummary {
            name,
            kind: spec.kind(),
            resolution: None,
            receivers: n as u64,
            lights: self.light_summaries(stats),
            total_irradiance: None,
            files: written,
        })
    }

    // -----------------------------------------------------------------------
    // Raw arrays

    /// One `.npz` per light, its arrays streamed to temporary `.npy` files.
    fn npz_sets(&self, set: &str, kind: ReceiverKind, shape: [u64; 2]) -> Result<Vec<NpzSet>> {
        if !self.options.npz {
            return Ok(Vec::new());
        }
        let shape: Vec<u64> = match kind {
            ReceiverKind::Points => vec![shape[0]],
            _ => shape.to_vec(),
        };
        let gpu = self.gpu.is_some();
        let n = self.needs;
        let mut arrays = vec![(Array::Receiver, true), (Array::Status, true)];
        arrays.extend([
            (Array::Normal, n.normal || n.error),
            (Array::Point, n.point),
            (Array::PathLength, n.path_length),
            (Array::CosIncidence, n.incidence),
            (Array::Irradiance, n.irradiance),
            (Array::ReferenceNormal, n.error),
            (Array::ReferenceStatus, n.error),
            (Array::Error, n.error),
        ]);
        (0..self.lights_len())
            .map(|l| {
                let path = self
                    .options
                    .out_dir
                    .join(format!("{}.npz", self.file_stem(set, Some(l))));
                self.check_output(&path)?;
                let arrays = arrays
                    .iter()
                    .filter(|(_, on)| *on)
                    .map(|&(a, _)| TempArray::create(&path, a, &shape, a.dtype(gpu)))
                    .collect::<Result<_>>()?;
                Ok(NpzSet { path, arrays })
            })
            .collect()
    }

    fn append_npz(
        &mut self,
        sets: &mut [NpzSet],
        band: &Band,
        results: &[LightResults],
    ) -> Result<()> {
        if sets.is_empty() {
            return Ok(());
        }
        let t = Instant::now();
        let sphere = self.scene.sphere;
        let world: Vec<DVec3> = band
            .positions()
            .iter()
            .map(|p| sphere.to_world(p.as_dvec3()))
            .collect();
        for (set, r) in sets.iter_mut().zip(results) {
            for a in &mut set.arrays {
                a.append(r, &world).map_err(|source| Error::Write {
                    path: set.path.clone(),
                    source,
                })?;
            }
        }
        self.timing.npz_s += secs(t);
        Ok(())
    }

    fn finish_npz(&mut self, sets: Vec<NpzSet>) -> Result<Vec<PathBuf>> {
        let t = Instant::now();
        let mut written = Vec::new();
        for set in sets {
            let mut finished = Vec::new();
            for a in set.arrays {
                finished.push(a.finish().map_err(|source| Error::Write {
                    path: set.path.clone(),
                    source,
                })?);
            }
            write_atomic(&set.path, |w| {
                let mut npz = npyz::npz::NpzWriter::new(w);
                for (name, temp) in &finished {
                    let size = std::fs::metadata(&temp.0)?.len();
                    let options = npyz::zip::write::FileOptions::default()
                        .compression_method(npyz::zip::CompressionMethod::Stored)
                        .large_file(size >= u32::MAX as u64);
                    npz.zip_writer()
                        .start_file(npyz::npz::file_name_from_array_name(name), options)
                        .map_err(std::io::Error::other)?;
                    std::io::copy(&mut File::open(&temp.0)?, npz.zip_writer())?;
                }
                npz.zip_writer().finish().map_err(std::io::Error::other)?;
                Ok(())
            })?;
            written.push(set.path);
        }
        self.timing.npz_s += secs(t);
        Ok(written)
    }
}

/// The arrays of one `.npz`.
struct NpzSet {
    path: PathBuf,
    arrays: Vec<TempArray>,
}

/// One array of an `.npz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Array {
    Receiver,
    Status,
    Normal,
    Point,
    PathLength,
    CosIncidence,
    Irradiance,
    ReferenceNormal,
    ReferenceStatus,
    Error,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DType {
    U8,
    F32,
    F64,
}

impl Array {
    fn name(self) -> &'static str {
        match self {
            Array::Receiver => "receiver",
            Array::Status => "status",
            Array::Normal => "normal",
            Array::Point => "point",
            Array::PathLength => "path_length",
            Array::CosIncidence => "incidence",
            Array::Irradiance => "irradiance",
            Array::ReferenceNormal => "reference_normal",
            Array::ReferenceStatus => "reference_status",
            Array::Error => "error",
        }
    }

    fn components(self) -> u64 {
        match self {
            Array::Receiver | Array::Normal | Array::Point | Array::ReferenceNormal => 3,
            _ => 1,
        }
    }

    /// GPU results are stored as the f32 they are; everything computed on
    /// the CPU (and the receivers' world positions) in f64.
    fn dtype(self, gpu: bool) -> DType {
        match self {
            Array::Status | Array::ReferenceStatus => DType::U8,
            Array::Receiver | Array::ReferenceNormal | Array::Error => DType::F64,
            _ if gpu => DType::F32,
            _ => DType::F64,
        }
    }

    fn values(self, r: &LightResults, world: &[DVec3], out: &mut Vec<f64>) {
        out.clear();
        let v3 = |out: &mut Vec<f64>, v: &[DVec3]| out.extend(v.iter().flat_map(|x| x.to_array()));
        match self {
            Array::Receiver => v3(out, world),
            Array::Status => out.extend(r.status.iter().map(|s| s.code() as f64)),
            Array::Normal => v3(out, &r.normal),
            Array::Point => v3(out, &r.point),
            Array::PathLength => out.extend(&r.path_length),
            Array::CosIncidence => out.extend(&r.cos_incidence),
            Array::Irradiance => out.extend(&r.irradiance),
            Array::ReferenceNormal => out.extend(
                r.reference
                    .iter()
                    .flat_map(|x: &Reflection| x.normal.to_array()),
            ),
            Array::ReferenceStatus => {
                out.extend(r.reference.iter().map(|x| x.status.code() as f64))
            }
            Array::Error => out.extend(&r.error),
        }
    }
}

/// Removes its file when dropped.
struct TempPath(PathBuf);

impl Drop for TempPath {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

enum ArrayWriter {
    U8(npyz::NpyWriter<u8, BufWriter<File>>),
    F32(npyz::NpyWriter<f32, BufWriter<File>>),
    F64(npyz::NpyWriter<f64, BufWriter<File>>),
}

/// An array streamed to a temporary `.npy` next to its `.npz`.
struct TempArray {
    array: Array,
    temp: TempPath,
    writer: ArrayWriter,
    buffer: Vec<f64>,
}

impl TempArray {
    fn create(npz: &Path, array: Array, shape: &[u64], dtype: DType) -> Result<TempArray> {
        let file_name = npz
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let temp = TempPath(npz.with_file_name(format!(
            ".{file_name}.{}.npy.tmp-{}",
            array.name(),
            std::process::id()
        )));
        let err = |source| Error::Write {
            path: npz.to_path_buf(),
            source,
        };
        let file = BufWriter::new(File::create(&temp.0).map_err(err)?);
        let mut shape = shape.to_vec();
        if array.components() > 1 {
            shape.push(array.components());
        }
        let writer = match dtype {
            DType::U8 => ArrayWriter::U8(begin_npy(file, &shape).map_err(err)?),
            DType::F32 => ArrayWriter::F32(begin_npy(file, &shape).map_err(err)?),
            DType::F64 => ArrayWriter::F64(begin_npy(file, &shape).map_err(err)?),
        };
        Ok(TempArray {
            array,
            temp,
            writer,
            buffer: Vec::new(),
        })
    }

    fn append(&mut self, r: &LightResults, world: &[DVec3]) -> std::io::Result<()> {
        self.array.values(r, world, &mut self.buffer);
        let values = self.buffer.iter().copied();
        match &mut self.writer {
            ArrayWriter::U8(w) => w.extend(values.map(|v| v as u8)),
            // Exact: these are f32 GPU values widened to f64.
            ArrayWriter::F32(w) => w.extend(values.map(|v| v as f32)),
            ArrayWriter::F64(w) => w.extend(values),
        }
    }

    fn finish(self) -> std::io::Result<(&'static str, TempPath)> {
        match self.writer {
            ArrayWriter::U8(w) => w.finish()?,
            ArrayWriter::F32(w) => w.finish()?,
            ArrayWriter::F64(w) => w.finish()?,
        }
        Ok((self.array.name(), self.temp))
    }
}

/// Starts an `.npy` of `T` with `shape` on `file`.
fn begin_npy<T: npyz::AutoSerialize>(
    file: BufWriter<File>,
    shape: &[u64],
) -> std::io::Result<npyz::NpyWriter<T, BufWriter<File>>> {
    use npyz::WriterBuilder;
    npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(file)
        .begin_nd()
}
