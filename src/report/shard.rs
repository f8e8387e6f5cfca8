//! Sharded runs in the report (`docs/distributed.md`): what a shard's part records of its
//! top-level cells, and how cells' reports combine into one block report, for a shard
//! (its own cells) and for `hnnc merge` (every cell of every part) alike.
//!
//! Invariant: the combination is sound. UNSAFE only from a cell's confirmed
//! counterexample; SAFE only when every cell of the block ran and its analysis is SAFE;
//! flowpipes are unioned (interval hull per branch and step); a window is certified only
//! where every cell certifies it.

use super::{BlockReport, FlowEntry, Stats, TuningReport, UnknownReport, answer, met_of, reported_window};
use crate::engine::{Verdict, WindowClaim, mode_names, safe_reason};
use crate::plan::ReachPlan;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a part (`hnnc verify --shard K/N`) says of itself: the report's `shard` field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shard {
    /// This part's shard, 0-based (`K` of `--shard K/N`).
    pub index: usize,
    /// Shards in all (`N`).
    pub count: usize,
    /// Top-level cells asked for per block (`--shard-cells`).
    pub cells: usize,
    /// `sha256:` and the hex digest of the plans and settings below: parts merge only when
    /// their digests are equal.
    pub digest: String,
    pub settings: ShardSettings,
    /// The plans of the blocks run, in the order of `blocks` (what `hnnc merge` needs to
    /// combine, without the spec).
    pub plans: Vec<ReachPlan>,
    pub blocks: Vec<ShardBlock>,
}

/// The settings that change answers, so that parts run differently cannot be merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardSettings {
    /// The hnnc version that ran the part.
    pub hnnc: String,
    /// `--time-limit` as given (`null`: each block's own or the default).
    pub time_limit: Option<String>,
    pub flowpipe_always: bool,
}

/// One block of a part: its grid and the cells this shard ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardBlock {
    /// The block's plan: its index in `plans`.
    pub plan: usize,
    pub spec: String,
    /// As [`BlockReport::name`].
    pub name: String,
    /// Pieces per state, then per parameter, of the block's top-level grid.
    pub grid: Vec<usize>,
    /// Cells in the grid (the product of `grid`), numbered `0..total` in grid order.
    pub total: usize,
    /// The cells this shard ran (cell `i` belongs to shard `i mod count`).
    pub cells: Vec<ShardCell>,
}

/// One top-level cell and its answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardCell {
    pub index: usize,
    /// The cell: one interval per state, then per parameter.
    #[serde(rename = "box")]
    pub bounds: Vec<[f64; 2]>,
    /// The safety analysis' verdict (`report.verdict` of a window query may say
    /// `unknown` after a SAFE analysis, see `answer`).
    pub analysis: String,
    /// Per window of the scenario, its certified safe intervals.
    pub windows: Vec<Vec<[f64; 2]>>,
    /// Per window, where sampled trajectories meet its avoided set.
    pub window_sampled: Vec<Vec<[f64; 2]>>,
    /// The block's report for this cell's initial states.
    pub report: BlockReport,
}

/// What a merged report says of its parts: the report's `merged` field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Merged {
    /// Shards in all, and the parts merged (fewer with `--partial`).
    pub count: usize,
    pub parts: Vec<usize>,
    pub cells: usize,
    pub digest: String,
    pub blocks: Vec<MergedBlock>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedBlock {
    pub spec: String,
    pub name: String,
    pub total: usize,
    pub cells: Vec<MergedCell>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedCell {
    pub index: usize,
    pub shard: usize,
    /// The cell's `report.verdict`, or `missing` (its part was not merged).
    pub verdict: String,
}

/// A cell whose part is missing (`hnnc merge --partial`).
#[derive(Debug, Clone, PartialEq)]
pub struct Missing {
    pub index: usize,
    /// States, then parameters.
    pub bounds: Vec<[f64; 2]>,
    pub why: String,
}

/// The digest of a sharded run: `sha256:` and the hex SHA-256 of the JSON of the number of
/// cells, the settings and the plans (a plan names its networks with their SHA-256, so a
/// changed weight file changes it too).
pub fn digest(cells: usize, settings: &ShardSettings, plans: &[ReachPlan]) -> Result<String, String> {
    use sha2::{Digest, Sha256};
    #[derive(Serialize)]
    struct Digested<'a> {
        cells: usize,
        settings: &'a ShardSettings,
        plans: &'a [ReachPlan],
    }
    let text = serde_json::to_string(&Digested { cells, settings, plans })
        .map_err(|e| format!("cannot serialise the plans for their digest: {e}"))?;
    let hex: String = Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("sha256:{hex}"))
}

/// Reads a verdict word of the report.
pub fn verdict_word(w: &str) -> Option<Verdict> {
    [Verdict::Safe, Verdict::Unsafe, Verdict::Unknown].into_iter().find(|v| v.to_string() == w)
}

/// The block report of the cells `cells` (of `total` in the block's grid) and of the
/// cells `missing`, which did not run.
pub fn combine(plan: &ReachPlan, total: usize, cells: &[&ShardCell], missing: &[Missing]) -> BlockReport {
    let mut cells: Vec<&ShardCell> = cells.to_vec();
    cells.sort_by_key(|c| c.index);
    let analysis = |c: &ShardCell| verdict_word(&c.analysis).unwrap_or(Verdict::Unknown);
    let prefix = |i: usize| if total > 1 { format!("cell {i} of {total}: ") } else { String::new() };
    let first_unsafe = cells.iter().find(|c| analysis(c) == Verdict::Unsafe);
    let unknown: Vec<&ShardCell> = cells.iter().copied().filter(|c| analysis(c) == Verdict::Unknown).collect();
    let nw = plan.setup.windows.len();
    let (verdict, reason, windows_all) = if let Some(c) = first_unsafe {
        (Verdict::Unsafe, prefix(c.index) + &c.report.reason, vec![Vec::new(); nw])
    } else if !unknown.is_empty() || !missing.is_empty() {
        let mut parts = Vec::new();
        if let Some(c) = unknown.first() {
            parts.push(prefix(c.index) + &c.report.reason);
        }
        if unknown.len() > 1 {
            let list: Vec<usize> = unknown.iter().map(|c| c.index).collect();
            parts.push(format!("{} of {total} cells are unknown: {}", list.len(), index_list(&list)));
        }
        if let Some(m) = missing.first() {
            let list: Vec<usize> = missing.iter().map(|m| m.index).collect();
            parts.push(format!("{} of {total} cells were not run: {} ({})", list.len(), index_list(&list), m.why));
        }
        (Verdict::Unknown, parts.join("; "), vec![Vec::new(); nw])
    } else {
        let windows_all: Vec<Vec<[f64; 2]>> = (0..nw)
            .map(|w| {
                let mut it = cells.iter().map(|c| c.windows.get(w).cloned().unwrap_or_default());
                let first = it.next().unwrap_or_default();
                it.fold(first, |acc, ws| intersect(&acc, &ws))
            })
            .collect();
        let sampled = cells.first().map(|c| c.window_sampled.clone()).unwrap_or_default();
        let claims: Vec<WindowClaim<'_>> = windows_all
            .iter()
            .enumerate()
            .map(|(window, certified)| WindowClaim {
                window,
                certified,
                sampled: sampled.get(window).map(Vec::as_slice).unwrap_or_default(),
            })
            .collect();
        let candidate = cells.iter().find_map(|c| c.report.candidate.as_ref());
        let reason = safe_reason(plan, &claims, candidate.map(|c| (&c.trajectory, c.why.as_str())));
        (Verdict::Safe, reason, windows_all)
    };
    let (shown, reason) = answer::verdict_of(plan, verdict, &reason, &windows_all);
    let window = reported_window(plan);
    let windows = windows_all.get(window).cloned().unwrap_or_default();
    let flowpipe = union(plan, &cells);
    let mut branches: Vec<&Vec<String>> = flowpipe.iter().map(|e| &e.branch).collect();
    branches.sort();
    branches.dedup();
    let first = cells.first().map(|c| &c.report);
    let ns = plan.system.states.len();
    BlockReport {
        name: plan.label(),
        spec: first.map(|r| r.spec.clone()).unwrap_or_else(|| plan.source.file.clone()),
        planner: plan.planner.clone(),
        scenario: plan.scenario.clone(),
        verdict: shown.to_string(),
        answer: answer::of(plan, &shown.to_string(), &windows).word().to_string(),
        expect: plan.settings.expect.as_ref().map(|e| super::expect_text(plan, e)),
        met: plan.settings.expect.as_ref().map(|e| met_of(e, verdict, &windows_all)),
        reason,
        wall_s: cells.iter().map(|c| c.report.wall_s).sum(),
        stats: Stats {
            cells: cells.iter().map(|c| c.report.stats.cells).sum(),
            splits: cells.iter().map(|c| c.report.stats.splits).sum(),
            steps: plan.setup.horizon_steps,
            branches: branches.len(),
        },
        states: plan.system.states.iter().map(|s| s.name.clone()).collect(),
        modes: mode_names(plan),
        flowpipe,
        counterexample: first_unsafe.and_then(|c| c.report.counterexample.clone()),
        windows,
        window: plan.setup.windows.get(window).map(|w| w.name.clone()),
        window_sampled: first.map(|r| r.window_sampled.clone()).unwrap_or_default(),
        unknown: match (unknown.first(), missing.first()) {
            (Some(c), _) => c.report.unknown.clone(),
            (None, Some(m)) => Some(UnknownReport {
                step: 0,
                t: [0.0, 0.0],
                branch: Vec::new(),
                cell: m.bounds.iter().take(ns).copied().collect(),
                params: m.bounds.iter().skip(ns).copied().collect(),
                why: format!("cell {} of {total} was not run: {}", m.index, m.why),
                stopped: "its part was not merged".into(),
            }),
            (None, None) => None,
        },
        candidate: cells.iter().find_map(|c| c.report.candidate.clone()),
        flowpipe_stopped: cells.iter().find_map(|c| c.report.flowpipe_stopped.clone()),
        tuning: TuningReport {
            method: first.map(|r| r.tuning.method.clone()).unwrap_or_default(),
            order: first.map_or(0, |r| r.tuning.order),
            partition: first.map(|r| r.tuning.partition.clone()).unwrap_or_default(),
            falsification_samples: cells.iter().map(|c| c.report.tuning.falsification_samples).sum(),
            rounds: cells.iter().flat_map(|c| c.report.tuning.rounds.iter().cloned()).collect(),
        },
    }
}

/// The cells' flowpipes unioned: per (branch, step) the hull of their boxes, sorted by
/// step and then branch as the engine sorts it (mode by mode, in the planner's order).
/// Where a cell's reach sets stopped short (`flowpipe_stopped`), only the steps every cell
/// covered are kept, as the engine keeps them.
fn union(plan: &ReachPlan, cells: &[&ShardCell]) -> Vec<FlowEntry> {
    let modes = mode_names(plan);
    let key = |b: &[String]| -> Vec<usize> {
        b.iter().map(|m| modes.iter().position(|n| n == m).unwrap_or(usize::MAX)).collect()
    };
    let until = cells
        .iter()
        .filter(|c| c.report.flowpipe_stopped.is_some())
        .map(|c| c.report.flowpipe.iter().map(|e| e.step + 1).max().unwrap_or(0))
        .min()
        .unwrap_or(usize::MAX);
    let mut out: BTreeMap<(usize, Vec<usize>), FlowEntry> = BTreeMap::new();
    for e in cells.iter().flat_map(|c| &c.report.flowpipe).filter(|e| e.step < until) {
        out.entry((e.step, key(&e.branch)))
            .and_modify(|h| {
                h.t = hull(h.t, e.t);
                h.bounds.iter_mut().zip(&e.bounds).for_each(|(a, b)| *a = hull(*a, *b));
                h.params.iter_mut().zip(&e.params).for_each(|(a, b)| *a = hull(*a, *b));
            })
            .or_insert_with(|| e.clone());
    }
    out.into_values().collect()
}

fn hull(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0].min(b[0]), a[1].max(b[1])]
}

/// The intervals common to two lists of disjoint closed intervals.
pub fn intersect(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for x in a {
        for y in b {
            let (lo, hi) = (x[0].max(y[0]), x[1].min(y[1]));
            if lo <= hi {
                out.push([lo, hi]);
            }
        }
    }
    out.sort_by(|p, q| p[0].total_cmp(&q[0]));
    out
}

/// `0, 3, 5` (at most 12 shown, then how many more).
pub fn index_list(list: &[usize]) -> String {
    let shown: Vec<String> = list.iter().take(12).map(|i| i.to_string()).collect();
    match list.len().checked_sub(12) {
        Some(more) if more > 0 => format!("{} and {more} more", shown.join(", ")),
        _ => shown.join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersect_of_interval_lists() {
        let a = [[0.0, 2.0], [5.0, 9.0]];
        let b = [[1.0, 6.0], [8.0, 10.0]];
        assert_eq!(intersect(&a, &b), vec![[1.0, 2.0], [5.0, 6.0], [8.0, 9.0]]);
        assert!(intersect(&a, &[]).is_empty());
        assert_eq!(intersect(&[[0.0, 1.0]], &[[1.0, 2.0]]), vec![[1.0, 1.0]]);
    }

    #[test]
    fn index_lists_are_short() {
        assert_eq!(index_list(&[0, 3]), "0, 3");
        let long: Vec<usize> = (0..15).collect();
        assert!(index_list(&long).ends_with("11 and 3 more"));
    }
}
