//! Diagnostics: every problem with its file, line, column, a stable code and a hint.
//!
//! A [`Diagnostic`] points at a byte span of a source file held by a [`Sources`]
//! table; module expansion adds "while expanding" frames that point at the `use`
//! site, so a mistake inside a module file used twice is reported once per use.

use std::fmt::Write as _;
use std::ops::Range;

/// Index of a file in [`Sources`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub u32);

/// All files read during one compilation.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    files: Vec<(String, String)>,
}

impl Sources {
    /// Add a file; returns its id.
    pub fn add(&mut self, path: String, text: String) -> FileId {
        self.files.push((path, text));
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
        let before = &text[..at];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (line, text[line_start..at].chars().count() + 1)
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
    pub code: &'static str,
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
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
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
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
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
                    "code": d.code,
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
    let text = src.text(l.file);
    let Some(line_text) = text.lines().nth(line - 1) else {
        return;
    };
    let line_text = line_text.trim_end_matches('\r');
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

/// The closest candidate to `name` by edit distance, if close enough to suggest.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1) + 1;
    candidates
        .into_iter()
        .map(|c| (levenshtein(name, c), c))
        .filter(|&(d, _)| d <= limit)
        .min()
        .map(|(_, c)| c)
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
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
    }

    #[test]
    fn suggestions() {
        assert_eq!(
            did_you_mean("mtc.itn", ["mtc.int", "mtb.int", "task"]),
            Some("mtc.int")
        );
        assert_eq!(did_you_mean("zzz", ["mtc.int"]), None);
    }
}
