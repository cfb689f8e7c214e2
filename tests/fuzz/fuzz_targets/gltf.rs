//! glTF/GLB loader on arbitrary bytes (in memory; relative URIs resolve in an empty folder).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// `fuzz.glb` inside an empty folder: relative buffer and image URIs find nothing.
fn path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("parallax-fuzz-gltf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp folder for the fuzzer");
        dir.join("fuzz.glb")
    })
}

fuzz_target!(|data: &[u8]| {
    let _ = scenes::load_gltf_slice(data, path());
});
