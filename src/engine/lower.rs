//! Plan expressions on the Taylor models of a cell: the planner's control law (networks
//! over-approximated by `nn::bounds`), mode conditions (three-valued), discrete updates,
//! and the plant's flow as a `numeric::Expr` for the validated integrator.

use super::Why;
use crate::check::model::{BinOp, Cmp, Cond, Expr, Func, IfArm, Range};
use crate::nn::Network;
use crate::nn::bounds::{Method, enclose, relu_model};
use crate::numeric::{self, Interval, TaylorModel, TmError, Univariate};
use std::cell::RefCell;

/// Network enclosures already computed: (network, arguments, output models).
type NetCache = RefCell<Vec<(usize, Vec<Expr>, Vec<TaylorModel>)>>;

/// Evaluates expressions over the states of one cell at one instant. Network calls with
/// the same arguments are enclosed once (the behavior network appears in every rule).
pub struct Eval<'a> {
    pub nets: &'a [Network],
    /// `methods[i]` over-approximates network `i` (its own or the block's method).
    pub methods: &'a [Method],
    pub states: &'a [TaylorModel],
    pub params: &'a [Interval],
    /// The planner's noise ranges: each read as any value of its range (fresh per step).
    pub noises: &'a [Interval],
    cache: NetCache,
}

fn model(e: TmError) -> Why {
    Why::Expression(e.to_string())
}

impl<'a> Eval<'a> {
    pub fn new(
        nets: &'a [Network],
        methods: &'a [Method],
        states: &'a [TaylorModel],
        params: &'a [Interval],
        noises: &'a [Interval],
    ) -> Eval<'a> {
        Eval { nets, methods, states, params, noises, cache: RefCell::new(Vec::new()) }
    }

    fn constant(&self, c: Interval) -> Result<TaylorModel, Why> {
        let like = self.states.first().ok_or_else(|| Why::Expression("a system without states".into()))?;
        TaylorModel::constant(like.nvars(), like.order(), c).map_err(model)
    }

    /// A model of `e` on the cell: every value `e` takes at a point of the cell lies in it.
    pub fn eval(&self, e: &Expr) -> Result<TaylorModel, Why> {
        match e {
            Expr::Const { lo, hi } => self.constant(Interval::from_bounds(*lo, *hi)),
            Expr::State { index } => self.states.get(*index).cloned().ok_or_else(|| bad_index("state", *index)),
            Expr::Param { index } => self.constant(*self.params.get(*index).ok_or_else(|| bad_index("param", *index))?),
            // A fresh value each step: no cell variable can carry it, so it is an interval
            // (its uses within one step lose their correlation, which is sound).
            Expr::Noise { index } => self.constant(*self.noises.get(*index).ok_or_else(|| bad_index("noise", *index))?),
            Expr::Input { .. } => Err(Why::Expression("an input inside a control expression".into())),
            Expr::Disturbance { .. } => Err(Why::Expression("a disturbance inside a control expression".into())),
            Expr::Neg { arg } => Ok(self.eval(arg)?.neg()),
            Expr::Bin { kind, lhs, rhs } => {
                if let (BinOp::Mul, Some(c)) = (kind, lhs.as_const()) {
                    return Ok(self.eval(rhs)?.mul_interval(Interval::from_bounds(c.lo, c.hi)));
                }
                if let (BinOp::Mul | BinOp::Div, Some(c)) = (kind, rhs.as_const()) {
                    let c = Interval::from_bounds(c.lo, c.hi);
                    let c = if *kind == BinOp::Div {
                        Interval::ONE.checked_div(c).map_err(|_| Why::Expression("division by zero".into()))?
                    } else {
                        c
                    };
                    return Ok(self.eval(lhs)?.mul_interval(c));
                }
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                match kind {
                    BinOp::Add => a.add(&b),
                    BinOp::Sub => a.sub(&b),
                    BinOp::Mul => a.mul(&b),
                    BinOp::Div => a.div(&b),
                }
                .map_err(model)
            }
            Expr::Pow { base, exp } => {
                let p = self.eval(base)?.powi_nonneg(exp.unsigned_abs()).map_err(model)?;
                if *exp < 0 { p.recip().map_err(model) } else { Ok(p) }
            }
            Expr::Call { func, args } => self.call(*func, args),
            Expr::Net { net, args, output } => {
                let outs = self.network(*net, args)?;
                outs.get(*output).cloned().ok_or_else(|| bad_index("network output", *output))
            }
            Expr::If { arms, otherwise } => self.conditional(arms, otherwise),
        }
    }

    /// The arm that holds on the whole cell; where the cell straddles conditions, the
    /// interval hull of every branch that may be taken (sound, and tight once the cell is
    /// split along the condition).
    fn conditional(&self, arms: &[IfArm], otherwise: &Expr) -> Result<TaylorModel, Why> {
        let mut taken: Vec<&Expr> = Vec::new();
        let mut decided = false;
        for a in arms {
            match self.truth(&a.cond)? {
                Some(false) => continue,
                Some(true) => {
                    taken.push(&a.value);
                    decided = true;
                    break;
                }
                None => taken.push(&a.value),
            }
        }
        if !decided {
            taken.push(otherwise);
        }
        if let [one] = taken.as_slice() {
            return self.eval(one);
        }
        let mut hull: Option<Interval> = None;
        for e in taken {
            let b = self.eval(e)?.bound();
            hull = Some(hull.map_or(b, |h| h.hull(b)));
        }
        self.constant(hull.unwrap_or(Interval::ZERO))
    }

    fn call(&self, func: Func, args: &[Expr]) -> Result<TaylorModel, Why> {
        let arg = |i: usize| args.get(i).ok_or_else(|| bad_index("argument", i)).and_then(|a| self.eval(a));
        let unary = |f: Univariate| arg(0)?.compose(f).map_err(model);
        match func {
            // abs x = 2 relu(x) - x; min(a, b) = a - relu(a - b); max(a, b) = a + relu(b - a);
            // min and max of several arguments fold from the left, clamp(x, lo, hi) is
            // min(max(x, lo), hi) (`crate::check::model::Func` defines them).
            Func::Abs => {
                let x = arg(0)?;
                relu(&x)?.mul_scalar(2.0).sub(&x).map_err(model)
            }
            Func::Min | Func::Max => {
                let f = if func == Func::Min { min } else { max };
                let mut acc = arg(0)?;
                for i in 1..args.len() {
                    acc = f(&acc, &arg(i)?)?;
                }
                Ok(acc)
            }
            Func::Clamp => min(&max(&arg(0)?, &arg(1)?)?, &arg(2)?),
            Func::Sin => unary(Univariate::Sin),
            Func::Cos => unary(Univariate::Cos),
            Func::Exp => unary(Univariate::Exp),
            Func::Tanh => unary(Univariate::Tanh),
            Func::Sqrt => unary(Univariate::Sqrt),
        }
    }

    fn network(&self, net: usize, args: &[Expr]) -> Result<Vec<TaylorModel>, Why> {
        if let Some((_, _, outs)) = self.cache.borrow().iter().find(|(n, a, _)| *n == net && a == args) {
            return Ok(outs.clone());
        }
        let network = self.nets.get(net).ok_or_else(|| bad_index("network", net))?;
        let method = *self.methods.get(net).ok_or_else(|| bad_index("network method", net))?;
        let inputs: Vec<TaylorModel> = args.iter().map(|a| self.eval(a)).collect::<Result<_, _>>()?;
        let outs = enclose(network, &inputs, method).map_err(|e| Why::Network(e.to_string()))?;
        self.cache.borrow_mut().push((net, args.to_vec(), outs.clone()));
        Ok(outs)
    }

    /// Whether `c` holds at every point of the cell (`Some(true)`), at none
    /// (`Some(false)`), or is undecided (`None`).
    pub fn truth(&self, c: &Cond) -> Result<Option<bool>, Why> {
        match c {
            Cond::Cmp { lhs, cmp, rhs } => {
                let d = self.eval(lhs)?.sub(&self.eval(rhs)?).map_err(model)?.bound();
                let (lo, hi) = (d.lo(), d.hi());
                Ok(match cmp {
                    Cmp::Le if hi <= 0.0 => Some(true),
                    Cmp::Le if lo > 0.0 => Some(false),
                    Cmp::Lt if hi < 0.0 => Some(true),
                    Cmp::Lt if lo >= 0.0 => Some(false),
                    Cmp::Ge if lo >= 0.0 => Some(true),
                    Cmp::Ge if hi < 0.0 => Some(false),
                    Cmp::Gt if lo > 0.0 => Some(true),
                    Cmp::Gt if hi <= 0.0 => Some(false),
                    Cmp::Eq if lo == 0.0 && hi == 0.0 => Some(true),
                    Cmp::Eq if !d.contains_zero() => Some(false),
                    _ => None,
                })
            }
            Cond::And { args } => {
                let mut all = Some(true);
                for a in args {
                    match self.truth(a)? {
                        Some(false) => return Ok(Some(false)),
                        None => all = None,
                        Some(true) => {}
                    }
                }
                Ok(all)
            }
            Cond::Or { args } => {
                let mut none = Some(false);
                for a in args {
                    match self.truth(a)? {
                        Some(true) => return Ok(Some(true)),
                        None => none = None,
                        Some(false) => {}
                    }
                }
                Ok(none)
            }
            Cond::Not { arg } => Ok(self.truth(arg)?.map(|t| !t)),
        }
    }
}

fn bad_index(what: &str, i: usize) -> Why {
    Why::Expression(format!("{what} {i} is out of range (the plan is inconsistent)"))
}

/// A model of `relu(x)` for every function modelled by `x` (the networks' relaxation,
/// [`relu_model`], on the model's range).
pub fn relu(x: &TaylorModel) -> Result<TaylorModel, Why> {
    let r = x.bound();
    if !r.is_bounded() {
        return Err(Why::Expression("an unbounded range inside abs/min/max/clamp".into()));
    }
    relu_model(x, r).map_err(model)
}

fn min(a: &TaylorModel, b: &TaylorModel) -> Result<TaylorModel, Why> {
    a.sub(&relu(&a.sub(b).map_err(model)?)?).map_err(model)
}

fn max(a: &TaylorModel, b: &TaylorModel) -> Result<TaylorModel, Why> {
    a.add(&relu(&b.sub(a).map_err(model)?)?).map_err(model)
}

/// Saturates `u` to the input's bounds, `min(max(u, lo), hi)` as in `clamp`, where each
/// bound is the interval holding its exact decimal (`0.1` is not a double). Where the
/// relaxation of the saturation is wider than the saturated range itself, that range
/// is the tighter model (a constant).
pub fn saturate(u: &TaylorModel, bounds: &Range) -> Result<TaylorModel, Why> {
    let (lo, hi) =
        (Interval::from_bounds(bounds.lo.lo, bounds.lo.hi), Interval::from_bounds(bounds.hi.lo, bounds.hi.hi));
    let r = u.bound();
    if r.lo() >= lo.hi() && r.hi() <= hi.lo() {
        return Ok(u.clone());
    }
    let c = |v: Interval| TaylorModel::constant(u.nvars(), u.order(), v).map_err(model);
    let relaxed = min(&max(u, &c(lo)?)?, &c(hi)?)?;
    // Every saturated value lies in [max(lo, u), min(hi, u)] (monotone in each argument).
    // (The smallest value takes the smallest exact bounds, the largest the largest.)
    let clip = Interval::from_bounds(r.lo().max(lo.lo()).min(hi.lo()), r.hi().max(lo.hi()).min(hi.hi()));
    if clip.width_up() < relaxed.bound().width_up() { c(clip) } else { Ok(relaxed) }
}

/// The plant's right-hand side for the validated integrator. Functions that are not
/// smooth (`abs`, `min`, `max`, `clamp`) and networks are not supported inside `der`.
/// Disturbance `j` becomes integrator input `inputs + j` (after the `inputs` control
/// inputs), which the engine feeds as a time-varying signal.
pub fn flow_expr(e: &Expr, inputs: usize) -> Result<numeric::Expr, Why> {
    let flow_expr = |e: &Expr| flow_expr(e, inputs);
    use numeric::Expr as F;
    let unsupported = |what: &str| Why::Unsupported(format!("`{what}` inside the dynamics (der)"));
    Ok(match e {
        Expr::Const { lo, hi } if lo == hi => F::Const(*lo),
        Expr::Const { lo, hi } => F::Range(Interval::from_bounds(*lo, *hi)),
        Expr::State { index } => F::State(*index),
        Expr::Input { index } => F::Input(*index),
        Expr::Param { index } => F::Param(*index),
        Expr::Disturbance { index } => F::Input(inputs + *index),
        Expr::Noise { .. } => return Err(unsupported("sensor noise")),
        Expr::Neg { arg } => F::Neg(Box::new(flow_expr(arg)?)),
        Expr::Bin { kind, lhs, rhs } => {
            let (a, b) = (Box::new(flow_expr(lhs)?), Box::new(flow_expr(rhs)?));
            match kind {
                BinOp::Add => F::Add(a, b),
                BinOp::Sub => F::Sub(a, b),
                BinOp::Mul => F::Mul(a, b),
                BinOp::Div => F::Div(a, b),
            }
        }
        Expr::Pow { base, exp } => {
            let p = F::Pow(Box::new(flow_expr(base)?), exp.unsigned_abs());
            if *exp < 0 { F::Div(Box::new(F::Const(1.0)), Box::new(p)) } else { p }
        }
        Expr::Call { func, args } => {
            let f = match func {
                Func::Sin => Univariate::Sin,
                Func::Cos => Univariate::Cos,
                Func::Exp => Univariate::Exp,
                Func::Tanh => Univariate::Tanh,
                Func::Sqrt => Univariate::Sqrt,
                Func::Abs => return Err(unsupported("abs")),
                Func::Min => return Err(unsupported("min")),
                Func::Max => return Err(unsupported("max")),
                Func::Clamp => return Err(unsupported("clamp")),
            };
            let a = args.first().ok_or_else(|| bad_index("argument", 0))?;
            F::Apply(f, Box::new(flow_expr(a)?))
        }
        Expr::Net { .. } => return Err(unsupported("a network")),
        Expr::If { .. } => return Err(unsupported("a conditional expression")),
    })
}
