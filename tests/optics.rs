//! End-to-end: the lens, sensor and calibration examples generate small datasets with the
//! labels `docs/lens-and-sensor.md` describes, and bad combinations fail with a clear error.

mod common;
use common::parallax;

use std::path::{Path, PathBuf};
use std::process::Output;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/examples")
        .join(name)
}

fn generate(scene: &Path, out: &Path, pairs: &str, size: (&str, &str)) -> Output {
    parallax(&[
        "generate",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--pairs",
        pairs,
        "--seed",
        "4",
        "--width",
        size.0,
        "--height",
        size.1,
        "--msaa",
        "1",
        "--quiet",
    ])
}

fn ok(output: &Output) {
    assert!(
        output.status.success(),
        "parallax failed: {}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

fn label(dir: &Path, index: u32) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join(format!("labels/{index:06}.json"))).unwrap())
        .unwrap()
}

#[test]
fn distortion_example_writes_lens_and_sensor_labels() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    ok(&generate(
        &example("distortion.json"),
        &out,
        "2",
        ("96", "72"),
    ));
    for i in 0..2 {
        let l = label(&out, i);
        for cam in l["cameras"].as_array().unwrap() {
            assert_eq!(
                cam["dist_coeffs"],
                serde_json::json!([-0.2, 0.03, 0.0004, -0.0002, 0.0])
            );
            assert_eq!(cam["K"][0][0], serde_json::json!(0.55 * 96.0));
            assert_eq!(
                cam["image_size"],
                serde_json::json!({"width": 96, "height": 72})
            );
            let s = &cam["sensor"];
            let ev = s["exposure_ev"].as_f64().unwrap();
            assert!((-0.5..=0.5).contains(&ev), "{s}");
            let q = s["jpeg_quality"].as_u64().unwrap();
            assert!((75..=95).contains(&q), "{s}");
            assert!(s["photons_at_white"].as_f64().unwrap() >= 800.0, "{s}");
        }
        let img = image::open(out.join(format!("images/{i:06}_1.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (96, 72));
    }
    // Regenerating gives the same bytes (sensor noise included).
    let again = dir.path().join("again");
    ok(&generate(
        &example("distortion.json"),
        &again,
        "2",
        ("96", "72"),
    ));
    for f in [
        "images/000001_2.png",
        "labels/000001.json",
        "ids/000000_1.png",
        "manifest.json",
    ] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(again.join(f)).unwrap(),
            "{f} differs"
        );
    }
}

#[test]
fn calibration_example_lists_board_corners_per_camera() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    ok(&generate(
        &example("calibration.json"),
        &out,
        "2",
        ("160", "120"),
    ));
    let l = label(&out, 1);
    assert_eq!(l["rig"]["kind"], "calibration");
    let cal = &l["calibration"];
    assert_eq!(
        (cal["inner_cols"].as_u64(), cal["inner_rows"].as_u64()),
        (Some(9), Some(6))
    );
    assert_eq!(cal["corners_world"].as_array().unwrap().len(), 54);
    let last: Vec<f64> = cal["object_points"][53]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (last[0] - 0.24).abs() < 1e-12 && (last[1] - 0.15).abs() < 1e-12 && last[2] == 0.0,
        "{last:?}"
    );
    for cam in l["cameras"].as_array().unwrap() {
        let px = cam["board_corners_px"].as_array().unwrap();
        assert_eq!(px.len(), 54);
        for p in px {
            let (u, v) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            assert!(
                (2.0..=157.0).contains(&u) && (2.0..=117.0).contains(&v),
                "corner ({u}, {v}) inside the image"
            );
        }
    }
}

#[test]
fn a_lens_with_the_parallel_rig_writes_no_disparity_and_a_folding_lens_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, recipe: &str| {
        let path = dir.path().join(name);
        let text = format!(
            r#"{{"objects": [{{"name": "m", "mesh": "builtin:monkey-head", "position": [3, 0, 1]}}], "recipe": {recipe}}}"#
        );
        std::fs::write(&path, text).unwrap();
        path
    };
    // Disparity is defined on rectified pinhole rows: a distorting lens gets the usual
    // labels (its coefficients included) and no disparity maps, and verify agrees.
    let parallel = write(
        "p.json",
        r#"{"rig": "parallel", "x_near_m": 2.5, "x_far_m": 4, "lens": {"preset": "webcam"}}"#,
    );
    let out = dir.path().join("p");
    ok(&generate(&parallel, &out, "2", ("64", "48")));
    for index in 0..2 {
        let l = label(&out, index);
        assert_eq!(l["rig"]["kind"], "parallel");
        for cam in l["cameras"].as_array().unwrap() {
            assert!(cam.get("disparity").is_none() && cam.get("disparity_pfm").is_none());
            assert!(cam["dist_coeffs"][0].as_f64().unwrap() != 0.0, "{cam}");
        }
    }
    let disparity = std::fs::read_dir(out.join("disparity")).map_or(0, |d| d.count());
    assert_eq!(disparity, 0);
    ok(&parallax(&["verify", out.to_str().unwrap()]));
    let folding = write("f.json", r#"{"lens": {"dist_coeffs": [-1.5, 0, 0, 0, 0]}}"#);
    let o = generate(&folding, &dir.path().join("f"), "1", ("64", "48"));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("fold"), "{err}");
    let unknown = write("u.json", r#"{"sensor": {"grain": 1}}"#);
    let o = generate(&unknown, &dir.path().join("u"), "1", ("64", "48"));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("grain"));
}

#[test]
fn empty_lens_and_sensor_sections_change_no_byte() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |recipe: &str| {
        format!(
            r#"{{"objects": [{{"name": "m", "mesh": "builtin:monkey-head", "position": [3, 0, 1.2], "pedestal": {{}}}}],
                "rooms": [{{"name": "r", "floor": {{"plane": {{"center": [0, 0, 0], "size": [20, 20]}}}}}}],
                "recipe": {{"x_near_m": 1.5, "x_far_m": 4{recipe}}}}}"#
        )
    };
    let (plain, empty) = (dir.path().join("plain.json"), dir.path().join("empty.json"));
    std::fs::write(&plain, scene("")).unwrap();
    std::fs::write(&empty, scene(r#", "lens": {}, "sensor": {}"#)).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(&generate(&plain, &a, "3", ("80", "60")));
    ok(&generate(&empty, &b, "3", ("80", "60")));
    let mut compared = 0;
    for sub in ["images", "depth", "ids", "labels"] {
        for entry in std::fs::read_dir(a.join(sub)).unwrap() {
            let name = entry.unwrap().file_name();
            let (x, y) = (
                std::fs::read(a.join(sub).join(&name)).unwrap(),
                std::fs::read(b.join(sub).join(&name)).unwrap(),
            );
            assert!(x == y, "{sub}/{name:?} differs");
            compared += 1;
        }
    }
    assert_eq!(compared, 3 * 7);
    // The manifests differ only by the scene text (and its hash), not by the recipe they record.
    let m = |d: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("manifest.json")).unwrap()).unwrap()
    };
    assert_eq!(m(&a)["recipe"], m(&b)["recipe"]);
}
