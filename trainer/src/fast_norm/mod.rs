//! Batch norm in training mode (optionally with the following ReLU fused in) for the flex
//! backend, plugged into burn's autodiff as a backend extension with its own `Backward` step.
//!
//! Why it exists (perf of `parallax train` on the `stereo` network, 2-core AVX-512 machine):
//! burn 0.22.1's `batch_norm_train` and its backward are composed of generic tensor ops (swap
//! dims, reshape, mean, broadcasts) that flex runs one after the other, most on one core and
//! each into a fresh buffer: ~20 % of a step (forward 8 %, backward 11 %), much of it in
//! flex's tiled copies, plus the page faults of those buffers. This op makes two passes over the
//! input forward (statistics, then output) and two backward (gradient sums, then the input
//! gradient), each spread over the samples ([`kernel`]), and does the ReLU in the same pass when
//! the layer has one, so neither the normalised map nor the ReLU's own output is materialised.
//!
//! Semantics are burn's `BatchNorm::forward` in training mode: statistics over batch and
//! space, biased (÷ n) variance both for the normalisation and for the running variance,
//! `running = (1 − momentum) · running + momentum · batch` with burn's own tensor ops, the
//! layer's epsilon. [`batch_norm`] falls back to burn's layer (and a separate ReLU) off the
//! flex device, for other dtypes and in inference mode (running statistics).

mod kernel;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::ops::{ActivationOps, ModuleOps};
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, AutodiffBackend, Backend, Dispatch, DispatchDevice, Flex, backend_extension,
};
use burn::nn::BatchNorm;
use burn::tensor::{DType, Tensor, TensorData, activation};

use crate::simd::Simd;
use kernel::NormShape;

/// Backend operation: batch norm with the batch's statistics, then a ReLU when `relu`.
#[backend_extension(Flex, Autodiff)]
pub trait FusedBatchNorm: Backend {
    /// `x: B×C×H×W`, `gamma`, `beta`: `C` → (output `B×C×H×W`, batch mean `C`, biased batch
    /// variance `C`); the statistics carry no gradient.
    fn batch_norm_train_fused(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>);
}

/// `norm.forward(x)`, followed by a ReLU when `relu`: through the fused op in training mode on
/// the flex device (updating the running statistics exactly as burn's layer does), else
/// burn's own layer.
pub fn batch_norm(norm: &BatchNorm, x: Tensor<4>, relu: bool) -> Tensor<4> {
    let device = x.device();
    let fits = device.is_autodiff()
        && norm.training.is_enabled()
        && x.dtype() == DType::F32
        && norm.gamma.val().dtype() == DType::F32
        && matches!(
            device.clone().inner().as_dispatch(),
            DispatchDevice::Flex(_)
        );
    if !fits {
        let y = norm.forward(x);
        return if relu { activation::relu(y) } else { y };
    }
    let (y, mean, var) = <Dispatch as FusedBatchNorm>::batch_norm_train_fused(
        x.into_dispatch(),
        norm.gamma.val().into_dispatch(),
        norm.beta.val().into_dispatch(),
        norm.epsilon,
        relu,
    );
    let (mean, var) = (
        Tensor::<1>::from_dispatch(mean),
        Tensor::<1>::from_dispatch(var),
    );
    // burn's `BatchNorm::forward_train`, step for step.
    let running_mean = norm.running_mean.value_sync().to_device(&device);
    let running_var = norm.running_var.value_sync().to_device(&device);
    let running_mean = running_mean
        .mul_scalar(1.0 - norm.momentum)
        .add(mean.detach().mul_scalar(norm.momentum));
    let running_var = running_var
        .mul_scalar(1.0 - norm.momentum)
        .add(var.detach().mul_scalar(norm.momentum));
    norm.running_mean.update(running_mean.detach());
    norm.running_var.update(running_var.detach());
    Tensor::from_dispatch(y)
}

fn shape_of(x: &FlexTensor) -> NormShape {
    let s = x.layout().shape();
    NormShape {
        batch: s[0],
        channels: s[1],
        plane: s.iter().skip(2).product(),
    }
}

fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

fn dims(x: &FlexTensor) -> Vec<usize> {
    x.layout().shape().iter().copied().collect()
}

impl FusedBatchNorm for Flex {
    fn batch_norm_train_fused(
        x: FlexTensor,
        gamma: FlexTensor,
        beta: FlexTensor,
        epsilon: f64,
        relu: bool,
    ) -> (FlexTensor, FlexTensor, FlexTensor) {
        let s = shape_of(&x);
        let (xc, gc, bc) = (
            x.to_contiguous(),
            gamma.to_contiguous(),
            beta.to_contiguous(),
        );
        match (
            xc.as_slice::<f32>(),
            gc.as_slice::<f32>(),
            bc.as_slice::<f32>(),
        ) {
            (Some(xs), Some(gs), Some(bs)) => {
                let f = kernel::forward(xs, gs, bs, epsilon, relu, &s, Simd::detect());
                (
                    flex_tensor(f.y, dims(&x)),
                    flex_tensor(f.mean, vec![s.channels]),
                    flex_tensor(f.var, vec![s.channels]),
                )
            }
            // Not f32 (the wrapper only comes here for f32): burn's composed op.
            _ => {
                let r = Flex::batch_norm_train(x, gamma, beta, epsilon);
                let y = if relu { Flex::relu(r.output) } else { r.output };
                (y, r.mean, r.variance)
            }
        }
    }
}

/// What the backward step keeps: the input, the parameters and the batch statistics.
#[derive(Debug, Clone)]
struct NormState {
    x: FlexTensor,
    gamma: FlexTensor,
    beta: FlexTensor,
    mean: FlexTensor,
    var: FlexTensor,
    epsilon: f64,
    relu: bool,
}

#[derive(Debug)]
struct FusedBatchNormBackward;

fn f32_values(t: &FlexTensor) -> Vec<f32> {
    let c = t.to_contiguous();
    match c.as_slice::<f32>() {
        Some(v) => v.to_vec(),
        None => c
            .into_data()
            .convert::<f32>()
            .try_into_vec()
            .unwrap_or_default(),
    }
}

impl Backward<Flex, 3> for FusedBatchNormBackward {
    type State = NormState;

    fn backward(self, ops: Ops<NormState, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_gamma, node_beta] = ops.parents;
        let dy: FlexTensor = grads.consume::<Flex>(&ops.node);
        let st = ops.state;
        let s = shape_of(&st.x);
        let (xc, dyc) = (st.x.to_contiguous(), dy.to_contiguous());
        let (gamma, beta, mean, var) = (
            f32_values(&st.gamma),
            f32_values(&st.beta),
            f32_values(&st.mean),
            f32_values(&st.var),
        );
        let (Some(xs), Some(dys)) = (xc.as_slice::<f32>(), dyc.as_slice::<f32>()) else {
            unreachable!("the fused op is only recorded for f32 inputs, whose gradient is f32")
        };
        let g = kernel::backward(
            xs,
            &gamma,
            &beta,
            &mean,
            &var,
            st.epsilon,
            st.relu,
            dys,
            &s,
            Simd::detect(),
        );
        if let Some(node) = node_x {
            grads.register::<Flex>(node.id, flex_tensor(g.x, dims(&st.x)));
        }
        if let Some(node) = node_gamma {
            grads.register::<Flex>(node.id, flex_tensor(g.gamma, vec![s.channels]));
        }
        if let Some(node) = node_beta {
            grads.register::<Flex>(node.id, flex_tensor(g.beta, vec![s.channels]));
        }
    }
}

impl<C: CheckpointStrategy> FusedBatchNorm for Autodiff<Flex, C> {
    fn batch_norm_train_fused(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let f32_input = x.primitive().dtype() == DType::F32;
        let prepared = FusedBatchNormBackward
            .prepare::<C>([x.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful();
        match prepared {
            OpsKind::Tracked(prep) if f32_input => {
                let (xp, gp, bp) = (
                    x.primitive().clone(),
                    gamma.primitive().clone(),
                    beta.primitive().clone(),
                );
                let (y, mean, var) = Flex::batch_norm_train_fused(
                    x.into_primitive(),
                    gamma.into_primitive(),
                    beta.into_primitive(),
                    epsilon,
                    relu,
                );
                let state = NormState {
                    x: xp,
                    gamma: gp,
                    beta: bp,
                    mean: mean.clone(),
                    var: var.clone(),
                    epsilon,
                    relu,
                };
                (
                    prep.finish(state, y),
                    Self::from_inner(mean),
                    Self::from_inner(var),
                )
            }
            OpsKind::Tracked(_) => {
                // Other dtypes: burn's own differentiable op (and ReLU).
                let r = <Self as ModuleOps<Self>>::batch_norm_train(x, gamma, beta, epsilon);
                let y = if relu {
                    <Self as ActivationOps<Self>>::relu(r.output)
                } else {
                    r.output
                };
                (y, r.mean, r.variance)
            }
            OpsKind::UnTracked(prep) => {
                let (y, mean, var) = Flex::batch_norm_train_fused(
                    x.into_primitive(),
                    gamma.into_primitive(),
                    beta.into_primitive(),
                    epsilon,
                    relu,
                );
                (
                    prep.finish(y),
                    Self::from_inner(mean),
                    Self::from_inner(var),
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Param;
    use burn::nn::BatchNormConfig;
    use burn::tensor::{Device, Distribution};

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// Largest |a − b| relative to the largest |b|.
    fn rel_err(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        crate::compare::relative_difference(a, b, 1e-12)
    }

    /// A fresh batch norm layer with the given `gamma` and `beta`.
    fn layer(gamma: &Tensor<1>, beta: &Tensor<1>, channels: usize, device: &Device) -> BatchNorm {
        let mut n = BatchNormConfig::new(channels).init(device);
        n.gamma = Param::from_tensor(gamma.clone());
        n.beta = Param::from_tensor(beta.clone());
        n
    }

    /// Output, input gradient, gamma / beta gradients and running statistics (after two steps)
    /// of the fused op against burn's `BatchNorm` (+ ReLU), within 1e-4 relative.
    fn compare(dims: [usize; 4], relu: bool) {
        let device = Device::flex().autodiff();
        device.seed(21);
        let c = dims[1];
        let gamma = Tensor::<1>::random([c], Distribution::Uniform(0.5, 1.5), &device);
        let beta = Tensor::<1>::random([c], Distribution::Normal(0.0, 0.5), &device);
        // Per-channel offsets and scales, so the statistics differ from channel to channel.
        let offset = Tensor::<1>::random([c], Distribution::Normal(0.0, 2.0), &device);
        let spread = Tensor::<1>::random([c], Distribution::Uniform(0.2, 3.0), &device);
        let inputs: Vec<Tensor<4>> = (0..2)
            .map(|_| {
                Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device)
                    * spread.clone().reshape([1, c, 1, 1])
                    + offset.clone().reshape([1, c, 1, 1])
            })
            .collect();
        let r = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device);
        // `masks[i]`: where the fused op's output of step i is positive. burn's reference gets
        // the output gradient masked there (what its ReLU would do with the same decisions): an
        // element whose normalised value lies within rounding of 0 may fall on either side in
        // the two computations, and would then differ by a whole gradient term.
        let run = |fast: bool, masks: &[Tensor<4>]| {
            let n = layer(&gamma, &beta, c, &device);
            let mut last = None;
            let mut outputs = Vec::new();
            for (i, x) in inputs.iter().enumerate() {
                let xg = x.clone().detach().require_grad();
                let (y, upstream) = if fast {
                    (batch_norm(&n, xg.clone(), relu), r.clone())
                } else {
                    let y = n.forward(xg.clone());
                    match masks.get(i) {
                        Some(m) if relu => (y, r.clone() * m.clone()),
                        _ => (y, r.clone()),
                    }
                };
                outputs.push(y.clone().detach().greater_elem(0.0).float());
                let grads = (y.clone() * upstream).sum().backward();
                let shown = if relu && !fast {
                    activation::relu(y)
                } else {
                    y
                };
                last = Some((
                    values(shown.inner()),
                    values(xg.grad(&grads).unwrap()),
                    values(n.gamma.grad(&grads).unwrap()),
                    values(n.beta.grad(&grads).unwrap()),
                ));
            }
            let (y, dx, dg, db) = last.unwrap();
            let stats = (
                values(n.running_mean.value_sync()),
                values(n.running_var.value_sync()),
            );
            ((y, dx, dg, db, stats.0, stats.1), outputs)
        };
        let (ours, masks) = run(true, &[]);
        let (burn, _) = run(false, &masks);
        for (what, a, b) in [
            ("output", &ours.0, &burn.0),
            ("input grad", &ours.1, &burn.1),
            ("gamma grad", &ours.2, &burn.2),
            ("beta grad", &ours.3, &burn.3),
            ("running mean", &ours.4, &burn.4),
            ("running var", &ours.5, &burn.5),
        ] {
            let e = rel_err(a, b);
            assert!(e < 1e-4, "{dims:?} relu {relu}: {what}: relative error {e}");
        }
    }

    #[test]
    fn matches_burn_batch_norm_small_shapes() {
        compare([3, 4, 5, 7], false);
        compare([2, 3, 1, 1], true);
        compare([1, 5, 9, 4], true);
    }

    #[test]
    fn matches_burn_batch_norm_two_views_of_twenty() {
        // The stereo preset's tower: 2 views × 20 samples, 32 channels at 48×64.
        compare([40, 32, 48, 64], true);
        compare([40, 16, 12, 16], false);
    }

    /// The running variance after one step is `0.9 · 1 + 0.1 · var` with the population
    /// variance (÷ n, what burn uses); an n − 1 variance would give 1.0667 here.
    #[test]
    fn running_variance_uses_the_population_variance() {
        let device = Device::flex().autodiff();
        let n = BatchNormConfig::new(1).init(&device);
        // 1, 2 | 3, 4 in one channel over two samples: mean 2.5, variance 1.25 (n − 1: 1.667).
        let x = Tensor::<4>::from_data(
            TensorData::new(vec![1.0f32, 2.0, 3.0, 4.0], [2, 1, 1, 2]),
            &device,
        );
        let y = values(batch_norm(&n, x.require_grad(), false).inner());
        let var = values(n.running_var.value_sync())[0];
        let mean = values(n.running_mean.value_sync())[0];
        assert!((mean - 0.25).abs() < 1e-6, "running mean {mean}");
        assert!((var - 1.025).abs() < 1e-6, "running variance {var}");
        let want = (1.0 - 2.5) / (1.25f32 + 1e-5).sqrt();
        assert!((y[0] - want).abs() < 1e-5, "normalised {} vs {want}", y[0]);
    }

    #[test]
    fn inference_mode_uses_the_running_statistics() {
        let device = Device::flex();
        let n = BatchNormConfig::new(3).init(&device);
        let x = Tensor::<4>::random([2, 3, 4, 5], Distribution::Normal(1.0, 2.0), &device);
        let want = values(activation::relu(n.forward(x.clone())));
        assert_eq!(values(batch_norm(&n, x, true)), want);
    }
}
