//! The compact encoding: protobuf messages whose schema (a serialized
//! `FileDescriptorSet`, schema encoding `protobuf`) is in the file, so Foxglove and
//! the official MCAP readers decode a trace without dfc.
//!
//! Messages (package `dfc`, proto3; values are `float`, times `double`, s):
//! - `dfc.Field { double t = 1; repeated float values = 2; double min = 3; double max = 4; }`
//!   — one channel per field, topic = the field's name (`values` packed);
//! - one message per group of scalar elements and step — `dfc.Nodes`, `dfc.Ports`,
//!   `dfc.Timing`, `dfc.Readouts`, `dfc.World` on topics `/nodes`, `/ports`,
//!   `/timing`, `/readouts`, `/world` — with `double t = 1` and one `float` per
//!   element, numbered from 2 in recording order and named after the element with
//!   every character outside `[A-Za-z0-9_]` replaced by `_` (`mtc.int` →
//!   `mtc_int`; Foxglove plots `/nodes.mtc_int`). The channel's metadata lists the
//!   true names (`names`, `units`, JSON arrays) in field-number order;
//! - `dfc.Event { double t = 1; string source = 2; string event = 3; string detail = 4;
//!   string data = 5; }` — `data` is a world event's typed form as JSON
//!   ([`crate::world::EventKind`]), empty for other events.
//!   on `events`.
//!
//! Grouping the scalars keeps a step to a handful of messages (the MCAP layer's
//! per-message cost dominated the old one-channel-per-element binary encoding).
//! Every field is always written, zeros included, so a group message has a fixed
//! layout: the recorder fills a template in place. The decoders below accept any
//! valid encoding of these messages (fields in any order, unknown fields skipped,
//! absent ones 0 as proto3 says, `values` packed or not).

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use std::collections::BTreeMap;

use super::{ChannelSpec, Group};
use crate::plan::ElementKind;

/// Message type of a group's scalars (without the package).
pub(crate) fn group_message_name(g: Group) -> &'static str {
    match g {
        Group::Element(ElementKind::Node) => "Nodes",
        Group::Element(ElementKind::Field) => "FieldScalars",
        Group::Element(ElementKind::Sensor) => "Sensors",
        Group::Element(ElementKind::Motor) => "Motors",
        Group::Element(ElementKind::Timing) => "Timing",
        Group::Element(ElementKind::Readout) => "Readouts",
        Group::Element(ElementKind::Select) => "Selects",
        Group::Element(ElementKind::Dimension) => "Dimensions",
        Group::World => "World",
    }
}

/// Channel metadata of a group's message: the group, and its members' true
/// names and units in field order (a protobuf field name has its dots replaced).
pub(crate) fn group_meta<'a>(
    g: Group,
    members: impl Iterator<Item = &'a ChannelSpec> + Clone,
) -> BTreeMap<String, String> {
    let names: Vec<&str> = members.clone().map(|s| s.name.as_str()).collect();
    let units: Vec<&str> = members.map(|s| s.unit.as_str()).collect();
    let mut meta = BTreeMap::new();
    meta.insert("group".to_string(), g.name().to_string());
    let json = |v: &[&str]| serde_json::to_string(v).unwrap_or_default();
    meta.insert("names".to_string(), json(&names));
    meta.insert("units".to_string(), json(&units));
    meta
}

/// Topic of a group's scalars (a leading `/` keeps it apart from element names).
pub(crate) fn group_topic(g: Group) -> &'static str {
    match g {
        Group::Element(ElementKind::Node) => "/nodes",
        Group::Element(ElementKind::Field) => "/field_scalars",
        Group::Element(ElementKind::Sensor) => "/sensors",
        Group::Element(ElementKind::Motor) => "/motors",
        Group::Element(ElementKind::Timing) => "/timing",
        Group::Element(ElementKind::Readout) => "/readouts",
        Group::Element(ElementKind::Select) => "/selects",
        Group::Element(ElementKind::Dimension) => "/dimensions",
        Group::World => "/world",
    }
}

fn field(name: &str, number: i32, ty: Type, label: Label) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(label as i32),
        r#type: Some(ty as i32),
        ..Default::default()
    }
}

fn message(name: &str, fields: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.to_string()),
        field: fields,
        ..Default::default()
    }
}

/// `dfc.Field`.
pub(crate) fn field_message() -> DescriptorProto {
    message(
        "Field",
        vec![
            field("t", 1, Type::Double, Label::Optional),
            field("values", 2, Type::Float, Label::Repeated),
            field("min", 3, Type::Double, Label::Optional),
            field("max", 4, Type::Double, Label::Optional),
        ],
    )
}

/// `dfc.Event`.
pub(crate) fn event_message() -> DescriptorProto {
    message(
        "Event",
        vec![
            field("t", 1, Type::Double, Label::Optional),
            field("source", 2, Type::String, Label::Optional),
            field("event", 3, Type::String, Label::Optional),
            field("detail", 4, Type::String, Label::Optional),
            field("data", 5, Type::String, Label::Optional),
        ],
    )
}

/// A protobuf identifier for element `name`, unique among `taken`.
fn identifier(name: &str, taken: &mut Vec<String>) -> String {
    let mut id: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if id.is_empty() || id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    let base = id.clone();
    let mut k = 2;
    while taken.contains(&id) {
        id = format!("{base}_{k}");
        k += 1;
    }
    taken.push(id.clone());
    id
}

/// A group message: `double t = 1`, then `float` fields 2, 3, … for `members`.
pub(crate) fn group_message(name: &str, members: &[String]) -> DescriptorProto {
    let mut taken = vec!["t".to_string()];
    let mut fields = vec![field("t", 1, Type::Double, Label::Optional)];
    for (j, m) in members.iter().enumerate() {
        let id = identifier(m, &mut taken);
        fields.push(field(&id, j as i32 + 2, Type::Float, Label::Optional));
    }
    message(name, fields)
}

/// The serialized `FileDescriptorSet` of one file `dfc.proto` holding `messages`.
pub(crate) fn file_descriptor_set(messages: Vec<DescriptorProto>) -> Vec<u8> {
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some("dfc.proto".into()),
            package: Some("dfc".into()),
            message_type: messages,
            syntax: Some("proto3".into()),
            ..Default::default()
        }],
    }
    .encode_to_vec()
}

const FIXED64: u32 = 1;
const LEN: u32 = 2;
const FIXED32: u32 = 5;

fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn put_key(buf: &mut Vec<u8>, number: u32, wire: u32) {
    put_varint(buf, u64::from(number << 3 | wire));
}

/// A group message with `n` zero values and time 0, and the byte offset of each
/// value (the time's 8 bytes are at 1..9).
pub(crate) fn scalars_template(n: usize) -> (Vec<u8>, Vec<usize>) {
    let mut buf = Vec::with_capacity(9 + 6 * n);
    put_key(&mut buf, 1, FIXED64);
    buf.extend_from_slice(&0f64.to_le_bytes());
    let mut pos = Vec::with_capacity(n);
    for j in 0..n {
        put_key(&mut buf, j as u32 + 2, FIXED32);
        pos.push(buf.len());
        buf.extend_from_slice(&0f32.to_le_bytes());
    }
    (buf, pos)
}

/// Append a `dfc.Field` message.
pub(crate) fn encode_field(buf: &mut Vec<u8>, t: f64, v: &[f64], min: f64, max: f64) {
    put_key(buf, 1, FIXED64);
    buf.extend_from_slice(&t.to_le_bytes());
    put_key(buf, 2, LEN);
    put_varint(buf, 4 * v.len() as u64);
    for &x in v {
        buf.extend_from_slice(&(x as f32).to_le_bytes());
    }
    put_key(buf, 3, FIXED64);
    buf.extend_from_slice(&min.to_le_bytes());
    put_key(buf, 4, FIXED64);
    buf.extend_from_slice(&max.to_le_bytes());
}

/// Append a `dfc.Event` message.
pub(crate) fn encode_event(
    buf: &mut Vec<u8>,
    t: f64,
    source: &str,
    event: &str,
    detail: &str,
    data: &str,
) {
    put_key(buf, 1, FIXED64);
    buf.extend_from_slice(&t.to_le_bytes());
    for (k, s) in [(2, source), (3, event), (4, detail), (5, data)] {
        if k == 5 && s.is_empty() {
            continue;
        }
        put_key(buf, k, LEN);
        put_varint(buf, s.len() as u64);
        buf.extend_from_slice(s.as_bytes());
    }
}

/// One field of a message as read.
enum Value<'a> {
    Varint,
    Fixed64([u8; 8]),
    Fixed32([u8; 4]),
    Bytes(&'a [u8]),
}

fn varint(data: &[u8], pos: &mut usize) -> Result<u64, String> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *data.get(*pos).ok_or("truncated varint")?;
        *pos += 1;
        v |= u64::from(b & 0x7f) << shift;
        if b < 0x80 {
            return Ok(v);
        }
    }
    Err("varint longer than 10 bytes".into())
}

/// Calls `f(number, value)` for every field of `data`.
fn fields<'a>(data: &'a [u8], mut f: impl FnMut(u32, Value<'a>)) -> Result<(), String> {
    let mut pos = 0;
    while pos < data.len() {
        let key = varint(data, &mut pos)?;
        let number = (key >> 3) as u32;
        let take = |pos: &mut usize, n: usize| -> Result<&'a [u8], String> {
            let s = data
                .get(*pos..*pos + n)
                .ok_or_else(|| format!("field {number} runs past the message"))?;
            *pos += n;
            Ok(s)
        };
        let v = match (key & 7) as u32 {
            0 => {
                varint(data, &mut pos)?;
                Value::Varint
            }
            FIXED64 => Value::Fixed64(take(&mut pos, 8)?.try_into().expect("8 bytes")),
            LEN => {
                let n = varint(data, &mut pos)? as usize;
                Value::Bytes(take(&mut pos, n)?)
            }
            FIXED32 => Value::Fixed32(take(&mut pos, 4)?.try_into().expect("4 bytes")),
            w => return Err(format!("field {number}: unsupported wire type {w}")),
        };
        f(number, v);
    }
    Ok(())
}

/// Decode a group message into `out` (one value per member, 0 when absent);
/// returns the time.
pub(crate) fn decode_scalars(data: &[u8], out: &mut [f64]) -> Result<f64, String> {
    out.fill(0.0);
    let mut t = 0.0;
    fields(data, |k, v| match (k, v) {
        (1, Value::Fixed64(b)) => t = f64::from_le_bytes(b),
        (k, Value::Fixed32(b)) if k >= 2 && ((k - 2) as usize) < out.len() => {
            out[(k - 2) as usize] = f64::from(f32::from_le_bytes(b));
        }
        _ => {}
    })?;
    Ok(t)
}

/// Decode a `dfc.Field` message's time and values (appended to `out`).
pub(crate) fn decode_field(data: &[u8], out: &mut Vec<f64>) -> Result<f64, String> {
    let mut t = 0.0;
    fields(data, |k, v| match (k, v) {
        (1, Value::Fixed64(b)) => t = f64::from_le_bytes(b),
        (2, Value::Bytes(b)) => out.extend(
            b.chunks_exact(4)
                .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]]))),
        ),
        (2, Value::Fixed32(b)) => out.push(f64::from(f32::from_le_bytes(b))),
        _ => {}
    })?;
    Ok(t)
}

/// A `dfc.Event` as decoded.
pub(crate) struct DecodedEvent {
    pub t: f64,
    pub source: String,
    pub event: String,
    pub detail: String,
    /// The typed form as JSON, empty when the event has none.
    pub data: String,
}

/// Decode a `dfc.Event`.
pub(crate) fn decode_event(data: &[u8]) -> Result<DecodedEvent, String> {
    let mut e = DecodedEvent {
        t: 0.0,
        source: String::new(),
        event: String::new(),
        detail: String::new(),
        data: String::new(),
    };
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    fields(data, |k, v| match (k, v) {
        (1, Value::Fixed64(b)) => e.t = f64::from_le_bytes(b),
        (2, Value::Bytes(b)) => e.source = text(b),
        (3, Value::Bytes(b)) => e.event = text(b),
        (4, Value::Bytes(b)) => e.detail = text(b),
        (5, Value::Bytes(b)) => e.data = text(b),
        _ => {}
    })?;
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_are_valid_and_unique() {
        let m = group_message(
            "Nodes",
            &[
                "mtc.int".into(),
                "mtc_int".into(),
                "t".into(),
                "3d".into(),
                "".into(),
            ],
        );
        let names: Vec<&str> = m.field.iter().map(|f| f.name()).collect();
        assert_eq!(names, ["t", "mtc_int", "mtc_int_2", "t_2", "_3d", "_"]);
        let numbers: Vec<i32> = m.field.iter().map(|f| f.number()).collect();
        assert_eq!(numbers, [1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn messages_round_trip_and_match_prost() {
        // The descriptor decodes as the FileDescriptorSet it claims to be.
        let set = file_descriptor_set(vec![field_message(), group_message("Nodes", &["a".into()])]);
        let back = FileDescriptorSet::decode(&set[..]).expect("descriptor");
        assert_eq!(back.file[0].package(), "dfc");
        assert_eq!(back.file[0].message_type[1].field[1].name(), "a");

        let (mut tpl, pos) = scalars_template(200);
        tpl[1..9].copy_from_slice(&1.25f64.to_le_bytes());
        tpl[pos[150]..pos[150] + 4].copy_from_slice(&(-3.5f32).to_le_bytes());
        let mut out = vec![9.0; 200];
        assert_eq!(decode_scalars(&tpl, &mut out), Ok(1.25));
        assert_eq!(out[150], -3.5);
        assert_eq!(out.iter().filter(|&&x| x == 0.0).count(), 199);

        let mut buf = Vec::new();
        encode_field(&mut buf, 0.5, &[1.0, f64::NAN, -2.0], 0.0, 1.0);
        let mut v = Vec::new();
        assert_eq!(decode_field(&buf, &mut v), Ok(0.5));
        assert_eq!(v[0], 1.0);
        assert!(v[1].is_nan());
        assert_eq!(v[2], -2.0);
        // A field message as prost would encode a struct of the same fields.
        #[derive(Clone, PartialEq, prost::Message)]
        struct Field {
            #[prost(double, tag = "1")]
            t: f64,
            #[prost(float, repeated, tag = "2")]
            values: Vec<f32>,
            #[prost(double, tag = "3")]
            min: f64,
            #[prost(double, tag = "4")]
            max: f64,
        }
        let f = Field::decode(&buf[..]).expect("prost decodes it");
        assert_eq!((f.t, f.values.len(), f.max), (0.5, 3, 1.0));
        let mut v = Vec::new();
        let theirs = Field {
            t: 2.0,
            values: vec![4.0, 5.0],
            min: 0.0,
            max: 0.0,
        }
        .encode_to_vec();
        assert_eq!(decode_field(&theirs, &mut v), Ok(2.0));
        assert_eq!(v, [4.0, 5.0]);

        let mut buf = Vec::new();
        encode_event(&mut buf, 1.5, "world", "caught", "at 0.2 m", "");
        let e = decode_event(&buf).unwrap();
        assert_eq!(
            (e.t, &*e.source, &*e.event, &*e.detail, &*e.data),
            (1.5, "world", "caught", "at 0.2 m", "")
        );
        buf.clear();
        encode_event(
            &mut buf,
            2.0,
            "world",
            "lost",
            "x=0.1",
            "{\"world\":\"plane\"}",
        );
        assert_eq!(decode_event(&buf).unwrap().data, "{\"world\":\"plane\"}");
        assert!(decode_field(&[0x0a, 0x05, 1], &mut v).is_err(), "truncated");
    }
}
