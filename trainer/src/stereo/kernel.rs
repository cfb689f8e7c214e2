//! The horizontal correlation's loops, per sample (see [`super::correlation`] for the definition).
//!
//! Every inner loop runs along a row (`x`), contiguous in all three buffers, so the compiler
//! vectorises it (built for each vector width, [`crate::simd`]); the loops go row by row so that
//! one row's data of every channel and shift stays in cache. Samples run in parallel and the
//! backward pass writes into the sample's own gradient block only, so the result does not depend
//! on the thread count.

use std::mem::MaybeUninit;

use crate::batch_parallel::collect_samples;
use crate::simd::{Simd, multiversion};

/// Sizes of one correlation: input `batch × 2·channels × h × w`, shifts `min..=max`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CorrShape {
    pub batch: usize,
    /// Channels of one view (the input has twice as many).
    pub channels: usize,
    pub h: usize,
    pub w: usize,
    pub min_shift: i64,
    pub max_shift: i64,
}

impl CorrShape {
    /// Number of output channels (one per shift).
    pub fn shifts(&self) -> usize {
        (self.max_shift - self.min_shift + 1) as usize
    }

    fn view_len(&self) -> usize {
        self.channels * self.h * self.w
    }

    /// Per-sample input length (both views).
    pub fn input_len(&self) -> usize {
        2 * self.view_len()
    }

    /// Per-sample output length.
    pub fn output_len(&self) -> usize {
        self.shifts() * self.h * self.w
    }
}

/// Columns summed together in registers by the forward pass: four 16-float vectors (AVX-512;
/// eight with AVX2), so four independent sums hide the latency of the additions (with one
/// 16-column block the pass waited on a single chain of additions).
const BLOCK: usize = 64;

/// Columns summed together by the backward pass, which keeps two sums per column (`dL`, `dR`).
const BACK_BLOCK: usize = 32;

impl CorrShape {
    /// Zero columns on each side of a padded row: every shift's offsets (`a`, `b` and `d`
    /// itself, at most `max(|min|, |max|)`) stay inside it.
    fn pad(&self) -> usize {
        self.min_shift
            .unsigned_abs()
            .max(self.max_shift.unsigned_abs()) as usize
            + 1
    }
    /// Output columns computed per row: a whole number of blocks (of both passes' sizes).
    fn block_w(&self) -> usize {
        self.w.div_ceil(BLOCK) * BLOCK
    }
    /// Length of one padded row.
    fn padded_w(&self) -> usize {
        self.block_w() + 2 * self.pad()
    }
}

/// Copy row `y` of each of the `rows.len() / pw` planes of `src` (`plane` = h·w apart) into
/// `rows`, each padded with zeros to `pw` columns, `pad` of them on the left.
#[inline(always)]
fn pad_rows(
    src: &[f32],
    plane: usize,
    y: usize,
    w: usize,
    pad: usize,
    pw: usize,
    rows: &mut [f32],
) {
    for (c, row) in rows.chunks_exact_mut(pw).enumerate() {
        let start = c * plane + y * w;
        row[..pad].fill(0.0);
        row[pad..pad + w].copy_from_slice(&src[start..start + w]);
        row[pad + w..].fill(0.0);
    }
}

/// `out[k, y, x] = (1/C) Σ_c L[c, y, x + a] · R[c, y, x − b]` for every sample, zero where a
/// column falls outside the map.
pub(crate) fn forward(x: &[f32], s: &CorrShape) -> Vec<f32> {
    let simd = Simd::detect();
    let scratch = 2 * s.channels * s.padded_w();
    // Every element is written: all columns of every shift and row.
    collect_samples(s.batch, s.output_len(), scratch, |n, o, scratch| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        forward_sample(simd, left, right, s, o, scratch);
    })
}

multiversion! {
    fn forward_sample(left: &[f32], right: &[f32], s: &CorrShape, o: &mut [MaybeUninit<f32>], scratch: &mut [f32]) = forward_sample_body;
}

/// One sample's correlation, row by row. Row `y` of every channel of both views is first copied
/// into zero-padded rows (`scratch`), so every shift reads whole blocks, the terms
/// outside the map being products with a zero: no per-shift edge loops (they were the slow part:
/// a scalar tail of up to 15 columns per shift and channel). Each 64-column block's channel
/// sums are accumulated in registers, in channel order.
#[inline(always)]
fn forward_sample_body(
    left: &[f32],
    right: &[f32],
    s: &CorrShape,
    o: &mut [MaybeUninit<f32>],
    scratch: &mut [f32],
) {
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    let (pad, pw) = (s.pad(), s.padded_w());
    let (lp, rest) = scratch.split_at_mut(s.channels * pw);
    let rp = &mut rest[..s.channels * pw];
    for y in 0..s.h {
        pad_rows(left, hw, y, w, pad, pw, lp);
        pad_rows(right, hw, y, w, pad, pw, rp);
        for (k, d) in (s.min_shift..=s.max_shift).enumerate() {
            let b = d.div_euclid(2);
            let a = d - b;
            let (lo, ro) = ((pad as i64 + a) as usize, (pad as i64 - b) as usize);
            let dst = &mut o[k * hw + y * w..k * hw + (y + 1) * w];
            for x0 in (0..w).step_by(BLOCK) {
                let mut acc = [0.0f32; BLOCK];
                for (lrow, rrow) in lp.chunks_exact(pw).zip(rp.chunks_exact(pw)) {
                    let l = &lrow[lo + x0..lo + x0 + BLOCK];
                    let r = &rrow[ro + x0..ro + x0 + BLOCK];
                    for ((acc, l), r) in acc.iter_mut().zip(l).zip(r) {
                        *acc += l * r;
                    }
                }
                let n = BLOCK.min(w - x0);
                for (d, acc) in dst[x0..x0 + n].iter_mut().zip(acc) {
                    d.write(acc * scale);
                }
            }
        }
    }
}

/// The input gradient from the output gradient `dy` (same layout as [`forward`]'s output).
pub(crate) fn backward(x: &[f32], dy: &[f32], s: &CorrShape) -> Vec<f32> {
    let simd = Simd::detect();
    let scratch = (2 * s.channels + s.shifts()) * s.padded_w();
    // Every element is written: all columns of every channel and row of both views.
    collect_samples(s.batch, s.input_len(), scratch, |n, dx, scratch| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        let g = &dy[n * s.output_len()..(n + 1) * s.output_len()];
        let (dleft, dright) = dx.split_at_mut(s.view_len());
        backward_sample(simd, left, right, g, s, dleft, dright, scratch);
    })
}

multiversion! {
    fn backward_sample(left: &[f32], right: &[f32], g: &[f32], s: &CorrShape, dleft: &mut [MaybeUninit<f32>], dright: &mut [MaybeUninit<f32>], scratch: &mut [f32]) = backward_sample_body;
}

/// One sample's input gradient, row by row, gathered rather than scattered: with `x' = x + a`,
/// `dL[c, y, x'] = (1/C) Σ_d g[d, y, x' − a] · R[c, y, x' − d]` and with `x'' = x − b`,
/// `dR[c, y, x''] = (1/C) Σ_d g[d, y, x'' + b] · L[c, y, x'' + d]`. Row `y` of the gradient of
/// every shift and of both views' channels is copied into zero-padded rows first, so each
/// 32-column block of `dL` / `dR` sums over the shifts in registers, in shift order, and is
/// written once.
// The two views, their gradients, the output gradient and the scratch: a struct would only
// rename them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn backward_sample_body(
    left: &[f32],
    right: &[f32],
    g: &[f32],
    s: &CorrShape,
    dleft: &mut [MaybeUninit<f32>],
    dright: &mut [MaybeUninit<f32>],
    scratch: &mut [f32],
) {
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    let (pad, pw) = (s.pad(), s.padded_w());
    let (lp, rest) = scratch.split_at_mut(s.channels * pw);
    let (rp, rest) = rest.split_at_mut(s.channels * pw);
    let gp = &mut rest[..s.shifts() * pw];
    // Per shift: where its gradient row is read for dL and for dR, and where R and L are.
    let offsets: Vec<(usize, usize, usize, usize)> = (s.min_shift..=s.max_shift)
        .map(|d| {
            let b = d.div_euclid(2);
            let a = d - b;
            let p = pad as i64;
            (
                (p - a) as usize,
                (p - d) as usize,
                (p + b) as usize,
                (p + d) as usize,
            )
        })
        .collect();
    for y in 0..s.h {
        pad_rows(left, hw, y, w, pad, pw, lp);
        pad_rows(right, hw, y, w, pad, pw, rp);
        pad_rows(g, hw, y, w, pad, pw, gp);
        for c in 0..s.channels {
            let (lrow, rrow) = (&lp[c * pw..(c + 1) * pw], &rp[c * pw..(c + 1) * pw]);
            let out = c * hw + y * w;
            for x0 in (0..w).step_by(BACK_BLOCK) {
                let mut acc_l = [0.0f32; BACK_BLOCK];
                let mut acc_r = [0.0f32; BACK_BLOCK];
                for (grow, &(gl, ro, gr, lo)) in gp.chunks_exact(pw).zip(&offsets) {
                    let (g1, r) = (
                        &grow[gl + x0..gl + x0 + BACK_BLOCK],
                        &rrow[ro + x0..ro + x0 + BACK_BLOCK],
                    );
                    for ((acc, g), r) in acc_l.iter_mut().zip(g1).zip(r) {
                        *acc += g * r;
                    }
                    let (g2, l) = (
                        &grow[gr + x0..gr + x0 + BACK_BLOCK],
                        &lrow[lo + x0..lo + x0 + BACK_BLOCK],
                    );
                    for ((acc, g), l) in acc_r.iter_mut().zip(g2).zip(l) {
                        *acc += g * l;
                    }
                }
                let n = BACK_BLOCK.min(w - x0);
                for (d, acc) in dleft[out + x0..out + x0 + n].iter_mut().zip(acc_l) {
                    d.write(acc * scale);
                }
                for (d, acc) in dright[out + x0..out + x0 + n].iter_mut().zip(acc_r) {
                    d.write(acc * scale);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{hashed_values as data, on_threads};

    /// Every vector path gives the scalar path's bits, forward and backward, on a map wider than
    /// one block of either pass (so several blocks and a partial last one run).
    #[test]
    fn every_vector_path_matches_the_scalar_one() {
        let s = CorrShape {
            batch: 1,
            channels: 3,
            h: 2,
            w: 70,
            min_shift: -5,
            max_shift: 9,
        };
        let x = data(s.input_len(), 3);
        let g = data(s.output_len(), 4);
        let (left, right) = x.split_at(s.input_len() / 2);
        let run = |simd: Simd| {
            // NaN everywhere beforehand: an element left unwritten, or a pad not cleared,
            // shows.
            let mut scratch = vec![f32::NAN; (2 * s.channels + s.shifts()) * s.padded_w()];
            let mut o = vec![MaybeUninit::new(f32::NAN); s.output_len()];
            forward_sample(simd, left, right, &s, &mut o, &mut scratch);
            let mut dx = vec![MaybeUninit::new(f32::NAN); s.input_len()];
            let (dl, dr) = dx.split_at_mut(s.input_len() / 2);
            backward_sample(simd, left, right, &g, &s, dl, dr, &mut scratch);
            // SAFETY: both were created initialised (NaN) and then overwritten.
            let init = |v: Vec<MaybeUninit<f32>>| -> Vec<f32> {
                v.into_iter().map(|e| unsafe { e.assume_init() }).collect()
            };
            (init(o), init(dx))
        };
        let want = run(*Simd::available().last().unwrap());
        assert!(want.0.iter().any(|&v| v != 0.0) && want.1.iter().any(|&v| v != 0.0));
        assert!(want.0.iter().chain(&want.1).all(|v| v.is_finite()));
        for simd in Simd::available() {
            assert_eq!(run(simd), want, "{}", simd.name());
        }
    }

    /// One thread and three give the same bits.
    #[test]
    fn same_bits_for_any_thread_count() {
        let s = CorrShape {
            batch: 5,
            channels: 2,
            h: 3,
            w: 20,
            min_shift: -4,
            max_shift: 6,
        };
        let x = data(s.batch * s.input_len(), 7);
        let g = data(s.batch * s.output_len(), 8);
        let run = |threads: usize| on_threads(threads, || (forward(&x, &s), backward(&x, &g, &s)));
        assert_eq!(run(1), run(3));
    }
}
