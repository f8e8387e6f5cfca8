//! Remainder tapes: how the remainder of a chain of Taylor-model operations follows from
//! the remainders of its leaves while the polynomial parts stay fixed (Flow*'s remainder
//! evaluation).
//!
//! Each operation with a [`Rule`] computes its result's polynomial from its operands'
//! polynomials alone, and its remainder by the rule from its operands' remainders and
//! numbers that depend on the polynomials only (their bounds, the truncated terms, the
//! coefficient rounding). A recorded evaluation can therefore be replayed for other leaf
//! remainders by interval arithmetic alone, and the replay gives the very interval the
//! full evaluation would give: the same rule applied to the same numbers. The Picard
//! verification uses it, whose remainder guesses change only the states' remainders.

use super::{TaylorModel, TmError, Univariate};
use crate::numeric::interval::Interval;

/// How an operation's remainder follows from its operands' remainders `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Rule {
    /// `a + b + fixed` (a sum).
    Sum(Interval),
    /// `a + fixed` (an offset, a truncation, a sweep).
    Shift(Interval),
    /// `-a`.
    Neg,
    /// `a c + fixed` (a multiple by the interval `c`).
    Scale { c: Interval, fixed: Interval },
    /// `bp b + bq a + a b + fixed` (a product; `bp`, `bq` bound the operands'
    /// polynomials; a zero remainder contributes exactly zero, also against an unbounded
    /// polynomial).
    Product { bp: Interval, bq: Interval, fixed: Interval },
    /// `a + f^(K+1)(xi) / (K+1)! (bh + b)^(K+1)` over `xi in c + bh + b` (a composition's
    /// Lagrange term, `K` its order, `bh` the bound of the polynomial of `h = g - c` and
    /// `b` its remainder).
    Lagrange { f: Univariate, c: f64, bh: Interval, order: u32 },
}

impl Rule {
    /// The result's remainder for operand remainders `a` and `b` (`b` unused by unary
    /// rules). Sound under rounding.
    pub(crate) fn apply(&self, a: Interval, b: Interval) -> Result<Interval, TmError> {
        let times = |bound: Interval, rem: Interval| if rem == Interval::ZERO { Interval::ZERO } else { bound * rem };
        Ok(match *self {
            Rule::Sum(fixed) => a + b + fixed,
            Rule::Shift(fixed) => a + fixed,
            Rule::Neg => -a,
            Rule::Scale { c, fixed } => a * c + fixed,
            Rule::Product { bp, bq, fixed } => times(bp, b) + times(bq, a) + a * b + fixed,
            Rule::Lagrange { f, c, bh, order } => a + lagrange_tail(f, c, bh + b, order)?,
        })
    }
}

/// Encloses `f^(K+1)(xi) / (K+1)! hb^(K+1)` for every `xi` in `c + hb` (`K = order`).
/// [`TmError::Domain`] / [`TmError::DivByZero`] when `c + hb` leaves the domain of `f`.
pub(crate) fn lagrange_tail(f: Univariate, c: f64, hb: Interval, order: u32) -> Result<Interval, TmError> {
    let range = Interval::point(c) + hb;
    let k = order as usize + 1;
    let coefficients = f.coefficients(range, k).map_err(|e| match f {
        Univariate::Recip => TmError::DivByZero,
        _ => TmError::Domain(e),
    })?;
    Ok(coefficients[k] * hb.powi_nonneg(order + 1))
}

/// Where an evaluation notes its operations: nowhere ([`NoTape`]) or on a [`Tape`].
pub(crate) trait Record {
    /// A noted value's handle.
    type Id: Copy;
    /// Whether the rules must hold for any operand remainders, not only this
    /// evaluation's (a replay may give a remainder where this evaluation had none).
    const REPLAYED: bool;
    /// A leaf whose remainder is `rem` in every replay.
    fn fixed(&mut self, rem: Interval) -> Self::Id;
    /// A leaf whose remainder is the replay's `i`-th variable.
    fn var(&mut self, i: usize) -> Self::Id;
    /// An operation on `a` (and `b`).
    fn op(&mut self, rule: Rule, a: Self::Id, b: Self::Id) -> Self::Id;
}

/// Notes nothing: a plain evaluation.
pub(crate) struct NoTape;

impl Record for NoTape {
    type Id = ();
    const REPLAYED: bool = false;
    fn fixed(&mut self, _: Interval) {}
    fn var(&mut self, _: usize) {}
    fn op(&mut self, _: Rule, _: (), _: ()) {}
}

#[derive(Clone, Copy, Debug)]
enum Node {
    Fixed(Interval),
    Var(usize),
    Op(Rule, usize, usize),
}

/// A recorded evaluation: its nodes in evaluation order (operands before results).
#[derive(Clone, Debug, Default)]
pub(crate) struct Tape {
    nodes: Vec<Node>,
}

impl Record for Tape {
    type Id = usize;
    const REPLAYED: bool = true;
    fn fixed(&mut self, rem: Interval) -> usize {
        self.nodes.push(Node::Fixed(rem));
        self.nodes.len() - 1
    }
    fn var(&mut self, i: usize) -> usize {
        self.nodes.push(Node::Var(i));
        self.nodes.len() - 1
    }
    fn op(&mut self, rule: Rule, a: usize, b: usize) -> usize {
        self.nodes.push(Node::Op(rule, a, b));
        self.nodes.len() - 1
    }
}

impl Tape {
    /// Every node's remainder when the `i`-th variable leaf's remainder is `vars[i]`
    /// (into `out`, indexed by node). [`TmError::BadVariable`] for a variable leaf
    /// beyond `vars`; a composition's domain errors as in the evaluation.
    pub(crate) fn replay(&self, vars: &[Interval], out: &mut Vec<Interval>) -> Result<(), TmError> {
        out.clear();
        for node in &self.nodes {
            let r = match *node {
                Node::Fixed(rem) => rem,
                Node::Var(i) => *vars.get(i).ok_or(TmError::BadVariable { index: i })?,
                Node::Op(rule, a, b) => rule.apply(out[a], out[b])?,
            };
            out.push(r);
        }
        Ok(())
    }
}

/// `model` with its node: the rule's operation on `a` and `b` noted on `rec`.
pub(crate) fn noted<R: Record>(
    rec: &mut R,
    (model, rule): (TaylorModel, Rule),
    a: R::Id,
    b: R::Id,
) -> (TaylorModel, R::Id) {
    let id = rec.op(rule, a, b);
    (model, id)
}
