//! The flattened dependency graph (petgraph): every element and what flows
//! between them, built from the checked architecture, and its Graphviz DOT
//! rendering, clustered by instance.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;

use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;

use super::check::{Checked, End};
use super::ir::{InputIr, InputKind, SigId};
use crate::plan::{ElementKind, Signal};

/// Kind of an edge of the dependency graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeKind {
    /// A weighted coupling (or self-excitation) between dynamic elements.
    Coupling(f64),
    /// A signal read (gate, target, boost source, ...).
    Signal,
}

/// The flattened dependency graph: elements and what flows between them.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    /// Nodes are `(full name, kind)`.
    pub graph: DiGraph<(String, ElementKind), EdgeKind>,
    /// For each node (by index), the module instances it was written in,
    /// outermost first (`["mm", "mm.up"]`); empty at top level.
    pub instances: Vec<Vec<String>>,
}

/// The graph nodes of each kind of element, by position in its table.
#[derive(Default)]
struct Index {
    by_kind: HashMap<ElementKind, Vec<NodeIndex>>,
}

impl Index {
    fn of(&self, kind: ElementKind, i: usize) -> NodeIndex {
        self.by_kind[&kind][i]
    }
    /// The element a signal comes from (none for a constant).
    fn source(&self, s: Signal) -> Option<NodeIndex> {
        Some(match s {
            Signal::Const(_) => return None,
            Signal::Sensor(i) => self.of(ElementKind::Sensor, i.index()),
            Signal::NodeOutput(i) | Signal::NodeActivation(i) => {
                self.of(ElementKind::Node, i.index())
            }
            Signal::Readout(i) => self.of(ElementKind::Readout, i.index()),
            // A timing variable is drawn as an edge from its timing system.
            Signal::Timing(i, _) => self.of(ElementKind::Timing, i.index()),
            Signal::Select(i) => self.of(ElementKind::Select, i.index()),
        })
    }
}

/// Build the graph of a checked architecture: one node per element (dimensions
/// excepted), coupling edges with their weights (self-excitation as a loop), and
/// a signal edge from each signal's source to each element reading it.
pub(crate) fn build(c: &Checked) -> Graph {
    let ir = &c.ir;
    let mut g = Graph::default();
    let mut idx = Index::default();
    let names = [
        (
            ElementKind::Node,
            ir.nodes.iter().map(|e| &e.name).collect::<Vec<_>>(),
        ),
        (
            ElementKind::Field,
            ir.fields.iter().map(|e| &e.name).collect(),
        ),
        (
            ElementKind::Readout,
            ir.readouts.iter().map(|e| &e.name).collect(),
        ),
        (
            ElementKind::Timing,
            ir.timings.iter().map(|e| &e.name).collect(),
        ),
        (
            ElementKind::Select,
            ir.selects.iter().map(|e| &e.name).collect(),
        ),
        (
            ElementKind::Sensor,
            ir.sensors.iter().map(|e| &e.name).collect(),
        ),
        (
            ElementKind::Motor,
            ir.motors.iter().map(|e| &e.name).collect(),
        ),
    ];
    for (kind, list) in names {
        let nodes = list
            .into_iter()
            .map(|n| g.graph.add_node((n.clone(), kind)))
            .collect();
        idx.by_kind.insert(kind, nodes);
    }
    // The instance chain of each element, from the scope it was written in.
    g.instances = g
        .graph
        .node_indices()
        .map(|i| {
            let scope = ir.scopes.get(&g.graph[i].0).map_or("", String::as_str);
            let mut chain: Vec<String> = scope
                .match_indices('.')
                .map(|(k, _)| &scope[..k])
                .filter(|p| ir.instances.contains(*p))
                .map(str::to_string)
                .collect();
            if !scope.is_empty() {
                chain.push(scope.to_string());
            }
            chain
        })
        .collect();
    let reads = |g: &mut Graph, reader: NodeIndex, s: SigId| {
        if let Some(src) = idx.source(c.signal(s)) {
            g.graph.add_edge(src, reader, EdgeKind::Signal);
        }
    };
    let input_reads = |i: &InputIr| -> Vec<SigId> {
        match &i.kind {
            InputKind::Constant(_) => vec![],
            InputKind::Boost { signal, .. } => vec![*signal],
            InputKind::Gauss { centers, gain, .. } => {
                centers.iter().flatten().copied().chain(*gain).collect()
            }
            InputKind::Near { a, b, .. } => vec![*a, *b],
            InputKind::Window {
                signal,
                above,
                below,
                ..
            } => vec![*signal, *above, *below],
            // The sensor itself is an edge of its own below.
            InputKind::Pattern { gain, .. } => gain.iter().copied().collect(),
        }
    };
    for (i, n) in ir.nodes.iter().enumerate() {
        let me = idx.of(ElementKind::Node, i);
        if n.self_exc != 0.0 {
            g.graph.add_edge(me, me, EdgeKind::Coupling(n.self_exc));
        }
    }
    for (i, n) in ir.nodes.iter().enumerate() {
        let me = idx.of(ElementKind::Node, i);
        for s in n.inputs.iter().flat_map(input_reads) {
            reads(&mut g, me, s);
        }
    }
    for (i, f) in ir.fields.iter().enumerate() {
        let me = idx.of(ElementKind::Field, i);
        for s in f.inputs.iter().flat_map(input_reads) {
            reads(&mut g, me, s);
        }
    }
    for &(f, _, si, _) in &c.patterns {
        let (src, me) = (
            idx.of(ElementKind::Sensor, si),
            idx.of(ElementKind::Field, f.index()),
        );
        g.graph.add_edge(src, me, EdgeKind::Signal);
    }
    let end = |e: End| match e {
        End::Node(i) => idx.of(ElementKind::Node, i.index()),
        End::Field(i) => idx.of(ElementKind::Field, i.index()),
    };
    for (cp, &(a, b)) in ir.couples.iter().zip(&c.couple_ends) {
        g.graph
            .add_edge(end(a), end(b), EdgeKind::Coupling(cp.weight));
    }
    for (i, f) in c.readout_fields.iter().enumerate() {
        let (src, me) = (
            idx.of(ElementKind::Field, f.index()),
            idx.of(ElementKind::Readout, i),
        );
        g.graph.add_edge(src, me, EdgeKind::Signal);
    }
    for (i, t) in ir.timings.iter().enumerate() {
        let me = idx.of(ElementKind::Timing, i);
        for &s in t.reads.each() {
            reads(&mut g, me, s);
        }
    }
    for (i, s) in ir.selects.iter().enumerate() {
        let me = idx.of(ElementKind::Select, i);
        for (w, v) in &s.cases {
            reads(&mut g, me, *w);
            reads(&mut g, me, *v);
        }
        reads(&mut g, me, s.default);
    }
    for (i, m) in ir.motors.iter().enumerate() {
        let me = idx.of(ElementKind::Motor, i);
        reads(&mut g, me, m.from);
    }
    g
}

#[derive(Default)]
struct Cluster {
    members: Vec<usize>,
    children: BTreeMap<String, Cluster>,
}

/// Render `g` as DOT: one cluster per module instance (nested) — the instance an
/// element was written in, not the dots of its name (`grasp.prec` written beside
/// an instance `grasp` stays outside it) — nodes as circles, fields as boxes,
/// signals (ports, readouts, timing, selects) as ellipses; excitatory couplings
/// green with arrows, inhibitory red with bars, signal reads dashed grey.
/// Self-excitation loops are left out for legibility. Weights are `label`s,
/// which dot lays out as part of the graph; the rank and node separations leave
/// them room, so no edge crosses a weight (0 of 59 in the catching graph with
/// graphviz 2.43, against 2 at dot's defaults).
pub fn to_dot(g: &Graph, title: &str) -> String {
    let graph = &g.graph;
    let mut root = Cluster::default();
    for i in graph.node_indices() {
        let mut c = &mut root;
        for inst in g.instances.get(i.index()).into_iter().flatten() {
            c = c.children.entry(inst.clone()).or_default();
        }
        c.members.push(i.index());
    }
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", esc(title));
    out.push_str("  graph [rankdir=LR, fontname=\"Helvetica\", fontsize=11, newrank=true, ranksep=0.7, nodesep=0.4];\n");
    out.push_str("  node [fontname=\"Helvetica\", fontsize=10];\n  edge [fontname=\"Helvetica\", fontsize=8];\n");
    write_cluster(g, &root, "", 1, &mut out);
    for e in graph.edge_references() {
        let (a, b) = (e.source(), e.target());
        if a == b {
            continue;
        }
        let style = match *e.weight() {
            EdgeKind::Coupling(w) if w < 0.0 => {
                format!("color=\"#c0392b\", arrowhead=tee, label=\"{w}\"")
            }
            EdgeKind::Coupling(w) => format!("color=\"#1e8449\", label=\"{w}\""),
            EdgeKind::Signal => "color=\"#7f8c8d\", style=dashed, arrowhead=empty".to_string(),
        };
        let _ = writeln!(out, "  n{} -> n{} [{style}];", a.index(), b.index());
    }
    out.push_str("}\n");
    out
}

fn write_cluster(g: &Graph, c: &Cluster, name: &str, depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth);
    for &m in &c.members {
        let (full, kind) = &g.graph[petgraph::graph::NodeIndex::new(m)];
        // The name inside its instance: `mm.fix.int` in `mm` is `fix.int`.
        let label = full
            .strip_prefix(name)
            .and_then(|l| l.strip_prefix('.'))
            .filter(|_| !name.is_empty())
            .unwrap_or(full);
        let shape = match *kind {
            ElementKind::Node => "shape=circle, style=filled, fillcolor=\"#fdebd0\"",
            ElementKind::Field => "shape=box, style=filled, fillcolor=\"#d6eaf8\"",
            ElementKind::Timing => "shape=doubleoctagon, style=filled, fillcolor=\"#e8daef\"",
            ElementKind::Sensor | ElementKind::Motor => {
                "shape=cds, style=filled, fillcolor=\"#d5f5e3\""
            }
            ElementKind::Readout | ElementKind::Select | ElementKind::Dimension => "shape=ellipse",
        };
        let _ = writeln!(
            out,
            "{pad}n{m} [label=\"{}\", tooltip=\"{} {}\", {shape}];",
            esc(label),
            kind.name(),
            esc(full)
        );
    }
    for (child, cc) in &c.children {
        let label = child.strip_prefix(&format!("{name}.")).unwrap_or(child);
        let _ = writeln!(out, "{pad}subgraph \"cluster_{}\" {{", esc(child));
        let _ = writeln!(
            out,
            "{pad}  label=\"{}\"; style=rounded; color=\"#95a5a6\";",
            esc(label)
        );
        write_cluster(g, cc, child, depth + 1, out);
        let _ = writeln!(out, "{pad}}}");
    }
}

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}
