//! Binding a plan's ports to a world's ports, checked before the first step.
//!
//! Every plan sensor must be offered by the world under the same name and unit; every
//! plan motor must be accepted by the world under the same name and unit. The check
//! collects every problem, not only the first. World ports the plan does not use are
//! allowed (a world offers more than most architectures read) and listed in the
//! [`Binding`] so `dfc check` can mention them; a world motor no plan motor drives
//! receives `NaN` ("no command") each step.

use std::fmt;

use crate::plan::Plan;
use crate::world::World;

/// Which end of a port a binding problem concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    /// A sensor the plan reads.
    Sensor,
    /// A motor the plan drives.
    Motor,
}

impl fmt::Display for PortKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PortKind::Sensor => "sensor",
            PortKind::Motor => "motor",
        })
    }
}

/// One binding problem.
#[derive(Debug, Clone, PartialEq)]
pub enum BindIssue {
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
    let mut issues = Vec::new();
    let ws = world.sensors();
    let wm = world.motors();
    let mut sensors = Vec::with_capacity(plan.sensors.len());
    for s in &plan.sensors {
        match ws.iter().position(|p| p.name == s.name) {
            None => issues.push(BindIssue::Missing {
                kind: PortKind::Sensor,
                name: s.name.clone(),
                unit: s.unit.clone(),
            }),
            Some(j) => {
                if ws[j].unit != s.unit {
                    issues.push(BindIssue::UnitMismatch {
                        kind: PortKind::Sensor,
                        name: s.name.clone(),
                        plan_unit: s.unit.clone(),
                        world_unit: ws[j].unit.clone(),
                    });
                }
                sensors.push(j);
            }
        }
    }
    let mut motors = vec![None; wm.len()];
    for (i, m) in plan.motors.iter().enumerate() {
        match wm.iter().position(|p| p.name == m.name) {
            None => issues.push(BindIssue::Missing {
                kind: PortKind::Motor,
                name: m.name.clone(),
                unit: m.unit.clone(),
            }),
            Some(j) => {
                if wm[j].unit != m.unit {
                    issues.push(BindIssue::UnitMismatch {
                        kind: PortKind::Motor,
                        name: m.name.clone(),
                        plan_unit: m.unit.clone(),
                        world_unit: wm[j].unit.clone(),
                    });
                }
                motors[j] = Some(i);
            }
        }
    }
    if !issues.is_empty() {
        return Err(BindError {
            world: world.name().to_owned(),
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
        motors,
        unused_sensors,
        undriven_motors,
    })
}
