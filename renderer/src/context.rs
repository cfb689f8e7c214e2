//! Adapter selection and device creation (headless: no surface).

use std::sync::{Arc, Mutex};

use crate::error::{Error, Result};

/// Which graphics API to render with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// Vulkan first, OpenGL (ES) as fallback.
    #[default]
    Auto,
    /// Vulkan only (lavapipe on machines without a GPU).
    Vulkan,
    /// OpenGL ES via EGL only (llvmpipe on machines without a GPU).
    Gl,
}

impl std::str::FromStr for Backend {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "vulkan" | "vk" => Ok(Self::Vulkan),
            "gl" | "gles" | "opengl" => Ok(Self::Gl),
            other => Err(format!(
                "unknown backend `{other}`: expected auto, vulkan or gl"
            )),
        }
    }
}

/// The adapter a renderer runs on; written into every output's metadata.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AdapterDescription {
    /// Adapter name, e.g. `llvmpipe (LLVM 19.1.7, 256 bits)`.
    pub name: String,
    /// `vulkan` or `gl`.
    pub backend: String,
    /// Driver name, e.g. `llvmpipe`.
    pub driver: String,
    /// Driver version details.
    pub driver_info: String,
}

/// An open device with the facts the renderer needs about it.
pub(crate) struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub description: AdapterDescription,
    pub limits: wgpu::Limits,
    /// Validation/out-of-memory errors wgpu reports asynchronously; checked after each frame.
    pub errors: Arc<Mutex<Vec<String>>>,
}

impl Gpu {
    /// Open a device on the requested backend.
    pub fn open(backend: Backend) -> Result<Self> {
        let order: &[wgpu::Backends] = match backend {
            Backend::Auto => &[wgpu::Backends::VULKAN, wgpu::Backends::GL],
            Backend::Vulkan => &[wgpu::Backends::VULKAN],
            Backend::Gl => &[wgpu::Backends::GL],
        };
        for &backends in order {
            if let Some(adapter) = request_adapter(backends) {
                return Self::from_adapter(&adapter);
            }
        }
        Err(Error::NoAdapter)
    }

    fn from_adapter(adapter: &wgpu::Adapter) -> Result<Self> {
        let info = adapter.get_info();
        let limits = adapter.limits();
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("parallax renderer"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            memory_hints: wgpu::MemoryHints::MemoryUsage,
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| Error::Device {
                adapter: info.name.clone(),
                message: e.to_string(),
            })?;
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut list) = sink.lock() {
                list.push(e.to_string());
            }
        }));
        let description = AdapterDescription {
            name: info.name.clone(),
            backend: match info.backend {
                wgpu::Backend::Vulkan => "vulkan".to_owned(),
                wgpu::Backend::Gl => "gl".to_owned(),
                other => other.to_string().to_lowercase(),
            },
            // GL reports no driver name; the renderer string starts with it (e.g. `llvmpipe`).
            driver: if info.driver.is_empty() {
                info.name
                    .split_whitespace()
                    .next()
                    .unwrap_or_default()
                    .to_owned()
            } else {
                info.driver.clone()
            },
            driver_info: info.driver_info.clone(),
        };
        Ok(Self {
            device,
            queue,
            description,
            limits,
            errors,
        })
    }

    /// Turn any error wgpu reported since the last call into `Error::Gpu`.
    pub fn take_errors(&self) -> Result<()> {
        let mut list = self
            .errors
            .lock()
            .map_err(|_| Error::Gpu("error log poisoned".into()))?;
        if list.is_empty() {
            return Ok(());
        }
        let message = list.join("; ");
        list.clear();
        Err(Error::Gpu(message))
    }
}

fn request_adapter(backends: wgpu::Backends) -> Option<wgpu::Adapter> {
    let descriptor = wgpu::InstanceDescriptor {
        backends,
        flags: wgpu::InstanceFlags::empty().with_env(),
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    };
    let instance = wgpu::Instance::new(descriptor);
    let options = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        ..Default::default()
    };
    pollster::block_on(instance.request_adapter(&options)).ok()
}
