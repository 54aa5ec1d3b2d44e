//! Reading traces back, including files cut short.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Deserialize;

use super::proto;
use super::{
    BINARY_ENCODING, ChannelKind, ChannelSpec, EVENTS_TOPIC, Event, Group, META_RECORD, Metadata,
    SOURCES_RECORD, TraceError,
};

/// The samples of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelData {
    /// What the channel is.
    pub spec: ChannelSpec,
    /// Sample times, s.
    pub times: Vec<f64>,
    /// Values, `spec.kind.len()` per sample, back to back.
    pub values: Vec<f64>,
}

impl ChannelData {
    /// An empty channel.
    pub fn new(spec: ChannelSpec) -> Self {
        Self {
            spec,
            times: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Values of sample `i`.
    pub fn sample(&self, i: usize) -> &[f64] {
        let n = self.spec.kind.len();
        &self.values[i * n..(i + 1) * n]
    }

    /// Append one sample.
    pub fn push(&mut self, t: f64, values: &[f64]) {
        self.times.push(t);
        self.values.extend_from_slice(values);
    }

    /// `(t, value)` points of a scalar channel (the first value of each sample).
    pub fn points(&self) -> Vec<(f64, f64)> {
        (0..self.len())
            .map(|i| (self.times[i], self.sample(i)[0]))
            .collect()
    }
}

/// How much of a file cut short could be read.
#[derive(Debug, Clone, PartialEq)]
pub struct TruncationInfo {
    /// Channel messages read.
    pub messages: usize,
    /// Time of the last message read, s (NaN when none).
    pub last_time: f64,
    /// Size of the file, bytes.
    pub file_bytes: u64,
    /// Why reading stopped, from the MCAP layer.
    pub reason: String,
}

impl std::fmt::Display for TruncationInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.messages == 0 {
            write!(
                f,
                "trace cut short ({}); no messages could be read",
                self.reason
            )
        } else {
            write!(
                f,
                "trace cut short ({}); read {} messages up to t = {:.3} s",
                self.reason, self.messages, self.last_time
            )
        }
    }
}

/// A trace read into memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// How to reproduce the run.
    pub metadata: Metadata,
    /// Channels in recording order.
    pub channels: Vec<ChannelData>,
    /// Recorded events (the world's), in file order.
    pub events: Vec<Event>,
    pub(crate) truncated: Option<TruncationInfo>,
    pub(crate) skipped: Vec<String>,
}

#[derive(Deserialize)]
struct JsonSample {
    t: f64,
    #[serde(default)]
    value: Option<f64>,
    #[serde(default)]
    values: Option<Vec<Option<f64>>>,
}

#[derive(Deserialize)]
struct JsonEvent {
    t: f64,
    source: String,
    event: String,
    #[serde(default)]
    detail: String,
    /// The typed form of a world event (absent in traces before it was recorded).
    #[serde(default)]
    data: Option<serde_json::Value>,
}

/// How a channel's messages are read.
#[derive(Clone, Copy, PartialEq)]
enum Decode {
    Json,
    /// The old compact encoding: `f64` time, then `f32` values, little-endian.
    F32le,
    Protobuf,
}

enum Slot {
    /// One element per message.
    Data {
        index: usize,
        decode: Decode,
    },
    /// A protobuf group message: elements `first..first + count`.
    Scalars {
        first: usize,
        count: usize,
    },
    Events {
        protobuf: bool,
    },
}

fn spec_from_channel(topic: &str, meta: &BTreeMap<String, String>) -> Option<ChannelSpec> {
    let group = Group::from_name(meta.get("group")?)?;
    let kind = match meta.get("kind")?.as_str() {
        "scalar" => ChannelKind::Scalar,
        "vector" => ChannelKind::Vector {
            len: meta.get("len")?.parse().ok()?,
            min: meta.get("min")?.parse().ok()?,
            max: meta.get("max")?.parse().ok()?,
        },
        _ => return None,
    };
    Some(ChannelSpec {
        name: topic.to_string(),
        kind,
        unit: meta.get("unit").cloned().unwrap_or_default(),
        group,
        axis: meta.get("dimension").map(|name| super::Axis {
            name: name.clone(),
            unit: meta.get("dimension_unit").cloned().unwrap_or_default(),
        }),
        // A grid that does not parse, or does not have the channel's length,
        // is left out: positions are then sample indices, as in older traces.
        grid: meta
            .get("grid")
            .and_then(|g| serde_json::from_str::<Vec<super::GridAxis>>(g).ok())
            .filter(|g| g.iter().map(|a| a.samples).product::<usize>() == kind.len())
            .unwrap_or_default(),
    })
}

/// The elements of a protobuf group channel, from its `names` and `units`.
fn group_specs(meta: &BTreeMap<String, String>) -> Option<Vec<ChannelSpec>> {
    let group = Group::from_name(meta.get("group")?)?;
    let names: Vec<String> = serde_json::from_str(meta.get("names")?).ok()?;
    let units: Vec<String> = serde_json::from_str(meta.get("units")?).ok()?;
    if names.len() != units.len() {
        return None;
    }
    Some(
        names
            .into_iter()
            .zip(units)
            .map(|(name, unit)| ChannelSpec::scalar(name, unit, group))
            .collect(),
    )
}

/// How to read a trace.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Leave out a damaged chunk (with a warning in [`Trace::skipped`]) instead of
    /// failing.
    pub skip_bad_chunks: bool,
}

/// The largest chunk a trace may declare, uncompressed, bytes. dfc writes chunks
/// of about 1 MiB ([`mcap::WriteOptions`]' default) and finishes one every
/// [`super::Options::flush_every`] steps; a larger declared size is damage.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// A chunk's records, decompressed and checked: its declared sizes, its
/// decompression (bounded by the declared size, which it must fill exactly) and
/// its CRC. `Err` says what is wrong.
fn unpack_chunk<'a>(
    header: &mcap::records::ChunkHeader,
    compressed: &'a [u8],
) -> Result<std::borrow::Cow<'a, [u8]>, String> {
    use std::borrow::Cow;
    use std::io::Read;
    let n = header.uncompressed_size;
    if n > MAX_CHUNK_BYTES {
        return Err(format!(
            "declares {n} bytes uncompressed; chunks are at most {MAX_CHUNK_BYTES}"
        ));
    }
    let n = n as usize;
    let data: Cow<'a, [u8]> = match header.compression.as_str() {
        "" => Cow::Borrowed(compressed),
        "zstd" => Cow::Owned(
            zstd::bulk::decompress(compressed, n)
                .map_err(|e| format!("zstd data that does not decompress to {n} bytes ({e})"))?,
        ),
        "lz4" => {
            let mut out = Vec::with_capacity(n);
            lz4::Decoder::new(compressed)
                .and_then(|d| d.take(n as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("lz4 data that does not decompress ({e})"))?;
            Cow::Owned(out)
        }
        other => return Err(format!("unknown compression {other:?}")),
    };
    if data.len() != n {
        return Err(format!(
            "{} bytes of records where the chunk declares {n}",
            data.len()
        ));
    }
    let crc = header.uncompressed_crc;
    if crc != 0 {
        let calculated = crc32fast::hash(&data);
        if calculated != crc {
            return Err(format!(
                "CRC mismatch (the chunk says {crc:08x}, its records hash to {calculated:08x})"
            ));
        }
    }
    Ok(data)
}

/// The records of a chunk's data: opcode and byte range of each body.
fn split_records(data: &[u8]) -> Result<Vec<(u8, std::ops::Range<usize>)>, String> {
    let mut out = Vec::new();
    let mut at = 0usize;
    while at < data.len() {
        let Some(head) = data.get(at..at + 9) else {
            return Err(format!("a record header cut short at byte {at}"));
        };
        let mut len8 = [0u8; 8];
        len8.copy_from_slice(&head[1..]);
        let len = u64::from_le_bytes(len8);
        let body = at + 9;
        let left = (data.len() - body) as u64;
        if len > left {
            return Err(format!(
                "a record of {len} bytes at byte {at}, where {left} remain"
            ));
        }
        out.push((head[0], body..body + len as usize));
        at = body + len as usize;
    }
    Ok(out)
}

/// The record of `opcode`, when it is one the reader uses (channels, messages,
/// chunks, metadata); `None` for the other records of the format, which are not
/// parsed at all; an error for an opcode the format does not have (a damaged
/// one) and for a record whose strings and maps do not fit in it (the MCAP
/// parser would allocate what a damaged length says before finding out).
fn parse(opcode: u8, body: &[u8]) -> Result<Option<Record<'_>>, String> {
    use mcap::records::op;
    let fits = match opcode {
        op::CHANNEL => Fields(body, 0)
            .skip(4)
            .string()
            .string()
            .string_map()
            .some(),
        op::MESSAGE => Fields(body, 0).skip(2 + 4 + 8 + 8).some(),
        op::CHUNK => Fields(body, 0).skip(8 + 8 + 8 + 4).string().skip(8).some(),
        op::METADATA => Fields(body, 0).string().string_map().some(),
        op::HEADER..=op::DATA_END => return Ok(None),
        _ => return Err(format!("a record of unknown opcode {opcode:#04x}")),
    };
    if !fits {
        return Err(format!(
            "a record (opcode {opcode:#04x}) whose strings do not fit in its {} bytes",
            body.len()
        ));
    }
    mcap::parse_record(opcode, body)
        .map(Some)
        .map_err(|e| format!("a damaged record (opcode {opcode:#04x}): {e}"))
}

/// Walks a record's fields checking that each length prefix fits (`None` once
/// one does not).
#[derive(Clone, Copy)]
struct Fields<'a>(&'a [u8], usize);

trait FieldsExt: Sized {
    fn skip(self, n: usize) -> Self;
    fn string(self) -> Self;
    fn string_map(self) -> Self;
    fn some(self) -> bool;
}

impl FieldsExt for Option<Fields<'_>> {
    fn skip(self, n: usize) -> Self {
        let Fields(b, at) = self?;
        let end = at.checked_add(n)?;
        (end <= b.len()).then_some(Fields(b, end))
    }
    fn string(self) -> Self {
        let f = self?;
        let n = u32::from_le_bytes(f.0.get(f.1..f.1 + 4)?.try_into().ok()?);
        Some(f).skip(4).skip(n as usize)
    }
    fn string_map(self) -> Self {
        let f = self?;
        let n = u32::from_le_bytes(f.0.get(f.1..f.1 + 4)?.try_into().ok()?) as usize;
        let end = f.1.checked_add(4)?.checked_add(n)?;
        let mut g = Some(f).skip(4);
        while g?.1 < end {
            g = g.string().string();
        }
        g.filter(|g| g.1 == end)
    }
    fn some(self) -> bool {
        self.is_some()
    }
}

impl<'a> Fields<'a> {
    fn skip(self, n: usize) -> Option<Fields<'a>> {
        Some(self).skip(n)
    }
    fn string(self) -> Option<Fields<'a>> {
        Some(self).string()
    }
}

/// The records read so far, turned into a [`Trace`].
struct Decoder {
    trace: Trace,
    slots: HashMap<u16, Slot>,
    main_meta: BTreeMap<String, String>,
    texts: BTreeMap<String, String>,
    messages: usize,
    last_time: f64,
    scratch: Vec<f64>,
    // Position of each channel in the recorder's list, where the file says
    // (the compact encoding groups scalars, so file order is not list order).
    order: Vec<Option<usize>>,
    skipped: Vec<String>,
}

impl Decoder {
    fn new() -> Self {
        Self {
            trace: Trace::default(),
            slots: HashMap::new(),
            main_meta: BTreeMap::new(),
            texts: BTreeMap::new(),
            messages: 0,
            last_time: f64::NAN,
            scratch: Vec::new(),
            order: Vec::new(),
            skipped: Vec::new(),
        }
    }

    /// Take one record (outside chunks, or one of a checked chunk's).
    fn record(&mut self, rec: Record<'_>) -> Result<(), String> {
        let trace = &mut self.trace;
        let scratch = &mut self.scratch;
        match rec {
            Record::Metadata(m) if m.name == META_RECORD => self.main_meta = m.metadata,
            Record::Metadata(m) if m.name == SOURCES_RECORD => self.texts = m.metadata,
            Record::Channel(c) => {
                if self.slots.contains_key(&c.id) {
                    return Ok(());
                }
                let protobuf = c.message_encoding == "protobuf";
                if c.topic == EVENTS_TOPIC {
                    self.slots.insert(c.id, Slot::Events { protobuf });
                } else if protobuf && c.metadata.get("kind").map(String::as_str) == Some("scalars")
                {
                    let specs = group_specs(&c.metadata)
                        .ok_or_else(|| format!("{}: bad group channel metadata", c.topic))?;
                    self.slots.insert(
                        c.id,
                        Slot::Scalars {
                            first: trace.channels.len(),
                            count: specs.len(),
                        },
                    );
                    let indices: Option<Vec<usize>> = c
                        .metadata
                        .get("indices")
                        .and_then(|s| serde_json::from_str(s).ok());
                    match indices {
                        Some(ix) if ix.len() == specs.len() => {
                            self.order.extend(ix.into_iter().map(Some));
                        }
                        _ => self.order.extend(specs.iter().map(|_| None)),
                    }
                    trace
                        .channels
                        .extend(specs.into_iter().map(ChannelData::new));
                } else if let Some(spec) = spec_from_channel(&c.topic, &c.metadata) {
                    let decode = if protobuf {
                        Decode::Protobuf
                    } else if c.message_encoding == BINARY_ENCODING {
                        Decode::F32le
                    } else {
                        Decode::Json
                    };
                    self.slots.insert(
                        c.id,
                        Slot::Data {
                            index: trace.channels.len(),
                            decode,
                        },
                    );
                    self.order
                        .push(c.metadata.get("index").and_then(|s| s.parse().ok()));
                    trace.channels.push(ChannelData::new(spec));
                }
            }
            Record::Message { header, data } => {
                let Some(slot) = self.slots.get(&header.channel_id) else {
                    return Ok(());
                };
                match *slot {
                    Slot::Events { protobuf: true } => {
                        let e = proto::decode_event(&data)
                            .map_err(|e| format!("bad event message: {e}"))?;
                        // A typed form that does not parse (a later version's,
                        // or damaged) leaves the event its text.
                        let world = (!e.data.is_empty())
                            .then(|| serde_json::from_str(&e.data).ok())
                            .flatten();
                        trace.events.push(super::Event {
                            t: e.t,
                            source: e.source,
                            name: e.event,
                            at: None,
                            detail: e.detail,
                            world,
                        });
                    }
                    Slot::Events { protobuf: false } => {
                        let e: JsonEvent = serde_json::from_slice(&data)
                            .map_err(|e| format!("bad event message: {e}"))?;
                        trace.events.push(super::Event {
                            t: e.t,
                            source: e.source,
                            name: e.event,
                            at: None,
                            detail: e.detail,
                            world: e.data.and_then(|v| serde_json::from_value(v).ok()),
                        });
                    }
                    Slot::Scalars { first, count } => {
                        scratch.clear();
                        scratch.resize(count, 0.0);
                        let t = proto::decode_scalars(&data, scratch).map_err(|e| {
                            format!("{}: bad message: {e}", trace.channels[first].spec.name)
                        })?;
                        for (ch, &v) in trace.channels[first..first + count]
                            .iter_mut()
                            .zip(scratch.iter())
                        {
                            ch.push(t, &[v]);
                        }
                        self.messages += 1;
                        self.last_time = t;
                    }
                    Slot::Data { index, decode } => {
                        let ch = &mut trace.channels[index];
                        let n = ch.spec.kind.len();
                        scratch.clear();
                        let t = if decode == Decode::Protobuf {
                            proto::decode_field(&data, scratch)
                                .map_err(|e| format!("{}: bad message: {e}", ch.spec.name))?
                        } else if decode == Decode::F32le {
                            if data.len() != 8 + 4 * n {
                                return Err(format!(
                                    "{}: binary message of {} bytes, expected {}",
                                    ch.spec.name,
                                    data.len(),
                                    8 + 4 * n
                                ));
                            }
                            let mut t8 = [0u8; 8];
                            t8.copy_from_slice(&data[..8]);
                            for c in data[8..].chunks_exact(4) {
                                let v = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                                scratch.push(f64::from(v));
                            }
                            f64::from_le_bytes(t8)
                        } else {
                            let s: JsonSample = serde_json::from_slice(&data)
                                .map_err(|e| format!("{}: bad message: {e}", ch.spec.name))?;
                            match (&s.value, &s.values) {
                                (_, Some(vs)) => {
                                    scratch.extend(vs.iter().map(|v| v.unwrap_or(f64::NAN)))
                                }
                                (v, None) => scratch.push(v.unwrap_or(f64::NAN)),
                            }
                            s.t
                        };
                        if scratch.len() != n {
                            return Err(format!(
                                "{}: message with {} values, expected {n}",
                                ch.spec.name,
                                scratch.len()
                            ));
                        }
                        ch.push(t, scratch);
                        self.messages += 1;
                        self.last_time = t;
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The trace, channels in the recorder's order where the file says it.
    fn finish(self) -> Trace {
        let mut trace = self.trace;
        let order = self.order;
        if !order.is_empty() && order.iter().all(Option::is_some) {
            let mut keyed: Vec<(Option<usize>, ChannelData)> = order
                .into_iter()
                .zip(std::mem::take(&mut trace.channels))
                .collect();
            keyed.sort_by_key(|(k, _)| *k);
            trace.channels = keyed.into_iter().map(|(_, c)| c).collect();
        }
        trace.metadata = Metadata::from_records(&self.main_meta, &self.texts);
        trace.skipped = self.skipped;
        trace
    }
}

impl Trace {
    /// A complete in-memory trace (for analyses and tests that build one).
    pub fn new(metadata: Metadata, channels: Vec<ChannelData>, events: Vec<Event>) -> Self {
        Self {
            metadata,
            channels,
            events,
            truncated: None,
            skipped: Vec::new(),
        }
    }

    /// Read a trace. A file cut short (a run stopped by a crash, or a partial copy)
    /// is read up to its last complete record; see [`Trace::truncated`]. A damaged
    /// chunk is an error naming its time range ([`Trace::open_with`] can skip it).
    pub fn open(path: &Path) -> Result<Trace, TraceError> {
        Self::open_with(path, ReadOptions::default())
    }

    /// [`Trace::open`] with options. The file must be a regular file of at most
    /// [`files::MAX_TRACE_BYTES`](crate::files::MAX_TRACE_BYTES).
    pub fn open_with(path: &Path, options: ReadOptions) -> Result<Trace, TraceError> {
        let p = path.display().to_string();
        let bytes = crate::files::read_bytes(path, crate::files::MAX_TRACE_BYTES, "traces")
            .map_err(|e| TraceError::Format {
                path: p.clone(),
                message: e.to_string(),
            })?;
        Self::from_bytes_with(&bytes, &p, options)
    }

    /// Read a trace from memory (`name` is used in errors).
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Trace, TraceError> {
        Self::from_bytes_with(bytes, name, ReadOptions::default())
    }

    /// [`Trace::from_bytes`] with options.
    ///
    /// Chunks are read here rather than by the MCAP reader, so that each is checked
    /// whole before any of its records is used: its declared sizes against
    /// [`MAX_CHUNK_BYTES`] and the bytes there are, its decompression bounded by
    /// its declared size and required to fill it exactly, its CRC. A chunk that fails
    /// is an error naming its time range, or with [`ReadOptions::skip_bad_chunks`]
    /// left out with a warning ([`Trace::skipped`]).
    pub fn from_bytes_with(
        bytes: &[u8],
        name: &str,
        options: ReadOptions,
    ) -> Result<Trace, TraceError> {
        let magic_len = mcap::MAGIC.len().min(bytes.len());
        if bytes[..magic_len] != mcap::MAGIC[..magic_len] {
            return Err(TraceError::Format {
                path: name.to_string(),
                message: "not an MCAP file".into(),
            });
        }
        let format = |m: String| TraceError::Format {
            path: name.to_string(),
            message: m,
        };
        let mut st = Decoder::new();
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(false)
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_record_length_limit(2 * MAX_CHUNK_BYTES as usize),
        );
        let mut pos = 0usize;
        let mut stop: Option<String> = None;
        while let Some(ev) = reader.next_event() {
            let ev = match ev {
                Ok(ev) => ev,
                Err(mcap::McapError::UnexpectedEof) => {
                    stop = Some(mcap::McapError::UnexpectedEof.to_string());
                    break;
                }
                // A record longer than the whole file: the one being written when
                // the file was cut (the writer puts a chunk's length in last).
                Err(mcap::McapError::RecordTooLarge { len, .. }) if len > bytes.len() as u64 => {
                    stop = Some("the last record is unfinished".into());
                    break;
                }
                Err(
                    e
                    @ (mcap::McapError::BadDataCrc { .. } | mcap::McapError::BadSummaryCrc { .. }),
                ) if options.skip_bad_chunks => {
                    // A skipped chunk spoils the data section's CRC too: worth a
                    // word only when no chunk was skipped.
                    if st.skipped.is_empty() {
                        st.skipped.push(format!("{e}: damage outside the chunks"));
                    }
                    break;
                }
                Err(e) => {
                    return Err(format(format!(
                        "damaged MCAP file (near byte {pos} of {}): {e}",
                        bytes.len()
                    )));
                }
            };
            match ev {
                LinearReadEvent::ReadRequest(n) => {
                    let k = n.min(bytes.len() - pos);
                    reader.insert(k).copy_from_slice(&bytes[pos..pos + k]);
                    reader.notify_read(k);
                    pos += k;
                }
                LinearReadEvent::Record { opcode, data } => {
                    let Some(rec) = parse(opcode, data)
                        .map_err(|e| format(format!("damaged MCAP file near byte {pos}: {e}")))?
                    else {
                        continue;
                    };
                    if let Record::Chunk { header, data } = rec {
                        let range = || {
                            format!(
                                "chunk of t = {:.3}..{:.3} s",
                                header.message_start_time as f64 * 1e-9,
                                header.message_end_time as f64 * 1e-9
                            )
                        };
                        let unpacked = unpack_chunk(&header, &data).and_then(|d| {
                            let recs = split_records(&d)?;
                            Ok((d, recs))
                        });
                        match unpacked {
                            Ok((d, recs)) => {
                                for (op, r) in recs {
                                    let rec = parse(op, &d[r])
                                        .map_err(|e| format(format!("{}: {e}", range())))?;
                                    if let Some(rec) = rec {
                                        st.record(rec).map_err(format)?;
                                    }
                                }
                            }
                            Err(why) if options.skip_bad_chunks => {
                                st.skipped.push(format!("{}: {why}; skipped", range()));
                            }
                            Err(why) => {
                                return Err(format(format!(
                                    "{}: {why} (`--skip-bad-chunks` reads the rest)",
                                    range()
                                )));
                            }
                        }
                    } else {
                        st.record(rec).map_err(format)?;
                    }
                }
            }
        }
        let (messages, last_time) = (st.messages, st.last_time);
        let mut trace = st.finish();
        if let Some(reason) = stop {
            trace.truncated = Some(TruncationInfo {
                messages,
                last_time,
                file_bytes: bytes.len() as u64,
                reason,
            });
        }
        Ok(trace)
    }

    /// `Some` when the file was cut short: how much could be read.
    pub fn truncated(&self) -> Option<&TruncationInfo> {
        self.truncated.as_ref()
    }

    /// The damaged chunks left out ([`ReadOptions::skip_bad_chunks`]), one line each
    /// naming its time range and what was wrong.
    pub fn skipped(&self) -> &[String] {
        &self.skipped
    }

    /// The channel called `name`.
    pub fn channel(&self, name: &str) -> Option<&ChannelData> {
        self.channels.iter().find(|c| c.spec.name == name)
    }
}
