//! The top-level cells of a sharded run (`docs/distributed.md`): a block's initial set
//! (states, then parameters) cut into a fixed grid, each cell verified on its own by
//! [`super::verify`] with [`super::Options::region`], so that cells can run on different
//! machines and their answers be merged.
//!
//! Invariant: the grid depends only on the plan and the number of cells asked for, and a
//! cell's answer only on the plan and the cell, never on the shard that runs it, so a
//! merge of any sharding gives the same answers. The cells cover the initial set: they
//! are [`super::partition::grid`]'s cells of its outer box, whose neighbours share edges.

use super::params;
use crate::numeric::Interval;
use crate::plan::ReachPlan;

/// A block's top-level cells.
#[derive(Debug, Clone, PartialEq)]
pub struct TopGrid {
    /// Pieces per state of the analysed plan (states, then parameters).
    pub counts: Vec<usize>,
    /// The cells in grid order (the last state varies fastest).
    pub cells: Vec<Vec<Interval>>,
}

/// Cuts the block's initial box into `wanted` cells: the prime factors of `wanted`, the
/// largest first, each multiply the pieces of the state whose pieces are widest (in the
/// spec's units; the first such state on a tie). States that are a point are never cut,
/// so an initial set that is a point gives one cell.
pub fn top_grid(plan: &ReachPlan, wanted: usize) -> TopGrid {
    let analysed = params::as_states(plan);
    let whole: Vec<Interval> = analysed
        .setup
        .initial
        .iter()
        .map(|r| {
            let b = r.outer();
            Interval::from_bounds(b.lo, b.hi)
        })
        .collect();
    let mut counts = vec![1usize; whole.len()];
    for p in prime_factors(wanted.max(1)) {
        let widest = whole
            .iter()
            .enumerate()
            .filter(|(_, b)| super::cell::splittable(**b))
            .map(|(i, b)| (i, b.width_up() / counts[i] as f64))
            .fold(None::<(usize, f64)>, |best, (i, w)| match best {
                Some((_, bw)) if bw >= w => best,
                _ => Some((i, w)),
            });
        if let Some((i, _)) = widest {
            counts[i] *= p;
        }
    }
    let cells = super::partition::grid(&[(whole.clone(), whole)], &counts).into_iter().map(|(b, _)| b).collect();
    TopGrid { counts, cells }
}

/// The shard (0-based, of `shards`) that runs top-level cell `cell`: cells are dealt out
/// in turn, so neighbouring cells (often of like difficulty) go to different shards.
pub fn owner(cell: usize, shards: usize) -> usize {
    cell % shards.max(1)
}

/// The prime factors of `n`, largest first (`12` gives 3, 2, 2).
fn prime_factors(mut n: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut p = 2;
    while p * p <= n {
        while n.is_multiple_of(p) {
            out.push(p);
            n /= p;
        }
        p += 1;
    }
    if n > 1 {
        out.push(n);
    }
    out.reverse();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prime_factors_largest_first() {
        assert_eq!(prime_factors(1), Vec::<usize>::new());
        assert_eq!(prime_factors(7), vec![7]);
        assert_eq!(prime_factors(12), vec![3, 2, 2]);
        assert_eq!(prime_factors(28), vec![7, 2, 2]);
    }

    #[test]
    fn owner_deals_in_turn() {
        let owners: Vec<usize> = (0..7).map(|c| owner(c, 3)).collect();
        assert_eq!(owners, vec![0, 1, 2, 0, 1, 2, 0]);
    }
}
