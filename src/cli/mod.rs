//! Command-line subcommands (library side; `src/main.rs` wires them into clap).

pub mod run;
