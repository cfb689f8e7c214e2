//! Built-in procedural assets: size, closedness, orientation, the vase's open top and sticks,
//! the real-size object library (documented sizes, standing on z = 0, outward normals, UVs,
//! clearly different shapes), the monkey head's and vase's unchanged bytes, and GLB export
//! round-tripping through our own glTF loader.

mod common;

use std::collections::HashMap;

use common::{close, face_cross, triangles};
use glam::Vec3;
use scenes::assets::{self, BUILTIN_NAMES, BUILTINS, STICK_TILTS_DEG, Sizing};
use scenes::load_gltf;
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

/// The real-size objects and their full bounding-box extents (x, y, z) in metres, as documented
/// in docs/scene-format.md.
const REAL_SIZES: [(&str, [f32; 3]); 13] = [
    ("mug", [0.118, 0.082, 0.100]),
    ("bottle", [0.074, 0.074, 0.300]),
    ("chair", [0.440, 0.440, 0.900]),
    ("lamp", [0.443, 0.443, 1.500]),
    ("crate", [0.500, 0.360, 0.300]),
    ("traffic-cone", [0.380, 0.380, 0.700]),
    ("kettle", [0.263, 0.200, 0.249]),
    ("plant-pot", [0.296, 0.297, 0.500]),
    ("stool", [0.344, 0.344, 0.450]),
    ("bucket", [0.312, 0.312, 0.343]),
    ("barrel", [0.600, 0.600, 0.900]),
    ("book-stack", [0.300, 0.231, 0.140]),
    ("toy-robot", [0.217, 0.093, 0.300]),
];

#[test]
fn the_library_lists_every_real_size_object_after_the_thesis_assets() {
    // Appended, never reordered: the monkey head and vase keep their places.
    assert_eq!(&BUILTIN_NAMES[..2], &["monkey-head", "vase"]);
    let real: Vec<&str> = BUILTINS
        .iter()
        .filter(|b| b.sizing == Sizing::RealSize)
        .map(|b| b.name)
        .collect();
    assert_eq!(real, REAL_SIZES.map(|(n, _)| n).to_vec());
    for b in &BUILTINS {
        assert!(!b.description.is_empty() && !b.description.contains('\n'));
        assert_eq!(assets::builtin_info(b.name).unwrap().name, b.name);
    }
    assert!(assets::builtin_info("teapot").is_none());
}

#[test]
fn real_size_objects_have_their_documented_size_and_stand_on_the_floor() {
    for (name, size) in REAL_SIZES {
        let meshes = assets::builtin(name).unwrap();
        let (lo, hi) = bounds(&meshes);
        let got = hi - lo;
        for k in 0..3 {
            // Within 2 % or 2 mm of the documented figure.
            let tol = (0.02 * size[k]).max(0.002);
            assert!(
                (got[k] - size[k]).abs() <= tol,
                "{name}: extent {got} vs documented {size:?}"
            );
        }
        assert!(
            lo.z.abs() < 1e-6,
            "{name} stands on z = 0 (lowest {})",
            lo.z
        );
        assert!(
            (lo.x + hi.x).abs() < 1e-5 && (lo.y + hi.y).abs() < 1e-5,
            "{name}: footprint centred ({lo}, {hi})"
        );
    }
}

/// Connected components of a mesh by shared vertex indices (union-find).
fn components(mesh: &Mesh) -> Vec<Vec<u32>> {
    let n = mesh.positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in mesh.indices.chunks_exact(3) {
        for k in 1..3 {
            let (a, b) = (
                root(&mut parent, t[0] as usize),
                root(&mut parent, t[k] as usize),
            );
            parent[a] = b;
        }
    }
    let mut groups: HashMap<usize, Vec<u32>> = HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        let r = root(&mut parent, t[0] as usize);
        groups.entry(r).or_default().extend_from_slice(t);
    }
    groups.into_values().collect()
}

#[test]
fn every_part_of_every_builtin_is_closed_and_wound_outward() {
    for name in BUILTIN_NAMES {
        for (i, m) in assets::builtin(name).unwrap().iter().enumerate() {
            assert_watertight(m, &format!("{name} mesh {i}"));
            // Each separate part encloses positive volume on its own (a part wound inward
            // would be culled from outside even if the total volume were positive).
            for (c, indices) in components(m).iter().enumerate() {
                let v = assets::signed_volume(&m.positions, indices);
                assert!(v > 0.0, "{name} mesh {i} part {c}: signed volume {v}");
            }
        }
    }
}

#[test]
fn real_size_objects_have_outward_unit_normals_and_metre_uvs() {
    for (name, _) in REAL_SIZES {
        for (i, m) in assets::builtin(name).unwrap().iter().enumerate() {
            let what = format!("{name} mesh {i}");
            mesh_util::check_mesh(m).unwrap();
            let (mut total, mut inward) = (0.0f32, 0.0f32);
            for t in m.indices.chunks_exact(3) {
                let p = [0, 1, 2].map(|k| Vec3::from(m.positions[t[k] as usize]));
                let face = face_cross(&p);
                let smooth: Vec3 = (0..3).map(|k| Vec3::from(m.normals[t[k] as usize])).sum();
                total += face.length();
                if face.dot(smooth) <= 0.0 {
                    inward += face.length();
                }
            }
            assert!(
                inward <= 1e-3 * total,
                "{what}: {:.4} % of the area has normals against its faces",
                100.0 * inward / total
            );
            assert!(
                m.normals
                    .iter()
                    .all(|n| (Vec3::from(*n).length() - 1.0).abs() < 1e-4)
            );
            // UVs in metres: finite, and spanning a good part of the mesh's size.
            let (lo, hi) = bounds(std::slice::from_ref(m));
            let extent = (hi - lo).max_element();
            assert!(m.uvs.iter().flatten().all(|x| x.is_finite() && *x >= 0.0));
            let span = |k: usize| {
                let (a, b) = m.uvs.iter().fold((f32::MAX, f32::MIN), |(a, b), uv| {
                    (a.min(uv[k]), b.max(uv[k]))
                });
                b - a
            };
            // (Round the ring of a thin rod u spans only its half perimeter; along it, v spans
            // its length.)
            let (su, sv) = (span(0), span(1));
            assert!(
                su > 0.0 && sv > 0.0 && su.max(sv) > 0.2 * extent && su.max(sv) < 10.0 * extent,
                "{what}: uv spans {su} x {sv} for a {extent} m mesh"
            );
        }
    }
}

/// Shape figures of an object: height, width / height, depth / width (widest side first) and
/// how much of its bounding box it fills.
fn shape(name: &str) -> [f32; 4] {
    let meshes = assets::builtin(name).unwrap();
    let (lo, hi) = bounds(&meshes);
    let s = hi - lo;
    let volume: f32 = meshes
        .iter()
        .map(|m| assets::signed_volume(&m.positions, &m.indices))
        .sum();
    let (wide, narrow) = (s.x.max(s.y), s.x.min(s.y));
    [s.z, wide / s.z, narrow / wide, volume / (s.x * s.y * s.z)]
}

#[test]
fn the_objects_are_clearly_different_shapes_and_sizes() {
    let names: Vec<&str> = REAL_SIZES.iter().map(|(n, _)| *n).collect();
    let shapes: Vec<[f32; 4]> = names.iter().map(|n| shape(n)).collect();
    for i in 0..names.len() {
        for j in i + 1..names.len() {
            let (a, b) = (shapes[i], shapes[j]);
            // Differences: height and proportions as log ratios, fill as a fraction.
            let d = [
                (a[0] / b[0]).ln().abs(),
                (a[1] / b[1]).ln().abs(),
                (a[2] / b[2]).ln().abs(),
                (a[3] - b[3]).abs() * 2.0,
            ];
            let largest = d.iter().copied().fold(0.0, f32::max);
            assert!(
                largest > 0.25,
                "{} {a:?} and {} {b:?} are too alike: {d:?}",
                names[i],
                names[j]
            );
        }
    }
    // The library spans more than an order of magnitude in height.
    let heights = shapes.iter().map(|s| s[0]);
    let (lo, hi) = heights.fold((f32::MAX, 0.0f32), |(a, b), h| (a.min(h), b.max(h)));
    assert!(hi / lo > 10.0, "heights {lo} .. {hi} m");
}

/// FNV-1a over every float and index of the meshes (bit patterns), in order.
fn fingerprint(meshes: &[std::sync::Arc<Mesh>]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: [u8; 4]| {
        for b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for m in meshes {
        for v in m.positions.iter().chain(&m.normals).flatten() {
            eat(v.to_bits().to_le_bytes());
        }
        for v in m.uvs.iter().flatten().chain(m.colors.iter().flatten()) {
            eat(v.to_bits().to_le_bytes());
        }
        for i in &m.indices {
            eat(i.to_le_bytes());
        }
        for v in m
            .material
            .base_color
            .iter()
            .chain([&m.material.roughness, &m.material.metallic])
        {
            eat(v.to_bits().to_le_bytes());
        }
    }
    h
}

#[test]
fn the_monkey_head_and_vase_keep_their_exact_bytes() {
    // Recorded before the object library was added: existing datasets render these meshes, so
    // any change to them (even a last-bit rounding) would change those datasets' bytes.
    assert_eq!(
        fingerprint(&assets::builtin("monkey-head").unwrap()),
        MONKEY_FINGERPRINT
    );
    assert_eq!(
        fingerprint(&assets::builtin("vase").unwrap()),
        VASE_FINGERPRINT
    );
}

const MONKEY_FINGERPRINT: u64 = 4086252080105675832;
const VASE_FINGERPRINT: u64 = 15991101716124489341;
