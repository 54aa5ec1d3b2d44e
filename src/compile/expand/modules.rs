//! Module instances: `[use.NAME]` loads a module file (each file read and parsed
//! once), binds its parameters at the use site and expands it under the instance's
//! scope with a "while expanding" frame.

use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;

use super::{Bound, Ctx, Expander, Loaded, MAX_DEPTH, MAX_ELEMENTS, MAX_INSTANCES, read_text};
use crate::compile::ir::*;
use crate::diag::{Code, Diagnostic, FileId, Label, did_you_mean};
use crate::spec::{self, Item, ParamKind, ParsedFile, Sig};
use toml::Spanned;

impl Expander {
    // ---- modules ------------------------------------------------------------

    /// Expand one `[use.NAME]`; `false` when the instance could not be expanded at
    /// all (its problem is reported).
    pub(super) fn use_module(&mut self, cx: &Ctx<'_>, u: &Item<spec::UseSpec>) -> bool {
        let use_at = cx.origin(u.name_span.clone());
        let mod_at = cx.origin(u.spec.module.span());
        let rel = u.spec.module.get_ref();
        let path = cx.dir.join(rel);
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
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.stack.contains(&canon) {
            self.diags.push(
                mod_at.error(Code::ModuleCycle, format!("module '{rel}' uses itself"), "this use closes a cycle")
                    .hint("a module cannot contain an instance of itself, directly or through other modules"),
            );
            return false;
        }
        let loaded =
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
                    return false;
                }
            };
        let (file, parsed, parse_diags) = loaded;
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
        // A module with syntax errors is not expanded: the instance is dropped,
        // so references into it are not reported again, and the rest of the
        // using file is still checked.
        if parsed.damaged || parsed.header_failed {
            return false;
        }
        let Some((m, _)) = &parsed.module else {
            if parsed.architecture.is_some() {
                self.diags.push(
                    mod_at
                        .error(
                            Code::NotAModule,
                            format!("'{rel}' is an architecture, not a module file"),
                            "not a module",
                        )
                        .hint("a module file has a [module] section instead of [architecture]"),
                );
            }
            return false;
        };
        // Bind parameters at the use site.
        let mut env: HashMap<String, Bound> = HashMap::new();
        let mut failed: HashSet<String> = HashSet::new();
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
            match self.bind_value(cx, key, kind, value, &at) {
                Some(b) => {
                    env.insert(key.clone(), b);
                }
                None => {
                    failed.insert(key.clone());
                }
            }
        }
        let mcx_scope = cx.qualify(&u.name);
        // A default may name a parameter bound at the use site (`default =
        // "$target"`): defaults see those bindings, not each other.
        let (bound, bound_failed) = (env.clone(), failed.clone());
        for (key, decl) in &m.params {
            if env.contains_key(key) || u.spec.bind.contains_key(key) {
                continue;
            }
            match &decl.get_ref().default {
                Some(def) => {
                    // A default is written in the module: names are local to the instance.
                    let kind = *decl.get_ref().kind.get_ref();
                    let inner = Ctx {
                        file,
                        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
                        scope: mcx_scope.clone(),
                        env: &bound,
                        failed: &bound_failed,
                        trace: trace.clone(),
                        defaults: cx.defaults,
                        depth: cx.depth + 1,
                    };
                    let at = inner.origin(def.span());
                    match self.bind_value(&inner, key, kind, def, &at) {
                        Some(b) => {
                            env.insert(key.clone(), b);
                        }
                        None => {
                            failed.insert(key.clone());
                        }
                    }
                }
                None => {
                    failed.insert(key.clone());
                    self.diags.push(
                        use_at
                            .error(
                                Code::UnboundParam,
                                format!("parameter '{key}' of module '{rel}' is not bound"),
                                "this instance",
                            )
                            .related(file, decl.span(), "declared here")
                            .hint(format!("add {key} = ... to bind of [use.{}]", u.name)),
                    );
                }
            }
        }
        self.stack.push(canon);
        self.ir.instances.insert(mcx_scope.clone());
        let inner = Ctx {
            file,
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            scope: mcx_scope,
            env: &env,
            failed: &failed,
            trace,
            defaults: cx.defaults,
            depth: cx.depth + 1,
        };
        self.expand(&parsed, inner);
        self.stack.pop();
        self.use_site_inputs(cx, u);
        true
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
