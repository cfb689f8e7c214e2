//! The sun shadow map of a renderer: its texture, what it currently holds, and the per-frame
//! decision whether to reuse it, re-render it, or render without shadows.

use glam::{Mat4, Vec3};
use scenes::Light;

use crate::View;
use crate::gpu_scene::GpuScene;
use crate::pipelines::{DEPTH_FORMAT, Layouts};
use crate::shadow::{self, ShadowKey, first_sun};
use crate::uniforms::ShadowInputs;

/// The sun shadow map and what it currently holds.
pub struct ShadowMap {
    /// Depth-compare sampler; kept when the map is resized.
    sampler: wgpu::Sampler,
    size: u32,
    /// The map as the shadow pass's depth attachment.
    pub view: wgpu::TextureView,
    /// The map and its sampler for the colour pass (group 3).
    pub bind_group: wgpu::BindGroup,
    /// Key of the content rendered last; `None` = never rendered.
    key: Option<ShadowKey>,
    view_proj: Mat4,
    texel_world_size: f32,
}

/// Result of the shadow pass decision for one frame.
pub enum ShadowPlan {
    Off,
    /// Use the cached map as is.
    Cached,
    /// Re-render the map before the colour pass.
    Render,
}

impl ShadowMap {
    /// A 1×1 map until shadows are first needed, so the colour pipeline always has one bound.
    pub fn new(device: &wgpu::Device, layouts: &Layouts) -> Self {
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let (view, bind_group) = Self::texture(device, layouts, &sampler, 1);
        Self {
            sampler,
            size: 1,
            view,
            bind_group,
            key: None,
            view_proj: Mat4::IDENTITY,
            texel_world_size: 0.0,
        }
    }

    /// A fresh `size`×`size` map (empty, fitted to nothing).
    fn resize(&mut self, device: &wgpu::Device, layouts: &Layouts, size: u32) {
        let (view, bind_group) = Self::texture(device, layouts, &self.sampler, size);
        self.size = size;
        self.view = view;
        self.bind_group = bind_group;
        self.key = None;
        self.view_proj = Mat4::IDENTITY;
        self.texel_world_size = 0.0;
    }

    fn texture(
        device: &wgpu::Device,
        layouts: &Layouts,
        sampler: &wgpu::Sampler,
        size: u32,
    ) -> (wgpu::TextureView, wgpu::BindGroup) {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow map"),
            layout: &layouts.shadow,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(sampler),
                },
            ],
        });
        (view, bind_group)
    }

    /// What the frame uniforms need of the map; `on`: whether this frame samples it.
    pub fn uniform_inputs(&self, on: bool) -> ShadowInputs {
        ShadowInputs {
            on,
            view_proj: self.view_proj,
            texel_world_size: self.texel_world_size,
            map_size: self.size,
        }
    }

    /// Everything the map's content depends on: scene, map size, sun direction, and the
    /// visible objects' transforms.
    fn key(
        &self,
        scene: &GpuScene,
        view: &View,
        transforms: &[Mat4],
        visible: &dyn Fn(usize) -> bool,
    ) -> ShadowKey {
        let mut key = ShadowKey::default();
        key.0.extend([
            (scene.uid & 0xffff_ffff) as u32,
            (scene.uid >> 32) as u32,
            self.size,
        ]);
        if let Some(Light::Sun { direction, .. }) = first_sun(view.lighting) {
            key.push_f32s(&direction.to_array());
        }
        for (i, t) in transforms.iter().enumerate() {
            if visible(i) {
                key.0.push(i as u32);
                key.push_f32s(&t.to_cols_array());
            }
        }
        key
    }

    /// Decide whether this frame uses no shadows, the cached map, or a fresh one (and fit it).
    pub fn plan(
        &mut self,
        device: &wgpu::Device,
        layouts: &Layouts,
        scene: &GpuScene,
        view: &View,
        transforms: &[Mat4],
        visible: &dyn Fn(usize) -> bool,
    ) -> ShadowPlan {
        let options = view.options;
        let Some(Light::Sun { direction, .. }) = first_sun(view.lighting) else {
            return ShadowPlan::Off;
        };
        if !options.shadows || !options.passes.color {
            return ShadowPlan::Off;
        }
        if self.size != options.shadow_map_size {
            self.resize(device, layouts, options.shadow_map_size);
        }
        let key = self.key(scene, view, transforms, visible);
        if self.key.as_ref() == Some(&key) {
            return ShadowPlan::Cached;
        }
        let boxes: Vec<(Vec3, Vec3)> = scene
            .objects
            .iter()
            .enumerate()
            .filter(|(i, _)| visible(*i))
            .filter_map(|(i, o)| o.local_bounds.map(|b| shadow::world_box(&transforms[i], b)))
            .collect();
        let Some(fit) = shadow::fit(*direction, &boxes, options.shadow_map_size) else {
            return ShadowPlan::Off;
        };
        self.view_proj = fit.view_proj;
        self.texel_world_size = fit.texel_world_size;
        self.key = None;
        ShadowPlan::Render
    }

    /// Record that the map now holds this frame's shadows. Called only once the frame is read
    /// back: a failed frame leaves the map to be re-rendered next time.
    pub fn rendered(
        &mut self,
        scene: &GpuScene,
        view: &View,
        transforms: &[Mat4],
        visible: &dyn Fn(usize) -> bool,
    ) {
        self.key = Some(self.key(scene, view, transforms, visible));
    }
}
