//! The one decision of which backend runs: what `--backend`, a scene's
//! `backend` and the Python package's `backend=` resolve to.
//!
//! * [`Backend::Cpu`]: the fast CPU backend; no GPU is opened.
//! * [`Backend::Gpu`]: the GPU adapter (wgpu's primary backends, Vulkan, Metal or
//!   DX12, unless `WGPU_BACKEND` says otherwise), whatever it is, software ones such as lavapipe
//!   included. No adapter, or one without `SHADER_F64` for
//!   [`Precision::F64`], is an error.
//! * [`Backend::Auto`]: the faster of the two. A hardware GPU runs; a
//!   software adapter (`wgpu::DeviceType::Cpu`, e.g. lavapipe or
//!   SwiftShader) runs on the same CPU cores as the CPU backend, which is
//!   faster there, so the CPU runs, without opening a device. No adapter, or
//!   one without `SHADER_F64` for [`Precision::F64`], falls back to the CPU
//!   too. Each of these choices comes with one note that says why. An error
//!   that is not the GPU's absence (an unknown name in `WGPU_BACKEND`) is
//!   an error for `auto` as for `gpu`.

use crate::error::{Error, ErrorCategory, Result};
use crate::gpu::GpuSolver;
use crate::gpu::device::{GpuContext, USED_FEATURES, request_adapter, requested_backends};
use crate::shader::variant::Precision;
use crate::solve::points::{gpu_for_precision, missing_f64};
use crate::solve::types::Backend;

/// What [`open_backend`] chose.
#[derive(Debug)]
pub struct OpenedBackend {
    /// The GPU to run on, or `None` for the CPU.
    pub gpu: Option<GpuSolver>,
    /// Why [`Backend::Auto`] chose the CPU, to tell the user once.
    pub note: Option<String>,
    /// The error that made [`Backend::Auto`] fall back to the CPU, for a
    /// caller that knows what to do about it (e.g. an install hint).
    pub fallback: Option<Error>,
}

impl OpenedBackend {
    /// The backend that runs: [`Backend::Gpu`] or [`Backend::Cpu`].
    pub fn backend(&self) -> Backend {
        if self.gpu.is_some() {
            Backend::Gpu
        } else {
            Backend::Cpu
        }
    }

    fn cpu(note: Option<String>, fallback: Option<Error>) -> OpenedBackend {
        OpenedBackend {
            gpu: None,
            note,
            fallback,
        }
    }
}

/// Opens what `backend` resolves to for a solve in `precision` (see the
/// module docs): the one place where [`Backend::Auto`] is decided.
///
/// ```no_run
/// use alhazen::solve::open_backend;
/// use alhazen::{Backend, Precision};
/// let opened = open_backend(Backend::Auto, Precision::F32)?;
/// if let Some(note) = &opened.note {
///     eprintln!("note: {note}"); // e.g. a software adapter: the CPU runs
/// }
/// println!("{}", opened.backend().name());
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn open_backend(backend: Backend, precision: Precision) -> Result<OpenedBackend> {
    match backend {
        Backend::Cpu => Ok(OpenedBackend::cpu(None, None)),
        Backend::Gpu => {
            let (gpu, _) = gpu_for_precision(Some(GpuSolver::open()?), backend, precision)?;
            Ok(OpenedBackend {
                gpu,
                note: None,
                fallback: None,
            })
        }
        Backend::Auto => match open_auto(precision) {
            Ok(opened) => Ok(opened),
            // No usable GPU: the CPU runs. Anything else (an unknown name in
            // WGPU_BACKEND, a GPU failure) is an error for `auto` too.
            Err(e) if e.category() == ErrorCategory::NoGpu => Ok(OpenedBackend::cpu(
                Some(format!("{e}; falling back to the CPU reference")),
                Some(e),
            )),
            Err(e) => Err(e),
        },
    }
}

fn open_auto(precision: Precision) -> Result<OpenedBackend> {
    let adapter = request_adapter(requested_backends()?)?;
    let info = adapter.get_info();
    if info.device_type == wgpu::DeviceType::Cpu {
        return Ok(OpenedBackend::cpu(Some(software_note(&info)), None));
    }
    let gpu = GpuSolver::new(GpuContext::on_adapter(adapter, USED_FEATURES)?);
    if precision == Precision::F64 && !gpu.context.has_f64() {
        return Err(missing_f64(&gpu));
    }
    Ok(OpenedBackend {
        gpu: Some(gpu),
        note: None,
        fallback: None,
    })
}

/// Why `auto` does not run on a software adapter.
fn software_note(info: &wgpu::AdapterInfo) -> String {
    format!(
        "the only GPU adapter, {} ({:?}), is a software one that runs on the CPU's own \
         cores, where the CPU backend is faster: backend auto runs on the CPU \
         (backend gpu runs on the adapter)",
        info.name, info.backend
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_opens_nothing_and_says_nothing() {
        let opened = open_backend(Backend::Cpu, Precision::F64).unwrap();
        assert!(opened.gpu.is_none() && opened.note.is_none() && opened.fallback.is_none());
        assert_eq!(opened.backend(), Backend::Cpu);
    }

    #[test]
    fn the_software_note_names_the_adapter_and_the_way_to_use_it() {
        let info = wgpu::AdapterInfo {
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            device_type: wgpu::DeviceType::Cpu,
            backend: wgpu::Backend::Vulkan,
            ..wgpu::AdapterInfo::new(wgpu::DeviceType::Cpu, wgpu::Backend::Vulkan)
        };
        let note = software_note(&info);
        assert!(
            note.contains("llvmpipe") && note.contains("backend gpu"),
            "{note}"
        );
    }
}
