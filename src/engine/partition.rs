//! Partition and union (the paper's Algorithm 1) with automatic tuning.
//!
//! The set is kept per branch as boxes at a control step. A group (step, branch) is
//! gridded into cells, every cell is advanced (in parallel) for the group's round length,
//! a failing cell is retried at the raised Taylor-model order, then with symbolic
//! remainders as well ([`Ctx::rungs`]) and, failing again, bisected
//! along the state that contributes most and retried, and the
//! boxes where tracks stop are unioned per (step, branch) and gridded again. Tuning: a
//! round that needed no split coarsens the grid one level per state and doubles the round
//! length; a round that split keeps the finest grid its successful cells used and halves
//! it. Groups are processed in (step, branch) order and cells in grid order, so the result
//! does not depend on the number of threads.

use super::cell::{Cell, End, Failure, reach};
use super::{Ctx, Falsifier, Stats, Why};
use crate::numeric::Interval;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::Ordering;

/// Every how many bisections of a cell that meets an unsafe set falsification is tried
/// from its initial states.
const FALSIFY_EVERY: u32 = 4;

/// Most (step, branch) groups waiting at once (branches multiply when triggers cannot
/// decide the mode).
const MAX_GROUPS: usize = 10_000;

/// Largest number of cells one re-gridding makes.
const MAX_GRID: usize = 1024;

/// How a group was run (for the report).
#[derive(Debug, Clone, PartialEq)]
pub struct Round {
    pub step: usize,
    pub branch: Vec<usize>,
    pub cells: usize,
    pub splits: usize,
    /// Cells whose round was cut short (re-gridded earlier) after failing late.
    pub shortened: usize,
    /// Cell runs that succeeded with symbolic remainders (the ladder's last rung).
    pub symbolic: usize,
    /// Splits (counted in `splits`) of a cell that failed late, made where it stood
    /// between its start and the failure rather than from its start.
    pub resumed: usize,
    pub steps: usize,
    pub levels: Vec<u32>,
}

/// A cell that could not be advanced at the smallest width, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Stuck {
    pub failure: Failure,
    pub cell: Cell,
}

/// Everything the partition loop found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Run {
    /// Interval hull per (branch, step) of every state over the step.
    pub flowpipe: BTreeMap<(Vec<usize>, usize), Vec<Interval>>,
    /// Per window: ranges of its state where the avoided set may be met.
    pub bad: Vec<Vec<Interval>>,
    pub rounds: Vec<Round>,
    pub stats: Stats,
    pub stuck: Option<Stuck>,
    /// A counterexample found from the initial states of a cell that kept meeting a set.
    pub found: Option<crate::sim::Counterexample>,
}

struct Group {
    boxes: Vec<(Vec<Interval>, Vec<Interval>)>,
    levels: Vec<u32>,
    steps: usize,
}

/// Limits of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Bisections of one gridded cell.
    pub max_depth: u32,
    /// Bisections tried on a cell that failed late (after some steps) before its round
    /// is cut short instead (re-gridding loses the models' dependencies, so splitting
    /// comes first).
    pub late_splits: u32,
    /// Cell runs in total.
    pub max_cells: usize,
}

/// Runs the partition loop from the initial box, first gridded `counts[i]` ways along
/// each state (1 for automatic partitioning); `falsify` searches the initial states of a
/// cell that keeps meeting a set for a validated counterexample.
pub fn run(ctx: &Ctx<'_>, initial: &[Interval], counts: &[usize], limits: Limits, falsify: &Falsifier<'_>) -> Run {
    let horizon = ctx.plan.setup.horizon_steps;
    let d = initial.len();
    let mut out = Run { bad: vec![Vec::new(); ctx.plan.setup.windows.len()], ..Run::default() };
    let levels: Vec<u32> = counts.iter().map(|c| c.next_power_of_two().trailing_zeros()).collect();
    let mut pending: BTreeMap<(usize, Vec<usize>), Group> = BTreeMap::new();
    let first = grid(&[(initial.to_vec(), initial.to_vec())], counts);
    pending.insert((0, Vec::new()), Group { boxes: first, levels, steps: horizon });
    let mut first_round = true;
    // The contexts a failing cell climbs; once a cell of a wave succeeded only on a rung,
    // later waves start there (decided between waves, so whatever the threads).
    let ladder: Vec<Ctx<'_>> = std::iter::once(ctx.clone()).chain(ctx.rungs()).collect();
    let mut floor = 0;
    while let Some(((step, branch), group)) = pending.pop_first() {
        if step >= horizon {
            continue;
        }
        if pending.len() + 1 > MAX_GROUPS {
            // Branches multiply with every trigger that cannot decide the mode.
            let bounds = group.boxes.first().map(|b| b.0.clone()).unwrap_or_default();
            let failure = Failure {
                step,
                time: ctx.step_time(step),
                branch: branch.clone(),
                why: Why::Budget(format!("more than {MAX_GROUPS} (step, branch) groups are pending")),
                dim: 0,
                checkpoint: None,
            };
            let cell = Cell {
                step,
                branch,
                origin: bounds.clone(),
                bounds,
                levels: group.levels,
                depth: 0,
                steps: group.steps,
                start: None,
                checkpoints: false,
            };
            out.stuck = Some(Stuck { failure, cell });
            return out;
        }
        let boxes = if first_round {
            group.boxes
        } else {
            let counts: Vec<usize> = group.levels.iter().map(|l| 1usize << (*l).min(20)).collect();
            grid(&group.boxes, &capped(&counts, &group.boxes))
        };
        first_round = false;
        let mut wave: Vec<Cell> = boxes
            .into_iter()
            .map(|(bounds, origin)| Cell {
                step,
                branch: branch.clone(),
                origin: if step == 0 { bounds.clone() } else { origin },
                bounds,
                levels: group.levels.clone(),
                depth: 0,
                steps: group.steps.max(1),
                start: None,
                checkpoints: limits.late_splits == 0,
            })
            .collect();
        let mut round = Round {
            step,
            branch: branch.clone(),
            cells: 0,
            splits: 0,
            shortened: 0,
            symbolic: 0,
            resumed: 0,
            steps: group.steps.max(1),
            levels: group.levels.clone(),
        };
        let mut finest = vec![0u32; d];
        let mut fed: Vec<(usize, Vec<usize>)> = Vec::new();
        let mut shortest = round.steps;
        while !wave.is_empty() {
            if let Some(p) = ctx.progress {
                p.pending.store(wave.len(), Ordering::Relaxed);
                p.step.fetch_max(step, Ordering::Relaxed);
            }
            // Counted per cell as it finishes, for the display only (the results are
            // collected in order, whatever the threads).
            let results: Vec<_> = wave
                .par_iter()
                .map(|c| {
                    let (r, rung) = reach_climbing(&ladder, floor, c);
                    if let Some(p) = ctx.progress {
                        let reached = match &r {
                            Ok(_) => (c.step + c.steps).min(horizon),
                            Err(f) => f.step,
                        };
                        p.step.fetch_max(reached, Ordering::Relaxed);
                        p.cells.fetch_add(1, Ordering::Relaxed);
                        p.pending.fetch_sub(1, Ordering::Relaxed);
                    }
                    (r, rung)
                })
                .collect::<Vec<_>>()
                .into_iter()
                .map(|(r, rung)| {
                    if r.is_ok() {
                        floor = floor.max(rung);
                        round.symbolic += usize::from(ladder[rung].settings.symbolic_remainders);
                    }
                    r
                })
                .collect();
            out.stats.cells += wave.len();
            round.cells += wave.len();
            let mut next = Vec::new();
            for (cell, result) in wave.into_iter().zip(results) {
                match result {
                    Ok(tracks) => {
                        shortest = shortest.min(cell.steps);
                        for (f, l) in finest.iter_mut().zip(&cell.levels) {
                            *f = (*f).max(*l);
                        }
                        for mut t in tracks {
                            let end = std::mem::replace(&mut t.end, End::Horizon);
                            let branch = t.branch.clone();
                            record(&mut out, t);
                            if let End::At { step: at, bounds } = end {
                                let g = pending.entry((at, branch.clone())).or_insert_with(|| Group {
                                    boxes: Vec::new(),
                                    levels: vec![0; d],
                                    steps: horizon,
                                });
                                g.boxes.push((bounds, cell.origin.clone()));
                                fed.push((at, branch));
                            }
                        }
                    }
                    Err(mut failure) => {
                        // A cell that keeps meeting a set after a few bisections may be
                        // genuinely unsafe: look for a trajectory from its initial states.
                        if matches!(failure.why, Why::UnsafeMet { .. } | Why::ReachNotProven { .. })
                            && cell.depth > 0
                            && cell.depth.is_multiple_of(FALSIFY_EVERY)
                            && let Some(c) = falsify(&cell.origin)
                        {
                            out.found = Some(c);
                            out.rounds.push(round);
                            return out;
                        }
                        let progress = failure.step.saturating_sub(cell.step);
                        let can_split = failure.why.splits()
                            && cell.depth < limits.max_depth
                            && out.stats.cells + next.len() + 2 <= limits.max_cells
                            && cell.bounds.get(failure.dim).is_some_and(|b| super::cell::splittable(*b));
                        let late = failure.why.splits() && progress >= 1 && cell.steps > 1;
                        if late && !(can_split && cell.depth < limits.late_splits) {
                            // Over-approximation that grew over the steps and did not yield
                            // to a few bisections: split where the cell stood on its way,
                            // keeping the models' dependencies, else re-grid earlier.
                            let halves = failure
                                .checkpoint
                                .take()
                                .filter(|_| can_split)
                                .and_then(|at| Some((cell.resumed_halves(&at, failure.dim)?, at)));
                            if let Some((halves, at)) = halves {
                                at.tracks.into_iter().for_each(|t| record(&mut out, t));
                                next.extend(halves.map(|h| checkpointed(h, limits)));
                                out.stats.splits += 1;
                                round.splits += 1;
                                round.resumed += 1;
                            } else {
                                let mut c = cell;
                                c.steps = (progress / 2).max(1);
                                round.shortened += 1;
                                next.push(c);
                            }
                        } else if let Some(halves) = can_split.then(|| cell.halves(failure.dim)).flatten() {
                            next.extend(halves.map(|h| checkpointed(h, limits)));
                            out.stats.splits += 1;
                            round.splits += 1;
                        } else {
                            out.stuck = Some(Stuck { failure, cell });
                            out.rounds.push(round);
                            return out;
                        }
                    }
                }
            }
            if let Some(p) = ctx.progress {
                p.splits.store(out.stats.splits, Ordering::Relaxed);
            }
            wave = next;
        }
        // Tuning of the groups this round feeds: an easy round coarsens the grid one level
        // per state and doubles the round length; a round that split keeps the finest grid
        // its successful cells used; one that re-gridded early keeps the shortest length
        // that succeeded.
        let levels: Vec<u32> =
            if round.splits > 0 { finest } else { round.levels.iter().map(|l| l.saturating_sub(1)).collect() };
        let steps = if round.shortened > 0 {
            shortest
        } else if round.splits == 0 {
            round.steps.saturating_mul(2)
        } else {
            round.steps
        };
        for key in fed {
            if let Some(g) = pending.get_mut(&key) {
                g.levels = levels.clone();
                g.steps = steps.min(horizon);
            }
        }
        out.rounds.push(round);
    }
    out
}

/// `cell`, keeping checkpoints once it is past the bisections from its start (before, a
/// late failure bisects it from there, and copies of its models would go unused).
fn checkpointed(mut cell: Cell, limits: Limits) -> Cell {
    cell.checkpoints = cell.depth >= limits.late_splits;
    cell
}

/// A track's boxes (keyed by the branch as it was at the box's step, so that the last
/// mode of an entry is the mode in force there) and window evidence, into the run.
fn record(out: &mut Run, t: super::cell::Track) {
    for (k, len, b) in t.boxes {
        let at_step = t.branch[..len.min(t.branch.len())].to_vec();
        out.flowpipe
            .entry((at_step, k))
            .and_modify(|h| h.iter_mut().zip(&b).for_each(|(a, x)| *a = a.hull(*x)))
            .or_insert(b);
    }
    for (w, bad) in t.bad.into_iter().enumerate() {
        if let Some(slot) = out.bad.get_mut(w) {
            slot.extend(bad);
        }
    }
}

/// Grid counts reduced (finest states first) until the grid has at most `MAX_GRID`
/// cells; states where the boxes' hull is a point get one cell.
fn capped(counts: &[usize], boxes: &[(Vec<Interval>, Vec<Interval>)]) -> Vec<usize> {
    let hull = hull_of(boxes);
    let mut c: Vec<usize> =
        counts.iter().zip(&hull).map(|(n, h)| if super::cell::splittable(*h) { (*n).max(1) } else { 1 }).collect();
    while c.iter().product::<usize>() > MAX_GRID {
        let (i, _) = c.iter().enumerate().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0))).unwrap_or((0, &1));
        c[i] = c[i].div_ceil(2);
    }
    c
}

fn hull_of(boxes: &[(Vec<Interval>, Vec<Interval>)]) -> Vec<Interval> {
    let mut it = boxes.iter();
    let Some((first, _)) = it.next() else { return Vec::new() };
    it.fold(first.clone(), |h, (b, _)| h.iter().zip(b).map(|(x, y)| x.hull(*y)).collect())
}

/// Covers the union of `boxes` by a grid of `counts[i]` pieces per state over their hull:
/// each grid cell that meets a box becomes the hull of its intersections with the boxes
/// (so gaps between boxes stay gaps at the grid's resolution). Origins are joined the same
/// way. Neighbouring grid cells share their edge, so every point of every box is covered.
pub(crate) fn grid(boxes: &[(Vec<Interval>, Vec<Interval>)], counts: &[usize]) -> Vec<(Vec<Interval>, Vec<Interval>)> {
    let hull = hull_of(boxes);
    let d = hull.len();
    if d == 0 {
        return boxes.to_vec();
    }
    let edges: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            let (lo, hi) = (hull[i].lo(), hull[i].hi());
            let n = if super::cell::splittable(hull[i]) { counts.get(i).copied().unwrap_or(1).max(1) } else { 1 };
            (0..=n)
                .map(|j| {
                    if j == 0 {
                        lo
                    } else if j == n {
                        hi
                    } else {
                        (lo + (hi - lo) * (j as f64 / n as f64)).min(hi)
                    }
                })
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    let mut index = vec![0usize; d];
    loop {
        let g: Vec<Interval> =
            (0..d).map(|i| Interval::from_bounds(edges[i][index[i]], edges[i][index[i] + 1])).collect();
        let mut cell: Option<(Vec<Interval>, Vec<Interval>)> = None;
        for (b, o) in boxes {
            let meet: Option<Vec<Interval>> = b.iter().zip(&g).map(|(x, y)| x.intersect(*y)).collect();
            if let Some(m) = meet {
                cell = Some(match cell {
                    None => (m, o.clone()),
                    Some((c, co)) => (
                        c.iter().zip(&m).map(|(a, x)| a.hull(*x)).collect(),
                        co.iter().zip(o).map(|(a, x)| a.hull(*x)).collect(),
                    ),
                });
            }
        }
        out.extend(cell);
        // next grid index, last state fastest
        let mut i = d;
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            index[i] += 1;
            if index[i] + 1 < edges[i].len() {
                break;
            }
            index[i] = 0;
        }
    }
}

/// A cell's run on rung `floor` of `ladder` and, while its enclosure fails in a way a
/// split could help, once more on each costlier rung, rung `r` only for a cell bisected
/// at least `r - 1` times (a split is cheaper than a costlier rung where it suffices):
/// the last answer (success or the failure that guides the split) and its rung.
fn reach_climbing(ladder: &[Ctx<'_>], floor: usize, cell: &Cell) -> (super::cell::Outcome, usize) {
    let mut rung = floor.min(ladder.len() - 1);
    let mut outcome = reach(&ladder[rung], cell);
    while rung + 1 < ladder.len() && rung <= cell.depth as usize {
        match &outcome {
            Err(f) if f.why.splits() && !ladder[0].out_of_time() => {
                rung += 1;
                outcome = reach(&ladder[rung], cell);
            }
            _ => break,
        }
    }
    (outcome, rung)
}
