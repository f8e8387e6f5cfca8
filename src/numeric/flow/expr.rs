//! Right-hand-side expressions and their evaluation on Taylor models.

use crate::numeric::interval::Interval;
use crate::numeric::taylor::{NoTape, Record, Rule, TaylorModel, TmError, Univariate, noted};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// An expression over states `x_i`, inputs `u_j` (constant over a control step) and
/// parameters `p_k` (constant, uncertain).
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A real constant.
    Const(f64),
    /// A real constant known only to lie in the interval (an inexact decimal).
    Range(Interval),
    /// State `x_i`.
    State(usize),
    /// Input `u_j`.
    Input(usize),
    /// Parameter `p_k`.
    Param(usize),
    /// `-a`.
    Neg(Box<Expr>),
    /// `a + b`.
    Add(Box<Expr>, Box<Expr>),
    /// `a - b`.
    Sub(Box<Expr>, Box<Expr>),
    /// `a * b`.
    Mul(Box<Expr>, Box<Expr>),
    /// `a / b`.
    Div(Box<Expr>, Box<Expr>),
    /// `a^n`, `n >= 0`.
    Pow(Box<Expr>, u32),
    /// `f(a)` for a univariate function.
    Apply(Univariate, Box<Expr>),
}

/// Values of the leaves during evaluation.
pub(crate) struct Env<'a> {
    pub(crate) states: &'a [TaylorModel],
    pub(crate) inputs: &'a [TaylorModel],
    pub(crate) params: &'a [TaylorModel],
}

impl Expr {
    /// `x_i`.
    pub fn state(i: usize) -> Expr {
        Expr::State(i)
    }
    /// `u_j`.
    pub fn input(j: usize) -> Expr {
        Expr::Input(j)
    }
    /// `p_k`.
    pub fn param(k: usize) -> Expr {
        Expr::Param(k)
    }
    /// A constant.
    pub fn constant(c: f64) -> Expr {
        Expr::Const(c)
    }
    /// `self^n`.
    pub fn pow(self, n: u32) -> Expr {
        Expr::Pow(Box::new(self), n)
    }
    /// `f(self)`.
    pub fn apply(self, f: Univariate) -> Expr {
        Expr::Apply(f, Box::new(self))
    }
    /// `sin(self)`.
    pub fn sin(self) -> Expr {
        self.apply(Univariate::Sin)
    }
    /// `cos(self)`.
    pub fn cos(self) -> Expr {
        self.apply(Univariate::Cos)
    }
    /// `exp(self)`.
    pub fn exp(self) -> Expr {
        self.apply(Univariate::Exp)
    }
    /// `tanh(self)`.
    pub fn tanh(self) -> Expr {
        self.apply(Univariate::Tanh)
    }

    /// The expression with input `u_j` read as state `x_(offset + j)`.
    pub fn inputs_as_states(&self, offset: usize) -> Expr {
        self.inputs_mapped(&|j| Expr::State(offset + j))
    }

    /// The expression with every input `j` replaced by `f(j)`.
    pub fn inputs_mapped(&self, f: &dyn Fn(usize) -> Expr) -> Expr {
        let b = |a: &Expr| Box::new(a.inputs_mapped(f));
        match self {
            Expr::Input(j) => f(*j),
            Expr::Const(_) | Expr::Range(_) | Expr::State(_) | Expr::Param(_) => self.clone(),
            Expr::Neg(a) => Expr::Neg(b(a)),
            Expr::Pow(a, n) => Expr::Pow(b(a), *n),
            Expr::Apply(g, a) => Expr::Apply(*g, b(a)),
            Expr::Add(x, y) => Expr::Add(b(x), b(y)),
            Expr::Sub(x, y) => Expr::Sub(b(x), b(y)),
            Expr::Mul(x, y) => Expr::Mul(b(x), b(y)),
            Expr::Div(x, y) => Expr::Div(b(x), b(y)),
        }
    }

    /// Largest state, input and parameter index used, plus one each.
    pub fn arity(&self) -> (usize, usize, usize) {
        match self {
            Expr::Const(_) | Expr::Range(_) => (0, 0, 0),
            Expr::State(i) => (i + 1, 0, 0),
            Expr::Input(j) => (0, j + 1, 0),
            Expr::Param(k) => (0, 0, k + 1),
            Expr::Neg(a) | Expr::Pow(a, _) | Expr::Apply(_, a) => a.arity(),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                let (x, y) = (a.arity(), b.arity());
                (x.0.max(y.0), x.1.max(y.1), x.2.max(y.2))
            }
        }
    }

    /// Models the expression for every leaf value modelled by `env` (indices must be in
    /// range: checked once by the caller via [`Expr::arity`]). Sound under rounding.
    pub(crate) fn eval_tm(&self, env: &Env<'_>, like: &TaylorModel) -> Result<TaylorModel, TmError> {
        Ok(self.eval_noted(env, like, &mut NoTape)?.0)
    }

    /// [`Expr::eval_tm`] with its operations noted on `rec`: a state's remainder is the
    /// replay's variable of that state, an input's or parameter's stays fixed.
    pub(crate) fn eval_noted<R: Record>(
        &self,
        env: &Env<'_>,
        like: &TaylorModel,
        rec: &mut R,
    ) -> Result<(TaylorModel, R::Id), TmError> {
        let leaf = |v: &[TaylorModel], i: usize, rec: &mut R, state: bool| {
            let m = v.get(i).cloned().ok_or(TmError::BadVariable { index: i })?;
            let id = if state { rec.var(i) } else { rec.fixed(m.remainder()) };
            Ok((m, id))
        };
        let constant = |c: Interval, rec: &mut R| {
            let m = TaylorModel::constant(like.nvars(), like.order(), c)?;
            let id = rec.fixed(m.remainder());
            Ok((m, id))
        };
        let scaled = |e: &Expr, c: Interval, rec: &mut R| -> Result<(TaylorModel, R::Id), TmError> {
            let (m, id) = e.eval_noted(env, like, rec)?;
            Ok(noted(rec, m.mul_interval_ruled(c), id, id))
        };
        let reciprocal = |c: Interval| Interval::ONE.checked_div(c).map_err(|_| TmError::DivByZero);
        match self {
            Expr::Const(c) => constant(Interval::point(*c), rec),
            Expr::Range(c) => constant(*c, rec),
            Expr::State(i) => leaf(env.states, *i, rec, true),
            Expr::Input(j) => leaf(env.inputs, *j, rec, false),
            Expr::Param(k) => leaf(env.params, *k, rec, false),
            Expr::Neg(a) => {
                let (m, id) = a.eval_noted(env, like, rec)?;
                Ok((m.neg(), rec.op(Rule::Neg, id, id)))
            }
            Expr::Add(a, b) | Expr::Sub(a, b) => {
                let (x, ix) = a.eval_noted(env, like, rec)?;
                let (mut y, mut iy) = b.eval_noted(env, like, rec)?;
                if matches!(self, Expr::Sub(..)) {
                    (y, iy) = (y.neg(), rec.op(Rule::Neg, iy, iy));
                }
                Ok(noted(rec, x.add_ruled(&y)?, ix, iy))
            }
            Expr::Mul(a, b) => match (a.as_ref(), b.as_ref()) {
                (Expr::Const(c), e) | (e, Expr::Const(c)) => scaled(e, Interval::point(*c), rec),
                (Expr::Range(c), e) | (e, Expr::Range(c)) => scaled(e, *c, rec),
                _ => {
                    let (x, ix) = a.eval_noted(env, like, rec)?;
                    let (y, iy) = b.eval_noted(env, like, rec)?;
                    Ok(noted(rec, x.mul_ruled(&y, R::REPLAYED)?, ix, iy))
                }
            },
            Expr::Div(a, b) => match b.as_ref() {
                Expr::Const(c) => scaled(a, reciprocal(Interval::point(*c))?, rec),
                Expr::Range(c) => scaled(a, reciprocal(*c)?, rec),
                _ => {
                    let (x, ix) = a.eval_noted(env, like, rec)?;
                    let (y, iy) = b.eval_noted(env, like, rec)?;
                    let (r, ir) = y.compose_noted(Univariate::Recip, iy, rec)?;
                    Ok(noted(rec, x.mul_ruled(&r, R::REPLAYED)?, ix, ir))
                }
            },
            Expr::Pow(a, n) => {
                let (m, id) = a.eval_noted(env, like, rec)?;
                m.powi_noted(*n, id, rec)
            }
            Expr::Apply(f, a) => {
                let (m, id) = a.eval_noted(env, like, rec)?;
                m.compose_noted(*f, id, rec)
            }
        }
    }
}

impl Add for Expr {
    type Output = Expr;
    fn add(self, rhs: Expr) -> Expr {
        Expr::Add(Box::new(self), Box::new(rhs))
    }
}
impl Sub for Expr {
    type Output = Expr;
    fn sub(self, rhs: Expr) -> Expr {
        Expr::Sub(Box::new(self), Box::new(rhs))
    }
}
impl Mul for Expr {
    type Output = Expr;
    fn mul(self, rhs: Expr) -> Expr {
        Expr::Mul(Box::new(self), Box::new(rhs))
    }
}
impl Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::Neg(Box::new(self))
    }
}
impl Div for Expr {
    type Output = Expr;
    fn div(self, rhs: Expr) -> Expr {
        Expr::Div(Box::new(self), Box::new(rhs))
    }
}
