//! End-to-end test of `parallax eval --by KEY`: a hand-made dataset whose labels carry a
//! `sweep_value` (as a lighting sweep writes it) and two target names; the grouped numbers must
//! equal statistics computed here from `predict` on every pair, the plot must be a PNG, and a
//! label without the key must be named in the error. `eval --predictions` must write the same
//! per-pair answers as CSV.

mod common;
use common::{parallax, parallax_ok as ok, path_str as s, predicted_distance};

use std::collections::BTreeMap;
use std::path::Path;

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;

const SWEEP: [f64; 3] = [10.0, 45.0, 80.0];

/// Add `sweep_value` (10, 45, 80 by pair index mod 3) and a target name (box / vase by index
/// mod 2) to every label.
fn add_keys(data: &Path, n: u64) {
    for i in 0..n {
        let path = data.join(format!("labels/{i:06}.json"));
        let mut label: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        label["sweep_value"] = serde_json::json!(SWEEP[(i % 3) as usize]);
        label["target"]["name"] = serde_json::json!(if i % 2 == 0 { "box" } else { "vase" });
        std::fs::write(&path, label.to_string()).unwrap();
    }
}

#[derive(Default)]
struct Hand {
    abs: Vec<f64>,
    rel: Vec<f64>,
}

/// One function on purpose: every check compares the same trained run's per-pair answers with `eval
/// --by`; training it once is most of the time.
#[test]
fn eval_by_matches_per_pair_predictions() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let n = 12u64;
    let distances = toy_dataset::make_dataset(&data, n, 0);
    add_keys(&data, n);
    let model = dir.path().join("model.json");
    std::fs::write(
        &model,
        r#"{"layers":[{"type":"conv","filters":4,"kernel":3},{"type":"pool"},
            {"type":"dense","units":16}]}"#,
    )
    .unwrap();
    let run = dir.path().join("run");
    ok(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&run),
        "--model",
        s(&model),
        "--epochs",
        "3",
        "--batch",
        "4",
        "--no-resize",
        "--colour",
        "grey",
        "--val-fraction",
        "0",
        "--quiet",
    ]);

    // Per-pair predictions, grouped by hand.
    let predicted: Vec<f64> = (0..distances.len())
        .map(|i| predicted_distance(&run, &data, i))
        .collect();
    let mut by_sweep: BTreeMap<u64, Hand> = BTreeMap::new();
    let mut by_name: BTreeMap<&str, Hand> = BTreeMap::new();
    for (i, d) in distances.iter().enumerate() {
        let e = (predicted[i] - d).abs();
        for h in [
            by_sweep.entry(SWEEP[i % 3] as u64).or_default(),
            by_name
                .entry(if i % 2 == 0 { "box" } else { "vase" })
                .or_default(),
        ] {
            h.abs.push(e);
            h.rel.push(e / d);
        }
    }
    let close = |a: &serde_json::Value, b: f64| (a.as_f64().unwrap() - b).abs() < 1e-5;
    let check = |g: &serde_json::Value, h: &Hand| {
        let n = h.abs.len() as f64;
        assert_eq!(g["count"].as_u64().unwrap() as usize, h.abs.len(), "{g}");
        assert!(close(&g["mae_m"], h.abs.iter().sum::<f64>() / n), "{g}");
        assert!(
            close(&g["mape_percent"], 100.0 * h.rel.iter().sum::<f64>() / n),
            "{g}"
        );
        assert!(
            close(
                &g["rmse_m"],
                (h.abs.iter().map(|e| e * e).sum::<f64>() / n).sqrt()
            ),
            "{g}"
        );
        assert!(close(
            &g["distance"]["max"],
            h.abs.iter().cloned().fold(0.0, f64::max)
        ));
        assert!(close(
            &g["distance"]["min"],
            h.abs.iter().cloned().fold(f64::INFINITY, f64::min)
        ));
    };

    // Numeric key: groups sorted by value, default plot in the run folder.
    let report: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--by",
        "sweep_value",
        "--json",
    ]))
    .unwrap();
    assert_eq!(report["by"], "sweep_value");
    assert_eq!(report["numeric"], true);
    let groups = report["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 3);
    for (g, (value, hand)) in groups.iter().zip(&by_sweep) {
        assert_eq!(g["value"].as_f64().unwrap(), *value as f64);
        check(g, hand);
    }
    let csv = dir.path().join("answers/pairs.csv");
    let plain: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--json",
        "--predictions",
        s(&csv),
    ]))
    .unwrap();
    check_predictions_csv(&csv, &distances, &predicted, &plain);
    for k in ["count", "mape_percent", "mae_m", "rmse_m"] {
        assert!(
            close(&report["overall"][k], plain[k].as_f64().unwrap()),
            "{k}"
        );
    }
    let plot = run.join("eval_by_sweep_value.png");
    assert_eq!(report["plot"], s(&plot));
    let img = image::open(&plot).unwrap();
    assert_eq!((img.width(), img.height()), (800, 700));

    // Text key, table output, plot where asked.
    let custom = dir.path().join("by-name.png");
    let table = ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--by",
        "target.name",
        "--plot",
        s(&custom),
    ]);
    assert!(
        table.contains("target.name") && table.contains("box") && table.contains("vase"),
        "{table}"
    );
    assert!(
        table.contains(&format!("plot: {}", custom.display())),
        "{table}"
    );
    assert!(image::open(&custom).is_ok());
    let report: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--by",
        "target.name",
        "--plot",
        s(&custom),
        "--json",
    ]))
    .unwrap();
    assert_eq!(report["numeric"], false);
    for (g, (name, hand)) in report["groups"].as_array().unwrap().iter().zip(&by_name) {
        assert_eq!(g["value"], *name);
        check(g, hand);
    }

    // A label without the key is named.
    let label = data.join("labels/000007.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&label).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("sweep_value");
    std::fs::write(&label, v.to_string()).unwrap();
    let out = parallax(&[
        "eval",
        "--run",
        s(&run),
        "--data",
        s(&data),
        "--by",
        "sweep_value",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("000007.json") && err.contains("sweep_value") && !err.contains("panicked"),
        "{err}"
    );
}

/// The `--predictions` CSV: a header, one row per pair in dataset order whose true distance is
/// the label's, whose answer is `predict`'s for that pair, whose errors follow from the two, and
/// whose mean relative error is the report's MAPE.
fn check_predictions_csv(
    csv: &Path,
    distances: &[f64],
    predicted: &[f64],
    report: &serde_json::Value,
) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "label,target,verdict,true_m,predicted_m,error_m,error_percent,interval_low_m,\
             interval_high_m"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), distances.len());
    let mut relative = 0.0;
    for (i, ((row, d), want)) in rows.iter().zip(distances).zip(predicted).enumerate() {
        assert!(row[0].ends_with(&format!("labels/{i:06}.json")), "{row:?}");
        assert!(
            ["ok", "uncertain", "no_answer"].contains(&row[2]),
            "{row:?}"
        );
        let [t, p, e, pct] = [3, 4, 5, 6].map(|k| row[k].parse::<f64>().unwrap());
        assert!((t - d).abs() < 1e-5, "{row:?}");
        assert!((p - want).abs() < 1e-5, "{row:?}");
        assert!((e - (p - t)).abs() < 2e-6, "{row:?}");
        assert!((pct - 100.0 * (p - t) / t).abs() < 1e-3, "{row:?}");
        relative += (p - t).abs() / t;
    }
    let mape = 100.0 * relative / distances.len() as f64;
    assert!(
        (mape - report["mape_percent"].as_f64().unwrap()).abs() < 1e-3,
        "{mape} vs {report}"
    );
}
