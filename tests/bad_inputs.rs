//! The bad-input corpus (`tests/bad-inputs/`, written by its `make_corpus.py`): every broken
//! scene file, mesh, image and flag must give a non-zero exit, an error naming the file and the
//! fault, no panic, and no output left behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;

mod common;
use common::tmpfs::Tmpfs;

/// One bad input: what to run and what stderr must contain.
struct Case {
    /// Short name shown on failure.
    name: &'static str,
    /// Arguments after `parallax`; `{corpus}` and `{out}` / `{tmp}` are substituted.
    args: &'static [&'static str],
    /// Substrings stderr must contain: the file (with line:column for JSON) and the fault.
    expect: &'static [&'static str],
    /// Exit code: 1 for errors found by parallax, 2 for flag errors found by clap.
    code: i32,
}

/// `render-view --scene FILE` at 32×24, MSAA 1, into a fresh output folder.
macro_rules! scene_case {
    ($name:literal, $file:literal, [$($expect:literal),+ $(,)?]) => {
        Case {
            name: $name,
            args: &["render-view", "--scene", concat!("{corpus}/", $file), "--out", "{out}",
                    "--width", "32", "--height", "24", "--msaa", "1"],
            expect: &[$file, $($expect),+],
            code: 1,
        }
    };
}

const CASES: &[Case] = &[
    // Scene JSON: syntax and type errors carry file:line:column.
    scene_case!(
        "json syntax",
        "scene-syntax.json",
        ["scene-syntax.json:4:2:", "trailing comma"]
    ),
    scene_case!(
        "unknown key",
        "scene-unknown-key.json",
        ["scene-unknown-key.json:2:9:", "unknown field `objcts`"]
    ),
    scene_case!(
        "wrong type",
        "scene-wrong-type.json",
        [
            "scene-wrong-type.json:2:21:",
            "invalid type: string \"blue\""
        ]
    ),
    scene_case!(
        "NaN as a string",
        "scene-nan-string.json",
        [
            "scene-nan-string.json:2:21:",
            "invalid type: string \"NaN\""
        ]
    ),
    scene_case!(
        "NaN literal",
        "scene-nan-literal.json",
        ["scene-nan-literal.json:2:17:", "expected value"]
    ),
    scene_case!(
        "1e999",
        "scene-huge-literal.json",
        ["scene-huge-literal.json:2:21:", "number out of range"]
    ),
    scene_case!(
        "negative width",
        "scene-negative-width.json",
        [
            "scene-negative-width.json:2:23:",
            "invalid value: integer `-5`"
        ]
    ),
    scene_case!(
        "missing name",
        "scene-missing-name.json",
        ["scene-missing-name.json:5:3:", "missing field `name`"]
    ),
    // Scene content errors name the file and the field.
    scene_case!(
        "negative scale",
        "scene-negative-scale.json",
        ["object \"v\": scale = -1 must be a finite number in (0, 10000]"]
    ),
    scene_case!(
        "huge position",
        "scene-huge-position.json",
        ["position[0] = 1000000000 must be a finite number in [-100000, 100000]"]
    ),
    scene_case!(
        "huge camera width",
        "scene-huge-width.json",
        ["camera.width = 100000 must be in 1..=16384"]
    ),
    scene_case!(
        "empty name",
        "scene-empty-name.json",
        ["object name \" \": must not be empty"]
    ),
    scene_case!(
        "duplicate name",
        "scene-duplicate-name.json",
        ["duplicate name \"twin\""]
    ),
    scene_case!(
        "unknown built-in",
        "scene-unknown-builtin.json",
        ["unknown built-in mesh \"teapot\" (known: monkey-head, vase"]
    ),
    scene_case!(
        "mesh missing",
        "scene-mesh-missing.json",
        ["no-such-mesh.glb cannot be read: No such file or directory"]
    ),
    scene_case!(
        "mesh is a directory",
        "scene-mesh-directory.json",
        ["a-folder.glb is a directory, not a file"]
    ),
    scene_case!(
        "mesh under a file",
        "scene-mesh-not-dir-parent.json",
        ["obj-no-faces.obj/x.obj cannot be read: Not a directory"]
    ),
    scene_case!(
        "broken mesh in a scene",
        "scene-mesh-bad-gltf.json",
        [
            "object \"m\"",
            "gltf-wrong-magic.glb",
            "neither binary glTF"
        ]
    ),
    scene_case!(
        "texture missing",
        "scene-texture-missing.json",
        [
            "r/floor: material.texture",
            "no-such-texture.png: No such file"
        ]
    ),
    scene_case!(
        "texture corrupt",
        "scene-texture-corrupt.json",
        ["corrupt.png", "Format error decoding Png"]
    ),
    scene_case!(
        "texture format",
        "scene-texture-unsupported.json",
        ["image.bmp", "The image format Bmp is not supported"]
    ),
    scene_case!(
        "texture declares 60000²",
        "scene-texture-huge-declared.json",
        ["huge-declared.png", "Memory limit exceeded"]
    ),
    scene_case!(
        "texture too wide",
        "scene-texture-too-wide.json",
        [
            "too-wide.png",
            "image is 20000×1 pixels; each side must be 1..=16384"
        ]
    ),
    // Minimised fuzz crasher: an image with neither `uri` nor `bufferView` panicked in the gltf crate.
    scene_case!(
        "glTF image without a source",
        "../fuzz/regressions/gltf/image-without-source.gltf",
        ["images[0] has neither `uri` nor `bufferView`"]
    ),
    scene_case!(
        "unsupported extension",
        "mesh.stl",
        ["unsupported file type \".stl\""]
    ),
    scene_case!(
        "scene is a directory",
        "a-folder.glb",
        ["is a directory, not a file"]
    ),
    // glTF.
    scene_case!(
        "glb truncated",
        "gltf-truncated.glb",
        ["truncated GLB: the header declares"]
    ),
    scene_case!(
        "glb wrong magic",
        "gltf-wrong-magic.glb",
        ["neither binary glTF"]
    ),
    scene_case!(
        "glb bad JSON chunk",
        "gltf-bad-json-chunk.glb",
        ["not a valid glTF 2.0 file", "line 1 column 43"]
    ),
    scene_case!(
        "accessor out of bounds",
        "gltf-accessor-oob.gltf",
        ["100 elements of 12 bytes (stride 12) do not fit in buffer view 0 (36 bytes)"]
    ),
    scene_case!(
        "index out of range",
        "gltf-index-oob.gltf",
        ["mesh 0 primitive 0: index 7 is out of range for 3 vertices"]
    ),
    scene_case!(
        "NaN positions",
        "gltf-nan-positions.gltf",
        ["mesh 0 primitive 0: a vertex position is not finite"]
    ),
    scene_case!(
        "partial triangle",
        "gltf-partial-triangle.gltf",
        ["index count 2 is not a multiple of 3"]
    ),
    scene_case!(
        "zero triangles",
        "gltf-zero-triangles.gltf",
        ["no node of the scene has a mesh"]
    ),
    scene_case!(
        "10^9 vertices",
        "gltf-absurd-count.gltf",
        ["accessor count 1000000000 is outside 1..=16777216"]
    ),
    scene_case!(
        "12 GB buffer",
        "gltf-absurd-buffer.gltf",
        ["cannot load buffer data: No such file"]
    ),
    // OBJ. A missing MTL or texture is an error (not a warning): a silently grey object would
    // label a dataset with the wrong look.
    scene_case!(
        "OBJ bad number",
        "obj-bad-number.obj",
        ["line 2: cannot parse OBJ: position parse error"]
    ),
    scene_case!(
        "OBJ index out of range",
        "obj-index-oob.obj",
        ["face vertex index out of bounds"]
    ),
    scene_case!(
        "OBJ NaN",
        "obj-nan.obj",
        ["a vertex position is not finite"]
    ),
    scene_case!("OBJ no faces", "obj-no-faces.obj", ["contains no faces"]),
    scene_case!(
        "OBJ not UTF-8",
        "obj-not-utf8.obj",
        ["stream did not contain valid UTF-8"]
    ),
    scene_case!(
        "MTL missing",
        "obj-missing-mtl.obj",
        [
            "cannot load material library",
            "no-such-library.mtl: No such file or directory"
        ]
    ),
    scene_case!(
        "MTL texture missing",
        "obj-missing-texture.obj",
        [
            "no-such-texture.png",
            "map_Kd of material \"red\": No such file"
        ]
    ),
    scene_case!(
        "MTL texture corrupt",
        "obj-corrupt-texture.obj",
        [
            "corrupt.png",
            "map_Kd of material \"red\": Format error decoding Png"
        ]
    ),
    // Flags.
    Case {
        name: "width beyond the limit",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "100000",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &["--width", "100000 is not in 1..=16384"],
        code: 2,
    },
    Case {
        name: "camera file beyond the adapter limit",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-huge.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &[
            "image size 100000×24 is beyond this adapter's limit",
            "--width/--height",
        ],
        code: 1,
    },
    Case {
        name: "readback buffer beyond the adapter",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "16384",
            "--height",
            "16384",
            "--msaa",
            "1",
        ],
        expect: &[
            "image size 16384×16384 needs a 2147483648-byte readback buffer",
            "--width/--height",
        ],
        code: 1,
    },
    Case {
        name: "msaa 3",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "3",
        ],
        expect: &["--msaa", "MSAA must be 1 or 4, got `3`"],
        code: 2,
    },
    Case {
        name: "eye without look-at",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "32",
            "--height",
            "24",
            "--eye",
            "1,2,3",
        ],
        expect: &["required arguments were not provided", "--look-at"],
        code: 2,
    },
    Case {
        name: "eye with two numbers",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--eye",
            "1,2",
            "--look-at",
            "0,0,0",
        ],
        expect: &[
            "--eye",
            "expected X,Y,Z (three comma-separated numbers), got `1,2`",
        ],
        code: 2,
    },
    Case {
        name: "out is a file",
        args: &[
            "render-view",
            "--out",
            "{tmp}/a-file.txt",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &["a-file.txt exists and is not a folder"],
        code: 1,
    },
    Case {
        name: "out below a file",
        args: &[
            "render-view",
            "--out",
            "{tmp}/a-file.txt/sub",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &[
            "cannot create output folder",
            "a-file.txt/sub",
            "Not a directory",
        ],
        code: 1,
    },
    Case {
        name: "camera not a rotation",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-not-rotation.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &[
            "camera-not-rotation.json: invalid camera",
            "must be a rotation matrix",
        ],
        code: 1,
    },
    Case {
        name: "camera file garbage",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-garbage.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &["camera-garbage.json: not a camera file", "line 1 column 16"],
        code: 1,
    },
    Case {
        name: "assets export into a file",
        args: &["assets", "export", "{tmp}/a-file.txt"],
        expect: &["cannot create output folder", "a-file.txt"],
        code: 1,
    },
];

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

/// Whether the tests run as root (who reads files without read permission).
fn is_root() -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(0)
        == 0
}

/// A command running `program` such that file permissions bind it: as root, under `setpriv`
/// without the capabilities that let root read and search past them (CAP_DAC_OVERRIDE,
/// CAP_DAC_READ_SEARCH); as another user, plainly.
fn bound_by_permissions(program: &str) -> Command {
    if !is_root() {
        return Command::new(program);
    }
    let drop = "-dac_override,-dac_read_search";
    let mut command = Command::new("setpriv");
    command
        .args(["--inh-caps", drop, "--bounding-set", drop, "--"])
        .arg(program);
    command
}

/// Run `command`, failing the test with what to install when it cannot start.
fn output_of(mut command: Command) -> Output {
    command.output().unwrap_or_else(|e| {
        panic!(
            "cannot run {:?} ({e}): this test drops root's file-permission override with \
             `setpriv`; install util-linux (`apt-get install util-linux`)",
            command.get_program()
        )
    })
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

// --- generate, train, eval, predict, prep ------------------------------------------------------
//
// These need datasets and a trained run; `Fixture` builds them once in a temporary folder (a
// toy dataset, one broken copy of it per fault, a 1-epoch run on it, a 1-pair generated
// dataset). `{fx}` in a case's arguments is that folder, `{corpus}` the corpus, `{out}` a fresh
// output folder.

/// One bad input for the dataset and training commands.
struct PipelineCase {
    /// Short name shown on failure.
    name: &'static str,
    /// Arguments after `parallax`.
    args: &'static [&'static str],
    /// Substrings stderr must contain.
    expect: &'static [&'static str],
    /// Exit code (1: parallax, 2: clap).
    code: i32,
    /// Files a failed run may leave in `{out}`: only what `--resume` can use.
    may_leave: &'static [&'static str],
}

/// A failed `train` may leave the run's `config.json` and an empty `metrics.jsonl`: `--resume`
/// starts the run from them once the data is fixed.
const RUN_START: &[&str] = &["config.json", "metrics.jsonl"];

/// `train` with the fixture's tiny model on a dataset of 32×24 views.
macro_rules! train_case {
    ($name:literal, $data:literal, [$($extra:literal),*], [$($expect:literal),+ $(,)?], $leave:expr) => {
        PipelineCase {
            name: $name,
            args: &["train", "--data", concat!("{fx}/", $data), "--out", "{out}", "--model",
                    "{fx}/model.json", "--epochs", "1", "--batch", "4", "--no-resize", "--layout",
                    "side-by-side", "--colour", "grey", "--quiet", $($extra),*],
            expect: &[$($expect),+],
            code: 1,
            may_leave: $leave,
        }
    };
}

/// `generate` of one small pair into `{out}`, plus `$extra`.
macro_rules! generate_case {
    ($name:literal, [$($extra:literal),*], [$($expect:literal),+ $(,)?], $code:literal) => {
        PipelineCase {
            name: $name,
            args: &["generate", "--width", "32", "--height", "24", "--msaa", "1", "--quiet",
                    $($extra),*],
            expect: &[$($expect),+],
            code: $code,
            may_leave: &[],
        }
    };
}

const PIPELINE_CASES: &[PipelineCase] = &[
    // generate: flags.
    generate_case!(
        "--pairs 0",
        ["--out", "{out}", "--pairs", "0"],
        ["--pairs must be at least 1"],
        1
    ),
    generate_case!(
        "--shard 3/2",
        ["--out", "{out}", "--pairs", "4", "--shard", "3/2"],
        [
            "--shard",
            "shard must be K/N with 0 <= K < N (K is 0-based), got `3/2`"
        ],
        2
    ),
    generate_case!(
        "--shard 0/0",
        ["--out", "{out}", "--pairs", "4", "--shard", "0/0"],
        ["got `0/0`"],
        2
    ),
    generate_case!(
        "--quality 0",
        [
            "--out",
            "{out}",
            "--pairs",
            "1",
            "--format",
            "jpeg",
            "--quality",
            "0"
        ],
        ["--quality", "0 is not in 1..=100"],
        2
    ),
    PipelineCase {
        name: "--width 0",
        args: &[
            "generate", "--out", "{out}", "--pairs", "1", "--width", "0", "--height", "24",
            "--quiet",
        ],
        expect: &["--width and --height must be at least 1"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "--render-threads 0",
        args: &[
            "generate",
            "--out",
            "{out}",
            "--pairs",
            "1",
            "--width",
            "32",
            "--height",
            "24",
            "--render-threads",
            "0",
            "--quiet",
        ],
        expect: &["--render-threads must be between 1 and 16, got 0"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "resolution beyond the adapter",
        args: &[
            "generate", "--out", "{out}", "--pairs", "1", "--width", "100000", "--height", "24",
            "--quiet",
        ],
        expect: &["image size 100000×24 exceeds this adapter's limit of 16384 pixels per side"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        // Each side is within the adapter's 16384, but the 8-byte-a-pixel readback buffer
        // (2 GiB) is not within lavapipe's max_buffer_size (2 GiB − 1): refused before the
        // output folder exists, not a wgpu validation error after it is laid out.
        name: "readback buffer beyond the adapter",
        args: &[
            "generate", "--out", "{out}", "--pairs", "1", "--width", "16384", "--height", "16384",
            "--quiet",
        ],
        expect: &[
            "image size 16384×16384 needs a 2147483648-byte readback buffer",
            "max_buffer_size of",
            "--width/--height",
        ],
        code: 1,
        may_leave: &[],
    },
    generate_case!(
        "generate: scene missing",
        ["{fx}/no-such-scene.json", "--out", "{out}", "--pairs", "1"],
        [
            "cannot load scene",
            "no-such-scene.json",
            "No such file or directory"
        ],
        1
    ),
    generate_case!(
        "generate: broken scene",
        [
            "{corpus}/scene-syntax.json",
            "--out",
            "{out}",
            "--pairs",
            "1"
        ],
        ["scene-syntax.json:4:2: trailing comma"],
        1
    ),
    generate_case!(
        "generate: out is a file",
        ["--out", "{fx}/a-file.txt", "--pairs", "1"],
        ["a-file.txt: is a file, not a folder"],
        1
    ),
    generate_case!(
        "generate: out below a file",
        ["--out", "{fx}/a-file.txt/ds", "--pairs", "1"],
        ["a-file.txt/ds", "Not a directory"],
        1
    ),
    // recipe.procedural: the message names the field and the allowed values.
    generate_case!(
        "procedural target size",
        [
            "{corpus}/recipe-procedural-bad-size.json",
            "--out",
            "{out}",
            "--pairs",
            "1"
        ],
        [
            "recipe-procedural-bad-size.json",
            "recipe.procedural.targets[0].size_m must stay within [0.01, 10], but its draws span [0.5, 40]"
        ],
        1
    ),
    generate_case!(
        "procedural unknown style",
        [
            "{corpus}/recipe-procedural-unknown-style.json",
            "--out",
            "{out}",
            "--pairs",
            "1"
        ],
        [
            "recipe-procedural-unknown-style.json",
            "recipe.procedural.styles[0]: unknown style \"baroque\" (known: plaster, tiles"
        ],
        1
    ),
    // More lights than a frame holds is found before the folder is touched, not at pair N.
    generate_case!(
        "too many lights",
        [
            "{corpus}/recipe-too-many-lights.json",
            "--out",
            "{out}",
            "--pairs",
            "1"
        ],
        [
            "recipe-too-many-lights.json",
            "a pair can hold up to 18 lights",
            "recipe.randomize.point_lights.count",
            "recipe.procedural.room.ceiling.lamps.count"
        ],
        1
    ),
    // --resume on a dataset started with other settings ({fx}/gen: seed 1, 1 pair, 32×24).
    generate_case!(
        "--resume, other seed",
        [
            "--out", "{fx}/gen", "--pairs", "1", "--seed", "2", "--resume"
        ],
        ["gen: --resume: this folder was started with different settings (seed)"],
        1
    ),
    generate_case!(
        "--resume, other scene",
        [
            "{fx}/other-scene.json",
            "--out",
            "{fx}/gen",
            "--pairs",
            "1",
            "--seed",
            "1",
            "--resume"
        ],
        ["gen: --resume: this folder was started with different settings (scene)"],
        1
    ),
    generate_case!(
        "--resume, other pair count",
        [
            "--out", "{fx}/gen", "--pairs", "3", "--seed", "1", "--resume"
        ],
        ["different settings (pairs)"],
        1
    ),
    // train: datasets with a broken file.
    train_case!(
        "train: corrupt image",
        "corrupt-image",
        [],
        [
            "corrupt-image/images/000003_1.png: cannot decode image",
            "Format error decoding Png"
        ],
        RUN_START
    ),
    train_case!(
        "train: unsupported image format",
        "bmp-image",
        [],
        [
            "bmp-image/images/000003_1.png: cannot decode image: The image format Bmp is not supported"
        ],
        RUN_START
    ),
    train_case!(
        "train: left and right of different sizes",
        "left-right-sizes",
        [],
        [
            "left-right-sizes/images/000003_2.png: does not match",
            "000003_1.png",
            "differ in size",
            "16×12×1"
        ],
        RUN_START
    ),
    train_case!(
        "train: a pair of another size than the dataset",
        "pair-size",
        [],
        [
            "pair-size/images/000003_1.png: after preprocessing the pair is 384 values, the network expects 1×24×64"
        ],
        RUN_START
    ),
    train_case!(
        "train: image missing",
        "image-missing",
        [],
        ["image-missing/images/000005_2.png: No such file or directory"],
        RUN_START
    ),
    train_case!(
        "train: corrupt label",
        "corrupt-label",
        ["--target", "xyz-world"],
        ["corrupt-label/labels/000003.json: not a valid pair label: EOF while parsing"],
        &[]
    ),
    train_case!(
        "train: label missing",
        "label-missing",
        ["--target", "xyz-world"],
        ["label-missing/labels/000003.json: No such file or directory"],
        &[]
    ),
    train_case!(
        "train: label with a negative distance",
        "label-negative",
        ["--target", "xyz-world"],
        [
            "label-negative/labels/000003.json: distance_m = -2 must be a finite number of metres >= 0"
        ],
        &[]
    ),
    train_case!(
        "train: corrupt index.jsonl",
        "corrupt-index",
        [],
        ["corrupt-index/index.jsonl: line 3, column 22: EOF while parsing a value"],
        &[]
    ),
    train_case!(
        "train: index.jsonl leaving the dataset",
        "index-escape",
        [],
        [
            "index-escape/index.jsonl: line 2: path \"../../x.png\" is not a path inside the dataset folder"
        ],
        &[]
    ),
    train_case!(
        "train: empty index.jsonl",
        "empty-index",
        [],
        ["empty-index: the dataset has no pairs"],
        &[]
    ),
    train_case!(
        "train: neither index.jsonl nor labels/",
        "no-index",
        [],
        ["no-index: neither index.jsonl nor a readable labels/ folder"],
        &[]
    ),
    train_case!(
        "train: data is a file",
        "a-file.txt",
        [],
        ["a-file.txt: not a folder (expected a parallax dataset"],
        &[]
    ),
    // train: flags.
    PipelineCase {
        name: "train: --batch 0",
        args: &[
            "train",
            "--data",
            "{fx}/data",
            "--out",
            "{out}",
            "--batch",
            "0",
            "--quiet",
        ],
        expect: &["batch size and epochs must be at least 1"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "train: --epochs 0",
        args: &[
            "train",
            "--data",
            "{fx}/data",
            "--out",
            "{out}",
            "--epochs",
            "0",
            "--quiet",
        ],
        expect: &["batch size and epochs must be at least 1"],
        code: 1,
        may_leave: &[],
    },
    train_case!(
        "train: --lr NaN",
        "data",
        ["--lr", "NaN"],
        ["the learning rate must be > 0"],
        &[]
    ),
    train_case!(
        "train: --val-fraction 1",
        "data",
        ["--val-fraction", "1"],
        ["no training pairs left after holding out 100 % for validation"],
        &[]
    ),
    train_case!(
        "train: --init not a run",
        "data",
        ["--init", "{fx}/data"],
        ["--init", "data: no config.json"],
        &[]
    ),
    PipelineCase {
        name: "train: --resume on a folder that is no run",
        args: &[
            "train",
            "--data",
            "{fx}/data",
            "--out",
            "{fx}/data",
            "--resume",
            "--quiet",
        ],
        expect: &[
            "--resume needs a run folder",
            "data: no config.json: not a training run folder",
        ],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "train: new run into an existing run",
        args: &[
            "train",
            "--data",
            "{fx}/data",
            "--out",
            "{fx}/run",
            "--quiet",
        ],
        expect: &["run already holds a run: continue it with --resume"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        // Checked before the data is loaded: a missing --data is not reached.
        name: "train: out is a file",
        args: &[
            "train",
            "--data",
            "{fx}/no-such-data",
            "--out",
            "{fx}/a-file.txt",
            "--quiet",
        ],
        expect: &["--out", "a-file.txt exists and is not a folder"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "train: --resume, out is a file",
        args: &[
            "train",
            "--data",
            "{fx}/data",
            "--out",
            "{fx}/a-file.txt",
            "--resume",
            "--quiet",
        ],
        expect: &["--out", "a-file.txt exists and is not a folder"],
        code: 1,
        may_leave: &[],
    },
    // eval.
    PipelineCase {
        name: "eval: corrupt image",
        args: &["eval", "--run", "{fx}/run", "--data", "{fx}/corrupt-image"],
        expect: &["corrupt-image/images/000003_1.png: cannot decode image"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "eval: dataset of another image size",
        args: &["eval", "--run", "{fx}/run", "--data", "{fx}/pair-size"],
        expect: &["pair-size/images/000003_1.png: after preprocessing the pair is 384 values"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "eval: corrupt index.jsonl",
        args: &["eval", "--run", "{fx}/run", "--data", "{fx}/corrupt-index"],
        expect: &["corrupt-index/index.jsonl: line 3"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "eval: run is no run",
        args: &["eval", "--run", "{fx}/data", "--data", "{fx}/data"],
        expect: &["cannot load the run", "data: no config.json"],
        code: 1,
        may_leave: &[],
    },
    // predict.
    PipelineCase {
        name: "predict: corrupt image",
        args: &[
            "predict",
            "--run",
            "{fx}/run",
            "--left",
            "{corpus}/corrupt.png",
            "--right",
            "{fx}/data/images/000000_2.png",
        ],
        expect: &[
            "corrupt.png: cannot decode image",
            "Format error decoding Png",
        ],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "predict: unsupported format",
        args: &[
            "predict",
            "--run",
            "{fx}/run",
            "--left",
            "{fx}/data/images/000000_1.png",
            "--right",
            "{corpus}/image.bmp",
        ],
        expect: &["image.bmp: cannot decode image: The image format Bmp is not supported"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "predict: image missing",
        args: &[
            "predict",
            "--run",
            "{fx}/run",
            "--left",
            "{fx}/nope.png",
            "--right",
            "{fx}/data/images/000000_2.png",
        ],
        expect: &["nope.png: No such file or directory"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "predict: left and right of different sizes",
        args: &[
            "predict",
            "--run",
            "{fx}/run",
            "--left",
            "{fx}/data/images/000003_1.png",
            "--right",
            "{fx}/left-right-sizes/images/000003_2.png",
        ],
        expect: &[
            "left-right-sizes/images/000003_2.png: is 16×12 but",
            "000003_1.png is 32×24",
        ],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "predict: images of another size than the run's",
        args: &[
            "predict",
            "--run",
            "{fx}/run",
            "--left",
            "{fx}/pair-size/images/000003_1.png",
            "--right",
            "{fx}/pair-size/images/000003_2.png",
        ],
        expect: &[
            "pair-size/images/000003_1.png: a 16×12 image",
            "the run's network takes 1×24×64",
        ],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "predict: run is no run",
        args: &[
            "predict",
            "--run",
            "{fx}/a-file.txt",
            "--left",
            "{fx}/data/images/000000_1.png",
            "--right",
            "{fx}/data/images/000000_2.png",
        ],
        expect: &["cannot load the run", "a-file.txt: no config.json"],
        code: 1,
        may_leave: &[],
    },
    // prep.
    PipelineCase {
        name: "prep: corrupt image",
        args: &["prep", "{corpus}/corrupt.png", "--out", "{out}"],
        expect: &[
            "corrupt.png: cannot decode image",
            "Format error decoding Png",
        ],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: unsupported format",
        args: &["prep", "{corpus}/image.bmp", "--out", "{out}"],
        expect: &["image.bmp: cannot decode image: The image format Bmp is not supported"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: image missing",
        args: &["prep", "{fx}/nope.png", "--out", "{out}"],
        expect: &["nope.png: No such file or directory"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: --pairs with an odd count",
        args: &[
            "prep",
            "--pairs",
            "{fx}/data/images/000000_1.png",
            "{fx}/data/images/000000_2.png",
            "{fx}/data/images/000001_1.png",
            "--out",
            "{out}",
        ],
        expect: &["--pairs needs an even number of images"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: --size 0x0",
        args: &[
            "prep",
            "--size",
            "0x0",
            "{fx}/data/images/000000_1.png",
            "--out",
            "{out}",
        ],
        expect: &["--size \"0x0\": expected WIDTHxHEIGHT with positive integers"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: --crop 60",
        args: &[
            "prep",
            "--crop",
            "60",
            "{fx}/data/images/000000_1.png",
            "--out",
            "{out}",
        ],
        expect: &["crop margin must be in [0, 50) percent"],
        code: 1,
        may_leave: &[],
    },
    PipelineCase {
        name: "prep: out is a file",
        args: &[
            "prep",
            "{fx}/data/images/000000_1.png",
            "--out",
            "{fx}/a-file.txt",
        ],
        expect: &["--out", "a-file.txt exists and is not a folder"],
        code: 1,
        may_leave: &[],
    },
];

/// The tiny network of the fixture's run.
const TINY_MODEL: &str = r#"{"layers":[{"type":"conv","filters":4,"kernel":3},{"type":"pool"},{"type":"dense","units":8}]}"#;

/// Breaks one copy of the toy dataset in one way.
type Breaker<'a> = &'a dyn Fn(&Path);

/// Build the datasets and runs the pipeline cases refer to; returns the folder.
fn pipeline_fixture() -> tempfile::TempDir {
    let fx = tempfile::tempdir().unwrap();
    let root = fx.path();
    let data = root.join("data");
    toy_dataset::make_dataset(&data, 8, 0);
    std::fs::write(root.join("model.json"), TINY_MODEL).unwrap();
    std::fs::write(root.join("a-file.txt"), "precious\n").unwrap();
    // A valid scene other than the built-in one.
    std::fs::write(
        root.join("other-scene.json"),
        r#"{"objects": [{"name": "v", "mesh": "builtin:vase"}]}"#,
    )
    .unwrap();
    let small = |path: PathBuf| image::RgbImage::new(16, 12).save(path).unwrap();
    let edit_index = |dir: &Path, line: usize, f: &dyn Fn(&str) -> String| {
        let path = dir.join("index.jsonl");
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(i, l)| if i == line { f(l) } else { l.to_string() })
            .collect();
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    };
    let corpus = corpus();
    let variants: [(&str, Breaker); 12] = [
        ("corrupt-image", &|d| {
            std::fs::copy(corpus.join("corrupt.png"), d.join("images/000003_1.png")).unwrap();
        }),
        ("bmp-image", &|d| {
            std::fs::copy(corpus.join("image.bmp"), d.join("images/000003_1.png")).unwrap();
        }),
        ("left-right-sizes", &|d| {
            small(d.join("images/000003_2.png"))
        }),
        ("pair-size", &|d| {
            small(d.join("images/000003_1.png"));
            small(d.join("images/000003_2.png"));
        }),
        ("image-missing", &|d| {
            std::fs::remove_file(d.join("images/000005_2.png")).unwrap()
        }),
        ("corrupt-label", &|d| {
            std::fs::write(
                d.join("labels/000003.json"),
                r#"{"schema": "parallax.pair/1", "#,
            )
            .unwrap()
        }),
        ("label-missing", &|d| {
            std::fs::remove_file(d.join("labels/000003.json")).unwrap()
        }),
        ("label-negative", &|d| {
            let path = d.join("labels/000003.json");
            let mut label: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
            label["distance_m"] = serde_json::json!(-2.0);
            std::fs::write(&path, label.to_string()).unwrap();
        }),
        ("corrupt-index", &|d| {
            edit_index(d, 2, &|_| r#"{"index": 2, "label": "#.to_string())
        }),
        ("index-escape", &|d| {
            edit_index(d, 1, &|l| l.replace("images/000001_2.png", "../../x.png"))
        }),
        ("empty-index", &|d| {
            std::fs::write(d.join("index.jsonl"), "").unwrap()
        }),
        ("no-index", &|d| {
            std::fs::remove_file(d.join("index.jsonl")).unwrap();
            std::fs::remove_dir_all(d.join("labels")).unwrap();
        }),
    ];
    for (name, break_it) in variants {
        let dir = root.join(name);
        toy_dataset::make_dataset(&dir, 8, 0);
        break_it(&dir);
    }
    let s = |p: PathBuf| p.to_str().unwrap().to_string();
    let ok = |args: Vec<String>| {
        let out = run(&args, None);
        assert!(
            out.status.success(),
            "fixture: parallax {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    ok([
        "train",
        "--data",
        &s(data.clone()),
        "--out",
        &s(root.join("run")),
        "--model",
        &s(root.join("model.json")),
        "--epochs",
        "1",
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
    .to_vec());
    ok([
        "generate",
        "--out",
        &s(root.join("gen")),
        "--pairs",
        "1",
        "--seed",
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
    .to_vec());
    fx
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
