//! The default figure of a trace, as the thesis draws its results
//! (Figs. 3.12–3.17): node time courses grouped by instance — one panel per
//! prefix before the last dot, so `mtc.int`, `mtc.cos`, `mtc.perc`, `mtc.sup`
//! share a panel — fields as kymographs with a colour bar, readouts, timing
//! variables and ports as line plots (one panel per instance and unit), and the
//! world's events as vertical dotted lines in every panel.

use crate::plan::ElementKind;
use crate::plot::{Heatmap, Panel, Plot, Series};

use super::{ChannelData, ChannelKind, Group, Selector, Trace};

/// What to draw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LayoutOptions {
    /// Channels drawn (all when empty).
    pub channels: Selector,
    /// Start of the time window, s.
    pub from: Option<f64>,
    /// End of the time window, s.
    pub to: Option<f64>,
}

impl LayoutOptions {
    fn within(&self, t: f64) -> bool {
        self.from.is_none_or(|a| t >= a) && self.to.is_none_or(|b| t <= b)
    }
}

/// Split `mtc.int` into (`mtc`, `int`); a name without a dot has an empty prefix.
fn split(name: &str) -> (&str, &str) {
    match name.rfind('.') {
        Some(i) => (&name[..i], &name[i + 1..]),
        None => ("", name),
    }
}

/// A channel's panel group: its place in the figure and its name (sensors and
/// motors share the port panels).
fn panel_group(g: Group) -> (u8, &'static str) {
    match g {
        Group::Element(ElementKind::Node) => (0, "node"),
        Group::Element(ElementKind::Field) => (1, "field"),
        Group::Element(ElementKind::Readout) => (2, "readout"),
        Group::Element(ElementKind::Timing) => (3, "timing"),
        Group::Element(ElementKind::Sensor | ElementKind::Motor) => (4, "port"),
        Group::Element(ElementKind::Select | ElementKind::Dimension) => (5, "select"),
        Group::World => (6, "world"),
    }
}

fn group_order(g: Group) -> u8 {
    panel_group(g).0
}

/// The panels of the default figure (in group order: nodes, fields, readouts,
/// timing, ports, world values; instances in order of first appearance).
pub fn figure(trace: &Trace, o: &LayoutOptions) -> Vec<Plot> {
    let vlines: Vec<f64> = trace
        .events
        .iter()
        .filter(|e| o.within(e.t))
        .map(|e| e.t)
        .collect();
    let chans: Vec<&ChannelData> = trace
        .channels
        .iter()
        .filter(|c| o.channels.matches(&c.spec.name))
        .collect();
    // (order, key) → panel, keeping first appearance within a group.
    let mut keyed: Vec<((u8, usize), Plot)> = Vec::new();
    let mut line_keys: Vec<(u8, String, String)> = Vec::new();
    for (n, ch) in chans.iter().enumerate() {
        let idx: Vec<usize> = (0..ch.len()).filter(|&i| o.within(ch.times[i])).collect();
        if let ChannelKind::Vector { min, max, .. } = ch.spec.kind {
            keyed.push((
                (group_order(ch.spec.group), n),
                Plot::Heatmap(Heatmap {
                    title: ch.spec.name.clone(),
                    x_label: "t (s)".into(),
                    // The dimension by its name and unit (`hue [deg]`); a trace
                    // written before they were recorded says what it can.
                    y_label: ch
                        .spec
                        .axis
                        .as_ref()
                        .map_or_else(|| "position".to_string(), |a| a.label()),
                    z_label: "activation u".into(),
                    times: idx.iter().map(|&i| ch.times[i]).collect(),
                    y_range: (min, max),
                    columns: idx.iter().map(|&i| ch.sample(i).to_vec()).collect(),
                    z_range: None,
                    vlines: vlines.clone(),
                    // Activations: 0 is the threshold.
                    symmetric: true,
                }),
            ));
            continue;
        }
        let (prefix, leaf) = split(&ch.spec.name);
        // Nodes and timing systems group by instance (and unit); ports, readouts
        // and world values by unit only.
        let by_instance = matches!(
            ch.spec.group,
            Group::Element(ElementKind::Node | ElementKind::Timing)
        );
        let order = group_order(ch.spec.group);
        let key = if by_instance {
            (order, prefix.to_string(), ch.spec.unit.clone())
        } else {
            (order, String::new(), ch.spec.unit.clone())
        };
        let points: Vec<(f64, f64)> = idx
            .iter()
            .map(|&i| (ch.times[i], ch.sample(i)[0]))
            .collect();
        let label = if by_instance && !prefix.is_empty() {
            leaf.to_string()
        } else {
            ch.spec.name.clone()
        };
        let series = Series::new(label, points);
        if let Some(k) = line_keys.iter().position(|k| *k == key) {
            if let Some((_, Plot::Lines(p))) =
                keyed.iter_mut().find(|((_, m), _)| *m == usize::MAX - k)
            {
                p.series.push(series);
            }
            continue;
        }
        let unit = if ch.spec.unit.is_empty() || ch.spec.unit == "1" {
            String::new()
        } else {
            format!(" ({})", ch.spec.unit)
        };
        let title = match (ch.spec.group, prefix) {
            (Group::NODE, "") => "nodes".to_string(),
            (Group::NODE, p) => p.to_string(),
            (Group::Element(ElementKind::Timing), p) => format!("{p}{unit}"),
            (g, _) => format!("{}s{unit}", panel_group(g).1),
        };
        let y_label = match ch.spec.group {
            Group::NODE => "u".to_string(),
            _ => ch.spec.unit.clone(),
        };
        line_keys.push(key);
        keyed.push((
            (
                group_order(ch.spec.group),
                usize::MAX - (line_keys.len() - 1),
            ),
            Plot::Lines(Panel {
                title,
                x_label: "t (s)".into(),
                y_label,
                series: vec![series],
                vlines: vlines.clone(),
                y_range: None,
                hlines: if ch.spec.group == Group::NODE {
                    vec![(0.0, "threshold u = 0".to_string())]
                } else {
                    Vec::new()
                },
            }),
        ));
    }
    // Stable sort on the group only: within a group, order of first appearance.
    keyed.sort_by_key(|((g, _), _)| *g);
    keyed.into_iter().map(|(_, p)| p).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{ChannelSpec, Event};

    fn trace() -> Trace {
        let mut chans = Vec::new();
        for name in ["mtc.int", "mtc.cos", "mtb.int", "mtc.perc", "solo"] {
            chans.push(ChannelData::new(ChannelSpec::scalar(
                name,
                "1",
                Group::NODE,
            )));
        }
        chans.push(ChannelData::new(ChannelSpec::vector(
            "perc.field",
            4,
            0.0,
            1.0,
        )));
        chans.push(ChannelData::new(ChannelSpec::scalar(
            "ball.x",
            "m",
            Group::Element(ElementKind::Sensor),
        )));
        chans.push(ChannelData::new(ChannelSpec::scalar(
            "arm.q",
            "m",
            Group::Element(ElementKind::Sensor),
        )));
        chans.push(ChannelData::new(ChannelSpec::scalar(
            "timer.x",
            "",
            Group::Element(ElementKind::Timing),
        )));
        chans.push(ChannelData::new(ChannelSpec::scalar(
            "timer.half_cycle",
            "s",
            Group::Element(ElementKind::Timing),
        )));
        for c in &mut chans {
            let n = c.spec.kind.len();
            for k in 0..100 {
                c.push(k as f64 * 0.1, &vec![k as f64; n]);
            }
        }
        let ev = |t| Event {
            t,
            source: "world".into(),
            name: "caught".into(),
            at: None,
            detail: String::new(),
            world: None,
        };
        Trace::new(Default::default(), chans, vec![ev(2.0), ev(8.0)])
    }

    fn titles(p: &[Plot]) -> Vec<String> {
        p.iter()
            .map(|p| match p {
                Plot::Lines(l) => l.title.clone(),
                Plot::Heatmap(h) => format!("heat:{}", h.title),
            })
            .collect()
    }

    #[test]
    fn default_layout_groups_nodes_by_instance() {
        let f = figure(&trace(), &LayoutOptions::default());
        assert_eq!(
            titles(&f),
            [
                "mtc",
                "mtb",
                "nodes",
                "heat:perc.field",
                "timer",
                "timer (s)",
                "ports (m)"
            ]
        );
        let Plot::Lines(mtc) = &f[0] else { panic!() };
        let labels: Vec<&str> = mtc.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["int", "cos", "perc"]);
        assert_eq!(mtc.vlines, [2.0, 8.0]);
        let Plot::Lines(ports) = &f[6] else { panic!() };
        assert_eq!(ports.series.len(), 2);
        let Plot::Heatmap(h) = &f[3] else { panic!() };
        assert_eq!(h.columns.len(), 100);
        assert_eq!(h.columns[5], [5.0; 4]);
        assert_eq!(h.vlines, [2.0, 8.0]);
    }

    #[test]
    fn selection_and_time_window() {
        let o = LayoutOptions {
            channels: Selector::new(&["mtc.*,perc.*"]),
            from: Some(1.0),
            to: Some(5.0),
        };
        let f = figure(&trace(), &o);
        assert_eq!(titles(&f), ["mtc", "heat:perc.field"]);
        let Plot::Lines(mtc) = &f[0] else { panic!() };
        let xs: Vec<f64> = mtc.series[0].points.iter().map(|p| p.0).collect();
        assert!(xs.iter().all(|&t| (1.0..=5.0).contains(&t)));
        assert_eq!(xs.len(), 41);
        assert_eq!(mtc.vlines, [2.0]);
    }
}
