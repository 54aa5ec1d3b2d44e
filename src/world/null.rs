//! `--world null`: a world with exactly the sensors the architecture declares and
//! that accepts any motor it drives, so every architecture can be run and
//! benchmarked without a robot.
//!
//! Each sensor is constant at its `SensorPlan::init`, or follows a piecewise-linear
//! script from an optional scenario file (TOML):
//!
//! ```toml
//! [ball.catch_point]
//! points = [[0.0, 0.0], [1.0, 0.5], [2.0, nan]]   # [t (s), value]
//! ```
//!
//! Before the first point the value is the first point's, after the last the last
//! one's. `nan` is allowed and means "no reading" (to exercise the stale-sensor
//! policy); between a `nan` point and its neighbours the value is `nan`. Times must
//! increase strictly; a scripted port the architecture does not declare is an error.
//! Motor commands are kept and readable as [`NullWorld::last_motors`].

use std::collections::BTreeMap;

use serde::Deserialize;

use super::{PortDecl, World, WorldError};
use crate::plan::Plan;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Script {
    points: Vec<[f64; 2]>,
}

/// A piecewise-linear function of time.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    points: Vec<[f64; 2]>,
}

impl Track {
    fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0][0] {
            return p[0][1];
        }
        // Last point with time ≤ t.
        let k = p.partition_point(|q| q[0] <= t) - 1;
        if k + 1 == p.len() {
            return p[k][1];
        }
        let ([t0, v0], [t1, v1]) = (p[k], p[k + 1]);
        if t == t0 {
            return v0;
        }
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

/// The null world.
#[derive(Debug, Clone)]
pub struct NullWorld {
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    values: Vec<Result<Track, f64>>,
    last_motors: Vec<f64>,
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
            t: 0.0,
        }
    }

    /// Sensors scripted by a scenario text (the format in the module doc); `origin`
    /// names the text in error messages.
    pub fn with_scenario(plan: &Plan, text: &str, origin: &str) -> Result<Self, WorldError> {
        let mut w = Self::new(plan);
        let scripts: BTreeMap<String, Script> =
            toml::from_str(text).map_err(|e| WorldError::new(format!("scenario {origin}: {e}")))?;
        let mut problems = Vec::new();
        for (name, s) in scripts {
            let Some(i) = plan.sensors.iter().position(|p| p.name == name) else {
                problems.push(format!(
                    "`{name}` is not a sensor of the architecture (its sensors: {})",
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
            if s.points.is_empty() {
                problems.push(format!("`{name}` has no points"));
                continue;
            }
            if s.points.iter().any(|p| !p[0].is_finite())
                || s.points.windows(2).any(|q| q[1][0] <= q[0][0])
            {
                problems.push(format!("`{name}`: point times must be finite and increase"));
                continue;
            }
            w.values[i] = Ok(Track { points: s.points });
        }
        if problems.is_empty() {
            Ok(w)
        } else {
            Err(WorldError::new(format!(
                "scenario {origin}: {}",
                problems.join("; ")
            )))
        }
    }

    /// The motor commands of the last `act`, in the plan's motor order.
    pub fn last_motors(&self) -> &[f64] {
        &self.last_motors
    }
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
}
