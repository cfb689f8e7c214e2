//! Stride-1 2-D convolution on plain `f32` slices in NCHW layout: forward, and the weight, bias
//! and input gradients, as per-sample im2col + `gemm` calls spread over the batch, or per-sample
//! direct kernels where [`super::direct`] applies.
//!
//! Determinism: every sample is computed on one thread with a single-threaded gemm, and the
//! weight and bias gradients are summed from per-sample partials in sample order, so the result
//! does not depend on the number of threads or on which thread took which sample.

use std::mem::MaybeUninit;

use super::direct::{DirectConv, DirectWeightGrad};
use super::shape::ConvShape;
use crate::batch_parallel::{assume_written, collect_samples, for_each_sample};
use crate::simd::{Simd, multiversion};

/// Gradients of one convolution.
#[derive(Debug)]
pub struct ConvGrads {
    /// Gradient of the input (`batch × cin × h × w`), when asked for.
    pub x: Option<Vec<f32>>,
    /// Gradient of the weight (`cout × cin × kh × kw`).
    pub weight: Vec<f32>,
    /// Gradient of the bias (`cout`).
    pub bias: Vec<f32>,
}

/// `y = conv(x, weight) + bias`, `batch × cout × oh × ow`; `max(y, 0)` when `relu` (applied to
/// each sample's block while it is still in cache, instead of a separate pass over the batch).
/// `simd` is the vector path, which also decides between the direct and the im2col kernels.
pub fn forward(
    simd: Simd,
    x: &[f32],
    weight: &[f32],
    bias: &[f32],
    s: &ConvShape,
    relu: bool,
) -> Vec<f32> {
    let (k, hw, ow) = (s.k(), s.out_hw(), s.ow());
    // The bias fills every output row below, so it must have one value per output channel.
    assert_eq!(bias.len(), s.cout, "convolution bias length");
    if let Some(conv) = DirectConv::forward(s, weight, bias, relu, simd) {
        return collect_samples(
            s.batch,
            conv.out_len(),
            conv.scratch_len(),
            |b, yb, padded| {
                conv.sample(&x[b * s.in_len()..(b + 1) * s.in_len()], padded, yb);
            },
        );
    }
    let rows = block_rows(s);
    collect_samples(s.batch, s.cout * hw, k * rows * ow, |b, yb, col| {
        // Every element is written here (one bias per output channel row) before gemm
        // adds the products to it.
        for (row, &v) in yb.chunks_exact_mut(hw).zip(bias) {
            for e in row {
                e.write(v);
            }
        }
        // SAFETY: all `cout · hw` elements were just written (`bias` has `cout` values).
        let yb = unsafe { assume_written(yb) };
        let xb = &x[b * s.in_len()..(b + 1) * s.in_len()];
        // Output rows a block at a time, so the block's patches stay in cache between being
        // written and being read by gemm (a whole sample's `k × hw` matrix is several MiB for
        // a 5×5 convolution over 32 channels).
        for oy0 in (0..s.oh()).step_by(rows) {
            let oy1 = (oy0 + rows).min(s.oh());
            let n = (oy1 - oy0) * ow;
            let col = &mut col[..k * n];
            im2col(xb, s, oy0..oy1, col);
            // y_b[cout, block] += W[cout, k] · col[k, block]
            // SAFETY: the three matrices lie inside `yb` (from column `oy0·ow`, row stride
            // `hw`), `weight` and `col` with these strides.
            unsafe {
                matmul(
                    s.cout,
                    n,
                    k,
                    yb.as_mut_ptr().add(oy0 * ow),
                    hw,
                    true,
                    (weight.as_ptr(), k as isize, 1),
                    (col.as_ptr(), n as isize, 1),
                );
            }
        }
        if relu {
            relu_in_place(simd, yb);
        }
    })
}

/// Output rows per block of the forward's im2col, at least one: as many as keep the block's
/// patches (`k` floats per output position) within 32 Ki floats (128 KiB), or within twice the
/// weight matrix when that is larger — gemm packs the weights again for every block, so a
/// block should outweigh them. Measured on the 2-core AVX2 machine (batch 20–40, best of 15
/// interleaved runs, 16 layers of the shipped networks): against one whole-sample matrix this
/// is 8–54 % faster on the six layers with few input channels or large maps (e.g. 3→32 at
/// 48×128 5×5: 12.7 → 7.5 ms; 32→32 at 48×64: 21.7 → 10.0 ms), within ±2 % on eight and 4–7 %
/// slower on two small ones; a flat 32 Ki block lost up to 20 % (128→128 at 6×8). Blocking the
/// backward's two products the same way was no faster (its weight-gradient gemm then sums over
/// short blocks), and computing the input gradient as this forward of `dy` with the flipped
/// kernels was 3–20 % slower than `Wᵀ · dy` + col2im on 8 of 10 layers, so the backward keeps
/// whole-sample matrices.
fn block_rows(s: &ConvShape) -> usize {
    const MIN_BLOCK_FLOATS: usize = 32 * 1024;
    let floats = MIN_BLOCK_FLOATS.max(2 * s.cout * s.k());
    (floats / (s.k() * s.ow()).max(1)).clamp(1, s.oh().max(1))
}

#[inline(always)]
fn relu_in_place_body(v: &mut [f32]) {
    for x in v.iter_mut() {
        // NaN becomes 0 (and then gets no gradient: the backward masks on `y > 0`).
        *x = if *x > 0.0 { *x } else { 0.0 };
    }
}

multiversion! {
    fn relu_in_place(v: &mut [f32]) = relu_in_place_body;
}

/// `out = dy` where `y > 0`, else 0: the output gradient through the fused ReLU.
#[inline(always)]
fn relu_mask_body(dy: &[f32], y: &[f32], out: &mut [f32]) {
    for ((o, &g), &v) in out.iter_mut().zip(dy).zip(y) {
        *o = if v > 0.0 { g } else { 0.0 };
    }
}

multiversion! {
    fn relu_mask(dy: &[f32], y: &[f32], out: &mut [f32]) = relu_mask_body;
}

/// Gradients of [`forward`] given the output gradient `dy`; the input gradient only when
/// `need_x` (not for the network's input image). With `relu_out` (the forward's output when it
/// applied the ReLU) the gradient is first masked to where that output is positive. `simd` as
/// for [`forward`].
pub fn backward(
    simd: Simd,
    x: &[f32],
    weight: &[f32],
    dy: &[f32],
    s: &ConvShape,
    need_x: bool,
    relu_out: Option<&[f32]>,
) -> ConvGrads {
    let (k, hw) = (s.k(), s.out_hw());
    let masked_len = if relu_out.is_some() { s.cout * hw } else { 0 };
    let wlen = s.cout * k;
    let mut dw_parts = vec![0.0f32; s.batch * wlen];
    let mut db_parts = vec![0.0f32; s.batch * s.cout];
    let mut dx = vec![0.0f32; if need_x { s.batch * s.in_len() } else { 0 }];
    let dx_len = if need_x { s.in_len() } else { 0 };
    // Each gradient by the direct kernels where they apply (see `direct`), else by gemm: the
    // weight gradient from patch rows, the input gradient as `Wᵀ · dy` and a col2im scatter.
    let dw_direct = DirectWeightGrad::new(s, simd);
    let dx_direct = need_x
        .then(|| DirectConv::input_gradient(s, weight, simd))
        .flatten();
    let gemm_dx = need_x && dx_direct.is_none();
    let col_len = if dw_direct.is_none() || gemm_dx {
        k * hw
    } else {
        0
    };
    let xcl_len = if dw_direct.is_none() { s.in_len() } else { 0 };
    let dw_scratch = dw_direct.as_ref().map_or(0, DirectWeightGrad::scratch_len);
    let dx_scratch = dx_direct.as_ref().map_or(0, DirectConv::scratch_len);
    {
        let mut outs: Vec<(&mut [f32], usize)> = vec![
            (dw_parts.as_mut_slice(), wlen),
            (db_parts.as_mut_slice(), s.cout),
        ];
        if need_x {
            outs.push((dx.as_mut_slice(), dx_len));
        }
        let scratch_len = col_len + xcl_len + masked_len + dw_scratch.max(dx_scratch);
        for_each_sample(&mut outs, scratch_len, |b, outs, scratch| {
            let (col, rest_scratch) = scratch.split_at_mut(col_len);
            let (xcl, rest_scratch) = rest_scratch.split_at_mut(xcl_len);
            let (masked, direct_scratch) = rest_scratch.split_at_mut(masked_len);
            let block = b * s.cout * hw..(b + 1) * s.cout * hw;
            let dyb: &[f32] = match relu_out {
                Some(y) => {
                    relu_mask(simd, &dy[block.clone()], &y[block], masked);
                    masked
                }
                None => &dy[block],
            };
            let xb = &x[b * s.in_len()..(b + 1) * s.in_len()];
            let (dwb, rest) = outs.split_first_mut().unwrap_or_else(|| unreachable!());
            match &dw_direct {
                Some(grad) => grad.sample(xb, dyb, direct_scratch, dwb),
                None => weight_grad_gemm(xb, dyb, s, xcl, col, dwb),
            }
            for (d, row) in rest[0].iter_mut().zip(dyb.chunks_exact(hw)) {
                // A fixed 16-lane order that vectorises (a sequential sum is one long
                // dependency chain — ~3 % of a step in the profile).
                *d = crate::simd::lane_sum(row);
            }
            if let Some(dxb) = rest.get_mut(1) {
                match &dx_direct {
                    Some(conv) => {
                        // SAFETY: viewing initialised floats as possibly uninitialised ones
                        // is sound; only floats are written through the view.
                        let dxb =
                            unsafe { &mut *(&mut **dxb as *mut [f32] as *mut [MaybeUninit<f32>]) };
                        conv.sample(dyb, direct_scratch, dxb);
                    }
                    None => input_grad_gemm(simd, weight, dyb, s, col, dxb),
                }
            }
        });
    }
    let dw = sum_parts(&dw_parts, wlen);
    ConvGrads {
        x: need_x.then_some(dx),
        // The gemm path's per-sample gradients are in the patch rows' (ky, kx, c) order.
        weight: if dw_direct.is_some() {
            dw
        } else {
            kernel_major(&dw, s)
        },
        bias: sum_parts(&db_parts, s.cout),
    }
}

/// One sample's weight gradient by gemm, in the patch rows' `cout × (ky, kx, c)` order;
/// `xcl` (`in_len`) and `col` (`hw × k`) are scratch.
fn weight_grad_gemm(
    xb: &[f32],
    dyb: &[f32],
    s: &ConvShape,
    xcl: &mut [f32],
    col: &mut [f32],
    dwb: &mut [f32],
) {
    let (k, hw) = (s.k(), s.out_hw());
    // The weight gradient sums over output positions, so it wants the patches as rows
    // (`hw × k`, contiguous along k): with the `k × hw` im2col layout gemm had to gather
    // the big operand while packing, and this product took ~3× the forward's time.
    to_channels_last(xb, s, xcl);
    im2row(xcl, s, col);
    // dW_b[cout, (ky,kx,c)] = dy_b[cout, hw] · rows[hw, (ky,kx,c)]
    // SAFETY: matrices inside `dwb`, `dyb`, `col` with these strides.
    unsafe {
        matmul(
            s.cout,
            k,
            hw,
            dwb.as_mut_ptr(),
            k,
            false,
            (dyb.as_ptr(), hw as isize, 1),
            (col.as_ptr(), k as isize, 1),
        );
    }
}

/// One sample's input gradient by gemm, added to `dxb`: `dcol[k, hw] = Wᵀ[k, cout] ·
/// dy_b[cout, hw]` (in `col`), then scattered back onto the input's pixels.
fn input_grad_gemm(
    simd: Simd,
    weight: &[f32],
    dyb: &[f32],
    s: &ConvShape,
    col: &mut [f32],
    dxb: &mut [f32],
) {
    let (k, hw) = (s.k(), s.out_hw());
    // SAFETY: matrices inside `col`, `weight`, `dyb` with these strides.
    unsafe {
        matmul(
            k,
            hw,
            s.cout,
            col.as_mut_ptr(),
            hw,
            false,
            (weight.as_ptr(), 1, k as isize),
            (dyb.as_ptr(), hw as isize, 1),
        );
    }
    col2im_add(simd, col, s, dxb);
}

/// Sum `parts` (consecutive blocks of `len`) block by block, in order.
fn sum_parts(parts: &[f32], len: usize) -> Vec<f32> {
    let mut total = vec![0.0f32; len];
    for part in parts.chunks_exact(len) {
        for (t, p) in total.iter_mut().zip(part) {
            *t += p;
        }
    }
    total
}

/// Weight gradient from `cout × (ky, kx, c)` (the [`im2row`] order) to burn's
/// `cout × (c, ky, kx)`.
fn kernel_major(dw: &[f32], s: &ConvShape) -> Vec<f32> {
    let (taps, k) = (s.kh * s.kw, s.k());
    let mut out = vec![0.0f32; dw.len()];
    for (src, dst) in dw.chunks_exact(k).zip(out.chunks_exact_mut(k)) {
        for (t, px) in src.chunks_exact(s.cin).enumerate() {
            for (c, &v) in px.iter().enumerate() {
                dst[c * taps + t] = v;
            }
        }
    }
    out
}

/// One sample's `cin × h × w` input as `h × w × cin` (channels last).
fn to_channels_last(x: &[f32], s: &ConvShape, out: &mut [f32]) {
    let hw = s.h * s.w;
    for (p, px) in out[..s.in_len()].chunks_exact_mut(s.cin).enumerate() {
        for (c, v) in px.iter_mut().enumerate() {
            *v = x[c * hw + p];
        }
    }
}

/// Patch rows from a channels-last sample: `rows[(oy,ox), (ky,kx,c)] = x[c, oy+ky−pad_h,
/// ox+kx−pad_w]`, zero outside. Each `(oy, ox, ky)` is one contiguous copy of `kw·cin` values.
fn im2row(xcl: &[f32], s: &ConvShape, rows: &mut [f32]) {
    let (ow, cin, k) = (s.ow(), s.cin, s.k());
    let seg = s.kw * cin;
    for (p, row) in rows.chunks_exact_mut(k).enumerate() {
        let (oy, ox) = (p / ow, p % ow);
        // Kernel columns kx whose input column ox + kx − pad_w lies inside 0..w.
        let lo = s.pad_w.saturating_sub(ox).min(s.kw);
        let hi = (s.w + s.pad_w).saturating_sub(ox).min(s.kw).max(lo);
        for (ky, part) in row.chunks_exact_mut(seg).enumerate() {
            let iy = oy + ky;
            if iy < s.pad_h || iy - s.pad_h >= s.h || lo == hi {
                part.fill(0.0);
                continue;
            }
            let start = ((iy - s.pad_h) * s.w + ox + lo - s.pad_w) * cin;
            part[..lo * cin].fill(0.0);
            part[hi * cin..].fill(0.0);
            part[lo * cin..hi * cin].copy_from_slice(&xcl[start..start + (hi - lo) * cin]);
        }
    }
}

/// Fill `col` (`k × n`, row `(c, ky, kx)`, column `(oy, ox)` for the output rows `oys`, `n =
/// oys.len() · ow`) from one sample's `cin × h × w` input: `col[(c,ky,kx), (oy,ox)] = x[c,
/// oy+ky−pad_h, ox+kx−pad_w]`, zero outside.
fn im2col(x: &[f32], s: &ConvShape, oys: std::ops::Range<usize>, col: &mut [f32]) {
    let ow = s.ow();
    let mut rows = col.chunks_exact_mut(oys.len() * ow);
    for c in 0..s.cin {
        let plane = &x[c * s.h * s.w..(c + 1) * s.h * s.w];
        for ky in 0..s.kh {
            for kx in 0..s.kw {
                let Some(row) = rows.next() else { return };
                let (lo, hi) = valid_range(kx, s.pad_w, s.w, ow);
                for (oy, out) in oys.clone().zip(row.chunks_exact_mut(ow)) {
                    let iy = oy + ky;
                    if iy < s.pad_h || iy - s.pad_h >= s.h || lo >= hi {
                        out.fill(0.0);
                        continue;
                    }
                    let src = &plane[(iy - s.pad_h) * s.w..(iy - s.pad_h + 1) * s.w];
                    out[..lo].fill(0.0);
                    out[hi..].fill(0.0);
                    out[lo..hi].copy_from_slice(&src[lo + kx - s.pad_w..hi + kx - s.pad_w]);
                }
            }
        }
    }
}

multiversion! {
    /// The inverse scatter of [`im2col`]: `dx[c, iy, ix] += col[(c,ky,kx), (oy,ox)]`.
    fn col2im_add(col: &[f32], s: &ConvShape, dx: &mut [f32]) = col2im_add_body;
}

#[inline(always)]
fn col2im_add_body(col: &[f32], s: &ConvShape, dx: &mut [f32]) {
    let (oh, ow) = (s.oh(), s.ow());
    let mut rows = col.chunks_exact(oh * ow);
    for c in 0..s.cin {
        let plane = &mut dx[c * s.h * s.w..(c + 1) * s.h * s.w];
        for ky in 0..s.kh {
            for kx in 0..s.kw {
                let Some(row) = rows.next() else { return };
                let (lo, hi) = valid_range(kx, s.pad_w, s.w, ow);
                if lo >= hi {
                    continue;
                }
                for (oy, src) in row.chunks_exact(ow).enumerate() {
                    let iy = oy + ky;
                    if iy < s.pad_h || iy - s.pad_h >= s.h {
                        continue;
                    }
                    let dst = &mut plane[(iy - s.pad_h) * s.w..(iy - s.pad_h + 1) * s.w];
                    for (d, v) in dst[lo + kx - s.pad_w..hi + kx - s.pad_w]
                        .iter_mut()
                        .zip(&src[lo..hi])
                    {
                        *d += v;
                    }
                }
            }
        }
    }
}

/// Output columns `ox` in `lo..hi` whose input column `ox + kx − pad` lies inside `0..w`.
fn valid_range(kx: usize, pad: usize, w: usize, ow: usize) -> (usize, usize) {
    let lo = pad.saturating_sub(kx).min(ow);
    let hi = (w + pad).saturating_sub(kx).min(ow);
    (lo, hi.max(lo))
}

/// `dst[m × n] (+)= lhs[m × k] · rhs[k × n]`, row-major `dst` with row stride `dst_rs`;
/// `lhs` and `rhs` given as (pointer, row stride, column stride). Single-threaded: the batch is
/// what runs in parallel.
///
/// # Safety
/// Every addressed element must lie inside the buffers behind the pointers.
// The arguments are gemm's own (shapes, pointers and strides of three matrices); grouping them
// in a struct would only rename them at the one call site per kernel.
#[allow(clippy::too_many_arguments)]
unsafe fn matmul(
    m: usize,
    n: usize,
    k: usize,
    dst: *mut f32,
    dst_rs: usize,
    accumulate: bool,
    lhs: (*const f32, isize, isize),
    rhs: (*const f32, isize, isize),
) {
    // SAFETY: forwarded from the caller.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            1,
            dst_rs as isize,
            accumulate,
            lhs.0,
            lhs.2,
            lhs.1,
            rhs.0,
            rhs.2,
            rhs.1,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{hashed_values as data, on_threads};

    /// One thread and three give the same bits, forward (with the fused ReLU) and all three
    /// gradients; the reused scratch buffers carry nothing from one call to the next.
    #[test]
    fn same_bits_for_any_thread_count() {
        let s = ConvShape {
            batch: 5,
            cin: 3,
            h: 6,
            w: 7,
            cout: 4,
            kh: 3,
            kw: 3,
            pad_h: 1,
            pad_w: 1,
        };
        let x = data(s.batch * s.in_len(), 1);
        let w = data(s.cout * s.k(), 2);
        let b = data(s.cout, 3);
        let dy = data(s.batch * s.cout * s.out_hw(), 4);
        let run = |threads: usize| {
            on_threads(threads, || {
                let y = forward(Simd::detect(), &x, &w, &b, &s, true);
                let g = backward(Simd::detect(), &x, &w, &dy, &s, true, Some(&y));
                (y, g.x, g.weight, g.bias)
            })
        };
        let once = run(1);
        assert!(once.0.contains(&0.0) && once.0.iter().any(|&v| v > 0.0));
        assert_eq!(once, run(3));
        assert_eq!(once, run(1));
    }
}
