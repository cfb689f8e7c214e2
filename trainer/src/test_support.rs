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

/// Smooth value noise in about `[0.1, 0.9]` at `(u, v)`: random values of `seed` on a
/// 3-pixel lattice, interpolated bilinearly. A texture that never repeats, so every block of
/// it has one right match (the stereo checks' test images).
pub fn value_noise(seed: u64, u: f32, v: f32) -> f32 {
    let lattice = |i: i64, j: i64| {
        let h = dataset::splitmix64(
            dataset::splitmix64(seed)
                ^ (i as u64).wrapping_mul(0x9E37_79B9)
                ^ (j as u64).wrapping_mul(0x85EB_CA6B),
        );
        0.1 + 0.8 * (h >> 40) as f32 / (1u64 << 24) as f32
    };
    let (gu, gv) = (u / 3.0, v / 3.0);
    let (i, j) = (gu.floor() as i64, gv.floor() as i64);
    let (fu, fv) = (gu - i as f32, gv - j as f32);
    let top = lattice(i, j) * (1.0 - fu) + lattice(i + 1, j) * fu;
    let bottom = lattice(i, j + 1) * (1.0 - fu) + lattice(i + 1, j + 1) * fu;
    top * (1.0 - fv) + bottom * fv
}
