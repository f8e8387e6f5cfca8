//! Reach_Comp: one cell of the current set, carried as Taylor models in its normalised
//! variables `z in [-1, 1]^d`, advanced control step by control step. Each step applies
//! the updates due, runs the behavior layer when it triggers (forking one track per
//! possible mode), over-approximates the control law, integrates the plant over the period
//! and checks every sub-step's enclosure against the sets.

use super::lower::{Eval, saturate};
use super::sets::{box_may_meet, may_meet, surely_inside, time_piece};
use super::{Ctx, Why};
use crate::check::model::{Assignment, BehaviorSource, Control, Reset, Selection, Trigger, switch_pick};
use crate::numeric::taylor::shrink_wrap;
use crate::numeric::{Input, Interval, TaylorModel, flowpipe_until};

/// Time pieces a segment is cut into when its whole enclosure may meet a set.
const REFINE_PIECES: [usize; 2] = [4, 16];

/// A box of the current set at the start of control step `step`, before that step's
/// updates, in the branch `branch` (the modes chosen so far, repeats collapsed).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub step: usize,
    pub branch: Vec<usize>,
    pub bounds: Vec<Interval>,
    /// A box of initial states whose trajectories cover this cell (for falsification).
    pub origin: Vec<Interval>,
    /// Grid level per state: the cell is about `2^-level` of its group's extent.
    pub levels: Vec<u32>,
    /// Bisections since the cell's group was gridded.
    pub depth: u32,
    /// Control steps to advance before the set is re-gridded.
    pub steps: usize,
}

/// What became of one track (a cell in one branch).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub branch: Vec<usize>,
    /// Per control step: the interval hull of every state over the whole step.
    pub boxes: Vec<(usize, Vec<Interval>)>,
    pub end: End,
    /// Per window of the scenario: ranges of its state where the avoided set may be met.
    pub bad: Vec<Vec<Interval>>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum End {
    /// To be continued from this box at the start of `step`.
    At { step: usize, bounds: Vec<Interval> },
    /// Every trajectory is in a goal: nothing further to follow.
    Goal,
    /// The horizon is reached.
    Horizon,
}

/// Why a cell could not be advanced, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub step: usize,
    /// Absolute time interval of the failure.
    pub time: Interval,
    pub branch: Vec<usize>,
    pub why: Why,
    /// The state whose cell variable contributes most to the over-approximation.
    pub dim: usize,
}

pub type Outcome = Result<Vec<Track>, Failure>;

struct Live {
    x: Vec<TaylorModel>,
    branch: Vec<usize>,
    track: Track,
}

/// Advances `cell` for up to `cell.steps` control steps (not past the horizon).
pub fn reach(ctx: &Ctx<'_>, cell: &Cell) -> Outcome {
    let plan = ctx.plan;
    let windows = plan.setup.windows.len();
    let fail = |step: usize, time: Interval, branch: &[usize], why: Why, x: &[TaylorModel]| Failure {
        step,
        time,
        branch: branch.to_vec(),
        why,
        dim: split_dim(x, &cell.bounds),
    };
    let x0 = TaylorModel::from_box(&cell.bounds, ctx.order)
        .map_err(|e| fail(cell.step, ctx.step_time(cell.step), &cell.branch, Why::Expression(e.to_string()), &[]))?;
    let track =
        Track { branch: cell.branch.clone(), boxes: Vec::new(), end: End::Horizon, bad: vec![Vec::new(); windows] };
    let mut live = vec![Live { x: x0, branch: cell.branch.clone(), track }];
    let mut done: Vec<Track> = Vec::new();
    let last = (cell.step + cell.steps).min(plan.setup.horizon_steps);
    for k in cell.step..last {
        let mut next: Vec<Live> = Vec::new();
        for l in live {
            if ctx.out_of_time() {
                return Err(fail(k, ctx.step_time(k), &l.branch, Why::TimeLimit, &l.x));
            }
            let outcome = advance(ctx, k, &l).map_err(|(why, x)| fail(k, ctx.step_time(k), &l.branch, why, &x));
            match outcome {
                Ok(step) => {
                    next.extend(step.going);
                    done.extend(step.finished);
                }
                Err(f) => return Err(f),
            }
        }
        live = next;
    }
    for mut l in live {
        check_reach(ctx, last, &l.x).map_err(|why| fail(last, ctx.step_time(last), &l.branch, why, &l.x))?;
        l.track.end = if last == plan.setup.horizon_steps {
            End::Horizon
        } else {
            // The linear dominated bounder: a tighter box to re-grid from.
            End::At { step: last, bounds: l.x.iter().map(|m| m.bound_ldb(3)).collect() }
        };
        done.push(l.track);
    }
    Ok(done)
}

/// The tracks one step leaves going, and those it finished (every state in a goal).
struct Step {
    going: Vec<Live>,
    finished: Vec<Track>,
}

type StepError = (Why, Vec<TaylorModel>);

fn check_reach(ctx: &Ctx<'_>, step: usize, x: &[TaylorModel]) -> Result<(), Why> {
    for ob in ctx.plan.setup.reach.iter().filter(|r| r.step == step) {
        if !surely_inside(&ob.set, x) {
            return Err(Why::ReachNotProven { set: ob.set.name.clone() });
        }
    }
    Ok(())
}

/// One control step `k` of one track: reach obligations due, updates, modes, flowpipes.
fn advance(ctx: &Ctx<'_>, k: usize, l: &Live) -> Result<Step, StepError> {
    let plan = ctx.plan;
    let with = |x: &[TaylorModel]| x.to_vec();
    check_reach(ctx, k, &l.x).map_err(|w| (w, with(&l.x)))?;
    if k == 0 {
        // The initial set itself (later step starts are the previous step's last segment).
        if let Some(target) = ctx.targets.iter().find(|t| may_meet(&t.set, &l.x)) {
            return Err((target.met(ctx.step_time(0)), with(&l.x)));
        }
    }
    let x = apply_updates(ctx, k, &l.x).map_err(|w| (w, with(&l.x)))?;
    if plan.setup.updates.iter().any(|u| u.step == k)
        && let Some(target) = ctx.targets.iter().find(|t| may_meet(&t.set, &x))
    {
        // The updated state, before a goal may end the track (as the simulation checks it).
        return Err((target.met(ctx.step_time(k)), with(&x)));
    }
    // Goals are tested at control steps, after the updates (as in `docs/simulation.md`):
    // a track whose whole set is inside a goal is done.
    if plan.setup.goals.iter().any(|g| surely_inside(g, &x)) {
        let mut track = l.track.clone();
        track.end = End::Goal;
        return Ok(Step { going: Vec::new(), finished: vec![track] });
    }
    let eval = Eval::new(ctx.nets, ctx.method, &x, &ctx.params);
    let modes: Vec<Option<usize>> = match &plan.controller.trigger {
        Some(t) if triggers(t, k, plan) => {
            possible_modes(&eval, &plan.controller.control).map_err(|w| (w, with(&x)))?.into_iter().map(Some).collect()
        }
        _ => vec![l.branch.last().copied()],
    };
    let start = ctx.step_time(k);
    let mut step = Step { going: Vec::new(), finished: Vec::new() };
    for m in modes {
        let (inputs, x0) = control_inputs(ctx, &eval, &x, m).map_err(|w| (w, with(&x)))?;
        let fp = flowpipe_until(&ctx.flow, &x0, &inputs, &ctx.params, ctx.period, &ctx.settings)
            .map_err(|e| (Why::Flow(e.to_string()), with(&x)))?;
        let mut branch = l.branch.clone();
        if let Some(m) = m
            && branch.last() != Some(&m)
        {
            branch.push(m);
        }
        let mut track = l.track.clone();
        track.branch = branch.clone();
        // A reset makes the step's start a jump: the state before it is reachable at the
        // step's time too (for step 0 no earlier box holds it).
        let resets = law(ctx, m).is_ok_and(|(_, r)| !r.is_empty());
        let mut hull: Option<Vec<Interval>> = resets.then(|| x.iter().map(TaylorModel::bound).collect());
        for seg in &fp.segments {
            for target in &ctx.targets {
                if box_may_meet(&target.set, &seg.hull) && refined_may_meet(&target.set, &seg.models) {
                    return Err((target.met(start + seg.t), seg.models.clone()));
                }
            }
            for (w, win) in plan.setup.windows.iter().enumerate() {
                if box_may_meet(&win.avoid, &seg.hull) {
                    let pieces = REFINE_PIECES[REFINE_PIECES.len() - 1];
                    for p in 0..pieces {
                        match time_piece(&seg.models, p, pieces) {
                            Some(part) if !may_meet(&win.avoid, &part) => {}
                            Some(part) => {
                                let r = part[win.state].bound();
                                track.bad[w].push(r.intersect(seg.hull[win.state]).unwrap_or(r));
                            }
                            None => track.bad[w].push(seg.hull[win.state]),
                        }
                    }
                }
            }
            hull = Some(match hull {
                None => seg.hull.clone(),
                Some(h) => h.iter().zip(&seg.hull).map(|(a, b)| a.hull(*b)).collect(),
            });
        }
        if let Some(h) = hull {
            track.boxes.push((k, h));
        }
        // Shrink wrapping: the end's interval remainders become a slightly larger domain of
        // its polynomials, so the next steps carry them with their dependencies.
        let x = shrink_wrap(&fp.end).unwrap_or(fp.end);
        step.going.push(Live { x, branch, track });
    }
    Ok(step)
}

/// Whether the modelled segment may meet `set`, cutting its time into pieces first.
fn refined_may_meet(set: &crate::plan::SetPlan, models: &[TaylorModel]) -> bool {
    if !may_meet(set, models) {
        return false;
    }
    REFINE_PIECES.iter().all(|&n| (0..n).any(|p| time_piece(models, p, n).is_none_or(|part| may_meet(set, &part))))
}

fn triggers(t: &Trigger, k: usize, plan: &crate::plan::ReachPlan) -> bool {
    match t {
        Trigger::Once => k == 0,
        Trigger::Every { steps } => k.is_multiple_of((*steps).max(1)),
        Trigger::OnUpdate => k == 0 || plan.setup.updates.iter().any(|u| u.step == k),
    }
}

/// The updates due at step `k`, all right sides read from the state before the step.
fn apply_updates(ctx: &Ctx<'_>, k: usize, x: &[TaylorModel]) -> Result<Vec<TaylorModel>, Why> {
    let mut out = x.to_vec();
    let eval = Eval::new(ctx.nets, ctx.method, x, &ctx.params);
    for u in ctx.plan.setup.updates.iter().filter(|u| u.step == k) {
        for a in &u.assign {
            let v = eval.eval(&a.value)?;
            if let Some(slot) = out.get_mut(a.state) {
                *slot = v;
            }
        }
    }
    Ok(out)
}

/// The modes the behavior layer may select on the cell (in rule order, no repeats).
fn possible_modes(eval: &Eval<'_>, control: &Control) -> Result<Vec<usize>, Why> {
    let Control::Hierarchical { behavior, selection, modes } = control else {
        return Ok(Vec::new());
    };
    let mut out: Vec<usize> = Vec::new();
    match selection {
        Selection::Rules { rules } => {
            for r in rules {
                let truth = match &r.condition {
                    None => Some(true),
                    Some(c) => eval.truth(c)?,
                };
                if truth != Some(false) && !out.contains(&r.mode) {
                    out.push(r.mode);
                }
                if truth == Some(true) {
                    break;
                }
            }
        }
        Selection::Argmax => {
            let (nets, args) = match behavior {
                BehaviorSource::Network { net, args } => (vec![*net], args),
                BehaviorSource::Switch { nets, index, args } => {
                    // Every network the index may pick (the pick is monotone in the value).
                    let r = eval.eval(index)?.bound();
                    let (lo, hi) = (switch_pick(r.lo(), nets.len()), switch_pick(r.hi(), nets.len()));
                    (nets[lo..=hi.max(lo)].to_vec(), args)
                }
                BehaviorSource::Rule { .. } => {
                    return Err(Why::Unsupported("argmax over a rule-based behavior".into()));
                }
            };
            for net in nets {
                let ranges: Vec<Interval> = (0..modes.len())
                    .map(|i| {
                        let e = crate::check::model::Expr::Net { net, args: args.clone(), output: i };
                        eval.eval(&e).map(|m| m.bound())
                    })
                    .collect::<Result<_, _>>()?;
                let best_lo = ranges.iter().map(|r| r.lo()).fold(f64::NEG_INFINITY, f64::max);
                for i in (0..modes.len()).filter(|&i| ranges[i].hi() >= best_lo) {
                    if !out.contains(&i) {
                        out.push(i);
                    }
                }
            }
            out.sort_unstable();
        }
    }
    if out.is_empty() {
        return Err(Why::Expression("no mode can be selected (the rules have no otherwise)".into()));
    }
    Ok(out)
}

/// The planner's law in mode `m` (or the single planner's): its input assignments and its
/// resets of discrete states.
fn law<'p>(ctx: &Ctx<'p>, m: Option<usize>) -> Result<(&'p [Assignment], &'p [Reset]), Why> {
    match (&ctx.plan.controller.control, m) {
        (Control::Single { assign, reset }, _) => Ok((assign, reset)),
        (Control::Hierarchical { modes, .. }, Some(m)) => {
            let mode = modes.get(m).ok_or_else(|| Why::Expression(format!("mode {m} is out of range")))?;
            Ok((&mode.assign, &mode.reset))
        }
        (Control::Hierarchical { .. }, None) => Err(Why::Expression("no mode selected".into())),
    }
}

/// The planner's inputs on the cell in mode `m` (or the single planner's), saturated, and
/// the state the step starts from: `x` with the planner's resets (read from `x`) applied.
fn control_inputs(
    ctx: &Ctx<'_>,
    eval: &Eval<'_>,
    x: &[TaylorModel],
    m: Option<usize>,
) -> Result<(Vec<Input>, Vec<TaylorModel>), Why> {
    let (assign, reset) = law(ctx, m)?;
    let mut start = x.to_vec();
    for r in reset {
        let v = eval.eval(&r.value)?;
        let slot =
            start.get_mut(r.state).ok_or_else(|| Why::Expression(format!("state {} is out of range", r.state)))?;
        *slot = v;
    }
    let mut inputs = vec![Input::Interval(Interval::ZERO); ctx.plan.system.inputs.len()];
    for a in assign {
        let mut u = eval.eval(&a.value)?;
        if let Some(b) = ctx.plan.system.inputs.get(a.input).and_then(|i| i.bounds) {
            u = saturate(&u, b.lo, b.hi)?;
        }
        if let Some(slot) = inputs.get_mut(a.input) {
            *slot = Input::Model(u);
        }
    }
    Ok((inputs, start))
}

/// The state whose cell variable contributes most to the models (each state's
/// coefficients weighed by that state's range), among the cell's non-degenerate states.
pub fn split_dim(x: &[TaylorModel], cell: &[Interval]) -> usize {
    let d = cell.len();
    let mut score = vec![0.0f64; d];
    for m in x {
        let scale = m.bound().width_up().max(1e-300);
        for (exps, c) in m.poly().terms() {
            for (i, e) in exps.iter().enumerate().take(d) {
                if *e > 0 {
                    score[i] += c.abs() / scale;
                }
            }
        }
    }
    let widest = (0..d).max_by(|&a, &b| cell[a].width_up().total_cmp(&cell[b].width_up())).unwrap_or(0);
    (0..d)
        .filter(|&i| cell[i].width_up() > 0.0 && score[i] > 0.0)
        .max_by(|&a, &b| score[a].total_cmp(&score[b]).then(b.cmp(&a)))
        .unwrap_or(widest)
}
