//! Procedural rooms (`recipe.procedural`): the geometry of a room, its furniture and the
//! target's support as pure functions of drawn parameters. Everything is a box ([`Piece`]):
//! one shared unit-box mesh per scene object, sized and placed per pair by its transform, so
//! a new room per pair changes transforms only and never re-uploads geometry.
//!
//! World frame: the floor top is z = 0 and the room is centred on the origin, its length along
//! x and its width along y. The dataset crate draws the parameters (`dataset/src/procedural/`).

mod furniture;
mod plan;
pub mod recipe;
pub mod styles;

use glam::{DVec3, Mat4, Quat, Vec3};

use crate::model::{Material, Mesh};
use crate::primitives::cuboid;

pub use furniture::{FurniturePlan, MAX_PARTS, furniture_parts};
pub use plan::{RoomGeometry, RoomPlan, ShapePlan, build_room};
pub use recipe::ProceduralRecipe;

/// A box in the world: centre, full size along its own axes, and a rotation about +Z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// Centre, world metres.
    pub center: DVec3,
    /// Full size along the box's own x, y, z, metres.
    pub size: DVec3,
    /// Rotation about +Z, degrees counter-clockwise seen from above.
    pub yaw_deg: f64,
}

impl Piece {
    /// A box of `size` centred at `center`, turned by `yaw_deg`.
    pub fn new(center: DVec3, size: DVec3, yaw_deg: f64) -> Self {
        Self {
            center,
            size,
            yaw_deg,
        }
    }

    /// Object-to-world transform of the unit box ([`unit_box`]) that makes this piece.
    pub fn transform(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            self.size.as_vec3(),
            Quat::from_rotation_z(self.yaw_deg.to_radians() as f32),
            self.center.as_vec3(),
        )
    }

    fn axes(&self) -> (DVec3, DVec3) {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        (DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0))
    }

    /// A world point in the box's own frame (origin at its centre).
    pub fn to_local(&self, p: DVec3) -> DVec3 {
        let (ax, ay) = self.axes();
        let d = p - self.center;
        DVec3::new(d.dot(ax), d.dot(ay), d.z)
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance(&self, p: DVec3) -> f64 {
        let q = self.to_local(p).abs() - self.size / 2.0;
        q.max(DVec3::ZERO).length()
    }

    /// Where a ray `origin + s·dir` (s ≥ 0) enters the box: `Some(0)` from inside, `None`
    /// when it misses (slab test in the box's frame).
    pub fn ray_entry(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let (ax, ay) = self.axes();
        let o = self.to_local(origin);
        let d = DVec3::new(dir.dot(ax), dir.dot(ay), dir.z);
        let h = self.size / 2.0;
        let (mut near, mut far) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k].abs() > h[k] {
                    return None;
                }
                continue;
            }
            let (a, b) = ((-h[k] - o[k]) / d[k], (h[k] - o[k]) / d[k]);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
            if near > far {
                return None;
            }
        }
        Some(near)
    }

    /// World axis-aligned bounds (min, max).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let (ax, ay) = self.axes();
        let h = self.size / 2.0;
        let ext = DVec3::new(
            (ax.x * h.x).abs() + (ay.x * h.y).abs(),
            (ax.y * h.x).abs() + (ay.y * h.y).abs(),
            h.z,
        );
        (self.center - ext, self.center + ext)
    }
}

/// An axis-aligned rectangle of the floor plan, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Minimum corner (x, y).
    pub min: [f64; 2],
    /// Maximum corner (x, y).
    pub max: [f64; 2],
}

impl Rect {
    /// Area, square metres.
    pub fn area(&self) -> f64 {
        (self.max[0] - self.min[0]) * (self.max[1] - self.min[1])
    }

    /// Whether (x, y) lies inside, at least `margin` from every side.
    pub fn contains(&self, x: f64, y: f64, margin: f64) -> bool {
        x >= self.min[0] + margin
            && x <= self.max[0] - margin
            && y >= self.min[1] + margin
            && y <= self.max[1] - margin
    }

    /// Whether two rectangles overlap (touching does not count).
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.min[0] < o.max[0]
            && o.min[0] < self.max[0]
            && self.min[1] < o.max[1]
            && o.min[1] < self.max[1]
    }

    /// The rectangle grown by `m` on every side.
    pub fn grown(&self, m: f64) -> Rect {
        Rect {
            min: [self.min[0] - m, self.min[1] - m],
            max: [self.max[0] + m, self.max[1] + m],
        }
    }

    /// The x-y footprint of world bounds.
    pub fn of_bounds(lo: DVec3, hi: DVec3) -> Rect {
        Rect {
            min: [lo.x, lo.y],
            max: [hi.x, hi.y],
        }
    }
}

/// A 1 m unit box centred at the origin whose UVs follow its own axes: faces across x map
/// (y, z), faces across y map (x, z), faces across z map (x, y), each over [0, 1] with v
/// pointing down. Scaled by a [`Piece`] transform, a texture with `uv_scale = [a / tile,
/// b / tile]` then repeats every `tile` metres on the faces spanning sides a and b (a wall's
/// length and height, a floor's length and width).
pub fn unit_box(material: Material) -> Mesh {
    let mut mesh = cuboid([1.0, 1.0, 1.0], material);
    for (k, uv) in mesh.uvs.iter_mut().enumerate() {
        let p = Vec3::from(mesh.positions[k]);
        let n = Vec3::from(mesh.normals[k]).abs();
        let (u, v) = if n.x > 0.5 {
            (p.y, p.z)
        } else if n.y > 0.5 {
            (p.x, p.z)
        } else {
            (p.x, p.y)
        };
        *uv = [u + 0.5, 0.5 - v];
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_measure_distance_rays_and_bounds() {
        let p = Piece::new(DVec3::new(1.0, 2.0, 0.5), DVec3::new(2.0, 0.2, 1.0), 90.0);
        // Turned 90°: 0.2 m along x, 2 m along y.
        let (lo, hi) = p.bounds();
        assert!((lo - DVec3::new(0.9, 1.0, 0.0)).length() < 1e-9, "{lo}");
        assert!((hi - DVec3::new(1.1, 3.0, 1.0)).length() < 1e-9, "{hi}");
        assert!(p.distance(DVec3::new(1.0, 2.5, 0.5)) == 0.0);
        assert!((p.distance(DVec3::new(1.6, 2.0, 0.5)) - 0.5).abs() < 1e-9);
        assert!((p.distance(DVec3::new(1.0, 4.0, 2.0)) - 2f64.sqrt()).abs() < 1e-9);
        let hit = p.ray_entry(DVec3::new(-1.0, 2.0, 0.5), DVec3::X).unwrap();
        assert!((hit - 1.9).abs() < 1e-9, "{hit}");
        assert_eq!(p.ray_entry(DVec3::new(-1.0, 2.0, 1.5), DVec3::X), None);
        assert_eq!(p.ray_entry(DVec3::new(1.0, 2.0, 0.5), DVec3::X), Some(0.0));
        // The transform maps the unit box onto the piece.
        let m = p.transform();
        let corner = m.transform_point3(Vec3::new(0.5, 0.5, 0.5)).as_dvec3();
        assert!(
            (corner - DVec3::new(0.9, 3.0, 1.0)).length() < 1e-6,
            "{corner}"
        );
    }

    #[test]
    fn unit_box_uvs_span_each_face_along_its_axes() {
        let m = unit_box(Material::default());
        for (k, uv) in m.uvs.iter().enumerate() {
            assert!((0.0..=1.0).contains(&uv[0]) && (0.0..=1.0).contains(&uv[1]));
            let [x, y, z] = m.positions[k];
            let n = m.normals[k];
            if n[1].abs() > 0.5 {
                assert_eq!(*uv, [x + 0.5, 0.5 - z]);
            } else if n[2].abs() > 0.5 {
                assert_eq!(*uv, [x + 0.5, 0.5 - y]);
            }
        }
    }
}
