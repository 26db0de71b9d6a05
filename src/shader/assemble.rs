//! Assembling a kernel variant's WGSL from the shader files.
//!
//! `kernel.wgsl` and `variants.wgsl` have `//#if FEATURE` blocks (with
//! `//#if !FEATURE`, `//#else` and `//#endif`, nested). Every name after
//! `//#if` must be one of [`Feature`]: an unknown name, as an unbalanced
//! directive, is an error rather than a block silently dropped. Nothing else
//! is spliced into the text: constants that vary between pipelines of one
//! text are WGSL `override`s (`Variant::overrides` in
//! [`crate::shader::variant`]).
//!
//! Generated variants rather than overrides for the rest: an override leaves
//! the disabled code and its bindings in the module, where only the driver
//! might remove them; with generation a mask-only pipeline provably has no
//! solver (`tests/shaders.rs` checks the compacted naga IR), and a variant
//! declares only the buffers it uses.

use std::collections::BTreeSet;

use crate::error::{Error, Result};

/// A name that a `//#if` directive may test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Feature {
    /// Receivers from a storage buffer.
    ReceiversPoints,
    /// A plane grid generated in the shader.
    ReceiversPlane,
    /// An environment grid generated in the shader.
    ReceiversEnv,
    /// The `out_normal` buffer.
    OutNormal,
    /// The `out_mask` buffer.
    OutMask,
    /// The `out_point` buffer.
    OutPoint,
    /// The `out_path_length` buffer.
    OutPathLength,
    /// The `out_incidence` buffer.
    OutIncidence,
    /// The `out_irradiance` buffer.
    OutIrradiance,
    /// Some output needs N.
    NeedsSolve,
    /// Some output is a world quantity derived from N.
    NeedsWorld,
    /// The default root finder.
    SolverRobust,
    /// A fixed number of Newton steps.
    SolverFixed,
    /// Eberly's quartic in closed form.
    SolverClosedForm,
    /// The robust method in f64.
    SolverF64,
    /// No solve: the timing floor.
    StoreOnly,
    /// f64 end to end: f64 receivers, light, grid and outputs.
    PrecisionF64,
    /// Grid maps into storage textures rather than buffers.
    Textures,
    /// The float textures are `rgba16float` (else `rgba32float`).
    TexturesHalf,
    /// Normals packed into one `u32` (octahedral, 2 × 16-bit snorm).
    PackedNormal,
}

impl Feature {
    /// Every feature.
    pub const ALL: [Feature; 20] = [
        Feature::ReceiversPoints,
        Feature::ReceiversPlane,
        Feature::ReceiversEnv,
        Feature::OutNormal,
        Feature::OutMask,
        Feature::OutPoint,
        Feature::OutPathLength,
        Feature::OutIncidence,
        Feature::OutIrradiance,
        Feature::NeedsSolve,
        Feature::NeedsWorld,
        Feature::SolverRobust,
        Feature::SolverFixed,
        Feature::SolverClosedForm,
        Feature::SolverF64,
        Feature::StoreOnly,
        Feature::PrecisionF64,
        Feature::Textures,
        Feature::TexturesHalf,
        Feature::PackedNormal,
    ];

    /// The name used in `//#if` lines.
    pub fn name(self) -> &'static str {
        match self {
            Feature::ReceiversPoints => "receivers_points",
            Feature::ReceiversPlane => "receivers_plane",
            Feature::ReceiversEnv => "receivers_env",
            Feature::OutNormal => "out_normal",
            Feature::OutMask => "out_mask",
            Feature::OutPoint => "out_point",
            Feature::OutPathLength => "out_path_length",
            Feature::OutIncidence => "out_incidence",
            Feature::OutIrradiance => "out_irradiance",
            Feature::NeedsSolve => "needs_solve",
            Feature::NeedsWorld => "needs_world",
            Feature::SolverRobust => "solver_robust",
            Feature::SolverFixed => "solver_fixed",
            Feature::SolverClosedForm => "solver_closed_form",
            Feature::SolverF64 => "solver_f64",
            Feature::StoreOnly => "store_only",
            Feature::PrecisionF64 => "precision_f64",
            Feature::Textures => "textures",
            Feature::TexturesHalf => "textures_rgba16float",
            Feature::PackedNormal => "packed_normal",
        }
    }

    /// The feature of a `//#if` name.
    pub fn from_name(name: &str) -> Option<Feature> {
        Feature::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// The features a variant's text is assembled with.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Features(BTreeSet<Feature>);

impl Features {
    /// Adds a feature.
    pub fn insert(&mut self, feature: Feature) {
        self.0.insert(feature);
    }

    /// True when the feature is on.
    pub fn contains(&self, feature: Feature) -> bool {
        self.0.contains(&feature)
    }

    /// The names, joined with `+`, for messages.
    pub fn label(&self) -> String {
        let names: Vec<&str> = self.0.iter().map(|f| f.name()).collect();
        names.join("+")
    }
}

impl FromIterator<Feature> for Features {
    fn from_iter<I: IntoIterator<Item = Feature>>(iter: I) -> Features {
        Features(iter.into_iter().collect())
    }
}

/// Keeps the lines of `source` that the `//#if` directives select for
/// `features`. Directives nest; an unbalanced directive or an unknown
/// feature name is an error naming the line.
///
/// ```
/// use alhazen::shader::{Feature, preprocess};
/// let src = "a\n//#if out_mask\nb\n//#else\nc\n//#endif\n";
/// let on = [Feature::OutMask].into_iter().collect();
/// assert_eq!(preprocess("t", src, &on).unwrap(), "a\nb\n");
/// assert!(preprocess("t", "//#if out_masks\n//#endif\n", &on).is_err());
/// ```
pub fn preprocess(file: &str, source: &str, features: &Features) -> Result<String> {
    let mut out = String::with_capacity(source.len());
    // One entry per open `//#if`: (this branch is active, parent was active).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    let active = |stack: &[(bool, bool)]| stack.last().is_none_or(|&(on, parent)| on && parent);
    for (number, line) in source.lines().enumerate() {
        let trimmed = line.trim();
        let err = |message: String| Error::Shader {
            variant: features.label(),
            message: format!("{file} line {}: {message}", number + 1),
        };
        if let Some(condition) = trimmed.strip_prefix("//#if ") {
            let condition = condition.trim();
            let (negated, name) = match condition.strip_prefix('!') {
                Some(name) => (true, name.trim()),
                None => (false, condition),
            };
            let feature = Feature::from_name(name)
                .ok_or_else(|| err(format!("unknown feature `{name}` in //#if")))?;
            let parent = active(&stack);
            stack.push((features.contains(feature) != negated, parent));
        } else if trimmed == "//#else" {
            let top = stack
                .last_mut()
                .ok_or_else(|| err("//#else without //#if".into()))?;
            top.0 = !top.0;
        } else if trimmed == "//#endif" {
            stack
                .pop()
                .ok_or_else(|| err("//#endif without //#if".into()))?;
        } else if trimmed.starts_with("//#") {
            return Err(err(format!("unknown directive `{trimmed}`")));
        } else if active(&stack) {
            out.push_str(line);
            out.push('\n');
        }
    }
    if !stack.is_empty() {
        return Err(Error::Shader {
            variant: features.label(),
            message: format!("{file}: unterminated //#if"),
        });
    }
    Ok(out)
}
