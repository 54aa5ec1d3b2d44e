//! The `dfc` command line: check, graph, schema, events, diff, plot (and, with the
//! runtime, run).

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use dfc::compile::{self, Diagnostics};

/// dfc — compile and run Dynamic Field Theory robot architectures.
#[derive(Parser)]
#[command(name = "dfc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    /// Human-readable, with source snippets.
    Human,
    /// One JSON document per file (for editors and CI).
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// Validate architecture files; prints nothing and exits 0 when they are clean.
    ///
    /// Exit codes: 0 clean (warnings allowed), 1 problems found, 2 usage or I/O error.
    Check {
        /// Architecture files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
        /// Also print the lowered plan's element counts, state size and couplings.
        #[arg(long)]
        plan: bool,
        /// Check the ports against this world's (e.g. `null`, `catching`, `plane`).
        #[arg(long)]
        world: Option<String>,
    },
    /// Print the flattened dependency graph as Graphviz DOT (pipe into `dot -Tsvg`).
    Graph {
        /// Architecture file.
        file: PathBuf,
    },
    /// Print the JSON Schema of the architecture format (or, with --robot, of robot files).
    Schema {
        /// The schema of robot description files (robots/*.toml).
        #[arg(long)]
        robot: bool,
    },
    /// Run an architecture against a world (lock-step simulation, or real time).
    Run(dfc::cli::run::RunArgs),
    /// Print a trace's events in time order (node on/off, field peaks, world events).
    Events(dfc::cli::events::EventsArgs),
    /// Compare two traces; exit 0 when they agree within tolerance, 1 otherwise.
    Diff(dfc::cli::diff::DiffArgs),
    /// Draw a trace to PNG or SVG.
    Plot(dfc::cli::plot::PlotArgs),
    /// Print a trace's scalar channels as CSV (one row per recorded step).
    Export(dfc::cli::export::ExportArgs),
    /// CoRA lab tools: simulate, scan, status, home, halt (see docs/cora.md).
    Cora(dfc::cli::cora::CoraArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check {
            files,
            format,
            plan,
            world,
        } => check(&files, format, plan, world.as_deref()),
        Command::Graph { file } => graph(&file),
        Command::Schema { robot: false } => {
            print!("{}", dfc::spec::json_schema());
            ExitCode::SUCCESS
        }
        Command::Schema { robot: true } => {
            print!("{}", dfc::robot::description::json_schema());
            ExitCode::SUCCESS
        }
        Command::Cora(a) => dfc::cli::cora::run(&a),
        Command::Run(a) => dfc::cli::run::run(&a),
        Command::Events(a) => dfc::cli::events::run(&a),
        Command::Diff(a) => dfc::cli::diff::run(&a),
        Command::Export(a) => dfc::cli::export::run(&a),
        Command::Plot(a) => dfc::cli::plot::run(&a),
    }
}

fn report(d: &Diagnostics, format: Format) {
    match format {
        Format::Human => {
            if !d.items.is_empty() {
                eprint!("{}", d.render());
            }
        }
        Format::Json => println!("{}", d.to_json()),
    }
}

fn check(files: &[PathBuf], format: Format, show_plan: bool, world: Option<&str>) -> ExitCode {
    let world_ports = match world.map(dfc::world::ports_of) {
        None => None,
        Some(Ok(p)) => Some(p),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut code = 0u8;
    for file in files {
        // Robot description files (a [robot] table) have their own checks.
        if dfc::robot::description::is_robot_file(file) {
            let (_, diags) = dfc::robot::description::check_file(file);
            report(&diags, format);
            if diags.has_errors() && code == 0 {
                code = 1;
            }
            continue;
        }
        let ports = world_ports
            .as_ref()
            .map(|(name, s, m)| compile::WorldPorts {
                name,
                sensors: s,
                motors: m,
            });
        let (compiled, diags) = compile::check_file(file, ports);
        report(&diags, format);
        if compile::is_io_failure(&diags) {
            code = 2;
        } else if diags.has_errors() && code == 0 {
            code = 1;
        }
        if let (true, Some(c)) = (show_plan, &compiled) {
            let p = &c.plan;
            let c = &p.couplings;
            println!(
                "{}: {} nodes, {} fields ({} samples), {} readouts, {} timing systems, {} selects, {} sensors, {} motors; state {} values; {} couplings ({} node→node, {} node→field, {} field→node, {} field→field); dt = {} s",
                file.display(),
                p.nodes.len(),
                p.fields.len(),
                p.field_len,
                p.readouts.len(),
                p.timings.len(),
                p.selects.len(),
                p.sensors.len(),
                p.motors.len(),
                p.state_len(),
                p.coupling_count(),
                c.node_node.len(),
                c.node_field.len(),
                c.field_node.len(),
                c.field_field.len(),
                p.dt
            );
        }
    }
    let _ = std::io::stdout().flush();
    ExitCode::from(code)
}

fn graph(file: &std::path::Path) -> ExitCode {
    let (compiled, diags) = compile::check_file(file, None);
    match compiled {
        Some(c) => {
            if !diags.items.is_empty() {
                eprint!("{}", diags.render());
            }
            print!("{}", compile::graph::to_dot(&c.graph, &c.plan.name));
            ExitCode::SUCCESS
        }
        None => {
            eprint!("{}", diags.render());
            ExitCode::from(if compile::is_io_failure(&diags) { 2 } else { 1 })
        }
    }
}
