//! GPU device acquisition, kept apart from the work so that the CLI, the
//! tests, the benchmarks and the examples share one path, and the context
//! of a device that an engine made itself ([`GpuContext::from_device`]).
//!
//! The backends are wgpu's: those that `WGPU_BACKEND` names
//! ([`wgpu::Backends::from_env`]), otherwise wgpu's primary backends
//! ([`wgpu::Backends::PRIMARY`]: Vulkan, Metal, DX12 and, in a browser,
//! WebGPU). Not GL: without a Vulkan driver wgpu would otherwise fall back
//! quietly to GL on llvmpipe.

use std::time::Duration;

use crate::error::{Error, Result};

/// The environment variable of the wgpu backends to try, which
/// [`wgpu::Backends::from_env`] reads: a comma-separated list such as
/// `vulkan`, `metal`, `dx12` or `gl`.
pub const BACKEND_ENV: &str = "WGPU_BACKEND";

/// How long a blocking wait for the GPU may take before it is an error.
pub const DEFAULT_POLL_TIMEOUT: Duration = Duration::from_secs(120);

/// The features the crate uses where the adapter has them: timestamp
/// queries and f64 shaders.
pub(crate) const USED_FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::SHADER_F64);

/// The backends to request: [`wgpu::Backends::from_env`] (`WGPU_BACKEND`)
/// when it is set, otherwise [`wgpu::Backends::PRIMARY`]. A name in the
/// variable that wgpu does not know (one that
/// [`wgpu::Backends::from_comma_list`] maps to no backend) is an error that
/// names it, rather than a log line and no adapter.
///
/// ```
/// // Without WGPU_BACKEND in the environment:
/// # if std::env::var_os("WGPU_BACKEND").is_none() {
/// assert_eq!(alhazen::gpu::requested_backends()?, wgpu::Backends::PRIMARY);
/// # }
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn requested_backends() -> Result<wgpu::Backends> {
    let Ok(list) = std::env::var(BACKEND_ENV) else {
        return Ok(wgpu::Backends::PRIMARY);
    };
    if list.trim().is_empty() {
        return Ok(wgpu::Backends::PRIMARY);
    }
    if let Some(bad) = list
        .split(',')
        .map(str::trim)
        .find(|name| !name.is_empty() && wgpu::Backends::from_comma_list(name).is_empty())
    {
        return Err(Error::InvalidInput(format!(
            "{BACKEND_ENV}: unknown wgpu backend '{bad}'; use a comma-separated \
             list of vulkan, metal, dx12, gl or webgpu"
        )));
    }
    Ok(wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY))
}

/// An adapter, its device and queue, and what the crate learned about them.
///
/// ```no_run
/// let gpu = alhazen::GpuContext::new()?; // WGPU_BACKEND, or wgpu's primary backends
/// println!("{}", gpu.describe());
/// # Ok::<(), alhazen::Error>(())
/// ```
#[derive(Debug)]
pub struct GpuContext {
    /// The adapter the device was created on; `None` for a device the
    /// caller made ([`GpuContext::from_device`]).
    pub adapter: Option<wgpu::Adapter>,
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
        let mut context = GpuContext::from_device(device, queue);
        context.adapter = Some(adapter);
        Ok(context)
    }

    /// The context of a device and queue that the caller made (an
    /// engine's own; `wgpu::Device` and `wgpu::Queue` are handles, so pass
    /// clones): the adapter's information from
    /// [`wgpu::Device::adapter_info`], and the features and limits the
    /// device was created with. The crate uses timestamp queries and f64
    /// shaders only where the device has them.
    ///
    /// ```no_run
    /// # fn main() -> alhazen::Result<()> {
    /// # let engine = alhazen::GpuContext::new()?;
    /// # let (device, queue) = (engine.device.clone(), engine.queue.clone());
    /// // `device` and `queue`: your engine's.
    /// let context = alhazen::GpuContext::from_device(device.clone(), queue.clone());
    /// println!("{}", context.describe());
    /// # Ok(())
    /// # }
    /// ```
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue) -> GpuContext {
        GpuContext {
            adapter: None,
            info: device.adapter_info(),
            device,
            queue,
            poll_timeout: DEFAULT_POLL_TIMEOUT,
        }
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

    /// True when the device has `SHADER_F64`, which the f64 kernels
    /// ([`Precision::F64`](crate::Precision::F64) and `Solver::F64`) need.
    pub fn has_f64(&self) -> bool {
        self.device.features().contains(wgpu::Features::SHADER_F64)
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
    // wgpu's own names ("vulkan", "metal", …), as WGPU_BACKEND takes them.
    let names: Vec<&str> = wgpu::Backend::ALL
        .into_iter()
        .filter(|&b| backends.contains(b.into()))
        .map(wgpu::Backend::to_str)
        .collect();
    if names.is_empty() {
        "(no backend)".into()
    } else {
        names.join("/")
    }
}
