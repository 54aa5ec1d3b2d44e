//! dfc's integration tests, in one binary (one link instead of fifteen); shared
//! helpers live in `common`.

// Test helpers are `pub` to be shared between the test modules, not exported.
#![allow(unreachable_pub)]

mod common;

mod arrays;
mod bad_corpus;
mod campaign;
mod catching_scenarios;
mod catching_with_timing;
mod catching_world;
mod cli;
mod cora;
mod cora_world;
mod diagnostics_doc;
mod fields;
mod fuzz_compiler;
mod fuzz_traces;
mod fuzz_worlds;
mod golden;
mod hitting;
mod layering;
mod live;
mod plane;
mod repo;
mod runtime;
mod runtime_alloc;
mod runtime_arch;
mod select_red;
mod stroke_physics;
mod timing;
mod trace;
mod trace_cli;
mod tutorial;
mod usability;
