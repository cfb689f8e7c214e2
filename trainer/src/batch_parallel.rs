//! Runs per-sample work of the hand-written ops ([`crate::fast_conv`], [`crate::fast_pool`],
//! [`crate::fast_norm`], [`crate::stereo`]) on the cores. Each sample is handled by one thread
//! start to finish and writes only its own output blocks, so results do not depend on the thread
//! count or on scheduling.
//!
//! The work runs on rayon's global pool (the one burn-flex already uses), not on threads spawned
//! per call: a training step makes dozens of such calls, and spawning and joining fresh threads
//! for each cost time and kept the second core idle between them. Each pool thread keeps its
//! scratch buffer from call to call ([`with_scratch`]), so the im2col matrices are neither
//! allocated (fresh pages fault in one by one) nor zero-filled again every step.

use std::cell::RefCell;
use std::mem::MaybeUninit;

use rayon::prelude::*;

thread_local! {
    /// This thread's reusable scratch buffer (grown, never shrunk).
    static SCRATCH: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Run `f` with this thread's scratch buffer of at least `len` floats. Its content is whatever
/// an earlier call left there: `f` must write before it reads.
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    // Taken out of the cell rather than borrowed, so a nested call (rayon may run another
    // sample on this thread while `f` waits) gets a buffer of its own instead of a panic.
    let mut buf = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
    let r = f(&mut buf[..len]);
    SCRATCH.with(|s| {
        let mut cell = s.borrow_mut();
        if cell.len() < buf.len() {
            *cell = buf;
        }
    });
    r
}

/// Run `f(sample, per-sample output slices, scratch)` for every sample on the thread pool.
/// Each entry of `outs` is a buffer split into per-sample blocks of the given length; `scratch`
/// is a per-thread buffer of `scratch_len` floats whose content is left to `f` (it is reused
/// across calls, so `f` must not assume zeros).
pub(crate) fn for_each_sample<F>(outs: &mut [(&mut [f32], usize)], scratch_len: usize, f: F)
where
    F: Fn(usize, &mut [&mut [f32]], &mut [f32]) + Sync,
{
    crate::alloc_tuning::keep_large_blocks();
    let batch = outs
        .first()
        .map(|(buf, len)| buf.len() / (*len).max(1))
        .unwrap_or(0);
    let mut blocks: Vec<Vec<&mut [f32]>> = (0..batch).map(|_| Vec::new()).collect();
    for (buf, len) in outs.iter_mut() {
        for (b, chunk) in buf.chunks_mut((*len).max(1)).enumerate().take(batch) {
            blocks[b].push(chunk);
        }
    }
    let f = &f;
    if batch <= 1 || rayon::current_num_threads() <= 1 {
        for (b, mut block) in blocks.into_iter().enumerate() {
            with_scratch(scratch_len, |s| f(b, &mut block, s));
        }
        return;
    }
    blocks
        .into_par_iter()
        .enumerate()
        .with_max_len(1)
        .for_each(|(b, mut block)| with_scratch(scratch_len, |s| f(b, &mut block, s)));
}

/// A new buffer of `batch · block` floats, filled by `f(sample, its block, scratch)` on the
/// thread pool without being zero-filled first. `f` must write every element of its block
/// (each kernel using this writes its whole output): the buffer is only handed out after every
/// sample's call returned. (Zero-filling the outputs that are overwritten anyway was ~8 % of a
/// step on the stereo network: reused heap memory is cleared by `calloc`.)
pub(crate) fn collect_samples<F>(batch: usize, block: usize, scratch_len: usize, f: F) -> Vec<f32>
where
    F: Fn(usize, &mut [MaybeUninit<f32>], &mut [f32]) + Sync,
{
    let len = batch * block;
    let mut out: Vec<f32> = Vec::with_capacity(len);
    {
        let spare = &mut out.spare_capacity_mut()[..len];
        let mut blocks: Vec<&mut [MaybeUninit<f32>]> = if block == 0 {
            Vec::new()
        } else {
            spare.chunks_mut(block).collect()
        };
        let f = &f;
        if blocks.len() <= 1 || rayon::current_num_threads() <= 1 {
            for (b, chunk) in blocks.iter_mut().enumerate() {
                with_scratch(scratch_len, |s| f(b, chunk, s));
            }
        } else {
            blocks
                .into_par_iter()
                .enumerate()
                .with_max_len(1)
                .for_each(|(b, chunk)| with_scratch(scratch_len, |s| f(b, chunk, s)));
        }
    }
    // SAFETY: every one of the `len` elements was written by `f` (its contract, see above) and
    // all calls have returned; had one panicked, we would not get here.
    unsafe { out.set_len(len) };
    out
}

/// `block` as `&mut [f32]`, once every element has been written.
///
/// # Safety
/// Every element of `block` must be initialised.
pub(crate) unsafe fn assume_written(block: &mut [MaybeUninit<f32>]) -> &mut [f32] {
    // SAFETY: `MaybeUninit<f32>` has `f32`'s layout; the caller guarantees initialisation.
    unsafe { &mut *(block as *mut [MaybeUninit<f32>] as *mut [f32]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sample_writes_its_own_blocks() {
        let (batch, a_len, b_len) = (7, 3, 5);
        let mut a = vec![0.0f32; batch * a_len];
        let mut b = vec![0.0f32; batch * b_len];
        for_each_sample(
            &mut [(a.as_mut_slice(), a_len), (b.as_mut_slice(), b_len)],
            4,
            |n, outs, scratch| {
                // The scratch is written before it is read.
                scratch.fill(n as f32);
                outs[0].fill(scratch[3] + 0.5);
                outs[1].fill(-(n as f32));
            },
        );
        for n in 0..batch {
            assert!(
                a[n * a_len..(n + 1) * a_len]
                    .iter()
                    .all(|&v| v == n as f32 + 0.5)
            );
            assert!(
                b[n * b_len..(n + 1) * b_len]
                    .iter()
                    .all(|&v| v == -(n as f32))
            );
        }
    }

    #[test]
    fn collected_samples_are_in_sample_order() {
        let out = collect_samples(5, 3, 0, |b, block, _| {
            for (i, v) in block.iter_mut().enumerate() {
                v.write((b * 10 + i) as f32);
            }
        });
        let want: Vec<f32> = (0..5)
            .flat_map(|b| (0..3).map(move |i| (b * 10 + i) as f32))
            .collect();
        assert_eq!(out, want);
    }

    #[test]
    fn scratch_has_the_asked_length_and_is_reused() {
        let first = with_scratch(100, |s| {
            s[99] = 42.0;
            s.as_ptr() as usize
        });
        let second = with_scratch(50, |s| {
            assert_eq!(s.len(), 50);
            s.as_ptr() as usize
        });
        assert_eq!(first, second);
    }
}
