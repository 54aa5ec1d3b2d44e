//! dfc — a declarative architecture compiler and runtime for Dynamic Field Theory
//! robot control (after Oubbati 2014).
//!
//! Data flows one way: architecture files → [`compile`] → [`Plan`] →
//! [`runtime`] against a [`world::World`] → traces. See `ARCHITECTURE.md`.

pub mod cli;
pub mod plan;
pub mod plot;
pub mod runtime;
pub mod world;

pub use plan::Plan;
