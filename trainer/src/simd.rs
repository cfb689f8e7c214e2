//! Run-time choice of the vector instruction set for the trainer's own loops (batch norm,
//! bias + ReLU, correlation, col2im).
//!
//! Each such loop is written once as a plain `#[inline(always)]` Rust function and compiled
//! three times by [`multiversion!`]: inside an AVX-512 `#[target_feature]` function, inside an
//! AVX2 + FMA one, and as is (the crate's baseline target, SSE2 on x86-64). The compiler
//! vectorises the simple loops for each width; the best set the CPU has is picked at run time
//! with `is_x86_feature_detected!`. The environment variable `PARALLAX_SIMD=avx512|avx2|scalar`
//! asks for a narrower path (to run and test the AVX2 path on an AVX-512 machine); a path the CPU
//! lacks is never taken.
//!
//! The three builds give bit-identical results: Rust never contracts `a * b + c` into a fused
//! multiply-add nor reorders floating-point sums, so every path performs the same operations in
//! the same order; only their width differs. (gemm, used by the convolution, does its own
//! run-time choice between its AVX2 and AVX-512 micro-kernels.)

use std::sync::OnceLock;

/// A vector instruction set this CPU can run. Only [`Simd::detect`] and [`Simd::available`]
/// make one, so holding a `Simd` proves the CPU supports it (which is what makes calling the
/// `#[target_feature]` builds sound).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Simd(Level);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    Avx512,
    Avx2,
    Scalar,
}

/// The environment variable that narrows the vector path.
pub const SIMD_ENV: &str = "PARALLAX_SIMD";

impl Simd {
    /// The path in use: the widest the CPU supports, or the one `PARALLAX_SIMD` names if the
    /// CPU supports it (decided once per process).
    pub fn detect() -> Simd {
        static CHOSEN: OnceLock<Simd> = OnceLock::new();
        *CHOSEN.get_or_init(|| {
            let best = Simd::available()[0];
            let Ok(asked) = std::env::var(SIMD_ENV) else {
                return best;
            };
            match Simd::available().into_iter().find(|s| s.name() == asked) {
                Some(s) => s,
                None => {
                    eprintln!(
                        "warning: {SIMD_ENV}={asked:?} is not one of this CPU's paths ({}); using {}",
                        Simd::available()
                            .iter()
                            .map(|s| s.name())
                            .collect::<Vec<_>>()
                            .join(", "),
                        best.name()
                    );
                    best
                }
            }
        })
    }

    /// Every path this CPU can run, widest first (`scalar` always last).
    pub fn available() -> Vec<Simd> {
        let mut levels = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512bw")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                levels.push(Simd(Level::Avx512));
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                levels.push(Simd(Level::Avx2));
            }
        }
        levels.push(Simd(Level::Scalar));
        levels
    }

    /// `avx512`, `avx2` or `scalar` (the `PARALLAX_SIMD` spelling).
    pub fn name(self) -> &'static str {
        match self.0 {
            Level::Avx512 => "avx512",
            Level::Avx2 => "avx2",
            Level::Scalar => "scalar",
        }
    }

    pub(crate) fn level(self) -> Level {
        self.0
    }
}

/// `multiversion! { fn name(args) -> R = body; }` defines `fn name(simd: Simd, args) -> R` that
/// runs `body(args)` (an `#[inline(always)]` function) compiled for the path `simd` names.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:path;) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name(simd: $crate::simd::Simd, $($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq,avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn wide($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn narrow($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                match simd.level() {
                    // SAFETY: a `Simd` of this level exists only if the CPU has these features.
                    $crate::simd::Level::Avx512 => unsafe { wide($($arg),*) },
                    // SAFETY: as above.
                    $crate::simd::Level::Avx2 => unsafe { narrow($($arg),*) },
                    $crate::simd::Level::Scalar => $body($($arg),*),
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                let _ = simd;
                $body($($arg),*)
            }
        }
    };
}
pub(crate) use multiversion;

/// Sum of `v` in a fixed order that vectorises: 16 interleaved partial sums, then those in
/// order, then the tail (a plain sequential sum is one long dependency chain).
#[inline(always)]
pub(crate) fn lane_sum(v: &[f32]) -> f32 {
    const LANES: usize = 16;
    let mut acc = [0.0f32; LANES];
    let chunks = v.chunks_exact(LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    let mut total = 0.0f32;
    for a in acc {
        total += a;
    }
    for t in tail {
        total += t;
    }
    total
}

/// `Σ f(v[i])` in [`lane_sum`]'s order.
#[inline(always)]
pub(crate) fn lane_sum_map(v: &[f32], f: impl Fn(f32) -> f32) -> f32 {
    const LANES: usize = 16;
    let mut acc = [0.0f32; LANES];
    let chunks = v.chunks_exact(LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a += f(x);
        }
    }
    let mut total = 0.0f32;
    for a in acc {
        total += a;
    }
    for &t in tail {
        total += f(t);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_is_always_available_and_last() {
        let all = Simd::available();
        assert_eq!(all.last().map(|s| s.name()), Some("scalar"));
        assert!(all.contains(&Simd::detect()));
    }

    #[test]
    fn lane_sums_are_the_documented_order() {
        let v: Vec<f32> = (0..37).map(|i| 1.0 / (i as f32 + 1.0)).collect();
        let mut acc = [0.0f32; 16];
        for (i, x) in v[..32].iter().enumerate() {
            acc[i % 16] += x;
        }
        let mut want = acc.iter().fold(0.0f32, |t, a| t + a);
        for x in &v[32..] {
            want += x;
        }
        assert_eq!(lane_sum(&v), want);
        assert_eq!(lane_sum_map(&v, |x| x), want);
    }
}
