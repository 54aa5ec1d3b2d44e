//! `dfc check FILE... [--format human|json] [--plan] [--world NAME]`: architecture
//! files, and robot description files (a `[robot]` table).

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::compile::{self, Diagnostics};

/// Output format of `dfc check`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Human-readable, with source snippets.
    Human,
    /// One JSON document per file (for editors and CI).
    Json,
}

/// Validate architecture files; prints nothing and exits 0 when they are clean.
#[derive(Debug, Clone, clap::Args)]
pub struct CheckArgs {
    /// Architecture files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
    /// Also print the lowered plan's element counts, state size and couplings.
    #[arg(long)]
    pub plan: bool,
    /// Check the ports against this world's: `catching`, `plane`, or `null`
    /// (which offers exactly the architecture's ports: nothing more to check).
    /// Units inside the architecture are checked without a world.
    #[arg(long, value_name = "NAME")]
    pub world: Option<String>,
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

/// Run `dfc check`: exit 0 clean (warnings allowed), 1 problems found, 2 usage
/// or I/O error.
pub fn run(args: &CheckArgs) -> ExitCode {
    // The null world provides whatever the architecture declares: accepted, and
    // said in one line, so that a script checking "against the world it runs on"
    // works for every world.
    let world = args.world.as_deref().filter(|w| {
        if *w == "null" {
            eprintln!(
                "note: the null world offers exactly the ports the architecture declares; nothing more to check"
            );
        }
        *w != "null"
    });
    let world_ports = match world.map(crate::world::ports_of) {
        None => None,
        Some(Ok(p)) => Some(p),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut code = 0u8;
    for file in &args.files {
        // Robot description files (a [robot] table) have their own checks.
        if crate::robot::description::is_robot_file(file) {
            let (_, diags) = crate::robot::description::check_file(file);
            report(&diags, args.format);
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
        report(&diags, args.format);
        if compile::is_io_failure(&diags) {
            code = 2;
        } else if diags.has_errors() && code == 0 {
            code = 1;
        }
        if let (true, Some(c)) = (args.plan, &compiled) {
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
