//! Scene upload: one vertex and one index buffer for the whole scene, one material bind group
//! per distinct mesh, textures with CPU-built mip chains. Done once per scene.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use scenes::{FilterMode, Mesh, Sampler, Scene, Texture, WrapMode};
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::pipelines::{Layouts, MATERIAL_UNIFORM_SIZE, OBJECT_UNIFORM_SIZE, VERTEX_STRIDE};

/// A scene resident on the GPU, made by [`crate::Renderer::upload`] and drawn by
/// [`crate::Renderer::render`] any number of times.
pub struct GpuScene {
    /// Unique per upload, so the shadow-map cache never mixes scenes.
    pub(crate) uid: u64,
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) meshes: Vec<GpuMesh>,
    pub(crate) objects: Vec<GpuObject>,
    /// One `Object` uniform block per object at `object_stride` bytes; rewritten every frame.
    pub(crate) object_uniforms: wgpu::Buffer,
    pub(crate) object_bind_group: wgpu::BindGroup,
    pub(crate) object_stride: u64,
    pub(crate) background: [f32; 3],
    // Kept alive for the bind groups that reference them.
    _material_uniforms: wgpu::Buffer,
    _textures: Vec<wgpu::Texture>,
}

/// One distinct mesh: its index range and material.
pub(crate) struct GpuMesh {
    pub first_index: u32,
    pub index_count: u32,
    pub base_vertex: i32,
    pub double_sided: bool,
    pub material: wgpu::BindGroup,
}

/// One scene object: meshes it draws, default transform and local bounds (for shadow fitting).
pub(crate) struct GpuObject {
    pub meshes: Vec<usize>,
    pub transform: Mat4,
    pub local_bounds: Option<(Vec3, Vec3)>,
}

impl GpuScene {
    /// Number of objects (instance ids run 1..=count).
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }
}

/// Everything needed to upload: device, queue, layouts and limits.
pub(crate) struct Uploader<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    pub layouts: &'a Layouts,
    pub limits: &'a wgpu::Limits,
    pub uid: u64,
}

fn validate_mesh(object: &str, mesh: &Mesh) -> Result<()> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.uvs.len() != n || mesh.colors.len() != n {
        return Err(Error::Scene(format!(
            "object `{object}`: a mesh has {n} positions but {} normals, {} uvs and {} colours (all must match)",
            mesh.normals.len(),
            mesh.uvs.len(),
            mesh.colors.len()
        )));
    }
    if mesh.indices.len() % 3 != 0 {
        return Err(Error::Scene(format!(
            "object `{object}`: a mesh has {} indices, not a multiple of 3 (triangle list)",
            mesh.indices.len()
        )));
    }
    if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= n) {
        return Err(Error::Scene(format!(
            "object `{object}`: index {bad} is out of range for {n} vertices"
        )));
    }
    Ok(())
}

fn sampler_key(s: &Sampler) -> (u8, u8, u8, u8) {
    let f = |m: FilterMode| m as u8;
    let w = |m: WrapMode| m as u8;
    (f(s.mag_filter), f(s.min_filter), w(s.wrap_u), w(s.wrap_v))
}

fn address_mode(mode: WrapMode) -> wgpu::AddressMode {
    match mode {
        WrapMode::Repeat => wgpu::AddressMode::Repeat,
        WrapMode::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
        WrapMode::ClampToEdge => wgpu::AddressMode::ClampToEdge,
    }
}

fn filter_mode(mode: FilterMode) -> wgpu::FilterMode {
    match mode {
        FilterMode::Nearest => wgpu::FilterMode::Nearest,
        FilterMode::Linear => wgpu::FilterMode::Linear,
    }
}

impl Uploader<'_> {
    pub fn upload(&self, scene: &Scene) -> Result<GpuScene> {
        if scene.objects.len() > usize::from(u16::MAX) {
            return Err(Error::Scene(format!(
                "{} objects, but instance ids are u16: at most {} objects",
                scene.objects.len(),
                u16::MAX
            )));
        }
        // Distinct meshes, shared between objects that reference the same `Arc<Mesh>`.
        let mut mesh_index: HashMap<*const Mesh, usize> = HashMap::new();
        let mut distinct: Vec<&Arc<Mesh>> = Vec::new();
        let mut objects = Vec::with_capacity(scene.objects.len());
        for object in &scene.objects {
            let mut meshes = Vec::with_capacity(object.meshes.len());
            let mut bounds: Option<(Vec3, Vec3)> = None;
            for mesh in &object.meshes {
                let index = *mesh_index.entry(Arc::as_ptr(mesh)).or_insert_with(|| {
                    distinct.push(mesh);
                    distinct.len() - 1
                });
                validate_mesh(&object.name, mesh)?;
                for p in &mesh.positions {
                    let p = Vec3::from(*p);
                    if !p.is_finite() {
                        return Err(Error::Scene(format!(
                            "object `{}`: a vertex position is not finite",
                            object.name
                        )));
                    }
                    bounds = Some(match bounds {
                        None => (p, p),
                        Some((lo, hi)) => (lo.min(p), hi.max(p)),
                    });
                }
                meshes.push(index);
            }
            if !object.transform.is_finite() {
                return Err(Error::Scene(format!(
                    "object `{}`: transform is not finite",
                    object.name
                )));
            }
            objects.push(GpuObject {
                meshes,
                transform: object.transform,
                local_bounds: bounds,
            });
        }

        // Geometry: one interleaved vertex buffer, one u32 index buffer.
        let vertex_count: usize = distinct.iter().map(|m| m.positions.len()).sum();
        let index_count: usize = distinct.iter().map(|m| m.indices.len()).sum();
        let vertex_bytes = vertex_count as u64 * VERTEX_STRIDE;
        let index_bytes = index_count as u64 * 4;
        let max_buffer = self.limits.max_buffer_size;
        if vertex_bytes > max_buffer || index_bytes > max_buffer || index_count > u32::MAX as usize
        {
            return Err(Error::Scene(format!(
                "{vertex_count} vertices / {index_count} indices exceed this adapter's buffer limit of {max_buffer} bytes"
            )));
        }
        let mut vertex_data: Vec<f32> = Vec::with_capacity(vertex_count * 12);
        let mut index_data: Vec<u32> = Vec::with_capacity(index_count);
        let mut ranges = Vec::with_capacity(distinct.len());
        for mesh in &distinct {
            let base_vertex = (vertex_data.len() / 12) as i32;
            for i in 0..mesh.positions.len() {
                vertex_data.extend_from_slice(&mesh.positions[i]);
                vertex_data.extend_from_slice(&mesh.normals[i]);
                vertex_data.extend_from_slice(&mesh.uvs[i]);
                vertex_data.extend_from_slice(&mesh.colors[i]);
            }
            let first_index = index_data.len() as u32;
            index_data.extend_from_slice(&mesh.indices);
            ranges.push((first_index, mesh.indices.len() as u32, base_vertex));
        }
        // wgpu rejects zero-sized vertex/index buffers; an empty scene still gets a valid one.
        if vertex_data.is_empty() {
            vertex_data.resize(12, 0.0);
        }
        if index_data.is_empty() {
            index_data.push(0);
        }
        let vertices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scene vertices"),
                contents: bytemuck::cast_slice(&vertex_data),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let indices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scene indices"),
                contents: bytemuck::cast_slice(&index_data),
                usage: wgpu::BufferUsages::INDEX,
            });

        // Materials: one uniform block per distinct mesh, at aligned offsets of one buffer.
        let align = u64::from(self.limits.min_uniform_buffer_offset_alignment).max(1);
        let material_stride = MATERIAL_UNIFORM_SIZE.div_ceil(align) * align;
        let mut material_data =
            vec![0u8; (material_stride * distinct.len().max(1) as u64) as usize];
        for (i, mesh) in distinct.iter().enumerate() {
            let m = &mesh.material;
            let block: [f32; 8] = [
                m.base_color[0],
                m.base_color[1],
                m.base_color[2],
                m.base_color[3],
                m.metallic,
                m.roughness,
                if m.double_sided { 1.0 } else { 0.0 },
                0.0,
            ];
            let at = i * material_stride as usize;
            material_data[at..at + 32].copy_from_slice(bytemuck::cast_slice(&block));
        }
        let material_uniforms = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("materials"),
                contents: &material_data,
                usage: wgpu::BufferUsages::UNIFORM,
            });

        let mut textures: Vec<wgpu::Texture> = Vec::new();
        let mut texture_views: HashMap<*const Texture, usize> = HashMap::new();
        let mut views: Vec<wgpu::TextureView> = Vec::new();
        let white = self.upload_texture(&Texture {
            width: 1,
            height: 1,
            rgba8: vec![255; 4],
            sampler: Sampler::default(),
        })?;
        views.push(white.create_view(&Default::default()));
        textures.push(white);
        let mut samplers: HashMap<(u8, u8, u8, u8), wgpu::Sampler> = HashMap::new();

        let mut meshes = Vec::with_capacity(distinct.len());
        for (i, mesh) in distinct.iter().enumerate() {
            let texture = mesh.material.base_color_texture.as_ref();
            let view_index = match texture {
                None => 0,
                Some(t) => match texture_views.get(&Arc::as_ptr(t)) {
                    Some(&v) => v,
                    None => {
                        let uploaded = self.upload_texture(t)?;
                        views.push(uploaded.create_view(&Default::default()));
                        textures.push(uploaded);
                        texture_views.insert(Arc::as_ptr(t), views.len() - 1);
                        views.len() - 1
                    }
                },
            };
            let sampler_state = texture.map(|t| t.sampler).unwrap_or_default();
            let sampler = samplers
                .entry(sampler_key(&sampler_state))
                .or_insert_with(|| {
                    self.device.create_sampler(&wgpu::SamplerDescriptor {
                        label: Some("base colour"),
                        address_mode_u: address_mode(sampler_state.wrap_u),
                        address_mode_v: address_mode(sampler_state.wrap_v),
                        mag_filter: filter_mode(sampler_state.mag_filter),
                        min_filter: filter_mode(sampler_state.min_filter),
                        mipmap_filter: match sampler_state.min_filter {
                            FilterMode::Nearest => wgpu::MipmapFilterMode::Nearest,
                            FilterMode::Linear => wgpu::MipmapFilterMode::Linear,
                        },
                        ..Default::default()
                    })
                });
            let material = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("material"),
                layout: &self.layouts.material,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &material_uniforms,
                            offset: i as u64 * material_stride,
                            size: wgpu::BufferSize::new(MATERIAL_UNIFORM_SIZE),
                        }),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&views[view_index]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(sampler),
                    },
                ],
            });
            let (first_index, index_count, base_vertex) = ranges[i];
            meshes.push(GpuMesh {
                first_index,
                index_count,
                base_vertex,
                double_sided: mesh.material.double_sided,
                material,
            });
        }

        let object_stride = OBJECT_UNIFORM_SIZE.div_ceil(align) * align;
        let object_uniforms = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object uniforms"),
            size: object_stride * objects.len().max(1) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let object_bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object"),
            layout: &self.layouts.object,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &object_uniforms,
                    offset: 0,
                    size: wgpu::BufferSize::new(OBJECT_UNIFORM_SIZE),
                }),
            }],
        });

        Ok(GpuScene {
            uid: self.uid,
            vertices,
            indices,
            meshes,
            objects,
            object_uniforms,
            object_bind_group,
            object_stride,
            background: scene.background,
            _material_uniforms: material_uniforms,
            _textures: textures,
        })
    }

    fn upload_texture(&self, texture: &Texture) -> Result<wgpu::Texture> {
        let (w, h) = (texture.width, texture.height);
        let max = self.limits.max_texture_dimension_2d;
        if w == 0 || h == 0 || w > max || h > max {
            return Err(Error::Scene(format!(
                "texture of {w}×{h} pixels: each side must be 1..={max}"
            )));
        }
        if texture.rgba8.len() != w as usize * h as usize * 4 {
            return Err(Error::Scene(format!(
                "texture of {w}×{h} pixels has {} bytes, expected {} (RGBA8)",
                texture.rgba8.len(),
                w as usize * h as usize * 4
            )));
        }
        let chain = crate::mips::mip_chain(&texture.rgba8, w, h);
        let data: Vec<u8> = chain.concat();
        Ok(self.device.create_texture_with_data(
            self.queue,
            &wgpu::TextureDescriptor {
                label: Some("base colour texture"),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: chain.len() as u32,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8UnormSrgb,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            &data,
        ))
    }
}
