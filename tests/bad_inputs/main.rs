//! The bad-input corpus (`tests/bad-inputs/`, written by its `make_corpus.py`): every broken
//! scene file, mesh, image and flag must give a non-zero exit, an error naming the file and the
//! fault, no panic, and no output left behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "../../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;

#[path = "../common/mod.rs"]
mod common;
use common::tmpfs::Tmpfs;

mod fixture;
mod permissions;
mod pipeline_cases;
mod scene_cases;

use fixture::{TINY_MODEL, pipeline_fixture};
use permissions::{bound_by_permissions, output_of};
use pipeline_cases::PIPELINE_CASES;
use scene_cases::CASES;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-inputs")
}

/// Run the binary; with `vmem_kib`, under `ulimit -v` so a large allocation fails loudly.
fn run(args: &[String], vmem_kib: Option<u64>) -> Output {
    let exe = env!("CARGO_BIN_EXE_parallax");
    let mut command = match vmem_kib {
        None => Command::new(exe),
        Some(kib) => {
            let mut c = Command::new("sh");
            c.arg("-c")
                .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
                .arg(exe);
            c
        }
    };
    command
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .expect("the parallax binary runs")
}

/// Check one failed run: exit code, expected messages, no panic. Returns a description of
/// everything wrong (empty when the case passes).
fn problems(
    case_name: &str,
    output: &Output,
    code: i32,
    expect: &[&str],
    out: &Path,
) -> Vec<String> {
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut wrong = Vec::new();
    if output.status.code() != Some(code) {
        wrong.push(format!("exit status {:?}, expected {code}", output.status));
    }
    for needle in expect {
        if !stderr.contains(needle) {
            wrong.push(format!("stderr lacks {needle:?}"));
        }
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        wrong.push("stderr shows a panic".into());
    }
    if out.exists() {
        let left: Vec<_> = std::fs::read_dir(out)
            .map(|d| d.flatten().map(|e| e.file_name()).collect())
            .unwrap_or_default();
        if !left.is_empty() {
            wrong.push(format!("files left in the output folder: {left:?}"));
        }
    }
    wrong
        .iter()
        .map(|w| format!("[{case_name}] {w}\n  stderr: {stderr}"))
        .collect()
}

#[test]
fn every_bad_input_fails_cleanly() {
    let corpus = corpus();
    let mut failures = Vec::new();
    for case in CASES {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("a-file.txt");
        std::fs::write(&file, "precious\n").unwrap();
        let out = tmp.path().join("out");
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| {
                a.replace("{corpus}", corpus.to_str().unwrap())
                    .replace("{out}", out.to_str().unwrap())
                    .replace("{tmp}", tmp.path().to_str().unwrap())
            })
            .collect();
        let output = run(&args, None);
        failures.extend(problems(case.name, &output, case.code, case.expect, &out));
        // A file given where a folder was expected is never touched.
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            "precious\n",
            "[{}] overwrote a file",
            case.name
        );
    }
    assert!(
        failures.is_empty(),
        "{} problem(s):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn absurd_vertex_count_is_refused_before_allocating() {
    // 10^9 declared vertices would need 12 GB; under a 1 GiB address-space limit an attempt
    // to allocate them would abort the process instead of printing the error.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let scene = corpus().join("gltf-absurd-count.gltf");
    let args: Vec<String> = [
        "render-view",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--msaa",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let output = run(&args, Some(1 << 20));
    let wrong = problems(
        "absurd count under ulimit -v",
        &output,
        1,
        &["accessor count 1000000000 is outside"],
        &out,
    );
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn unreadable_mesh_is_a_clear_error() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let render = |mesh: &Path, expect: &[&str], run: &dyn Fn(&[String]) -> Output| {
        let out = tmp.path().join("out");
        let args: Vec<String> = [
            "render-view",
            "--scene",
            mesh.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--msaa",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let output = run(&args);
        let wrong = problems("unreadable mesh", &output, 1, expect, &out);
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    };
    // A file whose reads fail even for root: /proc/self/mem has no mapping at offset 0.
    let broken = tmp.path().join("broken.obj");
    std::os::unix::fs::symlink("/proc/self/mem", &broken).unwrap();
    render(&broken, &["broken.obj", "Input/output error"], &|a| {
        run(a, None)
    });
    // A file without read permission, read by a process that permissions bind.
    let mesh = tmp.path().join("locked.obj");
    std::fs::write(&mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::set_permissions(&mesh, std::fs::Permissions::from_mode(0o000)).unwrap();
    // `setpriv` leaves the capabilities in place, silently, where it lacks CAP_SETPCAP: check
    // that the lock holds before relying on it.
    let mut probe = bound_by_permissions("cat");
    probe.arg(&mesh);
    assert!(
        !output_of(probe).status.success(),
        "{} is readable despite mode 000: the test cannot drop root's file-permission \
         override here (setpriv needs CAP_SETPCAP; run as root without dropped capabilities)",
        mesh.display()
    );
    render(&mesh, &["locked.obj", "Permission denied"], &|args| {
        let mut command = bound_by_permissions(env!("CARGO_BIN_EXE_parallax"));
        command.args(args).env("NODEVICE_SELECT", "1");
        output_of(command)
    });
}

#[test]
fn corpus_is_complete_and_small() {
    // Every file a case names exists (a case must not pass because its input went missing),
    // and the corpus stays commit-sized.
    let corpus = corpus();
    let mut total = 0u64;
    for case in CASES {
        for arg in case.args {
            if let Some(rel) = arg.strip_prefix("{corpus}/") {
                assert!(
                    corpus.join(rel).exists(),
                    "[{}] corpus file {rel} is missing",
                    case.name
                );
            }
        }
    }
    for entry in std::fs::read_dir(&corpus).unwrap().flatten() {
        total += entry.metadata().unwrap().len();
    }
    assert!(total < 200_000, "corpus is {total} bytes");
}

#[test]
fn bad_datasets_images_and_flags_fail_cleanly() {
    let fx = pipeline_fixture();
    let corpus = corpus();
    let mut failures = Vec::new();
    for case in PIPELINE_CASES {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| {
                a.replace("{corpus}", corpus.to_str().unwrap())
                    .replace("{fx}", fx.path().to_str().unwrap())
                    .replace("{out}", out.to_str().unwrap())
            })
            .collect();
        let output = run(&args, None);
        // Leftovers a resume can use are allowed; anything else is a torn output.
        let kept = tmp.path().join("kept");
        std::fs::create_dir(&kept).unwrap();
        for name in case.may_leave {
            if out.join(name).is_file() {
                std::fs::rename(out.join(name), kept.join(name)).unwrap();
            }
        }
        failures.extend(problems(case.name, &output, case.code, case.expect, &out));
    }
    // Inputs named by the cases were not modified.
    assert_eq!(
        std::fs::read_to_string(fx.path().join("a-file.txt")).unwrap(),
        "precious\n"
    );
    assert!(
        failures.is_empty(),
        "{} problem(s):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn train_after_fixing_the_data_resumes_from_what_a_failed_run_left() {
    // A run that stopped on a corrupt image leaves config.json (and an empty metrics.jsonl);
    // once the image is fixed, `--resume` trains it to the end.
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    toy_dataset::make_dataset(&data, 8, 0);
    let good = std::fs::read(data.join("images/000003_1.png")).unwrap();
    std::fs::copy(
        corpus().join("corrupt.png"),
        data.join("images/000003_1.png"),
    )
    .unwrap();
    let model = tmp.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run_dir = tmp.path().join("run");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let train: Vec<String> = [
        "train",
        "--data",
        &s(&data),
        "--out",
        &s(&run_dir),
        "--model",
        &s(&model),
        "--epochs",
        "2",
        "--batch",
        "4",
        "--no-resize",
        "--layout",
        "side-by-side",
        "--colour",
        "grey",
        "--quiet",
    ]
    .map(String::from)
    .to_vec();
    let failed = run(&train, None);
    assert_eq!(failed.status.code(), Some(1));
    std::fs::write(data.join("images/000003_1.png"), good).unwrap();
    let resumed = run(
        &[
            "train",
            "--data",
            &s(&data),
            "--out",
            &s(&run_dir),
            "--resume",
            "--quiet",
        ]
        .map(String::from),
        None,
    );
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let metrics = std::fs::read_to_string(run_dir.join("metrics.jsonl")).unwrap();
    assert_eq!(metrics.lines().count(), 2, "{metrics}");
    assert!(run_dir.join("model.safetensors").is_file());
}

#[test]
fn unwritable_output_folders_are_clear_errors() {
    // A read-only tmpfs (the tests run as root, where chmod does not stop writes); unmounted
    // when `read_only` drops, also when an assertion below fails.
    let tmp = tempfile::tempdir().unwrap();
    let read_only = Tmpfs::mount(&tmp.path().join("ro"), "ro,size=64k");
    let ro = read_only.dir();
    let fault = "Read-only file system";
    let data = tmp.path().join("data");
    toy_dataset::make_dataset(&data, 4, 0);
    let s = |p: PathBuf| p.to_str().unwrap().to_string();
    let cases: Vec<(&str, Vec<String>)> = vec![
        (
            "generate",
            [
                "generate",
                "--out",
                &s(ro.join("ds")),
                "--pairs",
                "1",
                "--width",
                "32",
                "--height",
                "24",
                "--msaa",
                "1",
                "--quiet",
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "train",
            [
                "train",
                "--data",
                &s(data.clone()),
                "--out",
                &s(ro.join("run")),
                "--epochs",
                "1",
                // The tiny views are too narrow for the default stereo network's correlation.
                "--model",
                "parallax",
                "--no-resize",
                "--quiet",
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "prep",
            [
                "prep",
                &s(data.join("images/000000_1.png")),
                "--out",
                &s(ro.join("prep")),
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "render-view",
            [
                "render-view",
                "--out",
                &s(ro.join("view")),
                "--width",
                "32",
                "--height",
                "24",
                "--msaa",
                "1",
            ]
            .map(String::from)
            .to_vec(),
        ),
    ];
    let mut failures = Vec::new();
    for (name, args) in cases {
        let output = run(&args, None);
        let target = args
            .iter()
            .position(|a| a == "--out")
            .map(|i| args[i + 1].clone())
            .unwrap();
        failures.extend(problems(
            name,
            &output,
            1,
            &[&target, fault],
            Path::new(&target),
        ));
    }
    assert!(
        failures.is_empty(),
        "{} problem(s):\n{}",
        failures.len(),
        failures.join("\n")
    );
}
