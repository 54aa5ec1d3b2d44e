//! Events of a trace, in the language of the thesis's result sections: nodes
//! turning on and off, peaks forming, moving and vanishing in fields, and the
//! world's own events, in time order.
//!
//! Choices (documented because the thesis does not define them):
//! - **Nodes** switch with hysteresis: a node is *on* once `u > +band` and *off*
//!   once `u < −band` (`band` = 0.5 by default), so noise around `u = 0` gives no
//!   flurry. Every node starts *off*; one whose first sample is above `+band` turns
//!   on at that sample. NaN samples are skipped.
//! - **Fields** carry one tracked peak, the global maximum: it *forms* when
//!   `max u > +band`, is *lost* when `max u < −band`. Its position is the centroid
//!   (weighted by `u`) of the contiguous supra-threshold region (`u > 0`) around the
//!   maximum — steadier under noise than the arg-max — or the arg-max's position
//!   while `max u ≤ 0`. A *peak-moved* event is emitted each time the position
//!   has moved more than `move_fraction` of the dimension's range (5 % by
//!   default) from the last reported one. Circular fields are treated as open
//!   intervals (a peak crossing the seam reads as a jump).
//! - **World events** are taken as recorded (`source` = `world`).

use super::{ChannelData, ChannelKind, Event, Group, Trace};

/// Thresholds of event extraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOptions {
    /// Hysteresis half-width around `u = 0`.
    pub band: f64,
    /// Minimal peak displacement reported, as a fraction of the dimension's range.
    pub move_fraction: f64,
}

impl Default for EventOptions {
    fn default() -> Self {
        Self {
            band: 0.5,
            move_fraction: 0.05,
        }
    }
}

fn node_events(ch: &ChannelData, band: f64, out: &mut Vec<Event>) {
    let mut on = false;
    for (i, &t) in ch.times.iter().enumerate() {
        let u = ch.sample(i)[0];
        if u.is_nan() {
            continue;
        }
        let name = if !on && u > band {
            on = true;
            "on"
        } else if on && u < -band {
            on = false;
            "off"
        } else {
            continue;
        };
        out.push(Event {
            t,
            source: ch.spec.name.clone(),
            name: name.into(),
            at: None,
            detail: String::new(),
            world: None,
        });
    }
}

/// `(max u, peak position)` of one field sample; `None` when every value is NaN.
pub fn peak(kind: &ChannelKind, u: &[f64]) -> Option<(f64, f64)> {
    let (imax, &umax) = u
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if umax <= 0.0 {
        return Some((umax, kind.position(imax)));
    }
    let mut lo = imax;
    while lo > 0 && u[lo - 1] > 0.0 {
        lo -= 1;
    }
    let mut hi = imax;
    while hi + 1 < u.len() && u[hi + 1] > 0.0 {
        hi += 1;
    }
    let (mut w, mut wx) = (0.0, 0.0);
    for (i, &v) in u.iter().enumerate().take(hi + 1).skip(lo) {
        w += v;
        wx += v * kind.position(i);
    }
    Some((umax, wx / w))
}

/// `(max u, peak position along every axis)` of one sample of a field over
/// `grid`: the `u`-weighted centroid of the supra-threshold region connected
/// (along the axes) to the maximum, or the maximum's position while `max u ≤ 0`;
/// `None` when every value is NaN.
pub fn peak_on_grid(grid: &[super::GridAxis], u: &[f64]) -> Option<(f64, Vec<f64>)> {
    let (imax, &umax) = u
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let shape: Vec<usize> = grid.iter().map(|a| a.samples).collect();
    let coords = |mut s: usize| {
        let mut c = vec![0; shape.len()];
        for a in (0..shape.len()).rev() {
            c[a] = s % shape[a];
            s /= shape[a];
        }
        c
    };
    let at =
        |c: &[usize]| -> Vec<f64> { grid.iter().zip(c).map(|(g, &i)| g.position(i)).collect() };
    if umax <= 0.0 {
        return Some((umax, at(&coords(imax))));
    }
    let mut seen = vec![false; u.len()];
    let mut stack = vec![imax];
    seen[imax] = true;
    let (mut w, mut wx) = (0.0, vec![0.0; grid.len()]);
    while let Some(s) = stack.pop() {
        let c = coords(s);
        w += u[s];
        for (x, p) in wx.iter_mut().zip(at(&c)) {
            *x += u[s] * p;
        }
        let mut stride = 1;
        for a in (0..shape.len()).rev() {
            for n in [
                c[a].checked_sub(1),
                Some(c[a] + 1).filter(|&i| i < shape[a]),
            ]
            .into_iter()
            .flatten()
            {
                let t = s - c[a] * stride + n * stride;
                if !seen[t] && u[t] > 0.0 {
                    seen[t] = true;
                    stack.push(t);
                }
            }
            stride *= shape[a];
        }
    }
    Some((umax, wx.into_iter().map(|x| x / w).collect()))
}

/// `x = 0.300 m, hue = 0.000`.
fn positions_text(grid: &[super::GridAxis], x: &[f64]) -> String {
    grid.iter()
        .zip(x)
        // `+ 0.0` makes −0 print as 0.
        .map(|(g, &v)| (g, v + 0.0))
        .map(|(g, v)| match g.unit.as_str() {
            "" | "1" => format!("{} = {v:.3}", g.name),
            u => format!("{} = {v:.3} {u}", g.name),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Field events of a channel over several axes: as [`field_events`], the
/// position on every axis in the event's detail (`at` stays empty: one number
/// cannot say it), a move reported when the peak moved more than
/// `move_fraction` of any axis's range.
fn grid_field_events(ch: &ChannelData, opts: &EventOptions, out: &mut Vec<Event>) {
    let grid = &ch.spec.grid;
    let mut reported: Option<Vec<f64>> = None;
    let ev = |t: f64, name: &str, x: &[f64]| Event {
        t,
        source: ch.spec.name.clone(),
        name: name.into(),
        at: None,
        detail: positions_text(grid, x),
        world: None,
    };
    for (i, &t) in ch.times.iter().enumerate() {
        let Some((umax, x)) = peak_on_grid(grid, ch.sample(i)) else {
            continue;
        };
        match &reported {
            None if umax > opts.band => {
                out.push(ev(t, "peak", &x));
                reported = Some(x);
            }
            Some(last) if umax < -opts.band => {
                out.push(ev(t, "peak-lost", last));
                reported = None;
            }
            Some(last)
                if umax > 0.0
                    && grid.iter().zip(last.iter().zip(&x)).any(|(g, (a, b))| {
                        (a - b).abs() > opts.move_fraction * (g.max - g.min).abs()
                    }) =>
            {
                out.push(ev(t, "peak-moved", &x));
                reported = Some(x);
            }
            _ => {}
        }
    }
}

fn field_events(ch: &ChannelData, opts: &EventOptions, out: &mut Vec<Event>) {
    if ch.spec.grid.len() > 1 {
        return grid_field_events(ch, opts, out);
    }
    let range = match ch.spec.kind {
        ChannelKind::Vector { min, max, .. } => (max - min).abs(),
        ChannelKind::Scalar => return,
    };
    let threshold = opts.move_fraction * range;
    let mut reported: Option<f64> = None;
    let ev = |t: f64, name: &str, at: f64| Event {
        t,
        source: ch.spec.name.clone(),
        name: name.into(),
        at: Some(at),
        detail: String::new(),
        world: None,
    };
    for (i, &t) in ch.times.iter().enumerate() {
        let Some((umax, x)) = peak(&ch.spec.kind, ch.sample(i)) else {
            continue;
        };
        match reported {
            None if umax > opts.band => {
                out.push(ev(t, "peak", x));
                reported = Some(x);
            }
            Some(last) if umax < -opts.band => {
                out.push(ev(t, "peak-lost", last));
                reported = None;
            }
            Some(last) if umax > 0.0 && (x - last).abs() > threshold => {
                out.push(ev(t, "peak-moved", x));
                reported = Some(x);
            }
            _ => {}
        }
    }
}

/// All events of a trace, in time order (stable: simultaneous events keep the
/// order of the channels, world events last).
pub fn extract(trace: &Trace, opts: &EventOptions) -> Vec<Event> {
    let mut out = Vec::new();
    for ch in &trace.channels {
        match ch.spec.group {
            Group::NODE => node_events(ch, opts.band, &mut out),
            Group::FIELD => field_events(ch, opts, &mut out),
            Group::Element(_) | Group::World => {}
        }
    }
    out.extend(trace.events.iter().cloned());
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// Round to a microsecond (or micro-unit) so `0.34000000000000002` prints `0.34`.
fn tidy(x: f64) -> f64 {
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 { 0.0 } else { r }
}

/// One human line: `t = 0.340 s  mtc.int  on`.
pub fn human_line(e: &Event) -> String {
    human_line_in(e, None)
}

/// The unit of the positions of `source`'s field events in `trace`, if known.
pub fn position_unit<'t>(trace: &'t Trace, source: &str) -> Option<&'t super::Axis> {
    trace
        .channels
        .iter()
        .find(|c| c.spec.name == source)
        .and_then(|c| c.spec.axis.as_ref())
}

/// One human line, a field event's position in its dimension's unit when
/// `axis` says (`t = 0.680 s  reach.int_field  peak at 0.500 m`).
pub fn human_line_in(e: &Event, axis: Option<&super::Axis>) -> String {
    let mut s = format!("t = {:.3} s  {}  {}", e.t, e.source, e.name);
    if let Some(at) = e.at {
        let unit = axis.map(super::Axis::suffix).unwrap_or_default();
        s.push_str(&format!(" at {at:.3}{unit}"));
    }
    if !e.detail.is_empty() {
        s.push_str(&format!(" ({})", e.detail));
    }
    s
}

/// One JSON line: `{"t": 0.34, "source": "mtc.int", "event": "on"}`, plus `"at"`
/// for field events, `"detail"` when there is one and `"data"`, a world event's
/// typed form, when the trace recorded it.
pub fn json_line(e: &Event) -> String {
    let num = |x: f64| serde_json::to_string(&tidy(x)).unwrap_or_else(|_| "null".into());
    let st = |s: &str| serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into());
    let mut s = format!(
        "{{\"t\": {}, \"source\": {}, \"event\": {}",
        num(e.t),
        st(&e.source),
        st(&e.name)
    );
    if let Some(at) = e.at {
        s.push_str(&format!(", \"at\": {}", num(at)));
    }
    if !e.detail.is_empty() {
        s.push_str(&format!(", \"detail\": {}", st(&e.detail)));
    }
    if let Some(k) = &e.world
        && let Ok(data) = serde_json::to_string(k)
    {
        s.push_str(&format!(", \"data\": {data}"));
    }
    s.push('}');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::ChannelSpec;

    #[test]
    fn a_peak_on_a_grid_is_the_centroid_of_its_own_region_on_every_axis() {
        let grid = vec![
            crate::trace::GridAxis {
                name: "x".into(),
                unit: "m".into(),
                min: 0.0,
                max: 1.0,
                samples: 11,
            },
            crate::trace::GridAxis {
                name: "hue".into(),
                unit: "1".into(),
                min: 0.0,
                max: 0.4,
                samples: 5,
            },
        ];
        let mut u = vec![-1.0; 55];
        // The peak: (x 0.3, hue 0.1) at 2, its neighbour (x 0.4, hue 0.1) at 1.
        u[3 * 5 + 1] = 2.0;
        u[4 * 5 + 1] = 1.0;
        // A second region, not connected to it, is left out.
        u[9 * 5 + 4] = 1.5;
        let (m, x) = peak_on_grid(&grid, &u).unwrap();
        assert_eq!(m, 2.0);
        assert!((x[0] - (2.0 * 0.3 + 0.4) / 3.0).abs() < 1e-12, "{x:?}");
        assert!((x[1] - 0.1).abs() < 1e-12, "{x:?}");
        assert_eq!(positions_text(&grid, &x), "x = 0.333 m, hue = 0.100");
        // Below threshold: the maximum's position.
        let v = vec![-1.0; 55];
        let mut v = v;
        v[7 * 5 + 2] = -0.5;
        assert_eq!(peak_on_grid(&grid, &v).unwrap().1, vec![0.7, 0.2]);
    }

    /// Deterministic pseudo-noise in [−a, a] (no RNG needed).
    fn noise(k: usize, a: f64) -> f64 {
        let x = ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        a * (2.0 * x.abs() - 1.0)
    }

    fn node_trace() -> Trace {
        // u rises from −2 to +2 over 1 s, stays, falls back at 2 s; noise ±0.3
        // around every crossing of 0.
        let mut ch = ChannelData::new(ChannelSpec::scalar("mtc.int", "1", Group::NODE));
        for k in 0..=300 {
            let t = k as f64 * 0.01;
            let base = if t < 1.0 {
                -2.0 + 4.0 * t
            } else if t < 2.0 {
                2.0
            } else {
                2.0 - 4.0 * (t - 2.0)
            };
            ch.push(t, &[base + noise(k, 0.3)]);
        }
        Trace {
            channels: vec![ch],
            ..Trace::default()
        }
    }

    #[test]
    fn hysteresis_gives_one_on_and_one_off_through_noise() {
        let tr = node_trace();
        // Without hysteresis noise crosses 0 several times.
        let raw = tr.channels[0]
            .points()
            .windows(2)
            .filter(|w| (w[0].1 > 0.0) != (w[1].1 > 0.0))
            .count();
        assert!(raw > 2, "the test signal must be noisy at 0 ({raw})");
        let ev = extract(&tr, &EventOptions::default());
        let names: Vec<&str> = ev.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["on", "off"]);
        // on when u > 0.5: base crosses 0.5 at t = 0.625 (noise ±0.3 → 0.55..0.70)
        assert!(ev[0].t > 0.5 && ev[0].t < 0.75, "{}", ev[0].t);
        // off when u < −0.5: base crosses −0.5 at t = 2.625
        assert!(ev[1].t > 2.5 && ev[1].t < 2.75, "{}", ev[1].t);
        // A band of zero gives the flurry back.
        let flurry = extract(
            &tr,
            &EventOptions {
                band: 0.0,
                ..EventOptions::default()
            },
        );
        assert!(flurry.len() > 2);
    }

    #[test]
    fn moving_gaussian_peak_forms_moves_and_vanishes() {
        // 81 samples over [0, 2] m at rest −2; a peak reaching +1 at 0.5 m appears at t = 1,
        // moves to 1.5 m between t = 2 and 3, vanishes at t = 4.
        let kind = ChannelKind::Vector {
            len: 81,
            min: 0.0,
            max: 2.0,
        };
        let mut ch = ChannelData::new(ChannelSpec::vector("perc.field", 81, 0.0, 2.0));
        let mut row = vec![0.0; 81];
        for k in 0..=500 {
            let t = k as f64 * 0.01;
            let c = 0.5 + (t - 2.0).clamp(0.0, 1.0);
            let amp = if (1.0..4.0).contains(&t) { 3.0 } else { 0.0 };
            for (i, r) in row.iter_mut().enumerate() {
                let x = kind.position(i);
                *r = -2.0
                    + amp * (-(x - c).powi(2) / (2.0 * 0.1f64.powi(2))).exp()
                    + noise(k * 81 + i, 0.1);
            }
            ch.push(t, &row);
        }
        let tr = Trace {
            channels: vec![ch],
            ..Trace::default()
        };
        let ev = extract(&tr, &EventOptions::default());
        assert_eq!(ev[0].name, "peak");
        assert!((ev[0].t - 1.0).abs() < 1e-9);
        assert!((ev[0].at.unwrap() - 0.5).abs() < 0.02, "{:?}", ev[0].at);
        let moved: Vec<&Event> = ev.iter().filter(|e| e.name == "peak-moved").collect();
        // 1 m travelled with a 0.1 m threshold: about ten reports, each within
        // the move window and monotone.
        assert!((9..=11).contains(&moved.len()), "{}", moved.len());
        for w in moved.windows(2) {
            assert!(w[1].at.unwrap() > w[0].at.unwrap());
        }
        assert!(moved.iter().all(|e| e.t > 2.0 && e.t <= 3.01));
        assert!((moved.last().unwrap().at.unwrap() - 1.5).abs() < 0.11);
        let lost = ev.last().unwrap();
        assert_eq!(lost.name, "peak-lost");
        assert!((lost.t - 4.0).abs() < 1e-9);
    }

    #[test]
    fn world_events_merge_in_time_order_and_lines_read_as_specified() {
        let mut tr = node_trace();
        tr.events.push(Event {
            t: 1.5,
            source: "world".into(),
            name: "caught".into(),
            at: None,
            detail: String::new(),
            world: None,
        });
        let ev = extract(&tr, &EventOptions::default());
        let names: Vec<&str> = ev.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["on", "caught", "off"]);
        let on = Event {
            t: 0.34 + 3e-12, // as accumulated by a stepper
            source: "mtc.int".into(),
            name: "on".into(),
            at: None,
            detail: String::new(),
            world: None,
        };
        assert_eq!(
            json_line(&on),
            r#"{"t": 0.34, "source": "mtc.int", "event": "on"}"#
        );
        assert_eq!(human_line(&on), "t = 0.340 s  mtc.int  on");
        let p = Event {
            t: 1.0,
            source: "f".into(),
            name: "peak".into(),
            at: Some(0.5),
            detail: String::new(),
            world: None,
        };
        assert_eq!(
            json_line(&p),
            r#"{"t": 1.0, "source": "f", "event": "peak", "at": 0.5}"#
        );
        let v: serde_json::Value = serde_json::from_str(&json_line(&ev[1])).unwrap();
        assert_eq!(v["source"], "world");
        assert_eq!(v["event"], "caught");
    }
}
