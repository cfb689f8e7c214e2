//! The uniform blocks of `scene.wgsl` as `#[repr(C)]` structs, written to the GPU with
//! `bytemuck`. Each struct lists the WGSL struct's fields in the same order with the same
//! sizes; every field is a `vec4` or a `mat4x4` (16-byte aligned in the uniform address space),
//! so neither side has implicit padding. The tests pin every offset to the WGSL layout.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use scenes::{Camera, Light, Lighting};

use crate::projection;
use crate::shadow::first_sun;

/// Lights a frame can hold (`MAX_LIGHTS` in the shader).
pub const MAX_LIGHTS: usize = 16;

/// Byte size of the `Frame` uniform block.
pub const FRAME_UNIFORM_SIZE: u64 = size_of::<FrameUniforms>() as u64;
/// Byte size of the `EnvironmentLight` uniform block.
pub const ENVIRONMENT_UNIFORM_SIZE: u64 = size_of::<EnvironmentUniforms>() as u64;
/// Byte size of one `Object` uniform block.
pub const OBJECT_UNIFORM_SIZE: u64 = size_of::<ObjectUniforms>() as u64;
/// Byte size of one `Material` uniform block.
pub const MATERIAL_UNIFORM_SIZE: u64 = size_of::<MaterialUniforms>() as u64;

/// WGSL `Light`: one light of the frame in renderer units.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LightUniforms {
    /// x: kind (0 sun, 1 point, 2 spot), y: cos(inner angle), z: cos(outer angle), w: range in
    /// metres (0: unlimited).
    pub kind: [f32; 4],
    /// World position (w = 1); zero for suns.
    pub position: [f32; 4],
    /// Unit travel direction (sun) or axis (spot), w = 0; +z for point lights.
    pub direction: [f32; 4],
    /// Linear colour × intensity × π, w = 0.
    pub radiance: [f32; 4],
}

/// WGSL `Frame`: camera, shadow and lights of one view.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FrameUniforms {
    /// Camera (OpenCV axes) → clip space, columns.
    pub projection: [[f32; 4]; 4],
    /// World → shadow map clip space, columns.
    pub shadow_view_proj: [[f32; 4]; 4],
    /// Camera centre in world coordinates (w = 1).
    pub camera_position: [f32; 4],
    /// Ambient radiance (w = 0).
    pub ambient: [f32; 4],
    /// x: shadows on (1/0), y: PCF radius in texels, z: 1 / map size, w: normal offset (m).
    pub shadow: [f32; 4],
    /// x: light count, y: index of the shadow-casting sun (or `u32::MAX`), z: number of suns.
    pub counts: [u32; 4],
    /// Suns first (the shadow-casting one at 0), then point and spot lights; unused slots zero.
    pub lights: [LightUniforms; MAX_LIGHTS],
}

/// WGSL `EnvironmentLight`: the environment map's lighting and the camera rays of its
/// background, per view.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct EnvironmentUniforms {
    /// Diffuse spherical-harmonic coefficients × intensity (rgb, w = 0), in the map's frame,
    /// `scenes::environment::sh_basis` order.
    pub sh: [[f32; 4]; 9],
    /// x, y: cos and sin of −rotation (world → map frame about +Z), z: intensity.
    pub rotation: [f32; 4],
    /// 1/fx, 1/fy, cx, cy of the camera: pixel → camera ray.
    pub inverse_intrinsics: [f32; 4],
    /// Camera (OpenCV axes) → world rotation, columns (w = 0; the last column is unused).
    pub camera_to_world: [[f32; 4]; 4],
}

impl EnvironmentUniforms {
    /// The block of `environment` seen from `camera`.
    pub fn new(camera: &Camera, environment: &scenes::Environment) -> Self {
        let mut block = Self::zeroed();
        let k = environment.intensity;
        for (slot, c) in block.sh.iter_mut().zip(environment.map.diffuse_sh()) {
            *slot = [c[0] * k, c[1] * k, c[2] * k, 0.0];
        }
        let (s, c) = (-environment.rotation_deg.to_radians()).sin_cos();
        block.rotation = [c, s, k, 0.0];
        let i = &camera.intrinsics;
        block.inverse_intrinsics = [
            (1.0 / i.fx) as f32,
            (1.0 / i.fy) as f32,
            i.cx as f32,
            i.cy as f32,
        ];
        let r = camera.r_world_to_cam.transpose().as_mat3();
        block.camera_to_world = Mat4::from_mat3(r).to_cols_array_2d();
        block
    }
}

/// WGSL `Object`: one object's transforms and instance id.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct ObjectUniforms {
    /// Object → world, columns.
    pub model: [[f32; 4]; 4],
    /// Object → camera (OpenCV axes), composed in f64 on the CPU for depth precision.
    pub model_view: [[f32; 4]; 4],
    /// Normal matrix (inverse transpose of `model`), columns.
    pub normal: [[f32; 4]; 4],
    /// x: instance id (object index + 1).
    pub id: [u32; 4],
}

/// WGSL `Material`: the constant factors of one material.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MaterialUniforms {
    /// Linear RGBA base colour, multiplied by the base texture.
    pub base_color: [f32; 4],
    /// x: metallic, y: perceptual roughness, z: double-sided (1/0), w: sine of the UV turn
    /// (applied after the scale and before the offset; 0 = unturned).
    pub params: [f32; 4],
    /// xy: UV scale (per-view overrides tile textures; 1 = unchanged); zw: UV offset, added
    /// after the scale and the rotation (0 = unchanged).
    pub uv_transform: [f32; 4],
    /// rgb: emitted light (renderer units), multiplied by the emissive texture; w: cosine of
    /// the UV turn minus 1 (0 = unturned), so an unturned material's block is what it was
    /// before turns existed.
    pub emissive: [f32; 4],
}

/// How a material's texture coordinates are transformed before sampling:
/// `(u, v) → R(rotation) · (scale ⊙ (u, v)) + offset`, with
/// `R(a) · (x, y) = (x cos a − y sin a, x sin a + y cos a)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvTransform {
    /// Per-axis factor (tiles a repeating texture); `[1, 1]` = unchanged.
    pub scale: [f32; 2],
    /// Turn of the scaled coordinates about the texture's origin, radians; 0 = unchanged.
    pub rotation_rad: f32,
    /// Added last (where the repeats start), in repeats; `[0, 0]` = unchanged.
    pub offset: [f32; 2],
}

impl UvTransform {
    /// The mesh's own coordinates.
    pub const IDENTITY: Self = Self {
        scale: [1.0, 1.0],
        rotation_rad: 0.0,
        offset: [0.0, 0.0],
    };
}

impl MaterialUniforms {
    /// A material block from its factors and its texture-coordinate transform.
    pub fn new(
        base_color: [f32; 4],
        metallic: f32,
        roughness: f32,
        double_sided: bool,
        uv: UvTransform,
        emissive: [f32; 3],
    ) -> Self {
        Self {
            base_color,
            params: [
                metallic,
                roughness,
                if double_sided { 1.0 } else { 0.0 },
                uv.rotation_rad.sin(),
            ],
            uv_transform: [uv.scale[0], uv.scale[1], uv.offset[0], uv.offset[1]],
            emissive: [
                emissive[0],
                emissive[1],
                emissive[2],
                uv.rotation_rad.cos() - 1.0,
            ],
        }
    }
}

impl ObjectUniforms {
    /// The block of object `index` drawn with `model` seen from `camera`.
    pub fn new(camera: &Camera, model: &Mat4, index: usize) -> Self {
        let model_view = projection::model_view(camera, model).as_mat4();
        let normal = if model.determinant().abs() > 1e-20 {
            model.inverse().transpose()
        } else {
            *model
        };
        Self {
            model: model.to_cols_array_2d(),
            model_view: model_view.to_cols_array_2d(),
            normal: normal.to_cols_array_2d(),
            id: [index as u32 + 1, 0, 0, 0],
        }
    }
}

impl LightUniforms {
    /// One light (with its range, if any) in shader units.
    fn new(light: &Light, range: Option<f32>) -> Self {
        let (kind, position, direction, color, intensity, cos_inner, cos_outer) = match *light {
            Light::Sun {
                direction,
                color,
                intensity,
                ..
            } => (
                0.0,
                Vec3::ZERO,
                direction.normalize(),
                color,
                intensity,
                0.0,
                0.0,
            ),
            Light::Point {
                position,
                color,
                intensity,
            } => (1.0, position, Vec3::Z, color, intensity, 0.0, 0.0),
            Light::Spot {
                position,
                direction,
                color,
                intensity,
                inner_angle,
                outer_angle,
            } => {
                let (ci, co) = (inner_angle.cos(), outer_angle.cos());
                // smoothstep needs edge0 < edge1; a degenerate cone becomes a hard edge.
                let co = if co >= ci { ci - 1e-4 } else { co };
                (
                    2.0,
                    position,
                    direction.normalize(),
                    color,
                    intensity,
                    ci,
                    co,
                )
            }
        };
        let pi = std::f32::consts::PI;
        Self {
            kind: [kind, cos_inner, cos_outer, range.unwrap_or(0.0)],
            position: position.extend(1.0).to_array(),
            direction: direction.extend(0.0).to_array(),
            radiance: [
                color[0] * intensity * pi,
                color[1] * intensity * pi,
                color[2] * intensity * pi,
                0.0,
            ],
        }
    }
}

/// What the frame block needs to know about the sun shadow map.
pub struct ShadowInputs {
    /// Whether this frame samples the map.
    pub on: bool,
    /// World → shadow map clip space.
    pub view_proj: Mat4,
    /// World size of one shadow-map texel.
    pub texel_world_size: f32,
    /// Map side in texels.
    pub map_size: u32,
}

impl FrameUniforms {
    /// The frame block of a view: `lighting` seen from `camera`, shadows as `shadow` says.
    pub fn new(camera: &Camera, lighting: &Lighting, shadow: &ShadowInputs) -> Self {
        let mut block = Self::zeroed();
        block.projection = projection::projection(camera).as_mat4().to_cols_array_2d();
        block.shadow_view_proj = shadow.view_proj.to_cols_array_2d();
        block.camera_position = camera.position_world().as_vec3().extend(1.0).to_array();
        let a = lighting.ambient;
        block.ambient = [a[0], a[1], a[2], 0.0];
        let softness = match first_sun(lighting) {
            Some(Light::Sun { softness, .. }) => softness.max(0.0),
            _ => 0.0,
        };
        // Normal offset grows with the PCF radius: wider kernels reach further across the surface.
        block.shadow = [
            if shadow.on { 1.0 } else { 0.0 },
            softness,
            1.0 / shadow.map_size as f32,
            shadow.texel_world_size * (1.5 + softness),
        ];
        // Suns first (the shader has one loop per kind); the first sun is the shadow caster.
        let is_sun = |l: &(&Light, Option<f32>)| matches!(l.0, Light::Sun { .. });
        let suns = lighting.all_lights().filter(is_sun).count();
        let ordered = lighting
            .all_lights()
            .filter(is_sun)
            .chain(lighting.all_lights().filter(|l| !is_sun(l)));
        let mut count = 0usize;
        for (slot, (light, range)) in block.lights.iter_mut().zip(ordered) {
            *slot = LightUniforms::new(light, range);
            count += 1;
        }
        let shadow_index = if shadow.on && suns > 0 { 0 } else { u32::MAX };
        block.counts = [count as u32, shadow_index, suns as u32, 0];
        block
    }
}

#[cfg(test)]
mod tests {
    use std::mem::{offset_of, size_of};

    use super::*;

    // Offsets and sizes below are the WGSL uniform layout of `scene.wgsl`: vec4<f32> and
    // vec4<u32> are 16 bytes at 16-byte alignment, mat4x4<f32> 64 bytes at 16, an array of
    // structs strides by the element size rounded up to 16.

    #[test]
    fn light_matches_wgsl() {
        assert_eq!(size_of::<LightUniforms>(), 64);
        assert_eq!(offset_of!(LightUniforms, kind), 0);
        assert_eq!(offset_of!(LightUniforms, position), 16);
        assert_eq!(offset_of!(LightUniforms, direction), 32);
        assert_eq!(offset_of!(LightUniforms, radiance), 48);
    }

    #[test]
    fn frame_matches_wgsl() {
        assert_eq!(size_of::<FrameUniforms>(), 192 + 16 * 64);
        assert_eq!(FRAME_UNIFORM_SIZE, 1216);
        assert_eq!(offset_of!(FrameUniforms, projection), 0);
        assert_eq!(offset_of!(FrameUniforms, shadow_view_proj), 64);
        assert_eq!(offset_of!(FrameUniforms, camera_position), 128);
        assert_eq!(offset_of!(FrameUniforms, ambient), 144);
        assert_eq!(offset_of!(FrameUniforms, shadow), 160);
        assert_eq!(offset_of!(FrameUniforms, counts), 176);
        assert_eq!(offset_of!(FrameUniforms, lights), 192);
    }

    #[test]
    fn environment_matches_wgsl() {
        assert_eq!(size_of::<EnvironmentUniforms>(), 9 * 16 + 32 + 64);
        assert_eq!(ENVIRONMENT_UNIFORM_SIZE, 240);
        assert_eq!(offset_of!(EnvironmentUniforms, sh), 0);
        assert_eq!(offset_of!(EnvironmentUniforms, rotation), 144);
        assert_eq!(offset_of!(EnvironmentUniforms, inverse_intrinsics), 160);
        assert_eq!(offset_of!(EnvironmentUniforms, camera_to_world), 176);
    }

    #[test]
    fn object_matches_wgsl() {
        assert_eq!(size_of::<ObjectUniforms>(), 208);
        assert_eq!(OBJECT_UNIFORM_SIZE, 208);
        assert_eq!(offset_of!(ObjectUniforms, model), 0);
        assert_eq!(offset_of!(ObjectUniforms, model_view), 64);
        assert_eq!(offset_of!(ObjectUniforms, normal), 128);
        assert_eq!(offset_of!(ObjectUniforms, id), 192);
    }

    #[test]
    fn material_matches_wgsl() {
        assert_eq!(size_of::<MaterialUniforms>(), 64);
        assert_eq!(MATERIAL_UNIFORM_SIZE, 64);
        assert_eq!(offset_of!(MaterialUniforms, base_color), 0);
        assert_eq!(offset_of!(MaterialUniforms, params), 16);
        assert_eq!(offset_of!(MaterialUniforms, uv_transform), 32);
        assert_eq!(offset_of!(MaterialUniforms, emissive), 48);
    }

    /// The shader's light array has room for exactly the lights the renderer accepts.
    #[test]
    fn max_lights_matches_wgsl() {
        let source = include_str!("shaders/scene.wgsl");
        assert!(source.contains(&format!("const MAX_LIGHTS: u32 = {MAX_LIGHTS}u;")));
    }
}
