//! `parallax experiment`: both experiments run end to end in their quick form and write a
//! report whose tables, commands and plots are really there.

mod common;

use common::parallax;

/// Run one experiment quickly and return its folder and report text.
fn run_quick(name: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exp");
    let result = parallax(&[
        "experiment",
        name,
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "3",
    ]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        result.status.success(),
        "experiment {name} failed:\n{stderr}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    (dir, report)
}

/// Every `![..](path)` image of the report exists and decodes as a PNG.
fn assert_images_exist(root: &std::path::Path, report: &str) {
    let mut count = 0;
    for part in report.split("](").skip(1) {
        let Some(path) = part.split(')').next() else {
            continue;
        };
        if !path.ends_with(".png") {
            continue;
        }
        let img = image::open(root.join(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(img.width() > 100, "{path} is a real plot");
        count += 1;
    }
    assert!(count >= 3, "the report shows its plots ({count})");
}

#[test]
fn first_results_writes_a_report_with_both_models_steps_and_plots() {
    let (dir, report) = run_quick("first-results");
    let root = dir.path().join("exp");
    for needle in [
        "| thesis-a (parallax trainer) | 6 |",
        "| parallax | 6 |",
        "11.1–16.5 %",
        "QUICK SMOKE RUN",
        "parallax generate scenes/first-results.json --out data/train --pairs 25 --seed 3",
        "parallax train --out runs/parallax",
        "**total**",
        "logical cores",
    ] {
        assert!(
            report.contains(needle),
            "report lacks {needle:?}:\n{report}"
        );
    }
    assert_images_exist(&root, &report);
    // The steps' datasets and runs are left for the user to inspect.
    assert!(root.join("data/test/manifest.json").is_file());
    assert!(root.join("runs/thesis-a/config.json").is_file());
    // Re-running into the same folder is refused instead of mixing two runs.
    let again = parallax(&[
        "experiment",
        "first-results",
        "--quick",
        "--out",
        root.to_str().unwrap(),
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("is not empty"));
}

#[test]
fn unseen_object_reports_table_5_1_and_both_fine_tunes() {
    let (dir, report) = run_quick("unseen-object");
    let root = dir.path().join("exp");
    for needle in [
        "Table 5.1 layout, thesis-b",
        "Table 5.1 layout, parallax",
        "| average error |",
        "| thesis (Table 5.1) | 250 | – | 2.215 m |",
        "| thesis-b | ",
        "| parallax | ",
        "40.62 s",
        "fine-tune parallax on vases",
    ] {
        assert!(
            report.contains(needle),
            "report lacks {needle:?}:\n{report}"
        );
    }
    assert_images_exist(&root, &report);
    // Fine-tuning started from the monkey weights.
    let config = std::fs::read_to_string(root.join("runs/parallax-vase/config.json")).unwrap();
    assert!(config.contains("runs/parallax"), "{config}");
}

#[test]
fn simulated_photo_compares_plain_and_randomised_training_through_the_photo_path() {
    let (dir, report) = run_quick("simulated-photo");
    let root = dir.path().join("exp");
    for needle in [
        "| trained on plain renders, photos undistorted |",
        "| trained on randomised renders, photos as taken |",
        "3.45 m predicted for 0.13 m",
        "Domain randomisation changes the photo MAPE",
        "--calibration photos/labels/000000.json",
        "distance",
        "| default network, photos calibrated |",
        "| default network, photos as taken |",
        "parallax generate scenes/photo-test-parallel.json --out photos-parallel",
        "parallax train --out runs/default --data data/varied",
    ] {
        assert!(
            report.contains(needle),
            "report lacks {needle:?}:\n{report}"
        );
    }
    assert_images_exist(&root, &report);
    // The photos really are distorted: their labels carry the lens.
    let label = std::fs::read_to_string(root.join("photos/labels/000000.json")).unwrap();
    assert!(label.contains("-0.18"), "{label}");
    // The default network's photos: the parallel rig through the same lens, no disparity maps.
    let label: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("photos-parallel/labels/000000.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(label["rig"]["kind"], "parallel");
    assert_eq!(label["cameras"][0]["dist_coeffs"][0], -0.18);
    assert!(label["cameras"][0].get("disparity").is_none(), "{label}");
}

#[test]
fn lighting_reports_the_error_per_sun_elevation_for_both_networks() {
    let (dir, report) = run_quick("lighting");
    let root = dir.path().join("exp");
    for needle in [
        "| 10° |",
        "| 80° |",
        "fixed-sun MAPE",
        "random-sun MAPE",
        "(best elevation)",
        "--by sweep_value",
    ] {
        assert!(
            report.contains(needle),
            "report lacks {needle:?}:\n{report}"
        );
    }
    assert_images_exist(&root, &report);
}

#[test]
fn generalise_reports_every_held_out_family_per_band_and_the_out_of_the_box_check() {
    let (dir, report) = run_quick("generalise");
    let root = dir.path().join("exp");
    for needle in [
        "| varied rooms (training family) |",
        "| thesis rooms |",
        "| thesis rooms, targets moved |",
        "| objects left out |",
        "| room styles left out |",
        "| placements left out |",
        "| rooms with a ceiling |",
        "| far targets in halls |",
        "0.2–2 m: pairs / MAPE / MAE / largest",
        "4–8.7 m",
        "8.7–40 m",
        "| 95 % interval |",
        "± 1.96 standard errors",
        "| truth in the answers' 90 % intervals |",
        "## Errors against the stated intervals",
        "plots/intervals-varied-rooms.png",
        "Out-of-the-box check",
        "| thesis rooms, targets moved 2.5 m |",
        "parallax train --out runs/default --data data/varied-train",
        "QUICK SMOKE RUN",
        "**total**",
    ] {
        assert!(
            report.contains(needle),
            "report lacks {needle:?}:\n{report}"
        );
    }
    assert_images_exist(&root, &report);
    // The varied run is left where the report says, trained on the parallel rig with the
    // default (stereo) network, and usable on data rendered at another size.
    let config = std::fs::read_to_string(root.join("runs/default/config.json")).unwrap();
    assert!(config.contains("stereo"), "{config}");
    assert!(config.contains("parallel"), "{config}");
    // The default network's recipe (docs/training.md): MAE on log distance, cosine decay.
    let run: serde_json::Value = serde_json::from_str(&config).unwrap();
    assert_eq!(run["loss"], "mae");
    assert_eq!(run["lr_schedule"], "cosine");
    assert_eq!(run["mirror"], true);
    let other_size = root.join("other-size");
    common::parallax_ok(&[
        "generate",
        root.join("scenes/varied-heldout-styles.json")
            .to_str()
            .unwrap(),
        "--out",
        other_size.to_str().unwrap(),
        "--pairs",
        "3",
        "--width",
        "160",
        "--height",
        "120",
    ]);
    let eval = common::parallax_ok(&[
        "eval",
        "--run",
        root.join("runs/default").to_str().unwrap(),
        "--data",
        other_size.to_str().unwrap(),
        "--json",
    ]);
    assert!(eval.contains("\"count\":3"), "{eval}");
}
