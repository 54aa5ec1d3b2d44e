//! The Foxglove WebSocket server of a live run: the trace's channels in the
//! compact encoding (protobuf, schema sent with the advertisement), the `events`
//! channel, the server's time, and the parameters capability.
//!
//! Publishing never waits: [`RawChannel::log_with_meta`] queues a message for
//! each subscribed client and drops the oldest when a client's queue is full
//! (the SDK's own policy), and nothing is encoded for a channel without
//! subscribers. A step is published at most every [`MIN_INTERVAL`] of wall
//! clock, so a run going flat out does not make thousands of messages a second
//! that no panel could show.
//!
//! Beside each field's `dfc.Field` channel (the samples of one step, for Raw
//! Messages and Plot), `/kymograph/FIELD` shows its recent history to Foxglove's
//! Image panel: a `foxglove.RawImage` of encoding `32FC1` (the activations as
//! they are; the panel's colour map and range choose the look), one row per
//! published step, the newest at the bottom, [`KYMOGRAPH_ROWS`] rows, sent at
//! most every [`KYMOGRAPH_INTERVAL`]. Rows are gathered only while someone
//! watches.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use foxglove::messages::{RawImage, Timestamp};
use foxglove::websocket::{
    AnyClient, Capability, GetParametersResponder, Parameter, ParameterHandler, ParameterType,
    ParameterValue, SetParametersResponder,
};
use foxglove::{
    Channel, ChannelBuilder, Context, Encode, PartialMetadata, RawChannel, Schema, WebSocketServer,
};

use super::reload::Command;
use crate::plan::Plan;
use crate::runtime::Simulation;
use crate::trace::proto;
use crate::trace::{ChannelKind, ChannelSource, ChannelSpec, EVENTS_TOPIC, Group};
use crate::world::World;

/// Shortest wall-clock time between two published steps (at most 200 a second).
pub const MIN_INTERVAL: Duration = Duration::from_millis(5);

/// Messages the Foxglove server queues per client before dropping the oldest
/// (the SDK's default is 1024: with kymograph images, tens of MB a client).
pub(crate) const BACKLOG: usize = 64;

/// Rows of a kymograph (published steps of history).
pub(crate) const KYMOGRAPH_ROWS: usize = 100;
/// Shortest wall-clock time between two kymograph images of one field.
pub(crate) const KYMOGRAPH_INTERVAL: Duration = Duration::from_millis(50);

/// The parameters as the viewer sees them (the worker writes, the server's
/// handler reads; the simulation never touches it).
pub(crate) type Board = Arc<Mutex<Vec<Parameter>>>;

/// A number as the protocol carries it (typed `float64`, so `5.0` stays a float).
pub(crate) fn parameter(name: &str, value: f64) -> Parameter {
    Parameter {
        name: name.to_string(),
        r#type: Some(ParameterType::Float64),
        value: Some(ParameterValue::Float64(value)),
    }
}

/// Answers the viewer's parameter requests: reads from the [`Board`], forwards
/// sets to the worker, which answers once the new value is checked and running.
struct Handler {
    board: Board,
    commands: std::sync::mpsc::Sender<Command>,
    /// `--live-read-only`: every set is refused.
    read_only: bool,
}

impl ParameterHandler for Handler {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        let board = self.board.lock().map(|b| b.clone()).unwrap_or_default();
        let list = if names.is_empty() {
            board
        } else {
            board
                .into_iter()
                .filter(|p| names.contains(&p.name))
                .collect()
        };
        responder.respond(list);
    }

    fn set(
        &self,
        _client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        if self.read_only {
            let names = parameters.into_iter().map(|p| p.name).collect();
            let _ = self.commands.send(Command::Refuse {
                why: "this run's parameters are read-only (dfc run --live-read-only)".into(),
                names,
                responder,
            });
            return;
        }
        let mut values = Vec::new();
        let mut refused = Vec::new();
        for p in parameters {
            match p.value {
                Some(ParameterValue::Float64(v)) => values.push((p.name, v)),
                Some(ParameterValue::Integer(v)) => values.push((p.name, v as f64)),
                _ => refused.push(p.name),
            }
        }
        let cmd = Command::Set {
            values,
            refused,
            responder,
        };
        // The worker has gone only when the run is over; the responder then
        // answers with an internal-error status as it is dropped.
        let _ = self.commands.send(cmd);
    }
}

/// One group's scalars: a message with a fixed layout filled in place.
struct Scalars {
    chan: Arc<RawChannel>,
    members: Vec<ChannelSource>,
    template: Vec<u8>,
    positions: Vec<usize>,
}

/// One field's samples.
struct Vector {
    chan: Arc<RawChannel>,
    offset: usize,
    len: usize,
    min: f64,
    max: f64,
}

/// One field's recent history as an image.
struct Kymograph {
    chan: Channel<RawImage>,
    name: String,
    offset: usize,
    len: usize,
    /// Up to [`KYMOGRAPH_ROWS`] rows of `len` samples, oldest first.
    rows: Vec<f32>,
    last: Option<Instant>,
}

impl Kymograph {
    fn publish(&mut self, t: f64, u: &[f64], now: Instant) {
        if !self.chan.has_sinks() {
            self.rows.clear();
            return;
        }
        let Some(row) = u.get(self.offset..self.offset + self.len) else {
            return;
        };
        if self.rows.len() >= KYMOGRAPH_ROWS * self.len {
            self.rows.drain(..self.len);
        }
        self.rows.extend(row.iter().map(|&x| x as f32));
        if self.last.is_some_and(|l| now - l < KYMOGRAPH_INTERVAL) {
            return;
        }
        self.last = Some(now);
        let data: Vec<u8> = self.rows.iter().flat_map(|x| x.to_le_bytes()).collect();
        let ns = log_time(t);
        let image = RawImage {
            timestamp: Some(Timestamp::new(
                (ns / 1_000_000_000) as u32,
                (ns % 1_000_000_000) as u32,
            )),
            frame_id: self.name.clone(),
            width: self.len as u32,
            height: (self.rows.len() / self.len.max(1)) as u32,
            encoding: "32FC1".into(),
            step: 4 * self.len as u32,
            data: foxglove::bytes::Bytes::from(data),
        };
        self.chan
            .log_with_meta(&image, PartialMetadata::with_log_time(ns));
    }
}

/// The data channels of one plan.
struct Layout {
    /// What the channels are (to tell whether a new plan needs new ones).
    specs: Vec<ChannelSpec>,
    scalars: Vec<Scalars>,
    vectors: Vec<Vector>,
    kymographs: Vec<Kymograph>,
}

impl Layout {
    fn close(&self) {
        for s in &self.scalars {
            s.chan.close();
        }
        for v in &self.vectors {
            v.chan.close();
        }
        for k in &self.kymographs {
            k.chan.close();
        }
    }
}

/// The channels of a plan run against a world (as `RunRecorder` records them):
/// the plan's, then the world's ground truth as `world.NAME`.
fn channels(plan: &Plan, truth: &[&str]) -> Vec<(ChannelSpec, ChannelSource)> {
    let mut v = ChannelSpec::for_plan(plan);
    for (j, name) in truth.iter().enumerate() {
        v.push((
            ChannelSpec::scalar(format!("world.{name}"), "", Group::World),
            ChannelSource::Truth(j),
        ));
    }
    v
}

fn build_layout(
    ctx: &Arc<Context>,
    list: Vec<(ChannelSpec, ChannelSource)>,
) -> Result<Layout, String> {
    let err = |e: foxglove::FoxgloveError| format!("live: cannot create a channel: {e}");
    let mut groups: Vec<(Group, Vec<(ChannelSpec, ChannelSource)>)> = Vec::new();
    let mut vectors = Vec::new();
    let mut kymographs = Vec::new();
    let specs = list.iter().map(|(s, _)| s.clone()).collect();
    for (spec, src) in list {
        match (spec.kind, src) {
            (ChannelKind::Vector { len, min, max }, ChannelSource::Field { offset, .. }) => {
                let descriptor = proto::file_descriptor_set(vec![proto::field_message()]);
                let chan = ChannelBuilder::new(spec.name.clone())
                    .message_encoding("protobuf")
                    .schema(Schema::new("dfc.Field", "protobuf", descriptor))
                    .add_metadata("group", spec.group.name())
                    .add_metadata("len", &len.to_string())
                    .add_metadata("min", &format!("{min:?}"))
                    .add_metadata("max", &format!("{max:?}"))
                    .context(ctx)
                    .build_raw()
                    .map_err(err)?;
                vectors.push(Vector {
                    chan,
                    offset,
                    len,
                    min,
                    max,
                });
                let raw = ChannelBuilder::new(format!("/kymograph/{}", spec.name))
                    .message_encoding(<RawImage as Encode>::get_message_encoding())
                    .schema(<RawImage as Encode>::get_schema())
                    .add_metadata("min", &format!("{min:?}"))
                    .add_metadata("max", &format!("{max:?}"))
                    .context(ctx)
                    .build_raw()
                    .map_err(err)?;
                kymographs.push(Kymograph {
                    chan: Channel::from_raw_channel(raw),
                    name: spec.name.clone(),
                    offset,
                    len,
                    rows: Vec::new(),
                    last: None,
                });
            }
            _ => match groups.iter_mut().find(|g| g.0 == spec.group) {
                Some(g) => g.1.push((spec, src)),
                None => groups.push((spec.group, vec![(spec, src)])),
            },
        }
    }
    let mut scalars = Vec::new();
    for (group, members) in groups {
        let msg = proto::group_message_name(group);
        let names: Vec<String> = members.iter().map(|(s, _)| s.name.clone()).collect();
        let descriptor = proto::file_descriptor_set(vec![proto::group_message(msg, &names)]);
        let meta = proto::group_meta(group, members.iter().map(|(s, _)| s));
        let chan = ChannelBuilder::new(proto::group_topic(group))
            .message_encoding("protobuf")
            .schema(Schema::new(format!("dfc.{msg}"), "protobuf", descriptor))
            .metadata(meta)
            .context(ctx)
            .build_raw()
            .map_err(err)?;
        let (template, positions) = proto::scalars_template(members.len());
        scalars.push(Scalars {
            chan,
            members: members.into_iter().map(|(_, s)| s).collect(),
            template,
            positions,
        });
    }
    Ok(Layout {
        specs,
        scalars,
        vectors,
        kymographs,
    })
}

/// A running server and the channels it serves.
pub(crate) struct Server {
    ctx: Arc<Context>,
    handle: Option<Arc<foxglove::WebSocketServerHandle>>,
    /// The door clients come in by (on the user's address).
    _gate: super::gate::Gate,
    layout: Layout,
    events: Arc<RawChannel>,
    /// `ws://HOST:PORT` as bound (the port chosen when 0 was asked for).
    url: String,
    last: Option<Instant>,
    truth: Vec<f64>,
    buf: Vec<u8>,
}

/// Split `HOST:PORT` (`PORT` alone means 127.0.0.1).
pub(crate) fn parse_addr(addr: &str) -> Result<(String, u16), String> {
    let (host, port) = match addr.rsplit_once(':') {
        Some((h, p)) => (h.trim_matches(['[', ']']).to_string(), p),
        None => ("127.0.0.1".to_string(), addr),
    };
    let port = port
        .parse::<u16>()
        .map_err(|_| format!("--live wants HOST:PORT (e.g. 127.0.0.1:8765), not `{addr}`"))?;
    if host.is_empty() {
        return Err(format!("--live wants HOST:PORT, not `{addr}`"));
    }
    Ok((host, port))
}

impl Server {
    /// Serve `plan` run against `world` on `addr`; parameter requests read
    /// `board` and go to `commands`.
    pub(crate) fn start(
        addr: &str,
        access: &super::Access,
        plan: &Plan,
        world: &dyn World,
        board: Board,
        commands: std::sync::mpsc::Sender<Command>,
    ) -> Result<Server, String> {
        let (host, port) = parse_addr(addr)?;
        let listener = std::net::TcpListener::bind((host.as_str(), port))
            .map_err(|e| format!("live: cannot serve on {addr}: {e}"))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("live: cannot serve on {addr}: {e}"))?;
        if !local.ip().is_loopback() {
            eprintln!(
                "live: warning: {} is not a loopback address: anyone who can reach it can watch this run{}",
                local.ip(),
                if access.read_only {
                    ""
                } else {
                    " and change its parameters (--live-read-only stops that)"
                }
            );
        }
        let ctx = Context::new();
        let layout = build_layout(&ctx, channels(plan, &world.truth_names()))?;
        let descriptor = proto::file_descriptor_set(vec![proto::event_message()]);
        let events = ChannelBuilder::new(EVENTS_TOPIC)
            .message_encoding("protobuf")
            .schema(Schema::new("dfc.Event", "protobuf", descriptor))
            .context(&ctx)
            .build_raw()
            .map_err(|e| format!("live: cannot create the events channel: {e}"))?;
        // The Foxglove server listens on loopback only; clients come in through
        // the gate (origins, the client cap, stalled clients, subprotocol names).
        let handle = WebSocketServer::new()
            .name(format!("dfc {}", plan.name))
            .bind("127.0.0.1", 0)
            .context(&ctx)
            .capabilities([Capability::Time])
            .message_backlog_size(BACKLOG)
            .parameter_handler(Arc::new(Handler {
                board,
                commands,
                read_only: access.read_only,
            }))
            .start_blocking()
            .map_err(|e| format!("live: cannot serve on {addr}: {e}"))?;
        let backend = std::net::SocketAddr::from(([127, 0, 0, 1], handle.port()));
        let handle = Arc::new(handle);
        let weak = Arc::downgrade(&handle);
        let notify: super::gate::Notify = Arc::new(move |m: &str| {
            if let Some(h) = weak.upgrade() {
                h.publish_status(foxglove::websocket::Status::warning(m.to_string()));
            }
        });
        let policy = super::gate::Policy {
            origins: access.origins.clone(),
            ..super::gate::Policy::default()
        };
        let gate = super::gate::Gate::start(listener, backend, policy, notify)
            .map_err(|e| format!("live: cannot serve on {addr}: {e}"))?;
        let url = format!("ws://{host}:{}", gate.addr().port());
        Ok(Server {
            ctx,
            handle: Some(handle),
            _gate: gate,
            layout,
            events,
            url,
            last: None,
            truth: vec![f64::NAN; world.truth_names().len()],
            buf: Vec::with_capacity(4096),
        })
    }

    /// `ws://HOST:PORT`.
    pub(crate) fn url(&self) -> &str {
        &self.url
    }

    /// A handle for the worker (parameter values and status messages).
    pub(crate) fn handle(&self) -> Option<Arc<foxglove::WebSocketServerHandle>> {
        self.handle.clone()
    }

    /// New channels when `plan`'s differ from those served (an edit that added
    /// or removed elements); the old ones are unadvertised.
    pub(crate) fn relayout(&mut self, plan: &Plan, truth: &[&str]) -> Result<(), String> {
        let list = channels(plan, truth);
        if list.len() == self.layout.specs.len()
            && list
                .iter()
                .zip(&self.layout.specs)
                .all(|((a, _), b)| a == b)
        {
            return Ok(());
        }
        let layout = build_layout(&self.ctx, list)?;
        self.layout.close();
        self.layout = layout;
        Ok(())
    }

    /// Publish the state of `sim` unless the last step was published less than
    /// [`MIN_INTERVAL`] ago (`force`: publish anyway, e.g. right after a swap).
    pub(crate) fn publish(&mut self, sim: &Simulation, world: &dyn World, force: bool) {
        let now = Instant::now();
        if !force && self.last.is_some_and(|l| now - l < MIN_INTERVAL) {
            return;
        }
        self.last = Some(now);
        let t = sim.time();
        let meta = || PartialMetadata::with_log_time(log_time(t));
        if let Some(h) = &self.handle {
            h.broadcast_time(log_time(t));
        }
        if !self.truth.is_empty() {
            world.truth(&mut self.truth);
        }
        for s in &mut self.layout.scalars {
            if !s.chan.has_sinks() {
                continue;
            }
            s.template[1..9].copy_from_slice(&t.to_le_bytes());
            for (src, &pos) in s.members.iter().zip(&s.positions) {
                let v = value(sim, *src, &self.truth);
                s.template[pos..pos + 4].copy_from_slice(&(v as f32).to_le_bytes());
            }
            s.chan.log_with_meta(&s.template, meta());
        }
        for v in &self.layout.vectors {
            if !v.chan.has_sinks() {
                continue;
            }
            self.buf.clear();
            let Some(u) = sim.field_activations().get(v.offset..v.offset + v.len) else {
                continue;
            };
            proto::encode_field(&mut self.buf, t, u, v.min, v.max);
            v.chan.log_with_meta(&self.buf, meta());
        }
        for k in &mut self.layout.kymographs {
            k.publish(t, sim.field_activations(), now);
        }
    }

    /// Publish an event on `events`, with a world event's typed form `data` (JSON;
    /// empty for none).
    pub(crate) fn event(&mut self, t: f64, source: &str, name: &str, detail: &str, data: &str) {
        self.buf.clear();
        proto::encode_event(&mut self.buf, t, source, name, detail, data);
        self.events
            .log_with_meta(&self.buf, PartialMetadata::with_log_time(log_time(t)));
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        // The worker holds the other handle and is gone by now (Session's drop
        // order); if not, the server stops when the process ends.
        if let Some(h) = self.handle.take()
            && let Ok(h) = Arc::try_unwrap(h)
        {
            drop(h.stop());
        }
    }
}

/// The value of a scalar channel in `sim` (NaN if the layout and the plan ever
/// disagree: a layout that could not be rebuilt after a swap).
fn value(sim: &Simulation, src: ChannelSource, truth: &[f64]) -> f64 {
    let at = |v: &[f64], j: usize| v.get(j).copied().unwrap_or(f64::NAN);
    match src {
        ChannelSource::Node(j) => at(sim.node_activations(), j.index()),
        ChannelSource::Readout(j) => at(sim.readouts(), j.index()),
        ChannelSource::Timing(i, var) if i.index() < sim.timings().len() => sim.timing_var(i, var),
        ChannelSource::Sensor(j) => at(sim.sensors(), j.index()),
        ChannelSource::Motor(j) => at(sim.motors(), j.index()),
        ChannelSource::Truth(j) => at(truth, j),
        ChannelSource::Timing(..) | ChannelSource::Field { .. } => f64::NAN,
    }
}

/// Simulated time as the protocol's nanoseconds.
fn log_time(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses() {
        assert_eq!(parse_addr("127.0.0.1:8765"), Ok(("127.0.0.1".into(), 8765)));
        assert_eq!(parse_addr("0"), Ok(("127.0.0.1".into(), 0)));
        assert_eq!(parse_addr("[::1]:9000"), Ok(("::1".into(), 9000)));
        assert!(parse_addr("host").is_err());
        assert!(parse_addr(":80").is_err());
        assert!(parse_addr("h:70000").is_err());
    }

    #[test]
    fn parameters_are_typed_floats() {
        let p = parameter("node.task.h", -5.0);
        let json = serde_json::to_value(&p).expect("serializes");
        assert_eq!(json["name"], "node.task.h");
        assert_eq!(json["type"], "float64");
        assert_eq!(json["value"], -5.0);
    }
}
