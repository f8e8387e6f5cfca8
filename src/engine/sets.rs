//! Linear sets against Taylor models: whether a modelled set may meet a set (outer
//! reading of the coefficients, for unsafe and avoided sets) or lies surely inside it
//! (inner reading, for goals and reach targets).

use crate::check::model::LinearConstraint;
use crate::numeric::{Interval, Segment, TaylorModel};
use crate::plan::SetPlan;
use std::borrow::Cow;
use std::cell::OnceCell;

/// Domain reductions of the linear dominated bounder in set checks.
pub(super) const LDB_ITERATIONS: usize = 4;

/// Whether `test` holds for the range of `sum_i c_i x_i - b` over the modelled set (with
/// the coefficients' and bound's intervals: for every point and every admissible
/// coefficient value, the value is in the range): the plain bound first, then, only if
/// that fails, the linear dominated bounder's tighter one, on the same model.
fn range_passes(c: &LinearConstraint, x: &[TaylorModel], test: impl Fn(Interval) -> bool) -> bool {
    constraint_model(c, x).is_some_and(|g| test(g.bound()) || test(g.bound_ldb(LDB_ITERATIONS)))
}

/// `sum_i c_i x_i - b` as a Taylor model over the modelled set's variables.
fn constraint_model(c: &LinearConstraint, x: &[TaylorModel]) -> Option<TaylorModel> {
    let like = x.first()?;
    let mut g =
        TaylorModel::constant(like.nvars(), like.order(), -Interval::from_bounds(c.bound.lo, c.bound.hi)).ok()?;
    for (ci, xi) in c.coeffs.iter().zip(x) {
        if ci.lo == 0.0 && ci.hi == 0.0 {
            continue;
        }
        g = g.add(&xi.mul_interval(Interval::from_bounds(ci.lo, ci.hi))).ok()?;
    }
    Some(g)
}

/// Every constraint of `set` as `sum c_i x_i - b` over the models' variables (each
/// point of the set has them all `<= 0`, for some admissible coefficients).
pub fn constraint_models(set: &SetPlan, x: &[TaylorModel]) -> Option<Vec<TaylorModel>> {
    set.constraints.iter().map(|c| constraint_model(c, x)).collect()
}

/// Per cell variable (the first `d` variables of the models), its share of the range of
/// the set's constraint that is nearest to being proved violated (the largest lower bound
/// relative to its width): the magnitudes of the terms that contain it. Bisecting the
/// largest is what can separate the modelled set from `set`; weighing the states' own
/// ranges instead lets a state that is already a sliver (but the only term of its own
/// model) draw every split.
pub fn contributions(set: &SetPlan, x: &[TaylorModel], d: usize) -> Option<Vec<f64>> {
    let nearest = set
        .constraints
        .iter()
        .filter_map(|c| {
            let g = constraint_model(c, x)?;
            let r = g.bound();
            let w = r.width_up();
            (w > 0.0 && w.is_finite()).then(|| (r.lo() / w, g))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    let mut score = vec![0.0f64; d];
    for (exps, c) in nearest.poly().terms() {
        for (i, e) in exps.iter().enumerate().take(d) {
            if *e > 0 {
                score[i] += c.abs();
            }
        }
    }
    Some(score)
}

/// Whether no point of the modelled set can satisfy `c` (for any admissible coefficients).
fn surely_violated(c: &LinearConstraint, x: &[TaylorModel]) -> bool {
    range_passes(c, x, |r| if c.strict { r.lo() >= 0.0 } else { r.lo() > 0.0 })
}

/// Whether every point of the modelled set satisfies `c` (for every admissible coefficient).
fn surely_holds(c: &LinearConstraint, x: &[TaylorModel]) -> bool {
    range_passes(c, x, |r| if c.strict { r.hi() < 0.0 } else { r.hi() <= 0.0 })
}

/// Whether the modelled set may meet `set` (false only when provably disjoint).
pub fn may_meet(set: &SetPlan, x: &[TaylorModel]) -> bool {
    !set.constraints.iter().any(|c| surely_violated(c, x))
}

/// Whether the modelled set lies inside `set` (true only when proved).
pub fn surely_inside(set: &SetPlan, x: &[TaylorModel]) -> bool {
    set.constraints.iter().all(|c| surely_holds(c, x))
}

/// Quick test on a box: whether it may meet `set`.
pub fn box_may_meet(set: &SetPlan, b: &[Interval]) -> bool {
    !set.constraints.iter().any(|c| {
        let mut r = -Interval::from_bounds(c.bound.lo, c.bound.hi);
        for (ci, bi) in c.coeffs.iter().zip(b) {
            if ci.lo != 0.0 || ci.hi != 0.0 {
                r = r + Interval::from_bounds(ci.lo, ci.hi) * *bi;
            }
        }
        if c.strict { r.lo() >= 0.0 } else { r.lo() > 0.0 }
    })
}

/// Domain reductions of the linear dominated bounder for a segment's box.
const HULL_LDB_ITERATIONS: usize = 3;

/// A segment's hull of state `i` tightened by the linear dominated bounder. The
/// flowpipe's own hull is the term-wise bound: most segments are far from every set, and
/// tightening all of them was a quarter of a TORA cell's time.
fn tight_state(seg: &Segment, i: usize) -> Interval {
    Interval::from_bounds(tight_end(seg, i, false), tight_end(seg, i, true))
}

/// One end of [`tight_state`] (the lower, or with `upper` the upper), computed alone.
fn tight_end(seg: &Segment, i: usize, upper: bool) -> f64 {
    let cheap = seg.hull[i];
    let Some(m) = seg.models.get(i) else { return cheap.end(upper) };
    let e = m.bound_ldb_end(HULL_LDB_ITERATIONS, upper);
    if upper { e.min(cheap.hi()) } else { e.max(cheap.lo()) }
}

/// A segment whose tightened box ([`tight_state`] of every state) is computed at most
/// once, when first needed.
pub struct SegmentBox<'a> {
    /// The segment.
    pub seg: &'a Segment,
    tight: OnceCell<Vec<Interval>>,
}

impl<'a> SegmentBox<'a> {
    /// `seg`, its box not yet tightened.
    pub fn new(seg: &'a Segment) -> SegmentBox<'a> {
        SegmentBox { seg, tight: OnceCell::new() }
    }

    /// The tightened box.
    pub fn tight(&self) -> &[Interval] {
        self.tight.get_or_init(|| (0..self.seg.hull.len()).map(|i| tight_state(self.seg, i)).collect())
    }

    /// Whether the segment's box may meet `set`: its cheap hull first, then, only if that
    /// meets it, the tightened one.
    pub fn may_meet(&self, set: &SetPlan) -> bool {
        box_may_meet(set, &self.seg.hull) && box_may_meet(set, self.tight())
    }
}

/// The hull of the segments' tightened boxes, tightening only the segments whose cheap
/// bound could still hold an end of it: a tightened bound lies inside the cheap one, so
/// once the segments are taken by their cheap ends, none past the best tightened end can
/// move it. The same box as tightening every segment (boxes tightened already are
/// reused). `None` without segments.
pub fn segments_hull(segs: &[SegmentBox<'_>]) -> Option<Vec<Interval>> {
    let d = segs.first()?.seg.hull.len();
    let cheap = |j: usize, i: usize| segs[j].seg.hull[i];
    let mut order: Vec<usize> = (0..segs.len()).collect();
    let mut out = Vec::with_capacity(d);
    for i in 0..d {
        // each end alone: the segments that hold the lowest values are seldom those that
        // hold the highest
        let at = |j: usize, upper: bool| match segs[j].tight.get() {
            Some(t) => t[i].end(upper),
            None => tight_end(segs[j].seg, i, upper),
        };
        order.sort_by(|&a, &b| cheap(a, i).lo().total_cmp(&cheap(b, i).lo()));
        let mut lo = f64::INFINITY;
        for &j in &order {
            if cheap(j, i).lo() >= lo {
                break;
            }
            lo = lo.min(at(j, false));
        }
        order.sort_by(|&a, &b| cheap(b, i).hi().total_cmp(&cheap(a, i).hi()));
        let mut hi = f64::NEG_INFINITY;
        for &j in &order {
            if cheap(j, i).hi() <= hi {
                break;
            }
            hi = hi.max(at(j, true));
        }
        out.push(Interval::from_bounds(lo, hi));
    }
    Some(out)
}

/// The segment models restricted to the `k`-th of `pieces` equal parts of its time
/// variable `tau` (the last variable).
pub fn time_piece(models: &[TaylorModel], k: usize, pieces: usize) -> Option<Vec<TaylorModel>> {
    let n = pieces as f64;
    let lo = -1.0 + 2.0 * k as f64 / n;
    let hi = if k + 1 == pieces { 1.0 } else { -1.0 + 2.0 * (k + 1) as f64 / n };
    // Neighbours compute their shared end with the same expression, so the pieces cover
    // [-1, 1] without gaps.
    tau_piece(models, Interval::from_bounds(lo.max(-1.0), hi.min(1.0)))
}

/// The segment models with their time variable `tau` (the last) restricted to `piece`
/// (inside `[-1, 1]`).
pub fn tau_piece(models: &[TaylorModel], piece: Interval) -> Option<Vec<TaylorModel>> {
    let tau = models.first()?.nvars().checked_sub(1)?;
    models.iter().map(|m| m.substitute(tau, piece).ok()).collect()
}

/// Whether the modelled set lies outside `set` for every admissible reading of its
/// coefficients (some constraint fails at every point): the exact set is surely missed.
pub fn surely_outside(set: &SetPlan, x: &[TaylorModel]) -> bool {
    !may_meet(set, x)
}

/// The times (relative to the control step) of the segment's `tau` piece: the segment
/// starts at some `T` in `[t.lo, t.hi - step]` and `tau` maps to `T + step (tau + 1) / 2`.
pub fn piece_time(seg: &Segment, piece: Interval) -> Interval {
    let d = Interval::point(seg.step);
    let offset = (piece + Interval::ONE) * d * Interval::point(0.5);
    (segment_start(seg) + offset).intersect(seg.t).unwrap_or(seg.t)
}

/// The interval holding the segment's exact start (relative to the control step).
fn segment_start(seg: &Segment) -> Interval {
    let d = Interval::point(seg.step);
    Interval::from_bounds(seg.t.lo(), (Interval::point(seg.t.hi()) - d).hi().max(seg.t.lo()))
}

/// The values of the segment's time variable `tau` at which its time (the control step
/// starts at a time in `t0`) may lie in `[lo, hi]` (seconds after the start): every
/// `tau = 2 (t - T) / step - 1` for `t` in `[lo, hi]` and the exact start `T`, outward
/// rounded and cut to `[-1, 1]`; `None` when no time of the segment may lie in it.
pub fn window_tau(seg: &Segment, t0: Interval, lo: f64, hi: f64) -> Option<Interval> {
    let covered = t0 + seg.t;
    if covered.hi() < lo || covered.lo() > hi {
        return None;
    }
    let base = t0 + segment_start(seg);
    let scaled = ((Interval::from_bounds(lo, hi) - base) * 2.0).checked_div(Interval::point(seg.step));
    // A step the division cannot use (not positive): the whole segment.
    let Ok(scaled) = scaled else { return Some(Interval::UNIT) };
    (scaled - Interval::ONE).intersect(Interval::UNIT)
}

/// The segment's models over the times at which `set` counts (its `during` window, outer
/// reading; the whole segment without one), with the `tau` piece they cover; `None` when
/// no time of the segment is in the window. `t0`: the control step's start.
pub fn active_part<'s>(set: &SetPlan, seg: &'s Segment, t0: Interval) -> Option<(Cow<'s, [TaylorModel]>, Interval)> {
    let Some(w) = set.during else { return Some((Cow::Borrowed(&seg.models), Interval::UNIT)) };
    let o = w.outer();
    let tau = window_tau(seg, t0, o.lo, o.hi)?;
    if tau == Interval::UNIT {
        return Some((Cow::Borrowed(&seg.models), tau));
    }
    // A restriction that cannot be computed: the whole segment (a superset of its times).
    Some(match tau_piece(&seg.models, tau) {
        Some(part) => (Cow::Owned(part), tau),
        None => (Cow::Borrowed(&seg.models), Interval::UNIT),
    })
}
