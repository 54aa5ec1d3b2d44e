//! The project's diagnostics, for robot files: the one place `src/robot/` imports
//! them (they are moving from `compile::diag` to `crate::diag`).

pub(crate) use crate::compile::diag::{Diagnostic, Diagnostics, FileId, did_you_mean};

use std::ops::Range;

/// A serde error on a robot-file value as a located diagnostic with a hint (the
/// same wording as architecture files).
pub(crate) fn serde_diag(file: FileId, span: Range<usize>, message: &str) -> Diagnostic {
    let msg = message.lines().next().unwrap_or(message).trim();
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let (field, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let d = Diagnostic::error("dfc::unknown-key", format!("unknown key '{field}'")).at(
            file,
            span,
            "not a key of this table",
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
        return Diagnostic::error("dfc::missing-key", format!("missing key '{field}'"))
            .at(file, span, format!("needs '{field}'"))
            .hint(format!("add {field} = ... to this table"));
    }
    if let Some(rest) = msg.strip_prefix("invalid type: ")
        && let Some((found, expected)) = rest.rsplit_once(", expected ")
    {
        let expected = match expected {
            "f64" | "f32" => "a number",
            "i64" | "u32" | "u8" => "an integer",
            "a boolean" | "bool" => "true or false",
            "a string" | "String" => "a quoted string",
            other => other,
        };
        return Diagnostic::error(
            "dfc::type-mismatch",
            format!("expected {expected}, found {found}"),
        )
        .at(file, span, format!("needs {expected}"))
        .hint(format!("write {expected} here (see robots/cora.toml)"));
    }
    Diagnostic::error("dfc::type-mismatch", msg.to_string())
        .at(file, span, "here")
        .hint("see robots/cora.toml for the format")
}
