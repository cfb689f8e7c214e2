//! Batch norm in training mode (batch statistics), optionally followed by a ReLU, on plain
//! `f32` slices in NCHW layout: forward with the batch mean and biased variance, and the input,
//! `gamma` and `beta` gradients.
//!
//! Every pass runs per sample on the thread pool ([`crate::batch_parallel`]): the statistics and
//! gradient sums as per-sample, per-channel partials that are then combined in sample order in
//! `f64`, the element-wise passes writing each sample's own block. The result is the same for any
//! thread count. The loops are built for each vector width ([`crate::simd`]), all bit-identical.

use std::mem::MaybeUninit;

use crate::batch_parallel::{collect_samples, for_each_sample};
use crate::simd::{Simd, multiversion};

/// Sizes of one batch norm: `batch × channels × plane` (plane = `h · w`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NormShape {
    pub batch: usize,
    pub channels: usize,
    pub plane: usize,
}

impl NormShape {
    fn sample_len(&self) -> usize {
        self.channels * self.plane
    }
    /// Values per channel over the whole batch.
    fn count(&self) -> f64 {
        (self.batch * self.plane) as f64
    }
}

/// The forward pass's results.
#[derive(Debug)]
pub(crate) struct NormForward {
    /// `batch × channels × plane` output.
    pub y: Vec<f32>,
    /// Batch mean per channel.
    pub mean: Vec<f32>,
    /// Biased (population, divided by n) batch variance per channel, without epsilon: burn's
    /// `batch_norm_train` returns this one and feeds it to the running variance.
    pub var: Vec<f32>,
}

/// Gradients of the forward pass.
#[derive(Debug)]
pub(crate) struct NormGrads {
    pub x: Vec<f32>,
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
}

/// Per-channel coefficients of the normalisation: `z = x · scale + shift` and `1/σ`.
#[derive(Debug, Clone)]
pub(crate) struct Affine {
    scale: Vec<f32>,
    shift: Vec<f32>,
    inv_std: Vec<f32>,
}

impl Affine {
    /// From the batch statistics and the layer's parameters. The forward pass and the ReLU mask
    /// of the backward pass both use these same values, so the mask is exactly the forward's.
    pub(crate) fn new(gamma: &[f32], beta: &[f32], mean: &[f32], var: &[f32], eps: f64) -> Affine {
        let inv_std: Vec<f32> = var
            .iter()
            .map(|&v| (1.0 / (v as f64 + eps).sqrt()) as f32)
            .collect();
        let scale: Vec<f32> = gamma.iter().zip(&inv_std).map(|(g, s)| g * s).collect();
        let shift = beta
            .iter()
            .zip(mean)
            .zip(&scale)
            .map(|((b, m), s)| b - m * s)
            .collect();
        Affine {
            scale,
            shift,
            inv_std,
        }
    }
}

/// Whether the ReLU lets `z` through (`z > 0`; a NaN does not pass).
#[inline(always)]
fn passes(z: f32) -> bool {
    z > 0.0
}

/// `z`, or `max(z, 0)` when `relu` (a NaN becomes 0 there, and gets no gradient).
#[inline(always)]
fn activate(z: f32, relu: bool) -> f32 {
    if relu && !passes(z) { 0.0 } else { z }
}

/// One sample's plane means and centred sums of squares: `out = [mean_c…, m2_c…]`.
#[inline(always)]
fn plane_stats_body(x: &[f32], plane: usize, out: &mut [f32]) {
    let channels = out.len() / 2;
    let (means, m2s) = out.split_at_mut(channels);
    for ((p, m), q) in x.chunks_exact(plane).zip(means).zip(m2s) {
        let mean = crate::simd::lane_sum(p) / plane as f32;
        *m = mean;
        *q = crate::simd::lane_sum_map(p, |v| {
            let d = v - mean;
            d * d
        });
    }
}

multiversion! {
    fn plane_stats(x: &[f32], plane: usize, out: &mut [f32]) = plane_stats_body;
}

/// One sample's output: `activate(x · scale + shift)` per channel.
#[inline(always)]
fn normalise_body(
    x: &[f32],
    plane: usize,
    scale: &[f32],
    shift: &[f32],
    relu: bool,
    y: &mut [MaybeUninit<f32>],
) {
    for (((yp, xp), &sc), &sh) in y
        .chunks_exact_mut(plane)
        .zip(x.chunks_exact(plane))
        .zip(scale)
        .zip(shift)
    {
        for (o, &v) in yp.iter_mut().zip(xp) {
            o.write(activate(v * sc + sh, relu));
        }
    }
}

multiversion! {
    fn normalise(x: &[f32], plane: usize, scale: &[f32], shift: &[f32], relu: bool, y: &mut [MaybeUninit<f32>]) = normalise_body;
}

/// `(Σ g, Σ g · x̂)` of one plane in a fixed 16-lane order, `g` the output gradient masked by the
/// ReLU and `x̂ = (x − mean)/σ`. Written over fixed 16-value blocks so it vectorises for sure
/// (an iterator version with a tuple-returning closure did not: 7 % of a step).
#[inline(always)]
fn plane_grad_sums(
    xp: &[f32],
    gp: &[f32],
    m: f32,
    is: f32,
    sc: f32,
    sh: f32,
    relu: bool,
) -> (f32, f32) {
    const LANES: usize = 16;
    let mut s1 = [0.0f32; LANES];
    let mut s2 = [0.0f32; LANES];
    let (xc, gc) = (xp.chunks_exact(LANES), gp.chunks_exact(LANES));
    let (xt, gt) = (xc.remainder(), gc.remainder());
    for (cx, cg) in xc.zip(gc) {
        let (Some(cx), Some(cg)) = (cx.first_chunk::<LANES>(), cg.first_chunk::<LANES>()) else {
            continue;
        };
        for i in 0..LANES {
            let v = cx[i];
            let g = if relu && !passes(v * sc + sh) {
                0.0
            } else {
                cg[i]
            };
            s1[i] += g;
            s2[i] += g * ((v - m) * is);
        }
    }
    let (mut t1, mut t2) = (0.0f32, 0.0f32);
    for i in 0..LANES {
        t1 += s1[i];
        t2 += s2[i];
    }
    for (&v, &g) in xt.iter().zip(gt) {
        let g = if relu && !passes(v * sc + sh) { 0.0 } else { g };
        t1 += g;
        t2 += g * ((v - m) * is);
    }
    (t1, t2)
}

/// One sample's gradient sums: `out = [Σ g_c…, Σ g·x̂_c…]`.
#[inline(always)]
fn grad_sums_body(
    x: &[f32],
    dy: &[f32],
    plane: usize,
    mean: &[f32],
    a: &Affine,
    relu: bool,
    out: &mut [f32],
) {
    let channels = mean.len();
    let (s1, s2) = out.split_at_mut(channels);
    for (c, ((xp, gp), (o1, o2))) in x
        .chunks_exact(plane)
        .zip(dy.chunks_exact(plane))
        .zip(s1.iter_mut().zip(s2.iter_mut()))
        .enumerate()
    {
        (*o1, *o2) = plane_grad_sums(xp, gp, mean[c], a.inv_std[c], a.scale[c], a.shift[c], relu);
    }
}

multiversion! {
    fn grad_sums(x: &[f32], dy: &[f32], plane: usize, mean: &[f32], a: &Affine, relu: bool, out: &mut [f32]) = grad_sums_body;
}

/// One sample's input gradient: `scale · (g − mean(g) − x̂ · mean(g · x̂))`.
// The per-channel inputs of batch norm's backward: a struct would only rename them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn input_grad_body(
    x: &[f32],
    dy: &[f32],
    plane: usize,
    mean: &[f32],
    a: &Affine,
    relu: bool,
    mean_g: &[f32],
    mean_gx: &[f32],
    dx: &mut [MaybeUninit<f32>],
) {
    for (c, ((dp, xp), gp)) in dx
        .chunks_exact_mut(plane)
        .zip(x.chunks_exact(plane))
        .zip(dy.chunks_exact(plane))
        .enumerate()
    {
        let (m, is, sc, sh, mg, mgx) = (
            mean[c],
            a.inv_std[c],
            a.scale[c],
            a.shift[c],
            mean_g[c],
            mean_gx[c],
        );
        for ((d, &v), &g) in dp.iter_mut().zip(xp).zip(gp) {
            let g = if relu && !passes(v * sc + sh) { 0.0 } else { g };
            d.write(sc * (g - mg - (v - m) * is * mgx));
        }
    }
}

multiversion! {
    fn input_grad(x: &[f32], dy: &[f32], plane: usize, mean: &[f32], a: &Affine, relu: bool, mean_g: &[f32], mean_gx: &[f32], dx: &mut [MaybeUninit<f32>]) = input_grad_body;
}

/// Sum per-sample blocks `[first_c…, second_c…]` (length `2 · channels`) in sample order, in f64.
fn sum_partials(parts: &[f32], channels: usize) -> (Vec<f64>, Vec<f64>) {
    let mut first = vec![0.0f64; channels];
    let mut second = vec![0.0f64; channels];
    for part in parts.chunks_exact(2 * channels) {
        for c in 0..channels {
            first[c] += part[c] as f64;
            second[c] += part[channels + c] as f64;
        }
    }
    (first, second)
}

/// Batch mean and biased variance per channel.
pub(crate) fn statistics(x: &[f32], s: &NormShape, simd: Simd) -> (Vec<f32>, Vec<f32>) {
    let c = s.channels;
    let mut parts = vec![0.0f32; s.batch * 2 * c];
    for_each_sample(&mut [(parts.as_mut_slice(), 2 * c)], 0, |b, outs, _| {
        let xb = &x[b * s.sample_len()..(b + 1) * s.sample_len()];
        plane_stats(simd, xb, s.plane, &mut *outs[0]);
    });
    // Chan's combination of equal-sized groups: M2 = Σ M2_b + plane · Σ (mean_b − mean)².
    let (sum_means, sum_m2) = sum_partials(&parts, c);
    let mean: Vec<f64> = sum_means.iter().map(|m| m / s.batch as f64).collect();
    let mut spread = vec![0.0f64; c];
    for part in parts.chunks_exact(2 * c) {
        for ch in 0..c {
            let d = part[ch] as f64 - mean[ch];
            spread[ch] += d * d;
        }
    }
    let var = (0..c)
        .map(|ch| ((sum_m2[ch] + s.plane as f64 * spread[ch]) / s.count()) as f32)
        .collect();
    (mean.iter().map(|&m| m as f32).collect(), var)
}

/// `activate(γ · (x − mean)/√(var + ε) + β)` with the batch's own statistics.
pub(crate) fn forward(
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    eps: f64,
    relu: bool,
    s: &NormShape,
    simd: Simd,
) -> NormForward {
    // Every output plane is written below only if there is one gamma and beta per channel.
    assert!(
        gamma.len() == s.channels
            && beta.len() == s.channels
            && x.len() == s.batch * s.sample_len()
    );
    let (mean, var) = statistics(x, s, simd);
    let a = Affine::new(gamma, beta, &mean, &var, eps);
    // Every element is written (one per input element).
    let y = collect_samples(s.batch, s.sample_len(), 0, |b, yb, _| {
        let xb = &x[b * s.sample_len()..(b + 1) * s.sample_len()];
        normalise(simd, xb, s.plane, &a.scale, &a.shift, relu, yb);
    });
    NormForward { y, mean, var }
}

/// Gradients of [`forward`] from the output gradient `dy`, given the statistics it returned.
// The inputs of batch norm's backward are these; a struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    mean: &[f32],
    var: &[f32],
    eps: f64,
    relu: bool,
    dy: &[f32],
    s: &NormShape,
    simd: Simd,
) -> NormGrads {
    let c = s.channels;
    // Every gradient plane is written below only if the per-channel inputs cover all channels.
    assert!(
        [gamma.len(), beta.len(), mean.len(), var.len()] == [c; 4]
            && x.len() == s.batch * s.sample_len()
            && dy.len() == x.len()
    );
    let a = Affine::new(gamma, beta, mean, var, eps);
    let mut parts = vec![0.0f32; s.batch * 2 * c];
    for_each_sample(&mut [(parts.as_mut_slice(), 2 * c)], 0, |b, outs, _| {
        let r = b * s.sample_len()..(b + 1) * s.sample_len();
        grad_sums(
            simd,
            &x[r.clone()],
            &dy[r],
            s.plane,
            mean,
            &a,
            relu,
            &mut *outs[0],
        );
    });
    let (sum_g, sum_gx) = sum_partials(&parts, c);
    let mean_g: Vec<f32> = sum_g.iter().map(|v| (v / s.count()) as f32).collect();
    let mean_gx: Vec<f32> = sum_gx.iter().map(|v| (v / s.count()) as f32).collect();
    // Every element is written (one per input element).
    let dx = collect_samples(s.batch, s.sample_len(), 0, |b, dxb, _| {
        let r = b * s.sample_len()..(b + 1) * s.sample_len();
        let (xb, dyb) = (&x[r.clone()], &dy[r]);
        input_grad(
            simd, xb, dyb, s.plane, mean, &a, relu, &mean_g, &mean_gx, dxb,
        );
    });
    NormGrads {
        x: dx,
        gamma: sum_gx.iter().map(|&v| v as f32).collect(),
        beta: sum_g.iter().map(|&v| v as f32).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{hashed_values, on_threads};

    /// Test data in [−1.5, 2.5): a mean away from zero, as batch norm inputs have.
    fn data(n: usize, seed: u32) -> Vec<f32> {
        hashed_values(n, seed)
            .iter()
            .map(|v| v * 4.0 + 0.5)
            .collect()
    }

    /// A test case: its shape, an input and an output gradient (data seeds `seed`, `seed + 1`).
    fn case(
        batch: usize,
        channels: usize,
        plane: usize,
        seed: u32,
    ) -> (NormShape, Vec<f32>, Vec<f32>) {
        let s = NormShape {
            batch,
            channels,
            plane,
        };
        let n = s.batch * s.sample_len();
        (s, data(n, seed), data(n, seed + 1))
    }

    /// Every vector path gives the same bits as the scalar one, forward and backward.
    #[test]
    fn every_vector_path_matches_the_scalar_one() {
        let (s, x, dy) = case(5, 3, 7 * 9, 1);
        let (gamma, beta) = (vec![0.5, -1.25, 2.0], vec![0.1, 0.0, -0.3]);
        let scalar = *Simd::available().last().unwrap();
        for relu in [false, true] {
            let want = forward(&x, &gamma, &beta, 1e-5, relu, &s, scalar);
            let want_g = backward(
                &x, &gamma, &beta, &want.mean, &want.var, 1e-5, relu, &dy, &s, scalar,
            );
            for simd in Simd::available() {
                let got = forward(&x, &gamma, &beta, 1e-5, relu, &s, simd);
                assert_eq!(got.y, want.y, "{} output", simd.name());
                assert_eq!(
                    (&got.mean, &got.var),
                    (&want.mean, &want.var),
                    "{}",
                    simd.name()
                );
                let g = backward(
                    &x, &gamma, &beta, &got.mean, &got.var, 1e-5, relu, &dy, &s, simd,
                );
                assert_eq!(g.x, want_g.x, "{} input grad", simd.name());
                assert_eq!(
                    (&g.gamma, &g.beta),
                    (&want_g.gamma, &want_g.beta),
                    "{}",
                    simd.name()
                );
            }
        }
    }

    /// One thread and three give the same bits (the partials are combined in sample order).
    #[test]
    fn same_bits_for_any_thread_count() {
        let (s, x, dy) = case(7, 4, 5 * 6, 5);
        let (gamma, beta) = (vec![1.5, 0.5, -1.0, 0.25], vec![0.0, 0.2, -0.1, 0.3]);
        let run = |threads: usize| {
            on_threads(threads, || {
                let simd = Simd::detect();
                let f = forward(&x, &gamma, &beta, 1e-5, true, &s, simd);
                let g = backward(
                    &x, &gamma, &beta, &f.mean, &f.var, 1e-5, true, &dy, &s, simd,
                );
                (f.y, f.mean, f.var, g.x, g.gamma, g.beta)
            })
        };
        assert_eq!(run(1), run(3));
    }

    /// The variance divides by n (burn's and the normalisation's), not n − 1.
    #[test]
    fn variance_is_the_population_one() {
        // Channel 0 holds 1, 2 | 3, 4 over two samples of a 2-value plane: mean 2.5, Σ(x−m)² = 5.
        let s = NormShape {
            batch: 2,
            channels: 1,
            plane: 2,
        };
        let simd = Simd::detect();
        let (mean, var) = statistics(&[1.0, 2.0, 3.0, 4.0], &s, simd);
        assert_eq!(mean, vec![2.5]);
        assert_eq!(var, vec![1.25]);
    }
}
