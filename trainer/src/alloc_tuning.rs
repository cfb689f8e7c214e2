//! Keep freed large buffers in the process heap instead of returning them to the kernel.
//!
//! Why: every training step allocates the same large tensors again (activations, gradients,
//! our kernels' outputs, 1–30 MB each). glibc serves blocks above its mmap threshold with fresh
//! `mmap` pages and unmaps them when freed, so each step page-faulted every such buffer in again
//! (the kernel zeroing each 4 KB page) and each unmap shot down the TLBs of the other threads:
//! ~27 % of the samples of a `parallax train` profile on the stereo network were page-fault
//! and TLB work. Raising the mmap threshold to its maximum (32 MB on 64-bit) and disabling the
//! heap trimming lets those blocks be reused from the heap. The peak memory is unchanged (the
//! same buffers are live at the peak); the heap just does not shrink after it.
//!
//! Only on Linux with glibc (elsewhere this does nothing); done once per process, the first
//! time a trainer kernel runs.

use std::sync::Once;

/// Apply the allocator settings (once per process).
pub(crate) fn keep_large_blocks() {
    static DONE: Once = Once::new();
    DONE.call_once(apply);
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn apply() {
    use std::os::raw::c_int;
    // glibc's <malloc.h> parameter numbers.
    const M_TRIM_THRESHOLD: c_int = -1;
    const M_MMAP_THRESHOLD: c_int = -3;
    // The largest threshold glibc accepts on 64-bit (HEAP_MAX_SIZE / 2).
    const MMAP_THRESHOLD_MAX: c_int = 32 * 1024 * 1024;
    unsafe extern "C" {
        fn mallopt(param: c_int, value: c_int) -> c_int;
    }
    // SAFETY: mallopt only changes glibc's allocator parameters; these are documented values.
    // A refused setting (return value 0) leaves glibc's default, which is merely slower.
    unsafe {
        mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX);
        mallopt(M_TRIM_THRESHOLD, c_int::MAX);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn apply() {}
