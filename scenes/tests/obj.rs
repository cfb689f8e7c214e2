//! OBJ + MTL loader tests on hand-made fixtures.

mod common;

use common::{close, face_cross, fixture, object, triangles};
use glam::{Vec2, Vec3};
use scenes::load_obj;
use scenes::y_up_to_z_up;

#[test]
fn quads_are_split_into_outward_triangles() {
    let objects = load_obj(&fixture("quads.obj")).unwrap();
    let cube = object(&objects, "cube");
    assert!(
        cube.transform.abs_diff_eq(y_up_to_z_up(), 0.0),
        "OBJ is treated as Y up"
    );
    let mesh = &cube.meshes[0];
    let tris = triangles(mesh);
    assert_eq!(tris.len(), 12);
    let area: f32 = tris.iter().map(|t| face_cross(t).length() / 2.0).sum();
    assert!((area - 6.0).abs() < 1e-5);
    let centre = Vec3::splat(0.5);
    for t in &tris {
        let c = (t[0] + t[1] + t[2]) / 3.0;
        assert!(
            face_cross(t).dot(c - centre) > 0.0,
            "winding preserved: faces point outward"
        );
    }
}

fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

#[test]
fn concave_polygon_is_ear_clipped_exactly() {
    let objects = load_obj(&fixture("concave.obj")).unwrap();
    let mesh = &object(&objects, "comb").meshes[0];
    let poly: Vec<Vec2> = mesh
        .positions
        .iter()
        .map(|p| Vec2::new(p[0], p[1]))
        .collect();
    assert_eq!(poly.len(), 12);
    let shoelace: f32 = (0..poly.len())
        .map(|i| poly[i].perp_dot(poly[(i + 1) % poly.len()]))
        .sum::<f32>()
        / 2.0;
    assert!((shoelace - 8.0).abs() < 1e-6);
    let tris = triangles(mesh);
    assert_eq!(tris.len(), 10);
    let mut total = 0.0;
    for t in &tris {
        let signed = face_cross(t).z / 2.0;
        assert!(
            signed > 0.0,
            "triangle flipped relative to the polygon: {t:?}"
        );
        total += signed;
        // A triangle inside a simple polygon has its centroid and edge midpoints inside.
        let probes = [
            (t[0] + t[1] + t[2]) / 3.0,
            (t[0] + t[1]) / 2.0 * 0.999 + t[2] * 0.001,
        ];
        for p in probes {
            assert!(
                point_in_polygon(p.truncate(), &poly),
                "triangle {t:?} lies outside the polygon"
            );
        }
    }
    assert!(
        (total - shoelace).abs() < 1e-5,
        "triangulated area {total} vs polygon {shoelace}"
    );
    // A fan from vertex 0 would have produced triangles outside the comb.
}

#[test]
fn negative_indices_refer_back_from_the_current_vertex() {
    let objects = load_obj(&fixture("negative.obj")).unwrap();
    let mesh = &object(&objects, "neg").meshes[0];
    let tris = triangles(mesh);
    assert_eq!(tris.len(), 3);
    assert_eq!(tris[0], [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)]);
    // The quad uses the last four vertices (z = 1).
    assert!(tris[1..].iter().flatten().all(|p| p.z == 1.0));
    let area: f32 = tris[1..].iter().map(|t| face_cross(t).length() / 2.0).sum();
    assert!((area - 1.0).abs() < 1e-6);
}

#[test]
fn vertex_colours_are_read() {
    let objects = load_obj(&fixture("colors.obj")).unwrap();
    let mesh = &objects[0].meshes[0];
    let by_pos = |p: [f32; 3]| mesh.colors[mesh.positions.iter().position(|q| *q == p).unwrap()];
    assert_eq!(by_pos([0.0, 0.0, 0.0]), [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(by_pos([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(by_pos([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0, 1.0]);
}

#[test]
fn dangling_normal_indices_are_replaced_by_computed_normals() {
    let objects = load_obj(&fixture("dangling.obj")).unwrap();
    let mesh = &objects[0].meshes[0];
    assert_eq!(mesh.normals.len(), 3);
    assert!(
        mesh.normals
            .iter()
            .all(|n| close(Vec3::from(*n), Vec3::Z, 1e-6))
    );
}

#[test]
fn map_kd_with_windows_path_and_two_materials_in_one_object() {
    let objects = load_obj(&fixture("textured.obj")).unwrap();
    assert_eq!(objects.len(), 1, "one OBJ object");
    let obj = object(&objects, "two-materials");
    assert_eq!(obj.meshes.len(), 2, "one mesh per material");
    let (painted, plain) = (&obj.meshes[0], &obj.meshes[1]);
    assert_eq!(painted.material.base_color, [0.2, 0.4, 0.6, 1.0]);
    let tex = painted
        .material
        .base_color_texture
        .as_ref()
        .expect("map_Kd .\\sub\\checker.png");
    assert_eq!((tex.width, tex.height), (2, 2));
    assert_eq!(&tex.rgba8[..4], &[255, 0, 0, 255]);
    // OBJ v = 0 is the bottom of the image; ours (as glTF) is the top.
    let i = painted
        .positions
        .iter()
        .position(|p| *p == [0.0, 0.0, 0.0])
        .unwrap();
    assert_eq!(painted.uvs[i], [0.0, 1.0]);
    assert_eq!(plain.material.base_color, [1.0, 0.5, 0.25, 0.5]);
    assert!(plain.material.base_color_texture.is_none());
    assert_eq!(triangles(plain).len(), 2);
    // Normals were absent: computed, facing +Z in the file's frame.
    assert!(
        plain
            .normals
            .iter()
            .all(|n| close(Vec3::from(*n), Vec3::Z, 1e-6))
    );
}

#[test]
fn missing_obj_is_an_io_error_naming_it() {
    let err = load_obj(&fixture("missing.obj")).unwrap_err();
    assert!(matches!(err, scenes::Error::Io { .. }));
    assert!(err.to_string().contains("missing.obj"));
}
