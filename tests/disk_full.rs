//! A full disk during `parallax generate` and `parallax train`: a clear error naming the file
//! and "No space left on device", no half-written file under its final name, no temporary file
//! left taking the space, and `--resume` ends with the bytes of an uninterrupted run once space
//! is back.
//!
//! The full disk is a small tmpfs (`mount -t tmpfs -o size=…`; the tests run as root, as on
//! CI), grown with `mount -o remount` when space comes back and unmounted when the test ends,
//! also on failure. Where mounting is refused the tests fail, saying how to run them.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;

mod common;
use common::tmpfs::Tmpfs;
use common::{TINY_MODEL, TINY_TRAINING, assert_same_files, file_tree as tree};

const BIN: &str = env!("CARGO_BIN_EXE_parallax");

/// What a write to the full disk fails with.
const FAULT: &str = "No space left on device";

/// A folder on a tmpfs of `bytes` (rounded up to whole KiB): writes fail once they are used.
fn small_disk(dir: &Path, bytes: u64) -> Tmpfs {
    Tmpfs::mount(dir, &format!("size={}k", bytes.div_ceil(1024)))
}

/// Give the space back.
fn grow(disk: &Tmpfs) {
    disk.remount("size=256m");
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap()
}

fn ok(output: Output) {
    assert!(
        output.status.success(),
        "parallax failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Space a tree takes on tmpfs (whole 4 KiB pages per file).
fn pages_bytes(files: &BTreeMap<String, Vec<u8>>) -> u64 {
    files
        .values()
        .map(|b| (b.len() as u64).div_ceil(4096) * 4096)
        .sum()
}

/// Checks on a failed run: exit 1, the fault and a file inside `dir` named, no panic.
fn assert_clear_failure(output: &Output, dir: &Path, fault: &str) {
    let err = String::from_utf8_lossy(&output.stderr);
    println!("the full disk gave: {}", err.trim());
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains(fault), "stderr lacks {fault:?}: {err}");
    assert!(
        err.contains(dir.to_str().unwrap()),
        "stderr names no file in {}: {err}",
        dir.display()
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// Files named like our temporary files (`.NAME.tmp`) anywhere under `dir`.
fn temp_files(dir: &Path) -> Vec<String> {
    tree(dir)
        .into_keys()
        .filter(|k| {
            let name = Path::new(k)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned();
            name.starts_with('.') && name.ends_with(".tmp")
        })
        .collect()
}

fn generate_args(out: &Path) -> Vec<&str> {
    vec![
        "generate",
        "--out",
        out.to_str().unwrap(),
        "--pairs",
        "8",
        "--seed",
        "5",
        "--width",
        "96",
        "--height",
        "72",
        "--msaa",
        "1",
        "--quiet",
    ]
}

#[test]
fn generate_on_a_full_disk_fails_cleanly_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    ok(run(&generate_args(&reference)));
    let files = tree(&reference);
    // Room for about half the dataset.
    let disk = small_disk(&tmp.path().join("disk"), pages_bytes(&files) / 2);
    let out = disk.dir().join("ds");
    let failed = run(&generate_args(&out));
    assert_clear_failure(&failed, &out, FAULT);
    // The binary recognises ENOSPC and says how to continue.
    let err = String::from_utf8_lossy(&failed.stderr);
    assert!(
        err.contains("(hint: free some space, then rerun with --resume)"),
        "stderr lacks the resume hint: {err}"
    );
    assert!(
        !out.join("manifest.json").exists(),
        "a manifest for an incomplete dataset"
    );
    assert_eq!(
        temp_files(&out),
        Vec::<String>::new(),
        "temporary files left taking the space"
    );
    // Whatever is there under a final name is whole: each file equals the reference's.
    let partial = tree(&out);
    for (path, bytes) in &partial {
        if let Some(want) = files.get(path) {
            assert!(
                bytes == want,
                "{path} is torn ({} of {} bytes)",
                bytes.len(),
                want.len()
            );
        }
    }

    grow(&disk);
    let mut args = generate_args(&out);
    args.push("--resume");
    ok(run(&args));
    assert_same_files(
        &files,
        &tree(&out),
        "the uninterrupted run against the resumed one",
    );
    ok(run(&["verify", out.to_str().unwrap(), "--quiet"]));
}

fn train_args<'a>(data: &'a Path, out: &'a Path, model: &'a Path) -> Vec<&'a str> {
    let mut args = vec![
        "train",
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--epochs",
        "3",
        "--val-fraction",
        "0",
        "--checkpoint-every",
        "2",
        "--quiet",
    ];
    args.extend(TINY_TRAINING);
    args
}

#[test]
fn train_on_a_full_disk_fails_cleanly_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    toy_dataset::make_dataset(&data, 12, 0);
    let model = tmp.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let reference = tmp.path().join("reference");
    ok(run(&train_args(&data, &reference, &model)));
    let checkpoint = tree(&reference.join("checkpoint"));
    // One checkpoint fits, the second (written next to the first before the swap) does not.
    let room = pages_bytes(&checkpoint) * 3 / 2 + 64 * 1024;
    let disk = small_disk(&tmp.path().join("disk"), room);
    let out = disk.dir().join("run");
    let failed = run(&train_args(&data, &out, &model));
    assert_clear_failure(&failed, &out, FAULT);
    assert!(!out.join("model.safetensors").exists() && !out.join("model.bpk").exists());
    assert_eq!(
        temp_files(&out),
        Vec::<String>::new(),
        "temporary files left taking the space"
    );
    if out.join("checkpoint").is_dir() {
        let progress = std::fs::read_to_string(out.join("checkpoint/progress.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&progress).expect("a whole progress.json");
    }

    grow(&disk);
    ok(run(&[
        "train",
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]));
    assert!(
        std::fs::read(reference.join("model.safetensors")).unwrap()
            == std::fs::read(out.join("model.safetensors")).unwrap(),
        "resumed weights differ from the uninterrupted run's"
    );
}
