//! The report of `hnnc verify`: the JSON document of `docs/report.md` (versioned, read by
//! independent checkers) and the short text table printed on standard output.

#![deny(clippy::unwrap_used, clippy::expect_used)]

pub mod answer;
/// Rounded numbers in human text live below every stage that writes text.
pub use crate::numeric::show as num;
pub mod plot;
pub mod shard;

use crate::check::model::Expectation;
use crate::engine::{BlockResult, Verdict, branch_names, mode_names};
use crate::plan::ReachPlan;
use crate::sim::Counterexample;
use serde::{Deserialize, Serialize};

/// The version of the report schema.
pub const REPORT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub format: String,
    pub version: u32,
    /// The first of `specs` (the one spec of a single-spec run).
    pub spec: String,
    /// Every spec run, in order (`hnnc verify a.hnn b.hnn`; `<stdin>` for `-`).
    #[serde(default)]
    pub specs: Vec<String>,
    pub results: Vec<BlockReport>,
    /// A part of a sharded run (`hnnc verify --shard K/N`, `docs/distributed.md`);
    /// omitted otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<shard::Shard>,
    /// A report made by `hnnc merge` from parts; omitted otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged: Option<shard::Merged>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    pub cells: usize,
    pub splits: usize,
    pub steps: usize,
    pub branches: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlowEntry {
    pub branch: Vec<String>,
    pub step: usize,
    pub t: [f64; 2],
    #[serde(rename = "box")]
    pub bounds: Vec<[f64; 2]>,
    /// The parameters' ranges over the cells of this box (absent without parameters).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnknownReport {
    pub step: usize,
    pub t: [f64; 2],
    pub branch: Vec<String>,
    pub cell: Vec<[f64; 2]>,
    /// The cell's parameter ranges (omitted for a system without parameters).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<[f64; 2]>,
    pub why: String,
    pub stopped: String,
}

/// A simulated violation that the validated replay could not confirm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateReport {
    #[serde(flatten)]
    pub trajectory: Counterexample,
    /// Why the validated replay did not confirm it.
    pub why: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundReport {
    pub step: usize,
    pub branch: Vec<String>,
    pub cells: usize,
    pub splits: usize,
    /// Cells re-gridded earlier than the round length after failing late.
    pub shortened: usize,
    /// Cell runs that succeeded with symbolic remainders, the partition's last rung (0 in
    /// reports before them).
    #[serde(default)]
    pub symbolic: usize,
    /// Of `splits`, those of a cell that failed late made where it stood on its way (a
    /// checkpoint between its start and the failure) instead of from its start (0 in
    /// reports before them).
    #[serde(default)]
    pub resumed: usize,
    /// Control steps the round's cells were advanced before re-gridding.
    pub steps: usize,
    /// Grid level per state (the round's cells are about `2^-level` of its set's extent).
    pub levels: Vec<u32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuningReport {
    pub method: String,
    pub order: u32,
    pub partition: String,
    pub falsification_samples: u64,
    pub rounds: Vec<RoundReport>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockReport {
    /// The block's name (`verify NAME: ...`), else `PLANNER on SCENARIO`, with ` #k` for
    /// the k-th unnamed block of that pair ([`ReachPlan::label`]).
    #[serde(default)]
    pub name: String,
    /// The spec the block is in (as the top level's `specs` names it).
    #[serde(default)]
    pub spec: String,
    pub planner: String,
    pub scenario: String,
    pub verdict: String,
    /// What the block answers: the verdict, or for a window query `window` / `no window`
    /// (unless the verdict is `unsafe`), see [`answer`].
    #[serde(default)]
    pub answer: String,
    /// The block's `expect` as written (`safe`, `window [80, 110]`, ...), or `null`.
    pub expect: Option<String>,
    /// Whether the result matches `expect` (`null` without one).
    pub met: Option<bool>,
    pub reason: String,
    pub wall_s: f64,
    pub stats: Stats,
    pub states: Vec<String>,
    pub modes: Vec<String>,
    pub flowpipe: Vec<FlowEntry>,
    pub counterexample: Option<Counterexample>,
    /// Safe windows of the expectation's window (or the scenario's first), `[]` when none
    /// is certified.
    pub windows: Vec<[f64; 2]>,
    /// The window `windows` belongs to, `null` when the scenario has none.
    pub window: Option<String>,
    /// Where 200 sampled trajectories meet that window's avoided set (intervals of its
    /// state; evidence from plain simulation, not a proof).
    pub window_sampled: Vec<[f64; 2]>,
    pub unknown: Option<UnknownReport>,
    /// A simulated violation the validated replay could not confirm (omitted when none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidate: Option<CandidateReport>,
    /// `--flowpipe-always`: where the reach sets computed after the counterexample stopped
    /// short of the horizon (the flowpipe holds the steps before), omitted otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flowpipe_stopped: Option<UnknownReport>,
    pub tuning: TuningReport,
}

fn pair(i: crate::numeric::Interval) -> [f64; 2] {
    [i.lo(), i.hi()]
}

/// The expectation as the source writes it.
pub fn expect_text(plan: &ReachPlan, e: &Expectation) -> String {
    let name = |w: usize| plan.setup.windows.get(w).map(|w| w.name.clone()).unwrap_or_default();
    match e {
        Expectation::Safe => "safe".into(),
        Expectation::Unsafe => "unsafe".into(),
        Expectation::Unknown => "unknown".into(),
        Expectation::NoWindow { window, holding } => {
            let mut s = "no window".to_string();
            if plan.setup.windows.len() > 1 {
                s += &format!(" {}", name(*window));
            }
            if let Some([a, b]) = holding {
                s += &format!(" [{}, {}]", num::written(*a), num::written(*b));
            }
            s
        }
        Expectation::Window { window, lo, hi } if plan.setup.windows.len() > 1 => {
            format!("window {} [{}, {}]", name(*window), num::written(*lo), num::written(*hi))
        }
        Expectation::Window { lo, hi, .. } => format!("window [{}, {}]", num::written(*lo), num::written(*hi)),
    }
}

/// Whether the result matches the expectation: `window [a, b]` needs a certified window
/// holding `[a, b]`; `no window` holds when no window is certified.
pub fn met(e: &Expectation, r: &BlockResult) -> bool {
    met_of(e, r.verdict, &r.windows)
}

/// [`met`] from the analysis' verdict and the certified windows of every window.
pub fn met_of(e: &Expectation, verdict: Verdict, windows: &[Vec<[f64; 2]>]) -> bool {
    match e {
        Expectation::Safe => verdict == Verdict::Safe,
        Expectation::Unsafe => verdict == Verdict::Unsafe,
        Expectation::Unknown => verdict == Verdict::Unknown,
        Expectation::NoWindow { window, holding: None } => windows.get(*window).is_none_or(|w| w.is_empty()),
        Expectation::NoWindow { window, holding: Some([a, b]) } => {
            windows.get(*window).is_none_or(|ws| !ws.iter().any(|w| w[0] <= *a && *b <= w[1]))
        }
        Expectation::Window { window, lo, hi } => {
            windows.get(*window).is_some_and(|ws| ws.iter().any(|w| w[0] <= *lo && *hi <= w[1]))
        }
    }
}

/// The window a block's report lists: the expectation's, else the scenario's first.
pub fn reported_window(plan: &ReachPlan) -> usize {
    match &plan.settings.expect {
        Some(Expectation::Window { window, .. } | Expectation::NoWindow { window, .. }) => *window,
        _ => 0,
    }
}

fn unknown_report(plan: &ReachPlan, u: &crate::engine::Unknown) -> UnknownReport {
    UnknownReport {
        step: u.step,
        t: pair(u.time),
        branch: branch_names(plan, &u.branch),
        cell: u.cell.iter().map(|b| pair(*b)).collect(),
        params: u.params.iter().map(|b| pair(*b)).collect(),
        why: u.why.to_string(),
        stopped: u.stopped.clone(),
    }
}

/// The report entry of one block.
pub fn block(plan: &ReachPlan, r: &BlockResult, wall_s: f64) -> BlockReport {
    let names = |b: &[usize]| branch_names(plan, b);
    let window = reported_window(plan);
    let mut branches: Vec<&Vec<usize>> = r.flowpipe.iter().map(|e| &e.branch).collect();
    branches.sort();
    branches.dedup();
    let modes = mode_names(plan);
    let (verdict, reason) = answer::verdict(plan, r);
    let windows = r.windows.get(window).cloned().unwrap_or_default();
    BlockReport {
        name: plan.label(),
        spec: plan.source.file.clone(),
        planner: plan.planner.clone(),
        scenario: plan.scenario.clone(),
        verdict: verdict.to_string(),
        answer: answer::of(plan, &verdict.to_string(), &windows).word().to_string(),
        expect: plan.settings.expect.as_ref().map(|e| expect_text(plan, e)),
        met: plan.settings.expect.as_ref().map(|e| met(e, r)),
        reason,
        wall_s,
        stats: Stats {
            cells: r.stats.cells,
            splits: r.stats.splits,
            steps: plan.setup.horizon_steps,
            branches: branches.len(),
        },
        states: plan.system.states.iter().map(|s| s.name.clone()).collect(),
        modes,
        flowpipe: r
            .flowpipe
            .iter()
            .map(|e| FlowEntry {
                branch: names(&e.branch),
                step: e.step,
                t: pair(e.t),
                bounds: e.bounds.iter().map(|b| pair(*b)).collect(),
                params: e.params.iter().map(|b| pair(*b)).collect(),
            })
            .collect(),
        counterexample: r.counterexample.clone(),
        windows,
        window: plan.setup.windows.get(window).map(|w| w.name.clone()),
        window_sampled: r.window_sampled.get(window).cloned().unwrap_or_default(),
        unknown: r.unknown.as_ref().map(|u| unknown_report(plan, u)),
        candidate: r.candidate.as_ref().map(|(c, why)| CandidateReport { trajectory: c.clone(), why: why.clone() }),
        flowpipe_stopped: r.flowpipe_stopped.as_ref().map(|u| unknown_report(plan, u)),
        tuning: TuningReport {
            method: r.tuning.method.clone(),
            order: r.tuning.order,
            partition: r.tuning.partition.clone(),
            falsification_samples: r.tuning.falsification_samples,
            rounds: r
                .tuning
                .rounds
                .iter()
                .map(|x| RoundReport {
                    step: x.step,
                    branch: names(&x.branch),
                    cells: x.cells,
                    splits: x.splits,
                    shortened: x.shortened,
                    symbolic: x.symbolic,
                    resumed: x.resumed,
                    steps: x.steps,
                    levels: x.levels.clone(),
                })
                .collect(),
        },
    }
}

/// A block's answer in human text: `SAFE`, `UNSAFE`, `UNKNOWN`, `WINDOW [74.7, 150]` or
/// `NO WINDOW` (the table, the summaries, the figure's title).
pub fn answer_text(plan: &ReachPlan, b: &BlockReport) -> String {
    answer::of(plan, &b.verdict, &b.windows).text()
}

/// The text table: one row per block.
/// How human text names a block: `P on S` (`P on S #2`), or `NAME (P on S)`.
pub fn title(plan: &ReachPlan) -> String {
    match &plan.name {
        Some(n) => format!("{n} ({} on {})", plan.planner, plan.scenario),
        None => plan.label(),
    }
}

pub fn table(blocks: &[(ReachPlan, BlockReport)]) -> String {
    let rows: Vec<[String; 7]> = blocks
        .iter()
        .map(|(plan, b)| {
            [
                title(plan),
                answer_text(plan, b),
                b.expect.clone().unwrap_or_else(|| "-".into()),
                match b.met {
                    Some(true) => "yes".into(),
                    Some(false) => "NO".into(),
                    None => "-".into(),
                },
                format!("{:.2} s", b.wall_s),
                b.stats.cells.to_string(),
                b.stats.splits.to_string(),
            ]
        })
        .collect();
    let head = ["block", "answer", "expect", "met", "time", "cells", "splits"].map(String::from);
    let mut width = head.clone().map(|h| h.len());
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |r: &[String; 7]| {
        let cells: Vec<String> = r.iter().zip(width).map(|(c, w)| format!("{c:<w$}")).collect();
        cells.join("  ").trim_end().to_string() + "\n"
    };
    let mut out = line(&head);
    for r in &rows {
        out += &line(r);
    }
    out
}
