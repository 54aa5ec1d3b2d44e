//! Module instances: `[use.NAME]` loads a module file (each file read and parsed
//! once), binds its parameters at the use site and expands it under the instance's
//! scope with a "while expanding" frame.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::{Bound, Ctx, Expander, Loaded, MAX_DEPTH, MAX_ELEMENTS, MAX_INSTANCES, read_text};
use crate::compile::ir::*;
use crate::diag::{Code, Diagnostic, FileId, Label, did_you_mean};
use crate::spec::{self, Item, ParamKind, ParsedFile, Sig};
use toml::Spanned;

/// A module file loaded for one `[use.NAME]`, with what its expansion is scoped by.
struct Instance {
    /// The instance's full name (`NAME`, or `outer.NAME` inside another instance).
    scope: String,
    /// The module file's directory: its own `[use.*]` paths are relative to it.
    dir: PathBuf,
    /// Its canonical path, on the stack of files being expanded while it is.
    canon: PathBuf,
    file: FileId,
    parsed: Arc<ParsedFile>,
    /// Its "while expanding" frame, then the use site's frames.
    trace: Arc<[Label]>,
}

impl Instance {
    /// The context in which the module's own text is read: its file, directory and
    /// frames, the instance's scope, the parameters `b` binds.
    fn ctx<'a>(&self, cx: &Ctx<'_>, b: &'a Bindings) -> Ctx<'a> {
        Ctx {
            file: self.file,
            dir: self.dir.clone(),
            scope: self.scope.clone(),
            env: &b.env,
            failed: &b.failed,
            trace: self.trace.clone(),
            defaults: cx.defaults,
            depth: cx.depth + 1,
        }
    }
}

/// The parameters of one instance: bound, or already reported as wrong.
#[derive(Clone, Default)]
struct Bindings {
    env: HashMap<String, Bound>,
    failed: HashSet<String>,
}

impl Bindings {
    /// `key`'s binding, or its failure when `bind_value` reported one.
    fn record(&mut self, key: &str, bound: Option<Bound>) {
        match bound {
            Some(b) => {
                self.env.insert(key.to_string(), b);
            }
            None => {
                self.failed.insert(key.to_string());
            }
        }
    }
}

impl Expander {
    // ---- modules ------------------------------------------------------------

    /// Expand one `[use.NAME]`: load the module file, bind the use's parameters,
    /// expand the instance. `false` when the instance could not be expanded at all
    /// (its problem is reported).
    pub(super) fn use_module(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) -> bool {
        let Some(inst) = self.load_module(cx, u) else {
            return false;
        };
        let Some(bound) = self.bind_use(cx, u, &inst) else {
            return false;
        };
        self.expand_instance(cx, u, inst, bound);
        true
    }

    /// Load the module file a `[use.NAME]` names, within the limits on nesting and
    /// instances and outside a cycle, and report its parse diagnostics under the
    /// instance's "while expanding" frame. `None` when there is nothing to expand:
    /// a limit, a cycle, a missing file or a file with syntax errors (the instance
    /// is dropped, so references into it are not reported again, and the rest of
    /// the using file is still checked).
    fn load_module(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) -> Option<Instance> {
        let mod_at = cx.origin(u.spec.module.span());
        let rel = u.spec.module.get_ref();
        let path = cx.dir.join(rel);
        if !self.instance_allowed(cx, u) {
            return None;
        }
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.stack.contains(&canon) {
            self.diags.push(
                mod_at.error(Code::ModuleCycle, format!("module '{rel}' uses itself"), "this use closes a cycle")
                    .hint("a module cannot contain an instance of itself, directly or through other modules"),
            );
            return None;
        }
        let (file, parsed, parse_diags) =
            match self.load(&path, &canon) {
                Ok(l) => l,
                Err(msg) => {
                    self.diags
                        .push(mod_at.error(Code::ModuleNotFound, msg, "this module").hint(
                            format!(
                                "module paths are relative to the file that uses them ({})",
                                cx.dir.display()
                            ),
                        ));
                    return None;
                }
            };
        let frame = Label::new(
            cx.file,
            u.name_span.clone(),
            format!("while expanding `{}` from {rel}", cx.qualify(&u.name)),
        );
        let mut trace: Vec<Label> = vec![frame];
        trace.extend(cx.trace.iter().cloned());
        let trace: Arc<[Label]> = Arc::from(trace);
        for mut d in parse_diags {
            d.trace = trace.to_vec();
            self.diags.push(d);
        }
        if parsed.damaged || parsed.header_failed {
            return None;
        }
        Some(Instance {
            scope: cx.qualify(&u.name),
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            canon,
            file,
            parsed,
            trace,
        })
    }

    /// Whether one more instance stays within [`MAX_DEPTH`] levels of nesting and
    /// [`MAX_INSTANCES`] instances or [`MAX_ELEMENTS`] elements; reports it when
    /// not.
    fn instance_allowed(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) -> bool {
        let mod_at = cx.origin(u.spec.module.span());
        let rel = u.spec.module.get_ref();
        if cx.depth + 1 > MAX_DEPTH {
            self.diags.push(
                mod_at
                    .error(
                        Code::ModuleDepth,
                        format!("modules nest deeper than {MAX_DEPTH} levels"),
                        "here",
                    )
                    .hint("a module probably uses itself through another module"),
            );
            return false;
        }
        let elements = {
            let ir = &self.ir;
            ir.dims.len()
                + ir.nodes.len()
                + ir.fields.len()
                + ir.couples.len()
                + ir.readouts.len()
                + ir.timings.len()
                + ir.selects.len()
                + ir.sensors.len()
                + ir.motors.len()
        };
        if self.ir.instances.len() >= MAX_INSTANCES || elements >= MAX_ELEMENTS {
            // Said once, where the limit was reached, with the chain of uses
            // that led there; every later use is left out quietly.
            if !self.instances_capped {
                self.instances_capped = true;
                let mut d = mod_at
                    .error(
                        Code::ModuleInstances,
                        if elements >= MAX_ELEMENTS {
                            format!(
                                "more than {MAX_ELEMENTS} elements from module instances: this use of '{rel}' is one too many"
                            )
                        } else {
                            format!(
                                "more than {MAX_INSTANCES} module instances: this use of '{rel}' is one too many"
                            )
                        },
                        "the limit is reached here",
                    )
                    .hint("modules that use other modules several times multiply: count the instances each level makes");
                d.trace = cx.trace.to_vec();
                self.diags.push(d);
            }
            self.unreadable = true;
            return false;
        }
        true
    }

    /// Bind the module's parameters for this instance: the values the `[use.NAME]`
    /// binds, then the module's defaults for the rest (a default may name a
    /// parameter bound at the use site, `default = "$target"`: defaults see those
    /// bindings, not each other). `None` when the file is not a module, so there is
    /// nothing to bind against.
    fn bind_use(
        &mut self,
        cx: &Ctx<'_>,
        u: &Item<spec::UseSpec>,
        inst: &Instance,
    ) -> Option<Bindings> {
        let rel = u.spec.module.get_ref();
        let Some((m, _)) = &inst.parsed.module else {
            if inst.parsed.architecture.is_some() {
                self.diags.push(
                    cx.origin(u.spec.module.span())
                        .error(
                            Code::NotAModule,
                            format!("'{rel}' is an architecture, not a module file"),
                            "not a module",
                        )
                        .hint("a module file has a [module] section instead of [architecture]"),
                );
            }
            return None;
        };
        let mut b = Bindings::default();
        for (key, value) in &u.spec.bind {
            let at = cx.origin(value.span());
            let Some(decl) = m.params.get(key) else {
                let mut d = at.error(
                    Code::UnknownParam,
                    format!("module '{rel}' has no parameter '{key}'"),
                    "not a parameter of this module",
                );
                let names: Vec<&str> = m.params.keys().map(String::as_str).collect();
                d = match did_you_mean(key, names.iter().copied()) {
                    Some(s) => d.hint(format!("did you mean '{s}'?")),
                    None => d.hint(format!("its parameters are: {}", names.join(", "))),
                };
                self.diags.push(d);
                continue;
            };
            let kind = *decl.get_ref().kind.get_ref();
            let bound = self.bind_value(cx, key, kind, value, &at);
            b.record(key, bound);
        }
        let at_use = b.clone();
        for (key, decl) in &m.params {
            if b.env.contains_key(key) || u.spec.bind.contains_key(key) {
                continue;
            }
            let Some(def) = &decl.get_ref().default else {
                b.failed.insert(key.clone());
                self.diags.push(
                    cx.origin(u.name_span.clone())
                        .error(
                            Code::UnboundParam,
                            format!("parameter '{key}' of module '{rel}' is not bound"),
                            "this instance",
                        )
                        .related(inst.file, decl.span(), "declared here")
                        .hint(format!("add {key} = ... to bind of [use.{}]", u.name)),
                );
                continue;
            };
            // A default is written in the module: names are local to the instance.
            let kind = *decl.get_ref().kind.get_ref();
            let inner = inst.ctx(cx, &at_use);
            let at = inner.origin(def.span());
            let bound = self.bind_value(&inner, key, kind, def, &at);
            b.record(key, bound);
        }
        Some(b)
    }

    /// Expand the module's elements under the instance's scope, then the inputs the
    /// `[use.NAME]` gives them.
    fn expand_instance(
        &mut self,
        cx: &Ctx<'_>,
        u: &Item<spec::UseSpec>,
        inst: Instance,
        bound: Bindings,
    ) {
        self.stack.push(inst.canon.clone());
        self.ir.instances.insert(inst.scope.clone());
        self.expand(&inst.parsed, inst.ctx(cx, &bound));
        self.stack.pop();
        self.use_site_inputs(cx, u);
    }

    /// `inputs` of a `[use.NAME]`: appended to the instance's elements (their
    /// names are the module's, their signals the using file's).
    fn use_site_inputs(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) {
        let inst = cx.qualify(&u.name);
        for (local, list) in &u.spec.inputs {
            let full = format!("{inst}.{local}");
            let node = self.ir.nodes.iter().position(|n| n.name == full);
            let field = self.ir.fields.iter().position(|f| f.name == full);
            let (node, field) = match (node, field) {
                (Some(n), _) => (Some(n), None),
                (None, Some(f)) => (None, Some(f)),
                (None, None) => {
                    if self.ir.is_dropped(&full) {
                        continue;
                    }
                    let prefix = format!("{inst}.");
                    let names: Vec<&str> = self
                        .ir
                        .nodes
                        .iter()
                        .map(|n| n.name.as_str())
                        .chain(self.ir.fields.iter().map(|f| f.name.as_str()))
                        .filter_map(|n| n.strip_prefix(prefix.as_str()))
                        .collect();
                    let mut d = cx.origin(list.span()).error(
                        Code::UnknownElement,
                        format!(
                            "instance '{inst}' has no node or field '{local}' to give inputs to"
                        ),
                        "not an element of the instance",
                    );
                    d = match did_you_mean(local, names.iter().copied()) {
                        Some(s) => d.hint(format!("did you mean '{s}'?")),
                        None => d.hint(format!("its nodes and fields: {}", names.join(", "))),
                    };
                    self.diags.push(d);
                    continue;
                }
            };
            let axes = field.map(|f| self.ir.fields[f].axis_names.clone());
            let added = self.inputs(cx, list.get_ref(), axes.as_deref());
            match (node, field) {
                (Some(n), _) => self.ir.nodes[n].inputs.extend(added),
                (_, Some(f)) => self.ir.fields[f].inputs.extend(added),
                _ => {}
            }
        }
    }

    pub(super) fn bind_value(
        &mut self,
        cx: &Ctx<'_>,
        key: &str,
        kind: ParamKind,
        value: &Spanned<Sig>,
        at: &Origin,
    ) -> Option<Bound> {
        let b = match value.get_ref() {
            Sig::Lit(v) => {
                if !v.is_finite() {
                    self.diags.push(at.error(
                        Code::NonFinite,
                        format!("{v} is not a finite number"),
                        "not finite",
                    ));
                    return None;
                }
                Bound::Num(*v)
            }
            Sig::Name(n) if n.starts_with('$') => self.param(cx, n, at)?,
            Sig::Name(n) => {
                if !spec::read::valid_name(n) {
                    self.diags.push(at.error(
                        Code::BadName,
                        format!("'{n}' is not a valid name"),
                        "here",
                    ));
                    return None;
                }
                Bound::Name(
                    cx.qualify(n),
                    Arc::new(Via {
                        param: key.to_string(),
                        written: n.clone(),
                        scope: cx.scope.clone(),
                        at: at.clone(),
                    }),
                )
            }
        };
        let ok = matches!(
            (kind, &b),
            (ParamKind::Number, Bound::Num(_))
                | (ParamKind::Signal, _)
                | (ParamKind::Element | ParamKind::Dimension, Bound::Name(..))
        );
        if !ok {
            let found = match &b {
                Bound::Num(v) => format!("the number {}", crate::diag::show(*v)),
                Bound::Name(n, _) => format!("the name '{n}'"),
            };
            self.diags.push(
                at.error(
                    Code::ParamKind,
                    format!(
                        "parameter '{key}' takes {} {}, not {found}",
                        if kind == ParamKind::Element {
                            "an"
                        } else {
                            "a"
                        },
                        kind.name()
                    ),
                    "wrong kind",
                )
                .hint(match kind {
                    ParamKind::Number => "write a number".to_string(),
                    ParamKind::Element => "write the name of a node or field".to_string(),
                    ParamKind::Dimension => "write the name of a dimension".to_string(),
                    ParamKind::Signal => "write a number or a name".to_string(),
                }),
            );
            return None;
        }
        Some(b)
    }

    fn load(
        &mut self,
        path: &Path,
        canon: &Path,
    ) -> Result<(FileId, Arc<ParsedFile>, Vec<Diagnostic>), String> {
        if let Some(l) = self.cache.get(canon) {
            return Ok((l.file, l.parsed.clone(), l.diags.clone()));
        }
        let text = read_text(path)?;
        let file = self.sources.add(path.display().to_string(), text);
        let (parsed, diags) = spec::parse_file(file, self.sources.text(file));
        let parsed = Arc::new(parsed);
        self.cache.insert(
            canon.to_path_buf(),
            Loaded {
                file,
                parsed: parsed.clone(),
                diags: diags.clone(),
            },
        );
        Ok((file, parsed, diags))
    }
}
