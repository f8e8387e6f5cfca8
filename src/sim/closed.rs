//! The closed loop of one plan, compiled once, and its batched simulation: [`LANES`]
//! trajectories advance together, step by step, through the same programs.
// Lane loops index several structure-of-arrays registers by the same lane on purpose.
#![allow(clippy::needless_range_loop)]

use super::prog::{BatchNet, CompileError, Compiler, LANES, Lane, NetScratch, Prog, mid, state_free};
use super::sets::{Set, poly_times};
use crate::check::model::{Assignment, BehaviorSource, BinOp, Control, Expr, Reset, Selection, Trigger, switch_pick};
use crate::plan::ReachPlan;

/// Default RK4 sub-steps per control period for flows that are not polynomial in time.
pub const DEFAULT_SUBSTEPS: usize = 20;

/// How the flow is integrated over one control period.
#[derive(Debug, Clone)]
enum Flow {
    /// `x' = A x + b` with `A` constant and nilpotent (acyclic dependencies) and `b` constant
    /// over the period: `x(t)` is a polynomial of degree `degree` in `t`, computed exactly
    /// (up to rounding) from its Taylor coefficients.
    Poly { degree: usize, a: Vec<(usize, usize, f64)>, b: Prog, b_states: Vec<usize> },
    /// Classical RK4 with a fixed number of sub-steps; `prog.results[i]` is `der x_i`.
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

/// A trajectory recorded at the control steps (state after the step's updates), its last
/// state, and the violation point if any.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub times: Vec<f64>,
    pub states: Vec<Vec<f64>>,
    /// Mode index in force during each recorded step (empty for a single planner).
    pub modes: Vec<usize>,
}

/// A compiled closed loop.
#[derive(Debug, Clone)]
pub struct Loop {
    pub states: usize,
    pub inputs: usize,
    pub params: usize,
    pub state_names: Vec<String>,
    pub mode_names: Vec<String>,
    pub unsafe_sets: Vec<Set>,
    pub goals: Vec<Set>,
    pub reach: Vec<(usize, Set)>,
    pub period: f64,
    pub horizon_steps: usize,
    /// Initial box then parameter ranges: the sampled box.
    pub sample_box: Vec<(f64, f64)>,
    /// RK4 sub-steps per period (used only when the flow is not polynomial in time).
    pub substeps: usize,
    regs: usize,
    nets: Vec<BatchNet>,
    ctrl: Ctrl,
    updates: Vec<Update>,
    flow: Flow,
    input_bounds: Vec<(f64, f64)>,
}

/// Per-thread working memory of a batch (allocated once, reused for every batch).
#[derive(Debug, Clone)]
pub struct Batch {
    regs: Vec<Lane>,
    sub: Vec<Lane>,
    scratch: NetScratch,
    taylor: Vec<Lane>,
    rk: Vec<Lane>,
    pt: Vec<f64>,
    poly: Vec<Vec<f64>>,
    idx: Vec<usize>,
    pub status: [u8; LANES],
    pub mode: [usize; LANES],
    /// Bit m set: mode m was selected at least once (modes beyond 64 are not tracked).
    pub used: [u64; LANES],
    pub violation: Vec<Option<Violation>>,
    /// Smallest margin to an unsafe set seen (only with `robustness`).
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
        let sys = &plan.system;
        let (ns, ni, np) = (sys.states.len(), sys.inputs.len(), sys.params.len());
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
                if let Sel::Rules(list) = &sel {
                    if let Some((m, _)) = list.iter().find(|(m, _)| *m >= modes.len()) {
                        return Err(CompileError(format!("a rule names mode {m}, the planner has {}", modes.len())));
                    }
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
        for s in unsafe_sets.iter().chain(&goals).chain(reach.iter().map(|r| &r.1)) {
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
            state_names: sys.states.iter().map(|s| s.name.clone()).collect(),
            mode_names,
            unsafe_sets,
            goals,
            reach,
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
        })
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
            Flow::Rk4 { .. } => format!(
                "RK4, {} sub-steps per period of {} s; unsafe sets checked at every sub-step (resolution {} s)",
                self.substeps,
                self.period,
                self.period / self.substeps as f64
            ),
        }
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
            Flow::Rk4 { prog } => self.substeps * (4 * net_cost(prog) + 12 * ns),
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
            rk: vec![[0.0; LANES]; 2 * self.states],
            pt: vec![0.0; self.states],
            poly: vec![vec![0.0; self.states]; deg + 1],
            idx: Vec::with_capacity(LANES),
            status: [OFF; LANES],
            mode: [0; LANES],
            used: [0; LANES],
            violation: vec![None; LANES],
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

    /// Unsafe check of every running lane at one time point.
    fn point_check(&self, b: &mut Batch, t: f64, robustness: bool) {
        if robustness {
            for l in 0..LANES {
                if b.status[l] == RUNNING {
                    self.lane_state(&b.regs, l, &mut b.pt);
                    let m = self.unsafe_sets.iter().map(|s| s.margin(&b.pt)).fold(f64::INFINITY, f64::min);
                    b.rob[l] = b.rob[l].min(m);
                }
            }
        }
        for (k, set) in self.unsafe_sets.iter().enumerate() {
            set.outer_lanes(&b.regs, &mut b.mask);
            for l in 0..LANES {
                if b.mask[l] && b.status[l] == RUNNING {
                    self.lane_state(&b.regs, l, &mut b.pt);
                    b.status[l] = VIOLATED;
                    b.violation[l] = Some(Violation { kind: Kind::Unsafe(k), at: t, state: b.pt.clone() });
                }
            }
        }
    }

    /// Simulates `n <= LANES` trajectories from `starts` (`n` points of the sample box, one
    /// after another: states then parameters). Results are in `b.status`, `b.violation`,
    /// `b.used`, `b.rob`; `records`, when given, receives one record per lane.
    pub fn run(&self, b: &mut Batch, starts: &[f64], n: usize, robustness: bool, mut records: Option<&mut [Record]>) {
        let (ns, ni, np) = (self.states, self.inputs, self.params);
        let dim = ns + np;
        let n = n.min(LANES).min(starts.len() / dim.max(1));
        for l in 0..LANES {
            // Unused lanes repeat the first start so that they stay finite.
            let src = if l < n { l } else { 0 };
            for i in 0..ns {
                b.regs[i][l] = starts.get(src * dim + i).copied().unwrap_or(0.0);
            }
            for p in 0..np {
                b.regs[ns + ni + p][l] = starts.get(src * dim + ns + p).copied().unwrap_or(0.0);
            }
            for i in 0..ni {
                b.regs[ns + i][l] = 0.0;
            }
            b.status[l] = if l < n { RUNNING } else { OFF };
            b.mode[l] = 0;
            b.used[l] = 0;
            b.violation[l] = None;
            b.rob[l] = f64::INFINITY;
        }
        if let Some(r) = records.as_deref_mut() {
            r.iter_mut().for_each(|r| *r = Record::default());
        }
        let h = self.period;
        // A reach obligation past the horizon extends the simulation to its step.
        let kmax = self.reach.iter().map(|r| r.0).fold(self.horizon_steps, usize::max);
        self.point_check(b, 0.0, robustness);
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
                self.point_check(b, t, robustness);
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
            self.control(b, k, updated);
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
            self.integrate(b, t, robustness);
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
                        if let Some(v) = &b.violation[l] {
                            if r.times.last() != Some(&v.at) {
                                r.times.push(v.at);
                                r.states.push(v.state.clone());
                            }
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
        let h = self.period;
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
                if !self.unsafe_sets.is_empty() {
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
            }
            Flow::Rk4 { prog } => {
                let m = self.substeps.max(1);
                let dt = h / m as f64;
                for s in 0..m {
                    for i in 0..ns {
                        b.rk[i] = b.regs[i];
                        b.rk[ns + i] = [0.0; LANES];
                    }
                    for (stage, (wk, ck)) in [(1.0, 0.5), (2.0, 0.5), (2.0, 1.0), (1.0, 0.0)].into_iter().enumerate() {
                        prog.run(&mut b.regs, &self.nets, &mut b.scratch);
                        for (i, r) in prog.results.iter().enumerate().take(ns) {
                            let kv = b.regs[*r];
                            let acc = &mut b.rk[ns + i];
                            for l in 0..LANES {
                                acc[l] += wk * kv[l];
                            }
                            if stage < 3 {
                                let x0 = b.rk[i];
                                let x = &mut b.regs[i];
                                for l in 0..LANES {
                                    x[l] = x0[l] + ck * dt * kv[l];
                                }
                            }
                        }
                    }
                    for i in 0..ns {
                        let (x0, acc) = (b.rk[i], b.rk[ns + i]);
                        let x = &mut b.regs[i];
                        for l in 0..LANES {
                            x[l] = x0[l] + dt / 6.0 * acc[l];
                        }
                    }
                    self.point_check(b, t + (s + 1) as f64 * dt, robustness);
                }
            }
        }
    }

    /// Continuous-time unsafe check over `[t, t + h]` of polynomial trajectories.
    fn poly_check(&self, b: &mut Batch, t: f64, deg: usize, robustness: bool) {
        let ns = self.states;
        let h = self.period;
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
                    let m = self.unsafe_sets.iter().map(|s| s.margin(&b.pt)).fold(f64::INFINITY, f64::min);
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
        for (si, set) in self.unsafe_sets.iter().enumerate() {
            set.maybe_lanes(&b.xlo, &b.xhi, &mut b.mask);
            for l in 0..LANES {
                if !b.mask[l] || b.status[l] != RUNNING {
                    continue;
                }
                for k in 0..=deg {
                    for i in 0..ns {
                        b.poly[k][i] = b.taylor[k * ns + i][l];
                    }
                }
                let times = poly_times(set, &b.poly, h);
                let Some(&(a, z)) = times.first() else { continue };
                for tau in [a + 0.5 * (z - a), a, z] {
                    for i in 0..ns {
                        let mut acc = 0.0;
                        for k in (0..=deg).rev() {
                            acc = acc * tau + b.poly[k][i];
                        }
                        b.pt[i] = acc;
                    }
                    if set.outer_contains(&b.pt) {
                        b.status[l] = VIOLATED;
                        b.violation[l] = Some(Violation { kind: Kind::Unsafe(si), at: t + tau, state: b.pt.clone() });
                        break;
                    }
                }
            }
        }
    }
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
