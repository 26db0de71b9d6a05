//! The kernel in the browser: `web/` served on 127.0.0.1 and run in headless
//! Chromium (WebGPU on SwiftShader, WGSL compiled by Tint rather than naga).
//!
//! * The committed `web/generated/` files are what the crate generates
//!   (`ALHAZEN_REGENERATE=1` rewrites them).
//! * `index.html?selftest` solves the self-test grid (the environment grid
//!   of `scenes/default.toml` at 128 × 64); its normals and statuses are
//!   compared with the CPU f64 reference at the same inputs, with the bar
//!   of the GPU tests: max angular error ≤ 1e-6 rad over the lit receivers,
//!   status mismatches only inside the boundary band.
//! * The same grid on wgpu (naga, lavapipe), for the figures beside it.
//! * Both also run `web/probe.wgsl` and print whether the compiler kept the
//!   kernel's exact-arithmetic helpers exact (a figure, not a bound: the
//!   kernel's accuracy does not rest on them).
//! * Without an adapter the page says so.
//! * A screenshot of the interactive view is not blank.
//!
//! Chromium is required: the browser tests fail with an install hint
//! without it and are skipped, saying so, only with
//! `ALHAZEN_SKIP_BROWSER_TESTS=1`.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use alhazen::eval::stress;
use alhazen::grid::{Band, Grid};
use alhazen::math::compare::Comparison;
use alhazen::scene::LitSetup;
use alhazen::scene::Scene;
use alhazen::solve::{BandLight, BandSolver, GpuBands, Wanted, reference_at_kernel_inputs};
use alhazen::web::{PROBE_INPUTS, SELFTEST_RESOLUTION, page_files, selftest_grid};
use alhazen::{LocalLight, Solver, Status};
use glam::DVec3;
use serde_json::Value;

const SKIP_ENV: &str = "ALHAZEN_SKIP_BROWSER_TESTS";

/// The bar of the issue and of the GPU tests: the robust kernel's bound.
const MAX_ANGULAR_ERROR: f64 = 1e-6;

/// A lit normal is a unit vector to a few f32 ulp.
const MAX_UNIT_DEFECT: f64 = 1e-6;

/// How long one Chromium run may take (it takes a few seconds here).
const CHROMIUM_TIMEOUT: Duration = Duration::from_secs(180);

/// One Chromium at a time: the machines this runs on have few cores.
static CHROMIUM: Mutex<()> = Mutex::new(());

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn page_scene() -> Scene {
    Scene::load(&root().join("web/scene.toml")).unwrap()
}

fn selftest_scene() -> Scene {
    Scene::load(&root().join("scenes/default.toml")).unwrap()
}

/// The committed `web/generated/` files are the crate's; with
/// `ALHAZEN_REGENERATE=1` the test rewrites them instead.
#[test]
fn web_files_are_generated_by_the_crate() {
    let regenerate = std::env::var("ALHAZEN_REGENERATE").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for file in page_files(&page_scene(), &selftest_scene()).unwrap() {
        let path = root().join("web").join(file.path);
        if regenerate {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, &file.contents).unwrap();
            eprintln!("rewrote {}", path.display());
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(file.contents.as_str()) {
            stale.push(file.path);
        }
    }
    assert!(
        stale.is_empty(),
        "web/{} stale: run `ALHAZEN_REGENERATE=1 cargo test --features web --test browser web_files`",
        stale.join(", web/")
    );
}

/// The Chromium binary, or `None` when browser tests are skipped. Panics
/// with an install hint when there is none.
fn chromium(test: &str) -> Option<PathBuf> {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED {test}: {SKIP_ENV}=1");
        return None;
    }
    let names = ["chromium", "chromium-browser", "google-chrome"];
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .flat_map(|dir| names.map(|n| dir.join(n)))
            .find(|p| p.is_file())
    });
    match found {
        Some(path) => Some(path),
        None => panic!(
            "the browser tests need Chromium ({} not found on PATH). Install it with \
             `apt-get install chromium` (Debian), or set {SKIP_ENV}=1 to skip them.",
            names.join(", ")
        ),
    }
}

/// `web/` on 127.0.0.1 at an ephemeral port, until dropped.
struct Server {
    server: std::sync::Arc<tiny_http::Server>,
    thread: Option<std::thread::JoinHandle<()>>,
    port: u16,
}

impl Server {
    fn start() -> Server {
        let server = std::sync::Arc::new(tiny_http::Server::http("127.0.0.1:0").unwrap());
        let port = server.server_addr().to_ip().unwrap().port();
        let serving = server.clone();
        let thread = std::thread::spawn(move || {
            // The page's `hold` request is answered when it asks for `done`
            // (see main.js): Chromium's virtual time stands still meanwhile.
            let mut held = Vec::new();
            let mut released = false;
            for request in serving.incoming_requests() {
                match request.url().split('?').next() {
                    Some("/hold") if !released => held.push(request),
                    Some("/hold") => {
                        let _ = request.respond(tiny_http::Response::empty(204));
                    }
                    Some("/sleep") => {
                        // For DRAG_SCRIPT: real time for the GPU to draw.
                        std::thread::sleep(Duration::from_secs(3));
                        let _ = request.respond(tiny_http::Response::empty(204));
                    }
                    Some("/done") => {
                        released = true;
                        for r in held.drain(..).chain([request]) {
                            let _ = r.respond(tiny_http::Response::empty(204));
                        }
                    }
                    _ => {
                        let response = static_file(request.url());
                        let _ = request.respond(response);
                    }
                }
            }
        });
        Server {
            server,
            thread: Some(thread),
            port,
        }
    }

    fn url(&self, page: &str) -> String {
        format!("http://127.0.0.1:{}/{page}", self.port)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A file of `web/` with its content type (ES modules need a JavaScript
/// one), or 404.
fn static_file(url: &str) -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    let path = url.split(['?', '#']).next().unwrap_or("/");
    let path = if path.ends_with('/') {
        format!("{path}index.html")
    } else {
        path.to_string()
    };
    if path == "/drag.html" {
        let page = std::fs::read_to_string(root().join("web/index.html")).unwrap();
        let page = page.replace("</body>", &format!("<script>{DRAG_SCRIPT}</script></body>"));
        let header = tiny_http::Header::from_bytes("Content-Type", "text/html").unwrap();
        return tiny_http::Response::from_data(page.into_bytes()).with_header(header);
    }
    let relative = Path::new(path.trim_start_matches('/'));
    let safe = relative
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    let body = safe
        .then(|| std::fs::read(root().join("web").join(relative)).ok())
        .flatten();
    let Some(body) = body else {
        return tiny_http::Response::from_data(b"not found".to_vec()).with_status_code(404);
    };
    let kind = match relative.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        _ => "text/plain; charset=utf-8",
    };
    let header = tiny_http::Header::from_bytes("Content-Type", kind).unwrap();
    tiny_http::Response::from_data(body).with_header(header)
}

/// The flags that give headless Chromium WebGPU on SwiftShader.
const WEBGPU_FLAGS: [&str; 4] = [
    "--enable-unsafe-webgpu",
    "--ignore-gpu-blocklist",
    "--enable-features=Vulkan",
    "--use-vulkan=native",
];

/// Serves `web/` and runs headless Chromium on `page` there with `extra`
/// flags (usually [`webgpu`]`(..)`); returns its standard output.
fn run_chromium(binary: &Path, extra: &[String], page: &str) -> String {
    let _one = CHROMIUM.lock().unwrap_or_else(|p| p.into_inner());
    let server = Server::start();
    let url = server.url(page);
    let url = url.as_str();
    let profile = common::temp_dir("chromium");
    let mut child = Command::new(binary)
        .args([
            "--headless=new",
            "--no-sandbox",
            "--no-first-run",
            "--virtual-time-budget=60000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("could not start {}: {e}", binary.display()));
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut out = String::new();
        let _ = stdout.read_to_string(&mut out);
        out
    });
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium exited with {status} on {url}");
            break;
        }
        if start.elapsed() > CHROMIUM_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium took more than {CHROMIUM_TIMEOUT:?} on {url}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    reader.join().unwrap()
}

/// The text of the element `<tag id="id">` in a dumped DOM, unescaped.
fn element_text(dom: &str, tag: &str, id: &str) -> Option<String> {
    let open = format!("<{tag} id=\"{id}\"");
    let start = dom.find(&open)?;
    let body = start + dom[start..].find('>')? + 1;
    let end = body + dom[body..].find(&format!("</{tag}>"))?;
    Some(
        dom[body..end]
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&nbsp;", " ")
            .replace("&amp;", "&"),
    )
}

/// What one solver gave on the self-test grid.
struct GridResult {
    adapter: String,
    normal: Vec<DVec3>,
    status: Vec<Status>,
}

/// What `web/probe.wgsl` found: for each exact-arithmetic helper whether
/// it came out exact, and whether a plain a·b − c·d was fused.
fn probe_findings(outputs: &[f32]) -> String {
    let x = PROBE_INPUTS.map(f64::from);
    let i = PROBE_INPUTS;
    let two_sum = f64::from(outputs[0]) == (x[0] + x[1]) - f64::from(i[0] + i[1]);
    let products = outputs[1] == (x[2] * x[3] - x[4] * x[5]) as f32;
    let norm = outputs[2] == (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] - 1.0) as f32;
    let plain = i[9] * i[10] - i[11] * i[12];
    let word = |exact: bool| if exact { "exact" } else { "NOT exact" };
    format!(
        "two_sum {} ({:e}), difference_of_products {} ({:e}), norm2_minus_one {} ({:e}), \
         plain a*b - c*d {} ({:e})",
        word(two_sum),
        outputs[0],
        word(products),
        outputs[1],
        word(norm),
        outputs[2],
        if outputs[3] == plain {
            "not fused"
        } else {
            "fused"
        },
        outputs[3]
    )
}

/// [`WEBGPU_FLAGS`] and then `more`.
fn webgpu(more: &[&str]) -> Vec<String> {
    WEBGPU_FLAGS
        .iter()
        .chain(more)
        .map(|s| s.to_string())
        .collect()
}

/// Parses the self-test's JSON, checking its shape.
fn parse_selftest(text: &str) -> GridResult {
    let v: Value = serde_json::from_str(text)
        .unwrap_or_else(|e| panic!("the self-test wrote no JSON ({e}): {text:.300}"));
    assert!(v.get("error").is_none(), "the page failed: {}", v["error"]);
    let [w, h] = SELFTEST_RESOLUTION;
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(w.into()), Some(h.into()))
    );
    let n = (w * h) as usize;
    let normal: Vec<f64> = v["normal"]
        .as_array()
        .expect("normal is a list")
        .iter()
        .map(|x| match x {
            Value::Null => f64::NAN,
            x => x.as_f64().expect("a normal component is a number or null"),
        })
        .collect();
    assert_eq!(normal.len(), 3 * n, "normal: one xyz per receiver");
    let status: Vec<Status> = v["status"]
        .as_array()
        .expect("status is a list")
        .iter()
        .map(|s| {
            let code = s.as_u64().expect("a status is an integer");
            Status::from_code(code as u32).unwrap_or_else(|| panic!("status {code} is not 0, 1, 2"))
        })
        .collect();
    assert_eq!(status.len(), n, "status: one per receiver");
    GridResult {
        adapter: v["adapter"].as_str().expect("adapter is a string").into(),
        normal: normal
            .chunks(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect(),
        status,
    }
}

/// The result against the CPU f64 reference at the same inputs, with the
/// bar and the output contracts asserted; returns (max error, lit,
/// mismatches).
fn check_against_reference(
    what: &str,
    result: &GridResult,
    band: &Band,
    lit: &LitSetup,
) -> (f64, usize, usize) {
    let light: LocalLight = lit.setup.local_light().unwrap();
    let reference: Vec<(DVec3, Status)> =
        reference_at_kernel_inputs(band, &light, alhazen::Precision::F32)
            .iter()
            .map(|r| (r.normal, r.status))
            .collect();
    let test: Vec<(DVec3, Status)> = result
        .normal
        .iter()
        .copied()
        .zip(result.status.iter().copied())
        .collect();
    for (i, &(n, s)) in test.iter().enumerate() {
        if s == Status::Lit {
            assert!(
                (n.length() - 1.0).abs() <= MAX_UNIT_DEFECT,
                "{what}: receiver {i} is lit with a normal of length {}",
                n.length()
            );
        } else {
            assert!(
                n.is_nan(),
                "{what}: receiver {i} is {s:?} with a normal {n}"
            );
        }
    }
    let cmp = Comparison::new(&test, &reference);
    let positions = band.positions();
    let rounded = light.rounded_to_f32();
    for (i, (t, r)) in test.iter().zip(&reference).enumerate() {
        if t.1 != r.1 {
            let s = positions[i].as_dvec3();
            let c = stress::condition(s, &rounded).unwrap();
            assert!(
                c.in_status_band,
                "{what}: receiver {i} at {s}: {:?}, reference {:?}, truth {:?}, outside the boundary band",
                t.1, r.1, c.truth.status
            );
        }
    }
    // How many lit normals equal the f32 twin's bit for bit (a figure, not
    // a bound: the twin differs from any GPU by fused multiply-adds and the
    // few ulp of `inverseSqrt`).
    let twin_equal = positions
        .iter()
        .zip(&test)
        .filter(|(p, t)| {
            let (n, status) = alhazen::math::reference::reflection_point_f32(**p, &light);
            t.1 == Status::Lit && status == Status::Lit && n.as_dvec3() == t.0
        })
        .count();
    eprintln!(
        "{what}: {twin_equal} of {} lit normals equal the f32 twin's bit for bit",
        cmp.error.count
    );
    assert!(
        cmp.error.max <= MAX_ANGULAR_ERROR,
        "{what}: max angular error {:e} rad > {MAX_ANGULAR_ERROR:e} (worst {:?})",
        cmp.error.max,
        cmp.worst.first()
    );
    (cmp.error.max, cmp.error.count, cmp.status_mismatches)
}

fn selftest_band() -> (Grid, Band, LitSetup) {
    let (grid, lit) = selftest_grid(&selftest_scene()).unwrap();
    let band = grid.band(0..grid.height);
    (grid, band, lit)
}

#[test]
fn selftest_in_chromium_matches_the_cpu_reference() {
    let Some(binary) = chromium("selftest_in_chromium_matches_the_cpu_reference") else {
        return;
    };
    let start = Instant::now();
    let dom = run_chromium(
        &binary,
        &webgpu(&["--dump-dom"]),
        "index.html?selftest&hold",
    );
    let elapsed = start.elapsed();
    let text = element_text(&dom, "pre", "selftest")
        .unwrap_or_else(|| panic!("no <pre id=\"selftest\"> in {dom:.500}"));
    let message = element_text(&dom, "div", "message").unwrap_or_default();
    assert!(
        !text.is_empty(),
        "the self-test wrote nothing; page message: {message}"
    );
    let result = parse_selftest(&text);
    let json: Value = serde_json::from_str(&text).unwrap();
    let probe: Vec<f32> = json["probe"]["outputs"]
        .as_array()
        .expect("the self-test ran the probe")
        .iter()
        .map(|v| v.as_f64().expect("a probe output is a number") as f32)
        .collect();
    assert_eq!(probe.len(), 4);
    eprintln!("Chromium probe: {}", probe_findings(&probe));
    let (_, band, lit) = selftest_band();
    let (max, lit_count, mismatches) = check_against_reference("chromium", &result, &band, &lit);
    eprintln!(
        "Chromium ({}) on the self-test grid: max angular error {max:e} rad over {lit_count} lit receivers, \
         {mismatches} status mismatches (all in the boundary band); chromium ran {elapsed:.1?}",
        result.adapter
    );
}

#[test]
fn selftest_grid_on_wgpu_matches_the_cpu_reference() {
    let Some(mut gpu) = common::gpu("selftest_grid_on_wgpu_matches_the_cpu_reference") else {
        return;
    };
    let (_, band, lit) = selftest_band();
    let light = BandLight {
        light: lit.setup.local_light().unwrap(),
        sphere: lit.setup.sphere,
        intensity: lit.intensity,
    };
    let wanted = Wanted {
        normal: true,
        ..Default::default()
    };
    eprintln!("wgpu probe: {}", probe_findings(&wgpu_probe(&gpu.context)));
    let mut bands = GpuBands::new(&mut gpu, Solver::Robust);
    let r = bands.solve_band(&band, &light, wanted).unwrap();
    let result = GridResult {
        adapter: bands.adapter().unwrap_or_default(),
        normal: r.normal,
        status: r.status,
    };
    let (max, lit_count, mismatches) = check_against_reference("wgpu", &result, &band, &lit);
    eprintln!(
        "wgpu ({}) on the self-test grid: max angular error {max:e} rad over {lit_count} lit receivers, \
         {mismatches} status mismatches (all in the boundary band)",
        result.adapter
    );
}

/// `web/probe.wgsl` on wgpu (naga, then the driver's compiler).
fn wgpu_probe(context: &alhazen::GpuContext) -> Vec<f32> {
    use wgpu::util::DeviceExt;
    let probe = std::fs::read_to_string(root().join("web/probe.wgsl")).unwrap();
    let device = &context.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe"),
        source: wgpu::ShaderSource::Wgsl(
            format!("{}\n{probe}", alhazen::shader::REFLECTION_WGSL).into(),
        ),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("probe"),
        layout: None,
        module: &module,
        entry_point: Some("probe"),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("probe in"),
        contents: bytemuck::cast_slice(&PROBE_INPUTS),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("probe out"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("probe"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }
    context.queue.submit([encoder.finish()]);
    alhazen::gpu::download_pod(&context.device, &context.queue, &output).unwrap()
}

#[test]
fn interactive_view_is_drawn() {
    let Some(binary) = chromium("interactive_view_is_drawn") else {
        return;
    };
    let dom = run_chromium(&binary, &webgpu(&["--dump-dom"]), "index.html?hold");
    let message = element_text(&dom, "div", "message");
    let adapter = element_text(&dom, "span", "adapter").unwrap_or_default();
    let timing = element_text(&dom, "span", "timing").unwrap_or_default();
    assert!(
        dom.contains("<div id=\"message\" hidden=\"\">"),
        "the page shows a message: {message:?}"
    );
    assert!(
        adapter.starts_with("adapter: "),
        "no adapter shown: {adapter:?}"
    );
    assert!(
        timing.contains(" ms"),
        "no time per frame shown: {timing:?}"
    );
    eprintln!("interactive page: {adapter}; {timing}");

    let dir = common::temp_dir("screenshot");
    let png = dir.path().join("page.png");
    run_chromium(
        &binary,
        &webgpu(&[
            &format!("--screenshot={}", png.display()),
            "--window-size=1100,600",
        ]),
        "index.html?hold",
    );
    let keep = std::env::var_os("ALHAZEN_SCREENSHOT");
    if let Some(to) = &keep {
        std::fs::copy(&png, to).unwrap();
    }
    check_screenshot(&image::open(&png).unwrap().to_rgb8());
}

/// Appended to the page as `drag.html`: once the first frame is shown, a
/// scripted drag on the highlight map from (100, 60) to (380, 90), then a
/// synchronous request to `/sleep`, which blocks the page for 3 s of real
/// time (Chromium's virtual time would not wait for the GPU).
const DRAG_SCRIPT: &str = "
function drag() {
  if (!document.getElementById('timing').textContent) { setTimeout(drag, 10); return; }
  const map = document.getElementById('map');
  const r = map.getBoundingClientRect();
  const at = (type, x, y) => map.dispatchEvent(new PointerEvent(type,
    { clientX: r.left + map.clientLeft + x, clientY: r.top + map.clientTop + y,
      pointerId: 1, bubbles: true }));
  document.getElementById('message').dataset.before = document.getElementById('light').textContent;
  at('pointerdown', 100, 60); at('pointermove', 380, 90); at('pointerup', 380, 90);
  requestAnimationFrame(() => requestAnimationFrame(() => {
    const x = new XMLHttpRequest(); x.open('GET', 'sleep', false); x.send();
  }));
}
drag();
";

/// Dragging on the map moves the light to that direction and redraws.
#[test]
fn dragging_on_the_map_moves_the_light() {
    let Some(binary) = chromium("dragging_on_the_map_moves_the_light") else {
        return;
    };
    let dom = run_chromium(&binary, &webgpu(&["--dump-dom"]), "drag.html?hold");
    let before = dom
        .split("data-before=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("the drag ran");
    let after = element_text(&dom, "span", "light").unwrap_or_default();
    // The map's (380, 90) of 512 × 256: longitude 87.2°, latitude 26.7°, at
    // the light's distance (4.39) from the centre.
    assert!(
        after.starts_with("light at (0.19, 3.91, 1.97)"),
        "light before the drag: {before:?}, after: {after:?}"
    );
    assert!(
        dom.contains("<div id=\"message\" hidden"),
        "the page shows a message"
    );
}

/// Without a GPU adapter the page says so, in the page and in the
/// self-test's JSON, instead of showing blank views.
#[test]
fn page_says_so_when_there_is_no_adapter() {
    let Some(binary) = chromium("page_says_so_when_there_is_no_adapter") else {
        return;
    };
    let flags = ["--disable-gpu".to_string(), "--dump-dom".to_string()];
    let dom = run_chromium(&binary, &flags, "index.html?selftest&hold");
    let message = element_text(&dom, "div", "message").unwrap_or_default();
    assert!(
        message.contains("no GPU adapter") && !dom.contains("<div id=\"message\" hidden"),
        "no message shown: {message:?}"
    );
    let json: Value =
        serde_json::from_str(&element_text(&dom, "pre", "selftest").unwrap()).unwrap();
    assert_eq!(json["error"].as_str(), Some(message.as_str()));
}

/// The screenshot shows both views drawn: many colours; the glint, the
/// only white on the page that is more than a line wide (the page's
/// background is not white, the lamp is warm, the map's cross has 1-pixel
/// white lines); the highlight map's bright inferno colours and its grey
/// where no light arrives.
fn check_screenshot(img: &image::RgbImage) {
    use std::collections::HashSet;
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    let count = |f: &dyn Fn([u8; 3]) -> bool| img.pixels().filter(|p| f(p.0)).count();
    let grey = count(&|c| c == [214, 214, 214]);
    let bright_inferno = count(&|[r, g, b]| r > 200 && g > 120 && b < 110);
    let white = |x: u32, y: u32| img.get_pixel(x, y).0 == [255, 255, 255];
    let glint: Vec<(u32, u32)> = (1..img.height() - 1)
        .flat_map(|y| (1..img.width() - 1).map(move |x| (x, y)))
        .filter(|&(x, y)| (0..9).all(|k| white(x + k % 3 - 1, y + k / 3 - 1)))
        .collect();
    eprintln!(
        "screenshot {}×{}: {} colours, glint (3 × 3 white) at {:?}, {grey} no-light grey and \
         {bright_inferno} bright inferno pixels",
        img.width(),
        img.height(),
        colours.len(),
        glint.first()
    );
    assert!(
        colours.len() > 1000,
        "the screenshot has {} colours: blank?",
        colours.len()
    );
    assert!(!glint.is_empty(), "no glint on the ball");
    assert!(grey > 2000, "the highlight map's no-light grey is missing");
    assert!(
        bright_inferno > 5000,
        "the highlight map shows no bright highlight"
    );
}
