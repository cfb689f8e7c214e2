//! The network that ships in the binary (`trainer/default-run`): `predict` without `--run`
//! answers rendered pairs of the default training recipe it never saw within a few percent,
//! judged `ok` with a 90 % interval within ±10 %, refuses the same pairs given as one view
//! twice (with no interval), and refuses them with the views swapped (by their negative
//! parallax, or by the network's pair check where the matches go both ways); black, white and
//! noise frames have no answer; and view 1 of one pair of the thesis rooms with view 2 of
//! another (one room from two unrelated viewpoints) has none either.

mod common;
use common::{parallax_ok as ok, path_str as s};

/// `predict --json` without `--run`: (distance, verdict, check).
fn predict(first: &std::path::Path, second: &std::path::Path) -> (f64, String, String) {
    let (d, verdict, check, _) = predict_with_interval(first, second);
    (d, verdict, check)
}

/// `predict --json` without `--run` with `more` flags: its JSON.
fn predict_json(
    first: &std::path::Path,
    second: &std::path::Path,
    more: &[&str],
) -> serde_json::Value {
    let mut args = vec![
        "predict",
        "--json",
        "--left",
        s(first),
        "--right",
        s(second),
    ];
    args.extend_from_slice(more);
    serde_json::from_str(&ok(&args)).unwrap()
}

/// `predict --json` without `--run`: (distance, verdict, check, 90 % interval).
fn predict_with_interval(
    first: &std::path::Path,
    second: &std::path::Path,
) -> (f64, String, String, Option<[f64; 2]>) {
    let p = predict_json(first, second, &[]);
    let interval = p["interval_m"]
        .as_array()
        .map(|ends| [0, 1].map(|i| ends[i].as_f64().unwrap_or(f64::NAN)));
    (
        p["distance_m"].as_f64().unwrap(),
        p["verdict"].as_str().unwrap().to_string(),
        p["check"].as_str().unwrap().to_string(),
        interval,
    )
}

/// `pairs` pairs of the shipped scene file `scene` (under `scenes/scenes/`), seed 4242, at
/// the training data's 128×96, in a folder of `dir`.
fn generate(dir: &std::path::Path, scene: &str, pairs: u32) -> std::path::PathBuf {
    let data = dir.join("data");
    let scene = format!("{}/scenes/scenes/{scene}", env!("CARGO_MANIFEST_DIR"));
    let pairs = pairs.to_string();
    ok(&[
        "generate",
        &scene,
        "--out",
        s(&data),
        "--pairs",
        &pairs,
        "--seed",
        "4242",
        "--width",
        "128",
        "--height",
        "96",
        "--quiet",
    ]);
    data
}

#[test]
fn the_shipped_network_answers_new_rooms_and_refuses_inputs_without_an_answer() {
    let dir = tempfile::tempdir().unwrap();
    let data = generate(dir.path(), "varied-rooms.json", 6);
    let mut answered = 0;
    for i in 0..6 {
        let view = |v: u32| data.join(format!("images/{i:06}_{v}.png"));
        let label: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(data.join(format!("labels/{i:06}.json"))).unwrap(),
        )
        .unwrap();
        let truth = label["distance_m"].as_f64().unwrap();
        let (d, verdict, check, interval) = predict_with_interval(&view(1), &view(2));
        if verdict == "ok" {
            answered += 1;
            let error = (d - truth).abs() / truth;
            assert!(
                error < 0.10,
                "pair {i}: {d:.3} m for {truth:.3} m, judged ok"
            );
            // The shipped interval head: an ok answer's 90 % interval lies within ±10 %.
            let [low, high] = interval.unwrap_or([f64::NAN; 2]);
            assert!(
                low < d && d < high && high <= 1.1 * d + 1e-9,
                "pair {i}: {d:.3} m with interval {interval:?}"
            );
        }
        assert_ne!(verdict, "no_answer", "pair {i}: refused ({check})");
        let (_, verdict, check, interval) = predict_with_interval(&view(1), &view(1));
        assert_eq!(
            (verdict.as_str(), check.as_str(), interval),
            ("no_answer", "identical", None),
            "pair {i}"
        );
        let (_, verdict, check) = predict(&view(2), &view(1));
        assert_eq!(
            verdict, "no_answer",
            "pair {i} swapped: {verdict} ({check})"
        );
    }
    assert!(answered >= 4, "only {answered} of 6 pairs judged ok");
}

#[test]
fn the_shipped_network_refuses_one_room_seen_from_two_unrelated_viewpoints() {
    let dir = tempfile::tempdir().unwrap();
    let data = generate(dir.path(), "experiments/thesis-parallel-moved.json", 8);
    let view = |i: usize, v: u32| data.join(format!("images/{i:06}_{v}.png"));
    let mut by_rows = 0;
    for i in 0..8 {
        // The walls of one room match here and there: the block matches and the pair check
        // alone let 15 in 100 such inputs of the thesis rooms through as `ok`.
        let (_, verdict, check) = predict(&view(i, 1), &view((i + 4) % 8, 2));
        assert_eq!(
            verdict, "no_answer",
            "view 1 of {i}, view 2 of another: {check}"
        );
        by_rows += usize::from(check == "rows_differ");
        // The pair itself still lines up.
        let (_, verdict, check) = predict(&view(i, 1), &view(i, 2));
        assert_ne!(verdict, "no_answer", "pair {i}: refused ({check})");
    }
    assert!(
        by_rows >= 4,
        "only {by_rows} of 8 refused as not lining up row by row"
    );
}

#[test]
fn photos_of_an_unknown_camera_or_rig_are_not_answered_ok() {
    // Rendered pairs scaled up to 256×192 stand for photos: the preprocessing shrinks them
    // back, but nothing tells the network which camera or baseline took them.
    let dir = tempfile::tempdir().unwrap();
    let data = generate(dir.path(), "varied-rooms.json", 6);
    let photo = |i: usize, v: u32| {
        let path = dir.path().join(format!("photo_{i}_{v}.png"));
        let view = image::open(data.join(format!("images/{i:06}_{v}.png"))).unwrap();
        view.resize_exact(256, 192, image::imageops::FilterType::Triangle)
            .save(&path)
            .unwrap();
        path
    };
    let kinds = |p: &serde_json::Value| -> Vec<String> {
        p["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w["kind"].as_str().unwrap().to_string())
            .collect()
    };
    // The training camera (fx = 1.389 × the width, centred) at 256×192, and its 1 m rig.
    let training_rig = [
        "--K",
        "355.5556,355.5556,127.5,95.5",
        "--dist",
        "0,0,0,0",
        "--baseline",
        "1",
    ];
    let mut answered_with_rig = 0;
    for i in 0..6 {
        let (first, second) = (photo(i, 1), photo(i, 2));
        let p = predict_json(&first, &second, &[]);
        let verdict = p["verdict"].as_str().unwrap();
        assert_ne!(verdict, "ok", "pair {i} without camera or baseline: {p}");
        assert!(
            kinds(&p).contains(&"camera_unknown".into()) && kinds(&p).contains(&"baseline".into()),
            "pair {i}: {:?}",
            kinds(&p)
        );
        if verdict == "uncertain" && p["check"] == "domain" {
            let reason = p["reason"].as_str().unwrap();
            assert!(reason.contains("the photos' camera is unknown"), "{reason}");
            assert!(reason.contains("the training rig's 1.000 m"), "{reason}");
        }
        let p = predict_json(&first, &second, &training_rig);
        assert!(
            !kinds(&p)
                .iter()
                .any(|k| k == "camera_unknown" || k == "baseline"),
            "pair {i} with the training camera and rig: {:?}",
            kinds(&p)
        );
        answered_with_rig += usize::from(p["verdict"] == "ok");
    }
    assert!(
        answered_with_rig >= 3,
        "only {answered_with_rig} of 6 answered ok with the camera and baseline given"
    );
}

#[test]
fn the_shipped_network_refuses_black_white_and_noise_frames() {
    let dir = tempfile::tempdir().unwrap();
    let frame = |name: &str, pixel: &dyn Fn(u32, u32) -> [u8; 3]| {
        let path = dir.path().join(name);
        image::RgbImage::from_fn(128, 96, |x, y| image::Rgb(pixel(x, y)))
            .save(&path)
            .unwrap();
        path
    };
    // Independent noise per frame: a hash of the pixel and the frame's seed.
    let noise = |seed: u64| {
        move |x: u32, y: u32| {
            let h = dataset::splitmix64(seed ^ (u64::from(y) << 16 | u64::from(x)));
            [h as u8, (h >> 8) as u8, (h >> 16) as u8]
        }
    };
    let black = frame("black.png", &|_, _| [0, 0, 0]);
    let white = frame("white.png", &|_, _| [255, 255, 255]);
    let noise_1 = frame("noise_1.png", &noise(1));
    let noise_2 = frame("noise_2.png", &noise(2));
    for (first, second, check) in [
        (&black, &black, "identical"),
        (&white, &white, "identical"),
        (&black, &white, "texture"),
        (&noise_1, &noise_2, "correspondence"),
    ] {
        let (_, verdict, got) = predict(first, second);
        assert_eq!(
            (verdict.as_str(), got.as_str()),
            ("no_answer", check),
            "{first:?} {second:?}"
        );
    }
}
