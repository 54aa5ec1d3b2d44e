//! The project's diagnostics, for robot files: the one place `src/robot/` imports
//! them.

pub(crate) use crate::diag::{Code, Diagnostic, Diagnostics, FileId, did_you_mean, show};

use std::ops::Range;

/// A serde error on a robot-file value as a located diagnostic with a hint: the
/// wording of architecture files, pointing at the shipped file where serde's
/// message leaves nothing better to say.
pub(crate) fn serde_diag(file: FileId, span: Range<usize>, message: &str) -> Diagnostic {
    let d = crate::spec::read::serde_diag(file, span, message);
    if d.hint.is_some() {
        d
    } else {
        d.hint("see robots/cora.toml for the format")
    }
}
