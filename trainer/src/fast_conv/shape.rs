//! The sizes of one convolution, shared by the im2col path ([`super::kernel`]) and the direct
//! kernels ([`super::direct`]).

/// Sizes of one convolution (stride 1, dilation 1, one group).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    /// Batch size.
    pub batch: usize,
    /// Input channels.
    pub cin: usize,
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
    /// Output channels.
    pub cout: usize,
    /// Kernel height.
    pub kh: usize,
    /// Kernel width.
    pub kw: usize,
    /// Zero rows added above and below.
    pub pad_h: usize,
    /// Zero columns added left and right.
    pub pad_w: usize,
}

impl ConvShape {
    /// Output height.
    pub fn oh(&self) -> usize {
        self.h + 2 * self.pad_h + 1 - self.kh
    }
    /// Output width.
    pub fn ow(&self) -> usize {
        self.w + 2 * self.pad_w + 1 - self.kw
    }
    /// Length of one im2col column (`cin · kh · kw`).
    pub(super) fn k(&self) -> usize {
        self.cin * self.kh * self.kw
    }
    /// Length of one input sample (`cin · h · w`).
    pub(super) fn in_len(&self) -> usize {
        self.cin * self.h * self.w
    }
    /// Pixels of one output channel (`oh · ow`).
    pub(super) fn out_hw(&self) -> usize {
        self.oh() * self.ow()
    }
}
