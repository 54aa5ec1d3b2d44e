//! The recorder: writes a trace while a run goes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::Path;

use mcap::records::MessageHeader;

use super::{
    BINARY_ENCODING, ChannelKind, ChannelSpec, EVENTS_TOPIC, Encoding, META_RECORD, Metadata,
    Options, SOURCES_RECORD, Selector, TraceError,
};

const SCALAR_SCHEMA: &str = r#"{"title":"dfc scalar","type":"object","properties":{"t":{"type":"number","description":"time, s"},"value":{"type":"number"}},"required":["t","value"]}"#;
const VECTOR_SCHEMA: &str = r#"{"title":"dfc field","type":"object","properties":{"t":{"type":"number","description":"time, s"},"values":{"type":"array","items":{"type":"number"}},"min":{"type":"number","description":"metric position of the first sample"},"max":{"type":"number","description":"metric position of the last sample"}},"required":["t","values"]}"#;
const EVENT_SCHEMA: &str = r#"{"title":"dfc event","type":"object","properties":{"t":{"type":"number","description":"time, s"},"source":{"type":"string"},"event":{"type":"string"},"detail":{"type":"string"}},"required":["t","source","event"]}"#;

struct Slot {
    /// Index into the caller's channel list.
    index: usize,
    /// MCAP channel id.
    id: u16,
    spec: ChannelSpec,
    sequence: u32,
}

/// Writes one MCAP trace. Call [`record`](Recorder::record) once per step,
/// [`event`](Recorder::event) for world events, then [`finish`](Recorder::finish).
/// Dropping a recorder without `finish` also completes the file (best effort).
pub struct Recorder {
    path: String,
    writer: mcap::Writer<BufWriter<File>>,
    slots: Vec<Slot>,
    events_id: u16,
    event_seq: u32,
    options: Options,
    calls: u64,
    recorded: u64,
    buf: Vec<u8>,
}

fn mcap_err(path: &str, e: mcap::McapError) -> TraceError {
    TraceError::Mcap {
        path: path.to_string(),
        message: e.to_string(),
    }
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
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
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

        let (scalar_schema, vector_schema, msg_encoding) = match options.encoding {
            Encoding::Json => (
                writer
                    .add_schema("dfc.Scalar", "jsonschema", SCALAR_SCHEMA.as_bytes())
                    .map_err(|e| mcap_err(&p, e))?,
                writer
                    .add_schema("dfc.Field", "jsonschema", VECTOR_SCHEMA.as_bytes())
                    .map_err(|e| mcap_err(&p, e))?,
                "json",
            ),
            Encoding::Binary => (0, 0, BINARY_ENCODING),
        };
        let select = Selector::new(&options.select);
        let mut slots = Vec::new();
        for (index, spec) in channels.into_iter().enumerate() {
            if !select.matches(&spec.name) {
                continue;
            }
            let mut meta = BTreeMap::new();
            meta.insert("group".to_string(), spec.group.name().to_string());
            meta.insert("unit".to_string(), spec.unit.clone());
            let schema = match spec.kind {
                ChannelKind::Scalar => {
                    meta.insert("kind".into(), "scalar".into());
                    scalar_schema
                }
                ChannelKind::Vector { len, min, max } => {
                    meta.insert("kind".into(), "vector".into());
                    meta.insert("len".into(), len.to_string());
                    meta.insert("min".into(), format!("{min:?}"));
                    meta.insert("max".into(), format!("{max:?}"));
                    vector_schema
                }
            };
            let id = writer
                .add_channel(schema, &spec.name, msg_encoding, &meta)
                .map_err(|e| mcap_err(&p, e))?;
            slots.push(Slot {
                index,
                id,
                spec,
                sequence: 0,
            });
        }
        let ev_schema = writer
            .add_schema("dfc.Event", "jsonschema", EVENT_SCHEMA.as_bytes())
            .map_err(|e| mcap_err(&p, e))?;
        let events_id = writer
            .add_channel(ev_schema, EVENTS_TOPIC, "json", &BTreeMap::new())
            .map_err(|e| mcap_err(&p, e))?;
        let options = Options {
            every: options.every.max(1),
            flush_every: options.flush_every.max(1),
            ..options
        };
        Ok(Recorder {
            path: p,
            writer,
            slots,
            events_id,
            event_seq: 0,
            options,
            calls: 0,
            recorded: 0,
            buf: Vec::with_capacity(4096),
        })
    }

    /// Indices (into the list given to [`create`](Recorder::create)) of the
    /// channels recorded.
    pub fn selected(&self) -> impl Iterator<Item = usize> + '_ {
        self.slots.iter().map(|s| s.index)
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
        for slot in &mut self.slots {
            let v = value(slot.index);
            let expected = slot.spec.kind.len();
            if v.len() != expected {
                return Err(TraceError::Length {
                    channel: slot.spec.name.clone(),
                    expected,
                    got: v.len(),
                });
            }
            self.buf.clear();
            match self.options.encoding {
                Encoding::Json => {
                    self.buf.extend_from_slice(b"{\"t\":");
                    push_num(&mut self.buf, t);
                    match slot.spec.kind {
                        ChannelKind::Scalar => {
                            self.buf.extend_from_slice(b",\"value\":");
                            push_num(&mut self.buf, v[0]);
                        }
                        ChannelKind::Vector { min, max, .. } => {
                            self.buf.extend_from_slice(b",\"values\":[");
                            for (k, &x) in v.iter().enumerate() {
                                if k > 0 {
                                    self.buf.push(b',');
                                }
                                push_num(&mut self.buf, x);
                            }
                            self.buf.extend_from_slice(b"],\"min\":");
                            push_num(&mut self.buf, min);
                            self.buf.extend_from_slice(b",\"max\":");
                            push_num(&mut self.buf, max);
                        }
                    }
                    self.buf.push(b'}');
                }
                Encoding::Binary => {
                    self.buf.extend_from_slice(&t.to_le_bytes());
                    for &x in v {
                        self.buf.extend_from_slice(&(x as f32).to_le_bytes());
                    }
                }
            }
            let header = MessageHeader {
                channel_id: slot.id,
                sequence: slot.sequence,
                log_time: lt,
                publish_time: lt,
            };
            slot.sequence = slot.sequence.wrapping_add(1);
            self.writer
                .write_to_known_channel(&header, &self.buf)
                .map_err(|e| mcap_err(&self.path, e))?;
        }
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
        self.buf.clear();
        self.buf.extend_from_slice(b"{\"t\":");
        push_num(&mut self.buf, t);
        self.buf.extend_from_slice(b",\"source\":");
        let _ = serde_json::to_writer(&mut self.buf, source);
        self.buf.extend_from_slice(b",\"event\":");
        let _ = serde_json::to_writer(&mut self.buf, name);
        self.buf.extend_from_slice(b",\"detail\":");
        let _ = serde_json::to_writer(&mut self.buf, detail);
        self.buf.push(b'}');
        let lt = log_time(t);
        let header = MessageHeader {
            channel_id: self.events_id,
            sequence: self.event_seq,
            log_time: lt,
            publish_time: lt,
        };
        self.event_seq = self.event_seq.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_err(&self.path, e))
    }

    /// Record one of the world's events (`source` = `world`).
    pub fn world_event(&mut self, e: &crate::world::WorldEvent) -> Result<(), TraceError> {
        self.event(e.t, "world", &e.name, &e.detail)
    }

    /// Finish the current chunk and push everything written so far to the file.
    pub fn flush(&mut self) -> Result<(), TraceError> {
        self.writer.flush().map_err(|e| mcap_err(&self.path, e))
    }

    /// Write the summary and footer and close the file; returns the number of
    /// steps recorded.
    pub fn finish(mut self) -> Result<u64, TraceError> {
        self.writer.finish().map_err(|e| mcap_err(&self.path, e))?;
        // `finish` wrote the footer into the buffered writer; push it to the file.
        let path = self.path.clone();
        let recorded = self.recorded;
        let mut inner = self.writer.into_inner();
        inner
            .flush()
            .map_err(|e| TraceError::Io { path, source: e })?;
        Ok(recorded)
    }
}
