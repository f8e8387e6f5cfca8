//! The reachability engine: executes a `ReachPlan` soundly and answers SAFE, UNSAFE or
//! UNKNOWN with evidence (`docs/engine.md`).
//!
//! Architecture Invariant: SAFE is answered only when every cell of every branch was
//! advanced over the whole horizon with sound enclosures (from `crate::numeric` and
//! `crate::nn::bounds`) that provably avoid every unsafe set on every sub-step and meet
//! every reach obligation; UNSAFE only with a counterexample that plain simulation
//! (`crate::sim`) proposes and the validated replay (`replay.rs`) proves, from a start
//! provably inside the initial set. Everything else is UNKNOWN, with where and why.

#![deny(clippy::unwrap_used, clippy::expect_used)]

pub mod cell;
pub mod lower;
pub mod methods;
pub mod params;
pub mod partition;
pub mod replay;
pub mod sets;
pub mod shard;
#[cfg(test)]
mod tests;

use crate::check::model::Partition;
use crate::nn::Network;
use crate::nn::bounds::Method;
use crate::numeric::taylor::monomial_count;
use crate::numeric::{self, FlowSettings, Interval};
use crate::plan::ReachPlan;
// Human text rounds its numbers (`numeric::show`); the JSON keeps them exact.
use crate::numeric::show as num;
use crate::sim::{Budget, Counterexample, Loop, Proof, Search, falsify_loop};
use std::collections::BTreeMap;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;

/// Default falsification samples before the analysis (`samples` in a verify block) ...
pub const DEFAULT_SAMPLES: u64 = 4096;
/// ... for horizons up to this many control steps; a longer horizon gets proportionally
/// fewer (never fewer than [`MIN_DEFAULT_SAMPLES`]), so that falsification costs in
/// proportion to the analysis rather than to the horizon times 4096.
pub const DEFAULT_SAMPLES_STEPS: u64 = 1000;
pub const MIN_DEFAULT_SAMPLES: u64 = 256;
/// Truncation order a cell's Taylor models start at.
pub const DEFAULT_ORDER: u32 = 4;
/// The order a cell whose enclosure fails at [`DEFAULT_ORDER`] is retried at before it is
/// split (and the validated replay's). Order 5 costs several times order 4 (a product of
/// 12-variable models has 6188 monomials against 1820), while most cells need only 4.
pub const RAISED_ORDER: u32 = 5;
/// The raised order is a rung only where a model in the states and time holds at most
/// this many monomials at it (128 KiB of 32-byte terms): beyond, a network's layers of
/// such models are what fills the memory. QUAD's 12 states give 8,568 at order 5 (2,380 at 4):
/// with the rung its full block reached step 7 of 50 in 120 s at 85 MB, without it
/// it is SAFE at 43 MB (`docs/performance.md`). Of the other benchmarks only Airplane
/// (12 states, falsified by sampling before any cell runs) is past it.
pub const MAX_RAISED_MONOMIALS: usize = 4096;
/// Default network over-approximation (`method` in a verify block).
pub const DEFAULT_METHOD: Method = Method::Taylor { order: 4 };

/// Why a cell could not be advanced.
#[derive(Debug, Clone, PartialEq)]
pub enum Why {
    /// The enclosure of a sub-step may meet the unsafe set.
    UnsafeMet { set: String, time: Interval },
    /// The enclosure at the obligation's time (at its step: `None`; in its `during`
    /// window: the times of the enclosure) is not provably inside its set.
    ReachNotProven { set: String, time: Option<Interval> },
    /// The enclosure may meet the avoided set of the expected window inside its range.
    WindowMet { window: String, lo: f64, hi: f64, time: Interval },
    /// The validated integrator gave up (remainder too wide or not verified).
    Flow(String),
    /// A network could not be over-approximated.
    Network(String),
    /// An expression could not be modelled (division by a range holding zero, ...).
    Expression(String),
    /// The plan uses something the engine does not handle.
    Unsupported(String),
    /// The time limit was reached.
    TimeLimit,
    /// The run was interrupted ([`Options::interrupt`], Ctrl-C).
    Interrupted,
    /// A limit of the analysis was reached (cells, branches).
    Budget(String),
    /// The enclosure of `state` at a control step is `width` wide, more than
    /// [`SPREAD_FACTOR`] times the `spread` of sampled trajectories there.
    Diverged { state: String, width: f64, spread: f64 },
}

impl Why {
    /// Whether a smaller cell may succeed.
    pub fn splits(&self) -> bool {
        !matches!(self, Why::Unsupported(_) | Why::TimeLimit | Why::Interrupted | Why::Budget(_))
    }
}

impl fmt::Display for Why {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Why::UnsafeMet { set, time } => {
                write!(f, "the enclosure may meet unsafe set `{set}` {}", num::during(time.lo(), time.hi()))
            }
            Why::WindowMet { window, lo, hi, time } => write!(
                f,
                "the enclosure may meet the avoided set of window `{window}` with its state in [{}, {}] {}, \
                 so the expected window cannot be certified",
                // The expected range, as the user wrote it.
                num::written(*lo),
                num::written(*hi),
                num::during(time.lo(), time.hi())
            ),
            Why::ReachNotProven { set, time } => {
                write!(f, "the enclosure is not provably inside reach target `{set}`")?;
                match time {
                    Some(t) => write!(f, " {}", num::during(t.lo(), t.hi())),
                    None => Ok(()),
                }
            }
            Why::Flow(e) => write!(f, "the flowpipe failed: {e}"),
            Why::Network(e) => write!(f, "a network could not be over-approximated: {e}"),
            Why::Expression(e) => write!(f, "an expression could not be modelled: {e}"),
            Why::Unsupported(e) => write!(f, "not supported by the engine: {e}"),
            Why::TimeLimit => write!(f, "the time limit was reached"),
            Why::Interrupted => write!(f, "interrupted"),
            Why::Budget(e) => write!(f, "a limit of the analysis was reached: {e}"),
            Why::Diverged { state, width, spread } => write!(
                f,
                "the enclosure diverged: `{state}` is {} wide, more than {SPREAD_FACTOR} times the {} that \
                 {SPREAD_SAMPLES} sampled trajectories spread over",
                num::value(*width),
                num::value(*spread)
            ),
        }
    }
}

/// The integrator's error in words, its times rounded (`numeric` prints every digit).
pub fn flow_words(e: &numeric::FlowError) -> String {
    match e {
        numeric::FlowError::TooManySegments { at, limit } => {
            format!("more than {limit} sub-steps needed (stopped at t = {} s into the step)", num::value(*at))
        }
        numeric::FlowError::NotVerified { at, step } => format!(
            "remainder not verified at t = {} s into the step with sub-step {} s",
            num::value(*at),
            num::value(*step)
        ),
        other => other.to_string(),
    }
}

/// Counts for the report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Cell runs (every retry after a split counts).
    pub cells: usize,
    pub splits: usize,
}

/// Live counters for a progress display (read from another thread).
#[derive(Debug, Default)]
pub struct Progress {
    /// Cell runs finished (every retry after a split counts).
    pub cells: AtomicUsize,
    /// The furthest control step a cell run has reached (or failed at).
    pub step: AtomicUsize,
    /// Cells of the current wave still running, and of the next waves already queued.
    pub pending: AtomicUsize,
    pub splits: AtomicUsize,
}

/// Options of one run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options<'a> {
    /// Wall-clock limit (overrides the block's `time limit`).
    pub time_limit_s: Option<f64>,
    pub progress: Option<&'a Progress>,
    /// Set from another thread (Ctrl-C): the run stops as at the time limit, and the
    /// block is UNKNOWN with [`Why::Interrupted`].
    pub interrupt: Option<&'a AtomicBool>,
    /// After a counterexample, compute the reach sets anyway (to the horizon or the time
    /// limit) so the report holds the over-approximation next to it; the counterexample
    /// still decides (`--flowpipe-always`, [`flowpipe_through`]).
    pub flowpipe_always: bool,
    /// Verify only the initial states of this top-level cell (a sharded run).
    pub region: Option<Region<'a>>,
}

/// One top-level cell of a sharded run ([`shard::top_grid`]): the reach sets are computed
/// for the initial states in `cell` only (a fixed partition shares its pieces out over
/// the grid). Falsification first searches the whole initial set as an unsharded run does
/// (the same samples and seed, so the same counterexample): UNSAFE is the block's answer,
/// wherever its start lies, and every cell finds it at once.
#[derive(Debug, Clone, Copy)]
pub struct Region<'a> {
    /// A box of the analysed plan's states then parameters, inside the initial set's
    /// outer box.
    pub cell: &'a [Interval],
    /// The grid's pieces per state ([`shard::TopGrid::counts`]).
    pub grid: &'a [usize],
}

/// A set every enclosure must avoid: an unsafe set, or the avoided set of the expected
/// window restricted to the window's range (so that refinement works towards it).
#[derive(Clone)]
pub struct Target {
    pub set: crate::plan::SetPlan,
    /// `Some((window name, lo, hi))` for an expected window.
    pub window: Option<(String, f64, f64)>,
}

impl Target {
    /// Whether `why` is this target's failure (so its set says which state to split).
    pub fn is_for(&self, why: &Why) -> bool {
        match (why, &self.window) {
            (Why::UnsafeMet { set, .. }, None) => *set == self.set.name,
            (Why::WindowMet { window, .. }, Some((w, _, _))) => window == w,
            _ => false,
        }
    }

    /// Why a cell fails when its enclosure may meet this target during `time`.
    pub fn met(&self, time: Interval) -> Why {
        match &self.window {
            None => Why::UnsafeMet { set: self.set.name.clone(), time },
            Some((w, lo, hi)) => Why::WindowMet { window: w.clone(), lo: *lo, hi: *hi, time },
        }
    }
}

/// Segments per control period, at least, when the plant has disturbances and a set is
/// checked over continuous time.
const DISTURBED_SEGMENTS: f64 = 16.0;

/// Whether some set is checked over the segments of a step, not only at control steps:
/// unsafe sets, windows' avoided sets, `reach ... during`.
fn checked_over_time(plan: &ReachPlan) -> bool {
    !(plan.setup.unsafe_sets.is_empty() && plan.setup.windows.is_empty() && plan.setup.reach_during.is_empty())
}

/// The unsafe sets, and for `expect window [a, b]` the window's avoided set with
/// `a <= state <= b` added.
fn targets(plan: &ReachPlan) -> Vec<Target> {
    let mut out: Vec<Target> = plan.setup.unsafe_sets.iter().map(|s| Target { set: s.clone(), window: None }).collect();
    if let Some(crate::check::model::Expectation::Window { .. }) = &plan.settings.expect
        && let Some((i, lo, hi)) = plan.queried_window()
    {
        let w = &plan.setup.windows[i];
        let set = w.avoided_within(lo, hi, plan.system.states.len());
        out.push(Target { set, window: Some((w.name.clone(), lo, hi)) });
    }
    out
}

/// A search of a box of initial states for a validated counterexample.
pub type Falsifier<'a> = dyn Fn(&[Interval]) -> Option<Counterexample> + Sync + 'a;

/// Everything a cell run needs, shared by all cells of a block. `plan` is the analysed
/// plan: the block's plan with its parameters as states ([`params::as_states`]).
#[derive(Clone)]
pub struct Ctx<'a> {
    pub plan: &'a ReachPlan,
    pub targets: Vec<Target>,
    pub nets: &'a [Network],
    /// One per network: its over-approximation ([`methods::network_methods`]).
    pub methods: Vec<Method>,
    pub flow: Vec<numeric::Expr>,
    pub params: Vec<Interval>,
    /// The planner's noise ranges (outer reading), fresh at every control step.
    pub noises: Vec<Interval>,
    /// The disturbance ranges (outer reading): integrator inputs after the control inputs,
    /// signals that may vary arbitrarily in time.
    pub disturbances: Vec<Interval>,
    pub period: Interval,
    pub settings: FlowSettings,
    pub order: u32,
    pub deadline: Option<Instant>,
    pub progress: Option<&'a Progress>,
    /// [`Options::interrupt`].
    pub interrupt: Option<&'a AtomicBool>,
    /// Per control step, the range of every state over sampled trajectories
    /// ([`crate::sim::step_spread`]): the scale against which an enclosure counts as
    /// diverged ([`SPREAD_FACTOR`]). Empty when the planner resets states (the samples
    /// record them after the resets, the engine before).
    pub spread: Vec<Option<Vec<(f64, f64)>>>,
}

impl Ctx<'_> {
    /// The same context with Taylor models of another order.
    pub fn at_order(&self, order: u32) -> Self {
        Ctx { settings: FlowSettings { order, ..self.settings.clone() }, order, ..self.clone() }
    }

    /// The costlier contexts a failing cell is retried in before it is split: the raised
    /// Taylor-model order (when above the context's), then symbolic remainders at the
    /// context's own order (`FlowSettings::symbolic_remainders`: twice the variables, so
    /// order 5 there made a double pendulum step outlast its time limit by 40 s; TORA
    /// reached step 13 in 40 s at 4, in 150 s at 5; TORA's chain `x4' = u` carries
    /// the network's remainder through every later step, which intervals wrap), where a
    /// noise variable per state fits beside the cell's and time (not for QUAD's 12
    /// states, where the rung would only repeat the one before). The raised order only
    /// where its models stay small ([`MAX_RAISED_MONOMIALS`]).
    pub fn rungs(&self) -> Vec<Self> {
        let order = self.order.max(RAISED_ORDER);
        let terms = monomial_count(self.plan.system.states.len() + 1, order, MAX_RAISED_MONOMIALS + 1);
        let small = terms <= MAX_RAISED_MONOMIALS;
        let mut rungs: Vec<Self> = (self.order < order && small).then(|| self.at_order(order)).into_iter().collect();
        if !self.settings.symbolic_remainders && cell::noise_fits(self.plan.system.states.len()) {
            let mut symbolic = self.clone();
            symbolic.settings.symbolic_remainders = true;
            rungs.push(symbolic);
        }
        rungs
    }

    /// The absolute time interval of control step `k`'s start.
    pub fn step_time(&self, k: usize) -> Interval {
        Interval::point(k as f64) * self.period
    }

    /// The absolute time interval covered by control step `k`.
    pub fn step_span(&self, k: usize) -> Interval {
        self.step_time(k).hull(self.step_time(k + 1))
    }

    /// The deadline passed, or the run was interrupted (which [`verify`] tells apart).
    pub fn out_of_time(&self) -> bool {
        self.interrupted() || self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    pub fn interrupted(&self) -> bool {
        self.interrupt.is_some_and(|i| i.load(std::sync::atomic::Ordering::Relaxed))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Safe,
    Unsafe,
    Unknown,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Safe => "safe",
            Verdict::Unsafe => "unsafe",
            Verdict::Unknown => "unknown",
        })
    }
}

/// One flowpipe entry: every state reachable by `branch` during `t` is in `bounds`.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub branch: Vec<usize>,
    pub step: usize,
    pub t: Interval,
    pub bounds: Vec<Interval>,
    /// The parameters' ranges over the box's cells (empty without parameters).
    pub params: Vec<Interval>,
}

/// Where and why the analysis stopped without an answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    pub step: usize,
    pub time: Interval,
    pub branch: Vec<usize>,
    /// The cell's box over the states ...
    pub cell: Vec<Interval>,
    /// ... and over the parameters.
    pub params: Vec<Interval>,
    pub why: Why,
    /// Why refinement stopped.
    pub stopped: String,
}

/// What the engine chose and did.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuning {
    pub method: String,
    pub order: u32,
    pub partition: String,
    pub rounds: Vec<partition::Round>,
    pub falsification_samples: u64,
}

/// The answer for one verify block.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockResult {
    pub verdict: Verdict,
    pub reason: String,
    pub stats: Stats,
    pub flowpipe: Vec<Entry>,
    pub counterexample: Option<Counterexample>,
    /// Per window of the scenario: the maximal safe intervals (empty unless certified).
    pub windows: Vec<Vec<[f64; 2]>>,
    /// Per window: where sampled trajectories meet the avoided set (evidence from plain
    /// simulation, see [`sampled_window_hits`]; not a proof either way).
    pub window_sampled: Vec<Vec<[f64; 2]>>,
    pub unknown: Option<Unknown>,
    /// A simulated violation that the validated replay could not confirm, and why (never
    /// a verdict; reported with UNKNOWN, and with SAFE it shows the simulation was wrong).
    pub candidate: Option<(Counterexample, String)>,
    /// With [`Options::flowpipe_always`]: where the reach sets computed after the
    /// counterexample stopped short of the horizon (the flowpipe then holds the steps
    /// before `step`), and why.
    pub flowpipe_stopped: Option<Unknown>,
    pub tuning: Tuning,
}

/// Trajectories sampled for [`Ctx::spread`].
pub const SPREAD_SAMPLES: u64 = 256;
/// A cell whose enclosure of a state at a control step is wider than this many times the
/// sampled trajectories' spread there, plus [`SPREAD_FLOOR`], has diverged and fails at
/// that step. Without it a cell checked only at a late reach obligation carries an
/// exploded set to it (the unicycle's cells went from 0.3 to 2e5 wide in 5 steps after
/// its turn, and the re-gridded union of such ends took every later round), and
/// bisection starts where the cell gave way, not at the obligation. Measured on the
/// unicycle (with the shrink wrap's search bound at 1e6): 30 proved it in 38 s (385 cell
/// runs), 100 in 10 s (15), 300 not in 120 s.
pub const SPREAD_FACTOR: f64 = 100.0;
/// ... times the state's magnitude `1 + |x|` (a state the samples leave at one value,
/// such as a clock, still has rounding).
pub const SPREAD_FLOOR: f64 = 1e-3;

/// Sub-steps of the integrator per control step before the cell counts as failed.
pub const MAX_SEGMENTS: usize = 64;
/// Bisections of one gridded cell before refinement stops.
pub const MAX_DEPTH: u32 = 12;
/// Falsification samples per cell that keeps meeting an unsafe set.
pub const CELL_SAMPLES: u64 = 256;
/// Bisections of a cell that failed late before its round is cut short instead.
pub const LATE_SPLITS: u32 = 4;
/// Cell runs per block before refinement stops.
pub const MAX_CELLS: usize = 200_000;
/// Validated replays per block: candidates that keep failing are noted, not replayed.
pub const MAX_REPLAYS: usize = 8;

/// Runs the plan: falsification first, then partition and union.
pub fn verify(plan: &ReachPlan, nets: &[Network], opts: Options<'_>) -> BlockResult {
    let start = Instant::now();
    let limit = opts.time_limit_s.or(plan.settings.time_limit_s);
    let deadline = limit.filter(|s| s.is_finite() && *s > 0.0).map(|s| start + std::time::Duration::from_secs_f64(s));
    let samples = plan.settings.samples.unwrap_or_else(|| default_samples(plan.setup.horizon_steps));
    let period = Interval::from_bounds(plan.controller.period.lo, plan.controller.period.hi);
    let partition = match plan.settings.partition {
        Partition::Auto => "auto".to_string(),
        Partition::Fixed { width } => format!("{width}"),
    };
    let tuning = Tuning {
        method: methods::label(plan),
        order: DEFAULT_ORDER,
        partition,
        rounds: Vec::new(),
        falsification_samples: samples,
    };
    let mut result = BlockResult {
        verdict: Verdict::Unknown,
        reason: String::new(),
        stats: Stats::default(),
        flowpipe: Vec::new(),
        counterexample: None,
        windows: vec![Vec::new(); plan.setup.windows.len()],
        window_sampled: vec![Vec::new(); plan.setup.windows.len()],
        unknown: None,
        candidate: None,
        flowpipe_stopped: None,
        tuning,
    };

    // The plain closed loop (no margins): the window's sampled hits and the spread.
    let plain = Loop::new(plan, nets).ok();
    if !plan.setup.windows.is_empty()
        && let Some(plain) = &plain
    {
        result.window_sampled = sampled_window_hits(plan, plain, WINDOW_SAMPLES);
    }
    // The analysed plan: parameters are states with derivative 0.
    let analysed = params::as_states(plan);
    let ns = plan.system.states.len();
    let ni = analysed.system.inputs.len();
    let flow: Result<Vec<numeric::Expr>, Why> = analysed.system.flow.iter().map(|e| lower::flow_expr(e, ni)).collect();
    let settings = FlowSettings {
        order: DEFAULT_ORDER,
        // A disturbance is enclosed by its range over each segment, so a segment's
        // enclosure is as coarse as the segment is long: where sets are checked over a
        // step's segments, with disturbances they are at most 1/DISTURBED_SEGMENTS of
        // the period. The step's end does not need it (what a signal adds by then is its
        // integral over the whole step), so without such sets one segment may take the
        // period (the unicycle: 16 times fewer Picard steps).
        max_step: if plan.system.disturbances.is_empty() || !checked_over_time(plan) {
            period.hi()
        } else {
            period.hi() / DISTURBED_SEGMENTS
        },
        min_step: period.hi() / 1024.0,
        max_segments: MAX_SEGMENTS,
        // Segments' boxes are tightened where a set or the step's box needs them
        // (`sets::segments_hull`, `sets::SegmentBox`).
        hull_ldb_iterations: 0,
        deadline,
        ..FlowSettings::default()
    };
    let ctx = Ctx {
        plan: &analysed,
        targets: targets(&analysed),
        nets,
        methods: methods::network_methods(plan),
        flow: flow.clone().unwrap_or_default(),
        params: Vec::new(),
        noises: plan.controller.noises.iter().map(|n| outer(&n.range)).collect(),
        disturbances: plan.system.disturbances.iter().map(|d| outer(&d.range)).collect(),
        period,
        settings,
        order: DEFAULT_ORDER,
        deadline,
        progress: opts.progress,
        interrupt: opts.interrupt,
        spread: match &plain {
            Some(lp) if !lp.resets() => crate::sim::step_spread(lp, SPREAD_SAMPLES, 0),
            _ => Vec::new(),
        },
    };
    // A candidate counts only once the validated replay proves it, from a start inside
    // the initial set (`start_box`); one trajectory is followed at the raised order. It
    // checks the time limit between control steps only, as before flowpipes had one: a
    // step under way is not cut off.
    let mut replay_ctx = ctx.at_order(RAISED_ORDER);
    replay_ctx.settings.deadline = None;
    let replays = AtomicUsize::new(0);
    let validate = |c: &Counterexample| -> Result<Proof, String> {
        if let Err(why) = &flow {
            return Err(why.to_string());
        }
        if replays.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= MAX_REPLAYS {
            return Err(format!("the block's {MAX_REPLAYS} validated replays are spent (candidates keep failing)"));
        }
        replay::replay(&replay_ctx, &start_box(&analysed, c), &c.signals)
    };
    // Falsification first: a counterexample settles the block. It is searched for against
    // sets shrunk by a margin, so that its candidates enter the sets by more than rounding.
    let lp = Loop::new(&with_margin(plan), nets).ok();
    let initial: Vec<Interval> = analysed.setup.initial.iter().map(outer).collect();
    // The initial states whose reach sets this run computes.
    let whole: Vec<Interval> = opts.region.map_or_else(|| initial.clone(), |r| r.cell.to_vec());
    let unconfirmed = std::sync::Mutex::new(None::<(Counterexample, String)>);
    let search = |origin: &[Interval], budget: Budget<'_>| -> Option<Counterexample> {
        let lp = lp.as_ref()?;
        let Search { found, unconfirmed: u } =
            falsify_loop(lp, &sampling_box(&analysed, origin), budget, Some(&validate));
        if let (Some(u), Ok(mut slot)) = (u, unconfirmed.lock())
            && slot.is_none()
        {
            *slot = Some(u);
        }
        found
    };
    let unsafe_with = |result: &mut BlockResult, c: Counterexample, how: &str| {
        result.verdict = Verdict::Unsafe;
        result.reason = unsafe_reason(plan, &c, how);
        result.counterexample = Some(c);
    };
    // Local-search iterations, scaled down like the default samples for long horizons.
    let steps = |n: usize| (n as u64 * default_samples(plan.setup.horizon_steps) / DEFAULT_SAMPLES).max(4) as usize;
    let counts: Vec<usize> = match plan.settings.partition {
        Partition::Auto => vec![1; whole.len()],
        Partition::Fixed { width } => {
            let n = if width > 0.0 && width <= 1.0 { (1.0 / width).ceil() as usize } else { 1 };
            // A top-level cell takes its share of the pieces along each state.
            let share = |i: usize| opts.region.and_then(|r| r.grid.get(i).copied()).unwrap_or(1).max(1);
            whole
                .iter()
                .enumerate()
                .map(|(i, b)| if cell::splittable(*b) { n.max(1).div_ceil(share(i)) } else { 1 })
                .collect()
        }
    };
    let limits = partition::Limits { max_depth: MAX_DEPTH, late_splits: LATE_SPLITS, max_cells: MAX_CELLS };
    // A counterexample decides the block; with `flowpipe_always` the reach sets are still
    // computed, through the unsafe sets, for the report.
    let settle = |result: &mut BlockResult, c: Counterexample, how: &str| {
        unsafe_with(result, c, how);
        if opts.flowpipe_always && flow.is_ok() {
            flowpipe_through(&ctx, ns, (&whole, &counts), limits, result);
        }
    };
    // Every search stops at the deadline and on Ctrl-C.
    let limited = Budget { deadline, stop: opts.interrupt, ..Budget::default() };
    if let Some(c) = search(&initial, Budget { samples, local_steps: steps(40), ..limited }) {
        settle(&mut result, c, &format!("found by sampling {samples} initial states"));
        return result;
    }
    let take_candidate = |result: &mut BlockResult| {
        result.candidate = unconfirmed.lock().ok().and_then(|mut u| u.take());
    };
    if let Err(why) = &flow {
        result.reason = why.to_string();
        take_candidate(&mut result);
        return result;
    }
    let falsify_cell = |origin: &[Interval]| -> Option<Counterexample> {
        search(origin, Budget { samples: CELL_SAMPLES, starts: 4, local_steps: steps(40), seed: 1, ..limited })
    };
    let run = partition::run(&ctx, &whole, &counts, limits, &falsify_cell);
    result.stats = run.stats;
    result.tuning.rounds = run.rounds.clone();
    result.flowpipe = entries(&ctx, &run.flowpipe, ns, usize::MAX);

    if let Some(c) = run.found {
        settle(&mut result, c, "found from the initial states of a cell whose enclosure kept meeting it");
        return result;
    }
    if let Some(mut stuck) = run.stuck {
        // An interrupt stops cells as the deadline does: say which it was.
        if ctx.interrupted() && stuck.failure.why == Why::TimeLimit {
            stuck.failure.why = Why::Interrupted;
        }
        let f = &stuck.failure;
        let stopped = stopped_words(&stuck, run.stats);
        // A counterexample near the stuck cell turns UNKNOWN into UNSAFE.
        if matches!(f.why, Why::UnsafeMet { .. } | Why::ReachNotProven { .. }) {
            let budget = Budget { samples: samples.max(1024), starts: 8, local_steps: steps(60), seed: 1, ..limited };
            if let Some(c) = search(&stuck.cell.origin, budget) {
                settle(&mut result, c, "found from the initial states of the cell whose enclosure met it");
                return result;
            }
        }
        let branch = branch_names(plan, &f.branch);
        result.reason = if f.why == Why::Interrupted {
            format!("interrupted (step {}, branch [{}])", f.step, branch.join(", "))
        } else {
            format!("{} (step {}, branch [{}]); refinement stopped: {stopped}", f.why, f.step, branch.join(", "))
        };
        // Parameters that refinement split are named: their ranges, not only the initial
        // set, are what a user would narrow.
        for (q, b) in plan.system.params.iter().zip(stuck.cell.bounds.iter().skip(ns)) {
            let whole = outer(&q.range);
            if b.width_up() < 0.5 * whole.width_up() {
                result.reason += &format!(
                    "; refinement split parameter `{}` down to {} (of {})",
                    q.name,
                    num::outward_list(&[[b.lo(), b.hi()]]),
                    num::outward_list(&[[whole.lo(), whole.hi()]])
                );
            }
        }
        take_candidate(&mut result);
        if let Some((c, why)) = &result.candidate {
            result.reason += &format!(
                "; a simulated trajectory {} at t = {} s was not confirmed by the validated replay: {why}",
                violation_words(plan, &c.unsafe_set),
                num::value(c.at)
            );
        }
        result.unknown = Some(unknown_of(&stuck, ns, stopped));
        return result;
    }

    result.verdict = Verdict::Safe;
    take_candidate(&mut result);
    result.windows = plan
        .setup
        .windows
        .iter()
        .zip(&run.bad)
        .map(|(w, bad)| w.range.inner().map_or_else(Vec::new, |r| safe_windows(Interval::from_bounds(r.lo, r.hi), bad)))
        .collect();
    let windows: Vec<WindowClaim<'_>> = result
        .windows
        .iter()
        .zip(&result.window_sampled)
        .enumerate()
        .map(|(window, (certified, sampled))| WindowClaim { window, certified, sampled })
        .collect();
    let candidate = result.candidate.as_ref().map(|(c, why)| (c, why.as_str()));
    result.reason = safe_reason(plan, &windows, candidate);
    result
}

/// What a SAFE answer says of one window of the scenario.
pub struct WindowClaim<'a> {
    /// The window's index in the scenario.
    pub window: usize,
    /// Its certified safe intervals ([`safe_windows`]).
    pub certified: &'a [[f64; 2]],
    /// Where sampled trajectories meet its avoided set ([`sampled_window_hits`]).
    pub sampled: &'a [[f64; 2]],
}

/// The reason of a SAFE answer: what was proved, per window what was certified, and the
/// simulated violation the validated replay refuted, if any.
pub fn safe_reason(
    plan: &ReachPlan,
    windows: &[WindowClaim<'_>],
    candidate: Option<(&Counterexample, &str)>,
) -> String {
    let mut claims =
        vec![format!("every branch avoids every unsafe set over {} control steps", plan.setup.horizon_steps)];
    if plan.setup.unsafe_sets.iter().any(|s| s.during.is_some()) {
        claims[0] += " (each in its `during` window)";
    }
    if !plan.setup.reach.is_empty() || !plan.setup.reach_during.is_empty() {
        claims.push("every reach obligation holds".to_string());
    }
    for WindowClaim { window, certified, sampled } in windows {
        let Some(w) = plan.setup.windows.get(*window) else { continue };
        let state = &plan.system.states[w.state].name;
        let range = w.range.outer();
        claims.push(if certified.is_empty() {
            format!(
                "window `{}`: no safe interval, the enclosures may meet the avoided set for every {state} in [{}, {}]; \
                 {WINDOW_SAMPLES} sampled trajectories meet it at {state} in {}",
                w.name,
                num::written(range.lo),
                num::written(range.hi),
                if sampled.is_empty() { "no sampled point".to_string() } else { num::outward_list(sampled) }
            )
        } else {
            // Certified intervals print rounded inward: the text claims no more than the proof.
            format!("window `{}`: safe for {state} in {}", w.name, num::inward_list(certified))
        });
    }
    if let Some((c, why)) = candidate {
        claims.push(format!(
            "the simulated violation of `{}` at t = {} s is no counterexample (validated replay: {why})",
            c.unsafe_set,
            num::value(c.at)
        ));
    }
    claims.join("; ")
}

/// The flowpipe entries of a partition run, sorted by step and branch, for the steps
/// before `until` (the plan's states, then apart the parameters' ranges).
fn entries(ctx: &Ctx<'_>, boxes: &BTreeMap<(Vec<usize>, usize), Vec<Interval>>, ns: usize, until: usize) -> Vec<Entry> {
    let mut out: Vec<Entry> = boxes
        .iter()
        .filter(|((_, step), _)| *step < until)
        .map(|((branch, step), b)| Entry {
            branch: branch.clone(),
            step: *step,
            t: ctx.step_span(*step),
            bounds: b.iter().take(ns).copied().collect(),
            params: b.iter().skip(ns).copied().collect(),
        })
        .collect();
    out.sort_by(|a, b| a.step.cmp(&b.step).then_with(|| a.branch.cmp(&b.branch)));
    out
}

/// Why refinement stopped at a stuck cell.
fn stopped_words(stuck: &partition::Stuck, stats: Stats) -> String {
    match &stuck.failure.why {
        Why::TimeLimit => "the time limit was reached".to_string(),
        Why::Interrupted => "interrupted".to_string(),
        Why::Unsupported(_) => "refinement cannot help".to_string(),
        Why::Budget(e) => e.clone(),
        _ if stuck.cell.depth >= MAX_DEPTH => format!("the cell was bisected {MAX_DEPTH} times (minimum width)"),
        _ if stats.cells + 2 > MAX_CELLS => format!("the budget of {MAX_CELLS} cell runs is spent"),
        _ => "the cell cannot be split further (its failing state is a point)".to_string(),
    }
}

/// Where and why the analysis stopped at a stuck cell.
fn unknown_of(stuck: &partition::Stuck, ns: usize, stopped: String) -> Unknown {
    let f = &stuck.failure;
    Unknown {
        step: f.step,
        time: f.time,
        branch: f.branch.clone(),
        cell: stuck.cell.bounds.iter().take(ns).copied().collect(),
        params: stuck.cell.bounds.iter().skip(ns).copied().collect(),
        why: f.why.clone(),
        stopped,
    }
}

/// `flowpipe_always`: the reach sets of an UNSAFE block, computed after its counterexample
/// with no set checked (no unsafe set, window or reach obligation is a target: the
/// counterexample decides), so cells that meet an unsafe set go on through it. The
/// enclosures are the engine's usual ones, so the flowpipe keeps its guarantee. When a cell
/// fails anyway (the integrator, the time limit, ...) the run stops there: the flowpipe
/// keeps only the steps before the failing group's, which every cell has covered, and
/// `flowpipe_stopped` says where and why.
fn flowpipe_through(
    ctx: &Ctx<'_>,
    ns: usize,
    (whole, counts): (&[Interval], &[usize]),
    limits: partition::Limits,
    result: &mut BlockResult,
) {
    let mut unchecked = ctx.plan.clone();
    unchecked.setup.reach.clear();
    unchecked.setup.reach_during.clear();
    let open = Ctx { plan: &unchecked, targets: Vec::new(), ..ctx.clone() };
    // Nothing is checked, so no cell asks for falsification.
    let run = partition::run(&open, whole, counts, limits, &|_| None);
    result.stats.cells += run.stats.cells;
    result.stats.splits += run.stats.splits;
    result.tuning.rounds.extend(run.rounds.iter().cloned());
    let horizon = ctx.plan.setup.horizon_steps;
    match &run.stuck {
        None => {
            result.flowpipe = entries(ctx, &run.flowpipe, ns, usize::MAX);
            result.reason += &format!("; the reach sets over all {horizon} control steps are in the flowpipe");
        }
        Some(stuck) => {
            let until = stuck.cell.step;
            result.flowpipe = entries(ctx, &run.flowpipe, ns, until);
            let u = unknown_of(stuck, ns, stopped_words(stuck, run.stats));
            let held = if until == 0 { "no step".to_string() } else { format!("steps 0 to {}", until - 1) };
            result.reason += &format!(
                "; the reach sets stopped at step {} ({}), the flowpipe holds {held} of {horizon}",
                u.step, u.why
            );
            result.flowpipe_stopped = Some(u);
        }
    }
}

/// The falsification samples of a block without `samples`: [`DEFAULT_SAMPLES`], scaled
/// down for horizons beyond [`DEFAULT_SAMPLES_STEPS`] control steps.
pub fn default_samples(horizon_steps: usize) -> u64 {
    let steps = (horizon_steps as u64).max(1);
    (DEFAULT_SAMPLES * DEFAULT_SAMPLES_STEPS / steps).clamp(MIN_DEFAULT_SAMPLES, DEFAULT_SAMPLES)
}

/// The outer reading of a range as an interval.
fn outer(r: &crate::check::model::Range) -> Interval {
    let b = r.outer();
    Interval::from_bounds(b.lo, b.hi)
}

/// Where a cell's initial states are sampled: per state (and parameter) the part of
/// `origin` provably inside the exact initial range (its inner reading), or all of
/// `origin` where the range holds no double (a decimal point) or they do not meet.
fn sampling_box(plan: &ReachPlan, origin: &[Interval]) -> Vec<[f64; 2]> {
    origin
        .iter()
        .zip(&plan.setup.initial)
        .map(|(o, r)| match r.inner().and_then(|i| o.intersect(Interval::from_bounds(i.lo, i.hi))) {
            Some(b) => [b.lo(), b.hi()],
            None => [o.lo(), o.hi()],
        })
        .collect()
}

/// The start of a candidate's validated replay, per state of the analysed plan (states,
/// then parameters): the candidate's value where it lies provably inside the exact range
/// (clamped to the inner reading: the search samples there), or the range's outer reading
/// where no double lies inside it (a decimal point: the replay then covers the exact one).
fn start_box(analysed: &ReachPlan, c: &Counterexample) -> Vec<Interval> {
    let values = c.initial.iter().chain(&c.params);
    analysed
        .setup
        .initial
        .iter()
        .zip(values)
        .map(|(r, v)| match r.inner() {
            Some(i) => Interval::point(v.clamp(i.lo, i.hi)),
            None => outer(r),
        })
        .collect()
}

/// The reason given with an UNSAFE verdict.
fn unsafe_reason(plan: &ReachPlan, c: &Counterexample, how: &str) -> String {
    match &c.proof {
        Some(p) => format!(
            "a trajectory {} {}, proved by the validated replay from the initial state {} (candidate {how})",
            violation_words(plan, &p.set),
            num::during(p.entry[0], p.entry[1]),
            num::values(&c.initial)
        ),
        None => format!(
            "a simulated trajectory {} at t = {} s ({how})",
            violation_words(plan, &c.unsafe_set),
            num::value(c.at)
        ),
    }
}

/// Trajectories sampled for the evidence of window queries.
pub const WINDOW_SAMPLES: u64 = 200;

/// Where plain simulation meets each window's avoided set: the window state's values at
/// the states of `samples` trajectories that satisfy the avoided condition, at control
/// steps and at 9 points linearly interpolated between them, merged into intervals when
/// closer than 1/200 of the window's range. Evidence for the report, not a proof.
pub fn sampled_window_hits(plan: &ReachPlan, lp: &Loop, samples: u64) -> Vec<Vec<[f64; 2]>> {
    let stats = crate::sim::sample_block(lp, samples, 0, samples as usize);
    plan.setup
        .windows
        .iter()
        .map(|w| {
            let set = crate::sim::Set::new(&w.avoid);
            let range = w.range.outer();
            let mut values: Vec<f64> = Vec::new();
            for s in &stats.kept {
                for pair in s.record.states.windows(2) {
                    for j in 0..10 {
                        let f = j as f64 / 10.0;
                        let x: Vec<f64> = pair[0].iter().zip(&pair[1]).map(|(a, b)| a + (b - a) * f).collect();
                        let v = x[w.state];
                        if set.outer_contains(&x) && range.lo <= v && v <= range.hi {
                            values.push(v);
                        }
                    }
                }
            }
            values.sort_by(f64::total_cmp);
            let tol = (range.hi - range.lo) / 200.0;
            let mut out: Vec<[f64; 2]> = Vec::new();
            for v in values {
                match out.last_mut() {
                    Some(last) if v - last[1] <= tol => last[1] = v,
                    _ => out.push([v, v]),
                }
            }
            out
        })
        .collect()
}

/// How deep (relative to the constraint's scale) a counterexample must enter an unsafe
/// set, or miss a reach target, for UNSAFE.
pub const COUNTEREXAMPLE_MARGIN: f64 = 1e-6;

/// The plan with every unsafe set shrunk and every reach target grown by
/// [`COUNTEREXAMPLE_MARGIN`] (times the constraint's scale): a trajectory that violates
/// this plan violates the original by that margin.
fn with_margin(plan: &ReachPlan) -> ReachPlan {
    let mut p = plan.clone();
    let shift = |c: &mut crate::check::model::LinearConstraint, sign: f64| {
        let norm = c.coeffs.iter().map(|b| b.lo.abs().max(b.hi.abs())).fold(0.0, f64::max);
        let d = COUNTEREXAMPLE_MARGIN * norm.max(1.0) * c.bound.hi.abs().max(c.bound.lo.abs()).max(1.0);
        c.bound.lo += sign * d;
        c.bound.hi += sign * d;
    };
    for s in &mut p.setup.unsafe_sets {
        s.constraints.iter_mut().for_each(|c| shift(c, -1.0));
    }
    for r in &mut p.setup.reach {
        r.set.constraints.iter_mut().for_each(|c| shift(c, 1.0));
    }
    for s in &mut p.setup.reach_during {
        s.constraints.iter_mut().for_each(|c| shift(c, 1.0));
    }
    p
}

/// What a counterexample does to the set it names: enters an unsafe set, or is outside a
/// reach target at its time.
fn violation_words(plan: &ReachPlan, set: &str) -> String {
    if plan.setup.unsafe_sets.iter().any(|s| s.name == set) {
        format!("enters unsafe set `{set}`")
    } else {
        format!("is outside reach target `{set}`")
    }
}

/// The planner's mode names (none for a single planner).
pub fn mode_names(plan: &ReachPlan) -> Vec<String> {
    match &plan.controller.control {
        crate::check::model::Control::Hierarchical { modes, .. } => modes.iter().map(|m| m.name.clone()).collect(),
        crate::check::model::Control::Single { .. } => Vec::new(),
    }
}

/// Mode names of a branch.
pub fn branch_names(plan: &ReachPlan, branch: &[usize]) -> Vec<String> {
    let names = mode_names(plan);
    branch.iter().map(|m| names.get(*m).cloned().unwrap_or_else(|| format!("mode {m}"))).collect()
}

/// The maximal intervals of `range` that no `bad` interval meets, as closed intervals of
/// doubles: an end next to a bad interval stops one double short of it (the bad
/// interval's own end may be bad, so the window is open there).
pub fn safe_windows(range: Interval, bad: &[Interval]) -> Vec<[f64; 2]> {
    let mut bad: Vec<Interval> = bad.iter().filter_map(|b| b.intersect(range)).collect();
    bad.sort_by(|a, b| a.lo().total_cmp(&b.lo()).then(a.hi().total_cmp(&b.hi())));
    let mut out = Vec::new();
    // The first double that may start a window.
    let mut from = range.lo();
    for b in bad {
        if b.lo() > from {
            out.push([from, b.lo().next_down()]);
        }
        if b.hi() >= from {
            from = b.hi().next_up();
        }
    }
    if from <= range.hi() {
        out.push([from, range.hi()]);
    }
    out
}
