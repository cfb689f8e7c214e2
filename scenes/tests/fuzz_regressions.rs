//! Inputs that once crashed, hung or exhausted memory in a loader (found by the fuzzers in
//! `tests/fuzz/` or while preparing them), kept minimised under `tests/fixtures/fuzz/TARGET/`.
//! Each must now load to an error, quickly and without a panic. (The `obj` and `scene_json`
//! targets have found nothing yet; their crashers would go in `fuzz/obj/` and `fuzz/scene_json/`
//! with a test like `gltf_crashers_are_errors`.)

use std::path::{Path, PathBuf};

fn cases(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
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
        let result = scenes::load_gltf_slice(&bytes, &dir.path().join("fuzz.glb"));
        assert!(result.is_err(), "{} loaded", file.display());
    }
}

#[test]
fn a_node_listed_twice_as_a_child_is_refused_not_walked_exponentially() {
    // Nodes 0..39 each list their successor twice: 2^40 paths to the mesh node.
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/gltf/node-shared-child-chain.gltf");
    let message = scenes::load_gltf(&file).unwrap_err().to_string();
    assert!(message.contains("node 40 is reached twice"), "{message}");
}

#[test]
fn a_position_accessor_that_does_not_exist_is_an_error() {
    // gltf-json 1.4.1's validation indexed it unchecked and panicked (fuzzer, gltf target).
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/gltf/position-accessor-missing-min.gltf");
    let message = scenes::load_gltf(&file).unwrap_err().to_string();
    assert!(
        message.contains("mesh 0 primitive 0: POSITION refers to accessor 0 but the file has 0"),
        "{message}"
    );
}

#[test]
fn float_indices_are_an_error() {
    // The gltf crate's index reader hit `unreachable!` on a float index accessor (fuzzer).
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/gltf/float-indices-min.gltf");
    let message = scenes::load_gltf(&file).unwrap_err().to_string();
    assert!(
        message.contains("mesh 0 primitive 0 indices: F32 Scalar is not allowed"),
        "{message}"
    );
}
