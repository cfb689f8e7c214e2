//! A pre-render test for check 4 (`target_centre_hidden`) of procedural pairs: does the ray
//! through the pixel where the target centre projects meet the target's mesh at all?
//!
//! Why: a pool mesh's centre (the middle of its bounds) is often in the air — under a stool's
//! seat, beside a lamp's pole, inside a chair's frame — so from most directions the centre pixel
//! shows what lies behind the target, and the render-based check rejects the draw after two
//! full renders. Measured on `varied-rooms.json` (200 pairs at 320×240, seed 3): 551 of 1 293
//! draws failed check 4, each after rendering both views. When the ray misses every triangle
//! of the target, the centre pixel cannot show the target (nothing else can draw target ids),
//! so the draw is rejected before rendering. A hit proves nothing (something may stand in
//! front): those draws are rendered and checked as before.
//!
//! The ray test counts both faces of every triangle and accepts hits a hair outside a
//! triangle ([`EDGE_TOLERANCE`]), so it only rejects what the rasteriser would also reject;
//! either way every accepted pair still passes the render-based checks.

use std::sync::Arc;

use glam::{DMat4, DVec2, DVec3, Mat4};
use scenes::{Camera, Mesh};

/// Barycentric slack: a ray this close outside a triangle's edge (relative to the triangle)
/// still counts as a hit, so rounding never rejects a pixel the rasteriser covers.
pub const EDGE_TOLERANCE: f64 = 1e-4;

/// Whether the ray from `camera` through the centre of pixel `pixel` (already rounded to
/// the pixel grid, OpenCV: pixel (0, 0)'s centre at (0, 0)) meets any triangle of `meshes`
/// placed by `transform`, in front of the camera.
pub fn pixel_ray_hits(
    camera: &Camera,
    pixel: DVec2,
    meshes: &[Arc<Mesh>],
    transform: Mat4,
) -> bool {
    let i = &camera.intrinsics;
    let in_cam = DVec3::new((pixel.x - i.cx) / i.fx, (pixel.y - i.cy) / i.fy, 1.0);
    let origin = camera.position_world();
    let dir = camera.r_world_to_cam.transpose() * in_cam;
    let to_world = transform.as_dmat4();
    meshes.iter().any(|m| mesh_hit(&to_world, m, origin, dir))
}

fn mesh_hit(to_world: &DMat4, mesh: &Mesh, origin: DVec3, dir: DVec3) -> bool {
    let world: Vec<DVec3> = mesh
        .positions
        .iter()
        .map(|p| to_world.transform_point3(DVec3::from(p.map(f64::from))))
        .collect();
    mesh.indices.chunks_exact(3).any(|t| {
        let corner = |k: usize| world.get(t[k] as usize).copied();
        match (corner(0), corner(1), corner(2)) {
            (Some(a), Some(b), Some(c)) => triangle_hit(origin, dir, a, b, c),
            _ => false,
        }
    })
}

/// Möller–Trumbore, both faces, with [`EDGE_TOLERANCE`] on the barycentric coordinates.
fn triangle_hit(origin: DVec3, dir: DVec3, a: DVec3, b: DVec3, c: DVec3) -> bool {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return false;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(-EDGE_TOLERANCE..=1.0 + EDGE_TOLERANCE).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < -EDGE_TOLERANCE || u + v > 1.0 + EDGE_TOLERANCE {
        return false;
    }
    e2.dot(q) * inv > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::{Intrinsics, Material};

    /// A unit square in the plane x = 3 (y, z in 0..1), two triangles.
    fn square() -> Arc<Mesh> {
        Arc::new(Mesh {
            positions: vec![
                [3.0, 0.0, 0.0],
                [3.0, 1.0, 0.0],
                [3.0, 1.0, 1.0],
                [3.0, 0.0, 1.0],
            ],
            normals: vec![[-1.0, 0.0, 0.0]; 4],
            uvs: vec![[0.0, 0.0]; 4],
            colors: vec![[1.0; 4]; 4],
            indices: vec![0, 1, 2, 0, 2, 3],
            material: Material::default(),
        })
    }

    fn camera() -> Camera {
        let k = Intrinsics {
            width: 101,
            height: 101,
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
        };
        Camera::look_at(k, DVec3::new(0.0, 0.5, 0.5), DVec3::new(3.0, 0.5, 0.5)).unwrap()
    }

    #[test]
    fn rays_through_pixels_meet_the_square_only_where_it_is() {
        let cam = camera();
        let mesh = [square()];
        // The square spans ±0.5 m at 3 m: ±16.7 px about the centre pixel (50, 50).
        assert!(pixel_ray_hits(
            &cam,
            DVec2::new(50.0, 50.0),
            &mesh,
            Mat4::IDENTITY
        ));
        assert!(pixel_ray_hits(
            &cam,
            DVec2::new(66.0, 34.0),
            &mesh,
            Mat4::IDENTITY
        ));
        assert!(!pixel_ray_hits(
            &cam,
            DVec2::new(67.0, 50.0),
            &mesh,
            Mat4::IDENTITY
        ));
        assert!(!pixel_ray_hits(
            &cam,
            DVec2::new(50.0, 33.0),
            &mesh,
            Mat4::IDENTITY
        ));
        // Moved 0.6 m along +y (the camera's −x), the centre pixel misses and the left edge hits.
        let moved = Mat4::from_translation(glam::Vec3::new(0.0, 0.6, 0.0));
        assert!(!pixel_ray_hits(&cam, DVec2::new(50.0, 50.0), &mesh, moved));
        assert!(pixel_ray_hits(&cam, DVec2::new(30.0, 50.0), &mesh, moved));
        // Behind the camera: no hit (the ray looks away from it).
        let behind = Mat4::from_translation(glam::Vec3::new(-6.0, 0.0, 0.0));
        assert!(!pixel_ray_hits(&cam, DVec2::new(50.0, 50.0), &mesh, behind));
    }
}
