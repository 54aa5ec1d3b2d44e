//! Branch-free `exp` and sigmoid over slices that the compiler vectorises.
//!
//! `exp(x)` is `2^k · e^r` with `k = round(x / ln 2)`, `r = x − k ln 2` (Cody–Waite
//! split of ln 2) and `e^r` by a polynomial of degree 10 on `|r| ≤ ln2 / 2`: the
//! Chebyshev fit of `benches/exp_fit.py` (mpmath, 50 digits), whose error with its
//! coefficients rounded to f64 is 3.3·10⁻¹⁶ relative — as accurate as the degree-12
//! Taylor polynomial it replaces (1.6·10⁻¹⁶) for two multiply-adds fewer. The
//! argument is clamped to ±700 first (as
//! [`Sigmoid::eval`](crate::plan::Sigmoid::eval) does), so `2^k` is always a normal
//! number and no branch is needed. Measured against `f64::exp` the relative error
//! is below 1·10⁻¹⁵ over the whole range (tested).
//!
//! The sigmoid is `1/(1 + e)` with a true division. Replacing it by a division-free
//! reciprocal (a cubic first guess and three Newton steps, within one unit in the
//! last place) was measured and rejected: 14 instructions instead of one, and
//! 5–10 % slower steps on these Xeons, whose divider overlaps with the rest of the
//! loop (docs/runtime.md, "Levers").
//!
//! The polynomial uses `mul_add` (a correctly rounded fused
//! multiply-add): one instruction in the AVX2/AVX-512 builds of the step, a (slow)
//! software FMA in the baseline build — with the same bits either way, so results
//! do not depend on the instruction set.

use crate::plan::Sigmoid;

const LOG2E: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// 1.5 · 2⁵²: adding it rounds to an integer held in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// Coefficients of the degree-10 fit of `e^r` on `|r| ≤ ln2/2`, highest degree
/// first (`benches/exp_fit.py`).
const EXP_POLY: [f64; 11] = [
    2.762_635_724_144_722_3e-7,
    2.764_018_079_620_985e-6,
    2.480_150_434_699_768_6e-5,
    1.984_117_027_044_006_7e-4,
    1.388_888_893_248_859_9e-3,
    8.333_333_385_667_782e-3,
    4.166_666_666_657_314e-2,
    1.666_666_666_655_440_6e-1,
    5.000_000_000_000_006e-1,
    1.000_000_000_000_006_7,
    1.0,
];

/// `e^x` for `x` clamped to ±700, branch-free (see the module doc for accuracy).
#[inline(always)]
pub(super) fn exp(x: f64) -> f64 {
    let x = x.clamp(-700.0, 700.0);
    let kf_shifted = x * LOG2E + SHIFTER;
    let k_bits = kf_shifted.to_bits().wrapping_sub(SHIFTER.to_bits());
    let kf = kf_shifted - SHIFTER;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    // Degree-10 fit (see the module doc), Horner form, highest degree first.
    let mut p: f64 = EXP_POLY[0];
    for &c in &EXP_POLY[1..] {
        p = p.mul_add(r, c);
    }
    // 2^k: k is in [−1010, 1010], so k + 1023 is a valid biased exponent.
    let scale = f64::from_bits(k_bits.wrapping_add(1023) << 52);
    p * scale
}

/// `out[i] = f(u[i])` for the sigmoid of eq. 2.7, vectorised.
#[inline(always)]
pub(super) fn sigmoid_into(s: Sigmoid, u: &[f64], out: &mut [f64]) {
    let (beta, x0) = (s.beta, s.x0);
    for (o, &x) in out.iter_mut().zip(u) {
        *o = 1.0 / (1.0 + exp(-beta * (x - x0)));
    }
}

/// Scalar sigmoid with the same arithmetic as [`sigmoid_into`].
#[inline(always)]
pub(super) fn sigmoid(s: Sigmoid, u: f64) -> f64 {
    1.0 / (1.0 + exp(-s.beta * (u - s.x0)))
}

/// Sum with eight independent partial sums (vectorisable, deterministic order).
#[inline(always)]
pub(super) fn sum(x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for j in 0..8 {
            acc[j] += c[j];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for &v in rest {
        s += v;
    }
    s
}

/// Dot product with eight partial sums.
#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            acc[j] += x[j] * y[j];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Index of the first non-finite value, if any (an integer OR-reduction that
/// vectorises; the scan for the index runs only when one is found).
#[inline(always)]
pub(super) fn first_non_finite(x: &[f64]) -> Option<usize> {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let mut bad = 0u64;
    for &v in x {
        bad |= u64::from(v.to_bits() & EXP == EXP);
    }
    if bad == 0 {
        None
    } else {
        x.iter().position(|v| !v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std_to_1e15_relative() {
        let mut worst = 0.0f64;
        let mut x = -700.0;
        while x <= 700.0 {
            let rel = ((exp(x) - x.exp()) / x.exp()).abs();
            worst = worst.max(rel);
            x += 0.013_7;
        }
        for x in [0.0, 1e-300, -1e-300, 0.5, -0.5, 1.0, 700.0, -700.0] {
            let rel = ((exp(x) - f64::exp(x)) / f64::exp(x)).abs();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
    }

    #[test]
    fn exp_clamps_and_propagates_nan() {
        assert_eq!(exp(1e6), exp(700.0));
        assert_eq!(exp(-1e6), exp(-700.0));
        assert!(exp(-1e6) > 0.0);
        assert!(exp(f64::NAN).is_nan());
    }

    #[test]
    fn sigmoid_matches_plan_eval() {
        let s = Sigmoid { beta: 4.0, x0: 0.3 };
        let u: Vec<f64> = (0..1000).map(|i| -50.0 + 0.1 * f64::from(i)).collect();
        let mut f = vec![0.0; u.len()];
        sigmoid_into(s, &u, &mut f);
        for (x, y) in u.iter().zip(&f) {
            let e = s.eval(*x);
            assert!(
                (y - e).abs() <= 1e-15 * e.max(1e-300) + 1e-300,
                "{x}: {y} vs {e}"
            );
            assert_eq!(sigmoid(s, *x), *y);
        }
    }

    #[test]
    fn sums_and_scans() {
        let x: Vec<f64> = (0..37).map(f64::from).collect();
        assert_eq!(sum(&x), 666.0);
        assert_eq!(dot(&x, &x), (0..37).map(|i| f64::from(i * i)).sum::<f64>());
        assert_eq!(first_non_finite(&x), None);
        let mut y = x.clone();
        y[21] = f64::INFINITY;
        y[30] = f64::NAN;
        assert_eq!(first_non_finite(&y), Some(21));
    }
}
