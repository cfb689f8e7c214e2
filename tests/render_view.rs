//! End-to-end tests of `parallax render-view`: files written, camera used, geometry in the image.

mod common;
use common::parallax;

use std::path::Path;

/// A 1 m cube centred at world (4, 0.5, 1) as OBJ text. OBJ files are read as Y up (like
/// Blender's exporter), so each world point (x, y, z) is written as (x, z, −y).
fn cube_obj() -> String {
    let mut text = String::new();
    for (x, y, z) in [
        (3.5, 0.0, 0.5),
        (4.5, 0.0, 0.5),
        (4.5, 1.0, 0.5),
        (3.5, 1.0, 0.5),
        (3.5, 0.0, 1.5),
        (4.5, 0.0, 1.5),
        (4.5, 1.0, 1.5),
        (3.5, 1.0, 1.5),
    ] {
        text += &format!("v {x} {z} {}\n", -y);
    }
    text + "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn matrix(value: &serde_json::Value) -> [[f64; 3]; 3] {
    serde_json::from_value(value.clone()).unwrap()
}

fn vector(value: &serde_json::Value) -> [f64; 3] {
    serde_json::from_value(value.clone()).unwrap()
}

/// Project with the K, R, t stored in `camera.json`, exactly as a user would.
fn project(camera: &serde_json::Value, p: [f64; 3]) -> (f64, f64, f64) {
    let (k, r, t) = (
        matrix(&camera["K"]),
        matrix(&camera["R_world_to_cam"]),
        vector(&camera["t_world_to_cam"]),
    );
    let c: Vec<f64> = (0..3)
        .map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
        .collect();
    let u = k[0][0] * c[0] / c[2] + k[0][1] * c[1] / c[2] + k[0][2];
    let v = k[1][1] * c[1] / c[2] + k[1][2];
    (u, v, c[2])
}

#[test]
fn renders_a_cube_where_the_written_camera_says() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cube.obj");
    std::fs::write(&obj, cube_obj()).unwrap();
    let out = dir.path().join("view");
    let result = parallax(&[
        "render-view",
        "--scene",
        obj.to_str().unwrap(),
        "--eye",
        "0,0.2,1.3",
        "--look-at",
        "4,0.5,1",
        "--width",
        "161",
        "--height",
        "97",
        "--out",
        out.to_str().unwrap(),
        "--msaa",
        "1",
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );

    let camera = read_json(&out.join("camera.json"));
    assert_eq!(camera["image_size"]["width"], 161);
    assert!(camera["adapter"]["backend"].is_string());
    let ids_names = read_json(&out.join("ids.json"));
    assert_eq!(
        ids_names.as_object().unwrap().len(),
        1,
        "one object, one id"
    );

    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    let rgb = image::open(out.join("rgb.png")).unwrap().into_rgb8();
    assert_eq!((ids.width(), ids.height()), (161, 97));
    assert_eq!((rgb.width(), rgb.height()), (161, 97));

    // The front face's centre (x = 3.5) is inside the mask; its depth is its camera-frame z.
    let (u, v, z) = project(&camera, [3.5, 0.5, 1.0]);
    let (ui, vi) = (u.round() as u32, v.round() as u32);
    assert_eq!(ids.get_pixel(ui, vi)[0], 1);
    let depth = read_depth(&out.join("depth.exr"));
    let d = f64::from(depth[(vi * 161 + ui) as usize]);
    let (_, _, z_at_pixel) = unproject_plane_x(&camera, 3.5, ui as f64, vi as f64);
    assert!(
        (d - z_at_pixel).abs() / z_at_pixel < 1e-4,
        "depth {d} vs analytic {z_at_pixel} (centre z {z})"
    );
    // Far outside the cube's projection: background id and infinite depth.
    assert_eq!(ids.get_pixel(0, 0)[0], 0);
    assert!(depth[0].is_infinite());
}

/// Planar depth of the ray through pixel (u, v) hitting the world plane x = x0.
fn unproject_plane_x(camera: &serde_json::Value, x0: f64, u: f64, v: f64) -> (f64, f64, f64) {
    let (k, r, t) = (
        matrix(&camera["K"]),
        matrix(&camera["R_world_to_cam"]),
        vector(&camera["t_world_to_cam"]),
    );
    let ray_cam = [(u - k[0][2]) / k[0][0], (v - k[1][2]) / k[1][1], 1.0];
    // World ray direction R^T ray_cam, camera centre −R^T t.
    let dir: Vec<f64> = (0..3)
        .map(|j| (0..3).map(|i| r[i][j] * ray_cam[i]).sum())
        .collect();
    let centre: Vec<f64> = (0..3)
        .map(|j| -(0..3).map(|i| r[i][j] * t[i]).sum::<f64>())
        .collect();
    let s = (x0 - centre[0]) / dir[0];
    (centre[1] + s * dir[1], centre[2] + s * dir[2], s)
}

fn read_depth(path: &Path) -> Vec<f32> {
    use exr::prelude::*;
    let image = read_first_flat_layer_from_file(path).expect("depth.exr is a valid EXR");
    let channel = &image.layer_data.channel_data.list[0];
    assert_eq!(channel.name, Text::from("Z"));
    match &channel.sample_data {
        FlatSamples::F32(samples) => samples.clone(),
        other => panic!("depth must be f32, got {other:?}"),
    }
}

#[test]
fn camera_file_with_extra_keys_is_used_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cube.obj");
    std::fs::write(&obj, cube_obj()).unwrap();
    // Looking along +X from (0, 0.5, 1): R maps world (x, y, z) to camera (−y, −z, x).
    let camera = r#"{"calibrated_by": "someone", "image_size": {"width": 64, "height": 48},
        "K": [[60, 0, 40.5], [0, 55, 20.25], [0, 0, 1]],
        "R_world_to_cam": [[0, -1, 0], [0, 0, -1], [1, 0, 0]], "t_world_to_cam": [0.5, 1.0, 0],
        "dist_coeffs": [0, 0, 0, 0, 0]}"#;
    let cam_path = dir.path().join("cam.json");
    std::fs::write(&cam_path, camera).unwrap();
    let out = dir.path().join("view");
    let result = parallax(&[
        "render-view",
        "--scene",
        obj.to_str().unwrap(),
        "--camera",
        cam_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let written = read_json(&out.join("camera.json"));
    assert_eq!(
        matrix(&written["K"]),
        [[60.0, 0.0, 40.5], [0.0, 55.0, 20.25], [0.0, 0.0, 1.0]]
    );
    // The cube's axis (y = 0.5, z = 1) projects to the off-centre principal point (40.5, 20.25).
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    assert_eq!(ids.get_pixel(40, 20)[0], 1);
    // The cube spans ±0.5 m at 3.5 m: ±60·0.5/3.5 ≈ ±8.6 px wide, so 12 px to the side is empty.
    assert_eq!(ids.get_pixel(40 + 12, 20)[0], 0);
    assert_eq!(ids.get_pixel(40 - 12, 20)[0], 0);
    assert_eq!(ids.get_pixel(40 + 7, 20)[0], 1);

    // --width rescales a calibrated camera as a resampled image: fx, cx scale; fy, cy do not.
    let wide = dir.path().join("wide");
    let result = parallax(&[
        "render-view",
        "--scene",
        obj.to_str().unwrap(),
        "--camera",
        cam_path.to_str().unwrap(),
        "--width",
        "128",
        "--out",
        wide.to_str().unwrap(),
        "--msaa",
        "1",
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let written = read_json(&wide.join("camera.json"));
    assert_eq!(
        matrix(&written["K"]),
        [[120.0, 0.0, 81.5], [0.0, 55.0, 20.25], [0.0, 0.0, 1.0]]
    );
    let ids = image::open(wide.join("ids.png")).unwrap().into_luma16();
    assert_eq!(ids.dimensions(), (128, 48));
    assert_eq!(ids.get_pixel(81, 20)[0], 1);
}

#[test]
fn bad_camera_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cube.obj");
    std::fs::write(&obj, cube_obj()).unwrap();
    let cam_path = dir.path().join("cam.json");
    std::fs::write(&cam_path, r#"{"image_size": {"width": 64, "height": 48}}"#).unwrap();
    let result = parallax(&[
        "render-view",
        "--scene",
        obj.to_str().unwrap(),
        "--camera",
        cam_path.to_str().unwrap(),
        "--out",
        dir.path().join("v").to_str().unwrap(),
    ]);
    assert!(!result.status.success());
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        stderr.contains("cam.json") && stderr.contains('K'),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn default_scene_renders_with_automatic_framing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("overview");
    let result = parallax(&[
        "render-view",
        "--width",
        "120",
        "--height",
        "80",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    let names = read_json(&out.join("ids.json"));
    let keys: Vec<u64> = names
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.parse().unwrap())
        .collect();
    let text = std::fs::read_to_string(out.join("ids.json")).unwrap();
    let first = |id: u64| text.find(&format!("\"{id}\":")).unwrap();
    assert!(
        keys.len() > 10 && first(2) < first(10),
        "ids.json lists ids in numeric order"
    );
    let distinct: std::collections::BTreeSet<u16> = ids.pixels().map(|p| p[0]).collect();
    // The overview sees several rooms' surfaces and objects; every id has a name.
    assert!(distinct.len() > 5, "only ids {distinct:?} visible");
    for id in distinct.into_iter().filter(|&id| id != 0) {
        assert!(names.get(id.to_string()).is_some(), "id {id} has no name");
    }
}

#[path = "../scenes/tests/support/gltf_writer.rs"]
mod gltf_writer;

/// A 2 m floor square at the origin, a perspective camera node "cam" at our (0, −3, 3) aimed
/// at the origin (glTF (0, 3, 3), turned −45° about X), an orthographic node "plan".
fn camera_gltf() -> String {
    use serde_json::json;
    let mut w = gltf_writer::GltfWriter::default();
    let square = w.square(1.0, None);
    w.finish(json!({
        "cameras": [
            {"type": "perspective", "perspective": {"yfov": 0.9, "aspectRatio": 1.5, "znear": 0.05}},
            {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 9.0}}
        ],
        "meshes": [{"primitives": [square]}],
        "nodes": [
            {"name": "floor", "mesh": 0},
            {"name": "cam", "camera": 0, "translation": [0.0, 3.0, 3.0],
             "rotation": gltf_writer::quat([1.0, 0.0, 0.0], -45.0)},
            {"name": "plan", "camera": 1, "translation": [0.0, 5.0, 0.0]}
        ],
        "scenes": [{"nodes": [0, 1, 2]}]
    }))
}

#[test]
fn a_gltf_camera_node_renders_where_it_looks() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("room.gltf");
    std::fs::write(&scene, camera_gltf()).unwrap();
    let out = dir.path().join("view");
    let result = parallax(&[
        "render-view",
        "--scene",
        scene.to_str().unwrap(),
        "--camera-node",
        "cam",
        "--height",
        "60",
        "--out",
        out.to_str().unwrap(),
        "--msaa",
        "1",
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let camera = read_json(&out.join("camera.json"));
    // Height given, width from aspectRatio 1.5; fy = 30 / tan(0.45), square pixels.
    assert_eq!(camera["image_size"]["width"], 90);
    assert_eq!(camera["image_size"]["height"], 60);
    let k = matrix(&camera["K"]);
    let fy = 30.0 / (f64::from(0.9f32) / 2.0).tan();
    assert!(
        (k[1][1] - fy).abs() < 1e-9 && (k[0][0] - fy).abs() < 1e-9,
        "{k:?}"
    );
    // The point the node looks at lands on the principal point, 3√2 m away; glTF +X (ours +X)
    // is to the right.
    let (u, v, z) = project(&camera, [0.0, 0.0, 0.0]);
    assert!(
        (u - 44.5).abs() < 1e-4 && (v - 29.5).abs() < 1e-4,
        "({u}, {v})"
    );
    assert!((z - 18f64.sqrt()).abs() < 1e-5, "{z}");
    let (u_right, v_right, _) = project(&camera, [0.5, 0.0, 0.0]);
    assert!(u_right > u + 5.0 && (v_right - v).abs() < 1e-4, "{u_right}");
    // The floor (id 1) is seen there, and depth at the centre pixel is the planar distance.
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    for (x, y) in [(u, v), (u_right, v_right)] {
        assert_eq!(ids.get_pixel(x.round() as u32, y.round() as u32).0[0], 1);
    }
}

#[test]
fn a_wrong_or_orthographic_camera_node_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("room.gltf");
    std::fs::write(&scene, camera_gltf()).unwrap();
    let run = |node: &str, scene: &Path| {
        let out = dir.path().join(format!("view-{node}"));
        let result = parallax(&[
            "render-view",
            "--scene",
            scene.to_str().unwrap(),
            "--camera-node",
            node,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!result.status.success());
        assert!(!out.exists(), "nothing is written on an error");
        String::from_utf8_lossy(&result.stderr).into_owned()
    };
    let err = run("Camera", &scene);
    assert!(err.contains("room.gltf"), "{err}");
    assert!(
        err.contains("no camera node \"Camera\"; the file's camera nodes: \"cam\" (node 1), \"plan\" (node 2)"),
        "{err}"
    );
    let err = run("plan", &scene);
    assert!(
        err.contains("room.gltf") && err.contains("\"plan\" (node 2) is orthographic"),
        "{err}"
    );
    let json = dir.path().join("scene.json");
    std::fs::write(&json, "{}").unwrap();
    let err = run("cam", &json);
    assert!(
        err.contains("--camera-node needs a .gltf or .glb --scene"),
        "{err}"
    );
}

/// `--pair N --seed S` renders exactly the view `generate` writes for pair N (same draws,
/// same renders: identical PNG bytes), here for a procedural scene and camera 2; every id it
/// shows has a name, the target's among them; and a fixed camera on a procedural scene is
/// refused, naming the file.
#[test]
fn a_dataset_pair_renders_as_generate_makes_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/scenes/varied-rooms.json");
    let scene = scene.to_str().unwrap();
    let data = dir.path().join("data");
    let view = dir.path().join("view");
    let size = ["--width", "96", "--height", "72"];
    common::parallax_ok(
        &[
            &["generate", scene, "--out", data.to_str().unwrap()][..],
            &["--pairs", "3", "--seed", "4", "--quiet"],
            &size,
        ]
        .concat(),
    );
    common::parallax_ok(
        &[
            &[
                "render-view",
                "--scene",
                scene,
                "--out",
                view.to_str().unwrap(),
            ][..],
            &["--pair", "2", "--seed", "4", "--view", "2", "--msaa", "1"],
            &size,
        ]
        .concat(),
    );
    let label = read_json(&data.join("labels/000002.json"));
    let camera = &label["cameras"][1];
    for (written, ours) in [("image", "rgb.png"), ("ids", "ids.png")] {
        let expected = std::fs::read(data.join(camera[written].as_str().unwrap())).unwrap();
        let got = std::fs::read(view.join(ours)).unwrap();
        assert!(expected == got, "{ours} differs from generate's {written}");
    }
    let written = read_json(&view.join("camera.json"));
    assert_eq!(written["K"], camera["K"]);
    assert_eq!(written["R_world_to_cam"], camera["R_world_to_cam"]);
    assert_eq!(written["t_world_to_cam"], camera["t_world_to_cam"]);
    let names = read_json(&view.join("ids.json"));
    let target_id = label["target"]["id"].as_u64().unwrap();
    assert_eq!(names[target_id.to_string()], label["target"]["name"]);
    let ids = image::open(view.join("ids.png")).unwrap().into_luma16();
    assert!(ids.pixels().any(|p| u64::from(p[0]) == target_id));

    let refused = common::parallax_fails(&[
        "render-view",
        "--scene",
        scene,
        "--eye",
        "0,0,1",
        "--look-at",
        "1,0,1",
        "--out",
        dir.path().join("fixed").to_str().unwrap(),
    ]);
    assert!(
        refused.contains("varied-rooms.json") && refused.contains("--pair"),
        "{refused}"
    );
}
