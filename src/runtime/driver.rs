//! Drivers: step a [`Simulation`] against a [`World`].
//!
//! Per step (the order `World` documents): `sense` → the stale-sensor policy
//! ([`Simulation::set_sensors`]) → [`Simulation::step`] → `act` with the new motor
//! commands → `advance(dt)` → drain the world's events → [`Observer::on_step`].
//!
//! Between steps both drivers ask [`Observer::should_stop`]; when it says yes the run
//! ends with [`RunError::Interrupted`] (how `dfc run` finishes its trace on Ctrl-C).
//!
//! Also between steps they ask [`Observer::replace`] for a new simulation (a
//! re-lowered plan whose state was carried over, `dfc run --watch` and `--live`)
//! and its binding; the run continues on it from the next step. The observer
//! builds the replacement, so the driver knows nothing of compiling.
//!
//! [`run_lockstep`] runs as fast as it can (simulated worlds). [`run_realtime`] paces
//! step `k` to end at `start + k·dt` on the wall clock; a step that ends after its
//! deadline counts as missed, and the schedule is re-anchored at that moment (no
//! burst of fast steps to catch up — a robot would see them as a jerk).

use std::time::{Duration, Instant};

use super::bind::Binding;
use super::sim::{Simulation, StepError};
use crate::world::{World, WorldError, WorldEvent};

/// Watches a run (trace recorders, progress displays).
pub trait Observer {
    /// Called after every step with the new state and the world after `advance`.
    fn on_step(&mut self, sim: &Simulation, world: &dyn World) {
        let _ = (sim, world);
    }
    /// Called with the events the world reported during the last step (non-empty).
    fn on_events(&mut self, events: &[WorldEvent]) {
        let _ = events;
    }
    /// Asked before every step: `true` ends the run with [`RunError::Interrupted`]
    /// (e.g. a signal arrived). One relaxed atomic load is cheap enough per step.
    fn should_stop(&self) -> bool {
        false
    }
    /// Asked before every step (after [`should_stop`](Observer::should_stop)): a
    /// simulation to continue with instead of `sim`, built from `sim`'s state
    /// ([`Simulation::carry_over`]). Must not block: the default is one branch.
    fn replace(&mut self, sim: &Simulation) -> Option<Replacement> {
        let _ = sim;
        None
    }
}

/// A simulation of another plan (with the state carried over) and its binding to
/// the same world, taken by the driver between two steps.
#[derive(Debug)]
pub struct Replacement {
    /// The new simulation.
    pub sim: Simulation,
    /// The new plan's ports bound to the world.
    pub binding: Binding,
}

/// An observer that does nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// What a finished (or stopped) run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached, s.
    pub sim_time: f64,
    /// Wall-clock time spent, s.
    pub wall_time: f64,
    /// Steps that ended after their real-time deadline (0 in lock-step), the
    /// step a world stopped on for a passed deadline included.
    pub missed_deadlines: u64,
    /// World events seen.
    pub events: u64,
}

impl RunSummary {
    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time / self.wall_time.max(1e-12)
    }
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The integrator stopped (non-finite value, stale sensor).
    #[error(transparent)]
    Step(#[from] StepError),
    /// The world failed.
    #[error("world error at t = {t} s: {error}")]
    World {
        /// The world's error.
        #[source]
        error: WorldError,
        /// Simulated time, s.
        t: f64,
    },
    /// The observer asked to stop ([`Observer::should_stop`]).
    #[error("interrupted at t = {t} s")]
    Interrupted {
        /// Simulated time reached, s.
        t: f64,
    },
}

/// A run that stopped early, with what it did up to then.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{error}")]
pub struct RunFailure {
    /// The reason.
    pub error: RunError,
    /// Progress until the stop.
    pub summary: RunSummary,
    /// What the world did to come to rest ([`World::stop`]), e.g. a robot's halt.
    pub stopped: Option<Box<str>>,
}

/// One lock-step exchange between a simulation and a world, with its buffers:
/// `sense` → binding → stale-sensor policy → `step` → binding → `act` →
/// `advance(dt)` → the world's events → the observer. Every driver steps through
/// it ([`run_lockstep`], [`run_realtime`], the campaign's sequences), so they cannot
/// drift apart.
#[derive(Debug)]
pub struct LockStep {
    world_sensors: Vec<f64>,
    plan_sensors: Vec<f64>,
    world_motors: Vec<f64>,
    events: Vec<WorldEvent>,
    n_events: u64,
}

impl LockStep {
    /// Buffers for `sim`'s plan and `world`'s ports (allocated once: a step
    /// allocates nothing beyond what the world's events need).
    pub fn new(sim: &Simulation, world: &dyn World) -> Self {
        Self {
            world_sensors: vec![f64::NAN; world.sensors().len()],
            plan_sensors: vec![f64::NAN; sim.sensors().len()],
            world_motors: vec![f64::NAN; world.motors().len()],
            events: Vec::new(),
            n_events: 0,
        }
    }

    /// World events seen so far.
    pub fn events_seen(&self) -> u64 {
        self.n_events
    }

    /// Take a replacement the observer offers: the simulation, its binding, and
    /// sensor buffers of its size.
    fn replace(
        &mut self,
        sim: &mut Simulation,
        binding: &mut Option<Binding>,
        obs: &mut dyn Observer,
    ) {
        if let Some(r) = obs.replace(sim) {
            *sim = r.sim;
            self.plan_sensors = vec![f64::NAN; sim.sensors().len()];
            *binding = Some(r.binding);
        }
    }

    /// One step; returns the events the world reported during it (already shown
    /// to `obs`).
    pub fn step(
        &mut self,
        sim: &mut Simulation,
        world: &mut dyn World,
        b: &Binding,
        obs: &mut dyn Observer,
    ) -> Result<&[WorldEvent], RunError> {
        self.events.clear();
        world.sense(&mut self.world_sensors);
        b.map_sensors(&self.world_sensors, &mut self.plan_sensors);
        sim.set_sensors(&self.plan_sensors)?;
        for (i, &w) in b.arrays.iter().enumerate() {
            sim.set_array(i, world.sense_array(w))?;
        }
        sim.step()?;
        b.map_motors(sim.motors(), &mut self.world_motors);
        world.act(&self.world_motors);
        world.advance(sim.dt()).map_err(|error| RunError::World {
            error,
            t: sim.time(),
        })?;
        world.drain_events(&mut self.events);
        if !self.events.is_empty() {
            self.n_events += self.events.len() as u64;
            obs.on_events(&self.events);
        }
        obs.on_step(sim, &*world);
        Ok(&self.events)
    }
}

fn summary(sim: &Simulation, start: Instant, steps: u64, missed: u64, events: u64) -> RunSummary {
    RunSummary {
        steps,
        sim_time: steps as f64 * sim.dt(),
        wall_time: start.elapsed().as_secs_f64(),
        missed_deadlines: missed,
        events,
    }
}

/// Run `steps` steps as fast as possible.
pub fn run_lockstep(
    sim: &mut Simulation,
    world: &mut dyn World,
    binding: &Binding,
    steps: u64,
    obs: &mut dyn Observer,
) -> Result<RunSummary, RunFailure> {
    let mut io = LockStep::new(sim, world);
    let mut swapped: Option<Binding> = None;
    let start = Instant::now();
    for k in 0..steps {
        if obs.should_stop() {
            return Err(RunFailure {
                error: RunError::Interrupted { t: sim.time() },
                summary: summary(sim, start, k, 0, io.events_seen()),
                stopped: world.stop().map(String::into_boxed_str),
            });
        }
        io.replace(sim, &mut swapped, obs);
        let binding = swapped.as_ref().unwrap_or(binding);
        if let Err(error) = io.step(sim, world, binding, obs) {
            return Err(RunFailure {
                error,
                summary: summary(sim, start, k, 0, io.events_seen()),
                stopped: world.stop().map(String::into_boxed_str),
            });
        }
    }
    Ok(summary(sim, start, steps, 0, io.events_seen()))
}

/// Run `steps` steps paced on the wall clock at the plan's `dt`.
pub fn run_realtime(
    sim: &mut Simulation,
    world: &mut dyn World,
    binding: &Binding,
    steps: u64,
    obs: &mut dyn Observer,
) -> Result<RunSummary, RunFailure> {
    let mut io = LockStep::new(sim, world);
    let mut swapped: Option<Binding> = None;
    let period = Duration::from_secs_f64(sim.dt());
    let start = Instant::now();
    let mut deadline = start + period;
    let mut missed = 0;
    for k in 0..steps {
        if obs.should_stop() {
            return Err(RunFailure {
                error: RunError::Interrupted { t: sim.time() },
                summary: summary(sim, start, k, missed, io.events_seen()),
                stopped: world.stop().map(String::into_boxed_str),
            });
        }
        io.replace(sim, &mut swapped, obs);
        let binding = swapped.as_ref().unwrap_or(binding);
        if let Err(error) = io.step(sim, world, binding, obs) {
            // A world that stops on a passed deadline (a robot) missed one more.
            if matches!(&error, RunError::World { error, .. } if error.missed_deadline())
                || Instant::now() > deadline
            {
                missed += 1;
            }
            return Err(RunFailure {
                error,
                summary: summary(sim, start, k, missed, io.events_seen()),
                stopped: world.stop().map(String::into_boxed_str),
            });
        }
        let now = Instant::now();
        if now > deadline {
            missed += 1;
            deadline = now + period;
        } else {
            std::thread::sleep(deadline - now);
            deadline += period;
        }
    }
    Ok(summary(sim, start, steps, missed, io.events_seen()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Dynamics, Plan};
    use crate::world::PortDecl;

    /// A world without ports that fails its third `advance` as a robot does on
    /// an overrun control period.
    struct Overrun(u32);

    impl World for Overrun {
        fn name(&self) -> &str {
            "overrun"
        }
        fn sensors(&self) -> &[PortDecl] {
            &[]
        }
        fn motors(&self) -> &[PortDecl] {
            &[]
        }
        fn sense(&mut self, _: &mut [f64]) {}
        fn act(&mut self, _: &[f64]) {}
        fn advance(&mut self, _: f64) -> Result<(), WorldError> {
            self.0 += 1;
            if self.0 == 3 {
                return Err(WorldError::link("missed deadline: 60 ms between periods").deadline());
            }
            Ok(())
        }
        fn time(&self) -> f64 {
            0.0
        }
    }

    #[test]
    fn a_world_stopping_on_a_missed_deadline_is_counted_in_the_summary() {
        let mut b = Plan::builder("p", 0.01);
        b.node("n", Dynamics::new(0.1, -1.0, 4.0, 0.0));
        let plan = b.finish();
        let mut sim = Simulation::new(&plan, 1).expect("sim");
        let binding = super::super::bind::bind(&plan, &Overrun(0)).expect("bind");
        let f = run_realtime(&mut sim, &mut Overrun(0), &binding, 10, &mut NoObserver)
            .expect_err("the world stops");
        assert!(
            f.error.to_string().contains("missed deadline"),
            "{}",
            f.error
        );
        assert_eq!(f.summary.steps, 2);
        assert_eq!(
            f.summary.missed_deadlines, 1,
            "the error's deadline is counted"
        );
    }
}
