//! Shared helpers of the renderer tests: every test runs on each backend present.
#![allow(dead_code)] // each test file uses a different subset of the helpers

use std::sync::Arc;

use glam::{DMat3, DVec2, DVec3, Mat4, Vec3};
use renderer::{Backend, Error, Frame, RenderOptions, Renderer, View};
use scenes::{Camera, Intrinsics, Lighting, Material, Mesh, Object, ObjectKind, Scene};

/// One renderer per backend present. A backend is skipped (with a note) only when it has no
/// adapter; having none at all is a failure, so the tests can never pass vacuously.
pub fn renderers() -> Vec<(Backend, Renderer)> {
    let mut out = Vec::new();
    for backend in [Backend::Vulkan, Backend::Gl] {
        match Renderer::new(backend) {
            Ok(r) => {
                eprintln!("testing on {backend:?}: {:?}", r.adapter());
                out.push((backend, r));
            }
            Err(Error::NoAdapter) => {
                eprintln!("note: no {backend:?} adapter on this machine; skipping that backend")
            }
            Err(e) => panic!("{backend:?}: renderer creation failed: {e}"),
        }
    }
    assert!(!out.is_empty(), "neither Vulkan nor GL is available");
    out
}

/// A scene from (name, mesh, transform) triples.
pub fn scene(objects: Vec<(&str, Mesh, Mat4)>, lighting: Lighting, background: [f32; 3]) -> Scene {
    Scene {
        objects: objects
            .into_iter()
            .map(|(name, mesh, transform)| Object {
                name: name.to_owned(),
                meshes: vec![Arc::new(mesh)],
                transform,
                kind: ObjectKind::Item,
                mesh_source: name.to_owned(),
            })
            .collect(),
        lighting,
        background,
        intrinsics: Intrinsics::centred(160, 120, 150.0),
    }
}

/// A linear colour value as the 8-bit sRGB the colour pass stores (the standard transfer curve).
pub fn srgb(linear: f32) -> u8 {
    let c = if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Flat-coloured material (dielectric).
pub fn colored(rgb: [f32; 3]) -> Material {
    Material {
        base_color: [rgb[0], rgb[1], rgb[2], 1.0],
        ..Material::default()
    }
}

/// A view of `scene` with its own lighting and transforms, every object visible, no overrides.
pub fn scene_view<'a>(
    camera: &'a Camera,
    scene: &'a Scene,
    options: &'a RenderOptions,
) -> View<'a> {
    View {
        camera,
        lighting: &scene.lighting,
        options,
        object_transforms: None,
        visible: None,
        materials: &[],
    }
}

/// Render with default lighting of the scene and the given options.
pub fn render(
    renderer: &mut Renderer,
    gpu: &renderer::GpuScene,
    scene: &Scene,
    camera: &Camera,
    options: &RenderOptions,
) -> Frame {
    let view = scene_view(camera, scene, options);
    renderer
        .render(gpu, &view)
        .unwrap_or_else(|e| panic!("render failed: {e}"))
}

/// Ray direction in the world for pixel centre (u, v) (not normalised: camera z component = 1).
pub fn pixel_ray_world(camera: &Camera, u: f64, v: f64) -> DVec3 {
    let i = &camera.intrinsics;
    let d_cam = DVec3::new((u - i.cx) / i.fx, (v - i.cy) / i.fy, 1.0);
    camera.r_world_to_cam.transpose() * d_cam
}

/// Camera-frame z where the ray of pixel (u, v) meets the plane n·p = c, if in front.
pub fn plane_depth(camera: &Camera, u: f64, v: f64, n: DVec3, c: f64) -> Option<f64> {
    let d = pixel_ray_world(camera, u, v);
    let eye = camera.position_world();
    let denom = n.dot(d);
    if denom.abs() < 1e-12 {
        return None;
    }
    let s = (c - n.dot(eye)) / denom;
    (s > 0.0).then_some(s)
}

/// Convex hull (counter-clockwise in a y-up sense is irrelevant: we use |cross| signs) of points.
pub fn convex_hull(mut points: Vec<DVec2>) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut lower: Vec<DVec2> = Vec::new();
    for &p in &points {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<DVec2> = Vec::new();
    for &p in points.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Signed distance of `p` to a convex polygon given counter-clockwise (positive inside).
pub fn signed_distance_inside(hull: &[DVec2], p: DVec2) -> f64 {
    let mut d = f64::INFINITY;
    for k in 0..hull.len() {
        let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
        let edge = b - a;
        let inside = edge.perp_dot(p - a) / edge.length();
        d = d.min(inside);
    }
    d
}

/// World corners of a box of full `size` under `transform`.
pub fn box_corners(size: [f32; 3], transform: Mat4) -> Vec<DVec3> {
    let h = Vec3::from(size) / 2.0;
    (0..8)
        .map(|k| {
            let c = Vec3::new(
                if k & 1 == 0 { -h.x } else { h.x },
                if k & 2 == 0 { -h.y } else { h.y },
                if k & 4 == 0 { -h.z } else { h.z },
            );
            transform.transform_point3(c).as_dvec3()
        })
        .collect()
}

/// A pure rotation about Z.
pub fn rot_z(degrees: f64) -> DMat3 {
    DMat3::from_rotation_z(degrees.to_radians())
}

/// Pixel index of (u, v).
pub fn at(frame: &Frame, u: u32, v: u32) -> usize {
    frame.index(u, v)
}
