//! The generated files of the browser page (`web/`): the WGSL the page runs
//! and what its JavaScript needs to drive it, all made by the crate so that
//! the page copies no maths, no binding number and no struct layout by hand.
//!
//! [`page_files`] gives every file of `web/generated/` with its contents:
//!
//! * `reflection.wgsl`: [`crate::shader::REFLECTION_WGSL`], which the page's
//!   own shaders prepend (the camera view calls `reflection_point` for the
//!   glint, as `examples/engine.rs` does; the light is prepared once per
//!   frame by `prepare_light`);
//! * `kernel_env.wgsl` and `kernel_plane.wgsl`: the kernel variants of the
//!   page ([`page_variants`]), exactly as [`Variant::wgsl`] assembles them;
//! * `page.js`: an ES module with each kernel's bindings (read from its naga
//!   module by [`crate::shader::reflect`]), its overrides, the
//!   member offsets of `struct Params` (from naga), the page scene's grids
//!   as [`KernelParams`] words and environment tables, the colour bars'
//!   scales, the inferno colormap and the colour of "no light" (those of
//!   `alhazen render`), and the self-test's inputs.
//!
//! The self-test ([`selftest_grid`]) is the environment grid of a scene (the
//! default scene in the tests) at [`SELFTEST_RESOLUTION`], with the light
//! prepared on the host in f64 exactly as [`crate::gpu::GpuSolver`] does, so
//! that the browser's results compare with the CPU reference at the same
//! inputs ([`crate::solve::reference_at_kernel_inputs`]).
//!
//! `tests/browser.rs` checks that the committed files are these (with
//! `ALHAZEN_REGENERATE=1` it rewrites them), serves `web/` and runs the
//! self-test in headless Chromium.
//!
//! ```
//! let page = alhazen::scene::Scene::default_scene().unwrap();
//! let files = alhazen::web::page_files(&page, &page).unwrap();
//! assert!(files.iter().any(|f| f.path == "generated/kernel_env.wgsl"));
//! ```

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::gpu::params::KernelParams;
use crate::grid::{Band, Grid};
use crate::math::optics::optics;
use crate::render::paint::NO_LIGHT;
use crate::render::scale::{Colormap, Scale, gradient_colour};
use crate::scene::{LitSetup, ReceiverSpec, Scene};
use crate::shader::bindings::{Role, reflect};
use crate::shader::sources::REFLECTION_WGSL;
use crate::shader::validate::validate_wgsl;
use crate::shader::variant::{Output, Precision, ReceiverKind, Variant};
use crate::solve::reference_at_kernel_inputs;

/// The self-test's grid: `[width, height]`.
pub const SELFTEST_RESOLUTION: [u32; 2] = [128, 64];

/// u = 2⁻²³, one unit in the last place of 1 in f32.
const U: f32 = 1.0 / 8_388_608.0;

/// Inputs of the self-test's probe of the exact-arithmetic helpers
/// (`web/probe.wgsl`), chosen so that plain f32 arithmetic gets each one
/// wrong: `two_sum(1, 2⁻³⁰)` (error term 2⁻³⁰);
/// `difference_of_products` of (1 + 3u)(1 + 5u) − (1 + 7u)(1 + u), exactly
/// 2⁻⁴³; `norm2_minus_one(1 + 2⁻¹², 0, 0)`, exactly 2⁻¹¹ + 2⁻²⁴; and the
/// same difference of products written plainly, which is 0 unless the
/// compiler fuses a multiply-add.
pub const PROBE_INPUTS: [f32; 13] = [
    1.0,
    1.0 / 1_073_741_824.0,
    1.0 + 3.0 * U,
    1.0 + 5.0 * U,
    1.0 + 7.0 * U,
    1.0 + U,
    1.0 + 1.0 / 4096.0,
    0.0,
    0.0,
    1.0 + 3.0 * U,
    1.0 + 5.0 * U,
    1.0 + 7.0 * U,
    1.0 + U,
];

/// One generated file of the page.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WebFile {
    /// Path relative to `web/`.
    pub path: &'static str,
    /// The file's text.
    pub contents: String,
}

/// The page's two kernels: the environment map (normal, mask and
/// irradiance: the self-test reads the first two, the highlight map the
/// last) and the floor (irradiance), both for a point light.
pub fn page_variants() -> Result<[(&'static str, Variant); 2]> {
    Ok([
        (
            "env",
            Variant::new(
                ReceiverKind::EnvGrid,
                &[Output::Normal, Output::Mask, Output::Irradiance],
            )?,
        ),
        (
            "plane",
            Variant::new(ReceiverKind::PlaneGrid, &[Output::Irradiance])?,
        ),
    ])
}

/// The self-test's grid and light: the first environment receiver set of
/// `scene` at [`SELFTEST_RESOLUTION`], lit by its first light.
pub fn selftest_grid(scene: &Scene) -> Result<(Grid, LitSetup)> {
    let (_, lit) = scene_grids(scene)?;
    let spec = scene.receivers.iter().find_map(|r| match r {
        ReceiverSpec::Environment(e) => Some(e),
        _ => None,
    });
    let mut spec = spec
        .ok_or_else(|| scene.err("receivers", "no environment grid"))?
        .clone();
    spec.resolution = SELFTEST_RESOLUTION;
    Ok((spec.grid(&scene.sphere), lit))
}

/// Every grid of `scene`, in order, and its first light.
fn scene_grids(scene: &Scene) -> Result<(Vec<Grid>, LitSetup)> {
    let lit = *scene
        .setups()?
        .first()
        .ok_or_else(|| scene.err("lights", "no light"))?;
    let grids = scene
        .receivers
        .iter()
        .filter_map(|r| r.grid(&scene.sphere))
        .collect();
    Ok((grids, lit))
}

/// Every file of `web/generated/`: the page's scene is `page` (its first
/// environment and first plane grid, its first light, which must be a
/// point light) and the self-test's is `selftest`.
pub fn page_files(page: &Scene, selftest: &Scene) -> Result<Vec<WebFile>> {
    let variants = page_variants()?;
    let mut files = vec![WebFile {
        path: "generated/reflection.wgsl",
        contents: REFLECTION_WGSL.to_string(),
    }];
    let mut kernels = serde_json::Map::new();
    let mut layout = Value::Null;
    for (name, variant) in &variants {
        let source = variant.wgsl()?;
        let module = validate_wgsl(&variant.name(), &source)?;
        layout = params_layout(&variant.name(), &module)?;
        let file = match variant.receivers {
            ReceiverKind::EnvGrid => "generated/kernel_env.wgsl",
            _ => "generated/kernel_plane.wgsl",
        };
        kernels.insert((*name).into(), kernel_json(file, variant, &module)?);
        files.push(WebFile {
            path: file,
            contents: source,
        });
    }
    let module = [
        "// Generated by alhazen::web::page_files: do not edit. Regenerate with",
        "// `ALHAZEN_REGENERATE=1 cargo test --features web --test browser web_files`.",
        &format!("export const kernels = {};", Value::Object(kernels)),
        &format!("export const paramsLayout = {layout};"),
        &format!("export const scene = {};", page_json(page)?),
        &format!("export const selftest = {};", selftest_json(selftest)?),
        &format!("export const inferno = {};", inferno_json()),
        &format!(
            "export const probeInputs = {};",
            json!(PROBE_INPUTS.map(f64::from))
        ),
        &format!("export const noLight = {};", json!(NO_LIGHT)),
        "",
    ];
    files.push(WebFile {
        path: "generated/page.js",
        contents: module.join("\n"),
    });
    Ok(files)
}

fn kernel_json(file: &str, variant: &Variant, module: &naga::Module) -> Result<Value> {
    let bindings: Vec<Value> = reflect(&variant.name(), module)?
        .iter()
        .map(|b| {
            let role = match b.role {
                Role::Params => "params".to_string(),
                Role::Input => "input".to_string(),
                Role::Output(o) => o.name().to_string(),
            };
            json!({"name": b.name, "binding": b.binding, "role": role,
                   "size": b.size, "writable": b.writable})
        })
        .collect();
    let overrides: serde_json::Map<String, Value> = variant
        .overrides()
        .into_iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    Ok(json!({
        "wgsl": file.trim_start_matches("generated/"),
        "variant": variant.name(),
        "bindings": bindings,
        "overrides": overrides,
        "workgroupSize": crate::gpu::kernel::WORKGROUP_SIZE,
    }))
}

/// The members of `struct Params` as naga lays them out: name, byte
/// offset, scalar type (`f32` or `u32`) and component count.
fn params_layout(variant: &str, module: &naga::Module) -> Result<Value> {
    let err = |message: &str| Error::Shader {
        variant: variant.into(),
        message: message.into(),
    };
    let global = module
        .global_variables
        .iter()
        .find(|(_, g)| g.name.as_deref() == Some("params"))
        .ok_or_else(|| err("no `params` global"))?
        .1;
    let naga::TypeInner::Struct { members, span } = &module.types[global.ty].inner else {
        return Err(err("`params` is not a struct"));
    };
    let mut fields = Vec::new();
    for m in members {
        let (scalar, count) = match &module.types[m.ty].inner {
            naga::TypeInner::Scalar(s) => (*s, 1),
            naga::TypeInner::Vector { size, scalar } => (*scalar, *size as u32),
            _ => return Err(err("a `Params` member is neither a scalar nor a vector")),
        };
        let kind = match (scalar.kind, scalar.width) {
            (naga::ScalarKind::Float, 4) => "f32",
            (naga::ScalarKind::Uint, 4) => "u32",
            _ => return Err(err("a `Params` member is neither f32 nor u32")),
        };
        fields.push(json!({"name": m.name, "offset": m.offset, "type": kind, "count": count}));
    }
    if u64::from(*span) != KernelParams::uniform_size(Precision::F32) {
        return Err(err("`Params` and its host twin differ in size"));
    }
    Ok(json!({"size": span, "fields": fields}))
}

/// [`KernelParams`] as the 32-bit words the page uploads as they are: the
/// page needs no field list of its own (only the light's offsets, from
/// `paramsLayout`).
fn params_words(p: &KernelParams) -> Vec<u32> {
    bytemuck::pod_collect_to_vec(p.uniform(Precision::F32).as_bytes())
}

/// One grid as the page dispatches it: size, parameters (light prepared on
/// the host) and environment table.
fn band_json(grid: &Grid, lit: &LitSetup) -> Result<(Band, Value)> {
    let band = grid.band(0..grid.height);
    let mut params = band.params(&lit.setup.local_light()?, &lit.setup.sphere, lit.intensity);
    params.count = grid.width * grid.height;
    let table: Vec<[f64; 2]> = band
        .table
        .iter()
        .map(|c| [f64::from(c[0]), f64::from(c[1])])
        .collect();
    let value = json!({"width": grid.width, "height": grid.height,
                       "params": params_words(&params), "table": table});
    Ok((band, value))
}

fn selftest_json(scene: &Scene) -> Result<Value> {
    let (grid, lit) = selftest_grid(scene)?;
    Ok(band_json(&grid, &lit)?.1)
}

/// The page's scene: the sphere, the light, the environment map and the
/// floor, each grid with the log scale of its colour bar at the starting
/// light (from the CPU reference, as `alhazen render`'s preview).
fn page_json(scene: &Scene) -> Result<Value> {
    let (grids, lit) = scene_grids(scene)?;
    let crate::problem::Light::Point(position) = lit.setup.light else {
        return Err(scene.err("lights[0]", "the page needs a point light"));
    };
    let find = |kind: ReceiverKind| {
        grids
            .iter()
            .find(|g| g.kind == kind)
            .ok_or_else(|| scene.err("receivers", format!("the page needs a {kind:?}")))
    };
    let mut out = json!({
        "sphere": [scene.sphere.centre.x, scene.sphere.centre.y, scene.sphere.centre.z,
                   scene.sphere.radius],
        "light": {"position": position.to_array(), "intensity": lit.intensity},
    });
    let plane = scene.receivers.iter().find_map(|r| match r {
        ReceiverSpec::Plane(p) => Some(p),
        _ => None,
    });
    for (key, kind) in [
        ("env", ReceiverKind::EnvGrid),
        ("floor", ReceiverKind::PlaneGrid),
    ] {
        let grid = find(kind)?;
        let plane = plane.filter(|_| kind == ReceiverKind::PlaneGrid);
        let (band, mut value) = band_json(grid, &lit)?;
        let (lo, hi) = irradiance_scale(&band, &lit)?;
        value["scale"] = json!({"lo": lo, "hi": hi});
        if let Some(plane) = plane {
            // The floor's world corner and edges, for the camera shader's
            // lookup of a floor point's cell (row 0 along corner + edge_v).
            value["world"] = json!({"corner": plane.corner.to_array(),
                "edge_u": plane.edge_u.to_array(), "edge_v": plane.edge_v.to_array()});
        }
        out[key] = value;
    }
    Ok(out)
}

/// The colour bar of a grid's irradiance map: [`Scale::log_from_samples`]
/// of the CPU reference's irradiance at its receivers.
fn irradiance_scale(band: &Band, lit: &LitSetup) -> Result<(f64, f64)> {
    let light = lit.setup.local_light()?;
    let positions = band.positions();
    let samples: Vec<f64> = reference_at_kernel_inputs(band, &light, Precision::F32)
        .iter()
        .zip(&positions)
        .map(|(r, s)| optics(s.as_dvec3(), &light, r, &lit.setup.sphere, lit.intensity).irradiance)
        .collect();
    match Scale::log_from_samples(&samples) {
        Scale::Log { lo, hi } | Scale::Linear { lo, hi } => Ok((lo, hi)),
    }
}

/// 256 entries of `colorous::INFERNO`, as `alhazen render` paints irradiance.
fn inferno_json() -> Value {
    let entries: Vec<[u8; 3]> = (0..256)
        .map(|i| gradient_colour(Colormap::Inferno, i as f64 / 255.0))
        .collect();
    json!(entries)
}
