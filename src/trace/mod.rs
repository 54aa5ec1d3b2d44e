//! Traces: what a run records, and reading it back.
//!
//! A trace is an [MCAP](https://mcap.dev) file with one channel (topic) per recorded
//! element — node, field, port, timing variable, readout, world value — plus an
//! `events` channel for the world's events and metadata records saying how to
//! reproduce the run (architecture texts and their FNV-1a hash, dfc version, seed,
//! dt, world, scenario, command line).
//!
//! Encodings ([`Encoding`]):
//! - **JSON** (default): each channel has a JSON Schema and JSON messages, so
//!   Foxglove opens the file as it is. A scalar message is `{"t": 0.34, "value": 1.2}`,
//!   a field (vector) message `{"t": 0.34, "values": [..], "min": 0.0, "max": 1.0}`
//!   (`min`/`max` the metric range of the dimension, samples evenly spaced). A
//!   non-finite value is written as `null` and read back as NaN.
//! - **Binary** (compact): protobuf messages with their schema in the file (a
//!   serialized `FileDescriptorSet`, schema encoding `protobuf`), so Foxglove and the
//!   official MCAP readers decode it too — see the `proto` module for the messages.
//!   Each field is a `dfc.Field` channel; the scalars of each group (nodes, ports,
//!   timing variables, readouts, world values) share one message per step
//!   (`/nodes`, `/sensors`, `/motors`, …), which keeps recording cheap. Values are `f32` (~7
//!   significant digits; compare with a matching `--rtol`), times `f64`. Files of the
//!   earlier compact encoding (`dfc.f32le`, no schema) are still read.
//!
//! A thread of the recorder's own compresses and writes while the run goes
//! (`writer`). JSON chunks are zstd-compressed; compact ones are not by default
//! (its noisy `f32` samples shrink only 1.2-1.5×, at the cost of a second
//! simulation's worth of CPU; see [`Compression`]).
//! The recorder finishes a chunk (and flushes the file)
//! every [`Options::flush_every`] recorded steps, so a run killed outright leaves
//! every chunk the writer had finished readable (it may lose what was still queued
//! for the writer, at most 0.5 MiB) (`dfc run` finishes the file properly on SIGINT
//! and SIGTERM); [`Trace::open`] reads a file that was
//! cut short (no summary or footer) up to the last complete record and reports it
//! through [`Trace::truncated`].

use std::collections::BTreeMap;

pub mod diff;
pub mod events;
mod glob;
pub mod layout;
pub(crate) mod proto;
mod read;
mod record;
mod run;
mod writer;

pub use glob::Selector;
pub use read::{ChannelData, MAX_CHUNK_BYTES, ReadOptions, Trace, TruncationInfo};
pub use record::Recorder;
pub use run::RunRecorder;

use crate::plan::{
    ElementKind, FieldId, MotorId, NodeId, Plan, ReadoutId, SensorId, TimingId, TimingVar,
};

/// Topic of the events channel.
pub const EVENTS_TOPIC: &str = "events";
/// `source` of the events a live run records (`dfc run --live --watch`:
/// `parameter-set`, `architecture-swapped`); `dfc diff` compares them apart
/// from the world's.
pub const LIVE_SOURCE: &str = "live";
/// Message encoding of the earlier compact encoding (`f64` time, `f32` values,
/// little-endian, no schema), still read; [`Encoding::Binary`] now writes protobuf.
pub const BINARY_ENCODING: &str = "dfc.f32le";

/// What a channel carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChannelKind {
    /// One number per step.
    Scalar,
    /// A field: `len` samples per step over the metric range `min..=max`.
    Vector {
        /// Number of samples.
        len: usize,
        /// Metric value of sample 0.
        min: f64,
        /// Metric value of the last sample.
        max: f64,
    },
}

impl ChannelKind {
    /// Number of values per step.
    pub fn len(&self) -> usize {
        match self {
            ChannelKind::Scalar => 1,
            ChannelKind::Vector { len, .. } => *len,
        }
    }

    /// Whether a step carries no value (a zero-length vector).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Metric position of sample `i` (0 for a scalar).
    pub fn position(&self, i: usize) -> f64 {
        match *self {
            ChannelKind::Scalar => 0.0,
            ChannelKind::Vector { len, min, max } => {
                if len < 2 {
                    min
                } else {
                    min + (max - min) * i as f64 / (len - 1) as f64
                }
            }
        }
    }
}

/// What a channel records (decides events and plot layout): an element of the
/// architecture, by its [`ElementKind`], or a value of the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// An element: a node's or field's activation, a readout, a timing
    /// variable, a sensor or motor port.
    Element(ElementKind),
    /// A world value (ground truth, diagnostics).
    World,
}

impl Group {
    /// A node's activation.
    pub const NODE: Group = Group::Element(ElementKind::Node);
    /// A field's activation.
    pub const FIELD: Group = Group::Element(ElementKind::Field);

    /// Name stored in the channel metadata (the element kind's name, or `world`).
    pub fn name(self) -> &'static str {
        match self {
            Group::Element(k) => k.name(),
            Group::World => "world",
        }
    }

    /// Inverse of [`Group::name`]; traces written before sensors and motors were
    /// told apart say `port`, read as a sensor.
    pub fn from_name(s: &str) -> Option<Group> {
        match s {
            "world" => Some(Group::World),
            "port" => Some(Group::Element(ElementKind::Sensor)),
            other => ElementKind::from_name(other).map(Group::Element),
        }
    }

    /// Whether it is a sensor or motor port.
    pub fn is_port(self) -> bool {
        matches!(
            self,
            Group::Element(ElementKind::Sensor | ElementKind::Motor)
        )
    }
}

/// One recorded channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// Element name, e.g. `mtc.int`, `perc.field`, `ball.catch_point`, `timer.x`.
    pub name: String,
    /// Scalar or vector.
    pub kind: ChannelKind,
    /// Unit of the values (`"1"` for activations).
    pub unit: String,
    /// What the channel records.
    pub group: Group,
    /// A field's dimension (name and unit), when known: what its samples are
    /// positions in, for axes and event positions. Traces written before it was
    /// recorded have none.
    pub axis: Option<Axis>,
    /// A field over several axes: each axis's dimension and sampling, in the
    /// field's row-major order (empty for 1-D fields and older traces).
    pub grid: Vec<GridAxis>,
}

/// One axis of a field channel over several axes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GridAxis {
    /// The dimension's name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Position of sample 0.
    pub min: f64,
    /// Position of the last sample.
    pub max: f64,
    /// Number of samples.
    pub samples: usize,
}

impl GridAxis {
    /// Position of sample `i`.
    pub fn position(&self, i: usize) -> f64 {
        self.min + (self.max - self.min) * i as f64 / (self.samples.max(2) - 1) as f64
    }
}

/// The dimension a field channel spans.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    /// The dimension's name (`hue`).
    pub name: String,
    /// Its unit (`deg`; empty or `1` when it has none).
    pub unit: String,
}

impl Axis {
    /// `hue [deg]`, or `hue` without a unit.
    pub fn label(&self) -> String {
        match self.unit.as_str() {
            "" | "1" => self.name.clone(),
            u => format!("{} [{u}]", self.name),
        }
    }
    /// ` deg` after a position, or nothing without a unit.
    pub fn suffix(&self) -> String {
        match self.unit.as_str() {
            "" | "1" => String::new(),
            u => format!(" {u}"),
        }
    }
}

impl ChannelSpec {
    /// A scalar channel.
    pub fn scalar(name: impl Into<String>, unit: impl Into<String>, group: Group) -> Self {
        Self {
            name: name.into(),
            kind: ChannelKind::Scalar,
            unit: unit.into(),
            group,
            axis: None,
            grid: Vec::new(),
        }
    }

    /// A field channel of `len` samples over `min..=max`.
    pub fn vector(name: impl Into<String>, len: usize, min: f64, max: f64) -> Self {
        Self {
            name: name.into(),
            kind: ChannelKind::Vector { len, min, max },
            unit: "1".into(),
            group: Group::FIELD,
            axis: None,
            grid: Vec::new(),
        }
    }

    /// The same channel over dimension `name` in `unit`.
    pub fn with_axis(self, name: impl Into<String>, unit: impl Into<String>) -> Self {
        Self {
            axis: Some(Axis {
                name: name.into(),
                unit: unit.into(),
            }),
            ..self
        }
    }

    /// The channels of a plan with, for each, where its value lives
    /// ([`ChannelSource`]), in this order (the order of the indices the
    /// recorder's value callback receives):
    /// 1. each node's activation `u` (`plan.nodes`),
    /// 2. each field's activation (`plan.fields`, one vector channel each),
    /// 3. each readout (`plan.readouts`),
    /// 4. each timing system's variables, [`TimingVar::ALL`] order, named
    ///    `NAME.x`, `NAME.y`, `NAME.x_init`, `NAME.x_target`, `NAME.x_post`,
    ///    `NAME.half_cycle`,
    /// 5. each sensor port (`plan.sensors`), then each motor port (`plan.motors`).
    pub fn for_plan(plan: &Plan) -> Vec<(ChannelSpec, ChannelSource)> {
        let mut v = Vec::new();
        for (i, n) in plan.nodes.iter().enumerate() {
            v.push((
                ChannelSpec::scalar(&n.name, "1", Group::NODE),
                ChannelSource::Node(NodeId::new(i)),
            ));
        }
        for (i, f) in plan.fields.iter().enumerate() {
            // A field over several axes is one vector of its samples in the
            // plan's row-major order, indexed by sample.
            let spec = match f.axes.as_slice() {
                [d] => ChannelSpec::vector(&f.name, d.samples, d.min, d.max)
                    .with_axis(&d.name, &d.unit),
                axes => {
                    let names: Vec<&str> = axes.iter().map(|d| d.name.as_str()).collect();
                    ChannelSpec {
                        grid: axes
                            .iter()
                            .map(|d| GridAxis {
                                name: d.name.clone(),
                                unit: d.unit.clone(),
                                min: d.min,
                                max: d.max,
                                samples: d.samples,
                            })
                            .collect(),
                        ..ChannelSpec::vector(&f.name, f.len(), 0.0, (f.len() - 1) as f64)
                            .with_axis(names.join("×"), "sample")
                    }
                }
            };
            v.push((
                spec,
                ChannelSource::Field {
                    index: FieldId::new(i),
                    offset: f.offset,
                    len: f.len(),
                },
            ));
        }
        for (i, r) in plan.readouts.iter().enumerate() {
            let unit = plan
                .fields
                .get(r.field.index())
                .and_then(|f| f.axes.get(r.axis))
                .map(|d| d.unit.clone())
                .unwrap_or_default();
            v.push((
                ChannelSpec::scalar(&r.name, unit, Group::Element(ElementKind::Readout)),
                ChannelSource::Readout(ReadoutId::new(i)),
            ));
        }
        for (i, t) in plan.timings.iter().enumerate() {
            for var in TimingVar::ALL {
                let unit = if var == TimingVar::HalfCycle { "s" } else { "" };
                v.push((
                    ChannelSpec::scalar(
                        format!("{}.{}", t.name, var.name()),
                        unit,
                        Group::Element(ElementKind::Timing),
                    ),
                    ChannelSource::Timing(TimingId::new(i), var),
                ));
            }
        }
        for (i, s) in plan.sensors.iter().enumerate() {
            v.push((
                ChannelSpec::scalar(&s.name, &s.unit, Group::Element(ElementKind::Sensor)),
                ChannelSource::Sensor(SensorId::new(i)),
            ));
        }
        for (i, m) in plan.motors.iter().enumerate() {
            v.push((
                ChannelSpec::scalar(&m.name, &m.unit, Group::Element(ElementKind::Motor)),
                ChannelSource::Motor(MotorId::new(i)),
            ));
        }
        v
    }
}

/// Where the value of a plan's channel lives in the runtime (what
/// [`ChannelSpec::for_plan`] pairs with each channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelSource {
    /// Activation `u` of a node.
    Node(NodeId),
    /// Activation of a field: `len` samples from `offset` in the field state
    /// vector (`plan.fields[index].offset`).
    Field {
        /// The field.
        index: FieldId,
        /// Offset of sample 0 in the field state.
        offset: usize,
        /// Number of samples.
        len: usize,
    },
    /// A readout.
    Readout(ReadoutId),
    /// A variable of a timing system.
    Timing(TimingId, TimingVar),
    /// A sensor port (the value the architecture read this step).
    Sensor(SensorId),
    /// A motor port (the command sent this step).
    Motor(MotorId),
    /// Entry `i` of the world's [`truth`](crate::world::World::truth) (ball
    /// position, joint angles): what happened, beside what was sensed.
    Truth(usize),
}

/// How a trace says how to reproduce itself.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Metadata {
    /// dfc version that wrote the trace.
    pub dfc_version: String,
    /// Architecture name.
    pub architecture: String,
    /// Source files (path, text), entry file first.
    pub sources: Vec<(String, String)>,
    /// FNV-1a hash of the sources ([`Plan::source_hash`]).
    pub source_hash: u64,
    /// Noise seed.
    pub seed: Option<u64>,
    /// Integration step, s.
    pub dt: f64,
    /// World name.
    pub world: String,
    /// Scenario name (or empty).
    pub scenario: String,
    /// Command line, one argument per element.
    pub command_line: Vec<String>,
}

impl Metadata {
    /// Metadata of a run of `plan`: version, sources, hash and dt filled in; world,
    /// scenario, seed and command line left for the caller.
    pub fn for_plan(plan: &Plan) -> Self {
        Self {
            dfc_version: env!("CARGO_PKG_VERSION").to_string(),
            architecture: plan.name.clone(),
            sources: plan
                .sources
                .iter()
                .map(|s| (s.path.clone(), s.text.clone()))
                .collect(),
            source_hash: plan.source_hash(),
            seed: None,
            dt: plan.dt,
            world: String::new(),
            scenario: String::new(),
            command_line: std::env::args().collect(),
        }
    }

    /// The `dfc` MCAP metadata record (everything but the source texts).
    fn to_record(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("dfc_version".into(), self.dfc_version.clone());
        m.insert("architecture".into(), self.architecture.clone());
        m.insert("source_hash".into(), format!("{:016x}", self.source_hash));
        let paths: Vec<&str> = self.sources.iter().map(|(p, _)| p.as_str()).collect();
        m.insert(
            "sources".into(),
            serde_json::to_string(&paths).unwrap_or_default(),
        );
        if let Some(seed) = self.seed {
            m.insert("seed".into(), seed.to_string());
        }
        m.insert("dt".into(), format!("{:?}", self.dt));
        m.insert("world".into(), self.world.clone());
        m.insert("scenario".into(), self.scenario.clone());
        m.insert(
            "command_line".into(),
            serde_json::to_string(&self.command_line).unwrap_or_default(),
        );
        m
    }

    fn from_records(main: &BTreeMap<String, String>, texts: &BTreeMap<String, String>) -> Self {
        let get = |k: &str| main.get(k).cloned().unwrap_or_default();
        let paths: Vec<String> = serde_json::from_str(&get("sources")).unwrap_or_default();
        Self {
            dfc_version: get("dfc_version"),
            architecture: get("architecture"),
            sources: paths
                .into_iter()
                .map(|p| {
                    let text = texts.get(&p).cloned().unwrap_or_default();
                    (p, text)
                })
                .collect(),
            source_hash: u64::from_str_radix(&get("source_hash"), 16).unwrap_or(0),
            seed: main.get("seed").and_then(|s| s.parse().ok()),
            dt: get("dt").parse().unwrap_or(f64::NAN),
            world: get("world"),
            scenario: get("scenario"),
            command_line: serde_json::from_str(&get("command_line")).unwrap_or_default(),
        }
    }
}

/// Name of the main metadata record.
const META_RECORD: &str = "dfc";
/// Name of the metadata record holding the source texts (path → text).
const SOURCES_RECORD: &str = "dfc.sources";

/// Message encoding of the recorded channels. The library's default is JSON, whose
/// `f64` values read back exactly (the golden tests rely on it); `dfc run` records
/// the compact encoding unless told otherwise, being ten times cheaper to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// JSON Schema + JSON messages (Foxglove-readable).
    #[default]
    Json,
    /// Compact: protobuf with the schema in the file (Foxglove-readable too);
    /// `f32` values, scalars grouped into one message per group and step.
    Binary,
}

/// How a trace's chunks are compressed. Foxglove and the official MCAP readers
/// read all three.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Chunks as they are: the compact encoding's noisy `f32` samples hardly
    /// compress (catching: 3.6 kB a step, 2.9 kB with LZ4), and compressing them
    /// costs the writer about as much as the step itself.
    Uncompressed,
    /// LZ4 (fast; little gain on noisy samples).
    Lz4,
    /// zstd, level 1 (the smallest files; JSON's default).
    Zstd,
}

impl Compression {
    /// What an encoding gets unless told otherwise: JSON zstd (its text shrinks
    /// 3x), compact none (docs/runtime.md, "Traces").
    pub fn default_for(encoding: Encoding) -> Self {
        match encoding {
            Encoding::Json => Compression::Zstd,
            Encoding::Binary => Compression::Uncompressed,
        }
    }
}

/// Recording options.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Record only channels whose name matches one of these globs (`*`, `?`);
    /// everything when empty.
    pub select: Vec<String>,
    /// Message encoding.
    pub encoding: Encoding,
    /// Chunk compression; `None`: [`Compression::default_for`] the encoding.
    pub compression: Option<Compression>,
    /// Record every k-th call of [`Recorder::record`] (1: every step).
    pub every: u32,
    /// Finish the current chunk and flush the file every this many recorded steps
    /// (what a crash can lose at most).
    pub flush_every: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            select: Vec::new(),
            encoding: Encoding::Json,
            compression: None,
            every: 1,
            flush_every: 50,
        }
    }
}

/// One event of a trace: a world's event as recorded, or one derived from the
/// channels by [`events::extract`].
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// `world` for world events, else the element's name.
    pub source: String,
    /// `on`, `off`, `peak`, `peak-moved`, `peak-lost` or the world's event name.
    pub name: String,
    /// Peak position for field events (metric).
    pub at: Option<f64>,
    /// Free-form detail.
    pub detail: String,
    /// A world event's typed form, when the trace recorded it.
    pub world: Option<crate::world::EventKind>,
}

/// Trace errors: I/O, a malformed file, misuse of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// File could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The MCAP layer failed.
    #[error("{path}: {message}")]
    Mcap {
        /// File.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Not a dfc trace, or a malformed one.
    #[error("{path}: {message}")]
    Format {
        /// File.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A value callback returned the wrong number of values.
    #[error("channel {channel}: expected {expected} values, got {got}")]
    Length {
        /// Channel name.
        channel: String,
        /// Declared length.
        expected: usize,
        /// Delivered length.
        got: usize,
    },
}
