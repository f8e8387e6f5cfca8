//! `hnnc verify --shard K/N`: every block's initial set is cut into top-level cells
//! (`engine::shard`), and this run verifies the cells of shard `K` only, one after
//! another, each with the whole engine; the part's report records them for `hnnc merge`
//! (`docs/distributed.md`).

use super::progress::Display;
use super::verify::{Prepared, TimeLimit, VerifyArgs, limit_of, run_engine};
use crate::engine::{Region, shard::owner, shard::top_grid};
use crate::nn::Network;
use crate::plan::ReachPlan;
use crate::report::shard::{Missing, Shard, ShardBlock, ShardCell, ShardSettings, combine, digest};
use crate::report::{self, BlockReport};
use std::time::Instant;

/// `--shard K/N`: shard `index` (0-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardArg {
    pub index: usize,
    pub count: usize,
}

/// Reads `--shard K/N`: `0 <= K < N` (Slurm's `--array=0-(N-1)` numbering).
pub fn parse_shard(s: &str) -> Result<ShardArg, String> {
    let bad = || format!("--shard takes K/N with 0 <= K < N (like 0/4, numbered as Slurm's job arrays), got `{s}`");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (index, count) = (k.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
    if count == 0 || index >= count {
        return Err(bad());
    }
    if count > MAX_SHARD_CELLS {
        return Err(format!("--shard takes at most {MAX_SHARD_CELLS} shards, got {count}"));
    }
    Ok(ShardArg { index, count })
}

/// Top-level cells per block without `--shard-cells`: one per shard.
pub fn default_cells(shards: usize) -> usize {
    shards.max(1)
}

/// The top-level cells asked for per block.
pub(super) fn cells_wanted(args: &VerifyArgs, shard: ShardArg) -> usize {
    args.shard_cells.unwrap_or_else(|| default_cells(shard.count))
}

/// The settings a part records (and its digest covers).
pub(super) fn settings(args: &VerifyArgs) -> ShardSettings {
    ShardSettings {
        hnnc: env!("CARGO_PKG_VERSION").to_string(),
        time_limit: args.time_limit.map(|t| match t {
            TimeLimit::Seconds(s) => format!("{s}"),
            TimeLimit::None => "none".to_string(),
        }),
        flowpipe_always: args.flowpipe_always,
    }
}

/// Where a block stands in the run: its spec as the report names it, and the index of its
/// plan among every spec's blocks.
pub(super) struct Placed<'a> {
    pub spec: &'a str,
    pub plan: usize,
}

/// Runs shard `shard`'s cells of one block, one after another, within the block's time
/// limit together; `None` when none of the block's cells is this shard's. After Ctrl-C
/// the cells not started are left out (the part then does not cover them).
pub(super) fn run_block(
    plan: &ReachPlan,
    nets: &[Network],
    args: &VerifyArgs,
    display: &Display,
    shard: ShardArg,
    at: Placed<'_>,
) -> Option<(BlockReport, ShardBlock)> {
    let grid = top_grid(plan, cells_wanted(args, shard));
    let mine: Vec<usize> = (0..grid.cells.len()).filter(|i| owner(*i, shard.count) == shard.index).collect();
    if mine.is_empty() {
        return None;
    }
    let start = Instant::now();
    let limit = limit_of(plan, args);
    let mut cells = Vec::new();
    let mut missing = Vec::new();
    for &i in &mine {
        let bounds: Vec<[f64; 2]> = grid.cells[i].iter().map(|b| [b.lo(), b.hi()]).collect();
        if super::interrupt::interrupted() {
            missing.push(Missing { index: i, bounds, why: "interrupted before it started".into() });
            continue;
        }
        // The cells share the block's limit; one that starts after it ends at once, UNKNOWN.
        let left = limit.map(|l| (l - start.elapsed().as_secs_f64()).max(1e-9));
        let region = Region { cell: &grid.cells[i], grid: &grid.counts };
        let (result, wall) = run_engine(plan, nets, args, display, left, Some(region));
        cells.push(ShardCell {
            index: i,
            bounds,
            analysis: result.verdict.to_string(),
            windows: result.windows.clone(),
            window_sampled: result.window_sampled.clone(),
            report: BlockReport { spec: at.spec.to_string(), ..report::block(plan, &result, wall) },
        });
    }
    let total = grid.cells.len();
    let refs: Vec<&ShardCell> = cells.iter().collect();
    let block = combine(plan, total, &refs, &missing);
    let sb =
        ShardBlock { plan: at.plan, spec: at.spec.to_string(), name: plan.label(), grid: grid.counts, total, cells };
    Some((block, sb))
}

/// The part's `shard` field: every selected block's plan and the cells this shard ran.
pub(super) fn section(
    preps: &[Option<Prepared>],
    args: &VerifyArgs,
    shard: ShardArg,
    blocks: Vec<ShardBlock>,
) -> Result<Shard, String> {
    let plans: Vec<ReachPlan> =
        preps.iter().flatten().flat_map(|p| p.blocks.iter().map(|(plan, _)| plan.clone())).collect();
    let cells = cells_wanted(args, shard);
    let settings = settings(args);
    let digest = digest(cells, &settings, &plans)?;
    Ok(Shard { index: shard.index, count: shard.count, cells, digest, settings, plans, blocks })
}

/// Most top-level cells per block (each is a whole engine run).
pub const MAX_SHARD_CELLS: usize = 4096;

/// `--shard-cells`: a positive number, at most [`MAX_SHARD_CELLS`].
pub fn parse_cells(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=MAX_SHARD_CELLS).contains(&n) => Ok(n),
        _ => Err(format!("--shard-cells takes a number of cells from 1 to {MAX_SHARD_CELLS}, got `{s}`")),
    }
}
