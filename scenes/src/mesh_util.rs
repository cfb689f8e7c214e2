//! Mesh helpers shared by the loaders and the procedural assets: normals, polygon
//! triangulation, baking transforms, sanity checks.

use glam::{Mat3, Mat4, Vec2, Vec3};

use crate::model::Mesh;

/// Area-weighted smooth vertex normals of a triangle list (unit length; +Z for vertices that
/// touch only degenerate triangles). Vertices not shared between faces get the face normal.
pub fn compute_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
        if a >= positions.len() || b >= positions.len() || c >= positions.len() {
            continue;
        }
        let (pa, pb, pc) = (
            Vec3::from(positions[a]),
            Vec3::from(positions[b]),
            Vec3::from(positions[c]),
        );
        // The cross product's length is twice the area: larger faces weigh more.
        let n = (pb - pa).cross(pc - pa);
        if n.is_finite() {
            acc[a] += n;
            acc[b] += n;
            acc[c] += n;
        }
    }
    acc.into_iter()
        .map(|n| {
            let n = n.normalize_or_zero();
            if n == Vec3::ZERO {
                [0.0, 0.0, 1.0]
            } else {
                n.to_array()
            }
        })
        .collect()
}

/// Whether a normal array is usable as-is: same length as the positions, finite, non-zero.
pub fn normals_usable(normals: &[[f32; 3]], vertex_count: usize) -> bool {
    normals.len() == vertex_count
        && normals.iter().all(|n| {
            let v = Vec3::from(*n);
            v.is_finite() && v.length_squared() > 1e-12
        })
}

/// Normalise every normal in place (loaders may read slightly non-unit normals).
pub fn normalize_all(normals: &mut [[f32; 3]]) {
    for n in normals {
        *n = Vec3::from(*n).normalize_or(Vec3::Z).to_array();
    }
}

/// Polygons with more vertices than this are fanned instead of ear-clipped (bounded time).
pub const MAX_EAR_CLIP_VERTICES: usize = 1024;

/// Triangulate one simple polygon (convex or concave, planar or nearly so) given by its
/// vertex positions, by ear clipping in the polygon's best-fit plane. Returns index triples
/// into `polygon`, wound like the polygon itself. Self-intersecting or degenerate input still
/// yields `n − 2` triangles (the remainder is fanned) so no face is silently dropped.
pub fn triangulate_polygon(polygon: &[Vec3]) -> Vec<[usize; 3]> {
    let n = polygon.len();
    if n < 3 {
        return Vec::new();
    }
    if n == 3 {
        return vec![[0, 1, 2]];
    }
    if n > MAX_EAR_CLIP_VERTICES {
        // Ear clipping is cubic in the worst case; huge faces (rare, usually convex caps) are fanned.
        return (1..n - 1).map(|i| [0, i, i + 1]).collect();
    }
    // Newell's method: a robust normal for non-planar / concave polygons.
    let mut normal = Vec3::ZERO;
    for i in 0..n {
        let (p, q) = (polygon[i], polygon[(i + 1) % n]);
        normal += Vec3::new(
            (p.y - q.y) * (p.z + q.z),
            (p.z - q.z) * (p.x + q.x),
            (p.x - q.x) * (p.y + q.y),
        );
    }
    let normal = normal.normalize_or_zero();
    if normal == Vec3::ZERO {
        return (1..n - 1).map(|i| [0, i, i + 1]).collect();
    }
    // Project onto a 2-D basis (u, v) with u × v = normal, so the polygon is counter-clockwise.
    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    let pts: Vec<Vec2> = polygon
        .iter()
        .map(|p| Vec2::new(p.dot(u), p.dot(v)))
        .collect();
    let cross = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp_dot(c - a);

    let mut remaining: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    let scale = pts
        .iter()
        .fold(0.0f32, |m, p| m.max(p.abs().max_element()))
        .max(1e-30);
    let eps = 1e-7 * scale * scale;
    while remaining.len() > 3 {
        let m = remaining.len();
        let mut clipped = false;
        for k in 0..m {
            let (ia, ib, ic) = (
                remaining[(k + m - 1) % m],
                remaining[k],
                remaining[(k + 1) % m],
            );
            let (a, b, c) = (pts[ia], pts[ib], pts[ic]);
            if cross(a, b, c) <= eps {
                continue; // reflex or degenerate corner: not an ear
            }
            let blocked = remaining.iter().any(|&j| {
                if j == ia || j == ib || j == ic {
                    return false;
                }
                let p = pts[j];
                // Inside or on the boundary of the candidate ear blocks it.
                cross(a, b, p) >= -eps && cross(b, c, p) >= -eps && cross(c, a, p) >= -eps
            });
            if !blocked {
                out.push([ia, ib, ic]);
                remaining.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            // No ear found (self-intersecting or collinear input): fan the rest.
            for i in 1..remaining.len() - 1 {
                out.push([remaining[0], remaining[i], remaining[i + 1]]);
            }
            return out;
        }
    }
    out.push([remaining[0], remaining[1], remaining[2]]);
    out
}

/// A copy of `mesh` with `transform` baked into its positions and normals (normals by the
/// inverse transpose); the winding is reversed when the transform mirrors, so front faces stay
/// counter-clockwise.
pub fn bake_transform(mesh: &Mesh, transform: Mat4) -> Mesh {
    let normal_matrix = Mat3::from_mat4(transform).inverse().transpose();
    let mut out = mesh.clone();
    for p in &mut out.positions {
        *p = transform.transform_point3(Vec3::from(*p)).to_array();
    }
    for n in &mut out.normals {
        *n = (normal_matrix * Vec3::from(*n))
            .normalize_or(Vec3::Z)
            .to_array();
    }
    if transform.determinant() < 0.0 {
        reverse_winding(&mut out.indices);
    }
    out
}

/// Reverse the winding of every triangle.
pub fn reverse_winding(indices: &mut [u32]) {
    for tri in indices.chunks_exact_mut(3) {
        tri.swap(1, 2);
    }
}

/// Check the invariants of a mesh (equal array lengths, indices in range, whole triangles,
/// finite positions); the message says what is wrong.
pub fn check_mesh(mesh: &Mesh) -> Result<(), String> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.uvs.len() != n || mesh.colors.len() != n {
        return Err(format!(
            "vertex arrays differ in length (positions {n}, normals {}, uvs {}, colours {})",
            mesh.normals.len(),
            mesh.uvs.len(),
            mesh.colors.len()
        ));
    }
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(format!(
            "index count {} is not a multiple of 3",
            mesh.indices.len()
        ));
    }
    if let Some(bad) = mesh.indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} is out of range for {n} vertices"));
    }
    if mesh.positions.iter().any(|p| !Vec3::from(*p).is_finite()) {
        return Err("a vertex position is not finite".into());
    }
    Ok(())
}

/// Total surface area of a mesh's triangles (in its own frame).
pub fn surface_area(mesh: &Mesh) -> f32 {
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from(mesh.positions[i as usize]));
            (b - a).cross(c - a).length() / 2.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area2(p: &[Vec2]) -> f32 {
        (0..p.len())
            .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
            .sum::<f32>()
            / 2.0
    }

    #[test]
    fn l_shape_is_ear_clipped_with_exact_area() {
        let poly2 = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 2.0),
            Vec2::new(0.0, 2.0),
        ];
        let poly: Vec<Vec3> = poly2.iter().map(|p| p.extend(0.0)).collect();
        let tris = triangulate_polygon(&poly);
        assert_eq!(tris.len(), 4);
        let total: f32 = tris
            .iter()
            .map(|t| area2(&[poly2[t[0]], poly2[t[1]], poly2[t[2]]]))
            .sum();
        assert!((total - 3.0).abs() < 1e-6, "area {total}");
        // Every triangle is counter-clockwise (positive area), i.e. none folds outside.
        assert!(
            tris.iter()
                .all(|t| area2(&[poly2[t[0]], poly2[t[1]], poly2[t[2]]]) > 0.0)
        );
    }

    #[test]
    fn computed_normals_of_a_flat_quad_face_up() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let n = compute_normals(&p, &[0, 1, 2, 0, 2, 3]);
        assert!(n.iter().all(|n| (Vec3::from(*n) - Vec3::Z).length() < 1e-6));
    }
}
