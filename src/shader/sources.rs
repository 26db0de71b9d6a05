//! The WGSL files of `shaders/`, as text.

/// The reflection maths as WGSL functions, with no bindings or entry points.
///
/// Prepend it to a shader and call
/// `reflection_point(s: vec3<f32>, light: vec4<f32>) -> Reflection` with
/// sphere-local `s` and a homogeneous light (`w = 1` point, `w = 0`
/// directional), or `receiver_status(s, light) -> u32` for the status only.
///
/// ```
/// let module = alhazen::shader::validate_wgsl("reflection", alhazen::shader::REFLECTION_WGSL).unwrap();
/// assert!(module.functions.iter().any(|(_, f)| f.name.as_deref() == Some("reflection_point")));
/// ```
pub const REFLECTION_WGSL: &str = include_str!("../../shaders/reflection.wgsl");

/// The f64 version of [`REFLECTION_WGSL`]: every name with the suffix
/// `_f64` (`reflection_point_f64(s: vec3<f64>, light: vec4<f64>)`). Needs
/// `Features::SHADER_F64`. Generated from it by [`crate::shader::generate_f64`] and
/// committed as `shaders/reflection_f64.wgsl`.
pub const REFLECTION_F64_WGSL: &str = include_str!("../../shaders/reflection_f64.wgsl");

/// The f64 regions that [`crate::shader::generate_f64`] puts into the f64 file.
pub const REFLECTION_F64_REGIONS_WGSL: &str =
    include_str!("../../shaders/reflection_f64_regions.wgsl");

/// The crate's compute entry shader, before specialisation.
pub const KERNEL_WGSL: &str = include_str!("../../shaders/kernel.wgsl");

/// Alternative root finders for the report.
pub const VARIANTS_WGSL: &str = include_str!("../../shaders/variants.wgsl");
