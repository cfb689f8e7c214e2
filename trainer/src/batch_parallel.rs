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
