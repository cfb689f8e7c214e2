//! The renderer: a device with its pipelines and reusable targets; per view it writes the
//! uniforms, encodes the passes and reads the images back.

use glam::Mat4;
use scenes::Light;

use crate::context::{AdapterDescription, Backend, Gpu};
use crate::draw::{draw_order, lit_variants};
use crate::environment::EnvironmentBindings;
use crate::error::{Error, Result};
use crate::gpu_scene::{GpuScene, Uploader};
use crate::materials::{MaterialBindings, Overrides, TextureSlots};
use crate::passes::ViewPasses;
use crate::pipelines::{ColorKey, Layouts, Pipelines};
use crate::readback;
use crate::shadow_map::{ShadowMap, ShadowPlan};
use crate::targets::Targets;
use crate::uniforms::{FRAME_UNIFORM_SIZE, FrameUniforms, ObjectUniforms};
use crate::validate;
use crate::{Frame, TextureId, View};

/// A headless renderer bound to one GPU device. Create once, upload scenes, render many views:
/// only uniforms change per frame, targets are reused while the image size stays the same.
pub struct Renderer {
    gpu: Gpu,
    layouts: Layouts,
    pipelines: Pipelines,
    frame_uniforms: wgpu::Buffer,
    /// The frame bind groups (with and without each environment map).
    environment: EnvironmentBindings,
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
        let environment = EnvironmentBindings::new(device, &gpu.queue, &layouts, &frame_uniforms);
        let shadow = ShadowMap::new(device, &layouts);
        let overrides = Overrides::new(device, &gpu.queue, &gpu.limits)?;
        gpu.queue.submit([]);
        gpu.take_errors()?;
        Ok(Self {
            gpu,
            layouts,
            pipelines,
            frame_uniforms,
            environment,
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
        validate::image_size(&self.gpu.limits, width, height)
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

    /// Render one view. Returns the requested images; see [`Frame`].
    pub fn render(&mut self, scene: &GpuScene, view: &View) -> Result<Frame> {
        let transforms = validate::view(scene, view, &self.gpu.limits, &self.textures)?;
        let passes = view.options.passes;
        self.ensure_targets(view);
        let visible = |i: usize| view.visible.is_none_or(|v| v[i]);
        let plan = self.shadow.plan(
            &self.gpu.device,
            &self.layouts,
            scene,
            view,
            &transforms,
            &visible,
        );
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

        // Single-sample views draw colour and labels in one pass.
        let labels_in_color_pass = view.options.msaa == 1 && passes.color;
        let color_pipelines = passes.color.then(|| {
            let key = color_key(view, labels_in_color_pass, !matches!(plan, ShadowPlan::Off));
            let variants = lit_variants(scene, &order, &materials);
            self.pipelines.lit_table(&self.gpu.device, key, variants)
        });
        let environment = view.lighting.environment.as_ref();
        let background = (passes.color && environment.is_some()).then(|| {
            self.pipelines
                .background(&self.gpu.device, !labels_in_color_pass)
        });
        let frame_bind_group = self.environment.prepare(
            (&self.gpu.device, &self.gpu.queue, &self.gpu.limits),
            &self.layouts,
            &self.frame_uniforms,
            view.camera,
            environment,
        )?;
        let Some(targets) = self.targets.as_ref() else {
            return Err(Error::Gpu("render targets missing".into()));
        };
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("view"),
            });
        let draw = ViewPasses {
            scene,
            order: &order,
            targets,
            frame_bind_group,
        };
        if matches!(plan, ShadowPlan::Render) {
            draw.shadow(
                &mut encoder,
                &self.shadow.view,
                &transforms,
                &self.pipelines.shadow,
            );
        }
        if let Some(variants) = &color_pipelines {
            draw.color(
                &mut encoder,
                variants,
                &materials,
                &self.shadow.bind_group,
                labels_in_color_pass,
                background.as_ref(),
            );
        }
        if (passes.depth || passes.ids) && !labels_in_color_pass {
            draw.labels(&mut encoder, &self.pipelines.labels);
        }
        if let Some(object) = passes.silhouette {
            draw.silhouette(&mut encoder, object, &self.pipelines.silhouette);
        }
        readback::copy_to_buffers(&mut encoder, targets, passes);
        self.gpu.queue.submit([encoder.finish()]);

        let frame = readback::read_back(&self.gpu.device, targets, passes);
        // Errors wgpu reported for this frame win over a readback failure they caused.
        self.gpu.take_errors()?;
        let frame = frame?;
        if matches!(plan, ShadowPlan::Render) {
            self.shadow.rendered(scene, view, &transforms, &visible);
        }
        Ok(frame)
    }

    /// Keep the targets while the view's image size and MSAA count match, else make new ones.
    fn ensure_targets(&mut self, view: &View) {
        let (width, height) = (view.camera.intrinsics.width, view.camera.intrinsics.height);
        let msaa = view.options.msaa;
        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height || t.msaa != msaa)
        {
            self.targets = Some(Targets::new(&self.gpu.device, width, height, msaa));
        }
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
        let shadow = self.shadow.uniform_inputs(!shadows_off);
        let block = FrameUniforms::new(view.camera, view.lighting, &shadow);
        self.gpu
            .queue
            .write_buffer(&self.frame_uniforms, 0, bytemuck::bytes_of(&block));
    }
}

/// What the view's lit colour pipelines are specialised for (see [`ColorKey`]).
fn color_key(view: &View, labels_in_color_pass: bool, shadows: bool) -> ColorKey {
    let suns = view
        .lighting
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Sun { .. }))
        .count();
    ColorKey {
        msaa: !labels_in_color_pass,
        suns: suns as u32,
        local_lights: (view.lighting.light_count() - suns) as u32,
        shadows,
        ranged: !view.lighting.ranged.is_empty(),
        environment: view.lighting.environment.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::{DVec3, Vec3};
    use scenes::{
        Camera, Intrinsics, Lighting, Material, Object, ObjectKind, Scene, Texture, primitives,
    };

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
                    mesh_source: "builtin:box".into(),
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
                    uv_offset: [0.0, 0.0],
                    uv_rotation_rad: 0.0,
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
                    uv_offset: [0.0, 0.0],
                    uv_rotation_rad: 0.0,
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

    /// Views with ever new environment maps keep at most a few on the GPU.
    #[test]
    fn environment_maps_on_the_gpu_are_bounded() {
        let mut renderer = match Renderer::new(Backend::Auto) {
            Ok(r) => r,
            Err(e) => panic!("the renderer tests need Vulkan or GL: {e}"),
        };
        let scene = Scene {
            objects: Vec::new(),
            lighting: Lighting::default(),
            background: [0.0; 3],
            intrinsics: Intrinsics::centred(8, 6, 6.0),
        };
        let gpu = renderer.upload(&scene).unwrap();
        let camera = Camera::look_at(scene.intrinsics, DVec3::ZERO, DVec3::X).unwrap();
        let options = RenderOptions {
            msaa: 1,
            ..Default::default()
        };
        for k in 0..20 {
            let map = scenes::EnvironmentMap::new(format!("m{k}"), 4, 2, vec![k as f32; 24]);
            let lighting = Lighting {
                environment: Some(scenes::Environment {
                    map: Arc::new(map.unwrap()),
                    intensity: 1.0,
                    rotation_deg: 0.0,
                }),
                ..Lighting::default()
            };
            let view = View {
                camera: &camera,
                lighting: &lighting,
                options: &options,
                object_transforms: None,
                visible: None,
                materials: &[],
            };
            let frame = renderer.render(&gpu, &view).unwrap();
            // Background only: every pixel shows map k (values above 1 saturate).
            let want = if k == 0 { 0 } else { 255 };
            assert!(frame.rgb.iter().all(|&c| c == want), "map {k}");
        }
        assert_eq!(renderer.environment.resident(), 8);
    }
}
