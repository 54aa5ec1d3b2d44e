//! The runtime: integrates a [`Plan`](crate::Plan) against a world.
//!
//! - `sim`: the Euler–Maruyama integrator ([`Simulation`]): `build`, `step`, `isa`.
//! - `conv`: lateral convolution, direct or FFT (the method chosen by a measured
//!   crossover when a simulation is built).
//! - `math`: vectorisable `exp` and sigmoid.
//! - `normal`: ziggurat N(0,1) draws from eight-lane xoshiro256++ streams.
//! - [`bind`]: port binding against a world.
//! - [`driver`]: lock-step and real-time drivers, observers.
//! - [`timing`]: timing dynamics (sec. 3.1–3.2).

pub mod bind;
mod conv;
pub mod driver;
mod math;
mod normal;
mod sim;
pub mod timing;

pub use crate::plan::PlanError;
pub use sim::{Carried, Isa, Simulation, StepError};
