//! End-to-end tests of COCO annotations: `generate --coco`, the `coco` recipe key,
//! `parallax coco`, shards and `merge`, `verify` (small images, few pairs).

mod common;
use common::{assert_same_files, file_tree, parallax, parallax_fails, path_str, succeeded as ok};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

fn generate(scene: Option<&Path>, out: &Path, pairs: u32, extra: &[&str]) -> String {
    let pairs = pairs.to_string();
    let mut args = vec!["generate"];
    if let Some(scene) = scene {
        args.push(path_str(scene));
    }
    args.extend_from_slice(&["--out", path_str(out), "--pairs", &pairs, "--seed", "3"]);
    args.extend_from_slice(&["--width", "96", "--height", "72", "--quiet"]);
    args.extend_from_slice(extra);
    ok(parallax(&args))
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A number, or every number of an array.
fn u64s(v: &Value) -> Vec<u64> {
    match v.as_array() {
        Some(items) => items.iter().flat_map(u64s).collect(),
        None => vec![v.as_u64().expect("a whole number")],
    }
}

/// The files of a tree whose path starts with `prefix`.
fn under(tree: &BTreeMap<String, Vec<u8>>, prefix: &str) -> BTreeMap<String, Vec<u8>> {
    tree.iter()
        .filter(|(k, _)| k.starts_with(prefix))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// Check a dataset's COCO files against its labels: one image per pair with the label's file
/// name and size, the target flagged once per view with the label's pixel count, no empty
/// box, ids as documented, and the same categories in both files. Returns the annotations.
fn check_against_labels(dir: &Path, pairs: u64) -> usize {
    let mut total = 0;
    let files = [1, 2].map(|k| json(&dir.join(format!("annotations/coco_{k}.json"))));
    assert_eq!(files[0]["categories"], files[1]["categories"]);
    for (k, file) in files.iter().enumerate() {
        let images = file["images"].as_array().unwrap();
        assert_eq!(images.len() as u64, pairs);
        let annotations = file["annotations"].as_array().unwrap();
        for (i, image) in images.iter().enumerate() {
            let label = json(&dir.join(format!("labels/{i:06}.json")));
            let camera = &label["cameras"][k];
            assert_eq!(image["id"], i as u64);
            assert_eq!(image["file_name"], camera["image"]);
            assert_eq!(image["width"], camera["image_size"]["width"]);
            assert_eq!(image["height"], camera["image_size"]["height"]);
            let mine: Vec<&Value> = annotations
                .iter()
                .filter(|a| a["image_id"] == i as u64)
                .collect();
            let targets: Vec<&&Value> = mine
                .iter()
                .filter(|a| a["parallax_target"] == true)
                .collect();
            assert_eq!(targets.len(), 1, "one target in view {k} of pair {i}");
            assert_eq!(targets[0]["parallax_id"], label["target"]["id"]);
            assert_eq!(targets[0]["area"], camera["target_pixels"]);
            for a in &mine {
                let id = a["parallax_id"].as_u64().unwrap();
                assert_eq!(a["id"].as_u64().unwrap(), i as u64 * 65536 + id);
                assert_eq!(a["iscrowd"], 0);
                let bbox = u64s(&a["bbox"]);
                assert!(bbox[2] > 0 && bbox[3] > 0, "{a}");
                assert!(bbox[0] + bbox[2] <= 96 && bbox[1] + bbox[3] <= 72, "{a}");
                assert!(a["area"].as_u64().unwrap() <= bbox[2] * bbox[3], "{a}");
                assert_eq!(a["segmentation"]["size"], serde_json::json!([72, 96]));
            }
            total += mine.len();
        }
    }
    total
}

#[test]
fn generate_coco_equals_the_coco_command_and_verifies() {
    let tmp = tempfile::tempdir().unwrap();
    let with = tmp.path().join("with");
    let without = tmp.path().join("without");
    generate(None, &with, 6, &["--coco"]);
    generate(None, &without, 6, &[]);
    let before = file_tree(&without);
    assert!(under(&before, "annotations/").is_empty());
    // Nothing but the annotations and the manifest differ from a run without them.
    let coco_tree = file_tree(&with);
    let pairs_only = |t: &BTreeMap<String, Vec<u8>>| {
        t.iter()
            .filter(|(k, _)| !k.starts_with("annotations/") && *k != "manifest.json")
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect::<BTreeMap<_, _>>()
    };
    assert_same_files(&pairs_only(&before), &pairs_only(&coco_tree), "pair files");
    let manifest = json(&with.join("manifest.json"));
    assert_eq!(manifest["coco"], true);
    assert!(manifest["files"]["annotations/coco_1.json"].is_string());
    assert!(json(&without.join("manifest.json")).get("coco").is_none());

    let out = ok(parallax(&["coco", path_str(&without)]));
    assert!(out.contains("6 pairs"), "{out}");
    // The whole folder, manifest included, is what `generate --coco` wrote.
    assert_same_files(&coco_tree, &file_tree(&without), "coco command");
    assert!(
        check_against_labels(&with, 6) >= 24,
        "targets, pedestals, floors, walls"
    );
    let out = ok(parallax(&["verify", path_str(&without), "--quiet"]));
    assert!(out.contains("0 files differ"), "{out}");
    // Run again, it rewrites the same bytes.
    ok(parallax(&["coco", path_str(&without)]));
    assert_same_files(&coco_tree, &file_tree(&without), "coco run twice");

    // An annotation file that disagrees with the id PNGs fails verify even when the manifest
    // was updated to match it.
    let path = with.join("annotations/coco_2.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let edited = text.replacen("\"iscrowd\":0", "\"iscrowd\":1", 1);
    assert_ne!(edited, text);
    std::fs::write(&path, &edited).unwrap();
    let mut manifest = json(&with.join("manifest.json"));
    manifest["files"]["annotations/coco_2.json"] = dataset::sha256_hex(edited.as_bytes()).into();
    let mut bytes = serde_json::to_vec_pretty(&manifest).unwrap();
    bytes.push(b'\n');
    std::fs::write(with.join("manifest.json"), bytes).unwrap();
    let out = parallax(&["verify", path_str(&with), "--quiet", "--sample", "1"]);
    assert!(!out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("differs: annotations/coco_2.json"),
        "{stdout}"
    );
}

#[test]
fn two_shards_merge_to_the_annotations_of_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let single = tmp.path().join("single");
    generate(None, &single, 5, &["--coco"]);
    let shards: Vec<PathBuf> = (0..2)
        .map(|k| {
            let dir = tmp.path().join(format!("shard{k}"));
            generate(None, &dir, 5, &["--coco", "--shard", &format!("{k}/2")]);
            dir
        })
        .collect();
    // Each shard lists only its own pairs, under the same categories.
    let shard_file = json(&shards[1].join("annotations/coco_1.json"));
    let ids: Vec<u64> = shard_file["images"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|i| u64s(&i["id"]))
        .collect();
    assert_eq!(ids, [1, 3]);
    let whole = json(&single.join("annotations/coco_1.json"));
    assert_eq!(shard_file["categories"], whole["categories"]);

    let merged = tmp.path().join("merged");
    ok(parallax(&[
        "merge",
        "--out",
        path_str(&merged),
        path_str(&shards[1]),
        path_str(&shards[0]),
    ]));
    assert_same_files(&file_tree(&single), &file_tree(&merged), "merged");
    ok(parallax(&[
        "verify",
        path_str(&merged),
        "--sample",
        "1",
        "--quiet",
    ]));

    // A corrupted shard annotation file is refused by name.
    let merged_again = tmp.path().join("merged-again");
    let bad = shards[0].join("annotations/coco_2.json");
    let mut bytes = std::fs::read(&bad).unwrap();
    bytes[3] ^= 1;
    std::fs::write(&bad, bytes).unwrap();
    let err = parallax_fails(&[
        "merge",
        "--out",
        path_str(&merged_again),
        path_str(&shards[0]),
        path_str(&shards[1]),
    ]);
    assert!(
        err.contains("coco_2.json") && err.contains("SHA-256"),
        "{err}"
    );
}

#[test]
fn the_recipe_key_and_varied_rooms_name_their_meshes() {
    let tmp = tempfile::tempdir().unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scene = json(&repo.join("scenes/scenes/varied-rooms.json"));
    scene["recipe"]["coco"] = true.into();
    let scene_path = tmp.path().join("varied-coco.json");
    std::fs::write(&scene_path, serde_json::to_vec_pretty(&scene).unwrap()).unwrap();
    let out = tmp.path().join("varied");
    generate(Some(&scene_path), &out, 3, &[]);
    check_against_labels(&out, 3);
    let file = json(&out.join("annotations/coco_1.json"));
    let categories: Vec<(String, String)> = file["categories"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["supercategory"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let named = |name: &str| {
        categories
            .iter()
            .find(|c| c.0 == name)
            .map(|c| c.1.as_str())
    };
    assert_eq!(named("builtin:monkey-head"), Some("target"));
    assert_eq!(named("builtin:stool"), Some("target"));
    assert_eq!(named("floor"), Some("scene"));
    assert_eq!(named("wall"), Some("scene"));
    assert_eq!(named("furniture"), Some("scene"));
    // Eleven pool meshes and floor, wall, pedestal, furniture (no ceilings in this recipe).
    assert_eq!(categories.len(), 15, "{categories:?}");
    let mut sorted = categories.clone();
    sorted.sort();
    assert_eq!(sorted, categories, "categories in name order");
    // The target's category is the mesh the label drew.
    for (i, image) in file["images"].as_array().unwrap().iter().enumerate() {
        let label = json(&out.join(format!("labels/{i:06}.json")));
        let target = file["annotations"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["image_id"] == image["id"] && a["parallax_target"] == true)
            .unwrap();
        let category = &categories[target["category_id"].as_u64().unwrap() as usize - 1];
        assert_eq!(
            Some(category.0.as_str()),
            label["procedural"]["target"]["mesh"].as_str()
        );
    }
}

#[test]
fn the_coco_command_refuses_broken_datasets_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let err = parallax_fails(&["coco", path_str(tmp.path())]);
    assert!(err.contains("no manifest.json"), "{err}");
    let dir = tmp.path().join("data");
    generate(None, &dir, 2, &[]);
    std::fs::write(dir.join("ids/000001_2.png"), b"not a png").unwrap();
    let err = parallax_fails(&["coco", path_str(&dir)]);
    assert!(err.contains("ids/000001_2.png"), "{err}");
    assert!(!dir.join("annotations/coco_1.json").exists());
    let manifest = json(&dir.join("manifest.json"));
    assert!(manifest.get("coco").is_none(), "the manifest is left alone");
}
