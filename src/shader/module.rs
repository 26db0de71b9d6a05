//! The reflection maths as an importable shader module: the text of
//! `shaders/reflection.wgsl` (or its f64 version) under a
//! `#define_import_path` directive, for [naga_oil] (the composer of Bevy's
//! shaders), and with the `naga_oil` feature the module's descriptor.
//!
//! # The interface
//!
//! An engine imports the items of [`REFLECTION_INTERFACE`] (in f64,
//! [`REFLECTION_F64_INTERFACE`]: the same names with the suffix `_f64`):
//!
//! | item | what |
//! |---|---|
//! | `fn reflection_point(s: vec3<f32>, light: vec4<f32>) -> Reflection` | the unit normal at the reflection point for a sphere-local receiver `s` (unit sphere at the origin) and a homogeneous sphere-local light (`w = 1` point, `w = 0` directional, towards xyz) |
//! | `struct Reflection { normal: vec3<f32>, status: u32 }` | its result: N (NaN unless lit) and the status |
//! | `const STATUS_LIT`, `STATUS_SHADOWED`, `STATUS_INSIDE: u32` | 0, 1 and 2, the codes of [`Status`](crate::Status) |
//! | `fn prepare_light(light: vec4<f32>) -> PreparedLight` | what depends on the light alone, once for many receivers |
//! | `fn prepared_light(dir: vec3<f32>, u: vec3<f32>, terms: vec4<f32>) -> PreparedLight` | a light prepared on the host in f64, as the crate's kernel gets it: the three `vec4<f32>` of [`prepared_light_uniform`](crate::math::reference::prepared_light_uniform); more accurate than `prepare_light` in f32 for a light near the surface |
//! | `fn reflection_point_prepared(s: vec3<f32>, light: PreparedLight) -> Reflection` | `reflection_point` on a prepared light |
//! | `fn receiver_status(s, light) -> u32`, `receiver_status_prepared(s, prepared) -> u32` | the status alone, without the solve |
//! | `struct PreparedLight` | the prepared light (opaque: pass it on) |
//!
//! Every other name of the file (`two_sum`, `BodyTerms`, `solve_in_plane`,
//! …) is internal. naga_oil decorates every name of an imported module, so
//! none of them can clash with the importing shader's own names;
//! `tests/naga_oil.rs` checks this with a shader that defines some of them
//! itself.
//!
//! ```wgsl
//! #import alhazen::reflection::{reflection_point, STATUS_LIT}
//!
//! let r = reflection_point((receiver - centre) / radius, vec4((light - centre) / radius, 1.0));
//! if r.status == STATUS_LIT { let glint = centre + radius * r.normal; }
//! ```
//!
//! The two precisions are two modules, not shader defs: the f64 names carry
//! the suffix `_f64`, so both can be imported into one shader.
//!
//! [naga_oil]: https://docs.rs/naga_oil/0.23

use crate::shader::variant::Precision;

/// The import path of the f32 module, one copy for the const and the text.
macro_rules! f32_path {
    () => {
        "alhazen::reflection"
    };
}

/// The import path of the f64 module.
macro_rules! f64_path {
    () => {
        "alhazen::reflection_f64"
    };
}

/// The import path of [`REFLECTION_MODULE_WGSL`].
///
/// ```
/// assert_eq!(alhazen::shader::REFLECTION_IMPORT_PATH, "alhazen::reflection");
/// ```
pub const REFLECTION_IMPORT_PATH: &str = f32_path!();

/// The import path of [`REFLECTION_F64_MODULE_WGSL`].
pub const REFLECTION_F64_IMPORT_PATH: &str = f64_path!();

/// [`REFLECTION_WGSL`](crate::shader::REFLECTION_WGSL) as a composable
/// module: `#define_import_path alhazen::reflection`, then the file.
///
/// ```
/// use alhazen::shader::{REFLECTION_IMPORT_PATH, REFLECTION_MODULE_WGSL, REFLECTION_WGSL};
/// let first = REFLECTION_MODULE_WGSL.lines().next().unwrap();
/// assert_eq!(first, format!("#define_import_path {REFLECTION_IMPORT_PATH}"));
/// assert!(REFLECTION_MODULE_WGSL.ends_with(REFLECTION_WGSL));
/// ```
pub const REFLECTION_MODULE_WGSL: &str = concat!(
    "#define_import_path ",
    f32_path!(),
    "\n",
    include_str!("../../shaders/reflection.wgsl")
);

/// [`REFLECTION_F64_WGSL`](crate::shader::REFLECTION_F64_WGSL) as a
/// composable module: `#define_import_path alhazen::reflection_f64`, then
/// the file. Its names carry the suffix `_f64`; it needs
/// `wgpu::Features::SHADER_F64` (naga's `Capabilities::FLOAT64`).
pub const REFLECTION_F64_MODULE_WGSL: &str = concat!(
    "#define_import_path ",
    f64_path!(),
    "\n",
    include_str!("../../shaders/reflection_f64.wgsl")
);

/// The items of the f32 module that an engine imports (see the module
/// docs); the rest are internal.
///
/// ```
/// use alhazen::shader::{REFLECTION_INTERFACE, validate_wgsl, REFLECTION_WGSL};
/// let module = validate_wgsl("reflection", REFLECTION_WGSL)?;
/// assert!(module.functions.iter().any(|(_, f)| f.name.as_deref() == Some(REFLECTION_INTERFACE[0])));
/// # Ok::<(), alhazen::Error>(())
/// ```
pub const REFLECTION_INTERFACE: [&str; 11] = [
    "reflection_point",
    "reflection_point_prepared",
    "prepare_light",
    "prepared_light",
    "receiver_status",
    "receiver_status_prepared",
    "Reflection",
    "PreparedLight",
    "STATUS_LIT",
    "STATUS_SHADOWED",
    "STATUS_INSIDE",
];

/// [`REFLECTION_INTERFACE`] of the f64 module: the same names with the
/// suffix [`SUFFIX`](crate::shader::SUFFIX).
pub const REFLECTION_F64_INTERFACE: [&str; 11] = [
    "reflection_point_f64",
    "reflection_point_prepared_f64",
    "prepare_light_f64",
    "prepared_light_f64",
    "receiver_status_f64",
    "receiver_status_prepared_f64",
    "Reflection_f64",
    "PreparedLight_f64",
    "STATUS_LIT_f64",
    "STATUS_SHADOWED_f64",
    "STATUS_INSIDE_f64",
];

/// The module text and its import path for a precision.
///
/// ```
/// use alhazen::Precision;
/// let (text, path) = alhazen::shader::reflection_module_source(Precision::F64);
/// assert_eq!(path, "alhazen::reflection_f64");
/// assert!(text.contains("fn reflection_point_f64("));
/// ```
pub fn reflection_module_source(precision: Precision) -> (&'static str, &'static str) {
    match precision {
        Precision::F32 => (REFLECTION_MODULE_WGSL, REFLECTION_IMPORT_PATH),
        Precision::F64 => (REFLECTION_F64_MODULE_WGSL, REFLECTION_F64_IMPORT_PATH),
    }
}

/// The module of a precision as a naga_oil composable module, for
/// `Composer::add_composable_module` (naga_oil 0.23, on naga 30 as this
/// crate). Add it before a shader that imports it; the f64 module needs a
/// composer with `Capabilities::FLOAT64`.
///
/// ```
/// use alhazen::Precision;
/// use naga_oil::compose::{Composer, NagaModuleDescriptor};
/// let mut composer = Composer::default();
/// composer.add_composable_module(alhazen::shader::reflection_module(Precision::F32)).unwrap();
/// let shader = "#import alhazen::reflection::{reflection_point, STATUS_LIT}
/// @compute @workgroup_size(1) fn main() {
///     let r = reflection_point(vec3(2.0, 0.0, 2.0), vec4(0.0, 0.0, 3.0, 1.0));
///     if r.status != STATUS_LIT { return; }
/// }";
/// let module = composer
///     .make_naga_module(NagaModuleDescriptor { source: shader, ..Default::default() })
///     .unwrap();
/// assert!(module.entry_points.iter().any(|e| e.name == "main"));
/// ```
#[cfg(feature = "naga_oil")]
pub fn reflection_module(
    precision: Precision,
) -> naga_oil::compose::ComposableModuleDescriptor<'static> {
    let (source, _) = reflection_module_source(precision);
    naga_oil::compose::ComposableModuleDescriptor {
        source,
        file_path: match precision {
            Precision::F32 => "alhazen/shaders/reflection.wgsl",
            Precision::F64 => "alhazen/shaders/reflection_f64.wgsl",
        },
        language: naga_oil::compose::ShaderLanguage::Wgsl,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shader::{SUFFIX, validate_wgsl};

    /// The f64 interface is the f32 one with the suffix, and every item of
    /// both is defined by its file (a function, a struct or a constant).
    #[test]
    fn the_interfaces_name_items_of_their_files() {
        for (f32_name, f64_name) in REFLECTION_INTERFACE.iter().zip(REFLECTION_F64_INTERFACE) {
            assert_eq!(format!("{f32_name}{SUFFIX}"), f64_name);
        }
        for precision in [Precision::F32, Precision::F64] {
            let (text, path) = reflection_module_source(precision);
            let body = text
                .strip_prefix(&format!("#define_import_path {path}\n"))
                .expect("the directive first");
            let module = validate_wgsl(path, body).unwrap();
            let items = match precision {
                Precision::F32 => REFLECTION_INTERFACE,
                Precision::F64 => REFLECTION_F64_INTERFACE,
            };
            for item in items {
                let name = Some(item);
                let defined = module
                    .functions
                    .iter()
                    .any(|(_, f)| f.name.as_deref() == name)
                    || module.types.iter().any(|(_, t)| t.name.as_deref() == name)
                    || module
                        .constants
                        .iter()
                        .any(|(_, c)| c.name.as_deref() == name);
                assert!(defined, "{path}: `{item}` is not defined");
            }
        }
    }
}
