//! Direct (no im2col) stride-1 convolution of one sample on the AVX2 and AVX-512 paths: the
//! forward and the input gradient ([`DirectConv`]: each output row in tiles of a few output
//! channels × two vectors of columns held in registers, summed over every input channel and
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
//! The kernels are written once, generic over the register type ([`Vector`]: 8-lane AVX2 or
//! 16-lane AVX-512 vectors), and compiled for each width inside a `#[target_feature]`
//! function. [`Width::choose`] takes the CPU path's own width where the rows hold one tile (32
//! columns for AVX-512, 16 for AVX2), gemm otherwise and on the scalar path (docs/training.md
//! has the measurements). Each value is a fixed sequence of fused multiply-adds (forward:
//! `bias`, then input channel, kernel row, kernel column; weight gradient: the vector's lanes
//! over the output positions in order, then the lanes pairwise), so it does not depend on the
//! tile a value falls in or on the thread that computed it; the two widths sum the weight
//! gradient in different orders.

use std::mem::MaybeUninit;

use super::shape::ConvShape;
use crate::simd::{Level, Simd};

/// The register width a direct kernel runs at, and the tiles that fit its register file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Width {
    /// 8-lane vectors, 16 registers.
    Avx2,
    /// 16-lane vectors, 32 registers.
    Avx512,
}

impl Width {
    /// Floats per vector.
    const fn lanes(self) -> usize {
        match self {
            Width::Avx2 => 8,
            Width::Avx512 => 16,
        }
    }

    /// Output columns per forward tile: two vectors per channel.
    const fn tile_pixels(self) -> usize {
        2 * self.lanes()
    }

    /// Output channels per forward tile: two accumulators per channel, two input vectors and
    /// one broadcast weight fill the register file (8 + 3 of 16, 16 + 3 of 32).
    const fn tile_channels(self) -> usize {
        match self {
            Width::Avx2 => 4,
            Width::Avx512 => 8,
        }
    }

    /// Output channels per weight-gradient tile for a kernel `kw` (3 or 5) wide: `channels ×
    /// kw` accumulators, `kw` input vectors and one gradient vector fit the register file.
    const fn grad_channels(self, kw: usize) -> usize {
        match (self, kw) {
            (Width::Avx2, 3) => 4,
            (Width::Avx2, _) => 2,
            (Width::Avx512, 3) => 8,
            (Width::Avx512, _) => 4,
        }
    }

    /// The width the direct kernels compute `s` at on path `simd` (the path's own width), or
    /// `None` for gemm: rows at least one tile wide (narrower maps would waste most of each
    /// tile) and a kernel larger than 1×1 (a 1×1 convolution needs no patch matrix, and its
    /// input gradient was ~15 % faster through gemm).
    fn choose(s: &ConvShape, simd: Simd) -> Option<Width> {
        if !cfg!(target_arch = "x86_64") || s.kh * s.kw <= 1 || s.cout == 0 || s.cin == 0 {
            return None;
        }
        let ow = s.ow();
        let fits = |w: Width| (ow >= w.tile_pixels()).then_some(w);
        match simd.level() {
            // Narrower maps stay with gemm's 512-bit kernels: the AVX2 tiles there made
            // whole networks 3–10 % slower (docs/training.md).
            Level::Avx512 => fits(Width::Avx512),
            Level::Avx2 => fits(Width::Avx2),
            Level::Scalar => None,
        }
    }
}

/// A convolution prepared for the direct kernel: its geometry and its weights in tile order.
/// Only made where [`Width::choose`] gives a width, so holding one proves the CPU has that
/// width's features.
#[derive(Debug)]
pub(super) struct DirectConv {
    plan: Plan,
    /// `[channel block][input channel][ky][kx][tile channel]`, zeros past the last channel.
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
        let width = Width::choose(s, simd)?;
        let taps = s.kh * s.kw;
        let tiled = tile(width, s.cout, s.cin, taps, |co, ci, t| {
            weight[(co * s.cin + ci) * taps + t]
        });
        Some(DirectConv::new(s, width, tiled, bias.to_vec(), relu))
    }

    /// The input gradient of the convolution `s` as a convolution of its output gradient:
    /// `cout` channels of `oh × ow` in, `cin` channels of `h × w` out, each kernel turned by
    /// 180°, padding `k − 1 − pad`; `None` where that padding would be negative or the direct
    /// kernel does not apply.
    pub(super) fn input_gradient(s: &ConvShape, weight: &[f32], simd: Simd) -> Option<DirectConv> {
        let g = input_gradient_shape(s)?;
        let width = Width::choose(&g, simd)?;
        let taps = s.kh * s.kw;
        let tiled = tile(width, s.cin, s.cout, taps, |ci, co, t| {
            weight[(co * s.cin + ci) * taps + (taps - 1 - t)]
        });
        Some(DirectConv::new(&g, width, tiled, Vec::new(), false))
    }

    fn new(s: &ConvShape, width: Width, weights: Vec<f32>, bias: Vec<f32>, relu: bool) -> Self {
        let plan = Plan::new(s, width);
        let row_offsets = (0..plan.cin)
            .flat_map(|ci| (0..plan.kh).map(move |ky| (ci * plan.hp + ky) * plan.wp))
            .collect();
        DirectConv {
            plan,
            weights,
            bias,
            relu,
            row_offsets,
        }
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
            type Row = unsafe fn(&DirectConv, &[f32], usize, &mut [MaybeUninit<f32>]);
            let row: Row = match (self.plan.width, self.plan.kw) {
                (Width::Avx2, 3) => conv_row_avx2::<3, { Width::Avx2.tile_channels() }>,
                (Width::Avx2, 5) => conv_row_avx2::<5, { Width::Avx2.tile_channels() }>,
                (Width::Avx2, _) => conv_row_avx2::<0, { Width::Avx2.tile_channels() }>,
                (Width::Avx512, 3) => conv_row_avx512::<3, { Width::Avx512.tile_channels() }>,
                (Width::Avx512, 5) => conv_row_avx512::<5, { Width::Avx512.tile_channels() }>,
                (Width::Avx512, _) => conv_row_avx512::<0, { Width::Avx512.tile_channels() }>,
            };
            for oy in 0..self.plan.oh {
                // SAFETY: a `DirectConv` exists only where the CPU has its width's features
                // (`Width::choose`); `padded` is laid out as its plan says.
                unsafe { row(self, padded, oy, out) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = out;
    }
}

/// The geometry of one sample's padded input and output, and the width that reads it.
#[derive(Debug, Clone, Copy)]
struct Plan {
    width: Width,
    cin: usize,
    cout: usize,
    kw: usize,
    kh: usize,
    oh: usize,
    ow: usize,
    /// Rows of the padded input (`h + 2·pad_h`).
    hp: usize,
    /// Columns of the padded input: every tile's reach (`⌈ow / tile⌉·tile + kw − 1` for the
    /// width's tile of columns), zeros beyond the input's right padding.
    wp: usize,
    pad_h: usize,
    pad_w: usize,
    h: usize,
    w: usize,
}

impl Plan {
    fn new(s: &ConvShape, width: Width) -> Plan {
        let ow = s.ow();
        let tile = width.tile_pixels();
        Plan {
            width,
            cin: s.cin,
            cout: s.cout,
            kh: s.kh,
            kw: s.kw,
            oh: s.oh(),
            ow,
            hp: s.h + 2 * s.pad_h,
            wp: ow.div_ceil(tile) * tile + s.kw - 1,
            pad_h: s.pad_h,
            pad_w: s.pad_w,
            h: s.h,
            w: s.w,
        }
    }
}

/// `weights` regrouped for the width's tiles of `c` channels: `w(out, in, tap)` at `[out /
/// c][in][tap][out % c]`, zeros for the lanes past `outs`.
fn tile(
    width: Width,
    outs: usize,
    ins: usize,
    taps: usize,
    w: impl Fn(usize, usize, usize) -> f32,
) -> Vec<f32> {
    let c = width.tile_channels();
    let blocks = outs.div_ceil(c);
    let mut packed = vec![0.0f32; blocks * ins * taps * c];
    for (i, v) in packed.iter_mut().enumerate() {
        let lane = i % c;
        let t = (i / c) % taps;
        let input = (i / (c * taps)) % ins;
        let out = (i / (c * taps * ins)) * c + lane;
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

/// The register types the kernels are generic over. Every method is `#[inline(always)]`, so
/// inside the `#[target_feature]` functions below each compiles to its one instruction.
#[cfg(target_arch = "x86_64")]
mod vector {
    use std::arch::x86_64::{
        __m256, __m512, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps, _mm256_storeu_ps,
        _mm512_fmadd_ps, _mm512_loadu_ps, _mm512_set1_ps, _mm512_storeu_ps,
    };

    /// A vector of `LANES` floats.
    ///
    /// # Safety
    /// Callers run the methods only on a CPU with the type's features (AVX2 + FMA for
    /// [`Ymm`], AVX-512F for [`Zmm`]), and `load`/`store` only on `LANES` valid floats.
    pub(super) trait Vector: Copy {
        /// Floats per vector.
        const LANES: usize;
        /// Every lane `v`.
        unsafe fn splat(v: f32) -> Self;
        /// `LANES` floats from `p` (any alignment).
        unsafe fn load(p: *const f32) -> Self;
        /// The lanes to `p` (any alignment).
        unsafe fn store(self, p: *mut f32);
        /// `a · b + c` per lane, rounded once.
        unsafe fn mul_add(a: Self, b: Self, c: Self) -> Self;
    }

    /// `impl Vector for $name` through the four intrinsics of its width.
    macro_rules! vector_type {
        ($(#[$doc:meta])* $name:ident($reg:ty), $lanes:literal,
         $splat:ident, $load:ident, $store:ident, $fma:ident) => {
            $(#[$doc])*
            #[derive(Clone, Copy)]
            pub(super) struct $name($reg);

            impl Vector for $name {
                const LANES: usize = $lanes;
                #[inline(always)]
                unsafe fn splat(v: f32) -> Self {
                    // SAFETY: the trait's contract (the CPU has the type's features).
                    $name(unsafe { $splat(v) })
                }
                #[inline(always)]
                unsafe fn load(p: *const f32) -> Self {
                    // SAFETY: the trait's contract (the features; `LANES` floats at `p`).
                    $name(unsafe { $load(p) })
                }
                #[inline(always)]
                unsafe fn store(self, p: *mut f32) {
                    // SAFETY: the trait's contract (the features; room for `LANES` at `p`).
                    unsafe { $store(p, self.0) }
                }
                #[inline(always)]
                unsafe fn mul_add(a: Self, b: Self, c: Self) -> Self {
                    // SAFETY: the trait's contract (the features).
                    $name(unsafe { $fma(a.0, b.0, c.0) })
                }
            }
        };
    }

    vector_type!(
        /// An AVX2 register (needs AVX2 + FMA).
        Ymm(__m256), 8,
        _mm256_set1_ps, _mm256_loadu_ps, _mm256_storeu_ps, _mm256_fmadd_ps
    );
    vector_type!(
        /// An AVX-512 register (needs AVX-512F).
        Zmm(__m512), 16,
        _mm512_set1_ps, _mm512_loadu_ps, _mm512_storeu_ps, _mm512_fmadd_ps
    );
}
#[cfg(target_arch = "x86_64")]
use vector::{Vector, Ymm, Zmm};

/// The most floats a vector of any width holds (a store buffer's size).
const MAX_LANES: usize = Width::Avx512.lanes();

/// The kernels' entry points at one width: `$conv` runs [`conv_row`] and `$grad`
/// [`weight_grad`] (`CH`: [`Width::grad_channels`]) with register `$v`, compiled with the
/// width's `$features` so that its intrinsics inline.
///
/// # Safety (of each function made)
/// The CPU has `$features`; otherwise as [`conv_row`] and [`weight_grad`].
macro_rules! entry_points {
    ($features:literal, $v:ty, $conv:ident, $grad:ident) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $conv<const KW: usize, const CH: usize>(
            job: &DirectConv,
            padded: &[f32],
            oy: usize,
            out: &mut [MaybeUninit<f32>],
        ) {
            // SAFETY: the caller's contract; the plan was made for this width.
            unsafe { conv_row::<$v, KW, CH>(job, padded, oy, out) }
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $grad<const KW: usize, const CH: usize>(
            job: &DirectWeightGrad,
            padded: &[f32],
            dy: &[f32],
            dw: &mut [f32],
        ) {
            // SAFETY: the caller's contract; the plan was made for this width.
            unsafe { weight_grad::<$v, KW, CH>(job, padded, dy, dw) }
        }
    };
}

entry_points!("avx2,fma", Ymm, conv_row_avx2, weight_grad_avx2);
entry_points!("avx512f,avx2,fma", Zmm, conv_row_avx512, weight_grad_avx512);

/// Output row `oy` of every channel, in tiles of `CH` channels × two vectors `V`; `KW` is the
/// kernel width (0: read it from the plan), a constant so the loop over the kernel's columns
/// unrolls.
///
/// # Safety
/// The CPU has `V`'s features; `job`'s plan was made for `V`'s width and `CH` channels a tile;
/// `padded` is laid out as the plan says and `KW` is 0 or the plan's kernel width.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn conv_row<V: Vector, const KW: usize, const CH: usize>(
    job: &DirectConv,
    padded: &[f32],
    oy: usize,
    out: &mut [MaybeUninit<f32>],
) {
    let plan = &job.plan;
    let kw = if KW == 0 { plan.kw } else { KW };
    let taps = job.row_offsets.len() * kw;
    let tile_pixels = 2 * V::LANES;
    for (block, wblock) in job
        .weights
        .chunks_exact(taps * CH)
        .take(plan.cout.div_ceil(CH))
        .enumerate()
    {
        let co0 = block * CH;
        for ox0 in (0..plan.ow).step_by(tile_pixels) {
            // SAFETY (every vector operation below): the CPU has `V`'s features.
            let mut acc = [[unsafe { V::splat(0.0) }; 2]; CH];
            for (t, a) in acc.iter_mut().enumerate() {
                let b = job.bias.get(co0 + t).copied().unwrap_or(0.0);
                *a = [unsafe { V::splat(b) }; 2];
            }
            let base = oy * plan.wp + ox0;
            for (&offset, wrow) in job.row_offsets.iter().zip(wblock.chunks_exact(kw * CH)) {
                // SAFETY: row `offset / wp + oy` of the padded input holds `wp ≥ ox0 +
                // tile_pixels + kw − 1` floats (`Plan::wp`), so every load below stays in it;
                // `wrow` holds `kw · CH` weights.
                unsafe {
                    let xp = padded.as_ptr().add(base + offset);
                    let wp = wrow.as_ptr();
                    for kx in 0..kw {
                        let x0 = V::load(xp.add(kx));
                        let x1 = V::load(xp.add(kx + V::LANES));
                        for (t, a) in acc.iter_mut().enumerate() {
                            let w = V::splat(*wp.add(kx * CH + t));
                            a[0] = V::mul_add(x0, w, a[0]);
                            a[1] = V::mul_add(x1, w, a[1]);
                        }
                    }
                }
            }
            let n = tile_pixels.min(plan.ow - ox0);
            for (t, a) in acc.iter().enumerate() {
                let co = co0 + t;
                if co >= plan.cout {
                    break;
                }
                let mut v = [0.0f32; 2 * MAX_LANES];
                // SAFETY: `v` holds two vectors' worth of floats.
                unsafe {
                    a[0].store(v.as_mut_ptr());
                    a[1].store(v.as_mut_ptr().add(V::LANES));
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
/// kernel row, [`Width::grad_channels`] output channels × `kw` kernel columns of vector
/// accumulators run over every output position, reading the output gradient and the padded
/// input row by row (no patch matrix). Only for 3- and 5-wide kernels (the accumulators must
/// fit the register file) where [`Width::choose`] gives a width.
#[derive(Debug)]
pub(super) struct DirectWeightGrad {
    plan: Plan,
    /// Columns of the output gradient as the kernel reads it: `ow` rounded up to a vector.
    dy_width: usize,
}

impl DirectWeightGrad {
    /// The weight gradient of `s`, or `None` where the direct kernel does not apply.
    pub(super) fn new(s: &ConvShape, simd: Simd) -> Option<DirectWeightGrad> {
        let width = Width::choose(s, simd).filter(|_| matches!(s.kw, 3 | 5))?;
        Some(DirectWeightGrad {
            plan: Plan::new(s, width),
            dy_width: s.ow().div_ceil(width.lanes()) * width.lanes(),
        })
    }

    /// Floats of scratch one sample needs: the padded input, and the output gradient with
    /// its rows widened to whole vectors (zeros) when `ow` is not a multiple of the vector.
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
            type Grad = unsafe fn(&DirectWeightGrad, &[f32], &[f32], &mut [f32]);
            let grad: Grad = match (p.width, p.kw) {
                (Width::Avx2, 3) => weight_grad_avx2::<3, { Width::Avx2.grad_channels(3) }>,
                (Width::Avx2, _) => weight_grad_avx2::<5, { Width::Avx2.grad_channels(5) }>,
                (Width::Avx512, 3) => weight_grad_avx512::<3, { Width::Avx512.grad_channels(3) }>,
                (Width::Avx512, _) => weight_grad_avx512::<5, { Width::Avx512.grad_channels(5) }>,
            };
            // SAFETY: a `DirectWeightGrad` exists only where the CPU has its width's features
            // and the kernel is 3 or 5 wide; `padded` and `dy` are laid out as the plan says.
            unsafe { grad(self, padded, dy, dw) };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (dy, dw);
    }
}

/// [`DirectWeightGrad::sample`]'s loops for a kernel `KW` wide, `CH` output channels a tile.
/// Each weight's products are summed in `V`'s lanes over the output positions in order (row by
/// row, vector by vector), then the lanes pairwise ([`pairwise_sum`]).
///
/// # Safety
/// The CPU has `V`'s features; `KW` is the plan's kernel width and the plan was made for `V`'s
/// width; `padded` and `dy` are laid out as `job` says.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn weight_grad<V: Vector, const KW: usize, const CH: usize>(
    job: &DirectWeightGrad,
    padded: &[f32],
    dy: &[f32],
    dw: &mut [f32],
) {
    let p = &job.plan;
    let vectors = job.dy_width / V::LANES;
    let taps = p.kh * KW;
    for c0 in (0..p.cout).step_by(CH) {
        // The last tile may reach past the last channel: it reads that channel again and
        // keeps only the real ones.
        let channel = |c: usize| (c0 + c).min(p.cout - 1);
        for ci in 0..p.cin {
            for ky in 0..p.kh {
                // SAFETY (every vector operation below): the CPU has `V`'s features.
                let mut acc = [[unsafe { V::splat(0.0) }; KW]; CH];
                for oy in 0..p.oh {
                    let x_row = (ci * p.hp + oy + ky) * p.wp;
                    let dy_rows: [usize; CH] =
                        std::array::from_fn(|c| (channel(c) * p.oh + oy) * job.dy_width);
                    for v in 0..vectors {
                        // SAFETY: the input row holds `wp ≥ dy_width + KW − 1` floats and
                        // every gradient row `dy_width`, so the loads stay inside them.
                        unsafe {
                            let xp = padded.as_ptr().add(x_row + V::LANES * v);
                            let xs: [V; KW] = std::array::from_fn(|kx| V::load(xp.add(kx)));
                            for (a, &row) in acc.iter_mut().zip(&dy_rows) {
                                let d = V::load(dy.as_ptr().add(row + V::LANES * v));
                                for (a_kx, &x) in a.iter_mut().zip(&xs) {
                                    *a_kx = V::mul_add(d, x, *a_kx);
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
                        let mut lanes = [0.0f32; MAX_LANES];
                        // SAFETY: `lanes` holds a vector of any width.
                        unsafe { v.store(lanes.as_mut_ptr()) };
                        *out = pairwise_sum(&mut lanes[..V::LANES]);
                    }
                }
            }
        }
    }
}

/// Sum of `v` (a power-of-two length, overwritten) by halving: neighbours first, then
/// neighbouring sums, i.e. `((v0 + v1) + (v2 + v3)) + ((v4 + v5) + (v6 + v7))` for eight lanes.
fn pairwise_sum(v: &mut [f32]) -> f32 {
    let mut n = v.len();
    while n > 1 {
        n /= 2;
        for i in 0..n {
            v[i] = v[2 * i] + v[2 * i + 1];
        }
    }
    v.first().copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::super::kernel::{backward, forward};
    use super::super::shape::ConvShape;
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

    /// The CPU paths that run direct kernels on this machine (AVX2, and AVX-512 if it has it).
    fn direct_paths() -> Vec<Simd> {
        Simd::available()
            .into_iter()
            .filter(|s| s.level() != Level::Scalar)
            .collect()
    }

    fn assert_close(what: &str, got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len(), "{what}: length");
        let scale = crate::compare::max_abs(want).max(1.0);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-5 * scale,
                "{what}[{i}]: direct {g}, im2col {w}"
            );
        }
    }

    /// The direct kernels (forward, input and weight gradients) give the im2col path's values
    /// on every direct path of this CPU, on shapes with a partial last tile of columns, channel
    /// counts that are no multiple of either width's tile, every special-cased kernel width and
    /// an odd one, no padding and uneven padding; the first six are narrower than an AVX-512
    /// tile (the AVX2 path runs them directly, the AVX-512 path by gemm), the last three wider.
    #[test]
    fn matches_the_im2col_path() {
        let gemm = *Simd::available().last().unwrap_or_else(|| unreachable!());
        let shapes = [
            shape(3, 2, [7, 19], 6, [3, 3], [1, 1]),
            shape(2, 5, [9, 29], 4, [5, 5], [2, 2]),
            shape(2, 3, [6, 17], 5, [3, 5], [1, 2]),
            shape(2, 4, [8, 20], 3, [3, 3], [0, 0]),
            shape(2, 2, [6, 18], 3, [2, 4], [1, 1]),
            shape(1, 1, [12, 24], 16, [3, 3], [1, 1]),
            shape(2, 3, [7, 37], 10, [3, 3], [1, 1]),
            shape(2, 9, [6, 40], 5, [5, 5], [2, 2]),
            shape(1, 2, [5, 36], 3, [3, 4], [1, 0]),
        ];
        for simd in direct_paths() {
            for s in shapes {
                let want_width = match simd.level() {
                    Level::Avx512 => (s.ow() >= 32).then_some(Width::Avx512),
                    _ => Some(Width::Avx2),
                };
                assert_eq!(Width::choose(&s, simd), want_width, "{s:?}");
                let x = data(s.batch * s.cin * s.h * s.w, 1);
                let w = data(s.cout * s.cin * s.kh * s.kw, 2);
                let b = data(s.cout, 3);
                let dy = data(s.batch * s.cout * s.oh() * s.ow(), 4);
                for relu in [false, true] {
                    let what = format!("{} {s:?} relu={relu}", simd.name());
                    let want = forward(gemm, &x, &w, &b, &s, relu);
                    let got = forward(simd, &x, &w, &b, &s, relu);
                    assert_close(&format!("{what} forward"), &got, &want);
                    let y = relu.then_some(want.as_slice());
                    let want = backward(gemm, &x, &w, &dy, &s, true, y);
                    let got = backward(simd, &x, &w, &dy, &s, true, y);
                    let (gx, wx) = (got.x.unwrap_or_default(), want.x.unwrap_or_default());
                    assert!(!wx.is_empty());
                    assert_close(&format!("{what} input gradient"), &gx, &wx);
                    assert_close(
                        &format!("{what} weight gradient"),
                        &got.weight,
                        &want.weight,
                    );
                }
            }
        }
    }

    /// One thread and three give the same bits through the direct kernels of every width.
    #[test]
    fn same_bits_for_any_thread_count() {
        for simd in direct_paths() {
            for s in [
                shape(5, 3, [6, 21], 6, [3, 3], [1, 1]),
                shape(5, 3, [6, 35], 9, [5, 5], [2, 2]),
            ] {
                let x = data(s.batch * s.cin * s.h * s.w, 5);
                let w = data(s.cout * s.cin * s.kh * s.kw, 6);
                let b = data(s.cout, 7);
                let dy = data(s.batch * s.cout * s.oh() * s.ow(), 8);
                let run = |threads: usize| {
                    on_threads(threads, || {
                        let y = forward(simd, &x, &w, &b, &s, true);
                        let g = backward(simd, &x, &w, &dy, &s, true, Some(&y));
                        (y, g.x, g.weight)
                    })
                };
                let once = run(1);
                assert_eq!(once, run(3), "{} {s:?}", simd.name());
            }
        }
    }

    /// The lanes of the weight gradient are summed in the documented order.
    #[test]
    fn pairwise_sum_order() {
        let v: Vec<f32> = (0..8).map(|i| 1.0 / (3.0 + i as f32)).collect();
        let want = ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
        assert_eq!(pairwise_sum(&mut v.clone()), want);
        let mut sixteen: Vec<f32> = v.iter().chain(&v).copied().collect();
        assert_eq!(pairwise_sum(&mut sixteen), want + want);
    }

    /// Shapes the direct kernels leave to the im2col path: maps narrower than a tile, 1×1
    /// kernels, and an input gradient whose padding would be negative.
    #[test]
    fn leaves_narrow_maps_and_wide_padding_alone() {
        for simd in Simd::available() {
            assert!(Width::choose(&shape(1, 2, [8, 15], 4, [3, 3], [1, 1]), simd).is_none());
            assert!(Width::choose(&shape(1, 2, [8, 40], 4, [1, 1], [0, 0]), simd).is_none());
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
