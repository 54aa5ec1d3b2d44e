//! Standard normal draws for Euler–Maruyama noise: the 256-layer ziggurat of
//! Marsaglia & Tsang (2000), the algorithm `rand_distr::StandardNormal` uses, with
//! its random bits taken in bulk from the element's ChaCha8 stream.
//!
//! A field needs `n` draws per step. [`fill`] asks the generator for `n` words at
//! once (ChaCha8's wide path), then runs the ziggurat's fast path — one table
//! lookup and one comparison, accepted 98.8 % of the time — over all samples in a
//! loop the compiler vectorises, and finally resolves the rejected samples one by one
//! with the full algorithm (wedges and tail), drawing fresh bits from the stream.
//! Each u64 gives the layer (low 8 bits) and a uniform in [−1, 1) (top 52 bits), as
//! in `rand_distr`. The result is exactly distributed as N(0,1) up to the 52-bit
//! resolution of the uniforms; the sequence differs from `rand_distr`'s (bulk bits,
//! deferred rejections) but is just as deterministic.

use std::sync::OnceLock;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Start of the tail, `R`, for 256 layers.
const R: f64 = 3.654_152_885_361_009;
/// Area of each layer, `V`.
const V: f64 = 0.004_928_673_233_99;

/// Layer tables: `x[0] = V/f(R)`, `x[1] = R`, …, `x[256] = 0`, `f[i] = exp(−x[i]²/2)`.
pub struct Tables {
    x: [f64; 257],
    f: [f64; 257],
}

impl std::fmt::Debug for Tables {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ziggurat tables (R = {})", self.x[1])
    }
}

/// The tables, computed once.
pub fn tables() -> &'static Tables {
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
fn open01(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 12) as f64 + 0.5) * (1.0 / 4_503_599_627_370_496.0)
}

/// Uniform in [0, 1).
#[inline]
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// The ziggurat's slow path for a draw whose fast test failed, then the full
/// algorithm with fresh bits until a value is accepted.
#[cold]
fn resolve(t: &Tables, rng: &mut ChaCha8Rng, mut bits: u64) -> f64 {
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

/// One N(0,1) draw.
#[inline]
pub fn one(t: &Tables, rng: &mut ChaCha8Rng) -> f64 {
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
/// Pass 1 (vectorised) writes the fast-path value, or NaN where the fast test
/// fails; pass 2, only when some failed, resolves each NaN from its own bits.
#[inline(always)]
pub fn fill(t: &Tables, rng: &mut ChaCha8Rng, bits: &mut [u64], out: &mut [f64]) {
    let n = out.len();
    let bits = &mut bits[..n];
    rand::RngExt::fill(rng, bits);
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
    use rand::SeedableRng;

    #[test]
    fn tables_match_the_published_ziggurat() {
        let t = tables();
        // rand_distr's ZIG_NORM_X[0], [2], [255] and ZIG_NORM_F[0].
        assert!((t.x[0] - 3.910_757_959_537_09).abs() < 1e-12, "{}", t.x[0]);
        assert!((t.x[2] - 3.449_278_298_560_964).abs() < 1e-12, "{}", t.x[2]);
        assert!((t.f[0] - 0.000_477_467_764_586_655).abs() < 1e-15);
        assert!(t.x[255] > 0.0 && t.x[255] < 0.3, "{}", t.x[255]);
    }

    /// Standard normal CDF via erfc's continued fraction-free series (enough here).
    fn phi(x: f64) -> f64 {
        // Abramowitz & Stegun 7.1.26 is too coarse; integrate the density instead.
        let (a, n) = (-12.0, 200_000);
        let h = (x - a) / n as f64;
        let pdf = |t: f64| (-0.5 * t * t).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let mut s = 0.5 * (pdf(a) + pdf(x));
        for k in 1..n {
            s += pdf(a + k as f64 * h);
        }
        s * h
    }

    #[test]
    fn draws_are_standard_normal() {
        let t = tables();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut bytes = vec![0u64; 1000];
        let mut buf = vec![0.0; 1000];
        let mut all = Vec::with_capacity(400_000);
        for k in 0..400 {
            if k % 2 == 0 {
                fill(t, &mut rng, &mut bytes, &mut buf);
                all.extend_from_slice(&buf);
            } else {
                all.extend((0..1000).map(|_| one(t, &mut rng)));
            }
        }
        let n = all.len() as f64;
        let mean = all.iter().sum::<f64>() / n;
        let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let kurt = all.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n / (var * var);
        assert!(mean.abs() < 0.006, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        assert!((kurt - 3.0).abs() < 0.05, "kurtosis {kurt}");
        // Empirical CDF at a few points, tails included (3σ/√n ≈ 0.0024).
        all.sort_by(f64::total_cmp);
        for x in [-3.5, -2.0, -1.0, -0.3, 0.0, 0.7, 1.5, 2.5, 3.7] {
            let emp = all.partition_point(|&v| v < x) as f64 / n;
            assert!(
                (emp - phi(x)).abs() < 0.0025,
                "F({x}) = {emp} vs {}",
                phi(x)
            );
        }
        assert!(
            all[0] < -4.0 && all[all.len() - 1] > 4.0,
            "tails never drawn"
        );
    }
}
