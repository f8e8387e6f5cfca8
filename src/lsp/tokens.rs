//! Semantic tokens: the lexer's tokens, with names classified by what the index says they
//! declare or refer to (so a contextual keyword used as a name shows as a name).

use super::index::{DefKind, Index, Target};
use super::lex::{self, Tok};
use super::position::LineIndex;
use crate::diag::{FileId, Span};
use lsp_types::{SemanticToken, SemanticTokenModifier as M, SemanticTokenType as T, SemanticTokensLegend};
use std::collections::HashMap;

/// Token types, in legend order (a token's type is its index here).
const TYPES: &[T] = &[
    T::KEYWORD,
    T::COMMENT,
    T::STRING,
    T::NUMBER,
    T::TYPE, // units
    T::STRUCT,
    T::CLASS,
    T::INTERFACE,
    T::NAMESPACE,
    T::PROPERTY,
    T::VARIABLE,
    T::PARAMETER,
    T::FUNCTION,
    T::ENUM_MEMBER,
    T::EVENT,
];
const MODIFIERS: &[M] = &[M::DECLARATION, M::READONLY, M::DEFAULT_LIBRARY];
const DECLARATION: u32 = 1;
const READONLY: u32 = 2;
const DEFAULT_LIBRARY: u32 = 4;

pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend { token_types: TYPES.to_vec(), token_modifiers: MODIFIERS.to_vec() }
}

fn ty(t: &T) -> u32 {
    TYPES.iter().position(|x| x == t).unwrap_or(0) as u32
}

/// The token type and modifiers a declaration kind shows with.
fn of_kind(kind: DefKind) -> (T, u32) {
    match kind {
        DefKind::System => (T::STRUCT, 0),
        DefKind::Planner => (T::CLASS, 0),
        DefKind::Scenario => (T::INTERFACE, 0),
        DefKind::State => (T::PROPERTY, 0),
        DefKind::Input => (T::VARIABLE, 0),
        DefKind::Param => (T::PARAMETER, READONLY),
        DefKind::Const => (T::VARIABLE, READONLY),
        DefKind::Network => (T::FUNCTION, 0),
        DefKind::Mode => (T::ENUM_MEMBER, 0),
        DefKind::Set | DefKind::Window => (T::EVENT, 0),
    }
}

/// The semantic tokens of `file` (whose text is `text`), encoded relative to each other.
pub fn tokens(text: &str, file: FileId, index: &Index) -> Vec<SemanticToken> {
    let lines = LineIndex::new(text);
    let toks = lex::lex(text);
    let mut out = Vec::new();
    let mut last = (0u32, 0u32);
    let names = Names::new(index, file);
    let mut prev_word = "";
    for (i, t) in toks.iter().enumerate() {
        let word = text.get(t.span.start..t.span.end).unwrap_or("");
        let class = match t.kind {
            Tok::Comment => Some((T::COMMENT, 0)),
            Tok::Str => Some((T::STRING, 0)),
            Tok::Number => Some((T::NUMBER, 0)),
            Tok::Unit => Some((T::TYPE, 0)),
            Tok::Punct => None,
            Tok::Word => {
                let called = toks.get(i + 1).is_some_and(|n| text.get(n.span.start..n.span.end) == Some("("));
                names.class(t.span).or_else(|| {
                    if lex::is_keyword(word) || (word == "std" && prev_word == "import") {
                        Some((T::KEYWORD, 0))
                    } else if called && crate::check::model::Func::NAMES.contains(&word) {
                        Some((T::FUNCTION, DEFAULT_LIBRARY))
                    } else {
                        None
                    }
                })
            }
        };
        if t.kind == Tok::Word {
            prev_word = word;
        }
        if let Some((kind, mods)) = class {
            push_split(&mut out, &mut last, &lines, text, t.span, ty(&kind), mods);
        }
    }
    out
}

/// What the index knows of the names in one file, looked up by span (a linear search
/// per word would make big files quadratic).
struct Names {
    exact: HashMap<(usize, usize), (T, u32)>,
    /// Import paths (`std.a.b`): every word inside is a module name.
    modules: Vec<Span>,
}

impl Names {
    fn new(index: &Index, file: FileId) -> Names {
        let mut exact = HashMap::new();
        let mut modules = Vec::new();
        for r in index.refs.iter().filter(|r| r.file == file) {
            match &r.target {
                Target::Def(d) => {
                    if let Some(d) = index.defs.get(*d) {
                        exact.insert((r.span.start, r.span.end), of_kind(d.kind));
                    }
                }
                Target::File(_) => modules.push(r.span),
            }
        }
        for d in index.defs.iter().filter(|d| d.file == file) {
            let (t, m) = of_kind(d.kind);
            exact.insert((d.span.start, d.span.end), (t, m | DECLARATION));
        }
        Names { exact, modules }
    }

    /// Only words are looked up, so a network's path string never shows as a module.
    fn class(&self, span: Span) -> Option<(T, u32)> {
        if let Some(c) = self.exact.get(&(span.start, span.end)) {
            return Some(c.clone());
        }
        self.modules.iter().any(|m| m.start <= span.start && span.end <= m.end).then_some((T::NAMESPACE, 0))
    }
}

/// Appends a token, split at line breaks (not every client takes multi-line tokens).
fn push_split(
    out: &mut Vec<SemanticToken>,
    last: &mut (u32, u32),
    lines: &LineIndex,
    text: &str,
    span: Span,
    token_type: u32,
    mods: u32,
) {
    let mut start = span.start;
    while start < span.end {
        let end = text.get(start..span.end).and_then(|r| r.find('\n')).map_or(span.end, |n| start + n);
        let (a, b) = (lines.position(start), lines.position(end));
        if b.character > a.character {
            let delta_line = a.line.saturating_sub(last.0);
            let delta_start = if delta_line == 0 { a.character.saturating_sub(last.1) } else { a.character };
            out.push(SemanticToken {
                delta_line,
                delta_start,
                length: b.character - a.character,
                token_type,
                token_modifiers_bitset: mods,
            });
            *last = (a.line, a.character);
        }
        start = end + 1;
    }
}
