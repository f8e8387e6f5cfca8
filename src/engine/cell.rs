//! Reach_Comp: one cell of the current set, carried as Taylor models in its normalised
//! variables `z in [-1, 1]^d`, advanced control step by control step. Each step applies
//! the updates due, runs the behavior layer when it triggers (forking one track per
//! possible mode), over-approximates the control law, integrates the plant over the period
//! and checks every sub-step's enclosure against the sets.

use super::lower::{Eval, saturate};
use super::sets::{
    LDB_ITERATIONS, SegmentBox, active_part, constraint_models, contributions, may_meet, piece_time, segments_hull,
    surely_inside, tau_piece, time_piece,
};
use super::{Ctx, Why};
use crate::check::model::{Assignment, BehaviorSource, Control, Reset, Selection, Trigger, switch_pick};
use crate::numeric::taylor::{Absorbed, MAX_VARS, TmError, absorb, rebox_noise};
use crate::numeric::{Chunking, FlowError, Input, Interval, TaylorModel, flowpipe_until, flowpipe_wrapped, stiffness};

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
    /// Where a cell split on its way starts: the models of its tracks at `step`, in the
    /// variables of the cell it was split from (`None`: the box `bounds`).
    pub start: Option<Vec<Start>>,
    /// Whether the run keeps checkpoints ([`Checkpoint`]: copies of its models, which
    /// only a cell past its bisections from the start would split at).
    pub checkpoints: bool,
}

/// One track's models where a split cell starts, and its branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    pub x: Vec<TaylorModel>,
    pub branch: Vec<usize>,
}

/// A cell's tracks as they stood at the start of control step `step`, so that a cell
/// failing later can be split there instead of from its start or from a re-gridded box.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub step: usize,
    pub starts: Vec<Start>,
    /// The models are in the cell's own variables (none was re-boxed into new ones), so
    /// a failure's split variable means the same there.
    pub own_variables: bool,
    /// The tracks so far, finished or going: their boxes and window evidence up to `step`.
    pub tracks: Vec<Track>,
}

impl Cell {
    /// The two halves of the cell along its variable `dim`: its box bisected, or its start
    /// models restricted to each half of `z_dim` ([`TaylorModel::halve`]); `None` when a
    /// model cannot be halved.
    pub fn halves(&self, dim: usize) -> Option<[Cell; 2]> {
        let half = |upper: bool| -> Option<Cell> {
            let mut c = self.clone();
            match &self.start {
                None => {
                    let (b, mid) = (self.bounds[dim], self.bounds[dim].mid());
                    c.bounds[dim] =
                        if upper { Interval::from_bounds(mid, b.hi()) } else { Interval::from_bounds(b.lo(), mid) };
                    if c.step == 0 && c.branch.is_empty() {
                        c.origin = c.bounds.clone();
                    }
                }
                Some(starts) => {
                    let starts: Vec<Start> = starts
                        .iter()
                        .map(|s| {
                            let x = s.x.iter().map(|m| m.halve(dim, upper)).collect::<Result<Vec<_>, _>>().ok()?;
                            Some(Start { x, branch: s.branch.clone() })
                        })
                        .collect::<Option<_>>()?;
                    c.bounds = starts_box(&starts)?;
                    c.start = Some(starts);
                }
            }
            c.levels[dim] += 1;
            c.depth += 1;
            Some(c)
        };
        Some([half(false)?, half(true)?])
    }

    /// The two cells that go on from `at` (a checkpoint of this cell's run) for the rest
    /// of this cell's round, halved along the variable `dim` of a failure in this cell's
    /// variables where the checkpoint's models are in them, else along the variable that
    /// contributes most to those models ([`split_dim`]).
    pub fn resumed_halves(&self, at: &Checkpoint, dim: usize) -> Option<[Cell; 2]> {
        let resumed = self.resumed(at)?;
        let dim = if at.own_variables {
            dim
        } else {
            let x: Vec<TaylorModel> = at.starts.iter().flat_map(|s| s.x.iter().cloned()).collect();
            split_dim(&x, &resumed.bounds)
        };
        resumed.halves(dim)
    }

    fn resumed(&self, at: &Checkpoint) -> Option<Cell> {
        Some(Cell {
            step: at.step,
            bounds: starts_box(&at.starts)?,
            steps: (self.step + self.steps).saturating_sub(at.step).max(1),
            start: Some(at.starts.clone()),
            ..self.clone()
        })
    }
}

/// The box of every start's states (the cell's box in the report).
fn starts_box(starts: &[Start]) -> Option<Vec<Interval>> {
    starts.iter().fold(None, |h, s| Some(joined(h, s.x.iter().map(TaylorModel::bound).collect())))
}

/// The hull of the box `h` (`None`: no box yet) and the box `b`.
fn joined(h: Option<Vec<Interval>>, b: Vec<Interval>) -> Vec<Interval> {
    match h {
        None => b,
        Some(h) => h.iter().zip(&b).map(|(a, c)| a.hull(*c)).collect(),
    }
}

/// What became of one track (a cell in one branch).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub branch: Vec<usize>,
    /// Per control step: the step, the length of the prefix of `branch` in force during
    /// it (the modes selected up to that step), and the interval hull of every state over
    /// the whole step.
    pub boxes: Vec<(usize, usize, Vec<Interval>)>,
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
    /// The cell's tracks at a step between its start and the failure, where it may be
    /// split instead ([`Checkpoint`]; the latest at most halfway).
    pub checkpoint: Option<Box<Checkpoint>>,
}

pub type Outcome = Result<Vec<Track>, Failure>;

struct Live {
    x: Vec<TaylorModel>,
    /// `dy/dz` of the models' variables to the cell's, once re-boxed ([`absorb_end`]).
    frame: Option<Vec<f64>>,
    branch: Vec<usize>,
    track: Track,
}

/// Advances `cell` for up to `cell.steps` control steps (not past the horizon).
pub fn reach(ctx: &Ctx<'_>, cell: &Cell) -> Outcome {
    let plan = ctx.plan;
    let windows = plan.setup.windows.len();
    let fail = |step: usize, time: Interval, branch: &[usize], why: Why, x: &[TaylorModel], frame: Option<&[f64]>| {
        let x = in_cell_variables(x, frame);
        Failure {
            step,
            time,
            branch: branch.to_vec(),
            dim: ctx
                .targets
                .iter()
                .find(|t| t.is_for(&why))
                .and_then(|t| contributions(&t.set, &x, cell.bounds.len()))
                .and_then(|score| largest_open(&score, &cell.bounds))
                .unwrap_or_else(|| split_dim(&x, &cell.bounds)),
            why,
            checkpoint: None,
        }
    };
    let empty = |branch: &[usize]| Track {
        branch: branch.to_vec(),
        boxes: Vec::new(),
        end: End::Horizon,
        bad: vec![Vec::new(); windows],
    };
    let mut live = match &cell.start {
        Some(starts) => starts
            .iter()
            .map(|s| Live { x: s.x.clone(), frame: None, branch: s.branch.clone(), track: empty(&s.branch) })
            .collect(),
        None => {
            let x0 = initial_models(ctx, &cell.bounds).map_err(|e| {
                fail(cell.step, ctx.step_time(cell.step), &cell.branch, Why::Expression(e.to_string()), &[], None)
            })?;
            vec![Live { x: x0, frame: None, branch: cell.branch.clone(), track: empty(&cell.branch) }]
        }
    };
    let mut done: Vec<Track> = Vec::new();
    let last = (cell.step + cell.steps).min(plan.setup.horizon_steps);
    // The last two checkpoints, taken at power-of-two offsets from the cell's start: the
    // latest at most halfway to any later failure is one of them.
    let mut saved: Vec<Checkpoint> = Vec::new();
    let halfway = |saved: &mut Vec<Checkpoint>, mut f: Failure| {
        let half = cell.step + f.step.saturating_sub(cell.step) / 2;
        f.checkpoint = saved.iter().rposition(|c| c.step <= half).map(|i| Box::new(saved.swap_remove(i)));
        f
    };
    for k in cell.step..last {
        if cell.checkpoints && (k - cell.step).is_power_of_two() {
            if saved.len() == 2 {
                saved.remove(0);
            }
            saved.push(Checkpoint {
                step: k,
                starts: live.iter().map(|l| Start { x: l.x.clone(), branch: l.branch.clone() }).collect(),
                own_variables: live.iter().all(|l| l.frame.is_none()),
                tracks: done.iter().cloned().chain(live.iter().map(|l| l.track.clone())).collect(),
            });
        }
        let mut next: Vec<Live> = Vec::new();
        for l in live {
            if ctx.out_of_time() {
                return Err(fail(k, ctx.step_time(k), &l.branch, Why::TimeLimit, &l.x, l.frame.as_deref()));
            }
            let branch = l.branch.clone();
            let frame = l.frame.clone();
            let outcome =
                advance(ctx, k, l).map_err(|(why, x)| fail(k, ctx.step_time(k), &branch, why, &x, frame.as_deref()));
            match outcome {
                Ok(step) => {
                    next.extend(step.going);
                    done.extend(step.finished);
                }
                Err(f) => return Err(halfway(&mut saved, f)),
            }
        }
        live = next;
        // For the display: a long first round otherwise shows step 0 until a cell ends.
        if let Some(p) = ctx.progress {
            p.step.fetch_max(k + 1, std::sync::atomic::Ordering::Relaxed);
        }
    }
    for mut l in live {
        check_reach(ctx, last, &l.x).map_err(|why| {
            halfway(&mut saved, fail(last, ctx.step_time(last), &l.branch, why, &l.x, l.frame.as_deref()))
        })?;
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

/// The cell's box as models in its variables, followed, with symbolic remainders (where
/// they fit beside time), by one noise variable per state that no model uses yet
/// ([`absorb_end`] re-boxes each step's remainders into them).
fn initial_models(ctx: &Ctx<'_>, bounds: &[Interval]) -> Result<Vec<TaylorModel>, TmError> {
    let x0 = TaylorModel::from_box(bounds, ctx.order)?;
    let d = bounds.len();
    if ctx.settings.symbolic_remainders && noise_fits(d) {
        return x0.iter().map(|m| m.extend_vars(2 * d)).collect();
    }
    Ok(x0)
}

/// Whether a cell of `d` states has room for `d` noise variables beside its own and time.
pub(super) fn noise_fits(d: usize) -> bool {
    2 * d < MAX_VARS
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
            return Err(Why::ReachNotProven { set: ob.set.name.clone(), time: None });
        }
    }
    Ok(())
}

/// What is reached at the instant `t_k` before the flow of step `k`: the state before
/// the step's updates, and the state after them (the same set without updates).
pub(super) struct Jump {
    pub before: Vec<TaylorModel>,
    pub after: Vec<TaylorModel>,
    /// The step has updates: the state jumps at `t_k`.
    pub updated: bool,
}

/// The updates due at step `k` applied to `x`, in source order: each update's right sides
/// read the state the previous one left (one update's assignments are simultaneous).
pub(super) fn jump(ctx: &Ctx<'_>, k: usize, x: &[TaylorModel]) -> Result<Jump, Why> {
    let mut after = x.to_vec();
    let mut updated = false;
    for u in ctx.plan.setup.updates.iter().filter(|u| u.step == k) {
        updated = true;
        let eval = Eval::new(ctx.nets, &ctx.methods, &after, &ctx.params, &ctx.noises);
        let values: Vec<(usize, TaylorModel)> =
            u.assign.iter().map(|a| Ok((a.state, eval.eval(&a.value)?))).collect::<Result<_, Why>>()?;
        for (s, v) in values {
            let slot = after.get_mut(s).ok_or_else(|| Why::Expression(format!("state {s} is out of range")))?;
            *slot = v;
        }
    }
    Ok(Jump { before: x.to_vec(), after, updated })
}

/// Boxes of the states reached at `t_k` that no earlier flowpipe box holds: at step 0 the
/// initial set, at a step with updates the updated state.
fn jump_boxes(k: usize, at: &Jump) -> Option<Vec<Interval>> {
    let bound = |x: &[TaylorModel]| x.iter().map(TaylorModel::bound).collect::<Vec<_>>();
    let mut out: Option<Vec<Interval>> = None;
    let mut add = |b: Vec<Interval>| out = Some(joined(out.take(), b));
    if k == 0 {
        add(bound(&at.before));
    }
    if k == 0 || at.updated {
        add(bound(&at.after));
    }
    out
}

/// One control step `k` of one track: reach obligations due, updates, modes, flowpipes.
fn advance(ctx: &Ctx<'_>, k: usize, l: Live) -> Result<Step, StepError> {
    let plan = ctx.plan;
    let with = |x: &[TaylorModel]| x.to_vec();
    check_reach(ctx, k, &l.x).map_err(|w| (w, with(&l.x)))?;
    let at = jump(ctx, k, &l.x).map_err(|w| (w, with(&l.x)))?;
    // The states reached at this instant that no earlier segment holds: the initial set
    // (step 0) and the updated state, checked before a goal may end the track (as the
    // simulation checks them).
    let mut track = l.track;
    let t = ctx.step_time(k);
    for (x, due) in [(&at.before, k == 0), (&at.after, k == 0 || at.updated)] {
        if !due {
            continue;
        }
        if let Some(target) = ctx.targets.iter().find(|g| g.set.active_during(t.lo(), t.hi()) && may_meet(&g.set, x)) {
            return Err((target.met(t), with(x)));
        }
        // `reach ... during`: the instant's states are in the window's obligation too.
        if let Some(ob) =
            plan.setup.reach_during.iter().find(|r| r.active_during(t.lo(), t.hi()) && !surely_inside(r, x))
        {
            return Err((Why::ReachNotProven { set: ob.name.clone(), time: Some(t) }, with(x)));
        }
        window_evidence(ctx, x, &mut track);
    }
    let x = at.after.clone();
    if let Some(why) = diverged(ctx, k, &x) {
        return Err((why, x));
    }
    let jump = jump_boxes(k, &at);
    // Goals are tested at control steps, after the updates (as in `docs/simulation.md`):
    // a track whose whole set is inside a goal is done.
    if plan.setup.goals.iter().any(|g| surely_inside(g, &x)) {
        if let Some(b) = jump {
            track.boxes.push((k, track.branch.len(), b));
        }
        track.end = End::Goal;
        return Ok(Step { going: Vec::new(), finished: vec![track] });
    }
    let eval = Eval::new(ctx.nets, &ctx.methods, &x, &ctx.params, &ctx.noises);
    let modes = step_modes(ctx, &eval, k, l.branch.last().copied()).map_err(|w| (w, with(&x)))?;
    let mut step = Step { going: Vec::new(), finished: Vec::new() };
    // The track goes on in its last possible mode; the others fork from copies of it.
    let Some((last, others)) = modes.split_last() else { return Ok(step) };
    let from = StepStart { k, x: &x, frame: l.frame.as_deref(), eval: &eval, jump: jump.as_deref(), branch: &l.branch };
    for m in others {
        step.going.push(mode_step(ctx, &from, *m, track.clone())?);
    }
    step.going.push(mode_step(ctx, &from, *last, track)?);
    Ok(step)
}

/// Whether the enclosure `x` at control step `k` (after its updates) has diverged: a state
/// wider than [`super::SPREAD_FACTOR`] times the sampled trajectories' spread there, plus
/// [`super::SPREAD_FLOOR`] of its magnitude ([`Ctx::spread`]). The first such state.
fn diverged(ctx: &Ctx<'_>, k: usize, x: &[TaylorModel]) -> Option<Why> {
    let row = ctx.spread.get(k)?.as_ref()?;
    x.iter().zip(row).zip(&ctx.plan.system.states).find_map(|((m, (lo, hi)), s)| {
        let width = m.bound().width_up();
        let spread = hi - lo;
        let floor = super::SPREAD_FLOOR * (1.0 + lo.abs().max(hi.abs()));
        (width > super::SPREAD_FACTOR * spread + floor).then(|| Why::Diverged { state: s.name.clone(), width, spread })
    })
}

/// Where a step's flows start: the state after the updates, its evaluator, the boxes of
/// the states reached at the step's instant, the branch so far.
struct StepStart<'a> {
    k: usize,
    x: &'a [TaylorModel],
    frame: Option<&'a [f64]>,
    eval: &'a Eval<'a>,
    jump: Option<&'a [Interval]>,
    branch: &'a [usize],
}

/// One control step of a track in mode `m`: the control, the flowpipe, its checks over
/// continuous time, the step's box.
fn mode_step(ctx: &Ctx<'_>, from: &StepStart<'_>, m: Option<usize>, mut track: Track) -> Result<Live, StepError> {
    let x = from.x;
    let (inputs, x0) = control_inputs(ctx, from.eval, x, m).map_err(|w| (w, x.to_vec()))?;
    let fp = flow(ctx, &x0, &inputs).map_err(|e| {
        let why = if e == FlowError::Deadline { Why::TimeLimit } else { Why::Flow(super::flow_words(&e)) };
        (why, x.to_vec())
    })?;
    let mut branch = from.branch.to_vec();
    if let Some(m) = m
        && branch.last() != Some(&m)
    {
        branch.push(m);
    }
    track.branch = branch.clone();
    // A reset makes the step's start a jump: the state before it is reachable at the
    // step's time too.
    let resets = law(ctx, m).is_ok_and(|(_, r)| !r.is_empty());
    let mut hull: Option<Vec<Interval>> = from.jump.map(<[Interval]>::to_vec);
    if resets {
        hull = Some(joined(hull, x.iter().map(TaylorModel::bound).collect()));
    }
    let start = ctx.step_time(from.k);
    let boxes: Vec<SegmentBox<'_>> = fp.segments.iter().map(SegmentBox::new).collect();
    for b in &boxes {
        let seg = b.seg;
        // Each set over the times it counts (a `during` window cuts the segment's time).
        for target in &ctx.targets {
            if !b.may_meet(&target.set) {
                continue;
            }
            if let Some((part, tau)) = active_part(&target.set, seg, start)
                && refined_may_meet(&target.set, &part)
            {
                return Err((target.met(start + piece_time(seg, tau)), part.into_owned()));
            }
        }
        for ob in &ctx.plan.setup.reach_during {
            if let Some((part, tau)) = active_part(ob, seg, start)
                && !refined_inside(ob, &part)
            {
                let time = Some(start + piece_time(seg, tau));
                return Err((Why::ReachNotProven { set: ob.name.clone(), time }, part.into_owned()));
            }
        }
        segment_window_evidence(ctx, b, &mut track);
    }
    if let Some(b) = segments_hull(&boxes) {
        hull = Some(joined(hull, b));
    }
    if let Some(h) = hull {
        track.boxes.push((from.k, track.branch.len(), h));
    }
    // The end's interval remainders absorbed (shrink wrapped or re-boxed), so the next
    // steps carry them with their dependencies.
    let (x, frame) = absorb_end(fp.end, from.frame, ctx.settings.symbolic_remainders);
    Ok(Live { x, frame, branch, track })
}

/// The step's end with its remainders absorbed, and the sensitivity of its variables to
/// the cell's (`None`: they are the cell's), composed with the one so far. With noise
/// variables ([`initial_models`]) the remainders are re-boxed into them and the cell's
/// variables stay; otherwise they are shrink wrapped or re-boxed ([`absorb`]).
fn absorb_end(end: Vec<TaylorModel>, frame: Option<&[f64]>, noise: bool) -> (Vec<TaylorModel>, Option<Vec<f64>>) {
    let d = end.len();
    if let Some(nvars) = end.first().map(TaylorModel::nvars)
        && noise
        && nvars == 2 * d
    {
        return (rebox_noise(&end, d..nvars).unwrap_or(end), frame.map(<[f64]>::to_vec));
    }
    match absorb(&end) {
        None => (end, frame.map(<[f64]>::to_vec)),
        Some(Absorbed::Inflated(x)) => (x, frame.map(<[f64]>::to_vec)),
        Some(Absorbed::Reboxed(r)) => {
            let frame = match frame {
                None => r.frame,
                Some(f) => {
                    (0..d * d).map(|jk| (0..d).map(|l| r.frame[(jk / d) * d + l] * f[l * d + jk % d]).sum()).collect()
                }
            };
            (r.models, Some(frame))
        }
    }
}

/// The models as linear functions of the cell's variables (through `frame`), for choosing
/// where to split a cell; the models themselves when their variables are the cell's.
fn in_cell_variables(x: &[TaylorModel], frame: Option<&[f64]>) -> Vec<TaylorModel> {
    let Some(f) = frame else { return x.to_vec() };
    let d = x.len();
    if f.len() != d * d || x.iter().any(|m| m.nvars() != d) {
        return x.to_vec();
    }
    x.iter()
        .map(|m| {
            let mut lin = vec![0.0; d];
            for (exps, c) in m.poly().terms() {
                if exps.iter().sum::<u32>() == 1
                    && let Some(j) = exps.iter().position(|e| *e == 1)
                {
                    (0..d).for_each(|k| lin[k] += c * f[j * d + k]);
                }
            }
            let unit = |k: usize| (0..d).map(|i| u32::from(i == k)).collect::<Vec<u32>>();
            let terms: Vec<(Vec<u32>, f64)> =
                std::iter::once((vec![0; d], m.poly().constant())).chain((0..d).map(|k| (unit(k), lin[k]))).collect();
            TaylorModel::from_terms(d, m.order(), &terms).unwrap_or_else(|_| m.clone())
        })
        .collect()
}

/// Most chunks of a control step when the plain flowpipe fails ([`flow`]).
const FALLBACK_CHUNKS: u64 = 1 << 10;

/// The flowpipe of one control step: the validated integrator over the period, or, where
/// it fails on a stiff step (estimated `L h` above a quarter of the sub-steps it may take:
/// a smaller cell would fail too), the same in chunks with shrink wrapping between them;
/// the first error when both fail. On a step that is not stiff, a failure is the cell's
/// size, and splitting is cheaper than chunks.
fn flow(ctx: &Ctx<'_>, x0: &[TaylorModel], inputs: &[Input]) -> Result<crate::numeric::Flowpipe, FlowError> {
    flowpipe_until(&ctx.flow, x0, inputs, &ctx.params, ctx.period, &ctx.settings).or_else(|e| {
        if e == FlowError::Deadline {
            return Err(e);
        }
        let lh = stiffness(&ctx.flow, x0, inputs, &ctx.params) * ctx.period.hi();
        if lh.is_nan() || lh <= ctx.settings.max_segments as f64 / 4.0 {
            return Err(e);
        }
        let chunking = Chunking { max_chunks: FALLBACK_CHUNKS, accuracy: 1e-3 };
        flowpipe_wrapped(&ctx.flow, x0, inputs, &ctx.params, ctx.period, &ctx.settings, &chunking).map_err(|_| e)
    })
}

/// Time pieces of a segment are bisected, where they may meet a window's avoided set, down
/// to this depth (1/64 of the segment) ...
const WINDOW_DEPTH: u32 = 6;
/// ... or until the window state's range over the piece is this fraction of the window's
/// range.
const WINDOW_RESOLUTION: f64 = 2e-3;

/// Records, for every window whose avoided set the instantaneous set `x` may meet, the
/// range of the window's state where it may ([`within_avoided`]).
fn window_evidence(ctx: &Ctx<'_>, x: &[TaylorModel], track: &mut Track) {
    for (w, win) in ctx.plan.setup.windows.iter().enumerate() {
        if may_meet(&win.avoid, x)
            && let (Some(slot), Some(m)) = (track.bad.get_mut(w), x.get(win.state))
        {
            slot.extend(within_avoided(win, x, m.bound()));
        }
    }
}

/// Records, for every window, the ranges of its state over the time pieces of `seg` that
/// may meet its avoided set (pieces bisected where they may, see [`WINDOW_DEPTH`]), each
/// narrowed to where the piece may meet it ([`within_avoided`]).
fn segment_window_evidence(ctx: &Ctx<'_>, b: &SegmentBox<'_>, track: &mut Track) {
    let seg = b.seg;
    for (w, win) in ctx.plan.setup.windows.iter().enumerate() {
        if !b.may_meet(&win.avoid) {
            continue;
        }
        let range = win.range.outer();
        let tol = (range.hi - range.lo).abs() * WINDOW_RESOLUTION;
        let hull = b.tight()[win.state];
        let mut found: Vec<(Interval, Vec<TaylorModel>)> = Vec::new();
        let mut stack = vec![(Interval::UNIT, 0u32)];
        while let Some((piece, depth)) = stack.pop() {
            let Some(part) = tau_piece(&seg.models, piece) else {
                track.bad[w].push(hull);
                continue;
            };
            if !may_meet(&win.avoid, &part) {
                continue;
            }
            let r = part[win.state].bound();
            let r = r.intersect(hull).unwrap_or(r);
            if depth >= WINDOW_DEPTH || r.width_up() <= tol {
                found.push((r, part));
            } else {
                let m = piece.mid();
                stack.push((Interval::from_bounds(m, piece.hi()), depth + 1));
                stack.push((Interval::from_bounds(piece.lo(), m), depth + 1));
            }
        }
        track.bad[w].extend(tighten_ends(win, found));
    }
}

/// The ranges of `found` (a window state's range over each piece, with the piece), those
/// that hold an end of their union's components narrowed by [`within_avoided`]. Why only
/// those: an end inside a component is covered by another range, so it cannot be a
/// window's end; narrowing every piece cost the merging's hierarchical block 13 %.
/// Pieces are narrowed from a component's lowest end upwards until the next one's loose
/// end is above the narrowed ones' least (so no piece left can reach below it), and from
/// its highest end down likewise: the ends are those of narrowing every piece.
fn tighten_ends(win: &crate::plan::WindowPlan, mut found: Vec<(Interval, Vec<TaylorModel>)>) -> Vec<Interval> {
    found.sort_by(|a, b| a.0.lo().total_cmp(&b.0.lo()));
    let mut out: Vec<Option<Interval>> = found.iter().map(|(r, _)| Some(*r)).collect();
    let mut narrowed = vec![false; found.len()];
    let mut narrow = |i: usize, out: &mut [Option<Interval>]| {
        if !narrowed[i] {
            narrowed[i] = true;
            out[i] = out[i].and_then(|r| within_avoided(win, &found[i].1, r));
        }
        out[i]
    };
    let mut start = 0;
    while start < found.len() {
        // The component from `start`: pieces while they overlap what it holds so far.
        let (mut end, mut top) = (start + 1, found[start].0.hi());
        while end < found.len() && found[end].0.lo() <= top {
            top = top.max(found[end].0.hi());
            end += 1;
        }
        let mut least = f64::INFINITY;
        for (i, (loose, _)) in found.iter().enumerate().take(end).skip(start) {
            if loose.lo() >= least {
                break;
            }
            if let Some(r) = narrow(i, &mut out) {
                least = least.min(r.lo());
            }
        }
        let mut by_hi: Vec<usize> = (start..end).collect();
        by_hi.sort_by(|&a, &b| {
            out[b].map_or(f64::NEG_INFINITY, Interval::hi).total_cmp(&out[a].map_or(f64::NEG_INFINITY, Interval::hi))
        });
        let mut most = f64::NEG_INFINITY;
        for i in by_hi {
            if out[i].is_none_or(|r| r.hi() <= most) {
                continue;
            }
            if let Some(r) = narrow(i, &mut out) {
                most = most.max(r.hi());
            }
        }
        start = end;
    }
    out.into_iter().flatten().collect()
}

/// The range `r` of the window's state over the modelled set `x` narrowed to the points
/// of `x` that may satisfy the avoided condition; None when no point can.
///
/// Why: `r` is the state's range over the whole piece, but where the set's boundary
/// crosses the piece only part of it meets the set, so `r` overshoots the exact end by
/// the cell's own width in that state, whatever the time resolution (window.hnn: the
/// 0.1 m of x0, 4 % of its avoided region; window_wide.hnn: 2 m, 8 %). Each constraint
/// `g <= 0` of the set gives, for every `lambda >= 0`, `w >= w + lambda g` on the points
/// that satisfy it, so the least value of the model `w + lambda g` over the whole domain
/// bounds `w` from below there (Lagrangian duality; the upper end likewise with `-w`).
/// `lambda` is picked from the linear parts, where it cancels the variables the state
/// and the constraint share (for linear dynamics and a linear set, exactly); the bound
/// itself is the outward-rounded model arithmetic and the linear dominated bounder, so
/// any `lambda` is sound, and a poor one only gives a bound the intersection ignores.
fn within_avoided(win: &crate::plan::WindowPlan, x: &[TaylorModel], r: Interval) -> Option<Interval> {
    let (Some(w), Some(avoid)) = (x.get(win.state), constraint_models(&win.avoid, x)) else { return Some(r) };
    let neg = w.neg();
    let (mut lo, mut hi) = (r.lo(), r.hi());
    for g in &avoid {
        if let Some(l) = dual_lower(w, g) {
            lo = lo.max(l);
        }
        if let Some(u) = dual_lower(&neg, g) {
            hi = hi.min(-u);
        }
    }
    (lo <= hi).then(|| Interval::from_bounds(lo, hi))
}

/// A lower bound of `w` over the points where `g <= 0`: the least value of `w + lambda g`
/// for the `lambda > 0` that the linear parts say is best, if it beats `lambda = 0`.
fn dual_lower(w: &TaylorModel, g: &TaylorModel) -> Option<f64> {
    let n = w.nvars();
    let unit = |v: usize| (0..n).map(|j| u32::from(j == v)).collect::<Vec<u32>>();
    let lin: Vec<(f64, f64)> =
        (0..n).map(|v| (w.poly().coefficient(&unit(v)), g.poly().coefficient(&unit(v)))).collect();
    // The least value of the linear part of `w + lambda g` over [-1, 1]^n: concave and
    // piecewise linear in lambda, so its maximum over lambda >= 0 is at 0 or where a
    // variable's combined coefficient vanishes.
    let (cw, cg) = (w.poly().constant(), g.poly().constant());
    let estimate = |l: f64| cw + l * cg - lin.iter().map(|(a, b)| (a + l * b).abs()).sum::<f64>();
    let best = lin
        .iter()
        .filter(|(_, b)| *b != 0.0)
        .map(|(a, b)| -a / b)
        .filter(|l| l.is_finite() && *l > 0.0)
        .max_by(|&a, &b| estimate(a).total_cmp(&estimate(b)))?;
    // (A NaN estimate goes on: any lambda >= 0 is sound.)
    if estimate(best) <= estimate(0.0) {
        return None;
    }
    let m = w.add(&g.mul_scalar(best)).ok()?;
    Some(m.bound_ldb(LDB_ITERATIONS).lo())
}

/// Whether the modelled segment may meet `set`, cutting its time into pieces first.
fn refined_may_meet(set: &crate::plan::SetPlan, models: &[TaylorModel]) -> bool {
    if !may_meet(set, models) {
        return false;
    }
    REFINE_PIECES.iter().all(|&n| (0..n).any(|p| time_piece(models, p, n).is_none_or(|part| may_meet(set, &part))))
}

/// Whether the modelled segment lies inside `set`: as a whole, or cut into time pieces
/// that each do.
fn refined_inside(set: &crate::plan::SetPlan, models: &[TaylorModel]) -> bool {
    surely_inside(set, models)
        || REFINE_PIECES
            .iter()
            .any(|&n| (0..n).all(|p| time_piece(models, p, n).is_some_and(|part| surely_inside(set, &part))))
}

pub(super) fn triggers(t: &Trigger, k: usize, plan: &crate::plan::ReachPlan) -> bool {
    match t {
        Trigger::Once => k == 0,
        Trigger::Every { steps } => k.is_multiple_of((*steps).max(1)),
        Trigger::OnUpdate => k == 0 || plan.setup.updates.iter().any(|u| u.step == k),
    }
}

/// The modes a track in mode `current` may be in during step `k`: the behavior layer's
/// possible modes when it triggers, else the current one (`None` for a single planner).
pub(super) fn step_modes(
    ctx: &Ctx<'_>,
    eval: &Eval<'_>,
    k: usize,
    current: Option<usize>,
) -> Result<Vec<Option<usize>>, Why> {
    // Without a trigger a hierarchical planner's behavior layer runs at every step (as
    // the simulator reads it; the checker always resolves one).
    let hierarchical = matches!(ctx.plan.controller.control, Control::Hierarchical { .. });
    let fires = ctx.plan.controller.trigger.as_ref().is_none_or(|t| triggers(t, k, ctx.plan));
    Ok(if hierarchical && fires {
        possible_modes(eval, &ctx.plan.controller.control)?.into_iter().map(Some).collect()
    } else {
        vec![current]
    })
}

/// The modes the behavior layer may select on the cell (in rule order, no repeats).
pub(super) fn possible_modes(eval: &Eval<'_>, control: &Control) -> Result<Vec<usize>, Why> {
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
pub(super) fn law<'p>(ctx: &Ctx<'p>, m: Option<usize>) -> Result<(&'p [Assignment], &'p [Reset]), Why> {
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
pub(super) fn control_inputs(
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
            u = saturate(&u, &b)?;
        }
        if let Some(slot) = inputs.get_mut(a.input) {
            *slot = Input::Model(u);
        }
    }
    inputs.extend(ctx.disturbances.iter().map(|d| Input::Signal(*d)));
    Ok((inputs, start))
}

/// Whether a cell can be bisected along a state of range `b`: its midpoint lies strictly
/// inside and it is wider than 2^-40 of its magnitude. A decimal point such as `t = 0.1`
/// (two neighbouring doubles) is a point: halving it gives itself.
pub fn splittable(b: Interval) -> bool {
    let mid = b.mid();
    b.lo() < mid && mid < b.hi() && b.width_up() > b.mag() * 9.094_947_017_729_282e-13 // 2^-40
}

/// The state whose cell variable contributes most to the models (each state's
/// coefficients weighed by that state's range), among the states the cell can be split
/// along ([`splittable`]); the first state when there is none.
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
    let open: Vec<usize> = (0..d).filter(|&i| splittable(cell[i])).collect();
    let widest = open.iter().copied().max_by(|&a, &b| cell[a].width_up().total_cmp(&cell[b].width_up())).unwrap_or(0);
    largest_open(&score, cell).unwrap_or(widest)
}

/// The splittable state of largest positive `score` (the first on ties), if any.
fn largest_open(score: &[f64], cell: &[Interval]) -> Option<usize> {
    (0..cell.len())
        .filter(|&i| splittable(cell[i]) && score.get(i).is_some_and(|s| *s > 0.0))
        .max_by(|&a, &b| score[a].total_cmp(&score[b]).then(b.cmp(&a)))
}
