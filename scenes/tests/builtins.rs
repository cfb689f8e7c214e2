//! Built-in procedural assets: size, closedness, orientation, the vase's open top and sticks,
//! and GLB export round-tripping through our own glTF loader.

mod common;

use std::collections::HashMap;

use common::{close, face_cross, triangles};
use glam::Vec3;
use scenes::assets::{self, BUILTIN_NAMES, STICK_TILTS_DEG};
use scenes::gltf_loader::load_gltf;
use scenes::{Mesh, mesh_util};

fn bounds(meshes: &[std::sync::Arc<Mesh>]) -> (Vec3, Vec3) {
    let pts = meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| Vec3::from(*p)));
    pts.fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

/// Every directed edge appears once and its reverse once: closed and consistently wound.
fn assert_watertight(mesh: &Mesh, what: &str) {
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a, b)).or_default() += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert_eq!(
            count, 1,
            "{what}: edge {a}-{b} used {count} times in one direction"
        );
        assert_eq!(
            edges.get(&(b, a)),
            Some(&1),
            "{what}: edge {a}-{b} has no twin (hole)"
        );
    }
    assert!(
        assets::signed_volume(&mesh.positions, &mesh.indices) > 0.0,
        "{what}: wound outward"
    );
}

fn triangle_count(meshes: &[std::sync::Arc<Mesh>]) -> usize {
    meshes.iter().map(|m| m.indices.len() / 3).sum()
}

#[test]
fn every_listed_builtin_exists_and_unknown_ones_do_not() {
    for name in BUILTIN_NAMES {
        let meshes = assets::builtin(name).unwrap();
        for m in &meshes {
            mesh_util::check_mesh(m).unwrap();
            assert!(
                m.normals
                    .iter()
                    .all(|n| (Vec3::from(*n).length() - 1.0).abs() < 1e-4)
            );
        }
    }
    assert!(assets::builtin("teapot").is_none());
}

#[test]
fn monkey_head_is_unit_wide_closed_and_has_1_to_5k_triangles() {
    let meshes = assets::builtin("monkey-head").unwrap();
    let n = triangle_count(&meshes);
    assert!((1000..=5000).contains(&n), "{n} triangles");
    let (lo, hi) = bounds(&meshes);
    assert!(((hi.x - lo.x) - 1.0).abs() < 1e-5, "width {}", hi.x - lo.x);
    assert!(close((lo + hi) / 2.0, Vec3::ZERO, 1e-5), "centred");
    // Plausible head proportions: shallower and lower than it is wide (ears stick out).
    let size = hi - lo;
    assert!(
        size.y > 0.45 && size.y < 0.9 && size.z > 0.5 && size.z < 0.9,
        "{size}"
    );
    for (i, m) in meshes.iter().enumerate() {
        assert_watertight(m, &format!("monkey mesh {i}"));
    }
}

#[test]
fn monkey_head_faces_minus_y() {
    let meshes = assets::builtin("monkey-head").unwrap();
    let (lo, hi) = bounds(&meshes);
    // The muzzle sticks out at the front: the frontmost point is near the middle in x and below
    // the eyes, and the head reaches further forward from the skull centre than backward.
    let head = &meshes[0];
    let front = head
        .positions
        .iter()
        .map(|p| Vec3::from(*p))
        .min_by(|a, b| a.y.total_cmp(&b.y))
        .unwrap();
    assert!(
        front.x.abs() < 0.1 && front.z < 0.0,
        "frontmost point {front}"
    );
    assert_eq!(front.y, lo.y);
    // Eyes: two balls on the front half, one on each side, above the muzzle.
    let eyes = &meshes[1];
    let (left, right): (Vec<Vec3>, Vec<Vec3>) = eyes
        .positions
        .iter()
        .map(|p| Vec3::from(*p))
        .partition(|p| p.x < 0.0);
    for side in [&left, &right] {
        let c = side.iter().copied().sum::<Vec3>() / side.len() as f32;
        assert!(
            c.y < (lo.y + hi.y) / 2.0 - 0.1,
            "eye centre {c} is on the front"
        );
        assert!(c.z > front.z, "eyes above the muzzle");
    }
    // Surface facing −Y outweighs surface facing +Y in the front view: project area onto XZ
    // weighted by depth... simpler and decisive: more front-facing triangles lie at y < 0.
    let front_facing: f32 = triangles(head)
        .iter()
        .map(|t| {
            let n = face_cross(t);
            let c = (t[0] + t[1] + t[2]) / 3.0;
            if n.y < 0.0 { -c.y * n.length() } else { 0.0 }
        })
        .sum();
    assert!(front_facing > 0.0);
    // Ears: the widest points are at the sides, not at the front.
    let side = head
        .positions
        .iter()
        .map(|p| Vec3::from(*p))
        .max_by(|a, b| a.x.total_cmp(&b.x))
        .unwrap();
    assert!(side.y > front.y + 0.25, "ear tip {side} is behind the face");
}

/// Heights where the vertical line at (x, y) crosses the mesh (Möller–Trumbore in 2-D).
fn vertical_hits(mesh: &Mesh, x: f32, y: f32) -> Vec<f32> {
    let mut hits = Vec::new();
    for t in triangles(mesh) {
        let p = glam::Vec2::new(x, y);
        let [a, b, c] = t.map(|v| v.truncate());
        let d = (b - a).perp_dot(c - a);
        if d.abs() < 1e-12 {
            continue;
        }
        let u = (p - a).perp_dot(c - a) / d;
        let v = (b - a).perp_dot(p - a) / d;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
            hits.push(t[0].z + u * (t[1].z - t[0].z) + v * (t[2].z - t[0].z));
        }
    }
    hits
}

#[test]
fn vase_is_unit_tall_closed_walled_and_open_at_the_top() {
    let meshes = assets::builtin("vase").unwrap();
    assert_eq!(meshes.len(), 4, "body + 3 sticks");
    let (lo, hi) = bounds(&meshes);
    assert!(((hi.z - lo.z) - 1.0).abs() < 1e-5);
    let body = &meshes[0];
    assert_watertight(body, "vase body");
    let (blo, bhi) = bounds(std::slice::from_ref(body));
    let height = bhi.z - blo.z;
    // Looking straight down anywhere inside the mouth, the first thing hit is the inner bottom:
    // nothing covers the opening.
    let (mouth, neck) = assets::opening_radii(height);
    assert!(
        neck > 0.1 * height && neck < mouth,
        "neck {neck}, mouth {mouth}"
    );
    // (Off the axis itself, where every bottom fan triangle meets.)
    for k in 1..=12 {
        let a = k as f32 * 0.5;
        let r = neck * 0.95 * (k as f32 / 12.0);
        let hits = vertical_hits(body, r * a.cos(), r * a.sin());
        assert_eq!(hits.len(), 2, "outer and inner bottom only, got {hits:?}");
        assert!(hits.iter().all(|z| *z < blo.z + 0.05 * height), "{hits:?}");
    }
    // ...while the wall itself is hit near the rim (it is a thick-walled body).
    let wall = vertical_hits(body, mouth * 1.05, 0.0);
    assert!(wall.iter().any(|z| *z > bhi.z - 0.05 * height), "{wall:?}");
}

/// Whether the segment a→b crosses triangle t (Möller–Trumbore).
fn segment_hits(a: Vec3, b: Vec3, t: &[Vec3; 3]) -> bool {
    let d = b - a;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return false;
    }
    let s = a - t[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let w = e2.dot(q) / det;
    u >= 0.0 && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&w)
}

#[test]
fn vase_has_three_thin_sticks_at_distinct_tilts_through_the_mouth() {
    let meshes = assets::builtin("vase").unwrap();
    let (blo, bhi) = bounds(&meshes[..1]);
    let (mouth, neck) = assets::opening_radii(bhi.z - blo.z);
    let mut tilts = Vec::new();
    for (i, stick) in meshes[1..].iter().enumerate() {
        assert_watertight(stick, &format!("stick {i}"));
        // Revolved cylinders keep their two cap centres as first and last vertex.
        let (a, b) = (
            Vec3::from(stick.positions[0]),
            Vec3::from(*stick.positions.last().unwrap()),
        );
        let axis = (b - a).normalize();
        let tilt = axis.z.acos().to_degrees();
        assert!(
            (tilt - STICK_TILTS_DEG[i]).abs() < 0.05,
            "stick {i}: {tilt}°"
        );
        tilts.push(tilt);
        // Thin: the stick's radius is well under 2 % of the vase height.
        let r = stick
            .positions
            .iter()
            .map(|p| (Vec3::from(*p) - a).reject_from(axis).length())
            .fold(0.0, f32::max);
        assert!(r < 0.02, "radius {r}");
        // It rises above the vase and crosses the rim plane inside the mouth.
        assert!(b.z > bhi.z + 0.1);
        let at_rim = a + axis * ((bhi.z - a.z) / axis.z);
        assert!(
            at_rim.truncate().length() + r < mouth,
            "stick {i} leaves through the mouth: {at_rim}"
        );
        // ...and from its foot inside the vase to its tip it never passes through the body wall.
        let crossings = triangles(&meshes[0])
            .iter()
            .filter(|t| segment_hits(a, b, t))
            .count();
        assert_eq!(crossings, 0, "stick {i} pierces the vase body");
        assert!(
            a.truncate().length() + r < neck * 2.0,
            "foot of stick {i} stands inside the vase"
        );
    }
    for i in 0..3 {
        for j in i + 1..3 {
            assert!(
                (tilts[i] - tilts[j]).abs() > 3.0,
                "tilts {tilts:?} must differ"
            );
        }
    }
}

#[test]
fn export_glb_round_trips_through_the_gltf_loader() {
    let dir = tempfile::tempdir().unwrap();
    for name in BUILTIN_NAMES {
        let meshes = assets::builtin(name).unwrap();
        let bytes = assets::export_glb_named(name, &meshes).unwrap();
        let path = dir.path().join(format!("{name}.glb"));
        std::fs::write(&path, &bytes).unwrap();
        let objects = load_gltf(&path).unwrap();
        assert_eq!(objects.len(), 1);
        assert_eq!(objects[0].name, name);
        let back = &objects[0];
        assert_eq!(back.meshes.len(), meshes.len());
        for (m, b) in meshes.iter().zip(&back.meshes) {
            assert_eq!(m.indices, b.indices);
            assert_eq!(m.uvs, b.uvs);
            assert_eq!(m.colors, b.colors);
            assert_eq!(m.material.base_color, b.material.base_color);
            assert_eq!(m.material.roughness, b.material.roughness);
            for (p, q) in m.positions.iter().zip(&b.positions) {
                let w = back.transform.transform_point3(Vec3::from(*q));
                assert!(close(w, Vec3::from(*p), 1e-6), "{w} vs {p:?}");
            }
            for (n, q) in m.normals.iter().zip(&b.normals) {
                let w = back.transform.transform_vector3(Vec3::from(*q));
                assert!(close(w, Vec3::from(*n), 1e-5));
            }
        }
    }
}
