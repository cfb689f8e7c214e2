//! Stereo layers for networks that see the two views separately: moving the views between the
//! channel and batch axes (so one shared-weight *siamese* tower processes both), and a horizontal
//! **correlation** (cost volume) of the two views' feature maps.
//!
//! The correlation compares view 1 and view 2 at symmetric horizontal shifts about a common
//! (cyclopean) column: for a shift (disparity) `d`, with `a = ⌈d/2⌉` and `b = ⌊d/2⌋`,
//!
//! `out[n, d − min, y, x] = (1/C) Σ_c L[n, c, y, x + a] · R[n, c, y, x − b]`
//!
//! where `L` is view 1's `C` feature channels, `R` view 2's, and a term is zero when its column
//! is outside the map. A point seen at column `u₁` in view 1 and `u₂` in view 2 answers at
//! `d = u₁ − u₂` near the column `(u₁ + u₂)/2`. With the parallel rig (view 1 the left camera)
//! everything in front of the rig has `d = f·B/z > 0`, and the rig aims from its centre at the
//! target, so the target's answer sits at the middle column of the map.
//!
//! Why its own op: built from burn tensor ops (a slice of each view, a product and a channel sum
//! per shift) the autodiff graph keeps two `C × H × W` copies per shift — for the `stereo`
//! preset's 80 shifts over a 32-channel 48×64 map at batch 20 that is ~1.3 GB per step (counted). This op keeps only its input and
//! does both passes in plain loops (the `kernel` module); the composed version, [`correlation_composed`],
//! is kept as the fallback off the flex device and as a second reference in the tests.

mod expected;
mod kernel;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::tensor::{DType, Tensor, TensorData};

use kernel::CorrShape;

/// `[B, 2C, H, W]` (view 1's channels first, as the `channels` layout stacks them) to
/// `[2B, C, H, W]` (all view-1 samples, then all view-2 samples): one tower call sees both
/// views with the same weights, and batch norm normalises over both.
pub fn views_to_batch(x: Tensor<4>) -> Tensor<4> {
    let [_, c2, _, _] = x.dims();
    let c = c2 / 2;
    Tensor::cat(vec![x.clone().narrow(1, 0, c), x.narrow(1, c, c)], 0)
}

/// The inverse of [`views_to_batch`]: `[2B, C, H, W]` to `[B, 2C, H, W]`.
pub fn batch_to_views(x: Tensor<4>) -> Tensor<4> {
    let [b2, _, _, _] = x.dims();
    let b = b2 / 2;
    Tensor::cat(vec![x.clone().narrow(0, 0, b), x.narrow(0, b, b)], 1)
}

/// Backend operation: the horizontal correlation of the module documentation.
#[backend_extension(Flex, Autodiff)]
pub trait HorizontalCorrelation: Backend {
    /// `x: B×2C×H×W` → `B×(max − min + 1)×H×W`.
    fn correlation_loops(x: FloatTensor<Self>, min_shift: i64, max_shift: i64)
    -> FloatTensor<Self>;
}

/// `x` (`[B, S, H, W]`, a correlation's shift channels) with one channel appended: at each
/// pixel `Σ_s softmax(k·x)_s · s/(S − 1)`, the expected position of the best-matching shift
/// between 0 (the first channel) and 1 (the last), `k` the scalar `sharpness`. Sub-pixel
/// where the peak spreads over neighbouring shifts.
pub fn expected_shift(x: Tensor<4>, sharpness: Tensor<1>) -> Tensor<4> {
    let flex = matches!(x.device().inner().as_dispatch(), DispatchDevice::Flex(_));
    if !flex || x.dtype() != DType::F32 || sharpness.dtype() != DType::F32 {
        return expected_shift_composed(x, sharpness);
    }
    Tensor::from_dispatch(<Dispatch as ExpectedShiftLoops>::expected_shift_loops(
        x.into_dispatch(),
        sharpness.into_dispatch(),
    ))
}

/// Backend operation: [`expected_shift`] as one loop per sample, forward and backward
/// (`stereo/expected.rs`).
#[backend_extension(Flex, Autodiff)]
pub trait ExpectedShiftLoops: Backend {
    /// `x: B×S×H×W`, `sharpness: 1` → `B×(S + 1)×H×W`.
    fn expected_shift_loops(
        x: FloatTensor<Self>,
        sharpness: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// [`expected_shift`] from burn tensor ops: the path off the flex device, and the reference
/// the loops are tested against (values and gradients).
pub fn expected_shift_composed(x: Tensor<4>, sharpness: Tensor<1>) -> Tensor<4> {
    let [_, s, _, _] = x.dims();
    let device = x.device();
    let weights = burn::tensor::activation::softmax(x.clone() * sharpness.reshape([1, 1, 1, 1]), 1);
    let positions = Tensor::<1, burn::tensor::Int>::arange(0..s as i64, &device)
        .float()
        .div_scalar(s.saturating_sub(1).max(1) as f32)
        .reshape([1, s, 1, 1]);
    let expected = (weights * positions).sum_dim(1);
    Tensor::cat(vec![x, expected], 1)
}

/// The correlation of the two halves of `x`'s channels (`[B, 2C, H, W]`, view 1 first) at shifts
/// `min_shift..=max_shift`: `[B, max − min + 1, H, W]`. The caller checks `min ≤ max` and an even,
/// non-zero channel count.
pub fn correlation(x: Tensor<4>, min_shift: i64, max_shift: i64) -> Tensor<4> {
    let flex = matches!(x.device().inner().as_dispatch(), DispatchDevice::Flex(_));
    if !flex || x.dtype() != DType::F32 {
        return correlation_composed(x, min_shift, max_shift);
    }
    Tensor::from_dispatch(<Dispatch as HorizontalCorrelation>::correlation_loops(
        x.into_dispatch(),
        min_shift,
        max_shift,
    ))
}

/// The same correlation built from burn tensor ops (zero padding, slices, product, channel
/// mean, concatenation): autodiff for free, but memory-hungry (see the module documentation).
pub fn correlation_composed(x: Tensor<4>, min_shift: i64, max_shift: i64) -> Tensor<4> {
    let [_, c2, _, w] = x.dims();
    let c = c2 / 2;
    let pad = min_shift.abs().max(max_shift.abs()).div_euclid(2) as usize + 1;
    let padded = x.pad((pad, pad, 0, 0), 0.0);
    let left = padded.clone().narrow(1, 0, c);
    let right = padded.narrow(1, c, c);
    let maps = (min_shift..=max_shift)
        .map(|d| {
            let b = d.div_euclid(2);
            let a = d - b;
            let l = left.clone().narrow(3, (pad as i64 + a) as usize, w);
            let r = right.clone().narrow(3, (pad as i64 - b) as usize, w);
            (l * r).sum_dim(1)
        })
        .collect();
    Tensor::cat(maps, 1) / c as f32
}

fn shape_of(x: &FlexTensor, min_shift: i64, max_shift: i64) -> CorrShape {
    let s = x.layout().shape();
    CorrShape {
        batch: s[0],
        channels: s[1] / 2,
        h: s[2],
        w: s[3],
        min_shift,
        max_shift,
    }
}

/// Run `f` on the tensor's values in row-major order as `f32` (converted only if they are not).
fn with_f32<R>(t: FlexTensor, f: impl FnOnce(&[f32]) -> R) -> R {
    let t = t.to_contiguous();
    if let Some(v) = t.as_slice::<f32>() {
        return f(v);
    }
    let v: Vec<f32> = t
        .into_data()
        .convert::<f32>()
        .try_into_vec()
        .unwrap_or_default();
    f(&v)
}

/// A backward step's saved input and its output gradient, both as `f32` slices: what every
/// op of this module hands its kernel.
fn with_input_and_gradient<R>(
    x: FlexTensor,
    dy: FlexTensor,
    f: impl FnOnce(&[f32], &[f32]) -> R,
) -> R {
    with_f32(x, |xs| with_f32(dy, |dys| f(xs, dys)))
}

fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

impl HorizontalCorrelation for Flex {
    fn correlation_loops(x: FlexTensor, min_shift: i64, max_shift: i64) -> FlexTensor {
        let s = shape_of(&x, min_shift, max_shift);
        let values = with_f32(x, |xs| kernel::forward(xs, &s));
        flex_tensor(values, vec![s.batch, s.shifts(), s.h, s.w])
    }
}

/// What the backward step keeps: the input and the shifts.
#[derive(Debug, Clone)]
struct CorrState {
    x: FlexTensor,
    min_shift: i64,
    max_shift: i64,
}

#[derive(Debug)]
struct CorrelationBackward;

impl Backward<Flex, 1> for CorrelationBackward {
    type State = CorrState;

    fn backward(self, ops: Ops<CorrState, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x] = ops.parents;
        let dy: FlexTensor = grads.consume::<Flex>(&ops.node);
        let Some(node) = node_x else { return };
        let s = shape_of(&ops.state.x, ops.state.min_shift, ops.state.max_shift);
        let dx = with_input_and_gradient(ops.state.x, dy, |xs, dys| kernel::backward(xs, dys, &s));
        grads.register::<Flex>(
            node.id,
            flex_tensor(dx, vec![s.batch, 2 * s.channels, s.h, s.w]),
        );
    }
}

impl<C: CheckpointStrategy> HorizontalCorrelation for Autodiff<Flex, C> {
    fn correlation_loops(
        x: FloatTensor<Self>,
        min_shift: i64,
        max_shift: i64,
    ) -> FloatTensor<Self> {
        match CorrelationBackward
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let state = CorrState {
                    x: x.primitive().clone(),
                    min_shift,
                    max_shift,
                };
                prep.finish(
                    state,
                    Flex::correlation_loops(x.into_primitive(), min_shift, max_shift),
                )
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::correlation_loops(
                x.into_primitive(),
                min_shift,
                max_shift,
            )),
        }
    }
}

/// The sharpness as one `f32` (the layer's parameter has one element).
fn scalar_of(t: FlexTensor) -> f32 {
    with_f32(t, |v| v.first().copied().unwrap_or(0.0))
}

impl ExpectedShiftLoops for Flex {
    fn expected_shift_loops(x: FlexTensor, sharpness: FlexTensor) -> FlexTensor {
        let s = x.layout().shape();
        let (b, shifts, h, w) = (s[0], s[1], s[2], s[3]);
        let k = scalar_of(sharpness);
        let values = with_f32(x, |xs| expected::forward(xs, k, shifts, h * w));
        flex_tensor(values, vec![b, shifts + 1, h, w])
    }
}

/// What the expected shift's backward step keeps: the input and the sharpness (the softmax is
/// recomputed from them).
#[derive(Debug, Clone)]
struct ExpectedState {
    x: FlexTensor,
    sharpness: f32,
}

#[derive(Debug)]
struct ExpectedShiftBackward;

impl Backward<Flex, 2> for ExpectedShiftBackward {
    type State = ExpectedState;

    fn backward(self, ops: Ops<ExpectedState, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_k] = ops.parents;
        let dy: FlexTensor = grads.consume::<Flex>(&ops.node);
        let dims: Vec<usize> = ops.state.x.layout().shape().iter().copied().collect();
        let (shifts, pixels) = (dims[1], dims[2] * dims[3]);
        let k = ops.state.sharpness;
        let (dx, dk) = with_input_and_gradient(ops.state.x, dy, |xs, dys| {
            expected::backward(xs, k, shifts, pixels, dys)
        });
        if let Some(node) = node_x {
            grads.register::<Flex>(node.id, flex_tensor(dx, dims));
        }
        if let Some(node) = node_k {
            grads.register::<Flex>(node.id, flex_tensor(vec![dk], vec![1]));
        }
    }
}

impl<C: CheckpointStrategy> ExpectedShiftLoops for Autodiff<Flex, C> {
    fn expected_shift_loops(
        x: FloatTensor<Self>,
        sharpness: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        match ExpectedShiftBackward
            .prepare::<C>([x.node(), sharpness.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let state = ExpectedState {
                    x: x.primitive().clone(),
                    sharpness: scalar_of(sharpness.primitive().clone()),
                };
                prep.finish(
                    state,
                    Flex::expected_shift_loops(x.into_primitive(), sharpness.into_primitive()),
                )
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::expected_shift_loops(
                x.into_primitive(),
                sharpness.into_primitive(),
            )),
        }
    }
}
