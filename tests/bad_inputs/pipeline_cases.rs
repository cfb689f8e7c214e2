//! Bad inputs of `generate`, `train`, `eval`, `predict` and `prep`.
//!
//! These need datasets and a trained run; `fixture::pipeline_fixture` builds them once in a temporary folder (a
//! toy dataset, one broken copy of it per fault, a 1-epoch run on it, a 1-pair generated
//! dataset). `{fx}` in a case's arguments is that folder, `{corpus}` the corpus, `{out}` a fresh
//! output folder.

/// One bad input for the dataset and training commands.
pub(super) struct PipelineCase {
    /// Short name shown on failure.
    pub(super) name: &'static str,
    /// Arguments after `parallax`.
    pub(super) args: &'static [&'static str],
    /// Substrings stderr must contain.
    pub(super) expect: &'static [&'static str],
    /// Exit code (1: parallax, 2: clap).
    pub(super) code: i32,
    /// Files a failed run may leave in `{out}`: only what `--resume` can use.
    pub(super) may_leave: &'static [&'static str],
}

/// A failed `train` may leave the run's `config.json` and an empty `metrics.jsonl`: `--resume`
/// starts the run from them once the data is fixed.
pub(super) const RUN_START: &[&str] = &["config.json", "metrics.jsonl"];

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

pub(super) const PIPELINE_CASES: &[PipelineCase] = &[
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
        expect: &[
            "--render-threads",
            "render threads must be between 1 and 16, got 0",
        ],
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
        expect: &[
            "image.bmp: cannot decode image: The image format Bmp is not supported \
             (hint: give a PNG or JPEG file)",
        ],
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
