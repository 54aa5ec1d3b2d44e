//! `--world null`: a world with exactly the sensors the architecture declares and
//! that accepts any motor it drives, so every architecture can be run and
//! benchmarked without a robot.
//!
//! Each sensor is constant at its `SensorPlan::init`, or follows a script from an
//! optional scenario file (TOML, documented in docs/worlds.md):
//!
//! ```toml
//! duration = 3.0                     # s: the run ends here unless --duration says
//!
//! ["ball.catch_point"]               # a sensor of the architecture
//! points = [[0.0, 0.4], [1.0, 0.5], [2.0, nan]]   # [t (s), value]
//! interpolation = "linear"           # or "step" (default "linear")
//! ```
//!
//! `linear` interpolates between neighbouring points; `step` holds each point's
//! value until the next point's time. Before the first point the value is the
//! first point's, after the last the last one's. `nan` means "no reading" (to
//! exercise the stale-sensor policy); with `linear`, between a `nan` point and its
//! neighbours the value is `nan`. Times must be finite and increase strictly; a
//! scripted port the architecture does not declare is an error. A dotted header
//! (`[ball.catch_point]`, which TOML reads as a table `ball` holding a table
//! `catch_point`) names the same sensor as the quoted one.
//!
//! Order: step k reads the sensors at world time `k·dt`, then integrates to
//! `(k+1)·dt`; the trace sample stamped `(k+1)·dt` is the first that saw them.
//! Motor commands are kept and readable as [`NullWorld::last_motors`].

use std::collections::BTreeMap;

use super::{PortDecl, World, WorldError};
use crate::plan::Plan;

/// How a scripted value runs between two points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Interpolation {
    /// Straight lines between neighbouring points.
    Linear,
    /// Each point's value held until the next point's time.
    Step,
}

/// A scripted function of time.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    points: Vec<[f64; 2]>,
    interpolation: Interpolation,
}

impl Track {
    fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0][0] {
            return p[0][1];
        }
        // Last point with time ≤ t.
        let k = p.partition_point(|q| q[0] <= t) - 1;
        if k + 1 == p.len() || self.interpolation == Interpolation::Step {
            return p[k][1];
        }
        let ([t0, v0], [t1, v1]) = (p[k], p[k + 1]);
        if t == t0 {
            return v0;
        }
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

/// The keys of a sensor's table in a scenario file.
const SCRIPT_KEYS: &str = "points, interpolation";

/// The null world.
#[derive(Debug, Clone)]
pub struct NullWorld {
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    values: Vec<Result<Track, f64>>,
    last_motors: Vec<f64>,
    duration: Option<f64>,
    t: f64,
}

impl NullWorld {
    /// Sensors constant at their declared initial values.
    pub fn new(plan: &Plan) -> Self {
        Self {
            sensors: plan
                .sensors
                .iter()
                .map(|s| PortDecl::new(&s.name, &s.unit, "constant (null world)"))
                .collect(),
            motors: plan
                .motors
                .iter()
                .map(|m| PortDecl::new(&m.name, &m.unit, "accepted and ignored (null world)"))
                .collect(),
            values: plan.sensors.iter().map(|s| Err(s.init)).collect(),
            last_motors: vec![f64::NAN; plan.motors.len()],
            duration: None,
            t: 0.0,
        }
    }

    /// Sensors scripted by a scenario text (the format in the module doc); `origin`
    /// names the text in error messages. Every problem of the file is reported, each
    /// with its line.
    pub fn with_scenario(plan: &Plan, text: &str, origin: &str) -> Result<Self, WorldError> {
        let mut w = Self::new(plan);
        let fail = |problems: Vec<String>| {
            WorldError::config(format!(
                "scenario {origin} (the null world's scenario format: `duration = SECONDS` and one table per sensor with `points = [[t, value], ...]`, see docs/worlds.md):\n  {}",
                problems.join("\n  ")
            ))
        };
        let root: BTreeMap<String, toml::Spanned<toml::Value>> = toml::from_str(text)
            .map_err(|e| fail(vec![e.to_string().trim_end().replace('\n', "\n  ")]))?;
        let line = |span: std::ops::Range<usize>| {
            let at = span.start.min(text.len());
            let at = (0..=at)
                .rev()
                .find(|&i| text.is_char_boundary(i))
                .unwrap_or(0);
            1 + text[..at].matches('\n').count()
        };
        let mut problems = Vec::new();
        let mut scripts: Vec<(String, usize, toml::Table)> = Vec::new();
        for (key, value) in root {
            let l = line(value.span());
            match (key.as_str(), value.into_inner()) {
                ("duration", v) => match number(&v) {
                    Some(d) if d.is_finite() && d > 0.0 => w.duration = Some(d),
                    _ => problems.push(format!(
                        "line {l}: `duration` must be a positive number of seconds, not {v}"
                    )),
                },
                (_, toml::Value::Table(t)) => flatten(key, t, l, &mut scripts),
                (_, v) => problems.push(format!(
                    "line {l}: `{key} = {v}` is neither `duration` nor a sensor's table; write [\"{key}\"] with points = [[t, value], ...] below it"
                )),
            }
        }
        for (name, l, table) in scripts {
            let Some(i) = plan.sensors.iter().position(|p| p.name == name) else {
                problems.push(format!(
                    "line {l}: `{name}` is not a sensor of the architecture (its sensors: {})",
                    if plan.sensors.is_empty() {
                        "none".to_owned()
                    } else {
                        plan.sensors
                            .iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ));
                continue;
            };
            match track(&table) {
                Ok(t) => w.values[i] = Ok(t),
                Err(e) => problems.push(format!("line {l}: `{name}`: {e}")),
            }
        }
        if problems.is_empty() {
            Ok(w)
        } else {
            Err(fail(problems))
        }
    }

    /// The motor commands of the last `act`, in the plan's motor order.
    pub fn last_motors(&self) -> &[f64] {
        &self.last_motors
    }
}

/// A number as TOML writes it (`1` or `1.0`).
fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A sensor's table, or a table of dotted-name parts holding sensors' tables
/// (`[ball.x]` is `ball` → `x` to TOML): every table with a `points` key or no
/// sub-table is a script, named by its path.
fn flatten(name: String, t: toml::Table, line: usize, out: &mut Vec<(String, usize, toml::Table)>) {
    let nested = !t.contains_key("points")
        && !t.is_empty()
        && t.values().all(toml::Value::is_table)
        // Sensor names have a few parts; deeper nesting is reported as it stands.
        && name.matches('.').count() < 32;
    if !nested {
        out.push((name, line, t));
        return;
    }
    for (k, v) in t {
        if let toml::Value::Table(inner) = v {
            flatten(format!("{name}.{k}"), inner, line, out);
        }
    }
}

/// One sensor's script, checked.
fn track(t: &toml::Table) -> Result<Track, String> {
    if let Some(k) = t
        .keys()
        .find(|k| !SCRIPT_KEYS.split(", ").any(|s| s == k.as_str()))
    {
        return Err(format!(
            "unknown key `{k}` (the keys of a sensor's table: {SCRIPT_KEYS})"
        ));
    }
    let interpolation = match t.get("interpolation") {
        None => Interpolation::Linear,
        Some(toml::Value::String(s)) if s == "linear" => Interpolation::Linear,
        Some(toml::Value::String(s)) if s == "step" => Interpolation::Step,
        Some(v) => {
            return Err(format!(
                "interpolation must be \"linear\" or \"step\", not {v}"
            ));
        }
    };
    let example = "e.g. points = [[0.0, 0.4], [2.0, 0.5]] (time in s, value)";
    let Some(points) = t.get("points") else {
        return Err(format!("no `points`; {example}"));
    };
    let Some(list) = points.as_array() else {
        return Err(format!(
            "points must be a list of [time, value] pairs; {example}"
        ));
    };
    let mut out = Vec::with_capacity(list.len());
    for p in list {
        let pair = p
            .as_array()
            .filter(|a| a.len() == 2)
            .and_then(|a| Some([number(&a[0])?, number(&a[1])?]));
        match pair {
            Some(q) => out.push(q),
            None => {
                return Err(format!(
                    "{p} is not a [time, value] pair of numbers; {example}"
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(format!("no points; {example}"));
    }
    if out.iter().any(|p| !p[0].is_finite()) || out.windows(2).any(|q| q[1][0] <= q[0][0]) {
        return Err("point times must be finite and increase".to_owned());
    }
    Ok(Track {
        points: out,
        interpolation,
    })
}

impl World for NullWorld {
    fn name(&self) -> &str {
        "null"
    }
    fn sensors(&self) -> &[PortDecl] {
        &self.sensors
    }
    fn motors(&self) -> &[PortDecl] {
        &self.motors
    }
    fn sense(&mut self, out: &mut [f64]) {
        for (o, v) in out.iter_mut().zip(&self.values) {
            *o = match v {
                Ok(track) => track.at(self.t),
                Err(c) => *c,
            };
        }
    }
    fn act(&mut self, motors: &[f64]) {
        for (m, &v) in self.last_motors.iter_mut().zip(motors) {
            *m = v;
        }
    }
    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        self.t += dt;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn duration(&self) -> Option<f64> {
        self.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        let mut b = Plan::builder("p", 0.5);
        b.sensor("a", "m", 1.5, 2);
        b.sensor("b", "m", -2.0, 2);
        b.finish()
    }

    #[test]
    fn constant_and_scripted_ports() {
        let p = plan();
        let mut w = NullWorld::with_scenario(
            &p,
            "[b]\npoints = [[1.0, 0.0], [2.0, 4.0], [3.0, nan]]",
            "test",
        )
        .expect("scenario");
        let mut out = [0.0; 2];
        let mut seen = Vec::new();
        for _ in 0..8 {
            w.sense(&mut out);
            seen.push(out);
            w.advance(0.5).expect("advance");
        }
        assert!(seen.iter().all(|o| o[0] == 1.5));
        let b: Vec<f64> = seen.iter().map(|o| o[1]).collect();
        assert_eq!(&b[..5], &[0.0, 0.0, 0.0, 2.0, 4.0]);
        assert!(b[5].is_nan() && b[6].is_nan() && b[7].is_nan());
    }

    #[test]
    fn scenario_errors_name_the_port() {
        let p = plan();
        let e = NullWorld::with_scenario(
            &p,
            "[c]\npoints = [[0.0, 1.0]]\n[a]\npoints = [[1.0, 0.0], [0.5, 1.0]]",
            "s.toml",
        )
        .expect_err("bad scenario");
        assert!(e.message.contains("`c` is not a sensor"), "{e}");
        assert!(e.message.contains("`a`: point times"), "{e}");
        assert!(NullWorld::with_scenario(&p, "[a]\npoint = 1", "s.toml").is_err());
    }

    #[test]
    fn step_interpolation_duration_and_dotted_names() {
        let mut b = Plan::builder("p", 0.5);
        b.sensor("a", "m", 1.5, 2);
        b.sensor("ball.x", "m", -2.0, 2);
        let p = b.finish();
        let text = "duration = 2\n[a]\npoints = [[1, 0.0], [2.0, 4.0]]\ninterpolation = \"step\"\n[ball.x]\npoints = [[0.0, 1.0], [1.0, 3.0]]\n";
        let mut w = NullWorld::with_scenario(&p, text, "test").expect("scenario");
        assert_eq!(w.duration(), Some(2.0));
        let mut out = [0.0; 2];
        let mut seen = Vec::new();
        for _ in 0..6 {
            w.sense(&mut out);
            seen.push(out);
            w.advance(0.5).expect("advance");
        }
        let a: Vec<f64> = seen.iter().map(|o| o[0]).collect();
        assert_eq!(a, [0.0, 0.0, 0.0, 0.0, 4.0, 4.0], "step holds each value");
        let x: Vec<f64> = seen.iter().map(|o| o[1]).collect();
        assert_eq!(
            x,
            [1.0, 2.0, 3.0, 3.0, 3.0, 3.0],
            "the dotted header names ball.x"
        );
    }

    #[test]
    fn every_problem_is_named_with_its_line_and_the_format() {
        let p = plan();
        let text = "duration = -1\n[a]\npoints = [[0.0, 1.0], 2.0]\n[b]\npoints = [[0.0, 1.0]]\ninterpolation = \"cubic\"\n";
        let e = NullWorld::with_scenario(&p, text, "s.toml").expect_err("bad");
        let m = &e.message;
        assert!(
            m.contains("line 1: `duration` must be a positive number"),
            "{m}"
        );
        assert!(
            m.contains("line 2: `a`: 2.0 is not a [time, value] pair"),
            "{m}"
        );
        assert!(
            m.contains("line 4: `b`: interpolation must be \"linear\" or \"step\""),
            "{m}"
        );
        assert!(m.contains("docs/worlds.md"), "{m}");
        assert!(!m.contains("struct"), "no Rust type names: {m}");
        let e = NullWorld::with_scenario(&p, "[a]\npoints = 3", "s.toml").expect_err("bad");
        assert!(
            e.message
                .contains("points must be a list of [time, value] pairs"),
            "{e}"
        );
        let e = NullWorld::with_scenario(&p, "a = 3", "s.toml").expect_err("bad");
        assert!(
            e.message
                .contains("neither `duration` nor a sensor's table"),
            "{e}"
        );
    }
}
