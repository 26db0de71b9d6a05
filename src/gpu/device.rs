//! GPU device acquisition, kept apart from the work so that the CLI, the
//! tests, the benchmarks and the examples share one path.
//!
//! The Vulkan backend is asked for by default: without a Vulkan driver wgpu
//! would otherwise fall back quietly to GL on llvmpipe. `ALHAZEN_BACKEND`
//! (a wgpu backend list such as `vulkan`, `gl`, `metal`, `dx12` or `all`)
//! overrides it.

use std::time::Duration;

use crate::error::{Error, Result};

/// Environment variable that overrides the wgpu backends to try.
pub const BACKEND_ENV: &str = "ALHAZEN_BACKEND";

/// How long a blocking wait for the GPU may take before it is an error.
pub const DEFAULT_POLL_TIMEOUT: Duration = Duration::from_secs(120);

/// The features the crate uses where the adapter has them: timestamp
/// queries and f64 shaders.
pub(crate) const USED_FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::SHADER_F64);

/// The names [`wgpu::Backends::from_comma_list`] knows (wgpu 30), checked
/// here so that a typo is an error rather than a log line and no adapter.
const BACKEND_NAMES: [&str; 11] = [
    "vulkan", "vk", "dx12", "d3d12", "metal", "mtl", "opengl", "gles", "gl", "webgpu", "noop",
];

/// The backends to request: `ALHAZEN_BACKEND` if set, otherwise Vulkan. An
/// unknown name in the variable is an error that names it.
///
/// ```
/// // Without ALHAZEN_BACKEND in the environment:
/// # if std::env::var_os("ALHAZEN_BACKEND").is_none() {
/// assert_eq!(alhazen::gpu::requested_backends()?, wgpu::Backends::VULKAN);
/// # }
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn requested_backends() -> Result<wgpu::Backends> {
    match std::env::var(BACKEND_ENV) {
        Ok(list) if !list.trim().is_empty() => {
            if let Some(bad) = list
                .split(',')
                .map(|name| name.trim().to_lowercase())
                .filter(|name| !name.is_empty())
                .find(|name| !BACKEND_NAMES.contains(&name.as_str()))
            {
                return Err(Error::InvalidInput(format!(
                    "{BACKEND_ENV}: unknown wgpu backend '{bad}'; use a comma-separated \
                     list of vulkan, gl, metal, dx12 or webgpu"
                )));
            }
            Ok(wgpu::Backends::from_comma_list(&list))
        }
        _ => Ok(wgpu::Backends::VULKAN),
    }
}

/// An adapter, its device and queue, and what the crate learned about them.
///
/// ```no_run
/// let gpu = alhazen::GpuContext::new()?; // Vulkan unless ALHAZEN_BACKEND says otherwise
/// println!("{}", gpu.describe());
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug)]
pub struct GpuContext {
    /// The adapter the device was created on.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, backend, driver.
    pub info: wgpu::AdapterInfo,
    /// How long blocking waits may take.
    pub poll_timeout: Duration,
}

impl GpuContext {
    /// Opens the first adapter of [`requested_backends`] with the features
    /// the crate can use (timestamp queries and f64 shaders where present)
    /// and the adapter's own limits.
    pub fn new() -> Result<GpuContext> {
        Self::with_backends(requested_backends()?)
    }

    /// Like [`GpuContext::new`] for an explicit set of backends.
    pub fn with_backends(backends: wgpu::Backends) -> Result<GpuContext> {
        Self::with_features(backends, USED_FEATURES)
    }

    /// Like [`GpuContext::with_backends`], asking only for those of
    /// `wanted` that the adapter has: tests use it to stand in for an
    /// adapter without `SHADER_F64`.
    pub fn with_features(backends: wgpu::Backends, wanted: wgpu::Features) -> Result<GpuContext> {
        Self::on_adapter(request_adapter(backends)?, wanted)
    }

    /// A device on `adapter` (from [`request_adapter`]) with those of
    /// `wanted` that it has.
    pub(crate) fn on_adapter(adapter: wgpu::Adapter, wanted: wgpu::Features) -> Result<GpuContext> {
        let features = adapter.features() & wanted;
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("alhazen device"),
                required_features: features,
                required_limits: adapter.limits(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            }))?;
        let info = adapter.get_info();
        Ok(GpuContext {
            adapter,
            device,
            queue,
            info,
            poll_timeout: DEFAULT_POLL_TIMEOUT,
        })
    }

    /// One line naming the adapter, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn describe(&self) -> String {
        let driver = if self.info.driver_info.is_empty() {
            String::new()
        } else {
            format!(", {}", self.info.driver_info)
        };
        format!(
            "{} ({:?}, {:?}{driver})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// True when the device has timestamp queries.
    pub fn has_timestamps(&self) -> bool {
        self.device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Blocks until all submitted work is done, or fails after `poll_timeout`.
    pub fn wait(&self) -> Result<()> {
        self.device.poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(self.poll_timeout),
        })?;
        Ok(())
    }
}

/// The adapter [`GpuContext::new`] opens a device on, for `backends`
/// (high-performance preference), without opening one.
pub(crate) fn request_adapter(backends: wgpu::Backends) -> Result<wgpu::Adapter> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = backends;
    let instance = wgpu::Instance::new(descriptor);
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|_| Error::NoAdapter {
        backend: backend_names(backends),
    })
}

fn backend_names(backends: wgpu::Backends) -> String {
    let names: Vec<&str> = [
        (wgpu::Backends::VULKAN, "Vulkan"),
        (wgpu::Backends::GL, "GL"),
        (wgpu::Backends::METAL, "Metal"),
        (wgpu::Backends::DX12, "DX12"),
        (wgpu::Backends::BROWSER_WEBGPU, "WebGPU"),
    ]
    .into_iter()
    .filter(|(flag, _)| backends.contains(*flag))
    .map(|(_, name)| name)
    .collect();
    if names.is_empty() {
        "(no backend)".into()
    } else {
        names.join("/")
    }
}
