//! The one error type of the `renderer` crate.

/// Everything that can go wrong while creating the renderer, uploading a scene or rendering.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No adapter for the requested backend(s).
    #[error(
        "no GPU adapter found: install mesa-vulkan-drivers (software Vulkan: \
         `apt-get install mesa-vulkan-drivers libvulkan1`) or a GPU driver; \
         `--backend gl` tries OpenGL (llvmpipe) instead"
    )]
    NoAdapter,
    /// The adapter refused to create a device.
    #[error("could not open the {adapter} device: {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// What wgpu said.
        message: String,
    },
    /// A requested image is larger than the adapter allows (or empty).
    #[error(
        "image size {width}×{height} is not supported: each side must be 1..={max} pixels on this adapter"
    )]
    ImageSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Largest supported side.
        max: u32,
    },
    /// A scene cannot be uploaded (bad mesh data, too large).
    #[error("scene cannot be uploaded: {0}")]
    Scene(String),
    /// A texture passed to `Renderer::upload_texture` cannot be uploaded.
    #[error("texture cannot be uploaded: {0}")]
    Texture(String),
    /// The view passed to `render` is inconsistent with the scene or the options.
    #[error("invalid view: {0}")]
    View(String),
    /// The GPU reported an error (validation, out of memory, lost device, failed readback).
    #[error("GPU error: {0}")]
    Gpu(String),
}

/// Result with the renderer's error type.
pub type Result<T> = std::result::Result<T, Error>;
