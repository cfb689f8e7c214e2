//! Sun shadow map: an orthographic light camera fitted to the visible objects, and the cache key
//! that decides when the map must be re-rendered.

use glam::{Mat4, Vec3};
use scenes::{Light, Lighting};

/// The sun that casts the shadow map: the first one in the list.
pub fn first_sun(lighting: &Lighting) -> Option<&Light> {
    lighting
        .lights
        .iter()
        .find(|l| matches!(l, Light::Sun { .. }))
}

/// Light view-projection (wgpu depth 0..1) and the world size of one shadow-map texel.
pub struct ShadowProjection {
    pub view_proj: Mat4,
    pub texel_world_size: f32,
}

/// Fit an orthographic light camera looking along `direction` around the given world boxes.
/// `None` when there is nothing to cast or receive shadows.
pub fn fit(direction: Vec3, boxes: &[(Vec3, Vec3)], map_size: u32) -> Option<ShadowProjection> {
    let (lo, hi) = boxes
        .iter()
        .copied()
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))?;
    let radius = ((hi - lo).length() / 2.0).max(1e-3);
    let forward = direction.normalize();
    let helper = if forward.cross(Vec3::Z).length() > 1e-3 {
        Vec3::Z
    } else {
        Vec3::X
    };
    let right = forward.cross(helper).normalize();
    let up = right.cross(forward);
    // Tight bounds of every box corner along the light's right, up and forward axes.
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for (a, b) in boxes {
        for k in 0..8 {
            let corner = Vec3::new(
                if k & 1 == 0 { a.x } else { b.x },
                if k & 2 == 0 { a.y } else { b.y },
                if k & 4 == 0 { a.z } else { b.z },
            );
            let p = Vec3::new(right.dot(corner), up.dot(corner), forward.dot(corner));
            min = min.min(p);
            max = max.max(p);
        }
    }
    // Small margins so surfaces exactly on the bounds stay inside the map.
    let margin = radius * 1e-3 + 1e-3;
    let (min, max) = (min - Vec3::splat(margin), max + Vec3::splat(margin));
    let scale = Vec3::new(2.0, 2.0, 1.0) / (max - min);
    // x_ndc, y_ndc ∈ [−1, 1] across the bounds; depth ∈ [0, 1] increasing along the light.
    let rows = [
        (right * scale.x).extend(-min.x * scale.x - 1.0),
        (up * scale.y).extend(-min.y * scale.y - 1.0),
        (forward * scale.z).extend(-min.z * scale.z),
        glam::Vec4::W,
    ];
    let view_proj = Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose();
    let extent = (max.x - min.x).max(max.y - min.y);
    Some(ShadowProjection {
        view_proj,
        texel_world_size: extent / map_size as f32,
    })
}
/// Transform an object's local box to a world-space axis-aligned box.
pub fn world_box(transform: &Mat4, (lo, hi): (Vec3, Vec3)) -> (Vec3, Vec3) {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for k in 0..8 {
        let corner = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let p = transform.transform_point3(corner);
        min = min.min(p);
        max = max.max(p);
    }
    (min, max)
}

/// Everything the shadow map depends on, as raw bits (exact comparison, no float tolerance).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ShadowKey(pub Vec<u32>);

impl ShadowKey {
    pub fn push_f32s(&mut self, values: &[f32]) {
        self.0.extend(values.iter().map(|v| v.to_bits()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_box_corner_lands_inside_the_light_frustum() {
        let boxes = [
            (Vec3::new(-5.0, -2.0, 0.0), Vec3::new(5.0, 2.0, 3.0)),
            (Vec3::splat(-1.0), Vec3::splat(1.0)),
        ];
        for dir in [
            Vec3::new(-0.4, 0.3, -0.87),
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -0.1),
        ] {
            let fit = fit(dir, &boxes, 1024).unwrap();
            for k in 0..8 {
                let (a, b) = boxes[0];
                let c = Vec3::new(
                    if k & 1 == 0 { a.x } else { b.x },
                    if k & 2 == 0 { a.y } else { b.y },
                    if k & 4 == 0 { a.z } else { b.z },
                );
                let p = fit.view_proj.project_point3(c);
                assert!(
                    p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z),
                    "{p} for {dir}"
                );
            }
            // A point further along the light direction is deeper in the map.
            let near = fit.view_proj.project_point3(Vec3::ZERO).z;
            let far = fit.view_proj.project_point3(dir.normalize() * 0.5).z;
            assert!(far > near);
        }
    }
}
