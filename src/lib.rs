//! dfc — a declarative architecture compiler and runtime for Dynamic Field Theory
//! robot control (after Oubbati 2014).
//!
//! Data flows one way: architecture files → [`compile`] → [`Plan`] →
//! [`runtime`] against a [`world::World`] → traces. See `ARCHITECTURE.md`.

pub mod api;
pub mod campaign;
pub mod compile;
pub mod diag;
pub mod files;
pub mod live;
pub mod plan;
pub mod plot;
pub mod robot;
pub mod runtime;
pub mod spec;
pub mod thesis;
pub mod trace;
pub mod world;

pub use compile::{Diagnostics, check_file, compile};
pub use plan::Plan;
