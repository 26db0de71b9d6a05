//! WGSL sources and their specialisation into per-scene variants.
//!
//! The maths lives once, in `shaders/reflection.wgsl` (functions only, no
//! bindings), exported as [`REFLECTION_WGSL`] for engines that call
//! `reflection_point` from their own shaders. The crate's entry shader,
//! `shaders/kernel.wgsl`, is appended to it and specialised with a small
//! line preprocessor: `//#if FEATURE`, `//#if !FEATURE`, `//#else`,
//! `//#endif`.
//!
//! Generated variants were chosen over WGSL `override` constants because an
//! override leaves the disabled code (and its bindings) in the module: naga
//! and the driver may remove it, but nothing guarantees it. With the
//! preprocessor, a mask-only variant provably contains no solver, and a
//! variant declares only the buffers it uses.

use crate::error::{Error, Result};

/// The reflection maths as WGSL functions, with no bindings or entry points.
///
/// Prepend it to a shader and call
/// `reflection_point(s: vec3<f32>, light: vec4<f32>) -> Reflection` with
/// sphere-local `s` and a homogeneous light (`w = 1` point, `w = 0`
/// directional), or `receiver_status(s, light) -> u32` for the status only.
pub const REFLECTION_WGSL: &str = include_str!("../shaders/reflection.wgsl");

/// The crate's compute entry shader, before specialisation.
pub const KERNEL_WGSL: &str = include_str!("../shaders/kernel.wgsl");

/// Keeps the lines of `source` that the `//#if` directives select for
/// `features`. Directives nest; an unbalanced directive is an error.
pub fn preprocess(source: &str, features: &[&str]) -> Result<String> {
    let mut out = String::with_capacity(source.len());
    // One entry per open `//#if`: (this branch is active, parent was active).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    let active = |stack: &[(bool, bool)]| stack.last().is_none_or(|&(on, parent)| on && parent);
    for (number, line) in source.lines().enumerate() {
        let trimmed = line.trim();
        let err = |message: &str| Error::Shader {
            variant: features.join("+"),
            message: format!("line {}: {message}", number + 1),
        };
        if let Some(condition) = trimmed.strip_prefix("//#if ") {
            let condition = condition.trim();
            let value = match condition.strip_prefix('!') {
                Some(name) => !features.contains(&name.trim()),
                None => features.contains(&condition),
            };
            let parent = active(&stack);
            stack.push((value, parent));
        } else if trimmed == "//#else" {
            let top = stack
                .last_mut()
                .ok_or_else(|| err("//#else without //#if"))?;
            top.0 = !top.0;
        } else if trimmed == "//#endif" {
            stack.pop().ok_or_else(|| err("//#endif without //#if"))?;
        } else if active(&stack) {
            out.push_str(line);
            out.push('\n');
        }
    }
    if !stack.is_empty() {
        return Err(Error::Shader {
            variant: features.join("+"),
            message: "unterminated //#if".into(),
        });
    }
    Ok(out)
}

/// Parses and validates WGSL with naga, as wgpu would. Needs no GPU.
pub fn validate_wgsl(name: &str, source: &str) -> Result<naga::Module> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| Error::Shader {
        variant: name.into(),
        message: e.emit_to_string(source),
    })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| Error::Shader {
        variant: name.into(),
        message: e.emit_to_string(source),
    })?;
    Ok(module)
}
