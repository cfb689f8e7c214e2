//! A full disk during `parallax generate` and `parallax train`: a clear error naming the file
//! and "No space left on device" (or "File too large"), no half-written file under its final
//! name, no temporary file left taking the space, and `--resume` ends with the bytes of an
//! uninterrupted run once space is back.
//!
//! The full disk is a small tmpfs (`mount -t tmpfs -o size=…`, needs root or CAP_SYS_ADMIN, as
//! on CI), grown with `mount -o remount` when space comes back. Where mounting is not allowed
//! the test falls back to `ulimit -f` (every file write beyond the limit fails with EFBIG;
//! SIGXFSZ is ignored so the write returns an error instead of killing the process), and space
//! comes back by running without the limit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;

mod common;
use common::{TINY_MODEL, TINY_TRAINING, assert_same_files, file_tree as tree};

const BIN: &str = env!("CARGO_BIN_EXE_parallax");

/// How a small disk is made.
enum Limit {
    /// A tmpfs mounted at the folder (unmounted on drop).
    Tmpfs(PathBuf),
    /// `ulimit -f` of this many blocks for the limited runs.
    FileSize(u64),
}

/// A folder where writes fail once `bytes` are used (tmpfs) or once a file passes `bytes`
/// (fallback).
struct SmallDisk {
    dir: PathBuf,
    limit: Limit,
}

impl SmallDisk {
    /// A tmpfs of `tmpfs_bytes` at `dir`, or else a file-size limit of `file_bytes`; `None`
    /// (with the reason printed) when neither works here.
    fn new(dir: &Path, tmpfs_bytes: u64, file_bytes: u64) -> Option<Self> {
        std::fs::create_dir_all(dir).unwrap();
        let mounted = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={}k", tmpfs_bytes.div_ceil(1024)),
            ])
            .arg("tmpfs")
            .arg(dir)
            .output()
            .is_ok_and(|o| o.status.success());
        if mounted {
            return Some(Self {
                dir: dir.to_path_buf(),
                limit: Limit::Tmpfs(dir.to_path_buf()),
            });
        }
        // `ulimit -f` counts 512- or 1024-byte blocks depending on the shell: 1024-byte blocks
        // of file_bytes / 1024 stay below file_bytes either way.
        let blocks = (file_bytes / 1024).max(1);
        let probe = Command::new("sh")
            .arg("-c")
            .arg(format!("trap '' XFSZ; ulimit -f {blocks} && true"))
            .status()
            .is_ok_and(|s| s.success());
        if probe {
            println!("note: mount -t tmpfs not permitted here; using ulimit -f {blocks} instead");
            Some(Self {
                dir: dir.to_path_buf(),
                limit: Limit::FileSize(blocks),
            })
        } else {
            println!("SKIPPED: neither `mount -t tmpfs` nor `ulimit -f` is available here");
            None
        }
    }

    /// Run the binary with the disk still small.
    fn run_limited(&self, args: &[&str]) -> Output {
        let mut command = match self.limit {
            Limit::Tmpfs(_) => Command::new(BIN),
            Limit::FileSize(blocks) => {
                let mut c = Command::new("sh");
                c.arg("-c")
                    .arg(format!(
                        "trap '' XFSZ; ulimit -f {blocks} && exec \"$0\" \"$@\""
                    ))
                    .arg(BIN);
                c
            }
        };
        command
            .args(args)
            .env("NODEVICE_SELECT", "1")
            .output()
            .unwrap()
    }

    /// Give the space back (remount bigger; the fallback simply runs without the limit).
    fn grow(&self) {
        if let Limit::Tmpfs(dir) = &self.limit {
            let ok = Command::new("mount")
                .args(["-o", "remount,size=256m"])
                .arg(dir)
                .status()
                .unwrap()
                .success();
            assert!(ok, "cannot remount {} bigger", dir.display());
        }
    }

    /// The phrase the error must contain.
    fn fault(&self) -> &'static str {
        match self.limit {
            Limit::Tmpfs(_) => "No space left on device",
            Limit::FileSize(_) => "File too large",
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        if let Limit::Tmpfs(dir) = &self.limit {
            let _ = Command::new("umount").arg(dir).status();
        }
    }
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
    let largest = files.values().map(Vec::len).max().unwrap() as u64;
    // Room for about half the dataset; or a file-size limit below the largest file.
    let Some(disk) = SmallDisk::new(
        &tmp.path().join("disk"),
        pages_bytes(&files) / 2,
        largest / 2,
    ) else {
        return;
    };
    let out = disk.dir.join("ds");
    let failed = disk.run_limited(&generate_args(&out));
    assert_clear_failure(&failed, &out, disk.fault());
    // The binary recognises ENOSPC / EFBIG and says how to continue.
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

    disk.grow();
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
    let largest = checkpoint.values().map(Vec::len).max().unwrap() as u64;
    // One checkpoint fits, the second (written next to the first before the swap) does not.
    let room = pages_bytes(&checkpoint) * 3 / 2 + 64 * 1024;
    let Some(disk) = SmallDisk::new(&tmp.path().join("disk"), room, largest / 2) else {
        return;
    };
    let out = disk.dir.join("run");
    let failed = disk.run_limited(&train_args(&data, &out, &model));
    assert_clear_failure(&failed, &out, disk.fault());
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

    disk.grow();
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
