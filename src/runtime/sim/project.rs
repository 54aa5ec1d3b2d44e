//! Projections between fields of different axes (`plan::Projection`), laid out
//! for the step: `C` (contract) is one gather over the source's samples into a
//! buffer over the shared axes in the target's order, `R` (resample) one linear
//! interpolation per shared axis that needs it, `E` (expand) one gather from the
//! final buffer per target sample. Every buffer is allocated when built.

use crate::plan::{Contract, ProjectedAxis};

/// One interpolation stage: the buffer's axis `axis` goes from `n_in` to
/// `n_out` samples; `outer` and `inner` are the products of the axis counts
/// before and after it.
#[derive(Debug, Clone)]
struct Stage {
    outer: usize,
    inner: usize,
    n_in: usize,
    /// `(i0, i1, w0, w1)` per output sample (zeros outside the source).
    table: Vec<(usize, usize, f64, f64)>,
    out: Vec<f64>,
}

/// A projection ready to run.
#[derive(Debug, Clone)]
pub(super) struct Proj {
    pub(super) from: usize,
    pub(super) weight: f64,
    contract: Contract,
    /// Source sample → position in `reduced`.
    gather: Vec<u32>,
    reduced: Vec<f64>,
    stages: Vec<Stage>,
    /// Target sample → position in the last buffer.
    scatter: Vec<u32>,
}

/// Row-major coordinates of sample `s` over `shape`.
fn coords(mut s: usize, shape: &[usize], out: &mut [usize]) {
    for a in (0..shape.len()).rev() {
        out[a] = s % shape[a];
        s /= shape[a];
    }
}

impl Proj {
    /// Lay out a projection (validated) from source `from` over `src_shape`
    /// onto a target over `dst_shape`: a field's (`plan::Projection`) or an
    /// array sensor's pattern (`plan::PatternInput`, whose gain is applied by
    /// [`Proj::add_scaled_into`]).
    pub(super) fn new(
        from: usize,
        weight: f64,
        contract: Contract,
        axes: &[Option<ProjectedAxis>],
        src_shape: &[usize],
        dst_shape: &[usize],
    ) -> Self {
        let src_len: usize = src_shape.iter().product();
        let dst_len: usize = dst_shape.iter().product();
        // The shared axes in the target's order: (target axis, source axis).
        let shared: Vec<(usize, usize)> = axes
            .iter()
            .enumerate()
            .filter_map(|(t, a)| a.as_ref().map(|a| (t, a.source)))
            .collect();
        let red_shape: Vec<usize> = shared.iter().map(|&(_, s)| src_shape[s]).collect();
        let red_len: usize = red_shape.iter().product();
        let mut c = vec![0; src_shape.len()];
        let gather = (0..src_len)
            .map(|s| {
                coords(s, src_shape, &mut c);
                shared
                    .iter()
                    .zip(&red_shape)
                    .fold(0usize, |i, (&(_, sa), &n)| i * n + c[sa]) as u32
            })
            .collect();
        let mut shape = red_shape.clone();
        let mut stages = Vec::new();
        for (k, &(t, _)) in shared.iter().enumerate() {
            let Some(tab) = &axes[t].as_ref().expect("shared").resample else {
                continue;
            };
            let n_in = shape[k];
            let table: Vec<_> = tab
                .iter()
                .map(|e| match *e {
                    None => (0, 0, 0.0, 0.0),
                    Some((i0, frac)) => (i0, (i0 + 1).min(n_in - 1), 1.0 - frac, frac),
                })
                .collect();
            let outer: usize = shape[..k].iter().product();
            let inner: usize = shape[k + 1..].iter().product();
            shape[k] = table.len();
            stages.push(Stage {
                outer,
                inner,
                n_in,
                out: vec![0.0; outer * table.len() * inner],
                table,
            });
        }
        let mut c = vec![0; dst_shape.len()];
        let scatter = (0..dst_len)
            .map(|s| {
                coords(s, dst_shape, &mut c);
                shared
                    .iter()
                    .zip(&shape)
                    .fold(0usize, |i, (&(t, _), &n)| i * n + c[t]) as u32
            })
            .collect();
        Self {
            from,
            weight,
            contract,
            gather,
            reduced: vec![0.0; red_len],
            stages,
            scatter,
        }
    }

    /// `acc[y] += weight · (E ∘ R ∘ C) f`, `f` the source's outputs.
    #[inline(always)]
    pub(super) fn add_into(&mut self, f: &[f64], acc: &mut [f64]) {
        let w = self.weight;
        self.add_scaled_into(f, acc, w);
    }

    /// `acc[y] += w · (E ∘ R ∘ C) f`.
    #[inline(always)]
    pub(super) fn add_scaled_into(&mut self, f: &[f64], acc: &mut [f64], w: f64) {
        let r = &mut self.reduced;
        match self.contract {
            Contract::Sum => {
                r.fill(0.0);
                for (&g, &v) in self.gather.iter().zip(f) {
                    r[g as usize] += v;
                }
            }
            Contract::Max => {
                r.fill(f64::NEG_INFINITY);
                for (&g, &v) in self.gather.iter().zip(f) {
                    let x = &mut r[g as usize];
                    *x = x.max(v);
                }
            }
        }
        let mut cur: &[f64] = &self.reduced;
        for st in &mut self.stages {
            let m = st.table.len();
            for o in 0..st.outer {
                for (i, &(i0, i1, w0, w1)) in st.table.iter().enumerate() {
                    let out = &mut st.out[(o * m + i) * st.inner..(o * m + i + 1) * st.inner];
                    let a = &cur[(o * st.n_in + i0) * st.inner..][..st.inner];
                    let b = &cur[(o * st.n_in + i1) * st.inner..][..st.inner];
                    for ((x, &a), &b) in out.iter_mut().zip(a).zip(b) {
                        *x = w0 * a + w1 * b;
                    }
                }
            }
            cur = &st.out;
        }
        for (a, &s) in acc.iter_mut().zip(&self.scatter) {
            *a += w * cur[s as usize];
        }
    }
}
