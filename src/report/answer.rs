//! What a block answers. A plain block answers its verdict; a window query (`expect window
//! [a, b]`, `no window`, `no window [a, b]`) answers WINDOW with the certified windows
//! that hold `[a, b]` (all of them without a range), or NO WINDOW. The verdict keeps the
//! design's three values: a window query whose safety analysis is SAFE is `safe` only when
//! its answer is WINDOW, and `unknown` when it is NO WINDOW (nothing was certified).

use super::num;
use crate::check::model::Expectation;
use crate::engine::{BlockResult, Verdict};
use crate::plan::ReachPlan;

#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    Safe,
    Unsafe,
    Unknown,
    /// The certified windows that answer the query.
    Window(Vec<[f64; 2]>),
    NoWindow,
}

impl Answer {
    /// The report's `answer` field.
    pub fn word(&self) -> &'static str {
        match self {
            Answer::Safe => "safe",
            Answer::Unsafe => "unsafe",
            Answer::Unknown => "unknown",
            Answer::Window(_) => "window",
            Answer::NoWindow => "no window",
        }
    }

    /// Human text: `SAFE`, `WINDOW [74.7, 150]` (rounded inward: no more than certified),
    /// `NO WINDOW`, ...
    pub fn text(&self) -> String {
        match self {
            Answer::Window(ws) => format!("WINDOW {}", num::inward_list(ws)),
            other => other.word().to_uppercase(),
        }
    }
}

/// The window a window query asks about and the range a certified window must hold
/// (`None`: any certified window answers).
pub fn window_query(e: &Expectation) -> Option<(usize, Option<[f64; 2]>)> {
    match e {
        Expectation::Window { window, lo, hi } => Some((*window, Some([*lo, *hi]))),
        Expectation::NoWindow { window, holding } => Some((*window, *holding)),
        Expectation::Safe | Expectation::Unsafe | Expectation::Unknown => None,
    }
}

/// The certified windows of `windows` that hold `range` (every one without a range).
pub fn holding(windows: &[[f64; 2]], range: Option<[f64; 2]>) -> Vec<[f64; 2]> {
    windows.iter().filter(|w| range.is_none_or(|[a, b]| w[0] <= a && b <= w[1])).copied().collect()
}

/// The answer of a block from its verdict (`"safe"`, ...) and the certified windows of
/// the query's window.
pub fn of(plan: &ReachPlan, verdict: &str, windows: &[[f64; 2]]) -> Answer {
    let query = plan.settings.expect.as_ref().and_then(window_query);
    match (verdict, query) {
        (v, _) if v == Verdict::Unsafe.to_string() => Answer::Unsafe,
        (_, Some((_, range))) => {
            let found = holding(windows, range);
            if found.is_empty() { Answer::NoWindow } else { Answer::Window(found) }
        }
        (v, None) if v == Verdict::Safe.to_string() => Answer::Safe,
        _ => Answer::Unknown,
    }
}

/// The block's verdict and reason: the engine's, except that a SAFE window query whose
/// answer is NO WINDOW is UNKNOWN, with a reason that says what was certified instead.
pub fn verdict(plan: &ReachPlan, r: &BlockResult) -> (Verdict, String) {
    verdict_of(plan, r.verdict, &r.reason, &r.windows)
}

/// [`verdict`] from the analysis' verdict and reason and the certified windows of every
/// window of the scenario.
pub fn verdict_of(plan: &ReachPlan, analysis: Verdict, reason: &str, windows: &[Vec<[f64; 2]>]) -> (Verdict, String) {
    let Some((w, range)) = plan.settings.expect.as_ref().and_then(window_query) else {
        return (analysis, reason.to_string());
    };
    let certified = windows.get(w).map(Vec::as_slice).unwrap_or_default();
    if analysis != Verdict::Safe || !holding(certified, range).is_empty() {
        return (analysis, reason.to_string());
    }
    let name = plan.setup.windows.get(w).map(|w| w.name.as_str()).unwrap_or_default();
    let what = match range {
        Some([a, b]) => format!("no certified window of `{name}` holds [{}, {}]", num::written(a), num::written(b)),
        None => format!("no window of `{name}` is certified"),
    };
    let instead = if certified.is_empty() { "none".to_string() } else { num::inward_list(certified) };
    (Verdict::Unknown, format!("{what}; certified: {instead} (the safety analysis: {reason})"))
}
