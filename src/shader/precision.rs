//! The f64 WGSL, generated from the f32 file by a declared table.
//!
//! `shaders/reflection_f64.wgsl` is committed, so that engines can use it as
//! it is, and `tests/shaders.rs` checks that [`generate_f64`] still gives it
//! byte for byte (`ALHAZEN_REGENERATE=1 cargo test --test shaders` rewrites
//! it). The table:
//!
//! * the scalar type `f32` becomes `f64`, and every name that
//!   `reflection.wgsl` defines (fn, struct, const) gets the suffix `_f64`,
//!   so that both files can live in one module;
//! * each region of [`REGIONS`] (between `// #region NAME` and
//!   `// #endregion NAME`) is replaced by the region of the same name in
//!   `shaders/reflection_f64_regions.wgsl`, written for f64 by hand: the
//!   per-precision constants, and the exact-arithmetic helpers, which f64
//!   writes with `fma` as the CPU twin does (the f64 kernel takes f64
//!   receivers, so plain products are not exact), since WGSL has no bit
//!   casts of f64 for the 12-bit splits.
//!
//! Nothing is patched by value. A region missing on either side, or an f64
//! region that does not define (with the suffix) every name of its f32
//! region that the rest of the file uses, is an error naming it.

use crate::error::{Error, Result};
use crate::shader::sources::{REFLECTION_F64_REGIONS_WGSL, REFLECTION_WGSL};

/// The regions of `reflection.wgsl` that the f64 file writes by hand.
pub const REGIONS: [&str; 2] = ["precision", "exact-arithmetic"];

/// The suffix of every name of the f64 file.
pub const SUFFIX: &str = "_f64";

fn err(message: String) -> Error {
    Error::Shader {
        variant: "reflection_f64.wgsl".into(),
        message,
    }
}

/// The text between `// #region NAME` and `// #endregion NAME`, with the
/// byte range of the whole region, markers included.
fn region<'a>(
    file: &str,
    source: &'a str,
    name: &str,
) -> Result<(&'a str, std::ops::Range<usize>)> {
    let start_marker = format!("// #region {name}\n");
    let end_marker = format!("// #endregion {name}\n");
    let start = source
        .find(&start_marker)
        .ok_or_else(|| err(format!("{file} has no `// #region {name}`")))?;
    let body = start + start_marker.len();
    let end = source[body..]
        .find(&end_marker)
        .map(|e| body + e)
        .ok_or_else(|| err(format!("{file} has no `// #endregion {name}`")))?;
    Ok((&source[body..end], start..end + end_marker.len()))
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Names defined at the start of a line by `fn`, `struct` or `const`.
fn defined_names(source: &str) -> Vec<String> {
    let mut names = Vec::new();
    for line in source.lines() {
        for keyword in ["fn ", "struct ", "const "] {
            if let Some(tail) = line.trim_start().strip_prefix(keyword) {
                let name: String = tail.chars().take_while(|&c| is_ident_char(c)).collect();
                if !name.is_empty() {
                    names.push(name);
                }
            }
        }
    }
    names
}

/// Whole-word identifiers of `source`, mapped by `rename` where it says so.
fn rename_words(source: &str, rename: &dyn Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(source.len() + source.len() / 8);
    let mut word = String::new();
    for c in source.chars().chain(std::iter::once('\0')) {
        if is_ident_char(c) {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            out.push_str(&rename(&word).unwrap_or_else(|| word.clone()));
            word.clear();
        }
        if c != '\0' {
            out.push(c);
        }
    }
    out
}

/// The text with every `//` comment removed.
fn strip_comments(source: &str) -> String {
    source
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

fn uses_word(source: &str, name: &str) -> bool {
    source.match_indices(name).any(|(i, _)| {
        let before = source[..i].chars().next_back();
        let after = source[i + name.len()..].chars().next();
        !before.is_some_and(is_ident_char) && !after.is_some_and(is_ident_char)
    })
}

/// Header of the generated file.
const HEADER: &str = "\
// GENERATED from reflection.wgsl and reflection_f64_regions.wgsl by
// src/shader/precision.rs: do not edit. `cargo test --test shaders` checks
// that it is current; `ALHAZEN_REGENERATE=1 cargo test --test shaders`
// rewrites it.
//
// The f64 version of reflection.wgsl (see its header for the method): every
// name has the suffix _f64, so that it can be prepended to a shader next to
// the f32 file or on its own. Call reflection_point_f64(s, light) with
// sphere-local vec3<f64> s and a homogeneous vec4<f64> light.
// f64 in WGSL is a naga extension (WebGPU has none): it needs wgpu's
// Features::SHADER_F64.

";

/// The f64 file, generated from `reflection.wgsl` and the f64 regions.
pub fn generate_f64() -> Result<String> {
    generate_f64_from(REFLECTION_WGSL, REFLECTION_F64_REGIONS_WGSL)
}

/// [`generate_f64`] from given texts (tests feed it broken ones).
pub fn generate_f64_from(f32_source: &str, f64_regions: &str) -> Result<String> {
    let defined = defined_names(f32_source);
    let rename = |w: &str| {
        if w == "f32" {
            Some("f64".to_string())
        } else if defined.iter().any(|d| d == w) {
            Some(format!("{w}{SUFFIX}"))
        } else {
            None
        }
    };
    // Cut the regions out (in file order), checking each f64 region first.
    let mut cuts = Vec::new();
    for name in REGIONS {
        let (f32_body, range) = region("reflection.wgsl", f32_source, name)?;
        let (f64_body, _) = region("reflection_f64_regions.wgsl", f64_regions, name)?;
        let mut rest = f32_source.to_string();
        rest.replace_range(range.clone(), "");
        let rest = strip_comments(&rest);
        let f64_defined = defined_names(f64_body);
        for needed in defined_names(f32_body) {
            if uses_word(&rest, &needed) && !f64_defined.contains(&format!("{needed}{SUFFIX}")) {
                return Err(err(format!(
                    "region `{name}`: the f64 regions do not define `{needed}{SUFFIX}`, \
                     which the rest of reflection.wgsl uses as `{needed}`"
                )));
            }
        }
        cuts.push((range, name, f64_body));
    }
    cuts.sort_by_key(|(range, _, _)| range.start);
    // An f32 constant outside the regions would keep its f32 value in the
    // f64 file: such constants belong in the `precision` region.
    let mut outside = f32_source.to_string();
    for (range, _, _) in cuts.iter().rev() {
        outside.replace_range(range.clone(), "");
    }
    if let Some(line) = strip_comments(&outside)
        .lines()
        .find(|l| l.trim_start().starts_with("const ") && l.contains(": f32"))
    {
        return Err(err(format!(
            "`{}` is an f32 constant outside the `precision` region: the f64 file would \
             keep its f32 value",
            line.trim()
        )));
    }
    let mut out = String::from(HEADER);
    // The f32 file's own header describes the method; the f64 file has its own.
    let mut at = f32_source
        .lines()
        .take_while(|l| l.starts_with("//"))
        .map(|l| l.len() + 1)
        .sum::<usize>();
    for (range, name, f64_body) in cuts {
        out.push_str(&rename_words(&f32_source[at..range.start], &rename));
        out.push_str(&format!("// #region {name} (f64, written by hand)\n"));
        out.push_str(f64_body);
        out.push_str(&format!("// #endregion {name}\n"));
        at = range.end;
    }
    out.push_str(&rename_words(&f32_source[at..], &rename));
    Ok(out)
}
