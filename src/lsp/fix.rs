//! Quick fixes: every "did you mean `x`?" hint becomes a code action that writes the
//! suggestion over the diagnostic's primary span (the misspelt word).

use super::convert;
use super::position::LineIndex;
use crate::check::Checked;
use crate::diag::FileId;
use lsp_types::{CodeAction, CodeActionKind, CodeActionOrCommand, Range, TextEdit, Uri, WorkspaceEdit};
use std::collections::HashMap;

/// The suggestion of a hint, when it is a did-you-mean one.
pub fn suggestion(hint: &str) -> Option<&str> {
    let name = hint.strip_prefix("did you mean `")?.strip_suffix("`?")?;
    (!name.is_empty() && !name.contains('`')).then_some(name)
}

/// Quick fixes for the diagnostics of `file` whose range meets `range`.
pub fn actions(checked: &Checked, file: FileId, uri: &Uri, range: Range) -> Vec<CodeActionOrCommand> {
    let lines = LineIndex::new(checked.sources.text(file));
    let mut out = Vec::new();
    for d in &checked.diagnostics {
        let Some(primary) = d.primary.as_ref().filter(|p| p.file == file && p.span.end > p.span.start) else {
            continue;
        };
        let at = lines.range(primary.span.start, primary.span.end);
        if at.end < range.start || range.end < at.start {
            continue;
        }
        for name in d.hints.iter().filter_map(|h| suggestion(h)) {
            let edit = TextEdit { range: at, new_text: name.to_string() };
            out.push(CodeActionOrCommand::CodeAction(CodeAction {
                title: format!("Replace with `{name}`"),
                kind: Some(CodeActionKind::QUICKFIX),
                diagnostics: Some(vec![convert::diagnostic(checked, &lines, d)]),
                edit: Some(WorkspaceEdit {
                    changes: Some(HashMap::from([(uri.clone(), vec![edit])])),
                    ..Default::default()
                }),
                is_preferred: Some(true),
                ..Default::default()
            }));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{MemFiles, Options};

    /// The edits of the quick fixes for `text`, applied one at a time.
    fn fixed(text: &str) -> Vec<String> {
        let mut files = MemFiles::new();
        files.insert("/spec/a.hnn", text);
        let options = Options { stdlib: Some("/nonexistent".into()), ..Options::default() };
        let checked = crate::check::check_file(std::path::Path::new("/spec/a.hnn"), &files, &options);
        let Some(root) = checked.root else { return Vec::new() };
        let uri: Uri = "file:///spec/a.hnn".parse().unwrap_or_else(|_| panic!("uri"));
        let everywhere = Range::new(Default::default(), lsp_types::Position::new(99, 0));
        let lines = LineIndex::new(text);
        let mut out = Vec::new();
        for a in actions(&checked, root, &uri, everywhere) {
            let CodeActionOrCommand::CodeAction(a) = a else { continue };
            for e in a.edit.and_then(|e| e.changes).into_iter().flat_map(|c| c.into_values()).flatten() {
                let (start, end) = (lines.offset(e.range.start), lines.offset(e.range.end));
                out.push(format!("{}{}{}", &text[..start], e.new_text, &text[end..]));
            }
        }
        out
    }

    #[test]
    fn misspelt_keywords_and_names_are_fixed() {
        let sys = "system S {\n  state x: m\n  der x = 1 m/s\n}\n";
        let keyword = format!("{sys}scenario T for S {{\n  initial {{ x in [0 m, 1 m] }}\n  horizn 1 s\n}}\n");
        assert_eq!(fixed(&keyword), [keyword.replace("horizn", "horizon")]);
        let name = format!("{sys}scenario T for S {{\n  initial {{ xx in [0 m, 1 m] }}\n  horizon 1 s\n}}\n");
        assert_eq!(fixed(&name), [name.replace("xx in", "x in")]);
    }

    #[test]
    fn reads_did_you_mean_hints_only() {
        assert_eq!(suggestion("did you mean `horizon`?"), Some("horizon"));
        assert_eq!(suggestion("did you mean ``?"), None);
        assert_eq!(suggestion("add `mode m { ... }`"), None);
    }
}
