//! Shard folders are untrusted input: a table of hostile shards, each given to `merge` (and, where
//! the fault is in the folder itself, to `verify`), each refused with the shard and the path
//! named, nothing created or changed outside `--out` (a listing of the whole test folder before
//! and after), and — under `strace` — no file outside the shard folders opened.

mod common;
use common::{parallax, path_str, succeeded};

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Two honest shards of a 4-pair run of the built-in scene, and a single run to compare with.
fn fixture() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    for k in 0..2 {
        let dir = tmp.path().join(format!("s{k}"));
        succeeded(parallax(&[
            "generate",
            "--out",
            path_str(&dir),
            "--pairs",
            "4",
            "--seed",
            "3",
            "--width",
            "48",
            "--height",
            "36",
            "--msaa",
            "1",
            "--quiet",
            "--shard",
            &format!("{k}/2"),
        ]));
    }
    tmp
}

/// What a folder holds, without following links or opening special files: relative path →
/// a description (file content, link target, or the kind).
fn listing(root: &Path) -> BTreeMap<String, String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        let mut entries: Vec<_> = fs::read_dir(dir).unwrap().map(|e| e.unwrap()).collect();
        entries.sort_by_key(|e| e.file_name());
        for entry in entries {
            let path = entry.path();
            let rel = path
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            let kind = entry.file_type().unwrap();
            let what = if kind.is_symlink() {
                format!("link to {}", fs::read_link(&path).unwrap().display())
            } else if kind.is_dir() {
                walk(root, &path, out);
                "folder".into()
            } else if kind.is_file() {
                let bytes = fs::read(&path).unwrap();
                format!("{} bytes, {:x}", bytes.len(), fnv(&bytes))
            } else {
                "special".into()
            };
            out.insert(rel, what);
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
    })
}

fn sha256_hex(bytes: &[u8]) -> String {
    // The shards' own hashes are SHA-256; the `sha256sum` tool keeps this test free of a crate.
    let out = Command::new("sha256sum")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .and_then(|mut child| {
            use std::io::Write;
            child.stdin.take().unwrap().write_all(bytes)?;
            child.wait_with_output()
        })
        .expect("sha256sum (coreutils) runs");
    String::from_utf8_lossy(&out.stdout)[..64].to_string()
}

/// Read, change and write back a shard's manifest as JSON.
fn edit_manifest(shard: &Path, change: impl FnOnce(&mut serde_json::Value)) {
    let path = shard.join("manifest.json");
    let mut m: serde_json::Value = serde_json::from_slice(&fs::read(&path).unwrap()).unwrap();
    change(&mut m);
    fs::write(&path, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
}

/// List `file` (relative to the shard) in the shard's manifest with the hash of `bytes`.
fn list_file(shard: &Path, file: &str, bytes: &[u8]) {
    let sha = sha256_hex(bytes);
    edit_manifest(shard, |m| {
        m["files"][file] = serde_json::Value::String(sha);
    });
}

/// One hostile case: how to spoil the case folder (holding honest shards `s0`, `s1` and a
/// folder `outside/` with a secret), and what the error must say.
struct Case {
    name: &'static str,
    spoil: fn(&Path),
    /// Text the error must contain (besides the shard's folder name `s1`).
    expect: &'static str,
    /// Also run `verify s1` and expect it to fail with the same text.
    verify: bool,
}

const SECRET: &[u8] = b"a file of someone else's\n";

const CASES: &[Case] = &[
    Case {
        name: "`..` at the front",
        spoil: |c| {
            fs::write(c.join("secret.txt"), SECRET).unwrap();
            list_file(&c.join("s1"), "../secret.txt", SECRET);
        },
        expect: "s1/manifest.json: file table: path \"../secret.txt\" is not a path inside the dataset folder: it has a `.` or `..` component",
        verify: true,
    },
    Case {
        name: "`..` in the middle",
        spoil: |c| list_file(&c.join("s1"), "images/../../outside/secret.txt", SECRET),
        expect: "s1/manifest.json: file table: path \"images/../../outside/secret.txt\" is not a path inside the dataset folder",
        verify: true,
    },
    Case {
        name: "an absolute path",
        spoil: |c| {
            let secret = c.join("outside/secret.txt");
            list_file(&c.join("s1"), path_str(&secret), SECRET);
        },
        expect: "is not a path inside the dataset folder: it is absolute",
        verify: true,
    },
    Case {
        name: "a drive path",
        spoil: |c| list_file(&c.join("s1"), "C:/secret.txt", SECRET),
        expect: "path \"C:/secret.txt\" is not a path inside the dataset folder",
        verify: true,
    },
    Case {
        name: "a symlink to a file outside",
        spoil: |c| {
            // Same bytes as the real view, so only the link check can catch it.
            let view = c.join("s1/images/000001_1.png");
            fs::copy(&view, c.join("outside/view.png")).unwrap();
            fs::remove_file(&view).unwrap();
            std::os::unix::fs::symlink(c.join("outside/view.png"), &view).unwrap();
        },
        expect: "s1/images/000001_1.png: is a symbolic link",
        verify: true,
    },
    Case {
        name: "a symlink to a folder outside",
        spoil: |c| {
            let depth = c.join("s1/depth");
            fs::rename(&depth, c.join("outside/depth")).unwrap();
            std::os::unix::fs::symlink(c.join("outside/depth"), &depth).unwrap();
        },
        expect: "s1/depth: is a symbolic link",
        verify: true,
    },
    Case {
        name: "a FIFO",
        spoil: |c| {
            let status = Command::new("mkfifo")
                .arg(c.join("s1/images/pipe"))
                .status()
                .expect("mkfifo (coreutils) runs");
            assert!(status.success());
        },
        expect: "s1/images/pipe: is not a plain file or folder",
        verify: true,
    },
    Case {
        name: "an entry that names a folder",
        spoil: |c| list_file(&c.join("s1"), "images", SECRET),
        expect: "s1/images: is listed in manifest.json as a file but is a folder",
        verify: true,
    },
    Case {
        name: "a 10 MB manifest of junk",
        spoil: |c| {
            let junk: Vec<u8> = (0..10_000_000u32).map(|i| (i % 251) as u8).collect();
            fs::write(c.join("s1/manifest.json"), junk).unwrap();
        },
        expect: "s1/manifest.json: not a valid dataset manifest",
        verify: true,
    },
    Case {
        name: "duplicate entries",
        spoil: |c| {
            let path = c.join("s1/manifest.json");
            let text = fs::read_to_string(&path).unwrap();
            let entry = "\"index.jsonl\": \"";
            let at = text.find(entry).unwrap();
            let line_end = at + text[at..].find('\n').unwrap();
            let duplicated = format!("{}\n{}", &text[..line_end], &text[at - 4..]);
            fs::write(&path, duplicated).unwrap();
        },
        expect: "s1/manifest.json: not a valid dataset manifest: duplicate entry \"index.jsonl\" in the file table",
        verify: true,
    },
    Case {
        name: "a missing file",
        spoil: |c| fs::remove_file(c.join("s1/images/000003_2.png")).unwrap(),
        expect: "s1/images/000003_2.png: is listed in manifest.json but missing",
        verify: false,
    },
    Case {
        name: "a file present but not listed",
        spoil: |c| fs::write(c.join("s1/images/extra.png"), SECRET).unwrap(),
        expect: "s1/images/extra.png: is in the folder but not listed in manifest.json",
        verify: true,
    },
    Case {
        name: "a listed file the run does not write",
        spoil: |c| {
            fs::write(c.join("s1/labels/000099.json"), SECRET).unwrap();
            list_file(&c.join("s1"), "labels/000099.json", SECRET);
        },
        expect: "s1/labels/000099.json: is not a file that shard 1/2's run writes",
        verify: false,
    },
    Case {
        name: "an index with fewer pairs than the manifest",
        spoil: |c| {
            let index = c.join("s1/index.jsonl");
            let text = fs::read_to_string(&index).unwrap();
            let first_line = format!("{}\n", text.lines().next().unwrap());
            fs::write(&index, &first_line).unwrap();
            list_file(&c.join("s1"), "index.jsonl", first_line.as_bytes());
        },
        expect: "s1/index.jsonl: lists 1 pair(s), but manifest.json says 2 were written",
        verify: false,
    },
    Case {
        name: "a file whose content differs from its hash",
        spoil: |c| fs::write(c.join("s1/labels/000003.json"), SECRET).unwrap(),
        expect: "s1/labels/000003.json: content does not match its manifest SHA-256",
        verify: false,
    },
];

/// Run the binary under `strace`, returning its output and every path it opened successfully.
fn traced(args: &[&str], log: &Path) -> (Output, Vec<PathBuf>) {
    let output = Command::new("strace")
        .args(["-f", "-qq", "-e", "trace=open,openat,openat2", "-o"])
        .arg(log)
        .arg(env!("CARGO_BIN_EXE_parallax"))
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run strace ({e}): install it with `apt-get install -y strace`")
        });
    let text = fs::read_to_string(log).unwrap();
    let opened = text
        .lines()
        .filter(|l| !l.contains("= -1"))
        .filter_map(|l| {
            let start = l.find('"')? + 1;
            let end = start + l[start..].find('"')?;
            Some(PathBuf::from(&l[start..end]))
        })
        .collect();
    (output, opened)
}

/// Paths of `opened` that lie, once links are resolved, inside `outside`.
fn opened_inside(opened: &[PathBuf], outside: &Path) -> Vec<PathBuf> {
    let outside = outside.canonicalize().unwrap();
    opened
        .iter()
        .filter(|p| {
            p.canonicalize()
                .map(|real| real.starts_with(&outside))
                .unwrap_or(false)
        })
        .cloned()
        .collect()
}

#[test]
fn hostile_shards_are_refused_and_nothing_outside_is_touched() {
    let tmp = fixture();
    let mut failures = Vec::new();
    for (n, case) in CASES.iter().enumerate() {
        let dir = tmp.path().join(format!("case{n}"));
        fs::create_dir_all(dir.join("outside")).unwrap();
        fs::write(dir.join("outside/secret.txt"), SECRET).unwrap();
        for k in 0..2 {
            let copied = Command::new("cp")
                .arg("-a")
                .arg(tmp.path().join(format!("s{k}")))
                .arg(&dir)
                .status()
                .unwrap();
            assert!(copied.success());
        }
        (case.spoil)(&dir);
        let before = listing(tmp.path());
        let out = dir.join("deep/merged");
        let log = tmp.path().join(format!("strace-{n}.log"));
        let (output, opened) = traced(
            &[
                "merge",
                "--out",
                path_str(&out),
                path_str(&dir.join("s0")),
                path_str(&dir.join("s1")),
            ],
            &log,
        );
        fs::remove_file(&log).unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        let mut problems = Vec::new();
        if output.status.code() != Some(1) {
            problems.push(format!("exit {:?}, expected 1", output.status.code()));
        }
        if !stderr.contains(case.expect) {
            problems.push(format!("stderr lacks {:?}", case.expect));
        }
        if stderr.contains("panicked") {
            problems.push("panicked".into());
        }
        let after = listing(tmp.path());
        if before != after {
            let changed: Vec<_> = after
                .iter()
                .filter(|(k, v)| before.get(*k) != Some(v))
                .map(|(k, _)| k.clone())
                .chain(before.keys().filter(|k| !after.contains_key(*k)).cloned())
                .collect();
            problems.push(format!("files created or changed: {changed:?}"));
        }
        let leaked = opened_inside(&opened, &dir.join("outside"));
        if !leaked.is_empty() {
            problems.push(format!("opened outside the shards: {leaked:?}"));
        }
        if case.verify {
            let log = tmp.path().join(format!("strace-verify-{n}.log"));
            let (output, opened) = traced(&["verify", path_str(&dir.join("s1"))], &log);
            fs::remove_file(&log).unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            if output.status.success() || !stderr.contains(case.expect) {
                problems.push(format!("verify: {stderr}"));
            }
            let leaked = opened_inside(&opened, &dir.join("outside"));
            if !leaked.is_empty() {
                problems.push(format!("verify opened outside the shard: {leaked:?}"));
            }
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {}\n  stderr: {stderr}",
                case.name,
                problems.join("; ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} hostile shard cases failed:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn honest_shards_merge_and_verify_without_reading_elsewhere() {
    let tmp = fixture();
    let out = tmp.path().join("merged");
    let log = tmp.path().join("strace.log");
    let (output, opened) = traced(
        &[
            "merge",
            "--out",
            path_str(&out),
            path_str(&tmp.path().join("s1")),
            path_str(&tmp.path().join("s0")),
        ],
        &log,
    );
    succeeded(output);
    let root = tmp.path().canonicalize().unwrap();
    let allowed = [root.join("s0"), root.join("s1"), root.join("merged")];
    let strays: Vec<_> = opened
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .filter(|p| p.starts_with(&root) && !allowed.iter().any(|a| p.starts_with(a)))
        .collect();
    assert!(strays.is_empty(), "merge opened {strays:?}");
    let text = succeeded(parallax(&["verify", path_str(&out)]));
    assert!(text.contains("OK") || text.contains("ok"), "{text}");

    // A missing file is what verify reports (not a refusal): it names the file.
    fs::remove_file(out.join("images/000002_1.png")).unwrap();
    let failed = parallax(&["verify", path_str(&out), "--quiet"]);
    assert!(!failed.status.success());
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&failed.stdout),
        String::from_utf8_lossy(&failed.stderr)
    );
    assert!(report.contains("images/000002_1.png"), "{report}");
}

#[test]
fn a_refused_merge_into_an_existing_empty_folder_leaves_it_empty() {
    let tmp = fixture();
    fs::write(tmp.path().join("s1/labels/000001.json"), SECRET).unwrap();
    let out = tmp.path().join("empty");
    fs::create_dir(&out).unwrap();
    let output = parallax(&[
        "merge",
        "--out",
        path_str(&out),
        path_str(&tmp.path().join("s0")),
        path_str(&tmp.path().join("s1")),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("content does not match"), "{stderr}");
    assert_eq!(
        fs::read_dir(&out).unwrap().count(),
        0,
        "{out:?} not left empty"
    );
}
