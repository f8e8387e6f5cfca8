//! The closed loop of one plan, compiled once, and its batched simulation: [`LANES`]
//! trajectories advance together, step by step, through the same programs.
// Lane loops index several structure-of-arrays registers by the same lane on purpose.
#![allow(clippy::needless_range_loop)]

use super::prog::{BatchNet, CompileError, Compiler, LANES, Lane, NetScratch, Prog, mid, state_free};
use super::sets::{Set, fmax, poly_exit_times, poly_times};
use crate::check::model::{Assignment, BehaviorSource, BinOp, Control, Expr, Reset, Selection, Trigger, switch_pick};
use crate::plan::ReachPlan;

/// RK4 sub-steps per control period at the coarsest step size, for flows that are not
/// polynomial in time (the step-size control halves sub-steps per trajectory when needed).
pub const DEFAULT_SUBSTEPS: usize = 20;

/// The finest RK4 sub-step is the period over [`DEFAULT_SUBSTEPS`] (or `Loop::substeps`)
/// times the largest power of two that keeps it at most this many per period.
pub const MAX_SUBSTEPS: usize = 1 << 16;

/// An RK4 sub-step is accepted when its embedded error estimate is at most this times the
/// largest magnitude of the lane's state components (before or after the sub-step).
pub const RK_TOL: f64 = 1e-6;

/// At the finest step size, a sub-step whose error estimate exceeds this (relative, as
/// [`RK_TOL`]) stops the trajectory as diverged: the simulation cannot follow it.
pub const RK_GIVE_UP: f64 = 1e-3;

/// A state component beyond this magnitude (about 1.34e300), or not a number, stops the
/// trajectory as diverged.
pub const DIVERGED_BOUND: f64 = f64::MAX / BOUND_SCALE;

/// `x * BOUND_SCALE` overflows exactly when `|x| > DIVERGED_BOUND` (a power of two: the
/// product is exact otherwise).
const BOUND_SCALE: f64 = (1u64 << 27) as f64;

/// How the flow is integrated over one control period.
#[derive(Debug, Clone)]
enum Flow {
    /// `x' = A x + b` with `A` constant and nilpotent (acyclic dependencies) and `b` constant
    /// over the period: `x(t)` is a polynomial of degree `degree` in `t`, computed exactly
    /// (up to rounding) from its Taylor coefficients.
    Poly { degree: usize, a: Vec<(usize, usize, f64)>, b: Prog, b_states: Vec<usize> },
    /// Classical RK4 with a step size per lane from an embedded error estimate (see
    /// [`Loop::rk4_period`]); `prog.results[i]` is `der x_i`.
    Rk4 { prog: Prog },
}

#[derive(Debug, Clone)]
enum Sel {
    /// `(mode, index into the select program's results or None for otherwise)`.
    Rules(Vec<(usize, Option<usize>)>),
    Argmax,
    /// A list of networks: result 0 is the index, then every network's outputs in turn.
    Switch {
        nets: usize,
    },
}

/// A control program and the register each of its results is written to (an input's,
/// or a discrete state's for a planner's reset).
type Law = (Prog, Vec<usize>);

#[derive(Debug, Clone)]
enum Ctrl {
    Single { law: Law },
    Hier { select: Prog, sel: Sel, trigger: Option<Trigger>, modes: Vec<Law> },
}

#[derive(Debug, Clone)]
struct Update {
    step: usize,
    prog: Prog,
    states: Vec<usize>,
}

/// What a trajectory violated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `unsafe` set with this index (outer reading, any time).
    Unsafe(usize),
    /// Reach obligation with this index (inner reading, at its step).
    Reach(usize),
    /// `reach ... during` obligation with this index (inner reading, at a time in its
    /// window).
    ReachDuring(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub kind: Kind,
    /// Time after the initial time.
    pub at: f64,
    /// The state at `at`.
    pub state: Vec<f64>,
}

/// Lane status.
pub const OFF: u8 = 0;
pub const RUNNING: u8 = 1;
/// Reached a goal at a control step.
pub const DONE: u8 = 2;
pub const VIOLATED: u8 = 3;
/// Stopped because the simulation could not follow it: a state component became non-finite
/// or larger than [`DIVERGED_BOUND`], or an RK4 sub-step of the finest size had an error
/// estimate above [`RK_GIVE_UP`]. Never a violation.
pub const DIVERGED: u8 = 4;

/// Accepted RK4 sub-steps of one lane or a whole block (periods integrated by RK4 only).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Steps {
    /// Periods integrated (a period cut short by a violation or divergence counts).
    pub periods: u64,
    /// Sub-steps over all those periods.
    pub substeps: u64,
    /// Fewest and most sub-steps of one period (0 when `periods` is 0).
    pub fewest: u64,
    pub most: u64,
}

impl Steps {
    fn add(&mut self, m: u64) {
        self.fewest = if self.periods == 0 { m } else { self.fewest.min(m) };
        self.most = self.most.max(m);
        self.periods += 1;
        self.substeps += m;
    }

    /// Both together (order-independent).
    pub fn merge(self, o: Steps) -> Steps {
        if self.periods == 0 {
            return o;
        }
        if o.periods == 0 {
            return self;
        }
        Steps {
            periods: self.periods + o.periods,
            substeps: self.substeps + o.substeps,
            fewest: self.fewest.min(o.fewest),
            most: self.most.max(o.most),
        }
    }
}

/// A trajectory recorded at the control steps (state after the step's updates), its last
/// state, and the violation point if any.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub times: Vec<f64>,
    pub states: Vec<Vec<f64>>,
    /// Mode index in force during each recorded step (empty for a single planner).
    pub modes: Vec<usize>,
}

/// Each control period is cut into this many equal pieces, a disturbance constant on each
/// (a power of two, so the pieces' ends are exact multiples of the period).
pub const SIGNAL_PIECES: usize = 4;

/// The signals of one trajectory, stored in its start vector after its states and
/// parameters: per control step the noise values (`noises` of them), then per piece of
/// every step the disturbance values (`disturbances` of them).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SignalLayout {
    pub noises: usize,
    pub disturbances: usize,
    /// Control steps covered.
    pub steps: usize,
    /// Pieces per period (1 without disturbances).
    pub pieces: usize,
    /// Index of the first signal value in the start vector.
    pub offset: usize,
    /// The control inputs (the disturbances' registers follow them).
    pub control_inputs: usize,
    /// The parameters (the noises' registers follow them).
    pub real_params: usize,
}

/// The signals one trajectory used, as the report carries them: every disturbance's
/// value on each piece of every period (in time order, `pieces` per period), every
/// noise's value at each control step. Replaying them reproduces the trajectory.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Signals {
    pub pieces: usize,
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub disturbance: std::collections::BTreeMap<String, Vec<f64>>,
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub noise: std::collections::BTreeMap<String, Vec<f64>>,
}

impl Signals {
    pub fn is_empty(&self) -> bool {
        self.disturbance.is_empty() && self.noise.is_empty()
    }
}

impl SignalLayout {
    /// The signals stored in `start` (a start vector of this layout), named.
    pub fn of(&self, start: &[f64], disturbances: &[String], noises: &[String]) -> Signals {
        let at = |i: usize| start.get(i).copied().unwrap_or(0.0);
        let per_piece = |j: usize| -> Vec<f64> {
            (0..self.steps * self.pieces).map(|i| at(self.disturbance(i / self.pieces, i % self.pieces, j))).collect()
        };
        Signals {
            pieces: self.pieces,
            disturbance: disturbances.iter().enumerate().map(|(j, n)| (n.clone(), per_piece(j))).collect(),
            noise: noises
                .iter()
                .enumerate()
                .map(|(q, n)| (n.clone(), (0..self.steps).map(|k| at(self.noise(k, q))).collect()))
                .collect(),
        }
    }

    /// Index in the start vector of noise `q` at step `k`.
    pub fn noise(&self, k: usize, q: usize) -> usize {
        self.offset + k * self.noises + q
    }

    /// Index in the start vector of disturbance `j` on piece `p` of step `k`.
    pub fn disturbance(&self, k: usize, p: usize, j: usize) -> usize {
        self.offset + self.steps * self.noises + (k * self.pieces + p) * self.disturbances + j
    }
}

/// A compiled closed loop.
#[derive(Debug, Clone)]
pub struct Loop {
    pub states: usize,
    /// Input registers: the control inputs, then one per disturbance.
    pub inputs: usize,
    /// Parameter registers: the parameters, then one per noise.
    pub params: usize,
    /// Where a trajectory's start vector keeps its signals (after states and parameters).
    pub signals: SignalLayout,
    pub state_names: Vec<String>,
    pub disturbance_names: Vec<String>,
    pub noise_names: Vec<String>,
    pub mode_names: Vec<String>,
    pub unsafe_sets: Vec<Set>,
    pub goals: Vec<Set>,
    pub reach: Vec<(usize, Set)>,
    /// `reach ... during` obligations (each with its window).
    pub reach_during: Vec<Set>,
    pub period: f64,
    pub horizon_steps: usize,
    /// Initial box then parameter ranges: the sampled box.
    pub sample_box: Vec<(f64, f64)>,
    /// RK4 sub-steps per period at the coarsest step size (used only when the flow is not
    /// polynomial in time); the step-size control refines them up to [`Loop::most_substeps`].
    pub substeps: usize,
    regs: usize,
    nets: Vec<BatchNet>,
    ctrl: Ctrl,
    updates: Vec<Update>,
    flow: Flow,
    input_bounds: Vec<(f64, f64)>,
    /// Some control law assigns a (discrete) state.
    resets: bool,
}

/// Per-thread working memory of a batch (allocated once, reused for every batch).
#[derive(Debug, Clone)]
pub struct Batch {
    regs: Vec<Lane>,
    sub: Vec<Lane>,
    scratch: NetScratch,
    taylor: Vec<Lane>,
    rk: Rk,
    pt: Vec<f64>,
    poly: Vec<Vec<f64>>,
    idx: Vec<usize>,
    pub status: [u8; LANES],
    pub mode: [usize; LANES],
    /// Bit m set: mode m was selected at least once (modes beyond 64 are not tracked).
    pub used: [u64; LANES],
    pub violation: Vec<Option<Violation>>,
    /// When a lane stopped as [`DIVERGED`], the time it did.
    pub diverged: [Option<f64>; LANES],
    /// RK4 sub-steps each lane took.
    pub steps: [Steps; LANES],
    /// Smallest margin to an unsafe set seen (only with `robustness`); infinite for a
    /// diverged lane, which must not attract the local search.
    pub rob: Lane,
    mask: [bool; LANES],
    xlo: Vec<Lane>,
    xhi: Vec<Lane>,
}

/// A flow `x' = A x + b`: per state, the linear part and the state-free rest.
struct Affine {
    lin: Vec<(usize, f64)>,
    rest: Vec<(f64, Expr)>,
}

fn affine(e: &Expr) -> Option<Affine> {
    use super::prog::constant_value;
    let scale = |mut a: Affine, c: f64| {
        a.lin.iter_mut().for_each(|t| t.1 *= c);
        a.rest.iter_mut().for_each(|t| t.0 *= c);
        a
    };
    if let Expr::State { index } = e {
        return Some(Affine { lin: vec![(*index, 1.0)], rest: vec![] });
    }
    if state_free(e) {
        return Some(Affine { lin: vec![], rest: vec![(1.0, e.clone())] });
    }
    match e {
        Expr::Neg { arg } => Some(scale(affine(arg)?, -1.0)),
        Expr::Bin { kind: kind @ (BinOp::Add | BinOp::Sub), lhs, rhs } => {
            let mut a = affine(lhs)?;
            let b = affine(rhs)?;
            let b = if *kind == BinOp::Sub { scale(b, -1.0) } else { b };
            a.lin.extend(b.lin);
            a.rest.extend(b.rest);
            Some(a)
        }
        Expr::Bin { kind: BinOp::Mul, lhs, rhs } => match (constant_value(lhs), constant_value(rhs)) {
            (Some(c), _) => Some(scale(affine(rhs)?, c)),
            (_, Some(c)) => Some(scale(affine(lhs)?, c)),
            _ => None,
        },
        Expr::Bin { kind: BinOp::Div, lhs, rhs } => Some(scale(affine(lhs)?, 1.0 / constant_value(rhs)?)),
        _ => None,
    }
}

/// Where a range is sampled: its inner reading (doubles provably inside the exact range),
/// or, for a range that holds no double (a decimal point like `= 0.1`), its outer one.
pub fn sample_range(r: &crate::check::model::Range) -> (f64, f64) {
    let b = r.inner().unwrap_or_else(|| r.outer());
    (b.lo, b.hi)
}

/// Longest dependency chain of a strictly acyclic linear part, `None` when cyclic.
fn longest_chain(n: usize, a: &[(usize, usize, f64)]) -> Option<usize> {
    // depth[i]: longest chain ending at i; 3-colour DFS over "i depends on j".
    fn visit(i: usize, a: &[(usize, usize, f64)], colour: &mut [u8], depth: &mut [usize]) -> bool {
        if colour[i] == 2 {
            return true;
        }
        if colour[i] == 1 {
            return false;
        }
        colour[i] = 1;
        let mut d = 0;
        for &(r, c, _) in a {
            if r == i {
                if !visit(c, a, colour, depth) {
                    return false;
                }
                d = d.max(depth[c] + 1);
            }
        }
        depth[i] = d;
        colour[i] = 2;
        true
    }
    let mut colour = vec![0u8; n];
    let mut depth = vec![0usize; n];
    for i in 0..n {
        if !visit(i, a, &mut colour, &mut depth) {
            return None;
        }
    }
    Some(depth.iter().copied().max().unwrap_or(0))
}

fn sum_expr(terms: &[(f64, Expr)]) -> Option<Expr> {
    terms
        .iter()
        .map(|(c, e)| {
            if *c == 1.0 {
                e.clone()
            } else {
                Expr::Bin { kind: BinOp::Mul, lhs: Box::new(Expr::Const { lo: *c, hi: *c }), rhs: Box::new(e.clone()) }
            }
        })
        .reduce(|a, b| Expr::Bin { kind: BinOp::Add, lhs: Box::new(a), rhs: Box::new(b) })
}

impl Loop {
    /// Compiles the plan's closed loop; `nets[i]` is the plan's network `i`.
    pub fn new(plan: &ReachPlan, nets: &[crate::nn::Network]) -> Result<Loop, CompileError> {
        // Disturbance j reads input register `ni + j`, noise q parameter register `np + q`;
        // their values come from the start vector (`SignalLayout`).
        let (ni0, np0) = (plan.system.inputs.len(), plan.system.params.len());
        let (nd, nn) = (plan.system.disturbances.len(), plan.controller.noises.len());
        let mut lowered = plan.clone();
        lowered.map_leaves(&|e| match e {
            Expr::Disturbance { index } => Some(Expr::Input { index: ni0 + *index }),
            Expr::Noise { index } => Some(Expr::Param { index: np0 + *index }),
            _ => None,
        });
        let plan = &lowered;
        let sys = &plan.system;
        let (ns, ni, np) = (sys.states.len(), ni0 + nd, np0 + nn);
        if nets.len() != plan.networks.len() {
            return Err(CompileError(format!(
                "the plan has {} networks, {} were given",
                plan.networks.len(),
                nets.len()
            )));
        }
        let bnets: Vec<BatchNet> = nets.iter().map(BatchNet::new).collect();
        let shapes: Vec<(usize, usize)> = bnets.iter().map(|n| (n.inputs(), n.outputs())).collect();
        let mut c = Compiler::new(ns, ni, np, &shapes);

        let (ctrl, mode_names) = match &plan.controller.control {
            Control::Single { assign, reset } => (Ctrl::Single { law: law(&mut c, assign, reset, ns, ni)? }, vec![]),
            Control::Hierarchical { behavior, selection, modes } => {
                let (select, sel) = match selection {
                    Selection::Rules { rules } => {
                        let conds: Vec<_> = rules.iter().filter_map(|r| r.condition.as_ref()).collect();
                        let prog = c.program(&[], &conds)?;
                        let mut k = 0;
                        let list = rules
                            .iter()
                            .map(|r| {
                                let idx = r.condition.as_ref().map(|_| {
                                    k += 1;
                                    k - 1
                                });
                                (r.mode, idx)
                            })
                            .collect();
                        (prog, Sel::Rules(list))
                    }
                    Selection::Argmax => match behavior {
                        BehaviorSource::Network { net, args } => (c.net_outputs(*net, args)?, Sel::Argmax),
                        BehaviorSource::Switch { nets, index, args } => {
                            (c.switch_outputs(nets, index, args)?, Sel::Switch { nets: nets.len() })
                        }
                        BehaviorSource::Rule { features } => {
                            let exprs: Vec<&Expr> = features.iter().collect();
                            (c.program(&exprs, &[])?, Sel::Argmax)
                        }
                    },
                };
                if let Sel::Rules(list) = &sel
                    && let Some((m, _)) = list.iter().find(|(m, _)| *m >= modes.len())
                {
                    return Err(CompileError(format!("a rule names mode {m}, the planner has {}", modes.len())));
                }
                let mut compiled = Vec::new();
                for m in modes {
                    compiled.push(law(&mut c, &m.assign, &m.reset, ns, ni)?);
                }
                let names = modes.iter().map(|m| m.name.clone()).collect();
                (Ctrl::Hier { select, sel, trigger: plan.controller.trigger, modes: compiled }, names)
            }
        };

        let mut updates = Vec::new();
        for u in &plan.setup.updates {
            let exprs: Vec<&Expr> = u.assign.iter().map(|a| &a.value).collect();
            let states: Vec<usize> = u.assign.iter().map(|a| a.state).collect();
            if states.iter().any(|s| *s >= ns) {
                return Err(CompileError("an update names a state that the system does not have".into()));
            }
            updates.push(Update { step: u.step, prog: c.program(&exprs, &[])?, states });
        }
        updates.sort_by_key(|u| u.step);

        let resets = match &ctrl {
            Ctrl::Single { law } => law.1.iter().any(|d| *d < ns),
            Ctrl::Hier { modes, .. } => modes.iter().any(|m| m.1.iter().any(|d| *d < ns)),
        };
        let flow = compile_flow(&mut c, &sys.flow, ns)?;
        let input_bounds = sys
            .inputs
            .iter()
            .map(|i| {
                i.bounds.map_or((f64::NEG_INFINITY, f64::INFINITY), |b| (mid(b.lo.lo, b.lo.hi), mid(b.hi.lo, b.hi.hi)))
            })
            .collect();
        let mut sample_box: Vec<(f64, f64)> = plan.setup.initial.iter().map(sample_range).collect();
        if sample_box.len() != ns {
            return Err(CompileError(format!("the initial set has {} intervals for {ns} states", sample_box.len())));
        }
        sample_box.extend(sys.params.iter().map(|p| sample_range(&p.range)));
        let steps = plan.setup.reach.iter().map(|r| r.step).fold(plan.setup.horizon_steps, usize::max);
        let signals = SignalLayout {
            noises: nn,
            disturbances: nd,
            steps,
            pieces: if nd > 0 { SIGNAL_PIECES } else { 1 },
            offset: ns + np0,
            control_inputs: ni0,
            real_params: np0,
        };
        for _ in 0..steps {
            sample_box.extend(plan.controller.noises.iter().map(|q| sample_range(&q.range)));
        }
        for _ in 0..steps * signals.pieces {
            sample_box.extend(sys.disturbances.iter().map(|d| sample_range(&d.range)));
        }
        let check_set = |s: &Set| {
            if s.constraints.iter().flat_map(|c| &c.terms).any(|t| t.0 >= ns) {
                Err(CompileError(format!("set `{}` reads a state that the system does not have", s.name)))
            } else {
                Ok(())
            }
        };
        let unsafe_sets: Vec<Set> = plan.setup.unsafe_sets.iter().map(Set::new).collect();
        let goals: Vec<Set> = plan.setup.goals.iter().map(Set::new).collect();
        let reach: Vec<(usize, Set)> = plan.setup.reach.iter().map(|r| (r.step, Set::new(&r.set))).collect();
        let reach_during: Vec<Set> = plan.setup.reach_during.iter().map(Set::new).collect();
        for s in unsafe_sets.iter().chain(&goals).chain(reach.iter().map(|r| &r.1)).chain(&reach_during) {
            check_set(s)?;
        }
        let period = mid(plan.controller.period.lo, plan.controller.period.hi);
        if !(period > 0.0 && period.is_finite()) {
            return Err(CompileError(format!("the control period {period} is not positive")));
        }
        Ok(Loop {
            states: ns,
            inputs: ni,
            params: np,
            signals,
            state_names: sys.states.iter().map(|s| s.name.clone()).collect(),
            disturbance_names: sys.disturbances.iter().map(|d| d.name.clone()).collect(),
            noise_names: plan.controller.noises.iter().map(|q| q.name.clone()).collect(),
            mode_names,
            unsafe_sets,
            goals,
            reach,
            reach_during,
            period,
            horizon_steps: plan.setup.horizon_steps,
            sample_box,
            substeps: DEFAULT_SUBSTEPS,
            regs: c.registers(),
            nets: bnets,
            ctrl,
            updates,
            flow,
            input_bounds,
            resets,
        })
    }

    /// Whether some control law assigns a state (then a record's state at a control step
    /// is the state after the planner's resets).
    pub fn resets(&self) -> bool {
        self.resets
    }

    /// A start vector's parts: initial state, parameters, signals.
    pub fn split_start<'s>(&self, start: &'s [f64]) -> (&'s [f64], &'s [f64], Signals) {
        let (initial, rest) = start.split_at(self.states.min(start.len()));
        let params = &rest[..self.signals.real_params.min(rest.len())];
        (initial, params, self.signals.of(start, &self.disturbance_names, &self.noise_names))
    }

    /// The time over which one integration holds the inputs: the period, or a piece of it
    /// when the plant has disturbances.
    fn span(&self) -> f64 {
        self.period / self.signals.pieces.max(1) as f64
    }

    /// `Some(degree)` when the flow is integrated exactly as a polynomial in time.
    pub fn poly_degree(&self) -> Option<usize> {
        match &self.flow {
            Flow::Poly { degree, .. } => Some(*degree),
            Flow::Rk4 { .. } => None,
        }
    }

    /// A short description of the integration (for output and docs).
    pub fn integration(&self) -> String {
        match &self.flow {
            Flow::Poly { degree, .. } => {
                format!(
                    "exact: the flow is polynomial in time over a period (degree {degree}); unsafe sets checked at every time"
                )
            }
            Flow::Rk4 { .. } => {
                let (m, most) = (self.substeps.max(1), self.most_substeps());
                format!(
                    "RK4 with a step size per trajectory: {m} to {most} sub-steps per period of {} s (halved where \
                     the embedded error estimate exceeds {RK_TOL:e} of the state's largest component, doubled back \
                     where it is 32 times smaller); unsafe sets checked at every sub-step",
                    self.period
                )
            }
        }
    }

    /// [`Loop::integration`] followed by the RK4 sub-steps that sampling took.
    pub fn integration_used(&self, steps: &Steps) -> String {
        let what = self.integration();
        if self.poly_degree().is_some() || steps.periods == 0 {
            return what;
        }
        format!(
            "{what}; taken: {} to {} sub-steps per period, mean {:.1}",
            steps.fewest,
            steps.most,
            steps.substeps as f64 / steps.periods as f64
        )
    }

    /// RK4 sub-steps of one period at the finest step size: [`Loop::substeps`] doubled while
    /// at most [`MAX_SUBSTEPS`] (or [`Loop::substeps`] itself when it is larger).
    pub fn most_substeps(&self) -> usize {
        let mut m = self.substeps.max(1);
        while m.saturating_mul(2) <= MAX_SUBSTEPS {
            m *= 2;
        }
        m
    }

    /// Floating-point operations of one trajectory through the whole horizon when it takes
    /// the given modes at the given trigger steps (an estimate: network multiply-adds count 2,
    /// activations and set checks are not counted, transcendentals count 1).
    pub fn flops_per_trajectory(&self) -> (usize, usize) {
        let net_cost = |p: &Prog| {
            let (f, ns) = p.cost();
            f + ns.iter().map(|n| self.nets.get(*n).map_or(0, |n| 2 * n.macs() + n.transcendentals())).sum::<usize>()
        };
        let k = self.horizon_steps;
        let (mut total, mut select) = (0, 0);
        match &self.ctrl {
            Ctrl::Single { law: (prog, _) } => total += k * net_cost(prog),
            Ctrl::Hier { select: s, trigger, modes, .. } => {
                let fires = match trigger {
                    Some(Trigger::Once) => 1,
                    Some(Trigger::Every { steps }) => k.div_ceil((*steps).max(1)),
                    Some(Trigger::OnUpdate) => 1 + self.updates.len(),
                    None => k,
                };
                select = fires * net_cost(s);
                total += select + k * modes.iter().map(|(p, _)| net_cost(p)).max().unwrap_or(0);
            }
        }
        let ns = self.states;
        total += k * match &self.flow {
            Flow::Poly { degree, a, b, .. } => net_cost(b) + 2 * a.len() * degree + 2 * ns * degree + ns,
            // At the coarsest step size: four evaluations per sub-step (the first stage is the
            // last evaluation of the sub-step before) and one at the period's start.
            Flow::Rk4 { prog } => (4 * self.substeps + 1) * net_cost(prog) + self.substeps * 20 * ns,
        };
        (total, select)
    }

    pub fn batch(&self) -> Batch {
        let deg = self.poly_degree().unwrap_or(0);
        Batch {
            regs: vec![[0.0; LANES]; self.regs],
            sub: vec![[0.0; LANES]; self.regs],
            scratch: NetScratch::default(),
            taylor: vec![[0.0; LANES]; (deg + 1) * self.states],
            rk: Rk::new(self.states),
            pt: vec![0.0; self.states],
            poly: vec![vec![0.0; self.states]; deg + 1],
            idx: Vec::with_capacity(LANES),
            status: [OFF; LANES],
            mode: [0; LANES],
            used: [0; LANES],
            violation: vec![None; LANES],
            diverged: [None; LANES],
            steps: [Steps::default(); LANES],
            rob: [f64::INFINITY; LANES],
            mask: [false; LANES],
            xlo: vec![[0.0; LANES]; self.states],
            xhi: vec![[0.0; LANES]; self.states],
        }
    }

    fn lane_state(&self, regs: &[Lane], l: usize, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = regs[i][l];
        }
    }

    /// Stops every running lane whose state has a component that is not finite or beyond
    /// [`DIVERGED_BOUND`], as diverged at time `t`.
    fn diverge_check(&self, b: &mut Batch, t: f64) {
        // First for every lane at once: `(x * 2^27) * 0` is 0 when |x| <= DIVERGED_BOUND =
        // f64::MAX / 2^27, NaN otherwise (the product overflows) or when x is not finite.
        let mut probe = [0.0; RK_CHUNK];
        for x in &b.regs[..self.states] {
            for c in (0..LANES).step_by(RK_CHUNK) {
                for l in 0..RK_CHUNK {
                    probe[l] += (x[c + l] * BOUND_SCALE) * 0.0;
                }
            }
        }
        if probe.iter().all(|p| *p == 0.0) {
            return;
        }
        for l in 0..LANES {
            if b.status[l] == RUNNING
                && b.regs[..self.states].iter().any(|x| x[l].is_nan() || x[l].abs() > DIVERGED_BOUND)
            {
                diverge(b, l, t);
            }
        }
    }

    /// Unsafe check of every running lane `l` with `check[l]`, at time `at[l]` (its state is
    /// finite); true when some lane violated.
    fn point_check(&self, b: &mut Batch, at: &[f64; LANES], check: &[bool; LANES], robustness: bool) -> bool {
        let mut hit = false;
        if robustness {
            for l in 0..LANES {
                if check[l] && b.status[l] == RUNNING {
                    self.lane_state(&b.regs, l, &mut b.pt);
                    let m = self.margin(&b.pt, at[l]);
                    b.rob[l] = b.rob[l].min(m);
                }
            }
        }
        for (k, set) in self.unsafe_sets.iter().enumerate() {
            set.outer_lanes(&b.regs, &mut b.mask);
            for l in 0..LANES {
                if b.mask[l] && check[l] && b.status[l] == RUNNING && set.active(at[l]) {
                    self.lane_state(&b.regs, l, &mut b.pt);
                    b.status[l] = VIOLATED;
                    b.violation[l] = Some(Violation { kind: Kind::Unsafe(k), at: at[l], state: b.pt.clone() });
                    hit = true;
                }
            }
        }
        for (j, set) in self.reach_during.iter().enumerate() {
            set.inner_lanes(&b.regs, &mut b.mask);
            for l in 0..LANES {
                if !b.mask[l] && check[l] && b.status[l] == RUNNING && set.active(at[l]) {
                    self.lane_state(&b.regs, l, &mut b.pt);
                    b.status[l] = VIOLATED;
                    b.violation[l] = Some(Violation { kind: Kind::ReachDuring(j), at: at[l], state: b.pt.clone() });
                    hit = true;
                }
            }
        }
        hit
    }

    /// The falsifier's margin at state `x` and time `t`: the least over the unsafe sets
    /// that count at `t` (infinite when none does).
    fn margin(&self, x: &[f64], t: f64) -> f64 {
        self.unsafe_sets.iter().filter(|s| s.active(t)).map(|s| s.margin(x)).fold(f64::INFINITY, f64::min)
    }

    /// Simulates `n <= LANES` trajectories from `starts` (`n` points of the sample box, one
    /// after another: states then parameters). Results are in `b.status`, `b.violation`,
    /// `b.used`, `b.rob`; `records`, when given, receives one record per lane.
    pub fn run(&self, b: &mut Batch, starts: &[f64], n: usize, robustness: bool, mut records: Option<&mut [Record]>) {
        let (ns, ni) = (self.states, self.inputs);
        let np = self.signals.real_params;
        let dim = self.sample_box.len();
        let n = n.min(LANES).min(starts.len() / dim.max(1));
        // Unused lanes repeat the first start so that they stay finite.
        let src = |l: usize| if l < n { l } else { 0 };
        let value = |l: usize, i: usize| starts.get(src(l) * dim + i).copied().unwrap_or(0.0);
        for l in 0..LANES {
            for i in 0..ns {
                b.regs[i][l] = value(l, i);
            }
            for p in 0..np {
                b.regs[ns + ni + p][l] = value(l, ns + p);
            }
            for i in 0..ni {
                b.regs[ns + i][l] = 0.0;
            }
            b.status[l] = if l < n { RUNNING } else { OFF };
            b.mode[l] = 0;
            b.used[l] = 0;
            b.violation[l] = None;
            b.diverged[l] = None;
            b.steps[l] = Steps::default();
            b.rob[l] = f64::INFINITY;
        }
        if let Some(r) = records.as_deref_mut() {
            // Emptied, not replaced: a batch's records are reused without reallocating.
            for r in r.iter_mut() {
                r.times.clear();
                r.states.clear();
                r.modes.clear();
            }
        }
        let h = self.period;
        // A reach obligation past the horizon extends the simulation to its step.
        let kmax = self.reach.iter().map(|r| r.0).fold(self.horizon_steps, usize::max);
        self.diverge_check(b, 0.0);
        self.point_check(b, &[0.0; LANES], &[true; LANES], robustness);
        let mut next_update = 0;
        for k in 0..=kmax {
            let t = k as f64 * h;
            for (j, (step, set)) in self.reach.iter().enumerate() {
                if *step != k {
                    continue;
                }
                set.inner_lanes(&b.regs, &mut b.mask);
                for l in 0..LANES {
                    if b.status[l] == RUNNING && !b.mask[l] {
                        self.lane_state(&b.regs, l, &mut b.pt);
                        {
                            b.status[l] = VIOLATED;
                            b.violation[l] = Some(Violation { kind: Kind::Reach(j), at: t, state: b.pt.clone() });
                        }
                    }
                }
            }
            if k == kmax {
                break;
            }
            let mut updated = false;
            while next_update < self.updates.len() && self.updates[next_update].step <= k {
                let u = &self.updates[next_update];
                next_update += 1;
                if u.step < k {
                    continue;
                }
                updated = true;
                u.prog.run(&mut b.regs, &self.nets, &mut b.scratch);
                for (r, s) in u.prog.results.iter().zip(&u.states) {
                    b.regs[*s] = b.regs[*r];
                }
            }
            if updated {
                self.diverge_check(b, t);
                self.point_check(b, &[t; LANES], &[true; LANES], robustness);
            }
            for g in &self.goals {
                g.inner_lanes(&b.regs, &mut b.mask);
                for l in 0..LANES {
                    if b.status[l] == RUNNING && b.mask[l] {
                        self.lane_state(&b.regs, l, &mut b.pt);
                        b.status[l] = DONE;
                        if let Some(r) = records.as_deref_mut().and_then(|r| r.get_mut(l)) {
                            r.times.push(t);
                            r.states.push(b.pt.clone());
                        }
                    }
                }
            }
            if !b.status.contains(&RUNNING) {
                break;
            }
            let sig = &self.signals;
            for q in 0..sig.noises {
                for l in 0..LANES {
                    b.regs[ns + ni + np + q][l] = value(l, sig.noise(k, q));
                }
            }
            self.control(b, k, updated);
            if self.resets {
                // A planner's reset may have set a discrete state: the state after it is
                // reached (the flow starts from it), so it is checked at t_k.
                self.diverge_check(b, t);
                self.point_check(b, &[t; LANES], &[true; LANES], robustness);
            }
            if let Some(recs) = records.as_deref_mut() {
                let hier = matches!(self.ctrl, Ctrl::Hier { .. });
                for (l, r) in recs.iter_mut().enumerate().take(LANES) {
                    if b.status[l] == RUNNING {
                        self.lane_state(&b.regs, l, &mut b.pt);
                        r.times.push(t);
                        r.states.push(b.pt.clone());
                        if hier {
                            r.modes.push(b.mode[l]);
                        }
                    }
                }
            }
            let sig = &self.signals;
            for p in 0..sig.pieces {
                for j in 0..sig.disturbances {
                    for l in 0..LANES {
                        b.regs[ns + sig.control_inputs + j][l] = value(l, sig.disturbance(k, p, j));
                    }
                }
                self.integrate(b, t + p as f64 * self.span(), robustness);
            }
        }
        if let Some(recs) = records {
            for (l, r) in recs.iter_mut().enumerate().take(LANES) {
                match b.status[l] {
                    RUNNING => {
                        self.lane_state(&b.regs, l, &mut b.pt);
                        r.times.push(kmax as f64 * h);
                        r.states.push(b.pt.clone());
                    }
                    VIOLATED => {
                        if let Some(v) = &b.violation[l]
                            && r.times.last() != Some(&v.at)
                        {
                            r.times.push(v.at);
                            r.states.push(v.state.clone());
                        }
                    }
                    _ => {}
                }
            }
        }
    }

    /// Mode selection (when the trigger fires) and the inputs, saturated.
    fn control(&self, b: &mut Batch, k: usize, updated: bool) {
        match &self.ctrl {
            Ctrl::Single { law: (prog, dsts) } => {
                prog.run(&mut b.regs, &self.nets, &mut b.scratch);
                for (r, d) in prog.results.iter().zip(dsts) {
                    b.regs[*d] = b.regs[*r];
                }
            }
            Ctrl::Hier { select, sel, trigger, modes } => {
                let fires = match trigger {
                    Some(Trigger::Once) => k == 0,
                    Some(Trigger::Every { steps }) => k.is_multiple_of((*steps).max(1)),
                    Some(Trigger::OnUpdate) => k == 0 || updated,
                    None => true,
                };
                if fires {
                    select.run(&mut b.regs, &self.nets, &mut b.scratch);
                    for l in 0..LANES {
                        if b.status[l] != RUNNING {
                            continue;
                        }
                        let picked = match sel {
                            Sel::Rules(rules) => rules
                                .iter()
                                .find(|(_, c)| {
                                    c.is_none_or(|c| select.results.get(c).is_some_and(|r| b.regs[*r][l] != 0.0))
                                })
                                .map(|(m, _)| *m),
                            Sel::Argmax => argmax_lane(&b.regs, &select.results, modes.len(), l),
                            Sel::Switch { nets } => {
                                let k = select.results.first().map_or(0, |r| switch_pick(b.regs[*r][l], *nets));
                                let from = (1 + k * modes.len()).min(select.results.len());
                                argmax_lane(&b.regs, &select.results[from..], modes.len(), l)
                            }
                        };
                        if let Some(m) = picked {
                            b.mode[l] = m;
                        }
                        if b.mode[l] < 64 {
                            b.used[l] |= 1 << b.mode[l];
                        }
                    }
                }
                let first = (0..LANES).find(|&l| b.status[l] == RUNNING);
                let Some(first) = first else { return };
                let m0 = b.mode[first];
                if (0..LANES).all(|l| b.status[l] != RUNNING || b.mode[l] == m0) {
                    if let Some((prog, dsts)) = modes.get(m0) {
                        prog.run(&mut b.regs, &self.nets, &mut b.scratch);
                        for (r, d) in prog.results.iter().zip(dsts) {
                            b.regs[*d] = b.regs[*r];
                        }
                    }
                } else {
                    let fixed = self.states + self.inputs + self.params;
                    for (m, (prog, dsts)) in modes.iter().enumerate() {
                        b.idx.clear();
                        b.idx.extend((0..LANES).filter(|&l| b.status[l] == RUNNING && b.mode[l] == m));
                        if b.idx.is_empty() {
                            continue;
                        }
                        for s in 0..fixed {
                            for (d, &l) in b.idx.iter().enumerate() {
                                b.sub[s][d] = b.regs[s][l];
                            }
                        }
                        prog.run(&mut b.sub, &self.nets, &mut b.scratch);
                        for (r, dst) in prog.results.iter().zip(dsts) {
                            for (d, &l) in b.idx.iter().enumerate() {
                                b.regs[*dst][l] = b.sub[*r][d];
                            }
                        }
                    }
                }
            }
        }
        for (i, &(lo, hi)) in self.input_bounds.iter().enumerate() {
            let u = &mut b.regs[self.states + i];
            for v in u.iter_mut() {
                *v = v.max(lo).min(hi);
            }
        }
    }

    /// Advances every lane by one period from time `t`, checking the unsafe sets.
    fn integrate(&self, b: &mut Batch, t: f64, robustness: bool) {
        let ns = self.states;
        let h = self.span();
        match &self.flow {
            Flow::Poly { degree, a, b: bprog, b_states } => {
                let deg = *degree;
                bprog.run(&mut b.regs, &self.nets, &mut b.scratch);
                for i in 0..ns {
                    b.taylor[i] = b.regs[i];
                    b.taylor[ns + i] = [0.0; LANES];
                }
                for (r, s) in bprog.results.iter().zip(b_states) {
                    b.taylor[ns + s] = b.regs[*r];
                }
                for k in 0..deg {
                    let f = 1.0 / (k + 1) as f64;
                    if k > 0 {
                        for i in 0..ns {
                            b.taylor[(k + 1) * ns + i] = [0.0; LANES];
                        }
                    }
                    for &(i, j, c) in a {
                        let src = b.taylor[k * ns + j];
                        let d = &mut b.taylor[(k + 1) * ns + i];
                        let cf = if k == 0 { c } else { c * f };
                        for l in 0..LANES {
                            d[l] += cf * src[l];
                        }
                    }
                }
                if !self.unsafe_sets.is_empty() || !self.reach_during.is_empty() {
                    self.poly_check(b, t, deg, robustness);
                }
                for i in 0..ns {
                    let mut acc = b.taylor[deg * ns + i];
                    for k in (0..deg).rev() {
                        let c = &b.taylor[k * ns + i];
                        for l in 0..LANES {
                            acc[l] = acc[l] * h + c[l];
                        }
                    }
                    b.regs[i] = acc;
                }
                self.diverge_check(b, t + h);
            }
            Flow::Rk4 { prog } => self.rk4_period(b, prog, t, robustness),
        }
    }

    /// One period of RK4 from time `t` with a step size per lane: every running lane
    /// starts the period with sub-steps of `h / substeps` (level 0); a sub-step whose
    /// embedded error estimate exceeds [`RK_TOL`] (relative to the state's largest
    /// component), or whose end state is not finite, is rejected and taken again at half
    /// the size (one level finer, at most [`Loop::most_substeps`] per period); an accepted
    /// sub-step whose estimate is below `RK_TOL / 32` lets the next one be twice as long
    /// (one level coarser) when the time is a multiple of it. At the finest level, a
    /// sub-step in error beyond [`RK_GIVE_UP`] stops the lane as diverged. All the lanes run
    /// the same instructions, but a lane's sub-steps, and so its bits, depend on its own
    /// values only: a lane that is done with the period, or rejected a sub-step, keeps its
    /// state. While no lane has rejected a sub-step (the common case), the lanes share one
    /// step count and the bookkeeping is done once for all.
    fn rk4_period(&self, b: &mut Batch, prog: &Prog, t: f64, robustness: bool) {
        let ns = self.states;
        let m0 = self.substeps.max(1);
        let most = self.most_substeps();
        let finest = (most.trailing_zeros() - m0.trailing_zeros()) as usize;
        // Per level: the sub-step, its length in ticks (finest sub-steps), and the factor
        // that turns the state's scale into the bound on |k4 - k5|.
        let mut dts = [0.0; usize::BITS as usize];
        let mut units = [0u64; usize::BITS as usize];
        let mut facs = [0.0; usize::BITS as usize];
        for j in 0..=finest {
            dts[j] = self.span() / (m0 << j) as f64;
            units[j] = 1 << (finest - j);
            facs[j] = 6.0 * if j == finest { RK_GIVE_UP } else { RK_TOL } / dts[j];
        }
        let (most, tick) = (most as u64, self.span() / most as f64);
        let started: [bool; LANES] = std::array::from_fn(|l| b.status[l] == RUNNING);
        // Shared by all the lanes while `uniform`.
        let mut uniform = true;
        let (mut ticks_all, mut taken_all) = (0u64, 0u64);
        let mut level = [0usize; LANES];
        let mut ticks = [0u64; LANES];
        let mut taken = [0u64; LANES];
        let mut dt = [dts[0]; LANES];
        // `dt / 6`, divided once per change of level.
        let mut dt6 = [dts[0] / 6.0; LANES];
        let mut fac = [facs[0]; LANES];
        let mut at = [t; LANES];
        let mut adv = [false; LANES];
        let (mut good, mut small) = ([false; LANES], [false; LANES]);
        // Taken out of the batch for the period (no allocation), so that both can be borrowed.
        let mut rk = std::mem::take(&mut b.rk);
        prog.run(&mut b.regs, &self.nets, &mut b.scratch);
        for (i, r) in prog.results.iter().enumerate().take(ns) {
            rk.k1[i] = b.regs[*r];
        }
        // Result registers are temporaries of their own, above the states
        // (`Compiler::program`): `temps[res[i] - ns]` once the states are split off.
        let res = &prog.results[..ns];
        let mut running = started.contains(&true);
        while running {
            for i in 0..ns {
                let (x, xs, k) = (&mut b.regs[i], &mut rk.x0[i], &rk.k1[i]);
                for l in 0..LANES {
                    xs[l] = x[l];
                    x[l] = xs[l] + 0.5 * dt[l] * k[l];
                }
            }
            for stage in 0..3 {
                prog.run(&mut b.regs, &self.nets, &mut b.scratch);
                let (x, temps) = b.regs.split_at_mut(ns);
                for i in 0..ns {
                    let (k, a, xs, x) = (&temps[res[i] - ns], &mut rk.acc[i], &rk.x0[i], &mut x[i]);
                    match stage {
                        0 => {
                            let k1 = &rk.k1[i];
                            for l in 0..LANES {
                                a[l] = k1[l] + 2.0 * k[l];
                                x[l] = xs[l] + 0.5 * dt[l] * k[l];
                            }
                        }
                        1 => {
                            for l in 0..LANES {
                                a[l] += 2.0 * k[l];
                                x[l] = xs[l] + dt[l] * k[l];
                            }
                        }
                        _ => {
                            rk.k4[i] = *k;
                            for l in 0..LANES {
                                a[l] += k[l];
                                x[l] = xs[l] + dt6[l] * a[l];
                            }
                        }
                    }
                }
            }
            // f at the end: the error estimate dt/6 |k4 - k5|, and the next first stage.
            prog.run(&mut b.regs, &self.nets, &mut b.scratch);
            // Per lane, `good`: the largest |k4 - k5| is at most `fac` (of the lane's level)
            // times the scale, the largest magnitude of the state before or after, at least
            // the smallest normal number (the rounding of subnormal states must not ask for
            // sub-steps), and every end state and difference is finite; `small`: the
            // largest |k4 - k5| is 32 times below that bound. Lanes in chunks whose sums stay
            // in registers; comparisons are false for NaN.
            let (x, temps) = b.regs.split_at_mut(ns);
            for c in (0..LANES).step_by(RK_CHUNK) {
                let mut scale = [f64::MIN_POSITIVE; RK_CHUNK];
                let mut err = [0.0; RK_CHUNK];
                let mut probe = [0.0; RK_CHUNK];
                for i in 0..ns {
                    let (x, xs) = (&x[i][c..c + RK_CHUNK], &rk.x0[i][c..c + RK_CHUNK]);
                    let (k4, k5) = (&rk.k4[i][c..c + RK_CHUNK], &temps[res[i] - ns][c..c + RK_CHUNK]);
                    for l in 0..RK_CHUNK {
                        scale[l] = fmax(scale[l], fmax(xs[l].abs(), x[l].abs()));
                        let d = (k4[l] - k5[l]).abs();
                        err[l] = fmax(err[l], d);
                        probe[l] += (x[l] + d) * 0.0;
                    }
                }
                for l in 0..RK_CHUNK {
                    let lim = scale[l] * fac[c + l];
                    good[c + l] = (probe[l] == 0.0) & (scale[l] <= DIVERGED_BOUND) & (err[l] <= lim);
                    small[c + l] = err[l] <= lim * (1.0 / 32.0);
                }
            }
            let run: [bool; LANES] = std::array::from_fn(|l| b.status[l] == RUNNING);
            if uniform {
                let mut bad = false;
                for l in 0..LANES {
                    bad |= run[l] & !good[l];
                }
                if !bad {
                    ticks_all += units[0];
                    taken_all += 1;
                    at = [t + ticks_all as f64 * tick; LANES];
                    for i in 0..ns {
                        rk.k1[i] = temps[res[i] - ns];
                    }
                    if self.point_check(b, &at, &run, robustness) {
                        for l in 0..LANES {
                            if run[l] && b.status[l] != RUNNING {
                                taken[l] = taken_all;
                            }
                        }
                    }
                    running = ticks_all < most && b.status.contains(&RUNNING);
                    continue;
                }
                // From here on, every lane keeps its own count.
                uniform = false;
                for l in 0..LANES {
                    if run[l] {
                        ticks[l] = ticks_all;
                        taken[l] = taken_all;
                    }
                }
            }
            // Some running lane did not advance: it keeps its state and first stage.
            let mut keep = false;
            running = false;
            for l in 0..LANES {
                adv[l] = false;
                if !run[l] {
                    continue;
                }
                if ticks[l] == most {
                    keep = true;
                    continue;
                }
                let j = level[l];
                if good[l] {
                    adv[l] = true;
                    ticks[l] += units[j];
                    taken[l] += 1;
                    at[l] = t + ticks[l] as f64 * tick;
                    if j > 0 && small[l] && ticks[l].is_multiple_of(2 * units[j]) {
                        level[l] = j - 1;
                    }
                } else {
                    keep = true;
                    if j < finest {
                        level[l] = j + 1;
                    } else {
                        taken[l] += 1;
                        // As `diverge` (field by field: the registers are borrowed).
                        b.status[l] = DIVERGED;
                        b.diverged[l] = Some(t + (ticks[l] + units[j]) as f64 * tick);
                        b.rob[l] = f64::INFINITY;
                        continue;
                    }
                }
                dt[l] = dts[level[l]];
                dt6[l] = dt[l] / 6.0;
                fac[l] = facs[level[l]];
                running |= ticks[l] < most;
            }
            for i in 0..ns {
                let (k5, k1) = (&temps[res[i] - ns], &mut rk.k1[i]);
                if keep {
                    let (xs, x) = (&rk.x0[i], &mut x[i]);
                    for l in 0..LANES {
                        x[l] = if adv[l] { x[l] } else { xs[l] };
                        k1[l] = if adv[l] { k5[l] } else { k1[l] };
                    }
                } else {
                    *k1 = *k5;
                }
            }
            self.point_check(b, &at, &adv, robustness);
            running &= b.status.contains(&RUNNING);
        }
        b.rk = rk;
        for l in 0..LANES {
            if started[l] {
                if uniform && b.status[l] == RUNNING {
                    taken[l] = taken_all;
                }
                b.steps[l].add(taken[l]);
            }
        }
    }

    /// Continuous-time unsafe check over `[t, t + h]` of polynomial trajectories.
    fn poly_check(&self, b: &mut Batch, t: f64, deg: usize, robustness: bool) {
        let ns = self.states;
        let h = self.span();
        if robustness {
            for l in 0..LANES {
                if b.status[l] != RUNNING {
                    continue;
                }
                for j in 1..=4 {
                    let tau = h * j as f64 / 4.0;
                    for i in 0..ns {
                        let mut acc = 0.0;
                        for k in (0..=deg).rev() {
                            acc = acc * tau + b.taylor[k * ns + i][l];
                        }
                        b.pt[i] = acc;
                    }
                    let m = self.margin(&b.pt, t + tau);
                    b.rob[l] = b.rob[l].min(m);
                }
            }
        }
        // An enclosure of every state over the period from its Taylor coefficients
        // (t >= 0: each term a_k t^k lies between 0 and a_k h^k).
        for i in 0..ns {
            let (mut lo, mut hi) = (b.taylor[i], b.taylor[i]);
            let mut hk = 1.0;
            for k in 1..=deg {
                hk *= h;
                let a = &b.taylor[k * ns + i];
                for l in 0..LANES {
                    let v = a[l] * hk;
                    // Plain compares (no NaN handling): one instruction each.
                    lo[l] += if v < 0.0 { v } else { 0.0 };
                    hi[l] += if v > 0.0 { v } else { 0.0 };
                }
            }
            b.xlo[i] = lo;
            b.xhi[i] = hi;
        }
        // Unsafe sets (outer reading) and `reach ... during` targets (left: outside the
        // inner reading), each over the part of the period in its window.
        let sets = self.unsafe_sets.iter().enumerate().map(|(i, s)| (s, Kind::Unsafe(i)));
        let sets = sets.chain(self.reach_during.iter().enumerate().map(|(j, s)| (s, Kind::ReachDuring(j))));
        for (set, kind) in sets {
            let Some(span) = set.active_span(t, h) else { continue };
            let entering = matches!(kind, Kind::Unsafe(_));
            if entering {
                set.maybe_lanes(&b.xlo, &b.xhi, &mut b.mask);
            } else {
                b.mask = [true; LANES];
            }
            for l in 0..LANES {
                if !b.mask[l] || b.status[l] != RUNNING {
                    continue;
                }
                for k in 0..=deg {
                    for i in 0..ns {
                        b.poly[k][i] = b.taylor[k * ns + i][l];
                    }
                }
                let times = if entering { poly_times(set, &b.poly, h) } else { poly_exit_times(set, &b.poly, h) };
                let times = super::sets::intersect(&times, &[span]);
                let Some(&(a, z)) = times.first() else { continue };
                let poly = &b.poly[..=deg];
                let at = |tau: f64| -> Vec<f64> {
                    (0..ns).map(|i| poly.iter().rev().fold(0.0, |acc, c| acc * tau + c[i])).collect()
                };
                let violated = |tau: f64, pt: &[f64]| {
                    (if entering { set.outer_contains(pt) } else { !set.inner_contains(pt) }) && set.active(t + tau)
                };
                let mut found = None;
                for tau in [a + 0.5 * (z - a), a, z] {
                    let pt = at(tau);
                    if !pt.iter().all(|v| v.abs() <= DIVERGED_BOUND) {
                        found = Some(Err(tau));
                        break;
                    }
                    if violated(tau, &pt) {
                        let e = entry(a, tau, |s| violated(s, &at(s)));
                        // Reported a little past the entry, so that a simulator rounding
                        // otherwise finds the state in the set too.
                        let past = e + (z - e) * PAST_ENTRY;
                        let e = if past > e && past <= tau && violated(past, &at(past)) { past } else { e };
                        found = Some(Ok(e));
                        break;
                    }
                }
                match found {
                    Some(Err(tau)) => diverge(b, l, t + tau),
                    Some(Ok(tau)) => {
                        b.status[l] = VIOLATED;
                        b.violation[l] = Some(Violation { kind, at: t + tau, state: at(tau) });
                    }
                    None => {}
                }
            }
        }
    }
}

/// How far past the entry a violation is reported, as a fraction of the rest of its
/// interval: far above rounding, far below anything a user reads.
const PAST_ENTRY: f64 = 1.0 / 1_048_576.0;

/// The earliest time in `[a, hit]` at which `violated` holds, to the last bits: `hit` is
/// a confirmed point of a violation interval that starts at `a` (an exact root, where
/// rounding may not confirm it), so bisection between them finds where the trajectory
/// enters (the report's `at`: the entry time, not a point inside the interval).
fn entry(a: f64, hit: f64, violated: impl Fn(f64) -> bool) -> f64 {
    if violated(a) {
        return a;
    }
    let (mut lo, mut hi) = (a, hit);
    for _ in 0..64 {
        let mid = lo + 0.5 * (hi - lo);
        if mid <= lo || mid >= hi {
            break;
        }
        if violated(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Lanes whose error sums the RK4 step-size control keeps in registers together.
const RK_CHUNK: usize = 8;

/// RK4 work space of a batch, a register per state each.
#[derive(Debug, Clone, Default)]
struct Rk {
    /// The sub-step's start.
    x0: Vec<Lane>,
    /// The sum of the stages, `k1 + 2 k2 + 2 k3 + k4`.
    acc: Vec<Lane>,
    /// The first stage (`f` at the sub-step's start).
    k1: Vec<Lane>,
    k4: Vec<Lane>,
}

impl Rk {
    fn new(ns: usize) -> Rk {
        let v = vec![[0.0; LANES]; ns];
        Rk { x0: v.clone(), acc: v.clone(), k1: v.clone(), k4: v }
    }
}

/// Stops lane `l` as diverged at time `t`.
fn diverge(b: &mut Batch, l: usize, t: f64) {
    b.status[l] = DIVERGED;
    b.diverged[l] = Some(t);
    b.rob[l] = f64::INFINITY;
}

/// One control law: the inputs' expressions, then the resets', each result written to its
/// input's register (after the states) or its state's register.
fn law(c: &mut Compiler, assign: &[Assignment], reset: &[Reset], ns: usize, ni: usize) -> Result<Law, CompileError> {
    if assign.iter().any(|a| a.input >= ni) || reset.iter().any(|r| r.state >= ns) {
        return Err(CompileError("an assignment names a variable that the system does not have".into()));
    }
    let exprs: Vec<&Expr> = assign.iter().map(|a| &a.value).chain(reset.iter().map(|r| &r.value)).collect();
    let dsts = assign.iter().map(|a| ns + a.input).chain(reset.iter().map(|r| r.state)).collect();
    Ok((c.program(&exprs, &[])?, dsts))
}

/// The first of the largest of `n` results in lane `l`.
fn argmax_lane(regs: &[Lane], results: &[usize], n: usize, l: usize) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (m, r) in results.iter().enumerate().take(n) {
        let v = regs[*r][l];
        if best.is_none_or(|(_, bv)| v > bv) {
            best = Some((m, v));
        }
    }
    best.map(|(m, _)| m)
}

fn compile_flow(c: &mut Compiler, flow: &[Expr], ns: usize) -> Result<Flow, CompileError> {
    if flow.len() != ns {
        return Err(CompileError(format!("the system has {ns} states and {} flow equations", flow.len())));
    }
    let aff: Option<Vec<Affine>> = flow.iter().map(affine).collect();
    if let Some(aff) = aff {
        let mut a: Vec<(usize, usize, f64)> = Vec::new();
        for (i, f) in aff.iter().enumerate() {
            for &(j, cij) in &f.lin {
                match a.iter_mut().find(|e| e.0 == i && e.1 == j) {
                    Some(e) => e.2 += cij,
                    None => a.push((i, j, cij)),
                }
            }
        }
        a.retain(|e| e.2 != 0.0 && e.2.is_finite());
        if a.iter().any(|e| e.1 >= ns) {
            return Err(CompileError("a flow reads a state that the system does not have".into()));
        }
        if let Some(chain) = longest_chain(ns, &a) {
            let mut exprs = Vec::new();
            let mut b_states = Vec::new();
            for (i, f) in aff.iter().enumerate() {
                if let Some(e) = sum_expr(&f.rest) {
                    exprs.push(e);
                    b_states.push(i);
                }
            }
            let refs: Vec<&Expr> = exprs.iter().collect();
            let b = c.program(&refs, &[])?;
            return Ok(Flow::Poly { degree: chain + 1, a, b, b_states });
        }
    }
    let refs: Vec<&Expr> = flow.iter().collect();
    Ok(Flow::Rk4 { prog: c.program(&refs, &[])? })
}
