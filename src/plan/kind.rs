//! The kinds of element an architecture is made of: one enumeration for the
//! symbol table, the dependency graph, trace channel groups and step errors.

use std::fmt;

/// What kind of element a name, a graph node, a trace channel or an error is about.
///
/// Adding a kind here makes the compiler list every `match` that must handle it
/// (none of them has a wildcard arm).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ElementKind {
    /// A sampled metric dimension (`[dimension.X]`).
    Dimension,
    /// A dynamical node (eq. 2.9).
    Node,
    /// A dynamic neural field (eq. 2.6).
    Field,
    /// A peak-position readout (eq. 3.10).
    Readout,
    /// A timing system (eqs. 3.1–3.8).
    Timing,
    /// A gated choice among signals.
    Select,
    /// A sensor port.
    Sensor,
    /// A motor port.
    Motor,
}

impl ElementKind {
    /// Every kind.
    pub const ALL: [ElementKind; 8] = [
        ElementKind::Dimension,
        ElementKind::Node,
        ElementKind::Field,
        ElementKind::Readout,
        ElementKind::Timing,
        ElementKind::Select,
        ElementKind::Sensor,
        ElementKind::Motor,
    ];

    /// Lower-case name, as in trace metadata and messages (`node`, `timing`).
    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Dimension => "dimension",
            ElementKind::Node => "node",
            ElementKind::Field => "field",
            ElementKind::Readout => "readout",
            ElementKind::Timing => "timing",
            ElementKind::Select => "select",
            ElementKind::Sensor => "sensor",
            ElementKind::Motor => "motor",
        }
    }

    /// The kind named `s` ([`ElementKind::name`]).
    pub fn from_name(s: &str) -> Option<ElementKind> {
        ElementKind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// With an article, for messages: "a node", "a timing system".
    pub fn what(self) -> &'static str {
        match self {
            ElementKind::Dimension => "a dimension",
            ElementKind::Node => "a node",
            ElementKind::Field => "a field",
            ElementKind::Readout => "a readout",
            ElementKind::Timing => "a timing system",
            ElementKind::Select => "a select",
            ElementKind::Sensor => "a sensor port",
            ElementKind::Motor => "a motor port",
        }
    }
}

impl fmt::Display for ElementKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ElementKind::Timing => "timing system",
            other => other.name(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in ElementKind::ALL {
            assert_eq!(ElementKind::from_name(k.name()), Some(k));
        }
        assert_eq!(ElementKind::from_name("port"), None);
    }
}
