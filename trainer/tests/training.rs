//! Library-level training tests on a tiny hand-made dataset: over-fitting, save/load round trip,
//! resume equals an uninterrupted run, loader determinism and errors.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use dataset::prep::{ColourMode, Layout, PrepConfig};
use trainer::Loss;
use trainer::OptimSpec;
use trainer::RunDir;
use trainer::Target;
use trainer::loader::{self, BatchStream, LoaderConfig, Mirror};
use trainer::model::ModelSpec;
use trainer::train::{self, Quiet, RunSetup, SessionOptions};

/// burn's flex RNG is process-global: training tests must not interleave.
static SERIAL: Mutex<()> = Mutex::new(());

#[path = "common/toy_dataset.rs"]
mod toy_dataset;
use toy_dataset::make_dataset;

fn tiny_model() -> ModelSpec {
    serde_json::from_str(
        r#"{"layers":[{"type":"conv","filters":8,"kernel":3},{"type":"pool"},
        {"type":"conv","filters":16,"kernel":3},{"type":"pool"},{"type":"flatten"},
        {"type":"dense","units":32}],"output_activation":"linear"}"#,
    )
    .unwrap()
}

fn setup(data: Vec<PathBuf>, epochs: u64, val_fraction: f64) -> RunSetup {
    RunSetup {
        data,
        model_name: "tiny".into(),
        model: tiny_model(),
        prep: PrepConfig {
            colour: ColourMode::Grey,
            resize: None,
            layout: Layout::SideBySide,
            ..PrepConfig::default()
        },
        target: Target::Distance,
        loss: Loss::Mse,
        optimiser: OptimSpec::Adam { weight_decay: 0.0 },
        lr: 3e-3,
        batch: 4,
        epochs,
        seed: 7,
        val_fraction,
        checkpoint_every: 5,
        val_every: 0,
        until_mape: None,
        init_from: None,
        mirror: false,
        lr_schedule: trainer::LrSchedule::Constant,
    }
}

const LOADER: LoaderConfig = LoaderConfig {
    workers: 2,
    prefetch: 3,
};

/// A temporary folder (kept while the first value lives) with one toy dataset of `pairs` pairs
/// in its `data` folder.
fn toy_data(pairs: u64) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data, pairs, 0);
    (dir, data)
}

fn session(stop: Option<u64>) -> SessionOptions {
    SessionOptions {
        loader: LOADER,
        stop_after_steps: stop,
    }
}

#[test]
fn overfits_and_round_trips() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, data) = toy_data(16);
    let s = setup(vec![data.clone()], 40, 0.0);
    let run_data = train::load_data(&s.data, s.target, s.val_fraction).unwrap();
    let config = train::prepare(s, &run_data).unwrap();
    assert_eq!(config.input_shape, [1, 24, 64]);
    // A linear distance output predicts the normalised log distance.
    assert_eq!(config.normalisation.log, vec![true]);
    let recorded = config.training_data.as_ref().unwrap();
    assert_eq!(recorded.distance_m, [2.0, 5.5]);
    assert_eq!(
        (recorded.images.width_px, recorded.images.height_px),
        ([32, 32], [24, 24])
    );
    assert_eq!(
        recorded.images.intrinsics.as_ref().unwrap().fx_px,
        [30.0, 30.0]
    );
    assert!(recorded.rigs.is_empty(), "the toy labels record no rig");
    let run = RunDir::new(dir.path().join("run"));
    let summary = train::train(&run, &config, &run_data, false, session(None), &mut Quiet).unwrap();
    assert!(summary.finished && summary.steps == 40 * 4);
    let metrics = std::fs::read_to_string(run.metrics()).unwrap();
    let lines: Vec<serde_json::Value> = metrics
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 40);
    let first = lines[0]["train_loss"].as_f64().unwrap();
    let last = lines[39]["train_loss"].as_f64().unwrap();
    assert!(
        last * 10.0 <= first,
        "loss fell only from {first} to {last}"
    );
    for f in trainer::plot_files(&run) {
        assert!(image::open(&f).is_ok(), "{} is not a PNG", f.display());
    }
    // The safetensors header names tensors the PyTorch way, dense weights as [out, in].
    let st = std::fs::read(run.safetensors()).unwrap();
    let n = u64::from_le_bytes(st[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&st[8..8 + n]).unwrap();
    let shape = |k: &str| header[k]["shape"].clone();
    assert_eq!(
        shape("features.0.conv.weight"),
        serde_json::json!([8, 1, 3, 3]),
        "{header}"
    );
    assert_eq!(
        shape("head.1.linear.weight"),
        serde_json::json!([1, 32]),
        "{header}"
    );
    assert_eq!(header["head.1.linear.weight"]["dtype"], "F32");

    // Reloaded weights predict exactly what the trained network predicts on the pairs.
    let trained = trainer::Trained::load(&run.root).unwrap();
    let evaluation = trained
        .evaluate(std::slice::from_ref(&data), LOADER)
        .unwrap();
    let report = &evaluation.report;
    assert_eq!(report.count, 16);
    assert!(evaluation.warnings.is_empty(), "{:?}", evaluation.warnings);
    assert_eq!(evaluation.outside_training_range.as_ref().unwrap().of, 16);
    assert!(
        report.mape_percent < 10.0,
        "over-fitted MAPE {}",
        report.mape_percent
    );
    let again = trainer::Trained::load(&run.root).unwrap();
    let a = trained
        .predict(
            &data.join("images/000003_1.png"),
            &data.join("images/000003_2.png"),
        )
        .unwrap();
    let b = again
        .predict(
            &data.join("images/000003_1.png"),
            &data.join("images/000003_2.png"),
        )
        .unwrap();
    assert_eq!(a, b);
    assert!((a.distance_m - 3.5).abs() < 0.5, "{a:?}");

    // The network's output driven far negative (output layer: zero weights, bias −10⁶) is
    // still a positive distance, flagged as outside the training range.
    let mut driven = trainer::Trained::load(&run.root).unwrap();
    drive_output(&mut driven.net, -1e6);
    let input = vec![0.5f32; 24 * 64];
    let p = driven.predict_input(input.clone()).unwrap();
    assert!(p.distance_m > 0.0 && p.distance_m.is_finite(), "{p:?}");
    assert_eq!(p.warnings.len(), 1, "{p:?}");
    assert_eq!(p.warnings[0].kind, "outside_training_range");
    assert_eq!(p.warnings[0].training, serde_json::json!([2.0, 5.5]));
    // The same output under the affine map of older runs is the negative distance they gave.
    driven.config.normalisation.log.clear();
    let old = driven.predict_input(input).unwrap();
    let n = &driven.config.normalisation;
    assert_eq!(old.distance_m, -1e6f32 as f64 * n.scale[0] + n.offset[0]);
    assert!(old.distance_m < 0.0);
}

/// Make the output layer answer `value` for every input: zero weights, bias `value`.
fn drive_output(net: &mut trainer::model::Net, value: f32) {
    use burn::module::Param;
    use burn::tensor::Tensor;
    let Some(trainer::model::VecLayer::Dense(block)) = net.head.last_mut() else {
        panic!("the network ends in a dense layer");
    };
    let device = trainer::train::infer_device();
    let dims = block.linear.weight.val().dims();
    block.linear.weight = Param::from_tensor(Tensor::<2>::zeros(dims, &device));
    block.linear.bias = Some(Param::from_tensor(Tensor::<1>::full(
        [dims[1]],
        value,
        &device,
    )));
}

#[test]
fn old_configs_load_and_predict_as_before() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, data) = toy_data(8);
    let s = setup(vec![data.clone()], 1, 0.0);
    let run_data = train::load_data(&s.data, s.target, s.val_fraction).unwrap();
    let config = train::prepare(s, &run_data).unwrap();
    let run = RunDir::new(dir.path().join("run"));
    train::train(&run, &config, &run_data, false, session(None), &mut Quiet).unwrap();
    // config.json as runs wrote it before the log parameterisation and the training-data
    // record: no `normalisation.log`, no `training_data`.
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.config()).unwrap()).unwrap();
    assert!(json["training_data"].is_object() && json["normalisation"]["log"].is_array());
    json.as_object_mut().unwrap().remove("training_data");
    json["normalisation"].as_object_mut().unwrap().remove("log");
    std::fs::write(run.config(), json.to_string()).unwrap();
    let old = trainer::Trained::load(&run.root).unwrap();
    assert!(old.config.training_data.is_none() && old.config.normalisation.log.is_empty());
    // Exactly the affine map of the raw output, no warnings, and every rig accepted.
    let input = vec![0.25f32; 24 * 64];
    let raw = old
        .net
        .forward(burn::tensor::Tensor::<4>::from_data(
            burn::tensor::TensorData::new(input.clone(), [1, 1, 24, 64]),
            &trainer::train::infer_device(),
        ))
        .into_data()
        .try_into_vec::<f32>()
        .unwrap();
    let p = old.predict_input(input).unwrap();
    let n = &old.config.normalisation;
    assert_eq!(p.distance_m, raw[0] as f64 * n.scale[0] + n.offset[0]);
    assert!(p.warnings.is_empty());
    assert_eq!(
        old.check_rig(Some("parallel")).unwrap().as_deref(),
        Some("parallel")
    );
    let e = old.evaluate(std::slice::from_ref(&data), LOADER).unwrap();
    assert!(e.outside_training_range.is_none() && e.warnings.is_empty());
}

#[test]
fn resume_equals_uninterrupted() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, data) = toy_data(12);
    let mut s = setup(vec![data.clone()], 3, 0.25);
    // Dropout and SGD momentum exercise the RNG reseeding and the optimiser state.
    s.model
        .layers
        .push(serde_json::from_str(r#"{"type":"dropout","rate":0.3}"#).unwrap());
    s.optimiser = OptimSpec::Sgd {
        momentum: 0.9,
        nesterov: true,
        weight_decay: 0.0,
    };
    let run_data = train::load_data(&s.data, s.target, s.val_fraction).unwrap();
    let config = train::prepare(s, &run_data).unwrap();
    let full = RunDir::new(dir.path().join("full"));
    train::train(&full, &config, &run_data, false, session(None), &mut Quiet).unwrap();
    let parts = RunDir::new(dir.path().join("parts"));
    let first = train::train(
        &parts,
        &config,
        &run_data,
        false,
        session(Some(4)),
        &mut Quiet,
    )
    .unwrap();
    assert!(!first.finished && first.steps == 4);
    assert!(!parts.model().exists());
    let rest = train::train(&parts, &config, &run_data, true, session(None), &mut Quiet).unwrap();
    assert!(rest.finished);
    let a = std::fs::read(full.safetensors()).unwrap();
    let b = std::fs::read(parts.safetensors()).unwrap();
    assert!(a == b, "resumed weights differ from the uninterrupted run");
    // The comparison can fail: another seed gives other weights.
    let mut other_config = config.clone();
    other_config.setup.seed += 1;
    let other = RunDir::new(dir.path().join("other"));
    train::train(
        &other,
        &other_config,
        &run_data,
        false,
        session(None),
        &mut Quiet,
    )
    .unwrap();
    assert!(std::fs::read(other.safetensors()).unwrap() != a);
    let strip = |p: PathBuf| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                v.as_object_mut().unwrap().remove("elapsed_s");
                v.to_string()
            })
            .collect()
    };
    assert_eq!(strip(full.metrics()), strip(parts.metrics()));
}

#[test]
fn loader_split_shuffle_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (d1, d2) = (dir.path().join("a"), dir.path().join("b"));
    make_dataset(&d1, 10, 0);
    make_dataset(&d2, 6, 100);
    let roots = vec![d1.clone(), d2.clone()];
    let data = train::load_data(&roots, Target::XyzWorld, 0.3).unwrap();
    assert_eq!(data.train.len() + data.val.len(), 16);
    assert!(!data.val.is_empty() && data.train.iter().any(|s| s.pair.root == d2));
    // The split depends only on (dataset position, index): same again, and a pair's side does
    // not change when the other dataset is dropped.
    let again = train::load_data(&roots, Target::XyzWorld, 0.3).unwrap();
    let key = |v: &Vec<loader::Sample>| {
        v.iter()
            .map(|s| (s.pair.root.clone(), s.pair.index))
            .collect::<Vec<_>>()
    };
    assert_eq!(key(&data.val), key(&again.val));
    let only_a = train::load_data(&roots[..1], Target::XyzWorld, 0.3).unwrap();
    assert!(key(&only_a.val).iter().all(|k| key(&data.val).contains(k)));
    assert_eq!(
        data.train[0].target,
        vec![
            2.0 + (data.train[0].pair.index % 8) as f64 * 0.5,
            -0.1,
            0.05
        ]
    );

    // Shuffles: same seed and epoch → same order; another epoch → another order.
    let o1 = loader::epoch_order(50, 3, 0, true);
    assert_eq!(o1, loader::epoch_order(50, 3, 0, true));
    assert_ne!(o1, loader::epoch_order(50, 3, 1, true));
    let mut sorted = o1.clone();
    sorted.sort();
    assert_eq!(sorted, (0..50).collect::<Vec<_>>());

    // Batches come out in order with the same content whatever the worker count.
    let prep = PrepConfig {
        resize: None,
        ..PrepConfig::default()
    };
    let order = loader::epoch_order(data.train.len(), 5, 0, true);
    let collect = |workers| {
        BatchStream::new(
            data.train.clone(),
            &prep,
            [1, 24, 64],
            &order,
            3,
            0,
            LoaderConfig {
                workers,
                prefetch: 2,
            },
            Mirror::Off,
        )
        .map(|b| b.unwrap())
        .map(|b| (b.indices, b.inputs))
        .collect::<Vec<_>>()
    };
    let one = collect(1);
    assert_eq!(one, collect(3));
    assert_eq!(
        one.iter().flat_map(|b| b.0.clone()).collect::<Vec<_>>(),
        order
    );
    // Skipping resumes at the right batch.
    let skipped: Vec<_> = BatchStream::new(
        data.train.clone(),
        &prep,
        [1, 24, 64],
        &order,
        3,
        2,
        LOADER,
        Mirror::Off,
    )
    .map(|b| b.unwrap().indices)
    .collect();
    assert_eq!(
        skipped,
        one[2..].iter().map(|b| b.0.clone()).collect::<Vec<_>>()
    );

    // A corrupt image is reported by name.
    let bad = d2.join("images/000102_2.png");
    std::fs::write(&bad, b"garbage").unwrap();
    let all = Arc::new(
        loader::samples(
            dataset::reader::list_pairs_all(&roots).unwrap(),
            Target::Distance,
        )
        .unwrap(),
    );
    let order: Vec<usize> = (0..all.len()).collect();
    let err = BatchStream::new(all, &prep, [1, 24, 64], &order, 4, 0, LOADER, Mirror::Off)
        .find_map(|b| b.err())
        .expect("the corrupt image must fail its batch")
        .to_string();
    assert!(err.contains("000102_2.png"), "{err}");
}

#[test]
fn mirrored_batches_flip_swap_and_read_camera_1s_distance() {
    let (_dir, root) = toy_data(12);
    // Give camera 1 its own distance (the toy labels give both cameras the same one).
    for i in 0..12 {
        let path = root.join(format!("labels/{i:06}.json"));
        let mut l: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        l["cameras"][0]["distance_m"] = (100.0 + i as f64).into();
        std::fs::write(&path, l.to_string()).unwrap();
    }
    let data = train::load_data(std::slice::from_ref(&root), Target::Distance, 0.0).unwrap();
    let mut samples = data.train.as_ref().clone();
    loader::add_mirror_targets(&mut samples, trainer::Target::Distance).unwrap();
    let samples = Arc::new(samples);
    let prep = PrepConfig {
        resize: None,
        ..PrepConfig::default()
    };
    let order: Vec<usize> = (0..samples.len()).collect();
    let batches = |mirror| -> Vec<loader::Batch> {
        BatchStream::new(
            samples.clone(),
            &prep,
            [1, 24, 64],
            &order,
            5,
            0,
            LOADER,
            mirror,
        )
        .map(|b| b.unwrap())
        .collect()
    };
    let plain = batches(Mirror::Off);
    let mirrored = batches(Mirror::Seeded(7));
    let per = 24 * 64;
    // Inference's mirror average: every pair mirrored, its own target kept.
    let all = batches(Mirror::All);
    for (a, m) in all.iter().zip(&mirrored) {
        for (k, &i) in a.indices.iter().enumerate() {
            let s = &samples[i];
            let direct = prep
                .load_pair_mirrored(&s.pair.images[0], &s.pair.images[1])
                .unwrap();
            assert_eq!(&a.inputs[k * per..(k + 1) * per], &direct[..]);
            assert_eq!(a.targets[k], s.target[0]);
            if loader::is_mirrored(7, i) {
                assert_eq!(
                    a.inputs[k * per..(k + 1) * per],
                    m.inputs[k * per..(k + 1) * per]
                );
            }
        }
    }
    let mut flipped = 0;
    for (p, m) in plain.iter().zip(&mirrored) {
        for (k, &i) in p.indices.iter().enumerate() {
            let s = &samples[i];
            let (x, t) = (&m.inputs[k * per..(k + 1) * per], m.targets[k]);
            if loader::is_mirrored(7, i) {
                flipped += 1;
                // Side by side (the default layout): each row is view 1 | view 2, so a
                // mirrored pair is the plain row reversed.
                let plain_x = &p.inputs[k * per..(k + 1) * per];
                for (row, plain_row) in x.chunks(64).zip(plain_x.chunks(64)) {
                    assert!(row.iter().eq(plain_row.iter().rev()));
                }
                assert_eq!(t, 100.0 + s.pair.index as f64);
                let direct = prep
                    .load_pair_mirrored(&s.pair.images[0], &s.pair.images[1])
                    .unwrap();
                assert_eq!(x, &direct[..]);
            } else {
                assert_eq!(x, &p.inputs[k * per..(k + 1) * per]);
                assert_eq!(t, s.target[0]);
            }
        }
    }
    assert!(
        (3..=9).contains(&flipped),
        "about half are mirrored: {flipped} of 12"
    );
    // Another seed mirrors another half.
    let other: Vec<bool> = (0..12).map(|i| loader::is_mirrored(8, i)).collect();
    assert_ne!(
        other,
        (0..12)
            .map(|i| loader::is_mirrored(7, i))
            .collect::<Vec<_>>()
    );
}

#[test]
fn training_with_mirrored_pairs_learns_and_needs_the_distance_or_disparity_target() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, root) = toy_data(16);
    let run_data = train::load_data(std::slice::from_ref(&root), Target::Distance, 0.0).unwrap();
    let mirrored = RunSetup {
        mirror: true,
        ..setup(vec![root.clone()], 30, 0.0)
    };
    let config = train::prepare(mirrored.clone(), &run_data).unwrap();
    let run = RunDir::new(dir.path().join("run"));
    let summary = train::train(&run, &config, &run_data, false, session(None), &mut Quiet).unwrap();
    assert!(summary.finished);
    let loss = toy_dataset::train_losses(&run.metrics());
    // The toy pairs mirror into pairs of the same distance: the loss falls as without mirroring.
    assert!(loss[loss.len() - 1] * 5.0 <= loss[0], "loss {loss:?}");

    let xyz = RunSetup {
        target: Target::XyzWorld,
        ..mirrored
    };
    let xyz_data = train::load_data(std::slice::from_ref(&root), Target::XyzWorld, 0.0).unwrap();
    let err = train::prepare(xyz, &xyz_data)
        .expect_err("mirroring x, y, z is refused")
        .to_string();
    assert!(err.contains("distance or disparity target"), "{err}");
}

#[test]
fn mirror_average_is_the_geometric_mean_and_only_for_equidistant_cameras() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, root) = toy_data(16);
    let train_run = |name: &str, mirror: bool| {
        let run_data =
            train::load_data(std::slice::from_ref(&root), Target::Distance, 0.0).unwrap();
        let setup = RunSetup {
            mirror,
            ..setup(vec![root.clone()], 3, 0.0)
        };
        let config = train::prepare(setup, &run_data).unwrap();
        let run = RunDir::new(dir.path().join(name));
        train::train(&run, &config, &run_data, false, session(None), &mut Quiet).unwrap();
        trainer::Trained::load(&run.root).unwrap()
    };
    // The toy labels give both cameras the same distance: trained with mirrored pairs, the run
    // averages; trained without, it does not.
    let averaged = train_run("mirrored", true);
    assert!(averaged.mirror_average());
    assert!(!train_run("plain", false).mirror_average());

    let prep = averaged.config.setup.prep.clone();
    let pair = dataset::reader::list_pairs_all(std::slice::from_ref(&root)).unwrap();
    let [first, second] = &pair[3].images;
    let alone = |x: Vec<f32>| averaged.predict_input(x).unwrap().distance_m;
    let (plain, mirrored) = (
        alone(prep.load_pair(first, second).unwrap()),
        alone(prep.load_pair_mirrored(first, second).unwrap()),
    );
    assert_ne!(
        plain, mirrored,
        "a pair and its mirror image get different answers"
    );
    let p = averaged.predict(first, second).unwrap();
    assert!(p.mirror_average);
    assert!(
        (p.distance_m - (plain * mirrored).sqrt()).abs() < 1e-9,
        "{p:?}"
    );

    // `eval` averages the same way; without the average it reports the pair's own answers.
    let with = averaged
        .evaluate(std::slice::from_ref(&root), LOADER)
        .unwrap();
    assert!(with.mirror_average && with.notes().contains("mirror image"));
    let averaged_copy = trainer::Trained::load(&dir.path().join("mirrored")).unwrap();
    let alone_eval = averaged_copy
        .without_mirror_average()
        .evaluate(std::slice::from_ref(&root), LOADER)
        .unwrap();
    assert!(!alone_eval.mirror_average);
    assert_ne!(with.report, alone_eval.report);

    // Camera 1 farther than camera 2 in the training labels: the mirror image's distance is
    // another one, so no average.
    for i in 0..16 {
        let path = root.join(format!("labels/{i:06}.json"));
        let mut l: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let d = l["cameras"][1]["distance_m"].as_f64().unwrap();
        l["cameras"][0]["distance_m"] = (d + 0.01).into();
        std::fs::write(&path, l.to_string()).unwrap();
    }
    let unequal = train_run("unequal", true);
    assert!(!unequal.mirror_average());
    assert!(!unequal.predict(first, second).unwrap().mirror_average);
}
