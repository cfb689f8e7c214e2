//! The trainer's dataset reader on arbitrary bytes, as a pair label (`labels/NNNNNN.json`) and
//! as an `index.jsonl`: always `Ok` or `Err`, never a panic or a hang.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dataset::reader::parse_label(data, Path::new("labels/000000.json"));
    let _ = dataset::reader::parse_index(data, Path::new("/data"), Path::new("/data/index.jsonl"));
});
