//! Values as written: numbers, `$param`s, names and signals, checked and qualified.

use toml::Spanned;

use super::{Bound, Ctx, Expander};
use crate::compile::ir::*;
use crate::diag::{Code, did_you_mean};
use crate::spec::{self, Num, Sig};

impl Expander {
    // ---- values -------------------------------------------------------------

    pub(super) fn num(&mut self, cx: &Ctx<'_>, n: &Spanned<Num>) -> Option<f64> {
        let at = cx.origin(n.span());
        let v = match n.get_ref() {
            Num::Lit(v) => *v,
            Num::Param(s) => {
                match self.param(cx, s, &at)? {
                    Bound::Num(v) => v,
                    Bound::Name(name, _) => {
                        self.diags.push(
                        at.error(Code::ParamKind, format!("'{s}' is bound to the name '{name}', but a number is needed here"), "needs a number")
                            .hint("bind this parameter to a number at the use site"),
                    );
                        return None;
                    }
                }
            }
        };
        if !v.is_finite() {
            self.diags.push(
                at.error(
                    Code::NonFinite,
                    format!("{v} is not a finite number"),
                    "not finite",
                )
                .hint("NaN and infinite values are not allowed in an architecture"),
            );
            return None;
        }
        Some(v)
    }

    /// A timing rule as written, or the word a `"$param"` is bound to.
    pub(super) fn rule(&mut self, cx: &Ctx<'_>, r: &Spanned<spec::Rule>) -> Option<spec::RuleSpec> {
        let at = cx.origin(r.span());
        // A word that names no rule is reported where it was written: at the
        // binding when it came through a parameter.
        let (word, at) = match r.get_ref() {
            spec::Rule::Lit(rule) => return Some(*rule),
            spec::Rule::Param(p) if p.starts_with('$') => match self.param(cx, p, &at)? {
                Bound::Name(_, via) => (via.written.clone(), via.at.clone()),
                Bound::Num(v) => {
                    self.diags.push(
                        at.error(
                            Code::ParamKind,
                            format!(
                                "'{p}' is bound to the number {}, but a rule is needed here",
                                crate::diag::show(v)
                            ),
                            "needs a rule",
                        )
                        .hint(format!(
                            "bind it to one of \"{}\"",
                            spec::RuleSpec::NAMES.join("\", \"")
                        )),
                    );
                    return None;
                }
            },
            spec::Rule::Param(w) => (w.clone(), at),
        };
        let e = match spec::RuleSpec::parse(&word) {
            Ok(rule) => return Some(rule),
            Err(e) => e,
        };
        let mut d = at.error(Code::TypeMismatch, e, "not a rule");
        if let Some(s) = did_you_mean(&word, spec::RuleSpec::NAMES) {
            d = d.hint(format!("did you mean \"{s}\"?"));
        }
        self.diags.push(d);
        None
    }

    pub(super) fn opt_num(&mut self, cx: &Ctx<'_>, n: Option<&Spanned<Num>>) -> Option<f64> {
        n.and_then(|n| self.num(cx, n))
    }

    pub(super) fn param(&mut self, cx: &Ctx<'_>, written: &str, at: &Origin) -> Option<Bound> {
        let Some(name) = written.strip_prefix('$') else {
            self.diags.push(
                at.error(
                    Code::TypeMismatch,
                    format!("expected a number, found the string \"{written}\""),
                    "not a number",
                )
                .hint("write a number (without quotes), or \"$param\" in a module file"),
            );
            return None;
        };
        if let Some(b) = cx.env.get(name) {
            return Some(b.clone());
        }
        if cx.failed.contains(name) {
            return None;
        }
        let mut d = at.error(
            Code::UnknownParam,
            format!("unknown parameter '${name}'"),
            "not declared",
        );
        let declared = cx.env.keys().chain(cx.failed.iter()).map(String::as_str);
        d = match did_you_mean(name, declared) {
            Some(s) => d.hint(format!("did you mean '${s}'?")),
            None if cx.scope.is_empty() && !self.module_entry => {
                d.hint("parameters exist only in module files, under [module.params]")
            }
            None => d.hint("declare it under [module.params] of this module file"),
        };
        self.diags.push(d);
        None
    }

    pub(super) fn name_ref(&mut self, cx: &Ctx<'_>, s: &Spanned<String>) -> Option<Ref> {
        let at = cx.origin(s.span());
        let written = s.get_ref();
        let mut via = None;
        let name = if written.starts_with('$') {
            match self.param(cx, written, &at)? {
                Bound::Name(n, v) => {
                    via = Some(v);
                    n
                }
                Bound::Num(v) => {
                    self.diags.push(
                        at.error(
                            Code::ParamKind,
                            format!(
                                "'{written}' is bound to the number {}, but a name is needed here",
                                crate::diag::show(v)
                            ),
                            "needs a name",
                        )
                        .hint("bind this parameter to an element or dimension name"),
                    );
                    return None;
                }
            }
        } else if spec::read::valid_name(written) {
            cx.qualify(written)
        } else {
            self.diags.push(
                at.error(
                    Code::BadName,
                    format!("'{written}' is not a valid name"),
                    "here",
                )
                .hint("names are letters, digits, '_' and '-', with '.' between parts"),
            );
            return None;
        };
        Some(Ref {
            name,
            scope: cx.scope.clone(),
            at,
            via,
        })
    }

    /// A signal as written, added to the IR's signal arena.
    pub(super) fn sig(&mut self, cx: &Ctx<'_>, s: &Spanned<Sig>) -> Option<SigId> {
        let sig = self.sig_ir(cx, s)?;
        Some(self.ir.signal(sig))
    }

    /// A constant signal, added to the arena.
    pub(super) fn lit(&mut self, v: f64) -> SigId {
        self.ir.signal(SigIr::Lit(v))
    }

    fn sig_ir(&mut self, cx: &Ctx<'_>, s: &Spanned<Sig>) -> Option<SigIr> {
        let at = cx.origin(s.span());
        match s.get_ref() {
            Sig::Lit(v) if v.is_finite() => Some(SigIr::Lit(*v)),
            Sig::Lit(v) => {
                self.diags.push(
                    at.error(
                        Code::NonFinite,
                        format!("{v} is not a finite number"),
                        "not finite",
                    )
                    .hint("NaN and infinite values are not allowed in an architecture"),
                );
                None
            }
            Sig::Name(n) => {
                if n.starts_with('$') {
                    return match self.param(cx, n, &at)? {
                        Bound::Num(v) => Some(SigIr::Lit(v)),
                        Bound::Name(name, via) => Some(SigIr::Ref(Ref {
                            name,
                            scope: cx.scope.clone(),
                            at,
                            via: Some(via),
                        })),
                    };
                }
                let sp = Spanned::new(s.span(), n.clone());
                self.name_ref(cx, &sp).map(SigIr::Ref)
            }
        }
    }

    pub(super) fn opt_sig(
        &mut self,
        cx: &Ctx<'_>,
        s: Option<&Spanned<Sig>>,
    ) -> Option<Option<SigId>> {
        match s {
            None => Some(None),
            Some(s) => self.sig(cx, s).map(Some),
        }
    }
}
