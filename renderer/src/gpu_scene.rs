//! Scene upload: one vertex and one index buffer for the whole scene, one material bind group
//! per distinct mesh, textures with CPU-built mip chains. Done once per scene.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use scenes::{FilterMode, Mesh, Sampler, Scene, Texture, WrapMode};
use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::pipelines::{Layouts, VERTEX_STRIDE};
use crate::uniforms::{MATERIAL_UNIFORM_SIZE, MaterialUniforms, OBJECT_UNIFORM_SIZE, UvTransform};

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
    /// Watertight and outward-facing: only its light-facing side needs to cast shadows.
    pub closed: bool,
    pub material: wgpu::BindGroup,
    /// The material's texture (white when it has none) and sampler, for overrides that keep it.
    pub texture_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    /// Whether the material has a texture of its own (`texture_view` is not the white texel):
    /// picks the lit pipeline that samples it.
    pub textured: bool,
    /// Whether the material emits light (picks the lit pipeline with the emissive term).
    pub emissive: bool,
    /// Whether the material is unlit.
    pub unlit: bool,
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
    if !mesh.indices.len().is_multiple_of(3) {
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

/// The textures and samplers of an upload: each texture uploaded once (view 0 is a white
/// texel for materials without one), each distinct sampler state made once.
struct TextureSet {
    textures: Vec<wgpu::Texture>,
    views: Vec<wgpu::TextureView>,
    by_texture: HashMap<*const Texture, usize>,
    samplers: HashMap<(u8, u8, u8, u8), wgpu::Sampler>,
}

/// A mesh's index range in the scene's buffers: first index, index count, base vertex.
type IndexRange = (u32, u32, i32);

impl Uploader<'_> {
    /// Upload `scene`: its objects (checked), the geometry of its distinct meshes, their
    /// materials and textures, and the per-object uniform buffer.
    pub fn upload(&self, scene: &Scene) -> Result<GpuScene> {
        if scene.objects.len() > usize::from(u16::MAX) {
            return Err(Error::Scene(format!(
                "{} objects, but instance ids are u16: at most {} objects",
                scene.objects.len(),
                u16::MAX
            )));
        }
        let (objects, distinct) = distinct_meshes(scene)?;
        let (vertices, indices, ranges) = self.geometry(&distinct)?;
        let align = u64::from(self.limits.min_uniform_buffer_offset_alignment).max(1);
        let (material_uniforms, material_stride) = self.material_uniforms(&distinct, align);
        let mut set = self.texture_set()?;
        let mut meshes = Vec::with_capacity(distinct.len());
        for (i, mesh) in distinct.iter().enumerate() {
            let uniforms = wgpu::BufferBinding {
                buffer: &material_uniforms,
                offset: i as u64 * material_stride,
                size: wgpu::BufferSize::new(MATERIAL_UNIFORM_SIZE),
            };
            meshes.push(self.gpu_mesh(mesh, ranges[i], uniforms, &mut set)?);
        }
        let (object_uniforms, object_bind_group, object_stride) =
            self.object_uniforms(objects.len(), align);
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
            _textures: set.textures,
        })
    }

    /// Geometry: one interleaved vertex buffer and one u32 index buffer for the distinct
    /// meshes, with each mesh's range in them.
    fn geometry(
        &self,
        distinct: &[&Arc<Mesh>],
    ) -> Result<(wgpu::Buffer, wgpu::Buffer, Vec<IndexRange>)> {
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
        for mesh in distinct {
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
        Ok((vertices, indices, ranges))
    }

    /// Materials: one uniform block per distinct mesh, at `align`ed offsets of one buffer.
    /// Returns the buffer and the stride between blocks.
    fn material_uniforms(&self, distinct: &[&Arc<Mesh>], align: u64) -> (wgpu::Buffer, u64) {
        let material_stride = MATERIAL_UNIFORM_SIZE.div_ceil(align) * align;
        let mut material_data =
            vec![0u8; (material_stride * distinct.len().max(1) as u64) as usize];
        for (i, mesh) in distinct.iter().enumerate() {
            let m = &mesh.material;
            let block = MaterialUniforms::new(
                m.base_color,
                m.metallic,
                m.roughness,
                m.double_sided,
                UvTransform::IDENTITY,
                if m.is_emissive() {
                    m.emissive
                } else {
                    [0.0; 3]
                },
            );
            let at = i * material_stride as usize;
            material_data[at..][..size_of::<MaterialUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&block));
        }
        let buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("materials"),
                contents: &material_data,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        (buffer, material_stride)
    }

    /// An empty texture set holding the white texel.
    fn texture_set(&self) -> Result<TextureSet> {
        let white = self.texture(&Texture {
            width: 1,
            height: 1,
            rgba8: vec![255; 4],
            sampler: Sampler::default(),
        })?;
        Ok(TextureSet {
            views: vec![white.create_view(&Default::default())],
            textures: vec![white],
            by_texture: HashMap::new(),
            samplers: HashMap::new(),
        })
    }

    /// Index into `set.views` of a texture (0: the white texel), uploading it once.
    fn view_of(&self, set: &mut TextureSet, texture: Option<&Arc<Texture>>) -> Result<usize> {
        let Some(t) = texture else {
            return Ok(0);
        };
        if let Some(&v) = set.by_texture.get(&Arc::as_ptr(t)) {
            return Ok(v);
        }
        let uploaded = self.texture(t)?;
        set.views.push(uploaded.create_view(&Default::default()));
        set.textures.push(uploaded);
        set.by_texture.insert(Arc::as_ptr(t), set.views.len() - 1);
        Ok(set.views.len() - 1)
    }

    /// The sampler of a texture's state (the default state without a texture), made once.
    fn sampler_of(&self, set: &mut TextureSet, texture: Option<&Arc<Texture>>) -> wgpu::Sampler {
        let state = texture.map(|t| t.sampler).unwrap_or_default();
        set.samplers
            .entry(sampler_key(&state))
            .or_insert_with(|| create_sampler(self.device, &state))
            .clone()
    }

    /// One distinct mesh on the GPU: its textures and samplers, its material bind group (the
    /// uniform block at `uniforms`) and its index range.
    fn gpu_mesh(
        &self,
        mesh: &Mesh,
        range: IndexRange,
        uniforms: wgpu::BufferBinding,
        set: &mut TextureSet,
    ) -> Result<GpuMesh> {
        let texture = mesh.material.base_color_texture.as_ref();
        let emissive = mesh.material.is_emissive();
        let emissive_texture = mesh.material.emissive_texture.as_ref().filter(|_| emissive);
        let view_index = self.view_of(set, texture)?;
        let emissive_index = self.view_of(set, emissive_texture)?;
        let sampler = self.sampler_of(set, texture);
        let emissive_sampler = self.sampler_of(set, emissive_texture);
        let material = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("material"),
            layout: &self.layouts.material,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(uniforms),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&set.views[view_index]),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&set.views[emissive_index]),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&emissive_sampler),
                },
            ],
        });
        let (first_index, index_count, base_vertex) = range;
        Ok(GpuMesh {
            first_index,
            index_count,
            base_vertex,
            double_sided: mesh.material.double_sided,
            closed: is_closed_outward(mesh),
            material,
            texture_view: set.views[view_index].clone(),
            sampler,
            textured: texture.is_some(),
            emissive,
            unlit: mesh.material.unlit,
        })
    }

    /// The per-object uniform buffer (`count` blocks at an `align`ed stride, rewritten every
    /// frame) and its bind group; returns them and the stride.
    fn object_uniforms(&self, count: usize, align: u64) -> (wgpu::Buffer, wgpu::BindGroup, u64) {
        let object_stride = OBJECT_UNIFORM_SIZE.div_ceil(align) * align;
        let object_uniforms = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object uniforms"),
            size: object_stride * count.max(1) as u64,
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
        (object_uniforms, object_bind_group, object_stride)
    }

    fn texture(&self, texture: &Texture) -> Result<wgpu::Texture> {
        create_texture(self.device, self.queue, self.limits, texture).map_err(Error::Scene)
    }
}

/// The scene's objects (each mesh checked, local bounds from finite vertices, a finite
/// transform) and its distinct meshes: objects that reference the same `Arc<Mesh>` share it.
fn distinct_meshes(scene: &Scene) -> Result<(Vec<GpuObject>, Vec<&Arc<Mesh>>)> {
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
    Ok((objects, distinct))
}

/// Whether every edge is shared by exactly one triangle in each direction (a watertight,
/// consistently wound surface, vertices matched by position) and the enclosed volume is
/// positive (faces point outward). Only then is the surface nearest to the sun always a face
/// turned toward it. Any doubt answers `false`, which is always correct, just slower.
fn is_closed_outward(mesh: &Mesh) -> bool {
    if mesh.indices.is_empty() {
        return false;
    }
    let position = |i: u32| mesh.positions[i as usize];
    let key = |p: [f32; 3]| p.map(|c| (c + 0.0).to_bits());
    let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
    let mut volume = 0.0f64;
    for tri in mesh.indices.chunks_exact(3) {
        let p = [position(tri[0]), position(tri[1]), position(tri[2])];
        let k = p.map(key);
        if k[0] == k[1] || k[1] == k[2] || k[2] == k[0] {
            return false;
        }
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            *edges.entry((k[a], k[b])).or_default() += 1;
        }
        let [a, b, c] = p.map(|v| glam::DVec3::from(v.map(f64::from)));
        volume += a.dot(b.cross(c));
    }
    volume > 0.0
        && edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
}

/// A sampler for a scene sampler state (mipmaps filtered like the minification filter).
pub(crate) fn create_sampler(device: &wgpu::Device, state: &Sampler) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("base colour"),
        address_mode_u: address_mode(state.wrap_u),
        address_mode_v: address_mode(state.wrap_v),
        mag_filter: filter_mode(state.mag_filter),
        min_filter: filter_mode(state.min_filter),
        mipmap_filter: match state.min_filter {
            FilterMode::Nearest => wgpu::MipmapFilterMode::Nearest,
            FilterMode::Linear => wgpu::MipmapFilterMode::Linear,
        },
        ..Default::default()
    })
}

/// Upload an sRGB base-colour texture with its CPU-built mip chain; `Err` says what is wrong.
pub(crate) fn create_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    limits: &wgpu::Limits,
    texture: &Texture,
) -> std::result::Result<wgpu::Texture, String> {
    let (w, h) = (texture.width, texture.height);
    let max = limits.max_texture_dimension_2d;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(format!(
            "texture of {w}×{h} pixels: each side must be 1..={max}"
        ));
    }
    if texture.rgba8.len() != w as usize * h as usize * 4 {
        return Err(format!(
            "texture of {w}×{h} pixels has {} bytes, expected {} (RGBA8)",
            texture.rgba8.len(),
            w as usize * h as usize * 4
        ));
    }
    let chain = crate::mips::mip_chain(&texture.rgba8, w, h);
    let data: Vec<u8> = chain.concat();
    Ok(device.create_texture_with_data(
        queue,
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

#[cfg(test)]
mod tests {
    use scenes::{Material, primitives};

    use super::is_closed_outward;

    #[test]
    fn boxes_are_closed_planes_and_inverted_boxes_are_not() {
        let cube = primitives::cuboid([1.0, 2.0, 0.5], Material::default());
        assert!(is_closed_outward(&cube));
        assert!(!is_closed_outward(&primitives::plane(
            2.0,
            2.0,
            Material::default()
        )));
        let mut inverted = cube.clone();
        for tri in inverted.indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
        assert!(!is_closed_outward(&inverted), "inside-out box");
        let mut holed = cube;
        holed.indices.truncate(holed.indices.len() - 3);
        assert!(!is_closed_outward(&holed), "box missing a triangle");
    }
}
