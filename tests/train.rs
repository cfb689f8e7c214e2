//! End-to-end tests of `parallax prep`, `train`, `eval` and `predict` on a tiny hand-made
//! dataset (PNG views + label JSON + index.jsonl written here, not by `parallax generate`).

mod common;
use common::{
    TINY_MODEL, TINY_TRAINING, parallax, parallax_fails as fails, parallax_ok as ok, path_str as s,
    predicted_distance,
};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;
use toy_dataset::{Toy, make_dataset, make_toy_dataset};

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

/// `eval --run RUN --data DATA --predictions CSV`: each pair's predicted distance from the
/// CSV (in dataset order), and the text `eval` printed.
fn eval_predictions(
    run: &std::path::Path,
    data: &std::path::Path,
    csv: &std::path::Path,
) -> (Vec<f64>, String) {
    let text = ok(&[
        "eval",
        "--run",
        s(run),
        "--data",
        s(data),
        "--predictions",
        s(csv),
    ]);
    let predicted = std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(4)
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        })
        .collect();
    (predicted, text)
}

/// Write `baseline(i)` as `rig.baseline_m` into the labels of pairs `0..pairs` of `data`.
fn set_baselines(data: &std::path::Path, pairs: usize, baseline: impl Fn(usize) -> f64) {
    for i in 0..pairs {
        let path = data.join(format!("labels/{i:06}.json"));
        let mut label: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        label["rig"]["baseline_m"] = serde_json::json!(baseline(i));
        std::fs::write(&path, label.to_string()).unwrap();
    }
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

/// One function on purpose: eval, predict and resume all read the one run trained at the start, the
/// slow part.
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
    // A model file trains as the thesis did: MSE, constant learning rate, no mirrored pairs.
    assert_eq!(config["loss"], "mse");
    assert_eq!(config["lr_schedule"], "constant");
    assert_eq!(config["mirror"], false);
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
    // Every pair is judged, and the shares add up.
    let v = &report["verdicts"];
    let judged: u64 = ["ok", "uncertain", "no_answer"]
        .iter()
        .map(|k| v[k].as_u64().unwrap())
        .sum();
    assert_eq!((v["pairs"].as_u64(), judged), (Some(16), 16), "{v}");
    // One image given as both views has no answer, in JSON and in words.
    let view = data.join("images/000000_1.png");
    let args = [
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&view),
        "--right",
        s(&view),
    ];
    let p: serde_json::Value =
        serde_json::from_str(&ok(&[&args[..], &["--json"]].concat())).unwrap();
    assert_eq!(
        (&p["verdict"], &p["check"]),
        (&"no_answer".into(), &"identical".into()),
        "{p}"
    );
    let text = ok(&args);
    assert!(
        text.contains("distance from camera 2: no answer — the two views are the same image"),
        "{text}"
    );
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

/// Train a tiny run that resizes every view to 32×24 (so datasets of other sizes evaluate), on
/// toy pairs of `rig`.
fn resizing_run(dir: &std::path::Path, name: &str, rig: &'static str) -> std::path::PathBuf {
    let data = dir.join(format!("{name}-data"));
    make_toy_dataset(
        &data,
        8,
        0,
        Toy {
            rig: Some(rig),
            ..Toy::default()
        },
    );
    let model = dir.join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.join(name);
    ok(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&run),
        "--model",
        s(&model),
        "--epochs",
        "2",
        "--val-fraction",
        "0",
        "--quiet",
        "--batch",
        "4",
        "--size",
        "32x24",
        "--layout",
        "side-by-side",
        "--colour",
        "grey",
    ]);
    run
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// One function on purpose: every input below is judged by the one run trained at the start, the
/// slow part.
#[test]
fn answers_outside_the_training_data_are_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let run = resizing_run(dir.path(), "run", "converged");
    let config_path = run.join("config.json");
    let mut config = json(&std::fs::read_to_string(&config_path).unwrap());
    let t = &config["training_data"];
    assert_eq!(t["distance_m"], serde_json::json!([2.0, 5.5]), "{t}");
    assert_eq!(t["images"]["width_px"], serde_json::json!([32, 32]), "{t}");
    assert_eq!(
        t["images"]["intrinsics"]["fx_px"],
        serde_json::json!([30.0, 30.0]),
        "{t}"
    );
    assert_eq!(t["rigs"], serde_json::json!(["converged"]), "{t}");
    assert_eq!(config["normalisation"]["log"], serde_json::json!([true]));

    // The same camera at twice the size: a size note, no intrinsics warning.
    let big = dir.path().join("big");
    make_toy_dataset(
        &big,
        8,
        0,
        Toy {
            width: 64,
            height: 48,
            rig: Some("converged"),
            ..Toy::default()
        },
    );
    let e = json(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&big),
        "--json",
    ]));
    assert_eq!(e["count"], 8);
    let kinds: Vec<&str> = e["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["image_size"], "{e}");
    assert_eq!(
        e["warnings"][0]["input"]["width_px"],
        serde_json::json!([64, 64])
    );
    // Another aspect and a longer lens: both named, with their numbers.
    let wide = dir.path().join("wide");
    make_toy_dataset(
        &wide,
        8,
        0,
        Toy {
            width: 48,
            height: 24,
            focal_factor: 2.0,
            rig: Some("converged"),
        },
    );
    let e = json(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&wide),
        "--json",
    ]));
    let w = e["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 2, "{e}");
    assert_eq!(w[0]["kind"], "aspect");
    assert_eq!(
        w[0]["message"],
        "the evaluated data 48x24 (aspect 2.00) differs from the training data's 32x24 (aspect 1.33)"
    );
    assert_eq!(w[1]["kind"], "intrinsics");
    // fx/width: 2 · 30 · 1.5 / 48 = 1.875 against 30 / 32 = 0.9375.
    assert!(
        w[1]["message"]
            .as_str()
            .unwrap()
            .contains("fx/width 1.875 vs 0.938"),
        "{e}"
    );
    assert_eq!(
        w[1]["input"]["fx_per_width"],
        serde_json::json!([1.875, 1.875])
    );
    let text = ok(&["eval", "--run", s(&run), "--data", s(&wide)]);
    assert!(
        text.contains("warning: the evaluated data 48x24 (aspect 2.00) differs"),
        "{text}"
    );
    assert!(
        text.contains(
            "warning: the evaluated data has other camera intrinsics than the training data"
        ),
        "{text}"
    );

    // A training range no prediction falls in: every answer is flagged, in eval and predict.
    config["training_data"]["distance_m"] = serde_json::json!([10.0, 20.0]);
    std::fs::write(&config_path, config.to_string()).unwrap();
    let data = dir.path().join("run-data");
    let e = json(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--json",
    ]));
    let o = &e["outside_training_range"];
    assert_eq!(
        (
            o["count"].as_u64(),
            o["below"].as_u64(),
            o["above"].as_u64(),
            o["of"].as_u64()
        ),
        (Some(8), Some(8), Some(0), Some(8)),
        "{e}"
    );
    assert_eq!(o["training_distance_m"], serde_json::json!([10.0, 20.0]));
    let text = ok(&["eval", "--run", s(&run), "--data", s(&data)]);
    assert!(text.contains("warning: 8 of 8 predictions (100.0 %) are outside the training data's distance range 10.00–20.00 m (8 below, 0 above)"), "{text}");
    let left = data.join("images/000001_1.png");
    let right = data.join("images/000001_2.png");
    let p = json(&ok(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&left),
        "--right",
        s(&right),
        "--json",
    ]));
    let d = p["distance_m"].as_f64().unwrap();
    assert!(d > 0.0, "{p}");
    assert_eq!(p["warnings"][0]["kind"], "outside_training_range", "{p}");
    assert_eq!(p["warnings"][0]["input"].as_f64(), Some(d));
    let text = ok(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&left),
        "--right",
        s(&right),
    ]);
    assert!(text.contains(&format!("warning: the predicted distance {d:.3} m is outside the training data's distance range 10.00–20.00 m")), "{text}");
    // A photo pair of another aspect, with its intrinsics given: both differences named, and
    // the baseline it was not given assumed.
    let (wl, wr) = (
        wide.join("images/000001_1.png"),
        wide.join("images/000001_2.png"),
    );
    let p = json(&ok(&[
        "predict",
        "--run",
        s(&run),
        "--left",
        s(&wl),
        "--right",
        s(&wr),
        "--json",
        "--K",
        "90,90,24,12",
        "--dist",
        "0,0,0,0",
    ]));
    let kinds: Vec<&str> = p["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        ["outside_training_range", "aspect", "intrinsics", "baseline"],
        "{p}"
    );
    assert_eq!(
        p["warnings"][1]["message"],
        "input (after the photo steps) 48x24 (aspect 2.00) differs from the training data's 32x24 (aspect 1.33)"
    );
    assert!(
        p["warnings"][2]["message"]
            .as_str()
            .unwrap()
            .contains("fx/width 1.875 vs 0.938"),
        "{p}"
    );
}

#[test]
fn a_run_refuses_pairs_of_a_rig_it_was_not_trained_on() {
    let dir = tempfile::tempdir().unwrap();
    for (trained, other) in [("converged", "parallel"), ("parallel", "converged")] {
        let run = resizing_run(dir.path(), trained, trained);
        let foreign = dir.path().join(format!("{other}-pairs"));
        if !foreign.exists() {
            make_toy_dataset(
                &foreign,
                4,
                0,
                Toy {
                    rig: Some(other),
                    ..Toy::default()
                },
            );
        }
        let e = fails(&["eval", "--run", s(&run), "--data", s(&foreign)]);
        assert!(
            e.contains(&format!(
                "is of the {other} rig, but the run was trained on the {trained} rig only"
            )),
            "{e}"
        );
        let (l, r) = (
            foreign.join("images/000000_1.png"),
            foreign.join("images/000000_2.png"),
        );
        let predict = |rig: Option<&'static str>| -> Vec<&str> {
            let mut args = vec![
                "predict",
                "--run",
                s(&run),
                "--left",
                s(&l),
                "--right",
                s(&r),
            ];
            args.extend(rig.map(|rig| ["--rig", rig]).into_iter().flatten());
            args
        };
        let e = fails(&predict(Some(other)));
        assert!(
            e.contains(&format!("--rig {other}"))
                && e.contains(&format!("trained on the {trained} rig only")),
            "{e}"
        );
        // Its own rig (given or by default) is answered.
        ok(&predict(Some(trained)));
        ok(&predict(None));
        ok(&[
            "eval",
            "--run",
            s(&run),
            "--data",
            s(&dir.path().join(format!("{trained}-data"))),
        ]);
    }
    // An old run (no record of its rig) answers for any rig, as before.
    let run = dir.path().join("converged");
    let path = run.join("config.json");
    let mut config = json(&std::fs::read_to_string(&path).unwrap());
    config.as_object_mut().unwrap().remove("training_data");
    config["normalisation"]
        .as_object_mut()
        .unwrap()
        .remove("log");
    std::fs::write(&path, config.to_string()).unwrap();
    let foreign = dir.path().join("parallel-pairs");
    let e = json(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&foreign),
        "--json",
    ]));
    assert!(
        e["outside_training_range"].is_null() && e["warnings"] == serde_json::json!([]),
        "{e}"
    );
}

/// A disparity run answers `(fx/W)·B/Z` and turns it into metres with each pair's own camera
/// and baseline: `eval` with the baseline in each label, `predict` with `--baseline` (twice the
/// baseline, exactly twice the distance, the same disparity), and without a baseline it says
/// which it assumed and does not answer `ok`. The run records its training disparities;
/// pairs of a converged rig are refused by name.
#[test]
fn disparity_runs_answer_in_each_rigs_metres() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let toy = Toy {
        rig: Some("parallel"),
        ..Toy::default()
    };
    let distances = make_toy_dataset(&data, 8, 0, toy);
    // Odd pairs were taken with a 0.5 m rig.
    let baseline = |i: usize| if i % 2 == 1 { 0.5 } else { 1.0 };
    set_baselines(&data, 8, baseline);
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.path().join("run");
    let mut args = train_args(s(&data), s(&run), s(&model), "3");
    args.extend(["--target", "disparity"]);
    ok(&args);

    // The toy camera: fx = 30 px at 32 px width.
    let fx_per_width = 30.0 / 32.0;
    let truths: Vec<f64> = (0..8)
        .map(|i| fx_per_width * baseline(i) / distances[i])
        .collect();
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    let recorded = &config["training_data"]["disparity_per_width"];
    let lo = truths.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = truths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for (k, want) in [lo, hi].into_iter().enumerate() {
        let got = recorded[k].as_f64().unwrap_or(f64::NAN);
        assert!((got - want).abs() < 1e-12, "{recorded} vs [{lo}, {hi}]");
    }

    let (evaluated, _) = eval_predictions(&run, &data, &dir.path().join("answers.csv"));
    assert_eq!(evaluated.len(), 8);
    let predict = |i: usize, baseline: Option<f64>| {
        let b = baseline.map(|b| b.to_string());
        let mut args = vec![
            "predict".to_string(),
            "--run".into(),
            s(&run).into(),
            "--json".into(),
            "--left".into(),
            s(&data.join(format!("images/{i:06}_1.png"))).into(),
            "--right".into(),
            s(&data.join(format!("images/{i:06}_2.png"))).into(),
        ];
        if let Some(b) = b {
            args.extend(["--baseline".into(), b]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        serde_json::from_str::<serde_json::Value>(&ok(&args)).unwrap()
    };
    let number = |p: &serde_json::Value, key: &str| p[key].as_f64().unwrap_or(f64::NAN);
    for (i, &from_eval) in evaluated.iter().enumerate() {
        let own = predict(i, Some(baseline(i)));
        let twice = predict(i, Some(2.0 * baseline(i)));
        let (d_own, d_twice) = (number(&own, "distance_m"), number(&twice, "distance_m"));
        // eval's CSV keeps 6 decimals.
        assert!(
            (d_own - from_eval).abs() < 2e-6,
            "pair {i}: {d_own} vs eval {from_eval}"
        );
        assert!(
            (d_twice / d_own - 2.0).abs() < 1e-9,
            "pair {i}: {d_own} → {d_twice}"
        );
        assert_eq!(own["disparity_px"], twice["disparity_px"], "pair {i}");
        // The disparity in input pixels is the distance's disparity at the toy camera.
        let px = number(&own, "disparity_px");
        let back = fx_per_width * baseline(i) / (px / 32.0);
        assert!(
            (back / d_own - 1.0).abs() < 1e-9,
            "pair {i}: {px} px, {d_own} m"
        );
        assert_eq!(
            own["converted_with"]["baseline_m"],
            serde_json::json!(baseline(i))
        );
        assert!(
            own["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .all(|w| w["kind"] != "baseline"),
            "{own}"
        );
    }
    // Without a baseline: the middle training baseline, said, and never an `ok`.
    let assumed = predict(0, None);
    assert_eq!(
        assumed["converted_with"]["baseline_m"],
        serde_json::json!(0.75)
    );
    assert!(
        assumed["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["kind"] == "baseline"),
        "{assumed}"
    );
    assert_ne!(assumed["verdict"], "ok", "{assumed}");

    let converged = dir.path().join("converged");
    make_toy_dataset(
        &converged,
        4,
        0,
        Toy {
            rig: Some("converged"),
            ..Toy::default()
        },
    );
    let run2 = dir.path().join("run2");
    let mut args = train_args(s(&converged), s(&run2), s(&model), "1");
    args.extend(["--target", "disparity"]);
    let e = fails(&args);
    assert!(
        e.contains("parallel rig") && e.contains("000000.json"),
        "{e}"
    );
}

#[test]
fn a_trained_run_states_a_calibrated_interval_and_eval_measures_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_toy_dataset(&data, 240, 0, Toy::default());
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.path().join("run");
    let mut args = train_args(s(&data), s(&run), s(&model), "2");
    // Half the pairs held out: enough to fit and calibrate the interval (≥ 40) and the pair
    // check (≥ 100) on.
    let at = args.iter().position(|a| *a == "--val-fraction").unwrap();
    args[at + 1] = "0.5";
    let out = parallax(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("90 % interval fitted on"), "{stderr}");
    let head: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("interval.json")).unwrap()).unwrap();
    assert_eq!(head["schema"], "parallax.interval/1");
    let pairs = head["fitted_on"]["pairs"].as_u64().unwrap();
    assert!((100..=140).contains(&pairs), "{pairs} held-out pairs");
    // Split-conformal: at least 90 % of the held-out scores lie within the factor.
    let held = head["fitted_on"]["held_out_coverage_percent"]
        .as_f64()
        .unwrap();
    assert!((90.0..=100.0).contains(&held), "{held}");

    // eval: every answered pair has an interval around its answer; the coverage counts them.
    let csv = dir.path().join("answers.csv");
    let e = json(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--json",
        "--predictions",
        s(&csv),
    ]));
    let coverage = &e["interval"];
    assert_eq!(coverage["level_percent"], 90.0);
    let n = coverage["pairs"].as_u64().unwrap() as usize;
    let answered =
        e["verdicts"]["pairs"].as_u64().unwrap() - e["verdicts"]["no_answer"].as_u64().unwrap();
    assert_eq!(n as u64, answered);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(
        "label,target,verdict,true_m,predicted_m,error_m,error_percent,interval_low_m,interval_high_m\n"
    ));
    let mut inside = 0;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[2] == "no_answer" {
            assert_eq!((f[7], f[8]), ("", ""), "{line}");
            continue;
        }
        let num = |i: usize| f[i].parse::<f64>().unwrap_or(f64::NAN);
        let (truth, answer, low, high) = (num(3), num(4), num(7), num(8));
        assert!(low < answer && answer < high, "{line}");
        // A ratio around the answer.
        assert!(
            (low * high / (answer * answer) - 1.0).abs() < 1e-4,
            "{line}"
        );
        inside += usize::from(low <= truth && truth <= high);
    }
    let covered = coverage["covered_percent"].as_f64().unwrap();
    assert!((covered - 100.0 * inside as f64 / n as f64).abs() < 1e-9);

    // `predict --run RUN --json` on two views.
    let predict_json = |first: &std::path::Path, second: &std::path::Path| {
        json(&ok(&[
            "predict",
            "--run",
            s(&run),
            "--json",
            "--left",
            s(first),
            "--right",
            s(second),
        ]))
    };
    // predict: the same interval in JSON and text.
    let left = data.join("images/000003_1.png");
    let right = data.join("images/000003_2.png");
    let p = predict_json(&left, &right);
    let d = p["distance_m"].as_f64().unwrap();
    if p["verdict"] != "no_answer" {
        let low = p["interval_m"][0].as_f64().unwrap();
        let high = p["interval_m"][1].as_f64().unwrap();
        assert!(low < d && d < high, "{p}");
        let text = ok(&[
            "predict",
            "--run",
            s(&run),
            "--left",
            s(&left),
            "--right",
            s(&right),
        ]);
        assert!(
            text.contains(&format!("90 % interval: {low:.3}–{high:.3} m")),
            "{text}"
        );
    }
    // One view twice has no answer, and so no interval.
    let p = predict_json(&left, &left);
    assert_eq!(p["verdict"], "no_answer");
    assert!(p["interval_m"].is_null(), "{p}");

    // The pair check beside it: the same held-out pairs, refusing about 1 % of them, and
    // predict states its score against the threshold.
    assert!(stderr.contains("pair check fitted on"), "{stderr}");
    let check: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("pair-check.json")).unwrap())
            .unwrap();
    assert_eq!(check["schema"], "parallax.pair-check/1");
    assert_eq!(check["fitted_on"]["pairs"].as_u64(), Some(pairs));
    let refused = check["fitted_on"]["refused_valid_percent"]
        .as_f64()
        .unwrap();
    assert!((0.0..=3.0).contains(&refused), "{refused}");
    let threshold = check["threshold"].as_f64().unwrap();
    for (first, second) in [(&left, &right), (&right, &left)] {
        let p = predict_json(first, second);
        assert_eq!(p["pair_check"]["threshold"], check["threshold"], "{p}");
        let score = p["pair_check"]["score"].as_f64().unwrap();
        // Refused by the pair check exactly when it scores below the threshold and no
        // classical check refused first.
        let classical = [
            "identical",
            "mirrored",
            "texture",
            "correspondence",
            "rows_differ",
            "negative_parallax",
        ]
        .iter()
        .chain(&["no_parallax", "farther", "nearer"])
        .any(|c| p["check"] == *c);
        assert_eq!(
            p["check"] == "not_a_pair",
            score < threshold && !classical,
            "{p}"
        );
    }

    // fit-interval refits both heads from the same validation pairs byte for byte ...
    let first = std::fs::read(run.join("interval.json")).unwrap();
    let first_check = std::fs::read(run.join("pair-check.json")).unwrap();
    ok(&["fit-interval", "--run", s(&run), "--data", s(&data)]);
    assert_eq!(std::fs::read(run.join("interval.json")).unwrap(), first);
    assert_eq!(
        std::fs::read(run.join("pair-check.json")).unwrap(),
        first_check
    );
    // ... refuses too few pairs, naming the count ...
    let few = dir.path().join("few");
    make_toy_dataset(&few, 10, 500, Toy::default());
    // fit-interval --all-pairs on `data`: its output, or its error when it is to fail.
    let on_all_pairs = |data: &std::path::Path, succeeds: bool| {
        let args = [
            "fit-interval",
            "--run",
            s(&run),
            "--data",
            s(data),
            "--all-pairs",
        ];
        if succeeds { ok(&args) } else { fails(&args) }
    };
    let err = on_all_pairs(&few, false);
    assert!(
        err.contains("holds 10 pairs") && err.contains("at least 40"),
        "{err}"
    );
    // ... and a broken head is named by eval, while fit-interval replaces it.
    for (file, bytes) in [("interval.json", &first), ("pair-check.json", &first_check)] {
        std::fs::write(run.join(file), "{\"schema\": 3}").unwrap();
        let err = fails(&["eval", "--run", s(&run), "--data", s(&data)]);
        assert!(err.contains(file), "{err}");
        ok(&["fit-interval", "--run", s(&run), "--data", s(&data)]);
        assert_eq!(&std::fs::read(run.join(file)).unwrap(), bytes);
    }
    // Fitted again on fewer pairs than the pair check needs, the old check goes: it belonged
    // to the other fit.
    let some = dir.path().join("some");
    make_toy_dataset(&some, 60, 700, Toy::default());
    let text = on_all_pairs(&some, true);
    assert!(text.contains("no pair check"), "{text}");
    assert!(!run.join("pair-check.json").exists());
}

#[test]
fn distance_runs_answer_pairs_of_another_baseline_for_their_own_rig() {
    let dir = tempfile::tempdir().unwrap();
    let toy = Toy {
        rig: Some("parallel"),
        ..Toy::default()
    };
    // The same pairs twice: as taken by the training rig (1 m), and labelled as taken by a rig a
    // quarter as wide (inside 1 % of 1 m: the training rig still).
    let with_baseline = |name: &str, baseline: f64| {
        let data = dir.path().join(name);
        make_toy_dataset(&data, 8, 0, toy);
        set_baselines(&data, 8, |_| baseline);
        data
    };
    let (data, quarter, close) = (
        with_baseline("data", 1.0),
        with_baseline("quarter", 0.25),
        with_baseline("close", 1.005),
    );
    let model = dir.path().join("model.json");
    std::fs::write(&model, TINY_MODEL).unwrap();
    let run = dir.path().join("run");
    ok(&train_args(s(&data), s(&run), s(&model), "2"));
    let answers =
        |data: &std::path::Path| eval_predictions(&run, data, &dir.path().join("answers.csv"));
    let (own, text) = answers(&data);
    assert!(!text.contains("baseline outside"), "{text}");
    let (scaled, text) = answers(&quarter);
    assert!(
        text.contains("8 of 8 pairs have a baseline outside the training rig's 1.00 m"),
        "{text}"
    );
    assert_eq!(own.len(), 8);
    for (a, b) in own.iter().zip(&scaled) {
        // The CSV holds six decimals.
        assert!((b - 0.25 * a).abs() <= 2e-6, "{b} for {a} at 1 m");
    }
    let (unscaled, text) = answers(&close);
    assert!(!text.contains("baseline outside"), "{text}");
    assert_eq!(unscaled, own);
}
