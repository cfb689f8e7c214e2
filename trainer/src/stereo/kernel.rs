//! The horizontal correlation's loops, per sample (see [`super::correlation`] for the definition).
//!
//! Every inner loop runs along a row (`x`), contiguous in all three buffers, so the compiler
//! vectorises it (built for each vector width, [`crate::simd`]); the loops go row by row so that
//! one row's data of every channel and shift stays in cache. Samples run in parallel and the
//! backward pass writes into the sample's own gradient block only, so the result does not depend
//! on the thread count.

use crate::batch_parallel::for_each_sample;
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

/// For shift `d`: the view-1 offset `a = ⌈d/2⌉`, the view-2 offset `b = ⌊d/2⌋` and the range of
/// output columns `x` for which both `x + a` and `x − b` are inside `0..w`.
pub(crate) fn offsets(d: i64, w: usize) -> (i64, i64, std::ops::Range<usize>) {
    let b = d.div_euclid(2);
    let a = d - b;
    let w = w as i64;
    let lo = 0.max(-a).max(b);
    let hi = w.min(w - a).min(w + b);
    let range = if hi > lo {
        lo as usize..hi as usize
    } else {
        0..0
    };
    (a, b, range)
}

/// `out[k, y, x] = (1/C) Σ_c L[c, y, x + a] · R[c, y, x − b]` for every sample, zero where a
/// column falls outside the map.
pub(crate) fn forward(x: &[f32], s: &CorrShape) -> Vec<f32> {
    let simd = Simd::detect();
    let mut out = vec![0.0f32; s.batch * s.output_len()];
    for_each_sample(&mut [(&mut out, s.output_len())], 0, |n, blocks, _| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        forward_sample(simd, left, right, s, &mut *blocks[0]);
    });
    out
}

multiversion! {
    fn forward_sample(left: &[f32], right: &[f32], s: &CorrShape, o: &mut [f32]) = forward_sample_body;
}

/// Columns summed together in registers by [`forward_sample_body`].
const BLOCK: usize = 16;

/// One sample's correlation, row by row: for a row `y` the two views' rows of every channel
/// (2·C·w values) and the output rows of every shift stay in the L1/L2 cache, and for each
/// block of 16 columns the channel sum is accumulated in registers (before, each shift swept the
/// whole sample's input again).
#[inline(always)]
fn forward_sample_body(left: &[f32], right: &[f32], s: &CorrShape, o: &mut [f32]) {
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    for y in 0..s.h {
        for (k, d) in (s.min_shift..=s.max_shift).enumerate() {
            let (a, b, cols) = offsets(d, w);
            let len = cols.len();
            if len == 0 {
                continue;
            }
            let (la, rb) = (
                y * w + (cols.start as i64 + a) as usize,
                y * w + (cols.start as i64 - b) as usize,
            );
            let dst = &mut o[k * hw + y * w + cols.start..k * hw + y * w + cols.end];
            let mut x0 = 0;
            while x0 + BLOCK <= len {
                let mut acc = [0.0f32; BLOCK];
                for c in 0..s.channels {
                    let l = &left[c * hw + la + x0..c * hw + la + x0 + BLOCK];
                    let r = &right[c * hw + rb + x0..c * hw + rb + x0 + BLOCK];
                    for ((acc, l), r) in acc.iter_mut().zip(l).zip(r) {
                        *acc += l * r;
                    }
                }
                for (d, acc) in dst[x0..x0 + BLOCK].iter_mut().zip(acc) {
                    *d = acc * scale;
                }
                x0 += BLOCK;
            }
            if x0 < len {
                let tail = &mut dst[x0..];
                tail.fill(0.0);
                for c in 0..s.channels {
                    let l = &left[c * hw + la + x0..c * hw + la + len];
                    let r = &right[c * hw + rb + x0..c * hw + rb + len];
                    for ((t, l), r) in tail.iter_mut().zip(l).zip(r) {
                        *t += l * r;
                    }
                }
                for t in tail.iter_mut() {
                    *t *= scale;
                }
            }
        }
    }
}

/// The input gradient from the output gradient `dy` (same layout as [`forward`]'s output).
pub(crate) fn backward(x: &[f32], dy: &[f32], s: &CorrShape) -> Vec<f32> {
    let simd = Simd::detect();
    let mut dx = vec![0.0f32; s.batch * s.input_len()];
    for_each_sample(&mut [(&mut dx, s.input_len())], 0, |n, blocks, _| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        let g = &dy[n * s.output_len()..(n + 1) * s.output_len()];
        let (dleft, dright) = blocks[0].split_at_mut(s.view_len());
        backward_sample(simd, left, right, g, s, dleft, dright);
    });
    dx
}

multiversion! {
    fn backward_sample(left: &[f32], right: &[f32], g: &[f32], s: &CorrShape, dleft: &mut [f32], dright: &mut [f32]) = backward_sample_body;
}

/// One sample's input gradient, row by row and channel by channel: the gradient rows of every
/// shift at row `y` stay in cache while each channel's two gradient rows (zero on entry)
/// collect their terms from all shifts; the `1/C` is applied once at the end of each row.
#[inline(always)]
fn backward_sample_body(
    left: &[f32],
    right: &[f32],
    g: &[f32],
    s: &CorrShape,
    dleft: &mut [f32],
    dright: &mut [f32],
) {
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    for y in 0..s.h {
        for c in 0..s.channels {
            let row = c * hw + y * w;
            let (l, r) = (&left[row..row + w], &right[row..row + w]);
            let dl = &mut dleft[row..row + w];
            let dr = &mut dright[row..row + w];
            for (k, d) in (s.min_shift..=s.max_shift).enumerate() {
                let (a, b, cols) = offsets(d, w);
                if cols.is_empty() {
                    continue;
                }
                let (la, rb) = (
                    (cols.start as i64 + a) as usize,
                    (cols.start as i64 - b) as usize,
                );
                let len = cols.len();
                let gr = &g[k * hw + y * w + cols.start..k * hw + y * w + cols.end];
                for ((dl, g), r) in dl[la..la + len].iter_mut().zip(gr).zip(&r[rb..rb + len]) {
                    *dl += g * r;
                }
                for ((dr, g), l) in dr[rb..rb + len].iter_mut().zip(gr).zip(&l[la..la + len]) {
                    *dr += g * l;
                }
            }
            for v in dl.iter_mut().chain(dr.iter_mut()) {
                *v *= scale;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u32) -> Vec<f32> {
        (0..n as u32)
            .map(|i| {
                let h = (i ^ seed.wrapping_mul(0x632B_E5AB)).wrapping_mul(0x9E37_79B1);
                ((h ^ (h >> 15)) >> 8) as f32 / (1u32 << 24) as f32 - 0.5
            })
            .collect()
    }

    /// Every vector path gives the scalar path's bits, forward and backward, on a map wider than
    /// one 16-column block (so both the block loop and the tail run).
    #[test]
    fn every_vector_path_matches_the_scalar_one() {
        let s = CorrShape {
            batch: 1,
            channels: 3,
            h: 2,
            w: 37,
            min_shift: -5,
            max_shift: 9,
        };
        let x = data(s.input_len(), 3);
        let g = data(s.output_len(), 4);
        let (left, right) = x.split_at(s.input_len() / 2);
        let run = |simd: Simd| {
            let mut o = vec![0.0f32; s.output_len()];
            forward_sample(simd, left, right, &s, &mut o);
            let mut dx = vec![0.0f32; s.input_len()];
            let (dl, dr) = dx.split_at_mut(s.input_len() / 2);
            backward_sample(simd, left, right, &g, &s, dl, dr);
            (o, dx)
        };
        let want = run(*Simd::available().last().unwrap());
        assert!(want.0.iter().any(|&v| v != 0.0) && want.1.iter().any(|&v| v != 0.0));
        for simd in Simd::available() {
            assert_eq!(run(simd), want, "{}", simd.name());
        }
    }
}
