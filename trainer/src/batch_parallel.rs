//! Runs per-sample work of the hand-written ops ([`crate::fast_conv`], [`crate::fast_pool`])
//! on a few scoped threads. Each sample is handled by one thread start to finish and writes only
//! its own output blocks, so results do not depend on the thread count or on scheduling.

use std::sync::Mutex;

/// Run `f(sample, per-sample output slices, scratch)` for every sample on a few scoped threads.
/// Each entry of `outs` is a buffer split into per-sample blocks of the given length; `scratch`
/// is a per-thread buffer of `scratch_len` floats (its content is left to `f`).
pub(crate) fn for_each_sample<F>(outs: &mut [(&mut [f32], usize)], scratch_len: usize, f: F)
where
    F: Fn(usize, &mut [&mut [f32]], &mut [f32]) + Sync,
{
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
    let queue = Mutex::new(blocks.into_iter().enumerate());
    let threads = worker_threads().min(batch.max(1));
    let work = || {
        let mut scratch = vec![0.0f32; scratch_len];
        loop {
            let next = queue.lock().map(|mut q| q.next()).unwrap_or(None);
            let Some((b, mut block)) = next else { break };
            f(b, &mut block, &mut scratch);
        }
    };
    std::thread::scope(|scope| {
        for _ in 1..threads {
            scope.spawn(work);
        }
        work();
    });
}

/// Threads to spread a batch over: the machine's parallelism.
fn worker_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}
