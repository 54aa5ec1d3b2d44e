//! Binding a plan's ports to a world's ports, checked before the first step.
//!
//! Every plan sensor must be offered by the world under the same name and unit; every
//! plan motor must be accepted by the world under the same name and unit. The check
//! collects every problem, not only the first. World ports the plan does not use are
//! allowed (a world offers more than most architectures read) and listed in the
//! [`Binding`] so `dfc check` can mention them; a world motor no plan motor drives
//! receives `NaN` ("no command") each step.

use std::fmt;

use crate::plan::{ArrayPortDecl, Plan, PortDecl, PortMatch, grid_text, match_port};
use crate::world::World;

/// Which end of a port a binding problem concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    /// A sensor the plan reads.
    Sensor,
    /// A motor the plan drives.
    Motor,
    /// An array sensor (a pattern) the plan reads.
    Array,
}

impl fmt::Display for PortKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PortKind::Sensor => "sensor",
            PortKind::Motor => "motor",
            PortKind::Array => "array sensor",
        })
    }
}

/// One binding problem.
#[derive(Debug, Clone, PartialEq)]
pub enum BindIssue {
    /// An array sensor on another grid than the world's.
    Grid {
        /// Port name.
        name: String,
        /// The plan's grid.
        plan: String,
        /// The world's grid.
        world: String,
    },
    /// The plan declares a port the world does not have.
    Missing {
        /// Sensor or motor.
        kind: PortKind,
        /// Port name.
        name: String,
        /// The plan's unit.
        unit: String,
    },
    /// Both have the port, with different units.
    UnitMismatch {
        /// Sensor or motor.
        kind: PortKind,
        /// Port name.
        name: String,
        /// The plan's unit.
        plan_unit: String,
        /// The world's unit.
        world_unit: String,
    },
}

impl fmt::Display for BindIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BindIssue::Missing {
                kind: PortKind::Sensor,
                name,
                unit,
            } => write!(f, "sensor `{name}` [{unit}] is not offered by the world"),
            BindIssue::Missing {
                kind: PortKind::Motor,
                name,
                unit,
            } => write!(f, "motor `{name}` [{unit}] is not accepted by the world"),
            BindIssue::Missing {
                kind: PortKind::Array,
                name,
                unit,
            } => write!(
                f,
                "array sensor `{name}` [{unit}] is not provided by the world (it delivers no such pattern)"
            ),
            BindIssue::Grid { name, plan, world } => write!(
                f,
                "array sensor `{name}` is sampled on {plan} in the architecture but {world} in the world"
            ),
            BindIssue::UnitMismatch {
                kind,
                name,
                plan_unit,
                world_unit,
            } => write!(
                f,
                "{kind} `{name}` is in [{plan_unit}] in the architecture but [{world_unit}] in the world"
            ),
        }
    }
}

/// The binding failed; `issues` lists every problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct BindError {
    /// World name.
    pub world: String,
    /// All problems found.
    pub issues: Vec<BindIssue>,
}

impl fmt::Display for BindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the architecture does not fit world `{}` ({} problem{}):",
            self.world,
            self.issues.len(),
            if self.issues.len() == 1 { "" } else { "s" }
        )?;
        for i in &self.issues {
            write!(f, "\n  - {i}")?;
        }
        Ok(())
    }
}

/// Port indices connecting a plan to a world.
#[derive(Debug, Clone, PartialEq)]
pub struct Binding {
    /// For plan sensor `i`, the world's sensor port index.
    pub sensors: Vec<usize>,
    /// For plan array sensor `i`, the world's array port index.
    pub arrays: Vec<usize>,
    /// For each world motor port, the plan motor driving it (`None`: sent `NaN`).
    pub motors: Vec<Option<usize>>,
    /// World sensors the plan does not read (names).
    pub unused_sensors: Vec<String>,
    /// World motors no plan motor drives (names).
    pub undriven_motors: Vec<String>,
}

impl Binding {
    /// Copy world sensor values (world order) into plan order.
    #[inline]
    pub fn map_sensors(&self, world: &[f64], plan: &mut [f64]) {
        for (p, &w) in plan.iter_mut().zip(&self.sensors) {
            *p = world.get(w).copied().unwrap_or(f64::NAN);
        }
    }

    /// Copy plan motor commands into world order (`NaN` where undriven).
    #[inline]
    pub fn map_motors(&self, plan: &[f64], world: &mut [f64]) {
        for (w, m) in world.iter_mut().zip(&self.motors) {
            *w = m.and_then(|i| plan.get(i).copied()).unwrap_or(f64::NAN);
        }
    }
}

/// Check `plan`'s ports against `world`'s and map them by name.
pub fn bind(plan: &Plan, world: &dyn World) -> Result<Binding, BindError> {
    bind_ports(
        plan,
        world.name(),
        world.sensors(),
        world.motors(),
        world.arrays(),
    )
}

/// [`bind`] against a world's port lists (`ws` sensors, `wm` motors) held apart
/// from the world, e.g. on another thread while the world runs.
pub fn bind_ports(
    plan: &Plan,
    world: &str,
    ws: &[PortDecl],
    wm: &[PortDecl],
    wa: &[ArrayPortDecl],
) -> Result<Binding, BindError> {
    let mut issues = Vec::new();
    // Array sensors: by name, then unit, then the grid they are sampled on.
    let mut arrays = Vec::with_capacity(plan.arrays.len());
    for a in &plan.arrays {
        let Some(j) = wa.iter().position(|w| w.name == a.name) else {
            issues.push(BindIssue::Missing {
                kind: PortKind::Array,
                name: a.name.clone(),
                unit: a.unit.clone(),
            });
            continue;
        };
        if wa[j].unit != a.unit {
            issues.push(BindIssue::UnitMismatch {
                kind: PortKind::Array,
                name: a.name.clone(),
                plan_unit: a.unit.clone(),
                world_unit: wa[j].unit.clone(),
            });
        }
        if wa[j].axes != a.axes {
            issues.push(BindIssue::Grid {
                name: a.name.clone(),
                plan: grid_text(&a.axes),
                world: wa[j].grid(),
            });
        }
        arrays.push(j);
    }
    let mut sensors = Vec::with_capacity(plan.sensors.len());
    let mut motors = vec![None; wm.len()];
    let declared = plan
        .sensors
        .iter()
        .map(|s| (PortKind::Sensor, &s.name, &s.unit, ws))
        .chain(
            plan.motors
                .iter()
                .map(|m| (PortKind::Motor, &m.name, &m.unit, wm)),
        );
    for (k, (kind, name, unit, offered)) in declared.enumerate() {
        let index = match match_port(name, unit, offered) {
            PortMatch::Found(j) => j,
            PortMatch::Missing => {
                issues.push(BindIssue::Missing {
                    kind,
                    name: name.clone(),
                    unit: unit.clone(),
                });
                continue;
            }
            PortMatch::Unit { index, offered } => {
                issues.push(BindIssue::UnitMismatch {
                    kind,
                    name: name.clone(),
                    plan_unit: unit.clone(),
                    world_unit: offered.unit.clone(),
                });
                index
            }
        };
        match kind {
            PortKind::Sensor => sensors.push(index),
            PortKind::Motor => motors[index] = Some(k - plan.sensors.len()),
            PortKind::Array => unreachable!("array sensors are bound above"),
        }
    }
    if !issues.is_empty() {
        return Err(BindError {
            world: world.to_owned(),
            issues,
        });
    }
    let unused_sensors = ws
        .iter()
        .enumerate()
        .filter(|(j, _)| !sensors.contains(j))
        .map(|(_, p)| p.name.clone())
        .collect();
    let undriven_motors = wm
        .iter()
        .zip(&motors)
        .filter(|(_, m)| m.is_none())
        .map(|(p, _)| p.name.clone())
        .collect();
    Ok(Binding {
        sensors,
        arrays,
        motors,
        unused_sensors,
        undriven_motors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Signal;
    use crate::world::{PortDecl, WorldError};

    struct Fake {
        s: Vec<PortDecl>,
        m: Vec<PortDecl>,
    }

    impl World for Fake {
        fn name(&self) -> &str {
            "fake"
        }
        fn sensors(&self) -> &[PortDecl] {
            &self.s
        }
        fn motors(&self) -> &[PortDecl] {
            &self.m
        }
        fn sense(&mut self, out: &mut [f64]) {
            out.fill(1.0);
        }
        fn act(&mut self, _: &[f64]) {}
        fn advance(&mut self, _: f64) -> Result<(), WorldError> {
            Ok(())
        }
        fn time(&self) -> f64 {
            0.0
        }
    }

    fn plan(sensors: &[(&str, &str)], motors: &[(&str, &str)]) -> Plan {
        let mut b = Plan::builder("p", 0.01);
        for (n, u) in sensors {
            b.sensor(n, u, 0.0, 0);
        }
        for (n, u) in motors {
            b.motor(n, u, Signal::Const(2.0));
        }
        b.finish()
    }

    fn world() -> Fake {
        Fake {
            s: vec![
                PortDecl::new("a", "m", ""),
                PortDecl::new("b", "s", ""),
                PortDecl::new("c", "1", ""),
            ],
            m: vec![PortDecl::new("x", "m", ""), PortDecl::new("y", "rad", "")],
        }
    }

    #[test]
    fn every_problem_is_listed() {
        let p = plan(
            &[("b", "s"), ("a", "rad"), ("z", "m")],
            &[("y", "rad"), ("w", "m"), ("x", "1")],
        );
        let e = bind(&p, &world()).expect_err("mismatches");
        assert_eq!(e.issues.len(), 4, "{e}");
        let text = e.to_string();
        for part in [
            "sensor `a` is in [rad] in the architecture but [m] in the world",
            "sensor `z` [m] is not offered by the world",
            "motor `w` [m] is not accepted by the world",
            "motor `x` is in [1] in the architecture but [m] in the world",
            "world `fake` (4 problems)",
        ] {
            assert!(text.contains(part), "missing `{part}` in:\n{text}");
        }
    }

    #[test]
    fn ports_map_by_name() {
        let p = plan(&[("c", "1"), ("a", "m")], &[("y", "rad")]);
        let b = bind(&p, &world()).expect("binds");
        assert_eq!(b.sensors, vec![2, 0]);
        assert_eq!(b.motors, vec![None, Some(0)]);
        assert_eq!(b.unused_sensors, vec!["b".to_owned()]);
        assert_eq!(b.undriven_motors, vec!["x".to_owned()]);
        let mut plan_s = [0.0; 2];
        b.map_sensors(&[10.0, 20.0, 30.0], &mut plan_s);
        assert_eq!(plan_s, [30.0, 10.0]);
        let mut world_m = [0.0; 2];
        b.map_motors(&[7.0], &mut world_m);
        assert!(world_m[0].is_nan());
        assert_eq!(world_m[1], 7.0);
    }
}
