//! Helpers shared by the end-to-end tests of the `parallax` binary. Each test crate uses a
//! different subset, hence the `dead_code` allowance.
#![allow(dead_code)] // see the module comment: each test crate uses a different subset

pub mod tmpfs;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

/// Run the binary built for these tests with `args` and collect its output.
pub fn parallax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parallax"))
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .expect("the parallax binary runs")
}

/// Assert that a run succeeded (showing its output if not) and return its stdout.
pub fn succeeded(output: Output) -> String {
    assert!(
        output.status.success(),
        "parallax failed: {}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Run `parallax ARGS`, assert success, return stdout.
pub fn parallax_ok(args: &[&str]) -> String {
    let out = parallax(args);
    assert!(
        out.status.success(),
        "parallax {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Run `parallax ARGS`, assert a clean failure (non-zero exit, no panic), return stderr.
pub fn parallax_fails(args: &[&str]) -> String {
    let out = parallax(args);
    assert!(!out.status.success(), "parallax {args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// A path as the `&str` argument of a command line.
pub fn path_str(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

/// `parallax predict --json` on pair `i` of a dataset folder: the predicted distance.
pub fn predicted_distance(run: &Path, data: &Path, i: usize) -> f64 {
    let out = parallax_ok(&[
        "predict",
        "--run",
        path_str(run),
        "--json",
        "--left",
        path_str(&data.join(format!("images/{i:06}_1.png"))),
        "--right",
        path_str(&data.join(format!("images/{i:06}_2.png"))),
    ]);
    let p: serde_json::Value = serde_json::from_str(&out).expect("predict --json prints JSON");
    p["distance_m"].as_f64().expect("a distance")
}

/// Every file under `dir` (relative path with `/` → bytes).
pub fn file_tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                let rel = path
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Assert that two file trees (see [`file_tree`]) hold the same names and bytes; `what` names
/// the two sides in the failure message.
pub fn assert_same_files(
    expected: &BTreeMap<String, Vec<u8>>,
    actual: &BTreeMap<String, Vec<u8>>,
    what: &str,
) {
    assert_eq!(
        expected.keys().collect::<Vec<_>>(),
        actual.keys().collect::<Vec<_>>(),
        "same file names ({what})"
    );
    for (path, bytes) in expected {
        assert!(&actual[path] == bytes, "{path} differs ({what})");
    }
}

/// A tiny convolutional network (JSON model config) that trains in seconds in the tests.
pub const TINY_MODEL: &str = r#"{"layers":[{"type":"conv","filters":8,"kernel":3},{"type":"pool"},
  {"type":"conv","filters":16,"kernel":3},{"type":"pool"},{"type":"dense","units":32}]}"#;

/// Training flags of the tiny tests: small batches, the toy views at full size, grey, side by
/// side.
pub const TINY_TRAINING: [&str; 9] = [
    "--batch",
    "4",
    "--lr",
    "0.003",
    "--no-resize",
    "--layout",
    "side-by-side",
    "--colour",
    "grey",
];
