//! The syntax tree: what the source says, with byte spans, and no meaning yet.

use crate::diag::Span;

/// A name as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

/// A unit atom: the base units of the language.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitAtom {
    Metre,
    Second,
    Kilogram,
    Radian,
    One,
}

/// `m/s^2` as written: atoms with signed integer exponents (`/` negates).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitExpr {
    pub factors: Vec<(UnitAtom, i32)>,
    pub span: Span,
}

/// A number literal, with the text it was written as (for exact enclosure) and an
/// optional unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub text: String,
    pub unit: Option<UnitExpr>,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Num(Quantity),
    Var(Name),
    Neg(Box<Expr>),
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// `f(args)`: a built-in function or a network.
    Call(Name, Vec<Expr>),
    /// `e[i]`: one output of a multi-output network.
    Index(Box<Expr>, Box<Expr>),
    /// `if c1 then a1 elseif c2 then a2 ... else b`: the first arm whose condition holds.
    If(Vec<(Condition, Expr)>, Box<Expr>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CmpOp {
    Le,
    Lt,
    Ge,
    Gt,
    Eq,
}

impl CmpOp {
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Le => "<=",
            CmpOp::Lt => "<",
            CmpOp::Ge => ">=",
            CmpOp::Gt => ">",
            CmpOp::Eq => "==",
        }
    }
}

/// `a <= b < c`: every neighbouring pair holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub operands: Vec<Expr>,
    pub ops: Vec<(CmpOp, Span)>,
    pub span: Span,
}

/// A mode condition.
#[derive(Debug, Clone, PartialEq)]
pub enum Condition {
    Cmp(Comparison),
    Not(Box<Condition>, Span),
    And(Vec<Condition>, Span),
    Or(Vec<Condition>, Span),
}

impl Condition {
    pub fn span(&self) -> Span {
        match self {
            Condition::Cmp(c) => c.span,
            Condition::Not(_, s) | Condition::And(_, s) | Condition::Or(_, s) => *s,
        }
    }
}

/// `[lo, hi]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval {
    pub lo: Expr,
    pub hi: Expr,
    pub span: Span,
}

/// A string literal (the quotes are not part of `value`, they are part of `span`).
#[derive(Debug, Clone, PartialEq)]
pub struct StringLit {
    pub value: String,
    pub span: Span,
}

/// `target = value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Assign {
    pub target: Name,
    pub value: Expr,
    pub span: Span,
}

/// One top-level item with its span (the whole item).
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Import(Import),
    Const(Const),
    System(System),
    Network(Network),
    Planner(Planner),
    Scenario(Scenario),
    Verify(Verify),
    Train(Train),
}

#[derive(Debug, Clone, PartialEq)]
pub enum ImportTarget {
    /// `import "path.hnn"`, relative to the importing file.
    Path(StringLit),
    /// `import std.vehicles`.
    Std(Vec<Name>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Import {
    pub target: ImportTarget,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Const {
    pub name: Name,
    pub unit: Option<UnitExpr>,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct System {
    pub name: Name,
    pub members: Vec<SysMember>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SysMember {
    State {
        name: Name,
        unit: Option<UnitExpr>,
        span: Span,
    },
    Input {
        name: Name,
        unit: Option<UnitExpr>,
        bounds: Option<Interval>,
        span: Span,
    },
    Param {
        name: Name,
        unit: Option<UnitExpr>,
        range: Interval,
        span: Span,
    },
    /// `disturbance w in [lo, hi]`: any measurable signal with values in the range.
    Disturbance {
        name: Name,
        unit: Option<UnitExpr>,
        range: Interval,
        span: Span,
    },
    Der {
        name: Name,
        value: Expr,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    pub name: Name,
    pub path: StringLit,
    pub options: Vec<NetOption>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum NetOption {
    Format(Name, Span),
    /// One word (`relu`, `relu_tanh`) or a list, one per layer.
    Activation(Vec<Name>, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Planner {
    pub name: Name,
    pub system: Name,
    pub members: Vec<PlannerMember>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlannerMember {
    Every(Expr, Span),
    /// `noise e in [lo, hi]`: a fresh value of the range at every control step.
    Noise {
        name: Name,
        unit: Option<UnitExpr>,
        range: Interval,
        span: Span,
    },
    Assign(Assign),
    Behavior(Behavior),
    Trigger(Trigger),
    Mode(Mode),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Behavior {
    /// `mu(args)`, `[n0, n1][e](args)` or `rule(args)`; absent in `behavior { ... }`.
    pub source: Option<BehaviorCall>,
    pub select: ModeSelect,
    pub span: Span,
}

/// The behavior layer's call: what is called, its arguments, the span of the whole call.
#[derive(Debug, Clone, PartialEq)]
pub struct BehaviorCall {
    pub head: CallHead,
    pub args: Vec<Expr>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum CallHead {
    /// A network, or `rule`.
    Name(Name),
    /// `[n0, n1, ...][e]`: the network at position `e` (rounded to the nearest whole number).
    Switch { nets: Vec<Name>, index: Box<Expr>, span: Span },
}

#[derive(Debug, Clone, PartialEq)]
pub enum ModeSelect {
    Rules(Vec<ModeRule>),
    Argmax(Vec<Name>),
}

/// `mode if condition` or `mode otherwise` (condition `None`).
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRule {
    pub mode: Name,
    pub condition: Option<Condition>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum TriggerKind {
    Once,
    Every(Expr),
    OnUpdate,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    pub kind: TriggerKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    pub name: Name,
    pub assigns: Vec<Assign>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: Name,
    pub system: Name,
    pub members: Vec<ScenarioMember>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum InitValue {
    In(Interval),
    Eq(Expr),
}

#[derive(Debug, Clone, PartialEq)]
pub struct InitEntry {
    pub state: Name,
    pub value: InitValue,
    pub span: Span,
}

/// A named conjunction of comparisons.
#[derive(Debug, Clone, PartialEq)]
pub struct SetDecl {
    pub name: Name,
    pub constraints: Vec<Comparison>,
    pub span: Span,
}

/// `during [a, b]`: a time window, in seconds after the initial time.
#[derive(Debug, Clone, PartialEq)]
pub struct During {
    pub window: Interval,
    /// The whole `during [a, b]`.
    pub span: Span,
}

/// When a reach obligation holds: at one time (`at T`) or over a window (`during [a, b]`).
#[derive(Debug, Clone, PartialEq)]
pub enum ReachTime {
    At(Expr),
    During(During),
}

#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioMember {
    Initial(Vec<InitEntry>, Span),
    At {
        clock: Name,
        time: Expr,
        assigns: Vec<Assign>,
        span: Span,
    },
    /// `unsafe NAME { ... } [during [a, b]]`: without `during`, avoided at every time.
    Unsafe {
        set: SetDecl,
        during: Option<During>,
    },
    Goal(SetDecl),
    Reach {
        set: SetDecl,
        time: ReachTime,
    },
    Horizon(Expr, Span),
    Window {
        name: Name,
        var: Name,
        range: Interval,
        avoid: Vec<Comparison>,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Verify {
    /// `verify NAME: ...`; `None` when the block is unnamed.
    pub name: Option<Name>,
    pub planner: Name,
    pub scenario: Name,
    pub options: Vec<VerifyOption>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Expect {
    Safe,
    Unsafe,
    Unknown,
    /// `no window [NAME] [[a, b]]`: no safe window at all, or none holding `[a, b]`.
    NoWindow(Option<Name>, Option<Box<Interval>>),
    Window(Option<Name>, Box<Interval>),
}

#[derive(Debug, Clone, PartialEq)]
pub enum MethodSyntax {
    Bernstein(Option<Expr>),
    Taylor(Option<Expr>),
    Interval,
}

#[derive(Debug, Clone, PartialEq)]
pub enum VerifyOption {
    Expect(Expect, Span),
    /// `method M` (no names: the block's method) or `method M for n1, n2`.
    Method(MethodSyntax, Vec<Name>, Span),
    /// `partition auto` (None) or `partition 0.05`.
    Partition(Option<Expr>, Span),
    Samples(Expr, Span),
    TimeLimit(Expr, Span),
    Every(Expr, Span),
    Trigger(Trigger),
}

impl VerifyOption {
    pub fn span(&self) -> Span {
        match self {
            VerifyOption::Expect(_, s)
            | VerifyOption::Method(_, _, s)
            | VerifyOption::Partition(_, s)
            | VerifyOption::Samples(_, s)
            | VerifyOption::TimeLimit(_, s)
            | VerifyOption::Every(_, s) => *s,
            VerifyOption::Trigger(t) => t.span,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Train {
    pub target: Name,
    pub expert: Name,
    /// One or more training scenarios (`on A, B`).
    pub scenarios: Vec<Name>,
    pub options: Vec<TrainOption>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum TrainOption {
    Hidden(Vec<Expr>, Option<Name>, Span),
    Output(Name, Span),
    Samples(Expr, Span),
    Seed(Expr, Span),
    Epochs(Expr, Span),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Import(i) => i.span,
            Item::Const(i) => i.span,
            Item::System(i) => i.span,
            Item::Network(i) => i.span,
            Item::Planner(i) => i.span,
            Item::Scenario(i) => i.span,
            Item::Verify(i) => i.span,
            Item::Train(i) => i.span,
        }
    }
}
