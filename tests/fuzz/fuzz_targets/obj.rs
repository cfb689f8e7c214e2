//! OBJ loader on arbitrary text (in memory; `mtllib` resolves in an empty folder).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// `fuzz.obj` inside an empty folder: `mtllib` and `map_Kd` find nothing there.
fn path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("parallax-fuzz-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp folder for the fuzzer");
        dir.join("fuzz.obj")
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = scenes::load_obj_str(text, path());
    }
});
