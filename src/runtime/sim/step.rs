//! One step of the integrator (the order is the module doc's): derived values,
//! drifts, updates, motors. Nothing here allocates.

use std::sync::Arc;

use super::{FieldStatic, NodeNode, Simulation, Static, StepError};
use crate::plan::{ElementKind, InputPlan, Signal};
use crate::runtime::timing::{self, TimingParams};
use crate::runtime::{math, normal};

impl Simulation {
    /// Value of a signal from the derived values of the current state.
    #[inline]
    fn sig(&self, s: Signal) -> f64 {
        match s {
            Signal::Const(c) => c,
            Signal::Sensor(i) => self.sensors[i.index()],
            Signal::NodeOutput(i) => self.f_nodes[i.index()],
            Signal::NodeActivation(i) => self.u_nodes[i.index()],
            Signal::Readout(i) => self.readouts[i.index()],
            Signal::Timing(i, v) => self.timing_var(i, v),
            Signal::Select(i) => self.selects[i.index()],
        }
    }

    /// Node outputs and selects from the current state.
    #[inline(always)]
    pub(super) fn node_outputs_and_selects(&mut self) {
        let st = &*self.st;
        for (((f, &u), &b), &x0) in self
            .f_nodes
            .iter_mut()
            .zip(&self.u_nodes)
            .zip(&st.node_beta)
            .zip(&st.node_x0)
        {
            *f = 1.0 / (1.0 + math::exp(-b * (u - x0)));
        }
        for i in 0..st.selects.len() {
            let sel = &st.selects[i];
            let (mut num, mut den) = (0.0, 0.0);
            for &(g, v) in &sel.cases {
                let g = self.sig(g);
                num += g * self.sig(v);
                den += g;
            }
            // Gated choice: (Σ g_i v_i + w0·default) / (Σ g_i + w0), w0 = max(0, 1 − Σ g_i).
            let w0 = (1.0 - den).max(0.0);
            num += w0 * self.sig(sel.default);
            den += w0;
            self.selects[i] = num / den;
        }
    }

    pub(super) fn eval_motors(&mut self) {
        for i in 0..self.motors.len() {
            self.motors[i] = self.sig(self.st.motors[i]);
        }
    }

    /// Value of a homogeneous input: a boost `weight · g(signal)` or a `Near`
    /// input (`InputPlan::near_value`); 0 for a Gaussian (never passed here).
    #[inline(always)]
    fn homogeneous(&self, inp: InputPlan) -> f64 {
        match inp {
            InputPlan::Boost {
                signal,
                weight,
                sigmoid,
            } => {
                let v = self.sig(signal);
                weight * sigmoid.map_or(v, |s| math::sigmoid(s, v))
            }
            InputPlan::Near {
                a,
                b,
                within,
                weight,
            } => InputPlan::near_value(self.sig(a), self.sig(b), within, weight),
            InputPlan::Window {
                signal,
                above,
                below,
                weight,
            } => {
                InputPlan::window_value(self.sig(signal), self.sig(above), self.sig(below), weight)
            }
            InputPlan::Gauss { .. } | InputPlan::GaussAxes { .. } => 0.0,
        }
    }

    #[inline(always)]
    pub(super) fn step_impl(&mut self) -> Result<(), StepError> {
        let st = Arc::clone(&self.st);
        let st = &*st;
        let t_new = (self.step + 1) as f64 * st.dt;

        // 1. Derived values. Node outputs and selects were computed at the end of the
        //    last step; sensors may have changed since, so selects are re-evaluated.
        self.node_outputs_and_selects();
        for (k, fs) in st.fields.iter().enumerate() {
            let r = fs.offset..fs.offset + fs.n;
            math::sigmoid_into(
                fs.sigmoid,
                &self.u_fields[r.clone()],
                &mut self.f_fields[r.clone()],
            );
            self.f_sums[k] = math::sum(&self.f_fields[r]);
        }

        // 2. Drifts from the current state.
        let nn = self.u_nodes.len();
        for i in 0..nn {
            self.node_drift[i] = st.node_bias[i] - self.u_nodes[i];
        }
        match &st.node_node {
            NodeNode::Dense(w) => {
                for (i, row) in w.chunks_exact(nn).enumerate() {
                    self.node_drift[i] += math::dot(row, &self.f_nodes);
                }
            }
            NodeNode::Sparse(v) => {
                for &(to, from, w) in v {
                    self.node_drift[to] += w * self.f_nodes[from];
                }
            }
        }
        for &(to, from, w) in &st.field_node {
            self.node_drift[to] += w * self.f_sums[from];
        }
        for &(to, inp) in &st.node_inputs {
            self.node_drift[to] += self.homogeneous(inp);
        }
        for (k, fs) in st.fields.iter().enumerate() {
            let mut h = fs.bias - fs.global * self.f_sums[k];
            for &(from, w) in &fs.node_in {
                h += w * self.f_nodes[from];
            }
            self.field_h[k] = h;
        }
        for (j, &(target, inp)) in st.field_inputs.iter().enumerate() {
            match inp {
                InputPlan::Boost { .. } | InputPlan::Near { .. } | InputPlan::Window { .. } => {
                    self.field_h[target] += self.homogeneous(inp);
                }
                InputPlan::Gauss {
                    center,
                    amplitude,
                    sigma,
                    circular,
                    gain,
                } => {
                    self.gauss_amp[j] = amplitude * gain.map_or(1.0, |g| self.sig(g));
                    let c = self.sig(center);
                    let cache = &mut self.gauss[j];
                    if !cache.valid || cache.center_bits != c.to_bits() {
                        let dim = &st.fields[target];
                        // Centre in samples; σ in samples.
                        let (min, step, _) = st.dims[target][0];
                        let cs = (c - min) / step;
                        gauss_profile(&mut cache.profile, cs, sigma, circular, dim.n);
                        cache.center_bits = c.to_bits();
                        cache.valid = true;
                    }
                }
                InputPlan::GaussAxes {
                    axes,
                    amplitude,
                    gain,
                } => {
                    self.gauss_amp[j] = amplitude * gain.map_or(1.0, |g| self.sig(g));
                    let mut changed = !self.gauss[j].valid;
                    for (a, ga) in axes.iter().enumerate() {
                        let Some(ga) = ga else { continue };
                        let c = self.sig(ga.center);
                        let cache = &mut self.gauss[j];
                        if !cache.valid || cache.axis_bits[a] != c.to_bits() {
                            let (min, step, n) = st.dims[target][a];
                            let cs = (c - min) / step;
                            gauss_profile(
                                &mut cache.axis_profiles[a],
                                cs,
                                ga.sigma,
                                ga.circular,
                                n,
                            );
                            cache.axis_bits[a] = c.to_bits();
                            changed = true;
                        }
                    }
                    if changed {
                        let cache = &mut self.gauss[j];
                        outer_product(&mut cache.profile, &cache.axis_profiles, &st.dims[target]);
                        cache.valid = true;
                    }
                }
            }
        }
        for (j, &(w, gain)) in st.patterns.iter().enumerate() {
            self.pattern_gain[j] = w * gain.map_or(1.0, |g| self.sig(g));
        }
        for (r, (field, _, pos)) in st.readouts.iter().enumerate() {
            let fs = &st.fields[*field];
            let f = &self.f_fields[fs.offset..fs.offset + fs.n];
            self.readout_target[r] = (self.f_sums[*field], math::dot(pos, f));
        }
        for (i, tp) in st.timings.iter().enumerate() {
            self.timing_in[i] = tp.reads.map(|&s| self.sig(s));
        }

        // 3. Updates.
        for i in 0..nn {
            let z = if st.node_b[i] != 0.0 {
                normal::one(st.zig, &mut self.rng_nodes[i])
            } else {
                0.0
            };
            self.u_nodes[i] += st.node_a[i] * self.node_drift[i] + st.node_b[i] * z;
        }
        if let Some(i) = math::first_non_finite(&self.u_nodes) {
            return Err(StepError::NonFinite {
                kind: ElementKind::Node,
                name: st.node_names[i].clone(),
                sample: None,
                value: self.u_nodes[i],
                t: t_new,
            });
        }
        for (k, fs) in st.fields.iter().enumerate() {
            self.update_field(st, k, fs);
            let u = &self.u_fields[fs.offset..fs.offset + fs.n];
            if let Some(i) = math::first_non_finite(u) {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Field,
                    name: st.field_names[k].clone(),
                    sample: Some(i),
                    value: u[i],
                    t: t_new,
                });
            }
        }
        for (r, &(_, tau, _)) in st.readouts.iter().enumerate() {
            let (sf, sxf) = self.readout_target[r];
            self.readouts[r] = readout_step(self.readouts[r], sf, sxf, st.dt / tau);
            if !self.readouts[r].is_finite() {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Readout,
                    name: st.readout_names[r].clone(),
                    sample: None,
                    value: self.readouts[r],
                    t: t_new,
                });
            }
        }
        for (i, tp) in st.timings.iter().enumerate() {
            let p: &TimingParams = &tp.params;
            let z = if p.noise != 0.0 {
                let r = &mut self.rng_timings[i];
                [normal::one(st.zig, r), normal::one(st.zig, r)]
            } else {
                [0.0; 2]
            };
            let inp = self.timing_in[i];
            self.timing_seen[i] = (inp.target, inp.post);
            timing::step(p, &mut self.timings[i], &inp, st.dt, z);
            let s = &self.timings[i];
            if let Some((var, v)) = [("x", s.x), ("y", s.y), ("x_init", s.x_init)]
                .into_iter()
                .find(|(_, v)| !v.is_finite())
            {
                return Err(StepError::NonFinite {
                    kind: ElementKind::Timing,
                    name: format!("{}.{var}", st.timing_names[i]),
                    sample: None,
                    value: v,
                    t: t_new,
                });
            }
        }
        self.step += 1;

        // 4. Motors from the new state.
        self.node_outputs_and_selects();
        self.eval_motors();
        Ok(())
    }

    /// Form field `k`'s drift from the outputs of step 1 and apply it.
    #[inline(always)]
    fn update_field(&mut self, st: &Static, k: usize, fs: &FieldStatic) {
        let n = fs.n;
        let r = fs.offset..fs.offset + n;
        let acc = &mut self.field_acc[..n];
        match &mut self.convs[k] {
            Some(c) => acc.copy_from_slice(c.apply(&self.f_fields[r.clone()])),
            None => acc.fill(0.0),
        }
        for &j in &fs.inputs {
            if let InputPlan::Gauss { .. } | InputPlan::GaussAxes { .. } = st.field_inputs[j].1 {
                let amp = self.gauss_amp[j];
                for (a, &p) in acc.iter_mut().zip(&self.gauss[j].profile) {
                    *a += amp * p;
                }
            }
        }
        for &j in &fs.field_in {
            let ff = &st.field_field[j];
            let src = &st.fields[ff.from];
            let f = &self.f_fields[src.offset..src.offset + src.n];
            let w = ff.weight;
            match &ff.table {
                None => {
                    for (a, &v) in acc.iter_mut().zip(f) {
                        *a += w * v;
                    }
                }
                Some(tab) => {
                    for (a, &(i0, i1, w0, w1)) in acc.iter_mut().zip(tab) {
                        *a += w * (w0 * f[i0] + w1 * f[i1]);
                    }
                }
            }
        }
        for &j in &fs.proj_in {
            let p = &mut self.projs[j];
            let src = &st.fields[p.from];
            p.add_into(&self.f_fields[src.offset..src.offset + src.n], acc);
        }
        for &j in &fs.pattern_in {
            let p = &mut self.pattern_projs[j];
            p.add_scaled_into(&self.arrays[p.from], acc, self.pattern_gain[j]);
        }
        let (a, b, h) = (fs.a, fs.b, self.field_h[k]);
        let u = &mut self.u_fields[r];
        if b != 0.0 {
            let z = &mut self.noise[..n];
            normal::fill(st.zig, &mut self.rng_fields[k], &mut self.noise_bits, z);
            for ((u, &d), &z) in u.iter_mut().zip(acc.iter()).zip(z.iter()) {
                *u += a * (h - *u + d) + b * z;
            }
        } else {
            for (u, &d) in u.iter_mut().zip(acc.iter()) {
                *u += a * (h - *u + d);
            }
        }
    }
}

/// One step of eq. 3.10 by its exact solution for frozen `f` (see the module doc):
/// `rate = dt/τ`, `sf = Σ f`, `sxf = Σ x_i f_i`.
pub(crate) fn readout_step(x: f64, sf: f64, sxf: f64, rate: f64) -> f64 {
    if sf < 1e-9 {
        return x;
    }
    let x_inf = sxf / sf;
    x_inf + (x - x_inf) * (-rate * sf).exp()
}

/// Unit Gaussian `exp(−d²/2σ²)` over `n` samples around `c` (samples); circular
/// fields use the distance round the ring, `min(|i − c₀|, n − |i − c₀|)` with the
/// centre taken onto the ring once, `c₀ = c mod n` (one `fmod` per profile rather
/// than one per sample). The fast
/// [`math::exp`] clamps at −700, so far tails are `e^−700 ≈ 1e−304` instead of 0.
#[inline(always)]
fn gauss_profile(out: &mut [f64], c: f64, sigma: f64, circular: bool, n: usize) {
    let k = -0.5 / (sigma * sigma);
    let nf = n as f64;
    if circular {
        let c0 = c.rem_euclid(nf);
        for (i, o) in out.iter_mut().enumerate().take(n) {
            let d = (i as f64 - c0).abs();
            let d = d.min(nf - d);
            *o = math::exp(k * d * d);
        }
    } else {
        for (i, o) in out.iter_mut().enumerate().take(n) {
            let d = i as f64 - c;
            *o = math::exp(k * d * d);
        }
    }
}

/// The product over axes of per-axis profiles into `out` (row-major); an axis
/// whose profile is empty is constant 1 along it (a ridge). Built in place from
/// the first axis outwards: after axis `a`, `out[..Π n_0..a]` holds the product
/// over the axes so far.
#[inline(always)]
fn outer_product(out: &mut [f64], profiles: &[Vec<f64>], dims: &[(f64, f64, usize)]) {
    out[0] = 1.0;
    let mut len = 1;
    for (p, &(_, _, n)) in profiles.iter().zip(dims) {
        for k in (0..len).rev() {
            let v = out[k];
            let row = &mut out[k * n..(k + 1) * n];
            if p.is_empty() {
                row.fill(v);
            } else {
                for (o, &q) in row.iter_mut().zip(p) {
                    *o = v * q;
                }
            }
        }
        len *= n;
    }
}
