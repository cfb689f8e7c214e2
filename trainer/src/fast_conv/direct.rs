//! Direct (no im2col) stride-1 convolution of one sample on the AVX2 path: the forward and
//! the input gradient ([`DirectConv`]: each output row in tiles of [`TILE_CHANNELS`] output
//! channels × [`TILE_PIXELS`] columns held in registers, summed over every input channel and
//! kernel tap straight from a zero-padded copy of the input) and the weight gradient
//! ([`DirectWeightGrad`]: per input channel and kernel row, a few output channels × every
//! kernel column of vector accumulators run over all output positions).
//!
//! Why (measured on the 2-core AVX2 machine, batch 20–40, best of 12 interleaved runs per
//! layer): the im2col + gemm forward wrote a `k × hw` patch matrix per sample and had gemm
//! pack it again, and the backward built a `hw × k` patch-row matrix (2 MiB for a 32-channel
//! 3×3 layer at 28×64, four times the core's L2) and scattered `Wᵀ · dy` back with col2im. On
//! the default network's 16- and 32-channel 3×3 layers that held the forward to 60–110
//! GFLOP/s, where PyTorch's direct convolution ran them at 120–145. Here the input rows a tile
//! reads stay in L1 and nothing is copied but the padded input. The input gradient is the
//! forward operation again: a correlation of the output gradient with the kernels turned by
//! 180° and the channels swapped, padding `k − 1 − pad`.
//!
//! Only the AVX2 path takes it ([`applies`]; it is written with AVX2 + FMA intrinsics): on
//! AVX-512 machines gemm's 512-bit kernels run the im2col path and this tiling was not
//! measured there; the scalar path keeps gemm too. Each value is a fixed sequence of fused
//! multiply-adds (forward: `bias`, then input channel, kernel row, kernel column; weight
//! gradient: 8 lanes over the output positions in order, then the lanes in a fixed order), so
//! it does not depend on the tile a value falls in or on the thread that computed it.

use std::mem::MaybeUninit;

use super::kernel::ConvShape;
use crate::simd::{Level, Simd};

/// Output channels per register tile.
const TILE_CHANNELS: usize = 4;
/// Output columns per register tile (two 8-lane AVX2 vectors per channel).
const TILE_PIXELS: usize = 16;

/// Whether the direct kernel computes this convolution on this CPU path: the AVX2 path, output
/// rows at least one tile wide (narrower maps would waste most of each tile) and a kernel
/// larger than 1×1 (a 1×1 convolution needs no patch matrix, and its input gradient was
/// ~15 % faster through gemm).
pub(super) fn applies(s: &ConvShape, simd: Simd) -> bool {
    cfg!(target_arch = "x86_64")
        && simd.level() == Level::Avx2
        && s.ow() >= TILE_PIXELS
        && s.kh * s.kw > 1
        && s.cout > 0
        && s.cin > 0
}

/// A convolution prepared for the direct kernel: its geometry and its weights in tile order.
/// Only made where [`applies`] holds, so holding one proves the CPU has AVX2 and FMA.
#[derive(Debug)]
pub(super) struct DirectConv {
    plan: Plan,
    /// `[channel block][input channel][ky][kx][TILE_CHANNELS]`, zeros past the last channel.
    weights: Vec<f32>,
    /// One per output channel, or empty for none.
    bias: Vec<f32>,
    relu: bool,
    /// Offset in the padded input of kernel row `ky` of input channel `ci` for output row 0,
    /// at `ci · kh + ky`.
    row_offsets: Vec<usize>,
}

impl DirectConv {
    /// `conv(x, weight) + bias` of shape `s` (weights `cout × cin × kh × kw`, burn's layout),
    /// `max(·, 0)` when `relu`; `None` where the direct kernel does not apply.
    pub(super) fn forward(
        s: &ConvShape,
        weight: &[f32],
        bias: &[f32],
        relu: bool,
        simd: Simd,
    ) -> Option<DirectConv> {
        let taps = s.kh * s.kw;
        let tiled = tile(s.cout, s.cin, taps, |co, ci, t| {
            weight[(co * s.cin + ci) * taps + t]
        });
        DirectConv::new(s, tiled, bias.to_vec(), relu, simd)
    }

    /// The input gradient of the convolution `s` as a convolution of its output gradient:
    /// `cout` channels of `oh × ow` in, `cin` channels of `h × w` out, each kernel turned by
    /// 180°, padding `k − 1 − pad`; `None` where that padding would be negative or the direct
    /// kernel does not apply.
    pub(super) fn input_gradient(s: &ConvShape, weight: &[f32], simd: Simd) -> Option<DirectConv> {
        let g = input_gradient_shape(s)?;
        let taps = s.kh * s.kw;
        let tiled = tile(s.cin, s.cout, taps, |ci, co, t| {
            weight[(co * s.cin + ci) * taps + (taps - 1 - t)]
        });
        DirectConv::new(&g, tiled, Vec::new(), false, simd)
    }

    fn new(
        s: &ConvShape,
        weights: Vec<f32>,
        bias: Vec<f32>,
        relu: bool,
        simd: Simd,
    ) -> Option<DirectConv> {
        if !applies(s, simd) {
            return None;
        }
        let plan = Plan::new(s);
        let row_offsets = (0..plan.cin)
            .flat_map(|ci| (0..plan.kh).map(move |ky| (ci * plan.hp + ky) * plan.wp))
            .collect();
        Some(DirectConv {
            plan,
            weights,
            bias,
            relu,
            row_offsets,
        })
    }

    /// Floats of scratch one sample needs (its padded input).
    pub(super) fn scratch_len(&self) -> usize {
        self.plan.cin * self.plan.hp * self.plan.wp
    }

    /// Floats of one sample's output.
    pub(super) fn out_len(&self) -> usize {
        self.plan.cout * self.plan.oh * self.plan.ow
    }

    /// One sample: `x` (`cin × h × w`) in, every element of `out` (`cout × oh × ow`)
    /// written; `padded` is scratch of [`DirectConv::scratch_len`] floats.
    pub(super) fn sample(&self, x: &[f32], padded: &mut [f32], out: &mut [MaybeUninit<f32>]) {
        let padded = &mut padded[..self.scratch_len()];
        pad_input(&self.plan, x, padded);
        #[cfg(target_arch = "x86_64")]
        {
            let row = match self.plan.kw {
                3 => conv_row_avx2::<3>,
                5 => conv_row_avx2::<5>,
                _ => conv_row_avx2::<0>,
            };
            for oy in 0..self.plan.oh {
                // SAFETY: a `DirectConv` exists only where the CPU has AVX2 and FMA
                // (`applies`); `padded` is laid out as its plan says.
                unsafe { row(self, padded, oy, out) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = out;
    }
}

/// The geometry of one sample's padded input and output.
#[derive(Debug, Clone, Copy)]
struct Plan {
    cin: usize,
    cout: usize,
    kw: usize,
    kh: usize,
    oh: usize,
    ow: usize,
    /// Rows of the padded input (`h + 2·pad_h`).
    hp: usize,
    /// Columns of the padded input: every tile's reach (`⌈ow / TILE_PIXELS⌉·TILE_PIXELS +
    /// kw − 1`), zeros beyond the input's right padding.
    wp: usize,
    pad_h: usize,
    pad_w: usize,
    h: usize,
    w: usize,
}

impl Plan {
    fn new(s: &ConvShape) -> Plan {
        let ow = s.ow();
        Plan {
            cin: s.cin,
            cout: s.cout,
            kh: s.kh,
            kw: s.kw,
            oh: s.oh(),
            ow,
            hp: s.h + 2 * s.pad_h,
            wp: ow.div_ceil(TILE_PIXELS) * TILE_PIXELS + s.kw - 1,
            pad_h: s.pad_h,
            pad_w: s.pad_w,
            h: s.h,
            w: s.w,
        }
    }
}

/// `weights` regrouped for the tiles: `w(out, in, tap)` at `[out / TILE_CHANNELS][in][tap][out
/// % TILE_CHANNELS]`, zeros for the lanes past `outs`.
fn tile(outs: usize, ins: usize, taps: usize, w: impl Fn(usize, usize, usize) -> f32) -> Vec<f32> {
    let blocks = outs.div_ceil(TILE_CHANNELS);
    let mut packed = vec![0.0f32; blocks * ins * taps * TILE_CHANNELS];
    for (i, v) in packed.iter_mut().enumerate() {
        let lane = i % TILE_CHANNELS;
        let t = (i / TILE_CHANNELS) % taps;
        let input = (i / (TILE_CHANNELS * taps)) % ins;
        let out = (i / (TILE_CHANNELS * taps * ins)) * TILE_CHANNELS + lane;
        if out < outs {
            *v = w(out, input, t);
        }
    }
    packed
}

/// The shape of the input gradient's convolution (see [`DirectConv::input_gradient`]).
fn input_gradient_shape(s: &ConvShape) -> Option<ConvShape> {
    (s.pad_h < s.kh && s.pad_w < s.kw).then(|| ConvShape {
        batch: s.batch,
        cin: s.cout,
        h: s.oh(),
        w: s.ow(),
        cout: s.cin,
        kh: s.kh,
        kw: s.kw,
        pad_h: s.kh - 1 - s.pad_h,
        pad_w: s.kw - 1 - s.pad_w,
    })
}

/// Copy `x` (`cin × h × w`) into `padded` (`cin × hp × wp`), zeros around it.
fn pad_input(plan: &Plan, x: &[f32], padded: &mut [f32]) {
    padded.fill(0.0);
    // Input columns past `wp − pad_w` only reach outputs beyond `ow`, which are not kept.
    let cols = plan.w.min(plan.wp - plan.pad_w);
    for (plane, dst) in x
        .chunks_exact(plan.h * plan.w)
        .zip(padded.chunks_exact_mut(plan.hp * plan.wp))
    {
        for (row, d) in plane
            .chunks_exact(plan.w)
            .zip(dst.chunks_exact_mut(plan.wp).skip(plan.pad_h))
        {
            d[plan.pad_w..plan.pad_w + cols].copy_from_slice(&row[..cols]);
        }
    }
}

/// Output row `oy` of every channel; `KW` is the kernel width (0: read it from the plan), a
/// constant so the loop over the kernel's columns unrolls.
///
/// # Safety
/// The CPU has AVX2 and FMA; `padded` is laid out as `job`'s plan says and `KW` is 0 or the
/// plan's kernel width.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn conv_row_avx2<const KW: usize>(
    job: &DirectConv,
    padded: &[f32],
    oy: usize,
    out: &mut [MaybeUninit<f32>],
) {
    use std::arch::x86_64::{
        _mm256_broadcast_ss, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps, _mm256_storeu_ps,
    };
    let plan = &job.plan;
    let kw = if KW == 0 { plan.kw } else { KW };
    let taps = job.row_offsets.len() * kw;
    for (block, wblock) in job
        .weights
        .chunks_exact(taps * TILE_CHANNELS)
        .take(plan.cout.div_ceil(TILE_CHANNELS))
        .enumerate()
    {
        let co0 = block * TILE_CHANNELS;
        for ox0 in (0..plan.ow).step_by(TILE_PIXELS) {
            let mut acc = [[_mm256_set1_ps(0.0); 2]; TILE_CHANNELS];
            for (t, a) in acc.iter_mut().enumerate() {
                let b = job.bias.get(co0 + t).copied().unwrap_or(0.0);
                *a = [_mm256_set1_ps(b); 2];
            }
            let base = oy * plan.wp + ox0;
            for (&offset, wrow) in job
                .row_offsets
                .iter()
                .zip(wblock.chunks_exact(kw * TILE_CHANNELS))
            {
                // SAFETY: row `offset / wp + oy` of the padded input holds `wp ≥ ox0 +
                // TILE_PIXELS + kw − 1` floats (`Plan::wp`), so every load below stays in it;
                // `wrow` holds `kw · TILE_CHANNELS` weights.
                unsafe {
                    let xp = padded.as_ptr().add(base + offset);
                    let wp = wrow.as_ptr();
                    for kx in 0..kw {
                        let x0 = _mm256_loadu_ps(xp.add(kx));
                        let x1 = _mm256_loadu_ps(xp.add(kx + 8));
                        for (t, a) in acc.iter_mut().enumerate() {
                            let w = _mm256_broadcast_ss(&*wp.add(kx * TILE_CHANNELS + t));
                            a[0] = _mm256_fmadd_ps(x0, w, a[0]);
                            a[1] = _mm256_fmadd_ps(x1, w, a[1]);
                        }
                    }
                }
            }
            let n = TILE_PIXELS.min(plan.ow - ox0);
            for (t, a) in acc.iter().enumerate() {
                let co = co0 + t;
                if co >= plan.cout {
                    break;
                }
                let mut v = [0.0f32; TILE_PIXELS];
                // SAFETY: `v` holds two vectors' worth of floats.
                unsafe {
                    _mm256_storeu_ps(v.as_mut_ptr(), a[0]);
                    _mm256_storeu_ps(v.as_mut_ptr().add(8), a[1]);
                }
                let at = (co * plan.oh + oy) * plan.ow + ox0;
                for (o, &v) in out[at..at + n].iter_mut().zip(&v) {
                    // NaN becomes 0 with the ReLU, as in the im2col path.
                    let kept = !job.relu || v > 0.0;
                    o.write(if kept { v } else { 0.0 });
                }
            }
        }
    }
}

/// The weight gradient of a convolution by the direct kernel: for each input channel and
/// kernel row, [`GRAD_CHANNELS`]`(kw)` output channels × `kw` kernel columns of vector
/// accumulators run over every output position, reading the output gradient and the padded
/// input row by row (no patch matrix). Only for 3- and 5-wide kernels (the accumulators must
/// fit the 16 vector registers) where [`applies`] holds.
#[derive(Debug)]
pub(super) struct DirectWeightGrad {
    plan: Plan,
    /// Columns of the output gradient as the kernel reads it: `ow` rounded up to a vector.
    dy_width: usize,
}

/// Output channels per weight-gradient tile for a kernel `kw` wide: `channels × kw`
/// accumulators plus `kw` input vectors and one gradient vector fill the 16 registers.
const fn grad_channels(kw: usize) -> usize {
    if kw == 3 { 4 } else { 2 }
}

impl DirectWeightGrad {
    /// The weight gradient of `s`, or `None` where the direct kernel does not apply.
    pub(super) fn new(s: &ConvShape, simd: Simd) -> Option<DirectWeightGrad> {
        (applies(s, simd) && matches!(s.kw, 3 | 5)).then(|| DirectWeightGrad {
            plan: Plan::new(s),
            dy_width: s.ow().div_ceil(8) * 8,
        })
    }

    /// Floats of scratch one sample needs: the padded input, and the output gradient with
    /// its rows widened to whole vectors (zeros) when `ow` is not a multiple of 8.
    pub(super) fn scratch_len(&self) -> usize {
        let p = &self.plan;
        let dy = if self.dy_width == p.ow {
            0
        } else {
            p.cout * p.oh * self.dy_width
        };
        p.cin * p.hp * p.wp + dy
    }

    /// One sample's weight gradient `dw` (`cout × cin × kh × kw`, burn's layout, every element
    /// written) from its input `x` and output gradient `dy`.
    pub(super) fn sample(&self, x: &[f32], dy: &[f32], scratch: &mut [f32], dw: &mut [f32]) {
        let p = &self.plan;
        let (padded, rest) = scratch.split_at_mut(p.cin * p.hp * p.wp);
        pad_input(p, x, padded);
        let dy: &[f32] = if self.dy_width == p.ow {
            dy
        } else {
            let wide = &mut rest[..p.cout * p.oh * self.dy_width];
            wide.fill(0.0);
            for (src, dst) in dy
                .chunks_exact(p.ow)
                .zip(wide.chunks_exact_mut(self.dy_width))
            {
                dst[..p.ow].copy_from_slice(src);
            }
            wide
        };
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: a `DirectWeightGrad` exists only where the CPU has AVX2 and FMA and the
            // kernel is 3 or 5 wide; `padded` and `dy` are laid out as the plan says.
            unsafe {
                if p.kw == 3 {
                    weight_grad_avx2::<3, { grad_channels(3) }>(self, padded, dy, dw);
                } else {
                    weight_grad_avx2::<5, { grad_channels(5) }>(self, padded, dy, dw);
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (dy, dw);
    }
}

/// [`DirectWeightGrad::sample`]'s loops for a kernel `KW` wide, `CH` output channels a tile.
/// Each weight's products are summed in 8 lanes over the output positions in order (row by
/// row, vector by vector), then the lanes in a fixed order.
///
/// # Safety
/// The CPU has AVX2 and FMA; `KW` is the plan's kernel width; `padded` and `dy` are laid out as
/// `job` says.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn weight_grad_avx2<const KW: usize, const CH: usize>(
    job: &DirectWeightGrad,
    padded: &[f32],
    dy: &[f32],
    dw: &mut [f32],
) {
    use std::arch::x86_64::{
        _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_setzero_ps, _mm256_storeu_ps,
    };
    let p = &job.plan;
    let vectors = job.dy_width / 8;
    let taps = p.kh * KW;
    for c0 in (0..p.cout).step_by(CH) {
        // The last tile may reach past the last channel: it reads that channel again and
        // keeps only the real ones.
        let channel = |c: usize| (c0 + c).min(p.cout - 1);
        for ci in 0..p.cin {
            for ky in 0..p.kh {
                let mut acc = [[_mm256_setzero_ps(); KW]; CH];
                for oy in 0..p.oh {
                    let x_row = (ci * p.hp + oy + ky) * p.wp;
                    let dy_rows: [usize; CH] =
                        std::array::from_fn(|c| (channel(c) * p.oh + oy) * job.dy_width);
                    for v in 0..vectors {
                        // SAFETY: the input row holds `wp ≥ dy_width + KW − 1` floats and
                        // every gradient row `dy_width`, so the loads stay inside them.
                        unsafe {
                            let xp = padded.as_ptr().add(x_row + 8 * v);
                            let xs: [_; KW] = std::array::from_fn(|kx| _mm256_loadu_ps(xp.add(kx)));
                            for (a, &row) in acc.iter_mut().zip(&dy_rows) {
                                let d = _mm256_loadu_ps(dy.as_ptr().add(row + 8 * v));
                                for (a_kx, &x) in a.iter_mut().zip(&xs) {
                                    *a_kx = _mm256_fmadd_ps(d, x, *a_kx);
                                }
                            }
                        }
                    }
                }
                for (c, a) in acc.iter().enumerate() {
                    if c0 + c >= p.cout {
                        break;
                    }
                    let at = ((c0 + c) * p.cin + ci) * taps + ky * KW;
                    for (out, &v) in dw[at..at + KW].iter_mut().zip(a) {
                        let mut lanes = [0.0f32; 8];
                        // SAFETY: `lanes` holds one vector.
                        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) };
                        *out = ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
                            + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernel::{ConvShape, backward, forward};
    use super::*;
    use crate::test_support::{hashed_values as data, on_threads};

    fn shape(
        batch: usize,
        cin: usize,
        [h, w]: [usize; 2],
        cout: usize,
        k: [usize; 2],
        pad: [usize; 2],
    ) -> ConvShape {
        ConvShape {
            batch,
            cin,
            h,
            w,
            cout,
            kh: k[0],
            kw: k[1],
            pad_h: pad[0],
            pad_w: pad[1],
        }
    }

    /// The AVX2 path, if this CPU has it (the direct kernels run nowhere else).
    fn avx2() -> Option<Simd> {
        Simd::available()
            .into_iter()
            .find(|s| s.level() == Level::Avx2)
    }

    fn assert_close(what: &str, got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len(), "{what}: length");
        let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1.0);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-5 * scale,
                "{what}[{i}]: direct {g}, im2col {w}"
            );
        }
    }

    /// The direct kernels (forward, input and weight gradients) give the im2col path's values, on
    /// shapes with a partial last tile of columns, channel counts that are no multiple of the
    /// tile, every special-cased kernel width and an odd one, no padding and uneven padding.
    #[test]
    fn matches_the_im2col_path() {
        let Some(avx2) = avx2() else {
            eprintln!("no AVX2 on this CPU: the direct kernels never run here");
            return;
        };
        let gemm = *Simd::available().last().unwrap_or_else(|| unreachable!());
        let shapes = [
            shape(3, 2, [7, 19], 6, [3, 3], [1, 1]),
            shape(2, 5, [9, 33], 4, [5, 5], [2, 2]),
            shape(2, 3, [6, 17], 5, [3, 5], [1, 2]),
            shape(2, 4, [8, 20], 3, [3, 3], [0, 0]),
            shape(2, 2, [6, 18], 3, [2, 4], [1, 1]),
            shape(1, 1, [12, 40], 16, [3, 3], [1, 1]),
        ];
        for s in shapes {
            assert!(applies(&s, avx2), "{s:?}: the direct path should apply");
            let x = data(s.batch * s.cin * s.h * s.w, 1);
            let w = data(s.cout * s.cin * s.kh * s.kw, 2);
            let b = data(s.cout, 3);
            let dy = data(s.batch * s.cout * s.oh() * s.ow(), 4);
            for relu in [false, true] {
                let want = forward(gemm, &x, &w, &b, &s, relu);
                let got = forward(avx2, &x, &w, &b, &s, relu);
                assert_close(&format!("{s:?} forward relu={relu}"), &got, &want);
                let y = relu.then_some(want.as_slice());
                let want = backward(gemm, &x, &w, &dy, &s, true, y);
                let got = backward(avx2, &x, &w, &dy, &s, true, y);
                let (gx, wx) = (got.x.unwrap_or_default(), want.x.unwrap_or_default());
                assert!(!wx.is_empty());
                assert_close(&format!("{s:?} input gradient relu={relu}"), &gx, &wx);
                assert_close(&format!("{s:?} weight gradient"), &got.weight, &want.weight);
            }
        }
    }

    /// One thread and three give the same bits through the direct kernels.
    #[test]
    fn same_bits_for_any_thread_count() {
        let Some(avx2) = avx2() else {
            return;
        };
        let s = shape(5, 3, [6, 21], 6, [3, 3], [1, 1]);
        let x = data(s.batch * s.cin * s.h * s.w, 5);
        let w = data(s.cout * s.cin * s.kh * s.kw, 6);
        let b = data(s.cout, 7);
        let dy = data(s.batch * s.cout * s.oh() * s.ow(), 8);
        let run = |threads: usize| {
            on_threads(threads, || {
                let y = forward(avx2, &x, &w, &b, &s, true);
                let g = backward(avx2, &x, &w, &dy, &s, true, Some(&y));
                (y, g.x)
            })
        };
        let once = run(1);
        assert_eq!(once, run(3));
    }

    /// Shapes the direct kernels leave to the im2col path: maps narrower than a tile, 1×1
    /// kernels, and an input gradient whose padding would be negative.
    #[test]
    fn leaves_narrow_maps_and_wide_padding_alone() {
        for simd in Simd::available() {
            assert!(!applies(&shape(1, 2, [8, 15], 4, [3, 3], [1, 1]), simd));
            assert!(!applies(&shape(1, 2, [8, 40], 4, [1, 1], [0, 0]), simd));
        }
        let wide_pad = shape(1, 2, [8, 30], 4, [3, 3], [3, 3]);
        assert!(input_gradient_shape(&wide_pad).is_none());
        let g = input_gradient_shape(&shape(1, 2, [8, 30], 4, [5, 3], [1, 0]));
        assert_eq!(
            g.map(|g| (g.h, g.w, g.pad_h, g.pad_w, g.cin, g.cout)),
            Some((6, 28, 3, 2, 4, 2))
        );
    }
}
