//! Size-dependent render targets and readback buffers, kept between frames and recreated only
//! when the image size or the MSAA count changes.

use crate::pipelines::{
    COLOR_FORMAT, DEPTH_FORMAT, LABELS_FORMAT, MSAA_SAMPLES, SILHOUETTE_FORMAT,
};

/// Row pitch of texture→buffer copies (wgpu requires multiples of 256 bytes).
pub fn padded_row_bytes(width: u32, bytes_per_pixel: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (width * bytes_per_pixel).div_ceil(align) * align
}

/// The textures one view renders into, and the buffers they are copied to.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    pub msaa: u32,
    /// Multisampled colour (only with MSAA); render-attachment only, never sampled (GL renders
    /// sampled multisampled textures black).
    pub color_msaa: Option<wgpu::TextureView>,
    /// Multisampled visibility depth for the colour pass (only with MSAA).
    pub depth_msaa: Option<wgpu::TextureView>,
    /// Single-sample colour: the resolve target, or the render target without MSAA; copied out.
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    /// Depth bits + ids, single-sample.
    pub labels: wgpu::Texture,
    pub labels_view: wgpu::TextureView,
    /// Single-sample visibility depth (labels pass, and colour pass without MSAA).
    pub depth_view: wgpu::TextureView,
    /// One object's silhouette (ids), single-sample.
    pub silhouette: wgpu::Texture,
    pub silhouette_view: wgpu::TextureView,
    pub color_readback: wgpu::Buffer,
    pub labels_readback: wgpu::Buffer,
    pub silhouette_readback: wgpu::Buffer,
}

fn texture(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    samples: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

impl Targets {
    pub fn new(device: &wgpu::Device, width: u32, height: u32, msaa: u32) -> Self {
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let copy = attach | wgpu::TextureUsages::COPY_SRC;
        let (color_msaa, depth_msaa) = if msaa > 1 {
            let c = texture(
                device,
                "colour msaa",
                width,
                height,
                MSAA_SAMPLES,
                COLOR_FORMAT,
                attach,
            );
            let d = texture(
                device,
                "depth msaa",
                width,
                height,
                MSAA_SAMPLES,
                DEPTH_FORMAT,
                attach,
            );
            (
                Some(c.create_view(&Default::default())),
                Some(d.create_view(&Default::default())),
            )
        } else {
            (None, None)
        };
        let color = texture(device, "colour", width, height, 1, COLOR_FORMAT, copy);
        let labels = texture(device, "labels", width, height, 1, LABELS_FORMAT, copy);
        let depth = texture(device, "depth", width, height, 1, DEPTH_FORMAT, attach);
        let silhouette = texture(
            device,
            "silhouette",
            width,
            height,
            1,
            SILHOUETTE_FORMAT,
            copy,
        );
        let readback = |label: &str, bytes_per_pixel: u32| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: u64::from(padded_row_bytes(width, bytes_per_pixel)) * u64::from(height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Self {
            width,
            height,
            msaa,
            color_msaa,
            depth_msaa,
            color_view: color.create_view(&Default::default()),
            color,
            labels_view: labels.create_view(&Default::default()),
            labels,
            depth_view: depth.create_view(&Default::default()),
            silhouette_view: silhouette.create_view(&Default::default()),
            silhouette,
            color_readback: readback("colour readback", 4),
            labels_readback: readback("labels readback", 8),
            silhouette_readback: readback("silhouette readback", 2),
        }
    }
}
