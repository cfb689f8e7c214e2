//! Inputs that once crashed, hung or exhausted memory in a loader (found by the fuzzers in
//! `tests/fuzz/` or while preparing them), kept minimised under `tests/fixtures/fuzz/TARGET/`.
//! Each must now load to an error, quickly and without a panic.

use std::path::{Path, PathBuf};

fn cases(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// An empty folder standing in for the fuzzers' base directory.
fn empty_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn gltf_crashers_are_errors() {
    let files = cases("gltf");
    assert!(!files.is_empty(), "the glTF regression cases are missing");
    let dir = empty_dir();
    for file in files {
        let bytes = std::fs::read(&file).unwrap();
        let result = scenes::gltf_loader::load_gltf_slice(&bytes, &dir.path().join("fuzz.glb"));
        assert!(result.is_err(), "{} loaded", file.display());
    }
}

#[test]
fn a_node_listed_twice_as_a_child_is_refused_not_walked_exponentially() {
    // Nodes 0..39 each list their successor twice: 2^40 paths to the mesh node.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz/gltf/node-shared-child-chain.gltf");
    let message = scenes::gltf_loader::load_gltf(&file).unwrap_err().to_string();
    assert!(message.contains("node 40 is reached twice"), "{message}");
}

#[test]
fn obj_crashers_are_errors() {
    let dir = empty_dir();
    for file in cases("obj") {
        let text = String::from_utf8_lossy(&std::fs::read(&file).unwrap()).into_owned();
        let result = scenes::obj_loader::load_obj_str(&text, &dir.path().join("fuzz.obj"));
        assert!(result.is_err(), "{} loaded", file.display());
    }
}

#[test]
fn scene_json_crashers_are_errors() {
    let dir = empty_dir();
    for file in cases("scene_json") {
        let text = String::from_utf8_lossy(&std::fs::read(&file).unwrap()).into_owned();
        let result = scenes::load::load_scene_str(&text, "fuzz.json", dir.path());
        assert!(result.is_err(), "{} loaded", file.display());
    }
}
