//! Standard normal draws for Euler–Maruyama noise: the 256-layer ziggurat of
//! Marsaglia & Tsang (2000), the algorithm `rand_distr::StandardNormal` uses, fed by
//! a [`Stream`]: eight xoshiro256++ generators side by side (one per vector lane)
//! plus one more for single draws and the ziggurat's rejections.
//!
//! A field needs `n` draws per step. [`fill`] advances the eight lanes together —
//! 64-bit adds, shifts, rotates and XORs in vector registers (one AVX-512 or two
//! AVX2 registers per state word, by intrinsics chosen at run time) — writing `n`
//! words, then runs the ziggurat's fast path (one table lookup and one comparison,
//! accepted 98.8 % of the time) over all samples in a second vectorised loop, and
//! finally resolves the rejected samples one by one with the full algorithm (wedges
//! and tail), drawing fresh bits from the stream's side generator. Each u64 gives
//! the layer (low 8 bits) and a uniform in [−1, 1) (top 52 bits), as in `rand_distr`.
//! The result is exactly distributed as N(0,1) up to the 52-bit resolution of the
//! uniforms. Only integer operations, one multiplication and comparisons touch a
//! fast-path draw, and the slow path is scalar code calling `ln`/`exp` from the
//! platform's libm, so the draws are bit-identical whichever instruction set the
//! step was compiled for.
//!
//! Seeding: a stream is keyed by the run's seed and a 64-bit stream number; the
//! 9 × 256 state bits are consecutive SplitMix64 outputs (the seeding xoshiro's
//! authors recommend) started at `mix(mix(seed) ^ stream)`, `mix` being SplitMix64's
//! bijective finaliser — so distinct streams of one seed start at distinct keys.
//! A stream is plain data (`Clone` is a snapshot); its sequence depends only on the
//! seed, the stream number and the lengths asked for.
//!
//! xoshiro256++ (Blackman & Vigna 2019) has period 2²⁵⁶ − 1 and passes BigCrush and
//! PractRand in every bit, low ones included (the `+` variant's low bits are weak,
//! and the ziggurat takes its layer from them).

use std::sync::OnceLock;

/// Generators advanced together by [`Stream::fill_bits`].
pub(super) const LANES: usize = 8;

/// One element's noise: [`LANES`] xoshiro256++ states in structure-of-arrays form
/// (`lanes[j][l]` is word `j` of lane `l`) and a side generator.
#[derive(Clone, PartialEq, Eq)]
pub(super) struct Stream {
    lanes: [[u64; LANES]; 4],
    side: [u64; 4],
}

impl std::fmt::Debug for Stream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Stream({:016x}…)", self.side[0])
    }
}

const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// SplitMix64's finaliser (a bijection of u64).
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One xoshiro256++ step of the state `s`, returning the output.
#[inline(always)]
fn xoshiro(s: &mut [u64; 4]) -> u64 {
    let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
    let t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = s[3].rotate_left(45);
    out
}

/// One xoshiro256++ step of every lane (the same operations as [`xoshiro`], lane
/// by lane, in a loop the compiler vectorises).
#[inline(always)]
fn advance(s: &mut [[u64; LANES]; 4]) -> [u64; LANES] {
    let [s0, s1, s2, s3] = s;
    let mut r = [0u64; LANES];
    for l in 0..LANES {
        r[l] = s0[l]
            .wrapping_add(s3[l])
            .rotate_left(23)
            .wrapping_add(s0[l]);
        let t = s1[l] << 17;
        s2[l] ^= s0[l];
        s3[l] ^= s1[l];
        s1[l] ^= s2[l];
        s0[l] ^= s3[l];
        s2[l] ^= t;
        s3[l] = s3[l].rotate_left(45);
    }
    r
}

impl Stream {
    /// The stream numbered `stream` of the run keyed by `seed`.
    pub(super) fn new(seed: u64, stream: u64) -> Self {
        let mut sm = mix(mix(seed) ^ stream);
        let mut next = || {
            sm = sm.wrapping_add(GOLDEN);
            mix(sm)
        };
        let mut lanes = [[0u64; LANES]; 4];
        for l in 0..LANES {
            for word in lanes.iter_mut() {
                word[l] = next();
            }
        }
        let side = [next(), next(), next(), next()];
        Self { lanes, side }
    }

    /// A stream with the given raw states (for tests against the reference
    /// implementation; an all-zero lane would stay zero).
    #[cfg(test)]
    pub(super) fn from_states(lanes: [[u64; 4]; LANES], side: [u64; 4]) -> Self {
        let mut s = [[0u64; LANES]; 4];
        for (l, st) in lanes.iter().enumerate() {
            for j in 0..4 {
                s[j][l] = st[j];
            }
        }
        Self { lanes: s, side }
    }

    /// Next word of the side generator (single draws, rejections).
    #[inline]
    pub(super) fn next_u64(&mut self) -> u64 {
        xoshiro(&mut self.side)
    }

    /// Fill `out` with words from the lanes: word `i` comes from lane `i % LANES`,
    /// each lane advancing once per block of [`LANES`] words; a last partial block
    /// still advances every lane (its extra words are dropped), so the stream's
    /// position depends only on the lengths asked for.
    ///
    /// Three implementations of the same integer arithmetic, picked by the CPU
    /// (the words are the same bits whichever runs, tested): AVX-512 and AVX2 with
    /// explicit intrinsics (one resp. two registers per state word) and the
    /// portable loop over the lanes, which the compiler leaves scalar (it does not
    /// vectorise the rotates).
    #[inline]
    pub(super) fn fill_bits(&mut self, out: &mut [u64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F.
                return unsafe { fill_avx512(&mut self.lanes, out) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2.
                return unsafe { fill_avx2(&mut self.lanes, out) };
            }
        }
        fill_lanes(&mut self.lanes, out);
    }
}

/// [`Stream::fill_bits`] on `s`, in portable code.
#[inline(always)]
fn fill_lanes(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    // A local copy, so the state stays in registers across the loop.
    let mut st = *s;
    let mut chunks = out.chunks_exact_mut(LANES);
    for c in &mut chunks {
        c.copy_from_slice(&advance(&mut st));
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let r = advance(&mut st);
        rest.copy_from_slice(&r[..rest.len()]);
    }
    *s = st;
}

/// [`Stream::fill_bits`] with AVX-512F intrinsics: each state word is one 8-lane
/// register, rotated with `vprolq`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn fill_avx512(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    use std::arch::x86_64::{
        __m512i, _mm512_add_epi64, _mm512_loadu_si512, _mm512_rol_epi64, _mm512_slli_epi64,
        _mm512_storeu_si512, _mm512_xor_si512,
    };
    // SAFETY (loads and stores): every pointer is to LANES = 8 in-bounds u64 of
    // `s` or of a local `[u64; LANES]`; the unaligned forms need no alignment.
    let load = |w: &[u64; LANES]| unsafe { _mm512_loadu_si512(w.as_ptr().cast::<__m512i>()) };
    let [mut s0, mut s1, mut s2, mut s3] = [load(&s[0]), load(&s[1]), load(&s[2]), load(&s[3])];
    let mut block = || {
        let r = _mm512_add_epi64(_mm512_rol_epi64::<23>(_mm512_add_epi64(s0, s3)), s0);
        let t = _mm512_slli_epi64::<17>(s1);
        s2 = _mm512_xor_si512(s2, s0);
        s3 = _mm512_xor_si512(s3, s1);
        s1 = _mm512_xor_si512(s1, s2);
        s0 = _mm512_xor_si512(s0, s3);
        s2 = _mm512_xor_si512(s2, t);
        s3 = _mm512_rol_epi64::<45>(s3);
        let mut w = [0u64; LANES];
        unsafe { _mm512_storeu_si512(w.as_mut_ptr().cast::<__m512i>(), r) };
        w
    };
    let mut chunks = out.chunks_exact_mut(LANES);
    for c in &mut chunks {
        c.copy_from_slice(&block());
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let r = block();
        rest.copy_from_slice(&r[..rest.len()]);
    }
    for (w, v) in s.iter_mut().zip([s0, s1, s2, s3]) {
        unsafe { _mm512_storeu_si512(w.as_mut_ptr().cast::<__m512i>(), v) };
    }
}

/// [`Stream::fill_bits`] with AVX2 intrinsics: each state word is two 4-lane
/// registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fill_avx2(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    use std::arch::x86_64::{
        __m256i, _mm256_add_epi64, _mm256_loadu_si256, _mm256_or_si256, _mm256_slli_epi64,
        _mm256_srli_epi64, _mm256_storeu_si256, _mm256_xor_si256,
    };
    macro_rules! rotl {
        ($x:expr, $k:literal) => {
            _mm256_or_si256(
                _mm256_slli_epi64::<$k>($x),
                _mm256_srli_epi64::<{ 64 - $k }>($x),
            )
        };
    }
    // SAFETY (loads and stores): every pointer is to 4 in-bounds u64 of `s` or of
    // a local `[u64; LANES]`; the unaligned forms need no alignment.
    let load = |w: &[u64; LANES], h: usize| unsafe {
        _mm256_loadu_si256(w.as_ptr().add(4 * h).cast::<__m256i>())
    };
    let mut st = [
        [load(&s[0], 0), load(&s[0], 1)],
        [load(&s[1], 0), load(&s[1], 1)],
        [load(&s[2], 0), load(&s[2], 1)],
        [load(&s[3], 0), load(&s[3], 1)],
    ];
    let block = |st: &mut [[__m256i; 2]; 4]| {
        let mut r = [0u64; LANES];
        for h in 0..2 {
            let [s0, s1, s2, s3] = [st[0][h], st[1][h], st[2][h], st[3][h]];
            let out = _mm256_add_epi64(rotl!(_mm256_add_epi64(s0, s3), 23), s0);
            let t = _mm256_slli_epi64::<17>(s1);
            let s2 = _mm256_xor_si256(s2, s0);
            let s3 = _mm256_xor_si256(s3, s1);
            let s1 = _mm256_xor_si256(s1, s2);
            let s0 = _mm256_xor_si256(s0, s3);
            let s2 = _mm256_xor_si256(s2, t);
            let s3 = rotl!(s3, 45);
            *st = {
                let mut n = *st;
                n[0][h] = s0;
                n[1][h] = s1;
                n[2][h] = s2;
                n[3][h] = s3;
                n
            };
            unsafe { _mm256_storeu_si256(r.as_mut_ptr().add(4 * h).cast::<__m256i>(), out) };
        }
        r
    };
    let mut chunks = out.chunks_exact_mut(LANES);
    for c in &mut chunks {
        c.copy_from_slice(&block(&mut st));
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let r = block(&mut st);
        rest.copy_from_slice(&r[..rest.len()]);
    }
    for (w, halves) in s.iter_mut().zip(st) {
        for (h, v) in halves.into_iter().enumerate() {
            unsafe { _mm256_storeu_si256(w.as_mut_ptr().add(4 * h).cast::<__m256i>(), v) };
        }
    }
}

/// Start of the tail, `R`, for 256 layers.
const R: f64 = 3.654_152_885_361_009;
/// Area of each layer, `V`.
const V: f64 = 0.004_928_673_233_99;

/// Layer tables: `x[0] = V/f(R)`, `x[1] = R`, …, `x[256] = 0`, `f[i] = exp(−x[i]²/2)`.
pub(super) struct Tables {
    x: [f64; 257],
    f: [f64; 257],
}

impl std::fmt::Debug for Tables {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ziggurat tables (R = {})", self.x[1])
    }
}

/// The tables, computed once.
pub(super) fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let pdf = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; 257];
        x[0] = V / pdf(R);
        x[1] = R;
        for i in 2..256 {
            x[i] = (-2.0 * (V / x[i - 1] + pdf(x[i - 1])).ln()).sqrt();
        }
        x[256] = 0.0;
        let mut f = [0.0; 257];
        for i in 0..257 {
            f[i] = pdf(x[i]);
        }
        Tables { x, f }
    })
}

/// Uniform in [−1, 1) from the top 52 bits, exactly as `rand_distr` makes it.
#[inline(always)]
fn signed_unit(bits: u64) -> f64 {
    f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0
}

/// Uniform in (0, 1).
#[inline]
fn open01(rng: &mut Stream) -> f64 {
    ((rng.next_u64() >> 12) as f64 + 0.5) * (1.0 / 4_503_599_627_370_496.0)
}

/// Uniform in [0, 1).
#[inline]
fn unit(rng: &mut Stream) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// The ziggurat's slow path for a draw whose fast test failed, then the full
/// algorithm with fresh bits until a value is accepted.
#[cold]
fn resolve(t: &Tables, rng: &mut Stream, mut bits: u64) -> f64 {
    loop {
        let i = (bits & 0xff) as usize;
        let u = signed_unit(bits);
        let x = u * t.x[i];
        if x.abs() < t.x[i + 1] {
            return x;
        }
        if i == 0 {
            // Tail beyond R (Marsaglia 1964).
            let (mut xt, mut yt) = (1.0f64, 0.0f64);
            while -2.0 * yt < xt * xt {
                xt = open01(rng).ln() / R;
                yt = open01(rng).ln();
            }
            return if u < 0.0 { xt - R } else { R - xt };
        }
        if t.f[i + 1] + (t.f[i] - t.f[i + 1]) * unit(rng) < (-0.5 * x * x).exp() {
            return x;
        }
        bits = rng.next_u64();
    }
}

/// One N(0,1) draw, from the stream's side generator.
#[inline]
pub(super) fn one(t: &Tables, rng: &mut Stream) -> f64 {
    let bits = rng.next_u64();
    let i = (bits & 0xff) as usize;
    let x = signed_unit(bits) * t.x[i];
    if x.abs() < t.x[i + 1] {
        x
    } else {
        resolve(t, rng, bits)
    }
}

/// Fill `out` with N(0,1) draws; `bits` is scratch of at least `out.len()` words.
///
/// Pass 1 draws the words from the lanes ([`Stream::fill_bits`]); pass 2
/// (vectorised, table lookups as gathers) writes the fast-path value, or NaN where
/// the fast test fails; pass 3, only when some failed, resolves each NaN from its
/// own bits and the side generator.
#[inline(always)]
pub(super) fn fill(t: &Tables, rng: &mut Stream, bits: &mut [u64], out: &mut [f64]) {
    let n = out.len();
    let bits = &mut bits[..n];
    rng.fill_bits(bits);
    let mut rejected = false;
    for (o, &b) in out.iter_mut().zip(bits.iter()) {
        let i = (b & 0xff) as usize;
        let x = signed_unit(b) * t.x[i];
        let ok = x.abs() < t.x[i + 1];
        rejected |= !ok;
        *o = if ok { x } else { f64::NAN };
    }
    if rejected {
        for (o, &b) in out.iter_mut().zip(bits.iter()) {
            if o.is_nan() {
                *o = resolve(t, rng, b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_match_the_published_ziggurat() {
        let t = tables();
        // rand_distr's ZIG_NORM_X[0], [2], [255] and ZIG_NORM_F[0].
        assert!((t.x[0] - 3.910_757_959_537_09).abs() < 1e-12, "{}", t.x[0]);
        assert!((t.x[2] - 3.449_278_298_560_964).abs() < 1e-12, "{}", t.x[2]);
        assert!((t.f[0] - 0.000_477_467_764_586_655).abs() < 1e-15);
        assert!(t.x[255] > 0.0 && t.x[255] < 0.3, "{}", t.x[255]);
    }

    #[test]
    fn lanes_are_xoshiro256plusplus() {
        // The reference implementation's first outputs from state [1, 2, 3, 4]
        // (rotl(1 + 4, 23) + 1 = 41943041, then 58720359).
        let mut s = [1u64, 2, 3, 4];
        assert_eq!(xoshiro(&mut s), 41_943_041);
        assert_eq!(xoshiro(&mut s), 58_720_359);
        // Each lane of the vectorised path is the scalar generator.
        let states: [[u64; 4]; LANES] =
            std::array::from_fn(|l| [1 + l as u64, 2 * l as u64 + 2, 3, 4 + 7 * l as u64]);
        let mut st = Stream::from_states(states, [5, 6, 7, 8]);
        let mut words = vec![0u64; 8 * 5 + 3];
        st.fill_bits(&mut words);
        let mut scalar = states;
        for (i, &w) in words.iter().enumerate() {
            assert_eq!(w, xoshiro(&mut scalar[i % LANES]), "word {i}");
        }
        // The partial last block advanced every lane once.
        let mut next = [0u64; LANES];
        st.fill_bits(&mut next);
        for (l, &w) in next.iter().enumerate() {
            if l >= 3 {
                xoshiro(&mut scalar[l]); // the dropped word of the partial block
            }
            assert_eq!(w, xoshiro(&mut scalar[l]), "lane {l}");
        }
        let mut side = [5u64, 6, 7, 8];
        assert_eq!(st.next_u64(), xoshiro(&mut side));
        // The portable path gives the words the CPU's path gave.
        let mut fresh = Stream::from_states(states, [5, 6, 7, 8]);
        let mut portable = vec![0u64; words.len()];
        fill_lanes(&mut fresh.lanes, &mut portable);
        assert_eq!(portable, words);
    }

    #[test]
    fn streams_are_keyed_by_seed_and_number_and_clone_as_snapshots() {
        let a = Stream::new(1, 2 << 32);
        assert_eq!(a, Stream::new(1, 2 << 32));
        assert_ne!(a, Stream::new(2, 2 << 32));
        assert_ne!(a, Stream::new(1, (2 << 32) | 1));
        assert_ne!(a, Stream::new(1, 1 << 32));
        let t = tables();
        let (mut x, mut bits) = (vec![0.0; 37], vec![0u64; 37]);
        let mut b = a.clone();
        fill(t, &mut b.clone(), &mut bits, &mut x);
        let first = x.clone();
        fill(t, &mut b, &mut bits, &mut x);
        assert_eq!(x, first, "a clone replays the stream");
        fill(t, &mut b, &mut bits, &mut x);
        assert_ne!(x, first, "the stream moves on");
    }

    /// erfc by Numerical Recipes' Chebyshev fit (`erfcc`, fractional error below
    /// 1.2e-7 everywhere).
    fn erfc(x: f64) -> f64 {
        let z = x.abs();
        let t = 1.0 / (1.0 + 0.5 * z);
        let p = -z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77))))))));
        let r = t * p.exp();
        if x >= 0.0 { r } else { 2.0 - r }
    }

    /// Standard normal CDF.
    fn phi(x: f64) -> f64 {
        0.5 * erfc(-x / std::f64::consts::SQRT_2)
    }

    /// The density integrated numerically (Simpson), to check `phi`.
    fn phi_by_quadrature(x: f64) -> f64 {
        let (a, n) = (-12.0, 20_000);
        let h = (x - a) / n as f64;
        let pdf = |t: f64| (-0.5 * t * t).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let mut s = pdf(a) + pdf(x);
        for k in 1..n {
            s += if k % 2 == 1 { 4.0 } else { 2.0 } * pdf(a + k as f64 * h);
        }
        s * h / 3.0
    }

    /// 10⁶ draws, half through `fill` (lengths 100 and 37, so partial blocks
    /// and rejections occur) and half through `one`.
    fn draws(seed: u64, stream: u64) -> Vec<f64> {
        let t = tables();
        let mut rng = Stream::new(seed, stream);
        let mut bits = vec![0u64; 100];
        let mut buf = vec![0.0; 100];
        let mut all = Vec::with_capacity(1_000_000);
        while all.len() < 500_000 {
            let n = if all.len() % 3 == 0 { 100 } else { 37 };
            fill(t, &mut rng, &mut bits, &mut buf[..n]);
            all.extend_from_slice(&buf[..n]);
        }
        all.truncate(500_000);
        while all.len() < 1_000_000 {
            all.push(one(t, &mut rng));
        }
        all
    }

    #[test]
    fn draws_are_standard_normal_by_moments_and_kolmogorov_smirnov() {
        for x in [-5.0, -2.5, -1.0, -0.2, 0.0, 0.4, 1.3, 3.0] {
            assert!((phi(x) - phi_by_quadrature(x)).abs() < 1e-7, "Φ({x})");
        }
        for (seed, stream) in [(11, 2 << 32), (0, 1 << 32)] {
            let mut all = draws(seed, stream);
            let n = all.len() as f64;
            let mean = all.iter().sum::<f64>() / n;
            let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
            let skew = all.iter().map(|x| (x - mean).powi(3)).sum::<f64>() / n / var.powf(1.5);
            let kurt = all.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n / (var * var);
            // Standard errors at n = 10⁶: mean 0.001, variance 0.0014, skewness
            // 0.0024, kurtosis 0.0049; the bounds are about 4 of them.
            assert!(mean.abs() < 0.004, "mean {mean}");
            assert!((var - 1.0).abs() < 0.006, "variance {var}");
            assert!(skew.abs() < 0.01, "skewness {skew}");
            assert!((kurt - 3.0).abs() < 0.02, "kurtosis {kurt}");
            // Kolmogorov–Smirnov: D·√n above 1.95 has probability 0.001.
            all.sort_by(f64::total_cmp);
            let mut d = 0.0f64;
            for (i, &x) in all.iter().enumerate() {
                let p = phi(x);
                d = d
                    .max((p - i as f64 / n).abs())
                    .max(((i + 1) as f64 / n - p).abs());
            }
            let ks = d * n.sqrt();
            assert!(
                ks < 1.95,
                "seed {seed}: KS statistic D·√n = {ks:.3} (D = {d:.2e})"
            );
            assert!(
                all[0] < -4.0 && all[all.len() - 1] > 4.0,
                "tails never drawn"
            );
        }
    }

    /// Pearson correlation of two equally long samples.
    fn corr(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            sab += (x - ma) * (y - mb);
            saa += (x - ma) * (x - ma);
            sbb += (y - mb) * (y - mb);
        }
        sab / (saa * sbb).sqrt()
    }

    #[test]
    fn element_streams_and_lanes_are_uncorrelated() {
        // Neighbouring streams of one seed (fields 0 and 1, node 0 and field 0),
        // the same stream under neighbouring seeds, lags within a stream (lag 1
        // crosses lanes, lag 8 is the same lane's next word). Under independence
        // r·√n is standard normal; 4.5 is exceeded with probability 7e-6.
        let a = draws(1, 2 << 32);
        let pairs = [
            ("field 0 vs field 1", draws(1, (2 << 32) | 1)),
            ("field 0 vs node 0", draws(1, 1 << 32)),
            ("seed 1 vs seed 2", draws(2, 2 << 32)),
        ];
        let n = a.len();
        for (what, b) in &pairs {
            let r = corr(&a, b);
            assert!(r.abs() * (n as f64).sqrt() < 4.5, "{what}: r = {r:.2e}");
            // Squares too: a dependence of magnitudes shows there.
            let (a2, b2): (Vec<f64>, Vec<f64>) =
                a.iter().zip(b).map(|(x, y)| (x * x, y * y)).unzip();
            let r2 = corr(&a2, &b2);
            assert!(
                r2.abs() * (n as f64).sqrt() < 4.5,
                "{what} (squares): r = {r2:.2e}"
            );
        }
        for lag in [1, 7, 8, 100] {
            let r = corr(&a[..n - lag], &a[lag..]);
            assert!(r.abs() * (n as f64).sqrt() < 4.5, "lag {lag}: r = {r:.2e}");
        }
    }
}
