//! Time in a figure: the scenario's phases between timed updates (`at t = ... s`), and the
//! axes that read time (the time axis, or a clock state), so that a set valid only in a
//! phase or a `during` window is drawn over its times only.

use super::{Axis, HalfPlane};
use crate::check::model::Expr;
use crate::plan::ReachPlan;

/// A span of control steps between updates that change a piecewise-known state.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Phase {
    /// Its first control step (its updates applied).
    pub from: usize,
    /// The first step of the next phase (`None`: to the horizon).
    pub until: Option<usize>,
    /// The known value of every state in the phase (`None` for the others).
    pub known: Vec<Option<f64>>,
}

fn point(e: &Expr) -> Option<f64> {
    e.as_const().filter(|b| b.lo == b.hi).map(|b| b.lo)
}

/// The value of a state with a point initial value (a range of one double).
fn initial_point(plan: &ReachPlan, i: usize) -> Option<f64> {
    plan.setup.initial.get(i).map(|r| r.outer()).filter(|b| b.lo == b.hi).map(|b| b.lo)
}

/// The phases of the scenario's piecewise-constant states: a state with `der = 0`, a point
/// initial value and only constant updates has a known value between updates. One phase
/// when nothing changes.
pub(super) fn phases(plan: &ReachPlan) -> Vec<Phase> {
    let n = plan.system.states.len();
    let mut known: Vec<Option<f64>> = (0..n)
        .map(|i| {
            let still = plan.system.flow.get(i).and_then(point) == Some(0.0);
            let constant_updates =
                plan.setup.updates.iter().flat_map(|u| &u.assign).all(|a| a.state != i || point(&a.value).is_some());
            if still && constant_updates { initial_point(plan, i) } else { None }
        })
        .collect();
    let mut out = vec![Phase { from: 0, until: None, known: known.clone() }];
    let mut updates: Vec<&crate::plan::UpdatePlan> = plan.setup.updates.iter().collect();
    updates.sort_by_key(|u| u.step);
    for u in updates {
        let mut changed = false;
        for a in &u.assign {
            if let (Some(slot @ Some(_)), Some(v)) = (known.get_mut(a.state), point(&a.value)) {
                changed |= *slot != Some(v);
                *slot = Some(v);
            }
        }
        if !changed {
            continue;
        }
        match out.last_mut() {
            Some(last) if last.from == u.step => last.known = known.clone(),
            Some(last) => {
                last.until = Some(u.step);
                out.push(Phase { from: u.step, until: None, known: known.clone() });
            }
            None => {}
        }
    }
    out
}

/// The phase in force just before the updates of step `k` (where a `reach ... at` target
/// is checked): the last one starting before `k`, the first for step 0.
pub(super) fn before_step(phases: &[Phase], k: usize) -> Option<&Phase> {
    phases.iter().rev().find(|p| p.from < k).or(phases.first())
}

/// What an axis reads at time `t` seconds after the start, when it reads time: `t` on the
/// time axis, `c0 + t` on a clock state (`der = 1`, a point initial value, never updated).
/// `None` for any other axis.
pub(super) fn clock_offset(plan: &ReachPlan, a: Axis) -> Option<f64> {
    match a {
        Axis::Time => Some(0.0),
        Axis::State(i) => {
            let clock = plan.system.flow.get(i).and_then(point) == Some(1.0);
            let updated = plan.setup.updates.iter().flat_map(|u| &u.assign).any(|a| a.state == i);
            if clock && !updated { initial_point(plan, i).filter(|v| v.is_finite()) } else { None }
        }
    }
}

/// The axes of a figure as they read time.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clocks {
    /// The offset of the horizontal, then the vertical axis, when it reads time.
    pub offsets: [Option<f64>; 2],
}

impl Clocks {
    pub fn new(plan: &ReachPlan, axes: (Axis, Axis)) -> Clocks {
        Clocks { offsets: [clock_offset(plan, axes.0), clock_offset(plan, axes.1)] }
    }

    /// Whether some axis reads time.
    pub fn any(&self) -> bool {
        self.offsets.iter().any(Option::is_some)
    }

    /// The times between `lo` and `hi` seconds after the start on the axes that read time,
    /// as half-planes (an infinite end adds none; no such axis: none).
    pub fn within(&self, lo: f64, hi: f64) -> Vec<HalfPlane> {
        let mut v = Vec::new();
        for (off, (a, b)) in self.offsets.iter().zip([(1.0, 0.0), (0.0, 1.0)]) {
            let Some(off) = off else { continue };
            if hi.is_finite() {
                v.push(HalfPlane { a, b, c: hi + off });
            }
            if lo.is_finite() {
                v.push(HalfPlane { a: -a, b: -b, c: -(lo + off) });
            }
        }
        v
    }
}
