//! Closed building blocks for the real-size built-in objects, with smooth normals and UVs:
//! lofts through rings of points, either between two poles (lathe solids, rounded boxes, capped
//! tubes) or closed on themselves (rings such as hoops, bands and lamp shades).
//!
//! Every block shares its seam and pole vertices, so each one is watertight by index (every
//! edge used by exactly two triangles, once in each direction) and is wound outward (positive
//! signed volume). Sharp-looking edges come from tightly spaced extra rings ("support loops"),
//! never from split vertices, so the index topology stays closed.
//!
//! UVs are in metres: `u` runs along each ring, mirrored half-way round (`u = min(L, P − L)` for
//! arc length `L` of a ring of perimeter `P`) so the shared seam needs no split vertices; `v`
//! is the arc length from the first pole (or the first ring) along each column.

use std::f32::consts::{FRAC_PI_2, TAU};

use glam::{Mat4, Vec3};

use super::surface::signed_volume;
use crate::mesh_util::{bake_transform, compute_normals, reverse_winding};
use crate::model::{Material, Mesh};

/// A loop of points around a solid; all rings of one loft have the same number of points.
pub type Ring = Vec<Vec3>;

/// A closed solid through `rings` between a `bottom` and a `top` pole.
pub fn capped_loft(bottom: Vec3, rings: &[Ring], top: Vec3, material: Material) -> Mesh {
    let n = rings[0].len();
    debug_assert!(rings.iter().all(|r| r.len() == n) && n >= 3);
    let mut positions = vec![bottom];
    positions.extend(rings.iter().flatten().copied());
    positions.push(top);
    let idx = |row: usize, s: usize| (1 + row * n + s % n) as u32;
    let end = positions.len() as u32 - 1;
    let rows = rings.len();
    let mut indices = Vec::new();
    for s in 0..n {
        indices.extend([0, idx(0, s + 1), idx(0, s)]);
        indices.extend([end, idx(rows - 1, s), idx(rows - 1, s + 1)]);
    }
    for row in 0..rows - 1 {
        band(&mut indices, n, idx(row, 0), idx(row + 1, 0));
    }

    let mut uvs = vec![[0.0, 0.0]];
    let columns = column_lengths(std::iter::once(&vec![bottom; n]).chain(rings));
    for (row, ring) in rings.iter().enumerate() {
        let u = mirrored_arc(ring);
        uvs.extend((0..n).map(|s| [u[s], columns[row + 1][s]]));
    }
    let last = &rings[rows - 1];
    let v_top = (0..n)
        .map(|s| columns[rows][s] + (top - last[s]).length())
        .sum::<f32>()
        / n as f32;
    uvs.push([0.0, v_top]);
    finish(positions, indices, uvs, material)
}

/// A closed solid of torus topology: `rings` joined in order and the last back to the first.
pub fn ring_loft(rings: &[Ring], material: Material) -> Mesh {
    let n = rings[0].len();
    let rows = rings.len();
    debug_assert!(rings.iter().all(|r| r.len() == n) && n >= 3 && rows >= 3);
    let positions: Vec<Vec3> = rings.iter().flatten().copied().collect();
    let mut indices = Vec::new();
    for row in 0..rows {
        band(
            &mut indices,
            n,
            (row * n) as u32,
            ((row + 1) % rows * n) as u32,
        );
    }
    // v: arc length along each column, mirrored like u so the closing seam needs no split.
    let mut closed: Vec<&Ring> = rings.iter().collect();
    closed.push(&rings[0]);
    let columns = column_lengths(closed.into_iter());
    let mut uvs = Vec::with_capacity(positions.len());
    for (row, ring) in rings.iter().enumerate() {
        let u = mirrored_arc(ring);
        for s in 0..n {
            let (v, total) = (columns[row][s], columns[rows][s]);
            uvs.push([u[s], v.min(total - v)]);
        }
    }
    finish(positions, indices, uvs, material)
}

/// Quads between two consecutive rings of `n` points starting at indices `a0` and `b0`.
fn band(indices: &mut Vec<u32>, n: usize, a0: u32, b0: u32) {
    for s in 0..n {
        let next = ((s + 1) % n) as u32;
        let (a, b) = (a0 + s as u32, a0 + next);
        let (c, d) = (b0 + s as u32, b0 + next);
        indices.extend([a, b, d, a, d, c]);
    }
}

/// Mirrored arc length of every point of a closed ring (see the module docs).
fn mirrored_arc(ring: &[Vec3]) -> Vec<f32> {
    let mut along = vec![0.0];
    for s in 1..ring.len() {
        along.push(along[s - 1] + (ring[s] - ring[s - 1]).length());
    }
    let perimeter = along[ring.len() - 1] + (ring[0] - ring[ring.len() - 1]).length();
    along.iter().map(|l| l.min(perimeter - l)).collect()
}

/// Cumulative arc length down each column of consecutive rings: `out[row][s]`.
fn column_lengths<'a>(rings: impl Iterator<Item = &'a Ring>) -> Vec<Vec<f32>> {
    let mut out: Vec<Vec<f32>> = Vec::new();
    let mut previous: Option<&Ring> = None;
    for ring in rings {
        let row = match (previous, out.last()) {
            (Some(p), Some(acc)) => (0..ring.len())
                .map(|s| acc[s] + (ring[s] - p[s]).length())
                .collect(),
            _ => vec![0.0; ring.len()],
        };
        out.push(row);
        previous = Some(ring);
    }
    out
}

/// Orient outward (positive signed volume), add smooth normals and white vertex colours.
fn finish(positions: Vec<Vec3>, mut indices: Vec<u32>, uvs: Vec<[f32; 2]>, m: Material) -> Mesh {
    let positions: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
    if signed_volume(&positions, &indices) < 0.0 {
        reverse_winding(&mut indices);
    }
    let normals = compute_normals(&positions, &indices);
    let n = positions.len();
    Mesh {
        positions,
        normals,
        uvs,
        colors: vec![[1.0; 4]; n],
        indices,
        material: m,
    }
}

/// `n` points on a circle about `centre` in the plane spanned by unit vectors `e1`, `e2`.
pub fn circle(centre: Vec3, e1: Vec3, e2: Vec3, radius: f32, n: usize) -> Ring {
    (0..n)
        .map(|s| {
            let a = TAU * s as f32 / n as f32;
            centre + radius * (a.cos() * e1 + a.sin() * e2)
        })
        .collect()
}

/// A closed solid of revolution about +Z through the (radius, z) `profile`, whose first and
/// last points lie on the axis; `segments` points round each ring.
pub fn lathe(profile: &[(f32, f32)], segments: usize, material: Material) -> Mesh {
    let rings: Vec<Ring> = profile[1..profile.len() - 1]
        .iter()
        .map(|&(r, z)| circle(Vec3::Z * z, Vec3::X, Vec3::Y, r, segments))
        .collect();
    let (first, last) = (profile[0], profile[profile.len() - 1]);
    capped_loft(Vec3::Z * first.1, &rings, Vec3::Z * last.1, material)
}

/// A ring-shaped solid of revolution about +Z: `profile` is a closed (radius, z) loop (its
/// last point joins back to the first), all radii positive.
pub fn lathe_ring(profile: &[(f32, f32)], segments: usize, material: Material) -> Mesh {
    let rings: Vec<Ring> = profile
        .iter()
        .map(|&(r, z)| circle(Vec3::Z * z, Vec3::X, Vec3::Y, r, segments))
        .collect();
    ring_loft(&rings, material)
}

/// The closed (radius, z) profile of an open-topped, thick-walled vessel for [`lathe`]: outer
/// radius `outer(z)` from z = 0 to `height`, a wall `wall` thick with a rounded lip, a floor
/// `floor` thick, and rounded foot and inner corners (radius `fillet`). Extra rings near the lip
/// and the corners keep those edges crisp under smooth normals.
pub fn vessel_profile(
    outer: impl Fn(f32) -> f32,
    height: f32,
    wall: f32,
    floor: f32,
    fillet: f32,
) -> Vec<(f32, f32)> {
    let quarter = |cx: f32, cz: f32, from: f32, r: f32| -> Vec<(f32, f32)> {
        (0..=3)
            .map(|k| {
                let a = from + FRAC_PI_2 * k as f32 / 3.0;
                (cx + r * a.cos(), cz + r * a.sin())
            })
            .collect()
    };
    let lip_z = height - wall / 2.0;
    let steps = 12;
    let mut p = vec![(0.0, 0.0)];
    // Foot: a quarter circle from the base up to the outer wall.
    p.extend(quarter(outer(fillet) - fillet, fillet, -FRAC_PI_2, fillet));
    let mut outside: Vec<f32> = (1..steps)
        .map(|k| fillet + (lip_z - fillet) * k as f32 / steps as f32)
        .collect();
    outside.insert(0, 2.0 * fillet);
    outside.push(lip_z - wall);
    outside.push(lip_z);
    outside.sort_by(f32::total_cmp);
    outside.dedup();
    p.extend(outside.iter().map(|&z| (outer(z), z)));
    // Lip: a half circle from the outside over the top to the inside.
    let lip_c = outer(lip_z) - wall / 2.0;
    p.extend((1..6).map(|k| {
        let a = std::f32::consts::PI * k as f32 / 6.0;
        (lip_c + wall / 2.0 * a.cos(), lip_z + wall / 2.0 * a.sin())
    }));
    let inner_bottom = floor + fillet;
    let mut inside: Vec<f32> = (0..steps)
        .map(|k| inner_bottom + (lip_z - inner_bottom) * k as f32 / steps as f32)
        .collect();
    inside.push(lip_z - wall);
    inside.push(lip_z);
    inside.push(inner_bottom + fillet);
    inside.sort_by(|a, b| b.total_cmp(a));
    inside.dedup();
    p.extend(inside.iter().map(|&z| (outer(z) - wall, z)));
    // Inner corner: a quarter circle from the inner wall down to the floor.
    let cx = outer(inner_bottom) - wall - fillet;
    p.extend(
        quarter(cx, inner_bottom, -FRAC_PI_2, fillet)
            .into_iter()
            .rev()
            .skip(1),
    );
    p.push((0.0, floor));
    p
}

/// An axis-aligned box of full extents `size` centred at the origin, every edge rounded with
/// `radius` (a box swept by a sphere), `corner` points per quarter arc.
pub fn rounded_box(size: Vec3, radius: f32, material: Material) -> Mesh {
    let half = size / 2.0;
    debug_assert!(radius > 0.0 && radius < half.min_element());
    let (ax, ay) = (half.x - radius, half.y - radius);
    let corner = 3;
    let steps = 3;
    let ring = |z: f32, r: f32| -> Ring {
        let mut out = Vec::new();
        for (k, (cx, cy)) in [(ax, ay), (-ax, ay), (-ax, -ay), (ax, -ay)]
            .into_iter()
            .enumerate()
        {
            for j in 0..=corner {
                let a = FRAC_PI_2 * (k as f32 + j as f32 / corner as f32);
                out.push(Vec3::new(cx + r * a.cos(), cy + r * a.sin(), z));
            }
        }
        out
    };
    let mut rings = Vec::new();
    // Latitudes strictly between the poles, so no ring collapses onto itself.
    for j in 1..=steps {
        let phi = -FRAC_PI_2 + FRAC_PI_2 * j as f32 / steps as f32;
        rings.push(ring(
            -(half.z - radius) + radius * phi.sin(),
            radius * phi.cos(),
        ));
    }
    for j in 0..steps {
        let phi = FRAC_PI_2 * j as f32 / steps as f32;
        rings.push(ring(
            half.z - radius + radius * phi.sin(),
            radius * phi.cos(),
        ));
    }
    capped_loft(-Vec3::Z * half.z, &rings, Vec3::Z * half.z, material)
}

/// A rounded box whose lower face centre sits at `base` (for parts standing on something).
pub fn block(base: Vec3, size: Vec3, radius: f32, material: Material) -> Mesh {
    moved(
        &rounded_box(size, radius, material),
        Mat4::from_translation(base + Vec3::Z * size.z / 2.0),
    )
}

/// A tube of `radius(t)` (t ∈ [0, 1] along the path) through the points of `path`, with
/// hemispherical caps; `segments` points round each ring. Frames are parallel-transported so
/// the tube does not twist.
pub fn tube(path: &[Vec3], radius: impl Fn(f32) -> f32, segments: usize, m: Material) -> Mesh {
    let count = path.len();
    debug_assert!(count >= 2);
    let tangent = |i: usize| {
        let (a, b) = (path[i.saturating_sub(1)], path[(i + 1).min(count - 1)]);
        (b - a).normalize()
    };
    let mut normal = tangent(0).any_orthonormal_vector();
    let mut frames = Vec::with_capacity(count);
    for i in 0..count {
        let t = tangent(i);
        normal = (normal - t * t.dot(normal)).normalize();
        frames.push((t, normal, t.cross(normal)));
    }
    let ring_at = |centre: Vec3, (_, n, b): (Vec3, Vec3, Vec3), r: f32| -> Ring {
        circle(centre, n, b, r, segments)
    };
    let cap_angles = [60f32.to_radians(), 30f32.to_radians()];
    let (r0, r1) = (radius(0.0), radius(1.0));
    let (t0, t1) = (frames[0].0, frames[count - 1].0);
    let mut rings = Vec::new();
    for a in cap_angles {
        rings.push(ring_at(
            path[0] - t0 * r0 * a.sin(),
            frames[0],
            r0 * a.cos(),
        ));
    }
    for (i, p) in path.iter().enumerate() {
        rings.push(ring_at(
            *p,
            frames[i],
            radius(i as f32 / (count - 1) as f32),
        ));
    }
    for a in cap_angles.into_iter().rev() {
        let end = path[count - 1] + t1 * r1 * a.sin();
        rings.push(ring_at(end, frames[count - 1], r1 * a.cos()));
    }
    capped_loft(path[0] - t0 * r0, &rings, path[count - 1] + t1 * r1, m)
}

/// A straight round rod from `a` to `b` (a two-point [`tube`]).
pub fn rod(a: Vec3, b: Vec3, radius: f32, segments: usize, material: Material) -> Mesh {
    tube(&[a, b], |_| radius, segments, material)
}

/// `mesh` with `transform` baked in (normals follow; UVs are kept).
pub fn moved(mesh: &Mesh, transform: Mat4) -> Mesh {
    bake_transform(mesh, transform)
}

/// Translate meshes together so their joint footprint (bounding box in x and y) is centred at
/// the origin and their lowest point is at z = 0: an object standing on the floor.
pub fn stand_on_floor(meshes: &mut [Mesh]) {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in meshes.iter().flat_map(|m| &m.positions) {
        lo = lo.min(Vec3::from(*p));
        hi = hi.max(Vec3::from(*p));
    }
    let shift = Vec3::new(-(lo.x + hi.x) / 2.0, -(lo.y + hi.y) / 2.0, -lo.z);
    for m in meshes.iter_mut() {
        for p in &mut m.positions {
            *p = (Vec3::from(*p) + shift).to_array();
        }
    }
}

/// A plain material: linear base colour, roughness, metallic.
pub fn paint(rgb: [f32; 3], roughness: f32, metallic: f32) -> Material {
    Material {
        base_color: [rgb[0], rgb[1], rgb[2], 1.0],
        roughness,
        metallic,
        ..Material::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed_by_index(m: &Mesh) -> bool {
        let mut edges = std::collections::HashMap::new();
        for t in m.indices.chunks_exact(3) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &c)| c == 1 && edges.get(&(b, a)) == Some(&1))
    }

    #[test]
    fn blocks_are_closed_outward_and_enclose_their_volume() {
        let m = Material::default();
        let r = 0.5f32;
        let pi = std::f32::consts::PI;
        let cases = [
            // A cylinder of radius 0.5, height 1 (64-gon: area slightly below π r²).
            (
                lathe(&[(0.0, 0.0), (r, 0.0), (r, 1.0), (0.0, 1.0)], 64, m.clone()),
                pi * r * r,
            ),
            // A ring: square section 0.1 × 0.1 at radius 1 → 2π · 1 · 0.01.
            (
                lathe_ring(
                    &[(0.95, 0.0), (1.05, 0.0), (1.05, 0.1), (0.95, 0.1)],
                    128,
                    m.clone(),
                ),
                TAU * 0.01,
            ),
            // A rounded box: slightly less than the full box.
            (
                rounded_box(Vec3::new(1.0, 2.0, 0.5), 0.05, m.clone()),
                1.0 * 2.0 * 0.5,
            ),
            // A rod of radius 0.1, length 1, with hemispherical caps.
            (
                rod(Vec3::ZERO, Vec3::new(0.0, 1.0, 1.0).normalize(), 0.1, 32, m),
                pi * 0.01 + 4.0 / 3.0 * pi * 0.001,
            ),
        ];
        for (i, (mesh, volume)) in cases.iter().enumerate() {
            assert!(closed_by_index(mesh), "block {i} is closed");
            let v = signed_volume(&mesh.positions, &mesh.indices);
            assert!(
                v > 0.0 && (v - volume).abs() < 0.03 * volume,
                "block {i}: volume {v}, expected about {volume}"
            );
            assert_eq!(mesh.uvs.len(), mesh.positions.len());
            assert!(
                mesh.uvs
                    .iter()
                    .flatten()
                    .all(|x| x.is_finite() && *x >= 0.0)
            );
        }
    }

    #[test]
    fn standing_on_the_floor_centres_the_footprint() {
        let mut parts = [block(
            Vec3::new(3.0, -2.0, 5.0),
            Vec3::new(1.0, 2.0, 3.0),
            0.1,
            Material::default(),
        )];
        stand_on_floor(&mut parts);
        let (mut lo, mut hi) = (Vec3::MAX, Vec3::MIN);
        for p in &parts[0].positions {
            lo = lo.min(Vec3::from(*p));
            hi = hi.max(Vec3::from(*p));
        }
        assert!(lo.z.abs() < 1e-6 && (hi.z - 3.0).abs() < 1e-5);
        assert!((lo.x + hi.x).abs() < 1e-5 && (lo.y + hi.y).abs() < 1e-5);
    }
}
