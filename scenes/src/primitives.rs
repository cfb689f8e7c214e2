//! Procedural primitive meshes (boxes, planes) used for rooms, pedestals, markers and tests.

use crate::model::{Material, Mesh};

/// An axis-aligned box centred at the origin with the given full extents, outward normals,
/// 24 vertices (flat faces) and per-face UVs spanning [0, 1].
pub fn cuboid(size: [f32; 3], material: Material) -> Mesh {
    let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
    // Each face: normal, and two in-plane axes (u, v) with u × v = normal.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    let mut mesh = Mesh {
        material,
        ..Mesh::default()
    };
    for (n, u, v) in faces {
        let base = mesh.positions.len() as u32;
        for (su, sv) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p: [f32; 3] = std::array::from_fn(|k| (n[k] + su * u[k] + sv * v[k]) * h[k]);
            mesh.positions.push(p);
            mesh.normals.push(n);
            mesh.uvs.push([(su + 1.0) / 2.0, (1.0 - sv) / 2.0]);
            mesh.colors.push([1.0; 4]);
        }
        mesh.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    mesh
}

/// A rectangle in the XY plane centred at the origin, facing +Z, with UVs spanning [0, 1].
pub fn plane(width: f32, depth: f32, material: Material) -> Mesh {
    let (hx, hy) = (width / 2.0, depth / 2.0);
    Mesh {
        positions: vec![
            [-hx, -hy, 0.0],
            [hx, -hy, 0.0],
            [hx, hy, 0.0],
            [-hx, hy, 0.0],
        ],
        normals: vec![[0.0, 0.0, 1.0]; 4],
        uvs: vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        colors: vec![[1.0; 4]; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        material,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn cuboid_faces_wind_counter_clockwise_outward() {
        let m = cuboid([2.0, 4.0, 6.0], Material::default());
        for t in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(m.positions[t[k] as usize]));
            let face_normal = (b - a).cross(c - a).normalize();
            let centre = (a + b + c) / 3.0;
            assert!(face_normal.dot(Vec3::from(m.normals[t[0] as usize])) > 0.999);
            assert!(face_normal.dot(centre) > 0.0, "normal points outward");
        }
        let max = m
            .positions
            .iter()
            .fold(Vec3::ZERO, |acc, p| acc.max(Vec3::from(*p)));
        assert_eq!(max, Vec3::new(1.0, 2.0, 3.0));
    }
}
