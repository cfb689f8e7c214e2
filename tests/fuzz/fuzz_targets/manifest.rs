//! A shard's `manifest.json` on arbitrary bytes, as `merge` and `verify` read it (JSON, schema,
//! the file table's paths and hashes, duplicate entries): always `Ok` or `Err`, never a panic
//! or a hang. Every path of an accepted table must pass the dataset path check.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(manifest) =
        dataset::inventory::parse_manifest(data, Path::new("shard/manifest.json"))
    {
        for path in manifest.files.keys() {
            assert!(dataset::check_dataset_path(path).is_ok(), "{path:?}");
        }
    }
});
