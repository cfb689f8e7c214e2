//! Scene-file parser and resolver: any text must give `Ok` or `Err`, never a panic or a hang.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// An empty folder the scene's relative mesh and texture paths resolve against.
fn base_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("parallax-fuzz-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp folder for the fuzzer");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = scenes::load_scene_str(text, "fuzz.json", base_dir());
    }
});
