//! State carry-over: a simulation of a re-lowered plan (an edited architecture, a
//! parameter set from the viewer) takes over the state of the one that ran so far,
//! so the run continues instead of starting again.
//!
//! Elements are matched by full name and kind; a node, readout, timing system or
//! sensor of the same name carries its state over, a field only when its sampling
//! (sample count, range) is unchanged — a field resampled onto another grid is a
//! new field. Noise streams go with the state, so an element the edit did not
//! touch draws the same numbers it would have drawn without the edit. Elements of
//! the new plan that the old one did not have keep their `init` (built by
//! [`Simulation::new`]). The step count (and so the time) is the old one.

use std::collections::HashMap;

use super::Simulation;

/// What [`Simulation::carry_over`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Carried {
    /// Elements whose state came from the old simulation.
    pub carried: usize,
    /// Elements of the new plan that start at their `init`.
    pub fresh: usize,
    /// Elements of the old plan that are gone.
    pub dropped: usize,
}

/// Position of each name.
fn index(names: &[String]) -> HashMap<&str, usize> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect()
}

impl Carried {
    /// Pairs `(new, old)` of elements of one kind that have the same name and for
    /// which `same` holds (their shape is unchanged), counted into `self`.
    fn pair(
        &mut self,
        new: &[String],
        old: &[String],
        same: impl Fn(usize, usize) -> bool,
    ) -> Vec<(usize, usize)> {
        let map = index(old);
        let pairs: Vec<(usize, usize)> = new
            .iter()
            .enumerate()
            .filter_map(|(i, n)| map.get(n.as_str()).map(|&j| (i, j)))
            .filter(|&(i, j)| same(i, j))
            .collect();
        self.carried += pairs.len();
        self.fresh += new.len() - pairs.len();
        self.dropped += old.len() - pairs.len();
        pairs
    }
}

impl Simulation {
    /// Take over the state of `old` (same seed assumed) for every element whose
    /// name and shape are unchanged; the rest keep their initial state. Call on a
    /// freshly built simulation of the new plan, before its first step.
    pub fn carry_over(&mut self, old: &Simulation) -> Carried {
        let mut c = Carried::default();
        self.step = old.step;
        let (new, prev) = (&*self.st, &*old.st);

        let any = |_, _| true;
        for (i, j) in c.pair(&new.node_names, &prev.node_names, any) {
            self.u_nodes[i] = old.u_nodes[j];
            self.rng_nodes[i] = old.rng_nodes[j].clone();
        }
        let same_grid =
            |i: usize, j: usize| new.fields[i].n == prev.fields[j].n && new.dims[i] == prev.dims[j];
        for (i, j) in c.pair(&new.field_names, &prev.field_names, same_grid) {
            let (a, b) = (&new.fields[i], &prev.fields[j]);
            self.u_fields[a.offset..a.offset + a.n]
                .copy_from_slice(&old.u_fields[b.offset..b.offset + b.n]);
            self.rng_fields[i] = old.rng_fields[j].clone();
        }
        for (i, j) in c.pair(&new.readout_names, &prev.readout_names, any) {
            self.readouts[i] = old.readouts[j];
        }
        for (i, j) in c.pair(&new.timing_names, &prev.timing_names, any) {
            self.timings[i] = old.timings[j];
            self.timing_seen[i] = old.timing_seen[j];
            self.rng_timings[i] = old.rng_timings[j].clone();
        }

        // Sensors are not counted as elements: the world delivers them anew each
        // step; the last good value and the hold counter carry over.
        let map = index(&prev.sensor_names);
        for (i, n) in new.sensor_names.iter().enumerate() {
            if let Some(&j) = map.get(n.as_str()) {
                self.sensors[i] = old.sensors[j];
                self.sensor_stale[i] = old.sensor_stale[j];
            }
        }
        self.node_outputs_and_selects();
        self.eval_motors();
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{DimPlan, Dynamics, Plan};

    /// Nodes `a` and `b` (and `extra` with `more`), a noisy field `f`.
    fn plan(more: bool, samples: usize) -> Plan {
        let mut b = Plan::builder("p", 0.01);
        let a = b.node("a", Dynamics::new(0.05, -1.0, 4.0, 0.1));
        if more {
            b.node("extra", Dynamics::new(0.05, -3.0, 4.0, 0.1));
        }
        let n = b.node("b", Dynamics::new(0.05, -2.0, 4.0, 0.1));
        b.node_node(a, n, 3.0);
        let f = b.field(
            "f",
            DimPlan::new("x", 0.0, 1.0, samples, "m"),
            Dynamics::new(0.05, -1.0, 4.0, 0.2),
            None,
        );
        b.node_field(a, f, 2.0);
        b.finish()
    }

    #[test]
    fn a_carried_run_continues_bit_for_bit() {
        let p = plan(false, 21);
        let mut whole = Simulation::new(&p, 9).unwrap();
        let mut first = Simulation::new(&p, 9).unwrap();
        for _ in 0..50 {
            whole.step().unwrap();
            first.step().unwrap();
        }
        let mut second = Simulation::new(&p, 9).unwrap();
        let c = second.carry_over(&first);
        assert_eq!(
            c,
            Carried {
                carried: 3,
                fresh: 0,
                dropped: 0
            }
        );
        for _ in 0..50 {
            whole.step().unwrap();
            second.step().unwrap();
        }
        assert_eq!(whole.state_bits(), second.state_bits());
    }

    #[test]
    fn new_elements_start_at_init_and_resampled_fields_are_new() {
        let old_plan = plan(false, 21);
        let mut old = Simulation::new(&old_plan, 9).unwrap();
        for _ in 0..30 {
            old.step().unwrap();
        }
        let new_plan = plan(true, 31);
        let mut new = Simulation::new(&new_plan, 9).unwrap();
        let c = new.carry_over(&old);
        assert_eq!(
            c,
            Carried {
                carried: 2,
                fresh: 2,
                dropped: 1
            }
        );
        assert_eq!(new.steps(), 30);
        let u = new.node_activations();
        assert_eq!(u[0], old.node_activations()[0]);
        assert_eq!(u[1], -3.0, "extra starts at its init");
        assert_eq!(u[2], old.node_activations()[1]);
        assert!(
            new.field(crate::plan::FieldId::new(0))
                .iter()
                .all(|&x| x == -1.0),
            "f resampled: init"
        );
    }
}
