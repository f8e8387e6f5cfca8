//! Between hnnc's types and the protocol's: file URIs and diagnostics.

use super::position::LineIndex;
use crate::check::Checked;
use crate::diag::{FileId, Severity};
use lsp_types::{DiagnosticRelatedInformation, DiagnosticSeverity, Location, NumberOrString, Uri};
use std::path::{Path, PathBuf};

/// `file:///a/b%20c.hnn` -> `/a/b c.hnn`; other schemes are not files.
pub fn uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file://")?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

/// An absolute path as a `file://` URI (relative paths are taken from the working folder).
pub fn path_to_uri(path: &Path) -> Option<Uri> {
    let abs = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().ok()?.join(path) };
    let mut s = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s.parse().ok()
}

/// The diagnostics of `file` as the protocol has them (hints and notes appended to the
/// message, secondary labels as related information).
pub fn diagnostics(checked: &Checked, file: Option<FileId>) -> Vec<lsp_types::Diagnostic> {
    let Some(file) = file else { return Vec::new() };
    let lines = LineIndex::new(checked.sources.text(file));
    checked
        .diagnostics
        .iter()
        .filter(|d| d.primary.as_ref().is_none_or(|p| p.file == file))
        .map(|d| diagnostic(checked, &lines, d))
        .collect()
}

/// One diagnostic of the file that `lines` indexes.
pub fn diagnostic(checked: &Checked, lines: &LineIndex, d: &crate::diag::Diagnostic) -> lsp_types::Diagnostic {
    let range = d.primary.as_ref().map_or_else(Default::default, |p| lines.range(p.span.start, p.span.end));
    let mut message = d.message.clone();
    for h in &d.hints {
        message.push_str(&format!("\nhelp: {h}"));
    }
    for n in &d.notes {
        message.push_str(&format!("\nnote: {n}"));
    }
    let related: Vec<DiagnosticRelatedInformation> = d
        .secondary
        .iter()
        .filter_map(|l| {
            let other = LineIndex::new(checked.sources.text(l.file));
            let uri = path_to_uri(Path::new(checked.sources.name(l.file)))?;
            Some(DiagnosticRelatedInformation {
                location: Location { uri, range: other.range(l.span.start, l.span.end) },
                message: l.message.clone(),
            })
        })
        .collect();
    lsp_types::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(d.code.as_str().to_string())),
        source: Some("hnnc".to_string()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        ..Default::default()
    }
}
