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
//! An array sensor (`[sensor."scene"] over = ["x", "hue"]`) is zero
//! everywhere, or renders the objects its table describes, one Gaussian blob
//! each over the sensor's axes:
//!
//! ```toml
//! ["scene"]
//! blob = { x = 0.05, hue = 0.04 }    # σ per axis, the axis's unit (default 2 samples)
//! objects = [
//!     { x = 0.3, hue = 0.0, salience = 3.0, on = 0.5, off = 6.0 },
//!     { x = [[0.0, 0.7], [3.0, 0.7], [3.5, 0.4]], hue = 0.33 },   # moves
//! ]
//! ```
//!
//! The pattern at time `t` is `Σ salience · Π_a exp(−(x_a − c_a)²/2σ_a²)` over the
//! objects with `on ≤ t < off`; each coordinate (one per sensor axis, all
//! required) and the salience (default 1) is a number or a `[t, value]` list
//! interpolated linearly; `on` and `off` default to always. The default blob
//! width, 2 samples of each axis, is the narrowest that linear resampling onto
//! a field of another grid does not distort much (a blob between two samples
//! keeps `exp(−0.5²/8) ≈ 97 %` of its height), and still leaves objects a few
//! samples apart distinct (choice).
//!
//! Order: step k reads the sensors at world time `k·dt`, then integrates to
//! `(k+1)·dt`; the trace sample stamped `(k+1)·dt` is the first that saw them.
//! Motor commands are kept and readable as [`NullWorld::last_motors`].

use std::collections::BTreeMap;

use super::{ArrayPortDecl, PortDecl, World, WorldError};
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

/// The keys of an array sensor's table.
const ARRAY_KEYS: &str = "objects, blob";

/// Default blob width, in samples of each axis (see the module doc).
const BLOB_SAMPLES: f64 = 2.0;

/// A number or a track.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Const(f64),
    Track(Track),
}

impl Value {
    fn at(&self, t: f64) -> f64 {
        match self {
            Value::Const(c) => *c,
            Value::Track(k) => k.at(t),
        }
    }
}

/// One object of a scene.
#[derive(Debug, Clone, PartialEq)]
struct Object {
    /// One coordinate per sensor axis.
    at: Vec<Value>,
    salience: Value,
    on: f64,
    off: f64,
}

/// An array sensor's grid, its objects and the buffer it renders into.
#[derive(Debug, Clone, PartialEq)]
struct Scene {
    axes: Vec<crate::plan::DimPlan>,
    /// Blob σ per axis, the axis's unit.
    blob: Vec<f64>,
    objects: Vec<Object>,
    out: Vec<f64>,
}

impl Scene {
    fn render(&mut self, t: f64) {
        self.out.fill(0.0);
        let inner = self.axes.get(1).map_or(1, |d| d.samples);
        for o in &self.objects {
            if !(o.on <= t && t < o.off) {
                continue;
            }
            let s = o.salience.at(t);
            let c0 = o.at[0].at(t);
            let c1 = o.at.get(1).map(|v| v.at(t));
            let (d0, w0) = (&self.axes[0], self.blob[0]);
            for i in 0..d0.samples {
                let e0 = d0.position(i) - c0;
                let g0 = s * (-e0 * e0 / (2.0 * w0 * w0)).exp();
                let row = &mut self.out[i * inner..(i + 1) * inner];
                match c1 {
                    None => row[0] += g0,
                    Some(c1) => {
                        let (d1, w1) = (&self.axes[1], self.blob[1]);
                        for (j, r) in row.iter_mut().enumerate() {
                            let e1 = d1.position(j) - c1;
                            *r += g0 * (-e1 * e1 / (2.0 * w1 * w1)).exp();
                        }
                    }
                }
            }
        }
    }
}

/// The null world.
#[derive(Debug, Clone)]
pub struct NullWorld {
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    arrays: Vec<ArrayPortDecl>,
    scenes: Vec<Scene>,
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
            arrays: plan
                .arrays
                .iter()
                .map(|a| ArrayPortDecl {
                    name: a.name.clone(),
                    unit: a.unit.clone(),
                    axes: a.axes.clone(),
                    doc: "zero, or the scenario's objects (null world)".to_owned(),
                })
                .collect(),
            scenes: plan
                .arrays
                .iter()
                .map(|a| Scene {
                    blob: a.axes.iter().map(|d| BLOB_SAMPLES * d.step()).collect(),
                    axes: a.axes.clone(),
                    objects: Vec::new(),
                    out: vec![0.0; a.len()],
                })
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
            if let Some(i) = plan.arrays.iter().position(|p| p.name == name) {
                match scene(&table, &mut w.scenes[i]) {
                    Ok(()) => {}
                    Err(e) => problems.push(format!("line {l}: `{name}`: {e}")),
                }
                continue;
            }
            let Some(i) = plan.sensors.iter().position(|p| p.name == name) else {
                problems.push(format!(
                    "line {l}: `{name}` is not a sensor of the architecture (its sensors: {})",
                    if plan.sensors.is_empty() && plan.arrays.is_empty() {
                        "none".to_owned()
                    } else {
                        plan.sensors
                            .iter()
                            .map(|s| s.name.as_str())
                            .chain(plan.arrays.iter().map(|a| a.name.as_str()))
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
        && !t.contains_key("objects")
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

/// An array sensor's table, checked, into `scene`.
fn scene(t: &toml::Table, scene: &mut Scene) -> Result<(), String> {
    if let Some(k) = t
        .keys()
        .find(|k| !ARRAY_KEYS.split(", ").any(|s| s == k.as_str()))
    {
        return Err(format!(
            "unknown key `{k}` (an array sensor's table has: {ARRAY_KEYS}; its pattern is drawn from objects, not points)"
        ));
    }
    let names: Vec<&str> = scene.axes.iter().map(|d| d.name.as_str()).collect();
    let axes_text = names.join(", ");
    if let Some(b) = t.get("blob") {
        let Some(b) = b.as_table() else {
            return Err(format!(
                "blob must be a table of widths per axis ({axes_text}), e.g. blob = {{ {} = 0.05 }}",
                names[0]
            ));
        };
        for (k, v) in b {
            let Some(a) = names.iter().position(|n| n == k) else {
                return Err(format!(
                    "blob names `{k}`, which is not an axis of the sensor ({axes_text})"
                ));
            };
            match number(v) {
                Some(w) if w.is_finite() && w > 0.0 => scene.blob[a] = w,
                _ => {
                    return Err(format!(
                        "blob width of `{k}` must be a positive number, not {v}"
                    ));
                }
            }
        }
    }
    let example = format!(
        "e.g. objects = [{{ {}, salience = 3.0, on = 0.0, off = 5.0 }}]",
        names
            .iter()
            .map(|n| format!("{n} = 0.5"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let Some(list) = t.get("objects").and_then(toml::Value::as_array) else {
        return Err(format!("no list of `objects`; {example}"));
    };
    for (k, o) in list.iter().enumerate() {
        let Some(o) = o.as_table() else {
            return Err(format!("object {k} is not a table; {example}"));
        };
        let value = |key: &str, v: &toml::Value| -> Result<Value, String> {
            match v {
                toml::Value::Array(_) => {
                    let mut t = toml::Table::new();
                    t.insert("points".into(), v.clone());
                    track(&t)
                        .map(Value::Track)
                        .map_err(|e| format!("object {k}: `{key}`: {e}"))
                }
                v => match number(v) {
                    Some(x) if x.is_finite() => Ok(Value::Const(x)),
                    _ => Err(format!(
                        "object {k}: `{key}` must be a number or a list of [t, value] points, not {v}"
                    )),
                },
            }
        };
        for key in o.keys() {
            if !names.contains(&key.as_str())
                && !["salience", "on", "off", "name"].contains(&key.as_str())
            {
                return Err(format!(
                    "object {k}: unknown key `{key}` (an object has one coordinate per axis ({axes_text}), salience, on, off, name)"
                ));
            }
        }
        let mut at = Vec::with_capacity(names.len());
        for n in &names {
            let Some(v) = o.get(*n) else {
                return Err(format!(
                    "object {k} has no `{n}` (it needs a coordinate on every axis: {axes_text})"
                ));
            };
            at.push(value(n, v)?);
        }
        let salience = o
            .get("salience")
            .map_or(Ok(Value::Const(1.0)), |v| value("salience", v))?;
        let time = |key: &str, default: f64| -> Result<f64, String> {
            match o.get(key) {
                None => Ok(default),
                Some(v) => number(v)
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("object {k}: `{key}` must be a time in s, not {v}")),
            }
        };
        let (on, off) = (time("on", f64::NEG_INFINITY)?, time("off", f64::INFINITY)?);
        if on >= off {
            return Err(format!(
                "object {k}: `on` ({on} s) must come before `off` ({off} s)"
            ));
        }
        scene.objects.push(Object {
            at,
            salience,
            on,
            off,
        });
    }
    Ok(())
}

impl World for NullWorld {
    fn arrays(&self) -> &[ArrayPortDecl] {
        &self.arrays
    }
    fn sense_array(&mut self, port: usize) -> &[f64] {
        let scene = &mut self.scenes[port];
        scene.render(self.t);
        &scene.out
    }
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

    fn scene_plan() -> Plan {
        let mut p = Plan::builder("p", 0.5).finish();
        p.arrays.push(crate::plan::ArraySensorPlan {
            name: "cam".into(),
            unit: "1".into(),
            axes: vec![
                crate::plan::DimPlan::new("x", 0.0, 1.0, 11, "m"),
                crate::plan::DimPlan::new("hue", 0.0, 1.0, 5, "1"),
            ],
        });
        p
    }

    #[test]
    fn objects_are_rendered_as_blobs_while_they_are_on() {
        let p = scene_plan();
        let text = "[cam]\nblob = { hue = 0.1 }\nobjects = [\n  { x = [[0.0, 0.2], [1.0, 0.6]], hue = 0.5, salience = 2.0, on = 0.5, off = 1.5 },\n]\n";
        let mut w = NullWorld::with_scenario(&p, text, "test").expect("scenario");
        assert_eq!(w.arrays()[0].axes, p.arrays[0].axes);
        let at = |w: &mut NullWorld| w.sense_array(0).to_vec();
        assert!(at(&mut w).iter().all(|&v| v == 0.0), "off before `on`");
        w.advance(0.5).unwrap();
        let f = at(&mut w);
        assert_eq!(f.len(), 55);
        // At 0.5 s the object is at x = 0.4 (sample 4), hue 0.5 (sample 2).
        let (k, &m) = f
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        assert_eq!((k / 5, k % 5), (4, 2));
        assert!((m - 2.0).abs() < 1e-12, "{m}");
        // Along x the default width is 2 samples (0.2 m): one sample off, exp(-1/8).
        assert!((f[3 * 5 + 2] / m - (-0.125f64).exp()).abs() < 1e-12);
        // Along hue the blob's width is the table's 0.1: one sample (0.25) off.
        assert!((f[4 * 5 + 3] / m - (-0.25f64 * 0.25 / 0.02).exp()).abs() < 1e-12);
        w.advance(1.0).unwrap();
        assert!(at(&mut w).iter().all(|&v| v == 0.0), "off from `off`");
    }

    #[test]
    fn scene_errors_name_the_object_and_the_key() {
        let p = scene_plan();
        let bad = [
            ("[cam]\nobjects = [{ x = 0.5 }]", "object 0 has no `hue`"),
            (
                "[cam]\nobjects = [{ x = 0.5, hue = 0.1, size = 3 }]",
                "unknown key `size`",
            ),
            ("[cam]\npoints = [[0.0, 1.0]]", "unknown key `points`"),
            (
                "[cam]\nobjects = [{ x = 0.5, hue = 0.1, on = 2, off = 1 }]",
                "must come before `off`",
            ),
            (
                "[cam]\nblob = { y = 0.1 }\nobjects = []",
                "not an axis of the sensor",
            ),
        ];
        for (text, want) in bad {
            let e = NullWorld::with_scenario(&p, text, "s.toml").expect_err(text);
            assert!(e.message.contains(want), "{text}: {e}");
            assert!(e.message.contains("line 1: `cam`"), "{e}");
        }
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
