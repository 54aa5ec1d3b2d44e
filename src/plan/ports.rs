//! Ports: the named scalar signals a world provides (sensors) or accepts
//! (motors), and the one rule by which an architecture's declared ports match a
//! world's — used by `dfc check --world` before a run and by the runtime's
//! binding when a run starts.

/// One named scalar port of a world, with the unit of its values (SI; `"1"` for
/// dimensionless).
#[derive(Debug, Clone, PartialEq)]
pub struct PortDecl {
    /// Port name as architectures refer to it, e.g. `ball.catch_point`.
    pub name: String,
    /// Unit of the values, e.g. `"m"`, `"s"`, `"rad"`, `"1"`.
    pub unit: String,
    /// One line saying what the port carries.
    pub doc: String,
}

impl PortDecl {
    /// A port declaration.
    pub fn new(name: &str, unit: &str, doc: &str) -> Self {
        Self {
            name: name.to_owned(),
            unit: unit.to_owned(),
            doc: doc.to_owned(),
        }
    }
}

/// An array sensor port of a world: a pattern over `axes` (row-major, the last
/// fastest), with the unit of its values.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayPortDecl {
    /// Port name.
    pub name: String,
    /// Unit of the values (`"1"` for dimensionless).
    pub unit: String,
    /// The grid: per axis a dimension's name and unit, range and samples.
    pub axes: Vec<super::DimPlan>,
    /// One line saying what the port carries.
    pub doc: String,
}

impl ArrayPortDecl {
    /// The number of values of one reading.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|d| d.samples).product()
    }
    /// Whether a reading is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// `x[41] × hue[30]`, for messages.
    pub fn grid(&self) -> String {
        grid_text(&self.axes)
    }
}

/// `x[41 over 0..1] × hue[30 over 0..1]`, for messages about grids.
pub fn grid_text(axes: &[super::DimPlan]) -> String {
    axes.iter()
        .map(|d| format!("{}[{} over {}..{}]", d.name, d.samples, d.min, d.max))
        .collect::<Vec<_>>()
        .join(" × ")
}

/// How a port an architecture declares fits the ports a world offers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PortMatch<'a> {
    /// Same name and unit: the world's port `index`.
    Found(usize),
    /// No port of that name.
    Missing,
    /// A port of that name, in another unit.
    Unit {
        /// Its index among the offered ports.
        index: usize,
        /// The world's declaration.
        offered: &'a PortDecl,
    },
}

/// Match a declared port (`name`, `unit`) against the `offered` ones: by name,
/// and then the unit must be the same string.
pub fn match_port<'a>(name: &str, unit: &str, offered: &'a [PortDecl]) -> PortMatch<'a> {
    match offered.iter().position(|p| p.name == name) {
        None => PortMatch::Missing,
        Some(index) if offered[index].unit == unit => PortMatch::Found(index),
        Some(index) => PortMatch::Unit {
            index,
            offered: &offered[index],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_by_name_then_unit() {
        let ports = [PortDecl::new("a", "m", ""), PortDecl::new("b", "s", "")];
        assert_eq!(match_port("b", "s", &ports), PortMatch::Found(1));
        assert_eq!(match_port("c", "s", &ports), PortMatch::Missing);
        assert!(matches!(
            match_port("a", "cm", &ports),
            PortMatch::Unit { index: 0, offered } if offered.unit == "m"
        ));
    }
}
