//! `dfc check FILE... [--format human|json] [--plan] [--world NAME]`: architecture
//! files, and robot description files (a `[robot]` table).

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use dfc::compile::{self, Diagnostics};
use dfc::plan::{Plan, noise};
use dfc::world::Ports;

/// Output format of `dfc check`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Format {
    /// Human-readable, with source snippets.
    Human,
    /// One JSON document per file (for editors and CI).
    Json,
}

/// Validate architecture files; prints nothing and exits 0 when they are clean.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct CheckArgs {
    /// Architecture files.
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub(crate) format: Format,
    /// Also print the lowered plan's element counts, state size and couplings.
    #[arg(long)]
    pub(crate) plan: bool,
    /// Check the ports against this world's: `catching`, `cora`, `plane`, or `null`
    /// (which offers exactly the architecture's ports: nothing more to check).
    /// Units inside the architecture are checked without a world.
    #[arg(long, value_name = "NAME")]
    pub(crate) world: Option<String>,
    /// Check against a robot's ports: alone (`cora`, the arm world: the grip
    /// point, hand and joint ports), or with `--world plane` the plane's ports
    /// and the robot's `cora.theta*` sensors. `cora` (robots/cora.toml) or a
    /// robot file.
    #[arg(long, value_name = "ROBOT")]
    pub(crate) robot: Option<String>,
}

/// The ports `--robot` makes: the arm alone (`--world cora` or no world), or the
/// plane's with the robot's joint sensors (`--world plane`), as `dfc run` opens
/// them, without opening a bus. `None` without `--robot` (and not `cora`).
fn robot_ports(world: Option<&str>, robot: Option<&str>) -> Option<Result<Ports, String>> {
    use dfc::robot::description::Robot;
    if robot.is_none() && world != Some("cora") {
        return None;
    }
    let name = robot.unwrap_or("cora");
    Some((|| {
        let r = Robot::open(name).map_err(|d| format!("robot file:\n{d}"))?;
        match world {
            None | Some("cora") => {
                let (sensors, motors) = dfc::world::cora::ports(&r);
                Ok(Ports {
                    name: "cora".to_owned(),
                    sensors,
                    motors,
                    arrays: Vec::new(),
                })
            }
            Some("plane") => {
                let mut p = dfc::world::ports_of("plane").map_err(|e| e.to_string())?;
                p.sensors.extend(dfc::robot::world::joint_sensors(&r));
                Ok(p)
            }
            Some(w) => Err(format!(
                "--robot checks against the arm alone (no --world, or --world cora) or the plane's racket through it (--world plane), not the {w} world"
            )),
        }
    })())
}

/// Simulated seconds the noise estimate of `--plan` assumes (`dfc run`'s
/// default duration).
const PLAN_DURATION: f64 = 10.0;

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
pub(crate) fn run(args: &CheckArgs) -> ExitCode {
    // The null world provides whatever the architecture declares: accepted, and
    // said in one line, so that a script checking "against the world it runs on"
    // works for every world.
    let world = args.world.as_deref().filter(|w| {
        if *w == "null" && args.robot.is_none() {
            eprintln!(
                "note: the null world offers exactly the ports the architecture declares; nothing more to check"
            );
        }
        *w != "null"
    });
    let world_ports = match robot_ports(args.world.as_deref(), args.robot.as_deref()) {
        Some(Ok(p)) => Some(p),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        None => match world.map(dfc::world::ports_of) {
            None => None,
            Some(Ok(p)) => Some(p),
            Some(Err(e)) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
    };
    let mut code = 0u8;
    for file in &args.files {
        // Robot description files (a [robot] table) have their own checks.
        if dfc::robot::description::is_robot_file(file) {
            let (_, diags) = dfc::robot::description::check_file(file);
            report(&diags, args.format);
            if diags.has_errors() && code == 0 {
                code = 1;
            }
            continue;
        }
        let ports = world_ports.as_ref().map(|p| compile::WorldPorts {
            name: &p.name,
            sensors: &p.sensors,
            motors: &p.motors,
            arrays: &p.arrays,
        });
        let (compiled, diags) = compile::check_file(file, ports);
        if compile::is_io_failure(&diags) {
            code = 2;
        } else if diags.has_errors() && code == 0 {
            code = 1;
        }
        let plan = compiled.as_ref().filter(|_| args.plan).map(|c| &c.plan);
        match args.format {
            Format::Human => {
                report(&diags, args.format);
                if let Some(p) = plan {
                    print_plan(&file.display().to_string(), p);
                }
            }
            // One JSON document per file, the plan summary inside it: stdout
            // is nothing but JSON.
            Format::Json => {
                let mut v = diags.to_json();
                if let Some(p) = plan {
                    v["plan"] = plan_json(p);
                }
                println!("{v}");
            }
        }
    }
    let _ = std::io::stdout().flush();
    ExitCode::from(code)
}

/// The plan summary of `--plan` for a person: counts, then the noise convention
/// and each noisy element's stationary s.d., then what noise may ignite.
fn print_plan(file: &str, p: &Plan) {
    let c = &p.couplings;
    println!(
        "{file}: {} nodes, {} fields ({} samples), {} readouts, {} timing systems, {} selects, {} sensors, {} motors; state {} values; {} couplings ({} node→node, {} node→field, {} field→node, {} field→field{}); dt = {} s",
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
        match c.projections.len() {
            0 => String::new(),
            n => format!(", {n} projections"),
        },
        p.dt
    );
    let noisy = noisy(p);
    if noisy.is_empty() {
        println!("{file}: noise: none (every run is the same; --seed changes nothing here)");
    } else {
        // Elements of one noise and s.d. together; names only for a few.
        let mut groups: Vec<NoiseGroup<'_>> = Vec::new();
        for &(kind, name, q, sd) in &noisy {
            match groups.iter_mut().find(|g| g.0 == q && g.1 == sd) {
                Some(g) => g.2.push((kind, name)),
                None => groups.push((q, sd, vec![(kind, name)])),
            }
        }
        let list: Vec<String> = groups
            .iter()
            .map(|(q, sd, els)| {
                let who = if els.len() <= 4 {
                    els.iter()
                        .map(|(k, n)| format!("{k} '{n}'"))
                        .collect::<Vec<_>>()
                        .join(", ")
                } else {
                    let nodes = els.iter().filter(|(k, _)| *k == "node").count();
                    format!("{nodes} nodes, {} fields", els.len() - nodes)
                };
                format!("noise {q} → s.d. {sd:.3} ({who})")
            })
            .collect();
        println!(
            "{file}: noise: `noise` q gives an activation of stationary s.d. q/√(2τ − dt) (Euler–Maruyama, see docs/runtime.md): {}",
            list.join("; ")
        );
    }
    for ig in noise::ignitions(p, PLAN_DURATION) {
        println!("{file}: warning: {}", ig.describe(PLAN_DURATION));
    }
}

/// Elements of one noise and stationary s.d.: (noise, s.d., [(kind, name)]).
type NoiseGroup<'a> = (f64, f64, Vec<(&'a str, &'a str)>);

/// Nodes and fields with noise: (kind, name, noise, stationary s.d.).
fn noisy(p: &Plan) -> Vec<(&'static str, &str, f64, f64)> {
    let nodes = p.nodes.iter().map(|n| ("node", n.name.as_str(), &n.dyn_));
    let fields = p.fields.iter().map(|f| ("field", f.name.as_str(), &f.dyn_));
    nodes
        .chain(fields)
        .filter(|(_, _, d)| d.noise > 0.0)
        .map(|(k, n, d)| (k, n, d.noise, noise::stationary_sd(d.noise, d.tau, p.dt)))
        .collect()
}

fn plan_json(p: &Plan) -> serde_json::Value {
    let c = &p.couplings;
    serde_json::json!({
        "nodes": p.nodes.len(),
        "fields": p.fields.len(),
        "field_samples": p.field_len,
        "readouts": p.readouts.len(),
        "timing_systems": p.timings.len(),
        "selects": p.selects.len(),
        "sensors": p.sensors.len(),
        "motors": p.motors.len(),
        "state": p.state_len(),
        "couplings": {
            "total": p.coupling_count(),
            "node_node": c.node_node.len(),
            "node_field": c.node_field.len(),
            "field_node": c.field_node.len(),
            "field_field": c.field_field.len(),
            "projections": c.projections.len(),
        },
        "dt": p.dt,
        "noise": noisy(p).iter().map(|(kind, name, q, sd)| serde_json::json!({
            "kind": kind, "name": name, "noise": q, "stationary_sd": sd,
        })).collect::<Vec<_>>(),
        "ignitions": noise::ignitions(p, PLAN_DURATION).iter().map(|ig| serde_json::json!({
            "name": ig.name, "field": ig.field, "rest": ig.rest, "threshold": ig.threshold,
            "sd": ig.sd, "expected": ig.expected, "duration": PLAN_DURATION,
        })).collect::<Vec<_>>(),
    })
}
