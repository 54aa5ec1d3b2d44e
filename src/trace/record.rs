//! The recorder: writes a trace while a run goes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;

use super::proto;
use super::writer::{WriterThread, mcap_err};
use super::{
    ChannelKind, ChannelSpec, Compression, EVENTS_TOPIC, Encoding, Group, META_RECORD, Metadata,
    Options, SOURCES_RECORD, Selector, TraceError,
};

const SCALAR_SCHEMA: &str = r#"{"title":"dfc scalar","type":"object","properties":{"t":{"type":"number","description":"time, s"},"value":{"type":"number"}},"required":["t","value"]}"#;
const VECTOR_SCHEMA: &str = r#"{"title":"dfc field","type":"object","properties":{"t":{"type":"number","description":"time, s"},"values":{"type":"array","items":{"type":"number"}},"min":{"type":"number","description":"metric position of the first sample"},"max":{"type":"number","description":"metric position of the last sample"}},"required":["t","values"]}"#;
const EVENT_SCHEMA: &str = r#"{"title":"dfc event","type":"object","properties":{"t":{"type":"number","description":"time, s"},"source":{"type":"string"},"event":{"type":"string"},"detail":{"type":"string"}},"required":["t","source","event"]}"#;

/// One MCAP channel being written.
struct Slot {
    /// MCAP channel id.
    id: u16,
    sequence: u32,
    body: Body,
}

enum Body {
    /// JSON: one element (`index` into the caller's channel list).
    Json { index: usize, spec: ChannelSpec },
    /// Protobuf `dfc.Field`: one vector element.
    PbVector {
        index: usize,
        spec: ChannelSpec,
        min: f64,
        max: f64,
    },
    /// Protobuf group message: every selected scalar of one [`Group`], `members`
    /// `(index, name, position of its 4 value bytes in template)`; `template` is
    /// the encoded message with the tags in place, so a step only writes values.
    PbScalars {
        members: Vec<(usize, String, usize)>,
        template: Vec<u8>,
    },
}

/// Writes one MCAP trace. Call [`record`](Recorder::record) once per step,
/// [`event`](Recorder::event) for world events, then [`finish`](Recorder::finish).
/// Dropping a recorder without `finish` also completes the file (best effort).
/// The recorder encodes; a thread of its own compresses and writes (see
/// `trace::writer`).
pub struct Recorder {
    out: WriterThread,
    slots: Vec<Slot>,
    events_id: u16,
    event_seq: u32,
    /// Events as protobuf `dfc.Event` (compact encoding) rather than JSON.
    pb_events: bool,
    options: Options,
    calls: u64,
    recorded: u64,
}

fn log_time(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// Append a JSON number (`null` when not finite) without allocating.
fn push_num(buf: &mut Vec<u8>, x: f64) {
    // Writing into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *buf, &x);
}

/// Metadata of one element's channel, in either encoding: its group and unit,
/// and its kind (a vector's length and metric range too).
fn channel_meta(spec: &ChannelSpec) -> BTreeMap<String, String> {
    let mut meta = BTreeMap::new();
    meta.insert("group".to_string(), spec.group.name().to_string());
    meta.insert("unit".to_string(), spec.unit.clone());
    match spec.kind {
        ChannelKind::Scalar => {
            meta.insert("kind".into(), "scalar".into());
        }
        ChannelKind::Vector { len, min, max } => {
            meta.insert("kind".into(), "vector".into());
            meta.insert("len".into(), len.to_string());
            meta.insert("min".into(), format!("{min:?}"));
            meta.insert("max".into(), format!("{max:?}"));
        }
    }
    if let Some(a) = &spec.axis {
        meta.insert("dimension".into(), a.name.clone());
        meta.insert("dimension_unit".into(), a.unit.clone());
    }
    if !spec.grid.is_empty() {
        meta.insert(
            "grid".into(),
            serde_json::to_string(&spec.grid).unwrap_or_default(),
        );
    }
    meta
}

/// `v` if it has the channel's length.
fn checked<'a>(v: &'a [f64], spec: &ChannelSpec) -> Result<&'a [f64], TraceError> {
    let expected = spec.kind.len();
    if v.len() == expected {
        Ok(v)
    } else {
        Err(TraceError::Length {
            channel: spec.name.clone(),
            expected,
            got: v.len(),
        })
    }
}

impl Recorder {
    /// Create `path` and write the metadata and channel declarations. Channels not
    /// selected by `options.select` are left out (their index is never asked for).
    pub fn create(
        path: &Path,
        metadata: &Metadata,
        channels: Vec<ChannelSpec>,
        options: Options,
    ) -> Result<Recorder, TraceError> {
        let p = path.display().to_string();
        let file = File::create(path).map_err(|e| TraceError::Io {
            path: p.clone(),
            source: e,
        })?;
        let compression = options
            .compression
            .unwrap_or(Compression::default_for(options.encoding));
        // Compression runs on the writer thread (`trace::writer`); zstd's own
        // worker threads would only add locking on two cores.
        let (compression, level) = match compression {
            Compression::Uncompressed => (None, 0),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::Zstd => (Some(mcap::Compression::Zstd), 1),
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            .compression_threads(0)
            .profile("")
            .library(format!("dfc {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| mcap_err(&p, e))?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: META_RECORD.into(),
                metadata: metadata.to_record(),
            })
            .map_err(|e| mcap_err(&p, e))?;
        let texts: BTreeMap<String, String> = metadata.sources.iter().cloned().collect();
        writer
            .write_metadata(&mcap::records::Metadata {
                name: SOURCES_RECORD.into(),
                metadata: texts,
            })
            .map_err(|e| mcap_err(&p, e))?;

        let select = Selector::new(&options.select);
        let chosen: Vec<(usize, ChannelSpec)> = channels
            .into_iter()
            .enumerate()
            .filter(|(_, spec)| select.matches(&spec.name))
            .collect();
        let err = |e| mcap_err(&p, e);
        let mut slots = Vec::new();
        let (events_id, pb_events) = match options.encoding {
            Encoding::Json => {
                let scalar = writer
                    .add_schema("dfc.Scalar", "jsonschema", SCALAR_SCHEMA.as_bytes())
                    .map_err(err)?;
                let vector = writer
                    .add_schema("dfc.Field", "jsonschema", VECTOR_SCHEMA.as_bytes())
                    .map_err(err)?;
                for (index, spec) in chosen {
                    let meta = channel_meta(&spec);
                    let schema = match spec.kind {
                        ChannelKind::Scalar => scalar,
                        ChannelKind::Vector { .. } => vector,
                    };
                    let id = writer
                        .add_channel(schema, &spec.name, "json", &meta)
                        .map_err(err)?;
                    slots.push(Slot {
                        id,
                        sequence: 0,
                        body: Body::Json { index, spec },
                    });
                }
                let ev = writer
                    .add_schema("dfc.Event", "jsonschema", EVENT_SCHEMA.as_bytes())
                    .map_err(err)?;
                let id = writer
                    .add_channel(ev, EVENTS_TOPIC, "json", &BTreeMap::new())
                    .map_err(err)?;
                (id, false)
            }
            Encoding::Binary => {
                // Scalars grouped by kind of element, one message per group and step.
                let mut groups: Vec<(Group, Vec<(usize, ChannelSpec)>)> = Vec::new();
                let mut vectors = Vec::new();
                for (index, spec) in chosen {
                    match spec.kind {
                        ChannelKind::Vector { .. } => vectors.push((index, spec)),
                        ChannelKind::Scalar => {
                            match groups.iter_mut().find(|g| g.0 == spec.group) {
                                Some(g) => g.1.push((index, spec)),
                                None => groups.push((spec.group, vec![(index, spec)])),
                            }
                        }
                    }
                }
                let mut messages = vec![proto::field_message(), proto::event_message()];
                let group_names: Vec<(String, Vec<String>)> = groups
                    .iter()
                    .map(|(g, m)| {
                        (
                            proto::group_message_name(*g).to_string(),
                            m.iter().map(|(_, s)| s.name.clone()).collect(),
                        )
                    })
                    .collect();
                for (name, members) in &group_names {
                    messages.push(proto::group_message(name, members));
                }
                let descriptor = proto::file_descriptor_set(messages);
                let schema = |w: &mut mcap::Writer<BufWriter<File>>, name: &str| {
                    w.add_schema(&format!("dfc.{name}"), "protobuf", &descriptor)
                };
                let field_schema = schema(&mut writer, "Field").map_err(err)?;
                for (index, spec) in vectors {
                    let ChannelKind::Vector { min, max, .. } = spec.kind else {
                        unreachable!("vectors only")
                    };
                    let mut meta = channel_meta(&spec);
                    meta.insert("index".into(), index.to_string());
                    let id = writer
                        .add_channel(field_schema, &spec.name, "protobuf", &meta)
                        .map_err(err)?;
                    slots.push(Slot {
                        id,
                        sequence: 0,
                        body: Body::PbVector {
                            index,
                            spec,
                            min,
                            max,
                        },
                    });
                }
                for ((group, members), (msg_name, _)) in groups.into_iter().zip(&group_names) {
                    let sid = schema(&mut writer, msg_name).map_err(err)?;
                    let mut meta = proto::group_meta(group, members.iter().map(|(_, s)| s));
                    meta.insert("kind".to_string(), "scalars".to_string());
                    let indices: Vec<usize> = members.iter().map(|(i, _)| *i).collect();
                    meta.insert(
                        "indices".into(),
                        serde_json::to_string(&indices).unwrap_or_default(),
                    );
                    let id = writer
                        .add_channel(sid, proto::group_topic(group), "protobuf", &meta)
                        .map_err(err)?;
                    let (template, positions) = proto::scalars_template(members.len());
                    slots.push(Slot {
                        id,
                        sequence: 0,
                        body: Body::PbScalars {
                            members: members
                                .into_iter()
                                .zip(positions)
                                .map(|((i, s), pos)| (i, s.name, pos))
                                .collect(),
                            template,
                        },
                    });
                }
                let ev = schema(&mut writer, "Event").map_err(err)?;
                let id = writer
                    .add_channel(ev, EVENTS_TOPIC, "protobuf", &BTreeMap::new())
                    .map_err(err)?;
                (id, true)
            }
        };
        let options = Options {
            every: options.every.max(1),
            flush_every: options.flush_every.max(1),
            ..options
        };
        Ok(Recorder {
            out: WriterThread::spawn(p, writer)?,
            slots,
            events_id,
            event_seq: 0,
            pb_events,
            options,
            calls: 0,
            recorded: 0,
        })
    }

    /// Indices (into the list given to [`create`](Recorder::create)) of the
    /// channels recorded.
    pub fn selected(&self) -> impl Iterator<Item = usize> + '_ {
        self.slots
            .iter()
            .flat_map(|s| -> Box<dyn Iterator<Item = usize> + '_> {
                match &s.body {
                    Body::Json { index, .. } | Body::PbVector { index, .. } => {
                        Box::new(std::iter::once(*index))
                    }
                    Body::PbScalars { members, .. } => Box::new(members.iter().map(|m| m.0)),
                }
            })
    }

    /// Whether the next call of [`record`](Recorder::record) writes (every k-th
    /// call does, starting with the first), so a caller can skip gathering values.
    pub fn due(&self) -> bool {
        self.calls.is_multiple_of(u64::from(self.options.every))
    }

    /// Record one step at time `t`: `value(i)` must return the current values of
    /// channel `i` (1 for a scalar, `len` for a vector), `i` indexing the list
    /// given to [`create`](Recorder::create); it is asked only for selected
    /// channels, and not at all on steps that are skipped. Writes every k-th call
    /// ([`Options::every`]); allocation-free after the first steps.
    ///
    /// The slices are borrowed from state the closure captures by shared
    /// reference (`let s = &state; rec.record(t, |i| &s.u[i..i + 1])`): values
    /// that are computed rather than stored go into a buffer filled before the
    /// call.
    pub fn record<'a>(
        &mut self,
        t: f64,
        mut value: impl FnMut(usize) -> &'a [f64],
    ) -> Result<(), TraceError> {
        let due = self.due();
        self.calls += 1;
        if !due {
            return Ok(());
        }
        let lt = log_time(t);
        let batch = self.out.batch();
        for slot in &mut self.slots {
            let buf = batch.bytes();
            match &mut slot.body {
                Body::Json { index, spec } => {
                    let v = checked(value(*index), spec)?;
                    buf.extend_from_slice(b"{\"t\":");
                    push_num(buf, t);
                    match spec.kind {
                        ChannelKind::Scalar => {
                            buf.extend_from_slice(b",\"value\":");
                            push_num(buf, v[0]);
                        }
                        ChannelKind::Vector { min, max, .. } => {
                            buf.extend_from_slice(b",\"values\":[");
                            for (k, &x) in v.iter().enumerate() {
                                if k > 0 {
                                    buf.push(b',');
                                }
                                push_num(buf, x);
                            }
                            buf.extend_from_slice(b"],\"min\":");
                            push_num(buf, min);
                            buf.extend_from_slice(b",\"max\":");
                            push_num(buf, max);
                        }
                    }
                    buf.push(b'}');
                }
                Body::PbVector {
                    index,
                    spec,
                    min,
                    max,
                } => {
                    let v = checked(value(*index), spec)?;
                    proto::encode_field(buf, t, v, *min, *max);
                }
                Body::PbScalars { members, template } => {
                    template[1..9].copy_from_slice(&t.to_le_bytes());
                    for (index, name, pos) in members.iter() {
                        let v = value(*index);
                        if v.len() != 1 {
                            return Err(TraceError::Length {
                                channel: name.clone(),
                                expected: 1,
                                got: v.len(),
                            });
                        }
                        template[*pos..*pos + 4].copy_from_slice(&(v[0] as f32).to_le_bytes());
                    }
                    buf.extend_from_slice(template);
                }
            }
            let header = MessageHeader {
                channel_id: slot.id,
                sequence: slot.sequence,
                log_time: lt,
                publish_time: lt,
            };
            slot.sequence = slot.sequence.wrapping_add(1);
            batch.push(header);
        }
        self.out.submit_if_full()?;
        self.recorded += 1;
        if self
            .recorded
            .is_multiple_of(u64::from(self.options.flush_every))
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Record an event (`source` is `world` for the world's own events).
    pub fn event(
        &mut self,
        t: f64,
        source: &str,
        name: &str,
        detail: &str,
    ) -> Result<(), TraceError> {
        self.event_with_data(t, source, name, detail, "")
    }

    /// Record an event with its typed form `data` (JSON; empty for none).
    fn event_with_data(
        &mut self,
        t: f64,
        source: &str,
        name: &str,
        detail: &str,
        data: &str,
    ) -> Result<(), TraceError> {
        let batch = self.out.batch();
        let buf = batch.bytes();
        if self.pb_events {
            proto::encode_event(buf, t, source, name, detail, data);
        } else {
            buf.extend_from_slice(b"{\"t\":");
            push_num(buf, t);
            buf.extend_from_slice(b",\"source\":");
            let _ = serde_json::to_writer(&mut *buf, source);
            buf.extend_from_slice(b",\"event\":");
            let _ = serde_json::to_writer(&mut *buf, name);
            buf.extend_from_slice(b",\"detail\":");
            let _ = serde_json::to_writer(&mut *buf, detail);
            if !data.is_empty() {
                buf.extend_from_slice(b",\"data\":");
                buf.extend_from_slice(data.as_bytes());
            }
            buf.push(b'}');
        }
        let lt = log_time(t);
        batch.push(MessageHeader {
            channel_id: self.events_id,
            sequence: self.event_seq,
            log_time: lt,
            publish_time: lt,
        });
        self.event_seq = self.event_seq.wrapping_add(1);
        self.out.submit_if_full()
    }

    /// Write the texts of sources a run switched to (`dfc run --watch`) as a
    /// metadata record `dfc.sources.HASH` (path → text), so the trace holds every
    /// architecture it ran, beside the `architecture-swapped` event naming HASH.
    pub fn sources(&mut self, hash: u64, sources: &[(String, String)]) -> Result<(), TraceError> {
        self.out.metadata(mcap::records::Metadata {
            name: format!("{SOURCES_RECORD}.{hash:016x}"),
            metadata: sources.iter().cloned().collect(),
        })
    }

    /// Record one of the world's events (`source` = `world`).
    pub fn world_event(&mut self, e: &crate::world::WorldEvent) -> Result<(), TraceError> {
        let data = serde_json::to_string(&e.kind).unwrap_or_default();
        self.event_with_data(e.t, "world", e.name(), &e.detail(), &data)
    }

    /// Finish the current chunk and push everything recorded so far to the file
    /// (queued: the writer thread does it in order).
    pub fn flush(&mut self) -> Result<(), TraceError> {
        self.out.flush()
    }

    /// Write the summary and footer and close the file; returns the number of
    /// steps recorded.
    pub fn finish(self) -> Result<u64, TraceError> {
        self.out.finish()?;
        Ok(self.recorded)
    }
}
