//! The validated replay of a counterexample candidate: the closed loop from one start
//! (a point, or the tightest interval around a decimal no double equals), computed with
//! the engine's own enclosures (the same updates, mode choice, control law and validated
//! integrator as `cell.rs`), until the enclosure of that single trajectory lies provably
//! inside an unsafe set, or provably outside a reach target at its time. Only then is the
//! candidate a counterexample: every trajectory from the start violates, so the exact one
//! does, whatever the floating-point simulation that proposed it computed.

use super::cell::{control_inputs, jump, step_modes};
use super::lower::Eval;
use super::sets::{SegmentBox, may_meet, piece_time, surely_inside, surely_outside, tau_piece};
use super::{Ctx, Why};
use crate::numeric::taylor::shrink_wrap;
use crate::numeric::{Chunking, FlowSettings, Input, Interval, Segment, TaylorModel, flowpipe_wrapped};
use crate::plan::SetPlan;
use crate::sim::{Proof, Signals};

/// Bisections of a sub-step's time when looking for the first piece inside a set.
const ENTRY_DEPTH: u32 = 30;
/// Pieces examined per sub-step and set before the search gives up.
const ENTRY_PIECES: usize = 256;
/// A control period is cut into at most this many chunks (a power of two).
const MAX_CHUNKS: u64 = 1 << 16;
/// A chunk's remainder relative to the state's scale (`numeric::Chunking`).
const CHUNK_ACCURACY: f64 = 1e-3;

/// Replays the closed loop of `ctx` from `start` (one interval per state of the analysed
/// plan: states, then parameters) and returns the proof of a violation, or why none was
/// proved.
pub fn replay(ctx: &Ctx<'_>, start: &[Interval], signals: &Signals) -> Result<Proof, String> {
    let plan = ctx.plan;
    // The recorded signals, exactly: noise q at step k, disturbance j on each piece.
    let noise = |k: usize| -> Result<Vec<Interval>, String> {
        plan.controller
            .noises
            .iter()
            .map(|q| signals.noise.get(&q.name).and_then(|v| v.get(k)).map(|v| Interval::point(*v)))
            .collect::<Option<_>>()
            .ok_or_else(|| format!("the counterexample records no noise for step {k}"))
    };
    let pieces = if ctx.disturbances.is_empty() { 1 } else { signals.pieces.max(1) };
    if !pieces.is_power_of_two() {
        return Err(format!("the counterexample's {pieces} pieces per period are not a power of two"));
    }
    let disturbance = |k: usize, p: usize| -> Result<Vec<Input>, String> {
        plan.system
            .disturbances
            .iter()
            .map(|d| signals.disturbance.get(&d.name).and_then(|v| v.get(k * pieces + p)))
            .map(|v| v.map(|v| Input::Interval(Interval::point(*v))))
            .collect::<Option<_>>()
            .ok_or_else(|| format!("the counterexample records no disturbance for step {k}"))
    };
    let mut x = TaylorModel::from_box(start, ctx.order).map_err(|e| e.to_string())?;
    let mut mode: Option<usize> = None;
    let horizon = plan.setup.horizon_steps;
    let proof = |set: &SetPlan, entry: Interval, state: &[Interval]| Proof {
        set: set.name.clone(),
        start: start.iter().map(|b| [b.lo(), b.hi()]).collect(),
        entry: [entry.lo(), entry.hi()],
        state: state.iter().take(plan.system.states.len()).map(|b| [b.lo(), b.hi()]).collect(),
    };
    let bounds = |x: &[TaylorModel]| x.iter().map(TaylorModel::bound).collect::<Vec<_>>();
    for k in 0..=horizon {
        if ctx.out_of_time() {
            return Err("the time limit was reached during the validated replay".into());
        }
        let t = ctx.step_time(k);
        if let Some(r) = plan.setup.reach.iter().find(|r| r.step == k && surely_outside(&r.set, &x)) {
            return Ok(proof(&r.set, t, &bounds(&x)));
        }
        // A `during` window counts only when the instant lies provably inside it.
        let active = |s: &&SetPlan| s.surely_active(t.lo(), t.hi());
        if let Some(r) = plan.setup.reach_during.iter().filter(active).find(|r| surely_outside(r, &x)) {
            return Ok(proof(r, t, &bounds(&x)));
        }
        if k == horizon {
            break;
        }
        let at = jump(ctx, k, &x).map_err(|w| w.to_string())?;
        for (s, due) in [(&at.before, k == 0), (&at.after, k == 0 || at.updated)] {
            if !due {
                continue;
            }
            if let Some(u) = plan.setup.unsafe_sets.iter().filter(active).find(|u| surely_inside(u, s)) {
                return Ok(proof(u, t, &bounds(s)));
            }
            if let Some(r) = plan.setup.reach_during.iter().filter(active).find(|r| surely_outside(r, s)) {
                return Ok(proof(r, t, &bounds(s)));
            }
        }
        x = at.after;
        if let Some(g) = plan.setup.goals.iter().find(|g| may_meet(g, &x)) {
            return Err(format!(
                "the validated trajectory may be inside goal `{}` at t = {} s, where it would end",
                g.name,
                crate::numeric::show::value(t.mid())
            ));
        }
        let noises = noise(k)?;
        let eval = Eval::new(ctx.nets, &ctx.methods, &x, &ctx.params, &noises);
        let modes = step_modes(ctx, &eval, k, mode).map_err(|w| w.to_string())?;
        let [m] = modes.as_slice() else {
            return Err(format!(
                "the behavior layer's choice at t = {} s is not decided by the enclosure",
                crate::numeric::show::value(t.mid())
            ));
        };
        mode = *m;
        let (mut inputs, x0) = control_inputs(ctx, &eval, &x, mode).map_err(|w| w.to_string())?;
        // Piece by piece, each disturbance held at its recorded value (control inputs held
        // for the whole period, as the loop holds them).
        let ni = inputs.len() - ctx.disturbances.len();
        let piece = ctx.period * Interval::point(1.0 / pieces as f64);
        x = x0;
        for p in 0..pieces {
            inputs.truncate(ni);
            inputs.extend(disturbance(k, p)?);
            let (end, entry) = flow(ctx, &x, &inputs, t + piece * Interval::point(p as f64), piece)?;
            if let Some((u, entry, state)) = entry {
                return Ok(proof(u, entry, &state));
            }
            x = end;
        }
    }
    Err("the enclosure of the trajectory was never provably inside an unsafe set or outside a reach target".into())
}

/// The first unsafe set the replay proved entered, with when and the state's box there.
type Entered<'p> = Option<(&'p SetPlan, Interval, Vec<Interval>)>;

/// One control period (or piece of it, of length `h`) of the replay from `x0` (starting at `t`): the validated
/// integrator in chunks with shrink wrapping between them (`numeric::flowpipe_wrapped`),
/// so a stiff plant is followed with steps as small as it needs and the remainder of the
/// single trajectory contracts with the dynamics. Returns the state at the period's end,
/// or the first unsafe set proved entered.
fn flow<'p>(
    ctx: &Ctx<'p>,
    x0: &[TaylorModel],
    inputs: &[Input],
    t: Interval,
    h: Interval,
) -> Result<(Vec<TaylorModel>, Entered<'p>), String> {
    // The replay follows one trajectory, which may decay to tiny values: no coefficient
    // is swept into the remainder for being small in absolute terms.
    let settings = FlowSettings { cutoff: 0.0, ..ctx.settings.clone() };
    let chunking = Chunking { max_chunks: MAX_CHUNKS, accuracy: CHUNK_ACCURACY };
    let fp = flowpipe_wrapped(&ctx.flow, x0, inputs, &ctx.params, h, &settings, &chunking)
        .map_err(|e| Why::Flow(super::flow_words(&e)).to_string())?;
    for seg in &fp.segments {
        let b = SegmentBox::new(seg);
        for u in &ctx.plan.setup.unsafe_sets {
            let search = Search { set: u, seg, t0: t, may: may_meet, proves: surely_inside };
            if b.may_meet(u)
                && let Some((entry, state)) = search.first()
            {
                return Ok((fp.end, Some((u, entry, state))));
            }
        }
        for r in &ctx.plan.setup.reach_during {
            let search = Search { set: r, seg, t0: t, may: |r, x| !surely_inside(r, x), proves: surely_outside };
            if let Some((entry, state)) = search.first() {
                return Ok((fp.end, Some((r, entry, state))));
            }
        }
    }
    Ok((shrink_wrap(&fp.end).unwrap_or(fp.end), None))
}

/// A search of one segment for the earliest time piece whose enclosure proves a
/// violation of `set`: inside an unsafe set, or outside a reach target.
struct Search<'a> {
    set: &'a SetPlan,
    seg: &'a Segment,
    /// The control step's start (the segment's times are relative to it).
    t0: Interval,
    /// Whether a piece may hold a violation (else it is not cut further).
    may: fn(&SetPlan, &[TaylorModel]) -> bool,
    /// Whether every point of a piece violates.
    proves: fn(&SetPlan, &[TaylorModel]) -> bool,
}

impl Search<'_> {
    /// The earliest time piece of the segment (bisection of its time, depth first, earliest
    /// first) whose enclosure proves the violation at times provably inside the set's
    /// `during` window (any time without one): its absolute time and the state's box
    /// there. A piece whose box does not shrink when its time is halved (the enclosure's
    /// width is not the motion's) is not cut further; a piece that proves the violation
    /// but straddles a window end is.
    fn first(&self) -> Option<(Interval, Vec<Interval>)> {
        let (set, seg) = (self.set, self.seg);
        let width = |part: &[TaylorModel]| part.iter().map(|m| m.bound().width_up()).fold(0.0, f64::max);
        let mut stack = vec![(Interval::UNIT, 0u32, f64::INFINITY)];
        let mut examined = 0usize;
        while let Some((piece, depth, parent)) = stack.pop() {
            examined += 1;
            if examined > ENTRY_PIECES {
                return None;
            }
            let time = self.t0 + piece_time(seg, piece);
            if !set.active_during(time.lo(), time.hi()) {
                continue;
            }
            let part = tau_piece(&seg.models, piece)?;
            if !(self.may)(set, &part) {
                continue;
            }
            let w = width(&part);
            if (self.proves)(set, &part) {
                if set.surely_active(time.lo(), time.hi()) {
                    return Some((time, part.iter().map(TaylorModel::bound).collect()));
                }
            } else if w >= 0.9 * parent {
                continue;
            }
            if depth < ENTRY_DEPTH {
                let m = piece.mid();
                stack.push((Interval::from_bounds(m, piece.hi()), depth + 1, w));
                stack.push((Interval::from_bounds(piece.lo(), m), depth + 1, w));
            }
        }
        None
    }
}
