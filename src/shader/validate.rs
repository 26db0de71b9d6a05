//! Parsing and validating WGSL with naga, as wgpu would; needs no GPU.

use crate::error::{Error, Result};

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
