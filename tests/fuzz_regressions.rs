//! The `label` fuzz target's inputs in the normal test suite: its seeds (`tests/fuzz/seeds/label/`)
//! must parse, and so must the `manifest` target's (`tests/fuzz/seeds/manifest/`), and every crasher or hang the fuzzer found (`tests/fuzz/regressions/label/`,
//! minimised) must give an error naming the file — the fuzz target's two calls, without the
//! fuzzer. Crashers of the scene, glTF and OBJ targets live in `scenes/tests/fixtures/fuzz/`;
//! those found later, in `tests/fuzz/regressions/gltf/`, are loaded here through
//! `scenes::gltf_loader` and must be errors naming the file, not panics.

use std::path::{Path, PathBuf};

fn files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    files.sort();
    files
}

#[test]
fn label_seeds_parse() {
    let seeds = files("tests/fuzz/seeds/label");
    assert!(seeds.len() >= 3, "seeds missing: {seeds:?}");
    for path in seeds {
        let bytes = std::fs::read(&path).unwrap();
        if path.extension().is_some_and(|e| e == "jsonl") {
            let pairs = dataset::reader::parse_index(&bytes, Path::new("/data"), &path).unwrap();
            assert_eq!(pairs.len(), 3);
            assert_eq!(pairs[2].images[1], Path::new("/data/images/000002_2.png"));
        } else {
            let label = dataset::reader::parse_label(&bytes, &path).unwrap();
            assert!(label.distance_m > 0.0);
        }
    }
}

#[test]
fn manifest_seeds_parse_and_a_hostile_path_is_refused() {
    let seeds = files("tests/fuzz/seeds/manifest");
    assert!(seeds.len() >= 2, "seeds missing: {seeds:?}");
    for path in seeds {
        let bytes = std::fs::read(&path).unwrap();
        let manifest = dataset::inventory::parse_manifest(&bytes, &path).unwrap();
        assert!(manifest.files.len() > 10, "{}", path.display());
        // The same manifest with one listed path turned into `../x` must be refused by name.
        let text = String::from_utf8(bytes).unwrap();
        let hostile = text.replacen("\"index.jsonl\"", "\"../index.jsonl\"", 1);
        assert_ne!(hostile, text, "{}: no index.jsonl entry", path.display());
        let e = dataset::inventory::parse_manifest(hostile.as_bytes(), &path).unwrap_err();
        assert!(e.to_string().contains("../index.jsonl"), "{e}");
    }
}

#[test]
fn label_crashers_are_errors() {
    for path in files("tests/fuzz/regressions/label") {
        let bytes = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let label = dataset::reader::parse_label(&bytes, &path);
        let index = dataset::reader::parse_index(&bytes, Path::new("/data"), &path);
        for result in [label.map(|_| ()), index.map(|_| ())] {
            if let Err(e) = result {
                assert!(e.to_string().contains(&name), "{name}: {e}");
            }
        }
    }
}

#[test]
fn gltf_crashers_are_errors() {
    let cases = files("tests/fuzz/regressions/gltf");
    assert!(cases.len() >= 2, "glTF regression cases missing: {cases:?}");
    let mut failures = Vec::new();
    for path in cases {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        // Catch a panic so every case runs and the failure names the file.
        match std::panic::catch_unwind(|| scenes::load_gltf(&path)) {
            Err(_) => failures.push(format!("{name}: the loader panicked")),
            Ok(Ok(objects)) => failures.push(format!("{name}: loaded {} objects", objects.len())),
            Ok(Err(e)) => {
                let message = e.to_string();
                if !message.contains(&name) {
                    failures.push(format!(
                        "{name}: the error does not name the file: {message}"
                    ));
                }
                // Both crashers are an image with neither `uri` nor `bufferView`.
                if name.starts_with("image-without-source")
                    && !message.contains("images[0] has neither")
                {
                    failures.push(format!(
                        "{name}: the error does not name images[0]: {message}"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
