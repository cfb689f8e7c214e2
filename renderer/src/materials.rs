//! Per-view material overrides: textures uploaded outside any scene, and the uniform slots and
//! bind groups that let one view replace a mesh's material without touching the uploaded scene.
//!
//! Every override of a view gets one slot of a renderer-owned uniform buffer (bound with a
//! dynamic offset), so a view costs one `write_buffer`. Bind groups depend only on the texture
//! and sampler, so they are cached: per (scene, mesh) for [`TextureChoice::Keep`], one for
//! [`TextureChoice::Remove`], one per uploaded texture. The cache never outlives what it names:
//! releasing a texture drops its group, rendering another scene drops the previous scene's.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU32, Ordering};

use crate::error::{Error, Result};
use crate::gpu_scene::{GpuScene, create_sampler, create_texture};
use crate::pipelines::Layouts;
use crate::uniforms::{MATERIAL_UNIFORM_SIZE, MaterialUniforms, UvTransform};

/// Handle of a texture uploaded with [`crate::Renderer::upload_texture`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TextureId {
    /// Which renderer made it, so an id never resolves in another renderer.
    renderer: u32,
    slot: u32,
    /// Bumped on release, so a released id never resolves to the slot's next texture.
    generation: u32,
}

/// What an override does with the mesh's base-colour texture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TextureChoice {
    /// Keep the mesh's own texture (and sampler), if any.
    Keep,
    /// Drop the texture: the base colour is the override's factor times the vertex colour.
    Remove,
    /// Use a texture uploaded with [`crate::Renderer::upload_texture`] (with its own sampler).
    Use(TextureId),
}

/// A per-view replacement of one mesh's material (mesh `scene.objects[object].meshes[mesh]`).
/// Only that object's mesh changes, even when other objects share the same mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialOverride {
    /// Index into `scene.objects`.
    pub object: usize,
    /// Index into that object's `meshes`.
    pub mesh: usize,
    /// Linear RGBA factor, replaces the material's (alpha is ignored: opaque).
    pub base_color: [f32; 4],
    /// Metallic, 0..=1.
    pub metallic: f32,
    /// Perceptual roughness, 0..=1.
    pub roughness: f32,
    /// What happens to the base-colour texture.
    pub texture: TextureChoice,
    /// Multiplies the mesh's UVs (tiling a repeating texture over a 10 m wall); `[1, 1]` = unchanged.
    pub uv_scale: [f32; 2],
    /// Added to the scaled (and turned) UVs (where the texture's repeats start), in repeats;
    /// `[0, 0]` = unchanged.
    pub uv_offset: [f32; 2],
    /// Turns the scaled UVs about the texture's origin before the offset, radians:
    /// `(u, v) → (u cos a − v sin a, u sin a + v cos a)`. With equal scales a texture tiled on
    /// a surface turns by `a` on it; 0 = unchanged.
    pub uv_rotation_rad: f32,
}

/// A texture uploaded outside a scene.
struct UploadedTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

struct Slot {
    generation: u32,
    texture: Option<UploadedTexture>,
}

/// Renderer-owned textures, in slots reused after release.
pub(crate) struct TextureSlots {
    renderer: u32,
    slots: Vec<Slot>,
    free: Vec<u32>,
}

static NEXT_RENDERER: AtomicU32 = AtomicU32::new(1);

impl TextureSlots {
    pub fn new() -> Self {
        Self {
            renderer: NEXT_RENDERER.fetch_add(1, Ordering::Relaxed),
            slots: Vec::new(),
            free: Vec::new(),
        }
    }

    /// Upload with a mip chain (as scene textures are) and the texture's own sampler.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        limits: &wgpu::Limits,
        texture: &scenes::Texture,
    ) -> Result<TextureId> {
        let gpu = create_texture(device, queue, limits, texture).map_err(Error::Texture)?;
        let uploaded = UploadedTexture {
            view: gpu.create_view(&Default::default()),
            texture: gpu,
            sampler: create_sampler(device, &texture.sampler),
        };
        let slot = match self.free.pop() {
            Some(slot) => slot,
            None => {
                let slot = u32::try_from(self.slots.len())
                    .map_err(|_| Error::Texture("too many live textures".into()))?;
                self.slots.push(Slot {
                    generation: 0,
                    texture: None,
                });
                slot
            }
        };
        let entry = &mut self.slots[slot as usize];
        entry.texture = Some(uploaded);
        Ok(TextureId {
            renderer: self.renderer,
            slot,
            generation: entry.generation,
        })
    }

    /// Free the texture now (GPU memory included); unknown or released ids are ignored.
    /// Returns whether something was released.
    pub fn release(&mut self, id: TextureId) -> bool {
        let Some(entry) = self.lookup_slot(id) else {
            return false;
        };
        let entry = &mut self.slots[entry];
        if let Some(t) = entry.texture.take() {
            t.texture.destroy();
        }
        entry.generation = entry.generation.wrapping_add(1);
        self.free.push(id.slot);
        true
    }

    fn lookup_slot(&self, id: TextureId) -> Option<usize> {
        let slot = id.slot as usize;
        (id.renderer == self.renderer
            && self
                .slots
                .get(slot)
                .is_some_and(|s| s.generation == id.generation && s.texture.is_some()))
        .then_some(slot)
    }

    fn get(&self, id: TextureId) -> Option<&UploadedTexture> {
        self.lookup_slot(id)
            .and_then(|s| self.slots[s].texture.as_ref())
    }

    /// Live textures (for tests of the release path).
    #[cfg(test)]
    pub fn live(&self) -> usize {
        self.slots.iter().filter(|s| s.texture.is_some()).count()
    }

    /// Slots ever allocated (live or free).
    #[cfg(test)]
    pub fn allocated(&self) -> usize {
        self.slots.len()
    }
}

/// Which texture + sampler a bind group holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum GroupKey {
    Keep { scene: u64, mesh: usize },
    Remove,
    Texture(TextureId),
}

/// One override of a view, resolved: where its uniforms are and which bind group it uses.
pub(crate) struct Resolved {
    object: usize,
    mesh: usize,
    key: GroupKey,
    offset: u32,
    textured: bool,
}

/// The overrides' uniform buffer and bind-group cache.
pub(crate) struct Overrides {
    buffer: wgpu::Buffer,
    /// Slots the buffer holds.
    capacity: usize,
    stride: u64,
    groups: HashMap<GroupKey, wgpu::BindGroup>,
    /// Bound for `Remove`: a 1×1 white texel.
    white: wgpu::TextureView,
    white_sampler: wgpu::Sampler,
    staging: Vec<u8>,
}

fn uniform_buffer(device: &wgpu::Device, stride: u64, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("material overrides"),
        size: stride * capacity as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl Overrides {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, limits: &wgpu::Limits) -> Result<Self> {
        let align = u64::from(limits.min_uniform_buffer_offset_alignment).max(1);
        let stride = MATERIAL_UNIFORM_SIZE.div_ceil(align) * align;
        let capacity = 16;
        let white = create_texture(
            device,
            queue,
            limits,
            &scenes::Texture {
                width: 1,
                height: 1,
                rgba8: vec![255; 4],
                sampler: scenes::Sampler::default(),
            },
        )
        .map_err(Error::Texture)?;
        Ok(Self {
            buffer: uniform_buffer(device, stride, capacity),
            capacity,
            stride,
            groups: HashMap::new(),
            white: white.create_view(&Default::default()),
            white_sampler: create_sampler(device, &scenes::Sampler::default()),
            staging: Vec::new(),
        })
    }

    /// Drop the cached bind group of a released texture.
    pub fn forget_texture(&mut self, id: TextureId) {
        self.groups.remove(&GroupKey::Texture(id));
    }

    /// Check every override against the scene and the live textures (nothing is changed).
    pub fn validate(
        scene: &GpuScene,
        overrides: &[crate::MaterialOverride],
        textures: &TextureSlots,
    ) -> Result<()> {
        let mut seen = HashSet::new();
        for (k, o) in overrides.iter().enumerate() {
            let Some(object) = scene.objects.get(o.object) else {
                return Err(Error::View(format!(
                    "material override {k} names object {}, but the scene has {} objects",
                    o.object,
                    scene.objects.len()
                )));
            };
            if o.mesh >= object.meshes.len() {
                return Err(Error::View(format!(
                    "material override {k} names mesh {} of object {}, which has {} meshes",
                    o.mesh,
                    o.object,
                    object.meshes.len()
                )));
            }
            if !seen.insert((o.object, o.mesh)) {
                return Err(Error::View(format!(
                    "material overrides name mesh {} of object {} twice",
                    o.mesh, o.object
                )));
            }
            let finite = o.base_color.iter().all(|v| v.is_finite())
                && o.metallic.is_finite()
                && o.roughness.is_finite()
                && o.uv_scale.iter().all(|v| v.is_finite())
                && o.uv_offset.iter().all(|v| v.is_finite())
                && o.uv_rotation_rad.is_finite();
            if !finite {
                return Err(Error::View(format!(
                    "material override {k} (object {}, mesh {}) has a non-finite value",
                    o.object, o.mesh
                )));
            }
            if let crate::TextureChoice::Use(id) = o.texture
                && textures.get(id).is_none()
            {
                return Err(Error::View(format!(
                    "material override {k} (object {}, mesh {}) uses texture {id:?}, which was \
                     released or not uploaded by this renderer",
                    o.object, o.mesh
                )));
            }
        }
        Ok(())
    }

    /// Write the overrides' uniforms into slots `0..` (grown as needed) and make sure their
    /// bind groups exist. Call [`Overrides::validate`] first.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &Layouts,
        scene: &GpuScene,
        overrides: &[crate::MaterialOverride],
        textures: &TextureSlots,
    ) -> Result<Vec<Resolved>> {
        if overrides.is_empty() {
            return Ok(Vec::new());
        }
        // Keep-groups of another scene reference its textures: drop them, so a dropped scene's
        // memory is really freed.
        self.groups
            .retain(|k, _| !matches!(k, GroupKey::Keep { scene: s, .. } if *s != scene.uid));
        if overrides.len() > self.capacity {
            let capacity = overrides.len().next_power_of_two();
            self.buffer = uniform_buffer(device, self.stride, capacity);
            self.capacity = capacity;
            // The old groups reference the old buffer.
            self.groups.clear();
        }
        let stride = self.stride as usize;
        self.staging.clear();
        self.staging.resize(stride * overrides.len(), 0);
        let mut resolved = Vec::with_capacity(overrides.len());
        for (k, o) in overrides.iter().enumerate() {
            let mesh = &scene.meshes[scene.objects[o.object].meshes[o.mesh]];
            let textured = match o.texture {
                crate::TextureChoice::Keep => mesh.textured,
                crate::TextureChoice::Remove => false,
                crate::TextureChoice::Use(_) => true,
            };
            // An override is a whole PBR material: no emission, lit.
            let block = MaterialUniforms::new(
                o.base_color,
                o.metallic,
                o.roughness,
                mesh.double_sided,
                UvTransform {
                    scale: o.uv_scale,
                    rotation_rad: o.uv_rotation_rad,
                    offset: o.uv_offset,
                },
                [0.0; 3],
            );
            self.staging[k * stride..][..size_of::<MaterialUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&block));
            let key = match o.texture {
                crate::TextureChoice::Keep => GroupKey::Keep {
                    scene: scene.uid,
                    mesh: scene.objects[o.object].meshes[o.mesh],
                },
                crate::TextureChoice::Remove => GroupKey::Remove,
                crate::TextureChoice::Use(id) => GroupKey::Texture(id),
            };
            if !self.groups.contains_key(&key) {
                let (view, sampler) = match key {
                    GroupKey::Keep { mesh, .. } => {
                        let m = &scene.meshes[mesh];
                        (&m.texture_view, &m.sampler)
                    }
                    GroupKey::Remove => (&self.white, &self.white_sampler),
                    GroupKey::Texture(id) => {
                        let Some(t) = textures.get(id) else {
                            return Err(Error::View(format!(
                                "texture {id:?} was released or not uploaded by this renderer"
                            )));
                        };
                        (&t.view, &t.sampler)
                    }
                };
                let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("material override"),
                    layout: &layouts.material,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                                buffer: &self.buffer,
                                offset: 0,
                                size: wgpu::BufferSize::new(MATERIAL_UNIFORM_SIZE),
                            }),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Sampler(sampler),
                        },
                        // Overrides never emit: the emissive slot holds the white texel.
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: wgpu::BindingResource::TextureView(&self.white),
                        },
                        wgpu::BindGroupEntry {
                            binding: 4,
                            resource: wgpu::BindingResource::Sampler(&self.white_sampler),
                        },
                    ],
                });
                self.groups.insert(key, group);
            }
            let offset = u32::try_from(k * stride)
                .map_err(|_| Error::View("too many material overrides in one submission".into()))?;
            resolved.push(Resolved {
                object: o.object,
                mesh: o.mesh,
                key,
                offset,
                textured,
            });
        }
        queue.write_buffer(&self.buffer, 0, &self.staging);
        Ok(resolved)
    }

    /// Per (object, mesh position) the bind group and dynamic offset to draw with.
    pub fn bindings<'a>(&'a self, resolved: &[Resolved]) -> MaterialBindings<'a> {
        MaterialBindings {
            overrides: resolved
                .iter()
                .filter_map(|r| {
                    self.groups
                        .get(&r.key)
                        .map(|g| ((r.object, r.mesh), (g, r.offset, r.textured)))
                })
                .collect(),
        }
    }

    /// Cached bind groups (for tests of the cache bounds).
    #[cfg(test)]
    pub fn cached_groups(&self) -> usize {
        self.groups.len()
    }
}

/// The material to bind for each drawn mesh of one view.
pub(crate) struct MaterialBindings<'a> {
    overrides: HashMap<(usize, usize), (&'a wgpu::BindGroup, u32, bool)>,
}

impl<'a> MaterialBindings<'a> {
    /// No overrides: every mesh uses the scene's material.
    pub fn none() -> Self {
        Self {
            overrides: HashMap::new(),
        }
    }

    /// Bind group, dynamic offset and whether it has a texture, for mesh position `mesh` of
    /// `object` (`None`: the scene's material).
    pub fn get(&self, object: usize, mesh: usize) -> Option<(&'a wgpu::BindGroup, u32, bool)> {
        if self.overrides.is_empty() {
            return None;
        }
        self.overrides.get(&(object, mesh)).copied()
    }
}
