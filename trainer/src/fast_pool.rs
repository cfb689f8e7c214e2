//! A faster non-overlapping max pool (window = stride, no padding) for the flex backend, plugged
//! into burn's autodiff as a backend extension with a hand-written `Backward` step.
//!
//! Why it exists (measured on the 2-core machine, batch 20, release build, autodiff device,
//! after the convolutions were replaced by [`crate::fast_conv`]): burn-flex 0.22.1's
//! `max_pool2d_with_indices` took ~65 ms for thesis-a's first pool (20×32×48×128 → 24×64) and
//! ~32 ms for the second, against 7 ms for the first convolution's forward — the single largest
//! cost of a training step. It runs a generic 3-D window loop per output element and writes an
//! `i64` index tensor that is then cast to `i32`. This version reads each window once (2×2 windows
//! unrolled), keeps the window-local index of each maximum and writes each input-gradient window
//! in one go. Measured after the change: 1.0 ms and 0.6 ms forward for the two pools.
//!
//! The maximum follows burn's rule exactly — first element of the window, replaced by a later
//! one that is larger or NaN — so the gradient goes to the same element as burn's (the test
//! compares both). [`max_pool2d`] falls back to burn's `MaxPool2d::forward` for anything else.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use std::sync::Arc;

use burn::backend::ops::{FloatTensorOps, ModuleOps};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::nn::PaddingConfig2d;
use burn::nn::pool::MaxPool2d;
use burn::tensor::{DType, FloatDType, IntDType, Tensor, TensorData};

use crate::batch_parallel::for_each_sample;

/// Backend operation: max pool with a square `size × size` window and stride `size`.
#[backend_extension(Flex, Autodiff)]
pub trait WindowMaxPool: Backend {
    /// `x: B×C×H×W` → `B×C×⌊H/size⌋×⌊W/size⌋`.
    fn max_pool2d_window(x: FloatTensor<Self>, size: usize) -> FloatTensor<Self>;
}

/// `layer.forward(x)`, through the fast path when it applies, else burn's own forward.
pub fn max_pool2d(layer: &MaxPool2d, x: Tensor<4>) -> Tensor<4> {
    let [k, kw] = layer.kernel_size;
    let [_, _, h, w] = x.dims();
    let fits = k == kw
        && k >= 1
        && layer.stride == [k, k]
        && layer.dilation == [1, 1]
        && !layer.ceil_mode
        && matches!(layer.padding, PaddingConfig2d::Valid)
        && h >= k
        && w >= k
        && x.dtype() == DType::F32
        && matches!(x.device().inner().as_dispatch(), DispatchDevice::Flex(_));
    if !fits {
        return layer.forward(x);
    }
    Tensor::from_dispatch(<Dispatch as WindowMaxPool>::max_pool2d_window(
        x.into_dispatch(),
        k,
    ))
}

/// Sizes of one pooling.
#[derive(Debug, Clone, Copy)]
struct PoolShape {
    batch: usize,
    c: usize,
    h: usize,
    w: usize,
    k: usize,
}

impl PoolShape {
    fn of(x: &FlexTensor, k: usize) -> PoolShape {
        let s = x.layout().shape();
        PoolShape {
            batch: s[0],
            c: s[1],
            h: s[2],
            w: s[3],
            k,
        }
    }
    fn oh(&self) -> usize {
        self.h / self.k
    }
    fn ow(&self) -> usize {
        self.w / self.k
    }
}

/// Window-local index (row-major, `0..k²`) and value of the maximum of the `k × k` window at
/// `(oy, ox)` of `plane`, burn's rule.
#[inline(always)]
fn window_argmax(plane: &[f32], s: &PoolShape, oy: usize, ox: usize) -> (usize, f32) {
    let base = oy * s.k * s.w + ox * s.k;
    let mut best = (0, plane[base]);
    for dy in 0..s.k {
        let row = base + dy * s.w;
        for (dx, &v) in plane[row..row + s.k].iter().enumerate() {
            if v > best.1 || v.is_nan() {
                best = (dy * s.k + dx, v);
            }
        }
    }
    best
}

/// [`window_argmax`] for the common 2×2 window (`a`: top pair, `b`: bottom pair), unrolled.
#[inline(always)]
fn argmax2x2(a: &[f32], b: &[f32]) -> (usize, f32) {
    let v = [a[0], a[1], b[0], b[1]];
    let mut best = (0, v[0]);
    for (i, &x) in v.iter().enumerate().skip(1) {
        if x > best.1 || x.is_nan() {
            best = (i, x);
        }
    }
    best
}

/// The pooled maxima and, when `want_index`, each maximum's window-local index (as `f32`, so
/// the backward pass reads 4 bytes per output instead of the whole input).
fn forward(x: &[f32], s: &PoolShape, want_index: bool) -> (Vec<f32>, Vec<f32>) {
    let (oh, ow) = (s.oh(), s.ow());
    let (in_len, out_len) = (s.c * s.h * s.w, s.c * oh * ow);
    let mut y = vec![0.0f32; s.batch * out_len];
    let mut index = vec![0.0f32; if want_index { s.batch * out_len } else { 0 }];
    let mut outs = vec![(y.as_mut_slice(), out_len)];
    if want_index {
        outs.push((index.as_mut_slice(), out_len));
    }
    for_each_sample(&mut outs, 0, |b, outs, _| {
        let xb = &x[b * in_len..(b + 1) * in_len];
        let (yb, rest) = outs.split_first_mut().unwrap_or_else(|| unreachable!());
        let ib = rest.first_mut().map(|i| &mut **i);
        forward_sample(xb, s, yb, ib);
    });
    (y, index)
}

/// One sample's maxima (and their window-local indices when `index` is given).
///
/// Not built per vector width ([`crate::simd`]) like the other kernels: burn's argmax rule
/// (first maximum, NaN wins) does not vectorise, and inside a `#[target_feature]` build the
/// iterator adapters of these loops were no longer inlined — measured 3× slower pooling.
#[inline(always)]
fn forward_sample(xb: &[f32], s: &PoolShape, yb: &mut [f32], index: Option<&mut [f32]>) {
    let (oh, ow) = (s.oh(), s.ow());
    let mut ib = index.map(|i| i.chunks_exact_mut(ow));
    for (plane, out) in xb.chunks_exact(s.h * s.w).zip(yb.chunks_exact_mut(oh * ow)) {
        for (oy, out_row) in out.chunks_exact_mut(ow).enumerate() {
            let idx_row = ib.as_mut().and_then(|rows| rows.next());
            if s.k == 2 {
                let w = 2 * ow;
                let r0 = &plane[2 * oy * s.w..2 * oy * s.w + w];
                let r1 = &plane[(2 * oy + 1) * s.w..(2 * oy + 1) * s.w + w];
                let maxima = r0
                    .chunks_exact(2)
                    .zip(r1.chunks_exact(2))
                    .map(|(a, b)| argmax2x2(a, b));
                write_row(out_row, idx_row, maxima);
            } else {
                let maxima = (0..ow).map(|ox| window_argmax(plane, s, oy, ox));
                write_row(out_row, idx_row, maxima);
            }
        }
    }
}

/// Store one output row of maxima (and their indices when asked for).
#[inline(always)]
fn write_row(
    out: &mut [f32],
    index: Option<&mut [f32]>,
    maxima: impl Iterator<Item = (usize, f32)>,
) {
    match index {
        Some(index) => {
            for ((o, i), (j, v)) in out.iter_mut().zip(index.iter_mut()).zip(maxima) {
                *o = v;
                *i = j as f32;
            }
        }
        None => {
            for (o, (_, v)) in out.iter_mut().zip(maxima) {
                *o = v;
            }
        }
    }
}

/// Input gradient from the output gradient and the window-local indices of [`forward`].
fn backward(index: &[f32], dy: &[f32], s: &PoolShape) -> Vec<f32> {
    let (oh, ow) = (s.oh(), s.ow());
    let (in_len, out_len) = (s.c * s.h * s.w, s.c * oh * ow);
    let mut dx = vec![0.0f32; s.batch * in_len];
    for_each_sample(&mut [(dx.as_mut_slice(), in_len)], 0, |b, outs, _| {
        let ib = &index[b * out_len..(b + 1) * out_len];
        let dyb = &dy[b * out_len..(b + 1) * out_len];
        backward_sample(ib, dyb, s, &mut *outs[0]);
    });
    dx
}

/// One sample's input gradient: each window's maximum gets the output gradient.
#[inline(always)]
fn backward_sample(ib: &[f32], dyb: &[f32], s: &PoolShape, dxb: &mut [f32]) {
    let (oh, ow) = (s.oh(), s.ow());
    for ((dplane, g), idx) in dxb
        .chunks_exact_mut(s.h * s.w)
        .zip(dyb.chunks_exact(oh * ow))
        .zip(ib.chunks_exact(oh * ow))
    {
        for (oy, (g_row, i_row)) in g.chunks_exact(ow).zip(idx.chunks_exact(ow)).enumerate() {
            let rows = &mut dplane[oy * s.k * s.w..(oy + 1) * s.k * s.w];
            if s.k == 2 {
                let (d0, d1) = rows.split_at_mut(s.w);
                for ((((&gv, &j), da), db), _) in g_row
                    .iter()
                    .zip(i_row)
                    .zip(d0.chunks_exact_mut(2))
                    .zip(d1.chunks_exact_mut(2))
                    .zip(0..ow)
                {
                    // Every element of the window is written: the maximum gets the gradient.
                    let pick = |w: f32| if j == w { gv } else { 0.0 };
                    da[0] = pick(0.0);
                    da[1] = pick(1.0);
                    db[0] = pick(2.0);
                    db[1] = pick(3.0);
                }
                continue;
            }
            for (ox, (&gv, &j)) in g_row.iter().zip(i_row).enumerate() {
                let j = j as usize;
                rows[(j / s.k) * s.w + ox * s.k + j % s.k] = gv;
            }
        }
    }
}

fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

impl WindowMaxPool for Flex {
    fn max_pool2d_window(x: FlexTensor, size: usize) -> FlexTensor {
        let s = PoolShape::of(&x, size);
        let xc = x.to_contiguous();
        match xc.as_slice::<f32>() {
            Some(xs) => flex_tensor(forward(xs, &s, false).0, vec![s.batch, s.c, s.oh(), s.ow()]),
            None => Flex::max_pool2d(x, [size, size], [size, size], [0, 0], [1, 1], false),
        }
    }
}

/// What the backward step keeps from the forward pass.
#[derive(Debug, Clone)]
enum PoolState {
    /// `f32` path: the window-local index of every maximum, and the input's sizes.
    Index {
        index: Arc<Vec<f32>>,
        shape: PoolShape,
    },
    /// Other dtypes: the input itself, for burn's own backward.
    Input { x: FlexTensor, size: usize },
}

#[derive(Debug)]
struct WindowMaxPoolBackward;

impl Backward<Flex, 1> for WindowMaxPoolBackward {
    type State = PoolState;

    fn backward(self, ops: Ops<PoolState, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x] = ops.parents;
        let dy: FlexTensor = grads.consume::<Flex>(&ops.node);
        let Some(node) = node_x else { return };
        let dx = match ops.state {
            PoolState::Index { index, shape: s } => {
                let dy = if dy.dtype() == DType::F32 {
                    dy.to_contiguous()
                } else {
                    Flex::float_cast(dy, FloatDType::F32).to_contiguous()
                };
                let dys = dy
                    .as_slice::<f32>()
                    .unwrap_or_else(|| unreachable!("a contiguous f32 tensor has an f32 slice"));
                flex_tensor(backward(&index, dys, &s), vec![s.batch, s.c, s.h, s.w])
            }
            PoolState::Input { x, size } => {
                let k = [size, size];
                let with_indices = Flex::max_pool2d_with_indices(
                    x.clone(),
                    k,
                    k,
                    [0, 0],
                    [1, 1],
                    false,
                    IntDType::I64,
                );
                Flex::max_pool2d_with_indices_backward(
                    x,
                    k,
                    k,
                    [0, 0],
                    [1, 1],
                    false,
                    dy,
                    with_indices.indices,
                )
                .x_grad
            }
        };
        grads.register::<Flex>(node.id, dx);
    }
}

impl<C: CheckpointStrategy> WindowMaxPool for Autodiff<Flex, C> {
    fn max_pool2d_window(x: FloatTensor<Self>, size: usize) -> FloatTensor<Self> {
        match WindowMaxPoolBackward
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let xc = x.primitive().to_contiguous();
                match xc.as_slice::<f32>() {
                    Some(xs) => {
                        let s = PoolShape::of(&xc, size);
                        let (y, index) = forward(xs, &s, true);
                        let state = PoolState::Index {
                            index: Arc::new(index),
                            shape: s,
                        };
                        prep.finish(state, flex_tensor(y, vec![s.batch, s.c, s.oh(), s.ow()]))
                    }
                    None => {
                        let state = PoolState::Input {
                            x: x.primitive().clone(),
                            size,
                        };
                        prep.finish(state, Flex::max_pool2d_window(x.into_primitive(), size))
                    }
                }
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(Flex::max_pool2d_window(x.into_primitive(), size))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::pool::MaxPool2dConfig;
    use burn::tensor::{Device, Distribution};

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// Output and input gradient against burn's own `MaxPool2d`, bit for bit.
    fn compare(dims: [usize; 4], k: usize, quantise: bool) {
        let device = Device::flex().autodiff();
        device.seed(11);
        let layer = MaxPool2dConfig::new([k, k]).with_strides([k, k]).init();
        let mut x = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device);
        if quantise {
            // Few distinct values: many ties inside a window.
            x = (x * 2.0).round();
        }
        let [b, c, h, w] = dims;
        let r = Tensor::<4>::random(
            [b, c, h / k, w / k],
            Distribution::Normal(0.0, 1.0),
            &device,
        );
        let run = |fast: bool| {
            let xg = x.clone().require_grad();
            let y = if fast {
                max_pool2d(&layer, xg.clone())
            } else {
                layer.forward(xg.clone())
            };
            let grads = (y.clone() * r.clone()).sum().backward();
            (values(y.inner()), values(xg.grad(&grads).unwrap()))
        };
        let (y0, dx0) = run(false);
        let (y1, dx1) = run(true);
        assert_eq!(y1.len(), b * c * (h / k) * (w / k));
        assert_eq!(y1, y0, "output");
        assert_eq!(dx1, dx0, "input gradient");
    }

    #[test]
    fn matches_burn_max_pool_even_sizes() {
        compare([3, 4, 8, 12], 2, false);
    }

    #[test]
    fn matches_burn_max_pool_with_ties_and_odd_sizes() {
        compare([2, 3, 9, 7], 2, true);
        compare([2, 2, 10, 11], 3, true);
    }

    #[test]
    fn inference_forward_matches() {
        let device = Device::flex();
        let layer = MaxPool2dConfig::new([2, 2]).with_strides([2, 2]).init();
        let x = Tensor::<4>::random([4, 8, 12, 16], Distribution::Normal(0.0, 1.0), &device);
        assert_eq!(
            values(max_pool2d(&layer, x.clone())),
            values(layer.forward(x))
        );
    }
}
