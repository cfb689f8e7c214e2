//! glTF loader tests on hand-made fixtures (see `fixtures/make_fixtures.py`).

mod common;

use common::{close, face_cross, fixture, object, triangles};
use glam::{Mat4, Vec3};
use scenes::{Error, FilterMode, WrapMode};
use scenes::{load_gltf, y_up_to_z_up};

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

// ------------------------------------------------------- lights, cameras and extensions
// Files written by the tests themselves (support/gltf_writer.rs), numbers chosen so the
// expected values are analytic.

#[path = "support/gltf_writer.rs"]
mod gltf_writer;

use gltf_writer::{BYTE, GltfWriter, SHORT, UNSIGNED_BYTE, UNSIGNED_SHORT, png_uri, quat};
use scenes::{
    CameraProjection, GLTF_LIGHT_UNITS_PER_INTENSITY, GltfScene, find_camera_node,
    load_gltf_scene_slice,
};
use scenes::{Light, Lighting};
use serde_json::json;

fn load_text(text: &str) -> scenes::Result<GltfScene> {
    load_gltf_scene_slice(text.as_bytes(), std::path::Path::new("/nowhere/t.gltf"))
}

const SUN_LUX: f32 = 2.0 * GLTF_LIGHT_UNITS_PER_INTENSITY;

/// A floor square, a sun pointing straight down, a point light at glTF (1, 2, 3) and a spot
/// light with a range under a translated parent, tilted 45° down.
fn lamp_file() -> String {
    let mut w = GltfWriter::default();
    let floor = w.square(1.0, None);
    w.finish(json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensionsRequired": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "name": "sun", "intensity": SUN_LUX, "color": [1.0, 0.5, 0.25]},
            {"type": "point", "intensity": 100.0},
            {"type": "spot", "intensity": 50.0, "range": 4.0,
             "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}
        ]}},
        "meshes": [{"primitives": [floor]}],
        "nodes": [
            {"name": "floor", "mesh": 0},
            {"name": "sun-node", "rotation": quat([1.0, 0.0, 0.0], -90.0),
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "bulb", "translation": [1.0, 2.0, 3.0],
             "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"translation": [0.0, 2.0, 0.0], "children": [4]},
            {"rotation": quat([1.0, 0.0, 0.0], -45.0),
             "extensions": {"KHR_lights_punctual": {"light": 2}}}
        ],
        "scenes": [{"nodes": [0, 1, 2, 3]}]
    }))
}

#[test]
fn punctual_lights_are_placed_aimed_and_converted_to_renderer_units() {
    let file = load_text(&lamp_file()).unwrap();
    assert_eq!(file.lights.len(), 3);
    let names: Vec<&str> = file.lights.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        ["sun", "bulb", "light2"],
        "light name, node name, lightN"
    );
    let Light::Sun {
        direction,
        color,
        intensity,
        ..
    } = &file.lights[0].light
    else {
        panic!("{:?}", file.lights[0]);
    };
    // −Z turned −90° about glTF X is glTF −Y: straight down, our −Z.
    assert!(close(*direction, Vec3::NEG_Z, 1e-6), "{direction}");
    assert_eq!(*color, [1.0, 0.5, 0.25]);
    assert!((intensity - 2.0).abs() < 1e-6, "{intensity}");
    assert_eq!(file.lights[0].range, None);
    let Light::Point {
        position,
        intensity,
        ..
    } = &file.lights[1].light
    else {
        panic!("{:?}", file.lights[1]);
    };
    // glTF (1, 2, 3) → (x, −z, y).
    assert!(
        close(*position, Vec3::new(1.0, -3.0, 2.0), 1e-6),
        "{position}"
    );
    assert!((intensity - 100.0 / (683.0 * std::f32::consts::PI)).abs() < 1e-7);
    let Light::Spot {
        position,
        direction,
        inner_angle,
        outer_angle,
        ..
    } = &file.lights[2].light
    else {
        panic!("{:?}", file.lights[2]);
    };
    assert!(
        close(*position, Vec3::new(0.0, 0.0, 2.0), 1e-6),
        "{position}"
    );
    // −Z turned −45° about X: glTF (0, −√½, −√½) → ours (0, √½, −√½).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert!(
        close(*direction, Vec3::new(0.0, h, -h), 1e-6),
        "{direction}"
    );
    assert_eq!((*inner_angle, *outer_angle), (0.2, 0.5));
    assert_eq!(file.lights[2].range, Some(4.0));
}

#[test]
fn a_mesh_file_with_lights_is_lit_by_them_and_one_without_keeps_the_default_sun() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lamp.gltf");
    std::fs::write(&path, lamp_file()).unwrap();
    let doc = scenes::load_path(&path).unwrap();
    let l = &doc.scene.lighting;
    assert_eq!(l.lights.len(), 2, "sun and point; the spot has a range");
    assert_eq!(l.ranged.len(), 1);
    assert_eq!(l.ranged[0].range, 4.0);
    assert_eq!(l.ambient, scenes::MESH_FILE_AMBIENT);
    assert!(
        doc.text.contains("the file's lights (sun, bulb, light2)"),
        "{}",
        doc.text
    );
    let plain = scenes::load_path(&fixture("quad.glb")).unwrap();
    assert_eq!(plain.scene.lighting, Lighting::default());
}

#[test]
fn a_scene_file_imports_or_ignores_the_lights_of_a_placed_gltf() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lamp.gltf"), lamp_file()).unwrap();
    let with_scene_lights = |scene_lights: &str, lights: &str| {
        let text = format!(
            r#"{{{scene_lights}"objects": [{{"name": "lamp", "mesh": "lamp.gltf",
                 "position": [10, 0, 0], "rotation_deg": 90{lights}}}]}}"#
        );
        scenes::load_scene_str(&text, "s.json", dir.path())
    };
    let scene = |lights: &str| with_scene_lights("", lights);
    for flag in ["", r#", "lights": "import""#] {
        let l = scene(flag).unwrap().scene.lighting;
        // No `lights` in the scene file: only the imported sun and point light, over
        // Blender's default world (as the same file given as the scene) — no default sun.
        assert_eq!(l.lights.len(), 2, "{flag}");
        assert_eq!(l.ambient, scenes::MESH_FILE_AMBIENT);
        assert!(!l.lights.contains(&Lighting::default().lights[0]));
        let Light::Point { position, .. } = &l.lights[1] else {
            panic!("{:?}", l.lights);
        };
        // (1, −3, 2) turned 90° about Z is (3, 1, 2), then moved by (10, 0, 0).
        assert!(
            close(*position, Vec3::new(13.0, 1.0, 2.0), 1e-5),
            "{position}"
        );
        let Light::Spot { direction, .. } = &l.ranged[0].light else {
            panic!("{:?}", l.ranged);
        };
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            close(*direction, Vec3::new(-h, 0.0, -h), 1e-5),
            "{direction}"
        );
    }
    let ignored = scene(r#", "lights": "ignore""#).unwrap().scene.lighting;
    assert_eq!(ignored, Lighting::default());
    // With a `lights` list of its own, the imported lights come after the listed ones and the
    // listed ambient stays.
    let listed = with_scene_lights(
        r#""lights": [{"type": "ambient", "color": [1, 1, 1], "intensity": 0.5},
                      {"type": "sun", "azimuth_deg": 0, "elevation_deg": 45}], "#,
        "",
    )
    .unwrap()
    .scene
    .lighting;
    assert_eq!(listed.lights.len(), 3);
    assert_eq!(listed.ambient, [0.5; 3]);
    assert!(matches!(listed.lights[2], Light::Point { .. }));
    let err = scenes::load_scene_str(
        r#"{"objects": [{"name": "m", "mesh": "builtin:monkey-head", "lights": "import"}]}"#,
        "s.json",
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("`lights` goes with a .gltf or .glb mesh"),
        "{err}"
    );
    let err = scene(r#", "lights": "maybe""#).unwrap_err().to_string();
    assert!(err.contains("unknown variant `maybe`"), "{err}");
}

#[test]
fn an_unsupported_required_extension_is_named_with_the_file() {
    let mut w = GltfWriter::default();
    let square = w.square(1.0, None);
    let text = w.finish(json!({
        "extensionsUsed": ["KHR_draco_mesh_compression"],
        "extensionsRequired": ["KHR_draco_mesh_compression"],
        "meshes": [{"primitives": [square]}], "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]
    }));
    let err = load_text(&text).unwrap_err().to_string();
    assert!(err.contains("/nowhere/t.gltf"), "{err}");
    assert!(
        err.contains("requires the glTF extension \"KHR_draco_mesh_compression\""),
        "{err}"
    );
    assert!(
        err.contains("KHR_mesh_quantization"),
        "lists what is supported: {err}"
    );
}

#[test]
fn quantized_positions_normals_and_uvs_are_dequantized_as_gltf_defines() {
    let mut w = GltfWriter::default();
    // SHORT normalized positions (6 bytes + 2 padding per vertex, as glTF requires).
    let shorts: [[i16; 3]; 3] = [[-32767, 0, 32767], [32767, 0, 32767], [16384, 0, -32768]];
    let bytes: Vec<u8> = shorts
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()).chain([0, 0]))
        .collect();
    let pos = w.accessor(&bytes, SHORT, 3, "VEC3", true, Some(8));
    w.min_max(pos, &[-32767.0, 0.0, -32768.0], &[32767.0, 0.0, 32767.0]);
    // BYTE normalized normals, 4-byte stride.
    let normals = w.accessor(
        &[0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0, 0],
        BYTE,
        3,
        "VEC3",
        true,
        Some(4),
    );
    let uvs: Vec<u8> = [0u16, 65535, 65535, 32768, 0, 0]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let uv = w.accessor(&uvs, UNSIGNED_SHORT, 3, "VEC2", true, None);
    // UNSIGNED_BYTE positions, not normalized: plain integers (scaled by the node).
    let ubytes = w.accessor(
        &[0, 0, 2, 0, 2, 0, 2, 0, 0, 0, 0, 0],
        UNSIGNED_BYTE,
        3,
        "VEC3",
        false,
        Some(4),
    );
    w.min_max(ubytes, &[0.0, 0.0, 0.0], &[2.0, 0.0, 2.0]);
    let text = w.finish(json!({
        "extensionsUsed": ["KHR_mesh_quantization"],
        "extensionsRequired": ["KHR_mesh_quantization"],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": pos, "NORMAL": normals, "TEXCOORD_0": uv}}]},
            {"primitives": [{"attributes": {"POSITION": ubytes}}]}
        ],
        "nodes": [{"name": "a", "mesh": 0}, {"name": "b", "mesh": 1, "scale": [0.5, 0.5, 0.5]}],
        "scenes": [{"nodes": [0, 1]}]
    }));
    let file = load_text(&text).unwrap();
    let a = &object(&file.objects, "a").meshes[0];
    assert_eq!(
        a.positions,
        [
            [-1.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [16384.0 / 32767.0, 0.0, -1.0]
        ],
        "c / 32767, −32768 clamped to −1"
    );
    assert_eq!(a.normals, [[0.0, 1.0, 0.0]; 3]);
    assert_eq!(a.uvs, [[0.0, 1.0], [1.0, 32768.0 / 65535.0], [0.0, 0.0]]);
    let b = object(&file.objects, "b");
    assert_eq!(
        b.meshes[0].positions,
        [[0.0, 0.0, 2.0], [2.0, 0.0, 2.0], [0.0, 0.0, 0.0]]
    );
    // The node's scale dequantizes: glTF (2, 0, 0) · 0.5 → ours (1, 0, 0).
    let p = b.transform.transform_point3(Vec3::new(2.0, 0.0, 0.0));
    assert!(close(p, Vec3::X, 1e-6), "{p}");
}

/// A square whose material is given; TEXCOORD_0 and TEXCOORD_1 differ.
fn material_file(material: serde_json::Value, required: &[&str]) -> String {
    let mut w = GltfWriter::default();
    let mut square = w.square(1.0, Some(0));
    let uv1 = w.vec2(&[[0.1, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]]);
    square["attributes"]["TEXCOORD_1"] = json!(uv1);
    let png = png_uri(1, 1, &[128, 255, 64, 255]);
    w.finish(json!({
        "extensionsUsed": required,
        "extensionsRequired": required,
        "images": [{"uri": png}],
        "textures": [{"source": 0}],
        "materials": [material],
        "meshes": [{"primitives": [square]}],
        "nodes": [{"name": "s", "mesh": 0}],
        "scenes": [{"nodes": [0]}]
    }))
}

#[test]
fn texture_transform_and_its_tex_coord_are_applied_to_the_uvs() {
    let transform = json!({"offset": [0.5, 0.25], "rotation": std::f32::consts::FRAC_PI_2,
                           "scale": [2.0, 3.0], "texCoord": 1});
    let text = material_file(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
               "extensions": {"KHR_texture_transform": transform}}}}),
        &["KHR_texture_transform"],
    );
    let file = load_text(&text).unwrap();
    let mesh = &file.objects[0].meshes[0];
    // uv' = T·R·S·uv with R = [cos sin; −sin cos], of TEXCOORD_1: u' = 3v + 0.5, v' = −2u + 0.25.
    let uv1 = [[0.1f32, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]];
    for (got, [u, v]) in mesh.uvs.iter().zip(uv1) {
        let want = [3.0 * v + 0.5, -2.0 * u + 0.25];
        assert!(
            (got[0] - want[0]).abs() < 1e-6 && (got[1] - want[1]).abs() < 1e-6,
            "{got:?} vs {want:?}"
        );
    }
    // Base colour and emissive textures must share the mapping: one UV set per mesh.
    let text = material_file(
        json!({"emissiveFactor": [1.0, 1.0, 1.0],
               "emissiveTexture": {"index": 0},
               "pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
               "extensions": {"KHR_texture_transform": transform}}}}),
        &["KHR_texture_transform"],
    );
    let err = load_text(&text).unwrap_err().to_string();
    assert!(
        err.contains("material 0") && err.contains("one UV set per mesh"),
        "{err}"
    );
}

#[test]
fn emissive_strength_texture_and_unlit_reach_the_material() {
    let text = material_file(
        json!({"emissiveFactor": [0.5, 0.25, 1.0], "emissiveTexture": {"index": 0, "texCoord": 1},
               "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0},
                              "KHR_materials_unlit": {}}}),
        &["KHR_materials_emissive_strength", "KHR_materials_unlit"],
    );
    let file = load_text(&text).unwrap();
    let mesh = &file.objects[0].meshes[0];
    let m = &mesh.material;
    assert_eq!(m.emissive, [2.0, 1.0, 4.0]);
    assert!(m.is_emissive() && m.unlit);
    let tex = m.emissive_texture.as_ref().expect("emissive texture");
    assert_eq!(tex.rgba8, [128, 255, 64, 255]);
    assert_eq!(mesh.uvs[0], [0.1, 0.2], "the emissive texture's TEXCOORD_1");
    // Without the extensions: no emission, lit.
    let plain = load_text(&material_file(json!({}), &[])).unwrap();
    let m = &plain.objects[0].meshes[0].material;
    assert!(!m.is_emissive() && !m.unlit && m.emissive_texture.is_none());
}

/// Camera nodes: "front" at glTF (0, 1, 5) looking down −Z; an unnamed one under a parent at
/// (3, 1, 0) turned +90° about Y (looking down glTF −X); an orthographic "plan".
fn camera_file() -> String {
    let mut w = GltfWriter::default();
    let square = w.square(1.0, None);
    w.finish(json!({
        "cameras": [
            {"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.1}},
            {"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}},
            {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}
        ],
        "meshes": [{"primitives": [square]}],
        "nodes": [
            {"mesh": 0},
            {"name": "front", "camera": 0, "translation": [0.0, 1.0, 5.0]},
            {"translation": [3.0, 1.0, 0.0], "children": [3]},
            {"camera": 1, "rotation": quat([0.0, 1.0, 0.0], 90.0)},
            {"name": "plan", "camera": 2, "translation": [0.0, 5.0, 0.0]}
        ],
        "scenes": [{"nodes": [0, 1, 2, 4]}]
    }))
}

#[test]
fn a_camera_node_becomes_an_opencv_camera_aimed_where_the_node_looks() {
    let file = load_text(&camera_file()).unwrap();
    let labels: Vec<String> = file.cameras.iter().map(|c| c.label()).collect();
    assert_eq!(
        labels,
        [
            "\"front\" (node 1)",
            "node 3 (unnamed)",
            "\"plan\" (node 4)"
        ]
    );
    let front = find_camera_node(&file.cameras, "front").unwrap();
    let cam = front.opencv_camera(None, None).unwrap();
    let i = cam.intrinsics;
    // 480 high, 1.5 × 480 wide, fy = 240 / tan(0.4), square pixels, centred.
    assert_eq!((i.width, i.height), (720, 480));
    // yfov is stored as f32 in the file.
    let half_fov = f64::from(0.8f32) / 2.0;
    let fy = 240.0 / half_fov.tan();
    assert!(
        (i.fy - fy).abs() < 1e-9 && (i.fx - fy).abs() < 1e-9,
        "{i:?}"
    );
    assert_eq!((i.cx, i.cy), (359.5, 239.5));
    // glTF (0, 1, 0), 5 m straight ahead, is our (0, 0, 1): the principal point.
    let target = glam::DVec3::new(0.0, 0.0, 1.0);
    let p = cam.project(target).unwrap();
    assert!(
        (p.x - i.cx).abs() < 1e-4 && (p.y - i.cy).abs() < 1e-4,
        "{p}"
    );
    // glTF +X is to the camera's right, glTF +Y (our +Z) up, i.e. v < cy.
    let right = cam.project(glam::DVec3::new(1.0, 0.0, 1.0)).unwrap();
    assert!(
        right.x > i.cx + 10.0 && (right.y - i.cy).abs() < 1e-4,
        "{right}"
    );
    let up = cam.project(glam::DVec3::new(0.0, 0.0, 1.5)).unwrap();
    assert!(up.y < i.cy - 10.0, "{up}");
    assert!((cam.world_to_cam(target).z - 5.0).abs() < 1e-5);

    // Given both sides, the file's horizontal field of view spans the width: fx = fy·(w/h)/1.5.
    let both = front
        .opencv_camera(Some(300), Some(100))
        .unwrap()
        .intrinsics;
    let fy = 50.0 / half_fov.tan();
    assert!(
        (both.fy - fy).abs() < 1e-9 && (both.fx - 2.0 * fy).abs() < 1e-9,
        "{both:?}"
    );
    let width_only = front.opencv_camera(Some(300), None).unwrap().intrinsics;
    assert_eq!((width_only.width, width_only.height), (300, 200));
    assert_eq!(width_only.fx, width_only.fy);

    // The unnamed node, found by index, under its parent: at our (3, 0, 1) looking along −X.
    let side = find_camera_node(&file.cameras, "3").unwrap();
    let cam = side.opencv_camera(Some(64), Some(48)).unwrap();
    assert!(
        cam.position_world()
            .abs_diff_eq(glam::DVec3::new(3.0, 0.0, 1.0), 1e-5)
    );
    let i = cam.intrinsics;
    let p = cam.project(target).unwrap();
    assert!(
        (p.x - i.cx).abs() < 1e-4 && (p.y - i.cy).abs() < 1e-4,
        "{p}"
    );
    // Its right is glTF −Z, our +Y.
    let right = cam.project(glam::DVec3::new(0.0, 1.0, 1.0)).unwrap();
    assert!(right.x > i.cx + 5.0, "{right}");
    assert_eq!(i.fx, i.fy, "no aspectRatio: square pixels");
}

#[test]
fn wrong_camera_names_list_the_cameras_and_orthographic_ones_are_refused() {
    let file = load_text(&camera_file()).unwrap();
    let err = find_camera_node(&file.cameras, "Camera").unwrap_err();
    assert!(
        err.contains("no camera node \"Camera\"")
            && err.contains("\"front\" (node 1), node 3 (unnamed), \"plan\" (node 4)"),
        "{err}"
    );
    let plan = find_camera_node(&file.cameras, "plan").unwrap();
    assert_eq!(plan.projection, CameraProjection::Orthographic);
    let err = plan.opencv_camera(None, None).unwrap_err();
    assert!(err.contains("\"plan\" (node 4) is orthographic"), "{err}");
}
