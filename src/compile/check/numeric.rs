//! The numbers: dimensions and sizes, time constants against `dt` (Euler
//! stability), noise, sigmoids, kernels, input widths, timing parameters, sensor
//! policies.

use super::{Checker, MAX_SAMPLES, MAX_TOTAL_SAMPLES, step_of};
use crate::compile::ir::*;
use crate::diag::{Code, Diagnostic, show};

/// More elements than this over the Euler limit are reported as one problem of `dt`.
const EULER_GROUP: usize = 3;

/// A width in samples with which `exp(−d²/2σ²)` can be computed: positive, and
/// with a square that neither overflows nor underflows (a σ² of 0 makes the
/// centre 0/0 = NaN).
fn usable_width(sigma: f64) -> bool {
    sigma > 0.0 && (sigma * sigma).is_normal()
}

/// A width as the file gave it: `sigma = 5` or `width = 0.05 m`.
fn width_as_written(w: Width, unit: &str) -> String {
    match w {
        Width::Samples(s) => format!("sigma = {}", show(s)),
        Width::Units(u) => format!("width = {} {unit}", show(u)),
    }
}

/// A length of a dimension with its unit (none for `1`).
fn show_span(v: f64, unit: &str) -> String {
    if unit == "1" {
        show(v)
    } else {
        format!("{} {unit}", show(v))
    }
}

fn samples_of(d: &DimIr) -> usize {
    if d.samples.is_finite() && d.samples >= 2.0 && d.samples <= MAX_SAMPLES {
        d.samples as usize
    } else {
        0
    }
}

impl Checker<'_> {
    pub(super) fn dimension(&mut self, d: &DimIr) {
        if !(d.samples.fract() == 0.0 && d.samples >= 2.0) {
            self.diags.push(
                d.samples_at
                    .error(
                        Code::BadDimension,
                        format!(
                            "samples must be a whole number ≥ 2, not {}",
                            show(d.samples)
                        ),
                        "here",
                    )
                    .hint("e.g. samples = 81"),
            );
        } else if d.samples > MAX_SAMPLES {
            self.diags.push(
                d.samples_at
                    .error(
                        Code::AbsurdSize,
                        format!(
                            "{} samples is absurd for one dimension; the limit is {MAX_SAMPLES}",
                            show(d.samples)
                        ),
                        "here",
                    )
                    .hint("DFT fields rarely need more than a few hundred samples"),
            );
        }
        if !(d.min < d.max) {
            self.diags.push(d.range_at.error(
                Code::BadDimension,
                format!(
                    "range [{}, {}] is empty: min must be below max",
                    show(d.min),
                    show(d.max)
                ),
                "here",
            ));
        } else if d.samples.fract() == 0.0
            && (2.0..=MAX_SAMPLES).contains(&d.samples)
            && !step_of(d).is_normal()
        {
            self.diags.push(
                d.range_at
                    .error(
                        Code::BadDimension,
                        format!(
                            "range [{}, {}] over {} samples gives a sample spacing of {}, which is not a usable number",
                            show(d.min),
                            show(d.max),
                            d.samples,
                            show(step_of(d))
                        ),
                        "here",
                    )
                    .hint("give the range in a unit in which its ends are of ordinary magnitude"),
            );
        }
    }

    fn euler(&mut self, ratio: f64, at: &Origin, name: &str, what: &str) {
        self.euler_hint(ratio, at, name, what, "make tau larger or dt smaller");
    }

    /// Euler stability of a rate: an error when `ratio` (step × rate) ≥ 2, a
    /// warning above 1; `fix` says which knobs lower it.
    fn euler_hint(&mut self, ratio: f64, at: &Origin, name: &str, what: &str, fix: &str) {
        if ratio >= 2.0 {
            self.diags.push(
                at.error(
                    Code::EulerUnstable,
                    format!("'{name}' is unstable under Euler: {what} = {ratio:.3} ≥ 2"),
                    "this element",
                )
                .hint(format!(
                    "{fix} ({what} must stay below 2, and should stay at or below 1)"
                )),
            );
        } else if ratio > 1.0 {
            self.diags.push(
                at.warning(
                    Code::EulerStability,
                    format!("'{name}' overshoots under Euler: {what} = {ratio:.3} > 1"),
                    "this element",
                )
                .hint(format!("{fix} so that {what} ≤ 1")),
            );
        }
    }

    /// The nodes and fields over the Euler limit: one problem each, or — when a
    /// `dt` too large for many of them is the cause (say, after changing it) — one
    /// problem at `dt` naming them, per severity.
    pub(super) fn euler_elements(&mut self, dt: f64, dt_at: Option<&Origin>) {
        let all = std::mem::take(&mut self.euler);
        let (unstable, overshoot): (Vec<_>, Vec<_>) = all.into_iter().partition(|e| e.0 >= 2.0);
        for (group, limit) in [(unstable, 2.0), (overshoot, 1.0)] {
            let Some(dt_at) = dt_at.filter(|_| group.len() > EULER_GROUP) else {
                for (ratio, at, name) in &group {
                    self.euler(*ratio, at, name, "dt/tau");
                }
                continue;
            };
            let worst = group.iter().map(|e| e.0).fold(0.0, f64::max);
            let min_tau = group.iter().map(|e| dt / e.0).fold(f64::INFINITY, f64::min);
            let names: Vec<&str> = group.iter().map(|e| e.2.as_str()).collect();
            let listed = if names.len() > 5 {
                format!("{} and {} more", names[..4].join(", "), names.len() - 4)
            } else {
                names.join(", ")
            };
            let (mut d, fix) = if limit >= 2.0 {
                let d = dt_at.error(
                    Code::EulerUnstable,
                    format!(
                        "dt = {dt} s is unstable under Euler for {} elements (dt/tau up to {worst:.3} ≥ 2): {listed}",
                        group.len()
                    ),
                    "this dt",
                );
                let fix = format!(
                    "dt must stay below 2·tau = {:.4} s for every element, and should stay at or below tau = {min_tau:.4} s; or make those taus larger",
                    2.0 * min_tau
                );
                (d, fix)
            } else {
                let d = dt_at.warning(
                    Code::EulerStability,
                    format!(
                        "dt = {dt} s overshoots under Euler for {} elements (dt/tau up to {worst:.3} > 1): {listed}",
                        group.len()
                    ),
                    "this dt",
                );
                (
                    d,
                    format!(
                        "make dt at most the smallest tau, {min_tau:.4} s, or make those taus larger"
                    ),
                )
            };
            for (ratio, at, name) in group.iter().take(3) {
                d = d.related(
                    at.file,
                    at.span.clone(),
                    format!("'{name}': dt/tau = {ratio:.3}"),
                );
            }
            self.diags.push(d.hint(fix));
        }
    }

    pub(super) fn dynamics(&mut self, d: &DynIr, dt: f64, at: &Origin, name: &str) {
        if !(d.tau > 0.0) {
            self.diags.push(at.error(
                Code::BadTau,
                format!("tau of '{name}' must be positive, not {}", show(d.tau)),
                "this element",
            ));
        } else if dt > 0.0 && dt / d.tau > 1.0 {
            self.euler.push((dt / d.tau, at.clone(), name.to_owned()));
        }
        if d.noise < 0.0 {
            self.diags.push(at.error(
                Code::BadNoise,
                format!(
                    "noise of '{name}' is a standard deviation and cannot be negative ({})",
                    show(d.noise)
                ),
                "this element",
            ));
        }
        if !(d.beta > 0.0) {
            self.diags.push(
                at.error(
                    Code::BadSigmoid,
                    format!(
                        "sigmoid beta of '{name}' must be positive, not {}",
                        show(d.beta)
                    ),
                    "this element",
                )
                .hint("Table A.3 uses beta = 5"),
            );
        }
    }

    /// The resting level plus the constant inputs (the plan's `bias`) must be a
    /// number: each is finite, but their sum can overflow.
    pub(super) fn bias(&mut self, h: f64, inputs: &[InputIr], at: &Origin, name: &str) {
        // Summed as lowering sums it.
        let constants: f64 = inputs
            .iter()
            .map(|i| match i.kind {
                InputKind::Constant(c) => c,
                _ => 0.0,
            })
            .sum();
        let bias = h + constants;
        if !bias.is_finite() {
            self.diags.push(
                at.error(
                    Code::NonFinite,
                    format!(
                        "the resting level plus the constant inputs of '{name}' overflow to {bias}"
                    ),
                    "this element",
                )
                .hint("activation levels are of order 1-10 (Table A.3: h = -5)"),
            );
        }
    }

    /// The kernel along its field's axis `axis` (over `dim`).
    pub(super) fn kernel(&mut self, k: &KernelIr, axis: usize, dim: &DimIr, circular: bool) {
        let width = k.widths[axis];
        if axis == 0 && k.c_inh < 0.0 {
            self.diags.push(
                k.at.warning(
                    Code::SignMismatch,
                    format!(
                        "c_inh = {} is negative: global inhibition would excite",
                        k.c_inh
                    ),
                    "this kernel",
                )
                .hint("c_inh is subtracted (eq. 2.8); give it as a positive number"),
            );
        }
        let sigma = match width {
            Width::Samples(s) => s,
            Width::Units(w) => w / step_of(dim),
        };
        if !usable_width(sigma) {
            self.diags.push(
                k.at.error(
                    Code::BadKernel,
                    format!(
                        "kernel width must be a positive number of samples, not {}",
                        show(sigma)
                    ),
                    "this kernel",
                )
                .hint("Table A.4 uses sigma = 5.0 (samples)"),
            );
            return;
        }
        let half = match k.truncate {
            Truncate::Widths(t) => t * sigma,
            Truncate::Samples(h) => h,
        };
        if !(half >= 0.0) || half > MAX_SAMPLES {
            self.diags.push(
                k.at.error(
                    Code::BadKernel,
                    format!(
                        "kernel half-width of {} samples is out of range",
                        show(half)
                    ),
                    "this kernel",
                )
                .hint("truncate must be positive and the kernel no wider than the field"),
            );
            return;
        }
        let n = samples_of(dim);
        let (sigma_units, span) = (sigma * step_of(dim), dim.max - dim.min);
        // Wider than half the field: the "local" excitation hardly falls off
        // over the field (half a field away still e^(-1/2) ≈ 0.61 of the centre
        // or more), a second global term — usually σ given in the unit where
        // samples were meant, or the reverse.
        if sigma > (n - 1) as f64 / 2.0 {
            self.diags.push(
                k.at.warning(
                    Code::BadKernel,
                    format!(
                        "kernel width {} ({} samples) is more than half its field: '{}' spans {} in {} samples",
                        width_as_written(width, &dim.unit),
                        show(sigma),
                        dim.name,
                        show_span(span, &dim.unit),
                        n
                    ),
                    "wider than half the field",
                )
                .hint(format!(
                    "'sigma' is in samples, 'width' in the dimension's unit; Table A.4 uses sigma = 5 (here {} {})",
                    show(5.0 * step_of(dim)),
                    dim.unit
                )),
            );
            return;
        }
        // Fewer than three taps that matter: the neighbours get under 1 % of the
        // centre (σ < 0.33 samples), or the truncation keeps only the centre.
        let kept = match k.truncate {
            Truncate::Widths(t) => (t * sigma).ceil(),
            Truncate::Samples(h) => h.round(),
        };
        let limit = if circular { (n - 1) / 2 } else { n - 1 } as f64;
        let kept = kept.min(limit);
        let neighbour = (-1.0 / (2.0 * sigma * sigma)).exp();
        if kept < 1.0 || neighbour < 0.01 {
            let why = if kept < 1.0 {
                format!(
                    "it is truncated to {} samples each side",
                    show(kept.max(0.0))
                )
            } else {
                format!(
                    "its width is {} samples (≈ {} {}), so each neighbour gets {} of the centre",
                    show(sigma),
                    show(sigma_units),
                    dim.unit,
                    show(neighbour)
                )
            };
            self.diags.push(
                k.at.warning(
                    Code::BadKernel,
                    format!("this kernel has fewer than 3 taps that matter: {why}"),
                    "a one-tap kernel",
                )
                .hint("a kernel of one tap is self-excitation, not lateral interaction; give sigma ≥ 1 sample and truncate ≥ 1"),
            );
        }
    }

    /// The numbers of an input (its signals are resolved on their own). `dim` is
    /// the field's dimension when it is usable.
    pub(super) fn input(&mut self, i: &InputIr, axes: &[Option<&DimIr>], ir: &Ir) {
        match &i.kind {
            // Its bounds are signals; a window whose bounds never open is legal
            // (a perceptual condition that did not occur).
            // A pattern's weight is any finite number; its axes are checked
            // with the array sensor's grid (`Checker::map_axes`).
            InputKind::Constant(_) | InputKind::Window { .. } | InputKind::Pattern { .. } => {}
            InputKind::Boost { sigmoid, .. } => {
                if let Some((beta, _)) = sigmoid
                    && !(*beta > 0.0)
                {
                    self.diags.push(i.at.error(
                        Code::BadSigmoid,
                        format!("sigmoid beta must be positive, not {}", show(*beta)),
                        "this input",
                    ));
                }
            }
            InputKind::Gauss {
                centers,
                widths,
                amplitude,
                ..
            } => {
                for (a, center) in centers.iter().enumerate() {
                    let Some(center) = center else { continue };
                    let (width, dim) = (&widths[a], axes.get(a).copied().flatten());
                    // In samples where the dimension is known (as lowering will use it).
                    let w = match (width, dim) {
                        (Width::Units(u), Some(d)) => *u / step_of(d),
                        (Width::Samples(s) | Width::Units(s), _) => *s,
                    };
                    if !usable_width(w) {
                        self.diags.push(
                        i.at.error(
                            Code::BadInput,
                            format!(
                                "a Gaussian's width must be a positive number of samples, not {}",
                                show(w)
                            ),
                            "this input",
                        )
                        .hint(
                            "e.g. sigma = 2.0 (samples) or width = 0.02 (in the dimension's unit)",
                        ),
                    );
                    }
                    if let (Some(d), true) = (dim, usable_width(w))
                        && w > (samples_of(d) - 1) as f64 / 2.0
                    {
                        self.diags.push(
                        i.at.warning(
                            Code::BadInput,
                            format!(
                                "a Gaussian of width {} ({} samples) is more than half its field: '{}' spans {} in {} samples",
                                width_as_written(*width, &d.unit),
                                show(w),
                                d.name,
                                show_span(d.max - d.min, &d.unit),
                                samples_of(d)
                            ),
                            "wider than half the field",
                        )
                        .hint("'sigma' is in samples, 'width' in the dimension's unit; a Gaussian that wide is a homogeneous boost: write { boost = ... } if that is meant"),
                    );
                    }
                    // A Gaussian of amplitude 0 (a module's unused target input) adds
                    // nothing wherever it is centred.
                    if let (Some(d), SigIr::Lit(c)) = (dim, &ir.signals[center.index()])
                        && *amplitude != 0.0
                        && (*c < d.min || *c > d.max)
                    {
                        self.diags.push(i.at.warning(
                            Code::OutOfRange,
                            format!(
                                "Gaussian centre {} lies outside the dimension [{}, {}]",
                                show(*c),
                                show(d.min),
                                show(d.max)
                            ),
                            "this input",
                        ));
                    }
                }
            }
            InputKind::Near { within, .. } => {
                if !(*within > 0.0) {
                    self.diags.push(i.at.error(
                        Code::BadInput,
                        format!("'within' must be positive, not {}", show(*within)),
                        "this input",
                    ));
                }
            }
        }
    }

    /// The fields' samples in all, against the limit.
    pub(super) fn total_samples(&mut self, ir: &Ir, field_dims: &[Option<Vec<DimId>>]) {
        let total = field_dims.iter().flatten().fold(0usize, |t, d| {
            t.saturating_add(d.iter().fold(1usize, |p, d| {
                p.saturating_mul(samples_of(&ir.dims[d.index()]))
            }))
        });
        if total <= MAX_TOTAL_SAMPLES {
            return;
        }
        let mut d = Diagnostic::error(
            Code::AbsurdSize,
            format!("the fields hold {total} samples in all; the limit is {MAX_TOTAL_SAMPLES}"),
        )
        .hint("use fewer samples per dimension");
        if let Some(at) = ir.fields.first().map(|f| &f.at) {
            d = d
                .at(at.file, at.span.clone(), "first field")
                .with_trace(&at.trace);
        }
        self.diags.push(d);
    }

    /// A timing system's parameters: its time scale and rates against `dt`, and
    /// the signs of its constants.
    pub(super) fn timing(&mut self, t: &TimingIr, dt: f64) {
        let p = &t.params;
        if !(p.tau > 0.0) {
            self.diags.push(t.at.error(
                Code::BadTau,
                format!("timing tau must be positive, not {}", show(p.tau)),
                "this timing system",
            ));
        } else {
            let ratio = dt / (p.tau * f64::from(p.substeps));
            self.euler(ratio, &t.at, &t.name, "dt / (tau · substeps)");
            // The postural pull (eq. 3.1) and the update (eq. 3.8) are rates too.
            let rate = p.a.max(p.update_rate);
            if rate.is_finite() && rate > 0.0 {
                let what = "dt · max(a, update_rate) / (tau · substeps)";
                let fix = "lower a or update_rate, or raise substeps";
                self.euler_hint(ratio * rate, &t.at, &t.name, what, fix);
            }
        }
        for (what, v) in [
            ("a", p.a),
            ("update_rate", p.update_rate),
            ("arrive", p.arrive),
            ("min_half_cycle", p.min_half_cycle),
            ("noise", p.noise),
            ("coupling", p.coupling),
        ] {
            if v < 0.0 || ((what == "arrive" || what == "min_half_cycle") && v <= 0.0) {
                self.diags.push(t.at.error(
                    Code::BadTiming,
                    format!("timing '{what}' must be positive, not {}", show(v)),
                    "this timing system",
                ));
            }
        }
    }

    /// A sensor's stale policy.
    pub(super) fn sensor(&mut self, s: &SensorIr) {
        if !(0.0..=1e6).contains(&s.hold) || s.hold.fract() != 0.0 {
            self.diags.push(s.at.error(
                Code::BadPort,
                format!(
                    "hold must be a whole number of steps from 0 to 1000000, not {}",
                    show(s.hold)
                ),
                "this sensor",
            ));
        }
    }
}
