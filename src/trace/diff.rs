//! Comparing two traces channel by channel and event by event.
//!
//! Two values agree when `|a − b| ≤ atol + rtol · max(|a|, |b|)` (both NaN agree;
//! one NaN does not). Samples are paired by time (within 1 µs); samples of one
//! trace with no partner in the other are counted, not compared. A diff
//! **fails** when a shared channel diverges or the world's events differ;
//! channels present in only one trace and differences in derived events
//! (on/off, peak formed/lost — peak-moved is left out, it follows from values
//! already compared) are reported beside it, and so are the events of live
//! runs (`dfc run --live --watch`: parameter sets and architecture swaps, source
//! `live`), which say where an architecture changed under a run — compared
//! apart from the world's, so one swap does not shift every world event after it.

use super::events::{EventOptions, extract};
use super::{ChannelData, Event, LIVE_SOURCE, Selector, Trace};

/// Time within which two samples or events count as simultaneous, s.
const SAME_TIME: f64 = 1e-6;

/// Tolerances and selection.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffOptions {
    /// Absolute tolerance.
    pub atol: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Channels compared (all when empty).
    pub channels: Selector,
    /// Thresholds for derived events.
    pub events: EventOptions,
}

impl Default for DiffOptions {
    fn default() -> Self {
        Self {
            atol: 1e-9,
            rtol: 1e-9,
            channels: Selector::default(),
            events: EventOptions::default(),
        }
    }
}

/// One point where the traces disagree.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Time, s.
    pub t: f64,
    /// Sample index within a field (0 for a scalar).
    pub index: usize,
    /// Value in A.
    pub a: f64,
    /// Value in B.
    pub b: f64,
}

impl Divergence {
    /// `|a − b|` (infinite when exactly one is NaN).
    pub fn deviation(&self) -> f64 {
        if self.a.is_nan() != self.b.is_nan() {
            f64::INFINITY
        } else if self.a.is_nan() {
            0.0
        } else {
            (self.a - self.b).abs()
        }
    }
}

/// The comparison of one shared channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelDiff {
    /// Channel name.
    pub name: String,
    /// Values per sample (1 for a scalar).
    pub width: usize,
    /// Samples compared.
    pub compared: usize,
    /// Samples with no partner at the same time in the other trace.
    pub unmatched: usize,
    /// First point out of tolerance.
    pub first: Option<Divergence>,
    /// Point of the largest deviation (out of tolerance or not).
    pub largest: Option<Divergence>,
    /// Why the channel could not be compared (kind or length differ).
    pub incompatible: Option<String>,
}

impl ChannelDiff {
    /// Whether the channel diverges (or cannot be compared).
    pub fn diverges(&self) -> bool {
        self.first.is_some() || self.incompatible.is_some()
    }
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DiffReport {
    /// Selected channels only in A.
    pub only_a: Vec<String>,
    /// Selected channels only in B.
    pub only_b: Vec<String>,
    /// Every shared, selected channel.
    pub channels: Vec<ChannelDiff>,
    /// Differences in the world's events, one sentence each.
    pub world_events: Vec<String>,
    /// Differences in derived events, one sentence each.
    pub events: Vec<String>,
    /// Events of live runs (parameter sets, architecture swaps) in one trace and
    /// not the other, one sentence each.
    pub live_events: Vec<String>,
    /// One trace's shared channels end before the other's (a run stopped early,
    /// a file cut short): the sentence saying where.
    pub ends_early: Option<String>,
}

impl DiffReport {
    /// Whether the traces agree (see the module doc).
    pub fn agrees(&self) -> bool {
        self.channels.iter().all(|c| !c.diverges())
            && self.world_events.is_empty()
            && self.ends_early.is_none()
    }

    /// The report as text, one finding a line; `a`, `b` name the traces.
    pub fn render(&self, a: &str, b: &str) -> String {
        let mut s = String::new();
        if let Some(e) = &self.ends_early {
            s.push_str(&e.replace("{A}", a).replace("{B}", b));
            s.push('\n');
        }
        for c in self.channels.iter().filter(|c| c.diverges()) {
            if let Some(why) = &c.incompatible {
                s.push_str(&format!("{}: cannot compare: {why}\n", c.name));
                continue;
            }
            let f = c.first.as_ref().expect("diverges");
            let at = |d: &Divergence| {
                if c.width > 1 {
                    format!("t = {:.3} s [{}]", d.t, d.index)
                } else {
                    format!("t = {:.3} s", d.t)
                }
            };
            s.push_str(&format!(
                "{}: first diverges at {}: {} in {a}, {} in {b}",
                c.name,
                at(f),
                f.a,
                f.b
            ));
            if let Some(l) = &c.largest {
                s.push_str(&format!(
                    "; largest deviation {:.3e} at {} ({} vs {})",
                    l.deviation(),
                    at(l),
                    l.a,
                    l.b
                ));
            }
            s.push('\n');
        }
        for c in self.channels.iter().filter(|c| c.unmatched > 0) {
            s.push_str(&format!(
                "{}: {} samples have no partner at the same time\n",
                c.name, c.unmatched
            ));
        }
        for n in &self.only_a {
            s.push_str(&format!("{n}: only in {a}\n"));
        }
        for n in &self.only_b {
            s.push_str(&format!("{n}: only in {b}\n"));
        }
        for e in self
            .world_events
            .iter()
            .chain(&self.events)
            .chain(&self.live_events)
        {
            s.push_str(&e.replace("{A}", a).replace("{B}", b));
            s.push('\n');
        }
        if self.agrees() {
            s.push_str(&format!(
                "{} shared channels agree within tolerance\n",
                self.channels.len()
            ));
        }
        s
    }
}

fn agree(a: f64, b: f64, o: &DiffOptions) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    (a - b).abs() <= o.atol + o.rtol * a.abs().max(b.abs())
}

fn compare_channel(a: &ChannelData, b: &ChannelData, o: &DiffOptions) -> ChannelDiff {
    let mut d = ChannelDiff {
        name: a.spec.name.clone(),
        width: a.spec.kind.len(),
        compared: 0,
        unmatched: 0,
        first: None,
        largest: None,
        incompatible: None,
    };
    if a.spec.kind != b.spec.kind {
        d.incompatible = Some(format!("{:?} vs {:?}", a.spec.kind, b.spec.kind));
        return d;
    }
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (ta, tb) = (a.times[i], b.times[j]);
        if (ta - tb).abs() > SAME_TIME {
            d.unmatched += 1;
            if ta < tb {
                i += 1;
            } else {
                j += 1;
            }
            continue;
        }
        for (k, (&x, &y)) in a.sample(i).iter().zip(b.sample(j)).enumerate() {
            let div = Divergence {
                t: ta,
                index: k,
                a: x,
                b: y,
            };
            if d.largest
                .as_ref()
                .is_none_or(|l| div.deviation() > l.deviation())
            {
                d.largest = Some(div.clone());
            }
            if d.first.is_none() && !agree(x, y, o) {
                d.first = Some(div);
            }
        }
        d.compared += 1;
        i += 1;
        j += 1;
    }
    d.unmatched += (a.len() - i) + (b.len() - j);
    d
}

fn verb(name: &str) -> &str {
    match name {
        "on" => "turns on",
        "off" => "turns off",
        "peak" => "forms a peak",
        "peak-lost" => "loses its peak",
        other => other,
    }
}

fn at_time(e: &Event, unit: &str) -> String {
    match e.at {
        Some(x) => format!("{:.3} s (at {x:.3}{unit})", e.t),
        None => format!("{:.3} s", e.t),
    }
}

/// Derived events (node on/off, field peaks) of two runs: pair the k-th
/// `(source, name)` occurrences of both lists; report shifts and
/// missing partners.
pub fn compare_derived(a: &[Event], b: &[Event], out: &mut Vec<String>) {
    compare_derived_in(a, b, &|_| String::new(), out);
}

/// [`compare_derived`], a field event's position followed by `unit(source)`
/// (` m`, or nothing).
fn compare_derived_in(
    a: &[Event],
    b: &[Event],
    unit: &dyn Fn(&str) -> String,
    out: &mut Vec<String>,
) {
    let mut keys: Vec<(&str, &str)> = a
        .iter()
        .chain(b)
        .map(|e| (e.source.as_str(), e.name.as_str()))
        .collect();
    keys.sort();
    keys.dedup();
    let mut found: Vec<(f64, String)> = Vec::new();
    for (src, name) in keys {
        let pick = |v: &'_ [Event]| -> Vec<Event> {
            v.iter()
                .filter(|e| e.source == src && e.name == name)
                .cloned()
                .collect()
        };
        let (ea, eb) = (pick(a), pick(b));
        let u = unit(src);
        let at_time = |e: &Event| at_time(e, &u);
        for k in 0..ea.len().max(eb.len()) {
            let line = match (ea.get(k), eb.get(k)) {
                (Some(x), Some(y)) if (x.t - y.t).abs() <= SAME_TIME => continue,
                (Some(x), Some(y)) => format!(
                    "{src} {} at {} in {{A}}, {} in {{B}}",
                    verb(name),
                    at_time(x),
                    at_time(y)
                ),
                (Some(x), None) => {
                    format!(
                        "{src} {} at {} in {{A}}, not in {{B}}",
                        verb(name),
                        at_time(x)
                    )
                }
                (None, Some(y)) => {
                    format!(
                        "{src} {} at {} in {{B}}, not in {{A}}",
                        verb(name),
                        at_time(y)
                    )
                }
                (None, None) => continue,
            };
            let t = ea.get(k).or(eb.get(k)).map_or(0.0, |e| e.t);
            found.push((t, line));
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    out.extend(found.into_iter().map(|(_, l)| l));
}

/// World events compared in order: a different name is "caught in A, missed in B".
pub fn compare_world(a: &[Event], b: &[Event], out: &mut Vec<String>) {
    for k in 0..a.len().max(b.len()) {
        match (a.get(k), b.get(k)) {
            (Some(x), Some(y)) if x.name != y.name => out.push(format!(
                "{} in {{A}} (t = {:.3} s), {} in {{B}} (t = {:.3} s)",
                x.name, x.t, y.name, y.t
            )),
            (Some(x), Some(y)) if (x.t - y.t).abs() > SAME_TIME => out.push(format!(
                "{} at {:.3} s in {{A}}, {:.3} s in {{B}}",
                x.name, x.t, y.t
            )),
            (Some(x), None) => {
                out.push(format!("{} at {:.3} s in {{A}}, not in {{B}}", x.name, x.t))
            }
            (None, Some(y)) => {
                out.push(format!("{} at {:.3} s in {{B}}, not in {{A}}", y.name, y.t))
            }
            _ => {}
        }
    }
}

/// Live events of one trace without an equal one (name, detail, time) in the
/// other.
fn compare_live(a: &[Event], b: &[Event], out: &mut Vec<String>) {
    let same = |x: &Event, y: &Event| {
        x.name == y.name && x.detail == y.detail && (x.t - y.t).abs() <= SAME_TIME
    };
    let mut found = Vec::new();
    for (mine, theirs, me, them) in [(a, b, "{A}", "{B}"), (b, a, "{B}", "{A}")] {
        for e in mine.iter().filter(|e| !theirs.iter().any(|o| same(e, o))) {
            found.push((
                e.t,
                format!(
                    "{} at {:.3} s in {me} ({}), not in {them}",
                    e.name, e.t, e.detail
                ),
            ));
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    out.extend(found.into_iter().map(|(_, l)| l));
}

/// Compare trace `a` against trace `b`.
pub fn diff(a: &Trace, b: &Trace, o: &DiffOptions) -> DiffReport {
    let mut r = DiffReport::default();
    let sel = |c: &&ChannelData| o.channels.matches(&c.spec.name);
    for ca in a.channels.iter().filter(sel) {
        match b.channel(&ca.spec.name) {
            Some(cb) => r.channels.push(compare_channel(ca, cb, o)),
            None => r.only_a.push(ca.spec.name.clone()),
        }
    }
    for cb in b.channels.iter().filter(sel) {
        if a.channel(&cb.spec.name).is_none() {
            r.only_b.push(cb.spec.name.clone());
        }
    }
    let live = |t: &Trace| -> (Vec<Event>, Vec<Event>) {
        t.events
            .iter()
            .cloned()
            .partition(|e| e.source == LIVE_SOURCE)
    };
    let ((la, wa), (lb, wb)) = (live(a), live(b));
    compare_world(&wa, &wb, &mut r.world_events);
    compare_live(&la, &lb, &mut r.live_events);
    // Derived events of the shared, selected channels only.
    let shared = |t: &Trace| {
        let chans = t
            .channels
            .iter()
            .filter(|c| r.channels.iter().any(|d| d.name == c.spec.name))
            .cloned()
            .collect();
        let only = Trace::new(t.metadata.clone(), chans, Vec::new());
        extract(&only, &o.events)
            .into_iter()
            .filter(|e| e.name != "peak-moved")
            .collect::<Vec<_>>()
    };
    let (ea, eb) = (shared(a), shared(b));
    let unit = |src: &str| {
        super::events::position_unit(a, src)
            .map(super::Axis::suffix)
            .unwrap_or_default()
    };
    compare_derived_in(&ea, &eb, &unit, &mut r.events);
    r.ends_early = compare_ends(a, b, &r.channels).or_else(|| cut_short(a, b));
    r
}

/// A trace that was cut short cannot agree with one that was not, even where
/// nothing of it could be read to compare.
fn cut_short(a: &Trace, b: &Trace) -> Option<String> {
    let last = |t: &Trace| {
        t.channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let say = |short: &str, t: &Trace, long: &str, o: &Trace| {
        let info = t.truncated()?;
        let end = if info.last_time.is_finite() {
            format!("read up to t = {:.3} s", info.last_time)
        } else {
            "nothing could be read".to_string()
        };
        let other = last(o);
        Some(if other.is_finite() {
            format!("{short} was cut short ({end}); {long} goes on to t = {other:.3} s")
        } else {
            format!("{short} was cut short ({end})")
        })
    };
    match (a.truncated().is_some(), b.truncated().is_some()) {
        (false, true) => say("{B}", b, "{A}", a),
        (true, false) => say("{A}", a, "{B}", b),
        _ => None,
    }
}

/// The time of the last sample of the shared channels in each trace: a sentence
/// when one ends before the other.
fn compare_ends(a: &Trace, b: &Trace, shared: &[ChannelDiff]) -> Option<String> {
    let end = |t: &Trace| {
        shared
            .iter()
            .filter_map(|d| t.channel(&d.name)?.times.last().copied())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (ta, tb) = (end(a), end(b));
    if (ta - tb).abs() <= SAME_TIME || !(ta.is_finite() || tb.is_finite()) {
        return None;
    }
    let say = |short: &str, t: f64, long: &str, u: f64| {
        if t.is_finite() {
            format!("{short} ends at t = {t:.3} s; {long} goes on to t = {u:.3} s")
        } else {
            format!("{short} has no samples; {long} goes on to t = {u:.3} s")
        }
    };
    Some(if ta < tb {
        say("{A}", ta, "{B}", tb)
    } else {
        say("{B}", tb, "{A}", ta)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{ChannelSpec, Group};

    fn trace(shift: f64, wiggle: Option<(usize, f64)>, world: &[(&str, f64)]) -> Trace {
        let mut n = ChannelData::new(ChannelSpec::scalar("mtc.int", "1", Group::NODE));
        let mut f = ChannelData::new(ChannelSpec::vector("perc.field", 3, 0.0, 1.0));
        for k in 0..100 {
            let t = k as f64 * 0.02;
            n.push(t, &[-1.0 + 2.0 * (t - shift)]);
            let mut row = [0.1 * t, 0.2 * t, 0.3 * t];
            if let Some((at, by)) = wiggle
                && k >= at
            {
                row[1] += by;
            }
            f.push(t, &row);
        }
        let events = world
            .iter()
            .map(|&(name, t)| Event {
                t,
                source: "world".into(),
                name: name.into(),
                at: None,
                detail: String::new(),
                world: None,
            })
            .collect();
        Trace::new(Default::default(), vec![n, f], events)
    }

    #[test]
    fn identical_traces_agree() {
        let a = trace(0.0, None, &[("caught", 1.0)]);
        let r = diff(&a, &a.clone(), &DiffOptions::default());
        assert!(r.agrees(), "{}", r.render("A", "B"));
        assert_eq!(r.channels.len(), 2);
        assert!(r.events.is_empty());
        assert!(r.render("A", "B").contains("2 shared channels agree"));
    }

    #[test]
    fn reports_first_divergence_largest_deviation_and_event_shifts() {
        let a = trace(0.0, None, &[("caught", 1.0)]);
        let b = trace(0.02, Some((50, 0.05)), &[("missed", 1.2)]);
        let r = diff(&a, &b, &DiffOptions::default());
        assert!(!r.agrees());
        let f = r.channels.iter().find(|c| c.name == "perc.field").unwrap();
        let first = f.first.as_ref().unwrap();
        assert!((first.t - 1.0).abs() < 1e-12);
        assert_eq!(first.index, 1);
        assert!((first.b - first.a - 0.05).abs() < 1e-12);
        let n = r.channels.iter().find(|c| c.name == "mtc.int").unwrap();
        assert!((n.first.as_ref().unwrap().t - 0.0).abs() < 1e-12);
        assert!((n.largest.as_ref().unwrap().deviation() - 0.04).abs() < 1e-9);
        let text = r.render("A", "B");
        assert!(
            text.contains("caught in A (t = 1.000 s), missed in B (t = 1.200 s)"),
            "{text}"
        );
        // u = −1 + 2(t − shift) crosses +0.5 at t = 0.75 (A) and 0.77 (B).
        assert!(
            text.contains("mtc.int turns on at 0.760 s in A, 0.780 s in B"),
            "{text}"
        );
        assert!(
            text.contains("perc.field: first diverges at t = 1.000 s [1]"),
            "{text}"
        );
        // Loose tolerances make the values agree; the world events still differ.
        let loose = DiffOptions {
            atol: 0.1,
            ..DiffOptions::default()
        };
        let r = diff(&a, &b, &loose);
        assert!(r.channels.iter().all(|c| !c.diverges()));
        assert!(!r.agrees());
        let same_world = trace(0.02, Some((50, 0.05)), &[("caught", 1.0)]);
        assert!(diff(&a, &same_world, &loose).agrees());
    }

    #[test]
    fn channels_in_one_trace_only_and_selection() {
        let a = trace(0.0, None, &[]);
        let mut b = a.clone();
        b.channels.remove(0);
        let mut extra = ChannelData::new(ChannelSpec::scalar(
            "ball.x",
            "m",
            Group::Element(crate::plan::ElementKind::Sensor),
        ));
        extra.push(0.0, &[1.0]);
        b.channels.push(extra);
        let r = diff(&a, &b, &DiffOptions::default());
        assert_eq!(r.only_a, ["mtc.int"]);
        assert_eq!(r.only_b, ["ball.x"]);
        let text = r.render("a.mcap", "b.mcap");
        assert!(text.contains("mtc.int: only in a.mcap"), "{text}");
        assert!(text.contains("ball.x: only in b.mcap"), "{text}");
        // Derived events are compared on shared channels only.
        assert!(!text.contains("mtc.int turns on"), "{text}");
        let sel = DiffOptions {
            channels: Selector::new(&["perc.*"]),
            ..DiffOptions::default()
        };
        let r = diff(&a, &b, &sel);
        assert!(r.only_a.is_empty() && r.only_b.is_empty());
        assert_eq!(r.channels.len(), 1);
    }

    #[test]
    fn nan_handling_and_unmatched_times() {
        let a = trace(0.0, None, &[]);
        let mut b = a.clone();
        b.channels[0].values[10] = f64::NAN;
        b.channels[1].times.truncate(90);
        b.channels[1].values.truncate(270);
        let r = diff(&a, &b, &DiffOptions::default());
        let n = &r.channels[0];
        assert!((n.first.as_ref().unwrap().t - 0.2).abs() < 1e-12);
        assert!(n.largest.as_ref().unwrap().deviation().is_infinite());
        assert_eq!(r.channels[1].unmatched, 10);
        assert!(!r.channels[1].diverges());
    }

    #[test]
    fn a_trace_cut_short_with_nothing_readable_does_not_agree() {
        let a = trace(0.0, None, &[]);
        let mut b = Trace::new(a.metadata.clone(), Vec::new(), Vec::new());
        b.truncated = Some(crate::trace::TruncationInfo {
            messages: 0,
            last_time: f64::NAN,
            file_bytes: 300,
            reason: "cut".into(),
        });
        let r = diff(&a, &b, &DiffOptions::default());
        assert!(!r.agrees());
        assert_eq!(
            r.render("a.mcap", "cut.mcap").lines().next(),
            Some("cut.mcap was cut short (nothing could be read); a.mcap goes on to t = 1.980 s")
        );
    }

    #[test]
    fn a_trace_that_ends_early_does_not_agree() {
        let a = trace(0.0, None, &[]);
        let mut b = a.clone();
        for c in &mut b.channels {
            let w = c.spec.kind.len();
            c.times.truncate(33);
            c.values.truncate(33 * w);
        }
        let r = diff(&a, &b, &DiffOptions::default());
        assert!(r.channels.iter().all(|c| !c.diverges()));
        assert!(
            !r.agrees(),
            "the values agree where both have them, but B stops"
        );
        let text = r.render("a.mcap", "cut.mcap");
        assert!(
            text.starts_with("cut.mcap ends at t = 0.640 s; a.mcap goes on to t = 1.980 s\n"),
            "{text}"
        );
        let r = diff(&b, &a, &DiffOptions::default());
        assert_eq!(
            r.render("cut.mcap", "a.mcap").lines().next(),
            Some("cut.mcap ends at t = 0.640 s; a.mcap goes on to t = 1.980 s")
        );
    }
}
