//! The renderer: per-frame uniform updates, the passes, and readback.

use std::sync::mpsc;

use glam::{Mat4, Vec3};
use scenes::{Light, Lighting};

use crate::context::{AdapterDescription, Backend, Gpu};
use crate::error::{Error, Result};
use crate::gpu_scene::{GpuMesh, GpuScene, Uploader};
use crate::materials::{MaterialBindings, Overrides, TextureSlots};
use crate::pipelines::{
    ColorKey, DEPTH_FORMAT, LIT_VARIANTS, Layouts, LitMaterial, Pipelines, lit_variant,
};
use crate::shadow::{self, ShadowKey, first_sun};
use crate::targets::{Targets, padded_row_bytes};
use crate::uniforms::{
    FRAME_UNIFORM_SIZE, FrameUniforms, MAX_LIGHTS, ObjectUniforms, ShadowInputs,
};
use crate::{Frame, Passes, TextureId, View};

/// Bytes a pixel of the largest readback buffer (the labels target: depth bits + ids).
const READBACK_BYTES_PER_PIXEL: u32 = 8;

/// The sun shadow map and what it currently holds.
struct ShadowMap {
    size: u32,
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    /// Key of the content rendered last; `None` = never rendered.
    key: Option<ShadowKey>,
    view_proj: Mat4,
    texel_world_size: f32,
}

/// A headless renderer bound to one GPU device. Create once, upload scenes, render many views:
/// only uniforms change per frame, targets are reused while the image size stays the same.
pub struct Renderer {
    gpu: Gpu,
    layouts: Layouts,
    pipelines: Pipelines,
    frame_uniforms: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    shadow_sampler: wgpu::Sampler,
    shadow: ShadowMap,
    targets: Option<Targets>,
    next_scene_uid: u64,
    /// CPU staging for the object uniforms, reused between frames.
    object_staging: Vec<u8>,
    /// Textures uploaded for material overrides.
    textures: TextureSlots,
    /// Uniform slots and bind groups of per-view material overrides.
    overrides: Overrides,
}

/// Result of the shadow pass decision for one frame.
enum ShadowPlan {
    Off,
    /// Use the cached map as is.
    Cached,
    /// Re-render the map before the colour pass.
    Render,
}

impl Renderer {
    /// Open a device on `backend` (`Auto`: Vulkan, else GL) and build the pipelines.
    pub fn new(backend: Backend) -> Result<Self> {
        let gpu = Gpu::open(backend)?;
        let device = &gpu.device;
        let layouts = Layouts::new(device);
        let pipelines = Pipelines::new(device, &layouts);
        let frame_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: FRAME_UNIFORM_SIZE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &layouts.frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniforms.as_entire_binding(),
            }],
        });
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        // A 1×1 map until shadows are first needed, so the colour pipeline always has one bound.
        let shadow = Self::make_shadow_map(device, &layouts, &shadow_sampler, 1);
        let overrides = Overrides::new(device, &gpu.queue, &gpu.limits)?;
        gpu.queue.submit([]);
        gpu.take_errors()?;
        Ok(Self {
            gpu,
            layouts,
            pipelines,
            frame_uniforms,
            frame_bind_group,
            shadow_sampler,
            shadow,
            targets: None,
            next_scene_uid: 1,
            object_staging: Vec::new(),
            textures: TextureSlots::new(),
            overrides,
        })
    }

    /// The adapter in use (goes into output metadata).
    pub fn adapter(&self) -> &AdapterDescription {
        &self.gpu.description
    }

    /// Largest supported image side in pixels.
    pub fn max_image_size(&self) -> u32 {
        self.gpu.limits.max_texture_dimension_2d
    }

    /// Check that `width`×`height` images can be rendered and read back on this adapter: each
    /// side in `1..=`[`Renderer::max_image_size`], and the largest readback buffer (depth + ids,
    /// 8 bytes a pixel, rows padded to 256 bytes) within the device's `max_buffer_size`.
    /// Call it before creating any output, so a too-large size is an error, not a wgpu
    /// validation failure at the first frame.
    pub fn check_image_size(&self, width: u32, height: u32) -> Result<()> {
        let max = self.max_image_size();
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::ImageSize { width, height, max });
        }
        let needed =
            u64::from(padded_row_bytes(width, READBACK_BYTES_PER_PIXEL)) * u64::from(height);
        let limit = self.gpu.limits.max_buffer_size;
        if needed > limit {
            // The largest square image whose padded readback still fits (rows of 8-byte pixels).
            let side = ((limit / u64::from(READBACK_BYTES_PER_PIXEL)) as f64).sqrt() as u64;
            let side = (side / 64 * 64).min(u64::from(max));
            return Err(Error::View(format!(
                "image size {width}×{height} needs a {needed}-byte readback buffer ({} MiB), more than \
                 this adapter's max_buffer_size of {limit} bytes ({} MiB); about {side}×{side} \
                 pixels is the largest square image it can read back",
                needed >> 20,
                limit >> 20
            )));
        }
        Ok(())
    }

    /// Upload a scene once; render it with [`Renderer::render`] as often as needed.
    pub fn upload(&mut self, scene: &scenes::Scene) -> Result<GpuScene> {
        let uid = self.next_scene_uid;
        self.next_scene_uid += 1;
        let uploaded = Uploader {
            device: &self.gpu.device,
            queue: &self.gpu.queue,
            layouts: &self.layouts,
            limits: &self.gpu.limits,
            uid,
        }
        .upload(scene)?;
        self.gpu.queue.submit([]);
        self.gpu.take_errors()?;
        Ok(uploaded)
    }

    /// Upload a texture for [`crate::MaterialOverride`]s (`TextureChoice::Use`). It is sampled
    /// with `texture.sampler` and gets a mip chain like scene textures. Lives until
    /// [`Renderer::release_texture`] (or the renderer is dropped).
    pub fn upload_texture(&mut self, texture: &scenes::Texture) -> Result<TextureId> {
        let id =
            self.textures
                .upload(&self.gpu.device, &self.gpu.queue, &self.gpu.limits, texture)?;
        self.gpu.queue.submit([]);
        if let Err(e) = self.gpu.take_errors() {
            self.release_texture(id);
            return Err(e);
        }
        Ok(id)
    }

    /// Free a texture from [`Renderer::upload_texture`], GPU memory included. Rendering with a
    /// released id afterwards is an `Error::View`; releasing twice does nothing.
    pub fn release_texture(&mut self, id: TextureId) {
        if self.textures.release(id) {
            self.overrides.forget_texture(id);
        }
    }

    fn make_shadow_map(
        device: &wgpu::Device,
        layouts: &Layouts,
        sampler: &wgpu::Sampler,
        size: u32,
    ) -> ShadowMap {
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
        ShadowMap {
            size,
            view,
            bind_group,
            key: None,
            view_proj: Mat4::IDENTITY,
            texel_world_size: 0.0,
        }
    }

    /// Render one view. Returns the requested images; see [`Frame`].
    pub fn render(&mut self, scene: &GpuScene, view: &View) -> Result<Frame> {
        let transforms = self.validate(scene, view)?;
        let intrinsics = view.camera.intrinsics;
        let (width, height) = (intrinsics.width, intrinsics.height);
        let options = view.options;
        let passes = options.passes;
        let want_labels = passes.depth || passes.ids;
        let msaa = options.msaa;

        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height || t.msaa != msaa)
        {
            self.targets = Some(Targets::new(&self.gpu.device, width, height, msaa));
        }

        let visible = |i: usize| view.visible.is_none_or(|v| v[i]);
        let plan = self.plan_shadow(scene, view, &transforms, &visible);
        let order = draw_order(scene, view, &transforms, &visible);
        let resolved = if passes.color {
            self.overrides.prepare(
                &self.gpu.device,
                &self.gpu.queue,
                &self.layouts,
                scene,
                view.materials,
                &self.textures,
            )?
        } else {
            Vec::new()
        };

        self.write_object_uniforms(scene, view, &transforms);
        self.write_frame_uniforms(view, matches!(plan, ShadowPlan::Off));
        let materials = if resolved.is_empty() {
            MaterialBindings::none()
        } else {
            self.overrides.bindings(&resolved)
        };

        let labels_in_color_pass = msaa == 1 && passes.color;
        let color_pipelines = passes.color.then(|| {
            let suns = view
                .lighting
                .lights
                .iter()
                .filter(|l| matches!(l, Light::Sun { .. }))
                .count();
            let key = ColorKey {
                msaa: !labels_in_color_pass,
                suns: suns as u32,
                local_lights: (view.lighting.light_count() - suns) as u32,
                shadows: !matches!(plan, ShadowPlan::Off),
                ranged: !view.lighting.ranged.is_empty(),
            };
            let mut table: [Option<wgpu::RenderPipeline>; LIT_VARIANTS] = Default::default();
            for variant in lit_variants(scene, &order, &materials) {
                if table[variant].is_none() {
                    table[variant] = Some(self.pipelines.color(&self.gpu.device, key, variant));
                }
            }
            table
        });
        let Some(targets) = self.targets.as_ref() else {
            return Err(Error::Gpu("render targets missing".into()));
        };
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("view"),
            });

        if matches!(plan, ShadowPlan::Render) {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow.view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            draw_shadow_casters(
                &mut pass,
                scene,
                &order,
                &transforms,
                &self.pipelines.shadow,
            );
        }

        let [r, g, b] = scene.background;
        let background = wgpu::Color {
            r: f64::from(r),
            g: f64::from(g),
            b: f64::from(b),
            a: 1.0,
        };
        let clear_color = wgpu::Operations {
            load: wgpu::LoadOp::Clear(background),
            store: wgpu::StoreOp::Store,
        };
        // Labels clear to 0: id 0 = background (depth is then reported as +inf).
        let clear_labels = wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            store: wgpu::StoreOp::Store,
        };
        // Reversed Z: far = 0.
        let clear_depth = Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(0.0),
            store: wgpu::StoreOp::Discard,
        });
        let pipelines = &self.pipelines;
        let shadow_group = &self.shadow.bind_group;

        if let Some(variants) = &color_pipelines {
            let (view_target, resolve, depth_view) =
                match (&targets.color_msaa, &targets.depth_msaa) {
                    (Some(c), Some(d)) => (c, Some(&targets.color_view), d),
                    _ => (&targets.color_view, None, &targets.depth_view),
                };
            let color_attachment = Some(wgpu::RenderPassColorAttachment {
                view: view_target,
                depth_slice: None,
                resolve_target: resolve,
                ops: if resolve.is_some() {
                    wgpu::Operations {
                        load: wgpu::LoadOp::Clear(background),
                        store: wgpu::StoreOp::Discard,
                    }
                } else {
                    clear_color
                },
            });
            let labels_attachment = attachment(&targets.labels_view, clear_labels);
            let attachments = [color_attachment, labels_attachment];
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("colour"),
                color_attachments: if labels_in_color_pass {
                    &attachments
                } else {
                    &attachments[..1]
                },
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth_view,
                    depth_ops: clear_depth,
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            pass.set_bind_group(3, shadow_group, &[]);
            draw_objects(
                &mut pass,
                scene,
                &order,
                Some(&materials),
                Pick::Lit(variants),
            );
        }
        if want_labels && !labels_in_color_pass {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("labels"),
                color_attachments: &[attachment(&targets.labels_view, clear_labels)],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth_view,
                    depth_ops: clear_depth,
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            draw_objects(
                &mut pass,
                scene,
                &order,
                None,
                Pick::Sides(&pipelines.labels),
            );
        }
        if let Some(object) = passes.silhouette {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("silhouette"),
                color_attachments: &[attachment(&targets.silhouette_view, clear_labels)],
                depth_stencil_attachment: None,
                ..Default::default()
            });
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            draw_objects(
                &mut pass,
                scene,
                &[object],
                None,
                Pick::Sides(&pipelines.silhouette),
            );
        }

        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let copy = |encoder: &mut wgpu::CommandEncoder,
                    texture: &wgpu::Texture,
                    buffer: &wgpu::Buffer,
                    bpp: u32| {
            encoder.copy_texture_to_buffer(
                texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded_row_bytes(width, bpp)),
                        rows_per_image: Some(height),
                    },
                },
                extent,
            );
        };
        if passes.color {
            copy(&mut encoder, &targets.color, &targets.color_readback, 4);
        }
        if want_labels {
            copy(&mut encoder, &targets.labels, &targets.labels_readback, 8);
        }
        if passes.silhouette.is_some() {
            copy(
                &mut encoder,
                &targets.silhouette,
                &targets.silhouette_readback,
                2,
            );
        }
        self.gpu.queue.submit([encoder.finish()]);

        let frame = self.read_back(passes, width, height);
        // Errors wgpu reported for this frame win over a readback failure they caused.
        self.gpu.take_errors()?;
        let frame = frame?;
        if matches!(plan, ShadowPlan::Render) {
            // Only now is the map known to be complete; a failed frame leaves it re-rendered next time.
            self.shadow.key = Some(self.shadow_key(scene, view, &transforms, &visible));
        }
        Ok(frame)
    }

    /// Check the view against the scene and the adapter; returns the effective transforms.
    fn validate(&self, scene: &GpuScene, view: &View) -> Result<Vec<Mat4>> {
        let camera = view.camera;
        camera.validate().map_err(|e| Error::View(e.to_string()))?;
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        self.check_image_size(w, h)?;
        let max = self.max_image_size();
        let options = view.options;
        if options.msaa != 1 && options.msaa != 4 {
            return Err(Error::View(format!(
                "msaa must be 1 or 4, got {}",
                options.msaa
            )));
        }
        if options.shadows && (options.shadow_map_size == 0 || options.shadow_map_size > max) {
            return Err(Error::View(format!(
                "shadow map size {} must be 1..={max} on this adapter",
                options.shadow_map_size
            )));
        }
        let n = scene.objects.len();
        if let Some(i) = options.passes.silhouette
            && i >= n
        {
            return Err(Error::View(format!(
                "silhouette of object {i} in a scene of {n} objects"
            )));
        }
        if let Some(t) = view.object_transforms
            && t.len() != n
        {
            return Err(Error::View(format!(
                "{} object transforms for a scene of {n} objects",
                t.len()
            )));
        }
        if let Some(v) = view.visible
            && v.len() != n
        {
            return Err(Error::View(format!(
                "{} visibility flags for a scene of {n} objects",
                v.len()
            )));
        }
        validate_lighting(view.lighting)?;
        Overrides::validate(scene, view.materials, &self.textures)?;
        let transforms: Vec<Mat4> = match view.object_transforms {
            Some(t) => t.to_vec(),
            None => scene.objects.iter().map(|o| o.transform).collect(),
        };
        if let Some(i) = transforms.iter().position(|t| !t.is_finite()) {
            return Err(Error::View(format!("object transform {i} is not finite")));
        }
        Ok(transforms)
    }

    fn shadow_key(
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
            self.shadow.size,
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
    fn plan_shadow(
        &mut self,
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
        if self.shadow.size != options.shadow_map_size {
            self.shadow = Self::make_shadow_map(
                &self.gpu.device,
                &self.layouts,
                &self.shadow_sampler,
                options.shadow_map_size,
            );
        }
        let key = self.shadow_key(scene, view, transforms, visible);
        if self.shadow.key.as_ref() == Some(&key) {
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
        self.shadow.view_proj = fit.view_proj;
        self.shadow.texel_world_size = fit.texel_world_size;
        self.shadow.key = None;
        ShadowPlan::Render
    }

    fn write_object_uniforms(&mut self, scene: &GpuScene, view: &View, transforms: &[Mat4]) {
        let stride = scene.object_stride as usize;
        self.object_staging.clear();
        self.object_staging.resize(stride * scene.objects.len(), 0);
        for (i, model) in transforms.iter().enumerate() {
            let block = ObjectUniforms::new(view.camera, model, i);
            self.object_staging[i * stride..][..size_of::<ObjectUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&block));
        }
        if !self.object_staging.is_empty() {
            self.gpu
                .queue
                .write_buffer(&scene.object_uniforms, 0, &self.object_staging);
        }
    }

    fn write_frame_uniforms(&self, view: &View, shadows_off: bool) {
        let shadow = ShadowInputs {
            on: !shadows_off,
            view_proj: self.shadow.view_proj,
            texel_world_size: self.shadow.texel_world_size,
            map_size: self.shadow.size,
        };
        let block = FrameUniforms::new(view.camera, view.lighting, &shadow);
        self.gpu
            .queue
            .write_buffer(&self.frame_uniforms, 0, bytemuck::bytes_of(&block));
    }

    fn read_back(&self, passes: Passes, width: u32, height: u32) -> Result<Frame> {
        let Some(targets) = self.targets.as_ref() else {
            return Err(Error::Gpu("render targets missing".into()));
        };
        let Passes {
            color,
            depth,
            ids,
            silhouette,
        } = passes;
        let labels = depth || ids;
        let (sender, receiver) = mpsc::channel();
        let mut pending = 0;
        for (wanted, buffer) in [
            (color, &targets.color_readback),
            (labels, &targets.labels_readback),
            (silhouette.is_some(), &targets.silhouette_readback),
        ] {
            if wanted {
                let sender = sender.clone();
                buffer.map_async(wgpu::MapMode::Read, .., move |r| {
                    let _ = sender.send(r);
                });
                pending += 1;
            }
        }
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the frame: {e}")))?;
        for _ in 0..pending {
            receiver
                .recv()
                .map_err(|_| Error::Gpu("readback callback never ran".into()))?
                .map_err(|e| Error::Gpu(format!("mapping a readback buffer: {e}")))?;
        }
        let (w, h) = (width as usize, height as usize);
        let mut frame = Frame {
            width,
            height,
            rgb: Vec::new(),
            depth: Vec::new(),
            ids: Vec::new(),
            silhouette: Vec::new(),
        };
        if color {
            let pitch = padded_row_bytes(width, 4) as usize;
            let mapped = targets
                .color_readback
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("reading colour: {e}")))?;
            frame.rgb.reserve_exact(w * h * 3);
            for row in mapped.chunks_exact(pitch) {
                for px in row[..w * 4].chunks_exact(4) {
                    frame.rgb.extend_from_slice(&px[..3]);
                }
            }
            drop(mapped);
            targets.color_readback.unmap();
        }
        if labels {
            let pitch = padded_row_bytes(width, 8) as usize;
            let mapped = targets
                .labels_readback
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("reading depth and ids: {e}")))?;
            if depth {
                frame.depth.reserve_exact(w * h);
            }
            if ids {
                frame.ids.reserve_exact(w * h);
            }
            for row in mapped.chunks_exact(pitch) {
                let words: &[u32] = bytemuck::cast_slice(&row[..w * 8]);
                for px in words.chunks_exact(2) {
                    let id = px[1];
                    if depth {
                        frame.depth.push(if id == 0 {
                            f32::INFINITY
                        } else {
                            f32::from_bits(px[0])
                        });
                    }
                    if ids {
                        frame.ids.push(id as u16);
                    }
                }
            }
            drop(mapped);
            targets.labels_readback.unmap();
        }
        if silhouette.is_some() {
            let pitch = padded_row_bytes(width, 2) as usize;
            let mapped = targets
                .silhouette_readback
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("reading the silhouette: {e}")))?;
            frame.silhouette.reserve_exact(w * h);
            for row in mapped.chunks_exact(pitch) {
                frame.silhouette.extend(
                    row[..w * 2]
                        .chunks_exact(2)
                        .map(|b| u16::from_ne_bytes([b[0], b[1]])),
                );
            }
            drop(mapped);
            targets.silhouette_readback.unmap();
        }
        Ok(frame)
    }
}

/// A single-sample colour attachment (no resolve).
fn attachment(
    view: &wgpu::TextureView,
    ops: wgpu::Operations<wgpu::Color>,
) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops,
    })
}

fn validate_lighting(lighting: &Lighting) -> Result<()> {
    if lighting.light_count() > MAX_LIGHTS {
        return Err(Error::View(format!(
            "{} lights, at most {MAX_LIGHTS} are supported",
            lighting.light_count()
        )));
    }
    for (i, ranged) in lighting.ranged.iter().enumerate() {
        if matches!(ranged.light, Light::Sun { .. }) {
            return Err(Error::View(format!(
                "ranged light {i} is a sun: only point and spot lights have a range"
            )));
        }
        if !(ranged.range.is_finite() && ranged.range > 0.0) {
            return Err(Error::View(format!(
                "ranged light {i} has range {}: it must be a positive number",
                ranged.range
            )));
        }
    }
    let unit = |v: &Vec3| v.is_finite() && v.length() > 1e-6;
    for (i, (light, _)) in lighting.all_lights().enumerate() {
        let ok = match light {
            Light::Sun { direction, .. } => unit(direction),
            Light::Point { position, .. } => position.is_finite(),
            Light::Spot {
                position,
                direction,
                ..
            } => position.is_finite() && unit(direction),
        };
        if !ok {
            return Err(Error::View(format!(
                "light {i} has a non-finite position or a zero direction"
            )));
        }
    }
    Ok(())
}

/// Visible objects nearest-first (by bounding-box centre), so early depth rejection skips the
/// shading of hidden surfaces. Ties keep scene order: the result is deterministic per view.
fn draw_order(
    scene: &GpuScene,
    view: &View,
    transforms: &[Mat4],
    visible: &dyn Fn(usize) -> bool,
) -> Vec<usize> {
    let eye = view.camera.position_world();
    let mut keyed: Vec<(f64, usize)> = (0..scene.objects.len())
        .filter(|&i| visible(i))
        .map(|i| {
            let distance = scene.objects[i].local_bounds.map_or(0.0, |b| {
                let (lo, hi) = shadow::world_box(&transforms[i], b);
                (((lo + hi) / 2.0).as_dvec3() - eye).length()
            });
            (distance, i)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Draw the shadow casters: closed meshes under a transform that keeps their winding cast from
/// their light-facing side only (same depth map, half the fragments), all others from both.
fn draw_shadow_casters(
    pass: &mut wgpu::RenderPass<'_>,
    scene: &GpuScene,
    order: &[usize],
    transforms: &[Mat4],
    pipelines: &[wgpu::RenderPipeline; 2],
) {
    pass.set_vertex_buffer(0, scene.vertices.slice(..));
    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
    let mut current: Option<usize> = None;
    for &i in order {
        pass.set_bind_group(
            1,
            &scene.object_bind_group,
            &[(i as u64 * scene.object_stride) as u32],
        );
        let keeps_winding = transforms[i].determinant() > 0.0;
        for &m in &scene.objects[i].meshes {
            let mesh = &scene.meshes[m];
            if mesh.index_count == 0 {
                continue;
            }
            let variant = usize::from(!(mesh.closed && keeps_winding));
            if current != Some(variant) {
                pass.set_pipeline(&pipelines[variant]);
                current = Some(variant);
            }
            pass.draw_indexed(
                mesh.first_index..mesh.first_index + mesh.index_count,
                mesh.base_vertex,
                0..1,
            );
        }
    }
}

/// How [`draw_objects`] picks each mesh's pipeline.
enum Pick<'a> {
    /// `[double_sided as usize]` (labels, silhouette).
    Sides(&'a [wgpu::RenderPipeline; 2]),
    /// `[lit_variant(..)]` for the lit colour pass; filled for every variant the pass draws
    /// (see [`lit_variants`]).
    Lit(&'a [Option<wgpu::RenderPipeline>; LIT_VARIANTS]),
}

/// The lit variant of every mesh `draw_objects` draws, in drawing order.
fn lit_variants<'s>(
    scene: &'s GpuScene,
    order: &'s [usize],
    materials: &'s MaterialBindings<'_>,
) -> impl Iterator<Item = usize> + 's {
    order.iter().flat_map(move |&i| {
        scene.objects[i]
            .meshes
            .iter()
            .enumerate()
            .filter(|(_, m)| scene.meshes[**m].index_count > 0)
            .map(move |(position, &m)| {
                let mesh = &scene.meshes[m];
                lit_variant(lit_material(materials.get(i, position), mesh))
            })
    })
}

/// How a mesh is shaded: the view's override decides the texture when there is one
/// (`binding`, from [`MaterialBindings::get`]) and is never emissive or unlit (it is a whole
/// PBR material); else the scene's material.
fn lit_material(binding: Option<(&wgpu::BindGroup, u32, bool)>, mesh: &GpuMesh) -> LitMaterial {
    match binding {
        Some((_, _, textured)) => LitMaterial {
            double_sided: mesh.double_sided,
            textured,
            emissive: false,
            unlit: false,
        },
        None => LitMaterial {
            double_sided: mesh.double_sided,
            textured: mesh.textured,
            emissive: mesh.emissive,
            unlit: mesh.unlit,
        },
    }
}

/// Draw the given objects in order (binding materials when `materials`: the scene's, or the
/// view's override of that object's mesh), each mesh with the pipeline `pick` names.
fn draw_objects(
    pass: &mut wgpu::RenderPass<'_>,
    scene: &GpuScene,
    order: &[usize],
    materials: Option<&MaterialBindings<'_>>,
    pick: Pick<'_>,
) {
    pass.set_vertex_buffer(0, scene.vertices.slice(..));
    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
    let mut current: Option<usize> = None;
    for &i in order {
        let object = &scene.objects[i];
        pass.set_bind_group(
            1,
            &scene.object_bind_group,
            &[(i as u64 * scene.object_stride) as u32],
        );
        for (position, &m) in object.meshes.iter().enumerate() {
            let mesh = &scene.meshes[m];
            if mesh.index_count == 0 {
                continue;
            }
            let material = materials.map(|m| m.get(i, position));
            let (variant, pipeline) = match pick {
                Pick::Sides(pipelines) => {
                    let k = usize::from(mesh.double_sided);
                    (k, Some(&pipelines[k]))
                }
                Pick::Lit(pipelines) => {
                    let k = lit_variant(lit_material(material.flatten(), mesh));
                    (k, pipelines[k].as_ref())
                }
            };
            if current != Some(variant)
                && let Some(pipeline) = pipeline
            {
                pass.set_pipeline(pipeline);
                current = Some(variant);
            }
            match material {
                Some(Some((group, offset, _))) => pass.set_bind_group(2, group, &[offset]),
                Some(None) => pass.set_bind_group(2, &mesh.material, &[0]),
                None => {}
            }
            pass.draw_indexed(
                mesh.first_index..mesh.first_index + mesh.index_count,
                mesh.base_vertex,
                0..1,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::DVec3;
    use scenes::{Camera, Intrinsics, Material, Object, ObjectKind, Scene, Texture, primitives};

    use super::*;
    use crate::{MaterialOverride, RenderOptions, TextureChoice};

    /// Thousands of views each with a fresh texture must not accumulate textures, slots or bind
    /// groups (the dataset uploads a procedural texture per sample).
    #[test]
    fn upload_render_release_loop_does_not_grow() {
        let mut renderer = match Renderer::new(Backend::Auto) {
            Ok(r) => r,
            Err(Error::NoAdapter) => panic!("no adapter: the renderer tests need Vulkan or GL"),
            Err(e) => panic!("{e}"),
        };
        let cube = Arc::new(primitives::cuboid([1.0; 3], Material::default()));
        let scene = Scene {
            objects: (0..2)
                .map(|k| Object {
                    name: format!("cube {k}"),
                    meshes: vec![cube.clone()],
                    transform: Mat4::from_translation(Vec3::new(0.0, 2.0 * k as f32 - 1.0, 0.0)),
                    kind: ObjectKind::Item,
                })
                .collect(),
            lighting: Lighting::default(),
            background: [0.0; 3],
            intrinsics: Intrinsics::centred(16, 12, 12.0),
        };
        let gpu = renderer.upload(&scene).unwrap();
        let camera = Camera::look_at(
            Intrinsics::centred(16, 12, 12.0),
            DVec3::new(-5.0, 0.0, 1.0),
            DVec3::ZERO,
        )
        .unwrap();
        let options = RenderOptions {
            msaa: 1,
            shadow_map_size: 64,
            ..Default::default()
        };
        for k in 0..300u32 {
            let texture = Texture {
                width: 8,
                height: 8,
                rgba8: vec![(k % 251) as u8; 256],
                sampler: Default::default(),
            };
            let id = renderer.upload_texture(&texture).unwrap();
            let materials = [
                MaterialOverride {
                    object: 0,
                    mesh: 0,
                    base_color: [1.0; 4],
                    metallic: 0.0,
                    roughness: 0.5,
                    texture: TextureChoice::Use(id),
                    uv_scale: [2.0, 2.0],
                },
                MaterialOverride {
                    object: 1,
                    mesh: 0,
                    base_color: [0.5; 4],
                    metallic: 0.0,
                    roughness: 0.5,
                    texture: if k % 2 == 0 {
                        TextureChoice::Keep
                    } else {
                        TextureChoice::Remove
                    },
                    uv_scale: [1.0, 1.0],
                },
            ];
            let view = View {
                camera: &camera,
                lighting: &scene.lighting,
                options: &options,
                object_transforms: None,
                visible: None,
                materials: &materials,
            };
            renderer.render(&gpu, &view).unwrap();
            renderer.release_texture(id);
        }
        assert_eq!(renderer.textures.live(), 0);
        assert_eq!(renderer.textures.allocated(), 1);
        // Keep (this scene's mesh) and Remove; the released textures' groups are gone.
        assert_eq!(renderer.overrides.cached_groups(), 2);
    }
}
