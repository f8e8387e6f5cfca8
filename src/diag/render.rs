//! The two renderings of a [`Diagnostic`]: codespan for people, JSON for tools.

use super::{Diagnostic, LineCol, Severity, SourceMap};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::term::{self, Config, Styles, StylesWriter, termcolor};

/// Renders diagnostics the way rustc does. `colour` adds terminal colours.
pub fn render_terminal(map: &SourceMap, diagnostics: &[Diagnostic], colour: bool) -> String {
    let config = Config::default();
    let mut out = String::new();
    for d in diagnostics {
        let cs = to_codespan(map, d);
        if colour {
            let mut buffer = termcolor::Buffer::ansi();
            let styles = Styles::default();
            let mut writer = StylesWriter::new(&mut buffer, &styles);
            if term::emit_to_write_style(&mut writer, &config, map, &cs).is_ok() {
                out.push_str(&String::from_utf8_lossy(buffer.as_slice()));
            }
        } else if let Ok(text) = term::emit_into_string(&config, map, &cs) {
            out.push_str(&text);
        }
    }
    out
}

fn to_codespan(map: &SourceMap, d: &Diagnostic) -> cs::Diagnostic<usize> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let len = |f: super::FileId| map.text(f).len();
    let clamp = |f: super::FileId, s: super::Span| s.start.min(len(f))..s.end.min(len(f)).max(s.start.min(len(f)));
    let mut labels = Vec::new();
    if let Some(p) = &d.primary {
        labels.push(cs::Label::primary(p.file.0, clamp(p.file, p.span)).with_message(&p.message));
    }
    for s in &d.secondary {
        labels.push(cs::Label::secondary(s.file.0, clamp(s.file, s.span)).with_message(&s.message));
    }
    let notes =
        d.hints.iter().map(|h| format!("help: {h}")).chain(d.notes.iter().map(|n| format!("note: {n}"))).collect();
    cs::Diagnostic::new(severity)
        .with_code(d.code.as_str())
        .with_message(&d.message)
        .with_labels(labels)
        .with_notes(notes)
}

/// The JSON form of one diagnostic (`hnnc check --format json`), documented in
/// `docs/diagnostics.md`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiagnosticJson {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub primary: Option<LabelJson>,
    pub secondary: Vec<LabelJson>,
    pub hints: Vec<String>,
    pub notes: Vec<String>,
}

/// A label with its file, byte range and line/column range (1-based, columns in chars).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LabelJson {
    pub file: String,
    pub start: usize,
    pub end: usize,
    pub start_pos: LineCol,
    pub end_pos: LineCol,
    pub message: String,
}

/// Renders diagnostics as a JSON document: `{"diagnostics": [...], "errors": N, "warnings": N}`.
pub fn render_json(map: &SourceMap, diagnostics: &[Diagnostic]) -> String {
    let label = |l: &super::Label| LabelJson {
        file: map.name(l.file).to_string(),
        start: l.span.start,
        end: l.span.end,
        start_pos: map.line_col(l.file, l.span.start),
        end_pos: map.line_col(l.file, l.span.end),
        message: l.message.clone(),
    };
    let list: Vec<DiagnosticJson> = diagnostics
        .iter()
        .map(|d| DiagnosticJson {
            code: d.code.as_str(),
            severity: d.severity,
            message: d.message.clone(),
            primary: d.primary.as_ref().map(label),
            secondary: d.secondary.iter().map(label).collect(),
            hints: d.hints.clone(),
            notes: d.notes.clone(),
        })
        .collect();
    let errors = diagnostics.iter().filter(|d| d.is_error()).count();
    let doc = serde_json::json!({
        "format": "hnnc-diagnostics",
        "version": 1,
        "diagnostics": list,
        "errors": errors,
        "warnings": diagnostics.len() - errors,
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default()
}
