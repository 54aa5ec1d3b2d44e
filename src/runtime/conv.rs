//! Lateral convolution: direct with a truncated kernel, or by FFT.

use crate::plan::ConvMethod;

/// Pick the convolution method for a field of `samples` with `taps` kernel taps.
pub fn choose_method(samples: usize, taps: usize) -> ConvMethod {
    if taps > 64 && samples >= 512 {
        ConvMethod::Fft
    } else {
        ConvMethod::Direct
    }
}
