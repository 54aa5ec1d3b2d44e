//! Golden-trace references (a test helper, not part of the library): a small,
//! deterministic reference of a run —
//! selected channels kept every k-th sample, plus the full event list — stored as
//! JSON under `tests/golden/`, compared against a fresh run with tolerances.
//!
//! ```text
//! cargo test                 # compare; a mismatch fails with a readable report
//! DFC_BLESS=1 cargo test     # rewrite the references from the current code
//! ```
//!
//! A comparison fails when a kept sample is out of tolerance
//! (`|a − b| ≤ atol + rtol · max(|a|, |b|)`), a channel is missing on either side,
//! a sample time has no partner, or the events differ (derived events — on/off,
//! peaks, including peak-moved — and the world's, times within 1 µs). Events are
//! taken from the full-resolution trace, so downsampling never hides a shift.
//!
//! File format (version 1): a JSON object `{"dfc_golden": 1, "every": k,
//! "channels": [...], "events": [...]}`; each channel holds `name`, `group`,
//! `unit`, `len`, `min`, `max` (metric range, vectors only), `t` (one line) and
//! `values` (one line per sample); each event is one line in the format of
//! `dfc events --json` without a world event's typed `data`. Line-per-sample keeps `git diff` of a re-blessed file
//! readable.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dfc::trace::diff::{DiffOptions, compare_derived, compare_world, diff};
use dfc::trace::events::{EventOptions, extract, json_line};
use dfc::trace::{ChannelData, ChannelKind, ChannelSpec, Event, Group, Metadata, Selector, Trace};

/// The environment variable that turns comparisons into rewrites.
pub const BLESS_VAR: &str = "DFC_BLESS";

/// What a golden reference keeps and how strictly it compares.
#[derive(Debug, Clone, PartialEq)]
pub struct GoldenOptions {
    /// Keep every k-th sample (the first always).
    pub every: usize,
    /// Channels kept (all when empty).
    pub channels: Selector,
    /// Absolute tolerance.
    pub atol: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Thresholds of derived events.
    pub events: EventOptions,
}

impl Default for GoldenOptions {
    fn default() -> Self {
        Self {
            every: 10,
            channels: Selector::default(),
            atol: 1e-9,
            rtol: 1e-9,
            events: EventOptions::default(),
        }
    }
}

/// A downsampled reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Golden {
    /// Downsampling factor used.
    pub every: usize,
    /// Kept channels, downsampled.
    pub channels: Vec<ChannelData>,
    /// All events of the full trace (derived and world), in time order.
    pub events: Vec<Event>,
}

/// Golden-file failures.
#[derive(Debug, thiserror::Error)]
pub enum GoldenError {
    /// No reference yet.
    #[error("{path}: no golden reference; create it with {BLESS_VAR}=1 cargo test")]
    Missing {
        /// Reference file.
        path: String,
    },
    /// Reading or writing failed.
    #[error("{path}: {message}")]
    Io {
        /// Reference file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The fresh trace differs from the reference.
    #[error(
        "{path}: the run differs from its golden reference ({} findings):\n{report}\
         (if the change is intended: {BLESS_VAR}=1 cargo test)",
        report.lines().count()
    )]
    Mismatch {
        /// Reference file.
        path: String,
        /// One finding per line.
        report: String,
    },
}

/// What [`check`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The trace matches the reference.
    Matches,
    /// The reference was (re)written.
    Blessed,
}

impl Golden {
    /// Downsample a trace.
    pub fn from_trace(trace: &Trace, o: &GoldenOptions) -> Golden {
        let every = o.every.max(1);
        let channels = trace
            .channels
            .iter()
            .filter(|c| o.channels.matches(&c.spec.name))
            .map(|c| {
                let mut d = ChannelData::new(c.spec.clone());
                for i in (0..c.len()).step_by(every) {
                    d.push(c.times[i], c.sample(i));
                }
                d
            })
            .collect();
        let selected = Trace::new(
            Metadata::default(),
            trace
                .channels
                .iter()
                .filter(|c| o.channels.matches(&c.spec.name))
                .cloned()
                .collect(),
            // World events without their typed form: the detail says the same
            // in words, and the references predate it.
            trace
                .events
                .iter()
                .map(|e| Event {
                    world: None,
                    ..e.clone()
                })
                .collect(),
        );
        Golden {
            every,
            channels,
            events: extract(&selected, &o.events),
        }
    }

    /// The reference as JSON text (format in the module doc).
    pub fn to_json(&self) -> String {
        let num = |x: f64| serde_json::to_string(&x).unwrap_or_else(|_| "null".into());
        let arr = |v: &[f64]| {
            let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
            format!("[{}]", parts.join(", "))
        };
        let mut s = format!(
            "{{\"dfc_golden\": 1, \"every\": {},\n\"channels\": [\n",
            self.every
        );
        for (k, c) in self.channels.iter().enumerate() {
            let st = |x: &str| serde_json::to_string(x).unwrap_or_default();
            let _ = write!(
                s,
                "{{\"name\": {}, \"group\": {}, \"unit\": {}",
                st(&c.spec.name),
                st(c.spec.group.name()),
                st(&c.spec.unit)
            );
            if let ChannelKind::Vector { len, min, max } = c.spec.kind {
                let _ = write!(
                    s,
                    ", \"len\": {len}, \"min\": {}, \"max\": {}",
                    num(min),
                    num(max)
                );
            }
            let _ = write!(s, ",\n \"t\": {},\n \"values\": [\n", arr(&c.times));
            for i in 0..c.len() {
                let sep = if i + 1 < c.len() { "," } else { "" };
                let _ = writeln!(s, "  {}{sep}", arr(c.sample(i)));
            }
            let sep = if k + 1 < self.channels.len() { "," } else { "" };
            let _ = writeln!(s, " ]}}{sep}");
        }
        s.push_str("],\n\"events\": [\n");
        for (k, e) in self.events.iter().enumerate() {
            let sep = if k + 1 < self.events.len() { "," } else { "" };
            let _ = writeln!(s, "{}{sep}", json_line(e));
        }
        s.push_str("]}\n");
        s
    }

    /// Parse [`Golden::to_json`]'s format.
    pub fn from_json(text: &str) -> Result<Golden, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if v["dfc_golden"] != 1 {
            return Err("not a dfc golden file (version 1)".into());
        }
        let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
        let s = |x: &serde_json::Value| x.as_str().unwrap_or_default().to_string();
        let every = v["every"].as_u64().ok_or("missing \"every\"")? as usize;
        let mut channels = Vec::new();
        for c in v["channels"].as_array().ok_or("missing \"channels\"")? {
            let group = Group::from_name(&s(&c["group"]))
                .ok_or_else(|| format!("{}: unknown group", s(&c["name"])))?;
            let kind = match c["len"].as_u64() {
                Some(len) => ChannelKind::Vector {
                    len: len as usize,
                    min: f(&c["min"]),
                    max: f(&c["max"]),
                },
                None => ChannelKind::Scalar,
            };
            let spec = ChannelSpec {
                name: s(&c["name"]),
                kind,
                unit: s(&c["unit"]),
                group,
                axis: None,
                grid: Vec::new(),
            };
            let times = c["t"].as_array().ok_or("missing \"t\"")?;
            let rows = c["values"].as_array().ok_or("missing \"values\"")?;
            if times.len() != rows.len() {
                return Err(format!(
                    "{}: {} times, {} rows",
                    spec.name,
                    times.len(),
                    rows.len()
                ));
            }
            let mut d = ChannelData::new(spec);
            for (t, row) in times.iter().zip(rows) {
                let row: Vec<f64> = row
                    .as_array()
                    .ok_or("row not an array")?
                    .iter()
                    .map(f)
                    .collect();
                if row.len() != d.spec.kind.len() {
                    return Err(format!("{}: row of {} values", d.spec.name, row.len()));
                }
                d.push(f(t), &row);
            }
            channels.push(d);
        }
        let mut events = Vec::new();
        for e in v["events"].as_array().ok_or("missing \"events\"")? {
            events.push(Event {
                t: f(&e["t"]),
                source: s(&e["source"]),
                name: s(&e["event"]),
                at: e["at"].as_f64(),
                detail: s(&e["detail"]),
                world: None,
            });
        }
        Ok(Golden {
            every,
            channels,
            events,
        })
    }

    /// Findings of comparing a fresh reference (made with the same options)
    /// against this one; empty when they match.
    pub fn compare(&self, fresh: &Golden, o: &GoldenOptions) -> Vec<String> {
        let as_trace = |g: &Golden| Trace::new(Metadata::default(), g.channels.clone(), Vec::new());
        let d = diff(
            &as_trace(self),
            &as_trace(fresh),
            &DiffOptions {
                atol: o.atol,
                rtol: o.rtol,
                ..DiffOptions::default()
            },
        );
        let mut out = Vec::new();
        if self.every != fresh.every {
            out.push(format!(
                "downsampling differs: golden keeps every {}, the test every {}",
                self.every, fresh.every
            ));
        }
        // The channel part of the diff report (its derived events come from
        // downsampled data; events are compared below at full resolution).
        let chan_only = dfc::trace::diff::DiffReport {
            events: Vec::new(),
            world_events: Vec::new(),
            ..d
        };
        if !chan_only.agrees()
            || !chan_only.only_a.is_empty()
            || !chan_only.only_b.is_empty()
            || chan_only.channels.iter().any(|c| c.unmatched > 0)
        {
            for l in chan_only.render("golden", "this run").lines() {
                out.push(l.to_string());
            }
        }
        let (wa, da): (Vec<Event>, Vec<Event>) = self
            .events
            .iter()
            .cloned()
            .partition(|e| e.source == "world");
        let (wb, db): (Vec<Event>, Vec<Event>) = fresh
            .events
            .iter()
            .cloned()
            .partition(|e| e.source == "world");
        let mut ev = Vec::new();
        compare_world(&wa, &wb, &mut ev);
        compare_derived(&da, &db, &mut ev);
        out.extend(
            ev.into_iter()
                .map(|l| l.replace("{A}", "golden").replace("{B}", "this run")),
        );
        out
    }
}

/// Compare `trace` with the reference at `path`, or rewrite the reference when
/// `DFC_BLESS=1` is set.
pub fn check(path: &Path, trace: &Trace, o: &GoldenOptions) -> Result<Outcome, GoldenError> {
    let bless = std::env::var(BLESS_VAR).is_ok_and(|v| v == "1");
    check_with(path, trace, o, bless)
}

/// [`check`] with the bless decision made by the caller.
pub fn check_with(
    path: &Path,
    trace: &Trace,
    o: &GoldenOptions,
    bless: bool,
) -> Result<Outcome, GoldenError> {
    let p = path.display().to_string();
    let fresh = Golden::from_trace(trace, o);
    if bless {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| GoldenError::Io {
                path: p.clone(),
                message: e.to_string(),
            })?;
        }
        std::fs::write(path, fresh.to_json()).map_err(|e| GoldenError::Io {
            path: p,
            message: e.to_string(),
        })?;
        return Ok(Outcome::Blessed);
    }
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(GoldenError::Missing { path: p });
        }
        Err(e) => {
            return Err(GoldenError::Io {
                path: p,
                message: e.to_string(),
            });
        }
    };
    let golden = Golden::from_json(&text).map_err(|m| GoldenError::Io {
        path: p.clone(),
        message: m,
    })?;
    let findings = golden.compare(&fresh, o);
    if findings.is_empty() {
        Ok(Outcome::Matches)
    } else {
        let mut report = String::new();
        for f in findings {
            report.push_str("  ");
            report.push_str(&f);
            report.push('\n');
        }
        Err(GoldenError::Mismatch { path: p, report })
    }
}

/// Test helper: `tests/golden/NAME.json` under the crate root.
pub fn golden_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("golden")
        .join(format!("{name}.json"))
}

/// Test helper: [`check`] against [`golden_path`]`(name)`, panicking with the
/// readable report on a mismatch (what a `#[test]` wants).
pub fn assert_golden(name: &str, trace: &Trace, o: &GoldenOptions) {
    if let Err(e) = check(&golden_path(name), trace, o) {
        panic!("{e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(weight: f64, bump: Option<(usize, f64)>) -> Trace {
        // A scripted "run": a node driven by weight·t crosses 0; a field peak
        // rises at 1 s; the world says "caught" at 1.5 s.
        let mut n = ChannelData::new(ChannelSpec::scalar("mtc.int", "1", Group::NODE));
        let mut f = ChannelData::new(ChannelSpec::vector("perc.field", 11, 0.0, 1.0));
        let mut x = ChannelData::new(ChannelSpec::scalar(
            "ball.x",
            "m",
            Group::Element(dfc::plan::ElementKind::Sensor),
        ));
        for k in 0..200 {
            let t = k as f64 * 0.01;
            let mut u = -1.0 + weight * t;
            if let Some((at, by)) = bump
                && k == at
            {
                u += by;
            }
            n.push(t, &[u]);
            let amp = if t >= 1.0 { 3.0 } else { 0.0 };
            let row: Vec<f64> = (0..11)
                .map(|i| -2.0 + amp * (-((i as f64 - 3.0).powi(2)) / 2.0).exp())
                .collect();
            f.push(t, &row);
            x.push(t, &[0.1 * t]);
        }
        let ev = Event {
            t: 1.5,
            source: "world".into(),
            name: "caught".into(),
            at: None,
            detail: String::new(),
            world: None,
        };
        Trace::new(Metadata::default(), vec![n, f, x], vec![ev])
    }

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("dfc-golden-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn bless_then_match_and_the_file_is_small() {
        let p = dir().join("ok.json");
        let o = GoldenOptions::default();
        assert!(matches!(
            check_with(&p, &run(2.0, None), &o, false),
            Err(GoldenError::Missing { .. })
        ));
        assert_eq!(
            check_with(&p, &run(2.0, None), &o, true).unwrap(),
            Outcome::Blessed
        );
        assert_eq!(
            check_with(&p, &run(2.0, None), &o, false).unwrap(),
            Outcome::Matches
        );
        let text = std::fs::read_to_string(&p).unwrap();
        let g = Golden::from_json(&text).unwrap();
        assert_eq!(g, Golden::from_trace(&run(2.0, None), &o));
        assert_eq!(g.channels[0].len(), 20, "every 10th of 200 samples");
        assert!(text.len() < 8000, "{} bytes", text.len());
        // Events came from the full trace.
        let names: Vec<&str> = g.events.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["on", "peak", "caught"]);
    }

    #[test]
    fn a_changed_weight_fails_with_a_readable_report() {
        let p = dir().join("weight.json");
        let o = GoldenOptions::default();
        check_with(&p, &run(2.0, None), &o, true).unwrap();
        let err = check_with(&p, &run(2.1, None), &o, false).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, GoldenError::Mismatch { .. }));
        assert!(
            text.contains(
                "mtc.int: first diverges at t = 0.100 s: -0.8 in golden, -0.79 in this run"
            ),
            "{text}"
        );
        // u = −1 + w t crosses +0.5 at 0.75 s (w = 2) or 0.7143 s (w = 2.1).
        assert!(
            text.contains("mtc.int turns on at 0.760 s in golden, 0.720 s in this run"),
            "{text}"
        );
        assert!(text.contains("DFC_BLESS=1 cargo test"), "{text}");
        assert!(
            !text.contains("perc.field"),
            "unchanged channels are not reported: {text}"
        );
    }

    #[test]
    fn one_changed_value_fails_even_between_kept_samples_if_it_moves_an_event() {
        let p = dir().join("one.json");
        let o = GoldenOptions::default();
        check_with(&p, &run(2.0, None), &o, true).unwrap();
        // A kept sample (k = 50) changed: a value finding.
        let e = check_with(&p, &run(2.0, Some((50, 1e-3))), &o, false).unwrap_err();
        assert!(
            e.to_string()
                .contains("mtc.int: first diverges at t = 0.500 s"),
            "{e}"
        );
        // A dropped sample (k = 73) changed enough to switch the node on early:
        // the full-resolution event list catches it.
        let e = check_with(&p, &run(2.0, Some((73, 0.2))), &o, false).unwrap_err();
        let t = e.to_string();
        assert!(
            t.contains("mtc.int turns on at 0.760 s in golden, 0.730 s in this run"),
            "{t}"
        );
        // Within tolerance passes.
        let loose = GoldenOptions {
            atol: 1e-2,
            ..o.clone()
        };
        check_with(&p, &run(2.0, None), &loose, true).unwrap();
        assert_eq!(
            check_with(&p, &run(2.0, Some((50, 1e-3))), &loose, false).unwrap(),
            Outcome::Matches
        );
    }

    #[test]
    fn missing_channels_and_world_events_are_findings() {
        let p = dir().join("missing.json");
        let o = GoldenOptions::default();
        check_with(&p, &run(2.0, None), &o, true).unwrap();
        let mut t = run(2.0, None);
        t.channels.pop();
        t.events[0].name = "missed".into();
        let e = check_with(&p, &t, &o, false).unwrap_err().to_string();
        assert!(e.contains("ball.x: only in golden"), "{e}");
        assert!(
            e.contains("caught in golden (t = 1.500 s), missed in this run"),
            "{e}"
        );
    }
}
