//! One expansion function per element kind: defaults applied, values checked, the
//! element pushed onto the flat IR.

use toml::Spanned;

use super::{Ctx, Expander};
use crate::compile::ir::*;
use crate::diag::Code;
use crate::plan::{MAX_SENSOR_AXES, TimeRule, TimingParams, TimingReads};
use crate::spec::{self, Item, Num, PerAxis};

impl Expander {
    fn dynamics(
        &mut self,
        cx: &Ctx<'_>,
        tau: Option<&Spanned<Num>>,
        h: Option<&Spanned<Num>>,
        beta: Option<&Spanned<Num>>,
        x0: Option<&Spanned<Num>>,
        noise: Option<&Spanned<Num>>,
    ) -> DynIr {
        let d = cx.defaults;
        DynIr {
            tau: self.opt_num(cx, tau).unwrap_or(d.tau),
            h: self.opt_num(cx, h).unwrap_or(d.h),
            beta: self.opt_num(cx, beta).unwrap_or(d.beta),
            x0: self.opt_num(cx, x0).unwrap_or(d.x0),
            noise: self.opt_num(cx, noise).unwrap_or(d.noise),
        }
    }

    /// A per-axis value resolved against a field's axes (`axes`, as written in
    /// its `over`): one entry per axis, `None` where a table leaves an axis out.
    /// `one` says whether a single value may stand for several axes.
    pub(super) fn per_axis<T: Clone>(
        &mut self,
        at: &Origin,
        v: &PerAxis<T>,
        axes: &[String],
        what: &str,
        one: bool,
    ) -> Option<Vec<Option<T>>> {
        match v {
            PerAxis::All(t) if one || axes.len() == 1 => Some(vec![Some(t.clone()); axes.len()]),
            PerAxis::All(_) => {
                self.diags.push(
                    at.error(
                        Code::BadAxis,
                        format!(
                            "{what} over {} axes needs a value per axis, by name",
                            axes.len()
                        ),
                        "one value for several axes",
                    )
                    .hint(format!(
                        "write {{ {} }}; leave an axis out for a ridge along it",
                        axes.iter()
                            .map(|a| format!("{a} = ..."))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )),
                );
                None
            }
            PerAxis::Each(map) => {
                let mut out = vec![None; axes.len()];
                let mut ok = true;
                for (k, t) in map {
                    match axes.iter().position(|a| a == k) {
                        Some(i) => out[i] = Some(t.clone()),
                        None => {
                            ok = false;
                            self.diags.push(
                                at.error(
                                    Code::BadAxis,
                                    format!(
                                        "{what} names the axis '{k}', which the field does not span"
                                    ),
                                    "not an axis of the field",
                                )
                                .hint(format!("the field spans {}", axes.join(", "))),
                            );
                        }
                    }
                }
                ok.then_some(out)
            }
        }
    }

    /// Per-axis widths (`sigma` in samples or `width` in the unit), every axis
    /// in `need` given one.
    fn widths(
        &mut self,
        cx: &Ctx<'_>,
        at: &Origin,
        w: (&Spanned<PerAxis<Num>>, bool),
        axes: &[String],
        need: &[bool],
        what: &str,
    ) -> Option<Vec<Width>> {
        let (spanned, units) = w;
        let vals = self.per_axis(at, spanned.get_ref(), axes, what, true)?;
        let mut out = Vec::with_capacity(axes.len());
        for (i, v) in vals.into_iter().enumerate() {
            match v {
                Some(n) => {
                    let v = self.num(cx, &Spanned::new(spanned.span(), n))?;
                    out.push(if units {
                        Width::Units(v)
                    } else {
                        Width::Samples(v)
                    });
                }
                None if need[i] => {
                    self.diags.push(
                        at.error(
                            Code::BadAxis,
                            format!("{what} gives no width along the axis '{}'", axes[i]),
                            "a width missing",
                        )
                        .hint(format!("add {} = ... to its sigma or width", axes[i])),
                    );
                    return None;
                }
                None => out.push(Width::Samples(1.0)),
            }
        }
        Some(out)
    }

    /// The inputs of a node (`axes` `None`) or of a field over `axes`.
    pub(super) fn inputs(
        &mut self,
        cx: &Ctx<'_>,
        list: &[Spanned<spec::InputSpec>],
        axes: Option<&[String]>,
    ) -> Vec<InputIr> {
        let mut out = Vec::new();
        for s in list {
            let at = cx.origin(s.span());
            let i = s.get_ref();
            let kinds = [
                i.constant.is_some(),
                i.gauss.is_some(),
                i.boost.is_some(),
                i.near.is_some(),
                i.window.is_some(),
                i.pattern.is_some(),
            ]
            .iter()
            .filter(|&&b| b)
            .count();
            if kinds != 1 {
                self.diags.push(
                    at.error(Code::BadInput, "an input needs exactly one of 'constant', 'gauss', 'boost', 'near' or 'window'", "this input")
                        .hint("e.g. { boost = \"ball.catchable\", weight = 3.0 } or { gauss = \"arm.x\", amplitude = 3.0, sigma = 5.0 }"),
                );
                continue;
            }
            let kind = if let Some(c) = &i.constant {
                let Some(v) = self.num(cx, c) else { continue };
                InputKind::Constant(v)
            } else if let Some(g) = &i.gauss {
                let Some(axes) = axes else {
                    self.diags.push(
                        at.error(
                            Code::BadInput,
                            "a Gaussian input needs a field; nodes have no dimension",
                            "gauss on a node",
                        )
                        .hint("use { boost = ..., weight = ... } for a node"),
                    );
                    continue;
                };
                let Some(centers) =
                    self.per_axis(&at, g.get_ref(), axes, "a Gaussian input", false)
                else {
                    continue;
                };
                let need: Vec<bool> = centers.iter().map(Option::is_some).collect();
                let widths = match (&i.sigma, &i.width) {
                    (Some(s), None) => {
                        self.widths(cx, &at, (s, false), axes, &need, "a Gaussian input")
                    }
                    (None, Some(w)) => {
                        self.widths(cx, &at, (w, true), axes, &need, "a Gaussian input")
                    }
                    _ => {
                        self.diags.push(
                            at.error(Code::BadInput, "a Gaussian input needs its width as 'sigma' (samples) or 'width' (dimension unit), not both", "this input")
                                .hint("add sigma = 5.0 (samples) or width = 0.02 (in the dimension's unit)"),
                        );
                        None
                    }
                };
                let mut center = Some(Vec::with_capacity(centers.len()));
                for c in centers {
                    let id = c.map(|c| self.sig(cx, &Spanned::new(g.span(), c)));
                    match (id, center.as_mut()) {
                        (Some(None), _) => center = None,
                        (Some(Some(id)), Some(v)) => v.push(Some(id)),
                        (None, Some(v)) => v.push(None),
                        (_, None) => {}
                    }
                }
                let amplitude = match &i.amplitude {
                    Some(a) => self.num(cx, a),
                    None => {
                        self.diags.push(
                            at.error(
                                Code::MissingKey,
                                "a Gaussian input needs an 'amplitude'",
                                "this input",
                            )
                            .hint("add amplitude = 3.0"),
                        );
                        None
                    }
                };
                let gain = self.opt_sig(cx, i.gain.as_ref());
                let (Some(widths), Some(centers), Some(amplitude), Some(gain)) =
                    (widths, center, amplitude, gain)
                else {
                    continue;
                };
                InputKind::Gauss {
                    centers,
                    amplitude,
                    widths,
                    gain,
                }
            } else if let Some(p) = &i.pattern {
                if axes.is_none() {
                    self.diags.push(
                        at.error(
                            Code::BadInput,
                            "a pattern input needs a field; nodes have no dimension",
                            "pattern on a node",
                        )
                        .hint("enter the pattern into a field and couple the field to the node (a sum over its samples)"),
                    );
                    continue;
                }
                let Some(sensor) = self.name_ref(cx, p) else {
                    continue;
                };
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let Some(gain) = self.opt_sig(cx, i.gain.as_ref()) else {
                    continue;
                };
                InputKind::Pattern {
                    sensor,
                    weight,
                    gain,
                    contract: i.contract.as_ref().map(|c| match c.get_ref() {
                        spec::ContractSpec::Sum => crate::plan::Contract::Sum,
                        spec::ContractSpec::Max => crate::plan::Contract::Max,
                    }),
                }
            } else if let Some(b) = &i.boost {
                let signal = self.sig(cx, b);
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let sigmoid = match &i.sigmoid {
                    Some(sg) => {
                        let beta = self.num(cx, &sg.beta);
                        let x0 = self.opt_num(cx, sg.x0.as_ref()).unwrap_or(0.0);
                        beta.map(|b| Some((b, x0)))
                    }
                    None => Some(None),
                };
                let (Some(signal), Some(sigmoid)) = (signal, sigmoid) else {
                    continue;
                };
                InputKind::Boost {
                    signal,
                    weight,
                    sigmoid,
                }
            } else if let Some(w) = &i.window {
                let (Some(above), Some(below)) = (&i.above, &i.below) else {
                    self.diags.push(
                        at.error(Code::MissingKey, "a 'window' input needs 'above' and 'below' (its bounds)", "this input")
                            .hint("e.g. { window = \"ball.b_tim\", above = 0.0, below = \"stroke.t_thr\", weight = -9.0 }"),
                    );
                    continue;
                };
                let signal = self.sig(cx, w);
                let above = self.sig(cx, above);
                let below = self.sig(cx, below);
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let (Some(signal), Some(above), Some(below)) = (signal, above, below) else {
                    continue;
                };
                InputKind::Window {
                    signal,
                    above,
                    below,
                    weight,
                }
            } else {
                let Some(a) = i.near.as_ref().and_then(|n| self.sig(cx, n)) else {
                    continue;
                };
                let (Some(to), Some(within)) = (&i.to, &i.within) else {
                    self.diags.push(
                        at.error(Code::MissingKey, "a 'near' input needs 'to' (the other signal) and 'within' (the distance)", "this input")
                            .hint("e.g. { near = \"mm.timing.x\", to = \"base\", within = 0.01, weight = 3.0 }"),
                    );
                    continue;
                };
                let b = self.sig(cx, to);
                let within = self.num(cx, within);
                let weight = self.opt_num(cx, i.weight.as_ref()).unwrap_or(1.0);
                let (Some(b), Some(within)) = (b, within) else {
                    continue;
                };
                InputKind::Near {
                    a,
                    b,
                    within,
                    weight,
                }
            };
            out.push(InputIr { kind, at });
        }
        out
    }

    // ---- elements -----------------------------------------------------------

    pub(super) fn dimension(&mut self, cx: &Ctx<'_>, d: &Item<spec::DimensionSpec>) {
        let s = &d.spec;
        let range_at = cx.origin(s.range.span());
        let vals: Vec<Option<f64>> = s.range.get_ref().iter().map(|v| self.num(cx, v)).collect();
        let samples = self.num(cx, &s.samples);
        if vals.len() != 2 {
            self.diags.push(
                range_at
                    .error(
                        Code::BadDimension,
                        format!("a range has two values [min, max], not {}", vals.len()),
                        "here",
                    )
                    .hint("e.g. range = [0.2, 0.6]"),
            );
            return;
        }
        let (Some(min), Some(max), Some(samples)) = (vals[0], vals[1], samples) else {
            return;
        };
        self.ir.dims.push(DimIr {
            name: cx.qualify(&d.name),
            at: cx.origin(d.name_span.clone()),
            min,
            max,
            range_at,
            samples,
            samples_at: cx.origin(s.samples.span()),
            unit: s
                .unit
                .as_ref()
                .map_or_else(|| "1".to_string(), |u| u.get_ref().clone()),
            unit_at: s.unit.as_ref().map(|u| cx.origin(u.span())),
        });
    }

    pub(super) fn node(&mut self, cx: &Ctx<'_>, n: &Item<spec::NodeSpec>) {
        let s = &n.spec;
        let dynp = self.dynamics(
            cx,
            s.tau.as_ref(),
            s.h.as_ref(),
            s.beta.as_ref(),
            s.x0.as_ref(),
            s.noise.as_ref(),
        );
        let self_exc = self
            .opt_num(cx, s.self_exc.as_ref())
            .unwrap_or(cx.defaults.self_exc);
        let mut inputs = self.inputs(cx, &s.inputs, None);
        if let Some(i) = &s.input
            && let Some(v) = self.num(cx, i)
        {
            inputs.push(InputIr {
                kind: InputKind::Constant(v),
                at: cx.origin(i.span()),
            });
        }
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.nodes.push(NodeIr {
            name: cx.qualify(&n.name),
            at: cx.origin(n.name_span.clone()),
            dynp,
            self_exc,
            inputs,
            init,
        });
    }

    pub(super) fn field(&mut self, cx: &Ctx<'_>, f: &Item<spec::FieldSpec>) {
        let s = &f.spec;
        let over_at = cx.origin(s.over.span());
        let written: Vec<String> = match s.over.get_ref() {
            spec::Over::One(n) => vec![n.clone()],
            spec::Over::Many(v) => v.clone(),
        };
        if written.is_empty() || written.len() > crate::plan::MAX_AXES {
            self.diags.push(
                over_at
                    .error(
                        Code::BadAxis,
                        format!(
                            "a field spans 1 to {} dimensions, not {}",
                            crate::plan::MAX_AXES,
                            written.len()
                        ),
                        "axes",
                    )
                    .hint("e.g. over = \"x\" or over = [\"x\", \"hue\"]"),
            );
            return;
        }
        if let Some(d) = written
            .iter()
            .enumerate()
            .find_map(|(i, a)| written[..i].contains(a).then_some(a))
        {
            self.diags.push(
                over_at
                    .error(
                        Code::BadAxis,
                        format!("the field spans '{d}' twice"),
                        "an axis repeated",
                    )
                    .hint("each axis of a field is a different dimension"),
            );
            return;
        }
        let mut over = Vec::new();
        for w in &written {
            over.push(self.name_ref(cx, &Spanned::new(s.over.span(), w.clone())));
        }
        let Some(over) = over.into_iter().collect::<Option<Vec<Ref>>>() else {
            return;
        };
        let axes = written;
        let dynp = self.dynamics(
            cx,
            s.tau.as_ref(),
            s.h.as_ref(),
            s.beta.as_ref(),
            s.x0.as_ref(),
            s.noise.as_ref(),
        );
        let all = vec![true; axes.len()];
        let kernel = s.kernel.as_ref().and_then(|k| {
            let at = cx.origin(k.span());
            let k = k.get_ref();
            let c_exc = self.num(cx, &k.c_exc)?;
            let c_inh = self.opt_num(cx, k.c_inh.as_ref()).unwrap_or(0.0);
            let widths = match (&k.sigma, &k.width) {
                (Some(s), None) => self.widths(cx, &at, (s, false), &axes, &all, "the kernel")?,
                (None, Some(w)) => self.widths(cx, &at, (w, true), &axes, &all, "the kernel")?,
                _ => {
                    self.diags.push(
                        at.error(Code::BadKernel, "a kernel needs its width as 'sigma' (samples) or 'width' (dimension unit), not both", "this kernel")
                            .hint("Table A.4 uses sigma = 5.0 (samples)"),
                    );
                    return None;
                }
            };
            let truncate = match (&k.truncate, &k.half_width) {
                (Some(t), None) => Truncate::Widths(self.num(cx, t)?),
                (None, Some(h)) => Truncate::Samples(self.num(cx, h)?),
                (None, None) => Truncate::Widths(5.0),
                (Some(_), Some(_)) => {
                    self.diags.push(
                        at.error(Code::BadKernel, "give 'truncate' (in widths) or 'half_width' (in samples), not both", "this kernel"),
                    );
                    return None;
                }
            };
            Some(KernelIr {
                c_exc,
                c_inh,
                widths,
                truncate,
                normalize: k.normalize,
                at,
            })
        });
        let circular = match &s.boundary {
            None => vec![false; axes.len()],
            Some(b) => {
                let at = cx.origin(b.span());
                match self.per_axis(&at, b.get_ref(), &axes, "the boundary", true) {
                    Some(v) => v
                        .into_iter()
                        .map(|b| b == Some(spec::BoundarySpec::Circular))
                        .collect(),
                    None => return,
                }
            }
        };
        let inputs = self.inputs(cx, &s.inputs, Some(&axes));
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.fields.push(FieldIr {
            name: cx.qualify(&f.name),
            at: cx.origin(f.name_span.clone()),
            over,
            axis_names: axes,
            dynp,
            kernel,
            circular,
            inputs,
            init,
        });
    }

    pub(super) fn couple(&mut self, cx: &Ctx<'_>, c: &Item<spec::CoupleSpec>) {
        let s = &c.spec;
        let from = self.name_ref(cx, &s.from);
        let to = self.name_ref(cx, &s.to);
        let weight = self.num(cx, &s.weight);
        let (Some(from), Some(to), Some(weight)) = (from, to, weight) else {
            return;
        };
        self.ir.couples.push(CoupleIr {
            from,
            to,
            weight,
            weight_at: cx.origin(s.weight.span()),
            sign: s.sign.as_ref().map(|s| match s.get_ref() {
                spec::SignSpec::Excitatory => Sign::Excitatory,
                spec::SignSpec::Inhibitory => Sign::Inhibitory,
            }),
            silences: s.silences,
            role: Role::Coupling,
            contract: s.contract.as_ref().map(|c| {
                let k = match c.get_ref() {
                    spec::ContractSpec::Sum => crate::plan::Contract::Sum,
                    spec::ContractSpec::Max => crate::plan::Contract::Max,
                };
                (k, cx.origin(c.span()))
            }),
        });
    }

    pub(super) fn readout(&mut self, cx: &Ctx<'_>, r: &Item<spec::ReadoutSpec>) {
        let s = &r.spec;
        let Some(field) = self.name_ref(cx, &s.field) else {
            return;
        };
        let tau = self.opt_num(cx, s.tau.as_ref()).unwrap_or(1.0);
        let init = self.opt_num(cx, s.init.as_ref());
        self.ir.readouts.push(ReadoutIr {
            name: cx.qualify(&r.name),
            at: cx.origin(r.name_span.clone()),
            field,
            axis: s
                .axis
                .as_ref()
                .map(|a| (a.get_ref().clone(), cx.origin(a.span()))),
            tau,
            init,
        });
    }

    pub(super) fn timing(&mut self, cx: &Ctx<'_>, t: &Item<spec::TimingSpec>) {
        let s = &t.spec;
        let d = TimingParams::default();
        let written = match s.rule.as_ref() {
            None => Some(spec::RuleSpec::Frequency),
            Some(r) => self.rule(cx, r),
        };
        // A rule that names none is reported; the rest is still checked, as under
        // `fixed`, without the checks that depend on the rule.
        let rule = match written {
            Some(spec::RuleSpec::Frequency) => TimeRule::Frequency,
            Some(spec::RuleSpec::Fixed) | None => TimeRule::Fixed,
            Some(spec::RuleSpec::Coupling) => TimeRule::Coupling,
            Some(spec::RuleSpec::Passing) => TimeRule::Passing,
        };
        let substeps = self
            .opt_num(cx, s.substeps.as_ref())
            .unwrap_or(f64::from(d.substeps));
        if !(1.0..=1000.0).contains(&substeps) || substeps.fract() != 0.0 {
            let at = s
                .substeps
                .as_ref()
                .map_or_else(|| cx.origin(t.name_span.clone()), |v| cx.origin(v.span()));
            self.diags.push(at.error(
                Code::BadTiming,
                format!("substeps must be a whole number from 1 to 1000, not {substeps}"),
                "here",
            ));
        }
        let a = self.opt_num(cx, s.a.as_ref()).unwrap_or(d.a);
        let params = TimingParams {
            tau: self.opt_num(cx, s.tau.as_ref()).unwrap_or(d.tau),
            a,
            update_rate: self.opt_num(cx, s.update_rate.as_ref()).unwrap_or(a),
            noise: self.opt_num(cx, s.noise.as_ref()).unwrap_or(d.noise),
            rule,
            coupling: self.opt_num(cx, s.coupling.as_ref()).unwrap_or(d.coupling),
            arrive: self.opt_num(cx, s.arrive.as_ref()).unwrap_or(d.arrive),
            arrival_guard: s
                .arrival_guard
                .as_ref()
                .map_or(d.arrival_guard, |g| *g.get_ref()),
            min_half_cycle: self
                .opt_num(cx, s.min_half_cycle.as_ref())
                .unwrap_or(d.min_half_cycle),
            substeps: substeps.clamp(1.0, 1000.0) as u32,
            length_scale: self
                .opt_num(cx, s.length_scale.as_ref())
                .unwrap_or(d.length_scale),
        };
        let c_post = self.sig(cx, &s.c_post);
        let c_hopf = self.sig(cx, &s.c_hopf);
        let c_up = self.opt_sig(cx, s.c_up.as_ref());
        let target = self.sig(cx, &s.target);
        let current = self.sig(cx, &s.current);
        let post = self.sig(cx, &s.post);
        let half_cycle = self.sig(cx, &s.half_cycle);
        let tti = self.opt_sig(cx, s.time_to_impact.as_ref());
        let rule_gate = self.opt_sig(cx, s.rule_gate.as_ref());
        let rule_target = self.opt_sig(cx, s.rule_target.as_ref());
        let init = self.opt_num(cx, s.init.as_ref()).unwrap_or(0.0);
        let (
            Some(c_post),
            Some(c_hopf),
            Some(c_up),
            Some(target),
            Some(current),
            Some(post),
            Some(half_cycle),
            Some(tti),
            Some(rule_gate),
            Some(rule_target),
        ) = (
            c_post,
            c_hopf,
            c_up,
            target,
            current,
            post,
            half_cycle,
            tti,
            rule_gate,
            rule_target,
        )
        else {
            return;
        };
        if matches!(rule, TimeRule::Frequency | TimeRule::Passing) && tti.is_none() {
            self.diags.push(
                cx.origin(t.name_span.clone())
                    .error(
                        Code::MissingKey,
                        "the frequency rule (eq. 3.3) needs 'time_to_impact'",
                        "this timing system",
                    )
                    .hint("add time_to_impact = \"ball.tim\", or rule = \"fixed\""),
            );
            return;
        }
        // Absent inputs: no update, no time-to-impact (NaN keeps the rule from
        // computing), the rule always in force.
        let reads = TimingReads {
            c_post,
            c_hopf,
            c_up: c_up.unwrap_or_else(|| self.lit(0.0)),
            target,
            current,
            post,
            half_cycle,
            time_to_impact: tti.unwrap_or_else(|| self.lit(f64::NAN)),
            rule_gate: rule_gate.unwrap_or_else(|| self.lit(1.0)),
            rule_target: rule_target.unwrap_or(target),
        };
        self.ir.timings.push(TimingIr {
            name: cx.qualify(&t.name),
            at: cx.origin(t.name_span.clone()),
            params,
            reads,
            init,
        });
    }

    pub(super) fn select(&mut self, cx: &Ctx<'_>, s: &Item<spec::SelectSpec>) {
        let mut cases = Vec::new();
        for c in &s.spec.cases {
            let (Some(w), Some(v)) = (self.sig(cx, &c.when), self.sig(cx, &c.value)) else {
                return;
            };
            cases.push((w, v));
        }
        let Some(default) = self.sig(cx, &s.spec.default) else {
            return;
        };
        self.ir.selects.push(SelectIr {
            name: cx.qualify(&s.name),
            at: cx.origin(s.name_span.clone()),
            cases,
            default,
        });
    }

    pub(super) fn sensor(&mut self, cx: &Ctx<'_>, s: &Item<spec::SensorSpec>) {
        let at = cx.origin(s.name_span.clone());
        if !cx.scope.is_empty() || self.module_entry {
            self.diags.push(
                at.error(Code::PortInModule, "ports are declared in the architecture file, not in a module", "sensor in a module")
                    .hint("declare the sensor in the architecture and pass it to the module as a signal parameter"),
            );
            return;
        }
        let hold = self
            .opt_num(cx, s.spec.hold.as_ref())
            .unwrap_or(cx.defaults.sensor_hold);
        let init = self.opt_num(cx, s.spec.init.as_ref()).unwrap_or(0.0);
        let Some((over, grid, grid_at)) = self.sensor_axes(cx, s, &at) else {
            return;
        };
        // The world hands over a whole pattern every step (`World::sense_array`):
        // there is no last reading to hold and no scalar start value, so written,
        // the keys would be ignored.
        if !over.is_empty() {
            for (key, span) in [
                ("hold", s.spec.hold.as_ref().map(|v| v.span())),
                ("init", s.spec.init.as_ref().map(|v| v.span())),
            ] {
                let Some(span) = span else { continue };
                self.diags.push(
                    cx.origin(span)
                        .error(
                            Code::BadPort,
                            format!("array sensor '{}' takes no '{key}'", s.name),
                            "a scalar sensor's key",
                        )
                        .hint(
                            "the world gives the whole pattern every step, from the first; remove the key",
                        ),
                );
            }
        }
        self.ir.sensors.push(SensorIr {
            over,
            grid,
            grid_at,
            name: s.name.clone(),
            at,
            unit: s
                .spec
                .unit
                .as_ref()
                .map_or_else(|| "1".into(), |u| u.get_ref().clone()),
            unit_at: s.spec.unit.as_ref().map(|u| cx.origin(u.span())),
            hold,
            init,
        });
    }

    /// An array sensor's axes (`over`, at most [`MAX_SENSOR_AXES`]) and its grid
    /// per axis (`samples`, `range`); none for a scalar port, which may not
    /// have a grid.
    fn sensor_axes(
        &mut self,
        cx: &Ctx<'_>,
        s: &Item<spec::SensorSpec>,
        at: &Origin,
    ) -> Option<(Vec<Ref>, Vec<AxisGrid>, Origin)> {
        let sp = &s.spec;
        let grid_at = sp
            .samples
            .as_ref()
            .map(|g| cx.origin(g.span()))
            .or_else(|| sp.range.as_ref().map(|g| cx.origin(g.span())))
            .unwrap_or_else(|| at.clone());
        let Some(over) = &sp.over else {
            if sp.samples.is_some() || sp.range.is_some() {
                self.diags.push(
                    grid_at
                        .error(
                            Code::BadAxis,
                            format!("sensor '{}' has 'samples' or 'range' but no 'over'", s.name),
                            "a grid without axes",
                        )
                        .hint("an array sensor names the dimensions its pattern spans: over = [\"x\", \"hue\"]"),
                );
                return None;
            }
            return Some((Vec::new(), Vec::new(), grid_at));
        };
        let over_at = cx.origin(over.span());
        let written: Vec<String> = match over.get_ref() {
            spec::Over::One(n) => vec![n.clone()],
            spec::Over::Many(v) => v.clone(),
        };
        if written.is_empty() || written.len() > MAX_SENSOR_AXES {
            self.diags.push(
                over_at
                    .error(
                        Code::BadAxis,
                        format!(
                            "an array sensor spans 1 to {MAX_SENSOR_AXES} dimensions, not {}",
                            written.len()
                        ),
                        "axes",
                    )
                    .hint("a sensor's pattern is a line or an image: over = \"x\" or over = [\"x\", \"hue\"]"),
            );
            return None;
        }
        if let Some(d) = written
            .iter()
            .enumerate()
            .find_map(|(i, a)| written[..i].contains(a).then_some(a))
        {
            self.diags.push(
                over_at
                    .error(
                        Code::BadAxis,
                        format!("the sensor spans '{d}' twice"),
                        "an axis repeated",
                    )
                    .hint("each axis of a sensor is a different dimension"),
            );
            return None;
        }
        let mut refs = Vec::new();
        for w in &written {
            refs.push(self.name_ref(cx, &Spanned::new(over.span(), w.clone())));
        }
        let refs = refs.into_iter().collect::<Option<Vec<Ref>>>()?;
        let mut grid = vec![(None, None); written.len()];
        if let Some(n) = &sp.samples {
            let at = cx.origin(n.span());
            let per = self.per_axis(&at, n.get_ref(), &written, "a sensor's 'samples'", true)?;
            for (g, v) in grid.iter_mut().zip(per) {
                if let Some(v) = v {
                    g.0 = Some(self.num(cx, &Spanned::new(n.span(), v))?);
                }
            }
        }
        if let Some(r) = &sp.range {
            let at = cx.origin(r.span());
            let per = self.per_axis(&at, r.get_ref(), &written, "a sensor's 'range'", true)?;
            for (g, v) in grid.iter_mut().zip(per) {
                let Some(v) = v else { continue };
                if v.len() != 2 {
                    self.diags.push(
                        at.error(
                            Code::BadDimension,
                            format!("a range has two values [min, max], not {}", v.len()),
                            "here",
                        )
                        .hint("e.g. range = { x = [0.0, 1.0] }"),
                    );
                    return None;
                }
                let lo = self.num(cx, &Spanned::new(r.span(), v[0].clone()))?;
                let hi = self.num(cx, &Spanned::new(r.span(), v[1].clone()))?;
                g.1 = Some((lo, hi));
            }
        }
        Some((refs, grid, grid_at))
    }

    pub(super) fn motor(&mut self, cx: &Ctx<'_>, m: &Item<spec::MotorSpec>) {
        let at = cx.origin(m.name_span.clone());
        if !cx.scope.is_empty() || self.module_entry {
            self.diags.push(
                at.error(
                    Code::PortInModule,
                    "ports are declared in the architecture file, not in a module",
                    "motor in a module",
                )
                .hint("declare the motor in the architecture with from = \"instance.signal\""),
            );
            return;
        }
        let Some(from) = self.sig(cx, &m.spec.from) else {
            return;
        };
        self.ir.motors.push(MotorIr {
            name: m.name.clone(),
            at,
            from,
            unit: m
                .spec
                .unit
                .as_ref()
                .map_or_else(|| "1".into(), |u| u.get_ref().clone()),
            unit_at: m.spec.unit.as_ref().map(|u| cx.origin(u.span())),
        });
    }
}
