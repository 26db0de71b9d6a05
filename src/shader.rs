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

/// Alternative root finders for the report (`shaders/variants.wgsl`).
pub const VARIANTS_WGSL: &str = include_str!("../shaders/variants.wgsl");

const REGION_START: &str = "// #region exact-arithmetic";
const REGION_END: &str = "// #endregion exact-arithmetic";

/// The exact-arithmetic region of the f64 kernel: f64 has ample precision
/// for plain products here, and WGSL has no bit casts of f64.
const F64_EXACT_REGION: &str = "\
fn nan_f32_f64() -> f64 {
    return f64(bitcast<f32>(0x7fc00000u));
}

fn cross_accurate_f64(a: vec3<f64>, b: vec3<f64>) -> vec3<f64> {
    return cross(a, b);
}

fn norm2_minus_one_f64(v: vec3<f64>) -> f64 {
    return dot(v, v) - 1.0;
}

// f64 squares cannot overflow for f32 inputs: no scaling needed.
fn pow2_scale_f64(v: vec3<f64>) -> vec2<f64> {
    return vec2<f64>(1.0, 1.0);
}
";

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Replaces whole-word identifiers of `source` found in `rename`.
fn rename_words(source: &str, rename: &dyn Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(source.len() + source.len() / 8);
    let mut word = String::new();
    for c in source.chars().chain(std::iter::once('\0')) {
        if is_ident_char(c) {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            match rename(&word) {
                Some(new) => out.push_str(&new),
                None => out.push_str(&word),
            }
            word.clear();
        }
        if c != '\0' {
            out.push(c);
        }
    }
    out
}

/// The f64 twin of `reflection.wgsl`, generated from it: every function,
/// struct and constant gets the suffix `_f64` and every `f32` becomes `f64`,
/// so both copies can live in one module; the exact-arithmetic region is
/// replaced by plain f64 arithmetic. Needs `Features::SHADER_F64`.
pub fn reflection_wgsl_f64() -> Result<String> {
    let err = |message: &str| Error::Shader {
        variant: "f64".into(),
        message: message.into(),
    };
    let start = REFLECTION_WGSL
        .find(REGION_START)
        .ok_or_else(|| err("no exact-arithmetic region"))?;
    let end = REFLECTION_WGSL
        .find(REGION_END)
        .ok_or_else(|| err("no end of the exact-arithmetic region"))?;
    let rest = format!(
        "{}{}",
        &REFLECTION_WGSL[..start],
        &REFLECTION_WGSL[end + REGION_END.len()..]
    );
    let mut defined: Vec<String> = Vec::new();
    for line in REFLECTION_WGSL.lines() {
        let line = line.trim_start();
        for keyword in ["fn ", "struct ", "const "] {
            if let Some(tail) = line.strip_prefix(keyword) {
                let name: String = tail.chars().take_while(|&c| is_ident_char(c)).collect();
                if !name.is_empty() {
                    defined.push(name);
                }
            }
        }
    }
    let renamed = rename_words(&rest, &|w| {
        if w == "f32" {
            Some("f64".into())
        } else if defined.iter().any(|d| d == w) {
            Some(format!("{w}_f64"))
        } else {
            None
        }
    });
    let renamed = renamed.replace(
        "NEWTON_TOLERANCE_f64: f64 = 1.2e-7",
        "NEWTON_TOLERANCE_f64: f64 = 4.4e-16",
    );
    Ok(format!("{F64_EXACT_REGION}\n{renamed}"))
}
