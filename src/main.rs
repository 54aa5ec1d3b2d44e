//! The `dfc` command line: this file parses it; every subcommand lives in
//! [`cli`], which is part of the binary, not of the library (it reaches the
//! library through its public API, as any other front end does).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// dfc — compile and run Dynamic Field Theory robot architectures.
#[derive(Parser)]
#[command(name = "dfc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate architecture files; prints nothing and exits 0 when they are clean.
    ///
    /// Exit codes: 0 clean (warnings allowed), 1 problems found, 2 usage or I/O error.
    Check(cli::check::CheckArgs),
    /// Print the flattened dependency graph as Graphviz DOT (pipe into `dot -Tsvg`).
    Graph(cli::graph::GraphArgs),
    /// Print the JSON Schema of the architecture format (or, with --robot, of robot files).
    Schema(cli::schema::SchemaArgs),
    /// Run an architecture against a world (lock-step simulation, or real time).
    Run(cli::run::RunArgs),
    /// Print a trace's events in time order (node on/off, field peaks, world events).
    Events(cli::events::EventsArgs),
    /// Compare two traces; exit 0 when they agree within tolerance, 1 otherwise.
    Diff(cli::diff::DiffArgs),
    /// Draw a trace to PNG or SVG.
    Plot(cli::plot::PlotArgs),
    /// Print a trace's scalar channels as CSV (one row per recorded step).
    Export(cli::export::ExportArgs),
    /// CoRA lab tools: simulate, scan, status, home, halt (see docs/cora.md).
    ///
    /// With `--can sim`, scan, status, home and halt each make a simulation of
    /// their own (fresh modules, not homed, gone when the command ends): `status`
    /// after `home` sees a new one. `dfc cora simulate --can slcan:pty` keeps one
    /// simulation for as long as it runs; commands given its pseudo-terminal
    /// (`--can slcan:/dev/pts/N`) share its state.
    Cora(cli::cora::CoraArgs),
    /// Run many hitting sequences on the plane (thesis sec. 4.3.1, Table 4.1), in
    /// parallel or as one shard of a cluster job; `campaign merge` joins shards.
    Campaign(cli::campaign::CampaignArgs),
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Check(a) => cli::check::run(&a),
        Command::Graph(a) => cli::graph::run(&a),
        Command::Schema(a) => cli::schema::run(&a),
        Command::Run(a) => cli::run::run(&a),
        Command::Events(a) => cli::events::run(&a),
        Command::Diff(a) => cli::diff::run(&a),
        Command::Plot(a) => cli::plot::run(&a),
        Command::Export(a) => cli::export::run(&a),
        Command::Cora(a) => cli::cora::run(&a),
        Command::Campaign(a) => cli::campaign::run(&a),
    }
}
