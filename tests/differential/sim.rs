//! An independent simulator of a reachability plan, written from `docs/simulation.md`
//! and `docs/plan.md` only (it shares no code with `hnnc::sim`): its own expression
//! evaluator, its own network forward pass ([`super::net`]), classical RK4 with many
//! sub-steps per period.
//!
//! One control step `k` (time `t_k = k h`, `h` the midpoint of the period's interval):
//! the state before the updates is recorded (reach obligations are checked there); at
//! the last step the trajectory ends; the updates of step `k` are applied in source order
//! (one update's assignments simultaneously); a trajectory in a goal (inner reading) is
//! done; the behavior layer runs when its trigger fires (rules: the first that holds,
//! else the previous mode; argmax: the first of the largest; a network list: the network
//! at the index rounded to the nearest whole number, halves up, clamped); the mode's
//! inputs are evaluated on the state, saturated `min(max(u, lo), hi)` and held, its
//! resets applied (every right side reads the state before them); the plant flows for
//! one period.
//!
//! Constants are taken at the midpoint of their interval (`lo + (hi - lo) / 2`), as the
//! docs say. Decisions within a small relative distance of a tie (a condition, an argmax,
//! a network index, a goal's boundary) are recorded: after one, a trajectory may follow
//! another branch than a simulator that rounds differently, so comparisons with
//! `hnnc::sim` stop there (the flowpipe check does not: the engine covers every branch).
// A plain reference simulator: f64 `sin`, `cos`, ... are what it is meant to compute.
#![allow(clippy::disallowed_methods)]

use super::net::Net;
use hnnc::check::model::{
    BehaviorSource, BinOp, Cmp, Cond, Control, Expr, Func, LinearConstraint, Range, Selection, Trigger,
};
use hnnc::plan::{ReachPlan, SetPlan};
use std::cell::Cell;

/// RK4 sub-steps per control period.
pub const SUBSTEPS: usize = 200;

/// Relative distance to a tie under which a decision counts as fragile.
pub const TIE: f64 = 1e-9;

/// The midpoint of a constant's interval.
pub fn mid(lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) / 2.0
}

/// Where sampled initial values and parameters are drawn: the inner reading of a range
/// (doubles provably inside the exact range), or the outer one when no double is inside.
pub fn sample_range(r: &Range) -> (f64, f64) {
    match r.inner() {
        Some(b) => (b.lo, b.hi),
        None => {
            let b = r.outer();
            (b.lo, b.hi)
        }
    }
}

/// A state recorded along a trajectory; `step` is the control step whose flowpipe
/// entries must hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub step: usize,
    pub t: f64,
    pub x: Vec<f64>,
    pub kind: PointKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointKind {
    /// The initial state, before the updates of step 0.
    Initial,
    /// The state after a step's updates (before the planner's resets).
    Updated,
    /// The state during the flow (the first is the state after the resets).
    Flow,
}

/// One control step of a trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepRec {
    /// At `t_k`, before the updates.
    pub before: Vec<f64>,
    /// After the updates (equal to `before` without any).
    pub after: Vec<f64>,
    pub updated: bool,
    /// After the planner's resets: where the flow starts.
    pub start: Vec<f64>,
    pub mode: Option<usize>,
    pub inputs: Vec<f64>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Traj {
    pub initial: Vec<f64>,
    pub params: Vec<f64>,
    pub points: Vec<Point>,
    /// `steps[k]` for every step reached; the last one has only `before` (the horizon)
    /// unless the trajectory ended in a goal there.
    pub steps: Vec<StepRec>,
    /// The step at which the trajectory was inside a goal (or within the tie distance of
    /// one) and was not followed further.
    pub goal: Option<usize>,
    /// The first step with a fragile decision.
    pub fragile: Option<usize>,
}

impl Traj {
    /// Largest magnitude of any state along the trajectory (the scale of tolerances).
    pub fn scale(&self) -> f64 {
        self.points.iter().flat_map(|p| p.x.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }
}

/// A flow expression in postfix form over a small stack (the flow is evaluated millions
/// of times per block); `None` for what postfix does not cover (networks, conditionals:
/// never in a plant, evaluated by the tree walker then).
#[derive(Debug, Clone)]
enum Op {
    Const(f64),
    State(usize),
    Input(usize),
    Param(usize),
    Neg,
    Bin(BinOp),
    Pow(i32),
    Func(Func, usize),
}

fn postfix(e: &Expr, out: &mut Vec<Op>) -> Option<()> {
    match e {
        Expr::Const { lo, hi } => out.push(Op::Const(mid(*lo, *hi))),
        Expr::State { index } => out.push(Op::State(*index)),
        Expr::Input { index } => out.push(Op::Input(*index)),
        Expr::Param { index } => out.push(Op::Param(*index)),
        // The generator writes no time-varying uncertainty.
        Expr::Disturbance { .. } | Expr::Noise { .. } => return None,
        Expr::Neg { arg } => {
            postfix(arg, out)?;
            out.push(Op::Neg);
        }
        Expr::Bin { kind, lhs, rhs } => {
            postfix(lhs, out)?;
            postfix(rhs, out)?;
            out.push(Op::Bin(*kind));
        }
        Expr::Pow { base, exp } => {
            postfix(base, out)?;
            out.push(Op::Pow(*exp));
        }
        Expr::Call { func, args } => {
            for a in args {
                postfix(a, out)?;
            }
            out.push(Op::Func(*func, args.len()));
        }
        Expr::Net { .. } | Expr::If { .. } => return None,
    }
    Some(())
}

/// Stack depth of [`run_postfix`]; deeper flows take the tree walker.
const STACK_DEPTH: usize = 16;

fn depth(ops: &[Op]) -> usize {
    let (mut d, mut max) = (0usize, 0usize);
    for op in ops {
        match op {
            Op::Const(_) | Op::State(_) | Op::Input(_) | Op::Param(_) => d += 1,
            Op::Neg | Op::Pow(_) => {}
            Op::Bin(_) => d = d.saturating_sub(1),
            Op::Func(_, n) => d = d.saturating_sub(n.saturating_sub(1)),
        }
        max = max.max(d);
    }
    max
}

fn run_postfix(ops: &[Op], x: &[f64], u: &[f64], p: &[f64]) -> f64 {
    let mut st = [0.0f64; STACK_DEPTH];
    let mut n = 0usize;
    for op in ops {
        match op {
            Op::Const(c) => {
                st[n] = *c;
                n += 1;
            }
            Op::State(i) => {
                st[n] = x[*i];
                n += 1;
            }
            Op::Input(i) => {
                st[n] = u[*i];
                n += 1;
            }
            Op::Param(i) => {
                st[n] = p[*i];
                n += 1;
            }
            Op::Neg => st[n - 1] = -st[n - 1],
            Op::Bin(k) => {
                let (a, b) = (st[n - 2], st[n - 1]);
                n -= 1;
                st[n - 1] = match k {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                };
            }
            Op::Pow(e) => {
                let b = st[n - 1];
                let m = (0..e.unsigned_abs()).fold(1.0, |acc, _| acc * b);
                st[n - 1] = if *e < 0 { 1.0 / m } else { m };
            }
            Op::Func(f, k) => {
                let args = &st[n - k..n];
                let v = match f {
                    Func::Abs => args[0].abs(),
                    Func::Min => args.iter().copied().fold(f64::INFINITY, f64::min),
                    Func::Max => args.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    Func::Clamp => args[0].max(args[1]).min(args[2]),
                    Func::Sin => args[0].sin(),
                    Func::Cos => args[0].cos(),
                    Func::Exp => args[0].exp(),
                    Func::Tanh => args[0].tanh(),
                    Func::Sqrt => args[0].sqrt(),
                };
                n -= k;
                st[n] = v;
                n += 1;
            }
        }
    }
    if n == 0 { f64::NAN } else { st[n - 1] }
}

/// A compiled view of one plan.
pub struct Sim<'a> {
    pub plan: &'a ReachPlan,
    pub nets: Vec<Net>,
    pub h: f64,
    pub substeps: usize,
    /// Per step, the plan's updates in source order.
    updates: Vec<Vec<usize>>,
    bounds: Vec<Option<(f64, f64)>>,
    discrete: Vec<bool>,
    /// The flow in postfix form, when every equation has one.
    flow_ops: Option<Vec<Vec<Op>>>,
}

/// Everything an expression may read.
struct Eval<'a> {
    x: &'a [f64],
    u: &'a [f64],
    p: &'a [f64],
    nets: &'a [Net],
    discrete: &'a [bool],
    /// Smallest relative distance to a tie seen in a decision.
    tie: Cell<f64>,
}

impl Eval<'_> {
    fn expr(&self, e: &Expr) -> f64 {
        match e {
            Expr::Const { lo, hi } => mid(*lo, *hi),
            Expr::State { index } => self.x[*index],
            Expr::Input { index } => self.u[*index],
            Expr::Param { index } => self.p[*index],
            Expr::Disturbance { .. } | Expr::Noise { .. } => f64::NAN,
            Expr::Neg { arg } => -self.expr(arg),
            Expr::Bin { kind, lhs, rhs } => {
                let (a, b) = (self.expr(lhs), self.expr(rhs));
                match kind {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Pow { base, exp } => {
                let b = self.expr(base);
                let m = (0..exp.unsigned_abs()).fold(1.0, |acc, _| acc * b);
                if *exp < 0 { 1.0 / m } else { m }
            }
            Expr::Call { func, args } => {
                let v: Vec<f64> = args.iter().map(|a| self.expr(a)).collect();
                match func {
                    Func::Abs => v[0].abs(),
                    Func::Min => v.iter().copied().fold(f64::INFINITY, f64::min),
                    Func::Max => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    Func::Clamp => v[0].max(v[1]).min(v[2]),
                    Func::Sin => v[0].sin(),
                    Func::Cos => v[0].cos(),
                    Func::Exp => v[0].exp(),
                    Func::Tanh => v[0].tanh(),
                    Func::Sqrt => v[0].sqrt(),
                }
            }
            Expr::Net { net, args, output } => {
                let v: Vec<f64> = args.iter().map(|a| self.expr(a)).collect();
                self.nets[*net].eval(&v)[*output]
            }
            Expr::If { arms, otherwise } => {
                for a in arms {
                    if self.cond(&a.cond) {
                        return self.expr(&a.value);
                    }
                }
                self.expr(otherwise)
            }
        }
    }

    /// Whether `e` reads only discrete states and constants: computed exactly alike by
    /// any simulator, so its ties are not fragile.
    fn exact(&self, e: &Expr) -> bool {
        match e {
            Expr::Const { lo, hi } => lo == hi,
            Expr::State { index } => self.discrete[*index],
            Expr::Neg { arg } => self.exact(arg),
            Expr::Bin { lhs, rhs, kind: BinOp::Add | BinOp::Sub | BinOp::Mul } => self.exact(lhs) && self.exact(rhs),
            _ => false,
        }
    }

    fn note_tie(&self, a: f64, b: f64) {
        let d = (a - b).abs() / (1.0 + a.abs() + b.abs());
        if d < self.tie.get() {
            self.tie.set(d);
        }
    }

    fn cond(&self, c: &Cond) -> bool {
        match c {
            Cond::Cmp { lhs, cmp, rhs } => {
                let (a, b) = (self.expr(lhs), self.expr(rhs));
                if !(self.exact(lhs) && self.exact(rhs)) {
                    self.note_tie(a, b);
                }
                match cmp {
                    Cmp::Le => a <= b,
                    Cmp::Lt => a < b,
                    Cmp::Ge => a >= b,
                    Cmp::Gt => a > b,
                    Cmp::Eq => a == b,
                }
            }
            // Every operand is evaluated (no short cut), so every near tie is noticed.
            Cond::And { args } => {
                let v: Vec<bool> = args.iter().map(|a| self.cond(a)).collect();
                v.iter().all(|b| *b)
            }
            Cond::Or { args } => {
                let v: Vec<bool> = args.iter().map(|a| self.cond(a)).collect();
                v.iter().any(|b| *b)
            }
            Cond::Not { arg } => !self.cond(arg),
        }
    }
}

/// `sum coeffs * x - bound` of a constraint under a reading: the outer one (some
/// coefficients in their intervals satisfy it: the smallest sum, the largest bound) or
/// the inner one (every coefficient does: the largest sum, the smallest bound). The
/// constraint holds when the value is `<= 0` (`< 0` strict).
pub fn excess(c: &LinearConstraint, x: &[f64], outer: bool) -> f64 {
    let mut s = 0.0;
    for (b, v) in c.coeffs.iter().zip(x) {
        let (p, q) = (b.lo * v, b.hi * v);
        s += if outer { p.min(q) } else { p.max(q) };
    }
    s - if outer { c.bound.hi } else { c.bound.lo }
}

/// The tolerance of a constraint at `x`: `rel` of its terms' scale, plus 1e-12.
pub fn slack(c: &LinearConstraint, x: &[f64], rel: f64) -> f64 {
    let terms: f64 = c.coeffs.iter().zip(x).map(|(b, v)| b.lo.abs().max(b.hi.abs()) * v.abs()).sum();
    rel * (terms + c.bound.lo.abs().max(c.bound.hi.abs())) + 1e-12
}

/// Which side of a set a point is on, allowing a tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Inside by more than the tolerance (under the given reading).
    In,
    /// Outside by more than the tolerance.
    Out,
    Near,
}

pub fn side(set: &SetPlan, x: &[f64], outer: bool, rel: f64) -> Side {
    let mut all_in = true;
    for c in &set.constraints {
        let e = excess(c, x, outer);
        let s = slack(c, x, rel);
        if !(e.is_finite() && s.is_finite()) {
            // A diverged state is on no side.
            all_in = false;
            continue;
        }
        if e > s {
            return Side::Out;
        }
        if e >= -s {
            all_in = false;
        }
    }
    if all_in { Side::In } else { Side::Near }
}

impl<'a> Sim<'a> {
    /// Reads the plan's networks from their paths.
    pub fn new(plan: &'a ReachPlan) -> Result<Sim<'a>, String> {
        let nets = plan
            .networks
            .iter()
            .map(|n| {
                let text = std::fs::read_to_string(&n.path).map_err(|e| format!("{}: {e}", n.path))?;
                Net::from_json(&text).map_err(|e| format!("{}: {e}", n.path))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let steps = plan.setup.horizon_steps.max(plan.setup.reach.iter().map(|r| r.step).max().unwrap_or(0));
        let mut updates = vec![Vec::new(); steps + 1];
        let mut order: Vec<usize> = (0..plan.setup.updates.len()).collect();
        // Source order: by file position, whatever order the plan lists them in.
        order.sort_by_key(|&i| (plan.setup.updates[i].source.file.clone(), plan.setup.updates[i].source.start));
        for i in order {
            if let Some(slot) = updates.get_mut(plan.setup.updates[i].step) {
                slot.push(i);
            }
        }
        let bounds = plan
            .system
            .inputs
            .iter()
            .map(|i| i.bounds.map(|b| (mid(b.lo.lo, b.lo.hi), mid(b.hi.lo, b.hi.hi))))
            .collect();
        let discrete =
            plan.system.flow.iter().map(|f| matches!(f, Expr::Const { lo, hi } if *lo == 0.0 && *hi == 0.0)).collect();
        let flow_ops = plan
            .system
            .flow
            .iter()
            .map(|f| {
                let mut ops = Vec::new();
                postfix(f, &mut ops).filter(|_| depth(&ops) < STACK_DEPTH).map(|_| ops)
            })
            .collect();
        Ok(Sim {
            flow_ops,
            plan,
            nets,
            h: mid(plan.controller.period.lo, plan.controller.period.hi),
            substeps: SUBSTEPS,
            updates,
            bounds,
            discrete,
        })
    }

    fn eval<'b>(&'b self, x: &'b [f64], u: &'b [f64], p: &'b [f64]) -> Eval<'b> {
        Eval { x, u, p, nets: &self.nets, discrete: &self.discrete, tie: Cell::new(f64::INFINITY) }
    }

    /// The box sampled: the initial ranges, then the parameters' (see [`sample_range`]).
    pub fn sample_box(&self) -> Vec<(f64, f64)> {
        let mut b: Vec<(f64, f64)> = self.plan.setup.initial.iter().map(sample_range).collect();
        b.extend(self.plan.system.params.iter().map(|p| sample_range(&p.range)));
        b
    }

    /// `n` starts (states then parameters): the corners of the box first (up to 64),
    /// then its centre, then uniform points.
    pub fn starts(&self, n: usize, rng: &mut super::rng::Rng) -> Vec<Vec<f64>> {
        let b = self.sample_box();
        let axes: Vec<usize> = (0..b.len()).filter(|&i| b[i].0 < b[i].1).collect();
        if axes.is_empty() {
            // A point: one trajectory.
            return vec![b.iter().map(|r| r.0).collect()];
        }
        let mut out = Vec::new();
        if axes.len() <= 6 {
            for mask in 0..(1usize << axes.len()) {
                let mut p: Vec<f64> = b.iter().map(|r| r.0).collect();
                for (bit, &i) in axes.iter().enumerate() {
                    if mask >> bit & 1 == 1 {
                        p[i] = b[i].1;
                    }
                }
                out.push(p);
            }
        }
        out.push(b.iter().map(|r| mid(r.0, r.1)).collect());
        while out.len() < n {
            out.push(b.iter().map(|r| if r.0 < r.1 { rng.range(r.0, r.1).clamp(r.0, r.1) } else { r.0 }).collect());
        }
        out.truncate(n);
        out
    }

    fn flow(&self, x: &[f64], u: &[f64], p: &[f64], out: &mut [f64]) {
        if let Some(ops) = &self.flow_ops {
            for (o, f) in out.iter_mut().zip(ops) {
                *o = run_postfix(f, x, u, p);
            }
            return;
        }
        let ev = self.eval(x, u, p);
        for (o, f) in out.iter_mut().zip(&self.plan.system.flow) {
            *o = ev.expr(f);
        }
    }

    /// One RK4 step of `dt`; `w` is scratch space of `5 * x.len()`.
    fn rk4(&self, x: &mut [f64], u: &[f64], p: &[f64], dt: f64, w: &mut [f64]) {
        let n = x.len();
        let (k1, rest) = w.split_at_mut(n);
        let (k2, rest) = rest.split_at_mut(n);
        let (k3, rest) = rest.split_at_mut(n);
        let (k4, y) = rest.split_at_mut(n);
        self.flow(x, u, p, k1);
        for i in 0..n {
            y[i] = x[i] + 0.5 * dt * k1[i];
        }
        self.flow(y, u, p, k2);
        for i in 0..n {
            y[i] = x[i] + 0.5 * dt * k2[i];
        }
        self.flow(y, u, p, k3);
        for i in 0..n {
            y[i] = x[i] + dt * k3[i];
        }
        self.flow(y, u, p, k4);
        for i in 0..n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    fn triggers(&self, k: usize, updated: bool) -> bool {
        match self.plan.controller.trigger {
            Some(Trigger::Once) => k == 0,
            Some(Trigger::Every { steps }) => k.is_multiple_of(steps.max(1)),
            Some(Trigger::OnUpdate) => k == 0 || updated,
            None => true,
        }
    }

    /// The position a network list picks for an index value: the nearest whole number,
    /// halves up, clamped to the list (decided exactly: `v - floor(v)` is exact).
    pub fn pick(v: f64, n: usize) -> usize {
        if v.is_nan() {
            return 0;
        }
        let f = v.floor();
        let k = if v - f >= 0.5 { f + 1.0 } else { f };
        if k <= 0.0 { 0 } else { (k as usize).min(n.saturating_sub(1)) }
    }

    /// The first of the largest values.
    fn argmax(v: &[f64], ev: &Eval<'_>) -> usize {
        let mut best = 0;
        for (i, x) in v.iter().enumerate() {
            if *x > v[best] {
                best = i;
            }
        }
        for (i, x) in v.iter().enumerate() {
            if i != best {
                ev.note_tie(*x, v[best]);
            }
        }
        best
    }

    /// The mode the behavior layer selects at `x` (`None`: keep the previous one).
    fn select(&self, x: &[f64], p: &[f64], tie: &mut f64) -> Option<usize> {
        let Control::Hierarchical { behavior, selection, modes } = &self.plan.controller.control else {
            return None;
        };
        let ev = self.eval(x, &[], p);
        let picked = match selection {
            Selection::Rules { rules } => {
                rules.iter().find(|r| r.condition.as_ref().is_none_or(|c| ev.cond(c))).map(|r| r.mode)
            }
            Selection::Argmax => {
                let (net, args) = match behavior {
                    BehaviorSource::Network { net, args } => (*net, args),
                    BehaviorSource::Switch { nets, index, args } => {
                        let v = ev.expr(index);
                        if !ev.exact(index) {
                            let f = v.floor() + 0.5;
                            ev.note_tie(v, f);
                        }
                        (nets[Self::pick(v, nets.len())], args)
                    }
                    BehaviorSource::Rule { .. } => return None,
                };
                let a: Vec<f64> = args.iter().map(|e| ev.expr(e)).collect();
                let out = self.nets[net].eval(&a);
                Some(Self::argmax(&out[..modes.len().min(out.len())], &ev))
            }
        };
        *tie = tie.min(ev.tie.get());
        picked
    }

    /// Simulates from `start` (states then parameters) to the horizon, or to time `stop`
    /// (the last point is then the state at `stop`).
    pub fn run(&self, start: &[f64], stop: Option<f64>) -> Traj {
        let ns = self.plan.system.states.len();
        let (x0, p) = start.split_at(ns.min(start.len()));
        let p = p.to_vec();
        let mut x = x0.to_vec();
        let mut tr = Traj { initial: x.clone(), params: p.clone(), ..Traj::default() };
        let h = self.h;
        let kmax = self.updates.len() - 1;
        let hier = matches!(self.plan.controller.control, Control::Hierarchical { .. });
        let mut mode: Option<usize> = hier.then_some(0);
        let mut work = vec![0.0; 5 * ns];
        tr.points.push(Point { step: 0, t: 0.0, x: x.clone(), kind: PointKind::Initial });
        for k in 0..=kmax {
            let tk = k as f64 * h;
            let mut rec = StepRec { before: x.clone(), ..StepRec::default() };
            if k == kmax || stop.is_some_and(|s| s <= tk) {
                tr.steps.push(rec);
                break;
            }
            let mut tie = f64::INFINITY;
            for &i in &self.updates[k] {
                let u = &self.plan.setup.updates[i];
                let ev = self.eval(&x, &[], &p);
                let vals: Vec<(usize, f64)> = u.assign.iter().map(|a| (a.state, ev.expr(&a.value))).collect();
                for (s, v) in vals {
                    x[s] = v;
                }
                rec.updated = true;
            }
            rec.after = x.clone();
            if rec.updated || k == 0 {
                tr.points.push(Point { step: k, t: tk, x: x.clone(), kind: PointKind::Updated });
            }
            // Goals at control steps, after the updates (inner reading); a point near a
            // goal's boundary is taken as inside (its trajectory is not followed further).
            if self.plan.setup.goals.iter().any(|g| side(g, &x, false, TIE) != Side::Out) {
                if !self.plan.setup.goals.iter().any(|g| side(g, &x, false, TIE) == Side::In) {
                    tr.fragile.get_or_insert(k);
                }
                tr.goal = Some(k);
                rec.start = x.clone();
                tr.steps.push(rec);
                break;
            }
            if hier
                && self.triggers(k, rec.updated)
                && let Some(m) = self.select(&x, &p, &mut tie)
            {
                mode = Some(m);
            }
            let (assign, reset) = match (&self.plan.controller.control, mode) {
                (Control::Single { assign, reset }, _) => (assign, reset),
                (Control::Hierarchical { modes, .. }, Some(m)) => (&modes[m].assign, &modes[m].reset),
                (Control::Hierarchical { modes, .. }, None) => (&modes[0].assign, &modes[0].reset),
            };
            let mut u = vec![0.0; self.plan.system.inputs.len()];
            let ev = self.eval(&x, &[], &p);
            for a in assign {
                let mut v = ev.expr(&a.value);
                if let Some((lo, hi)) = self.bounds[a.input] {
                    v = v.max(lo).min(hi);
                }
                u[a.input] = v;
            }
            let resets: Vec<(usize, f64)> = reset.iter().map(|r| (r.state, ev.expr(&r.value))).collect();
            tie = tie.min(ev.tie.get());
            for (s, v) in resets {
                x[s] = v;
            }
            if tie < TIE {
                tr.fragile.get_or_insert(k);
            }
            rec.mode = mode;
            rec.inputs = u.clone();
            rec.start = x.clone();
            tr.steps.push(rec);
            tr.points.push(Point { step: k, t: tk, x: x.clone(), kind: PointKind::Flow });
            let end = match stop {
                Some(s) if s < tk + h => s - tk,
                _ => h,
            };
            let m = self.substeps.max(1);
            let dt = end / m as f64;
            for j in 1..=m {
                self.rk4(&mut x, &u, &p, dt, &mut work);
                let t = if j == m { tk + end } else { tk + j as f64 * dt };
                tr.points.push(Point { step: k, t, x: x.clone(), kind: PointKind::Flow });
            }
            if end < h {
                break;
            }
        }
        tr
    }

    /// Evaluates a plan expression at a point (for comparisons with the source).
    pub fn value(&self, e: &Expr, x: &[f64], u: &[f64], p: &[f64]) -> (f64, f64) {
        let ev = self.eval(x, u, p);
        let v = ev.expr(e);
        (v, ev.tie.get())
    }

    /// Evaluates a plan condition at a point.
    pub fn truth(&self, c: &Cond, x: &[f64], p: &[f64]) -> (bool, f64) {
        let ev = self.eval(x, &[], p);
        let v = ev.cond(c);
        (v, ev.tie.get())
    }
}
