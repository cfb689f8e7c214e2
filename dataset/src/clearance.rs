//! Analytic "is this camera inside or too close to geometry?" tests (no rendering).
//!
//! Placed objects (`ObjectKind::Item`) are tested against each mesh's world bounding box grown
//! by the margin (conservative: a camera near a concave object is rejected too). Room structure
//! (floors, walls, ceilings: boxes or planes, few triangles) is tested exactly: the camera must
//! be at least the margin away from every room triangle, and must not be behind a room surface
//! (inside a wall solid, or below a floor) — checked by casting six axis-aligned rays and
//! rejecting when the nearest room triangle along any of them is hit from its back side.

use glam::{DVec3, Mat4, Vec3};
use scenes::{ObjectKind, Scene};

/// Axis-aligned box in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: DVec3,
    /// Maximum corner.
    pub max: DVec3,
}

impl Aabb {
    /// Whether `p` lies within `margin` of the box (or inside it).
    pub fn near(&self, p: DVec3, margin: f64) -> bool {
        p.cmpge(self.min - DVec3::splat(margin)).all()
            && p.cmple(self.max + DVec3::splat(margin)).all()
    }

    /// The box scaled by `s` about `pivot`.
    pub fn scaled_about(&self, pivot: DVec3, s: f64) -> Self {
        Self {
            min: pivot + (self.min - pivot) * s,
            max: pivot + (self.max - pivot) * s,
        }
    }
}

/// World bounding box of one mesh under a transform, or `None` for an empty mesh.
pub fn mesh_bounds(positions: &[[f32; 3]], transform: &Mat4) -> Option<Aabb> {
    let mut acc: Option<(Vec3, Vec3)> = None;
    for p in positions {
        let w = transform.transform_point3(Vec3::from(*p));
        acc = Some(match acc {
            None => (w, w),
            Some((a, b)) => (a.min(w), b.max(w)),
        });
    }
    acc.map(|(a, b)| Aabb {
        min: a.as_dvec3(),
        max: b.as_dvec3(),
    })
}

/// The scene's obstacles, precomputed once per scene.
#[derive(Debug, Clone)]
pub struct Obstacles {
    /// (object index, world box) of every mesh of every placed object.
    item_boxes: Vec<(usize, Aabb)>,
    /// World triangles of the room structure, counter-clockwise front faces.
    room_triangles: Vec<[DVec3; 3]>,
}

/// Why a camera position is not clear.
#[derive(Debug, Clone, PartialEq)]
pub enum Blocked {
    /// Within the margin of (or inside) this object's bounding box.
    NearObject(usize),
    /// Within the margin of a room surface.
    NearRoomSurface,
    /// Behind a room surface (inside a wall, below a floor).
    BehindRoomSurface,
}

impl Obstacles {
    /// Collect the obstacles of a scene.
    pub fn new(scene: &Scene) -> Self {
        let mut item_boxes = Vec::new();
        let mut room_triangles = Vec::new();
        for (i, object) in scene.objects.iter().enumerate() {
            for mesh in &object.meshes {
                match object.kind {
                    ObjectKind::Item => {
                        if let Some(b) = mesh_bounds(&mesh.positions, &object.transform) {
                            item_boxes.push((i, b));
                        }
                    }
                    ObjectKind::Room => {
                        let world: Vec<DVec3> = mesh
                            .positions
                            .iter()
                            .map(|p| object.transform.transform_point3(Vec3::from(*p)).as_dvec3())
                            .collect();
                        // A mirroring transform flips the winding, hence the front side.
                        let flip = object.transform.determinant() < 0.0;
                        for t in mesh.indices.chunks_exact(3) {
                            let get = |k: u32| world.get(k as usize).copied();
                            if let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) {
                                room_triangles.push(if flip { [a, c, b] } else { [a, b, c] });
                            }
                        }
                    }
                }
            }
        }
        Self {
            item_boxes,
            room_triangles,
        }
    }

    /// Check that a camera centre is clear of all geometry. `scaled` optionally replaces one
    /// object's boxes by the same boxes scaled about a pivot: (object, pivot, scale).
    pub fn check(
        &self,
        p: DVec3,
        margin: f64,
        scaled: Option<(usize, DVec3, f64)>,
    ) -> Result<(), Blocked> {
        for &(object, b) in &self.item_boxes {
            let b = match scaled {
                Some((o, pivot, s)) if o == object => b.scaled_about(pivot, s),
                _ => b,
            };
            if b.near(p, margin) {
                return Err(Blocked::NearObject(object));
            }
        }
        if self
            .room_triangles
            .iter()
            .any(|t| point_triangle_distance(p, t) < margin)
        {
            return Err(Blocked::NearRoomSurface);
        }
        for dir in [
            DVec3::X,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::NEG_Z,
        ] {
            let mut nearest: Option<(f64, bool)> = None;
            for t in &self.room_triangles {
                if let Some(dist) = ray_triangle(p, dir, t)
                    && nearest.is_none_or(|(d, _)| dist < d)
                {
                    let normal = (t[1] - t[0]).cross(t[2] - t[0]);
                    nearest = Some((dist, normal.dot(dir) > 0.0));
                }
            }
            if let Some((_, true)) = nearest {
                return Err(Blocked::BehindRoomSurface);
            }
        }
        Ok(())
    }
}

/// Distance from `p` to a triangle (closest-point by Voronoi regions).
pub fn point_triangle_distance(p: DVec3, [a, b, c]: &[DVec3; 3]) -> f64 {
    let (ab, ac, ap) = (*b - *a, *c - *a, p - *a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length();
    }
    let bp = p - *b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (*a + ab * v)).length();
    }
    let cp = p - *c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (*a + ac * w)).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (*b + (*c - *b) * w)).length();
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (p - (*a + ab * v + ac * w)).length()
}

/// Distance along a unit ray to a triangle (either side), if hit (Möller–Trumbore).
pub fn ray_triangle(origin: DVec3, dir: DVec3, [a, b, c]: &[DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (*b - *a, *c - *a);
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - *a;
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = inv * dir.dot(q);
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = inv * e2.dot(q);
    (t > 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::primitives::cuboid;
    use scenes::{Lighting, Material, Object};
    use std::sync::Arc;

    fn scene() -> Scene {
        let object = |name: &str, kind, size: [f32; 3], at: Vec3| Object {
            name: name.into(),
            meshes: vec![Arc::new(cuboid(size, Material::default()))],
            transform: Mat4::from_translation(at),
            kind,
            mesh_source: name.into(),
        };
        Scene {
            objects: vec![
                // A 0.2 m thick wall at y = 2 and a floor slab with its top at z = 0.
                object(
                    "wall",
                    ObjectKind::Room,
                    [10.0, 0.2, 3.0],
                    Vec3::new(0.0, 2.0, 1.5),
                ),
                object(
                    "floor",
                    ObjectKind::Room,
                    [10.0, 4.0, 0.1],
                    Vec3::new(0.0, 0.0, -0.05),
                ),
                object(
                    "box",
                    ObjectKind::Item,
                    [1.0, 1.0, 1.0],
                    Vec3::new(3.0, 0.0, 0.5),
                ),
            ],
            lighting: Lighting::default(),
            background: [0.0; 3],
            intrinsics: scenes::Intrinsics::centred(8, 8, 8.0),
        }
    }

    #[test]
    fn cameras_near_or_inside_geometry_are_blocked() {
        let o = Obstacles::new(&scene());
        assert_eq!(o.check(DVec3::new(0.0, 0.0, 1.0), 0.1, None), Ok(()));
        assert_eq!(
            o.check(DVec3::new(0.0, 1.85, 1.0), 0.1, None),
            Err(Blocked::NearRoomSurface)
        );
        assert!(o.check(DVec3::new(0.0, 1.95, 1.0), 0.05, None).is_err());
        // Deep inside a thick wall: far from every face but behind them.
        let thick = Obstacles::new(&Scene {
            objects: vec![Object {
                name: "w".into(),
                meshes: vec![Arc::new(cuboid([4.0, 4.0, 4.0], Material::default()))],
                transform: Mat4::IDENTITY,
                kind: ObjectKind::Room,
                mesh_source: "wall".into(),
            }],
            ..scene()
        });
        assert_eq!(
            thick.check(DVec3::ZERO, 0.1, None),
            Err(Blocked::BehindRoomSurface)
        );
        assert_eq!(thick.check(DVec3::new(3.0, 0.0, 0.0), 0.1, None), Ok(()));
        // Inside the 5 cm floor slab, farther than the margin from its faces.
        assert_eq!(
            o.check(DVec3::new(0.0, 0.0, -0.025), 0.01, None),
            Err(Blocked::BehindRoomSurface)
        );
        // Below the building is open space (the floor then occludes the target instead).
        assert_eq!(o.check(DVec3::new(0.0, 0.0, -1.0), 0.1, None), Ok(()));
        assert_eq!(
            o.check(DVec3::new(3.0, 0.0, 1.05), 0.1, None),
            Err(Blocked::NearObject(2))
        );
        assert_eq!(o.check(DVec3::new(3.0, 0.0, 1.2), 0.1, None), Ok(()));
        // The same box scaled ×2 about its bottom centre reaches z = 2.
        let scaled = Some((2, DVec3::new(3.0, 0.0, 0.0), 2.0));
        assert_eq!(
            o.check(DVec3::new(3.0, 0.0, 1.2), 0.1, scaled),
            Err(Blocked::NearObject(2))
        );
    }

    #[test]
    fn point_triangle_distance_matches_hand_values() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!((point_triangle_distance(DVec3::new(0.2, 0.2, 0.5), &t) - 0.5).abs() < 1e-12);
        assert!((point_triangle_distance(DVec3::new(2.0, 0.0, 0.0), &t) - 1.0).abs() < 1e-12);
        assert!(
            (point_triangle_distance(DVec3::new(-1.0, -1.0, 0.0), &t) - 2f64.sqrt()).abs() < 1e-12
        );
        assert!(
            (point_triangle_distance(DVec3::new(1.0, 1.0, 0.0), &t) - 0.5f64.sqrt()).abs() < 1e-12
        );
        assert_eq!(
            ray_triangle(DVec3::new(0.2, 0.2, 1.0), DVec3::NEG_Z, &t),
            Some(1.0)
        );
        assert_eq!(ray_triangle(DVec3::new(0.2, 0.2, 1.0), DVec3::Z, &t), None);
    }
}
