//! Diagnostics: every problem with its file, line, column, a stable [`Code`] and a
//! hint — shared by the parser (`spec`) and the compiler (`compile`).
//!
//! A [`Diagnostic`] points at a byte span of a source file held by a [`Sources`]
//! table; module expansion adds "while expanding" frames that point at the `use`
//! site, so a mistake inside a module file used twice is reported once per use.
//! Every code is a variant of [`Code`], with its stable string and a one-line
//! summary; `docs/diagnostics.md` is generated from them and the bad corpus.

use std::fmt::Write as _;
use std::ops::Range;

/// Defines [`Code`]: each variant with its stable name and a one-line summary.
macro_rules! codes {
    ($($(#[$doc:meta])* $v:ident = $name:literal, $summary:literal;)*) => {
        /// A stable diagnostic code (`dfc::NAME`).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Code {
            $($(#[$doc])* #[doc = $summary] $v,)*
        }

        impl Code {
            /// Every code, in the order of the table.
            pub const ALL: &'static [Code] = &[$(Code::$v),*];

            /// The stable string, e.g. `dfc::unknown-element`.
            pub fn as_str(self) -> &'static str {
                match self {
                    $(Code::$v => concat!("dfc::", $name),)*
                }
            }

            /// What triggers it, in one line.
            pub fn summary(self) -> &'static str {
                match self {
                    $(Code::$v => $summary,)*
                }
            }

            /// The code whose string is `s`.
            pub fn parse(s: &str) -> Option<Code> {
                Code::ALL.iter().copied().find(|c| c.as_str() == s)
            }
        }
    };
}

codes! {
    Io = "io", "A file cannot be read: missing, a directory, too large, or not UTF-8.";
    EmptyFile = "empty-file", "The file is empty or only whitespace.";
    BinaryFile = "binary-file", "The file contains NUL bytes: not a TOML text file.";
    TomlSyntax = "toml-syntax", "The text is not valid TOML.";
    UnknownSection = "unknown-section", "A top-level table is not one of the sections dfc knows.";
    UnknownKey = "unknown-key", "A key that the element's table does not have.";
    MissingKey = "missing-key", "A key the element needs is absent.";
    TypeMismatch = "type-mismatch", "A value of the wrong type: a string where a number is needed, and the like.";
    BadName = "bad-name", "A name that is not letters, digits, '_' and '-' joined by '.'.";
    MissingHeader = "missing-header", "The entry file has no [architecture] section, or has both [architecture] and [module].";
    BadDt = "bad-dt", "dt is not a positive number of seconds.";
    NonFinite = "non-finite", "NaN or an infinite number in the file, or a sum of values that overflows.";
    UnknownParam = "unknown-param", "A \"$param\" no module declares, or a binding of a parameter the module does not have.";
    UnboundParam = "unbound-param", "A module parameter without a default that the use site does not bind.";
    ParamKind = "param-kind", "A module parameter bound to a value of the wrong kind (a number for a name, or the reverse).";
    ModuleNotFound = "module-not-found", "The module file of a [use.NAME] cannot be read.";
    NotAModule = "not-a-module", "A [use.NAME] names an architecture file, not a module file.";
    ModuleCycle = "module-cycle", "A module uses itself, directly or through other modules.";
    ModuleDepth = "module-depth", "Module instances nest deeper than the limit.";
    ModuleInstances = "module-instances", "An architecture expands to more module instances than the limit (10 000), or to more elements (1 000 000).";
    PortInModule = "port-in-module", "A sensor or motor declared in a module file (ports belong to the architecture).";
    BadConstraint = "bad-constraint", "Constraint sugar with the wrong number of partners.";
    DuplicateName = "duplicate-name", "Two elements of any kind share one full name.";
    UnknownElement = "unknown-element", "A reference to a name that nothing defines.";
    Internal = "internal", "An inconsistency inside the checker (a bug in dfc, not in the file): please report it with the file.";
    WrongKind = "wrong-kind", "A name of one kind where another is needed (a node where a dimension is expected).";
    NotASignal = "not-a-signal", "A field, dimension or timing system used where a signal is read.";
    BadCouplingEnd = "bad-coupling-end", "A coupling end that is not a node or a field.";
    BadDimension = "bad-dimension", "A dimension with an empty range, a sample count below 2 or not whole, or an unusable spacing.";
    AbsurdSize = "absurd-size", "A dimension or the fields in all with more samples than the limit.";
    BadTau = "bad-tau", "A time constant that is not positive.";
    BadNoise = "bad-noise", "A negative noise standard deviation.";
    BadSigmoid = "bad-sigmoid", "A sigmoid steepness that is not positive.";
    BadKernel = "bad-kernel", "A lateral kernel whose width or truncation is unusable.";
    BadInput = "bad-input", "An input with no kind or two, a Gaussian on a node or with an unusable width, a non-positive 'within'.";
    OutOfRange = "out-of-range", "A constant Gaussian centre outside its dimension's range.";
    BadTiming = "bad-timing", "A timing parameter out of range (negative rates, substeps not a whole number from 1 to 1000).";
    BadPort = "bad-port", "A sensor's hold is not a whole number of steps in range, an array sensor's grid is not the world's, or an array sensor given a scalar sensor's hold or init.";
    EulerUnstable = "euler-unstable", "dt is at least twice an element's time scale: explicit Euler diverges.";
    EulerStability = "euler-stability", "dt exceeds an element's time scale: explicit Euler overshoots.";
    SignMismatch = "sign-mismatch", "A coupling declared excitatory or inhibitory with a weight of the other sign, or a negative c_inh.";
    WeakInhibition = "weak-inhibition", "An inhibitory coupling too weak to switch its target off (the inequality of sec. 2.2.2).";
    NeverActive = "never-active", "A node or field that no input can ever bring above threshold.";
    CosWithoutIntention = "cos-without-intention", "A condition-of-satisfaction node or field that can reach threshold while its own intention node is off.";
    DimensionMismatch = "dimension-mismatch", "A field-to-field coupling between dimensions of different units, or that do not overlap; a projection whose fields share no axis, or whose target axis could be read from two source axes.";
    BadAxis = "bad-axis", "A field over no dimension or more than three, or one twice; a per-axis value naming an axis the field does not span or missing one it needs; a readout of a field of several axes without its axis.";
    UnitMismatch = "unit-mismatch", "A signal read in a unit other than the one its reader needs: a sensor in cm as the centre of a Gaussian over a dimension in m, a motor in rad fed from m, select cases or timing inputs of different units.";
    UnknownUnit = "unknown-unit", "A unit string dfc does not know (\"meters\" for \"m\").";
    AlgebraicLoop = "algebraic-loop", "Selects that read each other in a cycle.";
    MissingPort = "missing-port", "A sensor the chosen world does not provide.";
    ExtraPort = "extra-port", "A motor the chosen world does not accept.";
    PortUnit = "port-unit", "A port declared in a unit other than the world's.";
    MissingSection = "missing-section", "A robot description file lacks a section it needs.";
    RobotValue = "robot-value", "A robot description value out of range: a non-positive length, speed or time, a zero axis, an angle out of bounds.";
    RobotLimits = "robot-limits", "A joint's position limits are empty (min not below max) or span more than two turns.";
    RobotStructure = "robot-structure", "The joints do not form CoRA's chain: a joint off the arm's line in the initial configuration, or an axis the IK cannot use.";
    RobotJointCount = "robot-joint-count", "A robot description without exactly eight joints (trunk + 7).";
    RobotModuleId = "robot-module-id", "A PowerCube module id outside the bus's range 1..31.";
    RobotDuplicateModule = "robot-duplicate-module", "Two joints with the same PowerCube module id.";
    RobotBitrate = "robot-bitrate", "A CAN bitrate the PowerCube modules do not support.";
    RobotWorkspace = "robot-workspace", "Part of the declared hitting workspace is out of the arm's reach or its joint limits.";
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Index of a file in [`Sources`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub u32);

/// All files read during one compilation.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    files: Vec<(String, String)>,
    /// Byte offset of the start of each line, per file (for fast line lookup: a
    /// broken file can have thousands of diagnostics).
    line_starts: Vec<Vec<usize>>,
    /// Whether each file is ASCII (then columns are byte offsets: a minified
    /// file can put thousands of diagnostics on one long line).
    ascii: Vec<bool>,
}

impl Sources {
    /// Add a file; returns its id.
    pub fn add(&mut self, path: String, text: String) -> FileId {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        self.ascii.push(text.is_ascii());
        self.files.push((path, text));
        self.line_starts.push(starts);
        FileId(self.files.len() as u32 - 1)
    }
    /// Path of a file as given.
    pub fn path(&self, id: FileId) -> &str {
        &self.files[id.0 as usize].0
    }
    /// Text of a file.
    pub fn text(&self, id: FileId) -> &str {
        &self.files[id.0 as usize].1
    }
    /// Every file, in the order read.
    pub fn iter(&self) -> impl Iterator<Item = (FileId, &str, &str)> {
        self.files
            .iter()
            .enumerate()
            .map(|(i, (p, t))| (FileId(i as u32), p.as_str(), t.as_str()))
    }
    /// 1-based line and column (in characters) of byte offset `at`.
    pub fn line_col(&self, id: FileId, at: usize) -> (usize, usize) {
        let text = self.text(id);
        let at = floor_char_boundary(text, at.min(text.len()));
        let starts = &self.line_starts[id.0 as usize];
        // The last line starting at or before `at`.
        let line = starts.partition_point(|&s| s <= at);
        let line_start = starts[line - 1];
        let col = if self.ascii[id.0 as usize] {
            at - line_start
        } else {
            text[line_start..at].chars().count()
        };
        (line, col + 1)
    }
    /// Text of 1-based line `line`, without its line break.
    pub fn line_text(&self, id: FileId, line: usize) -> Option<&str> {
        let text = self.text(id);
        let starts = &self.line_starts[id.0 as usize];
        let start = *starts.get(line.checked_sub(1)?)?;
        let end = starts.get(line).map_or(text.len(), |&e| e - 1);
        Some(text[start..end].trim_end_matches('\r'))
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Error or warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The architecture cannot be compiled.
    Error,
    /// Compiles, but probably not what was meant.
    Warning,
}

/// A place in a source file with a short message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    /// File.
    pub file: FileId,
    /// Byte range.
    pub span: Range<usize>,
    /// What is at that place.
    pub message: String,
}

impl Label {
    /// A label.
    pub fn new(file: FileId, span: Range<usize>, message: impl Into<String>) -> Self {
        Self {
            file,
            span,
            message: message.into(),
        }
    }
}

/// One problem found in an architecture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Stable code, e.g. `dfc::unknown-element`.
    pub code: Code,
    /// One-line description.
    pub message: String,
    /// Where (absent for problems with no place, e.g. an unreadable file).
    pub primary: Option<Label>,
    /// Related places.
    pub related: Vec<Label>,
    /// How to fix it.
    pub hint: Option<String>,
    /// Module expansion frames, innermost first ("while expanding ...").
    pub trace: Vec<Label>,
}

impl Diagnostic {
    /// An error.
    pub fn error(code: Code, message: impl Into<String>) -> Self {
        Self {
            severity: Severity::Error,
            code,
            message: message.into(),
            primary: None,
            related: Vec::new(),
            hint: None,
            trace: Vec::new(),
        }
    }
    /// A warning.
    pub fn warning(code: Code, message: impl Into<String>) -> Self {
        Self {
            severity: Severity::Warning,
            ..Self::error(code, message)
        }
    }
    /// Set the primary place.
    pub fn at(mut self, file: FileId, span: Range<usize>, message: impl Into<String>) -> Self {
        self.primary = Some(Label::new(file, span, message));
        self
    }
    /// Add a related place.
    pub fn related(mut self, file: FileId, span: Range<usize>, message: impl Into<String>) -> Self {
        self.related.push(Label::new(file, span, message));
        self
    }
    /// Set the hint.
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
    /// Set the expansion trace.
    pub fn with_trace(mut self, trace: &[Label]) -> Self {
        self.trace = trace.to_vec();
        self
    }
    /// Whether this is an error.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// The diagnostics of one compilation, with the sources they point into.
#[derive(Debug, Clone, Default)]
pub struct Diagnostics {
    /// The files read.
    pub sources: Sources,
    /// Problems, in source order.
    pub items: Vec<Diagnostic>,
}

impl Diagnostics {
    /// Number of errors.
    pub fn error_count(&self) -> usize {
        self.items.iter().filter(|d| d.is_error()).count()
    }
    /// Number of warnings.
    pub fn warning_count(&self) -> usize {
        self.items.len() - self.error_count()
    }
    /// Whether any error was found.
    pub fn has_errors(&self) -> bool {
        self.error_count() > 0
    }

    /// Sort by file, position and code, and drop exact duplicates.
    pub fn sort(&mut self) {
        let key = |d: &Diagnostic| {
            let (f, s) = d
                .primary
                .as_ref()
                .map_or((u32::MAX, 0), |l| (l.file.0, l.span.start));
            let t = d.trace.first().map_or(0, |l| l.span.start);
            (f, s, t, d.code, d.message.clone())
        };
        self.items.sort_by_key(key);
        self.items.dedup();
    }

    /// Render for a terminal, rustc style.
    pub fn render(&self) -> String {
        let mut out = String::new();
        for d in &self.items {
            render_one(&self.sources, d, &mut out);
        }
        if !self.items.is_empty() {
            let (e, w) = (self.error_count(), self.warning_count());
            let _ = writeln!(
                out,
                "{} error{}, {} warning{}",
                e,
                if e == 1 { "" } else { "s" },
                w,
                if w == 1 { "" } else { "s" }
            );
        }
        out
    }

    /// Render as one JSON document (for editors and CI).
    pub fn to_json(&self) -> serde_json::Value {
        let label = |l: &Label| {
            let (line, column) = self.sources.line_col(l.file, l.span.start);
            let (end_line, end_column) = self.sources.line_col(l.file, l.span.end);
            serde_json::json!({
                "file": self.sources.path(l.file),
                "line": line, "column": column,
                "end_line": end_line, "end_column": end_column,
                "message": l.message,
            })
        };
        let items: Vec<_> = self
            .items
            .iter()
            .map(|d| {
                let mut v = serde_json::json!({
                    "severity": match d.severity { Severity::Error => "error", Severity::Warning => "warning" },
                    "code": d.code.as_str(),
                    "message": d.message,
                    "hint": d.hint,
                    "related": d.related.iter().map(label).collect::<Vec<_>>(),
                    "trace": d.trace.iter().map(label).collect::<Vec<_>>(),
                });
                if let Some(p) = &d.primary {
                    let l = label(p);
                    for k in ["file", "line", "column", "end_line", "end_column"] {
                        v[k] = l[k].clone();
                    }
                    v["label"] = l["message"].clone();
                }
                v
            })
            .collect();
        serde_json::json!({
            "errors": self.error_count(),
            "warnings": self.warning_count(),
            "diagnostics": items,
        })
    }
}

fn render_one(src: &Sources, d: &Diagnostic, out: &mut String) {
    let sev = match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    let _ = writeln!(out, "{sev}[{}]: {}", d.code, d.message);
    if let Some(p) = &d.primary {
        snippet(src, p, '^', out);
    }
    for r in &d.related {
        snippet(src, r, '-', out);
    }
    if let Some(h) = &d.hint {
        let _ = writeln!(out, "   = hint: {h}");
    }
    for t in &d.trace {
        let (line, col) = src.line_col(t.file, t.span.start);
        let _ = writeln!(
            out,
            "   = note: {} ({}:{line}:{col})",
            t.message,
            src.path(t.file)
        );
    }
    out.push('\n');
}

fn snippet(src: &Sources, l: &Label, mark: char, out: &mut String) {
    let (line, col) = src.line_col(l.file, l.span.start);
    let _ = writeln!(out, "  --> {}:{line}:{col}", src.path(l.file));
    let Some(line_text) = src.line_text(l.file, line) else {
        return;
    };
    // Keep snippets readable for binary or minified input.
    let shown: String = line_text
        .chars()
        .take(160)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    let width = line.to_string().len();
    let (end_line, end_col) = src.line_col(l.file, l.span.end);
    let len = if end_line == line {
        end_col.saturating_sub(col).max(1)
    } else {
        shown.chars().count().saturating_sub(col - 1).max(1)
    };
    let pad = " ".repeat(width);
    let _ = writeln!(out, "{pad} |");
    let _ = writeln!(out, "{line} | {shown}");
    let _ = writeln!(
        out,
        "{pad} | {}{} {}",
        " ".repeat(col.saturating_sub(1).min(160)),
        mark.to_string().repeat(len.min(160)),
        l.message
    );
}

/// A number for a message, as a person writes it: rounded to 12 significant
/// digits, so that the last-bit noise of a sum (`-1.7999999999999998` for
/// `3 - 4.8`) is not shown while every digit anyone types survives; `-0` shown as
/// `0`; exponent form for huge or tiny magnitudes (`1e-200`, not two hundred
/// zeros).
pub fn show(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    // `{:.11e}` rounds to 12 significant digits; parsing it back gives the
    // nearest f64, which `{}` prints in its shortest form.
    let r: f64 = format!("{v:.11e}").parse().unwrap_or(v);
    let r = if r == 0.0 { 0.0 } else { r };
    let a = r.abs();
    if a != 0.0 && !(1e-6..1e15).contains(&a) {
        format!("{r:e}")
    } else {
        format!("{r}")
    }
}

/// The closest candidate to `name` by edit distance, if close enough to suggest.
/// Ties go to the alphabetically first candidate.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let a: Vec<char> = name.chars().collect();
    let limit = (a.len() / 3).max(1) + 1;
    let mut rows = (Vec::new(), Vec::new());
    candidates
        .into_iter()
        .filter_map(|c| levenshtein_within(&a, c, limit, &mut rows).map(|d| (d, c)))
        .min()
        .map(|(_, c)| c)
}

/// Edit distance of `a` and `b` if it is at most `limit`. Bounded so that a file
/// with thousands of misspelt names stays fast: candidates whose lengths differ by
/// more than `limit` are skipped, and a comparison stops once every entry of a
/// row exceeds `limit` (the distance can only grow from there).
fn levenshtein_within(
    a: &[char],
    b: &str,
    limit: usize,
    (prev, cur): &mut (Vec<usize>, Vec<usize>),
) -> Option<usize> {
    let n = b.chars().count();
    if a.len().abs_diff(n) > limit {
        return None;
    }
    prev.clear();
    prev.extend(0..=n);
    cur.clear();
    cur.resize(n + 1, 0);
    for (i, &ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        let mut best = cur[0];
        for (j, cb) in b.chars().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
            best = best.min(cur[j + 1]);
        }
        if best > limit {
            return None;
        }
        std::mem::swap(prev, cur);
    }
    Some(prev[n]).filter(|&d| d <= limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        let mut s = Sources::default();
        let f = s.add("a.toml".into(), "ab\ncdé\nf".into());
        assert_eq!(s.line_col(f, 0), (1, 1));
        assert_eq!(s.line_col(f, 4), (2, 2));
        assert_eq!(s.line_col(f, 8), (3, 1));
        assert_eq!(s.line_col(f, 9), (3, 2));
        assert_eq!(s.line_col(f, 99), (3, 2));
        // Inside the two bytes of 'é': the character's start.
        assert_eq!(s.line_col(f, 6), (2, 3));
        assert_eq!(s.line_text(f, 2), Some("cdé"));
        assert_eq!(s.line_text(f, 3), Some("f"));
        assert_eq!(s.line_text(f, 4), None);
        assert_eq!(s.line_text(f, 0), None);
        let g = s.add("b.toml".into(), "x\r\n\ny\n".into());
        assert_eq!(s.line_col(g, 1), (1, 2));
        assert_eq!(s.line_col(g, 3), (2, 1));
        assert_eq!(s.line_col(g, 7), (4, 1));
        assert_eq!(s.line_text(g, 1), Some("x"));
        assert_eq!(s.line_text(g, 4), Some(""));
        let e = s.add("e.toml".into(), String::new());
        assert_eq!(s.line_col(e, 0), (1, 1));
        assert_eq!(s.line_text(e, 1), Some(""));
    }

    #[test]
    fn codes_are_unique_and_parse_back() {
        let mut seen = std::collections::HashSet::new();
        for &c in Code::ALL {
            assert!(seen.insert(c.as_str()), "{c} twice");
            assert!(c.as_str().starts_with("dfc::"), "{c}");
            assert_eq!(Code::parse(c.as_str()), Some(c));
            assert!(c.summary().ends_with('.'), "{c}: {}", c.summary());
        }
        assert_eq!(Code::parse("dfc::nonsense"), None);
    }

    #[test]
    fn numbers_in_messages() {
        assert_eq!(show(0.02), "0.02");
        assert_eq!(show(-6.0), "-6");
        assert_eq!(show(1e-200), "1e-200");
        assert_eq!(show(-1e308), "-1e308");
        assert_eq!(show(f64::INFINITY), "inf");
        assert_eq!(show(0.0), "0");
        assert_eq!(show(-0.0), "0");
        assert_eq!(show(3.0 - 4.8), "-1.8");
        assert_eq!(show(0.1 + 0.2), "0.3");
        assert_eq!(show(-1.7999999999999998), "-1.8");
        assert_eq!(show(1.0 / 3.0), "0.333333333333");
        assert_eq!(show(123456.789), "123456.789");
        assert_eq!(show(f64::NAN), "NaN");
        assert_eq!(show(f64::MAX), "1.79769313486e308");
    }

    #[test]
    fn suggestions() {
        assert_eq!(
            did_you_mean("mtc.itn", ["mtc.int", "mtb.int", "task"]),
            Some("mtc.int")
        );
        assert_eq!(did_you_mean("zzz", ["mtc.int"]), None);
        assert_eq!(did_you_mean("tau", ["tua", "h"]), Some("tua"));
        assert_eq!(did_you_mean("nodes", SECTIONS_FOR_TEST), Some("node"));
        // Ties go to the first in order; a far-off length is never suggested.
        assert_eq!(did_you_mean("ab", ["bb", "aa"]), Some("aa"));
        assert_eq!(did_you_mean("a", ["abcdef"]), None);
    }

    const SECTIONS_FOR_TEST: [&str; 3] = ["node", "field", "couple"];

    #[test]
    fn bounded_distance_matches_the_full_one() {
        fn full(a: &str, b: &str) -> usize {
            let b: Vec<char> = b.chars().collect();
            let mut prev: Vec<usize> = (0..=b.len()).collect();
            for (i, ca) in a.chars().enumerate() {
                let mut cur = vec![i + 1; b.len() + 1];
                for (j, &cb) in b.iter().enumerate() {
                    cur[j + 1] = (prev[j] + usize::from(ca != cb))
                        .min(prev[j + 1] + 1)
                        .min(cur[j] + 1);
                }
                prev = cur;
            }
            prev[b.len()]
        }
        let words = [
            "",
            "a",
            "ab",
            "ba",
            "abc",
            "mtc.int",
            "mtb.int",
            "mm.up.int",
            "tua",
            "tau",
            "éa",
        ];
        let mut rows = (Vec::new(), Vec::new());
        for x in words {
            for y in words {
                let a: Vec<char> = x.chars().collect();
                for limit in 0..5 {
                    let d = full(x, y);
                    let want = (d <= limit).then_some(d);
                    assert_eq!(
                        levenshtein_within(&a, y, limit, &mut rows),
                        want,
                        "{x} {y} {limit}"
                    );
                }
            }
        }
    }
}
