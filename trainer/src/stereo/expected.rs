//! The forward and backward passes of [`super::expected_shift`], each in one loop per sample
//! spread over the cores.
//!
//! Why: built from tensor ops the layer is a product, a softmax (its max, exponentials, sum
//! and division), a product with the positions, a channel sum and a concatenation — eight
//! passes over the `S × H × W` cost volume and a copy of it, each on one core. A profile of
//! `eval` with the default network put ~15 % of the time there (the exponentials themselves
//! ~4 %); in training, with autodiff's passes for the gradient on top, the exponentials alone
//! were ~4 % of a step's CPU time and ran on the main thread while the pool's threads waited.
//! One loop per sample copies the shift channels into the output and accumulates the
//! softmax's sums per pixel as it goes; the backward recomputes the softmax the same way
//! instead of keeping it (one more pass over the volume, no extra `S × H × W` buffer).

use rayon::prelude::*;

/// `xs`: `batch × shifts × pixels` values (row-major); returns `batch × (shifts + 1) × pixels`:
/// the shift channels unchanged, then per pixel `Σ_s softmax(k·x)_s · s/(shifts − 1)`.
pub(super) fn forward(xs: &[f32], k: f32, shifts: usize, pixels: usize) -> Vec<f32> {
    let per_in = shifts * pixels;
    let per_out = (shifts + 1) * pixels;
    let batch = xs.len().checked_div(per_in).unwrap_or(0);
    let mut out = vec![0.0f32; batch * per_out];
    if pixels == 0 || shifts == 0 {
        // An empty map (no planned network makes one): nothing to compute, and `chunks_exact`
        // below needs a non-zero length.
        return out;
    }
    let step = 1.0 / shifts.saturating_sub(1).max(1) as f32;
    out.par_chunks_mut(per_out.max(1))
        .zip(xs.par_chunks(per_in.max(1)))
        .for_each(|(o, x)| {
            let (copy, expected) = o.split_at_mut(per_in);
            copy.copy_from_slice(x);
            let soft = pixel_softmax(x, k, pixels, step);
            expected.copy_from_slice(&soft.expected);
        });
    out
}

/// Per pixel of one sample's `shifts × pixels` volume: the largest `k·x` (subtracted before
/// exponentiating, so no exponential overflows), the softmax's denominator `Σ e` and the
/// expected position `Σ e · position / Σ e`, shift by shift so the inner loops run along
/// contiguous rows.
struct PixelSoftmax {
    max: Vec<f32>,
    sum: Vec<f32>,
    expected: Vec<f32>,
}

fn pixel_softmax(x: &[f32], k: f32, pixels: usize, step: f32) -> PixelSoftmax {
    let mut max = vec![f32::NEG_INFINITY; pixels];
    for row in x.chunks_exact(pixels) {
        for (m, &v) in max.iter_mut().zip(row) {
            *m = m.max(k * v);
        }
    }
    let mut sum = vec![0.0f32; pixels];
    let mut weighted = vec![0.0f32; pixels];
    for (s, row) in x.chunks_exact(pixels).enumerate() {
        let position = s as f32 * step;
        for (((acc, wacc), &m), &v) in sum.iter_mut().zip(&mut weighted).zip(&max).zip(row) {
            let e = (k * v - m).exp();
            *acc += e;
            *wacc += e * position;
        }
    }
    let expected = weighted.iter().zip(&sum).map(|(w, s)| w / s).collect();
    PixelSoftmax { max, sum, expected }
}

/// Gradients of [`forward`] given the output gradient `dy` (`batch × (shifts + 1) ×
/// pixels`): the input's (`batch × shifts × pixels`) and the sharpness's. With `p =
/// softmax(k·x)` and `e = Σ p_s · position_s` per pixel, `∂e/∂x_s = k · p_s · (position_s −
/// e)` and `∂e/∂k = Σ_s p_s · x_s · (position_s − e)`. The sharpness's gradient is summed
/// per sample, then over the samples in order, so it does not depend on the thread count.
pub(super) fn backward(
    xs: &[f32],
    k: f32,
    shifts: usize,
    pixels: usize,
    dy: &[f32],
) -> (Vec<f32>, f32) {
    let per_in = shifts * pixels;
    let per_out = (shifts + 1) * pixels;
    let batch = xs.len().checked_div(per_in).unwrap_or(0);
    let mut dx = vec![0.0f32; batch * per_in];
    if pixels == 0 || shifts == 0 {
        return (dx, 0.0);
    }
    let step = 1.0 / shifts.saturating_sub(1).max(1) as f32;
    let mut dk_parts = vec![0.0f64; batch];
    dx.par_chunks_mut(per_in)
        .zip(dk_parts.par_iter_mut())
        .zip(xs.par_chunks(per_in).zip(dy.par_chunks(per_out)))
        .for_each(|((dxb, dkb), (x, g))| {
            let soft = pixel_softmax(x, k, pixels, step);
            let (g_shifts, g_expected) = g.split_at(per_in);
            let mut dk_pixels = vec![0.0f32; pixels];
            let rows = x.chunks_exact(pixels).zip(g_shifts.chunks_exact(pixels));
            for (s, ((row, g_row), dx_row)) in rows.zip(dxb.chunks_exact_mut(pixels)).enumerate() {
                let position = s as f32 * step;
                for i in 0..pixels {
                    let p = (k * row[i] - soft.max[i]).exp() / soft.sum[i];
                    let t = g_expected[i] * p * (position - soft.expected[i]);
                    dx_row[i] = g_row[i] + k * t;
                    dk_pixels[i] += t * row[i];
                }
            }
            *dkb = dk_pixels.iter().map(|&v| v as f64).sum();
        });
    (dx, dk_parts.iter().sum::<f64>() as f32)
}
