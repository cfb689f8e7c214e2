//! Helpers shared by the kernels' unit tests.

/// `n` deterministic values in [−0.5, 0.5) from a hash of (index, seed): test data that is the
/// same on every machine without a random number generator.
pub fn hashed_values(n: usize, seed: u32) -> Vec<f32> {
    (0..n as u32)
        .map(|i| {
            let h = (i ^ seed.wrapping_mul(0x632B_E5AB)).wrapping_mul(0x9E37_79B1);
            ((h ^ (h >> 15)) >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        })
        .collect()
}

/// Run `f` on a rayon pool of its own with `threads` threads (the kernels split their work
/// over the current pool, so this is how a test fixes the thread count).
pub fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a test thread pool")
        .install(f)
}
