//! pest's errors in words a user knows: what was expected, what was found, in which item.

use super::parser::Rule;
use crate::diag::{Code, Diagnostic, FileId, Span};
use pest::error::{Error, ErrorVariant, InputLocation};

/// One syntax diagnostic for a failed item parse. `text` is the item's text, which
/// starts at `offset` in the file.
pub fn syntax_error(file: FileId, text: &str, offset: usize, owner: &str, e: &Error<Rule>) -> Diagnostic {
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = Vec::new();
    let mut add = |s: String| {
        if !expected.contains(&s) {
            expected.push(s);
        }
    };
    if let Some(attempts) = e.parse_attempts() {
        for stack in attempts.call_stacks() {
            if let Some(rule) = stack.deepest.get_rule().or(stack.parent.as_ref())
                && let Some(d) = describe(*rule)
            {
                add(d);
            }
        }
        for t in attempts.expected_tokens() {
            let token = t.to_string();
            if is_punctuation(&token) {
                add(format!("`{token}`"));
            }
        }
    }
    if let ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            if let Some(d) = describe(*r) {
                add(d);
            }
        }
    }
    // "an expression" says it all: drop what it is made of.
    if expected.iter().any(|e| e == "an expression") {
        expected.retain(|e| !matches!(e.as_str(), "a name" | "a number" | "`(`" | "`-`" | "`.`"));
    }
    if expected.iter().any(|e| e == "a unit after `:`") {
        expected.retain(|e| e != "`:`");
    }
    // `"` opens a file name, `.` a number or a module path: both already described.
    expected.retain(|e| !matches!(e.as_str(), "`\"`" | "`.`"));
    // All five arithmetic operators: say "an operator".
    let ops = ["`+`", "`-`", "`*`", "`/`", "`^`"];
    if ops.iter().all(|o| expected.iter().any(|e| e == o)) {
        let first = expected.iter().position(|e| ops.contains(&e.as_str()));
        expected.retain(|e| !ops.contains(&e.as_str()));
        let at = first.unwrap_or(0).min(expected.len());
        expected.insert(at, "an operator (`+`, `-`, `*`, `/`, `^`)".to_string());
    }
    fold_members(&mut expected);
    // Failing at the end of the item: point just after its last code, not at the next
    // item (the item's text runs up to the next item keyword).
    let (pos, found) = if super::split::is_blank(text.get(pos..).unwrap_or("")) {
        (super::split::code_end(text), found_at(text, text.len(), owner))
    } else {
        (pos, found_at(text, pos, owner))
    };
    let at = Span::new(offset + pos, offset + pos + found.1);
    let message = if expected.is_empty() {
        format!("unexpected {}", found.0)
    } else {
        format!("expected {}, found {}", or_list(&expected), found.0)
    };
    let mut d = Diagnostic::error(Code::Syntax, message).at(file, at, label(&expected));
    if let Some(word) = misspelt_keyword(&found.0, &expected) {
        d = d.hint(format!("did you mean `{word}`?"));
    }
    let unit_word = matches!(found.0.as_str(), "`m`" | "`s`" | "`kg`" | "`rad`");
    if unit_word && expected.iter().any(|e| e == "a unit after `:`") {
        d = d.hint("a unit is written after a colon, e.g. `state v: m/s`");
    }
    if !owner.is_empty() {
        d = d.note(format!("while reading `{owner}`"));
    }
    d
}

/// A keyword the grammar expected that is one typo away from the word found.
fn misspelt_keyword(found: &str, expected: &[String]) -> Option<String> {
    let word = found.strip_prefix('`')?.strip_suffix('`')?;
    if word.len() < 3 || !word.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return None;
    }
    // Every backquoted word of the expected list: `safe`, and those inside member lists.
    let words: Vec<&str> = expected
        .iter()
        .flat_map(|e| e.split('`').skip(1).step_by(2))
        .filter_map(|w| w.split(' ').next())
        .filter(|w| super::KEYWORD_WORDS.contains(w))
        .collect();
    crate::diag::did_you_mean(word, words).map(str::to_string)
}

fn label(expected: &[String]) -> String {
    match expected.first() {
        Some(first) if expected.len() == 1 => format!("expected {first}"),
        Some(_) => "unexpected here".to_string(),
        None => "here".to_string(),
    }
}

/// A user's word for a grammar rule, or `None` for rules that only add noise.
fn describe(rule: Rule) -> Option<String> {
    use Rule::*;
    let s = match rule {
        ident | reserved_name | verify_name => "a name",
        number | quantity => "a number",
        expr | paren | call | args => "an expression",
        string | string_body => "a file name in quotes",
        std_path => "a module name like `std.vehicles`",
        cmp_op | comparison => "a comparison (`<=`, `<`, `>=`, `>`, `==`)",
        condition | conj | neg_cond => "a condition",
        unit | unit_factor | unit_atom => "a unit (`m`, `s`, `kg`, `rad`)",
        unit_ann => "a unit after `:`",
        interval => "an interval `[lo, hi]`",
        // An item rule is the deepest rule only when pest folded the failed alternatives
        // of its body into it (see `members`): the error is inside the item.
        system | planner | scenario | verify | train | network => return members(rule),
        import | const_item => return None,
        expect => return members(rule),
        state_decl => "`state`",
        input_decl => "`input`",
        param_decl => "`param`",
        der_decl => "`der`",
        every => "`every`",
        behavior => "`behavior`",
        trigger => "`trigger`",
        mode => "`mode`",
        assign => "an assignment `name = value`",
        mode_rule => "a rule `mode if condition` or `mode otherwise`",
        argmax_modes => "`argmax`",
        rules | constraints | net_options => "`{`",
        initial => "`initial`",
        at_update => "`at`",
        unsafe_set => "`unsafe`",
        goal_set => "`goal`",
        reach_set => "`reach`",
        horizon => "`horizon`",
        window => "`window`",
        method => "`method`",
        partition => "`partition`",
        samples => "`samples`",
        time_limit => "`time limit`",
        train_hidden => "`hidden`",
        train_output => "`output`",
        train_seed => "`seed`",
        train_epochs => "`epochs`",
        net_format => "`format`",
        net_activation => "`activation`",
        init_entry => "a state with `in [lo, hi]` or `= value`",
        EOI => "the end of the item",
        _ => return keyword_word(rule).map(|w| format!("`{w}`")),
    };
    Some(s.to_string())
}

/// What the body of an item holds, for errors inside it; the member keywords are listed
/// so that the individual keyword entries they cover can be dropped.
fn members(rule: Rule) -> Option<String> {
    let (what, words) = member_words(rule)?;
    let list: Vec<String> = words.iter().map(|w| format!("`{w}`")).collect();
    let list = if rule == Rule::planner { format!("{} or an assignment", list.join(", ")) } else { list.join(", ") };
    Some(format!("{what} ({list})"))
}

fn member_words(rule: Rule) -> Option<(&'static str, &'static [&'static str])> {
    use Rule::*;
    Some(match rule {
        system => ("a system member", &["state", "input", "param", "disturbance", "der"]),
        planner => ("a planner member", &["every", "behavior", "trigger", "mode", "noise"]),
        scenario => ("a scenario member", &["initial", "at", "unsafe", "goal", "reach", "horizon", "window"]),
        verify => ("a verify option", &["expect", "method", "partition", "samples", "time limit", "every", "trigger"]),
        train => ("a train option", &["hidden", "output", "samples", "seed", "epochs"]),
        network => ("a network option", &["format", "activation"]),
        expect => ("an expectation", &["safe", "unsafe", "unknown", "window [a, b]", "no window"]),
        _ => return None,
    })
}

/// Drops the keyword entries that a member description already lists, and moves the
/// description to the end: "expected `:`, `}` or a system member (`state`, ...)".
fn fold_members(expected: &mut Vec<String>) {
    use Rule::*;
    for rule in [system, planner, scenario, verify, train, network, expect] {
        let (Some(m), Some((_, words))) = (members(rule), member_words(rule)) else {
            continue;
        };
        if !expected.contains(&m) {
            continue;
        }
        let covered: Vec<String> = words.iter().flat_map(|w| w.split(' ').next()).map(|w| format!("`{w}`")).collect();
        expected.retain(|e| *e != m && !covered.contains(e));
        expected.push(m);
    }
}

fn keyword_word(rule: Rule) -> Option<&'static str> {
    let name = format!("{rule:?}");
    let word = name.strip_prefix("k_")?;
    super::KEYWORD_WORDS.iter().copied().find(|w| *w == word)
}

/// Punctuation the grammar asked for (`{`, `=`, ...); words come from keyword rules, and
/// comment openers and character ranges only add noise.
fn is_punctuation(t: &str) -> bool {
    !t.is_empty() && t.chars().all(|c| c.is_ascii_punctuation()) && !matches!(t, "//" | "/*" | "*/" | ".." | "_")
}

fn or_list(items: &[String]) -> String {
    let shown: Vec<&String> = items.iter().take(8).collect();
    match shown.as_slice() {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => {
            let init: Vec<&str> = init.iter().map(|s| s.as_str()).collect();
            let more = if items.len() > shown.len() { ", ..." } else { "" };
            format!("{}{more} or {last}", init.join(", "))
        }
    }
}

/// What stands at `pos`, in words, and its length in bytes.
fn found_at(text: &str, pos: usize, owner: &str) -> (String, usize) {
    let rest = text.get(pos..).unwrap_or("");
    let Some(c) = rest.chars().next() else {
        return if owner.is_empty() {
            ("the end of the file".to_string(), 0)
        } else {
            (format!("the end of `{owner}`"), 0)
        };
    };
    if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
        let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.')).unwrap_or(rest.len());
        return (format!("`{}`", &rest[..end]), end);
    }
    if c == '\n' || c == '\r' {
        return ("the end of the line".to_string(), 0);
    }
    let two = rest.get(..2).unwrap_or("");
    if matches!(two, "<=" | ">=" | "==") {
        return (format!("`{two}`"), 2);
    }
    (format!("`{}`", c.escape_debug()), c.len_utf8())
}
