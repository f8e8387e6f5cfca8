//! The checked model: what a spec means, with every name resolved to an index.
//!
//! These types are also the building blocks of the reachability plan (`crate::plan`),
//! so they serialise. Every constant is an interval `[lo, hi]` that holds the exact value
//! the source wrote (a decimal like `0.1` has no exact binary value).

use super::exact::Exact;
use super::netfile::{Activation, NetFormat};
use crate::diag::{FileId, Span};
use serde::{Deserialize, Serialize};

/// A closed interval of reals, `lo <= hi`, both finite. Serialised as `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Bounds {
    pub lo: f64,
    pub hi: f64,
}

impl From<[f64; 2]> for Bounds {
    fn from([lo, hi]: [f64; 2]) -> Bounds {
        Bounds { lo, hi }
    }
}

impl From<Bounds> for [f64; 2] {
    fn from(b: Bounds) -> [f64; 2] {
        [b.lo, b.hi]
    }
}

impl Bounds {
    pub fn point(v: f64) -> Bounds {
        Bounds { lo: v, hi: v }
    }

    pub fn is_point(&self) -> bool {
        self.lo == self.hi
    }
}

/// An interval written with two constant ends (`[0, 0.1]`, or a point `= 0.1`): each end
/// is the interval that holds its exact value, so both readings of a decimal range are
/// kept. The *outer* range `[lo.lo, hi.hi]` holds every exact value (what the engine
/// analyses); the *inner* range `[lo.hi, hi.lo]` holds only exact values (where a
/// counterexample may start). Serialised as `{"lo": [a, b], "hi": [c, d]}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub lo: Bounds,
    pub hi: Bounds,
}

impl Range {
    /// The range of a single value (`x = 0.1`).
    pub fn point(b: Bounds) -> Range {
        Range { lo: b, hi: b }
    }

    /// Every value the exact range may hold: `[lo.lo, hi.hi]`.
    pub fn outer(&self) -> Bounds {
        Bounds { lo: self.lo.lo, hi: self.hi.hi.max(self.lo.lo) }
    }

    /// Doubles that lie provably inside the exact range, `[lo.hi, hi.lo]`; `None` when no
    /// double does (a decimal point such as `= 0.1`, or a range narrower than an ulp).
    pub fn inner(&self) -> Option<Bounds> {
        (self.lo.hi <= self.hi.lo).then_some(Bounds { lo: self.lo.hi, hi: self.hi.lo })
    }

    /// Both ends are the same constant (`x = v`).
    pub fn is_single(&self) -> bool {
        self.lo == self.hi
    }
}

/// Built-in functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Func {
    Abs,
    Min,
    Max,
    Clamp,
    Sin,
    Cos,
    Exp,
    Tanh,
    Sqrt,
}

impl Func {
    pub fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "abs" => Func::Abs,
            "min" => Func::Min,
            "max" => Func::Max,
            "clamp" => Func::Clamp,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "exp" => Func::Exp,
            "tanh" => Func::Tanh,
            "sqrt" => Func::Sqrt,
            _ => return None,
        })
    }

    /// Names of every built-in function, for suggestions.
    pub const NAMES: &'static [&'static str] = &["abs", "min", "max", "clamp", "sin", "cos", "exp", "tanh", "sqrt"];

    /// Accepted argument counts: `(min, max)`.
    pub fn arity(self) -> (usize, usize) {
        match self {
            Func::Min | Func::Max => (2, usize::MAX),
            Func::Clamp => (3, 3),
            _ => (1, 1),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

/// An expression tree over states, inputs and parameters (by index into the system),
/// constants and network outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum Expr {
    /// A constant: the exact value lies in `[lo, hi]`.
    Const {
        lo: f64,
        hi: f64,
    },
    State {
        index: usize,
    },
    Input {
        index: usize,
    },
    Param {
        index: usize,
    },
    /// A system's `disturbance`: any measurable signal with values in its range.
    Disturbance {
        index: usize,
    },
    /// A planner's `noise`: a fresh value of its range at every control step.
    Noise {
        index: usize,
    },
    Neg {
        arg: Box<Expr>,
    },
    Bin {
        kind: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `base ^ exp` for a whole-number exponent.
    Pow {
        base: Box<Expr>,
        exp: i32,
    },
    Call {
        func: Func,
        args: Vec<Expr>,
    },
    /// Output `output` of network `net` (index into the plan's networks), after the
    /// file format's output transform.
    Net {
        net: usize,
        args: Vec<Expr>,
        output: usize,
    },
    /// The value of the first arm whose condition holds, else `otherwise` (planners only).
    If {
        arms: Vec<IfArm>,
        otherwise: Box<Expr>,
    },
}

/// One `if` / `elseif` arm of a conditional expression.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IfArm {
    pub cond: Cond,
    pub value: Expr,
}

impl Expr {
    pub fn constant(b: Bounds) -> Expr {
        Expr::Const { lo: b.lo, hi: b.hi }
    }

    /// The interval of a constant expression node, if it is one.
    pub fn as_const(&self) -> Option<Bounds> {
        match self {
            Expr::Const { lo, hi } => Some(Bounds { lo: *lo, hi: *hi }),
            _ => None,
        }
    }

    /// Calls `f` on the index of every network call in the tree (to read or renumber).
    pub fn visit_nets(&mut self, f: &mut impl FnMut(&mut usize)) {
        match self {
            Expr::Net { net, args, .. } => {
                f(net);
                args.iter_mut().for_each(|a| a.visit_nets(f));
            }
            Expr::Neg { arg } => arg.visit_nets(f),
            Expr::Bin { lhs, rhs, .. } => {
                lhs.visit_nets(f);
                rhs.visit_nets(f);
            }
            Expr::Pow { base, .. } => base.visit_nets(f),
            Expr::Call { args, .. } => args.iter_mut().for_each(|a| a.visit_nets(f)),
            Expr::If { arms, otherwise } => {
                for a in arms {
                    a.cond.visit_nets(f);
                    a.value.visit_nets(f);
                }
                otherwise.visit_nets(f);
            }
            Expr::Const { .. }
            | Expr::State { .. }
            | Expr::Input { .. }
            | Expr::Param { .. }
            | Expr::Disturbance { .. }
            | Expr::Noise { .. } => {}
        }
    }
    /// Replaces every leaf (constant, state, input, parameter, disturbance, noise) for
    /// which `f` gives an expression: how a plan's variables are renumbered.
    pub fn map_leaves(&mut self, f: &dyn Fn(&Expr) -> Option<Expr>) {
        match self {
            Expr::Neg { arg } => arg.map_leaves(f),
            Expr::Bin { lhs, rhs, .. } => {
                lhs.map_leaves(f);
                rhs.map_leaves(f);
            }
            Expr::Pow { base, .. } => base.map_leaves(f),
            Expr::Call { args, .. } | Expr::Net { args, .. } => args.iter_mut().for_each(|a| a.map_leaves(f)),
            Expr::If { arms, otherwise } => {
                for a in arms {
                    a.cond.map_leaves(f);
                    a.value.map_leaves(f);
                }
                otherwise.map_leaves(f);
            }
            leaf => {
                if let Some(e) = f(leaf) {
                    *leaf = e;
                }
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cmp {
    Le,
    Lt,
    Ge,
    Gt,
    Eq,
}

/// A mode condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum Cond {
    Cmp { lhs: Expr, cmp: Cmp, rhs: Expr },
    And { args: Vec<Cond> },
    Or { args: Vec<Cond> },
    Not { arg: Box<Cond> },
}

impl Cond {
    /// Calls `f` on the index of every network call in the condition.
    pub fn visit_nets(&mut self, f: &mut impl FnMut(&mut usize)) {
        match self {
            Cond::Cmp { lhs, rhs, .. } => {
                lhs.visit_nets(f);
                rhs.visit_nets(f);
            }
            Cond::And { args } | Cond::Or { args } => args.iter_mut().for_each(|a| a.visit_nets(f)),
            Cond::Not { arg } => arg.visit_nets(f),
        }
    }

    /// [`Expr::map_leaves`] over both sides of every comparison.
    pub fn map_leaves(&mut self, f: &dyn Fn(&Expr) -> Option<Expr>) {
        match self {
            Cond::Cmp { lhs, rhs, .. } => {
                lhs.map_leaves(f);
                rhs.map_leaves(f);
            }
            Cond::And { args } | Cond::Or { args } => args.iter_mut().for_each(|a| a.map_leaves(f)),
            Cond::Not { arg } => arg.map_leaves(f),
        }
    }
}

/// `sum_i coeffs[i] * x_i <= bound` (`<` when `strict`) over the states, where each true
/// coefficient and the true bound lie in the given intervals (decimals are not exact in
/// binary). The engine takes the outer set for unsafe and initial sets and the inner set
/// for goals and reach targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearConstraint {
    pub coeffs: Vec<Bounds>,
    pub bound: Bounds,
    pub strict: bool,
}

/// A conjunction of linear constraints with its name and where it was written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearSet {
    pub name: String,
    pub constraints: Vec<LinearConstraint>,
    /// `during [a, b]` of an unsafe set or reach obligation: the window, in seconds after
    /// the initial time (each end the interval holding its exact value); `None`: every time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub during: Option<Range>,
    #[serde(skip)]
    pub origin: Origin,
}

/// Where a model element was written (for reporting back); not serialised with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Origin {
    pub file: FileId,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    pub name: String,
    pub unit: Option<super::units::Unit>,
    pub doc: Option<String>,
    pub origin: Origin,
}

#[derive(Debug, Clone, PartialEq)]
pub struct InputVar {
    pub var: Var,
    /// Saturation bounds; `None` means unbounded.
    pub bounds: Option<Range>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ParamVar {
    pub var: Var,
    pub range: Range,
}

#[derive(Debug, Clone, PartialEq)]
pub struct System {
    pub name: String,
    pub doc: Option<String>,
    pub states: Vec<Var>,
    pub inputs: Vec<InputVar>,
    pub params: Vec<ParamVar>,
    /// Time-varying uncertainty, usable in `der` only.
    pub disturbances: Vec<ParamVar>,
    /// `flow[i]` is `der states[i]` (present for every state once checked).
    pub flow: Vec<Option<Expr>>,
    pub origin: Origin,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    pub name: String,
    pub doc: Option<String>,
    /// The path as resolved against the spec's folder.
    pub path: String,
    pub sha256: String,
    pub format: NetFormat,
    pub inputs: usize,
    pub outputs: usize,
    /// One activation per layer, the output layer last.
    pub activations: Vec<Activation>,
    pub origin: Origin,
    /// False when the file could not be read: calls to it are not checked further.
    pub ok: bool,
}

/// When the behavior network is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Trigger {
    /// Only at the first control step.
    Once,
    /// Every `steps` control steps, starting at the first.
    Every { steps: usize },
    /// At the first step and at every step where a scenario update happens.
    OnUpdate,
}

/// `input = value`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    pub input: usize,
    pub value: Expr,
}

/// `state = value` in a planner: a discrete state (`der state = 0`) set at the control
/// step, from the values before the step (every right-hand side reads the old state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reset {
    pub state: usize,
    pub value: Expr,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeDef {
    pub name: String,
    pub assign: Vec<Assignment>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reset: Vec<Reset>,
}

/// How the behavior layer picks a mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Selection {
    /// Rules in order; the first whose condition holds names the mode (index into `modes`);
    /// `condition: None` is `otherwise`.
    Rules { rules: Vec<RuleDef> },
    /// The network output with the largest value names the mode: output i -> `modes[i]`.
    Argmax,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleDef {
    pub mode: usize,
    pub condition: Option<Cond>,
}

/// What the behavior layer reads: a network over input expressions, or an expert rule
/// whose conditions read the states directly (its arguments are the features it names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum BehaviorSource {
    Network {
        net: usize,
        args: Vec<Expr>,
    },
    /// `[n0, n1, ...][index](args)`: network `nets[k]` for the value of `index` rounded to
    /// the nearest whole number `k` (halves up), clamped to the list.
    Switch {
        nets: Vec<usize>,
        index: Expr,
        args: Vec<Expr>,
    },
    Rule {
        features: Vec<Expr>,
    },
}

/// The position in a list of `nets` networks that an index value picks: the nearest whole
/// number (halves up), clamped to the list (NaN picks the first). Decided exactly: `v` is
/// compared with `floor(v) + 0.5`, which is a double (`floor(v + 0.5)` rounds `v + 0.5`
/// first, so `0.5 - 2^-54` would pick 1).
pub fn switch_pick(v: f64, nets: usize) -> usize {
    let f = v.floor();
    let k = if f.abs() >= 4_503_599_627_370_496.0 || v < f + 0.5 { f } else { f + 1.0 };
    if k.is_nan() || k < 0.0 { 0 } else { (k as usize).min(nets.saturating_sub(1)) }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Control {
    Single {
        assign: Vec<Assignment>,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        reset: Vec<Reset>,
    },
    Hierarchical {
        behavior: BehaviorSource,
        selection: Selection,
        modes: Vec<ModeDef>,
    },
}

impl Control {
    /// [`Expr::map_leaves`] over every expression of the control law: assignments,
    /// resets, the behavior layer's arguments and index, the mode rules.
    pub fn map_leaves(&mut self, f: &dyn Fn(&Expr) -> Option<Expr>) {
        match self {
            Control::Single { assign, reset } => {
                assign.iter_mut().for_each(|a| a.value.map_leaves(f));
                reset.iter_mut().for_each(|r| r.value.map_leaves(f));
            }
            Control::Hierarchical { behavior, selection, modes } => {
                match behavior {
                    BehaviorSource::Network { args, .. } | BehaviorSource::Rule { features: args } => {
                        args.iter_mut().for_each(|a| a.map_leaves(f))
                    }
                    BehaviorSource::Switch { index, args, .. } => {
                        index.map_leaves(f);
                        args.iter_mut().for_each(|a| a.map_leaves(f));
                    }
                }
                if let Selection::Rules { rules } = selection {
                    rules.iter_mut().filter_map(|r| r.condition.as_mut()).for_each(|c| c.map_leaves(f));
                }
                for m in modes {
                    m.assign.iter_mut().for_each(|a| a.value.map_leaves(f));
                    m.reset.iter_mut().for_each(|r| r.value.map_leaves(f));
                }
            }
        }
    }

    /// Calls `f` on the index of every network the control law calls (behavior included).
    pub fn visit_nets(&mut self, f: &mut impl FnMut(&mut usize)) {
        match self {
            Control::Single { assign, reset } => {
                assign.iter_mut().for_each(|a| a.value.visit_nets(f));
                reset.iter_mut().for_each(|r| r.value.visit_nets(f));
            }
            Control::Hierarchical { behavior, selection, modes } => {
                match behavior {
                    BehaviorSource::Network { net, args } => {
                        f(net);
                        args.iter_mut().for_each(|a| a.visit_nets(f));
                    }
                    BehaviorSource::Switch { nets, index, args } => {
                        nets.iter_mut().for_each(&mut *f);
                        index.visit_nets(f);
                        args.iter_mut().for_each(|a| a.visit_nets(f));
                    }
                    BehaviorSource::Rule { features } => features.iter_mut().for_each(|a| a.visit_nets(f)),
                }
                if let Selection::Rules { rules } = selection {
                    rules.iter_mut().filter_map(|r| r.condition.as_mut()).for_each(|c| c.visit_nets(f));
                }
                for m in modes.iter_mut() {
                    m.assign.iter_mut().for_each(|a| a.value.visit_nets(f));
                    m.reset.iter_mut().for_each(|r| r.value.visit_nets(f));
                }
            }
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Planner {
    pub name: String,
    pub doc: Option<String>,
    pub system: usize,
    /// Control period in seconds (exact value inside).
    pub period: Bounds,
    /// The period's exact value, when it has one (step counts are decided on it).
    pub period_exact: Option<Exact>,
    /// The trigger as written (`None`: every control step); resolved to steps per verify block.
    pub trigger: Option<TriggerSyntax>,
    /// The exact interval of `trigger every D`, when it has one.
    pub trigger_exact: Option<Exact>,
    /// Sensor noise, usable in the planner's expressions: fresh at every control step.
    pub noises: Vec<ParamVar>,
    pub control: Control,
    pub origin: Origin,
    /// False when the planner had errors: verify blocks using it are not checked further.
    pub ok: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// Time of the update as written (in the clock's own time).
    pub time: Bounds,
    /// The exact time since the clock's start, when both are exact.
    pub since_start: Option<Exact>,
    pub clock: usize,
    pub assign: Vec<(usize, Expr)>,
    pub origin: Origin,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    pub set: LinearSet,
    /// Seconds after the initial time.
    pub time: Bounds,
    /// Its exact value, when it has one.
    pub time_exact: Option<Exact>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub name: String,
    pub doc: Option<String>,
    pub state: usize,
    pub range: Range,
    pub avoid: LinearSet,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub doc: Option<String>,
    pub system: usize,
    /// One range per state.
    pub initial: Vec<Range>,
    pub updates: Vec<Update>,
    pub unsafe_sets: Vec<LinearSet>,
    pub goals: Vec<LinearSet>,
    pub reach: Vec<Reach>,
    /// `reach ... during [a, b]`: inside at every time of the window (`during` is `Some`).
    pub reach_during: Vec<LinearSet>,
    /// Seconds after the initial time.
    pub horizon: Bounds,
    /// Its exact value, when it has one.
    pub horizon_exact: Option<Exact>,
    pub windows: Vec<Window>,
    pub origin: Origin,
    /// False when the scenario had errors: verify blocks using it are not checked further.
    pub ok: bool,
}

/// What the user expects of a verify block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Expectation {
    Safe,
    Unsafe,
    Unknown,
    /// No safe window of `window` at all, or (`holding`) none that contains `[a, b]`.
    NoWindow {
        window: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        holding: Option<[f64; 2]>,
    },
    /// Some safe window of `window` contains `[lo, hi]`.
    Window {
        window: usize,
        lo: f64,
        hi: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Method {
    Interval,
    Bernstein { degree: u32 },
    Taylor { order: u32 },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Partition {
    Auto,
    /// Initial cell width in normalised coordinates (the initial box is [0, 1] per axis).
    Fixed {
        width: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Verify {
    /// `verify NAME: ...`, if named.
    pub name: Option<String>,
    /// 1-based among the unnamed blocks of the same planner and scenario in the file
    /// (`P on S #2`); 1 for named blocks.
    pub index: usize,
    pub planner: usize,
    pub scenario: usize,
    pub expect: Option<Expectation>,
    /// `None`: the engine's default for the network sizes.
    pub method: Option<Method>,
    /// `method ... for NAMES`: (model network index, its method), for networks the
    /// planner calls; every other network uses `method`.
    pub network_methods: Vec<(usize, Method)>,
    pub partition: Partition,
    pub samples: Option<u64>,
    pub time_limit_s: Option<f64>,
    /// Control steps in the horizon, and per update and reach obligation.
    pub horizon_steps: usize,
    pub update_steps: Vec<usize>,
    pub reach_steps: Vec<usize>,
    /// The behavior trigger in force (planner's, or the block's override); `None` for a
    /// single planner.
    pub trigger: Option<Trigger>,
    /// The control period in force, in seconds.
    pub period: Bounds,
    /// True for verify blocks of the root file (imported files' blocks are checked only).
    pub root: bool,
    pub origin: Origin,
}

/// A trigger as written, before it is resolved against a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TriggerSyntax {
    Once,
    EverySeconds(Bounds),
    OnUpdate,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Train {
    pub target: usize,
    pub expert: usize,
    /// The training scenarios; `samples` trajectories from each.
    pub scenarios: Vec<usize>,
    pub hidden: Vec<usize>,
    pub hidden_activation: Activation,
    pub output_activation: Activation,
    pub samples: u64,
    pub seed: u64,
    pub epochs: Option<u64>,
    pub root: bool,
    pub origin: Origin,
}

/// Everything the checker understood, even when some items had errors.
#[derive(Debug, Clone, Default)]
pub struct Model {
    pub systems: Vec<System>,
    pub networks: Vec<Network>,
    pub planners: Vec<Planner>,
    pub scenarios: Vec<Scenario>,
    pub verifies: Vec<Verify>,
    pub trains: Vec<Train>,
}
