//! `dfc check --world`: the architecture's ports against a world's, by the same
//! rule the runtime binds them with ([`match_port`]).

use super::Checker;
use crate::compile::ir::*;
use crate::diag::{Code, did_you_mean};
use crate::plan::{DimPlan, PortMatch, grid_text, match_port};

impl Checker<'_> {
    pub(super) fn ports(&mut self, ir: &Ir, grids: &[Option<Vec<DimIr>>]) {
        let Some(w) = self.world.clone() else { return };
        for (s, g) in ir.sensors.iter().zip(grids) {
            if let Some(g) = g {
                self.array_port(&w, s, g);
            }
        }
        let sensors = ir
            .sensors
            .iter()
            .filter(|s| s.over.is_empty())
            .map(|s| (true, &s.name, &s.unit, &s.at));
        let motors = ir.motors.iter().map(|m| (false, &m.name, &m.unit, &m.at));
        for (sensor, name, unit, at) in sensors.chain(motors) {
            let offered = if sensor { w.sensors } else { w.motors };
            match match_port(name, unit, offered) {
                PortMatch::Found(_) => {}
                PortMatch::Missing => {
                    let names: Vec<&str> = offered.iter().map(|p| p.name.as_str()).collect();
                    let mut d = if sensor {
                        at.error(
                            Code::MissingPort,
                            format!("world '{}' has no sensor '{name}'", w.name),
                            "not provided by the world",
                        )
                    } else {
                        at.error(
                            Code::ExtraPort,
                            format!("world '{}' accepts no motor '{name}'", w.name),
                            "the world has no such motor",
                        )
                    };
                    let listed = if names.is_empty() {
                        "(none)".to_string()
                    } else {
                        names.join(", ")
                    };
                    d = match did_you_mean(name, names.iter().copied()) {
                        Some(n) => d.hint(format!("did you mean '{n}'?")),
                        None if sensor => d.hint(format!("its sensors are: {listed}")),
                        None => d.hint(format!("its motors are: {listed}")),
                    };
                    self.diags.push(d);
                }
                PortMatch::Unit { offered, .. } => {
                    let message = if sensor {
                        format!(
                            "sensor '{name}' is declared in '{unit}' but world '{}' gives it in '{}'",
                            w.name, offered.unit
                        )
                    } else {
                        format!(
                            "motor '{name}' is declared in '{unit}' but world '{}' takes '{}'",
                            w.name, offered.unit
                        )
                    };
                    self.diags.push(
                        at.error(Code::PortUnit, message, "unit mismatch")
                            .hint(format!("write unit = \"{}\"", offered.unit)),
                    );
                }
            }
        }
    }

    /// An array sensor against the world's array ports: by name, then unit, then
    /// grid (the same axes, each with the same samples and range).
    fn array_port(&mut self, w: &super::WorldPorts<'_>, s: &SensorIr, grid: &[DimIr]) {
        let Some(offered) = w.arrays.iter().find(|a| a.name == s.name) else {
            let names: Vec<&str> = w.arrays.iter().map(|a| a.name.as_str()).collect();
            let d = s.at.error(
                Code::MissingPort,
                format!("world '{}' has no array sensor '{}'", w.name, s.name),
                "not provided by the world",
            );
            let d = match did_you_mean(&s.name, names.iter().copied()) {
                Some(n) => d.hint(format!("did you mean '{n}'?")),
                None if names.is_empty() => d.hint(format!(
                    "world '{}' delivers no patterns; run it in the null world with a scenario that describes objects (docs/worlds.md)",
                    w.name
                )),
                None => d.hint(format!("its array sensors are: {}", names.join(", "))),
            };
            self.diags.push(d);
            return;
        };
        if offered.unit != s.unit {
            self.diags.push(
                s.at.error(
                    Code::PortUnit,
                    format!(
                        "array sensor '{}' is declared in '{}' but world '{}' gives it in '{}'",
                        s.name, s.unit, w.name, offered.unit
                    ),
                    "unit mismatch",
                )
                .hint(format!("write unit = \"{}\"", offered.unit)),
            );
        }
        let mine: Vec<DimPlan> = grid
            .iter()
            .map(|d| DimPlan {
                name: d.name.clone(),
                min: d.min,
                max: d.max,
                samples: d.samples as usize,
                unit: d.unit.clone(),
            })
            .collect();
        if mine != offered.axes {
            self.diags.push(
                s.grid_at
                    .error(
                        Code::BadPort,
                        format!(
                            "array sensor '{}' is sampled on {} here but world '{}' delivers {}",
                            s.name,
                            grid_text(&mine),
                            w.name,
                            offered.grid()
                        ),
                        "another grid",
                    )
                    .hint("give the sensor the world's grid with over = [...], samples = { ... } and range = { ... }; the field input resamples it"),
            );
        }
    }
}
