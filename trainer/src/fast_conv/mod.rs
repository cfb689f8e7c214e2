//! A faster stride-1 `conv2d` for the flex backend, plugged into burn's autodiff as a backend
//! extension (`#[backend_extension]` + a hand-written `Backward` step).
//!
//! Why it exists (measured on the 2-core AVX-512 machine, batch 20, release build, per op on
//! the autodiff device, same load for both): burn-flex 0.22.1 has no conv2d backward of its own,
//! so burn's default one runs. The weight gradient becomes a conv2d whose *kernel* is the whole
//! output-gradient map (`B·H·W`-long im2col rows, only `kh·kw` output positions, one tile per
//! input channel — a single task for a 1-channel input) and the input gradient a
//! `conv_transpose2d`. For thesis-a's second convolution (32→64, 24×64) that backward took
//! ~110 ms and the forward ~40 ms; for the first (1→32, 48×128) 55 ms backward and 23 ms
//! forward. A perf profile of a whole step put ~39 % of the time in flex's patch-copy loops, 6 % in
//! memset of fresh buffers and only ~31 % in gemm; the step ran at 71 (thesis-a) and 63
//! (thesis-b) samples/s, against PyTorch's 108 and 87 on this machine.
//!
//! This module does the three passes the classic way, per sample: one im2col (`k × hw`) and one
//! gemm for the output; patch *rows* (`hw × k`, built from a channels-last copy, so gemm reads
//! the big operand along its rows — with the `k × hw` layout this product took ~3× the
//! forward's time) and one gemm for the weight gradient; one gemm plus a col2im scatter for the
//! input gradient, skipped when the input needs none (the image). Samples are spread over the
//! cores ([`crate::batch_parallel`]); each gemm is single-threaded, and the weight and bias
//! gradients are summed from per-sample partials in sample order, so a run is bit-identical
//! whatever the thread count. Measured after: second convolution 21 ms forward / 37 ms backward,
//! first 3.3 ms / 3.6 ms; `parallax bench train` 160–172 (thesis-a) and 118–132 (thesis-b)
//! training samples/s (with [`crate::fast_pool`] too).
//!
//! On the AVX2 and AVX-512 paths the forward and both gradients of kernels larger than 1×1 on
//! maps at least one tile wide (16 and 32 columns) run direct kernels of the path's width
//! instead (`direct.rs`: no patch matrices; measured there).
//!
//! [`conv2d_relu`] also applies a following ReLU in the same per-sample pass (the thesis
//! networks' convolutions have no batch norm), its backward masking the output gradient where
//! the output is 0: burn's separate ReLU op, its pass over the batch and its buffer are saved.
//!
//! Only what the thesis networks need is covered: `f32`, stride 1, dilation 1, one group, a
//! bias, symmetric padding. [`conv2d`] falls back to burn's own `Conv2d::forward` for anything
//! else, so results never depend on whether the fast path applies (the test compares the two).

mod direct;
mod kernel;
mod shape;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::{ActivationOps, ModuleOps};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{DType, Shape, Tensor, TensorData};

use shape::ConvShape;

use crate::simd::Simd;

/// Backend operation: stride-1, one-group 2-D convolution with bias and symmetric zero padding.
#[backend_extension(Flex, Autodiff)]
pub trait Im2colConv: Backend {
    /// `x: B×Cin×H×W`, `weight: Cout×Cin×kh×kw`, `bias: Cout` → `B×Cout×OH×OW`; with `relu`
    /// the ReLU is applied in the same pass (the backward masks the output gradient where the
    /// output is zero).
    fn conv2d_im2col(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        pad_h: usize,
        pad_w: usize,
        relu: bool,
    ) -> FloatTensor<Self>;
}

/// `layer.forward(x)`, through the im2col path when it applies, else burn's own forward.
pub fn conv2d(layer: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    conv2d_maybe_relu(layer, x, false)
}

/// `relu(layer.forward(x))`, the ReLU fused into the im2col path when that applies.
pub fn conv2d_relu(layer: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    conv2d_maybe_relu(layer, x, true)
}

fn conv2d_maybe_relu(layer: &Conv2d, x: Tensor<4>, relu: bool) -> Tensor<4> {
    let fast = fast_path_padding(layer, &x).zip(layer.bias.as_ref());
    let Some(([pad_h, pad_w], bias)) = fast else {
        let y = layer.forward(x);
        return if relu {
            burn::tensor::activation::relu(y)
        } else {
            y
        };
    };
    let args = (
        x.into_dispatch(),
        layer.weight.val().into_dispatch(),
        bias.val().into_dispatch(),
    );
    Tensor::from_dispatch(<Dispatch as Im2colConv>::conv2d_im2col(
        args.0, args.1, args.2, pad_h, pad_w, relu,
    ))
}

/// The padding when `layer` and `x` fit the fast path (flex device, f32, stride 1, …).
fn fast_path_padding(layer: &Conv2d, x: &Tensor<4>) -> Option<[usize; 2]> {
    let [kh, kw] = layer.kernel_size;
    let [pad_h, pad_w] = match &layer.padding {
        PaddingConfig2d::Valid => [0, 0],
        PaddingConfig2d::Explicit(top, left, bottom, right) if top == bottom && left == right => {
            [*top, *left]
        }
        _ => return None,
    };
    let [_, _, h, w] = x.dims();
    let fits = layer.stride == [1, 1]
        && layer.dilation == [1, 1]
        && layer.groups == 1
        && x.dtype() == DType::F32
        && layer.weight.val().dtype() == DType::F32
        && matches!(x.device().inner().as_dispatch(), DispatchDevice::Flex(_))
        && h + 2 * pad_h >= kh
        && w + 2 * pad_w >= kw;
    fits.then_some([pad_h, pad_w])
}

fn conv_shape(x: &Shape, weight: &Shape, pad_h: usize, pad_w: usize) -> ConvShape {
    ConvShape {
        batch: x[0],
        cin: x[1],
        h: x[2],
        w: x[3],
        cout: weight[0],
        kh: weight[2],
        kw: weight[3],
        pad_h,
        pad_w,
    }
}

fn options(pad_h: usize, pad_w: usize) -> ConvOptions<2> {
    ConvOptions::new([1, 1], [pad_h, pad_w], [1, 1], 1)
}

fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

impl Im2colConv for Flex {
    fn conv2d_im2col(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        pad_h: usize,
        pad_w: usize,
        relu: bool,
    ) -> FlexTensor {
        flex_forward(x, weight, bias, [pad_h, pad_w], relu)
    }
}

fn flex_forward(
    x: FlexTensor,
    weight: FlexTensor,
    bias: FlexTensor,
    [pad_h, pad_w]: [usize; 2],
    relu: bool,
) -> FlexTensor {
    let s = conv_shape(x.layout().shape(), weight.layout().shape(), pad_h, pad_w);
    let (xc, wc, bc) = (
        x.to_contiguous(),
        weight.to_contiguous(),
        bias.to_contiguous(),
    );
    match (
        xc.as_slice::<f32>(),
        wc.as_slice::<f32>(),
        bc.as_slice::<f32>(),
    ) {
        (Some(xs), Some(ws), Some(bs)) => flex_tensor(
            kernel::forward(Simd::detect(), xs, ws, bs, &s, relu),
            vec![s.batch, s.cout, s.oh(), s.ow()],
        ),
        _ => {
            let y = Flex::conv2d(x, weight, Some(bias), options(pad_h, pad_w));
            if relu { Flex::relu(y) } else { y }
        }
    }
}

/// What the backward step keeps from the forward pass.
#[derive(Debug, Clone)]
struct ConvState {
    x: FlexTensor,
    weight: FlexTensor,
    bias: FlexTensor,
    pad: [usize; 2],
    /// The output, when the forward applied the ReLU (its gradient is masked where it is 0).
    relu_out: Option<FlexTensor>,
}

#[derive(Debug)]
struct Im2colConvBackward;

impl Backward<Flex, 3> for Im2colConvBackward {
    type State = ConvState;

    fn backward(self, ops: Ops<ConvState, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_weight, node_bias] = ops.parents;
        let dy: FlexTensor = grads.consume::<Flex>(&ops.node);
        let ConvState {
            x,
            weight,
            bias,
            pad: [pad_h, pad_w],
            relu_out,
        } = ops.state;
        let s = conv_shape(x.layout().shape(), weight.layout().shape(), pad_h, pad_w);
        let relu_out = relu_out.map(|y| y.to_contiguous());
        let relu_values = relu_out.as_ref().and_then(|y| y.as_slice::<f32>());
        let (xc, wc, dyc) = (
            x.to_contiguous(),
            weight.to_contiguous(),
            dy.to_contiguous(),
        );
        let (dx, dw, db) = match (
            xc.as_slice::<f32>(),
            wc.as_slice::<f32>(),
            dyc.as_slice::<f32>(),
        ) {
            (Some(xs), Some(ws), Some(dys)) if relu_out.is_none() || relu_values.is_some() => {
                let g = kernel::backward(
                    Simd::detect(),
                    xs,
                    ws,
                    dys,
                    &s,
                    node_x.is_some(),
                    relu_values,
                );
                (
                    g.x.map(|v| flex_tensor(v, vec![s.batch, s.cin, s.h, s.w])),
                    flex_tensor(g.weight, vec![s.cout, s.cin, s.kh, s.kw]),
                    flex_tensor(g.bias, vec![s.cout]),
                )
            }
            // Not f32 (the fast path is only taken for f32): burn's default backward.
            _ => {
                let o = options(pad_h, pad_w);
                let dy = match &relu_out {
                    Some(y) => Flex::relu_backward(y.clone(), dy),
                    None => dy,
                };
                (
                    node_x.as_ref().map(|_| {
                        Flex::conv2d_x_backward(x.clone(), weight.clone(), dy.clone(), o.clone())
                    }),
                    Flex::conv2d_weight_backward(x.clone(), weight, dy.clone(), o),
                    Flex::conv2d_bias_backward(x, bias, dy),
                )
            }
        };
        if let (Some(node), Some(dx)) = (node_x, dx) {
            grads.register::<Flex>(node.id, dx);
        }
        if let Some(node) = node_weight {
            grads.register::<Flex>(node.id, dw);
        }
        if let Some(node) = node_bias {
            grads.register::<Flex>(node.id, db);
        }
    }
}

impl<C: CheckpointStrategy> Im2colConv for Autodiff<Flex, C> {
    fn conv2d_im2col(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        pad_h: usize,
        pad_w: usize,
        relu: bool,
    ) -> FloatTensor<Self> {
        autodiff_forward::<C>(x, weight, bias, [pad_h, pad_w], relu)
    }
}

fn autodiff_forward<C: CheckpointStrategy>(
    x: FloatTensor<Autodiff<Flex, C>>,
    weight: FloatTensor<Autodiff<Flex, C>>,
    bias: FloatTensor<Autodiff<Flex, C>>,
    [pad_h, pad_w]: [usize; 2],
    relu: bool,
) -> FloatTensor<Autodiff<Flex, C>> {
    match Im2colConvBackward
        .prepare::<C>([x.node(), weight.node(), bias.node()])
        .compute_bound()
        .stateful()
    {
        OpsKind::Tracked(prep) => {
            let (xp, wp, bp) = (
                x.primitive().clone(),
                weight.primitive().clone(),
                bias.primitive().clone(),
            );
            let y = flex_forward(
                x.into_primitive(),
                weight.into_primitive(),
                bias.into_primitive(),
                [pad_h, pad_w],
                relu,
            );
            let state = ConvState {
                x: xp,
                weight: wp,
                bias: bp,
                pad: [pad_h, pad_w],
                relu_out: relu.then(|| y.clone()),
            };
            prep.finish(state, y)
        }
        OpsKind::UnTracked(prep) => prep.finish(flex_forward(
            x.into_primitive(),
            weight.into_primitive(),
            bias.into_primitive(),
            [pad_h, pad_w],
            relu,
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::{Device, Distribution};

    /// Largest |a − b| relative to the largest |b|.
    fn rel_err<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> f32 {
        let a = a.into_data().try_to_vec::<f32>().unwrap();
        let b = b.into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(a.len(), b.len());
        crate::compare::relative_difference(&a, &b, 1e-12)
    }

    /// Output and all three gradients of the im2col path against burn's own `Conv2d`, with
    /// the fused ReLU against burn's `Conv2d` + `relu` when `relu`.
    fn compare(
        relu: bool,
        batch: usize,
        cin: usize,
        cout: usize,
        [h, w]: [usize; 2],
        k: [usize; 2],
        pad: [usize; 2],
    ) {
        let device = Device::flex().autodiff();
        device.seed(7);
        let layer = Conv2dConfig::new([cin, cout], k)
            .with_padding(PaddingConfig2d::Explicit(pad[0], pad[1], pad[0], pad[1]))
            .init(&device);
        // A non-zero bias, so a wrong bias path shows.
        let bias = layer.bias.as_ref().unwrap().val();
        assert!(bias.abs().sum().into_scalar::<f32>() > 0.0);
        assert!(fast_path_padding(&layer, &Tensor::zeros([1, cin, h, w], &device)).is_some());
        let x = Tensor::<4>::random([batch, cin, h, w], Distribution::Normal(0.0, 1.0), &device);
        let oh = h + 2 * pad[0] + 1 - k[0];
        let ow = w + 2 * pad[1] + 1 - k[1];
        let r = Tensor::<4>::random(
            [batch, cout, oh, ow],
            Distribution::Normal(0.0, 1.0),
            &device,
        );

        // With the ReLU, burn's reference gets the output gradient masked where the fused
        // output is positive: an output within rounding of 0 may fall on either side in the two
        // computations and would then differ by a whole gradient term.
        let run = |fast: bool, mask: Option<Tensor<4>>| {
            let xg = x.clone().require_grad();
            let (y, upstream) = match (fast, relu) {
                (true, false) => (conv2d(&layer, xg.clone()), r.clone()),
                (true, true) => (conv2d_relu(&layer, xg.clone()), r.clone()),
                (false, _) => (
                    layer.forward(xg.clone()),
                    mask.map_or(r.clone(), |m| r.clone() * m),
                ),
            };
            let grads = (y.clone() * upstream).sum().backward();
            let shown = if relu && !fast {
                burn::tensor::activation::relu(y)
            } else {
                y
            };
            (
                shown.inner(),
                xg.grad(&grads).unwrap(),
                layer.weight.grad(&grads).unwrap(),
                layer.bias.as_ref().unwrap().grad(&grads).unwrap(),
            )
        };
        let (y1, dx1, dw1, db1) = run(true, None);
        let mask = relu.then(|| Tensor::from_inner(y1.clone()).greater_elem(0.0).float());
        let (y0, dx0, dw0, db0) = run(false, mask);
        assert_eq!(y1.dims(), [batch, cout, oh, ow]);
        for (what, e) in [
            ("output", rel_err(y1, y0)),
            ("input grad", rel_err(dx1, dx0)),
            ("weight grad", rel_err(dw1, dw0)),
            ("bias grad", rel_err(db1, db0)),
        ] {
            assert!(e < 1e-4, "relu {relu}: {what}: relative error {e}");
        }
    }

    #[test]
    fn matches_burn_conv2d_same_padding() {
        compare(false, 3, 2, 4, [7, 9], [5, 5], [2, 2]);
    }

    #[test]
    fn matches_burn_conv2d_valid_and_single_channel() {
        compare(false, 5, 1, 3, [6, 8], [3, 3], [0, 0]);
    }

    #[test]
    fn matches_burn_conv2d_rectangular_kernel() {
        compare(false, 2, 3, 2, [5, 11], [3, 5], [1, 2]);
    }

    #[test]
    fn matches_burn_conv2d_thesis_layer() {
        compare(false, 2, 32, 64, [24, 64], [5, 5], [2, 2]);
    }

    /// A tall map the forward splits into row blocks (28 rows per block here: 70 rows make two
    /// whole blocks and a partial one).
    #[test]
    fn matches_burn_conv2d_in_row_blocks() {
        compare(true, 2, 1, 4, [70, 130], [3, 3], [1, 1]);
    }

    #[test]
    fn fused_relu_matches_burn_conv2d_and_relu() {
        compare(true, 3, 2, 4, [7, 9], [5, 5], [2, 2]);
        compare(true, 5, 1, 3, [6, 8], [3, 3], [0, 0]);
        compare(true, 2, 32, 64, [24, 64], [5, 5], [2, 2]);
    }

    #[test]
    fn inference_device_uses_the_same_forward() {
        let device = Device::flex();
        device.seed(3);
        let layer = Conv2dConfig::new([3, 8], [5, 5])
            .with_padding(PaddingConfig2d::Explicit(2, 2, 2, 2))
            .init(&device);
        let x = Tensor::<4>::random([4, 3, 12, 16], Distribution::Normal(0.0, 1.0), &device);
        let e = rel_err(conv2d(&layer, x.clone()), layer.forward(x));
        assert!(e < 1e-5, "relative error {e}");
    }
}
