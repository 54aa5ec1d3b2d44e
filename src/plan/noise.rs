//! What an element's `noise` means, and whether it can ignite an element from
//! rest within a run.
//!
//! **The convention.** The runtime's Euler–Maruyama update
//! (`src/runtime/sim/step.rs`, the factors in `src/runtime/sim/build.rs`) is, per
//! step and per sample,
//!
//! ```text
//! u ← u + (dt/τ)·(h − u + input) + (√dt/τ)·q·z,   z ~ N(0, 1)
//! ```
//!
//! with `q` the element's `noise`. About a resting state (where f(u) ≈ 0, so the
//! input does not follow u) the deviation e obeys e ← (1 − a)·e + b·z with
//! a = dt/τ and b = q·√dt/τ, whose stationary variance is b²/(1 − (1 − a)²):
//!
//! ```text
//! s.d. = q / √(2τ − dt)        (q/√(2τ) for dt ≪ τ: the Ornstein–Uhlenbeck value)
//! ```
//!
//! in the units of the activation. With Table A.3's τ = 0.022 s and dt = 0.02 s,
//! `noise = 0.1` gives a stationary s.d. of 0.65.
//!
//! **Ignition from rest.** A self-exciting node (`self = c`) at rest sits at the
//! lower stable fixed point of −u + b + c·f(u) (b: h plus its constant inputs;
//! everything else off); past the unstable fixed point u* above it, it switches on
//! by itself. Noise of stationary s.d. σ crosses that barrier Δ = u* − u_rest at a
//! rate of about (x/τ)·φ(x) with x = Δ/σ (φ the standard normal density; Kramers'
//! first-passage rate of an Ornstein–Uhlenbeck process to a high level). A field
//! is estimated the same way for a bump as wide as its kernel: self-excitation the
//! sum of the kernel's local taps less its global inhibition over the bump, noise averaged over the kernel's effective width
//! w = (Σ taps)² / Σ taps² (s.d. σ/√w), and n/w such places. Order of magnitude
//! only: inputs from other elements and sensors are taken as off.

use super::{Plan, Sigmoid};

/// The stationary standard deviation of the activation an element's `noise`
/// gives at its `tau` and the plan's `dt` (module doc); `dt < 2τ` (the compiler
/// refuses a larger `dt`).
pub fn stationary_sd(noise: f64, tau: f64, dt: f64) -> f64 {
    noise / (2.0 * tau - dt).max(f64::MIN_POSITIVE).sqrt()
}

/// An element that noise may switch on from rest (module doc), with the numbers
/// of the estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Ignition {
    /// The element.
    pub name: String,
    /// A field (else a node).
    pub field: bool,
    /// Resting activation.
    pub rest: f64,
    /// The unstable fixed point it must pass.
    pub threshold: f64,
    /// The stationary s.d. of the activation (for a field: averaged over the
    /// kernel's width).
    pub sd: f64,
    /// Expected number of ignitions in the run's time.
    pub expected: f64,
}

impl Ignition {
    /// One line for a person: what, the numbers, and what to do.
    pub fn describe(&self, duration: f64) -> String {
        format!(
            "noise can switch {} '{}' on from rest: rest u = {:.2}, it ignites past u = {:.2}, \
             noise s.d. {:.2}{} → about {} in {} s (estimate); lower its noise or deepen its rest",
            if self.field { "field" } else { "node" },
            self.name,
            self.rest,
            self.threshold,
            self.sd,
            if self.field {
                " over the kernel's width"
            } else {
                ""
            },
            count(self.expected),
            seconds(duration)
        )
    }
}

fn count(n: f64) -> String {
    if n >= 10.0 {
        format!("{n:.0} ignitions")
    } else if n >= 1.0 {
        format!("{n:.1} ignitions")
    } else {
        format!("a {:.0} % chance of one", 100.0 * (1.0 - (-n).exp()))
    }
}

fn seconds(t: f64) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Expected ignitions at or above which [`ignitions`] reports an element.
pub const REPORTED: f64 = 0.05;

/// The elements of `plan` that noise may ignite from rest within `duration`
/// seconds: expected ignitions ≥ [`REPORTED`] (module doc).
pub fn ignitions(plan: &Plan, duration: f64) -> Vec<Ignition> {
    let dt = plan.dt;
    let mut out = Vec::new();
    for (i, n) in plan.nodes.iter().enumerate() {
        let d = &n.dyn_;
        let c: f64 = plan
            .couplings
            .node_node
            .iter()
            .filter(|k| k.from.index() == i && k.to.index() == i)
            .map(|k| k.weight)
            .sum();
        if d.noise <= 0.0 || c <= 0.0 {
            continue;
        }
        let sd = stationary_sd(d.noise, d.tau, dt);
        if let Some(ig) = estimate(
            &n.name, false, d.bias, c, d.sigmoid, sd, d.tau, 1.0, duration,
        ) {
            out.push(ig);
        }
    }
    for f in &plan.fields {
        let d = &f.dyn_;
        let Some(k) = &f.kernel else { continue };
        let sum = k.local_sum();
        let sq = k.local_sq_sum();
        if d.noise <= 0.0 || sum <= 0.0 || sq <= 0.0 {
            continue;
        }
        let w = (sum * sum / sq).clamp(1.0, f.len() as f64);
        // A bump of w samples excites itself by the local taps and inhibits
        // itself by the global term over its w samples.
        let c = sum - k.global * w;
        let sd = stationary_sd(d.noise, d.tau, dt) / w.sqrt();
        let places = f.len() as f64 / w;
        if c <= 0.0 {
            continue;
        }
        if let Some(ig) = estimate(
            &f.name, true, d.bias, c, d.sigmoid, sd, d.tau, places, duration,
        ) {
            out.push(ig);
        }
    }
    out
}

/// The estimate for one element: bias `b`, self-excitation `c`, noise s.d. `sd`,
/// `places` independent places to ignite.
#[allow(clippy::too_many_arguments)]
fn estimate(
    name: &str,
    field: bool,
    b: f64,
    c: f64,
    s: Sigmoid,
    sd: f64,
    tau: f64,
    places: f64,
    duration: f64,
) -> Option<Ignition> {
    let (rest, threshold) = fixed_points(b, c, s)?;
    let x = (threshold - rest) / sd;
    let phi = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let expected = places * duration / tau * x * phi;
    (expected >= REPORTED && expected.is_finite()).then(|| Ignition {
        name: name.to_string(),
        field,
        rest,
        threshold,
        sd,
        expected,
    })
}

/// The resting (lowest stable) and the unstable fixed point above it of
/// u' ∝ −u + b + c·f(u), when the element is bistable.
fn fixed_points(b: f64, c: f64, s: Sigmoid) -> Option<(f64, f64)> {
    let g = |u: f64| -u + b + c * s.eval(u);
    // Every root lies in [b, b + c]; scan it finely, then refine by bisection.
    let (lo, hi) = (b - 1e-9, b + c + 1e-9);
    let steps = 4000;
    let du = (hi - lo) / steps as f64;
    let mut roots = Vec::new();
    let mut prev = (lo, g(lo));
    for k in 1..=steps {
        let u = lo + du * k as f64;
        let v = g(u);
        if (prev.1 > 0.0) != (v > 0.0) {
            let (mut a, mut z) = (prev.0, u);
            for _ in 0..60 {
                let m = 0.5 * (a + z);
                if (g(a) > 0.0) == (g(m) > 0.0) {
                    a = m;
                } else {
                    z = m;
                }
            }
            roots.push(0.5 * (a + z));
        }
        prev = (u, v);
        if roots.len() == 2 {
            break;
        }
    }
    match roots.as_slice() {
        [rest, threshold] => Some((*rest, *threshold)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stationary_sd_is_the_ornstein_uhlenbeck_value_for_small_steps() {
        let (q, tau) = (0.3, 0.1);
        let ou: f64 = q / (2.0_f64 * tau).sqrt();
        assert!((stationary_sd(q, tau, 1e-6) - ou).abs() < 1e-5 * ou);
        // Table A.3's τ with dt = 0.02.
        assert!((stationary_sd(0.1, 0.022, 0.02) - 0.6455).abs() < 1e-3);
    }

    #[test]
    fn a_bistable_node_has_a_rest_and_a_threshold() {
        let s = Sigmoid { beta: 5.0, x0: 0.0 };
        let (rest, thr) = fixed_points(-2.0, 4.0, s).expect("bistable");
        assert!((rest + 2.0).abs() < 0.01, "{rest}");
        assert!(thr > -1.0 && thr < 1.0, "{thr}");
        // Too little self-excitation: one fixed point, nothing to ignite.
        assert_eq!(fixed_points(-5.0, 4.0, s), None);
    }
}
