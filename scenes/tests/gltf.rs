//! glTF loader tests on hand-made fixtures (see `fixtures/make_fixtures.py`).

mod common;

use common::{close, face_cross, fixture, object, triangles};
use glam::{Mat4, Vec3};
use scenes::gltf_loader::{load_gltf, y_up_to_z_up};
use scenes::{Error, FilterMode, WrapMode};

#[test]
fn y_up_to_z_up_maps_x_y_z_to_x_minus_z_y() {
    let c = y_up_to_z_up();
    assert_eq!(
        c.transform_point3(Vec3::new(1.0, 2.0, 3.0)),
        Vec3::new(1.0, -3.0, 2.0)
    );
    // glTF up (+Y) becomes our up (+Z); glTF forward (+Z) becomes −Y.
    assert_eq!(c.transform_vector3(Vec3::Y), Vec3::Z);
    assert_eq!(c.transform_vector3(Vec3::Z), -Vec3::Y);
    assert!(
        (c.determinant() - 1.0).abs() < 1e-6,
        "a rotation, not a mirror"
    );
}

#[test]
fn child_of_translated_rotated_parent_lands_at_the_analytic_world_point() {
    let objects = load_gltf(&fixture("hierarchy.gltf")).unwrap();
    let child = object(&objects, "child");
    // glTF world: T(1,2,3)·R_y(90°)·T(1,0,0): local origin → (1,2,3) + (0,0,−1) = (1,2,2);
    // Z up: (x, −z, y) = (1, −2, 2).
    let origin = child.transform.transform_point3(Vec3::ZERO);
    assert!(close(origin, Vec3::new(1.0, -2.0, 2.0), 1e-5), "{origin}");
    // Local (0.1, 0, 0) → glTF (1, 2, 1.9) → Z up (1, −1.9, 2).
    let p = child.transform.transform_point3(Vec3::new(0.1, 0.0, 0.0));
    assert!(close(p, Vec3::new(1.0, -1.9, 2.0), 1e-5), "{p}");
    // Local (0, 0.1, 0) (glTF up) → glTF (1, 2.1, 2) → Z up (1, −2, 2.1).
    let q = child.transform.transform_point3(Vec3::new(0.0, 0.1, 0.0));
    assert!(close(q, Vec3::new(1.0, -2.0, 2.1), 1e-5), "{q}");
}

#[test]
fn matrix_and_trs_nodes_give_the_same_transform_and_names_are_made_unique() {
    let objects = load_gltf(&fixture("hierarchy.gltf")).unwrap();
    let names: Vec<&str> = objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["child", "child-2", "flat", "indexed"]);
    let (a, b) = (
        object(&objects, "child").transform,
        object(&objects, "child-2").transform,
    );
    assert!(a.abs_diff_eq(b, 1e-6), "TRS {a} vs matrix {b}");
    assert!(!a.abs_diff_eq(Mat4::IDENTITY, 0.1));
}

#[test]
fn missing_normals_are_computed_unit_and_face_aligned() {
    let objects = load_gltf(&fixture("hierarchy.gltf")).unwrap();
    let flat = object(&objects, "flat");
    let mesh = &flat.meshes[0];
    assert_eq!(
        mesh.indices,
        [0, 1, 2, 3, 4, 5],
        "non-indexed primitive gets sequential indices"
    );
    for t in mesh.indices.chunks_exact(3) {
        let tri = [0, 1, 2].map(|k| Vec3::from(mesh.positions[t[k] as usize]));
        let face = face_cross(&tri).normalize();
        for &i in t {
            let n = Vec3::from(mesh.normals[i as usize]);
            assert!((n.length() - 1.0).abs() < 1e-6);
            assert!(close(n, face, 1e-5), "normal {n} vs face {face}");
        }
    }
    // The quad faces glTF +Y, i.e. our world up.
    let world = flat
        .transform
        .transform_vector3(Vec3::from(mesh.normals[0]));
    assert!(close(world, Vec3::Z, 1e-5), "{world}");
}

#[test]
fn u8_u16_u32_indices_give_the_same_triangles() {
    let objects = load_gltf(&fixture("hierarchy.gltf")).unwrap();
    let indexed = object(&objects, "indexed");
    assert_eq!(indexed.meshes.len(), 3);
    for m in &indexed.meshes {
        assert_eq!(m.indices, [0, 1, 2, 0, 2, 3]);
        assert_eq!(triangles(m), triangles(&indexed.meshes[0]));
    }
    // The same quad as the non-indexed one: equal total area 1.
    let area: f32 = triangles(&indexed.meshes[0])
        .iter()
        .map(|t| face_cross(t).length() / 2.0)
        .sum();
    assert!((area - 1.0).abs() < 1e-6);
}

#[test]
fn embedded_external_and_glb_buffers_give_the_same_mesh() {
    let load = |f: &str| load_gltf(&fixture(f)).unwrap();
    let (a, b, c) = (
        load("quad_embedded.gltf"),
        load("quad_external.gltf"),
        load("quad.glb"),
    );
    for other in [&b, &c] {
        assert_eq!(other.len(), 1);
        assert_eq!(other[0].name, "quad-node");
        assert!(other[0].transform.abs_diff_eq(a[0].transform, 0.0));
        let (m, n) = (&a[0].meshes[0], &other[0].meshes[0]);
        assert_eq!(m.positions, n.positions);
        assert_eq!(m.normals, n.normals);
        assert_eq!(m.uvs, n.uvs);
        assert_eq!(m.colors, n.colors);
        assert_eq!(m.indices, n.indices);
        assert_eq!(m.material.base_color, n.material.base_color);
    }
    let m = &a[0].meshes[0];
    assert_eq!(m.positions[2], [2.0, 1.0, 0.0]);
    assert_eq!(m.colors[1], [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(m.uvs[0], [0.0, 1.0]);
    assert_eq!(m.material.base_color, [0.5, 0.25, 1.0, 1.0]);
    assert!((m.material.metallic - 0.3).abs() < 1e-6 && (m.material.roughness - 0.7).abs() < 1e-6);
    assert!(m.material.double_sided);
    // Node translation (0, 0, −1) in glTF is (0, 1, 0) in our Z-up world.
    assert!(close(
        a[0].transform.transform_point3(Vec3::ZERO),
        Vec3::new(0.0, 1.0, 0.0),
        1e-6
    ));
}

#[test]
fn base_color_texture_is_decoded_with_its_sampler() {
    let objects = load_gltf(&fixture("textured.gltf")).unwrap();
    let tex = objects[0].meshes[0]
        .material
        .base_color_texture
        .clone()
        .expect("texture");
    assert_eq!((tex.width, tex.height), (2, 2));
    assert_eq!(
        tex.rgba8,
        [
            255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255
        ]
    );
    assert_eq!(tex.sampler.mag_filter, FilterMode::Nearest);
    assert_eq!(tex.sampler.min_filter, FilterMode::Nearest);
    assert_eq!(tex.sampler.wrap_u, WrapMode::ClampToEdge);
    assert_eq!(tex.sampler.wrap_v, WrapMode::MirroredRepeat);
}

#[test]
fn non_triangle_primitives_are_refused_naming_the_file() {
    let err = load_gltf(&fixture("lines.gltf")).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::Mesh { .. }), "{msg}");
    assert!(
        msg.contains("lines.gltf") && msg.contains("TRIANGLES"),
        "{msg}"
    );
}

#[test]
fn absurd_accessor_counts_are_refused_before_allocating() {
    let err = load_gltf(&fixture("absurd.gltf")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("absurd.gltf"), "{msg}");
    assert!(
        msg.contains("4000000000") && msg.contains("outside"),
        "{msg}"
    );
}

#[test]
fn missing_file_and_garbage_are_errors() {
    assert!(matches!(
        load_gltf(&fixture("nope.glb")),
        Err(Error::Io { .. })
    ));
    let err = load_gltf(&fixture("quads.obj")).unwrap_err();
    assert!(err.to_string().contains("quads.obj"));
}

#[test]
fn textured_mesh_round_trips_through_glb_export() {
    let objects = load_gltf(&fixture("textured.gltf")).unwrap();
    // Bake the node transform so the exported mesh is in our Z-up world frame.
    let mesh = std::sync::Arc::new(scenes::mesh_util::bake_transform(
        &objects[0].meshes[0],
        objects[0].transform,
    ));
    let bytes = scenes::assets::export_glb_named("textured", std::slice::from_ref(&mesh)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.glb");
    std::fs::write(&path, bytes).unwrap();
    let back = load_gltf(&path).unwrap();
    let b = &back[0].meshes[0];
    let (t0, t1) = (
        mesh.material.base_color_texture.as_ref().unwrap(),
        b.material.base_color_texture.as_ref().unwrap(),
    );
    assert_eq!(t0.rgba8, t1.rgba8);
    assert_eq!(t0.sampler, t1.sampler);
    assert_eq!(mesh.uvs, b.uvs);
    assert_eq!(mesh.material.double_sided, b.material.double_sided);
    for (p, q) in mesh.positions.iter().zip(&b.positions) {
        assert!(close(
            back[0].transform.transform_point3(Vec3::from(*q)),
            Vec3::from(*p),
            1e-6
        ));
    }
}
