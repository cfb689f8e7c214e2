//! End-to-end tests of `parallax prep`, `train`, `eval` and `predict` on a tiny hand-made
//! dataset (PNG views + label JSON + index.jsonl written here, not by `parallax generate`).

mod common;
use common::{
    TINY_MODEL, TINY_TRAINING, parallax, parallax_fails as fails, parallax_ok as ok, path_str as s,
    predicted_distance,
};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;
use toy_dataset::make_dataset;

fn train_args<'a>(data: &'a str, out: &'a str, model: &'a str, epochs: &'a str) -> Vec<&'a str> {
    let mut args = vec![
        "train",
        "--data",
        data,
        "--out",
        out,
        "--model",
        model,
        "--epochs",
        epochs,
        "--val-fraction",
        "0",
        "--quiet",
        "--checkpoint-every",
        "3",
    ];
    args.extend(TINY_TRAINING);
    args
}

#[test]
fn prep_writes_hand_computed_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    // 4×4, value 10·x + 50·y in every channel.
    image::RgbImage::from_fn(4, 4, |x, y| image::Rgb([(10 * x + 50 * y) as u8; 3]))
        .save(&a)
        .unwrap();
    let out = dir.path().join("out");
    ok(&[
        "prep",
        s(&a),
        "--out",
        s(&out),
        "--no-resize",
        "--crop",
        "25",
        "--alpha",
        "2",
        "--beta",
        "-30",
        "--colour",
        "grey",
    ]);
    let img = image::open(out.join("a.png")).unwrap().to_luma8();
    // Crop keeps x, y ∈ {1, 2}: 60, 70 / 110, 120 → |2v − 30| = 90, 110 / 190, 210.
    assert_eq!((img.width(), img.height()), (2, 2));
    assert_eq!(img.into_raw(), [90, 110, 190, 210]);
    ok(&[
        "prep",
        s(&a),
        s(&a),
        "--pairs",
        "--out",
        s(&out),
        "--size",
        "2x1",
    ]);
    let joined = image::open(out.join("a+a.png")).unwrap().to_luma8();
    assert_eq!((joined.width(), joined.height()), (4, 1));
    let e = fails(&["prep", s(&dir.path().join("missing.png")), "--out", s(&out)]);
    assert!(e.contains("missing.png"), "{e}");
}

#[test]
fn train_eval_predict_resume() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let distances = make_dataset(&data, 16, 0);
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.path().join("run");
    ok(&train_args(s(&data), s(&run), s(&model), "40"));

    // Over-fitting: the training loss falls at least 10×.
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = metrics
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 40);
    let (first, last) = (
        lines[0]["train_loss"].as_f64().unwrap(),
        lines[39]["train_loss"].as_f64().unwrap(),
    );
    assert!(
        last * 10.0 <= first,
        "loss fell only from {first} to {last}"
    );
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["input_shape"], serde_json::json!([1, 24, 64]));
    assert_eq!(config["prep"]["colour"], "grey");
    assert!(config["normalisation"]["scale"][0].as_f64().unwrap() > 0.0);
    for f in [
        "model.bpk",
        "model.safetensors",
        "loss.png",
        "mape.png",
        "filters.png",
        "checkpoint/optim.bpk",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }

    // eval --json equals statistics computed here from predict --json on every pair.
    let report: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--json",
    ]))
    .unwrap();
    assert_eq!(report["count"], 16);
    let mut abs = Vec::new();
    let mut rel = 0.0;
    for (i, d) in distances.iter().enumerate() {
        let e = (predicted_distance(&run, &data, i) - d).abs();
        abs.push(e);
        rel += e / d;
    }
    let n = abs.len() as f64;
    let close = |a: &serde_json::Value, b: f64| (a.as_f64().unwrap() - b).abs() < 1e-5;
    assert!(close(&report["mape_percent"], 100.0 * rel / n), "{report}");
    assert!(
        close(&report["mae_m"], abs.iter().sum::<f64>() / n),
        "{report}"
    );
    assert!(close(
        &report["rmse_m"],
        (abs.iter().map(|e| e * e).sum::<f64>() / n).sqrt()
    ));
    assert!(close(
        &report["distance"]["max"],
        abs.iter().cloned().fold(0.0, f64::max)
    ));
    assert!(close(
        &report["distance"]["min"],
        abs.iter().cloned().fold(f64::INFINITY, f64::min)
    ));
    assert!(report["mape_percent"].as_f64().unwrap() < 10.0, "{report}");
    let table = ok(&["eval", "--run", s(&run), "--data", s(&data)]);
    assert!(
        table.contains("average") && table.contains("MAPE"),
        "{table}"
    );

    // Resume: stopping after 5 steps and resuming ends exactly where the full run ended.
    let part = dir.path().join("part");
    let mut args = train_args(s(&data), s(&part), s(&model), "40");
    args.extend(["--stop-after", "5"]);
    ok(&args);
    assert!(!part.join("model.safetensors").exists());
    let resume_args = [
        "train",
        "--data",
        s(&data),
        "--out",
        s(&part),
        "--resume",
        "--quiet",
    ];
    ok(&resume_args);
    assert!(
        std::fs::read(run.join("model.safetensors")).unwrap()
            == std::fs::read(part.join("model.safetensors")).unwrap(),
        "resumed weights differ"
    );
    // Fine-tuning from the run with a MAPE goal it already meets stops at the validation of
    // step 0, before any training, and keeps the weights it started from.
    let tuned = dir.path().join("tuned");
    let mut args = train_args(s(&data), s(&tuned), s(&model), "5");
    let vf = args.iter().position(|a| *a == "--val-fraction").unwrap();
    args[vf + 1] = "0.3";
    args.extend(["--init", s(&run), "--until-mape", "50"]);
    let out = parallax(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("reached 50 % after 0.0 s"), "{err}");
    let m = std::fs::read_to_string(tuned.join("metrics.jsonl")).unwrap();
    assert_eq!(m.lines().count(), 1, "{m}");
    let first: serde_json::Value = serde_json::from_str(m.lines().next().unwrap()).unwrap();
    assert_eq!(first["step"], 0, "{m}");
    assert!(
        first["train_loss"].is_null() && first["val_mape"].as_f64().unwrap() <= 50.0,
        "{m}"
    );
    assert!(
        std::fs::read(run.join("model.safetensors")).unwrap()
            == std::fs::read(tuned.join("model.safetensors")).unwrap(),
        "a fine-tune that did not train changed the weights"
    );
    // A goal it does not meet yet: the step-0 line first, then training goes on.
    let tuning = dir.path().join("tuning");
    let mut args = train_args(s(&data), s(&tuning), s(&model), "1");
    args[vf + 1] = "0.3";
    args.extend([
        "--init",
        s(&run),
        "--until-mape",
        "0.000001",
        "--val-every",
        "2",
    ]);
    ok(&args);
    let m = std::fs::read_to_string(tuning.join("metrics.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = m
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(
        lines.len() >= 2 && lines[0]["step"] == 0 && lines[1]["step"] == 2,
        "{m}"
    );
    assert!(lines[1]["train_loss"].is_number(), "{m}");

    // Errors: a missing run, a mismatched pair, an existing run without --resume.
    let e = fails(&[
        "eval",
        "--run",
        s(&dir.path().join("nope")),
        "--data",
        s(&data),
    ]);
    assert!(e.contains("config.json"), "{e}");
    let small = dir.path().join("small.png");
    image::RgbImage::new(16, 12).save(&small).unwrap();
    let e = fails(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&small),
        "--right",
        s(&data.join("images/000000_2.png")),
    ]);
    assert!(e.contains("differ in size") || e.contains("size"), "{e}");
    let e = fails(&train_args(s(&data), s(&run), s(&model), "1"));
    assert!(e.contains("--resume"), "{e}");
}

#[test]
fn corrupt_image_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data, 6, 0);
    std::fs::write(data.join("images/000004_1.png"), b"not a png").unwrap();
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let out = dir.path().join("run");
    let e = fails(&train_args(s(&data), s(&out), s(&model), "1"));
    assert!(e.contains("000004_1.png"), "{e}");
    let out2 = dir.path().join("run2");
    let e = fails(&[
        "train",
        "--data",
        s(&dir.path().join("absent")),
        "--out",
        s(&out2),
        "--quiet",
    ]);
    assert!(e.contains("absent"), "{e}");
}

#[test]
fn camera_axes_runs_also_report_world_axes() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data, 8, 0);
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.path().join("run");
    let mut args = train_args(s(&data), s(&run), s(&model), "3");
    args.extend(["--target", "xyz-camera"]);
    ok(&args);
    let report: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--json",
    ]))
    .unwrap();
    // By hand: each camera-axes prediction turned with the toy camera's rotation (camera x =
    // world −y, y = world −z, z = world +x) against the label's world offset (d, −0.1, 0.05).
    let mut sums = [0.0f64; 3];
    for i in 0..8 {
        let out = ok(&[
            "predict",
            "--run",
            s(&run),
            "--json",
            "--left",
            s(&data.join(format!("images/{i:06}_1.png"))),
            "--right",
            s(&data.join(format!("images/{i:06}_2.png"))),
        ]);
        let p: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(p["frame"], "camera2");
        let c: Vec<f64> = p["xyz_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let d = 2.0 + (i % 8) as f64 * 0.5;
        let world = [c[2], -c[0], -c[1]];
        for (k, truth) in [d, -0.1, 0.05].iter().enumerate() {
            sums[k] += (world[k] - truth).abs();
        }
    }
    let w = &report["per_axis_world"];
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let got = w[axis]["avg"].as_f64().unwrap();
        assert!(
            (got - sums[k] / 8.0).abs() < 1e-4,
            "{axis}: {got} vs {} in {report}",
            sums[k] / 8.0
        );
    }
    // The camera-axes statistics stay where they were.
    assert!(report["per_axis"]["z"]["avg"].is_number(), "{report}");
    let table = ok(&["eval", "--run", s(&run), "--data", s(&data)]);
    assert!(table.contains("in world axes"), "{table}");
}
