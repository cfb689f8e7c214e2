//! The stereo layers (issue 13): the horizontal correlation against a naive loop reference and
//! finite differences, the siamese tower's weight sharing, the JSON config's checks, and the
//! `stereo` preset learning a tiny synthetic disparity problem.

use std::sync::Mutex;

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use dataset::prep::{ColourMode, Layout, PrepConfig, Resize};
use trainer::Loss;
use trainer::OptimSpec;
use trainer::RunDir;
use trainer::Target;
use trainer::compare::{max_abs, max_abs_difference};
use trainer::loader::LoaderConfig;
use trainer::model::{LayerSpec, ModelSpec};
use trainer::stereo::{
    batch_to_views, correlation, correlation_composed, expected_shift, expected_shift_composed,
    views_to_batch,
};
use trainer::train::{self, Quiet, RunSetup, SessionOptions};

/// burn's flex RNG is process-global (weight initialisation draws from it too): every test that
/// builds a network or draws random tensors holds this lock, so each run is deterministic.
static SERIAL: Mutex<()> = Mutex::new(());

#[path = "common/toy_dataset.rs"]
mod toy_dataset;

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap()
}

/// The definition, written as directly as possible: for shift d, view 1 at x + ⌈d/2⌉ times
/// view 2 at x − ⌊d/2⌋, summed over channels, divided by the channel count.
fn naive(x: &[f32], [n, c2, h, w]: [usize; 4], min: i64, max: i64) -> Vec<f32> {
    let c = c2 / 2;
    let at = |b: usize, ch: usize, y: usize, col: i64| -> f32 {
        if col < 0 || col >= w as i64 {
            0.0
        } else {
            x[((b * c2 + ch) * h + y) * w + col as usize]
        }
    };
    let mut out = Vec::new();
    for b in 0..n {
        for d in min..=max {
            let lo = (d as f64 / 2.0).ceil() as i64;
            let hi = (d as f64 / 2.0).floor() as i64;
            for y in 0..h {
                for col in 0..w as i64 {
                    let mut sum = 0.0f64;
                    for ch in 0..c {
                        sum += at(b, ch, y, col + lo) as f64 * at(b, c + ch, y, col - hi) as f64;
                    }
                    out.push((sum / c as f64) as f32);
                }
            }
        }
    }
    out
}

#[test]
fn correlation_matches_the_naive_loops() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (dims, min, max) in [
        ([2, 6, 3, 9], -4, 5),
        ([3, 2, 2, 7], 0, 6),
        ([1, 8, 4, 5], -4, 4),
    ] {
        for device in [Device::flex(), Device::flex().autodiff()] {
            device.seed(11);
            let x = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device);
            let reference = naive(&values(x.clone()), dims, min, max);
            let shifts = (max - min + 1) as usize;
            let ours = correlation(x.clone(), min, max);
            assert_eq!(ours.dims(), [dims[0], shifts, dims[2], dims[3]]);
            let e = max_abs_difference(&values(ours), &reference);
            assert!(e < 1e-5, "{dims:?} {min}..{max}: loops differ by {e}");
            let e = max_abs_difference(&values(correlation_composed(x, min, max)), &reference);
            assert!(
                e < 1e-5,
                "{dims:?} {min}..{max}: composed ops differ by {e}"
            );
        }
    }
}

#[test]
fn correlation_peaks_at_the_true_disparity_in_the_middle_column() {
    // One channel per view, a bright column at u1 in view 1 and u2 in view 2: the correlation is
    // largest at d = u1 − u2, in the cyclopean column ⌊(u1 + u2)/2⌋, for even, odd and
    // negative disparities.
    let (w, h) = (20usize, 3usize);
    for (u1, u2) in [(13, 5), (13, 6), (4, 12), (4, 11), (10, 10)] {
        let mut x = vec![0.1f32; 2 * h * w];
        for y in 0..h {
            x[y * w + u1] = 1.0;
            x[h * w + y * w + u2] = 1.0;
        }
        let t = Tensor::<4>::from_data(TensorData::new(x, [1, 2, h, w]), &Device::flex());
        let out = values(correlation(t, -10, 10));
        let (mut best, mut arg) = (f32::MIN, (0i64, 0usize));
        for (k, d) in (-10i64..=10).enumerate() {
            for col in 0..w {
                let v = out[(k * h + 1) * w + col];
                if v > best {
                    (best, arg) = (v, (d, col));
                }
            }
        }
        let want = (u1 as i64 - u2 as i64, (u1 + u2) / 2);
        assert_eq!(arg, want, "bars at {u1} / {u2}: peak {best}");
        assert!((best - 1.0).abs() < 1e-6);
    }
}

#[test]
fn correlation_gradient_matches_finite_differences() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex().autodiff();
    device.seed(5);
    let dims = [2, 4, 2, 6];
    let (min, max) = (-3, 4);
    let x = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device);
    let r = Tensor::<4>::random(
        [2, (max - min + 1) as usize, 2, 6],
        Distribution::Normal(0.0, 1.0),
        &device,
    );
    let grad = |composed: bool| {
        let xg = x.clone().require_grad();
        let y = if composed {
            correlation_composed(xg.clone(), min, max)
        } else {
            correlation(xg.clone(), min, max)
        };
        let grads = (y * r.clone()).sum().backward();
        values(xg.grad(&grads).unwrap())
    };
    let analytic = grad(false);
    assert!(max_abs_difference(&analytic, &grad(true)) < 1e-5);
    // The loss Σ r · corr(x) is quadratic in x, so a central difference is exact up to rounding;
    // it is computed in f64 from the naive reference.
    let xs = values(x.clone());
    let rs = values(r);
    let loss = |v: &[f32]| -> f64 {
        naive(v, dims, min, max)
            .iter()
            .zip(&rs)
            .map(|(a, b)| *a as f64 * *b as f64)
            .sum()
    };
    let eps = 0.05f32;
    let numeric: Vec<f32> = (0..xs.len())
        .map(|i| {
            let (mut up, mut down) = (xs.clone(), xs.clone());
            up[i] += eps;
            down[i] -= eps;
            ((loss(&up) - loss(&down)) / (2.0 * eps as f64)) as f32
        })
        .collect();
    let worst = max_abs_difference(&numeric, &analytic);
    let scale = max_abs(&analytic);
    assert!(scale > 0.1, "gradient unexpectedly small: {scale}");
    assert!(
        worst < 1e-3 * scale,
        "finite differences differ by {worst} (scale {scale})"
    );
}

/// The expected shift: a peak at one channel reads as that channel's position in 0..1; a peak
/// shared by two neighbours reads between them (sub-pixel); the shift channels pass unchanged;
/// the sharpness receives a gradient; the layer is refused unless a correlation comes first.
#[test]
fn expected_shift_reads_the_peak_position_with_sub_pixel_precision() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex().autodiff();
    let shifts = 9;
    // Pixel 0 peaks at channel 6; pixel 1 has equal peaks at channels 2 and 3.
    let mut x = vec![0.0f32; shifts * 2];
    x[6 * 2] = 1.0;
    x[2 * 2 + 1] = 1.0;
    x[3 * 2 + 1] = 1.0;
    let input = Tensor::<4>::from_data(TensorData::new(x.clone(), [1, shifts, 1, 2]), &device);
    let sharpness = Tensor::<1>::from_floats([50.0], &device).require_grad();
    let y = expected_shift(input, sharpness.clone());
    assert_eq!(y.dims(), [1, shifts + 1, 1, 2]);
    let out = values(y.clone());
    assert_eq!(
        &out[..shifts * 2],
        &x[..],
        "the shift channels pass unchanged"
    );
    let step = 1.0 / (shifts - 1) as f32;
    assert!(
        (out[shifts * 2] - 6.0 * step).abs() < 1e-4,
        "{}",
        out[shifts * 2]
    );
    assert!(
        (out[shifts * 2 + 1] - 2.5 * step).abs() < 1e-4,
        "{}",
        out[shifts * 2 + 1]
    );
    let grads = y.narrow(1, shifts, 1).sum().backward();
    let g = values(sharpness.grad(&grads).unwrap());
    assert!(g[0].is_finite());

    let misplaced: ModelSpec = serde_json::from_str(
        r#"{"layers":[{"type":"conv","filters":4,"kernel":3},{"type":"expected_shift"}]}"#,
    )
    .unwrap();
    let err = misplaced.check([2, 6, 8]).unwrap_err().to_string();
    assert!(
        err.contains("layer 2") && err.contains("correlation"),
        "{err}"
    );
}

#[test]
fn siamese_tower_shares_its_weights_between_the_views() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex();
    device.seed(3);
    let x = Tensor::<4>::random([3, 4, 5, 6], Distribution::Normal(0.0, 1.0), &device);
    // The view moves are exact inverses.
    let both = views_to_batch(x.clone());
    assert_eq!(both.dims(), [6, 2, 5, 6]);
    assert_eq!(values(batch_to_views(both)), values(x.clone()));

    let spec: ModelSpec = serde_json::from_str(
        r#"{"layers":[{"type":"siamese","layers":[{"type":"conv","filters":3,"kernel":3},
        {"type":"pool"}]}]}"#,
    )
    .unwrap();
    // One tower (2→3 convolution, 2·9·3 + 3 = 57) for both views, not two.
    let net = spec.build([4, 6, 8], 1, &device).unwrap();
    assert_eq!(net.num_params(), 57 + (6 * 3 * 4 + 1));
    // Swapping the views swaps the two halves of the tower's output.
    let x = Tensor::<4>::random([2, 4, 6, 8], Distribution::Normal(0.0, 1.0), &device);
    let swapped = Tensor::cat(
        vec![x.clone().narrow(1, 2, 2), x.clone().narrow(1, 0, 2)],
        1,
    );
    let a = values(net.feature_maps(x));
    let b = values(net.feature_maps(swapped));
    // [2, 6, 3, 4]: per sample view 1's 3 channels then view 2's.
    let block = 3 * 3 * 4;
    for s in 0..2 {
        let (a1, a2) = a[s * 2 * block..(s + 1) * 2 * block].split_at(block);
        let (b1, b2) = b[s * 2 * block..(s + 1) * 2 * block].split_at(block);
        assert!(max_abs_difference(a1, b2) < 1e-6 && max_abs_difference(a2, b1) < 1e-6);
        assert!(
            max_abs_difference(a1, a2) > 1e-3,
            "the two views gave the same features"
        );
    }
}

#[test]
fn json_stereo_layers_are_checked() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let parse = |s: &str| serde_json::from_str::<ModelSpec>(s).unwrap();
    let spec = parse(
        r#"{"layers":[{"type":"siamese","layers":[{"type":"conv","filters":4,"kernel":3}]},
        {"type":"correlation","max_shift":5,"min_shift":-2},{"type":"conv","filters":2,"kernel":1},
        {"type":"flatten"}]}"#,
    );
    assert_eq!(
        spec.layers[1],
        LayerSpec::Correlation {
            max_shift: 5,
            min_shift: Some(-2)
        }
    );
    let device = Device::flex();
    let net = spec.build([2, 4, 8], 1, &device).unwrap();
    // tower 1→4 3×3: 40; correlation: 8 shifts, no weights; conv 8→2 1×1: 18; dense 2·4·8 → 1: 65.
    assert_eq!(net.num_params(), 40 + 18 + 65);
    let y = net.forward(Tensor::zeros([3, 2, 4, 8], &device));
    assert_eq!(y.dims(), [3, 1]);

    let err = |s: &str, input: [usize; 3]| parse(s).check(input).unwrap_err().to_string();
    let e = err(
        r#"{"layers":[{"type":"siamese","layers":[{"type":"conv","filters":4}]}]}"#,
        [3, 8, 8],
    );
    assert!(e.contains("layer 1") && e.contains("channels"), "{e}");
    let e = err(
        r#"{"layers":[{"type":"siamese","layers":[{"type":"dense","units":4}]}]}"#,
        [2, 8, 8],
    );
    assert!(e.contains("siamese layer 1"), "{e}");
    let e = err(
        r#"{"layers":[{"type":"siamese","layers":[{"type":"pool","size":16}]}]}"#,
        [2, 8, 8],
    );
    assert!(
        e.contains("layer 1 (siamese)") && e.contains("pool 16"),
        "{e}"
    );
    let e = err(
        r#"{"layers":[{"type":"conv","filters":2},{"type":"correlation","max_shift":8}]}"#,
        [2, 8, 8],
    );
    assert!(e.contains("layer 2") && e.contains("8 columns"), "{e}");
    let e = err(
        r#"{"layers":[{"type":"correlation","max_shift":2,"min_shift":3}]}"#,
        [2, 8, 8],
    );
    assert!(e.contains("min_shift 3"), "{e}");
}

#[test]
fn stereo_preset_has_the_documented_shape() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex();
    let net = ModelSpec::preset("stereo")
        .unwrap()
        .build([2, 96, 128], 1, &device)
        .unwrap();
    let y = net.forward(Tensor::zeros([2, 2, 96, 128], &device));
    assert_eq!(y.dims(), [2, 1]);
    // Tower: 1→16 3×3 (160 + BN 4·16: scale, shift, running mean and variance), 16→32 3×3
    // (4 640 + 128), 32→32 3×3 twice (9 248 + 128 each) on the middle 28 rows; correlation
    // −16..63: 80 channels, and the expected shift (its sharpness: 1) makes 81; the middle
    // 24×32; head 81→64 1×1 (5 248 + 256), 64→96 3×3 (55 392 + 384), 96→96 3×3 twice
    // (83 040 + 384 each); pooled four times to 1×2: flatten 96·1·2 = 192 → 128 (24 704),
    // output 129; no dropout.
    let tower = 160 + 64 + 4_640 + 128 + 2 * (9_248 + 128);
    let head = 1 + 5_248 + 256 + 55_392 + 384 + 2 * (83_040 + 384) + 24_704 + 129;
    assert_eq!(net.num_params(), tower + head);
    // filters.png shows the tower's first convolution: 16 filters on one view.
    assert_eq!(net.first_conv_weights().unwrap().1, [16, 1, 3, 3]);
    // The stacked-channels input is required: one grey channel cannot be split into two views.
    assert!(
        ModelSpec::preset("stereo")
            .unwrap()
            .check([1, 96, 256])
            .is_err()
    );
}

#[test]
fn stereo_preset_learns_a_tiny_disparity_problem() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    toy_dataset::make_dataset(&data, 16, 0);
    let setup = RunSetup {
        data: vec![data.clone()],
        model_name: "stereo".into(),
        model: ModelSpec::preset("stereo").unwrap(),
        prep: PrepConfig {
            colour: ColourMode::Grey,
            resize: Some(Resize::Size {
                width: 128,
                height: 96,
            }),
            layout: Layout::Channels,
            ..PrepConfig::default()
        },
        target: Target::Distance,
        loss: Loss::Mse,
        optimiser: OptimSpec::Adam { weight_decay: 0.0 },
        lr: 3e-3,
        batch: 4,
        epochs: 15,
        seed: 7,
        val_fraction: 0.0,
        checkpoint_every: 1000,
        val_every: 0,
        until_mape: None,
        init_from: None,
        mirror: false,
        lr_schedule: trainer::LrSchedule::Constant,
    };
    let run_data = train::load_data(&setup.data, setup.target, setup.val_fraction).unwrap();
    let config = train::prepare(setup, &run_data).unwrap();
    assert_eq!(config.input_shape, [2, 96, 128]);
    let run = RunDir::new(dir.path().join("run"));
    let options = SessionOptions {
        loader: LoaderConfig {
            workers: 2,
            prefetch: 3,
        },
        stop_after_steps: None,
    };
    let summary = train::train(&run, &config, &run_data, false, options, &mut Quiet).unwrap();
    assert!(summary.finished);
    let losses = toy_dataset::train_losses(&run.metrics());
    assert_eq!(losses.len(), 15);
    let (first, last) = (losses[0], losses[14]);
    assert!(
        last * 4.0 <= first,
        "loss fell only from {first} to {last}: {losses:?}"
    );
    let trained = trainer::Trained::load(&run.root).unwrap();
    let report = trained
        .evaluate(
            &[data],
            LoaderConfig {
                workers: 2,
                prefetch: 3,
            },
        )
        .unwrap()
        .report;
    assert_eq!(report.count, 16);
    // Predicting the best constant scores ~29 % on these distances (2–5.5 m).
    assert!(report.mape_percent < 25.0, "MAPE {}", report.mape_percent);
}

#[test]
fn centre_crop_keeps_the_middle_of_the_map() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex();
    let parse = |s: &str| serde_json::from_str::<ModelSpec>(s).unwrap();
    let spec = parse(r#"{"layers":[{"type":"centre_crop","height":2,"width":3}]}"#);
    let net = spec.build([1, 5, 8], 1, &device).unwrap();
    // Each value is its own index, so the kept values name the kept region: rows 1–2 (three
    // rows cut, the odd one from the bottom) and columns 2–4 (five cut, three of them right).
    let x = Tensor::<1, burn::tensor::Int>::arange(0..40, &device)
        .float()
        .reshape([1, 1, 5, 8]);
    let got = values(net.feature_maps(x));
    assert_eq!(got, vec![10.0, 11.0, 12.0, 18.0, 19.0, 20.0]);
    // The dense output layer reads the cropped map: 2·3 inputs + bias.
    assert_eq!(net.num_params(), 7);

    for (h, w) in [(6, 3), (2, 9), (0, 3)] {
        let json = format!(r#"{{"layers":[{{"type":"centre_crop","height":{h},"width":{w}}}]}}"#);
        let e = parse(&json).check([1, 5, 8]).unwrap_err().to_string();
        assert!(e.contains("layer 1") && e.contains("5×8 map"), "{e}");
    }
}

#[test]
fn expected_shift_inference_loop_matches_the_tensor_ops() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex(); // no autodiff: the inference loop
    for (shape, k, scale) in [([3, 7, 5, 9], 10.0f32, 1.0f32), ([2, 80, 4, 6], 0.7, 1.0)] {
        let x = Tensor::<4>::random(
            shape,
            Distribution::Uniform(-scale as f64, scale as f64),
            &device,
        );
        let sharpness = Tensor::<1>::from_floats([k], &device);
        let fast = values(expected_shift(x.clone(), sharpness.clone()));
        let reference = values(expected_shift_composed(x, sharpness));
        assert_eq!(fast.len(), reference.len());
        for (i, (a, b)) in fast.iter().zip(&reference).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                "{shape:?} at {i}: {a} vs {b}"
            );
        }
    }
    // Large k·x would overflow a naive exponential; the loop subtracts the per-pixel maximum.
    let x = Tensor::<4>::from_floats([[[[30.0]], [[31.0]], [[29.0]]]], &device);
    let got = values(expected_shift(x, Tensor::<1>::from_floats([10.0], &device)));
    let w = [(-10.0f32).exp(), 1.0, (-20.0f32).exp()];
    let want = (w[1] * 0.5 + w[2]) / (w[0] + w[1] + w[2]);
    assert_eq!(&got[..3], &[30.0, 31.0, 29.0]);
    assert!((got[3] - want).abs() < 1e-6, "{} vs {want}", got[3]);
}

/// The training path's loops against burn's tensor ops under autodiff: the output, the input's
/// gradient and the sharpness's gradient, for a weighted loss over every output channel.
#[test]
fn expected_shift_loops_match_the_tensor_ops_with_gradients() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let device = Device::flex().autodiff();
    device.seed(9);
    for (shape, k) in [([3, 7, 5, 9], 6.0f32), ([2, 80, 3, 4], 0.7)] {
        let x = Tensor::<4>::random(shape, Distribution::Uniform(-1.0, 1.0), &device);
        let [b, s, h, w] = shape;
        let r = Tensor::<4>::random([b, s + 1, h, w], Distribution::Normal(0.0, 1.0), &device);
        let run = |composed: bool| {
            let xg = x.clone().require_grad();
            let kg = Tensor::<1>::from_floats([k], &device).require_grad();
            let y = if composed {
                expected_shift_composed(xg.clone(), kg.clone())
            } else {
                expected_shift(xg.clone(), kg.clone())
            };
            let out = values(y.clone());
            let grads = (y * r.clone()).sum().backward();
            (
                out,
                values(xg.grad(&grads).unwrap()),
                values(kg.grad(&grads).unwrap()),
            )
        };
        let (fast, reference) = (run(false), run(true));
        assert!(
            max_abs_difference(&fast.0, &reference.0) < 1e-5,
            "{shape:?}: output"
        );
        assert!(
            max_abs_difference(&fast.1, &reference.1) < 1e-4,
            "{shape:?}: input gradient"
        );
        let (a, b) = (fast.2[0], reference.2[0]);
        assert!(
            b.abs() > 1e-3,
            "{shape:?}: sharpness gradient unexpectedly small: {b}"
        );
        assert!(
            (a - b).abs() < 1e-3 * b.abs().max(1.0),
            "{shape:?}: sharpness {a} vs {b}"
        );
    }
}
