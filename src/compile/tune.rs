//! Tunable parameters: the numbers a person changes while watching a run
//! (resting levels, time constants, self-excitation, inputs and boosts, kernel
//! strengths, coupling weights, timing constants), each under a stable name, and
//! the compile that takes some of them from elsewhere than the file (`dfc run
//! --live`: Foxglove's Parameters panel).
//!
//! Names are built from the expanded elements' full names, so they stay the same
//! across edits that do not rename an element:
//!
//! | what | name |
//! |---|---|
//! | a node's or field's `h`, `tau`, `beta`, `noise` | `node.task.h`, `field.perc.tau` |
//! | a node's self-excitation | `node.task.self` |
//! | a constant input | `node.task.input` |
//! | a boost's weight, a Gaussian's amplitude | `field.perc.boost@ball.catchable.weight`, `field.perc.gauss@ball.catch_point.amplitude` |
//! | a `near` input's weight | `node.n.near@a,b.weight` |
//! | a `window` input's weight | `node.n.window@ball.tim.weight` |
//! | a kernel's strengths | `field.perc.kernel.c_exc`, `field.perc.kernel.c_inh` |
//! | a coupling's weight | `coupling.task->mtc.int.weight` |
//! | a readout's `tau` | `readout.catch.tau` |
//! | a timing constant | `timing.mtc.timer.a` (also `tau`, `update_rate`, `noise`, `coupling`, `arrive`, `min_half_cycle`) |
//!
//! A second element of the same name (two couplings between one pair, two
//! boosts from one signal) gets `#2`, `#3`, … before the last part.
//!
//! Why in the IR and not in the text: a value given from outside is then checked
//! by exactly the rules a value in the file meets (sign rules, the sec. 2.2.2
//! inequality, `dt/τ`), with the same diagnostics, and a module instance's values
//! are tuned one instance at a time although the module file holds them once.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::ir::{InputIr, InputKind, Ir, SigIr};
use super::{Compiled, Diagnostics, check, expand, graph, lower};
use crate::plan::SourceFile;

/// A tunable value of a compiled architecture.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Stable name (module docs).
    pub name: String,
    /// The value the plan was compiled with.
    pub value: f64,
    /// The value the file says (differs from `value` when it was set from
    /// outside).
    pub file_value: f64,
}

/// A compilation with parameters set from outside: the plan and its tunable
/// parameters, and the names of overrides that match no parameter.
#[derive(Debug)]
pub struct Tuned {
    /// The compilation.
    pub compiled: Compiled,
    /// Every tunable parameter, in element order.
    pub params: Vec<Param>,
    /// Overrides that name no parameter (ignored).
    pub unknown: Vec<String>,
}

/// Hands out unique names: the `k`-th repeat of `base.last` becomes `base#k.last`.
#[derive(Default)]
struct Names(HashMap<String, usize>);

impl Names {
    fn unique(&mut self, base: String) -> String {
        let n = self.0.entry(base.clone()).or_insert(0);
        *n += 1;
        if *n == 1 { base } else { format!("{base}#{n}") }
    }
}

/// Calls `f(name, value)` for the inputs of element `prefix`.
fn inputs(
    prefix: &str,
    list: &mut [InputIr],
    sig: &[String],
    names: &mut Names,
    f: &mut dyn FnMut(&str, &mut f64),
) {
    for i in list {
        let (base, last, v) = match &mut i.kind {
            InputKind::Constant(v) => (format!("{prefix}.input"), None, v),
            InputKind::Boost { signal, weight, .. } => (
                format!("{prefix}.boost@{}", sig[signal.index()]),
                Some("weight"),
                weight,
            ),
            InputKind::Gauss {
                centers, amplitude, ..
            } => (
                format!(
                    "{prefix}.gauss@{}",
                    centers
                        .iter()
                        .flatten()
                        .map(|c| sig[c.index()].as_str())
                        .collect::<Vec<_>>()
                        .join(",")
                ),
                Some("amplitude"),
                amplitude,
            ),
            InputKind::Near { a, b, weight, .. } => (
                format!("{prefix}.near@{},{}", sig[a.index()], sig[b.index()]),
                Some("weight"),
                weight,
            ),
            InputKind::Window { signal, weight, .. } => (
                format!("{prefix}.window@{}", sig[signal.index()]),
                Some("weight"),
                weight,
            ),
            InputKind::Pattern { sensor, weight, .. } => (
                format!("{prefix}.pattern@{}", sensor.name),
                Some("weight"),
                weight,
            ),
        };
        let base = names.unique(base);
        match last {
            Some(l) => f(&format!("{base}.{l}"), v),
            None => f(&base, v),
        }
    }
}

/// Calls `f(name, value)` for every tunable value of `ir`, in element order.
fn visit(ir: &mut Ir, f: &mut dyn FnMut(&str, &mut f64)) {
    let sig: Vec<String> = ir
        .signals
        .iter()
        .map(|s| match s {
            SigIr::Lit(x) => format!("{x}"),
            SigIr::Ref(r) => r.name.clone(),
        })
        .collect();
    let mut names = Names::default();
    for n in &mut ir.nodes {
        let p = format!("node.{}", n.name);
        f(&format!("{p}.h"), &mut n.dynp.h);
        f(&format!("{p}.tau"), &mut n.dynp.tau);
        f(&format!("{p}.self"), &mut n.self_exc);
        f(&format!("{p}.beta"), &mut n.dynp.beta);
        f(&format!("{p}.noise"), &mut n.dynp.noise);
        inputs(&p, &mut n.inputs, &sig, &mut names, f);
    }
    for fl in &mut ir.fields {
        let p = format!("field.{}", fl.name);
        f(&format!("{p}.h"), &mut fl.dynp.h);
        f(&format!("{p}.tau"), &mut fl.dynp.tau);
        f(&format!("{p}.beta"), &mut fl.dynp.beta);
        f(&format!("{p}.noise"), &mut fl.dynp.noise);
        if let Some(k) = &mut fl.kernel {
            f(&format!("{p}.kernel.c_exc"), &mut k.c_exc);
            f(&format!("{p}.kernel.c_inh"), &mut k.c_inh);
        }
        inputs(&p, &mut fl.inputs, &sig, &mut names, f);
    }
    let mut couples = Names::default();
    for c in &mut ir.couples {
        let base = couples.unique(format!("coupling.{}->{}", c.from.name, c.to.name));
        f(&format!("{base}.weight"), &mut c.weight);
    }
    for r in &mut ir.readouts {
        f(&format!("readout.{}.tau", r.name), &mut r.tau);
    }
    for t in &mut ir.timings {
        let p = format!("timing.{}", t.name);
        let tp = &mut t.params;
        f(&format!("{p}.tau"), &mut tp.tau);
        f(&format!("{p}.a"), &mut tp.a);
        f(&format!("{p}.update_rate"), &mut tp.update_rate);
        f(&format!("{p}.noise"), &mut tp.noise);
        f(&format!("{p}.coupling"), &mut tp.coupling);
        f(&format!("{p}.arrive"), &mut tp.arrive);
        f(&format!("{p}.min_half_cycle"), &mut tp.min_half_cycle);
    }
}

/// An expanded architecture, kept to be checked and lowered again with other
/// values (each set from the viewer), without reading or parsing the files again.
#[derive(Debug)]
pub struct Expanded {
    ir: Ir,
    sources: crate::diag::Sources,
    /// Warnings of the expansion.
    warnings: Vec<crate::diag::Diagnostic>,
}

impl Expanded {
    /// Expand `path` (text `text`); when that fails, the diagnostics
    /// [`check_source`](super::check_source) gives (everything it can find).
    pub fn from_source(path: &Path, text: String) -> Result<Expanded, Diagnostics> {
        let ex = expand::Expander::run(path, text.clone());
        let diags = Diagnostics {
            sources: ex.sources,
            items: ex.diags,
        };
        if ex.unreadable || ex.module_entry || diags.has_errors() {
            let (_, mut d) = super::check_source(path, text, None);
            if ex.module_entry {
                d.items.push(crate::diag::Diagnostic::error(
                    crate::diag::Code::MissingHeader,
                    format!(
                        "{} is a module file: run the architecture that uses it",
                        path.display()
                    ),
                ));
            }
            return Err(d);
        }
        Ok(Expanded {
            ir: ex.ir,
            sources: diags.sources,
            warnings: diags.items,
        })
    }

    /// Read and expand `path`.
    pub fn from_file(path: &Path) -> Result<Expanded, Diagnostics> {
        match expand::read_text(path) {
            Ok(text) => Self::from_source(path, text),
            Err(msg) => {
                let mut d = Diagnostics::default();
                d.items
                    .push(crate::diag::Diagnostic::error(crate::diag::Code::Io, msg));
                Err(d)
            }
        }
    }

    /// The files read (entry file first), as the plan will hold them.
    pub fn sources(&self) -> Vec<SourceFile> {
        self.sources
            .iter()
            .map(|(_, p, t)| SourceFile {
                path: p.to_string(),
                text: t.to_string(),
            })
            .collect()
    }

    /// Check and lower with the values of `overrides` in place of the file's,
    /// checked like the file's own (a value that breaks a rule gives that rule's
    /// diagnostic); an override that is not finite is an error too. With `world`,
    /// the ports are checked against the world's.
    pub fn check(
        &self,
        world: Option<super::WorldPorts<'_>>,
        overrides: &BTreeMap<String, f64>,
    ) -> (Option<Tuned>, Diagnostics) {
        use crate::diag::{Code, Diagnostic};
        let mut diags = Diagnostics {
            sources: self.sources.clone(),
            items: self.warnings.clone(),
        };
        let mut ir = self.ir.clone();
        let mut params = Vec::new();
        let mut used = Vec::new();
        visit(&mut ir, &mut |name: &str, v: &mut f64| {
            let file_value = *v;
            if let Some(&o) = overrides.get(name) {
                if o.is_finite() {
                    *v = o;
                } else {
                    diags.items.push(Diagnostic::error(
                        Code::NonFinite,
                        format!("{name} cannot be {o}: values must be finite"),
                    ));
                }
                used.push(name.to_string());
            }
            params.push(Param {
                name: name.to_string(),
                value: *v,
                file_value,
            });
        });
        let unknown = overrides
            .keys()
            .filter(|k| !used.contains(k))
            .cloned()
            .collect();
        if diags.has_errors() {
            return (None, diags);
        }
        let (checked, mut more) = check::check(ir, world, true);
        diags.items.append(&mut more);
        diags.sort();
        let Some(checked) = checked else {
            return (None, diags);
        };
        let plan = lower::lower(&checked, self.sources());
        let graph = graph::build(&checked);
        (
            Some(Tuned {
                compiled: Compiled { plan, graph },
                params,
                unknown,
            }),
            diags,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::Code;

    fn catching() -> Expanded {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("architectures/catching.toml");
        Expanded::from_file(&p).unwrap_or_else(|d| panic!("{}", d.render()))
    }

    fn codes(d: &Diagnostics) -> Vec<Code> {
        d.items
            .iter()
            .filter(|d| d.is_error())
            .map(|d| d.code)
            .collect()
    }

    #[test]
    fn names_are_stable_and_unique() {
        let ex = catching();
        let (t, d) = ex.check(None, &BTreeMap::new());
        let t = t.unwrap_or_else(|| panic!("{}", d.render()));
        let names: Vec<&str> = t.params.iter().map(|p| p.name.as_str()).collect();
        for n in [
            "node.task.h",
            "node.task.self",
            "node.task.input",
            "field.perception.kernel.c_exc",
            "field.perception.boost@ball.catchable.weight",
            "field.perception.gauss@ball.catch_point.amplitude",
            "coupling.mtc.int->targets.catch.weight",
            "coupling.mtc.perc->mtc.int.weight",
            "readout.targets.catch_at.tau",
            "timing.mm.timing.a",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "names are unique");
        assert!(t.params.iter().all(|p| p.value == p.file_value));
        // Checked again, the same names in the same order.
        let (again, _) = ex.check(None, &BTreeMap::new());
        let again: Vec<String> = again.unwrap().params.into_iter().map(|p| p.name).collect();
        assert_eq!(again, names);
    }

    #[test]
    fn every_shipped_architecture_has_unique_names() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("architectures");
        let mut seen = 0;
        for e in std::fs::read_dir(&dir).expect("architectures/") {
            let p = e.expect("entry").path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let ex = Expanded::from_file(&p).unwrap_or_else(|d| panic!("{}", d.render()));
            let (t, d) = ex.check(None, &BTreeMap::new());
            let t = t.unwrap_or_else(|| panic!("{}", d.render()));
            let mut names: Vec<&str> = t.params.iter().map(|p| p.name.as_str()).collect();
            let n = names.len();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), n, "{}: names are unique", p.display());
            seen += 1;
        }
        assert!(seen >= 2, "catching and hitting at least");
    }

    #[test]
    fn overrides_are_checked_like_the_file() {
        let ex = catching();
        let set = |name: &str, v: f64| BTreeMap::from([(name.to_string(), v)]);
        // A good value reaches the plan.
        let (t, _) = ex.check(None, &set("node.task.h", -4.0));
        let t = t.expect("checks");
        let p = t.params.iter().find(|p| p.name == "node.task.h").unwrap();
        assert_eq!((p.value, p.file_value), (-4.0, -5.0));
        let base = ex.check(None, &BTreeMap::new()).0.unwrap().compiled.plan;
        let task = |plan: &crate::plan::Plan| {
            plan.nodes
                .iter()
                .find(|n| n.name == "task")
                .unwrap()
                .dyn_
                .bias
        };
        assert_eq!(task(&t.compiled.plan) - task(&base), 1.0);
        // A sign rule.
        let (t, d) = ex.check(None, &set("coupling.mtc.int->targets.catch.weight", -1.0));
        assert!(t.is_none());
        assert_eq!(codes(&d), [Code::SignMismatch]);
        // The sec. 2.2.2 inequality.
        let (t, d) = ex.check(None, &set("coupling.mtc.perc->mtc.int.weight", -1.0));
        assert!(t.is_none());
        assert_eq!(codes(&d), [Code::WeakInhibition], "{}", d.render());
        // dt/tau, and numbers that are not finite.
        let (_, d) = ex.check(None, &set("node.task.tau", -1.0));
        assert_eq!(codes(&d), [Code::BadTau]);
        let (_, d) = ex.check(None, &set("node.task.h", f64::NAN));
        assert_eq!(codes(&d), [Code::NonFinite]);
        // An unknown name is reported back, not applied.
        let (t, _) = ex.check(None, &set("node.nobody.h", 1.0));
        assert_eq!(t.unwrap().unknown, ["node.nobody.h"]);
    }
}
