//! A dataset's `index.jsonl` on arbitrary bytes, as `merge` (a shard's pair count) and the
//! trainer read it: always `Ok` or `Err`, never a panic or a hang, and every accepted path
//! stays inside the dataset folder.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = Path::new("/data");
    if let Ok(pairs) = dataset::reader::parse_index(data, root, Path::new("/data/index.jsonl")) {
        for pair in pairs {
            for path in [&pair.label, &pair.images[0], &pair.images[1]] {
                let inside = path.strip_prefix(root).is_ok_and(|rel| {
                    rel.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
                });
                assert!(inside, "{path:?}");
            }
        }
    }
});
