//! Constraint sugar (Figs. 2.7–2.9): preconditions, suppressions and
//! competitions expand into ordinary nodes and couplings, each coupling carrying its
//! role so that its sign and the sec. 2.2.2 inequality are checked.

use std::ops::Range;

use toml::Spanned;

use super::{Ctx, Expander};
use crate::compile::ir::*;
use crate::diag::Code;
use crate::spec::{self, Item, Num};

/// Table A.5 (behavioural constraints) and Table A.6 (higher-level EB): the weights
/// constraint sugar uses when the file gives none.
pub(crate) mod table_a5 {
    /// Self-excitation of a precondition or suppression node, `c_exc,p = c_exc,s`.
    pub(crate) const SELF_EXCITATION: f64 = 4.0;
    /// A higher-level EB's intention node activating a precondition, `c_i,p` (A.6).
    pub(crate) const ACTIVATION: f64 = 6.0;
    /// The 'move' intention node into a suppression node, `c_i,s`.
    pub(crate) const SUPPRESSION_INPUT: f64 = 3.0;
    /// A sub-threshold boost from the task or a higher-level EB (A.6's `c_i,s`).
    pub(crate) const BOOST: f64 = 3.0;
    /// The 'update' CoS node releasing a precondition, `c_CoS,p`.
    pub(crate) const RELEASE: f64 = -6.0;
    /// A constraint node holding its partner off, `c_p,i = c_s,i`.
    pub(crate) const INHIBITION: f64 = -6.0;
}

/// A partner of a constraint node as written: its name (absent when optional and
/// not given), the link, and the weight if the file gives one.
type SugarLink<'a> = (Option<&'a Spanned<String>>, Link, Option<&'a Spanned<Num>>);

/// How a constraint node is coupled to one of its partners.
#[derive(Debug, Clone, Copy)]
struct Link {
    /// Weight when the file gives none (Tables A.5, A.6).
    default: f64,
    sign: Sign,
    /// From the constraint node to the partner (else from the partner).
    outgoing: bool,
}

impl Link {
    /// The partner excites the constraint node.
    const fn excite(default: f64) -> Self {
        Self {
            default,
            sign: Sign::Excitatory,
            outgoing: false,
        }
    }
    /// The partner switches the constraint node off (`c_CoS,p`).
    const RELEASE: Link = Link {
        default: table_a5::RELEASE,
        sign: Sign::Inhibitory,
        outgoing: false,
    };
    /// The constraint node holds the partner off (`c_p,i = c_s,i`).
    const INHIBIT: Link = Link {
        default: table_a5::INHIBITION,
        sign: Sign::Inhibitory,
        outgoing: true,
    };
}

impl Expander {
    #[allow(clippy::too_many_arguments)]
    fn sugar_node(
        &mut self,
        cx: &Ctx<'_>,
        name: String,
        name_span: Range<usize>,
        self_exc: Option<&Spanned<Num>>,
        init: Option<&Spanned<Num>>,
    ) -> String {
        let d = cx.defaults;
        let self_exc = self
            .opt_num(cx, self_exc)
            .unwrap_or(table_a5::SELF_EXCITATION);
        let init = self.opt_num(cx, init);
        self.ir.nodes.push(NodeIr {
            name: name.clone(),
            at: cx.origin(name_span),
            dynp: DynIr {
                tau: d.tau,
                h: d.h,
                beta: d.beta,
                x0: d.x0,
                noise: d.noise,
            },
            self_exc,
            inputs: Vec::new(),
            init,
        });
        name
    }

    /// Add the coupling between a constraint node `node` and `other`, with the
    /// link's direction, sign and default weight (Table A.5).
    fn sugar_link(
        &mut self,
        cx: &Ctx<'_>,
        node: &str,
        other: Ref,
        link: Link,
        weight: Option<&Spanned<Num>>,
        role: &Role,
    ) {
        let (w, weight_at) = match weight {
            Some(w) => match self.num(cx, w) {
                Some(v) => (v, cx.origin(w.span())),
                None => return,
            },
            None => (link.default, other.at.clone()),
        };
        let me = Ref {
            name: node.to_string(),
            scope: cx.scope.clone(),
            at: other.at.clone(),
            via: None,
        };
        let (from, to) = if link.outgoing {
            (me, other)
        } else {
            (other, me)
        };
        self.ir.couples.push(CoupleIr {
            from,
            to,
            weight: w,
            weight_at,
            sign: Some(link.sign),
            silences: link.sign == Sign::Inhibitory,
            role: role.clone(),
            contract: None,
        });
    }

    /// Resolve each `(name, link, weight)` and add its coupling to `node`.
    fn sugar_links(&mut self, cx: &Ctx<'_>, node: &str, role: &Role, links: [SugarLink<'_>; 4]) {
        for (other, link, weight) in links {
            if let Some(o) = other
                && let Some(r) = self.name_ref(cx, o)
            {
                self.sugar_link(cx, node, r, link, weight, role);
            }
        }
    }

    pub(super) fn precondition(&mut self, cx: &Ctx<'_>, c: &Item<spec::PreconditionSpec>) {
        let s = &c.spec;
        let name = self.sugar_node(
            cx,
            cx.qualify(&c.name),
            c.name_span.clone(),
            s.self_exc.as_ref(),
            s.init.as_ref(),
        );
        let role = Role::Precondition(name.clone());
        self.sugar_links(
            cx,
            &name,
            &role,
            [
                (
                    s.activated_by.as_ref(),
                    Link::excite(table_a5::ACTIVATION),
                    s.activation.as_ref(),
                ),
                (
                    s.boosted_by.as_ref(),
                    Link::excite(table_a5::BOOST),
                    s.boost.as_ref(),
                ),
                (Some(&s.released_by), Link::RELEASE, s.release.as_ref()),
                (Some(&s.inhibits), Link::INHIBIT, s.inhibition.as_ref()),
            ],
        );
    }

    pub(super) fn suppression(&mut self, cx: &Ctx<'_>, c: &Item<spec::SuppressionSpec>) {
        let s = &c.spec;
        let name = self.sugar_node(
            cx,
            cx.qualify(&c.name),
            c.name_span.clone(),
            s.self_exc.as_ref(),
            s.init.as_ref(),
        );
        let role = Role::Suppression(name.clone());
        self.sugar_links(
            cx,
            &name,
            &role,
            [
                (
                    Some(&s.by),
                    Link::excite(table_a5::SUPPRESSION_INPUT),
                    s.activation.as_ref(),
                ),
                (
                    s.boosted_by.as_ref(),
                    Link::excite(table_a5::BOOST),
                    s.boost.as_ref(),
                ),
                (None, Link::RELEASE, None),
                (Some(&s.inhibits), Link::INHIBIT, s.inhibition.as_ref()),
            ],
        );
    }

    pub(super) fn competition(&mut self, cx: &Ctx<'_>, c: &Item<spec::CompetitionSpec>) {
        let s = &c.spec;
        let between = s.between.get_ref();
        if between.len() != 2 {
            self.diags.push(
                cx.origin(s.between.span())
                    .error(
                        Code::BadConstraint,
                        format!(
                            "a competition is between two intention nodes, not {}",
                            between.len()
                        ),
                        "here",
                    )
                    .hint("between = [\"a.int\", \"b.int\"]"),
            );
            return;
        }
        let (Some(a), Some(b)) = (
            self.name_ref(cx, &between[0]),
            self.name_ref(cx, &between[1]),
        ) else {
            return;
        };
        let boost = s.boosted_by.as_ref().and_then(|bb| self.name_ref(cx, bb));
        let role = Role::Competition(cx.qualify(&c.name));
        // Two suppressions, each switched on by one intention node and inhibiting
        // the other (Fig. 2.9).
        for (k, (own, other)) in [(a.clone(), b.clone()), (b, a)].into_iter().enumerate() {
            let local = format!("{}.sup_{k}", c.name);
            let name = self.sugar_node(
                cx,
                cx.qualify(&local),
                c.name_span.clone(),
                s.self_exc.as_ref(),
                None,
            );
            self.sugar_link(
                cx,
                &name,
                own,
                Link::excite(table_a5::SUPPRESSION_INPUT),
                s.activation.as_ref(),
                &role,
            );
            if let Some(bst) = &boost {
                self.sugar_link(
                    cx,
                    &name,
                    bst.clone(),
                    Link::excite(table_a5::BOOST),
                    s.boost.as_ref(),
                    &role,
                );
            }
            self.sugar_link(
                cx,
                &name,
                other,
                Link::INHIBIT,
                s.inhibition.as_ref(),
                &role,
            );
        }
    }
}
