//! Graphviz DOT of the flattened dependency graph, clustered by instance.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use petgraph::visit::EdgeRef;

use super::check::{EdgeKind, Graph};

#[derive(Default)]
struct Cluster {
    members: Vec<usize>,
    children: BTreeMap<String, Cluster>,
}

/// Render `g` as DOT: one cluster per module instance (nested), nodes as circles,
/// fields as boxes, signals (ports, readouts, timing, selects) as ellipses;
/// excitatory couplings green with arrows, inhibitory red with bars, signal reads
/// dashed grey. Self-excitation loops are left out for legibility.
pub fn to_dot(g: &Graph, title: &str) -> String {
    let graph = &g.graph;
    let mut root = Cluster::default();
    for i in graph.node_indices() {
        let (name, _) = &graph[i];
        let parts: Vec<&str> = name.split('.').collect();
        let mut c = &mut root;
        let mut prefix = String::new();
        for p in &parts[..parts.len() - 1] {
            if !prefix.is_empty() {
                prefix.push('.');
            }
            prefix.push_str(p);
            c = c.children.entry(prefix.clone()).or_default();
        }
        c.members.push(i.index());
    }
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", esc(title));
    out.push_str("  graph [rankdir=LR, fontname=\"Helvetica\", fontsize=11, newrank=true];\n");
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
        let label = full.rsplit_once('.').map_or(full.as_str(), |(_, l)| l);
        let shape = match *kind {
            "node" => "shape=circle, style=filled, fillcolor=\"#fdebd0\"",
            "field" => "shape=box, style=filled, fillcolor=\"#d6eaf8\"",
            "timing" => "shape=doubleoctagon, style=filled, fillcolor=\"#e8daef\"",
            "sensor" | "motor" => "shape=cds, style=filled, fillcolor=\"#d5f5e3\"",
            _ => "shape=ellipse",
        };
        let _ = writeln!(
            out,
            "{pad}n{m} [label=\"{}\", tooltip=\"{} {}\", {shape}];",
            esc(label),
            kind,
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
