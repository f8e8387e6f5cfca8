//! Expression trees compiled once to a flat instruction list over a structure-of-arrays
//! register file: every register holds one value per lane ([`LANES`] trajectories), and
//! every instruction is a loop over the lanes that the compiler vectorises.
//!
//! Register layout of one closed loop: states, then inputs, then parameters, then the
//! temporaries of every program (each program owns its own temporaries).
// Lane loops index several structure-of-arrays registers by the same lane on purpose.
#![allow(clippy::needless_range_loop)]

use crate::check::model::{BinOp, Cmp, Cond, Expr, Func};
use crate::check::netfile::Activation;

/// Trajectories advanced together.
pub const LANES: usize = 64;

/// One register: a value per lane.
pub type Lane = [f64; LANES];

/// Lanes summed together in registers by the network kernel.
const CHUNK: usize = 16;

/// The value a simulation uses for a constant `[lo, hi]`: its midpoint (exactly `lo` for a
/// point; always inside the interval).
pub fn mid(lo: f64, hi: f64) -> f64 {
    if lo == hi { lo } else { lo + 0.5 * (hi - lo) }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Un {
    Neg,
    Abs,
    Sin,
    Cos,
    Exp,
    Tanh,
    Sqrt,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Bi {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
    Cmp(Cmp),
}

#[derive(Debug, Clone, PartialEq)]
enum Op {
    Const {
        dst: usize,
        v: f64,
    },
    Copy {
        dst: usize,
        a: usize,
    },
    Un {
        dst: usize,
        a: usize,
        f: Un,
    },
    Bin {
        dst: usize,
        a: usize,
        b: usize,
        f: Bi,
    },
    Powi {
        dst: usize,
        a: usize,
        e: i32,
    },
    /// `dst = if c != 0 { a } else { b }` lane by lane.
    Select {
        dst: usize,
        c: usize,
        a: usize,
        b: usize,
    },
    /// Outputs of network `net` at the registers `args`, into `dst..dst + outputs`.
    Net {
        net: usize,
        args: Vec<usize>,
        dst: usize,
    },
}

/// A compiled program: instructions and the registers holding its results.
#[derive(Debug, Clone, Default)]
pub struct Prog {
    ops: Vec<Op>,
    /// Register of each requested result, in request order.
    pub results: Vec<usize>,
}

/// A network in the simulator's batched form.
#[derive(Debug, Clone)]
pub struct BatchNet {
    inputs: usize,
    layers: Vec<BatchLayer>,
    input_offset: Vec<f64>,
    input_scale: Vec<f64>,
    output_offset: Vec<f64>,
    output_scale: Vec<f64>,
    widest: usize,
}

#[derive(Debug, Clone)]
struct BatchLayer {
    rows: usize,
    cols: usize,
    weights: Vec<f64>,
    bias: Vec<f64>,
    activation: Activation,
}

impl BatchNet {
    pub fn new(n: &crate::nn::Network) -> BatchNet {
        let layers: Vec<BatchLayer> = n
            .layers
            .iter()
            .map(|l| BatchLayer {
                rows: l.rows,
                cols: l.cols,
                weights: l.weights.clone(),
                bias: l.bias.clone(),
                activation: l.activation,
            })
            .collect();
        let widest = layers.iter().map(|l| l.rows).chain([n.inputs]).max().unwrap_or(0);
        BatchNet {
            inputs: n.inputs,
            layers,
            input_offset: n.input_offset.clone(),
            input_scale: n.input_scale.clone(),
            output_offset: n.output_offset.clone(),
            output_scale: n.output_scale.clone(),
            widest,
        }
    }

    pub fn inputs(&self) -> usize {
        self.inputs
    }

    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.rows)
    }

    /// Multiply-adds per point (for FLOP counts).
    pub fn macs(&self) -> usize {
        self.layers.iter().map(|l| l.rows * l.cols).sum()
    }

    /// Number of transcendental activations per point.
    pub fn transcendentals(&self) -> usize {
        self.layers
            .iter()
            .filter(|l| matches!(l.activation, Activation::Tanh | Activation::Sigmoid))
            .map(|l| l.rows)
            .sum()
    }

    /// Evaluates every lane with the same operations in the same order as
    /// `crate::nn::Network::eval` (so a lane gives the same bits as one point there).
    pub(super) fn eval_lanes(&self, regs: &mut [Lane], args: &[usize], dst: usize, s: &mut NetScratch) {
        let w = self.widest;
        if s.a.len() < w {
            s.a.resize(w, [0.0; LANES]);
            s.b.resize(w, [0.0; LANES]);
        }
        for (j, &r) in args.iter().enumerate() {
            let (o, sc) = (self.input_offset[j], self.input_scale[j]);
            let x = &regs[r];
            let a = &mut s.a[j];
            for l in 0..LANES {
                a[l] = (x[l] - o) * sc;
            }
        }
        for layer in &self.layers {
            let cols = layer.cols;
            for i in 0..layer.rows {
                let bias = layer.bias[i];
                let row = &layer.weights[i * cols..(i + 1) * cols];
                let z = &mut s.b[i];
                // Lanes in register-sized chunks: the accumulator stays in registers while
                // the row is summed (bias first, then the inputs in order, as in `nn`).
                for c in (0..LANES).step_by(CHUNK) {
                    let mut acc = [bias; CHUNK];
                    for (wij, aj) in row.iter().zip(&s.a[..cols]) {
                        let x = &aj[c..c + CHUNK];
                        for l in 0..CHUNK {
                            acc[l] += wij * x[l];
                        }
                    }
                    z[c..c + CHUNK].copy_from_slice(&acc);
                }
                activate(layer.activation, z);
            }
            std::mem::swap(&mut s.a, &mut s.b);
        }
        for i in 0..self.outputs() {
            let (o, sc) = (self.output_offset[i], self.output_scale[i]);
            let y = &s.a[i];
            let d = &mut regs[dst + i];
            for l in 0..LANES {
                d[l] = sc * (y[l] - o);
            }
        }
    }
}

#[allow(clippy::disallowed_methods)]
fn activate(a: Activation, z: &mut Lane) {
    match a {
        // A plain compare (one instruction; NaN -> 0 as `f64::max` gives; only the sign
        // of a zero result may differ from it, which no later sum can see but `-0 + -0`).
        Activation::Relu => z.iter_mut().for_each(|v| *v = if *v > 0.0 { *v } else { 0.0 }),
        Activation::Tanh => z.iter_mut().for_each(|v| *v = v.tanh()),
        Activation::Sigmoid => z.iter_mut().for_each(|v| *v = 1.0 / (1.0 + (-*v).exp())),
        Activation::Linear => {}
    }
}

/// Per-thread scratch of network evaluation.
#[derive(Debug, Clone, Default)]
pub struct NetScratch {
    a: Vec<Lane>,
    b: Vec<Lane>,
}

impl Prog {
    /// Runs the program on every lane of `regs`.
    #[allow(clippy::disallowed_methods)]
    pub fn run(&self, regs: &mut [Lane], nets: &[BatchNet], s: &mut NetScratch) {
        for op in &self.ops {
            match op {
                Op::Const { dst, v } => regs[*dst] = [*v; LANES],
                Op::Copy { dst, a } => {
                    let (lo, hi) = regs.split_at_mut(*dst);
                    hi[0] = lo[*a];
                }
                Op::Un { dst, a, f } => {
                    // Every destination is above its operands (the compiler allocates it
                    // after them), so the register file splits without copies.
                    let (lo, hi) = regs.split_at_mut(*dst);
                    let (x, d) = (&lo[*a], &mut hi[0]);
                    match f {
                        Un::Neg => (0..LANES).for_each(|l| d[l] = -x[l]),
                        Un::Abs => (0..LANES).for_each(|l| d[l] = x[l].abs()),
                        Un::Sin => (0..LANES).for_each(|l| d[l] = x[l].sin()),
                        Un::Cos => (0..LANES).for_each(|l| d[l] = x[l].cos()),
                        Un::Exp => (0..LANES).for_each(|l| d[l] = x[l].exp()),
                        Un::Tanh => (0..LANES).for_each(|l| d[l] = x[l].tanh()),
                        Un::Sqrt => (0..LANES).for_each(|l| d[l] = x[l].sqrt()),
                        Un::Not => (0..LANES).for_each(|l| d[l] = 1.0 - x[l]),
                    }
                }
                Op::Bin { dst, a, b, f } => {
                    let (lo, hi) = regs.split_at_mut(*dst);
                    let (x, y, d) = (&lo[*a], &lo[*b], &mut hi[0]);
                    match f {
                        Bi::Add => (0..LANES).for_each(|l| d[l] = x[l] + y[l]),
                        Bi::Sub => (0..LANES).for_each(|l| d[l] = x[l] - y[l]),
                        Bi::Mul => (0..LANES).for_each(|l| d[l] = x[l] * y[l]),
                        Bi::Div => (0..LANES).for_each(|l| d[l] = x[l] / y[l]),
                        Bi::Min => (0..LANES).for_each(|l| d[l] = x[l].min(y[l])),
                        Bi::Max => (0..LANES).for_each(|l| d[l] = x[l].max(y[l])),
                        Bi::Cmp(c) => {
                            let c = *c;
                            (0..LANES).for_each(|l| d[l] = if compare(x[l], c, y[l]) { 1.0 } else { 0.0 })
                        }
                    }
                }
                Op::Powi { dst, a, e } => {
                    let (lo, hi) = regs.split_at_mut(*dst);
                    let (x, d) = (&lo[*a], &mut hi[0]);
                    match *e {
                        // one correctly rounded product, as powi computes it, without the libcall
                        2 => (0..LANES).for_each(|l| d[l] = x[l] * x[l]),
                        e => (0..LANES).for_each(|l| d[l] = x[l].powi(e)),
                    }
                }
                Op::Select { dst, c, a, b } => {
                    let (lo, hi) = regs.split_at_mut(*dst);
                    let (k, x, y, d) = (&lo[*c], &lo[*a], &lo[*b], &mut hi[0]);
                    (0..LANES).for_each(|l| d[l] = if k[l] != 0.0 { x[l] } else { y[l] });
                }
                Op::Net { net, args, dst } => {
                    if let Some(n) = nets.get(*net) {
                        n.eval_lanes(regs, args, *dst, s);
                    }
                }
            }
        }
    }

    /// Arithmetic operations per lane of one run, and the networks it calls (for FLOP counts).
    pub fn cost(&self) -> (usize, Vec<usize>) {
        let mut flops = 0;
        let mut nets = Vec::new();
        for op in &self.ops {
            match op {
                Op::Un { .. } | Op::Bin { .. } | Op::Powi { .. } | Op::Select { .. } => flops += 1,
                Op::Net { net, .. } => nets.push(*net),
                Op::Const { .. } | Op::Copy { .. } => {}
            }
        }
        (flops, nets)
    }
}

fn compare(x: f64, c: Cmp, y: f64) -> bool {
    match c {
        Cmp::Le => x <= y,
        Cmp::Lt => x < y,
        Cmp::Ge => x >= y,
        Cmp::Gt => x > y,
        Cmp::Eq => x == y,
    }
}

/// Why a plan cannot be simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct CompileError(pub String);

impl std::fmt::Display for CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Compiles programs into one shared register file. Registers below `fixed` are the
/// states, inputs and parameters; every program gets fresh temporaries above.
pub struct Compiler<'a> {
    pub states: usize,
    pub inputs: usize,
    pub params: usize,
    /// (inputs, outputs) per network.
    pub nets: &'a [(usize, usize)],
    next: usize,
}

/// A program under construction: its ops and the network calls already made (for reuse).
struct Build {
    ops: Vec<Op>,
    calls: Vec<(usize, Vec<Expr>, usize)>,
}

impl<'a> Compiler<'a> {
    pub fn new(states: usize, inputs: usize, params: usize, nets: &'a [(usize, usize)]) -> Compiler<'a> {
        Compiler { states, inputs, params, nets, next: states + inputs + params }
    }

    /// Total registers used so far.
    pub fn registers(&self) -> usize {
        self.next
    }

    pub fn input_reg(&self, i: usize) -> usize {
        self.states + i
    }

    pub fn param_reg(&self, p: usize) -> usize {
        self.states + self.inputs + p
    }

    fn temp(&mut self) -> usize {
        self.next += 1;
        self.next - 1
    }

    /// One program computing every expression of `exprs` and every condition of `conds`
    /// (1.0 when it holds, 0.0 otherwise): results in that order. A network called twice
    /// with the same arguments is evaluated once.
    pub fn program(&mut self, exprs: &[&Expr], conds: &[&Cond]) -> Result<Prog, CompileError> {
        let mut b = Build { ops: Vec::new(), calls: Vec::new() };
        let mut results = Vec::new();
        for e in exprs {
            let r = self.expr(&mut b, e)?;
            // Results live in their own register so that callers may read them after
            // other programs overwrote the state registers.
            let d = self.temp();
            b.ops.push(Op::Copy { dst: d, a: r });
            results.push(d);
        }
        for c in conds {
            results.push(self.cond(&mut b, c)?);
        }
        Ok(Prog { ops: b.ops, results })
    }

    /// The index, then all outputs of every network of `nets` at `args` (a behavior
    /// layer's list of networks), as results.
    pub fn switch_outputs(&mut self, nets: &[usize], index: &Expr, args: &[Expr]) -> Result<Prog, CompileError> {
        let mut b = Build { ops: Vec::new(), calls: Vec::new() };
        let r = self.expr(&mut b, index)?;
        let idx = self.temp();
        b.ops.push(Op::Copy { dst: idx, a: r });
        let mut results = vec![idx];
        for net in nets {
            let first = self.call(&mut b, *net, args)?;
            let outs = self.nets.get(*net).map_or(0, |n| n.1);
            results.extend(first..first + outs);
        }
        Ok(Prog { ops: b.ops, results })
    }

    /// All outputs of network `net` at `args` (for argmax), as results.
    pub fn net_outputs(&mut self, net: usize, args: &[Expr]) -> Result<Prog, CompileError> {
        let mut b = Build { ops: Vec::new(), calls: Vec::new() };
        let first = self.call(&mut b, net, args)?;
        let outs = self.nets.get(net).map_or(0, |n| n.1);
        Ok(Prog { ops: b.ops, results: (first..first + outs).collect() })
    }

    fn call(&mut self, b: &mut Build, net: usize, args: &[Expr]) -> Result<usize, CompileError> {
        if let Some((_, _, dst)) = b.calls.iter().find(|(n, a, _)| *n == net && a.as_slice() == args) {
            return Ok(*dst);
        }
        let (ni, no) = *self.nets.get(net).ok_or_else(|| CompileError(format!("network {net} is not in the plan")))?;
        if ni != args.len() {
            return Err(CompileError(format!("network {net} takes {ni} inputs, the call gives {}", args.len())));
        }
        let regs = args.iter().map(|a| self.expr(b, a)).collect::<Result<Vec<_>, _>>()?;
        let dst = self.next;
        self.next += no;
        b.ops.push(Op::Net { net, args: regs, dst });
        b.calls.push((net, args.to_vec(), dst));
        Ok(dst)
    }

    fn un(&mut self, b: &mut Build, a: usize, f: Un) -> usize {
        let dst = self.temp();
        b.ops.push(Op::Un { dst, a, f });
        dst
    }

    fn bin(&mut self, b: &mut Build, a: usize, c: usize, f: Bi) -> usize {
        let dst = self.temp();
        b.ops.push(Op::Bin { dst, a, b: c, f });
        dst
    }

    fn expr(&mut self, b: &mut Build, e: &Expr) -> Result<usize, CompileError> {
        let check = |i: usize, n: usize, what: &str| {
            if i < n { Ok(()) } else { Err(CompileError(format!("{what} {i} is out of range"))) }
        };
        Ok(match e {
            Expr::Const { lo, hi } => {
                let dst = self.temp();
                b.ops.push(Op::Const { dst, v: mid(*lo, *hi) });
                dst
            }
            Expr::State { index } => {
                check(*index, self.states, "state")?;
                *index
            }
            Expr::Input { index } => {
                check(*index, self.inputs, "input")?;
                self.input_reg(*index)
            }
            Expr::Param { index } => {
                check(*index, self.params, "parameter")?;
                self.param_reg(*index)
            }
            // `Loop::new` turns them into input and parameter registers first.
            Expr::Disturbance { .. } | Expr::Noise { .. } => {
                return Err(CompileError("a disturbance or noise the loop did not place".into()));
            }
            Expr::Neg { arg } => {
                let a = self.expr(b, arg)?;
                self.un(b, a, Un::Neg)
            }
            Expr::Bin { kind, lhs, rhs } => {
                let (x, y) = (self.expr(b, lhs)?, self.expr(b, rhs)?);
                let f = match kind {
                    BinOp::Add => Bi::Add,
                    BinOp::Sub => Bi::Sub,
                    BinOp::Mul => Bi::Mul,
                    BinOp::Div => Bi::Div,
                };
                self.bin(b, x, y, f)
            }
            Expr::Pow { base, exp } => {
                let a = self.expr(b, base)?;
                let dst = self.temp();
                b.ops.push(Op::Powi { dst, a, e: *exp });
                dst
            }
            Expr::Call { func, args } => {
                let regs = args.iter().map(|a| self.expr(b, a)).collect::<Result<Vec<_>, _>>()?;
                let first = *regs.first().ok_or_else(|| CompileError("a call without arguments".into()))?;
                let unary = |f| -> Result<Un, CompileError> {
                    if regs.len() == 1 { Ok(f) } else { Err(CompileError(format!("{func:?} takes one argument"))) }
                };
                match func {
                    Func::Abs => self.un(b, first, unary(Un::Abs)?),
                    Func::Sin => self.un(b, first, unary(Un::Sin)?),
                    Func::Cos => self.un(b, first, unary(Un::Cos)?),
                    Func::Exp => self.un(b, first, unary(Un::Exp)?),
                    Func::Tanh => self.un(b, first, unary(Un::Tanh)?),
                    Func::Sqrt => self.un(b, first, unary(Un::Sqrt)?),
                    Func::Min | Func::Max => {
                        let f = if *func == Func::Min { Bi::Min } else { Bi::Max };
                        let mut acc = first;
                        for r in &regs[1..] {
                            acc = self.bin(b, acc, *r, f);
                        }
                        acc
                    }
                    Func::Clamp => {
                        if regs.len() != 3 {
                            return Err(CompileError("clamp takes three arguments".into()));
                        }
                        let lo = self.bin(b, regs[0], regs[1], Bi::Max);
                        self.bin(b, lo, regs[2], Bi::Min)
                    }
                }
            }
            Expr::Net { net, args, output } => {
                let first = self.call(b, *net, args)?;
                let outs = self.nets.get(*net).map_or(0, |n| n.1);
                if *output >= outs {
                    return Err(CompileError(format!("network {net} has no output {output}")));
                }
                first + output
            }
            Expr::If { arms, otherwise } => {
                let mut acc = self.expr(b, otherwise)?;
                for arm in arms.iter().rev() {
                    let (c, a) = (self.cond(b, &arm.cond)?, self.expr(b, &arm.value)?);
                    let dst = self.temp();
                    b.ops.push(Op::Select { dst, c, a, b: acc });
                    acc = dst;
                }
                acc
            }
        })
    }

    fn cond(&mut self, b: &mut Build, c: &Cond) -> Result<usize, CompileError> {
        Ok(match c {
            Cond::Cmp { lhs, cmp, rhs } => {
                let (x, y) = (self.expr(b, lhs)?, self.expr(b, rhs)?);
                self.bin(b, x, y, Bi::Cmp(*cmp))
            }
            Cond::And { args } | Cond::Or { args } => {
                let f = if matches!(c, Cond::And { .. }) { Bi::Min } else { Bi::Max };
                let mut acc: Option<usize> = None;
                for a in args {
                    let r = self.cond(b, a)?;
                    acc = Some(match acc {
                        None => r,
                        Some(p) => self.bin(b, p, r, f),
                    });
                }
                match acc {
                    Some(r) => r,
                    None => {
                        let dst = self.temp();
                        let v = if matches!(c, Cond::And { .. }) { 1.0 } else { 0.0 };
                        b.ops.push(Op::Const { dst, v });
                        dst
                    }
                }
            }
            Cond::Not { arg } => {
                let r = self.cond(b, arg)?;
                self.un(b, r, Un::Not)
            }
        })
    }
}

/// The value of a state-, input- and parameter-free expression (constants at their
/// midpoints), or `None` when it reads a variable or calls a network.
#[allow(clippy::disallowed_methods)]
pub fn constant_value(e: &Expr) -> Option<f64> {
    Some(match e {
        Expr::Const { lo, hi } => mid(*lo, *hi),
        Expr::State { .. }
        | Expr::Input { .. }
        | Expr::Param { .. }
        | Expr::Disturbance { .. }
        | Expr::Noise { .. }
        | Expr::Net { .. }
        | Expr::If { .. } => {
            return None;
        }
        Expr::Neg { arg } => -constant_value(arg)?,
        Expr::Bin { kind, lhs, rhs } => {
            let (x, y) = (constant_value(lhs)?, constant_value(rhs)?);
            match kind {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => x / y,
            }
        }
        Expr::Pow { base, exp } => constant_value(base)?.powi(*exp),
        Expr::Call { func, args } => {
            let v = args.iter().map(constant_value).collect::<Option<Vec<f64>>>()?;
            let x = *v.first()?;
            match func {
                Func::Abs => x.abs(),
                Func::Sin => x.sin(),
                Func::Cos => x.cos(),
                Func::Exp => x.exp(),
                Func::Tanh => x.tanh(),
                Func::Sqrt => x.sqrt(),
                Func::Min => v.iter().copied().fold(x, f64::min),
                Func::Max => v.iter().copied().fold(x, f64::max),
                Func::Clamp => x.max(*v.get(1)?).min(*v.get(2)?),
            }
        }
    })
}

/// True when `e` reads no state (it may read inputs, parameters and networks of those).
pub fn state_free(e: &Expr) -> bool {
    match e {
        Expr::State { .. } => false,
        Expr::Const { .. }
        | Expr::Input { .. }
        | Expr::Param { .. }
        | Expr::Disturbance { .. }
        | Expr::Noise { .. } => true,
        Expr::Neg { arg } => state_free(arg),
        Expr::Bin { lhs, rhs, .. } => state_free(lhs) && state_free(rhs),
        Expr::Pow { base, .. } => state_free(base),
        Expr::Call { args, .. } | Expr::Net { args, .. } => args.iter().all(state_free),
        Expr::If { arms, otherwise } => {
            state_free(otherwise) && arms.iter().all(|a| state_free(&a.value) && cond_state_free(&a.cond))
        }
    }
}

fn cond_state_free(c: &Cond) -> bool {
    match c {
        Cond::Cmp { lhs, rhs, .. } => state_free(lhs) && state_free(rhs),
        Cond::And { args } | Cond::Or { args } => args.iter().all(cond_state_free),
        Cond::Not { arg } => cond_state_free(arg),
    }
}
