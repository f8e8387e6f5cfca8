//! The generator's own expression trees: printed as `.hnn` source with as few parentheses
//! as the grammar allows (so the parser's precedence rules are exercised), and evaluated
//! here in plain `f64` (so the checker's lowering can be compared with what was written).
// A plain reference evaluator: f64 `sin`, `cos`, ... are what it is meant to compute.
#![allow(clippy::disallowed_methods)]

use std::fmt::Write as _;

/// An expression as the generator writes it.
#[derive(Debug, Clone, PartialEq)]
pub enum E {
    /// A non-negative decimal literal, as written (`0.1`, `12`, `2.5e-1`).
    Num(String),
    /// A state, parameter or constant, or inside behavior rules the behavior network's
    /// (single) output.
    Var(String),
    /// Output `i` of the behavior network inside its rules: `mu[1]`.
    Out(String, usize),
    Neg(Box<E>),
    /// `+`, `-`, `*`, `/`.
    Bin(char, Box<E>, Box<E>),
    /// `base ^ exp`, a whole positive exponent.
    Pow(Box<E>, u32),
    /// `abs`, `min`, `max`, `clamp`, `sin`, `cos`, `exp`, `tanh`, `sqrt`.
    Call(&'static str, Vec<E>),
    /// A network call, with an output index for a multi-output network.
    Net(String, Vec<E>, Option<usize>),
    /// `if C1 then A elseif C2 then B else D`.
    If(Vec<(Cond, E)>, Box<E>),
}

/// One comparison, possibly a chain (`a < x <= b`), possibly negated (`not a < b`).
#[derive(Debug, Clone, PartialEq)]
pub struct Cmp {
    pub not: bool,
    pub operands: Vec<E>,
    pub ops: Vec<&'static str>,
}

/// A condition as the grammar has it: `or` of `and` of (negated) comparisons.
#[derive(Debug, Clone, PartialEq)]
pub struct Cond(pub Vec<Vec<Cmp>>);

impl Cond {
    pub fn cmp(lhs: E, op: &'static str, rhs: E) -> Cond {
        Cond(vec![vec![Cmp { not: false, operands: vec![lhs, rhs], ops: vec![op] }]])
    }
}

pub fn num(text: impl Into<String>) -> E {
    E::Num(text.into())
}

pub fn var(name: &str) -> E {
    E::Var(name.to_string())
}

/// A decimal constant with sign (negative ones as unary minus).
pub fn signed(text: &str) -> E {
    match text.strip_prefix('-') {
        Some(t) => E::Neg(Box::new(E::Num(t.to_string()))),
        None => E::Num(text.to_string()),
    }
}

pub fn bin(op: char, a: E, b: E) -> E {
    E::Bin(op, Box::new(a), Box::new(b))
}

fn prec(e: &E) -> u8 {
    match e {
        E::If(..) => 0,
        E::Bin('+' | '-', ..) => 1,
        E::Bin(..) => 2,
        E::Neg(_) => 3,
        E::Pow(..) => 4,
        _ => 5,
    }
}

/// `e` printed where an operand of precedence at least `min` is needed.
fn operand(e: &E, min: u8, out: &mut String) {
    if prec(e) < min {
        out.push('(');
        print(e, out);
        out.push(')');
    } else {
        print(e, out);
    }
}

pub fn print(e: &E, out: &mut String) {
    match e {
        E::Num(t) | E::Var(t) => out.push_str(t),
        E::Out(n, i) => {
            let _ = write!(out, "{n}[{i}]");
        }
        E::Neg(a) => {
            out.push('-');
            operand(a, 3, out);
        }
        E::Bin(op, a, b) => {
            let p = if matches!(op, '+' | '-') { 1 } else { 2 };
            operand(a, p, out);
            let _ = write!(out, " {op} ");
            // The right operand binds tighter: the tree's shape is kept exactly (floating
            // point addition is not associative).
            operand(b, p + 1, out);
        }
        E::Pow(a, k) => {
            operand(a, 5, out);
            let _ = write!(out, "^{k}");
        }
        E::Call(f, args) => {
            out.push_str(f);
            list(args, out);
        }
        E::Net(n, args, idx) => {
            out.push_str(n);
            list(args, out);
            if let Some(i) = idx {
                let _ = write!(out, "[{i}]");
            }
        }
        E::If(arms, otherwise) => {
            for (k, (c, v)) in arms.iter().enumerate() {
                out.push_str(if k == 0 { "if " } else { " elseif " });
                print_cond(c, out);
                out.push_str(" then ");
                operand(v, 1, out);
            }
            out.push_str(" else ");
            operand(otherwise, 1, out);
        }
    }
}

fn list(args: &[E], out: &mut String) {
    out.push('(');
    for (k, a) in args.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        operand(a, 1, out);
    }
    out.push(')');
}

pub fn print_cond(c: &Cond, out: &mut String) {
    for (i, conj) in c.0.iter().enumerate() {
        if i > 0 {
            out.push_str(" or ");
        }
        for (j, cmp) in conj.iter().enumerate() {
            if j > 0 {
                out.push_str(" and ");
            }
            if cmp.not {
                out.push_str("not ");
            }
            for (k, e) in cmp.operands.iter().enumerate() {
                if k > 0 {
                    let _ = write!(out, " {} ", cmp.ops[k - 1]);
                }
                operand(e, 1, out);
            }
        }
    }
}

pub fn text(e: &E) -> String {
    let mut s = String::new();
    print(e, &mut s);
    s
}

pub fn cond_text(c: &Cond) -> String {
    let mut s = String::new();
    print_cond(c, &mut s);
    s
}

/// What names mean during an evaluation.
pub trait Env {
    fn var(&self, name: &str) -> f64;
    /// Every output of network `name` at `args`.
    fn net(&self, name: &str, args: &[f64]) -> Vec<f64>;
    /// Output `i` of the behavior network (inside rules).
    fn out(&self, name: &str, i: usize) -> f64;
}

pub fn eval(e: &E, env: &dyn Env) -> f64 {
    match e {
        E::Num(t) => t.parse::<f64>().unwrap_or(f64::NAN),
        E::Var(n) => env.var(n),
        E::Out(n, i) => env.out(n, *i),
        E::Neg(a) => -eval(a, env),
        E::Bin(op, a, b) => {
            let (x, y) = (eval(a, env), eval(b, env));
            match op {
                '+' => x + y,
                '-' => x - y,
                '*' => x * y,
                _ => x / y,
            }
        }
        E::Pow(a, k) => {
            let x = eval(a, env);
            (0..*k).fold(1.0, |acc, _| acc * x)
        }
        E::Call(f, args) => {
            let v: Vec<f64> = args.iter().map(|a| eval(a, env)).collect();
            match *f {
                "abs" => v[0].abs(),
                "min" => v.iter().copied().fold(f64::INFINITY, f64::min),
                "max" => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                "clamp" => v[0].max(v[1]).min(v[2]),
                "sin" => v[0].sin(),
                "cos" => v[0].cos(),
                "exp" => v[0].exp(),
                "tanh" => v[0].tanh(),
                "sqrt" => v[0].sqrt(),
                _ => f64::NAN,
            }
        }
        E::Net(n, args, idx) => {
            let v: Vec<f64> = args.iter().map(|a| eval(a, env)).collect();
            env.net(n, &v).get(idx.unwrap_or(0)).copied().unwrap_or(f64::NAN)
        }
        E::If(arms, otherwise) => {
            for (c, v) in arms {
                if holds(c, env) {
                    return eval(v, env);
                }
            }
            eval(otherwise, env)
        }
    }
}

pub fn holds(c: &Cond, env: &dyn Env) -> bool {
    c.0.iter().any(|conj| {
        conj.iter().all(|cmp| {
            let v: Vec<f64> = cmp.operands.iter().map(|e| eval(e, env)).collect();
            let all = cmp.ops.iter().enumerate().all(|(k, op)| compare(v[k], op, v[k + 1]));
            all != cmp.not
        })
    })
}

pub fn compare(a: f64, op: &str, b: f64) -> bool {
    match op {
        "<" => a < b,
        "<=" => a <= b,
        ">" => a > b,
        ">=" => a >= b,
        _ => a == b,
    }
}
