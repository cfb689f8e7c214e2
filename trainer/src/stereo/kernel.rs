//! The horizontal correlation's loops, per sample (see [`super::correlation`] for the definition).
//!
//! Every inner loop runs along a row (`x`), contiguous in all three buffers, so the compiler
//! vectorises it; the backward pass scatters into the sample's own gradient block only, so the
//! result does not depend on the thread count.

use crate::batch_parallel::for_each_sample;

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
    let mut out = vec![0.0f32; s.batch * s.output_len()];
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    for_each_sample(&mut [(&mut out, s.output_len())], 0, |n, blocks, _| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        let o = &mut blocks[0];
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
            for c in 0..s.channels {
                for y in 0..s.h {
                    let row = c * hw + y * w;
                    let l = &left[row + la..row + la + len];
                    let r = &right[row + rb..row + rb + len];
                    let dst = &mut o[k * hw + y * w + cols.start..k * hw + y * w + cols.end];
                    for ((o, l), r) in dst.iter_mut().zip(l).zip(r) {
                        *o += l * r;
                    }
                }
            }
        }
        o.iter_mut().for_each(|v| *v *= scale);
    });
    out
}

/// The input gradient from the output gradient `dy` (same layout as [`forward`]'s output).
pub(crate) fn backward(x: &[f32], dy: &[f32], s: &CorrShape) -> Vec<f32> {
    let mut dx = vec![0.0f32; s.batch * s.input_len()];
    let (hw, w, scale) = (s.h * s.w, s.w, 1.0 / s.channels as f32);
    for_each_sample(&mut [(&mut dx, s.input_len())], 0, |n, blocks, _| {
        let input = &x[n * s.input_len()..(n + 1) * s.input_len()];
        let (left, right) = input.split_at(s.view_len());
        let g = &dy[n * s.output_len()..(n + 1) * s.output_len()];
        let (dleft, dright) = blocks[0].split_at_mut(s.view_len());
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
            for y in 0..s.h {
                let gr = &g[k * hw + y * w + cols.start..k * hw + y * w + cols.end];
                for c in 0..s.channels {
                    let row = c * hw + y * w;
                    let (l, r) = (
                        &left[row + la..row + la + len],
                        &right[row + rb..row + rb + len],
                    );
                    let dl = &mut dleft[row + la..row + la + len];
                    for ((dl, g), r) in dl.iter_mut().zip(gr).zip(r) {
                        *dl += g * r * scale;
                    }
                    let dr = &mut dright[row + rb..row + rb + len];
                    for ((dr, g), l) in dr.iter_mut().zip(gr).zip(l) {
                        *dr += g * l * scale;
                    }
                }
            }
        }
    });
    dx
}
