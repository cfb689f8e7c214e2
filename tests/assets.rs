//! End-to-end tests of `parallax assets`: `list` prints every built-in with its size and
//! triangle count, and `export` writes them as `.glb` files that parallax itself loads back
//! (same triangles, same size) and renders.

mod common;
use common::{parallax, parallax_ok};

use glam::Vec3;
use scenes::assets::BUILTIN_NAMES;

/// Bounding-box extents and triangle count of meshes in their own frame.
fn size_and_triangles(meshes: &[std::sync::Arc<scenes::Mesh>]) -> (Vec3, usize) {
    let (mut lo, mut hi) = (Vec3::MAX, Vec3::MIN);
    for p in meshes.iter().flat_map(|m| &m.positions) {
        lo = lo.min(Vec3::from(*p));
        hi = hi.max(Vec3::from(*p));
    }
    (hi - lo, meshes.iter().map(|m| m.indices.len() / 3).sum())
}

#[test]
fn list_prints_every_builtin_with_its_size_and_triangles() {
    let out = parallax_ok(&["assets", "list"]);
    let rows: Vec<&str> = out.lines().skip(1).collect();
    for name in BUILTIN_NAMES {
        let row = rows
            .iter()
            .find(|r| r.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row for {name} in:\n{out}"));
        let meshes = scenes::assets::builtin(name).unwrap();
        let (size, triangles) = size_and_triangles(&meshes);
        let fields: Vec<&str> = row.split_whitespace().collect();
        // name, x, ×, y, ×, z, triangles, description...
        let printed: Vec<f32> = [1, 3, 5].map(|k| fields[k].parse().unwrap()).to_vec();
        for (k, p) in printed.iter().enumerate() {
            assert!((p - size[k]).abs() <= 0.0005 + 1e-6, "{name}: {row}");
        }
        assert_eq!(fields[6].parse::<usize>().unwrap(), triangles, "{row}");
        let description = scenes::assets::builtin_info(name).unwrap().description;
        assert!(row.contains(description), "{row}");
    }
    // A real-size object prints its real size: the mug is about 0.1 m tall, the lamp 1.5 m.
    let height = |name: &str| {
        let row = rows.iter().find(|r| r.starts_with(name)).unwrap();
        row.split_whitespace()
            .nth(5)
            .unwrap()
            .parse::<f32>()
            .unwrap()
    };
    assert!((height("mug ") - 0.10).abs() < 0.005);
    assert!((height("lamp ") - 1.5).abs() < 0.01);
    assert!(rows.iter().any(|r| r.starts_with("checkerboard")));
}

#[test]
fn exported_glb_files_load_back_with_the_same_triangles_and_size() {
    let dir = tempfile::tempdir().unwrap();
    parallax_ok(&["assets", "export", dir.path().to_str().unwrap()]);
    for name in BUILTIN_NAMES {
        let path = dir.path().join(format!("{name}.glb"));
        let objects = scenes::load_gltf(&path).unwrap();
        assert_eq!(objects.len(), 1, "{name}");
        let back: Vec<std::sync::Arc<scenes::Mesh>> = objects[0]
            .meshes
            .iter()
            .map(|m| {
                std::sync::Arc::new(scenes::mesh_util::bake_transform(m, objects[0].transform))
            })
            .collect();
        let (size, triangles) = size_and_triangles(&back);
        let (want_size, want_triangles) =
            size_and_triangles(&scenes::assets::builtin(name).unwrap());
        assert_eq!(triangles, want_triangles, "{name}");
        assert!(
            (size - want_size).abs().max_element() < 1e-5,
            "{name}: {size} vs {want_size}"
        );
    }
    let written = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(
        written,
        BUILTIN_NAMES.len(),
        "one file per built-in, no temporary files left"
    );
}

#[test]
fn exported_assets_load_and_render_as_one_framed_object() {
    let dir = tempfile::tempdir().unwrap();
    let assets = dir.path().join("assets");
    let result = parallax(&["assets", "export", assets.to_str().unwrap()]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    for name in ["monkey-head.glb", "vase.glb"] {
        let glb = assets.join(name);
        let bytes = std::fs::read(&glb).unwrap();
        assert_eq!(&bytes[..4], b"glTF", "{name} is a binary glTF");
        let out = dir.path().join(name);
        let result = parallax(&[
            "render-view",
            "--scene",
            glb.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "48",
            "--msaa",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
        let covered = ids.pixels().filter(|p| p[0] != 0).count();
        // Automatic framing fits the bounding sphere: the asset fills a good part of the view
        // but not all of it.
        assert!(
            covered > 64 * 48 / 20 && covered < 64 * 48,
            "{name}: {covered} object pixels"
        );
        assert_eq!(ids.get_pixel(0, 0)[0], 0, "{name}: corner is background");
    }
}

#[test]
fn export_into_a_file_path_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, "x").unwrap();
    let result = parallax(&["assets", "export", file.to_str().unwrap()]);
    assert!(!result.status.success());
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        stderr.contains("not-a-folder") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

#[test]
fn the_object_library_scene_shows_every_object() {
    // The scene behind docs/images/object-library.png, rendered small with its documented camera:
    // every object of the library is in view and not hidden behind another.
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/examples/object-library.json"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("view");
    parallax_ok(&[
        "render-view",
        "--scene",
        scene,
        "--eye",
        "0,-4.1,1.5",
        "--look-at",
        "0,0.5,0.62",
        "--width",
        "400",
        "--height",
        "200",
        "--msaa",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let names: std::collections::BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(out.join("ids.json")).unwrap()).unwrap();
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    let shown: Vec<&str> = BUILTIN_NAMES
        .iter()
        .filter(|n| {
            scenes::assets::builtin_info(n).unwrap().sizing == scenes::assets::Sizing::RealSize
        })
        .copied()
        .collect();
    assert_eq!(shown.len(), 13);
    for name in shown {
        let id: u16 = names
            .iter()
            .find(|(_, v)| v.as_str() == name)
            .unwrap_or_else(|| panic!("{name} is not in the scene"))
            .0
            .parse()
            .unwrap();
        let pixels = ids.pixels().filter(|p| p[0] == id).count();
        assert!(pixels >= 20, "{name}: only {pixels} pixels in view");
    }
}
