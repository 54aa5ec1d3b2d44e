//! Units inside an architecture, checked without a world.
//!
//! Every signal has a unit: a sensor's `unit`; a readout the unit of its field's
//! dimension; a timing system's `x`, `y`, `x_init`, `x_target` and `x_post` the
//! unit of its target (or of `current` or `post`, whichever is known), its
//! `half_cycle` seconds; a select the unit of its values; a node's output `1`;
//! a number any unit. A unit that was not written (a sensor, motor or dimension
//! without `unit`) is unknown and matches anything, so files written before units
//! were checked keep checking; a written unit must be one of [`KNOWN`]. There is
//! no conversion: `cm` against `m` is a mismatch to fix in the file, not a factor
//! to apply silently.
//!
//! Checked: a Gaussian's centre against its field's dimension, a motor against
//! the signal it sends, the values of a select against each other, a timing
//! system's target, current state and posture against each other and its
//! half-cycle and time-to-impact against seconds, and the two signals of `near`.

use super::Checker;
use crate::compile::ir::*;
use crate::diag::{Code, Label, did_you_mean};
use crate::plan::{Signal, TimingVar};

/// The units dfc knows. Unit strings are compared as written, so each quantity
/// has one spelling.
pub(crate) const KNOWN: &[&str] = &[
    "1", "m", "cm", "mm", "km", "s", "ms", "min", "h", "Hz", "rad", "deg", "m/s", "cm/s", "mm/s",
    "rad/s", "deg/s", "m/s^2", "rad/s^2", "N", "Nm", "kg", "V", "A", "K", "px", "%",
];

/// Seconds, the unit of half-cycle times and times-to-impact.
const SECONDS: &str = "s";

/// What [`Checker::units`] needs of the resolution.
pub(super) struct Resolved<'a> {
    /// Each signal of the arena, resolved where it could be.
    pub(super) signals: &'a [Option<Signal>],
    /// The dimension of each field.
    pub(super) field_dims: &'a [Option<Vec<DimId>>],
    /// The field of each readout.
    pub(super) readout_fields: &'a [Option<crate::plan::FieldId>],
    /// The axis each readout reads.
    pub(super) readout_axes: &'a [Option<usize>],
}

/// Units of the elements whose unit follows from what they read.
struct Inferred {
    timing: Vec<Option<String>>,
    select: Vec<Option<String>>,
}

impl Checker<'_> {
    /// Unknown unit strings, then every unit comparison of the module doc.
    pub(super) fn units(&mut self, ir: &Ir, r: &Resolved<'_>) {
        let written = ir
            .sensors
            .iter()
            .map(|s| (&s.unit, &s.unit_at))
            .chain(ir.motors.iter().map(|m| (&m.unit, &m.unit_at)))
            .chain(ir.dims.iter().map(|d| (&d.unit, &d.unit_at)));
        for (unit, at) in written {
            let Some(at) = at else { continue };
            if KNOWN.contains(&unit.as_str()) {
                continue;
            }
            let mut d = at.error(
                Code::UnknownUnit,
                format!("unknown unit '{unit}'"),
                "not a unit dfc knows",
            );
            d = match did_you_mean(unit, KNOWN.iter().copied()).or_else(|| spelled_out(unit)) {
                Some(s) => d.hint(format!(
                    "did you mean '{s}'? Known units: {}",
                    KNOWN.join(", ")
                )),
                None => d.hint(format!("known units: {}", KNOWN.join(", "))),
            };
            self.diags.push(d);
        }
        let inf = infer(ir, r);
        let unit = |s: SigId| unit_of(ir, r, &inf, s);
        let place = |s: SigId, fallback: &Origin| match &ir.signals[s.index()] {
            SigIr::Ref(rf) => rf.at.clone(),
            SigIr::Lit(_) => fallback.clone(),
        };
        let mut found = Vec::new();
        // Gaussian centres and `near` pairs.
        for (f, dims) in ir.fields.iter().zip(r.field_dims) {
            for i in &f.inputs {
                match &i.kind {
                    InputKind::Gauss { centers, .. } => {
                        for (a, center) in centers.iter().enumerate() {
                            let dim = dims
                                .as_ref()
                                .and_then(|d| d.get(a))
                                .map(|d| &ir.dims[d.index()]);
                            let (Some(center), Some(d)) =
                                (center, dim.filter(|d| d.unit_at.is_some()))
                            else {
                                continue;
                            };
                            let Some(u) = unit(*center) else {
                                continue;
                            };
                            if u != d.unit {
                                let (what, notes) = source(ir, r, *center, &u);
                                let mut diag = place(*center, &i.at)
                                .error(
                                    Code::UnitMismatch,
                                    format!(
                                        "the centre of this Gaussian{what} is in '{u}', but field '{}' spans '{}' in '{}'",
                                        f.name, d.name, d.unit
                                    ),
                                    format!("in '{u}'"),
                                )
                                .related(d.at.file, d.unit_at.as_ref().map_or(d.at.span.clone(), |a| a.span.clone()), format!("'{}' is in '{}'", d.name, d.unit))
                                .hint(format!("centre it on a signal in '{}' (dfc does not convert units), or change the unit of one of them", d.unit));
                                diag.related.extend(notes);
                                found.push(diag);
                            }
                        }
                    }
                    InputKind::Near { a, b, .. } => {
                        found.extend(pair(&unit, &place, *a, *b, &i.at))
                    }
                    _ => {}
                }
            }
        }
        for n in &ir.nodes {
            for i in &n.inputs {
                if let InputKind::Near { a, b, .. } = &i.kind {
                    found.extend(pair(&unit, &place, *a, *b, &i.at));
                }
            }
        }
        // Motors.
        for m in &ir.motors {
            let (Some(m_at), Some(u)) = (&m.unit_at, unit(m.from)) else {
                continue;
            };
            if u != m.unit {
                let (what, notes) = source(ir, r, m.from, &u);
                let mut diag = place(m.from, &m.at)
                    .error(
                        Code::UnitMismatch,
                        format!(
                            "motor '{}' takes '{}' but is sent a signal{what} in '{u}'",
                            m.name, m.unit
                        ),
                        format!("in '{u}'"),
                    )
                    .related(
                        m_at.file,
                        m_at.span.clone(),
                        format!("the motor is in '{}'", m.unit),
                    )
                    .hint(format!(
                        "send it a signal in '{}' (dfc does not convert units)",
                        m.unit
                    ));
                diag.related.extend(notes);
                found.push(diag);
            }
        }
        // Selects: every value in one unit.
        for s in &ir.selects {
            let values: Vec<SigId> = s.cases.iter().map(|c| c.1).chain([s.default]).collect();
            let values = values.into_iter().map(|v| (v, ()));
            if let Some(((v0, u0, ()), (v, u, ()))) = first_mismatch(values, &unit) {
                let at0 = place(v0, &s.at);
                found.push(
                    place(v, &s.at)
                        .error(
                            Code::UnitMismatch,
                            format!(
                                "select '{}' chooses between values in '{u0}' and in '{u}'",
                                s.name
                            ),
                            format!("in '{u}'"),
                        )
                        .related(at0.file, at0.span, format!("in '{u0}'"))
                        .hint("the values of a select replace one another, so they need one unit"),
                );
            }
        }
        // Timing systems.
        for t in &ir.timings {
            let rd = &t.reads;
            let lengths = [
                (rd.target, "target"),
                (rd.current, "current"),
                (rd.post, "post"),
            ];
            if let Some(((v0, u0, w0), (v, u, what))) = first_mismatch(lengths, &unit) {
                let at0 = place(v0, &t.at);
                found.push(
                    place(v, &t.at)
                        .error(
                            Code::UnitMismatch,
                            format!(
                                "timing '{}' reads its {w0} in '{u0}' but its {what} in '{u}'",
                                t.name
                            ),
                            format!("in '{u}'"),
                        )
                        .related(at0.file, at0.span, format!("{w0} in '{u0}'"))
                        .hint("target, current state and posture of one movement share its unit"),
                );
            }
            for (v, what) in [
                (rd.half_cycle, "half_cycle"),
                (rd.time_to_impact, "time_to_impact"),
            ] {
                let Some(u) = unit(v) else { continue };
                if u != SECONDS {
                    found.push(
                        place(v, &t.at)
                            .error(
                                Code::UnitMismatch,
                                format!("timing '{}' reads its {what} in '{u}', but it is a time in 's'", t.name),
                                format!("in '{u}'"),
                            )
                            .hint(format!("give {what} a signal in seconds")),
                    );
                }
            }
        }
        self.diags.append(&mut found);
    }
}

/// A long-hand spelling of a known unit ("meters" → "m"), for the hint.
fn spelled_out(unit: &str) -> Option<&'static str> {
    let u = unit.to_ascii_lowercase();
    let u = u.trim_end_matches('s');
    Some(match u {
        "meter" | "metre" => "m",
        "centimeter" | "centimetre" => "cm",
        "millimeter" | "millimetre" => "mm",
        "second" | "sec" => "s",
        "millisecond" => "ms",
        "radian" => "rad",
        "degree" => "deg",
        "" | "none" | "dimensionles" | "unitles" => "1",
        _ => return None,
    })
}

/// What signal `s` (in unit `u`) is, for a message (`" (sensor 'hand.x')"`, or
/// nothing for a name written on the spot), and the places that explain its unit:
/// the module parameter binding it came through, the sensor's `unit`.
fn source(ir: &Ir, r: &Resolved<'_>, s: SigId, u: &str) -> (String, Vec<Label>) {
    let mut notes = Vec::new();
    let SigIr::Ref(rf) = &ir.signals[s.index()] else {
        return (String::new(), notes);
    };
    if let Some(via) = &rf.via {
        notes.push(Label::new(
            via.at.file,
            via.at.span.clone(),
            format!("`{}` is bound to '{}' here", via.param, via.written),
        ));
    }
    let what = match r.signals[s.index()] {
        Some(Signal::Sensor(i)) => {
            let sensor = &ir.sensors[i.index()];
            let at = sensor.unit_at.as_ref().unwrap_or(&sensor.at);
            notes.push(Label::new(
                at.file,
                at.span.clone(),
                format!("sensor '{}' is in '{u}'", sensor.name),
            ));
            format!(" (sensor '{}')", sensor.name)
        }
        _ if rf.via.is_some() => format!(" ('{}')", rf.name),
        _ => String::new(),
    };
    (what, notes)
}

/// The two signals of a `near` input compared.
/// A signal with its known unit and a label for the message.
type Known<T> = (SigId, String, T);

/// Of signals that must share a unit, the first with a known unit and the first
/// whose known unit differs from it (each with its label `T`), if any.
fn first_mismatch<T>(
    signals: impl IntoIterator<Item = (SigId, T)>,
    unit: &impl Fn(SigId) -> Option<String>,
) -> Option<(Known<T>, Known<T>)> {
    let mut known = signals
        .into_iter()
        .filter_map(|(v, label)| unit(v).map(|u| (v, u, label)));
    let first = known.next()?;
    let other = known.find(|(_, u, _)| *u != first.1)?;
    Some((first, other))
}

fn pair(
    unit: &impl Fn(SigId) -> Option<String>,
    place: &impl Fn(SigId, &Origin) -> Origin,
    a: SigId,
    b: SigId,
    at: &Origin,
) -> Option<crate::diag::Diagnostic> {
    let (ua, ub) = (unit(a)?, unit(b)?);
    (ua != ub).then(|| {
        let pa = place(a, at);
        place(b, at)
            .error(
                Code::UnitMismatch,
                format!("'near' compares a signal in '{ua}' with one in '{ub}'"),
                format!("in '{ub}'"),
            )
            .related(pa.file, pa.span, format!("in '{ua}'"))
            .hint("the distance of two signals needs one unit; 'within' is in it too")
    })
}

/// The unit of signal `s`, `None` when unknown (a number, an unwritten unit, an
/// unresolved name).
fn unit_of(ir: &Ir, r: &Resolved<'_>, inf: &Inferred, s: SigId) -> Option<String> {
    match r.signals[s.index()]? {
        Signal::Const(_) => None,
        Signal::Sensor(i) => {
            let s = &ir.sensors[i.index()];
            s.unit_at.as_ref().map(|_| s.unit.clone())
        }
        Signal::NodeOutput(_) | Signal::NodeActivation(_) => Some("1".into()),
        Signal::Readout(i) => {
            let f = r.readout_fields[i.index()]?;
            let axis = r.readout_axes[i.index()]?;
            let d = &ir.dims[r.field_dims[f.index()].as_ref()?.get(axis)?.index()];
            d.unit_at.as_ref().map(|_| d.unit.clone())
        }
        Signal::Timing(_, TimingVar::HalfCycle) => Some(SECONDS.into()),
        Signal::Timing(t, _) => inf.timing[t.index()].clone(),
        Signal::Select(i) => inf.select[i.index()].clone(),
    }
}

/// The units of timing systems and selects, which read each other: propagated
/// until nothing changes (each pass fixes at least one more, or none).
fn infer(ir: &Ir, r: &Resolved<'_>) -> Inferred {
    let mut inf = Inferred {
        timing: vec![None; ir.timings.len()],
        select: vec![None; ir.selects.len()],
    };
    for _ in 0..=ir.timings.len() + ir.selects.len() {
        let mut changed = false;
        for (k, t) in ir.timings.iter().enumerate() {
            if inf.timing[k].is_some() {
                continue;
            }
            let rd = &t.reads;
            let u = [rd.target, rd.current, rd.post]
                .into_iter()
                .find_map(|s| unit_of(ir, r, &inf, s));
            if u.is_some() {
                inf.timing[k] = u;
                changed = true;
            }
        }
        for (k, s) in ir.selects.iter().enumerate() {
            if inf.select[k].is_some() {
                continue;
            }
            let u = s
                .cases
                .iter()
                .map(|c| c.1)
                .chain([s.default])
                .find_map(|v| unit_of(ir, r, &inf, v));
            if u.is_some() {
                inf.select[k] = u;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    inf
}
