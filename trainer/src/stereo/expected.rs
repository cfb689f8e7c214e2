//! The forward pass of [`super::expected_shift`] for inference, in one pass per sample.
//!
//! Why: built from tensor ops the layer is a product, a softmax (its max, exponentials, sum
//! and division), a product with the positions, a channel sum and a concatenation — eight
//! passes over the `S × H × W` cost volume and a copy of it. A profile of `eval` with the
//! default network put ~15 % of the time there (the exponentials themselves ~4 %). Without an
//! autodiff graph to feed, one loop per sample can copy the shift channels into the output and
//! accumulate the softmax's sums per pixel as it goes. Training keeps the tensor-op version
//! (its gradient comes from autodiff).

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
            // Per pixel: the largest k·x (so no exponential overflows), then Σ e and
            // Σ e · position, shift by shift so the inner loops run along contiguous rows.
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
                for (((acc, wacc), &m), &v) in sum.iter_mut().zip(&mut weighted).zip(&max).zip(row)
                {
                    let e = (k * v - m).exp();
                    *acc += e;
                    *wacc += e * position;
                }
            }
            for ((e, acc), wacc) in expected.iter_mut().zip(&sum).zip(&weighted) {
                *e = wacc / acc;
            }
        });
    out
}
