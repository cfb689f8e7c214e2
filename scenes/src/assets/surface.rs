//! Closed parametric surfaces used by the procedural assets: star-shaped "shells" (a sphere
//! deformed by a function) and surfaces of revolution. Both share pole and seam vertices, so
//! each surface is watertight; both are wound counter-clockwise seen from outside.

use std::f32::consts::PI;

use glam::Vec3;

use crate::mesh_util::compute_normals;
use crate::model::{Material, Mesh};

/// A closed shell: `point(theta, phi)` gives the surface point for longitude `theta` ∈ [0, 2π)
/// around +Z and colatitude `phi` ∈ [0, π] (0 = top pole). `segments` longitudes, `rings`
/// latitude bands.
pub fn shell(
    segments: usize,
    rings: usize,
    material: Material,
    point: impl Fn(f32, f32) -> Vec3,
) -> Mesh {
    let mut positions = vec![point(0.0, 0.0)];
    for r in 1..rings {
        let phi = PI * r as f32 / rings as f32;
        for s in 0..segments {
            positions.push(point(2.0 * PI * s as f32 / segments as f32, phi));
        }
    }
    positions.push(point(0.0, PI));
    let ring_rows = rings - 1;
    let profile_index = |row: usize, s: usize| (1 + row * segments + s % segments) as u32;
    let bottom = positions.len() as u32 - 1;
    let mut indices = Vec::new();
    for s in 0..segments {
        indices.extend([0, profile_index(0, s), profile_index(0, s + 1)]);
        indices.extend([
            bottom,
            profile_index(ring_rows - 1, s + 1),
            profile_index(ring_rows - 1, s),
        ]);
    }
    for row in 0..ring_rows - 1 {
        for s in 0..segments {
            let (a, b) = (profile_index(row, s), profile_index(row, s + 1));
            let (c, d) = (profile_index(row + 1, s), profile_index(row + 1, s + 1));
            indices.extend([a, c, d, a, d, b]);
        }
    }
    finish(
        positions.iter().map(|p| p.to_array()).collect(),
        indices,
        material,
    )
}

/// A closed surface of revolution about +Z: `profile` is a list of (radius, z) points whose
/// first and last points lie on the axis (radius 0); `segments` copies around the axis.
pub fn revolve(profile: &[(f32, f32)], segments: usize, material: Material) -> Mesh {
    let inner = &profile[1..profile.len() - 1];
    let (first, last) = (profile[0], profile[profile.len() - 1]);
    let mut positions = vec![[0.0, 0.0, first.1]];
    for &(r, z) in inner {
        for s in 0..segments {
            let a = 2.0 * PI * s as f32 / segments as f32;
            positions.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    positions.push([0.0, 0.0, last.1]);
    let idx = |row: usize, s: usize| (1 + row * segments + s % segments) as u32;
    let end = positions.len() as u32 - 1;
    let rows = inner.len();
    let mut indices = Vec::new();
    for s in 0..segments {
        indices.extend([0, idx(0, s + 1), idx(0, s)]);
        indices.extend([end, idx(rows - 1, s), idx(rows - 1, s + 1)]);
    }
    for row in 0..rows - 1 {
        for s in 0..segments {
            let (a, b) = (idx(row, s), idx(row, s + 1));
            let (c, d) = (idx(row + 1, s), idx(row + 1, s + 1));
            indices.extend([a, b, d, a, d, c]);
        }
    }
    finish(positions, indices, material)
}

/// Orient outward (positive signed volume), compute smooth normals, fill default attributes.
fn finish(positions: Vec<[f32; 3]>, mut indices: Vec<u32>, material: Material) -> Mesh {
    if signed_volume(&positions, &indices) < 0.0 {
        crate::mesh_util::reverse_winding(&mut indices);
    }
    let normals = compute_normals(&positions, &indices);
    let n = positions.len();
    Mesh {
        positions,
        normals,
        uvs: vec![[0.0; 2]; n],
        colors: vec![[1.0; 4]; n],
        indices,
        material,
    }
}

/// Signed volume enclosed by a triangle list (positive when wound outward).
pub fn signed_volume(positions: &[[f32; 3]], indices: &[u32]) -> f32 {
    indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from(positions[i as usize]));
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}
