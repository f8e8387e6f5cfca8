//! Completion. The context comes from the tokens before the cursor (the text being typed
//! rarely parses): which blocks are open, and what the previous token is. Names come from
//! the index of the last analysis.

use super::index::{DefKind, Index};
use super::lex::{self, Tok, Token};
use crate::diag::FileId;
use lsp_types::{CompletionItem, CompletionItemKind as K};
use std::path::Path;

const TOP: &[&str] = &["import", "const", "system", "network", "planner", "scenario", "verify", "train"];
const SYSTEM: &[&str] = &["state", "input", "param", "disturbance", "der"];
const NETWORK: &[&str] = &["format", "activation"];
const PLANNER: &[&str] = &["every", "behavior", "trigger", "mode", "noise"];
const SCENARIO: &[&str] = &["initial", "at", "unsafe", "goal", "reach", "horizon", "window"];
const VERIFY: &[&str] = &["expect", "method", "partition", "samples", "time", "every", "trigger"];
const TRAIN: &[&str] = &["hidden", "output", "samples", "seed", "epochs"];
/// Words that open a block with `{`, from the nearest one before the brace.
const OPENERS: &[&str] = &[
    "system", "network", "planner", "behavior", "argmax", "mode", "scenario", "initial", "at", "unsafe", "goal",
    "reach", "avoiding", "verify", "train",
];
/// Words after which a fresh name is written (nothing to complete).
const DECLARING: &[&str] = &[
    "const",
    "system",
    "state",
    "input",
    "param",
    "disturbance",
    "noise",
    "network",
    "planner",
    "scenario",
    "mode",
    "unsafe",
    "goal",
    "reach",
    "window",
    "train",
];
/// Words after which an expression starts.
const EXPR_AFTER: &[&str] = &[
    "if",
    "then",
    "elseif",
    "else",
    "and",
    "or",
    "not",
    "every",
    "horizon",
    "samples",
    "partition",
    "degree",
    "order",
    "seed",
    "epochs",
    "limit",
    "over",
];

/// An open `{`: the word that opened it, and the item's system and name.
#[derive(Clone, Default)]
struct Frame {
    opener: String,
    system: Option<String>,
    item: Option<String>,
}

/// `stdlib`: the folder of the standard modules, `None` for those compiled in.
pub fn complete(text: &str, offset: usize, file: FileId, index: &Index, stdlib: Option<&Path>) -> Vec<CompletionItem> {
    let offset = offset.min(text.len());
    let toks = lex::lex(text);
    let inside =
        |t: &Token| t.span.start < offset && (offset < t.span.end || (offset == t.span.end && lex::is_open(text, t)));
    if toks.iter().any(|t| matches!(t.kind, Tok::Comment | Tok::Str) && inside(t)) {
        return Vec::new();
    }
    let b = text.as_bytes();
    let mut word_start = offset;
    while word_start > 0 && b.get(word_start - 1).is_some_and(|c| lex::is_ident_char(*c)) {
        word_start -= 1;
    }
    let line_start = text.get(..word_start).and_then(|t| t.rfind('\n')).map_or(0, |n| n + 1);
    if let Some(dir) = std_prefix(text.get(line_start..word_start).unwrap_or("")) {
        let names = match stdlib {
            Some(folder) => modules(&folder.join(dir)),
            None => crate::check::stdlib::names_in(&dir),
        };
        return names.into_iter().map(|n| item(n, K::MODULE, Some("standard library module".into()))).collect();
    }
    let before: Vec<&Token> = toks.iter().filter(|t| t.span.end <= word_start && t.kind != Tok::Comment).collect();
    let word = |t: &Token| text.get(t.span.start..t.span.end).unwrap_or("");
    let frames = frames(text, &before);
    let frame = frames.last().cloned().unwrap_or_default();
    let ctx = Ctx { index, file, frame: &frame };
    let prev = before.last().copied();
    let prev_word = prev.filter(|t| t.kind == Tok::Word).map(word).unwrap_or("");
    let statement = match prev {
        None => true,
        Some(t) => {
            let w = word(t);
            matches!(w, "{" | "}" | ";")
                || (text.get(t.span.end..word_start).is_some_and(|gap| gap.contains('\n'))
                    && !continues_expression(t.kind, w))
        }
    };
    // The statement's first word, for headers (`planner P for |`, `method taylor for |`).
    let mut head = "";
    for (k, t) in before.iter().enumerate().rev() {
        let w = word(t);
        if matches!(w, "{" | "}" | ";") {
            break;
        }
        head = w;
        let ends_line = k.checked_sub(1).and_then(|j| before.get(j)).is_some_and(|p| {
            text.get(p.span.end..t.span.start).is_some_and(|gap| gap.contains('\n'))
                && !continues_expression(p.kind, word(p))
        });
        if ends_line || (frames.is_empty() && TOP.contains(&w)) {
            break;
        }
    }
    if frames.is_empty() && statement {
        return keywords(TOP);
    }
    if prev.is_some_and(|t| t.kind == Tok::Word) && !statement {
        match (head, prev_word) {
            (_, "der") => return ctx.members(&[DefKind::State]),
            ("planner" | "scenario", "for") => return ctx.globals(&[DefKind::System]),
            ("verify", "verify") | ("train", "from") => return ctx.globals(&[DefKind::Planner]),
            ("verify", "on") | ("train", "on") => return ctx.globals(&[DefKind::Scenario]),
            ("method", "for") => return ctx.globals(&[DefKind::Network]),
            (_, w) if DECLARING.contains(&w) => return Vec::new(),
            _ => {}
        }
    }
    if statement {
        let vars = &[DefKind::Input, DefKind::State];
        return match frame.opener.as_str() {
            "system" => keywords(SYSTEM),
            "network" => keywords(NETWORK),
            "planner" => [keywords(PLANNER), ctx.members(vars)].concat(),
            "behavior" | "argmax" => ctx.modes(),
            "mode" | "at" => ctx.members(vars),
            "scenario" => keywords(SCENARIO),
            "initial" => ctx.members(&[DefKind::State]),
            "verify" => keywords(VERIFY),
            "train" => keywords(TRAIN),
            _ => ctx.expression(),
        };
    }
    let after_expr = prev.is_some_and(|t| continues_expression(t.kind, word(t)));
    if after_expr { ctx.expression() } else { Vec::new() }
}

/// Whether an expression goes on after this token (an operator, an opening bracket, a
/// comma, or a word such as `then`).
fn continues_expression(kind: Tok, w: &str) -> bool {
    match kind {
        Tok::Punct => matches!(w, "=" | "+" | "-" | "*" | "/" | "^" | "(" | "[" | "," | "<" | ">" | "<=" | ">=" | "=="),
        Tok::Word => EXPR_AFTER.contains(&w) || w == "at",
        _ => false,
    }
}

/// The open blocks before the cursor, outermost first.
fn frames(text: &str, before: &[&Token]) -> Vec<Frame> {
    let word = |t: &Token| text.get(t.span.start..t.span.end).unwrap_or("");
    let mut stack: Vec<Frame> = Vec::new();
    let mut stmt_start = 0;
    for (i, t) in before.iter().enumerate() {
        match word(t) {
            "{" => {
                let stmt = &before[stmt_start..i];
                let opener = stmt.iter().rev().map(|t| word(t)).find(|w| OPENERS.contains(w)).unwrap_or("");
                let outer = stack.last().cloned().unwrap_or_default();
                let after = |kw: &str| {
                    stmt.iter().position(|t| word(t) == kw).and_then(|p| stmt.get(p + 1)).map(|t| word(t).to_string())
                };
                let frame = match opener {
                    "system" if stack.is_empty() => {
                        Frame { opener: opener.into(), system: after("system"), item: after("system") }
                    }
                    "planner" | "scenario" if stack.is_empty() => {
                        Frame { opener: opener.into(), system: after("for"), item: after(opener) }
                    }
                    _ => Frame { opener: opener.into(), ..outer },
                };
                stack.push(frame);
                stmt_start = i + 1;
            }
            "}" => {
                stack.pop();
                stmt_start = i + 1;
            }
            ";" => stmt_start = i + 1,
            w if stack.is_empty() && TOP.contains(&w) => stmt_start = i,
            _ => {}
        }
    }
    stack
}

/// `import std.` or `import std.a.`: the folder of the stdlib to list.
fn std_prefix(line: &str) -> Option<String> {
    let rest = line.trim_start().strip_prefix("import")?;
    let path = rest.trim_start().strip_prefix("std.")?;
    let parts: Vec<&str> = path.split('.').collect();
    let (_, dirs) = parts.split_last()?;
    if !dirs.iter().all(|d| lex::is_name(d)) || !rest.starts_with(char::is_whitespace) {
        return None;
    }
    Some(dirs.join("/"))
}

/// The `.hnn` files and folders of a stdlib folder, as module names.
fn modules(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut names: Vec<String> = entries
        .filter_map(|e| {
            let path = e.ok()?.path();
            let stem = path.file_stem()?.to_str()?.to_string();
            (lex::is_name(&stem) && (path.is_dir() || path.extension().is_some_and(|x| x == "hnn"))).then_some(stem)
        })
        .collect();
    names.sort();
    names.dedup();
    names
}

fn item(label: String, kind: K, detail: Option<String>) -> CompletionItem {
    CompletionItem { label, kind: Some(kind), detail, ..CompletionItem::default() }
}

fn keywords(words: &[&str]) -> Vec<CompletionItem> {
    words.iter().map(|w| item(w.to_string(), K::KEYWORD, None)).collect()
}

pub fn item_kind(kind: DefKind) -> K {
    match kind {
        DefKind::System => K::STRUCT,
        DefKind::Planner => K::CLASS,
        DefKind::Scenario => K::INTERFACE,
        DefKind::State => K::FIELD,
        DefKind::Input => K::VARIABLE,
        DefKind::Param => K::VALUE,
        DefKind::Const => K::CONSTANT,
        DefKind::Network => K::FUNCTION,
        DefKind::Mode => K::ENUM_MEMBER,
        DefKind::Set | DefKind::Window => K::EVENT,
    }
}

struct Ctx<'a> {
    index: &'a Index,
    file: FileId,
    frame: &'a Frame,
}

impl Ctx<'_> {
    fn defs(&self, pick: impl Fn(&super::index::Def) -> bool) -> Vec<CompletionItem> {
        let mut seen = std::collections::HashSet::new();
        let picked = self.index.defs.iter().filter(|d| pick(d) && seen.insert(d.name.as_str()));
        picked.map(|d| item(d.name.clone(), item_kind(d.kind), Some(d.detail.clone()))).collect()
    }

    /// Top-level declarations of these kinds, from every file the check read.
    fn globals(&self, kinds: &[DefKind]) -> Vec<CompletionItem> {
        self.defs(|d| d.container.is_none() && kinds.contains(&d.kind))
    }

    /// The top-level declaration `name` of kind `kind` (this file's first).
    fn find(&self, name: Option<&String>, kind: DefKind) -> Option<usize> {
        let name = name?;
        let hits = |d: &&super::index::Def| d.container.is_none() && d.kind == kind && &d.name == name;
        let defs = &self.index.defs;
        defs.iter().position(|d| hits(&d) && d.file == self.file).or_else(|| defs.iter().position(|d| hits(&d)))
    }

    /// Members of these kinds of the system the cursor's item is for.
    fn members(&self, kinds: &[DefKind]) -> Vec<CompletionItem> {
        let Some(sys) = self.find(self.frame.system.as_ref(), DefKind::System) else { return Vec::new() };
        self.defs(|d| d.container == Some(sys) && kinds.contains(&d.kind))
    }

    fn modes(&self) -> Vec<CompletionItem> {
        let Some(p) = self.find(self.frame.item.as_ref(), DefKind::Planner) else { return Vec::new() };
        self.defs(|d| d.container == Some(p) && d.kind == DefKind::Mode)
    }

    /// What an expression may name: the system's states, inputs and parameters,
    /// constants, networks and the built-in functions.
    fn expression(&self) -> Vec<CompletionItem> {
        let mut out = self.members(&[DefKind::State, DefKind::Input, DefKind::Param]);
        out.extend(self.globals(&[DefKind::Const, DefKind::Network]));
        for f in crate::check::model::Func::NAMES {
            out.push(item(f.to_string(), K::FUNCTION, Some("built-in function".into())));
        }
        out.push(item("if".into(), K::KEYWORD, None));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_keywords_are_grammar_keywords() {
        for w in [TOP, SYSTEM, NETWORK, PLANNER, SCENARIO, VERIFY, TRAIN, OPENERS, DECLARING, EXPR_AFTER].concat() {
            assert!(lex::is_keyword(w), "{w} is not a keyword of the grammar");
        }
    }

    fn labels(text: &str) -> Vec<String> {
        complete(text, text.len(), FileId(0), &Index::default(), Some(Path::new("/nonexistent")))
            .into_iter()
            .map(|i| i.label)
            .collect()
    }

    #[test]
    fn keywords_follow_the_block() {
        assert!(labels("").contains(&"system".to_string()));
        assert!(labels("system S {\n  ").contains(&"der".to_string()));
        assert!(labels("scenario S for T {\n  initial { x = 0 }\n  ho").contains(&"horizon".to_string()));
        assert!(labels("verify P on S {\n").contains(&"expect".to_string()));
        assert!(!labels("system S {\n  state ").contains(&"der".to_string()));
        assert!(labels("// sys").is_empty());
        assert!(labels("network k = \"ne").is_empty());
    }

    #[test]
    fn never_fails_at_any_offset() {
        let text =
            "import std.\nsystem S { state x: m/s^2 /* é😀 */ der x = if x > 0 then 1 else \"2\n}\nverify {{ ] ; ";
        for offset in 0..=text.len() + 2 {
            let _ = complete(text, offset, FileId(0), &Index::default(), Some(Path::new("/nonexistent")));
        }
        let _ = super::super::tokens::tokens(text, FileId(0), &Index::default());
    }

    #[test]
    fn std_paths() {
        assert_eq!(std_prefix("import std."), Some(String::new()));
        assert_eq!(std_prefix("  import std.a."), Some("a".into()));
        assert_eq!(std_prefix("import \"std."), None);
        assert_eq!(std_prefix("importstd."), None);
    }
}
