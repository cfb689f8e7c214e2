//! End-to-end test of the real-photo path (`docs/real-photos.md`): a pair rendered by
//! `parallax generate` through a wide pinhole camera becomes two synthetic drone "photos"
//! (warped through the `drone-wide` lens, shot and read noise added); `prep --lens drone-wide`
//! must recover the pinhole images the drone's K would have taken, and `predict` with the photo
//! options must agree with `predict` on those pinhole images; `--baseline` and `--match-camera`
//! must scale the answer for another rig and show another camera's pair as the training camera.

mod common;
use common::{parallax_fails as fails, parallax_ok as ok, path_str as s};

use std::path::{Path, PathBuf};

use dataset::optics::lens::lens_preset;
use dataset::optics::photo::{mean_abs_difference, reproject_pinhole, simulate_photo};
use dataset::optics::sensor::SensorEffects;
use image::RgbImage;
use scenes::Intrinsics;

/// Photo size and the drone lens (fx = 0.55 · 160 = 88 px).
const PHOTO: (u32, u32) = (160, 120);

/// The sensor of the synthetic photos: shot noise (4000 photons at white) and read noise σ 1.5.
const SENSOR: SensorEffects = SensorEffects {
    exposure_ev: 0.0,
    vignette: 0.0,
    blur_sigma_px: 0.0,
    photons_at_white: Some(4000.0),
    noise_sigma: 1.5,
    jpeg_quality: None,
};

/// `parallax generate` of the built-in thesis rooms with another scene camera.
fn generate(dir: &Path, name: &str, camera: serde_json::Value, pairs: u32, seed: u32) -> PathBuf {
    let scene_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/scenes/thesis-rooms.json"
    );
    let mut scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene_path).unwrap()).unwrap();
    scene["camera"] = camera;
    let scene_file = dir.join(format!("{name}.json"));
    std::fs::write(&scene_file, scene.to_string()).unwrap();
    let data = dir.join(name);
    ok(&[
        "generate",
        s(&scene_file),
        "--out",
        s(&data),
        "--pairs",
        &pairs.to_string(),
        "--seed",
        &seed.to_string(),
    ]);
    data
}

/// Render one pair through a 256×192 pinhole camera with fx = fy = 88 px (the drone lens's
/// focal length, a wider field of view so every ray of the distorted photo is inside).
fn render_wide_pair(dir: &Path) -> (PathBuf, Intrinsics, f64) {
    let data = generate(
        dir,
        "wide",
        serde_json::json!({"width": 256, "height": 192, "focal_px": 88}),
        1,
        3,
    );
    let label: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("labels/000000.json")).unwrap())
            .unwrap();
    let k = &label["cameras"][0]["K"];
    let render_k = Intrinsics {
        width: 256,
        height: 192,
        fx: k[0][0].as_f64().unwrap(),
        fy: k[1][1].as_f64().unwrap(),
        cx: k[0][2].as_f64().unwrap(),
        cy: k[1][2].as_f64().unwrap(),
    };
    assert_eq!((render_k.fx, render_k.cx, render_k.cy), (88.0, 127.5, 95.5));
    (data, render_k, label["distance_m"].as_f64().unwrap())
}

/// One function on purpose: the photo path is one chain (render, distort, undistort, predict), each
/// step reading the files of the one before.
#[test]
fn prep_and_predict_recover_the_pinhole_view_of_drone_photos() {
    let dir = tempfile::tempdir().unwrap();
    let (data, render_k, truth) = render_wide_pair(dir.path());
    let lens = lens_preset("drone-wide")
        .unwrap()
        .lens(PHOTO.0, PHOTO.1)
        .unwrap();
    let photos = dir.path().join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    let mut pinholes: Vec<RgbImage> = Vec::new();
    for view in [1u32, 2] {
        let render = image::open(data.join(format!("images/000000_{view}.png")))
            .unwrap()
            .to_rgb8();
        // What a pinhole camera with the drone's K sees, and the drone's distorted, noisy photo.
        let pinhole = reproject_pinhole(&render, &render_k, lens.intrinsics()).unwrap();
        let photo = simulate_photo(&render, &render_k, &lens, &SENSOR, u64::from(view)).unwrap();
        pinhole
            .save(photos.join(format!("pinhole_{view}.png")))
            .unwrap();
        photo
            .save(photos.join(format!("photo_{view}.png")))
            .unwrap();
        pinholes.push(pinhole);
    }
    let photo_paths = [1, 2].map(|v| photos.join(format!("photo_{v}.png")));
    let pinhole_paths = [1, 2].map(|v| photos.join(format!("pinhole_{v}.png")));
    let photo = |v: u32| -> &Path { &photo_paths[v as usize - 1] };
    let pinhole = |v: u32| -> &Path { &pinhole_paths[v as usize - 1] };

    // prep --lens drone-wide recovers the pinhole images.
    let out = dir.path().join("undistorted");
    ok(&[
        "prep",
        s(photo(1)),
        s(photo(2)),
        "--lens",
        "drone-wide",
        "--no-resize",
        "--colour",
        "colour",
        "--out",
        s(&out),
    ]);
    for view in [1u32, 2] {
        let back = image::open(out.join(format!("photo_{view}.png")))
            .unwrap()
            .to_rgb8();
        let raw = image::open(photo(view)).unwrap().to_rgb8();
        let target = &pinholes[view as usize - 1];
        let err = mean_abs_difference(&back, target).unwrap();
        let before = mean_abs_difference(&raw, target).unwrap();
        eprintln!(
            "view {view}: mean abs error {err:.2} levels after undistortion, {before:.2} before"
        );
        // Noise alone (shot + read) costs ≈ 1.5–2 levels; interpolation twice adds a little.
        assert!(
            err < 3.0,
            "view {view}: mean abs error {err} after undistortion"
        );
        assert!(
            before > 2.0 * err,
            "view {view}: {before} before vs {err} after"
        );
    }

    // The same lens given as --K/--dist or as a calibration file gives the same bytes.
    // The calibration is for 320×240 files: K is rescaled to the 160×120 photos, giving
    // exactly fx = 176 · ½ = 88 and cx = (159.5 + ½) · ½ − ½ = 79.5.
    let cal = dir.path().join("drone.json");
    std::fs::write(
        &cal,
        r#"{"K": [[176, 0, 159.5], [0, 176, 119.5], [0, 0, 1]],
            "dist_coeffs": [-0.2, 0.03, 0.0004, -0.0002, 0],
            "image_size": {"width": 320, "height": 240}}"#,
    )
    .unwrap();
    let reference = std::fs::read(out.join("photo_1.png")).unwrap();
    for (i, extra) in [
        vec![
            "--K",
            "88,88,79.5,59.5",
            "--dist",
            "-0.2,0.03,0.0004,-0.0002",
        ],
        vec!["--calibration", s(&cal)],
    ]
    .into_iter()
    .enumerate()
    {
        let o = dir.path().join(format!("same{i}"));
        let mut args = vec![
            "prep",
            s(photo(1)),
            "--no-resize",
            "--colour",
            "colour",
            "--out",
            s(&o),
        ];
        args.extend(extra);
        ok(&args);
        assert!(
            std::fs::read(o.join("photo_1.png")).unwrap() == reference,
            "{args:?} differs from --lens drone-wide"
        );
    }

    // Rotate, aspect crop and resize: 160×120 → 90° → 120×160 → 1:1 → 120×120 → 60×60.
    let o = dir.path().join("steps");
    ok(&[
        "prep",
        s(photo(1)),
        "--lens",
        "drone-wide",
        "--rotate",
        "90",
        "--crop-aspect",
        "1:1",
        "--photo-size",
        "60x60",
        "--no-resize",
        "--colour",
        "colour",
        "--out",
        s(&o),
    ]);
    let stepped = image::open(o.join("photo_1.png")).unwrap().to_rgb8();
    assert_eq!(stepped.dimensions(), (60, 60));

    // predict: train a tiny run on pinhole renders taken with the drone's K (160×120,
    // fx = 88 px), then predict the photo pair with the photo options and the pinhole pair
    // without: the two must agree.
    let train_data = generate(
        dir.path(),
        "train",
        serde_json::json!({"width": PHOTO.0, "height": PHOTO.1, "focal_px": 88}),
        24,
        5,
    );
    let model = dir.path().join("model.json");
    std::fs::write(
        &model,
        r#"{"layers":[{"type":"conv","filters":8,"kernel":3},{"type":"pool"},
            {"type":"conv","filters":16,"kernel":3},{"type":"pool"},{"type":"dense","units":32}]}"#,
    )
    .unwrap();
    let run = dir.path().join("run");
    ok(&[
        "train",
        "--data",
        s(&train_data),
        "--out",
        s(&run),
        "--model",
        s(&model),
        "--epochs",
        "30",
        "--batch",
        "4",
        "--lr",
        "0.003",
        "--size",
        "64x48",
        "--layout",
        "channels",
        "--colour",
        "grey",
        "--val-fraction",
        "0",
        "--quiet",
    ]);
    let predict = |left: &Path, right: &Path, extra: &[&str]| -> f64 {
        let mut args = vec![
            "predict",
            "--run",
            s(&run),
            "--json",
            "--left",
            s(left),
            "--right",
            s(right),
        ];
        args.extend(extra);
        let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        v["distance_m"].as_f64().unwrap()
    };
    let on_pinhole = predict(pinhole(1), pinhole(2), &[]);
    let on_photos = predict(photo(1), photo(2), &["--lens", "drone-wide"]);
    let on_raw = predict(photo(1), photo(2), &[]);
    eprintln!(
        "predict: pinhole {on_pinhole:.4} m, photos undistorted {on_photos:.4} m, photos raw \
         {on_raw:.4} m, truth {truth:.4} m"
    );
    assert!(
        (on_photos - on_pinhole).abs() <= 0.02 * on_pinhole.abs().max(0.1),
        "photos {on_photos} vs pinhole {on_pinhole}"
    );
    // Skipping the undistortion moves the prediction much further (here ≈ 15× as far).
    assert!(
        (on_raw - on_pinhole).abs() > 3.0 * (on_photos - on_pinhole).abs(),
        "raw {on_raw}, undistorted {on_photos}, pinhole {on_pinhole}"
    );
    keep_photos(&photos, truth);

    // A calibrated rig: --baseline scales the answer by its ratio to the training baseline
    // (the thesis rig's 1 m), a calibration file's `baseline_m` does the same unasked.
    let json = |left: &Path, right: &Path, extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["predict", "--run", s(&run), "--json", "--left", s(left)];
        args.extend(["--right", s(right)]);
        args.extend(extra);
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let doubled = json(
        photo(1),
        photo(2),
        &["--lens", "drone-wide", "--baseline", "2"],
    );
    // (The labels' baseline is 1 m up to the rounding of the camera positions.)
    assert!((doubled["baseline_factor"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert!((doubled["distance_m"].as_f64().unwrap() - 2.0 * on_photos).abs() < 1e-8);
    let half = dir.path().join("drone-rig.json");
    let mut rig: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    rig["baseline_m"] = 0.5.into();
    std::fs::write(&half, rig.to_string()).unwrap();
    let halved = json(photo(1), photo(2), &["--calibration", s(&half)]);
    assert!((halved["distance_m"].as_f64().unwrap() - 0.5 * on_photos).abs() < 1e-8);
    // --match-camera: a pinhole pair taken with a wider lens (fx 70 instead of the training
    // data's 88) is resampled to the training camera and then reads like the pinhole pair; as
    // taken, it is flagged as another camera.
    let wide_k = Intrinsics {
        fx: 70.0,
        fy: 70.0,
        ..*lens.intrinsics()
    };
    let wider = [1u32, 2].map(|view| {
        let render = image::open(data.join(format!("images/000000_{view}.png")))
            .unwrap()
            .to_rgb8();
        let path = photos.join(format!("wider_{view}.png"));
        reproject_pinhole(&render, &render_k, &wide_k)
            .unwrap()
            .save(&path)
            .unwrap();
        path
    });
    // With the rig's baseline given: photos without one are answered for an assumed baseline,
    // which is a warning of its own.
    let wider_lens = [
        "--K",
        "70,70,79.5,59.5",
        "--dist",
        "0,0,0,0",
        "--baseline",
        "1",
    ];
    let unmatched = json(&wider[0], &wider[1], &wider_lens);
    let flagged = unmatched["warnings"].as_array().unwrap();
    assert!(
        flagged.iter().any(|w| w["kind"] == "intrinsics"),
        "{unmatched}"
    );
    let mut matched_args = wider_lens.to_vec();
    matched_args.push("--match-camera");
    let matched = json(&wider[0], &wider[1], &matched_args);
    assert_eq!(
        matched["matched_camera"],
        serde_json::json!([88.0, 88.0, 79.5, 59.5])
    );
    assert_eq!(
        matched["warnings"].as_array().unwrap().len(),
        0,
        "{matched}"
    );
    let m = matched["distance_m"].as_f64().unwrap();
    let u = unmatched["distance_m"].as_f64().unwrap();
    eprintln!("wider pair: matched {m:.4} m, unmatched {u:.4} m, pinhole {on_pinhole:.4} m");
    assert!(
        (m - on_pinhole).abs() <= 0.03 * on_pinhole,
        "{m} vs {on_pinhole}"
    );
    assert!(
        3.0 * (m - on_pinhole).abs() < (u - on_pinhole).abs(),
        "matching the camera brings the answer closer: {m} vs {u} (pinhole {on_pinhole})"
    );
    let e = fails(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&wider[0]),
        "--right",
        s(&wider[1]),
        "--match-camera",
    ]);
    assert!(e.contains("undistort"), "{e}");

    // Errors name the flag or the file.
    let e = fails(&[
        "prep",
        s(photo(1)),
        "--out",
        s(&o),
        "--K",
        "88,88,79.5",
        "--dist",
        "0,0,0,0",
    ]);
    assert!(e.contains("--K") && e.contains("fx,fy,cx,cy"), "{e}");
    let e = fails(&[
        "prep",
        s(photo(1)),
        "--out",
        s(&o),
        "--K",
        "88,88,79.5,59.5",
        "--dist",
        "0,0",
    ]);
    assert!(e.contains("--dist") && e.contains("got 2"), "{e}");
    let e = fails(&[
        "prep",
        s(photo(1)),
        "--out",
        s(&o),
        "--K",
        "40,40,79.5,59.5",
        "--dist",
        "-1,0,0,0",
    ]);
    assert!(
        e.contains("photo_1.png") && e.contains("fold") && e.contains("--K/--dist"),
        "{e}"
    );
    let e = fails(&[
        "prep",
        s(photo(1)),
        "--out",
        s(&o),
        "--lens",
        "fisheye-9000",
    ]);
    assert!(e.contains("--lens") && e.contains("drone-wide"), "{e}");
    let e = fails(&["prep", s(photo(1)), "--out", s(&o), "--crop-aspect", "4x3"]);
    assert!(e.contains("--crop-aspect"), "{e}");
    let e = fails(&["prep", s(photo(1)), "--out", s(&o), "--rotate", "45"]);
    assert!(e.contains("--rotate") && e.contains("45"), "{e}");
    let broken = dir.path().join("broken.jpg");
    std::fs::write(&broken, b"\xff\xd8\xff not really a jpeg").unwrap();
    let e = fails(&["prep", s(&broken), "--out", s(&o), "--lens", "drone-wide"]);
    assert!(e.contains("broken.jpg") && e.contains("decode"), "{e}");
    let e = fails(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(photo(1)),
        "--right",
        s(&stepped_path(&o)),
        "--lens",
        "drone-wide",
    ]);
    assert!(e.contains("photo_1.png") && e.contains("same size"), "{e}");
    let e = fails(&[
        "prep",
        s(photo(1)),
        "--out",
        s(&o),
        "--calibration",
        s(&dir.path().join("nope.json")),
    ]);
    assert!(
        e.contains("--calibration") && e.contains("nope.json"),
        "{e}"
    );
}

/// With `PARALLAX_REAL_PHOTOS_OUT=DIR`, copy the synthetic photos, their pinhole images and
/// the true distance (`truth.json`) to DIR, for the worked example of `docs/real-photos.md`.
fn keep_photos(photos: &Path, truth: f64) {
    let Some(out) = std::env::var_os("PARALLAX_REAL_PHOTOS_OUT") else {
        return;
    };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).unwrap();
    for f in [
        "photo_1.png",
        "photo_2.png",
        "pinhole_1.png",
        "pinhole_2.png",
    ] {
        std::fs::copy(photos.join(f), out.join(f)).unwrap();
    }
    let truth = serde_json::json!({"distance_m": truth, "lens": "drone-wide",
        "K": [[88.0, 0.0, 79.5], [0.0, 88.0, 59.5], [0.0, 0.0, 1.0]]});
    std::fs::write(out.join("truth.json"), truth.to_string()).unwrap();
}

/// The 60×60 output of the steps check, as a mismatched "right" photo.
fn stepped_path(dir: &Path) -> std::path::PathBuf {
    dir.join("photo_1.png")
}
