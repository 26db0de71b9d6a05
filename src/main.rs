//! `alhazen` command line: a thin layer over the library. Bare `alhazen`
//! renders the built-in default scene into `out/`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, LazyLock};
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use glam::DVec3;

mod probe_cli;

use alhazen::io::LiveFiles;
use alhazen::render::{RenderOptions, render};
use alhazen::scene::Scene;
use alhazen::{
    Backend, ErrorCategory, GpuSolver, Light, Precision, Progress, Setup, Solver, Sphere,
};

/// This process's staging directories and temporary files, for the
/// SIGINT and SIGTERM handler ([`clean_up_on_signals`]) to remove.
static LIVE: LazyLock<Arc<LiveFiles>> = LazyLock::new(Arc::default);

/// `--backend`: the CLI's mirror of [`Backend`], so that the library needs no clap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BackendArg {
    /// The WGSL kernel in f32 on a GPU adapter (Vulkan, Metal or DX12 unless WGPU_BACKEND says otherwise).
    Gpu,
    /// The f64 reference on all CPU cores.
    Cpu,
    /// The faster: a hardware GPU, else the CPU (with a note when the only
    /// adapter is a software one such as lavapipe, a warning when none opens).
    Auto,
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Backend {
        match b {
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
            BackendArg::Auto => Backend::Auto,
        }
    }
}

/// A progress bar on stderr, drawn only when stderr is a terminal.
struct Bar(indicatif::ProgressBar);

impl Bar {
    /// A bar counting `unit`s, or `None` when stderr is not a terminal.
    fn on_terminal(unit: &str) -> anyhow::Result<Option<Arc<Bar>>> {
        if !std::io::stderr().is_terminal() {
            return Ok(None);
        }
        let style = indicatif::ProgressStyle::with_template(&format!(
            "{{spinner}} {{wide_bar}} {{percent:>3}}% {{human_pos}}/{{human_len}} {unit}, {{eta}} left"
        ))
        .context("progress bar template")?;
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(0),
            indicatif::ProgressDrawTarget::stderr(),
        )
        .with_style(style);
        Ok(Some(Arc::new(Bar(bar))))
    }
}

impl Progress for Bar {
    fn add_total(&self, more: u64) {
        self.0.inc_length(more);
    }
    fn advance(&self, done: u64) {
        self.0.inc(done);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// Where bare `alhazen` and `alhazen render` write by default.
const DEFAULT_OUT_DIR: &str = "out";

/// Points of reflection on a sphere, on the GPU, checked against a CPU f64 reference.
///
/// Without a command, renders the built-in default scene into out/ (the
/// render options below apply).
#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    /// Print the adapter and other details.
    #[arg(short, long, global = true)]
    verbose: bool,
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    default: RenderFlags,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve for receivers read from an (n, 3) .npy file; write normal and status to an .npz.
    Solve(SolveArgs),
    /// Time and check every solver variant; write report.md, report.json and error_vs_time.png.
    Report(ReportArgs),
    /// Measure the GPU kernel and the f64 reference against a double-double
    /// ground truth on stiff and extreme cases; fail if any point is out of
    /// tolerance.
    Stress(StressArgs),
    /// Render a scene's highlight maps (PNG) and summary.json; without SCENE, the built-in default.
    Render(RenderArgs),
    /// Print the built-in default scene (TOML), a starting point for your own.
    DefaultScene,
    /// Unwrap photos of a mirrored ball, taken from a finite distance, into
    /// an equirectangular environment map (EXR), exactly.
    Unwrap(probe_cli::UnwrapArgs),
    /// A synthetic photo of a perfect chrome ball in an environment map (the
    /// inverse of unwrap).
    Ball(probe_cli::BallArgs),
}

#[derive(Debug, clap::Args)]
struct ReportArgs {
    /// Small sizes only: under a minute on lavapipe.
    #[arg(long)]
    quick: bool,
    /// Output directory.
    #[arg(long, default_value = "report")]
    out: PathBuf,
    /// Grid sides to time instead of the defaults, e.g. 1024,4096.
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<u32>>,
}

#[derive(Debug, clap::Args)]
struct StressArgs {
    /// Directory for the error-against-conditioning chart and stress.json.
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// gpu: the kernel and the reference; cpu: the reference only; auto:
    /// the kernel too if a GPU adapter opens.
    #[arg(long, value_enum, default_value_t = BackendArg::Gpu)]
    backend: BackendArg,
}

#[derive(Debug, clap::Args)]
struct RenderArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    scene: Option<PathBuf>,
    #[command(flatten)]
    flags: RenderFlags,
}

#[derive(Debug, clap::Args)]
struct RenderFlags {
    /// Output directory, created if missing.
    #[arg(long, default_value = DEFAULT_OUT_DIR)]
    out: PathBuf,
    /// Also write the raw per-receiver arrays, one .npz per receiver set and light.
    #[arg(long)]
    npz: bool,
    /// Override the resolution of every grid, e.g. 256x128.
    #[arg(long, value_parser = parse_resolution)]
    resolution: Option<[u32; 2]>,
    /// Override the scene's backend.
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Override the scene's GPU precision: f32, or f64 end to end (needs SHADER_F64).
    #[arg(long)]
    precision: Option<Precision>,
    /// Map files: png (pictures, the default), exr (the data as 32-bit
    /// float channels, one NAME.exr per set and light), or png,exr.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "png")]
    format: Vec<MapFormat>,
}

/// `--format`: what `render` writes the maps as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MapFormat {
    /// PNG pictures with keys.
    Png,
    /// 32-bit float OpenEXR data.
    Exr,
}

#[derive(Debug, clap::Args)]
struct SolveArgs {
    /// Light position X,Y,Z (or, with --directional, the direction towards the light).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    light: DVec3,
    /// The light is at infinity in the direction --light.
    #[arg(long)]
    directional: bool,
    /// Sphere centre and radius CX,CY,CZ,R.
    #[arg(long, value_parser = parse_sphere, allow_hyphen_values = true, default_value = "0,0,0,1")]
    sphere: Sphere,
    /// Receivers: float32 or float64 array of shape (n, 3), world coordinates.
    #[arg(long)]
    points: PathBuf,
    /// Output .npz with `normal` (n, 3) and `status` (n,) uint8; `-` for
    /// stdout. A device or FIFO is written to, never replaced.
    #[arg(long)]
    out: PathBuf,
    /// Deflate the .npz entries (stored by default).
    #[arg(long)]
    compress: bool,
    /// Where to solve.
    #[arg(long, value_enum, default_value_t = BackendArg::Gpu)]
    backend: BackendArg,
    /// GPU solver: robust (the default), newton-K (K fixed Newton steps),
    /// closed-form or f64. Not for --backend cpu, which always runs the f64
    /// reference.
    #[arg(long, value_parser = parse_solver)]
    solver: Option<Solver>,
    /// GPU precision: f32 (default), or f64 end to end (f64 receivers in, float64 normals out; needs SHADER_F64).
    #[arg(long, default_value = "f32")]
    precision: Precision,
}

fn parse_solver(s: &str) -> Result<Solver, String> {
    let solver = Solver::parse(s)?;
    if solver.is_benchmark_only() {
        return Err(format!(
            "'{s}' is a benchmark variant of `alhazen report` that computes no reflection"
        ));
    }
    Ok(solver)
}

/// Refuses `--solver` where it would not apply: the CPU runs the f64 reference.
fn check_solver(solver: Option<Solver>, backend: Backend) -> anyhow::Result<Solver> {
    match solver {
        Some(s) if backend == Backend::Cpu => Err(alhazen::Error::InvalidInput(format!(
            "--solver {} applies to the GPU kernel; --backend cpu always runs the f64 reference",
            s.name()
        ))
        .into()),
        s => Ok(s.unwrap_or_default()),
    }
}

fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let values: Vec<f64> = s
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("'{v}': {e}")))
        .collect::<Result<_, _>>()?;
    let array: [f64; N] = values
        .try_into()
        .map_err(|v: Vec<f64>| format!("expected {N} comma-separated numbers, got {}", v.len()))?;
    if let Some(bad) = array.iter().find(|x| !x.is_finite()) {
        return Err(format!("{bad} is not finite"));
    }
    Ok(array)
}

fn parse_vec3(s: &str) -> Result<DVec3, String> {
    parse_numbers::<3>(s).map(DVec3::from_array)
}

fn parse_sphere(s: &str) -> Result<Sphere, String> {
    let [x, y, z, r] = parse_numbers::<4>(s)?;
    Sphere::new(DVec3::new(x, y, z), r).map_err(|e| e.to_string())
}

fn parse_resolution(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}': expected WIDTHxHEIGHT, e.g. 256x128"))?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|e| format!("'{v}' in '{s}': {e}"))
    };
    Ok([side(w)?, side(h)?])
}

/// The GPU that `backend` resolves to for `precision` (none for the CPU),
/// with the library's note printed once when `auto` chose the CPU.
fn open_gpu(
    backend: Backend,
    precision: Precision,
    verbose: bool,
) -> anyhow::Result<Option<GpuSolver>> {
    let opened = alhazen::solve::open_backend(backend, precision)?;
    if let Some(note) = &opened.note {
        let kind = if opened.fallback.is_some() {
            "warning"
        } else {
            "note"
        };
        eprintln!("{kind}: {note}");
    }
    if let Some(hint) = opened.fallback.as_ref().and_then(hint_for) {
        eprintln!("hint: {hint}");
    }
    if let (true, Some(gpu)) = (verbose, &opened.gpu) {
        eprintln!("adapter: {}", gpu.context.describe());
    }
    Ok(opened.gpu)
}

fn run_solve(args: &SolveArgs, verbose: bool, started: Instant) -> anyhow::Result<()> {
    let light = if args.directional {
        Light::Directional(args.light)
    } else {
        Light::Point(args.light)
    };
    let setup = Setup::new(args.sphere, light)?;
    let backend = args.backend.into();
    let solver = check_solver(args.solver, backend)?;
    let to_stdout = alhazen::io::output_kind(&args.out) == alhazen::io::OutputKind::Stdout;
    if to_stdout && std::io::stdout().is_terminal() {
        return Err(alhazen::Error::InvalidInput(
            "--out writes a binary .npz to stdout, which is a terminal; redirect it".into(),
        )
        .into());
    }
    let mut options = alhazen::batch::FileOptions {
        compress: args.compress,
        precision: args.precision,
        live: Arc::clone(&LIVE),
        ..Default::default()
    };
    if let Some(bar) = Bar::on_terminal("receivers")? {
        options.progress = bar;
    }
    let mut gpu = open_gpu(backend, args.precision, verbose)?;
    let solved = alhazen::batch::solve_file(
        &args.points,
        &args.out,
        &setup,
        backend,
        gpu.as_mut(),
        solver,
        &options,
    )?;
    let line = solved.summary_line(started.elapsed());
    if to_stdout {
        // stdout carries the .npz.
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
    Ok(())
}

fn run_report(args: &ReportArgs, verbose: bool) -> anyhow::Result<()> {
    let mut gpu = GpuSolver::open()?;
    eprintln!("adapter: {}", gpu.context.describe());
    let options = if args.quick {
        alhazen::eval::report::ReportOptions::quick()
    } else {
        alhazen::eval::report::ReportOptions::full()
    };
    let options = match &args.sizes {
        Some(sizes) => alhazen::eval::report::ReportOptions {
            sizes: sizes.clone(),
            ..options
        },
        None => options,
    };
    let stress: Vec<_> = alhazen::eval::stress::suite()?
        .into_iter()
        .map(|scene| {
            let points = scene.receivers.iter().map(|p| p.as_vec3()).collect();
            (points, scene.light)
        })
        .collect();
    let bar = Bar::on_terminal("steps")?;
    let steps: &dyn Progress = match &bar {
        Some(b) => &**b,
        None => &alhazen::NoProgress,
    };
    let report = alhazen::eval::report::run_report(
        &mut gpu,
        &options,
        &stress,
        |line| match &bar {
            // Each row above the bar as it is measured.
            Some(b) => b.0.println(line),
            None if verbose => eprintln!("{line}"),
            None => {}
        },
        steps,
    )?;
    steps.finish();
    report
        .write(&args.out, &LIVE)
        .with_context(|| format!("writing the report to {}", args.out.display()))?;
    println!("{}", report.to_markdown());
    println!(
        "wrote {}/report.md, report.json, error_vs_time.png",
        args.out.display()
    );
    Ok(())
}

/// Failing points printed before the error.
const LISTED_FAILURES: usize = 10;

fn run_stress(args: &StressArgs, verbose: bool) -> anyhow::Result<()> {
    let mut gpu = open_gpu(args.backend.into(), Precision::F32, verbose)?;
    let bar = Bar::on_terminal("receivers' ground truth")?;
    let report = match &bar {
        Some(b) => alhazen::eval::stress::run_with(gpu.as_mut(), &**b)?,
        None => alhazen::eval::stress::run(gpu.as_mut())?,
    };
    if let Some(b) = &bar {
        b.finish();
    }
    println!(
        "alhazen stress, {}, {}",
        report.date,
        report
            .adapter
            .as_deref()
            .unwrap_or("no GPU (reference only)")
    );
    println!("{}", alhazen::eval::stress::TOLERANCE_NOTE);
    print!("{}", report.table());
    let t = report.times;
    println!(
        "truth and conditioning {:.2} s, reference {:.3} s, gpu {:.3} s",
        t.truth.as_secs_f64(),
        t.reference.as_secs_f64(),
        t.gpu.as_secs_f64()
    );
    for path in report.write_outputs(&args.out, &LIVE)? {
        println!("wrote {}", path.display());
    }
    let failures = report.failures();
    if failures.is_empty() {
        return Ok(());
    }
    for p in failures.iter().take(LISTED_FAILURES) {
        eprintln!("{}", p.describe());
    }
    anyhow::bail!(
        "stress suite failed at {} of {} points",
        failures.len(),
        report.points.len()
    )
}

fn run_render(scene: Option<&PathBuf>, args: &RenderFlags, verbose: bool) -> anyhow::Result<()> {
    let mut scene = match scene {
        // The scene's errors name its file.
        Some(path) => Scene::load(path)?,
        None => Scene::default_scene().context("the built-in default scene")?,
    };
    if let Some(resolution) = args.resolution {
        scene
            .set_grid_resolution(resolution)
            .context("--resolution")?;
    }
    if let Some(precision) = args.precision {
        scene.precision = precision;
    }
    let backend_arg = args.backend.map(Backend::from);
    let backend = backend_arg.unwrap_or(scene.backend);
    let mut gpu = open_gpu(backend, scene.precision, verbose)?;
    let out = &args.out;
    let mut options = RenderOptions::new(out);
    options.live = Arc::clone(&LIVE);
    options.npz = args.npz;
    options.maps = args.format.contains(&MapFormat::Png);
    options.exr = args.format.contains(&MapFormat::Exr);
    options.backend = backend_arg;
    if let Some(bar) = Bar::on_terminal("receivers")? {
        options.progress = bar;
    }
    // Every error of a render names its file, field or output.
    let rendered = render(&scene, &options, gpu.as_mut())?;
    print!("{}", rendered.summary.report());
    println!("wrote {} files to {}:", rendered.files.len(), out.display());
    for file in &rendered.files {
        println!("  {}", file.display());
    }
    Ok(())
}

/// The library error behind `error`, if there is one.
fn library_error(error: &anyhow::Error) -> Option<&alhazen::Error> {
    error
        .chain()
        .find_map(|e| e.downcast_ref::<alhazen::Error>())
}

/// The exit code: 2 for bad input, 3 when no usable GPU is available, 1
/// for anything else.
fn exit_code(error: &anyhow::Error) -> u8 {
    match library_error(error).map(alhazen::Error::category) {
        Some(ErrorCategory::Input) => 2,
        Some(ErrorCategory::NoGpu) => 3,
        _ => 1,
    }
}

/// What to do about `error`, where the CLI knows more than the message.
fn hint(error: &anyhow::Error) -> Option<&'static str> {
    hint_for(library_error(error)?)
}

/// What to do about a library error, where the CLI knows more than the
/// message.
fn hint_for(error: &alhazen::Error) -> Option<&'static str> {
    match error {
        alhazen::Error::NoAdapter { .. } => Some(
            "install a Vulkan driver (on Debian/Ubuntu: `apt-get install libvulkan1 \
             mesa-vulkan-drivers` for lavapipe) or set WGPU_BACKEND to another wgpu \
             backend; `solve`, `render` and `stress` also run on the CPU with `--backend cpu`",
        ),
        _ => None,
    }
}

/// On SIGINT or SIGTERM: remove this run's staging directories and
/// temporary files, then exit with 128 + the signal's number, as a shell does.
fn clean_up_on_signals() -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .context("installing the SIGINT and SIGTERM handlers")?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until the exit: no other thread creates, lists or
                // commits an output in between.
                let _stopped = LIVE.remove_all();
                // Said after the removal, and never a panic: stderr may be
                // a closed pipe.
                let _ = std::io::Write::write_all(
                    &mut std::io::stderr(),
                    b"\ninterrupted: removed this run's unfinished outputs\n",
                );
                std::process::exit(128 + signal);
            }
        })
        .context("starting the signal thread")?;
    Ok(())
}

/// Keeps Mesa's device-selection layer out of this compute-only process.
/// Inside `vkEnumeratePhysicalDevices` it connects to a Wayland display,
/// because wgpu enables the window-system extensions, and without one
/// libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set" on
/// every run. wgpu picks the adapter itself; a user who sets either
/// variable keeps the layer as they asked.
fn quiet_vulkan_layers() {
    if std::env::var_os("NODEVICE_SELECT").is_none()
        && std::env::var_os("MESA_VK_DEVICE_SELECT").is_none()
    {
        // SAFETY: called first thing in `main`, before any other thread
        // exists that could read the environment.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn main() -> ExitCode {
    let started = Instant::now();
    quiet_vulkan_layers();
    if let Err(e) = clean_up_on_signals() {
        eprintln!("warning: {e:#}");
    }
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Solve(args)) => run_solve(args, cli.verbose, started),
        Some(Command::Report(args)) => run_report(args, cli.verbose),
        Some(Command::Stress(args)) => run_stress(args, cli.verbose),
        Some(Command::Render(args)) => run_render(args.scene.as_ref(), &args.flags, cli.verbose),
        Some(Command::Unwrap(args)) => probe_cli::run_unwrap(args, cli.verbose),
        Some(Command::Ball(args)) => probe_cli::run_ball(args),
        Some(Command::DefaultScene) => {
            print!("{}", alhazen::scene::DEFAULT_SCENE_TOML);
            Ok(())
        }
        None => run_render(None, &cli.default, cli.verbose),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // A signal handler is removing the outputs and exits with its own
        // code; the error is what its cleanup broke.
        Err(_) if LIVE.is_stopped() => loop {
            std::thread::park();
        },
        Err(e) => {
            eprintln!("error: {e:#}");
            if let Some(hint) = hint(&e) {
                eprintln!("hint: {hint}");
            }
            ExitCode::from(exit_code(&e))
        }
    }
}
