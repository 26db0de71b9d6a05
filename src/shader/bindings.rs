//! The bind-group layout of a variant, read from its naga module: the
//! bindings declared in `kernel.wgsl` are the one copy of the binding
//! numbers, the buffers' element strides and which buffers are written.
//! The GPU host builds its `wgpu::BindGroupLayout` from this table and
//! checks every buffer it binds against it.

use crate::error::{Error, Result};
use crate::shader::variant::{Output, ReceiverKind};

/// What a buffer binding of the kernel holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Role {
    /// The uniform `params` (`KernelParams`).
    Params,
    /// Receivers (points) or the grid table (environment grid): read only.
    Input,
    /// One output: read-write.
    Output(Output),
}

/// One buffer binding of group 0.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Binding {
    /// The WGSL name of the global.
    pub name: String,
    /// `@binding(N)`.
    pub binding: u32,
    /// What it holds.
    pub role: Role,
    /// Uniform: the struct's size in bytes. Storage: the array's element
    /// stride in bytes. Storage texture: 0.
    pub size: u64,
    /// The kernel writes it.
    pub writable: bool,
    /// A write-only 2-D storage texture of this format (texture-output
    /// variants), rather than a buffer.
    pub texture: Option<naga::StorageFormat>,
}

fn err(variant: &str, message: String) -> Error {
    Error::Shader {
        variant: variant.into(),
        message,
    }
}

/// The role of a global by name: `params`, `receivers` or `grid_table`, or
/// an output's [`Output::global_name`].
fn role_of(name: &str) -> Option<Role> {
    match name {
        "params" => Some(Role::Params),
        _ if ReceiverKind::ALL
            .into_iter()
            .any(|k| input_name(k) == Some(name)) =>
        {
            Some(Role::Input)
        }
        _ => Output::ALL
            .into_iter()
            .find(|o| o.global_name() == name)
            .map(Role::Output),
    }
}

/// The buffer bindings of a validated module, in binding order. Every
/// resource must be in group 0 with a known name.
///
/// ```
/// use alhazen::shader::{reflect, Role};
/// use alhazen::shader::validate_wgsl;
/// use alhazen::{Output, ReceiverKind, Variant};
/// let v = Variant::new(ReceiverKind::Points, &[Output::Normal]).unwrap();
/// let module = validate_wgsl(&v.name(), &v.wgsl().unwrap()).unwrap();
/// let b = reflect(&v.name(), &module).unwrap();
/// assert_eq!(b.iter().map(|b| b.binding).collect::<Vec<_>>(), [0, 1, 2]);
/// assert_eq!(b[2].role, Role::Output(Output::Normal));
/// assert_eq!(b[2].size, 16);
/// ```
pub fn reflect(variant: &str, module: &naga::Module) -> Result<Vec<Binding>> {
    let mut out = Vec::new();
    for (_, global) in module.global_variables.iter() {
        let Some(rb) = &global.binding else { continue };
        let name = global.name.clone().unwrap_or_default();
        if rb.group != 0 {
            return Err(err(variant, format!("`{name}` is in group {}", rb.group)));
        }
        let role =
            role_of(&name).ok_or_else(|| err(variant, format!("unknown binding `{name}`")))?;
        let ty = &module.types[global.ty].inner;
        let mut texture = None;
        let (size, writable) = match (global.space, ty) {
            (naga::AddressSpace::Uniform, inner) => (inner.size(module.to_ctx()) as u64, false),
            (naga::AddressSpace::Storage { access }, naga::TypeInner::Array { stride, .. }) => {
                (*stride as u64, access.contains(naga::StorageAccess::STORE))
            }
            (
                naga::AddressSpace::Handle,
                naga::TypeInner::Image {
                    dim: naga::ImageDimension::D2,
                    arrayed: false,
                    class: naga::ImageClass::Storage { format, .. },
                },
            ) => {
                texture = Some(*format);
                (0, true)
            }
            _ => {
                return Err(err(
                    variant,
                    format!(
                        "`{name}` is neither a uniform, a storage array nor a 2-D storage texture"
                    ),
                ));
            }
        };
        out.push(Binding {
            name,
            binding: rb.binding,
            role,
            size,
            writable,
            texture,
        });
    }
    out.sort_by_key(|b| b.binding);
    Ok(out)
}

/// The input buffer a receiver kind binds, if any: its WGSL name.
pub fn input_name(kind: ReceiverKind) -> Option<&'static str> {
    match kind {
        ReceiverKind::Points => Some("receivers"),
        ReceiverKind::EnvGrid => Some("grid_table"),
        ReceiverKind::PlaneGrid => None,
    }
}
