//! Worlds: what the architecture senses and moves.
//!
//! A [`World`] is a small trait in three verbs — [`sense`](World::sense),
//! [`act`](World::act), [`advance`](World::advance) — so that a simulated world, a
//! replayed trace and a robot link are swaps of one value. A world declares its
//! sensor and motor ports with units; the binding against an architecture's declared
//! ports is checked before the first step (see `runtime::bind`).
//!
//! Ports are plain `f64` slices in the order the world declared them, so the runtime
//! can copy them without allocating. A sensor that has no fresh reading this step
//! writes `NaN`; the runtime's stale-sensor policy decides what happens next (hold
//! the last value for a bounded number of steps, then stop with an error).

pub mod event;
pub mod files;
pub mod null;
pub mod registry;

use std::fmt;
use std::sync::Arc;

pub use crate::plan::{ArrayPortDecl, PortDecl};
pub use event::{EventKind, WorldEvent};

/// One table per world for a list of ports (or of truth values): each entry's
/// index constant, the count, and the declarations in table order are generated
/// from it, so the index a world writes, the name the architecture binds and their
/// order cannot disagree (as `diag.rs`'s table does for codes).
///
/// ```ignore
/// port_table! {
///     /// Sensor ports.
///     sensors, N_SENSORS, SENSOR_NAMES {
///         /// Hitting point x, m.
///         X_HP = "ball.x_hp", "m", "predicted hitting point (4.10)";
///     }
/// }
/// ```
macro_rules! port_table {
    ($(#[$m:meta])* $decls:ident, $count:ident, $names:ident {
        $($(#[$doc:meta])* $idx:ident = $port:literal, $unit:literal, $text:literal;)*
    }) => {
        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum $decls { $($idx),* }
        $($(#[$doc])* pub const $idx: usize = $decls::$idx as usize;)*
        /// How many entries the table has.
        pub const $count: usize = [$($port),*].len();
        /// The names, in table order.
        pub const $names: [&str; $count] = [$($port),*];
        $(#[$m])*
        pub fn $decls() -> Vec<$crate::plan::PortDecl> {
            vec![$($crate::plan::PortDecl::new($port, $unit, $text)),*]
        }
    };
}

pub mod catching;
pub mod cora;
pub mod plane;

/// A world failed in a way the run cannot continue from: what kind of failure, a
/// sentence saying what went wrong, and the error underneath when there is one
/// ([`std::error::Error::source`]: an I/O error, a TOML error, the robot link's).
#[derive(Debug, Clone)]
pub struct WorldError {
    kind: WorldErrorKind,
    message: String,
    source: Option<Arc<dyn std::error::Error + Send + Sync>>,
}

/// What kind of failure a [`WorldError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum WorldErrorKind {
    /// A world, robot or scenario file that cannot be read, does not parse, or
    /// holds values the world refuses.
    Config,
    /// A world or scenario that does not exist.
    Unknown,
    /// The world was used wrongly: a time step it cannot take, a command line
    /// combination it does not support.
    Usage,
    /// The robot link failed (start-up, a module fault, a frame never answered).
    Link,
    /// The world itself failed while it ran (an exception in a world written in
    /// Python, a simulation that broke down).
    Failed,
    /// A real-time deadline passed (a robot's control period overran): the driver
    /// counts the step as a missed deadline, so the run's summary agrees with the
    /// error.
    Deadline,
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for WorldError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// Errors are equal when their kinds and messages are (sources are not compared).
impl PartialEq for WorldError {
    fn eq(&self, other: &Self) -> bool {
        self.kind == other.kind && self.message == other.message
    }
}

impl WorldError {
    /// An error of `kind` saying `message`.
    pub fn new(kind: WorldErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
            source: None,
        }
    }
    /// A bad world, robot or scenario file ([`WorldErrorKind::Config`]).
    pub fn config(message: impl Into<String>) -> Self {
        Self::new(WorldErrorKind::Config, message)
    }
    /// A world or scenario that does not exist ([`WorldErrorKind::Unknown`]).
    pub fn unknown(message: impl Into<String>) -> Self {
        Self::new(WorldErrorKind::Unknown, message)
    }
    /// The world used wrongly ([`WorldErrorKind::Usage`]).
    pub fn usage(message: impl Into<String>) -> Self {
        Self::new(WorldErrorKind::Usage, message)
    }
    /// The world failed while it ran ([`WorldErrorKind::Failed`]).
    pub fn failed(message: impl Into<String>) -> Self {
        Self::new(WorldErrorKind::Failed, message)
    }
    /// The robot link failed ([`WorldErrorKind::Link`]).
    pub fn link(message: impl Into<String>) -> Self {
        Self::new(WorldErrorKind::Link, message)
    }
    /// The same error with `source` as the error underneath it.
    pub fn with_source(self, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self {
            source: Some(Arc::new(source)),
            ..self
        }
    }
    /// The same error, marked as a missed real-time deadline.
    pub fn deadline(self) -> Self {
        Self {
            kind: WorldErrorKind::Deadline,
            ..self
        }
    }
    /// What kind of failure this is.
    pub fn kind(&self) -> WorldErrorKind {
        self.kind
    }
    /// The sentence, without the source's.
    pub fn message(&self) -> &str {
        &self.message
    }
    /// A real-time deadline passed ([`WorldErrorKind::Deadline`]).
    pub fn missed_deadline(&self) -> bool {
        self.kind == WorldErrorKind::Deadline
    }
}

/// A world or robot the runtime drives in lock-step (simulation) or in real time
/// (hardware).
///
/// Call order per step: `sense` → (integrate) → `act` → `advance(dt)`.
pub trait World {
    /// Name used on the command line (`--world NAME`).
    fn name(&self) -> &str;
    /// Sensor ports, in the order `sense` writes them.
    fn sensors(&self) -> &[PortDecl];
    /// Motor ports, in the order `act` reads them.
    fn motors(&self) -> &[PortDecl];
    /// Write the current sensor values into `out` (`out.len() == sensors().len()`);
    /// `NaN` where a sensor has no reading.
    fn sense(&mut self, out: &mut [f64]);
    /// Array sensor ports (a pattern over one or two dimensions each), in the
    /// order [`World::sense_array`] numbers them. None by default.
    fn arrays(&self) -> &[ArrayPortDecl] {
        &[]
    }
    /// The current pattern of array port `port` (its declared grid, row-major),
    /// called after [`World::sense`] each step. The runtime copies it into a
    /// buffer of its own and stops the run, naming the port and the step, when
    /// its length is not the grid's or a value is not finite. Must not
    /// allocate; the default (no array ports) delivers nothing.
    fn sense_array(&mut self, port: usize) -> &[f64] {
        let _ = port;
        &[]
    }
    /// Accept motor commands (`motors.len() == motors().len()`).
    fn act(&mut self, motors: &[f64]);
    /// Advance world time by `dt` seconds.
    fn advance(&mut self, dt: f64) -> Result<(), WorldError>;
    /// Current world time, s.
    fn time(&self) -> f64;
    /// How long the scenario takes to play out, s, when it says (`dfc run`
    /// runs this long unless told `--duration`).
    fn duration(&self) -> Option<f64> {
        None
    }
    /// The run ends early (an error, an interruption): bring the world to rest —
    /// a robot halts its motors — and say what was done. Called at most once; the
    /// default does nothing.
    fn stop(&mut self) -> Option<String> {
        None
    }
    /// Move the events that happened since the last call into `out`.
    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        let _ = out;
    }
    /// Names of the ground-truth or diagnostic values worth recording beside the
    /// ports (ball position, joint angles), in the order [`World::truth`] writes
    /// them; asked once, when a recording starts. Empty by default.
    fn truth_names(&self) -> Vec<&'static str> {
        Vec::new()
    }
    /// Write the current ground-truth values into `out` (`out.len() ==
    /// truth_names().len()`); called on recorded steps, so it must not allocate.
    fn truth(&self, out: &mut [f64]) {
        let _ = out;
    }
}

/// A world's name and the ports it offers, as `dfc check --world NAME` checks an
/// architecture against them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ports {
    /// World name.
    pub name: String,
    /// Sensors it provides.
    pub sensors: Vec<PortDecl>,
    /// Motors it accepts.
    pub motors: Vec<PortDecl>,
    /// Array sensors it provides.
    pub arrays: Vec<ArrayPortDecl>,
}

/// The ports of a known world, by name, for `dfc check --world NAME`. Opens the
/// world through [`registry`], so every world it knows can be checked against;
/// the arm's (`cora`) without opening its bus.
pub fn ports_of(name: &str) -> Result<Ports, WorldError> {
    if name == "null" {
        // The null world provides whatever the architecture declares.
        return Err(WorldError::usage(
            "the null world offers exactly the ports an architecture declares; there is nothing to check",
        ));
    }
    if name == "cora" {
        // The arm's ports, without opening its bus (start-up homes the arm).
        let robot = crate::robot::description::Robot::open("cora")
            .map_err(|d| WorldError::config(format!("robot file:\n{d}")))?;
        let (sensors, motors) = cora::ports(&robot);
        return Ok(Ports {
            name: name.to_string(),
            sensors,
            motors,
            arrays: Vec::new(),
        });
    }
    let w = registry::open(
        name,
        &registry::WorldArgs::default(),
        &crate::plan::Plan::default(),
    )?;
    Ok(Ports {
        name: name.to_string(),
        sensors: w.sensors().to_vec(),
        motors: w.motors().to_vec(),
        arrays: w.arrays().to_vec(),
    })
}
