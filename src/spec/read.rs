//! Reading one file: TOML syntax → spanned tree → one struct per element.

use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use super::*;
use crate::diag::{Code, Diagnostic, FileId, did_you_mean};

/// An element as written: its name, the span of the name, the span of its table.
#[derive(Debug, Clone)]
pub struct Item<T> {
    /// Name as written (the key).
    pub name: String,
    /// Span of the key.
    pub name_span: Range<usize>,
    /// Span of the element's table.
    pub span: Range<usize>,
    /// The element.
    pub spec: T,
}

/// The sections of one file, each element read on its own.
#[derive(Debug, Clone, Default)]
pub struct ParsedFile {
    /// The file.
    pub file: FileId,
    /// `[architecture]` and the span of the section key.
    pub architecture: Option<(ArchitectureSpec, Range<usize>)>,
    /// `[module]` and the span of the section key.
    pub module: Option<(ModuleSpec, Range<usize>)>,
    /// `[defaults]`.
    pub defaults: Option<DefaultsSpec>,
    /// `[dimension.*]`.
    pub dimensions: Vec<Item<DimensionSpec>>,
    /// `[node.*]`.
    pub nodes: Vec<Item<NodeSpec>>,
    /// `[field.*]`.
    pub fields: Vec<Item<FieldSpec>>,
    /// `[[couple]]` (names are empty).
    pub couples: Vec<Item<CoupleSpec>>,
    /// `[readout.*]`.
    pub readouts: Vec<Item<ReadoutSpec>>,
    /// `[timing.*]`.
    pub timings: Vec<Item<TimingSpec>>,
    /// `[select.*]`.
    pub selects: Vec<Item<SelectSpec>>,
    /// `[sensor.*]`.
    pub sensors: Vec<Item<SensorSpec>>,
    /// `[motor.*]`.
    pub motors: Vec<Item<MotorSpec>>,
    /// `[use.*]`.
    pub uses: Vec<Item<UseSpec>>,
    /// `[precondition.*]`.
    pub preconditions: Vec<Item<PreconditionSpec>>,
    /// `[suppression.*]`.
    pub suppressions: Vec<Item<SuppressionSpec>>,
    /// `[competition.*]`.
    pub competitions: Vec<Item<CompetitionSpec>>,
}

/// The section names a file may contain.
pub const SECTIONS: [&str; 16] = [
    "architecture",
    "module",
    "defaults",
    "dimension",
    "node",
    "field",
    "couple",
    "readout",
    "timing",
    "select",
    "sensor",
    "motor",
    "use",
    "precondition",
    "suppression",
    "competition",
];

/// Read one file. Never fails: problems come back as diagnostics beside whatever
/// could be read.
pub fn parse_file(file: FileId, text: &str) -> (ParsedFile, Vec<Diagnostic>) {
    let mut out = ParsedFile {
        file,
        ..ParsedFile::default()
    };
    let mut diags = Vec::new();
    if text.trim().is_empty() {
        diags.push(
            Diagnostic::error(Code::EmptyFile, "the file is empty")
                .at(file, 0..0, "nothing here")
                .hint(
                    "an architecture file starts with [architecture] name = \"...\" and dt = ...",
                ),
        );
        return (out, diags);
    }
    if let Some(at) = text.find('\0') {
        diags.push(
            Diagnostic::error(
                Code::BinaryFile,
                "the file contains NUL bytes: not a TOML text file",
            )
            .at(file, at..at + 1, "NUL byte")
            .hint("give the path of an architecture .toml file"),
        );
        return (out, diags);
    }
    let (root, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        for e in errors {
            let span = e.span().unwrap_or(0..0);
            diags.push(
                Diagnostic::error(
                    Code::TomlSyntax,
                    format!("TOML syntax: {}", first_line(e.message())),
                )
                .at(file, span, "here")
                .hint("see https://toml.io for the syntax"),
            );
        }
        return (out, diags);
    }
    let r = Reader {
        file,
        diags: &mut diags,
    };
    r.read_root(root.into_inner(), &mut out);
    (out, diags)
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s).trim()
}

struct Reader<'d> {
    file: FileId,
    diags: &'d mut Vec<Diagnostic>,
}

impl Reader<'_> {
    fn read_root(mut self, root: DeTable<'_>, out: &mut ParsedFile) {
        for (key, value) in root {
            let key_span = key.span();
            let name = key.into_inner();
            match name.as_ref() {
                "architecture" => {
                    if let Some(s) = self.de(value) {
                        out.architecture = Some((s, key_span));
                    }
                }
                "module" => {
                    if let Some(s) = self.de(value) {
                        out.module = Some((s, key_span));
                    }
                }
                "defaults" => out.defaults = self.de(value),
                "dimension" => out.dimensions = self.map(value, &name),
                "node" => out.nodes = self.map(value, &name),
                "field" => out.fields = self.map(value, &name),
                "readout" => out.readouts = self.map(value, &name),
                "timing" => out.timings = self.map(value, &name),
                "select" => out.selects = self.map(value, &name),
                "sensor" => out.sensors = self.map(value, &name),
                "motor" => out.motors = self.map(value, &name),
                "use" => out.uses = self.map(value, &name),
                "precondition" => out.preconditions = self.map(value, &name),
                "suppression" => out.suppressions = self.map(value, &name),
                "competition" => out.competitions = self.map(value, &name),
                "couple" => out.couples = self.array(value),
                other => {
                    let mut d = Diagnostic::error(
                        Code::UnknownSection,
                        format!("unknown section '{other}'"),
                    )
                    .at(self.file, key_span, "not a section dfc knows");
                    d = match did_you_mean(other, SECTIONS) {
                        Some(s) => d.hint(format!("did you mean '{s}'?")),
                        None => d.hint(format!("sections are: {}", SECTIONS.join(", "))),
                    };
                    self.diags.push(d);
                }
            }
        }
    }

    fn map<T: DeserializeOwned>(
        &mut self,
        value: Spanned<DeValue<'_>>,
        section: &str,
    ) -> Vec<Item<T>> {
        let span = value.span();
        let DeValue::Table(table) = value.into_inner() else {
            self.diags.push(
                Diagnostic::error(
                    Code::TypeMismatch,
                    format!("'{section}' must be a table of named elements"),
                )
                .at(self.file, span, "not a table")
                .hint(format!(
                    "write [{section}.NAME] with the element's keys below it"
                )),
            );
            return Vec::new();
        };
        let mut items = Vec::new();
        for (key, v) in table {
            let name_span = key.span();
            let name = key.into_inner().into_owned();
            let span = v.span();
            if !valid_name(&name) {
                self.diags.push(
                    Diagnostic::error(
                        Code::BadName,
                        format!("'{name}' is not a valid element name"),
                    )
                    .at(self.file, name_span.clone(), "here")
                    .hint("names are letters, digits, '_' and '-', with '.' between parts"),
                );
                continue;
            }
            if let Some(spec) = self.de(v) {
                items.push(Item {
                    name,
                    name_span,
                    span,
                    spec,
                });
            }
        }
        items
    }

    fn array<T: DeserializeOwned>(&mut self, value: Spanned<DeValue<'_>>) -> Vec<Item<T>> {
        let span = value.span();
        let DeValue::Array(arr) = value.into_inner() else {
            self.diags.push(
                Diagnostic::error(Code::TypeMismatch, "'couple' must be an array of tables")
                    .at(self.file, span, "not an array")
                    .hint("write each coupling as [[couple]] with from, to and weight"),
            );
            return Vec::new();
        };
        let mut items = Vec::new();
        for v in arr {
            let span = v.span();
            if let Some(spec) = self.de(v) {
                items.push(Item {
                    name: String::new(),
                    name_span: span.clone(),
                    span,
                    spec,
                });
            }
        }
        items
    }

    fn de<T: DeserializeOwned>(&mut self, value: Spanned<DeValue<'_>>) -> Option<T> {
        let span = value.span();
        match T::deserialize(ValueDeserializer::from(value)) {
            Ok(v) => Some(v),
            Err(e) => {
                let at = e.span().unwrap_or(span);
                self.diags.push(serde_diag(self.file, at, e.message()));
                None
            }
        }
    }
}

/// Names: parts of `[A-Za-z0-9_-]+` joined by '.'.
pub(crate) fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.split('.').all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        })
}

/// Turn serde's message into a diagnostic with a code and a hint (also used for
/// robot description files).
pub(crate) fn serde_diag(file: FileId, span: Range<usize>, message: &str) -> Diagnostic {
    let msg = first_line(message);
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let (field, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let d = Diagnostic::error(Code::UnknownKey, format!("unknown key '{field}'")).at(
            file,
            span,
            "not a key of this element",
        );
        return match did_you_mean(field, expected.iter().copied()) {
            Some(s) => d.hint(format!("did you mean '{s}'?")),
            None if !expected.is_empty() => {
                d.hint(format!("keys here are: {}", expected.join(", ")))
            }
            None => d,
        };
    }
    if let Some(rest) = msg.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or(rest);
        return Diagnostic::error(Code::MissingKey, format!("missing key '{field}'"))
            .at(file, span, format!("needs '{field}'"))
            .hint(format!("add {field} = ... to this table"));
    }
    if msg.contains("untagged enum Num") {
        return Diagnostic::error(Code::TypeMismatch, "expected a number")
            .at(file, span, "not a number")
            .hint("write a number, or \"$param\" in a module file");
    }
    if msg.contains("untagged enum Sig") {
        return Diagnostic::error(Code::TypeMismatch, "expected a signal: a number or a name")
            .at(file, span, "not a signal")
            .hint(
                "write a number or the name of a sensor, node, readout, select or timing variable",
            );
    }
    if let Some(rest) = msg.strip_prefix("invalid type: ")
        && let Some((found, expected)) = rest.rsplit_once(", expected ")
    {
        // serde names Rust types; say what to write instead.
        let expected = match expected {
            "f64" | "f32" => "a number",
            "i64" | "u64" | "u32" | "u16" | "u8" => "an integer",
            "a boolean" | "bool" => "true or false",
            "a string" | "String" => "a quoted string",
            other => other,
        };
        return Diagnostic::error(
            Code::TypeMismatch,
            format!("expected {expected}, found {found}"),
        )
        .at(file, span, format!("needs {expected}"));
    }
    Diagnostic::error(Code::TypeMismatch, msg.to_string()).at(file, span, "here")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_elements_and_reports_each_bad_one() {
        let text = r#"
[architecture]
name = "t"
dt = 0.02
[node.a]
tua = 1.0
[node.b]
self = 4.0
[field.f]
tau = 0.1
"#;
        let (p, mut d) = parse_file(FileId(0), text);
        // Sections come out in the spanned tree's key order, not the file's.
        d.sort_by_key(|d| d.primary.as_ref().map(|l| l.span.start));
        assert_eq!(p.nodes.len(), 1);
        assert_eq!(p.nodes[0].name, "b");
        assert_eq!(d.len(), 2, "{d:#?}");
        assert_eq!(d[0].code, Code::UnknownKey);
        assert_eq!(d[0].hint.as_deref(), Some("did you mean 'tau'?"));
        assert_eq!(d[1].code, Code::MissingKey);
        let span = d[0].primary.as_ref().unwrap().span.clone();
        assert_eq!(&text[span], "tua");
    }

    #[test]
    fn wrong_types_say_what_to_write() {
        let (_, d) = parse_file(FileId(0), "[architecture]\nname = \"t\"\ndt = \"fast\"\n");
        assert_eq!(d.len(), 1, "{d:#?}");
        assert_eq!(d[0].code, Code::TypeMismatch);
        assert_eq!(d[0].message, "expected a number, found string \"fast\"");
        let (_, d) = parse_file(FileId(0), "[architecture]\nname = 3\ndt = 0.02\n");
        assert_eq!(d[0].message, "expected a quoted string, found integer `3`");
    }

    #[test]
    fn syntax_errors_have_spans() {
        let (_, d) = parse_file(FileId(0), "[node.a\nx = 1");
        assert_eq!(d[0].code, Code::TomlSyntax);
        assert!(d[0].primary.is_some());
    }
}
