//! Real rectified photograph pairs with ground truth (`tests/real-photos/middlebury`, licence in
//! its README) through `predict`'s photo path with each scene's two-camera calibration file and
//! the shipped network: a short-baseline pair is answered through a zoom on its middle, no
//! answer is `ok` while more than 10 % off, one photograph given as both views and the views
//! swapped have no answer, and views of two different scenes are never `ok`. `experiment real-photos` reports the same inputs, and those of a folder of scenes in
//! the archive's layout (`--scenes`).

mod common;
use common::{parallax_fails as fails, parallax_ok as ok, path_str as s};

use std::path::Path;

use parallax::real_pairs::{RealPair, SHIPPED};

/// `predict --json` through the photo path of a rectified pair with its two-camera
/// calibration file `rig`, and `extra` arguments: the JSON answer.
fn answer(rig: &Path, left: &Path, right: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "predict",
        "--json",
        "--left",
        s(left),
        "--right",
        s(right),
        "--calibration",
        s(rig),
        "--crop-aspect",
        "4:3",
        "--match-camera",
    ];
    args.extend(extra);
    serde_json::from_str(&ok(&args)).unwrap()
}

/// [`answer`] as (distance, verdict, check).
fn predict(rig: &Path, left: &Path, right: &Path) -> (f64, String, String) {
    let json = answer(rig, left, right, &[]);
    (
        json["distance_m"].as_f64().unwrap(),
        json["verdict"].as_str().unwrap().to_string(),
        json["check"].as_str().unwrap().to_string(),
    )
}

#[test]
fn a_short_baseline_pair_is_answered_through_a_zoom_on_its_middle() {
    // Motorcycle: 0.19 m baseline, the target 2.26 m away moves by about 15 px at the
    // network's input, below the 20–119 px of its training targets (1.5–8.7 m at 1 m).
    let dir = tempfile::tempdir().unwrap();
    let pair = SHIPPED[1].load().unwrap();
    assert_eq!(pair.name, "Motorcycle");
    let (left, right, rig) = (
        dir.path().join("left.png"),
        dir.path().join("right.png"),
        dir.path().join("rig.json"),
    );
    save(&pair.left, &left);
    save(&pair.right, &right);
    std::fs::write(&rig, pair.calibration_json()).unwrap();
    let truth = pair.rig_centre_target().unwrap().distance_m;
    // As the photos are: everything moves too little, no answer.
    let plain = answer(&rig, &left, &right, &["--no-zoom"]);
    assert_eq!(plain["verdict"], "no_answer", "{plain}");
    assert!(plain.get("zoom").is_none());
    // Zoomed on the middle (about ×3.3: 15 px to the trained disparities' middle, 49 px).
    let zoomed = answer(&rig, &left, &right, &[]);
    let zoom = zoomed["zoom"].as_f64().unwrap();
    assert!((2.8..3.8).contains(&zoom), "{zoomed}");
    let distance = zoomed["distance_m"].as_f64().unwrap();
    assert_eq!(zoomed["verdict"], "ok", "{zoomed}");
    assert!(
        (distance / truth - 1.0).abs() < 0.05,
        "{distance} m for {truth} m"
    );
    // The interval is around the scaled answer.
    let [low, high] = [0, 1].map(|i| zoomed["interval_m"][i].as_f64().unwrap());
    assert!(
        low < distance && distance < high && high < 1.1 * distance,
        "{zoomed}"
    );
}

fn save(image: &image::RgbImage, path: &Path) {
    image.save(path).unwrap();
}

#[test]
fn real_pairs_are_never_answered_ok_when_wrong_and_inputs_without_an_answer_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let pairs: Vec<RealPair> = SHIPPED.iter().map(|scene| scene.load().unwrap()).collect();
    for (i, pair) in pairs.iter().enumerate() {
        let left = dir.path().join(format!("{i}-left.png"));
        let right = dir.path().join(format!("{i}-right.png"));
        let rig = dir.path().join(format!("{i}-rig.json"));
        save(&pair.left, &left);
        save(&pair.right, &right);
        std::fs::write(&rig, pair.calibration_json()).unwrap();
        let truth = pair.rig_centre_target().unwrap().distance_m;

        let (answer, verdict, check) = predict(&rig, &left, &right);
        let error = (answer - truth).abs() / truth;
        assert!(
            verdict != "ok" || error <= 0.10,
            "{}: ok for {answer:.2} m, truth {truth:.2} m",
            pair.name
        );
        assert!(!check.is_empty() || verdict == "ok", "{}", pair.name);

        // One photo twice — the same file, or a copy under another name: the calibration
        // resamples view 1 alone, so only the files show it.
        let copy = dir.path().join(format!("{i}-copy.png"));
        std::fs::copy(&left, &copy).unwrap();
        for second in [&left, &copy] {
            let (_, verdict, check) = predict(&rig, &left, second);
            assert_eq!(
                (verdict.as_str(), check.as_str()),
                ("no_answer", "identical"),
                "{}",
                pair.name
            );
        }

        // Swapped, view 1's lens moves the wrong photo by the principal points' offset too:
        // what is left is negative parallax or shifts too small for any trained distance.
        let (_, verdict, check) = predict(&rig, &right, &left);
        assert!(
            verdict == "no_answer" && ["negative_parallax", "farther"].contains(&check.as_str()),
            "{}: swapped gave {verdict} ({check})",
            pair.name
        );

        // The next scene's right view at this scene's size.
        let next = &pairs[(i + 1) % pairs.len()];
        let other = image::imageops::resize(
            &next.right,
            pair.left.width(),
            pair.left.height(),
            image::imageops::FilterType::Triangle,
        );
        let other_path = dir.path().join(format!("{i}-other.png"));
        save(&other, &other_path);
        let (_, verdict, check) = predict(&rig, &left, &other_path);
        assert_eq!(
            verdict, "no_answer",
            "{} with {}'s right view ({check})",
            pair.name, next.name
        );
    }
}

/// The rows of the report's answers table for `scene`.
fn scene_rows(report: &str, scene: &str) -> usize {
    let start = format!("| {scene} |");
    report.lines().filter(|l| l.starts_with(&start)).count()
}

#[test]
fn experiment_real_photos_reports_every_input_of_every_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exp");
    ok(&["experiment", "real-photos", "--out", s(&out)]);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for scene in &SHIPPED {
        let rows = scene_rows(&report, scene.name);
        assert_eq!(rows, 4, "{}: one row per input\n{report}", scene.name);
        assert!(
            out.join("photos")
                .join(scene.name)
                .join("calib.txt")
                .is_file()
        );
    }
    for heading in [
        "## Verdicts by input",
        "## Against the goals",
        "| one view twice | 0 of 3 | 0 of 3 | 3 of 3 |",
    ] {
        assert!(report.contains(heading), "{heading}\n{report}");
    }
    let err = fails(&[
        "experiment",
        "real-photos",
        "--out",
        s(&dir.path().join("b")),
        "--model",
        "thesis-a",
    ]);
    assert!(
        err.contains("do not apply to `experiment real-photos`"),
        "{err}"
    );
}

#[test]
fn experiment_real_photos_reads_a_scenes_folder_in_the_archive_layout() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    for scene in &SHIPPED[1..] {
        scene.files().write_to(&scenes.join(scene.name)).unwrap();
    }
    // `experiment NAME --out DIR/OUT --scenes DIR/scenes`.
    let args = |name: &'static str, out: &str| {
        let out = dir.path().join(out);
        let scenes = s(&scenes).to_string();
        ["experiment", name, "--out", s(&out), "--scenes", &scenes].map(String::from)
    };
    fn strs(a: &[String; 6]) -> [&str; 6] {
        a.each_ref().map(String::as_str)
    }
    ok(&strs(&args("real-photos", "exp")));
    let out = dir.path().join("exp");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for scene in &SHIPPED {
        let rows = scene_rows(&report, scene.name);
        // Only the folder's scenes, one row per input each.
        let expected = if scene.name == "Adirondack" { 0 } else { 4 };
        assert_eq!(rows, expected, "{}\n{report}", scene.name);
    }
    assert!(report.contains("2 real photograph pairs"), "{report}");
    assert!(
        report.contains("| two scenes | 0 of 2 | 0 of 2 | 2 of 2 |"),
        "{report}"
    );
    // A folder without its ground truth is refused naming what is missing; `--scenes` belongs
    // to real-photos alone.
    std::fs::remove_file(scenes.join("Recycle/disp0GT.png")).unwrap();
    let err = fails(&strs(&args("real-photos", "b")));
    assert!(err.contains("Recycle: no ground truth"), "{err}");
    let err = fails(&strs(&args("generalise", "c")));
    assert!(err.contains("--scenes applies only to"), "{err}");
}
