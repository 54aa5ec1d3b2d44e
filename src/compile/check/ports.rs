//! `dfc check --world`: the architecture's ports against a world's, by the same
//! rule the runtime binds them with ([`match_port`]).

use super::Checker;
use crate::compile::ir::*;
use crate::diag::{Code, did_you_mean};
use crate::plan::{PortMatch, match_port};

impl Checker<'_> {
    pub(super) fn ports(&mut self, ir: &Ir) {
        let Some(w) = self.world.clone() else { return };
        let sensors = ir.sensors.iter().map(|s| (true, &s.name, &s.unit, &s.at));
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
}
