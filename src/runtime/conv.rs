//! Lateral interaction: `out[i] = Σ_d w(d) · f[i − d]` (the sum form of the
//! integral in eq. 2.6, sample spacing 1), with the kernel's end handling.
//!
//! Two methods compute the same sum:
//! - **Direct** over the truncated taps. The field output is copied into a padded
//!   buffer (zeros outside the field for [`Boundary::Zero`], the wrapped-round
//!   samples for [`Boundary::Circular`]; the pad positions are precomputed), then
//!   blocks of 16 outputs accumulate in registers over the taps — a loop the
//!   compiler vectorises with no bounds checks in the inner body. A kernel whose
//!   taps are symmetric (bit for bit, `w(d) = w(−d)`, as every Gaussian and
//!   Mexican-hat kernel the compiler builds is) is **folded**: the two samples a
//!   tap pair multiplies are added first, so an output costs `half + 1`
//!   multiply-adds and `half` adds instead of `2·half + 1` multiply-adds (16 + 15
//!   instead of 31 for 31 taps), and the pairs alternate between two accumulators,
//!   halving the chain of dependent multiply-adds the loop waits on. The order of
//!   the additions is fixed in the source, so every instruction set computes the
//!   same bits; it differs from the unfolded sum's by rounding only.
//! - **FFT** (rustfft, complex transform of the real output): the kernel's spectrum
//!   is computed once, pre-scaled by `1/L`; the transform length `L` is the field
//!   length for circular fields and the smallest 2^a·3^b·5^c ≥ `n + half` for
//!   zero-padded ones (enough that no wrapped term reaches a field sample). All
//!   buffers, including rustfft's scratch, are allocated when the field is built.
//!
//! The compiler picks the method per field with [`choose_method`]; its crossover
//! comes from `benches/runtime.rs` (`conv/…` groups) on these machines — see the
//! function's doc for the figures.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::plan::{Boundary, ConvMethod};

/// Pick direct or FFT convolution for a field of `samples` samples and a kernel of
/// `taps` taps (`2·half + 1`).
///
/// Cost model fitted to `cargo bench --bench steps -- field/` (one field step,
/// AVX-512 build, CPU time on the shared 2-vCPU Xeon): direct costs
/// `0.11 ns · samples · taps`; FFT `1.4 ns · L · log2 L` with `L` the transform
/// length for zero ends (`next 2^a 3^b 5^c ≥ samples + half`). Measured single-field
/// steps/s, direct vs FFT: N = 100, 51 taps: 604k vs 389k; N = 1000, 51 taps:
/// 56k vs 43k; N = 1000, 501 taps: 15.5k vs 27.7k; N = 10 000, 51 taps: 6.0k vs 3.3k;
/// N = 10 000, 5001 taps: 174 vs 2550. The crossover lies near 150–200 taps at
/// every size from 100 to 10 000 samples. Circular fields transform at `L = n`,
/// slightly cheaper; the model keeps the zero-end length (the conservative side).
pub(super) fn choose_method(samples: usize, taps: usize) -> ConvMethod {
    let n = samples.max(1) as f64;
    // Taps beyond the field's length add nothing but cost (zero ends) or fold.
    let k = taps.min(2 * samples + 1) as f64;
    let direct = n * k * DIRECT_NS_PER_TAP;
    let l = fft_len(samples, taps / 2, Boundary::Zero) as f64;
    let fft = l * l.log2().max(1.0) * FFT_NS_PER_POINT_LOG;
    if fft < direct {
        ConvMethod::Fft
    } else {
        ConvMethod::Direct
    }
}

const DIRECT_NS_PER_TAP: f64 = 0.11;
const FFT_NS_PER_POINT_LOG: f64 = 1.4;

/// Outputs accumulated together in registers by the direct method.
const BLOCK: usize = 16;

/// Smallest 2^a·3^b·5^c that is ≥ `n`.
fn next_smooth(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

fn fft_len(n: usize, half: usize, boundary: Boundary) -> usize {
    match boundary {
        Boundary::Circular => n,
        Boundary::Zero => next_smooth(n + half.min(n.saturating_sub(1))),
    }
}

/// A lateral convolution with its buffers, built for one field.
#[derive(Clone)]
pub(super) struct Conv {
    n: usize,
    imp: Imp,
}

#[derive(Clone)]
enum Imp {
    Direct {
        /// Taps reversed, so `out[i] = Σ_k rtaps[k] · ext[i + k]`.
        rtaps: Vec<f64>,
        /// `half` samples of padding, the field, `half` + block padding.
        ext: Vec<f64>,
        /// Circular only: (ext position, field sample) of the wrapped pads.
        wrap: Vec<(usize, usize)>,
        half: usize,
        out: Vec<f64>,
        /// Symmetric taps only: `w(half), w(half − 1), …, w(0)` of the reversed
        /// taps, i.e. the pair weights outermost first and the centre tap last.
        folded: Option<Vec<f64>>,
    },
    Fft {
        fwd: Arc<dyn Fft<f64>>,
        inv: Arc<dyn Fft<f64>>,
        spectrum: Vec<Complex<f64>>,
        buf: Vec<Complex<f64>>,
        scratch: Vec<Complex<f64>>,
        out: Vec<f64>,
    },
}

impl std::fmt::Debug for Conv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = match self.imp {
            Imp::Direct { .. } => "direct",
            Imp::Fft { .. } => "fft",
        };
        write!(f, "Conv({m}, n = {})", self.n)
    }
}

impl Conv {
    /// Build the convolution of `taps` (`2·half + 1` values for `d = −half..=half`)
    /// over `n` samples.
    pub(super) fn new(taps: &[f64], n: usize, boundary: Boundary, method: ConvMethod) -> Self {
        let half0 = taps.len() / 2;
        // Keep |d| < n for zero ends (farther taps never meet a sample); fold taps
        // round for circular fields so each offset mod n appears once.
        let (taps, half): (Vec<f64>, usize) = match boundary {
            Boundary::Zero => {
                let half = half0.min(n.saturating_sub(1));
                (taps[half0 - half..=half0 + half].to_vec(), half)
            }
            Boundary::Circular if 2 * half0 + 1 > n => {
                // w_folded(d) for d in [−h, h] with 2h+1 ≥ n covering every residue once.
                let h = n / 2;
                let lo = -(h as isize);
                let hi = (n - 1 - h) as isize;
                let mut folded = vec![0.0; (hi - lo + 1) as usize];
                for (j, &w) in taps.iter().enumerate() {
                    let d = j as isize - half0 as isize;
                    let r = (d - lo).rem_euclid(n as isize) as usize;
                    folded[r] += w;
                }
                // Make it symmetric in length by padding the short side with zero.
                let h2 = h.max((hi) as usize);
                let mut sym = vec![0.0; 2 * h2 + 1];
                for (r, w) in folded.into_iter().enumerate() {
                    let d = lo + r as isize;
                    sym[(d + h2 as isize) as usize] = w;
                }
                (sym, h2)
            }
            Boundary::Circular => (taps.to_vec(), half0),
        };
        let imp = match method {
            ConvMethod::Direct => {
                let k = taps.len();
                let n_pad = n.div_ceil(BLOCK) * BLOCK;
                let ext = vec![0.0; n_pad + k - 1];
                let mut wrap = Vec::new();
                if boundary == Boundary::Circular {
                    for m in (0..half).chain(half + n..2 * half + n) {
                        let j = (m as isize - half as isize).rem_euclid(n as isize) as usize;
                        wrap.push((m, j));
                    }
                }
                let symmetric = (0..k).all(|j| taps[j].to_bits() == taps[k - 1 - j].to_bits());
                let rtaps: Vec<f64> = taps.iter().rev().copied().collect();
                Imp::Direct {
                    folded: symmetric.then(|| rtaps[..=half].to_vec()),
                    rtaps,
                    ext,
                    wrap,
                    half,
                    out: vec![0.0; n_pad],
                }
            }
            ConvMethod::Fft => {
                let l = fft_len(n, half, boundary);
                let mut planner = FftPlanner::new();
                let fwd = planner.plan_fft_forward(l);
                let inv = planner.plan_fft_inverse(l);
                let mut spectrum = vec![Complex::new(0.0, 0.0); l];
                for (j, &w) in taps.iter().enumerate() {
                    let d = j as isize - half as isize;
                    spectrum[d.rem_euclid(l as isize) as usize].re += w / l as f64;
                }
                let scratch_len = fwd
                    .get_inplace_scratch_len()
                    .max(inv.get_inplace_scratch_len());
                let mut scratch = vec![Complex::new(0.0, 0.0); scratch_len];
                fwd.process_with_scratch(&mut spectrum, &mut scratch);
                Imp::Fft {
                    fwd,
                    inv,
                    spectrum,
                    buf: vec![Complex::new(0.0, 0.0); l],
                    scratch,
                    out: vec![0.0; n],
                }
            }
        };
        Self { n, imp }
    }

    /// The method in use.
    #[cfg(test)]
    pub(super) fn method(&self) -> ConvMethod {
        match self.imp {
            Imp::Direct { .. } => ConvMethod::Direct,
            Imp::Fft { .. } => ConvMethod::Fft,
        }
    }

    /// Convolve `f` (length `n`); the result lives in the convolution's buffer.
    #[inline(always)]
    pub(super) fn apply(&mut self, f: &[f64]) -> &[f64] {
        let n = self.n;
        let f = &f[..n];
        match &mut self.imp {
            Imp::Direct {
                rtaps,
                ext,
                wrap,
                half,
                out,
                folded,
            } => {
                ext[*half..*half + n].copy_from_slice(f);
                for &(m, j) in wrap.iter() {
                    ext[m] = f[j];
                }
                match folded {
                    Some(w) => direct_folded(w, ext, out),
                    None => direct(rtaps, ext, out),
                }
                &out[..n]
            }
            Imp::Fft {
                fwd,
                inv,
                spectrum,
                buf,
                scratch,
                out,
            } => {
                for (b, &v) in buf.iter_mut().zip(f) {
                    *b = Complex::new(v, 0.0);
                }
                for b in buf[n..].iter_mut() {
                    *b = Complex::new(0.0, 0.0);
                }
                fwd.process_with_scratch(buf, scratch);
                for (b, s) in buf.iter_mut().zip(spectrum.iter()) {
                    *b *= *s;
                }
                inv.process_with_scratch(buf, scratch);
                for (o, b) in out.iter_mut().zip(buf.iter()) {
                    *o = b.re;
                }
                &out[..n]
            }
        }
    }
}

/// How one axis of a separable convolution is computed.
#[derive(Clone)]
enum AxisImp {
    /// Every line along the axis gathered, convolved by a 1-D [`Conv`] (direct
    /// or FFT) and scattered back; for the last axis the lines are contiguous
    /// and nothing is gathered.
    Lines { conv: Conv, line: Vec<f64> },
    /// Direct sum over whole slabs: `out[o, i, ·] = Σ_d w(d) · f[o, i − d, ·]`,
    /// the slabs contiguous (the axes after this one), so the innermost loop is
    /// a vectorised multiply-add over `inner` samples.
    Slabs {
        taps: Vec<f64>,
        half: usize,
        circular: bool,
    },
}

/// A separable lateral convolution over a field of 2–3 axes (row-major, the
/// last axis fastest): the sum of eq. 2.6 with the kernel `Π_a w_a(d_a)` is the
/// 1-D convolution along each axis in turn. Each axis picks direct or FFT by
/// [`choose_method`] on its own length and taps (unless the plan insists); the
/// direct method runs over slabs on every axis but the last, lines on the last.
/// Every buffer is allocated here.
#[derive(Clone)]
pub(super) struct ConvNd {
    shape: Vec<usize>,
    axes: Vec<AxisImp>,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl std::fmt::Debug for ConvNd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m: Vec<&str> = self
            .axes
            .iter()
            .map(|a| match a {
                AxisImp::Lines { conv, .. } => match conv.imp {
                    Imp::Direct { .. } => "lines/direct",
                    Imp::Fft { .. } => "lines/fft",
                },
                AxisImp::Slabs { .. } => "slabs/direct",
            })
            .collect();
        write!(f, "ConvNd({m:?}, shape = {:?})", self.shape)
    }
}

impl ConvNd {
    /// Build the convolution over `shape`, one `(taps, boundary)` per axis.
    pub(super) fn new(
        shape: &[usize],
        kernels: &[(&[f64], Boundary)],
        method: Option<ConvMethod>,
    ) -> Self {
        let last = shape.len() - 1;
        let axes = shape
            .iter()
            .zip(kernels)
            .enumerate()
            .map(|(a, (&n, &(taps, boundary)))| {
                let m = method.unwrap_or_else(|| choose_method(n, taps.len()));
                if a == last || m == ConvMethod::Fft {
                    AxisImp::Lines {
                        conv: Conv::new(taps, n, boundary, m),
                        line: vec![0.0; n],
                    }
                } else {
                    // The same taps the 1-D direct method keeps (see `Conv::new`):
                    // a circular kernel wider than the axis folded round it.
                    let c = Conv::new(taps, n, boundary, ConvMethod::Direct);
                    let Imp::Direct { rtaps, half, .. } = c.imp else {
                        unreachable!("direct")
                    };
                    AxisImp::Slabs {
                        taps: rtaps.into_iter().rev().collect(),
                        half,
                        circular: boundary == Boundary::Circular,
                    }
                }
            })
            .collect();
        let len = shape.iter().product();
        Self {
            shape: shape.to_vec(),
            axes,
            a: vec![0.0; len],
            b: vec![0.0; len],
        }
    }

    /// The method of each axis (slabs are direct).
    #[cfg(test)]
    pub(super) fn methods(&self) -> Vec<ConvMethod> {
        self.axes
            .iter()
            .map(|a| match a {
                AxisImp::Lines { conv, .. } => conv.method(),
                AxisImp::Slabs { .. } => ConvMethod::Direct,
            })
            .collect()
    }

    /// Convolve `f` (the field's samples); the result lives in a buffer of the
    /// convolution.
    #[inline(always)]
    pub(super) fn apply(&mut self, f: &[f64]) -> &[f64] {
        let len = self.a.len();
        self.a.copy_from_slice(&f[..len]);
        for (ax, imp) in self.axes.iter_mut().enumerate() {
            let n = self.shape[ax];
            let inner: usize = self.shape[ax + 1..].iter().product();
            let outer = len / (n * inner);
            let (src, dst) = (&self.a, &mut self.b);
            match imp {
                AxisImp::Lines { conv, line } if inner == 1 => {
                    for (s, d) in src.chunks_exact(n).zip(dst.chunks_exact_mut(n)) {
                        d.copy_from_slice(conv.apply(s));
                    }
                    let _ = line;
                }
                AxisImp::Lines { conv, line } => {
                    for o in 0..outer {
                        let base = o * n * inner;
                        for j in 0..inner {
                            for (i, l) in line.iter_mut().enumerate() {
                                *l = src[base + i * inner + j];
                            }
                            for (i, &v) in conv.apply(line).iter().enumerate() {
                                dst[base + i * inner + j] = v;
                            }
                        }
                    }
                }
                AxisImp::Slabs {
                    taps,
                    half,
                    circular,
                } => {
                    let h = *half as isize;
                    let ni = n as isize;
                    // The slab `d` samples before (−) or after (+) slab `i`, if any.
                    let at = |i: usize, d: isize| -> Option<usize> {
                        let j = i as isize + d;
                        if *circular {
                            Some(j.rem_euclid(ni) as usize)
                        } else {
                            (0..ni).contains(&j).then_some(j as usize)
                        }
                    };
                    let symmetric = (0..taps.len())
                        .all(|k| taps[k].to_bits() == taps[taps.len() - 1 - k].to_bits());
                    for o in 0..outer {
                        let base = o * n * inner;
                        let slab = |j: usize| &src[base + j * inner..base + (j + 1) * inner];
                        for i in 0..n {
                            let out = &mut dst[base + i * inner..base + (i + 1) * inner];
                            if symmetric {
                                // Folded: w(0) f[i] + Σ_k w(k) (f[i − k] + f[i + k]).
                                let c = taps[*half];
                                for (x, &y) in out.iter_mut().zip(slab(i)) {
                                    *x = c * y;
                                }
                                for k in 1..=h {
                                    let w = taps[(h + k) as usize];
                                    match (at(i, -k), at(i, k)) {
                                        (Some(a), Some(b)) => {
                                            for ((x, &p), &q) in
                                                out.iter_mut().zip(slab(a)).zip(slab(b))
                                            {
                                                *x = w.mul_add(p + q, *x);
                                            }
                                        }
                                        (Some(a), None) | (None, Some(a)) => {
                                            for (x, &p) in out.iter_mut().zip(slab(a)) {
                                                *x = w.mul_add(p, *x);
                                            }
                                        }
                                        (None, None) => {}
                                    }
                                }
                            } else {
                                out.fill(0.0);
                                for (k, &w) in taps.iter().enumerate() {
                                    // out[i] += w(d) f[i − d], d = k − half.
                                    let Some(j) = at(i, h - k as isize) else {
                                        continue;
                                    };
                                    for (x, &y) in out.iter_mut().zip(slab(j)) {
                                        *x = w.mul_add(y, *x);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            std::mem::swap(&mut self.a, &mut self.b);
        }
        &self.a
    }
}

/// `out[i] = Σ_k rtaps[k] · ext[i + k]` for all `i < out.len()` (a multiple of
/// [`BLOCK`]); `ext.len() == out.len() + rtaps.len() − 1`.
#[inline(always)]
fn direct(rtaps: &[f64], ext: &[f64], out: &mut [f64]) {
    let k = rtaps.len();
    debug_assert_eq!(ext.len(), out.len() + k - 1);
    for (b, o) in out.chunks_exact_mut(BLOCK).enumerate() {
        let base = b * BLOCK;
        let window = &ext[base..base + BLOCK + k - 1];
        let mut acc = [0.0f64; BLOCK];
        for (t, &w) in rtaps.iter().enumerate() {
            let e: &[f64; BLOCK] = window[t..t + BLOCK].try_into().expect("block");
            for j in 0..BLOCK {
                acc[j] = w.mul_add(e[j], acc[j]);
            }
        }
        o.copy_from_slice(&acc);
    }
}

/// [`direct`] for symmetric taps: `w` holds the pair weights outermost first and
/// the centre tap last (`w.len() = half + 1`, the kernel has `2·half + 1` taps).
/// `out[i] = w[half]·ext[i + half] + Σ_k w[k]·(ext[i + k] + ext[i + 2·half − k])`,
/// even `k` into one accumulator and odd `k` into another, added at the end.
#[inline(always)]
fn direct_folded(w: &[f64], ext: &[f64], out: &mut [f64]) {
    let half = w.len() - 1;
    let k = 2 * half + 1;
    debug_assert_eq!(ext.len(), out.len() + k - 1);
    let (pairs, centre) = (&w[..half], w[half]);
    for (b, o) in out.chunks_exact_mut(BLOCK).enumerate() {
        let base = b * BLOCK;
        let window = &ext[base..base + BLOCK + k - 1];
        // The BLOCK samples from `at`; every `at` below is ≤ k − 1, so the block
        // lies in `window` (asserted once here instead of a bounds check per tap,
        // which kept the compiler from a tight loop).
        assert!(window.len() == BLOCK + k - 1);
        let at = |i: usize| -> &[f64; BLOCK] {
            debug_assert!(i < k);
            // SAFETY: i ≤ k − 1, so i + BLOCK ≤ window.len(); f64 has no invalid
            // bit patterns and the array's alignment is f64's.
            unsafe { &*window.as_ptr().add(i).cast::<[f64; BLOCK]>() }
        };
        let c = at(half);
        let mut acc0 = [0.0f64; BLOCK];
        let mut acc1 = [0.0f64; BLOCK];
        for j in 0..BLOCK {
            acc0[j] = centre * c[j];
        }
        let mut chunks = pairs.chunks_exact(2);
        for (p, wp) in (&mut chunks).enumerate() {
            let t = 2 * p;
            let (l0, r0, l1, r1) = (at(t), at(k - 1 - t), at(t + 1), at(k - 2 - t));
            for j in 0..BLOCK {
                acc0[j] = wp[0].mul_add(l0[j] + r0[j], acc0[j]);
                acc1[j] = wp[1].mul_add(l1[j] + r1[j], acc1[j]);
            }
        }
        if let [wl] = chunks.remainder() {
            let t = half - 1;
            let (l, r) = (at(t), at(k - 1 - t));
            for j in 0..BLOCK {
                acc0[j] = wl.mul_add(l[j] + r[j], acc0[j]);
            }
        }
        for j in 0..BLOCK {
            o[j] = acc0[j] + acc1[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defining sum, evaluated naively.
    fn reference(taps: &[f64], f: &[f64], boundary: Boundary) -> Vec<f64> {
        let n = f.len() as isize;
        let half = (taps.len() / 2) as isize;
        (0..n)
            .map(|i| {
                let mut s = 0.0;
                for (k, &w) in taps.iter().enumerate() {
                    let d = k as isize - half;
                    let j = i - d;
                    match boundary {
                        Boundary::Zero => {
                            if (0..n).contains(&j) {
                                s += w * f[j as usize];
                            }
                        }
                        Boundary::Circular => s += w * f[j.rem_euclid(n) as usize],
                    }
                }
                s
            })
            .collect()
    }

    fn signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let x = i as f64;
                (0.37 * x).sin().abs() + 0.1 * (x * 0.011).cos()
            })
            .collect()
    }

    fn taps(half: usize) -> Vec<f64> {
        // Asymmetric, so a reversed kernel would be caught.
        (0..=2 * half)
            .map(|k| {
                let d = k as f64 - half as f64;
                2.0 * (-d * d / 18.0).exp() - 0.3 + 0.01 * d
            })
            .collect()
    }

    #[test]
    fn direct_and_fft_match_the_sum_for_both_boundaries() {
        for &(n, half) in &[(100, 15), (37, 5), (20, 30), (7, 3), (256, 100), (1000, 25)] {
            let t = taps(half);
            let f = signal(n);
            for boundary in [Boundary::Zero, Boundary::Circular] {
                let want = reference(&t, &f, boundary);
                for method in [ConvMethod::Direct, ConvMethod::Fft] {
                    let mut c = Conv::new(&t, n, boundary, method);
                    assert_eq!(c.method(), method);
                    let got = c.apply(&f).to_vec();
                    let got2 = c.apply(&f).to_vec();
                    assert_eq!(got, got2, "buffers must be reset between calls");
                    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                        assert!(
                            (g - w).abs() < 1e-12,
                            "{method:?} {boundary:?} n={n} half={half} i={i}: {g} vs {w}"
                        );
                    }
                }
            }
        }
    }

    fn symmetric_taps(half: usize) -> Vec<f64> {
        (0..=2 * half)
            .map(|k| {
                let d = k as f64 - half as f64;
                2.0 * (-d * d / 18.0).exp() - 0.3
            })
            .collect()
    }

    #[test]
    fn symmetric_kernels_are_folded_and_match_the_sum() {
        // Odd and even numbers of tap pairs, kernels wider than the field (folded
        // round for circular ends), fields not a multiple of the block.
        for &(n, half) in &[
            (100, 15),
            (100, 16),
            (37, 5),
            (20, 30),
            (7, 3),
            (1000, 1),
            (64, 0),
        ] {
            let t = symmetric_taps(half);
            let f = signal(n);
            for boundary in [Boundary::Zero, Boundary::Circular] {
                let want = reference(&t, &f, boundary);
                let mut c = Conv::new(&t, n, boundary, ConvMethod::Direct);
                let Imp::Direct { folded, .. } = &c.imp else {
                    panic!("direct")
                };
                // (A circular kernel wider than an even field wraps into an
                // asymmetric one; that stays unfolded and is tested above.)
                if boundary == Boundary::Zero || 2 * half < n {
                    assert!(
                        folded.is_some(),
                        "n={n} half={half} {boundary:?} not folded"
                    );
                }
                let got = c.apply(&f).to_vec();
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() < 1e-12,
                        "folded {boundary:?} n={n} half={half} i={i}: {g} vs {w}"
                    );
                }
            }
        }
        // An asymmetric kernel is not folded.
        let c = Conv::new(&taps(15), 100, Boundary::Circular, ConvMethod::Direct);
        assert!(matches!(&c.imp, Imp::Direct { folded: None, .. }));
    }

    /// The separable sum over a 2-D or 3-D field, evaluated naively.
    fn reference_nd(shape: &[usize], kernels: &[(Vec<f64>, Boundary)], f: &[f64]) -> Vec<f64> {
        let len: usize = shape.iter().product();
        let coords = |mut s: usize| {
            let mut c = vec![0isize; shape.len()];
            for a in (0..shape.len()).rev() {
                c[a] = (s % shape[a]) as isize;
                s /= shape[a];
            }
            c
        };
        let mut out = vec![0.0; len];
        for (o, out) in out.iter_mut().enumerate() {
            let co = coords(o);
            for (s, &fs) in f.iter().enumerate() {
                let cs = coords(s);
                let mut w = 1.0;
                for a in 0..shape.len() {
                    let (taps, b) = &kernels[a];
                    let half = (taps.len() / 2) as isize;
                    let n = shape[a] as isize;
                    let mut d = co[a] - cs[a];
                    let mut wa = 0.0;
                    match b {
                        Boundary::Zero => {
                            if d.abs() <= half {
                                wa = taps[(d + half) as usize];
                            }
                        }
                        Boundary::Circular => {
                            // Every offset ≡ d (mod n) within the taps.
                            d = d.rem_euclid(n);
                            let mut e = d - n * ((half + n) / n + 1);
                            while e <= half {
                                if e >= -half {
                                    wa += taps[(e + half) as usize];
                                }
                                e += n;
                            }
                        }
                    }
                    w *= wa;
                }
                *out += w * fs;
            }
        }
        out
    }

    #[test]
    fn separable_convolution_matches_the_sum_in_2d_and_3d() {
        type Case = (Vec<usize>, Vec<(usize, Boundary)>);
        let cases: Vec<Case> = vec![
            (
                vec![7, 9],
                vec![(2, Boundary::Zero), (3, Boundary::Circular)],
            ),
            (
                vec![12, 5],
                vec![(4, Boundary::Circular), (6, Boundary::Zero)],
            ),
            (vec![20, 16], vec![(9, Boundary::Zero), (8, Boundary::Zero)]),
            (
                vec![4, 5, 6],
                vec![
                    (1, Boundary::Zero),
                    (2, Boundary::Circular),
                    (3, Boundary::Zero),
                ],
            ),
        ];
        for ((shape, ks), symmetric) in cases
            .iter()
            .flat_map(|c| [(c.clone(), false), (c.clone(), true)])
        {
            // Asymmetric taps, and symmetric ones (folded on the slab axes).
            let kernels: Vec<(Vec<f64>, Boundary)> = ks
                .iter()
                .map(|&(h, b)| {
                    let t = if symmetric {
                        symmetric_taps(h)
                    } else {
                        taps(h)
                    };
                    (t, b)
                })
                .collect();
            let len: usize = shape.iter().product();
            let f = signal(len);
            let want = reference_nd(&shape, &kernels, &f);
            let refs: Vec<(&[f64], Boundary)> =
                kernels.iter().map(|(t, b)| (t.as_slice(), *b)).collect();
            for method in [None, Some(ConvMethod::Direct), Some(ConvMethod::Fft)] {
                let mut c = ConvNd::new(&shape, &refs, method);
                if let Some(m) = method {
                    assert!(c.methods().iter().all(|&x| x == m));
                }
                let got = c.apply(&f).to_vec();
                assert_eq!(got, c.apply(&f).to_vec(), "buffers reset between calls");
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() < 1e-11,
                        "{shape:?} {method:?} i={i}: {g} vs {w}"
                    );
                }
            }
        }
    }

    #[test]
    fn smooth_lengths() {
        assert_eq!(next_smooth(1), 1);
        assert_eq!(next_smooth(7), 8);
        assert_eq!(next_smooth(101), 108);
        assert_eq!(next_smooth(1025), 1080);
    }

    #[test]
    fn crossover_prefers_direct_for_narrow_kernels() {
        assert_eq!(choose_method(100, 31), ConvMethod::Direct);
        assert_eq!(choose_method(1000, 31), ConvMethod::Direct);
        assert_eq!(choose_method(10_000, 2001), ConvMethod::Fft);
        // The measured cases (see the doc).
        assert_eq!(choose_method(100, 51), ConvMethod::Direct);
        assert_eq!(choose_method(1000, 51), ConvMethod::Direct);
        assert_eq!(choose_method(1000, 501), ConvMethod::Fft);
        assert_eq!(choose_method(10_000, 51), ConvMethod::Direct);
        assert_eq!(choose_method(10_000, 5001), ConvMethod::Fft);
    }
}
